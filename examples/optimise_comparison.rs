//! The acceptance study of the optimisers (issue 13), on the simulator:
//! `cargo run --release --example optimise_comparison [-- REPEATS BUDGET INITIAL] [KEY=VALUE …]`
//! (defaults 5 seeds, 100 evaluations, 25 initial points; `KEY=VALUE` overrides the reference
//! case as `--set` does, e.g. `simulation.time_step=5e-4 line.elements_per_span=10`; about 5
//! minutes on 2 cores at the default discretisation).
//!
//! For 90, 120 and 150 km/h, minimising σ of the contact force over the paper's five
//! variables (±20 %): the best of the 32 box corners and the paper's Table 2 point are
//! simulated as references; NN-GA, EGO and CMA-ES each spend the budget from the same
//! maximin-LHS initial design without corners, for each seed; the median best value of each
//! method is compared with the best corner. Then the overall optimum of each speed and the
//! best corner are re-simulated at a finer discretisation (Δt / 4, 2 × elements per span), to
//! show that the optimum is not an artefact of the grid. Results in
//! `out/optimise_comparison/comparison_<speed>.json` and `summary.json`.

use rocs::case::CaseTree;
use rocs::published;
use rocs::study::objective::SimulationObjective;
use rocs::study::optimise::compare::MethodSettings;
use rocs::study::optimise::design::corners;
use rocs::study::optimise::{
    best_evaluated, compare, evaluate_points, InitialDesign, Method, Objective,
};
use rocs::study::plan::Quantity;
use rocs::study::space::Space;
use std::path::Path;

fn sigma_fine(tree: &CaseTree, space: &Space, x: &[f64], speed: f64) -> f64 {
    let case = space.case(tree, x).expect("case");
    let mut fine = case.tree().clone();
    fine.set_assignment(&format!(
        "simulation.time_step={}",
        case.time_step(speed) / 4.0
    ))
    .expect("time step");
    fine.set_assignment(&format!(
        "line.elements_per_span={}",
        2 * case.line.elements_per_span
    ))
    .expect("elements");
    let fine = fine.build().expect("fine case");
    rocs::simulation::run(&fine, speed)
        .expect("fine run")
        .summary
        .statistics
        .std
}

fn main() {
    let (sets, numbers): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.contains('='));
    let args: Vec<usize> = numbers
        .iter()
        .map(|a| a.parse().expect("REPEATS BUDGET INITIAL as integers"))
        .collect();
    let repeats = args.first().copied().unwrap_or(5);
    let budget = args.get(1).copied().unwrap_or(100);
    let initial = args.get(2).copied().unwrap_or(25);
    let out = Path::new("out/optimise_comparison");
    let mut tree = CaseTree::reference();
    for s in &sets {
        tree.set_assignment(s).expect("a valid KEY=VALUE override");
    }
    let started = std::time::Instant::now();
    let space = Space::builtin("paper5", &tree).expect("paper5");
    let seeds: Vec<u64> = (0..repeats as u64).collect();
    let mut summary = Vec::new();
    println!(
        "σ [N] of the filtered contact force; {repeats} seeds, budget {budget}, initial design \
         {initial} points (maximin LHS, no corners); case overrides: {}",
        if sets.is_empty() {
            "none".to_string()
        } else {
            sets.join(", ")
        }
    );
    for (k, &speed) in published::SPEEDS_KMH.iter().enumerate() {
        let t0 = std::time::Instant::now();
        let objective = SimulationObjective::new(
            tree.clone(),
            space.clone(),
            vec![(speed, 1.0)],
            Quantity::Std,
        );
        let cs = evaluate_points(&objective, corners(objective.bounds())).expect("corners");
        let (ic, corner) = best_evaluated(&cs).expect("a corner");
        let corner_x = cs[ic].x.clone();
        let paper = objective
            .evaluate(&published::TABLE2_OPTIMUM[k])
            .expect("paper point");
        let c = compare(
            &objective,
            &Method::ALL,
            &MethodSettings::default(),
            InitialDesign::Lhs,
            initial,
            budget,
            &seeds,
        )
        .expect("comparison");
        let fine_best = sigma_fine(&tree, &space, &c.best_x, speed);
        let fine_corner = sigma_fine(&tree, &space, &corner_x, speed);
        println!(
            "\n{speed} km/h ({:.0} s): best corner {corner:.3}, paper Table 2 point {paper:.3}",
            t0.elapsed().as_secs_f64()
        );
        for s in &c.summaries {
            println!(
                "  {:>6}: median {:.3} (seeds {}) — {} the best corner; evaluations to within \
                 1 % of {:.3}: {}",
                s.method.name(),
                s.median_best,
                s.best
                    .iter()
                    .map(|v| format!("{v:.3}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if s.median_best <= corner {
                    "at least as good as"
                } else {
                    "worse than"
                },
                c.best_value,
                s.evaluations_to_within
                    .iter()
                    .map(|n| n.map_or("-".into(), |n| n.to_string()))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        println!(
            "  finer grid (Δt/4, 2× elements): optimum {fine_best:.3} (was {:.3}), best corner \
             {fine_corner:.3} (was {corner:.3}) — optimum {} the corner",
            c.best_value,
            if fine_best < fine_corner {
                "still below"
            } else {
                "NOT below"
            }
        );
        let record = serde_json::json!({
            "speed_kmh": speed,
            "best_corner": {"x": corner_x, "std_N": corner, "std_fine_N": fine_corner},
            "paper_table2": {"x": published::TABLE2_OPTIMUM[k], "std_N": paper},
            "optimum": {"x": c.best_x, "std_N": c.best_value, "std_fine_N": fine_best,
                        "method": c.best_by.0, "seed": c.best_by.1},
            "summaries": c.summaries,
        });
        rocs::output::write_json(
            &out.join(format!("comparison_{speed}.json")),
            &serde_json::json!({"summary": record, "comparison": c}),
        )
        .expect("write");
        summary.push(record);
    }
    rocs::output::write_json(&out.join("summary.json"), &serde_json::json!(summary))
        .expect("write");
    println!("\n{:.0} s in all", started.elapsed().as_secs_f64());
}
