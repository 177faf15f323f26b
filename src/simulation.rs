//! One case at one speed: run the interaction, filter the contact force, take the statistics
//! on the evaluation window. This is the function the studies call many times.

use crate::case::{Case, CaseError, FilterKind};
use crate::signal::{force_statistics_ddof, FilterError, ForceStatistics, LowPass, StatsError};
use crate::solver::interaction::{History, Interaction};
use crate::solver::newmark::NewmarkSettings;
use crate::solver::SolveError;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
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
    /// Occurs when a variant of the case (e.g. the finer discretisation of
    /// [`check_discretisation`]) is not a valid case.
    #[error("finer discretisation for the check: {0}")]
    Case(Box<CaseError>),
}

impl From<CaseError> for SimulationError {
    fn from(e: CaseError) -> Self {
        SimulationError::Case(Box::new(e))
    }
}

/// The summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedSummary {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Statistics of the filtered contact force in the evaluation window.
    #[serde(flatten)]
    pub statistics: ForceStatistics,
    /// Largest upward displacement of a support in the window (see [`History`]) \[m\].
    #[serde(rename = "max_support_uplift_m")]
    pub max_support_uplift: Option<f64>,
    /// Time steps of the run (a study's runs stop once the statistics are final:
    /// [`Extent::Statistics`]).
    pub time_steps: usize,
    /// The pantograph's pre-load, the standstill contact force \[N\], when the static force is
    /// referenced to the window mean (absent otherwise: it is the static force).
    #[serde(
        rename = "standstill_force_N",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub standstill_force: Option<f64>,
    /// With several pantographs, each one's statistics in the window it crosses, the first one
    /// first (absent for one pantograph: the fields above are its statistics).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pantographs: Vec<PantographSummary>,
}

/// The statistics of one pantograph of a train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PantographSummary {
    /// Distance behind the first pantograph \[m\].
    #[serde(rename = "distance_m")]
    pub distance: f64,
    /// Statistics of its filtered contact force while it is in the evaluation window.
    #[serde(flatten)]
    pub statistics: ForceStatistics,
    /// Its pre-load, the standstill contact force \[N\].
    #[serde(rename = "standstill_force_N")]
    pub standstill_force: f64,
}

/// The filtered force and window of a pantograph after the first.
#[derive(Debug, Clone)]
pub struct TrailingRun {
    /// Filtered contact force at every step \[N\].
    pub filtered_force: Vec<f64>,
    /// Sample range of its evaluation window.
    pub window: std::ops::Range<usize>,
}

/// A run with its histories.
#[derive(Debug, Clone)]
pub struct Run {
    /// Summary.
    pub summary: SpeedSummary,
    /// Raw histories at every step.
    pub history: History,
    /// Filtered contact force at every step \[N\].
    pub filtered_force: Vec<f64>,
    /// Sample range of the evaluation window.
    pub window: std::ops::Range<usize>,
    /// The other pantographs, in the order of `history.trailing`.
    pub trailing: Vec<TrailingRun>,
}

/// Newmark settings of a case at `speed_kmh` (the time step may depend on the speed).
pub fn newmark_settings(case: &Case, speed_kmh: f64) -> Result<NewmarkSettings, SolveError> {
    let s = &case.simulation;
    NewmarkSettings::new(case.time_step(speed_kmh), s.newmark_gamma, s.newmark_beta)
}

/// Simulates `case` at `speed_kmh` with an already assembled `interaction` of the same case.
pub fn run_with(
    case: &Case,
    interaction: &Interaction,
    speed_kmh: f64,
) -> Result<Run, SimulationError> {
    run_with_cancel(case, interaction, speed_kmh, None)
}

fn run_with_cancel(
    case: &Case,
    interaction: &Interaction,
    speed_kmh: f64,
    cancel: Option<&AtomicBool>,
) -> Result<Run, SimulationError> {
    let window_m = case.evaluation_window();
    let settings = newmark_settings(case, speed_kmh)?;
    let history =
        interaction.run_cancellable(speed_kmh / 3.6, settings, window_m, f64::INFINITY, cancel)?;
    finish(case, interaction, history, settings, speed_kmh)
}

