//! The summary of a simulation (the lab's reporting area): jump height,
//! final and minimum ground forces, take-off time and joint-limit violations.

use serde::Serialize;
use std::fmt::Write;

use crate::optimize::envelope::{Excursion, NodeBeyondPeak};
use crate::passive;
use crate::settings::CURVES;
use crate::simulate::{Jumper, Sample};

/// Anatomical range of one joint, degrees, in this model's angles (positive
/// in flexion, jumper-model.md). `extension` is the hyperextension limit
/// (lower bound), `flexion` the extreme-flexion limit (upper bound).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointRange {
    pub extension_deg: f64,
    pub flexion_deg: f64,
}

/// Joint ranges, toe, ankle, knee, hip (issue 6, "joint angles within
/// anatomical ranges": no hyperextension, knee and hip at least 0, ankle at
/// least -50 degrees; no extreme flexion, ankle at most 45, knee at most 145,
/// hip at most 130, toe at least -70 degrees). The toe's flexion limit is 0:
/// flexing the toe rotates the foot into the floor (jumper-model.md: q1
/// positive puts the heel below the floor).
pub const JOINT_RANGES: [JointRange; 4] = [
    JointRange {
        extension_deg: -70.0,
        flexion_deg: 0.0,
    },
    JointRange {
        extension_deg: -50.0,
        flexion_deg: 45.0,
    },
    JointRange {
        extension_deg: 0.0,
        flexion_deg: 145.0,
    },
    JointRange {
        extension_deg: 0.0,
        flexion_deg: 130.0,
    },
];

/// How far past a limit a joint must go to count, degrees: well above the
/// round-off and integration error of a joint held at its limit (about 1e-6
/// degrees), well below anything visible in the plots.
pub const LIMIT_TOLERANCE_DEG: f64 = 0.01;

/// Which side of a joint's range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitKind {
    Hyperextension,
    Hyperflexion,
}

/// One limit watched during a simulation (an event function of the angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitCheck {
    /// Joint index (toe 0, ankle 1, knee 2, hip 3).
    pub joint: usize,
    pub kind: LimitKind,
    /// The limit, rad.
    pub limit: f64,
}

impl LimitCheck {
    /// Positive inside the range (with the tolerance), zero on the edge,
    /// negative past it.
    #[inline]
    pub fn margin(&self, q: f64) -> f64 {
        let tol = LIMIT_TOLERANCE_DEG.to_radians();
        match self.kind {
            LimitKind::Hyperextension => q - (self.limit - tol),
            LimitKind::Hyperflexion => (self.limit + tol) - q,
        }
    }
}

/// The limits watched with these passive torques: every joint's
/// hyperextension and flexion limits of [`JOINT_RANGES`], except that the
/// toe's flexion limit (the foot rotating into the floor) is watched only
/// with the ground torque off: with it on, the small penetration is how the
/// contact model pushes back.
pub fn limit_checks(passive: &passive::Passive) -> Vec<LimitCheck> {
    let mut checks = Vec::with_capacity(2 * JOINT_RANGES.len());
    for (joint, range) in JOINT_RANGES.iter().enumerate() {
        checks.push(LimitCheck {
            joint,
            kind: LimitKind::Hyperextension,
            limit: range.extension_deg.to_radians(),
        });
        if joint == passive::TOE && passive.ground.is_some() {
            continue;
        }
        checks.push(LimitCheck {
            joint,
            kind: LimitKind::Hyperflexion,
            limit: range.flexion_deg.to_radians(),
        });
    }
    checks
}

/// A joint that went past a limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitViolation {
    pub joint: &'static str,
    pub limit_deg: f64,
    /// First time past the limit, s.
    pub time: f64,
    /// The most extreme angle in the time series (or at the crossing), degrees.
    pub extreme_deg: f64,
}

/// The numbers the lab reports, and a few more.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Seed Eq. 4, m above standing.
    pub max_jump_height: f64,
    /// Time of the last sample, s (the duration unless the simulation failed).
    pub final_time: f64,
    /// Mass-centre height H(tf), m.
    pub final_height: f64,
    /// Hdot(tf), m/s.
    pub final_vertical_velocity: f64,
    /// H at q = 0, m.
    pub standing_height: f64,
    /// F_N(tf), N.
    pub final_normal_force: f64,
    /// F_T(tf), N.
    pub final_tangential_force: f64,
    /// Smallest F_N over the time series, N.
    pub min_normal_force: f64,
    pub min_normal_force_time: f64,
    /// Largest F_N over the time series, N.
    pub max_normal_force: f64,
    pub max_normal_force_time: f64,
    /// Body weight m_total g, N.
    pub body_weight: f64,
    /// First time F_N reaches zero before the end (located on the dense
    /// output), s; 0 if it starts at or below zero. Not by itself a
    /// take-off, which needs F_T near zero too (jumper-model.md;
    /// [`Summary::clean_takeoff`] checks both at the final time): at task
    /// 1's 0.461 s F_N is zero while F_T is 192 N.
    pub normal_force_zero_time: Option<f64>,
    /// Highest heel height above the floor over the time series, m, and
    /// when (task 9 asks whether the heel rises; 0 with the foot flat).
    pub max_heel_height: f64,
    pub max_heel_height_time: f64,
    pub hyperextension: Vec<LimitViolation>,
    pub hyperflexion: Vec<LimitViolation>,
}

