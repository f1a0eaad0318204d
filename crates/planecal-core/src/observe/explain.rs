//! Naming what is lost: each unknown left out of the identifiable set is written as a
//! combination of the kept ones, and the tool-point motion of that combination is classified.
//!
//! The classification uses the full 3-D point Jacobian `J_tool` at the same readings (not the
//! identification Jacobian, whose null space holds every lost direction by construction), and
//! every direction is measured (`‖J_tool v‖ / (‖J_tool‖·‖v‖)`, [`MOTION_TOLERANCE`]) before it
//! is put in words (docs/observability.md):
//! - no motion of the tool (below the tolerance) → a redundancy of the parameterisation;
//! - the motion of a change of the base (the parameters up to the first joint) that the
//!   estimated planes follow → the gauge, a choice of frame;
//! - a uniform scaling → scale (fix one length or add a known plane);
//! - a robot parameter moved against an estimated plane's parameters → a missing reference;
//! - any other motion the planes cannot see → unobservable.

use faer::MatRef;
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

use super::checks::planes_meeting_point;
use crate::error::Result;
use crate::measure::{ColumnKind, Estimate, Problem};

/// Readings used to classify lost directions (every k-th one beyond this). The classification
/// reads model motions at the readings' joints, not the noisy measurements, so a few hundred
/// spread readings see the same structure as a million; beyond that only the SVDs grow.
const EXPLAIN_READINGS: usize = 500;

/// Relative tool motion `‖J_tool v‖ / (‖J_tool‖₂·‖v‖)` (scaled columns) at or below which a lost
/// direction counts as moving nothing. A direction this weak changes the tool by at most 0.1 %
/// of what the strongest unit change does: holding it at its current value (θ0/θ1 with a
/// calibrated `link0.a` of 0.1 mm moves the tool by ~1e-4 of that) costs far less than the
/// noise. Structural losses of tool-moving kinds sit at 1e-2 and above (a translation or a
/// scale of a metre-sized arm).
pub const MOTION_TOLERANCE: f64 = 1e-3;

/// Relative resolution at which the sizes of a combination's coefficients are compared: sizes
/// that agree to it are ties, kept in column order. Round-off (about 1e-16 of the largest) then
/// never reorders the words of a combination whose coefficients are equal in exact arithmetic
/// (two angles about one axis, ±1); real differences of coefficients are far above it.
const TIE_RESOLUTION: f64 = 1e-12;

/// Sorts `(unknown, coefficient)` pairs largest first by size, ties ([`TIE_RESOLUTION`]) in the
/// order given (column order).
///
/// Ties are runs of sizes whose neighbours in size order are within the resolution of each
/// other, each run put back in the order given. A grid of the resolution instead (rounding
/// each size to it) splits two equal sizes moved by round-off whenever they straddle one of its
/// boundaries; a run has a boundary only where two sizes really differ by the resolution.
pub(super) fn largest_first(v: &mut [(String, f64)]) {
    let largest = v.iter().fold(0.0f64, |m, x| m.max(x.1.abs()));
    if !(largest.is_finite() && largest > 0.0) {
        return;
    }
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[b].1.abs().total_cmp(&v[a].1.abs()).then(a.cmp(&b)));
    let tie = TIE_RESOLUTION * largest;
    let mut start = 0;
    for i in 1..=order.len() {
        if i == order.len() || v[order[i - 1]].1.abs() - v[order[i]].1.abs() > tie {
            order[start..i].sort_unstable();
            start = i;
        }
    }
    let sorted: Vec<(String, f64)> = order.iter().map(|&i| std::mem::take(&mut v[i])).collect();
    v.iter_mut().zip(sorted).for_each(|(slot, pair)| *slot = pair);
}

/// Relative size below which a coefficient of a lost combination is numerical noise and left out
/// (the combination is otherwise reported in full, so `J_tool v` can be checked from it).
const COEFFICIENT_FLOOR: f64 = 1e-9;
/// Relative size above which a coefficient is named in the words of a description.
const NAMED_COEFFICIENT: f64 = 0.02;

/// How harmful a lost direction is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossKind {
    /// The combination does not move the tool at all: fixing it changes nothing.
    Redundant,
    /// A rigid motion of the base with the estimated planes: a choice of frame.
    Gauge,
    /// A uniform scaling of the robot (with the estimated planes' offsets): the touches cannot
    /// fix its size.
    Scale,
    /// A robot parameter moved against an estimated plane's parameters: the plane was the only
    /// reference for it.
    MissingReference,
    /// The combination moves the tool in a way these measurements cannot see.
    Unobservable,
}

impl LossKind {
    /// Whether a direction of this kind leaves the calibration incomplete (it moves the tool, or
    /// leaves an estimated plane undetermined): everything except redundancies and the gauge.
    pub fn is_incomplete(self) -> bool {
        !matches!(self, LossKind::Redundant | LossKind::Gauge)
    }
}

impl crate::named::Named for LossKind {
    const WHAT: &'static str = "loss kind";
    const ALL: &'static [Self] =
        &[LossKind::Redundant, LossKind::Gauge, LossKind::Scale, LossKind::MissingReference, LossKind::Unobservable];

    fn as_str(self) -> &'static str {
        match self {
            LossKind::Redundant => "redundant",
            LossKind::Gauge => "gauge",
            LossKind::Scale => "scale",
            LossKind::MissingReference => "missing_reference",
            LossKind::Unobservable => "unobservable",
        }
    }
}
crate::named::named_str!(LossKind);

impl std::fmt::Display for LossKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LossKind::Redundant => "redundant: fixed without loss",
            LossKind::Gauge => "gauge: a choice of frame",
            LossKind::Scale => "scale: the calibration is incomplete",
            LossKind::MissingReference => "missing reference: the calibration is incomplete",
            LossKind::Unobservable => "unobservable: the calibration is incomplete",
        })
    }
}

