//! What the study runners share: where a study keeps its journal, how it reports progress, and
//! the engine call that runs a [`Study`]'s jobs on a worker pool.

use super::batch::{self, BatchOptions, JobRecord, Shard};
use super::plan::Study;
use super::StudyError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// How to run a study.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Directory of the journal (and, for the callers that write them, of the results).
    pub dir: PathBuf,
    /// Continue the journal in `dir` instead of refusing to touch it.
    pub resume: bool,
    /// Move a journal of a finished or other study aside (to `journal.jsonl.old-<n>`) and start
    /// afresh. Nothing is deleted.
    pub force: bool,
    /// Run only this slice of the jobs.
    pub shard: Option<Shard>,
    /// Worker threads; `None`: all cores. The results do not depend on it.
    pub threads: Option<usize>,
}

/// Progress of a running study. The CLI draws a bar; a library user may ignore it.
pub trait Progress: Sync {
    /// `done` of `total` jobs are finished.
    fn jobs(&self, done: usize, total: usize) {
        let _ = (done, total);
    }
    /// A line of news (a stage started, an optimiser iteration).
    fn note(&self, text: &str) {
        let _ = text;
    }
}

/// Reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// What a batch run cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BatchStats {
    /// Records in the journal (of the slice, when sharded).
    pub records: usize,
    /// Of which failed.
    pub failed: usize,
    /// Runs computed by this call (the others were in the journal already).
    pub fresh: usize,
    /// Wall time of this call \[s\].
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Time spent inside the simulations, summed over the threads \[s\].
    pub simulating_s: f64,
}

impl BatchStats {
    /// Mean time per fresh run \[s\]; 0 without fresh runs.
    pub fn seconds_per_run(&self) -> f64 {
        if self.fresh > 0 {
            self.simulating_s / self.fresh as f64
        } else {
            0.0
        }
    }

    /// Share of the threads' time spent outside the simulations [%].
    pub fn overhead_pct(&self) -> f64 {
        if self.fresh > 0 {
            100.0 * (1.0 - self.simulating_s / (self.wall_s * self.threads as f64)).max(0.0)
        } else {
            0.0
        }
    }
}

/// The outcome of a study runner: the typed result, or `None` for a shard (whose records are
/// only in its journal, to be joined by [`super::shards::merge`]).
#[derive(Debug, Clone)]
pub struct Outcome<T> {
    /// The cost of the run.
    pub stats: BatchStats,
    /// The journal written.
    pub journal: PathBuf,
    /// The result; `None` when only a shard ran.
    pub result: Option<T>,
}

/// Moves `path` aside to the first free `<name>.old-<n>` and returns the new name.
pub fn move_aside(path: &Path) -> Result<PathBuf, StudyError> {
    let io = |source| StudyError::Io {
        path: path.display().to_string(),
        source,
    };
    let mut n = 1;
    loop {
        let mut name = path.as_os_str().to_owned();
        name.push(format!(".old-{n}"));
        let aside = PathBuf::from(name);
        if !aside.exists() {
            std::fs::rename(path, &aside).map_err(io)?;
            return Ok(aside);
        }
        n += 1;
    }
}

/// Runs the jobs of `study` (of `options.shard`) through the batch engine and returns the
/// records sorted by job, with the cost.
pub fn execute(
    study: &Study,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<(Vec<JobRecord>, BatchStats), StudyError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| StudyError::Io {
            path: "worker threads".into(),
            source: std::io::Error::other(e),
        })?;
    // Every sample's case built, and checked, before anything is written.
    let costs = pool.install(|| study.job_costs())?;
    // Held before anything touches the folder, so that a second process (even with force)
    // is refused instead of moving a running study's journal aside.
    let _lock = batch::lock(&options.dir, options.shard)?;
    let journal = batch::journal_path(&options.dir, options.shard);
    if options.force && journal.exists() {
        let aside = move_aside(&journal)?;
        progress.note(&format!(
            "moved the previous journal aside to {}",
            aside.display()
        ));
    }
    let start = std::time::Instant::now();
    let simulating_ns = AtomicU64::new(0);
    let fresh = AtomicUsize::new(0);
    let records = pool.install(|| {
        batch::run(
            &options.dir,
            &study.spec_json(),
            study.n_jobs(),
            BatchOptions {
                resume: options.resume,
                shard: options.shard,
                costs: Some(&costs),
            },
            |jobs| {
                let t = std::time::Instant::now();
                let results = study.evaluate_many(jobs);
                simulating_ns.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
                fresh.fetch_add(jobs.len(), Ordering::Relaxed);
                results
            },
            &|done, total| progress.jobs(done, total),
        )
    })?;
    let stats = BatchStats {
        records: records.len(),
        failed: records.iter().filter(|r| r.error.is_some()).count(),
        fresh: fresh.into_inner(),
        wall_s: start.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
        simulating_s: simulating_ns.into_inner() as f64 * 1e-9,
    };
    Ok((records, stats))
}
