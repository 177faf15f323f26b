//! Bounded, derivative-free minimisation of (possibly simulation-backed)
//! objectives.
//!
//! The design follows the `argmin` separation of concerns:
//!
//! * a **problem** implements [`Objective`] (dimension, box bounds and a
//!   fallible evaluation; [`Objective::evaluate_batch`] lets expensive
//!   objectives evaluate a whole generation in parallel);
//! * an **algorithm** is a settings value built with validating builders
//!   (`with_population(self, n) -> Result<Self, OptimiseError>`) and run with
//!   [`Optimiser::minimise`]:
//!   * [`Ga`] — real-coded genetic algorithm (tournament selection,
//!     SBX crossover, polynomial mutation, elitism; Deb & Agrawal 1995);
//!   * [`CmaEs`] — (μ/μ_w, λ)-CMA-ES with optional IPOP
//!     restarts (Hansen 2016; Auger & Hansen 2005);
//! * the **outcome** is an [`OptimumResult`] (best point, value, counts,
//!   per-generation [`GenerationRecord`] history and a [`TerminationReason`]),
//!   or an [`OptimiseError`] when the run could not be started or produced
//!   nothing usable.
//!
//! # Failed evaluations
//!
//! An evaluation that returns `Err(ObjectiveError)` — or `Ok` with a
//! non-finite value — is *not* a panic and does not abort the run: it is
//! ranked as `+∞` and counted in [`OptimumResult::failed_evaluations`] and in
//! [`GenerationRecord::failed`]. Only a generation in which **every**
//! evaluation fails stops the run: with [`OptimiseError::AllEvaluationsFailed`]
//! if nothing has succeeded yet, otherwise with the best point found so far and
//! [`TerminationReason::AllEvaluationsFailed`].
//!
//! # Cancellation
//!
//! An objective whose evaluations were cancelled by its caller (a Ctrl-C, through a flag set
//! from another thread) says so with [`Objective::cancelled`]: every batch of evaluations is
//! followed by that check, and once it holds the optimisers stop with
//! [`OptimiseError::Cancelled`] instead of ranking the failed evaluations `+∞` and going on
//! (training surrogates, proposing points) until their budget is spent. An objective that is
//! never cancelled changes nothing: the check is one call per batch.
//!
//! # Determinism
//!
//! Every algorithm draws all its random numbers on the calling thread from a
//! seeded `ChaCha8Rng`, and only the objective evaluations run in parallel
//! (through the order-preserving [`Objective::evaluate_batch`]). The same
//! settings and seed therefore give a bit-identical [`OptimumResult`]
//! whatever the size of the rayon thread pool.
//!
//! # Surrogate-based methods and the comparison
//!
//! [`NnGa`] (a neural-network committee minimised by the GA inside a trust region) and [`Ego`]
//! (a Gaussian process with expected improvement, by the `egobox-ego` crate) spend a budget of
//! expensive evaluations *from a given, already evaluated initial design*
//! ([`design::initial_design`], [`evaluate_points`]), like a CMA-ES started from that design's
//! best point ([`compare::cmaes_from`]). [`compare::compare`] runs them with the same design,
//! budget and seeds and returns their convergence curves and the evaluations each needed to
//! come within 1 % of the best value any of them found.
//!
//! Test problems are in [`testfunctions`].

pub mod cmaes;
pub mod compare;
pub mod design;
pub mod ego;
pub mod ga;
pub mod nnga;
pub mod polish;
pub mod testfunctions;

