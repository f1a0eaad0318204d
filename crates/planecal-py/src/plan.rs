//! `planecal.plan`, `planecal.plan_layouts`, `planecal.plan_pool` and
//! `planecal.predicted_accuracy`: thin wrappers over planecal_core::plan, and the `Plan` result
//! with its touch program (numpy arrays, `write_program`).

use std::path::PathBuf;

use planecal_core::Model;
use planecal_core::io::conventions::Conventions;
use planecal_core::io::logs::{AngleUnit, LengthUnit};
use planecal_core::io::{ProgramUnits, write_touch_program};
use planecal_core::measure::{DataSet, PlaneEntry};
use planecal_core::plan::{self, Candidate, Criterion, LayoutCandidate, PlanOptions, TaskRegion};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::analysis::PyObservabilityReport;
use crate::arrays::{NdArray, arr, out, shape_str};
use crate::conventions::PyJointConventions;
use crate::errors::{OrPy, data_err, guard, run_core};
use crate::measure::{PyDataSet, PyPlane};
use crate::model::PyModel;
use crate::report;
use crate::results::{serde_result, to_plain};

/// The keyword options of a plan (SI units), as every `plan*` function takes them: `None` keeps
/// the core's default, so the defaults live in one place (`PlanOptions::default`).
#[derive(Default)]
pub(crate) struct PlanArgs<'py> {
    pub budget: Option<usize>,
    pub pool: Option<usize>,
    pub criterion: Option<&'py str>,
    pub noise: Option<f64>,
    pub roughness: Option<f64>,
    pub patch: Option<(f64, f64)>,
    pub max_tilt: Option<f64>,
    pub constrain_axis: Option<bool>,
    pub min_singular_value: Option<f64>,
    pub task_samples: Option<usize>,
    pub task_joints: Option<Bound<'py, PyAny>>,
    pub task_points: Option<Bound<'py, PyAny>>,
    pub restarts: Option<usize>,
    pub seed: Option<u64>,
}

/// Rows of a task-region array: shape `(N, width)`, as a list of rows.
fn task_rows(obj: &Bound<'_, PyAny>, width: usize, what: &str) -> PyResult<Vec<Vec<f64>>> {
    let a = arr(obj, what)?;
    match a.shape.as_slice() {
        [_, w] if *w == width => Ok(a.data.chunks(width).map(<[f64]>::to_vec).collect()),
        _ => Err(data_err(format!("{what} must have shape (N, {width}), got {}", shape_str(&a.shape)))),
    }
}

impl PlanArgs<'_> {
    /// The core's options, checked by the core's `PlanOptions::validate` (the CLI's check too).
    pub(crate) fn options(self, model: &Model) -> PyResult<PlanOptions> {
        let mut o = PlanOptions::default();
        if let Some(v) = self.budget {
            o.budget = v;
        }
        if let Some(v) = self.pool {
            o.pool = v;
        }
        if let Some(v) = self.criterion {
            o.criterion = v.parse::<Criterion>().or_py()?;
        }
        for (slot, v) in [
            (&mut o.noise, self.noise),
            (&mut o.roughness, self.roughness),
            (&mut o.sampling.max_tilt, self.max_tilt),
            (&mut o.min_singular_value, self.min_singular_value),
        ] {
            if let Some(v) = v {
                *slot = v;
            }
        }
        if let Some((a, b)) = self.patch {
            o.sampling.patch = [a, b];
        }
        if let Some(v) = self.constrain_axis {
            o.sampling.constrain_axis = v;
        }
        if let Some(v) = self.restarts {
            o.restarts = v;
        }
        if let Some(v) = self.seed {
            o.seed = v;
        }
        o.task = match (self.task_samples, &self.task_joints, &self.task_points) {
            (None, None, None) => TaskRegion::default(),
            (Some(samples), None, None) => TaskRegion::Workspace { samples },
            (None, Some(q), None) => TaskRegion::Joints(task_rows(q, model.n_joints(), "task_joints")?),
            (None, None, Some(p)) => {
                TaskRegion::Points(task_rows(p, 3, "task_points")?.into_iter().map(|p| [p[0], p[1], p[2]]).collect())
            }
            _ => return Err(data_err("give at most one of task_samples, task_joints, task_points")),
        };
        o.validate().or_py()?;
        Ok(o)
    }
}

