//! The planecal model file: a kinematic model in TOML or JSON (chosen by the extension).
//!
//! ```toml
//! name = "my_arm"
//! units = { length = "mm", angle = "deg" }   # or "m" / "rad"; required
//! base = [0, 0, 0, 0, 0, 0]                  # optional: x y z roll pitch yaw (declared units)
//! tool = [0, 0, 100, 0, 0, 0]                # optional, same layout
//! free = ["link*.theta", "tool.x"]           # optional parameter patterns (`*` wildcards)
//!
//! [[link]]
//! name = "link1"
//! convention = "dh"          # dh | hayati | frame
//! joint = "revolute"         # revolute | prismatic | fixed
//! theta = 0
//! d = 740
//! a = 0
//! alpha = -90
//! limits = [-160, 160]       # optional: deg for revolute, mm for prismatic (declared units)
//! ```
//!
//! Fields per convention (all required unless marked):
//! - `dh`: `theta`, `d`, `a`, `alpha`.
//! - `hayati`: `theta`, `a`, `alpha`, `beta`; the joint must be revolute.
//! - `frame`: `xyz`, `rpy` (`[roll, pitch, yaw]`, URDF order), `axis` (moving joints; optional
//!   and ignored for fixed ones), `offset` (optional, default 0; not allowed on fixed joints).
//!
//! A field of another convention is an error (it would be silently ignored otherwise), and so
//! is `limits` on a fixed link. An open limit is written `inf`/`-inf` in TOML and `null` in JSON.
//! The JSON form has the same keys (`"link": [ {…}, … ]`).
//!
//! [`save_model_file`] writes the model's current values in `m`/`rad` with the shortest
//! representation that reads back to the same `f64`, and lists the free parameters by name, so
//! saving and loading a calibrated model reproduces it exactly. Errors are [`Error::Input`] with
//! the file, the line and the key (`link[link2].d`, `free`, `units`, …).

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::logs::{AngleUnit, LengthUnit};
use super::{MESSAGE_CHARS, MIN_AXIS_LENGTH, cut, exact, line_of_offset, read_text, write_atomic};
use crate::error::{Error, Result};
use crate::model::{JointType, Link, LinkGeometry, Model};

/// Serialization format of a model file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelFormat {
    /// `.toml`
    Toml,
    /// `.json`
    Json,
}

impl ModelFormat {
    /// The format named by the file's extension (`.toml` or `.json`, any case).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("toml") => Ok(ModelFormat::Toml),
            Some("json") => Ok(ModelFormat::Json),
            other => Err(Error::Input {
                path: path.to_path_buf(),
                line: 0,
                field: "extension".into(),
                message: format!(
                    "a model file must end in .toml or .json, not {}",
                    other.map_or("nothing".to_string(), |e| format!(".{e}"))
                ),
            }),
        }
    }
}

/// Loads a model file (`.toml` or `.json`).
pub fn load_model_file(path: &Path) -> Result<Model> {
    let format = ModelFormat::from_path(path)?;
    let text = read_text(path)?;
    match format {
        ModelFormat::Toml => model_from_toml_str(&text, path),
        ModelFormat::Json => model_from_json_str(&text, path),
    }
}

/// Parses a TOML model file; `source` names it in error messages.
pub fn model_from_toml_str(text: &str, source: impl AsRef<Path>) -> Result<Model> {
    let ctx = Ctx { text, source: source.as_ref(), format: ModelFormat::Toml };
    let file: FileModel = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |s| line_of_offset(text, s.start));
        ctx.parse_error(line, e.message())
    })?;
    ctx.build(file)
}

/// Parses a JSON model file; `source` names it in error messages.
pub fn model_from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Model> {
    let ctx = Ctx { text, source: source.as_ref(), format: ModelFormat::Json };
    // Numbers are exact: the crate enables serde_json's `float_roundtrip` (Cargo.toml).
    let file: FileModel = serde_json::from_str(text).map_err(|e| {
        let msg = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        let msg = msg.strip_suffix(&suffix).unwrap_or(&msg).to_string();
        ctx.parse_error(e.line(), &msg)
    })?;
    ctx.build(file)
}

