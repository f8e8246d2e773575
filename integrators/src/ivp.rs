//! The driver: runs any [`Stepper`] to the end of the span, records output,
//! locates events on each step's dense output, and turns failures into values.
//!
//! Events: after every accepted step each event function g is evaluated at the
//! new point; a sign change (in the event's [`Direction`]) since the start of the
//! step is bracketed on [t_prev, t] and the root of g(t, y(t)), with y(t) the
//! step's dense output, is found by the Anderson-Björck variant of regula falsi
//! (Anderson & Björck, BIT 13 (1973) 253-264) to a few ulps in t. Roots inside one
//! step are handled in time order; a terminal event stops the solve at its root,
//! which becomes the last recorded point.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OVector};

use crate::bdf::Bdf;
use crate::dopri::DoPri5;
use crate::error::{FailureKind, SolveError};
use crate::options::{Atol, Options};
use crate::problem::OdeProblem;
use crate::radau::Radau5;
use crate::solution::{Direction, Event, EventHit, Output, Solution, Status};
use crate::stepper::Stepper;

/// Relative width (in ulps of |t|) to which event roots are located.
const EVENT_TOL_ULPS: f64 = 4.0;
/// Iteration cap of the root finder (Anderson-Björck converges superlinearly;
/// bisection fallbacks guarantee progress).
const EVENT_MAX_ITER: usize = 200;

/// The integration methods of this crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Radau IIA order 5 ([`Radau5`]): stiff problems, high accuracy.
    Radau5,
    /// Variable-order BDF ([`Bdf`]): stiff problems, large systems.
    Bdf,
    /// Dormand-Prince 5(4) ([`DoPri5`]): non-stiff problems.
    DoPri5,
}

/// The smallest relative tolerance every method accepts: ten unit
/// roundoffs (RADAU5's `10 * UROUND` with its 1e-16). Below it a step's
/// error estimate is rounding noise: BDF took 43681 steps at rtol 1e-20
/// before failing on its step size.
pub const MIN_RTOL: f64 = 1e-15;

/// Checks the inputs every method shares; used by the steppers' constructors.
pub fn check_inputs<D: Dim>(
    dim: D,
    t0: f64,
    y0: &OVector<f64, D>,
    t_end: f64,
    options: &Options,
) -> Result<(), FailureKind>
where
    DefaultAllocator: Allocator<D>,
{
    if !t0.is_finite() || !t_end.is_finite() {
        return Err(FailureKind::InvalidInput("t0 and t_end must be finite"));
    }
    if t_end == t0 {
        return Err(FailureKind::InvalidInput("empty span: t_end == t0"));
    }
    if y0.is_empty() {
        return Err(FailureKind::InvalidInput("empty system"));
    }
    if y0.len() != dim.value() {
        return Err(FailureKind::InvalidInput(
            "y0 does not have the problem's dimension",
        ));
    }
    if y0.iter().any(|v| !v.is_finite()) {
        return Err(FailureKind::InvalidInput("y0 is not finite"));
    }
    if !(options.rtol.is_finite() && options.rtol > 0.0) {
        return Err(FailureKind::InvalidInput(
            "rtol must be positive and finite",
        ));
    }
    if options.rtol <= MIN_RTOL {
        return Err(FailureKind::InvalidInput(
            "rtol must exceed 1e-15 (ten unit roundoffs): double precision cannot deliver less",
        ));
    }
    match &options.atol {
        Atol::Scalar(a) => {
            if !(a.is_finite() && *a > 0.0) {
                return Err(FailureKind::InvalidInput(
                    "atol must be positive and finite",
                ));
            }
        }
        Atol::Vector(v) => {
            if v.len() != y0.len() {
                return Err(FailureKind::InvalidInput(
                    "atol vector has the wrong length",
                ));
            }
            if v.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
                return Err(FailureKind::InvalidInput(
                    "atol must be positive and finite",
                ));
            }
        }
    }
    if let Some(h0) = options.h0
        && !(h0.is_finite() && h0 != 0.0)
    {
        return Err(FailureKind::InvalidInput("h0 must be finite and non-zero"));
    }
    if let Some(hm) = options.h_max
        && (hm.is_nan() || hm <= 0.0)
    {
        return Err(FailureKind::InvalidInput("h_max must be positive"));
    }
    if options.max_steps == 0 {
        return Err(FailureKind::InvalidInput("max_steps must be positive"));
    }
    Ok(())
}

