//! One-hidden-layer perceptron trained by Levenberg–Marquardt with Bayesian
//! regularisation (the algorithm of MATLAB's `trainbr`).
//!
//! # Model
//!
//! `ŷ = Σ_j v_j tanh(Σ_k W_jk x̃_k + b_j) + c` with `H` tanh hidden neurons
//! (default 100) and a linear output. Inputs and output are scaled to
//! `[−1, 1]` from the training data's min/max, as MATLAB `mapminmax`:
//! `x̃ = 2 (x − x_min)/(x_max − x_min) − 1` (a constant input column maps to
//! 0). The weight vector `w` (length `N_w = H (D + 2) + 1`) is laid out as
//! `[W_j1 … W_jD, b_j]` for `j = 1..H`, then `v_1 … v_H`, then `c`.
//!
//! # Training (MacKay 1992; Foresee & Hagan 1997)
//!
//! With scaled residuals `e = ŷ − t`, `E_D = Σ e²`, `E_W = Σ w²`, the
//! objective is `F = β E_D + α E_W`. Each epoch:
//!
//! 1. computes the analytic Jacobian `J = ∂ŷ/∂w` (`n × N_w`):
//!    `∂ŷ/∂W_jk = v_j (1 − h_j²) x̃_k`, `∂ŷ/∂b_j = v_j (1 − h_j²)`,
//!    `∂ŷ/∂v_j = h_j`, `∂ŷ/∂c = 1`;
//! 2. stops if `‖∇F‖ = 2‖β Jᵀe + α w‖ < min_gradient` (default 1e-7);
//! 3. tries the Levenberg–Marquardt step
//!    `Δw = −(β JᵀJ + (μ + α) I)⁻¹ (β Jᵀe + α w)`, solved by a dense faer
//!    Cholesky (LLT) factorisation. The step is accepted if it lowers `F`
//!    (then `μ ← μ/10`); otherwise — or if the factorisation fails because
//!    the matrix is not numerically positive definite — `μ ← 10 μ` and the
//!    step is retried, until `μ > μ_max` (default 1e10) ends training;
//! 4. after an accepted step re-estimates the hyper-parameters (Gauss–Newton
//!    approximation of the Hessian, Foresee & Hagan eqs. 13–14):
//!    `γ = N_w − 2α tr(H⁻¹) = N_w − α tr((β JᵀJ + α I)⁻¹)` (effective number of
//!    parameters), `α = γ / (2 E_W)`, `β = (n − γ) / (2 E_D)`.
//!
//! Initial values: `μ = 0.005`, `α = 0.01`, `β = 1`; weights by
//! Nguyen–Widrow (1990): each hidden weight row is uniform in `[−1, 1]^D`
//! rescaled to norm `0.7 H^{1/D}`, hidden biases uniform in
//! `[−0.7 H^{1/D}, 0.7 H^{1/D}]`, output weights uniform in `[−½, ½]`,
//! output bias 0 — all from a seeded `ChaCha8Rng`.
//!
//! **Dual form.** When `n < N_w` (typical: 200–600 samples, ~700 weights) the
//! same step and the same `γ` are computed exactly through the `n × n`
//! matrix `JJᵀ` (Woodbury identity):
//! `(β JᵀJ + λI)⁻¹ g = [g − β Jᵀ (β JJᵀ + λI)⁻¹ J g] / λ` and
//! `γ = n − α tr((β JJᵀ + α I)⁻¹)` (the nonzero spectra of `JᵀJ` and `JJᵀ`
//! coincide). All computations are divided through by `β` for conditioning.
//!
//! # Cost
//!
//! Per epoch: one `m × m` Gram product and one `m × m` inverse (for `γ`) plus
//! one Cholesky per `μ` trial, `m = min(n, N_w)`. Measured on the 2-core dev
//! machine (release, single thread): 5 inputs × 100 neurons (701 weights),
//! 300 epochs — 200 samples ≈ 1.5–2 s (≈ 6 ms/epoch), 500 samples ≈ 10 s
//! (≈ 34 ms/epoch); see the test `timing_500_samples` (ignored by default).
//!
//! # References
//!
//! * D. J. C. MacKay (1992), "Bayesian interpolation", Neural Computation
//!   4(3), 415–447.
//! * F. D. Foresee, M. T. Hagan (1997), "Gauss–Newton approximation to
//!   Bayesian learning", Proc. ICNN'97, 1930–1935.
//! * D. Nguyen, B. Widrow (1990), "Improving the learning speed of 2-layer
//!   neural networks by choosing initial values of the adaptive weights",
//!   IJCNN 1990, III-21–26.
//! * M. T. Hagan, M. B. Menhaj (1994), "Training feedforward networks with
//!   the Marquardt algorithm", IEEE TNN 5(6), 989–993.

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Accum, Mat, Par, Side};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{r_squared, rmse, Surrogate, SurrogateError};

/// A trained one-hidden-layer perceptron with its input/output scaling.
///
/// Serialisable; deserialisation re-checks sizes and finiteness (a corrupt
/// file is a [`SurrogateError::CorruptModel`], never a panic or a NaN).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MlpData")]
pub struct Mlp {
    inputs: usize,
    hidden: usize,
    weights: Vec<f64>,
    x_min: Vec<f64>,
    x_max: Vec<f64>,
    y_min: f64,
    y_max: f64,
}

