//! Passive joint torques: ground contact at the toe and ligamentous joint
//! limits at the ankle, knee and hip.
//!
//! Conventions are those of `shared/reference/jumper-model.md`: the joint
//! angles `q = (q1 toe, q2 ankle, q3 knee, q4 hip)` are in rad, positive in
//! **flexion**; `u = q'` in rad/s; every torque returned here is in N m and
//! positive in **extension**, like the actuator torques (its generalized force
//! on its own coordinate is `-T`). Passive torques depend only on their own
//! joint's angle and speed, so their Jacobians are diagonal.
//!
//! The constants are data (`GroundContact::BOBBERT_VAN_SOEST`,
//! `Ligaments::ANDERSON_PANDY_1999`) that a settings file may override.

use serde::{Deserialize, Serialize};
use std::fmt;

mod exp;
use exp::exp_n;

/// Index of each joint in `q`, `u` and the torque arrays.
pub const TOE: usize = 0;
/// See [`TOE`].
pub const ANKLE: usize = 1;
/// See [`TOE`].
pub const KNEE: usize = 2;
/// See [`TOE`].
pub const HIP: usize = 3;

/// Foot-floor contact as a one-sided rotational spring-damper on the toe
/// angle: `T = max(0, k q1 + c u1)` while the foot rotates into the floor
/// (`q1 > 0`, heel below the floor), else 0. The floor pushes the heel back up
/// and never pulls it down (the plain `k q1 + c u1` of the source would pull
/// the heel down while it lifts off).
///
/// Source: spring and damper constants of the Bobbert/van Soest jumping model
/// code, as given in `jumper-model.md` ("Passive torques", Ground). When
/// deserialized, a missing field takes its value from
/// [`GroundContact::BOBBERT_VAN_SOEST`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundContact {
    /// k, N m/rad.
    pub stiffness: f64,
    /// c, N m s/rad.
    pub damping: f64,
}

impl GroundContact {
    /// k = 30000 N m/rad, c = 300 N m s/rad (jumper-model.md).
    pub const BOBBERT_VAN_SOEST: Self = Self {
        stiffness: 30_000.0,
        damping: 300.0,
    };

    /// Extension torque on the toe joint, N m (never negative).
    pub fn torque(&self, q1: f64, u1: f64) -> f64 {
        if q1 > 0.0 {
            (self.stiffness * q1 + self.damping * u1).max(0.0)
        } else {
            0.0
        }
    }

    /// `(dT/dq1, dT/du1)`. At the kinks (q1 = 0, or the spring-damper force
    /// exactly zero) the derivative of the zero side is returned.
    pub fn partials(&self, q1: f64, u1: f64) -> (f64, f64) {
        if q1 > 0.0 && self.stiffness * q1 + self.damping * u1 > 0.0 {
            (self.stiffness, self.damping)
        } else {
            (0.0, 0.0)
        }
    }

    /// Checks that the constants are finite and not negative.
    pub fn validate(&self) -> Result<(), InvalidConstant> {
        non_negative("stiffness", self.stiffness)?;
        non_negative("damping", self.damping)
    }
}

impl Default for GroundContact {
    fn default() -> Self {
        Self::BOBBERT_VAN_SOEST
    }
}

/// One exponential term `amplitude exp(rate (q - angle))` of a joint-limit
/// torque (N m per leg, q and angle in rad, rate in 1/rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpTerm {
    pub amplitude: f64,
    pub rate: f64,
    pub angle: f64,
}

impl ExpTerm {
    /// The term's torque at angle `q`.
    pub fn value(&self, q: f64) -> f64 {
        self.value_of_exp(exp_n([self.exponent(q)])[0])
    }

    /// The exponent `rate (q - angle)`.
    #[inline]
    fn exponent(&self, q: f64) -> f64 {
        self.rate * (q - self.angle)
    }

