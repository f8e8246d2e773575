//! Forward simulation of the jumper: the lab's Simulation mode.
//!
//! State `y = (q, u)` (8 numbers): the joint angles `q = (toe, ankle, knee,
//! hip)` in rad, positive in flexion, and their speeds `u = q'`. The equations
//! of motion (generated, [`crate::eom`]) with the actuator torques `T(t)`
//! (not-a-knot splines through the control nodes) and the passive torques
//! `T_p(q, u)`, both positive in extension and mapped by the actuator map `B`:
//!
//! `q' = u`,  `u' = M(q)^-1 (B (T(t) + T_p(q, u)) - c(q, u) - g(q))`,
//!
//! solved by root-free Cholesky (`L D L^T`) of the 4 x 4 mass matrix
//! (symmetric positive definite), on the stack. The right-hand side needs
//! only M, c and g (the generated `Model::eom`) and one lookup for the four
//! control splines; the mass-centre terms and the ground reaction are
//! computed only for the take-off event and the output samples. The
//! integrator finite-differences the 8 x 8 Jacobian (8 extra right-hand
//! sides per Jacobian; Radau reuses it across steps).
//!
//! The ground reaction on the foot (pinned at the toe) is the reaction of the
//! pin, `F = m_total (a_com + g y_hat)` with `a_com = J u' + Jdot u`
//! (jumper-model.md, "Ground reaction force and jump height"):
//! `F_T = F.x`, `F_N = F.y`.
//!
//! Another actuator model (states of its own after the jumper's eight) is
//! an [`crate::actuator::ActuatorModel`], simulated by
//! [`crate::actuator::simulate_actuated`] on the same driver kit:
//! [`integrate`] with [`radau_structure`], the take-off event and
//! [`push_limit_events`], [`Sample::under`] and [`result_of_samples`] for
//! the lab's summary, and [`failure_kind`] for its errors.
//! [`crate::activation`] and `examples/lagged_torques.rs` are two.

use std::cell::Cell;
use std::fmt;
use std::io::{self, Write};
use std::sync::Arc;

use integrators::{
    Atol, Direction, Event, FailureKind, Method, OdeProblem, Options, Output, Radau5, RadauConfig,
    RecordedStep, Solution, Stats, solve_ivp,
};
use nalgebra::allocator::Allocator;
use nalgebra::{Const, DefaultAllocator, Dim, SMatrix, SVector, Vector2};
use serde::Serialize;

use crate::activation::Activation;
use crate::eom::{Eom, Model, NA, NP, StateTerms};
use crate::optimize::envelope;
use crate::passive;
use crate::settings::{CURVES, Settings};
use crate::spline::SplineBundle;
use crate::summary::{self, Summary};

pub use crate::eom::NQ;

/// Number of states: joint angles and speeds.
pub const NY: usize = 2 * NQ;
/// The integrator's state vector `(q, u)`.
pub type State = SVector<f64, NY>;
/// A joint-space vector (angles, speeds, torques).
pub type Joints = SVector<f64, NQ>;

/// Default relative tolerance. Chosen so that every summary number agrees
/// with a run at `rtol = 1e-12` to better than 1e-6 relative on the example
/// jumps (checked in `tests/simulate.rs`, `default_tolerances_are_accurate`):
/// the squat is an unstable equilibrium that amplifies errors about 1800-fold
/// over 0.5 s (jumper-model.md), so the step error must be well below 1e-6.
pub const DEFAULT_RTOL: f64 = 1e-8;
/// Default absolute tolerance (rad and rad/s): angles are O(1) rad and speeds
/// O(10) rad/s, so this is below `DEFAULT_RTOL` times every state that matters.
pub const DEFAULT_ATOL: f64 = 1e-9;
/// With the ground torque on, the toe angle and speed get this fraction of
/// `atol`. The ground torque is stiff (k = 30000 N m/rad) and has a kink at
/// q1 = 0, so the toe's error drives the reported forces: measured on the
/// task-3 example (ground only) at the defaults, F_T(tf) was off by 3.4e-6
/// body weights from an rtol 1e-12 run with the plain atol, 2.4e-7 with a
/// tenth of it on the toe, for 8 % more right-hand sides (a tenth on every
/// component cost 15 %).
pub const GROUND_TOE_ATOL_FACTOR: f64 = 0.1;
/// Default output step of the time series, s (the lab's plots).
pub const DEFAULT_OUTPUT_STEP: f64 = 1e-3;
/// Step budget: a 0.5 s jump takes a few hundred steps at the default tolerances.
pub const DEFAULT_MAX_STEPS: usize = 200_000;

/// Radau's threshold on the Newton contraction rate above which the
/// Jacobian is recomputed (RADAU5's WORK(3)). RADAU5's default 0.001 assumes
/// a cheap Jacobian; here it is finite-differenced (8 right-hand sides), and
/// 0.01 (the RADAU5 documentation's suggestion for expensive Jacobians is
/// 0.1) cut the right-hand sides of the example jump from 1176 to 918 at the
/// same accuracy.
pub const RADAU_JACOBIAN_REUSE_THETA: f64 = 0.01;

/// The integration method (`--integrator`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Radau IIA order 5 (the default; stiff passive torques need an implicit method).
    #[default]
    Radau,
    /// Variable-order BDF (orders 1-5), the family of the lab's `ode15s`.
    Bdf,
    /// Explicit Dormand-Prince 5(4): fine without the stiff passive torques.
    Dopri,
}

impl Integrator {
    /// All choices, in the order of the command-line help.
    pub const ALL: [Integrator; 3] = [Integrator::Radau, Integrator::Bdf, Integrator::Dopri];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Radau => "radau",
            Integrator::Bdf => "bdf",
            Integrator::Dopri => "dopri",
        }
    }

    pub(crate) fn method(self) -> Method {
        match self {
            Integrator::Radau => Method::Radau5,
            Integrator::Bdf => Method::Bdf,
            Integrator::Dopri => Method::DoPri5,
        }
    }
}

