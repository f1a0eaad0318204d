//! `planecal.Plane` and `planecal.DataSet`.

use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayDyn};
use planecal_core::measure::{DataSet, GaugeBlock, Plane, PlaneEntry};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::arrays::{NdArray, NdPair, arr, out, pose, rows, shape_str};

/// What a plane pickles to: unit normal and offset.
type PlaneParts = ([f64; 3], f64);
use crate::conventions::PyJointConventions;
use crate::errors::{OrPy, data_err, guard};

/// A plane nᵀx + d = 0 with unit normal n.
#[pyclass(module = "planecal", name = "Plane", eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyPlane {
    pub(crate) inner: Plane,
}

fn points(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<Vector3<f64>>, Option<usize>)> {
    let (data, batch) = rows(obj, 3, what)?;
    Ok((data.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect(), batch))
}

#[pymethods]
impl PyPlane {
    /// A plane from any non-zero finite normal (normalised) and offset d; both are scaled by 1/|normal|.
    #[new]
    fn py_new(normal: &Bound<'_, PyAny>, offset: f64) -> PyResult<Self> {
        let n = crate::arrays::vec3(normal, "normal")?;
        Ok(PyPlane { inner: Plane::new(n, offset).or_py()? })
    }

    /// The plane through three points.
    #[staticmethod]
    fn from_points(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>, c: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (a, b, c) = (crate::arrays::vec3(a, "a")?, crate::arrays::vec3(b, "b")?, crate::arrays::vec3(c, "c")?);
        for p in [&a, &b, &c] {
            if p.iter().any(|x| !x.is_finite()) {
                return Err(data_err("points must be finite"));
            }
        }
        Ok(PyPlane { inner: Plane::from_points(&a, &b, &c).or_py()? })
    }

    /// Total-least-squares plane through points (N, 3), N ≥ 3; returns (plane, rms distance).
    #[staticmethod]
    fn fit(points: &Bound<'_, PyAny>) -> PyResult<(Self, f64)> {
        let a = arr(points, "points")?;
        if a.shape.len() != 2 || a.shape[1] != 3 {
            return Err(data_err(format!("points must have shape (N, 3), got {}", shape_str(&a.shape))));
        }
        if a.data.iter().any(|x| !x.is_finite()) {
            return Err(data_err("points must be finite"));
        }
        let pts: Vec<Vector3<f64>> = a.data.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
        let (p, rms) = guard(|| Plane::fit(&pts))?;
        Ok((PyPlane { inner: p }, rms))
    }

    /// The study's set-up: the z = 0 plane of Tz(h)·Rx(ax)·Ry(ay) (m, rad).
    #[staticmethod]
    fn from_height_and_tilts(h: f64, ax: f64, ay: f64) -> PyResult<Self> {
        if ![h, ax, ay].iter().all(|x| x.is_finite()) {
            return Err(data_err("height and tilts must be finite"));
        }
        Ok(PyPlane { inner: Plane::from_height_and_tilts(h, ax, ay) })
    }

    /// The z = 0 plane of a frame given as a 4 × 4 homogeneous transform.
    #[staticmethod]
    fn from_frame(frame: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(PyPlane { inner: Plane::from_frame(&pose(frame, "frame")?) })
    }

