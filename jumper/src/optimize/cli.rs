//! `jumper optimize`: the command line of the optimizer.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use super::{OptimizeResult, OptimizeSettings, Optimizer, PhaseReport, StopReason, Violations};
use crate::settings::Settings;
use crate::summary::Summary;

/// Exit code of unusable input (as `jumper simulate`).
const EXIT_USAGE: u8 = 2;
/// Exit code when the best candidate found violates a constraint (the file
/// is still written).
pub const EXIT_INFEASIBLE: u8 = 3;

/// Shortest time between two saves of the best-so-far during a run: a
/// save is a few milliseconds (TOML, fsync, rename), so at most a fraction
/// of a percent of the run, and an interrupted run loses at most this much.
const SAVE_INTERVAL: Duration = Duration::from_secs(2);

/// Exit status where a signal cannot be re-raised (128 + SIGINT).
#[cfg(not(unix))]
const EXIT_INTERRUPTED: i32 = 130;

/// `jumper optimize`.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// The settings file to start from (its optional [optimize] table sets
    /// the problem; its nodes are the initial guess).
    // clap prints this doc as `--help`, where `[optimize]` is the TOML
    // table's name; rustdoc would read it as a link.
    #[allow(rustdoc::broken_intra_doc_links)]
    #[arg(long, short = 's', value_name = "FILE")]
    pub settings: PathBuf,
    /// Where to write the best settings (atomically). Default: FILE's name
    /// with `.optimized.toml`, next to it; the input is overwritten only if
    /// named here.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Wall-time budget in seconds (default: the file's
    /// optimize.budget_seconds, 30).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub budget: Option<f64>,
    /// Evaluation budget, at least 1 (reproducible runs); default the
    /// file's optimize.max_evaluations, where 0 means none. A run may
    /// overshoot by one batch of derivative evaluations (about one per
    /// free node, and a start's first batch: up to about 60).
    #[arg(long, value_name = "N", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub evaluations: Option<usize>,
    /// Seed of the random streams of CMA-ES (`method = "cmaes"`; default
    /// the file's optimize.seed, 1). The default SQP method draws nothing:
    /// it gives the same result for every seed.
    #[arg(long)]
    pub seed: Option<u32>,
    /// Only the knee and hip curves free (the lab's task 9), overriding
    /// optimize.free_curves; the best file saved records it.
    #[arg(long)]
    pub knee_hip_only: bool,
}

/// The JSON summary of `jumper optimize --json`.
#[derive(Serialize)]
struct JsonReport<'a> {
    settings: String,
    output: String,
    /// How the run searched ([`super::OptimizeSettings::describe_method`]).
    method: String,
    /// The curves the run could change (the others were locked).
    free_curves: &'a [String],
    /// The file's `[model]` overrides (empty: the model file's parameters).
    model: &'a std::collections::BTreeMap<String, f64>,
    /// The file's `[activation]` table, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    activation: Option<&'a crate::activation::ActivationSettings>,
    max_jump_height: f64,
    final_normal_force: f64,
    final_tangential_force: f64,
    min_normal_force: f64,
    max_normal_force: f64,
    normal_force_zero_time: Option<f64>,
    feasible: bool,
    violation: f64,
    violations: &'a Violations,
    search_height: f64,
    search_violation: f64,
    evaluations: usize,
    seconds: f64,
    stop_reason: StopReason,
    converged: bool,
    phases: &'a [PhaseReport],
    free_variables: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<&'a str>,
    summary: Option<&'a Summary>,
}

/// The default output path: `squat.toml` -> `squat.optimized.toml`.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "settings".into());
    input.with_file_name(format!("{stem}.optimized.toml"))
}

