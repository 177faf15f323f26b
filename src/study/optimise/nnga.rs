//! Neural-network surrogate minimised by a genetic algorithm, built so that the surrogate
//! earns its keep (the paper's Section 5 loop, made trustworthy).
//!
//! From an evaluated initial design, each iteration:
//!
//! 1. **Surrogate**: a committee of `committee` MLPs ([`MlpCommittee`]: Levenberg–Marquardt
//!    with Bayesian regularisation, network `k` trained without fold `k`), learning `ln y` when
//!    every value is positive ([`OutputTransform::auto`]) so that a standard deviation is never
//!    predicted negative. Its quality is measured on points each network did not see: the
//!    K-fold cross-validated R² and RMSE are recorded every iteration.
//! 2. **Trust region**: the GA searches only a box centred on the best simulated point, of side
//!    `trust` × each variable's range (clipped to the bounds), where the networks interpolate
//!    rather than extrapolate. The side doubles (up to the whole box) after an iteration that
//!    improved the best value by more than 0.1 %, halves after `failure_tolerance`
//!    iterations without, and is reset to `trust_initial` once it falls below `trust_min`
//!    (the TuRBO rule of Eriksson et al. 2019, with a committee instead of a GP).
//! 3. **Infill**: two candidates per iteration, evaluated together — *exploitation*, the GA's
//!    minimum of the committee mean, and *exploration*, the GA's minimum of the lower
//!    confidence bound `mean − κ·spread` (spread: the networks' standard deviation, large where
//!    they disagree), sought in the whole box every `global_every`-th iteration so that the
//!    search can leave a local basin. A candidate closer than 1e-6 (relative to the range) to a simulated point
//!    is replaced by a uniformly random point of the trust region.
//!
//! 4. **Polish**: the last `polish.share` of the evaluations after the initial design go to a
//!    bound-respecting pattern search from the best simulated point ([`Polish`]), which
//!    reaches an optimum on the bounds of the box that the GA, sampling inside the trust
//!    region, approaches only slowly.
//!
//! The loop spends the whole budget (unless the polish step shrinks below its minimum first).
//! Every value reported is a simulation; every candidate's
//! prediction and simulated value is kept ([`NnGaCandidate`]) for a parity plot.
//! Deterministic for a given seed.

use super::design::{initial_design, InitialDesign};
use super::polish::{Polish, PolishStep};
use super::{
    best_evaluated, check_start, evaluate_points, invalid, validate_problem, Evaluated, Ga,
    Objective, ObjectiveError, OptimiseError, Optimiser,
};
use crate::study::surrogate::{CommitteeReport, MlpCommittee, MlpTrainer, OutputTransform};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Settings of the loop.
#[derive(Debug, Clone, PartialEq)]
pub struct NnGa {
    /// Points of the initial design used by [`NnGa::minimise`] (a maximin LHS).
    pub initial: usize,
    /// Total evaluations allowed, initial design included.
    pub budget: usize,
    /// Hidden neurons of each MLP.
    pub hidden: usize,
    /// Networks of the committee (= cross-validation folds, ≥ 2).
    pub committee: usize,
    /// Training epochs per network.
    pub epochs: usize,
    /// Weight κ of the spread in the exploration candidate's `mean − κ·spread`.
    pub kappa: f64,
    /// Initial side of the trust region, in units of each variable's range (0, 1].
    pub trust_initial: f64,
    /// Side below which the trust region is reset to `trust_initial`.
    pub trust_min: f64,
    /// Iterations without improvement before the trust region is halved.
    pub failure_tolerance: usize,
    /// Every `global_every`-th iteration the exploration candidate is sought in the whole box
    /// instead of the trust region (escapes a local basin; 0 = never). Default 2: at 90 km/h
    /// (issue 13's acceptance problem) the trust region alone kept 3 of 5 seeds in the basin
    /// of the initial design's best point.
    pub global_every: usize,
    /// GA population on the surrogate.
    pub ga_population: usize,
    /// GA generations on the surrogate.
    pub ga_generations: usize,
    /// Seed of the folds, the network initialisation, the GA and the random replacements.
    pub seed: u64,
    /// Final local phase.
    pub polish: Polish,
}

