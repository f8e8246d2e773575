//! The lab's driver kit with an actuator model of the user's own
//! (`examples/lagged_torques.rs`: torques that follow their curves with a
//! first-order lag): checked against the plain simulation, which it must
//! approach as the lag vanishes, and against its own statics.

#[allow(dead_code)]
#[path = "../examples/lagged_torques.rs"]
mod lagged_torques;

mod common;

use common::example;
use jumper::settings::Settings;
use jumper::simulate::{self, Jumper, SimOptions};
use lagged_torques::simulate_lagged;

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
