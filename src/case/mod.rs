//! Case definition: the TOML schema, its defaults, and validation.
//!
//! A case is read in three layers, each overriding the one before: the embedded reference case
//! (`default.toml`, the single source of defaults), an optional user file (which only needs the
//! keys it changes), and `--set key=value` overrides. The merged tree is then validated into a
//! [`Case`], whose fields are plain SI values. Studies vary a case through the same dotted paths
//! ([`CaseTree::set`]), so a parameter of a study is exactly a key of the case file.

mod error;
mod file;
mod real_line;

pub use error::{number, CaseError};

use file::{BeamFile, CaseFile, SupportModelFile};
use serde::Deserialize;
use toml::{Table, Value};

/// The embedded reference case (commented TOML), printed by `rocs case`.
pub const REFERENCE_CASE_TOML: &str = include_str!("default.toml");

/// Keys that are valid although the reference case leaves them out.
const OPTIONAL_KEYS: &[&str] = &[
    "supports.stiffness",
    "supports.mass",
    "evaluation.from_m",
    "evaluation.to_m",
];

/// Largest number of time steps of one run: the histories of a run take 40 bytes a step.
const MAX_TIME_STEPS: f64 = 2.5e7;

/// Highest train speed a case may ask for \[km/h\]: twice the 250 km/h up to which the default
/// discretisation is shown converged (docs/model.md, "Discretisation"), and far beyond the
/// speeds rigid conductor rails are built for: above it the model (no aerodynamic uplift, a
/// pantograph of three lumped masses) is outside what it was made and checked for.
pub const MAX_SPEED_KMH: f64 = 500.0;

/// Highest filter cut-off \[Hz\]: 25 × EN 50317's 20 Hz band. The lumped pantograph and the
/// beam rail are models of the low band, and the automatic step `1/(100 f_c)` is 20 µs there.
pub const MAX_FILTER_CUTOFF: f64 = 500.0;

/// Standard gravity [m/s²].
pub const GRAVITY: f64 = 9.81;

/// Beam theory of the rail elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeamTheory {
    /// Shear-flexible beam, `φ = 12 EI / (κGA l²)`.
    Timoshenko,
    /// Shear-rigid beam, `φ = 0`.
    EulerBernoulli,
}

/// Geometry of the line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Distance between supports \[m\]; with unequal spans, their mean.
    pub span_length: f64,
    /// Number of spans.
    pub n_spans: usize,
    /// Beam elements per span (the requested element size is each span's length over this).
    pub elements_per_span: usize,
    /// Length of each span \[m\], `n_spans` entries.
    pub span_lengths: Vec<f64>,
    /// End conditions of the rail.
    pub ends: LineEnds,
    /// How a point inside an element deflects.
    pub interior_deflection: InteriorDeflection,
}

/// How the rail's deflection at a point inside an element (the contact point) is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InteriorDeflection {
    /// The Hermite interpolation of the nodes plus the element's static deflection with its
    /// nodes held, under the contact forces and its weight: exact in statics on any mesh.
    Static,
    /// The Hermite interpolation of the nodes only (the paper's finite elements).
    Interpolated,
}

/// End conditions of the rail (the same at both ends).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LineEnds {
    /// The end supports are ordinary supports.
    Support,
    /// Vertical displacement held at the end nodes; no end support.
    Pinned,
    /// Vertical displacement and rotation held at the end nodes; no end support.
    Clamped,
    /// No end support: the end spans cantilever.
    Free,
}

impl LineEnds {
    /// Whether the end supports exist (spring, damper and mass at the end nodes).
    pub fn has_end_supports(self) -> bool {
        self == LineEnds::Support
    }
}

impl Line {
    /// `n_spans` equal spans with supports at the ends.
    pub fn uniform(span_length: f64, n_spans: usize, elements_per_span: usize) -> Self {
        Line {
            span_length,
            n_spans,
            elements_per_span,
            span_lengths: vec![span_length; n_spans],
            ends: LineEnds::Support,
            interior_deflection: InteriorDeflection::Static,
        }
    }

    /// Whether all spans have the same length (bit for bit).
    pub fn is_uniform(&self) -> bool {
        self.span_lengths.iter().all(|&l| l == self.span_lengths[0])
    }

    /// Support positions along the line \[m\], `n_spans + 1` of them, from `0`. Equal spans give
    /// `i · L` exactly (as a product, not a running sum), so that a line written as
    /// `span_lengths` with equal entries is the same line as `span_length × n_spans`.
    pub fn support_positions(&self) -> Vec<f64> {
        if self.is_uniform() {
            let l = self.span_lengths[0];
            (0..=self.n_spans).map(|i| i as f64 * l).collect()
        } else {
            std::iter::once(0.0)
                .chain(self.span_lengths.iter().scan(0.0, |x, &l| {
                    *x += l;
                    Some(*x)
                }))
                .collect()
        }
    }

    /// The spans in words, for a listing's first line: `30 spans × 8 m`, or with unequal
    /// spans `36 spans of 8–10 m, 325.5 m in all; mean span L = 9.042 m`, since the mean is what
    /// a single `L` (`span_length`, the span-passing frequency v/L) then stands for.
    pub fn spans_text(&self) -> String {
        if self.is_uniform() {
            return format!("{} spans × {} m", self.n_spans, number(self.span_length));
        }
        let (shortest, longest) = self
            .span_lengths
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
        format!(
            "{} spans of {}–{} m, {} m in all; mean span L = {:.3} m",
            self.n_spans,
            number(shortest),
            number(longest),
            number(self.length()),
            self.span_length
        )
    }

    /// Length of the whole rail \[m\].
    pub fn length(&self) -> f64 {
        *self
            .support_positions()
            .last()
            .expect("a line has supports")
    }
}

/// Conductor rail + contact wire, one beam.
#[derive(Debug, Clone, PartialEq)]
pub struct Rail {
    /// Beam theory.
    pub beam: BeamTheory,
    /// Axial rigidity EA \[N\].
    pub axial_stiffness: f64,
    /// Bending rigidity EI [N m²].
    pub bending_stiffness: f64,
    /// Shear rigidity κGA \[N\].
    pub shear_stiffness: f64,
    /// Mass per length ρA [kg/m].
    pub mass_per_length: f64,
    /// Rotary inertia per length ρI [kg m].
    pub rotary_inertia: f64,
    /// Point masses on the rail, in increasing `x`.
    pub point_masses: Vec<PointMass>,
    /// Local changes of the cross-section, in increasing `x`, not overlapping.
    pub segments: Vec<RailSegment>,
}

/// A lumped mass attached to the rail (busbar joint, section insulator, clamp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    /// Position along the line \[m\].
    pub x: f64,
    /// Mass \[kg\].
    pub mass: f64,
}

/// An interval `[from, to)` of the rail with its own cross-section data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailSegment {
    /// Start \[m\].
    pub from: f64,
    /// End \[m\].
    pub to: f64,
    /// Axial rigidity EA \[N\].
    pub axial_stiffness: f64,
    /// Bending rigidity EI [N m²].
    pub bending_stiffness: f64,
    /// Shear rigidity κGA \[N\].
    pub shear_stiffness: f64,
    /// Mass per length ρA [kg/m].
    pub mass_per_length: f64,
    /// Rotary inertia per length ρI [kg m].
    pub rotary_inertia: f64,
}

/// How the supports were installed.
#[derive(Debug, Clone, PartialEq)]
pub struct Installation {
    /// `true`: every support pre-loaded to stand at its design height under gravity
    /// ("levelled"); `false`: springs unloaded with the rail straight ("sagged").
    pub levelled: bool,
    /// Height deviation of each support from its design height \[m\], up positive, one per
    /// support (`n_spans + 1`), explicit offsets plus the random draw.
    pub height_offsets: Vec<f64>,
}

impl Installation {
    /// Whether the installation loads nothing: sagged with no offsets (the paper's line).
    pub fn is_plain(&self) -> bool {
        !self.levelled && self.height_offsets.iter().all(|&d| d == 0.0)
    }
}

/// Height of the contact surface above the straight wire, `r(x)` \[m\] (up positive).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Irregularity {
    /// Periodic wear depth A \[m\]: `W(x) = A/2 (1 − cos 2πx/λ)`.
    pub wear_depth: f64,
    /// Wear wavelength λ \[m\].
    pub wear_wavelength: f64,
    /// Harmonics `a sin(2πx/λ + φ)`: (amplitude \[m\], wavelength \[m\], phase \[rad\]).
    pub harmonics: Vec<(f64, f64, f64)>,
    /// Measured profile: positions \[m\] (increasing) and heights \[m\], linearly interpolated.
    pub profile: Option<(Vec<f64>, Vec<f64>)>,
}

impl Irregularity {
    /// Whether `r(x) = 0` everywhere.
    pub fn is_none(&self) -> bool {
        self.wear_depth == 0.0 && self.harmonics.is_empty() && self.profile.is_none()
    }

    /// The wavelengths \[m\] of the wear (when it has a depth) and of the harmonics (with an
    /// amplitude), each with its case field.
    pub fn wavelengths(&self) -> Vec<(String, f64)> {
        let wear = (self.wear_depth != 0.0).then(|| {
            (
                "irregularity.wear_wavelength".to_string(),
                self.wear_wavelength,
            )
        });
        let harmonics = self
            .harmonics
            .iter()
            .enumerate()
            .filter(|(_, h)| h.0 != 0.0)
            .map(|(i, &(_, wavelength, _))| {
                (
                    format!("irregularity.harmonics[{i}].wavelength"),
                    wavelength,
                )
            });
        wear.into_iter().chain(harmonics).collect()
    }

    /// `r(x)` \[m\].
    pub fn height(&self, x: f64) -> f64 {
        use std::f64::consts::TAU;
        let mut r = 0.0;
        if self.wear_depth != 0.0 {
            r += 0.5 * self.wear_depth * (1.0 - (TAU * x / self.wear_wavelength).cos());
        }
        for &(a, l, phase) in &self.harmonics {
            r += a * (TAU * x / l + phase).sin();
        }
        if let Some((xs, hs)) = &self.profile {
            r += real_line::interpolate(xs, hs, x);
        }
        r
    }
}

