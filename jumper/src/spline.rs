//! Not-a-knot cubic spline interpolation of the control torque nodes.
//!
//! The end condition is the one of MATLAB's `spline` and of scipy's
//! `CubicSpline(x, y, bc_type="not-a-knot")`: the third derivative is
//! continuous at the second and at the second-last knot, so the first two and
//! the last two pieces are each one cubic. As in both of those:
//! - 2 nodes give the straight line through them,
//! - 3 nodes give the single parabola through them,
//! - 4 nodes give the single cubic through them,
//! - and any number of nodes sampled from a cubic gives that cubic back exactly.
//!
//! Outside `[t0, t_end]` the spline is **extrapolated** with its first and
//! last polynomial pieces (scipy's default `extrapolate=True`; MATLAB's `ppval`
//! does the same). The controls are only evaluated inside `[0, duration]`, but
//! an integrator may probe slightly beyond the end, and a smooth continuation
//! is the least surprising answer there.
//!
//! Evaluation is O(1) for equally spaced knots (the piece is found by
//! arithmetic, no search) and O(log n) for general knots; it never allocates.
//! A NaN time gives NaN.

use std::fmt;

/// A not-a-knot cubic spline `s(t)` with its first and second derivatives.
///
/// Built once from the nodes (the only allocation), then evaluated many times.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    knots: Knots,
    /// Piece `i` is `c[0] + c[1] x + c[2] x^2 + c[3] x^3` with `x = t - t_i`
    /// (scipy's `CubicSpline.c[:, i]` in reverse order).
    pieces: Vec<[f64; 4]>,
}

#[derive(Debug, Clone, PartialEq)]
enum Knots {
    /// `t_i = t0 + i h`, `i = 0..n`; `inv_h = 1 / h` (a multiply is cheaper
    /// than a divide in the hot path).
    Uniform {
        t0: f64,
        t_end: f64,
        h: f64,
        inv_h: f64,
        n: usize,
    },
    /// Strictly increasing knots.
    General(Vec<f64>),
}

/// Why a spline could not be built from the given nodes.
#[derive(Debug, Clone, PartialEq)]
pub enum SplineError {
    /// A spline needs at least two nodes.
    TooFewNodes { found: usize },
    /// The knot and value slices have different lengths.
    LengthMismatch { knots: usize, values: usize },
    /// A node value or knot is NaN or infinite.
    NonFinite { what: &'static str, index: usize },
    /// The span `[t0, t_end]` is empty, reversed or not finite.
    BadSpan { t0: f64, t_end: f64 },
    /// Knot `index` is not greater than knot `index - 1` (or the spacing
    /// underflows to zero).
    NotIncreasing { index: usize },
}

impl fmt::Display for SplineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooFewNodes { found } => {
                write!(f, "a spline needs at least 2 nodes, found {found}")
            }
            Self::LengthMismatch { knots, values } => write!(
                f,
                "{knots} knots but {values} values: a spline needs one value per knot"
            ),
            Self::NonFinite { what, index } => {
                write!(f, "{what} {index} is not a finite number")
            }
            Self::BadSpan { t0, t_end } => write!(
                f,
                "the spline span [{t0}, {t_end}] must have t_end > t0 (both finite)"
            ),
            Self::NotIncreasing { index } => write!(
                f,
                "knot {index} is not greater than knot {}: knots must be strictly increasing",
                index.saturating_sub(1)
            ),
        }
    }
}

impl std::error::Error for SplineError {}

impl CubicSpline {
    /// The spline through `values` at `n = values.len()` equally spaced knots
    /// `t_i = t0 + i (t_end - t0) / (n - 1)`.
    pub fn uniform(t0: f64, t_end: f64, values: &[f64]) -> Result<Self, SplineError> {
        let n = values.len();
        if n < 2 {
            return Err(SplineError::TooFewNodes { found: n });
        }
        if !(t0.is_finite() && t_end.is_finite()) || t_end <= t0 {
            return Err(SplineError::BadSpan { t0, t_end });
        }
        check_finite("node value", values)?;
        let h = (t_end - t0) / (n - 1) as f64;
        if !h.is_finite() {
            return Err(SplineError::BadSpan { t0, t_end });
        }
        if t0 + h <= t0 {
            // The spacing is below the resolution of t0.
            return Err(SplineError::NotIncreasing { index: 1 });
        }
        let widths = vec![h; n - 1];
        Ok(Self {
            knots: Knots::Uniform {
                t0,
                t_end,
                h,
                inv_h: 1.0 / h,
                n,
            },
            pieces: build_pieces(&widths, values),
        })
    }

