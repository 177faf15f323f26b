//! Analytic test problems for the optimisers and the surrogate.
//!
//! * **Rosenbrock** (Rosenbrock 1960):
//!   `f(x) = Σ_{i=1}^{D-1} [100 (x_{i+1} − x_i²)² + (1 − x_i)²]`,
//!   global minimum `f = 0` at `x = (1, …, 1)`; a curved, badly scaled valley.
//!   Default box `[−2, 2]^D`; at the box centre `f(0) = D − 1`.
//! * **Styblinski–Tang** (Styblinski & Tang 1990):
//!   `f(x) = ½ Σ_i (x_i⁴ − 16 x_i² + 5 x_i)`, global minimum
//!   `f ≈ −39.16617 D` at `x_i ≈ −2.903534`; separable and multimodal
//!   (`2^D` local minima). Default box `[−5, 5]^D`.
//! * **Friedman-1** (Friedman 1991, "Multivariate adaptive regression
//!   splines", Ann. Stat. 19(1)):
//!   `y = 10 sin(π x₁ x₂) + 20 (x₃ − ½)² + 10 x₄ + 5 x₅` on `[0, 1]^5`
//!   (the five informative inputs, no noise); a regression benchmark for
//!   the surrogate.

use super::{Objective, ObjectiveError};

/// Location of the one-dimensional Styblinski–Tang minimum.
pub const STYBLINSKI_TANG_ARGMIN: f64 = -2.903_534_027_771_177;
/// Styblinski–Tang minimum value per dimension.
pub const STYBLINSKI_TANG_MIN_PER_DIM: f64 = -39.166_165_703_771_42;

/// Rosenbrock function (any `D ≥ 1`; `D = 1` gives `(1 − x)²`).
pub fn rosenbrock(x: &[f64]) -> f64 {
    if x.len() == 1 {
        return (1.0 - x[0]).powi(2);
    }
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// Styblinski–Tang function.
pub fn styblinski_tang(x: &[f64]) -> f64 {
    0.5 * x
        .iter()
        .map(|&v| v.powi(4) - 16.0 * v * v + 5.0 * v)
        .sum::<f64>()
}

/// Friedman-1 response of the first five coordinates (extra coordinates are
/// ignored, missing ones are taken as 0).
pub fn friedman1(x: &[f64]) -> f64 {
    let g = |i: usize| x.get(i).copied().unwrap_or(0.0);
    10.0 * (std::f64::consts::PI * g(0) * g(1)).sin()
        + 20.0 * (g(2) - 0.5).powi(2)
        + 10.0 * g(3)
        + 5.0 * g(4)
}

fn check_len(x: &[f64], d: usize) -> Result<(), ObjectiveError> {
    if x.len() == d {
        Ok(())
    } else {
        Err(ObjectiveError::new(format!(
            "x has {} coordinates: allowed exactly {d}",
            x.len()
        )))
    }
}

/// [`rosenbrock`] as an [`Objective`] on a box.
#[derive(Debug, Clone, PartialEq)]
pub struct Rosenbrock {
    bounds: Vec<(f64, f64)>,
}

impl Rosenbrock {
    /// `D`-dimensional problem on `[−2, 2]^D`.
    pub fn new(dimension: usize) -> Self {
        Self::with_bounds(vec![(-2.0, 2.0); dimension])
    }
    /// Problem on an arbitrary box (validated by the optimisers).
    pub fn with_bounds(bounds: Vec<(f64, f64)>) -> Self {
        Self { bounds }
    }
}

impl Objective for Rosenbrock {
    fn dimension(&self) -> usize {
        self.bounds.len()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        check_len(x, self.bounds.len())?;
        Ok(rosenbrock(x))
    }
}

/// [`styblinski_tang`] as an [`Objective`] on a box.
#[derive(Debug, Clone, PartialEq)]
pub struct StyblinskiTang {
    bounds: Vec<(f64, f64)>,
}

impl StyblinskiTang {
    /// `D`-dimensional problem on `[−5, 5]^D`.
    pub fn new(dimension: usize) -> Self {
        Self::with_bounds(vec![(-5.0, 5.0); dimension])
    }
    /// Problem on an arbitrary box (validated by the optimisers).
    pub fn with_bounds(bounds: Vec<(f64, f64)>) -> Self {
        Self { bounds }
    }
    /// Global minimum value `−39.16617 D`.
    pub fn minimum(&self) -> f64 {
        STYBLINSKI_TANG_MIN_PER_DIM * self.bounds.len() as f64
    }
}

impl Objective for StyblinskiTang {
    fn dimension(&self) -> usize {
        self.bounds.len()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> Result<f64, ObjectiveError> {
        check_len(x, self.bounds.len())?;
        Ok(styblinski_tang(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn known_values() {
        assert_eq!(rosenbrock(&[1.0; 5]), 0.0);
        assert_eq!(rosenbrock(&[0.0; 5]), 4.0);
        let st = styblinski_tang(&[STYBLINSKI_TANG_ARGMIN; 5]);
        assert_relative_eq!(st, 5.0 * STYBLINSKI_TANG_MIN_PER_DIM, max_relative = 1e-14);
        assert_relative_eq!(st, -39.16617 * 5.0, max_relative = 1e-6);
        // Stationary point: derivative 2x³ − 16x + 2.5 = 0.
        let x = STYBLINSKI_TANG_ARGMIN;
        assert!((2.0 * x.powi(3) - 16.0 * x + 2.5).abs() < 1e-12);
        assert_relative_eq!(
            friedman1(&[0.5, 1.0, 0.5, 1.0, 1.0]),
            10.0 + 10.0 + 5.0,
            max_relative = 1e-14
        );
    }

    #[test]
    fn wrong_length_is_an_error_not_a_panic() {
        assert!(Rosenbrock::new(3).evaluate(&[1.0]).is_err());
        assert!(StyblinskiTang::new(2).evaluate(&[1.0, 2.0, 3.0]).is_err());
    }
}