/// The low-pass filter of `case`'s evaluation for samples `time_step` \[s\] apart.
fn evaluation_filter(
    case: &Case,
    time_step: f64,
) -> Result<LowPass, crate::signal::filter::FilterError> {
    LowPass::butterworth(
        case.evaluation.filter_order,
        case.evaluation.filter_cutoff,
        1.0 / time_step,
    )
}

/// The evaluation of one pantograph's force record, `force` \[N\] at `position` \[m\],
/// samples `time_step` \[s\] apart: filtered as `case.evaluation` says, then windowed to the
/// evaluation window. Returns the filtered force, the window's range of samples and the
/// statistics. Every run's summary is computed with it, and so are the feasibility examples'
/// other integrators and rail models, so that they are compared on the same evaluation.
pub fn evaluate_force(
    case: &Case,
    time_step: f64,
    position: &[f64],
    force: &[f64],
) -> Result<(Vec<f64>, std::ops::Range<usize>, ForceStatistics), SimulationError> {
    let filter = evaluation_filter(case, time_step)?;
    let filtered = match case.evaluation.filter {
        FilterKind::ZeroPhase => filter.filtfilt(force)?,
        FilterKind::Causal => filter.causal(force)?,
    };
    let window_m = case.evaluation_window();
    let start = position.partition_point(|&x| x < window_m.0);
    let end = position.partition_point(|&x| x < window_m.1);
    let statistics = force_statistics_ddof(
        &filtered[start..end],
        &force[start..end],
        case.evaluation.std_ddof,
    )?;
    Ok((filtered, start..end, statistics))
}

/// Filter and statistics of a run's history.
fn finish(
    case: &Case,
    interaction: &Interaction,
    history: History,
    settings: NewmarkSettings,
    speed_kmh: f64,
) -> Result<Run, SimulationError> {
    let evaluate = |position: &[f64], force: &[f64]| {
        evaluate_force(case, settings.time_step(), position, force)
    };
    let (filtered_force, window, statistics) = evaluate(&history.position, &history.contact_force)?;
    let mut pantographs = Vec::new();
    let mut trailing = Vec::new();
    let mean_referenced =
        case.pantograph.static_force_reference == crate::case::ForceReference::Mean;
    if !history.trailing.is_empty() {
        pantographs.push(PantographSummary {
            distance: 0.0,
            statistics,
            standstill_force: interaction.collectors[0].contact.static_force,
        });
        for ((t, p), c) in history
            .trailing
            .iter()
            .zip(&case.trailing)
            .zip(&interaction.collectors[1..])
        {
            let (filtered_force, window, statistics) = evaluate(&t.position, &t.contact_force)?;
            pantographs.push(PantographSummary {
                distance: p.distance,
                statistics,
                standstill_force: c.contact.static_force,
            });
            trailing.push(TrailingRun {
                filtered_force,
                window,
            });
        }
    }
    Ok(Run {
        summary: SpeedSummary {
            speed_kmh,
            statistics,
            max_support_uplift: history.max_support_uplift,
            time_steps: history.time.len() - 1,
            standstill_force: mean_referenced
                .then(|| interaction.collectors[0].contact.static_force),
            pantographs,
        },
        history,
        filtered_force,
        window,
        trailing,
    })
}

/// Simulates `case` at `speed_kmh`.
pub fn run(case: &Case, speed_kmh: f64) -> Result<Run, SimulationError> {
    run_with(case, &Interaction::new(case)?, speed_kmh)
}

/// [`run`], stopped with [`SolveError::Cancelled`] soon after `cancel` is set (see
/// [`Interaction::run_cancellable`]): for a caller that must answer an interrupt mid-run,
/// from another thread. Unset, the run is [`run`]'s, bit for bit.
pub fn run_cancellable(
    case: &Case,
    speed_kmh: f64,
    cancel: &AtomicBool,
) -> Result<Run, SimulationError> {
    run_with_cancel(case, &Interaction::new(case)?, speed_kmh, Some(cancel))
}

