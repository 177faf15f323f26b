//! Efficient global optimisation (Jones, Schonlau & Welch 1998): a Gaussian-process (kriging)
//! surrogate of the objective and one new evaluation per iteration where the expected
//! improvement over the best simulated value is largest.
//!
//! The GP and the acquisition are the `egobox-ego` crate's (Lafage 2022, a Rust port of SMT's
//! EGO), used through its ask-and-tell interface (`EgorServiceApi::suggest`) so that rocs keeps
//! the evaluation loop: evaluations run through [`Objective::evaluate_batch`], failures and the
//! budget are handled here, and every evaluation is recorded. egobox's defaults are kept except
//! the kernel: a constant trend with a Matérn-3/2 kernel ([`Kernel`]; egobox's default is the
//! squared exponential) whose length scales are fitted by maximum likelihood each iteration,
//! the log-EI criterion (Ament et al. 2023, numerically robust EI) maximised by multistart
//! SLSQP; `seed` fixes its random streams. The kernel was chosen on the simulator: at 90 km/h
//! (issue 13's acceptance problem) σ of the contact force varies sharply with the span length
//! and the rail's stiffness (resonances), and the infinitely smooth squared exponential
//! over-smoothed it (median best over 5 seeds 2.48 N against 2.18 N with Matérn 3/2, and 2.40 N
//! with Matérn 5/2); on smooth test functions the squared exponential is better (see the
//! tests).
//!
//! Choices made here (documented so that results can be compared):
//! * inputs are scaled to `[0, 1]^D` (the GP's length scales are then comparable);
//! * the GP models `y` itself (optionally `ln y`, [`Ego::log_when_positive`]; measured worse on
//!   Branin, so off by default);
//! * a failed evaluation is given the worst value simulated so far, so that EI does not propose
//!   it again (Forrester, Sóbester & Keane 2006's penalty imputation);
//! * the last `polish.share` of the evaluations after the initial design go to a
//!   bound-respecting pattern search from the best simulated point ([`Polish`]): EI, maximised
//!   inside the box, places points on a bound only by chance, while the optimum of a design
//!   problem often lies on one.

use super::polish::{Polish, PolishStep};
use super::{
    best_evaluated, check_start, evaluate_points, invalid, validate_problem, Evaluated, Objective,
    OptimiseError,
};
use crate::study::surrogate::OutputTransform;
use egobox_ego::{CorrelationSpec, EgorServiceBuilder};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// EGO settings.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ego {
    /// Seed of egobox's random streams (GP hyper-parameter and EI multistarts).
    pub seed: u64,
    /// Model `ln y` when every simulated value is positive (default `false`: on Branin, whose
    /// values span 0.4 … 300, the log made EGO (squared-exponential kernel) miss the minimum by
    /// 1–14 % in 40 evaluations where the untransformed GP found it in all of 5 seeds).
    pub log_when_positive: bool,
    /// Correlation kernel of the GP.
    pub kernel: Kernel,
    /// Starts of the multistart maximisation of the acquisition (`None`: egobox's, 20).
    pub infill_starts: Option<usize>,
    /// Final local phase.
    pub polish: Polish,
}

/// Correlation kernel of the GP (egobox's `CorrelationSpec`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// Squared exponential (egobox's default; infinitely smooth sample paths).
    SquaredExponential,
    /// Matérn ν = 5/2 (twice differentiable paths; Snoek, Larochelle & Adams 2012's choice
    /// for Bayesian optimisation).
    Matern52,
    /// Matérn ν = 3/2 (once differentiable paths: the default, for a response as rough as σ
    /// of the contact force, whose resonances make it vary sharply with the span length and
    /// the rail's stiffness).
    #[default]
    Matern32,
    /// Whichever of the three has the smallest 5-fold cross-validation error on the data,
    /// chosen again each iteration (egobox's expert selection).
    CrossValidated,
}

impl Kernel {
    fn spec(self) -> CorrelationSpec {
        match self {
            Kernel::SquaredExponential => CorrelationSpec::SQUAREDEXPONENTIAL,
            Kernel::Matern52 => CorrelationSpec::MATERN52,
            Kernel::Matern32 => CorrelationSpec::MATERN32,
            Kernel::CrossValidated => {
                CorrelationSpec::SQUAREDEXPONENTIAL
                    | CorrelationSpec::MATERN52
                    | CorrelationSpec::MATERN32
            }
        }
    }
}

/// One EGO iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EgoIteration {
    /// Iteration, from 1.
    pub iteration: usize,
    /// The point of largest expected improvement.
    pub x: Vec<f64>,
    /// Its simulated value (`None`: failed).
    pub simulated: Option<f64>,
    /// Best simulated value after this iteration.
    pub best_so_far: f64,
}

