//! (μ/μ_w, λ)-CMA-ES with optional IPOP restarts, for bounded minimisation.
//!
//! # Algorithm (Hansen 2016, "The CMA Evolution Strategy: A Tutorial",
//! arXiv:1604.00772, Appendix A)
//!
//! The search runs in normalised coordinates `y ∈ [0, 1]^D`,
//! `x = l + y ⊙ (u − l)`, so that one step size `σ` suits all variables.
//! With `D` variables, population `λ` (default `4 + ⌊3 ln D⌋`),
//! `μ = ⌊λ/2⌋` parents and positive recombination weights
//! `w_i ∝ ln((λ+1)/2) − ln i` (`Σ w_i = 1`, `μ_eff = 1/Σ w_i²`):
//!
//! * sample `z_k ~ N(0, I)`, `y_k = B D z_k`, `x_k = m + σ y_k` (`C = B D² Bᵀ`);
//! * rank the `λ` points by (penalised, see below) fitness;
//! * `m' = Σ_{i≤μ} w_i x_{i:λ}`, `y_w = (m' − m)/σ`;
//! * `p_σ ← (1 − c_σ) p_σ + √(c_σ(2 − c_σ) μ_eff) C^{−½} y_w`;
//! * `h_σ = 1` if `‖p_σ‖ / √(1 − (1 − c_σ)^{2(g+1)}) < (1.4 + 2/(D+1)) E‖N(0,I)‖`,
//!   else 0;
//! * `p_c ← (1 − c_c) p_c + h_σ √(c_c(2 − c_c) μ_eff) y_w`;
//! * `C ← (1 + c₁ δ(h_σ) − c₁ − c_μ) C + c₁ p_c p_cᵀ + c_μ Σ w_i y_{i:λ} y_{i:λ}ᵀ`,
//!   `δ(h_σ) = (1 − h_σ) c_c (2 − c_c)`;
//! * `σ ← σ exp(min(1, (c_σ/d_σ)(‖p_σ‖/E‖N(0,I)‖ − 1)))`;
//!
//! with `c_σ = (μ_eff + 2)/(D + μ_eff + 5)`,
//! `d_σ = 1 + 2 max(0, √((μ_eff − 1)/(D + 1)) − 1) + c_σ`,
//! `c_c = (4 + μ_eff/D)/(D + 4 + 2μ_eff/D)`, `c₁ = 2/((D + 1.3)² + μ_eff)`,
//! `c_μ = min(1 − c₁, 2(μ_eff − 2 + 1/μ_eff)/((D + 2)² + μ_eff))`,
//! `E‖N(0,I)‖ ≈ √D (1 − 1/(4D) + 1/(21D²))`. `B` and `D` come from faer's
//! self-adjoint eigendecomposition of `C`, recomputed every
//! `max(1, ⌊1/(10 D (c₁ + c_μ))⌋)` generations.
//!
//! # Boundary handling: projection with an adaptive quadratic penalty
//!
//! A simplified form of Hansen et al. (2009, IEEE TEVC 13(1), §IV-B): each
//! sample `x_k` is **evaluated at its projection** `x_k^feas = clamp(x_k, 0, 1)`
//! (so the objective is only ever called inside the box) and ranked by
//! `f(x_k^feas) + γ ‖x_k − x_k^feas‖²`, where
//! `γ = 2 δ_f / (σ² · mean(diag C))` and `δ_f` is the median, over the last
//! `20 + ⌈3D/λ⌉` generations, of the inter-quartile range of the successful
//! fitness values (δ_f = ½ when none is available). The *unprojected* `x_k`
//! enter the update, keeping the distribution consistent. (Hansen's
//! per-coordinate scaling `ξ_i` and weight increase are omitted.) The
//! reported optimum is always the best *evaluated* (feasible) point.
//!
//! # Termination (per run)
//!
//! * `MaxEvaluations`: the next generation does not fit in the budget
//!   (default `⌊1000 (D + 5)²/√λ⌋`, as in Hansen's `cmaes.m`);
//! * `MaxGenerations` (optional, total over restarts);
//! * `FunctionTolerance`: the range of the best values of the last
//!   `10 + ⌈30D/λ⌉` generations and of the current generation `< tolfun`
//!   (default 1e-12);
//! * `StepTolerance`: `σ · max(max_i |p_c,i|, max_i √C_ii) < tolx` (normalised
//!   units, default 1e-11);
//! * `IllConditioned`: `cond(C) > 1e14` or the eigendecomposition fails.
//!
//! # IPOP restarts (Auger & Hansen 2005, CEC 2005)
//!
//! With `restarts > 0`, a run ending by `FunctionTolerance`, `StepTolerance`
//! or `IllConditioned` is restarted with `λ ← ⌈k λ⌉` (default `k = 2`) from
//! a uniformly random mean in the box, until the restarts or the budget are
//! used up. The result is the best point over all runs; its
//! [`TerminationReason`] is that of the last run.
//!
//! # Defaults
//!
//! `σ₀ = 0.3`, mean `m₀` = box centre (or [`CmaEs::with_initial_point`]),
//! `λ = 4 + ⌊3 ln D⌋`, `tolfun = 1e-12`, `tolx = 1e-11`, no restarts,
//! IPOP factor 2, seed 0.
//!
//! # Determinism
//!
//! All random numbers are drawn on the calling thread from a seeded
//! `ChaCha8Rng` (Box–Muller normals); each generation is evaluated with one
//! order-preserving [`Objective::evaluate_batch`] call; faer runs
//! sequentially. Same seed → bit-identical result for any rayon pool.

