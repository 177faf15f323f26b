//! Validation of a simulation against a measured line test, in the manner of EN 50318.
//!
//! # What is compared
//!
//! The measurement is either a **contact-force record** ([`MeasuredRecord`]: position \[m\] or
//! time \[s\] against force, read from CSV, optionally gzip-compressed) or a **table of measured
//! statistics** ([`MeasuredTable`], TOML, keys as in `summary.json`: `mean_N`, `std_N`, …).
//!
//! A record is treated exactly as rocs treats its own force ([`crate::simulation::run_with`]):
//! the whole record is low-pass filtered with the case's Butterworth filter (order and cut-off,
//! designed for the record's own sample rate, zero phase), then cut to the evaluation window,
//! then summarised by [`crate::signal::force_statistics`] (mean, σ, extremes from the filtered
//! force; contact loss from the unfiltered one). A record in time is placed along the line at
//! `x = v t` with the run's speed `v`.
//!
//! # Alignment
//!
//! A measured position has an unknown offset against the model's (where the record starts, the
//! odometer). The filtered measured force `g` is aligned with the simulated `f` by maximising the
//! Pearson correlation of `f(x_i)` and `g(x_i + δ)` over the window's simulated samples `x_i`,
//! for `δ` on the simulated sample grid within ± one span (only offsets for which the shifted
//! window lies inside the record), `g` interpolated linearly; the optimum is refined by the
//! parabola through the best three lags. The statistics of the record are taken on the record
//! samples whose aligned position `x − δ` lies in the window. Within ± one span the
//! correlation of a span-periodic force has up to two peaks; the higher is taken, and the offset
//! and its correlation are reported so that a user can judge it.
//!
//! # Acceptance criteria
//!
//! Each statistic has an optional tolerance ([`Tolerance`]): relative (`|sim − meas| ≤ r |meas|`)
//! or absolute (`|sim − meas| ≤ a`, in the statistic's unit), `r` in
//! `[0, MAX_RELATIVE_TOLERANCE]` and `a` in `[0, Tolerance::max_absolute]`. [`Criteria::defaults`] are:
//! mean 10 %, σ 20 %, statistical maximum and minimum `Fm ± 3σ` 20 %, support uplift 20 %;
//! maximum, minimum and contact loss are reported without a verdict. EN 50318:2018 sets its
//! tolerances in the clause on comparison with line test measurements; the standard's text was
//! not available when these defaults were chosen, so they are rocs's explicit choice (the mean
//! and σ values are those customarily quoted for EN 50318), documented in `docs/validation.md`
//! and changeable by a criteria file ([`Criteria::from_toml`]).

use crate::case::Case;
use crate::signal::spectrum::{self, Histogram, Spectrum, SpectrumError, WelchSettings};
use crate::signal::{force_statistics, FilterError, ForceStatistics, LowPass, StatsError};
use crate::simulation::{self, Run, SimulationError, SpeedSummary};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

/// Largest relative deviation of a record's sample spacing from its mean spacing.
pub const MAX_SPACING_DEVIATION: f64 = 0.05;

/// Failures of a validation.
/// The largest force a measured record may hold \[N\]: static contact forces are 70–150 N and
/// measured peaks a few hundred, so a value of 1 MN is a unit or column mistake.
pub const MAX_RECORD_FORCE_N: f64 = 1e6;

#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ValidationError {
    /// Occurs when a file cannot be read or is not UTF-8 text (after gzip decoding).
    #[error("cannot read {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// Occurs when a CSV record has no data rows.
    #[error(
        "{path}: the measured record is empty (a header and at least {min} data rows are needed)"
    )]
    Empty {
        /// The file.
        path: String,
        /// Rows needed.
        min: usize,
    },
    /// Occurs when the CSV cannot be parsed.
    #[error("{path}: malformed CSV: {message}")]
    Csv {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// Occurs when a needed column is not in the header.
    #[error("{path}: no {role} column {wanted}; the header has: {available}{hint}")]
    MissingColumn {
        /// The file.
        path: String,
        /// `position or time` or `force`.
        role: &'static str,
        /// The name asked for, or the names tried.
        wanted: String,
        /// The header's names.
        available: String,
        /// Why, when the header is separated by another character than commas, else empty.
        hint: String,
    },
    /// Occurs when the column to read appears more than once in the header (which one is meant
    /// is ambiguous).
    #[error("{path}: {role} column {column:?} appears more than once in the header (columns {first} and {second}); rename or remove one so that the column to read is unambiguous")]
    DuplicateColumn {
        /// The file.
        path: String,
        /// `position or time` or `force`.
        role: &'static str,
        /// The column name.
        column: String,
        /// First occurrence, 1-based.
        first: usize,
        /// Second occurrence, 1-based.
        second: usize,
    },
    /// Occurs when one column is chosen as both the position (or time) and the force.
    #[error("{path}: column {column:?} is chosen as both the position or time column and the force column; they must be two different columns of the header ({available})")]
    SameColumn {
        /// The file.
        path: String,
        /// The column name.
        column: String,
        /// The header's names.
        available: String,
    },
    /// Occurs when the unit of the force column is neither given nor in its name.
    #[error("{path}: the unit of force column {column:?} is unknown: name it with a _N or _kN suffix or give the force unit (N or kN)")]
    UnknownUnit {
        /// The file.
        path: String,
        /// The column.
        column: String,
    },
    /// Occurs when the force unit given contradicts the column name's suffix.
    #[error(
        "{path}: force column {column:?} is named in {named} but the force unit given is {given}"
    )]
    UnitConflict {
        /// The file.
        path: String,
        /// The column.
        column: String,
        /// Unit of the name.
        named: ForceUnit,
        /// Unit given.
        given: ForceUnit,
    },
    /// Occurs when a cell is not a finite number.
    #[error("{path}, line {line}: column {column:?} = {value:?} is not a finite number")]
    BadValue {
        /// The file.
        path: String,
        /// Line number in the file (header = line 1, comment lines counted).
        line: u64,
        /// Column name.
        column: String,
        /// Cell text.
        value: String,
    },
    /// Occurs when a force is beyond any pantograph's (|F| > [`MAX_RECORD_FORCE_N`]): a
    /// unit or column mistake, or a corrupt record.
    #[error(
        "{path}, line {line}: column {column:?} = {value:e} N is not a contact force: |F| must be at most {max:e} N (a unit or column mistake?)"
    )]
    ImplausibleForce {
        /// The file.
        path: String,
        /// Line number in the file.
        line: u64,
        /// Column name.
        column: String,
        /// The force \[N\].
        value: f64,
        /// The bound \[N\].
        max: f64,
    },
    /// Occurs when positions or times do not increase strictly.
    #[error("{path}, line {line}: {column} = {value} does not increase (previous {previous}); positions or times must increase strictly")]
    NotIncreasing {
        /// The file.
        path: String,
        /// Line number.
        line: u64,
        /// Column name.
        column: String,
        /// Previous value.
        previous: f64,
        /// This value.
        value: f64,
    },
    /// Occurs when the sample spacing is not uniform to [`MAX_SPACING_DEVIATION`].
    #[error("{path}, line {line}: spacing {spacing} differs from the mean spacing {mean} by more than {pct} %; the record must be uniformly sampled (resample it first)", pct = MAX_SPACING_DEVIATION * 100.0)]
    NonUniform {
        /// The file.
        path: String,
        /// Line number.
        line: u64,
        /// This spacing [m or s].
        spacing: f64,
        /// Mean spacing [m or s].
        mean: f64,
    },
    /// Occurs when no offset within ± one span puts the evaluation window inside the record.
    #[error("the measured record covers x = {first_m:.3}..{last_m:.3} m, which does not contain the evaluation window [{start_m}, {end_m}) m shifted by any offset within ± one span ({span_m} m)")]
    NotCovered {
        /// First position of the record \[m\].
        first_m: f64,
        /// Last position of the record \[m\].
        last_m: f64,
        /// Window start \[m\].
        start_m: f64,
        /// Window end \[m\].
        end_m: f64,
        /// Span length \[m\].
        span_m: f64,
    },
    /// Occurs when the record cannot be filtered with the case's filter (e.g. its sample rate
    /// is too low for the cut-off, or it is too short for the filter's edge padding).
    #[error("measured record (sample rate {sample_rate_hz:.4} Hz): {source}")]
    Filter {
        /// The record's sample rate at the run's speed \[Hz\].
        sample_rate_hz: f64,
        /// The cause.
        source: FilterError,
    },
    /// Occurs when a statistics table or criteria file has a key that is not a statistic.
    #[error("{source_name}: unknown statistic {key:?}; allowed: {allowed}")]
    UnknownStatistic {
        /// The file.
        source_name: String,
        /// The key.
        key: String,
        /// Allowed keys.
        allowed: String,
    },
    /// Occurs when a value of a statistics table or criteria file is invalid.
    #[error("{source_name}: {key} = {value}: {message}")]
    BadEntry {
        /// The file.
        source_name: String,
        /// The key.
        key: String,
        /// The value as written.
        value: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// Occurs when a TOML file does not parse.
    #[error("{source_name}: malformed TOML: {message}")]
    Toml {
        /// The file.
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// Occurs when the requested speed is not one of the case's speeds.
    #[error("speed {speed_kmh} km/h is not a speed of the case; the case has: {available} km/h")]
    UnknownSpeed {
        /// Requested speed [km/h].
        speed_kmh: f64,
        /// The case's speeds.
        available: String,
    },
    /// Occurs when the requested speed is not a number > 0 (NaN, infinite, zero or negative).
    #[error(
        "the speed of the measurement is {speed_kmh} km/h: it must be a finite number > 0 km/h, \
         one of the case's: {available}"
    )]
    BadSpeed {
        /// Requested speed [km/h].
        speed_kmh: f64,
        /// The case's speeds.
        available: String,
    },
    /// Occurs when the speed is given twice, differently.
    #[error("the speed given ({given_kmh} km/h) differs from the statistics table's speed_kmh = {table_kmh}")]
    SpeedConflict {
        /// Speed given [km/h].
        given_kmh: f64,
        /// Speed in the table [km/h].
        table_kmh: f64,
    },
    /// Occurs when the case has several speeds and none was chosen.
    #[error("the case has several speeds ({available} km/h): choose the measured one")]
    SpeedNeeded {
        /// The case's speeds.
        available: String,
    },
    /// Occurs when measured and simulated results have no statistic in common.
    #[error("{source_name}: no statistic in common with the simulation")]
    NothingToCompare {
        /// The file.
        source_name: String,
    },
    /// Occurs when the record's window statistics cannot be taken.
    #[error("measured record: {0}")]
    Stats(#[from] StatsError),
    /// Occurs when the simulation fails.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// Occurs when a spectrum or histogram cannot be computed.
    #[error(transparent)]
    Spectrum(#[from] SpectrumError),
}

impl ValidationError {
    /// True when the error is the user's input (exit status 2), false for a failed run.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, Self::Simulation(_) | Self::Spectrum(_))
    }
}