impl fmt::Display for Integrator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Integrator::ALL
            .into_iter()
            .find(|i| i.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown integrator {s:?} (expected radau, bdf or dopri)"))
    }
}

/// How to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    pub integrator: Integrator,
    pub rtol: f64,
    pub atol: f64,
    /// Time between samples of the time series, s. The last sample is always
    /// at the final time.
    pub output_step: f64,
    pub max_steps: usize,
    /// Record Radau's steps ([`SimResult::steps`]) for a later replay.
    pub record_steps: bool,
    /// Take exactly these recorded steps of Radau ([`RadauConfig::replay`];
    /// Radau only): finite differences of replayed simulations are smooth
    /// derivatives (the optimizer's internal numerical differentiation).
    pub replay: Option<StepRecord>,
}

/// Radau's accepted steps of one simulation, to replay it.
pub type StepRecord = Arc<[RecordedStep]>;

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            integrator: Integrator::Radau,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            output_step: DEFAULT_OUTPUT_STEP,
            max_steps: DEFAULT_MAX_STEPS,
            record_steps: false,
            replay: None,
        }
    }
}

/// The jumper of one settings file, ready to integrate: model, control
/// splines, passive torques and initial state.
#[derive(Debug, Clone)]
pub struct Jumper {
    model: Model,
    actuator_map: SMatrix<f64, NQ, NA>,
    /// The actuator torque curves, evaluated with one piece lookup.
    controls: SplineBundle<NA>,
    passive: passive::Passive,
    duration: f64,
    q0: [f64; NQ],
    standing_height: f64,
    /// Activation dynamics between the curves and the joints (the
    /// settings' `[activation]` table), if any.
    activation: Option<Activation>,
}

/// Everything computed from one state: the equations' terms, the torques,
/// the accelerations and the ground reaction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    pub terms: StateTerms,
    /// Actuator torques (N m, positive in extension).
    pub actuator: Joints,
    /// Passive torques (N m, positive in extension).
    pub passive: Joints,
    /// Joint accelerations u' (rad/s^2).
    pub udot: Joints,
    /// Ground reaction on the foot, (F_T, F_N) in N.
    pub ground_force: Vector2<f64>,
}

impl Jumper {
    /// The jumper of `settings` with their model: the model file's
    /// parameters (jumper-model.md data) with the `[model]` overrides.
    pub fn new(settings: &Settings) -> Result<Self, SimError> {
        Self::with_model(settings.model(), settings)
    }

