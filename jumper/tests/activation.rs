//! Activation dynamics in front of the joint torques (`jumper::activation`):
//! against the closed-form solution of seed Eq. 3, against the statics, and
//! against the torque-driven simulation in the limit of instant activation.

use integrators::{Method, Options, Output, solve_ivp};
use jumper::activation::{
    ActivatedJumper, ActivationDynamics, ActivationSettings, PeakTorques, simulate_activated,
};
use jumper::actuator::Actuated;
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
        force_velocity: None,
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
    let model = ActivatedJumper::new(&jumper, SLOW, peaks).unwrap();
    let (x_ext, x_flex) = model.excitations(0.0);
    let mut ode = Actuated::new(&jumper, &model).unwrap();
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
    // Each activation starts at the level that holds the pose, and the
    // static file's excitations stay there (statics::initial_settings
    // solves for them independently).
    for (ground, ligament) in [(false, false), (true, false), (false, true), (true, true)] {
        let settings = statics::initial_settings(Pose::default(), ground, ligament).unwrap();
        let jumper = Jumper::new(&settings).unwrap();
        let peaks = PeakTorques::of_envelopes(&Envelopes::DEFAULT);
        let run = simulate_activated(&jumper, SLOW, peaks, &SimOptions::default()).unwrap();
        let y0 = ActivatedJumper::new(&jumper, SLOW, peaks)
            .unwrap()
            .initial_state();
        let drift = (run.final_state - y0).amax();
        assert!(
            drift < 1e-6,
            "ground {ground}, ligament {ligament}: drift {drift}"
        );
    }
}

#[test]
fn every_activated_jump_starts_in_static_equilibrium() {
    // Whatever the curves ask for at t = 0, the activations start at the
    // levels that hold the pose: no joint accelerates and the floor carries
    // the body weight (F_N = m_total g), with each passive combination. The
    // curves here ask for 40 N m more than static at every joint (checked),
    // so starting each activation at its excitation fails this.
    for (ground, ligament) in [(false, false), (true, false), (false, true), (true, true)] {
        let mut settings = task1();
        // Task 1's first nodes are about static; these push at once.
        for curve in settings.controls.curves_mut() {
            curve[0] += 40.0;
        }
        settings.passive.ground = ground;
        settings.passive.ligament = ligament;
        let jumper = Jumper::new(&settings).unwrap();
        let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
        let model = ActivatedJumper::new(&jumper, SLOW, peaks).unwrap();
        let y0 = model.initial_state();
        let mut dy = y0;
        let mut ode = Actuated::new(&jumper, &model).unwrap();
        assert_eq!(ode.initial_state(), y0);
        integrators::OdeProblem::rhs(&mut ode, 0.0, &y0, &mut dy);
        let ode = model;
        let udot = dy.rows(NQ, NQ).amax();
        assert!(
            udot < 1e-9,
            "ground {ground}, ligament {ligament}: u' {udot}"
        );
        let skeleton = ActivatedJumper::skeleton(&y0);
        let f_n = jumper.normal_force_under(&skeleton, &ode.torques(&y0));
        let weight = settings.model().total_mass() * settings.model().params().g;
        assert!((f_n - weight).abs() < 1e-9 * weight, "{f_n} vs {weight}");
        // The curves do move the activations from there at once.
        assert!(dy.rows(NY, 2 * NQ).amax() > 0.01);
        let curves = jumper.actuator_torques(0.0);
        assert!((ode.torques(&y0) - curves).amax() > 10.0);
        assert!(ode.unheld_static_torques().is_empty());
    }
}

