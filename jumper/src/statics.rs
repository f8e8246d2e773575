//! Static initialization (the lab's Initialize button): the joint torques
//! that hold a pose still.
//!
//! The equations of motion with the passive torques are
//! `M(q) u' + c(q, u) + g(q) = B (T + T_p(q, u))`, where `B` is the actuator
//! map (`-I` for this model: torques positive in extension) and the passive
//! torques `T_p` use the same sign rule as the actuator torques `T`, so they
//! enter through the same map. At rest, `u = 0` and `u' = 0`; the
//! Coriolis/centripetal vector is quadratic in the speeds, so `c(q, 0) = 0`
//! (evaluated anyway, not assumed), and
//!
//! `B T = c(q, 0) + g(q) - B T_p(q, 0)`, i.e. `T = B^-1 (c + g) - T_p` .
//!
//! With `B = -I` this is `T = -(c + g) - T_p`: in the default squat gravity
//! pulls every joint into flexion (`g < 0`, the potential energy falls as the
//! joints flex), so the holding torques are extensor torques, positive.

use nalgebra::{SMatrix, SVector};
use std::fmt;

use crate::eom::{Model, NA, NQ};
use crate::passive;
use crate::settings::{self, Controls, Pose, Settings};

/// Why no static torques could be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum StaticsError {
    /// The actuator map `B` is not invertible: some coordinate has no actuator.
    SingularActuatorMap,
    /// A pose angle is NaN or infinite (`joint` names it).
    NonFinitePose { joint: &'static str, value: f64 },
    /// The torque of `joint` came out NaN or infinite (a number of the body
    /// or of a passive torque overflowed).
    NonFiniteTorque { joint: &'static str },
}

impl fmt::Display for StaticsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StaticsError::SingularActuatorMap => write!(
                f,
                "static initialization: the actuator map is singular (not every joint is actuated)"
            ),
            StaticsError::NonFinitePose { joint, value } => write!(
                f,
                "static initialization: the {joint} angle {value} is not a finite number"
            ),
            StaticsError::NonFiniteTorque { joint } => write!(
                f,
                "static initialization: the {joint} torque is not finite at this pose (a number \
                 of the body, such as a [model] mass, or a passive torque overflowed)"
            ),
        }
    }
}

impl std::error::Error for StaticsError {}

/// The actuator torques `[toe, ankle, knee, hip]` (N m, positive in extension)
/// that hold the joint angles `q` (rad) still with zero speeds, given the
/// passive torques switched on.
pub fn static_torques(
    model: &Model,
    passive: &passive::Passive,
    q: [f64; NQ],
) -> Result<[f64; NA], StaticsError> {
    for (j, &value) in q.iter().enumerate() {
        if !value.is_finite() {
            return Err(StaticsError::NonFinitePose {
                joint: settings::CURVES[j],
                value,
            });
        }
    }
    let qv = SVector::<f64, NQ>::from(q);
    let zero = SVector::<f64, NQ>::zeros();
    let e = model.eom(&qv, &zero);
    let b: SMatrix<f64, NQ, NA> = model.actuator_map();
    let t_passive = SVector::<f64, NA>::from(passive.torque(q, [0.0; NQ]));
    // B T = c + g - B T_p  (see the module documentation).
    let rhs = e.coriolis + e.gravity - b * t_passive;
    let t = b
        .lu()
        .solve(&rhs)
        .ok_or(StaticsError::SingularActuatorMap)?;
    let mut out = [0.0; NA];
    for (j, (o, &v)) in out.iter_mut().zip(t.iter()).enumerate() {
        if !v.is_finite() {
            return Err(StaticsError::NonFiniteTorque {
                joint: settings::CURVES[j],
            });
        }
        *o = v;
    }
    Ok(out)
}

/// `settings` with every control node set to the static torques of its pose
/// and passive selection (overrides of the passive constants are kept, as is
/// the duration).
pub fn initialize(model: &Model, settings: &Settings) -> Result<Settings, StaticsError> {
    let torques = static_torques(model, &settings.passive.model(), settings.pose.q0())?;
    Ok(Settings {
        controls: Controls::constant(settings.controls.duration, torques),
        ..settings.clone()
    })
}

/// Whether the curves are a static hold (every curve constant, as
/// Initialize writes them) of something other than these settings: after a
/// change of pose, passive torques or body (the model file or `[model]`)
/// the jumper no longer starts at rest, and Initialize (`jumper init
/// --settings FILE`) would fix it. Within [`STALE_HOLD_NM`], so a file
/// whose static torques are rounded to 0.1 N m still counts as holding.
pub fn static_hold_is_stale(settings: &Settings) -> bool {
    let curves = settings.controls.curves();
    if !curves.iter().all(|c| c.iter().all(|&v| v == c[0])) {
        return false;
    }
    initialize(&settings.model(), settings).is_ok_and(|s| {
        s.controls
            .curves()
            .iter()
            .zip(curves)
            .any(|(held, now)| (held[0] - now[0]).abs() > STALE_HOLD_NM)
    })
}

/// Tolerance of [`static_hold_is_stale`], N m.
pub const STALE_HOLD_NM: f64 = 0.05;

/// A statically initialized settings file for a pose (degrees) and the
/// passive switches, with the lab's 0.5 s duration, the reference passive
/// constants and the model file's parameters: what `jumper init` writes
/// without `--param`.
pub fn initial_settings(
    pose: Pose,
    ground: bool,
    ligament: bool,
) -> Result<Settings, StaticsError> {
    let settings = Settings {
        pose,
        passive: settings::Passive {
            ground,
            ligament,
            ground_contact: None,
            ligaments: None,
        },
        controls: Controls::default(),
        ..Settings::default()
    };
    initialize(&settings.model(), &settings)
}
