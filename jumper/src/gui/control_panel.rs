//! The control panel: mode, passive torques, initial pose, the lab's buttons,
//! the settings file and the exports.

use eframe::egui::{self, Color32, DragValue, RichText};

use super::app::{Action, JumperApp, Mode};

/// Shown when the constant curves no longer hold the pose still.
pub const STALE_HOLD_HINT: &str = "no longer held still: press Initialize";

/// Allowed initial angles (deg): generous, the model decides what is sensible.
const ANGLE_RANGE: std::ops::RangeInclusive<f64> = -90.0..=180.0;

impl JumperApp {
    pub(crate) fn control_panel(&mut self, ui: &mut egui::Ui) {
        ui.spacing_mut().item_spacing.y = 5.0;
        ui.horizontal(|ui| {
            ui.label("Mode:");
            ui.radio_value(&mut self.mode, Mode::Simulation, "Simulation");
            ui.radio_value(&mut self.mode, Mode::Optimization, "Optimization");
        });
        if self.mode == Mode::Optimization {
            self.optimization_panel(ui);
            return;
        }
        // The settings a run started from stay as they are while it runs
        // (as the torque editor and the model window).
        let running = self.optimization.running;
        ui.add_enabled_ui(!running, |ui| {
            ui.horizontal(|ui| {
                ui.label("Passive torques:");
                ui.checkbox(&mut self.settings.passive.ground, "Ground")
                    .on_hover_text(
                        "Ground contact torque at the toe: stops the heel going into the floor",
                    );
                ui.checkbox(&mut self.settings.passive.ligament, "Ligament")
                    .on_hover_text("Ligament torques at ankle, knee and hip: stop hyperextension");
            });
            ui.horizontal(|ui| {
                ui.label("Initial angles (deg):");
                ui.label(RichText::new("toe 0").weak())
                    .on_hover_text("The toe angle always starts at 0: foot flat on the ground");
                // On this row, not a row of its own: the panel has no room.
                // The run is re-simulated at every edit, so its flag is
                // these settings'.
                if self.run.as_ref().is_some_and(|r| r.stale_hold) {
                    ui.label(
                        RichText::new(STALE_HOLD_HINT).color(Color32::from_rgb(230, 150, 40)),
                    )
                    .on_hover_text(
                        "Every curve is constant, but not at the static torques of this pose, \
                         these passive torques and this body: the jumper does not start at rest",
                    );
                }
            });
            ui.horizontal(|ui| {
                let pose = &mut self.settings.pose;
                for (name, value) in [
                    ("Ankle angle", &mut pose.ankle),
                    ("Knee angle", &mut pose.knee),
                    ("Hip angle", &mut pose.hip),
                ] {
                    let label = ui.label(name);
                    ui.add(
                        DragValue::new(value)
                            .custom_parser(super::finite_number)
                            .range(ANGLE_RANGE)
                            .speed(0.25)
                            .max_decimals(2)
                            .suffix("°"),
                    )
                    .labelled_by(label.id)
                    .on_hover_text(format!(
                        "{name} in degrees, positive in flexion; press Initialize for static torques"
                    ));
                }
            });
        });
        ui.horizontal_wrapped(|ui| {
            let buttons = [
                (
                    "Initialize",
                    Action::Initialize,
                    "Set every node to the static torques of this pose",
                ),
                (
                    "Simulate",
                    Action::Simulate,
                    "Run the 0.5 s forward simulation",
                ),
                ("Animate", Action::Animate, "Play the motion from the start"),
                (
                    "Save",
                    Action::Save,
                    "Save the settings to the file below (atomic)",
                ),
                ("Load", Action::Load, "Load settings from the file below"),
                (
                    "Quit",
                    Action::Quit,
                    "Close the simulator (asks when there are unsaved changes)",
                ),
            ];
            for (text, action, hint) in buttons {
                let enabled = !(running && action == Action::Initialize);
                if ui
                    .add_enabled(
                        enabled,
                        egui::Button::new(text).min_size(egui::vec2(70.0, 24.0)),
                    )
                    .on_hover_text(hint)
                    .clicked()
                {
                    self.queue(action);
                }
            }
            ui.toggle_value(&mut self.show_model, "Model")
                .on_hover_text(
                    "Segment masses, lengths, inertias and gravity ([model]); activation \
                     dynamics ([activation])",
                );
        });
        ui.horizontal(|ui| {
            ui.label("Initialize from:");
            ui.radio_value(&mut self.init_from_file, false, "static torques");
            let has_file = self.current_file.is_some();
            if !has_file {
                self.init_from_file = false;
            }
            ui.add_enabled_ui(has_file, |ui| {
                ui.radio_value(&mut self.init_from_file, true, "the loaded file")
                    .on_disabled_hover_text("Save or load a settings file first");
            });
        });
        ui.horizontal(|ui| {
            let label = ui.label("Settings file");
            ui.add(
                egui::TextEdit::singleline(&mut self.file_field)
                    .desired_width(ui.available_width() - 4.0),
            )
            .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            let file = self
                .current_file
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "(not saved yet)".to_string());
            ui.label(RichText::new(format!("Current: {file}")).weak());
            if self.is_dirty() {
                ui.label(RichText::new("* unsaved").color(Color32::from_rgb(230, 150, 40)));
            }
        });
        self.export_row(ui);
    }

    /// The report image's file and the export buttons (in Optimization mode
    /// the report is the best jump's while the panels show it).
    fn export_row(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let label = ui.label("Report image");
            ui.add(egui::TextEdit::singleline(&mut self.export_field).desired_width(150.0))
                .labelled_by(label.id);
            if ui
                .button("Export report PNG")
                .on_hover_text(
                    "Write the report image: jump height, final forces, passive selections, plots",
                )
                .clicked()
            {
                self.queue(Action::ExportReport);
            }
            if ui
                .button("Export window PNG")
                .on_hover_text("Write a screenshot of this window next to the report image")
                .clicked()
            {
                self.queue(Action::ExportWindow);
            }
        });
    }

    fn optimization_panel(&mut self, ui: &mut egui::Ui) {
        let curves = self
            .settings
            .optimize
            .clone()
            .unwrap_or_default()
            .describe_free_curves();
        ui.label(format!(
            "Searches the nodes of {curves} for the highest jump with F_N >= 0, no \
             hyperextension, torques inside their envelopes and forces near zero at the end."
        ));
        if self.settings.activation.is_some() {
            ui.label(
                RichText::new(
                    "Activation dynamics are on: the SQP's guesses become excitations (Eq. 3 \
                     inverted) and every simulation has the activation; no multiple shooting \
                     (unless [optimize] asks for CMA-ES or a free duration).",
                )
                .weak(),
            );
        }
        let running = self.optimization.running;
        ui.horizontal(|ui| {
            let label = ui.label("Budget (s)");
            // A settings edit, as the locks are: undoable and saved with
            // the file. Written back only when dragged or typed, so a
            // file's budget outside the field's range is not changed by
            // being shown.
            let shown = self.optimization_budget();
            let mut budget = shown;
            ui.add_enabled(
                !running,
                DragValue::new(&mut budget)
                    .custom_parser(super::finite_number)
                    .range(super::app::BUDGET_RANGE)
                    .speed(1.0)
                    .max_decimals(0),
            )
            .labelled_by(label.id)
            .on_hover_text("Wall-time budget of the search ([optimize] budget_seconds)");
            if budget != shown {
                self.settings = self.settings.with_budget_seconds(budget);
            }
            if running {
                if ui.button("Stop optimization").clicked()
                    && let Some(stop) = &self.optimization_stop
                {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            } else if ui.button("Start optimization").clicked() {
                self.start_optimization();
            }
            // In this row, not below the progress: with activation on, the
            // text above pushed a button at the bottom out of the panel.
            if self.optimization.best.is_some()
                && !running
                && ui
                    .button("Use the best jump")
                    .on_hover_text("Replace the settings with the optimizer's best (undoable)")
                    .clicked()
            {
                self.queue(Action::UseBest);
            }
        });
        let p = &self.optimization;
        if running || p.iteration > 0 {
            ui.add(
                egui::ProgressBar::new(p.budget_fraction.clamp(0.0, 1.0) as f32)
                    .show_percentage()
                    .desired_width(ui.available_width() - 8.0),
            );
        }
        egui::Grid::new("optimization-progress")
            .num_columns(4)
            .spacing([12.0, 3.0])
            .show(ui, |ui| {
                ui.label("Status");
                ui.label(if running { "running" } else { "idle" });
                ui.label("Generation");
                ui.label(p.iteration.to_string());
                ui.end_row();
                ui.label("Best jump height");
                ui.label(
                    p.best_height
                        .map(|h| format!("{h:.3} m"))
                        .unwrap_or_else(|| "-".into()),
                );
                ui.label("Evaluations");
                ui.label(p.evaluations.to_string());
                ui.end_row();
            });
        if !p.message.is_empty() {
            let feasible = if p.best_height.is_some() && !p.feasible {
                " (best not yet feasible)"
            } else {
                ""
            };
            ui.label(RichText::new(format!("{}{feasible}", p.message)).weak());
        }
        ui.horizontal(|ui| {
            let label = ui.label("Best jump file");
            ui.add(egui::TextEdit::singleline(&mut self.best_field).desired_width(190.0))
                .labelled_by(label.id);
            if ui
                .add_enabled(
                    self.optimization.best.is_some(),
                    egui::Button::new("Save the best jump"),
                )
                .on_hover_text(
                    "Write the best jump so far to this file (atomic); the editor keeps its \
                     settings",
                )
                .on_disabled_hover_text("No best jump yet: start an optimization")
                .clicked()
            {
                self.queue(Action::SaveBest);
            }
        });
        if self.showing_best() {
            ui.label(
                RichText::new(
                    "The animation, report and plots show the best jump so far; \
                     the editor draws its curves dashed over yours.",
                )
                .weak(),
            );
        }
        self.export_row(ui);
    }

    fn start_optimization(&mut self) {
        match super::optimize_bridge::start(&self.settings, self.optimization_budget()) {
            Ok(run) => {
                self.optimization = Default::default();
                self.optimization_run = None;
                self.optimization.running = true;
                self.optimization_stop = Some(run.stop);
                self.attach_optimizer(run.progress);
                self.info("Optimization started.");
            }
            Err(e) => self.error(format!("Optimization could not start: {e}")),
        }
    }
}
