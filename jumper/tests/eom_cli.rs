//! The `jumper eom` command: JSON shape and keys, values against the
//! reference data of jumper-model.md, and clear errors for bad input.

mod common;

use common::{json, run, run_ok};

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

#[test]
fn json_has_the_documented_keys_and_shapes() {
    let out = run_ok([
        "eom",
        "--q",
        "0,0.5236,1.3963,1.5708",
        "--u",
        "0.1,-0.2,0.3,-0.4",
        "--json",
    ]);
    let v = json(&out);
    let m = v["mass_matrix"].as_array().expect("mass_matrix");
    assert_eq!(m.len(), 4);
    let rows: Vec<Vec<f64>> = m.iter().map(numbers).collect();
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), 4);
        for (c, value) in row.iter().enumerate() {
            assert!((value - rows[c][r]).abs() < 1e-12, "M symmetric");
        }
    }
    assert_eq!(numbers(&v["coriolis"]).len(), 4);
    assert_eq!(numbers(&v["gravity"]).len(), 4);
    assert_eq!(numbers(&v["com"]).len(), 2);
    let j = v["com_jacobian"].as_array().expect("com_jacobian");
    assert_eq!(j.len(), 2);
    assert!(j.iter().all(|row| numbers(row).len() == 4));
}

/// jumper-model.md: standing (q = 0) mass-centre height 1.0743 m; at the
/// default squat pose the static torques -g(q) are about toe 85, ankle 37,
/// knee 136, hip 103 N m and the mass centre is 0.24 m below standing.
#[test]
fn values_match_the_reference_data() {
    let stand = run(["eom", "--q", "0,0,0,0", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&stand.stdout).expect("valid JSON");
    let h_standing = numbers(&v["com"])[1];
    assert!(
        (h_standing - 1.0743).abs() < 5e-5,
        "H_standing = {h_standing}"
    );

    let deg = std::f64::consts::PI / 180.0;
    let q = format!("0,{},{},{}", 30.0 * deg, 80.0 * deg, 90.0 * deg);
    let squat = run(["eom", "--q", &q, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&squat.stdout).expect("valid JSON");
    let static_torques: Vec<f64> = numbers(&v["gravity"]).iter().map(|g| -g).collect();
    for (got, want) in static_torques.iter().zip([85.0, 37.0, 136.0, 103.0]) {
        assert!(
            (got - want).abs() < 1.0,
            "static torques {static_torques:?}"
        );
    }
    let drop = h_standing - numbers(&v["com"])[1];
    assert!((drop - 0.24).abs() < 0.01, "squat depth {drop}");
    // Zero speeds: no velocity-product terms.
    assert!(numbers(&v["coriolis"]).iter().all(|c| *c == 0.0));
}

#[test]
fn text_output_names_the_terms() {
    let out = run(["eom", "--q", "0,0.1,0.2,0.3"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "mass matrix",
        "Coriolis",
        "gravity",
        "mass centre",
        "Jacobian",
    ] {
        assert!(text.contains(word), "missing {word} in\n{text}");
    }
}

#[test]
fn bad_vectors_are_clear_errors() {
    let out = run(["eom", "--q", "0,0.1,0.2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--q needs 4 comma-separated numbers"), "{err}");
    assert!(err.contains("got 3"), "{err}");

    let out = run(["eom", "--q", "0,0,0,0", "--u", "1,NaN,0,0"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--u: value 2 is not a finite number"), "{err}");
}

/// Without `--q` the pose is the file's (or the lab's squat), and `-g` is
/// then the static torque set `jumper init` writes (an independent path:
/// the static solve); spaces after the commas are allowed.
#[test]
fn without_q_the_pose_is_the_files_and_holds_its_static_torques() {
    let dir = common::scratch("eom-pose");
    let deep = dir.join("deep.toml");
    run_ok([
        "init",
        "--ankle",
        "25",
        "--knee",
        "100",
        "--hip",
        "70",
        "-o",
        deep.to_str().unwrap(),
    ]);
    let file = jumper::settings::Settings::load(&deep).unwrap();
    let v = json(&run_ok([
        "eom",
        "--json",
        "--settings",
        deep.to_str().unwrap(),
    ]));
    assert_eq!(numbers(&v["q"]), file.pose.q0());
    let gravity = numbers(&v["gravity"]);
    for (j, curve) in file.controls.curves().iter().enumerate() {
        assert!(
            (-gravity[j] - curve[0]).abs() < 1e-9 * curve[0].abs().max(1.0),
            "joint {j}: -g {} against the static torque {}",
            -gravity[j],
            curve[0]
        );
    }
    let squat = json(&run_ok(["eom", "--json"]));
    let pose = jumper::settings::Pose::default().q0();
    assert_eq!(numbers(&squat["q"]), pose);
    let spaced = format!("{}, {}, {}, {}", pose[0], pose[1], pose[2], pose[3]);
    let again = json(&run_ok(["eom", "--json", "--q", &spaced]));
    assert_eq!(again["gravity"], squat["gravity"]);
}

/// `--settings` takes the model from the file's `[model]` table: with
/// gravity halved, the gravity terms halve (they are linear in g) and the
/// mass matrix stays; a file without the table gives the default model's
/// numbers.
#[test]
fn settings_give_the_model_of_their_model_table() {
    let dir = common::scratch("eom-settings");
    let plain = dir.join("plain.toml");
    let half = dir.join("half-g.toml");
    run_ok(["init", "-o", plain.to_str().unwrap()]);
    run_ok(["init", "--param", "g=4.905", "-o", half.to_str().unwrap()]);
    let eom = |file: Option<&std::path::Path>| {
        let mut args = vec!["eom", "--q", "0,0.5,1,1", "--json"];
        if let Some(f) = file {
            args.extend(["--settings", f.to_str().unwrap()]);
        }
        json(&run_ok(args))
    };
    let default = eom(None);
    assert_eq!(eom(Some(&plain)), default);
    let halved = eom(Some(&half));
    for (h, d) in numbers(&halved["gravity"])
        .iter()
        .zip(numbers(&default["gravity"]))
    {
        assert!(
            (h - 0.5 * d).abs() < 1e-12 * d.abs().max(1.0),
            "{h} vs {d} / 2"
        );
    }
    assert_eq!(halved["mass_matrix"], default["mass_matrix"]);
    let out = run(["eom", "--q", "0,0,0,0", "--settings", "/nonexistent.toml"]);
    assert_eq!(out.status.code(), Some(2));
}

/// Speeds near f64's limit overflow the velocity-squared terms: the
/// numbers are printed (as null in JSON) with a warning naming the term.
#[test]
fn overflowing_terms_are_named_in_a_warning() {
    let out = run_ok([
        "eom",
        "--q",
        "0,0.5,1.4,1.5",
        "--u",
        "1e308,1e308,0,0",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("warning: coriolis not finite"), "{err}");
    assert!(
        json(&out)["coriolis"]
            .as_array()
            .unwrap()
            .iter()
            .any(|x| x.is_null())
    );
    let quiet = run_ok(["eom", "--q", "0,0.5,1.4,1.5", "--u", "1,1,0,0"]);
    assert!(!String::from_utf8_lossy(&quiet.stderr).contains("warning"));
}
