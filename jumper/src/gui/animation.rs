//! The animation panel: the stick figure over the ground line, playback
//! (real speed or slowed) and scrubbing, and beside it the report.

use eframe::egui::{self, Align2, Color32, FontId, Pos2, Rect, RichText, Sense, Stroke};

use super::app::{Action, JumperApp, shown};
use super::sim_bridge::Run;

/// Playback speeds offered.
pub const SPEEDS: [(f64, &str); 4] = [
    (1.0, "1× (real time)"),
    (0.5, "0.5×"),
    (0.25, "0.25×"),
    (0.1, "0.1×"),
];

/// Head radius for drawing (m).
const HEAD_RADIUS: f64 = 0.09;

/// Indices into the points array (eom::POINTS order).
const TOE: usize = 0;
const ANKLE: usize = 1;
const KNEE: usize = 2;
const HIP: usize = 3;
const HEEL: usize = 4;
const HEAD: usize = 5;

/// Maps the world (m, y up) into a screen rect with equal scales.
struct View {
    rect: Rect,
    scale: f32,
    origin: Pos2,
}

impl View {
    fn new(rect: Rect, x: (f64, f64), y: (f64, f64)) -> Self {
        let sx = rect.width() / (x.1 - x.0) as f32;
        let sy = rect.height() / (y.1 - y.0) as f32;
        let scale = sx.min(sy);
        let cx = 0.5 * (x.0 + x.1) as f32;
        // Ground near the bottom, centred horizontally.
        let origin = Pos2::new(
            rect.center().x - cx * scale,
            rect.max.y + y.0 as f32 * scale,
        );
        Self {
            rect,
            scale,
            origin,
        }
    }

    fn pos(&self, p: [f64; 2]) -> Pos2 {
        Pos2::new(
            self.origin.x + p[0] as f32 * self.scale,
            self.origin.y - p[1] as f32 * self.scale,
        )
    }
}

