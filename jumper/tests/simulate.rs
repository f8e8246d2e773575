//! Simulation: energy balance, ground reaction, integrator agreement,
//! accuracy of the default tolerances, failures as values.

use integrators::{Atol, Method, OdeProblem, Options, Output, solve_ivp};
use jumper::eom::Model;
use jumper::passive::GroundContact;
use jumper::settings::{Pose, Settings};
use jumper::simulate::{
    Integrator, Jumper, SimErrorKind, SimOptions, SimResult, State, simulate, simulate_jumper,
};
use jumper::statics::initial_settings;
use nalgebra::{Const, SVector};

mod common;
use common::example;

/// The example push-offs of `examples/settings` (statically initialized
/// default squat, then a hand-made extension that jumps a little).
fn push_off(ground: bool, ligament: bool) -> Settings {
    let name = match (ground, ligament) {
        (false, false) => "task1-no-passive",
        (true, false) => "task3-ground",
        (false, true) => "task5-ligament",
        (true, true) => "task7-ground-ligament",
    };
    let path = format!(
        "{}/examples/settings/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Settings::load(&path).unwrap()
}

fn tight(integrator: Integrator) -> SimOptions {
    SimOptions {
        integrator,
        rtol: 1e-12,
        atol: 1e-13,
        ..SimOptions::default()
    }
}

/// Kinetic energy from the bodies' velocities (not from the mass matrix).
fn kinetic_energy(model: &Model, q: &SVector<f64, 4>, u: &SVector<f64, 4>) -> f64 {
    let p = model.params();
    let masses = [p.m_foot, p.m_shank, p.m_thigh, p.m_trunk];
    let inertias = [p.i_foot, p.i_shank, p.i_thigh, p.i_trunk];
    model
        .body_states(q, u)
        .iter()
        .zip(masses.iter().zip(inertias))
        .map(|(b, (&m, i))| {
            0.5 * m * b.com_velocity.norm_squared() + 0.5 * i * b.angular_velocity.powi(2)
        })
        .sum()
}

fn potential_energy(model: &Model, q: &SVector<f64, 4>) -> f64 {
    model.total_mass() * model.params().g * model.com(q).y
}

/// The jumper's state plus the actuator work W = int -T . u dt as a ninth state.
struct WithWork<'a>(&'a Jumper);

impl OdeProblem<Const<9>> for WithWork<'_> {
    fn dim(&self) -> Const<9> {
        Const
    }
    fn rhs(&mut self, t: f64, y: &SVector<f64, 9>, dy: &mut SVector<f64, 9>) {
        let x: State = y.fixed_rows::<8>(0).into_owned();
        let e = self.0.evaluate(t, &x);
        let u = x.fixed_rows::<4>(4);
        dy.fixed_rows_mut::<4>(0).copy_from(&u);
        dy.fixed_rows_mut::<4>(4).copy_from(&e.udot);
        // Generalized force of an extension torque is -T (B = -I).
        dy[8] = -e.actuator.dot(&u);
    }
}

#[test]
fn actuator_work_equals_the_change_of_mechanical_energy() {
    let settings = push_off(false, false);
    let jumper = Jumper::new(&settings).unwrap();
    let model = jumper.model();
    let mut y0 = SVector::<f64, 9>::zeros();
    y0.fixed_rows_mut::<8>(0).copy_from(&jumper.initial_state());
    let times: Vec<f64> = (0..=50).map(|i| i as f64 * 0.01).collect();
    let options = Options {
        rtol: 1e-11,
        atol: Atol::Scalar(1e-12),
        ..Options::default()
    };
    let sol = solve_ivp(
        Method::Radau5,
        &mut WithWork(&jumper),
        0.0,
        y0,
        0.5,
        &options,
        Output::Times(times),
        &mut [],
    )
    .unwrap();
    let energy = |y: &SVector<f64, 9>| {
        let q = y.fixed_rows::<4>(0).into_owned();
        let u = y.fixed_rows::<4>(4).into_owned();
        kinetic_energy(model, &q, &u) + potential_energy(model, &q)
    };
    let e0 = energy(&sol.y[0]);
    let mut scale: f64 = 0.0;
    for y in &sol.y {
        scale = scale.max((energy(y) - e0).abs());
    }
    assert!(scale > 50.0, "the push-off should do real work: {scale} J");
    for (t, y) in sol.t.iter().zip(&sol.y) {
        let de = energy(y) - e0;
        let w = y[8];
        assert!(
            (de - w).abs() < 1e-7 * scale,
            "t = {t}: dE = {de} J, work = {w} J"
        );
    }
}

