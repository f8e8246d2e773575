//! Torque-angular-velocity envelopes of the joint actuators.
//!
//! Each joint can produce an extension torque (positive, the model's sign) up
//! to `T_ext(w_ext)` and a flexion torque (negative) down to `-T_flex(w_flex)`,
//! where `w_ext = -u` is the joint's extension speed and `w_flex = u` its
//! flexion speed (rad/s; the angles are positive in flexion). Both sides have
//! the same shape, a Hill-type hyperbola (Hill 1938, applied to whole joints
//! as in the torque generators of Alexander 1990, King & Yeadon and
//! Yeadon, King & Wilson 2006):
//!
//! - concentric, `0 <= w < w_max`: `T = T0 (1 - w / w_max) / (1 + w / (k w_max))`,
//!   with `k` the curvature (`a / T0` of Hill's equation); `T = 0` for `w >= w_max`;
//! - eccentric, `w < 0` (the joint is forced the other way):
//!   `T = T0 (E - (E - 1) w_e / (w_e - w))`, rising from `T0` towards the
//!   asymptote `E T0`; `w_e` is set so that the slope at `w = 0` is
//!   `r` times the concentric slope (Yeadon, King & Wilson 2006 fit the
//!   ratio of the eccentric to the concentric slope at zero speed, 4.3).
//!
//! The envelope is a bound on the net actuator torque (the spline), not a
//! muscle model: there is no activation dynamics and no angle dependence.

use serde::{Deserialize, Serialize};

use super::InvalidOptimizeSetting;

/// One joint's isometric torques (N m, both legs lumped) and maximum speeds
/// (rad/s) for extension and flexion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointEnvelope {
    /// Maximum isometric extension torque T0, N m.
    pub extension_t0: f64,
    /// Extension speed at which the extension torque falls to zero, rad/s.
    pub extension_omega_max: f64,
    /// Maximum isometric flexion torque, N m (a magnitude).
    pub flexion_t0: f64,
    /// Flexion speed at which the flexion torque falls to zero, rad/s.
    pub flexion_omega_max: f64,
}

/// The envelopes of the four joints and the shape shared by all.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Envelopes {
    /// Hill curvature `k = a / T0` (dimensionless).
    pub curvature: f64,
    /// Eccentric asymptote as a multiple of T0 (`E`).
    pub eccentric_ratio: f64,
    /// Eccentric slope at zero speed over the concentric slope (`r`).
    pub eccentric_slope_ratio: f64,
    pub toe: JointEnvelope,
    pub ankle: JointEnvelope,
    pub knee: JointEnvelope,
    pub hip: JointEnvelope,
}

/// Default curvature `k`: an estimate. Hill's `a / F0` of single muscles is
/// about 0.25 (Hill 1938; the van Soest & Bobbert model's 0.41 in
/// jumper-model.md); whole joints are less curved because several muscles
/// with different moment arms act together. 0.3 gives a peak joint power of
/// about 0.11 T0 w_max.
pub const DEFAULT_CURVATURE: f64 = 0.3;
/// Eccentric asymptote `E = 1.4 T0` (issue 6; Yeadon, King & Wilson 2006
/// use a ratio of maximum eccentric to isometric torque of about 1.4-1.5).
pub const DEFAULT_ECCENTRIC_RATIO: f64 = 1.4;
/// Eccentric-to-concentric slope ratio at zero speed, 4.3 (Yeadon, King &
/// Wilson 2006, J Biomech 39:476-482).
pub const DEFAULT_ECCENTRIC_SLOPE_RATIO: f64 = 4.3;

impl Envelopes {
    /// The defaults. The isometric torques are both-legs values of the size
    /// measured by isokinetic dynamometry in young men (one leg: plantar
    /// flexion about 150-200, knee extension about 250, hip extension about
    /// 250 N m; flexors weaker) and equal to the constant bounds of the
    /// independent solution in issue 6 (toe 300, ankle 400, knee 500, hip
    /// 500). The maximum speeds (ankle 25, knee 20, hip 18 rad/s) are our
    /// estimates, chosen above the joint speeds at take-off in human jumps
    /// (ankle 12-15, knee 10-12, hip 8-10 rad/s) as torque-driven models do
    /// (King & Yeadon's fitted w_max are of this order). The toe "actuator"
    /// stands for the floor's centre of pressure under a flat foot (body
    /// weight times a 0.2 m foot gives about 160 N m per body weight) and the
    /// toe flexors once the heel is up: 300 N m and 20 rad/s, an estimate.
    /// See `optimize/NOTES.md`.
    pub const DEFAULT: Envelopes = Envelopes {
        curvature: DEFAULT_CURVATURE,
        eccentric_ratio: DEFAULT_ECCENTRIC_RATIO,
        eccentric_slope_ratio: DEFAULT_ECCENTRIC_SLOPE_RATIO,
        toe: JointEnvelope {
            extension_t0: 300.0,
            extension_omega_max: 20.0,
            flexion_t0: 60.0,
            flexion_omega_max: 20.0,
        },
        ankle: JointEnvelope {
            extension_t0: 400.0,
            extension_omega_max: 25.0,
            flexion_t0: 100.0,
            flexion_omega_max: 20.0,
        },
        knee: JointEnvelope {
            extension_t0: 500.0,
            extension_omega_max: 20.0,
            flexion_t0: 250.0,
            flexion_omega_max: 20.0,
        },
        hip: JointEnvelope {
            extension_t0: 500.0,
            extension_omega_max: 18.0,
            flexion_t0: 300.0,
            flexion_omega_max: 18.0,
        },
    };