    /// The jumper of `settings` with the given model parameters.
    pub fn with_model(model: Model, settings: &Settings) -> Result<Self, SimError> {
        settings
            .validate()
            .map_err(|e| SimError::new(SimErrorKind::InvalidSettings(e.to_string()), 0.0))?;
        let invalid = |m: String| SimError::new(SimErrorKind::InvalidSettings(m), 0.0);
        let splines = settings
            .controls
            .splines()
            .map_err(|e| invalid(format!("control splines: {e}")))?;
        let controls = SplineBundle::new(&splines)
            .ok_or_else(|| invalid("the control curves do not share their knots".into()))?;
        let standing_height = model.com(&Joints::zeros()).y;
        let activation = settings.activation.map(|a| Activation {
            dynamics: a.dynamics(),
            peaks: a.peaks(&envelope::of_settings(settings).0),
        });
        Ok(Jumper {
            actuator_map: model.actuator_map(),
            model,
            controls,
            passive: settings.passive.model(),
            duration: settings.controls.duration,
            q0: settings.pose.q0(),
            standing_height,
            activation,
        })
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn passive(&self) -> &passive::Passive {
        &self.passive
    }

    /// The activation dynamics in front of the joints, if the settings
    /// asked for them; `None`: the curves are the joint torques.
    pub fn activation(&self) -> Option<&Activation> {
        self.activation.as_ref()
    }

    /// Simulated time, s (the controls' duration).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The actuator torque curves (N m, positive in extension), actuator
    /// `j` driving joint `j`.
    pub fn controls(&self) -> &SplineBundle<NA> {
        &self.controls
    }

    /// Mass-centre height standing upright (q = 0), m (jumper-model.md: 1.0743 m).
    pub fn standing_height(&self) -> f64 {
        self.standing_height
    }

    /// The initial joint angles (rad, toe to hip).
    pub fn q0(&self) -> [f64; NQ] {
        self.q0
    }

    /// The initial state: the pose's angles, zero speeds.
    pub fn initial_state(&self) -> State {
        let mut y = State::zeros();
        y.fixed_rows_mut::<NQ>(0).copy_from_slice(&self.q0);
        y
    }

    /// The actuator torques at time `t` (N m, positive in extension).
    #[inline]
    pub fn actuator_torques(&self, t: f64) -> Joints {
        Joints::from(self.controls.values(t))
    }

    /// The passive torques at a state (N m, positive in extension).
    #[inline]
    pub fn passive_torques(&self, q: &Joints, u: &Joints) -> Joints {
        Joints::from(self.passive.torque((*q).into(), (*u).into()))
    }

    /// Everything at `(t, y)`. Accelerations are NaN if the mass matrix is not
    /// positive definite (only with non-finite states).
    #[inline]
    pub fn evaluate(&self, t: f64, y: &State) -> Evaluation {
        let (q, u) = split(y);
        let terms = self.model.state_terms(&q, &u);
        let (actuator, passive, udot, ground_force) = self.dynamics(t, &q, &u, &terms);
        Evaluation {
            terms,
            actuator,
            passive,
            udot,
            ground_force,
        }
    }

    /// The torques, the accelerations and the ground reaction from the
    /// state's terms (however they were computed), under the settings
    /// file's curves at `t`: `(T, T_p, u', F)`.
    #[inline]
    fn dynamics(
        &self,
        t: f64,
        q: &Joints,
        u: &Joints,
        terms: &StateTerms,
    ) -> (Joints, Joints, Joints, Vector2<f64>) {
        self.dynamics_under(self.actuator_torques(t), q, u, terms)
    }

    /// [`Self::dynamics`] under the given actuator torques.
    #[inline]
    fn dynamics_under(
        &self,
        actuator: Joints,
        q: &Joints,
        u: &Joints,
        terms: &StateTerms,
    ) -> (Joints, Joints, Joints, Vector2<f64>) {
        let passive = self.passive_torques(q, u);
        let udot = self.udot(&terms.eom, &actuator, &passive);
        let a_com = terms.com_jacobian * udot + terms.com_jdot_u;
        let ground_force =
            self.model.total_mass() * (a_com + Vector2::new(0.0, self.model.params().g));
        (actuator, passive, udot, ground_force)
    }

    /// `u' = M^-1 (B (T + T_p) - c - g)`; NaN if M is not positive definite.
    #[inline]
    fn udot(&self, e: &Eom, actuator: &Joints, passive: &Joints) -> Joints {
        let rhs = self.actuator_map * (actuator + passive) - e.coriolis - e.gravity;
        solve_spd(&e.mass_matrix, &rhs).unwrap_or_else(|| Joints::repeat(f64::NAN))
    }

    /// The accelerations u' at `(t, y)` and the torques: the right-hand
    /// side's path, which needs only M, c and g (no mass-centre terms, no
    /// ground reaction).
    #[inline]
    pub fn accelerations(&self, t: f64, y: &State) -> (Joints, Joints, Joints) {
        let (q, u) = split(y);
        let eom = self.model.eom(&q, &u);
        let actuator = self.actuator_torques(t);
        let passive = self.passive_torques(&q, &u);
        (self.udot(&eom, &actuator, &passive), actuator, passive)
    }

    /// The accelerations u' at `(q, u)` under actuator torques other than
    /// the settings file's curves (N m, positive in extension), the passive
    /// torques added: the skeleton for other actuator models
    /// ([`crate::activation`]). NaN if M is not positive definite.
    pub fn accelerations_under(&self, q: &Joints, u: &Joints, actuator: &Joints) -> Joints {
        let eom = self.model.eom(q, u);
        self.udot(&eom, actuator, &self.passive_torques(q, u))
    }

    /// The normal (vertical) ground force F_N at `(t, y)`, N.
    pub fn normal_force(&self, t: f64, y: &State) -> f64 {
        self.evaluate(t, y).ground_force.y
    }

    /// F_N at `y` under the given actuator torques, N.
    pub fn normal_force_under(&self, y: &State, actuator: &Joints) -> f64 {
        let (q, u) = split(y);
        let terms = self.model.state_terms(&q, &u);
        self.dynamics_under(*actuator, &q, &u, &terms).3.y
    }

    /// F_N at `y` given its accelerations `udot` (from [`Self::accelerations`]):
    /// `m_total (J_y u' + (Jdot u)_y + g)` with only the mass-centre terms
    /// computed, not M, c and g again. Equal to [`Self::normal_force`] up to
    /// rounding (the take-off event's path).
    fn normal_force_given(&self, y: &State, udot: &Joints) -> f64 {
        let (q, u) = split(y);
        let j_y = self.model.com_jacobian(&q).row(1).transpose();
        let a_y = j_y.dot(udot) + self.model.com_jdot_u(&q, &u).y;
        self.model.total_mass() * (a_y + self.model.params().g)
    }

    /// The mass-centre height above standing at the end of a flight that
    /// starts from height `h` with vertical speed `hdot` (seed Eq. 4, with
    /// the square on the velocity restored as in jumper-model.md):
    /// `H + sign(Hdot) Hdot^2 / (2 g) - H_standing`.
    pub fn jump_height(&self, h: f64, hdot: f64) -> f64 {
        let g = self.model.params().g;
        h + hdot.signum() * hdot * hdot / (2.0 * g) - self.standing_height
    }
}

/// The angles and the speeds of a state.
// Always inlined: as a call (which LLVM chose for the output samples) the
// two vectors go through memory.
#[inline(always)]
pub fn split(y: &State) -> (Joints, Joints) {
    (
        y.fixed_rows::<NQ>(0).into_owned(),
        y.fixed_rows::<NQ>(NQ).into_owned(),
    )
}

/// One right-hand side the integrator asked for: the state and the
/// accelerations there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhsRecord {
    pub t: f64,
    pub y: State,
    pub udot: Joints,
}

/// The last right-hand side, shared between the ODE and the take-off event.
/// Radau and Dormand-Prince evaluate f at the end of every accepted step (the
/// next step's start), exactly where the driver checks the events next, so
/// the event reuses those accelerations instead of solving for them again.
pub type LastRhs = Cell<Option<RhsRecord>>;

/// The jumper as an ODE problem for the integrators. Records the first
/// non-finite torque it meets, to explain a failed integration.
pub struct JumperOde<'a> {
    pub jumper: &'a Jumper,
    /// The first (t, joint, actuator or passive) whose torque was not finite.
    pub nonfinite: Option<NonFiniteTorque>,
    /// Where to record each right-hand side, if anywhere.
    last_rhs: Option<&'a LastRhs>,
}

impl<'a> JumperOde<'a> {
    pub fn new(jumper: &'a Jumper) -> Self {
        JumperOde {
            jumper,
            nonfinite: None,
            last_rhs: None,
        }
    }

    /// Like [`JumperOde::new`], recording every right-hand side in `last_rhs`.
    pub fn recording(jumper: &'a Jumper, last_rhs: &'a LastRhs) -> Self {
        JumperOde {
            last_rhs: Some(last_rhs),
            ..JumperOde::new(jumper)
        }
    }

    fn note_nonfinite(&mut self, t: f64, actuator: &Joints, passive: &Joints) {
        if self.nonfinite.is_none() {
            self.nonfinite = first_nonfinite(t, actuator, passive);
        }
    }
}