/// Final forces below this fraction of body weight count as near zero: a
/// clean take-off (2 %, about 16 N for the default jumper: well above the
/// integration error, well below anything the force plot shows).
pub const NEAR_ZERO_FRACTION: f64 = 0.02;

/// A normal force below minus this fraction of body weight counts as the
/// ground pulling: 0.2 % (1.6 N for the default jumper) is above the
/// optimizer's default force tolerance (1 N), so a jump it calls feasible
/// passes, and far below any pull the force plot shows.
pub const PULL_FRACTION: f64 = 0.002;

/// A heel higher than this above the floor has risen, m (the flat foot's
/// heel is at 0 up to rounding; with the ground torque it sinks a little).
pub const HEEL_RISE: f64 = 1e-6;

/// Event index of the F_N = 0 event in [`crate::simulate`] (limit checks follow).
pub const NORMAL_FORCE_EVENT: usize = 0;

/// The summary of `samples` (at least one), with the located `events`
/// (event index, time): index [`NORMAL_FORCE_EVENT`] is F_N falling through
/// zero, index `1 + i` is `limits[i]` crossed.
pub fn summarize(
    jumper: &Jumper,
    samples: &[Sample],
    events: &[(usize, f64)],
    limits: &[LimitCheck],
) -> Summary {
    let model = jumper.model();
    let body_weight = model.total_mass() * model.params().g;
    let nan = f64::NAN;
    let last = samples.last();
    let (final_time, h, hdot, fn_end, ft_end) = last.map_or((0.0, nan, nan, nan, nan), |s| {
        (
            s.t,
            s.com[1],
            s.com_velocity[1],
            s.normal_force,
            s.tangential_force,
        )
    });
    let extreme = |better: fn(f64, f64) -> bool| {
        samples.iter().fold((nan, nan), |(best, tb), s| {
            if best.is_nan() || better(s.normal_force, best) {
                (s.normal_force, s.t)
            } else {
                (best, tb)
            }
        })
    };
    let (min_f, min_t) = extreme(|a, b| a < b);
    let (max_f, max_t) = extreme(|a, b| a > b);
    let normal_force_zero_time = match samples.first() {
        Some(s) if s.normal_force <= 0.0 => Some(s.t),
        _ => events
            .iter()
            .find(|&&(i, t)| i == NORMAL_FORCE_EVENT && t < final_time)
            .map(|&(_, t)| t),
    };
    let (max_heel_height, max_heel_height_time) = highest_heel(samples);
    let mut hyperextension = Vec::new();
    let mut hyperflexion = Vec::new();
    for (i, check) in limits.iter().enumerate() {
        if let Some(v) = violation(check, 1 + i, samples, events) {
            match check.kind {
                LimitKind::Hyperextension => hyperextension.push(v),
                LimitKind::Hyperflexion => hyperflexion.push(v),
            }
        }
    }
    Summary {
        max_jump_height: jumper.jump_height(h, hdot),
        final_time,
        final_height: h,
        final_vertical_velocity: hdot,
        standing_height: jumper.standing_height(),
        final_normal_force: fn_end,
        final_tangential_force: ft_end,
        min_normal_force: min_f,
        min_normal_force_time: min_t,
        max_normal_force: max_f,
        max_normal_force_time: max_t,
        body_weight,
        normal_force_zero_time,
        max_heel_height,
        max_heel_height_time,
        hyperextension,
        hyperflexion,
    }
}

/// The heel's highest height over `samples` and its time (the first
/// sample's when it never rises).
fn highest_heel(samples: &[Sample]) -> (f64, f64) {
    let Some(heel) = crate::eom::POINTS.iter().position(|&p| p == "heel") else {
        return (f64::NAN, f64::NAN);
    };
    samples.iter().fold((f64::NAN, f64::NAN), |(best, at), s| {
        let y = s.points[heel][1];
        if best.is_nan() || y > best {
            (y, s.t)
        } else {
            (best, at)
        }
    })
}

