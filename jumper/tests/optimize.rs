//! The optimizer (issue 6): envelope shape, the [optimize] table, a small
//! problem with a known optimum found by an independent grid search,
//! constraints re-checked by re-simulation, locked curves, budgets and the
//! stop flag, and `jumper optimize` end to end. Budgets are tiny: debug
//! simulations take tens to hundreds of milliseconds.

mod common;

use std::process::Command;
use std::sync::atomic::AtomicBool;

use jumper::eom::Model;
use jumper::optimize::{
    Envelopes, Method, OptimizeSettings, Optimizer, Phase, StopReason, assess, envelope,
    envelope::JointEnvelope, guess, sqp,
};
use jumper::settings::{Pose, Settings};
use jumper::simulate::{SimOptions, simulate};
use jumper::statics;

fn static_settings() -> Settings {
    statics::initial_settings(Pose::default(), false, false).unwrap()
}

#[test]
fn the_envelope_has_the_hill_shape() {
    let e = Envelopes::DEFAULT;
    let JointEnvelope {
        extension_t0: t0,
        extension_omega_max: wmax,
        ..
    } = e.knee;
    // Extension speed is -u (angles positive in flexion).
    assert_eq!(e.limits(2, 0.0).1, t0);
    assert_eq!(e.limits(2, -wmax).1, 0.0);
    assert_eq!(e.limits(2, -2.0 * wmax).1, 0.0);
    // Concentric: decreasing and concave up (hyperbola).
    let mut last = t0;
    for i in 1..20 {
        let t = e.limits(2, -wmax * i as f64 / 20.0).1;
        assert!(t < last && t > 0.0, "{t} {last}");
        last = t;
    }
    let mid = e.limits(2, -wmax / 2.0).1;
    assert!(mid < t0 / 2.0, "hyperbola lies below the line: {mid}");
    // Eccentric: rises towards 1.4 T0, never above.
    let far = e.limits(2, 1e4).1;
    assert!((far / t0 - 1.4).abs() < 0.01, "{far}");
    assert!(e.limits(2, 5.0).1 > t0 && e.limits(2, 5.0).1 < 1.4 * t0);
    // Slope ratio at zero: 4.3 times the concentric slope.
    let h = 1e-6;
    let conc = (t0 - e.limits(2, -h).1) / h;
    let ecc = (e.limits(2, h).1 - t0) / h;
    assert!((ecc / conc - 4.3).abs() < 1e-3, "{}", ecc / conc);
    // Flexion side mirrors it with the flexion constants.
    assert_eq!(e.limits(2, 0.0).0, -e.knee.flexion_t0);
    assert_eq!(e.limits(2, e.knee.flexion_omega_max).0, 0.0);
    // Excess outside, zero inside.
    assert_eq!(e.excess(2, 0.0, t0), 0.0);
    assert!((e.excess(2, 0.0, t0 + 10.0) - 10.0).abs() < 1e-12);
    assert!((e.excess(2, 0.0, -e.knee.flexion_t0 - 5.0) - 5.0).abs() < 1e-12);
    // A NaN torque or speed is outside by any measure, never "inside".
    assert_eq!(e.excess(2, 0.0, f64::NAN), f64::INFINITY);
    assert_eq!(e.excess(2, f64::NAN, 0.0), f64::INFINITY);
}

/// Simulation mode's envelope warning: the knee held at 600 N m from the
/// squat is 130 N m past its isometric T0 (470 N m, `Envelopes::DEFAULT`'s
/// cited value) at t = 0, where the joint is still; the static torques are
/// inside every envelope; a file's own `[optimize.envelope]` is the one
/// checked.
#[test]
fn simulation_warns_where_a_torque_leaves_its_envelope() {
    let short = |mut s: Settings| {
        s.controls.duration = 0.1;
        s
    };
    let still = short(static_settings());
    let run = |s: &Settings| simulate(s, &SimOptions::default()).unwrap().samples;
    assert_eq!(envelope::check(&still, &run(&still)), []);

    let mut pushed = still.clone();
    pushed.controls.knee = [600.0; 10];
    let samples = run(&pushed);
    let found = envelope::check(&pushed, &samples);
    // The push spins every joint past its speeds; the knee is out at once.
    let knee = *found.iter().find(|e| e.joint == "knee").unwrap();
    assert_eq!(knee.first_time, 0.0);
    let t0 = Envelopes::DEFAULT.knee.extension_t0;
    assert!(knee.excess >= 600.0 - t0 - 1e-9, "{knee:?}");
    // The worst is a sample's torque against that sample's limits, and no
    // sample is further out.
    let at = samples.iter().find(|s| s.t == knee.time).unwrap();
    assert_eq!(knee.torque, at.actuator[2]);
    assert!((knee.max - (knee.torque - knee.excess)).abs() < 1e-9);
    for s in &samples {
        assert!(s.actuator[2] - Envelopes::DEFAULT.limits(2, s.u[2]).1 <= knee.excess);
    }
    assert!(knee.describe().contains("knee"), "{}", knee.describe());

    // The file's envelope: a knee T0 of 100 N m makes the static 135.5 N m
    // an excursion of about 35 N m at t = 0 (the jumper holds still).
    let mut text = still.to_toml_string();
    text.push_str(
        "\n[optimize.envelope.knee]\nextension_t0 = 100.0\nextension_omega_max = 20.0\n\
         flexion_t0 = 250.0\nflexion_omega_max = 26.6\n",
    );
    let weak = Settings::from_toml_str(&text, "weak.toml").unwrap();
    let found = envelope::check(&weak, &run(&weak));
    assert_eq!(found.len(), 1, "{found:?}");
    let static_knee = still.controls.knee[0];
    assert!(
        (found[0].excess - (static_knee - 100.0)).abs() < 1e-3,
        "{found:?}"
    );
}

