//! The reusable buffers of the Jacobian sweeps and the chain compiled for one parameter vector.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::Pose;
use crate::model::{Axis, Elementary, Model};
use crate::simd::{Kernel, LANES, Lanes, Vector, Width};
use crate::trig::{sin_cos, sin_cos_lanes};

/// `LANES` motions' Plücker lines, one array per coordinate (`w.x, w.y, w.z, m.x, m.y, m.z`),
/// so the columns of a block are six vector products and five vector sums.
type Block = [Vector; 6];

/// The chain between two joints, compiled for one parameter vector: a constant rigid motion
/// `C`, then (except for the last) the joint's own motion.
#[derive(Clone, Debug)]
struct Span {
    /// The span's first motion (of the model's list): its first column.
    first: usize,
    /// Its line blocks, `start..end` of the workspace's.
    blocks: (usize, usize),
    /// `C`, the product of the span's constant motions.
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    /// The joint motion closing the span, copied here so the sweeps read one record per span.
    joint: Option<JointMotion>,
}

/// A joint's elementary motion, as the sweeps need it.
#[derive(Clone, Copy, Debug)]
struct JointMotion {
    /// Index of the joint (into the readings) and of its motion (into the parameters).
    joint: usize,
    param: usize,
    rotation: bool,
    axis: Axis,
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
/// The lines are stored in blocks of [`LANES`] motions, each span starting a new block (its
/// last block padded with zero lines), so a span's columns are whole vectors; the columns of a
/// block are written to the row from the block's first motion on, and the padding lanes of a
/// span's last block land on the next span's first columns, which that span writes afterwards
/// (the row buffers carry `LANES − 1` values past the last parameter for the last span).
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
    /// The motions' Plücker lines, span by span.
    blocks: Vec<Block>,
    /// Each span's joint angle at the current reading (0 for a prismatic joint or none), then
    /// its sine and cosine, or for a prismatic joint the displacement and 0; padded to whole
    /// vectors.
    angles: Vec<f64>,
    sines: Vec<f64>,
    cosines: Vec<f64>,
    /// The tool point in each span's start frame at the current reading.
    points: Vec<Vector3<f64>>,
    /// Columns of the current reading, one array per measuring direction (padded).
    columns: [Vec<f64>; 3],
    /// The vector width of the sweeps on this CPU.
    width: Width,
}

impl Workspace {
    /// Buffers sized for `model`.
    pub fn new(model: &Model) -> Self {
        let (n, spans) = (model.n_params(), model.n_joints() + 1);
        let joints = spans.div_ceil(LANES) * LANES;
        Workspace {
            motions: Arc::clone(&model.motions),
            compiled_for: vec![f64::NAN; n],
            spans: Vec::with_capacity(spans),
            blocks: Vec::with_capacity(n.div_ceil(LANES) + spans),
            angles: vec![0.0; joints],
            sines: vec![0.0; joints],
            cosines: vec![1.0; joints],
            points: vec![Vector3::zeros(); spans],
            columns: std::array::from_fn(|_| vec![0.0; n + LANES - 1]),
            width: Width::detect(),
        }
    }

    /// The Jacobian row left by the last [`super::point_jacobian`] (`a` = 0, 1, 2: the x, y, z
    /// components of `∂r/∂p`) or [`super::projected_jacobian`] (`a` = 0), one value per
    /// parameter in the model's order.
    pub fn row(&self, a: usize) -> &[f64] {
        &self.columns[a][..self.motions.len()]
    }

