//! The lab's driver kit with an actuator model of the user's own
//! (`examples/lagged_torques.rs`: torques that follow their curves with a
//! first-order lag): checked against the plain simulation, which it must
//! approach as the lag vanishes, and against its own statics.

#[allow(dead_code)]
#[path = "../examples/lagged_torques.rs"]
mod lagged_torques;

mod common;

use common::example;
use jumper::actuator::{self, ActuatorModel};
use jumper::settings::Settings;
use jumper::simulate::{self, Joints, Jumper, NY, SimErrorKind, SimOptions, TorqueSource};
use lagged_torques::{Lagged, N, simulate_lagged};

/// As the lag vanishes the lagged jump becomes the torque-driven one, at
/// first order: each tenfold shorter lag brings the jump height about ten
/// times closer (the torques trail their curves by about `tau T'`).
#[test]
fn a_vanishing_lag_is_the_torque_driven_jump() {
    // The best known task-9 jump, both passive torques on.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/best-known/task9-both.toml"
    );
    let settings = Settings::load(path).unwrap();
    let jumper = Jumper::new(&settings).unwrap();
    let options = SimOptions {
        rtol: 1e-10,
        atol: 1e-11,
        ..SimOptions::default()
    };
    let direct = simulate::simulate_jumper(&jumper, &options)
        .unwrap()
        .summary;
    let gaps: Vec<f64> = [1e-5, 1e-6, 1e-7]
        .iter()
        .map(|&tau| {
            let lagged = simulate_lagged(&jumper, tau, &options).unwrap().summary;
            (lagged.max_jump_height - direct.max_jump_height).abs()
        })
        .collect();
    println!("gaps {gaps:?}");
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!((7.0..14.0).contains(&ratio), "first order: {gaps:?}");
    }
    assert!(gaps[2] < 1e-4, "{gaps:?}");
}

/// Started from a static hold, the lagged torques are at their curves and
/// the jumper stays still: the final normal force is the body weight.
#[test]
fn a_static_hold_stays_still_with_any_lag() {
    let settings = Settings::load(example("static-default")).unwrap();
    let jumper = Jumper::new(&settings).unwrap();
    let result = simulate_lagged(&jumper, 2e-2, &SimOptions::default()).unwrap();
    let s = result.summary;
    assert!(
        (s.final_normal_force - s.body_weight).abs() < 1e-6 * s.body_weight,
        "{s:?}"
    );
    let last = result.samples.last().unwrap();
    for (j, (q, q0)) in last.q.iter().zip(jumper.q0()).enumerate() {
        assert!((q - q0).abs() < 1e-6, "joint {j} drifted to {q}");
    }
}

/// What the driver reports of the model: its states as the series (the
/// CSV's last columns), the torques they give as each sample's actuator
/// torques, and states that obey the model's own equation. The lag
/// `T' = (T_curve - T) / tau` is checked between the 1 ms samples by
/// central differences, independently of the integrator.
#[test]
fn the_series_are_the_lagged_torques_and_follow_their_equation() {
    let settings = Settings::load(example("task1-no-passive")).unwrap();
    let jumper = Jumper::new(&settings).unwrap();
    let tau = 2e-2;
    let result = simulate_lagged(&jumper, tau, &SimOptions::default()).unwrap();
    let series = result.model_series.as_ref().expect("the lag's series");
    assert_eq!(
        series.names,
        [
            "T_lagged_toe",
            "T_lagged_ankle",
            "T_lagged_knee",
            "T_lagged_hip"
        ]
    );
    assert_eq!(series.len(), result.samples.len());
    let mut csv = Vec::new();
    simulate::write_csv(&result, &mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",T_lagged_hip"));
    for (s, row) in result.samples.iter().zip(series.rows()) {
        assert_eq!(s.actuator.as_slice(), row, "t = {}", s.t);
    }
    // Simpson's rule over each pair of 1 ms intervals:
    // T(t2) - T(t0) = (t2 - t0) / 6 (f0 + 4 f1 + f2), f = (T_curve - T) / tau.
    let rate = |t: f64, torque: f64, j: usize| (jumper.actuator_torques(t)[j] - torque) / tau;
    let mut worst: f64 = 0.0;
    let rows: Vec<&[f64]> = series.rows().collect();
    for (w, rows) in result.samples.windows(3).zip(rows.windows(3)) {
        let dt = w[2].t - w[0].t;
        let (t, lo, mid, hi) = ([w[0].t, w[1].t, w[2].t], rows[0], rows[1], rows[2]);
        for (j, ((&a, &b), &c)) in lo.iter().zip(mid).zip(hi).enumerate() {
            let f = [rate(t[0], a, j), rate(t[1], b, j), rate(t[2], c, j)];
            let simpson = dt / 6.0 * (f[0] + 4.0 * f[1] + f[2]);
            worst = worst.max((c - a - simpson).abs());
        }
    }
    println!("worst Simpson residual {worst:e} N m");
    // Measured 3.2e-5 N m (torques of hundreds of N m at rtol 1e-8; the
    // splines' knots break Simpson's order); a lag 1 % off its tau leaves
    // 6.3e-2 N m.
    assert!(worst < 1e-3, "the lag's equation is off by {worst} N m");
    // The lag changes the jump (on task 1's curves it jumps higher: 0.116
    // against 0.092 m).
    let direct = simulate::simulate_jumper(&jumper, &SimOptions::default()).unwrap();
    assert!(
        (result.summary.max_jump_height - direct.summary.max_jump_height).abs() > 1e-3,
        "{} vs {}",
        result.summary.max_jump_height,
        direct.summary.max_jump_height
    );
}

