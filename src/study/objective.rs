//! The simulator as an optimisation objective: parameter values in, a statistic out.

use super::optimise::{Objective, ObjectiveError};
use super::plan::Quantity;
use super::space::Space;
use crate::case::CaseTree;
use crate::simulation::{self, Run};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Minimise a weighted mean of one quantity over one or more speeds, over the box of a space.
#[derive(Debug)]
pub struct SimulationObjective {
    tree: CaseTree,
    space: Space,
    /// (speed [km/h], weight).
    targets: Vec<(f64, f64)>,
    quantity: Quantity,
    bounds: Vec<(f64, f64)>,
    simulations: AtomicUsize,
}

impl SimulationObjective {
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
        }
    }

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

impl Objective for SimulationObjective {
    fn dimension(&self) -> usize {
        self.bounds.len()
    }

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        let case = self
            .space
            .case(&self.tree, x)
            .map_err(|e| ObjectiveError::new(e.to_string()))?;
        let (mut sum, mut weights) = (0.0, 0.0);
        for &(speed, weight) in &self.targets {
            self.simulations.fetch_add(1, Ordering::Relaxed);
            let run =
                simulation::run(&case, speed).map_err(|e| ObjectiveError::new(e.to_string()))?;
            sum += weight * self.quantity.of(&run.summary);
            weights += weight;
        }
        Ok(sum / weights)
    }
}
