//! Command-line interface: argument definitions and one module per command. Each command
//! parses its arguments, calls the library, and prints; the work and its results live in the
//! library. To add a command: a module here with its `Args` and `run`, a variant of
//! [`Command`], and a line in `dispatch`.

/// Prints a line on standard output; a closed pipe (`rocs … | head -1`) ends the program
/// quietly with status 0, as standard tools do.
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::write_stdout(&format!("{}\n", format_args!($($t)*))) };
}

/// Prints on standard output without a newline (see [`outln`]).
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::write_stdout(&format!($($t)*)) };
}

mod case_cmd;
mod console;
mod merge;
mod modes;
mod optimize;
mod reproduce;
mod simulate;
mod slurm;
mod study_cmd;
mod validate;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use rocs::case::{Case, CaseError, CaseTree};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit status for invalid input (bad case, bad option): 2, like a usage error.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for a failed run (numerical blow-up, I/O): 1.
pub const EXIT_FAILURE: u8 = 1;

/// Writes `text` to standard output (see [`outln`]).
pub fn write_stdout(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout
        .write_all(text.as_bytes())
        .and_then(|_| stdout.flush())
    {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(EXIT_FAILURE as i32);
    }
}

/// Maps an error to the process exit status: the first error of the chain that knows whether
/// it is an input error decides (each library error type says so itself).
pub fn exit_code(err: &anyhow::Error) -> u8 {
    for cause in err.chain() {
        let input = if cause.downcast_ref::<CaseError>().is_some() {
            Some(true)
        } else if let Some(e) = cause.downcast_ref::<rocs::study::StudyError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::study::optimise::OptimiseError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::pipeline::PipelineError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::simulation::SpeedError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::simulation::UnknownQuantity>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::validation::ValidationError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<UsageError>() {
            Some(e.is_input_error())
        } else if let Some(e) = cause.downcast_ref::<rocs::solver::SolveError>() {
            Some(e.is_input_error())
        } else if cause
            .downcast_ref::<rocs::fsio::OutputFolderError>()
            .is_some()
        {
            Some(true)
        } else {
            cause
                .downcast_ref::<slurm::SlurmError>()
                .map(slurm::SlurmError::is_bad_input)
        };
        if let Some(input) = input {
            return if input { EXIT_BAD_INPUT } else { EXIT_FAILURE };
        }
    }
    EXIT_FAILURE
}

/// A bad combination of command-line options (exit status 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

impl UsageError {
    /// Always an input error.
    pub fn is_input_error(&self) -> bool {
        true
    }
}

/// A built-in space by name, or a space file (`*.toml`).
pub fn space(name_or_file: &str, tree: &CaseTree) -> Result<rocs::study::space::Space> {
    let path = std::path::Path::new(name_or_file);
    Ok(if path.extension().is_some_and(|e| e == "toml") {
        let text =
            rocs::fsio::read_text_capped(path, rocs::fsio::MAX_CASE_FILE_BYTES).map_err(|e| {
                UsageError(format!(
                    "--space {}: cannot read the file: {e}",
                    path.display()
                ))
            })?;
        rocs::study::space::Space::from_toml(&text, name_or_file, tree)?
    } else {
        rocs::study::space::Space::builtin(name_or_file, tree)?
    })
}

