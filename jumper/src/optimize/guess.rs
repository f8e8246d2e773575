//! A constructive initial guess by inverse dynamics.
//!
//! Instead of guessing torques (the squat is an unstable equilibrium: a
//! few N m off and the open-loop motion is a fall), guess a motion and
//! compute the torques that produce it. The motion: every joint holds the
//! squat until `t_start`, then follows a quintic in time to a final angle
//! `q_f` with final speed `v_f` and final acceleration `a_f` at `tf`; the
//! quintic starts with zero speed and acceleration (a smooth start from
//! rest); a dip `64 s^3 (1 - s)^3` per joint adds a countermovement. `a_f` is the minimum-norm solution of `J(q_f) a_f + Jdot u = -g
//! y`: the mass centre is in free fall at `tf`, so the ground force
//! `F = m (a_com + g y)` is zero there by construction (jumper-model.md,
//! "Ground reaction force"). The torques are the inverse dynamics of the
//! generated equations `M q'' + c + g = B (T + T_p)`, `B = -I`:
//! `T = -(M q'' + c + g) - T_p` (as [`crate::statics`] does with `q'' = 0`).
//!
//! The path's thirteen numbers (`t_start`, `q_f`, `v_f` and a countermovement
//! amplitude per joint, [`Path::dip`]) are themselves chosen
//! by [`super::sqp`] to maximize the height `H(tf) + Hdot^2 / 2g` with
//! the envelope, no pull, friction and the joint ranges on a fine time
//! grid: a small, cheap problem (no simulation). The node torques are the
//! path's torques at the node times; a spline through them is not exactly
//! the path's torque, so the simulated jump differs from the path, and the
//! local method ([`super::Optimizer`]) starts from there.

use nalgebra::{DVector, Matrix2, Vector2};

use super::nlp::{self, HEIGHT_SCALE, Rows};
use super::problem::Problem;
use super::sqp::{self, Response, SqpOptions};
use crate::eom::Model;
use crate::settings::{NODES, Settings};
use crate::simulate::Joints;
use crate::summary::{self, JOINT_RANGES};

/// A prescribed motion (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Path {
    /// Time the motion starts, s (before it the squat is held).
    pub t_start: f64,
    /// Final angles, rad.
    pub q_final: [f64; 4],
    /// Final speeds, rad/s.
    pub u_final: [f64; 4],
    /// Countermovement: amplitude (rad) of `64 s^3 (1 - s)^3` added to
    /// each joint's quintic (zero with zero speed and acceleration at both
    /// ends, largest, 1, at mid-push: a flexion dip when positive).
    pub dip: [f64; 4],
}

/// The state of a path at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathState {
    pub q: Joints,
    pub u: Joints,
    pub udot: Joints,
}

/// A path ready to evaluate: the quintics' coefficients.
#[derive(Debug, Clone)]
pub struct Quintics {
    q0: Joints,
    t_start: f64,
    span: f64,
    /// `q = q0 + a3 s^3 + a4 s^4 + a5 s^5`, `s = (t - t_start) / span`.
    coefficients: [[f64; 3]; 4],
    dip: [f64; 4],
}

/// The final accelerations that put the mass centre in free fall:
/// minimum-norm `a` with `J a = -g y - Jdot u`.
pub fn free_fall_accelerations(model: &Model, q: &Joints, u: &Joints) -> Option<Joints> {
    let terms = model.state_terms(q, u);
    let j = terms.com_jacobian;
    let rhs = Vector2::new(0.0, -model.params().g) - terms.com_jdot_u;
    let jjt: Matrix2<f64> = j * j.transpose();
    let w = jjt.try_inverse()? * rhs;
    Some(j.transpose() * w)
}

