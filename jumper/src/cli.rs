//! The `simulate`, `init` and (re-exported) `optimize` subcommands of the `jumper` command line: the
//! argument definitions (clap) and what each command does, so the binary
//! stays a thin dispatcher.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;

use crate::activation::{ActivatedJumper, Activation};
use crate::atomic;
use crate::optimize::envelope::{self, Excursion, NodeBeyondPeak};
use crate::settings::{self, MAX_POSE_DEG, Pose, Settings};
use crate::simulate::{
    self, DEFAULT_ATOL, DEFAULT_OUTPUT_STEP, DEFAULT_RTOL, Integrator, IntegratorStats, Jumper,
    SimError, SimOptions, SimResult,
};
use crate::statics;
use crate::summary::{JOINT_RANGES, Summary, Verdict};

/// `jumper optimize` (issue 6) lives with the optimizer.
pub use crate::optimize::cli::{OptimizeArgs, run_optimize};

/// Exit code of a simulation that failed part-way (the partial results are
/// still reported and written).
pub const EXIT_SIMULATION_FAILED: u8 = 1;
/// Exit code of unusable input (a bad settings file or option).
pub const EXIT_USAGE: u8 = 2;

/// `jumper simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The settings file (TOML, format jumper-settings/1; `jumper init` writes one).
    #[arg(long, short = 's', value_name = "FILE")]
    pub settings: PathBuf,
    /// Print the summary as JSON, with the integrator statistics.
    #[arg(long)]
    pub json: bool,
    /// Write timeseries.csv, the three plots (PNG and SVG), the control
    /// torques with their nodes, a stick-figure filmstrip and the report
    /// (report.txt) into this directory (created if needed); with an
    /// `[activation]` table also the activations' plot, and the CSV adds each
    /// sample's excitations and activations. The CSV is in SI units, angles
    /// in radians (s, rad, rad/s, rad/s^2, N m, N, m, m/s).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Integration method: radau (Radau IIA order 5, for the stiff passive
    /// torques), bdf (variable-order BDF, like the lab's ode15s) or dopri
    /// (explicit Dormand-Prince 5(4)).
    #[arg(long, default_value_t = Integrator::Radau, value_parser = parse_integrator, value_name = "radau|bdf|dopri")]
    pub integrator: Integrator,
    /// Relative tolerance of the integrator [default: 1e-8].
    #[arg(long, default_value_t = DEFAULT_RTOL, hide_default_value = true, value_name = "X", allow_hyphen_values = true)]
    pub rtol: f64,
    /// Absolute tolerance of the integrator (rad, rad/s) [default: 1e-9].
    #[arg(long, default_value_t = DEFAULT_ATOL, hide_default_value = true, value_name = "X", allow_hyphen_values = true)]
    pub atol: f64,
    /// Output step of the time series (timeseries.csv, the plots), s. The
    /// report's extremes and checks are read at this step or 1 ms,
    /// whichever is finer, so a coarse step changes only the files.
    #[arg(long, default_value_t = DEFAULT_OUTPUT_STEP, value_name = "SECONDS", allow_hyphen_values = true)]
    pub step: f64,
    /// Run the simulation N times and report the median wall time per
    /// simulation (each repetition really integrates).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: Option<u32>,
}

fn parse_integrator(s: &str) -> Result<Integrator, String> {
    s.parse()
}

/// `NAME=VALUE` of `--param`; whether NAME is a parameter, and VALUE
/// usable for it, is the settings' check.
fn parse_param(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. m_trunk=65)"))?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{value}` is not a number"))?;
    Ok((name.trim().to_string(), value))
}

