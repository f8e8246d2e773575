//! Static initialization: the torques that hold a pose still.

use jumper::eom::Model;
use jumper::passive::Passive;
use jumper::settings::Pose;
use jumper::simulate::{Integrator, SimOptions, simulate};
use jumper::statics::{initial_settings, static_torques};
use nalgebra::SVector;

const COMBINATIONS: [(bool, bool); 4] =
    [(false, false), (true, false), (false, true), (true, true)];

/// The holding torques from the principle of virtual work, independently of
/// the generated gravity vector: T_j = -dV/dq_j - T_passive_j with
/// V = m_total g H(q) (central differences of the mass-centre height).
fn virtual_work_torques(model: &Model, passive: &Passive, q: [f64; 4]) -> [f64; 4] {
    let weight = model.total_mass() * model.params().g;
    let v = |q: [f64; 4]| weight * model.com(&SVector::from(q)).y;
    let tp = passive.torque(q, [0.0; 4]);
    let h = 1e-6;
    std::array::from_fn(|j| {
        let (mut a, mut b) = (q, q);
        a[j] += h;
        b[j] -= h;
        -(v(a) - v(b)) / (2.0 * h) - tp[j]
    })
}

#[test]
fn default_pose_torques_match_the_reference_and_virtual_work() {
    let model = Model::default();
    let q = Pose::default().q0();
    let t = static_torques(&model, &Passive::NONE, q).unwrap();
    // jumper-model.md: "static torques about toe 85, ankle 37, knee 136, hip 103 N m".
    for (got, want) in t.iter().zip([85.0, 37.0, 136.0, 103.0]) {
        assert!((got - want).abs() < 1.0, "{t:?}");
    }
    for (ground, ligament) in COMBINATIONS {
        let passive = Passive::reference(ground, ligament);
        let t = static_torques(&model, &passive, q).unwrap();
        let r = virtual_work_torques(&model, &passive, q);
        for j in 0..4 {
            assert!(
                (t[j] - r[j]).abs() < 1e-6,
                "{ground} {ligament}: {t:?} vs {r:?}"
            );
        }
    }
}

#[test]
fn the_ground_torque_carries_no_load_with_the_foot_flat() {
    let model = Model::default();
    let q = Pose::default().q0();
    let off = static_torques(&model, &Passive::NONE, q).unwrap();
    let on = static_torques(&model, &Passive::reference(true, false), q).unwrap();
    assert_eq!(off, on);
}

#[test]
fn the_ligament_torques_change_the_holding_torques_by_themselves() {
    let model = Model::default();
    let q = Pose::default().q0();
    let off = static_torques(&model, &Passive::NONE, q).unwrap();
    let on = static_torques(&model, &Passive::reference(false, true), q).unwrap();
    let tp = Passive::reference(false, true).torque(q, [0.0; 4]);
    for j in 0..4 {
        assert!((off[j] - on[j] - tp[j]).abs() < 1e-9);
    }
}

#[test]
fn statically_initialized_jumper_stays_still_with_body_weight_on_the_floor() {
    let model = Model::default();
    let weight = model.total_mass() * model.params().g;
    for (ground, ligament) in COMBINATIONS {
        let settings = initial_settings(Pose::default(), ground, ligament).unwrap();
        let q0 = settings.pose.q0();
        let result = simulate(&settings, &SimOptions::default()).unwrap();
        assert!((result.summary.final_time - 0.5).abs() < 1e-12);
        let mut drift: f64 = 0.0;
        for s in &result.samples {
            for (q, q0) in s.q.iter().zip(&q0) {
                drift = drift.max((q - q0).abs());
            }
            let f = s.normal_force;
            assert!(
                (f - weight).abs() < 1e-6 * weight,
                "{ground} {ligament}: F_N {f} at t = {} vs m g = {weight}",
                s.t
            );
            assert!(s.tangential_force.abs() < 1e-6 * weight);
        }
        assert!(drift < 1e-6, "{ground} {ligament}: joint drift {drift} rad");
        assert!(result.summary.normal_force_zero_time.is_none());
        assert!(result.summary.hyperextension.is_empty());
        assert!(result.summary.hyperflexion.is_empty());
    }
}

#[test]
fn other_poses_stay_still_too() {
    let pose = Pose {
        ankle: 20.0,
        knee: 60.0,
        hip: 50.0,
    };
    let settings = initial_settings(pose, true, true).unwrap();
    let options = SimOptions {
        integrator: Integrator::Bdf,
        ..SimOptions::default()
    };
    let result = simulate(&settings, &options).unwrap();
    let q0 = settings.pose.q0();
    for s in &result.samples {
        for (q, q0) in s.q.iter().zip(&q0) {
            assert!((q - q0).abs() < 1e-6);
        }
    }
}

#[test]
fn non_finite_poses_are_errors_naming_the_joint() {
    let model = Model::default();
    let e = static_torques(&model, &Passive::NONE, [0.0, f64::NAN, 1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("ankle"), "{e}");
}

/// The total mass of the model file's parameter list with `overrides` in
/// place: summed here from the list's masses (by unit), not by the model.
fn total_mass_with(overrides: &[(&str, f64)]) -> f64 {
    jumper::eom::PARAMETERS
        .iter()
        .filter(|p| p.unit == "kg")
        .map(|p| {
            overrides
                .iter()
                .find(|(name, _)| *name == p.name)
                .map_or(p.default, |&(_, v)| v)
        })
        .sum()
}

/// A `[model]` override is the model the lab simulates. A heavier trunk
/// under the Moon's gravity, initialized for that model, holds the pose
/// with F_N = m' g' (m' summed from the parameter list); the model file's
/// holding torques, left in the same file, do not hold that jumper still.
#[test]
fn a_model_override_is_the_model_that_is_simulated_and_initialized() {
    let overrides = [("m_trunk", 70.0), ("g", 1.62)];
    let mut settings = initial_settings(Pose::default(), true, true).unwrap();
    settings.model = overrides.iter().map(|&(k, v)| (k.to_string(), v)).collect();
    let weight = total_mass_with(&overrides) * 1.62;
    let drift = |settings: &jumper::settings::Settings| {
        // A failed run (the jumper thrown out of range) moved too.
        let Ok(result) = simulate(settings, &SimOptions::default()) else {
            return (f64::INFINITY, f64::NAN);
        };
        let q0 = settings.pose.q0();
        let drift = result
            .samples
            .iter()
            .flat_map(|s| s.q.iter().zip(&q0).map(|(q, q0)| (q - q0).abs()))
            .fold(0.0, f64::max);
        (drift, result.samples[0].normal_force)
    };
    let (moved, _) = drift(&settings);
    assert!(
        moved > 0.01,
        "the file's torques held a different jumper: {moved} rad"
    );
    let settings = jumper::statics::initialize(&settings.model(), &settings).unwrap();
    let (still, f0) = drift(&settings);
    assert!(still < 1e-6, "joint drift {still} rad");
    assert!(
        (f0 - weight).abs() < 1e-6 * weight,
        "F_N {f0} vs m' g' = {weight}"
    );
}
