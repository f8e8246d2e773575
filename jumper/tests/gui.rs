//! Headless UI tests of the interactive simulator (egui_kittest; no display,
//! no GPU): widgets found by their labels, clicked, dragged and typed into.

#![cfg(feature = "gui")]

use eframe::egui;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use jumper::gui::JumperApp;
use jumper::gui::app::{Level, QuitState};
use jumper::settings::Settings;

const SIZE: egui::Vec2 = egui::vec2(1280.0, 800.0);
const KNEE: usize = 2;

fn harness(app: JumperApp) -> Harness<'static, JumperApp> {
    let mut h = Harness::builder()
        .with_size(SIZE)
        .build_ui_state(|ui, app: &mut JumperApp| app.ui(ui), app);
    h.run();
    h
}

/// The number in the report label after `name` (e.g. "Maximum jump height").
fn report_value(h: &Harness<'_, JumperApp>, name: &str) -> f64 {
    // The grid puts the value in the label right after the name.
    let labels: Vec<String> = h
        .get_all_by(|_| true)
        .filter(|n| n.accesskit_node().role() == Role::Label)
        .filter_map(|n| {
            let a = n.accesskit_node();
            a.label().or_else(|| a.value())
        })
        .collect();
    let i = labels
        .iter()
        .position(|l| l == name)
        .unwrap_or_else(|| panic!("no label {name:?} in {labels:?}"));
    let text = &labels[i + 1];
    text.split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number in {text:?}"))
}

fn click(h: &mut Harness<'_, JumperApp>, label: &str) {
    h.get_by_label(label).click();
    h.run();
}

/// Drags node `i` of curve `j` vertically by `dy` points.
fn drag_node(h: &mut Harness<'_, JumperApp>, j: usize, i: usize, dy: f32) {
    let app = h.state();
    let start = app
        .editor
        .node_screen_pos(&app.settings.controls, j, i)
        .expect("curve drawn");
    h.hover_at(start);
    h.run();
    h.drag_at(start);
    h.run();
    for k in 1..=4 {
        h.drag_at(start + egui::vec2(0.0, dy * k as f32 / 4.0));
        h.run();
    }
    h.drop_at(start + egui::vec2(0.0, dy));
    h.run();
}

#[test]
fn initialize_then_simulate_shows_the_static_result() {
    let mut h = harness(JumperApp::new());
    click(&mut h, "Initialize");
    click(&mut h, "Simulate");
    let run = h.state().run.as_ref().expect("a run");
    let bw = run.summary.body_weight;
    assert!((bw - 806.9).abs() < 1.0, "body weight {bw}");
    let fnorm = report_value(&h, "Final normal force");
    let height = report_value(&h, "Maximum jump height");
    assert!(
        (fnorm - bw).abs() < 0.5,
        "final normal force {fnorm} vs {bw}"
    );
    // Still: the mass centre stays where it started, so Eq. 4 gives the
    // squat's depth below standing (no rise).
    let s = &run.summary;
    let start = run.plots.height[0].y;
    let rise = height - (start - s.standing_height);
    assert!(rise.abs() < 1e-3, "jump height {height}, rise {rise}");
    assert!((s.final_height - start).abs() < 1e-6);
    // Shown as well as computed.
    assert!((run.summary.final_normal_force - bw).abs() < 1e-3 * bw);
    assert!(h.state().sim_error.is_none());
}

#[test]
fn dragging_a_knee_node_changes_the_jump_height() {
    let mut h = harness(JumperApp::new());
    let before = report_value(&h, "Maximum jump height");
    let node_before = h.state().settings.controls.knee[5];
    drag_node(&mut h, KNEE, 5, -60.0);
    let node_after = h.state().settings.controls.knee[5];
    assert!(
        node_after > node_before + 10.0,
        "dragging up raises the knee torque: {node_before} -> {node_after}"
    );
    let after = report_value(&h, "Maximum jump height");
    assert!(
        (after - before).abs() > 1e-3,
        "jump height did not change: {before} -> {after}"
    );
    // Only that node moved.
    let s = &h.state().settings.controls;
    assert_eq!(s.knee[4], node_before);
    assert_eq!(s.knee[6], node_before);
}

