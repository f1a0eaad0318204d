//! Identification: fit the identifiable parameters (and estimated planes) to the data, with
//! robust reweighting, and report the result honestly — termination, residuals, uncertainty.

mod lm;
mod loss;

pub use lm::LmOptions;
pub(crate) use lm::Stop;
use loss::robust_scale;
pub use loss::{CAUCHY_K, HUBER_K, Loss, median};

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::measure::{DataSet, Estimate, Layout, PlaneEntry, Problem, Reduced};
use crate::model::Model;
use crate::observe::{self, ObservabilityReport, ObserveOptions};

/// Most reweighting rounds of IRLS. Each round is a full LM fit; the weights of the losses here
/// settle in a handful of rounds, so the cap only stops a cycle between two weightings.
const IRLS_MAX_ROUNDS: usize = 20;
/// IRLS stops when no √weight changes by more than this between rounds: a change that small
/// moves the estimate far below the measurement noise.
const IRLS_WEIGHT_CHANGE: f64 = 1e-6;
/// Floor of the robust scale σ̂ (m): an exact fit (σ̂ = 0) must not divide its residuals by zero.
/// A femtometre is far below any measurement, so real residuals are never standardized by it.
const SCALE_FLOOR: f64 = 1e-15;
/// |correlation| from which two estimated unknowns are reported as strongly correlated.
const STRONG_CORRELATION: f64 = 0.9;

/// Settings of a calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Observability analysis that chooses the identifiable set.
    pub observe: ObserveOptions,
    /// Levenberg–Marquardt stopping rules.
    pub lm: LmOptions,
    /// Loss (robust losses run IRLS).
    pub loss: Loss,
    /// Touches whose standardized residual exceeds this are dropped and the fit redone.
    pub drop_beyond: Option<f64>,
    /// Standardized residual above which a touch is listed as an outlier.
    pub outlier_threshold: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            observe: ObserveOptions::default(),
            lm: LmOptions::default(),
            loss: Loss::Squared,
            drop_beyond: None,
            outlier_threshold: 3.0,
        }
    }
}

/// A number that must be finite and positive: NaN compares false with everything, so a NaN
/// guard (`change > max`) would never fire and a negative one would fire on every step.
fn positive(field: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Data(format!("invalid fit option `{field}` = {value}: it must be a positive finite number{unit}")))
    }
}

impl FitOptions {
    /// Refuses settings that would silently switch a rule off or make it meaningless: a NaN,
    /// infinite, zero or negative guard, tolerance, tuning constant or threshold, no iteration
    /// at all, or `drop_beyond` with the squared loss (which standardizes no residuals and so
    /// has no outliers to drop). Every front (CLI, Python) and [`calibrate`] itself call it.
    pub fn validate(&self) -> Result<()> {
        let lm = &self.lm;
        if lm.max_iterations == 0 {
            return Err(Error::Data(
                "invalid fit option `max_iterations` = 0: the fit needs at least one iteration".into(),
            ));
        }
        for (field, v) in [
            ("cost_tolerance", lm.cost_tolerance),
            ("step_tolerance", lm.step_tolerance),
            ("gradient_tolerance", lm.gradient_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Data(format!("invalid fit option `{field}` = {v}: it must be a finite number ≥ 0")));
            }
        }
        positive("max_length_change", lm.max_length_change, " (m)")?;
        positive("max_angle_change", lm.max_angle_change, " (rad)")?;
        self.observe.validate()?;
        if let Loss::Huber { k } | Loss::Cauchy { k } = self.loss {
            positive("k", k, " (the loss's tuning constant)")?;
        }
        positive("outlier_threshold", self.outlier_threshold, " (standardized residual)")?;
        if let Some(t) = self.drop_beyond {
            positive("drop_beyond", t, " (standardized residual)")?;
            if !self.loss.is_robust() {
                return Err(Error::Data(format!(
                    "invalid fit option `drop_beyond` = {t}: dropping needs a robust loss (huber or cauchy); the squared loss finds no outliers to drop"
                )));
            }
        }
        Ok(())
    }
}