impl JumperApp {
    pub(crate) fn animation_panel(&mut self, ui: &mut egui::Ui) {
        let avail = ui.available_size();
        let fig_w = (avail.x * 0.47).max(160.0);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(fig_w);
                let fig_h = (avail.y - 56.0).max(80.0);
                self.figure(ui, egui::vec2(fig_w, fig_h));
                self.playback(ui);
            });
            ui.separator();
            ui.vertical(|ui| {
                egui::ScrollArea::vertical()
                    .id_salt("report-scroll")
                    .auto_shrink([false, false])
                    .show(ui, |ui| self.report(ui));
            });
        });
    }

    fn figure(&mut self, ui: &mut egui::Ui, size: egui::Vec2) {
        let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
        let rect = response.rect;
        let visuals = ui.visuals();
        painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
        let Some(run) = shown(self.mode, &self.optimization_run, &self.run) else {
            painter.text(
                rect.center(),
                Align2::CENTER_CENTER,
                "no simulation",
                FontId::proportional(14.0),
                visuals.weak_text_color(),
            );
            return;
        };
        let view = View::new(rect.shrink(6.0), (-0.75, 0.75), (-0.08, 2.0));
        // Ground line, toe at the origin.
        let g = view.pos([0.0, 0.0]).y;
        painter.line_segment(
            [
                Pos2::new(rect.min.x + 4.0, g),
                Pos2::new(rect.max.x - 4.0, g),
            ],
            Stroke::new(2.0, Color32::from_rgb(140, 120, 90)),
        );
        for k in 0..14 {
            let x = rect.min.x + 10.0 + k as f32 * (rect.width() - 20.0) / 13.0;
            painter.line_segment(
                [Pos2::new(x, g), Pos2::new(x - 7.0, g + 7.0)],
                Stroke::new(1.0, Color32::from_rgb(110, 95, 75)),
            );
        }
        // Standing mass-centre height, for scale.
        let i = run.index_at(self.anim.time);
        // Beside the optimizer's best, the editor's own jump (as the plots).
        let reference = if self.showing_best() {
            self.run.as_ref()
        } else {
            self.pinned.as_ref().or(self.previous.as_ref())
        };
        if let Some(reference) = reference {
            let k = reference.index_at(self.anim.time);
            draw_figure(
                &painter,
                &view,
                reference,
                k,
                Color32::from_gray(120).gamma_multiply(0.45),
                false,
            );
        }
        draw_figure(
            &painter,
            &view,
            run,
            i,
            Color32::from_rgb(225, 225, 230),
            true,
        );
        painter.text(
            rect.left_top() + egui::vec2(6.0, 4.0),
            Align2::LEFT_TOP,
            format!("t = {:.3} s", run.t.get(i).copied().unwrap_or(0.0)),
            FontId::monospace(12.0),
            visuals.text_color(),
        );
        // Scrub by dragging across the figure.
        if (response.dragged() || response.clicked())
            && let Some(p) = response.interact_pointer_pos()
        {
            let f = ((p.x - rect.min.x) / rect.width()).clamp(0.0, 1.0);
            self.anim.time = f64::from(f) * run.duration();
            self.anim.playing = false;
        }
    }

    fn playback(&mut self, ui: &mut egui::Ui) {
        let tf = self.shown_run().map(|r| r.duration()).unwrap_or(0.0);
        ui.horizontal(|ui| {
            let text = if self.anim.playing { "Pause" } else { "Play" };
            if ui
                .add_enabled(self.shown_run().is_some(), egui::Button::new(text))
                .clicked()
            {
                if self.anim.playing {
                    self.anim.playing = false;
                } else if self.anim.time >= tf {
                    self.queue(Action::Animate);
                } else {
                    self.anim.playing = true;
                }
            }
            let current = SPEEDS
                .iter()
                .find(|(s, _)| *s == self.anim.speed)
                .map(|(_, n)| *n)
                .unwrap_or("custom");
            egui::ComboBox::from_label("Speed")
                .selected_text(current)
                .width(110.0)
                .show_ui(ui, |ui| {
                    for (s, name) in SPEEDS {
                        ui.selectable_value(&mut self.anim.speed, s, name);
                    }
                });
        });
        ui.horizontal(|ui| {
            ui.spacing_mut().slider_width = (ui.available_width() - 80.0).max(60.0);
            let r = ui.add(
                egui::Slider::new(&mut self.anim.time, 0.0..=tf.max(1e-9))
                    .text("Time (s)")
                    .fixed_decimals(3),
            );
            if r.dragged() || r.clicked() {
                self.anim.playing = false;
            }
        });
    }

    fn report(&mut self, ui: &mut egui::Ui) {
        let partial = self.sim_error.is_some() && !self.showing_best();
        let title = match (self.showing_best(), partial, &self.run) {
            (true, _, _) => "Report: the optimizer's best jump so far (final time)".to_string(),
            (false, true, Some(run)) => format!(
                "Report: PARTIAL RUN, the motion up to the failure at t = {:.3} s",
                run.duration()
            ),
            _ => "Report (final time)".to_string(),
        };
        ui.label(RichText::new(title).strong());
        let Some(run) = shown(self.mode, &self.optimization_run, &self.run) else {
            ui.label(RichText::new("No result.").weak());
            if let Some(e) = &self.sim_error {
                error_box(ui, e);
            }
            return;
        };
        let s = &run.summary;
        let big = |v: String| RichText::new(v).monospace().size(15.0).strong();
        egui::Grid::new("report-grid")
            .num_columns(2)
            .spacing([10.0, 4.0])
            .show(ui, |ui| {
                ui.label("Maximum jump height");
                ui.label(big(format!("{:.4} m", s.max_jump_height)));
                ui.end_row();
                ui.label("Final normal force")
                    .on_hover_text(format!("Body weight m g = {:.1} N", s.body_weight));
                ui.label(big(format!("{:.2} N", s.final_normal_force)));
                ui.end_row();
                ui.label("Final tangential force");
                ui.label(big(format!("{:.2} N", s.final_tangential_force)));
                ui.end_row();
                let start = run
                    .plots
                    .height
                    .first()
                    .map(|p| p.y)
                    .unwrap_or(s.standing_height);
                ui.label("Start height vs standing").on_hover_text(
                    "H(0) - H_standing: a still squat scores this as its jump height",
                );
                ui.label(RichText::new(format!("{:.4} m", start - s.standing_height)).monospace());
                ui.end_row();
                ui.label("Minimum normal force");
                ui.label(
                    RichText::new(format!(
                        "{:.0} N, t {:.3}",
                        s.min_normal_force, s.min_normal_force_time
                    ))
                    .monospace(),
                );
                ui.end_row();
                ui.label("F_N reaches zero");
                ui.label(
                    RichText::new(
                        s.normal_force_zero_time
                            .map(|t| format!("t = {t:.3} s"))
                            .unwrap_or_else(|| "no".into()),
                    )
                    .monospace(),
                );
                ui.end_row();
                ui.label("Heel rises");
                ui.label(
                    RichText::new(if s.heel_rises() {
                        format!(
                            "to {:.3} m at t = {:.3} s",
                            s.max_heel_height, s.max_heel_height_time
                        )
                    } else {
                        "no".into()
                    })
                    .monospace(),
                );
                ui.end_row();
                let verdict =
                    crate::summary::Verdict::of(s, &run.excursions, &run.beyond_peak, partial);
                ui.label("Verdict").on_hover_text(
                    "Whether a body could make this motion and take off at the end \
                     (the warnings say which check fails)",
                );
                ui.label(verdict.describe());
                ui.end_row();
                ui.label("Passive torques");
                ui.label(passive_text(&run.settings.passive));
                ui.end_row();
                let model = &run.settings.model;
                if !model.is_empty() {
                    // Name = value here (the column is narrow); units and
                    // the model file's defaults on hover.
                    let lines: Vec<String> =
                        model.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    ui.label("Model").on_hover_text(format!(
                        "The settings file's [model] overrides of jumper/models/jumper.model:\n{}",
                        run.settings.model_changes().join("\n")
                    ));
                    ui.label(RichText::new(lines.join("\n")).monospace());
                    ui.end_row();
                }
                if let Some(a) = &run.settings.activation {
                    ui.label("Activation").on_hover_text(format!(
                        "The settings file's [activation] table: the curves are excitations \
                         (seed Eq. 3); {}",
                        a.describe()
                    ));
                    ui.label(format!(
                        "rise {} ms, fall {} ms{}",
                        crate::activation::milliseconds(a.tau_rise),
                        crate::activation::milliseconds(a.tau_fall),
                        if a.force_velocity {
                            ", torque-velocity"
                        } else {
                            ""
                        }
                    ));
                    ui.end_row();
                }
            });
        ui.add_space(4.0);
        if let Some(e) = self.sim_error.as_ref().filter(|_| !self.showing_best()) {
            error_box(ui, e);
        } else {
            let warnings = super::sim_bridge::warnings(run);
            if warnings.is_empty() {
                ui.label(RichText::new("OK, a realistic jump: F_N >= 0, no hyperextension, torques inside their envelopes, forces near zero at the end.").color(Color32::from_rgb(110, 190, 110)));
            }
            for w in warnings {
                ui.label(
                    RichText::new(format!("Warning: {w}"))
                        .size(11.5)
                        .color(Color32::from_rgb(235, 170, 60)),
                );
            }
        }
        ui.label(
            RichText::new(format!(
                "simulated in {:.2} ms; node edit to plots {:.2} ms",
                run.elapsed.as_secs_f64() * 1e3,
                self.last_update
                    .map(|d| d.as_secs_f64() * 1e3)
                    .unwrap_or(0.0)
            ))
            .weak()
            .small(),
        );
    }
}

