//! The optimization problem: which numbers of a settings file are free, how
//! they are scaled, and how a candidate is scored (jump height and
//! constraint violations of one simulation).

use nalgebra::DVector;
use serde::Serialize;

use super::OptimizeSettings;
use super::nlp::FloorClearance;
use crate::settings::{CURVES, NODES, Settings};
use crate::simulate::{self, Sample, SimOptions, SimResult};
use crate::summary::{self, Summary};

/// One free number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Variable {
    /// Node `node` of curve `curve` (0 toe, 1 ankle, 2 knee, 3 hip).
    Node { curve: usize, node: usize },
    /// The initial angle of joint 1 (ankle), 2 (knee) or 3 (hip).
    Pose { joint: usize },
    /// The controls' duration.
    Duration,
}

/// The free numbers of a settings file, with the scaling of the search
/// space: `x = value / scale`, inside `[lower, upper]` (scaled).
#[derive(Debug, Clone)]
pub struct Problem {
    pub base: Settings,
    pub config: OptimizeSettings,
    pub variables: Vec<Variable>,
    scale: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// A gap the heel keeps above the floor in this problem's rows (with
    /// the ground torque on: the closing and single-shooting stages and
    /// the homotopy), or `None`.
    pub floor: Option<FloorClearance>,
}

/// Scale of a pose variable, degrees.
const POSE_SCALE_DEG: f64 = 30.0;
/// Scale of the duration, s.
const DURATION_SCALE: f64 = 0.1;

impl Problem {
    /// The problem of `base` (its locked numbers stay as they are) under
    /// `config` (validated by the caller).
    pub fn new(base: &Settings, config: &OptimizeSettings) -> Self {
        let env = &config.envelope;
        // Under activation dynamics a node reaches as far as its generator's
        // maximum at rest: beyond it the excitation saturates, and the
        // height stops depending on the node.
        let activated = base
            .activation
            .map(|a| a.peaks(&super::envelope::of_settings(base).0).isometric());
        let mut variables = Vec::new();
        let mut scale = Vec::new();
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        for (curve, name) in CURVES.iter().enumerate() {
            if !config.free_curves.iter().any(|c| c == name) {
                continue;
            }
            let t0 = env.joints()[curve].extension_t0;
            let (ext, flex) = match activated {
                Some((ext, flex)) => (ext[curve], flex[curve]),
                None => env.peak(curve),
            };
            for node in 0..NODES {
                if let Some(nodes) = &config.free_nodes
                    && !nodes.contains(&node)
                {
                    continue;
                }
                variables.push(Variable::Node { curve, node });
                scale.push(t0);
                lower.push(-flex / t0);
                upper.push(ext / t0);
            }
        }
        if config.free_pose {
            for joint in 1..4 {
                let r = summary::JOINT_RANGES[joint];
                variables.push(Variable::Pose { joint });
                scale.push(POSE_SCALE_DEG);
                lower.push(r.extension_deg / POSE_SCALE_DEG);
                upper.push(r.flexion_deg / POSE_SCALE_DEG);
            }
        }
        if config.free_duration {
            variables.push(Variable::Duration);
            scale.push(DURATION_SCALE);
            lower.push(config.duration_min / DURATION_SCALE);
            upper.push(config.duration_max / DURATION_SCALE);
        }
        Problem {
            base: base.clone(),
            config: config.clone(),
            variables,
            scale,
            lower,
            upper,
            floor: None,
        }
    }

    /// The problem whose rows keep the heel `floor` above the floor
    /// ([`FloorClearance`]; `None`: as the settings say).
    pub fn with_floor_clearance(mut self, floor: Option<FloorClearance>) -> Self {
        self.floor = floor;
        self
    }

    pub fn dim(&self) -> usize {
        self.variables.len()
    }