/// The first crossing of `check` (already past it at the start counts at t0).
fn violation(
    check: &LimitCheck,
    event: usize,
    samples: &[Sample],
    events: &[(usize, f64)],
) -> Option<LimitViolation> {
    let first = samples.first()?;
    let time = if check.margin(first.q[check.joint]) < 0.0 {
        first.t
    } else {
        events.iter().find(|&&(i, _)| i == event)?.1
    };
    let angles = samples.iter().map(|s| s.q[check.joint]);
    let extreme = match check.kind {
        LimitKind::Hyperextension => angles.fold(check.limit, f64::min),
        LimitKind::Hyperflexion => angles.fold(check.limit, f64::max),
    };
    Some(LimitViolation {
        joint: CURVES[check.joint],
        limit_deg: check.limit.to_degrees(),
        time,
        extreme_deg: extreme.to_degrees(),
    })
}

impl Summary {
    /// The lab's checks of a jump a body could make that this one fails,
    /// one sentence each (empty: none failed): the ground never pulls, no
    /// joint goes past its range, and the final forces are near zero (a
    /// clean take-off). `jumper simulate` prints them; the simulator shows
    /// them under the animation.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.ground_pulls() {
            w.push(format!(
                "F_N is negative at some time (min {} N at t = {:.3} s): the ground would have to pull",
                Num(self.min_normal_force, 2),
                self.min_normal_force_time
            ));
        }
        for v in &self.hyperextension {
            w.push(format!(
                "The {} is hyperextended: past {:.1}° from t = {:.3} s (extreme {}°)",
                v.joint,
                v.limit_deg,
                v.time,
                Num(v.extreme_deg, 1)
            ));
        }
        for v in &self.hyperflexion {
            w.push(format!(
                "The {} is hyperflexed: past {:.1}° from t = {:.3} s (extreme {}°)",
                v.joint,
                v.limit_deg,
                v.time,
                Num(v.extreme_deg, 1)
            ));
        }
        if !self.clean_takeoff() {
            let tol = NEAR_ZERO_FRACTION * self.body_weight;
            w.push(format!(
                "Final forces are not near zero (|F| > {tol:.0} N, {:.0}% of body weight): no clean take-off",
                NEAR_ZERO_FRACTION * 100.0
            ));
        }
        w
    }

    /// Whether a body could move like this: the ground never pulls and no
    /// joint goes past its range (the torques aside).
    pub fn is_possible(&self) -> bool {
        !self.ground_pulls() && self.hyperextension.is_empty() && self.hyperflexion.is_empty()
    }

    /// Whether F_N goes below zero by more than [`PULL_FRACTION`] of body
    /// weight at some time.
    pub fn ground_pulls(&self) -> bool {
        self.min_normal_force < -PULL_FRACTION * self.body_weight
    }

    /// Whether the heel leaves the floor at some time (heights below
    /// [`HEEL_RISE`] are the flat foot's rounding).
    pub fn heel_rises(&self) -> bool {
        self.max_heel_height > HEEL_RISE
    }

    /// Whether both final forces are near zero ([`NEAR_ZERO_FRACTION`]):
    /// the jumper is leaving the ground at the end.
    pub fn clean_takeoff(&self) -> bool {
        let tol = NEAR_ZERO_FRACTION * self.body_weight;
        self.final_normal_force.abs() <= tol && self.final_tangential_force.abs() <= tol
    }

    /// The human-readable report of `jumper simulate`.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let bw = self.body_weight;
        let n = Num;
        let _ = writeln!(
            s,
            "max jump height      {:>10} m   (at tf = {:.3} s: H {} m, Hdot {:+} m/s; standing {} m)",
            n(self.max_jump_height, 4),
            self.final_time,
            n(self.final_height, 4),
            n(self.final_vertical_velocity, 4),
            n(self.standing_height, 4)
        );
        let _ = writeln!(
            s,
            "final normal force   {:>10} N   ({:+} body weights)",
            n(self.final_normal_force, 2),
            n(self.final_normal_force / bw, 3)
        );
        let _ = writeln!(
            s,
            "final tangential     {:>10} N",
            n(self.final_tangential_force, 2)
        );
        let _ = writeln!(
            s,
            "min normal force     {:>10} N   at t = {:.3} s",
            n(self.min_normal_force, 2),
            self.min_normal_force_time
        );
        let _ = writeln!(
            s,
            "max normal force     {:>10} N   at t = {:.3} s ({} body weights)",
            n(self.max_normal_force, 2),
            self.max_normal_force_time,
            n(self.max_normal_force / bw, 2)
        );
        match self.normal_force_zero_time {
            Some(t) => {
                let _ = writeln!(s, "F_N first reaches 0  {t:>10.4} s");
            }
            None => {
                let _ = writeln!(
                    s,
                    "F_N first reaches 0  not before t = {:.3} s{}",
                    self.final_time,
                    if self.clean_takeoff() {
                        " (both forces near zero there: taking off at the end)"
                    } else {
                        ""
                    }
                );
            }
        }
        if self.heel_rises() {
            let _ = writeln!(
                s,
                "heel rises to        {:>10} m   at t = {:.3} s",
                n(self.max_heel_height, 4),
                self.max_heel_height_time
            );
        } else {
            let _ = writeln!(s, "heel rises           no (stays on the floor)");
        }
        for (label, list) in [
            ("hyperextension", &self.hyperextension),
            ("hyperflexion", &self.hyperflexion),
        ] {
            if list.is_empty() {
                let _ = writeln!(s, "{label:<20} none");
            }
            for v in list {
                let _ = writeln!(
                    s,
                    "{label:<20} {} past {:.1} deg at t = {:.4} s (extreme {} deg)",
                    v.joint,
                    v.limit_deg,
                    v.time,
                    Num(v.extreme_deg, 2)
                );
            }
        }
        s
    }
}

