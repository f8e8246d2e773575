//! Radau IIA of order 5 (three stages) on the design of Hairer's RADAU5.
//!
//! Reference: E. Hairer and G. Wanner, *Solving Ordinary Differential Equations II*,
//! 2nd ed., Springer 1996, section IV.8 ("Implementation of implicit Runge-Kutta
//! methods"), and the logic of the Fortran code radau5.f (version of 2002) by the
//! same authors. Equation numbers below refer to IV.8.
//!
//! The method in short:
//! * The 3n stage system for Z = (Y_i - y0) is solved by simplified Newton. The
//!   matrix A^-1 of the Butcher tableau is diagonalised, T^-1 A^-1 T = diag(gamma,
//!   alpha +- i beta) (8.16), so each iteration solves one real n x n system with
//!   (gamma/h - J) and one complex n x n system with ((alpha + i beta)/h - J) (8.17-8.18).
//! * Starting values come from the previous step's collocation polynomial
//!   extrapolated (8.20 ff.); the contraction rate theta is watched and the step is
//!   cut as soon as convergence within the iteration budget looks impossible (8.22).
//! * The error estimate is the "filtered" one (8.19-8.20 with (8.23)):
//!   err = (gamma/h - J)^-1 [f(x0, y0) + (e1 Z1 + e2 Z2 + e3 Z3)/h], applied once more
//!   on the first step and after a rejection so that it stays bounded for stiff components.
//! * Step sizes: the predictive controller of Gustafsson (8.25), a safety factor
//!   that shrinks with the number of Newton iterations, hnew/h clamped to [0.2, 8];
//!   the Jacobian is kept when the iteration converged fast, and h and the LU too
//!   when the step would change by less than 20 %.
//! * Dense output: the collocation polynomial, stored as divided differences.
//! * Second-order problems y = (x1, x2, ...) with x1' = x2 ([`RadauConfig::m1`],
//!   RADAU5's IWORK(9)): the Newton systems reduce by a Schur complement to
//!   (n - m1) x (n - m1) as in radau5.f's DECOMR/DECOMC/SLVRAD, and only the
//!   lower n - m1 rows of the Jacobian are used.
//! * Record and replay ([`RadauConfig::record`], [`RadauConfig::replay`]): a
//!   replay repeats a recorded run's steps, Newton counts and Jacobian and
//!   factorisation points without step control, so finite differences of
//!   replayed runs are smooth (internal numerical differentiation).
//!
//! Counters follow RADAU5's: `rhs_evals` = NFCN (plus finite-difference evaluations
//! when no analytic Jacobian is given), `jacobian_evals` = NJAC, `lu_decompositions` =
//! NDEC (a real and a complex factorisation together count as one), `accepted_steps` =
//! NACCPT, and `accepted_steps + rejected_steps` = NSTEP (all computed steps,
//! including Newton failures). RADAU5's own NREJCT (error-test rejections after
//! the first accepted step) is [`Radau5::error_test_rejections`].
//!
//! With `Options::h0 = None` the first step is RADAU5's default 1e-6
//! ([`RadauConfig::default_h0`]) rather than the Hairer-Norsett-Wanner estimate:
//! the step control adapts within a few steps, and this reproduces the Fortran
//! code's counts (Robertson to 1e11 at rtol 1e-6: 208 steps, 1495 f evaluations).

// The coefficients are given to radau5.f's 20 digits, more than f64 holds.
#![allow(clippy::excessive_precision)]

use std::sync::Arc;

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector, U1};

use crate::common::finite_difference_jacobian;
use crate::error::FailureKind;
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::solution::DenseSegment;
use crate::stats::Stats;
use crate::stepper::Stepper;

// ---------------------------------------------------------------------------
// Coefficients of the method (Hairer & Wanner II, Table 5.6 and IV.8; radau5.f).
// ---------------------------------------------------------------------------

/// Collocation nodes c1 = (4 - sqrt 6)/10, c2 = (4 + sqrt 6)/10, c3 = 1.
const C1: f64 = 0.155_051_025_721_682_19;
const C2: f64 = 0.644_948_974_278_317_8;
/// c1 - 1 and c2 - 1: the nodes measured from the end of the step (dense output).
const C1M1: f64 = C1 - 1.0;
const C2M1: f64 = C2 - 1.0;
const C1MC2: f64 = C1 - C2;

/// Error-estimate weights e_i / gamma0 (radau5.f DD1..DD3):
/// dd1 = -(13 + 7 sqrt 6)/3, dd2 = (-13 + 7 sqrt 6)/3, dd3 = -1/3.
const DD1: f64 = -10.048_809_399_827_416;
const DD2: f64 = 1.382_142_733_160_749;
const DD3: f64 = -1.0 / 3.0;

/// Eigenvalues of A^-1: the real one gamma (radau5.f U1 after inversion) and the
/// complex pair alpha +- i beta (8.16).
const GAMMA: f64 = 3.637_834_252_744_495_7;
const ALPHA: f64 = 2.681_082_873_627_752;
const BETA: f64 = 3.050_430_199_247_410_6;

/// The transformation T with T^-1 A^-1 T = [[gamma, 0, 0], [0, alpha, -beta], [0, beta, alpha]]
/// (radau5.f T11..T31; T32 = 1 and T33 = 0 are implicit).
const T11: f64 = 9.123_239_487_089_294_279_2e-2;
const T12: f64 = -0.141_255_295_020_954_208_43;
const T13: f64 = -3.002_919_410_514_742_449_2e-2;
const T21: f64 = 0.241_717_932_707_107_018_96;
const T22: f64 = 0.204_129_352_293_799_931_99;
const T23: f64 = 0.382_942_112_757_261_937_79;
const T31: f64 = 0.966_048_182_615_092_936_19;
/// Its inverse (radau5.f TI11..TI33).
const TI11: f64 = 4.325_579_890_063_155_351;
const TI12: f64 = 0.339_199_251_815_809_869_54;
const TI13: f64 = 0.541_770_539_935_874_871_19;
const TI21: f64 = -4.178_718_591_551_904_727_3;
const TI22: f64 = -0.327_682_820_761_062_387_08;
const TI23: f64 = 0.476_623_554_500_550_451_96;
const TI31: f64 = -0.502_872_634_945_786_875_95;
const TI32: f64 = 2.571_926_949_855_605_429_2;
const TI33: f64 = -0.596_039_204_828_224_924_97;

/// Tolerance transformation (radau5.f, EXPM = 2/3): the code works with
/// rtol' = 0.1 rtol^(2/3) and atol' = rtol' atol / rtol, chosen so that the
/// global error at t_end comes out roughly proportional to the requested rtol.
const TOL_EXPONENT: f64 = 2.0 / 3.0;
const TOL_FACTOR: f64 = 0.1;

/// Floor of the scaled error norm (radau5.f ESTRAD: ERR = MAX(ERR, 1.D-10)), so
/// the step-size formula never divides by zero.
const ERR_FLOOR: f64 = 1e-10;
/// Divergence threshold of the Newton contraction rate (radau5.f: THETA < 0.99).
const THETA_DIVERGENCE: f64 = 0.99;
/// Step-reduction factor and clamp after a predicted Newton failure (radau5.f:
/// HHFAC = 0.8 * QNEWT**(-1/(4+NIT-1-NEWT)), QNEWT = MAX(1e-4, MIN(20, DYTH))).
const NEWTON_CUT_SAFETY: f64 = 0.8;
const NEWTON_CUT_QMIN: f64 = 1e-4;
const NEWTON_CUT_QMAX: f64 = 20.0;
/// Step factor after an unexpected rejection (Newton divergence or singular matrix).
const UNEXPECTED_REJECTION_FACTOR: f64 = 0.5;
/// Step factor after a rejection of the very first step (radau5.f: H = H * 0.1).
const FIRST_STEP_REJECTION_FACTOR: f64 = 0.1;
/// Singular matrices tolerated before giving up (radau5.f: NSING >= 5).
const MAX_SINGULAR: usize = 5;
/// Non-finite Newton iterates tolerated in a row (not in RADAU5, which has no NaN
/// check): each halves the step; after this many the solve stops with `NonFinite`.
const MAX_NONFINITE: usize = 10;
/// Exponent of the faccon update before each step's Newton iteration (radau5.f:
/// FACCON = MAX(FACCON, UROUND)**0.8), the damped memory of the last contraction rate.
const FACCON_EXPONENT: f64 = 0.8;
/// Lower bound of the error memory in Gustafsson's controller (radau5.f: ERRACC = MAX(1e-2, ERR)).
const ERRACC_FLOOR: f64 = 1e-2;
/// Upper bound of the default Newton tolerance (radau5.f: FNEWT = MAX(10 UROUND/RTOL', MIN(0.03, RTOL'**0.5))).
const FNEWT_MAX: f64 = 0.03;
/// Margin for stretching the first step to the end of the span
/// (radau5.f: IF ((X+H*1.0001-XEND)*POSNEG >= 0) take the step exactly to XEND).
const LAST_STEP_MARGIN: f64 = 1.0001;
/// A breakpoint closer than this to the current time or to the end of the
/// span (relative to the span's largest |t|, at least 1) is no breakpoint:
/// no step of a few ulps to it, and none left over to the end.
const BREAKPOINT_GAP: f64 = 1e-9;