#[test]
fn the_optimize_table_loads_saves_and_is_checked() {
    let mut text = static_settings().to_toml_string();
    text.push_str(
        "\n[optimize]\nfree_curves = [\"knee\", \"hip\"]\nfriction_coefficient = 0.5\n\
         [optimize.envelope.knee]\nextension_t0 = 450.0\nextension_omega_max = 19.0\n\
         flexion_t0 = 200.0\nflexion_omega_max = 18.0\n",
    );
    let s = Settings::from_toml_str(&text, "opt.toml").unwrap();
    let o = s.optimize.clone().unwrap();
    assert_eq!(o.free_curves, ["knee", "hip"]);
    assert_eq!(o.friction_coefficient, 0.5);
    assert_eq!(o.final_force_tolerance, 1.0, "defaults fill the rest");
    assert_eq!(o.envelope.knee.extension_t0, 450.0);
    assert_eq!(o.envelope.hip, Envelopes::DEFAULT.hip);
    let back = Settings::from_toml_str(&s.to_toml_string(), "back.toml").unwrap();
    assert_eq!(back, s);
    // Without the table nothing is written.
    assert!(!static_settings().to_toml_string().contains("[optimize"));

    // 1-based line of the first line of `text` starting with `start`.
    let line_of = |text: &str, start: &str| {
        text.lines()
            .position(|l| l.starts_with(start))
            .map(|i| i + 1)
    };
    let bad = text.replace("friction_coefficient = 0.5", "friction_coefficient = -1.0");
    let e = Settings::from_toml_str(&bad, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.friction_coefficient"), "{e}");
    // At the key's own line, not the table's header.
    assert_eq!(e.line, line_of(&bad, "friction_coefficient"), "{e}");
    // A header written with spaces is the same table.
    let spaced = bad.replace("[optimize]\n", "[ optimize ]\n");
    let e = Settings::from_toml_str(&spaced, "opt.toml").unwrap_err();
    assert_eq!(e.line, line_of(&spaced, "friction_coefficient"), "{e}");
    let nested = text.replace("extension_t0 = 450.0", "extension_t0 = -450.0");
    let e = Settings::from_toml_str(&nested, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.envelope.knee.extension_t0"), "{e}");
    assert_eq!(e.line, line_of(&nested, "extension_t0"), "{e}");
    // In an inline table, and as a dotted key: at the key itself.
    let inline = text.replace(
        "[optimize.envelope.knee]\nextension_t0 = 450.0\n",
        "envelope.hip = { extension_t0 = -1.0, extension_omega_max = 19.0, \
         flexion_t0 = 200.0, flexion_omega_max = 18.0 }\n[optimize.envelope.knee]\nextension_t0 = 450.0\n",
    );
    let e = Settings::from_toml_str(&inline, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.envelope.hip.extension_t0"), "{e}");
    assert_eq!(e.line, line_of(&inline, "envelope.hip"), "{e}");
    assert_eq!(
        e.column,
        Some("envelope.hip = { ".len() + 1),
        "at the key in the braces: {e}"
    );
    let dotted = text.replace(
        "[optimize.envelope.knee]\nextension_t0 = 450.0\n",
        "envelope.hip.extension_t0 = 1.0\nenvelope.hip.extension_omega_max = 19.0\n\
         envelope.hip.flexion_t0 = -1.0\nenvelope.hip.flexion_omega_max = 18.0\n\
         [optimize.envelope.knee]\nextension_t0 = 450.0\n",
    );
    let e = Settings::from_toml_str(&dotted, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.envelope.hip.flexion_t0"), "{e}");
    assert_eq!(e.line, line_of(&dotted, "envelope.hip.flexion_t0"), "{e}");
    let coarse = text.replace("[optimize]", "[optimize]\nfd_step = 0.5");
    let e = Settings::from_toml_str(&coarse, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.fd_step"), "{e}");
    let bad = text.replace("\"hip\"]", "\"hips\"]");
    let e = Settings::from_toml_str(&bad, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.free_curves"), "{e}");
    assert!(
        e.to_string().contains("\"hips\""),
        "names the misspelling: {e}"
    );
    let twice = text.replace("\"hip\"]", "\"knee\"]");
    let e = Settings::from_toml_str(&twice, "opt.toml").unwrap_err();
    assert!(e.to_string().contains("\"knee\" twice"), "{e}");
    let nodes = text.replace("[optimize]", "[optimize]\nfree_nodes = [3, 3]");
    let e = Settings::from_toml_str(&nodes, "opt.toml").unwrap_err();
    assert!(e.to_string().contains("node 3 twice"), "{e}");
    let bad = text.replace("friction_coefficient", "friction_coeff");
    assert!(Settings::from_toml_str(&bad, "opt.toml").is_err());
    // Nothing free is a mistake in the file, not an empty run.
    let bad = text.replace("[\"knee\", \"hip\"]", "[]");
    let e = Settings::from_toml_str(&bad, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.free_curves"), "{e}");
    assert!(e.to_string().contains("nothing to optimize"), "{e}");
    let free_pose = bad.replace("[optimize]", "[optimize]\nfree_pose = true");
    assert!(Settings::from_toml_str(&free_pose, "opt.toml").is_ok());
    let no_nodes = text.replace("[optimize]", "[optimize]\nfree_nodes = []");
    let e = Settings::from_toml_str(&no_nodes, "opt.toml").unwrap_err();
    assert_eq!(e.key(), Some("optimize.free_nodes"), "{e}");
}

/// The small problem: the last two knee nodes free, everything else locked
/// at the static torques, a 0.2 s duration (cheap in debug), take-off not
/// required (huge final-force tolerance) and friction off: how high can a
/// late knee push throw the mass centre within the envelope, F_N >= 0 and
/// the joint ranges?
fn two_node_problem() -> (Settings, OptimizeSettings) {
    let mut s = static_settings();
    s.controls.duration = 0.2;
    let config = OptimizeSettings {
        free_curves: vec!["knee".into()],
        free_nodes: Some(vec![8, 9]),
        final_force_tolerance: 1e7,
        friction: false,
        budget_seconds: 600.0,
        max_evaluations: 500,
        starts: 1,
        population: 8,
        sigma0: 0.2,
        refine_sigma: 0.01,
        refine_fraction: 0.4,
        // The SQP from the input (static) nodes: a guess by inverse
        // dynamics cannot move locked curves.
        guess: false,
        ..OptimizeSettings::default()
    };
    (s, config)
}

#[test]
fn a_two_node_problem_reaches_the_grid_optimum_by_sqp() {
    let (base, config) = two_node_problem();
    assert_eq!(config.method, Method::Sqp);
    two_node_check(&base, config);
}

#[test]
fn a_two_node_problem_reaches_the_grid_optimum_by_sqp_with_replayed_steps() {
    let (base, config) = two_node_problem();
    two_node_check(
        &base,
        OptimizeSettings {
            replay_steps: true,
            ..config
        },
    );
}

#[test]
fn a_two_node_problem_reaches_the_grid_optimum_by_cmaes() {
    let (base, config) = two_node_problem();
    two_node_check(
        &base,
        OptimizeSettings {
            method: Method::Cmaes,
            ..config
        },
    );
}

fn two_node_check(base: &Settings, config: OptimizeSettings) {
    let base = base.clone();
    // Independent grid search over the box, then a finer one around its best.
    let eval = |a: f64, b: f64| {
        let mut s = base.clone();
        s.controls.knee[8] = a;
        s.controls.knee[9] = b;
        let r = assess(&s, &config);
        if r.feasible() {
            r.height
        } else {
            f64::NEG_INFINITY
        }
    };
    let grid = |lo: [f64; 2], hi: [f64; 2], n: usize| {
        let mut best = (f64::NEG_INFINITY, 0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let a = lo[0] + (hi[0] - lo[0]) * i as f64 / (n - 1) as f64;
                let b = lo[1] + (hi[1] - lo[1]) * j as f64 / (n - 1) as f64;
                let h = eval(a, b);
                if h > best.0 {
                    best = (h, a, b);
                }
            }
        }
        best
    };
    let (lo, hi) = (-350.0, 700.0);
    let coarse = grid([lo, lo], [hi, hi], 9);
    let step = (hi - lo) / 8.0;
    let fine = grid(
        [coarse.1 - step, coarse.2 - step],
        [coarse.1 + step, coarse.2 + step],
        9,
    );
    assert!(fine.0.is_finite(), "the grid found no feasible point");

    let optimizer = Optimizer::with_config(&base, config.clone()).unwrap();
    let result = optimizer.run(&AtomicBool::new(false), |_| {});
    let best = &result.best;
    assert!(best.assessment.feasible(), "{:?}", best.assessment);
    let [a, b] = [
        best.settings.controls.knee[8],
        best.settings.controls.knee[9],
    ];
    let fine_step = 2.0 * step / 8.0;
    eprintln!(
        "grid best {:.6} m at ({:.1}, {:.1}); optimizer {:.6} m at ({a:.1}, {b:.1}), {} evaluations, stop {}",
        fine.0, fine.1, fine.2, best.assessment.height, result.evaluations, result.stop
    );
    // At least as high as the grid's best (up to the grid's resolution)...
    assert!(
        best.assessment.height >= fine.0 - 2e-3,
        "optimizer {} below the grid's {}",
        best.assessment.height,
        fine.0
    );
    // ...and near its location.
    assert!(
        (a - fine.1).abs() <= 2.0 * fine_step && (b - fine.2).abs() <= 2.0 * fine_step,
        "optimizer at ({a}, {b}), grid at ({}, {})",
        fine.1,
        fine.2
    );

    // Locked curves and nodes untouched, bit for bit.
    let s = &best.settings;
    assert_eq!(s.controls.toe, base.controls.toe);
    assert_eq!(s.controls.ankle, base.controls.ankle);
    assert_eq!(s.controls.hip, base.controls.hip);
    assert_eq!(s.controls.knee[..8], base.controls.knee[..8]);
    assert_eq!(s.pose, base.pose);
    assert_eq!(s.controls.duration, base.controls.duration);

    // Re-simulation (through a saved file) reproduces the height exactly,
    // and the constraints hold on the re-simulated time series.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("best.toml");
    s.save(&path).unwrap();
    let again = simulate(&Settings::load(&path).unwrap(), &SimOptions::default()).unwrap();
    assert_eq!(
        again.summary.max_jump_height.to_bits(),
        best.assessment.height.to_bits()
    );
    let env = &config.envelope;
    for sample in &again.samples {
        assert!(sample.normal_force >= -config.force_tolerance);
        assert!(
            sample.tangential_force.abs()
                <= config.friction_coefficient * sample.normal_force + config.force_tolerance
        );
        for j in 0..4 {
            assert!(
                env.excess(j, sample.u[j], sample.actuator[j]) <= config.torque_tolerance,
                "envelope at t = {}",
                sample.t
            );
        }
    }
    assert!(again.summary.hyperextension.is_empty() && again.summary.hyperflexion.is_empty());
}

#[test]
fn budgets_and_the_stop_flag_end_runs_cleanly() {
    let (base, mut config) = two_node_problem();
    // An evaluation budget: exactly that many (rounded up to whole
    // populations) and reproducible.
    config.max_evaluations = 20;
    let run = || {
        Optimizer::with_config(&base, config.clone())
            .unwrap()
            .run(&AtomicBool::new(false), |_| {})
    };
    let r = run();
    assert_eq!(r.stop, StopReason::Evaluations);
    assert!(
        r.evaluations >= 20 && r.evaluations <= 20 + 2 * 8,
        "{}",
        r.evaluations
    );
    assert_eq!(r.best, run().best, "an evaluation budget is reproducible");

    // A time budget on the full problem: stops, returns the best so far.
    let mut full = OptimizeSettings {
        method: Method::Cmaes,
        budget_seconds: 0.2,
        population: 4,
        ..OptimizeSettings::default()
    };
    full.starts = 1;
    let base = static_settings();
    let r = Optimizer::with_config(&base, full)
        .unwrap()
        .run(&AtomicBool::new(false), |_| {});
    assert_eq!(r.stop, StopReason::Budget);
    assert!(r.evaluations >= 1);
    assert!(r.best.assessment.summary.is_some());

    // The stop flag, raised from the progress callback.
    let stop = AtomicBool::new(false);
    let mut calls = 0;
    let r = Optimizer::with_config(&base, OptimizeSettings::default())
        .unwrap()
        .run(&stop, |p| {
            calls += 1;
            assert!(p.evaluations >= 1);
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        });
    assert_eq!(r.stop, StopReason::Stopped);
    assert_eq!(calls, 1, "stopped before the first generation");
    assert_eq!(r.evaluations, 1);
    assert_eq!(r.best.settings, base);
}

/// With every curve free and a time budget only, the first two shooting
/// starts run side by side on two threads: both report, the evaluations
/// add up, and the callback sees one merged run (its best never gets
/// worse, its evaluation count never falls). A debug build gets through
/// a few evaluations of each start in 2 s; the merge itself is checked
/// by the unit tests of `optimize`.
#[test]
fn two_starts_run_side_by_side_under_a_time_budget() {
    starts_run_side_by_side(&[], [Phase::Start(0), Phase::Start(2)]);
}

/// With locked curves (task 9), the first shooting start runs beside the
/// homotopy start (start 1).
#[test]
fn with_locked_curves_the_homotopy_start_runs_alongside() {
    starts_run_side_by_side(&["knee", "hip"], [Phase::Start(0), Phase::Start(1)]);
}

/// Runs the default problem for 2 s with `free` curves free (all if
/// empty) and checks that `pair` ran side by side as one merged run.
fn starts_run_side_by_side(free: &[&str], pair: [Phase; 2]) {
    if rayon::current_num_threads() < 2 {
        return; // one thread: the starts run one after another
    }
    let base = static_settings();
    let mut config = OptimizeSettings {
        budget_seconds: 2.0,
        ..OptimizeSettings::default()
    };
    if !free.is_empty() {
        config.free_curves = free.iter().map(|c| c.to_string()).collect();
    }
    let mut seen: Vec<(usize, f64, f64)> = Vec::new();
    let r = Optimizer::with_config(&base, config)
        .unwrap()
        .run(&AtomicBool::new(false), |p| {
            let a = &p.best.assessment;
            seen.push((p.evaluations, a.violation, a.height))
        });
    let phases: Vec<_> = r.phases.iter().map(|p| p.phase).collect();
    assert_eq!(phases, pair, "{:?}", r.phases);
    // Side by side, not one after the other: their times overlap.
    let busy: f64 = r.phases.iter().map(|p| p.seconds).sum();
    assert!(busy > 1.2 * r.seconds, "{busy} s in {} s", r.seconds);
    // The initial evaluation, then each start's own.
    let used: usize = r.phases.iter().map(|p| p.evaluations).sum();
    assert_eq!(r.evaluations, 1 + used);
    for pair in seen.windows(2) {
        let ((e0, v0, h0), (e1, v1, h1)) = (pair[0], pair[1]);
        assert!(e1 >= e0, "evaluations fell from {e0} to {e1}");
        assert!((v1, -h1) <= (v0, -h0), "the best got worse: {:?}", pair);
    }
    // The result is the best the callback last saw, and a real simulation.
    let (_, v, h) = *seen.last().unwrap();
    assert_eq!(
        (r.best.assessment.violation, r.best.assessment.height),
        (v, h)
    );
    let again = simulate(&r.best.settings, &SimOptions::default())
        .unwrap()
        .summary
        .max_jump_height;
    assert_eq!(again, h);
    if !free.is_empty() {
        let s = &r.best.settings;
        assert_eq!(s.controls.toe, base.controls.toe);
        assert_eq!(s.controls.ankle, base.controls.ankle);
    }
}

#[test]
fn jumper_optimize_writes_a_file_that_reproduces_its_height() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squat.toml");
    let (mut base, mut config) = two_node_problem();
    config.max_evaluations = 16;
    base.optimize = Some(config);
    base.save(&input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["optimize", "--json", "--settings"])
        .arg(&input)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(&input).unwrap(), before, "input untouched");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "max_jump_height",
        "final_normal_force",
        "final_tangential_force",
        "min_normal_force",
        "violations",
        "evaluations",
        "seconds",
        "stop_reason",
    ] {
        assert!(report.get(key).is_some(), "missing {key}");
    }
    assert_eq!(report["stop_reason"], "evaluations");
    let best = dir.path().join("squat.optimized.toml");
    let s = Settings::load(&best).unwrap();
    let h = simulate(&s, &SimOptions::default())
        .unwrap()
        .summary
        .max_jump_height;
    assert_eq!(h, report["max_jump_height"].as_f64().unwrap());
    // Re-running `jumper simulate` on it prints the same number.
    let sim = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["simulate", "--json", "--settings"])
        .arg(&best)
        .output()
        .unwrap();
    let sim: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    assert_eq!(sim["max_jump_height"], report["max_jump_height"]);

    // A bad file is a usage error, not a panic.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "format = 3").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["optimize", "--settings"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `--knee-hip-only` (the lab's task 9) is part of the problem, not of one
/// run: the best file records the toe and ankle as locked, so optimizing
/// that file again (without the flag) or loading it into the simulator
/// keeps them as the input had them.
#[test]
fn the_best_file_of_a_knee_and_hip_run_keeps_the_toe_and_ankle_locked() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("task9.toml");
    let mut base = static_settings();
    base.controls.duration = 0.2;
    base.optimize = Some(OptimizeSettings {
        final_force_tolerance: 1e7,
        friction: false,
        max_evaluations: 25,
        guess: false,
        ..OptimizeSettings::default()
    });
    base.save(&input).unwrap();
    let optimize = |from: &std::path::Path, to: &std::path::Path, flag: Option<&str>| {
        use std::ffi::OsStr;
        let mut args = vec![OsStr::new("optimize")];
        args.extend(flag.map(OsStr::new));
        args.extend([OsStr::new("--settings"), from.as_os_str()]);
        args.extend([OsStr::new("-o"), to.as_os_str()]);
        let out = common::run_ok(args);
        (
            Settings::load(to).unwrap(),
            String::from_utf8(out.stdout).unwrap(),
        )
    };
    let first = dir.path().join("first.toml");
    let (best, report) = optimize(&input, &first, Some("--knee-hip-only"));
    assert!(
        report.contains("free curves          knee, hip (toe, ankle locked)"),
        "{report}"
    );
    let locks: Vec<bool> = (0..4).map(|j| best.curve_locked(j)).collect();
    assert_eq!(locks, [true, true, false, false]);
    assert_ne!(best.controls.knee, base.controls.knee, "the knee moved");
    // Again from the best file, without the flag.
    let (again, _) = optimize(&first, &dir.path().join("again.toml"), None);
    assert_eq!(again.controls.toe, base.controls.toe);
    assert_eq!(again.controls.ankle, base.controls.ankle);
    assert_ne!(again.controls.hip, best.controls.hip, "the hip moved");
}

/// A `[model]` table is the body optimized for: the best file keeps it,
/// both reports name it, and its height is the height of that body (the
/// same nodes on the model file's body jump differently).
#[test]
fn jumper_optimize_keeps_and_reports_the_model_table() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("heavy.toml");
    let (mut base, mut config) = two_node_problem();
    config.max_evaluations = 16;
    base.optimize = Some(config);
    base.model.insert("m_trunk".into(), 65.0);
    base.save(&input).unwrap();
    let run = |json: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_jumper"));
        c.arg("optimize");
        if json {
            c.arg("--json");
        }
        let out = c.arg("--settings").arg(&input).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let text = run(false);
    assert!(
        text.contains("model                m_trunk = 65 kg (model file: 55.767)"),
        "{text}"
    );
    let report: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    assert_eq!(report["model"]["m_trunk"].as_f64(), Some(65.0));

    let best = Settings::load(dir.path().join("heavy.optimized.toml")).unwrap();
    assert_eq!(best.model, base.model);
    let height = |s: &Settings| {
        simulate(s, &SimOptions::default())
            .unwrap()
            .summary
            .max_jump_height
    };
    assert_eq!(height(&best), report["max_jump_height"].as_f64().unwrap());
    let mut default_body = best.clone();
    default_body.model.clear();
    let other = height(&default_body);
    assert!(
        (other - height(&best)).abs() > 1e-3,
        "the heavier trunk changed the height by less than 1 mm: {other}"
    );
}

/// The inverse dynamics of the guess, checked by the forward dynamics of
/// the simulation (`Jumper::evaluate`, the right-hand side `jumper
/// simulate` integrates): the guess's torques, applied at the path's
/// state, give back the path's accelerations, and at the final time the
/// ground force is zero (the mass centre falls freely).
#[test]
fn the_guess_torques_reproduce_the_prescribed_path() {
    for (ground, ligament) in [(false, false), (true, true)] {
        let base = statics::initial_settings(Pose::default(), ground, ligament).unwrap();
        let model = Model::default();
        let path = guess::start_path(0, base.controls.duration);
        let tf = base.controls.duration;
        let quintics = guess::Quintics::new(&model, &path, base.pose.q0(), tf).unwrap();
        // The path starts at the pose, at rest, and ends where asked.
        let s0 = quintics.state(0.0);
        for j in 0..4 {
            assert!((s0.q[j] - base.pose.q0()[j]).abs() < 1e-12);
            assert_eq!(s0.u[j], 0.0);
        }
        let sf = quintics.state(tf);
        for j in 0..4 {
            assert!((sf.q[j] - path.q_final[j]).abs() < 1e-9, "{j}");
            assert!((sf.u[j] - path.u_final[j]).abs() < 1e-7, "{j}");
        }
        let passive = base.passive.model();
        for k in 0..=50 {
            let t = tf * k as f64 / 50.0;
            let state = quintics.state(t);
            let (torque, force) = guess::inverse_dynamics(&model, &passive, &state);
            // Settings whose constant controls are these torques: the
            // simulation's right-hand side at this instant.
            let mut s = base.clone();
            s.controls = jumper::settings::Controls::constant(tf, torque.into());
            let jumper = jumper::simulate::Jumper::new(&s).unwrap();
            let mut y = jumper::simulate::State::zeros();
            for j in 0..4 {
                y[j] = state.q[j];
                y[4 + j] = state.u[j];
            }
            let e = jumper.evaluate(t, &y);
            for j in 0..4 {
                assert!(
                    (e.udot[j] - state.udot[j]).abs() < 1e-6 * (1.0 + state.udot[j].abs()),
                    "t {t}, joint {j}: forward {} vs path {}",
                    e.udot[j],
                    state.udot[j]
                );
            }
            assert!((e.ground_force.x - force.0).abs() < 1e-6);
            assert!((e.ground_force.y - force.1).abs() < 1e-6);
            if k == 50 {
                assert!(force.0.abs() < 1e-6 && force.1.abs() < 1e-6, "{force:?}");
            }
            if k == 0 {
                // At rest the torques are the static ones (statics.rs).
                let st = statics::static_torques(&model, &passive, base.pose.q0()).unwrap();
                for j in 0..4 {
                    assert!((torque[j] - st[j]).abs() < 1e-9);
                }
            }
        }
    }
}

/// The SQP on a problem with a known answer: the point of the unit disc
/// nearest to (2, 1) is (2, 1) / sqrt(5), with the disc's constraint
/// active and the bound x <= 0.95 inactive; and with the bound x <= 0.8
/// active the answer is (0.8, 0.6).
#[test]
fn the_sqp_finds_known_optima() {
    let f = |x: &nalgebra::DVector<f64>| {
        Some(sqp::Response {
            objective: (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
            constraints: vec![x[0] * x[0] + x[1] * x[1] - 1.0, -x[1] - 5.0],
        })
    };
    for (upper, want) in [
        (0.95, [2.0 / 5f64.sqrt(), 1.0 / 5f64.sqrt()]),
        (0.8, [0.8, 0.6]),
    ] {
        let options = sqp::SqpOptions {
            lower: nalgebra::DVector::from_vec(vec![-3.0, -3.0]),
            upper: nalgebra::DVector::from_vec(vec![upper, 3.0]),
            row_group: vec![0, 1],
            row_key: vec![0, 1],
            groups: 2,
            fd_step: 1e-7,
            radius: 0.5,
            max_radius: 2.0,
            min_radius: 1e-12,
            penalty: 10.0,
            max_penalty: 1e6,
            step_tolerance: 1e-9,
            feasibility_tolerance: 1e-9,
        };
        let x0 = nalgebra::DVector::from_vec(vec![-2.0, 2.5]);
        let r = sqp::minimize(&f, x0, &options, |e| e > 2000, |_| {});
        assert_eq!(r.stop, sqp::SqpStop::Converged, "{r:?}");
        for j in 0..2 {
            assert!((r.x[j] - want[j]).abs() < 1e-5, "{:?} vs {want:?}", r.x);
        }
    }
}

/// The optimizer's saved optima (`jumper/benches/best-known`, each written
/// by `jumper optimize`), re-simulated as `jumper simulate` runs them, meet
/// every constraint of issue 6, checked here from the samples with the
/// issue's own numbers rather than through `assess`: no pull (F_N >= -1 N),
/// friction |F_T| <= 0.8 F_N + 1 N, take-off (|F_N(tf)|, |F_T(tf)| <= 1 N),
/// the joint ranges, the envelopes; and the task-9 files keep the toe and
/// ankle curves at the static torques.
#[test]
fn saved_optima_meet_every_constraint_when_resimulated() {
    const N: f64 = 1.0; // the force and torque tolerances, N and N m
    const DEG: f64 = 0.005; // the angle tolerance
    // Issue 6: (lowest, highest) degrees of toe, ankle, knee, hip.
    let ranges = [(-70.0, 0.0), (-50.0, 45.0), (0.0, 145.0), (0.0, 130.0)];
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/best-known");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let s = Settings::load(path).unwrap();
        let r = simulate(&s, &SimOptions::default()).unwrap();
        let last = r.samples.last().unwrap();
        assert_eq!(last.t, s.controls.duration, "{name}");
        assert!(
            last.normal_force.abs() <= N,
            "{name}: F_N(tf) {}",
            last.normal_force
        );
        assert!(
            last.tangential_force.abs() <= N,
            "{name}: F_T(tf) {}",
            last.tangential_force
        );
        for x in &r.samples {
            assert!(x.normal_force >= -N, "{name}: pull at {}", x.t);
            assert!(
                x.tangential_force.abs() <= 0.8 * x.normal_force + N,
                "{name}: slips at {}",
                x.t
            );
            for (j, (lo, hi)) in ranges.iter().enumerate() {
                // The toe may not rotate into the floor only without the ground torque.
                let hi = if j == 0 && s.passive.ground {
                    f64::INFINITY
                } else {
                    *hi
                };
                let q = x.q[j].to_degrees();
                assert!(
                    q >= lo - DEG && q <= hi + DEG,
                    "{name}: joint {j} at {q} deg, t {}",
                    x.t
                );
            }
        }
        assert_eq!(envelope::check(&s, &r.samples), [], "{name}");
        assert!(r.summary.max_jump_height > 0.13, "{name}: a jump");
        if name.starts_with("task9") {
            let rest =
                statics::initial_settings(s.pose, s.passive.ground, s.passive.ligament).unwrap();
            assert_eq!(s.controls.toe, rest.controls.toe, "{name}: toe locked");
            assert_eq!(
                s.controls.ankle, rest.controls.ankle,
                "{name}: ankle locked"
            );
        }
    }
}

/// An output that cannot be written is found before the budget is spent
/// (the message is the preflight's, not the final save's); a missing
/// folder is no such output.
#[test]
fn jumper_optimize_checks_its_output_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squat.toml");
    static_settings().save(&input).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_jumper"))
        // A short run without the check would still fail, at its end.
        .args(["optimize", "--evaluations", "200", "--settings"])
        .arg(&input)
        .arg("-o")
        // Under a file: no folder can be made there.
        .arg(input.join("best.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot write the best settings there"),
        "{err}"
    );
    // A folder that is missing is made, as `simulate --out` makes its own.
    let best = dir.path().join("runs").join("today").join("best.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["optimize", "--evaluations", "5", "--settings"])
        .arg(&input)
        .arg("-o")
        .arg(&best)
        .output()
        .unwrap();
    assert!(Settings::load(&best).is_ok(), "{out:?}");
}

/// Ctrl-C (SIGINT) stops a run cleanly: the best so far is saved, reported
/// with the stop reason `stopped`, and reproduces its height; then the
/// process ends as killed by SIGINT (so a calling script stops too). The
/// best is also saved during the run: a jump higher than the input's is in
/// the file before the signal.
#[cfg(unix)]
#[test]
fn jumper_optimize_saves_its_best_when_interrupted() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squat.toml");
    let best = dir.path().join("best.toml");
    let mut start = static_settings();
    // The SQP straight from the input's nodes: improves within seconds,
    // even in a debug build (the path guess takes a minute there).
    start.optimize = Some(OptimizeSettings {
        guess: false,
        ..OptimizeSettings::default()
    });
    start.save(&input).unwrap();
    let height = |s: &Settings| {
        simulate(s, &SimOptions::default())
            .map(|r| r.summary.max_jump_height)
            .unwrap_or(f64::NEG_INFINITY)
    };
    let input_height = height(&start);
    let mut child = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["optimize", "--json", "--budget", "600", "--settings"])
        .arg(&input)
        .arg("-o")
        .arg(&best)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (at most five minutes: a hung run) for a save that beats the input.
    let waited = std::time::Instant::now();
    let improved = || Settings::load(&best).is_ok_and(|s| height(&s) > input_height);
    while !improved() && waited.elapsed().as_secs() < 300 {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before it was interrupted");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    if !improved() {
        let _ = child.kill();
        panic!("no improved best saved during the run");
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    use std::os::unix::process::ExitStatusExt;
    const SIGINT: i32 = 2;
    assert_eq!(
        out.status.signal(),
        Some(SIGINT),
        "{}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["stop_reason"], "stopped");
    let saved = Settings::load(&best).unwrap();
    assert_eq!(height(&saved), report["max_jump_height"].as_f64().unwrap());
}
