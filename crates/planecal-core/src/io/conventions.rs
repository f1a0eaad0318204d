//! Joint conventions: how a controller's logged joint values relate to the model's joint values.
//!
//! A controller's log is recorded in its own conventions, not the URDF's: a joint may turn the
//! other way (sign), go through a gear or encoder ratio (scale), have a different zero (offset),
//! or be logged in another unit than the rest of the log. The user declares them in a small TOML
//! file (`planecal calibrate --joints FILE`); every joint not named keeps the identity.
//!
//! ```toml
//! [joint.q_1]
//! sign = -1          # +1 or -1 (default +1): the log turns the other way from the model's axis
//! scale = 1.0        # gear / encoder ratio (default 1; not 0)
//! offset = 90.0      # the model's zero minus the log's, in deg (revolute) or mm (prismatic),
//!                    # whatever the column's unit (default 0)
//! unit = "deg"       # the unit this column is really logged in (rad|deg for revolute joints,
//!                    # m|mm for prismatic ones); default: the log's `# units:` line
//! ```
//!
//! The one formula, with `u` the SI factor of the column's unit (`unit`, else the log's) and
//! `offset` in SI:
//!
//! ```text
//! q_model = sign · scale · u · q_log + offset
//! ```
//!
//! The offset has a fixed unit (deg/mm, like every figure the CLI prints) rather than the
//! column's, so a line suggested by the diagnosis reads the same whatever unit the log declared.
//!
//! It is applied in one place, [`Conventions::apply`], to each reading as the log reader
//! streams it into the data set ([`super::load_data_with_conventions`]; [`Conventions::apply_to_logs`]
//! for logs already parsed), so estimated-plane guesses, the diagnosis and the fit all see model
//! joint values.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::logs::{AngleUnit, LengthUnit, LogUnits, PointLog, TouchLog};
use super::planes::key_at_line;
use super::{line_of_offset, read_text};
use crate::error::{Error, Result};
use crate::model::{JointType, Model};

/// A unit a joint column can be logged in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnUnit {
    /// Radians (revolute joints).
    Rad,
    /// Degrees (revolute joints).
    Deg,
    /// Metres (prismatic joints).
    M,
    /// Millimetres (prismatic joints).
    Mm,
}

impl ColumnUnit {
    /// Factor to SI (rad or m).
    pub fn to_si(self) -> f64 {
        match self {
            ColumnUnit::Rad => AngleUnit::Rad.to_si(),
            ColumnUnit::Deg => AngleUnit::Deg.to_si(),
            ColumnUnit::M => LengthUnit::M.to_si(),
            ColumnUnit::Mm => LengthUnit::Mm.to_si(),
        }
    }

    /// The unit's name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            ColumnUnit::Rad => "rad",
            ColumnUnit::Deg => "deg",
            ColumnUnit::M => "m",
            ColumnUnit::Mm => "mm",
        }
    }

    /// Parses `rad`, `deg`, `m` or `mm`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "rad" => Some(ColumnUnit::Rad),
            "deg" => Some(ColumnUnit::Deg),
            "m" => Some(ColumnUnit::M),
            "mm" => Some(ColumnUnit::Mm),
            _ => None,
        }
    }

    fn is_angle(self) -> bool {
        matches!(self, ColumnUnit::Rad | ColumnUnit::Deg)
    }
}

/// The convention of one joint column (see the [module docs](self) for the formula).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointConvention {
    /// The model's joint name (the log's column name).
    pub joint: String,
    /// +1 or −1.
    pub sign: f64,
    /// Gear or encoder ratio (non-zero).
    pub scale: f64,
    /// Zero offset (SI: rad or m), added after sign, scale and unit.
    pub offset: f64,
    /// Whether the joint is prismatic (the offset is then a length, else an angle).
    pub prismatic: bool,
    /// The unit the column is logged in; `None` = the log's declared unit.
    pub unit: Option<ColumnUnit>,
    /// 1-based line of its table in the conventions file (0 when built in code).
    pub line: usize,
}

impl JointConvention {
    /// The identity convention of `joint`.
    pub fn identity(joint: &str, prismatic: bool) -> Self {
        JointConvention { joint: joint.into(), sign: 1.0, scale: 1.0, offset: 0.0, prismatic, unit: None, line: 0 }
    }