    /// Unit normal, shape (3,).
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.inner.normal();
        out(py, vec![n.x, n.y, n.z], &[3])
    }

    /// Offset d of nᵀx + d = 0 (m).
    #[getter]
    fn offset(&self) -> f64 {
        self.inner.offset()
    }

    /// Signed distance nᵀx + d: point (3,) → float, points (N, 3) → (N,).
    fn signed_distance<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (pts, batch) = self::points(points, "points")?;
        let d: Vec<f64> = pts.iter().map(|p| self.inner.signed_distance(p)).collect();
        match batch {
            None => Ok(d[0].into_pyobject(py)?.into_any()),
            Some(n) => Ok(out(py, d, &[n])?.into_any()),
        }
    }

    /// Orthogonal projection onto the plane: (3,) → (3,), (N, 3) → (N, 3).
    fn project<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (pts, batch) = self::points(points, "points")?;
        let v: Vec<f64> = pts
            .iter()
            .flat_map(|p| {
                let x = self.inner.project(p);
                [x.x, x.y, x.z]
            })
            .collect();
        match batch {
            None => out(py, v, &[3]),
            Some(n) => out(py, v, &[n, 3]),
        }
    }

    /// Orthonormal basis (u, v) of the plane's directions.
    fn tangent_basis<'py>(&self, py: Python<'py>) -> PyResult<NdPair<'py>> {
        let (u, v) = self.inner.tangent_basis();
        Ok((out(py, vec![u.x, u.y, u.z], &[3])?, out(py, vec![v.x, v.y, v.z], &[3])?))
    }

    /// The same plane in another frame: if x_new = T·x_old (T a 4 × 4 transform), the plane in x_new.
    fn transformed(&self, t: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(PyPlane { inner: self.inner.transformed(&pose(t, "t")?) })
    }

    fn __repr__(&self) -> String {
        let n = self.inner.normal();
        format!("Plane(normal=[{:.6}, {:.6}, {:.6}], offset={:.6})", n.x, n.y, n.z, self.inner.offset())
    }

    /// Rebuilds a plane bit for bit (pickling): unit normal and offset, not renormalised.
    #[staticmethod]
    fn _from_parts(normal: [f64; 3], offset: f64) -> PyResult<Self> {
        Ok(PyPlane { inner: plane_from_parts(normal, offset)? })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, PlaneParts)> {
        let p = slf.borrow().inner;
        let n = p.normal();
        Ok((slf.get_type().getattr("_from_parts")?, ([n.x, n.y, n.z], p.offset())))
    }
}

/// A plane with exactly this unit normal and offset (no renormalisation: pickling is bit-exact).
fn plane_from_parts(normal: [f64; 3], offset: f64) -> PyResult<Plane> {
    let norm = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
    if !(offset.is_finite() && (norm - 1.0).abs() < 1e-12) {
        return Err(data_err("a stored plane needs a unit normal and a finite offset"));
    }
    // serde_json::Value holds the f64s as they are (no text round trip).
    let value = serde_json::json!({ "normal": normal, "offset": offset });
    serde_json::from_value(value).map_err(|e| data_err(e.to_string()))
}

/// The pickled state of a data set: n_joints, planes, names, estimated flags, touch planes,
/// touch joints (flat), point joints (flat), point targets (flat).
type DataSetState = (usize, Vec<PlaneParts>, Vec<String>, Vec<bool>, Vec<usize>, Vec<f64>, Vec<f64>, Vec<f64>);
/// A gauge block in a pickle: name, faces, separation, tolerance (a second argument of
/// `_from_state`, so pickles written before gauges existed still load).
type GaugeState = (String, [usize; 2], f64, Option<f64>);
/// The arguments `__reduce__` hands to `_from_state`.
type ReduceArgs = (DataSetState, Vec<GaugeState>);

/// Touches (joint reading + plane) and point measurements (joint reading + measured point).
#[pyclass(module = "planecal", name = "DataSet")]
#[derive(Clone)]
pub struct PyDataSet {
    pub(crate) inner: DataSet,
}

impl PyDataSet {
    fn plane_index(&self, plane: &Bound<'_, PyAny>) -> PyResult<usize> {
        let n = self.inner.planes().len();
        if plane.is_instance_of::<PyString>() {
            let name: String = plane.extract()?;
            let name = name.as_str();
            return self.inner.plane_index(name).ok_or_else(|| {
                let names: Vec<&str> = self.inner.planes().iter().map(|p| p.name.as_str()).collect();
                data_err(format!("no plane is named `{name}` (planes: {})", names.join(", ")))
            });
        }
        let i: i64 = plane.extract().map_err(|_| data_err("plane must be an index or a plane name"))?;
        if i < 0 || i as usize >= n {
            return Err(data_err(format!("plane index {i} is out of range: the data set has {n} planes")));
        }
        Ok(i as usize)
    }
}

