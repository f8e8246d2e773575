//! Activation dynamics in front of the joint torques: the first step from the
//! torque-driven lab towards the muscle-driven models of the seed's later labs.
//!
//! Each joint gets two torque generators, an extensor and a flexor, each with
//! a first-order activation `a` driven by an excitation `x` (seed Eq. 3):
//!
//! ```text
//! a' = (x^2 - x a) / tau_rise + (x - a) / tau_fall,   0 <= x, a <= 1,
//! T  = P_ext a_ext - P_flex a_flex                     (N m, positive in extension)
//! ```
//!
//! The excitations come from the settings file's torque curves, as the
//! fraction of each generator's peak torque `P` the curve asks for
//! (`x_ext = clamp(T / P_ext, 0, 1)`, `x_flex = clamp(-T / P_flex, 0, 1)`),
//! so with instant activation (`tau -> 0`) the jump is the torque-driven one.
//! [`PeakTorques::of_envelopes`] takes the peaks from the optimizer's
//! envelopes (the most each allows, `E T0`; defaults cited in `SOURCES.md`).
//! The peak is part of the model, not only a clip: Eq. 3's rise is faster at
//! high excitation, so the same curve with larger peaks (smaller `x`) lags
//! more.
//!
//! What it shows about the design: the eight activations are states next to
//! the jumper's eight, in one [`OdeProblem`] whose skeleton is the lab's
//! ([`Jumper::accelerations_under`]: the generated equations, the passive
//! torques, the SPD solve), and the project's Radau integrates them (fast
//! activation makes them stiff).
//! A Hill-type muscle (seed Eq. 2) adds its fibre lengths as states the same
//! way, with its tendon force times a moment arm in place of `P a`.

use integrators::{Atol, FailureKind, Method, OdeProblem, Options, Output, solve_ivp};
use nalgebra::{Const, SVector};

use crate::eom::NQ;
use crate::optimize::envelope::Envelopes;
use crate::simulate::{Joints, NY, State, split};
use crate::simulate::{Jumper, SimError, SimErrorKind, SimOptions};

/// States: q and u (as [`State`]), then the extensor activations of the
/// four joints, then the flexor activations.
pub const N_STATES: usize = NY + 2 * NQ;
/// The state of the activated jumper.
pub type ActivatedState = SVector<f64, N_STATES>;

/// First-order activation dynamics (seed Eq. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActivationDynamics {
    /// Rise time constant, s.
    pub tau_rise: f64,
    /// Fall (deactivation) time constant, s.
    pub tau_fall: f64,
}

impl ActivationDynamics {
    /// `a'` at excitation `x` and activation `a` (seed Eq. 3).
    #[inline]
    pub fn rate(&self, x: f64, a: f64) -> f64 {
        (x * x - x * a) / self.tau_rise + (x - a) / self.tau_fall
    }
}

/// Peak torques of the two generators of each joint, N m (magnitudes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakTorques {
    pub extension: Joints,
    pub flexion: Joints,
}

impl PeakTorques {
    /// The largest torque each envelope allows anywhere
    /// ([`Envelopes::peak`]: `E T0`, the eccentric asymptote, reached only
    /// when the joint is forced the other way), so no jump inside the
    /// envelopes, an optimum's included, is clipped.
    pub fn of_envelopes(e: &Envelopes) -> Self {
        PeakTorques {
            extension: Joints::from_fn(|j, _| e.peak(j).0),
            flexion: Joints::from_fn(|j, _| e.peak(j).1),
        }
    }

