//! Tests of the variable-order NDF/BDF stepper: the IVP test set at rtol = 1e-6
//! against the vendored reference values, order of convergence at fixed step
//! and order, dense output, failure paths, fixed-size and dynamic sizes.

use integrators::bdf::{BdfConfig, MAX_ORDER};
use integrators::testset::{self, Robertson, Spec};
use integrators::{Bdf, FailureKind, OdeProblem, Options, Stats, Stepper};
use nalgebra::{Const, DMatrix, DVector, Dyn, OMatrix, OVector, SVector};

/// Reference end values read from the vendored test-set file.
fn json_reference(id: &str) -> Vec<f64> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ivp-test-set.json");
    let text = std::fs::read_to_string(path).expect("vendored test set");
    let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let problem = json["problems"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .unwrap_or_else(|| panic!("{id} in the test set"));
    problem["reference"]["y"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// Steps the stepper to `t_end`.
fn run<const N: usize, P: OdeProblem<Const<N>>>(
    problem: &mut P,
    spec: &Spec<N>,
    rtol: f64,
) -> (SVector<f64, N>, Stats) {
    let options = Options::with_tol(rtol, spec.atol);
    let mut bdf = Bdf::new(
        problem,
        spec.t0,
        SVector::from(spec.y0),
        spec.t_end,
        &options,
    )
    .unwrap();
    while bdf.t() != spec.t_end {
        bdf.step(problem)
            .unwrap_or_else(|e| panic!("{}: {e} at t = {}", spec.id, bdf.t()));
    }
    (*bdf.y(), *bdf.stats())
}

/// Solves a test-set problem at rtol = 1e-6 and checks the digits against the JSON reference.
fn check_digits<const N: usize, P: OdeProblem<Const<N>>>(
    (mut problem, mut spec): (P, Spec<N>),
    floor: f64,
) {
    let reference = json_reference(spec.id);
    assert_eq!(reference.len(), N);
    spec.reference.copy_from_slice(&reference);
    let rtol = 1e-6;
    let (y, stats) = run(&mut problem, &spec, rtol);
    let digits = spec.digits(y.as_slice(), rtol, spec.atol);
    println!("{}: {digits:.2} digits, {stats:?}", spec.id);
    assert!(digits >= floor, "{}: {digits:.2} digits < {floor}", spec.id);
    assert!(
        stats.lu_decompositions < stats.accepted_steps / 2,
        "Newton matrices are reused"
    );
    assert!(
        stats.jacobian_evals < stats.lu_decompositions,
        "Jacobians are reused"
    );
}

// Floors: the digits diffsol 0.19's BDF reaches at rtol = 1e-6 (integrators.md,
// published to one decimal). At one tolerance the end-point digits of a BDF
// move by +-0.5 with any change of the step sequence; over tolerance scales
// 0.5 .. 2 (seven points, rtol and atol scaled together) the mean on vdpolm is
// 5.42, the minimum 4.99 (this code reaches 5.52 at rtol = 1e-6).
#[test]
fn robertson_to_1e11() {
    check_digits(testset::rober(), 6.6);
}

#[test]
fn robertson_to_1e5() {
    // Not in integrators.md; diffsol 0.19 reaches 5.3 in the side-by-side run
    // (BENCHMARKS.md), this code 7.0 (the span ends in the middle of the
    // y1 -> y3 transfer).
    check_digits(testset::rober1e5(), 5.3);
}

#[test]
fn van_der_pol_mu_1000() {
    check_digits(testset::vdpolm(), 5.0);
}

#[test]
fn van_der_pol_eps_1e_6() {
    check_digits(testset::vdpol(), 5.0);
}

#[test]
fn hires() {
    check_digits(testset::hires(), 5.1);
}

#[test]
fn oregonator() {
    check_digits(testset::orego(), 4.6);
}

#[test]
fn e5() {
    // E5 has no diffsol number. Its end values are y1 = 1.2e-291, y2, y3 = 8.9e-23
    // and y4 = 0 with atol = 1.7e-24: y1 lies 267 decades below atol, so no
    // tolerance-controlled code resolves it relative to itself and the plain scd
    // is meaningless. We score it by mescd (mixing scale atol/rtol = 1.7e-18, as
    // for Robertson) and ask for 4 digits: y2, y3 sit 50x above atol, so their
    // errors are rtol-controlled; this code reaches 7.1 (9.3 with CVODE's error
    // biases, 6.7 with earlier defaults), and we ask for 5
    // (one digit short of rtol, as a global error over ~1200 steps may be).
    check_digits(testset::e5(), 5.0);
}

/// Solves at `rtol` with atol in the test set's ratio atol / rtol (as the
/// work-precision tables do) and returns the digits against the JSON reference.
fn digits_at<const N: usize, P: OdeProblem<Const<N>> + Clone>(
    (problem, mut spec): (P, Spec<N>),
    rtol: f64,
) -> f64 {
    spec.reference.copy_from_slice(&json_reference(spec.id));
    let atol = spec.atol * rtol / spec.rtol;
    let options = Options::with_tol(rtol, atol);
    let mut p = problem.clone();
    let mut bdf = Bdf::new(
        &mut p,
        spec.t0,
        SVector::from(spec.y0),
        spec.t_end,
        &options,
    )
    .unwrap();
    while bdf.t() != spec.t_end {
        if let Err(e) = bdf.step(&mut p) {
            panic!("{} at rtol {rtol:e}: {e} at t = {}", spec.id, bdf.t());
        }
    }
    spec.digits(bdf.y().as_slice(), rtol, atol)
}

/// Loose tolerances: Robertson and E5 at rtol = 1e-3 and 1e-4 within one digit
/// of what the tolerance asks (-log10 rtol). Both once failed here: a stale
/// Jacobian passed for converged left y_n off the slow manifold (E5: every
/// later error test failed) or drove y1 negative (Robertson: the ODE then
/// blows up, y1' ~ -4.8e-4 y1^2).
#[test]
fn robertson_and_e5_at_loose_tolerances() {
    for rtol in [1e-3_f64, 1e-4] {
        let floor = -rtol.log10() - 1.0;
        for (id, digits) in [
            ("rober", digits_at(testset::rober(), rtol)),
            ("rober1e5", digits_at(testset::rober1e5(), rtol)),
            ("e5", digits_at(testset::e5(), rtol)),
        ] {
            println!("{id} rtol {rtol:e}: {digits:.2} digits");
            assert!(
                digits >= floor,
                "{id} rtol {rtol:e}: {digits:.2} digits < {floor}"
            );
        }
    }
}

/// With `non_negative` (CVODE's y >= 0 constraints), E5 and Robertson stay
/// non-negative at every step and within one digit of the tolerance at loose
/// tolerances rtol = 1e-3 x 0.3 .. 10, where, without it, E5's y2, y3 (far below
/// atol) can turn negative and then blow up (at rtol = 1.4e-3 here).
#[test]
fn non_negative_keeps_e5_and_robertson_sane_at_loose_tolerances() {
    fn solve<const N: usize, P: OdeProblem<Const<N>> + Clone>(
        (problem, mut spec): (P, Spec<N>),
        rtol: f64,
    ) -> f64 {
        spec.reference.copy_from_slice(&json_reference(spec.id));
        let atol = spec.atol * rtol / spec.rtol;
        let options = Options::with_tol(rtol, atol);
        let config = BdfConfig {
            non_negative: true,
            ..BdfConfig::default()
        };
        let mut p = problem.clone();
        let y0 = SVector::from(spec.y0);
        let mut bdf = Bdf::with_config(&mut p, spec.t0, y0, spec.t_end, &options, config).unwrap();
        while bdf.t() != spec.t_end {
            if let Err(e) = bdf.step(&mut p) {
                panic!("{} at rtol {rtol:e}: {e} at t = {}", spec.id, bdf.t());
            }
            assert!(
                bdf.y().iter().all(|&v| v >= 0.0),
                "{} at t = {}",
                spec.id,
                bdf.t()
            );
        }
        spec.digits(bdf.y().as_slice(), rtol, atol)
    }
    for scale in [0.3, 0.5, 0.7, 1.0, 1.4, 2.0, 3.0, 5.0, 10.0] {
        let rtol: f64 = 1e-3 * scale;
        let floor = -rtol.log10() - 1.0;
        for (id, digits) in [
            ("rober", solve(testset::rober(), rtol)),
            ("e5", solve(testset::e5(), rtol)),
        ] {
            println!("non-negative {id} rtol {rtol:e}: {digits:.2} digits");
            assert!(
                digits >= floor,
                "{id} rtol {rtol:e}: {digits:.2} < {floor:.2}"
            );
        }
    }
}

/// Every test-set problem gives a sane answer (more than one correct digit)
/// at every rtol of the work-precision tables, 1e-3 .. 1e-10.
#[test]
fn sane_answers_over_the_work_precision_range() {
    for e in 3..=10 {
        let rtol = 10f64.powi(-e);
        let digits = [
            ("rober", digits_at(testset::rober(), rtol)),
            ("rober1e5", digits_at(testset::rober1e5(), rtol)),
            ("vdpolm", digits_at(testset::vdpolm(), rtol)),
            ("vdpol", digits_at(testset::vdpol(), rtol)),
            ("hires", digits_at(testset::hires(), rtol)),
            ("orego", digits_at(testset::orego(), rtol)),
            ("e5", digits_at(testset::e5(), rtol)),
        ];
        for (id, d) in digits {
            println!("{id} rtol {rtol:e}: {d:.2}");
            assert!(d > 1.0, "{id} rtol {rtol:e}: {d:.2} digits");
        }
    }
}

/// y1' = y2, y2' = -y1, y3' = -y3^2 with y = (sin t, cos t, 1/(2 + t)).
#[derive(Clone)]
struct Smooth;

fn smooth_exact(t: f64) -> SVector<f64, 3> {
    SVector::<f64, 3>::new(t.sin(), t.cos(), 1.0 / (2.0 + t))
}

impl OdeProblem<Const<3>> for Smooth {
    fn dim(&self) -> Const<3> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
        dy[0] = y[1];
        dy[1] = -y[0];
        dy[2] = -y[2] * y[2];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &OVector<f64, Const<3>>,
        j: &mut OMatrix<f64, Const<3>, Const<3>>,
    ) -> bool {
        *j = OMatrix::<f64, Const<3>, Const<3>>::new(
            0.0,
            1.0,
            0.0,
            -1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -2.0 * y[2],
        );
        true
    }
}

/// Least-squares slope of log(err) against log(h).
fn slope(hs: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    num / den
}

/// Fixed step h and fixed order k from exact starting values: returns the max
/// error at t_end = 2 and the max dense-output error at the step midpoints.
fn fixed_step_errors(k: usize, h: f64) -> (f64, f64) {
    let t_end = 2.0;
    let mut problem = Smooth;
    let config = BdfConfig {
        fixed_order: Some(k),
        fixed_step: Some(h),
        ..Default::default()
    };
    let options = Options::with_tol(1e-13, 1e-13);
    let mut bdf = Bdf::with_config(
        &mut problem,
        0.0,
        smooth_exact(0.0),
        t_end,
        &options,
        config,
    )
    .unwrap();
    let history: Vec<_> = (0..=k).map(|j| smooth_exact(-(j as f64) * h)).collect();
    bdf.set_history(h, &history).unwrap();
    let mut dense_err: f64 = 0.0;
    let mut out = SVector::<f64, 3>::zeros();
    while bdf.t() < t_end {
        bdf.step(&mut problem).unwrap();
        assert_eq!(bdf.order(), k);
        let mid = 0.5 * (bdf.t_prev() + bdf.t());
        bdf.dense_into(mid, &mut out);
        dense_err = dense_err.max((out - smooth_exact(mid)).amax());
    }
    assert_eq!(bdf.t(), t_end);
    ((bdf.y() - smooth_exact(t_end)).amax(), dense_err)
}

#[test]
fn order_of_convergence_at_fixed_step_for_each_order() {
    for k in 1..=MAX_ORDER {
        let hs = [0.1, 0.05, 0.025, 0.0125];
        let (errs, dense): (Vec<f64>, Vec<f64>) =
            hs.iter().map(|&h| fixed_step_errors(k, h)).unzip();
        let p = slope(&hs, &errs);
        let p_dense = slope(&hs, &dense);
        println!(
            "order {k}: errors {errs:?} slope {p:.2}, dense {dense:?} slope {p_dense:.2}",
            errs = errs,
            dense = dense
        );
        assert!((p - k as f64).abs() < 0.3, "order {k}: observed {p:.2}");
        assert!(
            p_dense > k as f64 - 0.3,
            "dense output of order {k}: observed {p_dense:.2}"
        );
    }
}

#[test]
fn dense_output_between_steps_and_power_form() {
    let mut problem = Smooth;
    let options = Options::with_tol(1e-8, 1e-8);
    let mut bdf = Bdf::new(&mut problem, 0.0, smooth_exact(0.0), 10.0, &options).unwrap();
    let mut out = SVector::<f64, 3>::zeros();
    let mut worst: f64 = 0.0;
    let mut max_order = 0;
    while bdf.t() < 10.0 {
        bdf.step(&mut problem).unwrap();
        max_order = max_order.max(bdf.order());
        let (a, b) = (bdf.t_prev(), bdf.t());
        // Both ends are interpolated exactly.
        bdf.dense_into(b, &mut out);
        assert!((out - bdf.y()).amax() <= 1e-14);
        let segment = bdf.dense_segment();
        assert_eq!((segment.t_start, segment.t_end), (a, b));
        for s in [0.1, 0.25, 0.5, 0.75, 0.9] {
            let t = a + s * (b - a);
            bdf.dense_into(t, &mut out);
            worst = worst.max((out - smooth_exact(t)).amax());
            let mut power = out;
            segment.eval_into(t, &mut power);
            assert!(
                (power - out).amax() <= 1e-12 * (1.0 + out.amax()),
                "power form at {t}"
            );
        }
    }
    assert!(max_order >= 3, "order selection climbs on a smooth problem");
    // The global error at rtol = atol = 1e-8 is a few 1e-7 here; the interpolant
    // between steps must be as good as the steps themselves.
    let end_err = (bdf.y() - smooth_exact(10.0)).amax();
    println!("dense error {worst:.2e}, end error {end_err:.2e}");
    assert!(
        worst < 1e-6 && worst < 10.0 * end_err.max(1e-8),
        "dense error {worst:e}"
    );
}

/// y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1.
struct BlowUp;

impl OdeProblem<Const<1>> for BlowUp {
    fn dim(&self) -> Const<1> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &OVector<f64, Const<1>>, dy: &mut OVector<f64, Const<1>>) {
        dy[0] = y[0] * y[0];
    }
}

