//! One case at one speed: run the interaction, filter the contact force, take the statistics
//! on the evaluation window. This is the function the studies call many times.

use crate::case::Case;
use crate::signal::{force_statistics, FilterError, ForceStatistics, LowPass, StatsError};
use crate::solver::interaction::{History, Interaction};
use crate::solver::newmark::NewmarkSettings;
use crate::solver::SolveError;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Failures of a simulation.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimulationError {
    /// Occurs when the solver fails or the integration blows up.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// Occurs when the filter cannot be designed or the record is too short for it.
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// Occurs when the statistics cannot be taken (empty window, non-finite force).
    #[error(transparent)]
    Stats(#[from] StatsError),
}

/// The summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedSummary {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Statistics of the filtered contact force in the evaluation window.
    #[serde(flatten)]
    pub statistics: ForceStatistics,
    /// Largest upward displacement of a support in the window (see [`History`]) [m].
    #[serde(rename = "max_support_uplift_m")]
    pub max_support_uplift: Option<f64>,
    /// Time steps of the run.
    pub time_steps: usize,
}

/// A run with its histories.
#[derive(Debug, Clone)]
pub struct Run {
    /// Summary.
    pub summary: SpeedSummary,
    /// Raw histories at every step.
    pub history: History,
    /// Filtered contact force at every step [N].
    pub filtered_force: Vec<f64>,
    /// Sample range of the evaluation window.
    pub window: std::ops::Range<usize>,
}

/// Newmark settings of a case.
pub fn newmark_settings(case: &Case) -> Result<NewmarkSettings, SolveError> {
    let s = &case.simulation;
    NewmarkSettings::new(s.time_step, s.newmark_gamma, s.newmark_beta)
}

/// Simulates `case` at `speed_kmh` with an already assembled `interaction` of the same case.
pub fn run_with(
    case: &Case,
    interaction: &Interaction,
    speed_kmh: f64,
) -> Result<Run, SimulationError> {
    let window_m = case.evaluation_window();
    let history = interaction.run(speed_kmh / 3.6, newmark_settings(case)?, window_m)?;
    let filter = LowPass::butterworth(
        case.evaluation.filter_order,
        case.evaluation.filter_cutoff,
        1.0 / case.simulation.time_step,
    )?;
    let filtered_force = filter.filtfilt(&history.contact_force)?;
    let start = history.position.partition_point(|&x| x < window_m.0);
    let end = history.position.partition_point(|&x| x < window_m.1);
    let statistics = force_statistics(
        &filtered_force[start..end],
        &history.contact_force[start..end],
    )?;
    Ok(Run {
        summary: SpeedSummary {
            speed_kmh,
            statistics,
            max_support_uplift: history.max_support_uplift,
            time_steps: history.time.len() - 1,
        },
        history,
        filtered_force,
        window: start..end,
    })
}

/// Simulates `case` at `speed_kmh`.
pub fn run(case: &Case, speed_kmh: f64) -> Result<Run, SimulationError> {
    run_with(case, &Interaction::new(case)?, speed_kmh)
}

/// Simulates `case` at every speed of `speeds_kmh`, reusing one assembly.
pub fn run_speeds(case: &Case, speeds_kmh: &[f64]) -> Result<Vec<Run>, SimulationError> {
    let interaction = Interaction::new(case)?;
    speeds_kmh
        .iter()
        .map(|&v| run_with(case, &interaction, v))
        .collect()
}
