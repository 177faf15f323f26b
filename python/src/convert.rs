//! Conversions between Python objects and the library's TOML and JSON values. Nothing here
//! computes: a value crosses the boundary unchanged (an `f64` stays the same `f64`).

use crate::errors;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// Deepest nesting of lists and dicts in a case value (the case format's deepest is a list of
/// tables of lists, 3). Deeper values are refused, not recursed into: a self-referential list
/// overflowed the stack (a segmentation fault).
const MAX_DEPTH: usize = 16;

/// A Python value as the TOML value `CaseTree::set_path` takes at `path` (the same as a `--set`
/// value); `path` names the field in errors.
pub fn to_toml(value: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    to_toml_at(value, path, 0)
}

/// `str(value)`, or a placeholder when Python refuses (an int of more than 4300 digits).
pub fn shown(value: &Bound<'_, PyAny>) -> String {
    value
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "(a number too long to print)".into())
}

fn to_toml_at(value: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<toml::Value> {
    if depth > MAX_DEPTH {
        return Err(errors::CaseError::new_err(format!(
            "`{path}`: a value nested more than {MAX_DEPTH} lists or dicts deep (is it \
self-referential?); a case value is at most a list of tables of lists"
        )));
    }
    // A NumPy complex, timedelta or datetime converts to a number through `tolist()` or
    // `__float__` (a timedelta64(180000) set 180000.0, the Python audit of session 14).
    if let Some(kind) = numpy_kind(value) {
        if matches!(kind.as_str(), "c" | "m" | "M" | "V") {
            return Err(PyTypeError::new_err(format!(
                "`{path}` = {}: cannot use a NumPy value of kind {kind:?} ({}) in a case \
(expected a real number, string, bool, list or dict)",
                shown(value),
                value.get_type().name()?
            )));
        }
    }
    // bool before int: Python's bool is an int.
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return value.extract().map(toml::Value::Integer).map_err(|_| {
            errors::CaseError::new_err(format!(
                "`{path}` = {}: an integer must be in -2^63..=2^63-1 (write a float, e.g. 1e21, \
for a real value)",
                shown(value)
            ))
        });
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(mapping) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in mapping.iter() {
            let k = k.extract::<String>()?;
            let v = to_toml_at(&v, &format!("{path}.{k}"), depth + 1)?;
            table.insert(k, v);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, item)| to_toml_at(&item?, &format!("{path}[{i}]"), depth + 1))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    // NumPy scalars and arrays: integers by `__index__`, reals by `__float__`, arrays by
    // `tolist()`.
    if value.hasattr("tolist")? {
        let plain = value.call_method0("tolist")?;
        if !plain.is(value) {
            return to_toml_at(&plain, path, depth + 1);
        }
    }
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(PyTypeError::new_err(format!(
        "`{path}`: cannot use a value of type {} in a case (expected a number, string, bool, \
list or dict)",
        value.get_type().name()?
    )))
}

/// The NumPy kind (`value.dtype.kind`: "f", "i", "c", "m", …) of a NumPy scalar or array,
/// `None` for anything else.
fn numpy_kind(value: &Bound<'_, PyAny>) -> Option<String> {
    value
        .getattr("dtype")
        .and_then(|d| d.getattr("kind"))
        .and_then(|k| k.extract::<String>())
        .ok()
}

/// Whether `value` is a Python or NumPy bool (an int to Python, but never a number here).
fn is_bool(value: &Bound<'_, PyAny>) -> bool {
    value.is_instance_of::<PyBool>()
        || value
            .get_type()
            .name()
            .is_ok_and(|n| n == "bool_" || n == "bool")
}

/// A `TypeError` naming `name` for a Python or NumPy bool, which Python and NumPy take as 1
/// or 0 wherever a number is asked.
pub fn refuse_bool(value: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
    if is_bool(value) {
        return Err(PyTypeError::new_err(format!(
            "{name} = {}: expected a number, not a bool",
            shown(value)
        )));
    }
    Ok(())
}