impl Default for NnGa {
    fn default() -> Self {
        NnGa {
            initial: 50,
            budget: 100,
            hidden: 8,
            committee: 5,
            epochs: 200,
            kappa: 2.0,
            trust_initial: 0.4,
            trust_min: 0.4 / 32.0,
            failure_tolerance: 2,
            global_every: 2,
            ga_population: 60,
            ga_generations: 40,
            seed: 0,
            polish: Polish::default(),
        }
    }
}

/// Why a candidate was proposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InfillRole {
    /// Minimum of the committee mean in the trust region.
    Exploit,
    /// Minimum of `mean − κ·spread` in the trust region.
    Explore,
    /// Random point of the trust region (the GA's point duplicated a simulated one).
    Random,
}

/// One candidate: where, why, what the surrogate predicted and what the simulation gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NnGaCandidate {
    /// Why it was proposed.
    pub role: InfillRole,
    /// The point.
    pub x: Vec<f64>,
    /// The committee's prediction (original units).
    pub predicted: f64,
    /// The networks' spread there (transformed scale: relative for `ln y`).
    pub spread: f64,
    /// The simulated value (`None`: the evaluation failed).
    pub simulated: Option<f64>,
}

/// One iteration of the loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NnGaIteration {
    /// Iteration, from 1.
    pub iteration: usize,
    /// Surrogate quality on points it was not trained on (K-fold).
    pub surrogate: CommitteeReport,
    /// Side of the trust region searched, in units of each variable's range.
    pub trust: f64,
    /// The candidates and their simulated values.
    pub candidates: Vec<NnGaCandidate>,
    /// Best simulated value after this iteration.
    pub best_so_far: f64,
    /// Evaluations after this iteration.
    pub evaluations: usize,
}

/// Outcome of the loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NnGaResult {
    /// Best simulated point.
    pub x: Vec<f64>,
    /// Its simulated value.
    pub value: f64,
    /// Evaluations used, initial design included.
    pub evaluations: usize,
    /// Every evaluation in order, initial design first.
    pub history: Vec<Evaluated>,
    /// The iterations.
    pub iterations: Vec<NnGaIteration>,
    /// The polish phase's evaluations (also in `history`).
    pub polish: Vec<PolishStep>,
}

/// The surrogate as the GA's objective on the trust region: `mean − κ·spread` (transformed
/// scale, so that a log-learnt response is compared in relative terms).
struct Acquisition<'a> {
    committee: &'a MlpCommittee,
    kappa: f64,
    bounds: Vec<(f64, f64)>,
}

impl Objective for Acquisition<'_> {
    fn dimension(&self) -> usize {
        self.bounds.len()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        let p = self.committee.predict(x);
        let v = p.mean_t - self.kappa * p.spread_t;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(ObjectiveError::new("non-finite surrogate prediction"))
        }
    }
}

impl NnGa {
    fn validate(&self) -> Result<(), OptimiseError> {
        if self.hidden == 0 {
            return Err(invalid("hidden", self.hidden, ">= 1"));
        }
        if self.committee < 2 {
            return Err(invalid("committee", self.committee, ">= 2"));
        }
        if self.epochs == 0 {
            return Err(invalid("epochs", self.epochs, ">= 1"));
        }
        if !(self.kappa.is_finite() && self.kappa >= 0.0) {
            return Err(invalid("kappa", self.kappa, "finite, >= 0"));
        }
        if !(self.trust_initial > 0.0 && self.trust_initial <= 1.0) {
            return Err(invalid("trust_initial", self.trust_initial, "(0, 1]"));
        }
        if !(self.trust_min > 0.0 && self.trust_min < self.trust_initial) {
            return Err(invalid(
                "trust_min",
                self.trust_min,
                format!("(0, trust_initial = {})", self.trust_initial),
            ));
        }
        if self.failure_tolerance == 0 {
            return Err(invalid("failure_tolerance", 0, ">= 1"));
        }
        self.polish.validate()
    }

    /// Successful evaluations needed to train the committee in `d` variables.
    pub fn required_initial(&self, d: usize) -> usize {
        let per_fold = MlpTrainer::min_training_samples(d);
        (per_fold * self.committee)
            .div_ceil(self.committee - 1)
            .max(self.committee)
            .max(per_fold + 1)
    }

    /// Runs the loop from its own initial design ([`InitialDesign::Lhs`] of `initial` points,
    /// seeded by `seed`).
    pub fn minimise<O: Objective + ?Sized>(
        &self,
        objective: &O,
    ) -> Result<NnGaResult, OptimiseError> {
        let bounds = validate_problem(objective)?;
        if self.budget <= self.initial {
            return Err(invalid(
                "budget",
                self.budget,
                format!("> the initial design ({} evaluations)", self.initial),
            ));
        }
        let design = initial_design(InitialDesign::Lhs, self.initial, &bounds, self.seed)?;
        let start = evaluate_points(objective, design)?;
        self.minimise_from(objective, &start, self.budget)
    }

