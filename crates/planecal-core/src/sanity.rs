//! Sanity checks with words: what a calibration report must say about the data and the fit even
//! when the fit "converges".
//!
//! - **Readings outside the model's joint limits** (a warning: a real robot cannot be there, so
//!   the log's conventions or units are probably not the model's).
//! - **Duplicated rows** (the same plane, or the same point, at identical joint readings): a
//!   copy-paste or a logger that repeats itself counts a touch twice.
//! - **Touches beyond k·σ̂ under the squared loss**: least squares lets one gross error pull every
//!   parameter; they are listed with the hint to use a robust loss (which lists its own).
//! - **Near-degenerate estimated directions**: |correlation| ≥ [`DEGENERATE_CORRELATION`], or a
//!   standard deviation beyond what a calibration corrects ([`LARGE_LENGTH_STD`],
//!   [`LARGE_ANGLE_STD`]): such a parameter is not determined by the data, whatever it converged to.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::identify::{Calibration, FitOptions, Loss};
use crate::measure::DataSet;
use crate::model::{Model, ParamKind};

/// |correlation| from which two estimated unknowns are near-degenerate: the data determine
/// (almost) only their combination.
pub const DEGENERATE_CORRELATION: f64 = 0.99;
/// A length whose 1σ is at least this (m) is not calibrated: calibration corrects tenths of a
/// millimetre.
pub const LARGE_LENGTH_STD: f64 = 1e-3;
/// An angle whose 1σ is at least this (rad, 0.1°) is not calibrated.
pub const LARGE_ANGLE_STD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// A touch or a point measurement of a data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "index", rename_all = "snake_case")]
pub enum Reading {
    /// Touch `i` (data-set order).
    Touch(usize),
    /// Point measurement `i` (data-set order).
    Point(usize),
}

/// A reading outside a joint's limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutsideLimits {
    /// Which reading.
    pub reading: Reading,
    /// The joint.
    pub joint: String,
    /// The value (SI).
    pub value: f64,
    /// The model's limits (SI).
    pub limits: (f64, f64),
}

/// A row that repeats an earlier one exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Duplicate {
    /// The first occurrence.
    pub first: Reading,
    /// The repetition.
    pub repeated: Reading,
}

/// A touch whose residual under the squared loss is beyond k·σ̂.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LargeResidual {
    /// Touch index (data-set order).
    pub touch: usize,
    /// Signed distance to its plane after the fit (m).
    pub residual: f64,
    /// |residual| / σ̂.
    pub standardized: f64,
}

/// An estimated direction the data barely determine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Degenerate {
    /// Two unknowns with |correlation| ≥ [`DEGENERATE_CORRELATION`].
    Correlated {
        /// First unknown's name.
        a: String,
        /// Second unknown's name.
        b: String,
        /// Their correlation coefficient.
        correlation: f64,
    },
    /// An unknown whose 1σ is beyond what a calibration corrects.
    LargeStdDev {
        /// The unknown's name.
        name: String,
        /// Its 1σ (rad or m).
        std_dev: f64,
        /// Whether it is an angle (rad) rather than a length (m).
        is_angle: bool,
    },
}

/// The checks of the data (before any fit).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DataChecks {
    /// Readings outside the model's joint limits.
    pub outside_limits: Vec<OutsideLimits>,
    /// Rows that repeat an earlier row.
    pub duplicates: Vec<Duplicate>,
}

/// The checks of a fit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitChecks {
    /// The k of k·σ̂.
    pub k: f64,
    /// Touches beyond k·σ̂ (only under the squared loss; robust losses list their outliers).
    pub large_residuals: Vec<LargeResidual>,
    /// Near-degenerate estimated directions.
    pub degenerate: Vec<Degenerate>,
}

impl FitChecks {
    /// The hint that goes with large residuals.
    pub const ROBUST_HINT: &'static str = "least squares lets these pull every parameter: refit with a robust loss (--loss huber or cauchy), which down-weights and lists them";
}

/// Readings outside the limits and duplicated rows.
pub fn check_data(model: &Model, data: &DataSet) -> DataChecks {
    let mut out = DataChecks::default();
    let n_touches = data.n_touches();
    let reading = |k: usize| if k < n_touches { Reading::Touch(k) } else { Reading::Point(k - n_touches) };
    let n = n_touches + data.n_points();
    for k in 0..n {
        let q = match reading(k) {
            Reading::Touch(i) => data.touch(i).1,
            Reading::Point(i) => data.point(i).0,
        };
        for (&v, joint) in q.iter().zip(model.joints()) {
            if v < joint.limits.0 || v > joint.limits.1 {
                out.outside_limits.push(OutsideLimits {
                    reading: reading(k),
                    joint: joint.name.clone(),
                    value: v,
                    limits: joint.limits,
                });
            }
        }
    }
    out.duplicates = exact_repetitions(data, n, reading);
    out
}

