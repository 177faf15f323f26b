//! Cost of one reference run and of its parts. `cargo bench` (single-threaded, release).
//!
//! At the converged default (`time_step = "auto"`: 0.5 ms, 10 elements per span, 602
//! unknowns) a run at 120 km/h is 14 400 steps; the `paper_*` benchmarks use the paper's
//! discretisation (Δt = 1 ms, 8 elements per span, 482 unknowns, 7 200 steps), the default
//! before issue 12. Per-step cost = time loop / steps.

use rocs::case::{Case, CaseTree};
use rocs::signal::LowPass;
use rocs::simulation;
use rocs::solver::interaction::Interaction;

fn main() {
    divan::main();
}

/// The reference case with `sets` applied (`key=value`, as `--set`).
fn reference_with(sets: &[&str]) -> Case {
    let mut tree = CaseTree::reference();
    for s in sets {
        tree.set_assignment(s).unwrap();
    }
    tree.build().unwrap()
}

/// One run of `case` at 120 km/h, assemble → statistics.
fn bench_run_120_kmh(bencher: divan::Bencher, case: &Case) {
    bencher.bench(|| {
        simulation::run(divan::black_box(case), 120.0)
            .unwrap()
            .summary
    });
}

fn paper_discretisation() -> Case {
    reference_with(&["simulation.time_step=1e-3", "line.elements_per_span=8"])
}

/// One run at the paper's discretisation (the default before issue 12).
#[divan::bench]
fn paper_reference_run_120_kmh(bencher: divan::Bencher) {
    let case = paper_discretisation();
    bench_run_120_kmh(bencher, &case);
}

/// The time loop alone at the paper's discretisation (7 200 steps).
#[divan::bench]
fn paper_time_loop_120_kmh(bencher: divan::Bencher) {
    let case = paper_discretisation();
    let interaction = Interaction::new(&case).unwrap();
    let settings = simulation::newmark_settings(&case, 120.0).unwrap();
    bencher.bench(|| {
        interaction
            .run(
                120.0 / 3.6,
                settings,
                case.evaluation_window(),
                f64::INFINITY,
            )
            .unwrap()
            .max_support_uplift
    });
}

/// Study throughput on one core: 48 jobs of the paper's 13-parameter Sobol study at 90, 120
/// and 150 km/h (N = 64, 2 880 jobs: 48 from the middle of the order in which they are handed
/// out, so that the groups are those of a large study), run one by one (`alone`), in lock-step
/// groups of `LANES` runs of one speed (`by_speed`, the engine until session 5), of about equal
/// length (`by_length`, jobs sorted by their number of steps, the engine of sessions 5–6: the
/// samples change the span length, so runs at one speed differ in length and the short ones of
/// a group would wait for the longest), or as `rocs sensitivity` now hands them out (`engine`,
/// `lockstep_order`: by length, and the runs of one length on one rail fill a group, which then
/// stores the rail once and solves each unit response once); divan reports runs per second
/// (items/s) on one thread.
#[divan::bench(sample_count = 3, sample_size = 1, args = ["alone", "by_speed", "by_length", "engine"])]
fn study_runs_per_core(bencher: divan::Bencher, order: &str) {
    use rocs::study::plan::{Quantity, SensitivitySpec, Study, StudySpec};
    let tree = rocs::case::CaseTree::reference();
    let spec = SensitivitySpec {
        case_toml: tree.to_toml_string(),
        space: rocs::study::space::Space::builtin("paper13", &tree).unwrap(),
        base_samples: 64,
        second_order: false,
        scramble_seed: None,
        speeds_kmh: vec![90.0, 120.0, 150.0],
        outputs: vec![Quantity::Std],
        resamples: 100,
        conf_level: 0.95,
        bootstrap_seed: 1,
    };
    let study = Study::new(StudySpec::Sensitivity(spec)).unwrap();
    let costs = study.job_costs().unwrap();
    let mut order_of_work: Vec<usize> = (0..study.n_jobs()).collect();
    match order {
        "by_speed" => order_of_work.sort_by_key(|&j| (j % 3, j)),
        "engine" => rocs::study::batch::lockstep_order(&mut order_of_work, &costs),
        _ => order_of_work.sort_by(|&a, &b| costs[a].steps.total_cmp(&costs[b].steps)),
    }
    let middle = order_of_work.len() / 2 / 8 * 8;
    let sorted = &order_of_work[middle - 24..middle + 24];
    let jobs = sorted.len();
    bencher
        .counter(divan::counter::ItemsCount::new(jobs))
        .bench(|| match order {
            "alone" => (sorted.iter())
                .map(|&j| study.evaluate(j).unwrap().statistics.std)
                .sum::<f64>(),
            _ => (sorted.chunks(rocs::study::batch::JOB_GROUP))
                .flat_map(|g| study.evaluate_many(g))
                .map(|r| r.unwrap().statistics.std)
                .sum::<f64>(),
        });
}

/// The whole job of one study sample: assemble, static equilibrium, time loop, filter, stats.
#[divan::bench]
fn reference_run_120_kmh(bencher: divan::Bencher) {
    let case = Case::reference();
    bench_run_120_kmh(bencher, &case);
}

