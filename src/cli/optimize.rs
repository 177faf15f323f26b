//! `rocs optimize`: minimise a contact-force statistic over a few design variables, by the
//! paper's surrogate loop (NN + GA) and directly (CMA-ES on the simulator).

use super::CaseArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use rocs::output::plot::{self, BarFigure, BarGroup, LineFigure, Panel, Series};
use rocs::output::table::Table;
use rocs::output::{speed_label, write_atomic, write_json};
use rocs::published;
use rocs::simulation::Run;
use rocs::study::objective::SimulationObjective;
use rocs::study::optimise::{CmaEs, NnGa, Objective, Optimiser};
use rocs::study::plan::Quantity;
use rocs::study::space::Space;
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Method {
    /// The paper's loop: neural-network surrogate minimised by a GA, candidates verified.
    NnGa,
    /// CMA-ES directly on the simulator.
    Direct,
    /// Both, and compare.
    Both,
}

#[derive(Args, Debug)]
#[command(
    after_help = "Each speed is optimised on its own (the paper's Table 2) unless --joint. \
Every optimum printed or saved is a verified simulation, never a surrogate prediction.\n\n\
Outputs in --out (default out/optimize): optimum.csv|json (Table 2: values, σ, max, min before \
and after, reduction, simulations used), iterations_<speed>_<method>.csv, optimum_std.svg|png \
(Fig. 8), optimised_histories.svg|png (Figs. 9–10), cross_speed.svg|png (Fig. 11: the optimum of \
the highest speed at the other speeds)."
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
    #[arg(long, value_enum, default_value_t = Method::Both)]
    method: Method,
    /// Quantity to minimise: std, mean, max, min, stat_max, stat_min, contact_loss
    /// (`min` and `stat_min` are maximised).
    #[arg(long, default_value = "std")]
    objective: String,
    /// Optimise one design for all speeds, minimising the weighted mean of the objective.
    #[arg(long)]
    joint: bool,
    /// Weights of the speeds with --joint (default: equal).
    #[arg(long, value_delimiter = ',')]
    weights: Vec<f64>,
    /// Objective evaluations per method and target (each evaluation is one simulation per
    /// speed of the target).
    #[arg(long, default_value_t = 160)]
    budget: usize,
    /// Points of the NN-GA's initial space-filling design (box corners, centre, Latin
    /// hypercube); must be below --budget.
    #[arg(long, default_value_t = 64)]
    initial: usize,
    /// Seed of both methods.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "out/optimize", value_name = "DIR")]
    out: PathBuf,
}

/// The minimised quantity, signed so that smaller is better.
struct Goal {
    quantity: Quantity,
    sign: f64,
}

/// One design evaluated at every speed.
struct Design {
    label: String,
    x: Vec<f64>,
    runs: Vec<Run>,
    evaluations: usize,
}

