//! The lab's three plots (joint angles in degrees, ground reaction forces in
//! N, mass-centre height in m) and a stick-figure filmstrip of the motion, as
//! PNG and SVG, drawn with `plotters` and a bundled font (no system fonts).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::actuator::ModelSeries;
use crate::atomic;
use crate::settings::{CURVES, Controls};
use crate::simulate::{Sample, SimResult};

/// Size of each line plot, pixels.
const PLOT_SIZE: (u32, u32) = (900, 560);
/// Height of the filmstrip, pixels (the width follows from the frames).
const FILM_HEIGHT: u32 = 520;
/// Frames in the filmstrip (equally spaced in time, first and last included).
const FILM_FRAMES: usize = 11;
/// Horizontal distance between filmstrip frames, m.
const FILM_SPACING: f64 = 0.75;
/// The family name the bundled font is registered under.
const FONT: &str = "sans-serif";
/// Line colours of the four joints and two forces.
const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];

/// Registers the bundled font (Ubuntu Light, from `epaint_default_fonts`) once.
pub(crate) fn register_fonts() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
                .map_err(|_| "the bundled font could not be loaded".to_string())
        })
        .clone()
}

/// A named, coloured series of (t, value) points.
pub(crate) type Series = (String, RGBColor, Vec<(f64, f64)>);

/// One line plot: a title, a y label and named series of (t, value).
pub(crate) struct LinePlot {
    pub title: &'static str,
    pub y_label: &'static str,
    pub series: Vec<Series>,
    /// Draw the y = 0 line (forces).
    pub zero_line: bool,
    /// Points marked with a circle (the control nodes of a torque plot).
    pub markers: Vec<(f64, f64)>,
    /// Where the legend goes (default upper right).
    pub legend: SeriesLabelPosition,
}

impl LinePlot {
    fn new(title: &'static str, y_label: &'static str, series: Vec<Series>) -> Self {
        LinePlot {
            title,
            y_label,
            series,
            zero_line: false,
            markers: Vec::new(),
            legend: SeriesLabelPosition::UpperRight,
        }
    }
}

/// One series per joint, in [`CURVES`] order and colours.
fn joint_series(per_joint: [Vec<(f64, f64)>; 4]) -> Vec<Series> {
    per_joint
        .into_iter()
        .enumerate()
        .map(|(j, data)| (CURVES[j].to_string(), COLORS[j], data))
        .collect()
}

/// The lab's joint-angle plot from (t, degrees) per joint.
pub(crate) fn joint_angles_plot(degrees: [Vec<(f64, f64)>; 4]) -> LinePlot {
    LinePlot::new(
        "Joint angles (positive in flexion)",
        "angle (deg)",
        joint_series(degrees),
    )
}

/// The lab's ground-reaction plot from (t, F_N) and (t, F_T).
pub(crate) fn ground_forces_plot(normal: Vec<(f64, f64)>, tangential: Vec<(f64, f64)>) -> LinePlot {
    LinePlot {
        zero_line: true,
        ..LinePlot::new(
            "Ground reaction force on the foot",
            "force (N)",
            vec![
                ("F_N normal".into(), COLORS[0], normal),
                ("F_T tangential".into(), COLORS[1], tangential),
            ],
        )
    }
}

/// The lab's mass-centre height plot from (t, H).
pub(crate) fn com_height_plot(height: Vec<(f64, f64)>) -> LinePlot {
    LinePlot::new(
        "Mass-centre height",
        "H (m)",
        vec![("H".into(), COLORS[2], height)],
    )
}

/// The control torques (t, N m) per joint, with their nodes marked (the GUI
/// report image, `jumper simulate --out`).
pub(crate) fn control_torques_plot(
    curves: [Vec<(f64, f64)>; 4],
    nodes: Vec<(f64, f64)>,
) -> LinePlot {
    LinePlot {
        zero_line: true,
        markers: nodes,
        ..LinePlot::new("Control torques", "torque (N m)", joint_series(curves))
    }
}

/// The activations of each joint's generators (t, fraction): extensors
/// above zero, flexors below (as `-a`), in the joint's colour.
pub(crate) fn activations_plot(
    extensors: [Vec<(f64, f64)>; 4],
    flexors: [Vec<(f64, f64)>; 4],
) -> LinePlot {
    // One legend entry per joint: its flexor line is unnamed.
    let flexors = flexors.map(|d| d.into_iter().map(|(t, a)| (t, -a)).collect());
    let series = joint_series(extensors)
        .into_iter()
        .chain(
            joint_series(flexors)
                .into_iter()
                .map(|(_, color, data)| (String::new(), color, data)),
        )
        .collect();
    LinePlot {
        zero_line: true,
        // The jump starts on its extensors, so the lower left is clearest.
        legend: SeriesLabelPosition::LowerLeft,
        ..LinePlot::new(
            "Activations (seed Eq. 3): extensors up, flexors down",
            "activation",
            series,
        )
    }
}

