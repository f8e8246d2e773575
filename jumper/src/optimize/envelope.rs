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
//!
//! The optimizer imposes it; Simulation mode only checks it
//! ([`Envelopes::excursions`], [`check`]) and warns, in `jumper simulate`
//! and in the simulator, where a jump's torques leave it.

use serde::{Deserialize, Serialize};

use super::InvalidOptimizeSetting;
use crate::settings::{CURVES, NODES, Settings};
use crate::simulate::{Sample, SimError, SimErrorKind};
use crate::summary::Num;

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

/// Default curvature `k` = 0.3: inside the range of every source of
/// `SOURCES.md` (Anderson et al. 2007's knee 0.33; Jackson's and Rottier's
/// 0.15-0.50, median of the extensors about 0.27). It gives a peak joint
/// power of 0.1053 T0 w_max.
pub const DEFAULT_CURVATURE: f64 = 0.3;
/// Eccentric asymptote `E = 1.4 T0`: issue 6's "about 1.4 T0". Yeadon,
/// King & Wilson (2006) fit this ratio per subject, but their values could
/// not be read here (SOURCES.md, "Not found"), so 1.4 is the choice,
/// not a cited number.
pub const DEFAULT_ECCENTRIC_RATIO: f64 = 1.4;
/// Eccentric-to-concentric slope ratio at zero speed, 4.3: the value of the
/// Yeadon form (Yeadon, King & Wilson 2006, J Biomech 39:476-482) as
/// biorbd implements it (SOURCES.md; the paper's own table not read).
pub const DEFAULT_ECCENTRIC_SLOPE_RATIO: f64 = 4.3;

