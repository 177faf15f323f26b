//! `rocs.simulate` and `rocs.Run`: one case at one speed, with its histories as NumPy arrays.

use crate::case::PyCase;
use crate::convert;
use crate::errors;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rocs::case::{CaseError, CaseTree};
use rocs::simulation::{self, SpeedSummary};

/// `tree` set to run at `speed_kmh` alone, as `rocs simulate --speed` sets it: validating it
/// then checks that the speed suits the time step (not too slow, not too fast).
pub fn at_speed(tree: &CaseTree, speed_kmh: f64) -> Result<CaseTree, CaseError> {
    let mut tree = tree.clone();
    tree.set(
        "simulation.speeds_kmh",
        toml::Value::Array(vec![toml::Value::Float(speed_kmh)]),
    )?;
    Ok(tree)
}

/// `case` (`None`: the reference case) validated for a run at `speed_kmh` [km/h].
fn case_at_speed(case: Option<PyRef<'_, PyCase>>, speed_kmh: f64) -> PyResult<rocs::case::Case> {
    let tree = match &case {
        Some(c) => c.tree.clone(),
        None => CaseTree::reference(),
    };
    drop(case);
    at_speed(&tree, speed_kmh)
        .and_then(|t| t.build())
        .map_err(errors::case)
}

/// One run: the statistics of the filtered contact force and every time history.
///
/// Arrays have one entry per time step (``time_steps + 1`` samples, ``t = 0`` first):
///
/// * ``time`` [s], ``position`` (contact point ``x = v t``) [m],
/// * ``contact_force`` (raw) [N], ``contact_force_filtered`` (low-pass, zero phase) [N],
/// * ``rail_displacement`` (rail at the contact point, from the unloaded rail) [m],
/// * ``panhead_displacement`` (in the rail's frame) [m].
///
/// ``stats`` holds the statistics of the evaluation window, with the keys of the CLI's
/// ``summary.json``; ``table`` the histories under the CSV column names, for
/// ``pandas.DataFrame(run.table)``.
#[pyclass(name = "Run", module = "rocs", frozen)]
pub struct PyRun {
    summary: SpeedSummary,
    window: (usize, usize),
    window_m: (f64, f64),
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    #[pyo3(get)]
    position: Py<PyArray1<f64>>,
    #[pyo3(get)]
    contact_force: Py<PyArray1<f64>>,
    #[pyo3(get)]
    contact_force_filtered: Py<PyArray1<f64>>,
    #[pyo3(get)]
    rail_displacement: Py<PyArray1<f64>>,
    #[pyo3(get)]
    panhead_displacement: Py<PyArray1<f64>>,
}

/// A read-only array: a `Run` is frozen, and `run.contact_force[:] = 0` changed `run.table`
/// but not `run.stats` (the Python audit of session 14).
fn array(py: Python<'_>, values: Vec<f64>) -> PyResult<Py<PyArray1<f64>>> {
    let a = PyArray1::from_vec(py, values);
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a.unbind())
}

#[pymethods]
impl PyRun {
    /// Statistics of the filtered contact force in the evaluation window: ``speed_kmh``,
    /// ``mean_N``, ``std_N``, ``max_N``, ``min_N``, ``stat_max_N`` (Fm + 3σ), ``stat_min_N``
    /// (Fm − 3σ), ``contact_loss_pct``, ``samples``, ``max_support_uplift_m`` (``None`` when no
    /// support is in the window) and ``time_steps`` — the keys of ``summary.json``.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_python(py, &self.summary)
    }

    /// Train speed [km/h].
    #[getter]
    fn speed_kmh(&self) -> f64 {
        self.summary.speed_kmh
    }

    /// Number of time steps.
    #[getter]
    fn time_steps(&self) -> usize {
        self.summary.time_steps
    }

    /// Sample range ``(start, stop)`` of the evaluation window: ``run.time[start:stop]``.
    #[getter]
    fn window(&self) -> (usize, usize) {
        self.window
    }

    /// Evaluation window ``(start, end)`` along the line [m].
    #[getter]
    fn window_m(&self) -> (f64, f64) {
        self.window_m
    }

    /// The histories as ``{column: array}`` with the CSV's column names (``time_s``,
    /// ``position_m``, ``contact_force_raw_N``, ``contact_force_filtered_N``,
    /// ``rail_displacement_at_contact_m``, ``panhead_displacement_m``).
    #[getter]
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time_s", &self.time)?;
        d.set_item("position_m", &self.position)?;
        d.set_item("contact_force_raw_N", &self.contact_force)?;
        d.set_item("contact_force_filtered_N", &self.contact_force_filtered)?;
        d.set_item("rail_displacement_at_contact_m", &self.rail_displacement)?;
        d.set_item("panhead_displacement_m", &self.panhead_displacement)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let s = &self.summary.statistics;
        format!(
            "<rocs.Run at {} km/h: mean {:.2} N, σ {:.2} N, max {:.2} N, min {:.2} N, {} steps>",
            self.summary.speed_kmh, s.mean, s.std, s.max, s.min, self.summary.time_steps
        )
    }
}