/// `jumper init`.
#[derive(Debug, Args)]
pub struct InitArgs {
    /// Start from this settings file instead of the lab's defaults: its
    /// pose, passive torques, duration, `[model]`, `[activation]` and
    /// `[optimize]` tables are kept (the flags given change them) and only
    /// the nodes are set to the static torques. With `-o` the same file it
    /// is re-initialized in place, its comments kept.
    #[arg(long, short = 's', value_name = "FILE")]
    pub settings: Option<PathBuf>,
    /// Initial ankle angle, degrees (positive in dorsiflexion; default 30,
    /// or the file's).
    #[arg(long, allow_hyphen_values = true)]
    pub ankle: Option<f64>,
    /// Initial knee angle, degrees (positive in flexion; default 80, or the
    /// file's).
    #[arg(long, allow_hyphen_values = true)]
    pub knee: Option<f64>,
    /// Initial hip angle, degrees (positive in flexion; default 90, or the
    /// file's).
    #[arg(long, allow_hyphen_values = true)]
    pub hip: Option<f64>,
    /// Switch the passive ground-contact torque on (without it or
    /// --no-ground, a file's switch stays as it is).
    #[arg(long, conflicts_with = "no_ground")]
    pub ground: bool,
    /// Switch a file's ground-contact torque off.
    #[arg(long)]
    pub no_ground: bool,
    /// Switch the passive ligament torques on (without it or
    /// --no-ligament, a file's switch stays as it is).
    #[arg(long, conflicts_with = "no_ligament")]
    pub ligament: bool,
    /// Switch a file's ligament torques off.
    #[arg(long)]
    pub no_ligament: bool,
    /// Override a model parameter (repeatable), written to the file's
    /// `[model]` table and used for the static torques: e.g. `--param
    /// m_trunk=65`. Names, units and defaults: jumper/models/jumper.model.
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parse_param)]
    pub params: Vec<(String, f64)>,
    /// Add an `[activation]` table with its defaults (seed Eq. 3: 20 ms
    /// rise, 200 ms fall, peaks from the envelopes): the curves become
    /// excitations. The static torques hold with it too, unless one exceeds
    /// its generator's maximum at rest (T0; a warning says so).
    #[arg(long, conflicts_with = "no_activation")]
    pub activation: bool,
    /// Drop a file's `[activation]` table: the curves are joint torques
    /// again.
    #[arg(long)]
    pub no_activation: bool,
    /// Write the settings to this file (atomically) instead of standard
    /// output. An existing file is replaced only with `--force`, or when it
    /// is the `--settings` file (re-initialized in place): its curves,
    /// perhaps hours of tuning, would become the static torques.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Replace an existing `-o` file.
    #[arg(long, requires = "output")]
    pub force: bool,
}

/// Whether `init -o path` may write `path`: it does not exist yet, is
/// empty, is the `--settings` file itself (re-initialized in place), or
/// `--force` says so. (A file that is no settings file is refused by the
/// save itself, [`Settings::save_like`], even with `--force`.)
fn may_replace(path: &Path, args: &InitArgs) -> bool {
    let same = |a: &Path, b: &Path| match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    args.force
        || !path.exists()
        || fs::metadata(path).is_ok_and(|m| m.len() == 0)
        || args.settings.as_deref().is_some_and(|s| same(s, path))
}

/// With an `[activation]` table, the static torques a generator cannot give
/// at rest (their settled activation saturates, so the pose does not hold;
/// [`ActivatedJumper::unheld_static_torques`]).
fn saturated_static_torques(settings: &Settings) -> Vec<String> {
    // A file `statics::initialize` just wrote builds; if not, the
    // simulation will say why.
    let Ok(jumper) = Jumper::new(settings) else {
        return Vec::new();
    };
    let Some(&Activation { dynamics, peaks }) = jumper.activation() else {
        return Vec::new();
    };
    let Ok(ode) = ActivatedJumper::new(&jumper, dynamics, peaks) else {
        return Vec::new();
    };
    ode.unheld_static_torques()
        .into_iter()
        .map(|u| {
            format!(
                "the static {} torque {:.1} N m exceeds its generator's maximum at rest \
                 ({:.1} N m): with activation dynamics the pose will not hold",
                settings::CURVES[u.joint],
                u.torque,
                u.maximum
            )
        })
        .collect()
}

/// A switch of `jumper init`: on by `--x`, off by `--no-x`, else as it was.
fn switch(on: bool, off: bool, was: bool) -> bool {
    (was || on) && !off
}