/// Solves y' = f(t, y), y(t0) = y0 on [t0, t_end] with the given method.
// The error carries the partial solution by design (see `SolveError`).
#[allow(clippy::too_many_arguments, clippy::result_large_err)]
pub fn solve_ivp<D, P>(
    method: Method,
    problem: &mut P,
    t0: f64,
    y0: OVector<f64, D>,
    t_end: f64,
    options: &Options,
    output: Output,
    events: &mut [Event<D>],
) -> Result<Solution<D>, SolveError<Solution<D>>>
where
    D: Dim,
    P: OdeProblem<D>,
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    let fail = |kind: FailureKind, y0: OVector<f64, D>| SolveError {
        kind,
        t: t0,
        partial: Solution {
            t: vec![t0],
            y: vec![y0],
            events: Vec::new(),
            dense: Vec::new(),
            stats: Default::default(),
            status: Status::Finished,
        },
    };
    match method {
        Method::Radau5 => match Radau5::new(problem, t0, y0.clone(), t_end, options) {
            Ok(s) => solve_to(s, problem, Some(t_end), output, events),
            Err(kind) => Err(fail(kind, y0)),
        },
        Method::DoPri5 => match DoPri5::new(problem, t0, y0.clone(), t_end, options) {
            Ok(s) => solve_to(s, problem, Some(t_end), output, events),
            Err(kind) => Err(fail(kind, y0)),
        },
        Method::Bdf => match Bdf::new(problem, t0, y0.clone(), t_end, options) {
            Ok(s) => solve_to(s, problem, Some(t_end), output, events),
            Err(kind) => Err(fail(kind, y0)),
        },
    }
}

/// Runs `stepper` to the end of its span (see [`Stepper::t_end`]), recording
/// `output` and locating `events`.
#[allow(clippy::result_large_err)]
pub fn solve<D, P, S>(
    stepper: S,
    problem: &mut P,
    output: Output,
    events: &mut [Event<D>],
) -> Result<Solution<D>, SolveError<Solution<D>>>
where
    D: Dim,
    P: OdeProblem<D>,
    S: Stepper<D>,
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    let t_end = stepper.t_end();
    solve_to(stepper, problem, t_end, output, events)
}

