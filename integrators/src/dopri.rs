//! Dormand-Prince 5(4), explicit, with FSAL and Hairer's 4th-order dense output.
//!
//! References: J. R. Dormand and P. J. Prince, "A family of embedded Runge-Kutta
//! formulae", J. Comp. Appl. Math. 6 (1980) 19-26; E. Hairer, S. P. Norsett and
//! G. Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., section II.4
//! (step control), II.5 (Table 5.2, the coefficients) and II.6 (dense output,
//! the continuous extension of DOPRI5); the logic of the Fortran code dopri5.f.
//!
//! Step control is the PI controller of dopri5.f ("Lund stabilisation"):
//! fac = err^(1/5 - 0.75 beta) / err_old^beta with beta = 0.04, safety 0.9,
//! the ratio hnew/h clamped to [1/5, 10], and no increase right after a rejection.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OVector, U1};

use crate::common::initial_step;
use crate::error::FailureKind;
use crate::options::Options;
use crate::problem::OdeProblem;
use crate::solution::DenseSegment;
use crate::stats::Stats;
use crate::stepper::Stepper;

// Butcher tableau (Hairer, Norsett & Wanner I, Table 5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
/// The 5th-order weights b (= the last row of A: first same as last).
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
/// Error weights b - b_hat (5th minus 4th order).
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
/// Dense output coefficients (Hairer, Norsett & Wanner I, II.6, and dopri5.f D1..D7).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Order of the propagated solution, for the initial-step heuristic.
const ORDER: usize = 5;
/// Minimum error memory of the PI controller (dopri5.f: FACOLD = MAX(ERR, 1e-4)).
const FACOLD_FLOOR: f64 = 1e-4;
/// Margin for stretching a step to the end of the span (dopri5.f: X + 1.01 H).
const LAST_STEP_MARGIN: f64 = 1.01;
/// Non-finite stages tolerated in a row (each halves h) before `NonFinite`.
const MAX_NONFINITE: usize = 10;

/// Tuning constants of DoPri5, defaulted to dopri5.f's.
#[derive(Debug, Clone, PartialEq)]
pub struct DoPriConfig {
    /// Unit roundoff (dopri5.f WORK(1), 2.3e-16).
    pub uround: f64,
    /// Safety factor (WORK(2) = 0.9).
    pub safety: f64,
    /// Bounds of the step ratio, min_step_ratio <= hnew/h <= max_step_ratio
    /// (dopri5.f WORK(3) = 0.2 and WORK(4) = 10).
    pub min_step_ratio: f64,
    pub max_step_ratio: f64,
    /// PI stabilisation exponent beta (WORK(5) = 0.04).
    pub beta: f64,
    /// Fixed-step mode: every step has this size (the last clipped to t_end), no error control.
    pub fixed_step: Option<f64>,
}

impl Default for DoPriConfig {
    fn default() -> Self {
        DoPriConfig {
            uround: 2.3e-16,
            safety: 0.9,
            min_step_ratio: 0.2,
            max_step_ratio: 10.0,
            beta: 0.04,
            fixed_step: None,
        }
    }
}

/// Dormand-Prince 5(4) stepper.
pub struct DoPri5<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    config: DoPriConfig,
    n: usize,
    t: f64,
    t_prev: f64,
    t_end: f64,
    posneg: f64,
    h: f64,
    h_max: f64,
    facold: f64,
    reject: bool,
    finished: bool,
    nonfinite: usize,
    rtol: f64,
    atol: OVector<f64, D>,
    y: OVector<f64, D>,
    y1: OVector<f64, D>,
    ytmp: OVector<f64, D>,
    k1: OVector<f64, D>,
    k2: OVector<f64, D>,
    k3: OVector<f64, D>,
    k4: OVector<f64, D>,
    k5: OVector<f64, D>,
    k6: OVector<f64, D>,
    k7: OVector<f64, D>,
    /// Dense output of the last step: y(theta) = r1 + theta (r2 + (1-theta) (r3 + theta (r4 + (1-theta) r5))).
    r1: OVector<f64, D>,
    r2: OVector<f64, D>,
    r3: OVector<f64, D>,
    r4: OVector<f64, D>,
    r5: OVector<f64, D>,
    h_last: f64,
    stats: Stats,
    max_steps: usize,
}

