//! Optimization mode (issue 6): the maximum-height jump with actuators a
//! human could have.
//!
//! # The problem
//! Maximize the jump height `H_max` (seed Eq. 4, [`crate::simulate`]) over
//! the free control nodes (by default all 40; optionally the initial ankle,
//! knee and hip angles and the duration), subject to, at every output sample
//! of the simulation (1 ms, the same simulation as `jumper simulate`):
//! - each joint torque inside its torque-angular-velocity envelope
//!   ([`envelope`]);
//! - `F_N >= 0` and, if switched on, `|F_T| <= mu F_N`;
//! - at the final time `|F_N| <= tol` and `|F_T| <= tol` (taking off);
//! - the anatomical joint ranges of [`crate::summary::JOINT_RANGES`]
//!   (extension: toe >= -70, ankle >= -50, knee and hip >= 0 degrees, no
//!   hyperextension; flexion: toe <= 0 with the ground torque off, the foot
//!   does not rotate into the floor, ankle <= 45, knee <= 145, hip <= 130);
//! - locked curves (and locked nodes) keep their values.
//!
//! # The method, and why
//! Default (`method = "sqp"`): for each of several starts, a constructive
//! guess by inverse dynamics ([`guess`]: a smooth joint path from the squat
//! to a take-off whose final accelerations put the mass centre in free
//! fall, so `F(tf) = 0` by construction; its torques at the node times),
//! then either a multiple-shooting stage from the path's states
//! ([`shooting`]: the jump in 50 ms pieces, continuity as constraints, so
//! the unstable squat does not spoil the linear models; even starts) or,
//! for odd starts, a Levenberg-Marquardt fit of the nodes so that the
//! open-loop simulation follows the path ([`guess::track`]) or, with
//! locked curves, a homotopy from the free jump to the locked one (the
//! SQP on all curves with the locked nodes as constraints), which is then
//! shot too; then a trust-region SQP
//! ([`sqp`], S-l-infinity-QP by a dense interior-point method, [`qp`], forward-difference
//! Jacobians of every constraint sample in parallel, damped BFGS) on the
//! free numbers; it says why it stopped (`converged`, `trust_region`,
//! a budget). A start after the first runs only while at least as much
//! of the budget is left as the first used. With a time budget only, the
//! first shooting start runs side by side with another (the second
//! shooting start, or with locked curves the homotopy start) on two
//! threads (the SQP's serial QP solves leave the second core mostly
//! idle), and the better wins. The squat is an unstable
//! equilibrium: blind sampling of the node space collapses to falls, while a guess built from a motion starts
//! among jumps. `method = "cmaes"`: CMA-ES ([`cmaes`], Hansen's default
//! parameters, twice the default population) with the epsilon-constrained
//! ranking of Takahama & Sakai (2006, 2010), `starts` starts and a
//! refinement. Results and their limits: `NOTES.md`.
//!
//! With the ground torque on, a shooting start's path and the loose
//! shooting stage run on the problem with it off and no gap (its kink
//! spoils their linear models), and from the closing stage on (and in the
//! homotopy, which runs with the ground on) the SQP's rows keep the heel a
//! small gap above the floor after the first 20 ms
//! ([`nlp::FloorClearance`]): a heel that grazes the floor meets its
//! damper, and the unstable squat grows that into another jump. Every
//! candidate is still judged by the real problem, ground torque on.
//!
//! The search space is scaled: a node is `T / T0_ext` of its joint, bounded
//! by the envelope's peaks (`[-E T0_flex, E T0_ext]`; under activation
//! dynamics the generators' maxima at rest, beyond which the excitation
//! saturates; a candidate outside is clamped and the clamped distance added
//! to its objective).
//!
//! # Using it
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use jumper::optimize::{Optimizer, OptimizeSettings};
//! use jumper::settings::Settings;
//! let settings = Settings::load("squat.toml").unwrap();
//! let mut config = settings.optimize.clone().unwrap_or_default();
//! config.budget_seconds = 10.0;
//! let optimizer = Optimizer::with_config(&settings, config).unwrap();
//! let stop = AtomicBool::new(false);
//! let result = optimizer.run(&stop, |p| {
//!     println!("{} evaluations, best {:.3} m", p.evaluations, p.best.assessment.height)
//! });
//! result.best.settings.save("best.toml").unwrap();
//! ```
//!
//! Results, defaults and their sources: `jumper/src/optimize/NOTES.md`.

mod alongside;
pub mod cli;
pub mod cmaes;
pub mod envelope;
pub mod guess;
pub mod nlp;
pub mod problem;
pub mod qp;
pub mod shooting;
pub mod sqp;

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::DVector;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use envelope::{Envelopes, JointEnvelope};
pub use problem::{Assessment, Problem, Variable, Violations, assess};

use crate::settings::{CURVES, NODES, Settings};

/// The `[optimize]` table of a settings file. Every key is optional; the
/// defaults are those of [`OptimizeSettings::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OptimizeSettings {
    /// The curves the optimizer may change (default all four); the others
    /// are locked (the simulator's "Lock" checkboxes edit this list:
    /// [`Settings::curve_locked`]).
    pub free_curves: Vec<String>,
    /// If given, only these node indices (0-9) of the free curves are free.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_nodes: Option<Vec<usize>>,
    /// Whether the initial ankle, knee and hip angles are free (default false).
    pub free_pose: bool,
    /// Whether the duration is free (default false), within
    /// `[duration_min, duration_max]` s (default 0.2-1.0).
    pub free_duration: bool,
    pub duration_min: f64,
    pub duration_max: f64,
    /// Whether `|F_T| <= mu F_N` is imposed (default true).
    pub friction: bool,
    /// `mu` (default 0.8).
    pub friction_coefficient: f64,
    /// Tolerance on `|F_N(tf)|` and `|F_T(tf)|`, N (default 1).
    pub final_force_tolerance: f64,
    /// Tolerance on `F_N >= 0` and the friction cone, N (default 1).
    pub force_tolerance: f64,
    /// Tolerance on the torque envelope, N m (default 1).
    pub torque_tolerance: f64,
    /// Tolerance on the joint ranges, degrees (default 0.005: half the
    /// simulation summary's 0.01, so a solution never shows a violation in
    /// `jumper simulate`).
    pub angle_tolerance_deg: f64,
    /// The torque-angular-velocity envelopes.
    pub envelope: Envelopes,
    /// Wall-time budget, s (default 30; `jumper optimize --budget`).
    pub budget_seconds: f64,
    /// Evaluation budget (default 0: none). With it (and no time limit
    /// reached) a run is reproducible.
    pub max_evaluations: usize,
    /// Seed of the random streams (default 1).
    pub seed: u32,
    /// Starts (default 2): independent CMA-ES runs before the refinement;
    /// with the SQP method, guesses, a start after the first only while
    /// at least as much of the budget is left as the first used (extra
    /// ones while a quarter of it is left). With no evaluation budget and
    /// two or more threads, the SQP method runs its first two starts side
    /// by side, each with the whole budget (with every curve free, the
    /// first two shooting starts; with locked curves, the first shooting
    /// start and the homotopy start).
    pub starts: usize,
    /// Population size (default 0: twice CMA-ES's `4 + 3 ln n`).
    pub population: usize,
    /// Initial step of a start, in units of each joint's T0 (default 0.2).
    pub sigma0: f64,
    /// Initial step of the refinement (default 0.02).
    pub refine_sigma: f64,
    /// Share of the budget kept for the refinement (default 0.2).
    pub refine_fraction: f64,
    /// Take-off repair steps per candidate (default 2; 0: off): Newton
    /// steps on the free last nodes towards `F(tf) = 0`
    /// ([`problem::repair_takeoff`]). Each costs one more simulation.
    /// CMA-ES only.
    pub takeoff_repair: usize,
    /// The method (default `sqp`: inverse-dynamics guesses refined by the
    /// trust-region SQP; `cmaes`: the evolutionary search). A free
    /// duration changes the number of samples, so it always uses `cmaes`.
    pub method: Method,
    /// Forward-difference step of the SQP's derivatives, in units of each
    /// joint's T0 (default 1e-6: 0.5 mN m at 500 N m; with activation
    /// dynamics at least [`ACTIVATED_FD_STEP`]).
    pub fd_step: f64,
    /// Whether the SQP starts from constructive guesses (default true);
    /// false: one start, from the input's nodes (a local refinement). With
    /// activation dynamics the guesses' torques become excitations by Eq. 3
    /// inverted.
    pub guess: bool,
    /// Pieces of the multiple-shooting stage of the SQP method (default 10:
    /// 50 ms each over 0.5 s; 0: off, the guess is fitted by single
    /// shooting instead). Not with a free pose or duration, nor with
    /// activation dynamics (its pieces are eight-state).
    pub shooting_pieces: usize,
    /// Internal numerical differentiation (default false): the SQP's
    /// finite differences and trial points replay the Radau steps of a
    /// recording run at the current point ([`nlp::Replayed`],
    /// `Shooting::derivatives`), so they are free of the integrator's
    /// step-size noise. Off by default: it did not raise the 30 s results
    /// (NOTES.md, session 6).
    pub replay_steps: bool,
}

/// The optimization method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Constructive inverse-dynamics guesses, each refined by the
    /// trust-region SQP ([`sqp`]) with finite-difference derivatives.
    #[default]
    Sqp,
    /// CMA-ES with epsilon-constrained ranking and a refinement ([`cmaes`]).
    Cmaes,
}

