//! `observe` and `calibrate`, and their result objects.

use std::path::PathBuf;

use numpy::PyArrayDyn;
use planecal_core::identify::{self, Calibration, FitOptions, LmOptions, Loss};
use planecal_core::measure::{Estimate, Layout, Problem};
use planecal_core::named::Named;
use planecal_core::observe::{self, ObservabilityReport, ObserveOptions, Scaling};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{out, row_major3, rows};
use crate::errors::{OrPy, data_err, run_core};
use crate::measure::{PyDataSet, PyPlane};
use crate::model::PyModel;
use crate::report::{self, Inputs};

// The signatures below spell the core's default rank tolerance out, so Python shows it.
const _: () = assert!(observe::DEFAULT_RANK_TOLERANCE == 1e-8);

fn observe_options(scaling: &str, rank_tolerance: f64, prefer: Option<Vec<String>>) -> PyResult<ObserveOptions> {
    Ok(ObserveOptions {
        scaling: scaling.parse::<Scaling>().or_py()?,
        rank_tolerance,
        prefer: prefer.unwrap_or_default(),
    })
}

/// What a data set can identify (planecal_core::observe::ObservabilityReport).
#[pyclass(module = "planecal", name = "ObservabilityReport", frozen)]
pub struct PyObservabilityReport {
    pub(crate) inner: ObservabilityReport,
    /// The model and data analysed, for the HTML report.
    pub(crate) inputs: Inputs,
}

#[pymethods]
impl PyObservabilityReport {
    /// Column scaling of every number: "si" or "unit_columns".
    #[getter]
    fn scaling(&self) -> &'static str {
        self.inner.scaling.as_str()
    }

    /// Names of the unknowns (columns): free parameters, then estimated planes' tilt_u, tilt_v, d.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.columns.clone()
    }

    /// Rows of the identification Jacobian.
    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows
    }

    /// Singular values of the scaled Jacobian, non-increasing.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = self.inner.singular_values.clone();
        let n = v.len();
        out(py, v, &[n])
    }

    /// Relative rank tolerance used.
    #[getter]
    fn rank_tolerance(&self) -> f64 {
        self.inner.rank_tolerance
    }

    /// Numerical rank.
    #[getter]
    fn rank(&self) -> usize {
        self.inner.rank
    }

    /// σ₁/σ_min of the identifiable unknowns.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }

    /// σ₁/σ_L of all unknowns (inf when rank-deficient).
    #[getter]
    fn condition_number_all(&self) -> f64 {
        self.inner.condition_number_all
    }

    /// Names of the identifiable unknowns, in selection order.
    #[getter]
    fn identifiable(&self) -> Vec<String> {
        self.inner.identifiable_names().iter().map(|s| s.to_string()).collect()
    }

    /// Column indices of the identifiable unknowns, in selection order.
    #[getter]
    fn identifiable_indices(&self) -> Vec<usize> {
        self.inner.identifiable.clone()
    }

    /// Unknowns left out: list of {parameter, kind, description, combination, tool_motion}.
    #[getter]
    fn lost<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for l in &self.inner.lost {
            let d = PyDict::new(py);
            d.set_item("parameter", &l.parameter)?;
            d.set_item("kind", l.kind.as_str())?;
            d.set_item("description", &l.description)?;
            let c = PyDict::new(py);
            for (name, v) in &l.combination {
                c.set_item(name, v)?;
            }
            d.set_item("combination", c)?;
            d.set_item("tool_motion", l.tool_motion)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The paper's conditions: list of {name, passed, message}.
    #[getter]
    fn checks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for c in &self.inner.checks {
            let d = PyDict::new(py);
            d.set_item("name", &c.name)?;
            d.set_item("passed", c.passed)?;
            d.set_item("message", &c.message)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Observability indices {o1, …, o5} of the identifiable set.
    #[getter]
    fn indices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = &self.inner.indices;
        let d = PyDict::new(py);
        for (k, v) in [("o1", i.o1), ("o2", i.o2), ("o3", i.o3), ("o4", i.o4), ("o5", i.o5)] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Whether every unknown is identifiable.
    #[getter]
    fn full_rank(&self) -> bool {
        self.inner.full_rank()
    }

    /// Whether some lost direction moves the tool (not a redundancy or a gauge).
    #[getter]
    fn has_unobservable(&self) -> bool {
        self.inner.has_unobservable()
    }

    /// What fixes the robot's size: {scale_lost, references, gauges, fixes}; when the scale is
    /// lost, each fix with its predicted tool-point accuracy (m).
    #[getter]
    fn length_reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::results::to_plain(py, &self.inner.length_reference)
    }

    /// A few lines for people.
    fn summary(&self) -> String {
        self.inner.summary()
    }

    /// The report as JSON text (non-finite numbers become null).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.inner).map_err(|e| data_err(e.to_string()))
    }

    /// The report as plain Python types, the shape of `to_json()` (non-finite numbers None).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::results::to_plain(py, &self.inner)
    }

    fn __str__(&self) -> String {
        self.inner.summary()
    }

    /// Ids of the report page's sections (`<section id=…>`, the verdict a `<header id=…>`), in page order.
    #[classattr]
    #[pyo3(name = "REPORT_SECTIONS")]
    fn report_sections(py: Python<'_>) -> PyResult<Py<pyo3::types::PyTuple>> {
        report::observation_sections(py)
    }

    /// The report page, as the CLI's `observe --report-html` writes it (Jupyter shows it).
    fn _repr_html_(&self) -> String {
        report::observation_html(&self.inputs, &self.inner)
    }

    /// Writes the report page to `path` (atomically: all of it or, on failure, the old file).
    fn to_html(&self, path: PathBuf) -> PyResult<()> {
        report::write(&path, &self._repr_html_())
    }

    fn __repr__(&self) -> String {
        format!(
            "ObservabilityReport(rank={}/{}, condition_number={:.1}, lost=[{}])",
            self.inner.rank,
            self.inner.columns.len(),
            self.inner.condition_number,
            self.inner.lost.iter().map(|l| l.parameter.as_str()).collect::<Vec<_>>().join(", ")
        )
    }
}