    /// The scaled bounds `(lower, upper)` of the free numbers.
    pub fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
        (
            DVector::from_column_slice(&self.lower),
            DVector::from_column_slice(&self.upper),
        )
    }

    /// The scale of free number `i` (`x = value / scale`).
    pub fn scale(&self, i: usize) -> f64 {
        self.scale[i]
    }

    fn value(settings: &Settings, v: Variable) -> f64 {
        match v {
            Variable::Node { curve, node } => settings.controls.curves()[curve][node],
            Variable::Pose { joint: 1 } => settings.pose.ankle,
            Variable::Pose { joint: 2 } => settings.pose.knee,
            Variable::Pose { .. } => settings.pose.hip,
            Variable::Duration => settings.controls.duration,
        }
    }

    /// The scaled free numbers of `settings`, clamped into the bounds.
    pub fn encode(&self, settings: &Settings) -> DVector<f64> {
        DVector::from_fn(self.dim(), |i, _| {
            (Self::value(settings, self.variables[i]) / self.scale[i])
                .clamp(self.lower[i], self.upper[i])
        })
    }

    /// `x` clamped into the bounds, and the squared distance clamped away.
    pub fn clamp(&self, x: &DVector<f64>) -> (DVector<f64>, f64) {
        let mut distance = 0.0;
        let clamped = DVector::from_fn(self.dim(), |i, _| {
            let v = if x[i].is_finite() { x[i] } else { 0.0 };
            let c = v.clamp(self.lower[i], self.upper[i]);
            distance += (v - c) * (v - c);
            c
        });
        (clamped, distance)
    }

    /// The settings of the (clamped) point `x`: the base with the free
    /// numbers replaced.
    pub fn decode(&self, x: &DVector<f64>) -> Settings {
        let mut s = self.base.clone();
        for (i, &v) in self.variables.iter().enumerate() {
            let value = x[i].clamp(self.lower[i], self.upper[i]) * self.scale[i];
            match v {
                Variable::Node { curve, node } => s.controls.curves_mut()[curve][node] = value,
                Variable::Pose { joint: 1 } => s.pose.ankle = value,
                Variable::Pose { joint: 2 } => s.pose.knee = value,
                Variable::Pose { .. } => s.pose.hip = value,
                Variable::Duration => s.controls.duration = value,
            }
        }
        s
    }
}

/// How far a simulated jump is outside each constraint, in the constraint's
/// own units; 0 means satisfied exactly. A simulation that failed has
/// `simulation_failed` set and the others computed on what was integrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Violations {
    /// Largest torque outside the torque-angular-velocity envelope, N m.
    pub envelope: f64,
    /// The joint and time of `envelope` (when positive).
    pub envelope_joint: Option<&'static str>,
    pub envelope_time: f64,
    /// Largest pull on the ground, `max(-F_N)`, N.
    pub normal_force: f64,
    /// Largest `|F_T| - mu F_N`, N (0 with friction off).
    pub friction: f64,
    /// `|F_N(tf)|`, N.
    pub final_normal_force: f64,
    /// `|F_T(tf)|`, N.
    pub final_tangential_force: f64,
    /// Largest angle outside the anatomical range, degrees.
    pub joint_range: f64,
    pub simulation_failed: bool,
    /// Time means (over the samples) of the path constraints' excess over
    /// their tolerances: envelope, pull, friction, joint range. They guide
    /// the search (a partial repair counts); feasibility is decided by the
    /// maxima above.
    #[serde(skip)]
    pub means: [f64; 4],
}

/// Scales that turn each violation into one dimensionless measure: 10 N, 10
/// N m and 1 degree count alike.
const FORCE_SCALE: f64 = 10.0;
const TORQUE_SCALE: f64 = 10.0;
const ANGLE_SCALE_DEG: f64 = 1.0;
/// Weight of the peaks of the path constraints in the measure (their time
/// means have weight 1).
const PEAK_WEIGHT: f64 = 0.1;
/// The measure of a failed simulation: worse than any finished one.
pub const FAILED_VIOLATION: f64 = 1e9;