    /// The torque given `exp(self.exponent(q))`.
    #[inline]
    fn value_of_exp(&self, e: f64) -> f64 {
        self.amplitude * e
    }

    /// Its derivative with respect to `q`.
    pub fn slope(&self, q: f64) -> f64 {
        self.rate * self.value(q)
    }

    fn validate(&self, prefix: &str) -> Result<(), InvalidConstant> {
        finite(prefix, "amplitude", self.amplitude)?;
        finite(prefix, "rate", self.rate)?;
        finite(prefix, "angle", self.angle)
    }
}

/// The double-exponential passive torque of one joint, per leg:
/// `offset + flexion_stop(q) + extension_stop(q)`.
///
/// `flexion_stop` grows past the flexion limit (positive amplitude and rate:
/// an extension torque resisting deep flexion); `extension_stop` grows past the
/// extension limit (negative amplitude and rate: a flexion torque resisting
/// hyperextension).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimit {
    /// Constant term, N m per leg.
    #[serde(default)]
    pub offset: f64,
    pub flexion_stop: ExpTerm,
    pub extension_stop: ExpTerm,
}

impl JointLimit {
    /// Torque per leg at angle `q`, N m, positive in extension.
    pub fn torque(&self, q: f64) -> f64 {
        self.torque_of_exps(exp_n(self.exponents(q)))
    }

    /// The exponents of the flexion and the extension stop at `q`.
    #[inline]
    fn exponents(&self, q: f64) -> [f64; 2] {
        [
            self.flexion_stop.exponent(q),
            self.extension_stop.exponent(q),
        ]
    }

    /// The torque per leg given the exponentials of [`Self::exponents`].
    #[inline]
    fn torque_of_exps(&self, [flexion, extension]: [f64; 2]) -> f64 {
        self.offset
            + self.flexion_stop.value_of_exp(flexion)
            + self.extension_stop.value_of_exp(extension)
    }

    /// `dT/dq` per leg.
    pub fn slope(&self, q: f64) -> f64 {
        self.flexion_stop.slope(q) + self.extension_stop.slope(q)
    }

    fn validate(&self, joint: &str) -> Result<(), InvalidConstant> {
        finite(joint, "offset", self.offset)?;
        self.flexion_stop
            .validate(&format!("{joint}.flexion_stop"))?;
        self.extension_stop
            .validate(&format!("{joint}.extension_stop"))
    }
}

/// Ligamentous joint-limit torques of the ankle, knee and hip (the toe has
/// none: the ground contact bounds it), plus an optional linear joint damping.
///
/// Torque of joint j: `legs * limit_j(q_j) + joint_damping * u_j` (positive in
/// extension, so the damping term opposes the joint's motion).
///
/// Source: the double-exponential passive joint torques of Anderson & Pandy
/// (1999), *A dynamic optimization solution for vertical jumping in three
/// dimensions*, Comput Methods Biomech Biomed Engin 2:201-231, converted to
/// this model's angles and signs in `jumper-model.md` ("Passive torques",
/// Ligament). The coefficients are per leg; `legs = 2` lumps both legs into the
/// one chain, as the model does with the segment data.
///
/// When deserialized, missing fields take the values of
/// [`Ligaments::ANDERSON_PANDY_1999`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ligaments {
    /// Multiplies every joint-limit torque (2: both legs lumped).
    pub legs: f64,
    /// Linear damping of the ankle, knee and hip, N m s/rad, for the lumped
    /// joint (not multiplied by `legs`). Defaults to 0: the reference only
    /// says one "may be added" (about 0.1 N m s/rad), and without it the
    /// ligament torques are the published functions of angle alone, a
    /// conservative field whose work is a potential energy (which keeps
    /// energy checks possible with ligaments on).
    pub joint_damping: f64,
    pub ankle: JointLimit,
    pub knee: JointLimit,
    pub hip: JointLimit,
}

