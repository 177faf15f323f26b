//! Files and figures of the contact-force spectrum, the histogram and a validation against a
//! measurement. Computes nothing: the values come from [`crate::signal::spectrum`] and
//! [`crate::validation`].
//!
//! Files (each through the atomic writer):
//!
//! * `spectrum_<speed>.csv`: `frequency_Hz, psd_raw_N2_per_Hz, psd_filtered_N2_per_Hz`;
//! * `histogram_<speed>.csv`: `bin_lower_N, bin_upper_N, count, density_per_N,
//!   normal_density_per_N` (the normal density of the same mean and σ at the bin centre; empty
//!   when σ = 0);
//! * `validation.json` ([`ValidationResult`]), `validation.csv` (one row per statistic),
//!   `validation_force.csv` (the two filtered forces on the simulated positions).

use super::plot::{LineFigure, Panel, Series};
use super::{speed_label, write_csv_rows, OutputError};
use crate::signal::spectrum::{normal_density, Histogram, Spectrum};
use crate::signal::ForceStatistics;
use crate::validation::{Tolerance, ValidationResult, ValidationSignals};
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Serialize)]
struct SpectrumRow {
    #[serde(rename = "frequency_Hz")]
    frequency: f64,
    #[serde(rename = "psd_raw_N2_per_Hz")]
    raw: f64,
    #[serde(rename = "psd_filtered_N2_per_Hz")]
    filtered: f64,
}

/// Writes `spectrum_<speed>.csv` from the spectra of the raw and the filtered force (same
/// segmentation, hence the same frequencies).
pub fn write_spectrum_csv(
    dir: &Path,
    speed_kmh: f64,
    raw: &Spectrum,
    filtered: &Spectrum,
) -> Result<(), OutputError> {
    let rows = raw
        .frequency_hz
        .iter()
        .zip(&raw.psd)
        .zip(&filtered.psd)
        .map(|((&frequency, &raw), &filtered)| SpectrumRow {
            frequency,
            raw,
            filtered,
        })
        .collect::<Vec<_>>();
    let path = dir.join(format!("spectrum_{}.csv", speed_label(speed_kmh)));
    write_csv_rows(&path, &rows)
}

#[derive(Serialize)]
struct HistogramRow {
    #[serde(rename = "bin_lower_N")]
    lower: f64,
    #[serde(rename = "bin_upper_N")]
    upper: f64,
    count: usize,
    #[serde(rename = "density_per_N")]
    density: f64,
    #[serde(rename = "normal_density_per_N")]
    normal: Option<f64>,
}

/// Writes `histogram_<speed>.csv`.
pub fn write_histogram_csv(
    dir: &Path,
    speed_kmh: f64,
    h: &Histogram,
    stats: &ForceStatistics,
) -> Result<(), OutputError> {
    let rows = (0..h.counts.len()).map(|i| {
        let centre = 0.5 * (h.edges[i] + h.edges[i + 1]);
        HistogramRow {
            lower: h.edges[i],
            upper: h.edges[i + 1],
            count: h.counts[i],
            density: h.density[i],
            normal: normal_density(centre, stats.mean, stats.std),
        }
    });
    let path = dir.join(format!("histogram_{}.csv", speed_label(speed_kmh)));
    write_csv_rows(&path, &rows.collect::<Vec<_>>())
}

/// Frequencies marked on a spectrum: the span-passing frequency `v/L` and its harmonics up to
/// `max_hz`, and `v/L_j` with its harmonics when the case has periodic point masses (bar
/// joints) every `L_j` metres. Returns `(legend, frequencies)` groups.
pub fn passing_frequencies(
    speed_kmh: f64,
    span_length_m: f64,
    joint_spacing_m: Option<f64>,
    max_hz: f64,
) -> Vec<(String, Vec<f64>)> {
    let v = speed_kmh / 3.6;
    let harmonics = |f1: f64| -> Vec<f64> {
        (1..)
            .map(|k| k as f64 * f1)
            .take_while(|&f| f <= max_hz)
            .take(200)
            .collect()
    };
    let span = v / span_length_m;
    let mut out = vec![(format!("k·v/L (v/L = {span:.3} Hz)"), harmonics(span))];
    if let Some(lj) = joint_spacing_m.filter(|l| *l > 0.0) {
        let joint = v / lj;
        out.push((
            format!("k·v/L_joint (v/L_joint = {joint:.3} Hz)"),
            harmonics(joint),
        ));
    }
    out
}