#[test]
fn blow_up_is_a_typed_error_near_t_1() {
    let mut problem = BlowUp;
    let options = Options::with_tol(1e-6, 1e-6);
    let y0 = SVector::<f64, 1>::new(1.0);
    let mut bdf = Bdf::new(&mut problem, 0.0, y0, 2.0, &options).unwrap();
    let err = loop {
        match bdf.step(&mut problem) {
            Ok(()) => assert!(bdf.t() < 1.0, "stepped past the singularity to {}", bdf.t()),
            Err(e) => break e,
        }
    };
    println!("{err:?} at t = {} with y = {}", bdf.t(), bdf.y()[0]);
    assert!(matches!(
        err,
        FailureKind::StepSizeTooSmall { .. } | FailureKind::NonFinite | FailureKind::NewtonFailure
    ));
    assert!(bdf.t() > 0.999 && bdf.t() < 1.0, "stopped at {}", bdf.t());
    // The state up to there is finite and has followed the blow-up (y' = y^2 is
    // unstable, so relative errors grow like 1/(1-t) near the end).
    assert!(bdf.y()[0].is_finite() && bdf.y()[0] > 1e3);
}

#[test]
fn too_many_steps_is_a_typed_error() {
    let (mut problem, spec) = testset::vdpolm();
    let options = Options {
        max_steps: 50,
        ..Options::with_tol(1e-6, 1e-6)
    };
    let mut bdf = Bdf::new(
        &mut problem,
        0.0,
        SVector::from(spec.y0),
        spec.t_end,
        &options,
    )
    .unwrap();
    let err = loop {
        if let Err(e) = bdf.step(&mut problem) {
            break e;
        }
    };
    assert_eq!(err, FailureKind::TooManySteps { max_steps: 50 });
    assert_eq!(bdf.stats().steps(), 50);
}