/// Unchecked serialised form of [`Mlp`].
#[derive(Deserialize)]
struct MlpData {
    inputs: usize,
    hidden: usize,
    weights: Vec<f64>,
    x_min: Vec<f64>,
    x_max: Vec<f64>,
    y_min: f64,
    y_max: f64,
}

impl TryFrom<MlpData> for Mlp {
    type Error = SurrogateError;
    fn try_from(m: MlpData) -> Result<Self, SurrogateError> {
        let corrupt = |reason: String| Err(SurrogateError::CorruptModel { reason });
        if m.inputs == 0 || m.hidden == 0 {
            return corrupt(format!(
                "inputs = {}, hidden = {}: allowed >= 1",
                m.inputs, m.hidden
            ));
        }
        let nw = m
            .hidden
            .saturating_mul(m.inputs.saturating_add(2))
            .saturating_add(1);
        if m.weights.len() != nw {
            return corrupt(format!(
                "weights has {} values: allowed exactly {nw}",
                m.weights.len()
            ));
        }
        if m.x_min.len() != m.inputs || m.x_max.len() != m.inputs {
            return corrupt(format!(
                "x_min/x_max have {}/{} values: allowed exactly {}",
                m.x_min.len(),
                m.x_max.len(),
                m.inputs
            ));
        }
        let all_finite = m
            .weights
            .iter()
            .chain(&m.x_min)
            .chain(&m.x_max)
            .chain([&m.y_min, &m.y_max])
            .all(|v| v.is_finite());
        if !all_finite || m.y_max <= m.y_min {
            return corrupt(
                "non-finite value or y_max <= y_min: allowed finite, y_min < y_max".into(),
            );
        }
        Ok(Self {
            inputs: m.inputs,
            hidden: m.hidden,
            weights: m.weights,
            x_min: m.x_min,
            x_max: m.x_max,
            y_min: m.y_min,
            y_max: m.y_max,
        })
    }
}

/// Network output for a scaled input (`x.len() == d`).
fn forward(w: &[f64], d: usize, h: usize, x: &[f64]) -> f64 {
    let out = h * (d + 1);
    let mut y = w[out + h];
    for j in 0..h {
        let row = &w[j * (d + 1)..(j + 1) * (d + 1)];
        let a: f64 = row[..d].iter().zip(x).map(|(a, b)| a * b).sum::<f64>() + row[d];
        y += w[out + j] * a.tanh();
    }
    y
}

/// Network output and its gradient with respect to the weights.
fn forward_grad(w: &[f64], d: usize, h: usize, x: &[f64], grad: &mut [f64]) -> f64 {
    let out = h * (d + 1);
    let mut y = w[out + h];
    for j in 0..h {
        let base = j * (d + 1);
        let a: f64 = w[base..base + d]
            .iter()
            .zip(x)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            + w[base + d];
        let t = a.tanh();
        let v = w[out + j];
        y += v * t;
        let s = v * (1.0 - t * t);
        for k in 0..d {
            grad[base + k] = s * x[k];
        }
        grad[base + d] = s;
        grad[out + j] = t;
    }
    grad[out + h] = 1.0;
    y
}

fn scale(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        2.0 * (v - lo) / (hi - lo) - 1.0
    } else {
        0.0
    }
}

impl Mlp {
    /// Number of inputs `D`.
    pub fn input_dimension(&self) -> usize {
        self.inputs
    }
    /// Number of hidden neurons `H`.
    pub fn hidden_neurons(&self) -> usize {
        self.hidden
    }
    /// Weight vector (layout in the module docs), in scaled units.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn scale_input(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.x_min.iter().zip(&self.x_max))
            .map(|(&v, (&lo, &hi))| scale(v, lo, hi))
            .collect()
    }

    fn unscale_output(&self, y: f64) -> f64 {
        (y + 1.0) * 0.5 * (self.y_max - self.y_min) + self.y_min
    }

    /// Prediction in original output units. `x` must have
    /// [`Mlp::input_dimension`] finite values; otherwise the result is NaN —
    /// use [`Mlp::try_predict`] for a checked call. For finite inputs the
    /// result is always finite (the weights are checked after training).
    pub fn predict(&self, x: &[f64]) -> f64 {
        self.try_predict(x).unwrap_or(f64::NAN)
    }

    /// Checked prediction: errors on a wrong length or a non-finite input.
    pub fn try_predict(&self, x: &[f64]) -> Result<f64, SurrogateError> {
        if x.len() != self.inputs {
            return Err(SurrogateError::DimensionMismatch {
                row: 0,
                expected: self.inputs,
                found: x.len(),
            });
        }
        if let Some(&value) = x.iter().find(|v| !v.is_finite()) {
            return Err(SurrogateError::NonFinite {
                name: "inputs",
                row: 0,
                value,
            });
        }
        let xs = self.scale_input(x);
        Ok(self.unscale_output(forward(&self.weights, self.inputs, self.hidden, &xs)))
    }

    /// Predictions for many points (parallel, order-preserving); see
    /// [`Mlp::predict`] for invalid rows.
    pub fn predict_batch(&self, xs: &[Vec<f64>]) -> Vec<f64> {
        xs.par_iter().map(|x| self.predict(x)).collect()
    }
}

