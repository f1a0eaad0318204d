//! Touch programs: the touches a plan selected, as a CSV file the robot (or its operator) runs
//! and `calibrate` reads back.
//!
//! A program is a touch log ([`super::logs`]) whose joint columns hold the **targets** instead
//! of readings, with four more columns: `target` (1-based index in program order, so a reading
//! can be matched to its target and an error can name it) and `approach_x`, `approach_y`,
//! `approach_z` (the unit direction, in the base frame, along which the tool moves from the
//! target into the plate until it touches). The touch-log reader knows these columns and skips
//! them, so the log recorded by running a program can keep them and still read as a log.
//!
//! ```text
//! # planecal touch program: 2 targets
//! # units: angle=deg, length=mm
//! target,plane,q_1,q_2,q_3,q_4,q_5,q_6,approach_x,approach_y,approach_z
//! 1,x_wall,12.5,-40.25,…,1.0,0.0,0.0
//! 2,z_table,-3.75,20.5,…,0.0,0.0,-1.0
//! ```
//!
//! When the controller's joint conventions are declared ([`Conventions`]), the joints are
//! written in them (the inverse of [`Conventions::apply`]), so that the controller runs the
//! targets as they are and reading the file back with the same conventions gives the model's
//! joint values — bit for bit where a float can do it: each written value is the one, among
//! its nearest floats, that reads back exactly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::conventions::Conventions;
use super::logs::Records;
use super::logs::{AngleUnit, LengthUnit, LogUnits, MAX_READING_ANGLE, MAX_READING_LENGTH};
use super::planes::PlanesFile;
use super::{echo, input_err, read_text, write_atomic};
use crate::error::{Error, Result};
use crate::measure::Candidate;
use crate::measure::PlaneEntry;
use crate::model::{JointType, Model};

/// The column of the 1-based target index.
pub(crate) const TARGET_COLUMN: &str = "target";
/// The columns of the approach direction.
pub(crate) const APPROACH_COLUMNS: [&str; 3] = ["approach_x", "approach_y", "approach_z"];
/// Every column a program has beyond a touch log's (the log reader skips them without a note).
pub(crate) const PROGRAM_COLUMNS: [&str; 4] =
    [TARGET_COLUMN, APPROACH_COLUMNS[0], APPROACH_COLUMNS[1], APPROACH_COLUMNS[2]];

/// Largest deviation from unit length of an approach direction read from a file: written with
/// 17 significant digits it is unit to 1e-16; a hand-edited one with a few decimals is not
/// exactly unit, and is normalised; beyond this it is a mistake, not a rounded direction.
const APPROACH_NORM_TOLERANCE: f64 = 1e-3;

/// Floats tried on each side of a written joint value for one that reads back exactly: the
/// inverse of `sign · scale · u · q + offset` is off by a few rounding steps at most.
const READ_BACK_STEPS: u64 = 4;

/// The units a program is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgramUnits {
    /// Unit of the revolute joint columns.
    pub angle: AngleUnit,
    /// Unit of the prismatic joint columns.
    pub length: LengthUnit,
}

impl Default for ProgramUnits {
    /// Degrees and millimetres: what a controller's pendant shows and the CLI prints.
    fn default() -> Self {
        ProgramUnits { angle: AngleUnit::Deg, length: LengthUnit::Mm }
    }
}

impl ProgramUnits {
    fn line(&self) -> String {
        let angle = match self.angle {
            AngleUnit::Rad => "rad",
            AngleUnit::Deg => "deg",
        };
        let length = match self.length {
            LengthUnit::M => "m",
            LengthUnit::Mm => "mm",
        };
        format!("# units: angle={angle}, length={length}")
    }

    /// SI factor of each joint column as the units line declares it.
    fn factors(&self, model: &Model) -> Vec<f64> {
        model
            .joints()
            .iter()
            .map(|j| if j.kind == JointType::Prismatic { self.length.to_si() } else { self.angle.to_si() })
            .collect()
    }
}

/// The log's values of the model joint values `q` (SI): the inverse of what the log reader
/// does (the declared unit, then the `conventions`), with each value chosen so that reading it
/// back gives `q[j]` exactly when a float can.
fn log_values(model: &Model, q: &[f64], declared: &[f64], conventions: Option<&Conventions>) -> Vec<f64> {
    // What the reader makes of `raw`: the same two steps, in the same code.
    let read_back = |raw: &[f64]| {
        let mut si: Vec<f64> = raw.iter().zip(declared).map(|(r, d)| r * d).collect();
        if let Some(c) = conventions {
            c.apply(model, &mut si, declared);
        }
        si
    };
    let mut raw: Vec<f64> = model
        .joints()
        .iter()
        .enumerate()
        .map(|(j, joint)| match conventions.and_then(|c| c.joints.iter().find(|c| c.joint == joint.name)) {
            Some(c) => (q[j] - c.offset) / (c.sign * c.scale * c.unit.map_or(declared[j], |u| u.to_si())),
            None => q[j] / declared[j],
        })
        .collect();
    let mut back = read_back(&raw);
    for j in 0..raw.len() {
        let first = raw[j];
        for step in 1..=READ_BACK_STEPS {
            if back[j] == q[j] {
                break;
            }
            for candidate in [float_steps(first, step as i64), float_steps(first, -(step as i64))] {
                raw[j] = candidate;
                back = read_back(&raw);
                if back[j] == q[j] {
                    break;
                }
            }
        }
        if back[j] != q[j] {
            raw[j] = first;
            back = read_back(&raw);
        }
    }
    raw
}