/// The reference run with `interior_deflection = "static"` and 8 elements per span (1 m),
/// converged like the default's 10 (docs/model.md, "Inside an element"): 482 unknowns instead
/// of 602.
#[divan::bench]
fn static_interior_8_elements_run_120_kmh(bencher: divan::Bencher) {
    let case = reference_with(&[
        "line.elements_per_span=8",
        "line.interior_deflection=static",
    ]);
    bench_run_120_kmh(bencher, &case);
}

/// Assembly of M, C, K and the standstill equilibrium.
#[divan::bench]
fn assembly_and_statics() -> Interaction {
    Interaction::new(divan::black_box(&Case::reference())).unwrap()
}

/// The time loop alone (14 400 steps at the default).
#[divan::bench]
fn time_loop_120_kmh(bencher: divan::Bencher) {
    let case = Case::reference();
    let interaction = Interaction::new(&case).unwrap();
    let settings = simulation::newmark_settings(&case, 120.0).unwrap();
    bencher.bench(|| {
        interaction
            .run(
                120.0 / 3.6,
                settings,
                case.evaluation_window(),
                f64::INFINITY,
            )
            .unwrap()
            .max_support_uplift
    });
}

/// Not rocs: a fixed loop of 24 independent multiply-add chains (2²⁰ rounds, 25.2 M
/// multiply-adds, vectorised by the compiler into 12 registers: no memory traffic), the
/// host's vector throughput in the same minutes as the runs. Why: this machine is a virtual one whose speed for vector arithmetic
/// changes from second to second (README, Performance, session 27); timed in turn with a run,
/// the two times' ratio says whether a slow run is rocs or the host.
#[divan::bench]
fn host_multiply_add_throughput() -> [f64; 24] {
    let mut acc: [f64; 24] = std::array::from_fn(|i| 1.0 + i as f64 * 1e-3);
    let (a, b) = divan::black_box((0.999_999_9, 1e-9));
    for _ in 0..1 << 20 {
        for x in &mut acc {
            *x = *x * a + b;
        }
    }
    acc
}

/// Not rocs: one chain of 2²² dependent multiply-adds, the host's latency (the clock) in the
/// same minutes, beside [`host_multiply_add_throughput`].
#[divan::bench]
fn host_multiply_add_latency() -> f64 {
    let (a, b) = divan::black_box((0.999_999_9, 1e-9));
    let mut x = divan::black_box(1.0_f64);
    for _ in 0..1 << 22 {
        x = x * a + b;
    }
    x
}

/// The zero-phase filter on one run's record.
#[divan::bench]
fn filter_7200_samples(bencher: divan::Bencher) {
    let filter = LowPass::butterworth(4, 20.0, 1000.0).unwrap();
    let signal: Vec<f64> = (0..7201).map(|i| 120.0 + (i as f64 * 0.01).sin()).collect();
    bencher.bench(|| filter.filtfilt(divan::black_box(&signal)).unwrap());
}

/// The reference case with the features of a real line (issue 15): busbar joints every 12 m
/// (20 point masses, 20 more nodes), an expansion-joint segment, levelled supports with a 2 mm
/// tolerance, and a worn wire plus a harmonic irregularity. Must cost at most 20 % more than
/// `reference_run_120_kmh`.
fn featured_case(trailing: bool) -> Case {
    let mut sets = vec![
        "rail.point_masses=[{ mass = 2.5, every = 12.0, offset = 5.0 }]",
        "rail.segments=[{ from = 100.0, to = 101.0, bending_stiffness = 1.0e5, mass_per_length = 12.0 }]",
        "supports.installation=levelled",
        "supports.height_tolerance=0.002",
        "irregularity.wear_depth=2e-4",
        "irregularity.wear_wavelength=0.5",
        "irregularity.harmonics=[{ amplitude = 1e-4, wavelength = 8.0 }]",
    ];
    if trailing {
        sets.push("pantograph.trailing=[{ distance = 40.0 }]");
    }
    reference_with(&sets)
}

/// A run of the featured line (see [`featured_case`]).
#[divan::bench]
fn featured_line_run_120_kmh(bencher: divan::Bencher) {
    let case = featured_case(false);
    bench_run_120_kmh(bencher, &case);
}

/// The reference run with a damper on every support (`supports.damping = 2000` N s/m, a
/// value to exercise the path, not a claim about real supports): the partitioned rail adds
/// `D e` at the dampers' rows each step (solver/partitioned.rs).
#[divan::bench]
fn support_dampers_run_120_kmh(bencher: divan::Bencher) {
    let case = reference_with(&["supports.damping=2000"]);
    bench_run_120_kmh(bencher, &case);
}

/// Two pantographs 40 m apart on the reference line: at most 2× `reference_run_120_kmh`
/// (the run is also 40 m shorter: the first one starts at x = 40 m).
#[divan::bench]
fn two_pantographs_run_120_kmh(bencher: divan::Bencher) {
    let case = reference_with(&["pantograph.trailing=[{ distance = 40.0 }]"]);
    bench_run_120_kmh(bencher, &case);
}

