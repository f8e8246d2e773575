//! The `jumper` command line: a thin layer over the `jumper` library.

use std::path::Path;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use nalgebra::SVector;

use jumper::eom::{self, NQ};

#[derive(Parser)]
#[command(
    name = "jumper",
    version,
    about = "Simulation Lab #1: dynamic simulation of jumping",
    long_about = "Simulation Lab #1: dynamic simulation of jumping with a four-segment planar \
                  jumper (foot, shank, thigh, trunk) driven by four net joint torques.\n\n\
                  Pose angles (settings files, `init`) are in degrees; `eom`'s states and \
                  the CSV time series are in radians. Joint angles are relative and positive \
                  in flexion, torques positive in extension."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Print the equations of motion M(q) q'' + c(q, q') + g(q) = -T at a state.
    Eom {
        /// Joint angles q1..q4 (toe, ankle, knee, hip) in radians,
        /// comma-separated (default: the pose of --settings, else the lab's
        /// squat: toe 0, ankle 30, knee 80, hip 90 degrees).
        #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true, value_parser = number)]
        q: Option<Vec<f64>>,
        /// Joint speeds u1..u4 in rad/s, comma-separated (default all zero).
        #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true, value_parser = number)]
        u: Option<Vec<f64>>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Take the model parameters from this settings file's `[model]`
        /// table (default: the model file's), and the pose when --q is not
        /// given.
        #[arg(long, short = 's', value_name = "FILE")]
        settings: Option<std::path::PathBuf>,
    },
    /// Open the interactive simulator (the default when no command is given).
    Gui {
        /// A settings file to load at start.
        #[arg(long, short = 's', value_name = "FILE")]
        settings: Option<std::path::PathBuf>,
        /// Close the window by itself after N seconds (smoke test of the display).
        #[arg(long, value_name = "N", value_parser = parse_smoke_seconds)]
        smoke_seconds: Option<f64>,
    },
    /// Simulate a settings file over its duration and print the summary.
    #[command(
        after_help = "Exit status: 0 the simulation ran to its end (whatever its verdict); \
                            1 it failed part-way (the PARTIAL RUN report and files hold the \
                            motion up to the failure); 2 unusable input (a settings file or an \
                            option), or an output that cannot be written."
    )]
    Simulate(jumper::cli::SimulateArgs),
    /// Write a statically initialized settings file: every control node set
    /// to the torque that holds the pose still (the lab's Initialize button).
    Init(jumper::cli::InitArgs),
    /// Find the maximum-height jump: optimize the control nodes under the
    /// torque-velocity envelopes, ground-force and joint-range constraints
    /// (the file's optional [optimize] table sets the problem).
    #[command(
        after_help = "The best settings so far are saved to the output file every few \
                            seconds while the run improves on the input, and when it ends \
                            (budget, or Ctrl-C: the first stops the run, saves and reports, \
                            then the process ends as interrupted; a second quits at once).\n\n\
                            Exit status: 0 the best jump is feasible; 2 unusable input, or the \
                            output cannot be written; 3 the best candidate violates a \
                            constraint (it is written anyway)."
    )]
    Optimize(jumper::cli::OptimizeArgs),
}

/// One number of a comma-separated list, spaces around it allowed
/// (`--q "0, 0.5, 1, 1"`).
fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("{s:?} is not a number"))
}

/// A smoke test's seconds: finite, 0 to an hour.
fn parse_smoke_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=3600.0).contains(&v) => Ok(v),
        _ => Err(format!("{s} is not a number of seconds from 0 to 3600")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Eom {
            q,
            u,
            json,
            settings,
        }) => run_eom(q.as_deref(), u.as_deref(), json, settings.as_deref()),
        Some(Command::Simulate(args)) => jumper::cli::run_simulate(&args),
        Some(Command::Init(args)) => jumper::cli::run_init(&args),
        Some(Command::Optimize(args)) => jumper::cli::run_optimize(&args),
        Some(Command::Gui {
            settings,
            smoke_seconds,
        }) => run_gui(settings, smoke_seconds),
        None => run_gui(None, None),
    }
}

/// Opens the interactive simulator; without a display, says what to use instead.
#[cfg(feature = "gui")]
fn run_gui(settings: Option<std::path::PathBuf>, smoke_seconds: Option<f64>) -> ExitCode {
    let options = jumper::gui::GuiOptions {
        settings,
        smoke_seconds,
    };
    match jumper::gui::run(options) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            jumper::print_err!("error: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(not(feature = "gui"))]
fn run_gui(_settings: Option<std::path::PathBuf>, _smoke_seconds: Option<f64>) -> ExitCode {
    jumper::print_err!(
        "This jumper was built without the interactive simulator (feature `gui`).\n\
         Use the command line: jumper simulate --settings FILE (see jumper --help)."
    );
    ExitCode::from(2)
}

/// Parses a 4-vector argument, naming the flag in the error.
fn state_vector(values: &[f64], flag: &str) -> Result<SVector<f64, NQ>, String> {
    if values.len() != NQ {
        return Err(format!(
            "--{flag} needs {NQ} comma-separated numbers ({}), got {}",
            if flag == "u" {
                eom::SPEEDS.join(", ")
            } else {
                eom::COORDINATES.join(", ")
            },
            if values.is_empty() {
                "none".to_string()
            } else {
                values.len().to_string()
            }
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!("--{flag}: value {} is not a finite number", i + 1));
    }
    Ok(SVector::from_column_slice(values))
}

fn run_eom(q: Option<&[f64]>, u: Option<&[f64]>, json: bool, settings: Option<&Path>) -> ExitCode {
    let settings = match settings.map(jumper::settings::Settings::load) {
        None => jumper::settings::Settings::default(),
        Some(Ok(s)) => s,
        Some(Err(e)) => {
            jumper::print_err!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let model = settings.model();
    let pose = settings.pose.q0();
    let q = q.unwrap_or(&pose);
    let zero = [0.0; NQ];
    let parsed = state_vector(q, "q").and_then(|q| Ok((q, state_vector(u.unwrap_or(&zero), "u")?)));
    let (q, u) = match parsed {
        Ok(v) => v,
        Err(e) => {
            jumper::print_err!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(i) = q.iter().position(|x| x.abs() > std::f64::consts::TAU) {
        jumper::print_err!(
            "warning: --q value {} is {} rad ({} degrees): --q is in radians",
            i + 1,
            jumper::settings::readable(q[i]),
            jumper::settings::readable(q[i].to_degrees().round())
        );
    }
    let report = jumper::report::EomReport::at(&model, &q, &u);
    let overflowed = report.non_finite_terms();
    if !overflowed.is_empty() {
        jumper::print_err!(
            "warning: {} not finite at this state (the numbers overflow f64)",
            overflowed.join(", ")
        );
    }
    if json {
        jumper::cli::print_out(&format!("{}\n", report.to_json()));
    } else {
        jumper::cli::print_out(&report.to_text());
    }
    ExitCode::SUCCESS
}
