//! The files of a Sobol study: indices.csv|json, convergence.csv, sample.csv,
//! `outputs_<speed>.csv` (SALib's layout), s2.csv with second-order indices, and the figures of
//! the paper's Fig. 6.

use super::plot::{self, BarFigure, BarGroup};
use super::table::Table;
use super::OutputError;
use super::{readable, remove_stale, speed_label, write_csv_rows, write_json, write_records_csv};
use crate::study::plan::SensitivityResult;
use crate::study::sobol_study::SobolResult;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Serialize)]
#[allow(non_snake_case)] // the indices' usual names
struct IndexRow<'a> {
    speed_kmh: f64,
    output: &'static str,
    parameter: &'a str,
    S1: f64,
    S1_conf: f64,
    ST: f64,
    ST_conf: f64,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct ConvergenceRow<'a> {
    speed_kmh: f64,
    output: &'static str,
    base_samples: usize,
    parameter: &'a str,
    S1: f64,
    ST: f64,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct S2Row<'a> {
    speed_kmh: f64,
    output: &'static str,
    parameter_i: &'a str,
    parameter_j: &'a str,
    S2: f64,
    S2_conf: f64,
}

/// Parameters whose first-order index exceeds the total one by more than the two intervals
/// together: impossible in theory, a sign of too small a sample.
pub fn s1_above_st(r: &SensitivityResult, names: &[String]) -> Vec<String> {
    let ix = &r.indices;
    names
        .iter()
        .enumerate()
        .filter(|&(k, _)| ix.s1[k] - ix.st[k] > ix.s1_conf[k] + ix.st_conf[k])
        .map(|(k, n)| {
            format!(
                "{n}: S1 = {:.3} exceeds ST = {:.3} beyond their intervals (±{:.3}, ±{:.3}); increase N",
                ix.s1[k], ix.st[k], ix.s1_conf[k], ix.st_conf[k]
            )
        })
        .collect()
}

fn figure_stem(dir: &Path, r: &SensitivityResult, order: &str) -> PathBuf {
    dir.join(format!(
        "sobol{order}_{}_{}",
        r.output.column(),
        speed_label(r.speed_kmh)
    ))
}

