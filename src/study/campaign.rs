//! The optimisation campaign behind `rocs optimize` (the paper's Table 2 and Figs. 8–11):
//! minimise a contact-force statistic over design variables, per speed or jointly over the
//! speeds, by one or more [`Algorithm`]s, and verify every design by simulation at every speed.
//!
//! The optimisers are compared fairly (issue 13): for each of `repeats` seeds one initial design
//! (a maximin Latin hypercube without the box corners unless [`InitialDesign::LhsCorners`]) is
//! simulated once and given to every optimiser, which then spends the same `budget`
//! ([`crate::study::optimise::compare()`]). The best box corner (for D ≤ 6) and the paper's
//! Table 2 point are simulated beside the optima as references.
//!
//! To add an optimiser: a variant of [`Algorithm`] (its name and its run in
//! `Algorithm::run`), and, if it should be selectable on its own or in a group, a variant of
//! [`Method`] listing it in [`Method::algorithms`]. Everything else (verification, tables,
//! figures, cost to a common level) follows.

use super::objective::SimulationObjective;
use super::optimise::compare::{self as comparison, Comparison, MethodDetail, MethodSettings};
use super::optimise::design::{corners, corners_fit};
use super::optimise::ego::EgoIteration;
use super::optimise::{
    best_evaluated, evaluate_points, GenerationRecord, InitialDesign, NnGa, NnGaIteration,
    Objective, ObjectiveError,
};
use super::runner::Progress;
use super::space::{Parameter, Space};
use super::StudyError;
use crate::case::CaseTree;
use crate::published;
use crate::simulation::{self, Quantity, Run, SpeedSummary};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which optimisers a campaign runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Neural-network committee minimised by a GA in a trust region, candidates simulated.
    NnGa,
    /// Bayesian optimisation: Gaussian process + expected improvement (egobox).
    Ego,
    /// CMA-ES directly on the simulator, from the initial design's best point.
    Direct,
    /// NN-GA and CMA-ES.
    Both,
    /// NN-GA, EGO and CMA-ES.
    All,
}

/// One optimiser of a campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// NN surrogate + GA ([`NnGa`]).
    NnGa,
    /// GP + expected improvement ([`crate::study::optimise::Ego`]).
    Ego,
    /// CMA-ES on the simulator ([`crate::study::optimise::CmaEs`]).
    Direct,
}

impl Method {
    /// The optimisers run, in order.
    pub fn algorithms(&self) -> &'static [Algorithm] {
        match self {
            Method::NnGa => &[Algorithm::NnGa],
            Method::Ego => &[Algorithm::Ego],
            Method::Direct => &[Algorithm::Direct],
            Method::Both => &[Algorithm::NnGa, Algorithm::Direct],
            Method::All => &[Algorithm::NnGa, Algorithm::Ego, Algorithm::Direct],
        }
    }
}

/// Largest [`CampaignSpec::budget`]: 100 times the default of `rocs optimize` (100).
pub const MAX_BUDGET: usize = 10_000;
/// Largest [`CampaignSpec::repeats`]: 100 seeds (the default is 1).
pub const MAX_REPEATS: usize = 100;

/// What a campaign does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSpec {
    /// The effective case (TOML).
    pub case_toml: String,
    /// Design variables and their box.
    pub space: Space,
    /// Speeds [km/h]; every design is verified at each.
    pub speeds_kmh: Vec<f64>,
    /// Quantity minimised (`min` and `stat_min` are maximised).
    pub quantity: Quantity,
    /// One design for all speeds (the weighted mean), instead of one per speed.
    pub joint: bool,
    /// Weights of the speeds with `joint`; empty: equal. Must be empty without `joint`.
    pub weights: Vec<f64>,
    /// Optimisers.
    pub method: Method,
    /// Objective evaluations per optimiser and target (an evaluation is one simulation per
    /// speed of the target), in `1..=MAX_BUDGET`.
    pub budget: usize,
    /// Points of the initial design shared by the optimisers (below the budget).
    pub initial: usize,
    /// Kind of initial design.
    pub initial_design: InitialDesign,
    /// Seeds per optimiser: `seed`, `seed + 1`, …, in `1..=MAX_REPEATS`.
    pub repeats: usize,
    /// Seed of the first repeat (initial design and optimisers).
    pub seed: u64,
}

