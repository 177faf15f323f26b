//! `rocs.sweep`, `rocs.sobol` and `rocs.optimise`: the library's study runners. Sweeps and Sobol
//! studies run their jobs on the interruptible parallel runner of `batch.rs`, in memory (no
//! journal), and build the library's typed results from the records; a campaign runs
//! `rocs::study::campaign::run_cancellable` on an interruptible worker thread. Tables are those
//! results' rows, with the CLI's columns.

use crate::batch::{base_tree, run_parallel_groups};
use crate::case::PyCase;
use crate::convert;
use crate::errors;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use rocs::case::CaseTree;
use rocs::simulation::Quantity;
use rocs::study::batch::JobRecord;
use rocs::study::campaign::{self, CampaignSpec, Method};
use rocs::study::plan::{SensitivitySpec, Study, StudySpec, SweepSpec};
use rocs::study::sobol_study::SobolResult;
use rocs::study::space::Space;
use rocs::study::sweep::SweepResult;
use rocs::study::StudyError;
use serde_json::{json, Value};

/// A table row: (column, value), in column order.
type Row = Vec<(String, Value)>;

/// A study's results: ``table`` (columns as lists, for ``pandas.DataFrame(result.table)``) and
/// ``data`` (everything the library returned, as plain dicts and lists).
#[pyclass(name = "StudyResult", module = "rocs", frozen)]
pub struct PyStudyResult {
    kind: &'static str,
    rows: usize,
    #[pyo3(get)]
    table: Py<PyDict>,
    #[pyo3(get)]
    data: Py<PyAny>,
}

#[pymethods]
impl PyStudyResult {
    fn __repr__(&self) -> String {
        format!(
            "<rocs.StudyResult ({}): {} table rows>",
            self.kind, self.rows
        )
    }

    fn __len__(&self) -> usize {
        self.rows
    }
}

/// A study error: bad input as `rocs.StudyError` (a case error as `rocs.CaseError`), failed
/// simulations as `rocs.SimulationError`.
fn study_error(err: StudyError) -> PyErr {
    match err {
        StudyError::Case(e) => errors::case(e),
        e if e.is_input_error() => errors::study(e),
        e => errors::SimulationError::new_err(e.to_string()),
    }
}

/// Rows of one shape as `{column: [values]}`.
fn columns<'py>(py: Python<'py>, rows: &[Row]) -> PyResult<Bound<'py, PyDict>> {
    let table = PyDict::new(py);
    if let Some(first) = rows.first() {
        for (k, (key, _)) in first.iter().enumerate() {
            let column = PyList::empty(py);
            for row in rows {
                column.append(convert::from_json(py, &row[k].1)?)?;
            }
            table.set_item(key, column)?;
        }
    }
    Ok(table)
}

fn result<'py, T: serde::Serialize>(
    py: Python<'py>,
    kind: &'static str,
    rows: &[Row],
    data: &T,
) -> PyResult<PyStudyResult> {
    Ok(PyStudyResult {
        kind,
        rows: rows.len(),
        table: columns(py, rows)?.unbind(),
        data: convert::to_python(py, data)?.unbind(),
    })
}

