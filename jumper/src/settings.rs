//! Settings files: the initial pose, the passive-torque switches and the
//! control torque nodes, the unit a user saves, loads and shares (TOML).
//!
//! The schema (`format = "jumper-settings/1"`, issue 4) loads exactly as
//! written:
//!
//! ```toml
//! format = "jumper-settings/1"
//! [pose]          # initial joint angles in degrees; the toe is always 0 (foot flat); speeds start at zero
//! ankle = 30.0
//! knee = 80.0
//! hip = 90.0
//! [passive]
//! ground = false
//! ligament = false
//! [controls]      # net joint torques in N m, positive in extension; 10 nodes equally spaced over [0, duration]
//! duration = 0.5
//! toe   = [85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0]
//! ankle = [37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0]
//! knee  = [136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0]
//! hip   = [103.0, 103.0, 103.0, 103.0, 103.0, 103.0, 103.0, 103.0, 103.0, 103.0]
//! ```
//!
//! Every key above is required. Optional keys, for overriding the reference
//! passive constants (absent: the constants of `jumper-model.md`):
//! - `[passive.ground_contact]`: `stiffness`, `damping` ([`GroundContact`]);
//! - `[passive.ligaments]`: `legs`, `joint_damping`, and the tables `ankle`,
//!   `knee`, `hip`, each with `offset` (default 0) and the tables
//!   `flexion_stop` and `extension_stop` of `amplitude`, `rate`, `angle`
//!   ([`Ligaments`]).
//!
//! - `[model]`: overrides of the model file's named parameters
//!   (`jumper/models/jumper.model`; `m_trunk = 60.0`, `l_shank = 0.43`,
//!   `g = 1.62`, ...), each in the unit the model file gives it. Absent: its
//!   defaults. Masses, inertias and `g` must be positive, lengths not
//!   negative. The structure (bodies, joints) is the model file's; change
//!   that there and rebuild.
//! - `[activation]`: activation dynamics in front of the joints (seed
//!   Eq. 3): `tau_rise`, `tau_fall` (s; default 20 and 200 ms), the
//!   generators' peak torques `extension`, `flexion` (N m, four each;
//!   default the envelopes' peaks) and `force_velocity` (default true: the
//!   generators' maxima follow the envelopes); the curves are then
//!   excitations ([`crate::activation::ActivationSettings`]).
//! - `[optimize]`: the optimizer's problem and method (free curves,
//!   actuator envelopes, tolerances; [`crate::optimize::OptimizeSettings`],
//!   every key defaulted). The simulation reads only its envelopes: to warn
//!   where a torque leaves them, and for `[activation]`'s generators.
//!
//! Keys left out of an override table keep their reference values, so
//! `[passive.ligaments]` with only `joint_damping = 0.1` adds damping to the
//! published limits; a joint table given replaces that joint's limits whole.
//!
//! Any other key is an error, as are a wrong `format`, a curve without exactly
//! 10 nodes, a non-finite number and a duration that is not positive. Errors
//! name the file, the key and, where the key is in the file, its line.
//!
//! Saving is atomic (a temporary file in the same directory, flushed to disk,
//! then renamed over the target), and a saved file loads back to equal
//! settings, every float bit for bit.

use crate::activation::ActivationSettings;
use crate::atomic;
use crate::eom::{self, Model, ParamInfo, Params};
use crate::optimize::OptimizeSettings;
use crate::passive::{self, GroundContact, Ligaments};
use crate::spline::{CubicSpline, SplineError};
use model_dsl::Quantity;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::fs;
use std::io;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

mod layout;

/// The `format` string of the files this version reads and writes.
pub const FORMAT: &str = "jumper-settings/1";

/// Nodes per control curve (the lab's 10 red circles).
pub const NODES: usize = 10;

/// Largest pose angle a settings file may give, degrees: a joint angle is
/// taken in [-180, 180]; beyond that is a mistake, not a pose (the
/// anatomical ranges, [`crate::summary::JOINT_RANGES`], are far inside).
pub const MAX_POSE_DEG: f64 = 180.0;

/// Longest `controls.duration`, s. A push-off lasts well under a second
/// (the lab's is 0.5 s; Pandy et al. 1990's optimum leaves the ground
/// after about 0.4 s); 500 is a duration typed in milliseconds, which ran
/// a 25 s squat into millions of newtons before it failed.
pub const MAX_DURATION_S: f64 = 10.0;

/// The names of the four control curves, in joint order (toe, ankle, knee, hip).
pub const CURVES: [&str; 4] = ["toe", "ankle", "knee", "hip"];

/// Comment block at the top of every saved file.
const HEADER: &str = "\
# Jumper settings: Simulation Lab #1, dynamic simulation of jumping.
# Joint angles in degrees, positive in flexion; the toe angle starts at 0
# (foot flat) and every joint speed at zero.
# Control torques in N m, positive in extension: cubic-spline nodes, 10 per
# curve, equally spaced in time over [0, duration] s.
";

/// The comment after each table header, as in the schema.
const TABLE_COMMENTS: [(&str, &str); 4] = [
    (
        "[pose]",
        "initial joint angles in degrees; the toe is always 0 (foot flat); speeds start at zero",
    ),
    (
        "[passive]",
        "passive torques switched on (ground contact, ligaments)",
    ),
    (
        "[controls]",
        "net joint torques in N m, positive in extension; 10 nodes equally spaced over [0, duration]",
    ),
    (
        "[activation]",
        "the curves are excitations (seed Eq. 3): time constants in s, peak torques in N m, torque-velocity on or off",
    ),
];

/// Everything a settings file holds.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Settings {
    pub pose: Pose,
    pub passive: Passive,
    pub controls: Controls,
    /// The optional `[model]` table: parameter overrides by name
    /// ([`eom::PARAMETERS`]); empty for the model file's defaults. See
    /// [`Settings::model`].
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub model: BTreeMap<String, f64>,
    /// The optional `[activation]` table: activation dynamics between the
    /// curves (then excitations) and the joints; `None`: the curves are the
    /// joint torques, as in the lab.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub activation: Option<ActivationSettings>,
    /// The optional `[optimize]` table (`jumper optimize`); `None` when the
    /// file has none (the optimizer then uses its defaults).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimize: Option<OptimizeSettings>,
}

/// Initial joint angles in degrees, positive in flexion. The toe starts at 0
/// (foot flat) and all speeds at zero, so they are not settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    pub ankle: f64,
    pub knee: f64,
    pub hip: f64,
}

impl Default for Pose {
    /// The lab's default squat (jumper-model.md): ankle 30, knee 80, hip 90.
    fn default() -> Self {
        Self {
            ankle: 30.0,
            knee: 80.0,
            hip: 90.0,
        }
    }
}

impl Pose {
    /// The three settable angles, (joint, degrees), in joint order.
    pub fn angles(&self) -> [(&'static str, f64); 3] {
        [
            ("ankle", self.ankle),
            ("knee", self.knee),
            ("hip", self.hip),
        ]
    }

    /// The initial generalized coordinates `q = [toe, ankle, knee, hip]` in rad.
    pub fn q0(&self) -> [f64; 4] {
        [
            0.0,
            self.ankle.to_radians(),
            self.knee.to_radians(),
            self.hip.to_radians(),
        ]
    }
}

/// Which passive torques are on, and optional overrides of their constants.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Passive {
    /// Ground contact at the toe (the lab's "Ground" checkbox).
    pub ground: bool,
    /// Ligamentous joint limits (the lab's "Ligament" checkbox).
    pub ligament: bool,
    /// Ground constants; `None`: [`GroundContact::BOBBERT_VAN_SOEST`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_contact: Option<GroundContact>,
    /// Ligament constants; `None`: [`Ligaments::ANDERSON_PANDY_1999`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ligaments: Option<Ligaments>,
}

impl Passive {
    /// The passive-torque model these settings switch on.
    pub fn model(&self) -> passive::Passive {
        passive::Passive {
            ground: self.ground.then(|| self.ground_contact.unwrap_or_default()),
            ligaments: self.ligament.then(|| self.ligaments.unwrap_or_default()),
        }
    }
}

/// The four net joint-torque curves (N m, positive in extension), each given
/// by [`NODES`] spline nodes equally spaced over `[0, duration]` s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Controls {
    pub duration: f64,
    pub toe: [f64; NODES],
    pub ankle: [f64; NODES],
    pub knee: [f64; NODES],
    pub hip: [f64; NODES],
}

impl Default for Controls {
    /// The lab's 0.5 s with every node zero (static torques are computed
    /// elsewhere, by the Initialize step).
    fn default() -> Self {
        Self::constant(0.5, [0.0; 4])
    }
}

impl Controls {
    /// Every node of curve j set to `torques[j]` (toe, ankle, knee, hip).
    pub fn constant(duration: f64, torques: [f64; 4]) -> Self {
        Self {
            duration,
            toe: [torques[0]; NODES],
            ankle: [torques[1]; NODES],
            knee: [torques[2]; NODES],
            hip: [torques[3]; NODES],
        }
    }

    /// The time of node `i` (0-based), s: the nodes are equally spaced
    /// over `[0, duration]`.
    pub fn node_time(&self, i: usize) -> f64 {
        self.duration * i as f64 / (NODES - 1) as f64
    }

    /// The node arrays in joint order (toe, ankle, knee, hip).
    pub fn curves(&self) -> [&[f64; NODES]; 4] {
        [&self.toe, &self.ankle, &self.knee, &self.hip]
    }

    /// Mutable node arrays in joint order.
    pub fn curves_mut(&mut self) -> [&mut [f64; NODES]; 4] {
        [
            &mut self.toe,
            &mut self.ankle,
            &mut self.knee,
            &mut self.hip,
        ]
    }