    /// The spline through `(knots[i], values[i])` for strictly increasing knots.
    pub fn new(knots: &[f64], values: &[f64]) -> Result<Self, SplineError> {
        if knots.len() != values.len() {
            return Err(SplineError::LengthMismatch {
                knots: knots.len(),
                values: values.len(),
            });
        }
        if knots.len() < 2 {
            return Err(SplineError::TooFewNodes { found: knots.len() });
        }
        check_finite("knot", knots)?;
        check_finite("node value", values)?;
        let widths: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        if let Some(i) = widths.iter().position(|&h| h <= 0.0) {
            return Err(SplineError::NotIncreasing { index: i + 1 });
        }
        if widths.iter().any(|h| !h.is_finite()) {
            return Err(SplineError::BadSpan {
                t0: knots[0],
                t_end: knots[knots.len() - 1],
            });
        }
        Ok(Self {
            knots: Knots::General(knots.to_vec()),
            pieces: build_pieces(&widths, values),
        })
    }

    /// Number of nodes (knots).
    pub fn len(&self) -> usize {
        self.pieces.len() + 1
    }

    /// Always false: a spline has at least two nodes.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// First knot.
    pub fn t0(&self) -> f64 {
        match &self.knots {
            Knots::Uniform { t0, .. } => *t0,
            Knots::General(t) => t[0],
        }
    }

    /// Last knot.
    pub fn t_end(&self) -> f64 {
        match &self.knots {
            // As given, not t0 + (n-1) h, which may differ in the last bit.
            Knots::Uniform { t_end, .. } => *t_end,
            Knots::General(t) => t[t.len() - 1],
        }
    }

    /// The knot `t_i`.
    ///
    /// # Panics
    /// If `i >= self.len()` (a programming error, not user input).
    pub fn knot(&self, i: usize) -> f64 {
        if let Knots::Uniform { n, .. } = &self.knots {
            assert!(i < *n, "knot index {i} out of range for {n} knots");
        }
        self.knots.at(i)
    }

    /// Polynomial coefficients of every piece: piece `i` is
    /// `c[0] + c[1] x + c[2] x^2 + c[3] x^3` with `x = t - knot(i)`.
    pub fn pieces(&self) -> &[[f64; 4]] {
        &self.pieces
    }

    /// `s(t)`.
    pub fn value(&self, t: f64) -> f64 {
        let (c, x) = self.locate(t);
        ((c[3] * x + c[2]) * x + c[1]) * x + c[0]
    }

    /// `s'(t)`.
    pub fn derivative(&self, t: f64) -> f64 {
        let (c, x) = self.locate(t);
        (3.0 * c[3] * x + 2.0 * c[2]) * x + c[1]
    }

    /// `s''(t)`.
    pub fn second_derivative(&self, t: f64) -> f64 {
        let (c, x) = self.locate(t);
        6.0 * c[3] * x + 2.0 * c[2]
    }

    /// `(s(t), s'(t))` with one piece lookup.
    pub fn value_and_derivative(&self, t: f64) -> (f64, f64) {
        let (c, x) = self.locate(t);
        let value = ((c[3] * x + c[2]) * x + c[1]) * x + c[0];
        let slope = (3.0 * c[3] * x + 2.0 * c[2]) * x + c[1];
        (value, slope)
    }

    /// The piece that covers `t` (the end pieces cover everything outside the
    /// knots) and the local abscissa `t - t_i`.
    #[inline]
    fn locate(&self, t: f64) -> (&[f64; 4], f64) {
        let (i, x) = self.knots.locate(t, self.pieces.len() - 1);
        (&self.pieces[i], x)
    }
}

impl Knots {
    /// The knot `t_i` (`i` below the number of knots).
    fn at(&self, i: usize) -> f64 {
        match self {
            Knots::Uniform {
                t0, t_end, h, n, ..
            } => {
                if i + 1 == *n {
                    *t_end
                } else {
                    t0 + h * i as f64
                }
            }
            Knots::General(t) => t[i],
        }
    }

    /// The index `i <= last` of the piece that covers `t` and the local
    /// abscissa `t - t_i`.
    #[inline]
    fn locate(&self, t: f64, last: usize) -> (usize, f64) {
        match self {
            Knots::Uniform { t0, h, inv_h, .. } => {
                // Rounding may pick the neighbouring piece for t within an ulp
                // of a knot, where the pieces agree to round-off (C2 spline).
                let s = (t - t0) * inv_h;
                // `as usize` saturates: negative and NaN give 0, huge gives MAX.
                let i = if s > 0.0 { (s as usize).min(last) } else { 0 };
                (i, t - (t0 + h * i as f64))
            }
            Knots::General(knots) => {
                // Number of interior knots <= t, i.e. the piece index.
                let i = knots[1..=last].partition_point(|&k| k <= t);
                (i, t - knots[i])
            }
        }
    }
}

