//! The study commands end to end: thread-count independence, resume after a kill, shards and
//! merge, and bad input. Short lines and small samples keep each test to seconds.

mod util;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use util::{ok, rocs, scratch};

const SHORT: [&str; 8] = [
    "--set",
    "line.n_spans=8",
    "--set",
    "evaluation.first_span=3",
    "--set",
    "evaluation.last_span=6",
    "--speed",
    "120",
];

const SPACE: &str = "[[parameter]]\npath = \"rail.bending_stiffness\"\nname = \"EI\"\nrange_pct = 20\n\n\
[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n\n\
[[parameter]]\npath = \"rail.mass_per_length\"\nname = \"rhoA\"\nlower = 7.0\nupper = 9.0\ndistribution = \"log-uniform\"\n";

fn sensitivity(dir: &Path, out: &str, extra: &[&str]) -> Output {
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let mut args = vec![
        "sensitivity",
        "--space",
        "space.toml",
        "-n",
        "16",
        "--resamples",
        "50",
        "--out",
        out,
    ];
    args.extend(SHORT);
    args.extend(extra);
    rocs(&args, dir)
}

fn read(path: PathBuf) -> String {
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn sobol_results_do_not_depend_on_the_thread_count() {
    let dir = scratch("threads");
    ok(sensitivity(&dir, "one", &["--threads", "1"]));
    ok(sensitivity(&dir, "two", &["--threads", "2"]));
    for f in [
        "indices.csv",
        "convergence.csv",
        "sample.csv",
        "outputs_120.csv",
    ] {
        assert_eq!(
            read(dir.join("one").join(f)),
            read(dir.join("two").join(f)),
            "{f}"
        );
    }
    // 16 × (3 + 2) runs; the sample follows SALib's layout (A, AB_1..AB_3, B per base point).
    assert_eq!(
        read(dir.join("one/outputs_120.csv")).lines().count(),
        1 + 16 * 5
    );
}

#[test]
fn shards_merged_give_the_same_results_as_one_run() {
    let dir = scratch("shards");
    ok(sensitivity(&dir, "whole", &[]));
    for k in 0..3 {
        let shard = format!("{k}/3");
        let out = ok(sensitivity(&dir, &format!("s{k}"), &["--shard", &shard]));
        assert!(out.contains("rocs merge"), "{out}");
    }
    // Merging an incomplete set is refused, naming what is missing.
    let refused = rocs(&["merge", "--out", "merged", "s0", "s1"], &dir);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("jobs are missing"));
    ok(rocs(&["merge", "--out", "merged", "s0", "s1", "s2"], &dir));
    for f in ["indices.csv", "convergence.csv", "outputs_120.csv"] {
        assert_eq!(
            read(dir.join("whole").join(f)),
            read(dir.join("merged").join(f)),
            "{f}"
        );
    }
    // Shards of another rocs version are refused.
    let shard = dir.join("s2/journal-shard-2-of-3.jsonl");
    let text = read(shard.clone());
    let this = format!("\"rocs_version\":\"{}\"", env!("CARGO_PKG_VERSION"));
    std::fs::write(
        &shard,
        text.replacen(&this, "\"rocs_version\":\"0.0.1\"", 1),
    )
    .unwrap();
    let versions = rocs(&["merge", "--out", "versions", "s0", "s1", "s2"], &dir);
    assert_eq!(versions.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&versions.stderr);
    assert!(stderr.contains("was written by rocs 0.0.1"), "{stderr}");
    assert!(!dir.join("versions").exists());
    std::fs::write(&shard, text).unwrap();
    // Shards of another study are refused.
    ok(sensitivity(
        &dir,
        "other",
        &["--shard", "0/3", "--set", "contact.stiffness=60000"],
    ));
    let mixed = rocs(&["merge", "--out", "mixed", "s1", "s2", "other"], &dir);
    assert_eq!(mixed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&mixed.stderr).contains("another study"));
}

