//! Variable-order (1-5), variable-step BDF in the difference-array form of
//! MATLAB's `ode15s` and scipy's `_ivp/bdf.py`, with CVODE's economy of
//! Jacobians and Newton matrices. The formulas are the plain BDFs by default
//! (kappa = 0, as in CVODE); the NDFs of Klopfenstein and Shampine are one
//! setting away ([`BdfConfig::kappa`] = [`NDF_KAPPA`]).
//!
//! # Which variant, and why
//!
//! The history is the *modified divided-difference array* `D` of scipy's
//! `bdf.py` (Shampine & Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput.
//! 18, 1997, section 2): `D[j]` is the j-th backward difference of the solution
//! on an equally spaced grid of spacing `h`, and a step-size change is a
//! *quasi-constant* one: the interpolating polynomial is re-sampled on the new
//! grid by `D <- (R U)^T D` ([`compute_r`], [`change_d`]). We chose this over
//! CVODE's Nordsieck form because
//!
//! * the same code runs the NDFs (kappa = -0.1850, -1/9, -0.0823, -0.0415, 0),
//!   which take about 12-26 % longer steps than the BDFs at orders 1-4 for the
//!   same *local* accuracy, at a small loss of stability angle (Shampine &
//!   Reichelt, Table 1); CVODE has no NDFs. Measured here with the other defaults
//!   below (but CVODE's error biases 6/6/10, before [`ERROR_BIAS`]), the NDFs take 2-10 % fewer f evaluations at rtol = 1e-6 on six
//!   problems (5 % more on Van der Pol mu = 1000), but the
//!   mean end-point digits over rtol = 1e-6 x 0.5 .. 2 on the test set are
//!   5.97 against the BDFs' 6.13, and at nine loose tolerances rtol = 1e-3 x
//!   0.1 .. 3 the NDFs let Robertson blow up at three (y1 driven negative, from
//!   where y1' ~ -4.8e-4 y1^2 diverges) and E5 at two, the BDFs Robertson at
//!   none and E5 at one (1.4e-3): hence the default;
//! * the predictor, the Newton residual, the error estimate `C_k * d` and the
//!   estimates for orders k-1 and k+1 are all read directly from `D`, with no
//!   extra vector (CVODE saves a correction for the order-raise estimate); the
//!   dense output is the same polynomial;
//! * both forms are quasi-constant-step (the Nordsieck array is rescaled by
//!   eta^j, the difference array by R U), so the cost per step is alike and the
//!   choice is about the formulas and the clarity of the bookkeeping.
//!
//! On top of scipy's design come CVODE's economies (Hindmarsh et al., "SUNDIALS",
//! ACM TOMS 31, 2005; `cvode.c`): the Newton matrix `I - c J` (c = h / alpha_k)
//! is refactored only when c has moved by more than 30 % since the last
//! factorization or every 20 steps (a stale factorization is corrected by the
//! factor 2 / (1 + c / c_lu)); J is re-evaluated only after a convergence failure
//! with a stale J, or at a refactorization 50 steps after the last J. The
//! simplified Newton iteration takes at most 4 iterations with scipy's
//! rate-based convergence and divergence tests. Step and order follow diffsol's
//! BDF rules (itself a port of scipy's): after order+1 steps at one step size,
//! the best of orders k-1, k, k+1 is taken, the step changes only if the factor
//! leaves [0.9, 2) or the order changes, and factors are clamped to [0.5, 2.1];
//! in between, a step whose error exceeded the target 1/bias is shortened at
//! once ([`BdfConfig::shrink_every_step`]). Steps aim below the tolerance by
//! CVODE's error biases scaled by 10/6 ([`ERROR_BIAS`]).
//! For problems whose states cannot be negative, [`BdfConfig::non_negative`]
//! enforces y >= 0 as CVODE's inequality constraints do.
//!
//! For systems of up to [`SMALL_INVERSE_MAX`] states the inverse of the Newton
//! matrix is formed from its LU factors, so a Newton iteration is one
//! matrix-vector product; everything is preallocated in [`Bdf::new`], and a
//! step allocates nothing for fixed sizes (`Const<N>`).
//!
//! Dense output on `[t_prev, t]` is the interpolating polynomial held by `D`
//! (scipy's `BdfDenseOutput`); [`Stepper::dense_segment`] converts it to powers
//! of s = (t - t_n) / (t_n - t_{n-1}).

// Index loops mirror the textbook formulas (and scipy's array code) one to one.
#![allow(clippy::needless_range_loop)]

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector, U1};

use crate::common::{finite_difference_jacobian, initial_step};
use crate::error::FailureKind;
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::solution::DenseSegment;
use crate::stats::Stats;
use crate::stepper::Stepper;

/// Highest order of the NDF/BDF family used (orders 6+ are not zero-stable
/// enough; scipy's `MAX_ORDER`).
pub const MAX_ORDER: usize = 5;

/// Number of difference vectors kept: orders 0..=k, the correction d
/// (k+1) and its difference (k+2) for the order-raise estimate (scipy: `MAX_ORDER + 3`).
const N_DIFF: usize = MAX_ORDER + 3;

/// NDF coefficients kappa_k (Shampine & Reichelt 1997, Table 1; scipy `bdf.py`).
/// kappa_5 = 0: order 5 is the plain BDF. Not the default (see the module doc).
pub const NDF_KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// Largest number of simplified Newton iterations per attempt (CVODE's
/// `NLS_MAXCOR` = 3; scipy's `NEWTON_MAXITER` = 4).
pub const NEWTON_MAX_ITER: usize = 4;

/// Newton convergence coefficient: the iteration error must be below this
/// fraction of the local error tolerance, tol = coef / C_k in units of the
/// weighted norm of the correction (CVODE's form, `tq[4] = nlscoef / tq[2]`; CVODE's
/// `nlscoef` is 0.1, scipy's fixed tol is 1e-3 at rtol = 1e-6, i.e. coef ~ 3e-4).
/// A loose coefficient lets a stale Jacobian pass for converged: a slowly
/// contracting stiff mode hides behind fast-converging non-stiff components in
/// the norm ratio. With 0.03 and the earlier step control, E5 at rtol = 1e-3
/// ended with y3, y4 15 tolerances off their fast equilibrium, and every later
/// step failed its error test; with 0.03 and the present one, Robertson blew
/// up (y1 driven negative) at three of nine tolerances rtol = 1e-3 x 0.1 .. 3.
/// 0.02 and 0.01 pass those nine on Robertson; over rtol = 1e-6 x 0.5 .. 2
/// the mean end-point digits on the test set are 6.13 with 0.02, 5.95 with 0.01
/// (all with error biases 6/6/10). Such blow-ups come and go with the step
/// sequence: with the present [`ERROR_BIAS`], Robertson returns nonsense at one
/// of those nine (3e-3), and over 31 tolerances 1e-4 .. 1e-2 at 5 (7 with
/// biases 6/6/10); [`BdfConfig::non_negative`] prevents them.
pub const NEWTON_TOL_COEF: f64 = 0.02;

/// The carried-over contraction-rate estimate decays by this factor per
/// iteration (CVODE's `CRDOWN` = 0.3), and the first Newton iteration converges
/// when correction * min(1, rate) <= tol. With 1 the estimate never drops below
/// 1, so the first iteration converges only if its correction itself is below
/// tol (scipy and diffsol need two iterations to see a rate at all): measured
/// here, CVODE's 0.3 saves ~10 % of f evaluations but loses ~0.3 digits.
pub const NEWTON_RATE_DECAY: f64 = 1.0;

