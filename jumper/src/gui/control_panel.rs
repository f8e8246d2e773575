//! The control panel: mode, passive torques, initial pose, the lab's buttons,
//! the settings file and the exports.

use eframe::egui::{self, Color32, DragValue, RichText};

use super::app::{Action, JumperApp, Mode};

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
        if let Some(run) = &self.run
            && run.settings.pose != self.settings.pose
        {
            ui.label(RichText::new("Pose changed: press Initialize for static torques").weak());
        }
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
                if ui
                    .add(egui::Button::new(text).min_size(egui::vec2(70.0, 24.0)))
                    .on_hover_text(hint)
                    .clicked()
                {
                    self.queue(action);
                }
            }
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
        ui.horizontal(|ui| {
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
        ui.add_space(6.0);
        ui.label(
            RichText::new("Optimization is not available yet.")
                .strong()
                .color(Color32::from_rgb(230, 150, 40)),
        );
        ui.label(
            "It will search the torque nodes for the highest jump with F_N >= 0 and zero \
             final forces. Until then, use Simulation mode and edit the torques by hand.",
        );
        ui.add_space(6.0);
        let p = &self.optimization;
        egui::Grid::new("optimization-progress")
            .num_columns(2)
            .show(ui, |ui| {
                ui.label("Status");
                ui.label(if p.running { "running" } else { "idle" });
                ui.end_row();
                ui.label("Iteration");
                ui.label(p.iteration.to_string());
                ui.end_row();
                ui.label("Best jump height");
                ui.label(
                    p.best_height
                        .map(|h| format!("{h:.3} m"))
                        .unwrap_or_else(|| "-".into()),
                );
                ui.end_row();
            });
        if !p.message.is_empty() {
            ui.label(&p.message);
        }
        ui.add_enabled(false, egui::Button::new("Start optimization"))
            .on_disabled_hover_text("Not available yet");
    }
}