/// Most a measured profile's aliases may add to its content in the filter's band, relative
/// (the 0.5 % the default discretisation keeps) ...
pub const PROFILE_ALIAS_RELATIVE: f64 = 0.005;
/// ... or in absolute terms \[m\] RMS (0.1 µm: below a survey's accuracy; through a contact
/// stiffness of 1e5 N/m, 0.01 N).
pub const PROFILE_ALIAS_FLOOR_M: f64 = 1e-7;

/// Refuses a measured profile whose content shorter than two steps of travel aliases into the
/// filter's band at speed `v` \[km/h\] with the step `step` \[s\] (docs/model.md,
/// "Contact-surface irregularity"), naming the step that would resolve it if one of up to 64
/// times shorter does. `starts` \[m\] are where the pantographs start (the leading one first):
/// each reads the profile on its own grid, shifted by its start modulo the step of travel, and
/// a feature shorter than a step can alias on one grid and not on another.
#[allow(clippy::too_many_arguments)] // the case's numbers the check needs, named
fn profile_aliasing_check(
    xs: &[f64],
    hs: &[f64],
    length: f64,
    v: f64,
    step: f64,
    time_step: TimeStep,
    filter_cutoff: f64,
    starts: &[f64],
) -> Result<(), CaseError> {
    let band_per_m = filter_cutoff / (v / 3.6);
    let at = |dt: f64, start: f64| {
        let step_m = v / 3.6 * dt;
        real_line::profile_aliasing(xs, hs, length, step_m, band_per_m, start.rem_euclid(step_m))
    };
    let too_much = |a: &real_line::ProfileAliasing| {
        a.aliased_m > PROFILE_ALIAS_FLOOR_M && a.aliased_m > PROFILE_ALIAS_RELATIVE * a.band_m
    };
    // The first pantograph whose grid shows too much (grids that fall on the same points are
    // estimated once: the estimates are memoised by their start).
    let Some((which, a)) = (starts.iter().enumerate())
        .map(|(i, &start)| (i, at(step, start)))
        .find(|(_, a)| too_much(a))
    else {
        return Ok(());
    };
    let pantograph = match (which, starts.len()) {
        (_, 1) => String::new(),
        (0, _) => " for the leading pantograph".into(),
        (i, _) => format!(" for pantograph.trailing[{}]", i - 1),
    };
    let micrometres = |m: f64| match m > 0.0 {
        true => number(three_digits(1e6 * m, f64::round)),
        false => "0".into(),
    };
    let remedy = match (1..=6)
        .map(|k| step / f64::from(1u32 << k))
        .find(|&dt| starts.iter().all(|&start| !too_much(&at(dt, start))))
    {
        Some(dt) => format!("a time step of {} s resolves it", number(dt)),
        None => "no time step down to 1/64 of this one resolves it".into(),
    };
    Err(CaseError::range(
        "irregularity.profile",
        format!(
            "a profile with {} µm RMS in the {} Hz band at {} km/h{pantograph}",
            micrometres(a.band_m),
            number(filter_cutoff),
            number(v)
        ),
        &format!(
            "its content shorter than two steps of travel, {} m at the time step {} s{}, \
aliases into the band as {} µm RMS, more than {} % of the profile's own and more than {} µm: \
low-pass (smooth) the profile to wavelengths above {} m first, or give a smaller \
simulation.time_step; {remedy}",
            number(three_digits(2.0 * v / 3.6 * step, f64::ceil)),
            number(step),
            if time_step == TimeStep::Auto {
                " (auto)"
            } else {
                ""
            },
            micrometres(a.aliased_m),
            number(100.0 * PROFILE_ALIAS_RELATIVE),
            micrometres(PROFILE_ALIAS_FLOOR_M),
            number(three_digits(
                MIN_STEPS_PER_WAVELENGTH * v / 3.6 * step,
                f64::ceil
            )),
        ),
    ))
}

/// What the static force of a pantograph means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceReference {
    /// The contact force at standstill at the start point.
    Standstill,
    /// The quasi-static contact force averaged over the evaluation window (EN 50367).
    Mean,
}

/// How the contact force is low-pass filtered before the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// Forward and backward (SciPy `sosfiltfilt`).
    ZeroPhase,
    /// One forward pass from the steady state of the first sample (SciPy `sosfilt`, `zi·x[0]`).
    Causal,
}

/// One support: a vertical spring, damper and lumped mass on the rail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    /// Vertical stiffness [N/m].
    pub stiffness: f64,
    /// Lumped mass \[kg\].
    pub mass: f64,
    /// Viscous damping [N s/m].
    pub damping: f64,
}

/// Rayleigh damping `C = α M + β K`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayleighDamping {
    /// Mass-proportional coefficient α [1/s].
    pub alpha: f64,
    /// Stiffness-proportional coefficient β \[s\].
    pub beta: f64,
}

/// Lumped-mass pantograph: a chain of masses, panhead first.
#[derive(Debug, Clone, PartialEq)]
pub struct Pantograph {
    /// Masses \[kg\], `masses[0]` the panhead.
    pub masses: Vec<f64>,
    /// `stiffnesses[i]` joins mass `i` to mass `i+1` (the last one to the car body) [N/m].
    pub stiffnesses: Vec<f64>,
    /// Dampers, placed like the springs [N s/m].
    pub dampings: Vec<f64>,
    /// Static contact force \[N\], as [`Pantograph::static_force_reference`] defines it.
    pub static_force: f64,
    /// What `static_force` means.
    pub static_force_reference: ForceReference,
    /// Distance behind the first pantograph of the train \[m\] (0 for the first).
    pub distance: f64,
}

/// Fewest steps of travel over the shortest wavelength of the contact surface's wear and
/// harmonics (a measured profile is not checked: see docs/model.md, "Contact-surface
/// irregularity"). Ten samples per period keep the wave's frequency `v/λ` at a fifth of the
/// sampling's Nyquist limit, far from aliasing.
pub const MIN_STEPS_PER_WAVELENGTH: f64 = 10.0;

/// `x > 0` to three significant digits, rounded by `round` (`f64::floor`, `f64::ceil`): a
/// limit in a message that, taken as given, is on the right side of it.
fn three_digits(x: f64, round: fn(f64) -> f64) -> f64 {
    // Divide by an exact power of ten, never multiply by an inexact one: 106 / 10 is the
    // double nearest 10.6 and prints as such, 106 × 0.1 printed as 10.600000000000001.
    let exponent = x.log10().floor() as i32 - 2;
    if exponent < 0 {
        let inverse = 10f64.powi(-exponent);
        round(x * inverse) / inverse
    } else {
        let scale = 10f64.powi(exponent);
        round(x / scale) * scale
    }
}

/// The key of the time step, which takes a number or `"auto"`.
const TIME_STEP_KEY: &str = "simulation.time_step";

/// Steps per period of the filter cut-off frequency under `time_step = "auto"` (see
/// [`TimeStep::Auto`]).
pub const AUTO_STEPS_PER_CUTOFF_PERIOD: f64 = 100.0;

/// Steps per element passage (`l_e / v`) under `time_step = "auto"` (see [`TimeStep::Auto`]).
pub const AUTO_STEPS_PER_ELEMENT_PASSAGE: f64 = 20.0;

/// The time step of a case: given, or chosen per speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    /// A fixed step \[s\].
    Fixed(f64),
    /// `Δt = min(1 / (100 f_c), l_e / (20 v))`: 100 steps per period of the filter cut-off
    /// `f_c` (the highest frequency kept in the statistics; average-acceleration Newmark then
    /// lengthens periods in the band by at most `(π/100)²/3 = 3.3e-4`), and at least 20 steps
    /// while the contact point crosses one element (`l_e` the element length, `v` the speed),
    /// which binds only above 288 km/h with the default mesh (0.8 m elements). The measured convergence is in
    /// docs/model.md ("Discretisation").
    Auto,
}

impl TimeStep {
    /// The step \[s\] at `speed_kmh` on elements of length `element_length` \[m\], with the filter
    /// cut-off `filter_cutoff` \[Hz\].
    pub fn at(&self, speed_kmh: f64, element_length: f64, filter_cutoff: f64) -> f64 {
        match *self {
            TimeStep::Fixed(dt) => dt,
            TimeStep::Auto => (1.0 / (AUTO_STEPS_PER_CUTOFF_PERIOD * filter_cutoff))
                .min(element_length / (AUTO_STEPS_PER_ELEMENT_PASSAGE * speed_kmh / 3.6)),
        }
    }
}

impl std::fmt::Display for TimeStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TimeStep::Fixed(dt) => write!(f, "{dt} s"),
            TimeStep::Auto => write!(f, "auto"),
        }
    }
}

/// Time integration settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// Train speeds [km/h].
    pub speeds_kmh: Vec<f64>,
    /// Time step: fixed \[s\] or `auto` (per speed, see [`Case::time_step`]).
    pub time_step: TimeStep,
    /// Newmark γ.
    pub newmark_gamma: f64,
    /// Newmark β.
    pub newmark_beta: f64,
    /// Gravity on the rail and support masses.
    pub gravity: bool,
}

/// Where and how the contact force is evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// First span of the window, counted from 1.
    pub first_span: usize,
    /// Last span of the window, counted from 1, inclusive.
    pub last_span: usize,
    /// Low-pass cut-off \[Hz\].
    pub filter_cutoff: f64,
    /// Butterworth order.
    pub filter_order: usize,
    /// Start of the window \[m\].
    pub from_m: f64,
    /// End of the window \[m\] (exclusive).
    pub to_m: f64,
    /// Zero-phase or causal filter.
    pub filter: FilterKind,
    /// Degrees of freedom of σ: 0 (population) or 1 (sample).
    pub std_ddof: usize,
}

/// A validated case: every value finite and in range.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Case name.
    pub name: String,
    /// Line geometry.
    pub line: Line,
    /// Rail properties.
    pub rail: Rail,
    /// One entry per support, `n_spans + 1` of them.
    pub supports: Vec<Support>,
    /// Rayleigh damping of rail + supports.
    pub damping: RayleighDamping,
    /// Pantograph (the first one of the train).
    pub pantograph: Pantograph,
    /// Further pantographs of the train, in increasing distance behind the first.
    pub trailing: Vec<Pantograph>,
    /// How the supports were installed, with their height offsets.
    pub installation: Installation,
    /// Irregularity of the contact surface.
    pub irregularity: Irregularity,
    /// Penalty contact stiffness k_c [N/m].
    pub contact_stiffness: f64,
    /// Integration settings.
    pub simulation: Simulation,
    /// Evaluation window and filter.
    pub evaluation: Evaluation,
    tree: CaseTree,
}

