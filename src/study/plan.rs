//! Study plans: what a sweep or a Sobol study simulates, and what it makes of the results.
//!
//! A plan is fully described by its serialisable [`StudySpec`], stored in the journal header,
//! so that merged shards can be analysed without the original command line.

use super::batch::JobRecord;
use super::sensitivity::{self, AnalyzeOptions, Design, Scramble, SobolIndices};
use super::space::Space;
use super::StudyError;
use crate::case::CaseTree;
use crate::simulation::{self, SpeedSummary};
use serde::{Deserialize, Serialize};

pub use crate::simulation::Quantity;

/// A one-at-a-time sweep: each parameter alone across its bounds, the others nominal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// The effective case (TOML).
    pub case_toml: String,
    /// Parameters and bounds.
    pub space: Space,
    /// Points per parameter, evenly spaced from lower to upper bound (≥ 2).
    pub steps: usize,
    /// Speeds [km/h].
    pub speeds_kmh: Vec<f64>,
}

/// A Sobol study on a Saltelli design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivitySpec {
    /// The effective case (TOML).
    pub case_toml: String,
    /// Parameters and bounds.
    pub space: Space,
    /// Base samples N.
    pub base_samples: usize,
    /// Also second-order indices (design of N(2D+2) rows instead of N(D+2)).
    pub second_order: bool,
    /// Seed of the scrambled Sobol sequence; `None`: unscrambled (SALib `scramble=False`).
    pub scramble_seed: Option<u64>,
    /// Speeds [km/h].
    pub speeds_kmh: Vec<f64>,
    /// Quantities to analyse (analysis only).
    #[serde(default = "default_outputs")]
    pub outputs: Vec<Quantity>,
    /// Bootstrap resamples for the confidence intervals (analysis only).
    #[serde(default = "default_resamples")]
    pub resamples: usize,
    /// Confidence level of the intervals (analysis only).
    #[serde(default = "default_conf_level")]
    pub conf_level: f64,
    /// Seed of the bootstrap (analysis only).
    #[serde(default)]
    pub bootstrap_seed: u64,
}

/// The settings of a Sobol study that change only its analysis, not its simulations.
pub const ANALYSIS_KEYS: [&str; 4] = ["outputs", "resamples", "conf_level", "bootstrap_seed"];

fn default_outputs() -> Vec<Quantity> {
    vec![Quantity::Std]
}
fn default_resamples() -> usize {
    1000
}
fn default_conf_level() -> f64 {
    0.95
}

/// The key of [`Study::spec_json`] that holds the content hashes of the case's files.
pub const INPUT_FILES_KEY: &str = "input_files";

/// Field → `{"path", "fnv1a64"}` for each file `tree` reads. A file that cannot be read gets
/// the error instead of a hash (the case's own check reports it when the case is built), so
/// that the fingerprint changes when it becomes readable.
pub fn input_file_hashes(tree: &CaseTree) -> serde_json::Map<String, serde_json::Value> {
    tree.input_files()
        .into_iter()
        .map(|(field, path)| {
            let content = std::fs::File::open(&path)
                .and_then(|f| crate::fsio::read_capped(f, crate::fsio::MAX_MEASURED_FILE_BYTES))
                .map_or_else(
                    |e| serde_json::json!({ "unreadable": e.to_string() }),
                    |bytes| serde_json::json!(format!("{:016x}", super::batch::fnv1a64(&bytes))),
                );
            let entry = serde_json::json!({
                "path": path.display().to_string(),
                "fnv1a64": content,
            });
            (field.to_string(), entry)
        })
        .collect()
}

/// `spec` (a JSON object) with the content hashes `files` ([`input_file_hashes`]) under
/// [`INPUT_FILES_KEY`]; with no files, `spec` as it is, so that a case that reads no file keeps
/// the fingerprints it had before the key existed.
pub fn with_input_files(
    mut spec: serde_json::Value,
    files: &serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    if let (false, Some(map)) = (files.is_empty(), spec.as_object_mut()) {
        map.insert(
            INPUT_FILES_KEY.into(),
            serde_json::Value::Object(files.clone()),
        );
    }
    spec
}

/// Any study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "study", rename_all = "snake_case")]
pub enum StudySpec {
    /// One-at-a-time sweep.
    Sweep(SweepSpec),
    /// Sobol sensitivity.
    Sensitivity(SensitivitySpec),
}