/// Smallest step-reduction factor after an error-test failure (diffsol's
/// `MIN_FACTOR` = 0.5; scipy uses 0.2). Gentle cuts measured better here: the
/// history is re-interpolated, not restarted, so a moderate cut usually passes.
pub const MIN_FACTOR: f64 = 0.5;

/// Largest step-increase factor (diffsol's `MAX_FACTOR` = 2.1; scipy and
/// CVODE's `ETAMX3` use 10). Modest growth keeps the error estimate of the
/// interpolated history honest and measured ~0.3 digits better at equal cost.
pub const MAX_FACTOR: f64 = 2.1;

/// Step and order are changed only if the step would grow by at least this
/// ratio (diffsol's `MAX_THRESHOLD` = 2; CVODE's `THRESH` = 1.5). Fewer changes
/// mean fewer refactorizations and steadier history.
pub const STEP_CHANGE_THRESHOLD: f64 = 2.0;

/// Bias on the error estimates of orders k-1, k, k+1 when the next step is
/// chosen: the step aims at an error norm of 1/bias rather than 1, which buys
/// accuracy and fewer rejections for a few more steps (CVODE's `BIAS1`,
/// `BIAS2`, `BIAS3` = 6, 6, 10 play this role; scipy and diffsol use 1 with a
/// safety factor 0.9). Ours are CVODE's scaled by 10/6: a uniformly stricter
/// target, not a different method. The end-point error of Van der Pol
/// mu = 1000 is a phase error summed over the slow branches, where the BDF
/// local errors all have one sign, so it grows with the error level the steps
/// run at (measured against an rtol = 1e-12 reference, the estimate C_k ||d||
/// is within ~20 % of the true local error there on average). With CVODE's
/// values that case reached 4.95 digits at rtol = 1e-6 (diffsol 0.19: 5.0),
/// with these 5.52; over 31 tolerances rtol = 1e-6 x 10^(j/30), |j| <= 15,
/// the mean digits rose on all seven test-set problems (+0.02 .. +0.38,
/// vdpolm 5.09 -> 5.32) for 3 % more f evaluations at rtol = 1e-6 (13 % more
/// steps), about what tightening rtol by the same factor costs. Bias 7 and 8
/// also raised the means but left Robertson below diffsol's 6.6 digits at
/// rtol = 1e-6 and E5 failing at 1e-3 (bias 8).
pub const ERROR_BIAS: [f64; 3] = [10.0, 10.0, 50.0 / 3.0];

/// At an accepted step, the step is also cut when the chosen factor falls below
/// this (diffsol's `MIN_THRESHOLD`): a step that barely passed, or needed many
/// Newton iterations, is shortened before it fails.
pub const STEP_SHRINK_THRESHOLD: f64 = 0.9;

/// Step reduction after a Newton convergence failure with a fresh Jacobian
/// (CVODE's `ETACF`).
pub const NEWTON_FAIL_FACTOR: f64 = 0.25;

/// Refactor the Newton matrix when c = h / alpha_k has changed by more than this
/// relative amount since the factorization (CVODE's `DGMAX`).
pub const MAX_GAMMA_CHANGE: f64 = 0.3;

/// Refactor the Newton matrix at least every this many steps (CVODE's `MSBP`).
pub const LU_REFRESH_STEPS: usize = 20;

/// Re-evaluate the Jacobian at least every this many steps (CVODE's `MSBJ`).
pub const JAC_REFRESH_STEPS: usize = 50;

/// Systems up to this size keep the explicit inverse of the Newton matrix
/// (computed from its LU factors, n^3 flops per factorization) so that each
/// Newton iteration is one matrix-vector product instead of two dependent
/// triangular solves: the solves are latency-bound chains for small n, and
/// factorizations are ~15x rarer than iterations here.
pub const SMALL_INVERSE_MAX: usize = 8;

/// Relative difference between the nominal step and the step actually
/// representable as t_new - t above which the history is re-sampled to the
/// latter (see `Bdf::match_representable_step`): far below any tolerance, and
/// reached only by steps within ~1e4 ulps of t.
pub const STEP_ROUNDING_TOLERANCE: f64 = 1e-12;

/// After a step that violates y >= 0 by more than the Newton tolerance, the
/// retry aims at this fraction of the step to the first zero crossing
/// (CVODE's 0.9 in `cvCheckConstraints`) ...
pub const NON_NEGATIVE_CUT: f64 = 0.9;

/// ... but cuts by no more than this factor (CVODE's 0.1).
pub const NON_NEGATIVE_MIN_FACTOR: f64 = 0.1;

/// Give up after this many Newton convergence failures in one step (CVODE's `MXNCF`).
pub const MAX_NEWTON_FAILURES: usize = 10;

/// After this many consecutive error-test failures in one step, drop to order 1
/// (CVODE's `MXNEF1`).
pub const ERROR_FAILURES_BEFORE_ORDER_ONE: usize = 3;

/// Give up after this many error-test failures in one step (CVODE's `MXNEF`).
pub const MAX_ERROR_FAILURES: usize = 20;

/// Tuning constants of the BDF method; [`Default`] gives the cited values above.
#[derive(Debug, Clone, PartialEq)]
pub struct BdfConfig {
    /// Highest order used (1..=5).
    pub max_order: usize,
    /// Run at this order only (no order selection); for convergence tests.
    pub fixed_order: Option<usize>,
    /// Fixed step size: no error test and no step selection (the last step is
    /// still clipped to `t_end`); for convergence tests.
    pub fixed_step: Option<f64>,
    /// kappa_k per order (index = order): zeros for the plain BDFs (the
    /// default), [`NDF_KAPPA`] for the NDFs.
    pub kappa: [f64; MAX_ORDER + 1],
    /// See [`NEWTON_MAX_ITER`].
    pub newton_max_iter: usize,
    /// See [`NEWTON_TOL_COEF`].
    pub newton_tol_coef: f64,
    /// See [`NEWTON_RATE_DECAY`].
    pub newton_rate_decay: f64,
    /// See [`MIN_FACTOR`].
    pub min_factor: f64,
    /// See [`MAX_FACTOR`].
    pub max_factor: f64,
    /// See [`STEP_CHANGE_THRESHOLD`].
    pub step_change_threshold: f64,
    /// See [`NEWTON_FAIL_FACTOR`].
    pub newton_fail_factor: f64,
    /// See [`STEP_SHRINK_THRESHOLD`].
    pub step_shrink_threshold: f64,
    /// Change the order whenever k-1 or k+1 promises the larger step, even if
    /// the step factor is inside the thresholds (diffsol); otherwise order and
    /// step change together only past the thresholds (CVODE).
    pub always_change_order: bool,
    /// See [`ERROR_BIAS`].
    pub error_bias: [f64; 3],
    /// See [`MAX_GAMMA_CHANGE`].
    pub max_gamma_change: f64,
    /// See [`LU_REFRESH_STEPS`].
    pub lu_refresh_steps: usize,
    /// See [`JAC_REFRESH_STEPS`].
    pub jac_refresh_steps: usize,
    /// See [`MAX_NEWTON_FAILURES`].
    pub max_newton_failures: usize,
    /// See [`MAX_ERROR_FAILURES`].
    pub max_error_failures: usize,
    /// See [`ERROR_FAILURES_BEFORE_ORDER_ONE`].
    pub error_failures_before_order_one: usize,
    /// After an error-test failure, drop to order k-1 when its estimate
    /// promises the larger step (ode15s); otherwise keep the order (scipy,
    /// CVODE; the default: dropping measured ~0.3 digits worse on the test set).
    pub order_drop_on_failure: bool,
    /// Between order selections (which wait order + 1 equal steps, as in
    /// scipy and CVODE), still cut the step after any accepted step whose
    /// error exceeded the target 1/bias (`error_bias[1]`) by enough that the
    /// factor falls below `step_shrink_threshold`. Without it a step that must
    /// keep shrinking (Van der Pol mu = 1000 approaching its fold) is only cut
    /// by error-test failures, every other step failed there, and the accepted
    /// steps ran at the full tolerance; with it those steps run at the target
    /// and the mean end-point digits over rtol = 1e-6 x 0.5 .. 2 (bias 4,
    /// Newton coefficient 0.01)
    /// rose by 0.03-0.6 on every test-set problem (vdpolm 4.49 -> 5.12) for
    /// -2 .. +8 % f evaluations. Shrinking needs no order k+-1 estimates, and a shorter
    /// step only improves the re-interpolated history.
    pub shrink_every_step: bool,
    /// Every component is a quantity that cannot be negative (concentrations,
    /// populations): enforce y >= 0 as CVODE's inequality constraints do
    /// (see `Bdf::project_non_negative`). Off by default. Components far
    /// below atol are not controlled by the error test and may turn slightly
    /// negative; Robertson and E5 blow up from negative states (y' ~ -c y^2
    /// diverges for y < 0), which this prevents at loose tolerances.
    pub non_negative: bool,
}