use faer::{Mat, Side};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    invalid, standard_normal, validate_problem, Evaluator, GenerationRecord, Objective,
    OptimiseError, Optimiser, OptimumResult, TerminationReason,
};

/// CMA-ES settings (see the module docs for the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaEs {
    sigma0: f64,
    population: Option<usize>,
    max_evaluations: Option<usize>,
    max_generations: Option<usize>,
    tolfun: f64,
    tolx: f64,
    restarts: usize,
    popsize_factor: f64,
    initial_point: Option<Vec<f64>>,
    seed: u64,
}

impl Default for CmaEs {
    fn default() -> Self {
        Self {
            sigma0: 0.3,
            population: None,
            max_evaluations: None,
            max_generations: None,
            tolfun: 1e-12,
            tolx: 1e-11,
            restarts: 0,
            popsize_factor: 2.0,
            initial_point: None,
            seed: 0,
        }
    }
}

fn positive(name: &'static str, v: f64) -> Result<f64, OptimiseError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(name, v, "finite, > 0"))
    }
}

/// Default population `4 + ⌊3 ln D⌋`.
pub fn default_population(dimension: usize) -> usize {
    4 + (3.0 * (dimension.max(1) as f64).ln()).floor() as usize
}

impl CmaEs {
    /// Settings with the documented defaults.
    pub fn new() -> Self {
        Self::default()
    }
    /// Initial step size in normalised units, `0 < σ₀ ≤ 1`.
    pub fn with_sigma0(mut self, sigma0: f64) -> Result<Self, OptimiseError> {
        if !(sigma0.is_finite() && sigma0 > 0.0 && sigma0 <= 1.0) {
            return Err(invalid("sigma0", sigma0, "(0, 1]"));
        }
        self.sigma0 = sigma0;
        Ok(self)
    }
    /// Population `λ ≥ 2` of the first run (default `4 + ⌊3 ln D⌋`).
    pub fn with_population(mut self, lambda: usize) -> Result<Self, OptimiseError> {
        if lambda < 2 {
            return Err(invalid("population", lambda, ">= 2"));
        }
        self.population = Some(lambda);
        Ok(self)
    }
    /// Evaluation budget (≥ 1; must be ≥ λ, checked at run time).
    pub fn with_max_evaluations(mut self, n: usize) -> Result<Self, OptimiseError> {
        if n < 1 {
            return Err(invalid("max_evaluations", n, ">= 1"));
        }
        self.max_evaluations = Some(n);
        Ok(self)
    }
    /// Generation budget over all restarts (≥ 1).
    pub fn with_max_generations(mut self, g: usize) -> Result<Self, OptimiseError> {
        if g < 1 {
            return Err(invalid("max_generations", g, ">= 1"));
        }
        self.max_generations = Some(g);
        Ok(self)
    }
    /// Function-value tolerance (`> 0`).
    pub fn with_tolfun(mut self, tol: f64) -> Result<Self, OptimiseError> {
        self.tolfun = positive("tolfun", tol)?;
        Ok(self)
    }
    /// Step tolerance in normalised units (`> 0`).
    pub fn with_tolx(mut self, tol: f64) -> Result<Self, OptimiseError> {
        self.tolx = positive("tolx", tol)?;
        Ok(self)
    }
    /// IPOP: number of restarts and population growth factor `k ∈ (1, 10]`.
    pub fn with_ipop(mut self, restarts: usize, factor: f64) -> Result<Self, OptimiseError> {
        if !(factor.is_finite() && factor > 1.0 && factor <= 10.0) {
            return Err(invalid("popsize_factor", factor, "(1, 10]"));
        }
        self.restarts = restarts;
        self.popsize_factor = factor;
        Ok(self)
    }
    /// Initial mean in original units (checked against the bounds at run
    /// time).
    pub fn with_initial_point(mut self, x0: Vec<f64>) -> Self {
        self.initial_point = Some(x0);
        self
    }
    /// Seed of the `ChaCha8Rng`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl CmaEs {
    /// Re-checks every setting (they may have been deserialised).
    fn check_settings(&self) -> Result<(), OptimiseError> {
        let mut check = Self::new()
            .with_sigma0(self.sigma0)?
            .with_tolfun(self.tolfun)?
            .with_tolx(self.tolx)?
            .with_ipop(self.restarts, self.popsize_factor)?;
        if let Some(l) = self.population {
            check = check.with_population(l)?;
        }
        if let Some(e) = self.max_evaluations {
            check = check.with_max_evaluations(e)?;
        }
        if let Some(g) = self.max_generations {
            check.with_max_generations(g)?;
        }
        Ok(())
    }
}