/// The planes of a plan: the `planes` with their names and estimated flags, as `DataSet` takes them.
fn plane_entries(
    model: &Model,
    planes: Vec<PyRef<'_, PyPlane>>,
    names: Option<Vec<String>>,
    estimated: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PlaneEntry>> {
    Ok(PyDataSet::py_new(model.n_joints(), planes, names, estimated)?.inner.planes().to_vec())
}

/// Joints `(N, n)`, plane indices and approaches `(N, 3)` of touches, as numpy arrays and a list.
fn program_arrays<'py>(
    py: Python<'py>,
    touches: &[Candidate],
    n: usize,
) -> PyResult<(NdArray<'py>, Vec<usize>, NdArray<'py>)> {
    let joints = out(py, touches.iter().flat_map(|t| t.joints.iter().copied()).collect(), &[touches.len(), n])?;
    let approach = out(py, touches.iter().flat_map(|t| t.approach.iter().copied()).collect(), &[touches.len(), 3])?;
    Ok((joints, touches.iter().map(|t| t.plane).collect(), approach))
}

/// `angle` and `length` of a program file: "deg"/"rad" and "mm"/"m".
fn program_units(angle: &str, length: &str) -> PyResult<ProgramUnits> {
    let angle = match angle {
        "deg" => AngleUnit::Deg,
        "rad" => AngleUnit::Rad,
        other => return Err(data_err(format!("angle unit {other:?}: \"deg\" or \"rad\""))),
    };
    let length = match length {
        "mm" => LengthUnit::Mm,
        "m" => LengthUnit::M,
        other => return Err(data_err(format!("length unit {other:?}: \"mm\" or \"m\""))),
    };
    Ok(ProgramUnits { angle, length })
}

serde_result! {
    /// A planned calibration (planecal_core::plan::Plan): the touches to make, in program order,
    /// and the accuracy they predict beside a random selection of the same budget.
    "Plan", PyPlan(plan::Plan, model: Model, planes: Vec<PlaneEntry>) {
        /// Names of the identifiable unknowns, which the selection keeps.
        identifiable,
        /// Numerical rank of the planned data.
        rank,
        /// Condition number of the planned data's identifiable set.
        condition,
        /// Predicted 1σ tool-point error over the task region (m): {"mean", "p95"}.
        predicted,
        /// The same for a random selection of the same budget from the same pool.
        random,
        /// Condition number of the random selection.
        random_condition,
        /// Reachable candidates in the pool.
        pool_size,
        /// Candidates rejected by the IK (unreachable, beyond a limit or near-singular).
        rejected,
        /// How the exchange went: {"greedy", "best", "starts"} (criterion values, lower is better).
        search,
    }
    methods {
        /// Joint targets of the touches, shape (N, n) (rad, m).
        #[getter]
        fn joints<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
            Ok(program_arrays(py, &self.inner.touches, self.model.n_joints())?.0)
        }

        /// Plane index of each touch (into `plane_names`).
        #[getter]
        fn touch_planes(&self) -> Vec<usize> {
            self.inner.touches.iter().map(|t| t.plane).collect()
        }

        /// Approach direction of each touch, shape (N, 3): unit, into the plane, base frame.
        #[getter]
        fn approach<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
            Ok(program_arrays(py, &self.inner.touches, self.model.n_joints())?.2)
        }

        /// Names of the planes, in the order the touches index them.
        #[getter]
        fn plane_names(&self) -> Vec<String> {
            self.planes.iter().map(|p| p.name.clone()).collect()
        }

        /// Observability of the planned data (says when the scale or a direction is lost).
        #[getter]
        fn observability(&self) -> PyResult<PyObservabilityReport> {
            let data = guard(|| self.inner.data_set(&self.planes, self.model.n_joints()))?;
            Ok(PyObservabilityReport { inner: self.inner.observability.clone(), inputs: report::inputs(&self.model, &data) })
        }

        /// The planned touches as a data set (joint targets as readings).
        fn data_set(&self) -> PyResult<PyDataSet> {
            Ok(PyDataSet { inner: guard(|| self.inner.data_set(&self.planes, self.model.n_joints()))? })
        }

        /// Writes the touch program (CSV in the touch-log format `calibrate` reads back, with
        /// `target` and `approach_x/y/z` columns) atomically; joints in the controller's
        /// `conventions` when given, in `angle` ("deg"/"rad") and `length` ("mm"/"m") units.
        #[pyo3(signature = (path, conventions = None, angle = "deg", length = "mm"))]
        fn write_program(
            &self,
            py: Python<'_>,
            path: PathBuf,
            conventions: Option<PyRef<'_, PyJointConventions>>,
            angle: &str,
            length: &str,
        ) -> PyResult<()> {
            let units = program_units(angle, length)?;
            let conventions: Option<Conventions> = conventions.map(|c| c.inner.clone());
            let comment = format!(
                "planecal touch program: {} targets; predicted mean error {:.1} µm (95 %: {:.1} µm)",
                self.inner.touches.len(),
                self.inner.predicted.mean * 1e6,
                self.inner.predicted.p95 * 1e6
            );
            run_core(py, || {
                write_touch_program(&path, &self.model, &self.planes, &self.inner.touches, units, conventions.as_ref(), &comment)
            })
        }
    }
}