/// The first joint whose actuator torque, or else passive torque, is not
/// finite at `t`: what explains a failed integration.
pub fn first_nonfinite(t: f64, actuator: &Joints, passive: &Joints) -> Option<NonFiniteTorque> {
    let find = |v: &Joints| v.iter().position(|x| !x.is_finite());
    let (j, source) = find(actuator)
        .map(|j| (j, TorqueSource::Actuator))
        .or_else(|| find(passive).map(|j| (j, TorqueSource::Passive)))?;
    Some(NonFiniteTorque {
        t,
        joint: CURVES[j],
        source,
    })
}

/// What a failed solve's `kind` means for the user: a non-finite torque
/// when one was seen (the step-size collapse it causes included), a bad
/// option, or the integrator's own reason.
pub fn failure_kind(kind: FailureKind, nonfinite: Option<NonFiniteTorque>) -> SimErrorKind {
    match (kind, nonfinite) {
        (FailureKind::NonFinite | FailureKind::StepSizeTooSmall { .. }, Some(n)) => {
            SimErrorKind::NonFiniteTorque(n)
        }
        (FailureKind::InvalidInput(m), _) => SimErrorKind::InvalidOptions(m.to_string()),
        (kind, _) => SimErrorKind::Integration(kind),
    }
}

impl OdeProblem<Const<NY>> for JumperOde<'_> {
    fn dim(&self) -> Const<NY> {
        Const
    }

    #[inline]
    fn rhs(&mut self, t: f64, y: &State, dy: &mut State) {
        let (udot, actuator, passive) = self.jumper.accelerations(t, y);
        dy.fixed_rows_mut::<NQ>(0)
            .copy_from(&y.fixed_rows::<NQ>(NQ));
        dy.fixed_rows_mut::<NQ>(NQ).copy_from(&udot);
        if !udot.iter().all(|x| x.is_finite()) {
            self.note_nonfinite(t, &actuator, &passive);
        }
        if let Some(last) = self.last_rhs {
            last.set(Some(RhsRecord { t, y: *y, udot }));
        }
    }
}

/// F_N at `(t, y)` for the take-off event: from the recorded accelerations
/// when the integrator's last right-hand side was at exactly this point
/// (Radau's and Dormand-Prince's step ends), else by [`Jumper::normal_force`]
/// (root finding on the dense output, BDF's step ends: there one generated
/// call for all the terms is cheaper than the accelerations and the
/// mass-centre terms apart).
fn takeoff_event_value(jumper: &Jumper, last_rhs: &LastRhs, t: f64, y: &State) -> f64 {
    match last_rhs.get() {
        Some(r) if r.t == t && r.y == *y => jumper.normal_force_given(y, &r.udot),
        _ => jumper.normal_force(t, y),
    }
}

/// Solves `m x = b` for a symmetric positive definite 4 x 4 `m`, on the
/// stack; `None` if `m` is not positive definite (or not finite).
///
/// Root-free Cholesky `m = L D L^T` (L unit lower triangular, D diagonal;
/// Golub & Van Loan, *Matrix Computations*, 4th ed., Alg. 4.1.2): the same
/// numerical stability as `L L^T` for a positive definite matrix, without
/// the four square roots on the critical path of every right-hand side.
#[inline]
pub fn solve_spd(m: &SMatrix<f64, NQ, NQ>, b: &Joints) -> Option<Joints> {
    // Column-major columns; `m` is symmetric, so column i is row i.
    let m: [[f64; NQ]; NQ] = (*m).into();
    let mut l = [[0.0; NQ]; NQ];
    let mut d = [0.0; NQ];
    let mut inv_d = [0.0; NQ];
    // Fixed-length arrays and loops (not slices of length j): LLVM unrolls
    // the whole factorization into straight-line code.
    for j in 0..NQ {
        // v_k = l_jk d_k, k < j.
        let mut v = [0.0; NQ];
        for k in 0..j {
            v[k] = l[j][k] * d[k];
        }
        let dj = m[j][j] - dot_first(j, &l[j], &v);
        // Positive and finite (NaN fails both), as two plain comparisons:
        // `is_finite` here compiled to some 25 integer instructions a pivot.
        if !(dj > 0.0 && dj < f64::INFINITY) {
            return None;
        }
        d[j] = dj;
        inv_d[j] = 1.0 / dj;
        for i in j + 1..NQ {
            l[i][j] = (m[j][i] - dot_first(j, &l[i], &v)) * inv_d[j];
        }
    }
    // L z = b, then D y = z and L^T x = y.
    let mut x = [0.0; NQ];
    for i in 0..NQ {
        x[i] = b[i] - dot_first(i, &l[i], &x);
    }
    for i in (0..NQ).rev() {
        let mut s = x[i] * inv_d[i];
        for k in i + 1..NQ {
            s -= l[k][i] * x[k];
        }
        x[i] = s;
    }
    Some(Joints::from(x))
}

/// `sum_(k < n) a_k b_k`, summed in order from -0 (as `Iterator::sum` does).
#[inline(always)]
fn dot_first(n: usize, a: &[f64; NQ], b: &[f64; NQ]) -> f64 {
    let mut s = -0.0;
    for k in 0..n {
        s += a[k] * b[k];
    }
    s
}

/// One sample of the time series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// s
    pub t: f64,
    /// Joint angles (rad), toe, ankle, knee, hip.
    pub q: [f64; NQ],
    /// Joint speeds (rad/s).
    pub u: [f64; NQ],
    /// Joint accelerations (rad/s^2).
    pub udot: [f64; NQ],
    /// Actuator torques (N m, positive in extension).
    pub actuator: [f64; NQ],
    /// Passive torques (N m, positive in extension).
    pub passive: [f64; NQ],
    /// Tangential ground force F_T, N.
    pub tangential_force: f64,
    /// Normal ground force F_N, N.
    pub normal_force: f64,
    /// Mass-centre position (x, H), m.
    pub com: [f64; 2],
    /// Mass-centre velocity (xdot, Hdot), m/s.
    pub com_velocity: [f64; 2],
    /// Point positions (m) in `eom::POINTS` order: toe, ankle, knee, hip, heel, head.
    pub points: [[f64; 2]; NP],
}