impl Default for BdfConfig {
    fn default() -> Self {
        BdfConfig {
            max_order: MAX_ORDER,
            fixed_order: None,
            fixed_step: None,
            kappa: [0.0; MAX_ORDER + 1],
            newton_max_iter: NEWTON_MAX_ITER,
            newton_tol_coef: NEWTON_TOL_COEF,
            newton_rate_decay: NEWTON_RATE_DECAY,
            min_factor: MIN_FACTOR,
            max_factor: MAX_FACTOR,
            step_change_threshold: STEP_CHANGE_THRESHOLD,
            newton_fail_factor: NEWTON_FAIL_FACTOR,
            step_shrink_threshold: STEP_SHRINK_THRESHOLD,
            always_change_order: true,
            error_bias: ERROR_BIAS,
            max_gamma_change: MAX_GAMMA_CHANGE,
            lu_refresh_steps: LU_REFRESH_STEPS,
            jac_refresh_steps: JAC_REFRESH_STEPS,
            max_newton_failures: MAX_NEWTON_FAILURES,
            max_error_failures: MAX_ERROR_FAILURES,
            error_failures_before_order_one: ERROR_FAILURES_BEFORE_ORDER_ONE,
            order_drop_on_failure: false,
            shrink_every_step: true,
            non_negative: false,
        }
    }
}

/// The NDF coefficients of scipy's `bdf.py`, index = order k:
/// gamma_k = sum_{j<=k} 1/j, alpha_k = (1 - kappa_k) gamma_k (the Newton matrix
/// is I - h/alpha_k J), and the error constants C_k = kappa_k gamma_k + 1/(k+1)
/// (local error ~ C_k * nabla^{k+1} y).
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    gamma: [f64; MAX_ORDER + 1],
    /// 1 / alpha_k (infinite for k = 0, which is never used).
    inv_alpha: [f64; MAX_ORDER + 1],
    error_const: [f64; MAX_ORDER + 1],
}

fn ndf_coefficients(kappa: &[f64; MAX_ORDER + 1]) -> Coefficients {
    let mut gamma = [0.0; MAX_ORDER + 1];
    for k in 1..=MAX_ORDER {
        gamma[k] = gamma[k - 1] + 1.0 / k as f64;
    }
    let mut alpha = [0.0; MAX_ORDER + 1];
    let mut error_const = [0.0; MAX_ORDER + 1];
    for k in 0..=MAX_ORDER {
        alpha[k] = (1.0 - kappa[k]) * gamma[k];
        error_const[k] = kappa[k] * gamma[k] + 1.0 / (k as f64 + 1.0);
    }
    Coefficients {
        gamma,
        inv_alpha: alpha.map(|a| 1.0 / a),
        error_const,
    }
}

/// A small square matrix for the difference-array transforms (order <= 5).
type Small = [[f64; MAX_ORDER + 2]; MAX_ORDER + 2];

/// scipy's `compute_R`: the (order+1) x (order+1) matrix that maps the
/// differences on a grid of spacing h to the grid of spacing `factor * h`
/// (Shampine & Reichelt 1997, eq. (2.5)): `R[0][j] = 1` and
/// `R[i][j] = R[i-1][j] * (i - 1 - factor * j) / i`.
pub fn compute_r(order: usize, factor: f64) -> [[f64; MAX_ORDER + 2]; MAX_ORDER + 2] {
    let mut r: Small = [[0.0; MAX_ORDER + 2]; MAX_ORDER + 2];
    for j in 0..=order {
        r[0][j] = 1.0;
    }
    for i in 1..=order {
        for j in 1..=order {
            r[i][j] = r[i - 1][j] * (i as f64 - 1.0 - factor * j as f64) / i as f64;
        }
    }
    r
}

/// scipy's `change_D`: re-samples the interpolating polynomial held by
/// `diff[0..=order]` on a grid whose spacing is `factor` times the old one:
/// D <- (R U)^T D with R = compute_r(order, factor), U = compute_r(order, 1).
pub fn change_d<D: Dim>(diff: &mut [OVector<f64, D>], order: usize, factor: f64)
where
    DefaultAllocator: Allocator<D>,
{
    // Dispatch on the order so the small matrix products are fully unrolled.
    match order {
        0 => {}
        1 => change_d_fixed::<D, 2>(diff, factor),
        2 => change_d_fixed::<D, 3>(diff, factor),
        3 => change_d_fixed::<D, 4>(diff, factor),
        4 => change_d_fixed::<D, 5>(diff, factor),
        _ => change_d_fixed::<D, 6>(diff, factor),
    }
}

/// [`compute_r`] for order K1 - 1 as a fixed-size array.
#[inline(always)]
fn compute_r_fixed<const K1: usize>(factor: f64) -> [[f64; K1]; K1] {
    let mut r = [[0.0; K1]; K1];
    r[0] = [1.0; K1];
    for i in 1..K1 {
        let inv_i = 1.0 / i as f64;
        for j in 1..K1 {
            r[i][j] = r[i - 1][j] * (i as f64 - 1.0 - factor * j as f64) * inv_i;
        }
    }
    r
}

#[inline(always)]
fn change_d_fixed<D: Dim, const K1: usize>(diff: &mut [OVector<f64, D>], factor: f64)
where
    DefaultAllocator: Allocator<D>,
{
    let r = compute_r_fixed::<K1>(factor);
    let u = compute_r_fixed::<K1>(1.0);
    let mut ru = [[0.0; K1]; K1];
    for i in 0..K1 {
        for j in 0..K1 {
            let mut s = 0.0;
            for l in 0..K1 {
                s += r[i][l] * u[l][j];
            }
            ru[i][j] = s;
        }
    }
    // Column 0 of R U is e_0, so D[0] is unchanged; update D[1..=order].
    let n = diff[0].len();
    let (head, rest) = diff.split_at_mut(1);
    let d0 = head[0].as_slice();
    let rest = &mut rest[..K1 - 1];
    for c in 0..n {
        let mut old = [0.0; K1];
        old[0] = d0[c];
        for m in 1..K1 {
            old[m] = rest[m - 1][c];
        }
        for j in 1..K1 {
            let mut s = 0.0;
            for m in 0..K1 {
                s += ru[m][j] * old[m];
            }
            rest[j - 1][c] = s;
        }
    }
}

