//! Final local phase shared by the optimisers: a bound-respecting pattern search from the
//! incumbent, with the polling order and a first "model step" taken from a local linear fit.
//!
//! Why: a global search (expected improvement, a GA in a trust region, CMA-ES' sampling
//! distribution) approaches the bounds of the box only slowly — a sample exactly on a bound
//! has measure zero — while the optimum of a physical design problem often lies on one or
//! more bounds (a variable that helps all the way to its limit). A coordinate (compass) search
//! whose trial points are *clipped to the box* reaches a bound in one evaluation and is a
//! convergent method for bound-constrained problems (Lewis & Torczon 1999; Kolda, Lewis &
//! Torczon 2003, generating set search). No crate offers this on an expensive, already
//! evaluated history, so it is written here, small and tested.
//!
//! In units of each variable's range, from the best simulated point `c` with step `h`:
//!
//! 1. fit `y ≈ a + gᵀ(u − c)` by least squares to the `2D + 1` simulated points nearest to `c`
//!    (`c` included) — the local slope, free (no evaluation);
//! 2. poll, in this order, stopping at the first point better than `c`: the *model step*
//!    `clip(c − h·sign g)` (the minimiser of the linear fit in the box of half-side `h`,
//!    which lands on every bound the slope points through), then the `2D` coordinate moves
//!    `clip(c ± h eᵢ)` sorted by the fit's predicted change; a point equal to `c` (already on
//!    that bound) or already simulated is skipped without an evaluation;
//! 3. on improvement the better point becomes `c` (same `h`); after a poll without one,
//!    `h` is halved; the phase ends when the budget is spent or `h < min_step`.
//!
//! Every value is a simulation; the search is deterministic (no random numbers).

use super::{best_evaluated, evaluate_points, invalid, Evaluated, Objective, OptimiseError};
use faer::linalg::solvers::SolveLstsq;
use serde::{Deserialize, Serialize};

/// Settings of the polish phase.
#[derive(Debug, Clone, PartialEq)]
pub struct Polish {
    /// Share of the evaluations after the initial design kept for the polish, in `[0, 1)`
    /// (0: no polish). Rounded to the nearest whole evaluation.
    pub share: f64,
    /// Initial step, in units of each variable's range, in `(0, 1]`.
    pub step: f64,
    /// Step below which the polish stops (possibly before the budget is spent), `(0, step)`.
    pub min_step: f64,
}

impl Default for Polish {
    fn default() -> Self {
        Polish {
            share: 0.2,
            step: 0.05,
            min_step: 1e-3,
        }
    }
}

/// How a polish point was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PollMove {
    /// `clip(c − h·sign g)`: the minimiser of the local linear fit in the step box.
    ModelStep,
    /// `clip(c + direction·h·e_variable)`.
    Coordinate {
        /// Index of the variable moved.
        variable: usize,
        /// `+1` or `−1`.
        direction: i8,
    },
}

/// One evaluation of the polish.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolishStep {
    /// How the point was chosen.
    pub kind: PollMove,
    /// Step `h`, in units of each variable's range.
    pub step: f64,
    /// The point.
    pub x: Vec<f64>,
    /// Its simulated value (`None`: failed).
    pub simulated: Option<f64>,
    /// Whether it improved on the best simulated value.
    pub improved: bool,
}