/// One unknown left out of the identifiable set and what it loses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LostDirection {
    /// The unknown that is held fixed.
    pub parameter: String,
    /// Classification.
    pub kind: LossKind,
    /// The lost direction in words.
    pub description: String,
    /// The lost direction as `(unknown, coefficient)` in SI units, largest first, in full (only
    /// coefficients below 1e-9 of the largest are left out).
    pub combination: Vec<(String, f64)>,
    /// Checked tool motion of the direction `v`: `‖J_tool v‖ / (‖J_tool‖₂·‖v‖)` in the report's
    /// column scaling, with `J_tool` the stacked tool-point Jacobian at the readings.
    pub tool_motion: f64,
}

fn fmt_dir(v: &Vector3<f64>) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}
fn fmt_mm(v: &Vector3<f64>) -> String {
    format!("({:.1}, {:.1}, {:.1}) mm", v.x * 1e3, v.y * 1e3, v.z * 1e3)
}

/// The tool-point Jacobian and tool points at the readings used to classify lost directions
/// (every k-th one beyond [`EXPLAIN_READINGS`]): made once per analysis, read by the explanation
/// and by the test for a hidden scale.
pub(super) struct ToolSample {
    /// Tool-point Jacobians, `3·readings × robot columns`, SI, stacked by reading.
    pub(super) j3: DMatrix<f64>,
    /// Tool points at those readings.
    pub(super) tips: Vec<Vector3<f64>>,
    /// `J_toolᵀ·J_tool` (SI), its lower triangle only: what [`ToolSample::yardstick`] reads,
    /// `columns × columns` whatever the number of readings.
    gram: faer::Mat<f64>,
}

impl ToolSample {
    pub(super) fn new(problem: &Problem<'_>, est: &Estimate) -> Self {
        let stride = (problem.data.n_touches() + problem.data.n_points()).div_ceil(EXPLAIN_READINGS);
        // Without robot columns (only planes estimated) the Jacobian is 3·readings × 0.
        let (tips, j3) = problem.point_jacobian_stack(est, stride);
        let (m, n) = j3.shape();
        let a = faer::MatRef::from_column_major_slice(j3.as_slice(), m, n);
        // The eigenvalue solver reads the lower half only: the product fills only that half.
        use faer::linalg::matmul::triangular::{BlockStructure, matmul};
        let mut gram = faer::Mat::<f64>::zeros(n, n);
        let (lower, full) = (BlockStructure::TriangularLower, BlockStructure::Rectangular);
        matmul(gram.as_mut(), lower, faer::Accum::Replace, a.transpose(), full, a, full, 1.0, faer::Par::Seq);
        ToolSample { j3, tips, gram }
    }

    /// Spectral norm of the column-scaled tool Jacobian, the yardstick of [`MOTION_TOLERANCE`]:
    /// the square root of the largest eigenvalue of its Gram matrix `S·J_toolᵀ·J_tool·S`.
    /// Squaring loses the small singular values' precision, not the largest one's (its relative
    /// error stays at round-off).
    pub(super) fn yardstick(&self, scales: &[f64]) -> f64 {
        if self.j3.is_empty() {
            return f64::MIN_POSITIVE;
        }
        let (n, gram) = (self.gram.nrows(), &self.gram);
        let scaled = faer::Mat::from_fn(n, n, |i, j| if i >= j { gram[(i, j)] * scales[i] * scales[j] } else { 0.0 });
        // A matrix the eigenvalue solver refuses (non-finite entries) measures nothing: no motion
        // is then below the tolerance, which sends every direction to the classification's checks.
        crate::linalg::largest_eigenvalue(scaled.as_ref())
            .map_or(f64::MIN_POSITIVE, |t| t.max(0.0).sqrt())
            .max(f64::MIN_POSITIVE)
    }
}

/// Robot columns that move the whole arm as one body: the parameters up to and including the
/// first joint's own motion (a change of the base, the choice of frame a gauge may shift).
pub(super) fn base_columns(problem: &Problem<'_>) -> Vec<usize> {
    let motions = &problem.model.motions;
    let first_joint = motions.iter().position(|m| m.joint.is_some()).unwrap_or(motions.len());
    problem.layout.robot.iter().enumerate().filter(|(_, i)| **i <= first_joint).map(|(c, _)| c).collect()
}

/// Tolerance of the least-squares solves by SVD below (relative to the largest singular value):
/// singular values under it are round-off of exact dependencies and are not inverted.
const SOLVE_TOLERANCE: f64 = 1e-12;
/// Relative size under which a pivot of the layer split is round-off (the vectors left are
/// dependent on those chosen); also the relative margin by which a pivot must beat the best so
/// far, so near ties keep the first (lowest) coordinate whatever the round-off.
const PIVOT_FLOOR: f64 = 1e-9;
/// Tolerance of the solve that takes the base motion out of a general lost direction: the
/// base-motion fields are nearly dependent when a gauge has several forms.
const BASE_SOLVE_TOLERANCE: f64 = 1e-9;
/// Relative misfit below which a tool displacement field is a similarity (`s·r + ω × r + v`)
/// and put in words as a scale, rotation or translation.
const SIMILARITY_FIT: f64 = 1e-5;

/// What the classification measures a lost direction against: the tool's motion at the
/// readings, the similarity fields there, and what the data know of the frame.
///
/// Every use of the tool Jacobian and of the similarity fields below is a norm, an inner product
/// or a least-squares fit in the space of the stacked tool coordinates, all unchanged by one
/// orthogonal change of that space. So both are held through the triangular factor `R` of
/// `[J_tool | S] = Q·R` (at most `robot columns + 7` rows instead of 3 per reading): the SVDs and
/// products of the classification then cost as for a few dozen readings, whatever their number.
struct ToolView {
    /// `Qᵀ·J_tool`: the tool-point Jacobian at the readings in the factor's basis (SI).
    j3: DMatrix<f64>,
    /// Tool points at those readings.
    tips: Vec<Vector3<f64>>,
    /// ‖J_tool‖₂ in the report's column scaling, the unit of every motion.
    yardstick: f64,
    /// `Qᵀ·S`: the similarity fields `D_i = s·r_i + ω × r_i + v` at the tips, columns (s, ω, v),
    /// in the factor's basis.
    similarity: DMatrix<f64>,
    similarity_svd: crate::linalg::Svd,
    /// Where the planes meet (the centre of a scale the planes cannot see).
    meet: Option<Vector3<f64>>,
    /// Whether something known (a touched known plane, a point) pins the frame.
    known_datum: bool,
    /// Normals of the known planes that are touched.
    known_normals: Vec<Vector3<f64>>,
}

