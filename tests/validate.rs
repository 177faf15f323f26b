//! `rocs validate` and the spectra/histograms of `rocs simulate`, end to end.
//!
//! Without measured data in the repository, the "measurement" is made here: a rocs run on a
//! perturbed case (static force changed) plus seeded noise, written as CSV in the documented
//! formats, then validated against the unperturbed case. The expected measured statistics are
//! those of the perturbed run (the noise is small after the 20 Hz filter), the expected
//! simulated ones those of the unperturbed run, and the expected verdicts follow from the
//! default criteria applied to those two, computed here.

mod util;

use rand::{Rng, SeedableRng};
use rocs::case::{Case, CaseTree};
use rocs::simulation::{self, Run};
use std::io::Write;
use std::path::Path;
use util::{rocs, scratch};

const SPEED: f64 = 120.0;

fn case_with(static_force: Option<f64>) -> Case {
    let mut tree = CaseTree::reference();
    if let Some(f) = static_force {
        tree.set("pantograph.static_force", toml::Value::Float(f))
            .unwrap();
    }
    tree.build().unwrap()
}

fn run(static_force: Option<f64>) -> Run {
    simulation::run(&case_with(static_force), SPEED).unwrap()
}

/// The run's raw force plus uniform noise on ±`noise` N (seeded).
fn noisy_force(run: &Run, noise: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    run.history
        .contact_force
        .iter()
        .map(|f| f + rng.gen_range(-noise..noise))
        .collect()
}

fn write_csv(path: &Path, header: &str, x: &[f64], f: &[f64]) {
    let mut text = format!("# synthetic line test\n{header}\n");
    for (a, b) in x.iter().zip(f) {
        text.push_str(&format!("{a},{b}\n"));
    }
    std::fs::write(path, text).unwrap();
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn row<'a>(v: &'a serde_json::Value, key: &str) -> &'a serde_json::Value {
    v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["statistic"] == key)
        .unwrap_or_else(|| panic!("no row {key}"))
}

