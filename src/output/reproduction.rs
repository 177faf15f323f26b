//! The content of the reproduction report, from the stages' typed results. Every sentence that
//! compares or interprets is computed from the numbers of this reproduction, so that a report
//! of another case states what is true of that case.

use super::readable;
use super::report::Block;
use crate::pipeline::StageResults;
use crate::published;
use crate::simulation::Quantity;

fn fmt(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "–".into()
    }
}

fn label(v: f64) -> String {
    format!("{v}")
}

fn list(items: &[String]) -> String {
    match items.len() {
        0 => "none".into(),
        1 => items[0].clone(),
        n => format!("{} and {}", items[..n - 1].join(", "), items[n - 1]),
    }
}

/// A value of the case tree for the case table: numbers readable, arrays joined.
fn value(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Number(n) => n.as_f64().map_or(n.to_string(), readable),
        serde_json::Value::Array(a) => a.iter().map(value).collect::<Vec<_>>().join(", "),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => "–".into(),
        other => other.to_string(),
    }
}

/// The report's blocks.
pub fn blocks(r: &StageResults, case_hash: &str, case_source: &str, quick: bool) -> Vec<Block> {
    let mut b = Vec::new();
    let summary = &r.summary;
    let case = &summary.case;
    b.push(Block::Paragraph(format!(
        "rocs {} reproduces the study of Chen, Song, Lu & Duan, Sensitivity Analysis and Optimisation of Key \
         Parameters for Railway Rigid Overhead System and Pantograph, Sustainability 2023, 15, 6803, on the case \
         `{}` from {case_source} (hash {case_hash}). {}Values the paper does not print are assumptions of the \
         reference case (docs/model.md); rocs's numbers are therefore not expected to equal the paper's, and \
         differences are shown.",
        env!("CARGO_PKG_VERSION"),
        summary.case_name,
        if quick { "This is a --quick run: the sample sizes are small and the Sobol indices are not converged. " } else { "" }
    )));
    let rows = crate::pipeline::STAGES
        .iter()
        .filter_map(|name| {
            r.stages.get(*name).map(|m| {
                vec![
                    name.to_string(),
                    fmt(m.wall_s, 1),
                    format!("rocs {}", m.command),
                ]
            })
        })
        .collect();
    b.push(Block::Table(
        vec!["stage".into(), "wall time [s]".into(), "command".into()],
        rows,
    ));
    b.push(Block::Paragraph(format!(
        "Sobol sample: N = {} base samples, {} runs per speed, unscrambled Sobol sequence, bootstrap seed 0; \
         optimisation seed 0.",
        r.sobol.base_samples, r.sobol.runs_per_speed
    )));

    // Table 1.
    b.push(Block::Heading(1, "The case (the paper's Table 1)".into()));
    let g = |section: &str, key: &str| value(&case[section][key]);
    let pan = &case["pantograph"];
    b.push(Block::Table(
        vec!["quantity".into(), "value".into()],
        vec![
            vec![
                "span length [m] × spans, elements per span (inside an element)".into(),
                format!(
                    "{} × {}, {} ({})",
                    g("line", "span_length"),
                    g("line", "n_spans"),
                    g("line", "elements_per_span"),
                    g("line", "interior_deflection")
                ),
            ],
            vec!["axial rigidity EA [N]".into(), g("rail", "axial_stiffness")],
            vec![
                "bending rigidity EI [N m²]".into(),
                g("rail", "bending_stiffness"),
            ],
            vec![
                "shear rigidity κGA [N]".into(),
                g("rail", "shear_stiffness"),
            ],
            vec![
                "mass per length ρA [kg/m]".into(),
                g("rail", "mass_per_length"),
            ],
            vec![
                "support".into(),
                format!(
                    "{} (E {}, r {}, h {}, ρ {})",
                    g("supports", "model"),
                    g("supports", "elastic_modulus"),
                    g("supports", "radius"),
                    g("supports", "height"),
                    g("supports", "density")
                ),
            ],
            vec![
                "Rayleigh α [1/s], β [s]".into(),
                format!("{}, {}", g("damping", "alpha"), g("damping", "beta")),
            ],
            vec![
                "pantograph masses m1, m2, m3 [kg]".into(),
                value(&pan["masses"]),
            ],
            vec![
                "pantograph stiffnesses k1, k2, k3 [N/m]".into(),
                value(&pan["stiffnesses"]),
            ],
            vec![
                "pantograph dampings c1, c2, c3 [N s/m]".into(),
                value(&pan["dampings"]),
            ],
            vec![
                "static force F0 [N], contact stiffness [N/m]".into(),
                format!(
                    "{}, {}",
                    value(&pan["static_force"]),
                    g("contact", "stiffness")
                ),
            ],
            vec![
                "time step [s], filter [Hz]".into(),
                format!(
                    "{}, {}",
                    g("simulation", "time_step"),
                    g("evaluation", "filter_cutoff")
                ),
            ],
        ],
    ));
    nominal_section(&mut b, &r.summary);
    modal_section(&mut b, r);
    sobol_section(&mut b, r, quick);
    sweep_section(&mut b, r);
    optimum_section(&mut b, r);
    b
}

