//! The result plots: joint angles (deg), ground reaction forces (N) and the
//! mass-centre height (m) against time (with activation dynamics also the
//! activations), the comparison run drawn faintly,
//! and a cursor at the animation time (drag in a plot to scrub).

use eframe::egui::{self, Color32};
use egui_plot::{GridInput, GridMark, HLine, Legend, Line, Plot, PlotPoint, PlotPoints, VLine};

use super::app::{JumperApp, shown};
use super::sim_bridge::Run;
use super::torque_editor::CURVE_COLORS;
use crate::settings::CURVES;

const FAINT: Color32 = Color32::from_rgba_premultiplied(110, 110, 110, 110);
const CURSOR: Color32 = Color32::from_rgb(240, 80, 80);
const NORMAL: Color32 = Color32::from_rgb(90, 160, 230);
const TANGENTIAL: Color32 = Color32::from_rgb(235, 170, 60);

impl JumperApp {
    pub(crate) fn plots_panel(&mut self, ui: &mut egui::Ui) {
        let Some(run) = shown(self.mode, &self.optimization_run, &self.run) else {
            ui.label("No result to plot.");
            return;
        };
        // Beside the optimizer's best, the editor's own jump; otherwise the
        // pinned or the previous run.
        let (reference, reference_name) = if self.showing_best() {
            (self.run.as_ref(), "editor")
        } else if self.pinned.is_some() {
            (self.pinned.as_ref(), "pinned")
        } else {
            (self.previous.as_ref(), "previous")
        };
        let avail = ui.available_size();
        let gap = 6.0;
        let w = ((avail.x - gap) / 2.0).max(100.0);
        let h = ((avail.y - gap) / 2.0).max(60.0);
        let tf = run.duration();
        let time = self.anim.time;
        let standing = run.summary.standing_height;
        let mut scrub = None;
        ui.horizontal_top(|ui| {
            ui.spacing_mut().item_spacing = egui::vec2(gap, gap);
            // With activation dynamics the activations share the left
            // column with the angles.
            let activations = run.plots.activations.as_ref();
            let angles_height = if activations.is_some() { h } else { avail.y };
            ui.vertical(|ui| {
                scrub = scrub.or(angles_plot(
                    ui,
                    run,
                    reference,
                    reference_name,
                    egui::vec2(w, angles_height),
                    time,
                    tf,
                ));
                if let Some(a) = activations {
                    scrub = scrub.or(activations_plot(ui, a, egui::vec2(w, h), time, tf));
                }
            });
            ui.vertical(|ui| {
                scrub = scrub.or(forces_plot(ui, run, reference, egui::vec2(w, h), time, tf));
                scrub = scrub.or(height_plot(
                    ui,
                    run,
                    reference,
                    egui::vec2(w, h),
                    time,
                    tf,
                    standing,
                ));
            });
        });
        if let Some(t) = scrub {
            self.anim.time = t.clamp(0.0, tf);
            self.anim.playing = false;
        }
    }
}

fn base_plot(id: &str, size: egui::Vec2, tf: f64, y_label: &str) -> Plot<'static> {
    Plot::new(id.to_string())
        .width(size.x)
        .height(size.y)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .allow_axis_zoom_drag(false)
        .auto_bounds([false, true])
        .default_x_bounds(0.0, tf)
        .y_axis_label(y_label.to_string())
        .legend(Legend::default().follow_insertion_order(true))
        .y_grid_spacer(nice_grid(4.0))
        .x_grid_spacer(nice_grid(5.0))
        .y_axis_formatter(tick_label)
        .x_axis_formatter(tick_label)
        .custom_x_axes(vec![
            egui_plot::AxisHints::new(egui_plot::Axis::X)
                .label("time (s)")
                .label_spacing(24.0..=40.0),
        ])
}

/// A tick label with the decimals its step needs.
pub fn tick_label(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (-mark.step_size.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{:.*}", decimals, mark.value)
}

/// Scrub time from a press or drag inside a plot.
fn scrub_time(resp: &egui_plot::PlotResponse<()>) -> Option<f64> {
    let r = &resp.response;
    if r.dragged() || r.clicked() {
        let p = r.interact_pointer_pos()?;
        Some(resp.transform.value_from_position(p).x)
    } else {
        None
    }
}

fn series(points: &[PlotPoint]) -> PlotPoints<'_> {
    PlotPoints::Borrowed(points)
}

/// A result curve: named, coloured, drawn bold.
fn result_line<'a>(name: &str, points: &'a [PlotPoint], color: Color32) -> Line<'a> {
    Line::new(name, series(points)).color(color).width(2.0)
}

/// A reference-run curve: thin and grey, behind the result.
fn reference_line<'a>(name: &str, points: &'a [PlotPoint]) -> Line<'a> {
    Line::new(name, series(points)).color(FAINT).width(1.0)
}

