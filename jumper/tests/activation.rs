//! Activation dynamics in front of the joint torques (`jumper::activation`):
//! against the closed-form solution of seed Eq. 3, against the statics, and
//! against the torque-driven simulation in the limit of instant activation.

use integrators::{Method, Options, Output, solve_ivp};
use jumper::activation::{ActivatedJumper, ActivationDynamics, PeakTorques, simulate_activated};
use jumper::eom::NQ;
use jumper::optimize::Envelopes;
use jumper::settings::{Pose, Settings};
use jumper::simulate::{Joints, Jumper, NY, SimOptions, simulate};
use jumper::statics;

const SLOW: ActivationDynamics = ActivationDynamics {
    tau_rise: 0.02,
    tau_fall: 0.2,
};

fn task1() -> Settings {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/settings/task1-no-passive.toml"
    );
    Settings::load(path).unwrap()
}

/// Peaks far above every torque of the task files, so no excitation is
/// clipped and instant activation gives back the torque curves exactly.
fn unclipped() -> PeakTorques {
    PeakTorques {
        extension: Joints::repeat(1000.0),
        flexion: Joints::repeat(1000.0),
    }
}

#[test]
fn activation_follows_the_closed_form_of_eq_3() {
    // Constant excitations (the static torques) with every activation
    // starting at zero: Eq. 3 is then linear in a, a' = k (x - a) with
    // k = x / tau_rise + 1 / tau_fall, so a(t) = x (1 - exp(-k t)). The
    // activations do not depend on the skeleton, which falls meanwhile.
    let settings = statics::initial_settings(Pose::default(), false, false)
        .expect("the default pose initializes");
    let jumper = Jumper::new(&settings).unwrap();
    let peaks = PeakTorques::of_envelopes(&Envelopes::DEFAULT);
    let mut ode = ActivatedJumper::new(&jumper, SLOW, peaks);
    let (x_ext, x_flex) = ode.excitations(0.0);
    assert!(x_ext.iter().all(|&x| x > 0.05 && x < 1.0), "{x_ext}");
    // Extensors start off (they rise), flexors fully on (they fall: x = 0
    // gives a(t) = exp(-t / tau_fall)).
    let mut y0 = ode.initial_state();
    y0.rows_mut(NY, NQ).fill(0.0);
    y0.rows_mut(NY + NQ, NQ).fill(1.0);
    let t = 0.1;
    let options = Options::with_tol(1e-10, 1e-12);
    let solution = solve_ivp(
        Method::Radau5,
        &mut ode,
        0.0,
        y0,
        t,
        &options,
        Output::Times(vec![t]),
        &mut [],
    )
    .unwrap();
    let y = solution.y.last().unwrap();
    // Only the extensors are excited at the squat.
    assert!(x_flex.iter().all(|&x| x == 0.0));
    for j in 0..NQ {
        for (x, a0, a) in [(x_ext[j], 0.0, y[NY + j]), (0.0, 1.0, y[NY + NQ + j])] {
            let k = x / SLOW.tau_rise + 1.0 / SLOW.tau_fall;
            let exact = x + (a0 - x) * (-k * t).exp();
            assert!((a - exact).abs() < 1e-8, "joint {j}: {a} vs {exact}");
        }
    }
    assert!(y[NY + 3] > 0.5 * x_ext[3] && y[NY + NQ + 3] < 0.7);
}

#[test]
fn a_static_file_stays_still_with_activation_dynamics() {
    // Each activation starts at its excitation, so the static torques hold
    // the pose (statics::initial_settings solves for them independently).
    for (ground, ligament) in [(false, false), (true, false), (false, true), (true, true)] {
        let settings = statics::initial_settings(Pose::default(), ground, ligament).unwrap();
        let jumper = Jumper::new(&settings).unwrap();
        let peaks = PeakTorques::of_envelopes(&Envelopes::DEFAULT);
        let run = simulate_activated(&jumper, SLOW, peaks, &SimOptions::default()).unwrap();
        let y0 = ActivatedJumper::new(&jumper, SLOW, peaks).initial_state();
        let drift = (run.final_state - y0).amax();
        assert!(
            drift < 1e-6,
            "ground {ground}, ligament {ligament}: drift {drift}"
        );
    }
}

