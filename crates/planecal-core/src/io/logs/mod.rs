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
//!   ([`Model::joints`]`()[i].name`), in any order. An optional column `pose` (any
//!   text) says which touches were recorded at one pose of the robot: held-out validation keeps
//!   them together. The columns of a touch program (`target`, `approach_x`, `approach_y`,
//!   `approach_z`: [`super::touch_program`]) are known and skipped, so a program reads as a log.
//!   Other columns are ignored, with a note returned to the caller.
//! - Fields are separated by commas; a field may be double-quoted (`""` is a quote inside), but
//!   a row is one line: a quoted line break is an error, so every error names its line.
//! - Readings no joint can take are errors: non-finite values, angles beyond
//!   [`MAX_READING_ANGLE`], lengths beyond [`MAX_READING_LENGTH`].
//! - The file is read streaming (the `csv` crate, [`csv_records`]); [`load_data`] puts
//!   each row straight into the data set.
//!
//! # Point log (CSV)
//!
//! The same, with the columns `x`, `y`, `z` (the measured tool point, e.g. a laser-tracker
//! reading, in the declared length unit) instead of `plane`.

mod csv_records;
mod data_set;

use std::f64::consts::PI;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub(crate) use csv_records::Records;
pub use data_set::{LoadedData, RowOrigin, assemble, load_data, load_data_with_conventions};

use crate::error::{Error, Result};
use crate::io::conventions::Conventions;
use crate::io::planes::PlanesFile;
use crate::io::{echo, input_err};
use crate::model::{JointType, Model};

// ---------------------------------------------------------------------------------------------
// Units.

/// Unit of the angle columns of a log or of the angles of a model file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AngleUnit {
    /// Radians.
    #[serde(rename = "rad")]
    Rad,
    /// Degrees.
    #[serde(rename = "deg")]
    Deg,
}

/// Unit of the length columns of a log, of a planes file or of the lengths of a model file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
// Reading rows.

/// Largest joint angle a reading may hold (rad): no joint turns 160 revolutions, so a value beyond
/// this is a wrong unit (e.g. encoder counts) or a corrupt field, never a reading.
pub const MAX_READING_ANGLE: f64 = 1e3;
/// Largest length a reading may hold (m), joints and measured points alike, and the largest
/// distance of a plane from the origin: no cell is a kilometre across, so a value beyond this is a
/// wrong unit or a corrupt field.
pub const MAX_READING_LENGTH: f64 = 1e3;

/// Shortest tool axis `(ax, ay, az)` of a point-log row that is normalised rather than refused:
/// the columns give a direction in any scale, so only a (numerically) zero vector has none.
const MIN_TOOL_AXIS_LENGTH: f64 = 1e-12;

/// Parses the `# units:` declaration (after `units:`) found on `line_no`. A key given twice is an
/// error: "the last one wins" would silently read degrees as radians.
pub(crate) fn parse_units(path: &Path, line_no: usize, spec: &str) -> Result<LogUnits> {
    let mut u = LogUnits { line: line_no, ..Default::default() };
    let tokens: Vec<&str> = spec.split([',', ' ', '\t', ';']).filter(|t| !t.is_empty()).collect();
    if tokens.is_empty() {
        return Err(input_err(path, line_no, "units", format!("the units line declares nothing; {UNITS_HELP}")));
    }
    for t in tokens {
        let (k, v) = t.split_once('=').ok_or_else(|| {
            input_err(path, line_no, "units", format!("`{}` is not `key=value`; {UNITS_HELP}", echo(t)))
        })?;
        let key = k.trim().to_ascii_lowercase();
        let value = v.trim().to_ascii_lowercase();
        let twice = || {
            input_err(path, line_no, "units", format!("`{key}` is given twice on the units line; give each unit once"))
        };
        match key.as_str() {
            "angle" if u.angle.is_some() => return Err(twice()),
            "length" if u.length.is_some() => return Err(twice()),
            _ => {}
        }
        match (key.as_str(), value.as_str()) {
            ("angle", "rad") => u.angle = Some(AngleUnit::Rad),
            ("angle", "deg") => u.angle = Some(AngleUnit::Deg),
            ("length", "m") => u.length = Some(LengthUnit::M),
            ("length", "mm") => u.length = Some(LengthUnit::Mm),
            ("angle", other) => {
                return Err(input_err(
                    path,
                    line_no,
                    "units",
                    format!("unknown angle unit `{}` (rad or deg)", echo(other)),
                ));
            }
            ("length", other) => {
                return Err(input_err(
                    path,
                    line_no,
                    "units",
                    format!("unknown length unit `{}` (m or mm)", echo(other)),
                ));
            }
            (other, _) => {
                return Err(input_err(
                    path,
                    line_no,
                    "units",
                    format!("unknown key `{}` (angle or length)", echo(other)),
                ));
            }
        }
    }
    Ok(u)
}