impl Violations {
    /// The total violation beyond the tolerances (dimensionless, 0 when
    /// every constraint holds within its tolerance): the constraint measure
    /// the optimizer ranks by.
    pub fn measure(&self, c: &OptimizeSettings) -> f64 {
        if self.simulation_failed {
            return FAILED_VIOLATION;
        }
        let over = |v: f64, tol: f64, scale: f64| {
            if v.is_nan() {
                FAILED_VIOLATION
            } else {
                (v - tol).max(0.0) / scale
            }
        };
        let [m_env, m_pull, m_fric, m_joint] = self.means;
        PEAK_WEIGHT
            * (over(self.envelope, c.torque_tolerance, TORQUE_SCALE)
                + over(self.normal_force, c.force_tolerance, FORCE_SCALE)
                + over(self.friction, c.force_tolerance, FORCE_SCALE)
                + over(self.joint_range, c.angle_tolerance_deg, ANGLE_SCALE_DEG))
            + m_env / TORQUE_SCALE
            + m_pull / FORCE_SCALE
            + m_fric / FORCE_SCALE
            + m_joint / ANGLE_SCALE_DEG
            + over(
                self.final_normal_force,
                c.final_force_tolerance,
                FORCE_SCALE,
            )
            + over(
                self.final_tangential_force,
                c.final_force_tolerance,
                FORCE_SCALE,
            )
    }
}

/// One simulated candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    /// Seed Eq. 4, m above standing (NaN when the simulation failed).
    pub height: f64,
    pub violations: Violations,
    /// [`Violations::measure`]: 0 when feasible.
    pub violation: f64,
    /// The search's view of the jump (see [`assess_result`]): the height
    /// and violation measure of the jump cut at its first pull on the ground.
    pub search_height: f64,
    pub search_violation: f64,
    /// The summary of the simulation (of the partial result if it failed).
    pub summary: Option<Summary>,
    /// Why the simulation failed.
    pub error: Option<String>,
}

impl Assessment {
    pub fn feasible(&self) -> bool {
        self.violation == 0.0 && self.height.is_finite()
    }
}

/// The simulation options of the optimizer: exactly `jumper simulate`'s
/// defaults, so that simulating a saved optimum reproduces its height.
pub fn sim_options() -> SimOptions {
    SimOptions::default()
}

/// Simulates `settings` (as `jumper simulate` does) and scores the jump
/// against the constraints of `config`. Never panics; a failed simulation
/// is an infeasible assessment.
pub fn assess(settings: &Settings, config: &OptimizeSettings) -> Assessment {
    match simulate::simulate(settings, &sim_options()) {
        Ok(result) => assess_result(settings, config, &result, None),
        Err(e) => {
            let message = e.to_string();
            match e.partial {
                Some(p) => assess_result(settings, config, &p, Some(message)),
                None => Assessment {
                    height: f64::NAN,
                    violations: Violations {
                        simulation_failed: true,
                        ..Violations::default()
                    },
                    violation: FAILED_VIOLATION,
                    search_height: f64::NAN,
                    search_violation: FAILED_VIOLATION,
                    summary: None,
                    error: Some(message),
                },
            }
        }
    }
}

