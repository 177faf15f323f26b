//! Many runs in parallel: `rocs.simulate_many` and `rocs.evaluate` (the SALib model function).
//!
//! The runs go to a rayon pool on a worker thread while the calling thread, with the GIL
//! released, waits on a channel and wakes every 50 ms to let Python handle signals: Ctrl-C
//! raises `KeyboardInterrupt` within a run's time, the workers finish the runs they are in and
//! start no other.

use crate::case::PyCase;
use crate::errors;
use crate::run::at_speed;
use numpy::{PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::panic::PanicException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rayon::prelude::*;
use rocs::case::{Case, CaseError, CaseTree};
use rocs::simulation::Quantity;
use rocs::simulation::{self, SpeedSummary};
use rocs::study::space::PAPER13;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;

/// How often the waiting thread lets Python handle signals.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `job(0..n)` on `threads` workers (all cores when `None`) with the GIL released,
/// returning the results in job order. A Python exception raised by a signal handler (Ctrl-C)
/// or by `progress(done, total)` (called from this thread as jobs finish) stops the batch: no
/// new job starts, and the exception is returned once the running ones end.
pub fn run_parallel<T, F>(
    py: Python<'_>,
    n: usize,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    job: F,
) -> PyResult<Vec<T>>
where
    T: Send,
    F: Fn(usize) -> T + Sync,
{
    run_parallel_groups(py, n, 1, threads, progress, |jobs| jobs.map(&job).collect())
}

/// [`run_parallel`] with the jobs handed out `group` at a time: `jobs(range)` returns one
/// result per job of `range` (so that a group can run in lock-step,
/// [`simulation::run_many`]); progress still counts jobs.
pub fn run_parallel_groups<T, F>(
    py: Python<'_>,
    n: usize,
    group: usize,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
    jobs: F,
) -> PyResult<Vec<T>>
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> Vec<T> + Sync,
{
    let pool = pool(threads)?;
    let done = AtomicUsize::new(0);
    let mut reported = usize::MAX;
    let report = || match progress {
        Some(callback) => {
            let now = done.load(Ordering::Relaxed);
            if now != reported {
                reported = now;
                callback.call1((now, n))?;
            }
            Ok(())
        }
        None => Ok(()),
    };
    let out: Vec<Option<Vec<T>>> = interruptible(py, report, |cancel| {
        pool.install(|| {
            (0..n.div_ceil(group))
                .into_par_iter()
                .map(|g| {
                    let range = g * group..((g + 1) * group).min(n);
                    (!cancel.load(Ordering::Relaxed)).then(|| {
                        let r = jobs(range.clone());
                        done.fetch_add(range.len(), Ordering::Relaxed);
                        r
                    })
                })
                .collect()
        })
    })?;
    Ok(out
        .into_iter()
        .flat_map(|r| r.expect("no job is skipped without a cancel"))
        .collect())
}

/// A rayon pool of `threads` workers (all cores when `None`), for the calls that take a
/// `threads` argument: work `install`ed in it runs its parallel loops there.
pub fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    // `threads` comes from `convert::threads`, which checked it against 1..=MAX_THREADS.
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| {
            PyValueError::new_err(format!(
                "cannot start {} threads: {e}",
                threads.map_or("all cores'".into(), |n| n.to_string())
            ))
        })
}

/// Runs `work(cancel)` on a worker thread while this thread, with the GIL released, waits for
/// it and wakes every [`SIGNAL_POLL`] to let Python handle signals, then calls `poll` (with
/// the GIL). An exception from either (Ctrl-C's `KeyboardInterrupt`) sets `cancel`, for `work`
/// to stop at its next check, and is returned once `work` has returned.
pub fn interruptible<T, W>(
    py: Python<'_>,
    mut poll: impl FnMut() -> PyResult<()>,
    work: W,
) -> PyResult<T>
where
    T: Send,
    W: FnOnce(&AtomicBool) -> T + Send,
{
    let cancel = AtomicBool::new(false);
    let (done_tx, done_rx) = mpsc::channel::<()>();
    // Shared with the GIL-free closure below, which must be `Send`.
    let done_rx = Mutex::new(done_rx);
    std::thread::scope(|scope| {
        let worker = scope.spawn({
            let cancel = &cancel;
            move || {
                let out = work(cancel);
                let _ = done_tx.send(());
                out
            }
        });
        loop {
            // A worker that panicked dropped its sender: disconnected, finished.
            let finished = matches!(
                py.detach(|| done_rx
                    .lock()
                    .expect("channel lock")
                    .recv_timeout(SIGNAL_POLL)),
                Ok(()) | Err(RecvTimeoutError::Disconnected)
            );
            if let Err(interrupt) = py.check_signals().and_then(|()| poll()) {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(interrupt);
            }
            if finished {
                break;
            }
        }
        py.detach(|| worker.join())
            .map_err(|_| PanicException::new_err("a rocs worker thread panicked"))
    })
}

