//! Naming what is lost: each unknown left out of the identifiable set is written as a
//! combination of the kept ones, and the tool-point motion of that combination is classified.
//!
//! The classification uses the full 3-D point Jacobian at the same readings:
//! - no motion of the tool at all → a redundancy of the parameterisation (harmless to fix);
//! - a rigid motion (of the base together with estimated planes, with no known datum) → the gauge;
//! - a similarity motion otherwise (translation, rotation, uniform scale) or any other motion the
//!   planes cannot see → unobservable: the calibration cannot be complete.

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

/// How harmful a lost direction is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LossKind {
    /// The combination does not move the tool at all: fixing it changes nothing.
    Redundant,
    /// A rigid motion of the base with the estimated planes: a choice of frame.
    Gauge,
    /// The combination moves the tool in a way these measurements cannot see.
    Unobservable,
}

impl std::fmt::Display for LossKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LossKind::Redundant => "redundant: fixed without loss",
            LossKind::Gauge => "gauge: a choice of frame",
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
    /// The lost direction as `(unknown, coefficient)` in SI units, largest first.
    pub combination: Vec<(String, f64)>,
}

fn fmt_dir(v: &Vector3<f64>) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}
fn fmt_mm(v: &Vector3<f64>) -> String {
    format!("({:.1}, {:.1}, {:.1}) mm", v.x * 1e3, v.y * 1e3, v.z * 1e3)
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
    let stride = (problem.data.n_touches() + problem.data.n_points()).div_ceil(EXPLAIN_READINGS);
    let stack = problem.point_jacobian_stack(est, stride);
    let n_read = stack.len() / (3 * n_robot.max(1));
    let j3 = DMatrix::from_row_slice(3 * n_read, n_robot, &stack[..3 * n_read * n_robot]);
    let tips: Vec<Vector3<f64>> = problem.tool_points(est, stride);
    // Typical tool motion per unit (scaled) change of an unknown, the yardstick of "no motion".
    let yardstick = (0..n_robot).map(|c| j3.column(c).norm() * scales[c]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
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
    // split into nested subspaces — no tool motion and no plane change (redundant) ⊆ rigid
    // tool motion with no plane change ⊆ rigid tool motion ⊆ all — and each dropped column is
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
    // Tool displacement (in yardsticks) and plane part of every per-column null vector.
    let disp_of = |z: &DVector<f64>| &j3 * DVector::from_fn(n_robot, |i, _| z[i] * scales[i]);
    let mut dmat = DMatrix::zeros(3 * n_read, k);
    for jj in 0..k {
        dmat.set_column(jj, &(disp_of(&zmat.column(jj).into_owned()) / yardstick));
    }
    let pmat = zmat.rows(n_robot, l - n_robot).into_owned();
    // Orthonormal basis of the rigid fields ω × r + v at the readings.
    let rigid_basis = {
        let svd = g.columns(1, 6).into_owned().svd(true, false);
        let u = svd.u.expect("requested");
        let top = svd.singular_values.max();
        let keep: Vec<usize> = (0..svd.singular_values.len()).filter(|&i| svd.singular_values[i] > 1e-9 * top).collect();
        DMatrix::from_fn(u.nrows(), keep.len(), |i, j| u[(i, keep[j])])
    };
    let nonrigid = &dmat - &rigid_basis * (rigid_basis.transpose() * &dmat);
    let layers = [
        null_space(&stack_rows(&dmat, &pmat)),
        null_space(&stack_rows(&nonrigid, &pmat)),
        null_space(&nonrigid),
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
    // Lost directions beyond the rigid ones: remove the rigid motion they carry (with rigid
    // null vectors) so their words describe what is really lost (e.g. scale about a point).
    let rigid_vectors: Vec<DVector<f64>> = chosen.iter().filter(|c| c.0 == 1 || c.0 == 2).map(|c| c.2.clone()).collect();
    if !rigid_vectors.is_empty() {
        let yg = DMatrix::from_columns(&rigid_vectors);
        let dg = rigid_basis.transpose() * &dmat * &yg;
        let dg_svd = dg.svd(true, true);
        for c in chosen.iter_mut().filter(|c| c.0 == 3) {
            let du = rigid_basis.transpose() * (&dmat * &c.2);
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
            .filter(|&j| (z[j] / zmax).abs() > 0.02)
            .map(|j| (columns[j].clone(), delta[j]))
            .collect();
        combination.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
        let names: Vec<&str> = combination.iter().map(|x| x.0.as_str()).collect();
        let robot_delta = DVector::from_fn(n_robot, |i, _| delta[i]);
        let disp = &j3 * &robot_delta;
        let has_plane_part = (n_robot..l).any(|j| (z[j] / zmax).abs() > 0.02);
        let moves = disp.norm() > 1e-6 * yardstick;

        let (kind, description) = if *layer == 0 || (!moves && !has_plane_part) {
            (LossKind::Redundant, redundancy_words(&combination, kinds, columns))
        } else if !moves {
            (LossKind::Unobservable, format!("the touches do not fix the estimated plane coordinates {} (too few or collinear touches)", names.join(", ")))
        } else {
            let coeffs = g_svd.solve(&disp, 1e-12).unwrap_or_else(|_| DVector::zeros(7));
            let fit = (&g * &coeffs - &disp).norm() / disp.norm();
            if fit < 1e-5 {
                let (words, rigid) = similarity_words(&coeffs, &tips, meet.as_ref(), &known_normals);
                // A rigid motion that the estimated planes follow is a gauge even when a
                // known plane is touched (it then keeps the known planes in place: the frame
                // they leave free is a choice, paper-notes §6.4). A rigid motion the planes do not follow is a gauge only
                // when nothing known pins the frame.
                if rigid && *layer != 3 && (has_plane_part || !known_datum) {
                    let keeping = if known_datum { ", keeping the known plane(s) in place" } else { "" };
                    (LossKind::Gauge, format!("{words} of the base together with the estimated planes{keeping} ({})", names.join(", ")))
                } else {
                    (LossKind::Unobservable, format!("{words} of the tool, invisible to these measurements ({})", names.join(", ")))
                }
            } else {
                (LossKind::Unobservable, format!("a motion of the tool parallel to the planes, invisible to their normals ({})", names.join(", ")))
            }
        };
        out.push(LostDirection { parameter: columns[c].clone(), kind, description, combination });
    }
    Ok(out)
}

/// `[a; b]` (same column count).
fn stack_rows(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols());
    out.rows_mut(0, a.nrows()).copy_from(a);
    out.rows_mut(a.nrows(), b.nrows()).copy_from(b);
    out
}

/// Orthonormal basis (columns) of the vectors `y` with `‖a·y‖ ≤ 1e-6·‖y‖`.
fn null_space(a: &DMatrix<f64>) -> DMatrix<f64> {
    let k = a.ncols();
    // Pad to at least k rows so the SVD returns all k right singular vectors.
    let padded = if a.nrows() < k { stack_rows(a, &DMatrix::zeros(k - a.nrows(), k)) } else { a.clone() };
    let svd = padded.svd(false, true);
    let vt = svd.v_t.expect("requested");
    let null: Vec<usize> = (0..svd.singular_values.len()).filter(|&i| svd.singular_values[i] <= 1e-6).collect();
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

/// Words for the similarity field `s·r + ω × r + v`; the flag says whether it is rigid.
fn similarity_words(a: &DVector<f64>, tips: &[Vector3<f64>], meet: Option<&Vector3<f64>>, normals: &[Vector3<f64>]) -> (String, bool) {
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
        (words, false)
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
        (words, true)
    } else {
        let u = v.normalize();
        let parallel = !normals.is_empty() && normals.iter().all(|n| n.dot(&u).abs() < 1e-6);
        (format!("translation along {}{}", fmt_dir(&u), if parallel { ", parallel to every known plane" } else { "" }), true)
    }
}