/// A reading's row as bit patterns (plane index or a point marker, joints, point), into `row`.
fn row_bits(data: &DataSet, r: Reading, row: &mut Vec<u64>) {
    row.clear();
    match r {
        Reading::Touch(i) => {
            let (s, q) = data.touch(i);
            row.push(s as u64);
            row.extend(q.iter().map(|v| v.to_bits()));
        }
        Reading::Point(i) => {
            let (q, p) = data.point(i);
            row.push(u64::MAX);
            row.extend(q.iter().chain(p.iter()).map(|v| v.to_bits()));
        }
    }
}

/// Exact repetitions, in reading order, each against its first occurrence: a logger that repeats
/// itself repeats every digit, while near-equal readings are legitimate repeated touches. The rows
/// are sorted by a hash of their bits and compared exactly within equal hashes, so the memory is
/// 16 bytes per reading (a map keyed by the rows took ≈ 200 MB at 10⁶).
fn exact_repetitions(data: &DataSet, n: usize, reading: impl Fn(usize) -> Reading) -> Vec<Duplicate> {
    use std::hash::{Hash, Hasher};
    let mut row = vec![];
    let mut keyed: Vec<(u64, usize)> = (0..n)
        .map(|k| {
            row_bits(data, reading(k), &mut row);
            let mut h = std::hash::DefaultHasher::new();
            row.hash(&mut h);
            (h.finish(), k)
        })
        .collect();
    keyed.sort_unstable();
    let (mut a, mut b) = (vec![], vec![]);
    let mut found: Vec<(usize, Duplicate)> = vec![];
    let mut start = 0;
    while start < keyed.len() {
        let end = start + keyed[start..].iter().take_while(|e| e.0 == keyed[start].0).count();
        for x in start + 1..end {
            row_bits(data, reading(keyed[x].1), &mut a);
            let first = (start..x).find(|&y| {
                row_bits(data, reading(keyed[y].1), &mut b);
                a == b
            });
            if let Some(y) = first {
                found.push((keyed[x].1, Duplicate { first: reading(keyed[y].1), repeated: reading(keyed[x].1) }));
            }
        }
        start = end;
    }
    found.sort_unstable_by_key(|f| f.0);
    found.into_iter().map(|f| f.1).collect()
}

/// Large residuals under the squared loss and near-degenerate estimated directions of `cal`,
/// a calibration of `model` on `data` with `options`.
pub fn check_fit(model: &Model, data: &DataSet, cal: &Calibration, options: &FitOptions) -> Result<FitChecks> {
    let k = options.outlier_threshold;
    let mut out = FitChecks { k, ..Default::default() };
    let Some(u) = &cal.uncertainty else { return Ok(out) };
    if matches!(options.loss, Loss::Squared) && u.sigma > 0.0 {
        let fitted = cal.calibrated_model();
        for i in 0..data.n_touches() {
            let (s, q) = data.touch(i);
            let residual = cal.planes[s]
                .plane
                .signed_distance(&crate::kinematics::tool_pose(fitted, fitted.values(), q)?.translation);
            let standardized = residual.abs() / u.sigma;
            if standardized > k {
                out.large_residuals.push(LargeResidual { touch: i, residual, standardized });
            }
        }
    }
    for (a, b, r) in &u.correlated {
        if r.abs() >= DEGENERATE_CORRELATION {
            out.degenerate.push(Degenerate::Correlated { a: a.clone(), b: b.clone(), correlation: *r });
        }
    }
    for (name, &sd) in u.names.iter().zip(&u.std_dev) {
        let is_angle = match model.param_index(name) {
            Ok(i) => model.parameters()[i].kind == ParamKind::Angle,
            // Plane unknowns: the tilts are angles, the offset `.d` a length.
            Err(_) => !name.ends_with(".d"),
        };
        if sd >= if is_angle { LARGE_ANGLE_STD } else { LARGE_LENGTH_STD } {
            out.degenerate.push(Degenerate::LargeStdDev { name: name.clone(), std_dev: sd, is_angle });
        }
    }
    Ok(out)
}