/// A study ready to run: its spec with the case tree and design derived once.
#[derive(Debug, Clone)]
pub struct Study {
    /// The specification.
    pub spec: StudySpec,
    tree: CaseTree,
    /// The content hash of each file the case reads, by its field ([`Study::spec_json`]).
    input_files: serde_json::Map<String, serde_json::Value>,
    /// Unit-cube points of the samples (sweep: the sweep points mapped back to quantiles).
    samples: Vec<Vec<f64>>,
    design: Option<Design>,
}

fn setting(setting: &str, value: impl ToString, allowed: &str) -> StudyError {
    StudyError::Setting {
        setting: setting.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl Study {
    /// Validates the spec and derives the samples.
    pub fn new(spec: StudySpec) -> Result<Study, StudyError> {
        let (case_toml, speeds) = match &spec {
            StudySpec::Sweep(s) => (&s.case_toml, &s.speeds_kmh),
            StudySpec::Sensitivity(s) => (&s.case_toml, &s.speeds_kmh),
        };
        let mut tree = CaseTree::reference();
        tree.merge_toml(case_toml, "study case")
            .map_err(|e| setting("case", e, "a valid case"))?;
        if speeds.is_empty() || speeds.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(setting(
                "speeds",
                format!("{speeds:?}"),
                "one or more speeds > 0",
            ));
        }
        let (samples, design) = match &spec {
            StudySpec::Sweep(s) => {
                if !(2..=1001).contains(&s.steps) {
                    return Err(setting("sweep steps", s.steps, "in 2..=1001"));
                }
                let d = s.space.dimension();
                let mut samples = Vec::new();
                for p in 0..d {
                    for k in 0..s.steps {
                        let mut u: Vec<f64> = s
                            .space
                            .parameters
                            .iter()
                            .map(|q| (q.nominal - q.lower) / (q.upper - q.lower))
                            .collect();
                        u[p] = k as f64 / (s.steps - 1) as f64;
                        samples.push(u);
                    }
                }
                (samples, None)
            }
            StudySpec::Sensitivity(s) => {
                if s.outputs.is_empty() {
                    return Err(setting("quantities", "[]", "at least one quantity"));
                }
                // Checked here, before any simulation, not when the analysis needs them.
                if !(s.conf_level > 0.0 && s.conf_level < 1.0) {
                    return Err(setting(
                        "confidence level",
                        s.conf_level,
                        "in the open interval (0, 1)",
                    ));
                }
                if !(2..=1_000_000).contains(&s.resamples) {
                    return Err(setting(
                        "bootstrap resamples",
                        s.resamples,
                        "in 2..=1000000",
                    ));
                }
                // One base sample is one A and one B row: no variance to share out, and
                // unscrambled both rows are the origin, so every run was the same and the
                // output was reported constant over the space, which it need not be.
                if s.base_samples < 2 {
                    return Err(setting(
                        "base samples",
                        s.base_samples,
                        "at least 2 (a power of two)",
                    ));
                }
                let scramble = s.scramble_seed.map_or(Scramble::None, Scramble::Seeded);
                let design = sensitivity::sample(
                    s.space.dimension(),
                    s.base_samples,
                    s.second_order,
                    scramble,
                )?;
                // A parameter whose A and B columns are the same points has indices of 0
                // whatever its effect (f(A) = f(A_B)): small unscrambled designs, whose
                // dimensions all start 0, 1/2 (the CLI audit of session 14: N = 2 called an
                // influential parameter negligible).
                let rows = design.rows_per_base_sample();
                let same = |i: usize| {
                    design
                        .points
                        .chunks(rows)
                        .all(|block| block[0][i] == block[rows - 1][i])
                };
                if let Some(i) = (0..s.space.dimension()).find(|&i| same(i)) {
                    return Err(setting(
                        "base samples",
                        s.base_samples,
                        &format!(
                            "large enough that the A and B samples differ: with N = {} \
unscrambled, parameter `{}` has the same values in both, so its indices would be 0 whatever its \
effect (give a larger N or a scramble seed)",
                            s.base_samples,
                            s.space.names()[i]
                        ),
                    ));
                }
                (design.points.clone(), Some(design))
            }
        };
        let input_files = input_file_hashes(&tree);
        Ok(Study {
            spec,
            tree,
            input_files,
            samples,
            design,
        })
    }

    /// The spec as the journal header holds it, and as its fingerprint covers it: only what
    /// changes the simulations. The analysis-only settings of a Sobol study (quantities,
    /// bootstrap resamples, confidence level, bootstrap seed) are left out, so that they may
    /// change on resume; [`crate::study::sobol_study`] keeps them beside the journal. The
    /// content of the files the case reads is put in (`input_files`: field → path and
    /// FNV-1a 64 of the bytes): the case text names a measured profile by its path only, and
    /// a resume after the file was edited mixed runs on two profiles (before session 16).
    pub fn spec_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.spec).expect("spec serialises");
        if let (StudySpec::Sensitivity(_), Some(map)) = (&self.spec, v.as_object_mut()) {
            for key in ANALYSIS_KEYS {
                map.remove(key);
            }
        }
        with_input_files(v, &self.input_files)
    }

    /// The parameter space.
    pub fn space(&self) -> &Space {
        match &self.spec {
            StudySpec::Sweep(s) => &s.space,
            StudySpec::Sensitivity(s) => &s.space,
        }
    }

    /// Speeds [km/h].
    pub fn speeds(&self) -> &[f64] {
        match &self.spec {
            StudySpec::Sweep(s) => &s.speeds_kmh,
            StudySpec::Sensitivity(s) => &s.speeds_kmh,
        }
    }

    /// The Saltelli design of a Sobol study.
    pub fn design(&self) -> Option<&Design> {
        self.design.as_ref()
    }

    /// Number of samples (parameter combinations).
    pub fn n_samples(&self) -> usize {
        self.samples.len()
    }

    /// Number of jobs: samples × speeds; job `j` is sample `j / n_speeds` at speed `j % n_speeds`.
    pub fn n_jobs(&self) -> usize {
        self.samples.len() * self.speeds().len()
    }

    /// Physical parameter values of a sample.
    pub fn values(&self, sample: usize) -> Vec<f64> {
        match &self.spec {
            // Sweep points are exact fractions of the interval, not quantiles of a law.
            StudySpec::Sweep(s) => s
                .space
                .parameters
                .iter()
                .zip(&self.samples[sample])
                .map(|(p, &u)| p.lower + u * (p.upper - p.lower))
                .collect(),
            StudySpec::Sensitivity(_) => self.space().values(&self.samples[sample]),
        }
    }

    /// Unit-cube coordinates of a sample.
    pub fn unit(&self, sample: usize) -> &[f64] {
        &self.samples[sample]
    }

    /// What every job costs and its rail's fingerprint: the engine hands out jobs in
    /// [`batch::lockstep_order`], so that the runs of a lock-step group last about equally
    /// long (a sample that changes the span length changes the run's length) and runs on one
    /// rail share a group.
    ///
    /// It builds every job's case, so it is also the check, before any run, that every sample
    /// is a valid case: each parameter's bounds are checked alone ([`Space::from_toml`]), but
    /// two parameters can together make an invalid case (an evaluation window's start past its
    /// end), which failed only after the runs (the CLI audit of session 14).
    ///
    /// # Errors
    /// [`StudyError::Setting`] naming the first invalid sample, its values and why.
    ///
    /// [`batch::lockstep_order`]: super::batch::lockstep_order
    /// [`Space::from_toml`]: super::space::Space::from_toml
    pub fn job_costs(&self) -> Result<Vec<super::batch::JobCost>, StudyError> {
        use rayon::prelude::*;
        let n_speeds = self.speeds().len();
        let costs: Vec<Result<super::batch::JobCost, (usize, String)>> = (0..self.n_jobs())
            .into_par_iter()
            .map(|job| {
                let (sample, speed) = (job / n_speeds, self.speeds()[job % n_speeds]);
                self.space()
                    .case(&self.tree, &self.values(sample))
                    .map(|c| super::batch::JobCost::of(&c, speed))
                    .map_err(|e| (sample, e.to_string()))
            })
            .collect();
        let names = self.space().names();
        costs
            .into_iter()
            .map(|c| {
                c.map_err(|(sample, error)| {
                    // The case itself (every parameter at its nominal value) failing is not
                    // a matter of ranges: say so rather than advise narrowing them.
                    if let Err(e) = self.tree.build() {
                        return StudyError::Case(e);
                    }
                    let values: Vec<String> = names
                        .iter()
                        .zip(self.values(sample))
                        .map(|(n, v)| format!("{n} = {}", crate::case::number(v)))
                        .collect();
                    setting(
                        "sample",
                        format!("{sample} ({})", values.join(", ")),
                        &format!(
                            "a valid case, as every sample of the design must be: {error} \
(narrow the parameters' ranges so that no combination of them is invalid)"
                        ),
                    )
                })
            })
            .collect()
    }

    /// Runs job `j`.
    pub fn evaluate(&self, job: usize) -> Result<SpeedSummary, String> {
        let mut one = self.evaluate_many(&[job]);
        one.pop().expect("one result per job")
    }

    /// Runs the jobs `jobs` (a group that the engine hands out together) in lock-step
    /// ([`simulation::run_many`]): the same results as [`Study::evaluate`] for each, bit for bit.
    pub fn evaluate_many(&self, jobs: &[usize]) -> Vec<Result<SpeedSummary, String>> {
        let n_speeds = self.speeds().len();
        let cases: Vec<Result<(crate::case::Case, f64), String>> = jobs
            .iter()
            .map(|&job| {
                let (sample, speed) = (job / n_speeds, self.speeds()[job % n_speeds]);
                let case = self.space().case(&self.tree, &self.values(sample));
                case.map(|c| (c, speed)).map_err(|e| e.to_string())
            })
            .collect();
        let valid: Vec<(crate::case::Case, f64)> = cases
            .iter()
            .filter_map(|c| c.as_ref().ok().cloned())
            .collect();
        let mut runs = simulation::run_many(&valid, simulation::Extent::Statistics).into_iter();
        cases
            .into_iter()
            .map(|c| {
                c?;
                let run = runs.next().expect("one run per valid case");
                run.map(|r| r.summary).map_err(|e| e.to_string())
            })
            .collect()
    }
}

