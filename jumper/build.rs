//! Generates the jumper's equations of motion from its model file on every
//! build where the file changed: editing `models/jumper.model` and running
//! `cargo build` is all it takes to get new equations.

/// The structure the lab's code is written for: a model file without it
/// stops the build with a message at its line.
const LAB: codegen::Requirements = codegen::Requirements {
    program: "the jumper lab",
    // The settings' four torque curves, the passive torques and the
    // report are per joint, in this order.
    joints: &["toe", "ankle", "knee", "hip"],
    actuated_in_extension: true,
    // The ground reaction, the stick figure and the time series read
    // these points by position.
    points: &["toe", "ankle", "knee", "hip", "heel", "head"],
    all_outputs: true,
    // The ground reaction, body weight and jump height read `g`.
    gravity_down: Some("g"),
    // Every `[m]` parameter is a segment dimension.
    positive_lengths: true,
    see: "README.md, \"Changing the model\"",
};

fn main() {
    codegen::build_script_for("models/jumper.model", "jumper_eom.rs", &LAB);
}
