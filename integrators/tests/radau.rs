//! Radau5: order of convergence with fixed steps, dense-output order, the dynamic-size
//! path against the fixed-size one, and the driver's output modes.

use integrators::radau::{Radau5, RadauConfig};
use integrators::testset::{self, Robertson};
use integrators::{Method, OdeProblem, Options, Output, Status, Stepper, solve, solve_ivp};
use nalgebra::{Const, DMatrix, DVector, Dyn, OMatrix, SVector, Vector2};

/// y1' = -y2 + y1 (1 - r^2), y2' = y1 + y2 (1 - r^2): nonlinear, with exact solution
/// (cos t, sin t) from (1, 0). No analytic Jacobian (the finite-difference path).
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

/// Least-squares slope of log(err) against log(h).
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

/// Fixed-step Radau5 on Circle with `steps` steps: (error at T_END, max dense-output
/// error at the middle of each step).
fn fixed_run(steps: usize) -> (f64, f64) {
    let h = T_END / steps as f64;
    let config = RadauConfig {
        fixed_step: Some(h),
        max_newton_iterations: 30,
        ..Default::default()
    };
    let options = Options::with_tol(1e-13, 1e-13);
    let mut p = Circle;
    let mut s = Radau5::with_config(&mut p, 0.0, exact(0.0), T_END, &options, config).unwrap();
    let mut dense_err: f64 = 0.0;
    let mut out = Vector2::zeros();
    while s.t() != T_END {
        s.step(&mut p).unwrap();
        let tm = 0.5 * (s.t_prev() + s.t());
        s.dense_into(tm, &mut out);
        dense_err = dense_err.max((out - exact(tm)).norm());
    }
    assert_eq!(s.stats().accepted_steps, steps);
    ((s.y() - exact(T_END)).norm(), dense_err)
}

#[test]
fn fixed_step_order_is_five_and_dense_output_order_four() {
    let steps = [10, 14, 20, 28, 40];
    let h: Vec<f64> = steps.iter().map(|&n| T_END / n as f64).collect();
    let (end, dense): (Vec<f64>, Vec<f64>) = steps.iter().map(|&n| fixed_run(n)).unzip();
    println!("h {h:?}\nend errors {end:?}\ndense errors {dense:?}");
    let p = slope(&h, &end);
    assert!((p - 5.0).abs() < 0.3, "observed order {p}");
    // The collocation polynomial has the stage order 3: its error is O(h^4).
    let q = slope(&h, &dense);
    assert!((q - 4.0).abs() < 0.3, "observed dense-output order {q}");
}

/// Robertson with run-time size.
struct RobertsonDyn;

impl OdeProblem<Dyn> for RobertsonDyn {
    fn dim(&self) -> Dyn {
        Dyn(3)
    }
    fn rhs(&mut self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let mut f = SVector::<f64, 3>::zeros();
        Robertson.rhs(
            t,
            &SVector::<f64, 3>::from_column_slice(y.as_slice()),
            &mut f,
        );
        dy.copy_from_slice(f.as_slice());
    }
    fn jacobian(&mut self, t: f64, y: &DVector<f64>, jac: &mut DMatrix<f64>) -> bool {
        let mut j = OMatrix::<f64, Const<3>, Const<3>>::zeros();
        Robertson.jacobian(
            t,
            &SVector::<f64, 3>::from_column_slice(y.as_slice()),
            &mut j,
        );
        jac.copy_from_slice(j.as_slice());
        true
    }
}

