//! Actuator models with states of their own, between the settings file's
//! curves and the joints: activation dynamics ([`crate::activation`], seed
//! Eq. 3), a first-order lag (`examples/lagged_torques.rs`), or Hill-type
//! muscles (seed Eq. 2, with fibre lengths as states).
//!
//! The state is `y = (q, u, s)`: the jumper's eight numbers
//! ([`crate::simulate::State`]), then the model's own `N - NY`. A model
//! gives two things, the joint torques `T(t, q, u, s)` and its states'
//! rates `s' = f(t, q, u, s)`; the jumper adds its passive torques and
//! solves the generated equations for `u'`:
//!
//! `q' = u`,  `u' = M(q)^-1 (B (T + T_p(q, u)) - c(q, u) - g(q))`,  `s' = f`.
//!
//! [`simulate_actuated`] integrates that with the lab's integrators,
//! tolerances, take-off and joint-limit events and returns what
//! `jumper simulate` reports for the torque-driven jumper (samples,
//! summary, statistics, the part before a failure), with the model's own
//! series beside the samples ([`ModelSeries`]: CSV columns). A new model
//! is one `impl ActuatorModel<N>`; nothing else in the lab changes.

use integrators::{Direction, Event, OdeProblem, Output, RadauConfig, Solution};
use nalgebra::{Const, SVector};

use crate::eom::NQ;
use crate::simulate::{self, Joints, Jumper, NY, NonFiniteTorque, Sample, SimError, State};
use crate::simulate::{SimErrorKind, SimOptions, SimResult};
use crate::summary;

/// An actuator model with `N - NY` states of its own after the jumper's
/// eight (`N` is the whole state's size, so that the simulation's state
/// type follows from the model).
///
/// `own` is always the model's part of the state, `N - NY` numbers in the
/// order of [`ActuatorModel::state_names`].
pub trait ActuatorModel<const N: usize> {
    /// Names of the model's own states, `N - NY` of them, e.g. `a_ext_knee`.
    fn state_names(&self) -> Vec<String>;

    /// The model's own states at t = 0, with the jumper at rest in its
    /// initial pose ([`Jumper::initial_state`]).
    fn initial_state(&self, jumper: &Jumper, own: &mut [f64]);

    /// The joint torques (N m, positive in extension, toe to hip) at time
    /// `t`, joint angles and speeds `qu = (q, u)`.
    fn torques(&self, jumper: &Jumper, t: f64, qu: (&Joints, &Joints), own: &[f64]) -> Joints;

    /// The rates of the model's own states, `rates[i] = d own[i] / dt`.
    fn rates(
        &self,
        jumper: &Jumper,
        t: f64,
        qu: (&Joints, &Joints),
        own: &[f64],
        rates: &mut [f64],
    );

    /// Times where the right-hand side has a kink (a control saturates, a
    /// curve changes sign): Radau ends its steps there
    /// ([`RadauConfig::breakpoints`]), instead of rejecting steps across
    /// them. None by default.
    fn breakpoints(&self, _jumper: &Jumper) -> Vec<f64> {
        Vec::new()
    }

    /// Names of what each output sample reports of the model (the CSV's
    /// extra columns); by default its states.
    fn series_names(&self) -> Vec<String> {
        self.state_names()
    }

    /// Appends the model's series at one output sample (time `t`, joint
    /// angles and speeds `qu`) to `out`, in the order of
    /// [`ActuatorModel::series_names`] (a muscle's force or fibre velocity
    /// needs `q` and `u`); by default its states.
    fn series(
        &self,
        _jumper: &Jumper,
        _t: f64,
        _qu: (&Joints, &Joints),
        own: &[f64],
        out: &mut Vec<f64>,
    ) {
        out.extend_from_slice(own);
    }
}

/// A model's own series at the output samples: one row per sample, in
/// the order of `names`, stored row after row (one allocation for the run,
/// not one per sample).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSeries {
    pub names: Vec<String>,
    values: Vec<f64>,
}

impl ModelSeries {
    /// The series of `names`, no rows yet.
    pub fn new(names: Vec<String>) -> Self {
        ModelSeries {
            names,
            values: Vec::new(),
        }
    }