/// Two pantographs on the featured line.
#[divan::bench]
fn featured_line_two_pantographs_run_120_kmh(bencher: divan::Bencher) {
    let case = featured_case(true);
    bench_run_120_kmh(bencher, &case);
}

/// The rail's step for the known loads (predictor, band product, full solve), per run-step:
/// one system alone against `LANES` in lock-step (`NewmarkLanes`), on the reference rail:
/// `distinct_rails`, each lane its own rail (ρA differing by 0.1 % per lane, as the samples
/// of a study differ), and `one_rail`, all lanes the same rail (stored once). `alone` is the
/// single run's step as it runs (`predict_and_solve`: fused where that is faster on this
/// processor), `alone_apart` the product then the solve, so that the two can be compared on
/// any machine.
#[divan::bench(args = ["alone", "alone_apart", "alone_partitioned", "distinct_rails", "one_rail"])]
fn rail_step_per_run(bencher: divan::Bencher, lanes: &str) {
    use rocs::linalg::{LaneVector, LANES};
    use rocs::solver::newmark::{NewmarkLanes, NewmarkSettings, NewmarkSystem};
    let rails: Vec<rocs::assembly::RailModel> = (0..LANES)
        .map(|l| {
            let mut case = Case::reference();
            if lanes == "distinct_rails" {
                case.rail.mass_per_length *= 1.0 + 1e-3 * l as f64;
            }
            rocs::assembly::RailModel::vertical_from_case(&case).unwrap()
        })
        .collect();
    let s = &rails[0].structure;
    let n = s.mass.size();
    let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
    let systems: Vec<NewmarkSystem<'_>> = (rails.iter())
        .map(|r| NewmarkSystem::at_rest(&r.structure, settings, vec![1e-3; n]).unwrap())
        .collect();
    let mut one = systems[0].clone();
    let mut parts =
        rocs::solver::partitioned::PartitionedRail::at_rest(s, settings, &vec![1e-3; n])
            .unwrap()
            .unwrap();
    let mut group = NewmarkLanes::new(std::array::from_fn(|l| &systems[l])).unwrap();
    assert!(lanes.starts_with("alone") || group.is_shared() == (lanes == "one_rail"));
    let load: Vec<LaneVector> = (s.gravity_load.iter())
        .map(|&g| LaneVector::splat(g))
        .collect();
    let (mut x, mut xs) = (vec![0.0; n], vec![LaneVector::ZERO; n]);
    bencher
        .counter(divan::counter::ItemsCount::new(match lanes {
            "alone" | "alone_apart" | "alone_partitioned" => 1,
            _ => LANES,
        }))
        .bench_local(|| match lanes {
            "alone" => {
                one.predict_and_solve(&s.gravity_load, &mut x);
                one.advance(&x);
            }
            "alone_partitioned" => {
                // In the lanes' numbering, as Interaction::run does.
                parts.predict_and_solve_in_place();
                parts.advance_in_place(std::iter::empty());
            }
            "alone_apart" => {
                one.predict_into(&s.gravity_load, &mut x);
                one.solve_in_place(&mut x);
                one.advance(&x);
            }
            _ => {
                group.advance_and_solve(&load, &mut xs);
            }
        });
}

/// The runs of a small lock-step group: the reference case at 100, 110, … km/h on rails that
/// differ (the mass per length by 0.1 % per run, as `rail_step_per_run`'s `distinct_rails`),
/// each stopped at its final statistics, as a study runs them.
fn small_group(runs: usize) -> Vec<(rocs::solver::interaction::Interaction, f64, f64)> {
    (0..runs)
        .map(|l| {
            let mut case = Case::reference();
            case.rail.mass_per_length *= 1.0 + 1e-3 * l as f64;
            let speed_kmh = 100.0 + 10.0 * l as f64;
            let end = simulation::statistics_end(&case, speed_kmh).unwrap();
            let it = rocs::solver::interaction::Interaction::new(&case).unwrap();
            (it, speed_kmh, end)
        })
        .collect()
}

/// Where lock-step starts to pay ([`rocs::solver::newmark::NewmarkLanes::pays_for`]): a
/// group of 2–5 runs (`small_group`) in lanes (`Interaction::run_in_lanes`) or one by one
/// (`Interaction::run_one_by_one`), the time loops only.
#[divan::bench(args = ["2 in_lanes", "2 one_by_one", "3 in_lanes", "3 one_by_one", "4 in_lanes", "4 one_by_one", "5 in_lanes", "5 one_by_one"])]
fn lockstep_group(bencher: divan::Bencher, arg: &str) {
    use rocs::solver::interaction::Interaction;
    let (runs, way) = arg.split_once(' ').unwrap();
    let group = small_group(runs.parse().unwrap());
    let case = Case::reference();
    let requests: Vec<_> = (group.iter())
        .map(|(it, v, end)| {
            let settings = simulation::newmark_settings(&case, *v).unwrap();
            (it, v / 3.6, settings, case.evaluation_window(), *end)
        })
        .collect();
    bencher.bench_local(|| match way {
        "in_lanes" => Interaction::run_in_lanes(&requests),
        _ => Interaction::run_one_by_one(&requests),
    });
}
