//! The `init` and `simulate` commands, run as the built binary.

mod common;

use common::{example, json, run, run_ok, scratch};
use jumper::eom::Model;
use jumper::passive::Passive;
use jumper::settings::Settings;
use jumper::statics::static_torques;

#[test]
fn init_prints_static_settings_that_load_back() {
    let out = run_ok([
        "init",
        "--ankle",
        "25",
        "--knee",
        "70",
        "--hip",
        "80",
        "--ligament",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    let settings = Settings::from_toml_str(&text, "stdout").unwrap();
    assert_eq!(settings.pose.ankle, 25.0);
    assert!(settings.passive.ligament && !settings.passive.ground);
    let want = static_torques(
        &Model::default(),
        &Passive::reference(false, true),
        settings.pose.q0(),
    )
    .unwrap();
    for (curve, t) in settings.controls.curves().into_iter().zip(want) {
        assert!(curve.iter().all(|&x| x == t), "{curve:?} vs {t}");
    }
}

#[test]
fn init_writes_a_file_that_round_trips_and_stays_still() {
    let dir = scratch("init");
    let path = dir.join("still.toml");
    run_ok(["init", "--ground", "-o", path.to_str().unwrap()]);
    let settings = Settings::load(&path).unwrap();
    assert_eq!(
        Settings::from_toml_str(&settings.to_toml_string(), "again").unwrap(),
        settings
    );
    let out = run_ok(["simulate", "--json", "--settings", path.to_str().unwrap()]);
    let v = json(&out);
    let weight = Model::default().total_mass() * Model::default().params().g;
    let f = v["final_normal_force"].as_f64().unwrap();
    assert!((f - weight).abs() < 1e-6 * weight, "{f}");
    assert!(v["normal_force_zero_time"].is_null());
    // Standing still is a motion a body can make, but no jump.
    assert_eq!(v["verdict"], "no_take_off", "{v}");
}

/// A static hold of another body (the model edited after `init`) is named
/// first among the warnings, with the command that mends it; after that
/// command the jumper holds still and the warning is gone.
#[test]
fn a_hold_of_another_body_is_named_with_its_mend() {
    let dir = scratch("stale-hold");
    let path = dir.join("held.toml");
    let p = path.to_str().unwrap();
    run_ok(["init", "-o", p]);
    let stale = |v: &serde_json::Value| {
        v["warnings"][0].as_str().is_some_and(|w| {
            w.contains("does not start at rest") && w.contains("jumper init --settings")
        })
    };
    let v = json(&run_ok(["simulate", "--json", "--settings", p]));
    assert!(!stale(&v), "a fresh hold: {v}");
    let text = std::fs::read_to_string(&path).unwrap() + "\n[model]\nm_trunk = 60.0\n";
    std::fs::write(&path, text).unwrap();
    let v = json(&run(["simulate", "--json", "--settings", p]));
    assert!(stale(&v), "{}", v["warnings"]);
    run_ok(["init", "--settings", p, "-o", p]);
    let v = json(&run_ok(["simulate", "--json", "--settings", p]));
    assert!(!stale(&v), "{}", v["warnings"]);
    assert_eq!(v["verdict"], "no_take_off", "held still again: {v}");
}

/// `init --settings FILE -o FILE` re-initializes a file in place after a
/// model edit: its tables and comments stay, its nodes hold the new body
/// still (the final normal force is the new weight).
#[test]
fn init_from_a_file_reinitializes_it_in_place() {
    let dir = scratch("init-in-place");
    let path = dir.join("mine.toml");
    let text = std::fs::read_to_string(example("task9-knee-hip-only"))
        .unwrap()
        .replace(
            "[controls]",
            "# my heavier trunk\n[model]\nm_trunk = 65.0\n\n[controls]",
        );
    std::fs::write(&path, &text).unwrap();
    let before = Settings::load(&path).unwrap();
    let p = path.to_str().unwrap();
    run_ok(["init", "--settings", p, "--knee", "85", "-o", p]);
    let after = Settings::load(&path).unwrap();
    assert_eq!(after.pose.knee, 85.0);
    assert_eq!(after.pose.ankle, before.pose.ankle);
    assert_eq!(after.passive, before.passive);
    assert_eq!(after.model, before.model);
    assert_eq!(after.optimize, before.optimize);
    assert_ne!(after.controls, before.controls);
    let saved = std::fs::read_to_string(&path).unwrap();
    assert!(saved.contains("# my heavier trunk"), "{saved}");
    assert!(
        saved.contains("# Task 9 locks the toe and ankle curves"),
        "{saved}"
    );
    let v = json(&run_ok(["simulate", "--json", "--settings", p]));
    let model = after.model();
    let weight = model.total_mass() * model.params().g;
    let f = v["final_normal_force"].as_f64().unwrap();
    assert!((f - weight).abs() < 1e-6 * weight, "{f} against {weight}");
    assert!(model.total_mass() > Model::default().total_mass());
    // A file's switch can be turned off too.
    run_ok(["init", "--settings", p, "--no-ligament", "-o", p]);
    let off = Settings::load(&path).unwrap();
    assert!(!off.passive.ligament && off.passive.ground);
    assert_eq!(off.pose, after.pose);
}

#[test]
fn simulate_json_has_the_summary_keys_and_integrator_statistics() {
    let out = run_ok([
        "simulate",
        "--json",
        "--integrator",
        "bdf",
        "--settings",
        &example("task1-no-passive"),
    ]);
    let v = json(&out);
    // Task 1's ankle leaves its envelope (the README's example).
    assert_eq!(v["verdict"], "not_possible", "{v}");
    for key in [
        "max_jump_height",
        "final_normal_force",
        "final_tangential_force",
        "min_normal_force",
        "normal_force_zero_time",
        "hyperextension",
        "hyperflexion",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    let stats = &v["integrator"];
    assert_eq!(stats["integrator"], "bdf");
    for key in [
        "accepted_steps",
        "rejected_steps",
        "rhs_evals",
        "jacobian_evals",
    ] {
        assert!(
            stats[key].as_u64().is_some(),
            "missing integrator.{key}: {v}"
        );
    }
    assert!(v["max_jump_height"].as_f64().unwrap() > 0.0);
    // Task 1's hand-made hip push is faster than the hip's envelope allows.
    let envelope = v["envelope"].as_array().expect("an envelope list");
    assert!(
        envelope.iter().any(|e| e["joint"] == "hip"),
        "no hip excursion: {v}"
    );
}

#[test]
fn repeat_reports_its_timing_in_the_json() {
    let out = run_ok([
        "simulate",
        "--json",
        "--repeat",
        "4",
        "--settings",
        &example("task7-ground-ligament"),
    ]);
    let v = json(&out);
    let timing = &v["timing"];
    assert_eq!(timing["repetitions"], 4, "{v}");
    let (median, min) = (
        timing["median_seconds"].as_f64().unwrap(),
        timing["min_seconds"].as_f64().unwrap(),
    );
    assert!(min > 0.0 && min <= median, "{timing}");
    // Each repetition integrates: the statistics are one run's, not zero.
    assert!(v["integrator"]["rhs_evals"].as_u64().unwrap() > 100, "{v}");
}

#[test]
fn simulate_help_lists_the_integrators() {
    let out = run_ok(["simulate", "--help"]);
    let text = String::from_utf8(out.stdout).unwrap();
    for name in ["radau", "bdf", "dopri"] {
        assert!(text.contains(name), "{name}: {text}");
    }
}

#[test]
fn simulate_prints_a_readable_summary_and_times_repetitions() {
    let out = run_ok([
        "simulate",
        "--repeat",
        "3",
        "--settings",
        &example("task7-ground-ligament"),
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "max jump height",
        "final normal force",
        "final tangential",
        "F_N first reaches 0",
        "verdict",
        "median",
        "torque-velocity envelope",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
}

#[test]
fn simulate_out_writes_the_time_series_and_the_images() {
    let dir = scratch("out");
    let out = run_ok([
        "simulate",
        "--step",
        "0.005",
        "--settings",
        &example("task9-knee-hip-only"),
        "--out",
        dir.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,q_toe,"), "{header}");
    assert!(header.contains(",F_T,F_N,com_x,H,"), "{header}");
    assert_eq!(lines.count(), 101);
    let figures = [
        "joint_angles",
        "ground_forces",
        "com_height",
        "control_torques",
        "filmstrip",
    ];
    for stem in figures {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..4], b"\x89PNG", "{stem}.png");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{stem}.svg");
    }
    // The control curves are the inputs: their title and one marker per node.
    let controls = std::fs::read_to_string(dir.join("control_torques.svg")).unwrap();
    assert!(controls.contains("Control torques"));
    assert_eq!(
        controls.matches("<circle").count(),
        40,
        "four curves of ten nodes"
    );
    // The report, as printed, with itself among the files it lists.
    let report = std::fs::read_to_string(dir.join("report.txt")).unwrap();
    assert_eq!(report, String::from_utf8(out.stdout).unwrap());
    assert!(report.contains("report.txt"), "{report}");
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_bad_settings_file_is_an_error_naming_the_file() {
    let dir = scratch("bad");
    let path = dir.join("broken.toml");
    let text = std::fs::read_to_string(example("task1-no-passive"))
        .unwrap()
        .replace("knee = 80.0", "knee = 80.0\nelbow = 3.0");
    std::fs::write(&path, text).unwrap();
    let out = run(["simulate", "--settings", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.toml"), "{err}");
    assert!(err.contains("elbow"), "{err}");
    let missing = run(["simulate", "--settings", "no/such/file.toml"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no/such/file.toml"));
}

#[test]
fn a_bad_tolerance_is_an_error_not_a_panic() {
    let out = run([
        "simulate",
        "--rtol",
        "-1",
        "--settings",
        &example("task1-no-passive"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("rtol"));
}

#[test]
fn a_tolerance_of_one_or_more_is_refused_by_its_flag() {
    for (flag, value) in [("--rtol", "1e3"), ("--atol", "1e10"), ("--rtol", "1")] {
        let out = run([
            "simulate",
            flag,
            value,
            "--settings",
            &example("task1-no-passive"),
        ]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("must be below 1"), "{err}");
        assert!(
            err.starts_with("error: invalid simulation options"),
            "blames the file: {err}"
        );
    }
}

/// A file of `--out` that cannot be written leaves the report, and the
/// files written before it, listed; `--out` naming a file says so.
#[test]
fn an_output_that_cannot_be_written_keeps_the_report() {
    let dir = scratch("unwritable-plot");
    // A directory where the second plot should go.
    std::fs::create_dir_all(dir.join("ground_forces.png")).unwrap();
    let out = run([
        "simulate",
        "--settings",
        &example("task1-no-passive"),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("max jump height"), "no report: {text}");
    // The files written before the failure are listed.
    assert!(text.contains("timeseries.csv"), "{text}");
    assert!(text.contains("joint_angles.svg"), "{text}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("ground_forces.png"));

    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = run([
        "simulate",
        "--settings",
        &example("task1-no-passive"),
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a file, not a directory"));
}

/// Torques that blow the integration up: the report of the motion up to
/// there says, first, that it is partial.
#[test]
fn a_partial_run_says_so_at_the_top_of_its_report() {
    let dir = scratch("blow-up");
    let path = dir.join("huge.toml");
    let mut s = jumper::settings::Settings::load(example("task1-no-passive")).unwrap();
    // Fails at once (1e9 ran to the 200 000-step cap: 34 s of a debug build).
    s.controls.hip[0] = -1e300;
    s.save(&path).unwrap();
    let out = run(["simulate", "--settings", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    let partial = text.find("PARTIAL RUN").expect("marked partial");
    let height = text.find("max jump height").expect("a report");
    assert!(partial < height, "{text}");
    // The error names the node, not only the symptom.
    let error = String::from_utf8_lossy(&out.stderr);
    assert!(
        error.contains("likely cause: hip node 1 of 10 (t = 0.000 s) is -1.000e300 N m"),
        "{error}"
    );
    assert!(
        text.contains("warning              hip node 1 of 10"),
        "{text}"
    );
}

/// A run in which no simulation succeeds stops as failed, not converged,
/// and its report gives the simulations' reason (here a ground torque that
/// overflows: the stiffness and damping of 1e308 N m/rad, and too little
/// toe torque to keep the heel out of the floor).
#[test]
fn an_optimization_whose_simulations_all_fail_says_why() {
    let dir = scratch("all-fail");
    let path = dir.join("overflow.toml");
    let mut s = jumper::statics::initial_settings(Default::default(), true, false).unwrap();
    s.passive.ground_contact = Some(jumper::passive::GroundContact {
        stiffness: 1e308,
        damping: 1e308,
    });
    for node in s.controls.toe.iter_mut() {
        *node -= 50.0;
    }
    s.optimize = Some(jumper::optimize::OptimizeSettings {
        guess: false,
        ..Default::default()
    });
    s.save(&path).unwrap();
    let best = dir.join("best.toml");
    let args = |json: bool| {
        let mut a = vec![
            "optimize".to_string(),
            "--settings".into(),
            path.display().to_string(),
            "--evaluations".into(),
            "20".into(),
            "-o".into(),
            best.display().to_string(),
        ];
        if json {
            a.push("--json".into());
        }
        a
    };
    let out = run(args(true));
    assert_eq!(out.status.code(), Some(3), "an infeasible best");
    let v = json(&out);
    assert_eq!(v["stop_reason"], "evaluation_failed", "{v}");
    assert_eq!(v["converged"], false);
    assert!(v["error"].as_str().unwrap().contains("non-finite"), "{v}");
    let text = String::from_utf8(run(args(false)).stdout).unwrap();
    assert!(text.contains("simulation failed    "), "{text}");
    assert!(text.contains("stopped: evaluation_failed"), "{text}");
}

#[test]
fn every_example_settings_file_loads() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/settings");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let s = jumper::settings::Settings::load(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
            if path.ends_with("task9-optimize.toml") {
                let o = s.optimize.expect("an [optimize] table");
                assert_eq!(o.free_curves, ["knee", "hip"]);
                assert_eq!(o.envelope, jumper::optimize::Envelopes::DEFAULT);
            }
        }
    }
    assert!(n >= 7, "{n} files");
}

/// The report says when a motion breaks the lab's checks of a real jump,
/// against each file's own numbers: task 1's pinned toe makes the ground
/// pull at the end (F_N < 0), while the best known optima with both passive
/// torques and with ligaments (independent results, `benches/best-known/`)
/// pass every check; the ligament one ends with F_N = -6e-5 N, inside the
/// pull tolerance.
#[test]
fn simulate_warns_about_a_motion_a_body_could_not_make() {
    let task1 = json(&run_ok([
        "simulate",
        "--json",
        "--settings",
        &example("task1-no-passive"),
    ]));
    assert!(task1["min_normal_force"].as_f64().unwrap() < 0.0);
    let warnings: Vec<&str> = task1["warnings"]
        .as_array()
        .expect("a warnings list")
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(warnings.iter().any(|w| w.contains("pull")), "{warnings:?}");
    assert!(
        warnings.iter().any(|w| w.contains("no clean take-off")),
        "{warnings:?}"
    );
    let text =
        String::from_utf8(run_ok(["simulate", "--settings", &example("task1-no-passive")]).stdout)
            .unwrap();
    assert!(text.contains("not a motion a body could make"), "{text}");

    for name in ["both", "ligament"] {
        let best = format!(
            "{}/benches/best-known/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let v = json(&run_ok(["simulate", "--json", "--settings", &best]));
        assert!(v["min_normal_force"].as_f64().unwrap() > -1e-3, "{v}");
        assert_eq!(v["warnings"], serde_json::json!([]), "{name}: {v}");
        let text = String::from_utf8(run_ok(["simulate", "--settings", &best]).stdout).unwrap();
        assert!(text.contains("a jump a body could make"), "{name}: {text}");
    }
}

/// No joint turns past 180 degrees: such a pose is a mistake (degrees typed
/// twice, radians read as degrees), named with its key, file and line.
#[test]
fn a_pose_angle_past_180_degrees_is_an_error_naming_the_key() {
    let dir = scratch("pose");
    let path = dir.join("bent.toml");
    run_ok(["init", "-o", path.to_str().unwrap()]);
    let text = std::fs::read_to_string(&path).unwrap();
    let bent = text.replace("knee = 80.0", "knee = 250.0");
    assert_ne!(bent, text, "the file has the default knee");
    std::fs::write(&path, bent).unwrap();
    let out = run(["simulate", "--settings", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bent.toml:") && err.contains("pose.knee") && err.contains("250"),
        "{err}"
    );

    let out = run(["init", "--knee", "400"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--knee 400"));
    // Inside 180 degrees but past the anatomical range: written, with a warning.
    let out = run_ok(["init", "--knee", "150"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("anatomical range"));
}

/// `jumper init --activation` adds the default `[activation]` table; the
/// file holds the jumper still through the sixteen-state simulation too
/// (F_N = body weight, more right-hand sides than without), and the report
/// names the table.
#[test]
fn init_activation_writes_a_table_that_holds_still() {
    let dir = scratch("activation");
    let path = dir.join("act.toml");
    run_ok(["init", "--activation", "-o", path.to_str().unwrap()]);
    let settings = Settings::load(&path).unwrap();
    assert_eq!(settings.activation, Some(Default::default()));
    let out = run_ok(["simulate", "--json", "--settings", path.to_str().unwrap()]);
    let v = json(&out);
    let weight = v["body_weight"].as_f64().unwrap();
    let f = v["final_normal_force"].as_f64().unwrap();
    assert!((f - weight).abs() < 1e-6 * weight, "{f} vs {weight}");
    assert_eq!(v["activation"]["tau_rise"].as_f64(), Some(0.02));
    let mut plain = settings.clone();
    plain.activation = None;
    let plain_path = dir.join("plain.toml");
    plain.save(&plain_path).unwrap();
    let p = json(&run_ok([
        "simulate",
        "--json",
        "--settings",
        plain_path.to_str().unwrap(),
    ]));
    assert!(
        v["integrator"]["rhs_evals"].as_u64() > p["integrator"]["rhs_evals"].as_u64(),
        "the activated run integrated sixteen states"
    );
    // A body too heavy for the generators at rest: a warning per joint
    // that cannot hold, and indeed the jumper sinks.
    let heavy = dir.join("heavy.toml");
    let out = run_ok([
        "init",
        "--activation",
        "--param",
        "m_trunk=400",
        "-o",
        heavy.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("the static knee torque") && stderr.contains("will not hold"),
        "{stderr}"
    );
    assert!(!stderr.contains("static ankle torque"), "{stderr}");
    let v = json(&run_ok([
        "simulate",
        "--json",
        "--settings",
        heavy.to_str().unwrap(),
    ]));
    assert!(v["final_vertical_velocity"].as_f64().unwrap() < -0.1);
}

/// `jumper init --param` writes the overrides into `[model]` and holds the
/// changed jumper still (F_N = m' g', m' summed from the parameter list);
/// `simulate` reports them; an unknown name or a bad value names the flag.
#[test]
fn init_param_changes_the_model_and_simulate_reports_it() {
    let dir = scratch("param");
    let path = dir.join("heavy.toml");
    run_ok([
        "init",
        "--param",
        "m_trunk=70",
        "-o",
        path.to_str().unwrap(),
    ]);
    let settings = Settings::load(&path).unwrap();
    assert_eq!(settings.model.get("m_trunk"), Some(&70.0));
    let mass: f64 = jumper::eom::PARAMETERS
        .iter()
        .filter(|p| p.unit == "kg")
        .map(|p| if p.name == "m_trunk" { 70.0 } else { p.default })
        .sum();
    let weight = mass * Model::default().params().g;
    let out = run_ok(["simulate", "--json", "--settings", path.to_str().unwrap()]);
    let v = json(&out);
    let f = v["final_normal_force"].as_f64().unwrap();
    assert!((f - weight).abs() < 1e-6 * weight, "{f} vs {weight}");
    assert_eq!(v["model"]["m_trunk"].as_f64(), Some(70.0));
    let out = run_ok(["simulate", "--settings", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("m_trunk = 70 kg (model file: 55.767)"),
        "{text}"
    );

    for (arg, says) in [
        ("m_trunkk=70", "model.m_trunkk"),
        ("m_foot=-1", "must be positive"),
        ("m_trunk", "NAME=VALUE"),
        ("m_trunk=heavy", "not a number"),
    ] {
        let out = run(["init", "--param", arg]);
        assert_eq!(out.status.code(), Some(2), "{arg}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--param") && err.contains(says),
            "{arg}: {err}"
        );
    }
}

/// `--step` sets the time series' step, not the report's: a coarse step
/// gives the same summary (at 0.25 s it missed the peak ground force and a
/// pulling ground), and a time series at its own step.
#[test]
fn a_coarse_step_changes_the_files_not_the_report() {
    let dir = scratch("coarse-step");
    let settings = example("task7-ground-ligament");
    let fine = json(&run_ok(["simulate", "--json", "--settings", &settings]));
    let out = dir.join("out");
    let coarse = json(&run_ok([
        "simulate",
        "--json",
        "--settings",
        &settings,
        "--step",
        "0.25",
        "--out",
        out.to_str().unwrap(),
    ]));
    for key in [
        "max_jump_height",
        "max_normal_force",
        "max_normal_force_time",
        "min_normal_force",
        "hyperextension",
        "warnings",
        "verdict",
    ] {
        assert_eq!(fine[key], coarse[key], "{key}");
    }
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let times: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(times.len(), 3, "{times:?}");
    assert!(times[1].starts_with("0.25"), "{times:?}");
    // The step itself is still checked (the report's 1 ms hid a NaN).
    for bad in ["nan", "inf", "-1"] {
        let out = run(["simulate", "--settings", &settings, "--step", bad]);
        assert_eq!(out.status.code(), Some(2), "--step {bad}");
    }
}

/// A new file written from a settings file (`init --settings`, `optimize
/// -o`) takes that file's layout: its comments, and numbers spelt as the
/// user spelt them where unchanged.
#[test]
fn a_new_file_takes_its_sources_layout() {
    let dir = scratch("new-from-source");
    let source = dir.join("mine.toml");
    let text = std::fs::read_to_string(example("task7-ground-ligament"))
        .unwrap()
        .replace("duration = 0.5", "duration = 0.50  # my half second");
    assert!(text.contains("0.50  # my half second"));
    std::fs::write(&source, &text).unwrap();
    let new = dir.join("again.toml");
    run_ok([
        "init",
        "--settings",
        source.to_str().unwrap(),
        "--knee",
        "85",
        "-o",
        new.to_str().unwrap(),
    ]);
    let saved = std::fs::read_to_string(&new).unwrap();
    assert!(
        saved.contains("duration = 0.50  # my half second"),
        "{saved}"
    );
    assert_eq!(Settings::load(&new).unwrap().pose.knee, 85.0);
}

/// `-o` onto a file that is no settings file (a slip of the name) leaves
/// it alone, `--force` or not; an empty file is fine to fill.
#[test]
fn another_kind_of_file_is_not_replaced() {
    let dir = scratch("not-settings");
    let notes = dir.join("notes.txt");
    std::fs::write(&notes, "my notes\n").unwrap();
    let out = run(["init", "-o", notes.to_str().unwrap(), "--force"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no jumper settings file"), "{err}");
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "my notes\n");
    let empty = dir.join("empty.toml");
    std::fs::write(&empty, "").unwrap();
    run_ok(["init", "-o", empty.to_str().unwrap()]);
    assert!(Settings::load(&empty).is_ok());
}

/// A reader that closes the pipe before the report (`jumper simulate ...
/// 2>&1 | head -1`) ends the run without a panic (exit status 101), on
/// standard output and on standard error, which carries the warnings.
#[test]
fn closed_pipes_are_not_a_panic() {
    use std::process::{Command, Stdio};
    // `init -o` reports the file it wrote on standard error.
    let out = scratch("closed-pipes").join("static.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_jumper"))
        .args(["init", "-o"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_ne!(status.code(), Some(101), "panicked: {status:?}");
    assert!(status.success(), "{status:?}");
    assert!(Settings::load(&out).is_ok(), "the file was written");
}

/// `init -o` does not replace a file of tuned curves unless told to (or
/// the file is the `--settings` one, re-initialized in place); the refusal
/// names both ways, and leaves the file as it was.
#[test]
fn init_does_not_replace_an_existing_file_unless_asked() {
    let dir = scratch("init-existing");
    let path = dir.join("mine.toml");
    let p = path.to_str().unwrap();
    std::fs::copy(example("task1-no-passive"), &path).unwrap();
    let tuned = std::fs::read_to_string(&path).unwrap();
    let out = run(["init", "--knee", "70", "-o", p]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert!(
        err.contains(&format!("jumper init --settings {p} -o {p}")),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), tuned);
    run_ok(["init", "--knee", "70", "-o", p, "--force"]);
    assert_eq!(Settings::load(&path).unwrap().pose.knee, 70.0);
}

/// `simulate --help` gives the default tolerances as the constants are,
/// in exponent form (clap's own default printed 0.00000001).
#[test]
fn simulate_help_gives_the_default_tolerances() {
    use jumper::simulate::{DEFAULT_ATOL, DEFAULT_RTOL};
    let help = String::from_utf8(run_ok(["simulate", "--help"]).stdout).unwrap();
    for (flag, v) in [("rtol", DEFAULT_RTOL), ("atol", DEFAULT_ATOL)] {
        let want = format!("[default: {v:e}]");
        let line = help
            .lines()
            .skip_while(|l| !l.contains(&format!("--{flag}")))
            .take(3)
            .collect::<Vec<_>>()
            .join(" ");
        assert!(line.contains(&want), "--{flag}: {line}");
    }
    assert!(!help.contains("0.00000001"), "{help}");
}

/// A body no human has is most likely a unit slip (grams for kilograms, a
/// shank of 4.5 m): `init` and `simulate` say so, first, and still run.
#[test]
fn a_body_in_the_wrong_units_is_warned_about() {
    let dir = scratch("body-units");
    for (param, what) in [
        ("m_trunk=65000", "the body weighs"),
        ("l_shank=4.5", "mass centre stands"),
    ] {
        let path = dir.join("body.toml");
        let p = path.to_str().unwrap();
        let out = run_ok(["init", "--param", param, "-o", p, "--force"]);
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(
            err.contains(what) && err.contains("another unit"),
            "{param}: {err}"
        );
        let report = String::from_utf8(run(["simulate", "--settings", p]).stdout).unwrap();
        let first = report.lines().find(|l| l.starts_with("warning")).unwrap();
        assert!(first.contains(what), "{param}: {report}");
    }
    // The lab's body is a human's.
    let out = run_ok(["simulate", "--settings", &example("task1-no-passive")]);
    assert!(
        !String::from_utf8(out.stdout)
            .unwrap()
            .contains("another unit")
    );
}

/// `cli::lab_report` is the report `jumper simulate` prints, for a
/// library user's own runs.
#[test]
fn the_library_report_is_the_command_lines() {
    for name in ["task1-no-passive", "task9-knee-hip-only", "static-default"] {
        let path = example(name);
        let printed = String::from_utf8(run(["simulate", "--settings", &path]).stdout).unwrap();
        let settings = Settings::load(&path).unwrap();
        let result = jumper::simulate::simulate(&settings, &Default::default()).unwrap();
        let report = jumper::cli::lab_report(path.as_ref(), &settings, &result, None);
        assert_eq!(report, printed, "{name}");
    }
}