/// Runs `jumper init`.
pub fn run_init(args: &InitArgs) -> ExitCode {
    if let Some(path) = args.output.as_deref().filter(|p| !may_replace(p, args)) {
        return fail(
            EXIT_USAGE,
            &format!(
                "{0} exists: init would replace its curves by static torques. To re-initialize \
                 it keeping its pose, passive torques and comments: `jumper init --settings {0} \
                 -o {0}`; to replace it: add --force",
                path.display()
            ),
        );
    }
    let start = match &args.settings {
        Some(path) => match Settings::load(path) {
            Ok(s) => s,
            Err(e) => return fail(EXIT_USAGE, &e.to_string()),
        },
        None => Settings::default(),
    };
    let pose = Pose {
        ankle: args.ankle.unwrap_or(start.pose.ankle),
        knee: args.knee.unwrap_or(start.pose.knee),
        hip: args.hip.unwrap_or(start.pose.hip),
    };
    for (flag, deg) in pose.angles() {
        if !deg.is_finite() || deg.abs() > MAX_POSE_DEG {
            return fail(
                EXIT_USAGE,
                &format!(
                    "--{flag} {}: a joint angle is between -{MAX_POSE_DEG} and {MAX_POSE_DEG} degrees",
                    settings::readable(deg)
                ),
            );
        }
    }
    for w in pose_warnings(&pose) {
        crate::print_err!("warning: {w}");
    }
    let mut model = start.model.clone();
    model.extend(args.params.iter().cloned());
    let mut settings = Settings {
        pose,
        passive: settings::Passive {
            ground: switch(args.ground, args.no_ground, start.passive.ground),
            ligament: switch(args.ligament, args.no_ligament, start.passive.ligament),
            ..start.passive
        },
        model,
        activation: match (&start.activation, args.activation, args.no_activation) {
            (_, _, true) => None,
            (Some(a), _, false) => Some(*a),
            (None, on, false) => on.then(Default::default),
        },
        ..start
    };
    if let Err(e) = settings.validate() {
        // Name the flag: the settings' key is `model.NAME`.
        return fail(EXIT_USAGE, &format!("--param: {}", e.kind));
    }
    settings = match statics::initialize(&settings.model(), &settings) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, &e.to_string()),
    };
    for w in body_warnings(&settings.model())
        .into_iter()
        .chain(saturated_static_torques(&settings))
    {
        crate::print_err!("warning: {w}");
    }
    match &args.output {
        Some(path) => match atomic::create_folder_of(path)
            .map_err(|e| format!("{}: cannot make its folder: {e}", path.display()))
            .and_then(|()| {
                settings
                    .save_like(path, args.settings.as_ref())
                    .map_err(|e| e.to_string())
            }) {
            Ok(()) => {
                let [t, a, k, h] = [
                    settings.controls.toe[0],
                    settings.controls.ankle[0],
                    settings.controls.knee[0],
                    settings.controls.hip[0],
                ];
                crate::print_err!(
                    "wrote {}: static torques toe {t:.3}, ankle {a:.3}, knee {k:.3}, hip {h:.3} N m",
                    path.display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => fail(EXIT_USAGE, &e),
        },
        None => {
            print_out(&settings.to_toml_string());
            ExitCode::SUCCESS
        }
    }
}

/// A sentence for each pose angle outside its joint's anatomical range
/// ([`JOINT_RANGES`]): allowed (the lab may explore it), but the summary
/// will report the joint past its limit from t = 0.
fn pose_warnings(pose: &Pose) -> Vec<String> {
    pose.angles()
        .into_iter()
        .zip(&JOINT_RANGES[1..])
        .filter(|((_, deg), r)| *deg < r.extension_deg || *deg > r.flexion_deg)
        .map(|((joint, deg), r)| {
            format!(
                "the {joint} at {deg} degrees is outside its anatomical range ({} to {} degrees)",
                r.extension_deg, r.flexion_deg
            )
        })
        .collect()
}

/// Standing mass-centre height of a human body, m: a small child's to far
/// above the tallest adult's (the lab's subject: 1.07 m). Outside it a length was most
/// likely typed in another unit (45.8 for a 0.458 m shank gave 41 m).
const HUMAN_STANDING_COM_M: (f64, f64) = (0.3, 2.0);
/// Total mass of a human body, kg (the lab's subject: 82.3 kg); outside it
/// a mass was most likely typed in grams (`--param m_trunk=65000`).
const HUMAN_MASS_KG: (f64, f64) = (10.0, 400.0);

/// A sentence for a body no human has (the model file's parameters with
/// the settings' `[model]` values): allowed, but most likely a unit slip.
fn body_warnings(model: &crate::eom::Model) -> Vec<String> {
    let standing = model.com(&simulate::Joints::zeros()).y;
    let mass = model.total_mass();
    let mut w = Vec::new();
    let (lo, hi) = HUMAN_STANDING_COM_M;
    if !(lo..=hi).contains(&standing) {
        w.push(format!(
            "the body's mass centre stands {} m high (the lab's subject: 1.07 m; a human's \
             is within {lo}-{hi} m): is a length in the model file or [model] in another unit?",
            settings::readable(standing)
        ));
    }
    let (lo, hi) = HUMAN_MASS_KG;
    if !(lo..=hi).contains(&mass) {
        w.push(format!(
            "the body weighs {} kg (the lab's subject: 82.3 kg; a human within {lo}-{hi} kg): \
             is a mass in the model file or [model] in another unit?",
            settings::readable(mass)
        ));
    }
    w
}

/// The JSON report of `jumper simulate --json`: the summary's keys at the top
/// level, then the integrator statistics and timing.
#[derive(Serialize)]
struct JsonReport<'a> {
    settings: String,
    /// The file's `[model]` overrides (empty: the model file's parameters).
    model: &'a std::collections::BTreeMap<String, f64>,
    /// The file's `[activation]` table, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    activation: Option<&'a crate::activation::ActivationSettings>,
    #[serde(flatten)]
    summary: &'a Summary,
    integrator: &'a IntegratorStats,
    /// Each joint's largest excursion outside its torque-velocity envelope
    /// (empty: every torque a human could produce).
    envelope: &'a [Excursion],
    /// The checks of a realistic jump that failed, one sentence each
    /// ([`Summary::warnings`], then the envelope excursions, then the nodes
    /// beyond their joints' peaks); empty for a jump a body could make.
    warnings: Vec<String>,
    /// `jump`, `no_take_off`, `not_possible` or `partial`: the report's
    /// verdict line.
    verdict: Verdict,
    #[serde(skip_serializing_if = "Option::is_none")]
    timing: Option<Timing>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    files: Vec<String>,
}