/// The driver loop. `t_end = None` (a stepper that does not report its span)
/// runs until a step makes no progress or the last output time is passed.
#[allow(clippy::result_large_err)]
fn solve_to<D, P, S>(
    mut stepper: S,
    problem: &mut P,
    t_end: Option<f64>,
    output: Output,
    events: &mut [Event<D>],
) -> Result<Solution<D>, SolveError<Solution<D>>>
where
    D: Dim,
    P: OdeProblem<D>,
    S: Stepper<D>,
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    let t0 = stepper.t();
    let y0 = stepper.y().clone();
    let (times, record_steps, dense) = match output {
        Output::Steps => (Vec::new(), true, false),
        Output::Dense => (Vec::new(), true, true),
        Output::Times(ts) => (ts, false, false),
    };
    // The output times are known: room for all of them at once.
    let mut sol = Solution {
        t: Vec::with_capacity(times.len()),
        y: Vec::with_capacity(times.len()),
        events: Vec::new(),
        dense: Vec::new(),
        stats: *stepper.stats(),
        status: Status::Finished,
    };
    let t_end = match (t_end, times.last()) {
        (Some(te), _) => te,
        (None, Some(&tl)) => tl,
        (None, None) => f64::NAN,
    };
    let dir = if t_end.is_nan() {
        1.0
    } else {
        (t_end - t0).signum()
    };
    // A time outside the span, or NaN, would be dropped without a word (a
    // NaN also stopped every later time), and `sol.y[i]` would no longer be
    // the i-th time asked for.
    let outside = |t: f64| {
        !t.is_finite() || (t - t0) * dir < 0.0 || (!t_end.is_nan() && (t - t_end) * dir > 0.0)
    };
    if times.iter().any(|&t| outside(t)) {
        return Err(SolveError {
            kind: FailureKind::InvalidInput("output times must be finite and within [t0, t_end]"),
            t: t0,
            partial: sol,
        });
    }
    if times.windows(2).any(|w| (w[1] - w[0]) * dir < 0.0) {
        return Err(SolveError {
            kind: FailureKind::InvalidInput(
                "output times must be sorted in the direction of integration",
            ),
            t: t0,
            partial: sol,
        });
    }
    let mut next_time = 0;
    if record_steps {
        sol.t.push(t0);
        sol.y.push(y0.clone());
    }
    while next_time < times.len() && (times[next_time] - t0) * dir <= 0.0 {
        if times[next_time] == t0 {
            sol.t.push(t0);
            sol.y.push(y0.clone());
        }
        next_time += 1;
    }

    let mut g_prev: Vec<f64> = events.iter_mut().map(|e| (e.function)(t0, &y0)).collect();
    let mut work = y0.clone();
    let mut hits: Vec<(f64, usize, OVector<f64, D>)> = Vec::new();

    loop {
        let t_before = stepper.t();
        if let Err(kind) = stepper.step(problem) {
            sol.stats = *stepper.stats();
            return Err(SolveError {
                kind,
                t: stepper.t(),
                partial: sol,
            });
        }
        let (ta, tb) = (stepper.t_prev(), stepper.t());
        if tb == t_before {
            break; // no progress: a stepper without a known span has finished
        }

        // Events in this step, in time order.
        hits.clear();
        for (k, ev) in events.iter_mut().enumerate() {
            let g_new = (ev.function)(tb, stepper.y());
            let ga = g_prev[k];
            g_prev[k] = g_new;
            let crossed = match ev.direction {
                Direction::Rising => ga < 0.0 && g_new >= 0.0,
                Direction::Falling => ga > 0.0 && g_new <= 0.0,
                Direction::Either => (ga < 0.0 && g_new >= 0.0) || (ga > 0.0 && g_new <= 0.0),
            };
            if crossed {
                let te = locate_root(ta, tb, ga, g_new, |t| {
                    stepper.dense_into(t, &mut work);
                    (ev.function)(t, &work)
                });
                let mut ye = stepper.y().clone();
                if te != tb {
                    stepper.dense_into(te, &mut ye);
                }
                hits.push((te, k, ye));
            }
        }
        hits.sort_by(|a, b| ((a.0 - b.0) * dir).total_cmp(&0.0));
        let mut stop: Option<(f64, usize, OVector<f64, D>)> = None;
        for (te, k, ye) in hits.drain(..) {
            sol.events.push(EventHit {
                index: k,
                t: te,
                y: ye.clone(),
            });
            if events[k].terminal {
                stop = Some((te, k, ye));
                break;
            }
        }
        let t_stop = stop.as_ref().map_or(tb, |s| s.0);

        // Output up to the end of the step (or the terminal event).
        while next_time < times.len() && (times[next_time] - t_stop) * dir <= 0.0 {
            let tq = times[next_time];
            let mut yq = stepper.y().clone();
            if tq != tb {
                stepper.dense_into(tq, &mut yq);
            }
            sol.t.push(tq);
            sol.y.push(yq);
            next_time += 1;
        }
        if dense {
            sol.dense.push(stepper.dense_segment());
        }
        if let Some((te, k, ye)) = stop {
            if sol.t.last() != Some(&te) {
                sol.t.push(te);
                sol.y.push(ye);
            }
            sol.status = Status::Terminated { event: k };
            break;
        }
        if record_steps {
            sol.t.push(tb);
            sol.y.push(stepper.y().clone());
        }
        let at_end = if t_end.is_nan() {
            false
        } else {
            (tb - t_end) * dir >= 0.0
        };
        if at_end || (t_end.is_nan() && next_time >= times.len() && !times.is_empty()) {
            break;
        }
    }
    sol.stats = *stepper.stats();
    Ok(sol)
}

