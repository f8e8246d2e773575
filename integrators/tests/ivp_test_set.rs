//! Radau5 on every ODE of the IVP test set at rtol = 1e-6 (the test set's suggested
//! atol, analytic Jacobians): end-point digits and work counters against Hairer's
//! RADAU5 as measured in `shared/reference/integrators.md`, and the reference values
//! of `integrators::testset` against the vendored `tests/data/ivp-test-set.json`.

use integrators::testset::{self, Spec};
use integrators::{OdeProblem, Options, Radau5, Stats, Stepper};
use nalgebra::{Const, SVector};
use serde_json::Value;

/// RADAU5 (Fortran) at rtol = 1e-6 from integrators.md: accepted steps, f evaluations
/// (where given) and digits. The digits are published to one decimal, so ours must
/// reach the published value minus half a unit of that last decimal.
struct Radau5Reference {
    steps: Option<usize>,
    rhs_evals: Option<usize>,
    digits: f64,
}

const DIGIT_ROUNDING: f64 = 0.05;

fn radau<const N: usize, P: OdeProblem<Const<N>>>(
    problem: &mut P,
    spec: &Spec<N>,
) -> (SVector<f64, N>, Stats) {
    let options = Options::with_tol(spec.rtol, spec.atol);
    let mut s = Radau5::new(problem, spec.t0, spec.y0_vector(), spec.t_end, &options)
        .expect("valid problem");
    while s.t() != spec.t_end {
        s.step(problem).expect("the solve succeeds");
    }
    (*s.y(), *s.stats())
}

fn check<const N: usize, P: OdeProblem<Const<N>>>(
    (mut problem, spec): (P, Spec<N>),
    reference: Radau5Reference,
) {
    let (y, stats) = radau(&mut problem, &spec);
    let digits = spec.digits(y.as_slice(), spec.rtol, spec.atol);
    println!("{}: {digits:.2} digits, {stats:?}", spec.id);
    assert!(
        digits >= reference.digits - DIGIT_ROUNDING,
        "{}: {digits:.2} digits, RADAU5 reaches {}",
        spec.id,
        reference.digits
    );
    if let Some(steps) = reference.steps {
        assert!(
            stats.accepted_steps <= steps,
            "{}: {} steps, RADAU5 needs {steps}",
            spec.id,
            stats.accepted_steps
        );
    }
    if let Some(f) = reference.rhs_evals {
        assert!(
            stats.rhs_evals <= f,
            "{}: {} f evaluations, RADAU5 needs {f}",
            spec.id,
            stats.rhs_evals
        );
    }
}

#[test]
fn robertson_to_1e11_matches_radau5() {
    check(
        testset::rober(),
        Radau5Reference {
            steps: Some(208),
            rhs_evals: Some(1495),
            digits: 8.0,
        },
    );
}

/// No published RADAU5 figure for this span: require the tolerance's 6 digits
/// (mescd), which is what rtol = 1e-6 asks for.
#[test]
fn robertson_to_1e5_reaches_the_tolerance() {
    check(
        testset::rober1e5(),
        Radau5Reference {
            steps: None,
            rhs_evals: None,
            digits: 6.0 + DIGIT_ROUNDING,
        },
    );
}

#[test]
fn van_der_pol_mu_1000_matches_radau5() {
    check(
        testset::vdpolm(),
        Radau5Reference {
            steps: Some(350),
            rhs_evals: Some(3008),
            digits: 5.8,
        },
    );
}

#[test]
fn van_der_pol_eps_1e_6_matches_radau5() {
    check(
        testset::vdpol(),
        Radau5Reference {
            steps: Some(489),
            rhs_evals: None,
            digits: 6.4,
        },
    );
}

#[test]
fn hires_matches_radau5() {
    check(
        testset::hires(),
        Radau5Reference {
            steps: Some(117),
            rhs_evals: Some(1140),
            digits: 6.5,
        },
    );
}

#[test]
fn oregonator_matches_radau5() {
    check(
        testset::orego(),
        Radau5Reference {
            steps: Some(525),
            rhs_evals: None,
            digits: 6.6,
        },
    );
}

/// No RADAU5 figure in integrators.md for E5: require the tolerance's 6 digits (mescd).
#[test]
fn e5_reaches_the_tolerance() {
    check(
        testset::e5(),
        Radau5Reference {
            steps: None,
            rhs_evals: None,
            digits: 6.0 + DIGIT_ROUNDING,
        },
    );
}