/// The first of `breakpoints` strictly ahead of `t` toward `t_end` (by more
/// than [`BREAKPOINT_GAP`]) and before it.
fn next_breakpoint(breakpoints: &[f64], t: f64, t_end: f64, posneg: f64) -> Option<f64> {
    let gap = BREAKPOINT_GAP * t.abs().max(t_end.abs()).max(1.0);
    breakpoints
        .iter()
        .copied()
        .filter(|&b| (b - t) * posneg > gap && (t_end - b) * posneg > gap)
        .min_by(|a, b| ((a - t) * posneg).total_cmp(&((b - t) * posneg)))
}
/// The step is too small when H * this <= |t| * uround (radau5.f: 0.1D0*ABS(H) <= ABS(X)*UROUND).
const MIN_STEP_FACTOR: f64 = 0.1;
/// Relative tolerance of the check f_i(t0, y0) = y_(m1+i) of [`RadauConfig::m1`]
/// (not in RADAU5): a copy passes exactly, a misconfigured structure fails.
const SECOND_ORDER_CHECK_TOL: f64 = 1e-12;

/// Tuning constants of Radau5, named after and defaulted to radau5.f's WORK/IWORK entries.
#[derive(Debug, Clone, PartialEq)]
pub struct RadauConfig {
    /// Unit roundoff (WORK(1), default 1e-16 as in radau5.f).
    pub uround: f64,
    /// Safety factor of step prediction (WORK(2), SAFE = 0.9).
    pub safety: f64,
    /// Recompute J only if the last Newton contraction rate exceeded this
    /// (WORK(3), THET = 0.001: for small systems J is cheap).
    pub jacobian_reuse_theta: f64,
    /// Newton stopping tolerance (WORK(4)); `None` gives radau5.f's
    /// FNEWT = max(10 uround / rtol', min(0.03, sqrt(rtol'))).
    pub newton_tol: Option<f64>,
    /// Maximum Newton iterations per step (IWORK(3), NIT = 7).
    pub max_newton_iterations: usize,
    /// Start Newton from zero instead of the extrapolated collocation polynomial (IWORK(4) != 0).
    pub zero_start: bool,
    /// Keep h (and the LU) when hnew/h lies in [keep_low, keep_high] (WORK(5), WORK(6) = 1.0, 1.2).
    pub keep_step_low: f64,
    pub keep_step_high: f64,
    /// Bounds of the step ratio, min_step_ratio <= hnew/h <= max_step_ratio
    /// (WORK(8) = 0.2 and WORK(9) = 8; radau5.f's FACL = 1/WORK(8), FACR = 1/WORK(9)).
    pub min_step_ratio: f64,
    pub max_step_ratio: f64,
    /// Gustafsson's predictive controller (IWORK(8) = 1) or the classical one (IWORK(8) = 2).
    pub predictive: bool,
    /// Initial step when `Options::h0` is `None` (radau5.f: H = 0 means 1e-6).
    pub default_h0: f64,
    /// Fixed-step mode for convergence studies: every step has this size (the last
    /// one is clipped to t_end), no error control, Newton iterated to convergence
    /// with a fresh Jacobian each step.
    pub fixed_step: Option<f64>,
    /// Second-order structure (IWORK(9) = M1, with radau5.f's M2 = M1): the
    /// derivatives of the first `m1` components are the next `m1` components,
    /// y = (x1, x2, x3) with x1' = x2 (positions and velocities; x3, possibly
    /// empty, any further first-order states). The Jacobian is then
    /// [[0, I, 0], [J21, J22, J23]] and only its lower n - m1 rows are read
    /// (the upper rows of an analytic or finite-difference J are ignored); the
    /// Newton systems shrink by a Schur complement to (n - m1) x (n - m1)
    /// (radau5.f DECOMR, DECOMC, SLVRAD; the derivation is at `NewtonMatrices`
    /// in the source). The same Newton iterates as the full systems, up to
    /// rounding. 0 (the default) is off; otherwise 2 m1 <= n, and
    /// f_i(t0, y0) = y_(m1+i) for i < m1 is checked at t0 (only there).
    pub m1: usize,
    /// Record every accepted step ([`Radau5::recorded_steps`]) so that a
    /// later run can repeat the same arithmetic (`replay`).
    pub record: bool,
    /// Replay mode, for internal numerical differentiation (Bock 1981;
    /// Hairer, Norsett & Wanner I, sec. II.6): take exactly these steps,
    /// with the same Newton iteration counts and the same Jacobian and
    /// factorisation points, no error test and no step-size control. The
    /// result is then a smooth function of the initial state and of the
    /// right-hand side's parameters (the adaptive choices are what makes a
    /// finite difference of two adaptive runs noisy), and replaying the
    /// recorded run itself repeats it to the bit. The steps must come from a
    /// run over the same span.
    pub replay: Option<Arc<[RecordedStep]>>,
    /// Times where the right-hand side is not smooth in `t` (a control's
    /// kink, a switch): no step crosses one, a step that would is shortened
    /// to end on it, as CVODE's `tstop` and LSODE's `tcrit` (Hindmarsh
    /// 1983). A step across a kink sees a large error estimate and is
    /// rejected, often more than once; ending on it costs a short step.
    /// Any order; those outside the span, or within `1e-9` (relative) of its
    /// end, are ignored, as are all in fixed-step mode. Empty by default.
    pub breakpoints: Arc<[f64]>,
}

/// One accepted step of a recorded run ([`RadauConfig::record`]): what
/// [`RadauConfig::replay`] needs to repeat its arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedStep {
    /// The step size.
    pub h: f64,
    /// Newton iterations of the accepted attempt.
    pub newton_iterations: u32,
    /// The Jacobian was evaluated at the step's start, with this step size
    /// in its finite-difference increments (`None`: the previous one kept).
    pub jacobian_h: Option<f64>,
    /// The Newton matrices were factorised for this step's h (otherwise the
    /// previous step's are reused: same h).
    pub factorized: bool,
}

impl Default for RadauConfig {
    fn default() -> Self {
        RadauConfig {
            uround: 1e-16,
            safety: 0.9,
            jacobian_reuse_theta: 0.001,
            newton_tol: None,
            max_newton_iterations: 7,
            zero_start: false,
            keep_step_low: 1.0,
            keep_step_high: 1.2,
            min_step_ratio: 0.2,
            max_step_ratio: 8.0,
            predictive: true,
            default_h0: 1e-6,
            fixed_step: None,
            m1: 0,
            record: false,
            replay: None,
            breakpoints: Arc::from([]),
        }
    }
}

/// Where the next attempt enters RADAU5's loop (labels 10, 20 and 30 of radcor).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Entry {
    /// Evaluate the Jacobian, then factorise (label 10).
    Jacobian,
    /// Factorise E1 and E2 for the current h with the kept Jacobian (label 20).
    Factorize,
    /// Reuse the factorisation: h is unchanged (label 30).
    Solve,
}

/// How one attempt ended.
enum Attempt {
    Accepted,
    Retry,
}

