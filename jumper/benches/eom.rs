//! Evaluation time of the generated equations of motion (target: M, c, g
//! together in at most 60 ns; SymPy/PyDy-generated C of the same model with
//! gcc -O2 takes 62-79 ns here). Run: `cargo bench -p jumper --bench eom`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::SVector;
use std::hint::black_box;

use jumper::eom::Model;

fn bench(c: &mut Criterion) {
    let model = Model::default();
    let q = SVector::<f64, 4>::new(-0.05, 0.52, 1.40, 1.57);
    let u = SVector::<f64, 4>::new(-1.0, 2.0, -4.0, 3.0);
    c.bench_function("eom: M, c, g", |b| {
        b.iter(|| model.eom(black_box(&q), black_box(&u)))
    });
    c.bench_function("state_terms: M, c, g + com, J, Jdot u", |b| {
        b.iter(|| model.state_terms(black_box(&q), black_box(&u)))
    });
    c.bench_function("eom + solve for q'' (Cholesky)", |b| {
        b.iter(|| {
            let e = model.eom(black_box(&q), black_box(&u));
            let rhs = -(e.coriolis + e.gravity);
            e.mass_matrix.cholesky().map(|ch| ch.solve(&rhs))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