#[test]
fn instant_activation_gives_back_the_torque_driven_jump() {
    // The activations lag their excitations by about tau / (1 + x), so the
    // jump's difference from the torque-driven one is first order in tau:
    // halving tau halves it.
    let settings = task1();
    let jumper = Jumper::new(&settings).unwrap();
    let options = SimOptions::default();
    let reference = simulate(&settings, &options).unwrap().summary;
    let reference_height =
        jumper.jump_height(reference.final_height, reference.final_vertical_velocity);
    let gap = |tau: f64| {
        let dynamics = ActivationDynamics {
            tau_rise: tau,
            tau_fall: tau,
        };
        let run = simulate_activated(&jumper, dynamics, unclipped(), &options).unwrap();
        (run.jump_height - reference_height).abs()
    };
    let gaps = [gap(1e-3), gap(5e-4), gap(2.5e-4)];
    for pair in gaps.windows(2) {
        let ratio = pair[1] / pair[0];
        assert!((0.42..0.58).contains(&ratio), "gaps {gaps:?}");
    }
    // A 1 ms lag moves this jump by millimetres ...
    assert!(gaps[0] > 1e-3, "gaps {gaps:?}");
    // ... and the gap goes to zero, not to an offset: at 1 us it is at the
    // level of the two simulations' tolerances.
    let at_1us = gap(1e-6);
    assert!(at_1us < 1e-5, "gap at 1 us: {at_1us} m");
}

#[test]
fn bad_time_constants_are_an_error() {
    let jumper = Jumper::new(&task1()).unwrap();
    for (rise, fall) in [(0.0, 0.2), (0.02, -1.0), (f64::NAN, 0.2)] {
        let dynamics = ActivationDynamics {
            tau_rise: rise,
            tau_fall: fall,
        };
        let e =
            simulate_activated(&jumper, dynamics, unclipped(), &SimOptions::default()).unwrap_err();
        assert!(e.to_string().contains("time constants"), "{e}");
    }
}

#[test]
fn bad_peaks_and_tolerances_are_errors_that_say_which() {
    let jumper = Jumper::new(&task1()).unwrap();
    for (j, side, value) in [
        (2, "extension", 0.0),
        (1, "flexion", f64::NAN),
        (3, "flexion", -5.0),
    ] {
        let mut peaks = unclipped();
        match side {
            "extension" => peaks.extension[j] = value,
            _ => peaks.flexion[j] = value,
        }
        let e = simulate_activated(&jumper, SLOW, peaks, &SimOptions::default()).unwrap_err();
        let joint = ["toe", "ankle", "knee", "hip"][j];
        let message = e.to_string();
        assert!(
            message.contains(&format!("the {joint}'s {side} peak")),
            "{message}"
        );
    }
    let options = SimOptions {
        rtol: -1.0,
        ..SimOptions::default()
    };
    let e = simulate_activated(&jumper, SLOW, unclipped(), &options).unwrap_err();
    assert!(e.to_string().contains("rtol"), "{e}");
}

#[test]
fn the_state_is_the_skeleton_then_the_activations() {
    let jumper = Jumper::new(&task1()).unwrap();
    let peaks = PeakTorques {
        extension: Joints::new(100.0, 200.0, 300.0, 400.0),
        flexion: Joints::new(10.0, 20.0, 30.0, 40.0),
    };
    let ode = ActivatedJumper::new(&jumper, SLOW, peaks);
    let mut y = ode.initial_state();
    assert_eq!(ActivatedJumper::skeleton(&y), jumper.initial_state());
    // Rows NY.. are the extensors, NY + NQ.. the flexors, toe to hip.
    y.rows_mut(NY, 2 * NQ).fill(0.0);
    y[NY + 2] = 0.5; // knee extensor at half: +150 N m
    y[NY + NQ + 3] = 0.25; // hip flexor at a quarter: -10 N m
    assert_eq!(ode.torques(&y), Joints::new(0.0, 0.0, 150.0, -10.0));
    // Clipping: the task-1 hip asks for up to 263 N m, above a 100 N m
    // extensor, so its excitation saturates at 1.
    let small = Joints::repeat(100.0);
    let clipped = ActivatedJumper::new(
        &jumper,
        SLOW,
        PeakTorques {
            extension: small,
            flexion: small,
        },
    );
    let hip_max = (0..=500)
        .map(|i| clipped.excitations(f64::from(i) * 1e-3).0[3])
        .fold(0.0, f64::max);
    assert_eq!(hip_max, 1.0);
    // The envelopes' peaks are E T0 (1.4 times the isometric torque).
    let e = Envelopes::DEFAULT;
    let of = PeakTorques::of_envelopes(&e);
    assert_eq!(of.extension[2], 1.4 * e.knee.extension_t0);
    assert_eq!(of.flexion[0], 1.4 * e.toe.flexion_t0);
}
