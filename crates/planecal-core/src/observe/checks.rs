//! The paper's conditions as explicit checks with messages.

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::measure::{Estimate, Problem};

/// Outcome of one condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Short identifier (`normals_independent`, `planes_meet`, `touches_not_collinear`, …).
    pub name: String,
    /// Whether the condition holds.
    pub passed: bool,
    /// What was found, in words, with the numbers.
    pub message: String,
}

fn check(name: &str, passed: bool, message: String) -> Check {
    Check { name: name.into(), passed, message }
}

/// Smallest singular value of the 3 × S matrix of the touched planes' normals, below which
/// the normals count as linearly dependent.
pub(crate) const NORMALS_TOLERANCE: f64 = 1e-6;

/// The point where the touched planes meet (least squares), if their normals are independent.
pub fn planes_meeting_point(problem: &Problem<'_>, est: &Estimate) -> Option<Vector3<f64>> {
    let used = used_planes(problem);
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for &s in &used {
        let n = est.planes[s].normal();
        a += n * n.transpose();
        b -= n * est.planes[s].offset();
    }
    let eig = a.symmetric_eigen();
    if eig.eigenvalues.min() < NORMALS_TOLERANCE * NORMALS_TOLERANCE {
        return None;
    }
    a.try_inverse().map(|inv| inv * b)
}

fn used_planes(problem: &Problem<'_>) -> Vec<usize> {
    problem.data.touches_per_plane().iter().enumerate().filter(|(_, n)| **n > 0).map(|(s, _)| s).collect()
}

/// Runs every condition on the data set at `est`.
pub(crate) fn run(problem: &Problem<'_>, est: &Estimate) -> Vec<Check> {
    let mut out = vec![];
    let data = problem.data;
    let used = used_planes(problem);
    if data.n_touches() > 0 {
        let normals = DMatrix::from_fn(3, used.len(), |i, j| est.planes[used[j]].normal()[i]);
        let sv = normals.singular_values();
        let smin = if used.len() >= 3 { sv.min() } else { 0.0 };
        let passed = used.len() >= 3 && smin > NORMALS_TOLERANCE;
        let message = if used.len() < 3 {
            format!(
                "{} touched plane(s): at least three planes with linearly independent normals are needed to see every direction of the tool point",
                used.len()
            )
        } else if passed {
            format!(
                "{} touched planes; σ_min of the normal matrix = {smin:.3}: the normals are linearly independent",
                used.len()
            )
        } else {
            format!(
                "{} touched planes; σ_min of the normal matrix = {smin:.2e}: the normals are linearly dependent (parallel or coplanar normals), so a translation parallel to every plane is invisible",
                used.len()
            )
        };
        out.push(check("normals_independent", passed, message));
        match planes_meeting_point(problem, est) {
            Some(p) => out.push(check(
                "planes_meet",
                true,
                format!(
                    "the planes meet at ({:.1}, {:.1}, {:.1}) mm; scaling the robot about that point keeps every touch on its plane unless the model lacks the base freedom to follow it",
                    p.x * 1e3, p.y * 1e3, p.z * 1e3
                ),
            )),
            None => out.push(check("planes_meet", false, "the planes do not meet in a single point".into())),
        }
    }
    // Tool points are needed only for the collinearity check of estimated planes.
    let tips = if data.planes().iter().any(|p| p.estimated) { problem.tool_points(est, 1) } else { vec![] };
    let touched = data.touches_per_plane();
    for (s, entry) in data.planes().iter().enumerate() {
        if touched[s] == 0 {
            out.push(check("plane_touched", false, format!("plane `{}` has no touches", entry.name)));
            continue;
        }
        if entry.estimated {
            // A gauge block's faces share one tilt: their touches together fix it, checked once
            // (at the first face, or at the second when the first has no touches).
            let (faces, name) = match data.gauge_of(s) {
                Some((g, 1)) if touched[g.faces[0]] > 0 => continue,
                Some((g, _)) => (g.faces.to_vec(), format!("gauge block `{}`", g.name)),
                None => (vec![s], format!("plane `{}`", entry.name)),
            };
            let pts: Vec<Vector3<f64>> =
                (0..data.n_touches()).filter(|&i| faces.contains(&data.touch(i).0)).map(|i| tips[i]).collect();
            let spread = spread_across_line(&pts);
            let passed = pts.len() >= 3 && spread > 1e-6;
            out.push(check(
                "touches_not_collinear",
                passed,
                format!(
                    "estimated {name}: {} touches, {:.3} mm off their best line{}",
                    pts.len(),
                    spread * 1e3,
                    if passed { "" } else { ": collinear touches cannot fix the plane's tilt about that line" }
                ),
            ));
        }
    }
    let (m, l) = (problem.n_rows(), problem.n_cols());
    out.push(check(
        "enough_measurements",
        m >= l,
        format!("{m} residual rows for {l} unknowns{}", if m >= l { "" } else { ": fewer measurements than unknowns" }),
    ));
    out
}