/// A contact-force statistic that measured and simulated results can share.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Statistic {
    /// Mean `Fm` \[N\].
    #[serde(rename = "mean_N")]
    Mean,
    /// Standard deviation σ \[N\].
    #[serde(rename = "std_N")]
    Std,
    /// Largest filtered force \[N\].
    #[serde(rename = "max_N")]
    Max,
    /// Smallest filtered force \[N\].
    #[serde(rename = "min_N")]
    Min,
    /// `Fm + 3σ` \[N\].
    #[serde(rename = "stat_max_N")]
    StatMax,
    /// `Fm − 3σ` \[N\].
    #[serde(rename = "stat_min_N")]
    StatMin,
    /// Contact loss [% of the window's samples].
    #[serde(rename = "contact_loss_pct")]
    ContactLoss,
    /// Largest support uplift \[m\].
    #[serde(rename = "max_support_uplift_m")]
    SupportUplift,
}

impl Statistic {
    /// Every statistic, in table order.
    pub const ALL: [Statistic; 8] = [
        Statistic::Mean,
        Statistic::Std,
        Statistic::Max,
        Statistic::Min,
        Statistic::StatMax,
        Statistic::StatMin,
        Statistic::ContactLoss,
        Statistic::SupportUplift,
    ];

    /// The key in files (that of `summary.json`), which carries the unit.
    pub fn key(self) -> &'static str {
        match self {
            Statistic::Mean => "mean_N",
            Statistic::Std => "std_N",
            Statistic::Max => "max_N",
            Statistic::Min => "min_N",
            Statistic::StatMax => "stat_max_N",
            Statistic::StatMin => "stat_min_N",
            Statistic::ContactLoss => "contact_loss_pct",
            Statistic::SupportUplift => "max_support_uplift_m",
        }
    }

    /// The unit of the statistic.
    pub fn unit(self) -> &'static str {
        match self {
            Statistic::ContactLoss => "%",
            Statistic::SupportUplift => "m",
            _ => "N",
        }
    }

    /// The statistic of a key, if any.
    pub fn from_key(key: &str) -> Option<Statistic> {
        Self::ALL.into_iter().find(|s| s.key() == key)
    }

    fn allowed_keys() -> String {
        Self::ALL.map(Statistic::key).join(", ")
    }

    /// The value of the statistic in EN 50317 statistics (`None` for the support uplift,
    /// which a force record does not give).
    pub fn of_force(self, s: &ForceStatistics) -> Option<f64> {
        Some(match self {
            Statistic::Mean => s.mean,
            Statistic::Std => s.std,
            Statistic::Max => s.max,
            Statistic::Min => s.min,
            Statistic::StatMax => s.stat_max,
            Statistic::StatMin => s.stat_min,
            Statistic::ContactLoss => s.contact_loss_pct,
            Statistic::SupportUplift => return None,
        })
    }

    /// The value of the statistic in a run's summary.
    pub fn of_summary(self, s: &SpeedSummary) -> Option<f64> {
        match self {
            Statistic::SupportUplift => s.max_support_uplift,
            _ => self.of_force(&s.statistics),
        }
    }
}

/// Allowed deviation of a simulated statistic from the measured one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tolerance {
    /// `|sim − meas| ≤ r |meas|`, `r` a fraction (0.2 = 20 %).
    Relative(f64),
    /// `|sim − meas| ≤ a`, in the statistic's unit.
    Absolute(f64),
}

/// Largest relative tolerance of a criterion: 10 (1000 %).
pub const MAX_RELATIVE_TOLERANCE: f64 = 10.0;

impl Tolerance {
    /// Largest absolute tolerance of a criterion on `stat`, in its unit: [`MAX_RECORD_FORCE_N`]
    /// for a force, 100 percentage points for the contact loss, 1 m for the support uplift.
    /// A larger one would accept any pair of values.
    pub fn max_absolute(stat: Statistic) -> f64 {
        match stat {
            Statistic::ContactLoss => 100.0,
            Statistic::SupportUplift => 1.0,
            _ => MAX_RECORD_FORCE_N,
        }
    }

    /// Whether `simulated` is within the tolerance of `measured`.
    pub fn accepts(self, measured: f64, simulated: f64) -> bool {
        let diff = (simulated - measured).abs();
        match self {
            Tolerance::Relative(r) => diff <= r * measured.abs(),
            Tolerance::Absolute(a) => diff <= a,
        }
    }

    /// Human-readable form: `±20 %` or `±0.5 N`.
    pub fn describe(self, unit: &str) -> String {
        match self {
            Tolerance::Relative(r) => format!("±{} %", round_sig(r * 100.0)),
            Tolerance::Absolute(a) => format!("±{} {unit}", round_sig(a)),
        }
    }
}

fn round_sig(x: f64) -> f64 {
    // 12 significant digits hide binary noise such as 0.1 · 100 = 10.000000000000002.
    format!("{x:.12e}").parse().unwrap_or(x)
}

/// Acceptance criteria: an optional tolerance per statistic (`None`: reported, not judged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Criteria {
    /// Tolerance of each statistic.
    pub tolerances: BTreeMap<Statistic, Option<Tolerance>>,
}

