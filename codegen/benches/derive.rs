//! Derivation time of the jumper model (target: under 5 ms; SymPy's
//! KanesMethod takes 0.3-0.5 s on this machine for the same chain).
//! Run: `cargo bench -p codegen --bench derive`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn jumper_model() -> model_dsl::Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../jumper/models/jumper.model");
    model_dsl::parse_file(std::path::Path::new(path)).expect("the jumper model parses")
}

fn bench(c: &mut Criterion) {
    let model = jumper_model();
    c.bench_function("jumper: derive (kinematics + Kane)", |b| {
        b.iter(|| codegen::derive(black_box(&model)).expect("derives"))
    });
    c.bench_function("jumper: derive + emit + format", |b| {
        b.iter(|| codegen::generate(black_box(&model)).expect("generates"))
    });
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../jumper/models/jumper.model"
    ))
    .expect("readable");
    c.bench_function("jumper: parse model file", |b| {
        b.iter(|| model_dsl::parse(black_box(&text), "jumper.model").expect("parses"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
