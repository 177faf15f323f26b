//! The `rocs` binary end to end: outputs, exit codes, and one clear error per class of bad
//! input with no partial outputs.

mod util;

use util::{ok, rocs, scratch};

/// A short line so that the runs take milliseconds.
const SHORT: [&str; 6] = [
    "--set",
    "line.n_spans=10",
    "--set",
    "evaluation.first_span=4",
    "--set",
    "evaluation.last_span=7",
];

#[test]
fn simulate_writes_summary_csv_and_plots() {
    let dir = scratch("simulate_outputs");
    let mut args = vec!["simulate", "--speed", "90,150", "--out", "res"];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("σ [N]") && stdout.contains("150"),
        "{stdout}"
    );
    let res = dir.join("res");
    for f in [
        "summary.json",
        "contact_force_90.csv",
        "contact_force_150.csv",
        "contact_force.svg",
        "contact_force.png",
        "statistics.svg",
        "statistics.png",
    ] {
        assert!(res.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(res.join("contact_force_90.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "time_s,position_m,contact_force_raw_N,contact_force_filtered_N,rail_displacement_at_contact_m,panhead_displacement_m"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["speeds"][1]["speed_kmh"], 150.0);
    assert!(summary["speeds"][0]["std_N"].as_f64().unwrap() > 0.0);
    assert_eq!(summary["case"]["line"]["n_spans"], 10);
    assert!(summary["rocs_version"].is_string());
}

/// A second run at fewer speeds removes the files of the speed it no longer has, and no file
/// of the user's that only starts like one of rocs's.
#[test]
fn simulate_removes_its_stale_files_but_no_others() {
    let dir = scratch("simulate_stale");
    let res = dir.join("res");
    let run = |speeds: &str| {
        let mut args = vec!["simulate", "--speed", speeds, "--no-plots", "--out", "res"];
        args.extend(SHORT);
        ok(rocs(&args, &dir));
    };
    run("90,150");
    let mine = [
        "contact_force_measured.csv",
        "spectrum_paper.svg",
        "histogram_notes.png",
        "contact_force_150.csv.bak",
    ];
    for f in mine {
        std::fs::write(res.join(f), "keep").unwrap();
    }
    run("90");
    assert!(res.join("contact_force_90.csv").is_file());
    for gone in [
        "contact_force_150.csv",
        "spectrum_150.csv",
        "histogram_150.csv",
    ] {
        assert!(!res.join(gone).exists(), "{gone} should be removed");
    }
    for f in mine {
        assert_eq!(std::fs::read_to_string(res.join(f)).unwrap(), "keep", "{f}");
    }
}

#[test]
fn case_prints_the_commented_reference_case_that_parses_back() {
    let dir = scratch("case_roundtrip");
    let out = rocs(&["case"], &dir);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("# Bending rigidity EI"));
    std::fs::write(dir.join("my.toml"), &text).unwrap();
    let mut args = vec![
        "simulate",
        "--case",
        "my.toml",
        "--speed",
        "120",
        "--no-plots",
    ];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn modes_lists_rail_pantograph_and_span_passing_frequencies() {
    let dir = scratch("modes");
    let out = rocs(&["modes", "--speed", "120", "--json", "modes.json"], &dir);
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("v/L") && stdout.contains("Pantograph"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("modes.json")).unwrap()).unwrap();
    let f = json["speeds"][0]["span_passing_frequency_Hz"]
        .as_f64()
        .unwrap();
    assert!((f - 120.0 / 3.6 / 8.0).abs() < 1e-12);
}

/// Runs a bad `simulate` and checks: exit status 2, one error line naming `needle`, no outputs.
fn rejected(name: &str, args: &[&str], files: &[(&str, &str)], needle: &str) {
    let dir = scratch(name);
    for (f, text) in files {
        std::fs::write(dir.join(f), text).unwrap();
    }
    let mut all = vec!["simulate", "--out", "res"];
    all.extend(args);
    let out = rocs(&all, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{name}: `{needle}` not in {stderr}"
    );
    assert!(!dir.join("res").exists(), "{name}: partial outputs written");
}

#[test]
fn a_discretisation_check_past_a_size_limit_is_refused_before_any_run() {
    // The Python audit of session 14: the runs at the speed went first (10 s), then exit 1.
    let start = std::time::Instant::now();
    rejected(
        "check_limit",
        &[
            "--check-discretisation",
            "--speed",
            "0.00768",
            "--set",
            "line.n_spans=2",
            "--set",
            "evaluation.first_span=1",
            "--set",
            "evaluation.last_span=2",
            "--set",
            "line.elements_per_span=2",
            "--set",
            "simulation.time_step=0.0005",
        ],
        &[],
        "finer discretisation for the check: `simulation.time_step` = 0.00025: too small",
    );
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
}

#[test]
fn non_positive_or_non_finite_values_are_rejected_by_name() {
    rejected(
        "mass",
        &["--set", "pantograph.masses[0]=0"],
        &[],
        "`pantograph.masses[0]` = 0: must be > 0",
    );
    rejected(
        "stiffness",
        &["--set", "rail.bending_stiffness=inf"],
        &[],
        "`rail.bending_stiffness` = inf",
    );
    rejected(
        "length",
        &["--set", "line.span_length=-8"],
        &[],
        "`line.span_length` = -8: must be > 0",
    );
    rejected(
        "speed",
        &["--speed", "0"],
        &[],
        "`simulation.speeds_kmh[0]` = 0: must be > 0",
    );
    rejected(
        "step",
        &["--set", "simulation.time_step=-1e-3"],
        &[],
        "`simulation.time_step` = -0.001",
    );
    rejected(
        "nan",
        &["--set", "contact.stiffness=nan"],
        &[],
        "`contact.stiffness` = NaN: must be a finite number",
    );
}

#[test]
fn a_repeated_speed_is_rejected() {
    rejected(
        "repeated_speed",
        &["--speed", "120,90,120"],
        &[],
        "`simulation.speeds_kmh[2]` = 120: repeats simulation.speeds_kmh[0]",
    );
}

/// An `--out` that cannot be a folder is refused before any simulation, exit 2, and nothing
/// is written (before, the run failed at its end with exit 1 and partial outputs).
#[test]
fn an_output_path_that_is_a_file_is_rejected_before_the_runs() {
    let dir = scratch("out_is_a_file");
    std::fs::write(dir.join("afile"), "mine").unwrap();
    for out in ["afile", "afile/sub"] {
        let o = rocs(&["simulate", "--speed", "120", "--out", out], &dir);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out}: {stderr}");
        assert!(
            stderr.contains("--out") && stderr.contains("not a folder"),
            "{stderr}"
        );
        assert!(o.stdout.is_empty(), "{out}: nothing simulated");
    }
    assert_eq!(std::fs::read_to_string(dir.join("afile")).unwrap(), "mine");
    // A folder where simulate writes a file: refused before the runs too, nothing written.
    std::fs::create_dir_all(dir.join("out/histogram_120.csv")).unwrap();
    let o = rocs(&["simulate", "--speed", "120", "--out", "out"], &dir);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("histogram_120.csv") && stderr.contains("a folder is there"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_dir(dir.join("out")).unwrap().count(), 1);
}

/// `rocs modes` refuses a rail too large for its dense eigenproblem before building it,
/// naming the field and its range (it used to exhaust the memory and panic).
#[test]
fn modes_refuses_a_rail_too_large_for_its_eigenproblem() {
    let dir = scratch("modes_too_large");
    let o = rocs(
        &["modes", "--speed", "120", "--set", "line.n_spans=10000"],
        &dir,
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("`line.n_spans` = 10000") && stderr.contains("3000 unknowns"),
        "{stderr}"
    );
    let o = rocs(&["modes", "--speed", "120", "--harmonics", "0"], &dir);
    assert_eq!(o.status.code(), Some(2), "harmonics 0 refused");
}

/// A space file that cannot be read is bad input (exit 2), like one that does not parse.
#[test]
fn a_missing_space_file_is_bad_input() {
    let dir = scratch("missing_space");
    let o = rocs(
        &[
            "sweep",
            "--speed",
            "120",
            "--space",
            "missing.toml",
            "--out",
            "s",
        ],
        &dir,
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("missing.toml"), "{stderr}");
    assert!(!dir.join("s").exists());
    let o = rocs(&["merge", "--out", "m", "nosuchdir"], &dir);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!dir.join("m").exists(), "merge wrote nothing");
}

