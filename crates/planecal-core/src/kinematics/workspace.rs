//! The reusable buffers of the Jacobian sweeps and the chain compiled for one parameter vector.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::Pose;
use crate::model::{Axis, Elementary, Model};
use crate::trig::sin_cos;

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

/// Reusable buffers of the Jacobian sweeps, so the hot path does not allocate (Pinocchio's
/// `Data`). One per thread; it follows whatever model and parameter vector it is given.
///
/// Per parameter vector (once per fit iteration, not per touch) the chain is compiled into
/// spans between joints, and every motion `k` into its Plücker line `(w, o × w)` — rotation
/// axis `w` through `o` — or `(0, w)` for a translation, in its span's start frame. The column
/// of motion `k` for a measuring direction `n` at tool point `p` (both in that frame) is then
/// `n · (w × (p − o)) = w · (p × n) + (o × w) · n`: one 6-term dot product with the direction's
/// wrench `(p × n, n)`, the same for all motions of the span.
///
/// The workspace knows what it is compiled for by the model's shared motion list (it keeps a
/// handle on it, so the pointer cannot be reused by another model while compared) and a bitwise
/// copy of the parameter vector: no process-wide counter, and clones of a model share the
/// compiled chain.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// The motions of the model the buffers are sized and compiled for.
    motions: Arc<[Elementary]>,
    /// The parameter vector the spans and lines were compiled at (NaN before the first).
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

impl Workspace {
    /// Buffers sized for `model`.
    pub fn new(model: &Model) -> Self {
        let (n, spans) = (model.n_params(), model.n_joints() + 1);
        Workspace {
            motions: Arc::clone(&model.motions),
            compiled_for: vec![f64::NAN; n],
            spans: Vec::with_capacity(spans),
            lines: std::array::from_fn(|_| vec![0.0; n]),
            joint: vec![(0.0, 1.0); spans],
            points: vec![Vector3::zeros(); spans],
            columns: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// The Jacobian row left by the last [`super::point_jacobian`] (`a` = 0, 1, 2: the x, y, z
    /// components of `∂r/∂p`) or [`super::projected_jacobian`] (`a` = 0), one value per
    /// parameter in the model's order.
    pub fn row(&self, a: usize) -> &[f64] {
        &self.columns[a]
    }

    /// Compiles `model` at `params` unless already done: a pointer comparison of the structure
    /// and a bitwise one of the values, cheap next to a sweep, so every algorithm calls it.
    #[inline]
    pub(crate) fn refresh(&mut self, model: &Model, params: &[f64]) {
        debug_assert_eq!(params.len(), model.n_params());
        if !Arc::ptr_eq(&self.motions, &model.motions) {
            *self = Workspace::new(model);
        }
        let changed = self.compiled_for.iter().zip(params).fold(0u64, |acc, (a, b)| acc | (a.to_bits() ^ b.to_bits()));
        if changed == 0 && !self.spans.is_empty() {
            return;
        }
        self.compile(params);
    }

    /// Compiles the spans and lines at `params`.
    fn compile(&mut self, params: &[f64]) {
        self.spans.clear();
        let mut frame = Pose::identity();
        let mut first = 0;
        for (k, (m, &v)) in self.motions.iter().zip(params).enumerate() {
            let w = frame.world_axis(m.axis);
            let line = if m.rotation { [w, frame.translation.cross(&w)] } else { [Vector3::zeros(), w] };
            for (c, x) in line.iter().flat_map(|u| u.iter()).enumerate() {
                self.lines[c][k] = *x;
            }
            match m.joint {
                Some(j) => {
                    self.spans.push(Span {
                        first,
                        end: k + 1,
                        rotation: frame.rotation,
                        translation: frame.translation,
                        joint: Some((j, k)),
                    });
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
        self.spans.push(Span {
            first,
            end: self.motions.len(),
            rotation: frame.rotation,
            translation: frame.translation,
            joint: None,
        });
        self.compiled_for.clear();
        self.compiled_for.extend_from_slice(params);
    }

    /// Backward sweep: carries the tool origin from the last span to the reference frame —
    /// per span one joint rotation of a vector and one constant rigid motion — recording it in
    /// every span's start frame if `RECORD`. Returns the tool point. The workspace must be
    /// compiled for `params`.
    #[inline(always)]
    pub(crate) fn sweep_back<const RECORD: bool>(&mut self, params: &[f64], q: &[f64]) -> Vector3<f64> {
        let Workspace { motions, spans, joint, points, .. } = self;
        // The joints' sines first, in a loop of independent iterations the CPU can overlap.
        for (span, motion) in spans.iter().zip(joint.iter_mut()) {
            if let Some((j, k)) = span.joint {
                let v = params[k] + q[j];
                *motion = if motions[k].rotation { sin_cos(v) } else { (v, 0.0) };
            }
        }
        let mut p = Vector3::zeros();
        for ((span, &(s, c)), point) in spans.iter().zip(joint.iter()).zip(points.iter_mut()).rev() {
            if let Some((_, k)) = span.joint {
                let m = &motions[k];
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
    /// frame) after a recording [`Workspace::sweep_back`]: per span, the wrenches `(p × n, n)`
    /// and every motion's column.
    #[inline(always)]
    pub(crate) fn sweep_columns<const D: usize>(&mut self, mut directions: [Vector3<f64>; D]) {
        let Workspace { motions, spans, lines, joint, points, columns, .. } = self;
        let [l0, l1, l2, l3, l4, l5] = lines;
        for (i, span) in spans.iter().enumerate() {
            let p = points[i];
            let wrenches = directions.map(|n| [p.cross(&n), n]);
            let range = span.first..span.end;
            let (a, b, c, d, e, g) = (
                &l0[range.clone()],
                &l1[range.clone()],
                &l2[range.clone()],
                &l3[range.clone()],
                &l4[range.clone()],
                &l5[range.clone()],
            );
            for (out, [f, n]) in columns.iter_mut().zip(&wrenches) {
                let o = &mut out[range.clone()];
                for k in 0..o.len() {
                    o[k] = a[k] * f.x + b[k] * f.y + c[k] * f.z + d[k] * n.x + e[k] * n.y + g[k] * n.z;
                }
            }
            // The directions in the next span's frame: undo C, then the joint's rotation.
            let Some((_, k)) = span.joint else { break };
            let m = &motions[k];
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