impl Ligaments {
    /// The coefficients of jumper-model.md (Anderson & Pandy 1999), per leg,
    /// doubled by `legs = 2`, no joint damping.
    pub const ANDERSON_PANDY_1999: Self = Self {
        legs: 2.0,
        joint_damping: 0.0,
        // T = 2 [ -0.4926 + 4.0 exp(8.0 (q2 - 0.2618)) - 1.0 exp(-22.0 (q2 + 0.4712)) ]
        ankle: JointLimit {
            offset: -0.4926,
            flexion_stop: ExpTerm {
                amplitude: 4.0,
                rate: 8.0,
                angle: 0.2618,
            },
            extension_stop: ExpTerm {
                amplitude: -1.0,
                rate: -22.0,
                angle: -0.4712,
            },
        },
        // T = 2 [ -6.09 exp(-33.94 (q3 + 0.13)) + 11.03 exp(11.33 (q3 - 2.40)) ]
        knee: JointLimit {
            offset: 0.0,
            flexion_stop: ExpTerm {
                amplitude: 11.03,
                rate: 11.33,
                angle: 2.40,
            },
            extension_stop: ExpTerm {
                amplitude: -6.09,
                rate: -33.94,
                angle: -0.13,
            },
        },
        // T = 2 [ 2.44 exp(5.05 (q4 - 1.81)) - 1.51 exp(-21.88 (q4 + 0.47)) ]
        hip: JointLimit {
            offset: 0.0,
            flexion_stop: ExpTerm {
                amplitude: 2.44,
                rate: 5.05,
                angle: 1.81,
            },
            extension_stop: ExpTerm {
                amplitude: -1.51,
                rate: -21.88,
                angle: -0.47,
            },
        },
    };

    fn limits(&self) -> [(usize, &JointLimit); 3] {
        [(ANKLE, &self.ankle), (KNEE, &self.knee), (HIP, &self.hip)]
    }

    /// Extension torques `[toe, ankle, knee, hip]`, N m (the toe entry is 0).
    /// The six exponentials go through one batched `exp_n`.
    // Always inlined into the right-hand side and the samples (LLVM kept it a
    // call): measured 1.5 % off the default simulation.
    #[inline(always)]
    pub fn torque(&self, q: [f64; 4], u: [f64; 4]) -> [f64; 4] {
        let limits = self.limits();
        let mut exponents = [0.0; 6];
        for (pair, (j, limit)) in exponents.chunks_exact_mut(2).zip(limits) {
            pair.copy_from_slice(&limit.exponents(q[j]));
        }
        let exps = exp_n(exponents);
        let mut t = [0.0; 4];
        for (pair, (j, limit)) in exps.chunks_exact(2).zip(limits) {
            let per_leg = limit.torque_of_exps([pair[0], pair[1]]);
            t[j] = self.legs * per_leg + self.joint_damping * u[j];
        }
        t
    }

    /// Diagonals of `dT/dq` and `dT/du`.
    pub fn partials(&self, q: [f64; 4], _u: [f64; 4]) -> Partials {
        let mut p = Partials::default();
        for (j, limit) in self.limits() {
            p.dq[j] = self.legs * limit.slope(q[j]);
            p.du[j] = self.joint_damping;
        }
        p
    }

    /// Checks that every constant is finite, and `legs` and `joint_damping`
    /// are not negative.
    pub fn validate(&self) -> Result<(), InvalidConstant> {
        non_negative("legs", self.legs)?;
        non_negative("joint_damping", self.joint_damping)?;
        self.ankle.validate("ankle")?;
        self.knee.validate("knee")?;
        self.hip.validate("hip")
    }
}

impl Default for Ligaments {
    fn default() -> Self {
        Self::ANDERSON_PANDY_1999
    }
}

/// Diagonals of the Jacobians of the passive torques: `dq[j] = dT_j/dq_j`,
/// `du[j] = dT_j/du_j` (all off-diagonal entries are zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Partials {
    pub dq: [f64; 4],
    pub du: [f64; 4],
}

