//! The test-set problems written once against plain slices, so that every peer
//! API (diffsol closures, russell_ode `System`, differential-equations `ODE`)
//! calls the same code with the same cost; our own solvers get it through the
//! zero-cost [`AsOdeProblem`] adapter (nalgebra's fixed-size vectors are slices).
//!
//! The Jacobian is analytic and emitted as its structural non-zeros, always in
//! the same order, so sparse peers (russell_ode) get the true pattern.

use nalgebra::{Const, SMatrix, SVector};

/// A fixed-size system y' = f(t, y) with an analytic Jacobian.
pub trait Model<const N: usize>: Copy + Send + Sync + 'static {
    /// Writes f(t, y) into `dy`.
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);

    /// Calls `put(i, j, df_i/dy_j)` for each structural non-zero of the Jacobian,
    /// the same entries in the same order on every call.
    fn jac(&self, t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64));

    /// The number of structural non-zeros `jac` emits.
    #[cfg_attr(not(feature = "peers"), allow(dead_code))]
    fn nnz(&self) -> usize {
        let y = [1.0; N];
        let mut n = 0;
        self.jac(0.0, &y, &mut |_, _, _| n += 1);
        n
    }
}

/// Robertson's chemical kinetics (`rober`, `rober1e5`).
#[derive(Debug, Clone, Copy)]
pub struct Robertson;

impl Model<3> for Robertson {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        dy[0] = -0.04 * y1 + 1e4 * y2 * y3;
        dy[2] = 3e7 * y2 * y2;
        dy[1] = -dy[0] - dy[2];
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        let (y2, y3) = (y[1], y[2]);
        put(0, 0, -0.04);
        put(0, 1, 1e4 * y3);
        put(0, 2, 1e4 * y2);
        put(1, 0, 0.04);
        put(1, 1, -1e4 * y3 - 6e7 * y2);
        put(1, 2, -1e4 * y2);
        put(2, 1, 6e7 * y2);
    }
}

/// Van der Pol, y2' = mu (1 - y1^2) y2 - y1 (`vdpolm`, mu = 1000).
#[derive(Debug, Clone, Copy)]
pub struct VanDerPolMu {
    pub mu: f64,
}

impl Model<2> for VanDerPolMu {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        put(0, 1, 1.0);
        put(1, 0, -2.0 * self.mu * y[0] * y[1] - 1.0);
        put(1, 1, self.mu * (1.0 - y[0] * y[0]));
    }
}

/// Van der Pol, y2' = ((1 - y1^2) y2 - y1) / eps (`vdpol`, eps = 1e-6).
#[derive(Debug, Clone, Copy)]
pub struct VanDerPolEps {
    pub eps: f64,
}

impl Model<2> for VanDerPolEps {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.eps;
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        put(0, 1, 1.0);
        put(1, 0, (-2.0 * y[0] * y[1] - 1.0) / self.eps);
        put(1, 1, (1.0 - y[0] * y[0]) / self.eps);
    }
}

/// HIRES (8 states, `hires`).
#[derive(Debug, Clone, Copy)]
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

impl Model<8> for Hires {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -K1 * y[0] + K2 * y[1] + K6 * y[2] + OKS;
        dy[1] = K1 * y[0] - (K2 + K3) * y[1];
        dy[2] = -(K6 + K1) * y[2] + K2 * y[3] + K5 * y[4];
        dy[3] = K3 * y[1] + K1 * y[2] - (K4 + K2) * y[3];
        dy[4] = -(K5 + K1) * y[4] + K2 * (y[5] + y[6]);
        dy[5] = -K7 * y[5] * y[7] + K8 * y[3] + K1 * y[4] - K2 * y[5] + K8 * y[6];
        dy[6] = K7 * y[5] * y[7] - (K2 + K8 + K9) * y[6];
        dy[7] = -dy[6];
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        put(0, 0, -K1);
        put(0, 1, K2);
        put(0, 2, K6);
        put(1, 0, K1);
        put(1, 1, -(K2 + K3));
        put(2, 2, -(K6 + K1));
        put(2, 3, K2);
        put(2, 4, K5);
        put(3, 1, K3);
        put(3, 2, K1);
        put(3, 3, -(K4 + K2));
        put(4, 4, -(K5 + K1));
        put(4, 5, K2);
        put(4, 6, K2);
        put(5, 3, K8);
        put(5, 4, K1);
        put(5, 5, -K7 * y[7] - K2);
        put(5, 6, K8);
        put(5, 7, -K7 * y[5]);
        put(6, 5, K7 * y[7]);
        put(6, 6, -(K2 + K8 + K9));
        put(6, 7, K7 * y[5]);
        put(7, 5, -K7 * y[7]);
        put(7, 6, K2 + K8 + K9);
        put(7, 7, -K7 * y[5]);
    }
}

/// The Oregonator (`orego`).
#[derive(Debug, Clone, Copy)]
pub struct Oregonator;

const OREGO_S: f64 = 77.27;
const OREGO_Q: f64 = 8.375e-6;
const OREGO_W: f64 = 0.161;

impl Model<3> for Oregonator {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = OREGO_S * (y[1] + y[0] * (1.0 - OREGO_Q * y[0] - y[1]));
        dy[1] = (y[2] - (1.0 + y[0]) * y[1]) / OREGO_S;
        dy[2] = OREGO_W * (y[0] - y[2]);
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        put(0, 0, OREGO_S * (1.0 - 2.0 * OREGO_Q * y[0] - y[1]));
        put(0, 1, OREGO_S * (1.0 - y[0]));
        put(1, 0, -y[1] / OREGO_S);
        put(1, 1, -(1.0 + y[0]) / OREGO_S);
        put(1, 2, 1.0 / OREGO_S);
        put(2, 0, OREGO_W);
        put(2, 2, -OREGO_W);
    }
}