#[pymethods]
impl PyDataSet {
    /// An empty data set for arms with n_joints joints over the given planes.
    #[new]
    #[pyo3(signature = (n_joints, planes, names = None, estimated = None))]
    pub(crate) fn py_new(
        n_joints: usize,
        planes: Vec<PyRef<'_, PyPlane>>,
        names: Option<Vec<String>>,
        estimated: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let k = planes.len();
        let names = match names {
            None => (0..k).map(|i| format!("plane{i}")).collect(),
            Some(v) if v.len() == k => v,
            Some(v) => return Err(data_err(format!("{} names given for {k} planes", v.len()))),
        };
        for (i, a) in names.iter().enumerate() {
            if names[..i].contains(a) {
                return Err(data_err(format!("two planes are named `{a}`")));
            }
        }
        let est: Vec<bool> = match estimated {
            None => vec![false; k],
            Some(e) => {
                if let Ok(b) = e.extract::<bool>() {
                    vec![b; k]
                } else {
                    let v: Vec<bool> =
                        e.extract().map_err(|_| data_err("estimated must be a bool or a sequence of bools"))?;
                    if v.len() != k {
                        return Err(data_err(format!("{} estimated flags given for {k} planes", v.len())));
                    }
                    v
                }
            }
        };
        let entries = planes
            .iter()
            .zip(names)
            .zip(est)
            .map(|((p, name), estimated)| PlaneEntry { name, plane: p.inner, estimated })
            .collect();
        Ok(PyDataSet { inner: DataSet::new(n_joints, entries) })
    }

    /// Adds touches of one plane (index or name): q (n,) or (N, n), converted by the log's
    /// joint conventions `joints` if given. All or nothing.
    #[pyo3(signature = (plane, q, joints = None))]
    fn add_touches(
        &mut self,
        plane: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        joints: Option<PyRef<'_, PyJointConventions>>,
    ) -> PyResult<()> {
        let s = self.plane_index(plane)?;
        let n = self.inner.n_joints();
        let (mut data, batch) = rows(q, n, "q")?;
        if let Some(c) = &joints {
            c.apply_rows(&mut data, n)?;
        }
        let mut next = self.inner.clone();
        for i in 0..batch.unwrap_or(1) {
            next.add_touch(s, &data[i * n..(i + 1) * n]).or_py()?;
        }
        self.inner = next;
        Ok(())
    }

    /// Adds point measurements: q (n,) with targets (3,), or q (N, n) with targets (N, 3); q
    /// converted by the log's joint conventions `joints` if given. All or nothing.
    #[pyo3(signature = (q, targets, joints = None))]
    fn add_points(
        &mut self,
        q: &Bound<'_, PyAny>,
        targets: &Bound<'_, PyAny>,
        joints: Option<PyRef<'_, PyJointConventions>>,
    ) -> PyResult<()> {
        let n = self.inner.n_joints();
        let (mut data, qb) = rows(q, n, "q")?;
        if let Some(c) = &joints {
            c.apply_rows(&mut data, n)?;
        }
        let (t, tb) = points(targets, "targets")?;
        let nq = qb.unwrap_or(1);
        if qb.is_some() != tb.is_some() || nq != t.len() {
            return Err(data_err(format!(
                "q and targets disagree: {} joint reading(s) ({}), {} target(s) ({})",
                nq,
                if qb.is_some() { "batched" } else { "single" },
                t.len(),
                if tb.is_some() { "batched" } else { "single" }
            )));
        }
        let mut next = self.inner.clone();
        for (i, target) in t.iter().enumerate() {
            next.add_point(&data[i * n..(i + 1) * n], *target).or_py()?;
        }
        self.inner = next;
        Ok(())
    }

    /// Joints per reading.
    #[getter]
    fn n_joints(&self) -> usize {
        self.inner.n_joints()
    }