impl Default for OptimizeSettings {
    fn default() -> Self {
        OptimizeSettings {
            free_curves: CURVES.iter().map(|c| c.to_string()).collect(),
            free_nodes: None,
            free_pose: false,
            free_duration: false,
            duration_min: 0.2,
            duration_max: 1.0,
            friction: true,
            friction_coefficient: 0.8,
            final_force_tolerance: 1.0,
            force_tolerance: 1.0,
            torque_tolerance: 1.0,
            angle_tolerance_deg: 0.005,
            envelope: Envelopes::DEFAULT,
            budget_seconds: 30.0,
            max_evaluations: 0,
            seed: 1,
            starts: 2,
            population: 0,
            sigma0: 0.2,
            refine_sigma: 0.02,
            refine_fraction: 0.2,
            takeoff_repair: 2,
            method: Method::Sqp,
            fd_step: 1e-6,
            guess: true,
            shooting_pieces: shooting::PIECES,
            replay_steps: false,
        }
    }
}

/// An unusable value in `[optimize]`; `key` is relative to the table.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidOptimizeSetting {
    pub key: String,
    pub problem: String,
}

impl fmt::Display for InvalidOptimizeSetting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`optimize.{}` {}", self.key, self.problem)
    }
}

impl std::error::Error for InvalidOptimizeSetting {}

impl OptimizeSettings {
    /// The free curves, and the locked ones if any: `knee, hip (toe, ankle
    /// locked)` (the command line's report, the GUI's Optimization panel).
    pub fn describe_free_curves(&self) -> String {
        let locked: Vec<&str> = self
            .locked_curves()
            .into_iter()
            .map(|j| CURVES[j])
            .collect();
        let free = if self.free_curves.is_empty() {
            "none".to_string()
        } else {
            self.free_curves.join(", ")
        };
        if locked.is_empty() {
            free
        } else {
            format!("{free} ({} locked)", locked.join(", "))
        }
    }

    /// One line for reports: the method and what it runs on (under
    /// activation dynamics, what the optimizer made of the table: no
    /// multiple shooting, the difference step raised to
    /// [`ACTIVATED_FD_STEP`]).
    pub fn describe_method(&self) -> String {
        match (self.method, self.free_duration, self.guess) {
            (Method::Cmaes, _, _) | (_, true, _) => format!(
                "cmaes: {} starts, then a refinement{}",
                self.starts,
                if self.free_duration {
                    " (a free duration always runs CMA-ES)"
                } else {
                    ""
                }
            ),
            (Method::Sqp, false, true) if self.shooting_pieces > 0 => format!(
                "sqp: {} inverse-dynamics guesses, multiple shooting ({} pieces), single shooting; \
                 difference step {:e} T0",
                self.starts, self.shooting_pieces, self.fd_step
            ),
            (Method::Sqp, false, true) => format!(
                "sqp: {} inverse-dynamics guesses, each fitted by tracking, then single shooting; \
                 difference step {:e} T0",
                self.starts, self.fd_step
            ),
            (Method::Sqp, false, false) => format!(
                "sqp: single shooting from the file's nodes; difference step {:e} T0",
                self.fd_step
            ),
        }
    }

    /// The task-9 variant: only the knee and hip curves free.
    pub fn knee_and_hip() -> Self {
        OptimizeSettings {
            free_curves: vec!["knee".into(), "hip".into()],
            ..Self::default()
        }
    }

    /// The indices (into [`CURVES`]) of the curves not in `free_curves`.
    pub fn locked_curves(&self) -> Vec<usize> {
        (0..CURVES.len())
            .filter(|j| !self.free_curves.iter().any(|n| n == CURVES[*j]))
            .collect()
    }

    /// Checks every value (the settings loader calls this).
    pub fn validate(&self) -> Result<(), InvalidOptimizeSetting> {
        let bad = |key: &str, problem: &str| {
            Err(InvalidOptimizeSetting {
                key: key.to_string(),
                problem: problem.to_string(),
            })
        };
        for (i, c) in self.free_curves.iter().enumerate() {
            if !CURVES.contains(&c.as_str()) {
                return bad(
                    "free_curves",
                    &format!("names an unknown curve \"{c}\" (expected toe, ankle, knee, hip)"),
                );
            }
            if self.free_curves[..i].contains(c) {
                return bad("free_curves", &format!("names \"{c}\" twice"));
            }
        }
        if let Some(nodes) = &self.free_nodes {
            if let Some(n) = nodes.iter().find(|&&n| n >= NODES) {
                return bad(
                    "free_nodes",
                    &format!(
                        "holds node {n}: free_nodes counts from 0, so the nodes are 0 to 9 \
                         (the editor's and the reports' nodes 1 to 10)"
                    ),
                );
            }
            if let Some(n) =
                (0..nodes.len()).find_map(|i| nodes[..i].contains(&nodes[i]).then_some(nodes[i]))
            {
                return bad("free_nodes", &format!("holds node {n} twice"));
            }
        }
        let no_nodes =
            self.free_curves.is_empty() || self.free_nodes.as_ref().is_some_and(Vec::is_empty);
        if no_nodes && !self.free_pose && !self.free_duration {
            let key = if self.free_curves.is_empty() {
                "free_curves"
            } else {
                "free_nodes"
            };
            return bad(
                key,
                "leaves nothing to optimize (no free node, and the pose and duration are fixed)",
            );
        }
        let positive = [
            ("duration_min", self.duration_min),
            ("duration_max", self.duration_max),
            ("final_force_tolerance", self.final_force_tolerance),
            ("force_tolerance", self.force_tolerance),
            ("torque_tolerance", self.torque_tolerance),
            ("angle_tolerance_deg", self.angle_tolerance_deg),
            ("sigma0", self.sigma0),
            ("refine_sigma", self.refine_sigma),
            ("fd_step", self.fd_step),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, "must be a positive number");
            }
        }
        if self.fd_step > MAX_FD_STEP {
            return bad("fd_step", "must be at most 0.01 (a step in units of T0)");
        }
        if self.duration_max < self.duration_min {
            return bad("duration_max", "must not be below duration_min");
        }
        if self.duration_max > crate::settings::MAX_DURATION_S {
            // A settings file takes no longer duration.
            let most = crate::settings::MAX_DURATION_S;
            return bad(
                "duration_max",
                &format!("must be at most {most} s (a push-off lasts under a second)"),
            );
        }
        if !(self.friction_coefficient.is_finite() && self.friction_coefficient >= 0.0) {
            return bad("friction_coefficient", "must not be negative");
        }
        if !(self.budget_seconds.is_finite() && self.budget_seconds > 0.0) {
            return bad("budget_seconds", "must be a positive number of seconds");
        }
        if !(self.refine_fraction.is_finite() && (0.0..1.0).contains(&self.refine_fraction)) {
            return bad("refine_fraction", "must be at least 0 and below 1");
        }
        if self.starts == 0 || self.starts > 100 {
            return bad("starts", "must be between 1 and 100");
        }
        if self.shooting_pieces > 100 {
            return bad("shooting_pieces", "must be 0 (off) or 1-100");
        }
        if self.population == 1 || self.population > 10_000 {
            return bad("population", "must be 0 (automatic) or 2-10000");
        }
        self.envelope.validate()
    }
}

/// Why the optimizer (or one of its phases) stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The wall-time budget ran out.
    Budget,
    /// The evaluation budget ran out.
    Evaluations,
    /// The stop flag was raised.
    Stopped,
    /// The step size fell below the tolerance (`1e-7` T0) with feasible
    /// candidates, or the heights of a whole population agreed to 1e-8 m
    /// for 10 generations: converged.
    Tolerance,
    /// No better candidate for many generations (`50 + 30 n / lambda`).
    Stagnation,
    /// The covariance matrix became ill-conditioned (condition above 1e14).
    IllConditioned,
    /// SQP: the step of the QP subproblem fell below 1e-7 (scaled units)
    /// at a feasible point: a KKT point of the linearized problem, converged.
    Converged,
    /// SQP: the trust radius fell below 1e-8 (scaled units): no model of
    /// the jump is accurate at the simulation's noise level.
    TrustRegion,
    /// SQP: a stationary point of the exact penalty that violates a
    /// constraint, with the penalty weight at its cap.
    Infeasible,
    /// SQP: the starting point could not be simulated.
    EvaluationFailed,
    /// Nothing to optimize (no free variable).
    NothingFree,
}

