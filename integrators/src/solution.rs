//! What a solve returns: output points, located events, dense output and statistics.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OVector};

use crate::stats::Stats;

/// Which points a solve records.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Every accepted step (and t0).
    Steps,
    /// Only these times, interpolated from the dense output (sorted, inside the span).
    Times(Vec<f64>),
    /// Every accepted step, and also the dense segment of each step so the
    /// solution can be evaluated anywhere afterwards with [`Solution::sample`].
    Dense,
}

/// One step's interpolant in power form: y(t) = sum_k coeffs\[k\] * s^k with
/// s = (t - t_end) / (t_end - t_start), so s runs over [-1, 0].
/// Every method converts its own interpolant (collocation polynomial, Nordsieck
/// history, Runge-Kutta continuous extension) to this form.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseSegment<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    pub t_start: f64,
    pub t_end: f64,
    pub coeffs: Vec<OVector<f64, D>>,
}

impl<D: Dim> DenseSegment<D>
where
    DefaultAllocator: Allocator<D>,
{
    /// Evaluates the interpolant at `t` (Horner's rule) into `out`.
    pub fn eval_into(&self, t: f64, out: &mut OVector<f64, D>) {
        let s = (t - self.t_end) / (self.t_end - self.t_start);
        let mut it = self.coeffs.iter().rev();
        if let Some(last) = it.next() {
            out.copy_from(last);
        }
        for c in it {
            *out *= s;
            *out += c;
        }
    }
}

/// Direction of a zero crossing that an event reacts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From negative to positive.
    Rising,
    /// From positive to negative.
    Falling,
    /// Either way.
    Either,
}

/// The boxed event function g(t, y).
pub type EventFn<'a, D> = Box<dyn FnMut(f64, &OVector<f64, D>) -> f64 + 'a>;

/// A scalar event function g(t, y) whose sign changes are located on the dense output.
pub struct Event<'a, D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    pub function: EventFn<'a, D>,
    pub direction: Direction,
    /// A terminal event stops the integration at the located time.
    pub terminal: bool,
}

impl<'a, D: Dim> Event<'a, D>
where
    DefaultAllocator: Allocator<D>,
{
    pub fn new(
        function: impl FnMut(f64, &OVector<f64, D>) -> f64 + 'a,
        direction: Direction,
        terminal: bool,
    ) -> Self {
        Event {
            function: Box::new(function),
            direction,
            terminal,
        }
    }
}

/// A located event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventHit<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    /// Index of the event in the list passed to the solver.
    pub index: usize,
    pub t: f64,
    pub y: OVector<f64, D>,
}

/// Why a successful solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Reached the end of the span.
    Finished,
    /// Stopped by the terminal event with this index.
    Terminated { event: usize },
}

/// The result of a solve.
#[derive(Debug, Clone)]
pub struct Solution<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    pub t: Vec<f64>,
    pub y: Vec<OVector<f64, D>>,
    pub events: Vec<EventHit<D>>,
    /// Dense segments, one per accepted step, when `Output::Dense` was asked for.
    pub dense: Vec<DenseSegment<D>>,
    pub stats: Stats,
    pub status: Status,
}

impl<D: Dim> Solution<D>
where
    DefaultAllocator: Allocator<D>,
{
    /// The solution at `t` from the stored dense segments (`Output::Dense`),
    /// or `None` if `t` is outside them.
    pub fn sample(&self, t: f64) -> Option<OVector<f64, D>> {
        if t.is_nan() {
            return None;
        }
        // The segments follow the integration: `t_end` rises along them
        // forward in time and falls backward.
        let forward = self.dense.first().is_none_or(|s| s.t_end >= s.t_start);
        let i = if forward {
            self.dense.partition_point(|s| s.t_end < t)
        } else {
            self.dense.partition_point(|s| s.t_end > t)
        };
        let seg = self.dense.get(i)?;
        let slack = 1e-14 * t.abs().max(1.0);
        if t < seg.t_start.min(seg.t_end) - slack || t > seg.t_start.max(seg.t_end) + slack {
            return None;
        }
        let mut out = seg.coeffs[0].clone();
        seg.eval_into(t, &mut out);
        Some(out)
    }

    /// The last recorded state.
    pub fn last(&self) -> Option<(f64, &OVector<f64, D>)> {
        Some((*self.t.last()?, self.y.last()?))
    }
}
