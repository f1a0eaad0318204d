//! The scale direction (paper-notes §6.3): scaling the whole robot about a point that lies on
//! every known plane keeps each touch exactly where its plane is — its only trace in the data is
//! the residual itself (`J·δ = e`). At noisy data the SVD sees it as a weak but finite direction,
//! so it is detected here by construction rather than by rank.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::measure::{Estimate, Problem};
use crate::model::{JointType, ParamKind};

/// The scale direction in column space (unscaled units) and its centre, when the free
/// unknowns can express it: an all-revolute arm whose non-zero lengths are all free, the base
/// translation free where the centre demands, and no point measurement (a tracker fixes scale).
pub(super) fn scale_direction(problem: &Problem<'_>, est: &Estimate) -> Option<(Vec<f64>, Vector3<f64>)> {
    let (model, data, layout) = (problem.model, problem.data, problem.layout);
    if data.n_points() > 0 || model.joints().iter().any(|j| j.kind == JointType::Prismatic) {
        return None;
    }
    let touched = data.touches_per_plane();
    let known: Vec<usize> = (0..data.planes().len()).filter(|&s| !data.planes()[s].estimated && touched[s] > 0).collect();
    // Centre: the least-norm point on every known plane (the origin when none is known).
    let centre = if known.is_empty() {
        Vector3::zeros()
    } else {
        let a = DMatrix::from_fn(known.len(), 3, |i, j| est.planes[known[i]].normal()[j]);
        let b = DVector::from_fn(known.len(), |i, _| -est.planes[known[i]].offset());
        let c = a.clone().svd(true, true).solve(&b, 1e-9).ok()?;
        if (&a * &c - &b).amax() > 1e-9 {
            return None; // the known planes share no point: they fix scale
        }
        Vector3::new(c[0], c[1], c[2])
    };
    let mut delta = vec![0.0; layout.n_cols()];
    for (i, p) in model.parameters().iter().enumerate() {
        if p.kind != ParamKind::Length {
            continue;
        }
        let want = match p.name.as_str() {
            "base.x" => p.value - centre.x,
            "base.y" => p.value - centre.y,
            "base.z" => p.value - centre.z,
            _ => p.value,
        };
        if want.abs() <= 1e-12 {
            continue;
        }
        delta[layout.robot.iter().position(|&r| r == i)?] = want;
    }
    for (s, col) in layout.plane_columns.iter().enumerate() {
        if let Some(c) = *col {
            delta[c + 2] = est.planes[s].offset() + est.planes[s].normal().dot(&centre);
        }
    }
    Some((delta, centre))
}
