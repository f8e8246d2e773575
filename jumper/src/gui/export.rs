//! Exports for the lab report: a report image (PNG) with the numbers the lab
//! asks for and the result plots, and a screenshot of the window.
//!
//! plotters draws with the bundled egui font (no system fonts needed).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;

use super::animation::passive_text;
use super::app::JumperApp;
use super::sim_bridge::Run;
use crate::settings::CURVES;

/// Report image size (px).
pub const REPORT_SIZE: (u32, u32) = (1400, 1000);

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The bundled font is valid TrueType; an error only loses the text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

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
        let Some(run) = &self.run else {
            self.error("Export: no simulation result to export.");
            return;
        };
        let file = self
            .current_file
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "(unsaved settings)".into());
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

/// Draws the report image: numbers, joint angles, ground forces, height, torques.
pub fn write_report(path: &Path, run: &Run, settings_file: &str) -> Result<(), String> {
    register_font();
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
        && !dir.is_dir()
    {
        return Err(format!("the folder {} does not exist", dir.display()));
    }
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = BitMapBackend::new(path, REPORT_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (header, body) = root.split_vertically(190);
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
    let warnings = super::sim_bridge::warnings(s);
    let warning = if warnings.is_empty() {
        "No constraint of a realistic jump broken.".to_string()
    } else {
        format!("Warnings: {}", warnings.join("; "))
    };
    header
        .draw_text(
            &warning,
            &("sans-serif", 16).into_font().color(&RGBColor(170, 90, 0)),
            (24, 52 + 25 * 5),
        )
        .map_err(|e| err(&e))?;

    let areas = body.split_evenly((2, 2));
    let t = &run.t;
    let tf = run.duration().max(1e-9);
    let colors = [
        RGBColor(40, 110, 200),
        RGBColor(40, 150, 70),
        RGBColor(220, 130, 20),
        RGBColor(160, 60, 170),
    ];

    // Joint angles.
    {
        let (lo, hi) = bounds(
            run.q.iter().flat_map(|q| q.iter().map(|v| v.to_degrees())),
            5.0,
        );
        let mut chart = ChartBuilder::on(&areas[0])
            .caption("Joint angles (deg)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..tf, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .draw()
            .map_err(|e| err(&e))?;
        for j in 0..4 {
            chart
                .draw_series(LineSeries::new(
                    t.iter().zip(&run.q).map(|(&t, q)| (t, q[j].to_degrees())),
                    colors[j].stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(CURVES[j])
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colors[j].stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| err(&e))?;
    }
    // Ground reaction forces.
    {
        let fnn = run.plots.normal_force.iter().map(|p| p.y);
        let ft = run.plots.tangential_force.iter().map(|p| p.y);
        let (lo, hi) = bounds(fnn.chain(ft).chain([0.0]), 20.0);
        let mut chart = ChartBuilder::on(&areas[1])
            .caption("Ground reaction forces (N)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..tf, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .draw()
            .map_err(|e| err(&e))?;
        for (data, name, c) in [
            (&run.plots.normal_force, "F_N normal", colors[0]),
            (&run.plots.tangential_force, "F_T tangential", colors[2]),
        ] {
            chart
                .draw_series(LineSeries::new(
                    data.iter().map(|p| (p.x, p.y)),
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| err(&e))?;
    }
    // Mass-centre height.
    {
        let (lo, hi) = bounds(run.plots.height.iter().map(|p| p.y), 0.05);
        let mut chart = ChartBuilder::on(&areas[2])
            .caption("Mass-centre height (m)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..tf, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .draw()
            .map_err(|e| err(&e))?;
        chart
            .draw_series(LineSeries::new(
                run.plots.height.iter().map(|p| (p.x, p.y)),
                colors[0].stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
    }
    // Control torques.
    {
        let c = &run.settings.controls;
        let curves: Vec<Vec<[f64; 2]>> = c
            .curves()
            .iter()
            .map(|n| super::torque_editor::curve_points(c.duration, n))
            .collect();
        let (lo, hi) = bounds(curves.iter().flatten().map(|p| p[1]).chain([0.0]), 10.0);
        let mut chart = ChartBuilder::on(&areas[3])
            .caption("Control torques (N m)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..tf, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .draw()
            .map_err(|e| err(&e))?;
        for (j, pts) in curves.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p[0], p[1])),
                    colors[j].stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(CURVES[j])
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colors[j].stroke_width(2))
                });
            let nodes = c.curves()[j];
            chart
                .draw_series(nodes.iter().enumerate().map(|(i, &v)| {
                    Circle::new(
                        (super::torque_editor::node_time(c, i), v),
                        4,
                        RGBColor(210, 40, 30).stroke_width(1),
                    )
                }))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// A padded range over finite values (never empty).
fn bounds(values: impl Iterator<Item = f64>, min_pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(min_pad);
    (lo - pad, hi + pad)
}
