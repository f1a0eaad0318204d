//! The links and joints of a checked URDF document, read by urdf-rs.
//!
//! urdf-rs is given only what planecal uses, selected from the parsed document: the `<robot>`
//! (its name and version), every `<link>` by name, and every `<joint>` with its `<origin>`,
//! `<parent>`, `<child>`, `<axis>`, `<limit>` and `<mimic>`. What planecal does not use (visuals,
//! collisions, materials, transmissions, gazebo tags, other namespaces) cannot stop it there, and
//! urdf-rs's cost stays proportional to the joints.

use std::fmt::Write as _;

use roxmltree::{Node, NodeId};
use urdf_rs::JointType;

use super::rules::{V1_2, Version, version};

/// One `<joint>` with the values planecal uses.
#[derive(Clone, Debug)]
pub(crate) struct Joint {
    pub name: String,
    pub kind: JointType,
    pub parent: String,
    pub child: String,
    /// `<origin xyz>` (default zero).
    pub xyz: [f64; 3],
    /// `<origin rpy>` (default zero; from `quat_xyzw` in URDF ≥ 1.1).
    pub rpy: [f64; 3],
    /// `<axis xyz>` (default `[1, 0, 0]`, as the specification says).
    pub axis: [f64; 3],
    /// `<limit lower upper>`; an omitted side is 0 before URDF 1.2 and open (∓∞) from 1.2 on.
    pub lower: f64,
    pub upper: f64,
    /// The `<joint>` element in the document.
    pub node: NodeId,
}

/// The robot: its name, its link names and its joints, in document order.
#[derive(Clone, Debug)]
pub(crate) struct Robot {
    pub name: String,
    pub links: Vec<String>,
    pub joints: Vec<Joint>,
}

/// The children of a `<joint>` that planecal reads.
const JOINT_PARTS: [&str; 6] = ["origin", "parent", "child", "axis", "limit", "mimic"];

/// Reads the robot of the document whose root is `root` (already checked by
/// [`super::rules::check_all`]); an error is urdf-rs's message.
pub(crate) fn read(root: Node) -> Result<Robot, String> {
    let version = version(root);
    let joint_nodes: Vec<Node> = root.children().filter(|c| c.has_tag_name("joint")).collect();
    let text = selection(root, &joint_nodes, version);
    let robot = urdf_rs::read_from_string(&text).map_err(|e| e.to_string())?;
    if robot.joints.len() != joint_nodes.len() {
        return Err(format!("urdf-rs read {} joints of {}", robot.joints.len(), joint_nodes.len()));
    }
    let joints = robot
        .joints
        .into_iter()
        .zip(&joint_nodes)
        .map(|(j, node)| Joint {
            xyz: j.origin.xyz.0,
            rpy: j.origin.rpy.0,
            axis: j.axis.xyz.0,
            lower: j.limit.lower,
            upper: j.limit.upper,
            name: j.name,
            kind: j.joint_type,
            parent: j.parent.link,
            child: j.child.link,
            node: node.id(),
        })
        .collect();
    Ok(Robot { name: robot.name, links: robot.links.into_iter().map(|l| l.name).collect(), joints })
}

/// The URDF text urdf-rs reads: the robot, its links by name and its joints with the parts
/// planecal uses, attributes in the document's order.
fn selection(root: Node, joints: &[Node], version: Version) -> String {
    let mut out = String::from("<robot");
    attributes(&mut out, root);
    out.push('>');
    for link in root.children().filter(|c| c.has_tag_name("link")) {
        out.push_str("<link");
        attributes(&mut out, link);
        out.push_str("/>");
    }
    for joint in joints {
        out.push_str("<joint");
        attributes(&mut out, *joint);
        out.push('>');
        for part in joint.children().filter(|c| JOINT_PARTS.iter().any(|p| c.has_tag_name(*p))) {
            let tag = part.tag_name().name();
            let _ = write!(out, "<{tag}");
            attributes(&mut out, part);
            // urdf-rs requires `velocity` before URDF 1.2 (where the specification makes it
            // optional); planecal never uses velocities.
            if tag == "limit" && version < V1_2 && part.attribute("velocity").is_none() {
                out.push_str(" velocity=\"0\"");
            }
            out.push_str("/>");
        }
        out.push_str("</joint>");
    }
    out.push_str("</robot>");
    out
}

/// Appends the attributes of `el` that are in no namespace, escaped.
fn attributes(out: &mut String, el: Node) {
    for a in el.attributes().filter(|a| a.namespace().is_none()) {
        let _ = write!(out, " {}=\"{}\"", a.name(), escape_attr(a.value()));
    }
}

/// Escapes a string for use in a double-quoted attribute value.
pub(crate) fn escape_attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