/// Checks, before any work, that `progress` is callable (an int or a string was called, and
/// failed, only once the batch was running).
pub fn check_progress(progress: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
    match progress {
        Some(p) if !p.is_callable() => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "progress = {}: expected a callable, progress(done, total), or None",
            crate::convert::shown(p)
        ))),
        _ => Ok(()),
    }
}

/// A case path for a parameter name: the paper's labels (`Lsp`, `EI`, `m1`, … of
/// `rocs::study::space::PAPER13`) stand for their paths; anything else is a path itself.
fn resolve(name: &str) -> String {
    PAPER13
        .iter()
        .find(|(label, _)| *label == name)
        .map_or(name, |(_, path)| path)
        .to_string()
}

/// Checks that `paths` are numeric keys of `tree`, each once, that a row's value sets (the
/// library's message for a path that is no key). Not a speed: every run is at `speed_kmh`, so
/// the column would be ignored (as `rocs::study::space` refuses it for a study).
fn check_paths(tree: &CaseTree, paths: &[String]) -> PyResult<()> {
    for (i, path) in paths.iter().enumerate() {
        if let Some(j) = paths[..i].iter().position(|p| p == path) {
            return Err(errors::CaseError::new_err(format!(
                "`{path}`: columns {j} and {i} both set it (the last would silently win); give \
each path once"
            )));
        }
        if path.starts_with("simulation.speeds_kmh") {
            return Err(errors::CaseError::new_err(format!(
                "`{path}`: not a column: every run is at the speed_kmh argument, which would \
replace it"
            )));
        }
        if tree.get_f64(path).is_some() {
            continue;
        }
        let err = match tree.get(path) {
            // A key of another type: say so without a probe value the user never gave.
            Some(v) => CaseError::WrongType {
                field: path.to_string(),
                message: format!(
                    "is {v} in the case, not a number: a column must be a numeric key, e.g. \
rail.bending_stiffness"
                ),
            },
            None => match tree.clone().set_path(path, toml::Value::Float(0.0)) {
                Err(e) => e,
                Ok(()) => CaseError::WrongType {
                    field: path.to_string(),
                    message: "is not a number of the case".into(),
                },
            },
        };
        return Err(errors::case(err));
    }
    Ok(())
}

/// What a batch simulates.
enum Jobs {
    /// Whole cases.
    Cases(Vec<CaseTree>),
    /// One case with the values of each row set at `paths`.
    Matrix {
        tree: CaseTree,
        paths: Vec<String>,
        rows: Vec<Vec<f64>>,
    },
}

impl Jobs {
    fn len(&self) -> usize {
        match self {
            Jobs::Cases(c) => c.len(),
            Jobs::Matrix { rows, .. } => rows.len(),
        }
    }

    /// The jobs at `speed_kmh`.
    fn at_speed(self, speed_kmh: f64) -> Result<Jobs, CaseError> {
        Ok(match self {
            Jobs::Cases(trees) => Jobs::Cases(
                trees
                    .iter()
                    .map(|t| at_speed(t, speed_kmh))
                    .collect::<Result<_, _>>()?,
            ),
            Jobs::Matrix { tree, paths, rows } => Jobs::Matrix {
                tree: at_speed(&tree, speed_kmh)?,
                paths,
                rows,
            },
        })
    }

    /// Job `i`'s case.
    fn case(&self, i: usize) -> Result<Case, CaseError> {
        match self {
            Jobs::Cases(trees) => trees[i].build(),
            Jobs::Matrix { tree, paths, rows } => {
                let mut t = tree.clone();
                for (path, &v) in paths.iter().zip(&rows[i]) {
                    t.set_path(path, toml::Value::Float(v))?;
                }
                t.build()
            }
        }
    }
}