#[test]
fn ground_reaction_is_mass_times_mass_centre_acceleration_plus_gravity() {
    let settings = push_off(true, true);
    let result = simulate(&settings, &tight(Integrator::Radau)).unwrap();
    let model = Model::default();
    let m = model.total_mass();
    let g = model.params().g;
    let s = &result.samples;
    let h = s[1].t - s[0].t;
    let mut worst: f64 = 0.0;
    for i in 1..s.len() - 1 {
        let a = |k: usize| (s[i + 1].com[k] - 2.0 * s[i].com[k] + s[i - 1].com[k]) / (h * h);
        let f_t = m * a(0);
        let f_n = m * (a(1) + g);
        worst = worst
            .max((f_t - s[i].tangential_force).abs())
            .max((f_n - s[i].normal_force).abs());
    }
    // Central differences at h = 1 ms: truncation h^2/12 x'''' is well below 0.5 N here.
    assert!(worst < 0.5, "largest difference {worst} N");
    assert!(result.summary.max_normal_force > 1.2 * m * g);
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * scale.max(a.abs()).max(b.abs())
}

/// The summary numbers agree to `tol`, relative (forces relative to body weight).
fn assert_summaries_agree(a: &SimResult, b: &SimResult, tol: f64, what: &str) {
    let (x, y) = (&a.summary, &b.summary);
    let bw = x.body_weight;
    let pairs = [
        ("max_jump_height", x.max_jump_height, y.max_jump_height, 0.0),
        ("final_height", x.final_height, y.final_height, 0.0),
        (
            "final_vertical_velocity",
            x.final_vertical_velocity,
            y.final_vertical_velocity,
            0.0,
        ),
        (
            "final_normal_force",
            x.final_normal_force,
            y.final_normal_force,
            bw,
        ),
        (
            "final_tangential_force",
            x.final_tangential_force,
            y.final_tangential_force,
            bw,
        ),
        (
            "min_normal_force",
            x.min_normal_force,
            y.min_normal_force,
            bw,
        ),
        (
            "max_normal_force",
            x.max_normal_force,
            y.max_normal_force,
            bw,
        ),
    ];
    for (name, p, q, scale) in pairs {
        assert!(close(p, q, scale, tol), "{what}: {name} {p} vs {q}");
    }
    match (x.normal_force_zero_time, y.normal_force_zero_time) {
        (Some(p), Some(q)) => assert!((p - q).abs() < tol, "{what}: takeoff {p} vs {q}"),
        (None, None) => {}
        other => panic!("{what}: takeoff {other:?}"),
    }
    let joints = |v: &[jumper::summary::LimitViolation]| -> Vec<&str> {
        v.iter().map(|l| l.joint).collect()
    };
    assert_eq!(
        joints(&x.hyperextension),
        joints(&y.hyperextension),
        "{what}"
    );
    assert_eq!(joints(&x.hyperflexion), joints(&y.hyperflexion), "{what}");
}

#[test]
fn radau_bdf_and_dopri_agree_on_a_jump_without_passive_torques() {
    let settings = push_off(false, false);
    let jumper = Jumper::new(&settings).unwrap();
    let reference = simulate_jumper(&jumper, &tight(Integrator::Radau)).unwrap();
    assert!(
        reference.summary.max_jump_height > 0.0,
        "{:?}",
        reference.summary
    );
    for integrator in Integrator::ALL {
        let r = simulate_jumper(
            &jumper,
            &SimOptions {
                integrator,
                ..SimOptions::default()
            },
        )
        .unwrap();
        assert_summaries_agree(&r, &reference, 1e-6, integrator.name());
    }
}

#[test]
fn default_tolerances_are_accurate_to_1e_6() {
    // Every passive combination: the ground torque's kink (task 3) converges
    // worst. Forces are compared relative to body weight (F_T(tf) is near 0).
    for (ground, ligament) in [(false, false), (true, false), (false, true), (true, true)] {
        let settings = push_off(ground, ligament);
        let jumper = Jumper::new(&settings).unwrap();
        let default = simulate_jumper(&jumper, &SimOptions::default()).unwrap();
        let reference = simulate_jumper(&jumper, &tight(Integrator::Radau)).unwrap();
        assert_summaries_agree(&default, &reference, 1e-6, "default vs tight");
    }
}

