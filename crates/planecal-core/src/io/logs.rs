//! Recorded calibration logs: touch logs and point (tracker) logs in CSV, and the planes file
//! in TOML. Everything is converted to SI (m, rad) on reading; every parse error is an
//! [`Error::Input`] naming the file, the 1-based line and the column (or key).
//!
//! # Touch log (CSV)
//!
//! ```text
//! # units: angle=deg, length=mm
//! plane,q_1,q_2,q_3
//! x_wall,102.93,18.17,55.512
//! z_table,-35.02,45.84,113.976
//! ```
//!
//! - Lines starting with `#` are comments and blank lines are skipped. One comment line before
//!   the header **declares the units**: `# units: angle=rad|deg, length=m|mm` (keys separated
//!   by commas or spaces). `angle` is required when the model has a revolute joint (it applies
//!   to revolute joint columns), `length` when it has a prismatic joint (prismatic columns) and
//!   for point logs (`x`, `y`, `z` too). There is no default: a log without the declaration is
//!   refused, so degrees are never read as radians.
//! - The first other line is the header. One row per touch: the column `plane` names a plane of
//!   the planes file, and there is one column per joint of the model, named after the joint
//!   ([`KinematicModel::joints`]`()[i].name`), in any order. An optional column `pose` (any
//!   text) says which touches were recorded at one pose of the robot: held-out validation keeps
//!   them together. Other columns are ignored, with a note returned to the caller.
//! - Fields are separated by commas; a field may be double-quoted (`""` is a quote inside).
//!
//! # Point log (CSV)
//!
//! The same, with the columns `x`, `y`, `z` (the measured tool point, e.g. a laser-tracker
//! reading, in the declared length unit) instead of `plane`.
//!
//! # Planes file (TOML)
//!
//! ```toml
//! units = { length = "mm" }         # "m" or "mm"; required
//!
//! [[plane]]                         # a known plane: n·x + offset = 0
//! name = "x_wall"
//! normal = [1, 0, 0]                # any non-zero length; the equation is normalised as a whole
//! offset = -304.4
//!
//! [[plane]]                         # known, through a point
//! name = "y_wall"
//! normal = [0, 1, 0]
//! point = [0, -437.91, 0]
//!
//! [[plane]]                         # known, through three points
//! name = "z_table"
//! points = [[0, 0, -4], [100, 0, -4], [0, 100, -4]]
//!
//! [[plane]]                         # estimated with the robot; the geometry is the initial guess
//! name = "table"
//! estimated = true                  # no geometry: guess = best plane through the nominal touches
//! ```
//!
//! A plane is given by exactly one of `normal` + `offset`, `normal` + `point`, or `points`.
//! An estimated plane may omit its geometry: the initial guess is then the least-squares plane
//! through its touches computed with the model as loaded (at least three, not collinear).

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use super::{line_of_offset, read_text};
use crate::error::{Error, Result};
use crate::measure::{DataSet, Plane, PlaneEntry};
use crate::model::{JointType, KinematicModel};

// ---------------------------------------------------------------------------------------------
// Units.

/// Unit of the angle columns of a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AngleUnit {
    /// Radians.
    Rad,
    /// Degrees.
    Deg,
}

/// Unit of the length columns of a log or of a planes file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum LengthUnit {
    /// Metres.
    #[serde(rename = "m")]
    M,
    /// Millimetres.
    #[serde(rename = "mm")]
    Mm,
}

impl AngleUnit {
    /// Factor to radians.
    pub fn to_si(self) -> f64 {
        match self {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => PI / 180.0,
        }
    }
}

impl LengthUnit {
    /// Factor to metres.
    pub fn to_si(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
        }
    }
}

/// The units a log declared in its `# units:` line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogUnits {
    /// `angle=…`, if declared.
    pub angle: Option<AngleUnit>,
    /// `length=…`, if declared.
    pub length: Option<LengthUnit>,
    /// Line of the declaration (0 when absent).
    pub line: usize,
}

const UNITS_HELP: &str = "declare the units in a comment line before the header, e.g. `# units: angle=deg, length=mm` (angle: rad|deg, length: m|mm)";

// ---------------------------------------------------------------------------------------------
// A small line-exact CSV reader.

struct Csv {
    path: PathBuf,
    header: Vec<String>,
    header_line: usize,
    rows: Vec<(usize, Vec<String>)>,
    units: LogUnits,
}

fn input_err(path: &Path, line: usize, field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Input { path: path.to_path_buf(), line, field: field.into(), message: message.into() }
}

