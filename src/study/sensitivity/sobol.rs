//! Sobol' index estimation from the outputs of a Saltelli design.
//!
//! Follows `SALib.analyze.sobol.analyze` (SALib 1.6.0) exactly for the point
//! estimates:
//!
//! 1. Outputs are standardised over **all** design rows,
//!    `y ← (y − ȳ) / σ_y` with the population standard deviation
//!    (`Y = (Y - Y.mean()) / Y.std()`).
//! 2. `f_A`, `f_B`, `f_ABi`, `f_BAi` are the outputs of the `A`, `B`, `AB_i`,
//!    `BA_i` rows, and `V = Var[f_A ∪ f_B]` is the population variance over
//!    the `2N` `A` and `B` outputs (`np.r_[A, B].var()`).
//! 3. First order (Saltelli et al. 2010, eq. (b) of table 2):
//!    `S_i = mean(f_B · (f_ABi − f_A)) / V`.
//! 4. Total order (Jansen 1999; Saltelli et al. 2010, eq. (f)):
//!    `ST_i = ½ · mean((f_A − f_ABi)²) / V`.
//! 5. Second order (Saltelli 2002, eq. (12)), for `i < j`:
//!    `S_ij = mean(f_BAi · f_ABj − f_A · f_B) / V − S_i − S_j`.
//! 6. An estimate whose `V ≤ ε` (machine epsilon) is 0, as in SALib.
//!
//! Confidence intervals are bootstrap half-widths
//! `z_{(1+c)/2} · sd_{ddof=1}(resampled estimates)` where each of the
//! `resamples` bootstrap replicates draws `N` base-point indices with
//! replacement (the same indices for every index of a replicate, as SALib
//! does), and `z` is the standard-normal quantile ([`norm_ppf`]). The
//! replicates use [`rand_chacha::ChaCha8Rng`] seeded with
//! [`AnalyzeOptions::seed`], so they are deterministic and platform
//! independent (but do not reproduce NumPy's random numbers; only the point
//! estimates match SALib exactly). As in SALib, the S1/ST half-widths are 0
//! when every resampled `A`/`B` output is identical.
//!
//! Differences from SALib: SALib's default `num_resamples` is 100, ours is
//! 1000; a second-order design may be analysed with `second_order = false`
//! (the `BA` rows are then skipped, SALib would misread the layout); invalid
//! input is a typed error instead of NaN or an exception.

use super::saltelli::Design;
use super::SobolError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Largest accepted number of bootstrap resamples.
pub const MAX_RESAMPLES: usize = 1_000_000;

/// Total-order threshold below which [`diagnostics`] calls a parameter
/// negligible: `ST + ST_conf < NEGLIGIBLE_TOTAL_ORDER`.
pub const NEGLIGIBLE_TOTAL_ORDER: f64 = 0.01;

/// Options of [`analyze`] (SALib's `calc_second_order`, `num_resamples`,
/// `conf_level`, `seed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeOptions {
    /// Estimate second-order indices (needs a design sampled with
    /// `second_order = true`). Default `true`, as SALib.
    pub second_order: bool,
    /// Number of bootstrap resamples, in `2..=1_000_000`. Default 1000.
    pub resamples: usize,
    /// Confidence level of the intervals, in the open interval `(0, 1)`.
    /// Default 0.95.
    pub conf_level: f64,
    /// Seed of the bootstrap random number generator. Default 0.
    pub seed: u64,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        Self {
            second_order: true,
            resamples: 1000,
            conf_level: 0.95,
            seed: 0,
        }
    }
}

/// Estimated Sobol' indices with bootstrap confidence half-widths.
///
/// Second-order indices are stored as the strict upper triangle, row by row:
/// `s2[i][j - i - 1]` is `S_ij` for `i < j`, so row `i` has `D − i − 1`
/// entries (the last row is empty). This keeps the JSON free of NaN (SALib
/// uses a `D × D` matrix with NaN outside the upper triangle); use
/// [`SobolIndices::s2_pair`] for symmetric `(i, j)` access.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SobolIndices {
    /// First-order indices `S_i`.
    pub s1: Vec<f64>,
    /// Half-widths of the confidence intervals of `s1`.
    pub s1_conf: Vec<f64>,
    /// Total-order indices `ST_i`.
    pub st: Vec<f64>,
    /// Half-widths of the confidence intervals of `st`.
    pub st_conf: Vec<f64>,
    /// Second-order indices (upper triangle, see type docs), if requested.
    pub s2: Option<Vec<Vec<f64>>>,
    /// Half-widths of the confidence intervals of `s2`, same layout.
    pub s2_conf: Option<Vec<Vec<f64>>>,
}

