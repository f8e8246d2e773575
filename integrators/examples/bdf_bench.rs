//! BDF benchmark: `cargo run --release -p integrators --example bdf_bench`.
//!
//! Solves each ODE of the IVP test set at rtol = 1e-6 (the test set's suggested
//! atol) with [`integrators::Bdf`] driven step by step, and prints the median
//! wall time over many repetitions, the work counters and the digits at t_end
//! next to diffsol 0.19 BDF's numbers measured on this machine
//! (`shared/reference/integrators.md`).
//!
//! Measured here in session 2, with the error biases of then (CVODE's 6/6/10;
//! since session 3 they are 10/10/16.7: steps, f and digits per problem are
//! in BENCHMARKS.md, e.g. vdpolm 1431 steps, 2255 f, scd 5.52), 2 shared
//! cores, other builds running, load ~10, rtol = 1e-6,
//! analytic Jacobians, `Const<N>` states, median of three interleaved runs;
//! diffsol's row from integrators.md (measured on a quieter machine):
//!
//! | problem | median | steps | rej | f | J | LU | digits | diffsol 0.19 BDF |
//! |---|---|---|---|---|---|---|---|---|
//! | rober [0, 1e11] | 178 us | 960 | 0 | 1410 | 18 | 86 | mescd 7.42 | 198 us, 686 steps, 6.6 |
//! | vdpolm | 158 us | 1151 | 0 | 1994 | 28 | 152 | scd 4.95 | 262 us, 875 steps, 5.0 |
//! | vdpol | 264 us | 1871 | 0 | 3335 | 36 | 210 | scd 5.77 | 354 us, 5.0 |
//! | hires | 207 us | 610 | 0 | 1025 | 11 | 71 | scd 5.42 | 232 us, 371 steps, 5.1 |
//! | orego | 417 us | 2159 | 0 | 3875 | 55 | 238 | scd 5.27 | 533 us, 4.6 |
//! | rober [0, 1e5] | 95 us | 516 | 0 | 831 | 10 | 53 | mescd 6.43 | - |
//! | e5 | 340 us | 1849 | 0 | 3007 | 35 | 181 | mescd 9.29 | - |
//! | rober, `Dyn` | 334 us | 960 | 0 | 1410 | 18 | 86 | mescd 7.42 | - |
//!
//! `BDF_WP=1` prints a work-precision table instead (rtol = 1e-3 .. 1e-10,
//! atol scaled with rtol from the suggested pair). The other `BDF_*` variables
//! override [`BdfConfig`] fields for tuning experiments (see `main`).

use std::time::Instant;

use integrators::bdf::BdfConfig;
use integrators::{Bdf, Options, Stats, Stepper};
use nalgebra::{Const, SVector};

use integrators::testset::{self, Spec};

/// Diagnostics on stderr (read once: `getenv` per step would dominate the timing).
static TRACE: std::sync::LazyLock<bool> =
    std::sync::LazyLock::new(|| std::env::var("BDF_TRACE").is_ok());
static VERBOSE: std::sync::LazyLock<bool> =
    std::sync::LazyLock::new(|| std::env::var("BDF_VERBOSE").is_ok());