/// A verified design, as `optimum.json` and `optimum.csv` hold it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignRow {
    /// The target: its speeds, e.g. "120 km/h" or "90 km/h + 120 km/h".
    pub target: String,
    /// "nominal", "paper Table 2", "best corner", "rocs nn-ga", "rocs direct".
    pub design: String,
    /// Values of the design variables \[SI\].
    pub values: Vec<f64>,
    /// Evaluations the optimiser used (0 for designs not found by an optimiser).
    pub evaluations: usize,
    /// The target's objective (weighted mean of the quantity over its speeds).
    pub objective: f64,
    /// Statistics at every speed of the campaign.
    pub summaries: Vec<SpeedSummary>,
}

/// The log of one optimiser on one target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method")]
pub enum MethodLog {
    /// NN-GA iterations (values signed so that smaller is better).
    #[serde(rename = "nn-ga")]
    NnGa {
        /// The iterations.
        iterations: Vec<NnGaIteration>,
    },
    /// CMA-ES generations (values signed so that smaller is better).
    #[serde(rename = "direct")]
    Direct {
        /// The generations.
        history: Vec<GenerationRecord>,
    },
    /// EGO iterations (values signed so that smaller is better).
    #[serde(rename = "ego")]
    Ego {
        /// The iterations.
        iterations: Vec<EgoIteration>,
    },
}

/// Simulations each optimiser needed to reach the level every optimiser reached.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CommonLevel {
    /// The level: within 1 % of the best value any run found (in the quantity's sign).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<f64>,
    /// Simulations per optimiser name.
    #[serde(flatten)]
    pub simulations: BTreeMap<String, usize>,
}

/// The optimisers' logs of one target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetLog {
    /// The target.
    pub target: String,
    /// One log per optimiser.
    pub optimisers: Vec<MethodLog>,
    /// Median simulations each optimiser needed to come within 1 % of the best value any run
    /// found (with two or more optimisers; an optimiser whose median seed never did is absent).
    pub simulations_to_common_level: CommonLevel,
    /// The full comparison: every run of every seed, convergence curves, evaluations to within
    /// 1 % (values signed so that smaller is better).
    pub comparison: Comparison,
}

/// A design with its full runs at every speed (for the figures; not serialised).
#[derive(Debug, Clone)]
pub struct VerifiedDesign {
    /// Its label.
    pub label: String,
    /// Values \[SI\].
    pub x: Vec<f64>,
    /// One run per speed of the campaign.
    pub runs: Vec<Run>,
    /// Evaluations the optimiser used.
    pub evaluations: usize,
}

/// The best optimiser design of a target and the nominal design.
#[derive(Debug, Clone)]
pub struct TargetBest {
    /// (speed [km/h], weight) of the target.
    pub target: Vec<(f64, f64)>,
    /// The best design an optimiser found.
    pub optimum: VerifiedDesign,
    /// The nominal design.
    pub nominal: VerifiedDesign,
}

/// The result of a campaign, as `optimum.json` holds it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OptimisationResult {
    /// rocs version that made it.
    pub rocs_version: String,
    /// The design variables.
    pub variables: Vec<Parameter>,
    /// The quantity optimised.
    pub objective: Quantity,
    /// Speeds [km/h] at which every design was verified.
    #[serde(default)]
    pub speeds_kmh: Vec<f64>,
    /// Every verified design of every target.
    pub designs: Vec<DesignRow>,
    /// The optimisers' logs per target.
    pub optimisers: Vec<TargetLog>,
    /// The best design of each target with its runs (for the figures); not serialised.
    #[serde(skip)]
    pub best: Vec<TargetBest>,
}

impl OptimisationResult {
    /// The best design of the single-speed target of the highest speed (the cross-speed check
    /// of Fig. 11).
    pub fn highest_single_speed(&self) -> Option<&TargetBest> {
        self.best
            .iter()
            .filter(|b| b.target.len() == 1)
            .max_by(|a, b| a.target[0].0.total_cmp(&b.target[0].0))
    }
}

