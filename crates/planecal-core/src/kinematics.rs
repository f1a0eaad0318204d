//! Forward kinematics and the analytic Jacobians, all from one walk along the chain.
//!
//! Walking the elementary motions, each one's world axis `w` and origin `o` is recorded; the
//! tool point `r` comes out at the end. Then `∂r/∂v = w × (r − o)` for a rotation by `v` and `w`
//! for a translation — for a parameter and for a joint alike. No finite differences.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::Result;
use crate::model::{Axis, Elementary, KinematicModel};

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
        Pose { rotation: self.rotation * other.rotation, translation: self.rotation * other.translation + self.translation }
    }

    /// Applies the transform to a point.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The world direction of a local axis.
    #[inline(always)]
    fn world_axis(&self, axis: Axis) -> Vector3<f64> {
        match axis {
            Axis::X => self.rotation.column(0).into_owned(),
            Axis::Y => self.rotation.column(1).into_owned(),
            Axis::Z => self.rotation.column(2).into_owned(),
            Axis::Unit(u) => self.rotation * u,
        }
    }

    /// Right-multiplies by a translation of `v` along the local `axis`.
    #[inline(always)]
    fn translate(&mut self, axis: Axis, v: f64) {
        self.translation += self.world_axis(axis) * v;
    }

    /// Right-multiplies by a rotation about the local `axis` with sine `s` and cosine `c`.
    #[inline(always)]
    fn rotate(&mut self, axis: Axis, s: f64, c: f64) {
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

/// Reusable buffers of the Jacobian walk, so the hot path does not allocate.
#[derive(Clone, Debug)]
pub struct Scratch {
    axes: Vec<Vector3<f64>>,
    origins: Vec<Vector3<f64>>,
    /// Sine and cosine of every constant rotation, for the parameter values in `trig_of`:
    /// they change once per fit iteration, not per touch.
    trig: Vec<(f64, f64)>,
    trig_of: Vec<f64>,
}

impl Scratch {
    /// Buffers sized for `model`.
    pub fn new(model: &KinematicModel) -> Self {
        let n = model.n_params();
        Scratch { axes: vec![Vector3::zeros(); n], origins: vec![Vector3::zeros(); n], trig: vec![(0.0, 1.0); n], trig_of: vec![f64::NAN; n] }
    }

    /// Brings the cached sines and cosines up to date with `values`.
    fn refresh(&mut self, values: &[f64]) {
        if self.trig_of.as_slice() != values {
            self.trig.iter_mut().zip(values).for_each(|(t, v)| *t = v.sin_cos());
            self.trig_of.clear();
            self.trig_of.extend_from_slice(values);
        }
    }
}

impl KinematicModel {
    /// Walks the chain with parameter values `values` and joints `q`; `visit(k, &pose)` sees
    /// the pose before motion `k`. Returns the tool pose. Inputs are assumed checked.
    #[inline(always)]
    fn walk(&self, values: &[f64], q: &[f64], trig: Option<&[(f64, f64)]>, mut visit: impl FnMut(usize, &Pose)) -> Pose {
        let mut pose = Pose::identity();
        for (k, (m, &v)) in self.motions.iter().zip(values).enumerate() {
            visit(k, &pose);
            let Elementary { rotation, axis, joint } = *m;
            let v = match joint {
                Some(j) => v + q[j],
                None => v,
            };
            if !rotation {
                pose.translate(axis, v);
            } else {
                let (s, c) = match (joint, trig) {
                    (None, Some(t)) => t[k],
                    _ => v.sin_cos(),
                };
                pose.rotate(axis, s, c);
            }
        }
        pose
    }

    /// Tool pose at joints `q` with the model's own parameter values.
    pub fn tool_pose(&self, q: &[f64]) -> Result<Pose> {
        self.check_joints(0, q)?;
        Ok(self.walk(&self.values(), q, None, |_, _| {}))
    }

    /// Tool point (origin of the tool frame) at joints `q`.
    pub fn tool_point(&self, q: &[f64]) -> Result<Vector3<f64>> {
        Ok(self.tool_pose(q)?.translation)
    }

    /// Tool poses of a batch of joint vectors stored row-major (`N × n_joints`), in parallel.
    pub fn tool_poses(&self, joints: &[f64]) -> Result<Vec<Pose>> {
        let n = self.n_joints().max(1);
        self.check_batch(joints)?;
        let values = self.values();
        Ok(joints.par_chunks(n).with_min_len(1024).map(|q| self.walk(&values, q, None, |_, _| {})).collect())
    }

    /// Tool points of a batch of joint vectors stored row-major (`N × n_joints`), in parallel.
    pub fn tool_points(&self, joints: &[f64]) -> Result<Vec<Vector3<f64>>> {
        Ok(self.tool_poses(joints)?.into_iter().map(|p| p.translation).collect())
    }

    fn check_batch(&self, joints: &[f64]) -> Result<()> {
        let n = self.n_joints();
        if n == 0 || joints.len() % n != 0 {
            return Err(crate::Error::Data(format!("{} joint values do not form rows of {n} joints", joints.len())));
        }
        for (i, q) in joints.chunks(n).enumerate() {
            self.check_joints(i, q)?;
        }
        Ok(())
    }

    /// Walks the chain recording every motion's world axis and origin; returns the tool point.
    #[inline(always)]
    fn record(&self, values: &[f64], q: &[f64], scratch: &mut Scratch) -> Vector3<f64> {
        if scratch.axes.len() < self.n_params() {
            *scratch = Scratch::new(self);
        }
        scratch.refresh(values);
        let Scratch { axes, origins, trig, .. } = scratch;
        self.walk(values, q, Some(trig), |k, pose| {
            axes[k] = pose.world_axis(self.motions[k].axis);
            origins[k] = pose.translation;
        })
        .translation
    }

    /// `∂r/∂p_k` from the recorded axis and origin of motion `k`.
    #[inline(always)]
    fn column(&self, scratch: &Scratch, tip: &Vector3<f64>, k: usize) -> Vector3<f64> {
        let w = scratch.axes[k];
        if self.motions[k].rotation { w.cross(&(tip - scratch.origins[k])) } else { w }
    }

    /// Tool point and the parameter Jacobian `∂r/∂p` (3 × n_params, column-major into `jac`)
    /// at joints `q`, with parameter values `values`. Hot path: no allocation, no checks beyond
    /// debug assertions; use [`KinematicModel::point_jacobian`] for checked input.
    #[inline]
    pub fn point_jacobian_into(&self, values: &[f64], q: &[f64], scratch: &mut Scratch, jac: &mut [f64]) -> Vector3<f64> {
        debug_assert_eq!(values.len(), self.n_params());
        debug_assert_eq!(jac.len(), 3 * self.n_params());
        let tip = self.record(values, q, scratch);
        for (k, col) in jac.chunks_exact_mut(3).enumerate() {
            col.copy_from_slice(self.column(scratch, &tip, k).as_slice());
        }
        tip
    }

    /// [`KinematicModel::point_jacobian_into`] for the parameters `columns` only (3 ×
    /// columns.len(), column-major): a fit needs only its free parameters' columns.
    #[inline]
    pub fn point_jacobian_columns_into(&self, values: &[f64], q: &[f64], scratch: &mut Scratch, columns: &[usize], jac: &mut [f64]) -> Vector3<f64> {
        debug_assert_eq!(jac.len(), 3 * columns.len());
        let tip = self.record(values, q, scratch);
        for (&k, col) in columns.iter().zip(jac.chunks_exact_mut(3)) {
            col.copy_from_slice(self.column(scratch, &tip, k).as_slice());
        }
        tip
    }

    /// Tool point and the 3 × n_params parameter Jacobian at joints `q` (checked, allocating).
    pub fn point_jacobian(&self, q: &[f64]) -> Result<(Vector3<f64>, nalgebra::DMatrix<f64>)> {
        self.check_joints(0, q)?;
        let mut jac = nalgebra::DMatrix::zeros(3, self.n_params());
        let mut scratch = Scratch::new(self);
        let tip = self.point_jacobian_into(&self.values(), q, &mut scratch, jac.as_mut_slice());
        Ok((tip, jac))
    }

    /// Tool pose and the geometric joint Jacobian (6 × n_joints: linear velocity of the tool
    /// point over angular velocity of the tool frame, both in the reference frame).
    pub fn joint_jacobian(&self, q: &[f64]) -> Result<(Pose, nalgebra::DMatrix<f64>)> {
        self.check_joints(0, q)?;
        Ok(self.joint_jacobian_with(&self.values(), q))
    }

    /// [`KinematicModel::joint_jacobian`] with explicit parameter values, unchecked.
    pub(crate) fn joint_jacobian_with(&self, values: &[f64], q: &[f64]) -> (Pose, nalgebra::DMatrix<f64>) {
        let mut jac = nalgebra::DMatrix::zeros(6, self.n_joints());
        let mut at: Vec<(usize, bool, Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(self.n_joints());
        let pose = self.walk(values, q, None, |k, pose| {
            if let Some(j) = self.motions[k].joint {
                at.push((j, self.motions[k].rotation, pose.world_axis(self.motions[k].axis), pose.translation));
            }
        });
        for (j, rotation, w, o) in at {
            if rotation {
                let lin = w.cross(&(pose.translation - o));
                jac.fixed_view_mut::<3, 1>(0, j).copy_from(&lin);
                jac.fixed_view_mut::<3, 1>(3, j).copy_from(&w);
            } else {
                jac.fixed_view_mut::<3, 1>(0, j).copy_from(&w);
            }
        }
        (pose, jac)
    }

    /// World direction and a point of every joint's axis at joints `q` (`(axis, point)`).
    pub fn joint_axes(&self, q: &[f64]) -> Result<Vec<(Vector3<f64>, Vector3<f64>)>> {
        self.check_joints(0, q)?;
        let mut out = Vec::with_capacity(self.n_joints());
        self.walk(&self.values(), q, None, |k, pose| {
            if self.motions[k].joint.is_some() {
                out.push((pose.world_axis(self.motions[k].axis), pose.translation));
            }
        });
        Ok(out)
    }

    /// Tool point with parameter values `values`, reusing `scratch`'s cached sines of the
    /// constant rotations (hot path of residual evaluation; unchecked).
    pub(crate) fn tool_point_cached(&self, values: &[f64], q: &[f64], scratch: &mut Scratch) -> Vector3<f64> {
        scratch.refresh(values);
        self.walk(values, q, Some(&scratch.trig), |_, _| {}).translation
    }

    /// Tool pose with explicit parameter values, unchecked (internal hot paths).
    pub(crate) fn tool_pose_with(&self, values: &[f64], q: &[f64]) -> Pose {
        self.walk(values, q, None, |_, _| {})
    }
}
