//! The files of `rocs simulate`: summary.json, `contact_force_<speed>.csv` and the figures of the
//! paper's Figs. 4 and 5.

use super::plot::{self, BarFigure, BarGroup, LineFigure, Panel, Series};
use super::table::Table;
use super::{
    figure_files, is_speed_file, remove_stale, speed_label, write_columns_csv, write_json,
    OutputError,
};
use crate::case::Case;
use crate::simulation::{Run, Summary};
use std::path::{Path, PathBuf};

/// Writes `summary` (of `runs`, e.g. with a discretisation check), the histories, the spectra and histograms
/// ([`super::validation::write_force_views`]) and (with `plots`) the figures of `runs` of
/// `case` into `dir`, and removes the files of speeds this run did not simulate. Returns the
/// files written.
pub fn write(
    dir: &Path,
    case: &Case,
    summary: &Summary,
    runs: &[Run],
    plots: bool,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = vec![dir.join("summary.json")];
    write_json(&written[0], summary)?;
    written.extend(super::validation::write_force_views(
        dir, case, runs, plots,
    )?);
    for r in runs {
        let h = &r.history;
        let path = dir.join(format!(
            "contact_force_{}.csv",
            speed_label(r.summary.speed_kmh)
        ));
        let (trailing_names, trailing) = trailing_columns(r);
        let mut header = vec![
            "time_s",
            "position_m",
            "contact_force_raw_N",
            "contact_force_filtered_N",
            "rail_displacement_at_contact_m",
            "panhead_displacement_m",
        ];
        header.extend(trailing_names.iter().map(String::as_str));
        let mut columns: Vec<&[f64]> = vec![
            &h.time,
            &h.position,
            &h.contact_force,
            &r.filtered_force,
            &h.rail_displacement,
            &h.panhead_displacement,
        ];
        columns.extend(trailing);
        write_columns_csv(&path, &header, &columns)?;
        written.push(path);
    }
    if plots {
        written.extend(plot::write_line_figure(
            &contact_force_figure(runs),
            &dir.join("contact_force"),
            1200,
            600,
        )?);
        written.extend(plot::write_bar_figure(
            &statistics_figure(runs),
            &dir.join("statistics"),
            900,
            600,
        )?);
    } else {
        written.extend(figure_files(&dir.join("contact_force")));
        written.extend(figure_files(&dir.join("statistics")));
    }
    remove_stale(
        dir,
        |n| is_speed_file(n, "contact_force_", &[".csv"]),
        &written,
    )?;
    Ok(written)
}

/// The files [`write()`] writes into `dir` for `case` (`plots`: with the figures), known before
/// the runs so that [`crate::fsio::check_output_files`] can refuse a folder in the way of one.
pub fn files(dir: &Path, case: &Case, plots: bool) -> Vec<PathBuf> {
    let mut files = vec![dir.join("summary.json")];
    for &v in &case.simulation.speeds_kmh {
        let label = speed_label(v);
        for stem in ["contact_force", "spectrum", "histogram"] {
            files.push(dir.join(format!("{stem}_{label}.csv")));
        }
        if plots {
            for stem in ["spectrum", "histogram"] {
                files.extend(figure_files(&dir.join(format!("{stem}_{label}"))));
            }
        }
    }
    if plots {
        files.extend(figure_files(&dir.join("contact_force")));
        files.extend(figure_files(&dir.join("statistics")));
    }
    files
}

/// CSV columns of the pantographs after the first: `pantograph<k>_…` (k from 2), the same
/// quantities as the first pantograph's columns.
fn trailing_columns(r: &Run) -> (Vec<String>, Vec<&[f64]>) {
    let mut names = Vec::new();
    let mut columns: Vec<&[f64]> = Vec::new();
    for (k, (h, t)) in r.history.trailing.iter().zip(&r.trailing).enumerate() {
        for (name, column) in [
            ("position_m", &h.position[..]),
            ("contact_force_raw_N", &h.contact_force[..]),
            ("contact_force_filtered_N", &t.filtered_force[..]),
            ("rail_displacement_at_contact_m", &h.rail_displacement[..]),
            ("panhead_displacement_m", &h.panhead_displacement[..]),
        ] {
            names.push(format!("pantograph{}_{name}", k + 2));
            columns.push(column);
        }
    }
    (names, columns)
}