impl Criteria {
    /// rocs's defaults (see the module documentation and `docs/validation.md`).
    pub fn defaults() -> Criteria {
        use Statistic::*;
        let mut tolerances = BTreeMap::new();
        for s in Statistic::ALL {
            let t = match s {
                Mean => Some(Tolerance::Relative(0.10)),
                Std | StatMax | StatMin | SupportUplift => Some(Tolerance::Relative(0.20)),
                Max | Min | ContactLoss => None,
            };
            tolerances.insert(s, t);
        }
        Criteria { tolerances }
    }

    /// The defaults changed by a TOML document: one key per statistic to change, each
    /// `{ relative = 0.2 }`, `{ absolute = 5.0 }` (in the statistic's unit) or `"none"`.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Criteria, ValidationError> {
        let table = parse_toml(text, source_name)?;
        let mut criteria = Criteria::defaults();
        for (key, value) in table {
            let stat = known_statistic(&key, source_name)?;
            // `{ relative = 1e308 }` as written, not with its 309 digits.
            let shown = match &value {
                toml::Value::Table(t) if t.len() == 1 => match t.iter().next() {
                    Some((kind, toml::Value::Float(f))) => {
                        format!("{{ {kind} = {} }}", crate::case::number(*f))
                    }
                    _ => value.to_string(),
                },
                _ => value.to_string(),
            };
            let bad = |message: &str| ValidationError::BadEntry {
                source_name: source_name.to_string(),
                key: key.clone(),
                value: shown.clone(),
                message: message.to_string(),
            };
            let form = format!(
                "expected {{ relative = FRACTION }} with FRACTION in [0, {}] (up to {} %), \
{{ absolute = VALUE }} with VALUE in [0, {}] {}, or \"none\"",
                crate::case::number(MAX_RELATIVE_TOLERANCE),
                crate::case::number(MAX_RELATIVE_TOLERANCE * 100.0),
                crate::case::number(Tolerance::max_absolute(stat)),
                stat.unit()
            );
            let tolerance = match &value {
                toml::Value::String(s) if s == "none" => None,
                toml::Value::Table(t) if t.len() == 1 => {
                    let (kind, v) = t.iter().next().expect("one entry");
                    let v = match v {
                        toml::Value::Float(f) => *f,
                        toml::Value::Integer(i) => *i as f64,
                        _ => return Err(bad(&form)),
                    };
                    let (tolerance, max) = match kind.as_str() {
                        "relative" => (Tolerance::Relative(v), MAX_RELATIVE_TOLERANCE),
                        "absolute" => (Tolerance::Absolute(v), Tolerance::max_absolute(stat)),
                        _ => return Err(bad(&form)),
                    };
                    // A tolerance beyond the bound accepts any pair of values (and a huge
                    // relative one overflows to ±inf % when shown as a percentage).
                    if !(v.is_finite() && (0.0..=max).contains(&v)) {
                        return Err(bad(&form));
                    }
                    Some(tolerance)
                }
                _ => return Err(bad(&form)),
            };
            criteria.tolerances.insert(stat, tolerance);
        }
        Ok(criteria)
    }

    /// Reads [`Criteria::from_toml`] from a file.
    pub fn from_file(path: &Path) -> Result<Criteria, ValidationError> {
        Criteria::from_toml(&read_text(path)?, &path.display().to_string())
    }
}

fn parse_toml(text: &str, source_name: &str) -> Result<toml::Table, ValidationError> {
    text.parse::<toml::Table>()
        .map_err(|e| ValidationError::Toml {
            source_name: source_name.to_string(),
            message: e.to_string().trim().to_string(),
        })
}

fn known_statistic(key: &str, source_name: &str) -> Result<Statistic, ValidationError> {
    Statistic::from_key(key).ok_or_else(|| ValidationError::UnknownStatistic {
        source_name: source_name.to_string(),
        key: key.to_string(),
        allowed: Statistic::allowed_keys(),
    })
}

/// Unit of a force column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ForceUnit {
    /// Newton.
    #[serde(rename = "N")]
    Newton,
    /// Kilonewton.
    #[serde(rename = "kN")]
    Kilonewton,
}

impl ForceUnit {
    /// Newton per unit.
    pub fn to_newton(self) -> f64 {
        match self {
            ForceUnit::Newton => 1.0,
            ForceUnit::Kilonewton => 1e3,
        }
    }

    /// The unit a column name's suffix states (`_N`, `_kN`), if any.
    pub fn of_name(name: &str) -> Option<ForceUnit> {
        if name.ends_with("_kN") {
            Some(ForceUnit::Kilonewton)
        } else if name.ends_with("_N") {
            Some(ForceUnit::Newton)
        } else {
            None
        }
    }
}

impl std::fmt::Display for ForceUnit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ForceUnit::Newton => "N",
            ForceUnit::Kilonewton => "kN",
        })
    }
}

/// What the first column of a record measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Abscissa {
    /// Position along the line \[m\].
    Position,
    /// Time \[s\]; placed along the line at `x = v t`.
    Time,
}

impl Abscissa {
    /// What a column name states: `time_s`, `t_s`, `time`, `t` → time, otherwise position.
    pub fn of_name(name: &str) -> Abscissa {
        match name {
            "time_s" | "t_s" | "time" | "t" => Abscissa::Time,
            _ => Abscissa::Position,
        }
    }
}

/// Position/time column names tried, in order, when none is given.
pub const X_COLUMNS: &[&str] = &["position_m", "x_m", "position", "time_s", "t_s", "time"];
/// Force column names tried, in order, when none is given (`contact_force_raw_N` is the
/// unfiltered force of rocs's own `contact_force_<speed>.csv`).
pub const FORCE_COLUMNS: &[&str] = &[
    "contact_force_N",
    "force_N",
    "contact_force_kN",
    "force_kN",
    "contact_force_raw_N",
];

/// How to read a CSV record; `None` fields are inferred from the header.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordOptions {
    /// Name of the position or time column.
    pub x_column: Option<String>,
    /// Name of the force column.
    pub force_column: Option<String>,
    /// Unit of the force column.
    pub force_unit: Option<ForceUnit>,
    /// Whether the x column is position or time.
    pub abscissa: Option<Abscissa>,
}

/// A measured contact-force record, uniformly sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredRecord {
    /// What `x` is.
    pub abscissa: Abscissa,
    /// Position \[m\] or time \[s\], strictly increasing.
    pub x: Vec<f64>,
    /// Contact force, unfiltered \[N\].
    pub force: Vec<f64>,
    /// Column read as `x`.
    pub x_column: String,
    /// Column read as the force.
    pub force_column: String,
    /// Unit of the force column in the file.
    pub force_unit: ForceUnit,
}

impl MeasuredRecord {
    /// Mean spacing of `x` [m or s].
    pub fn spacing(&self) -> f64 {
        (self.x[self.x.len() - 1] - self.x[0]) / (self.x.len() - 1) as f64
    }

    /// Positions along the line at speed `speed_m_s` \[m\].
    pub fn positions(&self, speed_m_s: f64) -> Vec<f64> {
        match self.abscissa {
            Abscissa::Position => self.x.clone(),
            Abscissa::Time => self.x.iter().map(|t| speed_m_s * t).collect(),
        }
    }

    /// Sample rate at speed `speed_m_s` \[Hz\].
    pub fn sample_rate_hz(&self, speed_m_s: f64) -> f64 {
        match self.abscissa {
            Abscissa::Position => speed_m_s / self.spacing(),
            Abscissa::Time => 1.0 / self.spacing(),
        }
    }
}

/// Measured statistics, as a line-test report gives them.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredTable {
    /// Speed of the test [km/h], if the table states it.
    pub speed_kmh: Option<f64>,
    /// The statistics given, in their units (keys carry them).
    pub values: BTreeMap<Statistic, f64>,
}