#[derive(Serialize, Clone, Copy)]
struct Timing {
    repetitions: u32,
    median_seconds: f64,
    min_seconds: f64,
}

/// Runs `jumper simulate`.
pub fn run_simulate(args: &SimulateArgs) -> ExitCode {
    let settings = match Settings::load(&args.settings) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, &e.to_string()),
    };
    // The report reads its extremes and checks from the samples: at
    // `--step 0.25` it missed a pulling ground and a hyperextended knee.
    let report_step = args.step.min(DEFAULT_OUTPUT_STEP);
    let options = SimOptions {
        integrator: args.integrator,
        rtol: args.rtol,
        atol: args.atol,
        output_step: report_step,
        ..SimOptions::default()
    };
    // The options are the command line's, not the file's: no file name.
    // Checked with `--step` itself, which the files' run uses.
    let file_options = SimOptions {
        output_step: args.step,
        ..options.clone()
    };
    if let Err(e) = simulate::check_options(&file_options, settings.controls.duration) {
        return fail(
            EXIT_USAGE,
            &format!(
                "{e} (--rtol, --atol and --step, with {}'s controls.duration {} s)",
                args.settings.display(),
                settings.controls.duration
            ),
        );
    }
    let jumper = match Jumper::new(&settings) {
        Ok(j) => j,
        Err(e) => return fail(EXIT_USAGE, &format!("{}: {e}", args.settings.display())),
    };
    let (outcome, timing) = match args.repeat {
        Some(n) => {
            let (outcome, times) = repeat(&jumper, &options, n);
            (outcome, Some(timing_of(n, times)))
        }
        None => (simulate::simulate_jumper(&jumper, &options), None),
    };
    let (result, error): (SimResult, Option<SimError>) = match outcome {
        Ok(r) => (r, None),
        Err(e) => match e.partial.clone() {
            Some(p) => (*p, Some(e)),
            None => {
                let text = failure_text(&args.settings, &settings, &e);
                return fail(EXIT_USAGE, &text);
            }
        },
    };
    // A file that cannot be written does not cost the report: it is
    // printed with the files that were written, and the error after it.
    let mut files = Vec::new();
    let mut write_error = args.out.as_ref().and_then(|dir| {
        // A coarser time series is the same motion sampled at its own step
        // (Radau's steps do not depend on the output times); its failure
        // is the report's failure, with the part before it.
        if args.step <= report_step {
            return write_outputs(dir, &result, &settings, &mut files).err();
        }
        match simulate::simulate_jumper(&jumper, &file_options) {
            Ok(r) => write_outputs(dir, &r, &settings, &mut files).err(),
            Err(SimError {
                partial: Some(p), ..
            }) => write_outputs(dir, &p, &settings, &mut files).err(),
            Err(e) => Some(format!("the time series at --step {}: {e}", args.step)),
        }
    });
    let Assessment {
        excursions,
        warnings,
        verdict,
    } = assess(&args.settings, &settings, &result, error.is_some());
    let error_text = error
        .as_ref()
        .map(|e| failure_text(&args.settings, &settings, e));
    let text = |files: &[PathBuf]| {
        text_report(
            &args.settings,
            &settings_lines(&settings),
            &result,
            error.as_ref(),
            verdict,
            &warnings,
            timing,
            files,
        )
    };
    // With --out, the text report is `report.txt` too (the numbers beside
    // the figures, for a lab write-up), listed among the files it lists.
    if let (Some(dir), None) = (&args.out, &write_error) {
        let path = dir.join(REPORT_FILE);
        files.push(path.clone());
        if let Err(e) = atomic::write(&path, text(&files).as_bytes()) {
            files.pop();
            write_error = Some(format!("cannot write {}: {e}", path.display()));
        }
    }
    // The JSON's `error` holds a failed write too (after the simulation's).
    let json_error = match (&error_text, &write_error) {
        (Some(e), Some(w)) => Some(format!("{e}; {w}")),
        (e, w) => e.clone().or_else(|| w.clone()),
    };
    if args.json {
        let report = JsonReport {
            settings: args.settings.display().to_string(),
            model: &settings.model,
            activation: settings.activation.as_ref(),
            summary: &result.summary,
            integrator: &result.stats,
            envelope: &excursions,
            warnings,
            verdict,
            timing,
            error: json_error,
            files: files.iter().map(|p| p.display().to_string()).collect(),
        };
        match serde_json::to_string_pretty(&report) {
            Ok(s) => print_out(&format!("{s}\n")),
            Err(e) => return fail(EXIT_USAGE, &format!("JSON: {e}")),
        }
    } else {
        print_out(&text(&files));
    }
    match (error_text, write_error) {
        (Some(e), write_error) => {
            if let Some(w) = write_error {
                crate::print_err!("error: {w}");
            }
            fail(EXIT_SIMULATION_FAILED, &e)
        }
        (None, Some(w)) => fail(EXIT_USAGE, &w),
        (None, None) => ExitCode::SUCCESS,
    }
}

