//! Convergence of the full reference case in time step and mesh at 150 km/h:
//! `cargo run --release --example convergence`.
//!
//! The default settings are converged when halving the time step or doubling the elements per
//! span changes σ by less than 0.5 % (reference-case.md §7). The test suite checks this on a
//! shorter line; this example checks the full 30-span case.

use rocs::case::{Case, CaseTree};

fn sigma(sets: &[String]) -> f64 {
    let mut tree = CaseTree::reference();
    for s in sets {
        tree.set_assignment(s).expect("valid override");
    }
    let case = tree.build().expect("valid case");
    rocs::simulation::run(&case, 150.0)
        .expect("run")
        .summary
        .statistics
        .std
}

fn main() {
    let reference = Case::reference();
    let (dt, per) = (
        reference.simulation.time_step,
        reference.line.elements_per_span,
    );
    let nominal = sigma(&[]);
    println!("150 km/h, Δt = {dt} s, {per} elements per span: σ = {nominal:.4} N");
    for (label, sets) in [
        ("Δt / 2", vec![format!("simulation.time_step={}", dt / 2.0)]),
        ("Δt / 4", vec![format!("simulation.time_step={}", dt / 4.0)]),
        (
            "2 × elements",
            vec![format!("line.elements_per_span={}", 2 * per)],
        ),
        (
            "4 × elements",
            vec![format!("line.elements_per_span={}", 4 * per)],
        ),
    ] {
        let s = sigma(&sets);
        println!(
            "{label:>13}: σ = {s:.4} N ({:+.3} %)",
            100.0 * (s / nominal - 1.0)
        );
    }
}
