//! Observability: what a data set can identify, read from the SVD of the column-scaled
//! identification Jacobian, with the lost directions named in words.

mod checks;
mod explain;
mod indices;
mod length_reference;
mod scale;

pub use checks::{Check, GUESS_MAX_TILT_DEG, planes_meeting_point};
pub use explain::{LossKind, LostDirection, MOTION_TOLERANCE};
pub use indices::Indices;
pub use length_reference::{Accuracy, FixKind, GaugeReference, LengthFix, LengthReference};

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::linalg;
use crate::measure::{Estimate, Problem, Reduced};

/// Column scaling applied before the SVD. Every figure of a report says which one it used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scaling {
    /// Columns in SI units (m, rad): the paper's convention for condition numbers.
    #[default]
    Si,
    /// Every column scaled to unit Euclidean norm.
    UnitColumns,
}

impl crate::named::Named for Scaling {
    const WHAT: &'static str = "scaling";
    const ALL: &'static [Self] = &[Scaling::Si, Scaling::UnitColumns];

    fn as_str(self) -> &'static str {
        match self {
            Scaling::Si => "si",
            Scaling::UnitColumns => "unit_columns",
        }
    }

    /// `unit-columns` is the CLI's spelling before issue 17 (docs, users' scripts); `unit` the
    /// Python keyword's.
    fn aliases(self) -> &'static [&'static str] {
        match self {
            Scaling::Si => &[],
            Scaling::UnitColumns => &["unit-columns", "unit"],
        }
    }
}
crate::named::named_str!(Scaling);

impl std::fmt::Display for Scaling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Scaling::Si => "SI units (m, rad)",
            Scaling::UnitColumns => "unit column norms",
        })
    }
}

/// Default relative rank tolerance: σ_k counts when σ_k > 1e-8·σ₁. Structural losses sit at
/// round-off (≈1e-15·σ₁); the weakest real directions of the study are near 1e-3·σ₁.
pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-8;

/// Settings of the analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObserveOptions {
    /// Column scaling.
    pub scaling: Scaling,
    /// Relative tolerance of the numerical rank.
    pub rank_tolerance: f64,
    /// Unknowns to keep first when choosing the identifiable set (names, in order).
    pub prefer: Vec<String>,
}

impl Default for ObserveOptions {
    fn default() -> Self {
        ObserveOptions { scaling: Scaling::Si, rank_tolerance: DEFAULT_RANK_TOLERANCE, prefer: vec![] }
    }
}

impl ObserveOptions {
    /// Refuses a rank tolerance that is NaN or outside (0, 1): no singular value would count,
    /// or every one would. [`analyze`] and `FitOptions::validate` call it, so every front gets
    /// the same answer.
    pub fn validate(&self) -> Result<()> {
        let tol = self.rank_tolerance;
        if tol.is_finite() && tol > 0.0 && tol < 1.0 {
            Ok(())
        } else {
            Err(Error::Data(format!(
                "invalid analysis option `rank_tolerance` = {tol}: the rank tolerance must lie strictly between 0 and 1"
            )))
        }
    }
}

/// What the data can identify.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservabilityReport {
    /// Column scaling used for every number below.
    pub scaling: Scaling,
    /// Names of the unknowns (columns).
    pub columns: Vec<String>,
    /// Rows of the identification Jacobian.
    pub rows: usize,
    /// Singular values of the scaled Jacobian, non-increasing.
    pub singular_values: Vec<f64>,
    /// Relative rank tolerance used.
    pub rank_tolerance: f64,
    /// Numerical rank.
    pub rank: usize,
    /// σ₁/σ_L of all unknowns (infinite when rank-deficient).
    pub condition_number_all: f64,
    /// σ₁/σ_min of the identifiable unknowns only.
    pub condition_number: f64,
    /// Column indices of the identifiable unknowns, in selection order.
    pub identifiable: Vec<usize>,
    /// Column indices left out, with what each loses.
    pub lost: Vec<LostDirection>,
    /// Indices O1–O5 of the identifiable unknowns' scaled Jacobian.
    pub indices: Indices,
    /// The paper's conditions.
    pub checks: Vec<Check>,
    /// What fixes the robot's size, or the fixes when nothing does.
    #[serde(default)]
    pub length_reference: LengthReference,
}