/// How the calibration ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", content = "reason", rename_all = "snake_case")]
pub enum Termination {
    /// Converged on a full-information problem: a calibration.
    Converged(String),
    /// Iteration cap reached before convergence.
    IterationCap,
    /// The data cannot determine some motion of the tool: not a calibration.
    RankDeficient(String),
    /// The fit ran away: not a calibration.
    Diverged(String),
}

/// How a calibration ended, without the words: what the study counts and fronts compare.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Converged on a full-information problem: a calibration.
    Converged,
    /// Iteration cap reached before convergence.
    IterationCap,
    /// The data cannot determine some motion of the tool: not a calibration.
    RankDeficient,
    /// The fit ran away: not a calibration.
    Diverged,
}

impl crate::named::Named for Status {
    const WHAT: &'static str = "status";
    const ALL: &'static [Self] = &[Status::Converged, Status::IterationCap, Status::RankDeficient, Status::Diverged];

    fn as_str(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationCap => "iteration_cap",
            Status::RankDeficient => "rank_deficient",
            Status::Diverged => "diverged",
        }
    }
}
crate::named::named_str!(Status);

/// The status's one spelling (`{:<14}` pads it).
impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(crate::named::Named::as_str(*self))
    }
}

impl Termination {
    /// The status, without the reason.
    pub fn status(&self) -> Status {
        match self {
            Termination::Converged(_) => Status::Converged,
            Termination::IterationCap => Status::IterationCap,
            Termination::RankDeficient(_) => Status::RankDeficient,
            Termination::Diverged(_) => Status::Diverged,
        }
    }

    /// Why it ended, in words (none for the iteration cap).
    pub fn reason(&self) -> Option<&str> {
        match self {
            Termination::Converged(r) | Termination::RankDeficient(r) | Termination::Diverged(r) => Some(r),
            Termination::IterationCap => None,
        }
    }

    /// Why the result is not a calibration to use, as the clause after "not a calibration:";
    /// `None` when it converged.
    pub fn refusal(&self) -> Option<String> {
        match self {
            Termination::Converged(_) => None,
            Termination::Diverged(w) => Some(format!("the fit diverged ({w})")),
            Termination::IterationCap => Some("the iteration cap was reached".into()),
            Termination::RankDeficient(w) => Some(format!("the data cannot determine some motion of the tool: {w}")),
        }
    }
}

/// How the fit ended, in words for people (the reports' `fit:` line).
impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Termination::Converged(w) => write!(f, "converged ({w})"),
            Termination::IterationCap => f.write_str("stopped at the iteration cap"),
            Termination::RankDeficient(w) => write!(f, "converged, but NOT a complete calibration: {w}"),
            Termination::Diverged(w) => write!(f, "diverged: {w}"),
        }
    }
}

/// Residual statistics of one plane (or of the point measurements).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualStats {
    /// Plane name, or `points`.
    pub name: String,
    /// Number of measurements.
    pub count: usize,
    /// Root mean square (m); for points, of the error norms.
    pub rms: f64,
    /// Largest absolute value (m).
    pub max: f64,
}

/// A touch the robust loss down-weighted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outlier {
    /// Touch index in the input data set.
    pub touch: usize,
    /// Residual (m).
    pub residual: f64,
    /// Final IRLS weight.
    pub weight: f64,
    /// Whether it was dropped before the final fit.
    pub dropped: bool,
}

/// Parameter uncertainty on the identified subset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Uncertainty {
    /// Estimated measurement noise σ̂ (m).
    pub sigma: f64,
    /// Names of the identified unknowns (rows/columns of `covariance`).
    pub names: Vec<String>,
    /// Covariance σ̂²(JᵀJ)⁻¹, row-major.
    pub covariance: Vec<f64>,
    /// Standard deviations, SI.
    pub std_dev: Vec<f64>,
    /// Pairs with |correlation| ≥ 0.9, strongest first.
    pub correlated: Vec<(String, String, f64)>,
}