impl Surrogate for Mlp {
    fn input_dimension(&self) -> usize {
        self.inputs
    }
    fn try_predict(&self, x: &[f64]) -> Result<f64, SurrogateError> {
        Mlp::try_predict(self, x)
    }
}

/// Why Levenberg–Marquardt training stopped.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MlpTermination {
    /// `max_epochs` reached.
    MaxEpochs,
    /// `μ` exceeded `μ_max` without finding a step that lowers `F`.
    MaxMu,
    /// `‖∇F‖` fell below `min_gradient`.
    MinGradient,
}

/// Training diagnostics. Errors are in original output units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingReport {
    /// Samples used for training.
    pub training_samples: usize,
    /// Samples held out (0 if `holdout_fraction == 0`).
    pub holdout_samples: usize,
    /// R² on the training samples.
    pub training_r2: f64,
    /// RMSE on the training samples.
    pub training_rmse: f64,
    /// R² on the held-out samples (`None` without hold-out, or if their
    /// outputs are constant).
    pub holdout_r2: Option<f64>,
    /// RMSE on the held-out samples.
    pub holdout_rmse: Option<f64>,
    /// Effective number of parameters `γ`.
    pub effective_parameters: f64,
    /// Total number of weights `N_w`.
    pub weights: usize,
    /// Final regularisation hyper-parameter `α`.
    pub alpha: f64,
    /// Final data hyper-parameter `β`.
    pub beta: f64,
    /// Final Marquardt parameter `μ`.
    pub mu: f64,
    /// Epochs performed (accepted or not).
    pub epochs: usize,
    /// Why training stopped.
    pub termination: MlpTermination,
}

/// A trained model plus its report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainedMlp {
    /// The model.
    pub model: Mlp,
    /// Training diagnostics.
    pub report: TrainingReport,
}

impl Surrogate for TrainedMlp {
    fn input_dimension(&self) -> usize {
        self.model.inputs
    }
    fn try_predict(&self, x: &[f64]) -> Result<f64, SurrogateError> {
        self.model.try_predict(x)
    }
}

/// Trainer settings (validating builders).
///
/// Defaults: 100 hidden neurons (via [`MlpTrainer::new`]), `max_epochs` 300,
/// seed 0, `holdout_fraction` 0, `μ₀` 0.005, `μ_max` 1e10, `min_gradient`
/// 1e-7.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpTrainer {
    hidden: usize,
    max_epochs: usize,
    seed: u64,
    holdout_fraction: f64,
    mu0: f64,
    mu_max: f64,
    min_gradient: f64,
}

impl Default for MlpTrainer {
    fn default() -> Self {
        Self::new(100)
    }
}

const MU_INCREASE: f64 = 10.0;
const MU_DECREASE: f64 = 0.1;