#[test]
fn a_time_step_too_coarse_for_the_filter_band_is_rejected() {
    rejected(
        "coarse",
        &["--set", "simulation.time_step=0.01"],
        &[],
        "too coarse for the 20 Hz band",
    );
}

#[test]
fn an_evaluation_window_outside_the_line_is_rejected() {
    rejected(
        "window",
        &["--set", "evaluation.last_span=40"],
        &[],
        "`evaluation.last_span` = 40: must be an integer in 11..=30",
    );
}

#[test]
fn malformed_toml_and_unknown_keys_are_rejected() {
    rejected(
        "malformed",
        &["--case", "bad.toml"],
        &[("bad.toml", "[rail\nbeam = 3\n")],
        "bad.toml: malformed TOML",
    );
    rejected(
        "unknown",
        &["--case", "typo.toml"],
        &[("typo.toml", "[rail]\nbending_stifness = 2e5\n")],
        "unknown key `rail.bending_stifness`; allowed here:",
    );
    rejected(
        "unknown-set",
        &["--set", "pantograph.mass=3"],
        &[],
        "unknown key `pantograph.mass`",
    );
    rejected(
        "missing-file",
        &["--case", "nope.toml"],
        &[],
        "cannot read case file nope.toml",
    );
}

#[test]
fn a_numerical_blow_up_is_reported_with_time_and_position() {
    let dir = scratch("blowup");
    let mut args = vec![
        "simulate",
        "--out",
        "res",
        "--set",
        "simulation.newmark_beta=0.01",
    ];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("numerical blow-up at t =") && stderr.contains("x ="),
        "{stderr}"
    );
    assert!(!dir.join("res").exists());
}

