//! Another actuator model on the lab's simulation: each joint's torque
//! follows its curve with a first-order lag, `T' = (T_curve(t) - T) / tau`.
//!
//! The pattern for any model with states of its own (activation, Hill-type
//! muscles): the state is the jumper's `(q, u)` followed by the model's;
//! the right-hand side asks the jumper for the accelerations under the
//! model's torques ([`Jumper::accelerations_under`]); the lab's driver kit
//! in [`jumper::simulate`] integrates it with the lab's integrators,
//! tolerances, take-off and joint-limit events, and turns the solution into
//! the lab's samples and summary (jump height, forces, limits), as
//! `jumper simulate` reports them. `jumper::activation` is the full-size
//! instance of the same pattern.
//!
//! `cargo run --release -p jumper --example lagged_torques -- SETTINGS.toml [TAU_MS]`

use integrators::{Direction, Event, OdeProblem, Output};
use jumper::settings::Settings;
use jumper::simulate::{self, Joints, Jumper, NY, Sample, SimError, SimOptions, SimResult, State};
use jumper::summary;
use nalgebra::{Const, SVector};

/// States: the jumper's eight, then the four lagged torques.
pub const N: usize = NY + 4;
pub type LaggedState = SVector<f64, N>;

/// The jumper with lagged actuators.
pub struct Lagged<'a> {
    pub jumper: &'a Jumper,
    /// Time constant of the lag, s.
    pub tau: f64,
}

impl Lagged<'_> {
    /// The jumper's part of a state.
    pub fn skeleton(y: &LaggedState) -> State {
        y.fixed_rows::<NY>(0).into_owned()
    }

    /// The actuator torques of a state.
    pub fn torques(y: &LaggedState) -> Joints {
        y.fixed_rows::<4>(NY).into_owned()
    }

    /// At rest in the settings' pose, the torques at their curves' first
    /// values: a statically initialized file starts still.
    pub fn initial_state(&self) -> LaggedState {
        let mut y = LaggedState::zeros();
        y.fixed_rows_mut::<NY>(0)
            .copy_from(&self.jumper.initial_state());
        y.fixed_rows_mut::<4>(NY)
            .copy_from(&self.jumper.actuator_torques(0.0));
        y
    }
}

impl OdeProblem<Const<N>> for Lagged<'_> {
    fn dim(&self) -> Const<N> {
        Const
    }

    fn rhs(&mut self, t: f64, y: &LaggedState, dy: &mut LaggedState) {
        let (q, u) = simulate::split(&Self::skeleton(y));
        let torque = Self::torques(y);
        let udot = self.jumper.accelerations_under(&q, &u, &torque);
        let lag = (self.jumper.actuator_torques(t) - torque) / self.tau;
        dy.fixed_rows_mut::<4>(0).copy_from(&u);
        dy.fixed_rows_mut::<4>(4).copy_from(&udot);
        dy.fixed_rows_mut::<4>(NY).copy_from(&lag);
    }
}

/// Simulates the settings' jump with lagged torques: the lab's samples and
/// summary, or the lab's error with the part before the failure.
pub fn simulate_lagged(
    jumper: &Jumper,
    tau: f64,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    let duration = jumper.duration();
    simulate::check_options(options, duration)?;
    let mut ode = Lagged { jumper, tau };
    let y0 = ode.initial_state();
    let limits = summary::limit_checks(jumper.passive());
    // Event 0 is the take-off, then the joint limits, as the summary expects.
    let mut events = Vec::with_capacity(1 + limits.len());
    events.push(Event::new(
        |_t, y: &LaggedState| jumper.normal_force_under(&Lagged::skeleton(y), &Lagged::torques(y)),
        Direction::Falling,
        false,
    ));
    simulate::push_limit_events(&mut events, &limits);
    let output = Output::Times(simulate::output_times(duration, options.output_step));
    let (outcome, _) = simulate::integrate(
        jumper,
        &mut ode,
        y0,
        options,
        simulate::radau_structure(),
        output,
        &mut events,
    )?;
    let result = |solution: &integrators::Solution<Const<N>>| {
        let samples = solution
            .t
            .iter()
            .zip(&solution.y)
            .map(|(&t, y)| Sample::under(jumper, t, &Lagged::skeleton(y), Lagged::torques(y)))
            .collect();
        simulate::result_of_samples(jumper, options, &limits, samples, solution, None)
    };
    match outcome {
        Ok(solution) => Ok(result(&solution)),
        Err(failure) => {
            let kind = simulate::failure_kind(failure.kind, None);
            let mut error = SimError::new(kind, failure.t);
            error.partial = Some(Box::new(result(&failure.partial)));
            Err(error)
        }
    }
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
    Ok(())
}
