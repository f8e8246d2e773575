//! A dense primal-dual interior-point method for the small convex QPs of
//! [`super::sqp`]:
//!
//! `min 1/2 z'Pz + q'z   s.t.   G z <= h,   lower <= z <= upper`
//!
//! with `P` symmetric positive semidefinite, `G` dense (`m x n`, a few
//! hundred rows by about a hundred columns) and bounds that may be
//! infinite. Mehrotra's predictor-corrector (Mehrotra 1992; Nocedal &
//! Wright, "Numerical Optimization", 2nd ed., sec. 16.6): each iteration
//! solves the Newton system of the perturbed KKT conditions reduced to the
//! `n x n` matrix `P + G' W G + W_bounds` (`W = Lambda S^-1`), once for the
//! affine step and once for the centred corrector, with one Cholesky
//! factorization. A sparse solver spends most of its time on the dense
//! blocks here; forming `G' W G` is the cost, so it is formed from the nonzeros of `G`.
//! Bounds are kept apart from the rows: their part of the reduced matrix
//! is diagonal.

use nalgebra::{DMatrix, DVector};

/// The QP's data (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Qp<'a> {
    pub p: &'a DMatrix<f64>,
    pub q: &'a DVector<f64>,
    pub g: &'a DMatrix<f64>,
    pub h: &'a DVector<f64>,
    pub lower: &'a DVector<f64>,
    pub upper: &'a DVector<f64>,
}

/// A solution: the point, the multipliers of the rows of `G` (`>= 0`) and
/// the iterations used.
#[derive(Debug, Clone)]
pub struct QpSolution {
    pub z: DVector<f64>,
    pub multipliers: DVector<f64>,
    pub iterations: usize,
}

/// Relative tolerance on the residuals and the complementarity gap.
/// Tighter is not reachable in general: the reduced matrix carries the
/// weights `lambda / s`, which grow like `1 / gap` on the active rows, so
/// its solves lose digits as the gap closes (the price of the small dense
/// system; a degenerate solution converges like the square root of the gap).
const TOLERANCE: f64 = 1e-9;
/// Tolerance on the mean complementarity gap, relative to the objective: a
/// degenerate solution (a bound active with a zero multiplier) converges
/// like the square root of the gap, so the gap is driven further than the
/// residuals.
const GAP_TOLERANCE: f64 = 1e-13;
/// A point whose worst relative residual is below this is returned when the
/// iterations stop improving (or run out) before `TOLERANCE`.
const ACCEPTABLE: f64 = 1e-6;
/// Iterations without a better worst residual before stopping, counted
/// once the best is below `STALL_FROM`.
const STALL: usize = 4;
const STALL_FROM: f64 = 1e-4;
const MAX_ITERATIONS: usize = 80;
/// Fraction of the distance to the boundary a step may go.
const STEP_TO_BOUNDARY: f64 = 0.995;

/// One family of inequalities `a.z + s = b`, `s, lambda >= 0`: the rows of
/// `G`, the finite upper bounds (`a = e_j`) and the finite lower bounds
/// (`a = -e_j`) share this bookkeeping.
#[derive(Debug, Clone)]
struct Slacks {
    s: DVector<f64>,
    lambda: DVector<f64>,
}

impl Slacks {
    fn gap(&self) -> f64 {
        self.s.dot(&self.lambda)
    }

    /// Largest step in `(0, 1]` keeping `s + a ds` and `lambda + a dlambda` positive.
    fn max_step(&self, ds: &DVector<f64>, dl: &DVector<f64>) -> f64 {
        let mut a = 1.0_f64;
        for i in 0..self.s.len() {
            if ds[i] < 0.0 {
                a = a.min(-self.s[i] / ds[i]);
            }
            if dl[i] < 0.0 {
                a = a.min(-self.lambda[i] / dl[i]);
            }
        }
        a
    }
}

/// The rows of `G` as lists of their nonzero entries. The SQP's rows are
/// mostly zeros with multiple shooting (a row sees the nodes and the states
/// of its own piece only), and forming `G' W G` densely was most of the
/// solver's time (a profile of the shooting stage: 43 % in that product).
#[derive(Debug, Clone)]
struct SparseRows {
    n: usize,
    /// Row `i`'s entries are `start[i]..start[i + 1]` of `columns`/`values`.
    start: Vec<usize>,
    columns: Vec<usize>,
    values: Vec<f64>,
    /// Row `i`'s runs of consecutive columns are
    /// `run_start[i]..run_start[i + 1]` of `runs`: the products below work
    /// run by run, on contiguous memory (a row is a few runs: the nodes,
    /// its piece's states, a slack).
    run_start: Vec<usize>,
    runs: Vec<Run>,
}