/// Columns of the similarity fields: scale, rotation (3), translation (3).
const SIMILARITY_COLUMNS: usize = 7;

impl ToolView {
    /// `yardstick`: ‖J_tool‖₂ in the report's column scaling ([`ToolSample::yardstick`]).
    fn new(problem: &Problem<'_>, est: &Estimate, tool: &ToolSample, yardstick: f64) -> Result<Self> {
        let tips = &tool.tips;
        let similarity = DMatrix::from_fn(3 * tips.len(), SIMILARITY_COLUMNS, |row, col| {
            let (i, a) = (row / 3, row % 3);
            let p = tips[i];
            match col {
                0 => p[a],
                1..=3 => Vector3::ith(col - 1, 1.0).cross(&p)[a],
                _ => f64::from(u8::from(col - 4 == a)),
            }
        });
        let (j3, similarity) = crate::linalg::compress_rows(&tool.j3, similarity);
        let similarity_svd = crate::linalg::thin_svd(&similarity)?;
        let data = problem.data;
        let known_touched =
            || data.planes().iter().zip(data.touches_per_plane()).filter(|(p, n)| !p.estimated && *n > 0);
        let known_datum = data.n_points() > 0 || known_touched().next().is_some();
        let known_normals = known_touched().map(|(p, _)| p.plane.normal()).collect();
        Ok(ToolView {
            j3,
            tips: tips.clone(),
            yardstick,
            similarity,
            similarity_svd,
            meet: planes_meeting_point(problem, est),
            known_datum,
            known_normals,
        })
    }
}

/// The nested layers the null space is split into, smallest first (each holds the previous).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layer {
    /// No tool motion and no plane change: a redundancy.
    Redundant,
    /// A motion of the base with no plane change.
    BasePlanesFixed,
    /// A motion of the base.
    Base,
    /// Everything else.
    Any,
}

/// One lost direction: its layer, the dropped coordinate it is assigned to (its pivot, an
/// index into the dropped columns) and its coefficients over the dropped coordinates.
struct Assigned {
    layer: Layer,
    pivot: usize,
    y: DVector<f64>,
}

/// Names the unknowns left out of the identifiable set (columns of `r` not in `identifiable`)
/// and classifies the tool motion of each lost direction (module docs); `yardstick` is
/// `tool.yardstick(scales)`.
#[allow(clippy::too_many_arguments)]
pub(super) fn lost_directions(
    problem: &Problem<'_>,
    est: &Estimate,
    tool: &ToolSample,
    yardstick: f64,
    r: MatRef<'_, f64>,
    scales: &[f64],
    identifiable: &[usize],
    columns: &[String],
    kinds: &[ColumnKind],
) -> Result<Vec<LostDirection>> {
    let l = r.ncols();
    let dropped: Vec<usize> = (0..l).filter(|c| !identifiable.contains(c)).collect();
    if dropped.is_empty() {
        return Ok(vec![]);
    }
    let n_robot = problem.layout.robot.len();
    let zmat = null_vectors(r, identifiable, &dropped);
    let full = Words { j3: &tool.j3, yardstick, scales, columns, kinds, n_robot };
    match all_redundant(&full, &zmat, &dropped) {
        Some(lost) => Ok(lost),
        None => split_and_classify(problem, est, tool, &zmat, &dropped, &full),
    }
}

/// The lost directions in general: the null space split into layers (tool motion, base motion,
/// the rest), each dropped column assigned to one vector of the smallest layer that holds it, and
/// each classified against the similarity fields on the compressed tool Jacobian.
fn split_and_classify(
    problem: &Problem<'_>,
    est: &Estimate,
    tool: &ToolSample,
    zmat: &DMatrix<f64>,
    dropped: &[usize],
    full: &Words<'_>,
) -> Result<Vec<LostDirection>> {
    let (l, n_robot, scales) = (zmat.nrows(), full.n_robot, full.scales);
    let view = ToolView::new(problem, est, tool, full.yardstick)?;
    // Tool displacement (in units of ‖J_tool‖) and plane part of every per-column null vector.
    let disp_of = |z: &DVector<f64>| &view.j3 * DVector::from_fn(n_robot, |i, _| z[i] * scales[i]);
    let mut dmat = DMatrix::zeros(view.j3.nrows(), dropped.len());
    for jj in 0..dropped.len() {
        dmat.set_column(jj, &(disp_of(&zmat.column(jj).into_owned()) / view.yardstick));
    }
    let pmat = zmat.rows(n_robot, l - n_robot).into_owned();
    // Orthonormal basis of the tool fields a change of the base can make (rigid motions).
    let base = base_columns(problem);
    let base_basis = orthonormal_columns(&DMatrix::from_fn(view.j3.nrows(), base.len(), |i, j| {
        view.j3[(i, base[j])] * scales[base[j]]
    }));
    let mut chosen = split_into_layers(&dmat, &pmat, &base_basis)?;
    remove_base_motion(&mut chosen, &dmat, &base_basis)?;
    chosen.sort_by_key(|c| c.pivot);
    let words = Words { j3: &view.j3, ..*full };
    Ok(chosen
        .iter()
        .map(|a| words.direction(&view, full.columns[dropped[a.pivot]].clone(), a.layer, &(zmat * &a.y)))
        .collect())
}

/// Margin of the shortcut below: the bound it checks is taken against half the tolerance, so the
/// round-off between the full tool Jacobian it reads and the compressed one the layer split reads
/// can never put a direction on the other side of [`MOTION_TOLERANCE`].
const SHORTCUT_MARGIN: f64 = 0.5;

