//! One-at-a-time sweeps: each parameter alone across its bounds, the others at their nominal
//! values, at each speed (the paper's Fig. 7).
//!
//! `change_pct` of a point is its change from the nominal value in % of the nominal; for a
//! parameter whose nominal is 0 (a damping switched off, say), where that is undefined, it is
//! the change in % of the parameter's range `upper − lower`.

use super::batch::JobRecord;
pub use super::plan::SweepSpec;
use super::plan::{Study, StudySpec};
use super::runner::{execute, Outcome, Progress, RunOptions};
use super::space::Parameter;
use super::StudyError;
use crate::simulation::{Quantity, SpeedSummary};
use serde::{Deserialize, Serialize};

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Parameter name.
    pub parameter: String,
    /// Change from nominal [%] (see the module docs for a nominal of 0).
    pub change_pct: f64,
    /// Parameter value \[SI\].
    pub value: f64,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Statistics, when the simulation succeeded.
    pub summary: Option<SpeedSummary>,
    /// The error, when it failed.
    pub error: Option<String>,
}

/// The result of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// rocs version that made it.
    pub rocs_version: String,
    /// The parameters, in the order swept.
    pub parameters: Vec<Parameter>,
    /// Speeds [km/h].
    pub speeds_kmh: Vec<f64>,
    /// Points per parameter.
    pub steps: usize,
    /// Every point, parameter by parameter, lower to upper bound, speeds innermost.
    pub points: Vec<SweepPoint>,
}

/// The σ curve of one parameter at one speed, with its extremes.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// (change [%], value of the quantity) of the successful points, lower to upper bound.
    pub points: Vec<(f64, f64)>,
}

impl Curve {
    /// The point at the nominal value (a change of 0 %, to rounding), when the sweep has one:
    /// an odd number of steps over a range centred on the nominal. (It was the point nearest
    /// the nominal, which with an even number of steps is another value's: the CLI audit of
    /// session 14 read σ at −10 % as the nominal σ.)
    pub fn nominal(&self) -> Option<(f64, f64)> {
        let scale = self.points.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
        self.points
            .iter()
            .copied()
            .find(|p| p.0.abs() <= 1e-9 * scale)
    }
    /// The point of the largest value.
    pub fn worst(&self) -> Option<(f64, f64)> {
        self.points
            .iter()
            .copied()
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
    /// Value at the upper bound minus value at the lower bound.
    pub fn rise(&self) -> Option<f64> {
        Some(self.points.last()?.1 - self.points.first()?.1)
    }
}

impl SweepResult {
    /// The curve of `quantity` against the change of `parameter` at `speed_kmh`.
    pub fn curve(&self, parameter: &str, speed_kmh: f64, quantity: Quantity) -> Curve {
        Curve {
            points: self
                .points
                .iter()
                .filter(|p| p.parameter == parameter && p.speed_kmh == speed_kmh)
                .filter_map(|p| p.summary.as_ref().map(|s| (p.change_pct, quantity.of(s))))
                .collect(),
        }
    }

    /// The result of a sweep `study` from its records (sorted by job).
    pub fn from_records(study: &Study, records: &[JobRecord]) -> SweepResult {
        let StudySpec::Sweep(spec) = &study.spec else {
            unreachable!("a sweep result of a sweep study")
        };
        let n_speeds = spec.speeds_kmh.len();
        let points = records
            .iter()
            .map(|r| {
                let sample = r.job / n_speeds;
                let p = &spec.space.parameters[sample / spec.steps];
                let value = study.values(sample)[sample / spec.steps];
                SweepPoint {
                    parameter: p.name.clone(),
                    change_pct: change_pct(p, value),
                    value,
                    speed_kmh: spec.speeds_kmh[r.job % n_speeds],
                    summary: r.summary.clone(),
                    error: match &r.summary {
                        Some(_) => None,
                        None => Some(r.error.clone().unwrap_or_default()),
                    },
                }
            })
            .collect();
        SweepResult {
            rocs_version: env!("CARGO_PKG_VERSION").into(),
            parameters: spec.space.parameters.clone(),
            speeds_kmh: spec.speeds_kmh.clone(),
            steps: spec.steps,
            points,
        }
    }
}

/// Change of `value` from the parameter's nominal [%]: of the nominal, or of the range when
/// the nominal is 0.
pub fn change_pct(p: &Parameter, value: f64) -> f64 {
    if p.nominal != 0.0 {
        100.0 * (value / p.nominal - 1.0)
    } else {
        100.0 * (value - p.nominal) / (p.upper - p.lower)
    }
}

/// Runs the sweep `spec`, its journal in `options.dir`.
pub fn run(
    spec: SweepSpec,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<Outcome<SweepResult>, StudyError> {
    let study = Study::new(StudySpec::Sweep(spec))?;
    let (records, stats) = execute(&study, options, progress)?;
    Ok(Outcome {
        stats,
        journal: super::batch::journal_path(&options.dir, options.shard),
        result: options
            .shard
            .is_none()
            .then(|| SweepResult::from_records(&study, &records)),
    })
}

#[cfg(test)]
mod tests {
    use super::Curve;

    #[test]
    fn the_nominal_is_the_point_at_zero_change_or_none() {
        let curve = |points: &[(f64, f64)]| Curve {
            points: points.to_vec(),
        };
        // Two steps over ±10 %: neither point is the nominal (the nearest one was taken).
        assert_eq!(curve(&[(-10.0, 16.14), (10.0, 15.2)]).nominal(), None);
        assert_eq!(
            curve(&[(-10.0, 16.14), (-3.3, 13.1), (3.3, 14.0), (10.0, 15.2)]).nominal(),
            None
        );
        // Three steps: the middle one, also when its change is rounding noise.
        assert_eq!(
            curve(&[(-10.0, 16.14), (1.7e-15, 15.59), (10.0, 15.2)]).nominal(),
            Some((1.7e-15, 15.59))
        );
    }
}