/// The passive torques switched on for a simulation (the lab's "Ground" and
/// "Ligament" checkboxes): each `None` is off. `Passive::default()` is both
/// off, as in the lab.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Passive {
    pub ground: Option<GroundContact>,
    pub ligaments: Option<Ligaments>,
}

impl Passive {
    /// Both off.
    pub const NONE: Self = Self {
        ground: None,
        ligaments: None,
    };

    /// The reference constants for whichever of the two are switched on.
    pub fn reference(ground: bool, ligament: bool) -> Self {
        Self {
            ground: ground.then_some(GroundContact::BOBBERT_VAN_SOEST),
            ligaments: ligament.then_some(Ligaments::ANDERSON_PANDY_1999),
        }
    }

    /// Total passive extension torques `[toe, ankle, knee, hip]`, N m.
    pub fn torque(&self, q: [f64; 4], u: [f64; 4]) -> [f64; 4] {
        let mut t = match &self.ligaments {
            Some(l) => l.torque(q, u),
            None => [0.0; 4],
        };
        if let Some(g) = &self.ground {
            t[TOE] += g.torque(q[TOE], u[TOE]);
        }
        t
    }

    /// Diagonals of `dT/dq` and `dT/du` of [`Passive::torque`].
    pub fn partials(&self, q: [f64; 4], u: [f64; 4]) -> Partials {
        let mut p = match &self.ligaments {
            Some(l) => l.partials(q, u),
            None => Partials::default(),
        };
        if let Some(g) = &self.ground {
            let (dq, du) = g.partials(q[TOE], u[TOE]);
            p.dq[TOE] += dq;
            p.du[TOE] += du;
        }
        p
    }
}

/// A passive-torque constant that is not usable; `key` is its dotted name
/// inside its table (e.g. `knee.flexion_stop.rate`).
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidConstant {
    pub key: String,
    pub problem: &'static str,
}