#[test]
fn a_killed_sweep_resumes_without_recomputing_and_gives_the_same_results() {
    let dir = scratch("resume");
    let mut args = vec![
        "sweep",
        "--space",
        "paper5",
        "--steps",
        "5",
        "--threads",
        "1",
    ];
    args.extend(SHORT);
    let reference: Vec<&str> = [&args[..], &["--out", "reference"]].concat();
    ok(rocs(&reference, &dir));

    let interrupted: Vec<&str> = [&args[..], &["--out", "killed"]].concat();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rocs"))
        .args(&interrupted)
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let journal = dir.join("killed/journal.jsonl");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 6 {
        assert!(start.elapsed().as_secs() < 60, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = read(journal.clone()).lines().count() - 1;
    assert!(
        before < 25,
        "the sweep finished before the kill ({before} runs)"
    );

    // Without --resume the journal is not touched.
    let refused = rocs(&interrupted, &dir);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--resume"));

    let resumed: Vec<&str> = [&interrupted[..], &["--resume"]].concat();
    let out = rocs(&resumed, &dir);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("25 runs in the journal"), "{stderr}");
    let fresh = 25 - before;
    assert!(
        stderr.contains(&format!("this session: {fresh} runs")),
        "{stderr}"
    );
    assert_eq!(
        read(journal).lines().count(),
        1 + 25,
        "no run recomputed or lost"
    );
    assert_eq!(
        read(dir.join("reference/sweep.csv")),
        read(dir.join("killed/sweep.csv"))
    );
}

#[test]
fn torn_last_line_is_cut_but_corrupt_or_foreign_journals_are_refused_untouched() {
    let dir = scratch("journal");
    ok(sensitivity(&dir, "a", &[]));
    let journal = dir.join("a/journal.jsonl");
    let text = read(journal.clone());
    let lines: Vec<&str> = text.lines().collect();

    // A crash mid-write: the last line is torn. Resume cuts it and redoes only that job.
    let torn = format!(
        "{}\n{}",
        lines[..10].join("\n"),
        &lines[10][..lines[10].len() / 2]
    );
    std::fs::write(&journal, &torn).unwrap();
    ok(sensitivity(&dir, "a", &["--resume"]));
    assert_eq!(read(journal.clone()).lines().count(), lines.len());

    // Damage in the middle: refused, file unchanged.
    let corrupt = text.replacen(lines[5], "{\"job\": oops", 1);
    std::fs::write(&journal, &corrupt).unwrap();
    let out = sensitivity(&dir, "a", &["--resume"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("corrupt record at line 6"));
    assert_eq!(read(journal.clone()), corrupt);

    // Another study's journal: refused, file unchanged.
    std::fs::write(&journal, &text).unwrap();
    let out = sensitivity(
        &dir,
        "a",
        &["--resume", "--set", "pantograph.static_force=100"],
    );
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("belongs to another study"), "{stderr}");
    // Both slices are named in words (it printed `None` for a journal of the whole study).
    assert!(stderr.matches("the whole study").count() == 2, "{stderr}");
    assert!(!stderr.contains("None"), "{stderr}");
    assert_eq!(read(journal.clone()), text);

    // A journal started by another rocs version: refused, file unchanged (a version may
    // change results, and the fingerprint hashes the specification only).
    let this = format!("\"rocs_version\":\"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(
        text.lines().next().unwrap().contains(&this),
        "{}",
        &text[..200]
    );
    let older = text.replacen(&this, "\"rocs_version\":\"0.0.1\"", 1);
    std::fs::write(&journal, &older).unwrap();
    let out = sensitivity(&dir, "a", &["--resume"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "was started by rocs 0.0.1 and this is rocs {}",
            env!("CARGO_PKG_VERSION")
        )),
        "{stderr}"
    );
    assert_eq!(read(journal.clone()), older);

    // Not a journal at all.
    std::fs::write(&journal, "time_s,force_N\n").unwrap();
    let out = sensitivity(&dir, "a", &["--resume"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a rocs study journal"));
}

#[test]
fn bad_study_input_is_rejected_with_a_clear_message() {
    let dir = scratch("bad_study");
    let cases: [(&str, &str); 4] = [
        (
            "[[parameter]]\npath = \"rail.stifness\"\nrange_pct = 10\n",
            "`rail.stifness`",
        ),
        (
            "[[parameter]]\npath = \"rail.mass_per_length\"\nlower = 9.0\nupper = 9.0\n",
            "lower < upper",
        ),
        (
            "[[parameter]]\npath = \"pantograph.masses[1]\"\nrange_pct = 120\n",
            "a percentage in (0, 100)",
        ),
        (
            "[[parameter]]\npath = \"pantograph.masses[1]\"\nlower = 0.0\nupper = 6.0\n",
            "must be > 0",
        ),
    ];
    for (i, (space, needle)) in cases.iter().enumerate() {
        std::fs::write(dir.join("bad.toml"), space).unwrap();
        let out = rocs(&["sweep", "--space", "bad.toml", "--out", "res"], &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i}: {stderr}");
        assert!(
            stderr.contains(needle),
            "case {i}: `{needle}` not in {stderr}"
        );
        assert!(!dir.join("res").exists());
    }
    // Each bound valid alone, some combinations not (the window's start past its end): found
    // before any run, exit 2, nothing written (the CLI audit of session 14: the study ran,
    // failed 2 of 16 runs and left its journal).
    std::fs::write(
        dir.join("joint.toml"),
        "[[parameter]]\npath = \"evaluation.from_m\"\nlower = 10.0\nupper = 100.0\n\n\
[[parameter]]\npath = \"evaluation.to_m\"\nlower = 50.0\nupper = 160.0\n",
    )
    .unwrap();
    util::refused_in(
        &dir,
        &[
            "sensitivity",
            "--set",
            "evaluation.from_m=40.0",
            "--set",
            "evaluation.to_m=150.0",
            "--space",
            "joint.toml",
            "-n",
            "16",
            "--speed",
            "120",
            "--out",
            "res",
        ],
        &["`sample` = ", "evaluation.to_m = "],
    );
    let out = rocs(&["sensitivity", "--space", "nope", "--out", "res"], &dir);
    assert!(String::from_utf8_lossy(&out.stderr).contains("paper13, paper5"));
    let out = rocs(&["sensitivity", "--output", "rms", "--out", "res"], &dir);
    assert!(String::from_utf8_lossy(&out.stderr).contains("one of std, mean"));
    let out = rocs(&["sweep", "--shard", "3/3", "--out", "res"], &dir);
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 <= K < N"));
    // N not a power of two: a warning, as SALib gives, and the study runs.
    std::fs::write(dir.join("space.toml"), SPACE).unwrap();
    let mut args = vec![
        "sensitivity",
        "--space",
        "space.toml",
        "-n",
        "12",
        "--resamples",
        "20",
        "--out",
        "odd",
    ];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("to be a power of 2"));
}

#[test]
fn optimize_reports_only_verified_simulations_and_is_reproducible() {
    let dir = scratch("optimize");
    let mut args = vec!["optimize", "--budget", "72", "--out", "a"];
    args.extend(SHORT);
    let stdout = ok(rocs(&args, &dir));
    assert!(
        stdout.contains("rocs nn-ga")
            && stdout.contains("rocs direct")
            && stdout.contains("paper Table 2"),
        "{stdout}"
    );
    let csv = read(dir.join("a/optimum.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // The optimisers' designs and the paper's (the loop below re-simulates each).
    assert!(csv.lines().count() >= 4, "{csv}");
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        // Re-simulate the design with `rocs simulate` and compare σ to the last digit.
        let mut sim = vec![
            "simulate".to_string(),
            "--no-plots".into(),
            "--out".into(),
            "check".into(),
        ];
        sim.extend(SHORT.iter().map(|s| s.to_string()));
        for p in [
            "line.span_length",
            "rail.bending_stiffness",
            "rail.mass_per_length",
            "pantograph.masses[0]",
            "pantograph.masses[1]",
        ] {
            sim.push("--set".into());
            sim.push(format!("{p}={}", f[col(p)]));
        }
        let sim: Vec<&str> = sim.iter().map(String::as_str).collect();
        ok(rocs(&sim, &dir));
        let summary: serde_json::Value =
            serde_json::from_str(&read(dir.join("check/summary.json"))).unwrap();
        let sigma = summary["speeds"][0]["std_N"].as_f64().unwrap();
        assert_eq!(sigma.to_string(), f[col("std_N_at_120kmh")], "{}", f[1]);
    }
    // Same seed, same results.
    let again: Vec<&str> = args
        .iter()
        .map(|a| if *a == "a" { "b" } else { a })
        .collect();
    ok(rocs(&again, &dir));
    assert_eq!(csv, read(dir.join("b/optimum.csv")));
    for f in [
        "optimum_std.png",
        "optimised_histories.svg",
        "iterations_120_nn-ga.csv",
        "iterations_120_direct.csv",
    ] {
        assert!(dir.join("a").join(f).is_file(), "{f}");
    }
}

#[test]
fn optimize_rejects_a_zero_or_too_small_budget_and_unknown_variables() {
    let dir = scratch("optimize_bad");
    let out = rocs(&["optimize", "--budget", "0", "--out", "o"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`budget` = 0"));
    let out = rocs(
        &[
            "optimize",
            "--budget",
            "20",
            "--initial",
            "5",
            "--method",
            "nn-ga",
            "--out",
            "o",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("initial design"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(
        dir.join("v.toml"),
        "[[parameter]]\npath = \"pantograph.mass\"\nrange_pct = 10\n",
    )
    .unwrap();
    let out = rocs(&["optimize", "--space", "v.toml", "--out", "o"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pantograph.mass"));
}

/// A study on a case whose measured profile is named relative to the case file, run from
/// another folder: the study's specification carries the case as text, so the profile's path
/// is written absolute (it was read relative to the working folder: "cannot read").
#[test]
fn a_study_finds_the_profile_of_a_case_file_in_another_folder() {
    let dir = scratch("study_profile_elsewhere");
    std::fs::create_dir_all(dir.join("line")).unwrap();
    std::fs::write(
        dir.join("line/profile.csv"),
        "x_m,height_m\n0,0\n100,1e-4\n300,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("line/case.toml"),
        "[irregularity]\nprofile = \"profile.csv\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("space.toml"),
        "[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n\
         [[parameter]]\npath = \"pantograph.masses[1]\"\nname = \"m2\"\nrange_pct = 20\n",
    )
    .unwrap();
    let mut args = vec![
        "sensitivity",
        "-n",
        "8",
        "--space",
        "space.toml",
        "--case",
        "line/case.toml",
        "--out",
        "res",
    ];
    args.extend(SHORT);
    ok(rocs(&args, &dir));
    // The effective case names the file by its absolute path.
    let shown = ok(rocs(&["case", "--case", "line/case.toml"], &dir));
    let expected = std::path::absolute(dir.join("line/profile.csv")).unwrap();
    assert!(
        shown.contains(&format!("profile = {:?}", expected.to_str().unwrap())),
        "{shown}"
    );
}

/// A study interrupted (here: finished) on a measured profile, the profile edited, then
/// resumed: the journal's runs were on the old profile, so the resume is refused and names
/// the file (before session 16 the fingerprint covered the profile's path only, and the
/// resume mixed runs on two profiles). Rewriting the same bytes changes nothing.
#[test]
fn a_resume_after_the_profile_changed_is_refused() {
    let dir = scratch("study_profile_changed");
    let profile = "x_m,height_m\n0,0\n100,1e-4\n300,0\n";
    std::fs::write(dir.join("profile.csv"), profile).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        "[irregularity]\nprofile = \"profile.csv\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("space.toml"),
        "[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n",
    )
    .unwrap();
    let mut args = vec![
        "sweep",
        "--steps",
        "2",
        "--space",
        "space.toml",
        "--case",
        "case.toml",
        "--out",
        "res",
    ];
    args.extend(SHORT);
    ok(rocs(&args, &dir));
    let journal = std::fs::read(dir.join("res/journal.jsonl")).unwrap();
    args.push("--resume");
    // The same bytes written again: the same study, the resume goes on.
    std::fs::write(dir.join("profile.csv"), profile).unwrap();
    ok(rocs(&args, &dir));
    std::fs::write(
        dir.join("profile.csv"),
        "x_m,height_m\n0,0\n100,2e-4\n300,0\n",
    )
    .unwrap();
    util::refused_in(
        &dir,
        &args,
        &["irregularity.profile", "profile.csv", "another study"],
    );
    assert_eq!(
        std::fs::read(dir.join("res/journal.jsonl")).unwrap(),
        journal
    );
}