pub use cmaes::CmaEs;
pub use compare::{compare, Comparison, Method, MethodRun};
pub use design::{initial_design, InitialDesign};
pub use ego::{Ego, EgoResult};
pub use ga::Ga;
pub use nnga::{NnGa, NnGaCandidate, NnGaIteration, NnGaResult};
pub use polish::{Polish, PolishStep};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Failure of a single objective evaluation (e.g. a simulation that did not
/// converge). It is ranked as `+∞` by the optimisers, never a panic.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("objective evaluation failed: {message}")]
pub struct ObjectiveError {
    /// Human-readable cause.
    pub message: String,
}

impl ObjectiveError {
    /// Builds an error carrying `message`.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

/// A bounded minimisation problem. `evaluate_batch` lets simulation-backed
/// objectives run in parallel.
pub trait Objective: Sync {
    /// Number of decision variables `D` (≥ 1).
    fn dimension(&self) -> usize;

    /// Box bounds `(lower, upper)`, one per variable; each must be finite with
    /// `lower < upper`. Checked by the optimisers before a run.
    fn bounds(&self) -> &[(f64, f64)];

    /// Objective value at `x` (`x.len() == dimension()`, inside the bounds).
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError>;

    /// Evaluates every point of `xs`; the result has the same length and
    /// order as `xs`. The default runs [`Objective::evaluate`] on the current
    /// rayon pool (`par_iter`, order-preserving).
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Result<f64, ObjectiveError>> {
        xs.par_iter().map(|x| self.evaluate(x)).collect()
    }

    /// Whether the caller has cancelled the evaluations: checked after every batch, the
    /// optimisers then stop with [`OptimiseError::Cancelled`] (see the module's
    /// "Cancellation"). Default: never. An objective that wraps another must forward it.
    fn cancelled(&self) -> bool {
        false
    }
}

/// A minimisation algorithm.
pub trait Optimiser {
    /// Minimises `objective` inside its bounds.
    fn minimise<O: Objective + ?Sized>(
        &self,
        objective: &O,
    ) -> Result<OptimumResult, OptimiseError>;
}

/// Why a run stopped.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TerminationReason {
    /// The evaluation budget would be exceeded by another generation.
    MaxEvaluations,
    /// The generation budget was reached.
    MaxGenerations,
    /// The best value did not improve by more than the stall tolerance for
    /// the configured number of generations (GA).
    Stalled,
    /// The range of recent and current function values fell below `tolfun`
    /// (CMA-ES, last restart).
    FunctionTolerance,
    /// The search distribution shrank below `tolx` (CMA-ES, last restart).
    StepTolerance,
    /// The covariance matrix became ill-conditioned (condition number above
    /// `1e14`) or lost positive definiteness (CMA-ES, last restart).
    IllConditioned,
    /// Every evaluation of a generation failed after earlier successes; the
    /// best point found so far is returned.
    AllEvaluationsFailed,
}

/// Statistics of one generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// Generation index, counted from 0 over the whole run (all restarts).
    pub generation: usize,
    /// Restart index (CMA-ES IPOP; always 0 for the GA).
    pub restart: usize,
    /// Total evaluations after this generation.
    pub evaluations: usize,
    /// Best (lowest) successful value of this generation (`+∞` if none).
    pub best: f64,
    /// Mean of the successful values of this generation (`+∞` if none).
    pub mean: f64,
    /// Best value found so far in the run.
    pub best_so_far: f64,
    /// Failed evaluations in this generation.
    pub failed: usize,
    /// Step size in normalised units (CMA-ES), `None` for the GA.
    pub sigma: Option<f64>,
}

/// Outcome of a successful run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimumResult {
    /// Best point found (inside the bounds).
    pub x: Vec<f64>,
    /// Objective value at `x`.
    pub value: f64,
    /// Objective evaluations performed (including failed ones).
    pub evaluations: usize,
    /// Evaluations that failed or returned a non-finite value.
    pub failed_evaluations: usize,
    /// Generations performed (including the initial population).
    pub generations: usize,
    /// One record per generation.
    pub history: Vec<GenerationRecord>,
    /// Why the run stopped.
    pub termination: TerminationReason,
}

