//! The files of an optimisation campaign: optimum.csv|json (the paper's Table 2),
//! `iterations_<target>_<method>.csv`, and the figures of Figs. 8–11.

use super::plot::{self, BarFigure, BarGroup, LineFigure, Panel, Series};
use super::table::Table;
use super::{readable, remove_stale, speed_label, write_json, write_records_csv, OutputError};
use crate::simulation::Quantity;
use crate::study::campaign::{MethodLog, OptimisationResult, VerifiedDesign};
use std::path::{Path, PathBuf};

fn file_label(target: &str) -> String {
    target.replace(" km/h", "").replace(" + ", "+")
}

fn sign(q: Quantity) -> f64 {
    if q.maximised() {
        -1.0
    } else {
        1.0
    }
}

/// Writes every file of the campaign into `dir`, and removes the campaign files of an earlier
/// run (other targets or methods) that this run did not write.
pub fn write(dir: &Path, result: &OptimisationResult) -> Result<(), OutputError> {
    let mut written: Vec<PathBuf> = Vec::new();
    let s = sign(result.objective);
    for log in &result.optimisers {
        for m in &log.optimisers {
            let (method, header, rows): (&str, &[&str], Vec<Vec<String>>) = match m {
                MethodLog::NnGa { iterations } => (
                    ITERATION_LOGS[0],
                    &[
                        "iteration",
                        "evaluations",
                        "training_samples",
                        "cv_r2",
                        "cv_rmse",
                        "effective_parameters",
                        "trust_region",
                        "candidate",
                        "role",
                        "predicted",
                        "spread",
                        "simulated",
                        "best_so_far",
                    ],
                    iterations
                        .iter()
                        .flat_map(|it| {
                            it.candidates.iter().enumerate().map(move |(k, c)| {
                                vec![
                                    it.iteration.to_string(),
                                    it.evaluations.to_string(),
                                    it.surrogate.samples.to_string(),
                                    it.surrogate.cv_r2.map_or(String::new(), |r| r.to_string()),
                                    it.surrogate.cv_rmse.to_string(),
                                    it.surrogate.effective_parameters.to_string(),
                                    it.trust.to_string(),
                                    (k + 1).to_string(),
                                    serde_json::to_value(c.role)
                                        .ok()
                                        .and_then(|v| v.as_str().map(str::to_string))
                                        .unwrap_or_default(),
                                    (s * c.predicted).to_string(),
                                    c.spread.to_string(),
                                    c.simulated.map_or(String::new(), |v| (s * v).to_string()),
                                    (s * it.best_so_far).to_string(),
                                ]
                            })
                        })
                        .collect(),
                ),
                MethodLog::Ego { iterations } => (
                    ITERATION_LOGS[1],
                    &["iteration", "simulated", "best_so_far"],
                    iterations
                        .iter()
                        .map(|it| {
                            vec![
                                it.iteration.to_string(),
                                it.simulated.map_or(String::new(), |v| (s * v).to_string()),
                                (s * it.best_so_far).to_string(),
                            ]
                        })
                        .collect(),
                ),
                MethodLog::Direct { history } => (
                    ITERATION_LOGS[2],
                    &[
                        "generation",
                        "evaluations",
                        "best",
                        "mean",
                        "best_so_far",
                        "sigma",
                    ],
                    history
                        .iter()
                        .map(|g| {
                            vec![
                                g.generation.to_string(),
                                g.evaluations.to_string(),
                                (s * g.best).to_string(),
                                (s * g.mean).to_string(),
                                (s * g.best_so_far).to_string(),
                                g.sigma.map_or(String::new(), |x| x.to_string()),
                            ]
                        })
                        .collect(),
                ),
            };
            let path = dir.join(format!(
                "iterations_{}_{method}.csv",
                file_label(&log.target)
            ));
            let header: Vec<String> = header.iter().map(|h| h.to_string()).collect();
            write_records_csv(&path, &header, &rows)?;
            written.push(path);
        }
    }
    let mut header = vec![
        "target".to_string(),
        "design".into(),
        "evaluations".into(),
        format!("objective_{}", result.objective.column()),
    ];
    header.extend(result.variables.iter().map(|p| p.path.clone()));
    for v in &result.speeds_kmh {
        for q in [Quantity::Std, Quantity::Max, Quantity::Min] {
            header.push(format!("{}_at_{}kmh", q.column(), speed_label(*v)));
        }
    }
    let rows: Vec<Vec<String>> = result
        .designs
        .iter()
        .map(|r| {
            let mut row = vec![
                r.target.clone(),
                r.design.clone(),
                r.evaluations.to_string(),
                r.objective.to_string(),
            ];
            row.extend(r.values.iter().map(|v| v.to_string()));
            for s in &r.summaries {
                for q in [Quantity::Std, Quantity::Max, Quantity::Min] {
                    row.push(q.of(s).to_string());
                }
            }
            row
        })
        .collect();
    written.push(dir.join("optimum.csv"));
    write_records_csv(&dir.join("optimum.csv"), &header, &rows)?;
    // Simulations to come within 1 % of the best value, per target, method and seed.
    let mut cost_rows = Vec::new();
    for log in &result.optimisers {
        let c = &log.comparison;
        let per = log.target.matches(" km/h").count().max(1);
        for summary in &c.summaries {
            for (k, seed) in c.seeds.iter().enumerate() {
                cost_rows.push(vec![
                    log.target.clone(),
                    summary.method.name().to_string(),
                    seed.to_string(),
                    (s * summary.best[k]).to_string(),
                    (s * c.level).to_string(),
                    summary.evaluations_to_within[k]
                        .map_or(String::new(), |n| (n * per).to_string()),
                ]);
            }
        }
    }
    let cost_path = dir.join("comparison.csv");
    write_records_csv(
        &cost_path,
        &[
            "target".to_string(),
            "method".into(),
            "seed".into(),
            format!("best_{}", result.objective.column()),
            format!("level_within_1pct_{}", result.objective.column()),
            "simulations_to_level".into(),
        ],
        &cost_rows,
    )?;
    written.push(cost_path);
    written.push(dir.join("optimum.json"));
    write_json(&dir.join("optimum.json"), result)?;
    written.extend(write_figures(dir, result)?);
    let owned = |n: &str| {
        is_iterations_file(n)
            || n == "comparison.csv"
            || [
                "cross_speed",
                "optimised_histories",
                "optimum_std",
                "convergence",
                "parity",
            ]
            .iter()
            .any(|stem| {
                n.strip_prefix(stem)
                    .is_some_and(|e| e == ".svg" || e == ".png")
            })
    };
    remove_stale(dir, owned, &written)?;
    Ok(())
}

