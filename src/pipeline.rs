//! The paper's whole study (`rocs reproduce`): nominal runs, modes, sweeps, Sobol indices and
//! optimisation, each stage a library runner writing into its own folder, then a report built
//! from the stages' typed results read back from their files.
//!
//! A stage records its completion in `stages.json` with a fingerprint of what it computed (its
//! full specification, case included). Before any stage runs, every recorded fingerprint and
//! every study journal in the folder is checked against this reproduction: a folder holding
//! another case's or other settings' results is refused, so that two cases never mix.

use crate::case::{Case, CaseError, CaseTree};
use crate::output::{self, OutputError};
use crate::simulation::{self, Quantity, Summary};
use crate::study::batch;
use crate::study::campaign::{self, CampaignSpec, Method, OptimisationResult};
use crate::study::plan::{Study, StudySpec};
use crate::study::sobol_study::{self, SensitivitySpec, SobolResult};
use crate::study::space::Space;
use crate::study::sweep::{self, SweepResult, SweepSpec};
use crate::study::{Progress, RunOptions, StudyError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Failures of a reproduction.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Occurs when the case is invalid.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// Occurs when a study stage fails.
    #[error("stage {stage}: {source}")]
    Study {
        /// The stage.
        stage: &'static str,
        /// The failure.
        source: StudyError,
    },
    /// Occurs when a simulation stage fails.
    #[error("stage simulate: {0}")]
    Simulation(#[from] simulation::SpeedError),
    /// Occurs when the modal analysis fails.
    #[error("stage modes: {0}")]
    Modes(#[from] crate::solver::SolveError),
    /// Occurs when an output cannot be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Occurs when a stage's results cannot be read back for the report.
    #[error("{path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Occurs when the measurement to validate against is invalid or its validation fails.
    #[error("validation: {0}")]
    Validation(#[from] crate::validation::ValidationError),
    /// Occurs when a folder or file to write is in the way (checked before any stage).
    #[error(transparent)]
    Destination(#[from] crate::fsio::OutputFolderError),
    /// Occurs when the folder holds results of another reproduction.
    #[error("{path}: {message}")]
    OtherReproduction {
        /// The file of the other reproduction.
        path: PathBuf,
        /// What differs and what to do.
        message: String,
    },
}

impl PipelineError {
    /// Whether the input is at fault (exit status 2) rather than the run (exit status 1).
    pub fn is_input_error(&self) -> bool {
        match self {
            PipelineError::Case(_)
            | PipelineError::OtherReproduction { .. }
            | PipelineError::Destination(_) => true,
            PipelineError::Study { source, .. } => source.is_input_error(),
            PipelineError::Validation(e) => e.is_input_error(),
            _ => false,
        }
    }
}

/// What to reproduce.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The case.
    pub tree: CaseTree,
    /// Where the case came from (for the report).
    pub case_source: String,
    /// Small samples (Sobol N = 32, 5 sweep steps, budget 72) for a first look.
    pub quick: bool,
    /// Output folder: one sub-folder per stage, and `report/`.
    pub dir: PathBuf,
    /// A measurement to validate the case against (in `validate/`, and a report section).
    pub measured: Option<MeasuredInput>,
}

/// A measurement for [`Reproduction::measured`].
#[derive(Debug, Clone)]
pub struct MeasuredInput {
    /// The record or statistics.
    pub measured: crate::validation::Measured,
    /// Where it came from (its file).
    pub source: String,
    /// Its speed \[km/h\], if not implied (see [`crate::validation::choose_speed`]).
    pub speed_kmh: Option<f64>,
}

/// A stage's completion record in `stages.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Fingerprint of the stage's specification.
    pub key: String,
    /// Wall time \[s\].
    pub wall_s: f64,
    /// The equivalent command.
    pub command: String,
    /// The rocs version that made it (empty in records written before it was kept).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub rocs_version: String,
}

/// The stages in order.
pub const STAGES: [&str; 5] = ["simulate", "modes", "sweep", "sensitivity", "optimize"];

struct Specs {
    case: Case,
    sweep: SweepSpec,
    sobol: SensitivitySpec,
    campaign: CampaignSpec,
    keys: BTreeMap<&'static str, String>,
    commands: BTreeMap<&'static str, String>,
}

fn specs(r: &Reproduction) -> Result<Specs, PipelineError> {
    let case = r.tree.build()?;
    let toml = r.tree.to_toml_string();
    let speeds = case.simulation.speeds_kmh.clone();
    let study_err = |stage| move |source| PipelineError::Study { stage, source };
    let (samples, steps, budget) = if r.quick { (32, 5, 72) } else { (1024, 9, 160) };
    let sweep = SweepSpec {
        case_toml: toml.clone(),
        space: Space::builtin("paper13", &r.tree).map_err(study_err("sweep"))?,
        steps,
        speeds_kmh: speeds.clone(),
    };
    let sobol = SensitivitySpec {
        case_toml: toml.clone(),
        space: Space::builtin("paper13", &r.tree).map_err(study_err("sensitivity"))?,
        base_samples: samples,
        second_order: false,
        scramble_seed: None,
        speeds_kmh: speeds.clone(),
        outputs: vec![Quantity::Std],
        resamples: 1000,
        conf_level: 0.95,
        bootstrap_seed: 0,
    };
    let campaign = CampaignSpec {
        case_toml: toml.clone(),
        space: Space::builtin("paper5", &r.tree).map_err(study_err("optimize"))?,
        speeds_kmh: speeds,
        quantity: Quantity::Std,
        joint: false,
        weights: Vec::new(),
        method: Method::Both,
        budget,
        initial: 25,
        initial_design: crate::study::optimise::InitialDesign::Lhs,
        repeats: 1,
        seed: 0,
    };
    // The analysis settings are part of a stage's result, so they are in its key, and so is
    // the content of the files the case reads (a measured profile: its path alone left a
    // stage "done before" after the file was edited).
    let files = crate::study::plan::input_file_hashes(&r.tree);
    let key =
        |v: serde_json::Value| batch::fingerprint(&crate::study::plan::with_input_files(v, &files));
    let case_json = r.tree.to_json();
    let mut keys = BTreeMap::new();
    keys.insert("simulate", key(serde_json::json!({"simulate": case_json})));
    keys.insert(
        "modes",
        key(serde_json::json!({"modes": case_json, "harmonics": 4})),
    );
    keys.insert(
        "sweep",
        key(serde_json::to_value(&sweep).expect("serialises")),
    );
    keys.insert(
        "sensitivity",
        key(serde_json::to_value(&sobol).expect("serialises")),
    );
    keys.insert(
        "optimize",
        key(serde_json::to_value(&campaign).expect("serialises")),
    );
    let d = |s: &str| r.dir.join(s).display().to_string();
    let mut commands = BTreeMap::new();
    commands.insert("simulate", format!("simulate --out {}", d("simulate")));
    commands.insert("modes", format!("modes --json {}", d("modes/modes.json")));
    commands.insert(
        "sweep",
        format!("sweep --resume --steps {steps} --out {}", d("sweep")),
    );
    commands.insert(
        "sensitivity",
        format!(
            "sensitivity --resume -n {samples} --out {}",
            d("sensitivity")
        ),
    );
    commands.insert(
        "optimize",
        format!("optimize --budget {budget} --out {}", d("optimize")),
    );
    Ok(Specs {
        case,
        sweep,
        sobol,
        campaign,
        keys,
        commands,
    })
}

fn read_markers(path: &Path) -> BTreeMap<String, StageRecord> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// Refuses a folder that holds another reproduction's stages or journals.
fn check_folder(r: &Reproduction, s: &Specs) -> Result<(), PipelineError> {
    let markers_path = r.dir.join("stages.json");
    let this_version = env!("CARGO_PKG_VERSION");
    let other_version =
        |path: PathBuf, what: String, version: &str| PipelineError::OtherReproduction {
            path,
            message: format!(
                "{what} was made by rocs {version} and this is rocs {this_version}: nothing was \
                 run; a reproduction's stages must come from one version (results can change \
                 between versions), so reproduce into another output directory"
            ),
        };
    for (name, record) in read_markers(&markers_path) {
        if !record.rocs_version.is_empty() && record.rocs_version != this_version {
            let what = format!("stage `{name}` there");
            return Err(other_version(markers_path, what, &record.rocs_version));
        }
        if let Some(key) = s.keys.get(name.as_str()) {
            if *key != record.key {
                return Err(PipelineError::OtherReproduction {
                    path: markers_path,
                    message: format!(
                        "stage `{name}` there was made with another case or other settings \
                         (fingerprint {} here, {key} now): nothing was run; reproduce into \
                         another output directory so that two cases never mix",
                        record.key
                    ),
                });
            }
        }
    }
    for (stage, spec) in [
        ("sweep", StudySpec::Sweep(s.sweep.clone())),
        ("sensitivity", StudySpec::Sensitivity(s.sobol.clone())),
    ] {
        let journal = batch::journal_path(&r.dir.join(stage), None);
        if !journal.exists() {
            continue;
        }
        let study = Study::new(spec).map_err(|source| PipelineError::Study { stage, source })?;
        let header = batch::inspect(&journal)
            .map_err(|source| PipelineError::Study { stage, source })?
            .header;
        if header.rocs_version != this_version {
            let what = format!("the {stage} journal there");
            return Err(other_version(journal, what, &header.rocs_version));
        }
        if header.fingerprint != batch::fingerprint(&study.spec_json()) {
            return Err(PipelineError::OtherReproduction {
                path: journal,
                message: format!(
                    "the {stage} journal there belongs to another case or other settings: \
                     nothing was run; reproduce into another output directory"
                ),
            });
        }
    }
    Ok(())
}

/// Checks, before any stage and writing nothing, that every folder of the reproduction can be
/// one and that none of the files with fixed names is a folder: `stages.json`, every file of
/// the simulate stage ([`output::simulate::files`]), each stage's result file, the sweep's and
/// the indices' tables, the report and, with a measurement, the validation's files. (The
/// studies' figures are named from their results; a folder in the way of one of them fails that
/// stage's writing, and running again resumes from its journal.)
fn check_destination(r: &Reproduction, s: &Specs) -> Result<(), crate::fsio::OutputFolderError> {
    let d = |stage: &str| r.dir.join(stage);
    let mut folders = vec![
        (r.dir.clone(), vec![r.dir.join("stages.json")]),
        (
            d("simulate"),
            output::simulate::files(&d("simulate"), &s.case, true),
        ),
        (d("modes"), vec![d("modes").join("modes.json")]),
        (
            d("sweep"),
            vec![d("sweep").join("sweep.json"), d("sweep").join("sweep.csv")],
        ),
        (
            d("sensitivity"),
            vec![
                d("sensitivity").join("indices.json"),
                d("sensitivity").join("sample.csv"),
            ],
        ),
        (d("optimize"), vec![d("optimize").join("optimum.json")]),
        (
            d("report"),
            vec![d("report").join("index.html"), d("report").join("index.md")],
        ),
    ];
    if let Some(m) = &r.measured {
        let record = matches!(m.measured, crate::validation::Measured::Record(_));
        folders.push((
            d("validate"),
            output::validation::files(&d("validate"), record, true),
        ));
    }
    folders
        .iter()
        .try_for_each(|(dir, files)| crate::fsio::check_output_files(dir, files))
}

/// The results of every stage, as read back from their files.
#[derive(Debug, Clone)]
pub struct StageResults {
    /// Nominal runs.
    pub summary: Summary,
    /// Modal view.
    pub modes: crate::modes::ModesResult,
    /// Sweeps.
    pub sweep: SweepResult,
    /// Sobol indices.
    pub sobol: SobolResult,
    /// Optimisation.
    pub optimum: OptimisationResult,
    /// Stage records.
    pub stages: BTreeMap<String, StageRecord>,
}

fn read<T: serde::de::DeserializeOwned>(path: PathBuf) -> Result<T, PipelineError> {
    let text = std::fs::read_to_string(&path).map_err(|e| PipelineError::Read {
        path: path.clone(),
        message: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| PipelineError::Read {
        path,
        message: format!("not a result of this rocs version: {e}"),
    })
}

/// Reads every stage's typed result from `dir`.
pub fn read_results(dir: &Path) -> Result<StageResults, PipelineError> {
    Ok(StageResults {
        summary: read(dir.join("simulate/summary.json"))?,
        modes: read(dir.join("modes/modes.json"))?,
        sweep: read(dir.join("sweep/sweep.json"))?,
        sobol: read(dir.join("sensitivity/indices.json"))?,
        optimum: read(dir.join("optimize/optimum.json"))?,
        stages: read_markers(&dir.join("stages.json")),
    })
}

/// Runs every stage not done before into `r.dir`, then writes the report; returns the report's
/// HTML file.
pub fn run(r: &Reproduction, progress: &dyn Progress) -> Result<PathBuf, PipelineError> {
    let s = specs(r)?;
    check_folder(r, &s)?;
    // A bad measurement stops here, before any stage.
    if let Some(m) = &r.measured {
        crate::validation::check(&s.case, &m.measured, m.speed_kmh)?;
    }
    check_destination(r, &s)?;
    let markers_path = r.dir.join("stages.json");
    let mut markers = read_markers(&markers_path);
    for (i, &name) in STAGES.iter().enumerate() {
        if markers.get(name).map(|m| &m.key) == Some(&s.keys[name]) {
            progress.note(&format!(
                "== stage {}/{}: {name} — done before, skipped",
                i + 1,
                STAGES.len()
            ));
            continue;
        }
        progress.note(&format!(
            "== stage {}/{}: {name} (rocs {})",
            i + 1,
            STAGES.len(),
            s.commands[name]
        ));
        let start = std::time::Instant::now();
        let dir = r.dir.join(name);
        let study_err = |source| PipelineError::Study {
            stage: name,
            source,
        };
        let resume = RunOptions {
            dir: dir.clone(),
            resume: true,
            ..RunOptions::default()
        };
        match name {
            "simulate" => {
                let runs = simulation::simulate(&s.case)?;
                output::simulate::write(
                    &dir,
                    &s.case,
                    &crate::simulation::Summary::new(&s.case, &runs),
                    &runs,
                    true,
                )?;
            }
            "modes" => {
                let m = crate::modes::analyse(&s.case, 4)?;
                output::write_json(&dir.join("modes.json"), &m)?;
            }
            "sweep" => {
                let out = sweep::run(s.sweep.clone(), &resume, progress).map_err(study_err)?;
                output::sweep::write(&dir, out.result.as_ref().expect("not sharded"))?;
            }
            "sensitivity" => {
                let out =
                    sobol_study::run(s.sobol.clone(), &resume, progress).map_err(study_err)?;
                output::sobol::write(&dir, out.result.as_ref().expect("not sharded"))?;
            }
            _ => {
                let result = campaign::run(&s.campaign, progress).map_err(study_err)?;
                output::optimum::write(&dir, &result)?;
            }
        }
        let wall = start.elapsed().as_secs_f64();
        progress.note(&format!("== stage {name} finished in {wall:.1} s"));
        markers.insert(
            name.into(),
            StageRecord {
                key: s.keys[name].clone(),
                wall_s: wall,
                command: s.commands[name].clone(),
                rocs_version: env!("CARGO_PKG_VERSION").into(),
            },
        );
        output::write_json(&markers_path, &markers)?;
    }
    let results = read_results(&r.dir)?;
    let case_hash = batch::fingerprint(&r.tree.to_json());
    let mut blocks = output::reproduction::blocks(&results, &case_hash, &r.case_source, r.quick);
    // Validation is one run: always redone, so that a changed measurement is never stale.
    if let Some(m) = &r.measured {
        progress.note(&format!("== validation against {}", m.source));
        let v = crate::validation::validate(
            &s.case,
            &m.measured,
            &m.source,
            m.speed_kmh,
            &crate::validation::Criteria::defaults(),
            true,
        )?;
        output::validation::write_validation(&r.dir.join("validate"), &s.case, &v, true)?;
        blocks.extend(output::validation::report_blocks(&v.result));
    }
    let report_dir = r.dir.join("report");
    output::report::write(
        &report_dir,
        "rocs: reproduction of Chen et al. (2023)",
        &blocks,
    )?;
    Ok(report_dir.join("index.html"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproduction of a case with a measured profile: editing the profile changes every
    /// stage's key (so a stage done before is not skipped with the old profile's results);
    /// the same bytes again change none.
    #[test]
    fn the_stage_keys_cover_the_content_of_the_profile() {
        let dir = std::env::temp_dir().join(format!("rocs-pipeline-keys-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("profile.csv");
        let mut tree = CaseTree::reference();
        tree.merge_toml(
            &format!("[irregularity]\nprofile = {:?}\n", path.to_str().unwrap()),
            "test",
        )
        .unwrap();
        let r = Reproduction {
            tree,
            case_source: "test".into(),
            quick: true,
            dir: dir.join("out"),
            measured: None,
        };
        let keys = |text: &str| {
            std::fs::write(&path, text).unwrap();
            specs(&r).unwrap().keys
        };
        let before = keys("x_m,height_m\n0,0\n100,1e-4\n300,0\n");
        assert_eq!(keys("x_m,height_m\n0,0\n100,1e-4\n300,0\n"), before);
        let after = keys("x_m,height_m\n0,0\n100,2e-4\n300,0\n");
        for stage in ["simulate", "sweep", "sensitivity", "optimize"] {
            assert_ne!(after[stage], before[stage], "{stage}");
        }
    }
}