/// Splits one CSV line into fields (double quotes, `""` escapes), trimming unquoted whitespace.
fn split_fields(line: &str) -> std::result::Result<Vec<String>, String> {
    let mut fields = vec![];
    let mut chars = line.chars().peekable();
    loop {
        let mut field = String::new();
        while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
            chars.next();
        }
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        field.push('"');
                    }
                    Some('"') => break,
                    Some(c) => field.push(c),
                    None => return Err("a quoted field is not closed".into()),
                }
            }
            while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
                chars.next();
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => fields.push(field),
                Some(c) => return Err(format!("unexpected `{c}` after a quoted field")),
            }
        } else {
            let mut end = false;
            loop {
                match chars.next() {
                    None => {
                        end = true;
                        break;
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
            fields.push(field.trim().to_string());
            if end {
                return Ok(fields);
            }
        }
    }
}

fn parse_units(path: &Path, line_no: usize, spec: &str) -> Result<LogUnits> {
    let mut u = LogUnits { line: line_no, ..Default::default() };
    let tokens: Vec<&str> = spec.split([',', ' ', '\t', ';']).filter(|t| !t.is_empty()).collect();
    if tokens.is_empty() {
        return Err(input_err(path, line_no, "units", format!("the units line declares nothing; {UNITS_HELP}")));
    }
    for t in tokens {
        let (k, v) = t.split_once('=').ok_or_else(|| input_err(path, line_no, "units", format!("`{t}` is not `key=value`; {UNITS_HELP}")))?;
        match (k.trim().to_ascii_lowercase().as_str(), v.trim().to_ascii_lowercase().as_str()) {
            ("angle", "rad") => u.angle = Some(AngleUnit::Rad),
            ("angle", "deg") => u.angle = Some(AngleUnit::Deg),
            ("length", "m") => u.length = Some(LengthUnit::M),
            ("length", "mm") => u.length = Some(LengthUnit::Mm),
            ("angle", other) => return Err(input_err(path, line_no, "units", format!("unknown angle unit `{other}` (rad or deg)"))),
            ("length", other) => return Err(input_err(path, line_no, "units", format!("unknown length unit `{other}` (m or mm)"))),
            (other, _) => return Err(input_err(path, line_no, "units", format!("unknown key `{other}` (angle or length)"))),
        }
    }
    Ok(u)
}

fn parse_csv(text: &str, path: &Path) -> Result<Csv> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut units: Option<LogUnits> = None;
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows = vec![];
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim_end_matches('\r');
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(comment) = trimmed.strip_prefix('#') {
            let c = comment.trim_start();
            if let Some(spec) = c.strip_prefix("units:").or_else(|| c.strip_prefix("units :")) {
                if header.is_some() {
                    return Err(input_err(path, line_no, "units", "the units must be declared before the header"));
                }
                if let Some(prev) = units {
                    return Err(input_err(path, line_no, "units", format!("units declared twice (first on line {})", prev.line)));
                }
                units = Some(parse_units(path, line_no, spec)?);
            }
            continue;
        }
        let fields = split_fields(line).map_err(|m| input_err(path, line_no, "row", m))?;
        if header.is_none() {
            for (k, f) in fields.iter().enumerate() {
                if f.is_empty() {
                    return Err(input_err(path, line_no, format!("column {}", k + 1), "the header has an empty column name"));
                }
                if fields[..k].contains(f) {
                    return Err(input_err(path, line_no, f.clone(), "the column appears twice in the header"));
                }
            }
            header = Some((line_no, fields));
        } else {
            rows.push((line_no, fields));
        }
    }
    let (header_line, header) =
        header.ok_or_else(|| input_err(path, 0, "header", "the file has no header line (and no data)"))?;
    Ok(Csv { path: path.to_path_buf(), header, header_line, rows, units: units.unwrap_or_default() })
}

/// What a column holds.
#[derive(Clone, Copy)]
enum Col {
    Joint(usize),
    Plane,
    Coord(usize),
    Pose,
}

/// The optional touch-log column naming the pose a touch was recorded at.
const POSE_COLUMN: &str = "pose";

impl Csv {
    fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    fn require(&self, name: &str, what: &str) -> Result<usize> {
        self.column(name).ok_or_else(|| {
            input_err(
                &self.path,
                self.header_line,
                name,
                format!("missing column `{name}` ({what}); the header has: {}", self.header.join(", ")),
            )
        })
    }

    /// Maps the model's joints (and `plane` / `x,y,z`) to columns; notes ignored columns.
    fn layout(&self, model: &KinematicModel, extra: &[(&str, Col, &str)], notes: &mut Vec<String>) -> Result<Vec<(usize, Col)>> {
        let mut cols = vec![];
        for (name, col, what) in extra {
            if model.joints().iter().any(|j| j.name == *name) {
                return Err(input_err(
                    &self.path,
                    self.header_line,
                    *name,
                    format!("the model has a joint named `{name}`, which clashes with the reserved column `{name}`"),
                ));
            }
            cols.push((self.require(name, what)?, *col));
        }
        // A touch log's optional `pose` column (unless a joint has that name).
        let is_touch_log = matches!(extra.first(), Some((_, Col::Plane, _)));
        if let Some(c) = self.column(POSE_COLUMN).filter(|_| is_touch_log && !model.joints().iter().any(|j| j.name == POSE_COLUMN)) {
            cols.push((c, Col::Pose));
        }
        let missing: Vec<&str> =
            model.joints().iter().map(|j| j.name.as_str()).filter(|n| self.column(n).is_none()).collect();
        if let Some(first) = missing.first() {
            let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
            return Err(input_err(
                &self.path,
                self.header_line,
                *first,
                format!(
                    "missing joint column `{first}`{}: model `{}` has {} joints ({}), one column each, named after the joint; the header has: {}",
                    if missing.len() > 1 { format!(" (and {} more: {})", missing.len() - 1, missing[1..].join(", ")) } else { String::new() },
                    model.name(),
                    names.len(),
                    names.join(", "),
                    self.header.join(", ")
                ),
            ));
        }
        for (j, joint) in model.joints().iter().enumerate() {
            cols.push((self.column(&joint.name).expect("checked above"), Col::Joint(j)));
        }
        let ignored: Vec<&str> =
            self.header.iter().enumerate().filter(|(k, _)| !cols.iter().any(|(c, _)| c == k)).map(|(_, h)| h.as_str()).collect();
        if !ignored.is_empty() {
            notes.push(format!("{}: ignored column(s) {}", self.path.display(), ignored.join(", ")));
        }
        Ok(cols)
    }

