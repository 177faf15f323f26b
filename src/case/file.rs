//! The serde mirror of the TOML case file. Nothing outside `case` sees these types: they are
//! raw input, validated into [`super::Case`]. Units and ranges are documented once, in
//! `default.toml`, which is also the single source of default values.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CaseFile {
    pub name: String,
    pub line: LineFile,
    pub rail: RailFile,
    pub supports: SupportsFile,
    pub damping: DampingFile,
    pub pantograph: PantographFile,
    pub contact: ContactFile,
    pub simulation: SimulationFile,
    pub evaluation: EvaluationFile,
    pub irregularity: IrregularityFile,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LineFile {
    pub span_length: f64,
    pub n_spans: i64,
    pub elements_per_span: i64,
    pub span_lengths: Vec<f64>,
    pub ends: EndsFile,
    pub interior_deflection: InteriorFile,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum InteriorFile {
    Static,
    Interpolated,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum EndsFile {
    Support,
    Pinned,
    Clamped,
    Free,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum BeamFile {
    Timoshenko,
    EulerBernoulli,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RailFile {
    pub beam: BeamFile,
    pub axial_stiffness: f64,
    pub bending_stiffness: f64,
    pub shear_stiffness: f64,
    pub mass_per_length: f64,
    pub rotary_inertia: f64,
    pub point_masses: Vec<PointMassFile>,
    pub segments: Vec<SegmentFile>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PointMassFile {
    pub mass: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SegmentFile {
    pub from: f64,
    pub to: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bending_stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_per_length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotary_inertia: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum SupportModelFile {
    CantileverRod,
    AxialRod,
    Explicit,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SupportsFile {
    pub model: SupportModelFile,
    pub elastic_modulus: f64,
    pub radius: f64,
    pub height: f64,
    pub density: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    pub damping: f64,
    pub overrides: Vec<SupportOverrideFile>,
    pub installation: InstallationFile,
    pub height_offsets: Vec<f64>,
    pub height_tolerance: f64,
    pub height_distribution: HeightDistributionFile,
    pub height_seed: i64,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum InstallationFile {
    Sagged,
    Levelled,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum HeightDistributionFile {
    Normal,
    Uniform,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SupportOverrideFile {
    pub index: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DampingFile {
    pub alpha: f64,
    pub beta: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PantographFile {
    pub masses: Vec<f64>,
    pub stiffnesses: Vec<f64>,
    pub dampings: Vec<f64>,
    pub static_force: f64,
    pub static_force_reference: ForceReferenceFile,
    pub trailing: Vec<TrailingFile>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum ForceReferenceFile {
    Standstill,
    Mean,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TrailingFile {
    pub distance: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub masses: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffnesses: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dampings: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_force: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ContactFile {
    pub stiffness: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SimulationFile {
    pub speeds_kmh: Vec<f64>,
    pub time_step: TimeStepFile,
    pub newmark_gamma: f64,
    pub newmark_beta: f64,
    pub gravity: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EvaluationFile {
    pub first_span: i64,
    pub last_span: i64,
    pub filter_cutoff: f64,
    pub filter_order: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_m: Option<f64>,
    pub filter: FilterFile,
    pub std_ddof: i64,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum FilterFile {
    ZeroPhase,
    Causal,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct IrregularityFile {
    pub wear_depth: f64,
    pub wear_wavelength: f64,
    pub harmonics: Vec<HarmonicFile>,
    pub profile: String,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HarmonicFile {
    pub amplitude: f64,
    pub wavelength: f64,
    #[serde(default)]
    pub phase: f64,
}

/// `simulation.time_step`: seconds, or a word (only `"auto"` is valid).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub(super) enum TimeStepFile {
    Seconds(f64),
    Word(String),
}
