//! Contact-force statistics of EN 50317 / EN 50318 on one evaluation window.
//!
//! # Why
//!
//! Pantograph–contact-line interaction is judged on a statistical summary of
//! the contact force over a section of line (EN 50317 for measurement,
//! EN 50318 for validating simulations, EN 50367 for the acceptance limits):
//! the mean `Fm`, the standard deviation `σ`, the extremes, the statistical
//! extremes `Fm ± 3σ` and the share of contact loss. The mean, σ and extremes
//! are taken from the low-pass filtered force (see [`super::filter`]);
//! contact loss is taken from the unfiltered force, because filtering smears
//! short separations into small positive forces and would hide them.
//!
//! # Formulas
//!
//! For `N` samples `x_i` of the filtered force:
//!
//! * `Fm = m0 + (1/N) Σ d_i` with the provisional mean `m0 = (1/N) Σ x_i`
//!   and `d_i = x_i − m0`;
//! * `σ² = (1/N) [Σ d_i² − (1/N) (Σ d_i)²]`: the corrected two-pass
//!   algorithm (Chan, Golub & LeVeque 1983). `Σ d_i` is zero in exact
//!   arithmetic; computed, it is the rounding error of `m0`, which it removes
//!   from both the mean and the variance. Unlike the one-pass
//!   `Σx² − N Fm²`, this does not cancel catastrophically when `σ ≪ Fm`.
//!   σ is the population value (`1/N`): the window is the whole population
//!   being described, not a sample of a larger one.
//! * `stat_max = Fm + 3σ`, `stat_min = Fm − 3σ`.
//! * contact loss `= 100 · #{raw_i ≤ 0} / N` [%].
//!
//! # References
//!
//! * EN 50317:2012, *Railway applications – Current collection systems –
//!   Requirements for and validation of measurements of the dynamic
//!   interaction between pantograph and overhead contact line*.
//! * EN 50318:2018, *… Validation of simulation of the dynamic interaction
//!   between pantograph and overhead contact line*.
//! * EN 50367:2020, *… Technical criteria for the interaction between
//!   pantograph and overhead line*.
//! * T. F. Chan, G. H. Golub, R. J. LeVeque, "Algorithms for computing the
//!   sample variance: analysis and recommendations", *The American
//!   Statistician* 37(3) (1983) 242–247.

/// Failure to compute [`ForceStatistics`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StatsError {
    /// Occurs when the variance of finite values overflows (values near 1e154 or larger).
    #[error("the force's variance overflows: values too large (|F| up to 1e154 N can be summed)")]
    Overflow,
    /// Occurs when the window holds no samples.
    #[error("evaluation window is empty: filtered and raw need at least 1 sample")]
    EmptyWindow,
    /// Occurs when `filtered` and `raw` differ in length, i.e. are not the
    /// same window.
    #[error(
        "filtered has {filtered_len} samples but raw has {raw_len}: they must be the same window"
    )]
    LengthMismatch {
        /// Length of the filtered series.
        filtered_len: usize,
        /// Length of the raw series.
        raw_len: usize,
    },
    /// Occurs when a filtered sample is NaN or infinite.
    #[error("filtered[{index}] = {value} is not finite")]
    NonFiniteFiltered {
        /// Index of the first offending sample.
        index: usize,
        /// Its value \[N\].
        value: f64,
    },
    /// Occurs when the window holds no more samples than the degrees of freedom of σ.
    #[error("evaluation window has {samples} samples: σ with ddof = {ddof} needs more")]
    TooFewSamples {
        /// Samples in the window.
        samples: usize,
        /// Degrees of freedom asked for.
        ddof: usize,
    },
    /// Occurs when a raw sample is NaN or infinite.
    #[error("raw[{index}] = {value} is not finite")]
    NonFiniteRaw {
        /// Index of the first offending sample.
        index: usize,
        /// Its value \[N\].
        value: f64,
    },
}

