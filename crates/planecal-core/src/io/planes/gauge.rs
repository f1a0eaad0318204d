//! The `[[gauge]]` tables of the planes file: a gauge block's two faces become planes of the file
//! (so touch logs name them like any plane), tied by the known separation.
//!
//! ```toml
//! [[gauge]]
//! name = "block"            # faces `block.a` and `block.b`, or name them: faces = ["top", "bottom"]
//! separation = 50.000       # in the file's length unit; > 0
//! tolerance = 0.002         # optional: the separation is known to ± this
//! estimated = true          # the default; false needs the first face's pose
//! normal = [0, 0, 1]        # optional for an estimated block: the first face, like a plane's
//! offset = -120             #   geometry; its normal points out of the block
//! ```
//!
//! Without a pose, an estimated block's first face is guessed through its touches (or through
//! the second face's, turned round) and its normal turned to point away from the second face.

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use super::{PlaneRecord, RawGeometry};
use crate::error::{Error, Result};
use crate::io::exact;
use crate::io::{echo, input_err};
use crate::measure::Plane;

/// One `[[gauge]]` of a planes file.
#[derive(Clone, Debug, PartialEq)]
pub struct GaugeRecord {
    /// Name of the block.
    pub name: String,
    /// Indices of its two faces in [`PlanesFile::planes`](super::PlanesFile::planes).
    pub faces: [usize; 2],
    /// Separation of the faces (m).
    pub separation: f64,
    /// Half-width of the separation's uncertainty (m), when given.
    pub tolerance: Option<f64>,
    /// 1-based line of its `[[gauge]]` table.
    pub line: usize,
}

impl GaugeRecord {
    /// The data set's gauge block of this record.
    pub fn block(&self) -> crate::measure::GaugeBlock {
        crate::measure::GaugeBlock {
            name: self.name.clone(),
            faces: self.faces,
            separation: self.separation,
            tolerance: self.tolerance,
        }
    }
}

/// The hint for a touch log's plane name `id` that no plane has: when it reads like a face of a
/// gauge block (`<block>.a`, `<block>.b`) that the planes file lacks, it says so.
pub(in crate::io) fn unknown_face_hint(id: &str, gauges: &[GaugeRecord]) -> String {
    match id.rsplit_once('.') {
        Some((block, "a" | "b")) if !gauges.iter().any(|g| g.name == block) => {
            let names: Vec<&str> = gauges.iter().map(|g| g.name.as_str()).collect();
            format!(
                " (it reads like a face of a gauge block `{}`, which the planes file does not define{})",
                echo(block),
                if names.is_empty() { String::new() } else { format!("; its gauge blocks: {}", names.join(", ")) }
            )
        }
        _ => String::new(),
    }
}

fn estimated_by_default() -> bool {
    true
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGauge {
    name: String,
    faces: Option<[String; 2]>,
    separation: f64,
    tolerance: Option<f64>,
    #[serde(default = "estimated_by_default")]
    estimated: bool,
    #[serde(default, deserialize_with = "exact::optional")]
    normal: Option<[f64; 3]>,
    offset: Option<f64>,
    #[serde(default, deserialize_with = "exact::optional")]
    point: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact::optional_matrix")]
    points: Option<[[f64; 3]; 3]>,
}

/// The 1-based line of `key` inside the table that starts on `table_line`, or the table's line.
fn key_line(text: &str, table_line: usize, key: &str) -> usize {
    for (i, l) in text.lines().enumerate().skip(table_line) {
        let l = l.trim_start();
        if l.starts_with('[') {
            break;
        }
        if l.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('=')) {
            return i + 1;
        }
    }
    table_line
}