/// Runs in lock-step together (see [`Interaction::run_lockstep`]).
pub const LOCKSTEP_LANES: usize = crate::linalg::LANES;

/// How far a run goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extent {
    /// To the end of the line: the whole history, as [`run`].
    Line,
    /// Until the statistics of every pantograph are final ([`statistics_end`]): the same
    /// summary as the whole run's but for [`SpeedSummary::time_steps`], and a shorter
    /// history. What studies use: the part of the line after the evaluation window (a third
    /// of the reference case) cannot change the statistics, so it is not simulated.
    Statistics,
}

/// Decay of the zero-phase filter's memory at which [`statistics_end`] cuts a run: what the
/// cut-off part contributes to the filtered force in the window is below `1e-16` of the
/// force's size, under half the rounding unit of the force itself (`2⁻⁵³ ≈ 1.1e-16` of it).
/// About 0.77 s for the default 4th-order 20 Hz filter.
pub const FILTER_MEMORY_DECAY: f64 = 1e-16;

/// The position of the first pantograph \[m\] from which the statistics of a run of `case` at
/// `speed_kmh` no longer change: the last pantograph (`d` behind the first) has left the
/// evaluation window, plus, with the zero-phase filter, the distance run while the filter
/// forgets ([`LowPass::memory_samples`] at [`FILTER_MEMORY_DECAY`]: its backward pass carries
/// later samples into the window). With the causal filter, one step past the window. Also
/// past the uplift window, which is the evaluation window. `f64::INFINITY` when the filter
/// never forgets.
///
/// A run cut there gives the whole run's statistics to rounding: the raw forces are the same
/// bits, and the filtered ones differ by the backward pass's rounding noise (measured: at most
/// 2.2e-14 relative in any statistic, on the reference case at 60 to 250 km/h, with two
/// pantographs, with the causal filter and on the metro line; `tests/library.rs`).
pub fn statistics_end(case: &Case, speed_kmh: f64) -> Result<f64, SimulationError> {
    let dt = case.time_step(speed_kmh);
    let step_m = speed_kmh / 3.6 * dt;
    let last = case.pantographs().map(|p| p.distance).fold(0.0, f64::max);
    let memory = match case.evaluation.filter {
        FilterKind::Causal => Some(1),
        FilterKind::ZeroPhase => evaluation_filter(case, dt)?
            .memory_samples(FILTER_MEMORY_DECAY)
            .map(|n| n + 1),
    };
    Ok(memory.map_or(f64::INFINITY, |n| {
        case.evaluation_window().1 + last + n as f64 * step_m
    }))
}

/// Simulates each `(case, speed_kmh)` of `runs` as far as `extent` says, several at a time in
/// lock-step ([`Interaction::run_lockstep`], [`LOCKSTEP_LANES`] per group), in the order of
/// `runs`. With [`Extent::Line`] the results are those of [`run`] for each to rounding (≈ 1e-11
/// of the largest contact force: a run alone spreads its rail's solve over the SIMD lanes, a
/// lane of a group solves it sequentially, [`Interaction::run_sequential`], bit for bit
/// whatever the group); with
/// [`Extent::Statistics`] each run is the same run stopped at [`statistics_end`]. Lock-step
/// costs less per run (about 3 × on the reference case's study runs, runs on one rail
/// sharing their groups: `cargo bench --bench simulate -- study_runs_per_core`).
/// Single-threaded, like [`run`]; a study parallelises over groups.
pub fn run_many(runs: &[(Case, f64)], extent: Extent) -> Vec<Result<Run, SimulationError>> {
    // Everything that can fail before the time loop, per run.
    let prepared: Vec<Result<(Interaction, NewmarkSettings, f64), SimulationError>> = runs
        .iter()
        .map(|(case, v)| {
            let end_m = match extent {
                Extent::Line => f64::INFINITY,
                Extent::Statistics => statistics_end(case, *v)?,
            };
            Ok((Interaction::new(case)?, newmark_settings(case, *v)?, end_m))
        })
        .collect();
    let mut histories: Vec<Option<Result<History, SolveError>>> =
        runs.iter().map(|_| None).collect();
    let ready: Vec<usize> = (0..runs.len()).filter(|&k| prepared[k].is_ok()).collect();
    for group in ready.chunks(LOCKSTEP_LANES) {
        let request = |k: usize| {
            let (interaction, settings, end_m) = prepared[k].as_ref().expect("ready");
            let (case, v) = &runs[k];
            (
                interaction,
                v / 3.6,
                *settings,
                case.evaluation_window(),
                *end_m,
            )
        };
        let requests: Vec<_> = group.iter().map(|&k| request(k)).collect();
        for (&k, h) in group.iter().zip(Interaction::run_lockstep(&requests)) {
            histories[k] = Some(h);
        }
    }
    prepared
        .into_iter()
        .zip(histories)
        .zip(runs)
        .map(|((p, h), (case, v))| {
            let (interaction, settings, _) = p?;
            let history = h.expect("every ready run ran")?;
            finish(case, &interaction, history, settings, *v)
        })
        .collect()
}

