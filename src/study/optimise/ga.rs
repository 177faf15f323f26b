//! Real-coded genetic algorithm for bounded minimisation.
//!
//! # Algorithm
//!
//! 1. **Initial population**: `N` points drawn uniformly in the box, evaluated
//!    as one batch.
//! 2. Each generation keeps the `n_e` best individuals unchanged (**elitism**,
//!    their fitness is reused, not re-evaluated) and breeds `N − n_e`
//!    children:
//!    * **tournament selection**: each parent is the best of `k` individuals
//!      drawn uniformly with replacement (ties: first drawn);
//!    * **simulated binary crossover** (SBX, Deb & Agrawal 1995, bounded form
//!      of Deb's NSGA-II code) with probability `p_c` per pair; within a
//!      crossed pair each gene is recombined with probability ½. For parents
//!      `y₁ < y₂` in `[l, u]`, `u ~ U(0,1)`:
//!      `β = 1 + 2 (y₁ − l)/(y₂ − y₁)`, `α = 2 − β^{−(η_c+1)}`,
//!      `β_q = (uα)^{1/(η_c+1)}` if `u ≤ 1/α`, else
//!      `β_q = (1/(2 − uα))^{1/(η_c+1)}`, child `c₁ = ½[(y₁+y₂) − β_q (y₂−y₁)]`
//!      (and symmetrically `c₂` with `β = 1 + 2(u − y₂)/(y₂ − y₁)`); the two
//!      children are swapped with probability ½;
//!    * **polynomial mutation** (Deb & Goyal 1996, bounded form) of each gene
//!      with probability `p_m` (default `1/D`): with `δ₁ = (y − l)/(u − l)`,
//!      `δ₂ = (u − y)/(u − l)`, `r ~ U(0,1)`, `e = η_m + 1`:
//!      `δ_q = [2r + (1 − 2r)(1 − δ₁)^e]^{1/e} − 1` if `r < ½`, else
//!      `δ_q = 1 − [2(1 − r) + 2(r − ½)(1 − δ₂)^e]^{1/e}`; `y ← y + δ_q (u − l)`.
//!
//!    Children are clamped to the box.
//! 3. The children are evaluated as one batch ([`Objective::evaluate_batch`]).
//!
//! # Termination
//!
//! The run stops at the first of: the generation budget (`max_generations`,
//! counting the initial population as generation 1); the evaluation budget
//! (`max_evaluations`: a generation is started only if it fits entirely);
//! **stall** — the best value has not improved by more than
//! `stall_tolerance` (absolute) for `stall_generations` consecutive
//! generations; or a generation whose evaluations all fail.
//!
//! # Defaults
//!
//! | setting | default |
//! | --- | --- |
//! | population `N` | 100 |
//! | tournament size `k` | 2 |
//! | crossover probability `p_c` | 0.9 |
//! | SBX index `η_c` | 15 |
//! | mutation index `η_m` | 20 |
//! | mutation probability `p_m` | `1/D` |
//! | elites `n_e` | 2 |
//! | `max_generations` | 200 |
//! | `max_evaluations` | none |
//! | `stall_generations` | 50 |
//! | `stall_tolerance` | 1e-12 |
//! | seed | 0 |
//!
//! # Determinism
//!
//! All random numbers come from one `ChaCha8Rng` on the calling thread, in a
//! fixed order; only the objective runs in parallel. Same seed → bit-identical
//! result for any rayon pool size.
//!
//! # References
//!
//! * K. Deb, R. B. Agrawal (1995), "Simulated binary crossover for continuous
//!   search space", Complex Systems 9, 115–148.
//! * K. Deb, M. Goyal (1996), "A combined genetic adaptive search (GeneAS)
//!   for engineering design", Computer Science and Informatics 26(4), 30–45.
//! * K. Deb (2000), "An efficient constraint handling method for genetic
//!   algorithms", CMAME 186, 311–338.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    invalid, validate_problem, Evaluator, GenerationRecord, Objective, OptimiseError, Optimiser,
    OptimumResult, TerminationReason,
};

