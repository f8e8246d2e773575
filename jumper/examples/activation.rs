//! A settings file's jump with activation dynamics (seed Eq. 3) between its
//! torque curves and the joints (`jumper::activation`), next to the jump the
//! lab simulates (instant torques), for a few time constants: how much the
//! lag of real muscle costs a hand-made push-off.
//!
//! ```sh
//! cargo run --release -p jumper --example activation -- jumper/examples/settings/task1-no-passive.toml
//! ```
//!
//! The generators are the file's `[activation]` table's (by default their
//! maxima follow the file's envelopes, `[optimize.envelope]`: T0 at rest),
//! so a curve above its generator's maximum at rest is clipped there (the
//! first line counts the nodes above); the time constants are
//! illustrative, not fitted to a muscle.

use jumper::activation::{ActivationDynamics, PeakTorques, simulate_activated};
use jumper::optimize::envelope;
use jumper::settings::{NODES, Settings};
use jumper::simulate::{Jumper, SimOptions, simulate_jumper};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        format!(
            "{}/examples/settings/task1-no-passive.toml",
            env!("CARGO_MANIFEST_DIR")
        )
    });
    let mut settings = Settings::load(&path)?;
    // The file's own [activation] table, if any, gives the peaks; the
    // baseline row is the torque-driven jump, so the table comes off.
    let table = settings.activation.take().unwrap_or_default();
    let jumper = Jumper::new(&settings)?;
    let options = SimOptions::default();
    let torque_driven = simulate_jumper(&jumper, &options)?;
    let peaks = table.peaks(&envelope::of_settings(&settings).0);
    let c = &settings.controls;
    let (ext, flex) = peaks.isometric();
    let clipped = [&c.toe, &c.ankle, &c.knee, &c.hip]
        .iter()
        .enumerate()
        .map(|(j, nodes)| {
            nodes
                .iter()
                .filter(|&&t| t > ext[j] || -t > flex[j])
                .count()
        })
        .sum::<usize>();
    let total = 4 * NODES;
    println!(
        "{path}: {clipped} of {total} nodes above their generator's maximum at rest (clipped)"
    );
    // The same peaks at every speed: the curves then act as torques once
    // the activations have settled.
    let constant = PeakTorques {
        force_velocity: None,
        ..peaks
    };
    println!(
        "| tau_rise (ms) | tau_fall (ms) | jump height at tf (m), torque-velocity | right-hand sides | jump height at tf (m), constant peaks | right-hand sides |"
    );
    println!("|---|---|---|---|---|---|");
    let s = &torque_driven.summary;
    let height = jumper.jump_height(s.final_height, s.final_vertical_velocity);
    let evals = torque_driven.stats.rhs_evals;
    println!("| 0 (the lab's torques) | 0 | | | {height:.4} | {evals} |");
    for (rise, fall) in [
        (0.1e-3, 0.1e-3),
        (5e-3, 20e-3),
        (10e-3, 50e-3),
        (20e-3, 200e-3),
    ] {
        let dynamics = ActivationDynamics {
            tau_rise: rise,
            tau_fall: fall,
        };
        let shaped = simulate_activated(&jumper, dynamics, peaks, &options)?;
        let flat = simulate_activated(&jumper, dynamics, constant, &options)?;
        println!(
            "| {} | {} | {:.4} | {} | {:.4} | {} |",
            rise * 1e3,
            fall * 1e3,
            shaped.jump_height,
            shaped.rhs_evals,
            flat.jump_height,
            flat.rhs_evals
        );
    }
    Ok(())
}