/// The lost directions when every one of them is a redundancy (the usual case: a joint-frame
/// model has many), without the layer split and its compression of the tool Jacobian.
///
/// The split's first layer is the null space of `[D; P]` (`D` the tool motions of the per-column
/// null vectors in units of ‖J_tool‖, `P` their plane parts), the vectors with `‖[D; P]·y‖ ≤
/// MOTION_TOLERANCE·‖y‖`. Its Frobenius norm bounds its largest singular value, so when
/// `‖[D; P]‖_F` is below the tolerance that layer is the whole space, the pivoting assigns every
/// dropped coordinate its own unit vector (exactly: each vector is 1 at its pivot and 0 at the
/// others', and every coordinate is a pivot), and the lost directions are the per-column null
/// vectors themselves, each a redundancy. The split would return the same directions in the same
/// order; `None` sends the case to it when the bound does not hold.
fn all_redundant(words: &Words<'_>, zmat: &DMatrix<f64>, dropped: &[usize]) -> Option<Vec<LostDirection>> {
    let (l, n_robot) = (zmat.nrows(), words.n_robot);
    let mut frobenius2 = zmat.rows(n_robot, l - n_robot).norm_squared();
    // The tool displacements of all per-column null vectors in one product (the tool Jacobian
    // has 3 rows per reading: one product instead of one per direction).
    let zs = faer::Mat::from_fn(n_robot, dropped.len(), |i, jj| zmat[(i, jj)] * words.scales[i]);
    let j3 = words.j3;
    let mut disp = faer::Mat::<f64>::zeros(j3.nrows(), dropped.len());
    let j3_view = faer::MatRef::from_column_major_slice(j3.as_slice(), j3.nrows(), j3.ncols());
    faer::linalg::matmul::matmul(disp.as_mut(), faer::Accum::Replace, j3_view, zs.as_ref(), 1.0, faer::Par::Seq);
    let tool: Vec<DVector<f64>> =
        (0..dropped.len()).map(|jj| DVector::from_iterator(j3.nrows(), disp.col(jj).iter().copied())).collect();
    for jz in &tool {
        frobenius2 += jz.norm_squared() / words.yardstick.powi(2);
    }
    // Refused before any direction is put in words: the layer split will word them.
    if frobenius2.sqrt() > SHORTCUT_MARGIN * MOTION_TOLERANCE {
        return None;
    }
    dropped
        .iter()
        .zip(tool)
        .enumerate()
        .map(|(jj, (&c, jz))| {
            let m = words.measure(Layer::Redundant, &zmat.column(jj).into_owned(), jz);
            let description = words.redundancy(&m)?;
            Some(LostDirection {
                parameter: words.columns[c].clone(),
                kind: LossKind::Redundant,
                description,
                combination: m.combination,
                tool_motion: m.motion.tool_motion,
            })
        })
        .collect()
}

/// The per-column null vectors `z_c` of `r` (columns of the result): 1 at dropped column `c`,
/// 0 at the other dropped ones, the kept columns solved for by least squares.
///
/// The kept columns are independent by construction (each was chosen with a component above the
/// rank threshold), so a QR solve gives the least-squares solution (no singular value to cut off).
fn null_vectors(r: MatRef<'_, f64>, identifiable: &[usize], dropped: &[usize]) -> DMatrix<f64> {
    let kept = faer::Mat::from_fn(r.nrows(), identifiable.len(), |i, j| r[(i, identifiable[j])]);
    let rhs = faer::Mat::from_fn(r.nrows(), dropped.len(), |i, jj| r[(i, dropped[jj])]);
    let solved = if identifiable.is_empty() { rhs } else { crate::linalg::lstsq(kept.as_ref(), rhs.as_ref()) };
    let mut zmat = DMatrix::zeros(r.ncols(), dropped.len());
    for (jj, &c) in dropped.iter().enumerate() {
        zmat[(c, jj)] = 1.0;
        for (kk, &j) in identifiable.iter().enumerate() {
            zmat[(j, jj)] = -solved[(kk, jj)];
        }
    }
    zmat
}

/// Splits the null space into nested layers and assigns each dropped coordinate to exactly one
/// vector of one layer (`dmat`: tool displacement of every per-column null vector, `pmat`: its
/// plane part, `base_basis`: the tool fields of base motions).
///
/// Several lost directions at once: the per-column null vectors mix the kinds of loss whenever
/// dropped columns are related among themselves (with a free base and estimated planes,
/// `link0.theta` would read as a rotation of the planes because `base.yaw`, which it is
/// redundant with, is dropped too, and gauge translations as "uniform scale" mixtures). So the
/// null space is split into nested subspaces ([`Layer`]) and each dropped column is assigned, by
/// pivoting on the dropped coordinates, to one vector of the smallest layer that holds it.
fn split_into_layers(dmat: &DMatrix<f64>, pmat: &DMatrix<f64>, base_basis: &DMatrix<f64>) -> Result<Vec<Assigned>> {
    let k = dmat.ncols();
    let off_base = std::cell::OnceCell::new();
    let off_base = || off_base.get_or_init(|| dmat - base_basis * (base_basis.transpose() * dmat));
    let mut chosen: Vec<Assigned> = vec![];
    for layer in [Layer::Redundant, Layer::BasePlanesFixed, Layer::Base, Layer::Any] {
        // Once every dropped coordinate is assigned (all redundant, the usual case) the larger
        // layers can add nothing: their SVDs are skipped.
        if chosen.len() == k {
            break;
        }
        let basis = match layer {
            Layer::Redundant => null_space(&stack_rows(dmat, pmat), MOTION_TOLERANCE)?,
            Layer::BasePlanesFixed => null_space(&stack_rows(off_base(), pmat), EXACT_NULL)?,
            Layer::Base => null_space(off_base(), EXACT_NULL)?,
            Layer::Any => DMatrix::identity(k, k),
        };
        let mut e = basis.clone();
        // Remove what earlier layers already account for: zero their pivot coordinates. The
        // earlier vectors restricted to their pivots form a unit lower-triangular matrix.
        if !chosen.is_empty() {
            let piv = DMatrix::from_fn(chosen.len(), chosen.len(), |i, j| chosen[j].y[chosen[i].pivot]);
            let prev = DMatrix::from_fn(k, chosen.len(), |i, j| chosen[j].y[i]);
            let at = DMatrix::from_fn(chosen.len(), e.ncols(), |i, j| e[(chosen[i].pivot, j)]);
            if let Some(c) = piv.lu().solve(&at) {
                e -= &prev * c;
            }
        }
        let want = basis.ncols().saturating_sub(chosen.len());
        let taken: Vec<usize> = chosen.iter().map(|c| c.pivot).collect();
        chosen.extend(pivot_vectors(e, &taken, want).into_iter().map(|(pivot, y)| Assigned { layer, pivot, y }));
    }
    Ok(chosen)
}

