//! Cost of one reference run and of its parts. `cargo bench` (single-threaded, release).
//!
//! Per-step cost = `time_loop_120_kmh` / 7200 steps (240 m at 120 km/h, Δt = 1 ms).

use rocs::case::Case;
use rocs::signal::LowPass;
use rocs::simulation;
use rocs::solver::interaction::Interaction;

fn main() {
    divan::main();
}

/// The whole job of one study sample: assemble, static equilibrium, time loop, filter, stats.
#[divan::bench]
fn reference_run_120_kmh(bencher: divan::Bencher) {
    let case = Case::reference();
    bencher.bench(|| {
        simulation::run(divan::black_box(&case), 120.0)
            .unwrap()
            .summary
    });
}

/// Assembly of M, C, K and the standstill equilibrium.
#[divan::bench]
fn assembly_and_statics() -> Interaction {
    Interaction::new(divan::black_box(&Case::reference())).unwrap()
}

/// The time loop alone (7200 steps).
#[divan::bench]
fn time_loop_120_kmh(bencher: divan::Bencher) {
    let case = Case::reference();
    let interaction = Interaction::new(&case).unwrap();
    let settings = simulation::newmark_settings(&case).unwrap();
    bencher.bench(|| {
        interaction
            .run(120.0 / 3.6, settings, case.evaluation_window())
            .unwrap()
            .max_support_uplift
    });
}

/// The zero-phase filter on one run's record.
#[divan::bench]
fn filter_7200_samples(bencher: divan::Bencher) {
    let filter = LowPass::butterworth(4, 20.0, 1000.0).unwrap();
    let signal: Vec<f64> = (0..7201).map(|i| 120.0 + (i as f64 * 0.01).sin()).collect();
    bencher.bench(|| filter.filtfilt(divan::black_box(&signal)).unwrap());
}