/// The report's last word on the motion (`verdict` in the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The ground never pulls, joints in range, torques inside their
    /// envelopes, clean take-off.
    Jump,
    /// A motion a body could make, but the final forces are not near zero.
    NoTakeOff,
    /// A check of a real motion fails (see the warnings).
    NotPossible,
    /// The integration stopped early: no verdict on a motion not simulated
    /// to its end.
    Partial,
}

impl Verdict {
    /// The verdict on a run: `partial` when it failed before its end; a
    /// node beyond its joint's peak fails the envelope check even where no
    /// output sample shows it.
    pub fn of(
        summary: &Summary,
        excursions: &[Excursion],
        beyond: &[NodeBeyondPeak],
        partial: bool,
    ) -> Self {
        if partial {
            return Verdict::Partial;
        }
        match (
            summary.is_possible() && excursions.is_empty() && beyond.is_empty(),
            summary.clean_takeoff(),
        ) {
            (true, true) => Verdict::Jump,
            (true, false) => Verdict::NoTakeOff,
            (false, _) => Verdict::NotPossible,
        }
    }

    /// What it says, in a sentence.
    pub fn describe(self) -> &'static str {
        match self {
            Verdict::Jump => {
                "a jump a body could make: the ground never pulls, joints in range, torques \
                 inside their envelopes, clean take-off"
            }
            Verdict::NoTakeOff => {
                "a motion a body could make, but no take-off at the end (the final forces are \
                 not near zero)"
            }
            Verdict::NotPossible => "not a motion a body could make (see the warnings)",
            Verdict::Partial => "none: the integration stopped before the end (a partial run)",
        }
    }
}

/// `Num(x, decimals)`: `x` with `decimals` decimals, or in scientific
/// notation from 1e7 on: a run that blew up reaches 1e300, which fixed point
/// prints with 300 digits. Honours the width, alignment and `+` flag of its
/// format; the decimals are its own (a format's precision would truncate).
pub(crate) struct Num(pub f64, pub usize);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Num(x, decimals) = *self;
        // `-0.0` keeps its own sign (as std prints it), and NaN none.
        let sign = if f.sign_plus() && x.is_sign_positive() && !x.is_nan() {
            "+"
        } else {
            ""
        };
        let text = if x.abs() >= 1e7 {
            format!("{sign}{x:.3e}")
        } else {
            format!("{sign}{x:.decimals$}")
        };
        f.pad(&text)
    }
}

#[cfg(test)]
mod num_tests {
    use super::Num;

    #[test]
    fn huge_numbers_print_in_scientific_notation_and_keep_the_format() {
        assert_eq!(format!("{:>10}", Num(0.29265, 4)), "    0.2927");
        assert_eq!(format!("{:+}", Num(0.5, 3)), "+0.500");
        assert_eq!(format!("{:+}", Num(-0.5, 3)), "-0.500");
        assert_eq!(format!("{:>10}", Num(6.4e300, 2)), " 6.400e300");
        assert_eq!(format!("{}", Num(-2.5e7, 2)), "-2.500e7");
        assert_eq!(format!("{}", Num(f64::NAN, 2)), "NaN");
        assert_eq!(format!("{:+}", Num(-0.0, 2)), format!("{:+.2}", -0.0));
    }
}