/// Genetic-algorithm settings (see the module docs for the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ga {
    population: usize,
    tournament_size: usize,
    crossover_probability: f64,
    eta_crossover: f64,
    eta_mutation: f64,
    mutation_probability: Option<f64>,
    elites: usize,
    max_generations: Option<usize>,
    max_evaluations: Option<usize>,
    stall_generations: usize,
    stall_tolerance: f64,
    seed: u64,
}

impl Default for Ga {
    fn default() -> Self {
        Self {
            population: 100,
            tournament_size: 2,
            crossover_probability: 0.9,
            eta_crossover: 15.0,
            eta_mutation: 20.0,
            mutation_probability: None,
            elites: 2,
            max_generations: Some(200),
            max_evaluations: None,
            stall_generations: 50,
            stall_tolerance: 1e-12,
            seed: 0,
        }
    }
}

fn check_probability(name: &'static str, p: f64) -> Result<f64, OptimiseError> {
    if (0.0..=1.0).contains(&p) {
        Ok(p)
    } else {
        Err(invalid(name, p, "[0, 1]"))
    }
}

fn check_eta(name: &'static str, eta: f64) -> Result<f64, OptimiseError> {
    if eta.is_finite() && eta >= 0.0 {
        Ok(eta)
    } else {
        Err(invalid(name, eta, "finite, >= 0"))
    }
}

impl Ga {
    /// Settings with the documented defaults.
    pub fn new() -> Self {
        Self::default()
    }
    /// Population size `N` (≥ 2).
    pub fn with_population(mut self, n: usize) -> Result<Self, OptimiseError> {
        if n < 2 {
            return Err(invalid("population", n, ">= 2"));
        }
        self.population = n;
        Ok(self)
    }
    /// Tournament size `k` (≥ 1; 1 means random selection).
    pub fn with_tournament_size(mut self, k: usize) -> Result<Self, OptimiseError> {
        if k < 1 {
            return Err(invalid("tournament_size", k, ">= 1"));
        }
        self.tournament_size = k;
        Ok(self)
    }
    /// Crossover probability per pair, `p_c ∈ [0, 1]`.
    pub fn with_crossover_probability(mut self, p: f64) -> Result<Self, OptimiseError> {
        self.crossover_probability = check_probability("crossover_probability", p)?;
        Ok(self)
    }
    /// SBX distribution index `η_c ≥ 0` (larger: children closer to parents).
    pub fn with_eta_crossover(mut self, eta: f64) -> Result<Self, OptimiseError> {
        self.eta_crossover = check_eta("eta_crossover", eta)?;
        Ok(self)
    }
    /// Polynomial-mutation distribution index `η_m ≥ 0`.
    pub fn with_eta_mutation(mut self, eta: f64) -> Result<Self, OptimiseError> {
        self.eta_mutation = check_eta("eta_mutation", eta)?;
        Ok(self)
    }
    /// Per-gene mutation probability `p_m ∈ [0, 1]` (default `1/D`).
    pub fn with_mutation_probability(mut self, p: f64) -> Result<Self, OptimiseError> {
        self.mutation_probability = Some(check_probability("mutation_probability", p)?);
        Ok(self)
    }
    /// Number of elites `n_e` copied unchanged (must be `< population`,
    /// checked at run time).
    pub fn with_elites(mut self, n: usize) -> Self {
        self.elites = n;
        self
    }
    /// Generation budget (≥ 1; the initial population is generation 1).
    pub fn with_max_generations(mut self, g: usize) -> Result<Self, OptimiseError> {
        if g < 1 {
            return Err(invalid("max_generations", g, ">= 1"));
        }
        self.max_generations = Some(g);
        Ok(self)
    }
    /// Removes the generation budget (an evaluation budget must then be set).
    pub fn without_max_generations(mut self) -> Self {
        self.max_generations = None;
        self
    }
    /// Evaluation budget (≥ 1; must be ≥ `population`, checked at run time).
    pub fn with_max_evaluations(mut self, n: usize) -> Result<Self, OptimiseError> {
        if n < 1 {
            return Err(invalid("max_evaluations", n, ">= 1"));
        }
        self.max_evaluations = Some(n);
        Ok(self)
    }
    /// Stall criterion: stop after `g ≥ 1` generations without an improvement
    /// of the best value larger than `tolerance ≥ 0` (absolute).
    pub fn with_stall(mut self, g: usize, tolerance: f64) -> Result<Self, OptimiseError> {
        if g < 1 {
            return Err(invalid("stall_generations", g, ">= 1"));
        }
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(invalid("stall_tolerance", tolerance, "finite, >= 0"));
        }
        self.stall_generations = g;
        self.stall_tolerance = tolerance;
        Ok(self)
    }
    /// Seed of the `ChaCha8Rng`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    fn check_run(&self) -> Result<(), OptimiseError> {
        // Re-check every setting (they may have been deserialised).
        let mut check = Self::new()
            .with_population(self.population)?
            .with_tournament_size(self.tournament_size)?
            .with_crossover_probability(self.crossover_probability)?
            .with_eta_crossover(self.eta_crossover)?
            .with_eta_mutation(self.eta_mutation)?
            .with_stall(self.stall_generations, self.stall_tolerance)?;
        if let Some(p) = self.mutation_probability {
            check = check.with_mutation_probability(p)?;
        }
        if let Some(g) = self.max_generations {
            check = check.with_max_generations(g)?;
        }
        if let Some(e) = self.max_evaluations {
            check.with_max_evaluations(e)?;
        }
        if self.elites >= self.population {
            return Err(invalid(
                "elites",
                self.elites,
                format!("< population ({})", self.population),
            ));
        }
        match (self.max_generations, self.max_evaluations) {
            (None, None) => Err(invalid(
                "max_evaluations",
                "none",
                "a generation or evaluation budget must be set",
            )),
            (_, Some(e)) if e < self.population => Err(invalid(
                "max_evaluations",
                e,
                format!(">= population ({})", self.population),
            )),
            _ => Ok(()),
        }
    }
}

