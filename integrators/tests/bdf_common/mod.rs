//! The ODE problems of the IVP test set with analytic Jacobians, for the BDF
//! tests and benchmark (reference values read from the vendored JSON would be
//! nicer in tests; these are copied from `tests/data/ivp-test-set.json`).
#![allow(dead_code)]

use integrators::OdeProblem;
use nalgebra::{Const, OMatrix, OVector};

pub struct Spec<const N: usize> {
    pub id: &'static str,
    pub t0: f64,
    pub t_end: f64,
    pub y0: [f64; N],
    pub atol: f64,
    pub reference: [f64; N],
    pub mescd: bool,
}

impl<const N: usize> Spec<N> {
    pub fn digits(&self, y: &[f64], rtol: f64) -> f64 {
        let mix = if self.mescd { self.atol / rtol } else { 0.0 };
        let mut worst: f64 = 0.0;
        for (yi, ri) in y.iter().zip(&self.reference) {
            if *ri != 0.0 || mix > 0.0 {
                worst = worst.max((yi - ri).abs() / (mix + ri.abs()));
            }
        }
        if worst.is_nan() {
            f64::NEG_INFINITY
        } else {
            -worst.log10()
        }
    }
}

#[derive(Clone)]
pub struct Robertson;
impl OdeProblem<Const<3>> for Robertson {
    fn dim(&self) -> Const<3> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
        let a = 0.04 * y[0];
        let b = 1e4 * y[1] * y[2];
        let c = 3e7 * y[1] * y[1];
        dy[0] = -a + b;
        dy[1] = a - b - c;
        dy[2] = c;
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<3>>,
        j: &mut OMatrix<f64, Const<3>, Const<3>>,
    ) -> bool {
        *j = OMatrix::<f64, Const<3>, Const<3>>::new(
            -0.04,
            1e4 * y[2],
            1e4 * y[1],
            0.04,
            -1e4 * y[2] - 6e7 * y[1],
            -1e4 * y[1],
            0.0,
            6e7 * y[1],
            0.0,
        );
        true
    }
}
pub fn rober() -> Spec<3> {
    Spec {
        id: "rober",
        t0: 0.0,
        t_end: 1e11,
        y0: [1.0, 0.0, 0.0],
        atol: 1e-10,
        reference: [
            2.083340149701255e-08,
            8.333360770334713e-14,
            0.999999979166505,
        ],
        mescd: true,
    }
}
pub fn rober1e5() -> Spec<3> {
    Spec {
        id: "rober1e5",
        t0: 0.0,
        t_end: 1e5,
        y0: [1.0, 0.0, 0.0],
        atol: 1e-10,
        reference: [0.017865921142102, 7.2747514684374e-08, 0.98213400611038],
        mescd: true,
    }
}

#[derive(Clone)]
pub struct VanDerPol {
    pub mu: f64,
}
impl OdeProblem<Const<2>> for VanDerPol {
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
        j: &mut OMatrix<f64, Const<2>, Const<2>>,
    ) -> bool {
        *j = OMatrix::<f64, Const<2>, Const<2>>::new(
            0.0,
            1.0,
            -2.0 * self.mu * y[0] * y[1] - 1.0,
            self.mu * (1.0 - y[0] * y[0]),
        );
        true
    }
}
pub fn vdpolm() -> Spec<2> {
    Spec {
        id: "vdpolm",
        t0: 0.0,
        t_end: 2000.0,
        y0: [2.0, 0.0],
        atol: 1e-6,
        reference: [1.706167732170469, -0.0008928097010248125],
        mescd: false,
    }
}

#[derive(Clone)]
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
        j: &mut OMatrix<f64, Const<2>, Const<2>>,
    ) -> bool {
        *j = OMatrix::<f64, Const<2>, Const<2>>::new(
            0.0,
            1.0,
            (-2.0 * y[0] * y[1] - 1.0) / self.eps,
            (1.0 - y[0] * y[0]) / self.eps,
        );
        true
    }
}
pub fn vdpol() -> Spec<2> {
    Spec {
        id: "vdpol",
        t0: 0.0,
        t_end: 2.0,
        y0: [2.0, 0.0],
        atol: 1e-6,
        reference: [1.706167732170483, -0.8928097010247975],
        mescd: false,
    }
}