impl ObservabilityReport {
    /// Whether every unknown is identifiable.
    pub fn full_rank(&self) -> bool {
        self.lost.is_empty()
    }

    /// Whether some lost direction leaves the calibration incomplete: every kind that moves the
    /// tool (scale, missing reference, unobservable), never a redundancy or the gauge.
    pub fn has_unobservable(&self) -> bool {
        self.lost.iter().any(|l| l.kind.is_incomplete())
    }

    /// Names of the identifiable unknowns.
    pub fn identifiable_names(&self) -> Vec<&str> {
        self.identifiable.iter().map(|&c| self.columns[c].as_str()).collect()
    }

    /// A few lines for people.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} rows, {} unknowns, rank {} (relative tolerance {:.0e}, columns in {})\n",
            self.rows,
            self.columns.len(),
            self.rank,
            self.rank_tolerance,
            self.scaling
        );
        s += &format!("condition number of the identifiable set: {:.1}\n", self.condition_number);
        s += &format!("identifiable: {}\n", self.identifiable_names().join(" "));
        for l in &self.lost {
            s += &format!("not identifiable: {} — {} ({})\n", l.parameter, l.description, l.kind);
        }
        for c in &self.checks {
            s += &format!("[{}] {}\n", if c.passed { "ok" } else { "!!" }, c.message);
        }
        // Said when it matters: a lost scale, or a gauge block the user added for it.
        if self.length_reference.scale_lost || !self.length_reference.gauges.is_empty() {
            s += &self.length_reference.summary();
        }
        let i = &self.indices;
        s += &format!("indices: O1 {:.3e} O2 {:.3e} O3 {:.3e} O4 {:.3e} O5 {:.3e}\n", i.o1, i.o2, i.o3, i.o4, i.o5);
        s
    }
}

/// Scales that multiply each column (and so divide each unknown), from the triangular factor
/// `R` of the Jacobian (same column norms: `‖J e_c‖ = ‖R e_c‖`).
fn column_scales(r: &nalgebra::DMatrix<f64>, scaling: Scaling) -> Vec<f64> {
    (0..r.ncols())
        .map(|c| match scaling {
            Scaling::Si => 1.0,
            Scaling::UnitColumns => {
                let n = r.column(c).norm();
                if n > 0.0 { 1.0 / n } else { 1.0 }
            }
        })
        .collect()
}

/// Greedy column selection on `r` (same column geometry as the Jacobian): preferred columns
/// first in the given order, then the largest remaining component each step (QR with column
/// pivoting), ties to the lower index. Stops at `rank` columns. Every column's component
/// orthogonal to the chosen ones is kept up to date (modified Gram–Schmidt), and a chosen one is
/// orthogonalised once more before it joins the basis.
///
/// Hand-written rather than faer's column-pivoted QR: the preferred columns come first and
/// near ties go to the lower index, which a library's pivoting does not promise. A column whose
/// component falls to the threshold is out for good (projections only shorten it), so it is
/// no longer updated: with a redundant parameterisation most columns end so.
fn select_columns(r: MatRef<'_, f64>, preferred: &[usize], rank: usize, threshold: f64) -> Vec<usize> {
    let (m, n) = (r.nrows(), r.ncols());
    let mut residual = r.to_owned();
    let mut basis = Mat::<f64>::zeros(m, rank);
    // Columns still to update: not chosen and not fallen to the threshold.
    let mut open = vec![true; n];
    // Each column's current length, kept as its update leaves it (the same bits as measuring
    // it again before each choice).
    let mut lengths: Vec<f64> = (0..n)
        .map(|c| linalg::norm(residual.col(c).try_as_col_major().expect("owned columns are contiguous").as_slice()))
        .collect();
    let mut chosen: Vec<usize> = vec![];
    let width = crate::simd::Width::detect();
    let accept = |residual: &mut Mat<f64>,
                  basis: &mut Mat<f64>,
                  open: &mut [bool],
                  lengths: &mut [f64],
                  chosen: &mut Vec<usize>,
                  c: usize| {
        let mut v: Vec<f64> = residual.col(c).iter().copied().collect();
        for b in 0..chosen.len() {
            let b = basis.col(b).try_as_col_major().expect("owned columns are contiguous").as_slice();
            linalg::project_out(&mut v, b, width);
        }
        let len = linalg::norm(&v);
        v.iter_mut().for_each(|x| *x /= len);
        open[c] = false;
        for (j, _) in open.iter().enumerate().filter(|(_, o)| **o) {
            let col = residual.col_mut(j).try_as_col_major_mut().expect("owned columns are contiguous").as_slice_mut();
            lengths[j] = linalg::project_out_norm(col, &v, width);
        }
        basis.col_mut(chosen.len()).iter_mut().zip(&v).for_each(|(b, x)| *b = *x);
        chosen.push(c);
    };
    for &c in preferred {
        if chosen.len() == rank || !open[c] {
            continue;
        }
        if lengths[c] > threshold {
            accept(&mut residual, &mut basis, &mut open, &mut lengths, &mut chosen, c);
        }
    }
    while chosen.len() < rank {
        let mut best: Option<(usize, f64)> = None;
        for (c, is_open) in open.iter_mut().enumerate().filter(|(_, o)| **o) {
            let len = lengths[c];
            if len <= threshold {
                *is_open = false;
            } else if best.is_none_or(|b| len > b.1 * (1.0 + 1e-9)) {
                best = Some((c, len));
            }
        }
        match best {
            Some((c, _)) => accept(&mut residual, &mut basis, &mut open, &mut lengths, &mut chosen, c),
            None => break,
        }
    }
    chosen
}

