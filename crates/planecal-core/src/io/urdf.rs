//! URDF import and export.
//!
//! **Import** ([`load_urdf`], [`urdf_from_str`]) walks the joint tree from the tip link up to the
//! base link and turns every joint of that chain into a [`LinkGeometry::Frame`] link named after
//! the joint (`.`, `*` and whitespace replaced by `_`; a joint called `base` or `tool` becomes
//! `base_joint`/`tool_joint`, repeated names get `_2`, `_3`, …). URDF origin semantics
//! `T(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll)` followed by the joint motion are exactly those of
//! `Frame`. The model's base frame is the identity (the base link is the reference frame), the
//! tool frame is `[tool_point, 0, 0, 0]` in the tip link, and only the joint offsets
//! (`<joint>.offset` of moving joints) are free.
//!
//! Rejected with an [`Error::Input`] naming the file, the line and the element: xacro files,
//! mimic, floating, planar and spherical joints in the chain, unknown base or tip links, a tip
//! that is not below the base, zero or non-finite axes and origins, and inverted limits.
//! Malformed elements anywhere in the file are refused at their line (module `io::urdf_read`: the reader
//! and why it is not urdf-rs). A `<limit>` without `velocity` is accepted (URDF 1.2 makes it
//! optional; planecal never uses velocities). A revolute or prismatic `<limit>` that gives
//! neither `lower` nor `upper` (or no `<limit>` at all) means an unlimited joint.
//!
//! **Export** ([`export_urdf`]) rewrites the original text: only the `<origin>` tags of the
//! chain's joints change (every other byte, comments and unknown tags included, is kept), and a
//! fixed joint `planecal_tool_joint` with the link [`TOOL_LINK`] is added at the tool frame.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::urdf_read::{self, JointKind, Robot};
use super::xml_scan::{self, Element};
use super::{LineIndex, MIN_AXIS_LENGTH, echo, input_err, read_text, write_atomic};
use crate::error::{Error, Result};
use crate::kinematics::Pose;
use crate::model::{JointType, Link, LinkGeometry, Model};

/// Name of the link [`export_urdf`] adds at the tool frame (its joint is `planecal_tool_joint`).
pub const TOOL_LINK: &str = "planecal_tool";

/// Loads the chain `base_link → tip_link` of a URDF file as a kinematic model whose measured
/// point is `tool_point` (m, in the tip link's frame). See the [module docs](self).
pub fn load_urdf(path: &Path, base_link: &str, tip_link: &str, tool_point: [f64; 3]) -> Result<Model> {
    let text = read_text(path)?;
    urdf_from_str(&text, path, base_link, tip_link, tool_point)
}

/// [`load_urdf`] from text; `source` names the text in error messages.
pub fn urdf_from_str(
    text: &str,
    source: impl AsRef<Path>,
    base_link: &str,
    tip_link: &str,
    tool_point: [f64; 3],
) -> Result<Model> {
    let doc = Doc::parse(text, source.as_ref())?;
    let chain = doc.chain(base_link, tip_link)?;
    let names = segment_names(&chain.iter().map(|&j| doc.robot.joints[j].name.as_str()).collect::<Vec<_>>());
    let mut links = Vec::with_capacity(chain.len());
    for (&j, name) in chain.iter().zip(&names) {
        links.push(doc.link_of(j, name)?);
    }
    for (k, v) in tool_point.iter().enumerate() {
        if !v.is_finite() {
            return Err(doc.err(0, "tool_point", format!("component {k} of the tool point is not finite ({v})")));
        }
    }
    let name = if doc.robot.name.trim().is_empty() { "urdf" } else { doc.robot.name.as_str() };
    let tool = [tool_point[0], tool_point[1], tool_point[2], 0.0, 0.0, 0.0];
    let model = Model::new(name, [0.0; 6], links, tool).map_err(|e| doc.err(0, "model", e.to_string()))?;
    model.with_free(&["*.offset"], true)
}