/// Observability analysis of `data` for `model`'s free parameters (and the estimated planes).
#[pyfunction(name = "observe")]
#[pyo3(signature = (model, data, scaling = "si", rank_tolerance = 1e-8, prefer = None))]
pub(crate) fn observe_py(
    py: Python<'_>,
    model: PyRef<'_, PyModel>,
    data: PyRef<'_, PyDataSet>,
    scaling: &str,
    rank_tolerance: f64,
    prefer: Option<Vec<String>>,
) -> PyResult<PyObservabilityReport> {
    let options = observe_options(scaling, rank_tolerance, prefer)?;
    let (m, d) = (&model.inner, &data.inner);
    let (inner, inputs) = run_core(py, || {
        let layout = Layout::new(d, m.free_indices());
        let problem = Problem::new(m, d, &layout)?;
        let mut report = observe::analyze(&problem, &Estimate::initial(m, d), &options)?;
        // Priced like the CLI's: the plan's default noise model and task region.
        if report.length_reference.scale_lost {
            let plan = planecal_core::plan::PlanOptions::default();
            planecal_core::plan::predict_fixes(m, d, &m.free_indices(), &mut report, &plan)?;
        }
        Ok((report, report::inputs(m, d)))
    })?;
    Ok(PyObservabilityReport { inner, inputs })
}

/// The result of a calibration (planecal_core::identify::Calibration).
#[pyclass(module = "planecal", name = "Calibration", frozen)]
pub struct PyCalibration {
    pub(crate) inner: Calibration,
    /// The start model and the data fitted, for the HTML report (nominal values, residuals).
    pub(crate) inputs: Inputs,
}

fn stats_list<'py>(py: Python<'py>, s: &[identify::ResidualStats]) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for r in s {
        let d = PyDict::new(py);
        d.set_item("name", &r.name)?;
        d.set_item("count", r.count)?;
        d.set_item("rms", r.rms)?;
        d.set_item("max", r.max)?;
        list.append(d)?;
    }
    Ok(list)
}

