//! The emitted Rust code evaluates to the same numbers as the symbolic
//! equations it was emitted from: checks collection, hoisting, CSE and
//! emission (not the derivation, which `generated_vs_reference` checks
//! against an independent formulation).

use codegen::expr::Sym;
use nalgebra::SVector;
use proptest::prelude::*;

fn symbolic(
    path: &str,
) -> (
    model_dsl::Model,
    codegen::expr::ExprPool,
    codegen::kane::Equations,
) {
    let model = model_dsl::parse_file(std::path::Path::new(path)).expect("model parses");
    let (pool, eqs) = codegen::derive(&model).expect("model derives");
    (model, pool, eqs)
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * scale.max(1.0)
}

macro_rules! check_model {
    ($name:ident, $path:expr, $module:path, $n:expr) => {
        proptest! {
            #![proptest_config(ProptestConfig::with_cases(64))]
            #[test]
            fn $name(q in prop::array::uniform::<_, $n>(-3.0f64..3.0),
                     u in prop::array::uniform::<_, $n>(-10.0f64..10.0)) {
                use $module as generated;
                let (model, pool, eqs) = symbolic($path);
                let leaf = |s: Sym| match s {
                    Sym::Param(i) => model.parameters[i].default,
                    Sym::Q(i) => q[i],
                    Sym::U(i) => u[i],
                    _ => unreachable!("trig leaves are evaluated from their angles"),
                };
                let m = generated::Model::default();
                let qv = SVector::<f64, $n>::from(q);
                let uv = SVector::<f64, $n>::from(u);
                let e = m.eom(&qv, &uv);
                let scale = e.mass_matrix.norm() + e.coriolis.norm() + e.gravity.norm();
                for r in 0..$n {
                    for s in 0..$n {
                        let want = pool.eval(eqs.mass_matrix[r][s], &leaf);
                        prop_assert!(close(e.mass_matrix[(r, s)], want, scale), "M[{r}][{s}]");
                    }
                    prop_assert!(close(e.coriolis[r], pool.eval(eqs.coriolis[r], &leaf), scale));
                    prop_assert!(close(e.gravity[r], pool.eval(eqs.gravity[r], &leaf), scale));
                }
                let com = m.com(&qv);
                let j = m.com_jacobian(&qv);
                let jd = m.com_jdot_u(&qv, &uv);
                for a in 0..2 {
                    prop_assert!(close(com[a], pool.eval(eqs.com[a], &leaf), 1.0));
                    prop_assert!(close(jd[a], pool.eval(eqs.com_jdot_u[a], &leaf), 100.0));
                    for r in 0..$n {
                        prop_assert!(close(j[(a, r)], pool.eval(eqs.com_jacobian[a][r], &leaf), 1.0));
                    }
                }
                let pts = m.points(&qv);
                for (p, sym) in pts.iter().zip(&eqs.points) {
                    prop_assert!(close(p.x, pool.eval(sym[0], &leaf), 1.0));
                    prop_assert!(close(p.y, pool.eval(sym[1], &leaf), 1.0));
                }
                prop_assert!(close(m.total_mass(), pool.eval(eqs.total_mass, &leaf), 1.0));
            }
        }
    };
}

check_model!(
    jumper_emitted_matches_symbolic,
    concat!(env!("CARGO_MANIFEST_DIR"), "/../jumper/models/jumper.model"),
    jumper::eom,
    4
);
check_model!(
    double_pendulum_emitted_matches_symbolic,
    concat!(env!("CARGO_MANIFEST_DIR"), "/models/double_pendulum.model"),
    cross_checks::double_pendulum,
    2
);

/// The state_terms fast path agrees with the separate functions.
#[test]
fn state_terms_agree_with_separate_functions() {
    let m = jumper::eom::Model::default();
    let q = SVector::<f64, 4>::new(-0.1, 0.6, 1.2, 1.4);
    let u = SVector::<f64, 4>::new(1.0, -2.0, 3.0, -4.0);
    let st = m.state_terms(&q, &u);
    let e = m.eom(&q, &u);
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-13 * (1.0 + b.abs());
    assert!(
        st.eom
            .mass_matrix
            .iter()
            .zip(e.mass_matrix.iter())
            .all(|(a, b)| near(*a, *b))
    );
    assert!(
        st.eom
            .coriolis
            .iter()
            .zip(e.coriolis.iter())
            .all(|(a, b)| near(*a, *b))
    );
    assert!(
        st.eom
            .gravity
            .iter()
            .zip(e.gravity.iter())
            .all(|(a, b)| near(*a, *b))
    );
    let pairs = [
        (st.com, m.com(&q)),
        (st.com_velocity, m.com_velocity(&q, &u)),
        (st.com_jdot_u, m.com_jdot_u(&q, &u)),
    ];
    for (a, b) in pairs {
        assert!(near(a.x, b.x) && near(a.y, b.y));
    }
    let j = m.com_jacobian(&q);
    assert!(
        st.com_jacobian
            .iter()
            .zip(j.iter())
            .all(|(a, b)| near(*a, *b))
    );
}
