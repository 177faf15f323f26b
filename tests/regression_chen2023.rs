//! The reference case is pinned: `chen2023` at the paper's discretisation (Δt = 1 ms, 8
//! elements per span, set explicitly so that a change of the defaults does not move the pin)
//! must keep giving the results recorded in `tests/reference/chen2023/` by rocs 0.1.0 at commit
//! e9c1955 (before the wave-2 work), to 1e-12 relative. Made with:
//!
//! ```sh
//! P="--set simulation.time_step=0.001 --set line.elements_per_span=8"
//! rocs simulate $P --no-plots --out sim
//! rocs sensitivity $P -n 16 --space paper5 --speed 90,150 --out sob
//! rocs sweep $P --space paper5 --steps 5 --speed 120 --out sw
//! # regenerated for issue 13, which changes the optimisers on purpose (initial design without
//! # box corners shared by all methods, the NN-GA's committee and trust region, EGO added,
//! # CMA-ES started from the design's best point), and again for the final polish phase of
//! # every method, EGO's Matérn-3/2 kernel and NN-GA's global exploration (same issue); the
//! # other files are unchanged:
//! rocs optimize $P --speed 120 --budget 70 --out opt
//! ```
//!
//! All four were regenerated with the commands above for issue 12, which allows a faster solver
//! whose results move when they stay converged: the substitutions, the predictor's product and
//! the Newmark update became fused multiply-adds (one rounding where there were two), in the
//! single run and the lock-step kernels alike. Against the previous pin that moved the
//! statistics by at most 2.7e-12 relative, the sweep by 7.8e-12 and the Sobol indices by up to
//! 5.7e-11 (S1 of the fifth variable, −0.109); NN-GA's and CMA-ES's optima by about 3e-12.
//! EGO's search is not stable under such changes: the maximum of its acquisition is decided by
//! differences of that size, its 30th evaluation (5th iteration) landed at another point
//! (objective 9.71275840 instead of 9.71275857) and it went on by another path, to 3.931
//! instead of 4.108. Every test of
//! convergence, physics and bit-for-bit equality between the kernels passed unchanged.
//!
//! Regenerated again for issue 12 in session 10 (`tools/repin.sh`, which runs the commands above
//! and the default's below), when the response to a unit contact force became a combination
//! of columns of `K̂⁻¹` solved once per node (`solver::unit_response`) instead of a local solve
//! of `K̂ s = N(x)` every step: the same response to rounding (tested against the full solve).
//! Against the session-9 pin: statistics at most 1.9e-12 relative (the minimum at 150 km/h),
//! the sweep 6.8e-12, the Sobol indices 3.3e-10 relative on the near-zero S1 of the fourth
//! variable (−0.0090; 2.9e-12 absolute), the converged default's statistics 7.4e-12 (σ at 90
//! km/h); NN-GA's and DIRECT's optima 3.4e-12. EGO again took another path: 3.886 instead of
//! 3.931 at the end of its 70 evaluations.
//!
//! Regenerated again for issue 12 in session 20 (`tools/repin.sh`), when a run alone began to
//! spread its rail's solve over the SIMD lanes (`solver::partitioned`: 8 partitions joined
//! through a Schur complement, another order of the same elimination; tested against the
//! sequential solve, within the spread of the rail numbered from its other end). A study's
//! runs are solved sequentially, as before: the Sobol indices and the sweep did not change, to
//! the byte. Against the session-10 pin: the statistics at most 4.9e-12 relative (the minimum
//! at 150 km/h), the converged default's 2.1e-11 (σ at 120 km/h); CMA-ES's optimum 1.1e-12.
//! NN-GA's and EGO's searches took other paths from differences of that size (their first
//! simulations agree to 3e-12): NN-GA ended at 4.524 instead of 4.554, EGO at 4.151 instead of
//! 3.886.
//!
//! Regenerated again for issue 12 in session 22 (`tools/repin.sh`), when the partitioned rail
//! of a run alone began to step Newmark's average acceleration in two vectors (`u`, `v`; the
//! acceleration eliminated through the equation of motion, `solver::partitioned`'s module
//! docs; the same scheme, other rounding). Studies are solved as before: the Sobol indices and
//! the sweep did not change, to the byte. Against the session-20 pin: the statistics at most
//! 9.7e-12 relative (the filtered minimum at 150 km/h, 36.3596404013 → 36.3596404009 N), σ at
//! most 3.8e-12; the converged default's at most 8.0e-12 (its filtered minimum at 150 km/h);
//! the designs' objectives 1.5e-12; DIRECT's optimum 2.8e-12. NN-GA's and EGO's searches took
//! other paths again: NN-GA ended at 4.554 instead of 4.524, EGO at 4.351 instead of 4.151.
//!
//! Regenerated again for issue 12 in session 25 (`tools/repin.sh`), when the partitioned rail
//! of a run alone began to need one matrix product per step instead of two (its damping split
//! into Rayleigh's `αM + βK` and the supports' dampers, so that the stiffness part goes through
//! the effective matrix without a solve: `solver::partitioned`'s module docs; the same scheme,
//! other rounding). Studies are solved as before: the Sobol indices and the sweep did not
//! change, to the byte. Against the session-22 pin: the statistics at most 4.0e-12 relative
//! (the filtered minimum at 150 km/h, 36.3596404009 → 36.3596404011 N), σ at most 2.7e-12 (at
//! 120 km/h, which is also the nominal design's objective); the converged default's at most
//! 1.1e-11 (its filtered minimum at 150 km/h, 36.6417253622 → 36.6417253626 N); NN-GA's optimum
//! 2.7e-13 and CMA-ES's 7.5e-13 (same paths). EGO took another path again: 4.134 instead of
//! 4.351.
//!
//! Regenerated again for issue 12 in session 27 (`tools/repin.sh`), when the partitioned
//! rail's correction `x_p = y_p − Z_p x_s` became `y_p − G_p (K̂_ps x_s)` (`Z_p` has rank 3),
//! on the rows where `Z_p` is above 1e-17 of its largest entry instead of 1e-20, and `S⁻¹`'s
//! product two sums per row instead of one (`solver::partitioned`'s module docs; the same
//! elimination, other rounding). Studies are solved as before: the Sobol indices and the sweep
//! did not change, to the byte. Against the session-25 pin: the statistics at most 3.0e-12
//! relative (σ at 120 km/h, 11.06652842682 → 11.06652842685 N, also the nominal design's
//! objective); the converged default's at most 8.7e-12 (σ at 90 km/h, 6.70085315378 →
//! 6.70085315372 N); CMA-ES's best 1.0e-12 (same path). NN-GA and EGO took other paths again:
//! NN-GA ended at 4.586 instead of 4.640, EGO at 4.186 instead of 4.134.
//!
//! `summary.json` keeps its `speeds` and `evaluation_window_m`, `indices.json` its `results`'
//! numbers, `sweep.csv` its numeric columns, `optimum.json` every number (designs, iterations,
//! cost to a common level). Do not regenerate these files to make a change
//! pass: a change that moves them changes the reference case, and needs an issue that says so.

