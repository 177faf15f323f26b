//! The simulator as an optimisation objective: parameter values in, a statistic out.

use super::optimise::{Objective, ObjectiveError};
use super::plan::Quantity;
use super::space::Space;
use crate::case::CaseTree;
use crate::simulation::{self, Run};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The cancel flag of an objective built without one: never set.
static NEVER: AtomicBool = AtomicBool::new(false);

/// Minimise a weighted mean of one quantity over one or more speeds, over the box of a space.
#[derive(Debug)]
pub struct SimulationObjective<'c> {
    tree: CaseTree,
    space: Space,
    /// (speed [km/h], weight).
    targets: Vec<(f64, f64)>,
    quantity: Quantity,
    bounds: Vec<(f64, f64)>,
    simulations: AtomicUsize,
    /// Stops the evaluations once set ([`SimulationObjective::cancellable`]).
    cancel: &'c AtomicBool,
}

impl SimulationObjective<'static> {
    /// The objective `Σ wᵢ q(vᵢ) / Σ wᵢ` for `targets = [(vᵢ, wᵢ)]`.
    pub fn new(tree: CaseTree, space: Space, targets: Vec<(f64, f64)>, quantity: Quantity) -> Self {
        let bounds = space
            .parameters
            .iter()
            .map(|p| (p.lower, p.upper))
            .collect();
        SimulationObjective {
            tree,
            space,
            targets,
            quantity,
            bounds,
            simulations: AtomicUsize::new(0),
            cancel: &NEVER,
        }
    }

    /// The objective with its evaluations stopped by `cancel` (set from another thread): once
    /// it is set, a simulation in progress stops within
    /// [`crate::solver::interaction::CANCEL_CHECK_STEPS`] steps
    /// ([`simulation::run_cancellable`]), a new evaluation fails before it builds its case,
    /// and [`Objective::cancelled`] says so, so that the optimisers stop instead of ranking
    /// the failures `+∞` and spending the rest of their budget. Unset, every value is
    /// [`SimulationObjective::new`]'s, bit for bit.
    pub fn cancellable(self, cancel: &AtomicBool) -> SimulationObjective<'_> {
        SimulationObjective { cancel, ..self }
    }
}

impl SimulationObjective<'_> {
    /// Simulations run so far (one per speed per evaluation).
    pub fn simulations(&self) -> usize {
        self.simulations.load(Ordering::Relaxed)
    }

    /// Full runs of the design `x` at `speed_kmh` (for histories; not counted).
    pub fn run(&self, x: &[f64], speed_kmh: f64) -> Result<Run, String> {
        let case = self.space.case(&self.tree, x).map_err(|e| e.to_string())?;
        simulation::run(&case, speed_kmh).map_err(|e| e.to_string())
    }
}

impl Objective for SimulationObjective<'_> {
    fn dimension(&self) -> usize {
        self.bounds.len()
    }

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        if self.cancelled() {
            return Err(ObjectiveError::new(
                "cancelled before the simulation started",
            ));
        }
        let case = self
            .space
            .case(&self.tree, x)
            .map_err(|e| ObjectiveError::new(e.to_string()))?;
        let (mut sum, mut weights) = (0.0, 0.0);
        for &(speed, weight) in &self.targets {
            self.simulations.fetch_add(1, Ordering::Relaxed);
            let run = simulation::run_cancellable(&case, speed, self.cancel)
                .map_err(|e| ObjectiveError::new(e.to_string()))?;
            sum += weight * self.quantity.of(&run.summary);
            weights += weight;
        }
        Ok(sum / weights)
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objective() -> SimulationObjective<'static> {
        let tree = CaseTree::short_reference();
        let space = Space::builtin("paper5", &tree).unwrap();
        SimulationObjective::new(tree, space, vec![(90.0, 1.0), (120.0, 2.0)], Quantity::Std)
    }

    /// Unset, a cancellable objective's value is the weighted mean of runs without a flag
    /// ([`simulation::run`]), bit for bit; set, an evaluation fails without simulating and the
    /// objective says it was cancelled.
    #[test]
    fn a_cancelled_objective_fails_before_simulating() {
        let plain = objective();
        let x: Vec<f64> = plain
            .bounds()
            .iter()
            .map(|(lo, hi)| 0.3 * lo + 0.7 * hi)
            .collect();
        let case = plain.space.case(&plain.tree, &x).unwrap();
        let std = |v: f64| simulation::run(&case, v).unwrap().summary.statistics.std;
        let value = (1.0 * std(90.0) + 2.0 * std(120.0)) / 3.0;
        let unset = AtomicBool::new(false);
        let cancellable = objective().cancellable(&unset);
        assert_eq!(cancellable.evaluate(&x).unwrap().to_bits(), value.to_bits());
        assert!(!cancellable.cancelled());
        assert_eq!(cancellable.simulations(), 2);
        unset.store(true, Ordering::Relaxed);
        assert!(cancellable.cancelled());
        let err = cancellable.evaluate(&x).unwrap_err();
        assert!(err.message.contains("cancelled"), "{err}");
        assert_eq!(
            cancellable.simulations(),
            2,
            "no simulation after the cancel"
        );
    }
}