/// A space from a name (`paper13`, `paper5`), the TOML text of a space file, the path of one,
/// or a SALib problem dict (`names`, `bounds`, optional `paths`; uniform bounds only). A string
/// is TOML text when it has a line break or parses as TOML with a `parameter` key (a one-line
/// `parameter = [{...}]`), else a path: looking for the substring `[[parameter]]` took
/// `[[ parameter ]]` for a path and a path containing it for text.
pub fn space_from(space: &Bound<'_, PyAny>, tree: &CaseTree) -> PyResult<Space> {
    if let Ok(text) = space.cast::<PyString>() {
        let text: String = text.extract()?;
        let is_toml = |t: &str| {
            t.contains('\n')
                || t.parse::<toml::Table>()
                    .is_ok_and(|t| t.contains_key("parameter"))
        };
        return match text.as_str() {
            "paper13" | "paper5" => Space::builtin(&text, tree).map_err(errors::study),
            t if is_toml(t) => Space::from_toml(t, "space", tree).map_err(errors::study),
            path => space_file(std::path::Path::new(path), tree),
        };
    }
    if space.hasattr("__fspath__")? {
        return space_file(&space.extract::<std::path::PathBuf>()?, tree);
    }
    let problem = space.cast::<PyDict>().map_err(|_| {
        errors::study(format!(
            "space = {}: expected \"paper13\", \"paper5\", space-file TOML text, the path of a \
space file or a SALib problem dict",
            convert::shown(space)
        ))
    })?;
    use crate::batch::problem_item;
    let paths = crate::batch::problem_paths(problem)?;
    let names: Vec<String> = problem.get_item("names")?.expect("checked").extract()?;
    let bounds: Vec<Vec<f64>> = problem_item(
        problem,
        "bounds",
        "a list of [lower, upper] pairs of numbers",
    )?
    .ok_or_else(|| errors::study("problem: no `bounds`"))?;
    if let Some(dists) = problem_item::<Vec<String>>(problem, "dists", "a list of law names")? {
        if dists.iter().any(|d| d != "unif") {
            return Err(errors::study(
                "problem: only uniform (`unif`) parameters; give a space TOML for other laws",
            ));
        }
    }
    // Through the space-file reader, so that a problem is checked like a space file.
    let mut parameters = Vec::new();
    for ((name, path), b) in names.iter().zip(&paths).zip(&bounds) {
        let [lower, upper] = b[..] else {
            return Err(errors::study(format!(
                "problem: bounds of `{name}` must be [lower, upper]"
            )));
        };
        let mut t = toml::Table::new();
        t.insert("path".into(), toml::Value::String(path.clone()));
        t.insert("name".into(), toml::Value::String(name.clone()));
        t.insert("lower".into(), toml::Value::Float(lower));
        t.insert("upper".into(), toml::Value::Float(upper));
        parameters.push(toml::Value::Table(t));
    }
    let mut file = toml::Table::new();
    file.insert("parameter".into(), toml::Value::Array(parameters));
    let text = toml::to_string(&file).expect("a TOML table serialises");
    Space::from_toml(&text, "problem", tree).map_err(errors::study)
}

/// The space file at `path`, read as `rocs --space FILE` reads it.
fn space_file(path: &std::path::Path, tree: &CaseTree) -> PyResult<Space> {
    let text =
        rocs::fsio::read_text_capped(path, rocs::fsio::MAX_CASE_FILE_BYTES).map_err(|e| {
            errors::study(format!(
            "space = {:?}: not \"paper13\", \"paper5\" or space-file TOML text, so the path of a \
space file, which cannot be read: {e}",
            path.display().to_string()
        ))
        })?;
    Space::from_toml(&text, &path.display().to_string(), tree).map_err(errors::study)
}

/// The case tree at `speeds` (the case's own when `None`), as the CLI's `--speed` sets it.
fn tree_at(
    case: Option<PyRef<'_, PyCase>>,
    speeds: Option<Vec<f64>>,
) -> PyResult<(CaseTree, Vec<f64>)> {
    let mut tree = base_tree(case);
    if let Some(speeds) = speeds {
        let list = speeds.iter().map(|&v| toml::Value::Float(v)).collect();
        tree.set("simulation.speeds_kmh", toml::Value::Array(list))
            .map_err(errors::case)?;
    }
    let case = tree.build().map_err(errors::case)?;
    Ok((tree, case.simulation.speeds_kmh))
}

