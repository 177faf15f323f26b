//! `rocs sweep` and `rocs sensitivity`: the library's study runners, with a progress bar.

use super::console::Console;
use super::CaseArgs;
use anyhow::Result;
use clap::Args;
use rocs::output;
use rocs::study::batch::Shard;
use rocs::study::plan::{Quantity, SensitivitySpec, StudySpec, SweepSpec};
use rocs::study::{sobol_study, sweep as sweep_study, BatchStats, RunOptions};
use std::path::{Path, PathBuf};

/// Options shared by the study commands.
#[derive(Args, Debug)]
pub struct StudyArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Speeds [km/h], comma-separated; default: simulation.speeds_kmh of the case.
    #[arg(long, value_delimiter = ',', value_name = "KMH")]
    speed: Vec<f64>,
    /// Parameter space: `paper13` (the paper's 13 variables, ±20 %), `paper5` (its 5
    /// optimisation variables), or a TOML file of [[parameter]] tables with `path`, `name`,
    /// `range_pct` or `lower`/`upper`, and `distribution` (uniform, normal, log-uniform).
    #[arg(long, default_value = "paper13", value_name = "NAME|FILE")]
    space: String,
    /// Output directory (holds the journal of finished runs and the results).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Continue the study whose journal is in --out: finished runs are not recomputed.
    /// Analysis-only options (--output, --conf-level, --resamples, --seed) may change.
    #[arg(long)]
    resume: bool,
    /// Start afresh although --out holds a journal: the old journal is moved aside to
    /// journal.jsonl.old-<n>, never deleted.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Run only slice K of N (0 <= K < N) of the study; join the slices with `rocs merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Worker threads, 1 to 1024 (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    threads: Option<u16>,
}

impl StudyArgs {
    /// `--out`, if given.
    pub(super) fn out(&self) -> Option<&Path> {
        self.out.as_deref()
    }

    /// Whether any of the options that `rocs slurm` sets itself were given: the names of those.
    pub(super) fn scheduler_set(&self) -> Vec<&'static str> {
        let mut set = Vec::new();
        if self.shard.is_some() {
            set.push("--shard");
        }
        if self.resume {
            set.push("--resume");
        }
        if self.threads.is_some() {
            set.push("--threads");
        }
        set
    }

    fn options(&self, default_out: &str) -> Result<RunOptions> {
        Ok(RunOptions {
            dir: self.out.clone().unwrap_or_else(|| default_out.into()),
            resume: self.resume,
            force: self.force,
            shard: self.shard.as_deref().map(Shard::parse).transpose()?,
            threads: self.threads.map(usize::from),
        })
    }
}

#[derive(Args, Debug)]
#[command(
    after_help = "Outputs in --out (default out/sweep): sweep.csv (parameter, change_pct, \
value, speed_kmh and the statistics; change_pct is the change in % of the nominal value, or in % \
of the range upper − lower for a parameter whose nominal is 0), sweep.json (the same, typed), \
sweep.svg|png (σ against % change, a line per parameter, a panel per speed: the paper's Fig. 7) \
and journal.jsonl (the finished runs)."
)]
pub struct SweepArgs {
    #[command(flatten)]
    pub(super) study: StudyArgs,
    /// Points per parameter from its lower to its upper bound (9: −20, −15, …, +20 %).
    #[arg(long, default_value_t = 9)]
    steps: usize,
}

