//! Helpers shared by the integration tests that drive the `rocs` binary.
#![allow(dead_code)] // each test binary uses a subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A small Sobol study of a short line (8 spans, window spans 3–6) at 120 km/h: `rocs` arguments
/// without `--out`, for the space in `space.toml` of the working directory (8 × (D + 2) runs).
pub const SMALL_SOBOL: [&str; 15] = [
    "sensitivity",
    "--space",
    "space.toml",
    "-n",
    "8",
    "--resamples",
    "50",
    "--speed",
    "120",
    "--set",
    "line.n_spans=8",
    "--set",
    "evaluation.first_span=3",
    "--set",
    "evaluation.last_span=6",
];

/// A fresh, empty directory under cargo's test scratch space.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `rocs args` in `dir`.
pub fn rocs(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rocs"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("rocs runs")
}

/// Runs `rocs args` in `dir` with `PATH` set to `path` (so that sbatch is found there or not).
pub fn rocs_with_path(args: &[&str], dir: &Path, path: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rocs"))
        .args(args)
        .current_dir(dir)
        .env("PATH", path)
        .output()
        .expect("rocs runs")
}

/// The standard output of a run that must succeed (its stderr in the failure message).
pub fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