/// Radau IIA order 5 stepper (see the module documentation).
pub struct Radau5<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    config: RadauConfig,
    // Time and step.
    t: f64,
    t_prev: f64,
    t_end: f64,
    posneg: f64,
    h: f64,
    /// The step of the last accepted step (HOLD), the length of the dense-output interval.
    h_old: f64,
    h_max: f64,
    /// h and err of the last accepted step, for Gustafsson's controller (HACC, ERRACC).
    h_acc: f64,
    err_acc: f64,
    /// Newton contraction rate and its memory.
    theta: f64,
    faccon: f64,
    fnewt: f64,
    first: bool,
    reject: bool,
    last: bool,
    /// The breakpoint the current step was shortened to end on.
    stop_at: Option<f64>,
    finished: bool,
    caljac: bool,
    entry: Entry,
    nsing: usize,
    nonfinite: usize,
    analytic_jacobian: bool,
    // Transformed tolerances.
    rtol: f64,
    atol: OVector<f64, D>,
    // State.
    y: OVector<f64, D>,
    /// f(t, y) at the current point (RADAU5's Y0).
    f0: OVector<f64, D>,
    /// 1 / (atol'_i + rtol' |y_i|): the inverse error scale.
    scal: OVector<f64, D>,
    z1: OVector<f64, D>,
    z2: OVector<f64, D>,
    z3: OVector<f64, D>,
    w1: OVector<f64, D>,
    w2: OVector<f64, D>,
    w3: OVector<f64, D>,
    tmp: OVector<f64, D>,
    tmp2: OVector<f64, D>,
    /// Divided differences of the collocation polynomial (RADAU5's CONT(N+1..4N)).
    cont1: OVector<f64, D>,
    cont2: OVector<f64, D>,
    cont3: OVector<f64, D>,
    /// The Jacobian and the factorised Newton matrices.
    newton: NewtonMatrices<D>,
    stats: Stats,
    /// RADAU5's NREJCT: error-test rejections after the first accepted step.
    nrejct: usize,
    /// RADAU5's NSTEP: all computed steps.
    nstep: usize,
    max_steps: usize,
    /// The accepted steps so far ([`RadauConfig::record`]), and what the
    /// current step has done toward its record: the step size of a
    /// Jacobian evaluated at its start, and whether it factorised.
    recorded: Vec<RecordedStep>,
    step_jacobian_h: Option<f64>,
    step_factorized: bool,
}