/// Validates every job, then runs them all; the summaries in job order.
fn run_jobs(
    py: Python<'_>,
    jobs: Jobs,
    speed_kmh: f64,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<SpeedSummary>> {
    check_progress(progress)?;
    if !(speed_kmh.is_finite() && speed_kmh > 0.0) {
        return Err(errors::case(CaseError::OutOfRange {
            field: "speed_kmh".into(),
            value: speed_kmh.to_string(),
            allowed: "must be > 0".into(),
        }));
    }
    let jobs = jobs.at_speed(speed_kmh).map_err(errors::case)?;
    // Bad input is found before any simulation runs (building a case costs microseconds);
    // the same pass gives each run's number of steps.
    let checks = run_parallel(py, jobs.len(), threads, None, |i| {
        jobs.case(i)
            .map(|c| rocs::study::batch::JobCost::of(&c, speed_kmh))
    })?;
    let mut costs = Vec::with_capacity(checks.len());
    for (row, check) in checks.into_iter().enumerate() {
        match check {
            Ok(cost) => costs.push(cost),
            Err(err) => return Err(errors::CaseError::new_err(format!("row {row}: {err}"))),
        }
    }
    // Groups of about equal length run in lock-step, runs on one rail together (as a study
    // hands them out: samples that change the span length change the length of the run);
    // `order[k]` is the k-th job run.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    rocs::study::batch::lockstep_order(&mut order, &costs);
    let lanes = simulation::LOCKSTEP_LANES;
    let in_order = run_parallel_groups(py, jobs.len(), lanes, threads, progress, |rows| {
        let cases: Result<Vec<(Case, f64)>, CaseError> = rows
            .clone()
            .map(|k| Ok((jobs.case(order[k])?, speed_kmh)))
            .collect();
        match cases {
            Err(e) => rows.map(|_| Err(e.to_string())).collect(),
            Ok(cases) => simulation::run_many(&cases, simulation::Extent::Statistics)
                .into_iter()
                .map(|r| {
                    r.map(|r| r.summary)
                        .map_err(|e| format!("simulation at {speed_kmh} km/h failed: {e}"))
                })
                .collect(),
        }
    })?;
    let mut by_job: Vec<_> = order.iter().copied().zip(in_order).collect();
    by_job.sort_by_key(|(job, _)| *job);
    let results: Vec<_> = by_job.into_iter().map(|(_, r)| r).collect();
    let failed: Vec<(usize, String)> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().err().map(|e| (i, e.clone())))
        .collect();
    if let Some((first_row, first_error)) = failed.first() {
        let err = errors::SimulationError::new_err(format!(
            "{} of {} simulations failed (first: row {first_row}: {first_error})",
            failed.len(),
            results.len()
        ));
        let value = err.value(py);
        value.setattr(
            "failed_rows",
            PyList::new(py, failed.iter().map(|(i, _)| *i))?,
        )?;
        value.setattr("errors", PyList::new(py, failed.iter().map(|(_, e)| e))?)?;
        return Err(err);
    }
    Ok(results.into_iter().map(|r| r.expect("checked")).collect())
}

/// The 2-D float array `name` (any array-like of ints or floats) as rows. Bool, complex, date,
/// string and object arrays are refused, not cast (NumPy drops an imaginary part, makes `True`
/// 1.0, a date its day number, `None` NaN), as are masked arrays with a masked value, and a
/// bool among the numbers of a list (`asarray([[1.89e5, True]])` is a float array, with 1.0).
fn matrix_rows(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    name: &str,
    columns: usize,
) -> PyResult<Vec<Vec<f64>>> {
    let numpy = py.import("numpy")?;
    if numpy
        .getattr("ma")?
        .call_method1("is_masked", (x,))?
        .is_truthy()?
    {
        return Err(PyValueError::new_err(format!(
            "{name}: the sample matrix has masked values: give every value (numpy.ma.filled)"
        )));
    }
    let dtype = numpy.call_method1("asarray", (x,))?.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "{name}: the sample matrix has dtype {}: expected a float or integer array (values \
in SI units)",
            dtype.str()?
        )));
    }
    let array = numpy.call_method1("ascontiguousarray", (x, "float64"))?;
    let ndim: usize = array.getattr("ndim")?.extract()?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if ndim != 2 || shape[1] != columns {
        return Err(PyValueError::new_err(format!(
            "{name}: the sample matrix has shape {shape:?}: expected (rows, {columns}), one \
column per parameter"
        )));
    }
    // A NumPy array's dtype says all; anything else (lists) may hide a bool among its numbers.
    if !x.is_instance(&numpy.getattr("ndarray")?)? {
        let items = numpy.call_method1("asarray", (x, "object"))?;
        for (i, row) in items.try_iter()?.enumerate() {
            for (j, v) in row?.try_iter()?.enumerate() {
                crate::convert::refuse_bool(&v?, &format!("{name}[{i}][{j}]"))?;
            }
        }
    }
    let array: PyReadonlyArray2<f64> = array.extract()?;
    Ok(array
        .as_array()
        .outer_iter()
        .map(|row| row.to_vec())
        .collect())
}