    fn angle_unit(&self) -> Result<f64> {
        self.units.angle.map(AngleUnit::to_si).ok_or_else(|| {
            input_err(&self.path, 1, "units", format!("no angle unit declared and the model has revolute joints; {UNITS_HELP}"))
        })
    }

    fn length_unit(&self, why: &str) -> Result<f64> {
        self.units
            .length
            .map(LengthUnit::to_si)
            .ok_or_else(|| input_err(&self.path, 1, "units", format!("no length unit declared ({why}); {UNITS_HELP}")))
    }

    /// The field of column `c` of a row, or the wrong-field-count error.
    fn field<'r>(&self, line: usize, row: &'r [String], c: usize) -> Result<&'r str> {
        match row.get(c) {
            Some(f) if !f.is_empty() => Ok(f),
            Some(_) => Err(input_err(&self.path, line, self.header[c].clone(), "missing value (the field is empty)")),
            None => Err(input_err(
                &self.path,
                line,
                self.header[c].clone(),
                format!("missing value: the row has {} fields, the header has {}", row.len(), self.header.len()),
            )),
        }
    }

    fn number(&self, line: usize, row: &[String], c: usize) -> Result<f64> {
        let s = self.field(line, row, c)?;
        let v: f64 = s.parse().map_err(|_| input_err(&self.path, line, self.header[c].clone(), format!("`{s}` is not a number")))?;
        if !v.is_finite() {
            return Err(input_err(&self.path, line, self.header[c].clone(), format!("`{s}` is not a finite number")));
        }
        Ok(v)
    }

    fn check_row_length(&self, line: usize, row: &[String]) -> Result<()> {
        if row.len() > self.header.len() {
            return Err(input_err(
                &self.path,
                line,
                format!("column {}", self.header.len() + 1),
                format!("the row has {} fields, the header has {}", row.len(), self.header.len()),
            ));
        }
        Ok(())
    }

    /// Joint vector (SI) of a row.
    fn joints(&self, model: &KinematicModel, cols: &[(usize, Col)], line: usize, row: &[String], units: &[f64]) -> Result<Vec<f64>> {
        let mut q = vec![0.0; model.n_joints()];
        for &(c, col) in cols {
            if let Col::Joint(j) = col {
                q[j] = self.number(line, row, c)? * units[j];
            }
        }
        Ok(q)
    }

    fn joint_units(&self, model: &KinematicModel) -> Result<Vec<f64>> {
        let mut units = Vec::with_capacity(model.n_joints());
        for j in model.joints() {
            units.push(match j.kind {
                JointType::Prismatic => self.length_unit("the model has prismatic joints")?,
                _ => self.angle_unit()?,
            });
        }
        Ok(units)
    }
}

// ---------------------------------------------------------------------------------------------
// Logs.

/// One touch of a touch log: plane index (into the planes file), joints (SI), source line.
#[derive(Clone, Debug, PartialEq)]
pub struct TouchRecord {
    /// Index of the plane in the planes file.
    pub plane: usize,
    /// Joint reading in SI units, in the model's joint order.
    pub q: Vec<f64>,
    /// 1-based line in the log.
    pub line: usize,
    /// The log's `pose` field, if it has that column: touches with the same value share a pose.
    pub pose: Option<String>,
}

/// A parsed touch log.
#[derive(Clone, Debug, PartialEq)]
pub struct TouchLog {
    /// The file (or the name given to the text).
    pub path: PathBuf,
    /// The touches, in file order.
    pub touches: Vec<TouchRecord>,
    /// Remarks for the user (ignored columns, …).
    pub notes: Vec<String>,
    /// The units its `# units:` line declared (joint conventions convert relative to them).
    pub units: LogUnits,
}

/// One reading of a point log: joints (SI), measured point (m), source line.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRecord {
    /// Joint reading in SI units, in the model's joint order.
    pub q: Vec<f64>,
    /// Measured tool point (m).
    pub point: Vector3<f64>,
    /// 1-based line in the log.
    pub line: usize,
}