impl StopReason {
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Budget => "budget",
            StopReason::Evaluations => "evaluations",
            StopReason::Stopped => "stopped",
            StopReason::Tolerance => "tolerance",
            StopReason::Stagnation => "stagnation",
            StopReason::IllConditioned => "ill_conditioned",
            StopReason::Converged => "converged",
            StopReason::TrustRegion => "trust_region",
            StopReason::Infeasible => "infeasible",
            StopReason::EvaluationFailed => "evaluation_failed",
            StopReason::NothingFree => "nothing_free",
        }
    }

    /// What the name means, for a report's reader.
    pub fn describe(self) -> &'static str {
        match self {
            StopReason::Budget => "the time budget ran out",
            StopReason::Evaluations => "the evaluation budget ran out",
            StopReason::Stopped => "interrupted: Ctrl-C or Stop",
            StopReason::Tolerance => "the best stopped improving beyond the tolerance",
            StopReason::Stagnation => "no better point for many generations",
            StopReason::IllConditioned => "the search distribution became ill-conditioned",
            StopReason::Converged => "a local optimum to the tolerances",
            StopReason::TrustRegion => "the trust region shrank: no better point within reach",
            StopReason::Infeasible => "no point meets the constraints",
            StopReason::EvaluationFailed => "a simulation failed",
            StopReason::NothingFree => "nothing to optimize",
        }
    }

    /// Whether the phase ended by itself rather than by a budget or flag.
    pub fn converged(self) -> bool {
        matches!(
            self,
            StopReason::Tolerance | StopReason::Stagnation | StopReason::Converged
        )
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A phase of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The evaluation of the input settings.
    Initial,
    /// Start `k` (0-based) of either method.
    Start(usize),
    /// The local refinement from the best point.
    Refine,
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Phase::Initial => write!(f, "initial"),
            // Numbered as in the JSON report (`{"start": k}`) and NOTES.md.
            Phase::Start(k) => write!(f, "start {k}"),
            Phase::Refine => write!(f, "refine"),
        }
    }
}

/// How a phase searched, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum How {
    /// CMA-ES (`method = "cmaes"`).
    Cmaes,
    /// The SQP from the input's nodes (no guess).
    Input,
    /// The SQP from an inverse-dynamics path ([`guess::start_path`]), by
    /// multiple or single shooting, after a homotopy when curves are
    /// locked.
    Path {
        path: usize,
        homotopy: bool,
        multiple_shooting: bool,
    },
}

impl fmt::Display for How {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            How::Cmaes => write!(f, "CMA-ES"),
            How::Input => write!(f, "the SQP from the input's nodes"),
            How::Path {
                path,
                homotopy,
                multiple_shooting,
            } => {
                let countermovement = guess::start_path(path, 1.0).dip.iter().any(|&d| d != 0.0);
                write!(
                    f,
                    "path {path}{}: {}",
                    if countermovement {
                        " (countermovement)"
                    } else {
                        ""
                    },
                    match (homotopy, multiple_shooting) {
                        (true, true) => "homotopy, then multiple and single shooting",
                        (true, false) => "homotopy, then single shooting",
                        (false, true) => "multiple, then single shooting",
                        (false, false) => "single shooting",
                    }
                )
            }
        }
    }
}

/// The best candidate so far.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Best {
    pub settings: Settings,
    pub assessment: Assessment,
    /// The evaluation (1-based) that found it.
    pub evaluation: usize,
    pub phase: Phase,
}

/// What the progress callback sees, once per generation.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    pub phase: Phase,
    pub generation: usize,
    pub evaluations: usize,
    pub seconds: f64,
    /// Share of the budget (time or evaluations, whichever is nearer) used.
    pub budget_fraction: f64,
    /// CMA-ES step size of the current phase (scaled units).
    pub sigma: f64,
    /// The current epsilon of the constraint ranking.
    pub epsilon: f64,
    /// Whether this generation improved the best.
    pub improved: bool,
    /// This generation's top-ranked candidate (height, violation) and the
    /// median violation of its population.
    pub generation_height: f64,
    pub generation_violation: f64,
    pub median_violation: f64,
    pub best: &'a Best,
}

/// How one phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseReport {
    pub phase: Phase,
    pub generations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    pub stop: StopReason,
    /// The best height (m) found in this phase among feasible candidates (NaN if none).
    pub best_feasible_height: f64,
    /// How the phase searched, for the report.
    pub how: How,
}

/// The result of [`Optimizer::run`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizeResult {
    pub best: Best,
    pub evaluations: usize,
    pub seconds: f64,
    /// Why the run stopped: a budget, the flag, or the refinement's own
    /// convergence reason.
    pub stop: StopReason,
    /// Whether the refinement phase converged (CMA-ES: tolerance or
    /// stagnation), or the phase that found the best (SQP).
    pub converged: bool,
    pub phases: Vec<PhaseReport>,
}

/// Ranking key of a candidate: (violation beyond epsilon, objective).
fn key(a: &Assessment, boundary: f64, epsilon: f64) -> (f64, f64) {
    ranking(a.violation, a.height, boundary, epsilon)
}

/// The search's ranking key: the same on the search's view of the jump
/// (cut at its first pull on the ground, [`problem::assess_result`]).
fn search_key(a: &Assessment, boundary: f64, epsilon: f64) -> (f64, f64) {
    ranking(a.search_violation, a.search_height, boundary, epsilon)
}

/// Epsilon-constrained ranking (Takahama & Sakai): violations up to
/// `epsilon` count as none; a non-finite height ranks last.
fn ranking(violation: f64, height: f64, boundary: f64, epsilon: f64) -> (f64, f64) {
    let v = if violation <= epsilon { 0.0 } else { violation };
    let f = if height.is_finite() {
        -height + boundary
    } else {
        f64::INFINITY
    };
    (v, f)
}

fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// Whether assessment `a` beats `b` as the run's best (strict feasibility first).
fn better_best(a: &Assessment, b: &Assessment) -> bool {
    better(key(a, 0.0, 0.0), key(b, 0.0, 0.0))
}

/// The optimizer of one settings file.
#[derive(Debug, Clone)]
pub struct Optimizer {
    problem: Problem,
}

/// Why no optimizer could be made.
#[derive(Debug, Clone, PartialEq)]
pub enum OptimizeError {
    InvalidSettings(String),
    InvalidConfig(InvalidOptimizeSetting),
}

