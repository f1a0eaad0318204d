//! `planecal.Model`: a kinematic model (planecal_core::Model) with batched FK and Jacobians.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayDyn};
use planecal_core::ik::{self, IkOptions, IkTarget};
use planecal_core::io;
use planecal_core::kinematics::{batch, joint_axes, joint_jacobian, tool_pose};
use planecal_core::model::{self, PumaOptions, PumaRow0};
use planecal_core::simulate::stream_rng;
use planecal_core::{JointType, Link, LinkGeometry, Model, ParamKind};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use crate::arrays::{NdPair, arr, out, row_major, rows, shape_str, vec3, vector};
use crate::errors::{ModelError, OrPy, data_err, guard, run_core, run_core_interruptible};

/// A serial-arm kinematic model: base frame, links, tool frame, and named parameters.
#[pyclass(module = "planecal", name = "Model")]
#[derive(Clone)]
pub struct PyModel {
    /// The core model is immutable: the Python setters replace it with a derived one.
    pub(crate) inner: Model,
}

impl PyModel {
    pub(crate) fn new(inner: Model) -> Self {
        PyModel { inner }
    }
}

/// `str` or a sequence of `str` → patterns.
pub(crate) fn patterns(obj: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if obj.is_instance_of::<PyString>() {
        return Ok(vec![obj.extract::<String>()?]);
    }
    obj.extract::<Vec<String>>().map_err(|_| data_err("patterns must be a string or a sequence of strings"))
}

fn joint_type(s: &str) -> PyResult<JointType> {
    match s.to_ascii_lowercase().as_str() {
        "revolute" | "r" => Ok(JointType::Revolute),
        "prismatic" | "p" => Ok(JointType::Prismatic),
        "fixed" | "f" => Ok(JointType::Fixed),
        _ => Err(ModelError::new_err(format!("unknown joint type `{s}` (revolute, prismatic or fixed)"))),
    }
}

fn joint_type_name(j: JointType) -> &'static str {
    match j {
        JointType::Revolute => "revolute",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
    }
}