/// SBX on one pair, in place (bounded form).
fn sbx(rng: &mut ChaCha8Rng, a: &mut [f64], b: &mut [f64], bounds: &[(f64, f64)], eta: f64) {
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        // Fixed consumption: three uniforms per gene, whatever the branch.
        let do_gene: f64 = rng.gen();
        let u: f64 = rng.gen();
        let swap: f64 = rng.gen();
        if do_gene > 0.5 || (a[i] - b[i]).abs() <= 1e-14 * (hi - lo) {
            continue;
        }
        let (y1, y2) = if a[i] < b[i] {
            (a[i], b[i])
        } else {
            (b[i], a[i])
        };
        let e = eta + 1.0;
        let betaq = |beta: f64| {
            let alpha = 2.0 - beta.powf(-e);
            if u <= 1.0 / alpha {
                (u * alpha).powf(1.0 / e)
            } else {
                (1.0 / (2.0 - u * alpha)).powf(1.0 / e)
            }
        };
        let d = y2 - y1;
        let c1 = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * (y1 - lo) / d) * d);
        let c2 = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (hi - y2) / d) * d);
        let (c1, c2) = (c1.clamp(lo, hi), c2.clamp(lo, hi));
        if swap < 0.5 {
            a[i] = c2;
            b[i] = c1;
        } else {
            a[i] = c1;
            b[i] = c2;
        }
    }
}

/// Polynomial mutation, in place (bounded form).
fn mutate(rng: &mut ChaCha8Rng, x: &mut [f64], bounds: &[(f64, f64)], eta: f64, pm: f64) {
    for (v, &(lo, hi)) in x.iter_mut().zip(bounds) {
        let do_gene: f64 = rng.gen();
        let r: f64 = rng.gen();
        if do_gene >= pm {
            continue;
        }
        let w = hi - lo;
        let d1 = (*v - lo) / w;
        let d2 = (hi - *v) / w;
        let e = eta + 1.0;
        let dq = if r < 0.5 {
            (2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1).powf(e)).powf(1.0 / e) - 1.0
        } else {
            1.0 - (2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2).powf(e)).powf(1.0 / e)
        };
        *v = (*v + dq * w).clamp(lo, hi);
    }
}