impl<D: Dim> Radau5<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// A Radau5 stepper with RADAU5's default tuning.
    pub fn new<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
    ) -> Result<Self, FailureKind> {
        Self::with_config(problem, t0, y0, t_end, options, RadauConfig::default())
    }

    /// A Radau5 stepper with explicit tuning constants.
    pub fn with_config<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
        config: RadauConfig,
    ) -> Result<Self, FailureKind> {
        crate::ivp::check_inputs(problem.dim(), t0, &y0, t_end, options)?;
        if options.rtol <= 10.0 * config.uround {
            return Err(FailureKind::InvalidInput("rtol must exceed 10 * uround"));
        }
        if config.max_newton_iterations == 0
            || !(config.safety > 1e-3 && config.safety < 1.0)
            || config.keep_step_low > 1.0
            || config.keep_step_high < 1.0
            || !(config.min_step_ratio > 0.0 && config.min_step_ratio <= 1.0)
            || config.max_step_ratio < 1.0
        {
            return Err(FailureKind::InvalidInput("inconsistent RadauConfig"));
        }
        if let Some(hf) = config.fixed_step
            && !(hf.is_finite() && hf > 0.0)
        {
            return Err(FailureKind::InvalidInput("fixed step must be positive"));
        }
        if let Some(steps) = &config.replay
            && (steps.is_empty()
                || steps
                    .iter()
                    .any(|s| !(s.h.is_finite() && s.h * (t_end - t0) > 0.0)))
        {
            return Err(FailureKind::InvalidInput(
                "replay: the recorded steps are empty or do not point toward t_end",
            ));
        }
        if 2 * config.m1 > y0.len() {
            return Err(FailureKind::InvalidInput(
                "RadauConfig::m1: the second-order structure x1' = x2 needs 2 m1 <= n",
            ));
        }
        let dim = problem.dim();
        let n = y0.len();
        let zeros = || OVector::<f64, D>::zeros_generic(dim, U1);
        let mzeros = || OMatrix::<f64, D, D>::zeros_generic(dim, dim);

        // Tolerance transformation.
        let rtol = TOL_FACTOR * options.rtol.powf(TOL_EXPONENT);
        let mut atol = zeros();
        for i in 0..n {
            atol[i] = rtol * options.atol.get(i) / options.rtol;
        }
        let fnewt = config
            .newton_tol
            .unwrap_or_else(|| (10.0 * config.uround / rtol).max(FNEWT_MAX.min(rtol.sqrt())));

        let posneg = (t_end - t0).signum();
        let span = (t_end - t0).abs();
        let h_max = options.h_max.map_or(span, |m| m.abs().min(span));
        let mut h = match config.fixed_step {
            Some(hf) => hf,
            None => options.h0.unwrap_or(config.default_h0).abs(),
        };
        if h <= 10.0 * config.uround {
            h = config.default_h0;
        }
        h = h.min(h_max) * posneg;
        let mut last = false;
        if (t0 + h * LAST_STEP_MARGIN - t_end) * posneg >= 0.0 {
            h = t_end - t0;
            last = true;
        }
        let mut stop_at = None;
        if config.fixed_step.is_none()
            && let Some(b) = next_breakpoint(&config.breakpoints, t0, t_end, posneg)
            && (b - t0).abs() <= h.abs()
        {
            // The first step ends on the first breakpoint it would cross.
            (h, last, stop_at) = (b - t0, false, Some(b));
        }

        let mut s = Radau5 {
            t: t0,
            t_prev: t0,
            t_end,
            posneg,
            h,
            h_old: h,
            h_max,
            h_acc: 0.0,
            err_acc: 0.0,
            theta: 0.0,
            faccon: 1.0,
            fnewt,
            first: true,
            reject: false,
            last,
            stop_at,
            finished: false,
            caljac: false,
            entry: Entry::Jacobian,
            nsing: 0,
            nonfinite: 0,
            analytic_jacobian: true,
            rtol,
            atol,
            y: y0,
            f0: zeros(),
            scal: zeros(),
            z1: zeros(),
            z2: zeros(),
            z3: zeros(),
            w1: zeros(),
            w2: zeros(),
            w3: zeros(),
            tmp: zeros(),
            tmp2: zeros(),
            cont1: zeros(),
            cont2: zeros(),
            cont3: zeros(),
            newton: NewtonMatrices {
                m1: config.m1,
                jac: mzeros(),
                e1: mzeros(),
                e2r: mzeros(),
                e2i: mzeros(),
                ip1: OVector::<usize, D>::from_element_generic(dim, U1, 0),
                ip2: OVector::<usize, D>::from_element_generic(dim, U1, 0),
                fac1: 0.0,
                alphn: 0.0,
                betan: 0.0,
            },
            stats: Stats::default(),
            nrejct: 0,
            nstep: 0,
            max_steps: options.max_steps,
            recorded: Vec::new(),
            step_jacobian_h: None,
            step_factorized: false,
            config,
        };
        s.update_scale();
        problem.rhs(t0, &s.y, &mut s.f0);
        s.stats.rhs_evals += 1;
        if !all_finite(&s.f0) {
            return Err(FailureKind::NonFinite);
        }
        if !is_second_order(s.y.as_slice(), s.f0.as_slice(), s.config.m1) {
            return Err(FailureKind::InvalidInput(
                "RadauConfig::m1: f_i(t0, y0) differs from y_(m1+i) for some i < m1",
            ));
        }
        Ok(s)
    }

    /// The step size the next attempt will use.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// RADAU5's NREJCT: steps rejected by the error test after the first accepted step.
    pub fn error_test_rejections(&self) -> usize {
        self.nrejct
    }

    /// The tuning constants in use.
    pub fn config(&self) -> &RadauConfig {
        &self.config
    }

    /// The accepted steps so far, when [`RadauConfig::record`] is on
    /// (empty otherwise): the input of [`RadauConfig::replay`].
    pub fn recorded_steps(&self) -> &[RecordedStep] {
        &self.recorded
    }

    /// Notes an accepted step of `newton_iterations` for the record.
    fn record_step(&mut self, newton_iterations: usize) {
        if self.config.record {
            self.recorded.push(RecordedStep {
                h: self.h,
                newton_iterations: newton_iterations as u32,
                jacobian_h: self.step_jacobian_h,
                factorized: self.step_factorized,
            });
        }
        self.step_jacobian_h = None;
        self.step_factorized = false;
    }

    /// scal_i = atol'_i + rtol' |y_i|.
    fn update_scale(&mut self) {
        for i in 0..self.y.len() {
            // Stored inverted: the norms multiply instead of divide.
            self.scal[i] = 1.0 / (self.atol[i] + self.rtol * self.y[i].abs());
        }
    }

    /// Label 10: a fresh Jacobian at (t, y).
    fn compute_jacobian<P: OdeProblem<D>>(&mut self, problem: &mut P) {
        self.stats.jacobian_evals += 1;
        if self.analytic_jacobian {
            self.analytic_jacobian = problem.jacobian(self.t, &self.y, &mut self.newton.jac);
        }
        if !self.analytic_jacobian {
            let evals = finite_difference_jacobian(
                problem,
                self.t,
                &self.y,
                &self.f0,
                self.h,
                &self.scal,
                &mut self.tmp,
                &mut self.tmp2,
                &mut self.newton.jac,
            );
            self.stats.rhs_evals += evals;
        }
        self.caljac = true;
        self.step_jacobian_h = Some(self.h);
    }

    /// Label 20: the Newton matrices for the current h (8.17-8.18). Returns false
    /// if either is singular.
    fn factorize(&mut self) -> bool {
        self.step_factorized = true;
        self.newton.factorize(self.h)
    }

    /// Starting values for Newton: zero on the first step, else the previous
    /// collocation polynomial extrapolated to the new nodes (the W = T^-1 Z too).
    fn starting_values(&mut self) {
        if self.first || self.config.zero_start {
            self.z1.fill(0.0);
            self.z2.fill(0.0);
            self.z3.fill(0.0);
            self.w1.fill(0.0);
            self.w2.fill(0.0);
            self.w3.fill(0.0);
            return;
        }
        let c3q = self.h / self.h_old;
        let c1q = C1 * c3q;
        let c2q = C2 * c3q;
        for i in 0..self.y.len() {
            let (ak1, ak2, ak3) = (self.cont1[i], self.cont2[i], self.cont3[i]);
            let z1 = c1q * (ak1 + (c1q - C2M1) * (ak2 + (c1q - C1M1) * ak3));
            let z2 = c2q * (ak1 + (c2q - C2M1) * (ak2 + (c2q - C1M1) * ak3));
            let z3 = c3q * (ak1 + (c3q - C2M1) * (ak2 + (c3q - C1M1) * ak3));
            self.z1[i] = z1;
            self.z2[i] = z2;
            self.z3[i] = z3;
            self.w1[i] = TI11 * z1 + TI12 * z2 + TI13 * z3;
            self.w2[i] = TI21 * z1 + TI22 * z2 + TI23 * z3;
            self.w3[i] = TI31 * z1 + TI32 * z2 + TI33 * z3;
        }
    }

    /// The stage derivatives f(t + c_i h, y + Z_i), written over z1..z3 (as RADAU5 does).
    fn stage_rhs<P: OdeProblem<D>>(&mut self, problem: &mut P) {
        let (t, h) = (self.t, self.h);
        self.y.add_to(&self.z1, &mut self.tmp);
        problem.rhs(t + C1 * h, &self.tmp, &mut self.z1);
        self.y.add_to(&self.z2, &mut self.tmp);
        problem.rhs(t + C2 * h, &self.tmp, &mut self.z2);
        self.y.add_to(&self.z3, &mut self.tmp);
        problem.rhs(t + h, &self.tmp, &mut self.z3);
        self.stats.rhs_evals += 3;
    }

    /// One simplified-Newton increment (radau5.f SLVRAD with IJOB = 1): transforms
    /// the stage derivatives by T^-1 and solves the real and complex systems.
    /// On return z1..z3 hold the increments of W.
    fn newton_increment(&mut self) {
        let (fac1, alphn, betan) = (self.newton.fac1, self.newton.alphn, self.newton.betan);
        for i in 0..self.y.len() {
            let (a1, a2, a3) = (self.z1[i], self.z2[i], self.z3[i]);
            let s2 = -self.w2[i];
            let s3 = -self.w3[i];
            self.z1[i] = TI11 * a1 + TI12 * a2 + TI13 * a3 - self.w1[i] * fac1;
            let b2 = TI21 * a1 + TI22 * a2 + TI23 * a3;
            let b3 = TI31 * a1 + TI32 * a2 + TI33 * a3;
            self.z2[i] = b2 + s2 * alphn - s3 * betan;
            self.z3[i] = b3 + s3 * alphn + s2 * betan;
        }
        self.newton.solve_real(self.z1.as_mut_slice());
        self.newton
            .solve_complex(self.z2.as_mut_slice(), self.z3.as_mut_slice());
    }

    /// The simplified Newton iteration (8.21 with theta monitoring, 8.22).
    fn newton<P: OdeProblem<D>>(&mut self, problem: &mut P) -> NewtonOutcome {
        let nit = self.config.max_newton_iterations;
        let fixed = self.config.fixed_step.is_some();
        let n3 = (3 * self.y.len()) as f64;
        let mut newt = 0usize;
        self.faccon = self.faccon.max(self.config.uround).powf(FACCON_EXPONENT);
        self.theta = self.config.jacobian_reuse_theta.abs();
        let mut dynold = 0.0;
        let mut thqold = 0.0;
        loop {
            if newt >= nit {
                return NewtonOutcome::Diverged;
            }
            self.stage_rhs(problem);
            self.newton_increment();
            self.stats.newton_iterations += 1;
            newt += 1;
            let mut sum = 0.0;
            for i in 0..self.y.len() {
                let d1 = self.z1[i] * self.scal[i];
                let d2 = self.z2[i] * self.scal[i];
                let d3 = self.z3[i] * self.scal[i];
                sum += d1 * d1 + d2 * d2 + d3 * d3;
            }
            let dyno = (sum / n3).sqrt();
            if !dyno.is_finite() {
                return NewtonOutcome::NonFinite;
            }
            if newt > 1 && newt < nit {
                let thq = dyno / dynold;
                self.theta = if newt == 2 {
                    thq
                } else {
                    (thq * thqold).sqrt()
                };
                thqold = thq;
                if self.theta < THETA_DIVERGENCE {
                    self.faccon = self.theta / (1.0 - self.theta);
                    let dyth =
                        self.faccon * dyno * self.theta.powi((nit - 1 - newt) as i32) / self.fnewt;
                    if dyth >= 1.0 && !fixed {
                        let qnewt = dyth.clamp(NEWTON_CUT_QMIN, NEWTON_CUT_QMAX);
                        let hhfac = NEWTON_CUT_SAFETY
                            * qnewt.powf(-1.0 / (4.0 + nit as f64 - 1.0 - newt as f64));
                        return NewtonOutcome::Cut(hhfac);
                    }
                } else {
                    return NewtonOutcome::Diverged;
                }
            }
            dynold = dyno.max(self.config.uround);
            self.apply_increment();
            if self.faccon * dyno <= self.fnewt {
                return NewtonOutcome::Converged(newt);
            }
        }
    }

    /// W += the increment in z1..z3, then Z = T W.
    #[inline(always)]
    fn apply_increment(&mut self) {
        for i in 0..self.y.len() {
            let f1 = self.w1[i] + self.z1[i];
            let f2 = self.w2[i] + self.z2[i];
            let f3 = self.w3[i] + self.z3[i];
            self.w1[i] = f1;
            self.w2[i] = f2;
            self.w3[i] = f3;
            self.z1[i] = T11 * f1 + T12 * f2 + T13 * f3;
            self.z2[i] = T21 * f1 + T22 * f2 + T23 * f3;
            self.z3[i] = T31 * f1 + f2;
        }
    }

    /// One step of replay mode ([`RadauConfig::replay`]): the recorded
    /// step's Jacobian, factorisation and Newton iterations, accepted as is.
    fn replay_step<P: OdeProblem<D>>(
        &mut self,
        problem: &mut P,
        steps: &[RecordedStep],
    ) -> Result<(), FailureKind> {
        let k = self.stats.accepted_steps;
        let Some(step) = steps.get(k).copied() else {
            return Err(FailureKind::InvalidInput(
                "replay: the recorded steps end before t_end",
            ));
        };
        self.last = k + 1 == steps.len();
        if let Some(h) = step.jacobian_h {
            self.h = h;
            self.compute_jacobian(problem);
        }
        self.h = step.h;
        if step.factorized || step.jacobian_h.is_some() {
            if !self.factorize() {
                return Err(FailureKind::SingularMatrix);
            }
            self.stats.lu_decompositions += 1;
        }
        self.nstep += 1;
        self.starting_values();
        for _ in 0..step.newton_iterations {
            self.stage_rhs(problem);
            self.newton_increment();
            self.stats.newton_iterations += 1;
            self.apply_increment();
        }
        if !all_finite(&self.z3) {
            return Err(FailureKind::NonFinite);
        }
        self.record_step(step.newton_iterations as usize);
        self.first = false;
        self.stats.accepted_steps += 1;
        self.advance();
        if self.last {
            self.finished = true;
            return Ok(());
        }
        problem.rhs(self.t, &self.y, &mut self.f0);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f0) {
            return Err(FailureKind::NonFinite);
        }
        Ok(())
    }

    /// The filtered error estimate (radau5.f ESTRAD, IJOB = 1), scaled RMS norm.
    fn error_estimate<P: OdeProblem<D>>(&mut self, problem: &mut P) -> f64 {
        let n = self.y.len();
        let hee1 = DD1 / self.h;
        let hee2 = DD2 / self.h;
        let hee3 = DD3 / self.h;
        // tmp2 = (e1 Z1 + e2 Z2 + e3 Z3)/(gamma0 h), tmp = (gamma/h - J)^-1 (f0 + tmp2).
        for i in 0..n {
            self.tmp2[i] = hee1 * self.z1[i] + hee2 * self.z2[i] + hee3 * self.z3[i];
            self.tmp[i] = self.tmp2[i] + self.f0[i];
        }
        self.newton.solve_real(self.tmp.as_mut_slice());
        let mut err = scaled_rms(&self.tmp, &self.scal).max(ERR_FLOOR);
        if err < 1.0 || !(self.first || self.reject) {
            return err;
        }
        // Second filtering with f evaluated at y + err: bounded for stiff components.
        for i in 0..n {
            self.w3[i] = self.y[i] + self.tmp[i];
        }
        problem.rhs(self.t, &self.w3, &mut self.w1);
        self.stats.rhs_evals += 1;
        for i in 0..n {
            self.tmp[i] = self.w1[i] + self.tmp2[i];
        }
        self.newton.solve_real(self.tmp.as_mut_slice());
        err = scaled_rms(&self.tmp, &self.scal).max(ERR_FLOOR);
        err
    }

    /// Label 78: Newton diverged or a matrix was singular; halve h and retry.
    fn unexpected_rejection(&mut self) {
        self.h *= UNEXPECTED_REJECTION_FACTOR;
        self.reject = true;
        self.last = false;
        self.entry = if self.caljac {
            Entry::Factorize
        } else {
            Entry::Jacobian
        };
    }

    /// Moves to the end of the accepted step and stores the collocation polynomial.
    fn advance(&mut self) {
        self.t_prev = self.t;
        self.h_old = self.h;
        self.t = if self.last {
            self.t_end
        } else {
            // A step shortened to end on a breakpoint ends on it exactly
            // (t + (b - t) may miss b by an ulp), unless h changed since.
            match self.stop_at.take() {
                Some(b) if self.h == b - self.t => b,
                _ => self.t + self.h,
            }
        };
        for i in 0..self.y.len() {
            self.y[i] += self.z3[i];
            let z1 = self.z1[i];
            let z2 = self.z2[i];
            self.cont1[i] = (z2 - self.z3[i]) / C2M1;
            let ak = (z1 - z2) / C1MC2;
            let acont3 = (ak - z1 / C1) / C2;
            self.cont2[i] = (ak - self.cont1[i]) / C1M1;
            self.cont3[i] = self.cont2[i] - acont3;
        }
        self.update_scale();
    }

    /// One attempt at a step of size h from the current point (label 30 on).
    fn attempt<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<Attempt, FailureKind> {
        if self.nstep >= self.max_steps {
            return Err(FailureKind::TooManySteps {
                max_steps: self.max_steps,
            });
        }
        if MIN_STEP_FACTOR * self.h.abs() <= self.t.abs() * self.config.uround || self.h == 0.0 {
            return Err(if self.nonfinite > 0 {
                FailureKind::NonFinite
            } else {
                FailureKind::StepSizeTooSmall { h: self.h }
            });
        }
        self.nstep += 1;
        self.starting_values();
        let newt = match self.newton(problem) {
            NewtonOutcome::Converged(newt) => newt,
            NewtonOutcome::Cut(hhfac) => {
                self.h *= hhfac;
                self.reject = true;
                self.last = false;
                self.entry = if self.caljac {
                    Entry::Factorize
                } else {
                    Entry::Jacobian
                };
                return Ok(Attempt::Retry);
            }
            NewtonOutcome::Diverged => {
                if self.config.fixed_step.is_some() {
                    return Err(FailureKind::NewtonFailure);
                }
                self.unexpected_rejection();
                return Ok(Attempt::Retry);
            }
            NewtonOutcome::NonFinite => {
                self.nonfinite += 1;
                if self.nonfinite >= MAX_NONFINITE || self.config.fixed_step.is_some() {
                    return Err(FailureKind::NonFinite);
                }
                self.unexpected_rejection();
                return Ok(Attempt::Retry);
            }
        };
        if self.config.fixed_step.is_some() {
            self.record_step(newt);
            return self.accept_fixed(problem);
        }
        let err = self.error_estimate(problem);
        if !err.is_finite() {
            self.nonfinite += 1;
            if self.nonfinite >= MAX_NONFINITE {
                return Err(FailureKind::NonFinite);
            }
            self.unexpected_rejection();
            return Ok(Attempt::Retry);
        }
        self.nonfinite = 0;

        // Step-size proposal: safety factor shrinks with the Newton iterations used.
        let nit = self.config.max_newton_iterations as f64;
        let cfac = self.config.safety * (1.0 + 2.0 * nit);
        let fac = self.config.safety.min(cfac / (newt as f64 + 2.0 * nit));
        let (facl, facr) = (
            1.0 / self.config.min_step_ratio,
            1.0 / self.config.max_step_ratio,
        );
        let mut quot = facr.max(facl.min(err.sqrt().sqrt() / fac));
        let mut hnew = self.h / quot;

        if err >= 1.0 {
            // Rejected by the error test.
            self.reject = true;
            self.last = false;
            if self.first {
                self.h *= FIRST_STEP_REJECTION_FACTOR;
            } else {
                self.h = hnew;
            }
            if self.stats.accepted_steps >= 1 {
                self.nrejct += 1;
            }
            self.entry = if self.caljac {
                Entry::Factorize
            } else {
                Entry::Jacobian
            };
            return Ok(Attempt::Retry);
        }

        // Accepted.
        self.first = false;
        self.stats.accepted_steps += 1;
        if self.config.predictive {
            // Gustafsson's predictive controller (8.25).
            if self.stats.accepted_steps > 1 {
                let facgus = (self.h_acc / self.h) * (err * err / self.err_acc).sqrt().sqrt()
                    / self.config.safety;
                let facgus = facr.max(facl.min(facgus));
                quot = quot.max(facgus);
                hnew = self.h / quot;
            }
            self.h_acc = self.h;
            self.err_acc = ERRACC_FLOOR.max(err);
        }
        self.record_step(newt);
        self.advance();
        self.caljac = false;
        if self.last {
            self.finished = true;
            return Ok(Attempt::Accepted);
        }
        problem.rhs(self.t, &self.y, &mut self.f0);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f0) || !all_finite(&self.y) {
            return Err(FailureKind::NonFinite);
        }
        hnew = self.posneg * hnew.abs().min(self.h_max);
        if self.reject {
            hnew = self.posneg * hnew.abs().min(self.h.abs());
        }
        self.reject = false;
        let reuse = self.theta <= self.config.jacobian_reuse_theta;
        // The step to take: to the end, the kept one (with its LU), or
        // hnew; then shortened if it would cross a breakpoint.
        let (mut h, mut last) = (hnew, false);
        let mut keep = false;
        if (self.t + hnew / self.config.keep_step_low - self.t_end) * self.posneg >= 0.0 {
            (h, last) = (self.t_end - self.t, true);
        } else {
            let qt = hnew / self.h;
            if reuse && qt >= self.config.keep_step_low && qt <= self.config.keep_step_high {
                (h, keep) = (self.h, true);
            }
        }
        let (clipped, lands) = self.clip_to_breakpoint(h);
        if clipped != h {
            (h, last, keep) = (clipped, false, false);
        }
        self.stop_at = lands;
        self.last = last;
        if keep {
            self.entry = Entry::Solve;
            return Ok(Attempt::Accepted);
        }
        self.h = h;
        self.entry = if reuse {
            Entry::Factorize
        } else {
            Entry::Jacobian
        };
        Ok(Attempt::Accepted)
    }

    /// A step of `h` from `t` that crosses no breakpoint
    /// ([`RadauConfig::breakpoints`]), and the breakpoint it ends on if it
    /// was shortened to one. A breakpoint within two steps is approached
    /// in two equal ones, so no step of a sliver is left before it (its
    /// error estimate would mislead the predictive controller). None in
    /// fixed-step mode.
    fn clip_to_breakpoint(&self, h: f64) -> (f64, Option<f64>) {
        if self.config.fixed_step.is_some() {
            return (h, None);
        }
        let next = next_breakpoint(&self.config.breakpoints, self.t, self.t_end, self.posneg);
        match next {
            Some(b) if (b - self.t).abs() <= h.abs() => (b - self.t, Some(b)),
            Some(b) if (b - self.t).abs() < 2.0 * h.abs() => (0.5 * (b - self.t), None),
            _ => (h, None),
        }
    }

    /// Fixed-step mode: accept the converged collocation solution, fresh J next step.
    fn accept_fixed<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<Attempt, FailureKind> {
        self.first = false;
        self.stats.accepted_steps += 1;
        self.advance();
        if self.last {
            self.finished = true;
            return Ok(Attempt::Accepted);
        }
        problem.rhs(self.t, &self.y, &mut self.f0);
        self.stats.rhs_evals += 1;
        if !all_finite(&self.f0) {
            return Err(FailureKind::NonFinite);
        }
        let hf = self.config.fixed_step.unwrap_or(self.h.abs()) * self.posneg;
        if (self.t + hf * LAST_STEP_MARGIN - self.t_end) * self.posneg >= 0.0 {
            self.h = self.t_end - self.t;
            self.last = true;
        } else {
            self.h = hf;
        }
        self.entry = Entry::Jacobian;
        Ok(Attempt::Accepted)
    }
}