/// Simulates `case` at every speed of `speeds_kmh`, reusing one assembly, the speeds in
/// parallel (each run single-threaded, so the results do not depend on the thread count). The
/// runs come back in the order of `speeds_kmh`.
pub fn run_speeds(case: &Case, speeds_kmh: &[f64]) -> Result<Vec<Run>, SpeedError> {
    run_speeds_cancellable(case, speeds_kmh, &AtomicBool::new(false))
}

/// [`run_speeds`], each run stopped as [`run_cancellable`] stops once `cancel` is set (the
/// error is then the first speed's [`SolveError::Cancelled`]). Unset, the runs are
/// [`run_speeds`]'s, bit for bit.
pub fn run_speeds_cancellable(
    case: &Case,
    speeds_kmh: &[f64],
    cancel: &AtomicBool,
) -> Result<Vec<Run>, SpeedError> {
    use rayon::prelude::*;
    let interaction = Interaction::new(case).map_err(|e| SpeedError {
        speed_kmh: None,
        source: e.into(),
    })?;
    speeds_kmh
        .par_iter()
        .map(|&v| {
            run_with_cancel(case, &interaction, v, Some(cancel)).map_err(|source| SpeedError {
                speed_kmh: Some(v),
                source,
            })
        })
        .collect()
}

/// How far the statistics of a run are from converged in time step and mesh (see
/// [`check_discretisation`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiscretisationCheck {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Time step of the run checked \[s\].
    pub time_step_s: f64,
    /// Elements per span of the run checked.
    pub elements_per_span: usize,
    /// Element-passing frequency `v / l_e` \[Hz\]: a spurious excitation of the contact by the
    /// mesh, harmless when well above the filter cut-off.
    pub element_passing_frequency_hz: f64,
    /// Cut-off of the evaluation filter \[Hz\].
    pub filter_cutoff_hz: f64,
    /// The case's `line.interior_deflection`.
    pub interior_deflection: crate::case::InteriorDeflection,
    /// Per statistic: the change with a finer discretisation and the estimated error.
    pub statistics: Vec<StatisticCheck>,
}

/// One statistic under [`check_discretisation`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatisticCheck {
    /// Statistic, as in `summary.json` (`std_N`, `max_N`, `min_N`, `mean_N`).
    pub statistic: String,
    /// Value of the run checked \[N\].
    pub value: f64,
    /// Value with half the time step \[N\].
    pub half_time_step: f64,
    /// Value with twice the elements per span (same time step) \[N\].
    pub double_elements: f64,
    /// Richardson estimate of the error of `value` \[N\]: `(4/3) |Δ_t| + (4/3) |Δ_e|`, the changes
    /// Δ on halving the step and on halving the element length, each extrapolated as a
    /// second-order error (Newmark is second order in Δt; the mesh converges at least as fast,
    /// measured ≈ 3–4th order, so the estimate is conservative there).
    pub estimated_error: f64,
    /// `estimated_error / |value|` [%].
    pub estimated_error_pct: f64,
}