fn error_box(ui: &mut egui::Ui, e: &str) {
    egui::Frame::new()
        .fill(Color32::from_rgb(90, 30, 30))
        .inner_margin(6.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            ui.label(
                RichText::new(format!("Simulation failed: {e}"))
                    .color(Color32::from_rgb(255, 200, 190)),
            );
            ui.label(
                RichText::new(
                    "Undo (Ctrl+Z) or edit the torques. Shown: the motion up to the failure, \
                     if any, and the last complete run faintly.",
                )
                .small(),
            );
        });
}

/// "none", "ground", "ligament", "ground + ligament".
pub fn passive_text(p: &crate::settings::Passive) -> &'static str {
    match (p.ground, p.ligament) {
        (false, false) => "none",
        (true, false) => "ground",
        (false, true) => "ligament",
        (true, true) => "ground + ligament",
    }
}

fn draw_figure(
    painter: &egui::Painter,
    view: &View,
    run: &Run,
    i: usize,
    color: Color32,
    joints: bool,
) {
    let Some(p) = run.points.get(i) else {
        return;
    };
    let s = |k: usize| view.pos(p[k]);
    let w = (0.045 * view.scale).clamp(2.0, 7.0);
    let stroke = Stroke::new(w, color);
    // Foot: toe, ankle, heel triangle.
    painter.add(egui::Shape::convex_polygon(
        vec![s(TOE), s(ANKLE), s(HEEL)],
        color.gamma_multiply(0.35),
        Stroke::new(w * 0.6, color),
    ));
    painter.line_segment([s(ANKLE), s(KNEE)], stroke);
    painter.line_segment([s(KNEE), s(HIP)], stroke);
    // Trunk to the neck, head as a circle ending at the head point.
    let hip = p[HIP];
    let head = p[HEAD];
    let d = [head[0] - hip[0], head[1] - hip[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
    let f = ((len - HEAD_RADIUS) / len).max(0.0);
    let centre = [hip[0] + d[0] * f, hip[1] + d[1] * f];
    let neck_f = ((len - 2.0 * HEAD_RADIUS) / len).max(0.0);
    let neck = [hip[0] + d[0] * neck_f, hip[1] + d[1] * neck_f];
    painter.line_segment([s(HIP), view.pos(neck)], stroke);
    painter.circle_stroke(
        view.pos(centre),
        HEAD_RADIUS as f32 * view.scale,
        Stroke::new(w * 0.6, color),
    );
    if joints {
        for k in [TOE, ANKLE, KNEE, HIP, HEEL] {
            painter.circle_filled(s(k), w * 0.7, Color32::from_rgb(220, 50, 40));
        }
        if let Some(c) = run.com.get(i) {
            let c = view.pos(*c);
            painter.circle_stroke(
                c,
                w * 1.2,
                Stroke::new(1.5, Color32::from_rgb(90, 160, 230)),
            );
            painter.line_segment(
                [c - egui::vec2(w * 1.2, 0.0), c + egui::vec2(w * 1.2, 0.0)],
                Stroke::new(1.0, Color32::from_rgb(90, 160, 230)),
            );
        }
    }
    let _ = view.rect;
}