/// How the Newton iteration ended.
enum NewtonOutcome {
    /// Converged after this many iterations.
    Converged(usize),
    /// Convergence predicted too slow: retry with h multiplied by this factor.
    Cut(f64),
    /// Diverged (theta >= 0.99) or the iteration budget ran out.
    Diverged,
    /// An iterate or stage derivative was NaN or infinite.
    NonFinite,
}

impl<D: Dim> Stepper<D> for Radau5<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    fn step<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<(), FailureKind> {
        if self.finished {
            return Err(FailureKind::InvalidInput(
                "step called after reaching t_end",
            ));
        }
        if let Some(steps) = self.config.replay.clone() {
            return self.replay_step(problem, &steps);
        }
        loop {
            if self.entry == Entry::Jacobian {
                self.compute_jacobian(problem);
                self.entry = Entry::Factorize;
            }
            if self.entry == Entry::Factorize {
                if !self.factorize() {
                    self.nsing += 1;
                    if self.nsing >= MAX_SINGULAR {
                        return Err(FailureKind::SingularMatrix);
                    }
                    self.unexpected_rejection();
                    continue;
                }
                self.stats.lu_decompositions += 1;
                self.entry = Entry::Solve;
            }
            let outcome = self.attempt(problem);
            self.stats.rejected_steps = self.nstep - self.stats.accepted_steps;
            match outcome? {
                Attempt::Accepted => return Ok(()),
                Attempt::Retry => {}
            }
        }
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn y(&self) -> &OVector<f64, D> {
        &self.y
    }