#[pymethods]
impl PyCalibration {
    /// "converged", "iteration_cap", "rank_deficient" or "diverged".
    #[getter]
    fn termination(&self) -> &'static str {
        self.inner.termination.status().as_str()
    }

    /// Why it ended, in words (None for the iteration cap).
    #[getter]
    fn reason(&self) -> Option<String> {
        self.inner.termination.reason().map(str::to_owned)
    }

    /// Whether this is a calibration to use (converged, full information).
    #[getter]
    fn is_calibration(&self) -> bool {
        self.inner.is_calibration()
    }

    /// LM iterations (summed over IRLS rounds).
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Cost ½Σwr² after each accepted step of the last LM run.
    #[getter]
    fn cost_history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = self.inner.cost_history.clone();
        let n = v.len();
        out(py, v, &[n])
    }

    /// The calibrated model (a new copy at each access).
    #[getter]
    fn model(&self) -> PyModel {
        PyModel::new(self.inner.calibrated_model().clone())
    }

    /// Parameter values after the fit, by name (SI), every parameter.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.inner.values {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Planes after the fit.
    #[getter]
    fn planes(&self) -> Vec<PyPlane> {
        self.inner.planes.iter().map(|p| PyPlane { inner: p.plane }).collect()
    }

    /// Names of the planes.
    #[getter]
    fn plane_names(&self) -> Vec<String> {
        self.inner.planes.iter().map(|p| p.name.clone()).collect()
    }

    /// Unknowns that were estimated.
    #[getter]
    fn estimated(&self) -> Vec<String> {
        self.inner.estimated.clone()
    }

    /// Unknowns held fixed: {name: reason}.
    #[getter]
    fn fixed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.inner.fixed {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The observability analysis that chose the estimated set.
    #[getter]
    fn observability(&self) -> PyObservabilityReport {
        PyObservabilityReport { inner: self.inner.observability.clone(), inputs: self.inputs.clone() }
    }

    /// Residual statistics per plane (and "points") before the fit: list of {name, count, rms, max}.
    #[getter]
    fn residuals_before<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        stats_list(py, &self.inner.residuals_before)
    }

    /// Residual statistics per plane (and "points") after the fit.
    #[getter]
    fn residuals_after<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        stats_list(py, &self.inner.residuals_after)
    }

    /// Estimated measurement noise σ̂ (m), None without residual degrees of freedom.
    #[getter]
    fn sigma(&self) -> Option<f64> {
        self.inner.uncertainty.as_ref().map(|u| u.sigma)
    }

    /// Names of the rows/columns of `covariance`.
    #[getter]
    fn covariance_names(&self) -> Vec<String> {
        self.inner.uncertainty.as_ref().map(|u| u.names.clone()).unwrap_or_default()
    }

    /// Covariance σ̂²(JᵀJ)⁻¹ of the estimated unknowns (k, k), or None.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        self.inner
            .uncertainty
            .as_ref()
            .map(|u| {
                let k = u.names.len();
                out(py, u.covariance.clone(), &[k, k])
            })
            .transpose()
    }

    /// Standard deviations by name (SI); empty without uncertainty.
    #[getter]
    fn std_dev<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(u) = &self.inner.uncertainty {
            for (k, v) in u.names.iter().zip(&u.std_dev) {
                d.set_item(k, v)?;
            }
        }
        Ok(d)
    }

    /// Pairs with |correlation| ≥ 0.9, strongest first: list of (a, b, rho).
    #[getter]
    fn correlated(&self) -> Vec<(String, String, f64)> {
        self.inner.uncertainty.as_ref().map(|u| u.correlated.clone()).unwrap_or_default()
    }

    /// Touches the robust loss down-weighted or dropped: list of {touch, residual, weight, dropped}.
    #[getter]
    fn outliers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for o in &self.inner.outliers {
            let d = PyDict::new(py);
            d.set_item("touch", o.touch)?;
            d.set_item("residual", o.residual)?;
            d.set_item("weight", o.weight)?;
            d.set_item("dropped", o.dropped)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Predicted 3 × 3 covariance of the tool point: q (n,) → (3, 3), q (N, n) → (N, 3, 3).
    fn predicted_point_covariance<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.inner.calibrated_model().n_joints();
        let (data, batch) = rows(q, n, "q")?;
        let cal = &self.inner;
        let nr = batch.unwrap_or(1);
        let v = run_core(py, || {
            let mut o = Vec::with_capacity(9 * nr);
            for i in 0..nr {
                o.extend(row_major3(&cal.predicted_point_covariance(&data[i * n..(i + 1) * n])?));
            }
            Ok(o)
        })?;
        match batch {
            None => out(py, v, &[3, 3]),
            Some(k) => out(py, v, &[k, 3, 3]),
        }
    }

    /// The calibration as JSON text (without the model; non-finite numbers become null).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.inner).map_err(|e| data_err(e.to_string()))
    }

    /// The calibration as plain Python types, the shape of `to_json()` (non-finite numbers None).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::results::to_plain(py, &self.inner)
    }

    /// Ids of the report page's sections (`<section id=…>`, the verdict a `<header id=…>`), in page order.
    #[classattr]
    #[pyo3(name = "REPORT_SECTIONS")]
    fn report_sections(py: Python<'_>) -> PyResult<Py<pyo3::types::PyTuple>> {
        report::calibration_sections(py)
    }

    /// The report page, as the CLI's `calibrate --report-html` writes it (Jupyter shows it);
    /// a refused or incomplete fit says so in its first heading.
    fn _repr_html_(&self, py: Python<'_>) -> PyResult<String> {
        report::calibration_html(py, &self.inputs, &self.inner)
    }

    /// Writes the report page to `path` (atomically: all of it or, on failure, the old file).
    fn to_html(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        report::write(&path, &self._repr_html_(py)?)
    }

    fn __repr__(&self) -> String {
        let rms = |s: &[identify::ResidualStats]| {
            s.iter().map(|r| format!("{}: {:.3e}", r.name, r.rms)).collect::<Vec<_>>().join(", ")
        };
        format!(
            "Calibration(termination={:?}, estimated={}, fixed={}, rms_before=[{}], rms_after=[{}])",
            self.termination(),
            self.inner.estimated.len(),
            self.inner.fixed.len(),
            rms(&self.inner.residuals_before),
            rms(&self.inner.residuals_after)
        )
    }
}