impl Sample {
    /// The sample of state `y` at `t`: every number is the one of
    /// [`Jumper::evaluate`] and [`Model::points`] at `(t, y)`, bit for bit,
    /// from one evaluation of the generated terms.
    // The hint measured 3 % on the default simulation (interleaved medians),
    // though LLVM still emits the function out of line: code placement.
    #[inline]
    pub fn at(jumper: &Jumper, t: f64, y: &State) -> Sample {
        let (q, u) = split(y);
        // Borrowed, not destructured: a move of the 400-byte tuple was a memcpy.
        let terms_and_points = jumper.model.state_terms_and_points(&q, &u);
        let (terms, points) = (&terms_and_points.0, &terms_and_points.1);
        let dynamics = jumper.dynamics(t, &q, &u, terms);
        Self::of_parts(t, (&q, &u), (terms, points), dynamics)
    }

    /// The sample of state `y` at `t` under the given actuator torques
    /// (another actuator model's, e.g. [`crate::activation`]'s).
    // Not folded into `at` with the torques as an argument: that cost the
    // default simulation 0.3 % more instructions (callgrind, BENCHMARKS.md).
    pub fn under(jumper: &Jumper, t: f64, y: &State, actuator: Joints) -> Sample {
        let (q, u) = split(y);
        let (terms, points) = jumper.model.state_terms_and_points(&q, &u);
        let dynamics = jumper.dynamics_under(actuator, &q, &u, &terms);
        Self::of_parts(t, (&q, &u), (&terms, &points), dynamics)
    }

    #[inline(always)]
    fn of_parts(
        t: f64,
        (q, u): (&Joints, &Joints),
        (terms, points): (&StateTerms, &[Vector2<f64>; NP]),
        (actuator, passive, udot, force): (Joints, Joints, Joints, Vector2<f64>),
    ) -> Sample {
        Sample {
            t,
            q: (*q).into(),
            u: (*u).into(),
            udot: udot.into(),
            actuator: actuator.into(),
            passive: passive.into(),
            tangential_force: force.x,
            normal_force: force.y,
            com: [terms.com.x, terms.com.y],
            com_velocity: [terms.com_velocity.x, terms.com_velocity.y],
            // Indexed rather than `points.map`, which LLVM left as a call.
            points: std::array::from_fn(|i| [points[i].x, points[i].y]),
        }
    }
}

/// Integrator work counters, with the method and tolerances used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntegratorStats {
    pub integrator: Integrator,
    pub rtol: f64,
    pub atol: f64,
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rhs_evals: usize,
    pub jacobian_evals: usize,
    pub lu_decompositions: usize,
    pub newton_iterations: usize,
}

impl IntegratorStats {
    pub fn new(options: &SimOptions, s: &Stats) -> Self {
        IntegratorStats {
            integrator: options.integrator,
            rtol: options.rtol,
            atol: options.atol,
            accepted_steps: s.accepted_steps,
            rejected_steps: s.rejected_steps,
            rhs_evals: s.rhs_evals,
            jacobian_evals: s.jacobian_evals,
            lu_decompositions: s.lu_decompositions,
            newton_iterations: s.newton_iterations,
        }
    }
}

/// A finished simulation (or, inside a [`SimError`], the part before the failure).
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    pub samples: Vec<Sample>,
    pub summary: Summary,
    pub stats: IntegratorStats,
    /// Radau's steps, with [`SimOptions::record_steps`].
    pub steps: Option<StepRecord>,
    /// With an actuator model of its own states ([`crate::actuator`], e.g.
    /// activation dynamics: excitations and activations), its series at the
    /// samples' times; `None` for the torque-driven jumper.
    pub model_series: Option<crate::actuator::ModelSeries>,
}

/// Where a non-finite torque came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TorqueSource {
    Actuator,
    Passive,
}

/// A torque that was NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NonFiniteTorque {
    pub t: f64,
    pub joint: &'static str,
    pub source: TorqueSource,
}

/// What went wrong in a simulation.
#[derive(Debug, Clone, PartialEq)]
pub enum SimErrorKind {
    /// The settings cannot be simulated.
    InvalidSettings(String),
    /// The options are not usable (tolerances, output step).
    InvalidOptions(String),
    /// A torque became NaN or infinite (typically a ligament torque that
    /// overflowed as a joint went far past its limit).
    NonFiniteTorque(NonFiniteTorque),
    /// The integrator gave up.
    Integration(FailureKind),
}

/// A failed simulation: what happened, when, and the time series up to then.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    pub kind: SimErrorKind,
    /// Simulated time reached, s.
    pub t: f64,
    /// The result up to `t` (none when nothing was integrated).
    pub partial: Option<Box<SimResult>>,
}

impl SimError {
    pub fn new(kind: SimErrorKind, t: f64) -> Self {
        SimError {
            kind,
            t,
            partial: None,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            SimErrorKind::InvalidSettings(m) => write!(f, "invalid settings: {m}"),
            SimErrorKind::InvalidOptions(m) => write!(f, "invalid simulation options: {m}"),
            SimErrorKind::NonFiniteTorque(n) => write!(
                f,
                "simulation failed at t = {:.6} s: the {} {} torque became non-finite at t = {:.6} s",
                self.t,
                n.joint,
                match n.source {
                    TorqueSource::Actuator => "actuator",
                    TorqueSource::Passive => "passive",
                },
                n.t
            ),
            SimErrorKind::Integration(k) => {
                write!(f, "simulation failed at t = {:.6} s: {k}", self.t)
            }
        }
    }
}

