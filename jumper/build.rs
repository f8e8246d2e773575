//! Generates the jumper's equations of motion from its model file on every
//! build where the file changed: editing `models/jumper.model` and running
//! `cargo build` is all it takes to get new equations.

fn main() {
    codegen::build_script("models/jumper.model", "jumper_eom.rs");
}