/// What a column holds.
#[derive(Clone, Copy)]
enum Col {
    Joint(usize),
    Plane,
    Coord(usize),
    Pose,
    /// A known column this reader does not use (a touch program's): skipped without a note.
    Skipped,
}

/// The optional touch-log column naming the pose a touch was recorded at.
const POSE_COLUMN: &str = "pose";

/// How a number of a column becomes SI: the unit factor and the largest possible magnitude.
#[derive(Clone, Copy)]
struct Scale {
    factor: f64,
    max_si: f64,
    unit: &'static str,
}

impl Scale {
    fn angle(factor: f64) -> Self {
        Scale { factor, max_si: MAX_READING_ANGLE, unit: "rad" }
    }

    fn length(factor: f64) -> Self {
        Scale { factor, max_si: MAX_READING_LENGTH, unit: "m" }
    }
}

/// A log's header and units, which say how to read its rows.
struct Table {
    path: PathBuf,
    header: Vec<String>,
    header_line: usize,
    units: LogUnits,
}

impl Table {
    fn of<R: BufRead>(records: &Records<R>, path: &Path) -> Self {
        Table {
            path: path.to_path_buf(),
            header: records.header.clone(),
            header_line: records.header_line,
            units: records.units,
        }
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The header for a message, each name cut to a readable length.
    fn header_list(&self) -> String {
        self.header.iter().map(|h| echo(h)).collect::<Vec<_>>().join(", ")
    }

    fn require(&self, name: &str, what: &str) -> Result<usize> {
        self.column(name).ok_or_else(|| {
            input_err(
                &self.path,
                self.header_line,
                name,
                format!("missing column `{name}` ({what}); the header has: {}", self.header_list()),
            )
        })
    }

    /// Maps the model's joints (and `plane` / `x,y,z`, and the `optional` columns present whose
    /// name no joint has) to columns; notes ignored columns.
    fn layout(
        &self,
        model: &Model,
        extra: &[(&str, Col, &str)],
        optional: &[(&str, Col)],
        notes: &mut Vec<String>,
    ) -> Result<Vec<(usize, Col)>> {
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
                    if missing.len() > 1 {
                        format!(" (and {} more: {})", missing.len() - 1, missing[1..].join(", "))
                    } else {
                        String::new()
                    },
                    model.name(),
                    names.len(),
                    names.join(", "),
                    self.header_list()
                ),
            ));
        }
        for (j, joint) in model.joints().iter().enumerate() {
            cols.push((self.column(&joint.name).expect("checked above"), Col::Joint(j)));
        }
        for (name, col) in optional {
            if let Some(c) = self.column(name).filter(|_| !model.joints().iter().any(|j| j.name == *name)) {
                cols.push((c, *col));
            }
        }
        let ignored: Vec<String> = self
            .header
            .iter()
            .enumerate()
            .filter(|(k, _)| !cols.iter().any(|(c, _)| c == k))
            .map(|(_, h)| echo(h))
            .collect();
        if !ignored.is_empty() {
            notes.push(format!("{}: ignored column(s) {}", self.path.display(), ignored.join(", ")));
        }
        Ok(cols)
    }

    fn angle_unit(&self) -> Result<f64> {
        self.units.angle.map(AngleUnit::to_si).ok_or_else(|| {
            input_err(
                &self.path,
                1,
                "units",
                format!("no angle unit declared and the model has revolute joints; {UNITS_HELP}"),
            )
        })
    }

    fn length_unit(&self, why: &str) -> Result<f64> {
        self.units
            .length
            .map(LengthUnit::to_si)
            .ok_or_else(|| input_err(&self.path, 1, "units", format!("no length unit declared ({why}); {UNITS_HELP}")))
    }

    /// The (trimmed) field of column `c` of a row, or the wrong-field-count error.
    fn field<'r>(&self, line: usize, row: &'r csv::StringRecord, c: usize) -> Result<&'r str> {
        match row.get(c).map(str::trim) {
            Some(f) if !f.is_empty() => Ok(f),
            Some(_) => Err(input_err(&self.path, line, echo(&self.header[c]), "missing value (the field is empty)")),
            None => Err(input_err(
                &self.path,
                line,
                echo(&self.header[c]),
                format!("missing value: the row has {} fields, the header has {}", row.len(), self.header.len()),
            )),
        }
    }

    /// The number of column `c` in SI; refuses values no reading can take.
    fn number(&self, line: usize, row: &csv::StringRecord, c: usize, scale: Scale) -> Result<f64> {
        let s = self.field(line, row, c)?;
        let bad = |m: String| input_err(&self.path, line, echo(&self.header[c]), m);
        let v: f64 = s.parse().map_err(|_| bad(format!("`{}` is not a number", echo(s))))?;
        if !v.is_finite() {
            return Err(bad(format!("`{}` is not a finite number", echo(s))));
        }
        let si = v * scale.factor;
        if !(si.abs() <= scale.max_si) {
            return Err(bad(format!(
                "`{}` is {si:.3e} {} in SI, beyond any reading (|value| ≤ {:e} {}): check the `# units:` line and the column",
                echo(s),
                scale.unit,
                scale.max_si,
                scale.unit
            )));
        }
        Ok(si)
    }

    fn check_row_length(&self, line: usize, row: &csv::StringRecord) -> Result<()> {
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

    /// Joint vector (SI) of a row, into `q` (the model's joint order).
    fn joints(
        &self,
        cols: &[(usize, Col)],
        line: usize,
        row: &csv::StringRecord,
        scales: &[Scale],
        q: &mut [f64],
    ) -> Result<()> {
        for &(c, col) in cols {
            if let Col::Joint(j) = col {
                q[j] = self.number(line, row, c, scales[j])?;
            }
        }
        Ok(())
    }

    fn joint_scales(&self, model: &Model) -> Result<Vec<Scale>> {
        let mut scales = Vec::with_capacity(model.n_joints());
        for j in model.joints() {
            scales.push(match j.kind {
                JointType::Prismatic => Scale::length(self.length_unit("the model has prismatic joints")?),
                _ => Scale::angle(self.angle_unit()?),
            });
        }
        Ok(scales)
    }
}