impl Quintics {
    /// The quintics of `path` from the rest pose `q0` to the final time `tf`.
    pub fn new(model: &Model, path: &Path, q0: [f64; 4], tf: f64) -> Option<Self> {
        let span = tf - path.t_start;
        if span.is_nan() || span <= 1e-3 {
            return None;
        }
        let qf = Joints::from(path.q_final);
        let uf = Joints::from(path.u_final);
        let af = free_fall_accelerations(model, &qf, &uf)?;
        let q0 = Joints::from(q0);
        let mut coefficients = [[0.0; 3]; 4];
        for (i, c) in coefficients.iter_mut().enumerate() {
            let d = qf[i] - q0[i];
            let v = uf[i] * span;
            let a = af[i] * span * span;
            // q(1) = d, q'(1) = v, q''(1) = a with q(0) = q'(0) = q''(0) = 0.
            *c = [
                10.0 * d - 4.0 * v + 0.5 * a,
                -15.0 * d + 7.0 * v - a,
                6.0 * d - 3.0 * v + 0.5 * a,
            ];
        }
        Some(Quintics {
            q0,
            t_start: path.t_start,
            span,
            coefficients,
            dip: path.dip,
        })
    }

    /// Angles, speeds and accelerations at time `t`.
    pub fn state(&self, t: f64) -> PathState {
        let s = ((t - self.t_start) / self.span).max(0.0);
        let mut q = self.q0;
        let mut u = Joints::zeros();
        let mut udot = Joints::zeros();
        for (i, [a3, a4, a5]) in self.coefficients.iter().enumerate() {
            q[i] += s.powi(3) * (a3 + s * (a4 + s * a5));
            u[i] = s * s * (3.0 * a3 + s * (4.0 * a4 + s * 5.0 * a5)) / self.span;
            udot[i] = s * (6.0 * a3 + s * (12.0 * a4 + s * 20.0 * a5)) / (self.span * self.span);
            // The dip 64 s^3 (1 - s)^3 and its derivatives.
            let b = 64.0 * self.dip[i];
            let r = 1.0 - s;
            q[i] += b * s.powi(3) * r.powi(3);
            u[i] += b * 3.0 * s * s * r * r * (r - s) / self.span;
            udot[i] += b * 6.0 * s * r * (r * r - 3.0 * s * r + s * s) / (self.span * self.span);
        }
        PathState { q, u, udot }
    }
}

/// The actuator torques (N m, positive in extension) that produce the
/// state's accelerations, and the ground force (F_T, F_N).
pub fn inverse_dynamics(
    model: &Model,
    passive: &crate::passive::Passive,
    state: &PathState,
) -> (Joints, (f64, f64)) {
    let terms = model.state_terms(&state.q, &state.u);
    let e = &terms.eom;
    let tp = Joints::from(passive.torque(state.q.into(), state.u.into()));
    // M u' + c + g = -(T + T_p).
    let torque = -(e.mass_matrix * state.udot + e.coriolis + e.gravity) - tp;
    let a_com = terms.com_jacobian * state.udot + terms.com_jdot_u;
    let f = model.total_mass() * (a_com + Vector2::new(0.0, model.params().g));
    (torque, (f.x, f.y))
}

/// Number of instants of the path's constraint grid.
const GRID: usize = 101;
/// Grid instants per window of near-duplicate rows (10 ms).
const PATH_WINDOW: usize = 2;
/// Scales of the path's numbers in the guess's search space.
const TIME_SCALE: f64 = 0.1;
const SPEED_SCALE: f64 = 10.0;
/// Latest start, s before the end: a push-off shorter than this is not a
/// jump the node spline can follow.
const SHORTEST_PUSH: f64 = 0.15;
/// Largest countermovement amplitude, rad (the joint ranges bound it too).
const DIP_LIMIT: f64 = 1.0;
/// Extreme final speeds, rad/s (beyond every extension `omega_max`;
/// flexion speeds capped at 10 rad/s).
const SPEED_LIMITS: (f64, f64) = (-35.0, 10.0);

fn encode(path: &Path) -> DVector<f64> {
    let mut x = vec![path.t_start / TIME_SCALE];
    x.extend(path.q_final);
    x.extend(path.u_final.iter().map(|u| u / SPEED_SCALE));
    x.extend(path.dip);
    DVector::from_vec(x)
}