    /// The tool point at joints `q`, and if `D > 0` the columns of the `D` measuring
    /// `directions` (in the reference frame) in [`Workspace::row`]: the one entry of the
    /// algorithms, which picks the vector width.
    #[inline]
    pub(crate) fn sweep<const D: usize>(
        &mut self,
        model: &Model,
        params: &[f64],
        q: &[f64],
        directions: [Vector3<f64>; D],
    ) -> Vector3<f64> {
        /// The sweep as a kernel of the workspace's width.
        struct Sweep<'a, const D: usize> {
            ws: &'a mut Workspace,
            model: &'a Model,
            params: &'a [f64],
            q: &'a [f64],
            directions: [Vector3<f64>; D],
        }
        impl<const D: usize> Kernel for Sweep<'_, D> {
            type Output = Vector3<f64>;
            #[inline(always)]
            fn run<L: Lanes>(self, lanes: L) -> Vector3<f64> {
                self.ws.sweep_any(lanes, self.model, self.params, self.q, self.directions)
            }
        }
        let width = self.width;
        width.run(Sweep { ws: self, model, params, q, directions })
    }

    /// The body of [`Workspace::sweep`], inlined into each width's function.
    #[inline(always)]
    fn sweep_any<const D: usize, L: Lanes>(
        &mut self,
        lanes: L,
        model: &Model,
        params: &[f64],
        q: &[f64],
        directions: [Vector3<f64>; D],
    ) -> Vector3<f64> {
        self.refresh(model, params);
        if D == 0 {
            return self.sweep_back::<false>(params, q);
        }
        let tip = self.sweep_back::<true>(params, q);
        self.sweep_columns(lanes, directions);
        tip
    }

    /// Compiles `model` at `params` unless already done: a pointer comparison of the structure
    /// and a bitwise one of the values, cheap next to a sweep, so every call makes it.
    #[inline(always)]
    fn refresh(&mut self, model: &Model, params: &[f64]) {
        debug_assert_eq!(params.len(), model.n_params());
        if !Arc::ptr_eq(&self.motions, &model.motions) {
            *self = Workspace::new(model);
        }
        if self.spans.is_empty() || !same_bits(&self.compiled_for, params) {
            self.compile(params);
        }
    }

    /// Compiles the spans and lines at `params`.
    fn compile(&mut self, params: &[f64]) {
        self.spans.clear();
        self.blocks.clear();
        let mut frame = Pose::identity();
        let mut first = 0;
        let motions = Arc::clone(&self.motions);
        for (k, (m, &v)) in motions.iter().zip(params).enumerate() {
            let w = frame.world_axis(m.axis);
            let line = if m.rotation { [w, frame.translation.cross(&w)] } else { [Vector3::zeros(), w] };
            let lane = (k - first) % LANES;
            if lane == 0 {
                self.blocks.push([[0.0; LANES]; 6]);
            }
            let block = self.blocks.last_mut().expect("a block was pushed at the span's first motion");
            for (c, x) in line.iter().flat_map(|u| u.iter()).enumerate() {
                block[c][lane] = *x;
            }
            let span_end = match m.joint {
                Some(joint) => Some(Some(JointMotion { joint, param: k, rotation: m.rotation, axis: m.axis })),
                None if m.rotation => {
                    let (s, c) = sin_cos(v);
                    frame.rotate(m.axis, s, c);
                    None
                }
                None => {
                    frame.translate(m.axis, v);
                    None
                }
            };
            if let Some(joint) = span_end {
                self.push_span(first, &frame, joint);
                frame = Pose::identity();
                first = k + 1;
            }
        }
        self.push_span(first, &frame, None);
        self.compiled_for.clear();
        self.compiled_for.extend_from_slice(params);
    }

    /// Records the span from motion `first` with constant motion `frame`, closed by `joint`;
    /// its blocks are those pushed since the previous span's.
    fn push_span(&mut self, first: usize, frame: &Pose, joint: Option<JointMotion>) {
        let start = self.spans.last().map_or(0, |s| s.blocks.1);
        self.spans.push(Span {
            first,
            blocks: (start, self.blocks.len()),
            rotation: frame.rotation,
            translation: frame.translation,
            joint,
        });
    }

    /// Backward sweep: carries the tool origin from the last span to the reference frame —
    /// per span one joint rotation of a vector and one constant rigid motion — recording it in
    /// every span's start frame if `RECORD`. Returns the tool point. The workspace must be
    /// compiled for `params`.
    #[inline(always)]
    fn sweep_back<const RECORD: bool>(&mut self, params: &[f64], q: &[f64]) -> Vector3<f64> {
        let Workspace { spans, angles, sines, cosines, points, .. } = self;
        // All joints' sines and cosines first, a vector of joints at a time.
        for (span, angle) in spans.iter().zip(angles.iter_mut()) {
            *angle = match span.joint {
                Some(m) if m.rotation => params[m.param] + q[m.joint],
                _ => 0.0,
            };
        }
        sin_cos_lanes(angles, sines, cosines);
        // One length for the per-span arrays, so the loop indexes them without checks.
        let count = spans.len();
        let (sines, cosines, points) = (&sines[..count], &cosines[..count], &mut points[..count]);
        let mut p = Vector3::zeros();
        for (i, span) in spans.iter().enumerate().rev() {
            if let Some(m) = span.joint {
                p = if m.rotation {
                    rotate_point(m.axis, sines[i], cosines[i], &p)
                } else {
                    p + axis_vector(m.axis) * (params[m.param] + q[m.joint])
                };
            }
            p = span.rotation * p + span.translation;
            if RECORD {
                points[i] = p;
            }
        }
        p
    }

    /// Forward sweep for `D` measuring directions (the rows of `directions`, in the reference
    /// frame) after a recording [`Workspace::sweep_back`]: per span, the wrenches `(p × n, n)`
    /// and every motion's column.
    #[inline(always)]
    fn sweep_columns<const D: usize, L: Lanes>(&mut self, lanes: L, mut directions: [Vector3<f64>; D]) {
        let Workspace { spans, blocks, sines, cosines, points, columns, .. } = self;
        // One length for the per-span arrays, so the loop indexes them without checks.
        let count = spans.len();
        let (sines, cosines, points) = (&sines[..count], &cosines[..count], &points[..count]);
        // The spans' blocks follow one another: each span takes its own off the front.
        let mut rest = &blocks[..];
        for (i, span) in spans.iter().enumerate() {
            let p = points[i];
            let (blocks, tail) = rest.split_at(span.blocks.1 - span.blocks.0);
            rest = tail;
            let start = span.first;
            for (out, n) in columns.iter_mut().zip(&directions) {
                let f = p.cross(n);
                let out = &mut out[start..start + blocks.len() * LANES];
                let wrench = [f.x, f.y, f.z, n.x, n.y, n.z];
                lanes.block_columns(blocks, wrench, out);
            }
            // The directions in the next span's frame: undo C, then the joint's rotation.
            let Some(m) = span.joint else { break };
            for n in directions.iter_mut() {
                *n = span.rotation.tr_mul(n);
                if m.rotation {
                    *n = rotate_point(m.axis, -sines[i], cosines[i], n);
                }
            }
        }
    }
}