/// simulate(case, speed_kmh) -> Run
///
/// Simulates ``case`` (a :class:`rocs.Case`; ``None``: the reference case) at ``speed_kmh``
/// [km/h], exactly as ``rocs simulate --speed`` does. The GIL is released while the simulation
/// runs, so other Python threads keep running; Ctrl-C stops the run within
/// milliseconds (``KeyboardInterrupt``).
///
/// Raises :class:`rocs.CaseError` when the speed does not suit the case (too slow or too fast
/// for the time step) and :class:`rocs.SimulationError` on a numerical blow-up.
#[pyfunction]
#[pyo3(signature = (case, speed_kmh))]
pub fn simulate(
    py: Python<'_>,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'_, PyCase>>,
    #[pyo3(from_py_with = crate::convert::speed_kmh)] speed_kmh: f64,
) -> PyResult<PyRun> {
    let case = case_at_speed(case, speed_kmh)?;
    let window_m = case.evaluation_window();
    // On a worker thread that the solver's cancel hook stops: a Ctrl-C is a
    // KeyboardInterrupt within a few milliseconds, not when a long run ends.
    let run = crate::batch::interruptible(
        py,
        || Ok(()),
        |cancel| simulation::run_cancellable(&case, speed_kmh, cancel),
    )?
    .map_err(|e| errors::simulation(speed_kmh, e))?;
    let h = run.history;
    Ok(PyRun {
        summary: run.summary,
        window: (run.window.start, run.window.end),
        window_m,
        time: array(py, h.time)?,
        position: array(py, h.position)?,
        contact_force: array(py, h.contact_force)?,
        contact_force_filtered: array(py, run.filtered_force)?,
        rail_displacement: array(py, h.rail_displacement)?,
        panhead_displacement: array(py, h.panhead_displacement)?,
    })
}

/// check_discretisation(case, speed_kmh) -> dict
///
/// How far the statistics of ``case`` (a :class:`rocs.Case`; ``None``: the reference case) at
/// ``speed_kmh`` [km/h] are from converged, exactly as ``rocs simulate --check-discretisation``:
/// the run as given, with half its time step and with twice its elements per span (about five
/// runs). Returns the ``discretisation_check`` entry of ``summary.json`` as a dict —
/// ``time_step_s``, ``elements_per_span``, ``element_passing_frequency_hz``, per statistic its
/// ``value`` [N], ``half_time_step``, ``double_elements`` and Richardson ``estimated_error``
/// [N] and ``estimated_error_pct`` — plus ``advice``, the sentence the command line prints
/// (converged within 0.5 %, or what to change). The GIL is released while it runs; Ctrl-C
/// stops it within milliseconds, in whichever of its runs it is (``KeyboardInterrupt``).
///
/// Raises :class:`rocs.CaseError` when the speed does not suit the case and
/// :class:`rocs.SimulationError` on a numerical blow-up.
#[pyfunction]
#[pyo3(signature = (case, speed_kmh))]
pub fn check_discretisation<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'_, PyCase>>,
    #[pyo3(from_py_with = crate::convert::speed_kmh)] speed_kmh: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let case = case_at_speed(case, speed_kmh)?;
    // As in `simulate`: on a worker thread that the solver's cancel hook stops.
    let check = crate::batch::interruptible(
        py,
        || Ok(()),
        |cancel| simulation::check_discretisation_cancellable(&case, speed_kmh, cancel),
    )?
    .map_err(|e| match e {
        // A finer case past a size limit: bad input, raised before any run.
        simulation::SimulationError::Case(c) => errors::case(*c),
        e => errors::simulation(speed_kmh, e),
    })?;
    let out = crate::convert::to_python(py, &check)?;
    out.set_item("advice", check.advice())?;
    Ok(out)
}