impl std::error::Error for SimError {}

/// Most samples of a time series: a million (about 400 MB); a step of 1e-7
/// s for 1e-3 asked for 5 million and took 1.9 GB.
const MAX_SAMPLES: f64 = 1e6;

/// Checks the options, naming the bad one.
pub fn check_options(options: &SimOptions, duration: f64) -> Result<(), SimError> {
    let bad = |m: String| Err(SimError::new(SimErrorKind::InvalidOptions(m), 0.0));
    for (name, v) in [("rtol", options.rtol), ("atol", options.atol)] {
        if !(v.is_finite() && v > 0.0) {
            return bad(format!("{name} = {v:e} must be a positive number"));
        }
    }
    // Both are fractions or amounts of a state (rad, rad/s, activations):
    // from 1 up, no digit of the result is controlled.
    for (name, v, what) in [
        ("rtol", options.rtol, "a fraction of each state"),
        ("atol", options.atol, "in rad and rad/s"),
    ] {
        if v >= 1.0 {
            return bad(format!(
                "{name} = {v:e} must be below 1 ({what}): no digit of the result would be controlled"
            ));
        }
    }
    if options.rtol < 1e-14 {
        return bad(format!(
            "rtol = {:e} is below what double precision can deliver (at least 1e-14)",
            options.rtol
        ));
    }
    let step = options.output_step;
    if !(step.is_finite() && step > 0.0) {
        return bad(format!("output step {step} s must be a positive number"));
    }
    if duration / step > MAX_SAMPLES {
        return bad(format!(
            "output step {step} s gives more than a million samples over {duration} s \
             (about 400 bytes each; the default step is 1e-3 s)"
        ));
    }
    if options.max_steps == 0 {
        return bad("max_steps must be positive".into());
    }
    if options.integrator != Integrator::Radau && (options.replay.is_some() || options.record_steps)
    {
        return bad(format!(
            "recording and replaying steps needs Radau, not {}",
            options.integrator
        ));
    }
    Ok(())
}

/// The integrator's absolute tolerances: `atol` on every state, a tighter one
/// on the toe's angle and speed when the stiff ground torque acts on them
/// ([`GROUND_TOE_ATOL_FACTOR`]).
fn absolute_tolerance(atol: f64, ground: bool, states: usize) -> Atol {
    if !ground {
        return Atol::Scalar(atol);
    }
    let mut per_state = vec![atol; states];
    per_state[0] = GROUND_TOE_ATOL_FACTOR * atol;
    per_state[NQ] = GROUND_TOE_ATOL_FACTOR * atol;
    Atol::Vector(per_state)
}

/// The integrator's options for `jumper` under `options`.
fn integrator_options(jumper: &Jumper, options: &SimOptions) -> Options {
    integrator_options_for(jumper, options, NY)
}

/// The integrator's options (tolerances, the tighter toe tolerance with the
/// ground torque, the step budget) for a state of `states` components whose
/// first [`NY`] are the jumper's (q, then u).
pub fn integrator_options_for(jumper: &Jumper, options: &SimOptions, states: usize) -> Options {
    Options {
        rtol: options.rtol,
        atol: absolute_tolerance(options.atol, jumper.passive.ground.is_some(), states),
        h0: None,
        h_max: None,
        max_steps: options.max_steps,
    }
}

/// Radau's configuration for the jumper: Jacobian reuse for its
/// finite-differenced Jacobian, and the second-order structure (`q' = u`).
fn radau_config(options: &SimOptions) -> RadauConfig {
    RadauConfig {
        record: options.record_steps,
        replay: options.replay.clone(),
        ..radau_structure()
    }
}

/// The Jacobian reuse and the second-order structure of the lab's Radau configuration,
/// for any state whose first [`NY`] components are the jumper's (q, then
/// u; the rest may be anything, e.g. activations).
pub fn radau_structure() -> RadauConfig {
    RadauConfig {
        jacobian_reuse_theta: RADAU_JACOBIAN_REUSE_THETA,
        m1: NQ,
        ..RadauConfig::default()
    }
}

/// The recorded steps of `stepper`, if `options` asked for them.
fn recorded<const N: usize>(
    stepper: &Radau5<Const<N>>,
    options: &SimOptions,
) -> Option<StepRecord> {
    options
        .record_steps
        .then(|| Arc::from(stepper.recorded_steps()))
}

/// The output times: 0, step, 2 step, ... and always the final time.
// `i * step` (144 * 0.001 is 0.14400000000000002), not `i / 1000`, the
// double nearest 144 ms: the optimizer follows its path to the ulp, and
// session 23 measured task 9 at 24000 evaluations with `i / 1000` lower in
// seven draws of ten (medians 0.1281 against 0.1356 m with ligaments,
// 0.1171 against 0.1224 m with both torques; optimize/NOTES.md). The CSV
// prints the times tidy instead ([`tidy_time`]).
pub fn output_times(duration: f64, step: f64) -> Vec<f64> {
    // Count whole steps with a little slack so 0.5 / 0.001 gives 500, not 499.
    let n = (duration / step * (1.0 + 1e-12)).floor() as usize;
    let mut times: Vec<f64> = (0..=n).map(|i| (i as f64 * step).min(duration)).collect();
    match times.last_mut() {
        Some(last) if duration - *last <= 1e-9 * duration => *last = duration,
        _ => times.push(duration),
    }
    times.dedup();
    times
}

/// Simulates `settings` over its duration.
pub fn simulate(settings: &Settings, options: &SimOptions) -> Result<SimResult, SimError> {
    let jumper = Jumper::new(settings)?;
    simulate_jumper(&jumper, options)
}