/// A log file opened for streaming.
pub(super) fn open_log(path: &Path) -> Result<BufReader<File>> {
    /// Read buffer: large enough that reading costs little against parsing.
    const BUFFER: usize = 1 << 16;
    let file = File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    Ok(BufReader::with_capacity(BUFFER, file))
}

/// Streams the touches of a touch log to `sink(plane, q, line, pose)` (`q` in SI, the model's
/// joint order, with the `conventions` applied) and returns the notes for the user and the
/// units the log declared.
pub(super) fn stream_touches<R: BufRead>(
    source: R,
    path: &Path,
    model: &Model,
    planes: Option<&PlanesFile>,
    conventions: Option<&Conventions>,
    mut sink: impl FnMut(usize, &[f64], usize, Option<&str>) -> Result<()>,
) -> Result<(Vec<String>, LogUnits)> {
    let mut records = Records::new(source, path)?;
    let table = Table::of(&records, path);
    let mut notes = vec![];
    let mut optional = vec![(POSE_COLUMN, Col::Pose)];
    optional.extend(super::touch_program::PROGRAM_COLUMNS.iter().map(|&name| (name, Col::Skipped)));
    let cols = table.layout(model, &[("plane", Col::Plane, "the name of the touched plane")], &optional, &mut notes)?;
    let scales = table.joint_scales(model)?;
    let declared: Vec<f64> = scales.iter().map(|s| s.factor).collect();
    let plane_col = cols.iter().find(|(_, c)| matches!(c, Col::Plane)).map(|(c, _)| *c).expect("required above");
    let pose_col = cols.iter().find(|(_, c)| matches!(c, Col::Pose)).map(|(c, _)| *c);
    let mut q = vec![0.0; model.n_joints()];
    let mut rows = 0usize;
    while let Some((line, row)) = records.next_row()? {
        let planes = planes.ok_or_else(|| {
            input_err(
                path,
                line,
                "plane",
                "a touch log needs a planes file that defines its planes (e.g. `--planes planes.toml`)",
            )
        })?;
        table.check_row_length(line, row)?;
        let id = table.field(line, row, plane_col)?;
        let plane = planes.index(id).ok_or_else(|| {
            let known: Vec<&str> = planes.planes.iter().map(|p| p.name.as_str()).collect();
            input_err(
                path,
                line,
                "plane",
                format!(
                    "unknown plane `{}`{}; {} defines: {}",
                    echo(id),
                    crate::io::planes::gauge::unknown_face_hint(id, &planes.gauges),
                    planes.path.display(),
                    if known.is_empty() { "no planes".to_string() } else { known.join(", ") }
                ),
            )
        })?;
        table.joints(&cols, line, row, &scales, &mut q)?;
        if let Some(c) = conventions {
            c.apply(model, &mut q, &declared);
        }
        let pose = pose_col.map(|c| table.field(line, row, c)).transpose()?;
        sink(plane, &q, line, pose)?;
        rows += 1;
    }
    if rows == 0 {
        notes.push(format!("{}: the log has a header but no touches", path.display()));
    }
    Ok((notes, table.units))
}

