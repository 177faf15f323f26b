//! Analytic test functions with closed-form Sobol' indices.
//!
//! Used to validate the sampler and estimators; both are standard benchmarks
//! (see Saltelli et al. 2010, §4).
//!
//! * [`Ishigami`] (Ishigami & Homma 1990): three inputs on `[−π, π]`,
//!   `f(x) = sin x₁ + a sin² x₂ + b x₃⁴ sin x₁`.
//! * [`GFunction`] (Sobol' G-function; Saltelli & Sobol' 1995):
//!   `D` inputs on `[0, 1]`, `g(x) = Π_i (|4x_i − 2| + a_i) / (1 + a_i)`.
//!
//! Evaluation takes a slice so that design rows can be passed directly; a
//! slice of the wrong length yields NaN (which [`super::analyze`] rejects
//! with [`super::SobolError::NonFiniteOutput`]) rather than a panic.

use super::SobolError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The Ishigami function `f(x) = sin x₁ + a sin² x₂ + b x₃⁴ sin x₁` with
/// `x_i ~ U(−π, π)`.
///
/// Closed-form variances (Ishigami & Homma 1990; Sobol' & Levitan 1999):
///
/// ```text
/// V   = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2
/// V₁  = ½ (1 + bπ⁴/5)²,   V₂ = a²/8,   V₃ = 0
/// V₁₃ = b²π⁸ (1/18 − 1/50) = 8 b²π⁸ / 225,   V₁₂ = V₂₃ = 0
/// S_i = V_i / V,   ST₁ = (V₁ + V₁₃)/V,   ST₂ = V₂/V,   ST₃ = V₁₃/V
/// ```
///
/// For `a = 7, b = 0.1`: `S = [0.31391, 0.44241, 0]`,
/// `ST = [0.55759, 0.44241, 0.24368]`, `S₁₃ = 0.24368`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ishigami {
    /// Coefficient of `sin² x₂` (7 in the usual benchmark).
    pub a: f64,
    /// Coefficient of `x₃⁴ sin x₁` (0.1 in the usual benchmark).
    pub b: f64,
}

impl Default for Ishigami {
    fn default() -> Self {
        Self { a: 7.0, b: 0.1 }
    }
}

impl Ishigami {
    /// Number of inputs (3).
    pub const DIMENSION: usize = 3;

    /// `f(x)` for `x ∈ [−π, π]³`; NaN when `x.len() != 3`.
    pub fn evaluate(&self, x: &[f64]) -> f64 {
        match x {
            [x1, x2, x3] => x1.sin() + self.a * x2.sin().powi(2) + self.b * x3.powi(4) * x1.sin(),
            _ => f64::NAN,
        }
    }

    /// `f` of a unit-cube point `u`, mapped as `x = u·2π + (−π)` (the same
    /// operation order as `SALib.util.scale_samples`); NaN when
    /// `u.len() != 3`.
    pub fn evaluate_unit(&self, u: &[f64]) -> f64 {
        if u.len() != Self::DIMENSION {
            return f64::NAN;
        }
        let x: Vec<f64> = u.iter().map(|&ui| ui * (2.0 * PI) + (-PI)).collect();
        self.evaluate(&x)
    }

    fn partial_variances(&self) -> (f64, f64, f64, f64) {
        let (a, b) = (self.a, self.b);
        let pi4 = PI.powi(4);
        let pi8 = PI.powi(8);
        let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi8 / 18.0 + 0.5;
        let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = 8.0 * b * b * pi8 / 225.0;
        (v, v1, v2, v13)
    }

    /// Total variance `V`.
    pub fn variance(&self) -> f64 {
        self.partial_variances().0
    }

    /// Exact first-order indices `[S₁, S₂, S₃]`.
    pub fn first_order(&self) -> Vec<f64> {
        let (v, v1, v2, _) = self.partial_variances();
        vec![v1 / v, v2 / v, 0.0]
    }

    /// Exact total-order indices `[ST₁, ST₂, ST₃]`.
    pub fn total_order(&self) -> Vec<f64> {
        let (v, v1, v2, v13) = self.partial_variances();
        vec![(v1 + v13) / v, v2 / v, v13 / v]
    }

