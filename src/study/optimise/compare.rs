//! A fair comparison of optimisers on an expensive objective.
//!
//! For each seed, one initial design ([`initial_design`]) is evaluated once and handed to
//! every method, which then spends the same total budget (initial design included):
//!
//! * [`Method::NnGa`] — [`NnGa::minimise_from`];
//! * [`Method::Ego`] — [`Ego::minimise_from`];
//! * [`Method::CmaEs`] — [`cmaes_from`]: CMA-ES started at the design's best point, with
//!   `σ₀ = 0.2` of the range and IPOP restarts until the budget is spent.
//!
//! Each method ends with the same final local phase ([`Polish`], by default the last 20 % of
//! the evaluations after the initial design: a bound-respecting pattern search from the best
//! point), so that the comparison measures the global searches, not which of them happens to
//! be given a local finish.
//!
//! The result ([`Comparison`]) holds every run's evaluations, the convergence curves (best
//! value against evaluations, mean / median / min / max over seeds) and, per method, the
//! evaluations each seed needed to come within 1 % of the best value found by any run.
//! Runs are independent and run in parallel; each is deterministic for its seed, so the result
//! does not depend on the thread count.

use super::design::{initial_design, InitialDesign};
use super::ego::{Ego, EgoIteration};
use super::nnga::{NnGa, NnGaIteration};
use super::polish::{Polish, PolishStep};
use super::{
    best_evaluated, check_start, evaluate_points, invalid, validate_problem, CmaEs, Evaluated,
    GenerationRecord, Objective, ObjectiveError, OptimiseError, Optimiser,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// An optimiser of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Neural-network committee + GA in a trust region.
    NnGa,
    /// Gaussian process + expected improvement.
    Ego,
    /// CMA-ES on the objective itself.
    CmaEs,
}

impl Method {
    /// Every method, in the order of outputs.
    pub const ALL: [Method; 3] = [Method::NnGa, Method::Ego, Method::CmaEs];

    /// Name in outputs (`nn-ga`, `ego`, `cma-es`).
    pub fn name(self) -> &'static str {
        match self {
            Method::NnGa => "nn-ga",
            Method::Ego => "ego",
            Method::CmaEs => "cma-es",
        }
    }
}

/// Settings of the methods; their seeds are replaced by each run's seed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MethodSettings {
    /// NN-GA settings (`initial` and `budget` are ignored: the comparison gives them).
    pub nnga: NnGa,
    /// EGO settings.
    pub ego: Ego,
    /// Final local phase of CMA-ES (NN-GA's and EGO's are in their settings).
    pub cmaes_polish: Polish,
}

impl MethodSettings {
    /// The defaults with the polish phase of every method replaced by `polish`.
    pub fn with_polish(polish: Polish) -> Self {
        let d = MethodSettings::default();
        MethodSettings {
            nnga: NnGa {
                polish: polish.clone(),
                ..d.nnga
            },
            ego: Ego {
                polish: polish.clone(),
                ..d.ego
            },
            cmaes_polish: polish,
        }
    }
}

/// What a method reports besides its evaluations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "method", content = "iterations")]
pub enum MethodDetail {
    /// NN-GA iterations (surrogate quality, candidates predicted and simulated).
    NnGa(Vec<NnGaIteration>),
    /// EGO iterations.
    Ego(Vec<EgoIteration>),
    /// CMA-ES generations.
    CmaEs(Vec<GenerationRecord>),
}

/// One run of one method from one initial design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodRun {
    /// The method.
    pub method: Method,
    /// The seed (of the initial design and the method).
    pub seed: u64,
    /// Best evaluated point.
    pub x: Vec<f64>,
    /// Its value.
    pub value: f64,
    /// Every evaluation in order, initial design first.
    pub history: Vec<Evaluated>,
    /// Method-specific record.
    pub detail: MethodDetail,
    /// The final polish phase's evaluations (also in `history`).
    pub polish: Vec<PolishStep>,
}

/// Records every evaluation made through it, in order.
struct Recording<'a, O: ?Sized> {
    inner: &'a O,
    log: Mutex<Vec<Evaluated>>,
}