/// The scale direction when the SVD cannot see it: its image `J·δ` equals the residual vector,
/// so away from an exact fit it looks identifiable although its only signal is the misfit itself
/// (and the cost falls as the arm shrinks). Holds one length of the identifiable set fixed (the
/// last chosen robot length the scale moves) and says why, so the fit never runs along it.
/// `scale` is [`scale::scale_direction`]'s answer at `est` (it reads only the tool side). The
/// direction's tool motion is measured against the yardstick ([`HiddenScale::measured`]).
#[allow(clippy::too_many_arguments)]
fn hidden_scale(
    problem: &Problem<'_>,
    est: &Estimate,
    tool: &explain::ToolSample,
    scale: Option<&(Vec<f64>, nalgebra::Vector3<f64>)>,
    raw: &Reduced,
    scales: &[f64],
    threshold: f64,
    identifiable: &mut Vec<usize>,
    columns: &[String],
    kinds: &[crate::measure::ColumnKind],
) -> Option<HiddenScale> {
    let j3 = &tool.j3;
    let (delta, centre) = scale?;
    // ‖Jδ‖ = ‖Rδ‖ and ‖Jδ − r‖² = ‖Rδ − Qᵀr‖² + (‖r‖² − ‖Qᵀr‖²).
    let image = &raw.r * nalgebra::DVector::from_column_slice(delta);
    let norm = image.norm();
    let scaled_norm = delta.iter().zip(scales).map(|(d, s)| (d / s).powi(2)).sum::<f64>().sqrt();
    // Inside the numerical null space the rank test already lost it and the explanation named it.
    if norm <= threshold * scaled_norm {
        return None;
    }
    let outside = (2.0 * raw.cost - raw.qtr.norm_squared()).max(0.0);
    let misfit = ((&image - &raw.qtr).norm_squared() + outside).sqrt();
    if misfit > 1e-6 * norm {
        return None;
    }
    let n_robot = problem.layout.robot.len();
    let base = explain::base_columns(problem);
    let largest = (0..n_robot)
        .filter(|&c| kinds[c] == crate::measure::ColumnKind::Length)
        .map(|c| delta[c].abs())
        .fold(0.0, f64::max);
    // Holding a length blocks the scale only if the scale really moves it.
    let pos = identifiable.iter().rposition(|&c| {
        c < n_robot
            && kinds[c] == crate::measure::ColumnKind::Length
            && delta[c].abs() > 1e-3 * largest
            && !base.contains(&c)
    })?;
    let held = identifiable.remove(pos);
    let dmax = delta.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut combination: Vec<(String, f64)> =
        (0..columns.len()).filter(|&c| delta[c].abs() > 1e-9 * dmax).map(|c| (columns[c].clone(), delta[c])).collect();
    explain::largest_first(&mut combination);
    let on_planes = planes_meeting_point(problem, est).is_some_and(|p| (p - centre).norm() < 1e-6);
    let robot = nalgebra::DVector::from_column_slice(&delta[..n_robot]);
    let lost = LostDirection {
        parameter: columns[held].clone(),
        kind: LossKind::Scale,
        description: format!(
            "uniform scale about ({:.1}, {:.1}, {:.1}) mm{}: every touch stays on its plane, so the touches cannot fix the robot's size (the cost even falls as the arm shrinks); fix one length, or add a known plane that does not pass through the centre (here {} is held)",
            centre.x * 1e3,
            centre.y * 1e3,
            centre.z * 1e3,
            if on_planes { ", the point where the planes meet" } else { "" },
            columns[held]
        ),
        combination,
        tool_motion: f64::NAN,
    };
    Some(HiddenScale { lost, motion: (j3 * robot).norm(), scaled_norm })
}

