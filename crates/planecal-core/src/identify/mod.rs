//! Identification: fit the identifiable parameters (and estimated planes) to the data, with
//! robust reweighting, and report the result honestly — termination, residuals, uncertainty.

mod loss;
mod lm;

pub use lm::{LmOptions, Stop};
pub use loss::{robust_scale, Loss};

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::measure::{DataSet, Estimate, Layout, PlaneEntry, Problem, Reduced};
use crate::model::KinematicModel;
use crate::observe::{self, ObservabilityReport, ObserveOptions};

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
        FitOptions { observe: ObserveOptions::default(), lm: LmOptions::default(), loss: Loss::Squared, drop_beyond: None, outlier_threshold: 3.0 }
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
    pub model: Option<KinematicModel>,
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
    pub fn calibrated_model(&self) -> &KinematicModel {
        self.model.as_ref().expect("calibrate always sets the model")
    }

    /// Predicted 3 × 3 covariance of the tool point at joints `q` from the parameter covariance.
    pub fn predicted_point_covariance(&self, q: &[f64]) -> Result<Matrix3<f64>> {
        let model = self.calibrated_model();
        let u = self.uncertainty.as_ref().ok_or_else(|| Error::Numerical("no uncertainty: the fit has no residual degrees of freedom".into()))?;
        let (_, jac) = model.point_jacobian(q)?;
        let mut out = Matrix3::zeros();
        let k = u.names.len();
        let cols: Vec<Option<usize>> = u.names.iter().map(|n| model.param_index(n).ok()).collect();
        for a in 0..k {
            for b in 0..k {
                if let (Some(i), Some(j)) = (cols[a], cols[b]) {
                    out += jac.column(i) * jac.column(j).transpose() * u.covariance[a * k + b];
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
        let norms: Vec<f64> = (0..data.n_points()).map(|i| (r[nt + 3 * i].powi(2) + r[nt + 3 * i + 1].powi(2) + r[nt + 3 * i + 2].powi(2)).sqrt()).collect();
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
pub fn calibrate(model: &KinematicModel, data: &DataSet, options: &FitOptions) -> Result<Calibration> {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout)?;
    let start = Estimate::initial(model, data);
    let (report, all_columns) = observe::analyze_factored(&problem, &start, &options.observe)?;
    let mut active = report.identifiable.clone();
    active.sort_unstable();
    // The analysis reduced every column at the start: the first LM iteration needs only the active ones.
    let first = all_columns.map(|f| f.restrict(&active));
    let names = report.columns.clone();

    let mut r0 = vec![0.0; problem.n_rows()];
    problem.residuals(&start, &mut r0);
    let residuals_before = residual_stats(data, &r0);

    let mut weights: Option<Vec<f64>> = None;
    let mut run = lm::run(&problem, &start, &active, None, first, &options.lm);
    // The row weights of the last LM run: its final factor serves the covariance only if the
    // covariance uses the same weights.
    let mut run_weights: Option<Vec<f64>> = None;
    let mut iterations = run.iterations;
    let mut outliers = vec![];
    // The data set without the dropped touches, only when a robust fit drops some.
    let mut working: Option<DataSet> = None;
    if options.loss.is_robust() && matches!(run.stop, Stop::Converged(_)) {
        let mut r = vec![0.0; problem.n_rows()];
        for _round in 0..20 {
            problem.residuals(&run.estimate, &mut r);
            let s = robust_scale(&r).max(1e-15);
            let w: Vec<f64> = r.iter().map(|x| options.loss.weight(x / s).sqrt()).collect();
            let change = weights.as_ref().map_or(f64::INFINITY, |old: &Vec<f64>| old.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
            weights = Some(w);
            if change < 1e-6 {
                break;
            }
            run = lm::run(&problem, &run.estimate, &active, weights.as_deref(), None, &options.lm);
            run_weights.clone_from(&weights);
            iterations += run.iterations;
            if !matches!(run.stop, Stop::Converged(_)) {
                break;
            }
        }
        problem.residuals(&run.estimate, &mut r);
        let s = robust_scale(&r).max(1e-15);
        for i in 0..data.n_touches() {
            let u = r[i] / s;
            if u.abs() > options.outlier_threshold {
                outliers.push(Outlier { touch: i, residual: r[i], weight: options.loss.weight(u), dropped: options.drop_beyond.is_some_and(|t| u.abs() > t) });
            }
        }
        if let Some(t) = options.drop_beyond {
            let kept: Vec<usize> = (0..data.n_touches()).filter(|&i| (r[i] / s).abs() <= t).collect();
            if kept.len() != data.n_touches() {
                let points: Vec<usize> = (0..data.n_points()).collect();
                working = Some(data.subset(&kept, &points));
            }
            weights = None;
        }
    }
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

    let termination = match &run.stop {
        Stop::Diverged(why) => Termination::Diverged(why.clone()),
        Stop::IterationCap => Termination::IterationCap,
        Stop::Converged(why) => {
            let lost: Vec<String> = report.lost.iter().filter(|l| l.kind.is_incomplete()).map(|l| format!("{}: {}", l.parameter, l.description)).collect();
            if lost.is_empty() { Termination::Converged(why.clone()) } else { Termination::RankDeficient(lost.join("; ")) }
        }
    };

    let mut r = vec![0.0; data.n_rows()];
    Problem::new(model, data, &layout)?.residuals(&run.estimate, &mut r);
    let residuals_after = residual_stats(data, &r);
    let factor = if run_weights == weights { run.factor.take() } else { None };
    let uncertainty = uncertainty(problem, &run.estimate, &active, weights.as_deref(), factor, &names);

    let mut calibrated = model.clone();
    calibrated.set_values(&run.estimate.values)?;
    let mut planes = data.planes().to_vec();
    for (p, est) in planes.iter_mut().zip(&run.estimate.planes) {
        p.plane = *est;
    }
    let fixed = report
        .lost
        .iter()
        .map(|l| (l.parameter.clone(), format!("{} ({})", l.description, l.kind)))
        .collect();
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

/// σ̂²(JᵀJ)⁻¹ on the active columns, from the R factor of the (weighted) Jacobian at `est`
/// (`factor`, if the fit left it, else a new reduction).
fn uncertainty(problem: &Problem<'_>, est: &Estimate, active: &[usize], sqrt_w: Option<&[f64]>, factor: Option<Reduced>, names: &[String]) -> Option<Uncertainty> {
    let (m, k) = (problem.n_rows(), active.len());
    if k == 0 || m <= k {
        return None;
    }
    let reduced = factor.unwrap_or_else(|| problem.reduce(est, active, None, sqrt_w));
    let rinv = reduced.r.try_inverse()?;
    let ssr = 2.0 * reduced.cost;
    let sigma2 = ssr / (m - k) as f64;
    let cov = &rinv * rinv.transpose() * sigma2;
    let std_dev: Vec<f64> = (0..k).map(|i| cov[(i, i)].sqrt()).collect();
    let mut correlated = vec![];
    for a in 0..k {
        for b in a + 1..k {
            let rho = cov[(a, b)] / (std_dev[a] * std_dev[b]);
            if rho.abs() >= 0.9 {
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