#[test]
fn a_static_torque_beyond_its_generator_is_reported_and_does_not_hold() {
    // Generators of 100 N m at rest cannot hold the default squat's knee
    // (about 136 N m) and hip (about 103 N m); the toe (85) and ankle (37)
    // hold.
    let settings = statics::initial_settings(Pose::default(), false, false).unwrap();
    let jumper = Jumper::new(&settings).unwrap();
    let small = Joints::repeat(100.0);
    let peaks = PeakTorques {
        extension: small,
        flexion: small,
        force_velocity: None,
    };
    let ode = ActivatedJumper::new(&jumper, SLOW, peaks).unwrap();
    let unheld = ode.unheld_static_torques();
    assert_eq!(
        unheld.iter().map(|u| u.joint).collect::<Vec<_>>(),
        vec![2, 3]
    );
    for u in &unheld {
        assert_eq!(u.maximum, 100.0);
        assert!(u.torque > 100.0, "{u:?}");
    }
    let y0 = ode.initial_state();
    let mut dy = y0;
    let mut ode = Actuated::new(&jumper, &ode).unwrap();
    integrators::OdeProblem::rhs(&mut ode, 0.0, &y0, &mut dy);
    assert!(dy.rows(NQ, NQ).amax() > 1.0, "the squat sinks");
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
        force_velocity: None,
    };
    let ode = ActivatedJumper::new(&jumper, SLOW, peaks).unwrap();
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
            force_velocity: None,
        },
    )
    .unwrap();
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

/// Eq. 3 inverted gives back the excitation that made a rate, over the
/// whole square of excitations and activations where Eq. 3 rises with the
/// excitation, and the same rate elsewhere (the forward form is
/// `ActivationDynamics::rate`); a fall faster than any excitation gives the
/// fastest, a rise faster than full excitation gives 1.
#[test]
fn excitation_for_inverts_eq_3() {
    for i in 0..=20 {
        for k in 0..=20 {
            let (x, a) = (f64::from(i) / 20.0, f64::from(k) / 20.0);
            let adot = SLOW.rate(x, a);
            let back = SLOW.excitation_for(a, adot);
            // The excitation found makes the same rate; where Eq. 3 rises
            // with x (its larger root) it is the excitation itself.
            let same_rate = (SLOW.rate(back, a) - adot).abs() < 1e-9 * (1.0 + adot.abs());
            assert!(same_rate, "x {x}, a {a}: {back}");
            // (At the vertex the root is double and found to ~sqrt(eps) only.)
            let rising = (2.0 * x - a) / SLOW.tau_rise + 1.0 / SLOW.tau_fall > 0.5;
            assert!(!rising || (back - x).abs() < 1e-9, "x {x}, a {a}: {back}");
        }
    }
    // Too fast a fall: the fastest there is, over a grid of excitations
    // (with a = 0.5 a little excitation falls faster than none).
    let fastest = SLOW.excitation_for(0.5, -1e3);
    for i in 0..=100 {
        let y = f64::from(i) / 100.0;
        assert!(
            SLOW.rate(fastest, 0.5) <= SLOW.rate(y, 0.5) + 1e-12,
            "{fastest} vs {y}"
        );
    }
    assert_eq!(SLOW.excitation_for(0.05, -1e3), 0.0);
    assert_eq!(SLOW.excitation_for(0.5, 1e3), 1.0);
    // A curve value for a settled, isometric torque is that torque (with
    // force-velocity the maximum at rest is T0); a rising one asks for
    // more, a torque on a fast-extending joint (less capacity) too.
    let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
    let knee = |torque, rate, u| peaks.curve_for(&SLOW, 2, (torque, rate), (u, 0.0));
    assert!((knee(200.0, 0.0, 0.0) - 200.0).abs() < 1e-9);
    assert!((knee(-100.0, 0.0, 0.0) + 100.0).abs() < 1e-9);
    assert!(knee(200.0, 1000.0, 0.0) > 200.0);
    assert!(knee(200.0, 0.0, -10.0) > 200.0);
    // Beyond the maximum (470 N m at rest), falling or not: saturated.
    assert_eq!(knee(1000.0, -2000.0, 0.0), 470.0);
    assert_eq!(knee(-1000.0, 2000.0, 0.0), -250.0);
    assert_eq!(knee(0.0, -5.0, 0.0), 0.0);
}

