//! The one place where the simulator calls the simulation library: static
//! initialization and one forward simulation, turned into what the panels
//! draw ([`Run`]).
//!
//! Everything the panels show comes from a [`Run`]; nothing else in the GUI
//! integrates or evaluates the equations of motion.

use std::time::{Duration, Instant};

use egui_plot::PlotPoint;

use crate::eom;
use crate::optimize::envelope::{self, Excursion};
use crate::settings::Settings;
use crate::simulate::{Jumper, SimErrorKind, SimOptions, SimResult, simulate_jumper};
use crate::statics;
use integrators::FailureKind;

pub use crate::summary::NEAR_ZERO_FRACTION;

/// Integrator steps allowed per simulation: far above a normal jump's few
/// hundred, low enough that absurd torques fail in well under a second.
pub const MAX_STEPS: usize = 20_000;

/// The report numbers of one simulation ([`crate::summary::Summary`]).
pub use crate::summary::Summary;

/// The warnings the lab asks about: a constraint of a realistic jump
/// broken, and (issue 6) torques outside the torque-velocity envelopes, as
/// warnings: the simulation runs the torques as given.
pub fn warnings(run: &Run) -> Vec<String> {
    let mut w = run.summary.warnings();
    w.extend(run.excursions.iter().map(|e| e.brief()));
    w.extend(run.beyond_peak.iter().map(|n| n.describe()));
    w
}

/// Plot-ready series (built once per simulation, drawn every frame).
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    /// Joint angles in degrees (toe, ankle, knee, hip).
    pub angles: [Vec<PlotPoint>; 4],
    pub normal_force: Vec<PlotPoint>,
    pub tangential_force: Vec<PlotPoint>,
    pub height: Vec<PlotPoint>,
    /// Each joint's admissible torque interval over time: the envelope at
    /// the simulated joint speed.
    pub envelope: [EnvelopeBand; 4],
    /// How far outside it a torque may be (N m, the settings'
    /// `torque_tolerance`).
    pub envelope_tolerance: f64,
    /// With activation dynamics, each joint's extensor activation and its
    /// flexor activation negated (toe..hip, then toe..hip), over time.
    pub activations: Option<[Vec<PlotPoint>; 8]>,
}

/// The lower and upper envelope lines of one joint, `[t, N m]` per sample.
#[derive(Debug, Clone, Default)]
pub struct EnvelopeBand {
    pub min: Vec<[f64; 2]>,
    pub max: Vec<[f64; 2]>,
}

/// One simulation, as the panels show it.
#[derive(Debug, Clone)]
pub struct Run {
    /// The settings that were simulated.
    pub settings: Settings,
    pub t: Vec<f64>,
    /// Joint angles (rad), toe, ankle, knee, hip.
    pub q: Vec<[f64; 4]>,
    /// Stick-figure points per output time, in [`eom::POINTS`] order
    /// (toe, ankle, knee, hip, heel, head).
    pub points: Vec<[[f64; 2]; eom::NP]>,
    /// Whole-body mass centre per output time (m).
    pub com: Vec<[f64; 2]>,
    pub summary: Summary,
    /// Where the actuator torques leave their envelopes (a warning).
    pub excursions: Vec<Excursion>,
    /// Control nodes beyond what their joint can give at any speed.
    pub beyond_peak: Vec<envelope::NodeBeyondPeak>,
    pub plots: PlotData,
    /// Wall time of the simulation call.
    pub elapsed: Duration,
    /// [`statics::static_hold_is_stale`] of the settings, once per simulation rather
    /// than in every frame.
    pub stale_hold: bool,
}

