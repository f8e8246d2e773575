//! Another actuator model on the lab's simulation: each joint's torque
//! follows its curve with a first-order lag, `T' = (T_curve(t) - T) / tau`.
//!
//! The pattern for any model with states of its own (activation, Hill-type
//! muscles): implement [`ActuatorModel`] (the torques the model's states
//! give, and the states' rates), and [`actuator::simulate_actuated`]
//! integrates the jumper's `(q, u)` followed by the model's states with the
//! lab's integrators, tolerances, take-off and joint-limit events, and
//! turns the solution into the lab's samples and summary (jump height,
//! forces, limits), as `jumper simulate` reports them, with the model's
//! states as extra columns. `jumper::activation` is the full-size instance
//! of the same pattern.
//!
//! `cargo run --release -p jumper --example lagged_torques -- SETTINGS.toml [TAU_MS]`

use jumper::actuator::{self, ActuatorModel};
use jumper::settings::{CURVES, Settings};
use jumper::simulate::{self, Joints, Jumper, NQ, NY, SimError, SimOptions, SimResult};

/// States: the jumper's eight, then the four lagged torques.
pub const N: usize = NY + NQ;

/// Torques that lag their curves by a time constant.
pub struct Lagged {
    /// Time constant of the lag, s.
    pub tau: f64,
}

impl ActuatorModel<N> for Lagged {
    fn state_names(&self) -> Vec<String> {
        CURVES.iter().map(|j| format!("T_lagged_{j}")).collect()
    }

    /// The torques at their curves' first values: a statically
    /// initialized file starts still.
    fn initial_state(&self, jumper: &Jumper, own: &mut [f64]) {
        own.copy_from_slice(jumper.actuator_torques(0.0).as_slice());
    }

    /// The lagged torques are the states.
    fn torques(&self, _jumper: &Jumper, _t: f64, _qu: (&Joints, &Joints), own: &[f64]) -> Joints {
        Joints::from_column_slice(own)
    }

    fn rates(
        &self,
        jumper: &Jumper,
        t: f64,
        _qu: (&Joints, &Joints),
        own: &[f64],
        rates: &mut [f64],
    ) {
        let curves = jumper.actuator_torques(t);
        for j in 0..NQ {
            rates[j] = (curves[j] - own[j]) / self.tau;
        }
    }
}

/// Simulates the settings' jump with lagged torques: the lab's samples and
/// summary, or the lab's error with the part before the failure.
pub fn simulate_lagged(
    jumper: &Jumper,
    tau: f64,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    actuator::simulate_actuated(jumper, &Lagged { tau }, options)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        format!(
            "{}/benches/best-known/task9-both.toml",
            env!("CARGO_MANIFEST_DIR")
        )
    });
    let tau_ms: f64 = args.next().map_or(Ok(20.0), |a| a.parse())?;
    let settings = Settings::load(&path)?;
    let jumper = Jumper::new(&settings)?;
    let options = SimOptions::default();
    let direct = simulate::simulate_jumper(&jumper, &options)?;
    let lagged = simulate_lagged(&jumper, tau_ms * 1e-3, &options)?;
    println!("{path}");
    println!(
        "torques as given:   H_max {:.4} m, peak F_N {:.0} N",
        direct.summary.max_jump_height, direct.summary.max_normal_force
    );
    println!(
        "lagged by {tau_ms:>4} ms: H_max {:.4} m, peak F_N {:.0} N ({} steps)",
        lagged.summary.max_jump_height,
        lagged.summary.max_normal_force,
        lagged.stats.accepted_steps
    );
    // The lab's whole report of the lagged jump, as `jumper simulate` gives it.
    println!(
        "\n{}",
        jumper::cli::lab_report(path.as_ref(), &settings, &lagged, None)
    );
    Ok(())
}
