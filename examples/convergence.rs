//! Convergence of the default discretisation at every speed from 40 to 250 km/h, on the full
//! reference case: `cargo run --release --example convergence [-- SPEEDS [CASE.toml]]` (default
//! speeds 40,60,80,90,100,120,140,150,160,180,200,225,250; a few minutes on 2 cores), or on
//! another case, e.g. `-- 40,80,120 examples/cases/metro.toml`.
//!
//! For each speed it runs the default (`time_step = "auto"`, `elements_per_span` of the
//! case), the paper's discretisation (Δt = 1 ms, 8 elements per span) and a fine reference with
//! a tenth of the default's time step and 4 × its elements per span, and prints the relative
//! changes of σ, max and min against the reference (a markdown table, as in docs/model.md).
//! The test suite (`tests/convergence.rs`) checks the same 0.5 % on a shorter line.

use rayon::prelude::*;
use rocs::case::{Case, CaseTree};
use rocs::simulation::SpeedSummary;

fn run(base: &CaseTree, time_step: f64, elements_per_span: usize, speed: f64) -> SpeedSummary {
    let case = base
        .with_discretisation(time_step, elements_per_span)
        .expect("valid case");
    rocs::simulation::run(&case, speed).expect("run").summary
}

fn pct(a: f64, reference: f64) -> f64 {
    100.0 * (a - reference) / reference.abs()
}

fn main() {
    let speeds: Vec<f64> = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "40,60,80,90,100,120,140,150,160,180,200,225,250".into())
        .split(',')
        .map(|s| s.parse().expect("a speed in km/h"))
        .collect();
    let base = match std::env::args().nth(2) {
        Some(file) => CaseTree::from_file(std::path::Path::new(&file)).expect("a valid case file"),
        None => CaseTree::reference(),
    };
    let default: Case = base.build().expect("a valid case");
    let per = default.line.elements_per_span;
    let rows: Vec<String> = speeds
        .par_iter()
        .map(|&v| {
            let dt = default.time_step(v);
            let reference = run(&base, dt / 10.0, 4 * per, v);
            let new = rocs::simulation::run(&default, v).expect("run").summary;
            let old = run(&base, 1e-3, 8, v);
            let r = &reference.statistics;
            let cells = |s: &SpeedSummary| {
                let s = &s.statistics;
                format!(
                    "{:+.3} | {:+.3} | {:+.3}",
                    pct(s.std, r.std),
                    pct(s.max, r.max),
                    pct(s.min, r.min)
                )
            };
            format!(
                "| {v} | {:.4} | {:.3} | {:.3} | {} | {} |",
                r.std,
                r.max,
                r.min,
                cells(&new),
                cells(&old)
            )
        })
        .collect();
    println!(
        "Case {}. Default: time_step = {}, {per} elements per span; reference: Δt/10, {} elements per span.\n",
        default.name,
        default.simulation.time_step,
        4 * per
    );
    println!("| speed [km/h] | reference σ [N] | max [N] | min [N] | default: σ [%] | max [%] | min [%] | Δt = 1 ms, 8 el./span: σ [%] | max [%] | min [%] |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        println!("{row}");
    }
}
