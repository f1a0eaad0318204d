//! Forward kinematics and the analytic Jacobians, all from one walk along the chain.
//!
//! For a rotation by `v` about the world axis `w` through `o`, `∂r/∂v = w × (r − o)`; for a
//! translation, `w` — for a parameter and for a joint alike, no finite differences. Between
//! two joints the chain is constant, so (see [`Workspace`]) every motion's axis is compiled once
//! per parameter vector into a line in its span's frame; per reading a backward sweep carries
//! the tool point, a forward sweep the measuring direction (a plane normal, or x, y, z) through
//! the joints only, and each column is one dot product. Poses come from a forward walk.
//!
//! The shape follows Pinocchio's `Model` / `Data` split: the [`Model`] is the
//! structure with its nominal values, the parameter vector `params` (one value per model
//! parameter, SI, the order of [`Model::parameters`]) is passed explicitly — a fit
//! changes it every iteration without building a model — and the [`Workspace`] holds the
//! buffers. Every algorithm is a free function in a file named by what it computes:
//!
//! - `forward`: [`tool_pose`] (checked, any caller) and [`tool_point`] (the residual hot path);
//! - `jacobian`: [`point_jacobian`] (∂r/∂p, 3 rows) and [`projected_jacobian`] (`dᵀ ∂r/∂p`,
//!   the identification row of a touch);
//! - `joint_jacobian`: the geometric joint Jacobian (inverse kinematics);
//! - `axes`: every joint's axis in the world;
//! - [`batch`]: many readings at once, in parallel.

use nalgebra::{Matrix3, Vector3};

use crate::model::Axis;

mod axes;
pub mod batch;
mod forward;
mod jacobian;
mod joint_jacobian;
mod workspace;

pub use axes::joint_axes;
pub use forward::{tool_point, tool_pose};
pub use jacobian::{point_jacobian, projected_jacobian};
pub use joint_jacobian::joint_jacobian;
pub use workspace::Workspace;

#[cfg(doc)]
use crate::model::Model;

/// A rigid transform (rotation, translation), in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation matrix.
    pub rotation: Matrix3<f64>,
    /// Translation (m).
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Self {
        Pose { rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }

    /// The 4 × 4 homogeneous matrix, row-major.
    pub fn to_homogeneous(&self) -> [[f64; 4]; 4] {
        let (r, t) = (&self.rotation, &self.translation);
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)], t.x],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)], t.y],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)], t.z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// Composition `self · other`.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Applies the transform to a point.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The world direction of a local axis.
    #[inline(always)]
    pub(crate) fn world_axis(&self, axis: Axis) -> Vector3<f64> {
        match axis {
            Axis::X => self.rotation.column(0).into_owned(),
            Axis::Y => self.rotation.column(1).into_owned(),
            Axis::Z => self.rotation.column(2).into_owned(),
            Axis::Unit(u) => self.rotation * u,
        }
    }

    /// Right-multiplies by a translation of `v` along the local `axis`.
    #[inline(always)]
    pub(crate) fn translate(&mut self, axis: Axis, v: f64) {
        self.translation += self.world_axis(axis) * v;
    }

    /// Right-multiplies by a rotation about the local `axis` with sine `s` and cosine `c`.
    #[inline(always)]
    pub(crate) fn rotate(&mut self, axis: Axis, s: f64, c: f64) {
        if s == 0.0 && c == 1.0 {
            return;
        }
        let r = &mut self.rotation;
        let (i, j) = match axis {
            Axis::X => (1, 2),
            Axis::Y => (2, 0),
            Axis::Z => (0, 1),
            Axis::Unit(u) => {
                // Rodrigues: c·I + s·[u]× + (1 − c)·u·uᵀ.
                *r *= Matrix3::identity() * c + u.cross_matrix() * s + u * u.transpose() * (1.0 - c);
                return;
            }
        };
        // R · R_k: columns i, j rotate in their plane; the axis column is unchanged.
        let ci = r.column(i).into_owned();
        let cj = r.column(j).into_owned();
        r.set_column(i, &(ci * c + cj * s));
        r.set_column(j, &(cj * c - ci * s));
    }
}