/// A hidden scale before the yardstick is known: the lost direction but for its tool motion
/// (NaN until [`HiddenScale::measured`]), the tool's motion along it and the step's scaled size.
struct HiddenScale {
    lost: LostDirection,
    motion: f64,
    scaled_norm: f64,
}

impl HiddenScale {
    /// The lost direction, its tool motion per unit scaled step relative to `yardstick`.
    fn measured(self, yardstick: f64) -> LostDirection {
        LostDirection { tool_motion: self.motion / (yardstick * self.scaled_norm), ..self.lost }
    }
}

/// Analyses the data set at `est`: singular values, rank, identifiable set, lost directions
/// in words, the paper's conditions and the indices.
///
/// # Example
///
/// ```
/// # use planecal_core::simulate::{perturb, place_touches, stream_rng, Sampling};
/// # use planecal_core::{puma560, DataSet, Plane, PlaneEntry, PumaOptions};
/// # fn main() -> planecal_core::Result<()> {
/// # // A PUMA 560 whose 23 study parameters are off by up to 1 mm / 0.1°, touching three planes.
/// # let nominal = puma560(PumaOptions::default())?;
/// # let mut rng = stream_rng(1, &[]);
/// # let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng)?;
/// # let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
/// #     .iter()
/// #     .enumerate()
/// #     .map(|(i, &(h, ax, ay))| {
/// #         let plane = Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay));
/// #         PlaneEntry { name: format!("P{i}"), plane, estimated: false }
/// #     })
/// #     .collect();
/// # let mut data = DataSet::new(6, planes.clone());
/// # for (s, entry) in planes.iter().enumerate() {
/// #     for q in place_touches(&actual, &entry.plane, 30, &Sampling::default(), &mut rng)?.joints {
/// #         data.add_touch(s, &q)?;
/// #     }
/// # }
/// use planecal_core::{analyze, Estimate, Layout, ObserveOptions, Problem};
///
/// let layout = Layout::new(&data, nominal.free_indices());
/// let problem = Problem::new(&nominal, &data, &layout)?;
/// let report = analyze(&problem, &Estimate::initial(&nominal, &data), &ObserveOptions::default())?;
/// // Three planes in general position identify all but one of the 24 free parameters: the
/// // first two joint offsets turn about the same axis, only their sum moves the tool.
/// assert_eq!(report.rank, nominal.free_indices().len() - 1);
/// assert_eq!(report.lost.len(), 1, "{:?}", report.lost);
/// assert_eq!(report.lost[0].kind, planecal_core::observe::LossKind::Redundant);
/// # Ok(())
/// # }
/// ```
pub fn analyze(problem: &Problem<'_>, est: &Estimate, options: &ObserveOptions) -> Result<ObservabilityReport> {
    Ok(analyze_for_fit(problem, est, options)?.0)
}

/// The identification side of the analysis: the reduction of every column at the start, the
/// column scales, the scaled triangle `r` and its singular values, the rank and the greedy
/// identifiable set.
struct Selection {
    raw: Reduced,
    /// The residuals at the start (from the same pass).
    residuals: Vec<f64>,
    scales: Vec<f64>,
    r: Mat<f64>,
    sv: Vec<f64>,
    threshold: f64,
    rank: usize,
    identifiable: Vec<usize>,
}

