//! The simulator's state, its actions, and the four-panel layout.
//!
//! [`JumperApp::ui`] draws everything into one [`egui::Ui`], so the same code
//! runs in the window (eframe) and in headless tests (egui_kittest).

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, Key, KeyboardShortcut, Modifiers, Rect, RichText, UiBuilder};

use super::sim_bridge::{self, Run};
use super::undo::History;
use crate::optimize::OptimizeSettings;
use crate::settings::Settings;

/// The file name the Save/Load field starts with.
pub const DEFAULT_FILE: &str = "jumper-settings.toml";

/// The file name the Optimization panel's "Save the best jump" field
/// starts with (then `<settings file>-best.toml`, [`best_file_for`]).
pub const DEFAULT_BEST_FILE: &str = "jumper-settings-best.toml";

/// Simulation or Optimization (the lab's mode selector).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Simulation,
    Optimization,
}

/// Live progress of an optimization, as the optimizer reports it (once per
/// generation, from its thread); the Optimization panel draws what is here.
#[derive(Debug, Clone, Default)]
pub struct OptimizationProgress {
    pub running: bool,
    /// Generations so far.
    pub iteration: usize,
    pub evaluations: usize,
    /// Best jump height so far (m).
    pub best_height: Option<f64>,
    /// Whether the best so far meets every constraint.
    pub feasible: bool,
    /// Share of the budget used (0..1).
    pub budget_fraction: f64,
    pub message: String,
    /// The best settings so far: a report carries them when they have
    /// changed (at most a few times a second, and always at the end); the
    /// window keeps the last ones it got.
    pub best: Option<Box<Settings>>,
}

/// Kind of a message in the window's message area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Error,
}

/// A message shown in the window.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub level: Level,
    pub text: String,
}

/// Animation playback state.
#[derive(Debug, Clone)]
pub struct Animation {
    /// Time shown (s): the figure, the plots' cursor.
    pub time: f64,
    pub playing: bool,
    /// Playback speed: 1 = real time.
    pub speed: f64,
}

/// Buttons and other discrete actions, run after the frame's widgets.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Initialize,
    Simulate,
    Animate,
    Save,
    Load,
    Quit,
    Undo,
    Redo,
    ResetCurve(usize),
    /// Lock (true) or free curve j: an undoable edit of the `[optimize]`
    /// table's `free_curves` ([`Settings::with_curve_locked`]).
    LockCurve(usize, bool),
    /// Replace the settings with the optimizer's best (undoable).
    UseBest,
    /// Write the optimizer's best to the best-file field's path; the
    /// editor keeps its settings (`jumper optimize -o BEST.toml`).
    SaveBest,
    PinRun,
    UnpinRun,
    ExportReport,
    ExportWindow,
}

/// The quit flow: closing with unsaved changes asks first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QuitState {
    #[default]
    Running,
    /// The "unsaved changes" question is showing.
    Confirming,
    /// The window should close now.
    Quit,
}

/// The interactive simulator.
pub struct JumperApp {
    /// What is being edited; its `[model]` table, if any, sets the model.
    pub settings: Settings,
    /// The settings as last saved or loaded (or as started): the unsaved-changes reference.
    pub baseline: Settings,
    /// The Save/Load file field.
    pub file_field: String,
    /// The file the settings were last saved to or loaded from.
    pub current_file: Option<PathBuf>,
    /// The report-image field.
    pub export_field: String,
    /// The Optimization panel's "Save the best jump" file field.
    pub best_field: String,
    pub mode: Mode,
    /// Initialize from the loaded file instead of static torques.
    pub init_from_file: bool,
    pub optimization: OptimizationProgress,
    /// The optimizer's best jump so far, simulated: what the animation,
    /// the report and the plots show in Optimization mode (the editor draws
    /// its curves over the user's), until "Use the best jump" takes it into
    /// the editor or a file is loaded.
    pub optimization_run: Option<Run>,
    pub run: Option<Run>,
    /// The run before the last edit (drawn faintly).
    pub previous: Option<Run>,
    /// A run pinned for comparison (drawn faintly instead of the previous one).
    pub pinned: Option<Run>,
    /// Why the last simulation failed, if it did.
    pub sim_error: Option<String>,
    pub messages: Vec<Message>,
    pub history: History<Settings>,
    pub anim: Animation,
    pub quit: QuitState,
    /// Editing state of the torque curves.
    pub editor: super::torque_editor::EditorState,
    /// Node edit -> plot data rebuilt, last measured.
    pub last_update: Option<Duration>,
    /// A window image asked for, taken by the eframe wrapper.
    window_export: Option<PathBuf>,
    pending: Vec<Action>,
    gesture_open: bool,
    screenshot_rx: Option<mpsc::Receiver<Result<PathBuf, String>>>,
    /// Live progress from an optimizer running on another thread.
    optimization_rx: Option<mpsc::Receiver<OptimizationProgress>>,
    /// Stop flag of the optimizer started from the panel.
    pub(crate) optimization_stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// The model window is open.
    pub show_model: bool,
    /// The `[activation]` table last switched off in the model window.
    pub(crate) activation_off: Option<crate::activation::ActivationSettings>,
}