/// The activations' plot of an activated run's series (`None` for another
/// actuator model's).
fn activations(samples: &[Sample], series: &ModelSeries) -> Option<LinePlot> {
    let (ext, flex) = crate::activation::activations_of(series)?;
    let along = |a: &[Vec<f64>; 4]| -> [Vec<(f64, f64)>; 4] {
        std::array::from_fn(|j| {
            samples
                .iter()
                .map(|s| s.t)
                .zip(a[j].iter().copied())
                .collect()
        })
    };
    Some(activations_plot(along(&ext), along(&flex)))
}

/// Points on each control curve, for drawing: the spline at this many
/// intervals over the duration.
const CURVE_INTERVALS: usize = 200;

/// The settings file's control curves (the inputs: not-a-knot splines
/// through the nodes) with the nodes marked; `None` if a curve has no
/// spline (non-finite nodes).
fn control_torques(controls: &Controls) -> Option<LinePlot> {
    let splines = controls.splines().ok()?;
    let duration = controls.duration;
    let curves = splines.map(|s| {
        (0..=CURVE_INTERVALS)
            .map(|k| {
                let t = duration * k as f64 / CURVE_INTERVALS as f64;
                (t, s.value(t))
            })
            .collect()
    });
    let nodes = controls
        .curves()
        .iter()
        .flat_map(|c| {
            c.iter()
                .enumerate()
                .map(|(i, &v)| (controls.node_time(i), v))
        })
        .collect();
    Some(control_torques_plot(curves, nodes))
}

fn joint_angles(samples: &[Sample]) -> LinePlot {
    joint_angles_plot(std::array::from_fn(|j| {
        samples.iter().map(|s| (s.t, s.q[j].to_degrees())).collect()
    }))
}

fn ground_forces(samples: &[Sample]) -> LinePlot {
    ground_forces_plot(
        samples.iter().map(|s| (s.t, s.normal_force)).collect(),
        samples.iter().map(|s| (s.t, s.tangential_force)).collect(),
    )
}

fn com_height(samples: &[Sample]) -> LinePlot {
    com_height_plot(samples.iter().map(|s| (s.t, s.com[1])).collect())
}

/// `[lo, hi]` of the finite values, padded; a flat or empty range is widened.
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-9 * lo.abs().max(1.0) {
        let w = 0.05 * lo.abs().max(1.0);
        return (lo - w, hi + w);
    }
    (lo - pad * span, hi + pad * span)
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Draws `plot` filling `root` (a whole figure or one panel of one).
pub(crate) fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let all = || plot.series.iter().flat_map(|(_, _, d)| d.iter());
    let (x0, x1) = range(all().map(|p| p.0), 0.0);
    let (y0, y1) = range(
        all().map(|p| p.1).chain(plot.zero_line.then_some(0.0)),
        0.05,
    );
    let mut chart = ChartBuilder::on(root)
        .caption(plot.title, (FONT, 24))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(plot.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(err)?;
    if plot.zero_line {
        chart
            .draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.4)))
            .map_err(err)?;
    }
    for (name, color, data) in &plot.series {
        let color = *color;
        let drawn = chart
            .draw_series(LineSeries::new(
                data.iter().copied().filter(|p| p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(err)?;
        // An unnamed series has no legend entry.
        if !name.is_empty() {
            drawn.label(name.as_str()).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 24, y)], color.stroke_width(2))
            });
        }
    }
    chart
        .draw_series(
            plot.markers
                .iter()
                .map(|&p| Circle::new(p, 4, RGBColor(210, 40, 30).stroke_width(1))),
        )
        .map_err(err)?;
    chart
        .configure_series_labels()
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .position(plot.legend.clone())
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Indices of the filmstrip frames: equally spaced over the samples.
fn frame_indices(n: usize) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let frames = FILM_FRAMES.min(n);
    let mut idx: Vec<usize> = (0..frames)
        .map(|k| {
            if frames == 1 {
                0
            } else {
                (k * (n - 1) + (frames - 1) / 2) / (frames - 1)
            }
        })
        .collect();
    idx.dedup();
    idx
}