#[test]
fn clicking_near_a_node_moves_it_there() {
    let mut h = harness(JumperApp::new());
    let hip = 3;
    let app = h.state();
    let node = app
        .editor
        .node_screen_pos(&app.settings.controls, hip, 7)
        .unwrap();
    let before = app.settings.controls.hip;
    // Near (a few points beside in time) and well below the node: one click.
    let target = node + egui::vec2(6.0, 40.0);
    let expected = app.editor.transforms[hip]
        .unwrap()
        .value_from_position(target)
        .y;
    h.hover_at(target);
    h.run();
    h.event(egui::Event::PointerButton {
        pos: target,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    h.event(egui::Event::PointerButton {
        pos: target,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run();
    let after = h.state().settings.controls.hip;
    assert!(after[7] < before[7] - 10.0, "{} -> {}", before[7], after[7]);
    for i in (0..10).filter(|&i| i != 7) {
        assert_eq!(after[i], before[i], "node {i}");
    }
    // The node took the torque at the click's height.
    assert!(
        (after[7] - expected).abs() < 1e-9,
        "{} vs {expected}",
        after[7]
    );
}

#[test]
fn a_locked_curve_does_not_move() {
    let mut h = harness(JumperApp::new());
    click(&mut h, "Lock knee");
    let before = h.state().settings.controls.knee;
    drag_node(&mut h, KNEE, 5, -60.0);
    assert_eq!(h.state().settings.controls.knee, before);
}

/// The editor's locks are the optimizer's (the lab's task 9 locks the toe
/// and the ankle): a lock is an undoable edit of the settings, saved and
/// loaded with the file, the last free curve cannot be locked, and a
/// locked curve stays as it is in the optimizer's best jump.
#[test]
fn curves_locked_in_the_editor_stay_as_they_are_in_the_optimizer() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("task9.toml");
    // A small task 9 the optimizer moves in a few dozen evaluations (the
    // lab's needs about 1000 to change its best: over a minute of CI's
    // debug build): 0.2 s, take-off not required, no friction, the SQP
    // from the editor's torques; with the ligaments (without passive
    // torques task 9 has no feasible jump).
    let mut app = JumperApp::new();
    app.settings.controls.duration = 0.2;
    app.settings.optimize = Some(jumper::optimize::OptimizeSettings {
        final_force_tolerance: 1e7,
        friction: false,
        guess: false,
        max_evaluations: 60,
        ..Default::default()
    });
    let mut h = harness(app);
    click(&mut h, "Ligament");
    click(&mut h, "Initialize");
    let base = h.state().settings.clone();
    assert!(base.passive.ligament);
    let locks = |h: &Harness<'_, JumperApp>| -> Vec<bool> {
        (0..4).map(|j| h.state().settings.curve_locked(j)).collect()
    };
    click(&mut h, "Lock toe");
    click(&mut h, "Lock ankle");
    assert_eq!(locks(&h), [true, true, false, false]);
    click(&mut h, "Undo");
    assert_eq!(
        locks(&h),
        [true, false, false, false],
        "undo frees the ankle"
    );
    click(&mut h, "Redo");
    // Not all four: the optimizer would have nothing to change.
    click(&mut h, "Lock knee");
    click(&mut h, "Lock hip");
    assert_eq!(locks(&h), [true, true, true, false]);
    click(&mut h, "Lock knee");
    assert_eq!(locks(&h), [true, true, false, false]);

    h.state_mut().file_field = path.display().to_string();
    h.run();
    click(&mut h, "Save");
    let saved = Settings::load(&path).unwrap();
    assert_eq!(
        (0..4).map(|j| saved.curve_locked(j)).collect::<Vec<_>>(),
        [true, true, false, false]
    );
    let mut fresh = harness(JumperApp::new());
    fresh.state_mut().file_field = path.display().to_string();
    fresh.run();
    click(&mut fresh, "Load");
    assert_eq!(locks(&fresh), [true, true, false, false], "locks loaded");

    click(&mut h, "Optimization");
    assert!(
        h.query_by_label_contains("nodes of knee, hip (toe, ankle locked)")
            .is_some()
    );
    // The run ends on its 60 evaluations (the budget in seconds only
    // bounds it): the free curves moved, the locked ones did not.
    optimize_to_the_end(&mut h, 600.0);
    let best = h.state().optimization.best.clone().expect("a best jump");
    assert_ne!(
        best.controls.knee, base.controls.knee,
        "the run moved the knee"
    );
    assert_eq!(best.controls.toe, base.controls.toe);
    assert_eq!(best.controls.ankle, base.controls.ankle);
    assert_eq!(
        best.optimize.as_ref().map(|o| o.free_curves.clone()),
        Some(vec!["knee".to_string(), "hip".to_string()])
    );
}

#[test]
fn toggling_a_checkbox_changes_the_result() {
    let mut h = harness(JumperApp::new());
    // The static torques of the default pose ignore the ligaments, which act
    // at this pose (the ankle is past its dorsiflexion stop's knee point).
    let before = h.state().run.as_ref().unwrap().summary.clone();
    click(&mut h, "Ligament");
    assert!(h.state().settings.passive.ligament);
    let after = h.state().run.as_ref().unwrap().summary.clone();
    assert_ne!(before, after, "switching ligaments on changes nothing");
    assert!(
        (before.max_jump_height - after.max_jump_height).abs() > 1e-6
            || (before.final_normal_force - after.final_normal_force).abs() > 1e-6
    );
}

#[test]
fn save_then_load_round_trips_the_settings() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lab.toml");
    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 3, -40.0);
    h.get_by_label("Ligament").click();
    h.run();
    let edited: Settings = h.state().settings.clone();
    assert!(h.state().is_dirty());

    assert!(h.query_by_label("Settings file").is_some());
    h.state_mut().file_field = path.display().to_string();
    h.run();
    click(&mut h, "Save");
    assert!(!h.state().is_dirty(), "{:?}", h.state().last_message());
    assert_eq!(Settings::load(&path).unwrap(), edited);

    // Change everything, then load back.
    click(&mut h, "Ground");
    drag_node(&mut h, KNEE, 3, 70.0);
    assert_ne!(h.state().settings, edited);
    click(&mut h, "Load");
    assert_eq!(h.state().settings, edited);
    assert!(!h.state().is_dirty());
    assert_eq!(h.state().current_file.as_deref(), Some(path.as_path()));

    // Initialize from the loaded file instead of static torques.
    drag_node(&mut h, KNEE, 7, 50.0);
    click(&mut h, "the loaded file");
    click(&mut h, "Initialize");
    assert_eq!(h.state().settings, edited);
    click(&mut h, "static torques");
    click(&mut h, "Initialize");
    let c = &h.state().settings.controls;
    assert!(c.knee.iter().all(|&v| v == c.knee[0]), "static: constant");
}

#[test]
fn a_file_that_fails_to_load_keeps_the_work_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "format = \"jumper-settings/1\"\n[pose]\nankle = 30\n",
    )
    .unwrap();
    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 3, -40.0);
    let work = h.state().settings.clone();
    h.state_mut().file_field = path.display().to_string();
    click(&mut h, "Load");
    assert_eq!(h.state().settings, work);
    let m = h.state().last_message().unwrap().clone();
    assert_eq!(m.level, Level::Error);
    assert!(m.text.contains("Load failed"), "{}", m.text);
    assert!(h.query_by_label_contains("Load failed").is_some());
}