/// Writes `model` to `path` atomically, in the format of the extension (SI units, all current
/// values, free flags).
pub fn save_model_file(model: &Model, path: &Path) -> Result<()> {
    let text = match ModelFormat::from_path(path)? {
        ModelFormat::Toml => model_to_toml_string(model)?,
        ModelFormat::Json => model_to_json_string(model)?,
    };
    write_atomic(path, text)
}

/// The model as a TOML model file (SI units).
pub fn model_to_toml_string(model: &Model) -> Result<String> {
    let f = FileModel::from_model(model)?;
    let mut s = String::new();
    let num = |v: f64| format!("{v:?}");
    let arr = |v: &[f64]| format!("[{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", "));
    let _ = writeln!(s, "# planecal model file (values in m and rad)");
    let _ = writeln!(s, "name = {}", quote(&f.name));
    let _ = writeln!(s, "units = {{ length = \"m\", angle = \"rad\" }}");
    if let Some(b) = &f.base {
        let _ = writeln!(s, "base = {}", arr(b));
    }
    if let Some(t) = &f.tool {
        let _ = writeln!(s, "tool = {}", arr(t));
    }
    let _ = writeln!(s, "free = [{}]", f.free.iter().map(|p| quote(p)).collect::<Vec<_>>().join(", "));
    for l in &f.links {
        let _ = writeln!(s, "\n[[link]]");
        let _ = writeln!(s, "name = {}", quote(&l.name));
        let _ = writeln!(s, "convention = \"{}\"", l.convention.as_str());
        let _ = writeln!(s, "joint = \"{}\"", joint_str(l.joint));
        for (key, v) in [("theta", l.theta), ("d", l.d), ("a", l.a), ("alpha", l.alpha), ("beta", l.beta)] {
            if let Some(v) = v {
                let _ = writeln!(s, "{key} = {}", num(v));
            }
        }
        for (key, v) in [("xyz", l.xyz), ("rpy", l.rpy), ("axis", l.axis)] {
            if let Some(v) = v {
                let _ = writeln!(s, "{key} = {}", arr(&v));
            }
        }
        if let Some(v) = l.offset {
            let _ = writeln!(s, "offset = {}", num(v));
        }
        if let Some([lo, hi]) = l.limits {
            let _ = writeln!(s, "limits = {}", arr(&[lo.0, hi.0]));
        }
    }
    Ok(s)
}

/// The model as a JSON model file (SI units).
pub fn model_to_json_string(model: &Model) -> Result<String> {
    json_string(FileModel::from_model(model)?)
}

/// [`model_to_json_string`] with the `run_id` of the run that wrote it, so that a reader can
/// tell a model from another run beside the report it came with (JSON has no comments, which is
/// how the TOML and URDF outputs carry it). The reader accepts the field and ignores it.
pub fn model_to_json_string_with_run_id(model: &Model, run_id: &str) -> Result<String> {
    json_string(FileModel { run_id: Some(run_id.to_string()), ..FileModel::from_model(model)? })
}

fn json_string(f: FileModel) -> Result<String> {
    let mut s =
        serde_json::to_string_pretty(&f).map_err(|e| Error::Data(format!("cannot write the model as JSON: {e}")))?;
    s.push('\n');
    Ok(s)
}

// ---------------------------------------------------------------------------------------------
// File schema.

/// Parameters named in the message for a `free` pattern that matches none: the first links'
/// names show the naming scheme.
const LISTED_PARAMETERS: usize = 12;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileModel {
    /// The run that wrote the file (JSON output of the CLI); informative only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    run_id: Option<String>,
    name: String,
    units: Units,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    base: Option<[f64; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    tool: Option<[f64; 6]>,
    #[serde(default)]
    free: Vec<String>,
    #[serde(rename = "link")]
    links: Vec<FileLink>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Units {
    length: LengthUnit,
    angle: AngleUnit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Convention {
    Dh,
    Hayati,
    Frame,
}

impl Convention {
    fn as_str(self) -> &'static str {
        match self {
            Convention::Dh => "dh",
            Convention::Hayati => "hayati",
            Convention::Frame => "frame",
        }
    }
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileLink {
    name: String,
    convention: Convention,
    joint: JointType,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    theta: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    d: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    a: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    alpha: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    beta: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    xyz: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    rpy: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    axis: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    offset: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "exact::optional")]
    limits: Option<[Bound; 2]>,
}

/// A joint limit: a number, or (JSON) `null` for an open side. Serialized as a plain `f64`
/// (TOML writes `inf`, serde_json writes `null` for an infinite value).
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(transparent)]
struct Bound(f64);

impl<'de> Deserialize<'de> for Bound {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Bound;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number, or null for an open limit")
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<Bound, E> {
                Ok(Bound(v))
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<Bound, E> {
                Ok(Bound(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<Bound, E> {
                Ok(Bound(v as f64))
            }
            fn visit_unit<E>(self) -> std::result::Result<Bound, E> {
                Ok(Bound(f64::NAN))
            }
            fn visit_none<E>(self) -> std::result::Result<Bound, E> {
                Ok(Bound(f64::NAN))
            }
        }
        d.deserialize_any(V)
    }
}

fn joint_str(j: JointType) -> &'static str {
    match j {
        JointType::Revolute => "revolute",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
    }
}

/// A TOML basic string (JSON string syntax is a subset of it).
fn quote(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialize")
}

impl FileModel {
    fn from_model(model: &Model) -> Result<Self> {
        let v = |n: &str| model.value(n);
        let frame = |seg: &str| -> Result<[f64; 6]> {
            Ok([
                v(&format!("{seg}.x"))?,
                v(&format!("{seg}.y"))?,
                v(&format!("{seg}.z"))?,
                v(&format!("{seg}.roll"))?,
                v(&format!("{seg}.pitch"))?,
                v(&format!("{seg}.yaw"))?,
            ])
        };
        let segments = model.segments();
        let mut links = Vec::with_capacity(segments.len().saturating_sub(2));
        for seg in &segments[1..segments.len() - 1] {
            let n = seg.name.as_str();
            let f = |field: &str| v(&format!("{n}.{field}"));
            let mut l = FileLink {
                name: n.to_string(),
                convention: Convention::Dh,
                joint: seg.link.joint,
                theta: None,
                d: None,
                a: None,
                alpha: None,
                beta: None,
                xyz: None,
                rpy: None,
                axis: None,
                offset: None,
                limits: None,
            };
            match seg.link.geometry {
                LinkGeometry::Dh { .. } => {
                    (l.theta, l.d, l.a, l.alpha) = (Some(f("theta")?), Some(f("d")?), Some(f("a")?), Some(f("alpha")?));
                }
                LinkGeometry::Hayati { .. } => {
                    l.convention = Convention::Hayati;
                    (l.theta, l.a, l.alpha, l.beta) =
                        (Some(f("theta")?), Some(f("a")?), Some(f("alpha")?), Some(f("beta")?));
                }
                LinkGeometry::Frame { axis, .. } => {
                    l.convention = Convention::Frame;
                    l.xyz = Some([f("x")?, f("y")?, f("z")?]);
                    l.rpy = Some([f("roll")?, f("pitch")?, f("yaw")?]);
                    l.axis = Some(axis);
                    if seg.link.joint != JointType::Fixed {
                        l.offset = Some(f("offset")?);
                    }
                }
            }
            if let Some(j) = model.joints().iter().find(|j| j.name == seg.name) {
                let (lo, hi) = j.limits;
                if lo.is_finite() || hi.is_finite() {
                    l.limits = Some([Bound(lo), Bound(hi)]);
                }
            }
            links.push(l);
        }
        Ok(FileModel {
            run_id: None,
            name: model.name().to_string(),
            units: Units { length: LengthUnit::M, angle: AngleUnit::Rad },
            base: Some(frame("base")?),
            tool: Some(frame("tool")?),
            free: model.parameters().iter().filter(|p| p.free).map(|p| p.name.clone()).collect(),
            links,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Building the model, with errors that point into the text.

struct Ctx<'a> {
    text: &'a str,
    source: &'a Path,
    format: ModelFormat,
}

impl Ctx<'_> {
    fn err(&self, line: usize, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Input { path: self.source.to_path_buf(), line, field: field.into(), message: message.into() }
    }

    fn lines(&self) -> Vec<&str> {
        self.text.lines().collect()
    }

    /// Whether `line` assigns `key` (`key = …` in TOML, `"key": …` in JSON or TOML inline tables).
    fn assigns(line: &str, key: &str) -> bool {
        let t = line.trim_start();
        let bare = t.strip_prefix(key).is_some_and(|r| r.trim_start().starts_with('='));
        let quoted = line.match_indices(&format!("\"{key}\"")).any(|(i, m)| {
            let r = line[i + m.len()..].trim_start();
            r.starts_with(':') || r.starts_with('=')
        });
        bare || quoted
    }

    /// 1-based lines where the links start (`[[link]]` headers in TOML, the `"name"` line of
    /// each link in JSON), `None` where unknown.
    fn link_lines(&self, names: &[&str]) -> Vec<Option<usize>> {
        let lines = self.lines();
        if self.format == ModelFormat::Toml {
            let headers: Vec<usize> =
                (0..lines.len()).filter(|&i| lines[i].trim() == "[[link]]").map(|i| i + 1).collect();
            if headers.len() == names.len() {
                return headers.into_iter().map(Some).collect();
            }
        }
        let mut from = 0;
        names
            .iter()
            .map(|n| {
                let q = quote(n);
                let found = (from..lines.len()).find(|&i| Self::assigns(lines[i], "name") && lines[i].contains(&q));
                if let Some(i) = found {
                    from = i + 1;
                }
                found.map(|i| i + 1)
            })
            .collect()
    }

    /// Line of `key` inside link `k` (between its start and the next link's), else the link's line.
    fn field_line(&self, starts: &[Option<usize>], k: usize, key: &str) -> usize {
        let Some(start) = starts[k] else { return 0 };
        let lines = self.lines();
        let end = starts[k + 1..].iter().flatten().next().copied().unwrap_or(lines.len() + 1);
        (start..end.min(lines.len() + 1)).find(|&l| Self::assigns(lines[l - 1], key)).unwrap_or(start)
    }

    /// Line of a top-level key (the first assignment of it).
    fn top_line(&self, key: &str) -> usize {
        self.lines().iter().position(|l| Self::assigns(l, key)).map_or(0, |i| i + 1)
    }

    /// An error of the deserializer at `line`: finds the key from the message or the line, and
    /// the link it belongs to.
    fn parse_error(&self, line: usize, message: &str) -> Error {
        let lines = self.lines();
        let from_msg = ["unknown field `", "missing field `", "duplicate field `"]
            .iter()
            .find_map(|p| message.split_once(p).and_then(|(_, r)| r.split_once('`')).map(|(k, _)| k.to_string()));
        let from_line = || -> Option<String> {
            let l = lines.get(line.checked_sub(1)?)?;
            let t = l.trim();
            if t.starts_with("[[") || t.starts_with('[') && t.ends_with(']') && !t.contains('=') {
                return Some(t.trim_matches(|c| c == '[' || c == ']').trim().to_string());
            }
            if self.format == ModelFormat::Json {
                let (i, _) = l.match_indices("\":").last()?;
                let k0 = l[..i].rfind('"')?;
                return Some(l[k0 + 1..i].to_string());
            }
            let (k, _) = t.split_once('=')?;
            Some(k.trim().trim_matches('"').to_string())
        };
        let key = from_msg.or_else(from_line).unwrap_or_default();
        // The TOML link block the line falls in.
        let mut field = key.clone();
        if self.format == ModelFormat::Toml && line > 0 {
            let headers: Vec<usize> = (0..lines.len().min(line)).filter(|&i| lines[i].trim() == "[[link]]").collect();
            if let Some(&h) = headers.last() {
                let name = lines[h + 1..].iter().take_while(|l| !l.trim_start().starts_with('[')).find_map(|l| {
                    l.trim()
                        .strip_prefix("name")
                        .and_then(|r| r.trim_start().strip_prefix('='))
                        .map(|v| v.trim().trim_matches(['"', '\'']).to_string())
                });
                let label = name.unwrap_or_else(|| headers.len().to_string());
                field = if key.is_empty() || key == "link" {
                    format!("link[{label}]")
                } else {
                    format!("link[{label}].{key}")
                };
            }
        }
        if field.is_empty() {
            field = "file".into();
        }
        self.err(line, cut(&field, MESSAGE_CHARS), cut(message.trim(), MESSAGE_CHARS))
    }

    /// The model of a parsed file: the header (name, base, tool), every link in SI units, then
    /// the free set; each error at the line and key it is about.
    fn build(&self, file: FileModel) -> Result<Model> {
        let si = ToSi { length: file.units.length, angle: file.units.angle };
        let frame6 = |key: &str, v: Option<[f64; 6]>| -> Result<[f64; 6]> {
            let v = v.unwrap_or([0.0; 6]);
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(self.err(self.top_line(key), key, format!("value {x} is not finite")));
            }
            Ok([si.length(v[0]), si.length(v[1]), si.length(v[2]), si.angle(v[3]), si.angle(v[4]), si.angle(v[5])])
        };
        let base = frame6("base", file.base)?;
        let tool = frame6("tool", file.tool)?;
        if file.name.trim().is_empty() {
            return Err(self.err(self.top_line("name"), "name", "the model name is empty"));
        }
        if file.links.is_empty() {
            return Err(self.err(0, "link", "the model has no links"));
        }
        let names: Vec<&str> = file.links.iter().map(|l| l.name.as_str()).collect();
        let starts = self.link_lines(&names);
        let mut links = Vec::with_capacity(file.links.len());
        // First link of each name: a map keeps the duplicate check linear in the number of links.
        let mut first: std::collections::HashMap<&str, usize> = std::collections::HashMap::with_capacity(names.len());
        for (k, fl) in file.links.iter().enumerate() {
            let block = LinkBlock { ctx: self, starts: &starts, k, fl, label: format!("link[{}]", fl.name), si };
            block.check_name(first.get(fl.name.as_str()).copied())?;
            first.entry(fl.name.as_str()).or_insert(k);
            block.check_fields()?;
            links.push(block.limits(block.geometry()?)?);
        }
        let model = Model::new(&file.name, base, links, tool).map_err(|e| self.err(0, "link", e.to_string()))?;
        self.free_set(model, &file.free)
    }

    /// The model with the file's free set (`free` patterns).
    fn free_set(&self, model: Model, free: &[String]) -> Result<Model> {
        let patterns: Vec<&str> = free.iter().map(String::as_str).collect();
        model.with_free_only(&patterns).map_err(|e| match e {
            Error::UnknownParameter(p) => {
                let mut some: Vec<&str> =
                    model.parameters().iter().take(LISTED_PARAMETERS).map(|p| p.name.as_str()).collect();
                if model.n_params() > LISTED_PARAMETERS {
                    some.push("…");
                }
                self.err(
                    self.top_line("free"),
                    "free",
                    format!("pattern `{p}` matches no parameter (parameters: {})", some.join(", ")),
                )
            }
            other => other,
        })
    }
}

/// The file's declared units, converted to SI.
#[derive(Clone, Copy)]
struct ToSi {
    length: LengthUnit,
    angle: AngleUnit,
}

impl ToSi {
    fn length(self, v: f64) -> f64 {
        match self.length {
            LengthUnit::M => v,
            LengthUnit::Mm => v / 1000.0,
        }
    }

    fn angle(self, v: f64) -> f64 {
        match self.angle {
            AngleUnit::Rad => v,
            AngleUnit::Deg => v * (PI / 180.0),
        }
    }

    /// A joint value (offset, limit): a length for a prismatic joint, an angle otherwise.
    fn joint(self, joint: JointType, v: f64) -> f64 {
        if joint == JointType::Prismatic { self.length(v) } else { self.angle(v) }
    }
}

/// One `[[link]]` block of the file being read, with what its errors need to point into the text.
struct LinkBlock<'a> {
    ctx: &'a Ctx<'a>,
    starts: &'a [Option<usize>],
    k: usize,
    fl: &'a FileLink,
    label: String,
    si: ToSi,
}

impl LinkBlock<'_> {
    /// An error about `key` of this link, at the key's line.
    fn bad(&self, key: &str, msg: String) -> Error {
        self.ctx.err(self.ctx.field_line(self.starts, self.k, key), format!("{}.{key}", self.label), msg)
    }

    fn missing(&self, key: &str) -> Error {
        let (n, conv) = (&self.fl.name, self.fl.convention.as_str());
        self.ctx.err(
            self.starts[self.k].unwrap_or(0),
            format!("{}.{key}", self.label),
            format!("link `{n}` ({conv}) is missing `{key}`"),
        )
    }

    /// A required number of this link's convention, finite.
    fn required(&self, key: &str, v: Option<f64>) -> Result<f64> {
        let v = v.ok_or_else(|| self.missing(key))?;
        if !v.is_finite() {
            return Err(self.bad(key, format!("value {v} is not finite")));
        }
        Ok(v)
    }

    /// A required 3-vector of this link's convention, finite.
    fn required3(&self, key: &str, v: Option<[f64; 3]>) -> Result<[f64; 3]> {
        let v = v.ok_or_else(|| self.missing(key))?;
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.bad(key, format!("value {x} is not finite")));
        }
        Ok(v)
    }

    /// The link name is usable in parameter names, not reserved and not used by an earlier link.
    /// `earlier` is the index of an earlier link with the same name, if any.
    fn check_name(&self, earlier: Option<usize>) -> Result<()> {
        let n = &self.fl.name;
        if n.is_empty() || n.contains(['.', '*']) || n.contains(char::is_whitespace) {
            return Err(self.bad("name", format!("link name `{n}` must be non-empty, without '.', '*' or spaces")));
        }
        if n == "base" || n == "tool" {
            return Err(self.bad("name", format!("`{n}` is reserved for the model's {n} frame")));
        }
        if let Some(j) = earlier {
            return Err(self.bad("name", format!("two links are named `{n}` (links {} and {})", j + 1, self.k + 1)));
        }
        Ok(())
    }

    /// Only the fields of the link's convention are given.
    fn check_fields(&self) -> Result<()> {
        let fl = self.fl;
        let allowed: &[&str] = match fl.convention {
            Convention::Dh => &["theta", "d", "a", "alpha"],
            Convention::Hayati => &["theta", "a", "alpha", "beta"],
            Convention::Frame => &["xyz", "rpy", "axis", "offset"],
        };
        let present = [
            ("theta", fl.theta.is_some()),
            ("d", fl.d.is_some()),
            ("a", fl.a.is_some()),
            ("alpha", fl.alpha.is_some()),
            ("beta", fl.beta.is_some()),
            ("xyz", fl.xyz.is_some()),
            ("rpy", fl.rpy.is_some()),
            ("axis", fl.axis.is_some()),
            ("offset", fl.offset.is_some()),
        ];
        for (key, there) in present {
            if there && !allowed.contains(&key) {
                let conv = fl.convention.as_str();
                return Err(self.bad(
                    key,
                    format!("`{key}` is not a field of a {conv} link (its fields are {})", allowed.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// The link's geometry in SI, by its convention.
    fn geometry(&self) -> Result<Link> {
        let (fl, si, n) = (self.fl, self.si, &self.fl.name);
        match fl.convention {
            Convention::Dh => Ok(Link::dh(
                n,
                fl.joint,
                si.angle(self.required("theta", fl.theta)?),
                si.length(self.required("d", fl.d)?),
                si.length(self.required("a", fl.a)?),
                si.angle(self.required("alpha", fl.alpha)?),
            )),
            Convention::Hayati => {
                if fl.joint != JointType::Revolute {
                    return Err(
                        self.bad("joint", format!("a hayati link must be revolute, `{n}` is {}", joint_str(fl.joint)))
                    );
                }
                Ok(Link::hayati(
                    n,
                    si.angle(self.required("theta", fl.theta)?),
                    si.length(self.required("a", fl.a)?),
                    si.angle(self.required("alpha", fl.alpha)?),
                    si.angle(self.required("beta", fl.beta)?),
                ))
            }
            Convention::Frame => self.frame_link(),
        }
    }

    /// A 6-parameter frame link: origin, roll-pitch-yaw, joint axis and joint offset.
    fn frame_link(&self) -> Result<Link> {
        let (fl, si, n) = (self.fl, self.si, &self.fl.name);
        let xyz = self.required3("xyz", fl.xyz)?;
        let rpy = self.required3("rpy", fl.rpy)?;
        let axis = if fl.joint == JointType::Fixed {
            if fl.offset.is_some() {
                return Err(self.bad("offset", format!("a fixed link has no joint offset; remove `offset` from `{n}`")));
            }
            match fl.axis {
                Some(_) => self.required3("axis", fl.axis)?,
                None => [0.0, 0.0, 1.0],
            }
        } else {
            let a = self.required3("axis", fl.axis)?;
            let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if norm.is_nan() || norm <= MIN_AXIS_LENGTH {
                return Err(self.bad("axis", format!("joint axis {a:?} has zero length")));
            }
            a
        };
        let offset = match fl.offset {
            None => 0.0,
            Some(_) => self.required("offset", fl.offset)?,
        };
        let mut link = Link::frame(
            n,
            fl.joint,
            [si.length(xyz[0]), si.length(xyz[1]), si.length(xyz[2])],
            [si.angle(rpy[0]), si.angle(rpy[1]), si.angle(rpy[2])],
            axis,
        );
        if let LinkGeometry::Frame { offset: o, .. } = &mut link.geometry {
            *o = si.joint(fl.joint, offset);
        }
        Ok(link)
    }

    /// `link` with the file's joint limits (SI; a NaN side is open), checked to be an interval.
    fn limits(&self, link: Link) -> Result<Link> {
        let (fl, n) = (self.fl, &self.fl.name);
        let Some([Bound(lo), Bound(hi)]) = fl.limits else { return Ok(link) };
        if fl.joint == JointType::Fixed {
            return Err(self.bad("limits", format!("a fixed link has no joint limits; remove `limits` from `{n}`")));
        }
        let lo = if lo.is_nan() { f64::NEG_INFINITY } else { lo };
        let hi = if hi.is_nan() { f64::INFINITY } else { hi };
        let (lo, hi) = (self.si.joint(fl.joint, lo), self.si.joint(fl.joint, hi));
        if lo > hi {
            return Err(self.bad("limits", format!("limits [{lo}, {hi}] (SI) are not an interval: lower > upper")));
        }
        Ok(if lo.is_finite() || hi.is_finite() { link.with_limits(lo, hi) } else { link })
    }
}
