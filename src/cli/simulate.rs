//! `rocs simulate`: the interaction at each speed → table, summary.json, CSV, plots.

use super::CaseArgs;
use anyhow::Result;
use clap::Args;
use rocs::output::simulate as files;
use rocs::simulation::{self, Summary};
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(after_help = "Outputs in --out (default out/):\n  \
summary.json                 the case echoed, rocs version, statistics per speed\n  \
contact_force_<speed>.csv    time_s, position_m, contact_force_raw_N, contact_force_filtered_N,\n                               \
rail_displacement_at_contact_m, panhead_displacement_m\n                               \
(with several pantographs also pantograph<k>_… for k = 2, 3, …)\n  \
contact_force.svg|png        filtered contact force in the evaluation window (paper Fig. 4)\n  \
statistics.svg|png           max, min and σ per speed (paper Fig. 5)\n  \
spectrum_<speed>.csv         frequency_Hz, psd_raw_N2_per_Hz, psd_filtered_N2_per_Hz: one-sided\n                               \
Welch PSD of the force in the window (Hann, segments of half the\n                               \
window, half-overlapping, mean removed per segment)\n  \
spectrum_<speed>.svg|png     both PSDs up to 2× the cut-off, v/L and harmonics marked\n  \
histogram_<speed>.csv|svg|png  filtered force in the window (Scott bins), density_per_N\n                               \
beside the normal density of the same mean and σ\n\
The contact_force_<speed>, spectrum_<speed> and histogram_<speed> files of speeds not simulated this\n\
time are removed (only names of that exact form: your own files in --out are never touched).")]
pub struct SimulateArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Speeds [km/h], comma-separated; default: simulation.speeds_kmh of the case.
    #[arg(long, value_delimiter = ',', value_name = "KMH")]
    speed: Vec<f64>,
    /// Output directory.
    #[arg(long, default_value = "out", value_name = "DIR")]
    out: PathBuf,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    /// Also run each speed with half the time step and with twice the elements per span, and
    /// print per statistic the changes and a Richardson estimate of the remaining error
    /// (recorded in summary.json as `discretisation_check`). Costs about 5 runs per speed.
    #[arg(long, alias = "check")]
    check_discretisation: bool,
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    let case = args.case.build(&args.speed)?;
    rocs::fsio::check_output_files(&args.out, &files::files(&args.out, &case, !args.no_plots))?;
    if args.check_discretisation {
        simulation::check_discretisation_input(&case)?;
    }
    let start = std::time::Instant::now();
    let runs = simulation::simulate(&case)?;
    let mut summary = Summary::new(&case, &runs);
    if args.check_discretisation {
        summary.discretisation_check = Some(simulation::check_speeds(&case)?);
    }
    let elapsed = start.elapsed();
    files::write(&args.out, &case, &summary, &runs, !args.no_plots)?;
    outln!(
        "rocs {} — case `{}`, {}, {} elements per span, Δt = {}",
        env!("CARGO_PKG_VERSION"),
        case.name,
        case.line.spans_text(),
        case.line.elements_per_span,
        files::time_step_text(&case)
    );
    let (a, b) = case.evaluation_window();
    outln!(
        "Filtered contact force ({} Hz low-pass) in the window x ∈ [{a}, {b}) m:\n",
        case.evaluation.filter_cutoff
    );
    out!("{}", files::statistics_table(&runs).render());
    if let Some(checks) = &summary.discretisation_check {
        outln!("\nDiscretisation check (Δt/2, 2× elements; error: Richardson estimate):\n");
        out!("{}", files::check_table(checks).render());
        outln!("");
        for c in checks {
            outln!("{}", c.advice());
        }
    }
    outln!(
        "\n{} in {:.2} s; outputs in {}",
        super::count(runs.len(), "run"),
        elapsed.as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