/// Vertical marker lines at `freqs` from 0 to `top`, drawn as one comb-shaped series.
fn comb(label: String, freqs: &[f64], top: f64) -> Option<Series> {
    if freqs.is_empty() {
        return None;
    }
    let mut x = Vec::with_capacity(3 * freqs.len());
    let mut y = Vec::with_capacity(3 * freqs.len());
    for &f in freqs {
        x.extend([f, f, f]);
        y.extend([0.0, top, 0.0]);
    }
    Some(Series { label, x, y })
}

fn clip_spectrum(label: String, s: &Spectrum, max_hz: f64) -> Series {
    let n = s.frequency_hz.partition_point(|&f| f <= max_hz).max(2);
    Series {
        label,
        x: s.frequency_hz[..n].to_vec(),
        y: s.psd[..n].to_vec(),
    }
}

/// PSDs against frequency up to `max_hz`, with the passing frequencies marked.
pub fn spectrum_figure(
    title: String,
    spectra: &[(String, &Spectrum)],
    marks: &[(String, Vec<f64>)],
    max_hz: f64,
) -> LineFigure {
    let mut series: Vec<Series> = spectra
        .iter()
        .map(|(label, s)| clip_spectrum(label.clone(), s, max_hz))
        .collect();
    let top = series
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .fold(0.0, f64::max);
    let top = if top > 0.0 { top } else { 1.0 };
    series.extend(
        marks
            .iter()
            .filter_map(|(label, f)| comb(label.clone(), f, top)),
    );
    LineFigure {
        title,
        panels: vec![Panel {
            title: String::new(),
            x_label: "frequency [Hz]".into(),
            y_label: "one-sided PSD [N²/Hz]".into(),
            series,
        }],
    }
}

fn steps(h: &Histogram) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![h.edges[0]];
    let mut y = vec![0.0];
    for (i, &d) in h.density.iter().enumerate() {
        x.extend([h.edges[i], h.edges[i + 1]]);
        y.extend([d, d]);
    }
    x.push(h.edges[h.edges.len() - 1]);
    y.push(0.0);
    (x, y)
}

fn normal_curve(label: String, h: &Histogram, s: &ForceStatistics) -> Option<Series> {
    let (lo, hi) = (
        h.edges[0].min(s.mean - 4.0 * s.std),
        h.edges[h.edges.len() - 1].max(s.mean + 4.0 * s.std),
    );
    let x: Vec<f64> = (0..=200)
        .map(|i| lo + (hi - lo) * i as f64 / 200.0)
        .collect();
    let y: Option<Vec<f64>> = x
        .iter()
        .map(|&v| normal_density(v, s.mean, s.std))
        .collect();
    Some(Series { label, x, y: y? })
}

/// Histograms (as step lines) with the normal density of each one's mean and σ.
pub fn histogram_figure(
    title: String,
    items: &[(String, &Histogram, &ForceStatistics)],
) -> LineFigure {
    let mut series = Vec::new();
    for (label, h, s) in items {
        let (x, y) = steps(h);
        series.push(Series {
            label: label.clone(),
            x,
            y,
        });
        series.extend(normal_curve(
            format!("{label}: normal, Fm = {:.1} N, σ = {:.2} N", s.mean, s.std),
            h,
            s,
        ));
    }
    LineFigure {
        title,
        panels: vec![Panel {
            title: String::new(),
            x_label: "filtered contact force [N]".into(),
            y_label: "probability density [1/N]".into(),
            series,
        }],
    }
}