/// The result of a calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// How it ended. Only [`Termination::Converged`] is a calibration to use.
    pub termination: Termination,
    /// LM iterations (summed over IRLS rounds).
    pub iterations: usize,
    /// Cost ½Σwr² after each accepted step of the last LM run.
    pub cost_history: Vec<f64>,
    /// The model with the estimated values.
    #[serde(skip)]
    pub model: Option<Model>,
    /// Parameter values after the fit, by name (SI).
    pub values: Vec<(String, f64)>,
    /// Planes after the fit.
    pub planes: Vec<PlaneEntry>,
    /// Unknowns that were estimated.
    pub estimated: Vec<String>,
    /// Unknowns held fixed, with the reason.
    pub fixed: Vec<(String, String)>,
    /// The observability analysis that chose the estimated set (at the start).
    pub observability: ObservabilityReport,
    /// Residuals per plane (and points) before the fit.
    pub residuals_before: Vec<ResidualStats>,
    /// Residuals per plane (and points) after the fit.
    pub residuals_after: Vec<ResidualStats>,
    /// Uncertainty of the estimated unknowns.
    pub uncertainty: Option<Uncertainty>,
    /// Touches down-weighted or dropped by the robust loss.
    pub outliers: Vec<Outlier>,
}

impl Calibration {
    /// Whether this is a calibration to use (converged, full information).
    pub fn is_calibration(&self) -> bool {
        matches!(self.termination, Termination::Converged(_))
    }

    /// The calibrated model (present after [`calibrate`]).
    pub fn calibrated_model(&self) -> &Model {
        self.model.as_ref().expect("calibrate always sets the model")
    }

    /// Predicted 3 × 3 covariance of the tool point at joints `q` from the parameter covariance.
    pub fn predicted_point_covariance(&self, q: &[f64]) -> Result<Matrix3<f64>> {
        let model = self.calibrated_model();
        let u = self
            .uncertainty
            .as_ref()
            .ok_or_else(|| Error::Numerical("no uncertainty: the fit has no residual degrees of freedom".into()))?;
        model.check_joints(0, q)?;
        let mut ws = crate::kinematics::Workspace::new(model);
        crate::kinematics::point_jacobian(model, model.values(), &mut ws, q);
        let column = |p: usize| nalgebra::Vector3::new(ws.row(0)[p], ws.row(1)[p], ws.row(2)[p]);
        let mut out = Matrix3::zeros();
        let k = u.names.len();
        let cols: Vec<Option<usize>> = u.names.iter().map(|n| model.param_index(n).ok()).collect();
        for a in 0..k {
            for b in 0..k {
                if let (Some(i), Some(j)) = (cols[a], cols[b]) {
                    out += column(i) * column(j).transpose() * u.covariance[a * k + b];
                }
            }
        }
        Ok(out)
    }
}

/// Residual statistics per plane and for points.
pub fn residual_stats(data: &DataSet, r: &[f64]) -> Vec<ResidualStats> {
    let mut out = vec![];
    for (s, p) in data.planes().iter().enumerate() {
        let vals: Vec<f64> = (0..data.n_touches()).filter(|&i| data.touch(i).0 == s).map(|i| r[i]).collect();
        out.push(stats(&p.name, &vals));
    }
    if data.n_points() > 0 {
        let nt = data.n_touches();
        let norms: Vec<f64> = (0..data.n_points())
            .map(|i| (r[nt + 3 * i].powi(2) + r[nt + 3 * i + 1].powi(2) + r[nt + 3 * i + 2].powi(2)).sqrt())
            .collect();
        out.push(stats("points", &norms));
    }
    out
}

fn stats(name: &str, v: &[f64]) -> ResidualStats {
    let n = v.len();
    let rms = if n == 0 { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt() };
    ResidualStats { name: name.into(), count: n, rms, max: v.iter().fold(0.0, |m, x| f64::max(m, x.abs())) }
}