/// `N` splines on the same knots, evaluated together with one piece lookup
/// (the joint torque curves share their nodes' times). Each value is
/// bit-for-bit the one of [`CubicSpline::value`] of its spline: same piece,
/// same abscissa, same Horner form.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineBundle<const N: usize> {
    knots: Knots,
    /// Piece `i` of every spline, `pieces[i][j]` for spline `j`.
    pieces: Vec<[[f64; 4]; N]>,
}

impl<const N: usize> SplineBundle<N> {
    /// The bundle of `splines`, or `None` if their knots differ (or `N` is 0).
    pub fn new(splines: &[CubicSpline; N]) -> Option<Self> {
        let first = splines.first()?;
        if splines.iter().any(|s| s.knots != first.knots) {
            return None;
        }
        let pieces = (0..first.pieces.len())
            .map(|i| std::array::from_fn(|j| splines[j].pieces[i]))
            .collect();
        Some(Self {
            knots: first.knots.clone(),
            pieces,
        })
    }

    /// `[s_0(t), ..., s_{N-1}(t)]`.
    #[inline]
    pub fn values(&self, t: f64) -> [f64; N] {
        let (i, x) = self.knots.locate(t, self.pieces.len() - 1);
        self.pieces[i].map(|c| ((c[3] * x + c[2]) * x + c[1]) * x + c[0])
    }

    /// The times, in order, where spline `j` crosses `level` (`s_j - level`
    /// changes between negative and non-negative): each piece's cubic is
    /// sampled on [`CROSSING_GRID`] subintervals and every sign change
    /// bisected to the last bits. Two crossings within one subinterval (a
    /// touch) are missed. `j` beyond the bundle gives none.
    pub fn crossings(&self, j: usize, level: f64) -> Vec<f64> {
        let mut times = Vec::new();
        if j >= N {
            return times;
        }
        for (i, piece) in self.pieces.iter().enumerate() {
            let c = piece[j];
            let g = |x: f64| ((c[3] * x + c[2]) * x + c[1]) * x + c[0] - level;
            let (start, width) = (self.knots.at(i), self.knots.at(i + 1) - self.knots.at(i));
            // At an inner knot, the next piece's value there (the node
            // itself), so both pieces see the same sign: a node exactly at
            // the level, where this cubic may give -1e-14, is no missed
            // crossing.
            let end = self.pieces.get(i + 1).map(|next| next[j][0] - level);
            let sign_at = |k: usize, x: f64| match end {
                Some(v) if k == CROSSING_GRID => v < 0.0,
                _ => g(x) < 0.0,
            };
            let mut x0 = 0.0;
            for k in 1..=CROSSING_GRID {
                let x1 = width * k as f64 / CROSSING_GRID as f64;
                if (g(x0) < 0.0) != sign_at(k, x1) {
                    let t = start + bisect(g, x0, x1);
                    // A crossing at a knot is found by both of its pieces.
                    let near = |last: &f64| t - last <= CROSSING_SAME * t.abs().max(1.0);
                    if !times.last().is_some_and(near) {
                        times.push(t);
                    }
                }
                x0 = x1;
            }
        }
        times
    }
}

/// Crossings closer than this (relative to |t|, at least 1) are one.
const CROSSING_SAME: f64 = 1e-12;

/// Subintervals per piece of [`SplineBundle::crossings`]' search: 8 over a
/// 55.6 ms piece of the lab's curves, 7 ms each.
pub const CROSSING_GRID: usize = 8;

