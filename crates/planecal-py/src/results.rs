//! The one style of every result handed to Python: a frozen pyclass with read-only attributes,
//! `to_dict()` (plain Python types — dict, list, float, int, str, bool, None — ready for
//! `json.dumps`), `__getitem__` on the same keys (the results that used to be dicts keep their
//! `r["key"]` access) and a `__repr__`. Records nested inside a result (a table cell, a trial)
//! are plain dicts, the same as in `to_dict()`.
//!
//! Core results that derive `Serialize` are converted from their `serde_json::Value` directly
//! into Python objects (no JSON text in between); as in their JSON form, non-finite numbers
//! become None.

use numpy::PyUntypedArray;
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::Serialize;
use serde_json::Value;

use crate::errors::data_err;

/// A JSON value as the Python object `json.loads` would give for its text.
pub(crate) fn plain<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    match v {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_bound_py_any(py),
            (None, Some(u)) => u.into_bound_py_any(py),
            _ => n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py),
        },
        Value::String(s) => s.into_bound_py_any(py),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for x in items {
                list.append(plain(py, x)?)?;
            }
            Ok(list.into_any())
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, plain(py, x)?)?;
            }
            Ok(d.into_any())
        }
    }
}

/// A core value's serde form (its JSON shape) as a `serde_json::Value`.
pub(crate) fn json_value<T: Serialize>(v: &T) -> PyResult<Value> {
    serde_json::to_value(v).map_err(|e| data_err(format!("internal error: result not representable ({e})")))
}

/// A core value as plain Python types (its JSON shape).
pub(crate) fn to_plain<'py, T: Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    plain(py, &json_value(v)?)
}

/// The KeyError of `result[key]` for a key that is not one of `keys`.
fn key_error(key: &str, keys: &[String]) -> PyErr {
    PyKeyError::new_err(format!("{key:?} (keys: {})", keys.join(", ")))
}

/// `result[key]` for a result whose `to_dict()` is `dict`: the entry, or KeyError naming the keys.
pub(crate) fn item<'py>(dict: &Bound<'py, PyAny>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    let dict = dict.cast::<PyDict>()?;
    match dict.get_item(key)? {
        Some(v) => Ok(v),
        None => Err(key_error(key, &dict.keys().iter().map(|k| k.to_string()).collect::<Vec<_>>())),
    }
}

/// `result[key]` for a result class whose keys are its attributes `fields`: the attribute.
pub(crate) fn attribute_item<'py>(
    result: &Bound<'py, PyAny>,
    key: &str,
    fields: &[&str],
) -> PyResult<Bound<'py, PyAny>> {
    if fields.contains(&key) {
        result.getattr(key)
    } else {
        Err(key_error(key, &fields.iter().map(|f| f.to_string()).collect::<Vec<_>>()))
    }
}

/// `to_dict()` of a result class whose keys are its attributes `fields`: each attribute,
/// numpy arrays as nested lists.
pub(crate) fn attributes_dict<'py>(result: &Bound<'py, PyAny>, fields: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(result.py());
    for name in fields {
        let v = result.getattr(*name)?;
        if v.is_instance_of::<PyUntypedArray>() {
            d.set_item(name, v.call_method0("tolist")?)?;
        } else {
            d.set_item(name, v)?;
        }
    }
    Ok(d)
}

/// Longest string a `repr` shows whole; longer ones are cut (a guard's reason, a rule).
const REPR_STRING_CHARS: usize = 40;

/// One field in a result's `repr`: numbers, booleans and null as in JSON, strings (cut),
/// lists and dicts by their size only, so that a repr stays one short line.
pub(crate) fn repr_value(v: &Value) -> String {
    match v {
        Value::Array(a) => format!("[{} items]", a.len()),
        Value::Object(o) => format!("{{{} keys}}", o.len()),
        Value::String(s) if s.chars().count() > REPR_STRING_CHARS => {
            format!("{:?}", s.chars().take(REPR_STRING_CHARS).collect::<String>() + "…")
        }
        Value::Null => "None".to_string(),
        other => other.to_string(),
    }
}

/// Defines a result pyclass over a core value that derives `Serialize`: one read-only
/// attribute per listed field (plain Python types, as in the value's JSON form), `to_dict()`,
/// `__getitem__` and `__repr__` (every field, lists and dicts by their size). Optional: fields
/// kept beside the core value (`$rust($inner, extra: Type)`, e.g. the inputs its HTML report
/// needs) and further methods (`methods { … }`, in the same `#[pymethods]` block: pyo3 allows
/// one per class without its `multiple-pymethods` feature).
macro_rules! serde_result {
    (
        $(#[$doc:meta])*
        $py_name:literal, $rust:ident($inner:ty $(, $extra:ident: $extra_ty:ty)*) {
            $($(#[$fdoc:meta])* $field:ident),* $(,)?
        }
        $(methods { $($methods:tt)* })?
    ) => {
        $(#[$doc])*
        #[pyclass(module = "planecal", name = $py_name, frozen)]
        pub struct $rust {
            pub(crate) inner: $inner,
            $(pub(crate) $extra: $extra_ty,)*
        }

        #[pymethods]
        impl $rust {
            $(
                $(#[$fdoc])*
                #[getter]
                fn $field<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    $crate::results::to_plain(py, &self.inner.$field)
                }
            )*

            /// The result as plain Python types (dicts, lists, numbers, str, None), for JSON.
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                $crate::results::to_plain(py, &self.inner)
            }

            fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
                $crate::results::item(&self.to_dict(py)?, key)
            }

            fn __repr__(&self) -> PyResult<String> {
                let v = $crate::results::json_value(&self.inner)?;
                let names: &[&str] = &[$(stringify!($field)),*];
                let fields: Vec<String> = names.iter().map(|f| format!("{f}={}", $crate::results::repr_value(&v[*f]))).collect();
                Ok(format!("{}({})", $py_name, fields.join(", ")))
            }

            $($($methods)*)?
        }
    };
}
pub(crate) use serde_result;