/// The bound the default discretisation keeps at 40–250 km/h (docs/model.md,
/// "Discretisation") and that [`DiscretisationCheck::advice`] judges by [%].
pub const CONVERGED_PCT: f64 = 0.5;

impl DiscretisationCheck {
    /// The largest estimated relative error over the statistics [%].
    pub fn worst_error_pct(&self) -> f64 {
        self.statistics
            .iter()
            .map(|s| s.estimated_error_pct)
            .fold(0.0, f64::max)
    }

    /// What the check says about this run, in one sentence computed from its numbers: whether
    /// every estimated error is within [`CONVERGED_PCT`], and if not, which refinement moved
    /// the statistics more and what to change. An extreme closer to zero than one σ is judged
    /// against σ, as the convergence tests do (its own relative error has no meaning).
    pub fn advice(&self) -> String {
        let sigma = self
            .statistics
            .iter()
            .find(|s| s.statistic == "std_N")
            .map_or(0.0, |s| s.value.abs());
        let judged = |s: &StatisticCheck| {
            let scale = match s.statistic.as_str() {
                "max_N" | "min_N" => s.value.abs().max(sigma),
                _ => s.value.abs(),
            };
            100.0 * s.estimated_error / scale
        };
        let (worst, name) = self
            .statistics
            .iter()
            .map(|s| (judged(s), s.statistic.as_str()))
            .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a });
        let speed = self.speed_kmh;
        if worst <= CONVERGED_PCT {
            return format!(
                "{speed} km/h: converged: every estimated error is within {CONVERGED_PCT} % \
                 (largest {worst:.3} %, {name})."
            );
        }
        let (time, mesh) = self.statistics.iter().fold((0.0, 0.0), |(t, m), s| {
            (
                t + (s.half_time_step - s.value).abs(),
                m + (s.double_elements - s.value).abs(),
            )
        });
        let head = format!(
            "{speed} km/h: not converged: the estimated error of {name} is {worst:.2} % (over \
             {CONVERGED_PCT} %)"
        );
        if time >= mesh {
            format!(
                "{head}, mostly from the time step (σ, max, min and mean moved by {time:.3} N \
                 in all with Δt/2, {mesh:.3} N with 2× elements): set simulation.time_step below {} s.",
                self.time_step_s
            )
        } else {
            let inside_band = self.element_passing_frequency_hz < self.filter_cutoff_hz;
            let static_hint = if inside_band
                && self.interior_deflection == crate::case::InteriorDeflection::Interpolated
            {
                format!(
                    ", or set line.interior_deflection = \"static\": the element-passing \
                     frequency {:.1} Hz is inside the {} Hz band, where the interpolation's \
                     stiffer rail between the nodes excites the contact",
                    self.element_passing_frequency_hz, self.filter_cutoff_hz
                )
            } else {
                String::new()
            };
            format!(
                "{head}, mostly from the mesh (σ, max, min and mean moved by {mesh:.3} N in all \
                 with 2× elements, {time:.3} N with Δt/2): raise line.elements_per_span above {}{static_hint}.",
                self.elements_per_span
            )
        }
    }
}

/// Runs `case` at `speed_kmh` three times — as given, with half its time step, and with twice
/// its elements per span at the same step — and estimates, per statistic, the error left by
/// the discretisation (Richardson extrapolation, see [`StatisticCheck::estimated_error`]).
/// Costs about five runs.
pub fn check_discretisation(
    case: &Case,
    speed_kmh: f64,
) -> Result<DiscretisationCheck, SimulationError> {
    check_discretisation_cancellable(case, speed_kmh, &AtomicBool::new(false))
}