/// The statistics table printed on the terminal.
pub fn statistics_table(runs: &[Run]) -> Table {
    let mut t = Table::new(&[
        "speed [km/h]",
        "mean [N]",
        "σ [N]",
        "max [N]",
        "min [N]",
        "Fm+3σ [N]",
        "Fm−3σ [N]",
        "loss [%]",
        "uplift [mm]",
    ]);
    for r in runs {
        // One row per pantograph when the train has several (named by their pantograph).
        let per: Vec<_> = if r.summary.pantographs.is_empty() {
            vec![(speed_label(r.summary.speed_kmh), r.summary.statistics)]
        } else {
            r.summary
                .pantographs
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    (
                        format!(
                            "{} (pantograph {})",
                            speed_label(r.summary.speed_kmh),
                            k + 1
                        ),
                        p.statistics,
                    )
                })
                .collect()
        };
        for (label, s) in per {
            t.push(vec![
                label,
                format!("{:.2}", s.mean),
                format!("{:.2}", s.std),
                format!("{:.2}", s.max),
                format!("{:.2}", s.min),
                format!("{:.2}", s.stat_max),
                format!("{:.2}", s.stat_min),
                format!("{:.2}", s.contact_loss_pct),
                r.summary
                    .max_support_uplift
                    .map_or("-".into(), |u| format!("{:.3}", u * 1e3)),
            ]);
        }
    }
    t
}

/// Filtered contact force against position in the window, one line per speed (paper Fig. 4).
pub fn contact_force_figure(runs: &[Run]) -> LineFigure {
    LineFigure {
        title: "Contact force, 20 Hz low-pass".into(),
        panels: vec![Panel {
            title: String::new(),
            x_label: "position along the line [m]".into(),
            y_label: "contact force [N]".into(),
            series: runs
                .iter()
                .flat_map(|r| {
                    let v = speed_label(r.summary.speed_kmh);
                    let first = Series {
                        label: if r.trailing.is_empty() {
                            format!("{v} km/h")
                        } else {
                            format!("{v} km/h, pantograph 1")
                        },
                        x: r.history.position[r.window.clone()].to_vec(),
                        y: r.filtered_force[r.window.clone()].to_vec(),
                    };
                    // The pantographs after the first, each over the window it crosses.
                    let others = r.history.trailing.iter().zip(&r.trailing).enumerate().map(
                        move |(k, (h, t))| Series {
                            label: format!("{v} km/h, pantograph {}", k + 2),
                            x: h.position[t.window.clone()].to_vec(),
                            y: t.filtered_force[t.window.clone()].to_vec(),
                        },
                    );
                    std::iter::once(first).chain(others).collect::<Vec<_>>()
                })
                .collect(),
        }],
    }
}

/// Maximum, minimum and σ per speed (paper Fig. 5).
pub fn statistics_figure(runs: &[Run]) -> BarFigure {
    BarFigure {
        title: "Contact force statistics".into(),
        x_label: "speed".into(),
        y_label: "force [N]".into(),
        series_names: vec![
            "maximum".into(),
            "minimum".into(),
            "standard deviation".into(),
        ],
        groups: runs
            .iter()
            .map(|r| {
                let s = &r.summary.statistics;
                BarGroup {
                    label: format!("{} km/h", speed_label(r.summary.speed_kmh)),
                    values: vec![s.max, s.min, s.std],
                    errors: None,
                }
            })
            .collect(),
    }
}

/// The time step of a case as printed: `0.00025 s (auto)`, one value per distinct step.
pub fn time_step_text(case: &crate::case::Case) -> String {
    let mut steps: Vec<String> = (case.simulation.speeds_kmh.iter())
        .map(|&v| format!("{} s", case.time_step(v)))
        .collect();
    steps.dedup();
    let auto = matches!(case.simulation.time_step, crate::case::TimeStep::Auto);
    format!("{}{}", steps.join(", "), if auto { " (auto)" } else { "" })
}

/// The discretisation check per speed and statistic: changes with Δt/2 and with 2× elements
/// [%] and the Richardson estimate of the remaining error.
pub fn check_table(checks: &[crate::simulation::DiscretisationCheck]) -> Table {
    let mut t = Table::new(&[
        "speed [km/h]",
        "statistic",
        "value [N]",
        "Δt/2 [%]",
        "2× elements [%]",
        "est. error [N]",
        "est. error [%]",
    ]);
    for c in checks {
        for s in &c.statistics {
            let pct = |x: f64| format!("{:+.3}", 100.0 * (x - s.value) / s.value.abs());
            t.push(vec![
                super::speed_label(c.speed_kmh),
                s.statistic.clone(),
                format!("{:.3}", s.value),
                pct(s.half_time_step),
                pct(s.double_elements),
                format!("{:.3}", s.estimated_error),
                format!("{:.3}", s.estimated_error_pct),
            ]);
        }
    }
    t
}