impl Run {
    pub fn duration(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// Index of the output sample at time `t` (clamped).
    pub fn index_at(&self, t: f64) -> usize {
        if self.t.is_empty() {
            return 0;
        }
        let i = self.t.partition_point(|&s| s < t);
        i.min(self.t.len() - 1)
    }
}

/// The settings with every node set to the static torques of its pose and
/// passive selection (the Initialize button), for their model.
pub fn initialize(settings: &Settings) -> Result<Settings, String> {
    statics::initialize(&settings.model(), settings).map_err(|e| e.to_string())
}

/// A simulation that failed: why, and the motion up to the failure when
/// there is one to show (as `jumper simulate`'s PARTIAL RUN).
#[derive(Debug, Clone)]
pub struct Failed {
    pub message: String,
    pub partial: Option<Box<Run>>,
}

impl Failed {
    fn message(message: impl Into<String>) -> Self {
        Failed {
            message: message.into(),
            partial: None,
        }
    }
}

/// Simulates `settings` (with their model) and builds the plot data.
pub fn simulate(settings: &Settings) -> Result<Run, Failed> {
    // The duration is checked with the rest of the settings (`Jumper::new`:
    // positive, at most `settings::MAX_DURATION_S`).
    let start = Instant::now();
    let jumper = Jumper::new(settings).map_err(|e| Failed::message(e.to_string()))?;
    let options = SimOptions {
        max_steps: MAX_STEPS,
        ..SimOptions::default()
    };
    match simulate_jumper(&jumper, &options) {
        Ok(result) => Ok(build_run(settings.clone(), result, start.elapsed())),
        Err(e) => {
            // A huge torque fails as a step size or a state: name the node.
            let mut message = match envelope::likely_cause(settings, &e) {
                Some(cause) => format!("{e}; {cause}"),
                None => e.to_string(),
            };
            if matches!(
                e.kind,
                SimErrorKind::Integration(FailureKind::TooManySteps { .. })
            ) {
                message.push_str(&format!(
                    " (the simulator stops at {MAX_STEPS} steps to stay responsive; \
                     `jumper simulate` goes on)"
                ));
            }
            let partial = e
                .partial
                .filter(|p| p.samples.len() >= 2)
                .map(|p| Box::new(build_run(settings.clone(), *p, start.elapsed())));
            Err(Failed { message, partial })
        }
    }
}

fn build_run(settings: Settings, result: SimResult, elapsed: Duration) -> Run {
    let n = result.samples.len();
    let mut plots = PlotData::default();
    for a in plots.angles.iter_mut() {
        a.reserve(n);
    }
    plots.normal_force.reserve(n);
    plots.tangential_force.reserve(n);
    plots.height.reserve(n);
    let (envelopes, tolerance) = envelope::of_settings(&settings);
    plots.envelope_tolerance = tolerance;
    let excursions = envelopes.excursions(&result.samples, tolerance);
    plots.activations = result
        .model_series
        .as_ref()
        .and_then(crate::activation::activations_of)
        .map(|(ext, flex)| {
            std::array::from_fn(|k| {
                let (j, flexor) = (k % 4, k >= 4);
                let (a, sign) = if flexor {
                    (&flex[j], -1.0)
                } else {
                    (&ext[j], 1.0)
                };
                result
                    .samples
                    .iter()
                    .zip(a)
                    .map(|(s, &v)| PlotPoint::new(s.t, sign * v))
                    .collect()
            })
        });
    let mut t = Vec::with_capacity(n);
    let mut q = Vec::with_capacity(n);
    let mut points = Vec::with_capacity(n);
    let mut com = Vec::with_capacity(n);
    for s in &result.samples {
        for (j, a) in plots.angles.iter_mut().enumerate() {
            a.push(PlotPoint::new(s.t, s.q[j].to_degrees()));
        }
        plots.normal_force.push(PlotPoint::new(s.t, s.normal_force));
        plots
            .tangential_force
            .push(PlotPoint::new(s.t, s.tangential_force));
        plots.height.push(PlotPoint::new(s.t, s.com[1]));
        for (j, band) in plots.envelope.iter_mut().enumerate() {
            let (min, max) = envelopes.limits(j, s.u[j]);
            band.min.push([s.t, min]);
            band.max.push([s.t, max]);
        }
        t.push(s.t);
        q.push(s.q);
        points.push(s.points);
        com.push(s.com);
    }
    Run {
        stale_hold: statics::static_hold_is_stale(&settings),
        beyond_peak: envelope::nodes_beyond_peak(&settings),
        settings,
        t,
        q,
        points,
        com,
        summary: result.summary,
        excursions,
        plots,
        elapsed,
    }
}