#[test]
fn dynamic_size_solves_exactly_like_fixed_size() {
    let (mut p, spec) = testset::rober();
    let options = Options::with_tol(spec.rtol, spec.atol);
    let fixed = solve(
        Radau5::new(&mut p, spec.t0, spec.y0_vector(), spec.t_end, &options).unwrap(),
        &mut p,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    let mut pd = RobertsonDyn;
    let y0 = DVector::from_column_slice(&spec.y0);
    let dynamic = solve(
        Radau5::new(&mut pd, spec.t0, y0, spec.t_end, &options).unwrap(),
        &mut pd,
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

#[test]
fn output_modes_record_what_was_asked() {
    let options = Options::with_tol(1e-8, 1e-10);
    let mut p = Circle;
    // Every step, from t0 to t_end.
    let steps = solve_ivp(
        Method::Radau5,
        &mut p,
        0.0,
        exact(0.0),
        T_END,
        &options,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    assert_eq!(steps.status, Status::Finished);
    assert_eq!(steps.t.len(), steps.stats.accepted_steps + 1);
    assert_eq!(steps.t[0], 0.0);
    assert_eq!(*steps.t.last().unwrap(), T_END);
    assert!(steps.t.windows(2).all(|w| w[1] > w[0]));
    for (t, y) in steps.t.iter().zip(&steps.y) {
        assert!((y - exact(*t)).norm() < 1e-6, "t = {t}");
    }
    // Requested times, interpolated.
    let times: Vec<f64> = (0..=20).map(|k| k as f64 * 0.1).collect();
    let at = solve_ivp(
        Method::Radau5,
        &mut p,
        0.0,
        exact(0.0),
        T_END,
        &options,
        Output::Times(times.clone()),
        &mut [],
    )
    .unwrap();
    assert_eq!(at.t, times);
    for (t, y) in at.t.iter().zip(&at.y) {
        assert!(
            (y - exact(*t)).norm() < 1e-6,
            "t = {t}: {}",
            (y - exact(*t)).norm()
        );
    }
    // Dense: the solution anywhere afterwards.
    let dense = solve_ivp(
        Method::Radau5,
        &mut p,
        0.0,
        exact(0.0),
        T_END,
        &options,
        Output::Dense,
        &mut [],
    )
    .unwrap();
    assert_eq!(dense.dense.len(), dense.stats.accepted_steps);
    for k in 0..=200 {
        let t = k as f64 * 0.01;
        let y = dense.sample(t).expect("inside the span");
        assert!((y - exact(t)).norm() < 1e-6, "t = {t}");
    }
    assert!(dense.sample(2.5).is_none());
}

#[test]
fn backward_integration_works() {
    let options = Options::with_tol(1e-8, 1e-10);
    let mut p = Circle;
    let sol = solve_ivp(
        Method::Radau5,
        &mut p,
        T_END,
        exact(T_END),
        0.0,
        &options,
        Output::Steps,
        &mut [],
    )
    .unwrap();
    let (t, y) = sol.last().unwrap();
    assert_eq!(t, 0.0);
    assert!((y - exact(0.0)).norm() < 1e-6);
    assert!(sol.t.windows(2).all(|w| w[1] < w[0]));
}

#[test]
fn dense_segment_matches_dense_into() {
    let options = Options::with_tol(1e-6, 1e-8);
    let mut p = Circle;
    let mut s = Radau5::new(&mut p, 0.0, exact(0.0), T_END, &options).unwrap();
    let mut a = Vector2::zeros();
    let mut b = Vector2::zeros();
    for _ in 0..5 {
        s.step(&mut p).unwrap();
        let seg = s.dense_segment();
        for k in 0..=4 {
            let t = s.t_prev() + (s.t() - s.t_prev()) * k as f64 / 4.0;
            s.dense_into(t, &mut a);
            seg.eval_into(t, &mut b);
            assert!((a - b).norm() < 1e-14, "{a} vs {b}");
        }
        assert!((seg.coeffs[0] - s.y()).norm() == 0.0);
    }
}

/// y' = (y + 1) |sin(3 t)| with kinks (of f in t) at k pi / 3, and the
/// solution y = (y0 + 1) exp(integral of |sin 3s|) - 1, written out.
struct KinkedGrowth;

impl OdeProblem<Const<1>> for KinkedGrowth {
    fn dim(&self) -> Const<1> {
        Const
    }
    fn rhs(&mut self, t: f64, y: &SVector<f64, 1>, dy: &mut SVector<f64, 1>) {
        dy[0] = (y[0] + 1.0) * (3.0 * t).sin().abs();
    }
}

/// The integral of |sin 3s| over [0, t]: 2/3 per half period pi/3.
fn kinked_integral(t: f64) -> f64 {
    let period = std::f64::consts::PI / 3.0;
    let k = (t / period).floor();
    let rest = t - k * period;
    k * 2.0 / 3.0 + (1.0 - (3.0 * rest).cos()) / 3.0
}

/// Steps that end on the kinks (CVODE's tstop, LSODE's tcrit): every
/// breakpoint inside the span is a step end, the end point is as accurate,
/// and the steps that crossed the kinks and were rejected are gone.
#[test]
fn breakpoints_are_step_ends_and_save_the_rejected_steps_at_kinks() {
    let t_end = 3.0;
    let kinks: Vec<f64> = (1..=2)
        .map(|k| f64::from(k) * std::f64::consts::PI / 3.0)
        .collect();
    let exact = kinked_integral(t_end).exp() - 1.0;
    let options = Options::with_tol(1e-8, 1e-10);
    let run = |breakpoints: &[f64], keep_step_low: f64| {
        let config = RadauConfig {
            // One outside the span, ignored.
            breakpoints: breakpoints.iter().copied().chain([7.0]).collect(),
            keep_step_low,
            ..RadauConfig::default()
        };
        let mut p = KinkedGrowth;
        let y0 = SVector::<f64, 1>::zeros();
        let mut s = Radau5::with_config(&mut p, 0.0, y0, t_end, &options, config).unwrap();
        let mut ends = Vec::new();
        while s.t() != t_end {
            s.step(&mut p).unwrap();
            ends.push(s.t());
        }
        let error = (s.y()[0] - exact).abs() / exact;
        (ends, error, s.stats().rejected_steps, s.stats().rhs_evals)
    };
    let (plain_ends, plain_error, plain_rejected, plain_f) = run(&[], 1.0);
    let (ends, error, rejected, f) = run(&kinks, 1.0);
    for k in &kinks {
        assert!(ends.contains(k), "{k} not a step end: {ends:?}");
        assert!(!plain_ends.contains(k));
    }
    // Also when a kept step (its LU reused) may be longer than the
    // proposed one (keep_step_low < 1).
    let (kept_ends, ..) = run(&kinks, 0.5);
    for k in &kinks {
        assert!(kept_ends.contains(k), "{k} not a step end: {kept_ends:?}");
    }
    assert!(plain_error < 1e-6 && error < 1e-6, "{plain_error} {error}");
    println!("rejected {plain_rejected} -> {rejected}, f {plain_f} -> {f}");
    assert!(rejected < plain_rejected, "{plain_rejected} -> {rejected}");
}
