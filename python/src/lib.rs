//! The Python extension module `rocs._rocs`, re-exported by the package `rocs`.
//!
//! A thin layer over the `rocs` library: it converts Python values to the library's types and
//! back and runs the library's functions with the GIL released. It computes nothing itself.

mod batch;
mod case;
mod convert;
mod errors;
mod run;
mod study;

use pyo3::prelude::*;
use rocs::simulation::Quantity;

#[pymodule]
fn _rocs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // Load NumPy's array API now: loaded lazily by the first array a run returns, it runs
    // Python code, and a Ctrl-C pending then made that load fail, a panic (the Python audit of
    // session 14).
    let _ = numpy::PyArray1::<f64>::zeros(py, 0, false);
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "STATISTICS",
        Quantity::ALL
            .iter()
            .map(Quantity::column)
            .collect::<Vec<_>>(),
    )?;
    m.add("PAPER13", rocs::study::space::PAPER13.to_vec())?;
    m.add("CaseError", py.get_type::<errors::CaseError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add("StudyError", py.get_type::<errors::StudyError>())?;
    m.add_class::<case::PyCase>()?;
    m.add_class::<run::PyRun>()?;
    m.add_function(wrap_pyfunction!(run::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run::check_discretisation, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(batch::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(batch::salib_problem, m)?)?;
    m.add_class::<study::PyStudyResult>()?;
    m.add_function(wrap_pyfunction!(study::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(study::sobol, m)?)?;
    m.add_function(wrap_pyfunction!(study::optimise, m)?)?;
    Ok(())
}