/// Reduces every column at `est`, scales, takes the SVD and chooses the identifiable set
/// (`preferred` columns first).
fn select(problem: &Problem<'_>, est: &Estimate, options: &ObserveOptions, preferred: &[usize]) -> Result<Selection> {
    let all: Vec<usize> = (0..problem.n_cols()).collect();
    let mut residuals = vec![0.0; problem.n_rows()];
    let raw = problem.reduce_with_residuals(est, &all, None, &mut residuals);
    let scales = column_scales(&raw.r, options.scaling);
    let r = Mat::from_fn(raw.r.nrows(), raw.r.ncols(), |i, j| raw.r[(i, j)] * scales[j]);
    let sv = linalg::svd_values(r.as_ref())?;
    let threshold = options.rank_tolerance * sv.first().copied().unwrap_or(0.0);
    let rank = sv.iter().filter(|&&s| s > threshold).count();
    let identifiable = select_columns(r.as_ref(), preferred, rank, threshold);
    Ok(Selection { raw, residuals, scales, r, sv, threshold, rank, identifiable })
}

/// What the analysis leaves for a fit that starts where it looked (the same `est`), so the fit
/// needs no pass over the data before its first step.
pub(crate) struct Start {
    /// The unweighted, unscaled reduction of the identifiable columns in ascending order.
    pub(crate) factor: Reduced,
    /// The residuals.
    pub(crate) residuals: Vec<f64>,
}

