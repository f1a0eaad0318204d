//! `planecal.JointConventions`, `planecal.diagnose` and `planecal.sanity_checks`: the log's
//! joint conventions, the diagnosis of convention errors before the fit, and the sanity checks
//! (all computed by planecal-core; results as `Diagnosis` / `SanityReport`, whose `to_dict()` is the
//! CLI's `--json` shape).

use std::collections::HashMap;
use std::path::PathBuf;

use planecal_core::identify::{FitOptions, Loss};
use planecal_core::io::conventions::{ColumnUnit, Conventions, JointConvention};
use planecal_core::sanity::{DataChecks, FitChecks};
use planecal_core::{JointType, Model};
use pyo3::prelude::*;

use crate::analysis::PyCalibration;
use crate::arrays::{out, rows};
use crate::errors::{OrPy, data_err, guard, run_core};
use crate::measure::PyDataSet;
use crate::model::PyModel;
use crate::results::serde_result;

/// The log's joint conventions for one model: q_model = sign·scale·q_log + offset (q_log in SI
/// unless `unit` says otherwise; offset in deg for revolute, mm for prismatic joints).
#[pyclass(module = "planecal", name = "JointConventions")]
#[derive(Clone)]
pub struct PyJointConventions {
    pub(crate) inner: Conventions,
    pub(crate) model: Model,
}

/// One joint's dict (`sign`, `scale`, `offset`, `unit`) → its convention, or an error naming the key.
fn convention(model: &Model, joint: &str, keys: &HashMap<String, Bound<'_, PyAny>>) -> PyResult<JointConvention> {
    let prismatic = model.joints().iter().any(|j| j.name == joint && j.kind == JointType::Prismatic);
    let mut c = JointConvention::identity(joint, prismatic);
    let number = |key: &str, v: &Bound<'_, PyAny>| -> PyResult<f64> {
        v.extract().map_err(|_| data_err(format!("joints[{joint:?}][{key:?}] must be a number")))
    };
    for (key, v) in keys {
        match key.as_str() {
            "sign" => c.sign = number(key, v)?,
            "scale" => c.scale = number(key, v)?,
            "offset" => c.offset = number(key, v)? * if prismatic { 1e-3 } else { 1f64.to_radians() },
            "unit" => {
                let s: String =
                    v.extract().map_err(|_| data_err(format!("joints[{joint:?}][\"unit\"] must be a string")))?;
                c.unit = Some(ColumnUnit::parse(&s).ok_or_else(|| {
                    data_err(format!("joints[{joint:?}][\"unit\"]: unknown unit {s:?} (rad, deg, m or mm)"))
                })?);
            }
            other => {
                return Err(data_err(format!("joints[{joint:?}]: unknown key {other:?} (sign, scale, offset, unit)")));
            }
        }
    }
    Ok(c)
}

#[pymethods]
impl PyJointConventions {
    /// Conventions from a dict ``{joint: {"sign": -1, "scale": 1.0, "offset": 90.0, "unit": "deg"}}``
    /// (every key optional; the values are checked like a conventions file's).
    #[new]
    fn py_new(model: PyRef<'_, PyModel>, joints: HashMap<String, HashMap<String, Bound<'_, PyAny>>>) -> PyResult<Self> {
        let m = model.inner.clone();
        let list = joints.iter().map(|(j, keys)| convention(&m, j, keys)).collect::<PyResult<Vec<_>>>()?;
        let inner = guard(|| Conventions::new(&m, list))?;
        Ok(PyJointConventions { inner, model: m })
    }

    /// Loads a conventions file (TOML, the format of ``planecal calibrate --joints``).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf, model: PyRef<'_, PyModel>) -> PyResult<Self> {
        let m = model.inner.clone();
        let inner = run_core(py, || Conventions::load(&path, &m))?;
        Ok(PyJointConventions { inner, model: m })
    }

    /// Model joint values from logged ones (SI unless a joint's ``unit`` says otherwise):
    /// ``q (n,)`` or ``(N, n)`` → the same shape.
    fn apply<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
        let n = self.model.n_joints();
        let (mut data, batch) = rows(q, n, "q")?;
        self.apply_rows(&mut data, n)?;
        match batch {
            Some(b) => out(py, data, &[b, n]),
            None => out(py, data, &[n]),
        }
    }

    /// The conventions-file lines of the entries that are not the identity.
    fn declarations(&self) -> Vec<String> {
        self.inner.declared().map(ToString::to_string).collect()
    }

    fn __repr__(&self) -> String {
        format!("JointConventions({})", self.declarations().join("; "))
    }
}