/// Writes every file of the study into `dir` and removes its own files of a previous run
/// (other speeds or quantities) that this one did not write.
pub fn write(dir: &Path, result: &SobolResult) -> Result<(), OutputError> {
    let names = result.names();
    let sample = &result.sample;
    let mut written: Vec<PathBuf> = Vec::new();
    // The design and the outputs in SALib's row order.
    let header: Vec<String> = result
        .parameters
        .iter()
        .map(|p| format!("unit_{}", p.name))
        .chain(result.parameters.iter().map(|p| p.path.clone()))
        .collect();
    let rows: Vec<Vec<String>> = sample
        .unit
        .iter()
        .zip(&sample.values)
        .map(|(u, v)| u.iter().chain(v).map(|x| x.to_string()).collect())
        .collect();
    written.push(dir.join("sample.csv"));
    write_records_csv(&written[0], &header, &rows)?;
    for (i, &v) in sample.speeds_kmh.iter().enumerate() {
        let path = dir.join(format!("outputs_{}.csv", speed_label(v)));
        let header: Vec<&str> = sample.outputs.iter().map(|q| q.column()).collect();
        let columns: Vec<&[f64]> = sample.values_by_speed[i]
            .iter()
            .map(Vec::as_slice)
            .collect();
        super::write_columns_csv(&path, &header, &columns)?;
        written.push(path);
    }
    let mut indices = Vec::new();
    let mut convergence = Vec::new();
    let mut s2 = Vec::new();
    for r in &result.results {
        let ix = &r.indices;
        for (k, name) in names.iter().enumerate() {
            indices.push(IndexRow {
                speed_kmh: r.speed_kmh,
                output: r.output.column(),
                parameter: name,
                S1: ix.s1[k],
                S1_conf: ix.s1_conf[k],
                ST: ix.st[k],
                ST_conf: ix.st_conf[k],
            });
            for (n, c) in &r.convergence {
                convergence.push(ConvergenceRow {
                    speed_kmh: r.speed_kmh,
                    output: r.output.column(),
                    base_samples: *n,
                    parameter: name,
                    S1: c.s1[k],
                    ST: c.st[k],
                });
            }
            for (j, other) in names.iter().enumerate().skip(k + 1) {
                if let Some((v, c)) = ix.s2_pair(k, j) {
                    s2.push(S2Row {
                        speed_kmh: r.speed_kmh,
                        output: r.output.column(),
                        parameter_i: name,
                        parameter_j: other,
                        S2: v,
                        S2_conf: c,
                    });
                }
            }
        }
    }
    for file in ["indices.csv", "convergence.csv", "indices.json"] {
        written.push(dir.join(file));
    }
    write_csv_rows(&dir.join("indices.csv"), &indices)?;
    write_csv_rows(&dir.join("convergence.csv"), &convergence)?;
    write_json(&dir.join("indices.json"), result)?;
    if !s2.is_empty() {
        written.push(dir.join("s2.csv"));
        write_csv_rows(&dir.join("s2.csv"), &s2)?;
    }
    for r in &result.results {
        let ix = &r.indices;
        let stem = figure_stem(dir, r, "");
        written.extend(plot::write_bar_figure(
            &BarFigure {
                title: format!(
                    "Sobol indices of the contact force {} at {} km/h (N = {})",
                    r.output.label(),
                    speed_label(r.speed_kmh),
                    result.base_samples
                ),
                x_label: "parameter".into(),
                y_label: "index [-]".into(),
                series_names: vec!["first order S1".into(), "total order ST".into()],
                groups: names
                    .iter()
                    .enumerate()
                    .map(|(k, n)| BarGroup {
                        label: n.clone(),
                        values: vec![ix.s1[k], ix.st[k]],
                        errors: Some(vec![ix.s1_conf[k], ix.st_conf[k]]),
                    })
                    .collect(),
            },
            &stem,
            1200,
            600,
        )?);
        let pairs: Vec<BarGroup> = (0..names.len())
            .flat_map(|i| ((i + 1)..names.len()).map(move |j| (i, j)))
            .filter_map(|(i, j)| {
                ix.s2_pair(i, j).map(|(v, c)| BarGroup {
                    label: format!("{}×{}", names[i], names[j]),
                    values: vec![v],
                    errors: Some(vec![c]),
                })
            })
            .collect();
        if !pairs.is_empty() {
            written.extend(plot::write_bar_figure(
                &BarFigure {
                    title: format!(
                        "Second-order Sobol indices of the contact force {} at {} km/h (N = {})",
                        r.output.label(),
                        speed_label(r.speed_kmh),
                        result.base_samples
                    ),
                    x_label: "parameter pair".into(),
                    y_label: "index [-]".into(),
                    series_names: vec!["second order S2".into()],
                    groups: pairs,
                },
                &figure_stem(dir, r, "_s2"),
                1400,
                600,
            )?);
        }
    }
    // `sobol[_s2]_<quantity>_<speed>.svg|png`: the quantity's column name may hold `_`, the
    // speed label is the last part.
    let figure = |n: &str| {
        n.rsplit_once('_').is_some_and(|(head, last)| {
            head.starts_with("sobol_") && super::is_speed_file(last, "", &[".svg", ".png"])
        })
    };
    let owned =
        |n: &str| super::is_speed_file(n, "outputs_", &[".csv"]) || n == "s2.csv" || figure(n);
    remove_stale(dir, owned, &written)?;
    Ok(())
}

/// The printed tables, one per quantity and speed, with notes.
pub fn report(result: &SobolResult) -> String {
    let names = result.names();
    let mut out = String::new();
    for r in &result.results {
        let ix = &r.indices;
        out.push_str(&format!(
            "\n{} at {} km/h (N = {}):\n",
            r.output.label(),
            speed_label(r.speed_kmh),
            result.base_samples
        ));
        let mut t = Table::new(&["parameter", "S1", "±", "ST", "±"]);
        for (k, n) in names.iter().enumerate() {
            t.push(vec![
                n.clone(),
                format!("{:.3}", ix.s1[k]),
                format!("{:.3}", ix.s1_conf[k]),
                format!("{:.3}", ix.st[k]),
                format!("{:.3}", ix.st_conf[k]),
            ]);
        }
        out.push_str(&t.render());
        if ix.s2.is_some() {
            let mut t = Table::new(&["pair", "S2", "±"]);
            for i in 0..names.len() {
                for j in (i + 1)..names.len() {
                    if let Some((v, c)) = ix.s2_pair(i, j) {
                        t.push(vec![
                            format!("{} × {}", names[i], names[j]),
                            format!("{v:.3}"),
                            format!("{c:.3}"),
                        ]);
                    }
                }
            }
            out.push_str("second-order indices:\n");
            out.push_str(&t.render());
        }
        for w in r.warnings.iter().chain(&s1_above_st(r, &names)) {
            out.push_str(&format!("  note: {w}\n"));
        }
    }
    for c in &result.constant_outputs {
        out.push_str(&format!(
            "\n{} at {} km/h: {} in every run, so it has no Sobol indices (no parameter \
changes it over this space; indices.json lists it under constant_outputs)\n",
            c.output.label(),
            speed_label(c.speed_kmh),
            readable(c.value),
        ));
    }
    out
}
