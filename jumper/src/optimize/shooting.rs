//! The jump by multiple shooting (Bock & Plitt 1984), for [`super::sqp`].
//!
//! Single shooting integrates the whole 0.5 s from the squat, an unstable
//! equilibrium: a change early in the push grows about 1800-fold by the
//! end, so the linear models of the SQP hold only for tiny steps, and a
//! motion the open loop cannot follow (a countermovement's fall) is out of
//! reach. Multiple shooting cuts the jump into `K` pieces at `t_k = k tf /
//! K`. The state `s_k` at the start of every piece after the first is a
//! variable too, each piece is integrated from its own `s_k`, and
//! continuity `y(t_{k+1}; s_k) = s_{k+1}` is a constraint (the "defects",
//! [`super::nlp::GROUP_DEFECT`]). Each piece is short, so the instability stays
//! small, and the starting states can be taken straight from a prescribed
//! motion (the inverse-dynamics path of [`super::guess`]) without first
//! finding torques that follow it.
//!
//! The variables are the problem's free nodes (scaled as in
//! [`Problem`]) followed by `s_1 .. s_{K-1}` (angles in rad, speeds in
//! units of [`SPEED_SCALE`]). The rows are those of [`super::nlp::simulated`] on
//! the same 1 ms samples (each piece gives the samples in its span) plus
//! the defects. A continuous solution (defects zero) is a single-shooting
//! jump; the optimizer finishes with single shooting so that the saved
//! settings reproduce it exactly.
//!
//! The derivatives are forward differences that know the structure: a node
//! moves every piece (the spline is global), but a state `s_k` moves only
//! piece `k`, so its column costs one piece, not a whole jump.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::nlp::{HEIGHT_SCALE, Rows};
use super::problem::{Problem, Variable, sim_options};
use super::sqp::{self, Response};
use crate::settings::Settings;
use crate::simulate::{self, Jumper, NY, Sample, SimOptions, State, StepRecord};
use crate::summary::{self, LimitCheck};

/// Pieces of the default jump: 50 ms each over 0.5 s. Fewer pieces leave
/// more of the instability in each; more add variables (8 per piece).
pub const PIECES: usize = 10;

/// Joint speeds are scaled by this (rad/s per unit of the variable), angles
/// not (rad): both are then O(1) on a jump.
pub const SPEED_SCALE: f64 = 10.0;
/// Largest angle (rad) and speed (scaled) a shooting state may take.
const ANGLE_BOUND: f64 = std::f64::consts::PI;
const SPEED_BOUND: f64 = 6.0;
/// Units of the defect rows: 1 degree of angle, 10 degrees/s of speed (as
/// the tracking fit of [`super::guess`]).
const DEFECT_ANGLE_DEG: f64 = 1.0;
const DEFECT_SPEED_DEG: f64 = 10.0;
/// Continuity tolerance, in the defect rows' units: a 1e-4 degree jump
/// between pieces grows to about 0.2 degrees over a whole single-shooting
/// jump, which the final single-shooting refinement removes.
pub const DEFECT_TOLERANCE: f64 = 1e-4;
/// The tighter tolerance of the closing stage (`Shooting::closed`): a
/// 1e-6 degree jump grows to about 2e-3 degrees over the whole jump, so
/// the closed iterate's own simulation is nearly the shooting trajectory.
pub const CLOSED_DEFECT_TOLERANCE: f64 = 1e-6;

/// One integrated piece: its samples and its final state.
#[derive(Debug, Clone)]
struct Piece {
    samples: Vec<Sample>,
    end: State,
    /// Radau's steps, when recorded.
    steps: Option<StepRecord>,
}

/// The multiple-shooting form of a [`Problem`] (free nodes only: no free
/// pose, no free duration).
#[derive(Debug, Clone)]
pub struct Shooting<'a> {
    problem: &'a Problem,
    pieces: usize,
    /// Piece boundaries `t_0 = 0 .. t_K = tf`.
    boundaries: Vec<f64>,
    /// The output times of each piece: `[t_k, t_{k+1})`, the last one with `tf`.
    times: Vec<Vec<f64>>,
    y0: State,
    checks: Vec<LimitCheck>,
    /// Continuity tolerance of the defect rows (their units).
    defect_tolerance: f64,
}