fn decode(x: &DVector<f64>) -> Path {
    Path {
        t_start: x[0] * TIME_SCALE,
        q_final: [x[1], x[2], x[3], x[4]],
        u_final: [
            x[5] * SPEED_SCALE,
            x[6] * SPEED_SCALE,
            x[7] * SPEED_SCALE,
            x[8] * SPEED_SCALE,
        ],
        dip: [x[9], x[10], x[11], x[12]],
    }
}

/// The path problem's objective and rows (the node problem's families on
/// a grid of [`GRID`] instants), or `None` if the path is degenerate.
fn path_response(
    settings: &Settings,
    problem: &Problem,
    model: &Model,
    path: &Path,
) -> Option<Response> {
    let (constraints, _, _) = path_rows(settings, problem, model, path)?;
    let qf = Joints::from(path.q_final);
    let uf = Joints::from(path.u_final);
    let terms = model.state_terms(&qf, &uf);
    let g = model.params().g;
    let hdot = terms.com_velocity.y;
    let standing = model.com(&Joints::zeros()).y;
    let height = terms.com.y + hdot.signum() * hdot * hdot / (2.0 * g) - standing;
    if !height.is_finite() {
        return None;
    }
    Some(Response {
        objective: -height / HEIGHT_SCALE,
        constraints,
    })
}

/// The path problem's rows on its grid (the node problem's families), with
/// their groups and near-duplicate keys.
fn path_rows(
    settings: &Settings,
    problem: &Problem,
    model: &Model,
    path: &Path,
) -> Option<(Vec<f64>, Vec<usize>, Vec<usize>)> {
    let tf = settings.controls.duration;
    let quintics = Quintics::new(model, path, settings.pose.q0(), tf)?;
    let passive = settings.passive.model();
    let checks = summary::limit_checks(&passive);
    let mut rows = Rows::new(&problem.config, &checks).with_window(PATH_WINDOW);
    for k in 0..GRID {
        let t = tf * k as f64 / (GRID - 1) as f64;
        let state = quintics.state(t);
        let (torque, force) = inverse_dynamics(model, &passive, &state);
        rows.sample(t, &state.q.into(), &state.u.into(), &torque.into(), force);
    }
    Some((rows.values, rows.groups, rows.keys))
}

/// The guess's starting paths: the push-off starting at different times
/// and reaching different final speeds, without a countermovement or
/// (paths 2 and 4) with one (the dip free in the path problem).
pub fn start_path(k: usize, tf: f64) -> Path {
    let starts = [0.4, 0.2, 0.6, 0.0, 0.5, 0.3];
    let speeds = [1.0, 0.8, 1.2, 0.9, 0.7, 1.1];
    let dips = [0.0, 0.0, 0.3, 0.0, 0.5, 0.0];
    let i = k % starts.len();
    Path {
        t_start: (tf - SHORTEST_PUSH) * starts[i],
        q_final: [-0.5, -0.6, 0.15, 0.1],
        u_final: [
            -6.0 * speeds[i],
            -10.0 * speeds[i],
            -12.0 * speeds[i],
            -6.0 * speeds[i],
        ],
        dip: [0.0, 0.0, dips[i], 0.5 * dips[i]],
    }
}

/// The order in which the multiple-shooting starts take the paths of
/// [`start_path`]: the countermovement path (2) first. Measured with each
/// path as the only shooting start (no passive torques, 15000
/// evaluations): path 2 reached 0.2980 m, the collocation optimum's basin
/// (0.2996 m); the others stopped at 0.278-0.294 m.
pub const SHOOTING_PATHS: [usize; 6] = [2, 0, 1, 4, 5, 3];

