//! The HTML report of a result (`_repr_html_` in Jupyter, `to_html(path)`): the core's page
//! (planecal_core::report), the one the CLI's `--report-html` writes, rendered from what the
//! result object keeps of its inputs.

use std::path::Path;
use std::sync::Arc;

use planecal_core::Model;
use planecal_core::identify::Calibration;
use planecal_core::io::write_atomic;
use planecal_core::measure::DataSet;
use planecal_core::observe::ObservabilityReport;
use planecal_core::report::html::{CALIBRATION_SECTIONS, OBSERVATION_SECTIONS};
use planecal_core::report::{CalibrationReport, ObservationReport};
use planecal_core::select::Selection;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::errors::{OrPy, run_core};

/// The start model and the data a result was computed from. The core's report needs both
/// (nominal values, per-touch residuals, plane names) and the core's result structs do not
/// hold them, so a result object keeps them from its construction; shared, not copied, by the
/// objects of one call (a calibration and its observability analysis).
pub(crate) type Inputs = Arc<(Model, DataSet)>;

/// `model` and `data` as the inputs of a result.
pub(crate) fn inputs(model: &Model, data: &DataSet) -> Inputs {
    Arc::new((model.clone(), data.clone()))
}

/// `REPORT_SECTIONS` of `Calibration` and `Selection`: the ids of the page's sections, in
/// page order (the core's list, so a notebook or a test can look each one up).
pub(crate) fn calibration_sections(py: Python<'_>) -> PyResult<Py<PyTuple>> {
    Ok(PyTuple::new(py, CALIBRATION_SECTIONS)?.unbind())
}

/// `REPORT_SECTIONS` of `ObservabilityReport`.
pub(crate) fn observation_sections(py: Python<'_>) -> PyResult<Py<PyTuple>> {
    Ok(PyTuple::new(py, OBSERVATION_SECTIONS)?.unbind())
}

/// Writes a report page to `path` atomically (the core's writer: a reader never sees half a
/// file, a failed write leaves the old file in place).
pub(crate) fn write(path: &Path, html: &str) -> PyResult<()> {
    write_atomic(path, html).or_py()
}

/// The page of a calibration fitted to `inputs` (the verdict heading first: accepted, refused
/// or incomplete, with the reason). The GIL is released: the predicted-accuracy plot evaluates
/// the covariance at a few hundred configurations.
pub(crate) fn calibration_html(py: Python<'_>, inputs: &Inputs, cal: &Calibration) -> PyResult<String> {
    run_core(py, || Ok(CalibrationReport::of_fit(&inputs.0, &inputs.1, cal)?.to_html()))
}

/// The page of a model selection on `inputs`: its chosen fit, the scores and the guard.
pub(crate) fn selection_html(py: Python<'_>, inputs: &Inputs, selection: &Selection) -> PyResult<String> {
    run_core(py, || Ok(CalibrationReport::of_selection(&inputs.0, &inputs.1, selection)?.to_html()))
}

/// The page of an observability analysis of `inputs`.
pub(crate) fn observation_html(inputs: &Inputs, report: &ObservabilityReport) -> String {
    ObservationReport::of_analysis(&inputs.0, &inputs.1, report.clone()).to_html()
}