impl<'a> Shooting<'a> {
    /// The shooting form of `problem` in `pieces` pieces; `None` if a pose
    /// angle or the duration is free (the pieces' span and starting state
    /// would move with them) or `pieces` is 0.
    pub fn new(problem: &'a Problem, pieces: usize) -> Option<Self> {
        if pieces == 0
            || problem
                .variables
                .iter()
                .any(|v| !matches!(v, Variable::Node { .. }))
        {
            return None;
        }
        let tf = problem.base.controls.duration;
        let boundaries: Vec<f64> = (0..=pieces)
            .map(|k| tf * k as f64 / pieces as f64)
            .collect();
        let all = simulate::output_times(tf, sim_options().output_step);
        let times = (0..pieces)
            .map(|k| {
                let (a, b) = (boundaries[k], boundaries[k + 1]);
                all.iter()
                    .copied()
                    .filter(|&t| t >= a && (t < b || (k + 1 == pieces && t <= b)))
                    .collect()
            })
            .collect();
        let jumper = Jumper::new(&problem.base).ok()?;
        Some(Shooting {
            problem,
            pieces,
            boundaries,
            times,
            y0: jumper.initial_state(),
            checks: summary::limit_checks(jumper.passive()),
            defect_tolerance: DEFECT_TOLERANCE,
        })
    }

    /// The same form with the defects held to [`CLOSED_DEFECT_TOLERANCE`].
    pub fn closed(&self) -> Self {
        Shooting {
            defect_tolerance: CLOSED_DEFECT_TOLERANCE,
            ..self.clone()
        }
    }

    /// The states at the inner boundaries of `x` (`states[k - 1]` at `t_k`).
    pub fn states(&self, x: &DVector<f64>) -> Vec<State> {
        (1..self.pieces).map(|k| self.start(x, k)).collect()
    }

    /// Free nodes plus `8 (K - 1)` state variables.
    pub fn dim(&self) -> usize {
        self.problem.dim() + NY * (self.pieces - 1)
    }

    /// The piece boundaries, s.
    pub fn boundaries(&self) -> &[f64] {
        &self.boundaries
    }

