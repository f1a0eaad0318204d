//! The planes file (TOML): the planes touch logs name, and gauge blocks (module `gauge`).
//!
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
//!
//! A `[[gauge]]` table is a gauge block: two parallel faces a known `separation` apart (in the
//! file's unit). Its faces become two planes of the file, `<name>.a` and `<name>.b` unless
//! `faces = ["top", "bottom"]` names them; the geometry keys, optional for an estimated block
//! (the default), give the first face with its normal pointing out of the block:
//!
//! ```toml
//! [[gauge]]
//! name = "block"
//! separation = 50.000
//! tolerance = 0.002                 # optional: known to ±
//! ```

pub(crate) mod gauge;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

pub use gauge::GaugeRecord;

use crate::error::{Error, Result};
use crate::io::exact;
use crate::io::logs::{LengthUnit, MAX_READING_LENGTH};
use crate::io::{MESSAGE_CHARS, cut, echo, input_err, line_of_offset, read_text};
use crate::measure::{Plane, PlaneEntry};
// ---------------------------------------------------------------------------------------------
// Planes file.

/// One plane of a planes file.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneRecord {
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
    /// The planes, in file order, then the two faces of each gauge block.
    pub planes: Vec<PlaneRecord>,
    /// The gauge blocks (their faces are among [`PlanesFile::planes`]).
    pub gauges: Vec<GaugeRecord>,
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
    #[serde(rename = "gauge", default)]
    gauges: Vec<toml::Spanned<gauge::RawGauge>>,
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
    #[serde(default, deserialize_with = "exact::optional")]
    normal: Option<[f64; 3]>,
    offset: Option<f64>,
    #[serde(default, deserialize_with = "exact::optional")]
    point: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact::optional_matrix")]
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
        let msg = cut(e.message().trim(), MESSAGE_CHARS);
        let field = if msg.contains("missing field `units`") || msg.contains("unit") && msg.contains("variant") {
            "units".to_string()
        } else {
            key_at_line(text, line).map_or_else(|| "toml".into(), |k| echo(&k))
        };
        input_err(path, line, field, msg)
    })?;
    let length = raw.units.length.to_si();
    let mut planes: Vec<PlaneRecord> = Vec::with_capacity(raw.planes.len());
    for sp in &raw.planes {
        let line = line_of_offset(text, sp.span().start);
        let p = sp.get_ref();
        let name = p.name.trim().to_string();
        let field = |key: &str| format!("plane[{name}].{key}");
        if name.is_empty() || name.contains([',', '"']) {
            return Err(input_err(
                path,
                line,
                "plane.name",
                format!("plane name `{}` must be non-empty without commas or quotes", p.name),
            ));
        }
        if let Some(prev) = planes.iter().find(|q| q.name == name) {
            return Err(input_err(
                path,
                line,
                field("name"),
                format!("two planes are named `{name}` (the first on line {})", prev.line),
            ));
        }
        let geometry = RawGeometry { normal: p.normal, offset: p.offset, point: p.point, points: p.points }
            .plane(path, line, length, &field)?;
        if geometry.is_none() && !p.estimated {
            return Err(input_err(
                path,
                line,
                field("normal"),
                "a known plane needs its geometry: `normal` + `offset`, `normal` + `point`, or `points` (or set `estimated = true`)",
            ));
        }
        planes.push(PlaneRecord { name, plane: geometry, estimated: p.estimated, line });
    }
    let gauges = gauge::parse_gauges(&raw.gauges, text, path, length, &mut planes)?;
    if planes.is_empty() {
        return Err(input_err(path, 0, "plane", "the planes file defines no `[[plane]]` and no `[[gauge]]`"));
    }
    Ok(PlanesFile { path: path.to_path_buf(), planes, gauges })
}

/// The geometry keys shared by a `[[plane]]` and a `[[gauge]]` (its first face).
pub(super) struct RawGeometry {
    pub(super) normal: Option<[f64; 3]>,
    pub(super) offset: Option<f64>,
    pub(super) point: Option<[f64; 3]>,
    pub(super) points: Option<[[f64; 3]; 3]>,
}

impl RawGeometry {
    /// The plane the keys give (SI; `length` is the file's unit in m), `None` without keys;
    /// errors name `path`, `line` and `field(key)`.
    pub(super) fn plane(
        self,
        path: &Path,
        line: usize,
        length: f64,
        field: &dyn Fn(&str) -> String,
    ) -> Result<Option<Plane>> {
        let finite = |key: &str, v: &[f64]| -> Result<()> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(input_err(path, line, field(key), "values must be finite"))
            }
        };
        let plane_err = |key: &str, e: Error| match e {
            Error::Plane { reason, .. } => input_err(path, line, field(key), reason),
            other => input_err(path, line, field(key), other.to_string()),
        };
        let geometry = match (self.normal, self.offset, self.point, self.points) {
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
        if let Some(g) = geometry.filter(|g| !(g.offset().abs() <= MAX_READING_LENGTH)) {
            return Err(input_err(
                path,
                line,
                field("offset"),
                format!(
                    "the plane lies {:.3e} m from the origin, beyond any cell (≤ {MAX_READING_LENGTH:e} m): check the units and the normal",
                    g.offset().abs()
                ),
            ));
        }
        Ok(geometry)
    }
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