/// Simulates a prepared [`Jumper`] (build it once to simulate it many times).
/// With activation dynamics, the sixteen-state simulation of
/// [`crate::activation::simulate_with_activation`].
pub fn simulate_jumper(jumper: &Jumper, options: &SimOptions) -> Result<SimResult, SimError> {
    if let Some(activation) = &jumper.activation {
        return crate::activation::simulate_with_activation(jumper, activation, options);
    }
    let duration = jumper.duration();
    check_options(options, duration)?;
    let y0 = jumper.initial_state();
    let limits = summary::limit_checks(jumper.passive());
    let last_rhs = LastRhs::new(None);
    let mut events = Vec::with_capacity(1 + limits.len());
    events.push(Event::new(
        |t, y: &State| takeoff_event_value(jumper, &last_rhs, t, y),
        Direction::Falling,
        false,
    ));
    push_limit_events(&mut events, &limits);
    let mut ode = JumperOde::recording(jumper, &last_rhs);
    let output = Output::Times(output_times(duration, options.output_step));
    let (outcome, steps) = integrate(
        jumper,
        &mut ode,
        y0,
        options,
        radau_config(options),
        output,
        &mut events,
    )?;
    drop(events);
    match outcome {
        Ok(solution) => Ok(result_of(jumper, options, &limits, &solution, steps)),
        Err(failure) => {
            let partial = result_of(jumper, options, &limits, &failure.partial, None);
            Err(SimError {
                kind: failure_kind(failure.kind, ode.nonfinite),
                t: failure.t,
                partial: Some(Box::new(partial)),
            })
        }
    }
}

/// One event per joint limit, after the take-off event (the summary's
/// order), on any state whose first components are the joint angles.
pub fn push_limit_events<'a, const N: usize>(
    events: &mut Vec<Event<'a, Const<N>>>,
    limits: &'a [summary::LimitCheck],
) {
    for check in limits {
        let check = *check;
        events.push(Event::new(
            move |_t, y: &SVector<f64, N>| check.margin(y[check.joint]),
            Direction::Falling,
            false,
        ));
    }
}

/// The whole-duration solve of [`simulate_jumper`], for any state whose
/// first [`NY`] components are the jumper's: Radau with `config` (and its
/// step record when `options` ask for one), or the other integrators
/// through `solve_ivp`, with the tolerances of [`integrator_options_for`].
/// An unusable Radau configuration is an error at t = 0.
pub fn integrate<const N: usize, P: OdeProblem<Const<N>>>(
    jumper: &Jumper,
    ode: &mut P,
    y0: SVector<f64, N>,
    options: &SimOptions,
    config: RadauConfig,
    output: Output,
    events: &mut [Event<Const<N>>],
) -> Result<(Outcome<N>, Option<StepRecord>), SimError> {
    let integrator_options = integrator_options_for(jumper, options, N);
    let duration = jumper.duration();
    Ok(match options.integrator {
        Integrator::Radau => {
            let mut stepper =
                Radau5::with_config(ode, 0.0, y0, duration, &integrator_options, config)
                    .map_err(|kind| SimError::new(failure_kind(kind, None), 0.0))?;
            let outcome = integrators::solve(&mut stepper, ode, output, events);
            let steps = recorded(&stepper, options);
            (outcome, steps)
        }
        other => (
            solve_ivp(
                other.method(),
                ode,
                0.0,
                y0,
                duration,
                &integrator_options,
                output,
                events,
            ),
            None,
        ),
    })
}

/// A solve's result: the solution, or the failure with the part before it.
pub type Outcome<const N: usize> =
    Result<Solution<Const<N>>, integrators::SolveError<Solution<Const<N>>>>;

/// The samples at `times` (sorted, inside `[t0, t1]`) of the motion that
/// starts from the state `y0` at `t0`, and the state at `t1`: one piece of a
/// simulation, with the integrator and tolerances of `options` (Radau, BDF
/// or Dormand-Prince as in [`simulate_jumper`]) and no events. The
/// multiple-shooting optimizer ([`crate::optimize::shooting`]) integrates
/// the jump in such pieces. `None` when the integration fails, and for a
/// jumper with activation dynamics (its state is not eight numbers); the
/// steps with [`SimOptions::record_steps`].
pub fn simulate_span(
    jumper: &Jumper,
    (t0, y0): (f64, State),
    t1: f64,
    times: &[f64],
    options: &SimOptions,
) -> Option<(Vec<Sample>, State, Option<StepRecord>)> {
    if jumper.activation.is_some() {
        return None;
    }
    let integrator_options = integrator_options(jumper, options);
    let mut ode = JumperOde::new(jumper);
    let mut all = times.to_vec();
    if all.last() != Some(&t1) {
        all.push(t1);
    }
    let expected = all.len();
    let output = Output::Times(all);
    let mut events: [Event<Const<NY>>; 0] = [];
    let mut steps = None;
    let solution = match options.integrator {
        Integrator::Radau => {
            let config = radau_config(options);
            let mut stepper =
                Radau5::with_config(&mut ode, t0, y0, t1, &integrator_options, config).ok()?;
            let solution = integrators::solve(&mut stepper, &mut ode, output, &mut events).ok()?;
            steps = recorded(&stepper, options);
            solution
        }
        other => solve_ivp(
            other.method(),
            &mut ode,
            t0,
            y0,
            t1,
            &integrator_options,
            output,
            &mut events,
        )
        .ok()?,
    };
    let end = *solution.y.last()?;
    if solution.y.len() != expected || !end.iter().all(|v| v.is_finite()) {
        return None;
    }
    let samples = times
        .iter()
        .zip(&solution.y)
        .map(|(&t, y)| Sample::at(jumper, t, y))
        .collect();
    Some((samples, end, steps))
}

/// Samples and summary of a (possibly partial) solution.
fn result_of(
    jumper: &Jumper,
    options: &SimOptions,
    limits: &[summary::LimitCheck],
    solution: &Solution<Const<NY>>,
    steps: Option<StepRecord>,
) -> SimResult {
    let samples: Vec<Sample> = solution
        .t
        .iter()
        .zip(&solution.y)
        .map(|(&t, y)| Sample::at(jumper, t, y))
        .collect();
    result_of_samples(jumper, options, limits, samples, solution, steps)
}

