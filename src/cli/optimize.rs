//! `rocs optimize`: the library's optimisation campaign, with its table printed.

use super::console::Console;
use super::CaseArgs;
use anyhow::Result;
use clap::{Args, ValueEnum};
use rocs::output::optimum as files;
use rocs::simulation::Quantity;
use rocs::study::campaign::{self, CampaignSpec};
use std::path::PathBuf;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Method {
    /// Neural-network committee (learning ln σ, K-fold validated) minimised by a GA inside a
    /// trust region; every candidate simulated.
    NnGa,
    /// Bayesian optimisation: Gaussian process + expected improvement (egobox).
    Ego,
    /// CMA-ES directly on the simulator, from the initial design's best point.
    Direct,
    /// nn-ga and direct.
    Both,
    /// nn-ga, ego and direct, compared: convergence.svg|png and comparison.csv.
    All,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Design {
    /// Maximin Latin hypercube, no box corners.
    Lhs,
    /// The 2^D box corners and the centre, then a Latin hypercube (needs --initial > 2^D).
    #[value(name = "lhs+corners")]
    LhsCorners,
}

impl From<Method> for campaign::Method {
    fn from(m: Method) -> Self {
        match m {
            Method::NnGa => campaign::Method::NnGa,
            Method::Ego => campaign::Method::Ego,
            Method::Direct => campaign::Method::Direct,
            Method::Both => campaign::Method::Both,
            Method::All => campaign::Method::All,
        }
    }
}

#[derive(Args, Debug)]
#[command(
    after_help = "Each speed is optimised on its own (the paper's Table 2) unless --joint. \
Every optimum printed or saved is a verified simulation, never a surrogate prediction. An \
evaluation of the objective is one simulation per speed of its target; the tables count \
simulations. Every method starts from the same initial design (evaluated once per seed) and \
spends the same budget; the box corners are not in it unless --initial-design lhs+corners, but \
the best corner is simulated beside the optima as a reference, with the paper's Table 2 point.\n\n\
Outputs in --out (default out/optimize): optimum.csv|json (Table 2: values, σ, max, min before \
and after, reduction, simulations used), iterations_<speed>_<method>.csv, optimum_std.svg|png \
(Fig. 8), convergence.svg|png (best simulated value against simulations, mean and spread over \
--repeats seeds), comparison.csv (simulations each seed needed to come within 1 % of the best \
value found), parity.svg|png (NN-GA prediction against simulation of every candidate), \
optimised_histories.svg|png (Figs. 9–10), cross_speed.svg|png (Fig. 11: the optimum of \
the highest speed at the other speeds). Files of an earlier campaign in --out that this one does \
not write (other targets or methods) are removed."
)]
pub struct OptimizeArgs {
    #[command(flatten)]
    case: CaseArgs,
    /// Speeds [km/h], comma-separated; default: simulation.speeds_kmh of the case.
    #[arg(long, value_delimiter = ',', value_name = "KMH")]
    speed: Vec<f64>,
    /// Design variables: `paper5` (Lsp, EI, ρA, m1, m2 ±20 %), `paper13`, or a space TOML file.
    #[arg(long, default_value = "paper5", value_name = "NAME|FILE")]
    space: String,
    /// Method.
    #[arg(long, value_enum, default_value_t = Method::All)]
    method: Method,
    /// Quantity to minimise: std, mean, max, min, stat_max, stat_min, contact_loss
    /// (`min` and `stat_min` are maximised).
    #[arg(long, default_value = "std")]
    objective: String,
    /// Optimise one design for all speeds, minimising the weighted mean of the objective.
    #[arg(long)]
    joint: bool,
    /// Weights of the speeds, one per speed, > 0 (default: equal); only with --joint.
    #[arg(long, value_delimiter = ',', requires = "joint")]
    weights: Vec<f64>,
    /// Objective evaluations per method and target, 1 to 10000 (each evaluation is one
    /// simulation per speed of the target).
    #[arg(long, default_value_t = 100)]
    budget: usize,
    /// Points of the initial design shared by the methods, below --budget (default 5 D for D
    /// design variables, at most half the budget, at least what the methods need: the NN-GA's
    /// committee when it runs, else D + 2).
    #[arg(long)]
    initial: Option<usize>,
    /// Initial design: `lhs` (maximin Latin hypercube) or `lhs+corners` (box corners, centre,
    /// then Latin hypercube).
    #[arg(long, value_enum, default_value_t = Design::Lhs)]
    initial_design: Design,
    /// Seeds per method (initial design and method), 1 to 100: --seed, --seed + 1, …
    #[arg(long, default_value_t = 1)]
    repeats: usize,
    /// Seed of the first repeat.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "out/optimize", value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: &OptimizeArgs) -> Result<()> {
    let tree = args.case.tree(&args.speed)?;
    let case = tree.build()?;
    let space = super::space(&args.space, &tree)?;
    let d = space.dimension();
    let spec = CampaignSpec {
        case_toml: tree.to_toml_string(),
        space,
        speeds_kmh: case.simulation.speeds_kmh.clone(),
        quantity: Quantity::parse(&args.objective)?,
        joint: args.joint,
        weights: args.weights.clone(),
        method: args.method.into(),
        budget: args.budget,
        initial: args.initial.unwrap_or(campaign::default_initial(
            args.method.into(),
            d,
            args.budget,
        )),
        initial_design: match args.initial_design {
            Design::Lhs => rocs::study::optimise::InitialDesign::Lhs,
            Design::LhsCorners => rocs::study::optimise::InitialDesign::LhsCorners,
        },
        repeats: args.repeats,
        seed: args.seed,
    };
    campaign::validate(&spec)?;
    let start = std::time::Instant::now();
    let console = Console::new("simulation");
    let result = campaign::run(&spec, &console);
    console.finish();
    let result = result?;
    files::write(&args.out, &result)?;
    out!("{}", files::table(&result).render());
    for line in files::optimum_lines(&result)
        .iter()
        .chain(&files::cross_speed_lines(&result))
    {
        outln!("{line}");
    }
    outln!(
        "\nΔ objective: change of the target's objective ({}) against the nominal design. \
         Every value above is a simulation.\n{:.1} s; results in {}",
        spec.quantity.label(),
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
