//! The model window: the settings' `[model]` table, one row per parameter of
//! the model file (segment masses, lengths, mass-centre distances, inertias,
//! gravity), each with its unit and the model file's value, and the
//! `[activation]` table. No rebuild: every simulation builds its model from
//! the settings' numbers
//! ([`Settings::model`](crate::settings::Settings::model)).

use std::collections::BTreeMap;

use eframe::egui::{self, DragValue, RichText};

use super::app::JumperApp;
use crate::eom::{self, ParamInfo};
use crate::settings::{
    MAX_ANGLE_RAD, MAX_LENGTH_RATIO, is_angle, must_be_positive, must_not_be_negative,
};

/// Smallest value of a mass, an inertia or `g` (the settings check asks for
/// them to be positive; zero makes the mass matrix singular).
const MIN_POSITIVE: f64 = 1e-6;

/// Shortest activation time constant offered, ms (1 us: instant for the
/// lab's purposes; the settings check asks only for a positive one).
const MIN_TAU_MS: f64 = 1e-3;

impl JumperApp {
    /// The window, when open ("Model" in the control panel).
    pub(crate) fn model_window(&mut self, ctx: &egui::Context) {
        let mut open = self.show_model;
        // Room for the title bar and the margins.
        let max_height = (ctx.content_rect().height() - 80.0).max(120.0);
        egui::Window::new("Model parameters")
            .open(&mut open)
            .resizable(false)
            .default_pos(egui::pos2(120.0, 120.0))
            .show(ctx, |ui| {
                // Scrolled when taller than the screen (a small window with
                // activation on and a model override).
                egui::ScrollArea::vertical()
                    .max_height(max_height)
                    // As tall as the content up to that, not egui's 64 px.
                    .min_scrolled_height(max_height)
                    .show(ui, |ui| self.model_grid(ui));
            });
        self.show_model = open;
    }

    fn model_grid(&mut self, ui: &mut egui::Ui) {
        ui.label(
            RichText::new(
                "Changes to jumper/models/jumper.model, kept in the settings file's \
                 [model] table. Press Initialize for the static torques of the new body.",
            )
            .weak(),
        );
        let editable = !self.optimization.running;
        egui::Grid::new("model-parameters")
            .num_columns(4)
            .striped(true)
            .spacing([10.0, 3.0])
            .show(ui, |ui| {
                for info in &eom::PARAMETERS {
                    let changed = self.settings.model.get(info.name).copied();
                    let mut value = changed.unwrap_or(info.default);
                    let label = ui.label(info.name).on_hover_text(info.description);
                    let edited = ui
                        .add_enabled(editable, drag_value(info, &mut value))
                        .labelled_by(label.id)
                        .on_hover_text(format!(
                            "{}; model file: {} {}",
                            info.description, info.default, info.unit
                        ))
                        .changed();
                    ui.label(RichText::new(info.unit).weak());
                    if changed.is_some()
                        && ui
                            .add_enabled(editable, egui::Button::new("Reset"))
                            .on_hover_text(format!("Back to the model file's {}", info.default))
                            .clicked()
                    {
                        self.settings.model.remove(info.name);
                    } else if edited {
                        set_parameter(&mut self.settings.model, info, value);
                    }
                    ui.end_row();
                }
            });
        if !self.settings.model.is_empty()
            && ui
                .add_enabled(editable, egui::Button::new("All from the model file"))
                .on_hover_text("Remove every change: the [model] table empties")
                .clicked()
        {
            self.settings.model.clear();
        }
        ui.separator();
        self.activation_controls(ui, editable);
    }

    /// The `[activation]` table: on or off, its time constants and
    /// whether the generators follow the envelopes.
    fn activation_controls(&mut self, ui: &mut egui::Ui, editable: bool) {
        let mut on = self.settings.activation.is_some();
        if ui
            .add_enabled(
                editable,
                egui::Checkbox::new(&mut on, "Activation dynamics (seed Eq. 3)"),
            )
            .on_hover_text(format!(
                "The curves become excitations of an extensor and a flexor at each joint, \
                 whose torques follow with Eq. 3's lag ([activation]): {}",
                self.settings
                    .activation
                    .or(self.activation_off)
                    .unwrap_or_default()
                    .describe()
            ))
            .changed()
        {
            // Off keeps the table aside, so on again restores it.
            if on {
                self.settings.activation = Some(self.activation_off.take().unwrap_or_default());
            } else {
                self.activation_off = self.settings.activation.take();
            }
        }
        let Some(a) = &mut self.settings.activation else {
            return;
        };
        ui.horizontal(|ui| {
            for (name, tau) in [
                ("Rise (ms)", &mut a.tau_rise),
                ("Fall (ms)", &mut a.tau_fall),
            ] {
                let label = ui.label(name);
                let mut ms = *tau * 1e3;
                if ui
                    .add_enabled(
                        editable,
                        DragValue::new(&mut ms)
                            .custom_parser(super::finite_number)
                            .range(MIN_TAU_MS..=1000.0)
                            .clamp_existing_to_range(false)
                            .speed(0.2)
                            .max_decimals(3),
                    )
                    .labelled_by(label.id)
                    .changed()
                {
                    *tau = ms / 1e3;
                }
            }
        });
        ui.add_enabled(
            editable,
            egui::Checkbox::new(&mut a.force_velocity, "Torque-velocity"),
        )
        .on_hover_text(
            "Each generator's maximum follows its joint's torque-velocity envelope \
             ([optimize] envelope): less while it shortens, more when stretched. Off: \
             the peak at every speed.",
        );
    }
}

/// A drag field scaled to the parameter: a step of about 0.2 % of its
/// model-file value, masses, inertias and `g` kept positive, segment
/// lengths between zero and ten times the model file's, and angles within
/// a full turn.
fn drag_value<'a>(info: &ParamInfo, value: &'a mut f64) -> DragValue<'a> {
    let speed = info.default.abs().max(0.01) * 2e-3;
    // An out-of-range value from a file stays as it is until edited.
    let field = DragValue::new(value)
        .custom_parser(super::finite_number)
        .speed(speed)
        .max_decimals(5)
        .clamp_existing_to_range(false);
    if must_be_positive(info) {
        field.range(MIN_POSITIVE..=f64::INFINITY)
    } else if must_not_be_negative(info) {
        field.range(0.0..=MAX_LENGTH_RATIO * info.default)
    } else if is_angle(info) {
        field.range(-MAX_ANGLE_RAD..=MAX_ANGLE_RAD)
    } else {
        field
    }
}

/// Stores an override, or removes it when it is the model file's value, so
/// that the table lists only real changes.
fn set_parameter(model: &mut BTreeMap<String, f64>, info: &ParamInfo, value: f64) {
    if value == info.default {
        model.remove(info.name);
    } else {
        model.insert(info.name.to_string(), value);
    }
}