impl Default for JumperApp {
    fn default() -> Self {
        Self::new()
    }
}

impl JumperApp {
    /// The default pose, statically initialized and simulated.
    pub fn new() -> Self {
        let settings = Settings::default();
        let mut app = Self::with_settings(settings);
        app.perform(Action::Initialize);
        app.history = History::default();
        app.previous = None;
        app.baseline = app.settings.clone();
        app.messages.clear();
        app.info("Default squat, static torques: drag the red nodes to make it jump.");
        app
    }

    /// The app with these settings, simulated (no Initialize).
    pub fn with_settings(settings: Settings) -> Self {
        let mut app = Self {
            baseline: settings.clone(),
            file_field: DEFAULT_FILE.to_string(),
            current_file: None,
            export_field: "jump-report.png".to_string(),
            best_field: DEFAULT_BEST_FILE.to_string(),
            mode: Mode::Simulation,
            init_from_file: false,
            optimization: OptimizationProgress::default(),
            optimization_run: None,
            run: None,
            previous: None,
            pinned: None,
            sim_error: None,
            messages: Vec::new(),
            history: History::default(),
            anim: Animation {
                time: 0.0,
                playing: false,
                speed: 1.0,
            },
            quit: QuitState::Running,
            editor: Default::default(),
            last_update: None,
            window_export: None,
            pending: Vec::new(),
            gesture_open: false,
            screenshot_rx: None,
            optimization_rx: None,
            optimization_stop: None,
            show_model: false,
            activation_off: None,
            settings,
        };
        app.resimulate();
        app
    }

    /// Starts from a settings file; a file that fails to load leaves the
    /// default settings and says why.
    pub fn from_file(path: &Path) -> Self {
        let mut app = Self::new();
        app.file_field = path.display().to_string();
        app.perform(Action::Load);
        app.history = History::default();
        app.previous = None;
        app
    }

    /// Wall-time budget of an optimization started from the panel (s): the
    /// settings' `[optimize] budget_seconds`, which the panel's field edits
    /// (undoable, saved with the file), inside the field's range.
    pub fn optimization_budget(&self) -> f64 {
        budget_of(&self.settings)
    }

    /// True when the settings differ from the last saved or loaded ones.
    pub fn is_dirty(&self) -> bool {
        self.settings != self.baseline
    }