/// The keyword options of a fit, as `calibrate` and `select_model` take them (SI units).
pub(crate) struct FitArgs<'a> {
    pub loss: &'a str,
    pub k: Option<f64>,
    pub drop_beyond: Option<f64>,
    pub outlier_threshold: f64,
    pub scaling: &'a str,
    pub rank_tolerance: f64,
    pub prefer: Option<Vec<String>>,
    pub max_iterations: Option<usize>,
    pub cost_tolerance: Option<f64>,
    pub step_tolerance: Option<f64>,
    pub gradient_tolerance: Option<f64>,
    pub max_length_change: Option<f64>,
    pub max_angle_change: Option<f64>,
}

impl FitArgs<'_> {
    /// The core's options, checked by the core's `FitOptions::validate` (the CLI's check too).
    pub(crate) fn options(self) -> PyResult<FitOptions> {
        let mut lm = LmOptions::default();
        if let Some(v) = self.max_iterations {
            lm.max_iterations = v;
        }
        for (slot, v) in [
            (&mut lm.cost_tolerance, self.cost_tolerance),
            (&mut lm.step_tolerance, self.step_tolerance),
            (&mut lm.gradient_tolerance, self.gradient_tolerance),
            (&mut lm.max_length_change, self.max_length_change),
            (&mut lm.max_angle_change, self.max_angle_change),
        ] {
            if let Some(v) = v {
                *slot = v;
            }
        }
        let options = FitOptions {
            observe: observe_options(self.scaling, self.rank_tolerance, self.prefer)?,
            lm,
            loss: Loss::from_name(self.loss, self.k).or_py()?,
            drop_beyond: self.drop_beyond,
            outlier_threshold: self.outlier_threshold,
        };
        options.validate().or_py()?;
        Ok(options)
    }
}

/// Calibrates the model's free parameters (and the data's estimated planes).
#[pyfunction]
#[pyo3(signature = (
    model, data, loss = "squared", k = None, drop_beyond = None, *, outlier_threshold = 3.0,
    scaling = "si", rank_tolerance = 1e-8, prefer = None,
    max_iterations = None, cost_tolerance = None, step_tolerance = None, gradient_tolerance = None,
    max_length_change = None, max_angle_change = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn calibrate(
    py: Python<'_>,
    model: PyRef<'_, PyModel>,
    data: PyRef<'_, PyDataSet>,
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
) -> PyResult<PyCalibration> {
    let options = FitArgs {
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
    let (m, d) = (&model.inner, &data.inner);
    // The copies of the inputs the result keeps are made without the GIL too.
    let (inner, inputs) = run_core(py, || Ok((identify::calibrate(m, d, &options)?, report::inputs(m, d))))?;
    // `calibrate` always sets the model; make the invariant explicit instead of panicking later.
    if inner.model.is_none() {
        return Err(planecal_core::Error::Numerical("the calibration returned no model".into())).or_py();
    }
    Ok(PyCalibration { inner, inputs })
}