/// Gauss–Jordan with full pivoting on the coordinates not in `taken`: up to `want` vectors of
/// the span of `e`, each 1 at its own pivot coordinate and 0 at the others' pivots.
fn pivot_vectors(mut e: DMatrix<f64>, taken: &[usize], want: usize) -> Vec<(usize, DVector<f64>)> {
    let k = e.nrows();
    let mut used = vec![false; e.ncols()];
    let mut new: Vec<(usize, DVector<f64>)> = vec![];
    while new.len() < want {
        let mut best: Option<(usize, usize, f64)> = None;
        for j in (0..e.ncols()).filter(|&j| !used[j]) {
            for i in (0..k).filter(|&i| !taken.contains(&i) && !new.iter().any(|n| n.0 == i)) {
                if best.is_none_or(|b| e[(i, j)].abs() > b.2 * (1.0 + PIVOT_FLOOR)) {
                    best = Some((i, j, e[(i, j)].abs()));
                }
            }
        }
        let Some((i, j, size)) = best else { break };
        if size < PIVOT_FLOOR {
            break;
        }
        let col = e.column(j) / e[(i, j)];
        for jj in (0..e.ncols()).filter(|&jj| jj != j) {
            let f = e[(i, jj)];
            e.column_mut(jj).axpy(-f, &col, 1.0);
        }
        for (_, v) in new.iter_mut() {
            let f = v[i];
            v.axpy(-f, &col, 1.0);
        }
        used[j] = true;
        new.push((i, col));
    }
    new
}

/// Lost directions beyond the base motions: removes the motion of base + planes they carry
/// (with the gauge vectors) so their words describe what is really lost (e.g. scale).
fn remove_base_motion(chosen: &mut [Assigned], dmat: &DMatrix<f64>, base_basis: &DMatrix<f64>) -> Result<()> {
    let base_vectors: Vec<DVector<f64>> = chosen
        .iter()
        .filter(|c| matches!(c.layer, Layer::BasePlanesFixed | Layer::Base))
        .map(|c| c.y.clone())
        .collect();
    if base_vectors.is_empty() {
        return Ok(());
    }
    let yg = DMatrix::from_columns(&base_vectors);
    let dg = base_basis.transpose() * dmat * &yg;
    let dg_svd = crate::linalg::thin_svd(&dg)?;
    for c in chosen.iter_mut().filter(|c| c.layer == Layer::Any) {
        let du = base_basis.transpose() * (dmat * &c.y);
        c.y -= &yg * dg_svd.solve(&du, BASE_SOLVE_TOLERANCE);
    }
    Ok(())
}

/// Puts lost directions in words, measuring their tool motion with `j3` (the tool Jacobian at the
/// readings, or its compressed form: the same norms).
#[derive(Clone, Copy)]
struct Words<'a> {
    j3: &'a DMatrix<f64>,
    /// ‖J_tool‖₂ in the report's column scaling, the unit of every motion.
    yardstick: f64,
    scales: &'a [f64],
    columns: &'a [String],
    kinds: &'a [ColumnKind],
    n_robot: usize,
}

/// A lost direction measured: its motion, its coefficients and its tool displacement.
struct Measured {
    motion: Motion,
    /// Coefficients above [`COEFFICIENT_FLOOR`] and above [`NAMED_COEFFICIENT`], SI, largest first.
    combination: Vec<(String, f64)>,
    named: Vec<(String, f64)>,
    /// Tool displacement of the direction (SI, normalised to a largest coefficient of 1).
    disp: DVector<f64>,
}