/// EN 50317 contact-force statistics of one evaluation window.
///
/// Serialised with unit-suffixed keys (`mean_N`, …) for result files.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ForceStatistics {
    /// Mean contact force Fm of the filtered force \[N\].
    #[serde(rename = "mean_N")]
    pub mean: f64,
    /// Standard deviation σ of the filtered force \[N\], population (1/N).
    #[serde(rename = "std_N")]
    pub std: f64,
    /// Largest filtered force \[N\].
    #[serde(rename = "max_N")]
    pub max: f64,
    /// Smallest filtered force \[N\].
    #[serde(rename = "min_N")]
    pub min: f64,
    /// Statistical maximum Fm + 3σ \[N\].
    #[serde(rename = "stat_max_N")]
    pub stat_max: f64,
    /// Statistical minimum Fm − 3σ \[N\].
    #[serde(rename = "stat_min_N")]
    pub stat_min: f64,
    /// Share of samples in contact loss (raw force ≤ 0) [%], in 0..=100.
    #[serde(rename = "contact_loss_pct")]
    pub contact_loss_pct: f64,
    /// Number of samples in the window.
    pub samples: usize,
}

/// Computes [`ForceStatistics`] of one evaluation window.
///
/// * `filtered`: low-pass filtered contact force \[N\] (e.g. 20 Hz, see
///   [`super::filter::LowPass`]); gives mean, σ, extremes.
/// * `raw`: unfiltered contact force \[N\] of the same window, same length;
///   gives contact loss (a sample is in loss when `raw <= 0.0`).
///
/// Both must be non-empty, of equal length and finite; the first violation
/// is reported with its index.
pub fn force_statistics(filtered: &[f64], raw: &[f64]) -> Result<ForceStatistics, StatsError> {
    force_statistics_ddof(filtered, raw, 0)
}