/// What the report says of a run beyond its summary.
struct Assessment {
    /// Where the actuator torques leave their envelopes.
    excursions: Vec<Excursion>,
    warnings: Vec<String>,
    verdict: Verdict,
}

/// The warnings and the verdict on `result`, a simulation of `settings`
/// (read from `path`) that stopped early if `partial`: a body in the wrong
/// units first (it explains the rest), then a stale static hold (the
/// likely cause of what follows), then the summary's checks and the
/// torques outside their envelopes (a warning, not a clamp: the jump is
/// simulated with the torques as given).
fn assess(path: &Path, settings: &Settings, result: &SimResult, partial: bool) -> Assessment {
    let excursions = envelope::check(settings, &result.samples);
    let beyond = envelope::nodes_beyond_peak(settings);
    let mut warnings = body_warnings(&settings.model());
    if statics::static_hold_is_stale(settings) {
        warnings.push(stale_hold_warning(path));
    }
    warnings.extend(jump_warnings(&result.summary, &excursions, &beyond));
    let verdict = Verdict::of(&result.summary, &excursions, &beyond, partial);
    Assessment {
        excursions,
        warnings,
        verdict,
    }
}

/// The lab's text report of `result`, a simulation of `settings` read
/// from `path` (`failure`: it stopped early, `result` being the part before
/// it): what `jumper simulate` prints, without the timing and the files,
/// for a run of any actuator model ([`crate::actuator::simulate_actuated`]).
/// The torque-velocity envelopes are checked against the run's actuator
/// torques, which a muscle model's own force-velocity curve may exceed.
pub fn lab_report(
    path: &Path,
    settings: &Settings,
    result: &SimResult,
    failure: Option<&SimError>,
) -> String {
    let a = assess(path, settings, result, failure.is_some());
    text_report(
        path,
        &settings_lines(settings),
        result,
        failure,
        a.verdict,
        &a.warnings,
        None,
        &[],
    )
}