impl Words<'_> {
    /// The lost direction `z` (over all columns, scaled) of unknown `parameter`, found in `layer`.
    fn direction(&self, view: &ToolView, parameter: String, layer: Layer, z: &DVector<f64>) -> LostDirection {
        let jz = self.j3 * DVector::from_fn(self.n_robot, |i, _| z[i] * self.scales[i]);
        let m = self.measure(layer, z, jz);
        let (kind, description) = match self.redundancy(&m) {
            Some(words) => (LossKind::Redundant, words),
            None => self.classify(view, &m.motion, &m.named, &m.disp),
        };
        LostDirection { parameter, kind, description, combination: m.combination, tool_motion: m.motion.tool_motion }
    }

    /// Coefficients, tool displacement and motion of the direction `z` found in `layer`, whose
    /// tool displacement is `jz` (`J_tool` times its robot part, unscaled to SI).
    fn measure(&self, layer: Layer, z: &DVector<f64>, jz: DVector<f64>) -> Measured {
        let (l, n_robot, columns) = (z.len(), self.n_robot, self.columns);
        let zmax = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let delta: Vec<f64> = z.iter().zip(self.scales).map(|(x, s)| x / zmax * s).collect();
        let above = |floor: f64| {
            let mut v: Vec<(String, f64)> =
                (0..l).filter(|&j| (z[j] / zmax).abs() > floor).map(|j| (columns[j].clone(), delta[j])).collect();
            largest_first(&mut v);
            v
        };
        let combination = above(COEFFICIENT_FLOOR);
        let named = above(NAMED_COEFFICIENT);
        let disp = jz / zmax;
        // The checked motion, in the scaled coordinates the tolerance is stated in.
        let z_norm = z.iter().map(|x| (x / zmax).powi(2)).sum::<f64>().sqrt();
        let tool_motion = disp.norm() / (self.yardstick * z_norm);
        let motion = Motion {
            layer,
            tool_motion,
            has_plane_part: (n_robot..l).any(|j| (z[j] / zmax).abs() > NAMED_COEFFICIENT),
            // Whether the estimated planes follow at all: a rigid motion whose plane part is
            // small (an estimated plane nearly parallel to the motion) is still a gauge, not a loss.
            moves_a_plane: (n_robot..l).any(|j| (z[j] / zmax).abs() > EXACT_NULL),
        };
        Measured { motion, combination, named, disp }
    }

    /// The words of a redundancy when the measured direction is one: it does not move the tool,
    /// and it lies in the redundant layer or moves no estimated plane.
    fn redundancy(&self, m: &Measured) -> Option<String> {
        let motion = &m.motion;
        if motion.tool_motion > MOTION_TOLERANCE || (motion.layer != Layer::Redundant && motion.has_plane_part) {
            return None;
        }
        let mut words = redundancy_words(&m.named, self.kinds, self.columns);
        if motion.tool_motion > EXACT_NULL {
            words += &format!(
                " (nearly: it moves the tool by {:.1e} of ‖J_tool‖, below the tolerance {MOTION_TOLERANCE:.0e})",
                motion.tool_motion
            );
        }
        Some(words)
    }

    /// The kind of a lost direction and its words (module docs), from its motion, its named
    /// coefficients and its tool displacement `disp` (SI).
    fn classify(
        &self,
        view: &ToolView,
        m: &Motion,
        named: &[(String, f64)],
        disp: &DVector<f64>,
    ) -> (LossKind, String) {
        let names = named.iter().map(|x| x.0.as_str()).collect::<Vec<_>>().join(", ");
        if m.tool_motion <= MOTION_TOLERANCE {
            return (
                LossKind::Unobservable,
                format!(
                    "the touches do not fix the estimated plane coordinates {names} (too few or collinear touches)"
                ),
            );
        }
        let coeffs = view.similarity_svd.solve(disp, SOLVE_TOLERANCE);
        let fit = (&view.similarity * &coeffs - disp).norm() / disp.norm();
        let against_plane = if m.has_plane_part {
            " against the estimated plane(s): they were its only reference; touch a known plane, or fix one of them"
        } else {
            ""
        };
        if fit < SIMILARITY_FIT {
            let (words, similarity) = similarity_words(&coeffs, &view.tips, view.meet.as_ref(), &view.known_normals);
            return match similarity {
                Similarity::Scale => (
                    LossKind::Scale,
                    format!(
                        "{words}: every touch stays on its plane, so the touches cannot fix the robot's size; fix one length, or add a known plane that does not pass through the centre ({names})"
                    ),
                ),
                // A motion of the base that the estimated planes follow is a gauge even when a
                // known plane is touched (it then keeps the known planes in place: the frame they
                // leave free is a choice). A motion the planes do not follow is a gauge only when
                // nothing known pins the frame.
                Similarity::Rigid if m.layer != Layer::Any && (m.moves_a_plane || !view.known_datum) => {
                    let keeping = if view.known_datum { ", keeping the known plane(s) in place" } else { "" };
                    (
                        LossKind::Gauge,
                        format!("{words} of the base together with the estimated planes{keeping} ({names})"),
                    )
                }
                Similarity::Rigid if m.has_plane_part => (
                    LossKind::MissingReference,
                    format!("{words} of the tool by robot parameters{against_plane} ({names})"),
                ),
                Similarity::Rigid => {
                    (LossKind::Unobservable, format!("{words} of the tool, invisible to these measurements ({names})"))
                }
            };
        }
        if m.has_plane_part {
            (LossKind::MissingReference, format!("a motion of the tool{against_plane} ({names})"))
        } else {
            (
                LossKind::Unobservable,
                format!("a motion of the tool parallel to the planes, invisible to their normals ({names})"),
            )
        }
    }
}

/// What a lost direction does, as the classification reads it.
struct Motion {
    layer: Layer,
    /// `‖J_tool v‖ / (‖J_tool‖₂·‖v‖)` in the scaled columns.
    tool_motion: f64,
    /// Whether it moves an estimated plane's coordinate enough to be named.
    has_plane_part: bool,
    /// Whether it moves an estimated plane at all.
    moves_a_plane: bool,
}

/// Relative size at which a direction counts as an exact null vector of a layer (round-off of
/// structural losses sits near 1e-12).
const EXACT_NULL: f64 = 1e-6;

/// Orthonormal basis of the range of `a` (modified Gram–Schmidt, twice; columns that add less
/// than 1e-9 of their own norm are dependent and skipped).
fn orthonormal_columns(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut basis: Vec<DVector<f64>> = vec![];
    for j in 0..a.ncols() {
        let original = a.column(j).into_owned();
        let mut v = original.clone();
        for _ in 0..2 {
            for b in &basis {
                let d = b.dot(&v);
                v.axpy(-d, b, 1.0);
            }
        }
        if v.norm() > 1e-9 * original.norm() {
            basis.push(v.normalize());
        }
    }
    if basis.is_empty() { DMatrix::zeros(a.nrows(), 0) } else { DMatrix::from_columns(&basis) }
}

/// `[a; b]` (same column count).
fn stack_rows(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols());
    out.rows_mut(0, a.nrows()).copy_from(a);
    out.rows_mut(a.nrows(), b.nrows()).copy_from(b);
    out
}

/// Orthonormal basis (columns) of the vectors `y` with `‖a·y‖ ≤ tol·‖y‖`.
fn null_space(a: &DMatrix<f64>, tol: f64) -> Result<DMatrix<f64>> {
    let k = a.ncols();
    // Pad to at least k rows so the SVD returns all k right singular vectors.
    let padded = if a.nrows() < k { stack_rows(a, &DMatrix::zeros(k - a.nrows(), k)) } else { a.clone() };
    let svd = crate::linalg::thin_svd(&padded)?;
    let null: Vec<usize> = (0..svd.s.len()).filter(|&i| svd.s[i] <= tol).collect();
    Ok(DMatrix::from_fn(k, null.len(), |i, j| svd.v[(i, null[j])]))
}

