//! Activation dynamics in front of the joint torques: the first step from the
//! torque-driven lab towards the muscle-driven models of the seed's later labs.
//!
//! Each joint gets two torque generators, an extensor and a flexor, each with
//! a first-order activation `a` driven by an excitation `x` (seed Eq. 3):
//!
//! ```text
//! a' = (x^2 - x a) / tau_rise + (x - a) / tau_fall,   0 <= x, a <= 1,
//! T  = a_ext P_ext s_ext(w) - a_flex P_flex s_flex(w)  (N m, positive in extension)
//! ```
//!
//! `s(w)` is the generator's torque-angular-velocity shape (by default the
//! optimizer's envelope of that joint over its peak `E T0`: 1 / E at rest,
//! falling hyperbolically to 0 at `w_max` when the joint moves the
//! generator's way, rising to 1 when it is forced the other way), as in the
//! torque generators of King & Yeadon's jumping models (maximum voluntary
//! torque as a function of angular velocity, times activation). With it and
//! peaks of at most `E T0` (the default peaks are exactly that), every
//! activated jump stays inside the envelope by construction, as a muscle
//! does; a larger peak scales the envelope's shape up (a peak `P` gives
//! `P / E` at rest). With `force_velocity = false` in `[activation]`, `s = 1`.
//!
//! The excitations come from the settings file's torque curves, as the
//! fraction of each generator's isometric maximum `P s(0)` the curve asks for
//! (`x_ext = clamp(T / (P_ext s_ext(0)), 0, 1)`, likewise the flexor for
//! `-T`), so a curve value is the torque its joint gets at rest with full,
//! settled activation, and with instant activation (`tau -> 0`) and `s = 1`
//! the jump is the torque-driven one. The jumper starts in static
//! equilibrium, as Pandy et al. (1990) start their squat: each activation
//! settled at the level that gives the static torque of the pose
//! ([`ActivatedJumper::initial_state`]), whatever the curves ask for at
//! t = 0, so no jump gets a torque at once (since session 18; before, each
//! activation started at its excitation at t = 0, and an optimum could push
//! fully from the first instant). A statically initialized file holds
//! still. [`PeakTorques::of_envelopes`] takes the peaks from the optimizer's
//! envelopes (the most each allows, `E T0`; defaults cited in `SOURCES.md`).
//! The peak is part of the model, not only a clip: Eq. 3's rise is faster at
//! high excitation, so the same curve with larger peaks (smaller `x`) lags
//! more.
//!
//! What it shows about the design: [`ActivatedJumper`] is an
//! [`ActuatorModel`] ([`crate::actuator`]) whose eight activations are
//! states next to the jumper's eight; the lab's skeleton
//! ([`Jumper::accelerations_under`]: the generated equations, the passive
//! torques, the SPD solve) and the lab's driver
//! ([`actuator::simulate_actuated`]) do the rest, and the project's Radau
//! integrates them (fast activation makes them stiff).
//! A Hill-type muscle (seed Eq. 2) is another `ActuatorModel`, with its
//! fibre lengths as states and its tendon force times a moment arm in
//! place of `P a`.
//!
//! A settings file switches it on with an `[activation]` table
//! ([`ActivationSettings`]); [`crate::simulate::simulate_jumper`] then
//! integrates the sixteen states ([`simulate_with_activation`]) and returns
//! the lab's samples and summary, with the activations' torques as the
//! actuator torques.