fn invalid(name: &'static str, value: impl std::fmt::Display, allowed: &str) -> SurrogateError {
    SurrogateError::InvalidSetting {
        name,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

impl MlpTrainer {
    /// Trainer for `hidden` tanh neurons (≥ 1, checked by
    /// [`MlpTrainer::train`]).
    pub fn new(hidden: usize) -> Self {
        Self {
            hidden,
            max_epochs: 300,
            seed: 0,
            holdout_fraction: 0.0,
            mu0: 0.005,
            mu_max: 1e10,
            min_gradient: 1e-7,
        }
    }
    /// Epoch budget (≥ 1).
    pub fn with_max_epochs(mut self, epochs: usize) -> Result<Self, SurrogateError> {
        if epochs < 1 {
            return Err(invalid("max_epochs", epochs, ">= 1"));
        }
        self.max_epochs = epochs;
        Ok(self)
    }
    /// Seed for the hold-out split and the initial weights.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Fraction of the samples held out for the R²/RMSE report, in
    /// `[0, 0.9]` (split by a seeded shuffle; at least 2 held-out samples).
    pub fn with_holdout_fraction(mut self, fraction: f64) -> Result<Self, SurrogateError> {
        if !(0.0..=0.9).contains(&fraction) {
            return Err(invalid("holdout_fraction", fraction, "[0, 0.9]"));
        }
        self.holdout_fraction = fraction;
        Ok(self)
    }
    /// Initial Marquardt parameter `μ₀` (finite, > 0).
    pub fn with_initial_mu(mut self, mu: f64) -> Result<Self, SurrogateError> {
        if !(mu.is_finite() && mu > 0.0) {
            return Err(invalid("initial_mu", mu, "finite, > 0"));
        }
        self.mu0 = mu;
        Ok(self)
    }
    /// Largest `μ` before training stops (finite, > 0).
    pub fn with_mu_max(mut self, mu_max: f64) -> Result<Self, SurrogateError> {
        if !(mu_max.is_finite() && mu_max > 0.0) {
            return Err(invalid("mu_max", mu_max, "finite, > 0"));
        }
        self.mu_max = mu_max;
        Ok(self)
    }
    /// Gradient-norm stopping tolerance (finite, ≥ 0).
    pub fn with_min_gradient(mut self, g: f64) -> Result<Self, SurrogateError> {
        if !(g.is_finite() && g >= 0.0) {
            return Err(invalid("min_gradient", g, "finite, >= 0"));
        }
        self.min_gradient = g;
        Ok(self)
    }

    /// Minimum training samples for `d` inputs: `max(5, d + 2)`.
    pub fn min_training_samples(d: usize) -> usize {
        (d + 2).max(5)
    }

    /// Trains on `inputs[i] ↦ outputs[i]`.
    pub fn train(
        &self,
        inputs: &[Vec<f64>],
        outputs: &[f64],
    ) -> Result<TrainedMlp, SurrogateError> {
        if self.hidden < 1 {
            return Err(invalid("hidden", self.hidden, ">= 1"));
        }
        if inputs.len() != outputs.len() {
            return Err(SurrogateError::LengthMismatch {
                expected: inputs.len(),
                found: outputs.len(),
            });
        }
        let d = inputs.first().map_or(0, Vec::len);
        for (row, x) in inputs.iter().enumerate() {
            if x.len() != d || d == 0 {
                return Err(SurrogateError::DimensionMismatch {
                    row,
                    expected: d,
                    found: x.len(),
                });
            }
            if let Some(&value) = x.iter().find(|v| !v.is_finite()) {
                return Err(SurrogateError::NonFinite {
                    name: "inputs",
                    row,
                    value,
                });
            }
        }
        if let Some((row, &value)) = outputs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SurrogateError::NonFinite {
                name: "outputs",
                row,
                value,
            });
        }
        let n = inputs.len();
        let min_train = Self::min_training_samples(d.max(1));
        if n < min_train {
            return Err(SurrogateError::TooFewSamples {
                name: "samples",
                found: n,
                required: min_train,
            });
        }

        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        // Hold-out split by a seeded Fisher–Yates shuffle.
        let mut order: Vec<usize> = (0..n).collect();
        let n_hold = if self.holdout_fraction > 0.0 {
            for i in (1..n).rev() {
                let k = rng.gen_range(0..=i);
                order.swap(i, k);
            }
            let h = (self.holdout_fraction * n as f64).round() as usize;
            if h < 2 {
                return Err(SurrogateError::TooFewSamples {
                    name: "holdout samples",
                    found: h,
                    required: 2,
                });
            }
            h
        } else {
            0
        };
        let (hold_idx, train_idx) = order.split_at(n_hold);
        if train_idx.len() < min_train {
            return Err(SurrogateError::TooFewSamples {
                name: "training samples",
                found: train_idx.len(),
                required: min_train,
            });
        }
        let mut train_idx = train_idx.to_vec();
        train_idx.sort_unstable();
        let mut hold_idx = hold_idx.to_vec();
        hold_idx.sort_unstable();

        // mapminmax scaling from the training subset.
        let mut x_min = vec![f64::INFINITY; d];
        let mut x_max = vec![f64::NEG_INFINITY; d];
        let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in &train_idx {
            for k in 0..d {
                x_min[k] = x_min[k].min(inputs[i][k]);
                x_max[k] = x_max[k].max(inputs[i][k]);
            }
            y_min = y_min.min(outputs[i]);
            y_max = y_max.max(outputs[i]);
        }
        if y_max <= y_min {
            return Err(SurrogateError::ConstantOutput { value: y_min });
        }
        let mut model = Mlp {
            inputs: d,
            hidden: self.hidden,
            weights: nguyen_widrow(&mut rng, d, self.hidden),
            x_min,
            x_max,
            y_min,
            y_max,
        };
        let xs: Vec<Vec<f64>> = train_idx
            .iter()
            .map(|&i| model.scale_input(&inputs[i]))
            .collect();
        let ts: Vec<f64> = train_idx
            .iter()
            .map(|&i| scale(outputs[i], model.y_min, model.y_max))
            .collect();
        let lm = self.levenberg_marquardt(&mut model.weights, d, self.hidden, &xs, &ts)?;

        let eval = |idx: &[usize]| -> (Vec<f64>, Vec<f64>) {
            let p = idx.iter().map(|&i| model.predict(&inputs[i])).collect();
            let o = idx.iter().map(|&i| outputs[i]).collect();
            (p, o)
        };
        let (tp, to) = eval(&train_idx);
        let (hp, ho) = eval(&hold_idx);
        if tp.iter().chain(&hp).any(|v| !v.is_finite()) {
            return Err(SurrogateError::Diverged {
                epoch: lm.epochs,
                quantity: "prediction",
            });
        }
        let report = TrainingReport {
            training_samples: train_idx.len(),
            holdout_samples: hold_idx.len(),
            training_r2: r_squared(&tp, &to).unwrap_or(0.0),
            training_rmse: rmse(&tp, &to).unwrap_or(0.0),
            holdout_r2: r_squared(&hp, &ho),
            holdout_rmse: rmse(&hp, &ho),
            effective_parameters: lm.gamma,
            weights: model.weights.len(),
            alpha: lm.alpha,
            beta: lm.beta,
            mu: lm.mu,
            epochs: lm.epochs,
            termination: lm.termination,
        };
        Ok(TrainedMlp { model, report })
    }
}