/// Measured and simulated filtered force against position in the window, measured positions
/// aligned by the reported offset.
pub fn validation_force_figure(result: &ValidationResult, s: &ValidationSignals) -> LineFigure {
    let offset = result.alignment.map_or(String::new(), |a| {
        format!(
            ", measured shifted by {:+.3} m (correlation {:.3})",
            -a.offset, a.correlation
        )
    });
    LineFigure {
        title: format!(
            "Filtered contact force at {} km/h{offset}",
            speed_label(result.speed_kmh)
        ),
        panels: vec![Panel {
            title: String::new(),
            x_label: "position along the line [m]".into(),
            y_label: "contact force [N]".into(),
            series: vec![
                Series {
                    label: "measured".into(),
                    x: s.measured_position.clone(),
                    y: s.measured_force.clone(),
                },
                Series {
                    label: "simulated".into(),
                    x: s.simulated_position.clone(),
                    y: s.simulated_force.clone(),
                },
            ],
        }],
    }
}

/// Writes `validation.json`.
pub fn write_validation_json(dir: &Path, result: &ValidationResult) -> Result<(), OutputError> {
    #[derive(Serialize)]
    struct Doc<'a> {
        rocs_version: &'a str,
        #[serde(flatten)]
        result: &'a ValidationResult,
    }
    super::write_json(
        &dir.join("validation.json"),
        &Doc {
            rocs_version: env!("CARGO_PKG_VERSION"),
            result,
        },
    )
}

#[derive(Serialize)]
struct ComparisonRow<'a> {
    statistic: &'a str,
    unit: &'a str,
    measured: f64,
    simulated: f64,
    difference: f64,
    relative_difference: Option<f64>,
    criterion: String,
    pass: &'a str,
}

/// The criterion as text (`±20 %`) or `-` when the statistic is not judged.
pub fn criterion_text(t: Option<Tolerance>, unit: &str) -> String {
    t.map_or("-".into(), |t| t.describe(unit))
}

/// `pass`, `FAIL` or `-`.
pub fn verdict_text(pass: Option<bool>) -> &'static str {
    match pass {
        Some(true) => "pass",
        Some(false) => "FAIL",
        None => "-",
    }
}

/// Writes `validation.csv`: one row per compared statistic.
pub fn write_validation_csv(dir: &Path, result: &ValidationResult) -> Result<(), OutputError> {
    let rows = result.comparisons.iter().map(|c| ComparisonRow {
        statistic: c.statistic.key(),
        unit: &c.unit,
        measured: c.measured,
        simulated: c.simulated,
        difference: c.difference,
        relative_difference: c.relative_difference,
        criterion: criterion_text(c.tolerance, &c.unit),
        pass: verdict_text(c.pass),
    });
    write_csv_rows(&dir.join("validation.csv"), &rows.collect::<Vec<_>>())
}

#[derive(Serialize)]
struct ForceRow {
    position_m: f64,
    #[serde(rename = "simulated_filtered_N")]
    simulated: f64,
    #[serde(rename = "measured_filtered_N")]
    measured: f64,
}

/// Writes `validation_force.csv`: the measured filtered force interpolated linearly at the
/// simulated positions (after alignment).
pub fn write_validation_force_csv(dir: &Path, s: &ValidationSignals) -> Result<(), OutputError> {
    let xs = &s.measured_position;
    let rows = s
        .simulated_position
        .iter()
        .zip(&s.simulated_force)
        .filter(|(&x, _)| xs.first().is_some_and(|&a| x >= a) && xs.last().is_some_and(|&b| x <= b))
        .map(|(&x, &f)| {
            let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
            let t = ((x - xs[j - 1]) / (xs[j] - xs[j - 1])).clamp(0.0, 1.0);
            ForceRow {
                position_m: x,
                simulated: f,
                measured: s.measured_force[j - 1]
                    + t * (s.measured_force[j] - s.measured_force[j - 1]),
            }
        });
    write_csv_rows(&dir.join("validation_force.csv"), &rows.collect::<Vec<_>>())
}