pub fn base_tree(case: Option<PyRef<'_, PyCase>>) -> CaseTree {
    case.map_or_else(CaseTree::reference, |c| c.tree.clone())
}

fn statistics_matrix<'py>(
    py: Python<'py>,
    summaries: &[SpeedSummary],
    quantities: &[Quantity],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = summaries
        .iter()
        .map(|s| quantities.iter().map(|q| q.of(s)).collect())
        .collect();
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, quantities.len()], false));
    }
    PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// simulate_many(cases, speed_kmh, *, paths=None, case=None, threads=None, progress=None) -> numpy.ndarray
///
/// Runs many simulations in parallel (in Rust, with the GIL released) and returns their
/// statistics as an array of shape ``(runs, 7)``, columns ``rocs.STATISTICS``: ``std_N``,
/// ``mean_N``, ``max_N``, ``min_N``, ``stat_max_N``, ``stat_min_N`` [N], ``contact_loss_pct``
/// [%], of the filtered contact force in each case's evaluation window. Each run is the run of
/// a study: it stops once its statistics are final (the last pantograph out of the window plus
/// the filter's memory, docs/model.md "Studies") and solves its rail sequentially, where
/// :func:`rocs.simulate` spreads the solve over the SIMD lanes (another order of the same
/// elimination), so the statistics equal :func:`rocs.simulate`'s to rounding (measured within
/// 2.1e-11 relative on the reference case), not bit for bit.
///
/// * ``cases``: a list of :class:`rocs.Case`; or, with ``paths``, a 2-D array of parameter
///   values (one row per run, one column per path, SI units) applied to ``case``.
/// * ``speed_kmh``: train speed [km/h], the same for every run.
/// * ``paths``: case paths of the matrix columns (``"rail.bending_stiffness"``), or the paper's
///   labels ``Lsp, EA, EI, rhoA, m1, m2, m3, c1, c2, c3, k1, k2, k3``.
/// * ``case``: the case the rows modify (default: the reference case).
/// * ``threads``: worker threads (default: all cores). Results do not depend on it.
///
/// Every case is validated before any simulation starts (:class:`rocs.CaseError`, naming the
/// row). Failed runs raise :class:`rocs.SimulationError` after the others finished, with
/// ``failed_rows`` and ``errors``. Ctrl-C (``KeyboardInterrupt``) stops the batch within one
/// run's time.
#[pyfunction]
#[pyo3(signature = (cases, speed_kmh, *, paths = None, case = None, threads = None, progress = None))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    cases: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::convert::speed_kmh)] speed_kmh: f64,
    #[pyo3(from_py_with = crate::convert::paths)] paths: Option<Vec<String>>,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'py, PyCase>>,
    #[pyo3(from_py_with = crate::convert::threads)] threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let progress = progress.as_ref();
    let jobs = match paths {
        Some(names) => {
            let tree = base_tree(case);
            let paths: Vec<String> = names.iter().map(|n| resolve(n)).collect();
            check_paths(&tree, &paths)?;
            let rows = matrix_rows(py, cases, "cases", paths.len())?;
            Jobs::Matrix { tree, paths, rows }
        }
        None => {
            if case.is_some() {
                return Err(PyTypeError::new_err(
                    "simulate_many: `case` is the base of a parameter matrix; give `paths` too",
                ));
            }
            let not_cases = || {
                PyTypeError::new_err(format!(
                    "cases = {}: expected a list of rocs.Case, or a 2-D array of values with \
paths=[...]",
                    crate::convert::repr(cases)
                ))
            };
            let trees = cases
                .try_iter()
                .map_err(|_| not_cases())?
                .map(|c| {
                    c?.cast::<PyCase>()
                        .map(|c| c.borrow().tree.clone())
                        .map_err(|_| not_cases())
                })
                .collect::<PyResult<Vec<_>>>()?;
            Jobs::Cases(trees)
        }
    };
    let summaries = run_jobs(py, jobs, speed_kmh, threads, progress)?;
    statistics_matrix(py, &summaries, &Quantity::ALL)
}