/// RMS distance of points from their best-fit line (second principal spread).
fn spread_across_line(pts: &[Vector3<f64>]) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let c = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let scatter: Matrix3<f64> = pts.iter().map(|p| (p - c) * (p - c).transpose()).sum();
    let mut ev: Vec<f64> = scatter.symmetric_eigen().eigenvalues.iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    (ev[1].max(0.0) / pts.len() as f64).sqrt()
}

/// Angle between an estimated plane's guess and the plane through its touches beyond which the
/// guess is refused: the chart of an estimated plane is a local one (tilts about the guess),
/// and a guess this far off (a wall entered as a floor) is a data error, not a start.
pub const GUESS_MAX_TILT_DEG: f64 = 45.0;

/// Refuses estimated-plane guesses the touches contradict: a normal more than
/// [`GUESS_MAX_TILT_DEG`] from the plane through the touches, or a plane that lies beyond every
/// touch by more than the touches' own extent (all of them behind it). Names the plane.
pub(crate) fn check_plane_guesses(problem: &Problem<'_>, est: &Estimate) -> crate::error::Result<()> {
    let data = problem.data;
    if !data.planes().iter().any(|p| p.estimated) {
        return Ok(());
    }
    let tips = problem.tool_points(est, 1);
    for (s, entry) in data.planes().iter().enumerate().filter(|(_, p)| p.estimated) {
        let pts: Vec<Vector3<f64>> = (0..data.n_touches()).filter(|&i| data.touch(i).0 == s).map(|i| tips[i]).collect();
        // Collinear or too few touches: the collinearity check reports them.
        let Ok((through, _)) = crate::measure::Plane::fit(&pts) else { continue };
        let guess = &est.planes[s];
        let cos = guess.normal().dot(&through.normal()).abs().min(1.0);
        let tilt = cos.acos().to_degrees();
        let refuse = |reason: String| Err(crate::error::Error::Plane { name: format!("`{}`", entry.name), reason });
        if tilt > GUESS_MAX_TILT_DEG {
            return refuse(format!(
                "the guess is {tilt:.1}° off the plane through its {} touches (more than {GUESS_MAX_TILT_DEG}°): check the guessed normal",
                pts.len()
            ));
        }
        let distances: Vec<f64> = pts.iter().map(|p| guess.signed_distance(p)).collect();
        let nearest = distances.iter().fold(f64::INFINITY, |m, d| m.min(d.abs()));
        let same_side = distances.iter().all(|d| *d > 0.0) || distances.iter().all(|d| *d < 0.0);
        let centroid = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let extent = (pts.iter().map(|p| (p - centroid).norm_squared()).sum::<f64>() / pts.len() as f64).sqrt();
        if same_side && nearest > extent {
            return refuse(format!(
                "every one of its {} touches lies on one side of the guess, the nearest {:.1} mm away (more than the touches' extent of {:.1} mm): check the guessed offset and the sign of the normal",
                pts.len(),
                nearest * 1e3,
                extent * 1e3
            ));
        }
    }
    Ok(())
}
