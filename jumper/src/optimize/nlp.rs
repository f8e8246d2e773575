//! The jump as a nonlinear program for [`super::sqp`]: the objective and
//! the constraint rows of one simulation (or of one prescribed path, in
//! [`super::guess`]).
//!
//! Every row is `<= 0` when satisfied, in the scaled units of
//! [`super::problem`]'s violation measure (10 N, 10 N m, 1 degree), and aims
//! at `MARGIN` times the tolerance, so that a converged point is feasible
//! with room for the part of the constraint between samples.

use std::sync::Mutex;

use nalgebra::DVector;

use super::OptimizeSettings;
use super::problem::{Problem, sim_options};
use super::sqp::{self, Linearization, Response, SqpOptions};
use crate::passive;
use crate::settings::CURVES;
use crate::simulate::{self, SimOptions, StepRecord};
use crate::summary::{self, LimitCheck, LimitKind};

/// Constraint groups (the SQP's penalty takes the largest row of each).
pub const GROUP_ENVELOPE: usize = 0;
pub const GROUP_PULL: usize = 1;
pub const GROUP_FRICTION: usize = 2;
pub const GROUP_JOINTS: usize = 3;
pub const GROUP_FINAL_NORMAL: usize = 4;
pub const GROUP_FINAL_TANGENTIAL: usize = 5;
/// Nodes held at given values (the task-9 homotopy, [`super::Optimizer`]).
pub const GROUP_LOCKED: usize = 6;
/// Continuity of a multiple-shooting jump at its piece boundaries ([`super::shooting`]).
pub const GROUP_DEFECT: usize = 7;
pub const GROUPS: usize = 8;

/// Share of each tolerance the rows aim at.
pub const MARGIN: f64 = 0.5;
/// Objective scale: 1 cm of height weighs like 10 N of violation.
pub const HEIGHT_SCALE: f64 = 0.01;
const FORCE_SCALE: f64 = 10.0;
const TORQUE_SCALE: f64 = 10.0;
const ANGLE_SCALE_DEG: f64 = 1.0;

/// Builds the rows of one sample after another, and their groups.
pub struct Rows<'a> {
    config: &'a OptimizeSettings,
    checks: &'a [LimitCheck],
    pub values: Vec<f64>,
    pub groups: Vec<usize>,
    /// The SQP's near-duplicate key of each row ([`super::sqp::SqpOptions::row_key`]).
    pub keys: Vec<usize>,
    samples: usize,
    in_sample: usize,
    window: usize,
    floor: Option<FloorClearance>,
}

/// A gap the heel keeps above the floor: the toe's `toe <= 0` row becomes
/// `toe <= -clearance(t)`.
///
/// With the ground torque on, the search stages run on the problem with it
/// off and without the gap ([`super::Optimizer`]; the gap comes in at the
/// closing stage, session 9), whose optimum lets the heel graze the floor
/// inside the angle tolerance (the no-passive optimum touches it twice, at
/// +4e-5 rad). With the ground torque on, each graze meets the floor's
/// damper (300 N m s/rad times the heel's speed: about 20 N m for a few
/// milliseconds), and the unstable squat grows that into another jump: the
/// search's answer is not a jump of the real problem. With a gap, the heel
/// never reaches the floor, and the ground-off and ground-on simulations
/// are the same. The gap grows as `(t / ramp)^2` from zero, as a heel
/// lifting from rest does, since the foot starts flat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorClearance {
    /// The gap, degrees of toe rotation.
    pub angle_deg: f64,
    /// The time by which the whole gap is reached, s.
    pub ramp: f64,
}

impl FloorClearance {
    /// Default gap: 0.02 degrees (3.5e-4 rad, 0.07 mm at a 0.2 m heel),
    /// eight times the rows' aim inside the angle tolerance, and far above
    /// the simulation's error; reached 20 ms after the start, when a heel
    /// lifting at the no-passive optimum's 35 rad/s^2 is 7e-3 rad up.
    pub const DEFAULT: FloorClearance = FloorClearance {
        angle_deg: 0.02,
        ramp: 0.02,
    };

    /// The gap at time `t`, degrees.
    pub fn at(&self, t: f64) -> f64 {
        let r = (t / self.ramp).clamp(0.0, 1.0);
        self.angle_deg * r * r
    }
}