#[test]
fn output_grid_is_the_step_and_ends_at_the_duration() {
    let settings = push_off(false, false);
    let r = simulate(&settings, &SimOptions::default()).unwrap();
    assert_eq!(r.samples.len(), 501);
    assert_eq!(r.samples[0].t, 0.0);
    assert_eq!(r.samples.last().unwrap().t, 0.5);
    let r = simulate(
        &settings,
        &SimOptions {
            output_step: 0.003,
            ..SimOptions::default()
        },
    )
    .unwrap();
    assert_eq!(r.samples.last().unwrap().t, 0.5);
    assert!((r.samples[1].t - 0.003).abs() < 1e-15);
}

#[test]
fn jump_height_follows_seed_equation_4() {
    let settings = push_off(false, false);
    let r = simulate(&settings, &SimOptions::default()).unwrap();
    let s = &r.summary;
    let g = Model::default().params().g;
    let v = s.final_vertical_velocity;
    let want = s.final_height + v.signum() * v * v / (2.0 * g) - s.standing_height;
    assert_eq!(s.max_jump_height, want);
    assert!((s.standing_height - 1.0743).abs() < 1e-4);
}

#[test]
fn takeoff_is_located_where_the_normal_force_crosses_zero() {
    // The example push-off pulls on the floor (F_N < 0) before the end.
    let settings = push_off(false, false);
    let jumper = Jumper::new(&settings).unwrap();
    let r = simulate_jumper(&jumper, &SimOptions::default()).unwrap();
    let t = r.summary.normal_force_zero_time.expect("takes off");
    assert!(t > 0.0 && t < 0.5);
    // F_N at the located time is zero to round-off relative to body weight,
    // evaluated independently from the tight run's samples around it.
    let fine = simulate_jumper(
        &jumper,
        &SimOptions {
            output_step: 1e-4,
            ..tight(Integrator::Radau)
        },
    )
    .unwrap();
    let i = fine
        .samples
        .iter()
        .position(|s| s.normal_force <= 0.0)
        .unwrap();
    assert!(fine.samples[i - 1].t <= t + 1e-9 && t <= fine.samples[i].t + 1e-9);
}

#[test]
fn hyperextension_is_reported_with_its_time() {
    // Strong knee extension with ligaments off drives the knee past 0.
    let mut settings = initial_settings(Pose::default(), false, false).unwrap();
    for node in settings.controls.knee.iter_mut() {
        *node += 400.0;
    }
    let r = simulate(&settings, &SimOptions::default()).unwrap();
    let knee = r
        .summary
        .hyperextension
        .iter()
        .find(|v| v.joint == "knee")
        .expect("the knee hyperextends");
    assert!(knee.time > 0.0 && knee.time < 0.5);
    assert!(knee.extreme_deg < 0.0);
    // The first sample after the reported time is past the limit.
    let s = r.samples.iter().find(|s| s.t >= knee.time).unwrap();
    assert!(s.q[2] < 0.0, "{}", s.q[2]);
}

#[test]
fn step_budget_failure_keeps_the_partial_time_series() {
    let settings = push_off(false, false);
    let options = SimOptions {
        max_steps: 20,
        ..SimOptions::default()
    };
    let e = simulate(&settings, &options).unwrap_err();
    assert!(matches!(e.kind, SimErrorKind::Integration(_)), "{e}");
    let partial = e.partial.as_ref().expect("partial result");
    assert!(!partial.samples.is_empty());
    assert!(e.t > 0.0 && e.t < 0.5);
    assert!(partial.summary.final_time <= e.t);
    assert!(e.to_string().contains("t = "), "{e}");
}

#[test]
fn overflowing_passive_torque_is_a_typed_error() {
    let mut settings = initial_settings(Pose::default(), true, false).unwrap();
    settings.passive.ground_contact = Some(GroundContact {
        stiffness: 1e308,
        damping: 1e308,
    });
    // Less toe torque than needed: the heel goes into the floor.
    for node in settings.controls.toe.iter_mut() {
        *node -= 50.0;
    }
    match simulate(&settings, &SimOptions::default()) {
        Err(e) => {
            assert!(
                matches!(
                    e.kind,
                    SimErrorKind::NonFiniteTorque(_) | SimErrorKind::Integration(_)
                ),
                "{e}"
            );
            assert!(e.partial.is_some());
        }
        Ok(r) => panic!("expected a failure, got {:?}", r.summary),
    }
}