    /// Scaled bounds of every variable.
    pub fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
        let (lo, hi) = self.problem.bounds();
        let n = self.problem.dim();
        let bound = |i: usize| {
            if (i - n) % NY < NY / 2 {
                ANGLE_BOUND
            } else {
                SPEED_BOUND
            }
        };
        (
            DVector::from_fn(self.dim(), |i, _| if i < n { lo[i] } else { -bound(i) }),
            DVector::from_fn(self.dim(), |i, _| if i < n { hi[i] } else { bound(i) }),
        )
    }

    /// The point of the problem's scaled nodes `nodes` and the states at
    /// the boundaries `t_1 .. t_{K-1}` (`states[k - 1]` at `t_k`).
    pub fn encode(&self, nodes: &DVector<f64>, states: &[State]) -> DVector<f64> {
        let n = self.problem.dim();
        DVector::from_fn(self.dim(), |i, _| {
            if i < n {
                return nodes[i];
            }
            let (k, c) = ((i - n) / NY, (i - n) % NY);
            let scale = if c < NY / 2 { 1.0 } else { SPEED_SCALE };
            states.get(k).map_or(0.0, |s| s[c] / scale)
        })
    }

    /// The problem's scaled nodes of `x`.
    pub fn nodes(&self, x: &DVector<f64>) -> DVector<f64> {
        x.rows(0, self.problem.dim()).into_owned()
    }

    /// The settings of `x`'s nodes.
    pub fn settings(&self, x: &DVector<f64>) -> Settings {
        self.problem.decode(&self.nodes(x))
    }

    /// The starting state of piece `k` (`k = 0`: the pose at rest).
    fn start(&self, x: &DVector<f64>, k: usize) -> State {
        if k == 0 {
            return self.y0;
        }
        let base = self.problem.dim() + NY * (k - 1);
        State::from_fn(|c, _| {
            let scale = if c < NY / 2 { 1.0 } else { SPEED_SCALE };
            x[base + c] * scale
        })
    }

    /// Piece `k` of `x`, integrated with `options` (a recording or a
    /// replay of the piece's steps, or neither).
    fn piece(
        &self,
        jumper: &Jumper,
        x: &DVector<f64>,
        k: usize,
        options: &SimOptions,
    ) -> Option<Piece> {
        let (samples, end, steps) = simulate::simulate_span(
            jumper,
            (self.boundaries[k], self.start(x, k)),
            self.boundaries[k + 1],
            &self.times[k],
            options,
        )?;
        Some(Piece {
            samples,
            end,
            steps,
        })
    }

    /// Every piece of `x`; `options(k)` are piece `k`'s simulation options.
    fn all_pieces_with(
        &self,
        x: &DVector<f64>,
        options: impl Fn(usize) -> SimOptions + Sync,
    ) -> Option<(Jumper, Vec<Piece>)> {
        let jumper = Jumper::new(&self.settings(x)).ok()?;
        let pieces: Option<Vec<Piece>> = (0..self.pieces)
            .into_par_iter()
            .map(|k| self.piece(&jumper, x, k, &options(k)))
            .collect();
        Some((jumper, pieces?))
    }

    fn all_pieces(&self, x: &DVector<f64>) -> Option<(Jumper, Vec<Piece>)> {
        self.all_pieces_with(x, |_| sim_options())
    }

    /// The objective and rows from the pieces (`piece(k)`) at `x`.
    fn assemble<'p>(
        &self,
        jumper: &Jumper,
        x: &DVector<f64>,
        piece: impl Fn(usize) -> &'p Piece,
    ) -> (Response, Rows<'_>) {
        let mut rows =
            Rows::new(&self.problem.config, &self.checks).with_floor_clearance(self.problem.floor);
        for k in 0..self.pieces {
            for s in &piece(k).samples {
                rows.sample(
                    s.t,
                    &s.q,
                    &s.u,
                    &s.actuator,
                    (s.tangential_force, s.normal_force),
                );
            }
        }
        let last = piece(self.pieces - 1).samples.last();
        let (height, force) = last.map_or((f64::NAN, (f64::NAN, f64::NAN)), |s| {
            (
                jumper.jump_height(s.com[1], s.com_velocity[1]),
                (s.tangential_force, s.normal_force),
            )
        });
        rows.takeoff(force);
        for k in 1..self.pieces {
            let end = piece(k - 1).end;
            let start = self.start(x, k);
            for c in 0..NY {
                let unit = if c < NY / 2 {
                    DEFECT_ANGLE_DEG
                } else {
                    DEFECT_SPEED_DEG
                };
                rows.defect(
                    (end[c] - start[c]).to_degrees() / unit,
                    self.defect_tolerance,
                );
            }
        }
        let response = Response {
            objective: -height / HEIGHT_SCALE,
            constraints: rows.values.clone(),
        };
        (response, rows)
    }

    /// The objective and every row at `x` (the pieces in parallel). `None`
    /// when a piece fails to integrate or the height is not finite.
    pub fn evaluate(&self, x: &DVector<f64>) -> Option<Response> {
        let (jumper, pieces) = self.all_pieces(x)?;
        let (r, _) = self.assemble(&jumper, x, |k| &pieces[k]);
        r.objective.is_finite().then_some(r)
    }

    /// The group and the near-duplicate key of every row (the layout does
    /// not depend on `x`).
    pub fn groups(&self, x: &DVector<f64>) -> Option<(Vec<usize>, Vec<usize>)> {
        let (jumper, pieces) = self.all_pieces(x)?;
        let (_, rows) = self.assemble(&jumper, x, |k| &pieces[k]);
        Some((rows.groups, rows.keys))
    }

    /// The work of [`Self::derivatives`] in whole-jump evaluations: one per
    /// node, one piece per state component, and the base point.
    pub fn derivative_cost(&self) -> usize {
        self.problem.dim() + (NY * (self.pieces - 1)).div_ceil(self.pieces) + 1
    }

    /// Forward-difference gradient and Jacobian at `x` (response `r`), step
    /// `h` (backward at an upper bound): node columns by whole evaluations,
    /// state columns by re-integrating only the piece the state starts.
    /// With `replay`, internal numerical differentiation: every perturbed
    /// piece replays the steps of its base piece (`SimOptions::replay`), so
    /// the differences are free of the integrator's step-size noise.
    pub fn derivatives(
        &self,
        x: &DVector<f64>,
        r: &Response,
        h: f64,
        upper: &DVector<f64>,
        replay: bool,
    ) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let recording = SimOptions {
            record_steps: replay,
            ..sim_options()
        };
        let (jumper, base) = self.all_pieces_with(x, |_| recording.clone())?;
        let replay = |k: usize| SimOptions {
            replay: base[k].steps.clone(),
            ..sim_options()
        };
        let n = self.dim();
        let m = r.constraints.len();
        let nodes = self.problem.dim();
        let columns: Vec<Option<(f64, Vec<f64>)>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let step = if x[j] + h <= upper[j] { h } else { -h };
                let mut xp = x.clone();
                xp[j] += step;
                let rp = if j < nodes {
                    let (jp, pieces) = self.all_pieces_with(&xp, replay)?;
                    let (rp, _) = self.assemble(&jp, &xp, |k| &pieces[k]);
                    rp
                } else {
                    let k = 1 + (j - nodes) / NY;
                    let moved = self.piece(&jumper, &xp, k, &replay(k))?;
                    let (rp, _) =
                        self.assemble(&jumper, &xp, |i| if i == k { &moved } else { &base[i] });
                    rp
                };
                if rp.constraints.len() != m || !rp.objective.is_finite() {
                    return None;
                }
                let dc = rp
                    .constraints
                    .iter()
                    .zip(&r.constraints)
                    .map(|(a, b)| (a - b) / step)
                    .collect();
                Some(((rp.objective - r.objective) / step, dc))
            })
            .collect();
        sqp::gradient_and_jacobian(columns, m)
    }
}