fn code(out: &std::process::Output) -> i32 {
    out.status.code().unwrap()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn simulate_writes_a_spectrum_whose_integral_is_the_variance_and_a_histogram() {
    let dir = scratch("validate-simulate-views");
    let out = rocs(&["simulate", "--speed", "120", "--out", "o"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    for f in [
        "spectrum_120.csv",
        "spectrum_120.svg",
        "spectrum_120.png",
        "histogram_120.csv",
        "histogram_120.svg",
        "histogram_120.png",
    ] {
        assert!(dir.join("o").join(f).is_file(), "{f}");
    }
    let r = run(None);
    let window = r.window.clone();
    let raw = &r.history.contact_force[window.clone()];
    let var = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
    };

    let mut reader = csv::Reader::from_path(dir.join("o/spectrum_120.csv")).unwrap();
    assert_eq!(
        reader.headers().unwrap(),
        vec![
            "frequency_Hz",
            "psd_raw_N2_per_Hz",
            "psd_filtered_N2_per_Hz"
        ]
    );
    let rows: Vec<[f64; 3]> = reader
        .deserialize::<(f64, f64, f64)>()
        .map(|r| {
            let (a, b, c) = r.unwrap();
            [a, b, c]
        })
        .collect();
    // Segments of half the window: M = 1200, M/2 + 1 bins, Δf = fs / M.
    assert_eq!(rows.len(), window.len() / 2 / 2 + 1);
    let df = rows[1][0] - rows[0][0];
    assert!((df - 1000.0 / 1200.0).abs() < 1e-12);
    let raw_integral: f64 = rows.iter().map(|r| r[1]).sum::<f64>() * df;
    let filtered_integral: f64 = rows.iter().map(|r| r[2]).sum::<f64>() * df;
    // Parseval for Welch's estimate, computed here without an FFT: the integral is the mean
    // over the three half-overlapping segments of the Hann-weighted variance
    // Σ (w x̃)² / Σ w² (x̃ the de-meaned segment).
    let weighted_variance = |x: &[f64]| {
        let m = x.len() / 2;
        let w: Vec<f64> = (0..m)
            .map(|n| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / m as f64).cos())
            .collect();
        let w2: f64 = w.iter().map(|v| v * v).sum();
        let segments = [0, m / 2, m];
        segments
            .iter()
            .map(|&s| {
                let seg = &x[s..s + m];
                let mean = seg.iter().sum::<f64>() / m as f64;
                seg.iter()
                    .zip(&w)
                    .map(|(v, w)| (w * (v - mean)).powi(2))
                    .sum::<f64>()
                    / w2
            })
            .sum::<f64>()
            / 3.0
    };
    let filtered = &r.filtered_force[window.clone()];
    let raw_err = (raw_integral / weighted_variance(raw) - 1.0).abs();
    let filtered_err = (filtered_integral / weighted_variance(filtered) - 1.0).abs();
    eprintln!(
        "Parseval, 120 km/h: raw {raw_err:.1e}, filtered {filtered_err:.1e}; integral / σ²: raw {:.4}, filtered {:.4}",
        raw_integral / var(raw),
        filtered_integral / r.summary.statistics.std.powi(2)
    );
    // Measured 3.4e-15: Parseval holds to rounding.
    assert!(raw_err < 1e-13 && filtered_err < 1e-13);
    // Against the plain variance the estimate differs: this force is not stationary over the
    // window (the panhead's free vibration beats with the span forcing), and the Hann weights
    // favour the middle of the segments. The difference is bounded, not zero.
    let ratio = filtered_integral / r.summary.statistics.std.powi(2);
    assert!(ratio > 0.5 && ratio < 2.0, "{ratio}");

    let mut reader = csv::Reader::from_path(dir.join("o/histogram_120.csv")).unwrap();
    assert_eq!(
        reader.headers().unwrap(),
        vec![
            "bin_lower_N",
            "bin_upper_N",
            "count",
            "density_per_N",
            "normal_density_per_N"
        ]
    );
    let bins: Vec<(f64, f64, usize, f64, f64)> = reader.deserialize().map(|r| r.unwrap()).collect();
    assert_eq!(bins.iter().map(|b| b.2).sum::<usize>(), window.len());
    let s = &r.summary.statistics;
    assert_eq!(bins[0].0, s.min);
    assert_eq!(bins[bins.len() - 1].1, s.max);
    let area: f64 = bins.iter().map(|b| b.3 * (b.1 - b.0)).sum();
    assert!((area - 1.0).abs() < 1e-9);

    // A later run at other speeds removes the spectra and histograms of 120 km/h.
    let out = rocs(
        &["simulate", "--speed", "90", "--out", "o", "--no-plots"],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.join("o/spectrum_90.csv").is_file());
    for f in ["spectrum_120.csv", "spectrum_120.svg", "histogram_120.png"] {
        assert!(!dir.join("o").join(f).exists(), "{f} is stale");
    }
    // The normal column is the normal density of the run's mean and σ.
    let (lo, hi, _, _, normal) = bins[bins.len() / 2];
    let c = 0.5 * (lo + hi);
    let expected = (-0.5 * ((c - s.mean) / s.std).powi(2)).exp()
        / (s.std * (2.0 * std::f64::consts::PI).sqrt());
    assert!((normal / expected - 1.0).abs() < 1e-12);
}

/// Expected verdict with the default criteria, computed here from the two runs.
fn default_verdicts(
    measured: &Run,
    simulated: &Run,
) -> Vec<(&'static str, f64, f64, Option<bool>)> {
    let (m, s) = (&measured.summary.statistics, &simulated.summary.statistics);
    let rel = |tol: f64, a: f64, b: f64| Some((b - a).abs() <= tol * a.abs());
    vec![
        ("mean_N", m.mean, s.mean, rel(0.10, m.mean, s.mean)),
        ("std_N", m.std, s.std, rel(0.20, m.std, s.std)),
        ("max_N", m.max, s.max, None),
        ("min_N", m.min, s.min, None),
        (
            "stat_max_N",
            m.stat_max,
            s.stat_max,
            rel(0.20, m.stat_max, s.stat_max),
        ),
        (
            "stat_min_N",
            m.stat_min,
            s.stat_min,
            rel(0.20, m.stat_min, s.stat_min),
        ),
        ("contact_loss_pct", 0.0, 0.0, None),
    ]
}

/// Validates `file` against the reference case and checks the table against the perturbed
/// (`measured`) and reference (`simulated`) runs; returns the JSON.
fn check_validation(
    dir: &Path,
    file: &str,
    extra: &[&str],
    measured: &Run,
    simulated: &Run,
    expected_offset: f64,
) -> serde_json::Value {
    let out_dir = format!("v-{file}");
    let mut args = vec![
        "validate",
        "--measured",
        file,
        "--speed",
        "120",
        "--out",
        &out_dir,
    ];
    args.extend_from_slice(extra);
    let out = rocs(&args, dir);
    let verdicts = default_verdicts(measured, simulated);
    let all_pass = verdicts.iter().all(|v| v.3 != Some(false));
    assert_eq!(
        code(&out),
        if all_pass { 0 } else { 3 },
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        stderr(&out)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v = json(&dir.join(&out_dir).join("validation.json"));
    assert_eq!(v["passed"], all_pass);
    let offset = v["alignment"]["offset_m"].as_f64().unwrap();
    // Within three simulated sample spacings (v Δt = 0.033 m): the perturbed run is a
    // different signal, so the best match need not be at exactly the true offset.
    assert!(
        (offset - expected_offset).abs() < 0.1,
        "offset {offset}, expected {expected_offset}"
    );
    for (key, m, s, pass) in verdicts {
        let r = row(&v, key);
        // The simulated column is the reference run itself.
        assert!(
            (r["simulated"].as_f64().unwrap() - s).abs() <= 1e-9 * s.abs().max(1.0),
            "{key}"
        );
        // The measured column is the perturbed run, up to the filtered noise: < 0.5 N.
        let got = r["measured"].as_f64().unwrap();
        assert!(
            (got - m).abs() < 0.5,
            "{key}: measured {got}, perturbed run {m}"
        );
        assert_eq!(r["pass"].as_bool(), pass, "{key}");
        if pass == Some(false) {
            assert!(stdout.contains(key) && stdout.contains("FAIL"), "{stdout}");
        }
    }
    for f in [
        "validation.csv",
        "validation_force.csv",
        "validation_force.svg",
        "validation_spectrum.png",
        "validation_histogram.svg",
    ] {
        assert!(dir.join(&out_dir).join(f).is_file(), "{f}");
    }
    // What the check before the run expects to write is exactly what was written.
    let mut written: Vec<_> = std::fs::read_dir(dir.join(&out_dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    written.sort();
    let mut listed = rocs::output::validation::files(&dir.join(&out_dir), true, true);
    listed.sort();
    assert_eq!(written, listed);
    v
}

#[test]
fn synthetic_line_test_passes_with_a_small_perturbation_in_every_record_format() {
    let dir = scratch("validate-synthetic-pass");
    let reference = run(None);
    // Static force 110 → 116 N: the mean rises by ~6 N (5 %), inside the ±10 % criterion.
    let perturbed = run(Some(116.0));
    let margin =
        (perturbed.summary.statistics.mean / reference.summary.statistics.mean - 1.0).abs();
    assert!(margin > 0.03 && margin < 0.07, "{margin}");
    let force = noisy_force(&perturbed, 3.0, 42);
    let h = &perturbed.history;

    // Position [m] and force [N].
    write_csv(
        &dir.join("pos.csv"),
        "position_m,force_N",
        &h.position,
        &force,
    );
    let base = check_validation(&dir, "pos.csv", &[], &perturbed, &reference, 0.0);
    let mean = row(&base, "mean_N");
    let mean_rel = mean["relative_difference"].as_f64().unwrap();
    // docs/validation.md: (simulated − measured) / |measured|, here the reference run's mean
    // against the perturbed one's (the noise moves the measured mean by ≈ 1e-4 of it).
    let (r, p) = (
        reference.summary.statistics.mean,
        perturbed.summary.statistics.mean,
    );
    assert!(
        (mean_rel - (r - p) / p).abs() < 1e-3,
        "{mean_rel} vs {}",
        (r - p) / p
    );
    let (simulated, measured) = (
        mean["simulated"].as_f64().unwrap(),
        mean["measured"].as_f64().unwrap(),
    );
    assert!(
        (mean_rel - (simulated - measured) / measured.abs()).abs() < 1e-12,
        "{mean}"
    );

    // Time [s] and force [kN], gzip-compressed, with a column order and names of its own.
    let kn: Vec<f64> = force.iter().map(|f| f / 1e3).collect();
    let mut text = String::from("force_kN,time_s\n");
    for (t, f) in h.time.iter().zip(&kn) {
        text.push_str(&format!("{f},{t}\n"));
    }
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(text.as_bytes()).unwrap();
    std::fs::write(dir.join("time_kN.csv.gz"), gz.finish().unwrap()).unwrap();
    let v = check_validation(&dir, "time_kN.csv.gz", &[], &perturbed, &reference, 0.0);
    assert_eq!(v["record"]["abscissa"], "time");
    assert_eq!(v["record"]["force_unit"], "kN");

    // Custom column names and --units, and a constant position offset of +2.5 m.
    let shifted: Vec<f64> = h.position.iter().map(|x| x + 2.5).collect();
    write_csv(&dir.join("offset.csv"), "km,F", &shifted, &kn);
    let v = check_validation(
        &dir,
        "offset.csv",
        &["--x-column", "km", "--force-column", "F", "--units", "kN"],
        &perturbed,
        &reference,
        2.5,
    );
    // Same samples, same statistics as the unshifted record, to the offset's sub-sample error.
    for key in ["mean_N", "std_N", "max_N", "min_N"] {
        let a = row(&v, key)["measured"].as_f64().unwrap();
        let b = row(&base, key)["measured"].as_f64().unwrap();
        assert!((a - b).abs() < 0.2, "{key}: {a} vs {b}");
    }
}

#[test]
fn synthetic_line_test_fails_the_mean_with_a_large_perturbation() {
    let dir = scratch("validate-synthetic-fail");
    let reference = run(None);
    // Static force 110 → 135 N: the mean rises by ~23 %, outside ±10 %.
    let perturbed = run(Some(135.0));
    let verdicts = default_verdicts(&perturbed, &reference);
    assert_eq!(verdicts[0].3, Some(false), "the mean must fail");
    let force = noisy_force(&perturbed, 3.0, 7);
    write_csv(
        &dir.join("m.csv"),
        "position_m,contact_force_N",
        &perturbed.history.position,
        &force,
    );
    let v = check_validation(&dir, "m.csv", &[], &perturbed, &reference, 0.0);
    assert_eq!(v["passed"], false);
    let csv = std::fs::read_to_string(dir.join("v-m.csv/validation.csv")).unwrap();
    assert!(csv.starts_with(
        "statistic,unit,measured,simulated,difference,relative_difference,criterion,pass\n"
    ));
    assert!(
        csv.contains("mean_N,N,") && csv.contains(",FAIL\n"),
        "{csv}"
    );

    // A criteria file that accepts the mean within 30 % makes the same comparison pass.
    std::fs::write(dir.join("loose.toml"), "mean_N = { relative = 0.30 }\n").unwrap();
    let out = rocs(
        &[
            "validate",
            "--measured",
            "m.csv",
            "--speed",
            "120",
            "--criteria",
            "loose.toml",
            "--no-plots",
            "--out",
            "loose",
        ],
        &dir,
    );
    let v = json(&dir.join("loose/validation.json"));
    let expect_pass = default_verdicts(&perturbed, &reference)
        .iter()
        .all(|r| r.0 == "mean_N" || r.3 != Some(false));
    assert_eq!(
        code(&out),
        if expect_pass { 0 } else { 3 },
        "{}",
        stderr(&out)
    );
    assert_eq!(row(&v, "mean_N")["pass"], true);
    assert_eq!(row(&v, "mean_N")["tolerance"]["relative"], 0.3);
}

#[test]
fn statistics_table_is_compared_with_uplift_and_criteria() {
    let dir = scratch("validate-table");
    let r = run(None);
    let s = &r.summary.statistics;
    let uplift = r.summary.max_support_uplift.unwrap();
    // σ 30 % above the simulation (fails ±20 %), mean 5 % above (passes), uplift equal.
    std::fs::write(
        dir.join("measured.toml"),
        format!(
            "speed_kmh = 120\nmean_N = {}\nstd_N = {}\nmax_support_uplift_m = {uplift}\n",
            s.mean * 1.05,
            s.std * 1.3
        ),
    )
    .unwrap();
    let out = rocs(
        &["validate", "--measured", "measured.toml", "--out", "o"],
        &dir,
    );
    assert_eq!(code(&out), 3, "{}", stderr(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("1 of 3 judged statistics fail: std_N"),
        "{stdout}"
    );
    let v = json(&dir.join("o/validation.json"));
    let mut written: Vec<_> = std::fs::read_dir(dir.join("o"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    written.sort();
    let mut listed = rocs::output::validation::files(&dir.join("o"), false, true);
    listed.sort();
    assert_eq!(written, listed);
    assert_eq!(v["comparisons"].as_array().unwrap().len(), 3);
    assert_eq!(row(&v, "mean_N")["pass"], true);
    assert_eq!(row(&v, "std_N")["pass"], false);
    assert_eq!(row(&v, "max_support_uplift_m")["pass"], true);
    let rel = row(&v, "std_N")["relative_difference"].as_f64().unwrap();
    assert!((rel - (1.0 / 1.3 - 1.0)).abs() < 1e-12, "{rel}");
    assert!(v["alignment"].is_null() && v["record"].is_null());
    assert!(!dir.join("o/validation_force.csv").exists());
}

/// Every bad input: exit 2, a message naming the problem, nothing written.
#[test]
fn bad_inputs_exit_2_and_write_nothing() {
    let dir = scratch("validate-bad");
    let r = run(None);
    let h = &r.history;
    write_csv(
        &dir.join("good.csv"),
        "position_m,force_N",
        &h.position,
        &h.contact_force,
    );
    std::fs::write(dir.join("empty.csv"), "").unwrap();
    std::fs::write(dir.join("header.csv"), "position_m,force_N\n").unwrap();
    write_csv(
        &dir.join("cols.csv"),
        "position_m,f",
        &h.position,
        &h.contact_force,
    );
    let mut nan = h.contact_force.clone();
    nan[500] = f64::NAN;
    write_csv(
        &dir.join("nan.csv"),
        "position_m,force_N",
        &h.position,
        &nan,
    );
    let mut back = h.position.clone();
    back.swap(300, 301);
    write_csv(
        &dir.join("back.csv"),
        "position_m,force_N",
        &back,
        &h.contact_force,
    );
    let n = h.position.partition_point(|&x| x < 100.0);
    write_csv(
        &dir.join("short.csv"),
        "position_m,force_N",
        &h.position[..n],
        &h.contact_force[..n],
    );
    std::fs::write(dir.join("stats.toml"), "speed_kmh = 120\nsigma_N = 10\n").unwrap();
    std::fs::write(dir.join("crit.toml"), "sigma = { relative = 0.2 }\n").unwrap();
    std::fs::write(dir.join("bin.csv"), [0xff, 0xfe, 0x00, 0x01]).unwrap();

    let cases: &[(&[&str], &str)] = &[
        (
            &["--measured", "missing.csv", "--speed", "120"],
            "missing.csv",
        ),
        (&["--measured", "bin.csv", "--speed", "120"], "UTF-8"),
        (&["--measured", "empty.csv", "--speed", "120"], "empty"),
        (&["--measured", "header.csv", "--speed", "120"], "empty"),
        (
            &["--measured", "cols.csv", "--speed", "120"],
            "no force column",
        ),
        (
            &[
                "--measured",
                "good.csv",
                "--speed",
                "120",
                "--x-column",
                "x",
            ],
            "no position or time column \"x\"",
        ),
        (&["--measured", "nan.csv", "--speed", "120"], "line 503"),
        (
            &["--measured", "back.csv", "--speed", "120"],
            "does not increase",
        ),
        (
            &["--measured", "short.csv", "--speed", "120"],
            "evaluation window",
        ),
        (
            &["--measured", "good.csv", "--speed", "100"],
            "100 km/h is not a speed of the case",
        ),
        (&["--measured", "good.csv"], "several speeds"),
        (
            &["--measured", "stats.toml"],
            "unknown statistic \"sigma_N\"",
        ),
        (
            &["--measured", "stats.toml", "--speed", "90"],
            "unknown statistic \"sigma_N\"",
        ),
        (
            &[
                "--measured",
                "good.csv",
                "--speed",
                "120",
                "--criteria",
                "crit.toml",
            ],
            "unknown statistic \"sigma\"",
        ),
        (
            &["--measured", "good.csv", "--speed", "120", "--units", "kN"],
            "named in N",
        ),
        (
            &[
                "--measured",
                "good.csv",
                "--speed",
                "120",
                "--filter",
                "2500",
            ],
            "2500",
        ),
    ];
    for (i, (args, needle)) in cases.iter().enumerate() {
        let out_dir = format!("out{i}");
        let mut full = vec!["validate", "--out", &out_dir];
        full.extend_from_slice(args);
        let out = rocs(&full, &dir);
        let err = stderr(&out);
        assert_eq!(code(&out), 2, "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected {needle:?} in {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!dir.join(&out_dir).exists(), "{args:?} wrote {out_dir}");
    }
    // A folder where validate writes a file: refused before the run, nothing written.
    std::fs::create_dir_all(dir.join("in_the_way/validation_force.csv")).unwrap();
    let out = rocs(
        &[
            "validate",
            "--out",
            "in_the_way",
            "--measured",
            "good.csv",
            "--speed",
            "120",
        ],
        &dir,
    );
    let err = stderr(&out);
    assert_eq!(code(&out), 2, "{err}");
    assert!(err.contains("validation_force.csv"), "{err}");
    assert_eq!(
        std::fs::read_dir(dir.join("in_the_way")).unwrap().count(),
        1
    );
}

/// `rocs reproduce --measured` checks the measurement before its first stage.
#[test]
fn reproduce_rejects_a_bad_measurement_before_any_stage() {
    let dir = scratch("validate-reproduce-bad");
    std::fs::write(dir.join("m.toml"), "speed_kmh = 100\nmean_N = 120\n").unwrap();
    let out = rocs(
        &["reproduce", "--quick", "--measured", "m.toml", "--out", "r"],
        &dir,
    );
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(stderr(&out).contains("100 km/h is not a speed of the case"));
    assert!(!dir.join("r").exists());
}