/// Streams the readings of a point log to `sink(q, point, line)` (SI, with the `conventions`
/// applied to the joints) and returns the notes and the declared units.
pub(super) fn stream_points<R: BufRead>(
    source: R,
    path: &Path,
    model: &Model,
    conventions: Option<&Conventions>,
    mut sink: impl FnMut(&[f64], Vector3<f64>, usize) -> Result<()>,
) -> Result<(Vec<String>, LogUnits)> {
    let mut records = Records::new(source, path)?;
    let table = Table::of(&records, path);
    let mut notes = vec![];
    let coords = [
        ("x", Col::Coord(0), "x of the measured point"),
        ("y", Col::Coord(1), "y of the measured point"),
        ("z", Col::Coord(2), "z of the measured point"),
    ];
    let cols = table.layout(model, &coords, &[], &mut notes)?;
    let scales = table.joint_scales(model)?;
    let declared: Vec<f64> = scales.iter().map(|s| s.factor).collect();
    let length = Scale::length(table.length_unit("a point log has x, y, z columns")?);
    let mut q = vec![0.0; model.n_joints()];
    let mut rows = 0usize;
    while let Some((line, row)) = records.next_row()? {
        table.check_row_length(line, row)?;
        let mut p = Vector3::zeros();
        for &(c, col) in &cols {
            if let Col::Coord(a) = col {
                p[a] = table.number(line, row, c, length)?;
            }
        }
        table.joints(&cols, line, row, &scales, &mut q)?;
        if let Some(c) = conventions {
            c.apply(model, &mut q, &declared);
        }
        sink(&q, p, line)?;
        rows += 1;
    }
    if rows == 0 {
        notes.push(format!("{}: the log has a header but no readings", path.display()));
    }
    Ok((notes, table.units))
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

fn collect_touches<R: BufRead>(source: R, path: &Path, model: &Model, planes: Option<&PlanesFile>) -> Result<TouchLog> {
    let mut touches = vec![];
    let (notes, units) = stream_touches(source, path, model, planes, None, |plane, q, line, pose| {
        touches.push(TouchRecord { plane, q: q.to_vec(), line, pose: pose.map(str::to_string) });
        Ok(())
    })?;
    Ok(TouchLog { path: path.to_path_buf(), touches, notes, units })
}

fn collect_points<R: BufRead>(source: R, path: &Path, model: &Model) -> Result<PointLog> {
    let mut points = vec![];
    let (notes, units) = stream_points(source, path, model, None, |q, point, line| {
        points.push(PointRecord { q: q.to_vec(), point, line });
        Ok(())
    })?;
    Ok(PointLog { path: path.to_path_buf(), points, notes, units })
}

/// Reads a touch log (see the [module docs](self)) against a model and a planes file.
/// [`load_data`] streams a log into the data set instead, without this list of records.
pub fn read_touch_log(path: &Path, model: &Model, planes: Option<&PlanesFile>) -> Result<TouchLog> {
    collect_touches(open_log(path)?, path, model, planes)
}

/// [`read_touch_log`] from text; `source` names the text in errors.
pub fn touch_log_from_str(
    text: &str,
    source: impl AsRef<Path>,
    model: &Model,
    planes: Option<&PlanesFile>,
) -> Result<TouchLog> {
    collect_touches(text.as_bytes(), source.as_ref(), model, planes)
}

/// Reads a point log (joint columns plus `x`, `y`, `z`; see the [module docs](self)).
pub fn read_point_log(path: &Path, model: &Model) -> Result<PointLog> {
    collect_points(open_log(path)?, path, model)
}

/// [`read_point_log`] from text; `source` names the text in errors.
pub fn point_log_from_str(text: &str, source: impl AsRef<Path>, model: &Model) -> Result<PointLog> {
    collect_points(text.as_bytes(), source.as_ref(), model)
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
    targets(open_log(path)?, path)
}

/// [`read_target_log`] from text; `source` names the text in errors.
pub fn target_log_from_str(text: &str, source: impl AsRef<Path>) -> Result<Vec<TargetRecord>> {
    targets(text.as_bytes(), source.as_ref())
}

fn targets<R: BufRead>(source: R, path: &Path) -> Result<Vec<TargetRecord>> {
    /// An axis component is a direction, not a length: any finite size, scaled away.
    const DIRECTION: Scale = Scale { factor: 1.0, max_si: f64::MAX, unit: "" };
    let mut records = Records::new(source, path)?;
    let table = Table::of(&records, path);
    let xyz = [table.require("x", "target x")?, table.require("y", "target y")?, table.require("z", "target z")?];
    let axis_cols: Vec<Option<usize>> = ["ax", "ay", "az"].iter().map(|n| table.column(n)).collect();
    let axis_cols = match axis_cols.as_slice() {
        [Some(a), Some(b), Some(c)] => Some([*a, *b, *c]),
        [None, None, None] => None,
        _ => {
            return Err(input_err(
                path,
                table.header_line,
                "ax",
                "give all three of ax, ay, az (the tool axis) or none",
            ));
        }
    };
    let length = Scale::length(table.length_unit("a target log has x, y, z columns")?);
    let mut out = vec![];
    while let Some((line, row)) = records.next_row()? {
        table.check_row_length(line, row)?;
        let mut p = Vector3::zeros();
        for (a, &c) in xyz.iter().enumerate() {
            p[a] = table.number(line, row, c, length)?;
        }
        let axis = match axis_cols {
            Some(cols) => {
                let mut v = Vector3::zeros();
                for (a, &c) in cols.iter().enumerate() {
                    v[a] = table.number(line, row, c, DIRECTION)?;
                }
                let n = v.norm();
                if !(n >= MIN_TOOL_AXIS_LENGTH && n.is_finite()) {
                    return Err(input_err(path, line, "ax", "the tool axis (ax, ay, az) has zero length or overflows"));
                }
                Some(v / n)
            }
            None => None,
        };
        out.push(TargetRecord { target: crate::ik::IkTarget { point: p, axis }, line });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::planes::planes_from_toml_str;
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
    fn quoted_fields_keep_commas_and_quotes() {
        let m = scara_rrp().unwrap();
        let mut p = planes();
        p.planes[0].name = "a,b\"c".into();
        let text = "# units: angle=rad, length=m\nplane , link1,\"link2\",link3\n\"a,b\"\"c\", 0.5 ,0.25,\"0.1\"\n";
        let log = touch_log_from_str(text, "t.csv", &m, Some(&p)).unwrap();
        assert_eq!(log.touches[0].plane, 0);
        assert_eq!(log.touches[0].q, vec![0.5, 0.25, 0.1]);
        for open in ["a,\"0.5,0.25,0.1\n", "a,0.5,0.25,\"0.1", "a,\"0.5\n,0.25,0.1\n"] {
            let text = format!("# units: angle=rad, length=m\nplane,link1,link2,link3\n{open}b,1,2,0.1\n");
            let (l, f, msg) = input(touch_log_from_str(&text, "t.csv", &m, Some(&planes())).unwrap_err());
            assert_eq!((l, f.as_str()), (3, "row"), "{open:?}: {msg}");
        }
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
        let log = point_log_from_str(
            "# units: angle=rad length=mm\nlink1,link2,link3,x,y,z\n0,0,0.1,650,0,300\n",
            "p.csv",
            &m,
        )
        .unwrap();
        assert_eq!(log.points[0].point, Vector3::new(0.65, 0.0, 0.3));
        let (l, f, _) =
            input(point_log_from_str("# units: angle=rad\nlink1,link2,link3,x,y,z\n", "p.csv", &m).unwrap_err());
        assert_eq!((l, f.as_str()), (1, "units"));
        let (l, f, _) =
            input(point_log_from_str("# units: angle=rad length=m\nlink1,link2,link3,x,y\n", "p.csv", &m).unwrap_err());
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
            (
                "units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nnormal = [0, 0, 0]\noffset = 1\n",
                "plane[a].normal",
            ),
            (
                "units = { length = \"m\" }\n[[plane]]\nname = \"a\"\npoints = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]\n",
                "plane[a].points",
            ),
            (
                "units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nestimated = true\n[[plane]]\nname = \"a\"\nestimated = true\n",
                "plane[a].name",
            ),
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