/// Highest frequency shown in the spectrum figures: twice the low-pass cut-off, where the
/// zero-phase 4th-order filter is already down by about 48 dB.
pub fn spectrum_plot_max_hz(case: &crate::case::Case) -> f64 {
    2.0 * case.evaluation.filter_cutoff
}

/// Writes the spectrum and histogram files of every run (`spectrum_<speed>.csv`,
/// `histogram_<speed>.csv`, and with `plots` their `.svg`/`.png` figures) and removes those of
/// speeds not in `runs`. The spectra and histograms are computed by
/// [`crate::validation::force_views`]. Returns the files written (or kept).
pub fn write_force_views(
    dir: &Path,
    case: &crate::case::Case,
    runs: &[crate::simulation::Run],
    plots: bool,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    for run in runs {
        let views = crate::validation::force_views(run, case.time_step(run.summary.speed_kmh))?;
        written.extend(write_run_views(dir, case, run, &views, plots)?);
    }
    super::remove_stale(
        dir,
        |n| {
            let views = [".csv", ".svg", ".png"];
            super::is_speed_file(n, "spectrum_", &views)
                || super::is_speed_file(n, "histogram_", &views)
        },
        &written,
    )?;
    Ok(written)
}

fn write_run_views(
    dir: &Path,
    case: &crate::case::Case,
    run: &crate::simulation::Run,
    views: &crate::validation::ForceViews,
    plots: bool,
) -> Result<Vec<PathBuf>, OutputError> {
    let speed = run.summary.speed_kmh;
    let label = speed_label(speed);
    write_spectrum_csv(dir, speed, &views.raw_spectrum, &views.filtered_spectrum)?;
    write_histogram_csv(dir, speed, &views.histogram, &run.summary.statistics)?;
    let mut written = vec![
        dir.join(format!("spectrum_{label}.csv")),
        dir.join(format!("histogram_{label}.csv")),
    ];
    let spectrum_stem = dir.join(format!("spectrum_{label}"));
    let histogram_stem = dir.join(format!("histogram_{label}"));
    if plots {
        let max_hz = spectrum_plot_max_hz(case);
        let marks = passing_frequencies(
            speed,
            case.line.span_length,
            crate::validation::joint_spacing(case),
            max_hz,
        );
        let fig = spectrum_figure(
            format!(
                "Contact force PSD at {label} km/h (Welch, Hann, {} samples per segment, Δf = {:.3} Hz)",
                views.raw_spectrum.settings.segment_len, views.raw_spectrum.resolution_hz
            ),
            &[
                ("unfiltered".into(), &views.raw_spectrum),
                (
                    format!("{} Hz low-pass", case.evaluation.filter_cutoff),
                    &views.filtered_spectrum,
                ),
            ],
            &marks,
            max_hz,
        );
        written.extend(super::plot::write_line_figure(
            &fig,
            &spectrum_stem,
            1000,
            550,
        )?);
        let fig = histogram_figure(
            format!("Distribution of the filtered contact force at {label} km/h"),
            &[(
                "simulated".into(),
                &views.histogram,
                &run.summary.statistics,
            )],
        );
        written.extend(super::plot::write_line_figure(
            &fig,
            &histogram_stem,
            900,
            550,
        )?);
    } else {
        written.extend(super::figure_files(&spectrum_stem));
        written.extend(super::figure_files(&histogram_stem));
    }
    Ok(written)
}

/// The files [`write_validation`] writes into `dir` (`record`: the measurement is a record, not
/// a statistics table; `plots`: with the figures), known before the run for
/// [`crate::fsio::check_output_files`].
pub fn files(dir: &Path, record: bool, plots: bool) -> Vec<PathBuf> {
    let mut files = vec![dir.join("validation.json"), dir.join("validation.csv")];
    if record {
        files.push(dir.join("validation_force.csv"));
        if plots {
            for stem in [
                "validation_force",
                "validation_spectrum",
                "validation_histogram",
            ] {
                files.extend(super::figure_files(&dir.join(stem)));
            }
        }
    }
    files
}