impl Envelopes {
    /// The defaults, both legs lumped (twice one leg), as recommended in
    /// `optimize/SOURCES.md` (where every number is traced):
    /// - isometric torques T0 of hip, knee and ankle, both directions:
    ///   Anderson, Madigan & Nussbaum (2007), J Biomech 40:3105-3113, young
    ///   men's Table 3 means (transcribed in RBDL's
    ///   `Millard2016TorqueMuscle.cc`), scaled by `m g h` of this model's
    ///   82.253 kg, 1.80 m body: hip extension 470, knee extension 470,
    ///   ankle extension (plantar flexion) 280, hip flexion 330, knee
    ///   flexion 250, ankle flexion 96 N m;
    /// - maximum speeds: knee extension 20 and flexion 26.6, ankle flexion
    ///   17.3 rad/s from the same fits; hip extension 9.0 and flexion 9.2
    ///   rad/s from Jackson (2010), the gymnast set of Millard's RBDL
    ///   models (Anderson's hip curves do not reach zero properly); ankle
    ///   extension 30.8 rad/s from Rottier's torque-driven sprinting model
    ///   (2022, the only value found). The hip extension value is the
    ///   least certain (sources give 6.5-26 rad/s);
    /// - the toe "actuator" (the floor's centre of pressure under a flat
    ///   foot and the toe flexors, no source found): 300 N m and 20 rad/s
    ///   extension, 60 N m and 20 rad/s flexion, an estimate (body weight
    ///   times a 0.2 m foot is about 160 N m).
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
            extension_t0: 280.0,
            extension_omega_max: 30.8,
            flexion_t0: 96.0,
            flexion_omega_max: 17.3,
        },
        knee: JointEnvelope {
            extension_t0: 470.0,
            extension_omega_max: 20.0,
            flexion_t0: 250.0,
            flexion_omega_max: 26.6,
        },
        hip: JointEnvelope {
            extension_t0: 470.0,
            extension_omega_max: 9.0,
            flexion_t0: 330.0,
            flexion_omega_max: 9.2,
        },
    };

    /// The defaults before `SOURCES.md` (extension T0 equal to the constant
    /// bounds of issue 6's independent solution, maximum speeds estimated):
    /// kept to compare with results computed with them (the collocation
    /// benchmark of `bench/python`).
    pub const PREVIOUS: Envelopes = Envelopes {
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
        self.limits_with(joint, u, Self::torque)
    }

    /// [`Envelopes::limits`] with another curve in place of the hyperbola
    /// ([`Envelopes::torque`]'s arguments: `t0`, `omega_max`, the speed in
    /// the torque's own direction): the one place that says extending at
    /// speed `w` is `u = -w` and flexion torques are negative.
    #[inline]
    pub fn limits_with(
        &self,
        joint: usize,
        u: f64,
        curve: impl Fn(&Self, f64, f64, f64) -> f64,
    ) -> (f64, f64) {
        let j = self.joints()[joint.min(3)];
        let max_ext = curve(self, j.extension_t0, j.extension_omega_max, -u);
        let max_flex = curve(self, j.flexion_t0, j.flexion_omega_max, u);
        (-max_flex, max_ext)
    }

    /// How far `torque` lies outside the envelope of `joint` at speed `u`,
    /// N m (0 inside; infinite for a NaN torque or speed, which is outside
    /// by any measure).
    pub fn excess(&self, joint: usize, u: f64, torque: f64) -> f64 {
        let (lo, hi) = self.limits(joint, u);
        let e = (torque - hi).max(lo - torque);
        if e.is_nan() {
            f64::INFINITY
        } else {
            e.max(0.0)
        }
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
                problem: problem.to_string(),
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
                        problem: "must be a positive number".to_string(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Where one joint's actuator torque leaves its envelope in a simulated
/// motion: what Simulation mode warns about (a warning, not a clamp: the
/// simulation runs the torques as given).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Excursion {
    /// The joint (`toe`, `ankle`, `knee`, `hip`).
    pub joint: &'static str,
    /// The largest distance outside the envelope, N m.
    pub excess: f64,
    /// The time of it, s.
    pub time: f64,
    /// The torque there, N m (positive in extension).
    pub torque: f64,
    /// The admissible interval there, `[min, max]` N m, at that sample's
    /// joint speed.
    pub min: f64,
    pub max: f64,
    /// When the torque first leaves the envelope by more than the
    /// tolerance, s.
    pub first_time: f64,
}

impl Excursion {
    /// One line for a report: which joint, by how much, when.
    pub fn describe(&self) -> String {
        let n = |x| Num(x, 1);
        format!(
            "the {} torque leaves its torque-velocity envelope by {} N m at t = {:.3} s \
             ({} N m; {} to {} N m allowed at that speed), outside from t = {:.3} s",
            self.joint,
            n(self.excess),
            self.time,
            n(self.torque),
            n(self.min),
            n(self.max),
            self.first_time
        )
    }

    /// A shorter line for the window, whose editor draws the envelope.
    pub fn brief(&self) -> String {
        format!(
            "The {} torque leaves its torque-velocity envelope by {} N m at t = {:.3} s",
            self.joint,
            Num(self.excess, 0),
            self.time
        )
    }
}

impl Envelopes {
    /// Each joint's largest excursion beyond `tolerance` (N m) outside its
    /// envelope over `samples` (the actuator torque against the limits at
    /// the sample's own joint speed), in joint order; empty when every
    /// torque is inside. The optimizer's `assess` applies the same test
    /// ([`Envelopes::excess`]).
    pub fn excursions(&self, samples: &[Sample], tolerance: f64) -> Vec<Excursion> {
        let mut out: Vec<Excursion> = Vec::new();
        for (j, joint) in CURVES.iter().enumerate() {
            let mut worst: Option<Excursion> = None;
            for s in samples {
                let torque = s.actuator[j];
                let excess = self.excess(j, s.u[j], torque);
                if excess <= tolerance {
                    continue;
                }
                let (min, max) = self.limits(j, s.u[j]);
                let first_time = worst.map_or(s.t, |w| w.first_time);
                if worst.is_none_or(|w| excess > w.excess) {
                    worst = Some(Excursion {
                        joint,
                        excess,
                        time: s.t,
                        torque,
                        min,
                        max,
                        first_time,
                    });
                }
            }
            out.extend(worst);
        }
        out
    }
}

/// A control node beyond the most its joint can give at any speed
/// ([`Envelopes::peak`]): no motion lets a joint make it, and a node many
/// times beyond is usually a typo (a digit too many) that makes the
/// integration fail far from the node itself.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeBeyondPeak {
    /// The joint (`toe`, `ankle`, `knee`, `hip`).
    pub joint: &'static str,
    /// The node, 0-based (the editor shows it as `node + 1`).
    pub node: usize,
    /// The node's time, s.
    pub time: f64,
    /// The node's torque, N m (positive in extension).
    pub torque: f64,
    /// The most the joint can give in that direction at any speed, N m.
    pub peak: f64,
    /// How many other nodes of the curve are beyond it too.
    pub others: usize,
}