impl fmt::Display for InvalidConstant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` {}", self.key, self.problem)
    }
}

impl std::error::Error for InvalidConstant {}

fn finite(prefix: &str, name: &str, x: f64) -> Result<(), InvalidConstant> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(InvalidConstant {
            key: format!("{prefix}.{name}"),
            problem: "must be a finite number",
        })
    }
}

fn non_negative(key: &str, x: f64) -> Result<(), InvalidConstant> {
    if !x.is_finite() {
        Err(InvalidConstant {
            key: key.to_string(),
            problem: "must be a finite number",
        })
    } else if x < 0.0 {
        Err(InvalidConstant {
            key: key.to_string(),
            problem: "must not be negative",
        })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The reference formulas of jumper-model.md, written out again here
    // independently of the data tables above.
    fn ankle_reference(q2: f64) -> f64 {
        2.0 * (-0.4926 + 4.0 * (8.0 * (q2 - 0.2618)).exp() - 1.0 * (-22.0 * (q2 + 0.4712)).exp())
    }
    fn knee_reference(q3: f64) -> f64 {
        2.0 * (-6.09 * (-33.94 * (q3 + 0.13)).exp() + 11.03 * (11.33 * (q3 - 2.40)).exp())
    }
    fn hip_reference(q4: f64) -> f64 {
        2.0 * (2.44 * (5.05 * (q4 - 1.81)).exp() - 1.51 * (-21.88 * (q4 + 0.47)).exp())
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn ground_torque_values() {
        let g = GroundContact::default();
        // 30000 * 0.01 + 300 * 0.5
        assert_eq!(g.torque(0.01, 0.5), 450.0);
        // 30000 * 0.002 + 300 * 0 = 60
        assert!(close(g.torque(0.002, 0.0), 60.0, 1e-15));
        // Lifting off fast: 30000 * 0.01 - 300 * 2 < 0, the floor does not pull.
        assert_eq!(g.torque(0.01, -2.0), 0.0);
        assert_eq!(g.partials(0.01, -2.0), (0.0, 0.0));
        assert_eq!(g.partials(0.01, 0.5), (30_000.0, 300.0));
    }

    #[test]
    fn ground_torque_sign_rules() {
        let g = GroundContact::BOBBERT_VAN_SOEST;
        for i in -50..=50 {
            let q1 = i as f64 * 1e-3;
            for k in -20..=20 {
                let u1 = k as f64 * 0.5;
                let t = g.torque(q1, u1);
                assert!(t >= 0.0, "negative ground torque at q1={q1}, u1={u1}");
                if q1 <= 0.0 {
                    assert_eq!(t, 0.0, "ground torque with the heel up, q1={q1}");
                }
            }
        }
        // Landing with speed: the damper acts at once (the lab's jump of c u1).
        assert!(g.torque(1e-9, 1.0) > 299.0);
    }

    #[test]
    fn ligament_values_match_the_reference_formulas() {
        let l = Ligaments::ANDERSON_PANDY_1999;
        for &(q2, q3, q4) in &[
            (0.52, 2.5, 1.57),
            (-0.6, -0.2, -0.6),
            (0.3, 1.3962634, 2.0),
            (0.0, 0.0, 0.0),
            (-0.4, 2.6, -0.3),
        ] {
            let t = l.torque([0.1, q2, q3, q4], [0.0; 4]);
            assert_eq!(t[TOE], 0.0);
            assert!(close(t[ANKLE], ankle_reference(q2), 1e-14), "ankle {q2}");
            assert!(close(t[KNEE], knee_reference(q3), 1e-14), "knee {q3}");
            assert!(close(t[HIP], hip_reference(q4), 1e-14), "hip {q4}");
        }
        // The knee at 2.5 rad, by hand: 2 * 11.03 * exp(11.33 * 0.1) =
        // 22.06 * 3.10500... = 68.4954 (the extension-stop term is ~1e-38).
        let knee = l.torque([0.0, 0.0, 2.5, 0.0], [0.0; 4])[KNEE];
        assert!((knee - 22.06 * 1.133_f64.exp()).abs() < 1e-9, "{knee}");
        assert!((knee - 68.4954).abs() < 1e-4, "{knee}");
    }

    #[test]
    fn ligaments_push_back_from_the_limits() {
        let l = Ligaments::default();
        let at = |j: usize, q: f64| {
            let mut qs = [0.0; 4];
            qs[j] = q;
            l.torque(qs, [0.0; 4])[j]
        };
        // Hyperextension: a flexion torque (negative extension torque) that
        // grows the further the joint goes.
        for j in [ANKLE, KNEE, HIP] {
            assert!(at(j, -0.6) < -1.0, "joint {j} at -0.6 rad: {}", at(j, -0.6));
            assert!(at(j, -0.7) < at(j, -0.6));
        }
        // The knee torque is negative for every hyperextended angle and
        // grows steeply: about -0.15 N m at q3 = 0, -131 N m at q3 = -0.2.
        for i in 1..=30 {
            assert!(at(KNEE, -0.01 * i as f64) < 0.0);
        }
        assert!(at(KNEE, -0.2) < -100.0);
        // Deep flexion: an extension torque.
        assert!(at(ANKLE, 0.6) > 10.0);
        assert!(at(KNEE, 2.6) > 50.0);
        assert!(at(HIP, 2.2) > 10.0);
        // Mid-range: small (at the ankle the offset cancels the flexion-stop
        // term at q2 = 0).
        assert!(at(KNEE, 1.0).abs() < 0.01);
        assert!(at(HIP, 0.5).abs() < 0.5);
        assert!(at(ANKLE, 0.0).abs() < 1e-3);
        assert!((at(KNEE, 0.0) + 0.1477).abs() < 1e-4);
    }

    #[test]
    fn joint_damping_opposes_motion() {
        let l = Ligaments {
            joint_damping: 0.1,
            ..Ligaments::default()
        };
        let q = [0.0, 0.5, 1.4, 1.6];
        let u = [5.0, 2.0, -3.0, 4.0];
        let still = l.torque(q, [0.0; 4]);
        let moving = l.torque(q, u);
        assert_eq!(moving[TOE], 0.0, "no damping on the toe");
        for j in [ANKLE, KNEE, HIP] {
            // Extension torque 0.1 u: generalized force -0.1 u opposes u.
            assert!(close(moving[j] - still[j], 0.1 * u[j], 1e-12));
        }
    }

    fn central_difference(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn partials_match_finite_differences() {
        let passive = Passive {
            ground: Some(GroundContact::default()),
            ligaments: Some(Ligaments {
                joint_damping: 0.1,
                ..Ligaments::default()
            }),
        };
        let states = [
            ([0.003, 0.5, 2.5, 1.6], [0.4, -1.0, 2.0, 0.5]),
            ([-0.01, -0.6, -0.1, -0.5], [1.0, 3.0, -2.0, -1.0]),
            ([0.02, 0.1, 0.9, 2.1], [-0.5, 0.0, 0.0, 0.0]),
        ];
        for (q, u) in states {
            let p = passive.partials(q, u);
            for j in 0..4 {
                let tq = |x: f64| {
                    let mut qq = q;
                    qq[j] = x;
                    passive.torque(qq, u)[j]
                };
                let tu = |x: f64| {
                    let mut uu = u;
                    uu[j] = x;
                    passive.torque(q, uu)[j]
                };
                let fd_q = central_difference(tq, q[j], 1e-6);
                let fd_u = central_difference(tu, u[j], 1e-6);
                assert!(
                    close(p.dq[j], fd_q, 1e-6),
                    "dT{j}/dq{j}: {} vs {fd_q}",
                    p.dq[j]
                );
                assert!(
                    close(p.du[j], fd_u, 1e-6),
                    "dT{j}/du{j}: {} vs {fd_u}",
                    p.du[j]
                );
                // Off-diagonal entries are zero: T_j does not depend on q_i.
                for i in (0..4).filter(|&i| i != j) {
                    let mut qq = q;
                    qq[i] += 1e-3;
                    assert_eq!(passive.torque(qq, u)[j], passive.torque(q, u)[j]);
                }
            }
        }
    }

    #[test]
    fn switches_combine() {
        let q = [0.01, -0.6, -0.2, -0.6];
        let u = [1.0, 0.0, 0.0, 0.0];
        assert_eq!(Passive::default().torque(q, u), [0.0; 4]);
        assert_eq!(Passive::NONE, Passive::reference(false, false));
        let ground = Passive::reference(true, false).torque(q, u);
        assert_eq!(ground, [30_000.0 * 0.01 + 300.0, 0.0, 0.0, 0.0]);
        let lig = Passive::reference(false, true).torque(q, u);
        assert_eq!(lig[TOE], 0.0);
        assert!(close(lig[KNEE], knee_reference(-0.2), 1e-14));
        let both = Passive::reference(true, true).torque(q, u);
        for j in 0..4 {
            assert_eq!(both[j], ground[j] + lig[j]);
        }
    }

    #[test]
    fn validation_names_the_constant() {
        assert!(Ligaments::default().validate().is_ok());
        assert!(GroundContact::default().validate().is_ok());
        let mut l = Ligaments::default();
        l.knee.flexion_stop.rate = f64::NAN;
        let e = l.validate().unwrap_err();
        assert_eq!(e.key, "knee.flexion_stop.rate");
        assert_eq!(
            e.to_string(),
            "`knee.flexion_stop.rate` must be a finite number"
        );
        let g = GroundContact {
            stiffness: -1.0,
            damping: 300.0,
        };
        assert_eq!(g.validate().unwrap_err().key, "stiffness");
    }
}
