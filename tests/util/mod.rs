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

/// Runs `rocs args` in `dir` and checks that it is refused as bad input: exit status 2, every
/// needle in its message, nothing printed on stdout (no work done) and nothing written in
/// `dir`. Returns the message.
pub fn refused_in(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = std::fs::read_dir(dir).unwrap().count();
    let o = rocs(args, dir);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: `{needle}` not in {stderr}"
        );
    }
    assert!(
        o.stdout.is_empty(),
        "{args:?}: work done: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(
        std::fs::read_dir(dir).unwrap().count(),
        before,
        "{args:?}: wrote outputs"
    );
    stderr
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

/// The quasi-static contact force of the case's single pantograph standing at `x`, written
/// here from the contact law, as the reference for runs at walking pace (not rocs's
/// `Interaction::static_contact_force`, which shares its parts with the dynamic run).
///
/// With the pantograph standing still at `x` and everything in static equilibrium:
/// * the chain `K_p z = (F₀ − f) e₁` is a series chain (each spring carries `F₀ − f`), so the
///   panhead is at `z₁ = h (F₀ − f)`, `h = Σ 1/k_i`;
/// * the rail under its constant loads and the upward contact force `f` at `x`:
///   `w(x) = w_g(x) + g(x) f`, with `w_g` the static solution under the constant loads and
///   `g(x)` the displacement at `x` under a unit upward force at `x`;
/// * the standstill reference is the rail at the start point `x₀ = 0` under the constant
///   loads and the pre-load `F₀` there: `w₀ = w_g(0) + F₀ g(0)`;
/// * the law `f = max(0, F₀ + k_c (z₁ − (w(x) − w₀)))` in contact gives
///   `f (1 + k_c (h + g(x))) = F₀ (1 + k_c h) + k_c (w₀ − w_g(x))`.
///
/// The rail's static solves use rocs's stiffness, constant load vector and point-load weights
/// (`statics::displacement`, `RailModel::add_point_load`, `displacement_at`: checked against
/// closed forms elsewhere). For the paper's conventions only: one pantograph, `"standstill"`
/// force reference, interpolated interior, smooth surface (asserted).
pub fn quasi_static_force(case: &rocs::case::Case) -> impl Fn(f64) -> f64 {
    use rocs::assembly::RailModel;
    use rocs::case::{ForceReference, InteriorDeflection};
    use rocs::solver::statics;
    assert!(case.trailing.is_empty() && case.irregularity.is_none());
    assert_eq!(
        case.pantograph.static_force_reference,
        ForceReference::Standstill
    );
    assert_eq!(
        case.line.interior_deflection,
        InteriorDeflection::Interpolated
    );
    let model = RailModel::vertical_from_case(case).unwrap();
    let s = model.structure.clone();
    let wg = statics::displacement(&s, &s.gravity_load).unwrap();
    let compliance = move |x: f64, model: &RailModel| {
        let mut load = vec![0.0; s.gravity_load.len()];
        model.add_point_load(x, 1.0, &mut load);
        model.displacement_at(x, &statics::displacement(&s, &load).unwrap())
    };
    let h: f64 = case.pantograph.stiffnesses.iter().map(|k| 1.0 / k).sum();
    let (f0, kc) = (case.pantograph.static_force, case.contact_stiffness);
    let w0 = model.displacement_at(0.0, &wg) + f0 * compliance(0.0, &model);
    move |x: f64| {
        let f = (f0 * (1.0 + kc * h) + kc * (w0 - model.displacement_at(x, &wg)))
            / (1.0 + kc * (h + compliance(x, &model)));
        assert!(f > 0.0, "the static contact holds at x = {x} ({f} N)");
        f
    }
}
