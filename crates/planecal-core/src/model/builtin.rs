//! Built-in models: the PUMA 560 of the reference study (docs/theory.md#the-reference-study) and a SCARA (RRP).

use super::Model;
use super::link::{JointType, Link};
use crate::error::Result;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The two readings of the study's row 0 (the OCR is ambiguous).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PumaRow0 {
    /// `d0 = 740 mm, a0 = 0` (the default reading).
    #[default]
    D740,
    /// `d0 = 0, a0 = 740 mm`.
    A740,
}

/// Options of the study's PUMA 560.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PumaOptions {
    /// Reading of row 0.
    pub row0: PumaRow0,
    /// Tool offset along joint 6's axis, d6 (m).
    pub tool_d: f64,
    /// Tool offset off joint 6's axis, a6 (m). Zero makes two wrist parameters dependent.
    pub tool_a: f64,
}

impl Default for PumaOptions {
    fn default() -> Self {
        PumaOptions { row0: PumaRow0::D740, tool_d: 0.100, tool_a: 0.050 }
    }
}

/// The 24 parameters the study calibrates.
pub const PUMA_STUDY_PARAMETERS: [&str; 24] = [
    "link0.d",
    "link0.a",
    "link0.theta",
    "link1.a",
    "link1.alpha",
    "link1.theta",
    "link2.a",
    "link2.alpha",
    "link2.beta",
    "link2.theta",
    "link3.d",
    "link3.a",
    "link3.alpha",
    "link3.theta",
    "link4.d",
    "link4.a",
    "link4.alpha",
    "link4.theta",
    "link5.d",
    "link5.a",
    "link5.alpha",
    "link5.theta",
    "link6.d",
    "link6.a",
];

/// The PUMA 560 of the reference study: row 0 (no joint) then six joints, link 2 in Hayati form
/// because axes 2 and 3 are parallel. The study's 24 parameters are free.
pub fn puma560(options: PumaOptions) -> Result<Model> {
    let (d0, a0) = match options.row0 {
        PumaRow0::D740 => (0.740, 0.0),
        PumaRow0::A740 => (0.0, 0.740),
    };
    let r = JointType::Revolute;
    let links = vec![
        Link::dh("link0", JointType::Fixed, 90.0 * DEG, d0, a0, 0.0),
        Link::dh("link1", r, 0.0, 0.0, 0.0, -90.0 * DEG).with_limits(-160.0 * DEG, 160.0 * DEG),
        Link::hayati("link2", 0.0, 0.4318, 0.0, 0.0).with_limits(-225.0 * DEG, 45.0 * DEG),
        Link::dh("link3", r, 0.0, 0.14909, -0.02032, 90.0 * DEG).with_limits(-45.0 * DEG, 225.0 * DEG),
        Link::dh("link4", r, 0.0, 0.43307, 0.0, -90.0 * DEG).with_limits(-110.0 * DEG, 170.0 * DEG),
        Link::dh("link5", r, 0.0, 0.0, 0.0, 90.0 * DEG).with_limits(-100.0 * DEG, 100.0 * DEG),
        Link::dh("link6", r, 0.0, options.tool_d, options.tool_a, 0.0).with_limits(-266.0 * DEG, 266.0 * DEG),
    ];
    Model::new("puma560", [0.0; 6], links, [0.0; 6])?.with_free_only(&PUMA_STUDY_PARAMETERS)
}

/// A 3-DOF SCARA (revolute, revolute, prismatic) whose prismatic joint moves the tool along the
/// vertical; joint offsets (`link1.theta`, `link2.theta`, `link3.d`) are free.
pub fn scara_rrp() -> Result<Model> {
    let links = vec![
        Link::dh("link1", JointType::Revolute, 0.0, 0.40, 0.35, 0.0).with_limits(-170.0 * DEG, 170.0 * DEG),
        Link::dh("link2", JointType::Revolute, 0.0, 0.0, 0.30, 180.0 * DEG).with_limits(-150.0 * DEG, 150.0 * DEG),
        Link::dh("link3", JointType::Prismatic, 0.0, 0.10, 0.0, 0.0).with_limits(0.0, 0.35),
    ];
    Model::new("scara_rrp", [0.0; 6], links, [0.0; 6])?.with_free_only(&["link1.theta", "link2.theta", "link3.d"])
}