    /// The collocation polynomial of the last step (radau5.f CONTR5).
    fn dense_into(&self, t: f64, out: &mut OVector<f64, D>) {
        let s = (t - self.t) / self.h_old;
        for i in 0..self.y.len() {
            out[i] = self.y[i]
                + s * (self.cont1[i] + (s - C2M1) * (self.cont2[i] + (s - C1M1) * self.cont3[i]));
        }
    }

    fn dense_segment(&self) -> DenseSegment<D> {
        // y(s) = y + s c1 + s (s - a) c2 + s (s - a)(s - b) c3 with a = c2 - 1, b = c1 - 1,
        // expanded to powers of s.
        let (a, b) = (C2M1, C1M1);
        let k1 = &self.cont1 - &self.cont2 * a + &self.cont3 * (a * b);
        let k2 = &self.cont2 - &self.cont3 * (a + b);
        DenseSegment {
            t_start: self.t_prev,
            t_end: self.t,
            coeffs: vec![self.y.clone(), k1, k2, self.cont3.clone()],
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn t_end(&self) -> Option<f64> {
        Some(self.t_end)
    }
}

fn all_finite<D: Dim>(v: &OVector<f64, D>) -> bool
where
    DefaultAllocator: Allocator<D>,
{
    v.iter().all(|x| x.is_finite())
}

/// Whether f_i = y_(m1+i) for i < m1, to [`SECOND_ORDER_CHECK_TOL`] relative.
fn is_second_order(y: &[f64], f: &[f64], m1: usize) -> bool {
    f[..m1]
        .iter()
        .zip(&y[m1..2 * m1])
        .all(|(fi, vi)| (fi - vi).abs() <= SECOND_ORDER_CHECK_TOL * fi.abs().max(vi.abs()))
}

/// sqrt(mean((x_i * inv_scale_i)^2)).
fn scaled_rms<D: Dim>(x: &OVector<f64, D>, inv_scale: &OVector<f64, D>) -> f64
where
    DefaultAllocator: Allocator<D>,
{
    let n = x.len();
    let mut s = 0.0;
    for i in 0..n {
        let r = x[i] * inv_scale[i];
        s += r * r;
    }
    (s / n as f64).sqrt()
}

// ---------------------------------------------------------------------------
// The Newton matrices and their solves, with or without the second-order
// structure of RadauConfig::m1 (radau5.f DECOMR, DECOMC and SLVRAD, IWORK(9) = M1
// with M2 = M1, and the description of IWORK(9) in radau5.f's header).
//
// With y = (x1, x2, x3), x1' = x2 (m1 components each) and the nm = n - m1 lower
// rows of J split as [A, B], A = d f_low / d x1 (nm x m1), B = d f_low / d (x2, x3)
// (nm x nm), the system (lambda I - J) [d1; d2] = [r1; r2] reads
//     lambda d1 - d2[..m1] = r1,
//     -A d1 + (lambda I - B) d2 = r2.
// Eliminating d1 = (r1 + d2[..m1]) / lambda leaves the nm x nm Schur complement
//     (lambda I - B - [A / lambda, 0]) d2 = r2 + A r1 / lambda,
// for lambda = gamma/h (real, E1) and lambda = (alpha + i beta)/h (complex, E2).
// Matrices are column-major; the reduced ones use the leading nm * nm entries.
// ---------------------------------------------------------------------------

/// The lower rows of column j of the column-major n x n Jacobian: d f_(m1..n) / d y_j.
#[inline(always)]
fn lower_column(jac: &[f64], n: usize, m1: usize, j: usize) -> &[f64] {
    &jac[j * n + m1..(j + 1) * n]
}

/// 1 / (re + i im) as (re, im).
#[inline(always)]
fn complex_inverse(re: f64, im: f64) -> (f64, f64) {
    let den = re * re + im * im;
    (re / den, -im / den)
}

/// E1 = gamma/h I - B - [A h/gamma, 0] (nm x nm, leading entries of `e1`), `fac1` = gamma/h.
#[inline(always)]
fn fill_second_order_real(n: usize, m1: usize, jac: &[f64], fac1: f64, e1: &mut [f64]) {
    let nm = n - m1;
    for (j, col) in e1[..nm * nm].chunks_exact_mut(nm).enumerate() {
        for (e, b) in col.iter_mut().zip(lower_column(jac, n, m1, m1 + j)) {
            *e = -b;
        }
        col[j] += fac1;
        if j < m1 {
            for (e, a) in col.iter_mut().zip(lower_column(jac, n, m1, j)) {
                *e -= a / fac1;
            }
        }
    }
}

/// E2 = lambda I - B - [A / lambda, 0] with `lambda` = (alpha + i beta)/h, as real and
/// imaginary parts (nm x nm, leading entries of `e2r` and `e2i`).
#[inline(always)]
fn fill_second_order_complex(
    n: usize,
    m1: usize,
    jac: &[f64],
    lambda: (f64, f64),
    e2r: &mut [f64],
    e2i: &mut [f64],
) {
    let nm = n - m1;
    let (inv_r, inv_i) = complex_inverse(lambda.0, lambda.1);
    let cols_r = e2r[..nm * nm].chunks_exact_mut(nm);
    let cols_i = e2i[..nm * nm].chunks_exact_mut(nm);
    for (j, (cr, ci)) in cols_r.zip(cols_i).enumerate() {
        for ((er, ei), b) in cr
            .iter_mut()
            .zip(ci.iter_mut())
            .zip(lower_column(jac, n, m1, m1 + j))
        {
            *er = -b;
            *ei = 0.0;
        }
        cr[j] += lambda.0;
        ci[j] += lambda.1;
        if j < m1 {
            for ((er, ei), a) in cr
                .iter_mut()
                .zip(ci.iter_mut())
                .zip(lower_column(jac, n, m1, j))
            {
                *er -= a * inv_r;
                *ei -= a * inv_i;
            }
        }
    }
}

/// The Jacobian and the factorised E1 = gamma/h - J and E2 = (alpha + i beta)/h - J
/// (from [`lu_real`] and [`lu_complex`]), or their Schur complements when `m1` > 0.
struct NewtonMatrices<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// [`RadauConfig::m1`].
    m1: usize,
    jac: OMatrix<f64, D, D>,
    /// LU of E1.
    e1: OMatrix<f64, D, D>,
    /// LU of E2, real and imaginary parts.
    e2r: OMatrix<f64, D, D>,
    e2i: OMatrix<f64, D, D>,
    ip1: OVector<usize, D>,
    ip2: OVector<usize, D>,
    /// gamma/h, alpha/h and beta/h of the last factorisation.
    fac1: f64,
    alphn: f64,
    betan: f64,
}

impl<D: Dim> NewtonMatrices<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Forms and factorises E1 and E2 for step h (radau5.f DECOMR, DECOMC).
    /// Returns false if either is singular.
    fn factorize(&mut self, h: f64) -> bool {
        let n = self.jac.nrows();
        let m1 = self.m1;
        self.fac1 = GAMMA / h;
        self.alphn = ALPHA / h;
        self.betan = BETA / h;
        let jac = self.jac.as_slice();
        let e1 = self.e1.as_mut_slice();
        let e2r = self.e2r.as_mut_slice();
        let e2i = self.e2i.as_mut_slice();
        if 2 * m1 == n && m1 > 0 {
            // Spelled with n / 2, see `solve_real`.
            return self.factorize_reduced(n, n / 2);
        } else if m1 > 0 {
            return self.factorize_reduced(n, m1);
        }
        for k in 0..n * n {
            e1[k] = -jac[k];
            e2r[k] = -jac[k];
            e2i[k] = 0.0;
        }
        for i in 0..n {
            e1[i * n + i] += self.fac1;
            e2r[i * n + i] += self.alphn;
            e2i[i * n + i] = self.betan;
        }
        lu_real(n, e1, self.ip1.as_mut_slice()) && lu_complex(n, e2r, e2i, self.ip2.as_mut_slice())
    }

