//! The dense interior-point QP solver (`optimize::qp`) against Clarabel, an
//! independent sparse interior-point code, on random convex QPs with rows,
//! finite and infinite bounds, semidefinite Hessians and active
//! constraints; and on a QP with a known solution.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use jumper::optimize::qp::{Qp, solve};
use nalgebra::{DMatrix, DVector};

/// xorshift64*: reproducible numbers in [-1, 1) without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        v as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn objective(p: &DMatrix<f64>, q: &DVector<f64>, z: &DVector<f64>) -> f64 {
    0.5 * z.dot(&(p * z)) + q.dot(z)
}

/// Clarabel's solution of the same QP (bounds as rows).
fn clarabel(qp: &Qp) -> DVector<f64> {
    let n = qp.q.len();
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            if qp.p[(i, j)] != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(qp.p[(i, j)]);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    for i in 0..qp.h.len() {
        for j in 0..n {
            ai.push(row);
            aj.push(j);
            av.push(qp.g[(i, j)]);
        }
        b.push(qp.h[i]);
        row += 1;
    }
    for j in 0..n {
        if qp.upper[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(1.0);
            b.push(qp.upper[j]);
            row += 1;
        }
        if qp.lower[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(-1.0);
            b.push(-qp.lower[j]);
            row += 1;
        }
    }
    let a = CscMatrix::new_from_triplets(row, n, ai, aj, av);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .unwrap();
    let q: Vec<f64> = qp.q.iter().copied().collect();
    let cones = [SupportedConeT::NonnegativeConeT(row)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(matches!(solver.solution.status, SolverStatus::Solved));
    DVector::from_column_slice(&solver.solution.x)
}

#[test]
fn random_qps_agree_with_clarabel() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for case in 0..40 {
        let n = 3 + case % 17;
        let m = 2 + (case * 7) % 40;
        // Semidefinite in every fourth case: the last columns have no curvature.
        let rank = if case % 4 == 0 { n / 2 } else { n };
        let l = DMatrix::from_fn(n, rank, |_, _| rng.next());
        let p = &l * l.transpose();
        let q = DVector::from_fn(n, |_, _| 3.0 * rng.next());
        let g = DMatrix::from_fn(m, n, |_, _| rng.next());
        // z = 0 is strictly feasible, so the QP has a solution.
        let h = DVector::from_fn(m, |_, _| 0.1 + rng.next().abs());
        let lower = DVector::from_fn(n, |j, _| {
            if j % 3 == 2 {
                f64::NEG_INFINITY
            } else {
                -0.5 - rng.next().abs()
            }
        });
        let upper = DVector::from_fn(n, |j, _| {
            if j % 5 == 4 {
                f64::INFINITY
            } else {
                0.5 + rng.next().abs()
            }
        });
        let qp = Qp {
            p: &p,
            q: &q,
            g: &g,
            h: &h,
            lower: &lower,
            upper: &upper,
        };
        let ours = solve(&qp).unwrap_or_else(|| panic!("case {case}: no solution"));
        let theirs = clarabel(&qp);
        let (fo, ft) = (objective(&p, &q, &ours.z), objective(&p, &q, &theirs));
        assert!(
            (fo - ft).abs() <= 1e-7 * (1.0 + ft.abs()),
            "case {case}: objective {fo} vs Clarabel {ft}"
        );
        // Feasible, and the multipliers are those of a KKT point.
        let rows = &g * &ours.z - &h;
        assert!(
            rows.max() <= 1e-8,
            "case {case}: row violated by {}",
            rows.max()
        );
        for j in 0..n {
            assert!(ours.z[j] >= lower[j] - 1e-8 && ours.z[j] <= upper[j] + 1e-8);
        }
        for i in 0..m {
            assert!(ours.multipliers[i] >= 0.0);
            assert!(
                ours.multipliers[i] * rows[i].abs() <= 1e-6,
                "case {case}: complementarity of row {i}"
            );
        }
    }
}

#[test]
fn a_qp_with_a_known_solution() {
    // min 1/2 |z|^2 - (2, 1).z  s.t.  z1 + z2 <= 1, 0 <= z2 <= 10:
    // the projection of (2, 1) onto the half-plane is (1, 0) (z2 >= 0 active
    // at the boundary of the bound: (1.5, -0.5) is outside it).
    let p = DMatrix::identity(2, 2);
    let q = DVector::from_row_slice(&[-2.0, -1.0]);
    let g = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    let h = DVector::from_element(1, 1.0);
    let lower = DVector::from_row_slice(&[f64::NEG_INFINITY, 0.0]);
    let upper = DVector::from_row_slice(&[f64::INFINITY, 10.0]);
    let sol = solve(&Qp {
        p: &p,
        q: &q,
        g: &g,
        h: &h,
        lower: &lower,
        upper: &upper,
    })
    .expect("solves");
    // Degenerate (z2 >= 0 active with a zero multiplier): interior points
    // reach it like the square root of the gap (1e-13 here).
    assert!(
        (sol.z[0] - 1.0).abs() < 1e-6 && sol.z[1].abs() < 1e-6,
        "{}",
        sol.z
    );
    // Stationarity in z1: z1 - 2 + lambda = 0.
    assert!(
        (sol.multipliers[0] - 1.0).abs() < 1e-5,
        "{}",
        sol.multipliers
    );
}