/// Runs every job of `study` in parallel (interruptible), as records sorted by job.
fn run_study(
    py: Python<'_>,
    study: &Study,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<JobRecord>> {
    // Groups of about equal length, run in lock-step (`Study::evaluate_many`), as the CLI's
    // engine hands them out: `order[k]` is the k-th job run.
    let order = py
        .detach(|| {
            let costs = study.job_costs()?;
            let mut order: Vec<usize> = (0..study.n_jobs()).collect();
            rocs::study::batch::lockstep_order(&mut order, &costs);
            Ok(order)
        })
        .map_err(study_error)?;
    py.check_signals()?;
    let lanes = rocs::simulation::LOCKSTEP_LANES;
    let results = run_parallel_groups(py, order.len(), lanes, threads, progress, |range| {
        study.evaluate_many(&order[range])
    })?;
    let mut by_job: Vec<_> = order.into_iter().zip(results).collect();
    by_job.sort_by_key(|(job, _)| *job);
    Ok(by_job
        .into_iter()
        .map(|(job, r)| match r {
            Ok(summary) => JobRecord {
                job,
                summary: Some(summary),
                error: None,
            },
            Err(error) => JobRecord {
                job,
                summary: None,
                error: Some(error),
            },
        })
        .collect())
}

/// sweep(space="paper13", speeds_kmh=None, steps=9, *, case=None, threads=None, progress=None) -> StudyResult
///
/// One-at-a-time sweeps, as ``rocs sweep``: each parameter alone from its lower to its upper
/// bound in ``steps`` points, the others at their nominal values, at every speed.
///
/// * ``space``: ``"paper13"``, ``"paper5"``, the TOML text of a space file, the path of one
///   (``str`` or ``os.PathLike``), or a SALib problem dict (uniform ``bounds``; ``names`` or
///   ``paths`` as in :func:`rocs.evaluate`). A string is TOML text when it has a line break or
///   parses as TOML with a ``parameter`` key (``parameter = [{path = "...", range_pct = 20}]``
///   on one line); any other string but the two names is a path.
/// * ``speeds_kmh``: list of speeds [km/h] (default: the case's ``simulation.speeds_kmh``).
/// * ``steps``: points per parameter (9: −20, −15, …, +20 % for a ±20 % space).
/// * ``case``: the nominal case (default: the reference case).
/// * ``threads``: worker threads (default: all cores). ``progress``: optional
///   ``callable(done, total)`` (see :func:`rocs.simulate_many`).
///
/// ``result.table``: ``parameter``, ``change_pct`` [%], ``value`` [SI], ``speed_kmh``, the seven
/// statistics (``std_N`` …; ``None`` for a failed run) and ``error`` (``None`` unless the run
/// failed) — the columns of ``sweep.csv``. ``result.data``: the points as dicts.
#[pyfunction]
#[pyo3(signature = (space = None, speeds_kmh = None, steps = 9, *, case = None, threads = None, progress = None))]
pub fn sweep(
    py: Python<'_>,
    space: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::speeds_kmh)] speeds_kmh: Option<Vec<f64>>,
    #[pyo3(from_py_with = crate::convert::steps)] steps: usize,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'_, PyCase>>,
    #[pyo3(from_py_with = crate::convert::threads)] threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<PyStudyResult> {
    let (tree, speeds) = tree_at(case, speeds_kmh)?;
    let space = match space {
        Some(s) => space_from(s, &tree)?,
        None => Space::builtin("paper13", &tree).map_err(errors::study)?,
    };
    crate::batch::check_progress(progress.as_ref())?;
    // Without the GIL: a large design takes seconds to build (and another Python thread
    // froze meanwhile, the Python audit of session 14); a Ctrl-C then stops here.
    let spec = StudySpec::Sweep(SweepSpec {
        case_toml: tree.to_toml_string(),
        space,
        steps,
        speeds_kmh: speeds,
    });
    let study = py.detach(|| Study::new(spec)).map_err(study_error)?;
    py.check_signals()?;
    let records = run_study(py, &study, threads, progress.as_ref())?;
    let swept = SweepResult::from_records(&study, &records);
    let rows: Vec<Row> = swept
        .points
        .iter()
        .map(|p| {
            let mut row: Row = vec![
                ("parameter".into(), json!(p.parameter)),
                ("change_pct".into(), json!(p.change_pct)),
                ("value".into(), json!(p.value)),
                ("speed_kmh".into(), json!(p.speed_kmh)),
            ];
            for q in Quantity::ALL {
                row.push((
                    q.column().into(),
                    json!(p.summary.as_ref().map(|s| q.of(s))),
                ));
            }
            row.push(("error".into(), json!(p.error)));
            row
        })
        .collect();
    result(py, "sweep", &rows, &swept)
}