/// Consecutive nonzero columns `column..column + len` of a row, whose
/// values start at `value` in [`SparseRows::values`].
#[derive(Debug, Clone, Copy)]
struct Run {
    column: usize,
    value: usize,
    len: usize,
}

impl SparseRows {
    fn new(g: &DMatrix<f64>) -> Self {
        let (m, n) = g.shape();
        let mut start = Vec::with_capacity(m + 1);
        let mut columns = Vec::new();
        let mut values = Vec::new();
        let mut run_start = Vec::with_capacity(m + 1);
        let mut runs: Vec<Run> = Vec::new();
        start.push(0);
        run_start.push(0);
        for i in 0..m {
            let first_run = runs.len();
            for j in 0..n {
                let v = g[(i, j)];
                if v != 0.0 {
                    match runs[first_run..].last_mut() {
                        Some(run) if run.column + run.len == j => run.len += 1,
                        _ => runs.push(Run {
                            column: j,
                            value: values.len(),
                            len: 1,
                        }),
                    }
                    columns.push(j);
                    values.push(v);
                }
            }
            start.push(columns.len());
            run_start.push(runs.len());
        }
        SparseRows {
            n,
            start,
            columns,
            values,
            run_start,
            runs,
        }
    }

    fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let r = self.start[i]..self.start[i + 1];
        (&self.columns[r.clone()], &self.values[r])
    }

    fn rows(&self) -> usize {
        self.start.len() - 1
    }

    /// `G z`.
    fn mul(&self, z: &DVector<f64>) -> DVector<f64> {
        DVector::from_fn(self.rows(), |i, _| {
            let (c, v) = self.row(i);
            c.iter().zip(v).map(|(&j, &x)| x * z[j]).sum()
        })
    }

    /// `G' y`.
    fn tr_mul(&self, y: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.n);
        for i in 0..self.rows() {
            let (c, v) = self.row(i);
            for (&j, &x) in c.iter().zip(v) {
                out[j] += x * y[i];
            }
        }
        out
    }

    /// `G' diag(w) G`, from the upper triangle of each row's outer product.
    fn weighted_gram(&self, w: &DVector<f64>) -> DMatrix<f64> {
        let n = self.n;
        let mut k = DMatrix::zeros(n, n);
        let data = k.as_mut_slice();
        for i in 0..self.rows() {
            let (c, v) = self.row(i);
            let runs = &self.runs[self.run_start[i]..self.run_start[i + 1]];
            for (&cb, &vb) in c.iter().zip(v) {
                let column = &mut data[cb * n..cb * n + n];
                let wb = w[i] * vb;
                // Rows `ca <= cb` of column `cb`, a run at a time.
                for run in runs {
                    if run.column > cb {
                        break;
                    }
                    let len = run.len.min(cb + 1 - run.column);
                    let to = &mut column[run.column..run.column + len];
                    let from = &self.values[run.value..run.value + len];
                    for (t, f) in to.iter_mut().zip(from) {
                        *t += wb * f;
                    }
                }
            }
        }
        k.fill_lower_triangle_with_upper_triangle();
        k
    }
}

/// The bound indices with finite values, and their bounds.
fn finite(bounds: &DVector<f64>) -> Vec<usize> {
    (0..bounds.len())
        .filter(|&j| bounds[j].is_finite())
        .collect()
}

/// The starting point of CVXOPT's `coneqp` (Vandenberghe 2010, sec. 10.3),
/// with the bounds as rows `e_j z <= u_j`, `-e_j z <= -l_j`: `z` minimizes
/// `1/2 z'Pz + q'z + 1/2 |G z - h|^2` over all rows, the slacks are the
/// rows' residuals and the multipliers their negatives, each family then
/// shifted into the positive orthant by one common amount.
fn start(
    qp: &Qp,
    g: &SparseRows,
    up: &[usize],
    lo: &[usize],
) -> Option<(DVector<f64>, [Slacks; 3])> {
    let n = qp.q.len();
    let mut k = qp.p + g.weighted_gram(&DVector::from_element(g.rows(), 1.0));
    let mut rhs = g.tr_mul(qp.h) - qp.q;
    for &j in up {
        k[(j, j)] += 1.0;
        rhs[j] += qp.upper[j];
    }
    for &j in lo {
        k[(j, j)] += 1.0;
        rhs[j] += qp.lower[j];
    }
    let shift = 1e-10 * (1.0 + k.diagonal().amax());
    for j in 0..n {
        k[(j, j)] += shift;
    }
    let z = k.cholesky()?.solve(&rhs);
    let residuals = [
        qp.h - g.mul(&z),
        DVector::from_iterator(up.len(), up.iter().map(|&j| qp.upper[j] - z[j])),
        DVector::from_iterator(lo.len(), lo.iter().map(|&j| z[j] - qp.lower[j])),
    ];
    let all = || residuals.iter().flat_map(|r| r.iter().copied());
    let lowest = all().fold(f64::INFINITY, f64::min);
    let highest = all().fold(f64::NEG_INFINITY, f64::max);
    if !(lowest.is_finite() && highest.is_finite()) {
        return None;
    }
    let s_shift = if lowest <= 0.0 { 1.0 - lowest } else { 0.0 };
    let l_shift = if highest >= 0.0 { 1.0 + highest } else { 0.0 };
    let family = |r: &DVector<f64>| Slacks {
        s: r.map(|v| v + s_shift),
        lambda: r.map(|v| -v + l_shift),
    };
    Some((
        z,
        [
            family(&residuals[0]),
            family(&residuals[1]),
            family(&residuals[2]),
        ],
    ))
}