fn json() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ivp-test-set.json");
    let text = std::fs::read_to_string(path).expect("the vendored test set is present");
    serde_json::from_str(&text).expect("valid JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn compare<const N: usize>(spec: &Spec<N>, problems: &[Value]) {
    let p = problems
        .iter()
        .find(|p| p["id"] == spec.id)
        .unwrap_or_else(|| panic!("{} in the JSON", spec.id));
    assert_eq!(p["type"], "ODE", "{}", spec.id);
    assert_eq!(p["n"].as_u64(), Some(N as u64), "{}", spec.id);
    assert_eq!(p["t0"].as_f64(), Some(spec.t0), "{}", spec.id);
    assert_eq!(p["t_end"].as_f64(), Some(spec.t_end), "{}", spec.id);
    assert_eq!(floats(&p["y0"]), spec.y0.to_vec(), "{}", spec.id);
    assert_eq!(
        p["reference"]["t"].as_f64(),
        Some(spec.t_end),
        "{}",
        spec.id
    );
    assert_eq!(
        floats(&p["reference"]["y"]),
        spec.reference.to_vec(),
        "{}",
        spec.id
    );
    let tol = &p["suggested_tolerances"];
    assert_eq!(tol["rtol"].as_f64(), Some(spec.rtol), "{}", spec.id);
    assert_eq!(tol["atol"].as_f64(), Some(spec.atol), "{}", spec.id);
}

#[test]
fn reference_values_are_the_vendored_json_ones() {
    let data = json();
    let problems = data["problems"].as_array().expect("problems");
    compare(&testset::rober().1, problems);
    compare(&testset::rober1e5().1, problems);
    compare(&testset::vdpolm().1, problems);
    compare(&testset::vdpol().1, problems);
    compare(&testset::hires().1, problems);
    compare(&testset::orego().1, problems);
    compare(&testset::e5().1, problems);
    // Every ODE of the file is covered.
    let odes: Vec<&str> = problems
        .iter()
        .filter(|p| p["type"] == "ODE")
        .map(|p| p["id"].as_str().unwrap())
        .collect();
    assert_eq!(
        odes,
        [
            "rober", "rober1e5", "vdpolm", "vdpol", "hires", "orego", "e5"
        ]
    );
}

/// The analytic Jacobians agree with central differences of the right-hand sides.
fn jacobian_check<const N: usize, P: OdeProblem<Const<N>>>(mut problem: P, y: [f64; N]) {
    let y = SVector::<f64, N>::from(y);
    let mut jac = nalgebra::SMatrix::<f64, N, N>::zeros();
    assert!(problem.jacobian(0.0, &y, &mut jac));
    let (mut fp, mut fm) = (SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
    for j in 0..N {
        let d = 1e-6 * y[j].abs().max(1e-6);
        let (mut yp, mut ym) = (y, y);
        yp[j] += d;
        ym[j] -= d;
        problem.rhs(0.0, &yp, &mut fp);
        problem.rhs(0.0, &ym, &mut fm);
        for i in 0..N {
            let fd = (fp[i] - fm[i]) / (2.0 * d);
            let scale = jac[(i, j)].abs().max(fd.abs()).max(1e-8);
            assert!(
                (fd - jac[(i, j)]).abs() <= 1e-5 * scale,
                "J[{i},{j}] = {} vs {fd}",
                jac[(i, j)]
            );
        }
    }
}

#[test]
fn analytic_jacobians_match_differences() {
    jacobian_check(testset::Robertson, [0.9, 3e-5, 0.1]);
    jacobian_check(testset::VanDerPolMu { mu: 1000.0 }, [1.5, -0.7]);
    jacobian_check(testset::VanDerPolEps { eps: 1e-6 }, [1.5, -0.7]);
    jacobian_check(testset::Hires, [0.5, 0.1, 0.05, 0.2, 0.3, 0.4, 0.2, 0.005]);
    jacobian_check(testset::Oregonator, [2.0, 100.0, 50.0]);
    jacobian_check(testset::E5, [1e-3, 1e-10, 2e-10, 3e-10]);
}

#[test]
fn scores_follow_the_test_set_definitions() {
    // scd skips zero reference components; mescd mixes with atol / rtol.
    assert!((testset::scd(&[1.001, 0.0], &[1.0, 0.0]) - 3.0).abs() < 1e-9);
    let m = testset::mescd(&[1.0 + 1.001e-3, 1e-9], &[1.0, 0.0], 1e-6, 1e-3);
    assert!((m - 3.0).abs() < 1e-9, "{m}");
}