/// The best path from `start` (the SQP on the path's thirteen numbers,
/// the dips held at zero for a path without one) and
/// whether it converged.
pub fn optimize_path(
    problem: &Problem,
    start: &Path,
    max_iterations: usize,
    mut stop: impl FnMut() -> bool,
) -> (Path, sqp::SqpStop) {
    let settings = &problem.base;
    let model = settings.model();
    let tf = settings.controls.duration;
    let margin = 0.5_f64.to_radians();
    let mut lower = vec![0.0];
    let mut upper = vec![(tf - SHORTEST_PUSH).max(0.0) / TIME_SCALE];
    for (j, r) in JOINT_RANGES.iter().enumerate() {
        lower.push(r.extension_deg.to_radians() + margin);
        let flex = if j == 0 {
            0.0
        } else {
            r.flexion_deg.to_radians() - margin
        };
        upper.push(flex);
    }
    for _ in 0..4 {
        lower.push(SPEED_LIMITS.0 / SPEED_SCALE);
        upper.push(SPEED_LIMITS.1 / SPEED_SCALE);
    }
    // A start without a dip keeps none (the plain push-off family).
    let dip = if start.dip.iter().any(|d| *d != 0.0) {
        DIP_LIMIT
    } else {
        0.0
    };
    for _ in 0..4 {
        lower.push(-dip);
        upper.push(dip);
    }
    let f = |x: &DVector<f64>| path_response(settings, problem, &model, &decode(x));
    let x0 = encode(start);
    let Some(groups) = probe_groups(settings, problem, &model, start) else {
        return (*start, sqp::SqpStop::EvaluationFailed);
    };
    let options = SqpOptions {
        lower: DVector::from_vec(lower),
        upper: DVector::from_vec(upper),
        row_group: groups.0,
        row_key: groups.1,
        groups: nlp::GROUPS,
        fd_step: 1e-6,
        radius: 0.2,
        max_radius: 1.0,
        min_radius: 1e-9,
        penalty: 10.0,
        max_penalty: 1e6,
        step_tolerance: 1e-7,
        feasibility_tolerance: 1e-9,
    };
    let mut iterations = 0;
    let result = sqp::minimize(
        &f,
        x0,
        &options,
        |_| {
            iterations += 1;
            iterations > max_iterations || stop()
        },
        |_| {},
    );
    (decode(&result.x), result.stop)
}

fn probe_groups(
    settings: &Settings,
    problem: &Problem,
    model: &Model,
    path: &Path,
) -> Option<(Vec<usize>, Vec<usize>)> {
    path_rows(settings, problem, model, path).map(|(_, groups, keys)| (groups, keys))
}

/// `settings` with every node set to the path's torque at its time (free
/// and locked alike: the caller decides which to keep). With activation
/// dynamics, to the curve value whose excitation would make the generators
/// give that torque ([`crate::activation::PeakTorques::curve_for`]: Eq. 3
/// inverted along the path, whose torques and speeds are smooth; an
/// open-loop estimate, taking the other generator to be off), which the
/// tracking fit then corrects.
pub fn path_settings(settings: &Settings, path: &Path) -> Option<Settings> {
    let model = settings.model();
    let tf = settings.controls.duration;
    let quintics = Quintics::new(&model, path, settings.pose.q0(), tf)?;
    let passive = settings.passive.model();
    let activation = settings.activation.map(|a| {
        let envelopes = super::envelope::of_settings(settings).0;
        (a.dynamics(), a.peaks(&envelopes))
    });
    let torque_at = |t: f64| inverse_dynamics(&model, &passive, &quintics.state(t)).0;
    let mut s = settings.clone();
    for k in 0..NODES {
        let t = tf * k as f64 / (NODES - 1) as f64;
        let torque = torque_at(t);
        let values = match &activation {
            None => torque,
            Some((dynamics, peaks)) => {
                // Rates by central differences inside [0, tf]; none at the
                // first node, where the path starts at rest and the
                // simulation starts each activation settled at its static
                // level (`ActivatedJumper::initial_state`).
                let (t0, t1) = ((t - RATE_STEP).max(0.0), (t + RATE_STEP).min(tf));
                let rate = if k == 0 {
                    Joints::zeros()
                } else {
                    (torque_at(t1) - torque_at(t0)) / (t1 - t0)
                };
                let state = quintics.state(t);
                Joints::from_fn(|j, _| {
                    peaks.curve_for(
                        dynamics,
                        j,
                        (torque[j], rate[j]),
                        (state.u[j], state.udot[j]),
                    )
                })
            }
        };
        for (j, curve) in s.controls.curves_mut().into_iter().enumerate() {
            curve[k] = values[j];
        }
    }
    Some(s)
}