impl<O: Objective + ?Sized> Objective for Recording<'_, O> {
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        self.inner.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        let r = self.inner.evaluate(x);
        self.log.lock().expect("log").push(Evaluated {
            x: x.to_vec(),
            value: r.clone().ok().filter(|v| v.is_finite()),
        });
        r
    }
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Result<f64, ObjectiveError>> {
        let rs = self.inner.evaluate_batch(xs);
        let mut log = self.log.lock().expect("log");
        for (x, r) in xs.iter().zip(&rs) {
            log.push(Evaluated {
                x: x.clone(),
                value: r.clone().ok().filter(|v| v.is_finite()),
            });
        }
        rs
    }
    fn cancelled(&self) -> bool {
        self.inner.cancelled()
    }
}

/// CMA-ES from an evaluated start: mean at the start's best point, `σ₀ = 0.2` of the range,
/// IPOP restarts (population doubled) while budget remains. Returns the generations and every
/// evaluation (start first).
pub fn cmaes_from<O: Objective + ?Sized>(
    objective: &O,
    start: &[Evaluated],
    budget: usize,
    seed: u64,
) -> Result<(Vec<GenerationRecord>, Vec<Evaluated>), OptimiseError> {
    validate_problem(objective)?;
    check_start(start, budget, 1)?;
    let (ib, _) = best_evaluated(start).expect("checked start");
    let remaining = budget - start.len();
    let lambda = super::cmaes::default_population(objective.dimension());
    let mut history = start.to_vec();
    if remaining < lambda {
        return Ok((Vec::new(), history));
    }
    let recording = Recording {
        inner: objective,
        log: Mutex::new(Vec::new()),
    };
    let r = CmaEs::new()
        .with_sigma0(0.2)?
        .with_max_evaluations(remaining)?
        .with_ipop(9, 2.0)?
        .with_initial_point(start[ib].x.clone())
        .with_seed(seed)
        .minimise(&recording)?;
    history.extend(recording.log.into_inner().expect("log"));
    Ok((r.history, history))
}

/// Runs `method` from `start` to `budget` evaluations.
pub fn run_method<O: Objective + ?Sized>(
    method: Method,
    settings: &MethodSettings,
    objective: &O,
    start: &[Evaluated],
    budget: usize,
    seed: u64,
) -> Result<MethodRun, OptimiseError> {
    let (history, detail, polish) = match method {
        Method::NnGa => {
            let r = NnGa {
                seed,
                ..settings.nnga.clone()
            }
            .minimise_from(objective, start, budget)?;
            (r.history, MethodDetail::NnGa(r.iterations), r.polish)
        }
        Method::Ego => {
            let r = Ego {
                seed,
                ..settings.ego.clone()
            }
            .minimise_from(objective, start, budget)?;
            (r.history, MethodDetail::Ego(r.iterations), r.polish)
        }
        Method::CmaEs => {
            let p = &settings.cmaes_polish;
            p.validate()?;
            check_start(start, budget, 1)?;
            let search_budget = budget - p.evaluations(start.len(), budget);
            let (g, mut h) = cmaes_from(objective, start, search_budget, seed)?;
            // CMA-ES may stop short of its budget (less than a generation left): the polish
            // spends the rest.
            let steps = p.run(objective, &mut h, budget)?;
            (h, MethodDetail::CmaEs(g), steps)
        }
    };
    let (ib, value) = best_evaluated(&history).expect("checked start");
    Ok(MethodRun {
        method,
        seed,
        x: history[ib].x.clone(),
        value,
        history,
        detail,
        polish,
    })
}

/// Best value against evaluations for one method, over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceCurve {
    /// The method.
    pub method: Method,
    /// Evaluations `1..=budget`.
    pub evaluations: Vec<usize>,
    /// Mean over seeds of the best value after that many evaluations (`None` while a seed has
    /// no success yet).
    pub mean: Vec<Option<f64>>,
    /// Median over seeds.
    pub median: Vec<Option<f64>>,
    /// Smallest over seeds.
    pub min: Vec<Option<f64>>,
    /// Largest over seeds.
    pub max: Vec<Option<f64>>,
}

/// Final values and cost of one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// The method.
    pub method: Method,
    /// Best value of each seed's run (in seed order).
    pub best: Vec<f64>,
    /// Median of `best`.
    pub median_best: f64,
    /// Evaluations each seed needed to come within 1 % of [`Comparison::best_value`]
    /// (`None`: not within the budget).
    pub evaluations_to_within: Vec<Option<usize>>,
    /// Median of `evaluations_to_within` (a seed that never reached counts as more than the
    /// budget; `None` if the median is such a seed).
    pub median_evaluations_to_within: Option<f64>,
}