/// Writes a URDF whose chain `base_link → tip_link` carries the model's current (calibrated)
/// values, starting from `original_text` (the URDF the model was loaded from).
///
/// For each chain joint the new origin is `T(xyz) · R(rpy) · M(axis, offset)` with the model's
/// `<joint>.x … .roll` and `.offset` (`M` a rotation about the axis for revolute joints, a
/// translation along it for prismatic ones), re-expressed as `xyz` + `rpy`; the joint readings
/// keep their meaning. A non-identity base frame is folded into the first chain joint's origin
/// (exact, since the base link is the reference frame). The tool frame becomes the fixed joint
/// `planecal_tool_joint` from the tip link to the new link [`TOOL_LINK`] (updated in place when
/// the file already has it; names get a `_2`, `_3`, … suffix on a clash).
///
/// Everything else in the file is kept byte for byte. The result is parsed back and its forward
/// kinematics compared with the model's before it is returned. Fails with [`Error::Input`] when
/// the model's links are not this chain's joints.
pub fn export_urdf(
    model: &Model,
    original_text: &str,
    source: impl AsRef<Path>,
    base_link: &str,
    tip_link: &str,
) -> Result<String> {
    let source = source.as_ref();
    let doc = Doc::parse(original_text, source)?;
    let chain = doc.chain(base_link, tip_link)?;
    let values = ModelValues::of(model);
    let base = values.frame("base")?;
    let tool = values.frame("tool")?;
    let mut edits = chain_edits(&doc, &chain, model, &values, base)?;
    let (tool_edit, tool_link) = tool_edit(&doc, &chain, model.name(), tip_link, &tool)?;
    edits.push(tool_edit);
    let out = splice(original_text, edits);
    check_export(model, &out, source, base_link, tip_link, &tool_link, &tool)?;
    Ok(out)
}

/// A replacement of `text[start..end]` (an insertion when `start == end`).
type Edit = (usize, usize, String);

/// The model's values by name (`model.value` searches the parameters, once per lookup: a
/// 20 000-joint export was quadratic with it).
struct ModelValues<'m>(HashMap<&'m str, f64>);

impl<'m> ModelValues<'m> {
    fn of(model: &'m Model) -> Self {
        ModelValues(model.parameters().iter().map(|p| (p.name.as_str(), p.value)).collect())
    }

    fn get(&self, name: &str, field: &str) -> Result<f64> {
        let key = format!("{name}.{field}");
        self.0.get(key.as_str()).copied().ok_or(Error::UnknownParameter(key))
    }

    /// `T(x, y, z) · R(roll, pitch, yaw)` of the frame or frame link `name`.
    fn frame(&self, name: &str) -> Result<Pose> {
        let v = |field: &str| self.get(name, field);
        Ok(origin_pose([v("x")?, v("y")?, v("z")?], [v("roll")?, v("pitch")?, v("yaw")?]))
    }
}

/// The new `<origin>` of every chain joint: the model link's frame followed by its joint offset
/// (`M(axis, offset)`, so the readings keep their meaning), the base frame folded into the first.
fn chain_edits(doc: &Doc, chain: &[usize], model: &Model, values: &ModelValues, base: Pose) -> Result<Vec<Edit>> {
    let names = segment_names(&chain.iter().map(|&j| doc.robot.joints[j].name.as_str()).collect::<Vec<_>>());
    let segments = model.segments();
    let inner = &segments[1..segments.len() - 1];
    if inner.len() != chain.len() {
        let (first, last) = (&doc.robot.joints[chain[0]].parent, &doc.robot.joints[chain[chain.len() - 1]].child);
        let message = format!(
            "model `{}` has {} links but the URDF chain `{first}` → `{last}` has {} joints",
            model.name(),
            inner.len(),
            chain.len()
        );
        return Err(doc.err(0, "model", message));
    }
    let mut edits = Vec::with_capacity(chain.len());
    for (k, ((&j, name), seg)) in chain.iter().zip(&names).zip(inner).enumerate() {
        let joint = &doc.robot.joints[j];
        let el = doc.joint_element(j);
        let field = format!("joint `{}`", joint.name);
        let mismatch = |what: String| {
            doc.err(doc.line(el), &field, format!("model `{}` does not match this URDF: {what}", model.name()))
        };
        if seg.name != *name {
            return Err(mismatch(format!("its link {} is `{}`, expected `{name}`", k + 1, seg.name)));
        }
        let LinkGeometry::Frame { axis, .. } = seg.link.geometry else {
            return Err(mismatch(format!("link `{name}` is not a URDF-style frame link")));
        };
        if Some(seg.link.joint) != joint_kind(joint.kind) {
            return Err(mismatch(format!(
                "link `{name}` is {:?}, the URDF joint is {}",
                seg.link.joint,
                joint.kind.as_str()
            )));
        }
        let mut origin = values.frame(name)?;
        if seg.link.joint != JointType::Fixed {
            let (a, u) = (Vector3::from(axis), Vector3::from(joint.axis));
            if !(a.norm() > 0.0 && u.norm() > 0.0 && (a.normalize() - u.normalize()).norm() < SAME_AXIS) {
                return Err(mismatch(format!("axis of `{name}` is {axis:?}, the URDF axis is {:?}", joint.axis)));
            }
            origin = origin.compose(&joint_motion(seg.link.joint, Unit::new_normalize(a), values.get(name, "offset")?));
        }
        if k == 0 {
            origin = base.compose(&origin);
        }
        edits.push(doc.origin_edit(el, &origin));
    }
    Ok(edits)
}