#[test]
fn invalid_inputs_are_rejected() {
    let mut problem = Smooth;
    let y0 = smooth_exact(0.0);
    let bad = |options: &Options, t_end: f64, config: BdfConfig| {
        let mut p = Smooth;
        matches!(
            Bdf::with_config(&mut p, 0.0, y0, t_end, options, config),
            Err(FailureKind::InvalidInput(_))
        )
    };
    let ok = Options::default();
    assert!(bad(&ok, 0.0, BdfConfig::default()));
    assert!(bad(
        &Options::with_tol(-1.0, 1e-6),
        1.0,
        BdfConfig::default()
    ));
    assert!(bad(
        &ok,
        1.0,
        BdfConfig {
            max_order: 6,
            ..Default::default()
        }
    ));
    assert!(bad(
        &ok,
        1.0,
        BdfConfig {
            fixed_step: Some(0.0),
            ..Default::default()
        }
    ));
    let mut nan = y0;
    nan[0] = f64::NAN;
    assert!(matches!(
        Bdf::new(&mut problem, 0.0, nan, 1.0, &ok),
        Err(FailureKind::InvalidInput(_))
    ));
}

#[test]
fn backward_in_time() {
    let mut problem = Smooth;
    let options = Options::with_tol(1e-8, 1e-8);
    let mut bdf = Bdf::new(&mut problem, 2.0, smooth_exact(2.0), 0.0, &options).unwrap();
    while bdf.t() != 0.0 {
        bdf.step(&mut problem).unwrap();
        assert!(bdf.t() < bdf.t_prev());
    }
    // Backward, y3' = -y3^2 amplifies errors by (y3(0) / y3(2))^2 = 4.
    let err = (bdf.y() - smooth_exact(0.0)).amax();
    assert!(err < 1e-6, "backward error {err:e}");
}