impl<D: Dim> DoPri5<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// A DoPri5 stepper with dopri5.f's default tuning.
    pub fn new<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
    ) -> Result<Self, FailureKind> {
        Self::with_config(problem, t0, y0, t_end, options, DoPriConfig::default())
    }

    /// A DoPri5 stepper with explicit tuning constants.
    pub fn with_config<P: OdeProblem<D>>(
        problem: &mut P,
        t0: f64,
        y0: OVector<f64, D>,
        t_end: f64,
        options: &Options,
        config: DoPriConfig,
    ) -> Result<Self, FailureKind> {
        crate::ivp::check_inputs(problem.dim(), t0, &y0, t_end, options)?;
        let consistent = config.safety > 1e-4
            && config.safety < 1.0
            && config.min_step_ratio > 0.0
            && config.min_step_ratio <= 1.0
            && config.max_step_ratio >= 1.0
            && (0.0..=0.2).contains(&config.beta);
        if !consistent {
            return Err(FailureKind::InvalidInput("inconsistent DoPriConfig"));
        }
        if let Some(hf) = config.fixed_step
            && !(hf.is_finite() && hf > 0.0)
        {
            return Err(FailureKind::InvalidInput("fixed step must be positive"));
        }
        let dim = problem.dim();
        let n = y0.len();
        let zeros = || OVector::<f64, D>::zeros_generic(dim, U1);
        let mut atol = zeros();
        for i in 0..n {
            atol[i] = options.atol.get(i);
        }
        let posneg = (t_end - t0).signum();
        let span = (t_end - t0).abs();
        let h_max = options.h_max.map_or(span, |m| m.abs().min(span));
        let mut stats = Stats::default();
        let mut k1 = zeros();
        problem.rhs(t0, &y0, &mut k1);
        stats.rhs_evals += 1;
        if k1.iter().any(|v| !v.is_finite()) {
            return Err(FailureKind::NonFinite);
        }
        let h = match (config.fixed_step, options.h0) {
            (Some(hf), _) => hf,
            (None, Some(h0)) => h0.abs(),
            (None, None) => {
                stats.rhs_evals += 1;
                initial_step(
                    problem,
                    t0,
                    &y0,
                    &k1,
                    posneg,
                    ORDER,
                    options.rtol,
                    &options.atol,
                    span,
                )
            }
        };
        let h = h.min(h_max) * posneg;
        Ok(DoPri5 {
            n,
            t: t0,
            t_prev: t0,
            t_end,
            posneg,
            h,
            h_max,
            facold: FACOLD_FLOOR,
            reject: false,
            finished: false,
            nonfinite: 0,
            rtol: options.rtol,
            atol,
            y1: zeros(),
            ytmp: zeros(),
            k1,
            k2: zeros(),
            k3: zeros(),
            k4: zeros(),
            k5: zeros(),
            k6: zeros(),
            k7: zeros(),
            r1: y0.clone(),
            r2: zeros(),
            r3: zeros(),
            r4: zeros(),
            r5: zeros(),
            y: y0,
            h_last: h,
            stats,
            max_steps: options.max_steps,
            config,
        })
    }

    /// The step size the next attempt will use.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// The six further stages, y1 (5th order) and k7 = f(t + h, y1); k1 is f(t, y) (FSAL).
    fn stages<P: OdeProblem<D>>(&mut self, problem: &mut P) {
        let (t, h) = (self.t, self.h);
        for i in 0..self.n {
            self.ytmp[i] = self.y[i] + h * A21 * self.k1[i];
        }
        problem.rhs(t + C2 * h, &self.ytmp, &mut self.k2);
        for i in 0..self.n {
            self.ytmp[i] = self.y[i] + h * (A31 * self.k1[i] + A32 * self.k2[i]);
        }
        problem.rhs(t + C3 * h, &self.ytmp, &mut self.k3);
        for i in 0..self.n {
            self.ytmp[i] = self.y[i] + h * (A41 * self.k1[i] + A42 * self.k2[i] + A43 * self.k3[i]);
        }
        problem.rhs(t + C4 * h, &self.ytmp, &mut self.k4);
        for i in 0..self.n {
            self.ytmp[i] = self.y[i]
                + h * (A51 * self.k1[i] + A52 * self.k2[i] + A53 * self.k3[i] + A54 * self.k4[i]);
        }
        problem.rhs(t + C5 * h, &self.ytmp, &mut self.k5);
        for i in 0..self.n {
            self.ytmp[i] = self.y[i]
                + h * (A61 * self.k1[i]
                    + A62 * self.k2[i]
                    + A63 * self.k3[i]
                    + A64 * self.k4[i]
                    + A65 * self.k5[i]);
        }
        problem.rhs(t + h, &self.ytmp, &mut self.k6);
        for i in 0..self.n {
            self.y1[i] = self.y[i]
                + h * (A71 * self.k1[i]
                    + A73 * self.k3[i]
                    + A74 * self.k4[i]
                    + A75 * self.k5[i]
                    + A76 * self.k6[i]);
        }
        problem.rhs(t + h, &self.y1, &mut self.k7);
        self.stats.rhs_evals += 6;
    }

    /// Scaled RMS norm of the embedded error estimate h (b - b_hat) k.
    fn error_norm(&self) -> f64 {
        let h = self.h;
        let mut sum = 0.0;
        for i in 0..self.n {
            let e = h
                * (E1 * self.k1[i]
                    + E3 * self.k3[i]
                    + E4 * self.k4[i]
                    + E5 * self.k5[i]
                    + E6 * self.k6[i]
                    + E7 * self.k7[i]);
            let sk = self.atol[i] + self.rtol * self.y[i].abs().max(self.y1[i].abs());
            let r = e / sk;
            sum += r * r;
        }
        (sum / self.n.max(1) as f64).sqrt()
    }

    /// Stores the continuous extension of the accepted step and moves to its end.
    fn advance(&mut self, last: bool) {
        let h = self.h;
        for i in 0..self.n {
            let ydiff = self.y1[i] - self.y[i];
            let bspl = h * self.k1[i] - ydiff;
            self.r1[i] = self.y[i];
            self.r2[i] = ydiff;
            self.r3[i] = bspl;
            self.r4[i] = ydiff - h * self.k7[i] - bspl;
            self.r5[i] = h
                * (D1 * self.k1[i]
                    + D3 * self.k3[i]
                    + D4 * self.k4[i]
                    + D5 * self.k5[i]
                    + D6 * self.k6[i]
                    + D7 * self.k7[i]);
        }
        self.t_prev = self.t;
        self.t = if last { self.t_end } else { self.t + h };
        self.h_last = h;
        self.y.copy_from(&self.y1);
        self.k1.copy_from(&self.k7);
        self.stats.accepted_steps += 1;
        self.finished = last;
    }
}

