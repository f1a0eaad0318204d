//! The a-priori accuracy of a set of touches: the information matrix of the linearised
//! identification problem on the identifiable set, propagated to the tool point at the task
//! configurations (docs/plan.md, "The prediction").

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rayon::prelude::*;

use super::spec::{PlanOptions, TaskRegion};
use crate::error::{Error, Result};
use crate::ik::{self, IkOptions, IkTarget};
use crate::measure::{DataSet, Estimate, Layout, Problem};
use crate::model::{JointType, Model};
use crate::observe::{Accuracy, ObserveOptions, analyze};
use crate::simulate::stream_rng;

/// First element of the task region's random streams.
const TASK_STREAM: u64 = 2;
/// The percentile reported beside the mean.
const PERCENTILE: f64 = 0.95;

/// The linearised design of a set of touches on chosen columns: each row `√wᵢ·aᵢ`, the
/// identification row divided by the touch's own standard deviation, so the information
/// matrix is `AᵀA`.
pub(crate) struct Rows {
    /// `n × k`, one row per touch.
    pub(crate) a: DMatrix<f64>,
}

/// The weighted identification rows of every touch of `data` on the columns `columns` (indices
/// into `layout`), at the nominal model and the data's planes.
pub(crate) fn touch_rows(
    model: &Model,
    data: &DataSet,
    layout: &Layout,
    columns: &[usize],
    options: &PlanOptions,
) -> Result<Rows> {
    let problem = Problem::new(model, data, layout)?;
    let (n, nc) = (data.n_touches(), layout.n_cols());
    if data.n_points() > 0 {
        return Err(Error::Data("a plan predicts touches only; the data set has point measurements".into()));
    }
    let mut r = vec![0.0; problem.n_rows()];
    let mut jac = vec![0.0; problem.n_rows() * nc];
    problem.linearize(&Estimate::initial(model, data), &mut r, &mut jac);
    let sd: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (s, q) = data.touch(i);
            let normal = data.planes()[s].plane.normal();
            let (_, jq) = crate::kinematics::joint_jacobian(model, model.values(), q)?;
            let row = normal.transpose() * jq.rows(0, 3);
            Ok(options.touch_variance(row.norm_squared()).sqrt())
        })
        .collect::<Result<_>>()?;
    Ok(Rows { a: DMatrix::from_fn(n, columns.len(), |i, j| jac[i * nc + columns[j]] / sd[i]) })
}

/// The configurations of the task region: sampled within the limits, checked against them, or
/// reached by IK. Errors name the configuration or point and the joint.
pub fn task_configurations(model: &Model, options: &PlanOptions) -> Result<Vec<Vec<f64>>> {
    match &options.task {
        TaskRegion::Workspace { samples } => {
            let ranges = model
                .joints()
                .iter()
                .map(|j| {
                    let (lo, hi) = match j.kind {
                        JointType::Revolute => (j.limits.0.max(-std::f64::consts::PI), j.limits.1.min(std::f64::consts::PI)),
                        _ => j.limits,
                    };
                    if lo.is_finite() && hi.is_finite() {
                        Ok((lo, hi))
                    } else {
                        Err(Error::Data(format!(
                            "task region: joint `{}` has no limits, so the workspace cannot be sampled from them; give the task region as joints or points",
                            j.name
                        )))
                    }
                })
                .collect::<Result<Vec<_>>>()?;
            let mut rng = stream_rng(options.seed, &[TASK_STREAM]);
            Ok((0..*samples)
                .map(|_| ranges.iter().map(|&(lo, hi)| if lo < hi { rng.random_range(lo..=hi) } else { lo }).collect())
                .collect())
        }
        TaskRegion::Joints(list) => {
            for (i, q) in list.iter().enumerate() {
                model.check_joints(i, q)?;
                for (j, (v, joint)) in q.iter().zip(model.joints()).enumerate() {
                    if !(*v >= joint.limits.0 && *v <= joint.limits.1) {
                        return Err(Error::Data(format!(
                            "task configuration {i}: joint {j} (`{}`) = {v} is outside its limits [{}, {}] (rad or m)",
                            joint.name, joint.limits.0, joint.limits.1
                        )));
                    }
                }
            }
            Ok(list.clone())
        }
        TaskRegion::Points(points) => points
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let target = IkTarget { point: nalgebra::Vector3::new(p[0], p[1], p[2]), axis: None };
                if let Err((field, why)) = target.validate() {
                    return Err(Error::Data(format!("task point {i}: {field}: {why}")));
                }
                let mut rng = stream_rng(options.seed, &[TASK_STREAM, 1 + i as u64]);
                let seed = vec![0.0; model.n_joints()];
                let ik = IkOptions { min_singular_value: 0.0, ..IkOptions::default() };
                ik::solve(model, model.values(), &target, &seed, &ik, &mut rng).map(|s| s.joints).ok_or_else(|| {
                    Error::Data(format!(
                        "task point {i} ({:.1}, {:.1}, {:.1}) mm is outside the robot's reach within its joint limits",
                        p[0] * 1e3,
                        p[1] * 1e3,
                        p[2] * 1e3
                    ))
                })
            })
            .collect(),
    }
}