impl NodeBeyondPeak {
    /// One line for reports and error messages.
    pub fn describe(&self) -> String {
        let others = match self.others {
            0 => String::new(),
            1 => " (and 1 more node of it)".to_string(),
            n => format!(" (and {n} more nodes of it)"),
        };
        format!(
            "{} node {} of {} (t = {:.3} s) is {} N m: at no speed can the {} give more than {} N m in {}{others}",
            self.joint,
            self.node + 1,
            NODES,
            self.time,
            Num(self.torque, 1),
            self.joint,
            Num(self.peak, 1),
            if self.torque > 0.0 {
                "extension"
            } else {
                "flexion"
            },
        )
    }
}

/// Each curve's node furthest beyond its joint's peak torque (by the
/// ratio), more than the settings' torque tolerance beyond, in joint order;
/// none when the curves are excitations (activation dynamics).
pub fn nodes_beyond_peak(settings: &Settings) -> Vec<NodeBeyondPeak> {
    if settings.activation.is_some() {
        return Vec::new();
    }
    let (envelopes, tolerance) = of_settings(settings);
    let controls = &settings.controls;
    let mut out = Vec::new();
    for (j, nodes) in controls.curves().into_iter().enumerate() {
        let (extension, flexion) = envelopes.peak(j);
        let beyond: Vec<(usize, f64, f64)> = nodes
            .iter()
            .enumerate()
            .filter_map(|(i, &torque)| {
                let peak = if torque > 0.0 { extension } else { flexion };
                (torque.abs() > peak + tolerance).then_some((i, torque, peak))
            })
            .collect();
        let worst = beyond
            .iter()
            .max_by(|a, b| (a.1.abs() / a.2).total_cmp(&(b.1.abs() / b.2)));
        if let Some(&(node, torque, peak)) = worst {
            out.push(NodeBeyondPeak {
                joint: CURVES[j],
                node,
                time: controls.node_time(node),
                torque,
                peak,
                others: beyond.len() - 1,
            });
        }
    }
    out
}

/// How many times its joint's peak a node must ask to be named as the
/// likely cause of a failed simulation: a torque a little beyond the peak
/// is a strong jump, one ten times beyond is a typo.
pub const LIKELY_CAUSE_RATIO: f64 = 10.0;

/// For the message of a simulation that failed in the integration (a huge
/// torque fails as a step size or a non-finite state, far from its node):
/// the node furthest beyond its joint's peak (by the ratio), if it asks
/// [`LIKELY_CAUSE_RATIO`] times the peak or more.
pub fn likely_cause(settings: &Settings, error: &SimError) -> Option<String> {
    if !matches!(
        error.kind,
        SimErrorKind::Integration(_) | SimErrorKind::NonFiniteTorque(_)
    ) {
        return None;
    }
    let ratio = |n: &NodeBeyondPeak| n.torque.abs() / n.peak;
    let causes: Vec<NodeBeyondPeak> = nodes_beyond_peak(settings)
        .into_iter()
        .filter(|n| ratio(n) >= LIKELY_CAUSE_RATIO)
        .collect();
    // A node after the failure, beyond the next one, did not cause it
    // (a run failing at 0.15 s blamed the node at 0.5 s).
    let spacing = settings.controls.duration / (crate::settings::NODES - 1) as f64;
    let acted = |n: &&NodeBeyondPeak| n.time <= error.t + spacing;
    let worst = |nodes: Vec<&NodeBeyondPeak>| {
        nodes
            .into_iter()
            .max_by(|a, b| ratio(a).total_cmp(&ratio(b)))
            .cloned()
    };
    worst(causes.iter().filter(acted).collect())
        .or_else(|| worst(causes.iter().collect()))
        .map(|n| format!("likely cause: {}", n.describe()))
}