/// The point in `[a, b]` where `g` changes between negative and
/// non-negative (`g(a)` and `g(b)` on either side), by bisection until the
/// interval stops shrinking.
fn bisect(g: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let negative_at_a = g(a) < 0.0;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (g(m) < 0.0) == negative_at_a {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

fn check_finite(what: &'static str, xs: &[f64]) -> Result<(), SplineError> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SplineError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Piece coefficients from the knot widths `h` (all > 0) and the values `y`.
fn build_pieces(h: &[f64], y: &[f64]) -> Vec<[f64; 4]> {
    let slopes: Vec<f64> = h
        .iter()
        .zip(y.windows(2))
        .map(|(h, w)| (w[1] - w[0]) / h)
        .collect();
    let s = knot_slopes(h, &slopes);
    (0..h.len())
        .map(|i| hermite_piece(y[i], s[i], s[i + 1], slopes[i], h[i]))
        .collect()
}

/// The cubic on `[0, h]` with value `y0` and slope `s0` at 0, slope `s1` at
/// `h`, and mean slope `d` (so value `y0 + d h` at `h`).
fn hermite_piece(y0: f64, s0: f64, s1: f64, d: f64, h: f64) -> [f64; 4] {
    [
        y0,
        s0,
        (3.0 * d - 2.0 * s0 - s1) / h,
        (s0 + s1 - 2.0 * d) / (h * h),
    ]
}

/// The spline's first derivative at every knot, from the knot widths `h` and
/// the secant slopes `d` of the pieces.
fn knot_slopes(h: &[f64], d: &[f64]) -> Vec<f64> {
    match h.len() {
        // Two nodes: the straight line.
        1 => vec![d[0]; 2],
        // Three nodes: the parabola through them, whose second divided
        // difference is `c`.
        2 => {
            let c = (d[1] - d[0]) / (h[0] + h[1]);
            vec![d[0] - c * h[0], d[0] + c * h[0], d[1] + c * h[1]]
        }
        _ => not_a_knot_slopes(h, d),
    }
}

/// Slopes of the C2 cubic spline with not-a-knot ends, n >= 4 nodes.
///
/// Interior rows are the C2 conditions
/// `h_i s_{i-1} + 2 (h_{i-1} + h_i) s_i + h_{i-1} s_{i+1} = 3 (h_i d_{i-1} + h_{i-1} d_i)`;
/// the first and last rows are the not-a-knot conditions, eliminated down to
/// two unknowns each (de Boor, *A Practical Guide to Splines*, ch. IV; the same
/// rows as scipy's `CubicSpline`).
fn not_a_knot_slopes(h: &[f64], d: &[f64]) -> Vec<f64> {
    let n = h.len() + 1;
    let mut sub = vec![0.0; n];
    let mut diag = vec![0.0; n];
    let mut sup = vec![0.0; n];
    let mut rhs = vec![0.0; n];

    let w0 = h[0] + h[1];
    diag[0] = h[1];
    sup[0] = w0;
    rhs[0] = ((h[0] + 2.0 * w0) * h[1] * d[0] + h[0] * h[0] * d[1]) / w0;
    for i in 1..n - 1 {
        sub[i] = h[i];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        sup[i] = h[i - 1];
        rhs[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
    let (ha, hb) = (h[n - 3], h[n - 2]);
    let w1 = ha + hb;
    sub[n - 1] = w1;
    diag[n - 1] = ha;
    rhs[n - 1] = (hb * hb * d[n - 3] + (2.0 * w1 + hb) * ha * d[n - 2]) / w1;

    solve_tridiagonal(&sub, &diag, &sup, &mut rhs);
    rhs
}

/// Solves the tridiagonal system in place (`x` holds the right-hand side on
/// entry) by Gaussian elimination with partial pivoting, as LAPACK's `dgtsv`:
/// the not-a-knot end rows are not diagonally dominant, so the plain Thomas
/// algorithm is not safe for uneven knots. The matrix is nonsingular for
/// strictly increasing knots.
fn solve_tridiagonal(sub: &[f64], diag: &[f64], sup: &[f64], x: &mut [f64]) {
    let n = diag.len();
    // Row i of the upper-triangular factor: u0[i] on the diagonal, u1[i] and
    // u2[i] right of it (u2 fills in only where rows were swapped).
    let mut u0 = diag.to_vec();
    let mut u1 = sup.to_vec();
    let mut u2 = vec![0.0; n];
    for i in 0..n - 1 {
        let a = sub[i + 1];
        let m = if a.abs() > u0[i].abs() {
            // Pivot: row i+1 moves up to row i, and the old row i, eliminated
            // against it, becomes row i+1.
            let (o0, o1, o2) = (u0[i], u1[i], u2[i]);
            let (r1, r2) = (u0[i + 1], u1[i + 1]);
            let m = o0 / a;
            (u0[i], u1[i], u2[i]) = (a, r1, r2);
            u0[i + 1] = o1 - m * r1;
            u1[i + 1] = o2 - m * r2;
            x.swap(i, i + 1);
            m
        } else {
            let m = a / u0[i];
            u0[i + 1] -= m * u1[i];
            u1[i + 1] -= m * u2[i];
            m
        };
        x[i + 1] -= m * x[i];
    }
    for i in (0..n).rev() {
        let mut r = x[i];
        if i + 1 < n {
            r -= u1[i] * x[i + 1];
        }
        if i + 2 < n {
            r -= u2[i] * x[i + 2];
        }
        x[i] = r / u0[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative-or-absolute closeness.
    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!(close(a, b, tol), "{what}: got {a}, expected {b}");
    }

    // An arbitrary cubic and its derivatives, written out by hand.
    fn p(t: f64) -> f64 {
        3.0 - 2.0 * t + 5.0 * t * t - 7.0 * t * t * t
    }
    fn dp(t: f64) -> f64 {
        -2.0 + 10.0 * t - 21.0 * t * t
    }
    fn ddp(t: f64) -> f64 {
        10.0 - 42.0 * t
    }

    fn probe_points(a: f64, b: f64) -> Vec<f64> {
        // Inside, on the knots' neighbourhood, and outside on both sides.
        (-20..=120)
            .map(|k| a + (b - a) * k as f64 / 100.0)
            .collect()
    }

    #[test]
    fn reproduces_a_cubic_on_uniform_knots() {
        for n in [4, 5, 7, 10, 23] {
            let (t0, t1) = (-0.3, 1.7);
            let h = (t1 - t0) / (n - 1) as f64;
            let y: Vec<f64> = (0..n).map(|i| p(t0 + h * i as f64)).collect();
            let s = CubicSpline::uniform(t0, t1, &y).unwrap();
            for t in probe_points(t0, t1) {
                assert_close(s.value(t), p(t), 1e-12, "value");
                assert_close(s.derivative(t), dp(t), 1e-11, "slope");
                assert_close(s.second_derivative(t), ddp(t), 1e-9, "curvature");
            }
        }
    }

    #[test]
    fn reproduces_a_cubic_on_uneven_knots() {
        // Very uneven widths: exercises the pivoting in the solver.
        let knots = [0.0, 1e-3, 0.4, 0.401, 1.0, 3.0, 3.0005];
        let y: Vec<f64> = knots.iter().map(|&t| p(t)).collect();
        let s = CubicSpline::new(&knots, &y).unwrap();
        for t in probe_points(0.0, 3.0005) {
            assert_close(s.value(t), p(t), 1e-9, "value");
            assert_close(s.derivative(t), dp(t), 1e-8, "slope");
        }
    }

    #[test]
    fn four_nodes_give_the_interpolating_cubic() {
        let knots = [0.0, 0.25, 1.0, 1.5];
        let y: Vec<f64> = knots.iter().map(|&t| p(t)).collect();
        let s = CubicSpline::new(&knots, &y).unwrap();
        for t in probe_points(0.0, 1.5) {
            assert_close(s.value(t), p(t), 1e-12, "value");
        }
    }

    /// Third derivative of piece `i`, from four evaluations inside it: the
    /// third forward difference is exact for a cubic (up to round-off).
    fn third_derivative_in_piece(s: &CubicSpline, i: usize) -> f64 {
        let (a, b) = (s.knot(i), s.knot(i + 1));
        let d = (b - a) / 4.0;
        let f: Vec<f64> = (1..=4)
            .map(|k| s.value(a + d * k as f64 - d / 2.0))
            .collect();
        (f[3] - 3.0 * f[2] + 3.0 * f[1] - f[0]) / (d * d * d)
    }

    fn control_like_nodes() -> [f64; 10] {
        [85.0, 90.0, 120.0, 200.0, 150.0, 60.0, 10.0, 0.0, -5.0, 0.0]
    }

    #[test]
    fn not_a_knot_conditions_hold() {
        let s = CubicSpline::uniform(0.0, 0.5, &control_like_nodes()).unwrap();
        let n = s.len();
        let third: Vec<f64> = (0..n - 1)
            .map(|i| third_derivative_in_piece(&s, i))
            .collect();
        let scale = third.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        // Continuous across the second and the second-last knot ...
        assert!((third[0] - third[1]).abs() < 1e-6 * scale, "{third:?}");
        assert!(
            (third[n - 3] - third[n - 2]).abs() < 1e-6 * scale,
            "{third:?}"
        );
        // ... and not elsewhere (else this data would not test anything).
        for i in 1..n - 3 {
            assert!((third[i] - third[i + 1]).abs() > 1e-3 * scale, "{third:?}");
        }
    }

    #[test]
    fn interpolates_and_is_twice_continuously_differentiable() {
        let y = control_like_nodes();
        let s = CubicSpline::uniform(0.0, 0.5, &y).unwrap();
        for (i, &yi) in y.iter().enumerate() {
            assert_close(s.value(s.knot(i)), yi, 1e-13, "node");
        }
        // Left and right limits at each interior knot, from the pieces.
        let h = 0.5 / 9.0;
        for i in 1..s.len() - 1 {
            let l = s.pieces()[i - 1];
            let r = s.pieces()[i];
            let left = [
                l[0] + l[1] * h + l[2] * h * h + l[3] * h * h * h,
                l[1] + 2.0 * l[2] * h + 3.0 * l[3] * h * h,
                2.0 * l[2] + 6.0 * l[3] * h,
            ];
            for k in 0..3 {
                let right = r[k] * [1.0, 1.0, 2.0][k];
                assert_close(left[k], right, 1e-9, "continuity");
            }
        }
    }

    // Expected values from scipy 1.17.1:
    // python3 -c 'import numpy as np; from scipy.interpolate import CubicSpline;
    //   s = CubicSpline(np.linspace(0, 0.5, 10),
    //       [85, 90, 120, 200, 150, 60, 10, 0, -5, 0], bc_type="not-a-knot");
    //   [print(repr(p), repr(float(s(p))), repr(float(s(p, 1))))
    //    for p in [-0.05, 0.0, 0.01, 0.1, 0.123, 0.25, 0.3, 0.4444, 0.5, 0.55]]'
    const SCIPY_UNIFORM: [(f64, f64, f64); 10] = [
        (-0.05, 19.922031088972837, 2384.129525936105),
        (0.0, 85.0, 459.939883201649),
        (0.01, 88.4944414084507, 248.5864245963587),
        (0.1, 107.24048093438682, 948.6723462727591),
        (0.123, 138.4463139641704, 1695.6718865338376),
        (0.25, 102.83890845070422, -1672.408536585365),
        (0.3, 33.92802473376848, -988.5679148059094),
        (0.4444, -4.997705492637859, -51.69834965853644),
        (0.5, -8.881784197001252e-16, 283.10889728615587),
        (0.55, 27.253250601168006, 848.7802301614565),
    ];

    #[test]
    fn matches_scipy_on_uniform_knots() {
        let s = CubicSpline::uniform(0.0, 0.5, &control_like_nodes()).unwrap();
        for (t, v, dv) in SCIPY_UNIFORM {
            assert!((s.value(t) - v).abs() < 1e-10, "s({t}) = {}", s.value(t));
            assert_close(s.derivative(t), dv, 1e-12, "slope");
            let (v2, dv2) = s.value_and_derivative(t);
            assert_eq!((v2, dv2), (s.value(t), s.derivative(t)));
        }
    }

    // scipy 1.17.1: CubicSpline([0, 0.1, 0.25, 0.3, 0.6], [1, -2, 0.5, 3, -1],
    //   bc_type="not-a-knot"), printed as above at the listed points.
    const SCIPY_GENERAL: [(f64, f64, f64); 7] = [
        (-0.1, 7.949999999999996, -89.86904761904755),
        (0.05, -0.982142857142857, -29.92261904761905),
        (0.2, -1.2357142857142855, 25.845238095238106),
        (0.27, 1.4327285714285722, 49.411666666666676),
        (0.45, 9.06785714285715, 6.648809523809547),
        (0.6, -1.000000000000007, -160.86904761904782),
        (0.7, -25.557142857142892, -339.1547619047624),
    ];

    #[test]
    fn matches_scipy_on_general_knots() {
        let s =
            CubicSpline::new(&[0.0, 0.1, 0.25, 0.3, 0.6], &[1.0, -2.0, 0.5, 3.0, -1.0]).unwrap();
        for (t, v, dv) in SCIPY_GENERAL {
            assert_close(s.value(t), v, 1e-12, "value");
            assert_close(s.derivative(t), dv, 1e-12, "slope");
        }
    }

    #[test]
    fn three_nodes_give_the_parabola_and_two_the_line() {
        // scipy 1.17.1: CubicSpline([0, 1, 3], [1, 4, 2], bc_type="not-a-knot").
        let s = CubicSpline::new(&[0.0, 1.0, 3.0], &[1.0, 4.0, 2.0]).unwrap();
        for (t, v, dv) in [
            (-1.0, -4.666666666666668, 7.000000000000002),
            (0.5, 2.8333333333333335, 3.0),
            (2.0, 4.333333333333333, -1.0),
            (4.0, -3.0, -6.333333333333334),
        ] {
            assert_close(s.value(t), v, 1e-12, "value");
            assert_close(s.derivative(t), dv, 1e-12, "slope");
        }
        // By hand: the parabola through (0,1), (1,4), (3,2) is
        // 1 + 3 t - (4/3) t (t - 1).
        for t in [-2.0, 0.3, 1.5, 2.9, 5.0] {
            let expected = 1.0 + 3.0 * t - 4.0 / 3.0 * t * (t - 1.0);
            assert_close(s.value(t), expected, 1e-12, "parabola");
            assert_close(
                s.second_derivative(t),
                -8.0 / 3.0,
                1e-12,
                "parabola curvature",
            );
        }
        // scipy 1.17.1: CubicSpline([0, 2], [1, 5], bc_type="not-a-knot").
        let s = CubicSpline::uniform(0.0, 2.0, &[1.0, 5.0]).unwrap();
        for (t, v) in [(-1.0, -1.0), (0.5, 2.0), (3.0, 7.0)] {
            assert_close(s.value(t), v, 1e-14, "line");
            assert_close(s.derivative(t), 2.0, 1e-14, "line slope");
        }
    }

    #[test]
    fn uniform_and_general_constructors_agree() {
        let y = control_like_nodes();
        let u = CubicSpline::uniform(0.0, 0.5, &y).unwrap();
        let knots: Vec<f64> = (0..10).map(|i| 0.5 * i as f64 / 9.0).collect();
        let g = CubicSpline::new(&knots, &y).unwrap();
        for t in probe_points(0.0, 0.5) {
            assert_close(u.value(t), g.value(t), 1e-11, "value");
            assert_close(u.derivative(t), g.derivative(t), 1e-11, "slope");
        }
        assert_eq!(u.t0(), 0.0);
        assert_eq!(u.t_end(), 0.5);
        assert_eq!(u.knot(9), 0.5);
        assert_eq!(u.len(), 10);
    }

    #[test]
    fn constant_nodes_give_a_constant() {
        let s = CubicSpline::uniform(0.0, 0.5, &[42.5; 10]).unwrap();
        for t in probe_points(0.0, 0.5) {
            assert_eq!(s.value(t), 42.5);
            assert_eq!(s.derivative(t), 0.0);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        use SplineError::*;
        assert_eq!(
            CubicSpline::uniform(0.0, 1.0, &[]),
            Err(TooFewNodes { found: 0 })
        );
        assert_eq!(
            CubicSpline::uniform(0.0, 1.0, &[1.0]),
            Err(TooFewNodes { found: 1 })
        );
        assert_eq!(
            CubicSpline::uniform(1.0, 1.0, &[1.0, 2.0]),
            Err(BadSpan {
                t0: 1.0,
                t_end: 1.0
            })
        );
        assert_eq!(
            CubicSpline::uniform(1.0, 0.0, &[1.0, 2.0]),
            Err(BadSpan {
                t0: 1.0,
                t_end: 0.0
            })
        );
        assert!(matches!(
            CubicSpline::uniform(f64::NAN, 1.0, &[1.0, 2.0]),
            Err(BadSpan { .. })
        ));
        assert!(matches!(
            CubicSpline::uniform(0.0, f64::INFINITY, &[1.0, 2.0]),
            Err(BadSpan { .. })
        ));
        assert_eq!(
            CubicSpline::uniform(0.5, 0.0, &[1.0; 10])
                .unwrap_err()
                .to_string(),
            "the spline span [0.5, 0] must have t_end > t0 (both finite)"
        );
        assert_eq!(
            CubicSpline::uniform(0.0, 1.0, &[1.0, 2.0, f64::NAN]),
            Err(NonFinite {
                what: "node value",
                index: 2
            })
        );
        assert_eq!(
            CubicSpline::new(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0]),
            Err(NotIncreasing { index: 2 })
        );
        assert_eq!(
            CubicSpline::new(&[0.0, 1.0], &[1.0, 2.0, 3.0]),
            Err(LengthMismatch {
                knots: 2,
                values: 3
            })
        );
        assert_eq!(
            CubicSpline::new(&[0.0, f64::INFINITY], &[1.0, 2.0]),
            Err(NonFinite {
                what: "knot",
                index: 1
            })
        );
        assert!(matches!(
            CubicSpline::uniform(-1e308, 1e308, &[1.0; 3]),
            Err(BadSpan { .. })
        ));
        assert!(matches!(
            CubicSpline::new(&[-1e308, 1e308], &[1.0; 2]),
            Err(BadSpan { .. })
        ));
        let message = CubicSpline::new(&[0.0, 2.0, 1.0], &[1.0, 2.0, 3.0])
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("knot 2 is not greater than knot 1"),
            "{message}"
        );
    }

    #[test]
    fn odd_times_do_not_panic() {
        let s = CubicSpline::uniform(0.0, 0.5, &control_like_nodes()).unwrap();
        assert!(s.value(f64::NAN).is_nan());
        assert!(!s.value(f64::INFINITY).is_finite());
        let g = CubicSpline::new(&[0.0, 0.1, 0.25, 0.3, 0.6], &[1.0; 5]).unwrap();
        assert!(g.value(f64::NAN).is_nan());
        assert_eq!(g.value(-1e300), 1.0);
    }

    #[test]
    fn a_bundle_gives_each_splines_values_bit_for_bit() {
        let nodes = control_like_nodes();
        let reversed: Vec<f64> = nodes.iter().rev().map(|x| 2.0 * x - 1.0).collect();
        let uniform = [
            CubicSpline::uniform(0.0, 0.5, &nodes).unwrap(),
            CubicSpline::uniform(0.0, 0.5, &reversed).unwrap(),
        ];
        let knots = [0.0, 0.1, 0.25, 0.3, 0.6];
        let general = [
            CubicSpline::new(&knots, &nodes[..5]).unwrap(),
            CubicSpline::new(&knots, &reversed[..5]).unwrap(),
        ];
        for splines in [&uniform, &general] {
            let bundle = SplineBundle::new(splines).unwrap();
            for t in probe_points(-0.1, 0.7).into_iter().chain([f64::NAN]) {
                let v = bundle.values(t);
                for (j, s) in splines.iter().enumerate() {
                    assert_eq!(v[j].to_bits(), s.value(t).to_bits(), "t = {t}, spline {j}");
                }
            }
        }
        // Different knots cannot share a lookup.
        let mixed = [uniform[0].clone(), general[0].clone()];
        assert!(SplineBundle::new(&mixed).is_none());
        let longer = CubicSpline::uniform(0.0, 0.6, &nodes).unwrap();
        assert!(SplineBundle::new(&[uniform[0].clone(), longer]).is_none());
    }

    /// The crossings of a level are where a brute-force scan of the values
    /// (200 000 points, independent of the pieces) sees the sign change,
    /// each within a scan step and at the level to round-off; a bundle index
    /// beyond it has none.
    #[test]
    fn crossings_are_where_the_values_change_sign() {
        let nodes = control_like_nodes();
        let knots = [0.0, 0.1, 0.25, 0.3, 0.6];
        let uniform = [CubicSpline::uniform(0.0, 0.5, &nodes).unwrap()];
        let general = [CubicSpline::new(&knots, &nodes[..5]).unwrap()];
        // Nodes on a bound (as the optimizer leaves them): the curve rises
        // through the bound at a node, where the two pieces' cubics differ
        // in the last bits.
        let bound = [
            300.0, 400.0, 470.0, 470.0, 470.0, 470.0, 470.0, 470.0, 400.0, 300.0,
        ];
        let plateau = [CubicSpline::uniform(0.0, 0.5, &bound).unwrap()];
        for splines in [&uniform, &general, &plateau] {
            let bundle = SplineBundle::new(splines).unwrap();
            let (t0, t1) = (splines[0].t0(), splines[0].t_end());
            let scale = nodes.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            for level in [0.0, 0.3 * scale, -0.2 * scale, 470.0] {
                let found = bundle.crossings(0, level);
                let n = 200_000;
                let step = (t1 - t0) / n as f64;
                let mut scanned = Vec::new();
                let mut before = bundle.values(t0)[0] - level < 0.0;
                for k in 1..=n {
                    let t = t0 + step * k as f64;
                    let now = bundle.values(t)[0] - level < 0.0;
                    // A touch (down and up within a scan step) is one.
                    let touch = scanned.last().is_some_and(|&l| t - l <= 1.5 * step);
                    if now != before && !touch {
                        scanned.push(t);
                    }
                    before = now;
                }
                assert_eq!(
                    found.len(),
                    scanned.len(),
                    "level {level}: {found:?} vs {scanned:?}"
                );
                for (f, s) in found.iter().zip(&scanned) {
                    assert!((f - s).abs() <= step * 1.01, "level {level}: {f} vs {s}");
                    let v = bundle.values(*f)[0] - level;
                    assert!(v.abs() < 1e-9 * scale, "level {level}: {v} at {f}");
                }
            }
            assert!(bundle.crossings(1, 0.0).is_empty());
        }
    }

    /// A curve rising through a level exactly at a node crosses it there,
    /// however the neighbouring pieces' cubics round at the knot (over 500
    /// pseudo-random node sets; some round below the node).
    #[test]
    fn a_crossing_exactly_at_a_node_is_found() {
        let mut state = 12345_u64;
        let mut random = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut rounded_below = 0;
        for _ in 0..2000 {
            let at = 1 + (random() * 8.0) as usize;
            let level = 100.0 + 500.0 * random();
            let mut nodes = [0.0; 10];
            for (k, v) in nodes.iter_mut().enumerate() {
                // Rising steadily through the level, exactly at node `at`.
                *v = if k == at {
                    level
                } else {
                    level + 40.0 * (k as f64 - at as f64) + 10.0 * (random() - 0.5)
                };
            }
            let spline = CubicSpline::uniform(0.0, 0.5, &nodes).unwrap();
            let c = spline.pieces()[at - 1];
            let w = spline.knot(at) - spline.knot(at - 1);
            rounded_below += usize::from(((c[3] * w + c[2]) * w + c[1]) * w + c[0] < level);
            let bundle = SplineBundle::new(std::array::from_ref(&spline)).unwrap();
            let found = bundle.crossings(0, level);
            let knot = spline.knot(at);
            assert!(
                found.iter().any(|t| (t - knot).abs() < 1e-9),
                "{nodes:?}: {found:?}"
            );
        }
        // The case this guards: the left piece's cubic below the node.
        assert!(rounded_below > 0);
    }
}