pub fn run(args: &OptimizeArgs) -> Result<()> {
    let tree = args.case.tree(&args.speed)?;
    let case = tree.build()?;
    let speeds = case.simulation.speeds_kmh.clone();
    let quantity = Quantity::parse(&args.objective)?;
    let goal = Goal {
        quantity,
        sign: if matches!(quantity, Quantity::Min | Quantity::StatMin) {
            -1.0
        } else {
            1.0
        },
    };
    if args.budget == 0 {
        bail!(rocs::study::StudyError::Setting {
            setting: "--budget".into(),
            value: "0".into(),
            allowed: "at least 1 evaluation (NN-GA needs more than its initial design of 64)"
                .into()
        });
    }
    let space = super::study_cmd::space(&args.space, &tree)?;
    let weights = if args.weights.is_empty() {
        vec![1.0; speeds.len()]
    } else {
        args.weights.clone()
    };
    if weights.len() != speeds.len() || weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        bail!(rocs::study::StudyError::Setting {
            setting: "--weights".into(),
            value: format!("{weights:?}"),
            allowed: format!("{} positive weights, one per speed", speeds.len())
        });
    }
    let targets: Vec<Vec<(f64, f64)>> = if args.joint {
        vec![speeds.iter().copied().zip(weights).collect()]
    } else {
        speeds.iter().map(|&v| vec![(v, 1.0)]).collect()
    };
    let nominal_x: Vec<f64> = space.parameters.iter().map(|p| p.nominal).collect();
    let start = std::time::Instant::now();
    let evaluate_design =
        |objective: &SimulationObjective, label: &str, x: &[f64], evaluations| -> Result<Design> {
            let runs = speeds
                .iter()
                .map(|&v| objective.run(x, v).map_err(anyhow::Error::msg))
                .collect::<Result<Vec<_>>>()
                .with_context(|| format!("verifying {label}"))?;
            Ok(Design {
                label: label.into(),
                x: x.to_vec(),
                runs,
                evaluations,
            })
        };

    let mut table = Table::new(&[
        "target",
        "design",
        "evaluations",
        "σ [N]",
        "max [N]",
        "min [N]",
        "Δσ [%]",
    ]);
    let mut rows = Vec::new();
    let mut per_target_best = Vec::new();
    let mut json_targets = Vec::new();
    for target in &targets {
        let label = target
            .iter()
            .map(|(v, _)| format!("{} km/h", speed_label(*v)))
            .collect::<Vec<_>>()
            .join(" + ");
        let signed = SignedObjective {
            inner: SimulationObjective::new(
                tree.clone(),
                space.clone(),
                target.clone(),
                goal.quantity,
            ),
            sign: goal.sign,
        };
        let mut designs = vec![evaluate_design(&signed.inner, "nominal", &nominal_x, 0)?];
        if let Some(paper) = paper_point(&space, target) {
            designs.push(evaluate_design(&signed.inner, "paper Table 2", &paper, 0)?);
        }
        let mut iteration_log = Vec::new();
        // (evaluations, best so far) of each method, to compare their cost.
        let mut traces: Vec<(&str, Vec<(usize, f64)>)> = Vec::new();
        if matches!(args.method, Method::NnGa | Method::Both) {
            let before = signed.inner.simulations();
            let loop_ = NnGa {
                budget: args.budget,
                seed: args.seed,
                ..NnGa::default()
            };
            let r = loop_.minimise(&signed).context("NN-GA")?;
            let evaluations = signed.inner.simulations() - before;
            let mut csv = String::from("iteration,evaluations,training_samples,training_r2,effective_parameters,predicted,verified,best_so_far\n");
            for it in &r.iterations {
                csv.push_str(&format!(
                    "{},{},{},{},{},{},{},{}\n",
                    it.iteration,
                    it.evaluations,
                    it.training_samples,
                    it.training_r2,
                    it.effective_parameters,
                    goal.sign * it.predicted,
                    goal.sign * it.verified,
                    goal.sign * it.best_so_far
                ));
                eprintln!(
                    "[{label}] nn-ga iteration {:2}: {} evaluations, network R² {:.4} (γ = {:.0}), candidate predicted {:.3}, verified {:.3}, best {:.3}",
                    it.iteration, it.evaluations, it.training_r2, it.effective_parameters,
                    goal.sign * it.predicted, goal.sign * it.verified, goal.sign * it.best_so_far
                );
            }
            write_atomic(
                &args
                    .out
                    .join(format!("iterations_{}_nn-ga.csv", target_file(target))),
                csv.as_bytes(),
            )?;
            if let Some((x, _)) = &r.best_corner {
                designs.push(evaluate_design(&signed.inner, "best corner", x, 0)?);
            }
            designs.push(evaluate_design(
                &signed.inner,
                "rocs nn-ga",
                &r.x,
                evaluations,
            )?);
            let initial_best = r.iterations.first().map_or(r.value, |_| {
                // Best of the initial design: the best before the first iteration's points.
                r.iterations[0].best_so_far.max(r.value)
            });
            let mut trace = vec![(loop_.initial, initial_best)];
            trace.extend(
                r.iterations
                    .iter()
                    .map(|it| (it.evaluations, it.best_so_far)),
            );
            traces.push(("nn-ga", trace));
            iteration_log.push(serde_json::json!({"method": "nn-ga", "iterations": r.iterations}));
        }
        if matches!(args.method, Method::Direct | Method::Both) {
            let before = signed.inner.simulations();
            let cma = CmaEs::new()
                .with_max_evaluations(args.budget)?
                .with_initial_point(nominal_x.clone())
                .with_seed(args.seed);
            let r = cma.minimise(&signed).context("CMA-ES")?;
            let evaluations = signed.inner.simulations() - before;
            let mut csv = String::from("generation,evaluations,best,mean,best_so_far,sigma\n");
            for g in &r.history {
                csv.push_str(&format!(
                    "{},{},{},{},{},{}\n",
                    g.generation,
                    g.evaluations,
                    goal.sign * g.best,
                    goal.sign * g.mean,
                    goal.sign * g.best_so_far,
                    g.sigma.unwrap_or(f64::NAN)
                ));
            }
            eprintln!(
                "[{label}] direct CMA-ES: {} evaluations, best {:.3} ({:?})",
                r.evaluations,
                goal.sign * r.value,
                r.termination
            );
            write_atomic(
                &args
                    .out
                    .join(format!("iterations_{}_direct.csv", target_file(target))),
                csv.as_bytes(),
            )?;
            designs.push(evaluate_design(
                &signed.inner,
                "rocs direct",
                &r.x,
                evaluations,
            )?);
            traces.push((
                "direct",
                r.history
                    .iter()
                    .map(|g| (g.evaluations, g.best_so_far))
                    .collect(),
            ));
            iteration_log.push(serde_json::json!({"method": "direct", "history": r.history}));
        }
        // Objective of each design over the target (verified simulations).
        let score = |d: &Design| -> f64 {
            let (mut s, mut w) = (0.0, 0.0);
            for (v, weight) in target {
                let i = speeds.iter().position(|s| s == v).expect("target speed");
                s += weight * goal.sign * goal.quantity.of(&d.runs[i].summary);
                w += weight;
            }
            s / w
        };
        let nominal_score = score(&designs[0]);
        let best = designs
            .iter()
            .enumerate()
            .filter(|(_, d)| d.label.starts_with("rocs"))
            .min_by(|a, b| score(a.1).total_cmp(&score(b.1)))
            .map(|(i, _)| i);
        for d in &designs {
            let i = speeds
                .iter()
                .position(|s| *s == target[0].0)
                .expect("target speed");
            let s = &d.runs[i].summary.statistics;
            table.push(vec![
                label.clone(),
                d.label.clone(),
                if d.evaluations > 0 {
                    d.evaluations.to_string()
                } else {
                    "-".into()
                },
                format!("{:.2}", s.std),
                format!("{:.2}", s.max),
                format!("{:.2}", s.min),
                format!(
                    "{:+.1}",
                    100.0 * (score(d) / nominal_score - 1.0) * goal.sign
                ),
            ]);
            rows.push(DesignRow {
                target: label.clone(),
                design: d.label.clone(),
                values: d.x.clone(),
                evaluations: d.evaluations,
                objective: score(d) * goal.sign,
                summaries: d.runs.iter().map(|r| r.summary.clone()).collect(),
            });
        }
        let mut cost = serde_json::Map::new();
        if traces.len() == 2 {
            // The level both reached: the worse of the two final values.
            let level = traces
                .iter()
                .map(|t| t.1.last().map_or(f64::INFINITY, |p| p.1))
                .fold(f64::MIN, f64::max);
            let needed: Vec<String> = traces
                .iter()
                .map(|(m, t)| {
                    let n = t.iter().find(|p| p.1 <= level).map_or(0, |p| p.0) * target.len();
                    cost.insert(m.to_string(), n.into());
                    format!("{m} {n}")
                })
                .collect();
            eprintln!(
                "[{label}] simulations needed to reach {} = {:.3}: {}",
                goal.quantity.column(),
                goal.sign * level,
                needed.join(", ")
            );
            cost.insert("level".into(), (goal.sign * level).into());
        }
        json_targets.push(serde_json::json!({"target": label, "optimisers": iteration_log, "simulations_to_common_level": cost}));
        if let Some(b) = best {
            per_target_best.push(TargetBest {
                target: target.clone(),
                optimum: designs.swap_remove(b),
                nominal: designs.swap_remove(0),
            });
        }
    }
    let mut csv = format!(
        "target,design,evaluations,objective_{}",
        goal.quantity.column()
    );
    for p in &space.parameters {
        csv.push_str(&format!(",{}", p.path));
    }
    for v in &speeds {
        for q in [Quantity::Std, Quantity::Max, Quantity::Min] {
            csv.push_str(&format!(",{}_at_{}kmh", q.column(), speed_label(*v)));
        }
    }
    csv.push('\n');
    for r in &rows {
        csv.push_str(&format!(
            "{},{},{},{}",
            r.target, r.design, r.evaluations, r.objective
        ));
        for v in &r.values {
            csv.push_str(&format!(",{v}"));
        }
        for s in &r.summaries {
            for q in [Quantity::Std, Quantity::Max, Quantity::Min] {
                csv.push_str(&format!(",{}", q.of(s)));
            }
        }
        csv.push('\n');
    }
    write_atomic(&args.out.join("optimum.csv"), csv.as_bytes())?;
    write_json(
        &args.out.join("optimum.json"),
        &serde_json::json!({
            "rocs_version": env!("CARGO_PKG_VERSION"),
            "variables": space.parameters,
            "objective": goal.quantity,
            "designs": rows,
            "optimisers": json_targets,
        }),
    )?;
    write_figures(&args.out, &speeds, &rows, &per_target_best)?;
    print!("{}", table.render());
    // Fig. 11 in numbers: the optimum of the highest single-speed target at the other speeds.
    if let Some(top) = highest_single_speed(&per_target_best) {
        let top_speed = top.target[0].0;
        for (i, &v) in speeds.iter().enumerate().filter(|(_, v)| **v != top_speed) {
            let (a, b) = (
                &top.nominal.runs[i].summary.statistics,
                &top.optimum.runs[i].summary.statistics,
            );
            println!(
                "cross-speed: the {} km/h optimum at {} km/h: σ {:.2} → {:.2} N ({:+.1} %), max {:.1} → {:.1} N, min {:.1} → {:.1} N",
                speed_label(top_speed), speed_label(v), a.std, b.std, 100.0 * (b.std / a.std - 1.0), a.max, b.max, a.min, b.min
            );
        }
    }
    println!(
        "\nΔσ: change of the objective against the nominal design. Every value above is a simulation.\n\
         {:.1} s; results in {}",
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// The objective signed so that it is minimised.
struct SignedObjective {
    inner: SimulationObjective,
    sign: f64,
}

impl Objective for SignedObjective {
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        self.inner.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, rocs::study::optimise::ObjectiveError> {
        self.inner.evaluate(x).map(|v| self.sign * v)
    }
}

/// The paper's Table 2 point for a single-speed target, when the variables are its five.
fn paper_point(space: &Space, target: &[(f64, f64)]) -> Option<Vec<f64>> {
    let paths: Vec<&str> = space.parameters.iter().map(|p| p.path.as_str()).collect();
    if target.len() != 1 || paths != published::TABLE2_PATHS {
        return None;
    }
    let i = published::SPEEDS_KMH
        .iter()
        .position(|&v| v == target[0].0)?;
    let x = published::TABLE2_OPTIMUM[i].to_vec();
    // The paper's point must lie in the box to be comparable.
    space
        .parameters
        .iter()
        .zip(&x)
        .all(|(p, v)| *v >= p.lower && *v <= p.upper)
        .then_some(x)
}

fn target_file(target: &[(f64, f64)]) -> String {
    target
        .iter()
        .map(|(v, _)| speed_label(*v))
        .collect::<Vec<_>>()
        .join("+")
}

/// The best rocs design of a target and the nominal design, both verified at every speed.
struct TargetBest {
    target: Vec<(f64, f64)>,
    optimum: Design,
    nominal: Design,
}

/// One verified design of one target, as written to optimum.csv and optimum.json.
#[derive(serde::Serialize)]
struct DesignRow {
    target: String,
    design: String,
    values: Vec<f64>,
    evaluations: usize,
    objective: f64,
    summaries: Vec<rocs::simulation::SpeedSummary>,
}

/// The single-speed target with the highest speed (the cross-speed check of Fig. 11).
fn highest_single_speed(best: &[TargetBest]) -> Option<&TargetBest> {
    best.iter()
        .filter(|b| b.target.len() == 1)
        .max_by(|a, b| a.target[0].0.total_cmp(&b.target[0].0))
}

/// The distinct items in order of first appearance.
fn first_seen(items: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

fn write_figures(
    out: &Path,
    speeds: &[f64],
    rows: &[DesignRow],
    best: &[TargetBest],
) -> Result<()> {
    // Fig. 8: σ of each design at its target speed.
    let designs = first_seen(rows.iter().map(|r| r.design.clone()));
    let targets = first_seen(rows.iter().map(|r| r.target.clone()));
    let groups = targets
        .iter()
        .map(|t| {
            let speed_index = speeds
                .iter()
                .position(|v| t.starts_with(&format!("{} km/h", speed_label(*v))))
                .unwrap_or(0);
            BarGroup {
                label: t.clone(),
                values: designs
                    .iter()
                    .map(|d| {
                        rows.iter()
                            .find(|r| &r.target == t && &r.design == d)
                            .map_or(0.0, |r| r.summaries[speed_index].statistics.std)
                    })
                    .collect(),
                errors: None,
            }
        })
        .collect();
    plot::write_bar_figure(
        &BarFigure {
            title: "Contact force σ: nominal and optimised designs".into(),
            x_label: "target".into(),
            y_label: "σ [N]".into(),
            series_names: designs.clone(),
            groups,
        },
        &out.join("optimum_std"),
        1200,
        600,
    )?;
    // Figs. 9–10: histories, nominal against the best rocs optimum, at each target speed.
    let history_panel = |title: String, speed_index: usize, a: &Design, b: &Design| Panel {
        title,
        // Designs differ in span length, so positions are taken from the window's start.
        x_label: "distance into the evaluation window [m]".into(),
        y_label: "contact force [N]".into(),
        series: [a, b]
            .iter()
            .map(|d| {
                let r = &d.runs[speed_index];
                let x0 = r.history.position[r.window.start];
                Series {
                    label: if d.label == "nominal" {
                        "original".into()
                    } else {
                        format!("optimised ({})", d.label)
                    },
                    x: r.history.position[r.window.clone()]
                        .iter()
                        .map(|x| x - x0)
                        .collect(),
                    y: r.filtered_force[r.window.clone()].to_vec(),
                }
            })
            .collect(),
    };
    let panels: Vec<Panel> = best
        .iter()
        .map(|b| {
            let i = speeds.iter().position(|v| *v == b.target[0].0).unwrap_or(0);
            history_panel(
                format!("{} km/h", speed_label(speeds[i])),
                i,
                &b.nominal,
                &b.optimum,
            )
        })
        .collect();
    plot::write_line_figure(
        &LineFigure {
            title: "Contact force, original and optimised".into(),
            panels,
        },
        &out.join("optimised_histories"),
        1200,
        380 * best.len().max(1) as u32,
    )?;
    // Fig. 11: the optimum of the highest speed at the other speeds.
    if let Some(highest) = highest_single_speed(best) {
        let (optimum, nominal) = (&highest.optimum, &highest.nominal);
        let top = speeds
            .iter()
            .position(|v| *v == highest.target[0].0)
            .unwrap_or(0);
        let panels: Vec<Panel> = (0..speeds.len())
            .filter(|&i| i != top)
            .map(|i| {
                history_panel(
                    format!(
                        "{} km/h with the {} km/h optimum",
                        speed_label(speeds[i]),
                        speed_label(speeds[top])
                    ),
                    i,
                    nominal,
                    optimum,
                )
            })
            .collect();
        if !panels.is_empty() {
            let n = panels.len();
            plot::write_line_figure(
                &LineFigure {
                    title: "Cross-speed check".into(),
                    panels,
                },
                &out.join("cross_speed"),
                1200,
                380 * n as u32,
            )?;
        }
    }
    Ok(())
}
