//! Per-link parameterisations and the elementary motions they expand to.
//!
//! Every link is a product of elementary rotations and translations about local axes, each driven
//! by exactly one parameter (plus the joint variable for the joint's own motion). That single
//! representation makes forward kinematics and the analytic parameter Jacobian one loop.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::params::ParamKind;

/// Joint driving a link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// Rotation by the joint reading (rad).
    Revolute,
    /// Translation by the joint reading (m).
    Prismatic,
    /// No joint: a constant transform (base row, URDF fixed joint).
    Fixed,
}

/// Geometry of one link, in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "convention", rename_all = "lowercase")]
pub enum LinkGeometry {
    /// Standard DH: `Rz(θ + q) · Tz(d + q) · Tx(a) · Rx(α)` (q in θ or d by joint type).
    Dh {
        /// Joint angle offset θ (rad).
        theta: f64,
        /// Offset d along z (m).
        d: f64,
        /// Length a along x (m).
        a: f64,
        /// Twist α about x (rad).
        alpha: f64,
    },
    /// Hayati's modified DH for nearly parallel axes: `Rz(θ + q) · Tx(a) · Rx(α) · Ry(β)`; revolute only.
    Hayati {
        /// Joint angle offset θ (rad).
        theta: f64,
        /// Length a along x (m).
        a: f64,
        /// Twist α about x (rad).
        alpha: f64,
        /// Twist β about y (rad).
        beta: f64,
    },
    /// A URDF-style joint origin `T(x,y,z) · Rz(yaw) · Ry(pitch) · Rx(roll)` followed by the joint
    /// motion about (revolute) or along (prismatic) `axis`, shifted by `offset`.
    Frame {
        /// Origin translation (m).
        xyz: [f64; 3],
        /// Origin roll, pitch, yaw (rad).
        rpy: [f64; 3],
        /// Joint axis in the joint frame (unit).
        axis: [f64; 3],
        /// Joint zero offset (rad or m).
        offset: f64,
    },
}

/// A link of a serial chain: a name (the prefix of its parameter names), a joint and a geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// Prefix of the parameter names, e.g. `link2` → `link2.theta`.
    pub name: String,
    /// Joint type.
    pub joint: JointType,
    /// Geometry.
    pub geometry: LinkGeometry,
    /// Joint limits `(lower, upper)` in rad or m; `None` means unlimited.
    #[serde(default)]
    pub limits: Option<(f64, f64)>,
}

impl Link {
    /// A standard-DH link.
    pub fn dh(name: &str, joint: JointType, theta: f64, d: f64, a: f64, alpha: f64) -> Self {
        Link { name: name.into(), joint, geometry: LinkGeometry::Dh { theta, d, a, alpha }, limits: None }
    }

    /// A Hayati link (revolute).
    pub fn hayati(name: &str, theta: f64, a: f64, alpha: f64, beta: f64) -> Self {
        Link {
            name: name.into(),
            joint: JointType::Revolute,
            geometry: LinkGeometry::Hayati { theta, a, alpha, beta },
            limits: None,
        }
    }

    /// A 6-parameter joint-origin frame link with the joint along `axis`.
    pub fn frame(name: &str, joint: JointType, xyz: [f64; 3], rpy: [f64; 3], axis: [f64; 3]) -> Self {
        Link { name: name.into(), joint, geometry: LinkGeometry::Frame { xyz, rpy, axis, offset: 0.0 }, limits: None }
    }

    /// Same link with joint limits.
    pub fn with_limits(mut self, lower: f64, upper: f64) -> Self {
        self.limits = Some((lower, upper));
        self
    }
}

/// Axis of an elementary motion, in the frame before the motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Axis {
    X,
    Y,
    Z,
    /// A unit vector (URDF joint axes).
    Unit(Vector3<f64>),
}

/// One elementary motion: rotation about or translation along `axis` by `value(param) + q(joint)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Elementary {
    pub rotation: bool,
    pub axis: Axis,
    /// Index of the joint whose reading adds to the parameter, if any.
    pub joint: Option<usize>,
}

/// Field of an elementary motion: its parameter suffix, kind and nominal value.
pub(crate) struct Field {
    pub suffix: &'static str,
    pub kind: ParamKind,
    pub value: f64,
    pub motion: Elementary,
}

fn rot(axis: Axis) -> Elementary {
    Elementary { rotation: true, axis, joint: None }
}
fn trans(axis: Axis) -> Elementary {
    Elementary { rotation: false, axis, joint: None }
}
fn angle(suffix: &'static str, value: f64, motion: Elementary) -> Field {
    Field { suffix, kind: ParamKind::Angle, value, motion }
}
fn length(suffix: &'static str, value: f64, motion: Elementary) -> Field {
    Field { suffix, kind: ParamKind::Length, value, motion }
}

/// Expands a link into its fields (one per parameter, in chain order). `joint` is the index the
/// link's joint gets, if it has one. Errors name the link and the offending item.
pub(crate) fn expand(link: &Link, joint: Option<usize>) -> Result<Vec<Field>, String> {
    let on = |m: Elementary| Elementary { joint, ..m };
    let revolute = link.joint == JointType::Revolute;
    let prismatic = link.joint == JointType::Prismatic;
    Ok(match link.geometry {
        LinkGeometry::Dh { theta, d, a, alpha } => vec![
            angle("theta", theta, if revolute { on(rot(Axis::Z)) } else { rot(Axis::Z) }),
            length("d", d, if prismatic { on(trans(Axis::Z)) } else { trans(Axis::Z) }),
            length("a", a, trans(Axis::X)),
            angle("alpha", alpha, rot(Axis::X)),
        ],
        LinkGeometry::Hayati { theta, a, alpha, beta } => {
            if prismatic {
                return Err("a Hayati link must be revolute (use DH for a prismatic joint)".into());
            }
            vec![
                angle("theta", theta, if revolute { on(rot(Axis::Z)) } else { rot(Axis::Z) }),
                length("a", a, trans(Axis::X)),
                angle("alpha", alpha, rot(Axis::X)),
                angle("beta", beta, rot(Axis::Y)),
            ]
        }
        LinkGeometry::Frame { xyz, rpy, axis, offset } => {
            let mut fields = vec![
                length("x", xyz[0], trans(Axis::X)),
                length("y", xyz[1], trans(Axis::Y)),
                length("z", xyz[2], trans(Axis::Z)),
                angle("yaw", rpy[2], rot(Axis::Z)),
                angle("pitch", rpy[1], rot(Axis::Y)),
                angle("roll", rpy[0], rot(Axis::X)),
            ];
            if link.joint != JointType::Fixed {
                let v = Vector3::from(axis);
                let norm = v.norm();
                if !(norm.is_finite() && norm > 1e-9) {
                    return Err(format!("joint axis {axis:?} has zero length or is not finite"));
                }
                // Exact principal axes take the cheap column-rotation path of the walk.
                let u = v / norm;
                let unit = if u == Vector3::x() {
                    Axis::X
                } else if u == Vector3::y() {
                    Axis::Y
                } else if u == Vector3::z() {
                    Axis::Z
                } else {
                    Axis::Unit(u)
                };
                fields.push(if revolute {
                    angle("offset", offset, on(rot(unit)))
                } else {
                    length("offset", offset, on(trans(unit)))
                });
            }
            fields
        }
    })
}
