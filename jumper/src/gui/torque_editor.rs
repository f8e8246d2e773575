//! The torque editor: the four control curves with their 10 spline nodes.
//!
//! A press anywhere in a curve's plot takes the node nearest in time (on it,
//! or near it: the lab's "click near a red circle moves it there"); while the
//! button is down the node follows the pointer. The curve between the nodes
//! is drawn from the same not-a-knot spline the simulation uses. egui_plot has
//! no drag API: the plot's own pan/zoom is off and the node value comes from
//! the plot transform of the pointer position.

use eframe::egui::{self, Color32, DragValue, Pos2, RichText};
use egui_plot::{
    Axis, AxisHints, Line, LineStyle, MarkerShape, Plot, PlotBounds, PlotPoint, PlotTransform,
    Points,
};

use super::app::{Action, JumperApp};
use super::sim_bridge::Run;
use crate::settings::{CURVES, Controls, NODES};
use crate::spline::CubicSpline;

/// Samples per drawn curve.
const CURVE_SAMPLES: usize = 100;

/// Node marker colour (the lab's red circles).
pub const NODE_COLOR: Color32 = Color32::from_rgb(220, 50, 40);

/// Curve colours, joint order.
pub const CURVE_COLORS: [Color32; 4] = [
    Color32::from_rgb(90, 160, 230),
    Color32::from_rgb(90, 190, 120),
    Color32::from_rgb(235, 170, 60),
    Color32::from_rgb(200, 110, 210),
];

/// The envelope lines (grey, so they never read as a curve).
pub const ENVELOPE_COLOR: Color32 = Color32::from_gray(150);

/// The rings of nodes outside the envelope.
pub const OUTSIDE_COLOR: Color32 = Color32::from_rgb(245, 120, 40);

/// The nodes `[t, N m]` of curve `j` outside its envelope by more than the
/// run's tolerance, at the run's joint speed at their times (the first
/// output sample at or after each node).
pub fn nodes_outside(run: &Run, j: usize, nodes: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let band = &run.plots.envelope[j];
    let tolerance = run.plots.envelope_tolerance;
    nodes
        .iter()
        .filter(|[t, v]| {
            let k = run.index_at(*t);
            match (band.min.get(k), band.max.get(k)) {
                (Some(min), Some(max)) => *v < min[1] - tolerance || *v > max[1] + tolerance,
                _ => false,
            }
        })
        .copied()
        .collect()
}

/// Why the editor takes no edits while the optimizer runs.
const RUNNING_HINT: &str = "The optimizer is running on the settings it started from";

/// Editing state of the torque curves.
#[derive(Debug, Clone, Default)]
pub struct EditorState {
    /// The node last pressed: (curve, node).
    pub selected: Option<(usize, usize)>,
    /// The node being dragged.
    pub dragging: Option<(usize, usize)>,
    /// The y range frozen during a drag (so the axes do not run away).
    frozen: [Option<(f64, f64)>; 4],
    /// Each curve plot's transform in the last frame (screen <-> N m).
    pub transforms: [Option<PlotTransform>; 4],
}

impl EditorState {
    /// Screen position of node `i` of curve `j` in the last frame drawn.
    pub fn node_screen_pos(&self, controls: &Controls, j: usize, i: usize) -> Option<Pos2> {
        let t = self.transforms.get(j)?.as_ref()?;
        let v = *controls.curves().get(j)?.get(i)?;
        Some(t.position_from_point(&PlotPoint::new(node_time(controls, i), v)))
    }
}

/// Time of node `i` (s): equally spaced over the duration.
pub fn node_time(controls: &Controls, i: usize) -> f64 {
    controls.node_time(i)
}