/// Writes every file of a validation: `validation.json`, `validation.csv`, and for a record
/// `validation_force.csv` and (with `plots`) `validation_force`, `validation_spectrum`,
/// `validation_histogram` `.svg`/`.png`.
pub fn write_validation(
    dir: &Path,
    case: &crate::case::Case,
    v: &crate::validation::Validation,
    plots: bool,
) -> Result<(), OutputError> {
    write_validation_json(dir, &v.result)?;
    write_validation_csv(dir, &v.result)?;
    let Some(s) = &v.signals else {
        return Ok(());
    };
    write_validation_force_csv(dir, s)?;
    if plots {
        let speed = v.result.speed_kmh;
        let max_hz = spectrum_plot_max_hz(case);
        let fig = validation_force_figure(&v.result, s);
        super::plot::write_line_figure(&fig, &dir.join("validation_force"), 1200, 600)?;
        let marks = passing_frequencies(
            speed,
            case.line.span_length,
            crate::validation::joint_spacing(case),
            max_hz,
        );
        let fig = spectrum_figure(
            format!(
                "PSD of the filtered contact force at {} km/h (Welch, Hann, 3 half-overlapping segments)",
                speed_label(speed)
            ),
            &[
                ("measured".into(), &s.measured_spectrum),
                ("simulated".into(), &s.simulated_spectrum),
            ],
            &marks,
            max_hz,
        );
        super::plot::write_line_figure(&fig, &dir.join("validation_spectrum"), 1000, 550)?;
        let fig = histogram_figure(
            format!(
                "Distribution of the filtered contact force at {} km/h",
                speed_label(speed)
            ),
            &[
                (
                    "measured".into(),
                    &s.measured_histogram,
                    &s.measured_statistics,
                ),
                (
                    "simulated".into(),
                    &s.simulated_histogram,
                    &s.simulated_statistics,
                ),
            ],
        );
        super::plot::write_line_figure(&fig, &dir.join("validation_histogram"), 900, 550)?;
    }
    Ok(())
}