#[test]
fn undo_restores_the_previous_node_value() {
    let mut h = harness(JumperApp::new());
    let original = h.state().settings.controls.knee[5];
    drag_node(&mut h, KNEE, 5, -50.0);
    let dragged = h.state().settings.controls.knee[5];
    assert_ne!(dragged, original);
    click(&mut h, "Undo");
    assert_eq!(h.state().settings.controls.knee[5], original);
    click(&mut h, "Redo");
    assert_eq!(h.state().settings.controls.knee[5], dragged);
    // Keyboard too.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(h.state().settings.controls.knee[5], original);
}

#[test]
fn an_integration_failure_shows_a_message() {
    let mut h = harness(JumperApp::new());
    // Select a knee node, then type an absurd torque into the node field.
    drag_node(&mut h, KNEE, 4, 0.0);
    assert_eq!(h.state().editor.selected, Some((KNEE, 4)));
    h.get_by_label("Selected node torque (N m)")
        .set_value_accesskit(1e9);
    h.run();
    assert_eq!(h.state().settings.controls.knee[4], 1e9);
    let err = h.state().sim_error.clone().expect("the simulation fails");
    assert!(
        h.query_all_by_label_contains("Simulation failed").count() >= 1,
        "no failure message shown for {err}"
    );
    // It names the node typed, not only how the integration failed.
    assert!(
        err.contains("likely cause: knee node 5 of 10"),
        "the node named in {err}"
    );
    // The motion up to the failure is shown, as `jumper simulate`'s
    // PARTIAL RUN, and the last complete run faintly behind it.
    let partial = h.state().run.as_ref().map(|r| r.duration());
    assert!(partial.is_some_and(|t| t > 0.0 && t < 0.5), "{partial:?}");
    assert!(
        h.state()
            .previous
            .as_ref()
            .is_some_and(|r| r.duration() == 0.5)
    );
    assert!(h.query_by_label_contains("PARTIAL RUN").is_some());
    assert!(
        h.query_by_label_contains("none: the integration stopped before the end")
            .is_some(),
        "the verdict of a partial run"
    );
    // A partial run is neither pinned nor exported as a report.
    assert!(h.get_by_label("Pin run").accesskit_node().is_disabled());
    let dir = tempfile::tempdir().unwrap();
    let image = dir.path().join("partial.png");
    h.state_mut().export_field = image.display().to_string();
    h.run();
    h.get_by_label("Export report PNG").scroll_to_me();
    h.run();
    click(&mut h, "Export report PNG");
    assert!(!image.exists(), "no report image of a partial run");
    // And undo brings the jumper back.
    click(&mut h, "Undo");
    assert!(h.state().sim_error.is_none());
    assert!(h.query_by_label_contains("PARTIAL RUN").is_none());
}

/// A torque that keeps the integrator busy past the window's step budget
/// says that `jumper simulate` would go on (it finishes the same file).
#[test]
fn the_step_budget_is_named_as_the_windows() {
    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 4, 0.0);
    h.get_by_label("Selected node torque (N m)")
        .set_value_accesskit(5e5);
    h.run();
    let err = h.state().sim_error.clone().expect("the simulation fails");
    assert!(err.contains("the simulator stops at 20000 steps"), "{err}");
}

#[test]
fn pose_angles_are_labelled_and_initialize_uses_them() {
    let mut h = harness(JumperApp::new());
    h.get_by_label("Knee angle").set_value_accesskit(60.0);
    h.run();
    assert_eq!(h.state().settings.pose.knee, 60.0);
    const HINT: &str = jumper::gui::control_panel::STALE_HOLD_HINT;
    assert!(h.query_by_label(HINT).is_some(), "the pose changed");
    click(&mut h, "Initialize");
    let fnorm = report_value(&h, "Final normal force");
    let bw = h.state().run.as_ref().unwrap().summary.body_weight;
    assert!((fnorm - bw).abs() < 0.5, "static at the new pose: {fnorm}");
    assert!(h.query_by_label(HINT).is_none(), "initialized");
    // Again changes nothing, records nothing, and says so.
    let steps = h.state().history.undo_len();
    click(&mut h, "Initialize");
    let said = h.state().last_message().map(|m| m.text.clone());
    assert!(
        said.as_deref()
            .is_some_and(|t| t.starts_with("Already initialized")),
        "{said:?}"
    );
    assert_eq!(h.state().history.undo_len(), steps);
    // The ligaments act at this pose: the hold is stale again.
    click(&mut h, "Ligament");
    assert!(
        h.query_by_label(HINT).is_some(),
        "the passive torques changed"
    );
    // A curve that is not constant is no hold, and gets no hint.
    drag_node(&mut h, KNEE, 5, -60.0);
    assert!(h.query_by_label(HINT).is_none(), "not a static hold");
}