/// [`check_discretisation`], stopped with [`SolveError::Cancelled`] soon after `cancel` is set:
/// each of its runs is a [`run_cancellable`], so a check is stopped within
/// [`crate::solver::interaction::CANCEL_CHECK_STEPS`] steps of whichever run it is in (from
/// another thread: Ctrl-C in Python). Unset, the check is [`check_discretisation`]'s, bit for
/// bit.
pub fn check_discretisation_cancellable(
    case: &Case,
    speed_kmh: f64,
    cancel: &AtomicBool,
) -> Result<DiscretisationCheck, SimulationError> {
    let dt = case.time_step(speed_kmh);
    let per = case.line.elements_per_span;
    // Both finer cases built before any run: one past a size limit is bad input, found in
    // microseconds (it was found after the base run, seconds in; the Python audit of session 14).
    let (half_case, double_case) = finer_cases(case, speed_kmh)?;
    let base = run_cancellable(case, speed_kmh, cancel)?.summary;
    let half_step = run_cancellable(&half_case, speed_kmh, cancel)?.summary;
    let double_mesh = run_cancellable(&double_case, speed_kmh, cancel)?.summary;
    type Statistic = fn(&SpeedSummary) -> f64;
    let pick: [(&str, Statistic); 4] = [
        ("std_N", |s| s.statistics.std),
        ("max_N", |s| s.statistics.max),
        ("min_N", |s| s.statistics.min),
        ("mean_N", |s| s.statistics.mean),
    ];
    let statistics = pick
        .iter()
        .map(|(name, get)| {
            let (value, half_time_step, double_elements) =
                (get(&base), get(&half_step), get(&double_mesh));
            let estimated_error =
                4.0 / 3.0 * ((value - half_time_step).abs() + (value - double_elements).abs());
            StatisticCheck {
                statistic: name.to_string(),
                value,
                half_time_step,
                double_elements,
                estimated_error,
                estimated_error_pct: 100.0 * estimated_error / value.abs(),
            }
        })
        .collect();
    Ok(DiscretisationCheck {
        speed_kmh,
        time_step_s: dt,
        elements_per_span: per,
        element_passing_frequency_hz: speed_kmh / 3.6 / case.element_length(),
        filter_cutoff_hz: case.evaluation.filter_cutoff,
        interior_deflection: case.line.interior_deflection,
        statistics,
    })
}

/// Simulates every speed of the case (`simulation.speeds_kmh`) in parallel: the library call
/// behind `rocs simulate`.
pub fn simulate(case: &Case) -> Result<Vec<Run>, SpeedError> {
    run_speeds(case, &case.simulation.speeds_kmh)
}

/// The two finer cases [`check_discretisation`] runs at `speed_kmh`: half the time step, and
/// twice the elements per span. An error when one is not a valid case (past a size limit).
fn finer_cases(case: &Case, speed_kmh: f64) -> Result<(Case, Case), SimulationError> {
    let (dt, per) = (case.time_step(speed_kmh), case.line.elements_per_span);
    let finer = |time_step: f64, elements_per_span: usize| {
        case.tree()
            .with_discretisation(time_step, elements_per_span)
            .map_err(|e| SimulationError::Case(Box::new(e)))
    };
    Ok((finer(dt / 2.0, per)?, finer(dt, 2 * per)?))
}

/// Checks, running nothing, that [`check_speeds`] can refine `case` at each of its speeds: the
/// check of the input `rocs simulate --check-discretisation` makes before its runs.
pub fn check_discretisation_input(case: &Case) -> Result<(), SpeedError> {
    for &v in &case.simulation.speeds_kmh {
        finer_cases(case, v).map_err(|source| SpeedError {
            speed_kmh: Some(v),
            source,
        })?;
    }
    Ok(())
}

/// [`check_discretisation`] at every speed of the case, in parallel.
pub fn check_speeds(case: &Case) -> Result<Vec<DiscretisationCheck>, SpeedError> {
    use rayon::prelude::*;
    (case.simulation.speeds_kmh.par_iter())
        .map(|&v| {
            check_discretisation(case, v).map_err(|source| SpeedError {
                speed_kmh: Some(v),
                source,
            })
        })
        .collect()
}

