//! The ODE problems of the Test Set for IVP Solvers (Mazzia & Magherini, Univ.
//! Bari), with analytic Jacobians, spans, initial values, suggested tolerances
//! and the reference end values of `tests/data/ivp-test-set.json`.
//!
//! Every problem is fixed-size (`Const<N>`). Accuracy is scored as the test set
//! does: [`scd`] = -log10(max relative error at t_end) and, for problems whose
//! components fall near atol, [`mescd`] = -log10(max_i |y_i - ref_i| / (atol/rtol + |ref_i|)).
//!
//! ```
//! use integrators::testset;
//! let (problem, spec) = testset::hires();
//! assert_eq!(spec.y0.len(), 8);
//! # let _ = problem;
//! ```

use nalgebra::{Const, OMatrix, OVector, SVector};

use crate::problem::OdeProblem;

/// How a problem's end-point accuracy is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Significant correct digits, [`scd`].
    Scd,
    /// Mixed significant correct digits, [`mescd`] (with the spec's atol / rtol).
    Mescd,
}

/// Span, initial value, suggested tolerances and reference end value of a test problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec<const N: usize> {
    /// The problem's id in `ivp-test-set.json`.
    pub id: &'static str,
    pub t0: f64,
    pub t_end: f64,
    pub y0: [f64; N],
    /// Suggested relative tolerance.
    pub rtol: f64,
    /// Suggested absolute tolerance.
    pub atol: f64,
    /// Reference solution at `t_end`.
    pub reference: [f64; N],
    /// How the end point is scored.
    pub metric: Metric,
}

impl<const N: usize> Spec<N> {
    /// `y0` as a nalgebra vector.
    pub fn y0_vector(&self) -> SVector<f64, N> {
        SVector::from(self.y0)
    }

    /// The score of an end value `y` by the spec's metric, with tolerances `rtol`, `atol`
    /// (mescd uses atol / rtol as its mixing scale, as the test set does).
    pub fn digits(&self, y: &[f64], rtol: f64, atol: f64) -> f64 {
        match self.metric {
            Metric::Scd => scd(y, &self.reference),
            Metric::Mescd => mescd(y, &self.reference, atol, rtol),
        }
    }
}

/// Significant correct digits: -log10(max_i |y_i - ref_i| / |ref_i|) over components with ref_i != 0.
pub fn scd(y: &[f64], reference: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for (yi, ri) in y.iter().zip(reference) {
        if *ri != 0.0 {
            worst = worst.max(((yi - ri) / ri).abs());
        }
    }
    if worst.is_nan() {
        return f64::NEG_INFINITY;
    }
    -worst.log10()
}

/// Mixed significant correct digits: -log10(max_i |y_i - ref_i| / (atol/rtol + |ref_i|)).
pub fn mescd(y: &[f64], reference: &[f64], atol: f64, rtol: f64) -> f64 {
    let mix = atol / rtol;
    let mut worst: f64 = 0.0;
    for (yi, ri) in y.iter().zip(reference) {
        worst = worst.max((yi - ri).abs() / (mix + ri.abs()));
    }
    if worst.is_nan() {
        return f64::NEG_INFINITY;
    }
    -worst.log10()
}

/// Robertson's chemical kinetics (test-set `rober`):
/// y1' = -0.04 y1 + 1e4 y2 y3, y2' = 0.04 y1 - 1e4 y2 y3 - 3e7 y2^2, y3' = 3e7 y2^2.
#[derive(Debug, Clone, Copy, Default)]
pub struct Robertson;

impl OdeProblem<Const<3>> for Robertson {
    fn dim(&self) -> Const<3> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        dy[0] = -0.04 * y1 + 1e4 * y2 * y3;
        dy[2] = 3e7 * y2 * y2;
        dy[1] = -dy[0] - dy[2];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<3>>,
        jac: &mut OMatrix<f64, Const<3>, Const<3>>,
    ) -> bool {
        let (y2, y3) = (y[1], y[2]);
        *jac = OMatrix::<f64, Const<3>, Const<3>>::new(
            -0.04,
            1e4 * y3,
            1e4 * y2,
            0.04,
            -1e4 * y3 - 6e7 * y2,
            -1e4 * y2,
            0.0,
            6e7 * y2,
            0.0,
        );
        true
    }
}