/// Sobol indices of one quantity at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityResult {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Quantity analysed.
    pub output: Quantity,
    /// Indices at the full sample size.
    pub indices: SobolIndices,
    /// Indices with the first N/2ᵏ base samples, smallest first, the last being N itself.
    pub convergence: Vec<(usize, SobolIndices)>,
    /// Warnings (intervals covering zero, small N, negligible parameters).
    pub warnings: Vec<String>,
}

/// An output of a Sobol study that took one value in every run at one speed (a contact loss of
/// 0 %): its variance is zero and it has no indices, so it is reported instead of analysed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstantOutput {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// The quantity.
    pub output: Quantity,
    /// Its value in every run, in the quantity's unit.
    pub value: f64,
}

/// The Sobol analysis of a study: the indices, and the outputs that had none.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensitivityAnalysis {
    /// One result per quantity and speed that varies, quantity by quantity.
    pub results: Vec<SensitivityResult>,
    /// The quantities and speeds whose output was the same in every run.
    pub constant: Vec<ConstantOutput>,
}

/// The outputs of a Sobol study per speed and quantity, in design order.
pub fn outputs_by_speed(
    study: &Study,
    records: &[JobRecord],
    quantity: Quantity,
) -> Result<Vec<Vec<f64>>, StudyError> {
    let failed: Vec<&JobRecord> = records.iter().filter(|r| r.summary.is_none()).collect();
    if let Some(first) = failed.first() {
        return Err(StudyError::FailedRuns {
            failed: failed.len(),
            total: records.len(),
            first_job: first.job,
            first_error: first.error.clone().unwrap_or_default(),
        });
    }
    let n_speeds = study.speeds().len();
    let mut by_speed = vec![Vec::with_capacity(study.n_samples()); n_speeds];
    for r in records {
        by_speed[r.job % n_speeds].push(quantity.of(r.summary.as_ref().expect("checked above")));
    }
    Ok(by_speed)
}