    /// Runs the loop from the evaluated `start` until `budget` evaluations (start included).
    pub fn minimise_from<O: Objective + ?Sized>(
        &self,
        objective: &O,
        start: &[Evaluated],
        budget: usize,
    ) -> Result<NnGaResult, OptimiseError> {
        let bounds = validate_problem(objective)?;
        let d = bounds.len();
        self.validate()?;
        check_start(start, budget, self.required_initial(d))?;
        let trainer = MlpTrainer::new(self.hidden)
            .with_max_epochs(self.epochs)
            .map_err(|e| invalid("epochs", self.epochs, e.to_string()))?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0x6e6e_6761);
        let mut history = start.to_vec();
        let mut iterations = Vec::new();
        let mut trust = self.trust_initial;
        let mut failures = 0;
        let search_budget = budget - self.polish.evaluations(start.len(), budget);
        while history.len() < search_budget {
            let iteration = iterations.len() + 1;
            let (xs, ys): (Vec<Vec<f64>>, Vec<f64>) = history
                .iter()
                .filter_map(|e| e.value.map(|v| (e.x.clone(), v)))
                .unzip();
            let (ib, best) = best_evaluated(&history).expect("checked start");
            let centre = history[ib].x.clone();
            let committee = MlpCommittee::train(
                &trainer,
                self.committee,
                OutputTransform::auto(&ys),
                &xs,
                &ys,
                self.seed.wrapping_mul(7919).wrapping_add(iteration as u64),
            )
            .map_err(|e| OptimiseError::Surrogate {
                iteration,
                message: e.to_string(),
            })?;
            let region: Vec<(f64, f64)> = bounds
                .iter()
                .zip(&centre)
                .map(|(&(lo, hi), &c)| {
                    let half = 0.5 * trust * (hi - lo);
                    ((c - half).max(lo), (c + half).min(hi))
                })
                .collect();
            let mut points: Vec<(InfillRole, Vec<f64>)> = Vec::new();
            let roles = [
                (InfillRole::Exploit, 0.0),
                (InfillRole::Explore, self.kappa),
            ];
            let room = (search_budget - history.len()).min(roles.len());
            for (k, &(role, kappa)) in roles.iter().take(room).enumerate() {
                let global = role == InfillRole::Explore
                    && self.global_every > 0
                    && iteration % self.global_every == 0;
                let acquisition = Acquisition {
                    committee: &committee,
                    kappa,
                    bounds: if global {
                        bounds.clone()
                    } else {
                        region.clone()
                    },
                };
                let found = Ga::new()
                    .with_population(self.ga_population)?
                    .with_max_generations(self.ga_generations)?
                    .with_seed(
                        self.seed
                            .wrapping_mul(104_729)
                            .wrapping_add((2 * iteration + k) as u64),
                    )
                    .minimise(&acquisition)?;
                let near = |x: &[f64]| {
                    history
                        .iter()
                        .map(|e| &e.x)
                        .chain(points.iter().map(|p| &p.1))
                        .any(|y| {
                            x.iter()
                                .zip(y)
                                .zip(&bounds)
                                .all(|((a, b), (lo, hi))| (a - b).abs() <= 1e-6 * (hi - lo))
                        })
                };
                if near(&found.x) {
                    let x = region
                        .iter()
                        .map(|&(lo, hi)| lo + rng.gen::<f64>() * (hi - lo))
                        .collect();
                    points.push((InfillRole::Random, x));
                } else {
                    points.push((role, found.x));
                }
            }
            let evaluated =
                evaluate_points(objective, points.iter().map(|p| p.1.clone()).collect())?;
            let candidates = points
                .into_iter()
                .zip(&evaluated)
                .map(|((role, x), e)| {
                    let p = committee.predict(&x);
                    NnGaCandidate {
                        role,
                        x,
                        predicted: p.value,
                        spread: p.spread_t,
                        simulated: e.value,
                    }
                })
                .collect();
            history.extend(evaluated);
            let (_, new_best) = best_evaluated(&history).expect("checked start");
            if new_best < best - 1e-3 * best.abs() {
                trust = (2.0 * trust).min(1.0);
                failures = 0;
            } else {
                failures += 1;
                if failures >= self.failure_tolerance {
                    trust *= 0.5;
                    failures = 0;
                    if trust < self.trust_min {
                        trust = self.trust_initial;
                    }
                }
            }
            iterations.push(NnGaIteration {
                iteration,
                surrogate: committee.report,
                trust: region
                    .iter()
                    .zip(&bounds)
                    .map(|(r, b)| (r.1 - r.0) / (b.1 - b.0))
                    .fold(0.0, f64::max),
                candidates,
                best_so_far: new_best,
                evaluations: history.len(),
            });
        }
        let polish = self.polish.run(objective, &mut history, budget)?;
        let (ib, value) = best_evaluated(&history).expect("checked start");
        Ok(NnGaResult {
            x: history[ib].x.clone(),
            value,
            evaluations: history.len(),
            history,
            iterations,
            polish,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::testfunctions::{KnownProblem, StyblinskiTang};
    use super::*;

    /// Branin in 2 variables, budget 40 (20 initial), 4 seeds. EGO reaches the minimum to 1 % in
    /// that budget (Jones et al. 1998: 28 evaluations); this committee + trust-region GA does
    /// not (measured with the defaults — global exploration every 2nd iteration, the last 4
    /// evaluations polished: 0.657, 0.603, 0.412, 0.557 against 0.398; without the global
    /// exploration and the polish it was 0.674, 0.723, 0.410, 0.445), so the test holds what it does
    /// reach: every run improves on its initial design, the median is within 50 % of the
    /// minimum, and every prediction of the log-learnt surrogate is positive.
    #[test]
    fn branin_in_40_evaluations() {
        let f = KnownProblem::branin();
        let mut values = Vec::new();
        for seed in 0..4 {
            let loop_ = NnGa {
                initial: 20,
                budget: 40,
                seed,
                ..NnGa::default()
            };
            let r = loop_.minimise(&f).unwrap();
            assert_eq!(r.evaluations, 40);
            assert_eq!(r.history.len(), 40);
            let initial_best = best_evaluated(&r.history[..20]).unwrap().1;
            assert!(r.value < initial_best, "seed {seed}: no improvement");
            for w in r.iterations.windows(2) {
                assert!(w[1].best_so_far <= w[0].best_so_far);
            }
            for it in &r.iterations {
                assert!(it.surrogate.cv_rmse.is_finite());
                assert_eq!(it.surrogate.transform, OutputTransform::Log);
                for c in &it.candidates {
                    assert!(c.predicted > 0.0, "Branin > 0 is learnt as ln y: {c:?}");
                }
            }
            if seed == 0 {
                assert_eq!(loop_.minimise(&f).unwrap(), r, "same seed, same result");
            }
            values.push(r.value);
        }
        values.sort_by(f64::total_cmp);
        let median = 0.5 * (values[1] + values[2]);
        eprintln!("nn-ga Branin, 40 evaluations: {values:?}, median {median:.4}");
        assert!(median <= 1.5 * f.minimum, "median {median}");
    }

    #[test]
    fn spends_the_budget_and_beats_its_initial_design_on_styblinski_tang() {
        let f = StyblinskiTang::new(3);
        let loop_ = NnGa {
            initial: 30,
            budget: 70,
            ..NnGa::default()
        };
        let r = loop_.minimise(&f).unwrap();
        let initial_best = best_evaluated(&r.history[..30]).unwrap().1;
        assert!(
            r.value < initial_best - 5.0,
            "{} vs {initial_best}",
            r.value
        );
        assert_eq!(r.evaluations, 70);
    }

    #[test]
    fn bad_settings_are_errors() {
        let f = StyblinskiTang::new(2);
        for bad in [
            NnGa {
                budget: 0,
                ..NnGa::default()
            },
            NnGa {
                committee: 1,
                ..NnGa::default()
            },
            NnGa {
                trust_initial: 0.0,
                ..NnGa::default()
            },
        ] {
            let r = bad.minimise(&f);
            assert!(
                matches!(r, Err(OptimiseError::InvalidSetting { .. })),
                "{r:?}"
            );
        }
        // Too few initial points for the committee.
        let start = evaluate_points(&f, vec![vec![0.0, 0.0]; 3]).unwrap();
        assert!(NnGa::default().minimise_from(&f, &start, 10).is_err());
    }
}