    /// The window title: file name and unsaved marker.
    pub fn title(&self) -> String {
        let name = self
            .current_file
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "untitled".to_string());
        format!("Jumper: {name}{}", if self.is_dirty() { " *" } else { "" })
    }

    pub fn info(&mut self, text: impl Into<String>) {
        self.push(Level::Info, text.into());
    }

    pub fn error(&mut self, text: impl Into<String>) {
        self.push(Level::Error, text.into());
    }

    fn push(&mut self, level: Level, text: String) {
        self.messages.push(Message { level, text });
        if self.messages.len() > 50 {
            self.messages.remove(0);
        }
    }

    /// The last message, if any.
    pub fn last_message(&self) -> Option<&Message> {
        self.messages.last()
    }

    /// Queues an action for the end of the frame (buttons).
    pub fn queue(&mut self, action: Action) {
        self.pending.push(action);
    }

    /// Whether `run` is a whole simulation, not the part before a failure.
    fn run_is_complete(&self) -> bool {
        self.sim_error.is_none()
    }

    /// Re-simulates the current settings; a failure is kept as a message,
    /// never a panic.
    pub fn resimulate(&mut self) {
        let start = Instant::now();
        match sim_bridge::simulate(&self.settings) {
            Ok(run) => {
                self.sim_error = None;
                let tf = run.duration();
                if self.anim.time > tf {
                    self.anim.time = tf;
                }
                self.run = Some(run);
            }
            Err(sim_bridge::Failed { message, partial }) => {
                // Said when new, not at every frame of a drag (a press of
                // Simulate says it again).
                if self.sim_error.as_deref() != Some(message.as_str()) {
                    self.error(format!("Simulation failed: {message}"));
                }
                // The last complete run is the faint one; the motion up to
                // the failure, if any, is shown (the report says partial).
                if let Some(run) = self.run.take().filter(|_| self.run_is_complete()) {
                    self.previous = Some(run);
                }
                self.sim_error = Some(message);
                if let Some(run) = &partial {
                    self.anim.time = self.anim.time.min(run.duration());
                }
                self.run = partial.map(|run| *run);
            }
        }
        self.last_update = Some(start.elapsed());
    }

    /// Records the state before an edit (undo, the faint previous run).
    /// An edit that leaves the motion as it was (a lock, the budget) keeps
    /// the previous run: the current one would only draw itself twice.
    fn record(&mut self, before: &Settings) {
        self.history.record(before);
        if before.same_motion(&self.settings) {
            return;
        }
        if let Some(run) = self.run.as_ref().filter(|_| self.run_is_complete()) {
            self.previous = Some(run.clone());
        }
    }

    /// Replaces the settings as one undoable edit and re-simulates.
    pub fn apply_edit(&mut self, settings: Settings) {
        if settings == self.settings {
            return;
        }
        let before = std::mem::replace(&mut self.settings, settings);
        self.record(&before);
        self.resimulate();
    }

    /// Runs an action now.
    pub fn perform(&mut self, action: Action) {
        match action {
            Action::Initialize => {
                if self.init_from_file
                    && let Some(path) = self.current_file.clone()
                {
                    match Settings::load(&path) {
                        Ok(s) => {
                            self.apply_edit(s);
                            self.info(format!("Initialized from {}", path.display()));
                        }
                        Err(e) => self.error(format!("Initialize failed (current work kept): {e}")),
                    }
                    return;
                }
                match sim_bridge::initialize(&self.settings) {
                    // Nothing recorded, so say so: the next Undo undoes
                    // the edit before.
                    Ok(s) if s == self.settings => {
                        self.info("Already initialized: the static torques hold the pose still.")
                    }
                    Ok(s) => {
                        self.apply_edit(s);
                        self.info("Initialized: static torques hold the pose still.");
                    }
                    Err(e) => self.error(e),
                }
            }
            Action::Simulate => {
                self.resimulate();
                // A press says how it went, failure or not (an edit's
                // re-simulation says a failure only when it is new).
                if let Some(e) = self.sim_error.clone() {
                    self.error(format!("Simulation failed: {e}"));
                } else if let Some(run) = &self.run {
                    let text = format!(
                        "Simulated {:.2} s in {:.2} ms: jump height {:.3} m.",
                        run.duration(),
                        run.elapsed.as_secs_f64() * 1e3,
                        run.summary.max_jump_height
                    );
                    self.info(text);
                }
            }
            Action::Animate => {
                self.anim.time = 0.0;
                self.anim.playing = self.shown_run().is_some();
            }
            Action::Save => self.save(),
            Action::Load => self.load(),
            Action::Quit => {
                self.quit = if self.is_dirty() {
                    QuitState::Confirming
                } else {
                    QuitState::Quit
                };
            }
            // The settings a run started from stay as they are while it
            // runs (as every editing widget): "Use the best jump" would
            // replace an undone state anyway.
            Action::Undo | Action::Redo if self.optimization.running => {}
            Action::Undo => {
                if let Some(s) = self.history.undo(&self.settings) {
                    self.settings = s;
                    self.resimulate();
                }
            }
            Action::Redo => {
                if let Some(s) = self.history.redo(&self.settings) {
                    self.settings = s;
                    self.resimulate();
                }
            }
            Action::ResetCurve(j) => self.reset_curve(j),
            Action::UseBest => self.use_best(),
            Action::SaveBest => self.save_best(),
            Action::LockCurve(j, locked) => {
                self.apply_edit(self.settings.with_curve_locked(j, locked))
            }
            Action::PinRun => {
                if !self.run_is_complete() {
                    self.error("Pin run: the last simulation failed; pin a complete run.");
                } else if let Some(run) = &self.run {
                    self.pinned = Some(run.clone());
                    self.info("Run pinned: drawn faintly for comparison.");
                }
            }
            Action::UnpinRun => self.pinned = None,
            Action::ExportReport => self.export_report(),
            Action::ExportWindow => self.export_window_requested(),
        }
    }

    /// "Use the best jump": the optimizer's best into the editor, one
    /// undoable edit. Queued, not done while the panel is drawn, so that
    /// the frame's own edit check does not record it a second time (which
    /// made the faint previous run the best's own).
    fn use_best(&mut self) {
        let Some(best) = self.optimization.best.clone() else {
            return;
        };
        self.apply_edit(*best);
        // The panels show the editor's jump again (now the best); the best
        // stays offered, so it can be taken again after an undo.
        self.optimization_run = None;
        self.info("Settings replaced by the optimizer's best jump.");
    }

    /// "Save the best jump": the optimizer's best so far (during a run
    /// too) to the best-file field's path, atomically. Never over the
    /// editor's own file: that would leave the editor's settings unsaved
    /// under a name that no longer holds them.
    fn save_best(&mut self) {
        let Some(best) = self.optimization.best.clone() else {
            self.error("Save the best jump: no best jump yet.");
            return;
        };
        let f = self.best_field.trim();
        if f.is_empty() {
            self.error("Save the best jump: type a file name into its field first.");
            return;
        }
        let path = PathBuf::from(f);
        if self
            .current_file
            .as_deref()
            .is_some_and(|c| same_file(c, &path))
        {
            self.error(format!(
                "Save the best jump: {} holds the editor's settings; pick another name, \
                 or take the best with \"Use the best jump\" and Save.",
                path.display()
            ));
            return;
        }
        // No height in the message: during a run the best saved is the last
        // one sent (every 250 ms), which the progress's height may be ahead of.
        match best.save_like(&path, self.current_file.as_ref()) {
            Ok(()) => self.info(format!(
                "Saved the best jump so far to {}; the editor keeps its settings.",
                path.display()
            )),
            Err(e) => self.error(format!("Save the best jump failed: {e}")),
        }
    }

    /// The best-file field follows the settings file (`x.toml` ->
    /// `x-best.toml`) unless the user typed a name of their own.
    fn follow_best_field(&mut self, settings_file: &Path) {
        let suggested = self
            .current_file
            .as_deref()
            .map_or_else(|| DEFAULT_BEST_FILE.to_string(), best_file_for);
        if self.best_field == suggested {
            self.best_field = best_file_for(settings_file);
        }
    }

    fn reset_curve(&mut self, j: usize) {
        if j >= 4 {
            return;
        }
        match sim_bridge::initialize(&self.settings) {
            Ok(s) => {
                let mut next = self.settings.clone();
                *next.controls.curves_mut()[j] = *s.controls.curves()[j];
                self.apply_edit(next);
            }
            Err(e) => self.error(e),
        }
    }

    fn file_path(&self) -> Option<PathBuf> {
        let f = self.file_field.trim();
        (!f.is_empty()).then(|| PathBuf::from(f))
    }

    /// Saves to the file field's path (atomically).
    pub fn save(&mut self) {
        let Some(path) = self.file_path() else {
            self.error("Save: type a file name into the Settings file field first.");
            return;
        };
        // Saved under a new name, the file keeps the loaded one's layout.
        match self.settings.save_like(&path, self.current_file.as_ref()) {
            Ok(()) => {
                self.baseline = self.settings.clone();
                self.info(format!("Saved {}", path.display()));
                self.follow_best_field(&path);
                self.current_file = Some(path);
            }
            Err(e) => self.error(format!("Save failed: {e}")),
        }
    }

    /// Loads the file field's path; a failure leaves the current work untouched.
    pub fn load(&mut self) {
        let Some(path) = self.file_path() else {
            self.error("Load: type a file name into the Settings file field first.");
            return;
        };
        match Settings::load(&path) {
            Ok(s) => {
                // Load is an undoable edit: unsaved work is one Undo away
                // (when the load changes anything, and Undo is not held
                // by a running optimization).
                let unsaved = self.settings != self.baseline
                    && s != self.settings
                    && !self.optimization.running;
                self.apply_edit(s);
                self.forget_best();
                // Switching activation on again starts from this file's
                // (or the default) table, not one stashed from the last.
                self.activation_off = None;
                self.baseline = self.settings.clone();
                self.info(if unsaved {
                    format!(
                        "Loaded {}; the unsaved edits before it are one Undo (Ctrl+Z) away.",
                        path.display()
                    )
                } else {
                    format!("Loaded {}", path.display())
                });
                self.follow_best_field(&path);
                self.current_file = Some(path);
            }
            Err(e) => self.error(format!("Load failed (current work kept): {e}")),
        }
    }

    /// The whole simulator, into `ui` (about 1280 x 800 points is the design size).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let before = self.settings.clone();
        self.shortcuts(ui);
        self.poll_screenshot();
        self.poll_optimization(ui.ctx());
        self.advance_animation(ui);

        let full = ui.available_rect_before_wrap();
        let gap = 6.0;
        let bar_h = 26.0;
        let bar = Rect::from_min_size(full.min, egui::vec2(full.width(), bar_h));
        ui.scope_builder(UiBuilder::new().max_rect(bar), |ui| self.top_bar(ui));

        let body = Rect::from_min_max(egui::pos2(full.min.x, bar.max.y + gap), full.max);
        let left_w = (body.width() * 0.44)
            .max(360.0)
            .min(body.width() - 300.0)
            .max(200.0);
        let left = Rect::from_min_size(body.min, egui::vec2(left_w, body.height()));
        let right = Rect::from_min_max(egui::pos2(left.max.x + gap, body.min.y), body.max);
        let control_h = 262.0_f32.min(left.height() * 0.45);
        let (control, torque) = split_v(left, control_h, gap);
        let anim_h = (right.height() * 0.44)
            .max(220.0)
            .min(right.height() - 150.0)
            .max(100.0);
        let (animation, plots) = split_v(right, anim_h, gap);

        // Scrolls rather than clips: in a narrower window the buttons wrap
        // onto more rows, and in Optimization mode the text can grow.
        panel(ui, control, "Control panel", |ui| {
            egui::ScrollArea::vertical()
                .id_salt("control-scroll")
                .auto_shrink([false, false])
                .show(ui, |ui| self.control_panel(ui));
        });
        panel(ui, torque, "Muscle torques (N m) vs time (s)", |ui| {
            self.torque_editor(ui)
        });
        panel(ui, animation, "Animation and report", |ui| {
            self.animation_panel(ui)
        });
        panel(ui, plots, "Results", |ui| self.plots_panel(ui));

        self.model_window(ui.ctx());
        if self.quit == QuitState::Confirming {
            self.quit_dialog(ui);
        }

        // Widget edits this frame: one undo step per gesture, then re-simulate.
        if self.settings != before {
            if !self.gesture_open {
                self.record(&before);
                self.gesture_open = true;
            }
            self.resimulate();
        }
        for action in std::mem::take(&mut self.pending) {
            self.perform(action);
        }
        if !ui.input(|i| i.pointer.any_down()) {
            self.gesture_open = false;
        }
    }

    fn shortcuts(&mut self, ui: &mut egui::Ui) {
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let redo_y = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
        let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
        ui.input_mut(|i| {
            // Redo first: it is the more specific combination.
            if i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y) {
                self.pending.push(Action::Redo);
            } else if i.consume_shortcut(&undo) {
                self.pending.push(Action::Undo);
            }
            if i.consume_shortcut(&save) {
                self.pending.push(Action::Save);
            }
        });
    }

    fn advance_animation(&mut self, ui: &egui::Ui) {
        if !self.anim.playing {
            return;
        }
        let Some(tf) = self.shown_run().map(Run::duration) else {
            self.anim.playing = false;
            return;
        };
        let dt = f64::from(ui.input(|i| i.stable_dt)).min(0.1);
        self.anim.time += dt * self.anim.speed;
        if self.anim.time >= tf {
            self.anim.time = tf;
            self.anim.playing = false;
        }
        ui.ctx().request_repaint();
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_centered(|ui| {
            ui.label(RichText::new(self.title()).strong().size(15.0));
            if self.is_dirty() {
                ui.label(RichText::new("* unsaved changes").color(Color32::from_rgb(230, 150, 40)));
            } else if self.current_file.is_some() {
                ui.label(RichText::new("saved").weak());
            }
            ui.separator();
            let idle = !self.optimization.running;
            if ui
                .add_enabled(idle && self.history.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Undo the last edit (Ctrl+Z)")
                .on_disabled_hover_text(if idle {
                    "Nothing to undo"
                } else {
                    NO_EDITS_WHILE_RUNNING
                })
                .clicked()
            {
                self.queue(Action::Undo);
            }
            if ui
                .add_enabled(idle && self.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Redo (Ctrl+Shift+Z)")
                .on_disabled_hover_text(if idle {
                    "Nothing to redo"
                } else {
                    NO_EDITS_WHILE_RUNNING
                })
                .clicked()
            {
                self.queue(Action::Redo);
            }
            ui.separator();
            if self.pinned.is_some() {
                if ui.button("Unpin run").clicked() {
                    self.queue(Action::UnpinRun);
                }
            } else if ui
                .add_enabled(
                    self.run.is_some() && self.run_is_complete(),
                    egui::Button::new("Pin run"),
                )
                .on_hover_text("Keep this run drawn faintly for comparison")
                .clicked()
            {
                self.queue(Action::PinRun);
            }
            ui.separator();
            if let Some(m) = self.messages.last() {
                let color = match m.level {
                    Level::Info => ui.visuals().weak_text_color(),
                    Level::Error => Color32::from_rgb(220, 70, 60),
                };
                ui.add(egui::Label::new(RichText::new(&m.text).color(color)).truncate());
            }
        });
    }

    fn quit_dialog(&mut self, ui: &mut egui::Ui) {
        egui::Modal::new(egui::Id::unique("quit-confirm")).show(ui.ctx(), |ui| {
            ui.set_width(360.0);
            ui.heading("Unsaved changes");
            ui.label("The settings have changed since they were last saved. Quit anyway?");
            ui.add_space(8.0);
            ui.horizontal(|ui| {
                if ui.button("Save and quit").clicked() {
                    self.save();
                    if !self.is_dirty() {
                        self.quit = QuitState::Quit;
                    }
                }
                if ui.button("Quit without saving").clicked() {
                    self.quit = QuitState::Quit;
                }
                if ui.button("Cancel").clicked() {
                    self.quit = QuitState::Running;
                }
            });
        });
    }

    fn poll_screenshot(&mut self) {
        let Some(rx) = &self.screenshot_rx else {
            return;
        };
        match rx.try_recv() {
            Ok(Ok(path)) => {
                self.screenshot_rx = None;
                self.info(format!("Window image written to {}", path.display()));
            }
            Ok(Err(e)) => {
                self.screenshot_rx = None;
                self.error(format!("Window export failed: {e}"));
            }
            Err(mpsc::TryRecvError::Empty) => {}
            Err(mpsc::TryRecvError::Disconnected) => self.screenshot_rx = None,
        }
    }

    /// Connects an optimizer running on another thread: each progress report
    /// it sends is shown in the Optimization panel as it arrives (the window
    /// repaints while one is running).
    pub fn attach_optimizer(&mut self, progress: mpsc::Receiver<OptimizationProgress>) {
        self.optimization_rx = Some(progress);
    }

    fn poll_optimization(&mut self, ctx: &egui::Context) {
        let Some(rx) = &self.optimization_rx else {
            return;
        };
        let mut disconnected = false;
        let mut new_best = false;
        loop {
            match rx.try_recv() {
                Ok(mut p) => {
                    if p.best.is_some() {
                        new_best = true;
                    } else {
                        p.best = self.optimization.best.take();
                    }
                    self.optimization = p;
                }
                Err(mpsc::TryRecvError::Empty) => break,
                Err(mpsc::TryRecvError::Disconnected) => {
                    disconnected = true;
                    break;
                }
            }
        }
        if new_best {
            self.show_best();
        }
        if disconnected {
            self.optimization_rx = None;
            self.optimization_stop = None;
            self.optimization.running = false;
        } else if self.optimization.running {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    /// Drops the optimization's best, for a new file is a new problem: a
    /// running optimizer is stopped and no longer heard from, so that its
    /// last report does not bring back a best of the old problem.
    fn forget_best(&mut self) {
        if let Some(stop) = self.optimization_stop.take() {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        if self.optimization_rx.take().is_some() && self.optimization.running {
            self.optimization.running = false;
            self.optimization.message = "stopped: another file was loaded".into();
        }
        self.optimization_run = None;
        self.optimization.best = None;
    }

    /// Simulates the optimizer's latest best for the Optimization view.
    fn show_best(&mut self) {
        let Some(best) = self.optimization.best.as_deref() else {
            return;
        };
        if self
            .optimization_run
            .as_ref()
            .is_some_and(|r| r.settings == *best)
        {
            return;
        }
        match sim_bridge::simulate(best) {
            Ok(run) => {
                self.anim.time = self.anim.time.min(run.duration());
                self.optimization_run = Some(run);
            }
            // The optimizer simulated it already; a failure here is only
            // the window's own limits (duration, steps): say so, keep going.
            Err(e) => self.error(format!(
                "The optimizer's best could not be shown: {}",
                e.message
            )),
        }
    }

    /// The run the animation, the report and the plots show: the
    /// optimizer's best in Optimization mode once there is one, otherwise
    /// the editor's.
    pub fn shown_run(&self) -> Option<&Run> {
        shown(self.mode, &self.optimization_run, &self.run)
    }

    /// Whether the panels show the optimizer's best rather than the editor's run.
    pub fn showing_best(&self) -> bool {
        self.mode == Mode::Optimization && self.optimization_run.is_some()
    }

    pub(crate) fn set_screenshot_rx(&mut self, rx: mpsc::Receiver<Result<PathBuf, String>>) {
        self.screenshot_rx = Some(rx);
    }

    /// The requested window export, taken by the eframe wrapper (it has the
    /// viewport); `None` when none is pending.
    pub(crate) fn take_window_export(&mut self) -> Option<PathBuf> {
        self.window_export.take()
    }

    fn export_window_requested(&mut self) {
        let path = super::export::window_image_path(&self.export_field);
        self.window_export = Some(path);
    }
}

/// [`JumperApp::shown_run`] from the fields, so a caller can still change
/// the other fields (the animation time) while it holds the run.
pub(crate) fn shown<'a>(
    mode: Mode,
    best: &'a Option<Run>,
    run: &'a Option<Run>,
) -> Option<&'a Run> {
    match (mode, best) {
        (Mode::Optimization, Some(best)) => Some(best),
        _ => run.as_ref(),
    }
}

/// Splits `r` into a top part of height `h` and the rest, `gap` apart.
fn split_v(r: Rect, h: f32, gap: f32) -> (Rect, Rect) {
    let top = Rect::from_min_size(r.min, egui::vec2(r.width(), h));
    let bottom = Rect::from_min_max(egui::pos2(r.min.x, top.max.y + gap), r.max);
    (top, bottom)
}

/// The Optimization panel's budget for these settings: their `[optimize]`
/// `budget_seconds` (30 s without the table), inside the field's range.
fn budget_of(settings: &Settings) -> f64 {
    let seconds = settings
        .optimize
        .as_ref()
        .map_or(OptimizeSettings::default().budget_seconds, |o| {
            o.budget_seconds
        });
    if seconds.is_finite() {
        seconds.clamp(*BUDGET_RANGE.start(), *BUDGET_RANGE.end())
    } else {
        *BUDGET_RANGE.end()
    }
}

/// The best-file field's name for a settings file: `task9.toml` ->
/// `task9-best.toml`, in the same folder.
pub fn best_file_for(settings_file: &Path) -> String {
    let stem = settings_file
        .file_stem()
        .map_or_else(|| "jumper-settings".into(), |s| s.to_string_lossy());
    settings_file
        .with_file_name(format!("{stem}-best.toml"))
        .display()
        .to_string()
}

/// True when `a` and `b` name the same file (the same path, or one that
/// resolves to it).
fn same_file(a: &Path, b: &Path) -> bool {
    a == b
        || matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

/// Why Undo and Redo are off during a run.
const NO_EDITS_WHILE_RUNNING: &str =
    "The optimizer is running: it works on the settings it started from";

/// The budget field's range, s.
pub(crate) const BUDGET_RANGE: std::ops::RangeInclusive<f64> = 1.0..=3600.0;

/// A framed panel with a title over `rect`.
fn panel(ui: &mut egui::Ui, rect: Rect, title: &str, add: impl FnOnce(&mut egui::Ui)) {
    let visuals = ui.visuals().clone();
    ui.painter().rect(
        rect,
        6.0,
        visuals.extreme_bg_color.gamma_multiply(0.6),
        visuals.widgets.noninteractive.bg_stroke,
        egui::StrokeKind::Inside,
    );
    let inner = rect.shrink(8.0);
    ui.scope_builder(UiBuilder::new().max_rect(inner).id_salt(title), |ui| {
        ui.set_clip_rect(rect);
        ui.label(
            RichText::new(title)
                .strong()
                .color(visuals.strong_text_color()),
        );
        add(ui);
    });
}
