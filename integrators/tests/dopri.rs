//! DoPri5: order 5 with fixed steps, dense output of order 4 (error O(h^5)), and
//! adaptive accuracy on the Arenstorf orbit (periodic, so the exact end value is y0).

use integrators::dopri::{DoPri5, DoPriConfig};
use integrators::{Method, OdeProblem, Options, Output, Stepper, solve_ivp};
use nalgebra::{Const, DVector, Dyn, SVector, Vector2};

/// y1' = -y2 + y1 (1 - r^2), y2' = y1 + y2 (1 - r^2), exact solution (cos t, sin t).
struct Circle;

impl OdeProblem<Const<2>> for Circle {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        let g = 1.0 - y[0] * y[0] - y[1] * y[1];
        dy[0] = -y[1] + y[0] * g;
        dy[1] = y[0] + y[1] * g;
    }
}

fn exact(t: f64) -> Vector2<f64> {
    Vector2::new(t.cos(), t.sin())
}

fn slope(h: &[f64], err: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

const T_END: f64 = 2.0;

/// y1' = cos(t) y1, y2' = -y2^2 with exact solution (exp(sin t), 1/(1 + t)).
/// (On Circle the phase error of DoPri5 happens to cancel to 6th order.)
struct Smooth;

impl OdeProblem<Const<2>> for Smooth {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        dy[0] = t.cos() * y[0];
        dy[1] = -y[1] * y[1];
    }
}

fn smooth_exact(t: f64) -> Vector2<f64> {
    Vector2::new(t.sin().exp(), 1.0 / (1.0 + t))
}

fn fixed_run(steps: usize) -> (f64, f64) {
    let h = T_END / steps as f64;
    let config = DoPriConfig {
        fixed_step: Some(h),
        ..Default::default()
    };
    let options = Options::with_tol(1e-6, 1e-6);
    let mut p = Smooth;
    let mut s =
        DoPri5::with_config(&mut p, 0.0, smooth_exact(0.0), T_END, &options, config).unwrap();
    let mut dense_err: f64 = 0.0;
    let mut out = Vector2::zeros();
    while s.t() != T_END {
        s.step(&mut p).unwrap();
        for theta in [0.3, 0.5, 0.8] {
            let t = s.t_prev() + theta * (s.t() - s.t_prev());
            s.dense_into(t, &mut out);
            dense_err = dense_err.max((out - smooth_exact(t)).norm());
        }
    }
    assert_eq!(s.stats().accepted_steps, steps);
    ((s.y() - smooth_exact(T_END)).norm(), dense_err)
}

#[test]
fn fixed_step_order_is_five_and_dense_error_order_five() {
    // Above h = 0.05 the 6th-order term still shows; below 0.0125 roundoff starts.
    let steps = [40, 57, 80, 113, 160];
    let h: Vec<f64> = steps.iter().map(|&n| T_END / n as f64).collect();
    let (end, dense): (Vec<f64>, Vec<f64>) = steps.iter().map(|&n| fixed_run(n)).unzip();
    println!("h {h:?}\nend errors {end:?}\ndense errors {dense:?}");
    let p = slope(&h, &end);
    assert!((p - 5.0).abs() < 0.3, "observed order {p}");
    // A 4th-order continuous extension: local interpolation error O(h^5).
    let q = slope(&h, &dense);
    assert!((q - 5.0).abs() < 0.3, "observed dense-output order {q}");
}

/// The restricted three-body problem (Hairer, Norsett & Wanner I, II.0): the Arenstorf
/// orbit is periodic with period T, so y(T) = y0.
struct Arenstorf;

const MU: f64 = 0.012277471;
const PERIOD: f64 = 17.065_216_560_157_962_558_891_720_624_9;

impl OdeProblem<Const<4>> for Arenstorf {
    fn dim(&self) -> Const<4> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &SVector<f64, 4>, dy: &mut SVector<f64, 4>) {
        let mup = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mup).powi(2) + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mup * (y[0] + MU) / d1 - MU * (y[0] - mup) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - MU * y[1] / d2;
    }
}

#[test]
fn arenstorf_orbit_closes() {
    let y0 = SVector::<f64, 4>::new(0.994, 0.0, 0.0, -2.001_585_106_379_082_5);
    let options = Options::with_tol(1e-10, 1e-10);
    let sol = solve_ivp(
        Method::DoPri5,
        &mut Arenstorf,
        0.0,
        y0,
        PERIOD,
        &options,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    let (_, y) = sol.last().unwrap();
    let err = (y - y0).norm();
    println!("error {err:e}, {:?}", sol.stats);
    assert!(err < 1e-5, "orbit does not close: {err:e}");
    // The FSAL scheme costs 6 evaluations per step (plus 2 to start).
    assert_eq!(sol.stats.rhs_evals, 6 * sol.stats.steps() + 2);
}

#[test]
fn adaptive_error_follows_the_tolerance() {
    let mut errs = Vec::new();
    for rtol in [1e-4, 1e-6, 1e-8] {
        let options = Options::with_tol(rtol, rtol);
        let sol = solve_ivp(
            Method::DoPri5,
            &mut Circle,
            0.0,
            exact(0.0),
            10.0,
            &options,
            Output::Steps,
            &mut [],
        )
        .unwrap();
        let (t, y) = sol.last().unwrap();
        assert_eq!(t, 10.0);
        let err = (y - exact(10.0)).norm();
        assert!(err < 100.0 * rtol, "rtol {rtol}: error {err:e}");
        errs.push(err);
    }
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
}

#[test]
fn dense_segment_matches_dense_into() {
    let options = Options::with_tol(1e-6, 1e-8);
    let mut p = Circle;
    let mut s = DoPri5::new(&mut p, 0.0, exact(0.0), T_END, &options).unwrap();
    let (mut a, mut b) = (Vector2::zeros(), Vector2::zeros());
    for _ in 0..5 {
        s.step(&mut p).unwrap();
        let seg = s.dense_segment();
        for k in 0..=4 {
            let t = s.t_prev() + (s.t() - s.t_prev()) * k as f64 / 4.0;
            s.dense_into(t, &mut a);
            seg.eval_into(t, &mut b);
            assert!((a - b).norm() < 1e-14, "{a} vs {b}");
        }
        // Both ends interpolate the step's end points.
        seg.eval_into(s.t(), &mut b);
        assert!((b - s.y()).norm() < 1e-15);
    }
}

/// Circle with run-time size.
struct CircleDyn;

impl OdeProblem<Dyn> for CircleDyn {
    fn dim(&self) -> Dyn {
        Dyn(2)
    }
    fn rhs(&mut self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let g = 1.0 - y[0] * y[0] - y[1] * y[1];
        dy[0] = -y[1] + y[0] * g;
        dy[1] = y[0] + y[1] * g;
    }
}

#[test]
fn dynamic_size_solves_exactly_like_fixed_size() {
    let options = Options::with_tol(1e-8, 1e-8);
    let fixed = solve_ivp(
        Method::DoPri5,
        &mut Circle,
        0.0,
        exact(0.0),
        5.0,
        &options,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    let dynamic = solve_ivp(
        Method::DoPri5,
        &mut CircleDyn,
        0.0,
        DVector::from_column_slice(&[1.0, 0.0]),
        5.0,
        &options,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    assert_eq!(fixed.stats, dynamic.stats);
    assert_eq!(fixed.t, dynamic.t);
    for (a, b) in fixed.y.iter().zip(&dynamic.y) {
        assert_eq!(a.as_slice(), b.as_slice());
    }
}
