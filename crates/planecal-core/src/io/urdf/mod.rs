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
//! The text is parsed by roxmltree (positions for every message), checked by planecal's rules
//! ([`rules`]) and its links and joints are read by urdf-rs ([`read`]). planecal accepts what
//! urdfdom (and so Pinocchio and the ROS tools) accepts, ignores what it does not use (visuals,
//! collisions, textures, inertia beyond finite numbers, transmissions, gazebo tags, namespaces)
//! and refuses, with an [`Error::Input`] naming the file, the line and the element, only what it
//! cannot represent: xacro elements or `${…}` expressions (the file needs xacro first; an
//! `xmlns:xacro` declaration or a comment about xacro is fine), mimic, floating, planar and
//! spherical joints in the chain, unknown base or tip links, a tip that is not below the base,
//! zero or non-finite axes and origins, inverted limits, and malformed elements anywhere in the
//! file. A `<limit>` without `velocity` is accepted (URDF 1.2 makes it optional; planecal never
//! uses velocities). A revolute or prismatic `<limit>` that gives neither `lower` nor `upper` (or
//! no `<limit>` at all) means an unlimited joint.
//!
//! **Export** ([`export_urdf`], module `write`) rewrites the original text: only the `<origin>`
//! tags of the chain's joints change (every other byte, comments and unknown tags included, is
//! kept; roxmltree gives the byte ranges), and a fixed joint `planecal_tool_joint` with the link
//! [`TOOL_LINK`] is added at the tool frame.

mod document;
mod read;
mod rpy;
mod rules;
mod write;

use std::collections::HashSet;
use std::path::Path;

use urdf_rs::JointType as UrdfJoint;

use self::document::Doc;
use super::read_text;
use crate::error::Result;
use crate::model::{JointType, Model};

pub use rpy::{rotation_to_rpy, rpy_to_rotation};
pub use write::{export_urdf, export_urdf_file};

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

/// Model joint type of a URDF joint type; `None` for the types planecal cannot model.
fn joint_kind(t: &UrdfJoint) -> Option<JointType> {
    match t {
        UrdfJoint::Revolute | UrdfJoint::Continuous => Some(JointType::Revolute),
        UrdfJoint::Prismatic => Some(JointType::Prismatic),
        UrdfJoint::Fixed => Some(JointType::Fixed),
        UrdfJoint::Floating | UrdfJoint::Planar | UrdfJoint::Spherical => None,
    }
}

/// The URDF spelling of a joint type.
fn kind_name(t: &UrdfJoint) -> &'static str {
    match t {
        UrdfJoint::Revolute => "revolute",
        UrdfJoint::Continuous => "continuous",
        UrdfJoint::Prismatic => "prismatic",
        UrdfJoint::Fixed => "fixed",
        UrdfJoint::Floating => "floating",
        UrdfJoint::Planar => "planar",
        UrdfJoint::Spherical => "spherical",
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_sanitized_and_unique() {
        let n = segment_names(&["a.b", "a_b", "tool", "x y*z", "base", ""]);
        assert_eq!(n, ["a_b", "a_b_2", "tool_joint", "x_y_z", "base_joint", "joint"]);
    }
}