    /// The not-a-knot splines through the nodes over `[0, duration]`, in
    /// joint order.
    pub fn splines(&self) -> Result<[CubicSpline; 4], SplineError> {
        let [toe, ankle, knee, hip] = self.curves();
        Ok([
            CubicSpline::uniform(0.0, self.duration, toe)?,
            CubicSpline::uniform(0.0, self.duration, ankle)?,
            CubicSpline::uniform(0.0, self.duration, knee)?,
            CubicSpline::uniform(0.0, self.duration, hip)?,
        ])
    }
}

impl Settings {
    /// Reads and validates the settings file at `path`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SettingsError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let text = fs::read_to_string(path).map_err(|source| {
            SettingsError::new(
                &origin,
                SettingsErrorKind::Io {
                    action: "read",
                    source,
                },
            )
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// Parses and validates settings from TOML text; `origin` names the text
    /// (a file name) in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SettingsError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| toml_error(e, text, origin))?;
        let mut spans = Spans::default();
        let settings = raw
            .into_settings(&mut spans)
            .map_err(|p| p.locate(text, origin, &spans))?;
        settings
            .check()
            .map_err(|p| p.locate(text, origin, &spans))?;
        Ok(settings)
    }

    /// Checks the values of settings built in code (as loading does): the
    /// error names the key, without a line.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.check()
            .map_err(|p| p.locate("", "settings", &Spans::default()))
    }

    /// The model these settings simulate: the model file's parameters with
    /// the `[model]` overrides. Unknown names are skipped here; loading and
    /// [`Settings::validate`] reject them.
    pub fn model(&self) -> Model {
        let mut params = Params::default();
        for (name, &value) in &self.model {
            params.set(name, value);
        }
        Model::new(params)
    }

    /// Each `[model]` override with its unit and the model file's default,
    /// e.g. `m_trunk = 65 kg (model file: 55.767)`, for reports.
    pub fn model_changes(&self) -> Vec<String> {
        self.model
            .iter()
            .map(|(name, value)| match parameter(name) {
                Some(info) => format!(
                    "{name} = {value} {} (model file: {})",
                    info.unit, info.default
                ),
                None => format!("{name} = {value} (not a parameter of the model file)"),
            })
            .collect()
    }

    /// Whether curve `j` (joint order) is locked: left out of the
    /// `[optimize]` table's `free_curves`, so the optimizer leaves it as it
    /// is (the lab's task 9 locks the toe and the ankle) and the simulator's
    /// editor takes no drags or resets of it. Without the table every curve
    /// is free.
    pub fn curve_locked(&self, j: usize) -> bool {
        CURVES.get(j).is_some_and(|name| {
            self.optimize
                .as_ref()
                .is_some_and(|o| !o.free_curves.iter().any(|c| c == name))
        })
    }

    /// Whether `other` moves the jumper as these settings do: the two
    /// differ at most in the `[optimize]` table, which only the optimizer
    /// and the envelope warnings read (and, with activation dynamics, the
    /// generators' peaks: its envelopes).
    pub fn same_motion(&self, other: &Settings) -> bool {
        // Destructured so that a new field has to be sorted in here.
        let Settings {
            pose,
            passive,
            controls,
            model,
            activation,
            optimize: _,
        } = self;
        *pose == other.pose
            && *passive == other.passive
            && *controls == other.controls
            && *model == other.model
            && *activation == other.activation
            && (activation.is_none()
                || crate::optimize::envelope::of_settings(self).0
                    == crate::optimize::envelope::of_settings(other).0)
    }

    /// These settings with curve `j` locked or freed: the `[optimize]`
    /// table's `free_curves` rewritten in joint order, the table created if
    /// there is none and dropped when it is left holding only defaults.
    pub fn with_curve_locked(&self, j: usize, locked: bool) -> Settings {
        let free = CURVES
            .iter()
            .enumerate()
            .filter(|&(i, _)| {
                if i == j {
                    !locked
                } else {
                    !self.curve_locked(i)
                }
            })
            .map(|(_, name)| name.to_string())
            .collect();
        self.with_optimize(|o| o.free_curves = free)
    }

    /// These settings with the optimizer's wall-time budget `seconds` (the
    /// `[optimize]` table's `budget_seconds`; the table created or dropped
    /// as by [`Settings::with_curve_locked`]).
    pub fn with_budget_seconds(&self, seconds: f64) -> Settings {
        self.with_optimize(|o| o.budget_seconds = seconds)
    }

    /// These settings with `edit` applied to their `[optimize]` table: the
    /// defaults when there is none, and no table when the edit leaves only
    /// defaults (so a file without one stays without one).
    fn with_optimize(&self, edit: impl FnOnce(&mut OptimizeSettings)) -> Settings {
        let mut s = self.clone();
        edit(s.optimize.get_or_insert_with(Default::default));
        if s.optimize.as_ref() == Some(&OptimizeSettings::default()) {
            s.optimize = None;
        }
        s
    }

    /// The settings as TOML text, with the explanatory header comments.
    pub fn to_toml_string(&self) -> String {
        #[derive(Serialize)]
        struct Out<'a> {
            format: &'static str,
            #[serde(flatten)]
            settings: &'a Settings,
        }
        let body = toml::to_string(&Out {
            format: FORMAT,
            settings: self,
        })
        // Only plain structs of numbers and booleans: serializing cannot fail.
        .unwrap_or_else(|e| format!("# serialization failed: {e}\n"));
        let mut text = String::from(HEADER);
        for line in body.lines() {
            text.push_str(line);
            if let Some((_, comment)) = TABLE_COMMENTS.iter().find(|(t, _)| *t == line) {
                text.push_str("  # ");
                text.push_str(comment);
            }
            text.push('\n');
        }
        text
    }

    /// The settings as TOML text in the layout of `old`, the text of the
    /// settings file they replace: its comments, blank lines, key order and
    /// the spelling of unchanged numbers are kept, and only changed values
    /// are rewritten. When `old` is not a settings file (no `format` key of
    /// [`FORMAT`]), or the merge would not read back as these settings, the
    /// fresh [`Settings::to_toml_string`] text.
    pub fn to_toml_text_like(&self, old: &str) -> String {
        let fresh = self.to_toml_string();
        let is_settings_file = old
            .parse::<toml::Table>()
            .is_ok_and(|t| t.get("format").and_then(|f| f.as_str()) == Some(FORMAT));
        if !is_settings_file {
            return fresh;
        }
        // Read back to the same canonical text: the same settings, bit for
        // bit (`-0.0` is not `0.0` here, as it is to `==`).
        let reads_the_same = |text: &str| {
            Settings::from_toml_str(text, "").is_ok_and(|back| back.to_toml_string() == fresh)
        };
        match layout::keep_layout(old, &fresh, reads_the_same) {
            Some(merged) if reads_the_same(&merged) => merged,
            _ => fresh,
        }
    }

    /// Validates, then writes the settings to `path` atomically: a temporary
    /// file in the same directory is written and flushed to disk, then renamed
    /// over `path`. On any error `path` is left as it was and the temporary
    /// file is removed.
    ///
    /// Saving over a settings file keeps its comments and layout: only the
    /// values that changed are rewritten ([`Settings::to_toml_text_like`]).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), SettingsError> {
        self.save_like(path, None::<&Path>)
    }

    /// [`Settings::save`], and a file not there yet takes `template`'s
    /// layout (the settings file a best jump or a re-initialized pose came
    /// from: its comments, its order, `30` kept as `30`).
    pub fn save_like(
        &self,
        path: impl AsRef<Path>,
        template: Option<impl AsRef<Path>>,
    ) -> Result<(), SettingsError> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        self.check()
            .map_err(|p| p.locate("", &origin, &Spans::default()))?;
        // Only a regular file is read for its layout (a pipe would block);
        // anything else is written whole, and the write says what is wrong
        // with the path.
        // Read through links (`metadata` follows them); a read-only
        // template still gives its layout.
        let layout_of = |p: &Path| {
            fs::metadata(p)
                .is_ok_and(|m| m.is_file())
                .then(|| fs::read_to_string(p).ok())
                .flatten()
        };
        let own = layout_of(path);
        // `-o README.md` or a typo'd name of another file: not a settings
        // file's to replace (an empty one, or a broken settings file, is).
        if let Some(text) = &own
            && !text.trim().is_empty()
            && !text.contains("jumper-settings/")
        {
            return Err(SettingsError::new(
                &origin,
                SettingsErrorKind::Io {
                    action: "replace",
                    source: std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        "it exists and is no jumper settings file (no `format = \"jumper-settings/1\"`): \
                         not replaced",
                    ),
                },
            ));
        }
        let old = match own {
            Some(text) => Some(text),
            None if !path.exists() => template.and_then(|t| layout_of(t.as_ref())),
            None => None,
        };
        let text = match old {
            Some(old) => self.to_toml_text_like(&old),
            None => self.to_toml_string(),
        };
        atomic::write(path, text.as_bytes()).map_err(|source| {
            SettingsError::new(
                &origin,
                SettingsErrorKind::Io {
                    action: "write",
                    source,
                },
            )
        })
    }

    /// Value checks shared by loading, saving and [`Settings::validate`].
    fn check(&self) -> Result<(), Problem> {
        for (joint, value) in self.pose.angles() {
            let key = &format!("pose.{joint}");
            finite(key, value)?;
            if value.abs() > MAX_POSE_DEG {
                return Err(Problem::new(
                    key,
                    SettingsErrorKind::NotAJointAngle {
                        key: key.to_string(),
                        found: value,
                    },
                ));
            }
        }
        let duration = self.controls.duration;
        finite("controls.duration", duration)?;
        if duration <= 0.0 {
            return Err(Problem::new(
                "controls.duration",
                SettingsErrorKind::NonPositiveDuration { found: duration },
            ));
        }
        if duration > MAX_DURATION_S {
            return Err(Problem::new(
                "controls.duration",
                SettingsErrorKind::DurationTooLong { found: duration },
            ));
        }
        for (name, nodes) in CURVES.iter().zip(self.controls.curves()) {
            for (i, &x) in nodes.iter().enumerate() {
                finite(&format!("controls.{name}[{i}]"), x)?;
            }
        }
        if let Some(g) = &self.passive.ground_contact {
            g.validate()
                .map_err(|e| invalid_constant("passive.ground_contact", &e.key, e.problem))?;
        }
        if let Some(l) = &self.passive.ligaments {
            l.validate()
                .map_err(|e| invalid_constant("passive.ligaments", &e.key, e.problem))?;
        }
        for (name, &value) in &self.model {
            check_parameter(name, value)?;
        }
        if let Some(a) = &self.activation {
            a.validate()
                .map_err(|e| invalid_constant("activation", &e.key, e.problem))?;
        }
        if let Some(o) = &self.optimize {
            o.validate()
                .map_err(|e| invalid_constant("optimize", &e.key, &e.problem))?;
        }
        Ok(())
    }
}

