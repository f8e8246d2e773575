//! Helpers shared by the methods (scipy's `_ivp/common.py`): error weights,
//! the weighted RMS norm, the finite-difference Jacobian and the initial step.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector};

use crate::options::Atol;
use crate::problem::OdeProblem;

/// Error scale per component: atol_i + rtol * max(|y_i|, |y_new_i|).
pub fn error_scale<D: Dim>(
    y: &OVector<f64, D>,
    y_new: &OVector<f64, D>,
    rtol: f64,
    atol: &Atol,
    scale: &mut OVector<f64, D>,
) where
    DefaultAllocator: Allocator<D>,
{
    for i in 0..y.len() {
        scale[i] = atol.get(i) + rtol * y[i].abs().max(y_new[i].abs());
    }
}

/// Weighted root-mean-square norm sqrt(mean((x_i / scale_i)^2)).
pub fn rms_norm<D: Dim>(x: &OVector<f64, D>, scale: &OVector<f64, D>) -> f64
where
    DefaultAllocator: Allocator<D>,
{
    let n = x.len();
    if n == 0 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..n {
        let r = x[i] / scale[i];
        s += r * r;
    }
    (s / n as f64).sqrt()
}

/// Forward-difference Jacobian df/dy at (t, y), given f0 = f(t, y).
/// Increments follow RADAU5: delta_j = sqrt(uround * max(1e-5, |y_j|)).
/// Returns the number of right-hand-side evaluations used (n).
pub fn finite_difference_jacobian<D: Dim, P: OdeProblem<D>>(
    problem: &mut P,
    t: f64,
    y: &OVector<f64, D>,
    f0: &OVector<f64, D>,
    work_y: &mut OVector<f64, D>,
    work_f: &mut OVector<f64, D>,
    jac: &mut OMatrix<f64, D, D>,
) -> usize
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    let n = y.len();
    work_y.copy_from(y);
    for j in 0..n {
        let yj = y[j];
        let delta = (f64::EPSILON * yj.abs().max(1e-5)).sqrt();
        work_y[j] = yj + delta;
        problem.rhs(t, work_y, work_f);
        for i in 0..n {
            jac[(i, j)] = (work_f[i] - f0[i]) / delta;
        }
        work_y[j] = yj;
    }
    n
}

/// Initial step by Hairer, Norsett & Wanner I, II.4 (scipy's `select_initial_step`),
/// for a method of the given order. `f0` = f(t0, y0). Uses one extra f evaluation.
#[allow(clippy::too_many_arguments)]
pub fn initial_step<D: Dim, P: OdeProblem<D>>(
    problem: &mut P,
    t0: f64,
    y0: &OVector<f64, D>,
    f0: &OVector<f64, D>,
    direction: f64,
    order: usize,
    rtol: f64,
    atol: &Atol,
    span: f64,
) -> f64
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    if y0.is_empty() {
        return span.abs();
    }
    let mut scale = y0.clone();
    for i in 0..y0.len() {
        scale[i] = atol.get(i) + y0[i].abs() * rtol;
    }
    let d0 = rms_norm(y0, &scale);
    let d1 = rms_norm(f0, &scale);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(span.abs());
    let y1 = y0 + f0 * (direction * h0);
    let mut f1 = f0.clone();
    problem.rhs(t0 + direction * h0, &y1, &mut f1);
    let d2 = rms_norm(&(&f1 - f0), &scale) / h0;
    let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (order as f64 + 1.0))
    };
    (100.0 * h0).min(h1).min(span.abs())
}