/// Solves the QP; `None` if it did not converge (or the data is not finite).
pub fn solve(qp: &Qp) -> Option<QpSolution> {
    let n = qp.q.len();
    let m = qp.h.len();
    let up = finite(qp.upper);
    let lo = finite(qp.lower);
    let total = (m + up.len() + lo.len()).max(1) as f64;
    let g = SparseRows::new(qp.g);
    let (mut z, [mut rows, mut ups, mut los]) = start(qp, &g, &up, &lo)?;
    let scale_d = 1.0 + qp.q.amax();
    let scale_p = 1.0 + qp.h.amax();
    let mut best: Option<(f64, QpSolution)> = None;
    let mut since_best = 0;
    for iteration in 0..MAX_ITERATIONS {
        // Residuals: dual, primal (rows, upper, lower).
        let mut rd = qp.p * &z + qp.q + g.tr_mul(&rows.lambda);
        for (k, &j) in up.iter().enumerate() {
            rd[j] += ups.lambda[k];
        }
        for (k, &j) in lo.iter().enumerate() {
            rd[j] -= los.lambda[k];
        }
        let rp = g.mul(&z) + &rows.s - qp.h;
        let rpu = DVector::from_iterator(
            up.len(),
            up.iter()
                .enumerate()
                .map(|(k, &j)| z[j] + ups.s[k] - qp.upper[j]),
        );
        let rpl = DVector::from_iterator(
            lo.len(),
            lo.iter()
                .enumerate()
                .map(|(k, &j)| -z[j] + los.s[k] + qp.lower[j]),
        );
        let mu = (rows.gap() + ups.gap() + los.gap()) / total;
        let primal = rp.amax().max(rpu.amax()).max(rpl.amax());
        if !(mu.is_finite() && primal.is_finite() && rd.iter().all(|v| v.is_finite())) {
            break;
        }
        let f = 0.5 * z.dot(&(qp.p * &z)) + qp.q.dot(&z);
        let worst = (rd.amax() / scale_d)
            .max(primal / scale_p)
            .max(mu / (GAP_TOLERANCE / TOLERANCE) / (1.0 + f.abs()));
        let solution = || QpSolution {
            z: z.clone(),
            multipliers: rows.lambda.clone(),
            iterations: iteration,
        };
        if worst <= TOLERANCE {
            return Some(solution());
        }
        if best.as_ref().is_none_or(|(w, _)| worst < *w) {
            best = Some((worst, solution()));
            since_best = 0;
        } else if best.as_ref().is_some_and(|(w, _)| *w <= STALL_FROM) {
            // Near the end, the residuals stop falling at the solves'
            // accuracy; before it they may rise for a few iterations.
            since_best += 1;
            if since_best >= STALL {
                break;
            }
        }
        // The reduced matrix P + G' W G + bound weights, factored once.
        let w = rows.lambda.component_div(&rows.s);
        let mut k = qp.p + g.weighted_gram(&w);
        for (kk, &j) in up.iter().enumerate() {
            k[(j, j)] += ups.lambda[kk] / ups.s[kk];
        }
        for (kk, &j) in lo.iter().enumerate() {
            k[(j, j)] += los.lambda[kk] / los.s[kk];
        }
        // A tiny shift for a semidefinite P with a free direction; scaled by
        // P, not by K: the weights of active rows grow without bound, and a
        // shift in proportion to them would bias every other direction.
        let shift = 1e-13 * (1.0 + qp.p.diagonal().amax());
        for j in 0..n {
            k[(j, j)] += shift;
        }
        let Some(chol) = k.cholesky() else {
            break;
        };
        // One Newton solve for complementarity targets `rc` of each family.
        let newton = |rc: &DVector<f64>, rcu: &DVector<f64>, rcl: &DVector<f64>| {
            let mut rhs = -&rd;
            let row_term = (rc - rows.lambda.component_mul(&rp)).component_div(&rows.s);
            rhs += g.tr_mul(&row_term);
            for (kk, &j) in up.iter().enumerate() {
                rhs[j] += (rcu[kk] - ups.lambda[kk] * rpu[kk]) / ups.s[kk];
            }
            for (kk, &j) in lo.iter().enumerate() {
                rhs[j] -= (rcl[kk] - los.lambda[kk] * rpl[kk]) / los.s[kk];
            }
            let dz = chol.solve(&rhs);
            let ds = -&rp - g.mul(&dz);
            let dl = (-rc - rows.lambda.component_mul(&ds)).component_div(&rows.s);
            let dsu = DVector::from_iterator(
                up.len(),
                up.iter().enumerate().map(|(kk, &j)| -rpu[kk] - dz[j]),
            );
            let dlu = (-rcu - ups.lambda.component_mul(&dsu)).component_div(&ups.s);
            let dsl = DVector::from_iterator(
                lo.len(),
                lo.iter().enumerate().map(|(kk, &j)| -rpl[kk] + dz[j]),
            );
            let dll = (-rcl - los.lambda.component_mul(&dsl)).component_div(&los.s);
            (dz, [(ds, dl), (dsu, dlu), (dsl, dll)])
        };
        let step_of = |d: &[(DVector<f64>, DVector<f64>); 3]| {
            rows.max_step(&d[0].0, &d[0].1)
                .min(ups.max_step(&d[1].0, &d[1].1))
                .min(los.max_step(&d[2].0, &d[2].1))
        };
        // Predictor: the affine step (no centring).
        let rc = rows.s.component_mul(&rows.lambda);
        let rcu = ups.s.component_mul(&ups.lambda);
        let rcl = los.s.component_mul(&los.lambda);
        let (_, aff) = newton(&rc, &rcu, &rcl);
        let a_aff = step_of(&aff);
        let gap_after = |f: &Slacks, d: &(DVector<f64>, DVector<f64>)| {
            (&f.s + a_aff * &d.0).dot(&(&f.lambda + a_aff * &d.1))
        };
        let mu_aff =
            (gap_after(&rows, &aff[0]) + gap_after(&ups, &aff[1]) + gap_after(&los, &aff[2]))
                / total;
        let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
        // Corrector: centred, with the affine step's second-order term.
        let target = sigma * mu;
        let corrected = |rc: &DVector<f64>, d: &(DVector<f64>, DVector<f64>)| {
            rc + d.0.component_mul(&d.1) - DVector::from_element(rc.len(), target)
        };
        let (dz, dir) = newton(
            &corrected(&rc, &aff[0]),
            &corrected(&rcu, &aff[1]),
            &corrected(&rcl, &aff[2]),
        );
        let alpha = (STEP_TO_BOUNDARY * step_of(&dir)).min(1.0);
        z += alpha * dz;
        for (f, (ds, dl)) in [&mut rows, &mut ups, &mut los].into_iter().zip(dir.iter()) {
            f.s += alpha * ds;
            f.lambda += alpha * dl;
        }
    }
    best.filter(|(w, _)| *w <= ACCEPTABLE).map(|(_, s)| s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix with the shooting Jacobian's shape: a dense block, then
    /// a few scattered runs per row, and exact zeros elsewhere.
    fn patterned(m: usize, n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(m, n, |i, j| {
            let v = ((i * 7 + j * 13) % 17) as f64 - 8.0;
            let in_block = j < n / 3;
            let in_run = (j + i) % 9 < 3;
            if (in_block || in_run) && v != 0.0 {
                v / 3.0
            } else {
                0.0
            }
        })
    }

    #[test]
    fn sparse_products_equal_the_dense_ones() {
        let g = patterned(23, 17);
        let sparse = SparseRows::new(&g);
        let w = DVector::from_fn(23, |i, _| 0.5 + i as f64);
        let z = DVector::from_fn(17, |j, _| (j as f64).sin());
        let y = DVector::from_fn(23, |i, _| (i as f64).cos());
        let dense_gram = g.transpose() * DMatrix::from_diagonal(&w) * &g;
        assert!((sparse.weighted_gram(&w) - dense_gram).amax() < 1e-12);
        assert!((sparse.mul(&z) - &g * &z).amax() < 1e-12);
        assert!((sparse.tr_mul(&y) - g.transpose() * &y).amax() < 1e-12);
    }
}