/// An unusable value of key `key` inside table `table`.
fn invalid_constant(table: &str, key: &str, problem: &str) -> Problem {
    let key = format!("{table}.{key}");
    Problem::new(
        &key,
        SettingsErrorKind::InvalidConstant {
            key: key.clone(),
            problem: problem.to_string(),
        },
    )
}

/// A `[model]` override: a parameter of the model file, finite, and
/// positive where the physics needs it ([`must_be_positive`]).
fn check_parameter(name: &str, value: f64) -> Result<(), Problem> {
    let key = format!("model.{name}");
    let Some(info) = parameter(name) else {
        let names: Vec<&str> = eom::PARAMETERS.iter().map(|p| p.name).collect();
        let hint = model_dsl::closest(name, names.iter().copied())
            .map_or_else(String::new, |c| format!("did you mean `{c}`? "));
        return Err(Problem::new(
            &key,
            SettingsErrorKind::UnknownKey {
                key: key.clone(),
                message: format!(
                    "not a parameter of the model file; {hint}expected one of {}",
                    names.join(", ")
                ),
            },
        ));
    };
    finite(&key, value)?;
    if must_be_positive(info) && value <= 0.0 {
        return Err(invalid_constant("model", name, "must be positive"));
    }
    if must_not_be_negative(info) && value < 0.0 {
        return Err(invalid_constant(
            "model",
            name,
            "must not be negative (a length or distance along a segment)",
        ));
    }
    if must_not_be_negative(info) && value > MAX_LENGTH_RATIO * info.default {
        return Err(invalid_constant(
            "model",
            name,
            &format!(
                "is {} times the model file's {} m: [model] lengths are in metres \
                 ({} cm would be {})",
                readable((value / info.default).round()),
                info.default,
                readable(value),
                readable(value / 100.0)
            ),
        ));
    }
    if is_angle(info) && value.abs() > MAX_ANGLE_RAD {
        return Err(invalid_constant(
            "model",
            name,
            &format!(
                "is more than a full turn: [model] angles are in radians \
                 ({} degrees would be {:.4})",
                readable(value),
                value.to_radians()
            ),
        ));
    }
    Ok(())
}

/// A number as a message shows it: in full up to a billion, in exponent
/// form beyond (1e308 printed as all its 309 digits).
pub fn readable(x: f64) -> String {
    if x.is_finite() && x.abs() >= 1e9 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// How many times its model-file value a `[model]` length may be: no body
/// is ten times the lab's, and a length beyond is centimetres typed into a
/// table that takes metres (`l_shank = 43`).
pub const MAX_LENGTH_RATIO: f64 = 10.0;

/// The largest angle a `[model]` parameter in radians may take (the model
/// file's own limit): a full turn.
pub use model_dsl::units::MAX_ANGLE_RAD;

/// A parameter in radians ([`MAX_ANGLE_RAD`]).
pub fn is_angle(info: &ParamInfo) -> bool {
    Quantity::of_unit(info.unit) == Quantity::Angle
}

/// The model file's parameter of this name.
fn parameter(name: &str) -> Option<&'static ParamInfo> {
    eom::PARAMETERS.iter().find(|p| p.name == name)
}

/// Masses and inertias, by their units: zero or negative ones make the mass
/// matrix singular or indefinite; and gravity, which the jump height
/// divides by (seed Eq. 4).
pub fn must_be_positive(info: &ParamInfo) -> bool {
    matches!(
        Quantity::of_unit(info.unit),
        Quantity::Mass | Quantity::Inertia | Quantity::Acceleration
    )
}

/// Lengths whose model-file value is positive (segment lengths, mass-centre
/// distances, the heel): a negative thigh simulated as a jump 0.35 m high.
/// Zero stays allowed (a mass centre at its joint); a length the model file
/// gives as negative or zero (an offset) may take any sign.
pub fn must_not_be_negative(info: &ParamInfo) -> bool {
    Quantity::of_unit(info.unit) == Quantity::Length && info.default > 0.0
}

fn finite(key: &str, value: f64) -> Result<(), Problem> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Problem::new(
            key,
            SettingsErrorKind::NonFinite {
                key: key.to_string(),
                found: value,
            },
        ))
    }
}

/// A settings file that could not be read, parsed, validated or written.
#[derive(Debug)]
pub struct SettingsError {
    /// The file (or the `origin` given to [`Settings::from_toml_str`]).
    pub origin: String,
    /// 1-based line and column of the offending key or value, when known.
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub kind: SettingsErrorKind,
}

/// What is wrong; each names the key it is about.
#[derive(Debug)]
#[non_exhaustive]
pub enum SettingsErrorKind {
    /// Reading or writing the file failed.
    Io {
        action: &'static str,
        source: io::Error,
    },
    /// Not TOML, as the TOML parser words it.
    Toml { message: String },
    /// A value of the wrong type for its key, as the TOML parser words it.
    InvalidValue { key: String, message: String },
    /// A key that is not in the schema (`key` is dotted, e.g. `pose.kne`).
    UnknownKey { key: String, message: String },
    /// A required key is absent.
    MissingKey { key: String },
    /// The `format` string is not [`FORMAT`].
    WrongFormat { found: String },
    /// A control curve without exactly [`NODES`] nodes.
    WrongNodeCount {
        curve: String,
        found: usize,
        /// The array has a digit, a comma and a digit (`135,5`): a decimal
        /// comma read as two numbers.
        decimal_comma: bool,
    },
    /// A NaN or infinite number.
    NonFinite { key: String, found: f64 },
    /// `controls.duration` is zero or negative.
    NonPositiveDuration { found: f64 },
    /// Longer than [`MAX_DURATION_S`].
    DurationTooLong { found: f64 },
    /// A pose angle beyond +-[`MAX_POSE_DEG`] (degrees given as radians,
    /// or a typo): no joint turns that far.
    NotAJointAngle { key: String, found: f64 },
    /// An override of a passive-torque constant, a model parameter or an
    /// optimizer setting is unusable.
    InvalidConstant { key: String, problem: String },
}

impl SettingsError {
    fn new(origin: &str, kind: SettingsErrorKind) -> Self {
        Self {
            origin: origin.to_string(),
            line: None,
            column: None,
            kind,
        }
    }

    /// The dotted key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        use SettingsErrorKind::*;
        match &self.kind {
            UnknownKey { key, .. }
            | InvalidValue { key, .. }
            | MissingKey { key }
            | NonFinite { key, .. }
            | NotAJointAngle { key, .. }
            | InvalidConstant { key, .. } => Some(key),
            WrongNodeCount { curve, .. } => Some(curve),
            WrongFormat { .. } => Some("format"),
            NonPositiveDuration { .. } | DurationTooLong { .. } => Some("controls.duration"),
            Io { .. } | Toml { .. } => None,
        }
    }
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        write!(f, ": {}", self.kind)
    }
}

/// What is wrong, without where: for callers that name the source
/// themselves (a command-line flag rather than a file).
impl fmt::Display for SettingsErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use SettingsErrorKind::*;
        match self {
            Io { action, source } => write!(f, "cannot {action} the settings file: {source}"),
            Toml { message } => write!(f, "{message}"),
            InvalidValue { key, message } => write!(f, "`{key}`: {message}"),
            UnknownKey { key, message } => write!(f, "unknown key `{key}` ({message})"),
            MissingKey { key } => write!(f, "missing key `{key}`{}", missing_hint(key)),
            WrongFormat { found } => write!(
                f,
                "`format` is \"{found}\", expected \"{FORMAT}\" (not a jumper settings file, \
                 or one of another version)"
            ),
            WrongNodeCount {
                curve,
                found,
                decimal_comma,
            } => write!(
                f,
                "`{curve}` has {found} node{}, expected {NODES}{}",
                if *found == 1 { "" } else { "s" },
                // `[85,0, 85,0, ...]` reads as twice the numbers.
                if *found == 2 * NODES || *decimal_comma {
                    " (a decimal comma? numbers take a point: 85.0, not 85,0)"
                } else {
                    ""
                }
            ),
            NonFinite { key, found } => write!(f, "`{key}` is {found}: it must be a finite number"),
            NonPositiveDuration { found } => write!(
                f,
                "`controls.duration` is {found}: it must be a positive number of seconds"
            ),
            DurationTooLong { found } => write!(
                f,
                "`controls.duration` is {} s: a push-off lasts under a second (the lab's is 0.5 s), \
                 and at most {MAX_DURATION_S} s is taken (was it in milliseconds?)",
                readable(*found)
            ),
            NotAJointAngle { key, found } => write!(
                f,
                "`{key}` is {} degrees: a joint angle is between -{MAX_POSE_DEG} and \
                 {MAX_POSE_DEG} degrees",
                readable(*found)
            ),
            InvalidConstant { key, problem } => write!(f, "`{key}` {problem}"),
        }
    }
}