/// Robertson on [0, 1e11] (test-set `rober`), scored with mescd.
pub fn rober() -> (Robertson, Spec<3>) {
    (
        Robertson,
        Spec {
            id: "rober",
            t0: 0.0,
            t_end: 1e11,
            y0: [1.0, 0.0, 0.0],
            rtol: 1e-6,
            atol: 1e-10,
            reference: [
                2.083340149701255e-08,
                8.333360770334713e-14,
                0.999999979166505,
            ],
            metric: Metric::Mescd,
        },
    )
}

/// Robertson on the short span [0, 1e5] (`rober1e5`; reference computed, not published), mescd.
pub fn rober1e5() -> (Robertson, Spec<3>) {
    (
        Robertson,
        Spec {
            id: "rober1e5",
            t0: 0.0,
            t_end: 1e5,
            y0: [1.0, 0.0, 0.0],
            rtol: 1e-6,
            atol: 1e-10,
            reference: [0.017865921142102, 7.2747514684374e-08, 0.98213400611038],
            metric: Metric::Mescd,
        },
    )
}

/// Van der Pol with parameter mu: y1' = y2, y2' = mu (1 - y1^2) y2 - y1 (test-set `vdpolm`, mu = 1000).
#[derive(Debug, Clone, Copy)]
pub struct VanDerPolMu {
    pub mu: f64,
}

impl OdeProblem<Const<2>> for VanDerPolMu {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<2>>, dy: &mut OVector<f64, Const<2>>) {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<2>>,
        jac: &mut OMatrix<f64, Const<2>, Const<2>>,
    ) -> bool {
        jac[(0, 0)] = 0.0;
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = -2.0 * self.mu * y[0] * y[1] - 1.0;
        jac[(1, 1)] = self.mu * (1.0 - y[0] * y[0]);
        true
    }
}

/// Van der Pol mu = 1000 on [0, 2000] (test-set `vdpolm`), scd.
pub fn vdpolm() -> (VanDerPolMu, Spec<2>) {
    (
        VanDerPolMu { mu: 1000.0 },
        Spec {
            id: "vdpolm",
            t0: 0.0,
            t_end: 2000.0,
            y0: [2.0, 0.0],
            rtol: 1e-6,
            atol: 1e-6,
            reference: [1.706167732170469, -0.0008928097010248125],
            metric: Metric::Scd,
        },
    )
}

/// Van der Pol in singular-perturbation scaling: y1' = y2, y2' = ((1 - y1^2) y2 - y1) / eps
/// (test-set `vdpol`, eps = 1e-6).
#[derive(Debug, Clone, Copy)]
pub struct VanDerPolEps {
    pub eps: f64,
}

impl OdeProblem<Const<2>> for VanDerPolEps {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<2>>, dy: &mut OVector<f64, Const<2>>) {
        dy[0] = y[1];
        dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.eps;
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<2>>,
        jac: &mut OMatrix<f64, Const<2>, Const<2>>,
    ) -> bool {
        jac[(0, 0)] = 0.0;
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = (-2.0 * y[0] * y[1] - 1.0) / self.eps;
        jac[(1, 1)] = (1.0 - y[0] * y[0]) / self.eps;
        true
    }
}

/// Van der Pol eps = 1e-6 on [0, 2] (test-set `vdpol`), scd.
pub fn vdpol() -> (VanDerPolEps, Spec<2>) {
    (
        VanDerPolEps { eps: 1e-6 },
        Spec {
            id: "vdpol",
            t0: 0.0,
            t_end: 2.0,
            y0: [2.0, 0.0],
            rtol: 1e-6,
            atol: 1e-6,
            reference: [1.706167732170483, -0.8928097010247975],
            metric: Metric::Scd,
        },
    )
}