    /// The offset in the file's unit: deg for a revolute joint, mm for a prismatic one.
    pub fn offset_in_file_unit(&self) -> f64 {
        self.offset / self.offset_unit()
    }

    fn offset_unit(&self) -> f64 {
        if self.prismatic { LengthUnit::Mm.to_si() } else { AngleUnit::Deg.to_si() }
    }

    /// Model joint value (SI) from a logged value `raw` in a column whose declared unit has SI
    /// factor `declared`: `sign · scale · u · raw + offset`.
    pub fn to_model(&self, raw: f64, declared: f64) -> f64 {
        let u = self.unit.map_or(declared, ColumnUnit::to_si);
        self.sign * self.scale * u * raw + self.offset
    }

    /// Whether this is the identity (changes nothing).
    pub fn is_identity(&self) -> bool {
        self.sign == 1.0 && self.scale == 1.0 && self.offset == 0.0 && self.unit.is_none()
    }
}

impl fmt::Display for JointConvention {
    /// The TOML line that declares this convention, e.g. `joint.q_1 = { sign = -1 }` (what a
    /// user pastes into the `--joints` file); only the keys that differ from the identity.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let bare =
            !self.joint.is_empty() && self.joint.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        let key =
            if bare { self.joint.clone() } else { serde_json::to_string(&self.joint).expect("strings serialize") };
        let mut parts = vec![];
        if self.sign != 1.0 {
            parts.push(format!("sign = {}", self.sign));
        }
        if self.scale != 1.0 {
            parts.push(format!("scale = {}", self.scale));
        }
        if self.offset != 0.0 {
            parts.push(format!("offset = {}", round_for_humans(self.offset_in_file_unit())));
        }
        if let Some(u) = self.unit {
            parts.push(format!("unit = \"{}\"", u.name()));
        }
        write!(f, "joint.{key} = {{ {} }}", parts.join(", "))
    }
}

/// A value printed with at most 9 significant decimals (an offset of 90° computed as
/// `π/2 / (π/180)` prints as 90, not 90.00000000000001).
fn round_for_humans(v: f64) -> f64 {
    /// 10⁹: nine decimals, far below any offset a user writes, far above the rounding noise.
    const SCALE: f64 = 1e9;
    (v * SCALE).round() / SCALE
}

/// The declared conventions of a model's joints (identity for every joint not named).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Conventions {
    /// The file (or the name given to the text).
    pub path: PathBuf,
    /// One entry per joint named in the file, in the model's joint order.
    pub joints: Vec<JointConvention>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    joint: BTreeMap<String, toml::Spanned<RawJoint>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    sign: Option<toml::Spanned<f64>>,
    scale: Option<toml::Spanned<f64>>,
    offset: Option<toml::Spanned<f64>>,
    unit: Option<toml::Spanned<String>>,
}

fn input_err(path: &Path, line: usize, field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Input { path: path.to_path_buf(), line, field: field.into(), message: message.into() }
}

impl Conventions {
    /// Loads a conventions file for `model` (see the [module docs](self)).
    pub fn load(path: &Path, model: &Model) -> Result<Self> {
        let text = read_text(path)?;
        Self::from_toml_str(&text, path, model)
    }