impl PyJointConventions {
    /// Applies the conventions to flat rows of `n` joints (the `joints=` argument of
    /// `DataSet.add_touches` / `add_points`).
    pub(crate) fn apply_rows(&self, data: &mut [f64], n: usize) -> PyResult<()> {
        if self.model.n_joints() != n {
            return Err(data_err(format!(
                "the joint conventions are for a model with {} joints, the data set has {n}",
                self.model.n_joints()
            )));
        }
        let si = vec![1.0; n];
        for row in data.chunks_exact_mut(n) {
            self.inner.apply(&self.model, row, &si);
        }
        Ok(())
    }
}

serde_result! {
    /// The diagnosis of a log's conventions (planecal_core::diagnose::Diagnosis).
    "Diagnosis", PyDiagnosis(planecal_core::diagnose::Diagnosis) {
        /// The rule, in words.
        rule,
        /// Readings (touches and points) the hypotheses were scored on.
        readings,
        /// Residual RMS of the log as declared, after the base registration (m).
        declared_rms,
        /// Per plane (and points), the log as declared: dicts {name, count, rms, max}.
        declared_residuals,
        /// Every hypothesis tested, in test order: dicts {hypothesis, description, rms,
        /// residuals, verdict, reason, declaration}.
        trials,
        /// Index into `trials` of the finding, or None.
        finding,
        /// Unit hypotheses not tested (the declared values are plausible in the declared unit).
        not_tested,
    }
}

/// Tests the cheap convention hypotheses (joint reversed, ±90°/180° zero, degrees declared rad,
/// mm declared m) on the data; nothing is applied. Returns a `Diagnosis`.
#[pyfunction]
pub(crate) fn diagnose(py: Python<'_>, model: PyRef<'_, PyModel>, data: PyRef<'_, PyDataSet>) -> PyResult<PyDiagnosis> {
    let (m, d) = (model.inner.clone(), data.inner.clone());
    let diagnosis = run_core(py, || planecal_core::diagnose::diagnose(&m, &d))?;
    Ok(PyDiagnosis { inner: diagnosis })
}

/// The sanity checks of a data set and, optionally, of a fit on it.
#[derive(serde::Serialize)]
pub(crate) struct SanityChecks {
    data: DataChecks,
    fit: Option<FitChecks>,
}

serde_result! {
    /// The sanity checks (planecal_core::sanity), the CLI's `--json` shape.
    "SanityReport", PySanityReport(SanityChecks) {
        /// Readings outside the joint limits and duplicated rows: {outside_limits, duplicates}.
        data,
        /// With a calibration: {k, large_residuals, degenerate}; else None.
        fit,
    }
}

/// Sanity checks: readings outside the joint limits and duplicated rows; with a calibration,
/// touches beyond k·σ̂ (squared loss only: pass the loss the fit used) and near-degenerate
/// estimated directions. Returns a `SanityReport` (``data``, ``fit``: None without a calibration).
#[pyfunction]
#[pyo3(signature = (model, data, calibration = None, *, loss = "squared", k = 3.0))]
pub(crate) fn sanity_checks(
    model: PyRef<'_, PyModel>,
    data: PyRef<'_, PyDataSet>,
    calibration: Option<PyRef<'_, PyCalibration>>,
    loss: &str,
    k: f64,
) -> PyResult<PySanityReport> {
    let loss: Loss = loss.parse().or_py()?;
    if !(k.is_finite() && k > 0.0) {
        return Err(data_err(format!("k must be a finite positive number, not {k}")));
    }
    let options = FitOptions { loss, outlier_threshold: k, ..FitOptions::default() };
    let data_checks = planecal_core::sanity::check_data(&model.inner, &data.inner);
    let fit = match calibration {
        Some(c) => Some(guard(|| planecal_core::sanity::check_fit(&model.inner, &data.inner, &c.inner, &options))?),
        None => None,
    };
    Ok(PySanityReport { inner: SanityChecks { data: data_checks, fit } })
}
