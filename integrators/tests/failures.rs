//! Failures are values: blow-up in finite time, NaN right-hand sides, too many
//! steps and invalid inputs each give a typed error with the time reached and the
//! solution up to there.

use integrators::testset;
use integrators::{Atol, FailureKind, Method, OdeProblem, Options, Output, solve_ivp};
use nalgebra::{Const, DVector, Dyn, Matrix1, Vector1};

/// y' = y^2, y(0) = 1: y = 1/(1 - t) blows up at t = 1.
struct BlowUp;

impl OdeProblem<Const<1>> for BlowUp {
    fn dim(&self) -> Const<1> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = y[0] * y[0];
    }
    fn jacobian(&mut self, _t: f64, y: &Vector1<f64>, jac: &mut Matrix1<f64>) -> bool {
        jac[(0, 0)] = 2.0 * y[0];
        true
    }
}

/// y' = -1 + 0 * sqrt(y), y(0) = 1: y = 1 - t, but f is NaN once y < 0 (t > 1).
struct NanAfterOne;

impl OdeProblem<Const<1>> for NanAfterOne {
    fn dim(&self) -> Const<1> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = -1.0 + 0.0 * y[0].sqrt();
    }
}

const METHODS: [Method; 2] = [Method::Radau5, Method::DoPri5];
/// Input checks are shared: every method gives the same answer.
const ALL_METHODS: [Method; 3] = [Method::Radau5, Method::DoPri5, Method::Bdf];

/// y' = -y with a dimension of its own choosing (to give it a wrong `y0`).
struct DynDecay(usize);

impl OdeProblem<Dyn> for DynDecay {
    fn dim(&self) -> Dyn {
        Dyn(self.0)
    }
    fn rhs(&mut self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        dy.copy_from(&(-y));
    }
}

#[test]
fn blow_up_in_finite_time_is_a_typed_error_near_t_1() {
    for method in METHODS {
        let options = Options::with_tol(1e-6, 1e-6);
        let err = solve_ivp(
            method,
            &mut BlowUp,
            0.0,
            Vector1::new(1.0),
            2.0,
            &options,
            Output::Steps,
            &mut [],
        )
        .expect_err("the solution blows up at t = 1");
        println!("{method:?}: {err} after {:?}", err.partial.stats);
        assert!(
            matches!(
                err.kind,
                FailureKind::StepSizeTooSmall { .. } | FailureKind::NonFinite
            ),
            "{method:?}: {:?}",
            err.kind
        );
        // The numerical solution blows up where its own error puts it: within about
        // the tolerance of the exact time.
        assert!((err.t - 1.0).abs() < 1e-4, "{method:?}: t = {}", err.t);
        // The partial solution runs up to the failure and is accurate there.
        let (t_last, y_last) = err.partial.last().unwrap();
        assert_eq!(t_last, err.t);
        assert_eq!(err.partial.t[0], 0.0);
        assert!(err.partial.t.len() > 10);
        for (t, y) in err.partial.t.iter().zip(&err.partial.y) {
            let exact = 1.0 / (1.0 - t);
            if *t < 0.999 {
                assert!(((y[0] - exact) / exact).abs() < 1e-3, "t = {t}: {}", y[0]);
            }
        }
        assert!(y_last[0] > 1e3);
        assert!(err.to_string().contains("integration failed at t = "));
    }
}

#[test]
fn a_nan_right_hand_side_is_non_finite() {
    for method in ALL_METHODS {
        let options = Options::with_tol(1e-6, 1e-6);
        let err = solve_ivp(
            method,
            &mut NanAfterOne,
            0.0,
            Vector1::new(1.0),
            2.0,
            &options,
            Output::Steps,
            &mut [],
        )
        .expect_err("f is NaN beyond t = 1");
        println!("{method:?}: {err}");
        assert_eq!(err.kind, FailureKind::NonFinite, "{method:?}");
        assert!(err.t <= 1.0 && err.t > 0.5, "{method:?}: t = {}", err.t);
        let (_, y) = err.partial.last().unwrap();
        assert!(y[0].is_finite());
    }
}

#[test]
fn a_nan_at_the_start_is_non_finite() {
    let options = Options::default();
    for method in ALL_METHODS {
        let err = solve_ivp(
            method,
            &mut NanAfterOne,
            0.0,
            Vector1::new(-1.0),
            1.0,
            &options,
            Output::Steps,
            &mut [],
        )
        .expect_err("f(t0, y0) is NaN");
        assert_eq!(err.kind, FailureKind::NonFinite);
        assert_eq!(err.t, 0.0);
        assert_eq!(err.partial.t, [0.0]);
    }
}

#[test]
fn max_steps_gives_too_many_steps() {
    for method in METHODS {
        let (mut p, spec) = testset::rober();
        let options = Options {
            max_steps: 10,
            ..Options::with_tol(spec.rtol, spec.atol)
        };
        let err = solve_ivp(
            method,
            &mut p,
            spec.t0,
            spec.y0_vector(),
            spec.t_end,
            &options,
            Output::Steps,
            &mut [],
        )
        .expect_err("Robertson needs far more than 10 steps");
        assert_eq!(err.kind, FailureKind::TooManySteps { max_steps: 10 });
        assert!(err.partial.stats.steps() <= 10);
        assert_eq!(err.partial.t.len(), err.partial.stats.accepted_steps + 1);
        assert!(err.t > 0.0 && err.t < spec.t_end);
    }
}

