//! Simulation: the reference study and scenario files, and the two building blocks of
//! simulated data (a perturbed "actual" robot, touches placed on a plane by IK).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use planecal_core::named::Named;
use planecal_core::simulate::{self, Cell, PAPER_STUDY, PaperValues, Run, Sampling, Scenario, StudyReport};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{NdPair, out};
use crate::errors::{OrPy, data_err, run_core, run_core_interruptible};
use crate::measure::PyPlane;
use crate::model::{PyModel, patterns};
use crate::results::{attribute_item, attributes_dict};

fn cell<'py>(py: Python<'py>, c: &Cell) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("setup", &c.setup)?;
    d.set_item("noise", &c.noise)?;
    d.set_item("touches", c.touches)?;
    d.set_item("runs", c.runs)?;
    d.set_item("calibrated", c.calibrated)?;
    d.set_item("rank_deficient", c.rank_deficient)?;
    d.set_item("diverged", c.diverged)?;
    d.set_item("mean_error", c.mean_error)?;
    d.set_item("max_error", c.max_error)?;
    d.set_item("rejected_mean_error", c.rejected_mean_error)?;
    d.set_item("uncalibrated_mean", c.uncalibrated_mean)?;
    d.set_item("rank", c.rank)?;
    d.set_item("unknowns", c.unknowns)?;
    d.set_item("condition_number", c.condition_number)?;
    Ok(d)
}

fn run<'py>(py: Python<'py>, r: &Run) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("setup", &r.setup)?;
    d.set_item("noise", &r.noise)?;
    d.set_item("repetition", r.repetition)?;
    d.set_item("touches", r.touches)?;
    d.set_item("status", r.status.as_str())?;
    d.set_item("mean_error", r.mean_error)?;
    d.set_item("max_error", r.max_error)?;
    d.set_item("uncalibrated_mean", r.uncalibrated_mean)?;
    d.set_item("rank", r.rank)?;
    d.set_item("unknowns", r.unknowns)?;
    d.set_item("condition_number", r.condition_number)?;
    Ok(d)
}

fn cells<'py>(py: Python<'py>, cells: &[Cell]) -> PyResult<Bound<'py, PyList>> {
    let l = PyList::empty(py);
    for c in cells {
        l.append(cell(py, c)?)?;
    }
    Ok(l)
}

fn paper<'py>(py: Python<'py>, paper: Option<&PaperValues>) -> PyResult<Bound<'py, PyAny>> {
    let Some(p) = paper else { return Ok(py.None().into_bound(py)) };
    let pd = PyDict::new(py);
    let t = PyDict::new(py);
    for (k, v) in &p.table4_mm {
        t.set_item(k, v)?;
    }
    pd.set_item("table4_mm", t)?;
    pd.set_item("diverges", p.diverges.clone())?;
    let n = PyDict::new(py);
    for (k, v) in &p.noise_mm {
        n.set_item(k, v)?;
    }
    pd.set_item("noise_mm", n)?;
    pd.set_item("condition_number", p.condition_number.map(|c| c.to_vec()))?;
    Ok(pd.into_any())
}

/// The report of a study (planecal_core::simulate::StudyReport and the scenario's settings).
/// Cells and runs are dicts, built from the core values at each access (NaN kept as float nan,
/// where the CLI's JSON writes null).
#[pyclass(module = "planecal", name = "StudyReport", frozen)]
pub struct PyStudyReport {
    report: StudyReport,
    repetitions: usize,
    seed: u64,
    paper: Option<PaperValues>,
}

/// The attributes of `StudyReport`, in `to_dict()` order.
const STUDY_FIELDS: [&str; 7] = ["scenario", "repetitions", "seed", "table", "figure", "runs", "paper"];

#[pymethods]
impl PyStudyReport {
    /// The scenario's name.
    #[getter]
    fn scenario(&self) -> &str {
        &self.report.scenario
    }

    /// Repetitions per set-up.
    #[getter]
    fn repetitions(&self) -> usize {
        self.repetitions
    }

    /// Seed of the first repetition's random stream.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// One dict per (set-up, noise) cell of the table.
    #[getter]
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        cells(py, &self.report.table)
    }

    /// The figure's cells (dicts), when the scenario has a figure.
    #[getter]
    fn figure<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        cells(py, &self.report.figure)
    }

    /// One dict per repetition.
    #[getter]
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for x in &self.report.runs {
            l.append(run(py, x)?)?;
        }
        Ok(l)
    }

    /// The paper's published figures to compare with ({table4_mm, diverges, noise_mm,
    /// condition_number}), or None.
    #[getter]
    fn paper<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        paper(py, self.paper.as_ref())
    }

    /// The report as plain Python types (dicts, lists, numbers, str, None).
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        attributes_dict(slf.as_any(), &STUDY_FIELDS)
    }

    /// `report["table"]` as before this was a class: the attribute.
    fn __getitem__<'py>(slf: &Bound<'py, Self>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        attribute_item(slf.as_any(), key, &STUDY_FIELDS)
    }

    fn __repr__(&self) -> String {
        format!(
            "StudyReport(scenario={:?}, repetitions={}, seed={}, cells={}, runs={})",
            self.report.scenario,
            self.repetitions,
            self.seed,
            self.report.table.len(),
            self.report.runs.len()
        )
    }
}