use integrators::{Atol, FailureKind, Method, Options, Output, solve_ivp};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::actuator::{self, Actuated, ActuatorModel, ModelSeries};
use crate::eom::NQ;
use crate::optimize::envelope::Envelopes;
use crate::passive::InvalidConstant;
use crate::simulate::{Joints, Jumper, NY, SimError, SimErrorKind, SimOptions, SimResult};
use crate::simulate::{State, split};
use crate::statics;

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
    /// 20 ms rise, 200 ms fall: the slow ends of the ranges Pandy (2001)
    /// reviews for Eq. 3's form (rise 12-20 ms, fall 24-200 ms; in Pandy's
    /// chapter of the Biomedical Engineering and Design Handbook, Eq. 7.6).
    /// The slow ends, so that a student sees what activation costs a jump.
    pub const PANDY_2001_SLOW: Self = ActivationDynamics {
        tau_rise: 0.020,
        tau_fall: 0.200,
    };

    /// `a'` at excitation `x` and activation `a` (seed Eq. 3).
    #[inline]
    pub fn rate(&self, x: f64, a: f64) -> f64 {
        (x * x - x * a) / self.tau_rise + (x - a) / self.tau_fall
    }

    /// The excitation in [0, 1] that gives activation `a` the rate `adot`:
    /// Eq. 3 inverted, the larger root of its quadratic in `x`,
    /// `x^2 / tau_rise + x (1 / tau_fall - a / tau_rise) - (a / tau_fall + a') = 0`.
    /// Eq. 3 is not monotone in `x`: for `a > tau_rise / tau_fall` a small
    /// excitation falls faster than none, so a fall a little faster than
    /// `x = 0` gives has two roots; the larger is the one continuous with
    /// the rising branch. A fall faster than any excitation gives the
    /// fastest (the parabola's vertex, or 0), a rise faster than `x = 1`
    /// allows gives 1.
    pub fn excitation_for(&self, a: f64, adot: f64) -> f64 {
        let b = 1.0 / self.tau_fall - a / self.tau_rise;
        let c = a / self.tau_fall + adot;
        let disc = b * b + 4.0 * c / self.tau_rise;
        let x = if c > 0.0 && b > 0.0 {
            // One positive root, written without the cancellation of
            // -b + sqrt(..).
            2.0 * c / (b + disc.sqrt())
        } else if b < 0.0 && disc < 0.0 {
            // Out of reach: the vertex gives the fastest fall.
            -b * self.tau_rise / 2.0
        } else if c > 0.0 || b < 0.0 {
            (disc.sqrt() - b) * self.tau_rise / 2.0
        } else {
            // c <= 0 and b >= 0: the rate rises with x from x = 0, which
            // already falls too slowly.
            0.0
        };
        x.clamp(0.0, 1.0)
    }
}

/// Peak torques of the two generators of each joint, N m (magnitudes), and
/// their torque-angular-velocity shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakTorques {
    pub extension: Joints,
    pub flexion: Joints,
    /// With `Some(e)`, each generator's maximum at joint speed `w` is its
    /// peak times `e`'s envelope there over the envelope's peak
    /// ([`Envelopes::limits`], its zero-speed corner rounded by
    /// [`generator_maximum`], over [`Envelopes::peak`]); `None`: the peak at
    /// every speed.
    pub force_velocity: Option<Envelopes>,
}

/// Each generator's fraction of its maximum at rest (`isometric`:
/// `(extensors, flexors)`) that the joint torques `torques` ask for, in
/// [0, 1]: a positive torque excites the extensor, a negative one the
/// flexor (the excitations of a curve's values, and the settled activations
/// of the static torques).
fn fractions_at_rest(torques: &Joints, isometric: &(Joints, Joints)) -> (Joints, Joints) {
    let fraction = |t: f64, most: f64| (t / most).clamp(0.0, 1.0);
    (
        torques.zip_map(&isometric.0, fraction),
        (-torques).zip_map(&isometric.1, fraction),
    )
}

/// A static torque the generators cannot give at rest
/// ([`ActivatedJumper::unheld_static_torques`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnheldTorque {
    /// The joint, toe (0) to hip (3).
    pub joint: usize,
    /// The static torque, N m, positive in extension.
    pub torque: f64,
    /// The maximum at rest of the generator it needs (magnitude, N m).
    pub maximum: f64,
}

