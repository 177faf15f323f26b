//! The default discretisation is converged at every speed the docs claim (40–250 km/h):
//! σ, max and min within 0.5 % of a much finer reference (a tenth of the time step, 4 × the
//! elements per span). A 14-span line (window spans 6–9) keeps the test in the minutes budget;
//! `cargo run --release --example convergence` checks the full 30-span case at 13 speeds
//! (docs/model.md, "Discretisation").

use rayon::prelude::*;
use rocs::case::{Case, CaseTree};
use rocs::signal::ForceStatistics;
use rocs::simulation::{self, SpeedSummary};

const SHORT: [&str; 3] = [
    "line.n_spans=14",
    "evaluation.first_span=6",
    "evaluation.last_span=9",
];

fn case(sets: &[String]) -> Case {
    let mut tree = CaseTree::reference();
    for s in SHORT
        .iter()
        .map(|s| s.to_string())
        .chain(sets.iter().cloned())
    {
        tree.set_assignment(&s).unwrap();
    }
    tree.build().unwrap()
}

fn summary(case: &Case, speed: f64) -> SpeedSummary {
    simulation::run(case, speed).unwrap().summary
}

/// The case run at `time_step` [s] with `elements_per_span`.
fn discretised(time_step: f64, elements_per_span: usize) -> Case {
    case(&[
        format!("simulation.time_step={time_step:e}"),
        format!("line.elements_per_span={elements_per_span}"),
    ])
}

fn relative(a: f64, reference: f64) -> f64 {
    (a - reference).abs() / reference.abs()
}

/// The change of statistic `name` against the reference, relative to the reference value, or
/// to the reference σ for an extreme closer to zero than one σ: a minimum near contact loss
/// (e.g. −4 N with σ = 71 N) has no meaningful relative error of its own (docs/model.md,
/// "Discretisation").
fn change(name: &str, a: f64, reference: f64, sigma: f64) -> f64 {
    let scale = if name == "σ" {
        reference.abs()
    } else {
        reference.abs().max(sigma)
    };
    (a - reference).abs() / scale
}

