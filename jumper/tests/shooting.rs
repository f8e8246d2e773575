//! Multiple shooting (`optimize::shooting`) against single shooting: a jump
//! cut into pieces started from the single simulation's own states must be
//! that simulation (same rows, same height, continuity defects at the
//! integrator's error level), a jump in one piece is exactly it, and the
//! structured derivatives (a state moves only its piece) must equal plain
//! forward differences of whole evaluations.

use jumper::optimize::problem::sim_options;
use jumper::optimize::shooting::{CLOSED_DEFECT_TOLERANCE, DEFECT_TOLERANCE, Shooting};
use jumper::optimize::{OptimizeSettings, Problem, nlp};
use jumper::settings::Settings;
use jumper::simulate::{State, simulate};
use nalgebra::DVector;

/// Samples of a 0.5 s jump at the 1 ms output step.
const SAMPLES: usize = 501;

fn example(name: &str) -> Settings {
    let path = format!("{}/examples/settings/{name}", env!("CARGO_MANIFEST_DIR"));
    Settings::load(&path).expect("example settings load")
}

/// The states of the single-shooting simulation at the boundaries `t_1 .. t_{K-1}`.
fn boundary_states(settings: &Settings, ms: &Shooting) -> Vec<State> {
    let result = simulate(settings, &sim_options()).expect("the example simulates");
    ms.boundaries()[1..ms.boundaries().len() - 1]
        .iter()
        .map(|&t| {
            let s = result
                .samples
                .iter()
                .find(|s| (s.t - t).abs() < 1e-12)
                .expect("a sample at every boundary (50 ms on the 1 ms grid)");
            State::from_fn(|i, _| if i < 4 { s.q[i] } else { s.u[i - 4] })
        })
        .collect()
}

#[test]
fn pieces_started_from_the_simulation_are_the_simulation() {
    // Task 5 (ligaments on): a real push-off, stiff passive torques.
    let settings = example("task5-ligament.toml");
    let config = OptimizeSettings::default();
    let problem = Problem::new(&settings, &config);
    let nodes = problem.encode(&settings);
    let single = nlp::simulated(&problem, &nodes, &[]).expect("single shooting evaluates");
    for pieces in [1, 10] {
        let ms = Shooting::new(&problem, pieces).expect("all nodes free: shooting applies");
        let x = ms.encode(&nodes, &boundary_states(&settings, &ms));
        let multiple = ms.evaluate(&x).expect("multiple shooting evaluates");
        // The same rows in the same order, then the defects.
        let n = single.constraints.len();
        assert_eq!(multiple.constraints.len(), n + 2 * 8 * (pieces - 1));
        if pieces == 1 {
            // One piece is the single simulation, bit for bit.
            assert_eq!(multiple.constraints[..n], single.constraints[..]);
            assert_eq!(multiple.objective, single.objective);
        } else {
            // Restarted integrations differ at the tolerance level (rtol
            // 1e-8, amplified along the jump). This example pulls on the
            // ground after F_N reaches zero at 0.461 s, and the differences
            // grow with the squat's instability (3e-5 relative at 0.1 s,
            // 7e-4 at 0.4 s, 6e-3 at 0.45 s): compare up to 0.4 s (rows in
            // units of 10 N / 10 N m / 1 degree, relative to 1 + |row|).
            let per_sample = (n - 4) / SAMPLES;
            let push = 400 * per_sample;
            let worst = (0..push)
                .map(|i| {
                    let (a, b) = (single.constraints[i], multiple.constraints[i]);
                    (a - b).abs() / (1.0 + a.abs())
                })
                .fold(0.0, f64::max);
            assert!(worst < 2e-3, "rows differ by {worst:e} (relative)");
            // Continuity (rows of boundary k: 16 after the samples and the
            // take-off, `|d| - tol` twice per state), in degrees and 10
            // degrees/s. The states taken from the simulation are its dense
            // output, about 1e-6 relative; the defects grow with the
            // instability (measured 6.5e-5 at 50 ms, 5e-3 at 350 ms, 4e-2
            // at 400 ms).
            for k in 1..=7 {
                let rows = &multiple.constraints[n + 16 * (k - 1)..n + 16 * k];
                let d = rows
                    .iter()
                    .fold(0.0_f64, |m, r| m.max(r + DEFECT_TOLERANCE));
                let bound = if k <= 2 { DEFECT_TOLERANCE } else { 1e-2 };
                assert!(d < bound, "defect {d:e} at boundary {k}");
            }
        }
        // Moving one shooting state opens a defect of exactly that size
        // at its boundary, and moves only its own piece's samples.
        if pieces > 1 {
            let mut moved = x.clone();
            let (k, joint) = (5, 2); // the knee angle at t_5 = 0.25 s
            moved[problem.dim() + 8 * (k - 1) + joint] += 1e-3; // rad
            let r = ms.evaluate(&moved).expect("evaluates");
            let row = n + 16 * (k - 1) + 2 * joint + 1; // -d - tol
            let opened = r.constraints[row] - multiple.constraints[row];
            let want = 1e-3_f64.to_degrees();
            assert!((opened - want).abs() < 1e-9, "{opened} vs {want} degrees");
            let per_sample = (n - 4) / SAMPLES;
            let first = 250 * per_sample; // samples before t_5 = 250 ms
            assert_eq!(r.constraints[..first], multiple.constraints[..first]);
            assert_ne!(
                r.constraints[first..first + 50 * per_sample],
                multiple.constraints[first..first + 50 * per_sample]
            );
            // The closing stage's form holds the same defects to the tighter
            // tolerance: its defect rows sit higher by the difference, and
            // every other row is the same.
            let closed = ms.closed().evaluate(&moved).expect("evaluates");
            let shift = DEFECT_TOLERANCE - CLOSED_DEFECT_TOLERANCE;
            assert_eq!(closed.constraints[..n], r.constraints[..n]);
            assert!(
                closed.constraints[n..]
                    .iter()
                    .zip(&r.constraints[n..])
                    .all(|(c, o)| (c - o - shift).abs() < 1e-12)
            );
        }
    }
}

