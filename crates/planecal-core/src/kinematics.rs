//! Forward kinematics and the analytic Jacobians, all from one walk along the chain.
//!
//! For a rotation by `v` about the world axis `w` through `o`, `∂r/∂v = w × (r − o)`; for a
//! translation, `w` — for a parameter and for a joint alike, no finite differences. Between
//! two joints the chain is constant, so (see [`Scratch`]) every motion's axis is compiled once
//! per parameter vector into a line in its span's frame; per reading a backward sweep carries
//! the tool point, a forward sweep the measuring direction (a plane normal, or x, y, z) through
//! the joints only, and each column is one dot product. Poses come from a forward walk.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::Result;
use crate::model::{Axis, Elementary, KinematicModel};
use crate::trig::sin_cos;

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

/// The chain between two joints, compiled for one parameter vector: a constant rigid motion
/// `C`, then (except for the last) the joint's own motion.
#[derive(Clone, Debug)]
struct Span {
    /// Motions of the span: `first..end` of the model's list, the joint's motion last.
    first: usize,
    end: usize,
    /// `C`, the product of the span's constant motions.
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    /// The joint motion closing the span: (joint index, motion index).
    joint: Option<(usize, usize)>,
}

/// Reusable buffers of the Jacobian sweeps, so the hot path does not allocate.
///
/// Per parameter vector (once per fit iteration, not per touch) the chain is compiled into
/// spans between joints, and every motion `k` into its Plücker line `(w, o × w)` — rotation
/// axis `w` through `o` — or `(0, w)` for a translation, in its span's start frame. The column
/// of motion `k` for a measuring direction `n` at tool point `p` (both in that frame) is then
/// `n · (w × (p − o)) = w · (p × n) + (o × w) · n`: one 6-term dot product with the direction's
/// wrench `(p × n, n)`, the same for all motions of the span.
#[derive(Clone, Debug)]
pub struct Scratch {
    /// The model structure and parameter values the compiled spans and lines belong to.
    structure: u64,
    compiled_for: Vec<f64>,
    spans: Vec<Span>,
    /// Plücker lines, one array per coordinate (`w.x, w.y, w.z, m.x, m.y, m.z`).
    lines: [Vec<f64>; 6],
    /// Each span's joint motion at the current reading: sine and cosine, or the displacement.
    joint: Vec<(f64, f64)>,
    /// The tool point in each span's start frame at the current reading.
    points: Vec<Vector3<f64>>,
    /// Columns of the current reading, one array per measuring direction.
    columns: [Vec<f64>; 3],
}