/// Tool-point Jacobians at the task configurations on the chosen columns (3 × k each): the
/// robot columns of `layout` among `columns`; a plane column moves no tool point.
pub(crate) fn task_jacobians(
    model: &Model,
    configs: &[Vec<f64>],
    layout: &Layout,
    columns: &[usize],
) -> Result<Vec<DMatrix<f64>>> {
    let params: Vec<usize> = layout.robot.clone();
    let flat: Vec<f64> = configs.iter().flatten().copied().collect();
    let jac = crate::kinematics::batch::point_jacobians(model, model.values(), &flat, configs.len(), &params)?;
    let np = params.len();
    Ok((0..configs.len())
        .map(|t| {
            DMatrix::from_fn(3, columns.len(), |a, j| {
                let c = columns[j];
                if c < np { jac[(t * 3 + a) * np + c] } else { 0.0 }
            })
        })
        .collect())
}

/// The inverse of a symmetric positive definite matrix through its Cholesky factor, after
/// scaling it to a unit diagonal (columns in m and rad differ by orders of magnitude); `None`
/// when it is not positive definite.
pub(crate) fn spd_inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let k = m.nrows();
    let d: Vec<f64> = (0..k).map(|i| m[(i, i)]).collect();
    if !d.iter().all(|&x| x > 0.0 && x.is_finite()) {
        return None;
    }
    let s = DVector::from_iterator(k, d.iter().map(|x| 1.0 / x.sqrt()));
    let scaled = DMatrix::from_fn(k, k, |i, j| m[(i, j)] * s[i] * s[j]);
    let inv = scaled.cholesky()?.inverse();
    Some(DMatrix::from_fn(k, k, |i, j| inv[(i, j)] * s[i] * s[j]))
}

/// The accuracy of the parameter covariance `cov` (k × k) at the task Jacobians.
pub(crate) fn accuracy_of(cov: &DMatrix<f64>, task: &[DMatrix<f64>]) -> Accuracy {
    let mut errors: Vec<f64> = task.iter().map(|j| (j * cov * j.transpose()).trace().max(0.0).sqrt()).collect();
    if errors.is_empty() {
        return Accuracy::UNDETERMINED;
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    errors.sort_by(f64::total_cmp);
    let rank = ((PERCENTILE * errors.len() as f64).ceil() as usize).clamp(1, errors.len());
    Accuracy { mean, p95: errors[rank - 1] }
}

/// The accuracy of the design `rows` (its information `AᵀA`), or [`Accuracy::UNDETERMINED`]
/// when the information is singular.
pub(crate) fn accuracy_of_rows(rows: &Rows, task: &[DMatrix<f64>]) -> Accuracy {
    match spd_inverse(&(rows.a.transpose() * &rows.a)) {
        Some(cov) => accuracy_of(&cov, task),
        None => Accuracy::UNDETERMINED,
    }
}

/// The weighted design of a set of touches, for an outside optimiser (e.g. a convex D-optimal
/// design over the same candidates): what [`predicted_accuracy`] inverts.
#[derive(Clone, Debug, PartialEq)]
pub struct InformationRows {
    /// `n × k`: row `i` is touch `i`'s identification row on the identifiable columns (SI
    /// units) divided by its own standard deviation, so the information matrix is `AᵀA`.
    pub rows: DMatrix<f64>,
    /// Names of the `k` identifiable columns (robot parameters, then plane charts).
    pub identifiable: Vec<String>,
}

/// The weighted identification rows of the touches of `data` for the parameters `free`, on the
/// identifiable set that [`analyze`] finds in `data` — the rows of [`predicted_accuracy`].
pub fn information_rows(
    model: &Model,
    data: &DataSet,
    free: &[usize],
    options: &PlanOptions,
) -> Result<InformationRows> {
    let design = Design::of(model, data, free, options)?;
    Ok(InformationRows { rows: design.rows.a, identifiable: design.names })
}

/// The design of `data` on the identifiable set `analyze` finds in it: what
/// [`information_rows`] returns and [`predicted_accuracy`] inverts, built once for both.
struct Design {
    layout: Layout,
    /// Identifiable columns (indices into `layout`) and their names.
    identifiable: Vec<usize>,
    names: Vec<String>,
    rows: Rows,
}

impl Design {
    fn of(model: &Model, data: &DataSet, free: &[usize], options: &PlanOptions) -> Result<Design> {
        options.validate()?;
        let layout = Layout::new(data, free.to_vec());
        let problem = Problem::new(model, data, &layout)?;
        let report = analyze(&problem, &Estimate::initial(model, data), &ObserveOptions::default())?;
        let rows = touch_rows(model, data, &layout, &report.identifiable, options)?;
        let names = report.identifiable.iter().map(|&c| report.columns[c].clone()).collect();
        Ok(Design { layout, identifiable: report.identifiable, names, rows })
    }
}

/// The predicted accuracy of calibrating the parameters `free` (model parameter indices) from
/// the touches of `data`: the information matrix of the identification Jacobian (each row
/// weighted by its touch's own variance `σ²‖nᵀJ_q‖² + r²/3`), restricted to the identifiable
/// set that [`analyze`] finds in `data` (the planes' `estimated` flags decide the plane
/// columns), inverted and propagated to the tool point at the task configurations of
/// `options.task`. Fails when the information is singular (then `analyze` says why).
pub fn predicted_accuracy(model: &Model, data: &DataSet, free: &[usize], options: &PlanOptions) -> Result<Accuracy> {
    let design = Design::of(model, data, free, options)?;
    let task = task_jacobians(model, &task_configurations(model, options)?, &design.layout, &design.identifiable)?;
    let a = &design.rows.a;
    let cov = spd_inverse(&(a.transpose() * a)).ok_or_else(|| {
        Error::Numerical("the information matrix of the identifiable set is not positive definite".into())
    })?;
    Ok(accuracy_of(&cov, &task))
}