/// Samples per window of near-duplicate rows (10 ms at the 1 ms output step).
pub const WINDOW: usize = 10;
/// Rows per sample at most (for the keys).
const ROWS_PER_SAMPLE: usize = 64;
/// Keys of the rows outside the samples start here.
const SINGLE_KEYS: usize = 1 << 40;

impl<'a> Rows<'a> {
    pub fn new(config: &'a OptimizeSettings, checks: &'a [LimitCheck]) -> Self {
        Rows {
            config,
            checks,
            values: Vec::new(),
            groups: Vec::new(),
            keys: Vec::new(),
            samples: 0,
            in_sample: usize::MAX,
            window: WINDOW,
            floor: None,
        }
    }

    /// Rows whose toe limit keeps the heel `floor` above the floor.
    pub fn with_floor_clearance(mut self, floor: Option<FloorClearance>) -> Self {
        self.floor = floor;
        self
    }

    /// Rows whose near-duplicate windows span `window` samples.
    pub fn with_window(mut self, window: usize) -> Self {
        self.window = window.max(1);
        self
    }

    fn push(&mut self, group: usize, value: f64) {
        let key = if self.in_sample == usize::MAX {
            SINGLE_KEYS + self.values.len()
        } else {
            self.in_sample += 1;
            (self.samples / self.window) * ROWS_PER_SAMPLE + self.in_sample
        };
        self.values
            .push(if value.is_nan() { f64::INFINITY } else { value });
        self.groups.push(group);
        self.keys.push(key);
    }

    /// The path constraints at time `t`: envelope (both sides, every
    /// joint), no pull, friction cone, joint ranges.
    pub fn sample(
        &mut self,
        t: f64,
        q: &[f64; 4],
        u: &[f64; 4],
        torque: &[f64; 4],
        force: (f64, f64),
    ) {
        self.in_sample = 0;
        let c = self.config;
        let tol_t = MARGIN * c.torque_tolerance;
        let tol_f = MARGIN * c.force_tolerance;
        for j in 0..CURVES.len() {
            let (lo, hi) = c.envelope.limits(j, u[j]);
            self.push(GROUP_ENVELOPE, (torque[j] - hi - tol_t) / TORQUE_SCALE);
            self.push(GROUP_ENVELOPE, (lo - torque[j] - tol_t) / TORQUE_SCALE);
        }
        let (ft, fnormal) = force;
        self.push(GROUP_PULL, (-fnormal - tol_f) / FORCE_SCALE);
        if c.friction {
            let mu = c.friction_coefficient;
            self.push(GROUP_FRICTION, (ft - mu * fnormal - tol_f) / FORCE_SCALE);
            self.push(GROUP_FRICTION, (-ft - mu * fnormal - tol_f) / FORCE_SCALE);
        }
        let tol_a = MARGIN * c.angle_tolerance_deg;
        for check in self.checks {
            let past = (check.limit - q[check.joint]).to_degrees();
            let mut past = match check.kind {
                LimitKind::Hyperextension => past,
                LimitKind::Hyperflexion => -past,
            };
            if let (Some(floor), passive::TOE, LimitKind::Hyperflexion) =
                (self.floor, check.joint, check.kind)
            {
                past += floor.at(t);
            }
            self.push(GROUP_JOINTS, (past - tol_a) / ANGLE_SCALE_DEG);
        }
        self.in_sample = usize::MAX;
        self.samples += 1;
    }

    /// The take-off conditions at the final instant: `|F_N|, |F_T| <= tol`.
    pub fn takeoff(&mut self, force: (f64, f64)) {
        let tol = MARGIN * self.config.final_force_tolerance;
        let (ft, fnormal) = force;
        self.push(GROUP_FINAL_NORMAL, (fnormal - tol) / FORCE_SCALE);
        self.push(GROUP_FINAL_NORMAL, (-fnormal - tol) / FORCE_SCALE);
        self.push(GROUP_FINAL_TANGENTIAL, (ft - tol) / FORCE_SCALE);
        self.push(GROUP_FINAL_TANGENTIAL, (-ft - tol) / FORCE_SCALE);
    }

    /// `|defect| <= tolerance` (scaled units) of a multiple-shooting state.
    pub fn defect(&mut self, defect: f64, tolerance: f64) {
        self.push(GROUP_DEFECT, defect - tolerance);
        self.push(GROUP_DEFECT, -defect - tolerance);
    }

