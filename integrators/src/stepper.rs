//! The one-step interface every method implements (scipy's `OdeSolver.step`):
//! the driver in [`crate::ivp`] adds output, events and error handling on top.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OVector};

use crate::error::FailureKind;
use crate::problem::OdeProblem;
use crate::solution::DenseSegment;
use crate::stats::Stats;

/// A method advancing one accepted step at a time toward `t_end`.
pub trait Stepper<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Takes one accepted step (retrying internally after rejections), never past `t_end`.
    fn step<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<(), FailureKind>;
    /// The current time (end of the last accepted step).
    fn t(&self) -> f64;
    /// The start of the last accepted step.
    fn t_prev(&self) -> f64;
    /// The current state.
    fn y(&self) -> &OVector<f64, D>;
    /// Dense output on [t_prev, t] written into `out`. Outside that step it
    /// extrapolates the step's polynomial without a check (and soon without
    /// meaning); [`crate::Solution::sample`] checks the span.
    fn dense_into(&self, t: f64, out: &mut OVector<f64, D>);
    /// The last step's interpolant in power form (allocates; used for `Output::Dense`).
    fn dense_segment(&self) -> DenseSegment<D>;
    /// Work done so far.
    fn stats(&self) -> &Stats;
    /// The end of the span, if the stepper knows it: the driver [`crate::ivp::solve`]
    /// runs until it is reached. Steppers constructed with a `t_end` should return it.
    fn t_end(&self) -> Option<f64> {
        None
    }
}

/// A borrowed stepper steps too, so a caller can read it after the driver
/// is done (e.g. [`crate::Radau5::recorded_steps`]).
impl<D: Dim, S: Stepper<D>> Stepper<D> for &mut S
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    fn step<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<(), FailureKind> {
        (**self).step(problem)
    }
    fn t(&self) -> f64 {
        (**self).t()
    }
    fn t_prev(&self) -> f64 {
        (**self).t_prev()
    }
    fn y(&self) -> &OVector<f64, D> {
        (**self).y()
    }
    fn dense_into(&self, t: f64, out: &mut OVector<f64, D>) {
        (**self).dense_into(t, out)
    }
    fn dense_segment(&self) -> DenseSegment<D> {
        (**self).dense_segment()
    }
    fn stats(&self) -> &Stats {
        (**self).stats()
    }
    fn t_end(&self) -> Option<f64> {
        (**self).t_end()
    }
}