/// Plans the calibration of the model's free parameters on `planes` (named `names`, estimated
/// per `estimated`, as `DataSet` takes them): draws a pool of `pool` reachable candidates per
/// plane, selects `budget` touches by an exchange algorithm on `criterion` ("i_optimal": the
/// mean predicted tool-point error over the task region; "d_optimal") and predicts their
/// accuracy beside a random selection. Keyword options left None keep the core's defaults
/// (planecal_core::plan::PlanOptions).
#[pyfunction(name = "plan")]
#[pyo3(signature = (
    model, planes, names = None, estimated = None, *, budget = None, pool = None, criterion = None,
    noise = None, roughness = None, patch = None, max_tilt = None, constrain_axis = None,
    min_singular_value = None, task_samples = None, task_joints = None, task_points = None,
    restarts = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_py<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    planes: Vec<PyRef<'_, PyPlane>>,
    names: Option<Vec<String>>,
    estimated: Option<&Bound<'py, PyAny>>,
    budget: Option<usize>,
    pool: Option<usize>,
    criterion: Option<&'py str>,
    noise: Option<f64>,
    roughness: Option<f64>,
    patch: Option<(f64, f64)>,
    max_tilt: Option<f64>,
    constrain_axis: Option<bool>,
    min_singular_value: Option<f64>,
    task_samples: Option<usize>,
    task_joints: Option<Bound<'py, PyAny>>,
    task_points: Option<Bound<'py, PyAny>>,
    restarts: Option<usize>,
    seed: Option<u64>,
) -> PyResult<PyPlan> {
    let m = model.inner.clone();
    let args = PlanArgs {
        budget,
        pool,
        criterion,
        noise,
        roughness,
        patch,
        max_tilt,
        constrain_axis,
        min_singular_value,
        task_samples,
        task_joints,
        task_points,
        restarts,
        seed,
    };
    let options = args.options(&m)?;
    let entries = plane_entries(&m, planes, names, estimated)?;
    let inner = run_core(py, || plan::plan(&m, &entries, &options, &|| ()))?;
    Ok(PyPlan { inner, model: m, planes: entries })
}