/// Relative difference (over at least 1 N m) above which a settled
/// activation's torque is not the static torque it was set for (it
/// saturated); unsaturated ones agree to rounding.
const HELD: f64 = 1e-9;

/// Breakpoints of [`ActivatedJumper::excitation_breakpoints`] closer than
/// this (s) are one.
const BREAKPOINT_SEPARATION: f64 = 1e-9;

/// Width of the rounded corner of a generator's torque-velocity curve at
/// zero speed, as a fraction of the generator's `omega_max`: 0.18 rad/s for
/// the default hip extensor, 0.40 rad/s for the knee's.
pub const ZERO_SPEED_ROUNDING: f64 = 0.02;

/// A generator's largest torque magnitude (N m) at speed `w` in its own
/// direction (positive: shortening), for isometric torque `t0`: the
/// envelope's Hill hyperbola ([`Envelopes::torque`]) with its corner at zero
/// speed rounded on the eccentric side. For `-delta < w < 0` (`delta =`
/// [`ZERO_SPEED_ROUNDING`]` omega_max`), the concentric hyperbola, continued
/// past zero, blends into the eccentric branch by a quintic smoothstep, so
/// the curve is twice differentiable at zero and at `-delta`, and it never
/// exceeds the envelope (the eccentric branch starts 4.3 times steeper, so
/// it lies above the continued hyperbola there; a `min` keeps it so for any
/// envelope). Why: the joints start at rest and a speed that changes sign
/// crosses the corner, where a kink costs the integrator rejected steps
/// (task 7 activated: 302 accepted / 87 rejected steps and 3850 right-hand
/// sides with the corner, 236 / 41 and 2485 rounded; session 17).
/// Smooth torque-velocity curves are the practice of OpenSim's and RBDL's
/// muscle models (Millard et al. 2013; `optimize/SOURCES.md`).
pub fn generator_maximum(e: &Envelopes, t0: f64, omega_max: f64, w: f64) -> f64 {
    let envelope = e.torque(t0, omega_max, w);
    let delta = ZERO_SPEED_ROUNDING * omega_max;
    if !(w < 0.0 && w > -delta) {
        return envelope;
    }
    let x = w / omega_max;
    let continued = t0 * (1.0 - x) / (1.0 + x / e.curvature);
    if !(continued.is_finite() && continued >= t0) {
        // Past the continued hyperbola's pole (a tiny curvature).
        return envelope;
    }
    let s = -w / delta;
    let step = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
    (continued + step * (envelope - continued)).min(envelope)
}

impl PeakTorques {
    /// The largest torque each envelope allows anywhere
    /// ([`Envelopes::peak`]: `E T0`, the eccentric asymptote, reached only
    /// when the joint is forced the other way), so no jump inside the
    /// envelopes, an optimum's included, is clipped.
    /// Without force-velocity (`force_velocity: None`).
    pub fn of_envelopes(e: &Envelopes) -> Self {
        PeakTorques {
            extension: Joints::from_fn(|j, _| e.peak(j).0),
            flexion: Joints::from_fn(|j, _| e.peak(j).1),
            force_velocity: None,
        }
    }

    /// The largest torques of `joint`'s extensor and flexor (magnitudes, N m)
    /// at joint speed `u` (rad/s, positive in flexion): `P s(w)`, the shape
    /// `s` being the envelope's with its zero-speed corner rounded
    /// ([`generator_maximum`]).
    #[inline]
    pub fn maxima(&self, joint: usize, u: f64) -> (f64, f64) {
        let (ext, flex) = (self.extension[joint], self.flexion[joint]);
        match &self.force_velocity {
            None => (ext, flex),
            Some(e) => {
                let (lo, hi) = e.limits_with(joint, u, generator_maximum);
                let (peak_ext, peak_flex) = e.peak(joint);
                (ext * hi / peak_ext, flex * -lo / peak_flex)
            }
        }
    }