/// E5 (pyrolysis, 4 states, `e5`).
#[derive(Debug, Clone, Copy)]
pub struct E5;

const E5_A: f64 = 7.89e-10;
const E5_B: f64 = 1.1e7;
const E5_CM: f64 = 1.13e9;
const E5_C: f64 = 1.13e3;

impl Model<4> for E5 {
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let prod1 = E5_A * y[0];
        let prod2 = E5_B * y[0] * y[2];
        let prod3 = E5_CM * y[1] * y[2];
        let prod4 = E5_C * y[3];
        dy[0] = -prod1 - prod2;
        dy[1] = prod1 - prod3;
        dy[3] = prod2 - prod4;
        dy[2] = dy[1] - dy[3];
    }
    #[inline]
    fn jac(&self, _t: f64, y: &[f64], put: &mut impl FnMut(usize, usize, f64)) {
        let (y1, y2, y3) = (y[0], y[1], y[2]);
        put(0, 0, -E5_A - E5_B * y3);
        put(0, 2, -E5_B * y1);
        put(1, 0, E5_A);
        put(1, 1, -E5_CM * y3);
        put(1, 2, -E5_CM * y2);
        put(2, 0, E5_A - E5_B * y3);
        put(2, 1, -E5_CM * y3);
        put(2, 2, -E5_CM * y2 - E5_B * y1);
        put(2, 3, E5_C);
        put(3, 0, E5_B * y3);
        put(3, 2, E5_B * y1);
        put(3, 3, -E5_C);
    }
}

/// A [`Model`] as an `integrators::OdeProblem` on `Const<N>`, for our solvers.
#[derive(Debug, Clone, Copy)]
pub struct AsOdeProblem<M>(pub M);

impl<const N: usize, M: Model<N>> integrators::OdeProblem<Const<N>> for AsOdeProblem<M> {
    fn dim(&self) -> Const<N> {
        Const
    }
    #[inline]
    fn rhs(&mut self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        self.0.rhs(t, y.as_slice(), dy.as_mut_slice());
    }
    #[inline]
    fn jacobian(&mut self, t: f64, y: &SVector<f64, N>, jac: &mut SMatrix<f64, N, N>) -> bool {
        jac.fill(0.0);
        self.0.jac(t, y.as_slice(), &mut |i, j, v| jac[(i, j)] = v);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic Jacobian agrees with central differences of f, and the
    /// adapter gives our solvers the same f and J.
    fn check<const N: usize, M: Model<N>>(model: M, points: &[[f64; 8]]) {
        use integrators::OdeProblem;
        for p in points {
            let y: [f64; N] = std::array::from_fn(|i| p[i]);
            let mut jac = [[0.0; N]; N];
            model.jac(0.3, &y, &mut |i, j, v| jac[i][j] += v);
            for j in 0..N {
                let h = 1e-7 * y[j].abs().max(1e-3);
                let (mut yp, mut ym) = (y, y);
                yp[j] += h;
                ym[j] -= h;
                let (mut fp, mut fm) = ([0.0; N], [0.0; N]);
                model.rhs(0.3, &yp, &mut fp);
                model.rhs(0.3, &ym, &mut fm);
                for i in 0..N {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    // truncation error plus the round-off of f's large terms
                    let fmax = fp[i].abs().max(fm[i].abs());
                    let tol = 1e-6 * jac[i][j].abs().max(1.0) + 1e-14 * fmax / h;
                    assert!(
                        (fd - jac[i][j]).abs() <= tol,
                        "J[{i}][{j}] = {} vs {fd}",
                        jac[i][j]
                    );
                }
            }
            let mut prob = AsOdeProblem(model);
            let ys = SVector::<f64, N>::from(y);
            let mut dy = SVector::<f64, N>::zeros();
            prob.rhs(0.3, &ys, &mut dy);
            let mut f = [0.0; N];
            model.rhs(0.3, &y, &mut f);
            assert_eq!(dy.as_slice(), &f[..]);
            let mut jm = SMatrix::<f64, N, N>::from_element(7.0);
            assert!(prob.jacobian(0.3, &ys, &mut jm));
            for i in 0..N {
                for j in 0..N {
                    assert_eq!(jm[(i, j)], jac[i][j]);
                }
            }
        }
    }

    #[test]
    fn analytic_jacobians_match_finite_differences() {
        let points = [
            [1.0, 2e-5, 0.3, 0.7, 1e-3, 0.2, 0.05, 0.4],
            [-1.5, 0.8, 2.0, 1e-4, 0.6, 3.0, 1e-2, 0.9],
            [0.1, 1e-3, 0.99, 0.5, 0.25, 1e-3, 0.7, 0.3],
        ];
        check(Robertson, &points);
        check(VanDerPolMu { mu: 1000.0 }, &points);
        check(VanDerPolEps { eps: 1e-6 }, &points);
        check(Hires, &points);
        check(Oregonator, &points);
        check(E5, &points);
    }

    #[test]
    fn nnz_counts_the_structural_non_zeros() {
        assert_eq!(Model::<3>::nnz(&Robertson), 7);
        assert_eq!(Model::<8>::nnz(&Hires), 25);
        assert_eq!(Model::<4>::nnz(&E5), 12);
    }
}