/// Root of g on [ta, tb] given g(ta) = ga and g(tb) = gb of opposite signs (or gb = 0),
/// by the Anderson-Björck method. Returns the bracket end on the far side of the
/// crossing (the first time at which the sign has changed), within a few ulps of the root.
fn locate_root(ta: f64, tb: f64, ga: f64, gb: f64, mut g: impl FnMut(f64) -> f64) -> f64 {
    if gb == 0.0 {
        return tb;
    }
    let after = gb > 0.0;
    // (x0, f0): the older bracket end; (x1, f1): the latest iterate.
    let (mut x0, mut f0, mut x1, mut f1) = (ta, ga, tb, gb);
    // Safeguard (as in Brent's method): bisect when three iterations have not halved
    // the bracket, which happens at roots of high multiplicity.
    let (mut width_ref, mut since) = ((tb - ta).abs(), 0);
    for _ in 0..EVENT_MAX_ITER {
        let width = (x1 - x0).abs();
        let tol = EVENT_TOL_ULPS * f64::EPSILON * x0.abs().max(x1.abs()).max(f64::MIN_POSITIVE);
        if width <= tol {
            break;
        }
        since += 1;
        let bisect = since > 3 && width > 0.5 * width_ref;
        if width <= 0.5 * width_ref || bisect {
            width_ref = width;
            since = 0;
        }
        let mut c = (x0 * f1 - x1 * f0) / (f1 - f0);
        // Keep the iterate strictly inside the bracket; bisect if it is not.
        if bisect || !(c.is_finite() && (c - x0) * (x1 - c) > 0.0) {
            c = 0.5 * (x0 + x1);
            if c == x0 || c == x1 {
                break;
            }
        }
        let mut fc = g(c);
        if fc == 0.0 {
            return c;
        }
        if !fc.is_finite() {
            // Unusable value: treat c as on the latest iterate's side (shrinks the bracket).
            fc = f1.signum() * f64::MIN_POSITIVE;
        }
        if (fc > 0.0) != (f1 > 0.0) {
            x0 = x1;
            f0 = f1;
        } else {
            // x0 kept twice in a row: scale its value down (Anderson-Björck).
            let m = 1.0 - fc / f1;
            f0 *= if m > 0.0 { m } else { 0.5 };
        }
        x1 = c;
        f1 = fc;
    }
    if (f1 > 0.0) == after { x1 } else { x0 }
}

#[cfg(test)]
mod tests {
    use super::locate_root;

    #[test]
    fn anderson_bjorck_finds_roots_to_ulps() {
        let r = locate_root(0.0, 3.0, -2.0, 7.0, |t| t * t - 2.0);
        assert!((r - 2f64.sqrt()).abs() < 1e-15, "{r}");
        let r = locate_root(0.0, 1.0, 1.0, (1.0f64).cos() - 0.9, |t| t.cos() - 0.9);
        assert!((r - 0.9f64.acos()).abs() < 1e-15, "{r}");
        // Backward bracket.
        let r = locate_root(2.0, 0.0, 1.5, -0.5, |t| t - 0.5);
        assert!((r - 0.5).abs() < 1e-15, "{r}");
        // A root near a flat stretch (x^9).
        let r = locate_root(-1.0, 2.0, -1.0, 512.0, |t: f64| t.powi(9));
        assert!(r.abs() < 1e-2 && r >= 0.0, "{r}");
        // The returned time is on the far side of the crossing.
        let r = locate_root(0.0, 1.0, -1.0, 1.0, |t| t - 0.3);
        assert!(r - 0.3 >= 0.0 && r - 0.3 < 1e-15, "{r}");
    }
}