/// The summary of `samples`, taken from `solution` (of any state size),
/// with its events and statistics.
pub fn result_of_samples<D: Dim>(
    jumper: &Jumper,
    options: &SimOptions,
    limits: &[summary::LimitCheck],
    samples: Vec<Sample>,
    solution: &Solution<D>,
    steps: Option<StepRecord>,
) -> SimResult
where
    DefaultAllocator: Allocator<D>,
{
    let events: Vec<(usize, f64)> = solution.events.iter().map(|h| (h.index, h.t)).collect();
    let summary = summary::summarize(jumper, &samples, &events, limits);
    SimResult {
        samples,
        summary,
        stats: IntegratorStats::new(options, &solution.stats),
        steps,
        model_series: None,
    }
}

/// Column names of [`write_csv`], in order (with an actuator model, its
/// series' names follow).
pub fn csv_header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for prefix in ["q", "u", "udot", "T", "Tp"] {
        for j in CURVES {
            h.push(format!("{prefix}_{j}"));
        }
    }
    h.extend(
        ["F_T", "F_N", "com_x", "H", "com_xdot", "Hdot"]
            .iter()
            .map(|s| s.to_string()),
    );
    for p in crate::eom::POINTS {
        h.push(format!("{p}_x"));
        h.push(format!("{p}_y"));
    }
    h
}

/// Writes the time series as CSV (SI units: s, rad, rad/s, N m, N, m):
/// angles `q_*`, speeds `u_*`, accelerations `udot_*`, actuator torques `T_*`,
/// passive torques `Tp_*`, ground forces, mass centre and point positions;
/// with an actuator model, then its series (with activation dynamics each
/// sample's excitations and activations, fractions;
/// [`crate::activation::csv_header`]).
pub fn write_csv(result: &SimResult, out: &mut impl Write) -> io::Result<()> {
    let mut header = csv_header();
    if let Some(series) = &result.model_series {
        header.extend(series.names.iter().cloned());
    }
    writeln!(out, "{}", header.join(","))?;
    let mut line = String::new();
    for (i, s) in result.samples.iter().enumerate() {
        line.clear();
        let mut push = |x: f64| {
            if !line.is_empty() {
                line.push(',');
            }
            // Shortest representation that round-trips.
            line.push_str(&format!("{x:?}"));
        };
        push(tidy_time(s.t));
        for v in [&s.q, &s.u, &s.udot, &s.actuator, &s.passive] {
            v.iter().for_each(|&x| push(x));
        }
        for x in [s.tangential_force, s.normal_force] {
            push(x);
        }
        s.com.iter().chain(&s.com_velocity).for_each(|&x| push(x));
        s.points.iter().flatten().for_each(|&x| push(x));
        if let Some(row) = result.model_series.as_ref().and_then(|m| m.row(i)) {
            row.iter().for_each(|&x| push(x));
        }
        writeln!(out, "{line}")?;
    }
    Ok(())
}

/// A sample time as the CSV prints it: rounded to the nanosecond when that
/// is within a few ulps (`i * step` gives 0.14400000000000002 for 144 ms),
/// else as it is.
fn tidy_time(t: f64) -> f64 {
    let tidy = (t * 1e9).round() / 1e9;
    if (tidy - t).abs() <= 4.0 * f64::EPSILON * t.abs() {
        tidy
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_times_print_as_the_decimals_they_are() {
        let times = output_times(0.5, 1e-3);
        assert_eq!(times.len(), 501);
        assert_eq!(times[500], 0.5);
        for (i, &t) in times.iter().enumerate() {
            // At most three decimals in the shortest round-trip form, as
            // the CSV prints it, and within a few ulps of i ms.
            let shown = tidy_time(t);
            assert!(format!("{shown:?}").len() <= 5, "{shown:?}");
            assert!((shown - t).abs() <= 4.0 * f64::EPSILON * t, "{t}");
            assert_eq!(format!("{shown}"), format!("{}", i as f64 / 1000.0));
        }
        // A time off the nanosecond grid is left as it is.
        assert_eq!(tidy_time(1.0 / 3.0), 1.0 / 3.0);
    }

    #[test]
    fn takeoff_event_value_is_the_normal_force_from_either_path() {
        // States along the example jump with both passive torques: with
        // recorded accelerations the event computes only the mass-centre
        // terms, without them it is `normal_force` (through `evaluate`).
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/settings/task7-ground-ligament.toml"
        );
        let jumper = Jumper::new(&Settings::load(path).unwrap()).unwrap();
        let r = simulate_jumper(&jumper, &SimOptions::default()).unwrap();
        let bw = r.summary.body_weight;
        let last = LastRhs::new(None);
        for s in r.samples.iter().step_by(25) {
            let mut y = State::zeros();
            y.fixed_rows_mut::<NQ>(0).copy_from_slice(&s.q);
            y.fixed_rows_mut::<NQ>(NQ).copy_from_slice(&s.u);
            let want = jumper.normal_force(s.t, &y);
            assert_eq!(want, s.normal_force);
            let fresh = takeoff_event_value(&jumper, &last, s.t, &y);
            assert_eq!(fresh, want, "t = {}", s.t);
            // Record a right-hand side at this state, as the integrator does.
            let mut ode = JumperOde::recording(&jumper, &last);
            let mut dy = State::zeros();
            ode.rhs(s.t, &y, &mut dy);
            let recorded = takeoff_event_value(&jumper, &last, s.t, &y);
            assert!(
                (recorded - want).abs() < 1e-12 * bw,
                "t = {}: {recorded} vs {want}",
                s.t
            );
            // The same state at another time is not the recorded point.
            let later = takeoff_event_value(&jumper, &last, s.t + 1e-3, &y);
            assert_eq!(later, jumper.normal_force(s.t + 1e-3, &y));
        }
    }
}
