//! `rocs.Case`: a case tree (the reference case with changes merged in) and its validated form.

use crate::convert;
use crate::errors;
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rocs::case::{Case, CaseError, CaseTree};

/// A simulation case: the embedded reference case (Chen et al. 2023) with your changes.
///
/// Values are addressed by the dotted paths of the case file, exactly as ``rocs simulate
/// --set`` takes them: ``"rail.bending_stiffness"`` [N m²], ``"pantograph.masses[0]"`` [kg],
/// ``"simulation.time_step"`` [s]. Every value is in SI units; ``rocs.Case.reference().to_toml()``
/// (or ``rocs case`` on the command line) prints the reference case with each key's unit and
/// meaning. A case is validated whenever it changes: an invalid value raises
/// :class:`rocs.CaseError` naming the field, the value and the allowed range, and leaves the case
/// unchanged.
///
/// Examples::
///
///     case = rocs.Case.reference()
///     case.set("rail.bending_stiffness", 1.89e5)   # or case["rail.bending_stiffness"] = 1.89e5
///     case["pantograph.masses[0]"]                  # -> 10.31
///     case.update({"line.n_spans": 12, "evaluation.first_span": 3, "evaluation.last_span": 9})
#[pyclass(name = "Case", module = "rocs")]
#[derive(Clone)]
pub struct PyCase {
    pub tree: CaseTree,
    pub case: Case,
}

impl PyCase {
    pub fn from_tree(tree: CaseTree) -> PyResult<Self> {
        let case = tree.build().map_err(errors::case)?;
        Ok(PyCase { tree, case })
    }
}

/// `repr(value)`, as the value appears in a call.
fn shown(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map_or_else(|_| convert::shown(value), |r| r.to_string())
}

/// An error of `CaseTree::set_path` from `call` (`Case.set("rail.foo", 1.0)`): the library
/// names the source of an override `--set`, the command line's option, which means nothing
/// from Python.
fn set_error(err: CaseError, call: &str) -> PyErr {
    errors::case(match err {
        CaseError::UnknownKey {
            source_name,
            key,
            allowed,
        } if source_name == "--set" => CaseError::UnknownKey {
            source_name: call.to_string(),
            key,
            allowed,
        },
        e => e,
    })
}

#[pymethods]
impl PyCase {
    /// Case.reference() -> Case
    ///
    /// The reference case ``chen2023`` (the paper's line, rail and pantograph).
    #[staticmethod]
    fn reference() -> Self {
        let case = Case::reference();
        PyCase {
            tree: case.tree().clone(),
            case,
        }
    }

    /// Case.from_toml(text, source_name="<string>") -> Case
    ///
    /// A case from TOML text (a full case file or only the keys that differ from the reference
    /// case). ``source_name`` names the text in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source_name = "<string>".into()))]
    #[pyo3(text_signature = "(text, source_name=\"<string>\")")]
    fn from_toml(
        #[pyo3(from_py_with = crate::convert::text)] text: String,
        #[pyo3(from_py_with = crate::convert::source_name)] source_name: String,
    ) -> PyResult<Self> {
        let mut tree = CaseTree::reference();
        tree.merge_toml(&text, &source_name).map_err(errors::case)?;
        Self::from_tree(tree)
    }

    /// Case.from_file(path) -> Case
    ///
    /// A case from a TOML file (``str`` or ``os.PathLike``), merged onto the reference case like
    /// ``rocs simulate --case FILE``.
    #[staticmethod]
    fn from_file(
        #[pyo3(from_py_with = crate::convert::file_path)] path: std::path::PathBuf,
    ) -> PyResult<Self> {
        Self::from_tree(CaseTree::from_file(&path).map_err(errors::case)?)
    }

    /// set(path, value) -> None
    ///
    /// Sets the value at a dotted path (``"rail.bending_stiffness"``, ``"pantograph.masses[0]"``,
    /// ``"simulation.speeds_kmh"``) in the key's SI unit, like ``--set path=value``. Integers are
    /// accepted for real fields. Raises :class:`rocs.CaseError` (and leaves the case unchanged)
    /// for an unknown key, a wrong type or a value out of range.
    fn set(
        &mut self,
        #[pyo3(from_py_with = crate::convert::path)] path: String,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let call = format!("Case.set({path:?}, {})", shown(value));
        let value = convert::to_toml(value, &path)?;
        let mut tree = self.tree.clone();
        tree.set_path(&path, value)
            .map_err(|e| set_error(e, &call))?;
        *self = Self::from_tree(tree)?;
        Ok(())
    }

    /// update(values) -> None
    ///
    /// Sets several values at once, ``{path: value}``, validating only the result (for changes
    /// that are valid only together, such as ``supports.model = "explicit"`` with its
    /// ``supports.stiffness`` and ``supports.mass``). All or nothing.
    fn update(
        &mut self,
        #[pyo3(from_py_with = crate::convert::values)] values: Bound<'_, PyDict>,
    ) -> PyResult<()> {
        let mut tree = self.tree.clone();
        for (path, value) in values.iter() {
            let path: String = convert::typed(&path, "values key", "a str (a dotted case path)")?;
            let call = format!("Case.update({{{path:?}: {}}})", shown(&value));
            tree.set_path(&path, convert::to_toml(&value, &path)?)
                .map_err(|e| set_error(e, &call))?;
        }
        *self = Self::from_tree(tree)?;
        Ok(())
    }

    /// copy() -> Case
    ///
    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// to_toml() -> str
    ///
    /// The effective case as TOML (every key; ``Case.from_toml`` reads it back unchanged).
    fn to_toml(&self) -> String {
        self.tree.to_toml_string()
    }

    /// to_dict() -> dict
    ///
    /// The effective case as nested dicts and lists (as echoed in ``summary.json``).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::from_json(py, &self.tree.to_json())
    }

    /// Case name.
    #[getter]
    fn name(&self) -> &str {
        &self.case.name
    }

    /// The case's speeds ``simulation.speeds_kmh`` [km/h].
    #[getter]
    fn speeds_kmh(&self) -> Vec<f64> {
        self.case.simulation.speeds_kmh.clone()
    }

    /// Evaluation window ``(start, end)`` along the line [m].
    #[getter]
    fn evaluation_window_m(&self) -> (f64, f64) {
        self.case.evaluation_window()
    }

    fn __getitem__<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::path)] path: String,
    ) -> PyResult<Bound<'py, PyAny>> {
        match self.tree.get(&path) {
            Some(v) => convert::from_toml(py, v),
            None => Err(PyKeyError::new_err(format!(
                "`{path}` is not a key of the case (see Case.reference().to_toml())"
            ))),
        }
    }

    fn __setitem__(
        &mut self,
        #[pyo3(from_py_with = crate::convert::path)] path: String,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        self.set(path, value)
    }

    fn __contains__(&self, #[pyo3(from_py_with = crate::convert::path)] path: String) -> bool {
        self.tree.get(&path).is_some()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyCase>()
            .is_ok_and(|o| o.borrow().tree == self.tree)
    }

    fn __repr__(&self) -> String {
        let (a, b) = self.case.evaluation_window();
        format!(
            "<rocs.Case `{}`: {} spans × {} m, Δt = {}, window [{a}, {b}) m>",
            self.case.name,
            self.case.line.n_spans,
            self.case.line.span_length,
            self.case.simulation.time_step
        )
    }

    /// Pickling (for multiprocessing): the case travels as its TOML text.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let from_toml = py.get_type::<PyCase>().getattr("from_toml")?;
        let text = slf.borrow().to_toml();
        Ok((from_toml, PyTuple::new(py, [text])?))
    }
}