    /// Number of touches.
    #[getter]
    fn n_touches(&self) -> usize {
        self.inner.n_touches()
    }

    /// Number of point measurements.
    #[getter]
    fn n_points(&self) -> usize {
        self.inner.n_points()
    }

    /// Residual rows: one per touch, three per point.
    #[getter]
    fn n_rows(&self) -> usize {
        self.inner.n_rows()
    }

    /// The planes (current values; estimated ones are the initial guesses).
    #[getter]
    fn planes(&self) -> Vec<PyPlane> {
        self.inner.planes().iter().map(|p| PyPlane { inner: p.plane }).collect()
    }

    /// Replaces the planes (same count), keeping names and estimated flags.
    fn set_planes(&mut self, planes: Vec<PyRef<'_, PyPlane>>) -> PyResult<()> {
        let old = self.inner.planes();
        if planes.len() != old.len() {
            return Err(data_err(format!("{} planes given, the data set has {}", planes.len(), old.len())));
        }
        let entries = old.iter().zip(&planes).map(|(e, p)| PlaneEntry { plane: p.inner, ..e.clone() }).collect();
        self.inner.set_planes(entries).or_py()
    }

    /// Plane names.
    #[getter]
    fn plane_names(&self) -> Vec<String> {
        self.inner.planes().iter().map(|p| p.name.clone()).collect()
    }

    /// Whether each plane is estimated with the robot.
    #[getter]
    fn estimated(&self) -> Vec<bool> {
        self.inner.planes().iter().map(|p| p.estimated).collect()
    }

    /// Number of touches on each plane.
    #[getter]
    fn touches_per_plane(&self) -> Vec<usize> {
        self.inner.touches_per_plane()
    }

    /// Ties two planes (indices or names) as the parallel faces of a gauge block `separation`
    /// (m) apart: the first face carries the pose (its normal out of the block), the second is
    /// it moved by the separation. `tolerance` (m, ±) enters the reports only.
    #[pyo3(signature = (name, faces, separation, tolerance = None))]
    fn add_gauge(
        &mut self,
        name: String,
        faces: (Bound<'_, PyAny>, Bound<'_, PyAny>),
        separation: f64,
        tolerance: Option<f64>,
    ) -> PyResult<()> {
        let faces = [self.plane_index(&faces.0)?, self.plane_index(&faces.1)?];
        self.inner.add_gauge(GaugeBlock { name, faces, separation, tolerance }).or_py()
    }