impl MeasuredTable {
    /// Parses a TOML table: `speed_kmh` and any statistic keys ([`Statistic::key`]).
    pub fn from_toml(text: &str, source_name: &str) -> Result<MeasuredTable, ValidationError> {
        let table = parse_toml(text, source_name)?;
        let mut out = MeasuredTable {
            speed_kmh: None,
            values: BTreeMap::new(),
        };
        for (key, value) in table {
            let number = match &value {
                toml::Value::Float(f) => Some(*f),
                toml::Value::Integer(i) => Some(*i as f64),
                _ => None,
            };
            let bad = |message: &str| ValidationError::BadEntry {
                source_name: source_name.to_string(),
                key: key.clone(),
                value: value.to_string(),
                message: message.to_string(),
            };
            if key == "speed_kmh" {
                match number {
                    Some(v) if v.is_finite() && v > 0.0 => out.speed_kmh = Some(v),
                    _ => return Err(bad("expected a finite speed > 0 [km/h]")),
                }
                continue;
            }
            let stat =
                Statistic::from_key(&key).ok_or_else(|| ValidationError::UnknownStatistic {
                    source_name: source_name.to_string(),
                    key: key.clone(),
                    allowed: format!("speed_kmh, {}", Statistic::allowed_keys()),
                })?;
            let v = number
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad("expected a finite number"))?;
            if matches!(stat, Statistic::Std) && v < 0.0 {
                return Err(bad("σ must be >= 0"));
            }
            if matches!(stat, Statistic::ContactLoss) && !(0.0..=100.0).contains(&v) {
                return Err(bad("contact loss is a percentage in 0..=100"));
            }
            let is_force = !matches!(stat, Statistic::ContactLoss | Statistic::SupportUplift);
            if is_force && v.abs() > MAX_RECORD_FORCE_N {
                return Err(bad(&format!(
                    "not a contact force: |F| must be at most {MAX_RECORD_FORCE_N:e} N (a unit mistake?)"
                )));
            }
            out.values.insert(stat, v);
        }
        // Statistics of one record are ordered; a table that breaks the order has swapped
        // or mistyped entries, and a comparison with it would mislead.
        let ordered = [
            (Statistic::Min, Statistic::Max),
            (Statistic::StatMin, Statistic::StatMax),
            (Statistic::Min, Statistic::Mean),
            (Statistic::Mean, Statistic::Max),
            (Statistic::StatMin, Statistic::Mean),
            (Statistic::Mean, Statistic::StatMax),
        ];
        for (low, high) in ordered {
            if let (Some(&lo), Some(&hi)) = (out.values.get(&low), out.values.get(&high)) {
                if lo > hi {
                    return Err(ValidationError::BadEntry {
                        source_name: source_name.to_string(),
                        key: high.key().to_string(),
                        value: hi.to_string(),
                        message: format!(
                            "is below {} = {lo}: the statistics of one record have min ≤ mean ≤ max \
and Fm − 3σ ≤ Fm ≤ Fm + 3σ (swapped entries?)",
                            low.key()
                        ),
                    });
                }
            }
        }
        if out.values.is_empty() {
            return Err(ValidationError::NothingToCompare {
                source_name: source_name.to_string(),
            });
        }
        Ok(out)
    }
}

/// A measurement: a record or a table of statistics.
#[derive(Debug, Clone, PartialEq)]
pub enum Measured {
    /// A contact-force record.
    Record(MeasuredRecord),
    /// A table of statistics.
    Table(MeasuredTable),
}

fn read_text(path: &Path) -> Result<String, ValidationError> {
    use crate::fsio::{read_capped, MAX_MEASURED_FILE_BYTES};
    let io = |message: String| ValidationError::Io {
        path: path.display().to_string(),
        message,
    };
    let file = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let bytes = read_capped(file, MAX_MEASURED_FILE_BYTES).map_err(|e| io(e.to_string()))?;
    let bytes = if bytes.starts_with(&[0x1f, 0x8b]) {
        // The cap holds for the decompressed text too (a small file can inflate to any size).
        read_capped(
            flate2::read::MultiGzDecoder::new(&bytes[..]),
            MAX_MEASURED_FILE_BYTES,
        )
        .map_err(|e| io(format!("gzip: {e}")))?
    } else {
        bytes
    };
    String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 text ({e})")))
}

/// Reads a measurement: a TOML statistics table when the file name ends in `.toml` (or
/// `.toml.gz`), otherwise a CSV record. Gzip-compressed files are recognised by their magic
/// bytes and decompressed.
pub fn read_measured(path: &Path, options: &RecordOptions) -> Result<Measured, ValidationError> {
    let text = read_text(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase());
    let is_toml = name.is_some_and(|n| n.ends_with(".toml") || n.ends_with(".toml.gz"));
    let source = path.display().to_string();
    if is_toml {
        Ok(Measured::Table(MeasuredTable::from_toml(&text, &source)?))
    } else {
        Ok(Measured::Record(parse_record(&text, &source, options)?))
    }
}

/// Parses a CSV record: a header row, then one row per sample; lines starting with `#` are
/// comments. See [`RecordOptions`], [`X_COLUMNS`] and [`FORCE_COLUMNS`] for the columns.
pub fn parse_record(
    text: &str,
    source_name: &str,
    options: &RecordOptions,
) -> Result<MeasuredRecord, ValidationError> {
    let path = source_name.to_string();
    let csv_err = |e: csv::Error| ValidationError::Csv {
        path: path.clone(),
        message: e.to_string(),
    };
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    if header.iter().all(String::is_empty) {
        return Err(ValidationError::Empty {
            path: path.clone(),
            min: MIN_RECORD_ROWS,
        });
    }
    let available = header.join(", ");
    let find = |role: &'static str, wanted: &Option<String>, defaults: &[&str]| {
        let found = match wanted {
            Some(w) => header.iter().position(|h| h == w),
            None => defaults
                .iter()
                .find_map(|d| header.iter().position(|h| h == d)),
        };
        let i = found.ok_or_else(|| ValidationError::MissingColumn {
            path: path.clone(),
            role,
            wanted: match wanted {
                Some(w) => format!("{w:?}"),
                None => format!("(tried {})", defaults.join(", ")),
            },
            available: available.clone(),
            hint: crate::fsio::csv_separator_hint(&available),
        })?;
        // A name twice in the header: which column is meant is ambiguous, refused rather than
        // silently reading the first.
        match header.iter().skip(i + 1).position(|h| *h == header[i]) {
            Some(j) => Err(ValidationError::DuplicateColumn {
                path: path.clone(),
                role,
                column: header[i].clone(),
                first: i + 1,
                second: i + j + 2,
            }),
            None => Ok(i),
        }
    };
    let xi = find("position or time", &options.x_column, X_COLUMNS)?;
    let fi = find("force", &options.force_column, FORCE_COLUMNS)?;
    if xi == fi {
        // It would compare the force with itself as its abscissa: refused, not guessed.
        return Err(ValidationError::SameColumn {
            path,
            column: header[xi].clone(),
            available,
        });
    }
    let x_column = header[xi].clone();
    let force_column = header[fi].clone();
    let force_unit = match (options.force_unit, ForceUnit::of_name(&force_column)) {
        (Some(given), Some(named)) if given != named => {
            return Err(ValidationError::UnitConflict {
                path,
                column: force_column,
                named,
                given,
            })
        }
        (Some(u), _) | (None, Some(u)) => u,
        (None, None) => {
            return Err(ValidationError::UnknownUnit {
                path,
                column: force_column,
            })
        }
    };
    let abscissa = options
        .abscissa
        .unwrap_or_else(|| Abscissa::of_name(&x_column));

    let mut x = Vec::new();
    let mut force = Vec::new();
    let mut lines = Vec::new();
    for row in reader.records() {
        let row = row.map_err(csv_err)?;
        let line = row.position().map_or(0, |p| p.line());
        let cell = |i: usize, column: &str| {
            let text = row.get(i).unwrap_or("");
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| ValidationError::BadValue {
                    path: path.clone(),
                    line,
                    column: column.to_string(),
                    value: text.to_string(),
                })
        };
        let xv = cell(xi, &x_column)?;
        let fv = cell(fi, &force_column)? * force_unit.to_newton();
        if fv.abs() > MAX_RECORD_FORCE_N {
            return Err(ValidationError::ImplausibleForce {
                path,
                line,
                column: force_column,
                value: fv,
                max: MAX_RECORD_FORCE_N,
            });
        }
        if let Some(&previous) = x.last() {
            if xv <= previous {
                return Err(ValidationError::NotIncreasing {
                    path,
                    line,
                    column: x_column,
                    previous,
                    value: xv,
                });
            }
        }
        x.push(xv);
        force.push(fv);
        lines.push(line);
    }
    if x.len() < MIN_RECORD_ROWS {
        return Err(ValidationError::Empty {
            path,
            min: MIN_RECORD_ROWS,
        });
    }
    let mean = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
    for (k, w) in x.windows(2).enumerate() {
        let spacing = w[1] - w[0];
        if (spacing - mean).abs() > MAX_SPACING_DEVIATION * mean {
            return Err(ValidationError::NonUniform {
                path,
                line: lines[k + 1],
                spacing,
                mean,
            });
        }
    }
    Ok(MeasuredRecord {
        abscissa,
        x,
        force,
        x_column,
        force_column,
        force_unit,
    })
}