impl Case {
    /// The reference case `chen2023`.
    pub fn reference() -> Case {
        CaseTree::reference()
            .build()
            .expect("the embedded reference case is valid")
    }

    /// Evaluation window `[start, end)` along the line \[m\].
    pub fn evaluation_window(&self) -> (f64, f64) {
        (self.evaluation.from_m, self.evaluation.to_m)
    }

    /// Every pantograph of the train, the first one first.
    pub fn pantographs(&self) -> impl Iterator<Item = &Pantograph> {
        std::iter::once(&self.pantograph).chain(&self.trailing)
    }

    /// Element length \[m\] (all elements are equal).
    pub fn element_length(&self) -> f64 {
        self.line.span_length / self.line.elements_per_span as f64
    }

    /// The time step \[s\] of a run at `speed_kmh` (resolves `time_step = "auto"`).
    pub fn time_step(&self, speed_kmh: f64) -> f64 {
        self.simulation.time_step.at(
            speed_kmh,
            self.element_length(),
            self.evaluation.filter_cutoff,
        )
    }

    /// About how many time steps a run at `speed_kmh` takes (the line's length over the
    /// distance per step): what a run costs, to group runs of equal length.
    pub fn time_steps(&self, speed_kmh: f64) -> f64 {
        self.line.length() / (speed_kmh / 3.6 * self.time_step(speed_kmh))
    }

    /// The merged case tree this case was built from (to echo or vary it).
    pub fn tree(&self) -> &CaseTree {
        &self.tree
    }

    /// Whether a run of `self` and a run of `other` at the same speed are the same
    /// simulation: every validated value equal except the list of speeds (and the tree, which
    /// may spell the same case differently). A study uses it to refuse a parameter that
    /// changes nothing.
    pub fn same_simulation(&self, other: &Case) -> bool {
        let strip = |c: &Case| {
            let mut c = c.clone();
            c.simulation.speeds_kmh.clear();
            c.tree = CaseTree {
                table: Table::new(),
                base_dir: None,
            };
            c
        };
        strip(self) == strip(other)
    }
}

/// A case as a TOML tree: the reference case with user changes merged in.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseTree {
    table: Table,
    /// Directory of the case file, against which relative file names in it are resolved.
    base_dir: Option<std::path::PathBuf>,
}

#[derive(Debug, Clone)]
enum Segment {
    Key(String),
    Index(usize),
}

/// Checks that `path` is a well-formed case path (keys joined by `.`, canonical indices):
/// [`CaseError::BadPath`] says what is wrong. Whether the case has the field is another matter.
pub fn check_path(path: &str) -> Result<(), CaseError> {
    parse_path(path).map(|_| ())
}

fn parse_path(path: &str) -> Result<Vec<Segment>, CaseError> {
    let bad = |reason: String| CaseError::BadPath {
        path: path.to_string(),
        reason,
    };
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(bad("an empty key".into()));
        }
        if !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(format!(
                "`{key}` is not a key (ASCII letters, digits and `_`)"
            )));
        }
        out.push(Segment::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| bad("a `[` without its `]`".into()))?;
            let text = &rest[1..close];
            // Only the canonical spelling, so that one element has one path: `[00]` and `[+0]`
            // were `[0]` too, and a space listing both varied one field twice (the CLI audit
            // of session 14).
            let canonical = !text.is_empty()
                && text.bytes().all(|b| b.is_ascii_digit())
                && (text == "0" || !text.starts_with('0'));
            let index = text.parse().ok().filter(|_| canonical).ok_or_else(|| {
                bad(format!(
                    "`[{text}]` is not an index (0, 1, 2, …: digits, no sign, no leading zero)"
                ))
            })?;
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(bad(format!("`{rest}` after `]`")));
            }
        }
    }
    Ok(out)
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "true or false",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// Makes `value` the type of `reference` where that is lossless (TOML `8` for a float field),
/// or says which type was expected.
fn coerce(field: &str, reference: &Value, value: Value) -> Result<Value, CaseError> {
    let wrong = |v: &Value| CaseError::WrongType {
        field: field.to_string(),
        message: format!(
            "expected {}, got {} ({})",
            type_name(reference),
            type_name(v),
            match v {
                Value::Float(x) => number(*x),
                other => other.to_string(),
            }
        ),
    };
    match (reference, value) {
        // `simulation.time_step` is a number of seconds or "auto".
        (Value::String(_), Value::Integer(i)) if field == TIME_STEP_KEY => {
            Ok(Value::Float(i as f64))
        }
        (Value::String(_), v @ Value::Float(_)) if field == TIME_STEP_KEY => Ok(v),
        (Value::Float(_), v @ Value::String(_)) if field == TIME_STEP_KEY => Ok(v),
        (Value::Float(_), Value::Integer(i)) => Ok(Value::Float(i as f64)),
        (Value::Integer(_), Value::Float(f)) if f.fract() == 0.0 && f.abs() < 1e15 => {
            Ok(Value::Integer(f as i64))
        }
        (Value::Array(r), Value::Array(items)) => match r.first() {
            Some(first) if !matches!(first, Value::Table(_)) => items
                .into_iter()
                .enumerate()
                .map(|(i, v)| coerce(&format!("{field}[{i}]"), first, v))
                .collect::<Result<Vec<_>, _>>()
                .map(Value::Array),
            _ => Ok(Value::Array(items)),
        },
        (Value::Table(_), v @ Value::Table(_)) => Ok(v),
        (r, v) if std::mem::discriminant(r) == std::mem::discriminant(&v) => Ok(v),
        (_, v) => Err(wrong(&v)),
    }
}

fn optional_reference(path: &str) -> Option<Value> {
    OPTIONAL_KEYS.contains(&path).then_some(Value::Float(0.0))
}

fn allowed_keys(table: &Table, prefix: &str) -> String {
    let mut keys: Vec<String> = table.keys().cloned().collect();
    keys.extend(
        OPTIONAL_KEYS
            .iter()
            .filter_map(|k| k.strip_prefix(prefix))
            .filter(|k| !k.contains('.'))
            .map(str::to_string),
    );
    keys.join(", ")
}

fn merge_into(
    base: &mut Table,
    reference: &Table,
    user: Table,
    prefix: &str,
    source_name: &str,
) -> Result<(), CaseError> {
    for (key, value) in user {
        let path = format!("{prefix}{key}");
        let reference_value = match reference.get(&key) {
            Some(r) => r.clone(),
            None => optional_reference(&path).ok_or_else(|| CaseError::UnknownKey {
                source_name: source_name.to_string(),
                key: path.clone(),
                allowed: allowed_keys(reference, prefix),
            })?,
        };
        match (base.get_mut(&key), value, &reference_value) {
            (Some(Value::Table(b)), Value::Table(u), Value::Table(r)) => {
                merge_into(b, r, u, &format!("{path}."), source_name)?
            }
            (_, value, reference_value) => {
                let v = coerce(&path, reference_value, value)?;
                base.insert(key, v);
            }
        }
    }
    Ok(())
}

/// Sets `value` at `segments` below `node`, whose entries must exist except a last key (an
/// optional key of a table); the value takes the type of the one it replaces.
fn set_in_value(
    node: &mut Value,
    segments: &[Segment],
    value: Value,
    path: &str,
) -> Result<(), CaseError> {
    let Some((first, rest)) = segments.split_first() else {
        let v = coerce(path, node, value)?;
        *node = v;
        return Ok(());
    };
    let child = match (first, node) {
        (Segment::Index(i), Value::Array(a)) => {
            let len = a.len();
            // The user's value is shown, as for a trailing index (`CaseTree::set`), not the
            // index: "`rail.point_masses[0].mass` = 0: index must be …" read as the mass.
            a.get_mut(*i).ok_or_else(|| {
                CaseError::range(
                    path,
                    value.to_string(),
                    &format!("no such element: index {i} must be below the array's length {len}"),
                )
            })?
        }
        (Segment::Key(k), Value::Table(t)) => {
            if rest.is_empty() && !t.contains_key(k) {
                // An optional key of the table: its type is checked when the case is built.
                t.insert(k.clone(), value);
                return Ok(());
            }
            t.get_mut(k).ok_or_else(|| CaseError::UnknownKey {
                source_name: "--set".into(),
                key: path.to_string(),
                allowed: "the keys of that table".into(),
            })?
        }
        (Segment::Index(i), _) => {
            return Err(CaseError::BadPath {
                path: path.to_string(),
                reason: format!("`[{i}]` indexes what is not a list"),
            })
        }
        (Segment::Key(k), _) => {
            return Err(CaseError::BadPath {
                path: path.to_string(),
                reason: format!("`{k}` names a key inside what is not a table"),
            })
        }
    };
    set_in_value(child, rest, value, path)
}

/// The embedded reference case, parsed once: every [`CaseTree::set`] and every build checks
/// against it, and a study builds a case per run (parsing it each time cost about 0.7 ms).
fn reference_table() -> &'static Table {
    static TABLE: std::sync::LazyLock<Table> = std::sync::LazyLock::new(|| {
        REFERENCE_CASE_TOML
            .parse::<Table>()
            .expect("embedded reference case parses")
    });
    &TABLE
}

impl CaseTree {
    /// The embedded reference case.
    pub fn reference() -> Self {
        CaseTree {
            table: reference_table().clone(),
            base_dir: None,
        }
    }

    /// The reference case on 8 spans (spans 3–6 evaluated): for unit tests that run it
    /// several times.
    #[cfg(test)]
    pub(crate) fn short_reference() -> Self {
        let mut tree = Self::reference();
        for s in [
            "line.n_spans=8",
            "evaluation.first_span=3",
            "evaluation.last_span=6",
        ] {
            tree.set_assignment(s).expect("a valid assignment");
        }
        tree
    }

    /// Merges a TOML document (a full or partial case) into this tree.
    pub fn merge_toml(&mut self, text: &str, source_name: &str) -> Result<(), CaseError> {
        let user: Table = text
            .parse()
            .map_err(|e: toml::de::Error| CaseError::Malformed {
                source_name: source_name.to_string(),
                message: e.to_string().trim().to_string(),
            })?;
        merge_into(&mut self.table, reference_table(), user, "", source_name)
    }