    /// An error naming the first peak that is not a positive number.
    fn validate(&self) -> Result<(), String> {
        for (side, peaks) in [("extension", &self.extension), ("flexion", &self.flexion)] {
            for (j, &p) in peaks.iter().enumerate() {
                if !(p.is_finite() && p > 0.0) {
                    let joint = crate::settings::CURVES[j];
                    return Err(format!(
                        "the {joint}'s {side} peak torque is {p} N m: it must be a positive number"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The jumper with activation dynamics between its torque curves and its
/// joints.
#[derive(Debug, Clone)]
pub struct ActivatedJumper<'a> {
    jumper: &'a Jumper,
    dynamics: ActivationDynamics,
    peaks: PeakTorques,
}

impl<'a> ActivatedJumper<'a> {
    pub fn new(jumper: &'a Jumper, dynamics: ActivationDynamics, peaks: PeakTorques) -> Self {
        ActivatedJumper {
            jumper,
            dynamics,
            peaks,
        }
    }

    /// The excitations at `t`: `(extensors, flexors)`, each in [0, 1].
    pub fn excitations(&self, t: f64) -> (Joints, Joints) {
        let wanted = self.jumper.actuator_torques(t);
        let fraction = |t: f64, peak: f64| (t / peak).clamp(0.0, 1.0);
        (
            wanted.zip_map(&self.peaks.extension, fraction),
            (-wanted).zip_map(&self.peaks.flexion, fraction),
        )
    }

    /// The settings file's pose at rest, each activation at its excitation
    /// at t = 0 (so a statically initialized file starts in equilibrium).
    pub fn initial_state(&self) -> ActivatedState {
        let (ext, flex) = self.excitations(0.0);
        let mut y = ActivatedState::zeros();
        y.fixed_rows_mut::<NY>(0)
            .copy_from(&self.jumper.initial_state());
        y.fixed_rows_mut::<NQ>(NY).copy_from(&ext);
        y.fixed_rows_mut::<NQ>(NY + NQ).copy_from(&flex);
        y
    }

    /// The joint torques the activations produce (N m, positive in extension).
    pub fn torques(&self, y: &ActivatedState) -> Joints {
        let ext = y.fixed_rows::<NQ>(NY);
        let flex = y.fixed_rows::<NQ>(NY + NQ);
        self.peaks.extension.component_mul(&ext) - self.peaks.flexion.component_mul(&flex)
    }

    /// The skeleton's part of a state (q, then u).
    pub fn skeleton(y: &ActivatedState) -> State {
        y.fixed_rows::<NY>(0).into_owned()
    }
}

impl OdeProblem<Const<N_STATES>> for ActivatedJumper<'_> {
    fn dim(&self) -> Const<N_STATES> {
        Const
    }

    fn rhs(&mut self, t: f64, y: &ActivatedState, dy: &mut ActivatedState) {
        let (q, u) = split(&Self::skeleton(y));
        let udot = self.jumper.accelerations_under(&q, &u, &self.torques(y));
        dy.fixed_rows_mut::<NQ>(0).copy_from(&u);
        dy.fixed_rows_mut::<NQ>(NQ).copy_from(&udot);
        let (x_ext, x_flex) = self.excitations(t);
        for j in 0..NQ {
            dy[NY + j] = self.dynamics.rate(x_ext[j], y[NY + j]);
            dy[NY + NQ + j] = self.dynamics.rate(x_flex[j], y[NY + NQ + j]);
        }
    }
}

/// The end of an activated simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct ActivatedRun {
    /// The state at the end of the settings file's duration.
    pub final_state: ActivatedState,
    /// Seed Eq. 4 at the final state, m above standing (the lab's
    /// `max_jump_height` when the jumper takes off at the end).
    pub jump_height: f64,
    /// Right-hand sides the integrator evaluated.
    pub rhs_evals: usize,
}

/// Simulates `jumper` over its duration with activation dynamics: Radau
/// with RADAU5's default tuning (not the lab's second-order structure,
/// which assumes the eight skeleton states are the whole state), `rtol`
/// and `atol` of `options` on every state; the other options do not apply.
/// Errors keep the failure time; no partial samples (there are none).
pub fn simulate_activated(
    jumper: &Jumper,
    dynamics: ActivationDynamics,
    peaks: PeakTorques,
    options: &SimOptions,
) -> Result<ActivatedRun, SimError> {
    let invalid = |m: String| SimError::new(SimErrorKind::InvalidOptions(m), 0.0);
    let duration = jumper.duration();
    crate::simulate::check_options(options, duration)?;
    if !(dynamics.tau_rise > 0.0 && dynamics.tau_fall > 0.0) {
        return Err(invalid(format!(
            "activation time constants must be positive (rise {} s, fall {} s)",
            dynamics.tau_rise, dynamics.tau_fall
        )));
    }
    peaks.validate().map_err(invalid)?;
    let mut ode = ActivatedJumper::new(jumper, dynamics, peaks);
    let y0 = ode.initial_state();
    let integrator_options = Options {
        rtol: options.rtol,
        atol: Atol::Scalar(options.atol),
        h0: None,
        h_max: None,
        max_steps: options.max_steps,
    };
    let solution = solve_ivp(
        Method::Radau5,
        &mut ode,
        0.0,
        y0,
        duration,
        &integrator_options,
        Output::Times(vec![duration]),
        &mut [],
    )
    .map_err(|f| {
        let kind = match f.kind {
            FailureKind::InvalidInput(m) => SimErrorKind::InvalidOptions(m.to_string()),
            kind => SimErrorKind::Integration(kind),
        };
        SimError::new(kind, f.t)
    })?;
    let Some(&final_state) = solution.y.last() else {
        // `Output::Times([duration])` records the end of a finished solve.
        return Err(SimError::new(
            SimErrorKind::Integration(FailureKind::InvalidInput("no output at the end")),
            duration,
        ));
    };
    let (q, u) = split(&ActivatedJumper::skeleton(&final_state));
    let terms = jumper.model().state_terms(&q, &u);
    Ok(ActivatedRun {
        final_state,
        jump_height: jumper.jump_height(terms.com.y, terms.com_velocity.y),
        rhs_evals: solution.stats.rhs_evals,
    })
}