/// Errors of the optimisers: bad settings, a malformed problem, or a run
/// that produced no successful evaluation.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimiseError {
    /// Occurs when a builder or run receives a setting outside its allowed
    /// range (e.g. a zero budget or population).
    #[error("invalid setting `{name}` = {value}: allowed {allowed}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Offending value, formatted.
        value: String,
        /// Allowed range.
        allowed: String,
    },
    /// Occurs when the objective reports `dimension() == 0`.
    #[error("invalid objective dimension 0: allowed 1 or more")]
    ZeroDimension,
    /// Occurs when `bounds().len()` differs from `dimension()`.
    #[error(
        "bounds length {found} does not match dimension {expected}: allowed exactly {expected}"
    )]
    BoundsLength {
        /// `dimension()`.
        expected: usize,
        /// `bounds().len()`.
        found: usize,
    },
    /// Occurs when a bound is non-finite or `lower >= upper`.
    #[error("invalid bounds[{index}] = ({lower}, {upper}): allowed finite with lower < upper")]
    InvalidBounds {
        /// Variable index.
        index: usize,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// Occurs when an initial point has the wrong number of coordinates.
    #[error("initial point has {found} coordinates: allowed exactly {expected}")]
    InitialPointLength {
        /// `dimension()`.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// Occurs when a coordinate of an initial point is non-finite or outside
    /// its bounds.
    #[error("initial point x0[{index}] = {value}: allowed [{lower}, {upper}]")]
    InitialPointOutOfBounds {
        /// Variable index.
        index: usize,
        /// Value given.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// Occurs when `evaluate_batch` returns a different number of results
    /// than points it was given.
    #[error(
        "evaluate_batch returned {found} results for {expected} points: allowed exactly {expected}"
    )]
    BatchLength {
        /// Points passed.
        expected: usize,
        /// Results returned.
        found: usize,
    },
    /// Occurs when the surrogate of the NN-GA loop cannot be trained (too few successful
    /// evaluations, constant outputs, a diverged training).
    #[error("surrogate training failed at iteration {iteration}: {message}")]
    Surrogate {
        /// Iteration of the loop.
        iteration: usize,
        /// The trainer's message.
        message: String,
    },
    /// Occurs when every evaluation of a generation failed and no evaluation
    /// of the run has succeeded yet.
    #[error("all {evaluations} evaluations failed (last error: {last_error})")]
    AllEvaluationsFailed {
        /// Evaluations attempted.
        evaluations: usize,
        /// Message of the last failure.
        last_error: String,
    },
    /// Occurs when the objective was cancelled by its caller ([`Objective::cancelled`]): the
    /// run stopped after the batch in which it saw it, with no result.
    #[error("cancelled by the objective's caller")]
    Cancelled,
}

/// One evaluated point: `value` is `None` when the evaluation failed or was not finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluated {
    /// The point.
    pub x: Vec<f64>,
    /// The objective value there (`None`: failed).
    pub value: Option<f64>,
}

/// Evaluates `points` as one batch (in parallel, order-preserving).
pub fn evaluate_points<O: Objective + ?Sized>(
    objective: &O,
    points: Vec<Vec<f64>>,
) -> Result<Vec<Evaluated>, OptimiseError> {
    let results = objective.evaluate_batch(&points);
    if objective.cancelled() {
        return Err(OptimiseError::Cancelled);
    }
    if results.len() != points.len() {
        return Err(OptimiseError::BatchLength {
            expected: points.len(),
            found: results.len(),
        });
    }
    Ok(points
        .into_iter()
        .zip(results)
        .map(|(x, r)| Evaluated {
            x,
            value: r.ok().filter(|v| v.is_finite()),
        })
        .collect())
}

/// Index and value of the lowest successful evaluation (first of equals).
pub fn best_evaluated(history: &[Evaluated]) -> Option<(usize, f64)> {
    history
        .iter()
        .enumerate()
        .filter_map(|(i, e)| e.value.map(|v| (i, v)))
        .fold(None, |best, (i, v)| match best {
            Some((_, b)) if b <= v => best,
            _ => Some((i, v)),
        })
}

/// Checks that a start of `start` evaluations fits `budget` and has at least `required`
/// successes.
pub(crate) fn check_start(
    start: &[Evaluated],
    budget: usize,
    required: usize,
) -> Result<(), OptimiseError> {
    if budget < start.len() {
        return Err(invalid(
            "budget",
            budget,
            format!(">= the initial design ({} evaluations)", start.len()),
        ));
    }
    let ok = start.iter().filter(|e| e.value.is_some()).count();
    if ok < required {
        return Err(OptimiseError::Surrogate {
            iteration: 0,
            message: format!(
                "only {ok} of {} initial evaluations succeeded: at least {required} needed",
                start.len()
            ),
        });
    }
    Ok(())
}

