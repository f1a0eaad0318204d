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
}

impl ToolSample {
    pub(super) fn new(problem: &Problem<'_>, est: &Estimate) -> Self {
        let n_robot = problem.layout.robot.len();
        let stride = (problem.data.n_touches() + problem.data.n_points()).div_ceil(EXPLAIN_READINGS);
        let (tips, stack) = problem.point_jacobian_stack(est, stride);
        // Without robot columns (only planes estimated) the Jacobian is 3·readings × 0.
        let j3 = if n_robot == 0 {
            DMatrix::zeros(3 * tips.len(), 0)
        } else {
            DMatrix::from_row_slice(3 * tips.len(), n_robot, &stack)
        };
        ToolSample { j3, tips }
    }
}

/// Robot columns that move the whole arm as one body: the parameters up to and including the
/// first joint's own motion (a change of the base, the choice of frame a gauge may shift).
pub(super) fn base_columns(problem: &Problem<'_>) -> Vec<usize> {
    let motions = &problem.model.motions;
    let first_joint = motions.iter().position(|m| m.joint.is_some()).unwrap_or(motions.len());
    problem.layout.robot.iter().enumerate().filter(|(_, i)| **i <= first_joint).map(|(c, _)| c).collect()
}

/// Spectral norm of the column-scaled tool Jacobian, the yardstick of [`MOTION_TOLERANCE`].
pub(super) fn tool_norm(j3: &DMatrix<f64>, scales: &[f64]) -> f64 {
    if j3.is_empty() {
        return f64::MIN_POSITIVE;
    }
    let scaled = DMatrix::from_fn(j3.nrows(), j3.ncols(), |i, j| j3[(i, j)] * scales[j]);
    scaled.singular_values().max().max(f64::MIN_POSITIVE)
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
    similarity_svd: nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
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
    fn new(problem: &Problem<'_>, est: &Estimate, tool: &ToolSample, scales: &[f64]) -> Self {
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
        let yardstick = tool_norm(&j3, scales);
        let similarity_svd = similarity.clone().svd(true, true);
        let data = problem.data;
        let known_touched =
            || data.planes().iter().zip(data.touches_per_plane()).filter(|(p, n)| !p.estimated && *n > 0);
        let known_datum = data.n_points() > 0 || known_touched().next().is_some();
        let known_normals = known_touched().map(|(p, _)| p.plane.normal()).collect();
        ToolView {
            j3,
            tips: tips.clone(),
            yardstick,
            similarity,
            similarity_svd,
            meet: planes_meeting_point(problem, est),
            known_datum,
            known_normals,
        }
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
/// and classifies the tool motion of each lost direction (module docs).
#[allow(clippy::too_many_arguments)]
pub(super) fn lost_directions(
    problem: &Problem<'_>,
    est: &Estimate,
    tool: &ToolSample,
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
    let view = ToolView::new(problem, est, tool, scales);
    let zmat = null_vectors(r, identifiable, &dropped);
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
    let mut chosen = split_into_layers(&dmat, &pmat, &base_basis);
    remove_base_motion(&mut chosen, &dmat, &base_basis);
    chosen.sort_by_key(|c| c.pivot);
    let words = Words { view: &view, scales, columns, kinds, n_robot };
    Ok(chosen.iter().map(|a| words.direction(columns[dropped[a.pivot]].clone(), a.layer, &(&zmat * &a.y))).collect())
}

/// The per-column null vectors `z_c` of `r` (columns of the result): 1 at dropped column `c`,
/// 0 at the other dropped ones, the kept columns solved for.
fn null_vectors(r: MatRef<'_, f64>, identifiable: &[usize], dropped: &[usize]) -> DMatrix<f64> {
    let kept = DMatrix::from_fn(r.nrows(), identifiable.len(), |i, j| r[(i, identifiable[j])]);
    let kept_svd = kept.svd(true, true);
    let mut zmat = DMatrix::zeros(r.ncols(), dropped.len());
    for (jj, &c) in dropped.iter().enumerate() {
        let rc = DVector::from_fn(r.nrows(), |i, _| r[(i, c)]);
        let a = kept_svd.solve(&rc, SOLVE_TOLERANCE).unwrap_or_else(|_| DVector::zeros(identifiable.len()));
        zmat[(c, jj)] = 1.0;
        for (kk, &j) in identifiable.iter().enumerate() {
            zmat[(j, jj)] = -a[kk];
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
fn split_into_layers(dmat: &DMatrix<f64>, pmat: &DMatrix<f64>, base_basis: &DMatrix<f64>) -> Vec<Assigned> {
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
            Layer::Redundant => null_space(&stack_rows(dmat, pmat), MOTION_TOLERANCE),
            Layer::BasePlanesFixed => null_space(&stack_rows(off_base(), pmat), EXACT_NULL),
            Layer::Base => null_space(off_base(), EXACT_NULL),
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
    chosen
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
fn remove_base_motion(chosen: &mut [Assigned], dmat: &DMatrix<f64>, base_basis: &DMatrix<f64>) {
    let base_vectors: Vec<DVector<f64>> = chosen
        .iter()
        .filter(|c| matches!(c.layer, Layer::BasePlanesFixed | Layer::Base))
        .map(|c| c.y.clone())
        .collect();
    if base_vectors.is_empty() {
        return;
    }
    let yg = DMatrix::from_columns(&base_vectors);
    let dg = base_basis.transpose() * dmat * &yg;
    let dg_svd = dg.svd(true, true);
    for c in chosen.iter_mut().filter(|c| c.layer == Layer::Any) {
        let du = base_basis.transpose() * (dmat * &c.y);
        if let Ok(x) = dg_svd.solve(&du, BASE_SOLVE_TOLERANCE) {
            c.y -= &yg * x;
        }
    }
}

/// Puts lost directions in words.
struct Words<'a> {
    view: &'a ToolView,
    scales: &'a [f64],
    columns: &'a [String],
    kinds: &'a [ColumnKind],
    n_robot: usize,
}

impl Words<'_> {
    /// The lost direction `z` (over all columns, scaled) of unknown `parameter`, found in `layer`.
    fn direction(&self, parameter: String, layer: Layer, z: &DVector<f64>) -> LostDirection {
        let (l, n_robot, columns) = (z.len(), self.n_robot, self.columns);
        let zmax = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let delta: Vec<f64> = z.iter().zip(self.scales).map(|(x, s)| x / zmax * s).collect();
        let above = |floor: f64| {
            let mut v: Vec<(String, f64)> =
                (0..l).filter(|&j| (z[j] / zmax).abs() > floor).map(|j| (columns[j].clone(), delta[j])).collect();
            v.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
            v
        };
        let combination = above(COEFFICIENT_FLOOR);
        let named = above(NAMED_COEFFICIENT);
        let disp = &self.view.j3 * DVector::from_fn(n_robot, |i, _| delta[i]);
        // The checked motion, in the scaled coordinates the tolerance is stated in.
        let z_norm = z.iter().map(|x| (x / zmax).powi(2)).sum::<f64>().sqrt();
        let tool_motion = disp.norm() / (self.view.yardstick * z_norm);
        let motion = Motion {
            layer,
            tool_motion,
            has_plane_part: (n_robot..l).any(|j| (z[j] / zmax).abs() > NAMED_COEFFICIENT),
            // Whether the estimated planes follow at all: a rigid motion whose plane part is
            // small (an estimated plane nearly parallel to the motion) is still a gauge, not a loss.
            moves_a_plane: (n_robot..l).any(|j| (z[j] / zmax).abs() > EXACT_NULL),
        };
        let (kind, description) = self.classify(&motion, &named, &disp);
        LostDirection { parameter, kind, description, combination, tool_motion }
    }

    /// The kind of a lost direction and its words (module docs), from its motion, its named
    /// coefficients and its tool displacement `disp` (SI).
    fn classify(&self, m: &Motion, named: &[(String, f64)], disp: &DVector<f64>) -> (LossKind, String) {
        let names = named.iter().map(|x| x.0.as_str()).collect::<Vec<_>>().join(", ");
        let moves = m.tool_motion > MOTION_TOLERANCE;
        if !moves && (m.layer == Layer::Redundant || !m.has_plane_part) {
            let mut words = redundancy_words(named, self.kinds, self.columns);
            if m.tool_motion > EXACT_NULL {
                words += &format!(
                    " (nearly: it moves the tool by {:.1e} of ‖J_tool‖, below the tolerance {MOTION_TOLERANCE:.0e})",
                    m.tool_motion
                );
            }
            return (LossKind::Redundant, words);
        }
        if !moves {
            return (
                LossKind::Unobservable,
                format!(
                    "the touches do not fix the estimated plane coordinates {names} (too few or collinear touches)"
                ),
            );
        }
        let view = self.view;
        let coeffs = view.similarity_svd.solve(disp, SOLVE_TOLERANCE).unwrap_or_else(|_| DVector::zeros(7));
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
fn null_space(a: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
    let k = a.ncols();
    // Pad to at least k rows so the SVD returns all k right singular vectors.
    let padded = if a.nrows() < k { stack_rows(a, &DMatrix::zeros(k - a.nrows(), k)) } else { a.clone() };
    let svd = padded.svd(false, true);
    let vt = svd.v_t.expect("requested");
    let null: Vec<usize> = (0..svd.singular_values.len()).filter(|&i| svd.singular_values[i] <= tol).collect();
    DMatrix::from_fn(k, null.len(), |i, j| vt[(null[j], i)])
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