/// Whether two slices hold the same bits (the parameter vector compiled for and the one given).
#[inline(always)]
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0, |diff, (x, y)| diff | (x.to_bits() ^ y.to_bits())) == 0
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

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{Width, Workspace};
    use crate::model::{PumaOptions, puma560};

    /// Every vector width gives the same bits: the tool point, the three rows of the point
    /// Jacobian and a projected row, at random joints (PUMA 560 with its offsets perturbed, so
    /// no line is axis-aligned by accident).
    #[test]
    fn every_width_gives_the_same_bits() {
        let model = puma560(PumaOptions::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let params: Vec<f64> = model.values().iter().map(|v| v + rng.random_range(-1e-3..1e-3)).collect();
        let mut baseline = Workspace::new(&model);
        baseline.width = Width::Baseline;
        let mut detected = Workspace::new(&model);
        for _ in 0..200 {
            let q: Vec<f64> = (0..model.n_joints()).map(|_| rng.random_range(-7.0..7.0)).collect();
            let n = Vector3::new(rng.random_range(-1.0..1.0), 0.3, -0.5).normalize();
            let rows = |ws: &mut Workspace| {
                let tip = ws.sweep(&model, &params, &q, [Vector3::x(), Vector3::y(), Vector3::z()]);
                let point: Vec<u64> = (0..3).flat_map(|a| ws.row(a).to_vec()).map(f64::to_bits).collect();
                let tip_row = ws.sweep(&model, &params, &q, [n]);
                let row: Vec<u64> = ws.row(0).iter().map(|x| x.to_bits()).collect();
                (tip.map(f64::to_bits), point, tip_row.map(f64::to_bits), row)
            };
            assert_eq!(rows(&mut baseline), rows(&mut detected), "q = {q:?}");
        }
    }
}