#[test]
fn invalid_inputs_are_rejected() {
    let y0 = Vector1::new(1.0);
    let good = Options::with_tol(1e-6, 1e-6);
    let cases: Vec<(Options, Vector1<f64>, f64)> = vec![
        (Options::with_tol(0.0, 1e-6), y0, 1.0),
        (Options::with_tol(-1e-6, 1e-6), y0, 1.0),
        (Options::with_tol(f64::NAN, 1e-6), y0, 1.0),
        (Options::with_tol(1e-6, 0.0), y0, 1.0),
        (Options::with_tol(1e-6, -1.0), y0, 1.0),
        (
            Options {
                atol: Atol::Vector(vec![1e-6, 1e-6]),
                ..good.clone()
            },
            y0,
            1.0,
        ),
        (
            Options {
                max_steps: 0,
                ..good.clone()
            },
            y0,
            1.0,
        ),
        (
            Options {
                h0: Some(f64::NAN),
                ..good.clone()
            },
            y0,
            1.0,
        ),
        (
            Options {
                h_max: Some(-1.0),
                ..good.clone()
            },
            y0,
            1.0,
        ),
        (good.clone(), Vector1::new(f64::NAN), 1.0),
        (good.clone(), Vector1::new(f64::INFINITY), 1.0),
        (good.clone(), y0, 0.0),
        (good.clone(), y0, f64::NAN),
        // Below what double precision can deliver (BDF took 43681 steps).
        (Options::with_tol(1e-20, 1e-6), y0, 1.0),
    ];
    for method in ALL_METHODS {
        for (k, (options, y0, t_end)) in cases.iter().enumerate() {
            let err = solve_ivp(
                method,
                &mut BlowUp,
                0.0,
                *y0,
                *t_end,
                options,
                Output::Steps,
                &mut [],
            )
            .expect_err("invalid input");
            assert!(
                matches!(err.kind, FailureKind::InvalidInput(_)),
                "{method:?} case {k}: {:?}",
                err.kind
            );
            assert_eq!(err.t, 0.0);
        }
    }
}

#[test]
fn unsorted_output_times_are_rejected() {
    let err = solve_ivp(
        Method::Radau5,
        &mut BlowUp,
        0.0,
        Vector1::new(1.0),
        0.5,
        &Options::default(),
        Output::Times(vec![0.3, 0.1]),
        &mut [],
    )
    .expect_err("unsorted");
    assert!(matches!(err.kind, FailureKind::InvalidInput(_)));
}

/// A `y0` of the wrong length is an error for every method (BDF indexed
/// out of bounds).
#[test]
fn a_y0_of_the_wrong_dimension_is_rejected() {
    for method in ALL_METHODS {
        let err = solve_ivp(
            method,
            &mut DynDecay(3),
            0.0,
            DVector::from_vec(vec![1.0, 1.0]),
            1.0,
            &Options::default(),
            Output::Steps,
            &mut [],
        )
        .expect_err("wrong dimension");
        assert_eq!(
            err.kind,
            FailureKind::InvalidInput("y0 does not have the problem's dimension"),
            "{method:?}"
        );
    }
}

/// An output time outside the span, or NaN, is an error: it was dropped
/// without a word (a NaN dropped every later time too), so `y[i]` was not
/// the i-th time asked for.
#[test]
fn output_times_outside_the_span_are_rejected() {
    for times in [vec![-1.0, 0.5], vec![0.2, 2.0], vec![0.2, f64::NAN, 0.5]] {
        for method in ALL_METHODS {
            let err = solve_ivp(
                method,
                &mut BlowUp,
                0.0,
                Vector1::new(1.0),
                0.5,
                &Options::default(),
                Output::Times(times.clone()),
                &mut [],
            )
            .expect_err("outside the span");
            assert!(
                matches!(err.kind, FailureKind::InvalidInput(_)),
                "{method:?} {times:?}: {:?}",
                err.kind
            );
        }
    }
    // The span's own ends are fine, backward too.
    let sol = solve_ivp(
        Method::Bdf,
        &mut BlowUp,
        0.5,
        Vector1::new(2.0),
        0.0,
        &Options::default(),
        Output::Times(vec![0.5, 0.25, 0.0]),
        &mut [],
    )
    .expect("backward, within the span");
    assert_eq!(sol.t, [0.5, 0.25, 0.0]);
}

/// Dense output of a backward integration samples the solution (the
/// segments' search assumed rising times, and every sample was `None`).
#[test]
fn dense_output_of_a_backward_run_samples() {
    for method in ALL_METHODS {
        let sol = solve_ivp(
            method,
            &mut DynDecay(1),
            1.0,
            DVector::from_vec(vec![1.0]),
            0.0,
            &Options::with_tol(1e-8, 1e-10),
            Output::Dense,
            &mut [],
        )
        .expect("decay backward");
        for t in [1.0, 0.7, 0.5, 0.2, 0.0] {
            let y = sol.sample(t).unwrap_or_else(|| panic!("{method:?} at {t}"))[0];
            let exact = (1.0 - t).exp();
            assert!(
                (y - exact).abs() < 1e-6 * exact,
                "{method:?} at {t}: {y} vs {exact}"
            );
        }
        assert!(sol.sample(1.5).is_none() && sol.sample(-0.5).is_none());
        assert!(sol.sample(f64::NAN).is_none());
    }
}