/// HIRES, high irradiance responses of photomorphogenesis (8 states, test-set `hires`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Hires;

/// HIRES rate constants k1..k9 and oks, as in the test set's hires.f.
mod hires_k {
    pub const K1: f64 = 1.71;
    pub const K2: f64 = 0.43;
    pub const K3: f64 = 8.32;
    pub const K4: f64 = 0.69;
    pub const K5: f64 = 0.035;
    pub const K6: f64 = 8.32;
    pub const K7: f64 = 280.0;
    pub const K8: f64 = 0.69;
    pub const K9: f64 = 0.69;
    pub const OKS: f64 = 0.0007;
}

impl OdeProblem<Const<8>> for Hires {
    fn dim(&self) -> Const<8> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<8>>, dy: &mut OVector<f64, Const<8>>) {
        use hires_k::*;
        dy[0] = -K1 * y[0] + K2 * y[1] + K6 * y[2] + OKS;
        dy[1] = K1 * y[0] - (K2 + K3) * y[1];
        dy[2] = -(K6 + K1) * y[2] + K2 * y[3] + K5 * y[4];
        dy[3] = K3 * y[1] + K1 * y[2] - (K4 + K2) * y[3];
        dy[4] = -(K5 + K1) * y[4] + K2 * (y[5] + y[6]);
        dy[5] = -K7 * y[5] * y[7] + K8 * y[3] + K1 * y[4] - K2 * y[5] + K8 * y[6];
        dy[6] = K7 * y[5] * y[7] - (K2 + K8 + K9) * y[6];
        dy[7] = -dy[6];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<8>>,
        jac: &mut OMatrix<f64, Const<8>, Const<8>>,
    ) -> bool {
        use hires_k::*;
        // Built column-major in a local array and copied once: cheaper than 64
        // checked element writes (the Jacobian is evaluated at almost every step).
        let mut m = [0.0f64; 64];
        let mut set = |i: usize, j: usize, v: f64| m[j * 8 + i] = v;
        set(0, 0, -K1);
        set(0, 1, K2);
        set(0, 2, K6);
        set(1, 0, K1);
        set(1, 1, -(K2 + K3));
        set(2, 2, -(K6 + K1));
        set(2, 3, K2);
        set(2, 4, K5);
        set(3, 1, K3);
        set(3, 2, K1);
        set(3, 3, -(K4 + K2));
        set(4, 4, -(K5 + K1));
        set(4, 5, K2);
        set(4, 6, K2);
        set(5, 3, K8);
        set(5, 4, K1);
        set(5, 5, -K7 * y[7] - K2);
        set(5, 6, K8);
        set(5, 7, -K7 * y[5]);
        // Rows 6 and 7 (y8' = -y7').
        for (j, v) in [(5, K7 * y[7]), (6, -(K2 + K8 + K9)), (7, K7 * y[5])] {
            set(6, j, v);
            set(7, j, -v);
        }
        jac.copy_from_slice(&m);
        true
    }
}

/// HIRES on [0, 321.8122] (test-set `hires`), scd.
pub fn hires() -> (Hires, Spec<8>) {
    (
        Hires,
        Spec {
            id: "hires",
            t0: 0.0,
            t_end: 321.8122,
            y0: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057],
            rtol: 1e-6,
            atol: 1e-10,
            reference: [
                0.0007371312573325668,
                0.0001442485726316185,
                5.888729740967575e-05,
                0.001175651343283149,
                0.002386356198831331,
                0.006238968252742796,
                0.002849998395185769,
                0.002850001604814231,
            ],
            metric: Metric::Scd,
        },
    )
}

/// The Oregonator (Belousov-Zhabotinskii reaction, test-set `orego`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Oregonator;