fn missing_hint(key: &str) -> String {
    if key == "format" {
        format!(" (a jumper settings file starts with format = \"{FORMAT}\")")
    } else if let Some(curve) = key.strip_prefix("controls.").filter(|c| CURVES.contains(c)) {
        format!(" ({NODES} torque nodes for the {curve}, N m)")
    } else {
        String::new()
    }
}

impl std::error::Error for SettingsError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            SettingsErrorKind::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// A validation failure before its line is known.
struct Problem {
    /// Dotted key whose span (if recorded) gives the line.
    key: String,
    kind: SettingsErrorKind,
}

impl Problem {
    fn new(key: &str, kind: SettingsErrorKind) -> Self {
        Self {
            key: key.to_string(),
            kind,
        }
    }

    fn locate(self, text: &str, origin: &str, spans: &Spans) -> SettingsError {
        let mut kind = self.kind;
        if let SettingsErrorKind::WrongNodeCount {
            curve,
            decimal_comma,
            ..
        } = &mut kind
        {
            *decimal_comma = spans
                .0
                .get(curve.as_str())
                .and_then(|span| text.get(span.clone()))
                .is_some_and(has_decimal_comma);
        }
        let mut error = SettingsError::new(origin, kind);
        // The key's own span when it was read key by key; else its line in
        // its table; else the nearest table's span.
        let offset = spans
            .0
            .get(&self.key)
            .map(|span| span.start)
            .or_else(|| key_offset(text, &self.key))
            .or_else(|| spans.find(&self.key).map(|span| span.start));
        if let Some(offset) = offset {
            let (line, column) = line_column(text, offset);
            error.line = Some(line);
            error.column = Some(column);
        }
        error
    }
}

/// Whether `array` (its text) has a digit, a comma and a digit with no space:
/// `[135,5, 140.0, ...]`, a decimal comma.
fn has_decimal_comma(array: &str) -> bool {
    array
        .as_bytes()
        .windows(3)
        .any(|w| w[0].is_ascii_digit() && w[1] == b',' && w[2].is_ascii_digit())
}

/// Where `key` (dotted: `optimize.envelope.knee.extension_t0`) is written
/// in `text`, for the keys of tables read whole rather than key by key:
/// under its table's header, as a dotted key, or in an inline table
/// (`knee = { extension_t0 = -1 }`). `None` when it is not written (then the
/// table's span is the place). Indices (`free_curves[1]`) locate their key.
fn key_offset(text: &str, key: &str) -> Option<usize> {
    let doc = toml_edit::Document::parse(text).ok()?;
    let mut item = doc.as_item();
    let mut span = None;
    for segment in key.split('[').next()?.split('.') {
        let (key, inner) = match item {
            toml_edit::Item::Table(t) => t.get_key_value(segment)?,
            toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => t.get_key_value(segment)?,
            _ => return None,
        };
        span = key.span();
        item = inner;
    }
    span.map(|s| s.start)
}

/// Byte spans of the keys read, by dotted key (`controls.knee[3]`); a missing
/// key's problem falls back to its table's span.
#[derive(Default)]
struct Spans(HashMap<String, Range<usize>>);

impl Spans {
    fn record<T>(&mut self, key: &str, value: &Spanned<T>) {
        self.0.insert(key.to_string(), value.span());
    }

    fn find(&self, key: &str) -> Option<Range<usize>> {
        let mut key = key;
        loop {
            if let Some(span) = self.0.get(key) {
                return Some(span.clone());
            }
            key = &key[..key.rfind(['.', '['])?];
        }
    }
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = before.matches('\n').count() + 1;
    (line, before[line_start..].chars().count() + 1)
}

fn toml_error(error: toml::de::Error, text: &str, origin: &str) -> SettingsError {
    let message = error.message().trim().to_string();
    let path = error_key_path(&error);
    // The parser's path ends at the table for unknown and missing fields, at
    // the key itself for values of the wrong type.
    let child = |name: &str| match path.as_deref() {
        Some(p) if p != name && !p.ends_with(&format!(".{name}")) => format!("{p}.{name}"),
        Some(p) => p.to_string(),
        None => name.to_string(),
    };
    let kind = if let Some(rest) = message.strip_prefix("unknown field `") {
        let (name, expected) = rest.split_once('`').unwrap_or((rest, ""));
        SettingsErrorKind::UnknownKey {
            key: child(name),
            message: match expected.strip_prefix(", ") {
                Some(e) if !e.is_empty() => {
                    // "expected one of `a`, `b`": the names are every other piece.
                    let names = e.split('`').skip(1).step_by(2);
                    match model_dsl::closest(name, names) {
                        Some(c) => format!("did you mean `{c}`? {e}"),
                        None => e.to_string(),
                    }
                }
                _ => "not in the schema".to_string(),
            },
        }
    } else if let Some(rest) = message.strip_prefix("missing field `") {
        let name = rest.split('`').next().unwrap_or(rest);
        SettingsErrorKind::MissingKey { key: child(name) }
    } else if let Some(key) = path {
        SettingsErrorKind::InvalidValue { key, message }
    } else {
        let at = error.span().map(|span| span.start);
        let hint = at.and_then(|offset| syntax_hint(text, offset));
        let message = match hint {
            Some(hint) => format!("{message} ({hint})"),
            None => message,
        };
        SettingsErrorKind::Toml {
            // The parser's syntax errors do not say whose value it was.
            message: match at.and_then(|offset| key_at(text, offset)) {
                Some(key) => format!("`{key}`: {message}"),
                None => message,
            },
        }
    };
    let mut e = SettingsError::new(origin, kind);
    if let Some(span) = error.span() {
        let (line, column) = line_column(text, span.start);
        e.line = Some(line);
        e.column = Some(column);
    }
    e
}

/// What a hand-edited file most likely got wrong where the TOML parser
/// stopped at byte `offset`, for the two slips its own words hide: a
/// decimal comma (`hip = 90,0`: "unexpected key or value") and numbers
/// without the comma between them (`[135.5 135.5, ...]`: "string values
/// must be quoted").
fn syntax_hint(text: &str, offset: usize) -> Option<&'static str> {
    let before = text.get(..offset)?;
    let rest = text.get(offset..)?;
    let digit_before = before
        .chars()
        .next_back()
        .is_some_and(|c| c.is_ascii_digit());
    let digit_after = rest
        .strip_prefix(',')
        .is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()));
    if digit_before && digit_after {
        return Some("numbers take a decimal point, not a comma: 90.0, not 90,0");
    }
    // Inside an array: its `[` opened after the last `]` (a table header
    // closes its own).
    let in_array = before.rfind('[') > before.rfind(']');
    let value = rest.split([',', ']', '\n', '#']).next()?;
    let words: Vec<&str> = value.split_whitespace().collect();
    if in_array && words.len() > 1 && words.iter().all(|w| w.parse::<f64>().is_ok()) {
        return Some("a comma is missing between two numbers");
    }
    const NOT_BOOLEANS: [&str; 8] = ["yes", "no", "on", "off", "y", "n", "True", "False"];
    if let [word] = words[..]
        && NOT_BOOLEANS.contains(&word)
    {
        return Some("a switch is `true` or `false`");
    }
    None
}

/// The dotted key whose line holds byte `offset` (`passive.ground` for
/// `ground = yes` under `[passive]`), if the line is `key = value`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let before = text.get(..offset)?;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next()?;
    let key = line.split_once('=')?.0.trim();
    if key.is_empty() || key.starts_with(['#', '[']) {
        return None;
    }
    // The last table header above the line.
    let table = text[..start].lines().rev().find_map(|l| {
        let l = l.trim();
        let name = l.strip_prefix('[')?.split(']').next()?;
        (!l.starts_with("[[")).then(|| name.trim().to_string())
    });
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// The dotted key path the TOML parser attaches to a deserialization error.
/// The parser only exposes it through `Display` when no input is attached, as
/// a last line "in `a.b`".
fn error_key_path(error: &toml::de::Error) -> Option<String> {
    let mut bare = error.clone();
    bare.set_input(None);
    let shown = bare.to_string();
    let last = shown.lines().last()?;
    let path = last.strip_prefix("in `")?.strip_suffix('`')?;
    (!path.is_empty()).then(|| path.to_string())
}