/// Robertson on the dynamic-size path, without an analytic Jacobian.
struct RobertsonDyn {
    analytic: bool,
}

impl OdeProblem<Dyn> for RobertsonDyn {
    fn dim(&self) -> Dyn {
        Dyn(3)
    }
    fn rhs(&mut self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let (ys, mut ds) = (
            SVector::<f64, 3>::from_column_slice(y.as_slice()),
            SVector::<f64, 3>::zeros(),
        );
        Robertson.rhs(t, &ys, &mut ds);
        dy.copy_from_slice(ds.as_slice());
    }
    fn jacobian(&mut self, t: f64, y: &DVector<f64>, jac: &mut DMatrix<f64>) -> bool {
        if !self.analytic {
            return false;
        }
        let ys = SVector::<f64, 3>::from_column_slice(y.as_slice());
        let mut j = OMatrix::<f64, Const<3>, Const<3>>::zeros();
        Robertson.jacobian(t, &ys, &mut j);
        jac.copy_from_slice(j.as_slice());
        true
    }
}

#[test]
fn dynamic_size_matches_fixed_size_and_finite_differences_work() {
    let (_, spec) = testset::rober();
    let rtol = 1e-6;
    let (y_fixed, stats_fixed) = run(&mut Robertson, &spec, rtol);
    let options = Options::with_tol(rtol, spec.atol);
    for analytic in [true, false] {
        let mut problem = RobertsonDyn { analytic };
        let y0 = DVector::from_column_slice(&spec.y0);
        let mut bdf = Bdf::new(&mut problem, spec.t0, y0, spec.t_end, &options).unwrap();
        while bdf.t() != spec.t_end {
            bdf.step(&mut problem).unwrap();
        }
        let stats = *bdf.stats();
        if analytic {
            // Same arithmetic on both paths.
            assert_eq!(stats, stats_fixed);
            assert_eq!(bdf.y().as_slice(), y_fixed.as_slice());
        } else {
            let digits = spec.digits(bdf.y().as_slice(), rtol, spec.atol);
            println!(
                "FD: {digits:.2} digits, y = {:?}, {stats:?}",
                bdf.y().as_slice()
            );
            // With CVODE's weight-scaled increments the differenced Jacobian
            // keeps the analytic digits (7.1; RADAU5's shared increments
            // sqrt(eps max(1e-5, |y_j|)) lost them, 4.3): diffsol's 6.6 floor.
            assert!(
                digits >= 6.6,
                "finite-difference Jacobian: {digits:.2} digits"
            );
            // f evaluations include the n = 3 per finite-difference Jacobian.
            let newton_f = stats.rhs_evals - 3 * stats.jacobian_evals;
            assert!(newton_f >= stats.accepted_steps + stats.rejected_steps);
        }
    }
}