impl Scratch {
    /// Buffers sized for `model`.
    pub fn new(model: &KinematicModel) -> Self {
        let (n, spans) = (model.n_params(), model.n_joints() + 1);
        Scratch {
            structure: model.structure,
            compiled_for: vec![f64::NAN; n],
            spans: Vec::with_capacity(spans),
            lines: std::array::from_fn(|_| vec![0.0; n]),
            joint: vec![(0.0, 1.0); spans],
            points: vec![Vector3::zeros(); spans],
            columns: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// Compiles `model` at `values` unless already done (a bitwise comparison, cheap enough to
    /// run per reading; hot loops call it once per parameter vector).
    pub(crate) fn refresh(&mut self, model: &KinematicModel, values: &[f64]) {
        if self.structure != model.structure || self.points.len() != model.n_joints() + 1 || self.columns[0].len() != model.n_params() {
            *self = Scratch::new(model);
        }
        let changed = self.compiled_for.iter().zip(values).fold(0u64, |acc, (a, b)| acc | (a.to_bits() ^ b.to_bits()));
        if changed == 0 && self.compiled_for.len() == values.len() && !self.spans.is_empty() {
            return;
        }
        self.spans.clear();
        let mut frame = Pose::identity();
        let mut first = 0;
        for (k, (m, &v)) in model.motions.iter().zip(values).enumerate() {
            let w = frame.world_axis(m.axis);
            let line = if m.rotation { [w, frame.translation.cross(&w)] } else { [Vector3::zeros(), w] };
            for (c, x) in line.iter().flat_map(|u| u.iter()).enumerate() {
                self.lines[c][k] = *x;
            }
            match m.joint {
                Some(j) => {
                    self.spans.push(Span { first, end: k + 1, rotation: frame.rotation, translation: frame.translation, joint: Some((j, k)) });
                    frame = Pose::identity();
                    first = k + 1;
                }
                None if m.rotation => {
                    let (s, c) = sin_cos(v);
                    frame.rotate(m.axis, s, c);
                }
                None => frame.translate(m.axis, v),
            }
        }
        self.spans.push(Span { first, end: model.motions.len(), rotation: frame.rotation, translation: frame.translation, joint: None });
        self.compiled_for.clear();
        self.compiled_for.extend_from_slice(values);
    }

    /// The columns left by the last Jacobian call for measuring direction `a` (0 for a
    /// projection; 0, 1, 2 for the x, y, z rows of a point Jacobian), one per parameter.
    pub(crate) fn columns(&self, a: usize) -> &[f64] {
        &self.columns[a]
    }

    /// Backward sweep: carries the tool origin from the last span to the reference frame —
    /// per span one joint rotation of a vector and one constant rigid motion — recording it in
    /// every span's start frame if `RECORD`. Returns the tool point.
    #[inline(always)]
    fn sweep_back<const RECORD: bool>(&mut self, model: &KinematicModel, values: &[f64], q: &[f64]) -> Vector3<f64> {
        // The joints' sines first, in a loop of independent iterations the CPU can overlap.
        for (span, motion) in self.spans.iter().zip(self.joint.iter_mut()) {
            if let Some((j, k)) = span.joint {
                let v = values[k] + q[j];
                *motion = if model.motions[k].rotation { sin_cos(v) } else { (v, 0.0) };
            }
        }
        let mut p = Vector3::zeros();
        for ((span, &(s, c)), point) in self.spans.iter().zip(&self.joint).zip(self.points.iter_mut()).rev() {
            if let Some((_, k)) = span.joint {
                let m = &model.motions[k];
                p = if m.rotation { rotate_point(m.axis, s, c, &p) } else { p + axis_vector(m.axis) * s };
            }
            p = span.rotation * p + span.translation;
            if RECORD {
                *point = p;
            }
        }
        p
    }

    /// Forward sweep for `D` measuring directions (the rows of `directions`, in the reference
    /// frame): per span, the wrenches `(p × n, n)` and every motion's column.
    #[inline(always)]
    fn sweep_columns<const D: usize>(&mut self, model: &KinematicModel, mut directions: [Vector3<f64>; D]) {
        let Scratch { spans, lines, joint, points, columns, .. } = self;
        let [l0, l1, l2, l3, l4, l5] = lines;
        for (i, span) in spans.iter().enumerate() {
            let p = points[i];
            let wrenches = directions.map(|n| [p.cross(&n), n]);
            let range = span.first..span.end;
            let (a, b, c, d, e, g) = (&l0[range.clone()], &l1[range.clone()], &l2[range.clone()], &l3[range.clone()], &l4[range.clone()], &l5[range.clone()]);
            for (out, [f, n]) in columns.iter_mut().zip(&wrenches) {
                let o = &mut out[range.clone()];
                for k in 0..o.len() {
                    o[k] = a[k] * f.x + b[k] * f.y + c[k] * f.z + d[k] * n.x + e[k] * n.y + g[k] * n.z;
                }
            }
            // The directions in the next span's frame: undo C, then the joint's rotation.
            let Some((_, k)) = span.joint else { break };
            let m = &model.motions[k];
            for n in directions.iter_mut() {
                *n = span.rotation.tr_mul(n);
                if m.rotation {
                    let (s, c) = joint[i];
                    *n = rotate_point(m.axis, -s, c, n);
                }
            }
        }
    }
}

/// `Rot(axis, s, c) · p`.
#[inline(always)]
fn rotate_point(axis: Axis, s: f64, c: f64, p: &Vector3<f64>) -> Vector3<f64> {
    match axis {
        Axis::X => Vector3::new(p.x, c * p.y - s * p.z, s * p.y + c * p.z),
        Axis::Y => Vector3::new(c * p.x + s * p.z, p.y, c * p.z - s * p.x),
        Axis::Z => Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z),
        // Rodrigues.
        Axis::Unit(u) => p * c + u.cross(p) * s + u * (u.dot(p) * (1.0 - c)),
    }
}

/// The unit vector of `axis`.
#[inline(always)]
fn axis_vector(axis: Axis) -> Vector3<f64> {
    match axis {
        Axis::X => Vector3::x(),
        Axis::Y => Vector3::y(),
        Axis::Z => Vector3::z(),
        Axis::Unit(u) => u,
    }
}

impl KinematicModel {
    /// Walks the chain with parameter values `value(k)` and joints `q`; `visit(k, &pose)` sees
    /// the pose before motion `k`. Returns the tool pose. Inputs are assumed checked.
    #[inline(always)]
    fn walk(&self, value: impl Fn(usize) -> f64, q: &[f64], mut visit: impl FnMut(usize, &Pose)) -> Pose {
        let mut pose = Pose::identity();
        for (k, m) in self.motions.iter().enumerate() {
            visit(k, &pose);
            let Elementary { rotation, axis, joint } = *m;
            let v = match joint {
                Some(j) => value(k) + q[j],
                None => value(k),
            };
            if !rotation {
                pose.translate(axis, v);
            } else {
                let (s, c) = sin_cos(v);
                pose.rotate(axis, s, c);
            }
        }
        pose
    }

    /// The model's own value of parameter `k` (a walk without copying the values).
    #[inline(always)]
    fn own(&self) -> impl Fn(usize) -> f64 + '_ {
        |k| self.parameters()[k].value
    }