impl SobolIndices {
    /// Number of parameters.
    pub fn dimension(&self) -> usize {
        self.s1.len()
    }

    /// `(S_ij, half-width)` for `i ≠ j` in either order; `None` when `i == j`,
    /// an index is out of range, or second order was not computed.
    pub fn s2_pair(&self, i: usize, j: usize) -> Option<(f64, f64)> {
        let (i, j) = if i < j { (i, j) } else { (j, i) };
        if i == j || j >= self.dimension() {
            return None;
        }
        let s2 = self.s2.as_ref()?.get(i)?.get(j - i - 1)?;
        let c = self.s2_conf.as_ref()?.get(i)?.get(j - i - 1)?;
        Some((*s2, *c))
    }
}

/// Standard-normal quantile function `Φ⁻¹(p)` (Wichura 1988, algorithm
/// AS 241 "PPND16", relative accuracy about 1e-16).
///
/// Returns `-∞`/`+∞` for `p = 0`/`1` and NaN outside `[0, 1]` or for NaN.
// The coefficients are kept with all the digits published in AS 241.
#[allow(clippy::excessive_precision)]
pub fn norm_ppf(p: f64) -> f64 {
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    fn horner(c: &[f64; 8], x: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
    }
    const A: [f64; 8] = [
        3.387_132_872_796_366_608,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_9,
        5.769_497_221_460_691_405_5,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_7e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_4e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_4,
        6.897_673_349_851_000_045_5e-1,
        1.481_039_764_274_800_745_9e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_2,
        5.463_784_911_164_114_369_9,
        1.784_826_539_917_291_335_8,
        2.965_605_718_285_048_912_3e-1,
        2.653_218_952_657_612_309_3e-2,
        1.242_660_947_388_078_438_6e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_9e-1,
        1.369_298_809_227_358_053_1e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591e-4,
        1.846_318_317_510_054_681_8e-5,
        1.421_511_758_316_445_888_7e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * horner(&A, r) / horner(&B, r);
    }
    let r = if q < 0.0 { p } else { 1.0 - p };
    let r = (-r.ln()).sqrt();
    let v = if r <= 5.0 {
        let r = r - 1.6;
        horner(&C, r) / horner(&D, r)
    } else {
        let r = r - 5.0;
        horner(&E, r) / horner(&F, r)
    };
    if q < 0.0 {
        -v
    } else {
        v
    }
}

/// Standardised outputs split into Saltelli blocks (column-major `ab`/`ba`).
struct Blocks {
    n: usize,
    d: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    ab: Vec<Vec<f64>>,
    ba: Option<Vec<Vec<f64>>>,
}

/// Index estimates of one (re)sample; `s2` is the flat upper triangle.
struct Estimates {
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
}

fn mean(xs: impl Iterator<Item = f64>, n: usize) -> f64 {
    xs.sum::<f64>() / n as f64
}

/// Estimates over base points `idx` (with repetition for the bootstrap).
fn estimate(blk: &Blocks, idx: &[usize], second_order: bool) -> Estimates {
    let n = idx.len();
    let (a, b) = (&blk.a, &blk.b);
    // Population variance over r_[A[idx], B[idx]] (two-pass, as NumPy).
    let m = mean(
        idx.iter().map(|&k| a[k]).chain(idx.iter().map(|&k| b[k])),
        2 * n,
    );
    let var = mean(
        idx.iter()
            .map(|&k| a[k])
            .chain(idx.iter().map(|&k| b[k]))
            .map(|y| (y - m) * (y - m)),
        2 * n,
    );
    let ok = var > f64::EPSILON;
    let div = |num: f64| if ok { num / var } else { 0.0 };
    let s1: Vec<f64> = (0..blk.d)
        .map(|j| {
            let abj = &blk.ab[j];
            div(mean(idx.iter().map(|&k| b[k] * (abj[k] - a[k])), n))
        })
        .collect();
    let st: Vec<f64> = (0..blk.d)
        .map(|j| {
            let abj = &blk.ab[j];
            div(0.5 * mean(idx.iter().map(|&k| (a[k] - abj[k]).powi(2)), n))
        })
        .collect();
    let mut s2 = Vec::new();
    if second_order {
        if let Some(ba) = &blk.ba {
            for j in 0..blk.d {
                for l in (j + 1)..blk.d {
                    let (baj, abl) = (&ba[j], &blk.ab[l]);
                    let vjl = div(mean(idx.iter().map(|&k| baj[k] * abl[k] - a[k] * b[k]), n));
                    s2.push(vjl - s1[j] - s1[l]);
                }
            }
        }
    }
    Estimates { s1, st, s2 }
}