    /// [`Self::factorize`]'s Schur complements for `m1` > 0, fac1, alphn and betan set.
    #[inline(always)]
    fn factorize_reduced(&mut self, n: usize, m1: usize) -> bool {
        let jac = self.jac.as_slice();
        let (e1, ip1) = (self.e1.as_mut_slice(), self.ip1.as_mut_slice());
        let (e2r, e2i) = (self.e2r.as_mut_slice(), self.e2i.as_mut_slice());
        fill_second_order_real(n, m1, jac, self.fac1, e1);
        fill_second_order_complex(n, m1, jac, (self.alphn, self.betan), e2r, e2i);
        lu_real(n - m1, e1, ip1) && lu_complex(n - m1, e2r, e2i, self.ip2.as_mut_slice())
    }

    /// b <- E1^-1 b (radau5.f SLVRAD's real part, and ESTRAD's solve).
    #[inline(always)]
    fn solve_real(&self, b: &mut [f64]) {
        let (n, m1) = (self.jac.nrows(), self.m1);
        let (e1, ip1) = (self.e1.as_slice(), self.ip1.as_slice());
        if m1 == 0 {
            lu_solve_real(n, e1, ip1, b);
            return;
        }
        // With 2 m1 = n, m1 spelled n / 2: for a fixed-size dimension the compiler
        // then knows both sizes in this branch and unrolls the reduced kernels as it
        // does the full ones (with a run-time m1 they stay generic loops, ~2x the
        // instructions on the jumper's 8 states).
        if 2 * m1 == n {
            self.solve_real_reduced(n, n / 2, b);
        } else {
            self.solve_real_reduced(n, m1, b);
        }
    }

    /// [`Self::solve_real`] with the Schur complement of `m1` > 0.
    #[inline(always)]
    fn solve_real_reduced(&self, n: usize, m1: usize, b: &mut [f64]) {
        let (e1, ip1) = (self.e1.as_slice(), self.ip1.as_slice());
        let jac = self.jac.as_slice();
        let (b1, b2) = b[..n].split_at_mut(m1);
        // r2 + A r1 / lambda.
        for (j, &r) in b1.iter().enumerate() {
            let s = r / self.fac1;
            for (bi, a) in b2.iter_mut().zip(lower_column(jac, n, m1, j)) {
                *bi += a * s;
            }
        }
        lu_solve_real(n - m1, e1, ip1, b2);
        // d1 = (r1 + d2[..m1]) / lambda.
        for (x, d) in b1.iter_mut().zip(b2.iter()) {
            *x = (*x + d) / self.fac1;
        }
    }

    /// b <- E2^-1 b with b = br + i bi (radau5.f SLVRAD's complex part).
    #[inline(always)]
    fn solve_complex(&self, br: &mut [f64], bi: &mut [f64]) {
        let (n, m1) = (self.jac.nrows(), self.m1);
        let (e2r, e2i, ip2) = (
            self.e2r.as_slice(),
            self.e2i.as_slice(),
            self.ip2.as_slice(),
        );
        if m1 == 0 {
            lu_solve_complex(n, e2r, e2i, ip2, br, bi);
            return;
        }
        // m1 spelled n / 2 as in `solve_real`.
        if 2 * m1 == n {
            self.solve_complex_reduced(n, n / 2, br, bi);
        } else {
            self.solve_complex_reduced(n, m1, br, bi);
        }
    }

    /// [`Self::solve_complex`] with the Schur complement of `m1` > 0.
    #[inline(always)]
    fn solve_complex_reduced(&self, n: usize, m1: usize, br: &mut [f64], bi: &mut [f64]) {
        let (e2r, e2i, ip2) = (
            self.e2r.as_slice(),
            self.e2i.as_slice(),
            self.ip2.as_slice(),
        );
        let jac = self.jac.as_slice();
        let (inv_r, inv_i) = complex_inverse(self.alphn, self.betan);
        let (br1, br2) = br[..n].split_at_mut(m1);
        let (bi1, bi2) = bi[..n].split_at_mut(m1);
        // r2 + A r1 / lambda.
        for j in 0..m1 {
            let (sr, si) = (
                br1[j] * inv_r - bi1[j] * inv_i,
                br1[j] * inv_i + bi1[j] * inv_r,
            );
            let a = lower_column(jac, n, m1, j);
            for ((xr, xi), a) in br2.iter_mut().zip(bi2.iter_mut()).zip(a) {
                *xr += a * sr;
                *xi += a * si;
            }
        }
        lu_solve_complex(n - m1, e2r, e2i, ip2, br2, bi2);
        // d1 = (r1 + d2[..m1]) / lambda.
        for j in 0..m1 {
            let (xr, xi) = (br1[j] + br2[j], bi1[j] + bi2[j]);
            br1[j] = xr * inv_r - xi * inv_i;
            bi1[j] = xr * inv_i + xi * inv_r;
        }
    }
}

// ---------------------------------------------------------------------------
// Dense LU with partial pivoting, in place on column-major n x n slices
// (the algorithm of Hairer's decsol.f DEC/SOL and DECC/SOLC; written so that
// fixed-size systems allocate nothing).
// ---------------------------------------------------------------------------