#[derive(Clone)]
pub struct Hires;
const K1: f64 = 1.71;
const K2: f64 = 0.43;
const K3: f64 = 8.32;
const K4: f64 = 0.69;
const K5: f64 = 0.035;
const K6: f64 = 8.32;
const K7: f64 = 280.0;
const K8: f64 = 0.69;
const K9: f64 = 0.69;
const OKS: f64 = 0.0007;
impl OdeProblem<Const<8>> for Hires {
    fn dim(&self) -> Const<8> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<8>>, dy: &mut OVector<f64, Const<8>>) {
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
        j: &mut OMatrix<f64, Const<8>, Const<8>>,
    ) -> bool {
        j.fill(0.0);
        j[(0, 0)] = -K1;
        j[(0, 1)] = K2;
        j[(0, 2)] = K6;
        j[(1, 0)] = K1;
        j[(1, 1)] = -(K2 + K3);
        j[(2, 2)] = -(K6 + K1);
        j[(2, 3)] = K2;
        j[(2, 4)] = K5;
        j[(3, 1)] = K3;
        j[(3, 2)] = K1;
        j[(3, 3)] = -(K4 + K2);
        j[(4, 4)] = -(K5 + K1);
        j[(4, 5)] = K2;
        j[(4, 6)] = K2;
        j[(5, 3)] = K8;
        j[(5, 4)] = K1;
        j[(5, 5)] = -K7 * y[7] - K2;
        j[(5, 6)] = K8;
        j[(5, 7)] = -K7 * y[5];
        j[(6, 5)] = K7 * y[7];
        j[(6, 6)] = -(K2 + K8 + K9);
        j[(6, 7)] = K7 * y[5];
        for c in 0..8 {
            j[(7, c)] = -j[(6, c)];
        }
        true
    }
}
pub fn hires() -> Spec<8> {
    Spec {
        id: "hires",
        t0: 0.0,
        t_end: 321.8122,
        y0: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057],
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
        mescd: false,
    }
}

#[derive(Clone)]
pub struct Oregonator;
impl OdeProblem<Const<3>> for Oregonator {
    fn dim(&self) -> Const<3> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
        dy[0] = 77.27 * (y[1] + y[0] * (1.0 - 8.375e-6 * y[0] - y[1]));
        dy[1] = (y[2] - (1.0 + y[0]) * y[1]) / 77.27;
        dy[2] = 0.161 * (y[0] - y[2]);
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<3>>,
        j: &mut OMatrix<f64, Const<3>, Const<3>>,
    ) -> bool {
        *j = OMatrix::<f64, Const<3>, Const<3>>::new(
            77.27 * (1.0 - 2.0 * 8.375e-6 * y[0] - y[1]),
            77.27 * (1.0 - y[0]),
            0.0,
            -y[1] / 77.27,
            -(1.0 + y[0]) / 77.27,
            1.0 / 77.27,
            0.161,
            0.0,
            -0.161,
        );
        true
    }
}
pub fn orego() -> Spec<3> {
    Spec {
        id: "orego",
        t0: 0.0,
        t_end: 360.0,
        y0: [1.0, 2.0, 3.0],
        atol: 1e-6,
        reference: [1.000814870318523, 1228.178521549917, 132.0554942846706],
        mescd: false,
    }
}

#[derive(Clone)]
pub struct E5;
const A: f64 = 7.89e-10;
const B: f64 = 1.1e7;
const CM: f64 = 1.13e9;
const C: f64 = 1130.0;
impl OdeProblem<Const<4>> for E5 {
    fn dim(&self) -> Const<4> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<4>>, dy: &mut OVector<f64, Const<4>>) {
        let prod1 = A * y[0];
        let prod2 = B * y[0] * y[2];
        let prod3 = CM * y[1] * y[2];
        let prod4 = C * y[3];
        dy[0] = -prod1 - prod2;
        dy[1] = prod1 - prod3;
        dy[3] = prod2 - prod4;
        dy[2] = dy[1] - dy[3];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<4>>,
        j: &mut OMatrix<f64, Const<4>, Const<4>>,
    ) -> bool {
        let r0 = [-A - B * y[2], 0.0, -B * y[0], 0.0];
        let r1 = [A, -CM * y[2], -CM * y[1], 0.0];
        let r3 = [B * y[2], 0.0, B * y[0], -C];
        for c in 0..4 {
            j[(0, c)] = r0[c];
            j[(1, c)] = r1[c];
            j[(3, c)] = r3[c];
            j[(2, c)] = r1[c] - r3[c];
        }
        true
    }
}
pub fn e5() -> Spec<4> {
    Spec {
        id: "e5",
        t0: 0.0,
        t_end: 1e13,
        y0: [0.00176, 0.0, 0.0, 0.0],
        atol: 1.7e-24,
        reference: [
            1.152903278711829e-291,
            8.86765551764212e-23,
            8.854814626268838e-23,
            0.0,
        ],
        // y1 lies 267 decades below atol: scored by mescd, see tests/bdf.rs.
        mescd: true,
    }
}
