//! Model selection (`select_model`) and compensation (`compensate`): thin wrappers over
//! planecal_core::select and planecal_core::compensate.

use numpy::PyArrayDyn;
use planecal_core::ik::{IkOptions, IkTarget};
use planecal_core::select::{self, Folds};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::analysis::{FitArgs, PyCalibration};
use crate::arrays::{out, rows, vector};
use crate::errors::{OrPy, data_err, guard, run_core};
use crate::measure::PyDataSet;
use crate::model::PyModel;

fn json_to_py<'py>(py: Python<'py>, value: &select::Selection) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| data_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Held-out model selection. `candidates`: list of lists of parameter names/patterns, small to
/// large (default: joint offsets → + tool point → + link lengths → the free set). Returns
/// `(report: dict, calibration: Calibration)` for the chosen set; `report["guard"]` is set when
/// no calibrated model should be shipped. `touch_poses`: one label (or None) per touch; touches
/// with the same label were recorded at one pose and are held out together. The keyword-only
/// fit options are `calibrate`'s, used by every fit of the selection.
#[pyfunction]
#[pyo3(signature = (
    model, data, candidates = None, holdout = "kfold", folds = 10, seed = 0, predict_at = None, touch_poses = None, *,
    loss = "squared", k = None, drop_beyond = None, outlier_threshold = 3.0, scaling = "si", rank_tolerance = 1e-8, prefer = None,
    max_iterations = None, cost_tolerance = None, step_tolerance = None, gradient_tolerance = None,
    max_length_change = None, max_angle_change = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn select_model<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    data: PyRef<'_, PyDataSet>,
    candidates: Option<Vec<Vec<String>>>,
    holdout: &str,
    folds: usize,
    seed: u64,
    predict_at: Option<Bound<'py, PyAny>>,
    touch_poses: Option<Vec<Option<String>>>,
    loss: &str,
    k: Option<f64>,
    drop_beyond: Option<f64>,
    outlier_threshold: f64,
    scaling: &str,
    rank_tolerance: f64,
    prefer: Option<Vec<String>>,
    max_iterations: Option<usize>,
    cost_tolerance: Option<f64>,
    step_tolerance: Option<f64>,
    gradient_tolerance: Option<f64>,
    max_length_change: Option<f64>,
    max_angle_change: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, PyCalibration)> {
    let fit = FitArgs {
        loss,
        k,
        drop_beyond,
        outlier_threshold,
        scaling,
        rank_tolerance,
        prefer,
        max_iterations,
        cost_tolerance,
        step_tolerance,
        gradient_tolerance,
        max_length_change,
        max_angle_change,
    }
    .options()?;
    let m = &model.inner;
    let cands = match candidates {
        None => select::default_candidates(m),
        Some(lists) => guard(|| select::candidates_from_patterns(m, &lists))?,
    };
    let folds = Folds::from_name(holdout, folds, seed).or_py()?;
    let at: Option<Vec<Vec<f64>>> = match predict_at {
        None => None,
        Some(q) => {
            let (flat, _) = rows(&q, m.n_joints(), "predict_at")?;
            Some(flat.chunks(m.n_joints()).map(<[f64]>::to_vec).collect())
        }
    };
    let d = &data.inner;
    let poses = touch_poses.map(select::pose_ids);
    let sel = run_core(py, || select::select_model(m, d, &cands, folds, poses.as_deref(), &fit, at.as_deref()))?;
    let calibration = sel.calibration.clone().ok_or_else(|| data_err("the selection returned no calibration"))?;
    Ok((json_to_py(py, &sel)?, PyCalibration { inner: calibration }))
}

/// Compensation of target points (N, 3) (and tool axes (N, 3), optional): returns a dict with
/// `joints` (N, n; NaN where not compensated), `nominal_joints`, `corrected_points` (N, 3; NaN
/// where the Cartesian correction is unsafe), `corrected_axes`, `residual` (N,), and `problems`
/// (list of str or None).
#[pyfunction]
#[pyo3(signature = (nominal, calibrated, points, axes = None, home = None))]
pub(crate) fn compensate<'py>(
    py: Python<'py>,
    nominal: PyRef<'_, PyModel>,
    calibrated: PyRef<'_, PyModel>,
    points: Bound<'py, PyAny>,
    axes: Option<Bound<'py, PyAny>>,
    home: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (nm, cm) = (&nominal.inner, &calibrated.inner);
    let n = nm.n_joints();
    let (pts, _) = rows(&points, 3, "points")?;
    let count = pts.len() / 3;
    let ax = match &axes {
        Some(a) => {
            let (v, _) = rows(a, 3, "axes")?;
            if v.len() != pts.len() {
                return Err(data_err(format!("axes has {} rows, points has {count}", v.len() / 3)));
            }
            Some(v)
        }
        None => None,
    };
    let home = match &home {
        Some(h) => vector(h, n, "home")?,
        None => vec![0.0; n],
    };
    let targets: Vec<IkTarget> = (0..count)
        .map(|i| IkTarget {
            point: nalgebra::Vector3::new(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]),
            axis: ax.as_ref().map(|a| nalgebra::Vector3::new(a[3 * i], a[3 * i + 1], a[3 * i + 2]).normalize()),
        })
        .collect();
    let result = run_core(py, || planecal_core::compensate::compensate(nm, cm, &targets, &home, &IkOptions::default()))?;
    let nan = f64::NAN;
    let joints: Vec<f64> = result.iter().flat_map(|c| c.joints.clone().unwrap_or(vec![nan; n])).collect();
    let nominal_joints: Vec<f64> = result.iter().flat_map(|c| c.nominal_joints.clone().unwrap_or(vec![nan; n])).collect();
    let cp: Vec<f64> = result.iter().flat_map(|c| c.corrected_point.map_or([nan; 3], |p| [p.x, p.y, p.z])).collect();
    let ca: Vec<f64> = result.iter().flat_map(|c| c.corrected_axis.map_or([nan; 3], |p| [p.x, p.y, p.z])).collect();
    let dict = PyDict::new(py);
    let arr = |data: Vec<f64>, shape: &[usize]| -> PyResult<Bound<'py, PyArrayDyn<f64>>> { out(py, data, shape) };
    dict.set_item("joints", arr(joints, &[count, n])?)?;
    dict.set_item("nominal_joints", arr(nominal_joints, &[count, n])?)?;
    dict.set_item("corrected_points", arr(cp, &[count, 3])?)?;
    dict.set_item("corrected_axes", arr(ca, &[count, 3])?)?;
    dict.set_item("residual", arr(result.iter().map(|c| c.residual).collect(), &[count])?)?;
    dict.set_item("problems", result.iter().map(|c| c.problem.clone()).collect::<Vec<_>>())?;
    Ok(dict)
}
