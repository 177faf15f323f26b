//! The modal view of a case (`rocs modes`): the rail's natural frequencies on its supports, the
//! pantograph's, closed-form markers, and the span-passing frequency v/L with its harmonics at
//! each speed. Frequencies only: nothing here simulates, so nothing here says how σ behaves.

use crate::assembly::{pantograph_structure, RailModel};
use crate::case::Case;
use crate::solver::modal::{self, ModeKind};
use crate::solver::SolveError;
use serde::{Deserialize, Serialize};

/// The span-passing frequency at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedFrequencies {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// v/L \[Hz\].
    #[serde(rename = "span_passing_frequency_Hz")]
    pub span_passing: f64,
    /// k·v/L for k = 1, 2, … \[Hz\].
    #[serde(rename = "harmonics_Hz")]
    pub harmonics: Vec<f64>,
    /// The rail bending mode nearest v/L \[Hz\].
    #[serde(rename = "nearest_rail_bending_mode_Hz")]
    pub nearest_bending: Option<f64>,
}

/// A speed at which a harmonic of v/L equals a span-periodic mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Coincidence {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// The harmonic k of k·v/L.
    pub harmonic: usize,
    /// The span-periodic mode \[Hz\].
    #[serde(rename = "mode_Hz")]
    pub mode: f64,
}

/// Everything `rocs modes` prints, as `modes.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModesResult {
    /// Spans of the line.
    pub n_spans: usize,
    /// Span length \[m\].
    #[serde(rename = "span_length_m")]
    pub span_length: f64,
    /// Rail bending modes on the supports \[Hz\].
    #[serde(rename = "rail_bending_modes_Hz")]
    pub rail_bending: Vec<f64>,
    /// First three axial modes \[Hz\].
    #[serde(rename = "rail_axial_modes_Hz")]
    pub rail_axial: Vec<f64>,
    /// One span pinned–pinned, f = π/(2L²)·√(EI/ρA) \[Hz\].
    #[serde(rename = "span_pinned_pinned_Hz")]
    pub span_pinned_pinned: f64,
    /// A rigid span bouncing on one support, f = √(k_s/(ρA·L + m_s))/2π \[Hz\].
    #[serde(rename = "span_bounce_Hz")]
    pub span_bounce: f64,
    /// Span-periodic modes (every span alike) \[Hz\].
    #[serde(rename = "span_periodic_modes_Hz")]
    pub span_periodic: Vec<f64>,
    /// Pantograph, free \[Hz\].
    #[serde(rename = "pantograph_free_Hz")]
    pub pantograph_free: Vec<f64>,
    /// Pantograph with the panhead on a rigid rail through the contact stiffness \[Hz\].
    #[serde(rename = "pantograph_in_contact_Hz")]
    pub pantograph_in_contact: Vec<f64>,
    /// v/L and its harmonics per speed.
    pub speeds: Vec<SpeedFrequencies>,
    /// Speeds between 30 and 400 km/h at which k·v/L (k = 1..3) equals one of the first two
    /// span-periodic modes.
    pub coincidences: Vec<Coincidence>,
}

impl ModesResult {
    /// The first band of rail bending modes (about one per span): (count, lowest, highest) \[Hz\].
    pub fn first_band(&self) -> Option<(usize, f64, f64)> {
        let n = self.n_spans.min(self.rail_bending.len());
        (n > 0).then(|| (n, self.rail_bending[0], self.rail_bending[n - 1]))
    }
}

/// The most unknowns of a rail, axial ones included, whose modes [`analyse`] computes: 99
/// spans of the reference line (2972 unknowns; the reference rail has 902) took 14 s and
/// 0.36 GB here, and the cost grows as the cube.
pub const MAX_MODAL_UNKNOWNS: usize = 3000;

/// The modal view of `case` at its speeds, with `harmonics` harmonics of v/L.
pub fn analyse(case: &Case, harmonics: usize) -> Result<ModesResult, SolveError> {
    analyse_inner(case, harmonics, None)
}