/// The path constraints and final conditions over `samples` (the final
/// conditions at the last of them).
fn scan(
    samples: &[Sample],
    config: &OptimizeSettings,
    checks: &[summary::LimitCheck],
) -> Violations {
    let env = &config.envelope;
    let mu = config.friction_coefficient;
    let mut v = Violations::default();
    let mut sums = [0.0; 4];
    for s in samples {
        let mut worst = [0.0_f64; 4];
        for (j, name) in CURVES.iter().enumerate() {
            let e = env.excess(j, s.u[j], s.actuator[j]);
            worst[0] = worst[0].max(e - config.torque_tolerance);
            if e > v.envelope {
                v.envelope = e;
                v.envelope_joint = Some(name);
                v.envelope_time = s.t;
            }
        }
        v.normal_force = v.normal_force.max(-s.normal_force);
        worst[1] = -s.normal_force - config.force_tolerance;
        if config.friction {
            let f = s.tangential_force.abs() - mu * s.normal_force;
            v.friction = v.friction.max(f);
            worst[2] = f - config.force_tolerance;
        }
        for c in checks {
            // Degrees past the limit itself (positive outside).
            let past = (c.limit - s.q[c.joint]).to_degrees();
            let past = match c.kind {
                summary::LimitKind::Hyperextension => past,
                summary::LimitKind::Hyperflexion => -past,
            };
            v.joint_range = v.joint_range.max(past);
            worst[3] = worst[3].max(past - config.angle_tolerance_deg);
        }
        for (sum, w) in sums.iter_mut().zip(worst) {
            // NaN (a failed sample) counts as a large excess.
            *sum += if w.is_nan() { 1e6 } else { w.max(0.0) };
        }
    }
    let count = samples.len().max(1) as f64;
    v.means = sums.map(|x| x / count);
    let (fn_end, ft_end) = samples.last().map_or((f64::NAN, f64::NAN), |s| {
        (s.normal_force, s.tangential_force)
    });
    v.final_normal_force = fn_end.abs();
    v.final_tangential_force = ft_end.abs();
    for x in [
        &mut v.normal_force,
        &mut v.friction,
        &mut v.final_normal_force,
        &mut v.final_tangential_force,
        &mut v.joint_range,
    ] {
        if x.is_nan() {
            *x = f64::INFINITY;
        }
    }
    v
}

/// Time scale of the search's take-off penalty: a take-off 10 ms early
/// counts like 10 N of final force.
const TAKEOFF_TIME_SCALE: f64 = 0.01;

/// Scores a finished (or partial, with `error`) simulation.
///
/// Besides the true height and violations (over the whole duration, the
/// numbers reported and used for feasibility), it computes the search's
/// view, after Pandy et al. (1990), whose jump ends at take-off: the jump
/// as if it ended at `t*`, the last sample before the foot first pulls on
/// the ground (`F_N < -force_tolerance`): the height at `t*`, the
/// violations over `[0, t*]` with the final conditions at `t*`, plus the
/// early take-off `(tf - t*) / 10 ms`. Without an early take-off the two
/// views are the same numbers. What happens after an early take-off (a
/// pinned foot pulling the body down) says nothing about how good the
/// push-off was, and ranking by it left the search in collapsed postures.
pub fn assess_result(
    settings: &Settings,
    config: &OptimizeSettings,
    result: &SimResult,
    error: Option<String>,
) -> Assessment {
    let checks = summary::limit_checks(&settings.passive.model());
    let samples = &result.samples;
    let mut v = scan(samples, config, &checks);
    v.simulation_failed = error.is_some();
    // Crossings located between samples by the simulation's events.
    let sm = &result.summary;
    for l in sm.hyperextension.iter().chain(&sm.hyperflexion) {
        v.joint_range = v
            .joint_range
            .max((l.extreme_deg - l.limit_deg).abs())
            .max(summary::LIMIT_TOLERANCE_DEG);
    }
    let summary = result.summary.clone();
    let height = if error.is_some() {
        f64::NAN
    } else {
        summary.max_jump_height
    };
    let violation = if height.is_finite() {
        v.measure(config)
    } else {
        FAILED_VIOLATION
    };
    // The search's view.
    let cut = samples
        .iter()
        .position(|s| s.normal_force < -config.force_tolerance || !s.normal_force.is_finite())
        .unwrap_or(samples.len())
        .max(1)
        .min(samples.len());
    let (search_height, search_violation) = if cut == samples.len() && error.is_none() {
        (height, violation)
    } else if let Some(last) = samples[..cut].last() {
        let w = scan(&samples[..cut], config, &checks);
        let g = settings.model().params().g;
        let hdot = last.com_velocity[1];
        let h = last.com[1] + hdot.signum() * hdot * hdot / (2.0 * g) - summary.standing_height;
        let early = (settings.controls.duration - last.t).max(0.0) / TAKEOFF_TIME_SCALE;
        let m = w.measure(config) + early;
        if h.is_finite() && m.is_finite() {
            (h, m)
        } else {
            (f64::NAN, FAILED_VIOLATION)
        }
    } else {
        (f64::NAN, FAILED_VIOLATION)
    };
    Assessment {
        height,
        violations: v,
        violation,
        search_height,
        search_violation,
        summary: Some(summary),
        error,
    }
}