impl Polish {
    /// No polish phase.
    pub fn none() -> Self {
        Polish {
            share: 0.0,
            ..Polish::default()
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), OptimiseError> {
        if !(self.share >= 0.0 && self.share < 1.0) {
            return Err(invalid("polish share", self.share, "[0, 1)"));
        }
        if !(self.step > 0.0 && self.step <= 1.0) {
            return Err(invalid("polish step", self.step, "(0, 1]"));
        }
        if !(self.min_step > 0.0 && self.min_step < self.step) {
            return Err(invalid(
                "polish minimum step",
                self.min_step,
                format!("(0, polish step = {})", self.step),
            ));
        }
        Ok(())
    }

    /// Evaluations kept for the polish when `start` evaluations precede a total of `budget`.
    pub fn evaluations(&self, start: usize, budget: usize) -> usize {
        (self.share * budget.saturating_sub(start) as f64).round() as usize
    }

    /// Polishes the best point of `history` until it holds `budget` evaluations (or the step
    /// falls below `min_step`), appending every evaluation to `history`.
    pub fn run<O: Objective + ?Sized>(
        &self,
        objective: &O,
        history: &mut Vec<Evaluated>,
        budget: usize,
    ) -> Result<Vec<PolishStep>, OptimiseError> {
        self.validate()?;
        let bounds = objective.bounds().to_vec();
        let d = bounds.len();
        let to_unit = |x: &[f64]| -> Vec<f64> {
            x.iter()
                .zip(&bounds)
                .map(|(v, (lo, hi))| (v - lo) / (hi - lo))
                .collect()
        };
        let from_unit = |u: &[f64]| -> Vec<f64> {
            u.iter()
                .zip(&bounds)
                .map(|(v, &(lo, hi))| {
                    // Exactly on a bound when the unit coordinate is 0 or 1.
                    if *v <= 0.0 {
                        lo
                    } else if *v >= 1.0 {
                        hi
                    } else {
                        (lo + v * (hi - lo)).clamp(lo, hi)
                    }
                })
                .collect()
        };
        let same = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .zip(&bounds)
                .all(|((x, y), (lo, hi))| (x - y).abs() <= 1e-9 * (hi - lo))
        };
        let mut steps = Vec::new();
        let Some((ib, mut best)) = best_evaluated(history) else {
            return Ok(steps);
        };
        let mut centre = to_unit(&history[ib].x);
        let mut h = self.step;
        while history.len() < budget && h >= self.min_step {
            let slope = local_slope(history, &centre, &to_unit);
            let clip = |u: f64| u.clamp(0.0, 1.0);
            let mut poll: Vec<(PollMove, Vec<f64>)> = Vec::new();
            if slope.iter().any(|g| *g != 0.0) {
                let u: Vec<f64> = centre
                    .iter()
                    .zip(&slope)
                    .map(|(c, g)| clip(c - h * g.signum() * f64::from(u8::from(*g != 0.0))))
                    .collect();
                poll.push((PollMove::ModelStep, u));
            }
            let mut moves: Vec<(f64, PollMove, Vec<f64>)> = Vec::new();
            for i in 0..d {
                for direction in [-1i8, 1] {
                    let mut u = centre.clone();
                    u[i] = clip(u[i] + f64::from(direction) * h);
                    let predicted = slope[i] * (u[i] - centre[i]);
                    moves.push((
                        predicted,
                        PollMove::Coordinate {
                            variable: i,
                            direction,
                        },
                        u,
                    ));
                }
            }
            // Stable sort: ties keep the variable order.
            moves.sort_by(|a, b| a.0.total_cmp(&b.0));
            poll.extend(moves.into_iter().map(|(_, k, u)| (k, u)));
            let mut improved = false;
            for (kind, u) in poll {
                if history.len() >= budget {
                    break;
                }
                let x = from_unit(&u);
                let c = from_unit(&centre);
                if same(&x, &c) || history.iter().any(|e| same(&e.x, &x)) {
                    continue;
                }
                let e = evaluate_points(objective, vec![x.clone()])?.remove(0);
                let better = e.value.is_some_and(|v| v < best);
                steps.push(PolishStep {
                    kind,
                    step: h,
                    x,
                    simulated: e.value,
                    improved: better,
                });
                history.push(e);
                if better {
                    best = history.last().and_then(|e| e.value).expect("better");
                    centre = u;
                    improved = true;
                    break;
                }
            }
            if !improved {
                h *= 0.5;
            }
        }
        Ok(steps)
    }
}

/// Slope `g` of the least-squares plane through the `2D + 1` successful points of `history`
/// nearest to `centre` (unit coordinates); zero where it cannot be fitted.
fn local_slope(
    history: &[Evaluated],
    centre: &[f64],
    to_unit: &dyn Fn(&[f64]) -> Vec<f64>,
) -> Vec<f64> {
    let d = centre.len();
    let mut near: Vec<(f64, Vec<f64>, f64)> = history
        .iter()
        .filter_map(|e| {
            let v = e.value?;
            let u = to_unit(&e.x);
            let r2: f64 = u.iter().zip(centre).map(|(a, b)| (a - b).powi(2)).sum();
            Some((r2, u, v))
        })
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(2 * d + 1);
    if near.len() < d + 2 {
        return vec![0.0; d];
    }
    let a = faer::Mat::<f64>::from_fn(near.len(), d + 1, |i, j| {
        if j == 0 {
            1.0
        } else {
            near[i].1[j - 1] - centre[j - 1]
        }
    });
    let b = faer::Mat::<f64>::from_fn(near.len(), 1, |i, _| near[i].2);
    let coef = a.col_piv_qr().solve_lstsq(&b);
    let g: Vec<f64> = (1..=d).map(|j| coef[(j, 0)]).collect();
    if g.iter().all(|v| v.is_finite()) {
        g
    } else {
        vec![0.0; d]
    }
}