/// In-place LU factorization with partial pivoting (LAPACK `dgetrf` layout: unit
/// lower L below the diagonal, U above it, row interchanges in `piv`), except
/// that the diagonal holds the *reciprocals* of U's pivots so that [`lu_solve`]
/// multiplies instead of divides. Returns false if a pivot is zero or not finite.
pub fn lu_factor<D: Dim>(a: &mut OMatrix<f64, D, D>, piv: &mut OVector<usize, D>) -> bool
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let n = a.nrows();
    let a = a.as_mut_slice(); // column-major: a[i + j n]
    for k in 0..n {
        let mut p = k;
        let mut max = a[k + k * n].abs();
        for i in k + 1..n {
            let v = a[i + k * n].abs();
            if v > max {
                max = v;
                p = i;
            }
        }
        piv[k] = p;
        if max == 0.0 || !max.is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k + j * n, p + j * n);
            }
        }
        let inv = 1.0 / a[k + k * n];
        a[k + k * n] = inv;
        for i in k + 1..n {
            a[i + k * n] *= inv;
        }
        for j in k + 1..n {
            let akj = a[k + j * n];
            if akj != 0.0 {
                for i in k + 1..n {
                    a[i + j * n] -= a[i + k * n] * akj;
                }
            }
        }
    }
    true
}

/// Solves A x = b in place with the factors of [`lu_factor`].
pub fn lu_solve<D: Dim>(lu: &OMatrix<f64, D, D>, piv: &OVector<usize, D>, b: &mut OVector<f64, D>)
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let n = b.len();
    let a = lu.as_slice();
    let piv = piv.as_slice();
    let b = b.as_mut_slice();
    for k in 0..n {
        let p = piv[k];
        if p != k {
            b.swap(k, p);
        }
    }
    for j in 0..n {
        let bj = b[j];
        for i in j + 1..n {
            b[i] -= a[i + j * n] * bj;
        }
    }
    for j in (0..n).rev() {
        b[j] *= a[j + j * n];
        let bj = b[j];
        for i in 0..j {
            b[i] -= a[i + j * n] * bj;
        }
    }
}

/// Inverse error weights 1 / (atol_i + rtol * |y_i|).
fn inverse_weights<D: Dim>(
    y: &OVector<f64, D>,
    atol: &OVector<f64, D>,
    rtol: f64,
    w: &mut OVector<f64, D>,
) where
    DefaultAllocator: Allocator<D>,
{
    for i in 0..y.len() {
        w[i] = 1.0 / (atol[i] + rtol * y[i].abs());
    }
}

/// The weighted RMS norm sqrt(mean((x_i w_i)^2)) with inverse weights w
/// (`common::rms_norm` with the divisions done once per weight vector).
#[inline]
fn wrms<D: Dim>(x: &OVector<f64, D>, w: &OVector<f64, D>) -> f64
where
    DefaultAllocator: Allocator<D>,
{
    wrms_squared(x, w).sqrt()
}

/// The square of [`wrms`], for tests that need no root.
#[inline]
fn wrms_squared<D: Dim>(x: &OVector<f64, D>, w: &OVector<f64, D>) -> f64
where
    DefaultAllocator: Allocator<D>,
{
    let n = x.len();
    if n == 0 {
        return 0.0;
    }
    let (x, w) = (x.as_slice(), w.as_slice());
    let mut s = 0.0;
    for i in 0..n {
        let r = x[i] * w[i];
        s += r * r;
    }
    s / n as f64
}

fn all_finite<D: Dim>(x: &OVector<f64, D>) -> bool
where
    DefaultAllocator: Allocator<D>,
{
    x.iter().all(|v| v.is_finite())
}

/// Ten units in the last place of t (scipy's `min_step`).
fn min_step(t: f64) -> f64 {
    10.0 * (t.abs().next_up() - t.abs())
}

/// Outcome of one simplified-Newton solve.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Newton {
    Converged { iterations: usize },
    Failed,
}

/// Variable-order, variable-step NDF/BDF stepper (see the module doc).
pub struct Bdf<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    coef: Coefficients,
    /// Newton tolerance per order: newton_tol_coef / C_k.
    newton_tol: [f64; MAX_ORDER + 1],
    settings: BdfConfig,
    rtol: f64,
    atol: OVector<f64, D>,
    max_steps: usize,
    h_max: f64,
    t: f64,
    t_prev: f64,
    t_end: f64,
    direction: f64,
    /// |h| of the grid that `diff` refers to (scipy's invariant).
    h_abs: f64,
    order: usize,
    n_equal_steps: usize,
    /// The modified divided differences D[0..N_DIFF]; D[0] = y_n.
    diff: [OVector<f64, D>; N_DIFF],
    y_predict: OVector<f64, D>,
    psi: OVector<f64, D>,
    /// The Newton correction y_new - y_predict (= nabla^{k+1} y_n after acceptance).
    d: OVector<f64, D>,
    y_new: OVector<f64, D>,
    dy: OVector<f64, D>,
    f: OVector<f64, D>,
    f_predict: OVector<f64, D>,
    /// Inverse error weights 1 / (atol + rtol |y|).
    scale: OVector<f64, D>,
    work_y: OVector<f64, D>,
    work_f: OVector<f64, D>,
    jac: OMatrix<f64, D, D>,
    lu: OMatrix<f64, D, D>,
    /// (I - c_lu J)^-1 for systems of size <= SMALL_INVERSE_MAX.
    inverse: OMatrix<f64, D, D>,
    use_inverse: bool,
    piv: OVector<usize, D>,
    /// c = h / alpha_k of the current factorization.
    c_lu: f64,
    lu_valid: bool,
    jac_valid: bool,
    /// Whether `jac` was evaluated during the current step.
    jac_current: bool,
    /// Whether the problem supplies an analytic Jacobian (learned on first use).
    analytic_jac: Option<bool>,
    steps_since_lu: usize,
    steps_since_jac: usize,
    /// Carried-over Newton contraction-rate estimate (CVODE's `crate`).
    newton_rate: f64,
    newton_rejections: usize,
    error_rejections: usize,
    stats: Stats,
}