/// Sample standard deviation (`ddof = 1`), two-pass.
fn std_ddof1(xs: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Flat upper-triangle vector → ragged rows (`row i` has `D − i − 1` values).
fn upper_rows(flat: &[f64], d: usize) -> Vec<Vec<f64>> {
    let mut rows = Vec::with_capacity(d);
    let mut pos = 0;
    for i in 0..d {
        let len = d - i - 1;
        rows.push(flat[pos..pos + len].to_vec());
        pos += len;
    }
    rows
}

/// Sobol' indices from the model `outputs` of a Saltelli `design` (one output
/// per design row, in row order), like `SALib.analyze.sobol.analyze(problem,
/// Y, calc_second_order, num_resamples, conf_level, seed)`; see the module
/// docs for the estimators.
///
/// # Errors
/// * [`SobolError::InvalidConfLevel`] — `conf_level` not in `(0, 1)`;
/// * [`SobolError::InvalidResamples`] — `resamples` not in `2..=1_000_000`;
/// * [`SobolError::SecondOrderUnavailable`] — second order requested from a
///   first-order design;
/// * [`SobolError::InvalidDimension`], [`SobolError::InvalidBaseSamples`],
///   [`SobolError::InconsistentDesign`] — malformed design;
/// * [`SobolError::OutputLengthMismatch`] — `outputs.len()` ≠ design rows;
/// * [`SobolError::NonFiniteOutput`] — a NaN/infinite output;
/// * [`SobolError::OutputOverflow`] — outputs so large the variance overflows;
/// * [`SobolError::ZeroVariance`] — all outputs equal.
pub fn analyze(
    design: &Design,
    outputs: &[f64],
    options: &AnalyzeOptions,
) -> Result<SobolIndices, SobolError> {
    let c = options.conf_level;
    if !(c > 0.0 && c < 1.0) {
        return Err(SobolError::InvalidConfLevel { conf_level: c });
    }
    if options.resamples < 2 || options.resamples > MAX_RESAMPLES {
        return Err(SobolError::InvalidResamples {
            resamples: options.resamples,
            min: 2,
            max: MAX_RESAMPLES,
        });
    }
    if options.second_order && !design.second_order {
        return Err(SobolError::SecondOrderUnavailable);
    }
    design.validate()?;
    let rows = design.expected_rows();
    if outputs.len() != rows {
        return Err(SobolError::OutputLengthMismatch {
            expected: rows,
            actual: outputs.len(),
        });
    }
    if let Some((index, &value)) = outputs.iter().enumerate().find(|(_, y)| !y.is_finite()) {
        return Err(SobolError::NonFiniteOutput { index, value });
    }

    // Standardise over all rows (SALib: Y = (Y - Y.mean()) / Y.std()).
    let total = outputs.len() as f64;
    let y_mean = outputs.iter().sum::<f64>() / total;
    let y_var = outputs.iter().map(|y| (y - y_mean).powi(2)).sum::<f64>() / total;
    if !y_mean.is_finite() || !y_var.is_finite() {
        let max_abs = outputs.iter().fold(0.0_f64, |m, y| m.max(y.abs()));
        return Err(SobolError::OutputOverflow { max_abs });
    }
    if y_var <= 0.0 {
        return Err(SobolError::ZeroVariance {
            variance: y_var,
            value: outputs[0],
        });
    }
    let y_std = y_var.sqrt();
    let y: Vec<f64> = outputs.iter().map(|v| (v - y_mean) / y_std).collect();

    // Split into blocks.
    let (n, d) = (design.base_samples, design.dimension);
    let step = design.rows_per_base_sample();
    let a: Vec<f64> = (0..n).map(|k| y[k * step]).collect();
    let b: Vec<f64> = (0..n).map(|k| y[k * step + step - 1]).collect();
    let ab: Vec<Vec<f64>> = (0..d)
        .map(|j| (0..n).map(|k| y[k * step + 1 + j]).collect())
        .collect();
    let ba = design.second_order.then(|| {
        (0..d)
            .map(|j| (0..n).map(|k| y[k * step + 1 + d + j]).collect())
            .collect::<Vec<Vec<f64>>>()
    });
    let blk = Blocks { n, d, a, b, ab, ba };
    let second_order = options.second_order;

    // Point estimates.
    let identity: Vec<usize> = (0..n).collect();
    let point = estimate(&blk, &identity, second_order);

    // Bootstrap.
    let r = options.resamples;
    let n_pairs = point.s2.len();
    let mut s1_bs = vec![Vec::with_capacity(r); d];
    let mut st_bs = vec![Vec::with_capacity(r); d];
    let mut s2_bs = vec![Vec::with_capacity(r); n_pairs];
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut idx = vec![0usize; n];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..r {
        for k in idx.iter_mut() {
            *k = rng.gen_range(0..blk.n);
        }
        for &k in &idx {
            for v in [blk.a[k], blk.b[k]] {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        let e = estimate(&blk, &idx, second_order);
        for j in 0..d {
            s1_bs[j].push(e.s1[j]);
            st_bs[j].push(e.st[j]);
        }
        for (p, v) in e.s2.iter().enumerate() {
            s2_bs[p].push(*v);
        }
    }
    let z = norm_ppf(0.5 + c / 2.0);
    // SALib: S1/ST half-widths are 0 when np.ptp(r_[A[r], B[r]]) == 0.
    let spread = hi - lo != 0.0;
    let half = |xs: &Vec<f64>| z * std_ddof1(xs);
    let s1_conf = s1_bs
        .iter()
        .map(|xs| if spread { half(xs) } else { 0.0 })
        .collect();
    let st_conf = st_bs
        .iter()
        .map(|xs| if spread { half(xs) } else { 0.0 })
        .collect();
    let (s2, s2_conf) = if second_order {
        let conf: Vec<f64> = s2_bs.iter().map(half).collect();
        (Some(upper_rows(&point.s2, d)), Some(upper_rows(&conf, d)))
    } else {
        (None, None)
    };
    Ok(SobolIndices {
        s1: point.s1,
        s1_conf,
        st: point.st,
        st_conf,
        s2,
        s2_conf,
    })
}

/// Recommended minimum number of base samples for `dimension` parameters:
/// `max(512, 64·D)` rounded up to a power of two.
///
/// Rationale: the Saltelli/Jansen estimators converge like `O(N^-1/2)`, and
/// Saltelli et al. (2008, *Global Sensitivity Analysis: The Primer*, §4.6)
/// suggest `N` of 500–1000 for a few parameters; with 512 points the
/// bootstrap half-widths of typical indices are a few hundredths. The
/// `64·D` term keeps the total budget `N·(D+2)` growing faster than linearly
/// in `D`, since with more parameters the individual indices get smaller
/// while their absolute error does not.
pub fn recommended_base_samples(dimension: usize) -> usize {
    512usize
        .max(64usize.saturating_mul(dimension))
        .checked_next_power_of_two()
        .unwrap_or(usize::MAX)
}

/// Human-readable warnings about `indices` (beyond what SALib reports).
///
/// * an `S1` or `ST` estimate whose confidence interval
///   `[est − conf, est + conf]` covers zero (not distinguishable from zero),
///   reported only for parameters that are not negligible (for those it is
///   expected and they are summarised instead);
/// * an `S1`, `ST` or `S2` estimate that is negative beyond its interval
///   (estimator error: too few samples). `S2` intervals covering zero are
///   not reported, as most interactions are near zero in practice;
/// * `base_samples` below [`recommended_base_samples`], or not a power of two;
/// * one summary line listing the negligible parameters, those with
///   `ST + ST_conf <` [`NEGLIGIBLE_TOTAL_ORDER`] (0.01), which can be fixed at
///   nominal values (Sobol' et al. 2007);
/// * a non-finite half-width, and `names` of the wrong length (parameters
///   without a name are called `x<i+1>`).
pub fn diagnostics(indices: &SobolIndices, names: &[String], base_samples: usize) -> Vec<String> {
    let d = indices.dimension();
    let mut out = Vec::new();
    if names.len() != d {
        out.push(format!(
            "{} parameter names given for {} parameters; unnamed parameters are called x1, x2, ...",
            names.len(),
            d
        ));
    }
    let name = |i: usize| {
        names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("x{}", i + 1))
    };
    let rec = recommended_base_samples(d);
    if base_samples < rec {
        out.push(format!(
            "N = {base_samples} base samples is below the recommended {rec} for {d} parameters \
             (max(512, 64·D), next power of two); indices may be inaccurate"
        ));
    }
    if let Some(w) = super::saltelli::check_base_samples(base_samples) {
        out.push(w);
    }
    let negligible: Vec<usize> = (0..d)
        .filter(|&i| {
            let (st, c) = (
                indices.st[i],
                indices.st_conf.get(i).copied().unwrap_or(0.0),
            );
            st + c < NEGLIGIBLE_TOTAL_ORDER
        })
        .collect();
    let check = |label: String, est: f64, conf: f64, out: &mut Vec<String>| {
        if !conf.is_finite() {
            out.push(format!("{label}: confidence half-width is {conf}"));
        } else if est - conf <= 0.0 && est + conf >= 0.0 {
            out.push(format!(
                "{label} = {est:.4} ± {conf:.4}: confidence interval covers zero"
            ));
        } else if est + conf < 0.0 {
            out.push(format!(
                "{label} = {est:.4} ± {conf:.4} is significantly negative: increase N"
            ));
        }
    };
    for i in (0..d).filter(|i| !negligible.contains(i)) {
        let c1 = indices.s1_conf.get(i).copied().unwrap_or(0.0);
        let ct = indices.st_conf.get(i).copied().unwrap_or(0.0);
        check(format!("S1[{}]", name(i)), indices.s1[i], c1, &mut out);
        check(format!("ST[{}]", name(i)), indices.st[i], ct, &mut out);
    }
    if let (Some(s2), Some(s2c)) = (&indices.s2, &indices.s2_conf) {
        for (i, (row, crow)) in s2.iter().zip(s2c).enumerate() {
            for (off, (&e, &c)) in row.iter().zip(crow).enumerate() {
                let j = i + 1 + off;
                if negligible.contains(&i) || negligible.contains(&j) {
                    continue;
                }
                if e + c < 0.0 {
                    out.push(format!(
                        "S2[{}, {}] = {e:.4} ± {c:.4} is significantly negative: increase N",
                        name(i),
                        name(j)
                    ));
                }
            }
        }
    }
    if !negligible.is_empty() {
        let list: Vec<String> = negligible.iter().map(|&i| name(i)).collect();
        out.push(format!(
            "negligible parameters (ST + conf < {NEGLIGIBLE_TOTAL_ORDER}): {}",
            list.join(", ")
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::saltelli::{sample, Scramble};
    use super::super::testfunctions::{GFunction, Ishigami};
    use super::*;
    use proptest::prelude::*;
    use serde_json::Value;

    const SALIB_JSON: &str = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/salib_sobol.json"
    ));

    fn vec_f64(v: &Value) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    }

    fn max_dev(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn matches_salib_point_estimates() {
        let golden: Value = serde_json::from_str(SALIB_JSON).unwrap();
        let mut worst = 0.0_f64;
        for case in golden["cases"].as_array().unwrap() {
            let d = case["dimension"].as_u64().unwrap() as usize;
            let n = case["base_samples"].as_u64().unwrap() as usize;
            let so = case["second_order"].as_bool().unwrap();
            let y = vec_f64(&case["outputs"]);
            let design = sample(d, n, so, Scramble::None).unwrap();
            let opts = AnalyzeOptions {
                second_order: so,
                resamples: 1000,
                ..AnalyzeOptions::default()
            };
            let si = analyze(&design, &y, &opts).unwrap();
            worst = worst.max(max_dev(&si.s1, &vec_f64(&case["S1"])));
            worst = worst.max(max_dev(&si.st, &vec_f64(&case["ST"])));
            if so {
                let s2 = si.s2.as_ref().unwrap();
                for (row, g) in s2.iter().zip(case["S2"].as_array().unwrap()) {
                    worst = worst.max(max_dev(row, &vec_f64(g)));
                }
            }
            assert!(worst < 1e-10, "{}: deviation {worst:e}", case["name"]);
            // Bootstrap half-widths use another RNG: same magnitude only.
            for (ours, theirs) in si.s1_conf.iter().chain(&si.st_conf).zip(
                vec_f64(&case["S1_conf"])
                    .iter()
                    .chain(&vec_f64(&case["ST_conf"])),
            ) {
                assert!(
                    *ours > 0.6 * theirs && *ours < 1.6 * theirs,
                    "{}: conf {ours} vs SALib {theirs}",
                    case["name"]
                );
            }
        }
        println!("max deviation from SALib: {worst:e}");
    }

    #[test]
    fn rust_ishigami_outputs_match_salib_outputs() {
        let golden: Value = serde_json::from_str(SALIB_JSON).unwrap();
        let case = &golden["cases"][0];
        let ish = Ishigami::default();
        let design = sample(3, 256, true, Scramble::None).unwrap();
        let ours: Vec<f64> = design.points.iter().map(|p| ish.evaluate_unit(p)).collect();
        let theirs = vec_f64(&case["outputs"]);
        assert!(max_dev(&ours, &theirs) < 1e-12);
    }

    fn check_against_exact(
        si: &SobolIndices,
        s1: &[f64],
        st: &[f64],
        s2: &dyn Fn(usize, usize) -> f64,
        tol: f64,
    ) -> f64 {
        let mut worst = 0.0_f64;
        for i in 0..s1.len() {
            worst = worst
                .max((si.s1[i] - s1[i]).abs())
                .max((si.st[i] - st[i]).abs());
            assert!(
                (si.s1[i] - s1[i]).abs() < tol,
                "S1[{i}] {} vs {}",
                si.s1[i],
                s1[i]
            );
            assert!(
                (si.st[i] - st[i]).abs() < tol,
                "ST[{i}] {} vs {}",
                si.st[i],
                st[i]
            );
            for j in (i + 1)..s1.len() {
                let (e, _) = si.s2_pair(i, j).unwrap();
                assert!(
                    (e - s2(i, j)).abs() < tol,
                    "S2[{i},{j}] {e} vs {}",
                    s2(i, j)
                );
                worst = worst.max((e - s2(i, j)).abs());
            }
        }
        worst
    }

    #[test]
    fn ishigami_converges_to_exact_at_n8192() {
        let ish = Ishigami::default();
        let design = sample(3, 8192, true, Scramble::None).unwrap();
        let y: Vec<f64> = design.points.iter().map(|p| ish.evaluate_unit(p)).collect();
        let opts = AnalyzeOptions {
            resamples: 100,
            ..AnalyzeOptions::default()
        };
        let si = analyze(&design, &y, &opts).unwrap();
        let (s1, st) = (ish.first_order(), ish.total_order());
        let worst = check_against_exact(&si, &s1, &st, &|i, j| ish.second_order(i, j), 0.01);
        println!("Ishigami N=8192 max |error| = {worst:e}");
    }

    #[test]
    fn gfunction_converges_to_exact_at_n8192() {
        let g = GFunction::new(vec![0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]).unwrap();
        for scramble in [Scramble::None, Scramble::Seeded(11)] {
            let design = sample(8, 8192, true, scramble).unwrap();
            let y: Vec<f64> = design.points.iter().map(|p| g.evaluate(p)).collect();
            let opts = AnalyzeOptions {
                resamples: 50,
                ..AnalyzeOptions::default()
            };
            let si = analyze(&design, &y, &opts).unwrap();
            let (s1, st) = (g.first_order(), g.total_order());
            let worst = check_against_exact(&si, &s1, &st, &|i, j| g.second_order(i, j), 0.01);
            println!("G-function N=8192 {scramble:?} max |error| = {worst:e}");
        }
    }

    #[test]
    fn bootstrap_is_deterministic_and_seed_dependent() {
        let ish = Ishigami::default();
        let design = sample(3, 128, true, Scramble::Seeded(5)).unwrap();
        let y: Vec<f64> = design.points.iter().map(|p| ish.evaluate_unit(p)).collect();
        let o1 = AnalyzeOptions {
            resamples: 200,
            seed: 9,
            ..AnalyzeOptions::default()
        };
        let a = analyze(&design, &y, &o1).unwrap();
        let b = analyze(&design, &y, &o1).unwrap();
        assert_eq!(a, b);
        let c = analyze(&design, &y, &AnalyzeOptions { seed: 10, ..o1 }).unwrap();
        assert_eq!(a.s1, c.s1);
        assert_ne!(a.s1_conf, c.s1_conf);
        // Round-trips through JSON (no NaN anywhere).
        let json = serde_json::to_string(&a).unwrap();
        assert!(!json.contains("null"), "{json}");
        let back: SobolIndices = serde_json::from_str(&json).unwrap();
        // serde_json's default float parser may be off by one ulp.
        let flat = |s: &SobolIndices| -> Vec<f64> {
            let mut v = [&s.s1, &s.s1_conf, &s.st, &s.st_conf]
                .map(|x| x.to_vec())
                .concat();
            for m in [&s.s2, &s.s2_conf].into_iter().flatten() {
                v.extend(m.iter().flatten());
            }
            v
        };
        let (fa, fb) = (flat(&a), flat(&back));
        assert_eq!(fa.len(), fb.len());
        for (x, y) in fa.iter().zip(&fb) {
            assert!((x - y).abs() <= 1e-15 * x.abs().max(1.0), "{x} vs {y}");
        }
    }

    #[test]
    fn first_order_only_from_second_order_design() {
        let ish = Ishigami::default();
        let so = sample(3, 256, true, Scramble::None).unwrap();
        let y: Vec<f64> = so.points.iter().map(|p| ish.evaluate_unit(p)).collect();
        let opts = AnalyzeOptions {
            second_order: false,
            resamples: 10,
            ..AnalyzeOptions::default()
        };
        let si = analyze(&so, &y, &opts).unwrap();
        assert!(si.s2.is_none() && si.s2_conf.is_none());
        let full = analyze(
            &so,
            &y,
            &AnalyzeOptions {
                second_order: true,
                ..opts
            },
        )
        .unwrap();
        assert_eq!(si.s1, full.s1);
        assert_eq!(si.st, full.st);
    }

    #[test]
    fn norm_ppf_matches_scipy() {
        // scipy.stats.norm.ppf (SciPy 1.17.1), printed with repr.
        let cases = [
            (0.975, 1.959963984540054),
            (0.995, 2.5758293035489004),
            (0.95, 1.6448536269514722),
            (0.5, 0.0),
            (0.6, 0.2533471031357997),
            (0.1, -1.2815515655446004),
            (1e-10, -6.361340902404056),
            (1e-300, -37.0470962993612),
            (0.999999, 4.753424308817087),
            (0.02, -2.053748910631823),
            (0.93, 1.475791028179171),
            (0.999999999999, 7.0344869100478356),
        ];
        for (p, z) in cases {
            let got = norm_ppf(p);
            let err = (got - z).abs() / z.abs().max(1.0);
            assert!(err < 1e-12, "ppf({p}) = {got}, scipy {z}, rel err {err:e}");
        }
        assert!(norm_ppf(-0.1).is_nan());
        assert!(norm_ppf(f64::NAN).is_nan());
        assert_eq!(norm_ppf(0.0), f64::NEG_INFINITY);
        assert_eq!(norm_ppf(1.0), f64::INFINITY);
    }

    #[test]
    fn error_cases() {
        let design = sample(2, 4, false, Scramble::None).unwrap();
        let rows = design.points.len();
        let y: Vec<f64> = (0..rows).map(|i| i as f64).collect();
        let fo = AnalyzeOptions {
            second_order: false,
            resamples: 10,
            ..AnalyzeOptions::default()
        };
        assert!(matches!(
            analyze(&design, &y[1..], &fo),
            Err(SobolError::OutputLengthMismatch {
                expected: 16,
                actual: 15
            })
        ));
        let mut bad = y.clone();
        bad[5] = f64::NAN;
        assert!(matches!(
            analyze(&design, &bad, &fo),
            Err(SobolError::NonFiniteOutput { index: 5, .. })
        ));
        bad[5] = f64::INFINITY;
        let msg = analyze(&design, &bad, &fo).unwrap_err().to_string();
        assert!(msg.contains("row 5") && msg.contains("inf"), "{msg}");
        assert!(matches!(
            analyze(&design, &vec![3.0; rows], &fo),
            Err(SobolError::ZeroVariance { .. })
        ));
        let mut huge = y.clone();
        huge[0] = 1e300;
        huge[1] = -1e300;
        assert!(matches!(
            analyze(&design, &huge, &fo),
            Err(SobolError::OutputOverflow { .. })
        ));
        for c in [0.0, 1.0, -0.5, f64::NAN] {
            let err = analyze(
                &design,
                &y,
                &AnalyzeOptions {
                    conf_level: c,
                    ..fo
                },
            )
            .unwrap_err();
            assert!(matches!(err, SobolError::InvalidConfLevel { .. }));
            assert!(err.to_string().contains("(0, 1)"));
        }
        for r in [0, 1, MAX_RESAMPLES + 1] {
            assert!(matches!(
                analyze(&design, &y, &AnalyzeOptions { resamples: r, ..fo }),
                Err(SobolError::InvalidResamples { .. })
            ));
        }
        assert!(matches!(
            analyze(
                &design,
                &y,
                &AnalyzeOptions {
                    second_order: true,
                    ..fo
                }
            ),
            Err(SobolError::SecondOrderUnavailable)
        ));
        let mut broken = design.clone();
        broken.points.truncate(3);
        assert!(matches!(
            analyze(&broken, &y, &fo),
            Err(SobolError::InconsistentDesign { .. })
        ));
    }

    #[test]
    fn constant_a_b_blocks_give_zero_like_salib() {
        // Outputs vary only on AB rows: A/B variance is 0 → indices 0.
        let design = sample(2, 8, false, Scramble::None).unwrap();
        let y: Vec<f64> = (0..design.points.len())
            .map(|r| if r % 4 == 1 { r as f64 } else { 1.0 })
            .collect();
        let fo = AnalyzeOptions {
            second_order: false,
            resamples: 10,
            ..AnalyzeOptions::default()
        };
        let si = analyze(&design, &y, &fo).unwrap();
        assert!(si.s1.iter().chain(&si.st).all(|&v| v == 0.0));
        assert!(si.s1_conf.iter().chain(&si.st_conf).all(|&v| v == 0.0));
    }

    #[test]
    fn diagnostics_flags() {
        let g = GFunction::new(vec![0.0, 1.0, 99.0]).unwrap();
        let design = sample(3, 256, true, Scramble::None).unwrap();
        let y: Vec<f64> = design.points.iter().map(|p| g.evaluate(p)).collect();
        let si = analyze(&design, &y, &AnalyzeOptions::default()).unwrap();
        let names: Vec<String> = ["k", "m", "c"].iter().map(|s| s.to_string()).collect();
        let w = diagnostics(&si, &names, 256);
        assert!(
            w.iter().any(|s| s.contains("below the recommended 512")),
            "{w:?}"
        );
        assert!(
            w.iter()
                .any(|s| s.starts_with("negligible parameters") && s.ends_with(": c")),
            "{w:?}"
        );
        assert!(!w.iter().any(|s| s.contains("ST[k]")), "{w:?}");
        let w = diagnostics(&si, &names[..2], 1000);
        assert!(w.iter().any(|s| s.contains("2 parameter names")), "{w:?}");
        assert!(w.iter().any(|s| s.contains("power of 2")), "{w:?}");
        assert!(w.iter().any(|s| s.ends_with(": x3")), "{w:?}");
        assert_eq!(recommended_base_samples(3), 512);
        assert_eq!(recommended_base_samples(13), 1024);
        assert_eq!(recommended_base_samples(20), 2048);
        // A CI covering zero for a non-negligible parameter is flagged.
        let fake = SobolIndices {
            s1: vec![0.01, 0.5],
            s1_conf: vec![0.05, 0.05],
            st: vec![0.3, 0.6],
            st_conf: vec![0.05, 0.05],
            s2: None,
            s2_conf: None,
        };
        let w = diagnostics(&fake, &["a".into(), "b".into()], 4096);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("S1[a]") && w[0].contains("covers zero"));
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// For an additive linear model every variance is first order, so
        /// the first-order indices sum to 1 (and S1 ≈ ST).
        #[test]
        fn additive_linear_first_order_sums_to_one(
            coeffs in prop::collection::vec(-10.0f64..10.0, 1..6),
            offset in -100.0f64..100.0,
            seed in any::<u64>(),
        ) {
            prop_assume!(coeffs.iter().any(|c| c.abs() > 0.5));
            let d = coeffs.len();
            let design = sample(d, 1024, false, Scramble::Seeded(seed)).unwrap();
            let y: Vec<f64> = design.points.iter()
                .map(|p| offset + p.iter().zip(&coeffs).map(|(x, c)| c * x).sum::<f64>())
                .collect();
            let opts = AnalyzeOptions { second_order: false, resamples: 10, seed, ..AnalyzeOptions::default() };
            let si = analyze(&design, &y, &opts).unwrap();
            let sum: f64 = si.s1.iter().sum();
            prop_assert!((sum - 1.0).abs() < 0.02, "sum S1 = {}", sum);
            let exact_total: f64 = coeffs.iter().map(|c| c * c).sum();
            for (i, c) in coeffs.iter().enumerate() {
                let exact = c * c / exact_total;
                prop_assert!((si.s1[i] - exact).abs() < 0.02, "S1[{}] {} vs {}", i, si.s1[i], exact);
                prop_assert!((si.st[i] - exact).abs() < 0.02, "ST[{}] {} vs {}", i, si.st[i], exact);
            }
        }
    }
}