    /// The curve value (N m, positive in extension) that asks the generators
    /// of `joint` for the torque `torque` at joint speed `u`, `torque_rate`
    /// being its time derivative and `du` the speed's: the activation the
    /// torque needs (`T / (P s(w))`, the flexor's for a negative torque) and
    /// its rate give the excitation by Eq. 3 inverted
    /// ([`ActivationDynamics::excitation_for`]), and the curve value is that
    /// fraction of the generator's maximum at rest. An open-loop estimate:
    /// it takes the generator's activation to be what the torque needs and
    /// the other generator to be off. A torque at or beyond the generator's
    /// maximum saturates (full excitation).
    pub fn curve_for(
        &self,
        dynamics: &ActivationDynamics,
        joint: usize,
        (torque, torque_rate): (f64, f64),
        (u, du): (f64, f64),
    ) -> f64 {
        // Activation a = |T| / m(u) and a' = (|T|' m - |T| m') / m^2, with
        // m' from a difference of m along the speed.
        let excitation = |most: f64, slope: f64, t: f64, dt: f64| {
            if t <= 0.0 {
                0.0
            } else if t >= most || most.is_nan() {
                // Out of reach (or no capacity at all, `most <= 0`).
                1.0
            } else {
                let adot = (dt * most - t * slope) / (most * most);
                dynamics.excitation_for(t / most, adot)
            }
        };
        const DU: f64 = 1e-6;
        let (ext, flex) = self.maxima(joint, u);
        let (ext_up, flex_up) = self.maxima(joint, u + DU);
        let (ext_slope, flex_slope) = ((ext_up - ext) / DU * du, (flex_up - flex) / DU * du);
        let (rest_ext, rest_flex) = self.maxima(joint, 0.0);
        if torque >= 0.0 {
            excitation(ext, ext_slope, torque, torque_rate) * rest_ext
        } else {
            -excitation(flex, flex_slope, -torque, -torque_rate) * rest_flex
        }
    }

    /// The largest torques of each joint's two generators at rest: what a
    /// curve value must reach for full excitation.
    pub fn isometric(&self) -> (Joints, Joints) {
        let at_rest = |j| self.maxima(j, 0.0);
        (
            Joints::from_fn(|j, _| at_rest(j).0),
            Joints::from_fn(|j, _| at_rest(j).1),
        )
    }

    /// The joint torques of the activations in `y` (N m, positive in
    /// extension): `a_ext P_ext s_ext(w) - a_flex P_flex s_flex(w)` at the
    /// joint speeds of `y`.
    pub fn torques(&self, y: &ActivatedState) -> Joints {
        let u = y.fixed_rows::<NQ>(NQ).into_owned();
        self.torques_of(&u, actuator::own(y))
    }

    /// The joint torques of activations `a = (extensors, flexors)` at joint
    /// speeds `u` (N m, positive in extension).
    #[inline]
    pub fn torques_of(&self, u: &Joints, a: &[f64]) -> Joints {
        // One length check, not one per index.
        let Ok(a) = <&[f64; 2 * NQ]>::try_from(a) else {
            return Joints::repeat(f64::NAN);
        };
        Joints::from_fn(|j, _| {
            let (ext, flex) = self.maxima(j, u[j]);
            ext * a[j] - flex * a[NQ + j]
        })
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
    /// The generators' maxima at rest ([`PeakTorques::isometric`]).
    isometric: (Joints, Joints),
    /// The static torques of the settings' pose and passive torques (N m).
    holding: Joints,
    /// The activations that give them at rest, `(extensors, flexors)`
    /// ([`ActivatedJumper::initial_state`]).
    at_rest: (Joints, Joints),
}

impl<'a> ActivatedJumper<'a> {
    /// The activated jumper; an error if no torques hold its pose still
    /// (the static torques, [`statics::static_torques`], were not finite).
    pub fn new(
        jumper: &'a Jumper,
        dynamics: ActivationDynamics,
        peaks: PeakTorques,
    ) -> Result<Self, SimError> {
        let isometric = peaks.isometric();
        let holding = statics::static_torques(jumper.model(), jumper.passive(), jumper.q0())
            .map(Joints::from)
            .map_err(|e| {
                let m = format!("the activations at rest: {e}");
                SimError::new(SimErrorKind::InvalidSettings(m), 0.0)
            })?;
        Ok(ActivatedJumper {
            jumper,
            dynamics,
            peaks,
            isometric,
            holding,
            at_rest: fractions_at_rest(&holding, &isometric),
        })
    }

