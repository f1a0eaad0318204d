//! A parsed URDF: the roxmltree document of the original text (positions for messages and
//! the export's byte ranges), checked by [`super::rules`], and the robot urdf-rs read from it;
//! the chain between two links, checked for what planecal can model.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use roxmltree::{Node, NodeId};
use urdf_rs::JointType as UrdfJoint;

use super::read::{self, Robot};
use super::{joint_kind, kind_name, rules};
use crate::error::{Error, Result};
use crate::io::{LineIndex, MESSAGE_CHARS, MIN_AXIS_LENGTH, cut, echo, input_err};
use crate::model::{JointType, Link};

/// The field of a problem `inner` (`<limit> upper`) at element `el`, led by the top-level
/// joint or link it is in, by name: `joint `j2` <limit> upper`.
fn located_field(el: Node, inner: &str) -> String {
    let Some(top) = el
        .ancestors()
        .filter(Node::is_element)
        .find(|a| a.parent_element().is_some_and(|p| p.parent_element().is_none()))
    else {
        return inner.to_string();
    };
    let top_tag = top.tag_name().name();
    let Some(name) = top.attribute("name").filter(|_| top_tag == "joint" || top_tag == "link") else {
        return inner.to_string();
    };
    let named = format!("{top_tag} `{}`", echo(name));
    if top.id() != el.id() {
        return format!("{named} {inner}");
    }
    match inner.strip_prefix(&format!("<{}>", el.tag_name().name())) {
        Some(rest) => format!("{named}{rest}"),
        None => inner.to_string(),
    }
}

/// Links named in the message for an unknown base or tip link: enough to spot a typo, few
/// enough for a robot of thousands of links.
const LISTED_LINKS: usize = 30;

/// A parsed URDF.
pub(super) struct Doc<'t> {
    pub(super) text: &'t str,
    source: PathBuf,
    xml: roxmltree::Document<'t>,
    pub(super) robot: Robot,
    lines: LineIndex,
}

/// What a URDF with xacro in it gets told.
const XACRO: &str = "xacro is not supported: run `xacro` first (`xacro robot.urdf.xacro > robot.urdf`)";

/// Whether namespace `uri` is xacro's (`http://www.ros.org/wiki/xacro` and its spellings).
fn is_xacro_namespace(uri: &str) -> bool {
    uri.to_ascii_lowercase().contains("xacro")
}

impl<'t> Doc<'t> {
    pub(super) fn parse(text: &'t str, source: &Path) -> Result<Self> {
        let lines = LineIndex::new(text);
        let err = |offset: usize, field: &str, message: String| input_err(source, lines.line(offset), field, message);
        let options = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
        let xml = roxmltree::Document::parse_with_options(text, options).map_err(|e| {
            let line = e.pos().row as usize;
            match &e {
                roxmltree::Error::NoRootNode => input_err(source, 0, "robot", "no <robot> element: this is not a URDF"),
                roxmltree::Error::UnknownNamespace(prefix, _) if prefix == "xacro" => {
                    input_err(source, line, "xacro", XACRO)
                }
                roxmltree::Error::UnexpectedCloseTag(open, close, _) => input_err(
                    source,
                    line,
                    "xml",
                    format!("not well-formed XML: end tag </{}> does not match <{}>", echo(close), echo(open)),
                ),
                _ => input_err(
                    source,
                    line,
                    "xml",
                    format!("not well-formed XML: {}", cut(&e.to_string(), MESSAGE_CHARS)),
                ),
            }
        })?;
        let root = xml.root_element();
        for el in root.descendants().filter(Node::is_element) {
            let start = el.range().start;
            if el.tag_name().namespace().is_some_and(is_xacro_namespace) {
                let field = format!("<xacro:{}>", el.tag_name().name());
                return Err(err(start, &field, XACRO.into()));
            }
            if let Some(a) = el.attributes().find(|a| a.value().contains("${")) {
                let field = format!("<{}> {}", el.tag_name().name(), a.name());
                return Err(err(start, &field, format!("`{}`: {XACRO}", echo(a.value()))));
            }
        }
        if !root.has_tag_name("robot") {
            return Err(err(
                root.range().start,
                &format!("<{}>", root.tag_name().name()),
                "the root element of a URDF must be <robot>".into(),
            ));
        }
        let located = |id: NodeId, field: &str, message: String| {
            let el = xml.get_node(id).expect("a node of this document");
            err(el.range().start, &located_field(el, field), message)
        };
        rules::check_all(root).map_err(|(id, field, message)| located(id, &field, message))?;
        let robot = read::read(root)
            .map_err(|e| err(root.range().start, "urdf", format!("urdf-rs: {}", cut(&e, MESSAGE_CHARS))))?;
        Ok(Doc { text, source: source.to_path_buf(), xml, robot, lines })
    }

    pub(super) fn err(&self, line: usize, field: &str, message: String) -> Error {
        Error::Input { path: self.source.clone(), line, field: field.to_string(), message }
    }

    pub(super) fn root(&self) -> Node<'_, 't> {
        self.xml.root_element()
    }

    pub(super) fn line(&self, el: Node) -> usize {
        self.lines.line(el.range().start)
    }

    pub(super) fn joint_element(&self, j: usize) -> Node<'_, 't> {
        self.xml.get_node(self.robot.joints[j].node).expect("a node of this document")
    }

    pub(super) fn joint_line(&self, j: usize) -> usize {
        self.line(self.joint_element(j))
    }

    /// First child element called `name` of `el`.
    pub(super) fn child<'a>(&self, el: Node<'a, 't>, name: &str) -> Option<Node<'a, 't>> {
        el.children().find(|e| e.has_tag_name(name))
    }

    /// Leading whitespace of the line `el` starts on.
    pub(super) fn indent(&self, el: Node) -> &'t str {
        let start = el.range().start;
        let line_start = self.text[..start].rfind('\n').map_or(0, |p| p + 1);
        let line = &self.text[line_start..start];
        &line[..line.len() - line.trim_start().len()]
    }

    fn link_line(&self, name: &str) -> usize {
        self.root()
            .children()
            .find(|e| e.has_tag_name("link") && e.attribute("name") == Some(name))
            .map_or(0, |e| self.line(e))
    }

    /// Joint indices of the chain from `base` down to `tip`, checked for what planecal supports.
    pub(super) fn chain(&self, base: &str, tip: &str) -> Result<Vec<usize>> {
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
        if chain.iter().all(|&j| self.robot.joints[j].kind == UrdfJoint::Fixed) {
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
                        mimic.attribute("joint").unwrap_or("?")
                    ),
                ));
            }
            if joint_kind(&joint.kind).is_none() {
                return Err(self.err(
                    self.joint_line(j),
                    &field,
                    format!(
                        "joint `{}` is {}: only revolute, continuous, prismatic and fixed joints are supported in the chain",
                        joint.name,
                        kind_name(&joint.kind)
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
    pub(super) fn link_of(&self, j: usize, name: &str) -> Result<Link> {
        let joint = &self.robot.joints[j];
        let field = format!("joint `{}`", joint.name);
        let el = self.joint_element(j);
        let line_of = |child: &str| self.child(el, child).map_or(self.joint_line(j), |c| self.line(c));
        let kind = joint_kind(&joint.kind).expect("checked by chain()");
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
        let limited = matches!(joint.kind, UrdfJoint::Revolute | UrdfJoint::Prismatic);
        if let Some(le) =
            limit_el.filter(|le| limited && (le.attribute("lower").is_some() || le.attribute("upper").is_some()))
        {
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