    /// Number of rows (samples).
    pub fn len(&self) -> usize {
        self.values.len().checked_div(self.names.len()).unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends a row: one value per name (a short row is padded with NaN,
    /// a long one cut).
    pub fn push_row(&mut self, row: &[f64]) {
        let end = self.values.len() + self.names.len();
        self.values.extend_from_slice(row);
        self.values.resize(end, f64::NAN);
    }

    /// Row `i` (sample `i`), one value per name.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        let width = self.names.len();
        (i < self.len()).then(|| &self.values[i * width..(i + 1) * width])
    }

    /// Every row in order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.values.chunks_exact(self.names.len().max(1))
    }

    /// The column called `name`, one value per sample.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.names.iter().position(|n| n == name)?;
        Some(self.rows().map(|r| r[k]).collect())
    }
}

/// The jumper driven by an actuator model, as an ODE problem for the
/// integrators. Records the first non-finite torque it meets, to explain a
/// failed integration.
pub struct Actuated<'a, A, const N: usize> {
    pub jumper: &'a Jumper,
    pub model: &'a A,
    nonfinite: Option<NonFiniteTorque>,
}

impl<'a, A: ActuatorModel<N>, const N: usize> Actuated<'a, A, N> {
    /// The ODE of `jumper` driven by `model`; an error if the state is
    /// smaller than the jumper's or the model names other than `N - NY`
    /// states.
    pub fn new(jumper: &'a Jumper, model: &'a A) -> Result<Self, SimError> {
        let invalid = |m: String| SimError::new(SimErrorKind::InvalidOptions(m), 0.0);
        let Some(own) = N.checked_sub(NY) else {
            return Err(invalid(format!(
                "an actuator model's state of {N} numbers has no room for the jumper's {NY}"
            )));
        };
        let names = model.state_names().len();
        if names != own {
            return Err(invalid(format!(
                "the actuator model names {names} states of its own, but its state has {own} \
                 after the jumper's {NY}"
            )));
        }
        Ok(Actuated {
            jumper,
            model,
            nonfinite: None,
        })
    }

    /// The initial state: the jumper at rest in its pose, then the model's.
    pub fn initial_state(&self) -> SVector<f64, N> {
        let mut y = SVector::<f64, N>::zeros();
        y.fixed_rows_mut::<NY>(0)
            .copy_from(&self.jumper.initial_state());
        self.model
            .initial_state(self.jumper, &mut y.as_mut_slice()[NY..]);
        y
    }

    /// The joint torques of the model at `(t, y)`.
    pub fn torques(&self, t: f64, y: &SVector<f64, N>) -> Joints {
        let (q, u) = simulate::split(&skeleton(y));
        self.model.torques(self.jumper, t, (&q, &u), own(y))
    }

    /// The first torque that was not finite in a right-hand side so far.
    pub fn nonfinite(&self) -> Option<NonFiniteTorque> {
        self.nonfinite
    }
}

/// The jumper's part of a state (q, then u); `N >= NY`, as
/// [`Actuated::new`] checks.
pub fn skeleton<const N: usize>(y: &SVector<f64, N>) -> State {
    y.fixed_rows::<NY>(0).into_owned()
}

/// The model's part of a state (empty if the state has no room for one).
pub fn own<const N: usize>(y: &SVector<f64, N>) -> &[f64] {
    y.as_slice().get(NY..).unwrap_or(&[])
}

impl<A: ActuatorModel<N>, const N: usize> OdeProblem<Const<N>> for Actuated<'_, A, N> {
    fn dim(&self) -> Const<N> {
        Const
    }

    fn rhs(&mut self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        let (q, u) = simulate::split(&skeleton(y));
        let torques = self.model.torques(self.jumper, t, (&q, &u), own(y));
        let udot = self.jumper.accelerations_under(&q, &u, &torques);
        dy.fixed_rows_mut::<NQ>(0).copy_from(&u);
        dy.fixed_rows_mut::<NQ>(NQ).copy_from(&udot);
        self.model.rates(
            self.jumper,
            t,
            (&q, &u),
            own(y),
            &mut dy.as_mut_slice()[NY..],
        );
        if self.nonfinite.is_none() && !udot.iter().all(|x| x.is_finite()) {
            let passive = self.jumper.passive_torques(&q, &u);
            self.nonfinite = simulate::first_nonfinite(t, &torques, &passive);
        }
    }
}