/// Largest distance between the unit axes of the model link and the URDF joint that still
/// counts as the same axis: both come from the same file, so only rounding separates them.
const SAME_AXIS: f64 = 1e-9;

/// The joint motion `M(axis, offset)`: a rotation about the axis (revolute), a translation
/// along it (prismatic).
fn joint_motion(joint: JointType, axis: Unit<Vector3<f64>>, offset: f64) -> Pose {
    if joint == JointType::Revolute {
        Pose { rotation: Rotation3::from_axis_angle(&axis, offset).into_inner(), translation: Vector3::zeros() }
    } else {
        Pose { rotation: Matrix3::identity(), translation: axis.into_inner() * offset }
    }
}

/// The tool frame as the fixed joint `<TOOL_LINK>_joint` from the tip: a previous export's
/// joint updated in place, else a new joint and link (named with `_2`, `_3`, … on a clash).
/// Returns the edit and the tool link's name.
fn tool_edit(doc: &Doc, chain: &[usize], model_name: &str, tip_link: &str, tool: &Pose) -> Result<(Edit, String)> {
    let joint_names: HashSet<&str> = doc.robot.joints.iter().map(|j| j.name.as_str()).collect();
    let link_names: HashSet<&str> = doc.robot.links.iter().map(String::as_str).collect();
    for k in 1.. {
        let link = if k == 1 { TOOL_LINK.to_string() } else { format!("{TOOL_LINK}_{k}") };
        let jname = format!("{link}_joint");
        if let Some(j) = doc.robot.joints.iter().position(|j| j.name == jname) {
            let jt = &doc.robot.joints[j];
            let ours = !chain.contains(&j)
                && jt.parent == tip_link
                && jt.child == link
                && jt.kind == JointKind::Fixed
                && link_names.contains(link.as_str());
            if ours {
                return Ok((doc.origin_edit(doc.joint_element(j), tool), link));
            }
            continue;
        }
        if link_names.contains(link.as_str()) || joint_names.contains(jname.as_str()) {
            continue;
        }
        return Ok((doc.tool_block_edit(model_name, tip_link, &link, &jname, tool)?, link));
    }
    unreachable!("a free tool link name exists among infinitely many")
}

/// `text` with the `edits` applied, in one pass (replacing in place from the end would copy
/// the tail once per edit).
fn splice(text: &str, mut edits: Vec<Edit>) -> String {
    edits.sort_by_key(|e| e.0);
    let mut out = String::with_capacity(text.len() + edits.iter().map(|e| e.2.len()).sum::<usize>());
    let mut at = 0;
    for (start, end, piece) in edits {
        out.push_str(&text[at..start]);
        out.push_str(&piece);
        at = end;
    }
    out.push_str(&text[at..]);
    out
}

/// Relative distance (to `1 + |tool|`) within which the exported chain must reproduce the
/// model's tool: a few roundings of the origins' `xyz`/`rpy` per joint, far below any
/// calibration effect.
const EXPORT_TOLERANCE: f64 = 1e-9;