/// Along a made-up activation `a(t)` on a moving joint, the torque
/// `a m(u(t))` (either generator, the speed's sign either way) and its
/// rate give back an excitation whose Eq. 3 rate is `a'(t)`: the chain rule
/// of `curve_for` through the moving maximum, checked by an independent
/// central difference of `maxima`.
#[test]
fn curve_for_follows_a_moving_maximum() {
    let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
    let (rest_ext, rest_flex) = peaks.maxima(2, 0.0);
    let a = |t: f64| 0.5 + 0.2 * (3.0 * t).sin();
    let da = |t: f64| 0.6 * (3.0 * t).cos();
    for (speed_sign, extensor) in [(1.0, true), (-1.0, true), (1.0, false), (-1.0, false)] {
        let u = |t: f64| speed_sign * (1.0 + 8.0 * t);
        let du = 8.0 * speed_sign;
        let most = |w: f64| {
            let (e, f) = peaks.maxima(2, w);
            if extensor { e } else { f }
        };
        for i in 1..10 {
            let t = 0.05 * f64::from(i);
            let h = 1e-5;
            let dmost = (most(u(t) + h) - most(u(t) - h)) / (2.0 * h) * du;
            let magnitude = a(t) * most(u(t));
            let rate = da(t) * most(u(t)) + a(t) * dmost;
            let sign = if extensor { 1.0 } else { -1.0 };
            let curve = peaks.curve_for(&SLOW, 2, (sign * magnitude, sign * rate), (u(t), du));
            let x = curve.abs() / if extensor { rest_ext } else { rest_flex };
            let back = SLOW.rate(x, a(t));
            assert!(
                (back - da(t)).abs() < 1e-3,
                "speed {speed_sign}, extensor {extensor}, t {t}: a' {back} vs {}",
                da(t)
            );
        }
    }
}

/// The generator's torque-velocity curve is the envelope's hyperbola except
/// on the eccentric side of zero speed, within `ZERO_SPEED_ROUNDING
/// omega_max`, where it rounds the corner from below: never above the
/// envelope, and its first and second derivatives continuous at both ends
/// of the band (the envelope's slope jumps 4.3-fold at zero).
#[test]
fn the_generator_curve_rounds_the_zero_speed_corner_from_below() {
    use jumper::activation::{ZERO_SPEED_ROUNDING, generator_maximum};
    let e = Envelopes::DEFAULT;
    let (t0, omega_max) = (e.knee.extension_t0, e.knee.extension_omega_max);
    let f = |w: f64| generator_maximum(&e, t0, omega_max, w);
    let delta = ZERO_SPEED_ROUNDING * omega_max;
    for w in [-5.0, -1.01 * delta, 0.0, 0.1, 5.0, 19.0, 25.0] {
        assert_eq!(f(w), e.torque(t0, omega_max, w), "w {w}");
    }
    for i in 1..100 {
        let w = -delta * f64::from(i) / 100.0;
        let (ours, envelope) = (f(w), e.torque(t0, omega_max, w));
        assert!(ours <= envelope && ours > t0, "w {w}: {ours} vs {envelope}");
    }
    // One-sided first and second differences on either side of each end.
    let h = 1e-4 * delta;
    let slopes = |w: f64| ((f(w) - f(w - h)) / h, (f(w + h) - f(w)) / h);
    let curvatures = |w: f64| {
        let left = (f(w) - 2.0 * f(w - h) + f(w - 2.0 * h)) / (h * h);
        let right = (f(w + 2.0 * h) - 2.0 * f(w + h) + f(w)) / (h * h);
        (left, right)
    };
    let envelope_jump = {
        let g = |w: f64| e.torque(t0, omega_max, w);
        ((g(h) - g(0.0)) - (g(0.0) - g(-h))) / h
    };
    assert!(envelope_jump > 50.0, "{envelope_jump}");
    for end in [0.0, -delta] {
        let (l, r) = slopes(end);
        assert!(
            (l - r).abs() < 1e-3 * envelope_jump,
            "slope at {end}: {l} vs {r}"
        );
        let (l, r) = curvatures(end);
        let scale = l.abs().max(r.abs()).max(1.0);
        assert!(
            (l - r).abs() < 0.05 * scale,
            "curvature at {end}: {l} vs {r}"
        );
    }
}