/// Points along the spline through `nodes` (empty if no spline can be made).
pub fn curve_points(duration: f64, nodes: &[f64; NODES]) -> Vec<[f64; 2]> {
    match CubicSpline::uniform(0.0, duration, nodes) {
        Ok(s) => (0..=CURVE_SAMPLES)
            .map(|k| {
                let t = duration * k as f64 / CURVE_SAMPLES as f64;
                [t, s.value(t)]
            })
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// A y range that shows the curve, the nodes and zero, with some room.
fn fit_range(points: &[[f64; 2]], nodes: &[f64]) -> (f64, f64) {
    let mut lo = 0.0_f64;
    let mut hi = 0.0_f64;
    for v in points.iter().map(|p| p[1]).chain(nodes.iter().copied()) {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let pad = (0.15 * (hi - lo)).max(40.0);
    (lo - pad, hi + pad)
}

impl JumperApp {
    pub(crate) fn torque_editor(&mut self, ui: &mut egui::Ui) {
        let avail = ui.available_size();
        let footer = 30.0;
        let gap = 8.0;
        let w = ((avail.x - gap) / 2.0).max(120.0);
        let h = ((avail.y - footer - gap) / 2.0).max(90.0);
        egui::Grid::new("torque-curves")
            .num_columns(2)
            .spacing(egui::vec2(gap, gap))
            .show(ui, |ui| {
                for j in 0..4 {
                    ui.vertical(|ui| {
                        ui.set_width(w);
                        self.curve(ui, j, egui::vec2(w, h - 24.0));
                    });
                    if j % 2 == 1 {
                        ui.end_row();
                    }
                }
            });
        self.node_footer(ui);
    }

    fn node_footer(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let Some((j, i)) = self.editor.selected.filter(|&(j, i)| j < 4 && i < NODES) else {
                ui.label(
                    RichText::new("Press near a red node to move it; drag to follow the mouse.")
                        .weak(),
                );
                return;
            };
            let t = node_time(&self.settings.controls, i);
            ui.label(format!(
                "Selected: {} node {} (t = {:.3} s)",
                CURVES[j],
                i + 1,
                t
            ));
            let label = ui.label("Selected node torque (N m)");
            let editable = self.curve_editable(j);
            let value = &mut self.settings.controls.curves_mut()[j][i];
            ui.add_enabled(
                editable,
                DragValue::new(value)
                    .custom_parser(super::finite_number)
                    .speed(1.0)
                    .max_decimals(3),
            )
            .labelled_by(label.id);
        });
    }

    /// The "Lock <curve>" checkbox, which edits the settings' `[optimize]`
    /// `free_curves` (saved with the file). A locked curve takes no drags
    /// or resets here (Initialize, which sets every curve, still does) and
    /// stays as it is in the optimizer. The last free curve cannot be
    /// locked while the pose and duration are fixed: the optimizer would
    /// have nothing to change (the settings loader rejects such a table).
    fn lock_checkbox(&mut self, ui: &mut egui::Ui, j: usize) {
        let name = CURVES[j];
        let mut locked = self.settings.curve_locked(j);
        let toggled = self.settings.with_curve_locked(j, !locked);
        let allowed = toggled
            .optimize
            .as_ref()
            .is_none_or(|o| o.validate().is_ok());
        let running = self.optimization.running;
        let response = ui
            .add_enabled(
                allowed && !running,
                egui::Checkbox::new(&mut locked, format!("Lock {name}")),
            )
            .on_hover_text(
                "A locked curve takes no drags or resets, and the optimizer leaves it as it is \
                 (Initialize still sets every curve to the static torques)",
            )
            .on_disabled_hover_text(if running {
                RUNNING_HINT
            } else {
                "The last free curve: the optimizer needs one to change"
            });
        if response.changed() {
            self.queue(Action::LockCurve(j, locked));
        }
    }

    /// Whether curve `j` takes drags and resets: not when locked, and not
    /// while the optimizer runs (as the model window), since the run works
    /// on the settings it started from and "Use the best jump" replaces
    /// them.
    fn curve_editable(&self, j: usize) -> bool {
        !self.settings.curve_locked(j) && !self.optimization.running
    }

    fn curve(&mut self, ui: &mut egui::Ui, j: usize, size: egui::Vec2) {
        let name = CURVES[j];
        ui.horizontal(|ui| {
            ui.label(
                RichText::new(capitalize(name))
                    .strong()
                    .color(CURVE_COLORS[j]),
            );
            self.lock_checkbox(ui, j);
            if ui
                .add_enabled(
                    self.curve_editable(j),
                    egui::Button::new(format!("Reset {name}")).small(),
                )
                .on_hover_text("Set this curve's nodes to the static torque of the pose")
                .clicked()
            {
                self.queue(Action::ResetCurve(j));
            }
        });

        let controls = self.settings.controls;
        let duration = controls.duration;
        let nodes = *controls.curves()[j];
        let points = curve_points(duration, &nodes);
        let reference = self.pinned.as_ref().or(self.previous.as_ref()).map(|r| {
            curve_points(
                r.settings.controls.duration,
                r.settings.controls.curves()[j],
            )
        });
        // In Optimization mode, the optimizer's best curve over the user's.
        let best = self
            .optimization_run
            .as_ref()
            .filter(|_| self.showing_best())
            .map(|r| {
                curve_points(
                    r.settings.controls.duration,
                    r.settings.controls.curves()[j],
                )
            });
        // The view fits the user's curve and nodes, and the best's curve.
        let (lo, hi) = self.editor.frozen[j].unwrap_or_else(|| {
            let (lo, hi) = fit_range(&points, &nodes);
            let (best_lo, best_hi) = best.as_deref().map_or((lo, hi), |b| fit_range(b, &[]));
            (lo.min(best_lo), hi.max(best_hi))
        });
        let locked = self.settings.curve_locked(j);
        let selected = self.editor.selected;
        let color = if locked {
            Color32::GRAY
        } else {
            CURVE_COLORS[j]
        };
        let node_points: Vec<[f64; 2]> = (0..NODES)
            .map(|i| [node_time(&controls, i), nodes[i]])
            .collect();
        // The envelope at the simulated joint speed (issue 6): a warning
        // drawn with the curve, never a clamp on the nodes.
        let envelope = self.run.as_ref().map(|r| r.plots.envelope[j].clone());
        let outside = self
            .run
            .as_ref()
            .map(|r| nodes_outside(r, j, &node_points))
            .unwrap_or_default();

        let resp = Plot::new(("torque-curve", j))
            .width(size.x)
            .height(size.y.max(60.0))
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .allow_axis_zoom_drag(false)
            .show_x(false)
            .show_y(false)
            .y_axis_min_width(36.0)
            .y_grid_spacer(super::plots::nice_grid(3.0))
            .x_grid_spacer(super::plots::nice_grid(5.0))
            .custom_x_axes(vec![AxisHints::new(Axis::X).label_spacing(24.0..=40.0)])
            .x_axis_formatter(super::plots::tick_label)
            .y_axis_formatter(super::plots::tick_label)
            .show(ui, |pui| {
                pui.set_plot_bounds(PlotBounds::from_min_max(
                    [-0.03 * duration, lo],
                    [1.03 * duration, hi],
                ));
                if let Some(r) = reference {
                    pui.line(
                        Line::new("reference", r)
                            .color(Color32::from_gray(130).gamma_multiply(0.5))
                            .width(1.0),
                    );
                }
                if let Some(band) = envelope {
                    for (label, line) in [("envelope max", band.max), ("envelope min", band.min)] {
                        pui.line(
                            Line::new(label, line)
                                .color(ENVELOPE_COLOR)
                                .style(LineStyle::dashed_loose())
                                .width(1.0),
                        );
                    }
                }
                pui.line(Line::new(name, points).color(color).width(2.0));
                if let Some(best) = best {
                    pui.line(
                        Line::new("optimizer's best", best)
                            .color(color)
                            .style(LineStyle::dashed_dense())
                            .width(2.0),
                    );
                }
                if !outside.is_empty() {
                    pui.points(
                        Points::new("outside the envelope", outside)
                            .shape(MarkerShape::Circle)
                            .radius(8.0)
                            .filled(false)
                            .color(OUTSIDE_COLOR),
                    );
                }
                pui.points(
                    Points::new("nodes", node_points)
                        .shape(MarkerShape::Circle)
                        .radius(4.5)
                        .filled(false)
                        .color(if locked { Color32::GRAY } else { NODE_COLOR }),
                );
                if let Some((sj, si)) = selected
                    && sj == j
                {
                    pui.points(
                        Points::new("selected", vec![[node_time(&controls, si), nodes[si]]])
                            .shape(MarkerShape::Circle)
                            .radius(5.0)
                            .filled(true)
                            .color(NODE_COLOR),
                    );
                }
            });
        let transform = resp.transform;
        self.editor.transforms[j] = Some(transform);
        self.handle_drag(ui, j, &resp.response, &transform, (lo, hi));
    }

    fn handle_drag(
        &mut self,
        ui: &egui::Ui,
        j: usize,
        response: &egui::Response,
        transform: &PlotTransform,
        range: (f64, f64),
    ) {
        let (origin, latest, down, released) = ui.input(|i| {
            (
                i.pointer.press_origin(),
                i.pointer.latest_pos(),
                i.pointer.primary_down(),
                i.pointer.primary_released(),
            )
        });
        if self.editor.dragging.is_none()
            && self.curve_editable(j)
            && (response.is_pointer_button_down_on() || response.clicked())
            // A quick click (press and release in one frame) has no press origin left.
            && let Some(origin) = origin.or_else(|| response.interact_pointer_pos())
            && response.rect.contains(origin)
        {
            let controls = &self.settings.controls;
            let nearest = (0..NODES).min_by(|&a, &b| {
                let da = (transform.position_from_point_x(node_time(controls, a)) - origin.x).abs();
                let db = (transform.position_from_point_x(node_time(controls, b)) - origin.x).abs();
                da.total_cmp(&db)
            });
            if let Some(i) = nearest {
                self.editor.dragging = Some((j, i));
                self.editor.selected = Some((j, i));
                self.editor.frozen[j] = Some(range);
            }
        }
        if let Some((dj, i)) = self.editor.dragging
            && dj == j
        {
            if let Some(pos) = latest
                && (down || released || response.clicked())
            {
                let v = transform.value_from_position(pos).y;
                if v.is_finite() {
                    self.settings.controls.curves_mut()[j][i] = v;
                }
            }
            if !down {
                self.editor.dragging = None;
                self.editor.frozen[j] = None;
            }
        }
    }
}

fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}