    /// `|x - target| <= tolerance` (scaled units of `x`).
    pub fn locked(&mut self, x: f64, target: f64, tolerance: f64) {
        self.push(GROUP_LOCKED, (x - target - tolerance) / tolerance);
        self.push(GROUP_LOCKED, (target - x - tolerance) / tolerance);
    }
}

/// Nodes of a problem held at targets (scaled units): `(index, target)`.
pub type Targets = [(usize, f64)];

/// Tolerance of a held node in the homotopy, scaled units (0.1 N m at T0 = 500 N m).
pub const LOCKED_TOLERANCE: f64 = 2e-4;

/// Simulates the point `x` of `problem` (exactly `jumper simulate`'s run)
/// and fills the constraint rows from its samples, its take-off and the held
/// nodes; `finish` turns them into the answer. `None` when the simulation
/// fails.
fn with_rows<R>(
    problem: &Problem,
    x: &DVector<f64>,
    targets: &Targets,
    options: &SimOptions,
    finish: impl FnOnce(&simulate::SimResult, Rows<'_>) -> Option<R>,
) -> Option<R> {
    let settings = problem.decode(x);
    let result = simulate::simulate(&settings, options).ok()?;
    let checks = watched_limits(&settings.passive.model(), problem.floor);
    let mut rows = Rows::new(&problem.config, &checks).with_floor_clearance(problem.floor);
    for s in &result.samples {
        rows.sample(
            s.t,
            &s.q,
            &s.u,
            &s.actuator,
            (s.tangential_force, s.normal_force),
        );
    }
    let last = result.samples.last()?;
    rows.takeoff((last.tangential_force, last.normal_force));
    for &(i, target) in targets {
        rows.locked(x[i], target, LOCKED_TOLERANCE);
    }
    finish(&result, rows)
}

/// The limits the rows watch: those of `passive`, and with a floor gap the
/// toe's `toe <= 0` too (which the ground torque alone does not watch).
fn watched_limits(passive: &passive::Passive, floor: Option<FloorClearance>) -> Vec<LimitCheck> {
    let watched = match floor {
        Some(_) => passive::Passive {
            ground: None,
            ..*passive
        },
        None => *passive,
    };
    summary::limit_checks(&watched)
}

/// The objective and rows of the point `x` of `problem`, by one simulation
/// (exactly `jumper simulate`'s). `None` when the simulation fails.
pub fn simulated(problem: &Problem, x: &DVector<f64>, targets: &Targets) -> Option<Response> {
    simulated_with(problem, x, targets, &sim_options()).map(|(r, _)| r)
}

/// [`simulated`] with the simulation options `options`, and the recorded
/// steps if `options` asked for them.
fn simulated_with(
    problem: &Problem,
    x: &DVector<f64>,
    targets: &Targets,
    options: &SimOptions,
) -> Option<(Response, Option<StepRecord>)> {
    with_rows(problem, x, targets, options, |result, rows| {
        let height = result.summary.max_jump_height;
        height.is_finite().then(|| {
            let response = Response {
                objective: -height / HEIGHT_SCALE,
                constraints: rows.values,
            };
            (response, result.steps.clone())
        })
    })
}

/// [`simulated`] for the SQP with internal numerical differentiation
/// (Bock 1981). Differences of two adaptive runs carry the noise of their
/// different step sequences (`F_N(tf)` scatters by about 1e-4 N: NOTES.md,
/// session 5), divided by the difference step in the derivatives, and
/// against the model's predicted decrease in the ratio test. So
/// [`Self::derivatives`] simulates the point once more, recording Radau's
/// steps, and replays them for every perturbed point, and
/// [`Self::near`] evaluates trial points by the same replay: the SQP then
/// sees one smooth function near each iterate. Each accepted point is
/// simulated afresh (adaptively) by the next derivatives, so every
/// iterate's value is a real simulation.
pub struct Replayed<'a> {
    problem: &'a Problem,
    targets: &'a Targets,
    /// The steps of the last point the derivatives were taken at.
    steps: Mutex<Option<StepRecord>>,
}

