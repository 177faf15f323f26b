//! `rocs slurm`: a Slurm job array for a sharded study, and the merge job that waits for it.
//!
//! Each array task runs one shard with `--resume`, so a pre-empted or requeued task finishes its
//! journal without recomputing; the merge job (`--dependency=afterok:<array>`) joins the shards.
//! `--resubmit-failed` reads the shard journals, finds the missing and incomplete ones and
//! submits an array of only those.

use super::{Cli, Command};
use anyhow::{Context, Result};
use clap::{Args, Parser};
use rocs::study::batch::{self, Shard};
use rocs::study::plan::{Study, StudySpec};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(
    after_help = "The study goes after `--`, exactly as you would run it on one machine, with \
its --out DIR (and without --shard, --resume, --threads: rocs slurm sets those per task).\n\n\
Writes DIR/rocs-slurm.sh (the array: task K runs `rocs <study> --shard K/N --resume --threads \
$SLURM_CPUS_PER_TASK --out DIR/shard-K`) and DIR/rocs-slurm-merge.sh (`rocs merge --out DIR \
DIR/shard-*`, submitted with --dependency=afterok on the array). Logs go to DIR/slurm-logs/. \
The scripts call this rocs binary by its absolute path, so it and DIR must be on a file system \
the compute nodes share.\n\n\
Examples:\n  \
rocs slurm --shards 64 -- sensitivity --out /scratch/sobol\n      \
write the scripts, print the sbatch commands\n  \
rocs slurm --shards 64 --submit --partition short --time 00:30:00 -- sensitivity --out /scratch/sobol\n  \
rocs slurm --shards 64 --resubmit-failed --submit -- sensitivity --out /scratch/sobol\n      \
after the array finished: rerun only the shards whose journal is missing or incomplete\n\n\
Exit status 2 for a bad study or option, or when --submit finds no sbatch (the script is \
written; its path is in the message); 1 when sbatch refuses a job."
)]
pub struct SlurmArgs {
    /// Number of shards, i.e. array tasks (indices 0..N-1).
    #[arg(long, value_name = "N")]
    shards: usize,
    /// Submit the array with `sbatch --parsable`, then the merge job depending on it.
    /// Without it, write the scripts and print the sbatch commands.
    #[arg(long)]
    submit: bool,
    /// Time limit of each task and of the merge job (sbatch --time).
    #[arg(long, default_value = "02:00:00", value_name = "TIME")]
    time: String,
    /// CPUs per task; rocs runs that many threads (--threads $SLURM_CPUS_PER_TASK).
    #[arg(long, default_value_t = 2, value_name = "C")]
    cpus_per_task: usize,
    /// Memory per task (sbatch --mem). A run needs a few MB; 2G is ample.
    #[arg(long, default_value = "2G", value_name = "SIZE")]
    mem: String,
    /// Partition (sbatch --partition); default: the cluster's default partition.
    #[arg(long, value_name = "P")]
    partition: Option<String>,
    /// Account to charge (sbatch --account).
    #[arg(long, value_name = "A")]
    account: Option<String>,
    /// Job name (default: rocs-<study>); the merge job is <name>-merge.
    #[arg(long, value_name = "NAME")]
    job_name: Option<String>,
    /// At most this many tasks running at once (the array's %M limit).
    #[arg(long, value_name = "M")]
    max_running: Option<usize>,
    /// Another sbatch option for both jobs, written as an #SBATCH line (repeatable), e.g.
    /// --sbatch-option=--qos=long.
    #[arg(long = "sbatch-option", value_name = "OPT", allow_hyphen_values = true)]
    sbatch_options: Vec<String>,
    /// Where to write the array script (default DIR/rocs-slurm.sh); the merge script goes next
    /// to it as <stem>-merge.sh.
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// Read the shard journals in DIR/shard-K, name the shards whose journal is missing or
    /// incomplete, and (re)submit an array of only those, plus the merge job. Use it once the
    /// array has left the queue: a shard still running would be counted as incomplete.
    #[arg(long)]
    resubmit_failed: bool,
    /// The study: `sweep …` or `sensitivity …` with its options, after `--`.
    #[arg(last = true, required = true, value_name = "STUDY")]
    study: Vec<String>,
}