/// [`analyze`], and what a fit that starts from `est` reuses (none without columns): the
/// identifiable columns' reduction and the residuals there, from the analysis's one pass over
/// the data.
pub(crate) fn analyze_for_fit(
    problem: &Problem<'_>,
    est: &Estimate,
    options: &ObserveOptions,
) -> Result<(ObservabilityReport, Option<Start>)> {
    options.validate()?;
    checks::check_plane_guesses(problem, est)?;
    let columns = problem.layout.column_names(problem.model, problem.data);
    if columns.is_empty() {
        let report = ObservabilityReport {
            scaling: options.scaling,
            columns,
            rows: problem.n_rows(),
            singular_values: vec![],
            rank_tolerance: options.rank_tolerance,
            rank: 0,
            condition_number_all: 1.0,
            condition_number: 1.0,
            identifiable: vec![],
            lost: vec![],
            indices: Indices::from_singular_values(&[], problem.n_rows()),
            checks: checks::run(problem, est),
            length_reference: length_reference::diagnose(problem, est, &[]),
        };
        return Ok((report, None));
    }
    let mut preferred = vec![];
    for name in &options.prefer {
        match columns.iter().position(|c| c == name) {
            Some(c) => preferred.push(c),
            None => return Err(Error::UnknownParameter(name.clone())),
        }
    }
    let kinds = problem.layout.column_kinds(problem.model);
    let Selection { raw, residuals, scales, r, sv, threshold, rank, mut identifiable } =
        select(problem, est, options, &preferred)?;
    let tool = explain::ToolSample::new(problem, est);
    let scale = scale::scale_direction(problem, est, &tool.j3, &tool.tips);
    let yardstick = tool.yardstick(&scales);
    // The words are those of the chosen set; a hidden scale may hold one more column of it.
    let mut lost =
        explain::lost_directions(problem, est, &tool, yardstick, r.as_ref(), &scales, &identifiable, &columns, &kinds)?;
    let hidden = hidden_scale(
        problem,
        est,
        &tool,
        scale.as_ref(),
        &raw,
        &scales,
        threshold,
        &mut identifiable,
        &columns,
        &kinds,
    );
    lost.extend(hidden.map(|h| h.measured(yardstick)));
    // The identifiable columns' reduction, in column order: the fit's first iteration, and the
    // factor whose singular values are those of the identifiable columns of `r` (the same
    // column geometry), from a k × k triangle instead of the `l × k` columns.
    let mut ascending = identifiable.clone();
    ascending.sort_unstable();
    let kept = raw.restrict(&ascending);
    let sub = Mat::from_fn(kept.r.nrows(), ascending.len(), |i, j| kept.r[(i, j)] * scales[ascending[j]]);
    let sub_sv = if sub.ncols() == 0 { vec![] } else { linalg::svd_values(sub.as_ref())? };
    let condition_number = match (sub_sv.first(), sub_sv.last()) {
        (Some(a), Some(b)) if *b > 0.0 => a / b,
        _ => f64::INFINITY,
    };
    let s1 = sv.first().copied().unwrap_or(0.0);
    let smin = sv.last().copied().unwrap_or(0.0);
    let condition_number_all = if rank == sv.len() && smin > 0.0 { s1 / smin } else { f64::INFINITY };
    let length_reference = length_reference::diagnose(problem, est, &lost);
    let report = ObservabilityReport {
        scaling: options.scaling,
        columns,
        rows: problem.n_rows(),
        singular_values: sv,
        rank_tolerance: options.rank_tolerance,
        rank,
        condition_number_all,
        condition_number,
        identifiable,
        lost,
        indices: Indices::from_singular_values(&sub_sv, problem.n_rows()),
        checks: checks::run(problem, est),
        length_reference,
    };
    Ok((report, Some(Start { factor: kept, residuals })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The greedy selection written plainly (one vector per column, every column updated every
    /// step, the dependence test at each scan): the reference `select_columns` must equal.
    fn plain_selection(r: MatRef<'_, f64>, preferred: &[usize], rank: usize, threshold: f64) -> Vec<usize> {
        let n = r.ncols();
        let mut residual: Vec<Vec<f64>> = (0..n).map(|c| r.col(c).iter().copied().collect()).collect();
        let mut chosen: Vec<usize> = vec![];
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut basis: Vec<Vec<f64>> = vec![];
        let mut accept = |residual: &mut Vec<Vec<f64>>, chosen: &mut Vec<usize>, c: usize| {
            let mut v = residual[c].clone();
            for b in &basis {
                let d: f64 = b.iter().zip(&v).map(|(x, y)| x * y).sum();
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            let len = norm(&v);
            v.iter_mut().for_each(|x| *x /= len);
            for (j, other) in residual.iter_mut().enumerate() {
                if !chosen.contains(&j) && j != c {
                    let d: f64 = v.iter().zip(other.iter()).map(|(x, y)| x * y).sum();
                    other.iter_mut().zip(&v).for_each(|(x, y)| *x -= d * y);
                }
            }
            basis.push(v);
            chosen.push(c);
        };
        for &c in preferred {
            if chosen.len() < rank && !chosen.contains(&c) && norm(&residual[c]) > threshold {
                accept(&mut residual, &mut chosen, c);
            }
        }
        while chosen.len() < rank {
            let mut best: Option<(usize, f64)> = None;
            for c in (0..n).filter(|c| !chosen.contains(c)) {
                let len = norm(&residual[c]);
                if best.is_none_or(|b| len > b.1 * (1.0 + 1e-9)) {
                    best = Some((c, len));
                }
            }
            match best {
                Some((c, len)) if len > threshold => accept(&mut residual, &mut chosen, c),
                _ => break,
            }
        }
        chosen
    }

    proptest! {
        /// Over rank-deficient matrices with repeated columns (exact ties), columns scaled over
        /// six decades (lengths against angles) and preferred columns, some dependent: the
        /// vectorised selection that stops updating fallen columns chooses what the plain one does.
        #[test]
        fn the_selection_is_the_plain_gram_schmidt_selection(
            rows in 2usize..20,
            cols in 1usize..24,
            rank in 1usize..12,
            entries in prop::collection::vec(-1.0..1.0f64, 24 * 24),
            repeats in prop::collection::vec(0usize..24, 0..6),
            decades in prop::collection::vec(-3i32..3, 24),
            preferred in prop::collection::vec(0usize..24, 0..5),
        ) {
            let rank = rank.min(rows).min(cols);
            let mut columns: Vec<usize> = (0..cols).collect();
            for (i, &c) in repeats.iter().enumerate() {
                if i + 1 < cols {
                    columns[cols - 1 - i] = c % cols;
                }
            }
            let r = Mat::from_fn(rows, cols, |i, j| {
                let c = columns[j];
                (0..rank).map(|k| entries[i * 24 + k] * entries[(12 + k) * 24 + c]).sum::<f64>() * 10f64.powi(decades[c])
            });
            let preferred: Vec<usize> = preferred.iter().map(|c| c % cols).collect();
            let sv = linalg::svd_values(r.as_ref()).unwrap();
            let threshold = DEFAULT_RANK_TOLERANCE * sv[0];
            let numerical = sv.iter().filter(|&&s| s > threshold).count();
            prop_assert_eq!(
                select_columns(r.as_ref(), &preferred, numerical, threshold),
                plain_selection(r.as_ref(), &preferred, numerical, threshold)
            );
        }
    }
}