impl OptimiseError {
    /// Whether the input is at fault (a bad setting or problem: exit status 2) rather than the
    /// run (a failed training, every evaluation failed, a cancel: exit status 1).
    pub fn is_input_error(&self) -> bool {
        !matches!(
            self,
            OptimiseError::BatchLength { .. }
                | OptimiseError::Surrogate { .. }
                | OptimiseError::AllEvaluationsFailed { .. }
                | OptimiseError::Cancelled
        )
    }
}

/// Checks dimension and bounds of `objective`, returning the bounds.
pub fn validate_problem<O: Objective + ?Sized>(
    objective: &O,
) -> Result<Vec<(f64, f64)>, OptimiseError> {
    let d = objective.dimension();
    if d == 0 {
        return Err(OptimiseError::ZeroDimension);
    }
    let bounds = objective.bounds();
    if bounds.len() != d {
        return Err(OptimiseError::BoundsLength {
            expected: d,
            found: bounds.len(),
        });
    }
    for (index, &(lower, upper)) in bounds.iter().enumerate() {
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(OptimiseError::InvalidBounds {
                index,
                lower,
                upper,
            });
        }
    }
    Ok(bounds.to_vec())
}

/// Builds an [`OptimiseError::InvalidSetting`].
pub(crate) fn invalid(
    name: &'static str,
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> OptimiseError {
    OptimiseError::InvalidSetting {
        name,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Evaluation bookkeeping shared by the optimisers: counts evaluations and
/// failures, maps failures to `+∞` and tracks the best point.
pub(crate) struct Evaluator<'a, O: Objective + ?Sized> {
    objective: &'a O,
    pub(crate) evaluations: usize,
    pub(crate) failed: usize,
    last_error: Option<String>,
    pub(crate) best_x: Option<Vec<f64>>,
    pub(crate) best_value: f64,
}

/// Fitness values of one generation plus its summary.
pub(crate) struct BatchOutcome {
    pub(crate) values: Vec<f64>,
    pub(crate) failed: usize,
    pub(crate) best: f64,
    pub(crate) mean: f64,
}

impl<'a, O: Objective + ?Sized> Evaluator<'a, O> {
    pub(crate) fn new(objective: &'a O) -> Self {
        Self {
            objective,
            evaluations: 0,
            failed: 0,
            last_error: None,
            best_x: None,
            best_value: f64::INFINITY,
        }
    }

    /// Evaluates `xs` (one generation). Failures become `+∞`. Returns an error
    /// only for a malformed batch, or when the whole batch failed and nothing
    /// has ever succeeded.
    pub(crate) fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<BatchOutcome, OptimiseError> {
        let results = self.objective.evaluate_batch(xs);
        if self.objective.cancelled() {
            return Err(OptimiseError::Cancelled);
        }
        if results.len() != xs.len() {
            return Err(OptimiseError::BatchLength {
                expected: xs.len(),
                found: results.len(),
            });
        }
        self.evaluations += xs.len();
        let mut values = Vec::with_capacity(xs.len());
        let mut failed = 0;
        let mut best = f64::INFINITY;
        let mut sum = 0.0;
        for (x, r) in xs.iter().zip(results) {
            let v = match r {
                Ok(v) if v.is_finite() => v,
                Ok(v) => {
                    self.last_error = Some(format!("non-finite objective value {v}"));
                    failed += 1;
                    f64::INFINITY
                }
                Err(e) => {
                    self.last_error = Some(e.message);
                    failed += 1;
                    f64::INFINITY
                }
            };
            if v.is_finite() {
                sum += v;
                if v < best {
                    best = v;
                }
                if v < self.best_value {
                    self.best_value = v;
                    self.best_x = Some(x.clone());
                }
            }
            values.push(v);
        }
        self.failed += failed;
        if failed == xs.len() && self.best_x.is_none() {
            return Err(OptimiseError::AllEvaluationsFailed {
                evaluations: self.evaluations,
                last_error: self.last_error.clone().unwrap_or_default(),
            });
        }
        let ok = xs.len() - failed;
        let mean = if ok > 0 {
            sum / ok as f64
        } else {
            f64::INFINITY
        };
        Ok(BatchOutcome {
            values,
            failed,
            best,
            mean,
        })
    }

    /// Assembles the final result (requires at least one success, which
    /// [`Evaluator::evaluate`] guarantees after its first `Ok`).
    pub(crate) fn finish(
        self,
        generations: usize,
        history: Vec<GenerationRecord>,
        termination: TerminationReason,
    ) -> OptimumResult {
        OptimumResult {
            x: self.best_x.unwrap_or_default(),
            value: self.best_value,
            evaluations: self.evaluations,
            failed_evaluations: self.failed,
            generations,
            history,
            termination,
        }
    }
}

/// Standard normal deviate by the Box–Muller transform (one value per call,
/// two uniforms consumed), so that the random stream depends on nothing but
/// the seed.
pub(crate) fn standard_normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    // u1 in (0, 1] so that ln(u1) is finite.
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Flaky;
    impl Objective for Flaky {
        fn dimension(&self) -> usize {
            1
        }
        fn bounds(&self) -> &[(f64, f64)] {
            &[(0.0, 1.0)]
        }
        fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
            if x[0] < 0.5 {
                Err(ObjectiveError::new("left half fails"))
            } else if x[0] > 0.9 {
                Ok(f64::NAN)
            } else {
                Ok(x[0])
            }
        }
    }

    #[test]
    fn batch_is_order_preserving_and_failures_are_infinite() {
        let xs: Vec<Vec<f64>> = (0..100).map(|i| vec![i as f64 / 100.0]).collect();
        let mut ev = Evaluator::new(&Flaky);
        let out = ev.evaluate(&xs).unwrap();
        for (i, v) in out.values.iter().enumerate() {
            let x = i as f64 / 100.0;
            if (0.5..=0.9).contains(&x) {
                assert_eq!(*v, x);
            } else {
                assert_eq!(*v, f64::INFINITY);
            }
        }
        assert_eq!(out.failed, 50 + 9);
        assert_eq!(ev.best_value, 0.5);
    }

    #[test]
    fn all_failed_is_an_error() {
        let mut ev = Evaluator::new(&Flaky);
        let err = ev.evaluate(&[vec![0.1], vec![0.2]]).err().unwrap();
        assert!(matches!(
            err,
            OptimiseError::AllEvaluationsFailed { evaluations: 2, .. }
        ));
        assert!(err.to_string().contains("left half fails"));
    }

    struct BadBounds(Vec<(f64, f64)>, usize);
    impl Objective for BadBounds {
        fn dimension(&self) -> usize {
            self.1
        }
        fn bounds(&self) -> &[(f64, f64)] {
            &self.0
        }
        fn evaluate(&self, _x: &[f64]) -> Result<f64, ObjectiveError> {
            Ok(0.0)
        }
    }

    #[test]
    fn problem_validation() {
        assert_eq!(
            validate_problem(&BadBounds(vec![], 0)),
            Err(OptimiseError::ZeroDimension)
        );
        assert!(matches!(
            validate_problem(&BadBounds(vec![(0.0, 1.0)], 2)),
            Err(OptimiseError::BoundsLength {
                expected: 2,
                found: 1
            })
        ));
        for b in [
            (1.0, 0.0),
            (1.0, 1.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
        ] {
            let e = validate_problem(&BadBounds(vec![(0.0, 1.0), b], 2)).unwrap_err();
            assert!(matches!(e, OptimiseError::InvalidBounds { index: 1, .. }));
            assert!(e.to_string().contains("bounds[1]"));
        }
        assert!(validate_problem(&BadBounds(vec![(-1.0, 1.0)], 1)).is_ok());
    }
}
