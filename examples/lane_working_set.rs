//! The lock-step kernel's cost per row against its working set (a measurement for issue 12's
//! study goal on processors with a small level-2 cache; README, Performance, "Session 18"):
//!
//! `cargo run --release --example lane_working_set`
//!
//! Question: a group of 8 runs on distinct rails streams about 650 KB per step at the default
//! 602 unknowns (each lane's matrices, factor and state). That fits this project's Zen 5 level-2
//! cache (1 MB per core) but not a Zen 3's (512 KB), where the paper's Sobol study took 735 s
//! instead of 369 s. Does the step's cost per row jump once the working set leaves the level-2
//! cache? The rail is lengthened (8 m spans, 10 elements each) to move the working set past the
//! cache of the processor at hand, with one rail shared by the 8 lanes (its matrices stored once,
//! a working set of about 1/3) and with 8 distinct rails. A cost per row that grows for distinct
//! rails only, from the length where they leave the cache, says the kernel is bound there by the
//! cache, and that smaller groups would help on processors whose cache is smaller than a group's
//! working set at the default length.
//!
//! Printed: µs per 8-lane step and ns per row, the fastest of 7 rounds, the configurations timed
//! in turn in each round (the clock of this kind of machine drifts within minutes).
//!
//! Then the same question for a run alone (session 27): the partitioned rail
//! ([`PartitionedRail`]) reads ≈ 1.3 KB per partition row and step (the partitions' `M` band
//! and factors, the state, `Z_p`), ≈ 94 KB at the default 602 unknowns, twice a Zen 5's 48 KB
//! level-1 data cache; 8 spans (162 unknowns, ≈ 22 KB) fit in it. Printed per rail length: µs
//! per step (predictor and advance, no contact) and ns per partition row, fastest of 7
//! rounds. A cost per row that jumps past the level-1 cache says the step waits on the level-2
//! cache; a flat or falling one says it is bound by its instructions.

use rocs::case::{Case, Line};
use rocs::linalg::{LaneVector, LANES};
use rocs::solver::newmark::{NewmarkLanes, NewmarkSettings, NewmarkSystem};
use rocs::solver::partitioned::PartitionedRail;
use std::time::Instant;

/// The reference case with `spans` spans of 8 m; lane `lane` of a distinct group has its rail's
/// mass per length changed by `lane` × 0.1 % (other matrices, same structure).
fn rail(spans: usize, lane: usize, distinct: bool) -> rocs::assembly::RailModel {
    let mut case = Case::reference();
    let interior = case.line.interior_deflection;
    case.line = Line::uniform(8.0, spans, 10);
    case.line.interior_deflection = interior;
    let first = case.supports[0];
    case.supports.resize(spans + 1, first);
    if distinct {
        case.rail.mass_per_length *= 1.0 + 1e-3 * lane as f64;
    }
    rocs::assembly::RailModel::vertical_from_case(&case).expect("rail")
}

fn main() {
    let settings = NewmarkSettings::average_acceleration(5e-4).expect("settings");
    let configurations: Vec<(usize, bool)> = [15, 30, 60, 120]
        .into_iter()
        .flat_map(|spans| [(spans, false), (spans, true)])
        .collect();
    let rails: Vec<Vec<rocs::assembly::RailModel>> = (configurations.iter())
        .map(|&(spans, distinct)| (0..LANES).map(|l| rail(spans, l, distinct)).collect())
        .collect();
    let systems: Vec<Vec<NewmarkSystem<'_>>> = (rails.iter())
        .map(|group| {
            (group.iter())
                .map(|r| {
                    let n = r.structure.mass.size();
                    NewmarkSystem::at_rest(&r.structure, settings, vec![1e-3; n]).expect("system")
                })
                .collect()
        })
        .collect();
    let mut groups: Vec<NewmarkLanes> = (systems.iter())
        .map(|s| NewmarkLanes::new(std::array::from_fn(|l| &s[l])).expect("one size"))
        .collect();
    let loads: Vec<Vec<LaneVector>> = (rails.iter())
        .map(|g| {
            (g[0].structure.gravity_load.iter())
                .map(|&f| LaneVector::splat(f))
                .collect()
        })
        .collect();
    let mut best = vec![f64::INFINITY; groups.len()];
    for _ in 0..7 {
        for (k, group) in groups.iter_mut().enumerate() {
            let n = group.size();
            let mut x = vec![LaneVector::ZERO; n];
            let steps = 1_000_000 / n;
            let start = Instant::now();
            for _ in 0..steps {
                group.advance_and_solve(&loads[k], &mut x);
            }
            best[k] = best[k].min(start.elapsed().as_secs_f64() / steps as f64);
        }
    }
    for (k, &(spans, distinct)) in configurations.iter().enumerate() {
        let n = groups[k].size();
        println!(
            "{spans:4} spans, {n:5} unknowns, {:8}: {:6.2} µs per 8-lane step, {:5.2} ns per row",
            if distinct { "distinct" } else { "one rail" },
            best[k] * 1e6,
            best[k] * 1e9 / n as f64
        );
    }
    run_alone(settings);
}

/// The partitioned rail of a run alone against its working set (module docs).
fn run_alone(settings: NewmarkSettings) {
    let spans = [8, 15, 30, 60, 120];
    let rails: Vec<rocs::assembly::RailModel> = spans.iter().map(|&s| rail(s, 0, false)).collect();
    let mut parts: Vec<PartitionedRail> = (rails.iter())
        .map(|r| {
            let n = r.structure.mass.size();
            PartitionedRail::at_rest(&r.structure, settings, &vec![1e-3; n])
                .expect("factors")
                .expect("long enough to partition")
        })
        .collect();
    let mut best = vec![f64::INFINITY; parts.len()];
    for _ in 0..7 {
        for (k, part) in parts.iter_mut().enumerate() {
            let steps = 2_000_000 / rails[k].structure.mass.size();
            let start = Instant::now();
            for _ in 0..steps {
                part.predict_and_solve_in_place();
                part.advance_in_place(std::iter::empty());
            }
            best[k] = best[k].min(start.elapsed().as_secs_f64() / steps as f64);
        }
    }
    for (k, &s) in spans.iter().enumerate() {
        let n = rails[k].structure.mass.size();
        let rows = parts[k].rows_per_partition();
        println!(
            "run alone, {s:4} spans, {n:5} unknowns, {rows:4} rows per partition: {:6.3} µs per step, {:5.2} ns per partition row",
            best[k] * 1e6,
            best[k] * 1e9 / rows as f64
        );
    }
}