/// A model that names three states for its four is refused with a message
/// that says so, before anything is integrated.
#[test]
fn a_model_with_the_wrong_number_of_state_names_is_refused() {
    struct Miscounted;
    impl ActuatorModel<{ NY + 4 }> for Miscounted {
        fn state_names(&self) -> Vec<String> {
            vec!["a".into(), "b".into(), "c".into()]
        }
        fn initial_state(&self, _: &Jumper, _: &mut [f64]) {}
        fn torques(&self, _: &Jumper, _: f64, _: (&Joints, &Joints), _: &[f64]) -> Joints {
            Joints::zeros()
        }
        fn rates(&self, _: &Jumper, _: f64, _: (&Joints, &Joints), _: &[f64], _: &mut [f64]) {}
    }
    let jumper = Jumper::new(&Settings::load(example("static-default")).unwrap()).unwrap();
    let err = actuator::simulate_actuated(&jumper, &Miscounted, &SimOptions::default())
        .expect_err("refused");
    assert!(matches!(err.kind, SimErrorKind::InvalidOptions(_)), "{err}");
    assert!(err.partial.is_none());
    let message = err.to_string();
    assert!(
        message.contains("names 3 states") && message.contains("has 4"),
        "{message}"
    );
}

/// A model whose knee torque turns NaN at 0.2 s fails there: the error
/// names the knee's actuator torque, and the run before it is kept.
#[test]
fn a_non_finite_model_torque_is_named_and_the_run_before_it_kept() {
    struct BreaksAt(f64, Lagged);
    impl ActuatorModel<N> for BreaksAt {
        fn state_names(&self) -> Vec<String> {
            self.1.state_names()
        }
        fn initial_state(&self, jumper: &Jumper, own: &mut [f64]) {
            self.1.initial_state(jumper, own)
        }
        fn torques(&self, jumper: &Jumper, t: f64, qu: (&Joints, &Joints), own: &[f64]) -> Joints {
            let mut torques = self.1.torques(jumper, t, qu, own);
            if t > self.0 {
                torques[2] = f64::NAN;
            }
            torques
        }
        fn rates(
            &self,
            jumper: &Jumper,
            t: f64,
            qu: (&Joints, &Joints),
            own: &[f64],
            rates: &mut [f64],
        ) {
            self.1.rates(jumper, t, qu, own, rates)
        }
    }
    let jumper = Jumper::new(&Settings::load(example("task1-no-passive")).unwrap()).unwrap();
    let model = BreaksAt(0.2, Lagged { tau: 2e-2 });
    let err = actuator::simulate_actuated(&jumper, &model, &SimOptions::default())
        .expect_err("a NaN torque fails");
    let SimErrorKind::NonFiniteTorque(n) = err.kind else {
        panic!("{err}");
    };
    assert_eq!((n.joint, n.source), ("knee", TorqueSource::Actuator));
    assert!(n.t > 0.2 && n.t < 0.21, "{n:?}");
    let partial = err.partial.expect("the run before the failure");
    let last = partial.samples.last().unwrap().t;
    assert!((0.19..=0.2).contains(&last), "last sample at {last}");
    assert_eq!(partial.model_series.unwrap().len(), partial.samples.len());
}

/// A file whose `[activation]` table asks for activation dynamics is not
/// silently driven by another model instead.
#[test]
fn a_file_with_its_own_activation_table_is_refused() {
    let mut settings = Settings::load(example("task1-no-passive")).unwrap();
    settings.activation = Some(Default::default());
    let jumper = Jumper::new(&settings).unwrap();
    let err = simulate_lagged(&jumper, 2e-2, &SimOptions::default()).expect_err("refused");
    assert!(
        matches!(err.kind, SimErrorKind::InvalidSettings(_)),
        "{err}"
    );
    assert!(err.to_string().contains("[activation] table"), "{err}");
}

/// A series built by hand keeps one value per name whatever the row gives.
#[test]
fn a_series_row_has_one_value_per_name() {
    let mut series = actuator::ModelSeries::new(vec!["a".into(), "b".into()]);
    series.push_row(&[1.0]);
    series.push_row(&[2.0, 3.0, 4.0]);
    assert_eq!(series.len(), 2);
    assert!(series.row(0).unwrap()[1].is_nan());
    assert_eq!(series.row(1), Some(&[2.0, 3.0][..]));
    assert_eq!(series.column("b").map(|c| c.len()), Some(2));
    assert_eq!(series.row(2), None);
}
