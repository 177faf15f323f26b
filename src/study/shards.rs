//! Sharded studies: which shards of a study are complete, and joining their journals into the
//! study's result.

use super::batch::{self, Shard};
use super::plan::{Study, StudySpec};
use super::sobol_study::{Analysis, SobolResult};
use super::sweep::SweepResult;
use super::StudyError;
use std::path::{Path, PathBuf};

/// The state of one shard of a study laid out as `<dir>/shard-<k>/journal-shard-<k>-of-<n>.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub enum ShardStatus {
    /// Every job of the shard is in its journal.
    Complete,
    /// There is no journal.
    Missing {
        /// The journal expected.
        journal: PathBuf,
    },
    /// Some jobs are missing.
    Incomplete {
        /// The journal.
        journal: PathBuf,
        /// Jobs recorded.
        done: usize,
        /// Jobs of the shard.
        expected: usize,
    },
}

impl ShardStatus {
    /// Why the shard needs (re)running, or `None` when complete.
    pub fn reason(&self) -> Option<String> {
        match self {
            ShardStatus::Complete => None,
            ShardStatus::Missing { journal } => Some(format!("no journal ({})", journal.display())),
            ShardStatus::Incomplete {
                journal,
                done,
                expected,
            } => Some(format!(
                "{done} of {expected} runs in {}",
                journal.display()
            )),
        }
    }
}

/// The status of each of the `count` shards of the study of `fingerprint` in `dir`. A damaged
/// journal, or one of another study, is an error naming it.
pub fn status(dir: &Path, count: usize, fingerprint: &str) -> Result<Vec<ShardStatus>, StudyError> {
    let mut out = Vec::with_capacity(count);
    for index in 0..count {
        let shard = Shard { index, count };
        let path = batch::journal_path(&dir.join(format!("shard-{index}")), Some(shard));
        if !path.exists() {
            out.push(ShardStatus::Missing { journal: path });
            continue;
        }
        let journal = batch::inspect(&path).map_err(|e| StudyError::Journal {
            path: path.display().to_string(),
            message: format!(
                "{e}\nmove the damaged journal away to recompute shard {index} from scratch"
            ),
        })?;
        let h = &journal.header;
        if h.fingerprint != fingerprint || h.shard != Some(shard) {
            return Err(StudyError::Journal {
                path: path.display().to_string(),
                message: format!(
                    "belongs to another study (fingerprint {}, {}) than the one given \
                     (fingerprint {fingerprint}, {}): give the same study \
                     settings as when it was submitted, or another output directory",
                    h.fingerprint,
                    batch::Shard::describe(h.shard),
                    batch::Shard::describe(Some(shard)),
                ),
            });
        }
        if h.rocs_version != env!("CARGO_PKG_VERSION") {
            // Its task would be refused on --resume (`batch::run`); say so here, on the login
            // node, rather than in a failed task.
            return Err(StudyError::Journal {
                path: path.display().to_string(),
                message: format!(
                    "was started by rocs {} and this is rocs {}: {}; resubmit with rocs {}, or \
                     run the study again with this version into another output directory",
                    h.rocs_version,
                    env!("CARGO_PKG_VERSION"),
                    batch::ONE_VERSION,
                    h.rocs_version
                ),
            });
        }
        let expected = batch::shard_jobs(h.jobs, shard);
        let done = journal.jobs.iter().filter(|&&j| shard.contains(j)).count();
        out.push(if done < expected {
            ShardStatus::Incomplete {
                journal: path,
                done,
                expected,
            }
        } else {
            ShardStatus::Complete
        });
    }
    Ok(out)
}

/// The result of a merged study.
#[derive(Debug, Clone)]
pub enum Merged {
    /// A sweep.
    Sweep(SweepResult),
    /// A Sobol study.
    Sobol(Box<SobolResult>),
}

/// Joins the shard journals `inputs` (files, or directories holding them) into
/// `dir/journal.jsonl` and analyses the study. Refuses to replace a journal already in `dir`
/// unless `force`, which moves it aside. The analysis settings of a Sobol study are those kept
/// beside the first input journal (see [`Analysis`]), else the defaults.
pub fn merge(inputs: &[PathBuf], dir: &Path, force: bool) -> Result<(Merged, usize), StudyError> {
    // Inputs that are not there are the user's mistake (exit status 2), named before any is
    // read.
    if let Some(missing) = inputs.iter().find(|i| !i.exists()) {
        return Err(StudyError::Merge(format!(
            "{}: no such shard folder or journal",
            missing.display()
        )));
    }
    // Every input is read and checked before anything is created in `dir` (an incomplete
    // shard left a lock file in a new folder).
    let joined = batch::join(inputs)?;
    let mut spec: StudySpec = serde_json::from_value(joined.spec().clone())
        .map_err(|e| StudyError::Merge(format!("journal header holds no valid study: {e}")))?;
    let mut analysis = None;
    if let StudySpec::Sensitivity(s) = &mut spec {
        analysis = inputs.iter().find_map(|i| {
            let d = if i.is_dir() { i.as_path() } else { i.parent()? };
            Analysis::read(d)
        });
        if let Some(a) = &analysis {
            a.apply(s);
        }
    }
    let study = Study::new(spec)?;
    // One writer of `dir` from the check below to the written journal.
    let _lock = batch::lock(dir, None)?;
    let journal = batch::journal_path(dir, None);
    if journal.exists() {
        if force {
            super::runner::move_aside(&journal)?;
        } else {
            return Err(StudyError::Journal {
                path: journal.display().to_string(),
                message: "a journal is already there and is never overwritten: merge into \
                          another output directory, or force to move it aside"
                    .into(),
            });
        }
    }
    joined.write(dir)?;
    if let Some(a) = &analysis {
        a.write(dir)?;
    }
    let records = joined.records;
    let merged = match &study.spec {
        StudySpec::Sweep(_) => Merged::Sweep(SweepResult::from_records(&study, &records)),
        StudySpec::Sensitivity(_) => {
            Merged::Sobol(Box::new(SobolResult::from_records(&study, &records)?))
        }
    };
    Ok((merged, records.len()))
}