#[test]
fn step_factor_matches_powf() {
    use integrators::bdf::step_factor;
    for q in 1..=6 {
        for &e in &[
            1e-300, 1e-20, 3e-7, 0.01, 0.5, 0.999, 1.0, 1.7, 123.0, 1e10, 1e300,
        ] {
            let exact = f64::powf(e, -1.0 / (q as f64 + 1.0));
            let approx = step_factor(e, q);
            assert!(
                (approx / exact - 1.0).abs() < 2e-5,
                "e = {e}, q = {q}: {approx} vs {exact}"
            );
        }
    }
    assert_eq!(step_factor(0.0, 2), f64::INFINITY);
    assert_eq!(step_factor(f64::INFINITY, 2), 0.0);
    assert_eq!(step_factor(f64::NAN, 2), 0.0);
}

#[test]
fn blow_up_through_the_driver_carries_the_partial_solution() {
    let mut problem = BlowUp;
    let options = Options::with_tol(1e-6, 1e-6);
    let y0 = SVector::<f64, 1>::new(1.0);
    let bdf = Bdf::new(&mut problem, 0.0, y0, 2.0, &options).unwrap();
    let err = integrators::ivp::solve(bdf, &mut problem, integrators::Output::Steps, &mut [])
        .expect_err("y = 1/(1-t) cannot be integrated past t = 1");
    println!("{err}");
    assert!(err.t > 0.999 && err.t < 1.0, "failed at {}", err.t);
    let partial = &err.partial;
    assert_eq!(*partial.t.last().unwrap(), err.t);
    assert!(partial.t.windows(2).all(|w| w[0] < w[1]));
    // Where the solution is still moderate, it is accurate (y' = y^2 amplifies
    // errors like 1/(1-t)^2, so only the first half is held to 5e-5).
    for (t, y) in partial.t.iter().zip(&partial.y) {
        if *t < 0.5 {
            let exact = 1.0 / (1.0 - t);
            assert!(
                (y[0] / exact - 1.0).abs() < 5e-5,
                "y({t}) = {} vs {exact}",
                y[0]
            );
        }
    }
}