fn redundancy_words(combination: &[(String, f64)], kinds: &[ColumnKind], columns: &[String]) -> String {
    let kind_of = |name: &str| columns.iter().position(|c| c == name).map(|i| kinds[i]);
    match combination {
        [(a, x), (b, y)] => {
            let both_angles = kind_of(a) == Some(ColumnKind::Angle) && kind_of(b) == Some(ColumnKind::Angle);
            let both_lengths = kind_of(a) == Some(ColumnKind::Length) && kind_of(b) == Some(ColumnKind::Length);
            let ratio = -x / y;
            if both_angles && (ratio.abs() - 1.0).abs() < 1e-6 {
                format!("{a} and {b} turn about the same axis")
            } else if both_lengths && (ratio.abs() - 1.0).abs() < 1e-6 {
                format!("{a} and {b} translate along the same line")
            } else {
                format!(
                    "{a} and {b} move the tool point identically (a change of {a} equals {:.4} × that change of {b}, SI units)",
                    1.0 / ratio
                )
            }
        }
        [(a, _)] => format!("{a} does not move the tool point"),
        _ => {
            let names: Vec<&str> = combination.iter().map(|x| x.0.as_str()).collect();
            format!("{} combine to no motion of the tool point", names.join(", "))
        }
    }
}

/// What a similarity field `s·r + ω × r + v` is.
enum Similarity {
    /// A uniform scaling (`s` dominates).
    Scale,
    /// A rotation or translation.
    Rigid,
}