/// The real number argument `name`: any int, float or NumPy scalar, but not a bool
/// (`speed_kmh=True` ran at 1 km/h).
pub fn real(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    refuse_bool(value, name)?;
    // A NumPy scalar converts through `__float__` whatever its kind: a complex lost its
    // imaginary part (with only a warning) and a timedelta became its count of units (the
    // Python audit of session 14). Only integer and floating kinds are numbers here.
    if let Some(kind) = numpy_kind(value) {
        if !matches!(kind.as_str(), "f" | "i" | "u") {
            return Err(PyTypeError::new_err(format!(
                "{name} = {}: expected a real number, got {} (NumPy kind {kind:?})",
                shown(value),
                type_name(value)
            )));
        }
    }
    value.extract().map_err(|_| {
        if value.hasattr("__index__").unwrap_or(false) {
            PyValueError::new_err(format!(
                "{name} = {}: out of the range of a float (about ±1.8e308)",
                shown(value)
            ))
        } else {
            PyTypeError::new_err(format!(
                "{name}: expected a number, got {}",
                type_name(value)
            ))
        }
    })
}

/// A list of real numbers (`None` stays `None`), each as [`real`].
pub fn reals(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<f64>>> {
    if value.is_none() {
        return Ok(None);
    }
    if value.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a list of numbers, got a string"
        )));
    }
    value
        .try_iter()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a list of numbers")))?
        .enumerate()
        .map(|(i, v)| real(&v?, &format!("{name}[{i}]")))
        .collect::<PyResult<Vec<_>>>()
        .map(Some)
}

/// The count argument `name` (`None` stays `None`) in `lo..=hi`: a `ValueError` naming the
/// argument, the value and the range for a negative or huge int (it was an `OverflowError`
/// without any of them), a `TypeError` for a bool or a non-integer.
pub fn count(value: &Bound<'_, PyAny>, name: &str, lo: u64, hi: u64) -> PyResult<Option<u64>> {
    if value.is_none() {
        return Ok(None);
    }
    if is_bool(value) || !value.hasattr("__index__")? {
        return Err(PyTypeError::new_err(format!(
            "{name} = {}: expected an integer, got {}",
            shown(value),
            type_name(value)
        )));
    }
    match value.extract::<u64>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(Some(n)),
        _ => {
            let hi = if hi == u64::MAX {
                "2^64-1".to_string()
            } else {
                hi.to_string()
            };
            Err(PyValueError::new_err(format!(
                "{name} = {}: must be an integer in {lo}..={hi}",
                shown(value)
            )))
        }
    }
}

/// The name of `value`'s type, for messages.
fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or("?".into(), |n| n.to_string())
}

/// A TOML value as a Python object (tables become dicts, arrays lists).
pub fn from_toml<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_toml(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, from_toml(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A JSON value as a Python object: objects become dicts, arrays lists, integers ints.
pub fn from_json<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        serde_json::Value::Null => py.None().into_bound(py),
        serde_json::Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        serde_json::Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64()
                    .expect("a JSON number is an integer or a float")
                    .into_pyobject(py)?
                    .into_any()
            }
        }
        serde_json::Value::String(s) => s.into_pyobject(py)?.into_any(),
        serde_json::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_json(py, item)?)?;
            }
            list.into_any()
        }
        serde_json::Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, from_json(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// Any serialisable library result as plain Python objects.
pub fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_value(value)
        .map_err(|e| PyTypeError::new_err(format!("cannot convert a result: {e}")))?;
    from_json(py, &json)
}

/// Largest `threads`, as the command line's `--threads`.
pub const MAX_THREADS: u64 = 1024;

// Argument extractors (`#[pyo3(from_py_with = ...)]`), each naming its argument.

/// `speed_kmh` [km/h].
pub fn speed_kmh(value: &Bound<'_, PyAny>) -> PyResult<f64> {
    real(value, "speed_kmh")
}

/// `speeds_kmh` [km/h].
pub fn speeds_kmh(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    reals(value, "speeds_kmh")
}

/// `conf_level` (PyO3's own `f64` took `True` as 1.0).
pub fn conf_level(value: &Bound<'_, PyAny>) -> PyResult<f64> {
    real(value, "conf_level")
}

/// `weights`: a list of numbers or `None`.
pub fn weights(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    reals(value, "weights")
}