/// The model window edits the settings' `[model]` table: the simulation
/// takes the new body at once, Initialize holds it still (F_N = its weight,
/// summed here from the model file's parameter list), and undo, redo and
/// Reset bring the model file's body back.
#[test]
fn the_model_window_changes_the_body_simulated() {
    use jumper::eom::PARAMETERS;
    let default_of = |name: &str| PARAMETERS.iter().find(|p| p.name == name).unwrap().default;
    let weight = |m_trunk: f64| {
        let masses: f64 = PARAMETERS
            .iter()
            .filter(|p| p.unit == "kg")
            .map(|p| {
                if p.name == "m_trunk" {
                    m_trunk
                } else {
                    p.default
                }
            })
            .sum();
        masses * default_of("g")
    };

    let mut h = harness(JumperApp::new());
    assert!(h.query_by_label("m_trunk").is_none(), "closed at start");
    click(&mut h, "Model");
    h.get_by_label("m_trunk").set_value_accesskit(65.0);
    h.run();
    assert_eq!(h.state().settings.model.get("m_trunk"), Some(&65.0));
    let bw = h
        .state()
        .run
        .as_ref()
        .expect("re-simulated")
        .summary
        .body_weight;
    assert!((bw - weight(65.0)).abs() < 1e-9, "body weight {bw}");

    click(&mut h, "Initialize");
    let fnorm = report_value(&h, "Final normal force");
    assert!(
        (fnorm - weight(65.0)).abs() < 0.5 && (fnorm - weight(default_of("m_trunk"))).abs() > 50.0,
        "static F_N {fnorm} N, expected {} N",
        weight(65.0)
    );

    click(&mut h, "Undo"); // Initialize
    click(&mut h, "Undo"); // the edit
    assert!(h.state().settings.model.is_empty());
    click(&mut h, "Redo");
    assert_eq!(h.state().settings.model.get("m_trunk"), Some(&65.0));
    click(&mut h, "Reset");
    assert!(
        h.state().settings.model.is_empty(),
        "{:?}",
        h.state().settings.model
    );
    let bw = h.state().run.as_ref().unwrap().summary.body_weight;
    assert!((bw - weight(default_of("m_trunk"))).abs() < 1e-9);
}

/// The model window's activation switch adds the default `[activation]`
/// table, the jump shown is the activated one, its time constants are
/// edited in ms, off and on again keeps them, undo steps back through it
/// all, and the torque-velocity switch changes the jump.
#[test]
fn the_model_window_switches_activation_dynamics_on() {
    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 4, -60.0);
    let plain = h.state().run.as_ref().unwrap().summary.max_jump_height;
    click(&mut h, "Model");
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    let a = h.state().settings.activation.expect("switched on");
    assert_eq!((a.tau_rise, a.tau_fall), (0.020, 0.200));
    let lagged = h.state().run.as_ref().unwrap().summary.max_jump_height;
    assert!((lagged - plain).abs() > 1e-4, "{lagged} vs {plain}");
    // The simulator shows what `simulate` gives for the file, activated.
    let direct = jumper::simulate::simulate(&h.state().settings, &Default::default()).unwrap();
    assert_eq!(lagged, direct.summary.max_jump_height);
    // The plots show the activations (extensors up, flexors negated), the
    // simulation's at every sample.
    let run = h.state().run.as_ref().unwrap();
    let shown = run.plots.activations.as_ref().expect("activations plotted");
    let states = direct.model_series.as_ref().unwrap();
    for (k, series) in shown.iter().enumerate() {
        assert_eq!(series.len(), run.t.len());
        let (side, sign) = if k < 4 {
            ("a_ext", 1.0)
        } else {
            ("a_flex", -1.0)
        };
        let name = format!("{side}_{}", jumper::settings::CURVES[k % 4]);
        let column = states.column(&name).expect("an activation column");
        for (p, a) in series.iter().zip(column) {
            assert_eq!(p.y, sign * a);
        }
    }

    h.get_by_label("Rise (ms)").set_value_accesskit(10.0);
    h.run();
    let rise = |h: &Harness<'_, JumperApp>| h.state().settings.activation.map(|a| a.tau_rise);
    assert_eq!(rise(&h), Some(0.010));
    // Off and on again keeps the edited table.
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    assert_eq!(rise(&h), None);
    assert!(h.state().run.as_ref().unwrap().plots.activations.is_none());
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    assert_eq!(rise(&h), Some(0.010));
    // Each step undoes.
    for expected in [None, Some(0.010), Some(0.020), None] {
        click(&mut h, "Undo");
        assert_eq!(rise(&h), expected);
    }
    // The generators' torque-velocity switch: a different jump, the file's.
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    click(&mut h, "Torque-velocity");
    assert_eq!(
        h.state().settings.activation.map(|a| a.force_velocity),
        Some(false)
    );
    let constant = h.state().run.as_ref().unwrap().summary.max_jump_height;
    assert!((constant - lagged).abs() > 1e-4, "{constant} vs {lagged}");
    let direct = jumper::simulate::simulate(&h.state().settings, &Default::default()).unwrap();
    assert_eq!(constant, direct.summary.max_jump_height);
}

/// Opening the model window never edits: a file's values outside the
/// fields' drag ranges (a 2 s fall time, a 1e-9 kg foot) stay as they are,
/// with nothing to undo.
#[test]
fn the_model_window_leaves_out_of_range_values_alone() {
    let mut settings = JumperApp::new().settings;
    settings.activation = Some(jumper::activation::ActivationSettings {
        tau_fall: 2.0,
        ..Default::default()
    });
    settings.model.insert("m_foot".into(), 1e-9);
    let mut app = JumperApp::with_settings(settings.clone());
    // Opened directly: "Model" also labels the report's row of overrides.
    app.show_model = true;
    let mut h = harness(app);
    h.run();
    assert!(h.query_by_label("Fall (ms)").is_some(), "window drawn");
    assert_eq!(h.state().settings, settings);
    assert!(!h.state().history.can_undo());
}

#[test]
fn quit_with_unsaved_changes_asks_first() {
    let mut h = harness(JumperApp::new());
    click(&mut h, "Quit");
    assert_eq!(h.state().quit, QuitState::Quit, "nothing to save: quits");

    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 2, -30.0);
    click(&mut h, "Quit");
    assert_eq!(h.state().quit, QuitState::Confirming);
    click(&mut h, "Cancel");
    assert_eq!(h.state().quit, QuitState::Running);
    click(&mut h, "Quit");
    click(&mut h, "Quit without saving");
    assert_eq!(h.state().quit, QuitState::Quit);
}