/// Runs `jumper optimize`.
pub fn run_optimize(args: &OptimizeArgs) -> ExitCode {
    let mut settings = match Settings::load(&args.settings) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, &e.to_string()),
    };
    if args.knee_hip_only {
        // Into the settings, not only the run: the best file saved keeps
        // the toe and ankle locked when it is optimized or edited again.
        settings
            .optimize
            .get_or_insert_with(Default::default)
            .free_curves = OptimizeSettings::knee_and_hip().free_curves;
    }
    let mut config = settings.optimize.clone().unwrap_or_default();
    if let Some(b) = args.budget {
        if !(b.is_finite() && b > 0.0) {
            return fail(
                EXIT_USAGE,
                &format!("--budget must be a positive number of seconds, got {b}"),
            );
        }
        config.budget_seconds = b;
    }
    if let Some(n) = args.evaluations {
        config.max_evaluations = n;
        if args.budget.is_none() {
            // An evaluation budget alone: no time limit to speak of.
            config.budget_seconds = 1e9;
        }
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    let optimizer = match Optimizer::with_config(&settings, config) {
        Ok(o) => o,
        Err(e) => return fail(EXIT_USAGE, &format!("{}: {e}", args.settings.display())),
    };
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.settings));
    // Before the budget is spent, not after it.
    let writable = crate::atomic::create_folder_of(&output)
        .and_then(|()| crate::atomic::check_writable(&output));
    if let Err(e) = writable {
        return fail(
            EXIT_USAGE,
            &format!(
                "{}: cannot write the best settings there: {e}",
                output.display()
            ),
        );
    }

    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_ctrl_c(&stop);
    let trace = std::env::var_os("JUMPER_OPTIMIZE_TRACE").is_some();
    let mut saver = Saver::new(&output, &args.settings);
    let result = optimizer.run(&stop, |p| {
        if let Err(e) = saver.offer(p.best) {
            bar.suspend(|| crate::print_err!("warning: {e}"));
        }
        if trace && p.generation % 10 == 0 {
            let v = &p.best.assessment.violations;
            crate::print_err!(
                "{:.2}s {} gen {} evals {} eps {:.3e} sigma {:.3e} | gen H {:.4} v {:.3} median v {:.3} | best H {:.4} v {:.4} [env {:.1} pull {:.1} fric {:.1} fN {:.1} fT {:.1} joint {:.2}]",
                p.seconds, p.phase, p.generation, p.evaluations, p.epsilon, p.sigma,
                p.generation_height, p.generation_violation, p.median_violation,
                p.best.assessment.height, p.best.assessment.violation,
                v.envelope, v.normal_force, v.friction, v.final_normal_force, v.final_tangential_force, v.joint_range
            );
        }
        bar.set_position((p.budget_fraction * 1000.0) as u64);
        let a = &p.best.assessment;
        bar.set_message(format!(
            "{} | best H {:.4} m, violation {:.3}{} | {} evals",
            p.phase,
            a.height,
            a.violation,
            if a.feasible() { "" } else { " (infeasible)" },
            p.evaluations
        ));
    });
    bar.finish_and_clear();

    if let Err(e) = result
        .best
        .settings
        .save_like(&output, Some(&args.settings))
    {
        let kept = if saver.saved_best.is_some() {
            format!(
                " (it holds the best found {:.0} s into the run)",
                saver.saved_at
            )
        } else {
            String::new()
        };
        return fail(EXIT_USAGE, &format!("{e}{kept}"));
    }
    let interrupted = stop.load(Ordering::Relaxed);
    if interrupted {
        crate::print_err!("interrupted: the best so far is saved");
    }
    let best = &result.best.assessment;
    if args.json {
        let s = best.summary.as_ref();
        let nan = f64::NAN;
        let report = JsonReport {
            settings: args.settings.display().to_string(),
            output: output.display().to_string(),
            method: optimizer.config().describe_method(),
            free_curves: &optimizer.config().free_curves,
            model: &result.best.settings.model,
            activation: result.best.settings.activation.as_ref(),
            max_jump_height: best.height,
            final_normal_force: s.map_or(nan, |s| s.final_normal_force),
            final_tangential_force: s.map_or(nan, |s| s.final_tangential_force),
            min_normal_force: s.map_or(nan, |s| s.min_normal_force),
            max_normal_force: s.map_or(nan, |s| s.max_normal_force),
            normal_force_zero_time: s.and_then(|s| s.normal_force_zero_time),
            feasible: best.feasible(),
            violation: best.violation,
            violations: &best.violations,
            search_height: best.search_height,
            search_violation: best.search_violation,
            evaluations: result.evaluations,
            seconds: result.seconds,
            stop_reason: result.stop,
            converged: result.converged,
            phases: &result.phases,
            free_variables: optimizer.problem().dim(),
            error: best.error.as_deref(),
            summary: s,
        };
        match serde_json::to_string_pretty(&report) {
            Ok(t) => crate::cli::print_out(&format!("{t}\n")),
            Err(e) => return fail(EXIT_USAGE, &format!("JSON: {e}")),
        }
    } else {
        crate::cli::print_out(&text_report(&output, optimizer.config(), &result));
    }
    if interrupted {
        // Saved and reported; now end as interrupted, so that a script
        // running this stops too.
        die_of_sigint();
    }
    if best.feasible() {
        ExitCode::SUCCESS
    } else {
        fail(
            EXIT_INFEASIBLE,
            &format!(
                "the best candidate violates a constraint (the violations above; their \
                 measure {:.4}, each excess over its tolerance with 10 N, 10 N m and 1 degree \
                 counting 1); written anyway to {}",
                best.violation,
                output.display()
            ),
        )
    }
}