/// [`analyse`] for a listing of the first `count` rail bending modes: a `count` outside
/// `1..=` the rail's number of bending modes is refused ([`SolveError::InvalidSetting`] named
/// `count`), before the eigen-solve when that number is known without it
/// ([`modal::bending_mode_count`]), after it otherwise.
pub fn analyse_listing(
    case: &Case,
    harmonics: usize,
    count: usize,
) -> Result<ModesResult, SolveError> {
    analyse_inner(case, harmonics, Some(count))
}

fn analyse_inner(
    case: &Case,
    harmonics: usize,
    count: Option<usize>,
) -> Result<ModesResult, SolveError> {
    let rail = RailModel::from_case(case).map_err(SolveError::from)?;
    let check_count = |available: usize| match count {
        Some(c) if !(1..=available).contains(&c) => Err(SolveError::InvalidSetting {
            name: "count".into(),
            value: c as f64,
            allowed: format!(
                "1..={available}: the rail ({} spans × {} elements per span) has {available} \
                 bending modes",
                case.line.n_spans, case.line.elements_per_span
            ),
        }),
        _ => Ok(()),
    };
    // The rail's modes come from a dense eigenproblem: O(n³) time, O(n²) memory. Refused
    // above a size that takes seconds, before any of that work.
    let unknowns = rail.structure.stiffness.size();
    if unknowns > MAX_MODAL_UNKNOWNS {
        let spans = case.line.n_spans;
        return Err(SolveError::InvalidSetting {
            name: "line.n_spans".into(),
            value: spans as f64,
            allowed: format!(
                "1..={} for `rocs modes` with {} elements per span: the rail's modes are a dense \
                 eigenproblem, limited to {MAX_MODAL_UNKNOWNS} unknowns (this line has {unknowns})",
                (spans * MAX_MODAL_UNKNOWNS / unknowns).max(1),
                case.line.elements_per_span
            ),
        });
    }
    if let Some(available) = modal::bending_mode_count(&rail) {
        check_count(available)?;
    }
    let modes = modal::rail_modes(&rail)?;
    let bending: Vec<f64> = modes
        .iter()
        .filter(|m| m.kind == ModeKind::Bending)
        .map(|m| m.frequency_hz)
        .collect();
    check_count(bending.len())?;
    let axial: Vec<f64> = modes
        .iter()
        .filter(|m| m.kind == ModeKind::Axial)
        .map(|m| m.frequency_hz)
        .take(3)
        .collect();
    let periodic = modal::span_periodic_frequencies(case)?;
    let pantograph = pantograph_structure(&case.pantograph);
    let l = case.line.span_length;
    let r = &case.rail;
    let s = case.supports[case.supports.len() / 2];
    let speeds = case
        .simulation
        .speeds_kmh
        .iter()
        .map(|&v| {
            let f = v / 3.6 / l;
            SpeedFrequencies {
                speed_kmh: v,
                span_passing: f,
                harmonics: (1..=harmonics).map(|k| k as f64 * f).collect(),
                nearest_bending: bending
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs())),
            }
        })
        .collect();
    let coincidences = periodic
        .iter()
        .take(2)
        .flat_map(|&f| (1..=3).map(move |k| (f, k)))
        .map(|(f, k)| Coincidence {
            speed_kmh: f * l / k as f64 * 3.6,
            harmonic: k,
            mode: f,
        })
        .filter(|c| (30.0..=400.0).contains(&c.speed_kmh))
        .collect();
    Ok(ModesResult {
        n_spans: case.line.n_spans,
        span_length: l,
        rail_bending: bending,
        rail_axial: axial,
        span_pinned_pinned: std::f64::consts::PI / (2.0 * l * l)
            * (r.bending_stiffness / r.mass_per_length).sqrt(),
        span_bounce: (s.stiffness / (r.mass_per_length * l + s.mass)).sqrt()
            / (2.0 * std::f64::consts::PI),
        span_periodic: periodic,
        pantograph_free: modal::pantograph_frequencies(&pantograph, None)?,
        pantograph_in_contact: modal::pantograph_frequencies(
            &pantograph,
            Some(case.contact_stiffness),
        )?,
        speeds,
        coincidences,
    })
}
