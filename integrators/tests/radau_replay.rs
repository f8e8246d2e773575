//! Radau5's record and replay modes (internal numerical differentiation):
//! replaying a recorded run repeats it to the bit, and finite differences
//! of replayed runs are the smooth derivatives that finite differences of
//! adaptive runs are not.

use std::sync::Arc;

use integrators::radau::{Radau5, RadauConfig, RecordedStep};
use integrators::{FailureKind, OdeProblem, Options, Output, solve};
use nalgebra::{Const, Vector2};

/// Van der Pol, y1' = y2, y2' = mu ((1 - y1^2) y2 - y1), mildly stiff at mu = 10.
struct VanDerPol {
    mu: f64,
}

impl OdeProblem<Const<2>> for VanDerPol {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        dy[0] = y[1];
        dy[1] = self.mu * ((1.0 - y[0] * y[0]) * y[1] - y[0]);
    }
}

const T_END: f64 = 2.0;
const MU: f64 = 10.0;

/// y(T_END) from `y0`, at `rtol`, recording the steps or replaying `replay`.
fn run(
    y0: Vector2<f64>,
    rtol: f64,
    replay: Option<Arc<[RecordedStep]>>,
) -> Result<(Vector2<f64>, Vec<RecordedStep>), FailureKind> {
    let config = RadauConfig {
        record: true,
        replay,
        ..RadauConfig::default()
    };
    let options = Options::with_tol(rtol, rtol);
    let mut p = VanDerPol { mu: MU };
    let mut stepper = Radau5::with_config(&mut p, 0.0, y0, T_END, &options, config)?;
    let solution =
        solve(&mut stepper, &mut p, Output::Times(vec![T_END]), &mut []).map_err(|e| e.kind)?;
    Ok((solution.y[0], stepper.recorded_steps().to_vec()))
}

const Y0: Vector2<f64> = Vector2::new(2.0, 0.0);

#[test]
fn replaying_a_recorded_run_repeats_it_to_the_bit() {
    let (y, steps) = run(Y0, 1e-6, None).unwrap();
    assert!(steps.len() > 20, "{} steps", steps.len());
    assert!(steps.iter().any(|s| s.jacobian_h.is_none()), "J is reused");
    let (y_replay, steps_replay) = run(Y0, 1e-6, Some(steps.clone().into())).unwrap();
    assert_eq!(y, y_replay);
    assert_eq!(steps, steps_replay);
}

/// d y(T_END) / d y0_1 by forward differences of step `delta`.
fn forward_difference(delta: f64, replay: bool) -> Vector2<f64> {
    let (y, steps) = run(Y0, 1e-6, None).unwrap();
    let replay = replay.then(|| Arc::<[RecordedStep]>::from(steps));
    let (yp, _) = run(Y0 + Vector2::new(delta, 0.0), 1e-6, replay).unwrap();
    (yp - y) / delta
}

#[test]
fn differences_of_replayed_runs_are_smooth_derivatives() {
    // Reference: central differences of tight adaptive runs.
    let d = 1e-4;
    let (yp, _) = run(Y0 + Vector2::new(d, 0.0), 1e-12, None).unwrap();
    let (ym, _) = run(Y0 - Vector2::new(d, 0.0), 1e-12, None).unwrap();
    let reference = (yp - ym) / (2.0 * d);
    for delta in [1e-6, 1e-8, 1e-10] {
        let replayed = forward_difference(delta, true);
        let adaptive = forward_difference(delta, false);
        let err = (replayed - reference).norm() / reference.norm();
        let err_adaptive = (adaptive - reference).norm() / reference.norm();
        println!("delta {delta:e}: replayed {err:.2e}, adaptive {err_adaptive:.2e}");
        // The replayed map's own derivative differs from the exact one by
        // about the integration tolerance, whatever delta is.
        assert!(err < 1e-4, "delta {delta}: relative error {err}");
    }
}

#[test]
fn a_replay_must_point_toward_t_end() {
    let (_, steps) = run(Y0, 1e-6, None).unwrap();
    let backward: Vec<RecordedStep> = steps
        .iter()
        .map(|s| RecordedStep { h: -s.h, ..*s })
        .collect();
    assert!(matches!(
        run(Y0, 1e-6, Some(backward.into())),
        Err(FailureKind::InvalidInput(_))
    ));
    assert!(matches!(
        run(Y0, 1e-6, Some(Vec::new().into())),
        Err(FailureKind::InvalidInput(_))
    ));
}