impl<D: Dim> Bdf<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// A BDF stepper at (t0, y0) toward t_end with the default [`BdfConfig`].
    pub fn new<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
    ) -> Result<Self, FailureKind> {
        Self::with_config(problem, t0, y0, t_end, options, BdfConfig::default())
    }

    /// A BDF stepper with explicit tuning constants.
    pub fn with_config<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
        config: BdfConfig,
    ) -> Result<Self, FailureKind> {
        validate(problem.dim(), &y0, t0, t_end, options, &config)?;
        let (nrows, _) = y0.shape_generic();
        let zeros = || OVector::<f64, D>::zeros_generic(nrows, U1);
        let mut atol = zeros();
        for i in 0..y0.len() {
            atol[i] = options.atol.get(i);
        }
        let direction = if t_end > t0 { 1.0 } else { -1.0 };
        let span = (t_end - t0).abs();
        let h_max = options.h_max.unwrap_or(f64::INFINITY).min(span);

        let mut stats = Stats::default();
        let mut f0 = zeros();
        problem.rhs(t0, &y0, &mut f0);
        stats.rhs_evals += 1;
        if !all_finite(&f0) {
            return Err(FailureKind::NonFinite);
        }
        let h_abs = if let Some(h) = config.fixed_step {
            h.abs()
        } else if let Some(h0) = options.h0 {
            h0.abs()
        } else {
            stats.rhs_evals += 1;
            initial_step(
                problem,
                t0,
                &y0,
                &f0,
                direction,
                1,
                options.rtol,
                &options.atol,
                span,
            )
        }
        .min(h_max);

        let mut diff: [OVector<f64, D>; N_DIFF] = std::array::from_fn(|_| zeros());
        diff[0].copy_from(&y0);
        diff[1].copy_from(&f0);
        diff[1] *= h_abs * direction;
        let order = config.fixed_order.unwrap_or(1);

        let mut bdf = Bdf {
            coef: ndf_coefficients(&config.kappa),
            newton_tol: ndf_coefficients(&config.kappa)
                .error_const
                .map(|c| config.newton_tol_coef / c),
            settings: config,
            rtol: options.rtol,
            atol,
            max_steps: options.max_steps,
            h_max,
            t: t0,
            t_prev: t0,
            t_end,
            direction,
            h_abs,
            order,
            n_equal_steps: 0,
            diff,
            y_predict: zeros(),
            psi: zeros(),
            d: zeros(),
            y_new: zeros(),
            dy: zeros(),
            f: zeros(),
            f_predict: zeros(),
            scale: zeros(),
            work_y: zeros(),
            work_f: zeros(),
            jac: OMatrix::<f64, D, D>::zeros_generic(nrows, nrows),
            lu: OMatrix::<f64, D, D>::zeros_generic(nrows, nrows),
            inverse: OMatrix::<f64, D, D>::zeros_generic(nrows, nrows),
            use_inverse: y0.len() <= SMALL_INVERSE_MAX,
            piv: OVector::<usize, D>::from_element_generic(nrows, U1, 0),
            c_lu: 0.0,
            lu_valid: false,
            jac_valid: false,
            jac_current: false,
            analytic_jac: None,
            steps_since_lu: 0,
            steps_since_jac: 0,
            newton_rate: 1.0,
            newton_rejections: 0,
            error_rejections: 0,
            stats,
        };
        inverse_weights(&bdf.diff[0], &bdf.atol, bdf.rtol, &mut bdf.scale);
        Ok(bdf)
    }

    /// Replaces the starting history by exact (or accurate) back values on an
    /// equally spaced grid: `history[j]` = y(t0 - j h) for j = 0..=k, so the
    /// method can run at order k from the first step (convergence tests).
    /// Sets the order to k (or the fixed order, which must be <= k) and the step to |h|.
    pub fn set_history(&mut self, h: f64, history: &[OVector<f64, D>]) -> Result<(), FailureKind> {
        let k = history.len().saturating_sub(1);
        if k == 0 || k > MAX_ORDER || h == 0.0 || !h.is_finite() {
            return Err(FailureKind::InvalidInput(
                "history needs 2..=6 values and h != 0",
            ));
        }
        let order = self.settings.fixed_order.unwrap_or(k);
        if order > k {
            return Err(FailureKind::InvalidInput(
                "history shorter than the fixed order needs",
            ));
        }
        // Backward differences nabla^j y_0 by repeated differencing of the table.
        let mut table: Vec<OVector<f64, D>> = history.to_vec();
        for v in self.diff.iter_mut() {
            v.fill(0.0);
        }
        self.diff[0].copy_from(&table[0]);
        for j in 1..=k {
            for i in 0..=k - j {
                let next = table[i + 1].clone();
                table[i] -= next;
            }
            self.diff[j].copy_from(&table[0]);
        }
        self.h_abs = h.abs().min(self.h_max);
        if self.h_abs != h.abs() {
            change_d(&mut self.diff, k, self.h_abs / h.abs());
        }
        self.order = order;
        self.n_equal_steps = k;
        inverse_weights(&self.diff[0], &self.atol, self.rtol, &mut self.scale);
        Ok(())
    }

    /// Rejected steps by cause: (Newton convergence failures, error-test failures).
    pub fn rejections(&self) -> (usize, usize) {
        (self.newton_rejections, self.error_rejections)
    }

    /// The current order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The current step size |h| (the next step's, unless it is clipped).
    pub fn h_abs(&self) -> f64 {
        self.h_abs
    }

    /// Evaluates the Jacobian at (t, y_predict), analytic if the problem has one.
    fn evaluate_jacobian<P: OdeProblem<D>>(&mut self, problem: &mut P, t: f64) {
        let analytic = match self.analytic_jac {
            Some(false) => false,
            _ => {
                let ok = problem.jacobian(t, &self.y_predict, &mut self.jac);
                self.analytic_jac = Some(ok);
                ok
            }
        };
        if !analytic {
            self.stats.rhs_evals += finite_difference_jacobian(
                problem,
                t,
                &self.y_predict,
                &self.f_predict,
                self.h_abs,
                &self.scale,
                &mut self.work_y,
                &mut self.work_f,
                &mut self.jac,
            );
        }
        self.stats.jacobian_evals += 1;
        self.jac_valid = true;
        self.jac_current = true;
        self.steps_since_jac = 0;
    }

    /// Factors I - c J into `lu`. Returns false if singular.
    fn factor_newton_matrix(&mut self, c: f64) -> bool {
        self.lu.copy_from(&self.jac);
        self.lu *= -c;
        for i in 0..self.lu.nrows() {
            self.lu[(i, i)] += 1.0;
        }
        self.stats.lu_decompositions += 1;
        self.steps_since_lu = 0;
        self.c_lu = c;
        self.newton_rate = 1.0;
        self.lu_valid = lu_factor(&mut self.lu, &mut self.piv);
        if self.lu_valid && self.use_inverse {
            let n = self.lu.nrows();
            for j in 0..n {
                self.work_y.fill(0.0);
                self.work_y[j] = 1.0;
                lu_solve(&self.lu, &self.piv, &mut self.work_y);
                self.inverse.set_column(j, &self.work_y);
            }
        }
        self.lu_valid
    }

    /// scipy's `solve_bdf_system` with CVODE's convergence test: solves
    /// d - c f(t_new, y_predict + d) + psi = 0 by simplified Newton with the
    /// current factorization of I - c_lu J. `f_predict` holds f(t_new, y_predict).
    fn solve_bdf_system<P: OdeProblem<D>>(
        &mut self,
        problem: &mut P,
        t_new: f64,
        c: f64,
        tol: f64,
    ) -> Newton {
        // CVODE's 2 / (1 + gamma / gamma_lu) for a stale factorization.
        let correction = if c != self.c_lu {
            2.0 * self.c_lu / (self.c_lu + c)
        } else {
            1.0
        };
        self.y_new.copy_from(&self.y_predict);
        self.d.fill(0.0);
        let max_iter = self.settings.newton_max_iter;
        let mut dy_norm_old = 0.0;
        for m in 0..max_iter {
            let f = if m == 0 {
                &self.f_predict
            } else {
                problem.rhs(t_new, &self.y_new, &mut self.f);
                self.stats.rhs_evals += 1;
                &self.f
            };
            // dy = (I - c_lu J)^-1 (c f - psi - d) * correction
            if self.use_inverse {
                let n = self.dy.len();
                let (inv, r, dy) = (self.inverse.as_slice(), &mut self.work_f, &mut self.dy);
                for i in 0..n {
                    r[i] = c * f[i] - self.psi[i] - self.d[i];
                }
                dy.fill(0.0);
                for j in 0..n {
                    let rj = r[j];
                    for i in 0..n {
                        dy[i] += inv[i + j * n] * rj;
                    }
                }
            } else {
                for i in 0..self.dy.len() {
                    self.dy[i] = c * f[i] - self.psi[i] - self.d[i];
                }
                lu_solve(&self.lu, &self.piv, &mut self.dy);
            }
            if correction != 1.0 {
                self.dy *= correction;
            }
            self.stats.newton_iterations += 1;
            // A non-finite f shows up here as a non-finite norm.
            let dy_norm = wrms(&self.dy, &self.scale);
            if !dy_norm.is_finite() {
                return Newton::Failed;
            }
            let mut rate = 0.0;
            if m > 0 {
                rate = dy_norm / dy_norm_old;
                self.newton_rate = (self.settings.newton_rate_decay * self.newton_rate).max(rate);
                // Divergence, or too slow to converge in the iterations left (scipy).
                let mut rate_left = rate;
                for _ in m + 1..max_iter {
                    rate_left *= rate;
                }
                if rate >= 1.0 || rate_left / (1.0 - rate) * dy_norm > tol {
                    return Newton::Failed;
                }
            }
            self.y_new += &self.dy;
            self.d += &self.dy;
            let converged = dy_norm == 0.0
                || if m == 0 {
                    dy_norm * self.newton_rate.min(1.0) <= tol
                } else {
                    rate / (1.0 - rate) * dy_norm <= tol
                };
            if converged {
                return Newton::Converged { iterations: m + 1 };
            }
            dy_norm_old = dy_norm;
        }
        Newton::Failed
    }

    /// Predictor y_predict = sum_{j<=k} D[j], psi = sum_{1<=j<=k} gamma_j D[j] / alpha_k
    /// and the Newton weights from y_predict.
    fn predict(&mut self) {
        let k = self.order;
        let gamma = &self.coef.gamma;
        let inv_alpha = self.coef.inv_alpha[k];
        for i in 0..self.y_predict.len() {
            let mut yp = self.diff[0][i];
            let mut ps = 0.0;
            for j in 1..=k {
                let dj = self.diff[j][i];
                yp += dj;
                ps += gamma[j] * dj;
            }
            self.y_predict[i] = yp;
            self.psi[i] = ps * inv_alpha;
        }
    }

    /// Makes the history refer to the step actually taken, `h` = t_new - t as
    /// rounded in floating point, when it differs from `h_abs` by more than
    /// [`STEP_ROUNDING_TOLERANCE`]. Near the smallest allowed steps (ten ulps
    /// of t) the rounding reaches several per cent, and the predictor, built
    /// for `h_abs`, then misses by that fraction of ||D[1]||: on Van der Pol
    /// mu = 1000 at rtol = 1e-10 every retry failed its error test with the same
    /// error whatever the step. The equal-step count is kept: the step is the
    /// same one, exactly represented.
    fn match_representable_step(&mut self, h: f64) {
        let factor = h.abs() / self.h_abs;
        if (factor - 1.0).abs() > STEP_ROUNDING_TOLERANCE {
            change_d(&mut self.diff, self.order, factor);
            self.h_abs = h.abs();
        }
    }

    /// CVODE's `cvCheckConstraints` for y >= 0 on every component: after
    /// Newton has converged, negative components of y_new whose weighted RMS
    /// norm is within the Newton tolerance are set to 0 (and the correction d
    /// with them), as they are iteration error; larger violations return the
    /// step factor 0.9 min_i y_n,i / (y_n,i - y_new,i) over the violating
    /// components (at least 0.1), so that the retried step stays non-negative.
    fn project_non_negative(&mut self) -> Option<f64> {
        let n = self.y_new.len();
        let mut sum = 0.0;
        let mut fraction = f64::INFINITY;
        for i in 0..n {
            let y = self.y_new[i];
            if y < 0.0 {
                let r = y * self.scale[i];
                sum += r * r;
                let y_n = self.diff[0][i];
                fraction = fraction.min(if y_n > 0.0 { y_n / (y_n - y) } else { 0.0 });
            }
        }
        if fraction == f64::INFINITY {
            return None;
        }
        if (sum / n as f64).sqrt() <= self.newton_tol[self.order] {
            for i in 0..n {
                let y = self.y_new[i];
                if y < 0.0 {
                    self.d[i] -= y;
                    self.y_new[i] = 0.0;
                }
            }
            return None;
        }
        Some((NON_NEGATIVE_CUT * fraction).max(NON_NEGATIVE_MIN_FACTOR))
    }

    /// Rescales the history to a step `factor` times the current one.
    fn rescale(&mut self, factor: f64) {
        change_d(&mut self.diff, self.order, factor);
        self.h_abs *= factor;
        self.n_equal_steps = 0;
    }

    /// Newton on the current attempt with CVODE's refresh rules; `Failed` means
    /// it did not converge even with a fresh Jacobian.
    fn newton_with_refresh<P: OdeProblem<D>>(
        &mut self,
        problem: &mut P,
        t_new: f64,
        c: f64,
    ) -> Newton {
        let tol = self.newton_tol[self.order];
        let mut force_lu = false;
        loop {
            let gamma_change = (c / self.c_lu - 1.0).abs();
            if force_lu
                || !self.lu_valid
                || gamma_change > self.settings.max_gamma_change
                || self.steps_since_lu >= self.settings.lu_refresh_steps
            {
                if !self.jac_valid
                    || (!self.jac_current
                        && self.steps_since_jac >= self.settings.jac_refresh_steps)
                {
                    self.evaluate_jacobian(problem, t_new);
                }
                if !self.factor_newton_matrix(c) {
                    if self.jac_current {
                        // A singular or non-finite J at this point must not be
                        // reused after the step is cut: evaluate afresh next time.
                        self.jac_valid = false;
                        return Newton::Failed;
                    }
                    self.evaluate_jacobian(problem, t_new);
                    force_lu = true;
                    continue;
                }
            }
            let result = self.solve_bdf_system(problem, t_new, c, tol);
            if result != Newton::Failed || self.jac_current {
                return result;
            }
            self.evaluate_jacobian(problem, t_new);
            force_lu = true;
        }
    }

    /// Between order selections: cut the step at once if the accepted step's
    /// error exceeded the target 1/bias and the factor at the current order
    /// falls below the shrink threshold (see [`BdfConfig::shrink_every_step`]).
    fn shrink_if_over_target(&mut self, error_squared: f64, safety: f64) {
        let bias = self.settings.error_bias[1];
        let biased = bias * bias * error_squared;
        if biased <= 1.0 {
            return;
        }
        let factor = safety * step_factor(biased, 2 * self.order + 1);
        if factor < self.settings.step_shrink_threshold {
            self.rescale(factor.max(self.settings.min_factor));
        }
    }

    /// Order and step selection after n_equal_steps >= order + 1 equal steps
    /// (scipy): estimates for orders k-1, k, k+1 from D, best step factor.
    fn select_order_and_step(&mut self, error_squared: f64, safety: f64) {
        // All error norms are squared here: no roots unless the step changes.
        let k = self.order;
        let ec = &self.coef.error_const;
        let max_order = self.settings.max_order;
        // Weights from y_n (= D[0] now), as for the error test.
        let error_m = if k > 1 && self.settings.fixed_order.is_none() {
            ec[k - 1] * ec[k - 1] * wrms_squared(&self.diff[k], &self.scale)
        } else {
            f64::INFINITY
        };
        let error_p = if k < max_order && self.settings.fixed_order.is_none() {
            ec[k + 1] * ec[k + 1] * wrms_squared(&self.diff[k + 2], &self.scale)
        } else {
            f64::INFINITY
        };
        let bias = self.settings.error_bias;
        let bias2 = [bias[0] * bias[0], bias[1] * bias[1], bias[2] * bias[2]];
        let errors = [
            bias2[0] * error_m,
            bias2[1] * error_squared,
            bias2[2] * error_p,
        ];
        // The order with the largest factor e_q^(-1/(q+1)), compared without
        // roots: order a beats order b iff e_a^(b+1) < e_b^(a+1).
        let beats = |ea: f64, qa: usize, eb: f64, qb: usize| ipow(ea, qb + 1) < ipow(eb, qa + 1);
        let mut new_order = k;
        if k > 1 && beats(errors[0], k - 1, errors[1], k) {
            new_order = k - 1;
        }
        let e_best = errors[new_order + 1 - k];
        if k < max_order && beats(errors[2], k + 1, e_best, new_order) {
            new_order = k + 1;
        }
        let e_new = errors[new_order + 1 - k];
        if !e_new.is_finite() {
            return;
        }
        let order_change = new_order != k && self.settings.always_change_order;
        if !order_change {
            // The step changes only if safety * e^(-1/(q+1)) leaves
            // [shrink threshold, threshold), i.e. e outside
            // ((safety / threshold)^(q+1), (safety / shrink)^(q+1)].
            let grow = e_new
                <= ipow(
                    safety / self.settings.step_change_threshold,
                    2 * new_order + 2,
                );
            let shrink = e_new
                > ipow(
                    safety / self.settings.step_shrink_threshold,
                    2 * new_order + 2,
                );
            if !(grow || shrink) {
                return;
            }
        }
        let factor = (safety * step_factor(e_new, 2 * new_order + 1))
            .clamp(self.settings.min_factor, self.settings.max_factor);
        if order_change
            || factor >= self.settings.step_change_threshold
            || factor < self.settings.step_shrink_threshold
        {
            self.order = new_order;
            self.rescale(factor);
        }
    }
}