/// A parsed point log.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLog {
    /// The file (or the name given to the text).
    pub path: PathBuf,
    /// The readings, in file order.
    pub points: Vec<PointRecord>,
    /// Remarks for the user (ignored columns, …).
    pub notes: Vec<String>,
    /// The units its `# units:` line declared (joint conventions convert relative to them).
    pub units: LogUnits,
}

/// Reads a touch log (see the [module docs](self)) against a model and a planes file.
pub fn read_touch_log(path: &Path, model: &KinematicModel, planes: Option<&PlanesFile>) -> Result<TouchLog> {
    let text = read_text(path)?;
    touch_log_from_str(&text, path, model, planes)
}

/// [`read_touch_log`] from text; `source` names the text in errors.
pub fn touch_log_from_str(text: &str, source: impl AsRef<Path>, model: &KinematicModel, planes: Option<&PlanesFile>) -> Result<TouchLog> {
    let csv = parse_csv(text, source.as_ref())?;
    let mut notes = vec![];
    let cols = csv.layout(model, &[("plane", Col::Plane, "the name of the touched plane")], &mut notes)?;
    let units = csv.joint_units(model)?;
    let plane_col = cols.iter().find(|(_, c)| matches!(c, Col::Plane)).map(|(c, _)| *c).expect("required above");
    let planes = match planes {
        Some(p) => p,
        None if csv.rows.is_empty() => &PlanesFile::default(),
        None => {
            return Err(input_err(
                &csv.path,
                csv.rows[0].0,
                "plane",
                "a touch log needs a planes file that defines its planes (e.g. `--planes planes.toml`)",
            ));
        }
    };
    let mut touches = Vec::with_capacity(csv.rows.len());
    for (line, row) in &csv.rows {
        csv.check_row_length(*line, row)?;
        let id = csv.field(*line, row, plane_col)?;
        let plane = planes.index(id).ok_or_else(|| {
            let known: Vec<&str> = planes.planes.iter().map(|p| p.name.as_str()).collect();
            input_err(
                &csv.path,
                *line,
                "plane",
                format!(
                    "unknown plane `{id}`; {} defines: {}",
                    planes.path.display(),
                    if known.is_empty() { "no planes".to_string() } else { known.join(", ") }
                ),
            )
        })?;
        let q = csv.joints(model, &cols, *line, row, &units)?;
        let pose = cols.iter().find(|(_, c)| matches!(c, Col::Pose)).map(|&(c, _)| csv.field(*line, row, c).map(str::to_string)).transpose()?;
        touches.push(TouchRecord { plane, q, line: *line, pose });
    }
    if touches.is_empty() {
        notes.push(format!("{}: the log has a header but no touches", csv.path.display()));
    }
    Ok(TouchLog { path: csv.path, touches, notes, units: csv.units })
}

/// Reads a point log (joint columns plus `x`, `y`, `z`; see the [module docs](self)).
pub fn read_point_log(path: &Path, model: &KinematicModel) -> Result<PointLog> {
    let text = read_text(path)?;
    point_log_from_str(&text, path, model)
}

/// [`read_point_log`] from text; `source` names the text in errors.
pub fn point_log_from_str(text: &str, source: impl AsRef<Path>, model: &KinematicModel) -> Result<PointLog> {
    let csv = parse_csv(text, source.as_ref())?;
    let mut notes = vec![];
    let coords = [
        ("x", Col::Coord(0), "x of the measured point"),
        ("y", Col::Coord(1), "y of the measured point"),
        ("z", Col::Coord(2), "z of the measured point"),
    ];
    let cols = csv.layout(model, &coords, &mut notes)?;
    let units = csv.joint_units(model)?;
    let length = csv.length_unit("a point log has x, y, z columns")?;
    let mut points = Vec::with_capacity(csv.rows.len());
    for (line, row) in &csv.rows {
        csv.check_row_length(*line, row)?;
        let mut p = Vector3::zeros();
        for &(c, col) in &cols {
            if let Col::Coord(a) = col {
                p[a] = csv.number(*line, row, c)? * length;
            }
        }
        let q = csv.joints(model, &cols, *line, row, &units)?;
        points.push(PointRecord { q, point: p, line: *line });
    }
    if points.is_empty() {
        notes.push(format!("{}: the log has a header but no readings", csv.path.display()));
    }
    Ok(PointLog { path: csv.path, points, notes, units: csv.units })
}

/// One target of a target log: the tool point and, optionally, the tool axis direction.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetRecord {
    /// The target (SI).
    pub target: crate::ik::IkTarget,
    /// Line of the row.
    pub line: usize,
}

/// Reads a target log: columns `x, y, z` (declared length unit) and optionally `ax, ay, az`
/// (the tool axis direction; any non-zero length). Errors name file, line and column.
pub fn read_target_log(path: &Path) -> Result<Vec<TargetRecord>> {
    let text = read_text(path)?;
    target_log_from_str(&text, path)
}