/// sobol(space="paper13", samples=1024, speeds_kmh=None, outputs=("std",), *, second_order=False, scramble=None, resamples=1000, conf_level=0.95, seed=0, case=None, threads=None, progress=None) -> StudyResult
///
/// Sobol sensitivity indices on a Saltelli design, as ``rocs sensitivity`` (the same design,
/// runs and analysis: the indices equal its ``indices.json``).
///
/// * ``space``: as for :func:`rocs.sweep`.
/// * ``samples``: base samples N, a power of two; N (D + 2) runs per speed, N (2D + 2) with
///   ``second_order``.
/// * ``speeds_kmh``: list of speeds [km/h] (default: the case's).
/// * ``outputs``: statistics to analyse: ``std``, ``mean``, ``max``, ``min``, ``stat_max``,
///   ``stat_min``, ``contact_loss``.
/// * ``second_order``: also S2. ``scramble``: seed of a scrambled Sobol sequence (default:
///   unscrambled, SALib's ``scramble=False``). ``resamples``, ``conf_level``, ``seed``: the
///   bootstrap of the confidence intervals.
/// * ``case``, ``threads``, ``progress``: as for :func:`rocs.sweep`.
///
/// ``result.table``: one row per speed, output and parameter: ``speed_kmh``, ``output``,
/// ``parameter``, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (half-widths at ``conf_level``).
/// ``result.data``: the library's results (indices with S2, convergence with N/2ᵏ samples,
/// warnings).
#[pyfunction]
#[pyo3(signature = (space = None, samples = 1024, speeds_kmh = None, outputs = None, *, second_order = false, scramble = None, resamples = 1000, conf_level = 0.95, seed = 0, case = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn sobol(
    py: Python<'_>,
    space: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::samples)] samples: usize,
    #[pyo3(from_py_with = crate::convert::speeds_kmh)] speeds_kmh: Option<Vec<f64>>,
    #[pyo3(from_py_with = crate::convert::outputs)] outputs: Option<Vec<String>>,
    #[pyo3(from_py_with = crate::convert::second_order)] second_order: bool,
    #[pyo3(from_py_with = crate::convert::scramble)] scramble: Option<u64>,
    #[pyo3(from_py_with = crate::convert::resamples)] resamples: usize,
    #[pyo3(from_py_with = crate::convert::conf_level)] conf_level: f64,
    #[pyo3(from_py_with = crate::convert::seed)] seed: u64,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'_, PyCase>>,
    #[pyo3(from_py_with = crate::convert::threads)] threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<PyStudyResult> {
    let (tree, speeds) = tree_at(case, speeds_kmh)?;
    let space = match space {
        Some(s) => space_from(s, &tree)?,
        None => Space::builtin("paper13", &tree).map_err(errors::study)?,
    };
    let outputs = outputs
        .unwrap_or_else(|| vec!["std".into()])
        .iter()
        .map(|o| Quantity::parse(o).map_err(errors::study))
        .collect::<PyResult<Vec<_>>>()?;
    let names = space.names();
    crate::batch::check_progress(progress.as_ref())?;
    let spec = StudySpec::Sensitivity(SensitivitySpec {
        case_toml: tree.to_toml_string(),
        space,
        base_samples: samples,
        second_order,
        scramble_seed: scramble,
        speeds_kmh: speeds,
        outputs,
        resamples,
        conf_level,
        bootstrap_seed: seed,
    });
    // As in `sweep`: the design built without the GIL.
    let study = py.detach(|| Study::new(spec)).map_err(study_error)?;
    py.check_signals()?;
    let records = run_study(py, &study, threads, progress.as_ref())?;
    let sobol = SobolResult::from_records(&study, &records).map_err(study_error)?;
    let mut rows: Vec<Row> = Vec::new();
    for r in &sobol.results {
        for (i, name) in names.iter().enumerate() {
            rows.push(vec![
                ("speed_kmh".into(), json!(r.speed_kmh)),
                ("output".into(), json!(r.output.column())),
                ("parameter".into(), json!(name)),
                ("S1".into(), json!(r.indices.s1[i])),
                ("S1_conf".into(), json!(r.indices.s1_conf[i])),
                ("ST".into(), json!(r.indices.st[i])),
                ("ST_conf".into(), json!(r.indices.st_conf[i])),
            ]);
        }
    }
    result(py, "sobol", &rows, &sobol)
}