/// Adds the faces of every `[[gauge]]` to `planes` and returns the gauge records. `text` is the
/// file (for the line of each key), `length` its unit in m.
pub(super) fn parse_gauges(
    raw: &[toml::Spanned<RawGauge>],
    text: &str,
    path: &Path,
    length: f64,
    planes: &mut Vec<PlaneRecord>,
) -> Result<Vec<GaugeRecord>> {
    let mut gauges: Vec<GaugeRecord> = vec![];
    for spanned in raw {
        let line = super::line_of_offset(text, spanned.span().start);
        let g = spanned.get_ref();
        let name = g.name.trim().to_string();
        let field = |key: &str| format!("gauge[{name}].{key}");
        let err = |key: &str, message: String| input_err(path, key_line(text, line, key), field(key), message);
        if name.is_empty() || name.contains([',', '"']) {
            return Err(input_err(
                path,
                key_line(text, line, "name"),
                "gauge.name",
                format!("gauge name `{}` must be non-empty without commas or quotes", echo(&g.name)),
            ));
        }
        if let Some(prev) = gauges.iter().find(|p| p.name == name) {
            return Err(err("name", format!("two gauge blocks are named `{name}` (the first on line {})", prev.line)));
        }
        if !(g.separation.is_finite() && g.separation > 0.0) {
            return Err(err("separation", format!("the separation {} must be finite and positive", g.separation)));
        }
        if let Some(t) = g.tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(err("tolerance", format!("the tolerance {t} must be finite and not negative")));
        }
        let faces = g.faces.clone().unwrap_or_else(|| [format!("{name}.a"), format!("{name}.b")]);
        let faces = faces.map(|f| f.trim().to_string());
        for f in &faces {
            if f.is_empty() || f.contains([',', '"']) {
                return Err(err(
                    "faces",
                    format!("face name `{}` must be non-empty without commas or quotes", echo(f)),
                ));
            }
            if let Some(prev) = planes.iter().find(|p| &p.name == f) {
                let what = match gauges.iter().find(|o| o.faces.iter().any(|&i| planes[i].name == *f)) {
                    Some(o) => format!("a face of gauge block `{}`", o.name),
                    None => "a `[[plane]]`".to_string(),
                };
                return Err(err(
                    "faces",
                    format!("face `{f}` is also {what} (line {}): a plane can be one face of one block", prev.line),
                ));
            }
        }
        if faces[0] == faces[1] {
            return Err(err("faces", format!("`{}` is named as both faces", faces[0])));
        }
        let separation = g.separation * length;
        let geometry = RawGeometry { normal: g.normal, offset: g.offset, point: g.point, points: g.points }
            .plane(path, line, length, &field)?;
        if geometry.is_none() && !g.estimated {
            return Err(err(
                "normal",
                "a known gauge block needs its first face's pose: `normal` + `offset`, `normal` + `point`, or `points` (or set `estimated = true`)".into(),
            ));
        }
        let first = planes.len();
        let [a, b] = faces;
        planes.push(PlaneRecord { name: a, plane: geometry, estimated: g.estimated, line });
        let second = geometry.map(|p| p.opposite_face(separation));
        planes.push(PlaneRecord { name: b, plane: second, estimated: g.estimated, line });
        gauges.push(GaugeRecord {
            name,
            faces: [first, first + 1],
            separation,
            tolerance: g.tolerance.map(|t| t * length),
            line,
        });
    }
    Ok(gauges)
}

/// The initial first face of an estimated block without a pose: the least-squares plane through
/// the first face's touches `tips[0]` (through the second face's, turned round, when the first
/// has too few), its normal pointing away from the second face's touches. `None` when neither
/// face has a plane's worth of touches.
pub(in crate::io) fn guess_first_face(tips: &[Vec<Vector3<f64>>; 2], separation: f64) -> Option<(Plane, f64)> {
    let (fitted, rms, from_second) = match Plane::fit(&tips[0]) {
        Ok((p, rms)) => (p, rms, false),
        Err(_) => {
            let (p, rms) = Plane::fit(&tips[1]).ok()?;
            (p, rms, true)
        }
    };
    // Orient the fitted face's normal out of the block: away from the other face's touches.
    let other = &tips[usize::from(!from_second)];
    let mean = |p: &Plane| other.iter().map(|x| p.signed_distance(x)).sum::<f64>() / other.len().max(1) as f64;
    let fitted = if mean(&fitted) > 0.0 { Plane::new(-fitted.normal(), -fitted.offset()).ok()? } else { fitted };
    let first = if from_second { fitted.opposite_face(separation) } else { fitted };
    Some((first, rms))
}

/// Refuses a given first face whose normal points into the block: the second face's touches
/// must lie behind it (negative signed distance), by about the separation.
pub(in crate::io) fn check_orientation(first: &Plane, second_tips: &[Vector3<f64>], separation: f64) -> Option<String> {
    if second_tips.is_empty() {
        return None;
    }
    let mean = second_tips.iter().map(|x| first.signed_distance(x)).sum::<f64>() / second_tips.len() as f64;
    (mean > 0.0).then(|| {
        format!(
            "the second face's touches lie {:.3} mm in front of the first face, where the block is {:.3} mm behind it: the first face's normal must point out of the block (turn it round)",
            mean * 1e3,
            separation * 1e3
        )
    })
}

/// An error of the data set's gauge checks, as an input error at the gauge's table.
pub(in crate::io) fn at_gauge(path: &Path, g: &GaugeRecord, e: Error) -> Error {
    input_err(path, g.line, format!("gauge[{}]", g.name), e.to_string())
}