/// Failures of `rocs slurm` itself.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// The study after `--` or an option is not usable.
    #[error("{0}")]
    BadInput(String),
    /// `--submit` without `sbatch` on the PATH.
    #[error(
        "sbatch not found on the PATH (is this a Slurm login node?); the job script is written: \
{script}\nsubmit it where Slurm is installed with:\n{commands}"
    )]
    NoSbatch {
        /// The array script.
        script: String,
        /// The commands to submit by hand.
        commands: String,
    },
    /// sbatch refused a job or printed no job id.
    #[error("`{command}` failed ({status}): {message}")]
    Sbatch {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// What it printed.
        message: String,
    },
}

impl SlurmError {
    /// Whether the error is the user's input (exit status 2) rather than a failure (1).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, SlurmError::BadInput(_) | SlurmError::NoSbatch { .. })
    }
}

/// Quotes a word for the shell when it needs it.
fn quote(word: &str) -> String {
    let safe = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c));
    if safe {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

fn quote_path(path: &Path) -> String {
    quote(&path.display().to_string())
}

/// The study's arguments without its `--out`.
fn without_out(study: &[String]) -> Vec<String> {
    let mut kept = Vec::new();
    let mut words = study.iter();
    while let Some(w) = words.next() {
        if w == "--out" {
            words.next();
        } else if !w.starts_with("--out=") {
            kept.push(w.clone());
        }
    }
    kept
}

/// Shard indices as an array specification: `0-7`, or `1,3,5` for a subset.
fn array_spec(indices: &[usize], count: usize) -> String {
    if indices.len() == count {
        format!("0-{}", count - 1)
    } else {
        indices
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// A shard that needs (re)running, and why.
struct Failed {
    index: usize,
    reason: String,
}

/// The shards of `out` whose journal is missing or incomplete.
fn failed_shards(out: &Path, count: usize, fingerprint: &str) -> Result<Vec<Failed>> {
    let mut failed = Vec::new();
    for index in 0..count {
        let shard = Shard { index, count };
        let path = batch::journal_path(&out.join(format!("shard-{index}")), Some(shard));
        if !path.exists() {
            failed.push(Failed {
                index,
                reason: format!("no journal ({})", path.display()),
            });
            continue;
        }
        let journal = batch::inspect(&path).map_err(|e| {
            SlurmError::BadInput(format!(
                "{e}\nmove the damaged journal away to recompute shard {index} from scratch"
            ))
        })?;
        let h = &journal.header;
        if h.fingerprint != fingerprint || h.shard != Some(shard) {
            return Err(SlurmError::BadInput(format!(
                "{} belongs to another study (fingerprint {}, shard {:?}) than the one given \
(fingerprint {fingerprint}, shard {index}/{count}): give the same study arguments as when it \
was submitted, or another --out",
                path.display(),
                h.fingerprint,
                h.shard.map(|s| format!("{}/{}", s.index, s.count)),
            ))
            .into());
        }
        let expected = batch::shard_jobs(h.jobs, shard);
        let done = journal.jobs.iter().filter(|&&j| shard.contains(j)).count();
        if done < expected {
            failed.push(Failed {
                index,
                reason: format!("{done} of {expected} runs in {}", path.display()),
            });
        }
    }
    Ok(failed)
}

struct Scripts {
    array: String,
    merge: String,
}

fn sbatch_header(args: &SlurmArgs, name: &str, cwd: &Path, log: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "#SBATCH --job-name={}", quote(name));
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", args.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --mem={}", quote(&args.mem));
    let _ = writeln!(s, "#SBATCH --time={}", quote(&args.time));
    if let Some(p) = &args.partition {
        let _ = writeln!(s, "#SBATCH --partition={}", quote(p));
    }
    if let Some(a) = &args.account {
        let _ = writeln!(s, "#SBATCH --account={}", quote(a));
    }
    let _ = writeln!(s, "#SBATCH --chdir={}", quote_path(cwd));
    let _ = writeln!(s, "#SBATCH --output={}", quote_path(log));
    let _ = writeln!(s, "#SBATCH --open-mode=append");
    for o in &args.sbatch_options {
        let _ = writeln!(s, "#SBATCH {o}");
    }
    s
}

#[allow(clippy::too_many_arguments)]
fn scripts(
    args: &SlurmArgs,
    kind: &str,
    rocs_exe: &Path,
    cwd: &Path,
    out: &Path,
    indices: &[usize],
    n_jobs: usize,
) -> Scripts {
    let n = args.shards;
    let name = args.job_name.clone().unwrap_or(format!("rocs-{kind}"));
    let logs = out.join("slurm-logs");
    let study = without_out(&args.study)
        .iter()
        .map(|w| quote(w))
        .collect::<Vec<_>>()
        .join(" ");
    let mut array_line = array_spec(indices, n);
    if let Some(m) = args.max_running {
        let _ = write!(array_line, "%{m}");
    }
    let mut a = String::from("#!/bin/bash\n");
    let _ = writeln!(
        a,
        "# Written by rocs {} (`rocs slurm`): {kind} study of {n_jobs} runs in {n} shards.\n\
# Task K runs shard K/{n} into {out}/shard-K with --resume: a requeued or resubmitted task\n\
# continues its journal without recomputing. The -merge.sh script next to this one joins them.",
        env!("CARGO_PKG_VERSION"),
        out = out.display(),
    );
    let _ = writeln!(a, "#SBATCH --array={array_line}");
    a.push_str(&sbatch_header(args, &name, cwd, &logs.join("%x-%A_%a.out")));
    let _ = writeln!(a, "#SBATCH --requeue");
    let _ = write!(
        a,
        "set -euo pipefail\n\
ROCS={rocs}\n\
OUT={out}\n\
K=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch: it is a job array}}\n\
echo \"rocs shard $K/{n} on ${{SLURMD_NODENAME:-$(hostname)}}, ${{SLURM_CPUS_PER_TASK:-{c}}} threads, job ${{SLURM_ARRAY_JOB_ID:-?}}_$K\"\n\
exec \"$ROCS\" {study} --shard \"$K/{n}\" --resume --threads \"${{SLURM_CPUS_PER_TASK:-{c}}}\" --out \"$OUT/shard-$K\"\n",
        rocs = quote_path(rocs_exe),
        out = quote_path(out),
        c = args.cpus_per_task,
    );
    let mut m = String::from("#!/bin/bash\n");
    let _ = writeln!(
        m,
        "# Written by rocs {} (`rocs slurm`): joins the {n} shards of {out} once the array\n\
# succeeded (submit with --dependency=afterok:<array job id>).",
        env!("CARGO_PKG_VERSION"),
        out = out.display()
    );
    m.push_str(&sbatch_header(
        args,
        &format!("{name}-merge"),
        cwd,
        &logs.join("%x-%j.out"),
    ));
    let _ = write!(
        m,
        "set -euo pipefail\n\
ROCS={rocs}\n\
OUT={out}\n\
exec \"$ROCS\" merge --out \"$OUT\" \"$OUT\"/shard-*\n",
        rocs = quote_path(rocs_exe),
        out = quote_path(out),
    );
    Scripts { array: a, merge: m }
}

fn write_script(path: &Path, text: &str) -> Result<()> {
    rocs::output::write_atomic(path, text.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("cannot make {} executable", path.display()))?;
    }
    Ok(())
}

