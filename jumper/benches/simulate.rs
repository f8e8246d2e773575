//! One 0.5 s simulation of the default statically initialized squat with a
//! push-off (examples/settings/task7-ground-ligament.toml: both passive
//! torques on), default tolerances, Radau: target at most 100 us median.
//! Run: `cargo bench -p jumper --bench simulate`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use jumper::settings::Settings;
use jumper::simulate::{Integrator, Jumper, SimOptions, simulate_jumper};

fn settings(name: &str) -> Settings {
    let path = format!(
        "{}/examples/settings/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Settings::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let jumper = Jumper::new(&settings("task7-ground-ligament")).unwrap_or_else(|e| panic!("{e}"));
    for integrator in Integrator::ALL {
        let options = SimOptions {
            integrator,
            ..SimOptions::default()
        };
        let r = simulate_jumper(&jumper, &options).unwrap_or_else(|e| panic!("{e}"));
        eprintln!(
            "{integrator}: {:?}; max_jump_height {:.6} m, {} samples",
            r.stats,
            r.summary.max_jump_height,
            r.samples.len()
        );
        c.bench_function(
            &format!("simulate 0.5 s, ground + ligament, {integrator}, 1 ms output"),
            |b| b.iter(|| simulate_jumper(black_box(&jumper), black_box(&options))),
        );
    }
    // Summary-only cost: the same integration with a coarse output grid.
    let coarse = SimOptions {
        output_step: 0.5,
        ..SimOptions::default()
    };
    c.bench_function(
        "simulate 0.5 s, ground + ligament, radau, end point only",
        |b| b.iter(|| simulate_jumper(black_box(&jumper), black_box(&coarse))),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