/// What the report warns about: the summary's failed checks, then each
/// joint's excursion outside its torque-velocity envelope.
fn jump_warnings(
    summary: &Summary,
    excursions: &[Excursion],
    beyond: &[NodeBeyondPeak],
) -> Vec<String> {
    let mut w = summary.warnings();
    w.extend(excursions.iter().map(Excursion::describe));
    w.extend(beyond.iter().map(NodeBeyondPeak::describe));
    w
}

/// The warning for a file whose constant curves hold another pose, body or
/// passive selection ([`statics::static_hold_is_stale`]): an edited pose,
/// passive switch, model file or `[model]` table.
fn stale_hold_warning(path: &Path) -> String {
    format!(
        "every curve is a constant torque, but not the one that holds this pose with this \
         body and these passive torques, so the jumper does not start at rest (was the \
         [pose], a [passive] switch, the model file or [model] changed since the torques \
         were set?); `jumper init --settings {0} -o {0}` sets the static torques",
        path.display()
    )
}

/// A failed simulation's message, with the node that likely caused it
/// ([`envelope::likely_cause`]).
fn failure_text(path: &Path, settings: &Settings, e: &SimError) -> String {
    match envelope::likely_cause(settings, e) {
        Some(cause) => format!("{}: {e}; {cause}", path.display()),
        None => format!("{}: {e}", path.display()),
    }
}

/// The report's lines on what the file changes about the jumper: its
/// `[model]` overrides and its activation dynamics.
pub(crate) fn settings_lines(settings: &Settings) -> Vec<String> {
    let mut lines: Vec<String> = settings
        .model_changes()
        .into_iter()
        .map(|c| format!("model                {c}"))
        .collect();
    if let Some(a) = &settings.activation {
        lines.push(format!("activation           {}", a.describe()));
    }
    lines
}