#[test]
fn structured_derivatives_equal_whole_forward_differences() {
    let settings = example("task1-no-passive.toml");
    let config = OptimizeSettings {
        free_curves: vec!["knee".into(), "hip".into()],
        free_nodes: Some(vec![2, 7]),
        ..OptimizeSettings::default()
    };
    let problem = Problem::new(&settings, &config);
    let ms = Shooting::new(&problem, 4).expect("shooting applies");
    let nodes = problem.encode(&settings);
    // Off the continuous point, so every defect row is live.
    let mut x = ms.encode(&nodes, &boundary_states(&settings, &ms));
    for i in problem.dim()..ms.dim() {
        x[i] += 1e-3 * ((i % 5) as f64 - 2.0);
    }
    let r = ms.evaluate(&x).expect("evaluates");
    let (_, upper) = ms.bounds();
    let h = 1e-6;
    let (g, jac) = ms
        .derivatives(&x, &r, h, &upper, false)
        .expect("derivatives");
    // Replayed pieces (internal numerical differentiation) give the same
    // derivatives up to the adaptive runs' step-size noise; where the two
    // differ most, the replayed one is the one that agrees with a central
    // difference of a step (1e-3) large enough to drown that noise.
    let (g_replay, jac_replay) = ms.derivatives(&x, &r, h, &upper, true).expect("replayed");
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * (1.0 + b.abs());
    assert!(g_replay.iter().zip(&g).all(|(a, b)| close(*a, *b, 1e-2)));
    assert!(
        jac_replay
            .iter()
            .zip(&jac)
            .all(|(a, b)| close(*a, *b, 1e-2))
    );
    let (_, worst) = jac_replay
        .iter()
        .zip(&jac)
        .map(|(a, b)| (a - b).abs() / (1.0 + b.abs()))
        .enumerate()
        .fold((0.0, 0), |m, (k, d)| if d > m.0 { (d, k) } else { m });
    let (i, j) = (worst % jac.nrows(), worst / jac.nrows());
    let central = {
        let hc = 1e-3;
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += hc;
        xm[j] -= hc;
        let row = |x: &DVector<f64>| ms.evaluate(x).expect("evaluates").constraints[i];
        (row(&xp) - row(&xm)) / (2.0 * hc)
    };
    println!(
        "row {i} column {j}: replayed {}, adaptive {}, central {central}",
        jac_replay[(i, j)],
        jac[(i, j)]
    );
    assert!(close(jac_replay[(i, j)], central, 1e-3));
    for j in 0..ms.dim() {
        let mut xp = x.clone();
        xp[j] += h;
        let rp = ms.evaluate(&xp).expect("evaluates");
        let gj = (rp.objective - r.objective) / h;
        assert!((g[j] - gj).abs() <= 1e-9 * (1.0 + gj.abs()), "gradient {j}");
        for (i, (a, b)) in rp.constraints.iter().zip(&r.constraints).enumerate() {
            let want = (a - b) / h;
            let got = jac[(i, j)];
            assert!(
                (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                "row {i} column {j}: {got} vs {want}"
            );
        }
    }
    // The state columns really are local: the state at t_1 (start of
    // piece 1) does not move the rows of piece 0's samples.
    let single = nlp::simulated(&problem, &nodes, &[]).expect("evaluates");
    let samples = sim_options_samples(&settings);
    let rows_per_sample = (single.constraints.len() - 4) / samples;
    let piece0 = ms.boundaries()[1] / sim_options().output_step;
    let piece0_rows = (piece0.floor() as usize - 1) * rows_per_sample;
    let column = problem.dim();
    assert!(piece0_rows > 0);
    assert!(
        (0..piece0_rows).all(|i| jac[(i, column)] == 0.0),
        "a later state moved an earlier row"
    );
    assert!(
        (piece0_rows..jac.nrows()).any(|i| jac[(i, column)] != 0.0),
        "the state moves its own piece"
    );
}

/// Samples of a simulation of `settings` at the default output step.
fn sim_options_samples(settings: &Settings) -> usize {
    simulate(settings, &sim_options())
        .expect("simulates")
        .samples
        .len()
}

#[test]
fn shooting_needs_fixed_pose_and_duration() {
    let settings = example("task1-no-passive.toml");
    let config = OptimizeSettings {
        free_pose: true,
        ..OptimizeSettings::default()
    };
    assert!(Shooting::new(&Problem::new(&settings, &config), 10).is_none());
    let config = OptimizeSettings::default();
    assert!(Shooting::new(&Problem::new(&settings, &config), 0).is_none());
}