    /// The gauge blocks: list of {name, faces (two plane indices), separation, tolerance} (m).
    #[getter]
    fn gauges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::results::to_plain(py, &self.inner.gauges())
    }

    /// (plane index per touch (N,) int64, joint readings (N, n)).
    fn touches<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyArray1<i64>>, NdArray<'py>)> {
        let nt = self.inner.n_touches();
        let mut planes = Vec::with_capacity(nt);
        let mut q = Vec::with_capacity(nt * self.inner.n_joints());
        for i in 0..nt {
            let (s, qi) = self.inner.touch(i);
            planes.push(s as i64);
            q.extend_from_slice(qi);
        }
        Ok((PyArray1::from_vec(py, planes), out(py, q, &[nt, self.inner.n_joints()])?))
    }

    /// (joint readings (M, n), measured points (M, 3)).
    fn points<'py>(&self, py: Python<'py>) -> PyResult<NdPair<'py>> {
        let np = self.inner.n_points();
        let mut q = Vec::with_capacity(np * self.inner.n_joints());
        let mut t = Vec::with_capacity(np * 3);
        for i in 0..np {
            let (qi, ti) = self.inner.point(i);
            q.extend_from_slice(qi);
            t.extend_from_slice(ti.as_slice());
        }
        Ok((out(py, q, &[np, self.inner.n_joints()])?, out(py, t, &[np, 3])?))
    }

    /// A data set with only the chosen touches and points (indices), e.g. for hold-out validation.
    #[pyo3(signature = (touches, points = None))]
    fn subset(&self, touches: Vec<i64>, points: Option<Vec<i64>>) -> PyResult<Self> {
        let check = |v: &[i64], n: usize, what: &str| -> PyResult<Vec<usize>> {
            v.iter()
                .map(|&i| {
                    if i < 0 || i as usize >= n {
                        Err(data_err(format!("{what} index {i} is out of range (there are {n})")))
                    } else {
                        Ok(i as usize)
                    }
                })
                .collect()
        };
        let t = check(&touches, self.inner.n_touches(), "touch")?;
        let p = check(&points.unwrap_or_default(), self.inner.n_points(), "point")?;
        Ok(PyDataSet { inner: self.inner.subset(&t, &p) })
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

    /// Rebuilds a data set from its pickled state (validated like any input).
    #[staticmethod]
    #[pyo3(signature = (state, gauges = None))]
    fn _from_state(state: DataSetState, gauges: Option<Vec<GaugeState>>) -> PyResult<Self> {
        let (n, planes, names, estimated, touch_planes, touch_joints, point_joints, point_targets) = state;
        if names.len() != planes.len() || estimated.len() != planes.len() {
            return Err(data_err("inconsistent data set state"));
        }
        let entries = planes
            .into_iter()
            .zip(names)
            .zip(estimated)
            .map(|(((normal, offset), name), estimated)| {
                Ok(PlaneEntry { name, plane: plane_from_parts(normal, offset)?, estimated })
            })
            .collect::<PyResult<Vec<_>>>()?;
        let mut d = DataSet::new(n, entries);
        if touch_joints.len() != touch_planes.len() * n || point_joints.len() * 3 != point_targets.len() * n {
            return Err(data_err("inconsistent data set state"));
        }
        for (i, &s) in touch_planes.iter().enumerate() {
            d.add_touch(s, &touch_joints[i * n..(i + 1) * n]).or_py()?;
        }
        for (i, t) in point_targets.chunks_exact(3).enumerate() {
            d.add_point(&point_joints[i * n..(i + 1) * n], Vector3::new(t[0], t[1], t[2])).or_py()?;
        }
        for (name, faces, separation, tolerance) in gauges.unwrap_or_default() {
            d.add_gauge(GaugeBlock { name, faces, separation, tolerance }).or_py()?;
        }
        Ok(PyDataSet { inner: d })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ReduceArgs)> {
        let d = &slf.borrow().inner;
        let planes = d
            .planes()
            .iter()
            .map(|p| ([p.plane.normal().x, p.plane.normal().y, p.plane.normal().z], p.plane.offset()))
            .collect();
        let names = d.planes().iter().map(|p| p.name.clone()).collect();
        let estimated = d.planes().iter().map(|p| p.estimated).collect();
        let (mut tp, mut tj, mut pj, mut pt) = (vec![], vec![], vec![], vec![]);
        for i in 0..d.n_touches() {
            let (s, q) = d.touch(i);
            tp.push(s);
            tj.extend_from_slice(q);
        }
        for i in 0..d.n_points() {
            let (q, t) = d.point(i);
            pj.extend_from_slice(q);
            pt.extend_from_slice(t.as_slice());
        }
        let state = (d.n_joints(), planes, names, estimated, tp, tj, pj, pt);
        let gauges = d.gauges().iter().map(|g| (g.name.clone(), g.faces, g.separation, g.tolerance)).collect();
        Ok((slf.get_type().getattr("_from_state")?, (state, gauges)))
    }

    fn __repr__(&self) -> String {
        format!(
            "DataSet({} joints, {} planes [{}], {} touches, {} points)",
            self.inner.n_joints(),
            self.inner.planes().len(),
            self.inner
                .planes()
                .iter()
                .map(|p| if p.estimated { format!("{}*", p.name) } else { p.name.clone() })
                .collect::<Vec<_>>()
                .join(", "),
            self.inner.n_touches(),
            self.inner.n_points()
        )
    }
}
