//! Figures and tables of an optimiser comparison ([`Comparison`]): convergence curves and the
//! NN-GA's parity plot (surrogate prediction against simulation, for every candidate).

use super::plot::{LineFigure, Panel, ScatterFigure, Series};
use crate::study::optimise::compare::{Comparison, MethodDetail};
use crate::study::optimise::nnga::InfillRole;

/// Convergence figure: first panel, the mean over seeds of the best simulated value against
/// simulations, one line per method, for each target; then one panel per target and method
/// with its mean, best and worst seed. `scale` converts the objective to the printed unit
/// (e.g. the sign of a maximised quantity), `sims_per_evaluation` evaluations to simulations.
pub fn convergence_figure(
    targets: &[(String, &Comparison)],
    y_label: &str,
    scale: f64,
    sims_per_evaluation: &[usize],
) -> LineFigure {
    let mut panels = Vec::new();
    for (k, (title, c)) in targets.iter().enumerate() {
        let per = sims_per_evaluation.get(k).copied().unwrap_or(1) as f64;
        let series_of = |label: String, values: &[Option<f64>]| -> Series {
            let (x, y): (Vec<f64>, Vec<f64>) = values
                .iter()
                .enumerate()
                .skip(c.initial.saturating_sub(1))
                .filter_map(|(i, v)| v.map(|v| ((i + 1) as f64 * per, scale * v)))
                .unzip();
            Series { label, x, y }
        };
        let repeats = c.seeds.len();
        panels.push(Panel {
            title: format!("{title}: mean over {repeats} seeds"),
            x_label: "simulations".into(),
            y_label: y_label.into(),
            series: c
                .curves
                .iter()
                .map(|curve| series_of(curve.method.name().into(), &curve.mean))
                .collect(),
        });
        if repeats > 1 {
            for curve in &c.curves {
                panels.push(Panel {
                    title: format!("{title}: {} over {repeats} seeds", curve.method.name()),
                    x_label: "simulations".into(),
                    y_label: y_label.into(),
                    series: vec![
                        series_of("mean".into(), &curve.mean),
                        series_of("best seed".into(), &curve.min),
                        series_of("worst seed".into(), &curve.max),
                    ],
                });
            }
        }
    }
    LineFigure {
        title: "Best simulated value against simulations (same initial design and budget)".into(),
        panels,
    }
}

/// Parity figure of the NN-GA candidates of each target (every seed): predicted against
/// simulated, one series per infill role, and the line `predicted = simulated`; `quantity` names
/// the axes (e.g. "σ \[N\]"). `None` when no
/// target has an NN-GA candidate with a simulated value.
pub fn parity_figure(
    targets: &[(String, &Comparison)],
    quantity: &str,
    scale: f64,
) -> Option<ScatterFigure> {
    let mut panels = Vec::new();
    for (title, c) in targets {
        let mut by_role: Vec<(InfillRole, Vec<f64>, Vec<f64>)> = Vec::new();
        for run in &c.runs {
            let MethodDetail::NnGa(iterations) = &run.detail else {
                continue;
            };
            for cand in iterations.iter().flat_map(|it| &it.candidates) {
                let Some(sim) = cand.simulated else { continue };
                let slot = match by_role.iter().position(|r| r.0 == cand.role) {
                    Some(i) => i,
                    None => {
                        by_role.push((cand.role, Vec::new(), Vec::new()));
                        by_role.len() - 1
                    }
                };
                by_role[slot].1.push(scale * sim);
                by_role[slot].2.push(scale * cand.predicted);
            }
        }
        if by_role.is_empty() {
            continue;
        }
        let all: Vec<f64> = by_role
            .iter()
            .flat_map(|r| r.1.iter().chain(&r.2))
            .copied()
            .collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut series: Vec<Series> = by_role
            .into_iter()
            .map(|(role, x, y)| Series {
                label: match role {
                    InfillRole::Exploit => "exploitation candidate",
                    InfillRole::Explore => "exploration candidate",
                    InfillRole::Random => "random (duplicate replaced)",
                }
                .into(),
                x,
                y,
            })
            .collect();
        let line: Vec<f64> = (0..=60).map(|i| lo + (hi - lo) * i as f64 / 60.0).collect();
        series.push(Series {
            label: "predicted = simulated".into(),
            x: line.clone(),
            y: line,
        });
        panels.push(Panel {
            title: format!("{title}: NN-GA candidates, {} seeds", c.seeds.len()),
            x_label: format!("simulated {quantity}"),
            y_label: format!("predicted by the committee {quantity}"),
            series,
        });
    }
    (!panels.is_empty()).then(|| {
        ScatterFigure(LineFigure {
            title: "NN-GA surrogate: prediction against simulation of each candidate".into(),
            panels,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::optimise::compare::{compare, MethodSettings};
    use crate::study::optimise::testfunctions::KnownProblem;
    use crate::study::optimise::{InitialDesign, Method};

    #[test]
    fn figures_of_a_small_comparison_render() {
        let f = KnownProblem::branin();
        let c = compare(
            &f,
            &[Method::NnGa, Method::CmaEs],
            &MethodSettings::default(),
            InitialDesign::Lhs,
            10,
            20,
            &[0, 1],
        )
        .unwrap();
        let targets = vec![("Branin".to_string(), &c)];
        let conv = convergence_figure(&targets, "f", 1.0, &[1]);
        assert_eq!(conv.panels.len(), 3);
        assert_eq!(conv.panels[0].series.len(), 2);
        // Curves start at the end of the initial design.
        assert_eq!(conv.panels[0].series[0].x[0], 10.0);
        let svg = super::super::plot::line_figure_svg(&conv, 900, 900).unwrap();
        assert!(svg.contains("nn-ga"));
        let parity = parity_figure(&targets, "-", 1.0).unwrap();
        let n: usize = parity.0.panels[0]
            .series
            .iter()
            .rev()
            .skip(1)
            .map(|s| s.x.len())
            .sum();
        // The polish phase's points have no prediction and are not in the parity plot.
        let polished = crate::study::optimise::Polish::default().evaluations(10, 20);
        assert_eq!(
            n,
            2 * (10 - polished),
            "every simulated candidate of both seeds"
        );
        let dir = std::env::temp_dir().join(format!("rocs_parity_{}", std::process::id()));
        let paths =
            super::super::plot::write_scatter_figure(&parity, &dir.join("parity"), 800, 600)
                .unwrap();
        assert!(paths.iter().all(|p| p.exists()));
        let _ = std::fs::remove_dir_all(dir);
    }
}