/// The `<method>` of the iteration logs [`write()`] writes, one per kind of [`MethodLog`].
const ITERATION_LOGS: [&str; 3] = ["nn-ga", "ego", "direct"];

/// Whether `name` is `iterations_<target>_<method>.csv` as [`write()`] names it: the target's
/// speed labels joined by `+`, a method's name. A user's `iterations_notes.csv` is not.
fn is_iterations_file(name: &str) -> bool {
    let Some(rest) = name
        .strip_prefix("iterations_")
        .and_then(|r| r.strip_suffix(".csv"))
    else {
        return false;
    };
    ITERATION_LOGS.iter().any(|m| {
        rest.strip_suffix(m)
            .and_then(|r| r.strip_suffix('_'))
            .is_some_and(|target| {
                target
                    .split('+')
                    .all(|label| super::is_speed_file(label, "", &[""]))
            })
    })
}

/// The printed table: per target and design, the simulations, the target's objective and its
/// change from the nominal design, and σ, max, min at each speed of the target.
pub fn table(result: &OptimisationResult) -> Table {
    let q = result.objective;
    let n_speeds = result
        .best
        .iter()
        .map(|b| b.target.len())
        .max()
        .unwrap_or(1);
    let mut header = vec![
        "target".to_string(),
        "design".into(),
        "simulations".into(),
        format!("objective {}", q.label()),
        "Δ objective [%]".into(),
    ];
    let joint = n_speeds > 1;
    for v in result
        .speeds_kmh
        .iter()
        .take(if joint { n_speeds } else { 1 })
    {
        let at = if joint {
            format!(" {}", speed_label(*v))
        } else {
            String::new()
        };
        header.extend([
            format!("σ{at} [N]"),
            format!("max{at} [N]"),
            format!("min{at} [N]"),
        ]);
    }
    let refs: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new(&refs);
    for d in &result.designs {
        let nominal = result
            .designs
            .iter()
            .find(|x| x.target == d.target && x.design == "nominal")
            .map_or(f64::NAN, |x| x.objective);
        let mut row = vec![
            d.target.clone(),
            d.design.clone(),
            if d.evaluations > 0 {
                d.evaluations.to_string()
            } else {
                "-".into()
            },
            format!("{:.3}", d.objective),
            format!("{:+.1}", 100.0 * (d.objective / nominal - 1.0)),
        ];
        for s in d
            .summaries
            .iter()
            .zip(&result.speeds_kmh)
            .filter(|(_, v)| d.target.contains(&format!("{} km/h", speed_label(**v))))
            .map(|(s, _)| s)
        {
            let f = &s.statistics;
            row.extend([
                format!("{:.2}", f.std),
                format!("{:.2}", f.max),
                format!("{:.2}", f.min),
            ]);
        }
        t.push(row);
    }
    t
}