    /// The reference case with the file at `path` merged in (at most
    /// [`crate::fsio::MAX_CASE_FILE_BYTES`] read).
    pub fn from_file(path: &std::path::Path) -> Result<Self, CaseError> {
        let text =
            crate::fsio::read_text_capped(path, crate::fsio::MAX_CASE_FILE_BYTES).map_err(|e| {
                CaseError::Io {
                    path: path.display().to_string(),
                    message: e.to_string(),
                }
            })?;
        let mut tree = Self::reference();
        tree.merge_toml(&text, &path.display().to_string())?;
        tree.base_dir = path.parent().map(std::path::Path::to_path_buf);
        Ok(tree)
    }

    /// This case with another discretisation (`simulation.time_step` \[s\] and
    /// `line.elements_per_span`), built: how the discretisation check and the convergence
    /// studies refine a case. A valid case stays valid when finer, except past the size limits
    /// (then an error names them).
    pub fn with_discretisation(
        &self,
        time_step: f64,
        elements_per_span: usize,
    ) -> Result<Case, CaseError> {
        let mut tree = self.clone();
        tree.set("simulation.time_step", Value::Float(time_step))?;
        tree.set(
            "line.elements_per_span",
            Value::Integer(elements_per_span as i64),
        )?;
        tree.build()
    }

    /// Sets the value at a dotted path such as `rail.bending_stiffness` or `pantograph.masses[0]`.
    pub fn set(&mut self, path: &str, value: Value) -> Result<(), CaseError> {
        let segments = parse_path(path)?;
        let reference = reference_table();
        let mut node = &mut self.table;
        let mut reference_node = Some(reference);
        let mut prefix = String::new();
        let (last, parents) = segments.split_last().expect("a path has one segment");
        // Walk the table keys; an index can only come last in the case format.
        for seg in parents {
            let Segment::Key(k) = seg else {
                return Err(CaseError::BadPath {
                    path: path.to_string(),
                    reason: "an index where a key belongs".into(),
                });
            };
            let allowed = reference_node.map(|r| allowed_keys(r, &prefix));
            reference_node = reference_node
                .and_then(|r| r.get(k))
                .and_then(Value::as_table);
            match node.get_mut(k) {
                Some(Value::Table(t)) => node = t,
                _ => {
                    return Err(CaseError::UnknownKey {
                        source_name: "--set".into(),
                        key: format!("{prefix}{k}"),
                        allowed: allowed.unwrap_or_default(),
                    })
                }
            }
            prefix = format!("{prefix}{k}.");
        }
        let unknown = |key: String, allowed: String| CaseError::UnknownKey {
            source_name: "--set".into(),
            key,
            allowed,
        };
        match last {
            Segment::Key(k) => {
                let full = format!("{prefix}{k}");
                let reference_value = reference_node
                    .and_then(|r| r.get(k))
                    .cloned()
                    .or_else(|| optional_reference(&full))
                    .ok_or_else(|| {
                        unknown(
                            full.clone(),
                            allowed_keys(reference_node.unwrap_or(reference), &prefix),
                        )
                    })?;
                match (node.get_mut(k), value, &reference_value) {
                    // A table merges in, as a case file's table does: the keys it leaves
                    // out keep their values (it replaced the whole table, which then
                    // failed for the keys it lacked).
                    (Some(Value::Table(base)), Value::Table(user), Value::Table(r)) => {
                        merge_into(base, r, user, &format!("{full}."), "--set")?
                    }
                    (_, value, reference_value) => {
                        let v = coerce(&full, reference_value, value)?;
                        node.insert(k.clone(), v);
                    }
                }
            }
            Segment::Index(_) => {
                return Err(CaseError::BadPath {
                    path: path.to_string(),
                    reason: "an index where a key belongs".into(),
                });
            }
        }
        Ok(())
    }

    /// Applies `key=value`; the value is read as TOML (`1.89e5`, `true`, `[90, 120]`), or as a
    /// plain string when it is not valid TOML (`rail.beam=euler-bernoulli`).
    pub fn set_assignment(&mut self, assignment: &str) -> Result<(), CaseError> {
        let (key, raw) = assignment
            .split_once('=')
            .ok_or_else(|| CaseError::BadOverride(assignment.to_string()))?;
        let (key, raw) = (key.trim(), raw.trim());
        let value = format!("v = {raw}")
            .parse::<Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| Value::String(raw.to_string()));
        self.set_path(key, value)
    }

    /// Like [`CaseTree::set`] but also accepts indices: a trailing one (`pantograph.masses[0]`)
    /// and ones into arrays of tables (`rail.point_masses[0].mass`,
    /// `pantograph.trailing[1].masses[0]`).
    pub fn set_path(&mut self, path: &str, value: Value) -> Result<(), CaseError> {
        let segments = parse_path(path)?;
        if let Some(k) = segments
            .iter()
            .position(|s| matches!(s, Segment::Index(_)))
            .filter(|&k| k + 1 < segments.len())
        {
            // An index into an array of tables: edit a copy of the array, then set it whole.
            let array_path = path[..path.find('[').expect("an index segment")].to_string();
            let mut array = match self.get(&array_path) {
                Some(v @ Value::Array(_)) => v.clone(),
                Some(other) => {
                    return Err(CaseError::WrongType {
                        field: array_path,
                        message: format!("is {}, not an array", type_name(other)),
                    })
                }
                None => return self.set(&array_path, Value::Array(vec![])),
            };
            set_in_value(&mut array, &segments[k..], value, path)?;
            return self.set(&array_path, array);
        }
        match segments.last() {
            Some(Segment::Index(i)) => {
                let array_path = path[..path.rfind('[').expect("index segment")].to_string();
                let mut array = match self.get(&array_path) {
                    Some(Value::Array(a)) => a.clone(),
                    Some(other) => {
                        return Err(CaseError::WrongType {
                            field: array_path,
                            message: format!("is {}, not an array", type_name(other)),
                        })
                    }
                    None => {
                        // Let `set` produce the unknown-key error.
                        return self.set(&array_path, Value::Array(vec![]));
                    }
                };
                if *i >= array.len() {
                    return Err(CaseError::range(
                        path,
                        value.to_string(),
                        &format!(
                            "no such element: index {i} must be below the array's length {}",
                            array.len()
                        ),
                    ));
                }
                array[*i] = value;
                self.set(&array_path, Value::Array(array))
            }
            _ => self.set(path, value),
        }
    }

    /// The value at a dotted path (with an optional trailing index), if present.
    pub fn get(&self, path: &str) -> Option<&Value> {
        let segments = parse_path(path).ok()?;
        let mut value: Option<&Value> = None;
        let mut table = Some(&self.table);
        for seg in segments {
            value = match seg {
                Segment::Key(k) => table?.get(&k),
                Segment::Index(i) => value?.as_array()?.get(i),
            };
            table = value.and_then(Value::as_table);
        }
        value
    }

    /// The number at a dotted path, if present and numeric.
    pub fn get_f64(&self, path: &str) -> Option<f64> {
        match self.get(path)? {
            Value::Float(f) => Some(*f),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// The files the case reads, each with the field that names it, resolved as the case
    /// resolves them (today only `irregularity.profile`). A study's fingerprint covers their
    /// content, so that a resume after the file changed is refused instead of mixing results.
    pub fn input_files(&self) -> Vec<(&'static str, std::path::PathBuf)> {
        match self.get("irregularity.profile") {
            Some(Value::String(p)) if !p.is_empty() => vec![(
                "irregularity.profile",
                real_line::profile_path(p, self.base_dir.as_deref()),
            )],
            _ => Vec::new(),
        }
    }

    /// The tree as TOML text (the effective case, to echo in outputs).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(&*self.written_table()).expect("a TOML table serialises")
    }

    /// The tree as JSON (for `summary.json`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(&*self.written_table()).expect("a TOML table converts to JSON")
    }

    /// The table as written out: a relative `irregularity.profile` made absolute from the case
    /// file's folder, so that the text names the same file wherever it is read again. A
    /// study's specification is this text, read back without the case file's folder; before
    /// session 15 a study on a case with a profile failed unless run from that folder.
    fn written_table(&self) -> std::borrow::Cow<'_, Table> {
        use std::borrow::Cow;
        let relative = match self
            .table
            .get("irregularity")
            .and_then(|t| t.get("profile"))
        {
            Some(Value::String(p)) if !p.is_empty() && std::path::Path::new(p).is_relative() => p,
            _ => return Cow::Borrowed(&self.table),
        };
        let resolved = self
            .base_dir
            .as_deref()
            .and_then(|dir| std::path::absolute(real_line::profile_path(relative, Some(dir))).ok())
            .and_then(|path| path.to_str().map(str::to_string));
        let Some(resolved) = resolved else {
            return Cow::Borrowed(&self.table);
        };
        let mut table = self.table.clone();
        if let Some(Value::Table(irregularity)) = table.get_mut("irregularity") {
            irregularity.insert("profile".into(), Value::String(resolved));
        }
        Cow::Owned(table)
    }

    /// Validates the tree into a [`Case`].
    pub fn build(&self) -> Result<Case, CaseError> {
        self.check_choices_and_table_keys()?;
        let file = CaseFile::deserialize(Value::Table(self.table.clone())).map_err(|e| {
            CaseError::WrongType {
                field: "case".into(),
                message: e.to_string().trim().to_string(),
            }
        })?;
        validate(file, self.clone())
    }
}

/// Keys whose value is one of a few words, with those words.
const CHOICES: &[(&str, &[&str])] = &[
    ("rail.beam", &["timoshenko", "euler-bernoulli"]),
    ("line.ends", &["support", "pinned", "clamped", "free"]),
    ("line.interior_deflection", &["static", "interpolated"]),
    (
        "supports.model",
        &["cantilever_rod", "axial_rod", "explicit"],
    ),
    ("supports.installation", &["sagged", "levelled"]),
    ("supports.height_distribution", &["normal", "uniform"]),
    ("pantograph.static_force_reference", &["standstill", "mean"]),
    ("evaluation.filter", &["zero-phase", "causal"]),
];