/// A failed simulation of [`run_speeds`], with the speed it failed at.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("simulation{} failed: {source}", speed_kmh.map_or(String::new(), |v| format!(" at {v} km/h")))]
pub struct SpeedError {
    /// The speed [km/h]; `None` when the assembly failed, before any speed.
    pub speed_kmh: Option<f64>,
    /// The cause.
    #[source]
    pub source: SimulationError,
}

impl SpeedError {
    /// Whether the input is at fault (exit status 2): only when a variant of the case is not a
    /// valid case ([`SimulationError::is_input_error`]); a simulation that fails is a failure
    /// of the run (blow-up, solver), the case having been validated.
    pub fn is_input_error(&self) -> bool {
        self.source.is_input_error()
    }
}

impl SimulationError {
    /// Whether the input is at fault (exit status 2) rather than the run (exit status 1): a
    /// variant of the case that is not a valid case.
    pub fn is_input_error(&self) -> bool {
        matches!(self, SimulationError::Case(_))
    }
}

/// What `rocs simulate` writes to `summary.json`: the case, its evaluation window and the
/// statistics at each speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// rocs version that made it.
    pub rocs_version: String,
    /// Name of the case.
    pub case_name: String,
    /// Evaluation window (start, end) \[m\].
    pub evaluation_window_m: (f64, f64),
    /// Statistics per speed, in the order simulated.
    pub speeds: Vec<SpeedSummary>,
    /// The effective case, as its TOML tree in JSON.
    pub case: serde_json::Value,
    /// Per speed, the discretisation check, when asked for ([`check_discretisation`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discretisation_check: Option<Vec<DiscretisationCheck>>,
}

impl Summary {
    /// The summary of `runs` of `case`.
    pub fn new(case: &Case, runs: &[Run]) -> Summary {
        Summary {
            rocs_version: env!("CARGO_PKG_VERSION").into(),
            case_name: case.name.clone(),
            evaluation_window_m: case.evaluation_window(),
            speeds: runs.iter().map(|r| r.summary.clone()).collect(),
            case: case.tree().to_json(),
            discretisation_check: None,
        }
    }
}

/// A quantity of a run that studies analyse and optimisations minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// σ of the filtered contact force \[N\].
    Std,
    /// Mean contact force \[N\].
    Mean,
    /// Maximum \[N\].
    Max,
    /// Minimum \[N\].
    Min,
    /// Fm + 3σ \[N\].
    StatMax,
    /// Fm − 3σ \[N\].
    StatMin,
    /// Contact loss [%].
    ContactLoss,
}

/// A quantity name that is none of [`Quantity`]'s.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("quantity `{0}`: must be one of std, mean, max, min, stat_max, stat_min, contact_loss")]
pub struct UnknownQuantity(pub String);

impl UnknownQuantity {
    /// Always an input error.
    pub fn is_input_error(&self) -> bool {
        true
    }
}

impl Quantity {
    /// All quantities.
    pub const ALL: [Quantity; 7] = [
        Quantity::Std,
        Quantity::Mean,
        Quantity::Max,
        Quantity::Min,
        Quantity::StatMax,
        Quantity::StatMin,
        Quantity::ContactLoss,
    ];