/// Configurations at which [`check_export`] compares the exported URDF with the model.
const CHECK_CONFIGURATIONS: usize = 4;

/// The exported text, loaded back (to the tip with the tool point, and to the tool link), must
/// give the model's tool position at a few configurations.
fn check_export(
    model: &Model,
    out: &str,
    source: &Path,
    base_link: &str,
    tip_link: &str,
    tool_link: &str,
    tool: &Pose,
) -> Result<()> {
    let t = tool.translation;
    let reload = |tip: &str, point: [f64; 3]| {
        urdf_from_str(out, source, base_link, tip, point)
            .map_err(|e| Error::Numerical(format!("the exported URDF does not load back: {e}")))
    };
    let back = reload(tip_link, [t.x, t.y, t.z])?;
    let back_tool = reload(tool_link, [0.0; 3])?;
    let n = model.n_joints();
    for k in 0..CHECK_CONFIGURATIONS {
        let q: Vec<f64> = (0..n).map(|j| 0.7 * ((1.3 + j as f64) * (k as f64 + 0.4)).sin()).collect();
        let want = crate::kinematics::tool_pose(model, model.values(), &q)?;
        let scale = 1.0 + want.translation.norm();
        for got in [
            crate::kinematics::tool_pose(&back, back.values(), &q)?.translation,
            crate::kinematics::tool_pose(&back_tool, back_tool.values(), &q)?.translation,
        ] {
            let err = (got - want.translation).norm();
            if err.is_nan() || err > EXPORT_TOLERANCE * scale {
                return Err(Error::Numerical(format!("the exported URDF reproduces the model only to {err:e} m")));
            }
        }
    }
    Ok(())
}

/// Reads the URDF at `urdf_path`, writes [`export_urdf`]'s result to `out_path` atomically.
pub fn export_urdf_file(
    model: &Model,
    urdf_path: &Path,
    base_link: &str,
    tip_link: &str,
    out_path: &Path,
) -> Result<()> {
    let text = read_text(urdf_path)?;
    let out = export_urdf(model, &text, urdf_path, base_link, tip_link)?;
    write_atomic(out_path, out)
}

/// `Rz(yaw) · Ry(pitch) · Rx(roll)` (the URDF convention), from `[roll, pitch, yaw]`.
pub fn rpy_to_rotation(rpy: [f64; 3]) -> Matrix3<f64> {
    let [r, p, y] = rpy;
    (Rotation3::from_axis_angle(&Vector3::z_axis(), y)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), p)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r))
    .into_inner()
}

/// `[roll, pitch, yaw]` with `R = Rz(yaw) · Ry(pitch) · Rx(roll)`, pitch in `[-π/2, π/2]`.
///
/// Robust at and near gimbal lock (pitch = ±π/2): yaw is taken first, then pitch and roll are
/// read off `Rz(yaw)ᵀ · R`, so the angles always reproduce `R` to rounding, even where they are
/// not unique (at gimbal lock roll + yaw or roll − yaw is what matters; yaw = 0 is chosen when
/// undetermined).
pub fn rotation_to_rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let (sy, cy) = yaw.sin_cos();
    // M = Rz(-yaw) · R = Ry(pitch) · Rx(roll): M10 = 0, M00 = |cos pitch|.
    let m00 = cy * r[(0, 0)] + sy * r[(1, 0)];
    let m11 = -sy * r[(0, 1)] + cy * r[(1, 1)];
    let m12 = -sy * r[(0, 2)] + cy * r[(1, 2)];
    let pitch = (-r[(2, 0)]).atan2(m00);
    let roll = (-m12).atan2(m11);
    [roll, pitch, yaw]
}

fn origin_pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose { rotation: rpy_to_rotation(rpy), translation: Vector3::from(xyz) }
}

fn origin_tag(pose: &Pose) -> String {
    let t = pose.translation;
    let [r, p, y] = rotation_to_rpy(&pose.rotation);
    format!("<origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/>", t.x, t.y, t.z, clean(r), clean(p), clean(y))
}