impl fmt::Display for OptimizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptimizeError::InvalidSettings(m) => write!(f, "invalid settings: {m}"),
            OptimizeError::InvalidConfig(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for OptimizeError {}

/// Budget bookkeeping.
struct Clock {
    start: Instant,
    seconds: f64,
    evaluations: usize,
}

impl Clock {
    fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

/// Forward-difference step of the SQP under activation dynamics, in units of
/// each joint's T0: at least this. The sixteen-state runs' adaptive steps
/// make their differences noisier (the clamped excitations' kinks cost
/// rejected steps). From the files of tasks 7 and 3 with the default
/// `[activation]` (30 s): a step of 1e-6 stopped on the trust region within
/// a second, infeasible; 1e-5 reached 0.121 and 0.201 m; 1e-4 0.246 and
/// 0.252 m; 3e-4 0.255 and 0.219 m (and 0.254 and 0.217 m from tasks 1 and
/// 5, against 0.246 and 0.231 m with 1e-4); 1e-3 0.229 m on task 7 (NOTES.md,
/// session 16, before the generators' rounded corner and Radau's
/// breakpoints cut the rejected steps; whether a smaller floor now works
/// is untested).
pub const ACTIVATED_FD_STEP: f64 = 1e-4;

/// Largest finite-difference step a file may ask for, in units of T0: 1 %
/// of the isometric torque (the largest step measured, 1e-3, already lost
/// height; NOTES.md, session 16).
const MAX_FD_STEP: f64 = 1e-2;

/// `config` for settings with activation dynamics. The SQP's shooting
/// pieces and replayed differences are the torque-driven jumper's eight
/// states, so under activation it has no multiple-shooting stage: each
/// guess (its path's torques turned into excitations by Eq. 3 inverted,
/// [`guess::path_settings`]) is fitted by tracking and refined by single
/// shooting, every simulation with the activation, with a difference step
/// of at least [`ACTIVATED_FD_STEP`]; with `guess = false`, the file's own
/// nodes are refined. From the default `[activation]`, 30 s, medians over
/// three difference steps, the guesses reached 0.2744, 0.2634, 0.2738 and
/// 0.2733 m on the problems of tasks 1, 3, 5 and 7 (no passive torques,
/// ground, ligament, both; NOTES.md, session 18, every jump starting in
/// static equilibrium), against 0.2461, 0.2520, 0.2310 and 0.2462 m from
/// the task files' nodes (session 16, each activation starting at its
/// excitation). CMA-ES only simulates, and takes the configuration as it
/// is.
fn activated_config(config: OptimizeSettings) -> OptimizeSettings {
    match config.method {
        Method::Sqp => OptimizeSettings {
            shooting_pieces: 0,
            replay_steps: false,
            fd_step: config.fd_step.max(ACTIVATED_FD_STEP),
            ..config
        },
        Method::Cmaes => config,
    }
}

impl Optimizer {
    /// The optimizer of `settings` with its `[optimize]` table (or the defaults).
    pub fn new(settings: &Settings) -> Result<Self, OptimizeError> {
        Self::with_config(settings, settings.optimize.clone().unwrap_or_default())
    }

    /// The optimizer of `settings` with the given configuration (which
    /// replaces the file's `[optimize]` table for this run; the best
    /// settings keep the input's table).
    pub fn with_config(
        settings: &Settings,
        config: OptimizeSettings,
    ) -> Result<Self, OptimizeError> {
        settings
            .validate()
            .map_err(|e| OptimizeError::InvalidSettings(e.to_string()))?;
        config.validate().map_err(OptimizeError::InvalidConfig)?;
        let config = if settings.activation.is_some() {
            activated_config(config)
        } else {
            config
        };
        Ok(Optimizer {
            problem: Problem::new(settings, &config),
        })
    }

    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    pub fn config(&self) -> &OptimizeSettings {
        &self.problem.config
    }

    /// Runs until the budget is spent, the flag `stop` is raised, or the
    /// refinement converges; calls `progress` after every generation.
    /// Returns the best candidate found (never worse than the input).
    pub fn run(&self, stop: &AtomicBool, progress: impl FnMut(&Progress)) -> OptimizeResult {
        let c = &self.problem.config;
        if c.method == Method::Cmaes || c.free_duration {
            self.run_cmaes(stop, progress)
        } else {
            self.run_sqp(stop, progress)
        }
    }

    /// The CMA-ES method.
    fn run_cmaes(&self, stop: &AtomicBool, mut progress: impl FnMut(&Progress)) -> OptimizeResult {
        let p = &self.problem;
        let c = &p.config;
        let clock = Clock {
            start: Instant::now(),
            seconds: c.budget_seconds,
            evaluations: c.max_evaluations,
        };
        let mut evaluations = 0usize;
        let x0 = p.encode(&p.base);
        let base = p.decode(&x0);
        let first = assess(&base, c);
        evaluations += 1;
        let mut best = Best {
            settings: base,
            assessment: first,
            evaluation: 1,
            phase: Phase::Initial,
        };
        let mut phases = Vec::new();
        progress(&Progress {
            phase: Phase::Initial,
            generation: 0,
            evaluations,
            seconds: clock.elapsed(),
            budget_fraction: 0.0,
            sigma: 0.0,
            epsilon: 0.0,
            improved: true,
            generation_height: best.assessment.height,
            generation_violation: best.assessment.violation,
            median_violation: best.assessment.violation,
            best: &best,
        });
        if p.dim() == 0 {
            return OptimizeResult {
                best,
                evaluations,
                seconds: clock.elapsed(),
                stop: StopReason::NothingFree,
                converged: true,
                phases,
            };
        }
        let n = p.dim();
        let lambda = if c.population >= 2 {
            c.population
        } else {
            2 * (4 + (3.0 * (n as f64).ln()).floor() as usize)
        };
        let mut plan: Vec<(Phase, f64)> = (0..c.starts)
            .map(|k| (Phase::Start(k), (1.0 - c.refine_fraction) / c.starts as f64))
            .collect();
        if c.refine_fraction > 0.0 {
            plan.push((Phase::Refine, c.refine_fraction));
        }
        let mut overall = StopReason::Tolerance;
        for i in 0..plan.len() {
            let (phase, weight) = plan[i];
            let rest: f64 = plan[i..].iter().map(|(_, w)| w).sum();
            let share = if rest > 0.0 { weight / rest } else { 1.0 };
            // This phase's budget: its share of what is left.
            let t0 = clock.elapsed();
            let e0 = evaluations;
            let phase_seconds = (clock.seconds - t0).max(0.0) * share;
            let phase_evals = if clock.evaluations > 0 {
                let left = clock.evaluations.saturating_sub(e0);
                if left == 0 {
                    overall = StopReason::Evaluations;
                    break;
                }
                ((left as f64 * share).ceil() as usize).max(1)
            } else {
                0
            };
            let (mean, sigma, seed) = match phase {
                Phase::Refine => (
                    p.encode(&best.settings),
                    c.refine_sigma,
                    u64::from(c.seed) * 1000 + 999,
                ),
                Phase::Start(k) => (x0.clone(), c.sigma0, u64::from(c.seed) * 1000 + k as u64),
                Phase::Initial => continue,
            };
            let report = self.phase(
                phase,
                mean,
                sigma,
                lambda,
                seed,
                PhaseBudget {
                    t0,
                    seconds: phase_seconds,
                    e0,
                    evaluations: phase_evals,
                },
                &clock,
                &mut evaluations,
                &mut best,
                stop,
                &mut progress,
            );
            phases.push(report);
            overall = report.stop;
            if matches!(report.stop, StopReason::Stopped) {
                break;
            }
            let out_of_time = clock.elapsed() >= clock.seconds;
            let out_of_evals = clock.evaluations > 0 && evaluations >= clock.evaluations;
            if out_of_time || out_of_evals {
                overall = if out_of_time {
                    StopReason::Budget
                } else {
                    StopReason::Evaluations
                };
                break;
            }
        }
        let converged = phases
            .last()
            .is_some_and(|r| r.phase == Phase::Refine && r.stop.converged());
        OptimizeResult {
            best,
            evaluations,
            seconds: clock.elapsed(),
            stop: overall,
            converged,
            phases,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn phase(
        &self,
        phase: Phase,
        mean: DVector<f64>,
        sigma: f64,
        lambda: usize,
        seed: u64,
        budget: PhaseBudget,
        clock: &Clock,
        evaluations: &mut usize,
        best: &mut Best,
        stop: &AtomicBool,
        progress: &mut impl FnMut(&Progress),
    ) -> PhaseReport {
        let p = &self.problem;
        let c = &p.config;
        let n = p.dim();
        let mut cma = cmaes::Cmaes::new(mean, sigma, lambda, seed);
        let stagnation_limit = 50 + (30 * n).div_ceil(cma.lambda);
        let mut epsilon0: Option<f64> = match phase {
            Phase::Refine => Some(0.0),
            _ => None,
        };
        let mut phase_best: Option<(f64, f64)> = None;
        let mut elite: Option<DVector<f64>> = Some(cma.mean.clone());
        let mut elite_key: Option<(f64, f64)> = None;
        let mut since_improvement = 0usize;
        let mut flat_generations = 0usize;
        let mut best_feasible_height = f64::NAN;
        let stop_reason = loop {
            if stop.load(Ordering::Relaxed) {
                break StopReason::Stopped;
            }
            let used = budget.fraction(clock.elapsed(), *evaluations);
            if clock.elapsed() >= clock.seconds || clock.elapsed() - budget.t0 >= budget.seconds {
                break StopReason::Budget;
            }
            if budget.evaluations > 0 && *evaluations - budget.e0 >= budget.evaluations {
                break StopReason::Evaluations;
            }
            let mut xs = cma.ask();
            // Elitism by injection (Hansen 2011, "Injecting external
            // solutions into CMA-ES"): the phase's best point so far takes
            // the last slot, so a rugged landscape cannot pull the mean away
            // from it unnoticed.
            if let (Some(x), Some(last)) = (&elite, xs.last_mut()) {
                *last = x.clone();
            }
            let candidates: Vec<(Settings, f64, Assessment)> = xs
                .par_iter()
                .map(|x| {
                    let (clamped, distance) = p.clamp(x);
                    let s = p.decode(&clamped);
                    // The repair's model is the torque-driven jumper's (a
                    // node acts on the torque at once); with activation it
                    // would cost simulations and never help.
                    if c.takeoff_repair > 0 && s.activation.is_none() {
                        let (s, a) = problem::repair_takeoff(p, s, c.takeoff_repair);
                        (s, distance, a)
                    } else {
                        let a = assess(&s, c);
                        (s, distance, a)
                    }
                })
                .collect();
            // Baldwinian: candidates are ranked by their repaired jumps but
            // CMA-ES learns from the points it sampled (writing the repaired
            // points back made the step size explode).
            *evaluations += candidates.len();
            let eps0 = *epsilon0.get_or_insert_with(|| {
                let mut v: Vec<f64> = candidates
                    .iter()
                    .map(|(_, _, a)| a.search_violation)
                    .collect();
                v.sort_by(f64::total_cmp);
                let median = v[v.len() / 2];
                if median >= problem::FAILED_VIOLATION {
                    1e3
                } else {
                    median
                }
            });
            // Epsilon falls as (1 - used / 0.7)^3 to 0 at 70 % of the phase.
            let epsilon = if used < 0.7 {
                eps0 * (1.0 - used / 0.7).powi(3)
            } else {
                0.0
            };
            let keys: Vec<(f64, f64)> = candidates
                .iter()
                .map(|(_, d, a)| search_key(a, *d, epsilon))
                .collect();
            let mut order: Vec<usize> = (0..keys.len()).collect();
            order.sort_by(|&i, &j| {
                keys[i]
                    .0
                    .total_cmp(&keys[j].0)
                    .then(keys[i].1.total_cmp(&keys[j].1))
            });
            let top = order[0];
            if elite_key.is_none_or(|k| better(keys[top], k)) {
                elite_key = Some(keys[top]);
                elite = Some(xs[top].clone());
            } else if let Some(k) = elite_key.as_mut() {
                // Epsilon moved: re-rank the elite under the current epsilon.
                if let Some(i) = xs.len().checked_sub(1) {
                    *k = keys[i];
                }
            }
            cma.tell(&xs, &order);
            // The run's best (strict feasibility first).
            let mut improved = false;
            let gen_best = order[0];
            for (s, _, a) in &candidates {
                if a.feasible()
                    && (best_feasible_height.is_nan() || a.height > best_feasible_height)
                {
                    best_feasible_height = a.height;
                }
                if better_best(a, &best.assessment) {
                    best.settings = s.clone();
                    best.assessment = a.clone();
                    best.evaluation = *evaluations;
                    best.phase = phase;
                    improved = true;
                }
            }
            // Convergence tests, only once epsilon is 0.
            let strict = key(&candidates[gen_best].2, 0.0, 0.0);
            if epsilon == 0.0 {
                match phase_best {
                    Some(b) if !better((strict.0, strict.1 + 1e-9), b) => since_improvement += 1,
                    _ => {
                        phase_best = Some(strict);
                        since_improvement = 0;
                    }
                }
                let all_feasible = candidates.iter().all(|(_, _, a)| a.feasible());
                let heights = candidates.iter().map(|(_, _, a)| a.height);
                let hi = heights.clone().fold(f64::NEG_INFINITY, f64::max);
                let lo = heights.fold(f64::INFINITY, f64::min);
                if all_feasible && hi - lo < 1e-8 {
                    flat_generations += 1;
                } else {
                    flat_generations = 0;
                }
            }
            progress(&Progress {
                phase,
                generation: cma.generation,
                evaluations: *evaluations,
                seconds: clock.elapsed(),
                budget_fraction: clock_fraction(clock, *evaluations),
                sigma: cma.sigma,
                epsilon,
                improved,
                generation_height: candidates[gen_best].2.search_height,
                generation_violation: candidates[gen_best].2.search_violation,
                median_violation: {
                    let mut v: Vec<f64> = candidates
                        .iter()
                        .map(|(_, _, a)| a.search_violation)
                        .collect();
                    v.sort_by(f64::total_cmp);
                    v[v.len() / 2]
                },
                best,
            });
            if epsilon == 0.0 {
                if flat_generations >= 10
                    || (cma.max_std() < 1e-7 && candidates[gen_best].2.feasible())
                {
                    break StopReason::Tolerance;
                }
                if since_improvement >= stagnation_limit {
                    break StopReason::Stagnation;
                }
            }
            if cma.condition() > 1e14 || !cma.sigma.is_finite() {
                break StopReason::IllConditioned;
            }
        };
        PhaseReport {
            phase,
            generations: cma.generation,
            evaluations: *evaluations - budget.e0,
            seconds: clock.elapsed() - budget.t0,
            stop: stop_reason,
            best_feasible_height,
            how: How::Cmaes,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct PhaseBudget {
    t0: f64,
    seconds: f64,
    e0: usize,
    evaluations: usize,
}

impl PhaseBudget {
    /// Share of this phase's budget used (the larger of time and evaluations).
    fn fraction(&self, now: f64, evaluations: usize) -> f64 {
        let mut f = if self.seconds > 0.0 {
            (now - self.t0) / self.seconds
        } else {
            1.0
        };
        if self.evaluations > 0 {
            f = f.max((evaluations - self.e0) as f64 / self.evaluations as f64);
        }
        f.clamp(0.0, 1.0)
    }
}

fn clock_fraction(clock: &Clock, evaluations: usize) -> f64 {
    let mut f = if clock.seconds > 0.0 {
        clock.elapsed() / clock.seconds
    } else {
        1.0
    };
    if clock.evaluations > 0 {
        f = f.max(evaluations as f64 / clock.evaluations as f64);
    }
    f.clamp(0.0, 1.0)
}

/// The SQP's options for a problem (scaled node units).
fn sqp_options(
    problem: &Problem,
    (row_group, row_key): (Vec<usize>, Vec<usize>),
) -> sqp::SqpOptions {
    let (lower, upper) = problem.bounds();
    sqp::SqpOptions {
        lower,
        upper,
        row_group,
        row_key,
        groups: nlp::GROUPS,
        fd_step: problem.config.fd_step,
        radius: 0.01,
        max_radius: 0.2,
        min_radius: 1e-8,
        penalty: 10.0,
        max_penalty: 1e5,
        step_tolerance: 1e-7,
        feasibility_tolerance: 1e-9,
    }
}

fn sqp_stop(stop: sqp::SqpStop) -> StopReason {
    match stop {
        sqp::SqpStop::Converged => StopReason::Converged,
        sqp::SqpStop::TrustRegion => StopReason::TrustRegion,
        sqp::SqpStop::Infeasible => StopReason::Infeasible,
        sqp::SqpStop::Caller => StopReason::Budget,
        sqp::SqpStop::EvaluationFailed => StopReason::EvaluationFailed,
    }
}

/// The SQP on [`nlp::simulated`] of `problem` (holding `targets`); with
/// `replay_steps`, derivatives and trial points by internal numerical
/// differentiation ([`nlp::Replayed`]; one simulation more per derivative
/// than plain forward differences).
fn minimize_simulated(
    problem: &Problem,
    targets: &nlp::Targets,
    x0: DVector<f64>,
    options: &sqp::SqpOptions,
    stop: impl FnMut(usize) -> bool,
    progress: impl FnMut(&sqp::Iteration),
) -> sqp::SqpResult {
    let f = |x: &DVector<f64>| nlp::simulated(problem, x, targets);
    if !problem.config.replay_steps {
        return sqp::minimize(&f, x0, options, stop, progress);
    }
    let replayed = nlp::Replayed::new(problem, targets);
    let derivatives = sqp::Derivatives {
        evaluate: |x: &DVector<f64>, _: &sqp::Response| replayed.derivatives(x, options),
        near: |x: &DVector<f64>| replayed.near(x),
        cost: x0.len() + 1,
    };
    sqp::minimize_with(&f, &derivatives, x0, options, stop, progress)
}

/// Where a shooting stage takes its boundary states from.
enum ShootFrom<'a> {
    /// The guess's path.
    Path(&'a guess::Path),
    /// The simulation of the stage's nodes.
    Simulation,
    /// Given states (a previous shooting stage's).
    States(Vec<crate::simulate::State>),
}

/// The start that runs alongside the first (on another thread) when every
/// node is free and only time is budgeted: the second shooting start
/// (path `SHOOTING_PATHS[1]`). Alone, a start keeps little more than one
/// core busy (its QP solves are serial: 114 % CPU for a 22 s run on two
/// cores), so the pair takes 27.5-28.4 s of a 30 s budget at 192 % CPU.
/// As the only start (no passive torques, three fd steps), path 0 reached
/// 0.2989-0.3005 m and path 2 0.2944-0.3004 m; side by side, no passive
/// torques gave 0.2989-0.3003 m against 0.2950-0.3002 m for path 2 alone
/// (NOTES.md, session 8, table T).
const ALONGSIDE: usize = 2;
/// The start that runs alongside the first when curves are locked (task
/// 9): the homotopy start (start 1), not the second shooting start.
/// Session 10 (30 s, three fd steps, interleaved with the sequential
/// build): both torques feasible in 3 of 3 runs, median 0.1298 m, against
/// 2 of 3 and 0.0976 m; ligaments median 0.1329 m against 0.1330 m, worst
/// run 0.1298 m against 0.1068 m (NOTES.md, session 10, table W).
const ALONGSIDE_LOCKED: usize = 1;
/// Iterations of the path problem of a guess (each a few milliseconds).
const PATH_ITERATIONS: usize = 150;
/// Most starts of the SQP method when time is left after `starts`.
const EXTRA_STARTS: usize = 6;
/// Levenberg-Marquardt iterations of the tracking fit of a guess.
const TRACK_ITERATIONS: usize = 30;
/// Share of a start's time (or evaluations) the multiple-shooting stage
/// may take; then the closing stage, then single shooting from its
/// result, which mostly repairs the violations its simulation shows.
/// Session 4: from the countermovement path the shooting stage is still
/// climbing when it is stopped (no passive torques: 0.2966 m after 5700
/// evaluations, 0.3003 m after 15000), so it gets most of the time (was
/// 0.7; 0.85 until the closing stage took a tenth in session 6).
const SHOOTING_SHARE: f64 = 0.8;
/// End of the closing stage ([`shooting::Shooting::closed`]), as a share
/// of the start's time: it gets a tenth, the single-shooting stage the
/// last tenth.
const CLOSED_SHARE: f64 = 0.9;
/// Initial trust radius of the shooting stage (scaled units).
const SHOOTING_RADIUS: f64 = 0.05;
/// Initial trust radius of the closing stage: it starts next to its
/// answer (the steps at the end of the shooting stage are 2e-3 ... 1e-2).
const CLOSING_RADIUS: f64 = 0.01;
/// Weight of a shooting start in the split of the budget (the others 1;
/// with locked curves, the weight of the other starts): the first
/// shooting start is the one that reaches the collocation optimum's
/// basin, so it got 4 of the first two starts' 5 shares (24 s of 30; was
/// 2 of 3). Since session 8 the first pair runs side by side under a time
/// budget, so the shares split an evaluation budget (or one thread's
/// time) and the starts after the pair. Not separately measured: with the
/// other session-4 changes, none 0.2808 -> 0.2981 m in 30 s (loads 3 and
/// 1.7).
const SHOOTING_WEIGHT: f64 = 4.0;

impl Optimizer {
    /// The multiple-shooting stage of a start: the SQP on the free nodes
    /// and the states at the piece boundaries ([`shooting`]), from the
    /// nodes of `guessed` and the states `from`, with the initial trust
    /// radius `radius`. `accepted(settings,
    /// evaluations, radius, penalty)` is told every accepted iteration.
    /// Returns the final point and the evaluations used.
    fn shoot(
        &self,
        ms: &shooting::Shooting,
        from: ShootFrom<'_>,
        guessed: &Settings,
        radius: f64,
        stop: &mut dyn FnMut(usize) -> bool,
        accepted: &mut dyn FnMut(Settings, usize, f64, f64),
    ) -> (DVector<f64>, usize) {
        let p = &self.problem;
        let c = &p.config;
        let nodes = p.encode(guessed);
        let states = match from {
            ShootFrom::Path(path) => path_states(ms, path, &p.base),
            ShootFrom::Simulation => simulated_states(ms, &ground_off(guessed)),
            ShootFrom::States(states) => Some(states),
        };
        let Some(states) = states else {
            return (ms.encode(&nodes, &[]), 0);
        };
        let x0 = ms.encode(&nodes, &states);
        let Some((row_group, row_key)) = ms.groups(&x0) else {
            return (x0, 1);
        };
        let (lower, upper) = ms.bounds();
        let options = sqp::SqpOptions {
            lower,
            upper: upper.clone(),
            row_group,
            row_key,
            groups: nlp::GROUPS,
            fd_step: c.fd_step,
            radius,
            max_radius: 0.5,
            min_radius: 1e-8,
            penalty: 10.0,
            max_penalty: 1e5,
            step_tolerance: 1e-7,
            feasibility_tolerance: 1e-9,
        };
        let f = |x: &DVector<f64>| ms.evaluate(x);
        let derivatives = sqp::Derivatives {
            evaluate: |x: &DVector<f64>, r: &sqp::Response| {
                ms.derivatives(x, r, c.fd_step, &upper, c.replay_steps)
                    .map(|(g, j)| (g, j, None))
            },
            near: f,
            cost: ms.derivative_cost(),
        };
        let r = sqp::minimize_with(&f, &derivatives, x0, &options, stop, |it| {
            if it.accepted {
                accepted(ms.settings(it.x), it.evaluations, it.radius, it.penalty);
            }
        });
        (r.x, r.evaluations + 1)
    }
}

impl Optimizer {
    /// The SQP method: for each start, a constructive inverse-dynamics
    /// guess ([`guess`]) refined by the trust-region SQP ([`sqp`]) on the
    /// free numbers, through a multiple-shooting stage (even starts) or a
    /// tracking fit (odd starts). With locked curves, the odd starts'
    /// guess is first carried by the SQP on all curves, with the locked
    /// nodes as equality constraints (a homotopy from the free jump to
    /// the locked one), then shot and refined on the free ones. Under a
    /// time budget the first pair of starts runs side by side.
    fn run_sqp(&self, stop: &AtomicBool, mut progress: impl FnMut(&Progress)) -> OptimizeResult {
        let p = &self.problem;
        let c = &p.config;
        let clock = Clock {
            start: Instant::now(),
            seconds: c.budget_seconds,
            evaluations: c.max_evaluations,
        };
        let mut evaluations = 1usize;
        let base = p.decode(&p.encode(&p.base));
        let first = assess(&base, c);
        let mut best = Best {
            settings: base,
            assessment: first,
            evaluation: 1,
            phase: Phase::Initial,
        };
        let mut phases = Vec::new();
        let initial = best.assessment.clone();
        progress(&Progress {
            phase: Phase::Initial,
            generation: 0,
            evaluations,
            seconds: clock.elapsed(),
            budget_fraction: 0.0,
            sigma: 0.0,
            epsilon: 0.0,
            improved: true,
            generation_height: initial.height,
            generation_violation: initial.violation,
            median_violation: initial.violation,
            best: &best,
        });
        if p.dim() == 0 {
            return OptimizeResult {
                best,
                evaluations,
                seconds: clock.elapsed(),
                stop: StopReason::NothingFree,
                converged: true,
                phases,
            };
        }
        // Until a start reports: when none does (every guess, or its first
        // simulation, failed), the run did not converge but failed.
        let mut overall = StopReason::EvaluationFailed;
        let mut best_phase_converged = false;
        // With multiple shooting on (and possible: no free pose or
        // duration), the even starts shoot.
        // The search stages of a shooting start (its path and the multiple
        // shooting) run with the ground torque off, i.e. with the foot's
        // `toe <= 0` of that problem: the stiff, kinked ground torque
        // (jumper-model.md) spoils their linear models (with it, shooting
        // stopped 13-23 % below the no-ground heights), and a jump that
        // keeps the heel off the floor is a jump of the real problem too,
        // which the single-shooting stage then refines with the ground on.
        // "Off the floor" means with a gap (`nlp::FloorClearance`): a heel
        // that grazes the floor meets the ground torque's damper. The gap
        // comes in at the closing stage: the path and the loose shooting
        // stage search without it, as for no passive torques (with it
        // from the start, 3 of 5 runs stopped at 0.2952-0.2986 m instead
        // of 0.3006-0.3009 m; NOTES.md, session 9).
        // The single-shooting stage keeps the same gap (`local`): without
        // it, that stage let the heel sink back to 1e-6 rad above the floor,
        // where a 1e-3 N m change of a node makes it touch (a kink of the
        // height that stalled the SQP). Candidates are judged without it.
        let floor = p
            .base
            .passive
            .ground
            .then_some(nlp::FloorClearance::DEFAULT);
        let search = Problem::new(&ground_off(&p.base), c);
        let gapped = search.clone().with_floor_clearance(floor);
        let local = p.clone().with_floor_clearance(floor);
        let shooting_forms = if c.guess && c.shooting_pieces > 0 {
            ShootingForms::new(&search, &gapped, c.shooting_pieces)
        } else {
            None
        };
        let shoots = shooting_forms.is_some();
        let all_free = p.dim() == CURVES.len() * NODES;
        let curves_locked = !c.locked_curves().is_empty();
        let starts = if c.guess { c.starts } else { 1 };
        // Starts beyond `starts` while at least a quarter of the budget is left.
        let most = if c.guess { starts.max(EXTRA_STARTS) } else { 1 };
        let cx = StartContext {
            clock: &clock,
            stop,
            search: &search,
            local: &local,
            shooting: shooting_forms.as_ref(),
            shoots,
            floor,
        };
        // With a time budget only and two threads, the first shooting
        // start and its partner run side by side (see ALONGSIDE and
        // ALONGSIDE_LOCKED); with only some nodes of free curves locked,
        // one after another (not measured side by side). With the pose or
        // duration free there is no shooting stage, and no pair.
        let partner = if all_free {
            Some(ALONGSIDE)
        } else if curves_locked {
            Some(ALONGSIDE_LOCKED)
        } else {
            None
        };
        let pair = partner
            .filter(|_| {
                c.guess
                    && shoots
                    && clock.evaluations == 0
                    && starts > 1
                    && rayon::current_num_threads() > 1
            })
            .map(|j| [0, j]);
        for k in 0..most {
            if pair.is_some_and(|[_, j]| k == j) {
                continue;
            }
            if stop.load(Ordering::Relaxed) {
                overall = StopReason::Stopped;
                break;
            }
            let t0 = clock.elapsed();
            let e0 = evaluations;
            let left = (clock.seconds - t0).max(0.0);
            if k >= starts && left < 0.25 * clock.seconds {
                break;
            }
            let left_evaluations =
                (clock.evaluations > 0).then(|| clock.evaluations.saturating_sub(evaluations));
            if k >= 1
                && let Some(first) = phases.first()
                && !room_for_another(first, left, left_evaluations)
            {
                break;
            }
            // A start's share of what is left: a shooting start counts
            // more (it needs the time; see SHOOTING_WEIGHT) unless curves
            // are locked (task 9), where the other starts (the homotopy)
            // count more. Task 9 at 10000 evaluations, three
            // finite-difference steps, while the shooting stage still kept
            // the floor gap: none feasible with equal shares, one (0.124 m)
            // with these. Without the gap (session 9) the shooting start
            // reaches feasible jumps too, but equal shares under a 30 s
            // budget still lost (both torques median 0.1203 m against
            // 0.1298 m side by side; session 10). Under a time budget the
            // first pair runs side by side, so these shares split an
            // evaluation budget and the starts after the pair.
            let weight = |j: usize| {
                let shooting_start = shoots && j.is_multiple_of(2);
                if shooting_start != curves_locked {
                    SHOOTING_WEIGHT
                } else {
                    1.0
                }
            };
            let planned: f64 = (k..starts.max(k + 1)).map(weight).sum();
            let deadline = t0 + left * weight(k) / planned;
            let eval_deadline = if clock.evaluations > 0 {
                let rest = clock.evaluations.saturating_sub(e0);
                Some(e0 + (rest as f64 * weight(k) / planned).ceil() as usize)
            } else {
                None
            };
            let reports: Vec<PhaseReport> = if k == 0
                && let Some(pair) = pair
            {
                // Both with the whole budget: each runs about as fast as
                // alone, and the skip rule below ends the run after them.
                let budget = StartBudget {
                    t0,
                    e0,
                    deadline: t0 + left,
                    eval_deadline: None,
                };
                let runs = self.run_side_by_side(&cx, pair, budget, &mut best, &mut progress);
                evaluations = runs[1].evaluations;
                runs.into_iter().filter_map(|r| r.report).collect()
            } else {
                let budget = StartBudget {
                    t0,
                    e0,
                    deadline,
                    eval_deadline,
                };
                let run = self.run_start(&cx, k, budget, &mut best, &mut progress);
                evaluations = run.evaluations;
                run.report.into_iter().collect()
            };
            let Some(reason) = reports.last().map(|r| r.stop) else {
                continue;
            };
            for report in reports {
                if best.phase == report.phase {
                    best_phase_converged = report.stop.converged();
                }
                phases.push(report);
            }
            overall = reason;
            if matches!(reason, StopReason::Stopped) {
                break;
            }
            if clock.elapsed() >= clock.seconds {
                overall = StopReason::Budget;
                break;
            }
            if clock.evaluations > 0 && evaluations >= clock.evaluations {
                overall = StopReason::Evaluations;
                break;
            }
        }
        OptimizeResult {
            best,
            evaluations,
            seconds: clock.elapsed(),
            stop: overall,
            converged: best_phase_converged,
            phases,
        }
    }
}

/// What one start of the SQP method leaves: the evaluations count after
/// it and its report (`None` when its guess or its first simulation
/// failed).
struct StartRun {
    evaluations: usize,
    report: Option<PhaseReport>,
}

/// When a start began and where its budget ends.
#[derive(Debug, Clone, Copy)]
struct StartBudget {
    t0: f64,
    e0: usize,
    deadline: f64,
    eval_deadline: Option<usize>,
}

/// What every start of one run of the SQP method shares.
struct StartContext<'a> {
    clock: &'a Clock,
    stop: &'a AtomicBool,
    /// The problem of the search stages (ground torque off, no floor gap).
    search: &'a Problem,
    /// The problem of the single-shooting stage.
    local: &'a Problem,
    shooting: Option<&'a ShootingForms<'a>>,
    shoots: bool,
    floor: Option<nlp::FloorClearance>,
}

/// The two multiple-shooting forms of a shooting start, both of the
/// problem with the ground torque off.
struct ShootingForms<'a> {
    /// The shooting stage's: loose defects, no floor gap.
    search: shooting::Shooting<'a>,
    /// The closing stage's: defects closed, the heel kept off the floor
    /// by the gap (when the ground torque is on).
    closing: shooting::Shooting<'a>,
}

impl<'a> ShootingForms<'a> {
    /// `search` and `gapped` are the same problem, without and with the
    /// floor gap.
    fn new(search: &'a Problem, gapped: &'a Problem, pieces: usize) -> Option<Self> {
        Some(ShootingForms {
            search: shooting::Shooting::new(search, pieces)?,
            closing: shooting::Shooting::new(gapped, pieces)?.closed(),
        })
    }
}

impl Optimizer {
    /// Start `k` of the SQP method ([`Optimizer::run_sqp`]): its guess, its
    /// homotopy (locked curves) or multiple-shooting stage, and the
    /// single-shooting SQP, every accepted point assessed into `best`.
    fn run_start(
        &self,
        cx: &StartContext,
        k: usize,
        budget: StartBudget,
        best: &mut Best,
        mut progress: &mut dyn FnMut(&Progress),
    ) -> StartRun {
        let p = &self.problem;
        let c = &p.config;
        let (clock, stop, shoots, floor) = (cx.clock, cx.stop, cx.shoots, cx.floor);
        let StartBudget {
            t0,
            e0,
            deadline,
            eval_deadline,
        } = budget;
        let mut evaluations = e0;
        let phase = Phase::Start(k);
        let out_of_budget = |evals: usize| {
            stop.load(Ordering::Relaxed)
                || clock.elapsed() >= deadline.min(clock.seconds)
                || eval_deadline.is_some_and(|e| evals >= e)
        };
        // With multiple shooting on, the starts alternate: even starts
        // shoot from the paths in the order of `SHOOTING_PATHS`, odd
        // ones fit path k / 2 by single shooting (all curves free; the
        // previous method) or run the homotopy from it (locked curves);
        // the best of all wins.
        // Under activation (no shooting) the starts take the paths in the
        // shooting order too, the countermovement first: without passive
        // torques, 60 s, paths 0 and 1 stopped at 0.2105 and 0.2128 m and
        // path 2 reached 0.2795 m (NOTES.md, session 17, when each
        // activation started at its excitation).
        let shooting = cx.shooting.filter(|_| k.is_multiple_of(2));
        let activated = p.base.activation.is_some();
        let path_index = match (shooting, shoots) {
            (Some(_), _) => guess::SHOOTING_PATHS[(k / 2) % guess::SHOOTING_PATHS.len()],
            (None, true) => k / 2,
            (None, false) if activated => guess::SHOOTING_PATHS[k % guess::SHOOTING_PATHS.len()],
            (None, false) => k,
        };
        // The guess.
        let (path, _) = if c.guess {
            guess::optimize_path(
                if shooting.is_some() { cx.search } else { p },
                &guess::start_path(path_index, p.base.controls.duration),
                PATH_ITERATIONS,
                || out_of_budget(evaluations),
            )
        } else {
            let start = guess::start_path(k, p.base.controls.duration);
            (start, sqp::SqpStop::Caller)
        };
        let Some(guessed) = guess::path_settings(&p.base, &path) else {
            return StartRun {
                evaluations,
                report: None,
            };
        };
        let mut phase_best_height = f64::NAN;
        let mut generation = 0usize;
        let locked = c.locked_curves();
        let mut start_settings = if c.guess { guessed } else { p.base.clone() };
        let homotopy = !locked.is_empty() && c.guess && shooting.is_none();
        if homotopy {
            // Homotopy: every curve free, the locked nodes held by constraints.
            let full_config = OptimizeSettings {
                free_curves: CURVES.iter().map(|s| s.to_string()).collect(),
                free_nodes: None,
                ..c.clone()
            };
            let full = Problem::new(&p.base, &full_config).with_floor_clearance(floor);
            let x0 = full.encode(&start_settings);
            let targets: Vec<(usize, f64)> = full
                .variables
                .iter()
                .enumerate()
                .filter_map(|(i, v)| match *v {
                    Variable::Node { curve, node } if locked.contains(&curve) => {
                        Some((i, p.base.controls.curves()[curve][node] / full.scale(i)))
                    }
                    _ => None,
                })
                .collect();
            evaluations += 1;
            if let Some(groups) = nlp::simulated_groups(&full, &x0, &targets) {
                let options = sqp_options(&full, groups);
                let mut homotopy_deadline_hit = false;
                let e_start = evaluations;
                let r = minimize_simulated(
                    &full,
                    &targets,
                    x0,
                    &options,
                    |e| {
                        // Half of the start's budget for the homotopy.
                        let t_half = t0 + 0.5 * (deadline - t0);
                        let e_half = eval_deadline.map(|d| e0 + d.saturating_sub(e0) / 2);
                        homotopy_deadline_hit =
                            clock.elapsed() >= t_half || e_half.is_some_and(|h| e_start + e >= h);
                        out_of_budget(e_start + e) || homotopy_deadline_hit
                    },
                    |it| {
                        generation += 1;
                        if it.accepted && it.iteration % 5 == 0 {
                            progress(&Progress {
                                phase,
                                generation,
                                evaluations: e_start + it.evaluations,
                                seconds: clock.elapsed(),
                                budget_fraction: clock_fraction(clock, e_start + it.evaluations),
                                sigma: it.radius,
                                epsilon: it.penalty,
                                improved: false,
                                generation_height: -it.response.objective * nlp::HEIGHT_SCALE,
                                generation_violation: it.violation,
                                median_violation: it.violation,
                                best,
                            });
                        }
                    },
                );
                evaluations = e_start + r.evaluations;
                start_settings = full.decode(&r.x);
            }
        }
        // With locked curves the homotopy's jump is shot too: the
        // shooting form's rows are less curved than single shooting's,
        // where the homotopy's SQP stalls (NOTES.md, session 5).
        let shooting_stage = shooting.or(if homotopy { cx.shooting } else { None });
        if let Some(forms) = shooting_stage {
            let ms = &forms.search;
            // Multiple shooting from the path's (or the homotopy jump's)
            // states and torques, then the same with the defects closed,
            // then single shooting (below) from its nodes.
            let e_start = evaluations;
            let share_deadlines = |share: f64| {
                (
                    t0 + share * (deadline - t0),
                    eval_deadline
                        .map(|d| e_start + (share * d.saturating_sub(e_start) as f64) as usize),
                )
            };
            let (ms_deadline, ms_eval_deadline) = share_deadlines(SHOOTING_SHARE);
            let (closed_deadline, closed_eval_deadline) = share_deadlines(CLOSED_SHARE);
            // The single-shooting stage starts from the shooting iterate
            // whose simulation is best by the penalty's measure, not
            // from the last one: the defects the shooting stage allows
            // grow along the unstable jump, and the last iterate's
            // simulation may be several units outside (seen: 6).
            let mut polish_from: Option<(f64, Settings)> = None;
            let mut on_accepted = |mut settings: Settings, evals: usize, radius, penalty| {
                settings.passive = p.base.passive;
                generation += 1;
                let a = consider(
                    &Candidate {
                        settings: settings.clone(),
                        phase,
                        generation,
                        evaluations: e_start + evals,
                        radius,
                        penalty,
                    },
                    c,
                    clock,
                    best,
                    &mut progress,
                );
                raise_feasible(&mut phase_best_height, &a);
                let merit = a.height / nlp::HEIGHT_SCALE - a.violation;
                if merit.is_finite() && polish_from.as_ref().is_none_or(|(m, _)| merit > *m) {
                    polish_from = Some((merit, settings));
                }
            };
            // From the path's states, or after the homotopy from its
            // jump's simulated states.
            let from = if homotopy {
                ShootFrom::Simulation
            } else {
                ShootFrom::Path(&path)
            };
            let (x, used) = self.shoot(
                ms,
                from,
                &start_settings,
                SHOOTING_RADIUS,
                &mut |e| {
                    out_of_budget(e_start + e)
                        || clock.elapsed() >= ms_deadline
                        || ms_eval_deadline.is_some_and(|d| e_start + e >= d)
                },
                &mut on_accepted,
            );
            // The closing stage: the defects held 100 times tighter,
            // from the shooting stage's point, so that the jump's own
            // simulation stays near the shooting trajectory, and the heel
            // off the floor by the gap.
            let closed = &forms.closing;
            let (x, closing) = self.shoot(
                closed,
                ShootFrom::States(ms.states(&x)),
                &ms.settings(&x),
                CLOSING_RADIUS,
                &mut |e| {
                    out_of_budget(e_start + used + e)
                        || clock.elapsed() >= closed_deadline
                        || closed_eval_deadline.is_some_and(|d| e_start + used + e >= d)
                },
                &mut |settings, evals, radius, penalty| {
                    on_accepted(settings, used + evals, radius, penalty)
                },
            );
            evaluations += used + closing;
            start_settings = polish_from.map_or_else(|| closed.settings(&x), |(_, s)| s);
            start_settings.passive = p.base.passive;
        } else if locked.is_empty() && c.guess {
            // Fit the nodes so that the simulated motion follows the path.
            let e_start = evaluations;
            let (x, _residual, used) = guess::track(
                p,
                &path,
                p.encode(&start_settings),
                TRACK_ITERATIONS,
                c.fd_step * 10.0,
                |e| out_of_budget(e_start + e),
            );
            evaluations += used;
            start_settings = p.decode(&x);
        }
        // The local method on the free numbers.
        let x0 = p.encode(&start_settings);
        evaluations += 1;
        let Some(groups) = nlp::simulated_groups(cx.local, &x0, &[]) else {
            return StartRun {
                evaluations,
                report: None,
            };
        };
        let options = sqp_options(cx.local, groups);
        let e_start = evaluations;
        let r = minimize_simulated(
            cx.local,
            &[],
            x0,
            &options,
            |e| out_of_budget(e_start + e),
            |it| {
                generation += 1;
                if it.accepted {
                    let a = consider(
                        &Candidate {
                            settings: p.decode(it.x),
                            phase,
                            generation,
                            evaluations: e_start + it.evaluations,
                            radius: it.radius,
                            penalty: it.penalty,
                        },
                        c,
                        clock,
                        best,
                        &mut progress,
                    );
                    raise_feasible(&mut phase_best_height, &a);
                }
            },
        );
        evaluations = e_start + r.evaluations + 1;
        let reason = sqp_stop(r.stop);
        let reason = if matches!(reason, StopReason::Budget) {
            if stop.load(Ordering::Relaxed) {
                StopReason::Stopped
            } else if eval_deadline.is_some_and(|e| evaluations >= e) {
                StopReason::Evaluations
            } else {
                StopReason::Budget
            }
        } else {
            reason
        };
        let a = consider(
            &Candidate {
                settings: p.decode(&r.x),
                phase,
                generation,
                evaluations,
                radius: 0.0,
                penalty: 0.0,
            },
            c,
            clock,
            best,
            &mut progress,
        );
        raise_feasible(&mut phase_best_height, &a);
        StartRun {
            evaluations,
            report: Some(PhaseReport {
                phase,
                generations: generation,
                evaluations: evaluations - e0,
                seconds: clock.elapsed() - t0,
                stop: reason,
                best_feasible_height: phase_best_height,
                how: if c.guess {
                    How::Path {
                        path: path_index,
                        homotopy,
                        multiple_shooting: shooting_stage.is_some(),
                    }
                } else {
                    How::Input
                },
            }),
        }
    }
}

/// Whether a start after the first gets at least as much of the budget as
/// the first used: `left_seconds` of time and, with an evaluation budget,
/// `left_evaluations`. One with less ends in a worse optimum: with all
/// curves free and 30 s, the first start took 17-26 s and the second never
/// won (its best 0.14-0.29 m against 0.29-0.30 m, NOTES.md tables G and
/// H), so the run ends there. Restarting the SQP from the best point
/// instead gained nothing (NOTES.md, session 7). "As much" is up to
/// [`ROOM_SLACK`]: a first start cut at its share of the budget overshoots
/// it by an iteration, which must not cost the second start its turn.
fn room_for_another(
    first: &PhaseReport,
    left_seconds: f64,
    left_evaluations: Option<usize>,
) -> bool {
    let enough = |left: f64, used: f64| left >= (1.0 - ROOM_SLACK) * used;
    enough(left_seconds, first.seconds)
        && left_evaluations.is_none_or(|e| enough(e as f64, first.evaluations as f64))
}

/// How far short of the first start's time (or evaluations) the rest of the
/// budget may fall and still start another, as a fraction: with two starts
/// under activation (no side-by-side pair), the first, cut at 15 s of 30,
/// ran 15.05 s and the run ended with 14.95 s unused (session 17).
const ROOM_SLACK: f64 = 0.05;

/// A point the SQP reached, to be assessed as a candidate for the best.
struct Candidate {
    settings: Settings,
    phase: Phase,
    generation: usize,
    evaluations: usize,
    radius: f64,
    penalty: f64,
}

/// Raises a phase's best feasible height (NaN: none yet) to `a`'s.
fn raise_feasible(best_height: &mut f64, a: &Assessment) {
    if a.feasible() && (best_height.is_nan() || a.height > *best_height) {
        *best_height = a.height;
    }
}

/// The state `(q, u)` of angles and speeds.
fn stacked_state(q: [f64; 4], u: [f64; 4]) -> crate::simulate::State {
    crate::simulate::State::from_fn(|i, _| if i < 4 { q[i] } else { u[i - 4] })
}

/// The path's states at the inner piece boundaries of `ms`.
fn path_states(
    ms: &shooting::Shooting,
    path: &guess::Path,
    base: &Settings,
) -> Option<Vec<crate::simulate::State>> {
    let model = base.model();
    let tf = base.controls.duration;
    let quintics = guess::Quintics::new(&model, path, base.pose.q0(), tf)?;
    let bounds = ms.boundaries();
    Some(
        bounds[1..bounds.len() - 1]
            .iter()
            .map(|&t| {
                let s = quintics.state(t);
                stacked_state(s.q.into(), s.u.into())
            })
            .collect(),
    )
}

/// The simulated states of `settings` at the inner piece boundaries of
/// `ms` (the output samples nearest them: the boundaries are on the 1 ms
/// output grid).
fn simulated_states(
    ms: &shooting::Shooting,
    settings: &Settings,
) -> Option<Vec<crate::simulate::State>> {
    let result = crate::simulate::simulate(settings, &problem::sim_options()).ok()?;
    let bounds = ms.boundaries();
    bounds[1..bounds.len() - 1]
        .iter()
        .map(|&t| {
            let s = result
                .samples
                .iter()
                .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))?;
            Some(stacked_state(s.q, s.u))
        })
        .collect()
}

/// `settings` with the ground torque off.
fn ground_off(settings: &Settings) -> Settings {
    let mut off = settings.clone();
    off.passive.ground = false;
    off
}

/// Assesses `candidate` (one simulation, as `jumper simulate`), keeps it
/// if it beats the best, and reports the progress.
fn consider(
    candidate: &Candidate,
    config: &OptimizeSettings,
    clock: &Clock,
    best: &mut Best,
    progress: &mut impl FnMut(&Progress),
) -> Assessment {
    let a = assess(&candidate.settings, config);
    let improved = better_best(&a, &best.assessment);
    if improved {
        best.settings = candidate.settings.clone();
        best.assessment = a.clone();
        best.evaluation = candidate.evaluations;
        best.phase = candidate.phase;
    }
    progress(&Progress {
        phase: candidate.phase,
        generation: candidate.generation,
        evaluations: candidate.evaluations,
        seconds: clock.elapsed(),
        budget_fraction: clock_fraction(clock, candidate.evaluations),
        sigma: candidate.radius,
        epsilon: candidate.penalty,
        improved,
        generation_height: a.height,
        generation_violation: a.violation,
        median_violation: a.violation,
        best,
    });
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The report names each start's path, with the countermovement of
    /// the paths that dip, and the stages it runs.
    #[test]
    fn a_start_is_described_by_its_path_and_stages() {
        let how = |path, homotopy, multiple_shooting| {
            How::Path {
                path,
                homotopy,
                multiple_shooting,
            }
            .to_string()
        };
        let dips: Vec<usize> = (0..6)
            .filter(|&k| guess::start_path(k, 0.5).dip.iter().any(|&d| d > 0.0))
            .collect();
        assert_eq!(dips, [2, 4]);
        assert_eq!(
            how(2, false, true),
            "path 2 (countermovement): multiple, then single shooting"
        );
        assert_eq!(
            how(0, true, true),
            "path 0: homotopy, then multiple and single shooting"
        );
        assert_eq!(How::Input.to_string(), "the SQP from the input's nodes");
    }

    #[test]
    fn a_later_start_runs_only_with_what_the_first_used_left() {
        let first = PhaseReport {
            phase: Phase::Start(0),
            generations: 40,
            evaluations: 1000,
            seconds: 20.0,
            stop: StopReason::TrustRegion,
            best_feasible_height: 0.3,
            how: How::Input,
        };
        assert!(!room_for_another(&first, 10.0, None));
        assert!(room_for_another(&first, 20.0, None));
        assert!(room_for_another(&first, 25.0, Some(1000)));
        // Up to ROOM_SLACK (5 %) short of it still starts another ...
        assert!(room_for_another(&first, 19.0, Some(950)));
        // ... and no more.
        assert!(!room_for_another(&first, 25.0, Some(949)));
        assert!(!room_for_another(&first, 18.9, Some(5000)));
    }
}