/// Plans every plate layout of `layouts` (a sequence of `(name, planes)`, the planes named
/// `names` and estimated per `estimated` in every layout) with the same options and ranks them:
/// a list of dicts {"name", "plan": Plan or None, "rejected": why, or None}, accepted layouts
/// by predicted mean error (best first), then the rejected ones.
#[pyfunction]
#[pyo3(signature = (
    model, layouts, names = None, estimated = None, *, budget = None, pool = None, criterion = None,
    noise = None, roughness = None, patch = None, max_tilt = None, constrain_axis = None,
    min_singular_value = None, task_samples = None, task_joints = None, task_points = None,
    restarts = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_layouts<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    layouts: Vec<(String, Vec<PyRef<'_, PyPlane>>)>,
    names: Option<Vec<String>>,
    estimated: Option<&Bound<'py, PyAny>>,
    budget: Option<usize>,
    pool: Option<usize>,
    criterion: Option<&'py str>,
    noise: Option<f64>,
    roughness: Option<f64>,
    patch: Option<(f64, f64)>,
    max_tilt: Option<f64>,
    constrain_axis: Option<bool>,
    min_singular_value: Option<f64>,
    task_samples: Option<usize>,
    task_joints: Option<Bound<'py, PyAny>>,
    task_points: Option<Bound<'py, PyAny>>,
    restarts: Option<usize>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyList>> {
    let m = model.inner.clone();
    let args = PlanArgs {
        budget,
        pool,
        criterion,
        noise,
        roughness,
        patch,
        max_tilt,
        constrain_axis,
        min_singular_value,
        task_samples,
        task_joints,
        task_points,
        restarts,
        seed,
    };
    let options = args.options(&m)?;
    let candidates = layouts
        .into_iter()
        .map(|(name, planes)| {
            Ok(LayoutCandidate { name, planes: plane_entries(&m, planes, names.clone(), estimated)? })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let ranks = run_core(py, || plan::rank_layouts(&m, &candidates, &options, &|| ()))?;
    let list = PyList::empty(py);
    for r in ranks {
        let d = PyDict::new(py);
        d.set_item("name", &r.name)?;
        let planes = candidates.iter().find(|c| c.name == r.name).map(|c| c.planes.clone()).unwrap_or_default();
        match r.plan {
            Some(p) => d.set_item("plan", PyPlan { inner: p, model: m.clone(), planes })?,
            None => d.set_item("plan", py.None())?,
        }
        d.set_item("rejected", r.rejected)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The candidate pool of a plan, for an outside optimiser: a dict {"joints" (N, n), "planes"
/// (plane index of each candidate), "approach" (N, 3), "rows" (N, k): each candidate's
/// information row on the pool's identifiable set (SI columns, divided by the touch's own
/// standard deviation, so the information of a selection S is Σ_{i∈S} rowsᵢᵀ rowsᵢ), and
/// "identifiable" (the k column names)}. The same pool as `plan` with the same options draws.
#[pyfunction]
#[pyo3(signature = (
    model, planes, names = None, estimated = None, *, pool = None, noise = None, roughness = None,
    patch = None, max_tilt = None, constrain_axis = None, min_singular_value = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_pool<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    planes: Vec<PyRef<'_, PyPlane>>,
    names: Option<Vec<String>>,
    estimated: Option<&Bound<'py, PyAny>>,
    pool: Option<usize>,
    noise: Option<f64>,
    roughness: Option<f64>,
    patch: Option<(f64, f64)>,
    max_tilt: Option<f64>,
    constrain_axis: Option<bool>,
    min_singular_value: Option<f64>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = model.inner.clone();
    let args = PlanArgs {
        pool,
        noise,
        roughness,
        patch,
        max_tilt,
        constrain_axis,
        min_singular_value,
        seed,
        ..Default::default()
    };
    let options = args.options(&m)?;
    let entries = plane_entries(&m, planes, names, estimated)?;
    let (touches, (rows, k, identifiable)) = run_core(py, || {
        let touches = plan::candidate_pool(&m, &entries, &options, &|| ())?;
        let mut data = DataSet::new(m.n_joints(), entries.clone());
        for t in &touches {
            data.add_touch(t.plane, &t.joints)?;
        }
        let info = plan::information_rows(&m, &data, &m.free_indices(), &options)?;
        // Row-major, as numpy reads it.
        let rows: Vec<f64> = info.rows.transpose().as_slice().to_vec();
        Ok((touches, (rows, info.identifiable.len(), info.identifiable)))
    })?;
    let n = touches.len();
    let (joints, plane_of, approach) = program_arrays(py, &touches, m.n_joints())?;
    let d = PyDict::new(py);
    d.set_item("joints", joints)?;
    d.set_item("planes", plane_of)?;
    d.set_item("approach", approach)?;
    d.set_item("rows", out(py, rows, &[n, k])?)?;
    d.set_item("identifiable", identifiable)?;
    Ok(d)
}

/// The a-priori accuracy of calibrating the model's free parameters from the touches of
/// `data`: the predicted 1σ tool-point error over the task region (m), {"mean", "p95"}
/// (planecal_core::plan::predicted_accuracy, the one prediction `plan` uses).
#[pyfunction]
#[pyo3(signature = (
    model, data, *, noise = None, roughness = None, task_samples = None, task_joints = None,
    task_points = None, seed = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn predicted_accuracy<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyModel>,
    data: PyRef<'_, PyDataSet>,
    noise: Option<f64>,
    roughness: Option<f64>,
    task_samples: Option<usize>,
    task_joints: Option<Bound<'py, PyAny>>,
    task_points: Option<Bound<'py, PyAny>>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let m = model.inner.clone();
    let args = PlanArgs { noise, roughness, task_samples, task_joints, task_points, seed, ..Default::default() };
    let options = args.options(&m)?;
    let d = data.inner.clone();
    let accuracy = run_core(py, || plan::predicted_accuracy(&m, &d, &m.free_indices(), &options))?;
    to_plain(py, &accuracy)
}