/// The label of a target: "90 km/h + 120 km/h".
pub fn target_label(target: &[(f64, f64)]) -> String {
    target
        .iter()
        .map(|(v, _)| format!("{v} km/h"))
        .collect::<Vec<_>>()
        .join(" + ")
}

fn setting(name: &str, value: impl ToString, allowed: impl Into<String>) -> StudyError {
    StudyError::Setting {
        setting: name.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Fewest points of the initial design `method` needs for `dimension` design variables: what
/// the NN-GA's committee needs when the NN-GA runs (the methods of one campaign share the
/// design), D + 2 otherwise.
pub fn required_initial(method: Method, dimension: usize) -> usize {
    if method.algorithms().contains(&Algorithm::NnGa) {
        NnGa::default().required_initial(dimension)
    } else {
        dimension + 2
    }
}

/// Default size of the initial design of `method` for `dimension` design variables and
/// `budget` evaluations: 5 D points, at most half the budget, at least what the method needs
/// ([`required_initial`]; until session 15 the NN-GA's need for every method, so DIRECT on
/// one variable with a budget of 6 was refused for an initial design of 7 it did not need).
pub fn default_initial(method: Method, dimension: usize, budget: usize) -> usize {
    (5 * dimension)
        .min(budget / 2)
        .max(required_initial(method, dimension))
}

/// The targets of a valid `spec`: one per speed, or one joint target with the weights.
/// Checks every setting, before any simulation.
pub fn validate(spec: &CampaignSpec) -> Result<Vec<Vec<(f64, f64)>>, StudyError> {
    let speeds = &spec.speeds_kmh;
    if speeds.is_empty() || speeds.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(setting(
            "speeds",
            format!("{speeds:?}"),
            "one or more speeds > 0",
        ));
    }
    if spec.budget == 0 {
        return Err(setting(
            "budget",
            0,
            "at least 1 evaluation (NN-GA needs more than its initial design)",
        ));
    }
    if spec.budget > MAX_BUDGET {
        return Err(setting(
            "budget",
            spec.budget,
            format!("at most {MAX_BUDGET} evaluations per method and target"),
        ));
    }
    let d = spec.space.dimension();
    let needed = required_initial(spec.method, d);
    if spec.budget <= needed {
        return Err(setting(
            "budget",
            spec.budget,
            format!(
                "at least {}: the method needs an initial design of {needed} points for D = {d} \
design variables, and evaluations after it",
                needed + 1
            ),
        ));
    }
    if !(spec.initial >= needed && spec.initial < spec.budget) {
        return Err(setting(
            "initial design",
            spec.initial,
            format!(
                "at least {needed} points for {d} variables and below the budget ({})",
                spec.budget
            ),
        ));
    }
    if spec.initial_design == InitialDesign::LhsCorners && !corners_fit(d, spec.initial) {
        return Err(setting(
            "initial design",
            spec.initial,
            format!(
                "more than the 2^D + 1 = {} corners and centre, with D = {d} <= 6 variables",
                1usize.checked_shl(d as u32).map_or(usize::MAX, |n| n + 1)
            ),
        ));
    }
    if !(1..=MAX_REPEATS).contains(&spec.repeats) {
        return Err(setting(
            "repeats",
            spec.repeats,
            format!("in 1..={MAX_REPEATS} seeds per method"),
        ));
    }
    if !spec.joint && !spec.weights.is_empty() {
        return Err(setting(
            "weights",
            format!("{:?}", spec.weights),
            "given only with a joint optimisation (--joint): without it each speed is \
optimised on its own and weights have no meaning",
        ));
    }
    let weights = if spec.weights.is_empty() {
        vec![1.0; speeds.len()]
    } else {
        spec.weights.clone()
    };
    if weights.len() != speeds.len() || weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(setting(
            "weights",
            format!("{weights:?}"),
            format!("{} positive weights, one per speed", speeds.len()),
        ));
    }
    Ok(if spec.joint {
        vec![speeds.iter().copied().zip(weights).collect()]
    } else {
        speeds.iter().map(|&v| vec![(v, 1.0)]).collect()
    })
}

/// The objective signed so that it is minimised.
struct Signed<'a> {
    inner: &'a SimulationObjective<'a>,
    sign: f64,
}