/// The envelopes and the torque tolerance (N m) that `settings` asks for
/// in its `[optimize]` table, or the defaults: what Simulation mode checks
/// a jump against, so it warns exactly where `jumper optimize` would
/// reject.
pub fn of_settings(settings: &Settings) -> (Envelopes, f64) {
    let config = settings.optimize.clone().unwrap_or_default();
    (config.envelope, config.torque_tolerance)
}

/// The envelope excursions of a simulated jump of `settings`.
pub fn check(settings: &Settings, samples: &[Sample]) -> Vec<Excursion> {
    let (envelopes, tolerance) = of_settings(settings);
    envelopes.excursions(samples, tolerance)
}

impl Default for Envelopes {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes just inside and just outside the knee's extension peak (with
    /// the torque tolerance), a flexion node far beyond the hip's, and the
    /// likely cause only for the one ten times beyond.
    #[test]
    fn nodes_beyond_the_peak_are_named_worst_first() {
        let mut s = Settings::default();
        let (envelopes, tolerance) = of_settings(&s);
        let (knee_extension, _) = envelopes.peak(2);
        let (_, hip_flexion) = envelopes.peak(3);
        s.controls.knee[2] = knee_extension + 0.9 * tolerance;
        assert!(nodes_beyond_peak(&s).is_empty(), "inside the tolerance");
        s.controls.knee[2] = knee_extension + 2.0 * tolerance;
        s.controls.knee[7] = 1.5 * knee_extension;
        let beyond = nodes_beyond_peak(&s);
        assert_eq!(beyond.len(), 1);
        assert_eq!(
            (beyond[0].joint, beyond[0].node, beyond[0].others),
            ("knee", 7, 1)
        );
        assert_eq!(beyond[0].time, 0.5 * 7.0 / 9.0);
        assert_eq!(beyond[0].peak, knee_extension);
        let failed = SimError::new(
            SimErrorKind::NonFiniteTorque(crate::simulate::NonFiniteTorque {
                t: 0.1,
                joint: "hip",
                source: crate::simulate::TorqueSource::Actuator,
            }),
            0.1,
        );
        assert!(
            likely_cause(&s, &failed).is_none(),
            "1.5 times the peak is no typo"
        );
        s.controls.hip[4] = -20.0 * hip_flexion;
        let beyond = nodes_beyond_peak(&s);
        assert_eq!(beyond[1].joint, "hip");
        assert!(beyond[1].describe().contains("in flexion"));
        let cause = likely_cause(&s, &failed).expect("twenty times the peak");
        // A failure of the options is not the torques'.
        let options = SimError::new(SimErrorKind::InvalidOptions("rtol".into()), 0.0);
        assert!(likely_cause(&s, &options).is_none());
        assert!(
            cause.starts_with("likely cause: hip node 5 of 10"),
            "{cause}"
        );
        // Of two typos, the one before the failure is its cause, though
        // the later one is the larger.
        s.controls.knee[1] = 12.0 * knee_extension;
        let early = likely_cause(&s, &failed).expect("a cause");
        assert!(
            early.starts_with("likely cause: knee node 2 of 10"),
            "{early}"
        );
        let late = SimError::new(
            SimErrorKind::Integration(integrators::FailureKind::NonFinite),
            0.3,
        );
        let cause = likely_cause(&s, &late).expect("a cause");
        assert!(
            cause.starts_with("likely cause: hip node 5 of 10"),
            "{cause}"
        );
        // Excitations are no torques.
        s.activation = Some(Default::default());
        assert!(nodes_beyond_peak(&s).is_empty());
    }
}