fn angles_plot(
    ui: &mut egui::Ui,
    run: &Run,
    reference: Option<&Run>,
    reference_name: &str,
    size: egui::Vec2,
    time: f64,
    tf: f64,
) -> Option<f64> {
    let resp = base_plot("angles", size, tf, "joint angle (deg)").show(ui, |pui| {
        pui.set_plot_bounds_x(-0.01 * tf..=1.02 * tf);
        if let Some(r) = reference {
            for a in &r.plots.angles {
                pui.line(reference_line(reference_name, a));
            }
        }
        for (j, a) in run.plots.angles.iter().enumerate() {
            pui.line(result_line(CURVES[j], a, CURVE_COLORS[j]));
        }
        pui.vline(VLine::new("", time).color(CURSOR).width(1.0));
    });
    scrub_time(&resp)
}

/// Extensor activations above zero, flexor activations below (negated),
/// in the joints' colours.
fn activations_plot(
    ui: &mut egui::Ui,
    activations: &[Vec<PlotPoint>; 8],
    size: egui::Vec2,
    time: f64,
    tf: f64,
) -> Option<f64> {
    let label = "activation (extensors +, flexors -)";
    let resp = base_plot("activations", size, tf, label)
        .include_y(1.0)
        .include_y(-1.0)
        .show(ui, |pui| {
            pui.set_plot_bounds_x(-0.01 * tf..=1.02 * tf);
            pui.hline(HLine::new("", 0.0).color(Color32::from_gray(90)).width(1.0));
            // A joint's two lines share its name: one legend entry each.
            for (k, a) in activations.iter().enumerate() {
                let j = k % 4;
                pui.line(result_line(CURVES[j], a, CURVE_COLORS[j]));
            }
            pui.vline(VLine::new("", time).color(CURSOR).width(1.0));
        });
    scrub_time(&resp)
}

fn forces_plot(
    ui: &mut egui::Ui,
    run: &Run,
    reference: Option<&Run>,
    size: egui::Vec2,
    time: f64,
    tf: f64,
) -> Option<f64> {
    let resp = base_plot("forces", size, tf, "ground force (N)").show(ui, |pui| {
        pui.set_plot_bounds_x(-0.01 * tf..=1.02 * tf);
        pui.hline(HLine::new("", 0.0).color(Color32::from_gray(90)).width(1.0));
        if let Some(r) = reference {
            pui.line(reference_line("", &r.plots.normal_force));
            pui.line(reference_line("", &r.plots.tangential_force));
        }
        pui.line(result_line("F_N normal", &run.plots.normal_force, NORMAL));
        pui.line(result_line(
            "F_T tangential",
            &run.plots.tangential_force,
            TANGENTIAL,
        ));
        pui.vline(VLine::new("", time).color(CURSOR).width(1.0));
    });
    scrub_time(&resp)
}

fn height_plot(
    ui: &mut egui::Ui,
    run: &Run,
    reference: Option<&Run>,
    size: egui::Vec2,
    time: f64,
    tf: f64,
    standing: f64,
) -> Option<f64> {
    let resp = base_plot("height", size, tf, "mass-centre height (m)")
        .include_y(standing + 0.02)
        .show(ui, |pui| {
            pui.set_plot_bounds_x(-0.01 * tf..=1.02 * tf);
            pui.hline(
                HLine::new("standing", standing)
                    .color(Color32::from_gray(120))
                    .width(1.0),
            );
            if let Some(r) = reference {
                pui.line(reference_line("", &r.plots.height));
            }
            pui.line(result_line("H", &run.plots.height, NORMAL));
            pui.vline(VLine::new("", time).color(CURSOR).width(1.0));
        });
    scrub_time(&resp)
}

/// A 1-2-5 step giving about `target` intervals over `range`.
pub fn nice_step(range: f64, target: f64) -> f64 {
    let raw = (range / target.max(1.0)).abs();
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nice = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// Grid marks at a 1-2-5 step (about `target` labelled intervals), with
/// unlabelled minor lines at a fifth of it.
pub fn nice_grid(target: f64) -> impl Fn(GridInput) -> Vec<GridMark> {
    move |input: GridInput| {
        let (lo, hi) = input.bounds;
        let step = nice_step(hi - lo, target);
        let minor = step / 5.0;
        let mut marks = Vec::new();
        let first = (lo / minor).ceil() as i64;
        let last = (hi / minor).floor() as i64;
        if last - first > 10_000 {
            return marks;
        }
        for k in first..=last {
            let value = k as f64 * minor;
            let major = k % 5 == 0;
            marks.push(GridMark {
                value,
                step_size: if major { step } else { minor },
            });
        }
        marks
    }
}