#[derive(Args, Debug)]
#[command(
    after_help = "Outputs in --out (default out/sensitivity): indices.csv|json (S1, ST \
and their confidence half-widths per speed, quantity and parameter; S2 in the JSON and in s2.csv \
with --second-order), convergence.csv (indices with N/16 … N base samples), sample.csv (the \
Saltelli design: unit coordinates and values, rows in SALib's order), outputs_<speed>.csv (the \
outputs in the same order, for SALib.analyze.sobol), sobol_<quantity>_<speed>.svg|png (the \
paper's Fig. 6; sobol_s2_… with --second-order), analysis.json and journal.jsonl.\n\n\
The paper's study: 13 variables, N = 1024: 1024 × 15 × 3 = 46 080 runs."
)]
pub struct SensitivityArgs {
    #[command(flatten)]
    pub(super) study: StudyArgs,
    /// Base samples N (a power of two): N (D + 2) runs per speed, N (2D + 2) with
    /// --second-order.
    #[arg(long, short = 'n', default_value_t = 1024)]
    samples: usize,
    /// Also compute second-order indices.
    #[arg(long)]
    second_order: bool,
    /// Scramble the Sobol sequence with this seed (default: unscrambled, as SALib's
    /// scramble=False).
    #[arg(long, value_name = "SEED")]
    scramble: Option<u64>,
    /// Quantities to analyse: std, mean, max, min, stat_max, stat_min, contact_loss.
    #[arg(long, value_delimiter = ',', default_value = "std")]
    output: Vec<String>,
    /// Bootstrap resamples for the confidence intervals.
    #[arg(long, default_value_t = 1000)]
    resamples: usize,
    /// Confidence level of the intervals.
    #[arg(long, default_value_t = 0.95)]
    conf_level: f64,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// The specification of the sweep the arguments describe.
pub(super) fn sweep_spec(args: &SweepArgs) -> Result<StudySpec> {
    let tree = args.study.case.tree(&args.study.speed)?;
    let case = tree.build()?;
    Ok(StudySpec::Sweep(SweepSpec {
        case_toml: tree.to_toml_string(),
        space: super::space(&args.study.space, &tree)?,
        steps: args.steps,
        speeds_kmh: case.simulation.speeds_kmh.clone(),
    }))
}

/// The specification of the Sobol study the arguments describe.
pub(super) fn sensitivity_spec(args: &SensitivityArgs) -> Result<StudySpec> {
    let tree = args.study.case.tree(&args.study.speed)?;
    let case = tree.build()?;
    let outputs = args
        .output
        .iter()
        .map(|o| Quantity::parse(o))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(w) = rocs::study::sensitivity::check_base_samples(args.samples) {
        eprintln!("warning: {w}");
    }
    Ok(StudySpec::Sensitivity(SensitivitySpec {
        case_toml: tree.to_toml_string(),
        space: super::space(&args.study.space, &tree)?,
        base_samples: args.samples,
        second_order: args.second_order,
        scramble_seed: args.scramble,
        speeds_kmh: case.simulation.speeds_kmh.clone(),
        outputs,
        resamples: args.resamples,
        conf_level: args.conf_level,
        bootstrap_seed: args.seed,
    }))
}

fn print_stats(stats: &BatchStats) {
    eprintln!(
        "{} in the journal ({} failed); this session: {} in {:.1} s on {}, \
         {:.1} ms per run, engine overhead {:.1} %",
        super::count(stats.records, "run"),
        stats.failed,
        super::count(stats.fresh, "run"),
        stats.wall_s,
        super::count(stats.threads, "thread"),
        1e3 * stats.seconds_per_run(),
        stats.overhead_pct(),
    );
}

fn shard_done(options: &RunOptions, journal: &Path) {
    if let Some(s) = options.shard {
        outln!(
            "shard {}/{} done: {}; join the shards with `rocs merge --out DIR <shard dirs>`",
            s.index,
            s.count,
            journal.display()
        );
    }
}

pub fn sweep(args: &SweepArgs) -> Result<()> {
    let StudySpec::Sweep(spec) = sweep_spec(args)? else {
        unreachable!()
    };
    let options = args.study.options("out/sweep")?;
    let console = Console::new("run");
    let outcome = sweep_study::run(spec, &options, &console);
    console.finish();
    let outcome = outcome?;
    print_stats(&outcome.stats);
    shard_done(&options, &outcome.journal);
    if let Some(result) = &outcome.result {
        output::sweep::write(&options.dir, result)?;
        out!("{}", output::sweep::table(result).render());
        outln!("results in {}", options.dir.display());
    }
    Ok(())
}

pub fn sensitivity(args: &SensitivityArgs) -> Result<()> {
    let StudySpec::Sensitivity(spec) = sensitivity_spec(args)? else {
        unreachable!()
    };
    let options = args.study.options("out/sensitivity")?;
    let console = Console::new("run");
    let outcome = sobol_study::run(spec, &options, &console);
    console.finish();
    let outcome = outcome?;
    print_stats(&outcome.stats);
    shard_done(&options, &outcome.journal);
    if let Some(result) = &outcome.result {
        output::sobol::write(&options.dir, result)?;
        out!("{}", output::sobol::report(result));
        outln!("\nresults in {}", options.dir.display());
    }
    Ok(())
}