fn tournament(rng: &mut ChaCha8Rng, fitness: &[f64], k: usize) -> usize {
    let mut best = rng.gen_range(0..fitness.len());
    for _ in 1..k {
        let c = rng.gen_range(0..fitness.len());
        if fitness[c] < fitness[best] {
            best = c;
        }
    }
    best
}

/// Indices sorted by fitness (stable: ties keep population order).
fn ranking(fitness: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..fitness.len()).collect();
    idx.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]));
    idx
}

impl Optimiser for Ga {
    fn minimise<O: Objective + ?Sized>(
        &self,
        objective: &O,
    ) -> Result<OptimumResult, OptimiseError> {
        let bounds = validate_problem(objective)?;
        self.check_run()?;
        let d = bounds.len();
        let pm = self.mutation_probability.unwrap_or(1.0 / d as f64);
        let n = self.population;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut ev = Evaluator::new(objective);
        let mut history = Vec::new();

        let mut pop: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                bounds
                    .iter()
                    .map(|&(lo, hi)| lo + (hi - lo) * rng.gen::<f64>())
                    .collect()
            })
            .collect();
        let out = ev.evaluate(&pop)?;
        let mut fitness = out.values;
        let mut generation = 1;
        let record =
            |generation: usize, ev_count: usize, best, mean, bsf, failed| GenerationRecord {
                generation: generation - 1,
                restart: 0,
                evaluations: ev_count,
                best,
                mean,
                best_so_far: bsf,
                failed,
                sigma: None,
            };
        history.push(record(
            generation,
            ev.evaluations,
            out.best,
            out.mean,
            ev.best_value,
            out.failed,
        ));
        let mut stall_ref = ev.best_value;
        let mut stall_count = 0;
        let n_children = n - self.elites;

        let termination = loop {
            if self.max_generations.is_some_and(|g| generation >= g) {
                break TerminationReason::MaxGenerations;
            }
            if self
                .max_evaluations
                .is_some_and(|e| ev.evaluations + n_children > e)
            {
                break TerminationReason::MaxEvaluations;
            }
            // Breed (single thread, fixed random-number order).
            let mut children: Vec<Vec<f64>> = Vec::with_capacity(n_children + 1);
            while children.len() < n_children {
                let p1 = tournament(&mut rng, &fitness, self.tournament_size);
                let p2 = tournament(&mut rng, &fitness, self.tournament_size);
                let mut a = pop[p1].clone();
                let mut b = pop[p2].clone();
                let cross: f64 = rng.gen();
                if cross < self.crossover_probability {
                    sbx(&mut rng, &mut a, &mut b, &bounds, self.eta_crossover);
                }
                mutate(&mut rng, &mut a, &bounds, self.eta_mutation, pm);
                mutate(&mut rng, &mut b, &bounds, self.eta_mutation, pm);
                children.push(a);
                if children.len() < n_children {
                    children.push(b);
                }
            }
            // Evaluate in parallel (order-preserving).
            let out = ev.evaluate(&children)?;
            generation += 1;
            let all_failed = out.failed == children.len();
            // Elites + children form the next population.
            let order = ranking(&fitness);
            let mut next_pop = Vec::with_capacity(n);
            let mut next_fit = Vec::with_capacity(n);
            for &i in order.iter().take(self.elites) {
                next_pop.push(pop[i].clone());
                next_fit.push(fitness[i]);
            }
            next_pop.extend(children);
            next_fit.extend(out.values.iter().copied());
            pop = next_pop;
            fitness = next_fit;
            history.push(record(
                generation,
                ev.evaluations,
                out.best,
                out.mean,
                ev.best_value,
                out.failed,
            ));
            if all_failed {
                break TerminationReason::AllEvaluationsFailed;
            }
            if ev.best_value < stall_ref - self.stall_tolerance {
                stall_ref = ev.best_value;
                stall_count = 0;
            } else {
                stall_count += 1;
                if stall_count >= self.stall_generations {
                    break TerminationReason::Stalled;
                }
            }
        };
        Ok(ev.finish(generation, history, termination))
    }
}