impl Objective for Signed<'_> {
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        self.inner.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        self.inner.evaluate(x).map(|v| self.sign * v)
    }
    fn cancelled(&self) -> bool {
        self.inner.cancelled()
    }
}

impl Algorithm {
    /// Its name in labels and file names.
    pub fn name(&self) -> &'static str {
        match self {
            Algorithm::NnGa => "nn-ga",
            Algorithm::Ego => "ego",
            Algorithm::Direct => "direct",
        }
    }

    fn method(&self) -> comparison::Method {
        match self {
            Algorithm::NnGa => comparison::Method::NnGa,
            Algorithm::Ego => comparison::Method::Ego,
            Algorithm::Direct => comparison::Method::CmaEs,
        }
    }

    fn of(method: comparison::Method) -> Algorithm {
        match method {
            comparison::Method::NnGa => Algorithm::NnGa,
            comparison::Method::Ego => Algorithm::Ego,
            comparison::Method::CmaEs => Algorithm::Direct,
        }
    }
}

/// The paper's Table 2 point for a single-speed target, when the variables are its five and
/// the point lies in the box.
fn paper_point(space: &Space, target: &[(f64, f64)]) -> Option<Vec<f64>> {
    let paths: Vec<&str> = space.parameters.iter().map(|p| p.path.as_str()).collect();
    if target.len() != 1 || paths != published::TABLE2_PATHS {
        return None;
    }
    let i = published::SPEEDS_KMH
        .iter()
        .position(|&v| v == target[0].0)?;
    let x = published::TABLE2_OPTIMUM[i].to_vec();
    space
        .parameters
        .iter()
        .zip(&x)
        .all(|(p, v)| *v >= p.lower && *v <= p.upper)
        .then_some(x)
}

/// Runs the campaign `spec`.
pub fn run(spec: &CampaignSpec, progress: &dyn Progress) -> Result<OptimisationResult, StudyError> {
    run_cancellable(spec, progress, &AtomicBool::new(false))
}

