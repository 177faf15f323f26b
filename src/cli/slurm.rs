//! `rocs slurm`: a Slurm job array for a sharded study, and the merge job that waits for it.
//!
//! Each array task runs one shard with `--resume`, so a pre-empted or requeued task finishes its
//! journal without recomputing; the merge job (`--dependency=afterok:<array>`) joins the shards.
//! `--resubmit-failed` reads the shard journals, finds the missing and incomplete ones and
//! submits an array of only those.

use super::{Cli, Command};
use anyhow::{Context, Result};
use clap::{Args, Parser};
use rocs::study::batch;
use rocs::study::plan::{Study, StudySpec};
use rocs::study::slurm::{self as jobs, array_spec, ScriptSpec};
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
    #[arg(long, value_name = "N", value_parser = at_least_one())]
    shards: usize,
    /// Submit the array with `sbatch --parsable`, then the merge job depending on it.
    /// Without it, write the scripts and print the sbatch commands.
    #[arg(long)]
    submit: bool,
    /// Time limit of each task and of the merge job (sbatch --time).
    #[arg(long, default_value = "02:00:00", value_name = "TIME")]
    time: String,
    /// CPUs per task; rocs runs that many threads (--threads $SLURM_CPUS_PER_TASK).
    #[arg(long, default_value_t = 2, value_name = "C", value_parser = at_least_one())]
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
    #[arg(long, value_name = "M", value_parser = at_least_one())]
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

fn at_least_one() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::new().range(1..)
}

/// Failures of `rocs slurm` itself.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// The study after `--` or an option is not usable.
    #[error("{0}")]
    BadInput(String),
    /// Submitting failed.
    #[error(transparent)]
    Submit(#[from] jobs::SubmitError),
}

impl SlurmError {
    /// Whether the error is the user's input (exit status 2) rather than a failure (1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            SlurmError::BadInput(_) => true,
            SlurmError::Submit(e) => e.is_input_error(),
        }
    }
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

fn submit(extra: &[String], script: &Path, commands: &str) -> Result<String> {
    Ok(jobs::submit(extra, script, commands).map_err(SlurmError::from)?)
}

pub fn run(args: &SlurmArgs) -> Result<()> {
    let bad = |m: String| anyhow::Error::from(SlurmError::BadInput(m));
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
        let failed = jobs::failed_shards(&out, args.shards, &fingerprint)?;
        for f in &failed {
            outln!("shard {}: {}", f.index, f.reason);
        }
        let indices: Vec<usize> = failed.iter().map(|f| f.index).collect();
        if failed.is_empty() {
            outln!(
                "all {} shards of {} are complete ({n_jobs} runs): nothing to resubmit",
                args.shards,
                out.display()
            );
        } else {
            outln!(
                "resubmitting {} of {} shards: {}",
                failed.len(),
                args.shards,
                array_spec(&indices, usize::MAX)
            );
        }
        indices
    } else {
        (0..args.shards).collect()
    };

    let array_path = match &args.script {
        Some(p) => cwd.join(p),
        None => out.join("rocs-slurm.sh"),
    };
    let written = ScriptSpec {
        kind: kind.into(),
        study_words: without_out(&args.study),
        n_jobs,
        rocs_exe,
        workdir: cwd,
        out: out.clone(),
        shards: args.shards,
        indices: indices.clone(),
        job_name: args.job_name.clone().unwrap_or(format!("rocs-{kind}")),
        cpus_per_task: args.cpus_per_task,
        mem: args.mem.clone(),
        time: args.time.clone(),
        partition: args.partition.clone(),
        account: args.account.clone(),
        max_running: args.max_running,
        sbatch_options: args.sbatch_options.clone(),
    }
    .write(&array_path)?;
    let (merge_path, commands) = (&written.merge, &written.submit_commands);
    match &written.array {
        None => outln!("wrote {} (the merge job)", merge_path.display()),
        Some(array_path) => outln!(
            "wrote {} (array {} of {} shards, {n_jobs} runs in all) and {} (the merge job)",
            array_path.display(),
            array_spec(&indices, args.shards),
            args.shards,
            merge_path.display()
        ),
    }
    if !args.submit {
        outln!("submit with:\n{commands}");
        return Ok(());
    }
    let Some(array_path) = &written.array else {
        let merge = submit(&[], merge_path, commands)?;
        outln!("submitted merge job {merge}");
        return Ok(());
    };
    let array = submit(&[], array_path, commands)?;
    outln!(
        "submitted array job {array} (tasks {})",
        array_spec(&indices, args.shards)
    );
    let merge = submit(
        &[format!("--dependency=afterok:{array}")],
        merge_path,
        commands,
    )?;
    outln!("submitted merge job {merge} (after array job {array} succeeds)");
    outln!("results in {} once job {merge} has finished", out.display());
    Ok(())
}