#[cfg(test)]
mod tests {
    use super::super::testfunctions::{rosenbrock, Rosenbrock, StyblinskiTang};
    use super::super::ObjectiveError;
    use super::*;

    #[test]
    fn styblinski_tang_5d_within_one_percent() {
        // Budget: 100 × 200 generations ≤ 19 802 evaluations.
        let st = StyblinskiTang::new(5);
        let ga = Ga::new().with_max_generations(200).unwrap().with_seed(1);
        let r = ga.minimise(&st).unwrap();
        eprintln!(
            "GA ST-5: f = {} after {} evaluations ({:?})",
            r.value, r.evaluations, r.termination
        );
        assert!(r.evaluations <= 19_802, "{}", r.evaluations);
        let target = st.minimum();
        assert!(
            (r.value - target).abs() <= 0.01 * target.abs(),
            "GA ST: {} vs {target} after {} evaluations",
            r.value,
            r.evaluations
        );
        for &xi in &r.x {
            assert!((-5.0..=5.0).contains(&xi));
        }
    }

    #[test]
    fn rosenbrock_5d_relative_to_centre() {
        // Criterion: f ≤ 0.01 · f(centre) = 0.04, within 40 000 evaluations.
        let rb = Rosenbrock::new(5);
        let target = 0.01 * rosenbrock(&[0.0; 5]);
        let ga = Ga::new()
            .with_population(100)
            .unwrap()
            .without_max_generations()
            .with_max_evaluations(40_000)
            .unwrap()
            .with_stall(400, 0.0)
            .unwrap()
            .with_seed(3);
        let r = ga.minimise(&rb).unwrap();
        eprintln!(
            "GA Rosenbrock-5: f = {} after {} evaluations ({:?})",
            r.value, r.evaluations, r.termination
        );
        assert!(r.evaluations <= 40_000);
        assert!(
            r.value <= target,
            "GA Rosenbrock {} > {target} after {} evaluations ({:?})",
            r.value,
            r.evaluations,
            r.termination
        );
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let st = StyblinskiTang::new(4);
        let ga = Ga::new().with_max_generations(30).unwrap().with_seed(42);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| ga.minimise(&st).unwrap())
        };
        let a = run(1);
        let b = run(2);
        assert_eq!(a, b);
        assert_eq!(a.value.to_bits(), b.value.to_bits());
        let c = ga.clone().with_seed(43).minimise(&st).unwrap();
        assert_ne!(a.x, c.x);
    }

    #[test]
    fn budgets_and_records() {
        let st = StyblinskiTang::new(3);
        let r = Ga::new()
            .with_population(20)
            .unwrap()
            .with_elites(2)
            .with_max_evaluations(200)
            .unwrap()
            .minimise(&st)
            .unwrap();
        // 20 initial + 10 generations × 18 children = 200.
        assert_eq!(r.evaluations, 200);
        assert_eq!(r.termination, TerminationReason::MaxEvaluations);
        assert_eq!(r.history.len(), r.generations);
        assert!(r
            .history
            .windows(2)
            .all(|w| w[1].best_so_far <= w[0].best_so_far));
        let r = Ga::new()
            .with_max_generations(5)
            .unwrap()
            .minimise(&st)
            .unwrap();
        assert_eq!(r.generations, 5);
        assert_eq!(r.termination, TerminationReason::MaxGenerations);
    }

    #[test]
    fn stall_terminates() {
        struct Flat;
        impl Objective for Flat {
            fn dimension(&self) -> usize {
                2
            }
            fn bounds(&self) -> &[(f64, f64)] {
                &[(0.0, 1.0), (0.0, 1.0)]
            }
            fn evaluate(&self, _x: &[f64]) -> Result<f64, ObjectiveError> {
                Ok(1.0)
            }
        }
        let r = Ga::new()
            .with_stall(5, 0.0)
            .unwrap()
            .minimise(&Flat)
            .unwrap();
        assert_eq!(r.termination, TerminationReason::Stalled);
        assert_eq!(r.generations, 6);
    }

    #[test]
    fn failures_are_counted_not_fatal() {
        struct HalfFails;
        impl Objective for HalfFails {
            fn dimension(&self) -> usize {
                2
            }
            fn bounds(&self) -> &[(f64, f64)] {
                &[(-1.0, 1.0), (-1.0, 1.0)]
            }
            fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
                if x[0] < 0.0 {
                    Err(ObjectiveError::new("simulation diverged"))
                } else {
                    Ok(x[0] * x[0] + x[1] * x[1])
                }
            }
        }
        let r = Ga::new()
            .with_max_generations(20)
            .unwrap()
            .minimise(&HalfFails)
            .unwrap();
        assert!(r.failed_evaluations > 0);
        assert!(r.value.is_finite() && r.x[0] >= 0.0);
        struct AllFail;
        impl Objective for AllFail {
            fn dimension(&self) -> usize {
                1
            }
            fn bounds(&self) -> &[(f64, f64)] {
                &[(0.0, 1.0)]
            }
            fn evaluate(&self, _x: &[f64]) -> Result<f64, ObjectiveError> {
                Err(ObjectiveError::new("nope"))
            }
        }
        assert!(matches!(
            Ga::new().minimise(&AllFail),
            Err(OptimiseError::AllEvaluationsFailed { .. })
        ));
    }

    #[test]
    fn invalid_settings_are_errors() {
        assert!(Ga::new().with_population(1).is_err());
        assert!(Ga::new().with_max_evaluations(0).is_err());
        assert!(Ga::new().with_max_generations(0).is_err());
        assert!(Ga::new().with_tournament_size(0).is_err());
        assert!(Ga::new().with_crossover_probability(1.5).is_err());
        assert!(Ga::new().with_mutation_probability(f64::NAN).is_err());
        assert!(Ga::new().with_eta_crossover(-1.0).is_err());
        assert!(Ga::new().with_stall(0, 0.0).is_err());
        let e = Ga::new().with_population(0).unwrap_err();
        assert!(e.to_string().contains("population"), "{e}");
        let st = StyblinskiTang::new(2);
        assert!(Ga::new().with_elites(100).minimise(&st).is_err());
        assert!(Ga::new().without_max_generations().minimise(&st).is_err());
        assert!(Ga::new()
            .with_max_evaluations(10)
            .unwrap()
            .minimise(&st)
            .is_err());
        let bad = StyblinskiTang::with_bounds(vec![(1.0, -1.0)]);
        assert!(matches!(
            Ga::new().minimise(&bad),
            Err(OptimiseError::InvalidBounds { index: 0, .. })
        ));
        assert!(matches!(
            Ga::new().minimise(&StyblinskiTang::new(0)),
            Err(OptimiseError::ZeroDimension)
        ));
    }

    #[test]
    fn operators_stay_in_bounds() {
        let bounds = vec![(-1.0, 2.0); 4];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            let mut a: Vec<f64> = bounds
                .iter()
                .map(|&(l, h)| l + (h - l) * rng.gen::<f64>())
                .collect();
            let mut b = vec![-1.0, 2.0, 0.5, 2.0];
            sbx(&mut rng, &mut a, &mut b, &bounds, 2.0);
            mutate(&mut rng, &mut a, &bounds, 1.0, 1.0);
            for v in a.iter().chain(&b) {
                assert!((-1.0..=2.0).contains(v), "{v}");
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn operators_stay_in_arbitrary_bounds(
            lo in -1e6f64..1e6,
            width in 1e-9f64..1e6,
            eta_c in 0.0f64..100.0,
            eta_m in 0.0f64..100.0,
            seed in 0u64..1000,
        ) {
            let bounds = vec![(lo, lo + width); 3];
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut a: Vec<f64> = bounds.iter().map(|&(l, h)| l + (h - l) * rng.gen::<f64>()).collect();
            let mut b: Vec<f64> = bounds.iter().map(|&(l, h)| l + (h - l) * rng.gen::<f64>()).collect();
            sbx(&mut rng, &mut a, &mut b, &bounds, eta_c);
            mutate(&mut rng, &mut a, &bounds, eta_m, 1.0);
            for v in a.iter().chain(&b) {
                proptest::prop_assert!(v.is_finite() && *v >= lo && *v <= lo + width, "{}", v);
            }
        }
    }
}
