//! Parameter studies on top of the simulator: parameter spaces, the resumable parallel batch
//! engine, one-at-a-time sweeps, Sobol sensitivity, surrogates and optimisers.
//!
//! Studies see the simulator only through [`crate::simulation`]: a case and a speed in, a
//! [`crate::simulation::SpeedSummary`] out.

pub mod batch;
pub mod campaign;
pub mod objective;
pub mod optimise;
pub mod plan;
pub mod runner;
pub mod sensitivity;
pub mod shards;
pub mod slurm;
pub mod sobol_study;
pub mod space;
pub mod surrogate;
pub mod sweep;

pub use runner::{BatchStats, NoProgress, Outcome, Progress, RunOptions};

use thiserror::Error;

/// Failures of a study.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// Occurs when a parameter of a space is invalid (unknown path, bad bounds).
    #[error("parameter `{parameter}` = {value}: must be {allowed}")]
    Parameter {
        /// Path or name of the parameter.
        parameter: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Occurs when a space file is not valid TOML or has unknown keys.
    #[error("{source_name}: {message}")]
    SpaceFile {
        /// File name.
        source_name: String,
        /// Parser message.
        message: String,
    },
    /// Occurs when a study setting is out of range (sample size, steps, shard).
    #[error("`{setting}` = {value}: must be {allowed}")]
    Setting {
        /// Setting name.
        setting: String,
        /// Value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Occurs when a results journal cannot be used: another study's, corrupt, or present
    /// without `--resume`. The file is never overwritten.
    #[error("{path}: {message}")]
    Journal {
        /// The journal file.
        path: String,
        /// What is wrong and what to do.
        message: String,
    },
    /// Occurs when shards cannot be merged (different studies, missing jobs, conflicts).
    #[error("merge: {0}")]
    Merge(String),
    /// Occurs when some simulations of a study failed, so that its analysis cannot be made.
    #[error("{failed} of {total} simulations failed (first: job {first_job}: {first_error}); see the journal")]
    FailedRuns {
        /// Number of failed jobs.
        failed: usize,
        /// Number of jobs.
        total: usize,
        /// First failed job.
        first_job: usize,
        /// Its error.
        first_error: String,
    },
    /// Occurs when the Sobol analysis fails.
    #[error(transparent)]
    Sobol(#[from] sensitivity::SobolError),
    /// Occurs when the Sobol analysis of one output at one speed fails (outputs so large that
    /// their variance overflows). An output that is the same in every run is not an error: it
    /// is listed in [`sobol_study::SobolResult::constant_outputs`].
    #[error("Sobol indices of {quantity} at {speed_kmh} km/h: {source}; leave {quantity} out of the outputs (the runs are kept: rerun with --resume)")]
    Analysis {
        /// The output's column name.
        quantity: String,
        /// The speed [km/h].
        speed_kmh: f64,
        /// The analysis's error.
        source: sensitivity::SobolError,
    },
    /// Occurs on an I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// Path involved.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Occurs when a quantity name is unknown.
    #[error(transparent)]
    Quantity(#[from] crate::simulation::UnknownQuantity),
    /// Occurs when the case of a study is invalid.
    #[error(transparent)]
    Case(#[from] crate::case::CaseError),
    /// Occurs when a verification simulation of a study fails.
    #[error("{context}: {source}")]
    Simulation {
        /// What was being simulated.
        context: String,
        /// The failure.
        source: crate::simulation::SpeedError,
    },
    /// Occurs when an optimiser fails or is given a bad setting.
    #[error("{method}: {source}")]
    Optimise {
        /// The method.
        method: String,
        /// The failure.
        source: optimise::OptimiseError,
    },
    /// Occurs when the caller cancelled the study before it finished (the flag of
    /// [`campaign::run_cancellable`], set from another thread: Ctrl-C in Python): there is no
    /// result. Neither the input's fault nor a failed run.
    #[error("cancelled by the caller before the study finished: no result")]
    Cancelled,
    /// Occurs when the output directory holds results that a run would mix with its own.
    #[error("{path}: {message}")]
    OutputDirectory {
        /// The directory.
        path: String,
        /// What is there and what to do.
        message: String,
    },
}

impl StudyError {
    /// Whether the input is at fault (bad setting, space, journal of another study: exit
    /// status 2) rather than the run (failed simulations, I/O: exit status 1).
    pub fn is_input_error(&self) -> bool {
        match self {
            StudyError::Parameter { .. }
            | StudyError::SpaceFile { .. }
            | StudyError::Setting { .. }
            | StudyError::Journal { .. }
            | StudyError::Merge(_)
            | StudyError::Sobol(_)
            | StudyError::Analysis { .. }
            | StudyError::Quantity(_)
            | StudyError::Case(_)
            | StudyError::OutputDirectory { .. } => true,
            StudyError::Optimise { source, .. } => source.is_input_error(),
            StudyError::FailedRuns { .. } | StudyError::Io { .. } | StudyError::Cancelled => false,
            StudyError::Simulation { source, .. } => source.is_input_error(),
        }
    }
}