/// [`read_target_log`] from text; `source` names the text in errors.
pub fn target_log_from_str(text: &str, source: impl AsRef<Path>) -> Result<Vec<TargetRecord>> {
    let csv = parse_csv(text, source.as_ref())?;
    let xyz = [csv.require("x", "target x")?, csv.require("y", "target y")?, csv.require("z", "target z")?];
    let axis_cols: Vec<Option<usize>> = ["ax", "ay", "az"].iter().map(|n| csv.column(n)).collect();
    let axis_cols = match axis_cols.as_slice() {
        [Some(a), Some(b), Some(c)] => Some([*a, *b, *c]),
        [None, None, None] => None,
        _ => return Err(input_err(&csv.path, csv.header_line, "ax", "give all three of ax, ay, az (the tool axis) or none")),
    };
    let length = csv.length_unit("a target log has x, y, z columns")?;
    let mut out = Vec::with_capacity(csv.rows.len());
    for (line, row) in &csv.rows {
        csv.check_row_length(*line, row)?;
        let mut p = Vector3::zeros();
        for (a, &c) in xyz.iter().enumerate() {
            p[a] = csv.number(*line, row, c)? * length;
        }
        let axis = match axis_cols {
            Some(cols) => {
                let mut v = Vector3::zeros();
                for (a, &c) in cols.iter().enumerate() {
                    v[a] = csv.number(*line, row, c)?;
                }
                if v.norm() < 1e-12 {
                    return Err(input_err(&csv.path, *line, "ax", "the tool axis (ax, ay, az) has zero length"));
                }
                Some(v.normalize())
            }
            None => None,
        };
        out.push(TargetRecord { target: crate::ik::IkTarget { point: p, axis }, line: *line });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Planes file.

/// One plane of a planes file.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneSpec {
    /// Name used by the `plane` column of touch logs.
    pub name: String,
    /// The plane (SI); for an estimated plane the initial guess, `None` to guess from the touches.
    pub plane: Option<Plane>,
    /// Whether the plane is estimated together with the robot.
    pub estimated: bool,
    /// 1-based line of its `[[plane]]` table.
    pub line: usize,
}

/// A parsed planes file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanesFile {
    /// The file (or the name given to the text).
    pub path: PathBuf,
    /// The planes, in file order.
    pub planes: Vec<PlaneSpec>,
}

impl PlanesFile {
    /// Index of the plane called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.planes.iter().position(|p| p.name == name)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanes {
    units: RawUnits,
    #[serde(rename = "plane", default)]
    planes: Vec<toml::Spanned<RawPlane>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawUnits {
    length: LengthUnit,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlane {
    name: String,
    #[serde(default)]
    estimated: bool,
    normal: Option<[f64; 3]>,
    offset: Option<f64>,
    point: Option<[f64; 3]>,
    points: Option<[[f64; 3]; 3]>,
}

/// Loads a planes file (TOML; see the [module docs](self)).
pub fn load_planes_file(path: &Path) -> Result<PlanesFile> {
    let text = read_text(path)?;
    planes_from_toml_str(&text, path)
}

/// [`load_planes_file`] from text; `source` names the text in errors.
pub fn planes_from_toml_str(text: &str, source: impl AsRef<Path>) -> Result<PlanesFile> {
    let path = source.as_ref();
    let raw: RawPlanes = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |s| line_of_offset(text, s.start));
        let msg = e.message().trim().to_string();
        let field = if msg.contains("missing field `units`") || msg.contains("unit") && msg.contains("variant") {
            "units".to_string()
        } else {
            key_at_line(text, line).unwrap_or_else(|| "toml".into())
        };
        input_err(path, line, field, msg)
    })?;
    let length = raw.units.length.to_si();
    let mut planes: Vec<PlaneSpec> = Vec::with_capacity(raw.planes.len());
    for sp in &raw.planes {
        let line = line_of_offset(text, sp.span().start);
        let p = sp.get_ref();
        let name = p.name.trim().to_string();
        let field = |key: &str| format!("plane[{name}].{key}");
        if name.is_empty() || name.contains([',', '"']) {
            return Err(input_err(path, line, "plane.name", format!("plane name `{}` must be non-empty without commas or quotes", p.name)));
        }
        if let Some(prev) = planes.iter().find(|q| q.name == name) {
            return Err(input_err(path, line, field("name"), format!("two planes are named `{name}` (the first on line {})", prev.line)));
        }
        let finite = |key: &str, v: &[f64]| -> Result<()> {
            if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(input_err(path, line, field(key), "values must be finite")) }
        };
        let plane_err = |key: &str, e: Error| match e {
            Error::Plane { reason, .. } => input_err(path, line, field(key), reason),
            other => input_err(path, line, field(key), other.to_string()),
        };
        let geometry = match (p.normal, p.offset, p.point, p.points) {
            (None, None, None, None) => None,
            (Some(n), Some(d), None, None) => {
                finite("normal", &n)?;
                finite("offset", &[d])?;
                Some(Plane::new(Vector3::from(n), d * length).map_err(|e| plane_err("normal", e))?)
            }
            (Some(n), None, Some(x), None) => {
                finite("normal", &n)?;
                finite("point", &x)?;
                let n = Vector3::from(n);
                let x = Vector3::from(x) * length;
                let unit = Plane::new(n, 0.0).map_err(|e| plane_err("normal", e))?;
                Some(Plane::new(unit.normal(), -unit.normal().dot(&x)).map_err(|e| plane_err("point", e))?)
            }
            (None, None, None, Some(pts)) => {
                for x in &pts {
                    finite("points", x)?;
                }
                let [a, b, c] = pts.map(|x| Vector3::from(x) * length);
                Some(Plane::from_points(&a, &b, &c).map_err(|e| plane_err("points", e))?)
            }
            (None, Some(_), _, _) | (None, _, Some(_), _) => {
                return Err(input_err(path, line, field("normal"), "`offset` or `point` needs `normal`"));
            }
            (Some(_), None, None, None) => {
                return Err(input_err(path, line, field("offset"), "`normal` needs `offset` or `point`"));
            }
            _ => {
                return Err(input_err(
                    path,
                    line,
                    field("points"),
                    "give exactly one of `normal` + `offset`, `normal` + `point`, or `points`",
                ));
            }
        };
        if geometry.is_none() && !p.estimated {
            return Err(input_err(
                path,
                line,
                field("normal"),
                "a known plane needs its geometry: `normal` + `offset`, `normal` + `point`, or `points` (or set `estimated = true`)",
            ));
        }
        planes.push(PlaneSpec { name, plane: geometry, estimated: p.estimated, line });
    }
    if planes.is_empty() {
        return Err(input_err(path, 0, "plane", "the planes file defines no `[[plane]]`"));
    }
    Ok(PlanesFile { path: path.to_path_buf(), planes })
}