/// optimise(space="paper5", speeds_kmh=None, method="all", objective="std", *, joint=False, weights=None, budget=100, initial=None, seed=0, case=None, threads=None) -> StudyResult
///
/// Minimises a contact-force statistic over design variables, as ``rocs optimize``: the paper's
/// surrogate loop (``"nn-ga"``: neural network + GA, candidates verified by simulation), CMA-ES
/// on the simulator (``"direct"``), or ``"both"``. Every design reported is a verified
/// simulation.
///
/// * ``space``: the design variables, as for :func:`rocs.sweep` (default ``"paper5"``: Lsp, EI,
///   ρA, m1, m2 ±20 %).
/// * ``speeds_kmh``: speeds [km/h] (default: the case's); each is optimised on its own unless
///   ``joint``, which optimises one design for the ``weights``-weighted mean over all speeds.
/// * ``objective``: ``std`` (σ [N]), ``mean``, ``max``, ``stat_max`` [N], ``contact_loss`` [%]
///   are minimised; ``min`` and ``stat_min`` maximised.
/// * ``budget``: objective evaluations per optimiser and target (one simulation per speed of
///   the target each), 1 to 10 000; ``weights`` only with ``joint``; ``initial``: points of
///   the initial design shared by the optimisers, below the budget and at least what the
///   method needs (the NN-GA's committee: 7 for one variable, 9 for five; D + 2 for ``"ego"``
///   and ``"direct"``); default: the CLI's, 5 D, at most half the budget, at least the
///   method's need.
///   ``seed``: seed of both optimisers.
/// * ``case``: the nominal case (default: the reference case). ``threads``: worker threads
///   (default: all cores); the results do not depend on it.
///
/// ``result.table``: the rows of ``optimum.csv`` (``target``, ``design``, ``evaluations``,
/// ``objective_<quantity>``, the variables by path, σ/max/min at every speed).
/// ``result.data``: ``optimum.json`` (designs, optimiser logs). The GIL is released while it
/// runs; Ctrl-C stops it within a simulation's first steps or an optimiser's iteration
/// (``KeyboardInterrupt``), whatever stage the campaign is in.
#[pyfunction]
#[pyo3(signature = (space = None, speeds_kmh = None, method = "all".into(), objective = "std".into(), *, joint = false, weights = None, budget = 100, initial = None, seed = 0, case = None, threads = None))]
#[pyo3(
    text_signature = "(space=None, speeds_kmh=None, method=\"all\", objective=\"std\", *, joint=False, weights=None, budget=100, initial=None, seed=0, case=None, threads=None)"
)]
#[allow(clippy::too_many_arguments)] // the Python keyword arguments
pub fn optimise(
    py: Python<'_>,
    space: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::speeds_kmh)] speeds_kmh: Option<Vec<f64>>,
    #[pyo3(from_py_with = crate::convert::method)] method: String,
    #[pyo3(from_py_with = crate::convert::objective)] objective: String,
    #[pyo3(from_py_with = crate::convert::joint)] joint: bool,
    #[pyo3(from_py_with = crate::convert::weights)] weights: Option<Vec<f64>>,
    #[pyo3(from_py_with = crate::convert::budget)] budget: usize,
    #[pyo3(from_py_with = crate::convert::initial)] initial: Option<usize>,
    #[pyo3(from_py_with = crate::convert::seed)] seed: u64,
    #[pyo3(from_py_with = crate::convert::case)] case: Option<PyRef<'_, PyCase>>,
    #[pyo3(from_py_with = crate::convert::threads)] threads: Option<usize>,
) -> PyResult<PyStudyResult> {
    let (tree, speeds) = tree_at(case, speeds_kmh)?;
    let space = match space {
        Some(s) => space_from(s, &tree)?,
        None => Space::builtin("paper5", &tree).map_err(errors::study)?,
    };
    let method: Method = serde_json::from_value(json!(method)).map_err(|_| {
        errors::study(format!(
            "method = {method:?}: must be one of \"nn-ga\", \"ego\", \"direct\", \"both\", \"all\""
        ))
    })?;
    let initial =
        initial.unwrap_or_else(|| campaign::default_initial(method, space.dimension(), budget));
    let spec = CampaignSpec {
        case_toml: tree.to_toml_string(),
        space,
        speeds_kmh: speeds,
        quantity: Quantity::parse(&objective).map_err(errors::study)?,
        joint,
        weights: weights.unwrap_or_default(),
        method,
        budget,
        initial,
        initial_design: rocs::study::optimise::InitialDesign::Lhs,
        repeats: 1,
        seed,
    };
    campaign::validate(&spec).map_err(study_error)?;
    // The campaign's parallel loops (the optimisers' batches, the speeds of a verification) run
    // in a pool of `threads`; on a worker thread whose cancel flag the campaign checks, so a
    // Ctrl-C is a KeyboardInterrupt within milliseconds, not when the campaign ends.
    let pool = crate::batch::pool(threads)?;
    let optimum = crate::batch::interruptible(
        py,
        || Ok(()),
        |cancel| {
            pool.install(|| {
                campaign::run_cancellable(&spec, &rocs::study::runner::NoProgress, cancel)
            })
        },
    )?
    .map_err(study_error)?;
    let column =
        |q: Quantity, v: f64| format!("{}_at_{}kmh", q.column(), rocs::output::speed_label(v));
    let rows: Vec<Row> = optimum
        .designs
        .iter()
        .map(|d| {
            let mut row: Row = vec![
                ("target".into(), json!(d.target)),
                ("design".into(), json!(d.design)),
                ("evaluations".into(), json!(d.evaluations)),
                (
                    format!("objective_{}", optimum.objective.column()),
                    json!(d.objective),
                ),
            ];
            for (p, v) in optimum.variables.iter().zip(&d.values) {
                row.push((p.path.clone(), json!(v)));
            }
            for (s, &v) in d.summaries.iter().zip(&optimum.speeds_kmh) {
                for q in [Quantity::Std, Quantity::Max, Quantity::Min] {
                    row.push((column(q, v), json!(q.of(s))));
                }
            }
            row
        })
        .collect();
    result(py, "optimise", &rows, &optimum)
}