/// x^n by repeated multiplication (n <= 7 here).
#[inline]
fn ipow(x: f64, n: usize) -> f64 {
    let mut p = x;
    for _ in 1..n {
        p *= x;
    }
    p
}

/// The checks every method makes ([`crate::ivp::check_inputs`]: the span,
/// `y0` and its dimension, the tolerances, `h0`, `h_max`, `max_steps`),
/// then the BDF's own configuration.
fn validate<D: Dim>(
    dim: D,
    y0: &OVector<f64, D>,
    t0: f64,
    t_end: f64,
    options: &Options,
    config: &BdfConfig,
) -> Result<(), FailureKind>
where
    DefaultAllocator: Allocator<D>,
{
    crate::ivp::check_inputs(dim, t0, y0, t_end, options)?;
    if !(1..=MAX_ORDER).contains(&config.max_order)
        || matches!(config.fixed_order, Some(k) if !(1..=MAX_ORDER).contains(&k))
    {
        return Err(FailureKind::InvalidInput("BDF orders must be in 1..=5"));
    }
    if matches!(config.fixed_step, Some(h) if !(h.is_finite() && h != 0.0)) {
        return Err(FailureKind::InvalidInput(
            "fixed_step must be finite and non-zero",
        ));
    }
    if config.newton_max_iter == 0 {
        return Err(FailureKind::InvalidInput("newton_max_iter must be >= 1"));
    }
    Ok(())
}