fn statistics(s: &SpeedSummary) -> [(&'static str, f64); 3] {
    forces(&s.statistics)
}

fn forces(f: &ForceStatistics) -> [(&'static str, f64); 3] {
    [("σ", f.std), ("max", f.max), ("min", f.min)]
}

#[test]
fn default_discretisation_is_within_half_a_percent_of_a_tenfold_finer_one_from_40_to_250_kmh() {
    let default = case(&[]);
    let per = default.line.elements_per_span;
    let speeds = [40.0, 60.0, 90.0, 120.0, 150.0, 200.0, 250.0];
    let worst: Vec<(f64, f64)> = speeds
        .par_iter()
        .map(|&v| {
            let dt = default.time_step(v);
            let fine = summary(&discretised(dt / 10.0, 4 * per), v);
            let coarse = summary(&default, v);
            let mut worst: f64 = 0.0;
            let sigma = fine.statistics.std;
            for ((name, c), (_, f)) in statistics(&coarse).into_iter().zip(statistics(&fine)) {
                eprintln!(
                    "{v} km/h {name}: default {c:.4} N, reference {f:.4} N ({:+.3} %)",
                    100.0 * (c - f) / f.abs()
                );
                assert!(
                    change(name, c, f, sigma) < 5e-3,
                    "{v} km/h: {name} = {c} with Δt = {dt} s and {per} elements per span, {f} with Δt/10 and 4× elements"
                );
                worst = worst.max(change(name, c, f, sigma));
            }
            (v, worst)
        })
        .collect();
    eprintln!("worst relative change per speed: {worst:?}");
}

/// The example lines of the repository (`examples/cases/`): unequal 8–10 m spans with busbar
/// joints, levelled supports with tolerances and two pantographs (metro, both pantographs'
/// statistics), and a worn wire with 0.5 m wear waves. Two speeds each keep the test short; the
/// example `convergence` runs any case at any speeds.
#[test]
fn default_discretisation_is_within_half_a_percent_on_the_example_lines() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cases");
    let jobs = [
        ("metro.toml", 60.0),
        ("metro.toml", 120.0),
        ("worn_wire.toml", 90.0),
        ("worn_wire.toml", 200.0),
    ];
    jobs.par_iter().for_each(|&(file, v)| {
        let tree = CaseTree::from_file(&dir.join(file)).unwrap();
        let default = tree.build().unwrap();
        let per = default.line.elements_per_span;
        let mut fine = tree.clone();
        fine.set_assignment(&format!(
            "simulation.time_step={:e}",
            default.time_step(v) / 10.0
        ))
        .unwrap();
        fine.set_assignment(&format!("line.elements_per_span={}", 4 * per))
            .unwrap();
        let (coarse, fine) = (
            simulation::run(&default, v).unwrap(),
            simulation::run(&fine.build().unwrap(), v).unwrap(),
        );
        let (c, f) = (&coarse.summary, &fine.summary);
        assert_eq!(c.pantographs.len(), f.pantographs.len());
        // With several pantographs `pantographs` lists each one (the first included).
        let pantographs: Vec<_> = if c.pantographs.is_empty() {
            vec![(&c.statistics, &f.statistics)]
        } else {
            c.pantographs
                .iter()
                .zip(&f.pantographs)
                .map(|(c, f)| (&c.statistics, &f.statistics))
                .collect()
        };
        for (k, (c, f)) in pantographs.into_iter().enumerate() {
            let sigma = f.std;
            for ((name, c), (_, f)) in forces(c).into_iter().zip(forces(f)) {
                eprintln!(
                    "{file} {v} km/h pantograph {}: {name} {c:.4} N, reference {f:.4} N ({:+.3} %)",
                    k + 1,
                    100.0 * (c - f) / f.abs()
                );
                assert!(
                    change(name, c, f, sigma) < 5e-3,
                    "{file} at {v} km/h, pantograph {}: {name} = {c} N, reference {f} N",
                    k + 1
                );
            }
        }
    });
}

/// `line.interior_deflection = "static"` (docs/model.md, "Inside an element") lets 1 m
/// elements (8 per 8 m span) converge: within 0.5 % of the fine reference (Δt/10, 32 elements
/// per span) at 40–250 km/h, where the interpolation alone is more than 1 % off at 40 km/h
/// (the rail between nodes seen too stiff, at an element-passing frequency in the band).
#[test]
fn static_interior_deflection_makes_one_metre_elements_converge_from_40_to_250_kmh() {
    let with = |interior: &str, time_step: f64, per: usize| {
        case(&[
            format!("simulation.time_step={time_step:e}"),
            format!("line.elements_per_span={per}"),
            format!("line.interior_deflection={interior}"),
        ])
    };
    let speeds = [40.0, 90.0, 150.0, 250.0];
    let worst: Vec<(f64, f64, f64)> = speeds
        .par_iter()
        .map(|&v| {
            let dt = case(&[]).time_step(v);
            let fine = summary(&with("static", dt / 10.0, 32), v);
            let sigma = fine.statistics.std;
            let worst = |interior: &str| {
                let coarse = summary(&with(interior, dt, 8), v);
                statistics(&coarse)
                    .into_iter()
                    .zip(statistics(&fine))
                    .map(|((name, c), (_, f))| change(name, c, f, sigma))
                    .fold(0.0, f64::max)
            };
            (v, worst("static"), worst("interpolated"))
        })
        .collect();
    eprintln!("(speed, worst change static, interpolated) with 8 elements per span: {worst:?}");
    for &(v, with_interior, without) in &worst {
        assert!(with_interior < 5e-3, "{v} km/h: {with_interior}");
        if v == 40.0 {
            assert!(without > 1e-2, "{v} km/h: interpolated only {without}");
        }
    }
}

#[test]
fn the_paper_discretisation_is_not_converged_at_90_kmh_and_the_check_says_so() {
    // The counter-example of issue 12: Δt = 1 ms, 8 elements per span at 90 km/h moves σ by
    // more than 0.5 % against the fine reference, so the test above can fail; and the
    // discretisation check's Richardson estimate is at least the true error of each statistic
    // (the reference is an independent, much finer computation).
    let v = 90.0;
    let paper = discretised(1e-3, 8);
    let fine = summary(&discretised(1e-4, 32), v);
    let check = simulation::check_discretisation(&paper, v).unwrap();
    assert_eq!((check.time_step_s, check.elements_per_span), (1e-3, 8));
    let sigma_error = relative(check.statistics[0].value, fine.statistics.std);
    assert!(sigma_error > 5e-3, "σ error only {sigma_error}");
    for (s, (name, f)) in check.statistics.iter().zip(statistics(&fine)) {
        let actual = (s.value - f).abs();
        eprintln!(
            "{name}: value {:.4}, reference {f:.4}: error {actual:.4} N, estimated {:.4} N",
            s.value, s.estimated_error
        );
        assert!(
            s.estimated_error >= actual,
            "{name}: estimated error {} N below the actual {actual} N",
            s.estimated_error
        );
        // And not so far above it that a converged run would be called unconverged
        // (measured 1.3–2.1 ×, docs/model.md).
        assert!(
            s.estimated_error <= 3.0 * actual,
            "{name}: estimated error {} N more than 3 × the actual {actual} N",
            s.estimated_error
        );
    }
    assert!(check.worst_error_pct() > 0.5);
    // Its sentence follows the numbers: at 90 km/h the time step moved the statistics more;
    // at 40 km/h the mesh, whose element-passing frequency (11.1 Hz) is inside the band.
    let advice = check.advice();
    eprintln!("{advice}");
    assert!(advice.contains("not converged") && advice.contains("from the time step"));
    let slow = simulation::check_discretisation(&paper, 40.0).unwrap();
    let advice = slow.advice();
    eprintln!("{advice}");
    assert!(advice.contains("from the mesh") && advice.contains("interior_deflection"));
}

#[test]
fn the_check_of_the_default_reports_a_converged_run() {
    let check = simulation::check_discretisation(&case(&[]), 150.0).unwrap();
    assert_eq!(check.time_step_s, 5e-4);
    assert_eq!(check.elements_per_span, 10);
    assert_eq!(check.statistics.len(), 4);
    assert!(check.worst_error_pct() < 0.5, "{check:?}");
    assert!(
        check.advice().starts_with("150 km/h: converged"),
        "{}",
        check.advice()
    );
    // The element-passing frequency is v / l_e: 150 km/h over 0.8 m elements.
    assert!((check.element_passing_frequency_hz - 150.0 / 3.6 / 0.8).abs() < 1e-9);
}

#[test]
fn auto_time_step_follows_its_rule_and_a_fixed_one_is_kept() {
    let auto = Case::reference();
    // 100 steps per period of the 20 Hz cut-off, unless 20 steps per element passage is finer.
    assert_eq!(auto.time_step(120.0), 1.0 / 2000.0);
    let l_e = auto.element_length();
    assert_eq!(auto.time_step(500.0), l_e / (20.0 * 500.0 / 3.6));
    let fixed = case(&["simulation.time_step=0.001".into()]);
    assert_eq!(fixed.time_step(120.0), 1e-3);
    let mut tree = CaseTree::reference();
    let err = tree
        .set_assignment("simulation.time_step=automatic")
        .and_then(|_| tree.build())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("simulation.time_step") && err.contains("auto"),
        "{err}"
    );
}
