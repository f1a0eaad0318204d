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

/// The tool-point Jacobians (`3·readings × robot columns`, SI) and tool points at the readings
/// used to classify lost directions (every k-th one beyond [`EXPLAIN_READINGS`]).
pub(super) fn tool_jacobian(problem: &Problem<'_>, est: &Estimate) -> (DMatrix<f64>, Vec<Vector3<f64>>) {
    let n_robot = problem.layout.robot.len();
    let stride = (problem.data.n_touches() + problem.data.n_points()).div_ceil(EXPLAIN_READINGS);
    let tips = problem.tool_points(est, stride);
    let stack = problem.point_jacobian_stack(est, stride);
    // Without robot columns (only planes estimated) the Jacobian is 3·readings × 0.
    let j3 = if n_robot == 0 { DMatrix::zeros(3 * tips.len(), 0) } else { DMatrix::from_row_slice(3 * tips.len(), n_robot, &stack) };
    (j3, tips)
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

#[allow(clippy::too_many_arguments)]
pub(super) fn lost_directions(
    problem: &Problem<'_>,
    est: &Estimate,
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
    let kept = DMatrix::from_fn(r.nrows(), identifiable.len(), |i, j| r[(i, identifiable[j])]);
    let kept_svd = kept.clone().svd(true, true);
    let n_robot = problem.layout.robot.len();
    let (j3, tips) = tool_jacobian(problem, est);
    let n_read = tips.len();
    let yardstick = tool_norm(&j3, scales);
    // Similarity fields: D_i = s·r_i + ω × r_i + v.
    let g = DMatrix::from_fn(3 * n_read, 7, |row, col| {
        let (i, a) = (row / 3, row % 3);
        let p = tips[i];
        match col {
            0 => p[a],
            1..=3 => Vector3::ith(col - 1, 1.0).cross(&p)[a],
            _ => f64::from(u8::from(col - 4 == a)),
        }
    });
    let g_svd = g.clone().svd(true, true);
    let meet = planes_meeting_point(problem, est);
    let known_datum = problem.data.n_points() > 0
        || problem.data.planes().iter().zip(problem.data.touches_per_plane()).any(|(p, n)| !p.estimated && n > 0);
    let known_normals: Vec<Vector3<f64>> = problem
        .data
        .planes()
        .iter()
        .zip(problem.data.touches_per_plane())
        .filter(|(p, n)| !p.estimated && *n > 0)
        .map(|(p, _)| p.plane.normal())
        .collect();

    // Several lost directions at once: the per-column null vectors `z_c` (1 at dropped column c,
    // 0 at the other dropped ones, kept columns solved for) mix the kinds of loss whenever dropped
    // columns are related among themselves (with a free base and estimated planes, `link0.theta`
    // would read as a rotation of the planes because `base.yaw`, which it is redundant with, is
    // dropped too, and gauge translations as "uniform scale" mixtures). The null space is therefore
    // split into nested subspaces — no tool motion and no plane change (redundant) ⊆ a motion of
    // the base with no plane change ⊆ a motion of the base ⊆ all — and each dropped column is
    // assigned (by pivoting on the dropped coordinates) to exactly one vector of one layer.
    let k = dropped.len();
    let mut zmat = DMatrix::zeros(l, k);
    for (jj, &c) in dropped.iter().enumerate() {
        let rc = DVector::from_fn(r.nrows(), |i, _| r[(i, c)]);
        let a = kept_svd.solve(&rc, 1e-12).unwrap_or_else(|_| DVector::zeros(identifiable.len()));
        zmat[(c, jj)] = 1.0;
        for (kk, &j) in identifiable.iter().enumerate() {
            zmat[(j, jj)] = -a[kk];
        }
    }
    // Tool displacement (in units of ‖J_tool‖) and plane part of every per-column null vector.
    let disp_of = |z: &DVector<f64>| &j3 * DVector::from_fn(n_robot, |i, _| z[i] * scales[i]);
    let mut dmat = DMatrix::zeros(3 * n_read, k);
    for jj in 0..k {
        dmat.set_column(jj, &(disp_of(&zmat.column(jj).into_owned()) / yardstick));
    }
    let pmat = zmat.rows(n_robot, l - n_robot).into_owned();
    // Orthonormal basis of the tool fields a change of the base can make (rigid motions).
    let base = base_columns(problem);
    let base_basis = orthonormal_columns(&DMatrix::from_fn(3 * n_read, base.len(), |i, j| j3[(i, base[j])] * scales[base[j]]));
    let off_base = &dmat - &base_basis * (base_basis.transpose() * &dmat);
    let layers = [
        null_space(&stack_rows(&dmat, &pmat), MOTION_TOLERANCE),
        null_space(&stack_rows(&off_base, &pmat), EXACT_NULL),
        null_space(&off_base, EXACT_NULL),
        DMatrix::identity(k, k),
    ];
    // (layer, pivot = index into `dropped`, coefficient vector over the dropped coordinates)
    let mut chosen: Vec<(usize, usize, DVector<f64>)> = vec![];
    for (layer, basis) in layers.iter().enumerate() {
        let mut e = basis.clone();
        // Remove what earlier layers already account for: zero their pivot coordinates. The
        // earlier vectors restricted to their pivots form a unit lower-triangular matrix.
        if !chosen.is_empty() {
            let piv = DMatrix::from_fn(chosen.len(), chosen.len(), |i, j| chosen[j].2[chosen[i].1]);
            let prev = DMatrix::from_fn(k, chosen.len(), |i, j| chosen[j].2[i]);
            let at = DMatrix::from_fn(chosen.len(), e.ncols(), |i, j| e[(chosen[i].1, j)]);
            if let Some(c) = piv.lu().solve(&at) {
                e -= &prev * c;
            }
        }
        let want = basis.ncols().saturating_sub(chosen.len());
        let mut used = vec![false; e.ncols()];
        let mut new: Vec<(usize, DVector<f64>)> = vec![];
        while new.len() < want {
            // Gauss–Jordan with full pivoting on the coordinates not yet pivots.
            let mut best: Option<(usize, usize, f64)> = None;
            for j in (0..e.ncols()).filter(|&j| !used[j]) {
                for i in (0..k).filter(|&i| !chosen.iter().any(|c| c.1 == i) && !new.iter().any(|n| n.0 == i)) {
                    if best.is_none_or(|b| e[(i, j)].abs() > b.2 * (1.0 + 1e-9)) {
                        best = Some((i, j, e[(i, j)].abs()));
                    }
                }
            }
            let Some((i, j, size)) = best else { break };
            if size < 1e-9 {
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
        chosen.extend(new.into_iter().map(|(i, v)| (layer, i, v)));
    }
    // Lost directions beyond the base motions: remove the motion of base + planes they carry
    // (with the gauge vectors) so their words describe what is really lost (e.g. scale).
    let base_vectors: Vec<DVector<f64>> = chosen.iter().filter(|c| c.0 == 1 || c.0 == 2).map(|c| c.2.clone()).collect();
    if !base_vectors.is_empty() {
        let yg = DMatrix::from_columns(&base_vectors);
        let dg = base_basis.transpose() * &dmat * &yg;
        let dg_svd = dg.svd(true, true);
        for c in chosen.iter_mut().filter(|c| c.0 == 3) {
            let du = base_basis.transpose() * (&dmat * &c.2);
            if let Ok(x) = dg_svd.solve(&du, 1e-9) {
                c.2 -= &yg * x;
            }
        }
    }
    chosen.sort_by_key(|c| c.1);

    let mut out = vec![];
    for (layer, pivot, y) in &chosen {
        let c = dropped[*pivot];
        let z: Vec<f64> = (&zmat * y).iter().copied().collect();
        let zmax = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let delta: Vec<f64> = z.iter().zip(scales).map(|(x, s)| x / zmax * s).collect();
        let mut combination: Vec<(String, f64)> = (0..l)
            .filter(|&j| (z[j] / zmax).abs() > COEFFICIENT_FLOOR)
            .map(|j| (columns[j].clone(), delta[j]))
            .collect();
        combination.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
        let mut named: Vec<(String, f64)> = (0..l).filter(|&j| (z[j] / zmax).abs() > NAMED_COEFFICIENT).map(|j| (columns[j].clone(), delta[j])).collect();
        named.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
        let names: Vec<&str> = named.iter().map(|x| x.0.as_str()).collect();
        let robot_delta = DVector::from_fn(n_robot, |i, _| delta[i]);
        let disp = &j3 * &robot_delta;
        // The checked motion, in the scaled coordinates the tolerance is stated in.
        let z_norm = z.iter().map(|x| (x / zmax).powi(2)).sum::<f64>().sqrt();
        let tool_motion = disp.norm() / (yardstick * z_norm);
        let has_plane_part = (n_robot..l).any(|j| (z[j] / zmax).abs() > NAMED_COEFFICIENT);
        // Whether the estimated planes follow at all: a rigid motion whose plane part is small
        // (an estimated plane nearly parallel to the motion) is still a gauge, not a loss.
        let moves_a_plane = (n_robot..l).any(|j| (z[j] / zmax).abs() > EXACT_NULL);
        let moves = tool_motion > MOTION_TOLERANCE;

        let (kind, description) = if !moves && (*layer == 0 || !has_plane_part) {
            let mut words = redundancy_words(&named, kinds, columns);
            if tool_motion > EXACT_NULL {
                words += &format!(" (nearly: it moves the tool by {tool_motion:.1e} of ‖J_tool‖, below the tolerance {MOTION_TOLERANCE:.0e})");
            }
            (LossKind::Redundant, words)
        } else if !moves {
            (LossKind::Unobservable, format!("the touches do not fix the estimated plane coordinates {} (too few or collinear touches)", names.join(", ")))
        } else {
            let coeffs = g_svd.solve(&disp, 1e-12).unwrap_or_else(|_| DVector::zeros(7));
            let fit = (&g * &coeffs - &disp).norm() / disp.norm();
            let against_plane = if has_plane_part { " against the estimated plane(s): they were its only reference; touch a known plane, or fix one of them" } else { "" };
            if fit < 1e-5 {
                let (words, motion) = similarity_words(&coeffs, &tips, meet.as_ref(), &known_normals);
                match motion {
                    Similarity::Scale => (
                        LossKind::Scale,
                        format!("{words}: every touch stays on its plane, so the touches cannot fix the robot's size; fix one length, or add a known plane that does not pass through the centre ({})", names.join(", ")),
                    ),
                    // A motion of the base that the estimated planes follow is a gauge even when
                    // a known plane is touched (it then keeps the known planes in place: the frame
                    // they leave free is a choice). A motion the planes do not follow is a gauge
                    // only when nothing known pins the frame.
                    Similarity::Rigid if *layer != 3 && (moves_a_plane || !known_datum) => {
                        let keeping = if known_datum { ", keeping the known plane(s) in place" } else { "" };
                        (LossKind::Gauge, format!("{words} of the base together with the estimated planes{keeping} ({})", names.join(", ")))
                    }
                    Similarity::Rigid if has_plane_part => (LossKind::MissingReference, format!("{words} of the tool by robot parameters{against_plane} ({})", names.join(", "))),
                    Similarity::Rigid => (LossKind::Unobservable, format!("{words} of the tool, invisible to these measurements ({})", names.join(", "))),
                }
            } else if has_plane_part {
                (LossKind::MissingReference, format!("a motion of the tool{against_plane} ({})", names.join(", ")))
            } else {
                (LossKind::Unobservable, format!("a motion of the tool parallel to the planes, invisible to their normals ({})", names.join(", ")))
            }
        };
        out.push(LostDirection { parameter: columns[c].clone(), kind, description, combination, tool_motion });
    }
    Ok(out)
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
                format!("{a} and {b} move the tool point identically (a change of {a} equals {:.4} × that change of {b}, SI units)", 1.0 / ratio)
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
fn similarity_words(a: &DVector<f64>, tips: &[Vector3<f64>], meet: Option<&Vector3<f64>>, normals: &[Vector3<f64>]) -> (String, Similarity) {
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
        (format!("translation along {}{}", fmt_dir(&u), if parallel { ", parallel to every known plane" } else { "" }), Similarity::Rigid)
    }
}