/// Unchecked element read for the LU kernels below. Bounds checks in their inner
/// loops cost a quarter of the instructions of a Radau5 step on an 8 x 8 system and
/// block vectorisation.
///
/// # Safety
/// `i < s.len()`. Every kernel first cuts its slices to n * n (matrices) and n
/// (vectors), panicking if they are shorter, and indexes them only with
/// `k * n + i` for `k, i < n` or `i < n` from its loop bounds; pivot indices are
/// used only through the checked `swap`.
#[inline(always)]
unsafe fn u<T: Copy>(s: &[T], i: usize) -> T {
    debug_assert!(i < s.len());
    // SAFETY: guaranteed by the caller.
    unsafe { *s.get_unchecked(i) }
}

/// Unchecked element access for writing; the contract of [`u`].
///
/// # Safety
/// `i < s.len()`.
#[inline(always)]
unsafe fn um<T>(s: &mut [T], i: usize) -> &mut T {
    debug_assert!(i < s.len());
    // SAFETY: guaranteed by the caller.
    unsafe { s.get_unchecked_mut(i) }
}

/// Factorises `a` in place (multipliers stored negated below the diagonal,
/// reciprocal pivots on it). Returns false if a zero pivot is met.
#[inline(always)]
fn lu_real(n: usize, a: &mut [f64], ip: &mut [usize]) -> bool {
    let a = &mut a[..n * n];
    let ip = &mut ip[..n];
    // SAFETY: indices as documented at `u`.
    unsafe {
        for k in 0..n {
            let col = k * n;
            let mut m = k;
            let mut big = u(a, col + k).abs();
            for i in k + 1..n {
                let v = u(a, col + i).abs();
                if v > big {
                    big = v;
                    m = i;
                }
            }
            *um(ip, k) = m;
            let t = u(a, col + m);
            // (A NaN in J passes through to the Newton iterates, where it is caught.)
            if t == 0.0 {
                return false;
            }
            let inv = 1.0 / t;
            *um(a, col + m) = u(a, col + k);
            // The diagonal keeps 1/pivot so that solves multiply instead of divide.
            *um(a, col + k) = inv;
            for i in k + 1..n {
                *um(a, col + i) *= -inv;
            }
            for j in k + 1..n {
                let cj = j * n;
                a.swap(cj + m, cj + k);
                let t = u(a, cj + k);
                if t != 0.0 {
                    for i in k + 1..n {
                        *um(a, cj + i) += u(a, col + i) * t;
                    }
                }
            }
        }
        true
    }
}

/// Solves A x = b with the factors of [`lu_real`], b overwritten by x.
#[inline(always)]
fn lu_solve_real(n: usize, a: &[f64], ip: &[usize], b: &mut [f64]) {
    let (a, ip, b) = (&a[..n * n], &ip[..n], &mut b[..n]);
    // SAFETY: indices as documented at `u`.
    unsafe {
        for k in 0..n {
            b.swap(u(ip, k), k);
            let t = u(b, k);
            let col = k * n;
            for i in k + 1..n {
                *um(b, i) += u(a, col + i) * t;
            }
        }
        for k in (0..n).rev() {
            let col = k * n;
            *um(b, k) *= u(a, col + k);
            let t = -u(b, k);
            for i in 0..k {
                *um(b, i) += u(a, col + i) * t;
            }
        }
    }
}

/// Complex version of [`lu_real`] on separate real and imaginary parts.
#[inline(always)]
fn lu_complex(n: usize, ar: &mut [f64], ai: &mut [f64], ip: &mut [usize]) -> bool {
    let (ar, ai, ip) = (&mut ar[..n * n], &mut ai[..n * n], &mut ip[..n]);
    // SAFETY: indices as documented at `u`.
    unsafe {
        for k in 0..n {
            let col = k * n;
            let mut m = k;
            let mut big = u(ar, col + k).abs() + u(ai, col + k).abs();
            for i in k + 1..n {
                let v = u(ar, col + i).abs() + u(ai, col + i).abs();
                if v > big {
                    big = v;
                    m = i;
                }
            }
            *um(ip, k) = m;
            let (tr, ti) = (u(ar, col + m), u(ai, col + m));
            if tr == 0.0 && ti == 0.0 {
                return false;
            }
            // 1/t, kept on the diagonal so that solves multiply instead of divide.
            let den = tr * tr + ti * ti;
            let (vr, vi) = (tr / den, -ti / den);
            *um(ar, col + m) = u(ar, col + k);
            *um(ai, col + m) = u(ai, col + k);
            *um(ar, col + k) = vr;
            *um(ai, col + k) = vi;
            // Multipliers -a_ik / t.
            for i in k + 1..n {
                let (xr, xi) = (u(ar, col + i), u(ai, col + i));
                *um(ar, col + i) = -(xr * vr - xi * vi);
                *um(ai, col + i) = -(xr * vi + xi * vr);
            }
            for j in k + 1..n {
                let cj = j * n;
                ar.swap(cj + m, cj + k);
                ai.swap(cj + m, cj + k);
                let (tr, ti) = (u(ar, cj + k), u(ai, cj + k));
                if tr != 0.0 || ti != 0.0 {
                    for i in k + 1..n {
                        let (mr, mi) = (u(ar, col + i), u(ai, col + i));
                        *um(ar, cj + i) += mr * tr - mi * ti;
                        *um(ai, cj + i) += mr * ti + mi * tr;
                    }
                }
            }
        }
        true
    }
}

/// Solves A x = b with the factors of [`lu_complex`]; b = br + i bi overwritten by x.
#[inline(always)]
fn lu_solve_complex(
    n: usize,
    ar: &[f64],
    ai: &[f64],
    ip: &[usize],
    br: &mut [f64],
    bi: &mut [f64],
) {
    let (ar, ai, ip) = (&ar[..n * n], &ai[..n * n], &ip[..n]);
    let (br, bi) = (&mut br[..n], &mut bi[..n]);
    // SAFETY: indices as documented at `u`.
    unsafe {
        for k in 0..n {
            let m = u(ip, k);
            br.swap(m, k);
            bi.swap(m, k);
            let (tr, ti) = (u(br, k), u(bi, k));
            let col = k * n;
            for i in k + 1..n {
                let (mr, mi) = (u(ar, col + i), u(ai, col + i));
                *um(br, i) += mr * tr - mi * ti;
                *um(bi, i) += mr * ti + mi * tr;
            }
        }
        for k in (0..n).rev() {
            let col = k * n;
            let (dr, di) = (u(ar, col + k), u(ai, col + k));
            let (xr, xi) = (u(br, k), u(bi, k));
            let (qr, qi) = (xr * dr - xi * di, xr * di + xi * dr);
            *um(br, k) = qr;
            *um(bi, k) = qi;
            for i in 0..k {
                let (mr, mi) = (u(ar, col + i), u(ai, col + i));
                *um(br, i) -= mr * qr - mi * qi;
                *um(bi, i) -= mr * qi + mi * qr;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_a_pivoting_system() {
        // A = [[0, 2, 1], [1, 1, 0], [3, 0, 1]] (column-major below), x = [1, 2, 3].
        let a0 = [0.0, 1.0, 3.0, 2.0, 1.0, 0.0, 1.0, 0.0, 1.0];
        let x = [1.0, 2.0, 3.0];
        let mut b = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i] += a0[j * 3 + i] * x[j];
            }
        }
        let mut a = a0;
        let mut ip = [0; 3];
        assert!(lu_real(3, &mut a, &mut ip));
        lu_solve_real(3, &a, &ip, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        // The complex solver with (A + 2i I) and x = [1+i, 2, -i].
        let mut ar = a0;
        let mut ai = [0.0; 9];
        for i in 0..3 {
            ai[i * 3 + i] = 2.0;
        }
        let (xr, xi) = ([1.0, 2.0, 0.0], [1.0, 0.0, -1.0]);
        let (mut br, mut bi) = ([0.0; 3], [0.0; 3]);
        for i in 0..3 {
            for j in 0..3 {
                let (mr, mi) = (ar[j * 3 + i], ai[j * 3 + i]);
                br[i] += mr * xr[j] - mi * xi[j];
                bi[i] += mr * xi[j] + mi * xr[j];
            }
        }
        assert!(lu_complex(3, &mut ar, &mut ai, &mut ip));
        lu_solve_complex(3, &ar, &ai, &ip, &mut br, &mut bi);
        for i in 0..3 {
            assert!((br[i] - xr[i]).abs() < 1e-14 && (bi[i] - xi[i]).abs() < 1e-14);
        }
    }
}