    /// Tool point with `scratch` fresh for `values` (hot path of residual evaluation; unchecked).
    #[inline]
    pub(crate) fn tool_point_fresh(&self, values: &[f64], q: &[f64], scratch: &mut Scratch) -> Vector3<f64> {
        scratch.sweep_back::<false>(self, values, q)
    }

    /// Tool point and `dᵀ ∂r/∂p` for every parameter into `scratch.columns(0)` (fresh scratch,
    /// unchecked): the identification row of a touch is this with `d` the plane normal.
    #[inline]
    pub(crate) fn projected_fresh(&self, values: &[f64], q: &[f64], direction: &Vector3<f64>, scratch: &mut Scratch) -> Vector3<f64> {
        let tip = scratch.sweep_back::<true>(self, values, q);
        scratch.sweep_columns(self, [*direction]);
        tip
    }

    /// Tool point and the point Jacobian's x, y, z rows into `scratch.columns(0..3)` (fresh
    /// scratch, unchecked).
    #[inline]
    pub(crate) fn point_fresh(&self, values: &[f64], q: &[f64], scratch: &mut Scratch) -> Vector3<f64> {
        let tip = scratch.sweep_back::<true>(self, values, q);
        scratch.sweep_columns(self, [Vector3::x(), Vector3::y(), Vector3::z()]);
        tip
    }

    /// Tool pose at joints `q` with the model's own parameter values.
    pub fn tool_pose(&self, q: &[f64]) -> Result<Pose> {
        self.check_joints(0, q)?;
        Ok(self.walk(self.own(), q, |_, _| {}))
    }

    /// Tool point (origin of the tool frame) at joints `q`.
    pub fn tool_point(&self, q: &[f64]) -> Result<Vector3<f64>> {
        Ok(self.tool_pose(q)?.translation)
    }

    /// Tool poses of a batch of joint vectors stored row-major (`N × n_joints`), in parallel.
    pub fn tool_poses(&self, joints: &[f64]) -> Result<Vec<Pose>> {
        let n = self.n_joints().max(1);
        self.check_batch(joints)?;
        Ok(joints.par_chunks(n).with_min_len(1024).map(|q| self.walk(self.own(), q, |_, _| {})).collect())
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

    /// Tool point and the parameter Jacobian `∂r/∂p` (3 × n_params, column-major into `jac`)
    /// at joints `q`, with parameter values `values`. Hot path: no allocation, no checks beyond
    /// debug assertions; use [`KinematicModel::point_jacobian`] for checked input.
    #[inline]
    pub fn point_jacobian_into(&self, values: &[f64], q: &[f64], scratch: &mut Scratch, jac: &mut [f64]) -> Vector3<f64> {
        debug_assert_eq!(values.len(), self.n_params());
        debug_assert_eq!(jac.len(), 3 * self.n_params());
        scratch.refresh(self, values);
        let tip = self.point_fresh(values, q, scratch);
        let [x, y, z] = &scratch.columns;
        for (k, col) in jac.chunks_exact_mut(3).enumerate() {
            col.copy_from_slice(&[x[k], y[k], z[k]]);
        }
        tip
    }

    /// [`KinematicModel::point_jacobian_into`] for the parameters `columns` only (3 ×
    /// columns.len(), column-major): a fit needs only its free parameters' columns.
    #[inline]
    pub fn point_jacobian_columns_into(&self, values: &[f64], q: &[f64], scratch: &mut Scratch, columns: &[usize], jac: &mut [f64]) -> Vector3<f64> {
        debug_assert_eq!(jac.len(), 3 * columns.len());
        scratch.refresh(self, values);
        let tip = self.point_fresh(values, q, scratch);
        let [x, y, z] = &scratch.columns;
        for (&k, col) in columns.iter().zip(jac.chunks_exact_mut(3)) {
            col.copy_from_slice(&[x[k], y[k], z[k]]);
        }
        tip
    }

    /// Tool point and `dᵀ ∂r/∂p` (one value per parameter, into `row`) at joints `q`: the
    /// parameter Jacobian of the tool point's component along `direction` — for a touch, the
    /// plane normal. Cheaper than the 3-D Jacobian: no frame is composed. Unchecked hot path.
    #[inline]
    pub fn projected_jacobian_into(&self, values: &[f64], q: &[f64], direction: &Vector3<f64>, scratch: &mut Scratch, row: &mut [f64]) -> Vector3<f64> {
        debug_assert_eq!(row.len(), self.n_params());
        scratch.refresh(self, values);
        let tip = self.projected_fresh(values, q, direction, scratch);
        row.copy_from_slice(&scratch.columns[0]);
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
        let pose = self.walk(|k| values[k], q, |k, pose| {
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
        self.walk(self.own(), q, |k, pose| {
            if self.motions[k].joint.is_some() {
                out.push((pose.world_axis(self.motions[k].axis), pose.translation));
            }
        });
        Ok(out)
    }

    /// Tool pose with explicit parameter values, unchecked (internal hot paths).
    pub(crate) fn tool_pose_with(&self, values: &[f64], q: &[f64]) -> Pose {
        self.walk(|k| values[k], q, |_, _| {})
    }
}