/// The `rocs reproduce` report's section on a validation: offset, table, verdict sentence and,
/// for a record, the three figures (in `../validate/`).
pub fn report_blocks(r: &ValidationResult) -> Vec<super::report::Block> {
    use super::report::Block;
    let mut b = vec![Block::Heading(
        1,
        format!(
            "Validation against the measurement {} at {} km/h",
            r.measured_source,
            speed_label(r.speed_kmh)
        ),
    )];
    if let Some(a) = r.alignment.filter(|a| a.searched > 0.0) {
        b.push(Block::Paragraph(format!(
            "The measured record was filtered like the simulated force and aligned with it by cross-correlation \
             within ±{} m: measured position = model position {:+.3} m (correlation {:.3}).",
            a.searched, a.offset, a.correlation
        )));
    }
    let rows = r
        .comparisons
        .iter()
        .map(|c| {
            vec![
                c.statistic.key().to_string(),
                format!("{:.3}", c.measured),
                format!("{:.3}", c.simulated),
                format!("{:+.3}", c.difference),
                c.relative_difference
                    .map_or("-".into(), |d| format!("{:+.1} %", 100.0 * d)),
                criterion_text(c.tolerance, &c.unit),
                verdict_text(c.pass).to_string(),
            ]
        })
        .collect();
    b.push(Block::Table(
        [
            "statistic",
            "measured",
            "simulated",
            "difference",
            "relative",
            "criterion",
            "verdict",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    ));
    b.push(Block::Paragraph(format!(
        "{} The criteria and their source are in docs/validation.md.",
        verdict_sentence(r)
    )));
    if r.record.is_some() {
        for (file, caption) in [
            (
                "validation_force.svg",
                "Measured and simulated filtered contact force, aligned",
            ),
            ("validation_spectrum.svg", "Their spectra (Welch PSD)"),
            ("validation_histogram.svg", "Their distributions"),
        ] {
            b.push(Block::Figure(format!("../validate/{file}"), caption.into()));
        }
    }
    b
}

/// One sentence on the verdict, computed from the comparisons.
pub fn verdict_sentence(r: &ValidationResult) -> String {
    let judged = r.comparisons.iter().filter(|c| c.pass.is_some()).count();
    if judged == 0 {
        return "No statistic has a criterion: nothing was judged.".into();
    }
    let failed: Vec<String> = r
        .comparisons
        .iter()
        .filter(|c| c.pass == Some(false))
        .map(|c| {
            let rel = c
                .relative_difference
                .map_or(String::new(), |d| format!(" ({:+.1} %)", 100.0 * d));
            format!(
                "{}{rel} outside {}",
                c.statistic.key(),
                criterion_text(c.tolerance, &c.unit)
            )
        })
        .collect();
    if failed.is_empty() {
        format!("All {judged} judged statistics are within their criteria: validated.")
    } else {
        format!(
            "{} of {judged} judged statistics fail: {}. Not validated.",
            failed.len(),
            failed.join("; ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validation::{Comparison, Statistic};

    fn result(pass: [Option<bool>; 3]) -> ValidationResult {
        let row = |statistic: Statistic, m: f64, s: f64, tol: Option<f64>, pass: Option<bool>| {
            Comparison {
                statistic,
                unit: statistic.unit().into(),
                measured: m,
                simulated: s,
                difference: s - m,
                relative_difference: Some((s - m) / m),
                tolerance: tol.map(Tolerance::Relative),
                pass,
            }
        };
        ValidationResult {
            case_name: "c".into(),
            speed_kmh: 120.0,
            measured_source: "line_test.csv".into(),
            evaluation_window_m: (80.0, 160.0),
            filter_cutoff_hz: 20.0,
            filter_order: 4,
            record: None,
            alignment: None,
            comparisons: vec![
                row(Statistic::Mean, 153.5, 130.4, Some(0.1), pass[0]),
                row(Statistic::Std, 12.2, 11.1, Some(0.2), pass[1]),
                row(Statistic::Max, 184.3, 160.2, None, pass[2]),
            ],
            passed: pass.iter().all(|p| *p != Some(false)),
        }
    }

    #[test]
    fn verdict_sentence_and_report_section_follow_the_comparisons() {
        let r = result([Some(false), Some(true), None]);
        let text = verdict_sentence(&r);
        assert_eq!(
            text,
            "1 of 2 judged statistics fail: mean_N (-15.0 %) outside ±10 %. Not validated."
        );
        let ok = result([Some(true), Some(true), None]);
        assert_eq!(
            verdict_sentence(&ok),
            "All 2 judged statistics are within their criteria: validated."
        );
        let blocks = report_blocks(&r);
        let super::super::report::Block::Table(_, rows) = &blocks[1] else {
            panic!("table expected")
        };
        assert_eq!(rows[0][5], "±10 %");
        assert_eq!(rows[0][6], "FAIL");
        assert_eq!((rows[2][5].as_str(), rows[2][6].as_str()), ("-", "-"));
        // No record: no figures.
        assert!(!blocks
            .iter()
            .any(|b| matches!(b, super::super::report::Block::Figure(..))));
    }

    #[test]
    fn passing_frequencies_are_the_harmonics_of_v_over_l_up_to_the_limit() {
        let marks = passing_frequencies(120.0, 8.0, None, 40.0);
        assert_eq!(marks.len(), 1);
        let f1 = 120.0 / 3.6 / 8.0;
        assert_eq!(marks[0].1.len(), 9);
        for (k, f) in marks[0].1.iter().enumerate() {
            assert!((f - (k + 1) as f64 * f1).abs() < 1e-12);
        }
        let with_joints = passing_frequencies(120.0, 8.0, Some(12.0), 40.0);
        assert_eq!(with_joints.len(), 2);
        assert!((with_joints[1].1[0] - 120.0 / 3.6 / 12.0).abs() < 1e-12);
    }
}