/// [`force_statistics`] with `ddof` degrees of freedom in σ: `σ² = Σ dᵢ² (corrected) / (N − ddof)`,
/// `ddof = 0` the population value, `1` the sample value (NumPy's `std(ddof=…)`). Needs
/// `N > ddof` samples.
pub fn force_statistics_ddof(
    filtered: &[f64],
    raw: &[f64],
    ddof: usize,
) -> Result<ForceStatistics, StatsError> {
    if filtered.len() <= ddof && !filtered.is_empty() {
        return Err(StatsError::TooFewSamples {
            samples: filtered.len(),
            ddof,
        });
    }
    if filtered.len() != raw.len() {
        return Err(StatsError::LengthMismatch {
            filtered_len: filtered.len(),
            raw_len: raw.len(),
        });
    }
    if filtered.is_empty() {
        return Err(StatsError::EmptyWindow);
    }
    if let Some((index, &value)) = filtered.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(StatsError::NonFiniteFiltered { index, value });
    }
    if let Some((index, &value)) = raw.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(StatsError::NonFiniteRaw { index, value });
    }

    // Corrected two-pass: the first pass gives a provisional mean `m0`, the
    // second sums deviations from it; their sum both refines the mean and
    // removes the rounding error of `m0` from the variance.
    let n = filtered.len() as f64;
    let m0 = filtered.iter().sum::<f64>() / n;
    let (sum_d, sum_d2) = filtered.iter().fold((0.0, 0.0), |(s, s2), &x| {
        let d = x - m0;
        (s + d, s2 + d * d)
    });
    let mean = m0 + sum_d / n;
    let var = (sum_d2 - sum_d * sum_d / n) / (n - ddof as f64);
    if !var.is_finite() {
        return Err(StatsError::Overflow);
    }
    // Rounding can leave a tiny negative value for a constant signal.
    let var = var.max(0.0);
    let std = var.sqrt();
    let max = filtered.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = filtered.iter().copied().fold(f64::INFINITY, f64::min);
    let lost = raw.iter().filter(|&&f| f <= 0.0).count();

    Ok(ForceStatistics {
        mean,
        std,
        max,
        min,
        stat_max: mean + 3.0 * std,
        stat_min: mean - 3.0 * std,
        contact_loss_pct: 100.0 * lost as f64 / n,
        samples: filtered.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::{PI, SQRT_2};

    /// `offset + amplitude sin(2π k / per_period)` over `periods` whole periods.
    fn sine(offset: f64, amplitude: f64, per_period: usize, periods: usize) -> Vec<f64> {
        (0..per_period * periods)
            .map(|k| offset + amplitude * (2.0 * PI * k as f64 / per_period as f64).sin())
            .collect()
    }

    /// Finite values whose squares overflow give an error, not σ = 0 (the clamp of a tiny
    /// negative variance must not turn a NaN into zero).
    #[test]
    fn an_overflowing_variance_is_an_error() {
        let x = [0.0, 1e200, 0.0, -1e200];
        assert_eq!(force_statistics(&x, &x), Err(StatsError::Overflow));
    }

    #[test]
    fn ddof_one_is_the_sample_standard_deviation() {
        // 1, 2, 3, 4: Σd² = 5, population σ² = 5/4, sample σ² = 5/3 (numpy std ddof=0/1).
        let x = [1.0, 2.0, 3.0, 4.0];
        let p = force_statistics_ddof(&x, &x, 0).unwrap();
        let s = force_statistics_ddof(&x, &x, 1).unwrap();
        assert_relative_eq!(p.std, (5.0f64 / 4.0).sqrt(), max_relative = 1e-15);
        assert_relative_eq!(s.std, (5.0f64 / 3.0).sqrt(), max_relative = 1e-15);
        assert_eq!(p, force_statistics(&x, &x).unwrap());
        assert!(matches!(
            force_statistics_ddof(&[1.0], &[1.0], 1),
            Err(StatsError::TooFewSamples { .. })
        ));
    }

    #[test]
    fn sine_over_whole_periods_has_mean_offset_and_std_amplitude_over_root_two() {
        let (offset, amp) = (120.0, 50.0);
        // 100 samples per period hit the crest (k = 25) and trough (k = 75).
        let x = sine(offset, amp, 100, 10);
        let s = force_statistics(&x, &x).unwrap();
        assert_relative_eq!(s.mean, offset, max_relative = 1e-13);
        assert_relative_eq!(s.std, amp / SQRT_2, max_relative = 1e-13);
        assert_relative_eq!(s.max, offset + amp, max_relative = 1e-15);
        assert_relative_eq!(s.min, offset - amp, max_relative = 1e-15);
        assert_relative_eq!(
            s.stat_max,
            offset + 3.0 * amp / SQRT_2,
            max_relative = 1e-13
        );
        assert_relative_eq!(
            s.stat_min,
            offset - 3.0 * amp / SQRT_2,
            max_relative = 1e-13
        );
        assert_eq!(s.contact_loss_pct, 0.0);
        assert_eq!(s.samples, 1000);
    }

    #[test]
    fn small_fluctuation_on_a_large_mean_keeps_its_std() {
        // One-pass Σx² − N·Fm² loses all digits here; two-pass does not.
        let x = sine(1e9, 1.0, 64, 16);
        let s = force_statistics(&x, &x).unwrap();
        assert_relative_eq!(s.std, 1.0 / SQRT_2, max_relative = 1e-6);
        assert_relative_eq!(s.mean, 1e9, max_relative = 1e-15);
    }

    #[test]
    fn constant_force_has_zero_std_and_equal_extremes() {
        // 137.25 is exactly representable and so are all partial sums.
        let x = vec![137.25; 1000];
        let s = force_statistics(&x, &x).unwrap();
        assert_eq!(s.mean, 137.25);
        assert_eq!(s.std, 0.0);
        assert_eq!((s.max, s.min), (137.25, 137.25));
        assert_eq!((s.stat_max, s.stat_min), (137.25, 137.25));
        // Not representable: the rounding in the mean must not create σ.
        let x = vec![0.1; 1000];
        let s = force_statistics(&x, &x).unwrap();
        assert_relative_eq!(s.mean, 0.1, max_relative = 1e-15);
        assert!(s.std <= 1e-16, "{}", s.std);
    }

    #[test]
    fn square_wave_has_known_mean_and_std() {
        // Duty d at `hi`: Fm = lo + d (hi − lo), σ = (hi − lo) √(d (1 − d)).
        let (lo, hi) = (60.0, 140.0);
        let sym: Vec<f64> = (0..1000)
            .map(|k| if k % 20 < 10 { hi } else { lo })
            .collect();
        let s = force_statistics(&sym, &sym).unwrap();
        assert_relative_eq!(s.mean, 100.0, max_relative = 1e-15);
        assert_relative_eq!(s.std, 40.0, max_relative = 1e-15);
        assert_eq!((s.max, s.min), (hi, lo));

        let d = 0.25;
        let skew: Vec<f64> = (0..1000)
            .map(|k| if k % 20 < 5 { hi } else { lo })
            .collect();
        let s = force_statistics(&skew, &skew).unwrap();
        assert_relative_eq!(s.mean, lo + d * (hi - lo), max_relative = 1e-15);
        assert_relative_eq!(
            s.std,
            (hi - lo) * (d * (1.0 - d)).sqrt(),
            max_relative = 1e-14
        );
    }

    #[test]
    fn contact_loss_counts_raw_samples_at_or_below_zero() {
        let filtered = vec![100.0; 1000];
        let mut raw = vec![100.0; 1000];
        // 37 losses: exact zeros, negative zero and negative forces.
        for (j, k) in (0..1000).step_by(27).take(37).enumerate() {
            raw[k] = match j % 3 {
                0 => 0.0,
                1 => -0.0,
                _ => -12.5,
            };
        }
        // Tiny positive force is still contact.
        raw[1] = f64::MIN_POSITIVE;
        let s = force_statistics(&filtered, &raw).unwrap();
        assert_relative_eq!(s.contact_loss_pct, 3.7, max_relative = 1e-15);
        // Filtered statistics ignore the raw series.
        assert_eq!((s.mean, s.std), (100.0, 0.0));

        let all_lost = force_statistics(&[1.0, 2.0], &[0.0, -1.0]).unwrap();
        assert_eq!(all_lost.contact_loss_pct, 100.0);
    }

    #[test]
    fn single_sample_window_is_accepted() {
        let s = force_statistics(&[42.0], &[-1.0]).unwrap();
        assert_eq!((s.mean, s.std, s.samples), (42.0, 0.0, 1));
        assert_eq!(s.contact_loss_pct, 100.0);
    }

    #[test]
    fn invalid_windows_are_rejected_naming_the_problem() {
        assert_eq!(force_statistics(&[], &[]), Err(StatsError::EmptyWindow));
        let err = force_statistics(&[1.0, 2.0], &[1.0]).unwrap_err();
        assert_eq!(
            err,
            StatsError::LengthMismatch {
                filtered_len: 2,
                raw_len: 1
            }
        );
        assert!(err.to_string().contains("2") && err.to_string().contains("1"));

        let mut filtered = vec![1.0; 10];
        let mut raw = vec![1.0; 10];
        filtered[3] = f64::NAN;
        raw[5] = f64::INFINITY;
        match force_statistics(&filtered, &raw) {
            Err(StatsError::NonFiniteFiltered { index: 3, value }) => assert!(value.is_nan()),
            other => panic!("unexpected {other:?}"),
        }
        filtered[3] = 1.0;
        let err = force_statistics(&filtered, &raw).unwrap_err();
        assert_eq!(
            err,
            StatsError::NonFiniteRaw {
                index: 5,
                value: f64::INFINITY
            }
        );
        assert_eq!(err.to_string(), "raw[5] = inf is not finite");
    }

    #[test]
    fn serialises_with_unit_suffixed_keys_and_round_trips() {
        let x = sine(100.0, 10.0, 50, 2);
        let s = force_statistics(&x, &x).unwrap();
        let json = serde_json::to_value(s).unwrap();
        for key in [
            "mean_N",
            "std_N",
            "max_N",
            "min_N",
            "stat_max_N",
            "stat_min_N",
            "contact_loss_pct",
            "samples",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
        let back: ForceStatistics = serde_json::from_value(json).unwrap();
        assert_eq!(back, s);
    }

    proptest! {
        #[test]
        fn adding_a_constant_shifts_the_mean_and_keeps_the_std(
            x in prop::collection::vec(-500.0f64..500.0, 1..400),
            c in -1e4f64..1e4,
        ) {
            let shifted: Vec<f64> = x.iter().map(|v| v + c).collect();
            let a = force_statistics(&x, &x).unwrap();
            let b = force_statistics(&shifted, &shifted).unwrap();
            prop_assert!((b.mean - (a.mean + c)).abs() <= 1e-9);
            prop_assert!((b.std - a.std).abs() <= 1e-9);
            prop_assert!(b.std >= 0.0 && b.min <= b.mean && b.mean <= b.max);
        }
    }
}
