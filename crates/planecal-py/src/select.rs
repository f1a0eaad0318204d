//! Model selection (`select_model`) and compensation (`compensate`): thin wrappers over
//! planecal_core::select and planecal_core::compensate.

use numpy::PyArrayDyn;
use planecal_core::ik::{IkOptions, IkTarget};
use planecal_core::select::{self, Folds};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::analysis::{FitArgs, PyCalibration};
use crate::arrays::{out, rows, vector};
use crate::errors::{OrPy, data_err, run_core};
use crate::measure::PyDataSet;
use crate::model::PyModel;
use crate::report::{self, Inputs};
use crate::results::{attribute_item, attributes_dict, serde_result};

serde_result! {
    /// The held-out choice of a parameter set (planecal_core::select::Selection).
    "Selection", PySelection(select::Selection, inputs: Inputs) {
        /// How measurements were held out: {"type": "k_fold", "k", "seed"} or {"type": "leave_one_plane_out"}.
        folds,
        /// Scores, nominal first, then the candidates in the given order (dicts).
        scores,
        /// Index into `scores` of the chosen candidate (0 = nominal).
        chosen,
        /// Predicted accuracy of the chosen calibration (a dict), or None.
        predicted,
        /// Why no calibrated model should be shipped, or None when the guard did not fire.
        guard,
        /// The hold-outs' votes on the chosen candidate (dicts; empty when nominal is chosen).
        votes,
        /// The choice in a few lines.
        explanation,
    }
    methods {
        /// Ids of the report page's sections, in page order (those of `Calibration`).
        #[classattr]
        #[pyo3(name = "REPORT_SECTIONS")]
        fn report_sections(py: Python<'_>) -> PyResult<Py<pyo3::types::PyTuple>> {
            report::calibration_sections(py)
        }

        /// The report page of the chosen fit with the scores and the guard, as the CLI's
        /// `calibrate --select --report-html` writes it (Jupyter shows it).
        fn _repr_html_(&self, py: Python<'_>) -> PyResult<String> {
            report::selection_html(py, &self.inputs, &self.inner)
        }

        /// Writes the report page to `path` (atomically: all of it or, on failure, the old file).
        fn to_html(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
            report::write(&path, &self._repr_html_(py)?)
        }
    }
}

/// Held-out model selection. `candidates`: list of lists of parameter names/patterns, small to
/// large (default: joint offsets → + tool point → + link lengths → the free set). Returns
/// `(selection: Selection, calibration: Calibration)` for the chosen set; `selection.guard` is set when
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
) -> PyResult<(PySelection, PyCalibration)> {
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
    let (sel, inputs) = run_core(py, || {
        let cands = match candidates {
            None => select::default_candidates(m),
            Some(lists) => select::candidates_from_patterns(m, &lists)?,
        };
        let sel = select::select_model(m, d, &cands, folds, poses.as_deref(), &fit, at.as_deref())?;
        Ok((sel, report::inputs(m, d)))
    })?;
    let calibration = sel.calibration.clone().ok_or_else(|| data_err("the selection returned no calibration"))?;
    Ok((PySelection { inner: sel, inputs: inputs.clone() }, PyCalibration { inner: calibration, inputs }))
}

/// Compensated commands for N targets (planecal_core::compensate, one row per target).
#[pyclass(module = "planecal", name = "Compensation", frozen, get_all)]
pub struct PyCompensation {
    /// (N, n) joints that bring the calibrated robot onto each target; NaN where not compensated.
    joints: Py<PyArrayDyn<f64>>,
    /// (N, n) joints the nominal model would command; NaN where its IK failed.
    nominal_joints: Py<PyArrayDyn<f64>>,
    /// (N, 3) corrected tool points for a controller using the nominal model; NaN where unsafe.
    corrected_points: Py<PyArrayDyn<f64>>,
    /// (N, 3) corrected tool axes; NaN where the target constrains no axis.
    corrected_axes: Py<PyArrayDyn<f64>>,
    /// (N,) remaining position error of the calibrated model at `joints` (m).
    residual: Py<PyArrayDyn<f64>>,
    /// Why a target was not compensated, or None, per target.
    problems: Vec<Option<String>>,
}

/// The attributes of `Compensation`, in `to_dict()` order.
const COMPENSATION_FIELDS: [&str; 6] =
    ["joints", "nominal_joints", "corrected_points", "corrected_axes", "residual", "problems"];

#[pymethods]
impl PyCompensation {
    /// The result as plain Python types (arrays as nested lists), for JSON.
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        attributes_dict(slf.as_any(), &COMPENSATION_FIELDS)
    }

    /// `c["joints"]` as before this was a class: the attribute, as an array.
    fn __getitem__<'py>(slf: &Bound<'py, Self>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        attribute_item(slf.as_any(), key, &COMPENSATION_FIELDS)
    }

    fn __repr__(&self) -> String {
        let failed = self.problems.iter().filter(|p| p.is_some()).count();
        format!("Compensation(targets={}, not_compensated={failed})", self.problems.len())
    }
}

/// Compensation of target points (N, 3) (and tool axes (N, 3), optional): a `Compensation`.
#[pyfunction]
#[pyo3(signature = (nominal, calibrated, points, axes = None, home = None))]
pub(crate) fn compensate<'py>(
    py: Python<'py>,
    nominal: PyRef<'_, PyModel>,
    calibrated: PyRef<'_, PyModel>,
    points: Bound<'py, PyAny>,
    axes: Option<Bound<'py, PyAny>>,
    home: Option<Bound<'py, PyAny>>,
) -> PyResult<PyCompensation> {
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
    let result =
        run_core(py, || planecal_core::compensate::compensate(nm, cm, &targets, &home, &IkOptions::default()))?;
    let nan = f64::NAN;
    let joints: Vec<f64> = result.iter().flat_map(|c| c.joints.clone().unwrap_or(vec![nan; n])).collect();
    let nominal_joints: Vec<f64> =
        result.iter().flat_map(|c| c.nominal_joints.clone().unwrap_or(vec![nan; n])).collect();
    let cp: Vec<f64> = result.iter().flat_map(|c| c.corrected_point.map_or([nan; 3], |p| [p.x, p.y, p.z])).collect();
    let ca: Vec<f64> = result.iter().flat_map(|c| c.corrected_axis.map_or([nan; 3], |p| [p.x, p.y, p.z])).collect();
    let arr = |data: Vec<f64>, shape: &[usize]| -> PyResult<Py<PyArrayDyn<f64>>> { Ok(out(py, data, shape)?.unbind()) };
    Ok(PyCompensation {
        joints: arr(joints, &[count, n])?,
        nominal_joints: arr(nominal_joints, &[count, n])?,
        corrected_points: arr(cp, &[count, 3])?,
        corrected_axes: arr(ca, &[count, 3])?,
        residual: arr(result.iter().map(|c| c.residual).collect(), &[count])?,
        problems: result.iter().map(|c| c.problem.clone()).collect(),
    })
}
