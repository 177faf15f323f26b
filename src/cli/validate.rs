//! `rocs validate`: a simulation beside a measured line test (EN 50318 style).

use super::CaseArgs;
use anyhow::Result;
use clap::{Args, ValueEnum};
use rocs::output::table::Table;
use rocs::output::validation::{criterion_text, verdict_sentence, verdict_text, write_validation};
use rocs::validation::{
    self, Abscissa, Criteria, ForceUnit, RecordOptions, Validation, ValidationResult,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit status when a criterion fails (input was fine, the model is not validated).
pub const EXIT_CRITERION_FAILED: u8 = 3;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum UnitArg {
    #[value(name = "N")]
    N,
    #[value(name = "kN")]
    KN,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum QuantityArg {
    Position,
    Time,
}

#[derive(Args, Debug)]
#[command(after_help = "MEASURED is either\n  \
a CSV record: a header row, then one row per sample (lines starting with # are comments);\n    \
position [m] or time [s] (found as position_m, x_m, position, time_s, t_s, time, or --x-column)\n    \
and the unfiltered contact force (contact_force_N, force_N, contact_force_kN, force_kN,\n    \
contact_force_raw_N, or --force-column; the unit from the _N/_kN suffix or --units).\n    \
Uniformly sampled, strictly increasing. A time record is placed at x = v t. Gzip files are read\n    \
as well. rocs's own contact_force_<speed>.csv is a valid record.\n  \
or a TOML table of measured statistics (file name *.toml): speed_kmh and any of mean_N, std_N,\n    \
max_N, min_N, stat_max_N, stat_min_N, contact_loss_pct, max_support_uplift_m.\n\n\
The record is filtered with the case's low-pass filter (--filter, --filter-order change it for\n\
both sides), aligned with the simulation by cross-correlation within ± one span, cut to the\n\
evaluation window, and its statistics taken by the same code as rocs's own.\n\n\
Default criteria (docs/validation.md): mean ±10 %, σ ±20 %, Fm+3σ and Fm−3σ ±20 %, support\n\
uplift ±20 %; max, min and contact loss reported without a verdict. --criteria FILE changes\n\
them, e.g.\n  std_N = { relative = 0.15 }\n  contact_loss_pct = { absolute = 0.5 }\n  max_N = \"none\"\n\
A relative tolerance is in [0, 10] (up to 1000 %); an absolute one in [0, 1e6] N for a force,\n\
[0, 100] % for the contact loss, [0, 1] m for the support uplift.\n\n\
Outputs in --out: validation.json, validation.csv; for a record also validation_force.csv and\n\
validation_force, validation_spectrum, validation_histogram (.svg, .png).\n\n\
Exit status: 0 every criterion passes, 3 one fails, 2 bad input (nothing written), 1 failure.")]
pub struct ValidateArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// The measurement: a CSV contact-force record or a TOML table of statistics.
    #[arg(long, value_name = "FILE")]
    measured: PathBuf,
    /// Speed of the measurement [km/h]; one of the case's speeds. Default: the table's
    /// speed_kmh, or the case's only speed.
    #[arg(long, value_name = "KMH")]
    speed: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "out", value_name = "DIR")]
    out: PathBuf,
    /// Column of position [m] or time [s] in the record.
    #[arg(long, value_name = "NAME")]
    x_column: Option<String>,
    /// Whether the x column is a position or a time (default: from its name; time_s, t_s,
    /// time, t are times).
    #[arg(long, value_enum, value_name = "QUANTITY")]
    x_quantity: Option<QuantityArg>,
    /// Column of the unfiltered contact force in the record.
    #[arg(long, value_name = "NAME")]
    force_column: Option<String>,
    /// Unit of the force column (default: from its _N/_kN suffix).
    #[arg(long, value_enum, value_name = "UNIT")]
    units: Option<UnitArg>,
    /// Low-pass cut-off for both forces [Hz] (default: evaluation.filter_cutoff of the case).
    #[arg(long, value_name = "HZ")]
    filter: Option<f64>,
    /// Butterworth order for both forces (default: evaluation.filter_order of the case).
    #[arg(long, value_name = "N")]
    filter_order: Option<i64>,
    /// Acceptance criteria (TOML) changing the defaults.
    #[arg(long, value_name = "FILE")]
    criteria: Option<PathBuf>,
    /// Use the record's positions as given (offset 0) instead of aligning by cross-correlation.
    #[arg(long)]
    no_align: bool,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
}