#[test]
fn bad_options_are_errors_not_panics() {
    let settings = push_off(false, false);
    for options in [
        SimOptions {
            rtol: -1.0,
            ..SimOptions::default()
        },
        SimOptions {
            atol: f64::NAN,
            ..SimOptions::default()
        },
        SimOptions {
            output_step: 0.0,
            ..SimOptions::default()
        },
    ] {
        let e = simulate(&settings, &options).unwrap_err();
        assert!(matches!(e.kind, SimErrorKind::InvalidOptions(_)), "{e}");
    }
}

#[test]
fn samples_are_the_evaluation_and_points_of_their_state_bit_for_bit() {
    // The sample path computes the generated terms and the points in one
    // call; it must give exactly what the separate functions give, so that
    // a summary computed from either agrees to the last bit.
    let settings = push_off(true, true);
    let jumper = Jumper::new(&settings).unwrap();
    let r = simulate_jumper(&jumper, &SimOptions::default()).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for s in r.samples.iter().step_by(7) {
        let mut y = State::zeros();
        for j in 0..4 {
            y[j] = s.q[j];
            y[4 + j] = s.u[j];
        }
        let e = jumper.evaluate(s.t, &y);
        let q = y.fixed_rows::<4>(0).into_owned();
        let points: Vec<f64> = jumper
            .model()
            .points(&q)
            .iter()
            .flat_map(|p| [p.x, p.y])
            .collect();
        let flat: Vec<f64> = s.points.iter().flatten().copied().collect();
        assert_eq!(bits(&flat), bits(&points), "points at t = {}", s.t);
        assert_eq!(
            bits(&s.udot),
            bits(e.udot.as_slice()),
            "udot at t = {}",
            s.t
        );
        assert_eq!(
            bits(&[s.normal_force, s.tangential_force]),
            bits(&[e.ground_force.y, e.ground_force.x]),
            "ground force at t = {}",
            s.t
        );
        assert_eq!(
            bits(&[s.com[0], s.com[1], s.com_velocity[0], s.com_velocity[1]]),
            bits(&[
                e.terms.com.x,
                e.terms.com.y,
                e.terms.com_velocity.x,
                e.terms.com_velocity.y
            ]),
            "mass centre at t = {}",
            s.t
        );
        let splines = settings.controls.splines().unwrap();
        let one_by_one: Vec<f64> = splines.iter().map(|c| c.value(s.t)).collect();
        assert_eq!(
            bits(&s.actuator),
            bits(&one_by_one),
            "controls at t = {}",
            s.t
        );
    }
}

#[test]
fn spd_solve_agrees_with_nalgebra_and_rejects_indefinite_matrices() {
    use jumper::simulate::{Joints, solve_spd};
    use nalgebra::Matrix4;
    // Mass matrices along a jump (condition numbers up to ~1e3), and a few
    // made-up SPD matrices A A^T + eps I.
    let settings = push_off(true, true);
    let jumper = Jumper::new(&settings).unwrap();
    let r = simulate_jumper(&jumper, &SimOptions::default()).unwrap();
    let mut matrices: Vec<Matrix4<f64>> = r
        .samples
        .iter()
        .step_by(50)
        .map(|s| jumper.model().mass_matrix(&Joints::from(s.q)))
        .collect();
    for k in 1..5 {
        let a = Matrix4::from_fn(|i, j| ((i * 7 + j * 3 + k) % 5) as f64 - 2.0);
        matrices.push(a * a.transpose() + Matrix4::identity() * 1e-3 * k as f64);
    }
    let b = Joints::new(1.0, -2.0, 3.0, -4.0);
    for m in &matrices {
        let want = m.cholesky().unwrap().solve(&b);
        let got = solve_spd(m, &b).unwrap();
        let residual = (m * got - b).norm() / (m.norm() * got.norm());
        assert!(residual < 1e-15, "residual {residual}");
        assert!(
            (got - want).norm() <= 1e-10 * want.norm(),
            "{got} vs {want}"
        );
    }
    let mut indefinite = matrices[0];
    indefinite[(2, 2)] = -1.0;
    assert_eq!(solve_spd(&indefinite, &b), None);
    let mut nan = matrices[0];
    nan[(1, 1)] = f64::NAN;
    assert_eq!(solve_spd(&nan, &b), None);
    assert_eq!(solve_spd(&Matrix4::zeros(), &b), None);
}