/// `threads`: 1 to [`MAX_THREADS`] (a million threads took half a minute to fail).
pub fn threads(value: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    Ok(count(value, "threads", 1, MAX_THREADS)?.map(|n| n as usize))
}

macro_rules! non_negative_counts {
    ($($name:ident: $t:ty),*) => {$(
        #[doc = concat!("`", stringify!($name), "`: a non-negative integer (the library checks its range).")]
        #[allow(clippy::unnecessary_cast)] // `seed` is a u64 already
        pub fn $name(value: &Bound<'_, PyAny>) -> PyResult<$t> {
            count(value, stringify!($name), 0, u64::MAX)?
                .map(|n| n as $t)
                .ok_or_else(|| {
                    PyTypeError::new_err(concat!(stringify!($name), ": expected an integer, got None"))
                })
        }
    )*};
}
non_negative_counts!(steps: usize, samples: usize, resamples: usize, budget: usize, seed: u64);

/// `initial`: a non-negative integer or `None`.
pub fn initial(value: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    Ok(count(value, "initial", 0, u64::MAX)?.map(|n| n as usize))
}

/// `scramble`: a seed (a non-negative integer) or `None`.
pub fn scramble(value: &Bound<'_, PyAny>) -> PyResult<Option<u64>> {
    count(value, "scramble", 0, u64::MAX)
}

/// The argument `name` as a `T`, `expected` in words ("a str"): PyO3's own message named
/// neither the argument nor its value ("'int' object is not an instance of 'str'").
pub fn typed<'py, T>(value: &Bound<'py, PyAny>, name: &str, expected: &str) -> PyResult<T>
where
    T: for<'a> FromPyObject<'a, 'py>,
{
    value.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} = {}: expected {expected}, got {}",
            repr(value),
            type_name(value)
        ))
    })
}

/// `repr(value)`, or [`shown`] when Python refuses.
pub fn repr(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map_or_else(|_| shown(value), |r| r.to_string())
}

/// The list of strings `name` (`None` stays `None`), an item named by its position. A string
/// is refused, not taken as a list of one-letter names.
pub fn texts(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<String>>> {
    if value.is_none() {
        return Ok(None);
    }
    let not_a_list = || {
        PyTypeError::new_err(format!(
            "{name} = {}: expected a list of str, got {}",
            repr(value),
            type_name(value)
        ))
    };
    if value.is_instance_of::<PyString>() {
        return Err(not_a_list());
    }
    value
        .try_iter()
        .map_err(|_| not_a_list())?
        .enumerate()
        .map(|(i, v)| typed(&v?, &format!("{name}[{i}]"), "a str"))
        .collect::<PyResult<Vec<_>>>()
        .map(Some)
}

/// Extractors of arguments that PyO3 would convert itself, each naming its argument.
macro_rules! typed_arguments {
    ($($name:ident: $t:ty = $expected:literal),* $(,)?) => {$(
        #[doc = concat!("`", stringify!($name), "`: ", $expected, ".")]
        pub fn $name<'py>(value: &Bound<'py, PyAny>) -> PyResult<$t> {
            typed(value, stringify!($name), $expected)
        }
    )*};
}
typed_arguments!(
    case: Option<PyRef<'py, crate::case::PyCase>> = "a rocs.Case or None",
    problem: Bound<'py, PyDict> = "a dict (a SALib problem)",
    values: Bound<'py, PyDict> = "a dict {path: value}",
    path: String = "a str (a dotted case path)",
    text: String = "a str (TOML text)",
    source_name: String = "a str",
    method: String = "a str",
    objective: String = "a str",
    joint: bool = "a bool",
    second_order: bool = "a bool",
);

/// `path` of a file: a str or os.PathLike (PyO3's message did not name the argument).
pub fn file_path(value: &Bound<'_, PyAny>) -> PyResult<std::path::PathBuf> {
    typed(value, "path", "a str or os.PathLike")
}

/// `paths`: a list of case paths or labels, or `None`.
pub fn paths(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<String>>> {
    texts(value, "paths")
}

/// `outputs`: a list of statistic names, or `None`.
pub fn outputs(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<String>>> {
    texts(value, "outputs")
}