    /// Exact second-order index `S_ij` (symmetric, zero-based; only `S₁₃` is
    /// non-zero); NaN when `i == j` or an index is ≥ 3.
    pub fn second_order(&self, i: usize, j: usize) -> f64 {
        let (v, _, _, v13) = self.partial_variances();
        match (i.min(j), i.max(j)) {
            (lo, hi) if lo == hi || hi >= Self::DIMENSION => f64::NAN,
            (0, 2) => v13 / v,
            _ => 0.0,
        }
    }
}

/// The Sobol' G-function `g(x) = Π_i (|4x_i − 2| + a_i) / (1 + a_i)` on
/// `[0, 1]^D` with coefficients `a_i ≥ 0` (small `a_i` = important input).
///
/// Closed form (Saltelli & Sobol' 1995; Saltelli et al. 2010): each factor
/// has mean 1 and variance `V_i = 1 / (3 (1 + a_i)²)`, so
///
/// ```text
/// V     = Π_i (1 + V_i) − 1
/// S_i   = V_i / V
/// S_ij  = V_i V_j / V
/// ST_i  = V_i Π_{j≠i} (1 + V_j) / V
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GFunction {
    a: Vec<f64>,
}

impl GFunction {
    /// G-function with coefficients `a`.
    ///
    /// # Errors
    /// [`SobolError::InvalidDimension`] when `a` is empty or longer than
    /// [`super::MAX_DIMENSION`]; [`SobolError::InvalidCoefficient`] when a
    /// coefficient is negative or not finite.
    pub fn new(a: Vec<f64>) -> Result<Self, SobolError> {
        if a.is_empty() || a.len() > super::MAX_DIMENSION {
            return Err(SobolError::InvalidDimension {
                dimension: a.len(),
                max: super::MAX_DIMENSION,
            });
        }
        if let Some((index, &value)) = a
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(SobolError::InvalidCoefficient { index, value });
        }
        Ok(Self { a })
    }

    /// The coefficients `a_i`.
    pub fn coefficients(&self) -> &[f64] {
        &self.a
    }

    /// Number of inputs `D`.
    pub fn dimension(&self) -> usize {
        self.a.len()
    }

    /// `g(x)` for `x ∈ [0, 1]^D`; NaN when `x.len() != D`.
    pub fn evaluate(&self, x: &[f64]) -> f64 {
        if x.len() != self.a.len() {
            return f64::NAN;
        }
        x.iter()
            .zip(&self.a)
            .map(|(&xi, &ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai))
            .product()
    }

    fn partial_variances(&self) -> Vec<f64> {
        self.a
            .iter()
            .map(|&ai| 1.0 / (3.0 * (1.0 + ai).powi(2)))
            .collect()
    }

    /// Total variance `V = Π(1 + V_i) − 1`.
    pub fn variance(&self) -> f64 {
        self.partial_variances()
            .iter()
            .map(|vi| 1.0 + vi)
            .product::<f64>()
            - 1.0
    }

    /// Exact first-order indices `S_i = V_i / V`.
    pub fn first_order(&self) -> Vec<f64> {
        let v = self.variance();
        self.partial_variances().iter().map(|vi| vi / v).collect()
    }

    /// Exact total-order indices `ST_i = V_i Π_{j≠i}(1 + V_j) / V`.
    pub fn total_order(&self) -> Vec<f64> {
        let vs = self.partial_variances();
        let v = self.variance();
        (0..vs.len())
            .map(|i| {
                let others: f64 = vs
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, vj)| 1.0 + vj)
                    .product();
                vs[i] * others / v
            })
            .collect()
    }

    /// Exact second-order index `S_ij = V_i V_j / V` (symmetric, zero-based);
    /// NaN when `i == j` or an index is out of range.
    pub fn second_order(&self, i: usize, j: usize) -> f64 {
        let d = self.a.len();
        if i == j || i >= d || j >= d {
            return f64::NAN;
        }
        let vs = self.partial_variances();
        vs[i] * vs[j] / self.variance()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn ishigami_exact_indices() {
        let f = Ishigami::default();
        let s1 = f.first_order();
        let st = f.total_order();
        for (got, want) in s1.iter().zip([0.31391, 0.44241, 0.0]) {
            assert_abs_diff_eq!(*got, want, epsilon = 5e-6);
        }
        for (got, want) in st.iter().zip([0.55759, 0.44241, 0.24368]) {
            assert_abs_diff_eq!(*got, want, epsilon = 5e-6);
        }
        assert_abs_diff_eq!(f.second_order(2, 0), st[2], epsilon = 1e-15);
        assert_eq!(f.second_order(0, 1), 0.0);
        assert!(f.second_order(1, 1).is_nan());
        // Variance decomposition is complete: ΣS_i + S₁₃ = 1.
        assert_abs_diff_eq!(
            s1.iter().sum::<f64>() + f.second_order(0, 2),
            1.0,
            epsilon = 1e-14
        );
    }

    #[test]
    fn ishigami_evaluation() {
        let f = Ishigami::default();
        assert_abs_diff_eq!(
            f.evaluate(&[PI / 2.0, PI / 2.0, 1.0]),
            1.0 + 7.0 + 0.1,
            epsilon = 1e-14
        );
        assert_abs_diff_eq!(f.evaluate_unit(&[0.5, 0.5, 0.5]), 0.0, epsilon = 1e-15);
        assert!(f.evaluate(&[1.0, 2.0]).is_nan());
        assert!(f.evaluate_unit(&[]).is_nan());
    }

    #[test]
    fn gfunction_exact_indices() {
        let g = GFunction::new(vec![0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]).unwrap();
        let vs: Vec<f64> = [0.0_f64, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]
            .iter()
            .map(|a| 1.0 / (3.0 * (1.0 + a) * (1.0 + a)))
            .collect();
        let v = vs.iter().map(|x| 1.0 + x).product::<f64>() - 1.0;
        assert_abs_diff_eq!(g.variance(), v, epsilon = 1e-15);
        let s1 = g.first_order();
        let st = g.total_order();
        // Known values for this classic coefficient set.
        assert_abs_diff_eq!(s1[0], 0.7162, epsilon = 1e-4);
        assert_abs_diff_eq!(s1[1], 0.1790, epsilon = 1e-4);
        assert_abs_diff_eq!(s1[2], 0.0237, epsilon = 1e-4);
        assert_abs_diff_eq!(s1[3], 0.0072, epsilon = 1e-4);
        assert_abs_diff_eq!(st[0], 0.7871, epsilon = 1e-4);
        assert_abs_diff_eq!(st[1], 0.2422, epsilon = 1e-4);
        // All terms of the ANOVA expansion: Π(1 + V_i) − 1 = V, so the sum of
        // first- and second-order indices is below 1 and ST ≥ S1.
        let s2_sum: f64 = (0..8)
            .flat_map(|i| ((i + 1)..8).map(move |j| (i, j)))
            .map(|(i, j)| g.second_order(i, j))
            .sum();
        assert!(s1.iter().sum::<f64>() + s2_sum < 1.0);
        assert!(s1.iter().zip(&st).all(|(a, b)| b >= a));
        assert!(g.second_order(3, 3).is_nan() && g.second_order(0, 8).is_nan());
    }

    #[test]
    fn gfunction_evaluation_and_errors() {
        let g = GFunction::new(vec![0.0, 1.0]).unwrap();
        assert_abs_diff_eq!(g.evaluate(&[0.0, 0.5]), 2.0 * 0.5, epsilon = 1e-15);
        assert!(g.evaluate(&[0.1]).is_nan());
        assert!(matches!(
            GFunction::new(vec![]),
            Err(SobolError::InvalidDimension { .. })
        ));
        let e = GFunction::new(vec![1.0, -2.0]).unwrap_err();
        assert!(matches!(e, SobolError::InvalidCoefficient { index: 1, .. }));
        assert!(e.to_string().contains("-2"), "{e}");
        assert!(GFunction::new(vec![f64::NAN]).is_err());
    }
}