/// Words for the similarity field `s·r + ω × r + v`, and which kind of field it is.
fn similarity_words(
    a: &DVector<f64>,
    tips: &[Vector3<f64>],
    meet: Option<&Vector3<f64>>,
    normals: &[Vector3<f64>],
) -> (String, Similarity) {
    let s = a[0];
    let w = Vector3::new(a[1], a[2], a[3]);
    let v = Vector3::new(a[4], a[5], a[6]);
    let reach = (tips.iter().map(|p| p.norm_squared()).sum::<f64>() / tips.len().max(1) as f64).sqrt().max(1e-3);
    let (ms, mw, mv) = (s.abs() * reach, w.norm() * reach, v.norm());
    let top = ms.max(mw).max(mv);
    if ms >= 1e-3 * top && ms >= mw {
        let centre = -v / s;
        let at_meet = meet.is_some_and(|p| (p - centre).norm() < 1e-3);
        let words = format!(
            "uniform scale about {}{}",
            fmt_mm(&centre),
            if at_meet { ", the point where the planes meet" } else { "" }
        );
        (words, Similarity::Scale)
    } else if mw >= 1e-3 * top {
        let u = w.normalize();
        let through = w.cross(&v) / w.norm_squared();
        let about_normal = normals.iter().any(|n| n.cross(&u).norm() < 1e-6);
        let words = format!(
            "rotation about the axis {} through {}{}",
            fmt_dir(&u),
            fmt_mm(&through),
            if about_normal { " (about a plane normal)" } else { "" }
        );
        (words, Similarity::Rigid)
    } else {
        let u = v.normalize();
        let parallel = !normals.is_empty() && normals.iter().all(|n| n.dot(&u).abs() < 1e-6);
        (
            format!(
                "translation along {}{}",
                fmt_dir(&u),
                if parallel { ", parallel to every known plane" } else { "" }
            ),
            Similarity::Rigid,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::{DEFAULT_RANK_TOLERANCE, Scaling, column_scales, select_columns};
    use super::*;
    use crate::measure::{DataSet, Layout, PlaneEntry};
    use crate::model::{PumaOptions, puma560};
    use crate::simulate::{Sampling, place_touches, stream_rng};
    use crate::{Model, Plane};
    use proptest::prelude::*;

    /// Heights (m) and tilts (deg) of the planes the cases draw from: the study's set-up I and a
    /// fourth plate.
    const PLATES: [(f64, f64, f64); 4] = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0), (0.2, 0.0, 25.0)];

    /// The lost directions of a PUMA 560 data set both ways, as the analysis finds them at the
    /// nominal values: through the shortcut (`None` when it refuses) and through the layer split.
    fn both_ways(
        model: &Model,
        planes: &[PlaneEntry],
        scaling: Scaling,
        seed: u64,
    ) -> (Option<Vec<LostDirection>>, Vec<LostDirection>) {
        let mut rng = stream_rng(seed, &[]);
        let mut data = DataSet::new(model.n_joints(), planes.to_vec());
        for (s, entry) in planes.iter().enumerate() {
            for q in place_touches(model, &entry.plane, 12, &Sampling::default(), &mut rng).unwrap().joints {
                data.add_touch(s, &q).unwrap();
            }
        }
        let layout = Layout::new(&data, model.free_indices());
        let problem = Problem::new(model, &data, &layout).unwrap();
        let est = Estimate::initial(model, &data);
        let l = layout.n_cols();
        let raw = problem.reduce(&est, &(0..l).collect::<Vec<_>>(), None, None);
        let scales = column_scales(&raw.r, scaling);
        let r = faer::Mat::from_fn(l, l, |i, j| raw.r[(i, j)] * scales[j]);
        let sv = crate::linalg::svd_values(r.as_ref()).unwrap();
        let threshold = DEFAULT_RANK_TOLERANCE * sv[0];
        let rank = sv.iter().filter(|&&s| s > threshold).count();
        let identifiable = select_columns(r.as_ref(), &[], rank, threshold);
        let dropped: Vec<usize> = (0..l).filter(|c| !identifiable.contains(c)).collect();
        let (columns, kinds) = (layout.column_names(model, &data), layout.column_kinds(model));
        let tool = ToolSample::new(&problem, &est);
        let zmat = null_vectors(r.as_ref(), &identifiable, &dropped);
        let yardstick = tool.yardstick(&scales);
        let n_robot = layout.robot.len();
        let words = Words { j3: &tool.j3, yardstick, scales: &scales, columns: &columns, kinds: &kinds, n_robot };
        (
            all_redundant(&words, &zmat, &dropped),
            split_and_classify(&problem, &est, &tool, &zmat, &dropped, &words).unwrap(),
        )
    }

    proptest! {
        /// Combinations with equal sizes in exact arithmetic (±1, ±0.5: angles about one axis,
        /// a half-ratio pair; and ties at any size, which sit anywhere relative to the largest)
        /// among distinct ones: moving every coefficient by up to 64 units of round-off (far
        /// below the resolution) never changes the order of the words, and the sizes are
        /// non-increasing.
        #[test]
        fn round_off_does_not_reorder_a_combination(
            tie in 0.01..2.0f64,
            picks in prop::collection::vec(0usize..4, 1..8),
            others in prop::collection::vec(0.01..2.0f64, 8),
            signs in prop::collection::vec(any::<bool>(), 8),
            ulps in prop::collection::vec(-64i64..=64, 8),
        ) {
            let sizes: Vec<f64> =
                picks.iter().zip(&others).map(|(&p, &o)| [1.0, 0.5, tie, o][p]).collect();
            let exact: Vec<(String, f64)> = sizes
                .iter()
                .zip(&signs)
                .enumerate()
                .map(|(i, (x, &neg))| (format!("c{i}"), if neg { -x } else { *x }))
                .collect();
            let mut moved: Vec<(String, f64)> = exact
                .iter()
                .zip(&ulps)
                .map(|((n, x), &u)| (n.clone(), f64::from_bits((x.to_bits() as i64 + u) as u64)))
                .collect();
            let mut exact = exact;
            largest_first(&mut exact);
            largest_first(&mut moved);
            let order = |v: &[(String, f64)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
            prop_assert_eq!(order(&exact), order(&moved));
            prop_assert!(exact.windows(2).all(|w| w[0].1.abs() >= w[1].1.abs() * (1.0 - 1e-9)));
        }
    }

    /// Two equal sizes one unit of round-off apart, at a place where rounding to a grid of the
    /// resolution would split them (the boundary sought near ½ of the largest), keep their
    /// column order: only a real difference of the resolution separates a tie.
    #[test]
    fn a_tie_across_a_grid_boundary_keeps_its_order() {
        let on_grid = |x: f64| (x / TIE_RESOLUTION).round();
        let t = std::iter::successors(Some(0.5f64), |x| Some(f64::from_bits(x.to_bits() + 1)))
            .take(1 << 16)
            .find(|&x| on_grid(x) != on_grid(f64::from_bits(x.to_bits() + 1)))
            .expect("a grid boundary within 2^16 units of round-off of ½");
        let moved = f64::from_bits(t.to_bits() + 1);
        // The later column is the one round-off made larger: a grid puts it first.
        let mut v = vec![("c0".to_string(), t), ("c1".to_string(), moved), ("c2".to_string(), 1.0)];
        largest_first(&mut v);
        let order: Vec<&str> = v.iter().map(|x| x.0.as_str()).collect();
        assert_eq!(order, ["c2", "c0", "c1"]);
    }

    fn plates(estimated: &[bool]) -> Vec<PlaneEntry> {
        PLATES
            .iter()
            .zip(estimated)
            .enumerate()
            .map(|(i, (&(h, ax, ay), &estimated))| PlaneEntry {
                name: format!("P{i}"),
                plane: Plane::from_height_and_tilts(h, ax.to_radians(), ay.to_radians()),
                estimated,
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// Whenever the shortcut answers, the layer split gives the same lost directions: the
        /// same unknowns in the same order, kinds, words and combinations, and the same tool
        /// motions to round-off (the split measures them on the compressed tool Jacobian). Random
        /// free sets of the PUMA's 40 parameters, 3–4 plates each known or estimated, both scalings.
        #[test]
        fn the_shortcut_gives_what_the_layer_split_gives(
            free_bits in prop::collection::vec(any::<bool>(), 40),
            estimated in prop::collection::vec(prop::bool::weighted(0.2), 4),
            n_planes in 3usize..=4,
            unit_columns in any::<bool>(),
            seed in 0u64..1000,
        ) {
            let nominal = puma560(PumaOptions::default()).unwrap().with_free(&["*"], true).unwrap();
            let held: Vec<String> = nominal.parameters().iter().zip(&free_bits).filter(|(_, b)| !**b).map(|(p, _)| p.name.clone()).collect();
            let model = nominal.with_free(&held.iter().map(String::as_str).collect::<Vec<_>>(), false).unwrap();
            let scaling = if unit_columns { Scaling::UnitColumns } else { Scaling::Si };
            let planes = plates(&estimated[..n_planes]);
            let (short, split) = both_ways(&model, &planes, scaling, seed);
            let Some(short) = short else {
                // The usual case must take the shortcut: exact redundancies with known plates.
                let exact = split.iter().all(|l| l.kind == LossKind::Redundant && l.tool_motion <= EXACT_NULL);
                prop_assert!(!exact || planes.iter().any(|p| p.estimated), "refused exact redundancies: {split:?}");
                return Ok(());
            };
            prop_assert_eq!(short.len(), split.len());
            for (a, b) in short.iter().zip(&split) {
                prop_assert_eq!((&a.parameter, a.kind, &a.description), (&b.parameter, b.kind, &b.description));
                prop_assert!((a.tool_motion - b.tool_motion).abs() <= 1e-9 * a.tool_motion.max(b.tool_motion) + 1e-12, "{a:?} vs {b:?}");
                prop_assert_eq!(a.combination.len(), b.combination.len());
                for (x, y) in a.combination.iter().zip(&b.combination) {
                    prop_assert!(x.0 == y.0 && x.1 == y.1, "{a:?} vs {b:?}");
                }
            }
        }
    }

    /// With every plate estimated the losses include the gauge and the scale: the shortcut
    /// refuses and the layer split names them.
    #[test]
    fn the_shortcut_refuses_when_a_loss_moves_the_tool() {
        let model = puma560(PumaOptions::default()).unwrap().with_free(&["*"], true).unwrap();
        let (short, split) = both_ways(&model, &plates(&[true; 3]), Scaling::UnitColumns, 3);
        assert!(short.is_none());
        assert!(split.iter().any(|l| l.kind == LossKind::Gauge), "{split:?}");
        // And with known plates the PUMA's losses are all redundancies, which it answers.
        let (short, _) = both_ways(&model, &plates(&[false; 3]), Scaling::UnitColumns, 3);
        assert!(short.is_some_and(|l| !l.is_empty() && l.iter().all(|l| l.kind == LossKind::Redundant)));
    }
}