impl<D: Dim> Stepper<D> for Bdf<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    fn step<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<(), FailureKind> {
        if self.t == self.t_end {
            // As Radau5 and DoPri5: a caller stepping on has lost count.
            return Err(FailureKind::InvalidInput(
                "step called after reaching t_end",
            ));
        }
        let t = self.t;
        let min_h = min_step(t);
        if self.h_abs > self.h_max {
            let factor = self.h_max / self.h_abs;
            self.rescale(factor);
        } else if self.h_abs < min_h {
            let factor = min_h / self.h_abs;
            self.rescale(factor);
        }
        self.jac_current = false;
        let fixed_step = self.settings.fixed_step.is_some();
        let mut newton_failures = 0;
        let mut error_failures = 0;
        // Whether an attempt of this step met a non-finite f: a step that
        // then shrinks to nothing stopped on the right-hand side, not on
        // the step size (as Radau5 reports it).
        let mut met_non_finite = false;

        let (t_new, newton_iterations, error_squared) = loop {
            if self.stats.steps() >= self.max_steps {
                return Err(FailureKind::TooManySteps {
                    max_steps: self.max_steps,
                });
            }
            if self.h_abs < min_h {
                return Err(if met_non_finite {
                    FailureKind::NonFinite
                } else {
                    FailureKind::StepSizeTooSmall { h: self.h_abs }
                });
            }
            let mut t_new = t + self.direction * self.h_abs;
            if self.direction * (t_new - self.t_end) >= 0.0 {
                t_new = self.t_end;
                let factor = (t_new - t).abs() / self.h_abs;
                if factor != 1.0 {
                    self.rescale(factor);
                }
            } else {
                self.match_representable_step(t_new - t);
            }
            let h = t_new - t;
            let c = h * self.coef.inv_alpha[self.order];
            self.predict();

            problem.rhs(t_new, &self.y_predict, &mut self.f_predict);
            self.stats.rhs_evals += 1;
            // A non-finite f at the predictor fails the attempt before it can
            // poison the Jacobian (finite differences start from f_predict).
            let newton = if all_finite(&self.f_predict) {
                self.newton_with_refresh(problem, t_new, c)
            } else {
                met_non_finite = true;
                Newton::Failed
            };
            let iterations = match newton {
                Newton::Converged { iterations } => iterations,
                Newton::Failed => {
                    self.stats.rejected_steps += 1;
                    self.newton_rejections += 1;
                    newton_failures += 1;
                    if newton_failures >= self.settings.max_newton_failures {
                        return Err(if met_non_finite {
                            FailureKind::NonFinite
                        } else {
                            FailureKind::NewtonFailure
                        });
                    }
                    if fixed_step {
                        return Err(FailureKind::NewtonFailure);
                    }
                    self.rescale(self.settings.newton_fail_factor);
                    continue;
                }
            };
            if self.settings.non_negative
                && !fixed_step
                && let Some(factor) = self.project_non_negative()
            {
                // A violation larger than the Newton tolerance: a shorter step.
                self.stats.rejected_steps += 1;
                self.error_rejections += 1;
                error_failures += 1;
                if error_failures >= self.settings.max_error_failures {
                    return Err(FailureKind::StepSizeTooSmall { h: self.h_abs });
                }
                self.rescale(factor);
                continue;
            }

            // Error test with weights from y_new: C_{k+1} * ||d||.
            // Error test C_k ||d|| <= 1, squared.
            let ec = self.coef.error_const[self.order];
            let error_squared = ec * ec * wrms_squared(&self.d, &self.scale);
            if fixed_step || error_squared <= 1.0 {
                break (t_new, iterations, error_squared);
            }
            self.stats.rejected_steps += 1;
            self.error_rejections += 1;
            error_failures += 1;
            if error_failures >= self.settings.max_error_failures {
                return Err(FailureKind::StepSizeTooSmall { h: self.h_abs });
            }
            let safety = newton_safety(iterations, self.settings.newton_max_iter);
            let mut factor = if error_squared.is_finite() {
                (safety * step_factor(error_squared, 2 * self.order + 1))
                    .max(self.settings.min_factor)
            } else {
                self.settings.min_factor
            };
            // ode15s: after a failure, drop to order k-1 if its estimate
            // C_k nabla^k y_n (from the history) promises the larger step.
            let k = self.order;
            if self.settings.order_drop_on_failure && k > 1 && self.settings.fixed_order.is_none() {
                let error_m = self.coef.error_const[k - 1] * wrms(&self.diff[k], &self.scale);
                let factor_m = (safety * step_factor(error_m, k - 1)).max(self.settings.min_factor);
                if factor_m > factor {
                    factor = factor_m.min(1.0);
                    self.order = k - 1;
                }
            }
            change_d(&mut self.diff, k, factor);
            self.h_abs *= factor;
            self.n_equal_steps = 0;
            if error_failures >= self.settings.error_failures_before_order_one
                && self.order > 1
                && self.settings.fixed_order.is_none()
            {
                // Repeated failures: the history is not trustworthy; fall back to order 1.
                self.order = 1;
            }
        };