/// The key assigned on 1-based `line` of a TOML text, if any (for parse-error messages).
pub(crate) fn key_at_line(text: &str, line: usize) -> Option<String> {
    let l = text.lines().nth(line.checked_sub(1)?)?;
    let (k, _) = l.split_once('=')?;
    let k = k.trim();
    (!k.is_empty() && !k.starts_with('[')).then(|| k.to_string())
}

/// A planes file (in m) holding `planes` as known planes, e.g. the estimated planes after a fit.
pub fn planes_to_toml_string(planes: &[PlaneEntry], comment: &str) -> String {
    let mut s = String::new();
    for l in comment.lines() {
        let _ = writeln!(s, "# {l}");
    }
    let _ = writeln!(s, "units = {{ length = \"m\" }}");
    for p in planes {
        let n = p.plane.normal();
        let _ = writeln!(s, "\n[[plane]]");
        let _ = writeln!(s, "name = {}", serde_json::to_string(&p.name).expect("strings serialize"));
        if p.estimated {
            let _ = writeln!(s, "# estimated in the fit");
        }
        let _ = writeln!(s, "normal = [{:?}, {:?}, {:?}]", n.x, n.y, n.z);
        let _ = writeln!(s, "offset = {:?}", p.plane.offset());
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Assembling a data set.

/// Where a touch or point of a [`LoadedData`] came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowOrigin {
    /// Index into [`LoadedData::files`].
    pub file: usize,
    /// 1-based line.
    pub line: usize,
    /// The touch log's `pose` field (None for points and for logs without the column).
    pub pose: Option<String>,
}

/// A data set assembled from logs, with the notes for the user and each row's origin.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedData {
    /// The measurements, SI.
    pub data: DataSet,
    /// Remarks (ignored columns, guessed planes, untouched planes, …).
    pub notes: Vec<String>,
    /// The log files, in the order given.
    pub files: Vec<PathBuf>,
    /// Origin of each touch (data-set order).
    pub touch_origins: Vec<RowOrigin>,
    /// Origin of each point measurement (data-set order).
    pub point_origins: Vec<RowOrigin>,
}

impl LoadedData {
    /// `file:line` of touch `i`.
    pub fn touch_source(&self, i: usize) -> String {
        let o = &self.touch_origins[i];
        format!("{}:{}", self.files[o.file].display(), o.line)
    }

    /// `file:line` of point measurement `i`.
    pub fn point_source(&self, i: usize) -> String {
        let o = &self.point_origins[i];
        format!("{}:{}", self.files[o.file].display(), o.line)
    }
}