/// With force-velocity (the default table's), a generator's maximum is the
/// Hill hyperbola of its joint, written out here from its parameters: T0
/// at rest, `T0 (1 - w / w_max) / (1 + w / (k w_max))` while it shortens,
/// above T0 when it is stretched; and no activated jump leaves the
/// envelope, however hard its curves push.
#[test]
fn force_velocity_scales_each_generator_by_its_envelope() {
    let e = Envelopes::DEFAULT;
    let peaks = ActivationSettings::default().peaks(&e);
    let knee = e.knee;
    let hill = |w: f64| {
        let x = w / knee.extension_omega_max;
        knee.extension_t0 * (1.0 - x) / (1.0 + x / e.curvature)
    };
    // Joint speeds are positive in flexion: extending at w is u = -w.
    for w in [0.0, 2.0, 5.0, 10.0, 19.0] {
        let (ext, _) = peaks.maxima(2, -w);
        assert!((ext - hill(w)).abs() < 1e-9 * knee.extension_t0, "w {w}");
    }
    assert_eq!(peaks.maxima(2, -knee.extension_omega_max).0, 0.0);
    let stretched = peaks.maxima(2, 5.0).0;
    assert!(stretched > knee.extension_t0 && stretched < 1.4 * knee.extension_t0);
    // The flexor mirrors it: full at rest, less while the knee flexes.
    assert!((peaks.maxima(2, 0.0).1 - knee.flexion_t0).abs() < 1e-9);
    assert!(peaks.maxima(2, 10.0).1 < knee.flexion_t0);
    let (ext, flex) = peaks.isometric();
    assert!((ext[3] - e.hip.extension_t0).abs() < 1e-9);
    assert!((flex[1] - e.ankle.flexion_t0).abs() < 1e-9);

    // Curves far beyond every generator: full excitation wherever they
    // push, and every sample's torque inside its envelope all the same
    // (while without force-velocity the same file leaves it).
    let mut settings = task1();
    for curve in settings.controls.curves_mut() {
        for (k, v) in curve.iter_mut().enumerate() {
            *v = if k % 4 < 2 { 2000.0 } else { -2000.0 };
        }
    }
    let worst = |table: ActivationSettings| {
        let result = simulate(&activated(settings.clone(), table), &SimOptions::default());
        let samples = match result {
            Ok(r) => r.samples,
            Err(err) => err.partial.expect("partial samples").samples,
        };
        assert!(samples.len() > 100);
        samples
            .iter()
            .flat_map(|s| (0..NQ).map(move |j| e.excess(j, s.u[j], s.actuator[j])))
            .fold(0.0, f64::max)
    };
    assert!(worst(ActivationSettings::default()) < 1e-9);
    let constant = ActivationSettings {
        force_velocity: false,
        ..Default::default()
    };
    assert!(worst(constant) > 10.0);
}

/// A settings file's `[activation]` table with these time constants.
fn activated(mut settings: Settings, table: ActivationSettings) -> Settings {
    settings.activation = Some(table);
    // Through the file format, as a user's file arrives.
    let text = settings.to_toml_string();
    let loaded = Settings::from_toml_str(&text, "activated.toml").unwrap();
    assert_eq!(loaded, settings, "round trip of\n{text}");
    loaded
}