/// Fewest data rows of a record (a spectrum needs 4 samples; the filter needs more, which
/// is checked with the filter itself).
pub const MIN_RECORD_ROWS: usize = 4;

/// The speed of the validation: `requested`, else the table's, else the case's only speed;
/// it must be one of the case's speeds.
pub fn choose_speed(
    case: &Case,
    measured: &Measured,
    requested_kmh: Option<f64>,
) -> Result<f64, ValidationError> {
    let speeds = &case.simulation.speeds_kmh;
    let available = speeds
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let table_speed = match measured {
        Measured::Table(t) => t.speed_kmh,
        Measured::Record(_) => None,
    };
    if let Some(v) = requested_kmh.filter(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(ValidationError::BadSpeed {
            speed_kmh: v,
            available,
        });
    }
    let speed = match (requested_kmh, table_speed) {
        (Some(g), Some(t)) if g != t => {
            return Err(ValidationError::SpeedConflict {
                given_kmh: g,
                table_kmh: t,
            })
        }
        (Some(v), _) | (None, Some(v)) => v,
        (None, None) if speeds.len() == 1 => speeds[0],
        (None, None) => return Err(ValidationError::SpeedNeeded { available }),
    };
    if !speeds.contains(&speed) {
        return Err(ValidationError::UnknownSpeed {
            speed_kmh: speed,
            available,
        });
    }
    Ok(speed)
}

/// The offset found by cross-correlation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Alignment {
    /// Measured position minus model position of the same point \[m\].
    #[serde(rename = "offset_m")]
    pub offset: f64,
    /// Pearson correlation of the filtered forces at that offset.
    pub correlation: f64,
    /// Half-width of the searched offsets (one span) \[m\].
    #[serde(rename = "searched_m")]
    pub searched: f64,
}

/// How the record was read and treated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordInfo {
    /// Samples in the file.
    pub samples: usize,
    /// Position or time.
    pub abscissa: Abscissa,
    /// Column read as position or time.
    pub x_column: String,
    /// Column read as force.
    pub force_column: String,
    /// Unit of the force column.
    pub force_unit: ForceUnit,
    /// Sample rate at the run's speed \[Hz\].
    pub sample_rate_hz: f64,
    /// Samples of the record in the (aligned) window.
    pub window_samples: usize,
}

/// One line of the side-by-side table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Which statistic.
    pub statistic: Statistic,
    /// Its unit.
    pub unit: String,
    /// Measured value.
    pub measured: f64,
    /// Simulated value.
    pub simulated: f64,
    /// `simulated − measured`.
    pub difference: f64,
    /// `(simulated − measured) / |measured|`; `None` when measured is 0.
    pub relative_difference: Option<f64>,
    /// Tolerance, `None` when the statistic is reported without a verdict.
    pub tolerance: Option<Tolerance>,
    /// Verdict, `None` without a tolerance.
    pub pass: Option<bool>,
}

/// The outcome of a validation: what `validation.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationResult {
    /// Case name.
    pub case_name: String,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// The measurement file.
    pub measured_source: String,
    /// Evaluation window of the case \[m\].
    pub evaluation_window_m: (f64, f64),
    /// Low-pass cut-off applied to both forces \[Hz\].
    pub filter_cutoff_hz: f64,
    /// Butterworth order.
    pub filter_order: usize,
    /// The record, when the measurement is one.
    pub record: Option<RecordInfo>,
    /// The alignment, when the measurement is a record.
    pub alignment: Option<Alignment>,
    /// Every statistic both sides have.
    pub comparisons: Vec<Comparison>,
    /// True when every judged statistic passes.
    pub passed: bool,
}

impl ValidationResult {
    /// The statistics that fail their criterion.
    pub fn failures(&self) -> Vec<Statistic> {
        self.comparisons
            .iter()
            .filter(|c| c.pass == Some(false))
            .map(|c| c.statistic)
            .collect()
    }
}

/// The series behind the plots of a record validation (window only, aligned positions).
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationSignals {
    /// Simulated positions in the window \[m\].
    pub simulated_position: Vec<f64>,
    /// Simulated filtered force \[N\].
    pub simulated_force: Vec<f64>,
    /// Measured positions in the window, aligned (`x − offset`) \[m\].
    pub measured_position: Vec<f64>,
    /// Measured filtered force \[N\].
    pub measured_force: Vec<f64>,
    /// Welch PSD of the simulated filtered force in the window.
    pub simulated_spectrum: Spectrum,
    /// Welch PSD of the measured filtered force in the window.
    pub measured_spectrum: Spectrum,
    /// Histogram of the simulated filtered force.
    pub simulated_histogram: Histogram,
    /// Histogram of the measured filtered force.
    pub measured_histogram: Histogram,
    /// Statistics of the simulated force (for the normal densities).
    pub simulated_statistics: ForceStatistics,
    /// Statistics of the measured force.
    pub measured_statistics: ForceStatistics,
}

/// A finished validation.
#[derive(Debug, Clone)]
pub struct Validation {
    /// Table and verdict.
    pub result: ValidationResult,
    /// Series for plots (records only).
    pub signals: Option<ValidationSignals>,
}

/// A record prepared for comparison: positions, filtered force; checked before simulating.
struct PreparedRecord {
    position: Vec<f64>,
    filtered: Vec<f64>,
    sample_rate_hz: f64,
    /// Offsets δ for which the window shifted by δ lies in the record: `lo..=hi` [m].
    feasible: (f64, f64),
}

fn prepare_record(
    case: &Case,
    record: &MeasuredRecord,
    speed_kmh: f64,
) -> Result<PreparedRecord, ValidationError> {
    let v = speed_kmh / 3.6;
    let position = record.positions(v);
    let sample_rate_hz = record.sample_rate_hz(v);
    let (a, b) = case.evaluation_window();
    let span = case.line.span_length;
    let (first, last) = (position[0], position[position.len() - 1]);
    // The simulated window samples are x_i ∈ [a, b − dx]; requiring [a + δ, b + δ] inside the
    // record is slightly stricter and keeps the test independent of the run's sampling.
    let lo = (first - a).max(-span);
    let hi = (last - b).min(span);
    if lo > hi {
        return Err(ValidationError::NotCovered {
            first_m: first,
            last_m: last,
            start_m: a,
            end_m: b,
            span_m: span,
        });
    }
    let filter_err = |source| ValidationError::Filter {
        sample_rate_hz,
        source,
    };
    let filter = LowPass::butterworth(
        case.evaluation.filter_order,
        case.evaluation.filter_cutoff,
        sample_rate_hz,
    )
    .map_err(filter_err)?;
    let filtered = filter.filtfilt(&record.force).map_err(filter_err)?;
    Ok(PreparedRecord {
        position,
        filtered,
        sample_rate_hz,
        feasible: (lo, hi),
    })
}

/// Linear interpolation of `(xs, ys)` at `x` (`xs` increasing, `x` inside).
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
    let (x0, x1) = (xs[j - 1], xs[j]);
    let t = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    ys[j - 1] + t * (ys[j] - ys[j - 1])
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    }
}