/// Builds a [`DataSet`] for `model` from a planes file and parsed logs. Estimated planes without
/// geometry get the least-squares plane through their touches (computed with `model`).
pub fn assemble(model: &KinematicModel, planes: Option<&PlanesFile>, touches: &[TouchLog], points: &[PointLog]) -> Result<LoadedData> {
    let empty = PlanesFile::default();
    let planes = planes.unwrap_or(&empty);
    let mut notes: Vec<String> = touches.iter().flat_map(|t| t.notes.clone()).chain(points.iter().flat_map(|p| p.notes.clone())).collect();
    let mut counts = vec![0usize; planes.planes.len()];
    for t in touches.iter().flat_map(|l| &l.touches) {
        counts[t.plane] += 1;
    }
    let mut entries = Vec::with_capacity(planes.planes.len());
    for (s, spec) in planes.planes.iter().enumerate() {
        let plane = match spec.plane {
            Some(p) => p,
            None => {
                let mut tips = vec![];
                for t in touches.iter().flat_map(|l| &l.touches).filter(|t| t.plane == s) {
                    tips.push(model.tool_point(&t.q)?);
                }
                let (p, rms) = Plane::fit(&tips).map_err(|e| {
                    let reason = match e {
                        Error::Plane { reason, .. } => reason,
                        other => other.to_string(),
                    };
                    input_err(
                        &planes.path,
                        spec.line,
                        format!("plane[{}]", spec.name),
                        format!("no initial guess given and none can be fitted through its {} touch(es): {reason}; give `normal` + `offset`", tips.len()),
                    )
                })?;
                notes.push(format!(
                    "plane `{}`: initial guess fitted through its {} touches with the model as loaded (RMS distance {:.3} mm)",
                    spec.name,
                    tips.len(),
                    rms * 1e3
                ));
                p
            }
        };
        if counts[s] == 0 && !touches.is_empty() {
            notes.push(format!("plane `{}` has no touches in the logs", spec.name));
        }
        entries.push(PlaneEntry { name: spec.name.clone(), plane, estimated: spec.estimated });
    }
    let mut data = DataSet::new(model.n_joints(), entries);
    let mut files = vec![];
    let mut touch_origins = vec![];
    let mut point_origins = vec![];
    for log in touches {
        files.push(log.path.clone());
        for t in &log.touches {
            data.add_touch(t.plane, &t.q).map_err(|e| input_err(&log.path, t.line, "row", e.to_string()))?;
            touch_origins.push(RowOrigin { file: files.len() - 1, line: t.line, pose: t.pose.clone() });
        }
    }
    for log in points {
        files.push(log.path.clone());
        for p in &log.points {
            data.add_point(&p.q, p.point).map_err(|e| input_err(&log.path, p.line, "row", e.to_string()))?;
            point_origins.push(RowOrigin { file: files.len() - 1, line: p.line, pose: None });
        }
    }
    Ok(LoadedData { data, notes, files, touch_origins, point_origins })
}

/// Reads the planes file and the logs and assembles the data set: the one call a front end needs.
pub fn load_data(model: &KinematicModel, planes: Option<&Path>, touch_logs: &[PathBuf], point_logs: &[PathBuf]) -> Result<LoadedData> {
    load_data_with_conventions(model, planes, touch_logs, point_logs, None)
}