/// Strategy parameters for one population size.
struct Params {
    lambda: usize,
    weights: Vec<f64>,
    mueff: f64,
    cs: f64,
    ds: f64,
    cc: f64,
    c1: f64,
    cmu: f64,
    chi_n: f64,
    eigen_interval: usize,
}

impl Params {
    fn new(d: usize, lambda: usize) -> Self {
        let n = d as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let s: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / s).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cs = (mueff + 2.0) / (n + mueff + 5.0);
        let ds = 1.0 + 2.0 * (((mueff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mueff / n) / (n + 4.0 + 2.0 * mueff / n);
        let c1 = 2.0 / ((n + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((n + 2.0).powi(2) + mueff));
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        let eigen_interval = ((1.0 / (10.0 * n * (c1 + cmu))).floor() as usize).max(1);
        Self {
            lambda,
            weights,
            mueff,
            cs,
            ds,
            cc,
            c1,
            cmu,
            chi_n,
            eigen_interval,
        }
    }
}

/// Eigendecomposition `C = B diag(d²) Bᵀ`; `None` if it fails or `C` is not
/// positive definite.
fn eigen(c: &[f64], d: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = Mat::from_fn(d, d, |i, j| c[i * d + j]);
    let evd = m.self_adjoint_eigen(Side::Lower).ok()?;
    let s: Vec<f64> = evd.S().column_vector().iter().copied().collect();
    if s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let u = evd.U();
    let mut b = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            b[i * d + j] = u[(i, j)];
        }
    }
    Some((b, s.iter().map(|v| v.sqrt()).collect()))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Inter-quartile range (linear interpolation) of the finite values.
fn iqr(values: &[f64]) -> Option<f64> {
    let mut f: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if f.len() < 2 {
        return None;
    }
    f.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let pos = p * (f.len() - 1) as f64;
        let lo = pos.floor() as usize;
        let hi = pos.ceil() as usize;
        f[lo] + (pos - lo as f64) * (f[hi] - f[lo])
    };
    Some(q(0.75) - q(0.25))
}