#[cfg(test)]
mod tests {
    use super::super::testfunctions::KnownProblem;
    use super::*;
    use crate::study::optimise::ObjectiveError;

    /// `Σ (xᵢ − tᵢ)²` with the target `t` outside the box in some coordinates: the
    /// constrained minimum is `t` clipped to the box (on those bounds).
    struct Shifted {
        bounds: Vec<(f64, f64)>,
        target: Vec<f64>,
    }

    impl Objective for Shifted {
        fn dimension(&self) -> usize {
            self.bounds.len()
        }
        fn bounds(&self) -> &[(f64, f64)] {
            &self.bounds
        }
        fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
            Ok(x.iter()
                .zip(&self.target)
                .map(|(a, b)| (a - b).powi(2))
                .sum())
        }
    }

    #[test]
    fn reaches_an_optimum_on_the_bounds_exactly() {
        let f = Shifted {
            bounds: vec![
                (0.0, 2.0),
                (-1.0, 1.0),
                (10.0, 20.0),
                (0.0, 1.0),
                (0.0, 1.0),
            ],
            target: vec![2.5, -3.0, 14.0, 0.3, 2.0],
        };
        // The constrained optimum: (2, -1, 14, 0.3, 1), value 0.25 + 4 + 1 = 5.25.
        let start = evaluate_points(
            &f,
            vec![
                vec![1.6, -0.7, 15.0, 0.5, 0.8],
                vec![0.5, 0.5, 12.0, 0.1, 0.2],
                vec![1.0, 0.0, 18.0, 0.9, 0.5],
            ],
        )
        .unwrap();
        let mut history = start.clone();
        let steps = Polish::default().run(&f, &mut history, 63).unwrap();
        assert_eq!(history.len(), 3 + steps.len());
        let (ib, v) = best_evaluated(&history).unwrap();
        let x = &history[ib].x;
        assert_eq!((x[0], x[1], x[4]), (2.0, -1.0, 1.0), "on the bounds: {x:?}");
        assert!(v < 5.25 + 1e-3, "{v}");
        assert!(steps
            .iter()
            .any(|s| s.kind == PollMove::ModelStep && s.improved));
        for e in &history {
            for (v, (lo, hi)) in e.x.iter().zip(&f.bounds) {
                assert!(lo <= v && v <= hi);
            }
        }
    }

    #[test]
    fn spends_at_most_the_budget_and_never_repeats_a_point() {
        let f = KnownProblem::branin();
        let start =
            evaluate_points(&f, vec![vec![0.0, 5.0], vec![5.0, 10.0], vec![-2.0, 3.0]]).unwrap();
        let mut history = start.clone();
        Polish::default().run(&f, &mut history, 20).unwrap();
        assert_eq!(history.len(), 20);
        for (i, a) in history.iter().enumerate() {
            for b in &history[i + 1..] {
                assert_ne!(a.x, b.x);
            }
        }
        let before = best_evaluated(&start).unwrap().1;
        assert!(best_evaluated(&history).unwrap().1 < before);
        // Deterministic.
        let mut again = start.clone();
        Polish::default().run(&f, &mut again, 20).unwrap();
        assert_eq!(again, history);
        // Nothing to do when the budget is spent.
        let mut full = start.clone();
        assert!(Polish::default().run(&f, &mut full, 3).unwrap().is_empty());
    }

    #[test]
    fn bad_settings_are_errors() {
        for bad in [
            Polish {
                share: 1.0,
                ..Polish::default()
            },
            Polish {
                step: 0.0,
                ..Polish::default()
            },
            Polish {
                min_step: 0.2,
                ..Polish::default()
            },
        ] {
            assert!(matches!(
                bad.validate(),
                Err(OptimiseError::InvalidSetting { .. })
            ));
        }
        assert_eq!(Polish::default().evaluations(25, 100), 15);
        assert_eq!(Polish::none().evaluations(25, 100), 0);
    }
}