impl<D: Dim> Stepper<D> for DoPri5<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    fn step<P: OdeProblem<D>>(&mut self, problem: &mut P) -> Result<(), FailureKind> {
        if self.finished {
            return Err(FailureKind::InvalidInput(
                "step called after reaching t_end",
            ));
        }
        let expo1 = 0.2 - self.config.beta * 0.75;
        let facc1 = 1.0 / self.config.min_step_ratio;
        let facc2 = 1.0 / self.config.max_step_ratio;
        loop {
            if self.stats.steps() >= self.max_steps {
                return Err(FailureKind::TooManySteps {
                    max_steps: self.max_steps,
                });
            }
            if 0.1 * self.h.abs() <= self.t.abs() * self.config.uround || self.h == 0.0 {
                return Err(if self.nonfinite > 0 {
                    FailureKind::NonFinite
                } else {
                    FailureKind::StepSizeTooSmall { h: self.h }
                });
            }
            let margin = if self.config.fixed_step.is_some() {
                1.0001
            } else {
                LAST_STEP_MARGIN
            };
            let mut last = false;
            if (self.t + margin * self.h - self.t_end) * self.posneg >= 0.0 {
                self.h = self.t_end - self.t;
                last = true;
            }
            self.stages(problem);
            let err = self.error_norm();
            if !err.is_finite() || self.k7.iter().any(|v| !v.is_finite()) {
                self.nonfinite += 1;
                self.stats.rejected_steps += 1;
                if self.nonfinite >= MAX_NONFINITE || self.config.fixed_step.is_some() {
                    return Err(FailureKind::NonFinite);
                }
                self.h *= 0.5;
                self.reject = true;
                continue;
            }
            self.nonfinite = 0;
            if let Some(hf) = self.config.fixed_step {
                self.advance(last);
                self.h = hf * self.posneg;
                return Ok(());
            }
            let fac11 = err.powf(expo1);
            // PI controller: the error of the previous step damps the change.
            let fac = fac11 / self.facold.powf(self.config.beta);
            let fac = facc2.max(facc1.min(fac / self.config.safety));
            let mut hnew = self.h / fac;
            if err <= 1.0 {
                self.facold = err.max(FACOLD_FLOOR);
                if hnew.abs() > self.h_max {
                    hnew = self.posneg * self.h_max;
                }
                if self.reject {
                    hnew = self.posneg * hnew.abs().min(self.h.abs());
                }
                self.reject = false;
                self.advance(last);
                self.h = hnew;
                return Ok(());
            }
            hnew = self.h / facc1.min(fac11 / self.config.safety);
            self.reject = true;
            self.stats.rejected_steps += 1;
            self.h = hnew;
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

    fn dense_into(&self, t: f64, out: &mut OVector<f64, D>) {
        let theta = (t - self.t_prev) / self.h_last;
        let theta1 = 1.0 - theta;
        for i in 0..self.n {
            out[i] = self.r1[i]
                + theta
                    * (self.r2[i]
                        + theta1 * (self.r3[i] + theta * (self.r4[i] + theta1 * self.r5[i])));
        }
    }

    fn dense_segment(&self) -> DenseSegment<D> {
        // With theta = 1 + s, 1 - theta = -s, expanded to powers of s.
        let c0 = &self.r1 + &self.r2;
        let c1 = &self.r2 - &self.r3 - &self.r4;
        let c2 = &self.r5 - &self.r3 - &self.r4 * 2.0;
        let c3 = &self.r5 * 2.0 - &self.r4;
        DenseSegment {
            t_start: self.t_prev,
            t_end: self.t,
            coeffs: vec![c0, c1, c2, c3, self.r5.clone()],
        }
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }

    fn t_end(&self) -> Option<f64> {
        Some(self.t_end)
    }
}