/// `simulate` of a file with `[activation]` is the sixteen-state jump:
/// its samples end where `simulate_activated` (a plain solve to the end,
/// no events, no samples) ends, its actuator torques are the activations'
/// (equal to the static torques at t = 0, where each activation starts at
/// the level that holds the pose), and the jump differs from the
/// torque-driven one.
#[test]
fn an_activation_table_makes_simulate_integrate_the_activations() {
    let settings = activated(task1(), ActivationSettings::default());
    assert_eq!(settings.activation.unwrap().dynamics(), SLOW);
    let result = simulate(&settings, &SimOptions::default()).unwrap();

    let torque_driven = Jumper::new(&task1()).unwrap();
    let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
    // The reference a hundred times tighter: the plain solve at the
    // default rtol is 1.0e-6 off in the ankle's speed at tf (this path
    // 3.1e-7, both against rtol 1e-12).
    let tight = SimOptions {
        rtol: 1e-10,
        atol: 1e-11,
        ..SimOptions::default()
    };
    let reference = simulate_activated(&torque_driven, SLOW, peaks, &tight).unwrap();
    let last = result.samples.last().unwrap();
    assert_eq!(last.t, 0.5);
    let skeleton = ActivatedJumper::skeleton(&reference.final_state);
    // Two integrations of the same sixteen states (different Radau
    // settings, one with events): equal to 1e-6 relative. The speeds
    // reach 45 rad/s after task 1's take-off, where the pinned toe pulls.
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6 * b.abs().max(1.0);
    for j in 0..NQ {
        assert!(close(last.q[j], skeleton[j]), "q[{j}]");
        assert!(
            close(last.u[j], skeleton[NQ + j]),
            "u[{j}]: {} vs {}",
            last.u[j],
            skeleton[NQ + j]
        );
    }
    let torques = peaks.torques(&reference.final_state);
    for j in 0..NQ {
        assert!(
            close(last.actuator[j], torques[j]),
            "joint {j}: {} vs {}",
            last.actuator[j],
            torques[j]
        );
    }
    let height = torque_driven.jump_height(last.com[1], last.com_velocity[1]);
    assert!((height - reference.jump_height).abs() < 1e-6);

    // The jump starts from rest in static equilibrium: the first sample's
    // torques are the static ones (solved independently), not the curves'.
    let first = &result.samples[0];
    let curves = torque_driven.actuator_torques(0.0);
    let settings = task1();
    let holding = statics::static_torques(
        &settings.model(),
        &settings.passive.model(),
        settings.pose.q0(),
    )
    .unwrap();
    for (j, &wanted) in holding.iter().enumerate() {
        let given = first.actuator[j];
        assert!(
            (given - wanted).abs() < 1e-9,
            "joint {j}: {given} vs {wanted}"
        );
    }
    // (The file's first nodes are the static torques rounded to 0.1 N m.)
    assert!((curves - Joints::from(holding)).amax() > 1e-3);
    let plain = simulate(&task1(), &SimOptions::default()).unwrap().summary;
    assert!(
        (result.summary.max_jump_height - plain.max_jump_height).abs() > 1e-3,
        "activated {} m, torque-driven {} m",
        result.summary.max_jump_height,
        plain.max_jump_height
    );
}

/// In the limit of instant activation (1 us, unclipped peaks given in the
/// table) the file's jump is the torque-driven one: height and take-off.
#[test]
fn instant_activation_from_a_settings_file_is_the_torque_driven_jump() {
    let table = ActivationSettings {
        tau_rise: 1e-6,
        tau_fall: 1e-6,
        extension: Some([1000.0; NQ]),
        flexion: Some([1000.0; NQ]),
        force_velocity: false,
    };
    let options = SimOptions::default();
    let instant = simulate(&activated(task1(), table), &options).unwrap();
    let plain = simulate(&task1(), &options).unwrap();
    // The sixteen states were integrated (the fast activations take more
    // steps), and the jump is the same.
    assert!(instant.stats.rhs_evals > plain.stats.rhs_evals);
    let (instant, plain) = (instant.summary, plain.summary);
    assert!(
        (instant.max_jump_height - plain.max_jump_height).abs() < 1e-5,
        "{} vs {}",
        instant.max_jump_height,
        plain.max_jump_height
    );
    let (a, b) = (
        instant.normal_force_zero_time.unwrap(),
        plain.normal_force_zero_time.unwrap(),
    );
    assert!((a - b).abs() < 1e-5, "take-off {a} vs {b}");
}

/// A static file holds still with activation through `simulate` too, with
/// F_N the body's weight, for each passive combination.
#[test]
fn a_static_file_with_an_activation_table_stays_still() {
    for (ground, ligament) in [(false, false), (true, true)] {
        let base = statics::initial_settings(Pose::default(), ground, ligament).unwrap();
        let settings = activated(base.clone(), ActivationSettings::default());
        let result = simulate(&settings, &SimOptions::default()).unwrap();
        let plain = simulate(&base, &SimOptions::default()).unwrap();
        assert_ne!(result.stats, plain.stats, "not the sixteen-state path");
        let q0 = Pose::default().q0();
        for s in &result.samples {
            for (j, (q, q0)) in s.q.iter().zip(q0).enumerate() {
                assert!((q - q0).abs() < 1e-6, "t {}: q[{j}]", s.t);
            }
        }
        let s = &result.summary;
        assert!((s.final_normal_force - s.body_weight).abs() < 1e-4);
    }
}