/// Lines naming each target's best design and its variables.
pub fn optimum_lines(result: &OptimisationResult) -> Vec<String> {
    result
        .best
        .iter()
        .map(|b| {
            let values = result
                .variables
                .iter()
                .zip(&b.optimum.x)
                .map(|(p, x)| format!("{} = {}", p.name, readable(*x)))
                .collect::<Vec<_>>()
                .join(", ");
            format!(
                "optimum for {} ({}): {values}",
                crate::study::campaign::target_label(&b.target),
                b.optimum.label
            )
        })
        .collect()
}

/// Lines of Fig. 11 in numbers: the optimum of the highest single-speed target at the others.
pub fn cross_speed_lines(result: &OptimisationResult) -> Vec<String> {
    let Some(top) = result.highest_single_speed() else {
        return Vec::new();
    };
    let top_speed = top.target[0].0;
    result
        .speeds_kmh
        .iter()
        .enumerate()
        .filter(|(_, v)| **v != top_speed)
        .map(|(i, &v)| {
            let (a, b) = (
                &top.nominal.runs[i].summary.statistics,
                &top.optimum.runs[i].summary.statistics,
            );
            format!(
                "cross-speed: the {} km/h optimum at {} km/h: σ {:.2} → {:.2} N ({:+.1} %), max {:.1} → {:.1} N, min {:.1} → {:.1} N",
                speed_label(top_speed), speed_label(v), a.std, b.std, 100.0 * (b.std / a.std - 1.0), a.max, b.max, a.min, b.min
            )
        })
        .collect()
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

fn history_panel(
    title: String,
    speed_index: usize,
    a: &VerifiedDesign,
    b: &VerifiedDesign,
) -> Panel {
    Panel {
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
    }
}

fn write_figures(dir: &Path, result: &OptimisationResult) -> Result<Vec<PathBuf>, OutputError> {
    let speeds = &result.speeds_kmh;
    let mut written = Vec::new();
    // Convergence of the optimisers (issue 13) and the NN-GA's parity plot.
    let sgn = sign(result.objective);
    let comparisons: Vec<(String, &crate::study::optimise::Comparison)> = result
        .optimisers
        .iter()
        .map(|l| (l.target.clone(), &l.comparison))
        .collect();
    let per: Vec<usize> = result
        .optimisers
        .iter()
        .map(|l| l.target.matches(" km/h").count().max(1))
        .collect();
    let y_label = format!("best simulated {}", result.objective.label());
    let conv = super::comparison::convergence_figure(&comparisons, &y_label, sgn, &per);
    let n = conv.panels.len() as u32;
    written.extend(plot::write_line_figure(
        &conv,
        &dir.join("convergence"),
        1200,
        (340 * n).max(400),
    )?);
    if let Some(parity) =
        super::comparison::parity_figure(&comparisons, result.objective.label(), sgn)
    {
        let n = parity.0.panels.len() as u32;
        written.extend(plot::write_scatter_figure(
            &parity,
            &dir.join("parity"),
            900,
            (600 * n).max(600),
        )?);
    }
    // Fig. 8: σ of each design at each speed of its target.
    let designs = first_seen(result.designs.iter().map(|r| r.design.clone()));
    let targets = first_seen(result.designs.iter().map(|r| r.target.clone()));
    let mut groups = Vec::new();
    for t in &targets {
        let at: Vec<usize> = (0..speeds.len())
            .filter(|&i| t.contains(&format!("{} km/h", speed_label(speeds[i]))))
            .collect();
        for &i in &at {
            groups.push(BarGroup {
                label: if at.len() > 1 {
                    format!("{} km/h (joint design)", speed_label(speeds[i]))
                } else {
                    t.clone()
                },
                values: designs
                    .iter()
                    .map(|d| {
                        result
                            .designs
                            .iter()
                            .find(|r| &r.target == t && &r.design == d)
                            .map_or(0.0, |r| r.summaries[i].statistics.std)
                    })
                    .collect(),
                errors: None,
            });
        }
    }
    written.extend(plot::write_bar_figure(
        &BarFigure {
            title: "Contact force σ: nominal and optimised designs".into(),
            x_label: "speed (target)".into(),
            y_label: "σ [N]".into(),
            series_names: designs,
            groups,
        },
        &dir.join("optimum_std"),
        1200,
        600,
    )?);
    // Figs. 9–10: histories, nominal against the best optimum, at each speed of each target.
    let panels: Vec<Panel> = result
        .best
        .iter()
        .flat_map(|b| {
            b.target.iter().map(move |(v, _)| {
                let i = speeds.iter().position(|s| s == v).unwrap_or(0);
                history_panel(
                    format!("{} km/h", speed_label(speeds[i])),
                    i,
                    &b.nominal,
                    &b.optimum,
                )
            })
        })
        .collect();
    let n = panels.len().max(1) as u32;
    written.extend(plot::write_line_figure(
        &LineFigure {
            title: "Contact force, original and optimised".into(),
            panels,
        },
        &dir.join("optimised_histories"),
        1200,
        380 * n,
    )?);
    // Fig. 11: the optimum of the highest speed at the other speeds.
    if let Some(highest) = result.highest_single_speed() {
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
                    &highest.nominal,
                    &highest.optimum,
                )
            })
            .collect();
        if !panels.is_empty() {
            let n = panels.len() as u32;
            written.extend(plot::write_line_figure(
                &LineFigure {
                    title: "Cross-speed check".into(),
                    panels,
                },
                &dir.join("cross_speed"),
                1200,
                380 * n,
            )?);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iteration_logs_are_told_from_names_that_only_start_the_same_way() {
        for name in [
            "iterations_120_nn-ga.csv",
            "iterations_92.5_ego.csv",
            "iterations_90+120+150_direct.csv",
        ] {
            assert!(is_iterations_file(name), "{name}");
        }
        for name in [
            "iterations_notes.csv",
            "iterations_120_nn-ga_old.csv",
            "iterations_120_nn-ga.csv.bak",
            "iterations_fast_ego.csv",
            "iterations_120+_ego.csv",
            "iterations__ego.csv",
        ] {
            assert!(!is_iterations_file(name), "{name}");
        }
    }
}
