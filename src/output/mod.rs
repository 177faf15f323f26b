//! Formatting of finished results: text tables, CSV, JSON and plots. Computes nothing.
//!
//! Every file is written to a temporary name in its directory and renamed into place, so an
//! interrupted run never leaves a half-written file under the final name.

pub mod comparison;
pub mod optimum;
pub mod plot;
pub mod report;
pub mod reproduction;
pub mod simulate;
pub mod sobol;
pub mod sweep;
pub mod table;
pub mod validation;

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Failures while writing outputs.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Occurs when a file or directory cannot be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Occurs when a plot cannot be drawn.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// Occurs when CSV encoding fails.
    #[error("CSV: {0}")]
    Csv(String),
    /// Occurs when the spectrum or histogram of a run cannot be computed.
    #[error(transparent)]
    Spectrum(#[from] crate::signal::spectrum::SpectrumError),
}

/// Writes `bytes` to `path` atomically (see [`crate::fsio::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    crate::fsio::write_atomic(path, bytes).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a JSON value, pretty-printed, atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(value).expect("results serialise to JSON");
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Writes a CSV file from a header and columns of equal length, atomically.
pub fn write_columns_csv(
    path: &Path,
    header: &[&str],
    columns: &[&[f64]],
) -> Result<(), OutputError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| OutputError::Csv(e.to_string());
    w.write_record(header).map_err(csv_err)?;
    let rows = columns.first().map_or(0, |c| c.len());
    let mut record = Vec::with_capacity(columns.len());
    for r in 0..rows {
        record.clear();
        record.extend(columns.iter().map(|c| c[r].to_string()));
        w.write_record(&record).map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| OutputError::Csv(e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Writes rows of a serialisable struct as CSV (a header from its field names), atomically.
pub fn write_csv_rows<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<(), OutputError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| OutputError::Csv(e.to_string()))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| OutputError::Csv(e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Writes a CSV file from a header and rows of cells, atomically.
pub fn write_records_csv(
    path: &Path,
    header: &[String],
    rows: &[Vec<String>],
) -> Result<(), OutputError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| OutputError::Csv(e.to_string());
    w.write_record(header).map_err(csv_err)?;
    for r in rows {
        w.write_record(r).map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| OutputError::Csv(e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Removes the files of `dir` that a command writes (`owned` says which names) but that this
/// run did not write (`written`): a command owns its files in its folder, never the others'.
pub fn remove_stale(
    dir: &Path,
    owned: impl Fn(&str) -> bool,
    written: &[PathBuf],
) -> Result<Vec<PathBuf>, OutputError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(Vec::new());
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_file() && owned(&name) && !written.iter().any(|w| w == &path) {
            std::fs::remove_file(&path).map_err(|source| OutputError::Io {
                path: path.clone(),
                source,
            })?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// Whether `name` is `<prefix><speed><suffix>` with `<speed>` a label that [`speed_label`]
/// writes and `<suffix>` one of `suffixes`: the name of a file rocs writes per speed. The stale
/// files a command removes are matched with it, so that a user's file that merely starts the
/// same way (`contact_force_measured.csv`) is never touched.
pub fn is_speed_file(name: &str, prefix: &str, suffixes: &[&str]) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else {
        return false;
    };
    suffixes.iter().any(|suffix| {
        rest.strip_suffix(suffix).is_some_and(|label| {
            label
                .parse::<f64>()
                .is_ok_and(|v| v.is_finite() && v > 0.0 && speed_label(v) == label)
        })
    })
}

/// `<stem>.svg` and `<stem>.png`, the files a figure writes.
pub fn figure_files(stem: &Path) -> [PathBuf; 2] {
    let with = |ext: &str| {
        let mut s = stem.as_os_str().to_owned();
        s.push(ext);
        PathBuf::from(s)
    };
    [with(".svg"), with(".png")]
}

/// A number for people: 210000000 → "2.1e8", 0.00012 → "1.2e-4", 12.5 → "12.5".
pub fn readable(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{x:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{x:.4e}");
        let (m, e) = s.split_once('e').expect("exponent");
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// A speed as it appears in file names: `90`, `92.5`.
pub fn speed_label(speed_kmh: f64) -> String {
    format!("{speed_kmh}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_files_are_told_from_names_that_only_start_the_same_way() {
        let csv = [".csv"];
        assert!(is_speed_file(
            "contact_force_120.csv",
            "contact_force_",
            &csv
        ));
        assert!(is_speed_file(
            "contact_force_92.5.csv",
            "contact_force_",
            &csv
        ));
        for other in [
            "contact_force_measured.csv",
            "contact_force_.csv",
            "contact_force_120.csv.bak",
            "contact_force_0120.csv",
            "contact_force_-5.csv",
            "contact_force_inf.csv",
            "contact_force_120.svg",
        ] {
            assert!(!is_speed_file(other, "contact_force_", &csv), "{other}");
        }
        assert!(is_speed_file(
            "spectrum_90.png",
            "spectrum_",
            &[".csv", ".svg", ".png"]
        ));
    }

    #[test]
    fn readable_numbers_drop_trailing_zeros_and_use_exponents_for_large_ones() {
        assert_eq!(readable(210000000.0), "2.1e8");
        assert_eq!(readable(12.5), "12.5");
        assert_eq!(readable(0.00012), "1.2e-4");
        assert_eq!(readable(110.0), "110");
    }

    #[test]
    fn atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("rocs-output-test-{}", std::process::id()));
        let path = dir.join("a.csv");
        write_columns_csv(&path, &["x_m", "f_N"], &[&[1.0, 2.0], &[3.5, 4.0]]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "x_m,f_N\n1,3.5\n2,4\n"
        );
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
