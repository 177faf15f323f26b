//! How the start and static-force conventions of issue 15 move the statistics of the
//! reference case (the numbers quoted in docs/model.md, "Several pantographs"):
//! a single pantograph started at x = 0 or at x = 40 m, and a train of two 40 m apart, each
//! with the static force referenced at standstill or to the window mean.
//!
//! `cargo run --release --example pantograph_conventions`

use rocs::assembly::{pantograph_structure, RailModel};
use rocs::case::{Case, CaseTree};
use rocs::signal::{force_statistics, LowPass};
use rocs::simulation;
use rocs::solver::interaction::Interaction;

fn case(sets: &[&str]) -> Case {
    let mut t = CaseTree::reference();
    for s in sets {
        t.set_assignment(s).unwrap();
    }
    t.build().unwrap()
}

/// σ and mean of a single pantograph started at `start` [m] with standstill force `force`.
fn single_from(c: &Case, start: f64, force: f64, v: f64) -> (f64, f64) {
    let interaction = Interaction::with_collectors(
        RailModel::vertical_from_case(c).expect("a valid rail"),
        vec![(pantograph_structure(&c.pantograph), force, start)],
        c.contact_stiffness,
        c.irregularity.clone(),
    )
    .unwrap();
    let settings = simulation::newmark_settings(c, v).unwrap();
    let h = interaction
        .run(v / 3.6, settings, c.evaluation_window(), f64::INFINITY)
        .unwrap();
    let filtered = LowPass::butterworth(4, 20.0, 1.0 / settings.time_step())
        .unwrap()
        .filtfilt(&h.contact_force)
        .unwrap();
    let (a, b) = c.evaluation_window();
    let (i, j) = (
        h.position.partition_point(|&x| x < a),
        h.position.partition_point(|&x| x < b),
    );
    let s = force_statistics(&filtered[i..j], &h.contact_force[i..j]).unwrap();
    (s.mean, s.std)
}

fn main() {
    let reference = Case::reference();
    let mean = case(&["pantograph.static_force_reference=mean"]);
    let p_mean = Interaction::new(&mean).unwrap().contact().static_force;
    println!("pre-load for a window mean of 110 N: {p_mean:.3} N (standstill at x = 0)");
    println!("speed | single x0=0 (mean, σ) | single x0=40 | train: first, second (standstill) | train: first, second (mean)");
    for v in [90.0, 120.0, 150.0] {
        let s0 = single_from(&reference, 0.0, 110.0, v);
        let s40 = single_from(&reference, 40.0, 110.0, v);
        let train = |c: &Case| {
            let r = simulation::run(c, v).unwrap();
            let p = &r.summary.pantographs;
            (
                (p[0].statistics.mean, p[0].statistics.std),
                (p[1].statistics.mean, p[1].statistics.std),
            )
        };
        let ts = train(&case(&["pantograph.trailing=[{ distance = 40.0 }]"]));
        let tm = train(&case(&[
            "pantograph.trailing=[{ distance = 40.0 }]",
            "pantograph.static_force_reference=mean",
        ]));
        let f = |(m, s): (f64, f64)| format!("({m:.2}, {s:.2})");
        println!(
            "{v} | {} | {} | {}, {} | {}, {}",
            f(s0),
            f(s40),
            f(ts.0),
            f(ts.1),
            f(tm.0),
            f(tm.1)
        );
    }
}
