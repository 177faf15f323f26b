//! The study layer used as a library (no binary): the runners' typed results and their
//! checks. Short lines and small samples keep each test to seconds.

use rocs::study::campaign::{self, CampaignSpec, Method};
use rocs::study::shards;
use rocs::study::sobol_study::{self, SensitivitySpec};
use rocs::study::space::Space;
use rocs::study::sweep::{self, SweepSpec};
use rocs::{CaseTree, NoProgress, Quantity, RunOptions};
use std::path::PathBuf;

fn short_tree() -> CaseTree {
    let mut t = CaseTree::reference();
    for s in [
        "line.n_spans=8",
        "evaluation.first_span=3",
        "evaluation.last_span=6",
    ] {
        t.set_assignment(s).unwrap();
    }
    t
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("lib_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const SPACE: &str =
    "[[parameter]]\npath = \"rail.bending_stiffness\"\nname = \"EI\"\nrange_pct = 20\n\n\
[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n";

fn sobol_spec(tree: &CaseTree) -> SensitivitySpec {
    SensitivitySpec {
        case_toml: tree.to_toml_string(),
        space: Space::from_toml(SPACE, "space", tree).unwrap(),
        base_samples: 16,
        second_order: false,
        scramble_seed: None,
        speeds_kmh: vec![120.0],
        outputs: vec![Quantity::Std],
        resamples: 50,
        conf_level: 0.95,
        bootstrap_seed: 0,
    }
}

fn options(dir: &std::path::Path, resume: bool) -> RunOptions {
    RunOptions {
        dir: dir.to_path_buf(),
        resume,
        ..RunOptions::default()
    }
}

#[test]
fn a_sweep_of_a_parameter_with_nominal_zero_has_finite_change_pct() {
    let tree = short_tree();
    let space = "[[parameter]]\npath = \"supports.damping\"\nlower = 0.0\nupper = 50.0\n";
    let dir = scratch("sweep_zero_nominal");
    let spec = SweepSpec {
        case_toml: tree.to_toml_string(),
        space: Space::from_toml(space, "space", &tree).unwrap(),
        steps: 3,
        speeds_kmh: vec![120.0],
    };
    let result = sweep::run(spec, &options(&dir, false), &NoProgress)
        .unwrap()
        .result
        .unwrap();
    let pct: Vec<f64> = result.points.iter().map(|p| p.change_pct).collect();
    // Relative to the range when the nominal is 0: 0, 50, 100 % of [0, 50].
    assert_eq!(pct, vec![0.0, 50.0, 100.0]);
    rocs::output::sweep::write(&dir, &result).unwrap();
    assert!(dir.join("sweep.png").is_file());
    // The typed result reads back from its JSON unchanged.
    let back: sweep::SweepResult =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(back, result);
}

#[test]
fn a_bad_confidence_level_is_rejected_before_any_simulation() {
    let tree = short_tree();
    let dir = scratch("bad_conf_level");
    let mut spec = sobol_spec(&tree);
    spec.conf_level = 1.5;
    let err = sobol_study::run(spec.clone(), &options(&dir, false), &NoProgress).unwrap_err();
    assert!(
        err.is_input_error() && err.to_string().contains("confidence level"),
        "{err}"
    );
    assert!(!dir.join("journal.jsonl").exists(), "nothing simulated");
    spec.conf_level = 0.95;
    spec.resamples = 0;
    assert!(sobol_study::validate(&spec).unwrap_err().is_input_error());
    // One base sample: unscrambled, its A and B rows are both the origin, every run the same,
    // and the output was reported constant over the space.
    spec.resamples = 50;
    spec.base_samples = 1;
    let err = sobol_study::validate(&spec).unwrap_err();
    assert_eq!(
        err.to_string(),
        "`base samples` = 1: must be at least 2 (a power of two)"
    );
    assert!(err.is_input_error());
    // Two base samples unscrambled: every Sobol' dimension starts 0, 1/2, so the A and B
    // values of each parameter are the same points and its indices would be 0 (the CLI audit
    // of session 14). Scrambled, or with 16 samples here, they differ.
    spec.base_samples = 2;
    let err = sobol_study::validate(&spec).unwrap_err().to_string();
    assert!(
        err.starts_with("`base samples` = 2: must be large enough that the A and B samples differ")
            && err.contains("parameter `EI`"),
        "{err}"
    );
    spec.scramble_seed = Some(7);
    assert!(sobol_study::validate(&spec).is_ok());
    spec.scramble_seed = None;
    spec.base_samples = 16;
    assert!(sobol_study::validate(&spec).is_ok());
}

#[test]
fn analysis_only_options_may_change_on_resume() {
    let tree = short_tree();
    let dir = scratch("analysis_on_resume");
    let spec = sobol_spec(&tree);
    let first = sobol_study::run(spec.clone(), &options(&dir, false), &NoProgress).unwrap();
    assert_eq!(first.stats.fresh, 16 * 4);
    let mut other = spec;
    other.conf_level = 0.9;
    other.resamples = 80;
    other.bootstrap_seed = 3;
    other.outputs = vec![Quantity::Std, Quantity::Max];
    let again = sobol_study::run(other, &options(&dir, true), &NoProgress).unwrap();
    assert_eq!(again.stats.fresh, 0, "no simulation rerun");
    let (a, b) = (first.result.unwrap(), again.result.unwrap());
    assert_eq!(a.results[0].indices.s1, b.results[0].indices.s1);
    assert_ne!(a.results[0].indices.s1_conf, b.results[0].indices.s1_conf);
    assert_eq!(b.results.len(), 2);
    // The contact never leaves the rail here: the contact loss is 0 % in every run, has no
    // indices, and is reported as such while σ is analysed (it stopped the whole analysis
    // before session 12).
    let mut with_loss = sobol_spec(&tree);
    with_loss.outputs = vec![Quantity::ContactLoss, Quantity::Std];
    let c = sobol_study::run(with_loss, &options(&dir, true), &NoProgress)
        .unwrap()
        .result
        .unwrap();
    assert_eq!(c.results.len(), 1);
    assert_eq!(c.results[0].output, Quantity::Std);
    assert_eq!(c.results[0].indices.s1, a.results[0].indices.s1);
    assert_eq!(c.constant_outputs.len(), 1);
    let constant = &c.constant_outputs[0];
    assert_eq!(
        (constant.output, constant.speed_kmh, constant.value),
        (Quantity::ContactLoss, 120.0, 0.0)
    );
    assert!(
        rocs::output::sobol::report(&c).contains("contact loss [%] at 120 km/h: 0 in every run")
    );
    rocs::output::sobol::write(&dir, &c).unwrap();
    let json = std::fs::read_to_string(dir.join("indices.json")).unwrap();
    assert!(json.contains("constant_outputs"), "{json}");
}

#[test]
fn merge_refuses_to_replace_an_existing_journal() {
    let tree = short_tree();
    let base = scratch("merge_refuses");
    let spec = sobol_spec(&tree);
    let mut dirs = Vec::new();
    for k in 0..2 {
        let dir = base.join(format!("shard-{k}"));
        let o = RunOptions {
            dir: dir.clone(),
            shard: Some(rocs::study::batch::Shard { index: k, count: 2 }),
            ..RunOptions::default()
        };
        assert!(sobol_study::run(spec.clone(), &o, &NoProgress)
            .unwrap()
            .result
            .is_none());
        dirs.push(dir);
    }
    let out = base.join("merged");
    // One shard of two: refused, and nothing is created (the lock file was, before session 12).
    let err = shards::merge(&dirs[..1], &out, false).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
    assert!(!out.exists(), "an incomplete merge writes nothing");
    let (merged, n) = shards::merge(&dirs, &out, false).unwrap();
    assert_eq!(n, 64);
    assert!(matches!(merged, shards::Merged::Sobol(_)));
    let before = std::fs::read(out.join("journal.jsonl")).unwrap();
    let err = shards::merge(&dirs, &out, false).unwrap_err();
    assert!(
        err.is_input_error() && err.to_string().contains("never overwritten"),
        "{err}"
    );
    assert_eq!(before, std::fs::read(out.join("journal.jsonl")).unwrap());
    // Forced: the old journal is moved aside, not deleted.
    shards::merge(&dirs, &out, true).unwrap();
    assert_eq!(
        before,
        std::fs::read(out.join("journal.jsonl.old-1")).unwrap()
    );
    let status = shards::status(
        &base,
        2,
        &rocs::study::batch::inspect(&dirs[0].join("journal-shard-0-of-2.jsonl"))
            .unwrap()
            .header
            .fingerprint,
    )
    .unwrap();
    assert!(status.iter().all(|s| *s == shards::ShardStatus::Complete));
}

#[test]
fn a_finished_study_reruns_with_force_and_keeps_the_old_journal() {
    let tree = short_tree();
    let dir = scratch("force_rerun");
    let spec = sobol_spec(&tree);
    sobol_study::run(spec.clone(), &options(&dir, false), &NoProgress).unwrap();
    let old = std::fs::read(dir.join("journal.jsonl")).unwrap();
    assert!(
        sobol_study::run(spec.clone(), &options(&dir, false), &NoProgress)
            .unwrap_err()
            .is_input_error()
    );
    let forced = RunOptions {
        force: true,
        ..options(&dir, false)
    };
    let again = sobol_study::run(spec, &forced, &NoProgress).unwrap();
    assert_eq!(again.stats.fresh, 64);
    assert_eq!(old, std::fs::read(dir.join("journal.jsonl.old-1")).unwrap());
}

#[test]
fn optimize_initial_is_checked_as_the_help_says_and_reaches_the_nn_ga() {
    let tree = short_tree();
    let mut spec = CampaignSpec {
        case_toml: tree.to_toml_string(),
        space: Space::from_toml(SPACE, "space", &tree).unwrap(),
        speeds_kmh: vec![120.0],
        quantity: Quantity::Std,
        joint: false,
        weights: Vec::new(),
        method: Method::NnGa,
        budget: 20,
        initial: 20,
        initial_design: rocs::study::optimise::InitialDesign::Lhs,
        repeats: 1,
        seed: 0,
    };
    // "at least what the NN-GA's committee needs and below --budget"
    let err = campaign::validate(&spec).unwrap_err();
    assert!(
        err.is_input_error() && err.to_string().contains("initial design"),
        "{err}"
    );
    spec.initial = 6;
    assert!(
        campaign::validate(&spec).is_err(),
        "below the 7 a 5-network committee needs"
    );
    spec.initial = 7;
    assert!(campaign::validate(&spec).is_ok());
    // The default is the method's: DIRECT on one variable needs D + 2 = 3 points, not the
    // NN-GA's 7 (a budget of 6 was refused for an initial design it did not need); a budget
    // too small for the method names the budget and the smallest that works.
    let one: Space = Space::from_toml(
        "[[parameter]]\npath = \"pantograph.masses[0]\"\nname = \"m1\"\nrange_pct = 20\n",
        "space",
        &tree,
    )
    .unwrap();
    assert_eq!(campaign::default_initial(Method::Direct, 1, 6), 3);
    assert_eq!(campaign::default_initial(Method::Both, 1, 20), 7);
    assert_eq!(campaign::default_initial(Method::NnGa, 5, 100), 25);
    let small = CampaignSpec {
        space: one,
        method: Method::Direct,
        budget: 6,
        initial: campaign::default_initial(Method::Direct, 1, 6),
        ..spec.clone()
    };
    assert!(campaign::validate(&small).is_ok());
    let err = campaign::validate(&CampaignSpec {
        budget: 3,
        ..small.clone()
    })
    .unwrap_err();
    assert!(
        err.is_input_error()
            && err
                .to_string()
                .starts_with("`budget` = 3: must be at least 4: the method needs an initial design of 3 points for D = 1"),
        "{err}"
    );
    spec.initial = 10;
    spec.budget = 14;
    let result = campaign::run(&spec, &NoProgress).unwrap();
    // The NN-GA's first iteration comes after its initial design of 10 points.
    let rocs::study::campaign::MethodLog::NnGa { iterations } = &result.optimisers[0].optimisers[0]
    else {
        panic!("an NN-GA log")
    };
    assert_eq!(iterations[0].surrogate.samples, 10);
}

/// `Case::time_steps`, the cost by which a study groups its runs, is the number of steps a run
/// takes (its summary's `time_steps`), at several speeds and span lengths.
#[test]
fn time_steps_estimate_the_length_of_a_run() {
    for (span, speed) in [(8.0, 120.0), (6.4, 90.0), (9.6, 150.0), (8.0, 250.0)] {
        let mut tree = short_tree();
        tree.set("line.span_length", toml::Value::Float(span))
            .unwrap();
        let case = tree.build().unwrap();
        let run = rocs::simulation::run(&case, speed).unwrap();
        let estimate = case.time_steps(speed);
        assert!(
            (estimate - run.summary.time_steps as f64).abs() <= 1.0,
            "span {span} m, {speed} km/h: estimate {estimate}, run {}",
            run.summary.time_steps
        );
    }
}

/// A study's run stops once its statistics are final (`Extent::Statistics`: the last
/// pantograph out of the window plus the zero-phase filter's memory), and gives the whole run's
/// summary but for its number of steps, to 1e-12 relative as issue 12 requires of a faster
/// method: on the full reference case at the paper's speeds and beyond, with a second
/// pantograph, with the causal filter, and on the metro line. The raw contact forces are the
/// same bits; the filter's backward pass starts from another end, and its recursion (poles at
/// 0.976) keeps the difference at the level of its rounding noise instead of letting it decay
/// to zero: measured, at most 2.2e-14 relative. Cut where the filter has forgotten only to
/// 1e-3 instead of 1e-16, the mean at 60 km/h moves by 7e-9 relative: the test can fail.
/// The whole runs are solved as a study's lanes solve them (`run_many` with `Extent::Line`:
/// sequentially); `simulation::run` spreads a run's solve over the lanes and gives them to
/// rounding (≈ 1e-11, `a_run_gives_the_sequential_run_to_rounding`).
#[test]
fn a_study_run_stops_when_its_statistics_are_final_with_the_whole_runs_statistics() {
    use rocs::simulation::{self, Extent};
    let reference = CaseTree::reference();
    let with = |sets: &[&str]| {
        let mut t = reference.clone();
        for s in sets {
            t.set_assignment(s).unwrap();
        }
        t.build().unwrap()
    };
    let metro = CaseTree::from_file(std::path::Path::new("examples/cases/metro.toml"))
        .unwrap()
        .build()
        .unwrap();
    let runs = [
        (with(&[]), 60.0),
        (with(&[]), 90.0),
        (with(&[]), 120.0),
        (with(&[]), 150.0),
        (with(&[]), 250.0),
        (
            with(&["pantograph.trailing = [{ distance = 40.0 }]"]),
            120.0,
        ),
        (with(&["evaluation.filter = \"causal\""]), 120.0),
        (metro, 120.0),
    ];
    let cut = simulation::run_many(&runs, Extent::Statistics);
    let whole = simulation::run_many(&runs, Extent::Line);
    let mut worst = 0.0f64;
    for (((case, v), cut), whole) in runs.iter().zip(cut).zip(whole) {
        let whole = whole.unwrap().summary;
        let cut = cut.unwrap().summary;
        let end = simulation::statistics_end(case, *v).unwrap();
        assert!(
            end < case.line.length(),
            "{} at {v}: ends at {end} m",
            case.name
        );
        assert!(cut.time_steps < whole.time_steps);
        let numbers = |s: &rocs::simulation::SpeedSummary| -> Vec<f64> {
            let mut s = s.clone();
            s.time_steps = 0;
            let text = serde_json::to_string(&s).unwrap();
            fn walk(v: &serde_json::Value, out: &mut Vec<f64>) {
                match v {
                    serde_json::Value::Number(n) => out.push(n.as_f64().unwrap()),
                    serde_json::Value::Array(a) => a.iter().for_each(|v| walk(v, out)),
                    serde_json::Value::Object(o) => o.values().for_each(|v| walk(v, out)),
                    _ => {}
                }
            }
            let mut out = Vec::new();
            walk(&serde_json::from_str(&text).unwrap(), &mut out);
            out
        };
        let (a, b) = (numbers(&cut), numbers(&whole));
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            let rel = if x == y { 0.0 } else { (x - y).abs() / y.abs() };
            worst = worst.max(rel);
            assert!(rel <= 1e-12, "{} at {v} km/h: {x} against {y}", case.name);
        }
    }
    eprintln!("largest relative difference: {worst:e}");
}

/// `output::simulate::files`, which the check before the runs uses, lists exactly what
/// `output::simulate::write` writes, with and without the figures.
#[test]
fn the_files_of_simulate_are_known_before_the_runs() {
    use rocs::output::simulate as files;
    let mut tree = short_tree();
    tree.set_assignment("simulation.speeds_kmh=[120, 92.5]")
        .unwrap();
    let case = tree.build().unwrap();
    let runs = rocs::simulation::simulate(&case).unwrap();
    let summary = rocs::simulation::Summary::new(&case, &runs);
    for plots in [false, true] {
        let dir = scratch(&format!("simulate_files_{plots}"));
        files::write(&dir, &case, &summary, &runs, plots).unwrap();
        let mut written: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        written.sort();
        let mut listed = files::files(&dir, &case, plots);
        listed.sort();
        assert_eq!(written, listed, "plots = {plots}");
        std::fs::create_dir(dir.join("x")).unwrap();
        assert!(rocs::fsio::check_output_files(&dir, &files::files(&dir, &case, plots)).is_ok());
        std::fs::remove_file(&listed[0]).unwrap();
        std::fs::create_dir(&listed[0]).unwrap();
        assert!(rocs::fsio::check_output_files(&dir, &files::files(&dir, &case, plots)).is_err());
    }
}