// The file as parsed: every schema key optional here, so that a missing one
// gets a message naming it; spans give the lines of validation errors.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: Option<Spanned<String>>,
    pose: Option<Spanned<RawPose>>,
    passive: Option<Spanned<RawPassive>>,
    controls: Option<Spanned<RawControls>>,
    model: Option<Spanned<BTreeMap<String, Spanned<f64>>>>,
    activation: Option<Spanned<ActivationSettings>>,
    optimize: Option<Spanned<OptimizeSettings>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPose {
    ankle: Option<Spanned<f64>>,
    knee: Option<Spanned<f64>>,
    hip: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPassive {
    ground: Option<Spanned<bool>>,
    ligament: Option<Spanned<bool>>,
    ground_contact: Option<Spanned<GroundContact>>,
    ligaments: Option<Spanned<Ligaments>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawControls {
    duration: Option<Spanned<f64>>,
    toe: Option<Spanned<Vec<Spanned<f64>>>>,
    ankle: Option<Spanned<Vec<Spanned<f64>>>>,
    knee: Option<Spanned<Vec<Spanned<f64>>>>,
    hip: Option<Spanned<Vec<Spanned<f64>>>>,
}

/// Takes a required value, recording its span, or reports it missing.
fn required<T>(value: Option<Spanned<T>>, key: &str, spans: &mut Spans) -> Result<T, Problem> {
    let value = value.ok_or_else(|| {
        Problem::new(
            key,
            SettingsErrorKind::MissingKey {
                key: key.to_string(),
            },
        )
    })?;
    spans.record(key, &value);
    Ok(value.into_inner())
}

impl RawFile {
    fn into_settings(self, spans: &mut Spans) -> Result<Settings, Problem> {
        let format = required(self.format, "format", spans)?;
        if format != FORMAT {
            return Err(Problem::new(
                "format",
                SettingsErrorKind::WrongFormat { found: format },
            ));
        }
        let pose = required(self.pose, "pose", spans)?;
        let pose = Pose {
            ankle: required(pose.ankle, "pose.ankle", spans)?,
            knee: required(pose.knee, "pose.knee", spans)?,
            hip: required(pose.hip, "pose.hip", spans)?,
        };
        let passive = required(self.passive, "passive", spans)?;
        let ground_contact = passive.ground_contact.map(|g| {
            spans.record("passive.ground_contact", &g);
            g.into_inner()
        });
        let ligaments = passive.ligaments.map(|l| {
            spans.record("passive.ligaments", &l);
            l.into_inner()
        });
        let passive = Passive {
            ground: required(passive.ground, "passive.ground", spans)?,
            ligament: required(passive.ligament, "passive.ligament", spans)?,
            ground_contact,
            ligaments,
        };
        let controls = required(self.controls, "controls", spans)?;
        let duration = required(controls.duration, "controls.duration", spans)?;
        let mut curve = |nodes, name: &str| nodes_array(nodes, &format!("controls.{name}"), spans);
        let controls = Controls {
            duration,
            toe: curve(controls.toe, "toe")?,
            ankle: curve(controls.ankle, "ankle")?,
            knee: curve(controls.knee, "knee")?,
            hip: curve(controls.hip, "hip")?,
        };
        let mut model = BTreeMap::new();
        if let Some(table) = self.model {
            spans.record("model", &table);
            for (name, value) in table.into_inner() {
                spans.record(&format!("model.{name}"), &value);
                model.insert(name, value.into_inner());
            }
        }
        let activation = self.activation.map(|a| {
            spans.record("activation", &a);
            a.into_inner()
        });
        let optimize = self.optimize.map(|o| {
            spans.record("optimize", &o);
            o.into_inner()
        });
        Ok(Settings {
            pose,
            passive,
            controls,
            model,
            activation,
            optimize,
        })
    }
}

fn nodes_array(
    nodes: Option<Spanned<Vec<Spanned<f64>>>>,
    key: &str,
    spans: &mut Spans,
) -> Result<[f64; NODES], Problem> {
    let nodes = required(nodes, key, spans)?;
    if nodes.len() != NODES {
        return Err(Problem::new(
            key,
            SettingsErrorKind::WrongNodeCount {
                curve: key.to_string(),
                found: nodes.len(),
                // Set from the text by `Problem::locate`.
                decimal_comma: false,
            },
        ));
    }
    let mut out = [0.0; NODES];
    for (i, (slot, node)) in out.iter_mut().zip(nodes).enumerate() {
        spans.record(&format!("{key}[{i}]"), &node);
        *slot = node.into_inner();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::entries as dir_entries;
    use std::path::PathBuf;

    /// The schema of issue 4, as a user would write it.
    const SCHEMA_EXAMPLE: &str = r#"format = "jumper-settings/1"
[pose]          # initial joint angles in degrees; the toe is always 0 (foot flat); speeds start at zero
ankle = 30.0
knee = 80.0
hip = 90.0
[passive]
ground = false
ligament = true
[controls]      # net joint torques in N m, positive in extension; 10 nodes equally spaced over [0, duration]
duration = 0.5
toe   = [85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0]
ankle = [37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0, 37.0]
knee  = [136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0]
hip   = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10.5]
"#;

    fn load(text: &str) -> Result<Settings, SettingsError> {
        Settings::from_toml_str(text, "lab.toml")
    }

    fn load_err(text: &str) -> SettingsError {
        match load(text) {
            Ok(s) => panic!("loaded a bad file: {s:?}"),
            Err(e) => e,
        }
    }

    /// A fresh, empty directory for one test.
    fn scratch_dir(test: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("jumper-settings-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_schema_loads_as_written() {
        let s = load(SCHEMA_EXAMPLE).unwrap();
        assert_eq!(
            s.pose,
            Pose {
                ankle: 30.0,
                knee: 80.0,
                hip: 90.0
            }
        );
        assert!(!s.passive.ground);
        assert!(s.passive.ligament);
        assert_eq!(s.passive.ground_contact, None);
        assert_eq!(s.controls.duration, 0.5);
        assert_eq!(s.controls.toe, [85.0; 10]);
        assert_eq!(s.controls.knee, [136.0; 10]);
        // Integers are accepted where floats are expected.
        assert_eq!(
            s.controls.hip,
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.5]
        );
        assert_eq!(s.passive.model(), passive::Passive::reference(false, true));
    }

    #[test]
    fn defaults_are_the_labs() {
        let s = Settings::default();
        assert_eq!((s.pose.ankle, s.pose.knee, s.pose.hip), (30.0, 80.0, 90.0));
        assert!(!s.passive.ground && !s.passive.ligament);
        assert_eq!(s.passive.model(), passive::Passive::NONE);
        assert_eq!(s.controls.duration, 0.5);
        for curve in s.controls.curves() {
            assert_eq!(*curve, [0.0; 10]);
        }
        let q0 = s.pose.q0();
        assert_eq!(q0[0], 0.0);
        assert!((q0[1] - std::f64::consts::PI / 6.0).abs() < 1e-15);
        assert!((q0[2] - 80.0 * std::f64::consts::PI / 180.0).abs() < 1e-15);
        assert!((q0[3] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    /// Awkward floats: shortest round-trip forms, extremes, subnormals, -0.
    fn awkward_settings() -> Settings {
        let mut controls = Controls {
            duration: 0.45,
            toe: [
                85.123_456_789_012_34,
                -1e-300,
                5e-324,
                f64::MAX,
                f64::MIN_POSITIVE,
                -1e22,
                123_456_789.0,
                std::f64::consts::PI,
                -0.0,
                1e-7,
            ],
            ..Controls::default()
        };
        for (i, x) in controls.knee.iter_mut().enumerate() {
            *x = (i as f64 * 0.7).sin() * 200.0;
        }
        Settings {
            pose: Pose {
                ankle: 0.1 + 0.2,
                knee: 1.0 / 3.0,
                hip: -0.0,
            },
            passive: Passive {
                ground: true,
                ligament: true,
                ground_contact: Some(GroundContact {
                    stiffness: 12_345.678_9,
                    damping: 2.0f64.sqrt(),
                }),
                ligaments: Some(Ligaments {
                    joint_damping: 0.1,
                    ..Ligaments::default()
                }),
            },
            controls,
            model: BTreeMap::from([
                ("m_trunk".to_string(), 60.123_456_789_012_3),
                ("g".to_string(), 9.806_65),
            ]),
            activation: Some(ActivationSettings {
                tau_rise: 0.1 + 0.2,
                extension: Some([300.000_000_000_1, 1e-300, f64::MAX, 5e-324]),
                force_velocity: false,
                ..ActivationSettings::default()
            }),
            optimize: None,
        }
    }

    fn assert_bitwise_equal(a: &Settings, b: &Settings) {
        assert_eq!(a, b);
        let bits = |s: &Settings| {
            let mut v = vec![s.pose.ankle, s.pose.knee, s.pose.hip, s.controls.duration];
            for c in s.controls.curves() {
                v.extend_from_slice(c);
            }
            v.extend(s.model.values());
            if let Some(a) = &s.activation {
                v.extend([a.tau_rise, a.tau_fall]);
                v.extend(a.extension.iter().chain(&a.flexion).flatten());
            }
            v.into_iter().map(f64::to_bits).collect::<Vec<_>>()
        };
        assert_eq!(bits(a), bits(b));
    }

    #[test]
    fn text_round_trip_is_exact() {
        for s in [Settings::default(), awkward_settings()] {
            let text = s.to_toml_string();
            let back = load(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_bitwise_equal(&s, &back);
        }
    }

    #[test]
    fn saved_files_explain_units_and_signs() {
        let text = Settings::default().to_toml_string();
        assert!(text.starts_with("# Jumper settings"));
        assert!(text.contains("degrees, positive in flexion"));
        assert!(text.contains("N m, positive in extension"));
        assert!(text.contains(
            "[controls]  # net joint torques in N m, positive in extension; \
             10 nodes equally spaced over [0, duration]"
        ));
        assert!(text.contains("format = \"jumper-settings/1\""));
        // No override tables unless set.
        assert!(!text.contains("ground_contact"));
    }

    #[test]
    fn save_and_load_round_trip() {
        let dir = scratch_dir("roundtrip");
        let path = dir.join("jump.toml");
        let s = awkward_settings();
        s.save(&path).unwrap();
        assert_bitwise_equal(&s, &Settings::load(&path).unwrap());
        // Overwrite with other settings.
        Settings::default().save(&path).unwrap();
        assert_eq!(Settings::load(&path).unwrap(), Settings::default());
        assert_eq!(
            dir_entries(&dir),
            ["jump.toml"],
            "temporary files left behind"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn save_keeps_the_permissions_of_the_old_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch_dir("perms");
        let path = dir.join("jump.toml");
        Settings::default().save(&path).unwrap();
        fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
        awkward_settings().save(&path).unwrap();
        let mode = fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// An angle in degrees typed into `[model]` is named as such, with its
    /// value in radians; the model file's own angle passes.
    #[test]
    fn a_model_angle_beyond_a_full_turn_is_degrees_typed() {
        let angles: Vec<&ParamInfo> = eom::PARAMETERS.iter().filter(|p| is_angle(p)).collect();
        assert!(!angles.is_empty(), "the model has an angle parameter");
        for info in angles {
            assert!(check_parameter(info.name, info.default).is_ok());
            let e = check_parameter(info.name, 157.0).unwrap_err();
            let text = format!("{:?}", e.kind);
            assert!(
                text.contains("radians (157 degrees would be 2.7402)"),
                "{text}"
            );
            assert!(check_parameter(info.name, -6.0).is_ok(), "within a turn");
        }
    }

    /// Every mass and inertia of the model file, and gravity, must stay
    /// positive in `[model]`, whatever the spelling of its unit (the
    /// rule reads the unit's quantity, not its text).
    #[test]
    fn masses_inertias_and_gravity_must_be_positive() {
        let physical: Vec<&ParamInfo> = eom::PARAMETERS
            .iter()
            .filter(|p| p.name.starts_with("m_") || p.name.starts_with("i_") || p.name == "g")
            .collect();
        assert_eq!(physical.len(), 9, "four masses, four inertias and g");
        for info in physical {
            assert!(check_parameter(info.name, info.default).is_ok());
            for bad in [0.0, -0.02] {
                let e = check_parameter(info.name, bad).unwrap_err();
                assert!(
                    format!("{:?}", e.kind).contains("must be positive"),
                    "{}",
                    info.name
                );
            }
        }
    }

    /// A length in centimetres typed into `[model]` (which takes metres) is
    /// named as such; a taller body within reason is not; a misspelt
    /// parameter gets its likely name.
    #[test]
    fn model_slips_are_named() {
        let e = check_parameter("l_shank", 43.0).unwrap_err();
        let text = format!("{:?}", e.kind);
        assert!(
            text.contains("lengths are in metres (43 cm would be 0.43)"),
            "{text}"
        );
        assert!(check_parameter("l_shank", 0.6).is_ok());
        let e = check_parameter("m_trnk", 65.0).unwrap_err();
        let text = format!("{:?}", e.kind);
        assert!(text.contains("did you mean `m_trunk`?"), "{text}");
    }

    /// An `[optimize]` edit leaves the motion alone, unless activation
    /// dynamics take their generators' peaks from its envelopes.
    #[test]
    fn same_motion_reads_the_envelopes_only_under_activation() {
        let plain = Settings::default();
        let locked = plain.with_curve_locked(0, true);
        assert!(plain.same_motion(&locked));
        let mut stronger = plain.clone();
        let mut o = OptimizeSettings::default();
        o.envelope.knee.extension_t0 *= 1.5;
        stronger.optimize = Some(o);
        assert!(plain.same_motion(&stronger));
        let activated = Settings {
            activation: Some(Default::default()),
            ..plain.clone()
        };
        let activated_stronger = Settings {
            activation: Some(Default::default()),
            ..stronger
        };
        assert!(!activated.same_motion(&activated_stronger));
        assert!(activated.same_motion(&activated.with_curve_locked(0, true)));
        let mut knee = plain.clone();
        knee.controls.knee[3] += 1.0;
        assert!(!plain.same_motion(&knee));
    }

    /// The two slips of a hand edit the TOML parser words obscurely are
    /// named, at their place.
    #[test]
    fn a_decimal_comma_or_a_missing_comma_is_named() {
        let comma = SCHEMA_EXAMPLE.replace("hip = 90.0", "hip = 90,0");
        let e = load(&comma).unwrap_err();
        assert!(e.to_string().contains("decimal point, not a comma"), "{e}");
        let line = comma.lines().position(|l| l == "hip = 90,0").unwrap() + 1;
        assert_eq!(e.line, Some(line), "{e}");
        let missing = SCHEMA_EXAMPLE.replace("[85.0, 85.0,", "[85.0 85.0,");
        let e = load(&missing).unwrap_err();
        assert!(e.to_string().contains("a comma is missing"), "{e}");
        // Not in an array, two numbers are no missing comma.
        let e = load(&SCHEMA_EXAMPLE.replace("hip = 90.0", "hip = 90 5")).unwrap_err();
        assert!(!e.to_string().contains("comma"), "{e}");
        let e = load(&SCHEMA_EXAMPLE.replace(
            "85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0, 85.0",
            "85,0, 85,0, 85,0, 85,0, 85,0, 85,0, 85,0, 85,0, 85,0, 85,0",
        ))
        .unwrap_err();
        assert!(e.to_string().contains("decimal comma"), "{e}");
        // Other syntax errors keep the parser's words alone.
        let e = load(&SCHEMA_EXAMPLE.replace("[pose]", "[pose")).unwrap_err();
        assert!(!e.to_string().contains("comma"), "{e}");
    }

    /// A user's file, saved over after one node and one switch changed:
    /// two lines differ, the comments stay, and it loads as what was saved.
    #[test]
    fn saving_over_a_file_keeps_its_comments_and_changes_only_what_changed() {
        let dir = scratch_dir("layout");
        let path = dir.join("mine.toml");
        let mine = "\
# Task 3, my deeper squat.
format = \"jumper-settings/1\"
[pose]
ankle = 30   # the lab's default
knee = 95
hip = 90
[passive]
ground = true
ligament = false
[controls]
duration = 0.5
toe   = [80, 80, 80, 80, 80, 80, 80, 80, 80, 80]
ankle = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
knee  = [
  150, 150, 150, 150, 150,  # hold
  150, 150, 150, 150, 150,
]
hip   = [100, 100, 100, 100, 100, 100, 100, 100, 100, 100]
";
        fs::write(&path, mine).unwrap();
        let mut s = Settings::load(&path).unwrap();
        s.controls.knee[5] = 212.25;
        s.passive.ligament = true;
        s.save(&path).unwrap();
        let saved = fs::read_to_string(&path).unwrap();
        let expect = mine.replace("ligament = false", "ligament = true").replace(
            "  150, 150, 150, 150, 150,\n]",
            "  212.25, 150, 150, 150, 150,\n]",
        );
        assert_eq!(saved, expect);
        assert_bitwise_equal(&Settings::load(&path).unwrap(), &s);
        // A table the settings gain is added; one they lose goes.
        let locked = s.with_curve_locked(0, true);
        locked.save(&path).unwrap();
        let saved = fs::read_to_string(&path).unwrap();
        assert!(saved.starts_with("# Task 3, my deeper squat."), "{saved}");
        assert!(saved.contains("[optimize]"), "{saved}");
        assert_eq!(Settings::load(&path).unwrap(), locked);
        // Only the key that matters: the table's forty defaults stay out.
        let optimize = &saved[saved.find("[optimize]").unwrap()..];
        assert_eq!(
            optimize.trim_end(),
            "[optimize]\nfree_curves = [\"ankle\", \"knee\", \"hip\"]",
            "{saved}"
        );
        s.save(&path).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), expect);
    }

    /// Over a settings file that is no longer TOML a save writes the
    /// settings' own text, comments and all; a file that is no settings
    /// file at all (someone's config) is not replaced.
    #[test]
    fn saving_over_another_file_writes_fresh_text() {
        let dir = scratch_dir("fresh");
        let path = dir.join("other.toml");
        fs::write(&path, "format = \"jumper-settings/1\"\n[pose\nnot toml").unwrap();
        awkward_settings().save(&path).unwrap();
        assert_eq!(
            fs::read_to_string(&path).unwrap(),
            awkward_settings().to_toml_string()
        );
        let config = "# someone's config\n[pose]\nankle = 3\n";
        fs::write(&path, config).unwrap();
        let e = awkward_settings().save(&path).unwrap_err();
        assert!(e.to_string().contains("no jumper settings file"), "{e}");
        assert_eq!(fs::read_to_string(&path).unwrap(), config);
    }

    #[cfg(unix)]
    #[test]
    fn a_save_writes_through_a_link_and_refuses_what_is_not_a_file() {
        let dir = scratch_dir("links");
        let real = dir.join("real.toml");
        Settings::default().save(&real).unwrap();
        let link = dir.join("link.toml");
        std::os::unix::fs::symlink("real.toml", &link).unwrap();
        awkward_settings().save(&link).unwrap();
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_bitwise_equal(&awkward_settings(), &Settings::load(&real).unwrap());
        // A link to a file not made yet: made where the link points.
        let dangling = dir.join("later.toml");
        std::os::unix::fs::symlink("made-later.toml", &dangling).unwrap();
        Settings::default().save(&dangling).unwrap();
        assert_eq!(
            Settings::load(dir.join("made-later.toml")).unwrap(),
            Settings::default()
        );
        // A chain of links to a file not made yet: made at the chain's end.
        let (chain, middle) = (dir.join("chain.toml"), dir.join("middle.toml"));
        std::os::unix::fs::symlink("middle.toml", &chain).unwrap();
        std::os::unix::fs::symlink("fresh.toml", &middle).unwrap();
        awkward_settings().save(&chain).unwrap();
        assert!(
            fs::symlink_metadata(&middle)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_bitwise_equal(
            &awkward_settings(),
            &Settings::load(dir.join("fresh.toml")).unwrap(),
        );
        // A loop is refused, and its links stay links.
        let (a, b) = (dir.join("a.toml"), dir.join("b.toml"));
        std::os::unix::fs::symlink("b.toml", &a).unwrap();
        std::os::unix::fs::symlink("a.toml", &b).unwrap();
        let e = Settings::default().save(&a).unwrap_err();
        assert!(e.to_string().contains("a loop"), "{e}");
        assert!(fs::symlink_metadata(&b).unwrap().file_type().is_symlink());
        // A socket (as a device or pipe) is not replaced.
        let socket = dir.join("socket.toml");
        let _listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
        let e = Settings::default().save(&socket).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(!fs::metadata(&socket).unwrap().is_file(), "replaced");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_saves_leave_the_old_file_and_no_temporary() {
        let dir = scratch_dir("failed-save");
        let path = dir.join("jump.toml");
        Settings::default().save(&path).unwrap();
        let before = fs::read(&path).unwrap();

        // Invalid settings are refused before anything is written.
        let mut bad = Settings::default();
        bad.controls.knee[3] = f64::NAN;
        let e = bad.save(&path).unwrap_err();
        assert_eq!(e.key(), Some("controls.knee[3]"));
        assert!(e.to_string().contains("jump.toml"), "{e}");
        assert_eq!(fs::read(&path).unwrap(), before);

        // The rename fails: the target is a non-empty directory.
        let blocker = dir.join("blocked.toml");
        fs::create_dir(&blocker).unwrap();
        fs::write(blocker.join("keep"), b"x").unwrap();
        let e = Settings::default().save(&blocker).unwrap_err();
        assert!(
            matches!(
                e.kind,
                SettingsErrorKind::Io {
                    action: "write",
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("blocked.toml"), "{e}");
        assert_eq!(dir_entries(&dir), ["blocked.toml", "jump.toml"]);
        assert_eq!(fs::read(blocker.join("keep")).unwrap(), b"x");

        // The directory does not exist.
        let e = Settings::default()
            .save(dir.join("missing").join("jump.toml"))
            .unwrap_err();
        assert!(matches!(e.kind, SettingsErrorKind::Io { .. }));
        assert_eq!(fs::read(&path).unwrap(), before);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_file_names_the_file() {
        let e = Settings::load("/nonexistent/dir/lab1.toml").unwrap_err();
        let message = e.to_string();
        assert!(
            message.starts_with("/nonexistent/dir/lab1.toml: cannot read"),
            "{message}"
        );
        assert!(std::error::Error::source(&e).is_some());
    }

    fn with(from: &str, to: &str) -> String {
        assert!(SCHEMA_EXAMPLE.contains(from), "test typo: {from}");
        SCHEMA_EXAMPLE.replacen(from, to, 1)
    }

    #[test]
    fn unknown_keys_are_errors_with_key_and_line() {
        let e = load_err(&with("knee = 80.0", "kne = 80.0"));
        assert_eq!(e.key(), Some("pose.kne"));
        assert_eq!(e.line, Some(4));
        let message = e.to_string();
        assert!(
            message.starts_with("lab.toml:4:1: unknown key `pose.kne`"),
            "{message}"
        );
        assert!(message.contains("`knee`"), "{message}");

        let e = load_err(&format!("speed = 3\n{SCHEMA_EXAMPLE}"));
        assert_eq!(e.key(), Some("speed"));
        assert_eq!(e.line, Some(1));

        let e = load_err(&with("ligament = true", "ligament = true\nmuscles = true"));
        assert_eq!(e.key(), Some("passive.muscles"));
        assert_eq!(e.line, Some(9));

        let e = load_err(&with("[controls]", "[control]"));
        assert_eq!(e.key(), Some("control"));
    }

    #[test]
    fn a_wrong_format_says_what_was_found_and_expected() {
        let e = load_err(&with("jumper-settings/1", "jumper-settings/2"));
        assert!(
            matches!(&e.kind, SettingsErrorKind::WrongFormat { found } if found == "jumper-settings/2")
        );
        let message = e.to_string();
        assert!(message.starts_with("lab.toml:1:"), "{message}");
        assert!(
            message.contains("\"jumper-settings/2\", expected \"jumper-settings/1\""),
            "{message}"
        );
    }

    /// The slips a student makes by hand, each named with its key and the
    /// likely fix: a bare word for a switch, a key given twice, a decimal
    /// comma in a curve, a misspelt `[optimize]` key.
    #[test]
    fn hand_slips_name_their_key_and_fix() {
        let e = load_err(&with("ground = false", "ground = yes"));
        assert_eq!(e.line, Some(7));
        let m = e.to_string();
        assert!(m.contains("`passive.ground`:"), "{m}");
        assert!(m.contains("a switch is `true` or `false`"), "{m}");

        let e = load_err(&with("duration = 0.5", "duration = 0.5\nankle = [1, 2]"));
        assert_eq!(e.line, Some(13));
        let m = e.to_string();
        assert!(m.contains("`controls.ankle`: duplicate key"), "{m}");

        let e = load_err(&with("[136.0, 136.0,", "[136,5, 136.0,"));
        let m = e.to_string();
        assert!(
            m.contains("has 11 nodes") && m.contains("a decimal comma?"),
            "{m}"
        );
        // Eleven numbers with spaces after the commas are only a count.
        let e = load_err(&with("[136.0, 136.0,", "[136.0, 1.0, 136.0,"));
        assert!(!e.to_string().contains("decimal comma"), "{e}");

        let e = load_err(&format!(
            "{SCHEMA_EXAMPLE}[optimize]\nfree_curvs = [\"knee\"]\n"
        ));
        let m = e.to_string();
        assert!(m.contains("unknown key `optimize.free_curvs`"), "{m}");
        assert!(m.contains("did you mean `free_curves`?"), "{m}");
    }

    #[test]
    fn wrong_node_counts_name_the_curve() {
        let e = load_err(&with("[37.0, 37.0, ", "[37.0, "));
        assert!(matches!(&e.kind,
            SettingsErrorKind::WrongNodeCount { curve, found: 9, .. } if curve == "controls.ankle"));
        assert_eq!(e.line, Some(12));
        assert_eq!(
            e.to_string(),
            "lab.toml:12:9: `controls.ankle` has 9 nodes, expected 10"
        );

        let e = load_err(&with("[85.0, ", "[1.0, 2.0, 85.0, "));
        assert!(
            e.to_string()
                .ends_with("`controls.toe` has 12 nodes, expected 10"),
            "{e}"
        );
        let e = load_err(&with("[1, 2, 3, 4, 5, 6, 7, 8, 9, 10.5]", "[]"));
        assert!(
            e.to_string()
                .ends_with("`controls.hip` has 0 nodes, expected 10"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_numbers_name_the_key() {
        let e = load_err(&with("[1, 2, 3, 4, ", "[1, 2, 3, nan, "));
        assert_eq!(e.key(), Some("controls.hip[3]"));
        assert_eq!(e.line, Some(14));
        assert!(e.to_string().contains("`controls.hip[3]` is NaN"), "{e}");

        let e = load_err(&with("hip = 90.0", "hip = -inf"));
        assert_eq!(e.key(), Some("pose.hip"));
        assert_eq!(e.line, Some(5));
        assert!(e.to_string().contains("must be a finite number"));

        let e = load_err(&with("duration = 0.5", "duration = inf"));
        assert_eq!(e.key(), Some("controls.duration"));
    }

    #[test]
    fn the_duration_must_be_positive() {
        for bad in ["0.0", "-0.5", "0"] {
            let e = load_err(&with("duration = 0.5", &format!("duration = {bad}")));
            assert!(matches!(
                e.kind,
                SettingsErrorKind::NonPositiveDuration { .. }
            ));
            assert_eq!(e.line, Some(10));
            assert!(
                e.to_string()
                    .contains("must be a positive number of seconds"),
                "{e}"
            );
        }
    }

    #[test]
    fn a_duration_in_milliseconds_is_named_as_such() {
        let e = load_err(&with("duration = 0.5", "duration = 500"));
        assert!(matches!(e.kind, SettingsErrorKind::DurationTooLong { .. }));
        assert_eq!((e.key(), e.line), (Some("controls.duration"), Some(10)));
        assert!(e.to_string().contains("was it in milliseconds?"), "{e}");
        // Ten seconds is the most taken; a longer hold is still a duration.
        let ten = with("duration = 0.5", &format!("duration = {MAX_DURATION_S:?}"));
        assert!(Settings::from_toml_str(&ten, "lab.toml").is_ok());
    }

    #[test]
    fn missing_keys_are_named() {
        let cases = [
            ("format = \"jumper-settings/1\"\n", "format"),
            ("hip = 90.0\n", "pose.hip"),
            ("ground = false\n", "passive.ground"),
            ("duration = 0.5\n", "controls.duration"),
            (
                "knee  = [136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0, 136.0]\n",
                "controls.knee",
            ),
        ];
        for (line, key) in cases {
            let e = load_err(&with(line, ""));
            assert!(
                matches!(e.kind, SettingsErrorKind::MissingKey { .. }),
                "{e:?}"
            );
            assert_eq!(e.key(), Some(key));
            assert!(
                e.to_string().contains(&format!("missing key `{key}`")),
                "{e}"
            );
        }
        // A missing whole table.
        let no_pose = with("[pose]", "[stance]")
            .replace("[stance]", "")
            .replace("ankle = 30.0\nknee = 80.0\nhip = 90.0\n", "");
        let e = load_err(&no_pose);
        assert_eq!(e.key(), Some("pose"));
        // A missing key inside a table points at the table.
        let e = load_err(&with("knee = 80.0\n", ""));
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn wrong_types_and_syntax_errors_have_lines() {
        let e = load_err(&with("ankle = 30.0", "ankle = \"thirty\""));
        assert_eq!(e.key(), Some("pose.ankle"));
        assert_eq!(e.line, Some(3));
        assert!(e.to_string().contains("invalid type"), "{e}");

        let e = load_err(&with("ground = false", "ground = 0"));
        assert_eq!(e.key(), Some("passive.ground"));

        let e = load_err(&with("[passive]", "[passive"));
        assert!(matches!(e.kind, SettingsErrorKind::Toml { .. }));
        assert_eq!(e.line, Some(6));
        assert!(e.to_string().starts_with("lab.toml:6:"), "{e}");

        let e = load_err("");
        assert_eq!(e.key(), Some("format"));
    }

    #[test]
    fn passive_constants_can_be_overridden() {
        let text = with(
            "ligament = true",
            "ligament = true\n\
             [passive.ground_contact]\n\
             stiffness = 1000.0\n\
             [passive.ligaments]\n\
             joint_damping = 0.1\n\
             [passive.ligaments.knee]\n\
             flexion_stop = { amplitude = 11.0, rate = 11.0, angle = 2.5 }\n\
             extension_stop = { amplitude = -6.0, rate = -34.0, angle = -0.1 }",
        );
        let s = load(&text).unwrap();
        let g = s.passive.ground_contact.unwrap();
        // Left-out keys keep the reference values.
        assert_eq!((g.stiffness, g.damping), (1000.0, 300.0));
        let l = s.passive.ligaments.unwrap();
        assert_eq!(l.joint_damping, 0.1);
        assert_eq!(l.legs, 2.0);
        assert_eq!(l.ankle, Ligaments::ANDERSON_PANDY_1999.ankle);
        assert_eq!(l.knee.offset, 0.0);
        assert_eq!(l.knee.flexion_stop.angle, 2.5);
        // Ground is switched off: its constants are kept but not used.
        let model = s.passive.model();
        assert_eq!(model.ground, None);
        assert_eq!(model.ligaments, Some(l));
        // And they survive a round trip.
        assert_eq!(load(&s.to_toml_string()).unwrap(), s);

        let e = load_err(&with(
            "ligament = true",
            "ligament = true\n[passive.ligaments.hip]\n\
             flexion_stop = { amplitude = 1.0, rate = nan, angle = 1.0 }\n\
             extension_stop = { amplitude = -1.0, rate = -20.0, angle = -0.5 }",
        ));
        assert_eq!(e.key(), Some("passive.ligaments.hip.flexion_stop.rate"));
        // A joint table replaces that joint's limits whole.
        let e = load_err(&with(
            "ligament = true",
            "ligament = true\n[passive.ligaments.hip.flexion_stop]\namplitude = 1.0\nrate = 2.0\nangle = 1.0",
        ));
        assert_eq!(e.key(), Some("passive.ligaments.hip.extension_stop"));
        assert!(e.to_string().contains("missing key"), "{e}");
        let e = load_err(&with(
            "ligament = true",
            "ligament = true\n[passive.ground_contact]\nstifness = 3.0",
        ));
        assert_eq!(e.key(), Some("passive.ground_contact.stifness"));
        assert_eq!(e.line, Some(10));
        let e = load_err(&with(
            "ligament = true",
            "ligament = true\n[passive.ground_contact]\ndamping = -3.0",
        ));
        assert!(
            e.to_string()
                .contains("`passive.ground_contact.damping` must not be negative"),
            "{e}"
        );
    }

    /// `[model]` overrides the model file's parameters by name: the model
    /// built from the settings has them, and only them, changed (the total
    /// mass is checked against the sum of the file's masses, with the
    /// override in place of the trunk's); bad names and values are errors
    /// naming the key and its line.
    #[test]
    fn model_parameters_can_be_overridden() {
        let text = format!("{SCHEMA_EXAMPLE}\n[model]\nm_trunk = 60\nl_shank = 0.43\n");
        let s = load(&text).unwrap();
        assert_eq!(s.model.len(), 2);
        let model = s.model();
        let p = model.params();
        assert_eq!(p.get("m_trunk"), Some(60.0));
        assert_eq!(p.get("l_shank"), Some(0.43));
        let mut masses = 0.0;
        for info in eom::PARAMETERS {
            let value = p.get(info.name).unwrap();
            if info.name != "m_trunk" && info.name != "l_shank" {
                assert_eq!(value, info.default, "{} changed", info.name);
            }
            if info.unit == "kg" {
                masses += if info.name == "m_trunk" {
                    60.0
                } else {
                    info.default
                };
            }
        }
        assert!((model.total_mass() - masses).abs() < 1e-12);
        assert!(
            (model.total_mass() - Model::default().total_mass() - (60.0 - 55.767)).abs() < 1e-9
        );
        // A round trip keeps them; no table, no overrides.
        assert_eq!(load(&s.to_toml_string()).unwrap(), s);
        assert!(!Settings::default().to_toml_string().contains("[model]"));

        let line = SCHEMA_EXAMPLE.lines().count() + 3;
        let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\nm_trunkk = 60\n"));
        assert_eq!(e.key(), Some("model.m_trunkk"));
        assert_eq!(e.line, Some(line));
        assert!(
            e.to_string().contains("expected one of g, phi_foot0"),
            "{e}"
        );
        let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\nm_foot = 0.0\n"));
        assert_eq!(e.key(), Some("model.m_foot"));
        assert!(e.to_string().contains("must be positive"), "{e}");
        let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\ni_trunk = -3.9\n"));
        assert!(e.to_string().contains("must be positive"), "{e}");
        for length in ["l_thigh = -0.4", "d_thigh = -5.0"] {
            let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\n{length}\n"));
            assert!(
                e.to_string().contains("must not be negative"),
                "{length}: {e}"
            );
        }
        let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\ng = nan\n"));
        assert_eq!(e.key(), Some("model.g"));
        assert!(matches!(e.kind, SettingsErrorKind::NonFinite { .. }), "{e}");
        let e = load_err(&format!("{SCHEMA_EXAMPLE}\n[model]\nl_thigh = \"long\"\n"));
        assert_eq!(e.key(), Some("model.l_thigh"));
        // A length may be zero (a d_* mass centre at its joint).
        assert!(load(&format!("{SCHEMA_EXAMPLE}\n[model]\nd_trunk = 0.0\n")).is_ok());
    }

    #[test]
    fn controls_give_splines() {
        let s = load(SCHEMA_EXAMPLE).unwrap();
        let [toe, _, _, hip] = s.controls.splines().unwrap();
        assert_eq!(toe.value(0.3), 85.0);
        assert_eq!(hip.t_end(), 0.5);
        assert!((hip.value(0.5 / 9.0 * 4.0) - 5.0).abs() < 1e-12);
        let c = Controls::constant(0.4, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(c.knee, [3.0; 10]);
        let mut c = c;
        c.curves_mut()[3][0] = 7.0;
        assert_eq!(c.hip[0], 7.0);
    }

    #[test]
    fn mangled_files_give_errors_not_panics() {
        let text = format!("{SCHEMA_EXAMPLE}# é ü\n");
        let cuts: Vec<usize> = (0..=text.len())
            .filter(|&i| text.is_char_boundary(i))
            .collect();
        for &i in &cuts {
            for insert in [
                "", "é", "[", "]", "=", "\"", "nan", "\n", "[[x]]\n", "1e999",
            ] {
                let mut mangled = text[..i].to_string();
                mangled.push_str(insert);
                // Delete the next character when inserting nothing.
                let rest = &text[i..];
                let skip = if insert.is_empty() {
                    rest.chars().next().map_or(0, char::len_utf8)
                } else {
                    0
                };
                mangled.push_str(&rest[skip..]);
                if let Err(e) = load(&mangled) {
                    let message = e.to_string();
                    assert!(message.starts_with("lab.toml"), "{message}");
                    if let Some(line) = e.line {
                        assert!(line <= mangled.lines().count() + 1, "{message}");
                    }
                }
            }
        }
    }

    #[test]
    fn validate_checks_settings_built_in_code() {
        assert!(Settings::default().validate().is_ok());
        let mut s = Settings::default();
        s.controls.duration = 0.0;
        assert_eq!(s.validate().unwrap_err().key(), Some("controls.duration"));
    }

    #[test]
    fn locking_a_curve_edits_free_curves_and_nothing_else() {
        let locks = |s: &Settings| -> Vec<bool> { (0..4).map(|j| s.curve_locked(j)).collect() };
        let plain = Settings::default();
        assert_eq!(locks(&plain), [false; 4], "no table: all free");
        let task9 = plain.with_curve_locked(1, true).with_curve_locked(0, true);
        assert_eq!(locks(&task9), [true, true, false, false]);
        let table = task9.optimize.as_ref().unwrap();
        assert_eq!(table.free_curves, ["knee", "hip"]);
        assert_eq!(
            OptimizeSettings {
                free_curves: OptimizeSettings::default().free_curves,
                ..table.clone()
            },
            OptimizeSettings::default(),
            "only free_curves differs from the defaults"
        );
        // Saved and loaded, the locks come back.
        let back = Settings::from_toml_str(&task9.to_toml_string(), "task9.toml").unwrap();
        assert_eq!(back, task9);
        // Freed again, the table holds only defaults and goes away.
        let freed = task9
            .with_curve_locked(0, false)
            .with_curve_locked(1, false);
        assert_eq!(freed, plain);
        // A table's other keys stay; free_curves comes out in joint order.
        let mut tuned = plain.clone();
        tuned.optimize = Some(OptimizeSettings {
            free_curves: vec!["hip".into(), "toe".into()],
            budget_seconds: 5.0,
            ..OptimizeSettings::default()
        });
        let t = tuned.with_curve_locked(3, true).with_curve_locked(2, false);
        let o = t.optimize.unwrap();
        assert_eq!(o.free_curves, ["toe", "knee"]);
        assert_eq!(o.budget_seconds, 5.0);
        // No such curve: nothing is locked.
        assert!(!task9.curve_locked(4));
    }

    #[test]
    fn a_budget_is_kept_in_the_optimize_table_with_its_other_keys() {
        let plain = Settings::default();
        let long = plain.with_budget_seconds(90.0);
        let table = long.optimize.as_ref().expect("a table is made");
        assert_eq!(table.budget_seconds, 90.0);
        let back = Settings::from_toml_str(&long.to_toml_string(), "long.toml").unwrap();
        assert_eq!(back, long);
        // With a lock, then the default budget again: only the lock stays.
        let default_budget = OptimizeSettings::default().budget_seconds;
        let both = long.with_curve_locked(0, true);
        let locked = both.with_budget_seconds(default_budget);
        assert!(locked.curve_locked(0));
        assert_eq!(locked, plain.with_curve_locked(0, true));
        // Nothing but the default budget: no table.
        assert_eq!(long.with_budget_seconds(default_budget), plain);
    }
}