fn film_width(frames: usize) -> u32 {
    let metres = FILM_SPACING * frames.max(1) as f64 + 0.3;
    let height_m = 2.15;
    (f64::from(FILM_HEIGHT) * metres / height_m).round() as u32
}

fn draw_filmstrip<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let frames = frame_indices(samples.len());
    let x_end = FILM_SPACING * frames.len().max(1) as f64 - 0.2;
    let mut chart = ChartBuilder::on(root)
        .caption("Stick figure, equally spaced in time", (FONT, 22))
        .margin(8)
        .build_cartesian_2d(-0.5..x_end, -0.15..2.0)
        .map_err(err)?;
    // Floor.
    chart
        .draw_series(LineSeries::new(
            [(-0.5, 0.0), (x_end, 0.0)],
            BLACK.stroke_width(2),
        ))
        .map_err(err)?;
    for (k, &i) in frames.iter().enumerate() {
        let s = &samples[i];
        let dx = FILM_SPACING * k as f64;
        let p = |j: usize| (s.points[j][0] + dx, s.points[j][1]);
        // POINTS order: toe 0, ankle 1, knee 2, hip 3, heel 4, head 5.
        let chain = [p(4), p(0), p(1), p(2), p(3), p(5)];
        let ok = chain.iter().all(|q| q.0.is_finite() && q.1.is_finite());
        if !ok {
            continue;
        }
        let color = COLORS[0];
        chart
            .draw_series(LineSeries::new(chain, color.stroke_width(3)))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new([p(4), p(1)], color.stroke_width(3)))
            .map_err(err)?;
        chart
            .draw_series(
                [p(1), p(2), p(3)]
                    .into_iter()
                    .map(|c| Circle::new(c, 3, BLACK.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series([Circle::new(p(5), 8, color.stroke_width(2))])
            .map_err(err)?;
        let com = (s.com[0] + dx, s.com[1]);
        if com.0.is_finite() && com.1.is_finite() {
            chart
                .draw_series([Cross::new(com, 5, COLORS[3].stroke_width(2))])
                .map_err(err)?;
        }
        chart
            .draw_series([Text::new(
                format!("{:.2} s", s.t),
                (dx - 0.25, -0.06),
                (FONT, 15),
            )])
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// Draws `figure` into `dir/stem.png` and `dir/stem.svg`.
fn write_figure(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    png: impl Fn(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
    svg: impl Fn(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<Vec<PathBuf>, String> {
    let png_path = dir.join(format!("{stem}.png"));
    let mut drawn: Result<(), String> = Ok(());
    atomic::write_with(&png_path, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        drawn = png(&root);
        drop(root);
        drawn
            .clone()
            .map_err(|e| std::io::Error::other(e.to_string()))
    })
    .map_err(|e| format!("cannot write {}: {e}", png_path.display()))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        svg(&root).map_err(|e| format!("cannot draw {}: {e}", svg_path.display()))?;
    }
    atomic::write(&svg_path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", svg_path.display()))?;
    Ok(vec![png_path, svg_path])
}

/// Writes `joint_angles`, `ground_forces`, `com_height`, `control_torques`
/// (the inputs, `controls`' curves and nodes) and `filmstrip` (and with
/// activation dynamics `activations`), each as `.png` and `.svg`, into
/// `dir`, adding each figure written to `files` (so that those before a
/// failure are still listed).
pub fn write_all(
    dir: &Path,
    result: &SimResult,
    controls: &Controls,
    files: &mut Vec<PathBuf>,
) -> Result<(), String> {
    register_fonts()?;
    let samples = &result.samples;
    let mut plots = vec![
        ("joint_angles", joint_angles(samples)),
        ("ground_forces", ground_forces(samples)),
        ("com_height", com_height(samples)),
    ];
    plots.extend(control_torques(controls).map(|p| ("control_torques", p)));
    if let Some(plot) = result
        .model_series
        .as_ref()
        .and_then(|m| activations(samples, m))
    {
        plots.push(("activations", plot));
    }
    for (stem, plot) in plots {
        files.extend(write_figure(
            dir,
            stem,
            PLOT_SIZE,
            |a| draw_lines(a, &plot).and_then(|()| a.present().map_err(err)),
            |a| draw_lines(a, &plot).and_then(|()| a.present().map_err(err)),
        )?);
    }
    let size = (film_width(frame_indices(samples.len()).len()), FILM_HEIGHT);
    files.extend(write_figure(
        dir,
        "filmstrip",
        size,
        |a| draw_filmstrip(a, samples),
        |a| draw_filmstrip(a, samples),
    )?);
    Ok(())
}