impl Optimiser for CmaEs {
    fn minimise<O: Objective + ?Sized>(
        &self,
        objective: &O,
    ) -> Result<OptimumResult, OptimiseError> {
        let bounds = validate_problem(objective)?;
        self.check_settings()?;
        let d = bounds.len();
        let mut lambda = self.population.unwrap_or_else(|| default_population(d));
        let max_evals = self.max_evaluations.unwrap_or_else(|| {
            (1000.0 * ((d + 5) as f64).powi(2) / (lambda as f64).sqrt()).floor() as usize
        });
        if max_evals < lambda {
            return Err(invalid(
                "max_evaluations",
                max_evals,
                format!(">= population ({lambda})"),
            ));
        }
        let mut mean0 = vec![0.5; d];
        if let Some(x0) = &self.initial_point {
            if x0.len() != d {
                return Err(OptimiseError::InitialPointLength {
                    expected: d,
                    found: x0.len(),
                });
            }
            for (index, (&value, &(lower, upper))) in x0.iter().zip(&bounds).enumerate() {
                if !(value.is_finite() && value >= lower && value <= upper) {
                    return Err(OptimiseError::InitialPointOutOfBounds {
                        index,
                        value,
                        lower,
                        upper,
                    });
                }
                mean0[index] = (value - lower) / (upper - lower);
            }
        }

        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut ev = Evaluator::new(objective);
        let mut history = Vec::new();
        let mut generation = 0usize;
        let mut restart = 0usize;
        let termination = loop {
            let reason = self.run(
                &mut RunContext {
                    bounds: &bounds,
                    rng: &mut rng,
                    ev: &mut ev,
                    history: &mut history,
                    generation: &mut generation,
                    restart,
                    max_evals,
                },
                Params::new(d, lambda),
                mean0.clone(),
            )?;
            let restartable = matches!(
                reason,
                TerminationReason::FunctionTolerance
                    | TerminationReason::StepTolerance
                    | TerminationReason::IllConditioned
            );
            if !restartable || restart >= self.restarts {
                break reason;
            }
            restart += 1;
            lambda = (lambda as f64 * self.popsize_factor).ceil() as usize;
            if ev.evaluations + lambda > max_evals {
                break TerminationReason::MaxEvaluations;
            }
            mean0 = (0..d).map(|_| rng.gen::<f64>()).collect();
        };
        Ok(ev.finish(generation, history, termination))
    }
}

struct RunContext<'r, 'a, O: Objective + ?Sized> {
    bounds: &'r [(f64, f64)],
    rng: &'r mut ChaCha8Rng,
    ev: &'r mut Evaluator<'a, O>,
    history: &'r mut Vec<GenerationRecord>,
    generation: &'r mut usize,
    restart: usize,
    max_evals: usize,
}