/// Offset δ maximising the correlation of `f(x_i)` and `g(x_i + δ)` for `δ ∈ [lo, hi]`, on a
/// grid of step `step`, refined by a parabola (module documentation).
pub fn align(
    sim_x: &[f64],
    sim_f: &[f64],
    meas_x: &[f64],
    meas_g: &[f64],
    (lo, hi): (f64, f64),
    step: f64,
) -> (f64, f64) {
    let k_lo = (lo / step).ceil() as i64;
    let k_hi = (hi / step).floor() as i64;
    let mut shifted = vec![0.0; sim_x.len()];
    let mut corr = |delta: f64| {
        for (s, &x) in shifted.iter_mut().zip(sim_x) {
            *s = interpolate(meas_x, meas_g, x + delta);
        }
        pearson(sim_f, &shifted)
    };
    if k_lo > k_hi {
        // The feasible interval is narrower than one step: its midpoint.
        let d = 0.5 * (lo + hi);
        return (d, corr(d));
    }
    let values: Vec<(f64, f64)> = (k_lo..=k_hi)
        .map(|k| {
            let d = k as f64 * step;
            (d, corr(d))
        })
        .collect();
    let best = (0..values.len())
        .max_by(|&i, &j| values[i].1.total_cmp(&values[j].1))
        .expect("at least one lag");
    let (d, c) = values[best];
    if best == 0 || best + 1 == values.len() {
        return (d, c);
    }
    let (cm, cp) = (values[best - 1].1, values[best + 1].1);
    let curvature = cm - 2.0 * c + cp;
    if curvature >= 0.0 {
        return (d, c);
    }
    let refined = (d + step * 0.5 * (cm - cp) / curvature).clamp(lo, hi);
    (refined, corr(refined))
}

/// Statistics of the measured record in the window aligned by `offset`.
fn record_window(
    prepared: &PreparedRecord,
    record: &MeasuredRecord,
    window: (f64, f64),
    offset: f64,
) -> std::ops::Range<usize> {
    // Window edges rounded to the nearest record sample, so that an offset of rounding size
    // does not move a sample in or out (a record identical to the run gives its samples).
    let half = 0.5 * (prepared.position[1] - prepared.position[0]);
    let start = prepared
        .position
        .partition_point(|&x| x - offset < window.0 - half);
    let end = prepared
        .position
        .partition_point(|&x| x - offset < window.1 - half);
    debug_assert!(end <= record.force.len());
    start..end
}

fn compare(
    measured: &BTreeMap<Statistic, f64>,
    simulated: &SpeedSummary,
    criteria: &Criteria,
) -> Vec<Comparison> {
    Statistic::ALL
        .into_iter()
        .filter_map(|stat| {
            let m = *measured.get(&stat)?;
            let s = stat.of_summary(simulated)?;
            let tolerance = criteria.tolerances.get(&stat).copied().flatten();
            Some(Comparison {
                statistic: stat,
                unit: stat.unit().to_string(),
                measured: m,
                simulated: s,
                difference: s - m,
                relative_difference: (m != 0.0).then(|| (s - m) / m.abs()),
                tolerance,
                pass: tolerance.map(|t| t.accepts(m, s)),
            })
        })
        .collect()
}

/// Checks a measurement against a case before any simulation: the speed (returned), and for a
/// record its coverage of the window and its filter. Everything [`validate`] can reject as
/// input is rejected here.
pub fn check(
    case: &Case,
    measured: &Measured,
    speed_kmh: Option<f64>,
) -> Result<f64, ValidationError> {
    let speed = choose_speed(case, measured, speed_kmh)?;
    if let Measured::Record(r) = measured {
        let prepared = prepare_record(case, r, speed)?;
        let (a, b) = case.evaluation_window();
        // The window must hold enough record samples for the statistics and the spectrum.
        let samples = ((b - a)
            / prepared
                .position
                .windows(2)
                .map(|w| w[1] - w[0])
                .sum::<f64>()
            * (prepared.position.len() - 1) as f64) as usize;
        if samples < MIN_RECORD_ROWS {
            return Err(ValidationError::Empty {
                path: "measured record in the window".into(),
                min: MIN_RECORD_ROWS,
            });
        }
    }
    Ok(speed)
}

/// Simulates `case` at the validation speed and compares it with `measured`.
///
/// `source_name` names the measurement in the result. With `align == false` the record is
/// used at its positions as given (offset 0; the window must then lie inside the record).
pub fn validate(
    case: &Case,
    measured: &Measured,
    source_name: &str,
    speed_kmh: Option<f64>,
    criteria: &Criteria,
    align_record: bool,
) -> Result<Validation, ValidationError> {
    let speed = check(case, measured, speed_kmh)?;
    if let Measured::Record(r) = measured {
        if !align_record {
            let p = prepare_record(case, r, speed)?;
            if !(p.feasible.0 <= 0.0 && 0.0 <= p.feasible.1) {
                let (a, b) = case.evaluation_window();
                return Err(ValidationError::NotCovered {
                    first_m: p.position[0],
                    last_m: p.position[p.position.len() - 1],
                    start_m: a,
                    end_m: b,
                    span_m: 0.0,
                });
            }
        }
    }
    let run = simulation::run(case, speed)?;
    validate_run(case, &run, measured, source_name, criteria, align_record)
}

/// As [`validate`], with the simulation already run (`run` at the validation speed of `case`).
pub fn validate_run(
    case: &Case,
    run: &Run,
    measured: &Measured,
    source_name: &str,
    criteria: &Criteria,
    align_record: bool,
) -> Result<Validation, ValidationError> {
    let speed = run.summary.speed_kmh;
    let window = case.evaluation_window();
    let mut result = ValidationResult {
        case_name: case.name.clone(),
        speed_kmh: speed,
        measured_source: source_name.to_string(),
        evaluation_window_m: window,
        filter_cutoff_hz: case.evaluation.filter_cutoff,
        filter_order: case.evaluation.filter_order,
        record: None,
        alignment: None,
        comparisons: Vec::new(),
        passed: false,
    };
    let (values, signals) = match measured {
        Measured::Table(t) => (t.values.clone(), None),
        Measured::Record(record) => {
            let prepared = prepare_record(case, record, speed)?;
            let sim_x = &run.history.position[run.window.clone()];
            let sim_f = &run.filtered_force[run.window.clone()];
            let v = speed / 3.6;
            let (offset, correlation) = if align_record {
                align(
                    sim_x,
                    sim_f,
                    &prepared.position,
                    &prepared.filtered,
                    prepared.feasible,
                    v * case.time_step(speed),
                )
            } else {
                (0.0, 0.0)
            };
            let range = record_window(&prepared, record, window, offset);
            let stats = force_statistics(
                &prepared.filtered[range.clone()],
                &record.force[range.clone()],
            )?;
            let correlation = if align_record {
                correlation
            } else {
                let shifted: Vec<f64> = sim_x
                    .iter()
                    .map(|&x| interpolate(&prepared.position, &prepared.filtered, x))
                    .collect();
                pearson(sim_f, &shifted)
            };
            result.alignment = Some(Alignment {
                offset,
                correlation,
                searched: if align_record {
                    case.line.span_length
                } else {
                    0.0
                },
            });
            result.record = Some(RecordInfo {
                samples: record.x.len(),
                abscissa: record.abscissa,
                x_column: record.x_column.clone(),
                force_column: record.force_column.clone(),
                force_unit: record.force_unit,
                sample_rate_hz: prepared.sample_rate_hz,
                window_samples: range.len(),
            });
            let meas_f = prepared.filtered[range.clone()].to_vec();
            let sim_fs = 1.0 / case.time_step(speed);
            let signals = ValidationSignals {
                simulated_position: sim_x.to_vec(),
                simulated_force: sim_f.to_vec(),
                measured_position: prepared.position[range]
                    .iter()
                    .map(|x| x - offset)
                    .collect(),
                simulated_spectrum: spectrum::welch_psd(
                    sim_f,
                    sim_fs,
                    WelchSettings::for_length(sim_f.len()),
                )?,
                measured_spectrum: spectrum::welch_psd(
                    &meas_f,
                    prepared.sample_rate_hz,
                    WelchSettings::for_length(meas_f.len()),
                )?,
                simulated_histogram: spectrum::histogram(sim_f)?,
                measured_histogram: spectrum::histogram(&meas_f)?,
                simulated_statistics: run.summary.statistics,
                measured_statistics: stats,
                measured_force: meas_f,
            };
            let values = Statistic::ALL
                .into_iter()
                .filter_map(|s| Some((s, s.of_force(&stats)?)))
                .collect();
            (values, Some(signals))
        }
    };
    result.comparisons = compare(&values, &run.summary, criteria);
    if result.comparisons.is_empty() {
        return Err(ValidationError::NothingToCompare {
            source_name: source_name.to_string(),
        });
    }
    result.passed = result.comparisons.iter().all(|c| c.pass != Some(false));
    Ok(Validation { result, signals })
}

