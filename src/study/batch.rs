//! The batch engine: many simulations on all cores, streamed to a journal as they finish,
//! resumable, and sliceable into shards for other machines.
//!
//! The journal is JSON Lines: a header (format, study fingerprint, job count, shard, the full
//! study specification), then one line per finished job, in completion order. A job's result
//! depends only on the job, never on the thread count or the order of completion, so any set of
//! journals of one study can be merged and resumed.
//!
//! **Integrity.** Each record carries a CRC-32 (IEEE, the `crc32fast` crate) of its own text:
//! the record line with its `"crc32"` member removed, byte for byte as written. A record
//! whose checksum does not match, that is not a well-formed record (a job index outside the
//! study or the shard, neither or both of a result and an error), or that contradicts an
//! earlier record of the same job is corruption: the study stops with a message naming the
//! line, and the file is never modified. Identical duplicates (the same job recorded twice
//! with the same content) are harmless and read once. Journals of format 1 (rocs before the
//! checksums) are still read, as legacy: their records have no checksum and are only checked
//! for form; records appended to them on resume carry one.
//!
//! **Durability.** A kill (Ctrl-C, kill -9) loses nothing that was written: each record is
//! written whole by one `write` call as soon as its run finishes. Against a power loss or an
//! OS crash, a background thread syncs the journal (`fdatasync`) continuously while records
//! arrive: a record is on disk at most two syncs after its run finished (a sync takes about
//! 5 ms on the 2-core machine of the README, measured with one `fdatasync` per 31-byte append;
//! a network file system may take longer). So a power loss loses at most the runs that
//! finished in those last few milliseconds, plus those still running. The workers never wait
//! for the disk. A torn last line, the mark of such a crash, is cut off on resume; any other
//! damage stops the study with a message, and the file is never overwritten.
//!
//! **One writer.** A study folder's journal is written by one process at a time: [`run`] and
//! [`Joined::write`] hold an exclusive advisory lock ([`lock`], the `fs4` crate: `flock` on Unix,
//! `LockFileEx` on Windows) on `<journal>.lock` next to the journal, and a second rocs process
//! is refused at once. The lock dies with its process (even kill -9), so the lock file left
//! behind means nothing by itself and may be deleted when no rocs runs.

use super::StudyError;
use crate::simulation::SpeedSummary;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, Weak};

/// Journal format written: 2 has a checksum on every record.
const JOURNAL_FORMAT: u32 = 2;
/// The format before checksums, still read (see the module documentation).
const LEGACY_FORMAT: u32 = 1;
/// The member of a record line that holds its checksum.
const CHECKSUM_MEMBER: &str = ",\"crc32\":\"";

/// Jobs handed to one call of the evaluator (a group a batched kernel could advance together).
pub const JOB_GROUP: usize = crate::simulation::LOCKSTEP_LANES;

/// One slice of a study: the jobs `j` with `j mod count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `0 <= K < N`.
    pub fn parse(text: &str) -> Result<Shard, StudyError> {
        let bad = || StudyError::Setting {
            setting: "--shard".into(),
            value: text.into(),
            allowed: "K/N with 0 <= K < N, e.g. 0/4 (the Slurm array index / array size)".into(),
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether `job` belongs to this shard (round robin, so that slow and fast jobs mix).
    pub fn contains(&self, job: usize) -> bool {
        job % self.count == self.index
    }

    /// The slice a journal holds, in words for messages: `shard K/N` or `the whole study`.
    pub fn describe(shard: Option<Shard>) -> String {
        match shard {
            Some(s) => format!("shard {}/{}", s.index, s.count),
            None => "the whole study".into(),
        }
    }
}

/// The first line of a journal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JournalHeader {
    /// Journal format version.
    pub rocs_journal: u32,
    /// rocs version that started the study.
    pub rocs_version: String,
    /// Hash of the specification: journals of one study share it.
    pub fingerprint: String,
    /// Number of jobs of the whole study.
    pub jobs: usize,
    /// The slice this journal holds, if any.
    pub shard: Option<Shard>,
    /// The full study specification.
    pub spec: serde_json::Value,
}

/// One finished job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// Job index.
    pub job: usize,
    /// Result, when the simulation succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<SpeedSummary>,
    /// Error, when it failed (e.g. a numerical blow-up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Why journals of two rocs versions are not combined: a version may change results (even
/// at the level of rounding), and a study's outputs must come from one model. The fingerprint
/// does not see it: it hashes the specification, not the code.
pub(crate) const ONE_VERSION: &str = "results of two rocs versions are not combined into one study";

