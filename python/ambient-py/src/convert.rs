//! Between Python values and the crates' plain types: numpy arrays checked for dtype
//! and shape (naming the argument), keyword arguments into typed configs, and the
//! crates' errors into Python exceptions with the CLI's one-line messages.

use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::de::DeserializeOwned;
use serde::Serialize;

pyo3::create_exception!(
    _ambient,
    AmbientError,
    pyo3::exceptions::PyException,
    "An ambient file, scene, dataset or checkpoint error; the message names the file, field and value."
);

/// Raises [`AmbientError`] with `e`'s message on one line (as the CLI prints it).
pub fn ambient_err(e: impl std::fmt::Display) -> PyErr {
    AmbientError::new_err(ambient_scenes::io::one_line(&e.to_string()))
}

/// `ValueError(message)`.
pub fn value_err(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A real-valued array argument as f64, row-major, with its shape.
pub struct Floats {
    pub data: Vec<f64>,
    pub shape: Vec<usize>,
}

impl Floats {
    /// Rows of a 2-D array (or the single row of a 1-D one).
    pub fn rows(&self) -> usize {
        match self.shape.len() {
            1 => 1,
            _ => self.shape[0],
        }
    }

    /// Row `i` when the last axis has `cols` values.
    pub fn row(&self, i: usize, cols: usize) -> &[f64] {
        &self.data[i * cols..(i + 1) * cols]
    }
}

/// Reads `obj` (any array-like of real numbers) as an f64 array, naming `arg` when its
/// dtype is not real (bool, int, uint or float are accepted; strings, objects and
/// complex numbers are not).
pub fn floats(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Floats> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj,)).map_err(|e| {
        PyTypeError::new_err(format!("{arg}: not convertible to a numpy array ({e})"))
    })?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !"biuf".contains(kind.as_str()) || kind.is_empty() {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(PyTypeError::new_err(format!(
            "{arg}: dtype {dtype} is not a real number type (expected float64, float32 or an integer type)"
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let arr = np
        .call_method("ascontiguousarray", (arr,), Some(&kwargs))?
        .downcast_into::<PyArrayDyn<f64>>()
        .map_err(|e| PyTypeError::new_err(format!("{arg}: {e}")))?;
    let ro = arr.readonly();
    let shape = ro.shape().to_vec();
    let data = ro.as_slice()?.to_vec();
    Ok(Floats { data, shape })
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `obj` as one configuration of `dof` values (shape `(dof,)`), finite.
pub fn vector(obj: &Bound<'_, PyAny>, arg: &str, dof: usize, unit: &str) -> PyResult<Vec<f64>> {
    let f = floats(obj, arg)?;
    if f.shape != [dof] {
        return Err(value_err(format!(
            "{arg}: shape {} but expected ({dof},) values ({unit})",
            shape_str(&f.shape)
        )));
    }
    finite(&f.data, arg)?;
    Ok(f.data)
}

/// `obj` as a batch of configurations, shape `(N, dof)` (or `(dof,)`, read as N = 1).
/// Non-finite values are allowed: per-row answers say what they mean.
pub fn batch(obj: &Bound<'_, PyAny>, arg: &str, dof: usize, unit: &str) -> PyResult<Floats> {
    let f = floats(obj, arg)?;
    let ok = match f.shape.as_slice() {
        [d] => *d == dof,
        [_, d] => *d == dof,
        _ => false,
    };
    if !ok {
        return Err(value_err(format!(
            "{arg}: shape {} but expected (N, {dof}) or ({dof},) values ({unit})",
            shape_str(&f.shape)
        )));
    }
    Ok(f)
}

/// `obj` as a plan of `H ≥ 2` waypoints of `dof` values, shape `(H, dof)`.
pub fn plan(obj: &Bound<'_, PyAny>, arg: &str, dof: usize) -> PyResult<Floats> {
    let f = floats(obj, arg)?;
    match f.shape.as_slice() {
        [h, d] if *d == dof && *h >= 2 => Ok(f),
        _ => Err(value_err(format!(
            "{arg}: shape {} but a plan is (H, {dof}) with H >= 2 waypoints",
            shape_str(&f.shape)
        ))),
    }
}

/// Errors when any value is NaN or infinite, naming `arg` and the first index.
pub fn finite(v: &[f64], arg: &str) -> PyResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(value_err(format!("{arg}[{i}] = {}: not finite", v[i]))),
    }
}

/// A new numpy array of `shape` holding `data` (row-major).
pub fn array<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let a = numpy::ndarray::ArrayD::from_shape_vec(numpy::ndarray::IxDyn(shape), data)
        .map_err(|e| value_err(format!("internal: {e}")))?;
    Ok(a.into_pyarray(py))
}

/// A 1-D numpy array.
pub fn array1<'py, T: numpy::Element>(py: Python<'py>, data: Vec<T>) -> Bound<'py, PyArray1<T>> {
    data.into_pyarray(py)
}

/// A typed config from keyword arguments: the defaults of `T` with the given fields
/// replaced (nested configs as dicts), read by serde so that an unknown or mistyped
/// field is named in the error (`planner config field `range`: …`).
pub fn config<T: Serialize + DeserializeOwned>(
    base: T,
    kwargs: Option<&Bound<'_, PyDict>>,
    what: &str,
) -> PyResult<T> {
    let Some(kwargs) = kwargs.filter(|k| !k.is_empty()) else {
        return Ok(base);
    };
    let py = kwargs.py();
    let text: String = py
        .import("json")?
        .call_method1("dumps", (kwargs,))
        .map_err(|e| PyTypeError::new_err(format!("{what}: {e}")))?
        .extract()?;
    let given: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| value_err(format!("{what}: {e}")))?;
    let mut value = serde_json::to_value(&base).map_err(|e| value_err(e.to_string()))?;
    merge(&mut value, given);
    let text = value.to_string();
    let de = &mut serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        value_err(format!("{what} field `{path}`: {}", e.into_inner()))
    })
}

/// Overwrites `base` with `given`, recursing into objects present in both.
fn merge(base: &mut serde_json::Value, given: serde_json::Value) {
    match (base, given) {
        (serde_json::Value::Object(b), serde_json::Value::Object(g)) => {
            for (k, v) in g {
                match b.get_mut(&k) {
                    Some(slot) if slot.is_object() && v.is_object() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, g) => *b = g,
    }
}

/// A serialisable value as a Python object (dicts, lists, floats …), through JSON.
pub fn to_py<T: Serialize>(py: Python<'_>, value: &T) -> PyResult<PyObject> {
    let text = serde_json::to_string(value).map_err(|e| value_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

#[cfg(test)]
mod tests {
    use super::merge;

    #[test]
    fn merge_replaces_leaves_and_recurses_into_objects() {
        let mut base = serde_json::json!({"a": 1, "b": {"c": 2, "d": 3}});
        merge(&mut base, serde_json::json!({"b": {"c": 5}, "e": 7}));
        assert_eq!(
            base,
            serde_json::json!({"a": 1, "b": {"c": 5, "d": 3}, "e": 7})
        );
    }
}
