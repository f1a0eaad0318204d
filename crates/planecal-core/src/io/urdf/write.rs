//! The calibrated URDF: the original text with the chain's `<origin>` tags replaced (at the
//! byte ranges roxmltree gives) and the tool frame added as a fixed joint.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use roxmltree::Node;
use urdf_rs::JointType as UrdfJoint;

use super::document::Doc;
use super::read::escape_attr;
use super::rpy::{rotation_to_rpy, rpy_to_rotation};
use super::{TOOL_LINK, joint_kind, kind_name, segment_names, urdf_from_str};
use crate::error::{Error, Result};
use crate::io::{read_text, write_atomic};
use crate::kinematics::Pose;
use crate::model::{JointType, LinkGeometry, Model};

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

/// The model's values by name (`model.value` searches the parameters, once per lookup, which
/// would make the export quadratic in the joints).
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
        if Some(seg.link.joint) != joint_kind(&joint.kind) {
            return Err(mismatch(format!(
                "link `{name}` is {:?}, the URDF joint is {}",
                seg.link.joint,
                kind_name(&joint.kind)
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
        edits.push(origin_edit(doc, el, &origin));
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
                && jt.kind == UrdfJoint::Fixed
                && link_names.contains(link.as_str());
            if ours {
                return Ok((origin_edit(doc, doc.joint_element(j), tool), link));
            }
            continue;
        }
        if link_names.contains(link.as_str()) || joint_names.contains(jname.as_str()) {
            continue;
        }
        return Ok((tool_block_edit(doc, model_name, tip_link, &link, &jname, tool)?, link));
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

/// The edit that sets the `<origin>` of joint element `el` to `pose` (replacing its `<origin>`,
/// or adding one on a line of its own after the start tag, which ends where the joint's first
/// child node begins: a joint always holds `<parent>` and `<child>`).
fn origin_edit(doc: &Doc, el: Node, pose: &Pose) -> Edit {
    let tag = origin_tag(pose);
    match doc.child(el, "origin") {
        Some(o) => (o.range().start, o.range().end, tag),
        None => {
            let open_end = el.first_child().map_or(el.range().end, |c| c.range().start);
            (open_end, open_end, format!("\n{}  {tag}", doc.indent(el)))
        }
    }
}

/// The edit that adds the fixed joint `joint` from `tip_link` to the new link `link` at `tool`,
/// on lines of its own before `</robot>`.
fn tool_block_edit(doc: &Doc, model_name: &str, tip_link: &str, link: &str, joint: &str, tool: &Pose) -> Result<Edit> {
    let text = doc.text;
    let close = text[..doc.root().range().end]
        .rfind("</")
        .ok_or_else(|| doc.err(0, "robot", "the <robot> element is empty".into()))?;
    let block = format!(
        "  <!-- planecal: tool frame of model `{}` -->\n  <joint name=\"{}\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    {}\n  </joint>\n  <link name=\"{}\"/>\n",
        escape_attr(model_name).replace("--", "- -"),
        escape_attr(joint),
        escape_attr(tip_link),
        escape_attr(link),
        origin_tag(tool),
        escape_attr(link),
    );
    let line_start = text[..close].rfind('\n').map_or(0, |p| p + 1);
    Ok(if text[line_start..close].trim().is_empty() {
        (line_start, line_start, block)
    } else {
        (close, close, format!("\n{block}"))
    })
}