    /// [`Conventions::load`] from text; `source` names the text in errors. Every error names
    /// the file, the line and the key (`joint.<name>.<key>`).
    pub fn from_toml_str(text: &str, source: impl AsRef<Path>, model: &Model) -> Result<Self> {
        let path = source.as_ref();
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| line_of_offset(text, s.start));
            input_err(path, line, key_at_line(text, line).unwrap_or_else(|| "toml".into()), e.message().trim())
        })?;
        let mut joints = vec![];
        for (name, table) in &raw.joint {
            let line = line_of_offset(text, table.span().start);
            let key = |k: &str| format!("joint.{name}.{k}");
            let at = |s: &toml::Spanned<f64>| line_of_offset(text, s.span().start);
            let j = model.joints().iter().find(|j| &j.name == name).ok_or_else(|| {
                let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
                input_err(
                    path,
                    line,
                    format!("joint.{name}"),
                    format!("model `{}` has no joint `{name}`; its joints: {}", model.name(), names.join(", ")),
                )
            })?;
            let t = table.get_ref();
            let mut c = JointConvention { line, ..JointConvention::identity(name, j.kind == JointType::Prismatic) };
            if let Some(s) = &t.sign {
                if *s.get_ref() != 1.0 && *s.get_ref() != -1.0 {
                    return Err(input_err(
                        path,
                        at(s),
                        key("sign"),
                        format!("sign must be +1 or -1, not {}", s.get_ref()),
                    ));
                }
                c.sign = *s.get_ref();
            }
            if let Some(s) = &t.scale {
                let v = *s.get_ref();
                if v == 0.0 || !v.is_finite() {
                    return Err(input_err(
                        path,
                        at(s),
                        key("scale"),
                        format!("scale (gear/encoder ratio) must be finite and non-zero, not {v}"),
                    ));
                }
                c.scale = v;
            }
            if let Some(s) = &t.offset {
                if !s.get_ref().is_finite() {
                    return Err(input_err(path, at(s), key("offset"), "offset must be finite"));
                }
                c.offset = *s.get_ref() * c.offset_unit();
            }
            if let Some(u) = &t.unit {
                let uline = line_of_offset(text, u.span().start);
                let want = if j.kind == JointType::Prismatic {
                    "m or mm (a prismatic joint)"
                } else {
                    "rad or deg (a revolute joint)"
                };
                let unit = ColumnUnit::parse(u.get_ref().trim()).ok_or_else(|| {
                    input_err(path, uline, key("unit"), format!("unknown unit `{}`: {want}", u.get_ref()))
                })?;
                if unit.is_angle() == (j.kind == JointType::Prismatic) {
                    return Err(input_err(
                        path,
                        uline,
                        key("unit"),
                        format!("`{}` does not fit joint `{name}`: {want}", unit.name()),
                    ));
                }
                c.unit = Some(unit);
            }
            joints.push(c);
        }
        let order = |c: &JointConvention| model.joints().iter().position(|j| j.name == c.joint);
        joints.sort_by_key(order);
        Ok(Conventions { path: path.to_path_buf(), joints })
    }

    /// Conventions built in code (e.g. from Python arguments); checks names and values like a file.
    pub fn new(model: &Model, joints: Vec<JointConvention>) -> Result<Self> {
        let mut text = String::new();
        for c in &joints {
            text += &format!(
                "[joint.\"{}\"]\nsign = {:?}\nscale = {:?}\noffset = {:?}\n",
                c.joint.replace('"', "\\\""),
                c.sign,
                c.scale,
                c.offset_in_file_unit()
            );
            if let Some(u) = c.unit {
                text += &format!("unit = \"{}\"\n", u.name());
            }
        }
        let mut out = Self::from_toml_str(&text, "<joint conventions>", model)?;
        out.path = PathBuf::new();
        for c in &mut out.joints {
            c.line = 0;
        }
        Ok(out)
    }

    /// The non-identity entries (what the report lists).
    pub fn declared(&self) -> impl Iterator<Item = &JointConvention> {
        self.joints.iter().filter(|c| !c.is_identity())
    }

    /// Converts a joint vector read with SI factors `declared` (per joint: what the log's units
    /// line gave) from the log's conventions to the model's, in place.
    pub fn apply(&self, model: &Model, q: &mut [f64], declared: &[f64]) {
        for c in &self.joints {
            if let Some(j) = model.joints().iter().position(|j| j.name == c.joint) {
                q[j] = c.to_model(q[j] / declared[j], declared[j]);
            }
        }
    }

    /// [`Conventions::apply`] to every touch and point reading of logs already parsed, in place.
    pub fn apply_to_logs(&self, model: &Model, touches: &mut [TouchLog], points: &mut [PointLog]) {
        for log in touches.iter_mut() {
            let declared = declared_factors(model, &log.units);
            for t in &mut log.touches {
                self.apply(model, &mut t.q, &declared);
            }
        }
        for log in points.iter_mut() {
            let declared = declared_factors(model, &log.units);
            for p in &mut log.points {
                self.apply(model, &mut p.q, &declared);
            }
        }
    }
}

/// SI factor of each joint column as the log's units line declared it (the reader refuses a
/// log without the unit a joint needs, so a missing one never reaches here from a file).
fn declared_factors(model: &Model, units: &LogUnits) -> Vec<f64> {
    model
        .joints()
        .iter()
        .map(|j| match j.kind {
            JointType::Prismatic => units.length.map_or(1.0, LengthUnit::to_si),
            _ => units.angle.map_or(1.0, AngleUnit::to_si),
        })
        .collect()
}