/// The side-by-side table printed on the terminal.
pub fn comparison_table(r: &ValidationResult) -> Table {
    let mut t = Table::new(&[
        "statistic",
        "measured",
        "simulated",
        "difference",
        "relative",
        "criterion",
        "verdict",
    ]);
    for c in &r.comparisons {
        t.push(vec![
            c.statistic.key().to_string(),
            format!("{:.4}", c.measured),
            format!("{:.4}", c.simulated),
            format!("{:+.4}", c.difference),
            c.relative_difference
                .map_or("-".into(), |d| format!("{:+.2} %", 100.0 * d)),
            criterion_text(c.tolerance, &c.unit),
            verdict_text(c.pass).to_string(),
        ]);
    }
    t
}

pub fn run(args: &ValidateArgs) -> Result<ExitCode> {
    // Everything that can be rejected is checked before the simulation and before any write.
    let mut tree = args.case.tree(&[])?;
    if let Some(f) = args.filter {
        tree.set("evaluation.filter_cutoff", toml::Value::Float(f))?;
    }
    if let Some(n) = args.filter_order {
        tree.set("evaluation.filter_order", toml::Value::Integer(n))?;
    }
    let case = tree.build()?;
    let criteria = match &args.criteria {
        Some(path) => Criteria::from_file(path)?,
        None => Criteria::defaults(),
    };
    let options = RecordOptions {
        x_column: args.x_column.clone(),
        force_column: args.force_column.clone(),
        force_unit: args.units.map(|u| match u {
            UnitArg::N => ForceUnit::Newton,
            UnitArg::KN => ForceUnit::Kilonewton,
        }),
        abscissa: args.x_quantity.map(|q| match q {
            QuantityArg::Position => Abscissa::Position,
            QuantityArg::Time => Abscissa::Time,
        }),
    };
    let measured = validation::read_measured(&args.measured, &options)?;
    let record = matches!(measured, validation::Measured::Record(_));
    rocs::fsio::check_output_files(
        &args.out,
        &rocs::output::validation::files(&args.out, record, !args.no_plots),
    )?;
    let source = args.measured.display().to_string();
    let v: Validation = validation::validate(
        &case,
        &measured,
        &source,
        args.speed,
        &criteria,
        !args.no_align,
    )?;
    write_validation(&args.out, &case, &v, !args.no_plots)?;

    let r = &v.result;
    outln!(
        "rocs {} — validation of case `{}` at {} km/h against {}",
        env!("CARGO_PKG_VERSION"),
        r.case_name,
        r.speed_kmh,
        r.measured_source
    );
    let (a, b) = r.evaluation_window_m;
    outln!(
        "Filtered contact force ({} Hz low-pass, order {}) in the window x ∈ [{a}, {b}) m",
        r.filter_cutoff_hz,
        r.filter_order
    );
    if let (Some(rec), Some(al)) = (&r.record, &r.alignment) {
        outln!(
            "Record: {} samples ({} vs {} [{}]), {:.1} Hz at this speed, {} in the window",
            rec.samples,
            rec.x_column,
            rec.force_column,
            rec.force_unit,
            rec.sample_rate_hz,
            rec.window_samples
        );
        if al.searched > 0.0 {
            outln!(
                "Aligned by cross-correlation within ±{} m: measured position = model position {:+.3} m (correlation {:.3})",
                al.searched, al.offset, al.correlation
            );
        } else {
            outln!(
                "Positions used as given (correlation {:.3})",
                al.correlation
            );
        }
    }
    outln!("");
    out!("{}", comparison_table(r).render());
    outln!("\n{}", verdict_sentence(r));
    outln!("Outputs in {}", args.out.display());
    Ok(if r.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_CRITERION_FAILED)
    })
}