impl<'a> Replayed<'a> {
    pub fn new(problem: &'a Problem, targets: &'a Targets) -> Self {
        Replayed {
            problem,
            targets,
            steps: Mutex::new(None),
        }
    }

    /// [`simulated`] replaying `steps`.
    fn replay(&self, x: &DVector<f64>, steps: Option<StepRecord>) -> Option<Response> {
        let options = SimOptions {
            replay: steps,
            ..sim_options()
        };
        simulated_with(self.problem, x, self.targets, &options).map(|(r, _)| r)
    }

    /// Forward-difference gradient and Jacobian at `x`, and the response at
    /// `x` of the recording run.
    pub fn derivatives(&self, x: &DVector<f64>, options: &SqpOptions) -> Option<Linearization> {
        let recording = SimOptions {
            record_steps: true,
            ..sim_options()
        };
        let (base, steps) = simulated_with(self.problem, x, self.targets, &recording)?;
        if let Ok(mut last) = self.steps.lock() {
            last.clone_from(&steps);
        }
        let f = |xp: &DVector<f64>| self.replay(xp, steps.clone());
        let (g, jac) = sqp::forward_differences(&f, x, &base, options)?;
        Some((g, jac, Some(base)))
    }

    /// A trial point near the last point of [`Self::derivatives`], by the
    /// replay of its steps (adaptively if the replay fails).
    pub fn near(&self, x: &DVector<f64>) -> Option<Response> {
        let steps = self.steps.lock().ok().and_then(|s| s.clone());
        match steps {
            Some(steps) => self
                .replay(x, Some(steps))
                .or_else(|| simulated(self.problem, x, self.targets)),
            None => simulated(self.problem, x, self.targets),
        }
    }
}

/// The group of every row of [`simulated`] (the layout does not depend on `x`).
pub fn simulated_groups(
    problem: &Problem,
    x: &DVector<f64>,
    targets: &Targets,
) -> Option<(Vec<usize>, Vec<usize>)> {
    with_rows(problem, x, targets, &sim_options(), |_, rows| {
        Some((rows.groups, rows.keys))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passive::Passive;

    /// The toe row of one sample at time `t` with the toe at `q_toe` rad
    /// (every other joint mid-range, no torque, standing force).
    fn toe_row(floor: Option<FloorClearance>, t: f64, q_toe: f64) -> f64 {
        let config = OptimizeSettings::default();
        let checks = summary::limit_checks(&Passive::NONE);
        let toe = checks
            .iter()
            .position(|c| c.joint == passive::TOE && c.kind == LimitKind::Hyperflexion)
            .expect("the ground-off problem watches toe <= 0");
        let mut rows = Rows::new(&config, &checks).with_floor_clearance(floor);
        let q = [q_toe, 0.5, 1.0, 1.0];
        rows.sample(t, &q, &[0.0; 4], &[0.0; 4], (0.0, 800.0));
        // The joint rows come last in a sample, in `checks` order.
        let first_joint = rows.values.len() - checks.len();
        rows.values[first_joint + toe]
    }

    #[test]
    fn floor_clearance_keeps_the_heel_off_the_floor() {
        let floor = FloorClearance::DEFAULT;
        let gap = floor.angle_deg.to_radians();
        let late = 2.0 * floor.ramp;
        // Without a gap, a heel on the floor (toe = 0) is inside the limit.
        assert!(toe_row(None, late, 0.0) <= 0.0);
        // With one, it is not, once the gap has grown ...
        assert!(toe_row(Some(floor), late, 0.0) > 0.0);
        assert!(toe_row(Some(floor), late, -0.5 * gap) > 0.0);
        // ... while a heel the whole gap up is inside again.
        assert!(toe_row(Some(floor), late, -1.01 * gap) <= 0.0);
        // At the start the foot is flat, and the gap is zero.
        assert_eq!(
            toe_row(Some(floor), 0.0, 0.0),
            toe_row(None, 0.0, 0.0),
            "no gap at t = 0"
        );
        // It grows as t^2: at half the ramp, a quarter of the gap (the
        // rows are in degrees).
        let half = 0.5 * floor.ramp;
        let shift = toe_row(Some(floor), half, -gap) - toe_row(None, half, -gap);
        assert!((shift * ANGLE_SCALE_DEG - 0.25 * floor.angle_deg).abs() < 1e-12);
    }
}