fn solve<const N: usize, P: integrators::OdeProblem<Const<N>>>(
    problem: &mut P,
    spec: &Spec<N>,
    rtol: f64,
    config: &BdfConfig,
) -> (SVector<f64, N>, Stats) {
    let scale = std::env::var("BDF_TOLSCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let options = Options::with_tol(rtol * scale, spec.atol * scale);
    let mut bdf = Bdf::with_config(
        problem,
        spec.t0,
        SVector::from(spec.y0),
        spec.t_end,
        &options,
        config.clone(),
    )
    .expect("valid problem");
    while bdf.t() != spec.t_end {
        let r = bdf.step(problem);
        if *TRACE {
            eprintln!(
                "t {:.6e} h {:.3e} k {} rej {:?} {:?} y {:?}",
                bdf.t(),
                bdf.h_abs(),
                bdf.order(),
                bdf.rejections(),
                r,
                bdf.y().as_slice()
            );
        }
        r.expect("solve succeeds");
    }
    if *VERBOSE {
        eprintln!(
            "{} rtol {rtol:e}: rejections (newton, error) = {:?}",
            spec.id,
            bdf.rejections()
        );
        let rel: Vec<f64> = bdf
            .y()
            .iter()
            .zip(&spec.reference)
            .map(|(y, r)| (y - r) / r)
            .collect();
        eprintln!("  relative errors {rel:?}, order {}", bdf.order());
    }
    (*bdf.y(), *bdf.stats())
}

fn bench<const N: usize, P: integrators::OdeProblem<Const<N>> + Clone>(
    (problem, spec_value): (P, Spec<N>),
    diffsol: &str,
    config: &BdfConfig,
) {
    let spec = &spec_value;
    let rtol = std::env::var("BDF_RTOL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1e-6);
    let (y, stats) = solve(&mut problem.clone(), spec, rtol, config);
    let digits = spec.digits(y.as_slice(), rtol, spec.atol);
    // Repeat for about 0.3 s, at least 11 times.
    let start = Instant::now();
    let mut one = problem.clone();
    solve(&mut one, spec, rtol, config);
    let once = start.elapsed().as_secs_f64();
    let budget = std::env::var("BDF_BUDGET")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.3);
    let reps = ((budget / once) as usize).clamp(11, 20_000);
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let mut p = problem.clone();
        let t0 = Instant::now();
        let out = solve(&mut p, spec, rtol, config);
        times.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(out);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = times[reps / 2];
    let fastest = times[0];
    println!(
        "| {:<9} | {:>8.1} us | {:>8.1} us | {:>5} | {:>3} | {:>6} | {:>4} | {:>4} | {:>6} | {:>5.2} | {} |",
        spec.id,
        median * 1e6,
        fastest * 1e6,
        stats.accepted_steps,
        stats.rejected_steps,
        stats.rhs_evals,
        stats.jacobian_evals,
        stats.lu_decompositions,
        stats.newton_iterations,
        digits,
        diffsol,
    );
}

/// Work-precision rows: rtol from 1e-3 to 1e-10, atol in the suggested ratio.
fn work_precision<const N: usize, P: integrators::OdeProblem<Const<N>> + Clone>(
    (problem, spec): (P, Spec<N>),
    config: &BdfConfig,
) {
    for e in 3..=10 {
        let rtol = 10f64.powi(-e);
        let atol = spec.atol * rtol / spec.rtol;
        let run = || {
            let mut p = problem.clone();
            let options = Options::with_tol(rtol, atol);
            let y0 = SVector::from(spec.y0);
            let mut bdf =
                Bdf::with_config(&mut p, spec.t0, y0, spec.t_end, &options, config.clone())
                    .expect("valid problem");
            while bdf.t() != spec.t_end {
                if bdf.step(&mut p).is_err() {
                    return None;
                }
            }
            Some((*bdf.y(), *bdf.stats()))
        };
        let Some((y, stats)) = run() else {
            println!("| {:<9} | {rtol:.0e} | failed |", spec.id);
            continue;
        };
        let mut times: Vec<f64> = (0..11)
            .map(|_| {
                let t0 = Instant::now();
                std::hint::black_box(run());
                t0.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "| {:<9} | {rtol:.0e} | {:>9.1} us | {:>6} | {:>7} | {:>4} | {:>5.2} |",
            spec.id,
            times[5] * 1e6,
            stats.accepted_steps,
            stats.rhs_evals,
            stats.lu_decompositions,
            spec.digits(y.as_slice(), rtol, atol),
        );
    }
}

/// Robertson on the dynamically sized path (`Dyn`), for the cost of `DVector` storage.
#[derive(Clone)]
struct RobertsonDyn;

impl integrators::OdeProblem<nalgebra::Dyn> for RobertsonDyn {
    fn dim(&self) -> nalgebra::Dyn {
        nalgebra::Dyn(3)
    }
    fn rhs(&mut self, _t: f64, y: &nalgebra::DVector<f64>, dy: &mut nalgebra::DVector<f64>) {
        dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        dy[2] = 3e7 * y[1] * y[1];
        dy[1] = -dy[0] - dy[2];
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &nalgebra::DVector<f64>,
        j: &mut nalgebra::DMatrix<f64>,
    ) -> bool {
        j[(0, 0)] = -0.04;
        j[(0, 1)] = 1e4 * y[2];
        j[(0, 2)] = 1e4 * y[1];
        j[(2, 0)] = 0.0;
        j[(2, 1)] = 6e7 * y[1];
        j[(2, 2)] = 0.0;
        for c in 0..3 {
            j[(1, c)] = -j[(0, c)] - j[(2, c)];
        }
        true
    }
}

fn bench_dyn(config: &BdfConfig) {
    let (_, spec) = testset::rober();
    let options = Options::with_tol(1e-6, spec.atol);
    let run = || {
        let mut p = RobertsonDyn;
        let y0 = nalgebra::DVector::from_column_slice(&spec.y0);
        let mut bdf = Bdf::with_config(&mut p, spec.t0, y0, spec.t_end, &options, config.clone())
            .expect("valid problem");
        while bdf.t() != spec.t_end {
            bdf.step(&mut p).expect("solve succeeds");
        }
        (bdf.y().clone(), *bdf.stats())
    };
    let (y, stats) = run();
    let mut times: Vec<f64> = (0..201)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(run());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "| rober Dyn | {:>8.1} us | {:>8.1} us | {:>5} | {:>3} | {:>6} | {:>4} | {:>4} | {:>6} | {:>5.2} | - |",
        times[100] * 1e6,
        times[0] * 1e6,
        stats.accepted_steps,
        stats.rejected_steps,
        stats.rhs_evals,
        stats.jacobian_evals,
        stats.lu_decompositions,
        stats.newton_iterations,
        spec.digits(y.as_slice(), 1e-6, spec.atol),
    );
}

fn main() {
    // Tuning knobs for experiments: BDF_NEWTON_TOL, BDF_MAXITER, BDF_THRESH.
    let mut config = BdfConfig::default();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("BDF_NEWTON_TOL") {
        config.newton_tol_coef = v;
    }
    if let Some(v) = env("BDF_MAXITER") {
        config.newton_max_iter = v as usize;
    }
    if let Some(v) = env("BDF_THRESH") {
        config.step_change_threshold = v;
    }
    if let Some(v) = env("BDF_MAXFAC") {
        config.max_factor = v;
    }
    if let Some(v) = env("BDF_MINFAC") {
        config.min_factor = v;
    }
    if let Some(v) = env("BDF_BIAS") {
        config.error_bias = [v, v, v * 10.0 / 6.0];
    }
    if let Some(v) = env("BDF_ORDER1") {
        config.error_failures_before_order_one = v as usize;
    }
    if let Some(v) = env("BDF_SHRINK") {
        config.step_shrink_threshold = v;
    }
    if let Some(v) = env("BDF_ALWAYS") {
        config.always_change_order = v != 0.0;
    }
    if let Some(v) = env("BDF_DECAY") {
        config.newton_rate_decay = v;
    }
    if let Some(v) = env("BDF_SHRINKALWAYS") {
        config.shrink_every_step = v != 0.0;
    }
    if let Some(v) = env("BDF_NONNEG") {
        config.non_negative = v != 0.0;
    }
    if let Some(v) = env("BDF_DROP") {
        config.order_drop_on_failure = v != 0.0;
    }
    if let Some(v) = env("BDF_MAXORDER") {
        config.max_order = v as usize;
    }
    if let Some(v) = env("BDF_DGMAX") {
        config.max_gamma_change = v;
    }
    if let Some(v) = env("BDF_MSBP") {
        config.lu_refresh_steps = v as usize;
    }
    if let Some(v) = env("BDF_MSBJ") {
        config.jac_refresh_steps = v as usize;
    }
    if env("BDF_PLAIN").is_some() {
        config.kappa = [0.0; 6];
    }
    if env("BDF_NDF").is_some() {
        config.kappa = integrators::bdf::NDF_KAPPA;
    }
    if let Some(v) = env("BDF_FAILFAC") {
        config.newton_fail_factor = v;
    }
    let only = std::env::var("BDF_ONLY").ok();
    let run = |id: &str| only.as_deref().is_none_or(|o| o == id);
    if std::env::var("BDF_WP").is_ok() {
        println!("| problem | rtol | median | steps | f evals | LU | digits |");
        println!("|---|---|---|---|---|---|---|");
        work_precision(testset::rober(), &config);
        work_precision(testset::rober1e5(), &config);
        work_precision(testset::vdpolm(), &config);
        work_precision(testset::vdpol(), &config);
        work_precision(testset::hires(), &config);
        work_precision(testset::orego(), &config);
        work_precision(testset::e5(), &config);
        return;
    }
    println!(
        "| problem | median | min | steps | rej | f evals | jac | LU | newton | digits | diffsol 0.19 BDF |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    if run("rober") {
        bench(testset::rober(), "198 us, 686 steps, mescd 6.6", &config);
    }
    if run("rober1e5") {
        bench(testset::rober1e5(), "-", &config);
    }
    if run("vdpolm") {
        bench(testset::vdpolm(), "262 us, 875 steps, scd 5.0", &config);
    }
    if run("vdpol") {
        bench(testset::vdpol(), "354 us, scd 5.0", &config);
    }
    if run("hires") {
        bench(testset::hires(), "232 us, 371 steps, scd 5.1", &config);
    }
    if run("orego") {
        bench(testset::orego(), "533 us, scd 4.6", &config);
    }
    if run("e5") {
        bench(testset::e5(), "-", &config);
    }
    if run("rober-dyn") {
        bench_dyn(&config);
    }
}