    /// The excitations at `t`: `(extensors, flexors)`, each in [0, 1].
    pub fn excitations(&self, t: f64) -> (Joints, Joints) {
        fractions_at_rest(&self.jumper.actuator_torques(t), &self.isometric)
    }

    /// The times where an excitation has a kink: a curve crosses 0 (one
    /// generator's excitation leaves 0, the other's reaches it) or a
    /// generator's maximum at rest (its excitation saturates at 1), in
    /// order. Radau ends its steps there ([`integrators::RadauConfig::breakpoints`]):
    /// a step across a kink is rejected, often more than once.
    pub fn excitation_breakpoints(&self) -> Vec<f64> {
        let controls = self.jumper.controls();
        let mut times: Vec<f64> = (0..NQ)
            .flat_map(|j| {
                [0.0, self.isometric.0[j], -self.isometric.1[j]]
                    .into_iter()
                    .flat_map(move |level| controls.crossings(j, level))
            })
            .collect();
        times.sort_by(f64::total_cmp);
        // A curve that touches a level at a node (a node on its bound) gives
        // crossings a few ulps apart; one of them is the kink.
        times.dedup_by(|later, earlier| *later - *earlier < BREAKPOINT_SEPARATION);
        times
    }

    /// The settings file's pose at rest, each activation settled at the
    /// level that holds the pose still with the passive torques selected
    /// (the static torques of the lab's Initialize button, as fractions of
    /// the generators' maxima at rest): the jumper stands still in its
    /// squat, as Pandy et al. (1990) start in static equilibrium, and the
    /// excitations drive the activations away from there by Eq. 3. A curve's
    /// value at t = 0 is then an excitation like any other, not a torque the
    /// joint has at once. A statically initialized file's excitations are
    /// these levels, so it holds still. A static torque beyond its
    /// generator's maximum at rest saturates (activation 1), and the pose
    /// does not hold ([`ActivatedJumper::unheld_static_torques`]).
    pub fn initial_state(&self) -> ActivatedState {
        let (ext, flex) = self.at_rest;
        let mut y = ActivatedState::zeros();
        y.fixed_rows_mut::<NY>(0)
            .copy_from(&self.jumper.initial_state());
        y.fixed_rows_mut::<NQ>(NY).copy_from(&ext);
        y.fixed_rows_mut::<NQ>(NY + NQ).copy_from(&flex);
        y
    }

    /// The static torques that the settled activations of
    /// [`ActivatedJumper::initial_state`] do not give, for each joint whose
    /// pose does not hold.
    pub fn unheld_static_torques(&self) -> Vec<UnheldTorque> {
        let y0 = self.initial_state();
        let given = self.torques(&y0);
        let (ext, flex) = self.isometric;
        let holding = self.holding;
        // Unsaturated, the settled torque is the static one up to rounding.
        (0..NQ)
            .filter(|&j| (given[j] - holding[j]).abs() > HELD * holding[j].abs().max(1.0))
            .map(|j| UnheldTorque {
                joint: j,
                torque: holding[j],
                maximum: if holding[j] >= 0.0 { ext[j] } else { flex[j] },
            })
            .collect()
    }

    /// The joint torques the activations produce (N m, positive in extension).
    pub fn torques(&self, y: &ActivatedState) -> Joints {
        self.peaks.torques(y)
    }