/// Calibrates `model`'s free parameters (and the data's estimated planes) from `data`.
///
/// The observability analysis at the start fixes what the data cannot identify; a lost
/// direction that moves the tool makes the result [`Termination::RankDeficient`].
///
/// # Example
///
/// ```
/// # use planecal_core::simulate::{perturb, place_touches, stream_rng, Sampling};
/// # use planecal_core::{puma560, DataSet, Plane, PlaneEntry, PumaOptions};
/// # fn main() -> planecal_core::Result<()> {
/// // A PUMA 560 whose 23 study parameters are off by up to 1 mm / 0.1°, touching three planes.
/// let nominal = puma560(PumaOptions::default())?;
/// let mut rng = stream_rng(1, &[]);
/// let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng)?;
/// let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
///     .iter()
///     .enumerate()
///     .map(|(i, &(h, ax, ay))| {
///         let plane = Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay));
///         PlaneEntry { name: format!("P{i}"), plane, estimated: false }
///     })
///     .collect();
/// let mut data = DataSet::new(6, planes.clone());
/// for (s, entry) in planes.iter().enumerate() {
///     for q in place_touches(&actual, &entry.plane, 30, &Sampling::default(), &mut rng)?.joints {
///         data.add_touch(s, &q)?;
///     }
/// }
/// use planecal_core::{calibrate, FitOptions};
///
/// let cal = calibrate(&nominal, &data, &FitOptions::default())?;
/// assert!(cal.is_calibration(), "{:?}", cal.termination);
/// // The plane residuals fall from the error of the nominal model to the planes' roughness (10 µm).
/// assert!(cal.residuals_before.iter().all(|s| s.rms > 1e-4));
/// assert!(cal.residuals_after.iter().all(|s| s.rms < 2e-5), "{:?}", cal.residuals_after);
/// # Ok(())
/// # }
/// ```
pub fn calibrate(model: &Model, data: &DataSet, options: &FitOptions) -> Result<Calibration> {
    options.validate()?;
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout)?;
    let start = Estimate::initial(model, data);
    // The fit starts from the analysis's reduction of the identifiable set and its residuals
    // at the start: no pass over the data before the first step.
    let (report, analysed) = observe::analyze_for_fit(&problem, &start, &options.observe)?;
    let mut active = report.identifiable.clone();
    active.sort_unstable();
    let (first, r0) = match analysed {
        Some(observe::Start { factor, residuals }) => (Some(factor), residuals),
        None => {
            let mut r0 = vec![0.0; problem.n_rows()];
            problem.residuals(&start, &mut r0);
            (None, r0)
        }
    };
    let mut run = lm::run(&problem, &start, &active, None, first, &options.lm);
    let names = report.columns.clone();
    let residuals_before = residual_stats(data, &r0);

    let mut iterations = run.iterations;
    let robust = if options.loss.is_robust() && matches!(run.stop, Stop::Converged(_)) {
        reweight(&problem, &active, &mut run, &mut iterations, options)?
    } else {
        Robust::default()
    };
    let Robust { weights, mut run_weights, outliers, working } = robust;
    let final_problem;
    let problem = if let Some(working) = &working {
        final_problem = Problem::new(model, working, &layout)?;
        let start_again = run.estimate.clone();
        run = lm::run(&final_problem, &start_again, &active, None, None, &options.lm);
        run_weights = None;
        iterations += run.iterations;
        &final_problem
    } else {
        &problem
    };
    let termination = termination(&run.stop, &report);

    // The last run's residuals are those of the data when no touch was dropped.
    let r = match run.residuals.take().filter(|_| working.is_none()) {
        Some(r) => r,
        None => {
            let mut r = vec![0.0; data.n_rows()];
            Problem::new(model, data, &layout)?.residuals(&run.estimate, &mut r);
            r
        }
    };
    let residuals_after = residual_stats(data, &r);
    let factor = if run_weights == weights { run.factor.take() } else { None };
    let uncertainty = uncertainty(problem, &run.estimate, &active, weights.as_deref(), factor, &names);

    let calibrated = model.with_values(&run.estimate.values)?;
    let mut planes = data.planes().to_vec();
    for (p, est) in planes.iter_mut().zip(&run.estimate.planes) {
        p.plane = *est;
    }
    let fixed = report.lost.iter().map(|l| (l.parameter.clone(), format!("{} ({})", l.description, l.kind))).collect();
    Ok(Calibration {
        termination,
        iterations,
        cost_history: run.cost_history,
        values: calibrated.parameters().iter().map(|p| (p.name.clone(), p.value)).collect(),
        model: Some(calibrated),
        planes,
        estimated: active.iter().map(|&c| names[c].clone()).collect(),
        fixed,
        observability: report,
        residuals_before,
        residuals_after,
        uncertainty,
        outliers,
    })
}