/// Arrays of tables, with the keys their entries may have.
const TABLE_ARRAYS: &[(&str, &[&str])] = &[
    (
        "rail.point_masses",
        &["mass", "x", "every", "offset", "until"],
    ),
    (
        "rail.segments",
        &[
            "from",
            "to",
            "axial_stiffness",
            "bending_stiffness",
            "shear_stiffness",
            "mass_per_length",
            "rotary_inertia",
        ],
    ),
    (
        "supports.overrides",
        &["index", "stiffness", "mass", "damping"],
    ),
    (
        "pantograph.trailing",
        &[
            "distance",
            "masses",
            "stiffnesses",
            "dampings",
            "static_force",
        ],
    ),
    (
        "irregularity.harmonics",
        &["amplitude", "wavelength", "phase"],
    ),
];

impl CaseTree {
    /// Names the field of a word outside its choices, or of an unknown key in an entry of an
    /// array of tables (before serde, whose messages do not know the path).
    fn check_choices_and_table_keys(&self) -> Result<(), CaseError> {
        for (path, allowed) in CHOICES {
            if let Some(Value::String(v)) = self.get(path) {
                if !allowed.contains(&v.as_str()) {
                    return Err(CaseError::range(
                        *path,
                        format!("{v:?}"),
                        &format!("must be one of {}", allowed.join(", ")),
                    ));
                }
            }
        }
        for (path, keys) in TABLE_ARRAYS {
            let Some(Value::Array(items)) = self.get(path) else {
                continue;
            };
            for (i, item) in items.iter().enumerate() {
                let Value::Table(t) = item else {
                    return Err(CaseError::WrongType {
                        field: format!("{path}[{i}]"),
                        message: format!("expected a table, got {}", type_name(item)),
                    });
                };
                if let Some(k) = t.keys().find(|k| !keys.contains(&k.as_str())) {
                    return Err(CaseError::UnknownKey {
                        source_name: "case".into(),
                        key: format!("{path}[{i}].{k}"),
                        allowed: keys.join(", "),
                    });
                }
            }
        }
        Ok(())
    }
}

fn finite(field: &str, v: f64) -> Result<f64, CaseError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CaseError::range(field, v, "must be a finite number"))
    }
}

fn positive(field: &str, v: f64) -> Result<f64, CaseError> {
    if finite(field, v)? > 0.0 {
        Ok(v)
    } else {
        Err(CaseError::range(field, v, "must be > 0"))
    }
}

fn non_negative(field: &str, v: f64) -> Result<f64, CaseError> {
    if finite(field, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(CaseError::range(field, v, "must be >= 0"))
    }
}

fn within(field: &str, v: i64, lo: i64, hi: i64) -> Result<usize, CaseError> {
    if (lo..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(CaseError::range(
            field,
            v,
            &format!("must be an integer in {lo}..={hi}"),
        ))
    }
}

fn each(
    field: &str,
    values: &[f64],
    check: fn(&str, f64) -> Result<f64, CaseError>,
) -> Result<Vec<f64>, CaseError> {
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| check(&format!("{field}[{i}]"), v))
        .collect()
}

fn validate(f: CaseFile, tree: CaseTree) -> Result<Case, CaseError> {
    // First, so that a value absurdly far from its scale is named itself, not through a
    // quantity it derives (a span of 1e300 m as a run of too many time steps).
    check_magnitudes(&tree)?;
    let line = real_line::line(&f.line)?;
    let length = line.length();
    let mut rail = Rail {
        beam: match f.rail.beam {
            BeamFile::Timoshenko => BeamTheory::Timoshenko,
            BeamFile::EulerBernoulli => BeamTheory::EulerBernoulli,
        },
        axial_stiffness: positive("rail.axial_stiffness", f.rail.axial_stiffness)?,
        bending_stiffness: positive("rail.bending_stiffness", f.rail.bending_stiffness)?,
        shear_stiffness: positive("rail.shear_stiffness", f.rail.shear_stiffness)?,
        mass_per_length: positive("rail.mass_per_length", f.rail.mass_per_length)?,
        rotary_inertia: non_negative("rail.rotary_inertia", f.rail.rotary_inertia)?,
        point_masses: Vec::new(),
        segments: Vec::new(),
    };
    rail.point_masses = real_line::point_masses(&f.rail.point_masses, length)?;
    rail.segments = real_line::segments(&f.rail.segments, &rail, length)?;
    let supports = validate_supports(&f.supports, line.n_spans)?;
    let installation = real_line::installation(&f.supports, &line)?;
    let damping = RayleighDamping {
        alpha: non_negative("damping.alpha", f.damping.alpha)?,
        beta: non_negative("damping.beta", f.damping.beta)?,
    };
    let p = &f.pantograph;
    let n = p.masses.len();
    if !(1..=4).contains(&n) {
        return Err(CaseError::range(
            "pantograph.masses",
            format!("{:?}", p.masses),
            "must list 1 to 4 masses",
        ));
    }
    for (name, len) in [
        ("stiffnesses", p.stiffnesses.len()),
        ("dampings", p.dampings.len()),
    ] {
        if len != n {
            return Err(CaseError::range(
                format!("pantograph.{name}"),
                format!("{len} values"),
                &format!("must have one value per mass ({n})"),
            ));
        }
    }
    let pantograph = Pantograph {
        masses: each("pantograph.masses", &p.masses, positive)?,
        stiffnesses: each("pantograph.stiffnesses", &p.stiffnesses, positive)?,
        dampings: each("pantograph.dampings", &p.dampings, non_negative)?,
        static_force: positive("pantograph.static_force", p.static_force)?,
        static_force_reference: match p.static_force_reference {
            file::ForceReferenceFile::Standstill => ForceReference::Standstill,
            file::ForceReferenceFile::Mean => ForceReference::Mean,
        },
        distance: 0.0,
    };
    let trailing = real_line::trailing(&p.trailing, &pantograph, length)?;
    let irregularity = real_line::irregularity(&f.irregularity, tree.base_dir.as_deref(), length)?;
    let contact_stiffness = positive("contact.stiffness", f.contact.stiffness)?;

    let e = &f.evaluation;
    let filter_cutoff = positive("evaluation.filter_cutoff", e.filter_cutoff)?;
    if filter_cutoff > MAX_FILTER_CUTOFF {
        return Err(CaseError::range(
            "evaluation.filter_cutoff",
            filter_cutoff,
            &format!(
                "must be at most {MAX_FILTER_CUTOFF} Hz: the pantograph and rail models are \
models of the low band (EN 50317's statistics use 20 Hz)"
            ),
        ));
    }
    let filter_order = within("evaluation.filter_order", e.filter_order, 1, 8)?;
    // The window in metres, when given, replaces the spans (which then name the spans it
    // touches).
    let (first_span, last_span) = if e.from_m.is_none() && e.to_m.is_none() {
        let first = within(
            "evaluation.first_span",
            e.first_span,
            1,
            line.n_spans as i64,
        )?;
        let last = within(
            "evaluation.last_span",
            e.last_span,
            first as i64,
            line.n_spans as i64,
        )?;
        (first, last)
    } else {
        (1, line.n_spans)
    };
    let (from_m, to_m) = real_line::window(e, &line, (first_span, last_span))?;
    let (first_span, last_span) = if e.from_m.is_some() {
        let supports = line.support_positions();
        let span_of = |x: f64| supports.partition_point(|&s| s <= x).clamp(1, line.n_spans);
        (span_of(from_m), span_of(to_m - 1e-9 * length))
    } else {
        (first_span, last_span)
    };
    if let Some(last) = trailing.last() {
        let d = last.distance;
        if from_m < d || to_m > length - d {
            return Err(CaseError::range(
                format!("pantograph.trailing[{}].distance", trailing.len() - 1),
                d,
                &format!(
                    "every pantograph must cross the whole evaluation window [{from_m}, {to_m}) m: \
                     the first one starts at x = {d} m and the last one ends at x = {} m",
                    length - d
                ),
            ));
        }
    }
    let evaluation = Evaluation {
        first_span,
        last_span,
        filter_cutoff,
        filter_order,
        from_m,
        to_m,
        filter: match e.filter {
            file::FilterFile::ZeroPhase => FilterKind::ZeroPhase,
            file::FilterFile::Causal => FilterKind::Causal,
        },
        std_ddof: within("evaluation.std_ddof", e.std_ddof, 0, 1)?,
    };

    let s = &f.simulation;
    let time_step = match &s.time_step {
        file::TimeStepFile::Seconds(dt) => {
            let time_step = positive(TIME_STEP_KEY, *dt)?;
            let max_step = 1.0 / (10.0 * filter_cutoff);
            if time_step > max_step {
                return Err(CaseError::range(
                    TIME_STEP_KEY,
                    time_step,
                    &format!(
                        "too coarse for the {filter_cutoff} Hz band: must be at most 1/(10 × cutoff) = {max_step} s, or \"auto\""
                    ),
                ));
            }
            TimeStep::Fixed(time_step)
        }
        file::TimeStepFile::Word(w) if w == "auto" => TimeStep::Auto,
        file::TimeStepFile::Word(w) => {
            return Err(CaseError::range(
                TIME_STEP_KEY,
                format!("{w:?}"),
                "must be a number of seconds > 0 or \"auto\"",
            ))
        }
    };
    let element_length = line.span_length / line.elements_per_span as f64;
    let gamma = finite("simulation.newmark_gamma", s.newmark_gamma)?;
    if !(0.5..=1.0).contains(&gamma) {
        return Err(CaseError::range(
            "simulation.newmark_gamma",
            gamma,
            "must be in [0.5, 1]",
        ));
    }
    let beta = finite("simulation.newmark_beta", s.newmark_beta)?;
    // Below 1e-3 no scheme of the family is left (Fox–Goodwin is 1/12) and `1/(β Δt²)`
    // overflows for a subnormal β (1e-320 made the factorisation fail with an infinite pivot).
    if !(1e-3..=0.5).contains(&beta) {
        return Err(CaseError::range(
            "simulation.newmark_beta",
            beta,
            "must be in [0.001, 0.5] (1/4: average acceleration, 1/6: linear acceleration, \
1/12: Fox–Goodwin)",
        ));
    }
    if s.speeds_kmh.is_empty() {
        return Err(CaseError::range(
            "simulation.speeds_kmh",
            "[]",
            "must list at least one speed",
        ));
    }
    let speeds_kmh = each("simulation.speeds_kmh", &s.speeds_kmh, positive)?;
    for (i, &v) in speeds_kmh.iter().enumerate() {
        if v > MAX_SPEED_KMH {
            return Err(CaseError::range(
                format!("simulation.speeds_kmh[{i}]"),
                v,
                &format!(
                    "must be at most {MAX_SPEED_KMH} km/h (the default discretisation is shown \
converged up to 250 km/h; docs/model.md, \"Discretisation\")"
                ),
            ));
        }
        if let Some(j) = speeds_kmh[..i].iter().position(|&w| w == v) {
            return Err(CaseError::range(
                format!("simulation.speeds_kmh[{i}]"),
                v,
                &format!(
                    "repeats simulation.speeds_kmh[{j}]: list each speed once (a speed's outputs are named by it)"
                ),
            ));
        }
    }
    let window = to_m - from_m;
    for (i, &v) in speeds_kmh.iter().enumerate() {
        let step = time_step.at(v, element_length, filter_cutoff);
        let steps = line.length() / (v / 3.6 * step);
        if steps > MAX_TIME_STEPS {
            let limit = format!(
                "the run would take {} steps (at most {MAX_TIME_STEPS:e}, about 1 GB of histories)",
                number(steps.round())
            );
            // A step the user fixed is what to change; the automatic one follows the speed.
            return Err(match time_step {
                TimeStep::Fixed(_) => CaseError::range(
                    TIME_STEP_KEY,
                    step,
                    &format!("too small for {} km/h: {limit}", number(v)),
                ),
                TimeStep::Auto => CaseError::range(
                    format!("simulation.speeds_kmh[{i}]"),
                    v,
                    &format!("too slow for the time step {} s: {limit}", number(step)),
                ),
            });
        }
        // A surface wave shorter than a few steps of travel is sampled too coarsely: it
        // aliases to a long wave (a 16.8 mm wave at 120 km/h, 2 kHz, ran as a 2.1 m one)
        // whose force enters the filter's band. Refused, with the step that resolves it.
        let step_m = v / 3.6 * step;
        for (field, wavelength) in irregularity.wavelengths() {
            // (1 − 1e-9): ten steps exactly pass whichever way the product rounds.
            if wavelength < MIN_STEPS_PER_WAVELENGTH * step_m * (1.0 - 1e-9) {
                return Err(CaseError::range(
                    field,
                    wavelength,
                    &format!(
                        "too short for the time step {} s{} at {} km/h: a wave must span at \
least {MIN_STEPS_PER_WAVELENGTH} steps of travel, {} m (shorter ones alias into the filter's band); \
a time step of at most {} s resolves it",
                        number(step),
                        if time_step == TimeStep::Auto { " (auto)" } else { "" },
                        number(v),
                        number(three_digits(MIN_STEPS_PER_WAVELENGTH * step_m, f64::ceil)),
                        number(three_digits(
                            wavelength / (MIN_STEPS_PER_WAVELENGTH * v / 3.6),
                            f64::floor
                        )),
                    ),
                ));
            }
        }
        if let Some((xs, hs)) = &irregularity.profile {
            // The last pantograph starts at x = 0, each other one its distance ahead of it
            // (`Interaction::new`).
            let last = trailing.last().map_or(0.0, |p| p.distance);
            let starts: Vec<f64> = std::iter::once(last)
                .chain(trailing.iter().map(|p| last - p.distance))
                .collect();
            profile_aliasing_check(
                xs,
                hs,
                line.length(),
                v,
                step,
                time_step,
                filter_cutoff,
                &starts,
            )?;
        }
        let time_step = step;
        let samples = window / (v / 3.6 * time_step);
        if samples < 100.0 {
            return Err(CaseError::range(
                format!("simulation.speeds_kmh[{i}]"),
                v,
                &format!(
                    "too fast for the time step {} s: the evaluation window would hold {samples:.0} samples (at least 100 needed)",
                    number(time_step)
                ),
            ));
        }
    }
    let simulation = Simulation {
        speeds_kmh,
        time_step,
        newmark_gamma: gamma,
        newmark_beta: beta,
        gravity: s.gravity,
    };
    check_computable(
        &line,
        &rail,
        &supports,
        &pantograph,
        &evaluation,
        &simulation,
    )?;
    Ok(Case {
        name: f.name,
        line,
        rail,
        supports,
        damping,
        pantograph,
        trailing,
        installation,
        irregularity,
        contact_stiffness,
        simulation,
        evaluation,
        tree,
    })
}