#[allow(clippy::too_many_arguments)]
fn text_report(
    settings: &Path,
    settings_lines: &[String],
    result: &SimResult,
    failure: Option<&SimError>,
    verdict: Verdict,
    warnings: &[String],
    timing: Option<Timing>,
    files: &[PathBuf],
) -> String {
    let s = &result.stats;
    let mut text = format!("{}\n", settings.display());
    for line in settings_lines {
        text.push_str(&format!("{line}\n"));
    }
    if let Some(e) = failure {
        // The reason here too: the error line goes to stderr, which a
        // report redirected to a file leaves behind.
        text.push_str(&format!(
            "PARTIAL RUN          {e}; the numbers below are of the motion up to there\n"
        ));
    }
    text.push_str(&result.summary.to_text());
    for w in warnings {
        text.push_str(&format!("warning              {w}\n"));
    }
    text.push_str(&format!("verdict              {}\n", verdict.describe()));
    text.push_str(&format!(
        "integrator           {} (rtol {:e}, atol {:e}): {} steps ({} rejected), {} f evals, {} Jacobians, {} LU\n",
        s.integrator,
        s.rtol,
        s.atol,
        s.accepted_steps,
        s.rejected_steps,
        s.rhs_evals,
        s.jacobian_evals,
        s.lu_decompositions
    ));
    if let Some(t) = timing {
        text.push_str(&format!(
            "time per simulation  {:.1} us median, {:.1} us min over {} runs\n",
            t.median_seconds * 1e6,
            t.min_seconds * 1e6,
            t.repetitions
        ));
    }
    for f in files {
        text.push_str(&format!("wrote {}\n", f.display()));
    }
    text
}

/// Runs the simulation `n` times; returns the last outcome and every wall time.
fn repeat(
    jumper: &Jumper,
    options: &SimOptions,
    n: u32,
) -> (Result<SimResult, SimError>, Vec<Duration>) {
    let mut times = Vec::with_capacity(n as usize);
    let mut outcome = None;
    for _ in 0..n {
        let start = Instant::now();
        let r = std::hint::black_box(simulate::simulate_jumper(
            std::hint::black_box(jumper),
            options,
        ));
        times.push(start.elapsed());
        outcome = Some(r);
    }
    // n >= 1 (clap range), but stay total.
    let outcome = outcome.unwrap_or_else(|| simulate::simulate_jumper(jumper, options));
    (outcome, times)
}

fn timing_of(n: u32, mut times: Vec<Duration>) -> Timing {
    times.sort();
    let median = match times.len() {
        0 => Duration::ZERO,
        len if len % 2 == 1 => times[len / 2],
        len => (times[len / 2 - 1] + times[len / 2]) / 2,
    };
    Timing {
        repetitions: n,
        median_seconds: median.as_secs_f64(),
        min_seconds: times.first().copied().unwrap_or_default().as_secs_f64(),
    }
}

/// The text report's copy in the `--out` folder.
const REPORT_FILE: &str = "report.txt";

/// Writes `timeseries.csv` and the images (the plots of `result` and of
/// `settings`' control curves) into `dir`, adding each file written to
/// `files` (those before a failure stay listed).
fn write_outputs(
    dir: &Path,
    result: &SimResult,
    settings: &Settings,
    files: &mut Vec<PathBuf>,
) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!(
            "--out {}: is a file, not a directory",
            dir.display()
        ));
    }
    fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create output directory {}: {e}", dir.display()))?;
    let csv_path = dir.join("timeseries.csv");
    let mut csv = Vec::new();
    simulate::write_csv(result, &mut csv)
        .and_then(|()| atomic::write(&csv_path, &csv))
        .map_err(|e| format!("cannot write {}: {e}", csv_path.display()))?;
    files.push(csv_path);
    crate::plots::write_all(dir, result, &settings.controls, files)
}

/// Writes a report to standard output. A reader that closed the pipe
/// early (`jumper simulate --json | head`) is not an error.
pub fn print_out(text: &str) {
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush())
        && e.kind() != io::ErrorKind::BrokenPipe
    {
        crate::print_err!("error: cannot write to standard output: {e}");
    }
}

/// Writes a line to standard error. Unlike `eprintln!`, a closed pipe
/// (`jumper simulate ... 2>&1 | head`) is not a panic.
pub fn print_err(text: &str) {
    let _ = writeln!(io::stderr().lock(), "{text}");
}

/// `eprintln!` through [`print_err`].
#[macro_export]
macro_rules! print_err {
    ($($arg:tt)*) => {
        $crate::cli::print_err(&format!($($arg)*))
    };
}

fn fail(code: u8, message: &str) -> ExitCode {
    crate::print_err!("error: {message}");
    ExitCode::from(code)
}
