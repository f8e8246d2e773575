//! How accurate is the summary at a given tolerance? For each example jump
//! (`examples/settings/task*.toml`), the summary errors of runs at several
//! `rtol` (with `atol = ratio * rtol`) against an `rtol = 1e-12` run, with
//! the measure of `tests/simulate.rs` (`default_tolerances_are_accurate_to_1e_6`):
//! relative, forces relative to body weight, take-off time absolute.
//!
//! ```sh
//! cargo run --release -p jumper --example tolerance_study -- [radau|bdf|dopri] [rtol,rtol,...] [ratio]
//! ```
//!
//! Also prints where the toe angle changes sign in the tight run (the ground
//! torque's kink at q1 = 0, when the ground torque is on).

use jumper::settings::Settings;
use jumper::simulate::{Integrator, Jumper, SimOptions, SimResult, simulate_jumper};

const EXAMPLES: [&str; 5] = [
    "task1-no-passive",
    "task3-ground",
    "task5-ligament",
    "task7-ground-ligament",
    "task9-knee-hip-only",
];

/// `(name, error)` of every summary number the accuracy test compares.
fn errors(a: &SimResult, reference: &SimResult) -> Vec<(&'static str, f64)> {
    let (x, y) = (&a.summary, &reference.summary);
    let bw = x.body_weight;
    let rel = |p: f64, q: f64, scale: f64| (p - q).abs() / scale.max(p.abs()).max(q.abs());
    let mut e = vec![
        ("H", rel(x.max_jump_height, y.max_jump_height, 0.0)),
        ("Hf", rel(x.final_height, y.final_height, 0.0)),
        (
            "Hdot",
            rel(x.final_vertical_velocity, y.final_vertical_velocity, 0.0),
        ),
        ("FNf", rel(x.final_normal_force, y.final_normal_force, bw)),
        (
            "FTf",
            rel(x.final_tangential_force, y.final_tangential_force, bw),
        ),
        ("FNmin", rel(x.min_normal_force, y.min_normal_force, bw)),
        ("FNmax", rel(x.max_normal_force, y.max_normal_force, bw)),
    ];
    if let (Some(p), Some(q)) = (x.normal_force_zero_time, y.normal_force_zero_time) {
        e.push(("takeoff", (p - q).abs()));
    }
    e
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let integrator: Integrator = match args.first() {
        Some(s) => s.parse()?,
        None => Integrator::Radau,
    };
    let rtols: Vec<f64> = match args.get(1) {
        Some(s) => s.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => vec![1e-8, 2e-8, 3e-8, 1e-7, 3e-7, 1e-6],
    };
    let ratio: f64 = match args.get(2) {
        Some(s) => s.parse()?,
        None => 0.1,
    };
    for name in EXAMPLES {
        let path = format!(
            "{}/examples/settings/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let jumper = Jumper::new(&Settings::load(&path)?)?;
        let tight = SimOptions {
            rtol: 1e-12,
            atol: 1e-13,
            ..SimOptions::default()
        };
        let reference = simulate_jumper(&jumper, &tight)?;
        let kinks: Vec<f64> = reference
            .samples
            .windows(2)
            .filter(|w| (w[0].q[0] > 0.0) != (w[1].q[0] > 0.0))
            .map(|w| w[1].t)
            .collect();
        println!(
            "{name}: reference {} f evals; toe angle changes sign near t = {kinks:?}",
            reference.stats.rhs_evals
        );
        for &rtol in &rtols {
            let options = SimOptions {
                integrator,
                rtol,
                atol: ratio * rtol,
                ..SimOptions::default()
            };
            let r = simulate_jumper(&jumper, &options)?;
            let e = errors(&r, &reference);
            let (worst, value) = e
                .iter()
                .fold(("", 0.0), |w, &(n, x)| if x > w.1 { (n, x) } else { w });
            let all: Vec<String> = e.iter().map(|(n, x)| format!("{n} {x:.1e}")).collect();
            println!(
                "  rtol {rtol:.0e}: {:5} f, {:4} steps, worst {worst} {value:.2e} | {}",
                r.stats.rhs_evals,
                r.stats.accepted_steps,
                all.join(" ")
            );
        }
    }
    Ok(())
}
