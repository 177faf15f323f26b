//! The files of a sweep: sweep.csv, sweep.json and the figure of the paper's Fig. 7.

use super::plot::{self, LineFigure, Panel, Series};
use super::table::Table;
use super::{speed_label, write_csv_rows, write_json, OutputError};
use crate::simulation::Quantity;
use crate::study::sweep::SweepResult;
use serde::Serialize;
use std::path::Path;

/// One row of sweep.csv.
#[derive(Serialize)]
#[allow(non_snake_case)] // column names carry their units
struct Row<'a> {
    parameter: &'a str,
    change_pct: f64,
    value: f64,
    speed_kmh: f64,
    std_N: Option<f64>,
    mean_N: Option<f64>,
    max_N: Option<f64>,
    min_N: Option<f64>,
    stat_max_N: Option<f64>,
    stat_min_N: Option<f64>,
    contact_loss_pct: Option<f64>,
    error: &'a str,
}

/// Writes sweep.csv, sweep.json and sweep.svg|png into `dir`.
pub fn write(dir: &Path, result: &SweepResult) -> Result<(), OutputError> {
    let rows: Vec<Row> = result
        .points
        .iter()
        .map(|p| {
            let q = |q: Quantity| p.summary.as_ref().map(|s| q.of(s));
            Row {
                parameter: &p.parameter,
                change_pct: p.change_pct,
                value: p.value,
                speed_kmh: p.speed_kmh,
                std_N: q(Quantity::Std),
                mean_N: q(Quantity::Mean),
                max_N: q(Quantity::Max),
                min_N: q(Quantity::Min),
                stat_max_N: q(Quantity::StatMax),
                stat_min_N: q(Quantity::StatMin),
                contact_loss_pct: q(Quantity::ContactLoss),
                error: p.error.as_deref().unwrap_or(""),
            }
        })
        .collect();
    write_csv_rows(&dir.join("sweep.csv"), &rows)?;
    write_json(&dir.join("sweep.json"), result)?;
    let names: Vec<&str> = result.parameters.iter().map(|p| p.name.as_str()).collect();
    let panels = result
        .speeds_kmh
        .iter()
        .map(|&v| Panel {
            title: format!("{} km/h", speed_label(v)),
            x_label: "change of the parameter [%]".into(),
            y_label: "contact force σ [N]".into(),
            series: names
                .iter()
                .map(|name| {
                    let (x, y) = result
                        .curve(name, v, Quantity::Std)
                        .points
                        .into_iter()
                        .unzip();
                    Series {
                        label: name.to_string(),
                        x,
                        y,
                    }
                })
                .filter(|s| !s.x.is_empty())
                .collect(),
        })
        .collect();
    plot::write_line_figure(
        &LineFigure {
            title: "Contact force σ, one parameter at a time".into(),
            panels,
        },
        &dir.join("sweep"),
        1200,
        400 * result.speeds_kmh.len() as u32,
    )?;
    Ok(())
}

/// σ at the bounds and the nominal, and where σ is largest, per parameter and speed; `-` for
/// the nominal when no point of the sweep is at it (an even number of steps, a range not
/// centred on it).
pub fn table(result: &SweepResult) -> Table {
    let mut t = Table::new(&[
        "parameter",
        "speed [km/h]",
        "σ at lower [N]",
        "σ nominal [N]",
        "σ at upper [N]",
        "worst at [%]",
    ]);
    for p in &result.parameters {
        for &v in &result.speeds_kmh {
            let c = result.curve(&p.name, v, Quantity::Std);
            let (Some(first), Some(last), Some(worst)) =
                (c.points.first(), c.points.last(), c.worst())
            else {
                continue;
            };
            t.push(vec![
                p.name.clone(),
                speed_label(v),
                format!("{:.2}", first.1),
                // No point of the sweep at the nominal value: nothing to show.
                c.nominal().map_or("-".into(), |n| format!("{:.2}", n.1)),
                format!("{:.2}", last.1),
                format!("{:+.1}", worst.0),
            ]);
        }
    }
    t
}