/// What the robust stage leaves for the final fit and the covariance.
#[derive(Default)]
struct Robust {
    /// √weights of the rows at the end (none after dropping: the final fit is unweighted).
    weights: Option<Vec<f64>>,
    /// The √weights the last LM run used: its final factor serves the covariance only if the
    /// covariance uses the same weights.
    run_weights: Option<Vec<f64>>,
    /// Touches beyond the outlier threshold.
    outliers: Vec<Outlier>,
    /// The data set without the dropped touches, only when some are dropped.
    working: Option<DataSet>,
}

/// IRLS from the converged least-squares fit `run`: weights from the standardized residuals
/// `r / σ̂` (σ̂ the robust scale), refit, until the weights settle; then the outliers, and the
/// data without the touches beyond `drop_beyond`. `run` and `iterations` follow the refits.
fn reweight(
    problem: &Problem<'_>,
    active: &[usize],
    run: &mut lm::LmRun,
    iterations: &mut usize,
    options: &FitOptions,
) -> Result<Robust> {
    let data = problem.data;
    let mut out = Robust::default();
    let mut r = vec![0.0; problem.n_rows()];
    for _round in 0..IRLS_MAX_ROUNDS {
        problem.residuals(&run.estimate, &mut r);
        let s = robust_scale(&r).max(SCALE_FLOOR);
        let w: Vec<f64> = r.iter().map(|x| options.loss.weight(x / s).sqrt()).collect();
        let change = out
            .weights
            .as_ref()
            .map_or(f64::INFINITY, |old: &Vec<f64>| old.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
        out.weights = Some(w);
        if change < IRLS_WEIGHT_CHANGE {
            break;
        }
        *run = lm::run(problem, &run.estimate, active, out.weights.as_deref(), None, &options.lm);
        out.run_weights.clone_from(&out.weights);
        *iterations += run.iterations;
        if !matches!(run.stop, Stop::Converged(_)) {
            break;
        }
    }
    problem.residuals(&run.estimate, &mut r);
    let s = robust_scale(&r).max(SCALE_FLOOR);
    for (i, &ri) in r.iter().enumerate().take(data.n_touches()) {
        let u = ri / s;
        if u.abs() > options.outlier_threshold {
            out.outliers.push(Outlier {
                touch: i,
                residual: ri,
                weight: options.loss.weight(u),
                dropped: options.drop_beyond.is_some_and(|t| u.abs() > t),
            });
        }
    }
    if let Some(t) = options.drop_beyond {
        let kept: Vec<usize> = (0..data.n_touches()).filter(|&i| (r[i] / s).abs() <= t).collect();
        if kept.is_empty() && data.n_points() == 0 {
            return Err(Error::Data(format!(
                "drop_beyond = {t} drops all {} touches: it is a standardized residual (residual / robust σ̂ = {:.3} mm); values near 3 drop gross outliers only",
                data.n_touches(),
                s * 1e3
            )));
        }
        if kept.len() != data.n_touches() {
            let points: Vec<usize> = (0..data.n_points()).collect();
            out.working = Some(data.subset(&kept, &points));
        }
        out.weights = None;
    }
    Ok(out)
}

/// The calibration's termination from the last LM stop: a converged fit is still not a
/// calibration when the analysis lost a direction that leaves it incomplete.
fn termination(stop: &Stop, report: &ObservabilityReport) -> Termination {
    match stop {
        Stop::Diverged(why) => Termination::Diverged(why.clone()),
        Stop::IterationCap => Termination::IterationCap,
        Stop::Converged(why) => {
            let lost: Vec<String> = report
                .lost
                .iter()
                .filter(|l| l.kind.is_incomplete())
                .map(|l| format!("{}: {}", l.parameter, l.description))
                .collect();
            if lost.is_empty() {
                Termination::Converged(why.clone())
            } else {
                Termination::RankDeficient(lost.join("; "))
            }
        }
    }
}

/// σ̂²(JᵀJ)⁻¹ on the active columns, from the R factor of the (weighted) Jacobian at `est`
/// (`factor`, if the fit left it, else a new reduction).
fn uncertainty(
    problem: &Problem<'_>,
    est: &Estimate,
    active: &[usize],
    sqrt_w: Option<&[f64]>,
    factor: Option<Reduced>,
    names: &[String],
) -> Option<Uncertainty> {
    let (m, k) = (problem.n_rows(), active.len());
    if k == 0 || m <= k {
        return None;
    }
    let reduced = factor.unwrap_or_else(|| problem.reduce(est, active, None, sqrt_w));
    // R is upper triangular: its inverse by back-substitution (a general inverse costs an LU).
    let rinv = reduced.r.solve_upper_triangular(&nalgebra::DMatrix::identity(k, k))?;
    let ssr = 2.0 * reduced.cost;
    let sigma2 = ssr / (m - k) as f64;
    let cov = &rinv * rinv.transpose() * sigma2;
    let std_dev: Vec<f64> = (0..k).map(|i| cov[(i, i)].sqrt()).collect();
    let mut correlated = vec![];
    for a in 0..k {
        for b in a + 1..k {
            let rho = cov[(a, b)] / (std_dev[a] * std_dev[b]);
            if rho.abs() >= STRONG_CORRELATION {
                correlated.push((names[active[a]].clone(), names[active[b]].clone(), rho));
            }
        }
    }
    correlated.sort_by(|x, y| y.2.abs().total_cmp(&x.2.abs()));
    Some(Uncertainty {
        sigma: sigma2.sqrt(),
        names: active.iter().map(|&c| names[c].clone()).collect(),
        covariance: (0..k * k).map(|i| cov[(i / k, i % k)]).collect(),
        std_dev,
        correlated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A value that would switch a rule off or make it meaningless.
    fn bad_value() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            -1e3..-1e-12f64
        ]
    }

    /// Sets field `which` of robust fit options to `v`; returns its name.
    fn corrupt(o: &mut FitOptions, which: usize, v: f64) -> &'static str {
        match which {
            0 => (o.lm.max_length_change = v, "max_length_change").1,
            1 => (o.lm.max_angle_change = v, "max_angle_change").1,
            2 => (o.observe.rank_tolerance = v, "rank_tolerance").1,
            3 => (o.outlier_threshold = v, "outlier_threshold").1,
            4 => (o.drop_beyond = Some(v), "drop_beyond").1,
            _ => (o.loss = Loss::Cauchy { k: v }, "`k`").1,
        }
    }

    proptest! {
        #[test]
        fn any_nan_negative_or_zero_setting_is_refused_by_name(which in 0usize..6, v in bad_value()) {
            let mut o = FitOptions { loss: Loss::Huber { k: 1.345 }, drop_beyond: Some(3.0), ..FitOptions::default() };
            prop_assert!(o.validate().is_ok());
            let field = corrupt(&mut o, which, v);
            let err = o.validate().unwrap_err().to_string();
            prop_assert!(err.contains(field), "{}", err);
        }

        #[test]
        fn tolerances_must_be_finite_and_not_negative(which in 0usize..3, v in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -1.0..-1e-300f64]) {
            let mut o = FitOptions::default();
            let slot = [&mut o.lm.cost_tolerance, &mut o.lm.step_tolerance, &mut o.lm.gradient_tolerance];
            *slot.into_iter().nth(which).unwrap() = v;
            prop_assert!(o.validate().is_err());
        }
    }

    #[test]
    fn drop_beyond_needs_a_robust_loss_and_no_iteration_is_refused() {
        let o = FitOptions { drop_beyond: Some(3.0), ..FitOptions::default() };
        assert!(o.validate().unwrap_err().to_string().contains("robust loss"));
        let mut o = FitOptions::default();
        o.lm.max_iterations = 0;
        assert!(o.validate().unwrap_err().to_string().contains("max_iterations"));
        assert!(FitOptions::default().validate().is_ok());
    }

    #[test]
    fn calibrate_itself_refuses_a_nan_guard() {
        let model = crate::model::scara_rrp().unwrap();
        let data = DataSet::new(model.n_joints(), vec![]);
        let mut o = FitOptions::default();
        o.lm.max_angle_change = f64::NAN;
        let err = calibrate(&model, &data, &o).unwrap_err().to_string();
        assert!(err.contains("max_angle_change"), "{err}");
    }
}
