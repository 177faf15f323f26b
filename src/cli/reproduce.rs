//! `rocs reproduce`: the library's pipeline of the paper's whole study, then its report.

use super::console::Console;
use super::CaseArgs;
use anyhow::Result;
use clap::Args;
use rocs::pipeline::{self, Reproduction};
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "Stages, each in its own folder of --out: simulate/, modes/, sweep/, \
sensitivity/, optimize/; then report/index.html (self-contained: figures inline) and \
report/index.md. A finished stage is skipped when run again with the same case; the sweep and \
Sobol stages resume from their journals. A folder holding another case's reproduction, or a \
folder where one of the stages' result files or the report goes, is refused before any stage \
runs. --quick uses small samples (Sobol N = 32, 5 sweep steps, \
optimisation budget 72): 1–2 minutes on 2 cores. The default (N = 1024, 9 steps, budget 160) \
takes about 15 minutes on 2 cores (estimated from the study throughput: the Sobol stage's 46 080 \
runs at about 26–31 runs/s per core)."
)]
pub struct ReproduceArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Output directory.
    #[arg(long, default_value = "out/reproduce", value_name = "DIR")]
    out: PathBuf,
    /// Small sample sizes, for a first look or a smoke test.
    #[arg(long)]
    quick: bool,
    /// A measured line test (CSV force record or TOML statistics, as for `rocs validate`, with
    /// its default columns and criteria): validated into validate/ and shown in the report.
    #[arg(long, value_name = "FILE")]
    measured: Option<PathBuf>,
    /// Speed of the measurement [km/h] (as `rocs validate --speed`).
    #[arg(long, value_name = "KMH", requires = "measured")]
    measured_speed: Option<f64>,
}

pub fn run(args: &ReproduceArgs) -> Result<()> {
    rocs::fsio::check_output_folder(&args.out)?;
    let start = std::time::Instant::now();
    let reproduction = Reproduction {
        tree: args.case.tree(&[])?,
        case_source: args.case.source(),
        quick: args.quick,
        dir: args.out.clone(),
        measured: match &args.measured {
            Some(path) => Some(pipeline::MeasuredInput {
                measured: rocs::validation::read_measured(path, &Default::default())?,
                source: path.display().to_string(),
                speed_kmh: args.measured_speed,
            }),
            None => None,
        },
    };
    let console = Console::new("run");
    let report = pipeline::run(&reproduction, &console);
    console.finish();
    outln!(
        "report: {} (and index.md); {:.1} s this session",
        report?.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