/// Oregonator constants s, q, w of the test set's orego.f.
const OREGO_S: f64 = 77.27;
const OREGO_Q: f64 = 8.375e-6;
const OREGO_W: f64 = 0.161;

impl OdeProblem<Const<3>> for Oregonator {
    fn dim(&self) -> Const<3> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
        dy[0] = OREGO_S * (y[1] + y[0] * (1.0 - OREGO_Q * y[0] - y[1]));
        dy[1] = (y[2] - (1.0 + y[0]) * y[1]) / OREGO_S;
        dy[2] = OREGO_W * (y[0] - y[2]);
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<3>>,
        jac: &mut OMatrix<f64, Const<3>, Const<3>>,
    ) -> bool {
        *jac = OMatrix::<f64, Const<3>, Const<3>>::new(
            OREGO_S * (1.0 - 2.0 * OREGO_Q * y[0] - y[1]),
            OREGO_S * (1.0 - y[0]),
            0.0,
            -y[1] / OREGO_S,
            -(1.0 + y[0]) / OREGO_S,
            1.0 / OREGO_S,
            OREGO_W,
            0.0,
            -OREGO_W,
        );
        true
    }
}

/// Oregonator on [0, 360] (test-set `orego`), scd.
pub fn orego() -> (Oregonator, Spec<3>) {
    (
        Oregonator,
        Spec {
            id: "orego",
            t0: 0.0,
            t_end: 360.0,
            y0: [1.0, 2.0, 3.0],
            rtol: 1e-6,
            atol: 1e-6,
            reference: [1.000814870318523, 1228.178521549917, 132.0554942846706],
            metric: Metric::Scd,
        },
    )
}

/// E5, Enright & Pryce's stiff DETEST problem (pyrolysis, 4 states, test-set `e5`).
#[derive(Debug, Clone, Copy, Default)]
pub struct E5;

/// E5 constants A, B, CM, C of the test set's e5.f.
const E5_A: f64 = 7.89e-10;
const E5_B: f64 = 1.1e7;
const E5_CM: f64 = 1.13e9;
const E5_C: f64 = 1.13e3;

impl OdeProblem<Const<4>> for E5 {
    fn dim(&self) -> Const<4> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<4>>, dy: &mut OVector<f64, Const<4>>) {
        let prod1 = E5_A * y[0];
        let prod2 = E5_B * y[0] * y[2];
        let prod3 = E5_CM * y[1] * y[2];
        let prod4 = E5_C * y[3];
        dy[0] = -prod1 - prod2;
        dy[1] = prod1 - prod3;
        dy[3] = prod2 - prod4;
        dy[2] = dy[1] - dy[3];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<4>>,
        jac: &mut OMatrix<f64, Const<4>, Const<4>>,
    ) -> bool {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        let row0 = [-E5_A - E5_B * y3, 0.0, -E5_B * y1, 0.0];
        let row1 = [E5_A, -E5_CM * y3, -E5_CM * y2, 0.0];
        let row3 = [E5_B * y3, 0.0, E5_B * y1, -E5_C];
        for j in 0..4 {
            jac[(0, j)] = row0[j];
            jac[(1, j)] = row1[j];
            jac[(3, j)] = row3[j];
            jac[(2, j)] = row1[j] - row3[j];
        }
        true
    }
}

/// E5 on [0, 1e13] (test-set `e5`), scored with mescd: y1 falls to 1e-291,
/// far below any absolute tolerance, so a plain relative error would be meaningless.
pub fn e5() -> (E5, Spec<4>) {
    (
        E5,
        Spec {
            id: "e5",
            t0: 0.0,
            t_end: 1e13,
            y0: [1.76e-3, 0.0, 0.0, 0.0],
            rtol: 1e-6,
            atol: 1.7e-24,
            reference: [
                1.152903278711829e-291,
                8.86765551764212e-23,
                8.854814626268838e-23,
                0.0,
            ],
            metric: Metric::Mescd,
        },
    )
}
