//! Exports for the lab report: a report image (PNG) with the numbers the lab
//! asks for and the result plots, and a screenshot of the window.
//!
//! The panels are the lab plots of [`crate::plots`], drawn with the bundled
//! font (no system fonts needed).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::animation::passive_text;
use super::app::JumperApp;
use super::sim_bridge::Run;
use crate::plots;
use egui_plot::PlotPoint;

/// Report image size (px).
pub const REPORT_SIZE: (u32, u32) = (1400, 1000);

/// Where the window screenshot goes: next to the report image, `-window`
/// added to its name.
pub fn window_image_path(report_field: &str) -> PathBuf {
    let report = PathBuf::from(report_field.trim());
    let stem = report
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "jump-report".into());
    report.with_file_name(format!("{stem}-window.png"))
}

impl JumperApp {
    pub(crate) fn export_report(&mut self) {
        let path = PathBuf::from(self.export_field.trim());
        if path.as_os_str().is_empty() {
            self.error("Export: type a file name into the Report image field first.");
            return;
        }
        // What the report panel shows: in Optimization mode, the best so far.
        let Some(run) = self.shown_run() else {
            self.error("Export: no simulation result to export.");
            return;
        };
        // The report image has no place to say a run is partial.
        if self.sim_error.is_some() && !self.showing_best() {
            self.error(
                "Export: the last simulation failed; the report image is of complete runs \
                 (Undo, or edit the torques, first).",
            );
            return;
        }
        let file = if self.showing_best() {
            "the optimizer's best jump (not yet in the editor)".to_string()
        } else {
            self.current_file
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "(unsaved settings)".into())
        };
        match write_report(&path, run, &file) {
            Ok(()) => self.info(format!("Report image written to {}", path.display())),
            Err(e) => self.error(format!("Export failed: {e}")),
        }
    }
}

/// Saves an RGBA screenshot as PNG.
pub fn save_rgba_png(path: &Path, width: usize, height: usize, rgba: &[u8]) -> Result<(), String> {
    let img = image::RgbaImage::from_raw(width as u32, height as u32, rgba.to_vec())
        .ok_or_else(|| "screenshot buffer has the wrong size".to_string())?;
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Warning lines of the report image, and their spacing in pixels.
const MAX_WARNING_LINES: usize = 6;
const WARNING_LINE: i32 = 19;

/// Draws the report image: numbers, joint angles, ground forces, height,
/// torques (and with activation dynamics the activations).
pub fn write_report(path: &Path, run: &Run, settings_file: &str) -> Result<(), String> {
    plots::register_fonts()?;
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
        && !dir.is_dir()
    {
        return Err(format!("the folder {} does not exist", dir.display()));
    }
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = BitMapBackend::new(path, REPORT_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    // One line per warning under the numbers (at most a few; then a count).
    let mut warnings = super::sim_bridge::warnings(run);
    if warnings.len() > MAX_WARNING_LINES {
        let more = warnings.len() - (MAX_WARNING_LINES - 1);
        warnings.truncate(MAX_WARNING_LINES - 1);
        warnings.push(format!("... and {more} more"));
    }
    if warnings.is_empty() {
        warnings.push("No constraint of a realistic jump broken.".to_string());
    }
    let header_height = 172 + WARNING_LINE * warnings.len() as i32;
    let (header, body) = root.split_vertically(header_height);
    let s = &run.summary;
    let p = &run.settings.pose;
    let lines = [
        format!("Maximum jump height:  {:.4} m", s.max_jump_height),
        format!("Final normal force:  {:.2} N", s.final_normal_force),
        format!("Final tangential force:  {:.2} N", s.final_tangential_force),
        format!(
            "Passive torques: {}    Initial angles: ankle {:.1}°, knee {:.1}°, hip {:.1}°",
            passive_text(&run.settings.passive),
            p.ankle,
            p.knee,
            p.hip
        ),
        format!(
            "Minimum normal force {:.1} N    Settings: {settings_file}",
            s.min_normal_force
        ),
    ];
    header
        .draw_text(
            "Simulation Lab #1: dynamic simulation of jumping",
            &("sans-serif", 30).into_font().color(&BLACK),
            (20, 12),
        )
        .map_err(|e| err(&e))?;
    for (k, l) in lines.iter().enumerate() {
        header
            .draw_text(
                l,
                &("sans-serif", 22).into_font().color(&BLACK),
                (24, 52 + 25 * k as i32),
            )
            .map_err(|e| err(&e))?;
    }
    for (k, w) in warnings.iter().enumerate() {
        header
            .draw_text(
                w,
                &("sans-serif", 16).into_font().color(&RGBColor(170, 90, 0)),
                (24, 52 + 25 * 5 + WARNING_LINE * k as i32),
            )
            .map_err(|e| err(&e))?;
    }

    let xy = |points: &[PlotPoint]| points.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>();
    let c = &run.settings.controls;
    let curves = c.curves();
    let mut panels = vec![
        plots::joint_angles_plot(std::array::from_fn(|j| xy(&run.plots.angles[j]))),
        plots::ground_forces_plot(xy(&run.plots.normal_force), xy(&run.plots.tangential_force)),
        plots::com_height_plot(xy(&run.plots.height)),
        plots::control_torques_plot(
            std::array::from_fn(|j| {
                super::torque_editor::curve_points(c.duration, curves[j])
                    .into_iter()
                    .map(|[t, v]| (t, v))
                    .collect()
            }),
            curves
                .iter()
                .flat_map(|nodes| {
                    nodes
                        .iter()
                        .enumerate()
                        .map(|(i, &v)| (super::torque_editor::node_time(c, i), v))
                })
                .collect(),
        ),
    ];
    // With activation dynamics, the activations too (a fifth panel).
    if let Some(a) = &run.plots.activations {
        // The plot data holds the flexors negated; `activations_plot` takes
        // them as they are and negates them itself.
        let flexor = |points: &[PlotPoint]| points.iter().map(|p| (p.x, -p.y)).collect();
        panels.push(plots::activations_plot(
            std::array::from_fn(|j| xy(&a[j])),
            std::array::from_fn(|j| flexor(&a[4 + j])),
        ));
    }
    let areas = body.split_evenly(if panels.len() > 4 { (3, 2) } else { (2, 2) });
    for (area, plot) in areas.iter().zip(&panels) {
        plots::draw_lines(area, plot).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