/// Turns `-0.0` into `0.0` for tidier files (exactly the same rotation).
fn clean(v: f64) -> f64 {
    if v == 0.0 { 0.0 } else { v }
}

/// Model joint type of a URDF joint type; `None` for the types planecal cannot model.
fn joint_kind(t: JointKind) -> Option<JointType> {
    match t {
        JointKind::Revolute | JointKind::Continuous => Some(JointType::Revolute),
        JointKind::Prismatic => Some(JointType::Prismatic),
        JointKind::Fixed => Some(JointType::Fixed),
        JointKind::Floating | JointKind::Planar | JointKind::Spherical => None,
    }
}

/// Model link names for URDF joint names: `.`, `*` and whitespace become `_`, `base`/`tool`
/// get a `_joint` suffix (those names are the model's own frames), repeats get `_2`, `_3`, ….
fn segment_names(joints: &[&str]) -> Vec<String> {
    let mut used: HashSet<String> = ["base".to_string(), "tool".to_string()].into_iter().collect();
    joints
        .iter()
        .map(|n| {
            let mut s: String =
                n.chars().map(|c| if c == '.' || c == '*' || c.is_whitespace() { '_' } else { c }).collect();
            if s.is_empty() {
                s = "joint".into();
            }
            if s == "base" || s == "tool" {
                s.push_str("_joint");
            }
            let mut cand = s.clone();
            let mut k = 2;
            while used.contains(&cand) {
                cand = format!("{s}_{k}");
                k += 1;
            }
            used.insert(cand.clone());
            cand
        })
        .collect()
}

/// The field of a problem `inner` (`<limit> upper`) at element `el`, led by the top-level
/// joint or link it is in, by name: `joint `j2` <limit> upper`.
fn located_field(elements: &[Element], el: &Element, inner: &str) -> String {
    let mut top = el;
    while let (true, Some(p)) = (top.depth > 1, top.parent) {
        top = &elements[p];
    }
    let Some(name) = top.attr("name").filter(|_| top.depth == 1 && (top.name == "joint" || top.name == "link")) else {
        return inner.to_string();
    };
    let named = format!("{} `{}`", top.name, echo(name));
    if top.index != el.index {
        return format!("{named} {inner}");
    }
    match inner.strip_prefix(&format!("<{}>", el.name)) {
        Some(rest) => format!("{named}{rest}"),
        None => inner.to_string(),
    }
}

/// Links named in the message for an unknown base or tip link: enough to spot a typo, few
/// enough for a robot of thousands of links.
const LISTED_LINKS: usize = 30;

/// A parsed URDF: the robot read from the scanned elements of the original text.
struct Doc<'t> {
    text: &'t str,
    source: PathBuf,
    elements: Vec<Element>,
    robot: Robot,
    /// For each element, the indices of its child elements (every lookup is then local: a scan
    /// of all elements per joint made loading quadratic in the joints).
    children: Vec<Vec<usize>>,
    lines: LineIndex,
}

/// What a URDF with xacro in it gets told.
const XACRO: &str = "xacro is not supported: run `xacro` first (`xacro robot.urdf.xacro > robot.urdf`)";

impl<'t> Doc<'t> {
    fn parse(text: &'t str, source: &Path) -> Result<Self> {
        let lines = LineIndex::new(text);
        let err = |offset: usize, field: &str, message: String| input_err(source, lines.line(offset), field, message);
        let elements = xml_scan::scan(text).map_err(|(offset, msg)| {
            if text.contains("${") || text.contains("<xacro:") {
                return err(offset, "xacro", XACRO.into());
            }
            err(offset, "xml", format!("not well-formed XML: {msg}"))
        })?;
        for el in &elements {
            if el.name.starts_with("xacro:") {
                return Err(err(el.start, &format!("<{}>", el.name), XACRO.into()));
            }
            if let Some((k, v)) = el.attrs.iter().find(|(_, v)| v.contains("${") || v.contains("$(")) {
                return Err(err(el.start, &format!("<{}> {k}", el.name), format!("`{}`: {XACRO}", echo(v))));
            }
        }
        match elements.first() {
            Some(root) if root.name == "robot" => {}
            Some(root) => {
                return Err(err(
                    root.start,
                    &format!("<{}>", root.name),
                    "the root element of a URDF must be <robot>".into(),
                ));
            }
            None => return Err(input_err(source, 0, "robot", "no <robot> element: this is not a URDF")),
        }
        if let Some(at) = text.find("${") {
            return Err(err(at, "xacro", XACRO.into()));
        }
        let mut children = vec![Vec::new(); elements.len()];
        for e in &elements {
            if let Some(p) = e.parent {
                children[p].push(e.index);
            }
        }
        let robot = urdf_read::read(&elements, &children).map_err(|(i, field, message)| {
            let el = &elements[i];
            err(el.start, &located_field(&elements, el, &field), message)
        })?;
        Ok(Doc { text, source: source.to_path_buf(), elements, robot, children, lines })
    }