#[test]
fn solve_ivp_with_dense_output() {
    let (mut problem, spec) = testset::hires();
    let options = Options::with_tol(1e-6, spec.atol);
    let solution = integrators::solve_ivp(
        integrators::Method::Bdf,
        &mut problem,
        spec.t0,
        spec.y0_vector(),
        spec.t_end,
        &options,
        integrators::Output::Dense,
        &mut [],
    )
    .unwrap();
    let (t, y) = solution.last().unwrap();
    assert_eq!(t, spec.t_end);
    assert!(spec.digits(y.as_slice(), 1e-6, spec.atol) >= 5.1);
    // The stored power-form segments reproduce the steps at both ends.
    for (i, seg) in solution.dense.iter().enumerate() {
        let at_end = solution.sample(seg.t_end).unwrap();
        assert!((at_end - solution.y[i + 1]).amax() <= 1e-12);
    }
}

/// Counts this thread's heap allocations (tests run on several threads).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn fixed_size_steps_do_not_allocate() {
    let (mut problem, spec) = testset::rober();
    let options = Options::with_tol(1e-6, spec.atol);
    let mut bdf = Bdf::new(
        &mut problem,
        spec.t0,
        spec.y0_vector(),
        spec.t_end,
        &options,
    )
    .unwrap();
    let mut out = SVector::<f64, 3>::zeros();
    let before = ALLOCATIONS.with(|c| c.get());
    while bdf.t() != spec.t_end {
        bdf.step(&mut problem).unwrap();
        bdf.dense_into(0.5 * (bdf.t_prev() + bdf.t()), &mut out);
    }
    let after = ALLOCATIONS.with(|c| c.get());
    assert_eq!(
        after - before,
        0,
        "heap allocations during {} steps",
        bdf.stats().accepted_steps
    );
}