fn execute<'py>(
    py: Python<'py>,
    mut scenario: Scenario,
    seeds: Option<usize>,
    seed: Option<u64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyStudyReport> {
    if let Some(n) = seeds {
        if n == 0 {
            return Err(data_err("seeds (repetitions per set-up) must be at least 1"));
        }
        scenario.repetitions = n;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    let total = scenario.setups.len() * scenario.repetitions;
    let done = AtomicUsize::new(0);
    let callback_error: Mutex<Option<PyErr>> = Mutex::new(None);
    let tick = || {
        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(cb) = &progress {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (k, total)) {
                    let mut slot = callback_error.lock().unwrap_or_else(|p| p.into_inner());
                    slot.get_or_insert(e);
                }
            });
        }
    };
    let sc = &scenario;
    let result = run_core_interruptible(py, |cancelled| simulate::run_study_cancellable(sc, &tick, cancelled))?;
    if let Some(e) = callback_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(PyStudyReport { report: result, repetitions: scenario.repetitions, seed: scenario.seed, paper: scenario.paper })
}

/// Runs a built-in study ("paper") and returns its `StudyReport`.
#[pyfunction]
#[pyo3(signature = (name = "paper", seeds = None, *, seed = None, progress = None))]
pub(crate) fn run_study<'py>(
    py: Python<'py>,
    name: &str,
    seeds: Option<usize>,
    seed: Option<u64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyStudyReport> {
    if name != "paper" {
        return Err(data_err(format!("unknown study `{name}` (known: paper)")));
    }
    let scenario = Scenario::from_toml(PAPER_STUDY, Path::new("<built-in paper study>")).or_py()?;
    execute(py, scenario, seeds, seed, progress)
}

/// Runs a scenario file (TOML) and returns its `StudyReport`.
#[pyfunction]
#[pyo3(signature = (path, seeds = None, *, seed = None, progress = None))]
pub(crate) fn run_scenario<'py>(
    py: Python<'py>,
    path: PathBuf,
    seeds: Option<usize>,
    seed: Option<u64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyStudyReport> {
    let scenario = Scenario::load(&path).or_py()?;
    execute(py, scenario, seeds, seed, progress)
}

/// A copy of `model` with parameters moved by uniform draws within ±length (m) / ±angle (rad).
#[pyfunction]
#[pyo3(signature = (model, length, angle, *, seed = 0, params = None))]
pub(crate) fn perturb(
    model: PyRef<'_, PyModel>,
    length: f64,
    angle: f64,
    seed: u64,
    params: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyModel> {
    if !(length.is_finite() && angle.is_finite() && length >= 0.0 && angle >= 0.0) {
        return Err(data_err("length and angle must be finite and ≥ 0"));
    }
    let m = &model.inner;
    let idx = match params {
        None => m.free_indices(),
        Some(p) => {
            let p = patterns(p)?;
            let p: Vec<&str> = p.iter().map(String::as_str).collect();
            m.select(&p).or_py()?
        }
    };
    let mut rng = simulate::stream_rng(seed, &[]);
    Ok(PyModel::new(simulate::perturb(m, &idx, length, angle, &mut rng).or_py()?))
}

/// Places n touches of `actual` on `plane` by IK; returns (joints (n, n_joints), points (n, 3)).
#[pyfunction]
#[pyo3(signature = (actual, plane, n, *, patch = None, max_tilt = None, roughness = None, constrain_axis = true, attempts_per_touch = None, seed = 0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn place_touches<'py>(
    py: Python<'py>,
    actual: PyRef<'py, PyModel>,
    plane: PyRef<'py, PyPlane>,
    n: usize,
    patch: Option<(f64, f64)>,
    max_tilt: Option<f64>,
    roughness: Option<f64>,
    constrain_axis: bool,
    attempts_per_touch: Option<usize>,
    seed: u64,
) -> PyResult<NdPair<'py>> {
    let mut s = Sampling::default();
    if let Some((a, b)) = patch {
        if !(a.is_finite() && b.is_finite() && a >= 0.0 && b >= 0.0) {
            return Err(data_err("patch sizes must be finite and ≥ 0"));
        }
        s.patch = [a, b];
    }
    if let Some(t) = max_tilt {
        if !(t.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&t)) {
            return Err(data_err("max_tilt must lie in [0, π/2) rad"));
        }
        s.max_tilt = t;
    }
    if let Some(r) = roughness {
        if !(r.is_finite() && r >= 0.0) {
            return Err(data_err("roughness must be finite and ≥ 0"));
        }
        s.roughness = r;
    }
    s.constrain_axis = constrain_axis;
    if let Some(a) = attempts_per_touch {
        s.attempts_per_touch = a;
    }
    let (m, p) = (&actual.inner, plane.inner);
    let nj = m.n_joints();
    let placed = run_core(py, || {
        let mut rng = simulate::stream_rng(seed, &[]);
        simulate::place_touches(m, &p, n, &s, &mut rng)
    })?;
    let q: Vec<f64> = placed.joints.iter().flatten().copied().collect();
    let x: Vec<f64> = placed.points.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
    Ok((out(py, q, &[n, nj])?, out(py, x, &[n, 3])?))
}

/// Registers the simulation functions and constants.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyStudyReport>()?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(perturb, m)?)?;
    m.add_function(wrap_pyfunction!(place_touches, m)?)?;
    m.add("PAPER_STUDY", PAPER_STUDY)?;
    Ok(())
}