    fn err(&self, line: usize, field: &str, message: String) -> Error {
        Error::Input { path: self.source.clone(), line, field: field.to_string(), message }
    }

    fn line(&self, el: &Element) -> usize {
        self.lines.line(el.start)
    }

    fn joint_element(&self, j: usize) -> &Element {
        &self.elements[self.robot.joints[j].element]
    }

    fn joint_line(&self, j: usize) -> usize {
        self.line(self.joint_element(j))
    }

    /// The edit that sets the `<origin>` of joint element `el` to `pose` (replacing its
    /// `<origin>`, or adding one on a line of its own after the start tag).
    fn origin_edit(&self, el: &Element, pose: &Pose) -> Edit {
        let tag = origin_tag(pose);
        match self.child(el, "origin") {
            Some(o) => (o.start, o.end, tag),
            None => (el.open_end, el.open_end, format!("\n{}  {tag}", self.indent(el))),
        }
    }

    /// The edit that adds the fixed joint `joint` from `tip_link` to the new link `link` at
    /// `tool`, on lines of its own before `</robot>`.
    fn tool_block_edit(&self, model_name: &str, tip_link: &str, link: &str, joint: &str, tool: &Pose) -> Result<Edit> {
        let root = &self.elements[0];
        let close = self.text[..root.end]
            .rfind("</")
            .ok_or_else(|| self.err(0, "robot", "the <robot> element is empty".into()))?;
        let block = format!(
            "  <!-- planecal: tool frame of model `{}` -->\n  <joint name=\"{}\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    {}\n  </joint>\n  <link name=\"{}\"/>\n",
            xml_scan::escape_attr(model_name).replace("--", "- -"),
            xml_scan::escape_attr(joint),
            xml_scan::escape_attr(tip_link),
            xml_scan::escape_attr(link),
            origin_tag(tool),
            xml_scan::escape_attr(link),
        );
        let line_start = self.text[..close].rfind('\n').map_or(0, |p| p + 1);
        Ok(if self.text[line_start..close].trim().is_empty() {
            (line_start, line_start, block)
        } else {
            (close, close, format!("\n{block}"))
        })
    }

    /// First child element called `name` of `el`.
    fn child(&self, el: &Element, name: &str) -> Option<&Element> {
        self.children[el.index].iter().map(|&c| &self.elements[c]).find(|e| e.name == name)
    }

    /// Leading whitespace of the line `el` starts on.
    fn indent(&self, el: &Element) -> &str {
        let line_start = self.text[..el.start].rfind('\n').map_or(0, |p| p + 1);
        let line = &self.text[line_start..el.start];
        &line[..line.len() - line.trim_start().len()]
    }

    fn link_line(&self, name: &str) -> usize {
        self.elements
            .iter()
            .find(|e| e.depth == 1 && e.name == "link" && e.attr("name") == Some(name))
            .map_or(0, |e| self.line(e))
    }