/// FNV-1a 64 of the canonical JSON of a specification.
pub fn fingerprint(spec: &serde_json::Value) -> String {
    let text = serde_json::to_string(spec).expect("JSON serialises");
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

/// What differs between two studies' specifications, in words: the top-level settings, and
/// for the files the case reads, which file's content changed.
fn spec_differences(old: &serde_json::Value, new: &serde_json::Value) -> String {
    let empty = serde_json::Map::new();
    let (old, new) = (
        old.as_object().unwrap_or(&empty),
        new.as_object().unwrap_or(&empty),
    );
    let mut keys: Vec<&String> = old.keys().chain(new.keys()).collect();
    keys.sort();
    keys.dedup();
    let mut parts = Vec::new();
    for key in keys.into_iter().filter(|k| old.get(*k) != new.get(*k)) {
        if key != super::plan::INPUT_FILES_KEY {
            parts.push(format!("`{key}`"));
            continue;
        }
        let files = |m: &serde_json::Map<String, serde_json::Value>| {
            m.get(key)
                .and_then(|v| v.as_object())
                .cloned()
                .unwrap_or_default()
        };
        let (was, now) = (files(old), files(new));
        let mut fields: Vec<&String> = was.keys().chain(now.keys()).collect();
        fields.sort();
        fields.dedup();
        for field in fields.into_iter().filter(|f| was.get(*f) != now.get(*f)) {
            let path = now
                .get(field)
                .or(was.get(field))
                .and_then(|e| e["path"].as_str());
            parts.push(format!(
                "the content of the file `{field}` names ({})",
                path.unwrap_or("no file")
            ));
        }
    }
    if parts.is_empty() {
        // Same specification: the job count or the slice differs.
        "a different slice or job count".into()
    } else {
        format!("they differ in {}", parts.join(", "))
    }
}

/// FNV-1a 64 of `bytes`. Written here because a journal's hashes must be the same in every
/// process and every rocs build (std's `DefaultHasher` promises neither), and FNV is four
/// lines; it guards against accidents, not against an adversary.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// The journal file of a study (or of one shard of it) in `dir`.
pub fn journal_path(dir: &Path, shard: Option<Shard>) -> PathBuf {
    match shard {
        None => dir.join("journal.jsonl"),
        Some(s) => dir.join(format!("journal-shard-{}-of-{}.jsonl", s.index, s.count)),
    }
}

fn journal_error(path: &Path, message: impl Into<String>) -> StudyError {
    StudyError::Journal {
        path: path.display().to_string(),
        message: message.into(),
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The journal line of a record: its JSON with a `"crc32"` member (8 hex digits) appended,
/// the CRC-32 of the JSON text without that member.
pub fn record_line(record: &JobRecord) -> String {
    let text = serde_json::to_string(record).expect("record serialises");
    let crc = crc32fast::hash(text.as_bytes());
    let mut line = String::with_capacity(text.len() + 24);
    line.push_str(&text[..text.len() - 1]);
    line.push_str(CHECKSUM_MEMBER);
    line.push_str(&format!("{crc:08x}\"}}\n"));
    line
}

/// Reads one record line (without its newline); `Err` says what is wrong with it.
fn parse_record(line: &str, legacy: bool) -> Result<JobRecord, String> {
    let text = match line.rfind(CHECKSUM_MEMBER) {
        Some(at) => {
            // A string in JSON cannot hold an unescaped `"`, so the last `,"crc32":"` is ours.
            let hex = line[at + CHECKSUM_MEMBER.len()..]
                .strip_suffix("\"}")
                .filter(|h| h.len() == 8)
                .ok_or("its checksum member is malformed")?;
            let stored = u32::from_str_radix(hex, 16).map_err(|_| "its checksum is not hex")?;
            let text = format!("{}}}", &line[..at]);
            let actual = crc32fast::hash(text.as_bytes());
            if actual != stored {
                return Err(format!(
                    "its checksum does not match its content (stored {stored:08x}, computed {actual:08x}): the line was altered"
                ));
            }
            text
        }
        None if legacy => line.to_string(),
        None => return Err("it has no checksum".into()),
    };
    let record: JobRecord =
        serde_json::from_str(&text).map_err(|e| format!("it is not a job record ({e})"))?;
    match (&record.summary, &record.error) {
        (Some(_), None) | (None, Some(_)) => Ok(record),
        (None, None) => Err(format!(
            "the record of job {} has neither a result nor an error",
            record.job
        )),
        (Some(_), Some(_)) => Err(format!(
            "the record of job {} has both a result and an error",
            record.job
        )),
    }
}

/// A journal read back: its header, its records (one per job, in file order), and the byte
/// length of its intact part.
struct ReadJournal {
    header: JournalHeader,
    records: Vec<JobRecord>,
    intact_len: u64,
}

fn read_journal(path: &Path) -> Result<ReadJournal, StudyError> {
    let file = std::fs::File::open(path).map_err(io(path))?;
    let mut reader = std::io::BufReader::new(file);
    let mut line = String::new();
    let mut offset = 0u64;
    reader.read_line(&mut line).map_err(io(path))?;
    let header: JournalHeader = serde_json::from_str(line.trim_end())
        .ok()
        .filter(|h: &JournalHeader| {
            line.ends_with('\n') && [JOURNAL_FORMAT, LEGACY_FORMAT].contains(&h.rocs_journal)
        })
        .ok_or_else(|| {
            journal_error(
                path,
                "not a rocs study journal of a known format (bad header); it was left untouched",
            )
        })?;
    let legacy = header.rocs_journal == LEGACY_FORMAT;
    offset += line.len() as u64;
    let mut records: Vec<JobRecord> = Vec::new();
    let mut first_line_of: Vec<Option<usize>> = vec![None; header.jobs];
    let mut number = 1;
    let corrupt = |number: usize, why: &str| {
        journal_error(
            path,
            format!(
                "corrupt record at line {number}: {why}; the journal was left untouched (move it away to recompute its runs)"
            ),
        )
    };
    loop {
        line.clear();
        let n = reader.read_line(&mut line).map_err(io(path))?;
        if n == 0 {
            break;
        }
        number += 1;
        if !line.ends_with('\n') {
            // A torn final line (no newline: nothing follows it) is what a crash leaves.
            break;
        }
        let record = parse_record(line.trim_end_matches(['\n', '\r']), legacy)
            .map_err(|why| corrupt(number, &why))?;
        if record.job >= header.jobs {
            return Err(corrupt(
                number,
                &format!(
                    "job {} is outside the study's {} jobs",
                    record.job, header.jobs
                ),
            ));
        }
        if let Some(s) = header.shard.filter(|s| !s.contains(record.job)) {
            return Err(corrupt(
                number,
                &format!(
                    "job {} does not belong to shard {}/{}",
                    record.job, s.index, s.count
                ),
            ));
        }
        match first_line_of[record.job] {
            Some(first) => {
                let earlier = records
                    .iter()
                    .find(|r| r.job == record.job)
                    .expect("recorded job");
                if *earlier != record {
                    return Err(corrupt(
                        number,
                        &format!(
                            "job {} is recorded twice with different results (first at line {first})",
                            record.job
                        ),
                    ));
                }
            }
            None => {
                first_line_of[record.job] = Some(number);
                records.push(record);
            }
        }
        offset += n as u64;
    }
    Ok(ReadJournal {
        header,
        records,
        intact_len: offset,
    })
}

/// The exclusive hold of one journal by this process (see [`lock`]); released on drop.
#[derive(Debug, Clone)]
pub struct JournalLock {
    _file: Arc<std::fs::File>,
}

/// The lock file of a journal: `<journal>.lock`.
pub fn lock_path(dir: &Path, shard: Option<Shard>) -> PathBuf {
    let mut name = journal_path(dir, shard).into_os_string();
    name.push(".lock");
    PathBuf::from(name)
}

/// Takes the exclusive lock of the journal of `shard` in `dir` (created if needed), or fails
/// at once with a message naming the folder when another process holds it. Within one process
/// the lock is shared: a second call returns another handle to the same hold (so that a
/// command may lock its folder before it calls [`run`]).
pub fn lock(dir: &Path, shard: Option<Shard>) -> Result<JournalLock, StudyError> {
    static HELD: Mutex<Vec<(PathBuf, Weak<std::fs::File>)>> = Mutex::new(Vec::new());
    crate::fsio::create_dir_durable(dir).map_err(io(dir))?;
    let path = lock_path(dir, shard);
    let key = dir
        .canonicalize()
        .map_err(io(dir))?
        .join(path.file_name().expect("lock file name"));
    let mut held = HELD.lock().unwrap_or_else(|p| p.into_inner());
    held.retain(|(_, w)| w.strong_count() > 0);
    if let Some(file) = held
        .iter()
        .find(|(k, _)| *k == key)
        .and_then(|(_, w)| w.upgrade())
    {
        return Ok(JournalLock { _file: file });
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    match fs4::FileExt::try_lock(&file) {
        Ok(()) => {}
        Err(fs4::TryLockError::WouldBlock) => {
            return Err(journal_error(
                dir,
                format!(
                "this study folder is in use: another rocs process holds its journal lock ({}); \
wait for that process to finish, or give this study another output directory",
                path.display()
            ),
            ))
        }
        Err(fs4::TryLockError::Error(source)) => {
            return Err(StudyError::Io {
                path: path.display().to_string(),
                source,
            })
        }
    }
    let file = Arc::new(file);
    held.push((key, Arc::downgrade(&file)));
    Ok(JournalLock { _file: file })
}

/// Syncs the journal in the background while records arrive (see the module documentation).
struct Syncer {
    state: Mutex<SyncState>,
    wake: Condvar,
}

#[derive(Default)]
struct SyncState {
    /// Records were written since the last sync started.
    dirty: bool,
    /// No more records will come.
    finished: bool,
}

impl Syncer {
    fn new() -> Self {
        Syncer {
            state: Mutex::new(SyncState::default()),
            wake: Condvar::new(),
        }
    }

    fn mark(&self, f: impl FnOnce(&mut SyncState)) {
        f(&mut self.state.lock().unwrap_or_else(|p| p.into_inner()));
        self.wake.notify_one();
    }

    /// The syncing loop: returns when finished and everything written is synced.
    fn run(&self, file: &std::fs::File) -> std::io::Result<()> {
        loop {
            {
                let mut state = self.state.lock().unwrap_or_else(|p| p.into_inner());
                while !state.dirty && !state.finished {
                    state = self.wake.wait(state).unwrap_or_else(|p| p.into_inner());
                }
                if !state.dirty {
                    return Ok(());
                }
                state.dirty = false;
            }
            file.sync_data()?;
        }
    }
}

/// What a journal holds, read without running anything (to find the shards to resubmit).
#[derive(Debug, Clone)]
pub struct JournalContents {
    /// Its header.
    pub header: JournalHeader,
    /// The distinct jobs it records as finished (succeeded or failed), sorted.
    pub jobs: Vec<usize>,
}

/// Reads a journal as a resume would: a torn last line (a crash) is ignored, other damage is
/// an error. The file is not modified.
pub fn inspect(path: &Path) -> Result<JournalContents, StudyError> {
    let read = read_journal(path)?;
    let mut jobs: Vec<usize> = read.records.iter().map(|r| r.job).collect();
    jobs.sort_unstable();
    jobs.dedup();
    Ok(JournalContents {
        header: read.header,
        jobs,
    })
}

/// Number of jobs of shard `index` of `count` in a study of `jobs` jobs: ⌈(jobs − index) / count⌉.
pub fn shard_jobs(jobs: usize, shard: Shard) -> usize {
    jobs.saturating_sub(shard.index).div_ceil(shard.count)
}

/// How to run a batch.
#[derive(Debug, Clone, Copy, Default)]
pub struct BatchOptions<'a> {
    /// Continue an existing journal instead of refusing to touch it.
    pub resume: bool,
    /// Run only this slice.
    pub shard: Option<Shard>,
    /// The cost of each job ([`Study::job_costs`]): jobs are handed out in the order of
    /// [`lockstep_order`]; `None`: in job order. Only the order of work changes, never a
    /// result.
    ///
    /// [`Study::job_costs`]: super::plan::Study::job_costs
    pub costs: Option<&'a [JobCost]>,
}

/// What a job costs, and which jobs may share their rail in lock-step: the engine's order of
/// work ([`lockstep_order`]). Only the order of work depends on it, never a result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobCost {
    /// Number of time steps.
    pub steps: f64,
    /// A fingerprint of what makes the rail's matrices: jobs with the same one have the same
    /// rail (a collision only costs time: the lock-step kernel shares a rail only when the
    /// matrices are the same bits, [`crate::linalg::LaneBand`]).
    pub rail: u64,
}

impl JobCost {
    /// The cost of running `case` at `speed_kmh`. The rail's fingerprint hashes the line, the
    /// rail, the supports, the damping and the Newmark settings at that speed (their `Debug`
    /// text, which writes every number so that it reads back exactly), not the pantographs.
    pub fn of(case: &crate::case::Case, speed_kmh: f64) -> Self {
        use std::hash::{Hash, Hasher};
        let s = &case.simulation;
        let text = format!(
            "{:?}",
            (
                &case.line,
                &case.rail,
                &case.supports,
                &case.damping,
                case.time_step(speed_kmh),
                s.newmark_gamma,
                s.newmark_beta,
            )
        );
        // SipHash with fixed keys: the same fingerprint in every process.
        let mut hasher = std::hash::DefaultHasher::new();
        text.hash(&mut hasher);
        Self {
            steps: case.time_steps(speed_kmh),
            rail: hasher.finish(),
        }
    }
}

/// Orders `jobs` for the engine, whose groups of work are consecutive chunks of [`JOB_GROUP`]:
/// by number of steps, ties in job order (so that the runs of a group last about equally
/// long), except that jobs of the same length on the same rail (a study's samples that change
/// only the pantograph) fill whole chunks first, so that a group stores its one rail once
/// and its runs share their unit responses (see [`crate::simulation::run_many`]). The chunks
/// stay in increasing length; a chunk of fewer than [`JOB_GROUP`] comes last.
pub fn lockstep_order(jobs: &mut Vec<usize>, costs: &[JobCost]) {
    jobs.sort_by(|&a, &b| costs[a].steps.total_cmp(&costs[b].steps).then(a.cmp(&b)));
    let mut chunks: Vec<Vec<usize>> = Vec::new();
    let mut rest: Vec<usize> = Vec::new();
    for same_length in jobs.chunk_by(|&a, &b| costs[a].steps == costs[b].steps) {
        // Jobs on one rail, in order of first appearance.
        let mut rails: Vec<(u64, Vec<usize>)> = Vec::new();
        for &job in same_length {
            match rails.iter_mut().find(|(r, _)| *r == costs[job].rail) {
                Some((_, list)) => list.push(job),
                None => rails.push((costs[job].rail, vec![job])),
            }
        }
        let mut left = Vec::new();
        for (_, list) in rails {
            let whole = list.len() / JOB_GROUP * JOB_GROUP;
            chunks.extend(list[..whole].chunks(JOB_GROUP).map(<[usize]>::to_vec));
            left.extend_from_slice(&list[whole..]);
        }
        left.sort_unstable();
        rest.extend(left);
    }
    chunks.extend(rest.chunks(JOB_GROUP).map(<[usize]>::to_vec));
    // Stable: a short chunk (the last of `rest`) stays behind the chunks of its length.
    chunks.sort_by(|a, b| {
        (a.len() < JOB_GROUP)
            .cmp(&(b.len() < JOB_GROUP))
            .then(costs[a[0]].steps.total_cmp(&costs[b[0]].steps))
    });
    *jobs = chunks.concat();
}

/// Runs the jobs `0..jobs` of the study `spec` (those of `options.shard`), skipping those
/// already in the journal, and returns all records of the slice sorted by job.
///
/// `evaluate` runs a group of jobs (up to [`JOB_GROUP`], which it may batch)
/// and returns one result per job; `progress(done, total)` is called as jobs finish.
pub fn run<F>(
    dir: &Path,
    spec: &serde_json::Value,
    jobs: usize,
    options: BatchOptions<'_>,
    evaluate: F,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<JobRecord>, StudyError>
where
    F: Fn(&[usize]) -> Vec<Result<SpeedSummary, String>> + Sync,
{
    let _lock = lock(dir, options.shard)?;
    let path = journal_path(dir, options.shard);
    let header = JournalHeader {
        rocs_journal: JOURNAL_FORMAT,
        rocs_version: env!("CARGO_PKG_VERSION").into(),
        fingerprint: fingerprint(spec),
        jobs,
        shard: options.shard,
        spec: spec.clone(),
    };
    let mut done = Vec::new();
    if path.exists() {
        if !options.resume {
            return Err(journal_error(
                &path,
                "a study journal is already here; pass --resume to continue it, or choose another --out",
            ));
        }
        let old = read_journal(&path)?;
        if old.header.fingerprint != header.fingerprint
            || old.header.shard != header.shard
            || old.header.jobs != header.jobs
        {
            return Err(journal_error(
                &path,
                format!(
                    "belongs to another study (fingerprint {}, {} jobs, {}; this one {}, {} jobs, {}): \
                     {}; it was left untouched — use another --out",
                    old.header.fingerprint,
                    old.header.jobs,
                    Shard::describe(old.header.shard),
                    header.fingerprint,
                    header.jobs,
                    Shard::describe(header.shard),
                    spec_differences(&old.header.spec, &header.spec)
                ),
            ));
        }
        if old.header.rocs_version != header.rocs_version {
            return Err(journal_error(
                &path,
                format!(
                    "was started by rocs {} and this is rocs {}: {ONE_VERSION}. Finish it with \
                     rocs {}, or run it with this version into another --out; it was left \
                     untouched",
                    old.header.rocs_version, header.rocs_version, old.header.rocs_version
                ),
            ));
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(io(&path))?;
        if file.metadata().map_err(io(&path))?.len() != old.intact_len {
            // Cut the torn last line, durably, before appending after it.
            file.set_len(old.intact_len).map_err(io(&path))?;
            file.sync_all().map_err(io(&path))?;
        }
        done = old.records;
    } else {
        let mut text = serde_json::to_string(&header).expect("header serialises");
        text.push('\n');
        crate::fsio::write_atomic(&path, text.as_bytes()).map_err(io(&path))?;
    }
    let mut finished = vec![false; jobs];
    for r in &done {
        finished[r.job] = true;
    }
    let mut pending: Vec<usize> = (0..jobs)
        .filter(|&j| options.shard.is_none_or(|s| s.contains(j)) && !finished[j])
        .collect();
    if let Some(costs) = options.costs {
        lockstep_order(&mut pending, costs);
    }
    let total = done.len() + pending.len();
    progress(done.len(), total);

    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .map_err(io(&path))?;
    let writer = Mutex::new(&file);
    let syncer = Syncer::new();
    let count = AtomicUsize::new(done.len());
    let (new, synced) = std::thread::scope(|scope| {
        let background = scope.spawn(|| syncer.run(&file));
        let new = pending
            .par_chunks(JOB_GROUP)
            .flat_map_iter(|jobs| jobs.iter().copied().zip(evaluate(jobs)))
            .map(|(job, result)| {
                let record = match result {
                    Ok(summary) => JobRecord {
                        job,
                        summary: Some(summary),
                        error: None,
                    },
                    Err(error) => JobRecord {
                        job,
                        summary: None,
                        error: Some(error),
                    },
                };
                let line = record_line(&record);
                // One write call per record, so that a kill never leaves half a record
                // before another one.
                (*writer.lock().unwrap_or_else(|p| p.into_inner()))
                    .write_all(line.as_bytes())
                    .map_err(io(&path))?;
                syncer.mark(|s| s.dirty = true);
                progress(count.fetch_add(1, Ordering::Relaxed) + 1, total);
                Ok(record)
            })
            .collect::<Result<Vec<_>, StudyError>>();
        syncer.mark(|s| s.finished = true);
        let synced = background
            .join()
            .expect("the journal syncer does not panic");
        (new, synced)
    });
    let new = new?;
    synced.map_err(io(&path))?;
    file.sync_all().map_err(io(&path))?;
    done.extend(new);
    done.sort_by_key(|r| r.job);
    Ok(done)
}

/// The journals of a study's shards joined, checked and not yet written ([`join`]).
#[derive(Debug)]
pub struct Joined {
    header: JournalHeader,
    /// Every job's record, in job order.
    pub records: Vec<JobRecord>,
}

impl Joined {
    /// The study's specification, as its journals' header holds it.
    pub fn spec(&self) -> &serde_json::Value {
        &self.header.spec
    }

    /// Writes the joined journal as `dir/journal.jsonl` (atomically, under its lock).
    pub fn write(&self, dir: &Path) -> Result<(), StudyError> {
        let mut text = serde_json::to_string(&self.header).expect("header serialises");
        text.push('\n');
        for r in &self.records {
            text.push_str(&record_line(r));
        }
        let _lock = lock(dir, None)?;
        let path = journal_path(dir, None);
        crate::fsio::write_atomic(&path, text.as_bytes()).map_err(io(&path))
    }
}

/// Joins the journals of a study's shards (files, or directories holding `journal*.jsonl`),
/// reading only: refuses journals of different studies, conflicting records and incomplete
/// sets, naming what is missing, before anything is written ([`Joined::write`] writes).
pub fn join(inputs: &[PathBuf]) -> Result<Joined, StudyError> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(io(input))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("journal") && n.ends_with(".jsonl"))
                })
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    if files.is_empty() {
        return Err(StudyError::Merge(
            "no journal files found in the inputs".into(),
        ));
    }
    let journals = files
        .iter()
        .map(|f| read_journal(f))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &journals[0].header;
    for (f, j) in files.iter().zip(&journals) {
        if j.header.fingerprint != first.fingerprint || j.header.jobs != first.jobs {
            return Err(StudyError::Merge(format!(
                "{} is from another study (fingerprint {}, {} jobs) than {} ({}, {} jobs): {}",
                f.display(),
                j.header.fingerprint,
                j.header.jobs,
                files[0].display(),
                first.fingerprint,
                first.jobs,
                spec_differences(&j.header.spec, &first.spec)
            )));
        }
    }
    if let Some((f, j)) =
        (files.iter().zip(&journals)).find(|(_, j)| j.header.rocs_version != first.rocs_version)
    {
        return Err(StudyError::Merge(format!(
            "{} was written by rocs {} and {} by rocs {}: {ONE_VERSION}; run the shards with \
             one version",
            f.display(),
            j.header.rocs_version,
            files[0].display(),
            first.rocs_version
        )));
    }
    let mut by_job: Vec<Option<JobRecord>> = vec![None; first.jobs];
    for (f, j) in files.iter().zip(&journals) {
        for r in &j.records {
            match &by_job[r.job] {
                Some(existing) if existing != r => {
                    return Err(StudyError::Merge(format!(
                        "job {} has two different results (one in {})",
                        r.job,
                        f.display()
                    )))
                }
                _ => by_job[r.job] = Some(r.clone()),
            }
        }
    }
    let missing: Vec<usize> = (0..first.jobs).filter(|&j| by_job[j].is_none()).collect();
    if !missing.is_empty() {
        let shards: Vec<String> = files
            .iter()
            .zip(&journals)
            .map(|(f, j)| format!("{} has {} records", f.display(), j.records.len()))
            .collect();
        return Err(StudyError::Merge(format!(
            "{} of {} jobs are missing (e.g. job {}): incomplete or missing shards — resubmit them with --resume; {}",
            missing.len(),
            first.jobs,
            missing[0],
            shards.join(", ")
        )));
    }
    let records: Vec<JobRecord> = by_job.into_iter().flatten().collect();
    let header = JournalHeader {
        rocs_journal: JOURNAL_FORMAT,
        shard: None,
        ..first.clone()
    };
    Ok(Joined { header, records })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::ForceStatistics;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rocs-batch-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn summary(job: usize) -> SpeedSummary {
        let x = job as f64;
        SpeedSummary {
            speed_kmh: 120.0,
            statistics: ForceStatistics {
                mean: 100.0 + x,
                std: 0.1 * x + 1.0 / 3.0,
                max: 150.0,
                min: 50.0,
                stat_max: 140.0,
                stat_min: 60.0,
                contact_loss_pct: 0.0,
                samples: 1000,
            },
            max_support_uplift: Some(1e-4),
            time_steps: 7200,
            standstill_force: None,
            pantographs: Vec::new(),
        }
    }

    /// A study of `jobs` fake jobs (job 3 fails) in `dir`.
    fn study(dir: &Path, jobs: usize, resume: bool) -> Result<Vec<JobRecord>, StudyError> {
        let options = BatchOptions {
            costs: None,
            resume,
            shard: None,
        };
        let spec = serde_json::json!({"fake": jobs});
        run(
            dir,
            &spec,
            jobs,
            options,
            |jobs: &[usize]| {
                jobs.iter()
                    .map(|&j| {
                        if j == 3 {
                            Err("blew up".into())
                        } else {
                            Ok(summary(j))
                        }
                    })
                    .collect()
            },
            &|_, _| {},
        )
    }

    fn message(e: StudyError) -> String {
        e.to_string()
    }

    /// With costs, the groups handed to the evaluator hold jobs of about equal cost, cheapest
    /// first (ties in job order); the records still come back in job order.
    #[test]
    fn jobs_are_handed_out_in_increasing_cost() {
        let dir = scratch("costs");
        let jobs = 2 * JOB_GROUP + 3;
        // Costs in an order unrelated to the job numbers: job j costs (5 j) mod jobs.
        let costs: Vec<JobCost> = (0..jobs)
            .map(|j| JobCost {
                steps: ((5 * j) % jobs) as f64,
                rail: j as u64,
            })
            .collect();
        let seen = Mutex::new(Vec::new());
        let options = BatchOptions {
            costs: Some(&costs),
            resume: false,
            shard: None,
        };
        let records = run(
            &dir,
            &serde_json::json!({"fake": jobs}),
            jobs,
            options,
            |group: &[usize]| {
                seen.lock().unwrap().push(group.to_vec());
                group.iter().map(|&j| Ok(summary(j))).collect()
            },
            &|_, _| {},
        )
        .unwrap();
        let mut groups = seen.into_inner().unwrap();
        groups.sort_by(|a, b| costs[a[0]].steps.total_cmp(&costs[b[0]].steps));
        let handed: Vec<f64> = groups.iter().flatten().map(|&j| costs[j].steps).collect();
        let expected: Vec<f64> = (0..jobs).map(|c| c as f64).collect();
        assert_eq!(handed, expected, "groups of consecutive costs");
        assert!(groups.iter().all(|g| g.len() <= JOB_GROUP));
        let order: Vec<usize> = records.iter().map(|r| r.job).collect();
        assert_eq!(order, (0..jobs).collect::<Vec<_>>());
    }

    /// Jobs of one length on one rail fill whole chunks of [`JOB_GROUP`]; the others follow
    /// by length and job; every job is handed out once; a short chunk comes last.
    #[test]
    fn jobs_on_one_rail_fill_whole_groups() {
        // 30 jobs: lengths 2 and 1 alternate in blocks of 10; rails: job j on rail j % 3 for
        // the first 20, its own for the rest.
        let costs: Vec<JobCost> = (0..30)
            .map(|j| JobCost {
                steps: if (j / 10) % 2 == 0 { 2.0 } else { 1.0 },
                rail: if j < 20 {
                    (j % 3) as u64
                } else {
                    100 + j as u64
                },
            })
            .collect();
        let mut order: Vec<usize> = (0..30).rev().collect();
        lockstep_order(&mut order, &costs);
        let mut all = order.clone();
        all.sort_unstable();
        assert_eq!(all, (0..30).collect::<Vec<_>>(), "every job once");
        let chunks: Vec<&[usize]> = order.chunks(JOB_GROUP).collect();
        let whole_on_one_rail: Vec<&[usize]> = chunks
            .iter()
            .copied()
            .filter(|c| c.len() == JOB_GROUP && c.iter().all(|&j| costs[j] == costs[c[0]]))
            .collect();
        // Length 1 (jobs 10..20): rails 0, 1, 2 hold 3, 4, 3 jobs; length 2 (jobs 0..10 and
        // 20..30): at most 4 on one rail. No rail has a whole chunk.
        assert!(whole_on_one_rail.is_empty());
        // Now 10 jobs of one length on one rail.
        let costs: Vec<JobCost> = (0..30)
            .map(|j| JobCost {
                steps: if j % 2 == 0 { 2.0 } else { 1.0 },
                rail: if j % 2 == 0 && j < 20 { 7 } else { j as u64 },
            })
            .collect();
        let mut order: Vec<usize> = (0..30).collect();
        lockstep_order(&mut order, &costs);
        let chunks: Vec<&[usize]> = order.chunks(JOB_GROUP).collect();
        // The 10 even jobs below 20 share rail 7 and length 2: one whole chunk of the first 8.
        assert!(
            chunks.contains(&&[0, 2, 4, 6, 8, 10, 12, 14][..]),
            "{chunks:?}"
        );
        // By length: the odd jobs (length 1) first, then the rest of length 2 in job order.
        assert_eq!(chunks[0], &[1, 3, 5, 7, 9, 11, 13, 15]);
        assert_eq!(chunks[1], &[17, 19, 21, 23, 25, 27, 29, 16]);
        assert_eq!(chunks.len(), 4);
        assert_eq!(chunks[3], &[18, 20, 22, 24, 26, 28], "the short chunk last");
        assert_eq!(chunks[2], &[0, 2, 4, 6, 8, 10, 12, 14]);
    }

    #[test]
    fn records_carry_a_checksum_of_their_text() {
        let r = JobRecord {
            job: 7,
            summary: Some(summary(7)),
            error: None,
        };
        let line = record_line(&r);
        assert!(
            line.ends_with("\"}\n") && line.contains(",\"crc32\":\""),
            "{line}"
        );
        let plain = serde_json::to_string(&r).unwrap();
        let crc = format!("{:08x}", crc32fast::hash(plain.as_bytes()));
        assert!(line.contains(&crc), "{line} {crc}");
        assert_eq!(parse_record(line.trim_end(), false).unwrap(), r);
        // An error text that mimics the checksum member cannot fool the reader.
        let sly = JobRecord {
            job: 1,
            summary: None,
            error: Some(",\"crc32\":\"00000000\"}".into()),
        };
        assert_eq!(
            parse_record(record_line(&sly).trim_end(), false).unwrap(),
            sly
        );
    }

    #[test]
    fn r10_5_journal_record_without_value_is_rejected() {
        let dir = scratch("novalue");
        study(&dir, 6, false).unwrap();
        let journal = journal_path(&dir, None);
        let bad = record_line(&JobRecord {
            job: 98 % 6,
            summary: None,
            error: None,
        });
        let mut text = std::fs::read_to_string(&journal).unwrap();
        text.push_str(&bad);
        std::fs::write(&journal, &text).unwrap();
        let err = message(study(&dir, 6, true).unwrap_err());
        assert!(
            err.contains("line 8") && err.contains("neither a result nor an error"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(&journal).unwrap(),
            text,
            "untouched"
        );
        // The literal `{"job":98}` (no checksum, job out of range) is refused too.
        let mut text = std::fs::read_to_string(&journal).unwrap();
        text = text.replace(&bad, "{\"job\":98}\n");
        std::fs::write(&journal, &text).unwrap();
        let err = message(inspect(&journal).unwrap_err());
        assert!(err.contains("corrupt record at line 8"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn r10_5_journal_conflicting_duplicate_is_corruption() {
        let dir = scratch("conflict");
        study(&dir, 6, false).unwrap();
        let journal = journal_path(&dir, None);
        let text = std::fs::read_to_string(&journal).unwrap();
        let mut other = summary(2);
        other.statistics.std += 1.0;
        let conflicting = record_line(&JobRecord {
            job: 2,
            summary: Some(other),
            error: None,
        });
        std::fs::write(&journal, format!("{text}{conflicting}")).unwrap();
        let err = message(study(&dir, 6, true).unwrap_err());
        assert!(
            err.contains("job 2 is recorded twice with different results"),
            "{err}"
        );
        // An identical duplicate is harmless: read once.
        let line = text.lines().nth(2).unwrap();
        std::fs::write(&journal, format!("{text}{line}\n")).unwrap();
        let records = study(&dir, 6, true).unwrap();
        assert_eq!(records.len(), 6);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn r10_5_journal_altered_record_fails_its_checksum() {
        let dir = scratch("altered");
        study(&dir, 6, false).unwrap();
        let journal = journal_path(&dir, None);
        let text = std::fs::read_to_string(&journal).unwrap();
        // A digit of a result changed, the JSON still valid.
        let line = text.lines().nth(3).unwrap();
        let altered = line.replacen("\"max_N\":150.0", "\"max_N\":151.0", 1);
        assert_ne!(altered, line);
        std::fs::write(&journal, text.replacen(line, &altered, 1)).unwrap();
        let err = message(study(&dir, 6, true).unwrap_err());
        assert!(
            err.contains("line 4") && err.contains("checksum does not match"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn r10_5_legacy_journal_without_checksums_is_read_and_continued() {
        let dir = scratch("legacy");
        study(&dir, 6, false).unwrap();
        let journal = journal_path(&dir, None);
        let text = std::fs::read_to_string(&journal).unwrap();
        let mut lines = text.lines();
        let mut header: JournalHeader = serde_json::from_str(lines.next().unwrap()).unwrap();
        header.rocs_journal = LEGACY_FORMAT;
        let mut legacy = serde_json::to_string(&header).unwrap() + "\n";
        // Format 1: records without checksum; keep four of the six.
        for l in lines.take(4) {
            let r = parse_record(l, false).unwrap();
            legacy.push_str(&serde_json::to_string(&r).unwrap());
            legacy.push('\n');
        }
        std::fs::write(&journal, &legacy).unwrap();
        let records = study(&dir, 6, true).unwrap();
        assert_eq!(records.len(), 6);
        let after = std::fs::read_to_string(&journal).unwrap();
        assert!(after.starts_with(&legacy));
        assert_eq!(after.matches("crc32").count(), 2, "new records carry one");
        // In a current-format journal a record without checksum is refused.
        let current = text.replacen(
            text.lines().nth(1).unwrap(),
            legacy.lines().nth(1).unwrap(),
            1,
        );
        std::fs::write(&journal, current).unwrap();
        assert!(message(inspect(&journal).unwrap_err()).contains("no checksum"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn lock_is_shared_within_a_process_and_released_on_drop() {
        let dir = scratch("lock");
        let held = lock(&dir, None).unwrap();
        // Within the process the hold is shared: a study can still run under it.
        assert_eq!(study(&dir, 4, false).unwrap().len(), 4);
        let again = lock(&dir, None).unwrap();
        drop(again);
        // A shard's journal is another lock.
        let shard = Some(Shard { index: 0, count: 2 });
        drop(lock(&dir, shard).unwrap());
        drop(held);
        // Released on drop: taking it again works.
        drop(lock(&dir, None).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