/// Outcome of [`compare`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Initial design kind.
    pub design: InitialDesign,
    /// Points of the initial design (evaluated once per seed, shared by the methods).
    pub initial: usize,
    /// Evaluations per run, initial design included.
    pub budget: usize,
    /// Seeds (one repeat each).
    pub seeds: Vec<u64>,
    /// Best value found by any run.
    pub best_value: f64,
    /// Where.
    pub best_x: Vec<f64>,
    /// Which method and seed found it.
    pub best_by: (Method, u64),
    /// The level "within 1 %": `best_value + 0.01 |best_value|`.
    pub level: f64,
    /// Per-method summaries, in the order of the methods given.
    pub summaries: Vec<MethodSummary>,
    /// Per-method convergence curves.
    pub curves: Vec<ConvergenceCurve>,
    /// Every run, seed-major.
    pub runs: Vec<MethodRun>,
}

/// Best value after each evaluation (`None` before the first success).
pub fn best_so_far(history: &[Evaluated]) -> Vec<Option<f64>> {
    let mut best: Option<f64> = None;
    history
        .iter()
        .map(|e| {
            if let Some(v) = e.value {
                best = Some(best.map_or(v, |b: f64| b.min(v)));
            }
            best
        })
        .collect()
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// Runs every method of `methods` from the same initial design (`initial` points of `design`)
/// for each seed, with `budget` evaluations each.
pub fn compare<O: Objective + ?Sized>(
    objective: &O,
    methods: &[Method],
    settings: &MethodSettings,
    design: InitialDesign,
    initial: usize,
    budget: usize,
    seeds: &[u64],
) -> Result<Comparison, OptimiseError> {
    let bounds = validate_problem(objective)?;
    if methods.is_empty() {
        return Err(invalid("methods", "none", "at least one method"));
    }
    if seeds.is_empty() {
        return Err(invalid("repeats", 0, ">= 1"));
    }
    if budget <= initial {
        return Err(invalid(
            "budget",
            budget,
            format!("> the initial design ({initial} evaluations)"),
        ));
    }
    let starts = seeds
        .iter()
        .map(|&seed| {
            let points = initial_design(design, initial, &bounds, seed)?;
            evaluate_points(objective, points)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let jobs: Vec<(usize, Method)> = (0..seeds.len())
        .flat_map(|s| methods.iter().map(move |&m| (s, m)))
        .collect();
    let runs = jobs
        .par_iter()
        .map(|&(s, m)| run_method(m, settings, objective, &starts[s], budget, seeds[s]))
        .collect::<Result<Vec<_>, _>>()?;
    let best_run = runs
        .iter()
        .min_by(|a, b| a.value.total_cmp(&b.value))
        .expect("runs");
    let best_value = best_run.value;
    let level = best_value + 0.01 * best_value.abs();
    let mut summaries = Vec::new();
    let mut curves = Vec::new();
    for &m in methods {
        let mine: Vec<&MethodRun> = runs.iter().filter(|r| r.method == m).collect();
        let traces: Vec<Vec<Option<f64>>> = mine.iter().map(|r| best_so_far(&r.history)).collect();
        let mut best: Vec<f64> = mine.iter().map(|r| r.value).collect();
        let to_within: Vec<Option<usize>> = traces
            .iter()
            .map(|t| {
                t.iter()
                    .position(|b| b.is_some_and(|b| b <= level))
                    .map(|i| i + 1)
            })
            .collect();
        let mut reach: Vec<f64> = to_within
            .iter()
            .map(|r| r.map_or(f64::INFINITY, |n| n as f64))
            .collect();
        reach.sort_by(f64::total_cmp);
        let med_reach = median(&reach);
        summaries.push(MethodSummary {
            method: m,
            best: best.clone(),
            median_best: {
                best.sort_by(f64::total_cmp);
                median(&best)
            },
            evaluations_to_within: to_within,
            median_evaluations_to_within: med_reach.is_finite().then_some(med_reach),
        });
        let mut curve = ConvergenceCurve {
            method: m,
            evaluations: (1..=budget).collect(),
            mean: Vec::new(),
            median: Vec::new(),
            min: Vec::new(),
            max: Vec::new(),
        };
        for i in 0..budget {
            // A run that stopped early (CMA-ES with less than a generation left) keeps its
            // last value.
            let at: Option<Vec<f64>> = traces
                .iter()
                .map(|t| t.get(i).or(t.last()).copied().flatten())
                .collect();
            match at {
                Some(mut v) => {
                    v.sort_by(f64::total_cmp);
                    curve
                        .mean
                        .push(Some(v.iter().sum::<f64>() / v.len() as f64));
                    curve.median.push(Some(median(&v)));
                    curve.min.push(v.first().copied());
                    curve.max.push(v.last().copied());
                }
                None => {
                    curve.mean.push(None);
                    curve.median.push(None);
                    curve.min.push(None);
                    curve.max.push(None);
                }
            }
        }
        curves.push(curve);
    }
    Ok(Comparison {
        design,
        initial,
        budget,
        seeds: seeds.to_vec(),
        best_value,
        best_x: best_run.x.clone(),
        best_by: (best_run.method, best_run.seed),
        level,
        summaries,
        curves,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::super::testfunctions::KnownProblem;
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Branin, cancelled by its caller once it has made `after` evaluations.
    struct CancelledAfter {
        inner: KnownProblem,
        after: usize,
        made: AtomicUsize,
    }

    impl Objective for CancelledAfter {
        fn dimension(&self) -> usize {
            self.inner.dimension()
        }
        fn bounds(&self) -> &[(f64, f64)] {
            self.inner.bounds()
        }
        fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
            self.made.fetch_add(1, Ordering::Relaxed);
            self.inner.evaluate(x)
        }
        fn cancelled(&self) -> bool {
            self.made.load(Ordering::Relaxed) >= self.after
        }
    }

    /// Once the objective says it was cancelled, every method stops after the batch in which
    /// it does, with `OptimiseError::Cancelled`, instead of spending the rest of its budget
    /// (60 evaluations here; cancelled after 16, past the 12 of the initial design). The
    /// largest batch is a CMA-ES generation, 6 points for D = 2.
    #[test]
    fn a_cancelled_objective_stops_every_method_at_its_next_batch() {
        for method in Method::ALL {
            let f = CancelledAfter {
                inner: KnownProblem::branin(),
                after: 16,
                made: AtomicUsize::new(0),
            };
            let settings = MethodSettings::default();
            let r = compare(&f, &[method], &settings, InitialDesign::Lhs, 12, 60, &[0]);
            assert_eq!(r.err(), Some(OptimiseError::Cancelled), "{}", method.name());
            let made = f.made.load(Ordering::Relaxed);
            assert!(
                (16..16 + 6).contains(&made),
                "{}: {made} evaluations",
                method.name()
            );
        }
    }

    #[test]
    fn every_method_gets_the_same_start_and_budget() {
        let f = KnownProblem::branin();
        let c = compare(
            &f,
            &Method::ALL,
            &MethodSettings::default(),
            InitialDesign::Lhs,
            12,
            24,
            &[0, 1],
        )
        .unwrap();
        assert_eq!(c.runs.len(), 6);
        for seed in [0, 1] {
            let runs: Vec<&MethodRun> = c.runs.iter().filter(|r| r.seed == seed).collect();
            for r in &runs {
                assert_eq!(
                    r.history[..12],
                    runs[0].history[..12],
                    "same initial design"
                );
                assert!(r.history.len() <= 24);
                assert!(r.value >= c.best_value);
            }
        }
        // Each CMA-ES generation of 6 fits 12 remaining evaluations exactly.
        assert!(c.runs.iter().all(|r| r.history.len() == 24));
        for (s, curve) in c.summaries.iter().zip(&c.curves) {
            assert_eq!(curve.evaluations.len(), 24);
            let last = curve.min[23].unwrap();
            assert_eq!(last, s.best.iter().copied().fold(f64::INFINITY, f64::min));
            for w in curve.max.windows(2) {
                assert!(w[1].unwrap() <= w[0].unwrap());
            }
        }
        // The method that found the best value reached the level.
        let winner = c
            .summaries
            .iter()
            .find(|s| s.method == c.best_by.0)
            .unwrap();
        assert!(winner.evaluations_to_within.iter().any(Option::is_some));
        assert!(compare(
            &f,
            &[],
            &MethodSettings::default(),
            InitialDesign::Lhs,
            12,
            24,
            &[0]
        )
        .is_err());
        assert!(compare(
            &f,
            &Method::ALL,
            &MethodSettings::default(),
            InitialDesign::Lhs,
            12,
            12,
            &[0]
        )
        .is_err());
    }
}
