//! The generated jumper equations against values from an independent SymPy
//! KanesMethod derivation (see `tests/data/sympy_jumper_states.json` for how
//! they were produced): M, c, g, the mass centre and its Jacobian to 1e-12
//! relative.

use nalgebra::SVector;

fn vec_of(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn assert_close(what: &str, got: f64, want: f64, scale: f64) {
    assert!(
        (got - want).abs() <= 1e-12 * scale,
        "{what}: generated {got}, SymPy {want}"
    );
}

#[test]
fn generated_equations_match_sympy() {
    let text = include_str!("../data/sympy_jumper_states.json");
    let data: serde_json::Value = serde_json::from_str(text).expect("valid JSON");
    let model = jumper::eom::Model::default();
    let states = data["states"].as_array().expect("states");
    assert_eq!(states.len(), 2);
    for s in states {
        let q = SVector::<f64, 4>::from_vec(vec_of(&s["q"]));
        let u = SVector::<f64, 4>::from_vec(vec_of(&s["u"]));
        let e = model.eom(&q, &u);
        let m_scale = e.mass_matrix.norm();
        for (r, row) in s["mass_matrix"]
            .as_array()
            .expect("rows")
            .iter()
            .enumerate()
        {
            for (c, want) in vec_of(row).into_iter().enumerate() {
                assert_close(
                    &format!("M[{r}][{c}]"),
                    e.mass_matrix[(r, c)],
                    want,
                    m_scale,
                );
            }
        }
        let f_scale = e.coriolis.norm() + e.gravity.norm();
        for (i, want) in vec_of(&s["coriolis"]).into_iter().enumerate() {
            assert_close(&format!("c[{i}]"), e.coriolis[i], want, f_scale);
        }
        for (i, want) in vec_of(&s["gravity"]).into_iter().enumerate() {
            assert_close(&format!("g[{i}]"), e.gravity[i], want, f_scale);
        }
        let com = model.com(&q);
        let want = vec_of(&s["com"]);
        assert_close("com.x", com.x, want[0], 1.0);
        assert_close("com.y", com.y, want[1], 1.0);
        let j = model.com_jacobian(&q);
        for (r, row) in s["com_jacobian"]
            .as_array()
            .expect("rows")
            .iter()
            .enumerate()
        {
            for (c, want) in vec_of(row).into_iter().enumerate() {
                assert_close(&format!("J[{r}][{c}]"), j[(r, c)], want, 1.0);
            }
        }
    }
}