#[test]
fn simulate_piped_into_head_exits_quietly_without_a_panic() {
    use std::io::BufRead;
    let dir = scratch("epipe");
    let mut args = vec!["simulate", "--speed", "90", "--no-plots", "--out", "res"];
    args.extend(SHORT);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rocs"))
        .args(&args)
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap(); // then the pipe is closed, as `head -1` does
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(first.starts_with("rocs "), "{first}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn modes_text_claims_only_what_it_computes() {
    let dir = scratch("modes_text");
    let out = rocs(&["modes", "--json", "m.json"], &dir);
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stdout.contains("σ rises"), "{stdout}");
    assert!(stdout.contains("frequency coincidences"), "{stdout}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("m.json")).unwrap()).unwrap();
    // Each coincidence speed printed is one where k·v/L equals the mode, computed here again.
    let l = m["span_length_m"].as_f64().unwrap();
    let coincidences = m["coincidences"].as_array().unwrap();
    assert!(!coincidences.is_empty(), "{m}");
    for c in coincidences {
        let (v, k, f) = (
            c["speed_kmh"].as_f64().unwrap(),
            c["harmonic"].as_f64().unwrap(),
            c["mode_Hz"].as_f64().unwrap(),
        );
        assert!((k * v / 3.6 / l - f).abs() < 1e-9 * f);
        assert!(stdout.contains(&format!("{v:.0} km/h")), "{stdout}");
    }
}

#[test]
fn reproduce_into_a_folder_of_another_case_is_refused_before_any_stage() {
    let dir = scratch("reproduce_other_case");
    std::fs::create_dir_all(dir.join("K")).unwrap();
    std::fs::write(
        dir.join("K/stages.json"),
        r#"{"simulate": {"key": "0000000000000000", "wall_s": 1.0, "command": "simulate"}}"#,
    )
    .unwrap();
    let out = rocs(
        &[
            "reproduce",
            "--quick",
            "--out",
            "K",
            "--set",
            "damping.alpha=0.02",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another case"));
    assert!(!dir.join("K/simulate").exists(), "no stage ran");
}

#[test]
fn reproduce_into_a_folder_of_another_rocs_version_is_refused_before_any_stage() {
    // A finished stage, and a study journal left by an interrupted stage, each from another
    // version: neither is reused or resumed, and nothing runs.
    let marker =
        r#"{"modes": {"key": "0", "wall_s": 1.0, "command": "modes", "rocs_version": "0.0.1"}}"#;
    let journal = "{\"rocs_journal\":2,\"rocs_version\":\"0.0.1\",\"fingerprint\":\"0\",\
                   \"jobs\":1,\"shard\":null,\"spec\":{}}\n";
    for (name, file, text) in [
        ("stage", "V/stages.json", marker),
        ("journal", "V/sweep/journal.jsonl", journal),
    ] {
        let dir = scratch(&format!("reproduce_other_version_{name}"));
        std::fs::create_dir_all(dir.join("V/sweep")).unwrap();
        std::fs::write(dir.join(file), text).unwrap();
        let out = rocs(&["reproduce", "--quick", "--out", "V"], &dir);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        let this = env!("CARGO_PKG_VERSION");
        assert!(
            stderr.contains(&format!("made by rocs 0.0.1 and this is rocs {this}")),
            "{name}: {stderr}"
        );
        assert!(!dir.join("V/simulate").exists(), "{name}: no stage ran");
        assert_eq!(std::fs::read_to_string(dir.join(file)).unwrap(), text);
    }
}

#[test]
fn reproduce_refuses_a_folder_or_file_in_the_way_before_any_stage() {
    // The report is written last, after every stage: a folder in its way must be found first.
    for (name, in_the_way, is_folder) in [
        ("report", "R/report/index.html", true),
        ("simulate", "R/simulate", false),
        ("validation", "R/validate/validation.json", true),
    ] {
        let dir = scratch(&format!("reproduce_in_the_way_{name}"));
        let path = dir.join(in_the_way);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        if is_folder {
            std::fs::create_dir(&path).unwrap();
        } else {
            std::fs::write(&path, "not a folder").unwrap();
        }
        std::fs::write(dir.join("m.toml"), "speed_kmh = 120\nmean_N = 120\n").unwrap();
        let mut args = vec!["reproduce", "--quick", "--out", "R"];
        if name == "validation" {
            args.extend(["--measured", "m.toml"]);
        }
        let out = rocs(&args, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(in_the_way.rsplit('/').next().unwrap()),
            "{stderr}"
        );
        assert!(!dir.join("R/stages.json").exists(), "{name}: no stage ran");
        assert!(!dir.join("R/modes").exists(), "{name}: no stage ran");
    }
}

#[test]
fn a_second_optimize_removes_the_first_ones_stale_files_but_no_others() {
    let dir = scratch("optimize_stale");
    std::fs::create_dir_all(dir.join("o")).unwrap();
    for f in ["iterations_150_direct.csv", "cross_speed.svg", "notes.txt"] {
        std::fs::write(dir.join("o").join(f), "old").unwrap();
    }
    let mut args = vec![
        "optimize", "--speed", "120", "--method", "direct", "--budget", "20", "--out", "o",
    ];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("o/iterations_120_direct.csv").is_file());
    assert!(!dir.join("o/iterations_150_direct.csv").exists());
    assert!(!dir.join("o/cross_speed.svg").exists());
    assert!(dir.join("o/notes.txt").is_file(), "not rocs's file");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("optimum for 120 km/h (rocs direct): Lsp = "),
        "{stdout}"
    );
}

#[test]
fn joint_optimize_shows_the_joint_objective_and_every_speeds_statistics() {
    let dir = scratch("optimize_joint");
    let mut args = vec![
        "optimize",
        "--speed",
        "90,120",
        "--joint",
        "--weights",
        "1,2",
        "--method",
        "direct",
        "--budget",
        "20",
        "--out",
        "o",
    ];
    args.extend(SHORT);
    let out = rocs(&args, &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for h in ["simulations", "objective σ [N]", "σ 90 [N]", "σ 120 [N]"] {
        assert!(stdout.contains(h), "{h}: {stdout}");
    }
    let opt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/optimum.json")).unwrap())
            .unwrap();
    // The objective is the weighted mean of σ at 90 and 120 km/h, weights 1 and 2.
    let designs = opt["designs"].as_array().unwrap();
    assert!(!designs.is_empty(), "{opt}");
    for d in designs {
        let s = |i: usize| d["summaries"][i]["std_N"].as_f64().unwrap();
        let expected = (s(0) + 2.0 * s(1)) / 3.0;
        assert!((d["objective"].as_f64().unwrap() - expected).abs() < 1e-12 * expected);
    }
}

/// A path that never ends (`/dev/zero`) given as a case, a space, a wire profile or a
/// measured record is refused once rocs has read its cap (`fsio::read_capped`), with exit 2
/// and nothing written; it used to fill the memory.
#[cfg(target_os = "linux")]
#[test]
fn an_endless_input_file_is_refused_at_its_size_cap() {
    let dir = scratch("endless_input");
    std::fs::write(
        dir.join("profiled.toml"),
        "[irregularity]\nprofile = \"/dev/zero\"\n",
    )
    .unwrap();
    // A space is read as a file when its name ends in `.toml`.
    std::os::unix::fs::symlink("/dev/zero", dir.join("endless.toml")).unwrap();
    let cases: [&[&str]; 4] = [
        &["simulate", "--case", "/dev/zero", "--out", "res"],
        &["simulate", "--case", "profiled.toml", "--out", "res"],
        &[
            "sweep",
            "--speed",
            "120",
            "--space",
            "endless.toml",
            "--out",
            "res",
        ],
        &["validate", "--measured", "/dev/zero", "--out", "res"],
    ];
    for args in cases {
        let o = rocs(args, &dir);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("MiB, the most rocs reads from such a file"),
            "{args:?}: {stderr}"
        );
        assert!(!dir.join("res").exists(), "{args:?}: wrote outputs");
    }
}

/// Runs a bad command in a fresh folder holding `files` and checks: exit status 2, every one of
/// `needles` in the error, nothing on standard output, nothing written in the folder.
fn refused(name: &str, args: &[&str], files: &[(&str, &str)], needles: &[&str]) {
    let dir = scratch(name);
    for (f, text) in files {
        std::fs::write(dir.join(f), text).unwrap();
    }
    util::refused_in(&dir, args, needles);
}

/// A measured record whose header names the column to read twice is refused, naming it
/// (the first of the two used to be read silently).
#[test]
fn validate_refuses_a_duplicated_column_in_the_record() {
    let rows: String = (0..3000)
        .map(|i| format!("{},100,90\n", i as f64 * 0.05))
        .collect();
    for (name, header, column, at) in [
        (
            "dup_force",
            "position_m,force_N,force_N",
            "force column \"force_N\"",
            "columns 2 and 3",
        ),
        (
            "dup_position",
            "position_m,force_N,position_m",
            "position or time column \"position_m\"",
            "columns 1 and 3",
        ),
    ] {
        refused(
            name,
            &[
                "validate",
                "--speed",
                "120",
                "--measured",
                "m.csv",
                "--out",
                "res",
            ],
            &[("m.csv", &format!("{header}\n{rows}"))],
            &["m.csv", column, "appears more than once", at],
        );
    }
}

/// `--x-column` and `--force-column` naming one column read the force as its own abscissa
/// (refused now), and a NaN speed of the measurement got "speed NaN km/h is not a speed of the
/// case" with no word of what a speed must be; both refused, by name, before any work.
#[test]
fn validate_refuses_one_column_for_both_and_a_speed_that_is_not_a_number() {
    let rows: String = (0..3000)
        .map(|i| format!("{},100\n", i as f64 * 0.05))
        .collect();
    let record = format!("position_m,force_N\n{rows}");
    let files = [("m.csv", record.as_str())];
    refused(
        "same_column",
        &[
            "validate",
            "--speed",
            "120",
            "--measured",
            "m.csv",
            "--x-column",
            "force_N",
            "--force-column",
            "force_N",
            "--out",
            "res",
        ],
        &files,
        &[
            "m.csv",
            "\"force_N\"",
            "both the position or time column and the force column",
        ],
    );
    for (name, args) in [
        (
            "validate_nan_speed",
            &[
                "validate",
                "--speed",
                "nan",
                "--measured",
                "m.csv",
                "--out",
                "res",
            ][..],
        ),
        (
            "reproduce_nan_speed",
            &[
                "reproduce",
                "--measured",
                "m.csv",
                "--measured-speed",
                "NaN",
                "--out",
                "res",
            ][..],
        ),
        (
            "validate_zero_speed",
            &[
                "validate",
                "--speed",
                "0",
                "--measured",
                "m.csv",
                "--out",
                "res",
            ][..],
        ),
    ] {
        refused(
            name,
            args,
            &files,
            &[
                "must be a finite number > 0 km/h",
                "one of the case's: 90, 120, 150",
            ],
        );
    }
}

/// A tolerance beyond its range is refused before the simulation, naming the key, the value
/// and the ranges (`{ relative = 1e308 }` used to be shown as `±inf %` in validation.csv).
#[test]
fn validate_refuses_a_tolerance_out_of_its_range() {
    let table = "speed_kmh = 120\nmean_N = 110\nstd_N = 15\n";
    for (name, criterion, needles) in [
        (
            "tolerance_relative",
            "std_N = { relative = 1e308 }",
            &[
                "c.toml: std_N = { relative = 1e308 }",
                "FRACTION in [0, 10] (up to 1000 %)",
            ][..],
        ),
        (
            "tolerance_absolute",
            "contact_loss_pct = { absolute = 1e308 }",
            &[
                "contact_loss_pct = { absolute = 1e308 }",
                "VALUE in [0, 100] %",
            ][..],
        ),
    ] {
        refused(
            name,
            &[
                "validate",
                "--measured",
                "m.toml",
                "--criteria",
                "c.toml",
                "--out",
                "res",
            ],
            &[("m.toml", table), ("c.toml", criterion)],
            needles,
        );
    }
}

/// `optimize --weights` without `--joint` was silently ignored, and a budget or a number of
/// seeds without bound ran without end: each is refused before any simulation, by name.
#[test]
fn optimize_refuses_weights_without_joint_and_unbounded_counts() {
    let base = ["optimize", "--speed", "120", "--out", "res"];
    for (name, extra, needles) in [
        (
            "weights_without_joint",
            &["--weights", "1"][..],
            &["--weights", "--joint"][..],
        ),
        (
            "budget_too_large",
            &["--budget", "1000000000"][..],
            &["`budget` = 1000000000: must be at most 10000"][..],
        ),
        (
            "repeats_too_large",
            &["--repeats", "1000000"][..],
            &["`repeats` = 1000000: must be in 1..=100"][..],
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        refused(name, &args, &[], needles);
    }
    // The bounds are stated in --help.
    let help = ok(rocs(&["optimize", "--help"], &scratch("optimize_help")));
    assert!(
        help.contains("1 to 10000")
            && help.contains("1 to 100:")
            && help.contains("only with --joint"),
        "{help}"
    );
}

/// `modes --json` naming a folder used to compute and print, then fail on the write (exit 1);
/// `--count` beyond the rail's modes listed fewer, silently. Both are refused before the
/// eigen-solve, by name.
#[test]
fn modes_refuses_a_json_folder_and_a_count_beyond_the_rails_modes() {
    let short = ["modes", "--speed", "120", "--set", "line.n_spans=22"];
    for (name, extra, needles) in [
        (
            "modes_json_dot",
            &["--json", "."][..],
            &["--json .: is a folder, not a file name"][..],
        ),
        (
            "modes_json_parent_file",
            &["--json", "afile/m.json"][..],
            &["--json afile/m.json: cannot be created, its parent afile is not a folder"][..],
        ),
        (
            "modes_count",
            &["--count", "10000"][..],
            &[
                "`count` = 10000: must be in 1..=442",
                "has 442 bending modes",
            ][..],
        ),
        (
            "modes_count_one_over",
            &["--count", "443"][..],
            &["`count` = 443: must be in 1..=442"][..],
        ),
    ] {
        let args: Vec<&str> = short.iter().chain(extra).copied().collect();
        refused(name, &args, &[("afile", "mine")], needles);
    }
    // All of them may be listed.
    let dir = scratch("modes_count_all");
    let mut args = short.to_vec();
    args.extend(["--count", "442"]);
    let out = ok(rocs(&args, &dir));
    assert!(out.contains("first 442 bending modes"), "{out}");
}