fn text_report(output: &Path, config: &OptimizeSettings, r: &OptimizeResult) -> String {
    let a = &r.best.assessment;
    let v = &a.violations;
    let mut t = String::new();
    t.push_str(&format!("wrote {}\n", output.display()));
    t.push_str(&format!(
        "method               {}\n",
        config.describe_method()
    ));
    t.push_str(&format!(
        "free curves          {}\n",
        config.describe_free_curves()
    ));
    // The body optimized for, when it is not the model file's, and its
    // activation dynamics.
    for line in crate::cli::settings_lines(&r.best.settings) {
        t.push_str(&format!("{line}\n"));
    }
    t.push_str(&format!(
        "max jump height      {:.6} m ({})\n",
        a.height,
        if a.feasible() {
            "feasible"
        } else {
            "INFEASIBLE"
        }
    ));
    // A best whose own simulation failed (every candidate's did, or the
    // file's body cannot jump at all): the reason, not only NaN numbers.
    if let Some(e) = &a.error {
        t.push_str(&format!("simulation failed    {e}\n"));
    }
    if let Some(s) = &a.summary {
        t.push_str(&format!(
            "final forces         F_N {:.3} N, F_T {:.3} N\n\
             normal force         min {:.1} N, max {:.1} N ({:.2} body weights)\n",
            s.final_normal_force,
            s.final_tangential_force,
            s.min_normal_force,
            s.max_normal_force,
            s.max_normal_force / s.body_weight
        ));
    }
    t.push_str(&format!(
        "violations           envelope {:.3} N m, pull {:.3} N, friction {:.3} N, \
         final F_N {:.3} N, final F_T {:.3} N, joint range {:.4} deg\n",
        v.envelope,
        v.normal_force,
        v.friction,
        v.final_normal_force,
        v.final_tangential_force,
        v.joint_range
    ));
    t.push_str(&format!(
        "evaluations          {} in {:.1} s; stopped: {} ({})\n",
        r.evaluations,
        r.seconds,
        r.stop,
        r.stop.describe()
    ));
    for p in &r.phases {
        t.push_str(&format!(
            "  {:<9} {:>6} generations {:>8} evaluations {:>6.1} s  best feasible {}  stop {}  ({})\n",
            p.phase.to_string(),
            p.generations,
            p.evaluations,
            p.seconds,
            if p.best_feasible_height.is_finite() {
                format!("{:.4} m", p.best_feasible_height)
            } else {
                "none".to_string()
            },
            p.stop,
            p.how
        ));
    }
    t
}

/// Saves the best-so-far during a run, at most every [`SAVE_INTERVAL`],
/// so that an interrupted or crashed run leaves its best jump behind.
struct Saver<'a> {
    path: &'a Path,
    /// The input, whose layout a new output file takes.
    template: &'a Path,
    started: Instant,
    last: Option<Instant>,
    /// The height and violation of the best last saved (none yet: `None`).
    saved_best: Option<(f64, f64)>,
    /// Seconds into the run of the last save.
    saved_at: f64,
}

impl<'a> Saver<'a> {
    fn new(path: &'a Path, template: &'a Path) -> Self {
        Saver {
            path,
            template,
            started: Instant::now(),
            last: None,
            saved_best: None,
            saved_at: 0.0,
        }
    }

    /// Saves `best` if it is new and the last save is old enough.
    fn offer(&mut self, best: &super::Best) -> Result<(), crate::settings::SettingsError> {
        let a = &best.assessment;
        let key = (a.height, a.violation);
        let due = self.last.is_none_or(|t| t.elapsed() >= SAVE_INTERVAL);
        // Not the input itself: an older output stays until the run has
        // found something of its own.
        let found = best.phase != super::Phase::Initial;
        if !found || !due || self.saved_best == Some(key) || !a.height.is_finite() {
            return Ok(());
        }
        self.last = Some(Instant::now());
        best.settings.save_like(self.path, Some(self.template))?;
        self.saved_best = Some(key);
        self.saved_at = self.started.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The first Ctrl-C sets `stop` (the optimizer returns its best, which is
/// saved and reported as usual); a second one ends the process at once.
fn stop_on_ctrl_c(stop: &Arc<AtomicBool>) {
    let stop = Arc::clone(stop);
    // Fails only if a handler is already set (not in this binary); the run
    // then simply cannot be interrupted cleanly.
    let _ = ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::Relaxed) {
            die_of_sigint();
        }
    });
}

/// Ends the process as killed by SIGINT. A shell running it then knows it
/// was interrupted and stops too (an exit status, even 130, would tell it
/// the program handled the signal, and a script's loop would go on).
#[cfg(unix)]
fn die_of_sigint() -> ! {
    // SAFETY: `signal` and `raise` are async-signal-safe and take no
    // pointers; with the default action restored, raising SIGINT ends the
    // process.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
        libc::raise(libc::SIGINT);
    }
    // Not reached: the default action of SIGINT ends the process.
    std::process::exit(128 + libc::SIGINT)
}

#[cfg(not(unix))]
fn die_of_sigint() -> ! {
    std::process::exit(EXIT_INTERRUPTED)
}

fn fail(code: u8, message: &str) -> ExitCode {
    crate::print_err!("error: {message}");
    ExitCode::from(code)
}