/// The float `steps` representable values above (negative: below) `x` (finite `x`). Written
/// out because `f64::next_up` is newer than the crate's minimum Rust.
fn float_steps(x: f64, steps: i64) -> f64 {
    // The ordered integers of the floats: negative floats count down from -0.
    let ordered = |v: f64| {
        let b = v.to_bits() as i64;
        if b < 0 { i64::MIN - b } else { b }
    };
    let k = ordered(x).saturating_add(steps);
    let bits = if k < 0 { (i64::MIN - k) as u64 } else { k as u64 };
    f64::from_bits(bits)
}

/// The touch program of `touches` (planes indexed into `planes`, joints SI in the model's
/// order, approach unit in the base frame) as CSV text. `comment` lines go first, as `#`
/// comments; the joints are written in `conventions` when given.
pub fn touch_program_to_string(
    model: &Model,
    planes: &[PlaneEntry],
    touches: &[Candidate],
    units: ProgramUnits,
    conventions: Option<&Conventions>,
    comment: &str,
) -> Result<String> {
    let declared = units.factors(model);
    let mut text = String::new();
    for l in comment.lines() {
        let _ = writeln!(text, "# {l}");
    }
    if let Some(c) = conventions.filter(|c| c.declared().next().is_some()) {
        let from = if c.path.as_os_str().is_empty() { String::new() } else { format!(" ({})", c.path.display()) };
        let _ = writeln!(text, "# joints in the controller's conventions{from}:");
        for j in c.declared() {
            let _ = writeln!(text, "#   {j}");
        }
    }
    let _ = writeln!(text, "{}", units.line());
    let mut csv = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(vec![]);
    let mut header = vec![TARGET_COLUMN.to_string(), "plane".to_string()];
    header.extend(model.joints().iter().map(|j| j.name.clone()));
    header.extend(APPROACH_COLUMNS.iter().map(|c| c.to_string()));
    let write_err = |e: csv::Error| Error::Data(format!("touch program: {e}"));
    csv.write_record(&header).map_err(write_err)?;
    for (k, t) in touches.iter().enumerate() {
        let target = k + 1;
        let bad = |m: String| Error::Data(format!("touch program, target {target}: {m}"));
        let plane = planes
            .get(t.plane)
            .ok_or_else(|| bad(format!("plane index {} but {} planes are given", t.plane, planes.len())))?;
        if t.joints.len() != model.n_joints() {
            return Err(bad(format!("{} joint values for a model with {} joints", t.joints.len(), model.n_joints())));
        }
        if !(t.approach.iter().all(|a| a.is_finite()) && (t.approach.norm() - 1.0).abs() <= APPROACH_NORM_TOLERANCE) {
            return Err(bad(format!("the approach {:?} is not a unit direction", t.approach.as_slice())));
        }
        let raw = log_values(model, &t.joints, &declared, conventions);
        let mut row = vec![target.to_string(), plane.name.clone()];
        for ((joint, r), d) in model.joints().iter().zip(&raw).zip(&declared) {
            let max = if joint.kind == JointType::Prismatic { MAX_READING_LENGTH } else { MAX_READING_ANGLE };
            if !(r.is_finite() && (r * d).abs() <= max) {
                return Err(bad(format!(
                    "joint `{}` = {r:e} in the log's unit, which the log reader refuses (beyond ±{max:e} SI)",
                    joint.name
                )));
            }
            row.push(format!("{r:?}"));
        }
        row.extend(t.approach.iter().map(|a| format!("{a:?}")));
        csv.write_record(&row).map_err(write_err)?;
    }
    let bytes = csv.into_inner().map_err(|e| Error::Data(format!("touch program: {e}")))?;
    text.push_str(&String::from_utf8(bytes).expect("the fields are UTF-8"));
    Ok(text)
}

/// [`touch_program_to_string`] written to `path` atomically (the old file or the whole new one).
pub fn write_touch_program(
    path: &Path,
    model: &Model,
    planes: &[PlaneEntry],
    touches: &[Candidate],
    units: ProgramUnits,
    conventions: Option<&Conventions>,
    comment: &str,
) -> Result<()> {
    write_atomic(path, touch_program_to_string(model, planes, touches, units, conventions, comment)?)
}