fn paper_index(v: f64) -> Option<usize> {
    published::SPEEDS_KMH.iter().position(|&x| x == v)
}

fn nominal_section(b: &mut Vec<Block>, summary: &crate::simulation::Summary) {
    let speeds = &summary.speeds;
    b.push(Block::Heading(
        1,
        format!(
            "Contact force at {} km/h (Figures 4 and 5)",
            list(
                &speeds
                    .iter()
                    .map(|s| label(s.speed_kmh))
                    .collect::<Vec<_>>()
            )
        ),
    ));
    b.push(Block::Figure(
        "../simulate/contact_force.svg".into(),
        "Figure 4: filtered contact force in the evaluation window".into(),
    ));
    b.push(Block::Figure(
        "../simulate/statistics.svg".into(),
        "Figure 5: maximum, minimum and standard deviation".into(),
    ));
    for s in speeds {
        let v = label(s.speed_kmh);
        b.push(Block::Figure(
            format!("../simulate/spectrum_{v}.svg"),
            format!("Welch PSD of the contact force at {v} km/h, v/L and harmonics marked"),
        ));
        b.push(Block::Figure(
            format!("../simulate/histogram_{v}.svg"),
            format!(
                "Distribution of the filtered contact force at {v} km/h beside the normal density"
            ),
        ));
    }
    let mut rows = Vec::new();
    for s in speeds {
        let f = &s.statistics;
        let p = paper_index(s.speed_kmh);
        let paper = |a: &[f64; 3]| p.map_or(f64::NAN, |i| a[i]);
        rows.push(vec![
            label(s.speed_kmh),
            fmt(f.mean, 1),
            fmt(f.std, 2),
            fmt(paper(&published::NOMINAL_STD_N), 2),
            p.map_or("–".into(), |_| {
                format!(
                    "{:+.0} %",
                    100.0 * (f.std / paper(&published::NOMINAL_STD_N) - 1.0)
                )
            }),
            fmt(f.max, 1),
            fmt(paper(&published::NOMINAL_MAX_N), 1),
            fmt(f.min, 1),
            fmt(paper(&published::NOMINAL_MIN_N), 1),
            fmt(f.contact_loss_pct, 2),
        ]);
    }
    b.push(Block::Table(
        [
            "speed [km/h]",
            "mean [N]",
            "σ [N]",
            "paper σ",
            "σ difference",
            "max [N]",
            "paper max",
            "min [N]",
            "paper min",
            "contact loss [%]",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    ));
    // What the numbers say, computed.
    let mut sorted: Vec<_> = speeds.iter().collect();
    sorted.sort_by(|a, b| a.speed_kmh.total_cmp(&b.speed_kmh));
    let rising = sorted
        .windows(2)
        .all(|w| w[1].statistics.std > w[0].statistics.std);
    let mut text = if sorted.len() < 2 {
        "Only one speed was simulated.".to_string()
    } else if rising {
        format!(
            "In rocs σ rises with speed, from {:.2} N at {} km/h to {:.2} N at {} km/h.",
            sorted[0].statistics.std,
            label(sorted[0].speed_kmh),
            sorted[sorted.len() - 1].statistics.std,
            label(sorted[sorted.len() - 1].speed_kmh)
        )
    } else {
        format!(
            "In rocs σ does not rise steadily with speed: {}.",
            sorted
                .iter()
                .map(|s| format!("{:.2} N at {} km/h", s.statistics.std, label(s.speed_kmh)))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    // (σ ratio, max difference, min difference, mean, paper's midpoint) per paper speed.
    type Compared = (f64, f64, f64, f64, f64);
    let compared: Vec<Compared> = speeds
        .iter()
        .filter_map(|s| {
            paper_index(s.speed_kmh).map(|i| {
                (
                    s.statistics.std / published::NOMINAL_STD_N[i],
                    s.statistics.max - published::NOMINAL_MAX_N[i],
                    s.statistics.min - published::NOMINAL_MIN_N[i],
                    s.statistics.mean,
                    0.5 * (published::NOMINAL_MAX_N[i] + published::NOMINAL_MIN_N[i]),
                )
            })
        })
        .collect();
    if !compared.is_empty() {
        let range = |f: &dyn Fn(&Compared) -> f64| {
            let v: Vec<f64> = compared.iter().map(f).collect();
            (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let (r_lo, r_hi) = range(&|c| c.0);
        let (max_lo, max_hi) = range(&|c| c.1);
        let (min_lo, min_hi) = range(&|c| c.2);
        let (mean_lo, mean_hi) = range(&|c| c.3);
        let (mid_lo, mid_hi) = range(&|c| c.4);
        text.push_str(&format!(
            " At the paper's speeds rocs's σ is {:.0}–{:.0} % of the paper's; its maxima differ from the paper's by \
             {max_lo:+.1} to {max_hi:+.1} N and its minima by {min_lo:+.1} to {min_hi:+.1} N. rocs's mean force is \
             {mean_lo:.1}–{mean_hi:.1} N; the paper prints no mean, and the midpoints of its extremes are \
             {mid_lo:.1}–{mid_hi:.1} N.",
            100.0 * r_lo,
            100.0 * r_hi
        ));
    }
    b.push(Block::Paragraph(text));
}

fn modal_section(b: &mut Vec<Block>, r: &StageResults) {
    let m = &r.modes;
    b.push(Block::Heading(1, "The modal view".into()));
    let p0 = m.span_periodic.first().copied();
    let rows = m
        .speeds
        .iter()
        .map(|s| {
            vec![
                label(s.speed_kmh),
                fmt(s.span_passing, 3),
                fmt(2.0 * s.span_passing, 3),
                p0.map_or("–".into(), |p| fmt(s.span_passing / p, 2)),
            ]
        })
        .collect();
    b.push(Block::Table(
        [
            "speed [km/h]",
            "v/L [Hz]",
            "2v/L [Hz]",
            "v/L ÷ first span-periodic mode",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    ));
    let (Some(p0), Some((n, lo, hi))) = (p0, m.first_band()) else {
        return;
    };
    let v1 = p0 * m.span_length * 3.6;
    let mut text = format!(
        "The rail on its supports has a first band of {n} bending modes from {lo:.2} to {hi:.2} Hz. Passing a \
         support every L/v seconds, the pantograph excites the rail at v/L and its harmonics; v/L equals the \
         span-periodic mode (every span moving alike, {p0:.2} Hz) at {v1:.0} km/h, and 2v/L equals it at {:.0} km/h. \
         Pantograph frequencies in contact: {}.",
        v1 / 2.0,
        m.pantograph_in_contact
            .iter()
            .map(|f| format!("{f:.2} Hz"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // What the simulations say about it: is σ largest at the simulated speed nearest v1?
    let speeds = &r.summary.speeds;
    if speeds.len() >= 2 {
        let nearest = speeds
            .iter()
            .min_by(|a, b| {
                (a.speed_kmh - v1)
                    .abs()
                    .total_cmp(&(b.speed_kmh - v1).abs())
            })
            .expect("speeds");
        let largest = speeds
            .iter()
            .max_by(|a, b| a.statistics.std.total_cmp(&b.statistics.std))
            .expect("speeds");
        text.push_str(&format!(
            " Of the simulated speeds, {} km/h is nearest that coincidence, and σ is {} there ({:.2} N; largest {:.2} N at {} km/h).",
            label(nearest.speed_kmh),
            if nearest.speed_kmh == largest.speed_kmh { "largest" } else { "not largest" },
            nearest.statistics.std,
            largest.statistics.std,
            label(largest.speed_kmh)
        ));
    }
    b.push(Block::Paragraph(text));
}

fn sobol_section(b: &mut Vec<Block>, r: &StageResults, quick: bool) {
    let s = &r.sobol;
    b.push(Block::Heading(1, "Sobol sensitivity (Figure 6)".into()));
    let params = s.names();
    for res in &s.results {
        b.push(Block::Figure(
            format!(
                "../sensitivity/sobol_{}_{}.svg",
                res.output.column(),
                label(res.speed_kmh)
            ),
            format!(
                "Figure 6 at {} km/h: first-order and total Sobol indices of {} with 95 % intervals",
                label(res.speed_kmh),
                res.output.label()
            ),
        ));
    }
    let mut header = vec!["parameter".to_string()];
    for res in &s.results {
        header.push(format!("S1 {} km/h", label(res.speed_kmh)));
        header.push(format!("ST {} km/h", label(res.speed_kmh)));
    }
    let rows = params
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut row = vec![p.clone()];
            for res in &s.results {
                row.push(fmt(res.indices.s1[k], 3));
                row.push(fmt(res.indices.st[k], 3));
            }
            row
        })
        .collect();
    b.push(Block::Table(header, rows));
    let paper_five: Vec<usize> = s
        .parameters
        .iter()
        .enumerate()
        .filter(|(_, p)| published::TABLE2_PATHS.contains(&p.path.as_str()))
        .map(|(k, _)| k)
        .collect();
    let mut reading = Vec::new();
    for res in s.results.iter().filter(|x| x.output == Quantity::Std) {
        let ix = &res.indices;
        let mut by_s1: Vec<usize> = (0..params.len()).collect();
        by_s1.sort_by(|&a, &c| ix.s1[c].total_cmp(&ix.s1[a]));
        let mut by_st: Vec<usize> = (0..params.len()).collect();
        by_st.sort_by(|&a, &c| ix.st[c].total_cmp(&ix.st[a]));
        let top_st: Vec<usize> = by_st.iter().take(paper_five.len()).copied().collect();
        let shared = paper_five.iter().filter(|k| top_st.contains(k)).count();
        reading.push(format!(
            "at {} km/h the largest first-order indices are {}; {} of the paper's {} dominant parameters are among rocs's {} largest total indices",
            label(res.speed_kmh),
            by_s1
                .iter()
                .take(3)
                .map(|&k| format!("{} ({:.2})", params[k], ix.s1[k]))
                .collect::<Vec<_>>()
                .join(", "),
            shared,
            paper_five.len(),
            paper_five.len()
        ));
    }
    let negligible: Vec<String> = (0..params.len())
        .filter(|&k| s.results.iter().all(|res| res.indices.st[k].abs() < 0.01))
        .map(|k| params[k].clone())
        .collect();
    b.push(Block::Paragraph(format!(
        "In rocs, {}. The paper finds Lsp, EI, ρA, m1 and m2 dominant. Parameters with a total index below 0.01 at \
         every speed (negligible here): {}.{}",
        if reading.is_empty() { "σ was not analysed".to_string() } else { reading.join("; ") },
        list(&negligible),
        if quick { " With --quick's small N the intervals are wide; run without --quick for converged indices." } else { "" }
    )));
    b.push(Block::Links(vec![
        ("indices.csv".into(), "../sensitivity/indices.csv".into()),
        (
            "convergence.csv (indices against N)".into(),
            "../sensitivity/convergence.csv".into(),
        ),
        (
            "sample.csv and outputs_<speed>.csv (SALib layout)".into(),
            "../sensitivity/sample.csv".into(),
        ),
    ]));
}

fn sweep_section(b: &mut Vec<Block>, r: &StageResults) {
    let s = &r.sweep;
    b.push(Block::Heading(
        1,
        "One parameter at a time (Figure 7)".into(),
    ));
    b.push(Block::Figure(
        "../sweep/sweep.svg".into(),
        "Figure 7: σ against the change of each parameter, a panel per speed".into(),
    ));
    let (mut lowers, mut raises, mut mixed) = (Vec::new(), Vec::new(), Vec::new());
    for p in &s.parameters {
        let rises: Vec<f64> = s
            .speeds_kmh
            .iter()
            .filter_map(|&v| s.curve(&p.name, v, Quantity::Std).rise())
            .collect();
        if rises.is_empty() {
            continue;
        }
        let scale = 0.01
            * s.points
                .iter()
                .filter_map(|x| x.summary.as_ref().map(|s| s.statistics.std))
                .fold(0.0, f64::max);
        if rises.iter().all(|&d| d < -scale) {
            lowers.push(p.name.clone());
        } else if rises.iter().all(|&d| d > scale) {
            raises.push(p.name.clone());
        } else {
            mixed.push(p.name.clone());
        }
    }
    let worst: Vec<String> = s
        .parameters
        .iter()
        .filter(|p| p.path == "line.span_length")
        .flat_map(|p| {
            s.speeds_kmh.iter().filter_map(move |&v| {
                s.curve(&p.name, v, Quantity::Std)
                    .worst()
                    .map(|w| format!("{:+.0} % at {} km/h", w.0, label(v)))
            })
        })
        .collect();
    b.push(Block::Paragraph(format!(
        "In rocs, raising the parameter from its lower to its upper bound lowers σ at every speed for {}, raises it \
         at every speed for {}, and changes it little or in different directions at different speeds for {}.{} \
         The paper reports the worst span length at −5 % at 90 km/h and at +20 % at 120 and 150 km/h.",
        list(&lowers),
        list(&raises),
        list(&mixed),
        if worst.is_empty() {
            String::new()
        } else {
            format!(" σ is largest for the span length at {}.", worst.join(", "))
        }
    )));
    b.push(Block::Links(vec![(
        "sweep.csv".into(),
        "../sweep/sweep.csv".into(),
    )]));
}

fn optimum_section(b: &mut Vec<Block>, r: &StageResults) {
    let o = &r.optimum;
    b.push(Block::Heading(
        1,
        "Optimisation (Table 2, Figures 8–11)".into(),
    ));
    let mut header = vec!["target".to_string(), "design".into(), "simulations".into()];
    header.extend(o.variables.iter().map(|p| p.name.clone()));
    header.extend(["σ [N]", "max [N]", "min [N]", "σ change"].map(String::from));
    let at = |target: &str| {
        o.speeds_kmh
            .iter()
            .position(|v| target.starts_with(&format!("{} km/h", label(*v))))
            .unwrap_or(0)
    };
    let nominal_std = |target: &str| {
        o.designs
            .iter()
            .find(|x| x.target == target && x.design == "nominal")
            .map_or(f64::NAN, |x| x.summaries[at(target)].statistics.std)
    };
    let mut rows = Vec::new();
    for d in &o.designs {
        let s = &d.summaries[at(&d.target)].statistics;
        let mut row = vec![
            d.target.clone(),
            d.design.clone(),
            d.evaluations.to_string(),
        ];
        row.extend(d.values.iter().map(|x| readable(*x)));
        row.push(fmt(s.std, 2));
        row.push(fmt(s.max, 1));
        row.push(fmt(s.min, 1));
        row.push(format!(
            "{:+.1} %",
            100.0 * (s.std / nominal_std(&d.target) - 1.0)
        ));
        rows.push(row);
    }
    b.push(Block::Table(header, rows));
    let paper_rows: Vec<String> = o
        .designs
        .iter()
        .filter(|d| d.design == "paper Table 2")
        .map(|d| {
            format!(
                "{:+.1} % at {}",
                100.0 * (d.summaries[at(&d.target)].statistics.std / nominal_std(&d.target) - 1.0),
                d.target
            )
        })
        .collect();
    let sign = if o.objective.maximised() { -1.0 } else { 1.0 };
    let mut targets: Vec<&str> = Vec::new();
    for d in &o.designs {
        if !targets.contains(&d.target.as_str()) {
            targets.push(&d.target);
        }
    }
    let corners: Vec<String> = targets
        .iter()
        .filter_map(|t| {
            o.designs
                .iter()
                .filter(|d| d.target == *t && d.design.starts_with("rocs"))
                .min_by(|a, b| (sign * a.objective).total_cmp(&(sign * b.objective)))
        })
        .map(|best| {
            let on_bound = o
                .variables
                .iter()
                .zip(&best.values)
                .filter(|(p, x)| {
                    let tol = 0.01 * (p.upper - p.lower);
                    (**x - p.lower).abs() <= tol || (p.upper - **x).abs() <= tol
                })
                .count();
            format!(
                "{} of {} variables within 1 % of a bound at {}",
                on_bound,
                o.variables.len(),
                best.target
            )
        })
        .collect();
    let best_rows: Vec<String> = o
        .designs
        .iter()
        .filter(|d| d.design.starts_with("rocs"))
        .map(|d| {
            format!(
                "{} {:+.1} % at {}",
                d.design,
                100.0 * (d.summaries[at(&d.target)].statistics.std / nominal_std(&d.target) - 1.0),
                d.target
            )
        })
        .collect();
    b.push(Block::Paragraph(format!(
        "The paper reports σ reductions of {:.2} %, {:.2} % and {:.2} % at 90, 120 and 150 km/h. In rocs the \
         paper's Table 2 points change σ by {}; rocs's optimisers change it by {}.{} Every row is a simulation; \
         none is a surrogate prediction.",
        published::OPTIMUM_STD_REDUCTION_PCT[0],
        published::OPTIMUM_STD_REDUCTION_PCT[1],
        published::OPTIMUM_STD_REDUCTION_PCT[2],
        if paper_rows.is_empty() { "nothing (not comparable: other variables or speeds)".to_string() } else { paper_rows.join(", ") },
        list(&best_rows),
        if corners.is_empty() { String::new() } else { format!(" The best designs have {}.", corners.join("; ")) }
    )));
    b.push(Block::Figure(
        "../optimize/optimum_std.svg".into(),
        "Figure 8: σ of the nominal and optimised designs".into(),
    ));
    b.push(Block::Figure(
        "../optimize/optimised_histories.svg".into(),
        "Figures 9 and 10: contact force, original and optimised".into(),
    ));
    b.push(Block::Figure(
        "../optimize/cross_speed.svg".into(),
        "Figure 11: the optimum of the highest speed at the lower speeds".into(),
    ));
    b.push(Block::Links(vec![
        ("optimum.csv".into(), "../optimize/optimum.csv".into()),
        (
            "optimum.json (with every iteration)".into(),
            "../optimize/optimum.json".into(),
        ),
        (
            "summary.json of the nominal runs".into(),
            "../simulate/summary.json".into(),
        ),
        ("modes.json".into(), "../modes/modes.json".into()),
    ]));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::Summary;

    fn summary(stds: &[(f64, f64)]) -> Summary {
        serde_json::from_value(serde_json::json!({
            "rocs_version": "0",
            "case_name": "other",
            "evaluation_window_m": [0.0, 1.0],
            "case": {},
            "speeds": stds.iter().map(|(v, s)| serde_json::json!({
                "speed_kmh": v, "mean_N": 100.0, "std_N": s, "max_N": 130.0, "min_N": 70.0,
                "stat_max_N": 100.0 + 3.0 * s, "stat_min_N": 100.0 - 3.0 * s,
                "contact_loss_pct": 0.0, "samples": 10, "max_support_uplift_m": null,
                "time_steps": 10
            })).collect::<Vec<_>>(),
        }))
        .unwrap()
    }

    fn text(blocks: &[Block]) -> String {
        blocks
            .iter()
            .filter_map(|b| match b {
                Block::Paragraph(p) => Some(p.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn the_report_of_another_case_states_what_is_true_of_it() {
        // A case whose σ falls with speed: the report must not say that it rises.
        let mut b = Vec::new();
        nominal_section(&mut b, &summary(&[(90.0, 9.0), (120.0, 6.0), (150.0, 3.0)]));
        let t = text(&b);
        assert!(t.contains("does not rise steadily"), "{t}");
        assert!(!t.contains("σ rises with speed"), "{t}");
        // σ is 9/7.65 = 118 % .. 3/32.45 = 9 % of the paper's.
        assert!(t.contains("9–118 % of the paper's"), "{t}");
        let mut b = Vec::new();
        nominal_section(&mut b, &summary(&[(90.0, 3.0), (120.0, 6.0), (150.0, 9.0)]));
        assert!(
            text(&b).contains("σ rises with speed, from 3.00 N at 90 km/h to 9.00 N at 150 km/h")
        );
    }
}