/// How far (as a factor, either way) a physical value may be from the reference case's.
///
/// rocs computes in double precision with a banded L D Lᵀ factorisation: when the stiffness
/// and mass scales of the assembled system differ by more than about 1e12 its pivots lose all
/// their digits ("matrix is not positive definite") or overflow. Eight decades either way of
/// every reference value keep those ratios computable while leaving any physically meaningful
/// rail, support or pantograph (a metro line or a catenary-like soft rail) far inside.
pub const MAGNITUDE_FACTOR: f64 = 1e8;

/// Keys bounded by their own rules instead (speeds, time step, filter, Newmark, counts).
const OWN_RULES: &[&str] = &[
    "simulation.",
    "evaluation.",
    "line.n_spans",
    "line.elements_per_span",
];

/// Refuses a positive value more than [`MAGNITUDE_FACTOR`] away from the reference case's
/// value of the same key (keys whose reference is 0 are not bounded this way).
fn check_magnitudes(tree: &CaseTree) -> Result<(), CaseError> {
    fn walk(
        prefix: &str,
        value: &Value,
        reference: Option<&Value>,
        out: &mut Result<(), CaseError>,
    ) {
        if out.is_err() || OWN_RULES.iter().any(|k| prefix.starts_with(k)) {
            return;
        }
        match value {
            Value::Table(t) => {
                for (k, v) in t {
                    let path = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    let r = reference.and_then(Value::as_table).and_then(|r| r.get(k));
                    walk(&path, v, r, out);
                }
            }
            Value::Array(items) => {
                let refs = reference.and_then(Value::as_array);
                for (i, v) in items.iter().enumerate() {
                    // A mass added to the chain is compared with the first one.
                    let r = refs.and_then(|r| r.get(i).or_else(|| r.first()));
                    if !matches!(v, Value::Table(_)) {
                        walk(&format!("{prefix}[{i}]"), v, r, out);
                    }
                }
            }
            Value::Float(x) => {
                let Some(r) = reference.and_then(Value::as_float).filter(|r| *r > 0.0) else {
                    return;
                };
                if *x > 0.0 && !(*x <= r * MAGNITUDE_FACTOR && *x >= r / MAGNITUDE_FACTOR) {
                    *out = Err(CaseError::range(
                        prefix,
                        format!("{x:e}"),
                        &format!(
                            "must be within a factor {MAGNITUDE_FACTOR:e} of the reference value {r} \
(from {:e} to {:e}): further away the model's stiffness and mass scales differ by more than \
double precision can factorise (see docs/reference-case.md, \"Bounds\")",
                            r / MAGNITUDE_FACTOR,
                            r * MAGNITUDE_FACTOR
                        ),
                    ));
                }
            }
            _ => {}
        }
    }
    let reference = Value::Table(reference_table().clone());
    let mut out = Ok(());
    walk(
        "",
        &Value::Table(tree.table.clone()),
        Some(&reference),
        &mut out,
    );
    out
}

/// Bounds on derived quantities that the model cannot compute beyond, each naming the field
/// to change (documented in docs/reference-case.md, "Bounds").
fn check_computable(
    line: &Line,
    rail: &Rail,
    supports: &[Support],
    pantograph: &Pantograph,
    evaluation: &Evaluation,
    simulation: &Simulation,
) -> Result<(), CaseError> {
    // The support springs against the rail's own stiffness across a span (48 EI / L³, a
    // simply supported span loaded at mid-span): beyond 1e12 either way the assembled matrix
    // keeps fewer than 4 of its 16 digits for the softer of the two. (Rigid supports of
    // 1e15 N/m, a ratio of 5e10, are a common and computable idealisation.)
    let k_rail = 48.0 * rail.bending_stiffness / line.span_length.powi(3);
    for (i, s) in supports.iter().enumerate() {
        let ratio = s.stiffness / k_rail;
        if !(1e-12..=1e12).contains(&ratio) {
            return Err(CaseError::range(
                "supports",
                format!("stiffness {:e} N/m at support {i}", s.stiffness),
                &format!(
                    "the support stiffness must be within 1e12 either way of the rail's span \
stiffness 48 EI / L³ = {k_rail:e} N/m (the ratio is {ratio:e}); change supports.elastic_modulus, \
radius, height (or stiffness), rail.bending_stiffness or line.span_length"
                ),
            ));
        }
    }
    // Keys whose reference value is 0 escape the factor-1e8 check; each gets a scale of its
    // own (1e300 in either made the factorisation fail with a meaningless pivot).
    // A support damper beyond 1e6 × the critical damping 2 √(k m) of the support under one
    // span's rail mass is a rigid link, and its `γ/(β Δt) c` swamps the stiffness in K̂.
    let span_mass = rail.mass_per_length * line.span_length;
    for (i, s) in supports.iter().enumerate() {
        let max_damping = 1e6 * 2.0 * (s.stiffness * span_mass).sqrt();
        if s.damping > max_damping {
            return Err(CaseError::range(
                "supports.damping",
                s.damping,
                &format!(
                    "must be at most 1e6 × the critical damping 2 √(k m) of support {i} under one \
span of rail = {} N s/m (k = {} N/m, m = rail.mass_per_length × line.span_length = {} kg)",
                    number(max_damping),
                    number(s.stiffness),
                    number(span_mass)
                ),
            ));
        }
    }
    // A radius of gyration beyond a span is no beam: ρI at most ρA L².
    let sections = std::iter::once((
        "rail.rotary_inertia".to_string(),
        rail.mass_per_length,
        rail.rotary_inertia,
    ))
    .chain(rail.segments.iter().enumerate().map(|(i, s)| {
        (
            format!("rail.segments[{i}].rotary_inertia"),
            s.mass_per_length,
            s.rotary_inertia,
        )
    }));
    for (field, rho_a, rho_i) in sections {
        let max = rho_a * line.span_length.powi(2);
        if rho_i > max {
            return Err(CaseError::range(
                field,
                rho_i,
                &format!(
                    "must be at most mass_per_length × line.span_length² = {} kg m (a radius of \
gyration of at most one span)",
                    number(max)
                ),
            ));
        }
    }
    // The model is linear, for small displacements: the static force alone must not lift the
    // support it stands on by more than a tenth of a span.
    let k0 = supports[0].stiffness;
    let max_force = 0.1 * line.span_length * k0;
    if pantograph.static_force > max_force {
        return Err(CaseError::range(
            "pantograph.static_force",
            format!("{:e}", pantograph.static_force),
            &format!(
                "must be at most 0.1 × span length × support stiffness = {max_force:e} N: a larger \
force lifts the support by more than a tenth of a span, beyond the small displacements of this \
linear model (the support stiffness comes from the supports table)"
            ),
        ));
    }
    // The filter must resolve its cut-off within the shortest run: at least two periods.
    let fastest = simulation.speeds_kmh.iter().cloned().fold(0.0, f64::max) / 3.6;
    let duration = line.length() / fastest;
    let min_cutoff = 2.0 / duration;
    if evaluation.filter_cutoff < min_cutoff {
        return Err(CaseError::range(
            "evaluation.filter_cutoff",
            evaluation.filter_cutoff,
            &format!(
                "must be at least 2 / (run duration) = {min_cutoff:.4} Hz: the shortest run lasts \
{duration:.3} s (line length / fastest speed), too short to resolve a slower cut-off"
            ),
        ));
    }
    Ok(())
}

