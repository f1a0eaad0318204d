//! numpy in and out: any array-like of numbers comes in as a contiguous `Vec<f64>` with its
//! shape; results go out as numpy arrays that own Rust memory (no copy).

use nalgebra::{DMatrix, Matrix3, Vector3};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayDyn, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::errors::{PlanecalError, data_err};

/// Loads numpy's C API at module import. rust-numpy loads it lazily, on the first array in or
/// out, by importing numpy's multiarray module; a KeyboardInterrupt pending at that moment (Ctrl-C
/// during the first long call) fails the import and rust-numpy panics (`PanicException: Failed
/// to access NumPy array API capsule`), which `except KeyboardInterrupt` does not catch. Loaded
/// here, an interrupted import is an ordinary exception of `import planecal`.
pub(crate) fn load_numpy_api(py: Python<'_>) -> PyResult<()> {
    py.import("numpy")?;
    let _ = PyArray1::<f64>::zeros(py, 0, false);
    Ok(())
}

/// A numpy float array handed to Python.
pub(crate) type NdArray<'py> = Bound<'py, PyArrayDyn<f64>>;
/// Two of them (a pair of results).
pub(crate) type NdPair<'py> = (NdArray<'py>, NdArray<'py>);

/// A float array copied out of Python: row-major data and shape.
pub(crate) struct Arr {
    pub data: Vec<f64>,
    pub shape: Vec<usize>,
}

pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Any array-like of numbers (numpy array of any numeric dtype, list, tuple) as `f64`.
pub(crate) fn arr(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Arr> {
    if obj.is_instance_of::<PyString>() {
        return Err(data_err(format!("{what}: expected an array of numbers, got a string")));
    }
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> =
        obj.extract().map_err(|e| data_err(format!("{what}: expected an array of numbers ({e})")))?;
    let shape = a.shape().to_vec();
    let view = a.as_array();
    let data = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok(Arr { data, shape })
}

/// A vector of exactly `n` numbers (shape `(n,)`).
pub(crate) fn vector(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let a = arr(obj, what)?;
    if a.shape != [n] {
        return Err(data_err(format!("{what} must have shape ({n},), got {}", shape_str(&a.shape))));
    }
    Ok(a.data)
}

pub(crate) fn vec3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let v = vector(obj, 3, what)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// Rows of width `width`: shape `(width,)` gives one row and `None`, shape `(N, width)` gives
/// `N` rows and `Some(N)`. Data row-major.
pub(crate) fn rows(obj: &Bound<'_, PyAny>, width: usize, what: &str) -> PyResult<(Vec<f64>, Option<usize>)> {
    let a = arr(obj, what)?;
    match a.shape.as_slice() {
        [w] if *w == width => Ok((a.data, None)),
        [n, w] if *w == width => Ok((a.data, Some(*n))),
        _ => Err(data_err(format!("{what} must have shape ({width},) or (N, {width}), got {}", shape_str(&a.shape)))),
    }
}

/// A numpy array of `shape` holding `data` (row-major); takes ownership without copying.
pub(crate) fn out<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PlanecalError::new_err(format!("internal error: result of shape {} ({e})", shape_str(shape))))?;
    Ok(a.into_pyarray(py))
}

/// Row-major entries of a matrix.
pub(crate) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

pub(crate) fn row_major3(m: &Matrix3<f64>) -> [f64; 9] {
    let mut o = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            o[3 * i + j] = m[(i, j)];
        }
    }
    o
}

/// A 4 × 4 homogeneous transform as a core pose (the last row must be `0 0 0 1`).
pub(crate) fn pose(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<planecal_core::Pose> {
    let a = arr(obj, what)?;
    if a.shape != [4, 4] {
        return Err(data_err(format!("{what} must have shape (4, 4), got {}", shape_str(&a.shape))));
    }
    let d = &a.data;
    if d.iter().any(|x| !x.is_finite()) {
        return Err(data_err(format!("{what} contains non-finite entries")));
    }
    let last = [d[12], d[13], d[14], d[15]];
    if last != [0.0, 0.0, 0.0, 1.0] {
        return Err(data_err(format!(
            "{what}: the last row of a homogeneous transform must be [0, 0, 0, 1], got {last:?}"
        )));
    }
    let rotation = Matrix3::new(d[0], d[1], d[2], d[4], d[5], d[6], d[8], d[9], d[10]);
    let err = (rotation.transpose() * rotation - Matrix3::identity()).amax();
    if err > 1e-9 || rotation.determinant() < 0.0 {
        return Err(data_err(format!("{what}: the upper-left 3 × 3 block is not a rotation (|RᵀR − I| = {err:.1e})")));
    }
    Ok(planecal_core::Pose { rotation, translation: Vector3::new(d[3], d[7], d[11]) })
}