    /// The skeleton's part of a state (q, then u).
    pub fn skeleton(y: &ActivatedState) -> State {
        actuator::skeleton(y)
    }
}

/// The activations as an actuator model: its states are the extensor
/// activations, then the flexor activations; its series adds the
/// excitations before them ([`csv_header`]).
impl ActuatorModel<N_STATES> for ActivatedJumper<'_> {
    fn state_names(&self) -> Vec<String> {
        names(&["a_ext", "a_flex"])
    }

    fn initial_state(&self, _jumper: &Jumper, own: &mut [f64]) {
        let (ext, flex) = self.at_rest;
        own[..NQ].copy_from_slice(ext.as_slice());
        own[NQ..].copy_from_slice(flex.as_slice());
    }

    fn torques(
        &self,
        _jumper: &Jumper,
        _t: f64,
        (_q, u): (&Joints, &Joints),
        own: &[f64],
    ) -> Joints {
        self.peaks.torques_of(u, own)
    }

    fn rates(
        &self,
        _jumper: &Jumper,
        t: f64,
        _qu: (&Joints, &Joints),
        own: &[f64],
        rates: &mut [f64],
    ) {
        let (Ok(own), Ok(rates)) = (
            <&[f64; 2 * NQ]>::try_from(own),
            <&mut [f64; 2 * NQ]>::try_from(rates),
        ) else {
            return;
        };
        let (x_ext, x_flex) = self.excitations(t);
        for j in 0..NQ {
            rates[j] = self.dynamics.rate(x_ext[j], own[j]);
            rates[NQ + j] = self.dynamics.rate(x_flex[j], own[NQ + j]);
        }
    }

    fn breakpoints(&self, _jumper: &Jumper) -> Vec<f64> {
        self.excitation_breakpoints()
    }

    fn series_names(&self) -> Vec<String> {
        csv_header()
    }

    fn series(
        &self,
        _jumper: &Jumper,
        t: f64,
        _qu: (&Joints, &Joints),
        own: &[f64],
        out: &mut Vec<f64>,
    ) {
        let (x_ext, x_flex) = self.excitations(t);
        out.extend_from_slice(x_ext.as_slice());
        out.extend_from_slice(x_flex.as_slice());
        out.extend_from_slice(own);
    }
}

/// `prefix_joint` for each prefix, then each joint toe to hip.
fn names(prefixes: &[&str]) -> Vec<String> {
    prefixes
        .iter()
        .flat_map(|p| {
            crate::settings::CURVES
                .iter()
                .map(move |j| format!("{p}_{j}"))
        })
        .collect()
}

/// Column names of the activated time series after the lab's
/// ([`crate::simulate::csv_header`]): excitations `x_ext_*`, `x_flex_*`,
/// then activations `a_ext_*`, `a_flex_*`, toe to hip.
pub fn csv_header() -> Vec<String> {
    names(&["x_ext", "x_flex", "a_ext", "a_flex"])
}

/// One series per joint for its extensors, then one per joint for its
/// flexors.
pub type ExtensorsFlexors = ([Vec<f64>; NQ], [Vec<f64>; NQ]);

