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
    let stack = problem.point_jacobian_stack(est);
    let n_read = stack.len() / (3 * n_robot.max(1));
    let j3 = DMatrix::from_row_slice(3 * n_read, n_robot, &stack[..3 * n_read * n_robot]);
    let tips = problem.tool_points(est);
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

    let mut out = vec![];
    for &c in &dropped {
        let rc = DVector::from_fn(r.nrows(), |i, _| r[(i, c)]);
        let a = kept_svd.solve(&rc, 1e-12).unwrap_or_else(|_| DVector::zeros(identifiable.len()));
        let mut z = vec![0.0; l];
        z[c] = 1.0;
        for (k, &j) in identifiable.iter().enumerate() {
            z[j] = -a[k];
        }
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

        let (kind, description) = if !moves && !has_plane_part {
            (LossKind::Redundant, redundancy_words(&combination, kinds, columns))
        } else if !moves {
            (LossKind::Unobservable, format!("the touches do not fix the estimated plane coordinates {} (too few or collinear touches)", names.join(", ")))
        } else {
            let coeffs = g_svd.solve(&disp, 1e-12).unwrap_or_else(|_| DVector::zeros(7));
            let fit = (&g * &coeffs - &disp).norm() / disp.norm();
            if fit < 1e-5 {
                let (words, rigid) = similarity_words(&coeffs, &tips, meet.as_ref(), &known_normals);
                if rigid && !known_datum && has_plane_part {
                    (LossKind::Gauge, format!("{words} of the base together with the estimated planes ({})", names.join(", ")))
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