/// Runs `sbatch --parsable ARGS` and returns the job id.
fn sbatch(extra: &[String], script: &Path, commands: &str) -> Result<String> {
    let mut cmd = std::process::Command::new("sbatch");
    cmd.arg("--parsable").args(extra).arg(script);
    let line = format!(
        "sbatch --parsable {}{}",
        extra
            .iter()
            .map(|e| format!("{} ", quote(e)))
            .collect::<String>(),
        quote_path(script)
    );
    let output = match cmd.output() {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(SlurmError::NoSbatch {
                script: script.display().to_string(),
                commands: commands.to_string(),
            }
            .into())
        }
        Err(e) => return Err(e).with_context(|| format!("cannot run `{line}`")),
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    let id = stdout.trim().split(';').next().unwrap_or("").trim();
    if !output.status.success() || id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::Sbatch {
            command: line,
            status: output.status.to_string(),
            message: format!(
                "{}{}",
                String::from_utf8_lossy(&output.stderr).trim(),
                stdout
            ),
        }
        .into());
    }
    Ok(id.to_string())
}

pub fn run(args: &SlurmArgs) -> Result<()> {
    let bad = |m: String| anyhow::Error::from(SlurmError::BadInput(m));
    if args.shards == 0 {
        return Err(bad("--shards must be at least 1".into()));
    }
    if args.cpus_per_task == 0 {
        return Err(bad("--cpus-per-task must be at least 1".into()));
    }
    if args.max_running == Some(0) {
        return Err(bad("--max-running must be at least 1".into()));
    }
    // The study is parsed as `rocs` itself would, so that a typo fails here, not on the cluster.
    let cli = Cli::try_parse_from(std::iter::once("rocs".to_string()).chain(args.study.clone()))
        .map_err(|e| {
            bad(format!(
                "the study after `--` is not a valid rocs command:\n{}",
                e.render()
            ))
        })?;
    let (kind, study_args, spec): (&str, _, StudySpec) = match &cli.command {
        Command::Sweep(a) => ("sweep", &a.study, super::study_cmd::sweep_spec(a)?),
        Command::Sensitivity(a) => (
            "sensitivity",
            &a.study,
            super::study_cmd::sensitivity_spec(a)?,
        ),
        _ => {
            return Err(bad(format!(
                "the study after `--` must be `sweep …` or `sensitivity …`, not `{}`",
                args.study[0]
            )))
        }
    };
    let set = study_args.scheduler_set();
    if !set.is_empty() {
        return Err(bad(format!(
            "remove {} from the study: rocs slurm sets --shard, --resume and --threads for each task",
            set.join(", ")
        )));
    }
    let out = study_args.out().ok_or_else(|| {
        bad("give the study its output directory: `rocs slurm … -- sensitivity --out DIR …`".into())
    })?;
    let study = Study::new(spec)?;
    let n_jobs = study.n_jobs();
    let fingerprint = batch::fingerprint(&study.spec_json());
    if args.shards > n_jobs {
        eprintln!(
            "warning: {} shards for {n_jobs} runs: {} shards will have nothing to do",
            args.shards,
            args.shards - n_jobs
        );
    }
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let out = cwd.join(out);
    let rocs_exe = std::env::current_exe()
        .and_then(|p| p.canonicalize())
        .context("cannot find the path of the rocs binary")?;

    let indices: Vec<usize> = if args.resubmit_failed {
        let failed = failed_shards(&out, args.shards, &fingerprint)?;
        for f in &failed {
            println!("shard {}: {}", f.index, f.reason);
        }
        if failed.is_empty() {
            println!(
                "all {} shards of {} are complete ({n_jobs} runs): nothing to resubmit",
                args.shards,
                out.display()
            );
        } else {
            println!(
                "resubmitting {} of {} shards: {}",
                failed.len(),
                args.shards,
                array_spec(
                    &failed.iter().map(|f| f.index).collect::<Vec<_>>(),
                    usize::MAX
                )
            );
        }
        failed.iter().map(|f| f.index).collect()
    } else {
        (0..args.shards).collect()
    };

    let array_path = match &args.script {
        Some(p) => cwd.join(p),
        None => out.join("rocs-slurm.sh"),
    };
    let stem = array_path
        .file_stem()
        .map_or("rocs-slurm".into(), |s| s.to_string_lossy().into_owned());
    let merge_path = array_path.with_file_name(format!("{stem}-merge.sh"));
    let s = scripts(args, kind, &rocs_exe, &cwd, &out, &indices, n_jobs);
    std::fs::create_dir_all(out.join("slurm-logs"))
        .with_context(|| format!("cannot create {}", out.join("slurm-logs").display()))?;
    if !indices.is_empty() {
        write_script(&array_path, &s.array)?;
    }
    write_script(&merge_path, &s.merge)?;

    let commands = if indices.is_empty() {
        format!("  sbatch {}", quote_path(&merge_path))
    } else {
        format!(
            "  jobid=$(sbatch --parsable {} | cut -d';' -f1)\n  sbatch --dependency=afterok:$jobid {}",
            quote_path(&array_path),
            quote_path(&merge_path)
        )
    };
    if indices.is_empty() {
        println!("wrote {} (the merge job)", merge_path.display());
    } else {
        println!(
            "wrote {} (array {} of {} shards, {n_jobs} runs in all) and {} (the merge job)",
            array_path.display(),
            array_spec(&indices, args.shards),
            args.shards,
            merge_path.display()
        );
    }
    if !args.submit {
        println!("submit with:\n{commands}");
        return Ok(());
    }
    if indices.is_empty() {
        let merge = sbatch(&[], &merge_path, &commands)?;
        println!("submitted merge job {merge}");
        return Ok(());
    }
    let array = sbatch(&[], &array_path, &commands)?;
    println!(
        "submitted array job {array} (tasks {})",
        array_spec(&indices, args.shards)
    );
    let merge = sbatch(
        &[format!("--dependency=afterok:{array}")],
        &merge_path,
        &commands,
    )?;
    println!("submitted merge job {merge} (after array job {array} succeeds)");
    println!("results in {} once job {merge} has finished", out.display());
    Ok(())
}