/// The table's values are checked, each error naming its key and a line;
/// both optimizer methods search with the activation in the loop; the
/// command line reports the table.
#[test]
fn the_activation_table_is_checked_reported_and_searched_by_the_optimizer() {
    let base = task1().to_toml_string();
    let error = |table: &str| {
        let text = format!("{base}\n[activation]\n{table}\n");
        Settings::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string()
    };
    // The table's header line, or the key's own (TOML's errors give it).
    let header = base.lines().count() + 2;
    let lines = [
        format!("bad.toml:{header}:"),
        format!("bad.toml:{}:", header + 1),
    ];
    for (table, expected) in [
        ("tau_rise = 0.0", "`activation.tau_rise` must be positive"),
        ("tau_fall = -0.1", "`activation.tau_fall` must be positive"),
        (
            "extension = [300.0, 400.0, -1.0, 500.0]",
            "`activation.extension[2]` must be a positive",
        ),
        ("tau = 0.01", "unknown"),
        (
            "flexion = [1.0, 2.0]",
            "`activation.flexion`: invalid length 2",
        ),
    ] {
        let e = error(table);
        assert!(e.contains(expected), "{table}: {e}");
        assert!(lines.iter().any(|l| e.starts_with(l)), "{table}: {e}");
    }
    // An omitted constant takes its default.
    let text = format!("{base}\n[activation]\ntau_rise = 0.015\n");
    let a = Settings::from_toml_str(&text, "ok.toml")
        .unwrap()
        .activation
        .unwrap();
    assert_eq!((a.tau_rise, a.tau_fall), (0.015, SLOW.tau_fall));

    // Both methods search with the activation in the loop: each best is an
    // activated jump that `simulate` reproduces (a torque-driven
    // simulation of the same nodes jumps differently). The SQP starts
    // from guesses made excitations, without multiple shooting, with its
    // larger difference step.
    let settings = activated(task1(), ActivationSettings::default());
    use jumper::optimize::{ACTIVATED_FD_STEP, Method, OptimizeSettings, Optimizer};
    for (method, evaluations) in [(Method::Cmaes, 8), (Method::Sqp, 30)] {
        let config = OptimizeSettings {
            method,
            free_curves: vec!["knee".into()],
            max_evaluations: evaluations,
            population: 4,
            starts: 1,
            refine_fraction: 0.0,
            ..Default::default()
        };
        let optimizer = Optimizer::with_config(&settings, config.clone()).unwrap();
        if method == Method::Sqp {
            assert_eq!(optimizer.config().shooting_pieces, 0);
            assert_eq!(optimizer.config().fd_step, ACTIVATED_FD_STEP);
            // A larger step of the user's is kept.
            let coarse = OptimizeSettings {
                fd_step: 1e-3,
                ..config
            };
            let o = Optimizer::with_config(&settings, coarse).unwrap();
            assert_eq!(o.config().fd_step, 1e-3);
        }
        let result = optimizer.run(&std::sync::atomic::AtomicBool::new(false), |_| {});
        assert!(result.evaluations > 1, "{method:?}");
        if method == Method::Sqp {
            // The SQP's start ran and its best is no worse than the file by
            // the optimizer's own ranking (violation first).
            assert!(
                result
                    .phases
                    .iter()
                    .any(|p| p.phase == jumper::optimize::Phase::Start(0)),
                "{:?}",
                result.phases
            );
            let start = jumper::optimize::assess(&settings, optimizer.config());
            let best = &result.best.assessment;
            assert!(
                best.violation < start.violation
                    || (best.violation == start.violation && best.height >= start.height),
                "best {} m (violation {}), file {} m ({})",
                best.height,
                best.violation,
                start.height,
                start.violation
            );
        }
        let best = result.best;
        assert!(best.settings.activation.is_some());
        let again = simulate(&best.settings, &SimOptions::default()).unwrap();
        assert_eq!(again.summary.max_jump_height, best.assessment.height);
        let mut torque_driven = best.settings.clone();
        torque_driven.activation = None;
        let other = simulate(&torque_driven, &SimOptions::default()).unwrap();
        assert_ne!(other.summary.max_jump_height, best.assessment.height);
    }

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("activated.toml");
    settings.save(&path).unwrap();
    let run = |json: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_jumper"));
        c.args(["simulate", "--settings"]).arg(&path);
        if json {
            c.arg("--json");
        }
        let out = c.output().unwrap();
        String::from_utf8(out.stdout).unwrap()
    };
    let text = run(false);
    assert!(
        text.contains("activation           tau_rise 20 ms, tau_fall 200 ms"),
        "{text}"
    );
    let v: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    assert_eq!(v["activation"]["tau_fall"].as_f64(), Some(0.2));
    // `optimize` says how it searched: what the SQP made of the table.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["optimize", "--json", "--evaluations", "3", "--settings"])
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("best.toml"))
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let method = v["method"].as_str().unwrap();
    assert!(
        method.contains("guesses, each fitted by tracking") && method.contains("1e-4"),
        "{method}"
    );
}