/// The take-off repair: `F(tf) = m (J u' + Jdot u + g y)` with
/// `u' = M^-1 (B (T + T_p) - c - g)` is affine in the torques at `tf`,
/// which are the last nodes (a spline interpolates its nodes). So the
/// minimum-norm change of the free last nodes that zeroes `F(tf)` at the
/// simulated final state is one 2 x k solve; the state itself moves with
/// the nodes, so the step is repeated (`iterations` times at most) and kept
/// only while the search's measure improves. Returns the repaired settings
/// and their assessment (the input's if nothing improved).
pub fn repair_takeoff(
    problem: &Problem,
    settings: Settings,
    iterations: usize,
) -> (Settings, Assessment) {
    let config = &problem.config;
    let free_last: Vec<(usize, usize)> = problem
        .variables
        .iter()
        .enumerate()
        .filter_map(|(i, v)| match *v {
            Variable::Node { curve, node } if node == NODES - 1 => Some((i, curve)),
            _ => None,
        })
        .collect();
    let run = |s: &Settings| -> (Assessment, Option<SimResult>) {
        match simulate::simulate(s, &sim_options()) {
            Ok(r) => (assess_result(s, config, &r, None), Some(r)),
            Err(_) => (assess(s, config), None),
        }
    };
    let (mut best_a, mut result) = run(&settings);
    let mut best_s = settings;
    if free_last.is_empty() {
        return (best_s, best_a);
    }
    for _ in 0..iterations {
        let tol = config.final_force_tolerance;
        if best_a.violations.final_normal_force <= tol
            && best_a.violations.final_tangential_force <= tol
        {
            break;
        }
        let Some(r) = result.as_ref() else { break };
        let Some(last) = r.samples.last() else { break };
        let Ok(jumper) = simulate::Jumper::new(&best_s) else {
            break;
        };
        let mut y = simulate::State::zeros();
        for j in 0..4 {
            y[j] = last.q[j];
            y[4 + j] = last.u[j];
        }
        let e = jumper.evaluate(last.t, &y);
        let b = jumper.model().actuator_map();
        let m = jumper.model().total_mass();
        // A = m J M^-1 B, columns of the free last nodes.
        let k = free_last.len();
        let mut a = nalgebra::DMatrix::<f64>::zeros(2, k);
        for (col, &(_, curve)) in free_last.iter().enumerate() {
            let bc = simulate::Joints::from_fn(|i, _| b[(i, curve)]);
            let Some(x) = simulate::solve_spd(&e.terms.eom.mass_matrix, &bc) else {
                return (best_s, best_a);
            };
            let f = m * (e.terms.com_jacobian * x);
            a[(0, col)] = f.x;
            a[(1, col)] = f.y;
        }
        let rhs = nalgebra::DVector::from_vec(vec![-e.ground_force.x, -e.ground_force.y]);
        // Minimum norm: dT = A^T (A A^T)^-1 rhs (least squares if rank 1).
        let aat = &a * a.transpose();
        let Some(w) = aat.clone().lu().solve(&rhs).or_else(|| {
            let svd = aat.svd(true, true);
            svd.solve(&rhs, 1e-12).ok()
        }) else {
            break;
        };
        let dt = a.transpose() * w;
        let mut s = best_s.clone();
        for (col, &(_, curve)) in free_last.iter().enumerate() {
            let node = &mut s.controls.curves_mut()[curve][NODES - 1];
            *node += dt[col];
        }
        // Keep inside the search box.
        let x = problem.encode(&s);
        let s = problem.decode(&x);
        let (a2, r2) = run(&s);
        if a2.search_violation < best_a.search_violation {
            best_s = s;
            best_a = a2;
            result = r2;
        } else {
            break;
        }
    }
    (best_s, best_a)
}