/// The entry `key` of a SALib problem dict, `None` when absent; a value of another type is a
/// study error naming the key and what it must be (pyo3's own message named neither).
pub fn problem_item<'py, T>(
    problem: &Bound<'py, PyDict>,
    key: &str,
    expected: &str,
) -> PyResult<Option<T>>
where
    T: for<'a> FromPyObject<'a, 'py>,
{
    problem
        .get_item(key)?
        .map(|v| {
            v.extract().map_err(|_| {
                errors::study(format!(
                    "problem: `{key}` = {}: must be {expected}",
                    crate::convert::shown(&v)
                ))
            })
        })
        .transpose()
}

/// The parameter paths of a SALib problem dict.
pub fn problem_paths(problem: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    let names: Vec<String> = problem_item(problem, "names", "a list of parameter names")?
        .ok_or_else(|| errors::study("problem: no `names` (SALib's list of parameter names)"))?;
    let check_len = |key: &str, n: usize| {
        if n == names.len() {
            Ok(())
        } else {
            Err(errors::study(format!(
                "problem: `{key}` has {n} entries for {} names",
                names.len()
            )))
        }
    };
    if let Some(n) = problem_item::<usize>(problem, "num_vars", "an integer, the number of names")?
    {
        if n != names.len() {
            return Err(errors::study(format!(
                "problem: `num_vars` = {n}, but there are {} names",
                names.len()
            )));
        }
    }
    if let Some(b) = problem.get_item("bounds")? {
        check_len("bounds", b.len()?)?;
    }
    Ok(
        match problem_item::<Vec<String>>(problem, "paths", "a list of case paths")? {
            Some(paths) => {
                check_len("paths", paths.len())?;
                paths
            }
            None => names.iter().map(|n| resolve(n)).collect(),
        },
    )
}

fn quantity(name: &Bound<'_, PyAny>) -> PyResult<Quantity> {
    let text: String = crate::convert::typed(name, "output", "a str")?;
    Quantity::parse(&text).map_err(|_| {
        errors::study(format!(
            "output = {text:?}: must be one of std, mean, max, min, stat_max, stat_min, contact_loss"
        ))
    })
}