/// One target of a program read back.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgramTarget {
    /// The touch: plane index (into the planes file), model joints (SI), approach (unit).
    pub touch: Candidate,
    /// The file's `target` index.
    pub target: usize,
    /// 1-based line of the row.
    pub line: usize,
}

/// A touch program read back.
#[derive(Clone, Debug, PartialEq)]
pub struct TouchProgram {
    /// The file (or the name given to the text).
    pub path: PathBuf,
    /// The targets, in program order.
    pub targets: Vec<ProgramTarget>,
    /// Remarks for the user (ignored columns, …), as the log reader gives them.
    pub notes: Vec<String>,
    /// The units its `# units:` line declared.
    pub units: LogUnits,
}

/// Reads a touch program for `model` against the planes file `planes`, with the controller's
/// `conventions` applied to the joints (as `calibrate --joints` would).
pub fn read_touch_program(
    path: &Path,
    model: &Model,
    planes: &PlanesFile,
    conventions: Option<&Conventions>,
) -> Result<TouchProgram> {
    touch_program_from_str(&read_text(path)?, path, model, planes, conventions)
}

/// [`read_touch_program`] from text; `source` names the text in errors.
///
/// The joints, planes and units are read by the touch-log reader itself, so a program reads
/// exactly as `calibrate` reads a log; the program's own columns are read in a second pass.
pub fn touch_program_from_str(
    text: &str,
    source: impl AsRef<Path>,
    model: &Model,
    planes: &PlanesFile,
    conventions: Option<&Conventions>,
) -> Result<TouchProgram> {
    let path = source.as_ref();
    let mut log = super::touch_log_from_str(text, path, model, Some(planes))?;
    if let Some(c) = conventions {
        c.apply_to_logs(model, std::slice::from_mut(&mut log), &mut []);
    }
    let mut records = Records::new(text.as_bytes(), path)?;
    let column = |name: &str| {
        records.header.iter().position(|h| h == name).ok_or_else(|| {
            input_err(
                path,
                records.header_line,
                name,
                format!("missing column `{name}`: a touch program has `{}`", PROGRAM_COLUMNS.join("`, `")),
            )
        })
    };
    let target_col = column(TARGET_COLUMN)?;
    let approach_cols = [column(APPROACH_COLUMNS[0])?, column(APPROACH_COLUMNS[1])?, column(APPROACH_COLUMNS[2])?];
    let header = records.header.clone();
    let mut targets = Vec::with_capacity(log.touches.len());
    let mut touches = log.touches.into_iter();
    while let Some((line, row)) = records.next_row()? {
        let touch = touches
            .next()
            .filter(|t| t.line == line)
            .ok_or_else(|| input_err(path, line, "row", "internal error: the two passes over the program disagree"))?;
        // The log reader checked the row length, so every column is there.
        let field = |c: usize| row.get(c).map(str::trim).unwrap_or_default();
        let bad = |c: usize, m: String| input_err(path, line, echo(&header[c]), m);
        let target = field(target_col)
            .parse::<usize>()
            .map_err(|_| bad(target_col, format!("`{}` is not a target index (1, 2, …)", echo(field(target_col)))))?;
        let mut approach = Vector3::zeros();
        for (a, &c) in approach_cols.iter().enumerate() {
            approach[a] = field(c)
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(c, format!("`{}` is not a finite number", echo(field(c)))))?;
        }
        if !((approach.norm() - 1.0).abs() <= APPROACH_NORM_TOLERANCE) {
            return Err(bad(
                approach_cols[0],
                format!("the approach direction has length {:.6}, not 1: give a unit direction", approach.norm()),
            ));
        }
        let touch = Candidate { plane: touch.plane, joints: touch.q, approach: approach.normalize() };
        targets.push(ProgramTarget { touch, target, line });
    }
    Ok(TouchProgram { path: path.to_path_buf(), targets, notes: log.notes, units: log.units })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_steps_walk_the_floats() {
        for x in [1.0, -1.0, 0.0, -0.0, 1e-300, -2.5e10, f64::MIN_POSITIVE] {
            let up = float_steps(x, 1);
            assert!(up > x || (x == 0.0 && up > 0.0), "{x}");
            assert_eq!(float_steps(up, -1).to_bits(), if x == 0.0 { 0.0f64.to_bits() } else { x.to_bits() }, "{x}");
            assert!(float_steps(x, -1) < x || (x == 0.0 && float_steps(x, -1) < 0.0), "{x}");
        }
        assert_eq!(float_steps(1.0, 3), f64::from_bits(1.0f64.to_bits() + 3));
    }
}