/// Internal numerical differentiation (what the optimizer's derivatives
/// use): replaying a simulation's recorded Radau steps repeats it to the
/// bit, and replayed runs are a smooth function of a node, so their
/// forward differences agree with the derivative of tight adaptive runs at
/// any difference step, down to where rounding takes over.
#[test]
fn replayed_simulations_repeat_and_differentiate_smoothly() {
    let settings = push_off(true, true);
    let recording = SimOptions {
        record_steps: true,
        ..SimOptions::default()
    };
    let nominal = simulate(&settings, &recording).unwrap();
    let replay = SimOptions {
        replay: nominal.steps.clone(),
        ..SimOptions::default()
    };
    assert!(replay.replay.as_ref().is_some_and(|s| s.len() > 50));
    let again = simulate(&settings, &replay).unwrap();
    assert_eq!(again.summary, nominal.summary);
    assert_eq!(again.samples, nominal.samples);

    // d F_N(tf) / d (knee node 5), N per N m: the optimizer's most
    // sensitive row (the squat is unstable).
    let moved = |d: f64| {
        let mut s = settings.clone();
        s.controls.knee[5] += d;
        s
    };
    let force = |s: &Settings, o: &SimOptions| simulate(s, o).unwrap().summary.final_normal_force;
    let tight = tight(Integrator::Radau);
    let d = 1e-3;
    let reference = (force(&moved(d), &tight) - force(&moved(-d), &tight)) / (2.0 * d);
    let f0 = nominal.summary.final_normal_force;
    for step in [1e-4, 1e-6] {
        let replayed = (force(&moved(step), &replay) - f0) / step;
        println!("step {step:e}: reference {reference:.6}, replayed {replayed:.6}");
        assert!(
            (replayed - reference).abs() <= 1e-3 * reference.abs(),
            "step {step}: replayed {replayed}, reference {reference}"
        );
    }
    // No jumps along a line of small moves: the largest second difference
    // of F_N(tf) over 40 moves of 1e-5 N m. Measured: 4.2e-8 N replayed;
    // 1.7e-4 N adaptive, where the step sequence changes along the line.
    let second_difference = |o: &SimOptions| {
        let f: Vec<f64> = (0..40).map(|k| force(&moved(k as f64 * 1e-5), o)).collect();
        f.windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
            .fold(0.0, f64::max)
    };
    let replayed = second_difference(&replay);
    println!(
        "largest second difference: replayed {replayed:e} N, adaptive {:e} N",
        second_difference(&SimOptions::default())
    );
    assert!(replayed < 1e-6, "replayed second difference {replayed} N");
}

/// The heel's highest point (task 9: "are you able to get the heel to rise
/// above the floor?") is the foot's rotation about the toe: the heel lies
/// `heel_back` behind the toe with the foot flat, so it stands
/// `heel_back sin(-q_toe)` above the floor. A static hold never lifts it.
#[test]
fn the_highest_heel_is_the_foot_rotated_about_the_toe() {
    for name in ["task1-no-passive", "task9-knee-hip-only", "static-default"] {
        let settings = Settings::load(example(name)).unwrap();
        let r = simulate(&settings, &SimOptions::default()).unwrap();
        let heel_back = settings.model().params().heel_back;
        let (want, at) = r
            .samples
            .iter()
            .map(|s| (heel_back * (-s.q[0]).sin(), s.t))
            .fold(
                (f64::NEG_INFINITY, 0.0),
                |a, b| if b.0 > a.0 { b } else { a },
            );
        let s = &r.summary;
        assert!(
            (s.max_heel_height - want).abs() < 1e-12,
            "{name}: {} vs {want}",
            s.max_heel_height
        );
        assert!((s.max_heel_height_time - at).abs() < 1e-12, "{name}");
        let text = s.to_text();
        if name == "static-default" {
            assert!(want.abs() < 1e-9, "{want}");
            assert!(text.contains("heel rises           no"), "{text}");
        } else {
            assert!(want > 0.05, "{name}: the heel rises, {want}");
            assert!(text.contains("heel rises to"), "{text}");
        }
    }
}