/// [`run`], stopped with [`StudyError::Cancelled`] soon after `cancel` is set (from another
/// thread: Ctrl-C in Python). The flag is checked before each target, each verification and
/// each evaluation of designs (box corners, the optimisers' comparison); the objective's
/// simulations stop within [`crate::solver::interaction::CANCEL_CHECK_STEPS`] steps and the
/// optimisers after their batch of evaluations in progress
/// ([`SimulationObjective::cancellable`]). So a cancel is answered within about one
/// simulation's first steps or one surrogate iteration, whatever stage the campaign is in.
/// Unset, the result is [`run`]'s, bit for bit.
pub fn run_cancellable(
    spec: &CampaignSpec,
    progress: &dyn Progress,
    cancel: &AtomicBool,
) -> Result<OptimisationResult, StudyError> {
    let targets = validate(spec)?;
    let check = || {
        if cancel.load(Ordering::Relaxed) {
            Err(StudyError::Cancelled)
        } else {
            Ok(())
        }
    };
    // A failure once the flag is set is the cancel's (a stopped simulation, an optimiser that
    // stopped), not a failed run of the campaign.
    let or_cancelled = |err: StudyError| match check() {
        Ok(()) => err,
        Err(cancelled) => cancelled,
    };
    let mut tree = CaseTree::reference();
    tree.merge_toml(&spec.case_toml, "campaign case")?;
    let speeds = &spec.speeds_kmh;
    let sign = if spec.quantity.maximised() { -1.0 } else { 1.0 };
    let nominal_x: Vec<f64> = spec.space.parameters.iter().map(|p| p.nominal).collect();
    let mut rows = Vec::new();
    let mut logs = Vec::new();
    let mut best = Vec::new();
    for target in &targets {
        check()?;
        let label = target_label(target);
        let inner = SimulationObjective::new(
            tree.clone(),
            spec.space.clone(),
            target.clone(),
            spec.quantity,
        )
        .cancellable(cancel);
        let objective = Signed {
            inner: &inner,
            sign,
        };
        let verify = |name: &str, x: &[f64], evaluations| -> Result<VerifiedDesign, StudyError> {
            check()?;
            let case = spec.space.case(&tree, x)?;
            let runs =
                simulation::run_speeds_cancellable(&case, speeds, cancel).map_err(|source| {
                    or_cancelled(StudyError::Simulation {
                        context: format!("verifying {name} of {label}"),
                        source,
                    })
                })?;
            Ok(VerifiedDesign {
                label: name.into(),
                x: x.to_vec(),
                runs,
                evaluations,
            })
        };
        let mut designs = vec![verify("nominal", &nominal_x, 0)?];
        if let Some(paper) = paper_point(&spec.space, target) {
            designs.push(verify("paper Table 2", &paper, 0)?);
        }
        let d = spec.space.dimension();
        if corners_fit(d, (1usize << d) + 1) {
            // The best corner of the box: a reference, simulated outside every budget.
            check()?;
            let cs =
                evaluate_points(&objective, corners(objective.bounds())).map_err(|source| {
                    or_cancelled(StudyError::Optimise {
                        method: "best corner".into(),
                        source,
                    })
                })?;
            if let Some((i, v)) = best_evaluated(&cs) {
                progress.note(&format!(
                    "[{label}] best of the {} box corners: {:.3}",
                    cs.len(),
                    sign * v
                ));
                designs.push(verify("best corner", &cs[i].x, 0)?);
            }
        }
        let methods: Vec<comparison::Method> = spec
            .method
            .algorithms()
            .iter()
            .map(Algorithm::method)
            .collect();
        let seeds: Vec<u64> = (0..spec.repeats as u64)
            .map(|r| spec.seed.wrapping_add(r))
            .collect();
        let before = inner.simulations();
        check()?;
        let c = comparison::compare(
            &objective,
            &methods,
            &MethodSettings::default(),
            spec.initial_design,
            spec.initial,
            spec.budget,
            &seeds,
        )
        .map_err(|source| {
            or_cancelled(StudyError::Optimise {
                method: methods
                    .iter()
                    .map(|m| m.name())
                    .collect::<Vec<_>>()
                    .join(", "),
                source,
            })
        })?;
        progress.note(&format!(
            "[{label}] {} simulations for {} runs of {} evaluations from a {}-point {} design",
            inner.simulations() - before,
            c.runs.len(),
            spec.budget,
            spec.initial,
            spec.initial_design.name()
        ));
        let mut method_logs = Vec::new();
        for m in &methods {
            let algorithm = Algorithm::of(*m);
            let runs: Vec<_> = c.runs.iter().filter(|r| r.method == *m).collect();
            for r in &runs {
                progress.note(&format!(
                    "[{label}] {} seed {}: best {:.3} in {} evaluations",
                    algorithm.name(),
                    r.seed,
                    sign * r.value,
                    r.history.len()
                ));
            }
            if let Some(MethodDetail::NnGa(iterations)) = runs.first().map(|r| &r.detail) {
                for it in iterations {
                    let cands: Vec<String> = it
                        .candidates
                        .iter()
                        .map(|c| {
                            format!(
                                "predicted {:.3}, simulated {}",
                                sign * c.predicted,
                                c.simulated
                                    .map_or("failed".into(), |v| format!("{:.3}", sign * v))
                            )
                        })
                        .collect();
                    progress.note(&format!(
                        "[{label}] nn-ga seed {} iteration {:2}: {} evaluations, {}-fold CV R² {}, RMSE {:.3}, trust region {:.3}; {}; best {:.3}",
                        seeds[0],
                        it.iteration,
                        it.evaluations,
                        it.surrogate.folds,
                        it.surrogate.cv_r2.map_or("-".into(), |r| format!("{r:.3}")),
                        it.surrogate.cv_rmse,
                        it.trust,
                        cands.join("; "),
                        sign * it.best_so_far
                    ));
                }
            }
            // The method's best design over the seeds, verified at every speed.
            if let Some(best_run) = runs.iter().min_by(|a, b| a.value.total_cmp(&b.value)) {
                designs.push(verify(
                    &format!("rocs {}", algorithm.name()),
                    &best_run.x,
                    best_run.history.len() * target.len(),
                )?);
                method_logs.push(match &best_run.detail {
                    MethodDetail::NnGa(iterations) => MethodLog::NnGa {
                        iterations: iterations.clone(),
                    },
                    MethodDetail::Ego(iterations) => MethodLog::Ego {
                        iterations: iterations.clone(),
                    },
                    MethodDetail::CmaEs(history) => MethodLog::Direct {
                        history: history.clone(),
                    },
                });
            }
        }
        // Objective of each design over the target (verified simulations), signed.
        let score = |d: &VerifiedDesign| -> f64 {
            let (mut s, mut w) = (0.0, 0.0);
            for (v, weight) in target {
                let i = speeds.iter().position(|s| s == v).expect("target speed");
                s += weight * sign * spec.quantity.of(&d.runs[i].summary);
                w += weight;
            }
            s / w
        };
        let best_index = designs
            .iter()
            .enumerate()
            .filter(|(_, d)| d.label.starts_with("rocs"))
            .min_by(|a, b| score(a.1).total_cmp(&score(b.1)))
            .map(|(i, _)| i);
        for d in &designs {
            rows.push(DesignRow {
                target: label.clone(),
                design: d.label.clone(),
                values: d.x.clone(),
                evaluations: d.evaluations,
                objective: score(d) * sign,
                summaries: d.runs.iter().map(|r| r.summary.clone()).collect(),
            });
        }
        let mut cost = CommonLevel::default();
        if methods.len() >= 2 {
            for summary in &c.summaries {
                if let Some(n) = summary.median_evaluations_to_within {
                    cost.simulations.insert(
                        Algorithm::of(summary.method).name().to_string(),
                        (n * target.len() as f64).ceil() as usize,
                    );
                }
            }
            cost.level = Some(sign * c.level);
            progress.note(&format!(
                "[{label}] median simulations to come within 1 % of the best {} = {:.3} ({} seeds): {}",
                spec.quantity.column(),
                sign * c.level,
                c.seeds.len(),
                c.summaries
                    .iter()
                    .map(|s| format!(
                        "{} {}",
                        Algorithm::of(s.method).name(),
                        s.median_evaluations_to_within
                            .map_or("not reached".into(), |n| format!(
                                "{}",
                                (n * target.len() as f64).ceil()
                            ))
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        logs.push(TargetLog {
            target: label.clone(),
            optimisers: method_logs,
            simulations_to_common_level: cost,
            comparison: c,
        });
        if let Some(b) = best_index {
            best.push(TargetBest {
                target: target.clone(),
                optimum: designs.swap_remove(b),
                nominal: designs.swap_remove(0),
            });
        }
    }
    Ok(OptimisationResult {
        rocs_version: env!("CARGO_PKG_VERSION").into(),
        variables: spec.space.parameters.clone(),
        objective: spec.quantity,
        speeds_kmh: speeds.clone(),
        designs: rows,
        optimisers: logs,
        best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::NoProgress;

    fn spec() -> CampaignSpec {
        let tree = CaseTree::reference();
        CampaignSpec {
            case_toml: tree.to_toml_string(),
            space: Space::builtin("paper5", &tree).unwrap(),
            speeds_kmh: vec![90.0, 120.0],
            quantity: Quantity::Std,
            joint: false,
            weights: Vec::new(),
            method: Method::Direct,
            budget: 100,
            initial: 25,
            initial_design: InitialDesign::Lhs,
            repeats: 1,
            seed: 0,
        }
    }

    /// A campaign small enough to run several times in a test: one variable (m1) on 8 spans
    /// at one speed, CMA-ES with a budget of 6 (and the 2 box corners, the verifications).
    fn small_spec() -> CampaignSpec {
        let tree = CaseTree::short_reference();
        let m1 = "[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n";
        CampaignSpec {
            case_toml: tree.to_toml_string(),
            space: Space::from_toml(m1, "space", &tree).unwrap(),
            speeds_kmh: vec![120.0],
            budget: 6,
            initial: default_initial(Method::Direct, 1, 6),
            ..spec()
        }
    }

    /// Set before the call, the campaign returns `StudyError::Cancelled` (not an input error)
    /// before its first simulation. (That an unset flag changes nothing is the solver's test,
    /// `a_cancelled_run_stops_at_the_first_check`, and the objective's: `run` is this function
    /// with an unset flag, so comparing the two could not fail.)
    ///
    /// The campaign notes its first stage once the box corners are simulated, so a cancelled
    /// one notes nothing; and it takes a small part of the whole campaign's time (its 10-odd
    /// simulations). The factor is 5, not 20 as until session 21: single runs got faster
    /// (issue 12: a run alone solves its rail in the SIMD lanes), the whole campaign with them
    /// (68 ms against 4 ms for the cancelled call, once, with another process on the machine:
    /// a failure at 20), while the parsing and validation before the first check did not; a
    /// cancel that did not stop the campaign takes the whole time.
    #[test]
    fn a_cancelled_campaign_stops_before_simulating() {
        let spec = small_spec();
        let started = std::time::Instant::now();
        run(&spec, &NoProgress).unwrap();
        let whole = started.elapsed();
        let cancel = AtomicBool::new(true);
        let progress = CancelOnNote {
            cancel: &cancel,
            notes: Default::default(),
        };
        let started = std::time::Instant::now();
        let err = run_cancellable(&spec, &progress, &cancel).unwrap_err();
        let cancelled = started.elapsed();
        assert!(matches!(err, StudyError::Cancelled), "{err}");
        assert!(!err.is_input_error());
        let notes = progress.notes.into_inner().unwrap();
        assert!(notes.is_empty(), "{notes:?}");
        assert!(
            cancelled * 5 < whole,
            "cancelled in {cancelled:?}, the whole campaign took {whole:?}"
        );
    }

    /// Sets the flag on the campaign's first note (after the box corners are evaluated) and
    /// keeps the notes.
    struct CancelOnNote<'a> {
        cancel: &'a AtomicBool,
        notes: std::sync::Mutex<Vec<String>>,
    }

    impl Progress for CancelOnNote<'_> {
        fn note(&self, text: &str) {
            self.cancel.store(true, Ordering::Relaxed);
            self.notes.lock().unwrap().push(text.into());
        }
    }

    /// A flag set between two stages stops the campaign at the next one: the best corner's
    /// verification returns `Cancelled`, and the optimisers (which note their simulations
    /// when they end) never run.
    #[test]
    fn a_flag_set_between_stages_stops_the_campaign_at_the_next() {
        let cancel = AtomicBool::new(false);
        let progress = CancelOnNote {
            cancel: &cancel,
            notes: Default::default(),
        };
        let err = run_cancellable(&small_spec(), &progress, &cancel).unwrap_err();
        assert!(matches!(err, StudyError::Cancelled), "{err}");
        let notes = progress.notes.into_inner().unwrap();
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].contains("box corners"), "{notes:?}");
    }

    /// Weights without `joint` were silently ignored; a budget or a number of seeds without
    /// bound ran without end. Each is refused naming the setting, the value and the range.
    #[test]
    fn weights_need_joint_and_budget_and_repeats_are_bounded() {
        assert!(validate(&spec()).is_ok());
        let refused = |s: CampaignSpec, needle: &str| {
            let e = validate(&s).unwrap_err();
            assert!(e.is_input_error(), "{e}");
            assert!(e.to_string().contains(needle), "{needle:?} not in {e}");
        };
        refused(
            CampaignSpec {
                weights: vec![1.0, 2.0],
                ..spec()
            },
            "`weights` = [1.0, 2.0]: must be given only with a joint optimisation (--joint)",
        );
        let joint = CampaignSpec {
            joint: true,
            weights: vec![1.0, 2.0],
            ..spec()
        };
        assert_eq!(
            validate(&joint).unwrap(),
            vec![vec![(90.0, 1.0), (120.0, 2.0)]]
        );
        refused(
            CampaignSpec {
                budget: MAX_BUDGET + 1,
                ..spec()
            },
            "`budget` = 10001: must be at most 10000 evaluations",
        );
        assert!(validate(&CampaignSpec {
            budget: MAX_BUDGET,
            ..spec()
        })
        .is_ok());
        refused(
            CampaignSpec {
                repeats: MAX_REPEATS + 1,
                ..spec()
            },
            "`repeats` = 101: must be in 1..=100",
        );
        refused(
            CampaignSpec {
                repeats: 0,
                ..spec()
            },
            "`repeats` = 0: must be in 1..=100",
        );
        assert!(validate(&CampaignSpec {
            repeats: MAX_REPEATS,
            ..spec()
        })
        .is_ok());
    }
}