/// Sobol analysis of a finished study (records of all jobs, sorted by job).
pub fn sensitivity_results(
    study: &Study,
    records: &[JobRecord],
) -> Result<SensitivityAnalysis, StudyError> {
    let (StudySpec::Sensitivity(spec), Some(design)) = (&study.spec, study.design()) else {
        return Ok(SensitivityAnalysis::default());
    };
    let options = AnalyzeOptions {
        second_order: spec.second_order,
        resamples: spec.resamples,
        conf_level: spec.conf_level,
        seed: spec.bootstrap_seed,
    };
    let names = spec.space.names();
    let rows = design.rows_per_base_sample();
    let mut analysis = SensitivityAnalysis::default();
    for &quantity in &spec.outputs {
        for (outputs, &speed) in outputs_by_speed(study, records, quantity)?
            .iter()
            .zip(&spec.speeds_kmh)
        {
            let indices = match sensitivity::analyze(design, outputs, &options) {
                Ok(indices) => indices,
                Err(sensitivity::SobolError::ZeroVariance { value, .. }) => {
                    analysis.constant.push(ConstantOutput {
                        speed_kmh: speed,
                        output: quantity,
                        value,
                    });
                    continue;
                }
                Err(source) => {
                    return Err(StudyError::Analysis {
                        quantity: quantity.column().to_string(),
                        speed_kmh: speed,
                        source,
                    })
                }
            };
            let mut convergence = Vec::new();
            let mut n = design.base_samples;
            let mut sizes = Vec::new();
            while n >= 16 && sizes.len() < 5 {
                sizes.push(n);
                n /= 2;
            }
            for &n in sizes.iter().rev() {
                let partial = Design {
                    base_samples: n,
                    points: design.points[..n * rows].to_vec(),
                    warnings: Vec::new(),
                    ..design.clone()
                };
                // The first rows of an output that varies may all be equal (a rare contact
                // loss): that size has no indices and is left out of the convergence.
                match sensitivity::analyze(&partial, &outputs[..n * rows], &options) {
                    Ok(indices) => convergence.push((n, indices)),
                    Err(sensitivity::SobolError::ZeroVariance { .. }) => {}
                    Err(e) => return Err(e.into()),
                }
            }
            let warnings = sensitivity::diagnostics(&indices, &names, design.base_samples);
            analysis.results.push(SensitivityResult {
                speed_kmh: speed,
                output: quantity,
                indices,
                convergence,
                warnings,
            });
        }
    }
    Ok(analysis)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::batch;

    /// A two-point sweep of the first pantograph mass on `case_toml`.
    fn sweep(case_toml: &str) -> Study {
        let mut tree = CaseTree::reference();
        tree.merge_toml(case_toml, "test").unwrap();
        let space = Space::from_toml(
            "[[parameter]]\npath = \"pantograph.masses[0]\"\nrange_pct = 20\n",
            "test",
            &tree,
        )
        .unwrap();
        Study::new(StudySpec::Sweep(SweepSpec {
            case_toml: case_toml.into(),
            space,
            steps: 2,
            speeds_kmh: vec![120.0],
        }))
        .unwrap()
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rocs-plan-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_fingerprint_covers_the_content_of_the_profile_not_only_its_path() {
        let path = scratch("fingerprint").join("profile.csv");
        let case = format!("[irregularity]\nprofile = {:?}\n", path.to_str().unwrap());
        std::fs::write(&path, "x_m,height_m\n0,0\n100,1e-4\n900,0\n").unwrap();
        let before = batch::fingerprint(&sweep(&case).spec_json());
        assert_eq!(batch::fingerprint(&sweep(&case).spec_json()), before);
        std::fs::write(&path, "x_m,height_m\n0,0\n100,2e-4\n900,0\n").unwrap();
        let after = sweep(&case).spec_json();
        assert_ne!(batch::fingerprint(&after), before);
        assert_eq!(
            after[INPUT_FILES_KEY]["irregularity.profile"]["fnv1a64"],
            format!("{:016x}", batch::fnv1a64(&std::fs::read(&path).unwrap()))
        );
        // A case that reads no file keeps the fingerprint it had before the key existed.
        assert!(sweep("").spec_json().get(INPUT_FILES_KEY).is_none());
    }

    /// A profile that cannot be read fails every sample and both bounds of every parameter:
    /// the error is the case's, without the advice to narrow the ranges or blame a bound.
    #[test]
    fn a_case_invalid_at_its_nominal_values_is_reported_as_the_case_not_as_a_sample() {
        let path = scratch("missing").join("profile.csv");
        let case = format!("[irregularity]\nprofile = {:?}\n", path.to_str().unwrap());
        let blamed_on_the_case = |error: StudyError| {
            let text = error.to_string();
            assert!(matches!(error, StudyError::Case(_)), "{text}");
            assert!(text.contains("irregularity.profile"), "{text}");
            assert!(
                !text.contains("narrow") && !text.contains("masses"),
                "{text}"
            );
        };
        std::fs::write(&path, "x_m,height_m\n0,0\n900,0\n").unwrap();
        let study = sweep(&case);
        std::fs::remove_file(&path).unwrap();
        blamed_on_the_case(study.job_costs().unwrap_err());
        let mut tree = CaseTree::reference();
        tree.merge_toml(&case, "test").unwrap();
        let space = "[[parameter]]\npath = \"pantograph.masses[0]\"\nrange_pct = 20\n";
        blamed_on_the_case(Space::from_toml(space, "test", &tree).unwrap_err());
    }
}