    /// Joint indices of the chain from `base` down to `tip`, checked for what planecal supports.
    fn chain(&self, base: &str, tip: &str) -> Result<Vec<usize>> {
        let links: Vec<&str> = self.robot.links.iter().map(String::as_str).collect();
        let listing = || {
            let mut s = links.iter().take(LISTED_LINKS).map(|l| format!("`{l}`")).collect::<Vec<_>>().join(", ");
            if links.len() > LISTED_LINKS {
                s.push_str(", …");
            }
            s
        };
        for (field, name) in [("base_link", base), ("tip_link", tip)] {
            if !links.contains(&name) {
                return Err(self.err(0, field, format!("link `{name}` does not exist; the links are {}", listing())));
            }
        }
        if base == tip {
            return Err(self.err(
                self.link_line(tip),
                "tip_link",
                format!("base and tip are the same link `{base}`: the chain has no joint"),
            ));
        }
        let chain = self.path_down(base, tip)?;
        self.check_supported(&chain)?;
        if chain.iter().all(|&j| self.robot.joints[j].kind == JointKind::Fixed) {
            return Err(self.err(
                self.link_line(tip),
                "tip_link",
                format!("the chain from `{base}` to `{tip}` has no moving joint"),
            ));
        }
        Ok(chain)
    }