fn nguyen_widrow(rng: &mut ChaCha8Rng, d: usize, h: usize) -> Vec<f64> {
    let nw = h * (d + 2) + 1;
    let mut w = vec![0.0; nw];
    let beta = 0.7 * (h as f64).powf(1.0 / d as f64);
    for j in 0..h {
        let base = j * (d + 1);
        let mut norm2: f64 = 0.0;
        for k in 0..d {
            let v: f64 = rng.gen_range(-1.0..1.0);
            w[base + k] = v;
            norm2 += v * v;
        }
        let s = if norm2 > 0.0 {
            beta / norm2.sqrt()
        } else {
            0.0
        };
        for k in 0..d {
            w[base + k] *= s;
        }
        w[base + d] = rng.gen_range(-beta..beta);
    }
    let out = h * (d + 1);
    for j in 0..h {
        w[out + j] = rng.gen_range(-0.5..0.5);
    }
    w[out + h] = 0.0;
    w
}

struct LmOutcome {
    gamma: f64,
    alpha: f64,
    beta: f64,
    mu: f64,
    epochs: usize,
    termination: MlpTermination,
}

/// Normal-equation solver for one epoch: primal (`JᵀJ`, `N_w × N_w`) or
/// dual (`JJᵀ`, `n × n`), whichever is smaller.
struct Normal {
    dual: bool,
    gram: Mat<f64>,
}

