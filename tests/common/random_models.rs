//! Proptest strategies for random serial chains mixing DH, Hayati and URDF-style frame links
//! (revolute, prismatic and fixed joints), shared by tests/core/kinematics.rs and
//! tests/core/observability_kinds.rs (one definition).
#![allow(dead_code)]

use std::f64::consts::PI;

use planecal_core::{JointType, Link, LinkGeometry, Model};
use proptest::prelude::*;

pub fn len_s() -> impl Strategy<Value = f64> + Clone {
    -0.5..0.5f64
}

pub fn ang_s() -> impl Strategy<Value = f64> + Clone {
    -PI..PI
}

/// Revolute, prismatic or fixed.
pub fn joint_s() -> impl Strategy<Value = JointType> + Clone {
    prop_oneof![Just(JointType::Revolute), Just(JointType::Prismatic), Just(JointType::Fixed)]
}

/// Revolute or prismatic (every link moves).
pub fn moving_joint_s() -> impl Strategy<Value = JointType> + Clone {
    prop_oneof![Just(JointType::Revolute), Just(JointType::Prismatic)]
}

/// A joint axis of "unit-ish" length (the model normalises it).
pub fn axis_s() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-1.0..1.0f64).prop_filter("axis too short", |a| unit_len(a) > 0.3)
}

pub fn unit_len(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

pub fn pose6_s() -> impl Strategy<Value = [f64; 6]> {
    (prop::array::uniform3(len_s()), prop::array::uniform3(ang_s()))
        .prop_map(|(t, r)| [t[0], t[1], t[2], r[0], r[1], r[2]])
}

/// A DH, Hayati (always revolute) or frame link geometry, the DH and frame joints drawn from
/// `joints`.
pub fn geometry_of(
    joints: impl Strategy<Value = JointType> + Clone,
) -> impl Strategy<Value = (JointType, LinkGeometry)> {
    prop_oneof![
        (joints.clone(), ang_s(), len_s(), len_s(), ang_s())
            .prop_map(|(j, theta, d, a, alpha)| (j, LinkGeometry::Dh { theta, d, a, alpha })),
        (ang_s(), len_s(), ang_s(), ang_s())
            .prop_map(|(theta, a, alpha, beta)| (JointType::Revolute, LinkGeometry::Hayati { theta, a, alpha, beta })),
        (joints, prop::array::uniform3(len_s()), prop::array::uniform3(ang_s()), axis_s(), -0.5..0.5f64)
            .prop_map(|(j, xyz, rpy, axis, offset)| (j, LinkGeometry::Frame { xyz, rpy, axis, offset })),
    ]
}

/// [`geometry_of`] with revolute, prismatic and fixed joints.
pub fn geometry_s() -> impl Strategy<Value = (JointType, LinkGeometry)> {
    geometry_of(joint_s())
}

/// Links `l0, l1, …` of the geometries, unlimited.
pub fn links_of(geoms: Vec<(JointType, LinkGeometry)>) -> Vec<Link> {
    geoms
        .into_iter()
        .enumerate()
        .map(|(i, (joint, geometry))| Link { name: format!("l{i}"), joint, geometry, limits: None })
        .collect()
}

/// A random chain and a few joint vectors for it.
#[derive(Clone, Debug)]
pub struct Case {
    pub base: [f64; 6],
    pub links: Vec<Link>,
    pub tool: [f64; 6],
    pub qs: Vec<Vec<f64>>,
}

impl Case {
    pub fn model(&self) -> Model {
        Model::new("random", self.base, self.links.clone(), self.tool).expect("random model is valid")
    }
}

/// Joint vector from raw numbers in [-1, 1]: revolute ±π, prismatic ±0.5 m.
pub fn joints_from_raw(links: &[Link], raw: &[f64]) -> Vec<f64> {
    links
        .iter()
        .zip(raw)
        .filter_map(|(l, &u)| match l.joint {
            JointType::Revolute => Some(u * PI),
            JointType::Prismatic => Some(u * 0.5),
            JointType::Fixed => None,
        })
        .collect()
}

/// A random chain of 1–7 links (any joint) and 1–`max_configs` joint vectors.
pub fn case_s(max_configs: usize) -> impl Strategy<Value = Case> {
    (
        pose6_s(),
        prop::collection::vec(geometry_s(), 1..=7),
        pose6_s(),
        prop::collection::vec(prop::array::uniform7(-1.0..1.0f64), 1..=max_configs),
    )
        .prop_map(|(base, geoms, tool, raws)| {
            let links = links_of(geoms);
            let qs = raws.iter().map(|raw| joints_from_raw(&links, raw)).collect();
            Case { base, links, tool, qs }
        })
}
