//! Generates the double pendulum through the same path as the jumper, so the
//! cross-crate tests show the engine is not jumper-specific.

fn main() {
    codegen::build_script("models/double_pendulum.model", "double_pendulum.rs");
}
