//! The Sobol study: a Saltelli design simulated through the batch engine, then first-order,
//! total and (optionally) second-order indices with bootstrap intervals (the paper's Fig. 6).

use super::batch::JobRecord;
pub use super::plan::SensitivitySpec;
use super::plan::{self, ConstantOutput, SensitivityResult, Study, StudySpec};
use super::runner::{execute, Outcome, Progress, RunOptions};
use super::space::Parameter;
use super::StudyError;
use crate::simulation::Quantity;
use serde::{Deserialize, Serialize};

/// The result of a Sobol study, as `indices.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SobolResult {
    /// rocs version that made it.
    pub rocs_version: String,
    /// The parameters.
    pub parameters: Vec<Parameter>,
    /// Base samples N.
    pub base_samples: usize,
    /// Runs per speed: N (D + 2), or N (2D + 2) with second-order indices.
    pub runs_per_speed: usize,
    /// Indices per quantity and speed.
    pub results: Vec<SensitivityResult>,
    /// The quantities and speeds without indices: their output was the same in every run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constant_outputs: Vec<ConstantOutput>,
    /// The design and outputs (for `sample.csv` and `outputs_<speed>.csv`); not in the JSON.
    #[serde(skip)]
    pub sample: SobolSample,
}

/// The Saltelli design with its outputs, in SALib's row order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SobolSample {
    /// Unit-cube coordinates of each row.
    pub unit: Vec<Vec<f64>>,
    /// Parameter values of each row \[SI\].
    pub values: Vec<Vec<f64>>,
    /// Speeds [km/h].
    pub speeds_kmh: Vec<f64>,
    /// Quantities analysed.
    pub outputs: Vec<Quantity>,
    /// `outputs[speed][quantity][row]`.
    pub values_by_speed: Vec<Vec<Vec<f64>>>,
}

/// The analysis-only settings of a Sobol study: they may change on resume or at a merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// Quantities to analyse.
    pub outputs: Vec<Quantity>,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Confidence level of the intervals.
    pub conf_level: f64,
    /// Seed of the bootstrap.
    pub bootstrap_seed: u64,
}

impl Analysis {
    /// The analysis settings of `spec`.
    pub fn of(spec: &SensitivitySpec) -> Analysis {
        Analysis {
            outputs: spec.outputs.clone(),
            resamples: spec.resamples,
            conf_level: spec.conf_level,
            bootstrap_seed: spec.bootstrap_seed,
        }
    }

    /// Sets them in `spec`.
    pub fn apply(&self, spec: &mut SensitivitySpec) {
        spec.outputs = self.outputs.clone();
        spec.resamples = self.resamples;
        spec.conf_level = self.conf_level;
        spec.bootstrap_seed = self.bootstrap_seed;
    }

    /// File beside the journal that keeps them, so that a merge of shards analyses as asked.
    pub const FILE: &'static str = "analysis.json";

    /// Reads the file of `dir`, if there is one.
    pub fn read(dir: &std::path::Path) -> Option<Analysis> {
        let text = std::fs::read_to_string(dir.join(Self::FILE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Writes the file of `dir`.
    pub fn write(&self, dir: &std::path::Path) -> Result<(), StudyError> {
        let path = dir.join(Self::FILE);
        let text = serde_json::to_string_pretty(self).expect("serialises");
        crate::fsio::write_atomic(&path, text.as_bytes()).map_err(|source| StudyError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

impl SobolResult {
    /// The result of a Sobol `study` from the records of all its jobs (sorted by job).
    pub fn from_records(study: &Study, records: &[JobRecord]) -> Result<SobolResult, StudyError> {
        let (StudySpec::Sensitivity(spec), Some(design)) = (&study.spec, study.design()) else {
            unreachable!("a Sobol result of a Sobol study")
        };
        let by_quantity = spec
            .outputs
            .iter()
            .map(|&q| plan::outputs_by_speed(study, records, q))
            .collect::<Result<Vec<_>, _>>()?;
        let analysis = plan::sensitivity_results(study, records)?;
        let values_by_speed = (0..spec.speeds_kmh.len())
            .map(|i| by_quantity.iter().map(|o| o[i].clone()).collect())
            .collect();
        Ok(SobolResult {
            rocs_version: env!("CARGO_PKG_VERSION").into(),
            parameters: spec.space.parameters.clone(),
            base_samples: design.base_samples,
            runs_per_speed: design.points.len(),
            results: analysis.results,
            constant_outputs: analysis.constant,
            sample: SobolSample {
                unit: (0..study.n_samples())
                    .map(|s| study.unit(s).to_vec())
                    .collect(),
                values: (0..study.n_samples()).map(|s| study.values(s)).collect(),
                speeds_kmh: spec.speeds_kmh.clone(),
                outputs: spec.outputs.clone(),
                values_by_speed,
            },
        })
    }

    /// The parameter names.
    pub fn names(&self) -> Vec<String> {
        self.parameters.iter().map(|p| p.name.clone()).collect()
    }
}

/// Checks `spec` (every setting, the analysis ones included) without simulating anything.
pub fn validate(spec: &SensitivitySpec) -> Result<(), StudyError> {
    Study::new(StudySpec::Sensitivity(spec.clone())).map(|_| ())
}

/// Runs the Sobol study `spec`, its journal in `options.dir`.
pub fn run(
    spec: SensitivitySpec,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<Outcome<SobolResult>, StudyError> {
    let analysis = Analysis::of(&spec);
    let study = Study::new(StudySpec::Sensitivity(spec))?;
    let (records, stats) = execute(&study, options, progress)?;
    analysis.write(&options.dir)?;
    let result = match options.shard {
        Some(_) => None,
        None => Some(SobolResult::from_records(&study, &records)?),
    };
    Ok(Outcome {
        stats,
        journal: super::batch::journal_path(&options.dir, options.shard),
        result,
    })
}
