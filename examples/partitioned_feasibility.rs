//! A run as rocs does it (`Interaction::run`: its rail's step spread over the SIMD lanes,
//! `solver::partitioned`) against the run solved sequentially (`Interaction::run_sequential`,
//! what a study's lanes compute): how far the contact force moves (rounding), and the time
//! loops at 120 km/h timed in turn (issue 12's single run).
//! `cargo run --release --example partitioned_feasibility`.

use rocs::case::Case;
use rocs::simulation;
use rocs::solver::interaction::Interaction;
use std::time::Instant;

fn main() {
    let case = Case::reference();
    let it = Interaction::new(&case).unwrap();
    let w = case.evaluation_window();
    for speed in [40.0, 120.0, 250.0] {
        let settings = simulation::newmark_settings(&case, speed).unwrap();
        let a = (it.run_sequential(speed / 3.6, settings, w, f64::INFINITY)).unwrap();
        let b = it.run(speed / 3.6, settings, w, f64::INFINITY).unwrap();
        let scale = a.contact_force.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
        let force = a.contact_force.iter().zip(&b.contact_force);
        let worst = force.fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
        println!(
            "{speed} km/h, {} steps: the contact force moves by {:.2e} of its largest value",
            a.contact_force.len() - 1,
            worst / scale
        );
    }
    let settings = simulation::newmark_settings(&case, 120.0).unwrap();
    let time = |partitioned: bool| {
        let t = Instant::now();
        for _ in 0..10 {
            let run = match partitioned {
                false => it.run_sequential(120.0 / 3.6, settings, w, f64::INFINITY),
                true => it.run(120.0 / 3.6, settings, w, f64::INFINITY),
            };
            std::hint::black_box(run.unwrap());
        }
        t.elapsed().as_secs_f64() / 10.0 * 1e3
    };
    let (mut best_run, mut best_partitioned) = (f64::INFINITY, f64::INFINITY);
    for round in 1..=5 {
        let (a, b) = (time(false), time(true));
        (best_run, best_partitioned) = (best_run.min(a), best_partitioned.min(b));
        println!(
            "round {round}: time loop at 120 km/h: sequential {a:.2} ms, partitioned {b:.2} ms"
        );
    }
    println!("fastest: sequential {best_run:.2} ms, partitioned {best_partitioned:.2} ms");
}