/// Spacing of periodic point masses on the rail (bar joints) \[m\], for the joint-passing
/// frequency `v / L_joint` on spectra: the common spacing of the point masses in the
/// evaluation window when there are at least three and their spacings agree to 1e-6
/// (a `[[rail.point_masses]]` row with `every`), else `None`.
pub fn joint_spacing(case: &Case) -> Option<f64> {
    let (a, b) = case.evaluation_window();
    let xs: Vec<f64> = case
        .rail
        .point_masses
        .iter()
        .map(|p| p.x)
        .filter(|x| (a..b).contains(x))
        .collect();
    if xs.len() < 3 {
        return None;
    }
    let first = xs[1] - xs[0];
    let periodic = first > 0.0
        && xs
            .windows(2)
            .all(|w| ((w[1] - w[0]) - first).abs() <= 1e-6 * first);
    periodic.then_some(first)
}

/// The spectrum and distribution of a run's contact force in its evaluation window.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceViews {
    /// Welch PSD of the unfiltered force ([`WelchSettings::for_length`]).
    pub raw_spectrum: Spectrum,
    /// Welch PSD of the filtered force, same segmentation.
    pub filtered_spectrum: Spectrum,
    /// Histogram of the filtered force.
    pub histogram: Histogram,
}

/// [`ForceViews`] of `run`, sampled every `time_step` seconds.
pub fn force_views(run: &Run, time_step: f64) -> Result<ForceViews, SpectrumError> {
    let raw = &run.history.contact_force[run.window.clone()];
    let filtered = &run.filtered_force[run.window.clone()];
    let settings = WelchSettings::for_length(raw.len());
    let fs = 1.0 / time_step;
    Ok(ForceViews {
        raw_spectrum: spectrum::welch_psd(raw, fs, settings)?,
        filtered_spectrum: spectrum::welch_psd(filtered, fs, settings)?,
        histogram: spectrum::histogram(filtered)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistic_keys_round_trip_and_match_the_summary_json() {
        for s in Statistic::ALL {
            assert_eq!(Statistic::from_key(s.key()), Some(s));
            assert_eq!(
                serde_json::to_value(s).unwrap(),
                serde_json::Value::String(s.key().into())
            );
        }
        // The keys are those of `SpeedSummary` in summary.json.
        let summary = crate::simulation::SpeedSummary {
            speed_kmh: 90.0,
            statistics: force_statistics(&[1.0, 2.0], &[1.0, 2.0]).unwrap(),
            max_support_uplift: Some(1e-3),
            time_steps: 1,
            standstill_force: None,
            pantographs: Vec::new(),
        };
        let json = serde_json::to_value(&summary).unwrap();
        for s in Statistic::ALL {
            assert_eq!(
                json[s.key()].as_f64(),
                s.of_summary(&summary),
                "{}",
                s.key()
            );
        }
    }

    #[test]
    fn tolerances_accept_at_the_limit_and_reject_beyond() {
        assert!(Tolerance::Relative(0.2).accepts(100.0, 120.0));
        assert!(!Tolerance::Relative(0.2).accepts(100.0, 120.001));
        assert!(Tolerance::Relative(0.2).accepts(-100.0, -80.0));
        assert!(Tolerance::Absolute(1.0).accepts(0.0, 1.0));
        assert!(!Tolerance::Absolute(1.0).accepts(0.0, -1.5));
        assert_eq!(Tolerance::Relative(0.1).describe("N"), "±10 %");
        assert_eq!(Tolerance::Absolute(0.5).describe("%"), "±0.5 %");
    }

    #[test]
    fn criteria_file_changes_only_what_it_names_and_rejects_bad_entries() {
        let c = Criteria::from_toml(
            "std_N = { relative = 0.3 }\ncontact_loss_pct = { absolute = 1 }\nmean_N = \"none\"",
            "c.toml",
        )
        .unwrap();
        let d = Criteria::defaults();
        assert_eq!(
            c.tolerances[&Statistic::Std],
            Some(Tolerance::Relative(0.3))
        );
        assert_eq!(
            c.tolerances[&Statistic::ContactLoss],
            Some(Tolerance::Absolute(1.0))
        );
        assert_eq!(c.tolerances[&Statistic::Mean], None);
        assert_eq!(
            c.tolerances[&Statistic::StatMax],
            d.tolerances[&Statistic::StatMax]
        );
        let err = Criteria::from_toml("sigma = { relative = 0.2 }", "c.toml").unwrap_err();
        assert!(err.to_string().contains("\"sigma\"") && err.to_string().contains("std_N"));
        assert!(err.is_input_error());
        for bad in [
            "std_N = { relative = -0.2 }",
            "std_N = { within = 0.2 }",
            "std_N = 0.2",
            "std_N = { relative = nan }",
            "std_N = { relative = 1e308 }",
            "std_N = { relative = 10.001 }",
            "std_N = { absolute = 1e308 }",
            "std_N = { absolute = 1.1e6 }",
            "contact_loss_pct = { absolute = 101 }",
            "max_support_uplift_m = { absolute = 2 }",
            "max_support_uplift_m = { relative = inf }",
        ] {
            let err = Criteria::from_toml(bad, "c.toml").unwrap_err();
            assert!(
                matches!(err, ValidationError::BadEntry { .. }),
                "{bad}: {err}"
            );
        }
        // A relative tolerance that overflowed to "±inf %" in the table and validation.csv.
        let err = Criteria::from_toml("std_N = { relative = 1e308 }", "c.toml").unwrap_err();
        assert!(
            err.to_string().contains(
                "std_N = { relative = 1e308 }: expected { relative = FRACTION } with FRACTION in \
[0, 10] (up to 1000 %), { absolute = VALUE } with VALUE in [0, 1000000] N"
            ),
            "{err}"
        );
        let err =
            Criteria::from_toml("contact_loss_pct = { absolute = 101 }", "c.toml").unwrap_err();
        assert!(err.to_string().contains("VALUE in [0, 100] %"), "{err}");
        // The bounds themselves are allowed.
        for (good, stat, tolerance) in [
            (
                "std_N = { relative = 10 }",
                Statistic::Std,
                Tolerance::Relative(10.0),
            ),
            (
                "mean_N = { relative = 0 }",
                Statistic::Mean,
                Tolerance::Relative(0.0),
            ),
            (
                "max_N = { absolute = 1e6 }",
                Statistic::Max,
                Tolerance::Absolute(1e6),
            ),
            (
                "contact_loss_pct = { absolute = 100 }",
                Statistic::ContactLoss,
                Tolerance::Absolute(100.0),
            ),
            (
                "max_support_uplift_m = { absolute = 1 }",
                Statistic::SupportUplift,
                Tolerance::Absolute(1.0),
            ),
        ] {
            let c = Criteria::from_toml(good, "c.toml").unwrap();
            assert_eq!(c.tolerances[&stat], Some(tolerance), "{good}");
        }
        assert_eq!(Tolerance::Relative(10.0).describe("N"), "±1000 %");
    }

    #[test]
    fn statistics_table_reads_known_keys_and_rejects_others() {
        let t = MeasuredTable::from_toml("speed_kmh = 120\nmean_N = 110\nstd_N = 15.5", "m.toml")
            .unwrap();
        assert_eq!(t.speed_kmh, Some(120.0));
        assert_eq!(t.values[&Statistic::Std], 15.5);
        for (text, key) in [
            ("max_N = 120\nmin_N = 150", "max_N"),
            ("stat_max_N = 100\nstat_min_N = 130", "stat_max_N"),
            ("mean_N = 110\nmax_N = 105", "max_N"),
            ("mean_N = 110\nmin_N = 115", "mean_N"),
            ("mean_N = 110\nstat_min_N = 111", "mean_N"),
        ] {
            match MeasuredTable::from_toml(text, "m.toml") {
                Err(ValidationError::BadEntry {
                    key: k, message, ..
                }) => {
                    assert_eq!(k, key, "{text}");
                    assert!(message.contains("swapped"), "{message}");
                }
                other => panic!("{text}: expected a bad entry, got {other:?}"),
            }
        }
        assert!(
            MeasuredTable::from_toml("mean_N = 110\nmax_N = 110\nmin_N = 110", "m.toml").is_ok()
        );
        let err = MeasuredTable::from_toml("mean_N = 2e6", "m.toml").unwrap_err();
        assert!(err.to_string().contains("not a contact force"), "{err}");
        let err = MeasuredTable::from_toml("mean = 110", "m.toml").unwrap_err();
        assert!(err.to_string().contains("speed_kmh, mean_N"), "{err}");
        assert!(MeasuredTable::from_toml("speed_kmh = 120", "m.toml").is_err());
        assert!(MeasuredTable::from_toml("std_N = -1", "m.toml").is_err());
        assert!(MeasuredTable::from_toml("contact_loss_pct = 120", "m.toml").is_err());
    }

    /// A duplicated name among the columns read is refused, naming it and where it occurs
    /// (the first of the two used to be read silently); other duplicated names do not matter.
    #[test]
    fn a_duplicated_column_to_read_is_refused_by_name() {
        let rows = "0,1,2\n1,1,2\n2,1,2\n3,1,2\n";
        for (header, options, role, column, first, second) in [
            (
                "position_m,force_N,force_N",
                RecordOptions::default(),
                "force",
                "force_N",
                2,
                3,
            ),
            (
                "position_m,force_N,position_m",
                RecordOptions::default(),
                "position or time",
                "position_m",
                1,
                3,
            ),
            (
                "x,f_N,x",
                RecordOptions {
                    x_column: Some("x".into()),
                    force_column: Some("f_N".into()),
                    ..Default::default()
                },
                "position or time",
                "x",
                1,
                3,
            ),
        ] {
            let e = parse_record(&format!("{header}\n{rows}"), "r.csv", &options).unwrap_err();
            assert!(
                matches!(&e, ValidationError::DuplicateColumn { role: r, column: c, first: a, second: b, .. }
                    if *r == role && c == column && *a == first && *b == second),
                "{header}: {e}"
            );
            assert!(e.is_input_error());
            assert!(
                e.to_string()
                    .contains(&format!("{column:?} appears more than once")),
                "{e}"
            );
        }
        let r = parse_record(
            &format!("position_m,force_N,note\n{}", rows.replace(",2\n", ",a\n")),
            "r.csv",
            &RecordOptions::default(),
        )
        .unwrap();
        assert_eq!(r.force_column, "force_N");
        let r = parse_record(
            &format!(
                "position_m,force_N,note,note\n{}",
                rows.replace(",2\n", ",a,b\n")
            ),
            "r.csv",
            &RecordOptions::default(),
        );
        assert!(r.is_ok(), "{r:?}");
    }

    #[test]
    fn record_columns_units_and_order_are_checked() {
        let opts = RecordOptions::default();
        let r = parse_record(
            "# a comment\ntime_s,force_kN\n0,0.1\n0.001,0.11\n0.002,0.12\n0.003,0.1\n",
            "r.csv",
            &opts,
        )
        .unwrap();
        assert_eq!(r.abscissa, Abscissa::Time);
        assert_eq!(r.force_unit, ForceUnit::Kilonewton);
        assert!((r.force[1] - 110.0).abs() < 1e-12);
        assert!((r.sample_rate_hz(25.0) - 1000.0).abs() < 1e-9);
        assert_eq!(r.positions(25.0)[2], 25.0 * 0.002);

        let bad = |text: &str, opts: &RecordOptions| parse_record(text, "r.csv", opts).unwrap_err();
        assert!(matches!(bad("", &opts), ValidationError::Empty { .. }));
        assert!(matches!(
            bad("position_m,force_N\n", &opts),
            ValidationError::Empty { .. }
        ));
        let e = bad("pos,force_N\n0,1\n", &opts);
        assert!(matches!(e, ValidationError::MissingColumn { .. }));
        assert!(e.to_string().contains("pos, force_N"), "{e}");
        // A spreadsheet's export with ';' (and decimal commas): the error says why.
        let e = bad("time_s;force_N\n0;1,5\n", &opts);
        assert!(e.to_string().contains("separated by ';'"), "{e}");
        assert!(!bad("pos,force_N\n0,1\n", &opts)
            .to_string()
            .contains("separated by"));
        let e = bad("position_m,f\n0,1\n", &opts);
        assert!(matches!(
            e,
            ValidationError::MissingColumn { role: "force", .. }
        ));
        let e = bad(
            "position_m,f\n0,1\n1,1\n2,1\n3,1\n",
            &RecordOptions {
                force_column: Some("f".into()),
                ..Default::default()
            },
        );
        assert!(matches!(e, ValidationError::UnknownUnit { .. }), "{e}");
        let e = bad(
            "position_m,force_N\n0,1\n1,1\n2,1\n3,1\n",
            &RecordOptions {
                force_unit: Some(ForceUnit::Kilonewton),
                ..Default::default()
            },
        );
        assert!(matches!(e, ValidationError::UnitConflict { .. }), "{e}");
        let e = bad("position_m,force_N\n0,1\n1,nan\n2,1\n3,1\n", &opts);
        assert!(
            matches!(e, ValidationError::BadValue { line: 3, .. }),
            "{e}"
        );
        let e = bad("position_m,force_N\n0,1\n1,1e200\n2,1\n3,1\n", &opts);
        assert!(
            matches!(e, ValidationError::ImplausibleForce { line: 3, .. }),
            "{e}"
        );
        let e = bad("position_m,force_N\n0,1\n1,1\n1,1\n3,1\n", &opts);
        assert!(
            matches!(e, ValidationError::NotIncreasing { line: 4, .. }),
            "{e}"
        );
        let e = bad("position_m,force_N\n0,1\n1,1\n2.5,1\n3,1\n", &opts);
        assert!(matches!(e, ValidationError::NonUniform { .. }), "{e}");
    }

    #[test]
    fn joint_spacing_is_found_for_a_periodic_row_only() {
        assert_eq!(joint_spacing(&Case::reference()), None);
        let mut tree = crate::case::CaseTree::reference();
        tree.merge_toml(
            "[[rail.point_masses]]\nmass = 3.0\nevery = 12.0\noffset = 2.0\n",
            "test",
        )
        .unwrap();
        let case = tree.build().unwrap();
        assert!((joint_spacing(&case).unwrap() - 12.0).abs() < 1e-12);
        let mut tree = crate::case::CaseTree::reference();
        tree.merge_toml(
            "[[rail.point_masses]]\nmass = 3.0\nx = 90.0\n[[rail.point_masses]]\nmass = 3.0\nx = 100.0\n[[rail.point_masses]]\nmass = 3.0\nx = 130.0\n",
            "test",
        )
        .unwrap();
        assert_eq!(joint_spacing(&tree.build().unwrap()), None);
    }

    #[test]
    fn alignment_recovers_a_known_shift_of_a_non_periodic_signal() {
        // f(x) = chirp; g = f shifted by 1.3 m, sampled differently.
        let f = |x: f64| (0.05 * x * x).sin() + 0.3 * (1.7 * x).cos();
        let sim_x: Vec<f64> = (0..2000).map(|i| 20.0 + i as f64 * 0.02).collect();
        let sim_f: Vec<f64> = sim_x.iter().map(|&x| f(x)).collect();
        let meas_x: Vec<f64> = (0..3000).map(|i| i as f64 * 0.025).collect();
        let meas_g: Vec<f64> = meas_x.iter().map(|&x| f(x - 1.3)).collect();
        let (d, c) = align(&sim_x, &sim_f, &meas_x, &meas_g, (-8.0, 8.0), 0.02);
        assert!((d - 1.3).abs() < 0.005, "{d}");
        assert!(c > 0.999, "{c}");
    }
}