    /// The joints from `base` down to `tip`, found by walking up from the tip (each link has
    /// one parent joint in a tree); the error says why there is no such path.
    fn path_down(&self, base: &str, tip: &str) -> Result<Vec<usize>> {
        let mut parents: HashMap<&str, Vec<usize>> = HashMap::new();
        for (j, joint) in self.robot.joints.iter().enumerate() {
            parents.entry(joint.child.as_str()).or_default().push(j);
        }
        let walk_up = |from: &'_ str, to: &str| -> std::result::Result<Vec<usize>, (String, Vec<usize>)> {
            let mut path = vec![];
            let mut cur = from.to_string();
            while cur != to {
                match parents.get(cur.as_str()).map(Vec::as_slice) {
                    None | Some([]) => return Err((cur, path)),
                    Some([j]) => {
                        if path.len() > self.robot.joints.len() {
                            return Err((cur, path));
                        }
                        path.push(*j);
                        cur = self.robot.joints[*j].parent.clone();
                    }
                    Some(many) => return Err((cur, many.to_vec())),
                }
            }
            path.reverse();
            Ok(path)
        };
        let chain = match walk_up(tip, base) {
            Ok(c) => c,
            Err((cur, js)) => {
                if let Some(true) = parents.get(cur.as_str()).map(|v| v.len() > 1) {
                    let names: Vec<_> = js.iter().map(|&j| format!("`{}`", self.robot.joints[j].name)).collect();
                    return Err(self.err(
                        self.joint_line(js[1]),
                        "joint tree",
                        format!(
                            "link `{cur}` is the child of several joints ({}): the URDF is not a tree",
                            names.join(", ")
                        ),
                    ));
                }
                if js.len() > self.robot.joints.len() {
                    return Err(self.err(0, "joint tree", format!("the joints above link `{tip}` form a cycle")));
                }
                let ends = if cur == tip {
                    format!("`{tip}` is a root link")
                } else {
                    format!("walking up from `{tip}` ends at the root `{cur}`")
                };
                let hint = if walk_up(base, tip).is_ok() {
                    format!(" (it is the other way round: `{base}` is below `{tip}`; swap them)")
                } else {
                    String::new()
                };
                return Err(self.err(
                    self.link_line(tip),
                    "tip_link",
                    format!("base `{base}` and tip `{tip}` do not form a chain: `{tip}` is not a descendant of `{base}` ({ends}){hint}"),
                ));
            }
        };
        Ok(chain)
    }

    /// Refuses chain joints planecal cannot model (mimic, floating, planar, spherical) and two
    /// joints of one name.
    fn check_supported(&self, chain: &[usize]) -> Result<()> {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for &j in chain {
            let joint = &self.robot.joints[j];
            let field = format!("joint `{}`", joint.name);
            let el = self.joint_element(j);
            if let Some(mimic) = self.child(el, "mimic") {
                return Err(self.err(
                    self.line(mimic),
                    &field,
                    format!(
                        "joint `{}` mimics joint `{}`: mimic joints are not supported in the calibrated chain (give it its own reading or end the chain before it)",
                        joint.name,
                        mimic.attr("joint").unwrap_or("?")
                    ),
                ));
            }
            if joint_kind(joint.kind).is_none() {
                return Err(self.err(
                    self.joint_line(j),
                    &field,
                    format!(
                        "joint `{}` is {}: only revolute, continuous, prismatic and fixed joints are supported in the chain",
                        joint.name,
                        joint.kind.as_str()
                    ),
                ));
            }
            if let Some(prev) = seen.insert(joint.name.as_str(), j) {
                return Err(self.err(
                    self.joint_line(j),
                    &field,
                    format!(
                        "two joints are named `{}` (lines {} and {})",
                        joint.name,
                        self.joint_line(prev),
                        self.joint_line(j)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The model link of chain joint `j`, named `name`.
    fn link_of(&self, j: usize, name: &str) -> Result<Link> {
        let joint = &self.robot.joints[j];
        let field = format!("joint `{}`", joint.name);
        let el = self.joint_element(j);
        let line_of = |child: &str| self.child(el, child).map_or(self.joint_line(j), |c| self.line(c));
        let kind = joint_kind(joint.kind).expect("checked by chain()");
        let (xyz, rpy) = (joint.xyz, joint.rpy);
        if xyz.iter().chain(&rpy).any(|v| !v.is_finite()) {
            return Err(self.err(line_of("origin"), &field, format!("origin xyz {xyz:?} rpy {rpy:?} is not finite")));
        }
        let axis = joint.axis;
        if kind != JointType::Fixed {
            let n = Vector3::from(axis).norm();
            if !(n.is_finite() && n > MIN_AXIS_LENGTH) {
                return Err(self.err(
                    line_of("axis"),
                    &field,
                    format!("joint axis {axis:?} has zero length or is not finite"),
                ));
            }
        }
        let mut link = Link::frame(name, kind, xyz, rpy, axis);
        let limit_el = self.child(el, "limit");
        let limited = matches!(joint.kind, JointKind::Revolute | JointKind::Prismatic);
        if let Some(le) = limit_el.filter(|le| limited && (le.attr("lower").is_some() || le.attr("upper").is_some())) {
            let (lo, hi) = (joint.lower, joint.upper);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(self.err(
                    self.line(le),
                    &format!("{field} <limit>"),
                    format!("limits lower={lo} upper={hi} are not an interval"),
                ));
            }
            if lo.is_finite() || hi.is_finite() {
                link = link.with_limits(lo, hi);
            }
        }
        Ok(link)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
        (a - b).abs().max() <= tol
    }

    #[test]
    fn rpy_round_trip_including_gimbal_lock() {
        use std::f64::consts::{FRAC_PI_2, PI};
        let angles = [-3.1, -2.0, -0.7, -1e-9, 0.0, 1e-9, 0.4, 1.5, 2.9, PI];
        let pitches =
            [-FRAC_PI_2, -FRAC_PI_2 + 1e-7, -1.2, -1e-12, 0.0, 0.3, FRAC_PI_2 - 1e-9, FRAC_PI_2 - 1e-13, FRAC_PI_2];
        for r in angles {
            for p in pitches {
                for y in angles {
                    let m = rpy_to_rotation([r, p, y]);
                    let rpy = rotation_to_rpy(&m);
                    assert!(close(&rpy_to_rotation(rpy), &m, 4e-16 * 8.0), "{r} {p} {y} -> {rpy:?}");
                    assert!(rpy[1].abs() <= FRAC_PI_2);
                    if p.abs() < 1.5 && r.abs() < 3.0 && y.abs() < 3.0 {
                        assert!((rpy[0] - r).abs() < 1e-12 && (rpy[1] - p).abs() < 1e-12 && (rpy[2] - y).abs() < 1e-12);
                    }
                }
            }
        }
        // Products of rotations that land exactly on gimbal lock.
        let m =
            rpy_to_rotation([0.0, FRAC_PI_2, 0.0]) * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3).into_inner();
        assert!(close(&rpy_to_rotation(rotation_to_rpy(&m)), &m, 1e-15));
    }

    #[test]
    fn names_are_sanitized_and_unique() {
        let n = segment_names(&["a.b", "a_b", "tool", "x y*z", "base", ""]);
        assert_eq!(n, ["a_b", "a_b_2", "tool_joint", "x_y_z", "base_joint", "joint"]);
    }
}