fn validate_supports(s: &file::SupportsFile, n_spans: usize) -> Result<Vec<Support>, CaseError> {
    let damping = non_negative("supports.damping", s.damping)?;
    let (stiffness, mass) = match s.model {
        SupportModelFile::Explicit => {
            let k = s.stiffness.ok_or_else(|| {
                CaseError::range(
                    "supports.stiffness",
                    "(missing)",
                    "required with model = \"explicit\"",
                )
            })?;
            let m = s.mass.ok_or_else(|| {
                CaseError::range(
                    "supports.mass",
                    "(missing)",
                    "required with model = \"explicit\"",
                )
            })?;
            (
                positive("supports.stiffness", k)?,
                non_negative("supports.mass", m)?,
            )
        }
        model => {
            for (name, v) in [("stiffness", s.stiffness), ("mass", s.mass)] {
                if let Some(v) = v {
                    return Err(CaseError::range(
                        format!("supports.{name}"),
                        v,
                        "only allowed with model = \"explicit\" (the rod models derive it)",
                    ));
                }
            }
            let e = positive("supports.elastic_modulus", s.elastic_modulus)?;
            let r = positive("supports.radius", s.radius)?;
            let h = positive("supports.height", s.height)?;
            let rho = positive("supports.density", s.density)?;
            let area = std::f64::consts::PI * r * r;
            let inertia = std::f64::consts::PI * r.powi(4) / 4.0;
            match model {
                SupportModelFile::CantileverRod => {
                    (3.0 * e * inertia / h.powi(3), 33.0 / 140.0 * rho * area * h)
                }
                _ => (e * area / h, rho * area * h / 3.0),
            }
        }
    };
    let mut supports = vec![
        Support {
            stiffness,
            mass,
            damping
        };
        n_spans + 1
    ];
    let mut seen = vec![false; n_spans + 1];
    for (i, o) in s.overrides.iter().enumerate() {
        let field = format!("supports.overrides[{i}]");
        let index = within(&format!("{field}.index"), o.index, 0, n_spans as i64)?;
        if std::mem::replace(&mut seen[index], true) {
            return Err(CaseError::range(
                format!("{field}.index"),
                index,
                "each support may be overridden once",
            ));
        }
        if o.stiffness.is_none() && o.mass.is_none() && o.damping.is_none() {
            // An override that changes nothing is most likely a misspelt or forgotten field.
            return Err(CaseError::range(
                field,
                format!("{{ index = {index} }}"),
                "an override gives at least one of stiffness, mass, damping",
            ));
        }
        let target = &mut supports[index];
        if let Some(k) = o.stiffness {
            target.stiffness = positive(&format!("{field}.stiffness"), k)?;
        }
        if let Some(m) = o.mass {
            target.mass = non_negative(&format!("{field}.mass"), m)?;
        }
        if let Some(c) = o.damping {
            target.damping = non_negative(&format!("{field}.damping"), c)?;
        }
    }
    Ok(supports)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A limit in a message prints with at most three significant digits, on its side of the
    /// value (10.6068 µm printed as 10.600000000000001 before the division by an exact power).
    #[test]
    fn three_digits_prints_three_digits_on_the_side_asked() {
        for x in [
            10.6068,
            0.033_333_4,
            1.666_67e-4,
            0.000_125_3,
            2.5e-7,
            123.456,
            98_765.4,
        ] {
            for (round, side) in [(f64::floor as fn(f64) -> f64, -1.0), (f64::ceil, 1.0)] {
                let y = three_digits(x, round);
                let text = number(y);
                let digits = text
                    .split('e')
                    .next()
                    .unwrap()
                    .chars()
                    .filter(char::is_ascii_digit)
                    .collect::<String>();
                let significant = digits.trim_start_matches('0').trim_end_matches('0');
                assert!(significant.len() <= 3, "{x} → {text}");
                assert!(
                    side * (y - x) >= 0.0 && (y - x).abs() < 0.01 * x,
                    "{x} → {y}"
                );
            }
        }
    }

    #[test]
    fn reference_case_parses_and_derives_the_support_from_the_cantilever_rod() {
        let case = Case::reference();
        assert_eq!(case.supports.len(), 31);
        // k = 3 E (π r⁴/4) / h³, m = 33/140 ρ π r² h (reference-case.md §3)
        assert!(
            (case.supports[0].stiffness - 8.4522e4).abs() < 10.0,
            "{:?}",
            case.supports[0]
        );
        assert!((case.supports[0].mass - 0.8667).abs() < 1e-3);
        assert_eq!(case.evaluation_window(), (80.0, 160.0));
    }

    /// Unequal spans are described by their range and length, and the `L` that listings use
    /// is named as their mean (a metro listing printed "36 spans × 9.041666666666666 m").
    #[test]
    fn the_spans_are_described_as_they_are() {
        assert_eq!(Case::reference().line.spans_text(), "30 spans × 8 m");
        let mut t = CaseTree::reference();
        t.merge_toml(
            "[line]\nspan_lengths = [9.0, 8.5, 10.0, 9.0, 8.0, 8.0]\n\
             [evaluation]\nfirst_span = 2\nlast_span = 5\n",
            "test",
        )
        .unwrap();
        assert_eq!(
            t.build().unwrap().line.spans_text(),
            "6 spans of 8–10 m, 52.5 m in all; mean span L = 8.750 m"
        );
    }

    #[test]
    fn a_support_override_that_changes_nothing_is_refused() {
        let mut t = CaseTree::reference();
        t.set_assignment("supports.overrides=[{index=3}]").unwrap();
        let e = t.build().unwrap_err().to_string();
        assert!(e.contains("supports.overrides[0]"), "{e}");
        assert!(e.contains("{ index = 3 }"), "{e}");
        assert!(
            e.contains("at least one of stiffness, mass, damping"),
            "{e}"
        );
        t.set_assignment("supports.overrides=[{index=3, damping=0}]")
            .unwrap();
        assert!(t.build().is_ok());
    }

    #[test]
    fn axial_rod_reading_is_expressible() {
        let mut t = CaseTree::reference();
        t.set_assignment("supports.model=axial_rod").unwrap();
        let case = t.build().unwrap();
        assert!((case.supports[3].stiffness - 6.70e7).abs() / 6.70e7 < 1e-3);
    }

    #[test]
    fn set_accepts_integers_for_floats_and_indices() {
        let mut t = CaseTree::reference();
        t.set_assignment("line.span_length=7").unwrap();
        t.set_assignment("pantograph.masses[1]=5.5").unwrap();
        t.set_assignment("rail.beam=euler-bernoulli").unwrap();
        let case = t.build().unwrap();
        assert_eq!(case.line.span_length, 7.0);
        assert_eq!(case.pantograph.masses, vec![10.31, 5.5, 15.3]);
        assert_eq!(case.rail.beam, BeamTheory::EulerBernoulli);
    }

    #[test]
    fn unknown_keys_are_errors_that_list_the_allowed_keys() {
        let mut t = CaseTree::reference();
        let err = t.set_assignment("rail.bending_stifness=1").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("rail.bending_stifness") && msg.contains("bending_stiffness"),
            "{msg}"
        );
        let err = t.merge_toml("[rail]\nEI = 3\n", "my.toml").unwrap_err();
        assert!(
            matches!(err, CaseError::UnknownKey { ref key, .. } if key == "rail.EI"),
            "{err}"
        );
    }

    #[test]
    fn out_of_range_values_name_field_value_and_range() {
        for (set, field) in [
            ("rail.mass_per_length=-1", "rail.mass_per_length"),
            ("pantograph.masses[0]=0", "pantograph.masses[0]"),
            ("simulation.time_step=0.01", "simulation.time_step"),
            ("evaluation.last_span=31", "evaluation.last_span"),
            ("line.span_length=nan", "line.span_length"),
            ("simulation.speeds_kmh=[90, -5]", "simulation.speeds_kmh[1]"),
            ("simulation.speeds_kmh=[0.001]", "simulation.speeds_kmh[0]"),
            (
                "simulation.speeds_kmh=[90, 120, 90]",
                "simulation.speeds_kmh[2]",
            ),
            // Too fast for a fixed step (`auto` shortens the step with the speed): 72 samples
            // in one span.
            (
                "simulation.time_step=1e-3; simulation.speeds_kmh=[400]; evaluation.last_span=11",
                "simulation.speeds_kmh[0]",
            ),
            // Each absurd value is named itself, not a quantity derived from it (the hostile
            // input audit of session 11: a cut-off of 1e9 Hz blamed the speed, through the
            // automatic step, and a speed of 1e9 km/h blamed the cut-off).
            ("simulation.speeds_kmh=[1e9]", "simulation.speeds_kmh[0]"),
            ("simulation.speeds_kmh=[501]", "simulation.speeds_kmh[0]"),
            ("evaluation.filter_cutoff=1e9", "evaluation.filter_cutoff"),
            ("line.span_length=1e300", "line.span_length"),
            ("simulation.time_step=1e-300", "simulation.time_step"),
            ("simulation.newmark_beta=1e-320", "simulation.newmark_beta"),
            ("supports.damping=1e300", "supports.damping"),
            ("rail.rotary_inertia=1e300", "rail.rotary_inertia"),
            ("simulation.speeds_kmh=[1e-9]", "simulation.speeds_kmh[0]"),
            // A list the reference leaves empty (the Python audit of session 13: 5e-324 was
            // accepted and gave a NaN force, reported as a blow-up).
            (
                "irregularity.harmonics=[{ amplitude = 1e-4, wavelength = 5e-324 }]",
                "irregularity.harmonics[0].wavelength",
            ),
            (
                "irregularity.harmonics=[{ amplitude = 1e-4, wavelength = 1e300 }]",
                "irregularity.harmonics[0].wavelength",
            ),
        ] {
            let mut t = CaseTree::reference();
            for s in set.split(';') {
                t.set_assignment(s).unwrap();
            }
            match t.build() {
                Err(CaseError::OutOfRange { field: f, .. }) => assert_eq!(f, field, "{set}"),
                other => panic!("{set}: expected out of range, got {other:?}"),
            }
        }
    }

    #[test]
    fn a_wave_shorter_than_ten_steps_of_travel_is_refused_with_the_step_that_resolves_it() {
        // The CLI audit of session 14: a 16.8 mm harmonic at 120 km/h (2 kHz; auto step 0.5 ms,
        // 16.7 mm of travel) ran as a 2.1 m wave, σ 41.6 N against 15.6 N without it.
        let build = |sets: &[&str]| {
            let mut t = CaseTree::reference();
            t.set_assignment("simulation.speeds_kmh=[120]").unwrap();
            for s in sets {
                t.set_assignment(s).unwrap();
            }
            t.build()
        };
        let step_m = 120.0 / 3.6 * 5e-4;
        for (set, field) in [
            (
                "irregularity.harmonics=[{ amplitude = 1e-3, wavelength = 0.0168 }]",
                "irregularity.harmonics[0].wavelength",
            ),
            (
                "irregularity.wear_depth=2e-3; irregularity.wear_wavelength=0.0168",
                "irregularity.wear_wavelength",
            ),
        ] {
            let sets: Vec<&str> = set.split("; ").collect();
            match build(&sets) {
                Err(CaseError::OutOfRange {
                    field: f, allowed, ..
                }) => {
                    assert_eq!(f, field);
                    assert!(allowed.contains("alias"), "{allowed}");
                    // The step it names, 0.0168 / (10 · 33.3 m/s) = 5.04e-5 s, is accepted.
                    let dt = three_digits(0.0168 / (10.0 * 120.0 / 3.6), f64::floor);
                    assert!(allowed.contains(&number(dt)), "{allowed}");
                    assert!(allowed.contains(" 0.167 m "), "{allowed}");
                    let fixed = format!("simulation.time_step={dt}");
                    let mut with_step = sets.clone();
                    with_step.push(&fixed);
                    assert!(build(&with_step).is_ok());
                }
                other => panic!("{set}: expected out of range, got {other:?}"),
            }
        }
        // Ten steps of travel exactly is enough; no wear depth, or a zero amplitude, no wave.
        let ok = format!(
            "irregularity.harmonics=[{{ amplitude = 1e-3, wavelength = {} }}]",
            10.0 * step_m
        );
        assert!(build(&[&ok]).is_ok());
        assert!(build(&["irregularity.wear_wavelength=0.0168"]).is_ok());
        assert!(
            build(&["irregularity.harmonics=[{ amplitude = 0.0, wavelength = 0.0168 }]"]).is_ok()
        );
    }

    #[test]
    fn a_malformed_path_says_what_is_wrong_with_it() {
        // The audits of session 14: these all said "--set `…`: expected key=value", which
        // they were, and `[00]` or `[+0]` were `[0]`, so a space could vary one field twice.
        for (path, reason) in [
            ("pantograph.masses[-1]", "`[-1]` is not an index"),
            ("pantograph.masses[00]", "`[00]` is not an index"),
            ("pantograph.masses[+0]", "`[+0]` is not an index"),
            ("pantograph.masses[]", "`[]` is not an index"),
            ("pantograph.masses[0", "a `[` without its `]`"),
            ("pantograph.masses[0]x", "`x` after `]`"),
            (
                "pantograph.masses[0][0]",
                "`[0]` indexes what is not a list",
            ),
            ("rail..bending_stiffness", "an empty key"),
            ("", "an empty key"),
            ("näme", "`näme` is not a key"),
        ] {
            let mut tree = CaseTree::reference();
            let err = tree.set_path(path, Value::Float(1.0)).unwrap_err();
            assert!(matches!(err, CaseError::BadPath { .. }), "{path}: {err:?}");
            let text = err.to_string();
            assert!(
                text.starts_with(&format!("`{path}` is not a case path: {reason}")),
                "{text}"
            );
        }
        let mut tree = CaseTree::reference();
        tree.set_path("pantograph.masses[0]", Value::Float(9.0))
            .unwrap();
        tree.set_path("pantograph.masses[10]", Value::Float(9.0))
            .unwrap_err();
    }

    #[test]
    fn an_index_past_the_end_shows_the_value_not_the_index() {
        // The Python audit of session 13: "`rail.point_masses[0].mass` = 0: index must be
        // below the array's length 0" showed the index where the value goes.
        for (path, value) in [
            ("rail.point_masses[0].mass", Value::Float(2.5)),
            ("pantograph.masses[3]", Value::Float(2.5)),
        ] {
            let mut tree = CaseTree::reference();
            tree.set("rail.point_masses", Value::Array(vec![])).unwrap();
            let err = tree.set_path(path, value).unwrap_err();
            let text = err.to_string();
            assert!(
                text.starts_with(&format!("`{path}` = 2.5: no such element: index ")),
                "{text}"
            );
        }
    }

    #[test]
    fn a_table_value_merges_into_its_table_as_in_a_case_file() {
        // `Case.update({"rail": {...}})` from Python, or `--set 'rail={...}'`: it replaced the
        // whole table, and the case then failed for the keys the table left out.
        let reference = CaseTree::reference();
        let mut tree = reference.clone();
        tree.set_assignment("rail={ bending_stiffness = 3.0e5 }")
            .unwrap();
        assert_eq!(
            tree.get("rail.bending_stiffness"),
            Some(&Value::Float(3.0e5))
        );
        assert_eq!(tree.get("rail.beam"), reference.get("rail.beam"));
        assert!(tree.build().is_ok());
        // The same result as the case file's table.
        let mut file = CaseTree::reference();
        file.merge_toml("[rail]\nbending_stiffness = 3.0e5\n", "t.toml")
            .unwrap();
        assert_eq!(tree.to_toml_string(), file.to_toml_string());
        // An unknown key inside names its full path.
        let err = tree
            .set_assignment("rail={ stiffnes = 1.0 }")
            .unwrap_err()
            .to_string();
        assert!(err.contains("rail.stiffnes"), "{err}");
    }

    #[test]
    fn huge_and_tiny_numbers_are_shown_in_exponent_form() {
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(1.5e-11), "1.5e-11");
        assert_eq!(number(-2.5e12), "-2.5e12");
        assert_eq!(number(0.0005), "0.0005");
        assert_eq!(number(123456789.0), "123456789");
        assert_eq!(number(0.0), "0");
        for set in [
            "line.span_length=1e300",
            "simulation.time_step=1e-300",
            "simulation.gravity=1e300",
        ] {
            let mut t = CaseTree::reference();
            let msg = match t.set_assignment(set) {
                Err(e) => e.to_string(),
                Ok(()) => t.build().unwrap_err().to_string(),
            };
            let longest_digit_run = msg
                .split(|c: char| !c.is_ascii_digit())
                .map(str::len)
                .max()
                .unwrap_or(0);
            assert!(longest_digit_run < 20, "{set}: {msg}");
            assert!(msg.contains(&set[set.find('=').unwrap() + 1..]), "{msg}");
        }
    }

    #[test]
    fn r10_18_index_out_of_range_shows_the_value_not_the_index() {
        let mut t = CaseTree::reference();
        let e = t.set_assignment("pantograph.masses[7]=1.5").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("`pantograph.masses[7]` = 1.5") && msg.contains("length 3"),
            "{msg}"
        );
    }

    #[test]
    fn wrong_types_are_reported_with_the_field() {
        let mut t = CaseTree::reference();
        let err = t
            .set_assignment("rail.bending_stiffness=stiff")
            .unwrap_err();
        assert!(
            matches!(err, CaseError::WrongType { ref field, .. } if field == "rail.bending_stiffness")
        );
    }

    #[test]
    fn malformed_toml_is_reported() {
        let mut t = CaseTree::reference();
        let err = t.merge_toml("[rail\nbeam = 1", "broken.toml").unwrap_err();
        assert!(matches!(err, CaseError::Malformed { .. }), "{err}");
    }

    #[test]
    fn partial_file_keeps_the_other_reference_values() {
        let mut t = CaseTree::reference();
        t.merge_toml(
            "[line]\nn_spans = 12\n[evaluation]\nfirst_span = 3\nlast_span = 9\n",
            "p.toml",
        )
        .unwrap();
        let case = t.build().unwrap();
        assert_eq!(case.line.n_spans, 12);
        assert_eq!(case.rail.bending_stiffness, 2.1e5);
    }

    #[test]
    fn explicit_support_needs_stiffness_and_mass() {
        let mut t = CaseTree::reference();
        t.set_assignment("supports.model=explicit").unwrap();
        assert!(t.build().is_err());
        t.set_assignment("supports.stiffness=1e5").unwrap();
        t.set_assignment("supports.mass=1").unwrap();
        assert_eq!(t.build().unwrap().supports[0].stiffness, 1e5);
    }

    #[test]
    fn echoed_tree_rebuilds_the_same_case() {
        let case = Case::reference();
        let mut t = CaseTree::reference();
        t.merge_toml(&case.tree().to_toml_string(), "echo").unwrap();
        assert_eq!(t.build().unwrap(), case);
    }
}