/// Torques that make the activated integration blow up (generators of
/// 1e9 N m, curves asking for all of it) are an error that says when, and
/// the samples before the failure are kept.
#[test]
fn a_blow_up_with_activation_keeps_the_samples_before_it() {
    let mut settings = task1();
    settings.controls.knee = [1e9; 10];
    // At every speed: with force-velocity the knee extensor would fade
    // as the knee extends.
    let table = ActivationSettings {
        extension: Some([1e9; NQ]),
        force_velocity: false,
        ..ActivationSettings::default()
    };
    // A step cap keeps the debug test short: the default 200000 steps end
    // at t = 0.0297 s too, after 1.7 million right-hand sides.
    // A fine output step, so that samples fall before that point.
    let options = SimOptions {
        max_steps: 2000,
        output_step: 1e-5,
        ..SimOptions::default()
    };
    let e = simulate(&activated(settings, table), &options).unwrap_err();
    assert!(e.t > 0.0 && e.t < 0.5, "failed at {}", e.t);
    let message = e.to_string();
    assert!(message.contains("t ="), "{message}");
    let partial = e.partial.expect("the samples before the failure");
    let last = partial.samples.last().expect("some samples");
    assert!(last.t <= e.t && last.t > 0.0, "last sample {} s", last.t);
    assert!(
        partial
            .samples
            .iter()
            .all(|s| s.q.iter().all(|q| q.is_finite()))
    );
}

/// A non-finite torque is named with its joint and source, as in the
/// torque-driven jumper: the right-hand side records the first one it
/// meets (an infinite knee extensor activation here), which is what a
/// failed activated simulation reports.
#[test]
fn a_non_finite_torque_is_named_with_activation_too() {
    use integrators::OdeProblem;
    use jumper::simulate::TorqueSource;
    let jumper = Jumper::new(&task1()).unwrap();
    let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
    let model = ActivatedJumper::new(&jumper, SLOW, peaks).unwrap();
    let mut ode = Actuated::new(&jumper, &model).unwrap();
    let mut y = ode.initial_state();
    let mut dy = y;
    ode.rhs(0.0, &y, &mut dy);
    assert_eq!(ode.nonfinite(), None);
    y[NY + 2] = f64::INFINITY;
    ode.rhs(0.1, &y, &mut dy);
    let n = ode.nonfinite().expect("recorded");
    assert_eq!(
        (n.t, n.joint, n.source),
        (0.1, "knee", TorqueSource::Actuator)
    );
    // The first one stays.
    y[NY + 2] = 0.0;
    y[NY + 1] = f64::NAN;
    ode.rhs(0.2, &y, &mut dy);
    assert_eq!(ode.nonfinite().map(|n| n.joint), Some("knee"));
}