/// The extensor and the flexor activations of each joint, one value per
/// sample, from an activated run's series (`None` for another model's).
pub fn activations_of(series: &ModelSeries) -> Option<ExtensorsFlexors> {
    let column =
        |side: &str, j: usize| series.column(&format!("{side}_{}", crate::settings::CURVES[j]));
    let ext: Option<Vec<_>> = (0..NQ).map(|j| column("a_ext", j)).collect();
    let flex: Option<Vec<_>> = (0..NQ).map(|j| column("a_flex", j)).collect();
    Some((ext?.try_into().ok()?, flex?.try_into().ok()?))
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

/// Simulates `jumper` over its duration with activation dynamics, to the
/// end state only: Radau with RADAU5's default tuning (no second-order
/// structure, no events; the plain solve that [`simulate_with_activation`]
/// is tested against), `rtol` and `atol` of `options` on every state; the
/// other options do not apply. Errors keep the failure time; no partial
/// samples (there are none).
pub fn simulate_activated(
    jumper: &Jumper,
    dynamics: ActivationDynamics,
    peaks: PeakTorques,
    options: &SimOptions,
) -> Result<ActivatedRun, SimError> {
    let duration = jumper.duration();
    validate_inputs(dynamics, peaks, options, duration)?;
    let model = ActivatedJumper::new(jumper, dynamics, peaks)?;
    let mut ode = Actuated::new(jumper, &model)?;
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

/// The options, time constants and peaks of an activated simulation.
fn validate_inputs(
    dynamics: ActivationDynamics,
    peaks: PeakTorques,
    options: &SimOptions,
    duration: f64,
) -> Result<(), SimError> {
    let invalid = |m: String| SimError::new(SimErrorKind::InvalidOptions(m), 0.0);
    crate::simulate::check_options(options, duration)?;
    if let Some(e) = &peaks.force_velocity {
        // Its peaks divide the generators' maxima.
        e.validate()
            .map_err(|e| invalid(format!("the generators' torque-velocity envelope: {e}")))?;
    }
    if !(dynamics.tau_rise > 0.0 && dynamics.tau_fall > 0.0) {
        return Err(invalid(format!(
            "activation time constants must be positive (rise {} s, fall {} s)",
            dynamics.tau_rise, dynamics.tau_fall
        )));
    }
    peaks.validate().map_err(invalid)
}

/// Activation dynamics and the generators' peaks: what a [`Jumper`] built
/// from settings with an `[activation]` table carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Activation {
    pub dynamics: ActivationDynamics,
    pub peaks: PeakTorques,
}

/// A settings file's optional `[activation]` table: the torque curves
/// become the excitations of first-order activation dynamics (seed Eq. 3)
/// in front of each joint's extensor and flexor generators.
///
/// ```toml
/// [activation]
/// tau_rise = 0.020                          # s (default)
/// tau_fall = 0.200                          # s (default)
/// extension = [300.0, 400.0, 500.0, 500.0]  # N m, toe..hip (default: the envelopes' peaks, E T0)
/// flexion = [300.0, 400.0, 500.0, 500.0]    # N m (default: the envelopes' peaks; P / E at rest)
/// force_velocity = true                     # the maxima follow the envelopes (default)
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActivationSettings {
    /// Rise time constant, s.
    pub tau_rise: f64,
    /// Fall time constant, s.
    pub tau_fall: f64,
    /// Extensor peak torques, N m, toe, ankle, knee, hip; `None`: the
    /// envelopes' ([`PeakTorques::of_envelopes`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extension: Option<[f64; NQ]>,
    /// Flexor peak torques (magnitudes), N m; `None`: the envelopes'.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flexion: Option<[f64; NQ]>,
    /// Whether each generator's maximum follows its joint's
    /// torque-angular-velocity envelope (default true; false: the peak at
    /// every speed, and the envelope is only the optimizer's constraint).
    pub force_velocity: bool,
}

impl Default for ActivationSettings {
    fn default() -> Self {
        let d = ActivationDynamics::PANDY_2001_SLOW;
        ActivationSettings {
            tau_rise: d.tau_rise,
            tau_fall: d.tau_fall,
            extension: None,
            flexion: None,
            force_velocity: true,
        }
    }
}

impl ActivationSettings {
    pub fn dynamics(&self) -> ActivationDynamics {
        ActivationDynamics {
            tau_rise: self.tau_rise,
            tau_fall: self.tau_fall,
        }
    }

    /// The peaks: the table's, or else those of `envelopes`, and with
    /// `force_velocity` the shape of `envelopes`.
    pub fn peaks(&self, envelopes: &Envelopes) -> PeakTorques {
        let default = PeakTorques::of_envelopes(envelopes);
        PeakTorques {
            extension: self.extension.map_or(default.extension, Joints::from),
            flexion: self.flexion.map_or(default.flexion, Joints::from),
            force_velocity: self.force_velocity.then_some(*envelopes),
        }
    }

    /// Positive, finite time constants and peaks; the error names the key
    /// inside the table.
    pub fn validate(&self) -> Result<(), InvalidConstant> {
        let bad = |key: String, problem| Err(InvalidConstant { key, problem });
        for (key, v) in [("tau_rise", self.tau_rise), ("tau_fall", self.tau_fall)] {
            if !v.is_finite() {
                return bad(key.into(), "must be a finite number of seconds");
            }
            if v <= 0.0 {
                return bad(key.into(), "must be positive (seconds)");
            }
        }
        for (side, peaks) in [("extension", &self.extension), ("flexion", &self.flexion)] {
            for (j, &p) in peaks.iter().flatten().enumerate() {
                if !(p.is_finite() && p > 0.0) {
                    return bad(
                        format!("{side}[{j}]"),
                        "must be a positive, finite peak torque (N m)",
                    );
                }
            }
        }
        Ok(())
    }

    /// One line for reports: the time constants and where the peaks come from.
    pub fn describe(&self) -> String {
        let peaks = |side: &str, p: &Option<[f64; NQ]>| match p {
            Some(p) => format!("{side} peaks {p:?} N m"),
            None => format!("{side} peaks from the envelopes"),
        };
        let peaks = match (&self.extension, &self.flexion) {
            (None, None) => "peak torques from the envelopes".to_string(),
            (e, f) => format!("{}, {}", peaks("extension", e), peaks("flexion", f)),
        };
        let shape = if self.force_velocity {
            "torque-velocity from the envelopes"
        } else {
            "no torque-velocity"
        };
        format!(
            "tau_rise {} ms, tau_fall {} ms; {peaks}; {shape}",
            milliseconds(self.tau_rise),
            milliseconds(self.tau_fall),
        )
    }
}

/// Seconds as milliseconds for reports, without the binary noise of the
/// conversion (0.3 s is "300", not "300.00000000000006").
pub fn milliseconds(seconds: f64) -> String {
    let ms = seconds * 1e3;
    let rounded = (ms * 1e9).round() / 1e9;
    format!("{}", if rounded.is_finite() { rounded } else { ms })
}

/// Simulates `jumper` with activation dynamics: the lab's samples at the
/// output step, summary, take-off and joint-limit events, as
/// [`crate::simulate::simulate_jumper`] gives for the torque-driven jumper,
/// with the activations' torques as each sample's actuator torques. The
/// integrator of `options`; Radau with the lab's Jacobian reuse and
/// second-order structure (`q' = u` for the first states; against RADAU5's
/// defaults, task 7 activated took 3850 instead of 4206 right-hand sides,
/// and with constant peaks 2392 instead of 2871, measured in session 16
/// before the rounded corner and the breakpoints), and steps that end on
/// the excitations' kinks ([`ActivatedJumper::excitation_breakpoints`]).
/// The tolerances of
/// `options` on every state (the toe's tighter one with the ground torque).
/// No step record or replay (the SQP's replayed differences are
/// eight-state). A failure keeps the samples before it. The series are
/// each sample's excitations and activations ([`csv_header`]). The lab's
/// driver for any actuator model, [`actuator::simulate_actuated`], does
/// all but the checks of the time constants and peaks.
pub fn simulate_with_activation(
    jumper: &Jumper,
    activation: &Activation,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    let Activation { dynamics, peaks } = *activation;
    let duration = jumper.duration();
    validate_inputs(dynamics, peaks, options, duration)?;
    let model = ActivatedJumper::new(jumper, dynamics, peaks)?;
    actuator::drive(jumper, &model, options)
}