/// The default app in Optimization mode, an optimization with this budget
/// (s) started from the panel.
fn start_optimizing(budget: f64) -> Harness<'static, JumperApp> {
    start_optimizing_app(JumperApp::new(), budget)
}

/// `app` in Optimization mode, an optimization with this budget (s)
/// started from the panel.
fn start_optimizing_app(app: JumperApp, budget: f64) -> Harness<'static, JumperApp> {
    let mut h = harness(app);
    click(&mut h, "Optimization");
    h.get_by_label("Budget (s)").set_value_accesskit(budget);
    h.run();
    assert_eq!(h.state().optimization_budget(), budget);
    h.get_by_label("Start optimization").click();
    h.step();
    h.step();
    assert!(h.state().optimization.running);
    h
}

/// In Optimization mode already: runs an optimization of `budget` s from
/// the panel to its end (at most a minute).
fn optimize_to_the_end(h: &mut Harness<'static, JumperApp>, budget: f64) {
    h.get_by_label("Budget (s)").set_value_accesskit(budget);
    h.run();
    h.get_by_label("Start optimization").click();
    h.step();
    h.step();
    assert!(
        h.state().optimization.running,
        "{:?}",
        h.state().last_message()
    );
    let start = std::time::Instant::now();
    while h.state().optimization.running && start.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    assert!(
        !h.state().optimization.running,
        "finished within five minutes"
    );
}

#[test]
fn optimization_mode_runs_the_optimizer_live() {
    // An evaluation budget: the same work however loaded the machine is
    // (about 110 evaluations find a jump 0.23 m high, far above the static
    // squat it starts from; 300 took 67 s of a debug build).
    let mut app = JumperApp::new();
    app.settings.optimize = Some(jumper::optimize::OptimizeSettings {
        max_evaluations: 120,
        ..Default::default()
    });
    let mut h = start_optimizing_app(app, 600.0);
    assert!(h.query_by_label("Stop optimization").is_some());
    let start = std::time::Instant::now();
    let mut live = false;
    while h.state().optimization.running && start.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
        // While it runs, the panels show the last best it sent, simulated.
        let app = h.state();
        if app.optimization.running
            && let Some(best) = app.optimization.best.as_deref()
        {
            assert_eq!(app.shown_run().unwrap().settings, *best);
            assert!(app.showing_best());
            live = true;
        }
    }
    assert!(live, "a best jump was shown while the optimizer ran");
    let p = h.state().optimization.clone();
    assert!(!p.running, "finished within its budget");
    assert!(p.evaluations > 0);
    let best = *p.best.unwrap();
    h.run();
    assert_eq!(h.state().optimization_run.as_ref().unwrap().settings, best);
    // The best's report can be exported from this panel too.
    let dir = tempfile::tempdir().unwrap();
    export_report_png(&mut h, &dir.path().join("best.png"));
    let before = h.state().settings.clone();
    click(&mut h, "Use the best jump");
    assert_eq!(h.state().settings, best);
    // The faint previous run is the jump before it, not the best again.
    assert_ne!(best, before, "the run found a better jump than its input");
    let previous = h.state().previous.as_ref().expect("a previous run");
    assert_eq!(previous.settings, before);
    // Taken: the panels follow the editor again, which now holds the best.
    assert!(!h.state().showing_best());
    assert_eq!(h.state().shown_run().unwrap().settings, best);
    // Accepting is one undoable edit, and the panels show the undo.
    click(&mut h, "Undo");
    assert_eq!(h.state().settings, before);
    assert_eq!(h.state().shown_run().unwrap().settings, before);
    click(&mut h, "Simulation");
    assert!(h.query_by_label("Initialize").is_some());
}

/// With activation dynamics on, the panel says how it searches and runs
/// it, and the best it offers is an activated jump.
#[test]
fn optimization_mode_searches_activated_jumps() {
    let mut app = JumperApp::new();
    app.settings.activation = Some(Default::default());
    let mut h = harness(app);
    click(&mut h, "Optimization");
    assert!(
        h.query_by_label_contains("guesses become excitations")
            .is_some()
    );
    optimize_to_the_end(&mut h, 1.0);
    let p = h.state().optimization.clone();
    let best = p.best.expect("a best jump");
    assert!(best.activation.is_some());
    // The activation note above does not push the button out of the panel.
    h.run();
    click(&mut h, "Use the best jump");
    assert_eq!(h.state().settings, *best);
}

/// Loading a file while the optimizer runs stops it: its last report does
/// not bring back a best jump of the old problem to offer over the file.
#[test]
fn loading_a_file_stops_a_running_optimization() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("other.toml");
    let mut other = Settings::default();
    other.pose.knee = 60.0;
    other.save(&path).unwrap();
    let mut h = start_optimizing(600.0);
    h.state_mut().file_field = path.display().to_string();
    h.run();
    h.state_mut().perform(jumper::gui::app::Action::Load);
    h.run();
    assert_eq!(h.state().settings, other);
    assert!(!h.state().optimization.running);
    // Long enough for a stopped optimizer's final report to arrive.
    for _ in 0..20 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.step();
    }
    assert!(h.state().optimization.best.is_none(), "an old best is back");
    assert!(h.query_by_label("Use the best jump").is_none());
}