/// The time series of an activated jump (`timeseries.csv`) carries each
/// sample's excitations and activations: the excitations are the curves'
/// fractions of the generators' maxima at rest, the activations start at
/// the static levels and follow seed Eq. 3 from the excitations (checked
/// by the trapezoidal rule between the 1 ms samples, independent of the
/// integrator), and the actuator torques are what the activations give at
/// rest. A torque-driven file has none of these columns.
#[test]
fn the_activated_time_series_has_excitations_and_activations_that_follow_eq_3() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/settings/task7-ground-ligament.toml"
    );
    let plain = Settings::load(path).unwrap();
    let settings = activated(plain.clone(), ActivationSettings::default());
    let csv = |s: &Settings| {
        let result = simulate(s, &SimOptions::default()).unwrap();
        let mut out = Vec::new();
        jumper::simulate::write_csv(&result, &mut out).unwrap();
        String::from_utf8(out).unwrap()
    };
    let plain_csv = csv(&plain);
    assert!(!plain_csv.lines().next().unwrap().contains("a_ext"));
    let text = csv(&settings);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let joints = ["toe", "ankle", "knee", "hip"];
    let peaks = ActivationSettings::default().peaks(&Envelopes::DEFAULT);
    let (iso_ext, iso_flex) = peaks.isometric();
    let jumper = Jumper::new(&settings).unwrap();
    let holding = statics::static_torques(
        &settings.model(),
        &settings.passive.model(),
        settings.pose.q0(),
    )
    .unwrap();
    let (t, dt) = (col("t"), 1e-3);
    let mut errors = Vec::new();
    for (j, name) in joints.iter().enumerate() {
        let x = [
            col(&format!("x_ext_{name}")),
            col(&format!("x_flex_{name}")),
        ];
        let a = [
            col(&format!("a_ext_{name}")),
            col(&format!("a_flex_{name}")),
        ];
        // At rest, the static torque.
        let first = &rows[0];
        let torque = first[a[0]] * iso_ext[j] - first[a[1]] * iso_flex[j];
        assert!((torque - holding[j]).abs() < 1e-9, "{name}: {torque}");
        assert!((first[col(&format!("T_{name}"))] - holding[j]).abs() < 1e-9);
        for r in &rows {
            let curve = jumper.actuator_torques(r[t])[j];
            let want = [
                (curve / iso_ext[j]).clamp(0.0, 1.0),
                (-curve / iso_flex[j]).clamp(0.0, 1.0),
            ];
            for side in 0..2 {
                assert!(
                    (r[x[side]] - want[side]).abs() < 1e-12,
                    "{name} at {}",
                    r[t]
                );
                let v = r[a[side]];
                assert!((-1e-6..=1.0 + 1e-6).contains(&v), "{name} at {}: {v}", r[t]);
            }
        }
        // Eq. 3 between samples: a(t + dt) - a(t) against the trapezoid of
        // the rates (the rule's error is O(dt^3 a'''), larger at the
        // excitations' kinks).
        for w in rows.windows(2) {
            if (w[1][t] - w[0][t] - dt).abs() > 1e-12 {
                continue;
            }
            for side in 0..2 {
                let rate = |r: &Vec<f64>| SLOW.rate(r[x[side]], r[a[side]]);
                let step = w[1][a[side]] - w[0][a[side]];
                let trapezoid = 0.5 * dt * (rate(&w[0]) + rate(&w[1]));
                errors.push((step - trapezoid).abs());
            }
        }
    }
    // Task 7 activated: median 1.8e-9, 99th percentile 3.2e-6, worst
    // 2.5e-4 (the ankle flexor's excitation saturating at 0.459 s); a
    // wrong column is off by dt times a rate, 1e-3 and more.
    errors.sort_by(f64::total_cmp);
    let percentile_99 = errors[errors.len() * 99 / 100];
    let worst = errors[errors.len() - 1];
    assert!(
        percentile_99 < 1e-5,
        "Eq. 3, 99th percentile: {percentile_99}"
    );
    assert!(worst < 1e-3, "Eq. 3 by the trapezoidal rule: {worst}");
    // The activations moved (the file is not static).
    let knee = col("a_ext_knee");
    assert!((rows[0][knee] - rows[rows.len() / 2][knee]).abs() > 0.01);
}