/// y' = -y, but f is NaN beyond t = 0.5: every Newton iteration past there fails.
struct PoisonedAfterHalf;

impl OdeProblem<Const<1>> for PoisonedAfterHalf {
    fn dim(&self) -> Const<1> {
        Const
    }
    fn rhs(&mut self, t: f64, y: &OVector<f64, Const<1>>, dy: &mut OVector<f64, Const<1>>) {
        dy[0] = if t > 0.5 { f64::NAN } else { -y[0] };
    }
}

/// The step shrinks against the NaN until it gives up; the error names the
/// right-hand side (as Radau5's does), not the step size it ended at.
#[test]
fn repeated_newton_failure_is_a_typed_error() {
    let mut problem = PoisonedAfterHalf;
    let options = Options::with_tol(1e-6, 1e-6);
    let mut bdf = Bdf::new(
        &mut problem,
        0.0,
        SVector::<f64, 1>::new(1.0),
        1.0,
        &options,
    )
    .unwrap();
    let err = loop {
        if let Err(e) = bdf.step(&mut problem) {
            break e;
        }
    };
    assert_eq!(err, FailureKind::NonFinite);
    assert!(bdf.t() <= 0.5 && bdf.t() > 0.49, "{err:?} at {}", bdf.t());
    assert!(bdf.y()[0].is_finite());
    assert!((bdf.y()[0] - (-bdf.t()).exp()).abs() < 1e-4);
}

/// A user-supplied difference Jacobian with relative increments delta_j = 1e-8 |y_j|
/// reaches the analytic digits too: the BDF is insensitive to how J is formed
/// as long as its entries are accurate.
#[test]
fn relative_increment_fd_jacobian_matches_analytic() {
    struct Fd;
    impl OdeProblem<Const<3>> for Fd {
        fn dim(&self) -> Const<3> {
            Const
        }
        fn rhs(&mut self, t: f64, y: &OVector<f64, Const<3>>, dy: &mut OVector<f64, Const<3>>) {
            Robertson.rhs(t, y, dy)
        }
        fn jacobian(
            &mut self,
            t: f64,
            y: &OVector<f64, Const<3>>,
            j: &mut OMatrix<f64, Const<3>, Const<3>>,
        ) -> bool {
            let mut f0 = SVector::<f64, 3>::zeros();
            Robertson.rhs(t, y, &mut f0);
            for c in 0..3 {
                let d = 1e-8 * y[c].abs().max(1e-30);
                let mut yp = *y;
                yp[c] += d;
                let mut f1 = SVector::<f64, 3>::zeros();
                Robertson.rhs(t, &yp, &mut f1);
                for r in 0..3 {
                    j[(r, c)] = (f1[r] - f0[r]) / d;
                }
            }
            true
        }
    }
    let (_, spec) = testset::rober();
    let (y, stats) = run(&mut Fd, &spec, 1e-6);
    let digits = spec.digits(y.as_slice(), 1e-6, spec.atol);
    println!("relative-increment FD: {digits:.2} digits {stats:?}");
    assert!(digits >= 6.6, "{digits:.2}");
}