/// The budget field starts at the loaded file's `[optimize] budget_seconds`.
#[test]
fn the_budget_field_takes_the_files_budget() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.toml");
    let long = Settings {
        optimize: Some(jumper::optimize::OptimizeSettings {
            budget_seconds: 90.0,
            ..Default::default()
        }),
        ..Settings::default()
    };
    long.save(&path).unwrap();
    let mut h = harness(JumperApp::new());
    assert_eq!(h.state().optimization_budget(), 30.0);
    h.state_mut().file_field = path.display().to_string();
    h.run();
    h.state_mut().perform(jumper::gui::app::Action::Load);
    h.run();
    assert_eq!(h.state().optimization_budget(), 90.0);
    // The field edits the settings: typed, the budget is saved with the
    // file, and it can be undone.
    click(&mut h, "Optimization");
    h.get_by_label("Budget (s)").set_value_accesskit(45.0);
    h.run();
    assert!(h.state().is_dirty());
    let again = dir.path().join("again.toml");
    h.state_mut().file_field = again.display().to_string();
    h.state_mut().perform(jumper::gui::app::Action::Save);
    h.run();
    let saved = Settings::load(&again).unwrap();
    assert_eq!(saved.optimize.unwrap().budget_seconds, 45.0);
    click(&mut h, "Undo");
    assert_eq!(h.state().optimization_budget(), 90.0);
}

/// A lock or a budget leaves the motion as it is: the faint previous run
/// stays the jump before the last torque edit, not the current one again.
#[test]
fn a_lock_or_a_budget_keeps_the_previous_run() {
    let mut h = harness(JumperApp::new());
    let start = h.state().settings.clone();
    drag_node(&mut h, KNEE, 5, -60.0);
    assert_ne!(h.state().settings, start, "the drag changed the knee");
    let previous =
        |h: &Harness<'_, JumperApp>| h.state().previous.as_ref().map(|run| run.settings.clone());
    assert_eq!(previous(&h), Some(start.clone()));
    click(&mut h, "Lock toe");
    assert!(h.state().settings.curve_locked(0));
    assert_eq!(previous(&h), Some(start.clone()), "after a lock");
    click(&mut h, "Optimization");
    h.get_by_label("Budget (s)").set_value_accesskit(45.0);
    h.run();
    assert_eq!(h.state().optimization_budget(), 45.0);
    assert_eq!(previous(&h), Some(start), "after a budget edit");
    // A torque edit after them moves the previous run on as before.
    click(&mut h, "Simulation");
    let edited = h.state().settings.clone();
    drag_node(&mut h, KNEE, 6, -60.0);
    assert_eq!(previous(&h), Some(edited));
}

/// Activation switched off in one file and on again after loading another
/// starts from that file's table (here the defaults), not the first's.
#[test]
fn loading_a_file_forgets_the_activation_table_switched_off() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plain.toml");
    Settings::default().save(&path).unwrap();
    let mut app = JumperApp::new();
    app.settings.activation = Some(jumper::activation::ActivationSettings {
        tau_rise: 0.005,
        ..Default::default()
    });
    let mut h = harness(app);
    click(&mut h, "Model");
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    assert!(h.state().settings.activation.is_none());
    h.state_mut().file_field = path.display().to_string();
    h.run();
    h.state_mut().perform(jumper::gui::app::Action::Load);
    h.run();
    click(&mut h, "Activation dynamics (seed Eq. 3)");
    let a = h.state().settings.activation.expect("switched on");
    assert_eq!(a.tau_rise, 0.020, "the default table, not the old file's");
}

#[test]
fn stop_ends_an_optimization_early_with_its_best() {
    let mut h = start_optimizing(600.0);
    let start = std::time::Instant::now();
    // While it runs the curves take no edits (the run works on the settings
    // it started from, and taking its best would replace them).
    let before = h.state().settings.clone();
    drag_node(&mut h, KNEE, 5, -60.0);
    click(&mut h, "Lock toe");
    click(&mut h, "Simulation");
    click(&mut h, "Ligament");
    click(&mut h, "Initialize");
    assert_eq!(h.state().settings, before, "edited during the run");
    click(&mut h, "Optimization");
    // Nor does Undo change them, by button or key, though the budget
    // typed before Start is an edit to undo.
    assert!(h.state().history.can_undo(), "the budget is an edit");
    assert!(h.get_by_label("Undo").accesskit_node().is_disabled());
    h.get_by_label("Undo").click();
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(h.state().settings, before, "undone during the run");
    click(&mut h, "Stop optimization");
    while h.state().optimization.running && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
    let p = h.state().optimization.clone();
    assert!(!p.running);
    assert!(
        start.elapsed().as_secs() < 60,
        "stopped long before its 600 s budget"
    );
    assert!(p.message.contains("stopped"), "{}", p.message);
    assert!(p.best.is_some(), "the best so far is kept");
    // The best so far can be saved from this panel, and the editor keeps
    // its own settings; not over the editor's own file.
    let dir = tempfile::tempdir().unwrap();
    let own = dir.path().join("mine.toml");
    h.state_mut().file_field = own.display().to_string();
    h.state_mut().perform(jumper::gui::app::Action::Save);
    h.run();
    let best_file = dir.path().join("mine-best.toml");
    assert_eq!(h.state().best_field, best_file.display().to_string());
    click(&mut h, "Save the best jump");
    assert_eq!(Settings::load(&best_file).unwrap(), *p.best.unwrap());
    assert_eq!(h.state().settings, before);
    h.state_mut().best_field = own.display().to_string();
    click(&mut h, "Save the best jump");
    assert_eq!(h.state().last_message().unwrap().level, Level::Error);
    assert_eq!(
        Settings::load(&own).unwrap(),
        before,
        "the editor's file kept"
    );
    // A name of the user's own stays when the settings are saved again.
    let custom = dir.path().join("custom.toml").display().to_string();
    h.state_mut().best_field = custom.clone();
    h.state_mut().perform(jumper::gui::app::Action::Save);
    h.run();
    assert_eq!(h.state().best_field, custom);
    // After the run, Undo works again: the budget goes back to the default.
    click(&mut h, "Undo");
    assert_eq!(h.state().optimization_budget(), 30.0);
}