/// Outcome of an EGO run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EgoResult {
    /// Best simulated point.
    pub x: Vec<f64>,
    /// Its simulated value.
    pub value: f64,
    /// Evaluations, initial design included.
    pub evaluations: usize,
    /// Every evaluation in order, initial design first.
    pub history: Vec<Evaluated>,
    /// The iterations.
    pub iterations: Vec<EgoIteration>,
    /// The polish phase's evaluations (also in `history`).
    pub polish: Vec<PolishStep>,
}

impl Ego {
    /// Runs EGO from the evaluated `start` until `budget` evaluations (start included). The
    /// start needs at least `D + 2` successful evaluations.
    pub fn minimise_from<O: Objective + ?Sized>(
        &self,
        objective: &O,
        start: &[Evaluated],
        budget: usize,
    ) -> Result<EgoResult, OptimiseError> {
        let bounds = validate_problem(objective)?;
        let d = bounds.len();
        check_start(start, budget, d + 2)?;
        self.polish.validate()?;
        let search_budget = budget - self.polish.evaluations(start.len(), budget);
        let unit = Array2::from_shape_fn((d, 2), |(_, j)| j as f64);
        let egor = EgorServiceBuilder::optimize()
            .configure(|c| {
                let c = c
                    .seed(self.seed)
                    .configure_gp(|gp| gp.correlation_spec(self.kernel.spec()));
                match self.infill_starts {
                    Some(n) => c.n_start(n),
                    None => c,
                }
            })
            .min_within(&unit)
            .map_err(|e| invalid("EGO configuration", e, "a valid egobox configuration"))?;
        let to_unit = |x: &[f64]| -> Vec<f64> {
            x.iter()
                .zip(&bounds)
                .map(|(v, (lo, hi))| (v - lo) / (hi - lo))
                .collect()
        };
        let from_unit = |u: &[f64]| -> Vec<f64> {
            u.iter()
                .zip(&bounds)
                .map(|(v, (lo, hi))| (lo + v.clamp(0.0, 1.0) * (hi - lo)).clamp(*lo, *hi))
                .collect()
        };
        let mut history = start.to_vec();
        let mut iterations = Vec::new();
        while history.len() < search_budget {
            let iteration = iterations.len() + 1;
            let ok: Vec<f64> = history.iter().filter_map(|e| e.value).collect();
            let transform = if self.log_when_positive {
                OutputTransform::auto(&ok)
            } else {
                OutputTransform::Identity
            };
            let worst = ok
                .iter()
                .map(|&v| transform.forward(v))
                .fold(f64::NEG_INFINITY, f64::max);
            let n = history.len();
            let mut xd = Array2::zeros((n, d));
            let mut yd = Array2::zeros((n, 1));
            for (i, e) in history.iter().enumerate() {
                for (j, u) in to_unit(&e.x).into_iter().enumerate() {
                    xd[(i, j)] = u;
                }
                yd[(i, 0)] = e.value.map_or(worst, |v| transform.forward(v));
            }
            let suggested =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| egor.suggest(&xd, &yd)))
                    .map_err(|p| OptimiseError::Surrogate {
                    iteration,
                    message: format!(
                        "egobox failed to propose a point: {}",
                        p.downcast_ref::<String>()
                            .map(String::as_str)
                            .or_else(|| p.downcast_ref::<&str>().copied())
                            .unwrap_or("panic")
                    ),
                })?;
            let row: Vec<f64> = suggested.row(0).to_vec();
            if row.len() != d || row.iter().any(|v| !v.is_finite()) {
                return Err(OptimiseError::Surrogate {
                    iteration,
                    message: format!("egobox proposed an invalid point {row:?}"),
                });
            }
            let x = from_unit(&row);
            let e = evaluate_points(objective, vec![x.clone()])?.remove(0);
            let simulated = e.value;
            history.push(e);
            let (_, best) = best_evaluated(&history).expect("checked start");
            iterations.push(EgoIteration {
                iteration,
                x,
                simulated,
                best_so_far: best,
            });
        }
        let polish = self.polish.run(objective, &mut history, budget)?;
        let (ib, value) = best_evaluated(&history).expect("checked start");
        Ok(EgoResult {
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
    use super::super::design::{initial_design, InitialDesign};
    use super::super::testfunctions::KnownProblem;
    use super::*;

    fn run_with(
        kernel: Kernel,
        f: &KnownProblem,
        initial: usize,
        budget: usize,
        seed: u64,
    ) -> EgoResult {
        let design = initial_design(InitialDesign::Lhs, initial, f.bounds(), seed).unwrap();
        let start = evaluate_points(f, design).unwrap();
        Ego {
            seed,
            kernel,
            ..Ego::default()
        }
        .minimise_from(f, &start, budget)
        .unwrap()
    }

    /// With the squared-exponential kernel, the one for smooth functions like these.
    fn run(f: &KnownProblem, initial: usize, budget: usize, seed: u64) -> EgoResult {
        run_with(Kernel::SquaredExponential, f, initial, budget, seed)
    }

    #[test]
    #[ignore = "exploration of settings"]
    fn explore_settings() {
        use crate::study::optimise::NnGa;
        let f = KnownProblem::branin();
        for log in [false, true] {
            let v: Vec<String> = (0..5)
                .map(|seed| {
                    let design = initial_design(InitialDesign::Lhs, 20, f.bounds(), seed).unwrap();
                    let start = evaluate_points(&f, design).unwrap();
                    let r = Ego {
                        seed,
                        log_when_positive: log,
                        ..Ego::default()
                    }
                    .minimise_from(&f, &start, 40)
                    .unwrap();
                    format!("{:.4}", r.value)
                })
                .collect();
            eprintln!("ego branin log={log}: {v:?}");
        }
        for (hidden, kappa, trust, global) in
            [(8, 2.0, 0.4, 2), (8, 2.0, 0.4, 3), (16, 2.0, 0.4, 2)]
        {
            for (name, f, init, budget) in [
                ("branin", &f as &dyn Objective, 20usize, 40usize),
                (
                    "st3",
                    &super::super::testfunctions::StyblinskiTang::new(3) as &dyn Objective,
                    30,
                    70,
                ),
            ] {
                let v: Vec<String> = (0..4)
                    .map(|seed| {
                        let design =
                            initial_design(InitialDesign::Lhs, init, f.bounds(), seed).unwrap();
                        let start = evaluate_points(f, design).unwrap();
                        let r = NnGa {
                            hidden,
                            kappa,
                            trust_initial: trust,
                            trust_min: trust / 32.0,
                            global_every: global,
                            seed,
                            ..NnGa::default()
                        }
                        .minimise_from(f, &start, budget)
                        .unwrap();
                        format!("{:.3}", r.value)
                    })
                    .collect();
                eprintln!("nnga {name} h={hidden} k={kappa} t={trust} g={global}: {v:?}");
            }
        }
    }

    /// Branin: Jones et al. (1998) report EGO within 1 % of the minimum after 28 evaluations
    /// (21 initial); budget here 40 (20 initial), in each of 5 seeds (README).
    #[test]
    fn branin_within_one_percent_in_40_evaluations() {
        let f = KnownProblem::branin();
        for seed in 0..5 {
            let r = run(&f, 20, 40, seed);
            eprintln!(
                "ego Branin, seed {seed}: {:.5} in {} evaluations",
                r.value, r.evaluations
            );
            assert!(
                r.value <= f.minimum * 1.01,
                "seed {seed}: {} vs {}",
                r.value,
                f.minimum
            );
            assert_eq!(r.history.len(), 40);
        }
        assert_eq!(
            run(&f, 20, 40, 3),
            run(&f, 20, 40, 3),
            "same seed, same result"
        );
    }

    /// Hartmann-6: Jones et al. (1998) report 121 evaluations to 1 % (61 initial); budget here
    /// 100 (initial 60, i.e. 10 D).
    #[test]
    fn hartmann6_within_one_percent_in_100_evaluations() {
        let f = KnownProblem::hartmann6();
        let r = run(&f, 60, 100, 1);
        eprintln!(
            "ego Hartmann-6: {:.5} in {} evaluations",
            r.value, r.evaluations
        );
        assert!(r.value <= f.minimum * 0.99, "{} vs {}", r.value, f.minimum);
    }

    /// The default Matérn-3/2 kernel assumes a rougher function than Branin: in 40 evaluations
    /// (20 initial) it does not reach the minimum to 1 % (measured, seeds 0–4: 0.4237, 0.4445,
    /// 0.4047, 0.4146, 0.4399 against 0.3979); the test holds what it does reach — every seed
    /// within 12 % and the median within 7 % — and that the polish spent its share.
    #[test]
    fn branin_with_the_default_rough_kernel() {
        let f = KnownProblem::branin();
        let mut values: Vec<f64> = (0..5)
            .map(|seed| {
                let r = run_with(Kernel::default(), &f, 20, 40, seed);
                assert_eq!(r.history.len(), 40);
                assert_eq!(
                    r.polish.len(),
                    4,
                    "20 % of the 20 evaluations after the design"
                );
                r.value
            })
            .collect();
        values.sort_by(f64::total_cmp);
        eprintln!("ego Matérn 3/2 Branin, 40 evaluations: {values:?}");
        assert!(values[4] <= 1.12 * f.minimum, "{values:?}");
        assert!(values[2] <= 1.07 * f.minimum, "{values:?}");
    }

    #[test]
    fn too_small_a_budget_or_start_is_an_error() {
        let f = KnownProblem::branin();
        let start = evaluate_points(&f, vec![vec![0.0, 0.0]; 3]).unwrap();
        assert!(Ego::default().minimise_from(&f, &start, 10).is_err());
        assert!(Ego::default().minimise_from(&f, &start, 2).is_err());
    }
}
