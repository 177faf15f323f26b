//! Trust at the edges (issue 10): one writer per study folder, hostile values in scripts,
//! parameters that cannot be studied, values that cannot be computed.

mod util;

use std::path::Path;
use std::process::Output;
use util::{ok, rocs, scratch};

const SPACE: &str =
    "[[parameter]]\npath = \"rail.bending_stiffness\"\nname = \"EI\"\nrange_pct = 20\n";

/// A small Sobol study: 8 × (1 + 2) = 24 runs of a short line.
fn sensitivity(dir: &Path, out: &str) -> Output {
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let mut args = util::SMALL_SOBOL.to_vec();
    args.extend(["--out", out]);
    rocs(&args, dir)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn r10_3_second_writer_of_a_study_folder_is_refused() {
    let dir = scratch("edges_lock");
    // This test process holds the folder's lock, as a running `rocs sensitivity` would.
    let study = dir.join("study");
    let held = rocs::study::batch::lock(&study, None).unwrap();
    let out = sensitivity(&dir, "study");
    let msg = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("study") && msg.contains("another rocs process"),
        "{msg}"
    );
    assert!(
        !study.join("journal.jsonl").exists(),
        "nothing written by the refused process"
    );
    drop(held);
    ok(sensitivity(&dir, "study"));
    assert!(study.join("indices.csv").is_file());
}

/// A sweep of 41 × 3 runs into `study/`, long enough to be still running when a second starts.
const LONG_SWEEP: [&str; 15] = [
    "sweep",
    "--space",
    "space.toml",
    "--steps",
    "41",
    "--speed",
    "90,120,150",
    "--out",
    "study",
    "--set",
    "line.n_spans=8",
    "--set",
    "evaluation.first_span=3",
    "--set",
    "evaluation.last_span=6",
];

#[test]
fn r10_3_two_rocs_processes_on_one_folder_one_is_refused() {
    let dir = scratch("edges_lock_two");
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    // The first runs a study long enough to be still running when the second starts.
    let first = std::process::Command::new(env!("CARGO_BIN_EXE_rocs"))
        .args(LONG_SWEEP)
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let journal = dir.join("study/journal.jsonl");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !journal.exists() {
        assert!(
            std::time::Instant::now() < deadline,
            "first study never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let second = rocs(&[&LONG_SWEEP[..], &["--resume"]].concat(), &dir);
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", stderr(&first));
    let msg = stderr(&second);
    eprintln!("second writer: {:?}: {msg}", second.status.code());
    if second.status.success() {
        // Only possible if the first finished before the second started: then the second
        // resumed a complete journal and recomputed nothing.
        assert!(msg.contains("this session: 0 runs"), "{msg}");
    } else {
        assert_eq!(second.status.code(), Some(2), "{msg}");
        assert!(msg.contains("another rocs process"), "{msg}");
    }
    // Either way no record is duplicated: 41 steps × 1 parameter × 3 speeds.
    let text = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(text.lines().count(), 1 + 41 * 3);
}

#[test]
fn r10_14_values_that_cannot_be_computed_are_refused_naming_the_field() {
    let dir = scratch("edges_bounds");
    // (assignment, field the message must name)
    let cases = [
        ("pantograph.static_force=1e308", "pantograph.static_force"),
        ("pantograph.static_force=1e6", "pantograph.static_force"),
        ("evaluation.filter_cutoff=1e-6", "evaluation.filter_cutoff"),
        (
            "evaluation.filter_cutoff=1e-300",
            "evaluation.filter_cutoff",
        ),
        ("rail.bending_stiffness=1e308", "rail.bending_stiffness"),
        ("rail.bending_stiffness=1e-300", "rail.bending_stiffness"),
        ("rail.shear_stiffness=1e-300", "rail.shear_stiffness"),
        ("rail.mass_per_length=1e300", "rail.mass_per_length"),
        ("supports.radius=1e3", "supports"),
        ("supports.height=1e-5", "supports"),
        ("damping.beta=1e300", "damping.beta"),
        (
            "pantograph.stiffnesses[0]=1e300",
            "pantograph.stiffnesses[0]",
        ),
        ("pantograph.masses[1]=1e-300", "pantograph.masses[1]"),
    ];
    for (set, field) in cases {
        let out = rocs(
            &["simulate", "--speed", "120", "--set", set, "--out", "o"],
            &dir,
        );
        let msg = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{set}: {msg}");
        assert!(msg.contains(&format!("`{field}")), "{set}: {msg}");
        assert!(
            !msg.contains("NaN") && !msg.contains("positive definite"),
            "{set}: {msg}"
        );
        assert!(!dir.join("o").exists(), "{set}: wrote outputs");
    }
}
