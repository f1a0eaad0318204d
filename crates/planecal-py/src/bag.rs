//! `planecal.read_bag`: the touches of a ROS 2 recording as a data set, and the extraction
//! report. Thin: the reading is `planecal_core::io::rosbag`.

use std::path::PathBuf;

use planecal_core::io::rosbag::{self, BagOptions, Method, PlaneSource, TouchSource};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::conventions::PyJointConventions;
use crate::errors::{data_err, run_core};
use crate::measure::PyDataSet;
use crate::model::PyModel;

/// Reads the touches of a bag (rosbag2 folder, `.mcap` or `.db3`) against `model` and the
/// planes file; returns `(DataSet, report)`. SI units; times in s since the epoch.
#[pyfunction]
#[pyo3(signature = (model, planes, bag, *, touch, joint_states = "/joint_states", plane = None, conventions = None, max_timing_error = None, max_gap = None, max_skew = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn read_bag<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    planes: PathBuf,
    bag: PathBuf,
    touch: &str,
    joint_states: &str,
    plane: Option<&str>,
    conventions: Option<PyRef<'_, PyJointConventions>>,
    max_timing_error: Option<f64>,
    max_gap: Option<f64>,
    max_skew: Option<f64>,
) -> PyResult<(PyDataSet, Bound<'py, PyDict>)> {
    let mut o = BagOptions::new(joint_states, TouchSource::parse(touch).map_err(data_err)?);
    if let Some(p) = plane {
        o.plane = PlaneSource::parse(p).map_err(data_err)?;
    }
    for (name, value, slot) in [
        ("max_timing_error", max_timing_error, &mut o.max_bound_angle),
        ("max_gap", max_gap, &mut o.max_gap),
        ("max_skew", max_skew, &mut o.max_skew),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > 0.0) {
                return Err(data_err(format!("{name} must be a finite positive number, not {v}")));
            }
            *slot = v;
        }
    }
    let m = model.inner.clone();
    let c = conventions.map(|c| c.inner.clone());
    let (loaded, x) = run_core(py, move || rosbag::read_bag(&bag, &m, &planes, &o, c.as_ref()))?;
    let report = PyDict::new(py);
    report.set_item("bag", x.bag.display().to_string())?;
    report.set_item("storage", x.storage.name())?;
    report.set_item("joint_states", &x.joint_states)?;
    report.set_item("touch_source", &x.touch_source)?;
    report.set_item("plane_source", &x.plane_source)?;
    report.set_item("joint_messages", x.joint_messages)?;
    report.set_item("events", x.events)?;
    let touches = PyList::empty(py);
    for t in &x.touches {
        let d = PyDict::new(py);
        d.set_item("event", t.event)?;
        d.set_item("time", t.time as f64 * 1e-9)?;
        d.set_item("plane", t.plane)?;
        d.set_item("q", t.reading.q.clone())?;
        d.set_item("bound", t.reading.bound.clone())?;
        d.set_item(
            "method",
            match t.reading.method {
                Method::Settled { .. } => "settled",
                Method::Interpolated { .. } => "interpolated",
            },
        )?;
        touches.append(d)?;
    }
    report.set_item("touches", touches)?;
    let refused = PyList::empty(py);
    for r in &x.refused {
        let d = PyDict::new(py);
        d.set_item("event", r.event)?;
        d.set_item("time", r.time as f64 * 1e-9)?;
        d.set_item("reason", &r.reason)?;
        refused.append(d)?;
    }
    report.set_item("refused", refused)?;
    report.set_item("notes", x.notes.clone())?;
    report.set_item("summary", x.summary())?;
    Ok((PyDataSet { inner: loaded.data }, report))
}