#[test]
fn animate_plays_to_the_end() {
    let mut h = harness(JumperApp::new());
    drag_node(&mut h, KNEE, 6, -80.0);
    h.get_by_label("Animate").click();
    h.step();
    h.step();
    assert!(h.state().anim.playing);
    for _ in 0..2000 {
        if !h.state().anim.playing {
            break;
        }
        h.step();
        eprintln!("t {}", h.state().anim.time);
    }
    let app = h.state();
    assert!(!app.anim.playing, "stopped at the end");
    assert_eq!(app.anim.time, app.run.as_ref().unwrap().duration());
}

#[test]
fn export_report_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.png");
    let mut h = harness(JumperApp::new());
    h.state_mut().export_field = path.display().to_string();
    click(&mut h, "Export report PNG");
    let bytes = std::fs::read(&path).expect("report written");
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(bytes.len() > 20_000, "a report with text and plots");
    // With activation dynamics the report adds the activations' panel.
    h.state_mut().settings.activation = Some(Default::default());
    click(&mut h, "Simulate");
    assert!(h.state().run.as_ref().unwrap().plots.activations.is_some());
    let activated = std::env::var_os("JUMPER_REPORT_PNG")
        .map_or_else(|| dir.path().join("activated.png"), Into::into);
    h.state_mut().export_field = activated.display().to_string();
    click(&mut h, "Export report PNG");
    let with = std::fs::read(&activated).expect("activated report written");
    assert_eq!(&with[1..4], b"PNG");
    assert_ne!(with, bytes);
}

/// In a window narrower than the design size the control panel's buttons
/// wrap onto more rows; the panel scrolls to them instead of clipping the
/// export row (at 1200 x 800 it lay below the panel's edge, unclickable).
#[test]
fn a_narrow_window_scrolls_to_every_control() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1200.0, 800.0))
        .build_ui_state(|ui, app: &mut JumperApp| app.ui(ui), JumperApp::new());
    h.run();
    export_report_png(&mut h, &dir.path().join("report.png"));
}

/// Exports the report image to `path` from the control panel (scrolled to
/// its export row) and checks that a PNG was written.
fn export_report_png(h: &mut Harness<'static, JumperApp>, path: &std::path::Path) {
    h.state_mut().export_field = path.display().to_string();
    h.run();
    h.get_by_label("Export report PNG").scroll_to_me();
    h.run();
    click(h, "Export report PNG");
    let bytes = std::fs::read(path).expect("report written");
    assert_eq!(&bytes[1..4], b"PNG");
}

/// The model window in the smallest window (900 x 600), with activation on
/// and a model override (its tallest content), scrolls to its last switch.
#[test]
fn the_model_window_scrolls_in_a_small_window() {
    let mut app = JumperApp::new();
    app.settings.activation = Some(Default::default());
    app.settings.model.insert("m_trunk".into(), 60.0);
    let mut h = Harness::builder()
        .with_size(egui::vec2(900.0, 600.0))
        .build_ui_state(|ui, app: &mut JumperApp| app.ui(ui), app);
    h.run();
    click(&mut h, "Model");
    h.get_by_label("Torque-velocity").scroll_to_me();
    h.run();
    click(&mut h, "Torque-velocity");
    let a = h.state().settings.activation.expect("still on");
    assert!(!a.force_velocity, "the switch was reached and clicked");
}