impl Normal {
    fn new(j: &Mat<f64>, force_primal: bool) -> Self {
        let (n, nw) = (j.nrows(), j.ncols());
        let dual = n < nw && !force_primal;
        let m = if dual { n } else { nw };
        let mut gram = Mat::<f64>::zeros(m, m);
        if dual {
            matmul(
                gram.as_mut(),
                Accum::Replace,
                j.as_ref(),
                j.transpose(),
                1.0,
                Par::Seq,
            );
        } else {
            matmul(
                gram.as_mut(),
                Accum::Replace,
                j.transpose(),
                j.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        Self { dual, gram }
    }

    fn shifted(&self, lambda: f64) -> Mat<f64> {
        let mut m = self.gram.clone();
        for i in 0..m.nrows() {
            m[(i, i)] += lambda;
        }
        m
    }

    /// Solves `(JᵀJ + λI) Δ = −g`; `None` if the Cholesky factorisation fails.
    fn step(&self, j: &Mat<f64>, g: &[f64], lambda: f64) -> Option<Vec<f64>> {
        let llt = self.shifted(lambda).llt(Side::Lower).ok()?;
        let nw = g.len();
        if self.dual {
            // Δ = −[g − Jᵀ (JJᵀ + λI)⁻¹ J g] / λ.
            let gcol = Mat::from_fn(nw, 1, |i, _| g[i]);
            let mut s = Mat::<f64>::zeros(j.nrows(), 1);
            matmul(
                s.as_mut(),
                Accum::Replace,
                j.as_ref(),
                gcol.as_ref(),
                1.0,
                Par::Seq,
            );
            llt.solve_in_place(s.as_mut());
            let mut jts = Mat::<f64>::zeros(nw, 1);
            matmul(
                jts.as_mut(),
                Accum::Replace,
                j.transpose(),
                s.as_ref(),
                1.0,
                Par::Seq,
            );
            Some((0..nw).map(|i| -(g[i] - jts[(i, 0)]) / lambda).collect())
        } else {
            let mut rhs = Mat::from_fn(nw, 1, |i, _| -g[i]);
            llt.solve_in_place(rhs.as_mut());
            Some((0..nw).map(|i| rhs[(i, 0)]).collect())
        }
    }

    /// `γ = N_w − r tr((JᵀJ + rI)⁻¹)` (primal) or `n − r tr((JJᵀ + rI)⁻¹)`
    /// (dual) with `r = α/β`; `None` if the factorisation fails.
    fn gamma(&self, r: f64, nw: usize) -> Option<f64> {
        let llt = self.shifted(r).llt(Side::Lower).ok()?;
        let inv = llt.inverse();
        let tr: f64 = (0..inv.nrows()).map(|i| inv[(i, i)]).sum();
        let m = if self.dual { self.gram.nrows() } else { nw };
        let g = m as f64 - r * tr;
        g.is_finite().then_some(g.clamp(0.0, m.min(nw) as f64))
    }
}

fn sse(w: &[f64], d: usize, h: usize, xs: &[Vec<f64>], ts: &[f64]) -> f64 {
    xs.iter()
        .zip(ts)
        .map(|(x, t)| (forward(w, d, h, x) - t).powi(2))
        .sum()
}

fn jacobian(w: &[f64], d: usize, h: usize, xs: &[Vec<f64>], ts: &[f64]) -> (Mat<f64>, Vec<f64>) {
    let nw = w.len();
    let mut j = Mat::<f64>::zeros(xs.len(), nw);
    let mut grad = vec![0.0; nw];
    let mut e = Vec::with_capacity(xs.len());
    for (i, (x, t)) in xs.iter().zip(ts).enumerate() {
        let y = forward_grad(w, d, h, x, &mut grad);
        e.push(y - t);
        for (c, g) in grad.iter().enumerate() {
            j[(i, c)] = *g;
        }
    }
    (j, e)
}

const ENERGY_FLOOR: f64 = 1e-20;

impl MlpTrainer {
    fn levenberg_marquardt(
        &self,
        w: &mut Vec<f64>,
        d: usize,
        h: usize,
        xs: &[Vec<f64>],
        ts: &[f64],
    ) -> Result<LmOutcome, SurrogateError> {
        self.levenberg_marquardt_impl(w, d, h, xs, ts, false)
    }

    fn levenberg_marquardt_impl(
        &self,
        w: &mut Vec<f64>,
        d: usize,
        h: usize,
        xs: &[Vec<f64>],
        ts: &[f64],
        force_primal: bool,
    ) -> Result<LmOutcome, SurrogateError> {
        let n = xs.len() as f64;
        let nw = w.len();
        let mut alpha = 0.01;
        let mut beta = 1.0;
        let mut mu = self.mu0;
        let mut gamma = nw.min(xs.len()) as f64;
        let mut epochs = 0;
        let termination = loop {
            if epochs >= self.max_epochs {
                break MlpTermination::MaxEpochs;
            }
            epochs += 1;
            let (j, e) = jacobian(w, d, h, xs, ts);
            let ed: f64 = e.iter().map(|v| v * v).sum();
            let ew: f64 = w.iter().map(|v| v * v).sum();
            if !(ed.is_finite() && ew.is_finite()) {
                return Err(SurrogateError::Diverged {
                    epoch: epochs,
                    quantity: "error or weights",
                });
            }
            let f = beta * ed + alpha * ew;
            // g' = Jᵀe + (α/β) w  (∇F = 2β g').
            let r = alpha / beta;
            let mut jte = vec![0.0; nw];
            for (c, v) in jte.iter_mut().enumerate() {
                let col = j.col(c);
                *v = (0..xs.len()).map(|i| col[i] * e[i]).sum::<f64>() + r * w[c];
            }
            let gnorm = 2.0 * beta * jte.iter().map(|v| v * v).sum::<f64>().sqrt();
            if gnorm < self.min_gradient {
                break MlpTermination::MinGradient;
            }
            let normal = Normal::new(&j, force_primal);
            let mut accepted = None;
            while mu <= self.mu_max {
                let lambda = (mu + alpha) / beta;
                if let Some(dw) = normal.step(&j, &jte, lambda) {
                    let trial: Vec<f64> = w.iter().zip(&dw).map(|(a, b)| a + b).collect();
                    let ed2 = sse(&trial, d, h, xs, ts);
                    let ew2: f64 = trial.iter().map(|v| v * v).sum();
                    let f2 = beta * ed2 + alpha * ew2;
                    if f2 < f {
                        accepted = Some((trial, ed2, ew2));
                        mu *= MU_DECREASE;
                        break;
                    }
                }
                mu *= MU_INCREASE;
            }
            let Some((trial, ed2, ew2)) = accepted else {
                break MlpTermination::MaxMu;
            };
            *w = trial;
            // Hyper-parameter update (Gauss–Newton Hessian at the epoch's J).
            if let Some(gk) = normal.gamma(r, nw) {
                gamma = gk;
                let a = gamma / (2.0 * ew2.max(ENERGY_FLOOR));
                let b = (n - gamma) / (2.0 * ed2.max(ENERGY_FLOOR));
                if a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0 {
                    alpha = a;
                    beta = b;
                }
            }
        };
        if w.iter().any(|v| !v.is_finite()) {
            return Err(SurrogateError::Diverged {
                epoch: epochs,
                quantity: "weights",
            });
        }
        Ok(LmOutcome {
            gamma,
            alpha,
            beta,
            mu,
            epochs,
            termination,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::{latin_hypercube, SurrogateObjective};
    use super::*;
    use crate::study::optimise::testfunctions::friedman1;
    use crate::study::optimise::{Ga, Optimiser};
    use std::time::Instant;

    fn friedman_data(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let xs = latin_hypercube(n, &[(0.0, 1.0); 5], seed);
        let ys = xs.iter().map(|x| friedman1(x)).collect();
        (xs, ys)
    }

    #[test]
    fn friedman1_200_lhs_samples_holdout_r2() {
        let (xs, ys) = friedman_data(200, 11);
        let t0 = Instant::now();
        let trained = MlpTrainer::new(100).with_seed(5).train(&xs, &ys).unwrap();
        let elapsed = t0.elapsed();
        // 1000 fresh points (different LHS seed).
        let (xt, yt) = friedman_data(1000, 12345);
        let pred = trained.model.predict_batch(&xt);
        let r2 = r_squared(&pred, &yt).unwrap();
        eprintln!(
            "Friedman-1 n=200: held-out R² = {r2:.5}, train R² = {:.6}, γ = {:.1}/{}, \
             epochs = {} ({:?}), {:.2?}",
            trained.report.training_r2,
            trained.report.effective_parameters,
            trained.report.weights,
            trained.report.epochs,
            trained.report.termination,
            elapsed
        );
        assert!(r2 >= 0.99, "held-out R² {r2}");
        assert!(pred.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn holdout_report() {
        let (xs, ys) = friedman_data(150, 2);
        let t = MlpTrainer::new(20)
            .with_holdout_fraction(0.2)
            .unwrap()
            .with_max_epochs(100)
            .unwrap()
            .train(&xs, &ys)
            .unwrap();
        let r = &t.report;
        assert_eq!(r.training_samples, 120);
        assert_eq!(r.holdout_samples, 30);
        assert!(r.holdout_r2.unwrap() > 0.9, "{r:?}");
        assert!(r.holdout_rmse.unwrap() > 0.0);
        assert!(r.training_r2 > 0.95);
        assert!(r.effective_parameters > 1.0 && r.effective_parameters < 120.0);
        assert_eq!(r.weights, 20 * 7 + 1);
    }

    #[test]
    #[ignore = "timing measurement (~10 s); run with --ignored --nocapture"]
    fn timing_500_samples() {
        for n in [200, 500] {
            let (xs, ys) = friedman_data(n, 1);
            let t0 = Instant::now();
            let t = MlpTrainer::new(100).train(&xs, &ys).unwrap();
            let el = t0.elapsed();
            let (xt, yt) = friedman_data(1000, 99);
            let r2 = r_squared(&t.model.predict_batch(&xt), &yt).unwrap();
            eprintln!(
                "n = {n}: {:.2?} for {} epochs ({:?}), {:.1} ms/epoch, test R² = {r2:.5}, γ = {:.1}",
                el,
                t.report.epochs,
                t.report.termination,
                el.as_secs_f64() * 1e3 / t.report.epochs as f64,
                t.report.effective_parameters
            );
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let d = 3;
        let h = 4;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let w = nguyen_widrow(&mut rng, d, h);
        let xs: Vec<Vec<f64>> = (0..5)
            .map(|_| (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        let ts = vec![0.0; xs.len()];
        let (j, e) = jacobian(&w, d, h, &xs, &ts);
        for (i, x) in xs.iter().enumerate() {
            assert_eq!(e[i], forward(&w, d, h, x));
            for c in 0..w.len() {
                let step = 1e-6;
                let mut wp = w.clone();
                wp[c] += step;
                let mut wm = w.clone();
                wm[c] -= step;
                let fd = (forward(&wp, d, h, x) - forward(&wm, d, h, x)) / (2.0 * step);
                assert!(
                    (fd - j[(i, c)]).abs() < 1e-8,
                    "row {i} col {c}: fd {fd} vs {}",
                    j[(i, c)]
                );
            }
        }
    }

    #[test]
    fn dual_and_primal_steps_agree() {
        let (xs, ys) = friedman_data(30, 4);
        let xs: Vec<Vec<f64>> = xs
            .iter()
            .map(|x| x.iter().map(|v| 2.0 * v - 1.0).collect())
            .collect();
        let (d, h) = (5, 10); // 71 weights > 30 samples
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let w = nguyen_widrow(&mut rng, d, h);
        let (j, e) = jacobian(&w, d, h, &xs, &ys);
        let g: Vec<f64> = (0..w.len())
            .map(|c| (0..xs.len()).map(|i| j[(i, c)] * e[i]).sum::<f64>() + 0.01 * w[c])
            .collect();
        let dual = Normal::new(&j, false);
        let primal = Normal::new(&j, true);
        assert!(dual.dual && !primal.dual);
        let sd = dual.step(&j, &g, 0.3).unwrap();
        let sp = primal.step(&j, &g, 0.3).unwrap();
        for (a, b) in sd.iter().zip(&sp) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
        }
        let gd = dual.gamma(0.05, w.len()).unwrap();
        let gp = primal.gamma(0.05, w.len()).unwrap();
        assert!((gd - gp).abs() < 1e-8 * gp, "{gd} vs {gp}");
        assert!(gd > 0.0 && gd <= 30.0);
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let (xs, ys) = friedman_data(60, 8);
        let trainer = MlpTrainer::new(15)
            .with_max_epochs(40)
            .unwrap()
            .with_holdout_fraction(0.25)
            .unwrap()
            .with_seed(3);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let t = trainer.train(&xs, &ys).unwrap();
                    let p = t.model.predict_batch(&xs);
                    (t, p)
                })
        };
        let (a, pa) = run(1);
        let (b, pb) = run(2);
        assert_eq!(a, b);
        assert!(pa.iter().zip(&pb).all(|(x, y)| x.to_bits() == y.to_bits()));
        let c = trainer.clone().with_seed(4).train(&xs, &ys).unwrap();
        assert_ne!(a.model.weights(), c.model.weights());
    }

    #[test]
    fn error_cases() {
        let (xs, ys) = friedman_data(20, 1);
        let tr = MlpTrainer::new(5);
        assert!(matches!(
            tr.train(&xs[..4], &ys[..4]),
            Err(SurrogateError::TooFewSamples {
                found: 4,
                required: 7,
                ..
            })
        ));
        assert!(matches!(
            tr.train(&xs, &[3.0; 20]),
            Err(SurrogateError::ConstantOutput { value: 3.0 })
        ));
        assert!(matches!(
            tr.train(&xs, &ys[..19]),
            Err(SurrogateError::LengthMismatch { .. })
        ));
        let mut bad = xs.clone();
        bad[3][1] = f64::NAN;
        assert!(matches!(
            tr.train(&bad, &ys),
            Err(SurrogateError::NonFinite {
                name: "inputs",
                row: 3,
                ..
            })
        ));
        let mut bady = ys.clone();
        bady[7] = f64::INFINITY;
        assert!(matches!(
            tr.train(&xs, &bady),
            Err(SurrogateError::NonFinite {
                name: "outputs",
                row: 7,
                ..
            })
        ));
        let mut ragged = xs.clone();
        ragged[2].pop();
        assert!(matches!(
            tr.train(&ragged, &ys),
            Err(SurrogateError::DimensionMismatch { row: 2, .. })
        ));
        assert!(matches!(
            tr.train(&[], &[]),
            Err(SurrogateError::TooFewSamples { .. })
        ));
        assert!(MlpTrainer::new(0).train(&xs, &ys).is_err());
        assert!(MlpTrainer::new(5).with_max_epochs(0).is_err());
        assert!(MlpTrainer::new(5).with_holdout_fraction(1.0).is_err());
        assert!(MlpTrainer::new(5).with_holdout_fraction(f64::NAN).is_err());
        assert!(MlpTrainer::new(5).with_initial_mu(0.0).is_err());
        assert!(MlpTrainer::new(5).with_mu_max(f64::INFINITY).is_err());
        assert!(MlpTrainer::new(5).with_min_gradient(-1.0).is_err());
        let e = MlpTrainer::new(5).with_holdout_fraction(2.0).unwrap_err();
        assert!(e.to_string().contains("holdout_fraction") && e.to_string().contains("[0, 0.9]"));
        // Hold-out too small.
        assert!(matches!(
            MlpTrainer::new(5)
                .with_holdout_fraction(0.01)
                .unwrap()
                .train(&xs, &ys),
            Err(SurrogateError::TooFewSamples {
                name: "holdout samples",
                ..
            })
        ));
        // Checked prediction.
        let t = MlpTrainer::new(5)
            .with_max_epochs(5)
            .unwrap()
            .train(&xs, &ys)
            .unwrap();
        assert!(t.model.try_predict(&[0.5; 4]).is_err());
        assert!(t
            .model
            .try_predict(&[0.5, 0.5, f64::NAN, 0.5, 0.5])
            .is_err());
        assert!(t.model.predict(&[0.5; 4]).is_nan());
        assert!(t.model.predict(&[0.5; 5]).is_finite());
    }

    #[test]
    fn deserialisation_checks_consistency() {
        let (xs, ys) = friedman_data(20, 1);
        let m = MlpTrainer::new(3)
            .with_max_epochs(3)
            .unwrap()
            .train(&xs, &ys)
            .unwrap()
            .model;
        let data = |m: &Mlp| MlpData {
            inputs: m.inputs,
            hidden: m.hidden,
            weights: m.weights.clone(),
            x_min: m.x_min.clone(),
            x_max: m.x_max.clone(),
            y_min: m.y_min,
            y_max: m.y_max,
        };
        assert_eq!(Mlp::try_from(data(&m)), Ok(m.clone()));
        let mut d = data(&m);
        d.weights.pop();
        assert!(matches!(
            Mlp::try_from(d),
            Err(SurrogateError::CorruptModel { .. })
        ));
        let mut d = data(&m);
        d.weights[0] = f64::NAN;
        assert!(Mlp::try_from(d).is_err());
        let mut d = data(&m);
        d.x_max.push(1.0);
        assert!(Mlp::try_from(d).is_err());
        let mut d = data(&m);
        d.hidden = 0;
        assert!(Mlp::try_from(d).is_err());
    }

    #[test]
    fn constant_input_column_is_tolerated() {
        let xs: Vec<Vec<f64>> = (0..30).map(|i| vec![i as f64 / 29.0, 7.0]).collect();
        let ys: Vec<f64> = xs.iter().map(|x| (3.0 * x[0]).sin()).collect();
        let t = MlpTrainer::new(8).train(&xs, &ys).unwrap();
        assert!(t.report.training_r2 > 0.999, "{:?}", t.report);
        assert!(t.model.predict(&[0.3, 7.0]).is_finite());
    }

    #[test]
    fn ga_minimises_a_surrogate() {
        // Quadratic bowl with minimum 1.0 at (0.3, 0.7).
        let bounds = vec![(0.0, 1.0); 2];
        let xs = latin_hypercube(80, &bounds, 21);
        let ys: Vec<f64> = xs
            .iter()
            .map(|x| 1.0 + (x[0] - 0.3).powi(2) + 2.0 * (x[1] - 0.7).powi(2))
            .collect();
        let t = MlpTrainer::new(10).train(&xs, &ys).unwrap();
        assert!(matches!(
            SurrogateObjective::new(t.model.clone(), vec![(0.0, 1.0)]),
            Err(SurrogateError::BoundsLength {
                expected: 2,
                found: 1
            })
        ));
        assert!(SurrogateObjective::new(t.model.clone(), vec![(0.0, 1.0), (1.0, 1.0)]).is_err());
        let obj = SurrogateObjective::new(t, bounds).unwrap();
        let r = Ga::new()
            .with_population(40)
            .unwrap()
            .with_max_generations(60)
            .unwrap()
            .minimise(&obj)
            .unwrap();
        assert!(
            (r.x[0] - 0.3).abs() < 0.05 && (r.x[1] - 0.7).abs() < 0.05,
            "{:?}",
            r.x
        );
        assert!((r.value - 1.0).abs() < 0.01, "{}", r.value);
    }
}
