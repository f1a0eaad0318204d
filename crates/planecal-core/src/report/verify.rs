//! The report of `planecal verify`: a model applied to held-out logs.

use nalgebra::Vector3;
use serde::Serialize;

use super::{Inputs, Verdict};
use crate::identify::{ResidualStats, Termination};
use crate::io::LoadedData;
use crate::measure::PlaneEntry;

/// Statistics of point errors (m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointStats {
    /// Number of points.
    pub count: usize,
    /// RMS of the error norms.
    pub rms: f64,
    /// Mean error norm.
    pub mean: f64,
    /// Median error norm.
    pub median: f64,
    /// Largest error norm.
    pub max: f64,
    /// `file:line` of the largest.
    pub max_source: String,
    /// RMS of each error component.
    pub rms_per_axis: [f64; 3],
}

impl PointStats {
    /// Statistics of the point errors `e` (point `i` read from `loaded.point_source(i)`).
    pub fn of(e: &[Vector3<f64>], loaded: &LoadedData) -> PointStats {
        let n = e.len() as f64;
        let norms: Vec<f64> = e.iter().map(|v| v.norm()).collect();
        let (imax, max) =
            norms.iter().copied().enumerate().fold((0, 0.0), |b, (i, x)| if x > b.1 { (i, x) } else { b });
        let median = crate::identify::median(&mut norms.clone());
        let axis = |a: usize| (e.iter().map(|v| v[a] * v[a]).sum::<f64>() / n).sqrt();
        PointStats {
            count: e.len(),
            rms: (norms.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
            mean: norms.iter().sum::<f64>() / n,
            median,
            max,
            max_source: loaded.point_source(imax),
            rms_per_axis: [axis(0), axis(1), axis(2)],
        }
    }
}

/// The transform fitted by `--fit-base`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaseFit {
    /// How the fit ended.
    pub termination: Termination,
    /// `[x, y, z, roll, pitch, yaw]` (m, rad) of the model's base frame in the measurement frame.
    pub base: [f64; 6],
    /// LM iterations.
    pub iterations: usize,
}

/// One held-out touch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifiedTouch {
    /// `file:line`.
    pub source: String,
    /// Plane name.
    pub plane: String,
    /// Signed distance to the plane (m).
    pub residual: f64,
}

/// One held-out point measurement.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifiedPoint {
    /// `file:line`.
    pub source: String,
    /// Measured minus model (m).
    pub error: [f64; 3],
    /// Norm of `error` (m).
    pub norm: f64,
}

/// Everything `planecal verify` reports. Serialises to its `--json` document.
#[derive(Clone, Debug, Serialize)]
pub struct VerificationReport {
    /// Model name.
    pub model: String,
    /// Units of every number.
    pub units: &'static str,
    /// The log reader's remarks.
    pub notes: Vec<String>,
    /// The measurement-frame fit, with `--fit-base`.
    pub fit_base: Option<BaseFit>,
    /// The planes (estimated ones re-fitted through the held-out touches).
    pub planes: Vec<PlaneEntry>,
    /// Residuals per plane.
    pub plane_residuals: Vec<ResidualStats>,
    /// Point-error statistics.
    pub point_errors: Option<PointStats>,
    /// Every touch.
    pub touches: Vec<VerifiedTouch>,
    /// Every point.
    pub points: Vec<VerifiedPoint>,
    /// The verdict at the top of the HTML.
    #[serde(skip)]
    pub verdict: Verdict,
    /// Files read, with digests.
    #[serde(skip)]
    pub inputs: Inputs,
}

impl VerificationReport {
    /// The verdict of a verification: only a base fit that did not converge fails it.
    pub fn verdict(
        fit_base: Option<&BaseFit>,
        plane_residuals: &[ResidualStats],
        point_errors: Option<&PointStats>,
    ) -> Verdict {
        if let Some(b) = fit_base.filter(|b| !matches!(b.termination, Termination::Converged(_))) {
            return Verdict {
                accepted: false,
                headline: "Verification failed: the base-frame fit did not converge to a unique transform".into(),
                reason: b.termination.to_string(),
            };
        }
        let mut parts: Vec<String> = plane_residuals
            .iter()
            .map(|s| format!("{} {:.3} mm RMS ({} touches)", s.name, s.rms * 1e3, s.count))
            .collect();
        if let Some(p) = point_errors {
            parts.push(format!("points {:.3} mm RMS ({} points)", p.rms * 1e3, p.count));
        }
        Verdict { accepted: true, headline: "Verification on held-out data".into(), reason: parts.join("; ") }
    }

    /// The page: one self-contained HTML file.
    pub fn to_html(&self) -> String {
        super::html::verification(self)
    }
}