mod util;

use serde_json::Value;
use std::path::Path;
use util::{ok, rocs, scratch};

const PIN: [&str; 4] = [
    "--set",
    "simulation.time_step=0.001",
    "--set",
    "line.elements_per_span=8",
];

fn reference(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference/chen2023")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

/// Every number of `expected` is in `actual` at the same place, to 1e-12 relative; objects in
/// `actual` may have more keys (new outputs are allowed, changed ones are not).
fn assert_numbers_match(expected: &Value, actual: &Value, at: &str) {
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            let (e, a) = (e.as_f64().unwrap(), a.as_f64().unwrap());
            assert!(close(e, a), "{at}: expected {e:e}, got {a:e}");
        }
        (Value::Array(e), Value::Array(a)) => {
            assert_eq!(e.len(), a.len(), "{at}: length");
            for (i, (e, a)) in e.iter().zip(a).enumerate() {
                assert_numbers_match(e, a, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, e) in e {
                let a = a.get(k).unwrap_or_else(|| panic!("{at}.{k}: missing"));
                assert_numbers_match(e, a, &format!("{at}.{k}"));
            }
        }
        // Text (warnings, names) may be reworded; only numbers are pinned.
        (Value::String(_), Value::String(_)) | (Value::Null, Value::Null) => {}
        (Value::Bool(e), Value::Bool(a)) => assert_eq!(e, a, "{at}"),
        (e, a) => panic!("{at}: expected {e}, got {a}"),
    }
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn reference_case_statistics_are_unchanged_at_90_120_150_kmh() {
    let dir = scratch("pin_simulate");
    ok(rocs(
        &[&["simulate", "--no-plots", "--out", "sim"], &PIN[..]].concat(),
        &dir,
    ));
    let expected: Value = serde_json::from_str(&reference("summary.json")).unwrap();
    assert_numbers_match(&expected, &json(&dir.join("sim/summary.json")), "summary");
}

#[test]
fn reference_case_sobol_indices_are_unchanged() {
    let dir = scratch("pin_sobol");
    ok(rocs(
        &[
            &[
                "sensitivity",
                "-n",
                "16",
                "--space",
                "paper5",
                "--speed",
                "90,150",
                "--out",
                "sob",
            ],
            &PIN[..],
        ]
        .concat(),
        &dir,
    ));
    let expected: Value = serde_json::from_str(&reference("indices_paper5_n16.json")).unwrap();
    assert_numbers_match(&expected, &json(&dir.join("sob/indices.json")), "indices");
}

#[test]
fn reference_case_sweep_is_unchanged() {
    let dir = scratch("pin_sweep");
    ok(rocs(
        &[
            &[
                "sweep", "--space", "paper5", "--steps", "5", "--speed", "120", "--out", "sw",
            ],
            &PIN[..],
        ]
        .concat(),
        &dir,
    ));
    let read = |text: &str| -> Vec<std::collections::HashMap<String, String>> {
        let mut r = csv::Reader::from_reader(text.as_bytes());
        r.deserialize().map(|row| row.unwrap()).collect()
    };
    let expected = read(&reference("sweep_paper5_120.csv"));
    let actual = read(&std::fs::read_to_string(dir.join("sw/sweep.csv")).unwrap());
    assert_eq!(expected.len(), actual.len(), "sweep rows");
    for (i, (e, a)) in expected.iter().zip(&actual).enumerate() {
        for column in ["value", "speed_kmh", "std_N", "mean_N", "max_N", "min_N"] {
            let (e, a): (f64, f64) = (e[column].parse().unwrap(), a[column].parse().unwrap());
            assert!(
                close(e, a),
                "sweep row {i} {column}: expected {e:e}, got {a:e}"
            );
        }
        assert_eq!(e["parameter"], a["parameter"], "sweep row {i}");
    }
}

#[test]
fn reference_case_optimum_is_unchanged() {
    let dir = scratch("pin_optimum");
    ok(rocs(
        &[
            &[
                "optimize", "--speed", "120", "--budget", "70", "--out", "opt",
            ],
            &PIN[..],
        ]
        .concat(),
        &dir,
    ));
    let expected: Value =
        serde_json::from_str(&reference("optimum_paper5_120_budget70.json")).unwrap();
    assert_numbers_match(&expected, &json(&dir.join("opt/optimum.json")), "optimum");
}

/// The converged default (issue 12: `time_step = "auto"`, 0.5 ms here, and 10 elements per
/// span) is pinned too, in `tests/reference/default/summary.json`: its values at 90, 120 and
/// 150 km/h, made by `rocs simulate --no-plots` (its `speeds` and `evaluation_window_m` kept)
/// with the code of the branch that changed the default, and regenerated with the fused
/// operations above (largest change 9.8e-12 relative, σ at 90 km/h, the case nearest a
/// resonance) and with the unit responses from columns (7.4e-12, the same σ). They differ from the chen2023 pin above by the discretisation only (README,
/// "Results on the reference case").
#[test]
fn converged_default_statistics_are_unchanged_at_90_120_150_kmh() {
    let dir = scratch("pin_default");
    ok(rocs(&["simulate", "--no-plots", "--out", "sim"], &dir));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/default/summary.json");
    assert_numbers_match(
        &json(&path),
        &json(&dir.join("sim/summary.json")),
        "summary",
    );
}