/// Simulates `jumper` driven by `model` over its duration: the lab's
/// samples at the output step, summary, take-off and joint-limit events,
/// as [`simulate::simulate_jumper`] gives for the torque-driven jumper, with
/// the model's torques as each sample's actuator torques and the model's
/// series in [`SimResult::model_series`]. The integrator and tolerances of
/// `options` (the toe's tighter tolerance with the ground torque); Radau
/// with the lab's Jacobian reuse and second-order structure (`q' = u`), and
/// steps that end on the model's breakpoints. A failure keeps the samples
/// before it. No step record or replay (the SQP's replayed differences are
/// for the eight-state jumper). Settings with an `[activation]` table are
/// refused: that is an actuator model of its own.
pub fn simulate_actuated<A: ActuatorModel<N>, const N: usize>(
    jumper: &Jumper,
    model: &A,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    if jumper.activation().is_some() {
        // Two actuator models at once: the table's would be ignored.
        return Err(SimError::new(
            SimErrorKind::InvalidSettings(
                "the settings have an [activation] table, but another actuator model drives \
                 the joints: remove the table (or simulate the file as it is)"
                    .into(),
            ),
            0.0,
        ));
    }
    drive(jumper, model, options)
}

/// [`simulate_actuated`] whatever the settings' own actuator model
/// (activation dynamics drive the joints this way themselves).
pub(crate) fn drive<A: ActuatorModel<N>, const N: usize>(
    jumper: &Jumper,
    model: &A,
    options: &SimOptions,
) -> Result<SimResult, SimError> {
    let duration = jumper.duration();
    simulate::check_options(options, duration)?;
    if options.record_steps || options.replay.is_some() {
        return Err(SimError::new(
            SimErrorKind::InvalidOptions(
                "step record and replay are for the torque-driven jumper, not with an \
                 actuator model's states"
                    .into(),
            ),
            0.0,
        ));
    }
    let mut ode = Actuated::new(jumper, model)?;
    let y0 = ode.initial_state();
    let radau = RadauConfig {
        breakpoints: model.breakpoints(jumper).into(),
        ..simulate::radau_structure()
    };
    let limits = summary::limit_checks(jumper.passive());
    // Event 0 is the take-off, then the joint limits, as the summary expects.
    let mut events = Vec::with_capacity(1 + limits.len());
    events.push(Event::new(
        |t, y: &SVector<f64, N>| {
            let skeleton = skeleton(y);
            let (q, u) = simulate::split(&skeleton);
            let torques = model.torques(jumper, t, (&q, &u), own(y));
            jumper.normal_force_under(&skeleton, &torques)
        },
        Direction::Falling,
        false,
    ));
    simulate::push_limit_events(&mut events, &limits);
    let output = Output::Times(simulate::output_times(duration, options.output_step));
    let (outcome, _) =
        simulate::integrate(jumper, &mut ode, y0, options, radau, output, &mut events)?;
    drop(events);
    match outcome {
        Ok(solution) => Ok(result_of(&ode, options, &limits, &solution)),
        Err(failure) => {
            let kind = simulate::failure_kind(failure.kind, ode.nonfinite);
            let mut error = SimError::new(kind, failure.t);
            error.partial = Some(Box::new(result_of(
                &ode,
                options,
                &limits,
                &failure.partial,
            )));
            Err(error)
        }
    }
}

/// The lab's samples and summary of a (possibly partial) solution, with the
/// model's series.
fn result_of<A: ActuatorModel<N>, const N: usize>(
    ode: &Actuated<A, N>,
    options: &SimOptions,
    limits: &[summary::LimitCheck],
    solution: &Solution<Const<N>>,
) -> SimResult {
    let (jumper, model) = (ode.jumper, ode.model);
    let at = solution.t.iter().copied().zip(&solution.y);
    let samples = at
        .clone()
        .map(|(t, y)| Sample::under(jumper, t, &skeleton(y), ode.torques(t, y)))
        .collect();
    let mut series = ModelSeries::new(model.series_names());
    let width = series.names.len();
    series.values.reserve(width * solution.t.len());
    for (i, (t, y)) in at.enumerate() {
        let (q, u) = simulate::split(&skeleton(y));
        model.series(jumper, t, (&q, &u), own(y), &mut series.values);
        // One value per name, whatever the model wrote (a shortfall is NaN).
        series.values.resize(width * (i + 1), f64::NAN);
    }
    SimResult {
        model_series: Some(series),
        ..simulate::result_of_samples(jumper, options, limits, samples, solution, None)
    }
}