    /// Name with unit, as in CSV headers.
    pub fn column(&self) -> &'static str {
        match self {
            Quantity::Std => "std_N",
            Quantity::Mean => "mean_N",
            Quantity::Max => "max_N",
            Quantity::Min => "min_N",
            Quantity::StatMax => "stat_max_N",
            Quantity::StatMin => "stat_min_N",
            Quantity::ContactLoss => "contact_loss_pct",
        }
    }

    /// A readable name with its unit, for titles and sentences: "σ \[N\]".
    pub fn label(&self) -> &'static str {
        match self {
            Quantity::Std => "σ [N]",
            Quantity::Mean => "mean [N]",
            Quantity::Max => "maximum [N]",
            Quantity::Min => "minimum [N]",
            Quantity::StatMax => "Fm + 3σ [N]",
            Quantity::StatMin => "Fm − 3σ [N]",
            Quantity::ContactLoss => "contact loss [%]",
        }
    }

    /// Parses `std`, `mean`, `max`, `min`, `stat_max`, `stat_min`, `contact_loss`.
    pub fn parse(text: &str) -> Result<Quantity, UnknownQuantity> {
        serde_json::from_value(serde_json::Value::String(text.to_string()))
            .map_err(|_| UnknownQuantity(text.into()))
    }

    /// Whether larger is better (the minimum force and Fm − 3σ are maximised).
    pub fn maximised(&self) -> bool {
        matches!(self, Quantity::Min | Quantity::StatMin)
    }

    /// Its value in a summary.
    pub fn of(&self, s: &SpeedSummary) -> f64 {
        let f = &s.statistics;
        match self {
            Quantity::Std => f.std,
            Quantity::Mean => f.mean,
            Quantity::Max => f.max,
            Quantity::Min => f.min,
            Quantity::StatMax => f.stat_max,
            Quantity::StatMin => f.stat_min,
            Quantity::ContactLoss => f.contact_loss_pct,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::interaction::CANCEL_CHECK_STEPS;

    /// The reference case on 8 spans: the checks below run it several times.
    fn short_case() -> Case {
        crate::case::CaseTree::short_reference().build().unwrap()
    }

    /// The error of a run stopped at its first check of `cancel`.
    fn stopped_at_first_check(case: &Case, speed_kmh: f64) -> SimulationError {
        SimulationError::Solve(SolveError::Cancelled {
            time_s: CANCEL_CHECK_STEPS as f64 * case.time_step(speed_kmh),
        })
    }

    /// Unset, the cancellable check's three values of each statistic are those of the three
    /// runs without a flag ([`run`]), bit for bit; set before the call, it stops at the first
    /// check of its first run, running none of its three runs to the end. (The plain
    /// [`check_discretisation`] is this function with an unset flag, so it is no reference.)
    #[test]
    fn a_cancelled_discretisation_check_stops_in_its_first_run() {
        let case = short_case();
        let speed = 120.0;
        let unset =
            check_discretisation_cancellable(&case, speed, &AtomicBool::new(false)).unwrap();
        let (half, double) = finer_cases(&case, speed).unwrap();
        let std = |c: &Case| run(c, speed).unwrap().summary.statistics.std.to_bits();
        let s = &unset.statistics[0];
        assert_eq!(s.statistic, "std_N");
        assert_eq!(
            [s.value, s.half_time_step, s.double_elements].map(f64::to_bits),
            [std(&case), std(&half), std(&double)]
        );
        let err =
            check_discretisation_cancellable(&case, speed, &AtomicBool::new(true)).unwrap_err();
        assert_eq!(err, stopped_at_first_check(&case, speed));
    }

    /// The same for the runs at several speeds (the campaign's verifications).
    #[test]
    fn cancelled_runs_at_several_speeds_stop_at_the_first_check() {
        let case = short_case();
        let speeds = [90.0, 120.0];
        // Against runs without a flag ([`run`]): `run_speeds` is this with an unset flag.
        let plain: Vec<Run> = speeds.iter().map(|&v| run(&case, v).unwrap()).collect();
        let unset = run_speeds_cancellable(&case, &speeds, &AtomicBool::new(false)).unwrap();
        assert_eq!(plain.len(), unset.len());
        for (a, b) in plain.iter().zip(&unset) {
            assert_eq!(
                serde_json::to_string(&a.summary).unwrap(),
                serde_json::to_string(&b.summary).unwrap()
            );
            let bits =
                |r: &Run| -> Vec<u64> { r.filtered_force.iter().map(|f| f.to_bits()).collect() };
            assert_eq!(bits(a), bits(b));
        }
        let err = run_speeds_cancellable(&case, &speeds, &AtomicBool::new(true)).unwrap_err();
        let speed = err.speed_kmh.expect("a run's error, not the assembly's");
        assert_eq!(err.source, stopped_at_first_check(&case, speed));
    }
}
