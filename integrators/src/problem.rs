//! The problem: y' = f(t, y), with an optional analytic Jacobian.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

/// A first-order system y' = f(t, y) of dimension `D`.
///
/// `D` is a nalgebra dimension: `Const<N>` for the fixed-size fast path
/// (no allocation per step), `Dyn` for models whose size is known only at run time.
pub trait OdeProblem<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// The number of states, as a nalgebra dimension.
    fn dim(&self) -> D;

    /// Writes f(t, y) into `dy`.
    fn rhs(&mut self, t: f64, y: &OVector<f64, D>, dy: &mut OVector<f64, D>);

    /// Writes the analytic Jacobian df/dy into `jac` and returns `true`, or
    /// returns `false` (the default) to have the solver use finite differences.
    fn jacobian(&mut self, _t: f64, _y: &OVector<f64, D>, _jac: &mut OMatrix<f64, D, D>) -> bool {
        false
    }
}
