//! Variance-based (Sobol') global sensitivity analysis.
//!
//! The workflow mirrors SALib (`SALib.sample.sobol` + `SALib.analyze.sobol`,
//! checked against SALib 1.6.0):
//!
//! 1. [`sample`] builds a Saltelli design on the unit hypercube `[0, 1)^D`
//!    from a `2D`-dimensional Sobol' sequence (Joe & Kuo 2008 direction
//!    numbers), see [`saltelli`].
//! 2. The caller maps every row of [`Design::points`] to its parameter ranges
//!    and evaluates the model once per row, keeping the row order.
//! 3. [`analyze`] turns the outputs into first-order (`S1`), total-order
//!    (`ST`) and optionally second-order (`S2`) indices with bootstrap
//!    confidence intervals, see [`sobol`].
//! 4. [`diagnostics`] lists human-readable warnings about the result.
//!
//! All functions are pure: the same inputs (and seeds) give bit-identical
//! results on every platform and regardless of thread count, so designs can
//! be evaluated in parallel by the caller.
//!
//! # References
//!
//! * Sobol', I. M. (2001). Global sensitivity indices for nonlinear
//!   mathematical models and their Monte Carlo estimates. *Mathematics and
//!   Computers in Simulation* 55(1–3), 271–280.
//!   doi:10.1016/S0378-4754(00)00270-6
//! * Saltelli, A. (2002). Making best use of model evaluations to compute
//!   sensitivity indices. *Computer Physics Communications* 145(2), 280–297.
//!   doi:10.1016/S0010-4655(02)00280-1
//! * Saltelli, A., Annoni, P., Azzini, I., Campolongo, F., Ratto, M.,
//!   Tarantola, S. (2010). Variance based sensitivity analysis of model
//!   output. Design and estimator for the total sensitivity index. *Computer
//!   Physics Communications* 181(2), 259–270. doi:10.1016/j.cpc.2009.09.018
//! * Jansen, M. J. W. (1999). Analysis of variance designs for model output.
//!   *Computer Physics Communications* 117(1–2), 35–43.
//!   doi:10.1016/S0010-4655(98)00154-4
//! * Joe, S., Kuo, F. Y. (2008). Constructing Sobol' sequences with better
//!   two-dimensional projections. *SIAM Journal on Scientific Computing*
//!   30(5), 2635–2654. doi:10.1137/070683726

pub mod saltelli;
pub mod sobol;
pub mod testfunctions;

pub use self::saltelli::{
    check_base_samples, sample, sobol_sequence, Design, Scramble, MAX_BASE_SAMPLES, MAX_DIMENSION,
};
pub use self::sobol::{
    analyze, diagnostics, norm_ppf, recommended_base_samples, AnalyzeOptions, SobolIndices,
    NEGLIGIBLE_TOTAL_ORDER,
};
pub use self::testfunctions::{GFunction, Ishigami};

/// Errors of the Sobol' sampling and analysis functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SobolError {
    /// Occurs when the number of parameters is 0 or above
    /// [`MAX_DIMENSION`] (the base sequence needs `2·D` Sobol' dimensions).
    #[error("dimension {dimension} is out of range: must be in 1..={max}")]
    InvalidDimension {
        /// The requested number of parameters.
        dimension: usize,
        /// The largest supported number of parameters.
        max: usize,
    },
    /// Occurs when the number of base samples `N` is 0, above
    /// [`MAX_BASE_SAMPLES`], or the design would have more than
    /// [`saltelli::MAX_DESIGN_VALUES`] values (`N·(D+2)·D`, or `N·(2D+2)·D` with second order).
    #[error(
        "base sample count {base_samples} is out of range: must be in 1..={max} (for this \
         dimension the design, N x rows x D values, must stay within 2^28 values, 2 GiB)"
    )]
    InvalidBaseSamples {
        /// The requested number of base samples.
        base_samples: usize,
        /// The largest supported number of base samples for this dimension.
        max: usize,
    },
    /// Occurs when the number of points requested from the raw Sobol'
    /// sequence is 0 or above [`MAX_BASE_SAMPLES`].
    #[error("sequence length {points} is out of range: must be in 1..={max}")]
    InvalidSequenceLength {
        /// The requested number of points.
        points: usize,
        /// The largest supported number of points.
        max: usize,
    },
    /// Occurs when a [`Design`]'s fields disagree with each other (for
    /// example a hand-built design whose row count is not `N·(D+2)` or
    /// `N·(2D+2)`, or whose rows do not have `D` columns).
    #[error("inconsistent design: {reason}")]
    InconsistentDesign {
        /// What is inconsistent.
        reason: String,
    },
    /// Occurs when the number of model outputs differs from the number of
    /// design rows.
    #[error("got {actual} model outputs, but the design has {expected} rows (one output per row is required)")]
    OutputLengthMismatch {
        /// Number of design rows.
        expected: usize,
        /// Number of outputs supplied.
        actual: usize,
    },
    /// Occurs when a model output is NaN or infinite.
    #[error("model output at row {index} is {value}: all outputs must be finite")]
    NonFiniteOutput {
        /// Zero-based design row of the offending output.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Occurs when the outputs are so large in magnitude (beyond about
    /// 1e154) that their mean or variance overflows `f64`.
    #[error("model outputs up to {max_abs:e} in magnitude overflow the variance: |output| must stay below about 1e154 (rescale the output)")]
    OutputOverflow {
        /// Largest absolute output.
        max_abs: f64,
    },
    /// Occurs when all model outputs are (numerically) identical, so the
    /// output variance is zero and no index is defined.
    #[error(
        "model output variance is {variance:e} (every output is {value}): variance must be > 0"
    )]
    ZeroVariance {
        /// The population variance of the outputs.
        variance: f64,
        /// The first output value.
        value: f64,
    },
    /// Occurs when the confidence level is not strictly between 0 and 1
    /// (or is NaN).
    #[error("confidence level {conf_level} is out of range: must be in the open interval (0, 1)")]
    InvalidConfLevel {
        /// The requested confidence level.
        conf_level: f64,
    },
    /// Occurs when the number of bootstrap resamples is below 2 (a sample
    /// standard deviation needs two values) or above the supported maximum.
    #[error("bootstrap resample count {resamples} is out of range: must be in {min}..={max}")]
    InvalidResamples {
        /// The requested number of resamples.
        resamples: usize,
        /// Smallest allowed value.
        min: usize,
        /// Largest allowed value.
        max: usize,
    },
    /// Occurs when a G-function coefficient `a_i` is negative, NaN or
    /// infinite.
    #[error(
        "G-function coefficient a[{index}] = {value} is out of range: must be finite and >= 0"
    )]
    InvalidCoefficient {
        /// Zero-based index of the coefficient.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Occurs when second-order indices are requested from a design that was
    /// sampled without the `BA` blocks (`second_order == false`).
    #[error("second-order indices requested, but the design was sampled with second_order = false; resample with second_order = true")]
    SecondOrderUnavailable,
}