        // Accept: D[k+2] = d - D[k+1], D[k+1] = d, D[i] += D[i+1] for i = k..0.
        let k = self.order;
        {
            let (head, tail) = self.diff.split_at_mut(k + 2);
            tail[0].copy_from(&self.d);
            tail[0] -= &head[k + 1];
            head[k + 1].copy_from(&self.d);
        }
        for i in (0..=k).rev() {
            let (head, tail) = self.diff.split_at_mut(i + 1);
            head[i] += &tail[0];
        }
        if self.settings.non_negative {
            // y_new >= 0 was enforced; the cascade above can still leave a
            // negative rounding error in components that are ~0.
            for v in self.diff[0].iter_mut() {
                *v = v.max(0.0);
            }
        }
        if !all_finite(&self.diff[0]) {
            return Err(FailureKind::NonFinite);
        }
        // Weights from y_n for the order selection and the next step's Newton
        // iteration and error test (CVODE computes `ewt` once per step, from y_n).
        inverse_weights(&self.diff[0], &self.atol, self.rtol, &mut self.scale);
        self.t_prev = t;
        self.t = t_new;
        self.stats.accepted_steps += 1;
        self.n_equal_steps += 1;
        self.steps_since_lu += 1;
        self.steps_since_jac += 1;

        if !fixed_step && self.n_equal_steps > k {
            let safety = newton_safety(newton_iterations, self.settings.newton_max_iter);
            self.select_order_and_step(error_squared, safety);
        } else if !fixed_step && self.settings.shrink_every_step {
            let safety = newton_safety(newton_iterations, self.settings.newton_max_iter);
            self.shrink_if_over_target(error_squared, safety);
        }
        Ok(())
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn y(&self) -> &OVector<f64, D> {
        &self.diff[0]
    }

    /// scipy's `BdfDenseOutput`: `y(t) = D[0] + sum_j D[j] prod_{m<j} (t - t_n + m h) / ((m+1) h)`.
    fn dense_into(&self, t: f64, out: &mut OVector<f64, D>) {
        let h = self.direction * self.h_abs;
        out.copy_from(&self.diff[0]);
        let mut p = 1.0;
        for j in 1..=self.order {
            let m = (j - 1) as f64;
            p *= (t - self.t + m * h) / ((m + 1.0) * h);
            out.axpy(p, &self.diff[j], 1.0);
        }
    }

    /// The dense polynomial in powers of s = (t - t_n) / (t_n - t_{n-1}):
    /// with r = (t_n - t_{n-1}) / h, the j-th basis term is prod_{m<j} (r s + m) / (m + 1).
    fn dense_segment(&self) -> DenseSegment<D> {
        let big_h = self.t - self.t_prev;
        let k = if big_h == 0.0 { 0 } else { self.order };
        let r = big_h / (self.direction * self.h_abs);
        // basis[j][p]: coefficient of s^p in the j-th basis polynomial.
        let mut basis = [[0.0; MAX_ORDER + 2]; MAX_ORDER + 2];
        basis[0][0] = 1.0;
        for j in 1..=k {
            let m = (j - 1) as f64;
            for p in 0..=j {
                let shift = if p < j { basis[j - 1][p] * m } else { 0.0 };
                let times_s = if p > 0 { basis[j - 1][p - 1] * r } else { 0.0 };
                basis[j][p] = (shift + times_s) / (m + 1.0);
            }
        }
        let coeffs = (0..=k)
            .map(|p| {
                let mut c = self.diff[0].clone() * basis[0][p];
                for (j, row) in basis.iter().enumerate().take(k + 1).skip(1) {
                    c.axpy(row[p], &self.diff[j], 1.0);
                }
                c
            })
            .collect();
        DenseSegment {
            t_start: self.t_prev,
            t_end: self.t,
            coeffs,
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn t_end(&self) -> Option<f64> {
        Some(self.t_end)
    }
}

/// The step-size factor e^(-1/(q+1)) of an order-q error estimate e >= 0.
///
/// Computed as 2^(-log2(e) / (q+1)) with short polynomials (relative error
/// below 2e-5, far inside what step-size selection can use): libm's `pow` was
/// a tenth of the run time on small systems. e = 0 gives infinity, e = inf or NaN 0.
pub fn step_factor(e: f64, q: usize) -> f64 {
    if e.is_nan() || e == f64::INFINITY {
        return 0.0;
    }
    if e <= 0.0 {
        return f64::INFINITY;
    }
    let bits = e.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    if biased == 0 {
        // Subnormal: far below any tolerance; the caller clamps the factor.
        return f64::INFINITY;
    }
    // e = m 2^x with m in [1, 2); log2(m) = 2/ln2 atanh(t), t = (m-1)/(m+1) < 1/3.
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let atanh =
        t * (1.0 + t2 * (1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (1.0 / 7.0 + t2 * (1.0 / 9.0)))));
    let log2 = (biased - 1023) as f64 + 2.0 * std::f64::consts::LOG2_E * atanh;
    let y = (-log2 / (q as f64 + 1.0)).clamp(-1000.0, 1000.0);
    // 2^y = 2^i 2^f with f in [0, 1): Taylor series of e^(f ln 2) to degree 7.
    let i = y.floor();
    let z = (y - i) * std::f64::consts::LN_2;
    let p = 1.0
        + z * (1.0
            + z * (1.0 / 2.0
                + z * (1.0 / 6.0
                    + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z * (1.0 / 720.0 + z / 5040.0))))));
    p * f64::from_bits(((i as i64 + 1023) as u64) << 52)
}

/// scipy's step safety factor, smaller when Newton needed more iterations:
/// 0.9 (2 m + 1) / (2 m + iterations), m = the iteration limit.
fn newton_safety(iterations: usize, max_iter: usize) -> f64 {
    0.9 * (2 * max_iter + 1) as f64 / (2 * max_iter + iterations) as f64
}
