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

    /// Writes the analytic Jacobian into `jac` (`jac[(i, j)]` = df_i/dy_j)
    /// and returns `true`, or returns `false` (the default) to have the
    /// solver use finite differences
    /// ([`crate::common::finite_difference_jacobian`]).
    ///
    /// Finite differences cost `n` right-hand sides per Jacobian, and the
    /// stiff methods form one only when Newton's iteration slows down. Their
    /// increments are scaled to each component's tolerance (CVODE's rule),
    /// which keeps a component far below `atol` accurate (Robertson).
    /// Give an analytic Jacobian when a right-hand side nearly cancels terms
    /// far larger than a component's tolerance scale: the change an increment
    /// makes is then lost to rounding. E5 (`testset::e5`, `y2 ~ 1e-22` with
    /// `atol = 1.7e-24` beside `A y1 ~ 1e-12`) finishes with `y3` 700 to
    /// 1200 times its reference at `rtol = 1e-3` by differences (BDF and
    /// Radau5), and within 1 % (Radau5) or 5 % (BDF) with the analytic
    /// Jacobian; at `rtol = 1e-6` the two agree.
    fn jacobian(&mut self, _t: f64, _y: &OVector<f64, D>, _jac: &mut OMatrix<f64, D, D>) -> bool {
        false
    }
}