/// evaluate(problem, X, speed_kmh=120.0, output="std", *, case=None, threads=None, progress=None) -> numpy.ndarray
///
/// The model function of a SALib study: simulates every row of the sample matrix ``X`` and
/// returns the chosen statistic, ``Y`` of shape ``(rows,)`` (or ``(rows, k)`` for a list of
/// ``k`` outputs), ready for ``SALib.analyze.sobol.analyze(problem, Y)``.
///
/// * ``problem``: SALib's dict. ``names`` are case paths (``"rail.bending_stiffness"``) or the
///   paper's labels (``Lsp, EA, EI, rhoA, m1, m2, m3, c1, c2, c3, k1, k2, k3``); or give the
///   paths explicitly in ``problem["paths"]`` (one per name) and keep short names. ``bounds``
///   and ``num_vars``, when present, must match the names; the values come from ``X``.
/// * ``X``: sample matrix, one row per run, one column per name, SI units (e.g.
///   ``SALib.sample.sobol.sample(problem, N)``).
/// * ``speed_kmh``: train speed [km/h].
/// * ``output``: ``"std"`` (σ [N]), ``"mean"``, ``"max"``, ``"min"``, ``"stat_max"``,
///   ``"stat_min"`` [N], ``"contact_loss"`` [%], or a list of them.
/// * ``case``: the case the rows modify (default: the reference case).
/// * ``threads``: worker threads (default: all cores). Results do not depend on it.
/// * ``progress``: optional ``callable(done, total)`` (see :func:`rocs.simulate_many`).
///
/// Each run is exactly the run of ``rocs sensitivity`` at the same values: ``Y`` equals its
/// ``outputs_<speed>.csv`` for the same design.
#[pyfunction]
#[pyo3(signature = (problem, X, speed_kmh = 120.0, output = None, *, case = None, threads = None, progress = None))]
#[pyo3(
    text_signature = "(problem, X, speed_kmh=120.0, output=\"std\", *, case=None, threads=None, progress=None)"
)]
// The arguments are the Python keyword arguments.
#[allow(non_snake_case, clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::convert::problem)] problem: Bound<'py, PyDict>,
    X: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::convert::speed_kmh)] speed_kmh: f64,
    output: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'py, PyCase>>,
    #[pyo3(from_py_with = crate::convert::threads)] threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let progress = progress.as_ref();
    let (quantities, single) = match output {
        None => (vec![Quantity::Std], true),
        Some(o) if o.is_instance_of::<PyString>() => (vec![quantity(o)?], true),
        Some(o) => (
            o.try_iter()
                .map_err(|_| {
                    PyTypeError::new_err(format!(
                        "output = {}: expected a statistic's name or a list of them",
                        crate::convert::repr(o)
                    ))
                })?
                .map(|q| quantity(&q?))
                .collect::<PyResult<Vec<_>>>()?,
            false,
        ),
    };
    if quantities.is_empty() {
        return Err(errors::study(
            "output = []: must name at least one of std, mean, max, min, stat_max, stat_min, \
contact_loss",
        ));
    }
    let tree = base_tree(case);
    let paths = problem_paths(&problem)?;
    check_paths(&tree, &paths)?;
    let rows = matrix_rows(py, X, "X", paths.len())?;
    let summaries = run_jobs(
        py,
        Jobs::Matrix { tree, paths, rows },
        speed_kmh,
        threads,
        progress,
    )?;
    if single {
        let y: Vec<f64> = summaries.iter().map(|s| quantities[0].of(s)).collect();
        Ok(PyArray1::from_vec(py, y).into_any())
    } else {
        Ok(statistics_matrix(py, &summaries, &quantities)?.into_any())
    }
}

/// salib_problem(space="paper13", case=None) -> dict
///
/// A parameter space of ``rocs sensitivity --space`` as a SALib problem dict: ``num_vars``,
/// ``names`` (the short labels), ``paths`` (the case paths, which ``evaluate`` uses) and
/// ``bounds`` [SI units], with ``dists`` = ``"truncnorm"`` and bounds
/// ``[lower, upper, mean, σ]`` for normal parameters (rocs's normal law: mean mid-range,
/// σ = range/4, truncated to the bounds).
///
/// * ``space``: ``"paper13"`` (the paper's 13 variables, ±20 %), ``"paper5"`` (its 5
///   optimisation variables), the TOML text of a space file (``[[parameter]]`` tables) or its
///   path, as for :func:`rocs.sweep`.
/// * ``case``: the case whose values are the nominal ones (default: the reference case).
#[pyfunction]
#[pyo3(signature = (space = None, case = None))]
#[pyo3(text_signature = "(space=\"paper13\", case=None)")]
pub fn salib_problem<'py>(
    py: Python<'py>,
    space: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'py, PyCase>>,
) -> PyResult<Bound<'py, PyDict>> {
    use rocs::study::space::Distribution;
    let tree = base_tree(case);
    let space = match space {
        Some(s) => crate::study::space_from(s, &tree)?,
        None => rocs::study::space::Space::builtin("paper13", &tree).map_err(errors::study)?,
    };
    let mut bounds = Vec::new();
    let mut dists = Vec::new();
    for p in &space.parameters {
        match p.distribution {
            Distribution::Uniform => {
                bounds.push(vec![p.lower, p.upper]);
                dists.push("unif");
            }
            Distribution::Normal => {
                bounds.push(vec![
                    p.lower,
                    p.upper,
                    0.5 * (p.lower + p.upper),
                    (p.upper - p.lower) / 4.0,
                ]);
                dists.push("truncnorm");
            }
            Distribution::LogUniform => {
                return Err(errors::study(format!(
                "parameter `{}`: a log-uniform law has no SALib equivalent; sample ln x instead",
                p.name
            )))
            }
        }
    }
    let d = PyDict::new(py);
    d.set_item("num_vars", space.dimension())?;
    d.set_item("names", space.names())?;
    d.set_item(
        "paths",
        space
            .parameters
            .iter()
            .map(|p| p.path.clone())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("bounds", bounds)?;
    if dists.iter().any(|&d| d != "unif") {
        d.set_item("dists", dists)?;
    }
    Ok(d)
}