/// "1 run", "2 runs".
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[derive(Parser)]
#[command(
    name = "rocs",
    version,
    about = "Pantograph – rigid overhead conductor rail interaction: simulation and studies",
    long_about = "rocs simulates a pantograph running under a rigid overhead conductor rail \
(rigid catenary): a Timoshenko beam on spring-mass supports, a lumped-mass pantograph and a \
penalty contact, integrated with implicit Newmark steps. It reports the contact force \
statistics of EN 50317 / EN 50367 on a 20 Hz low-pass filtered force.\n\n\
Every command works on the embedded reference case (Chen et al., Sustainability 2023, 15, \
6803) unless you give --case FILE; `rocs case > my.toml` writes it out, commented, to edit.",
    after_help = "Examples:\n  rocs simulate                          reference case at 90, 120, 150 km/h\n  \
rocs simulate --speed 100 --set rail.bending_stiffness=1.89e5\n  \
rocs case > my.toml && rocs simulate --case my.toml --out results\n  \
rocs modes --speed 90,120,150          natural frequencies next to v/L"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the interaction at one or more speeds; write statistics, time histories and plots.
    Simulate(simulate::SimulateArgs),
    /// Print the case as TOML: the commented reference case, or the effective case after
    /// --case and --set.
    Case(CaseArgs),
    /// Natural frequencies of the rail and the pantograph next to the span-passing frequency
    /// v/L and its harmonics.
    Modes(modes::ModesArgs),
    /// One-at-a-time sweeps: each parameter alone across its range, at each speed.
    Sweep(study_cmd::SweepArgs),
    /// Sobol global sensitivity (Saltelli design; S1, ST, optionally S2, with bootstrap
    /// intervals) of the contact-force statistics.
    Sensitivity(study_cmd::SensitivityArgs),
    /// Join the journals of a sharded study and write its results.
    Merge(merge::MergeArgs),
    /// Minimise σ (or another statistic) over design variables: the paper's NN + GA loop and
    /// CMA-ES on the simulator, every optimum verified by simulation.
    Optimize(optimize::OptimizeArgs),
    /// The paper's whole study in one command: nominal runs, modes, sweeps, Sobol indices and
    /// optimisation, then a report (report/index.html and index.md) beside the paper's figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Write (and with --submit, submit) a Slurm job array running a sweep or sensitivity
    /// study in shards, and the merge job that joins them; --resubmit-failed reruns the
    /// shards whose journal is missing or incomplete.
    Slurm(slurm::SlurmArgs),
    /// Compare a simulation with a measured line test (contact-force record or table of
    /// statistics), EN 50318 style: side-by-side statistics with acceptance criteria, aligned
    /// force, spectra and histograms. Exit status 3 when a criterion fails.
    Validate(validate::ValidateArgs),
}

/// How a command gets its case.
#[derive(Args, Debug, Clone)]
pub struct CaseArgs {
    /// Case file (TOML). Only the keys that differ from the reference case are needed.
    #[arg(long, value_name = "FILE")]
    case: Option<PathBuf>,
    /// Override one value, e.g. --set rail.bending_stiffness=1.89e5 or
    /// --set pantograph.masses[0]=9.5 (repeatable; applied after --case).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

impl CaseArgs {
    /// The merged case tree.
    pub fn tree(&self, speeds_kmh: &[f64]) -> Result<CaseTree, CaseError> {
        let mut tree = match &self.case {
            Some(path) => CaseTree::from_file(path)?,
            None => CaseTree::reference(),
        };
        for s in &self.set {
            tree.set_assignment(s)?;
        }
        if !speeds_kmh.is_empty() {
            let speeds = speeds_kmh.iter().map(|&v| toml::Value::Float(v)).collect();
            tree.set("simulation.speeds_kmh", toml::Value::Array(speeds))?;
        }
        Ok(tree)
    }

    /// The validated case.
    pub fn build(&self, speeds_kmh: &[f64]) -> Result<Case, CaseError> {
        self.tree(speeds_kmh)?.build()
    }

    /// Where the case comes from, for reports.
    pub fn source(&self) -> String {
        self.case
            .as_ref()
            .map_or("the embedded reference case".into(), |p| {
                p.display().to_string()
            })
    }
}

/// Parses the command line and runs the command.
pub fn run() -> Result<ExitCode> {
    dispatch(Cli::parse().command)
}

fn dispatch(command: Command) -> Result<ExitCode> {
    match command {
        Command::Simulate(args) => simulate::run(&args)?,
        Command::Case(args) => case_cmd::run(&args)?,
        Command::Modes(args) => modes::run(&args)?,
        Command::Sweep(args) => study_cmd::sweep(&args)?,
        Command::Sensitivity(args) => study_cmd::sensitivity(&args)?,
        Command::Merge(args) => merge::run(&args)?,
        Command::Optimize(args) => optimize::run(&args)?,
        Command::Reproduce(args) => reproduce::run(&args)?,
        Command::Slurm(args) => slurm::run(&args)?,
        // The only command with a verdict of its own (exit status 3 when a criterion fails).
        Command::Validate(args) => return validate::run(&args),
    }
    Ok(ExitCode::SUCCESS)
}
