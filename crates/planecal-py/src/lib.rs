//! Python bindings of planecal (module `planecal._planecal`, re-exported by the `planecal`
//! package). A thin layer: argument checking, numpy conversion, GIL release and error mapping;
//! every computation is planecal-core's.

mod analysis;
mod arrays;
mod bag;
mod conventions;
mod errors;
mod measure;
mod model;
mod plan;
mod report;
mod results;
mod select;
mod study;

use pyo3::prelude::*;

/// Robot kinematic calibration with planar constraints (native module).
#[pymodule]
fn _planecal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    arrays::load_numpy_api(m.py())?;
    errors::register(m)?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<measure::PyPlane>()?;
    m.add_class::<measure::PyDataSet>()?;
    m.add_class::<analysis::PyObservabilityReport>()?;
    m.add_class::<analysis::PyCalibration>()?;
    m.add_function(wrap_pyfunction!(analysis::observe_py, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(select::select_model, m)?)?;
    m.add_function(wrap_pyfunction!(select::compensate, m)?)?;
    m.add_class::<select::PySelection>()?;
    m.add_class::<select::PyCompensation>()?;
    m.add_class::<conventions::PyJointConventions>()?;
    m.add_function(wrap_pyfunction!(conventions::diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(conventions::sanity_checks, m)?)?;
    m.add_class::<conventions::PyDiagnosis>()?;
    m.add_class::<conventions::PySanityReport>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_function(wrap_pyfunction!(plan::plan_py, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_layouts, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_pool, m)?)?;
    m.add_function(wrap_pyfunction!(plan::predicted_accuracy, m)?)?;
    m.add_function(wrap_pyfunction!(bag::read_bag, m)?)?;
    study::register(m)?;
    Ok(())
}