/// [`load_data`] with the user's joint conventions applied to every reading before the data
/// set is assembled (the one place they apply; see [`super::conventions`]).
pub fn load_data_with_conventions(
    model: &KinematicModel,
    planes: Option<&Path>,
    touch_logs: &[PathBuf],
    point_logs: &[PathBuf],
    conventions: Option<&super::conventions::Conventions>,
) -> Result<LoadedData> {
    let planes = planes.map(load_planes_file).transpose()?;
    let mut touches = touch_logs.iter().map(|p| read_touch_log(p, model, planes.as_ref())).collect::<Result<Vec<_>>>()?;
    let mut points = point_logs.iter().map(|p| read_point_log(p, model)).collect::<Result<Vec<_>>>()?;
    if let Some(c) = conventions {
        c.apply_to_logs(model, &mut touches, &mut points);
    }
    assemble(model, planes.as_ref(), &touches, &points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::scara_rrp;

    fn planes() -> PlanesFile {
        planes_from_toml_str(
            "units = { length = \"mm\" }\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\noffset = -500\n\n[[plane]]\nname = \"b\"\nestimated = true\n",
            "p.toml",
        )
        .unwrap()
    }

    fn input(e: Error) -> (usize, String, String) {
        match e {
            Error::Input { line, field, message, .. } => (line, field, message),
            other => panic!("expected Input, got {other:?}"),
        }
    }

    #[test]
    fn fields_split_with_quotes() {
        assert_eq!(split_fields("a, b ,c").unwrap(), vec!["a", "b", "c"]);
        assert_eq!(split_fields("\"x,y\",2").unwrap(), vec!["x,y", "2"]);
        assert_eq!(split_fields("\"a\"\"b\"").unwrap(), vec!["a\"b"]);
        assert_eq!(split_fields("a,").unwrap(), vec!["a", ""]);
        assert!(split_fields("\"open").is_err());
    }

    #[test]
    fn touch_log_reads_units_and_notes() {
        let m = scara_rrp().unwrap();
        let text = "# recorded 2024\n# units: angle=deg, length=mm\n\nplane,link3,link1,link2,extra\na,100,90,0,7\n# a comment\nb,50,0,-90,8\n";
        let log = touch_log_from_str(text, "t.csv", &m, Some(&planes())).unwrap();
        assert_eq!(log.touches.len(), 2);
        assert_eq!(log.touches[0].line, 5);
        assert_eq!(log.touches[1].line, 7);
        assert!((log.touches[0].q[0] - PI / 2.0).abs() < 1e-15);
        assert!((log.touches[0].q[2] - 0.1).abs() < 1e-15);
        assert_eq!(log.touches[1].plane, 1);
        assert!(log.notes[0].contains("extra"));
    }

    #[test]
    fn touch_log_errors_name_line_and_column() {
        let m = scara_rrp().unwrap();
        let p = planes();
        let cases = [
            ("plane,link1,link2,link3\na,1,2,3\n", 1, "units"),
            ("# units: angle=deg\nplane,link1,link2,link3\na,1,2,3\n", 1, "units"),
            ("# units: angle=grad, length=m\n", 1, "units"),
            ("# units: angle=deg, length=m\nplane,link1,link2\na,1,2\n", 2, "link3"),
            ("# units: angle=deg, length=m\nlink1,link2,link3\n1,2,3\n", 2, "plane"),
            ("# units: angle=deg, length=m\nplane,link1,link2,link3\na,1,2,3\nc,1,2,3\n", 4, "plane"),
            ("# units: angle=deg, length=m\nplane,link1,link2,link3\na,1,x,3\n", 3, "link2"),
            ("# units: angle=deg, length=m\nplane,link1,link2,link3\na,1,NaN,3\n", 3, "link2"),
            ("# units: angle=deg, length=m\nplane,link1,link2,link3\na,1,2\n", 3, "link3"),
            ("# units: angle=deg, length=m\nplane,link1,link2,link3\na,1,2,3,4\n", 3, "column 5"),
            ("# units: angle=deg, length=m\nplane,link1,link1,link3\n", 2, "link1"),
        ];
        for (text, line, field) in cases {
            let (l, f, msg) = input(touch_log_from_str(text, "t.csv", &m, Some(&p)).unwrap_err());
            assert_eq!((l, f.as_str()), (line, field), "{text:?}: {msg}");
        }
    }

    #[test]
    fn point_log_reads_xyz() {
        let m = scara_rrp().unwrap();
        let log = point_log_from_str("# units: angle=rad length=mm\nlink1,link2,link3,x,y,z\n0,0,0.1,650,0,300\n", "p.csv", &m).unwrap();
        assert_eq!(log.points[0].point, Vector3::new(0.65, 0.0, 0.3));
        let (l, f, _) = input(point_log_from_str("# units: angle=rad\nlink1,link2,link3,x,y,z\n", "p.csv", &m).unwrap_err());
        assert_eq!((l, f.as_str()), (1, "units"));
        let (l, f, _) = input(point_log_from_str("# units: angle=rad length=m\nlink1,link2,link3,x,y\n", "p.csv", &m).unwrap_err());
        assert_eq!((l, f.as_str()), (2, "z"));
    }

    #[test]
    fn planes_file_forms_and_errors() {
        let text = "units = { length = \"mm\" }\n[[plane]]\nname = \"a\"\nnormal = [2, 0, 0]\noffset = -600\n[[plane]]\nname = \"b\"\nnormal = [0, 1, 0]\npoint = [0, -400, 0]\n[[plane]]\nname = \"c\"\npoints = [[0, 0, -4], [100, 0, -4], [0, 100, -4]]\n";
        let f = planes_from_toml_str(text, "p.toml").unwrap();
        assert!((f.planes[0].plane.unwrap().offset() + 0.3).abs() < 1e-15);
        assert!((f.planes[1].plane.unwrap().signed_distance(&Vector3::new(5.0, -0.4, 1.0))).abs() < 1e-15);
        assert!((f.planes[2].plane.unwrap().signed_distance(&Vector3::new(5.0, 1.0, -0.004))).abs() < 1e-15);
        assert_eq!(f.planes[2].line, 10);
        let bad = [
            ("[[plane]]\nname = \"a\"\nestimated = true\n", "units"),
            ("units = { length = \"km\" }\n[[plane]]\nname = \"a\"\nestimated = true\n", "units"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\n", "plane[a].normal"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nnormal = [0, 0, 0]\noffset = 1\n", "plane[a].normal"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\npoints = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]\n", "plane[a].points"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nestimated = true\n[[plane]]\nname = \"a\"\nestimated = true\n", "plane[a].name"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\n", "plane[a].offset"),
            ("units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\nofset = 2\n", "ofset"),
        ];
        for (text, field) in bad {
            let (_, f, msg) = input(planes_from_toml_str(text, "p.toml").unwrap_err());
            assert_eq!(f, field, "{text:?}: {msg}");
        }
    }

    #[test]
    fn assemble_guesses_estimated_planes() {
        let m = scara_rrp().unwrap();
        let p = planes();
        let mut text = String::from("# units: angle=deg, length=mm\nplane,link1,link2,link3\n");
        for (a, b) in [(0.0, 10.0), (20.0, -30.0), (-40.0, 60.0), (10.0, 45.0)] {
            text += &format!("b,{a},{b},100\n");
        }
        let log = touch_log_from_str(&text, "t.csv", &m, Some(&p)).unwrap();
        let d = assemble(&m, Some(&p), &[log], &[]).unwrap();
        assert_eq!(d.data.n_touches(), 4);
        let plane = d.data.planes()[1].plane;
        assert!(plane.normal().z.abs() > 1.0 - 1e-9);
        assert!(d.notes.iter().any(|n| n.contains("plane `a` has no touches")));
        assert_eq!(d.touch_source(3), "t.csv:6");
    }
}