fn frame6(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<[f64; 6]> {
    match obj {
        None => Ok([0.0; 6]),
        Some(o) => {
            let v = vector(o, 6, what)?;
            Ok([v[0], v[1], v[2], v[3], v[4], v[5]])
        }
    }
}

fn limits_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Option<(f64, f64)>> {
    if obj.is_none() {
        return Ok(None);
    }
    let v = vector(obj, 2, what)?;
    Ok(Some((v[0], v[1])))
}

/// One link from a dict row of `Model.from_dh`.
fn link_from_dict(i: usize, d: &Bound<'_, PyDict>) -> PyResult<Link> {
    const KEYS: [&str; 9] = ["name", "joint", "convention", "theta", "d", "a", "alpha", "beta", "limits"];
    for k in d.keys() {
        let k: String = k.extract().map_err(|_| data_err(format!("row {i}: keys must be strings")))?;
        if !KEYS.contains(&k.as_str()) {
            return Err(ModelError::new_err(format!("row {i}: unknown key `{k}` (known: {})", KEYS.join(", "))));
        }
    }
    let get_f = |key: &str, required: bool| -> PyResult<Option<f64>> {
        match d.get_item(key)? {
            Some(v) if !v.is_none() => {
                Ok(Some(v.extract::<f64>().map_err(|_| data_err(format!("row {i}: `{key}` must be a number")))?))
            }
            _ if required => Err(ModelError::new_err(format!("row {i}: `{key}` is required"))),
            _ => Ok(None),
        }
    };
    let get_s = |key: &str| -> PyResult<Option<String>> {
        match d.get_item(key)? {
            Some(v) if !v.is_none() => {
                Ok(Some(v.extract::<String>().map_err(|_| data_err(format!("row {i}: `{key}` must be a string")))?))
            }
            _ => Ok(None),
        }
    };
    let name = get_s("name")?.unwrap_or_else(|| format!("link{}", i + 1));
    let joint = joint_type(&get_s("joint")?.unwrap_or_else(|| "revolute".into()))?;
    let convention = get_s("convention")?.unwrap_or_else(|| "dh".into()).to_ascii_lowercase();
    let theta = get_f("theta", false)?.unwrap_or(0.0);
    let a = get_f("a", true)?.unwrap_or(0.0);
    let alpha = get_f("alpha", true)?.unwrap_or(0.0);
    let geometry = match convention.as_str() {
        "dh" => {
            if d.contains("beta")? {
                return Err(ModelError::new_err(format!("row {i}: `beta` belongs to the hayati convention")));
            }
            LinkGeometry::Dh { theta, d: get_f("d", true)?.unwrap_or(0.0), a, alpha }
        }
        "hayati" => {
            if d.contains("d")? {
                return Err(ModelError::new_err(format!("row {i}: a hayati link has no `d` (use beta)")));
            }
            LinkGeometry::Hayati { theta, a, alpha, beta: get_f("beta", true)?.unwrap_or(0.0) }
        }
        other => return Err(ModelError::new_err(format!("row {i}: unknown convention `{other}` (dh or hayati)"))),
    };
    let limits = match d.get_item("limits")? {
        Some(v) => limits_of(&v, &format!("row {i}: limits"))?,
        None => None,
    };
    Ok(Link { name, joint, geometry, limits })
}

impl PyModel {
    fn n(&self) -> usize {
        self.inner.n_joints()
    }

    /// Joint rows checked against the model (length and finiteness); `None` = a single vector.
    fn joint_rows(&self, q: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Option<usize>)> {
        let n = self.n();
        let (data, batch) = rows(q, n, "q")?;
        if batch.is_some() && n == 0 {
            return Err(data_err("the model has no joints: pass q with shape (0,)"));
        }
        Ok((data, batch))
    }

    /// Parameter indices of the Jacobian columns: all, or the free ones.
    fn jacobian_columns(&self, free_only: bool) -> Vec<usize> {
        if free_only { self.inner.free_indices() } else { (0..self.inner.n_params()).collect() }
    }
}

#[pymethods]
impl PyModel {
    /// The PUMA 560 of the reference study (24 parameters free).
    #[staticmethod]
    #[pyo3(signature = (row0 = "d740", tool_d = 0.1, tool_a = 0.05))]
    fn puma560(row0: &str, tool_d: f64, tool_a: f64) -> PyResult<Self> {
        let row0 = match row0.to_ascii_lowercase().as_str() {
            "d740" => PumaRow0::D740,
            "a740" => PumaRow0::A740,
            other => return Err(ModelError::new_err(format!("row0 must be \"d740\" or \"a740\", not {other:?}"))),
        };
        Ok(Self::new(model::puma560(PumaOptions { row0, tool_d, tool_a }).or_py()?))
    }

    /// A 3-DOF SCARA (RRP); link1.theta, link2.theta and link3.d are free.
    #[staticmethod]
    fn scara_rrp() -> PyResult<Self> {
        Ok(Self::new(model::scara_rrp().or_py()?))
    }

    /// The chain base_link → tip_link of a URDF file; only the joint offsets are free.
    #[staticmethod]
    #[pyo3(signature = (path, base_link, tip_link, tool_point = None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        base_link: &str,
        tip_link: &str,
        tool_point: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let tp = match tool_point {
            Some(t) => vec3(t, "tool_point")?,
            None => nalgebra::Vector3::zeros(),
        };
        let m = run_core(py, || io::load_urdf(&path, base_link, tip_link, [tp.x, tp.y, tp.z]))?;
        Ok(Self::new(m))
    }

    /// A planecal model file (.toml or .json).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Ok(Self::new(run_core(py, || io::load_model_file(&path))?))
    }

    /// A model from the text of a TOML model file.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(text: &str, source: &str) -> PyResult<Self> {
        Ok(Self::new(guard(|| io::model_from_toml_str(text, source))?))
    }

    /// A model from the text of a JSON model file.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_json(text: &str, source: &str) -> PyResult<Self> {
        Ok(Self::new(guard(|| io::model_from_json_str(text, source))?))
    }

    /// A model from a DH table (see the stub for the accepted forms).
    #[staticmethod]
    #[pyo3(signature = (rows, joint_types = None, *, name = "dh", base = None, tool = None, free = None, limits = None, names = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_dh(
        rows: &Bound<'_, PyAny>,
        joint_types: Option<Vec<String>>,
        name: &str,
        base: Option<&Bound<'_, PyAny>>,
        tool: Option<&Bound<'_, PyAny>>,
        free: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
        names: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let dict_rows: Option<Vec<Bound<'_, PyDict>>> = if rows.is_instance_of::<PyString>() {
            None
        } else {
            match rows.try_iter() {
                Ok(it) => {
                    let items: Vec<Bound<'_, PyAny>> = it.collect::<PyResult<_>>()?;
                    if !items.is_empty() && items.iter().all(|x| x.is_instance_of::<PyDict>()) {
                        Some(
                            items
                                .into_iter()
                                .map(|x| x.cast_into::<PyDict>().map_err(PyErr::from))
                                .collect::<PyResult<_>>()?,
                        )
                    } else {
                        None
                    }
                }
                Err(_) => None,
            }
        };
        let links: Vec<Link> = if let Some(ds) = dict_rows {
            if joint_types.is_some() || limits.is_some() || names.is_some() {
                return Err(data_err(
                    "with dict rows, give joint, limits and name in each row (not joint_types/limits/names)",
                ));
            }
            ds.iter().enumerate().map(|(i, d)| link_from_dict(i, d)).collect::<PyResult<_>>()?
        } else {
            let a = arr(rows, "rows")?;
            let n = match a.shape.as_slice() {
                [n, 4] => *n,
                [0] => 0,
                _ => {
                    return Err(data_err(format!(
                        "rows must be a list of dicts or an (n, 4) array of theta, d, a, alpha; got shape {}",
                        shape_str(&a.shape)
                    )));
                }
            };
            let types: Vec<JointType> = match joint_types {
                None => vec![JointType::Revolute; n],
                Some(t) if t.len() == n => t.iter().map(|s| joint_type(s)).collect::<PyResult<_>>()?,
                Some(t) => return Err(data_err(format!("{} joint types given for {n} rows", t.len()))),
            };
            let lims: Vec<Option<(f64, f64)>> = match limits {
                None => vec![None; n],
                Some(l) => {
                    let items: Vec<Bound<'_, PyAny>> = l.try_iter()?.collect::<PyResult<_>>()?;
                    if items.len() != n {
                        return Err(data_err(format!("{} limits given for {n} rows", items.len())));
                    }
                    items
                        .iter()
                        .enumerate()
                        .map(|(i, x)| limits_of(x, &format!("limits[{i}]")))
                        .collect::<PyResult<_>>()?
                }
            };
            let link_names: Vec<String> = match names {
                None => (1..=n).map(|i| format!("link{i}")).collect(),
                Some(v) if v.len() == n => v,
                Some(v) => return Err(data_err(format!("{} names given for {n} rows", v.len()))),
            };
            (0..n)
                .map(|i| {
                    let r = &a.data[4 * i..4 * i + 4];
                    let mut l = Link::dh(&link_names[i], types[i], r[0], r[1], r[2], r[3]);
                    l.limits = lims[i];
                    l
                })
                .collect()
        };
        let mut m = Model::new(name, frame6(base, "base")?, links, frame6(tool, "tool")?).or_py()?;
        if let Some(f) = free {
            let p = patterns(f)?;
            let p: Vec<&str> = p.iter().map(String::as_str).collect();
            m = m.with_free_only(&p).or_py()?;
        }
        Ok(Self::new(m))
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Number of joints.
    #[getter]
    fn n_joints(&self) -> usize {
        self.inner.n_joints()
    }

    /// Number of parameters (free and fixed).
    #[getter]
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }

    /// Names of all parameters, in chain order (the columns of point_jacobian).
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.inner.parameters().iter().map(|p| p.name.clone()).collect()
    }

    /// "length" or "angle" for each parameter.
    #[getter]
    fn parameter_kinds(&self) -> Vec<&'static str> {
        self.inner
            .parameters()
            .iter()
            .map(|p| match p.kind {
                ParamKind::Length => "length",
                ParamKind::Angle => "angle",
            })
            .collect()
    }

    /// Every parameter as a dict {name, kind, value, free}.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (p, kind) in self.inner.parameters().iter().zip(self.parameter_kinds()) {
            let d = PyDict::new(py);
            d.set_item("name", &p.name)?;
            d.set_item("kind", kind)?;
            d.set_item("value", p.value)?;
            d.set_item("free", p.free)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Current values of all parameters (SI), a new array.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v = self.inner.values().to_vec();
        let n = v.len();
        out(py, v, &[n])
    }

    #[setter(values)]
    fn set_values_attr(&mut self, values: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_values(values)
    }

    /// Replaces all parameter values (SI).
    fn set_values(&mut self, values: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = vector(values, self.inner.n_params(), "values")?;
        self.inner = self.inner.with_values(&v).or_py()?;
        Ok(())
    }

    /// Names of the free parameters, in chain order.
    #[getter]
    fn free(&self) -> Vec<String> {
        self.inner.free_indices().iter().map(|&i| self.inner.parameters()[i].name.clone()).collect()
    }

    /// Frees (or fixes) the parameters matching the patterns (`*` wildcards).
    #[pyo3(signature = (patterns, free = true))]
    fn set_free(&mut self, patterns: &Bound<'_, PyAny>, free: bool) -> PyResult<()> {
        let p = self::patterns(patterns)?;
        let p: Vec<&str> = p.iter().map(String::as_str).collect();
        self.inner = self.inner.with_free(&p, free).or_py()?;
        Ok(())
    }

    /// Makes exactly the parameters matching the patterns free.
    fn set_free_only(&mut self, patterns: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = self::patterns(patterns)?;
        let p: Vec<&str> = p.iter().map(String::as_str).collect();
        self.inner = self.inner.with_free_only(&p).or_py()?;
        Ok(())
    }

    /// Sets one parameter (SI).
    fn set_value(&mut self, name: &str, value: f64) -> PyResult<()> {
        self.inner = self.inner.with_value(name, value).or_py()?;
        Ok(())
    }

    /// Value of one parameter (SI).
    fn value(&self, name: &str) -> PyResult<f64> {
        self.inner.value(name).or_py()
    }

    /// Names of the joints (the links they drive).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// "revolute" or "prismatic" per joint.
    #[getter]
    fn joint_types(&self) -> Vec<&'static str> {
        self.inner.joints().iter().map(|j| joint_type_name(j.kind)).collect()
    }

    /// Joint limits, shape (n_joints, 2): lower, upper (±inf when unlimited).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.joints().iter().flat_map(|j| [j.limits.0, j.limits.1]).collect();
        out(py, v, &[self.n(), 2])
    }

    /// Whether q (n,) lies within the joint limits, or a bool array for q (N, n).
    fn within_limits<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (data, batch) = self.joint_rows(q)?;
        match batch {
            None => Ok(pyo3::types::PyBool::new(py, self.inner.within_limits(&data)).to_owned().into_any()),
            Some(_) => {
                let v: Vec<bool> = data.chunks(self.n()).map(|q| self.inner.within_limits(q)).collect();
                Ok(PyArray1::from_vec(py, v).into_any())
            }
        }
    }

    /// Tool point: q (n,) → (3,), q (N, n) → (N, 3).
    fn fk<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (data, batch) = self.joint_rows(q)?;
        let m = &self.inner;
        match batch {
            None => {
                let p = tool_pose(m, m.values(), &data).or_py()?.translation;
                out(py, vec![p.x, p.y, p.z], &[3])
            }
            Some(n) => {
                let flat = run_core(py, || {
                    Ok(batch::tool_poses(m, m.values(), &data, n)?
                        .iter()
                        .flat_map(|p| [p.translation.x, p.translation.y, p.translation.z])
                        .collect::<Vec<f64>>())
                })?;
                out(py, flat, &[n, 3])
            }
        }
    }

    /// Tool pose as a 4 × 4 homogeneous matrix: q (n,) → (4, 4), q (N, n) → (N, 4, 4).
    fn fk_pose<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (data, batch) = self.joint_rows(q)?;
        let m = &self.inner;
        let flat = |p: &planecal_core::Pose| p.to_homogeneous().into_iter().flatten().collect::<Vec<f64>>();
        match batch {
            None => out(py, flat(&tool_pose(m, m.values(), &data).or_py()?), &[4, 4]),
            Some(n) => {
                let v = run_core(py, || {
                    Ok(batch::tool_poses(m, m.values(), &data, n)?.iter().flat_map(flat).collect::<Vec<f64>>())
                })?;
                out(py, v, &[n, 4, 4])
            }
        }
    }

    /// Analytic parameter Jacobian ∂r/∂p of the tool point: (3, n_params) or (N, 3, n_params);
    /// with free_only=True only the free parameters' columns (in the order of `free`).
    #[pyo3(signature = (q, free_only = false))]
    fn point_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        free_only: bool,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (data, batch) = self.joint_rows(q)?;
        let (m, cols) = (&self.inner, self.jacobian_columns(free_only));
        let work = || batch::point_jacobians(m, m.values(), &data, batch.unwrap_or(1), &cols);
        match batch {
            None => out(py, guard(work)?, &[3, cols.len()]),
            Some(n) => out(py, run_core(py, work)?, &[n, 3, cols.len()]),
        }
    }

    /// Identification rows of touches: dᵀ ∂r/∂p, the parameter Jacobian of the tool point's
    /// component along `direction` (a plane normal). q (n_joints,) → (n_params,); q (N, n_joints)
    /// → (N, n_params) with direction (3,) for all or (N, 3) per row; free_only as in
    /// point_jacobian. Cheaper than point_jacobian followed by the product with the normals.
    #[pyo3(signature = (q, direction, free_only = false))]
    fn projected_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        direction: &Bound<'py, PyAny>,
        free_only: bool,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (data, batch) = self.joint_rows(q)?;
        let (dirs, per_row) = rows(direction, 3, "direction")?;
        if let (None, Some(d)) = (batch, per_row) {
            return Err(data_err(format!(
                "direction has {d} rows; give one (shape (3,)) or one per joint vector (q is a single vector)"
            )));
        }
        let directions: Vec<nalgebra::Vector3<f64>> =
            dirs.chunks_exact(3).map(nalgebra::Vector3::from_column_slice).collect();
        let (m, cols) = (&self.inner, self.jacobian_columns(free_only));
        let work = || batch::projected_jacobians(m, m.values(), &data, batch.unwrap_or(1), &directions, &cols);
        match batch {
            None => out(py, guard(work)?, &[cols.len()]),
            Some(n) => out(py, run_core(py, work)?, &[n, cols.len()]),
        }
    }

    /// Geometric joint Jacobian (linear velocity of the tool point over angular velocity of the
    /// tool frame): (6, n_joints) or (N, 6, n_joints).
    fn joint_jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (data, batch) = self.joint_rows(q)?;
        let m = &self.inner;
        let nj = self.n();
        match batch {
            None => out(py, row_major(&joint_jacobian(m, m.values(), &data).or_py()?.1), &[6, nj]),
            Some(n) => {
                let v = run_core(py, || {
                    let mut o = Vec::with_capacity(n * 6 * nj);
                    for q in data.chunks(nj) {
                        o.extend(row_major(&joint_jacobian(m, m.values(), q)?.1));
                    }
                    Ok(o)
                })?;
                out(py, v, &[n, 6, nj])
            }
        }
    }

    /// World direction and a point of every joint axis at q: two (n_joints, 3) arrays.
    fn joint_axes<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<NdPair<'py>> {
        let q = vector(q, self.n(), "q")?;
        let axes = joint_axes(&self.inner, self.inner.values(), &q).or_py()?;
        let n = axes.len();
        let w = axes.iter().flat_map(|(w, _)| [w.x, w.y, w.z]).collect();
        let o = axes.iter().flat_map(|(_, o)| [o.x, o.y, o.z]).collect();
        Ok((out(py, w, &[n, 3])?, out(py, o, &[n, 3])?))
    }

    /// Numerical inverse kinematics of the tool point (and tool z axis if `axis` is given),
    /// within joint limits, from `seed` then random restarts. Returns q (n,) or None.
    #[pyo3(signature = (point, axis = None, seed = None, *, restarts = None, tolerance = None, max_iterations = None, min_singular_value = None, rng_seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        point: &Bound<'py, PyAny>,
        axis: Option<&Bound<'py, PyAny>>,
        seed: Option<&Bound<'py, PyAny>>,
        restarts: Option<usize>,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        min_singular_value: Option<f64>,
        rng_seed: u64,
    ) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        let n = self.n();
        if n == 0 {
            return Err(data_err("the model has no joints"));
        }
        let point = vec3(point, "point")?;
        let axis = match axis {
            Some(a) => {
                let v = vec3(a, "axis")?;
                let norm = v.norm();
                if !(norm.is_finite() && norm > 1e-12) {
                    return Err(data_err("axis must be a non-zero finite vector"));
                }
                Some(v / norm)
            }
            None => None,
        };
        if point.iter().any(|x| !x.is_finite()) {
            return Err(data_err("point must be finite"));
        }
        let seed = match seed {
            Some(s) => vector(s, n, "seed")?,
            None => vec![0.0; n],
        };
        self.inner.check_joints(0, &seed).or_py()?;
        let mut options = IkOptions::default();
        if let Some(r) = restarts {
            options.restarts = r;
        }
        if let Some(t) = tolerance {
            options.tolerance = t;
        }
        if let Some(k) = max_iterations {
            options.max_iterations = k;
        }
        if let Some(s) = min_singular_value {
            options.min_singular_value = s;
        }
        let m = &self.inner;
        let target = IkTarget { point, axis };
        options.validate().or_py()?;
        let sol = run_core_interruptible(py, |cancelled| {
            let mut rng = stream_rng(rng_seed, &[]);
            ik::solve_cancellable(m, m.values(), &target, &seed, &options, &mut rng, cancelled)
        })?;
        sol.map(|s| out(py, s.joints, &[n])).transpose()
    }

    /// The model as TOML model-file text (SI units).
    fn to_toml(&self) -> PyResult<String> {
        io::model_to_toml_string(&self.inner).or_py()
    }

    /// The model as JSON model-file text (SI units).
    fn to_json(&self) -> PyResult<String> {
        io::model_to_json_string(&self.inner).or_py()
    }

    /// Writes the model file (.toml or .json by extension), atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        io::save_model_file(&self.inner, &path).or_py()
    }

    /// Writes a copy of the URDF the model was loaded from with the model's current values.
    fn export_urdf(
        &self,
        py: Python<'_>,
        urdf_path: PathBuf,
        base_link: &str,
        tip_link: &str,
        out_path: PathBuf,
    ) -> PyResult<()> {
        let m = &self.inner;
        run_core(py, || io::export_urdf_file(m, &urdf_path, base_link, tip_link, &out_path))
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let text = slf.borrow().to_json()?;
        let ctor = slf.get_type().getattr("from_json")?;
        Ok((ctor, PyTuple::new(slf.py(), [text])?))
    }

    /// Equal when both write the same model file: same structure, current values and free
    /// flags (the nominal values a model was built with do not count).
    fn __eq__(&self, other: PyRef<'_, Self>) -> bool {
        match (io::model_to_json_string(&self.inner), io::model_to_json_string(&other.inner)) {
            (Ok(a), Ok(b)) => a == b,
            _ => self.inner == other.inner,
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, {} joints, {} parameters, {} free)",
            self.inner.name(),
            self.inner.n_joints(),
            self.inner.n_params(),
            self.inner.free_indices().len()
        )
    }
}