impl CmaEs {
    /// One CMA-ES run from `mean` (normalised) until a termination criterion.
    fn run<O: Objective + ?Sized>(
        &self,
        cx: &mut RunContext<'_, '_, O>,
        p: Params,
        mut mean: Vec<f64>,
    ) -> Result<TerminationReason, OptimiseError> {
        let d = cx.bounds.len();
        let lambda = p.lambda;
        let mu = p.weights.len();
        let mut sigma = self.sigma0;
        let mut c = vec![0.0; d * d];
        let mut b = vec![0.0; d * d];
        for i in 0..d {
            c[i * d + i] = 1.0;
            b[i * d + i] = 1.0;
        }
        let mut diag = vec![1.0; d];
        let mut ps = vec![0.0; d];
        let mut pc = vec![0.0; d];
        let hist_len = 10 + (30.0 * d as f64 / lambda as f64).ceil() as usize;
        let iqr_len = 20 + (3.0 * d as f64 / lambda as f64).ceil() as usize;
        let mut best_hist: Vec<f64> = Vec::new();
        let mut iqr_hist: Vec<f64> = Vec::new();
        let mut g = 0usize;
        let mut last_eigen = 0usize;

        loop {
            if cx.ev.evaluations + lambda > cx.max_evals {
                return Ok(TerminationReason::MaxEvaluations);
            }
            if self.max_generations.is_some_and(|m| *cx.generation >= m) {
                return Ok(TerminationReason::MaxGenerations);
            }
            // Sample (single thread).
            let mut ys = Vec::with_capacity(lambda);
            let mut xs = Vec::with_capacity(lambda);
            let mut feasible = Vec::with_capacity(lambda);
            for _ in 0..lambda {
                let z: Vec<f64> = (0..d).map(|_| standard_normal(cx.rng)).collect();
                let y: Vec<f64> = (0..d)
                    .map(|i| (0..d).map(|j| b[i * d + j] * diag[j] * z[j]).sum())
                    .collect();
                let x: Vec<f64> = mean.iter().zip(&y).map(|(m, yi)| m + sigma * yi).collect();
                let real: Vec<f64> = x
                    .iter()
                    .zip(cx.bounds)
                    .map(|(v, &(lo, hi))| (lo + v.clamp(0.0, 1.0) * (hi - lo)).clamp(lo, hi))
                    .collect();
                ys.push(y);
                xs.push(x);
                feasible.push(real);
            }
            let out = cx.ev.evaluate(&feasible)?;
            *cx.generation += 1;
            g += 1;
            let all_failed = out.failed == lambda;

            // Adaptive penalty for the projection distance.
            if let Some(q) = iqr(&out.values) {
                iqr_hist.push(q);
                if iqr_hist.len() > iqr_len {
                    iqr_hist.remove(0);
                }
            }
            let delta_f = if iqr_hist.is_empty() {
                0.0
            } else {
                median(&mut iqr_hist.clone())
            };
            let delta_f = if delta_f > 0.0 { delta_f } else { 0.5 };
            let mean_c = (0..d).map(|i| c[i * d + i]).sum::<f64>() / d as f64;
            let gamma = 2.0 * delta_f / (sigma * sigma * mean_c);
            let fitness: Vec<f64> = out
                .values
                .iter()
                .zip(&xs)
                .map(|(f, x)| {
                    let dist2: f64 = x.iter().map(|v| (v - v.clamp(0.0, 1.0)).powi(2)).sum();
                    f + gamma * dist2
                })
                .collect();
            let mut order: Vec<usize> = (0..lambda).collect();
            order.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]));

            // Recombination and path updates.
            let old_mean = mean.clone();
            for (i, m) in mean.iter_mut().enumerate() {
                *m = p
                    .weights
                    .iter()
                    .zip(&order)
                    .map(|(w, &k)| w * xs[k][i])
                    .sum();
            }
            let yw: Vec<f64> = mean
                .iter()
                .zip(&old_mean)
                .map(|(m, o)| (m - o) / sigma)
                .collect();
            // C^{-1/2} y_w = B D^{-1} Bᵀ y_w.
            let bty: Vec<f64> = (0..d)
                .map(|j| (0..d).map(|i| b[i * d + j] * yw[i]).sum::<f64>() / diag[j])
                .collect();
            let cinv_yw: Vec<f64> = (0..d)
                .map(|i| (0..d).map(|j| b[i * d + j] * bty[j]).sum())
                .collect();
            let fs = (p.cs * (2.0 - p.cs) * p.mueff).sqrt();
            for (psi, v) in ps.iter_mut().zip(&cinv_yw) {
                *psi = (1.0 - p.cs) * *psi + fs * v;
            }
            let ps_norm = ps.iter().map(|v| v * v).sum::<f64>().sqrt();
            let hsig = ps_norm / (1.0 - (1.0 - p.cs).powi(2 * g as i32)).sqrt()
                < (1.4 + 2.0 / (d as f64 + 1.0)) * p.chi_n;
            let hs = if hsig { 1.0 } else { 0.0 };
            let fc = (p.cc * (2.0 - p.cc) * p.mueff).sqrt();
            for (pci, v) in pc.iter_mut().zip(&yw) {
                *pci = (1.0 - p.cc) * *pci + hs * fc * v;
            }
            let delta_h = (1.0 - hs) * p.cc * (2.0 - p.cc);
            let decay = 1.0 + p.c1 * delta_h - p.c1 - p.cmu;
            for i in 0..d {
                for j in 0..=i {
                    let rank_mu: f64 = p
                        .weights
                        .iter()
                        .zip(&order)
                        .take(mu)
                        .map(|(w, &k)| w * ys[k][i] * ys[k][j])
                        .sum();
                    let v = decay * c[i * d + j] + p.c1 * pc[i] * pc[j] + p.cmu * rank_mu;
                    c[i * d + j] = v;
                    c[j * d + i] = v;
                }
            }
            sigma *= ((p.cs / p.ds) * (ps_norm / p.chi_n - 1.0)).min(1.0).exp();

            let gen_best = out.best;
            cx.history.push(GenerationRecord {
                generation: *cx.generation - 1,
                restart: cx.restart,
                evaluations: cx.ev.evaluations,
                best: gen_best,
                mean: out.mean,
                best_so_far: cx.ev.best_value,
                failed: out.failed,
                sigma: Some(sigma),
            });
            if all_failed {
                return Ok(TerminationReason::AllEvaluationsFailed);
            }

            // Eigendecomposition (lazy).
            if g - last_eigen >= p.eigen_interval {
                last_eigen = g;
                match eigen(&c, d) {
                    Some((bn, dn)) => {
                        b = bn;
                        diag = dn;
                    }
                    None => return Ok(TerminationReason::IllConditioned),
                }
                let (dmin, dmax) = diag
                    .iter()
                    .fold((f64::INFINITY, 0.0f64), |(a, z), &v| (a.min(v), z.max(v)));
                if (dmax / dmin).powi(2) > 1e14 {
                    return Ok(TerminationReason::IllConditioned);
                }
            }
            if !sigma.is_finite() {
                return Ok(TerminationReason::IllConditioned);
            }

            // Tolerances.
            best_hist.push(gen_best);
            if best_hist.len() > hist_len {
                best_hist.remove(0);
            }
            if best_hist.len() >= hist_len {
                let (lo, hi) = best_hist
                    .iter()
                    .chain(out.values.iter())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), &v| {
                        (a.min(v), z.max(v))
                    });
                if hi.is_finite() && hi - lo < self.tolfun {
                    return Ok(TerminationReason::FunctionTolerance);
                }
            }
            let spread = (0..d)
                .map(|i| pc[i].abs().max(c[i * d + i].sqrt()))
                .fold(0.0f64, f64::max);
            if sigma * spread < self.tolx {
                return Ok(TerminationReason::StepTolerance);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testfunctions::{Rosenbrock, StyblinskiTang};
    use super::super::ObjectiveError;
    use super::*;

    #[test]
    fn defaults() {
        assert_eq!(default_population(5), 8);
        assert_eq!(default_population(1), 4);
        assert_eq!(default_population(10), 10);
        let p = Params::new(5, 8);
        assert!((p.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p.mueff > 2.0 && p.mueff < 4.0);
    }

    #[test]
    fn rosenbrock_5d_absolute_1e_3() {
        // Criterion: f ≤ 1e-3 (absolute; optimum 0) within 10 000 evaluations.
        let r = CmaEs::new()
            .with_max_evaluations(10_000)
            .unwrap()
            .with_seed(1)
            .minimise(&Rosenbrock::new(5))
            .unwrap();
        eprintln!(
            "CMA-ES Rosenbrock-5: f = {:e} after {} evaluations ({:?})",
            r.value, r.evaluations, r.termination
        );
        assert!(r.evaluations <= 10_000);
        assert!(
            r.value <= 1e-3,
            "CMA-ES Rosenbrock {} after {} ({:?})",
            r.value,
            r.evaluations,
            r.termination
        );
        for xi in &r.x {
            assert!((xi - 1.0).abs() < 0.1, "{xi}");
        }
    }

    #[test]
    fn styblinski_tang_5d_within_one_percent_with_ipop() {
        // Budget 20 000 evaluations, IPOP (up to 9 restarts, λ doubling).
        let st = StyblinskiTang::new(5);
        let r = CmaEs::new()
            .with_max_evaluations(20_000)
            .unwrap()
            .with_ipop(9, 2.0)
            .unwrap()
            .with_seed(2)
            .minimise(&st)
            .unwrap();
        eprintln!(
            "CMA-ES ST-5: f = {} after {} evaluations, {} generations ({:?}), restarts {}",
            r.value,
            r.evaluations,
            r.generations,
            r.termination,
            r.history.last().unwrap().restart
        );
        assert!(r.evaluations <= 20_000);
        let target = st.minimum();
        assert!(
            (r.value - target).abs() <= 0.01 * target.abs(),
            "CMA-ES ST {} vs {target} after {} evaluations",
            r.value,
            r.evaluations
        );
    }

    #[test]
    fn optimum_on_the_boundary() {
        // Minimum of Σ (x_i + 3)² on [−1, 1]^3 is at the lower corner.
        struct Corner;
        impl Objective for Corner {
            fn dimension(&self) -> usize {
                3
            }
            fn bounds(&self) -> &[(f64, f64)] {
                &[(-1.0, 1.0); 3]
            }
            fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
                for v in x {
                    if !(-1.0..=1.0).contains(v) {
                        return Err(ObjectiveError::new("outside the box"));
                    }
                }
                Ok(x.iter().map(|v| (v + 3.0).powi(2)).sum())
            }
        }
        let r = CmaEs::new()
            .with_max_evaluations(3000)
            .unwrap()
            .minimise(&Corner)
            .unwrap();
        assert_eq!(r.failed_evaluations, 0);
        assert!((r.value - 12.0).abs() < 1e-6, "{}", r.value);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let st = StyblinskiTang::new(5);
        let cma = CmaEs::new()
            .with_max_evaluations(3000)
            .unwrap()
            .with_ipop(2, 2.0)
            .unwrap()
            .with_seed(7);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| cma.minimise(&st).unwrap())
        };
        let a = run(1);
        let b = run(2);
        assert_eq!(a, b);
        assert_eq!(a.value.to_bits(), b.value.to_bits());
    }

    #[test]
    fn termination_and_budget() {
        let r = CmaEs::new()
            .with_max_evaluations(80)
            .unwrap()
            .minimise(&Rosenbrock::new(5))
            .unwrap();
        assert_eq!(r.evaluations, 80);
        assert_eq!(r.termination, TerminationReason::MaxEvaluations);
        let r = CmaEs::new()
            .with_max_generations(3)
            .unwrap()
            .minimise(&Rosenbrock::new(5))
            .unwrap();
        assert_eq!(r.generations, 3);
        assert_eq!(r.termination, TerminationReason::MaxGenerations);
        // Sphere converges to a tolerance.
        struct Sphere;
        impl Objective for Sphere {
            fn dimension(&self) -> usize {
                2
            }
            fn bounds(&self) -> &[(f64, f64)] {
                &[(-1.0, 1.0), (-1.0, 1.0)]
            }
            fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
                Ok(x[0] * x[0] + x[1] * x[1])
            }
        }
        let r = CmaEs::new().minimise(&Sphere).unwrap();
        assert!(matches!(
            r.termination,
            TerminationReason::FunctionTolerance | TerminationReason::StepTolerance
        ));
        assert!(r.value < 1e-10);
    }

    #[test]
    fn invalid_settings_are_errors() {
        assert!(CmaEs::new().with_max_evaluations(0).is_err());
        assert!(CmaEs::new().with_population(1).is_err());
        assert!(CmaEs::new().with_sigma0(0.0).is_err());
        assert!(CmaEs::new().with_sigma0(f64::NAN).is_err());
        assert!(CmaEs::new().with_tolfun(-1.0).is_err());
        assert!(CmaEs::new().with_tolx(0.0).is_err());
        assert!(CmaEs::new().with_ipop(3, 1.0).is_err());
        assert!(CmaEs::new().with_max_generations(0).is_err());
        let rb = Rosenbrock::new(5);
        assert!(CmaEs::new()
            .with_max_evaluations(5)
            .unwrap()
            .minimise(&rb)
            .is_err());
        assert!(matches!(
            CmaEs::new().with_initial_point(vec![0.0; 4]).minimise(&rb),
            Err(OptimiseError::InitialPointLength {
                expected: 5,
                found: 4
            })
        ));
        assert!(matches!(
            CmaEs::new()
                .with_initial_point(vec![0.0, 0.0, 3.0, 0.0, 0.0])
                .minimise(&rb),
            Err(OptimiseError::InitialPointOutOfBounds { index: 2, .. })
        ));
        let bad = Rosenbrock::with_bounds(vec![(0.0, 1.0), (f64::NEG_INFINITY, 1.0)]);
        assert!(matches!(
            CmaEs::new().minimise(&bad),
            Err(OptimiseError::InvalidBounds { index: 1, .. })
        ));
        assert!(matches!(
            CmaEs::new().minimise(&Rosenbrock::with_bounds(vec![])),
            Err(OptimiseError::ZeroDimension)
        ));
    }
}