    /// The joints in order (toe, ankle, knee, hip).
    pub fn joints(&self) -> [&JointEnvelope; 4] {
        [&self.toe, &self.ankle, &self.knee, &self.hip]
    }

    /// The admissible torque interval `[min, max]` (N m, positive in
    /// extension) of `joint` at joint speed `u` (rad/s, positive in flexion).
    pub fn limits(&self, joint: usize, u: f64) -> (f64, f64) {
        let j = self.joints()[joint.min(3)];
        let max_ext = self.torque(j.extension_t0, j.extension_omega_max, -u);
        let max_flex = self.torque(j.flexion_t0, j.flexion_omega_max, u);
        (-max_flex, max_ext)
    }

    /// How far `torque` lies outside the envelope of `joint` at speed `u`,
    /// N m (0 inside).
    pub fn excess(&self, joint: usize, u: f64, torque: f64) -> f64 {
        let (lo, hi) = self.limits(joint, u);
        (torque - hi).max(lo - torque).max(0.0)
    }

    /// The hyperbola: maximum torque magnitude with isometric value `t0`
    /// and maximum speed `omega_max` at speed `w` in the torque's own
    /// direction (positive: concentric).
    pub fn torque(&self, t0: f64, omega_max: f64, w: f64) -> f64 {
        let k = self.curvature;
        if w >= omega_max {
            0.0
        } else if w >= 0.0 {
            let x = w / omega_max;
            t0 * (1.0 - x) / (1.0 + x / k)
        } else {
            let e = self.eccentric_ratio;
            let omega_e = self.eccentric_omega(omega_max);
            if omega_e <= 0.0 {
                return t0;
            }
            t0 * (e - (e - 1.0) * omega_e / (omega_e - w))
        }
    }

    /// The eccentric branch's speed constant `w_e`: slope continuity up to
    /// the factor `r` (`(E - 1) / w_e = r (1 + 1/k) / w_max`).
    fn eccentric_omega(&self, omega_max: f64) -> f64 {
        let k = self.curvature;
        (self.eccentric_ratio - 1.0) * omega_max / (self.eccentric_slope_ratio * (1.0 + 1.0 / k))
    }

    /// The largest torque magnitude any speed allows (`E T0`) of `joint`,
    /// extension and flexion.
    pub fn peak(&self, joint: usize) -> (f64, f64) {
        let j = self.joints()[joint.min(3)];
        let e = self.eccentric_ratio.max(1.0);
        (e * j.extension_t0, e * j.flexion_t0)
    }

    pub(crate) fn validate(&self) -> Result<(), InvalidOptimizeSetting> {
        let bad = |key: &str, problem: &'static str| {
            Err(InvalidOptimizeSetting {
                key: format!("envelope.{key}"),
                problem,
            })
        };
        if !(self.curvature.is_finite() && self.curvature > 0.0) {
            return bad("curvature", "must be a positive number");
        }
        if !(self.eccentric_ratio.is_finite() && self.eccentric_ratio >= 1.0) {
            return bad("eccentric_ratio", "must be a number of at least 1");
        }
        if !(self.eccentric_slope_ratio.is_finite() && self.eccentric_slope_ratio > 0.0) {
            return bad("eccentric_slope_ratio", "must be a positive number");
        }
        for (name, j) in crate::settings::CURVES.iter().zip(self.joints()) {
            for (key, v) in [
                ("extension_t0", j.extension_t0),
                ("extension_omega_max", j.extension_omega_max),
                ("flexion_t0", j.flexion_t0),
                ("flexion_omega_max", j.flexion_omega_max),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(InvalidOptimizeSetting {
                        key: format!("envelope.{name}.{key}"),
                        problem: "must be a positive number",
                    });
                }
            }
        }
        Ok(())
    }
}

impl Default for Envelopes {
    fn default() -> Self {
        Self::DEFAULT
    }
}