/// Time step of the torque rates of [`path_settings`] under activation, s.
const RATE_STEP: f64 = 1e-4;

/// Tracking-fit residual spacing: every 5th output sample (5 ms).
const TRACK_EVERY: usize = 5;
/// Residual scales: 1 degree of angle, 10 degrees/s of speed.
const TRACK_ANGLE: f64 = 1.0;
const TRACK_SPEED: f64 = 10.0;

/// The residuals of the simulated motion of `x` against the path: angles
/// and speeds every [`TRACK_EVERY`] samples (degrees, scaled).
fn tracking_residuals(
    problem: &Problem,
    x: &DVector<f64>,
    quintics: &Quintics,
) -> Option<DVector<f64>> {
    let settings = problem.decode(x);
    let result = crate::simulate::simulate(&settings, &super::problem::sim_options()).ok()?;
    let mut r = Vec::new();
    for s in result.samples.iter().step_by(TRACK_EVERY) {
        let want = quintics.state(s.t);
        for j in 0..4 {
            r.push((s.q[j] - want.q[j]).to_degrees() / TRACK_ANGLE);
            r.push((s.u[j] - want.u[j]).to_degrees() / TRACK_SPEED);
        }
    }
    let v = DVector::from_vec(r);
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// The nodes whose simulated motion follows `path`: Levenberg-Marquardt
/// (Marquardt 1963) on the tracking residuals, forward-difference
/// Jacobians in parallel, from the path's inverse-dynamics torques `x0`.
/// Open-loop, the squat is unstable and the torques at the nodes alone
/// do not follow the path (the spline between them differs from the
/// inverse dynamics); the fit corrects that. Returns the fitted point and
/// its residual norm.
pub fn track(
    problem: &Problem,
    path: &Path,
    x0: DVector<f64>,
    iterations: usize,
    fd_step: f64,
    mut stop: impl FnMut(usize) -> bool,
) -> (DVector<f64>, f64, usize) {
    use rayon::prelude::*;
    let model = problem.base.model();
    let tf = problem.base.controls.duration;
    let Some(quintics) = Quintics::new(&model, path, problem.base.pose.q0(), tf) else {
        return (x0, f64::INFINITY, 0);
    };
    let (lower, upper) = problem.bounds();
    let mut evaluations = 1;
    let mut x = x0;
    let Some(mut r) = tracking_residuals(problem, &x, &quintics) else {
        return (x, f64::INFINITY, evaluations);
    };
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        if stop(evaluations) {
            break;
        }
        let n = x.len();
        let columns: Vec<Option<DVector<f64>>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut xp = x.clone();
                let h = if x[j] + fd_step <= upper[j] {
                    fd_step
                } else {
                    -fd_step
                };
                xp[j] += h;
                tracking_residuals(problem, &xp, &quintics)
                    .filter(|rp| rp.len() == r.len())
                    .map(|rp| (rp - &r) / h)
            })
            .collect();
        evaluations += n;
        let mut jac = nalgebra::DMatrix::zeros(r.len(), n);
        for (j, col) in columns.into_iter().enumerate() {
            let Some(col) = col else {
                return (x, r.norm(), evaluations);
            };
            jac.set_column(j, &col);
        }
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r;
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lambda * (jtj[(i, i)] + 1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let trial = (&x + step).zip_zip_map(&lower, &upper, |v, lo, hi| v.clamp(lo, hi));
            evaluations += 1;
            match tracking_residuals(problem, &trial, &quintics) {
                Some(rt) if rt.len() == r.len() && rt.norm() < r.norm() => {
                    x = trial;
                    r = rt;
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = true;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    let norm = r.norm();
    (x, norm, evaluations)
}