#[test]
fn without_a_display_the_binary_points_at_the_command_line() {
    for args in [&[][..], &["gui"][..]] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_jumper"))
            .args(args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("needs a display"), "{err}");
        assert!(err.contains("jumper simulate --settings FILE"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn optimization_progress_shows_live() {
    let mut h = harness(JumperApp::new());
    click(&mut h, "Optimization");
    let (tx, rx) = std::sync::mpsc::channel();
    h.state_mut().attach_optimizer(rx);
    tx.send(jumper::gui::app::OptimizationProgress {
        running: true,
        iteration: 17,
        best_height: Some(0.25),
        message: "searching".into(),
        ..Default::default()
    })
    .unwrap();
    h.step();
    h.step();
    assert_eq!(h.state().optimization.iteration, 17);
    assert!(h.query_by_label("0.250 m").is_some());
    assert!(h.state().optimization_run.is_none(), "no best sent yet");
    // A new best is simulated and shown; a report without one keeps it.
    let mut best = h.state().settings.clone();
    best.controls.knee[9] += 50.0;
    for b in [Some(Box::new(best.clone())), None] {
        tx.send(jumper::gui::app::OptimizationProgress {
            running: true,
            iteration: 18,
            best: b,
            ..Default::default()
        })
        .unwrap();
        h.step();
        h.step();
        let app = h.state();
        assert_eq!(app.optimization.best.as_deref(), Some(&best));
        assert_eq!(app.shown_run().unwrap().settings, best);
        assert_ne!(app.settings, best, "the editor keeps the user's settings");
    }
    assert!(
        h.query_by_label("Report: the optimizer's best jump so far (final time)")
            .is_some()
    );
    drop(tx);
    h.step();
    // A loaded file is a new problem: the old best is no longer shown.
    let app = h.state_mut();
    app.file_field = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/settings/task1-no-passive.toml"
    )
    .to_string();
    app.perform(jumper::gui::app::Action::Load);
    assert!(!app.showing_best());
    assert!(app.optimization.best.is_none());
    assert_eq!(app.shown_run().unwrap().settings, app.settings);
    h.step();
    assert!(
        !h.state().optimization.running,
        "a finished optimizer stops"
    );
}

/// Issue 6's envelope in Simulation mode: drawn in the editor, the nodes
/// outside it ringed, a warning in the report; never a clamp (the nodes
/// and the jump stay as given).
#[test]
fn the_editor_and_the_report_warn_where_torques_leave_the_envelope() {
    const HIP: usize = 3;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/settings/task1-no-passive.toml"
    );
    let settings = Settings::load(std::path::Path::new(path)).unwrap();
    let h = harness(JumperApp::with_settings(settings.clone()));
    let app = h.state();
    assert_eq!(app.settings, settings, "warned, not clamped");
    let run = app.run.as_ref().unwrap();
    // Independently of the window: the simulation's own samples checked
    // against the file's envelopes.
    let samples = jumper::simulate::simulate(&settings, &Default::default())
        .unwrap()
        .samples;
    let hip = jumper::optimize::envelope::check(&settings, &samples)
        .into_iter()
        .find(|e| e.joint == "hip")
        .expect("task 1's hip push is too fast for the hip's envelope");
    assert_eq!(run.excursions.iter().find(|e| e.joint == "hip"), Some(&hip));
    let warning = format!("Warning: {}", hip.brief());
    assert!(h.query_by_label(&warning).is_some(), "{warning}");
    // The ringed hip nodes are exactly those outside the envelope (by more
    // than the 1 N m tolerance) at the sample nearest after their time.
    let tf = settings.controls.duration;
    let nodes: Vec<[f64; 2]> = (0..10)
        .map(|i| [tf * i as f64 / 9.0, settings.controls.hip[i]])
        .collect();
    let ringed = jumper::gui::torque_editor::nodes_outside(run, HIP, &nodes);
    assert!(!ringed.is_empty());
    for [t, v] in &nodes {
        let s = samples
            .iter()
            .find(|s| s.t >= *t - 1e-12)
            .unwrap_or(samples.last().unwrap());
        let (lo, hi) = jumper::optimize::Envelopes::DEFAULT.limits(HIP, s.u[HIP]);
        let outside = *v > hi + 1.0 || *v < lo - 1.0;
        assert_eq!(
            ringed.contains(&[*t, *v]),
            outside,
            "{t} {v} in [{lo}, {hi}]"
        );
    }

    // The static squat is inside every envelope: no rings, no warning.
    let h = harness(JumperApp::new());
    let app = h.state();
    let run = app.run.as_ref().unwrap();
    assert!(run.excursions.is_empty());
    for (j, curve) in app.settings.controls.curves().iter().enumerate() {
        let nodes: Vec<[f64; 2]> = (0..10).map(|i| [0.5 * i as f64 / 9.0, curve[i]]).collect();
        assert!(jumper::gui::torque_editor::nodes_outside(run, j, &nodes).is_empty());
    }
}

/// At 1024 points wide the export row wraps inside the control panel
/// (the window button ran past the panel's clipped edge, half hidden).
#[test]
fn the_export_row_fits_a_small_window() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1024.0, 700.0))
        .build_ui_state(|ui, app: &mut JumperApp| app.ui(ui), JumperApp::new());
    h.run();
    h.get_by_label("Export window PNG").scroll_to_me();
    h.run();
    let button = h.get_by_label("Export window PNG").rect();
    // The settings file field reaches the panel's right edge.
    let panel_right = h.get_by_label("Settings file").rect().max.x;
    assert!(
        button.max.x <= panel_right,
        "the button ends at x = {} past the panel's {panel_right}",
        button.max.x
    );
}

/// Typing `nan` into a drag field leaves its value (egui took it to the
/// top of the range: a knee at 180 degrees).
#[test]
fn a_typed_nan_is_refused() {
    let mut h = harness(JumperApp::new());
    let knee = h.state().settings.pose.knee;
    h.get_by_label("Knee angle").click();
    h.run();
    h.get_by_label("Knee angle").type_text("nan");
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!(h.state().settings.pose.knee, knee);
    h.get_by_label("Knee angle").click();
    h.run();
    h.get_by_label("Knee angle").type_text("75");
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!(
        h.state().settings.pose.knee,
        75.0,
        "a number typed is taken"
    );
}

/// The report's verdict is the one `jumper simulate` gives the same file:
/// a clean, possible jump (the best known jump with ligaments) and the
/// hand-made task-1 push-off, which the ground would have to pull.
#[test]
fn the_report_gives_the_command_lines_verdict() {
    let dir = env!("CARGO_MANIFEST_DIR");
    for (file, name, text) in [
        (
            "benches/best-known/ligament.toml",
            "jump",
            "a jump a body could make",
        ),
        (
            "examples/settings/task1-no-passive.toml",
            "not_possible",
            "not a motion a body could make",
        ),
    ] {
        let path = format!("{dir}/{file}");
        let h = harness(JumperApp::with_settings(Settings::load(&path).unwrap()));
        assert!(h.query_by_label_contains(text).is_some(), "{file}: {text}");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_jumper"))
            .args(["simulate", "--json", "--settings", &path])
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["verdict"], name, "{file}");
    }
}

/// The window refuses a duration the settings file would (typed in
/// milliseconds), with the settings' own message.
#[test]
fn the_window_refuses_a_duration_in_milliseconds() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/settings/task1-no-passive.toml"
    );
    let mut settings = Settings::load(path).unwrap();
    settings.controls.duration = 500.0;
    let Err(failed) = jumper::gui::sim_bridge::simulate(&settings) else {
        panic!("a 500 s jump ran");
    };
    assert!(
        failed.message.contains("was it in milliseconds?"),
        "{}",
        failed.message
    );
    assert!(failed.partial.is_none());
}
