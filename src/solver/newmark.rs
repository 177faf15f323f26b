//! Newmark time integration of a linear structure `M ü + C u̇ + K u = f(t)`.
//!
//! Newmark (1959): `u₁ = u₀ + Δt v₀ + Δt² ((½ − β) a₀ + β a₁)`, `v₁ = v₀ + Δt ((1 − γ) a₀ + γ a₁)`.
//! Solved for `u₁`, each step is one linear solve with the constant effective matrix
//! `K̂ = K + a₀ M + a₁ C` (factorised once):
//! `K̂ u₁ = f₁ + M (a₀ u₀ + a₂ v₀ + a₃ a₀) + C (a₁ u₀ + a₄ v₀ + a₅ a₀)`, with
//! `a₀ = 1/(βΔt²)`, `a₁ = γ/(βΔt)`, `a₂ = 1/(βΔt)`, `a₃ = 1/(2β) − 1`, `a₄ = γ/β − 1`,
//! `a₅ = Δt/2 (γ/β − 2)` (Bathe, *Finite Element Procedures*, Table 9.3).
//! `γ = ½, β = ¼` (average acceleration) is unconditionally stable and conserves the energy of
//! undamped free vibration exactly.
//!
//! The step is split so that a caller can add a load that depends on the unknown solution
//! (the contact force): [`NewmarkSystem::predict_into`] forms the right-hand side of the known
//! loads, the caller solves and corrects, and [`NewmarkSystem::advance`] takes the new `u₁`.

use super::SolveError;
use crate::assembly::Structure;
use crate::linalg::fused_product_and_solve_pays;
#[cfg(target_arch = "x86_64")]
use crate::linalg::has_fma;
#[cfg(target_arch = "x86_64")]
use crate::linalg::{Avx, Avx512};
use crate::linalg::{
    BandLdlt, BandMatrix, BandPairOperator, LaneBand, LaneOps, LaneVector, Portable, ProductInputs,
    Scalar, LANES,
};

/// Validated Newmark parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewmarkSettings {
    time_step: f64,
    gamma: f64,
    beta: f64,
}

impl NewmarkSettings {
    /// The effective matrix `K̂ = K + a₀M + a₁C` of `structure`.
    pub fn effective_matrix(&self, structure: &Structure) -> BandMatrix {
        let c = self.coefficients();
        structure
            .stiffness
            .linear_combination(1.0, &structure.mass, c[0])
            .linear_combination(1.0, &structure.damping, c[1])
    }

    /// Average acceleration (`γ = ½`, `β = ¼`) with time step `time_step` \[s\] (> 0).
    pub fn average_acceleration(time_step: f64) -> Result<Self, SolveError> {
        Self::new(time_step, 0.5, 0.25)
    }

    /// Any `γ ∈ [½, 1]`, `β ∈ (0, ½]`; unconditionally stable when `2β ≥ γ`.
    pub fn new(time_step: f64, gamma: f64, beta: f64) -> Result<Self, SolveError> {
        let bad = |name: &str, value: f64, allowed: &str| SolveError::InvalidSetting {
            name: name.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if !(time_step.is_finite() && time_step > 0.0) {
            return Err(bad("time_step", time_step, "> 0"));
        }
        if !(0.5..=1.0).contains(&gamma) {
            return Err(bad("newmark_gamma", gamma, "[0.5, 1]"));
        }
        if !(beta > 0.0 && beta <= 0.5) {
            return Err(bad("newmark_beta", beta, "(0, 0.5]"));
        }
        Ok(Self {
            time_step,
            gamma,
            beta,
        })
    }

    /// Time step \[s\].
    pub fn time_step(&self) -> f64 {
        self.time_step
    }

    /// Newmark γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Newmark β.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Newmark's coefficients `a₀ … a₅` (Bathe's notation): `a₀ = 1/(βΔt²)`, `a₁ = γ/(βΔt)`,
    /// `a₂ = 1/(βΔt)`, `a₃ = 1/(2β) − 1`, `a₄ = γ/β − 1`, `a₅ = Δt/2 (γ/β − 2)`; the effective
    /// matrix is `K + a₀M + a₁C`.
    pub fn coefficients(&self) -> [f64; 6] {
        let (dt, g, b) = (self.time_step, self.gamma, self.beta);
        [
            1.0 / (b * dt * dt),
            g / (b * dt),
            1.0 / (b * dt),
            1.0 / (2.0 * b) - 1.0,
            g / b - 1.0,
            dt / 2.0 * (g / b - 2.0),
        ]
    }
}

/// A structure being integrated: its factorised effective matrix and its state.
#[derive(Debug, Clone)]
pub struct NewmarkSystem<'s> {
    structure: &'s Structure,
    effective: BandLdlt,
    inertia_and_damping: BandPairOperator,
    coefficients: [f64; 6],
    settings: NewmarkSettings,
    /// Displacements \[m\].
    pub displacement: Vec<f64>,
    /// Velocities [m/s].
    pub velocity: Vec<f64>,
    /// Accelerations [m/s²].
    pub acceleration: Vec<f64>,
    mass_part: Vec<f64>,
    damping_part: Vec<f64>,
}

impl<'s> NewmarkSystem<'s> {
    /// Starts at displacement `u0`, at rest, in equilibrium with the loads at `t = 0`
    /// (so the initial acceleration is zero).
    pub fn at_rest(
        structure: &'s Structure,
        settings: NewmarkSettings,
        u0: Vec<f64>,
    ) -> Result<Self, SolveError> {
        let n = u0.len();
        Self::with_state(structure, settings, u0, vec![0.0; n], vec![0.0; n])
    }

    /// Starts from a given state.
    pub fn with_state(
        structure: &'s Structure,
        settings: NewmarkSettings,
        displacement: Vec<f64>,
        velocity: Vec<f64>,
        acceleration: Vec<f64>,
    ) -> Result<Self, SolveError> {
        let c = settings.coefficients();
        let effective = settings.effective_matrix(structure).factorize()?;
        let n = displacement.len();
        Ok(Self {
            structure,
            effective,
            inertia_and_damping: BandPairOperator::new(&structure.mass, &structure.damping),
            coefficients: c,
            settings,
            displacement,
            velocity,
            acceleration,
            mass_part: vec![0.0; n],
            damping_part: vec![0.0; n],
        })
    }

    /// `rhs ← load + M (a₀u + a₂v + a₃a) + C (a₁u + a₄v + a₅a)`: the right-hand side of the
    /// next step for the known loads. Allocates nothing.
    pub fn predict_into(&mut self, load: &[f64], rhs: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma(this: &mut NewmarkSystem<'_>, load: &[f64], rhs: &mut [f64]) {
                this.predict_into_with(load, rhs);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, load, rhs) };
        }
        self.predict_into_with(load, rhs);
    }

    /// [`Self::predict_into`], inlined into a function compiled for fused multiply-adds when
    /// the processor has them (see [`has_fma`]).
    #[inline(always)]
    fn predict_into_with(&mut self, load: &[f64], rhs: &mut [f64]) {
        self.product_inputs();
        // The product's own body, inlined here: compiled with the caller's instructions.
        self.inertia_and_damping
            .mul_into_with(&self.mass_part, &self.damping_part, rhs);
        for (r, f) in rhs.iter_mut().zip(load) {
            *r += f;
        }
    }

    /// `x ← K̂⁻¹ r̂`: bit for bit [`Self::predict_into`] then [`Self::solve_in_place`], with the
    /// product made alongside the forward substitution ([`BandLdlt::product_and_solve`]) where
    /// that is faster on this processor ([`fused_product_and_solve_pays`]). Allocates nothing.
    pub fn predict_and_solve(&mut self, load: &[f64], x: &mut [f64]) {
        if fused_product_and_solve_pays() {
            self.fused_predict_and_solve(load, x);
        } else {
            self.predict_into(load, x);
            self.solve_in_place(x);
        }
    }

    /// [`Self::predict_and_solve`] by [`BandLdlt::product_and_solve`].
    fn fused_predict_and_solve(&mut self, load: &[f64], x: &mut [f64]) {
        self.dispatched_product_inputs();
        self.effective.product_and_solve(
            &self.inertia_and_damping,
            &self.mass_part,
            &self.damping_part,
            load,
            x,
        );
    }

    /// [`Self::product_inputs`] compiled for fused multiply-adds when the processor has them.
    fn dispatched_product_inputs(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma(this: &mut NewmarkSystem<'_>) {
                this.product_inputs();
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self) };
        }
        self.product_inputs();
    }

    /// `mass_part`, `damping_part` ← the inputs of the product with `M` and `C`.
    #[inline(always)]
    fn product_inputs(&mut self) {
        let c = self.coefficients;
        // Iterators, not indices: no bounds checks, so the loop vectorises.
        let state = self
            .displacement
            .iter()
            .zip(&self.velocity)
            .zip(&self.acceleration);
        for ((mp, dp), ((&u, &v), &a)) in self
            .mass_part
            .iter_mut()
            .zip(self.damping_part.iter_mut())
            .zip(state)
        {
            (*mp, *dp) = product_inputs(Scalar, c, u, v, a);
        }
    }

    /// The settings.
    pub fn settings(&self) -> NewmarkSettings {
        self.settings
    }

    /// Solves `K̂ x = rhs` in place.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        self.effective.solve_in_place(rhs);
    }

    /// Solves `K̂ x = b` and `K̂ y = c` in place, in one sweep.
    pub fn solve_pair_in_place(&self, x: &mut [f64], y: &mut [f64]) {
        self.effective.solve_pair_in_place(x, y);
    }

    /// Solves `K̂ x = rhs` in place for `R` right-hand sides, each zero outside its rows
    /// `nonzero[r]`; returns the rows where each solution is not negligible (see
    /// [`BandLdlt::solve_local_in_place`] and [`BandLdlt::solve_local_many`]).
    pub fn solve_local_many<const R: usize>(
        &self,
        rhs: [&mut [f64]; R],
        nonzero: [std::ops::Range<usize>; R],
    ) -> [std::ops::Range<usize>; R] {
        self.effective.solve_local_many(rhs, nonzero)
    }

    /// Accepts `u₁` as the new displacement and updates velocity and acceleration.
    pub fn advance(&mut self, new_displacement: &[f64]) {
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma(this: &mut NewmarkSystem<'_>, new_displacement: &[f64]) {
                this.advance_with(new_displacement);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, new_displacement) };
        }
        self.advance_with(new_displacement);
    }

    /// [`Self::advance`], inlined like [`Self::predict_into_with`].
    #[inline(always)]
    fn advance_with(&mut self, new_displacement: &[f64]) {
        let c = self.coefficients;
        let (dt, gamma) = (self.settings.time_step, self.settings.gamma);
        let one_minus_gamma = 1.0 - gamma;
        let state = self
            .displacement
            .iter_mut()
            .zip(self.velocity.iter_mut())
            .zip(self.acceleration.iter_mut());
        for (((u, v), a), &u1) in state.zip(new_displacement) {
            (*v, *a) = corrected(Scalar, c, (dt, gamma, one_minus_gamma), (*u, *v, *a), u1);
            *u = u1;
        }
    }

    /// Kinetic energy `½ vᵀ M v` \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.structure.mass.quadratic_form(&self.velocity)
    }

    /// Strain energy `½ uᵀ K u` \[J\].
    pub fn strain_energy(&self) -> f64 {
        0.5 * self.structure.stiffness.quadratic_form(&self.displacement)
    }
}

/// [`LANES`] Newmark systems of the same size advanced in lock-step, their vectors interleaved
/// (`[dof][lane]`, see [`LaneBand`]): each lane does exactly what its own [`NewmarkSystem`]'s
/// [`advance`](NewmarkSystem::advance), [`predict_into`](NewmarkSystem::predict_into) and
/// [`solve_in_place`](NewmarkSystem::solve_in_place) do, in the same order, so its results are
/// bit for bit those of the system run alone; the lanes may have different matrices and time
/// steps.
///
/// The three are one call ([`NewmarkLanes::advance_and_solve`]): the update of row `j` is
/// done inside the pass of the product, just before the product needs it (the pass is bound
/// by memory traffic; see [`LaneBand`]).
#[derive(Debug, Clone)]
pub struct NewmarkLanes {
    band: LaneBand,
    coefficients: [LaneVector; 6],
    time_step: LaneVector,
    gamma: LaneVector,
    displacement: Vec<LaneVector>,
    velocity: Vec<LaneVector>,
    acceleration: Vec<LaneVector>,
}

impl NewmarkLanes {
    /// The systems side by side, in their current state; `None` unless they have the same size
    /// (> 6) and half-bandwidth 3.
    pub fn new(systems: [&NewmarkSystem<'_>; LANES]) -> Option<Self> {
        let band = LaneBand::new(systems.map(|s| (&s.inertia_and_damping, &s.effective)))?;
        let lanes = |f: fn(&NewmarkSystem<'_>, usize) -> f64| -> Vec<LaneVector> {
            (0..band.size())
                .map(|i| LaneVector::from(systems.map(|s| f(s, i))))
                .collect()
        };
        Some(Self {
            coefficients: std::array::from_fn(|c| {
                LaneVector::from(systems.map(|s| s.coefficients[c]))
            }),
            time_step: LaneVector::from(systems.map(|s| s.settings.time_step)),
            gamma: LaneVector::from(systems.map(|s| s.settings.gamma)),
            displacement: lanes(|s, i| s.displacement[i]),
            velocity: lanes(|s, i| s.velocity[i]),
            acceleration: lanes(|s, i| s.acceleration[i]),
            band,
        })
    }

    /// Number of unknowns of each system.
    pub fn size(&self) -> usize {
        self.band.size()
    }

    /// Whether the lanes' matrices are the same bits, stored once (see [`LaneBand`]).
    pub fn is_shared(&self) -> bool {
        self.band.is_shared()
    }

    /// Whether `runs` runs in lock-step cost less than one after the other. A lock-step step
    /// costs all [`LANES`] lanes whatever number of them is used, and each run adds its own
    /// contact step and unit responses either way.
    ///
    /// With AVX-512, from 4 runs: measured in session 19 (AMD Zen 5) with `cargo bench --bench
    /// simulate -- lockstep_group` (the reference case at 100, 110, … km/h on rails that
    /// differ, to its final statistics, in lanes against one by one, median): 2 runs 77.8
    /// against 54.7 ms, 3 runs 81.2 against 80.4 ms, 4 runs 84.6 against 103.2 ms, 5 runs 88.6
    /// against 126.6 ms. (Before that session's unrolled lock-step kernel, and with the
    /// single run's fused step, it paid from 5.)
    ///
    /// With AVX only, from 5 runs, or 6 where the single run's fused step pays
    /// ([`fused_product_and_solve_pays`], a run alone about a fifth faster): estimated in
    /// sessions 9 and 17 from the step costs, not measured on a processor without AVX-512
    /// since session 19 made the AVX kernel about a fifth faster (there was none).
    pub fn pays_for(runs: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if Avx512::detect().is_some() {
            return runs >= 4;
        }
        runs >= 5 + usize::from(fused_product_and_solve_pays())
    }

    /// The first step from the current state: [`NewmarkSystem::predict_into`] then
    /// [`NewmarkSystem::solve_in_place`] in every lane; `x` (its input ignored) receives
    /// `K̂⁻¹ r̂` of each lane.
    pub fn solve(&mut self, load: &[LaneVector], x: &mut [LaneVector]) {
        self.dispatch::<false>(load, x);
    }

    /// Every later step: [`NewmarkSystem::advance`] to the new displacement held in `x`, then
    /// [`NewmarkSystem::predict_into`] and [`NewmarkSystem::solve_in_place`] in every lane; `x`
    /// receives `K̂⁻¹ r̂` of the next step.
    pub fn advance_and_solve(&mut self, load: &[LaneVector], x: &mut [LaneVector]) {
        self.dispatch::<true>(load, x);
    }

    /// The step with the fastest arithmetic the processor has.
    fn dispatch<const ADVANCE: bool>(&mut self, load: &[LaneVector], x: &mut [LaneVector]) {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx512) = Avx512::detect() {
            // SAFETY: the processor has AVX-512F (`detect`).
            return unsafe { self.step_avx512::<ADVANCE>(avx512, load, x) };
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = Avx::detect() {
            // SAFETY: the processor has AVX and FMA (`detect`).
            return unsafe { self.step_avx::<ADVANCE>(avx, load, x) };
        }
        self.step_with::<_, ADVANCE>(Portable, load, x);
    }

    /// The step compiled for AVX-512F, with its 512-bit arithmetic.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn step_avx512<const ADVANCE: bool>(
        &mut self,
        avx512: Avx512,
        load: &[LaneVector],
        x: &mut [LaneVector],
    ) {
        self.step_with::<_, ADVANCE>(avx512, load, x);
    }

    /// The step compiled for AVX and FMA, with its 256-bit arithmetic.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,fma")]
    fn step_avx<const ADVANCE: bool>(
        &mut self,
        avx: Avx,
        load: &[LaneVector],
        x: &mut [LaneVector],
    ) {
        self.step_with::<_, ADVANCE>(avx, load, x);
    }

    #[inline(always)]
    fn step_with<O: LaneOps, const ADVANCE: bool>(
        &mut self,
        o: O,
        load: &[LaneVector],
        x: &mut [LaneVector],
    ) {
        let c: &[O::V] = bytemuck::cast_slice(&self.coefficients);
        let (a0, a1, a2, a3, a4, a5) = (c[0], c[1], c[2], c[3], c[4], c[5]);
        let dt: O::V = bytemuck::cast(self.time_step);
        let gamma: O::V = bytemuck::cast(self.gamma);
        let one_minus_gamma = o.sub(bytemuck::cast(LaneVector::splat(1.0)), gamma);
        let u: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.displacement);
        let v: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.velocity);
        let a: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.acceleration);
        let inputs = Update::<O, ADVANCE> {
            o,
            coefficients: [a0, a1, a2, a3, a4, a5],
            dt,
            gamma,
            one_minus_gamma,
            u,
            v,
            a,
        };
        let x: &mut [O::V] = bytemuck::cast_slice_mut(x);
        let load: &[O::V] = bytemuck::cast_slice(load);
        self.band.product_and_solve(o, x, load, inputs);
    }
}

/// The Newmark update of one row of the lanes and the inputs of its product, for
/// [`LaneBand::product_and_solve`].
struct Update<'a, O: LaneOps, const ADVANCE: bool> {
    o: O,
    coefficients: [O::V; 6],
    dt: O::V,
    gamma: O::V,
    one_minus_gamma: O::V,
    u: &'a mut [O::V],
    v: &'a mut [O::V],
    a: &'a mut [O::V],
}

impl<O: LaneOps, const ADVANCE: bool> ProductInputs<O::V> for Update<'_, O, ADVANCE> {
    #[inline(always)]
    fn row(&mut self, j: usize, u1: O::V) -> (O::V, O::V) {
        let o = self.o;
        let (mut u, mut v, mut a) = (self.u[j], self.v[j], self.a[j]);
        let c = self.coefficients;
        if ADVANCE {
            // As NewmarkSystem::advance.
            let steps = (self.dt, self.gamma, self.one_minus_gamma);
            (v, a) = corrected(o, c, steps, (u, v, a), u1);
            u = u1;
            (self.u[j], self.v[j], self.a[j]) = (u, v, a);
        }
        // As NewmarkSystem::predict_into: the inputs of the product with M and C (from the
        // values in registers: read back from memory, they would cost two more loads).
        product_inputs(o, c, u, v, a)
    }
}

/// The inputs of the predictor's product of one DOF, `(a₀u + a₂v + a₃a, a₁u + a₄v + a₅a)` (`c`
/// the six Newmark coefficients), with fused multiply-adds in this order: the formula of the
/// single run and of the lock-step kernels alike.
#[inline(always)]
pub(super) fn product_inputs<O: LaneOps>(
    o: O,
    c: [O::V; 6],
    u: O::V,
    v: O::V,
    a: O::V,
) -> (O::V, O::V) {
    (
        o.mul_add(c[3], a, o.mul_add(c[2], v, o.mul(c[0], u))),
        o.mul_add(c[5], a, o.mul_add(c[4], v, o.mul(c[1], u))),
    )
}

/// The Newmark corrector of one DOF moved from `u` to `u₁`: `(v₁, a₁)` with
/// `a₁ = a₀(u₁ − u) − a₂v − a₃a` and `v₁ = v + Δt((1 − γ)a + γa₁)` (`steps` = `(Δt, γ, 1 − γ)`),
/// with fused operations in this order; shared like [`product_inputs`].
#[inline(always)]
pub(super) fn corrected<O: LaneOps>(
    o: O,
    c: [O::V; 6],
    (dt, gamma, one_minus_gamma): (O::V, O::V, O::V),
    (u, v, a): (O::V, O::V, O::V),
    u1: O::V,
) -> (O::V, O::V) {
    let a1 = o.mul_sub(o.mul_sub(o.mul(c[0], o.sub(u1, u)), c[2], v), c[3], a);
    let v1 = o.mul_add(dt, o.mul_add(gamma, a1, o.mul(one_minus_gamma, a)), v);
    (v1, a1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::RailModel;
    use crate::case::Case;
    #[cfg(target_arch = "x86_64")]
    use crate::linalg::kernel_not_compared;

    /// The single run's step (the product, its inputs, the solve, the corrector) gives the same
    /// bits whether its loops run compiled for the processor's fused multiply-add (what
    /// `predict_into`, `solve_in_place` and `advance` do on this machine) or as the x86-64
    /// baseline compiles them, where `f64::mul_add` is a library call: what a processor without
    /// FMA computes.
    #[test]
    fn single_run_step_gives_the_same_bits_with_and_without_fma_instructions() {
        let rail = RailModel::vertical_from_case(&Case::reference()).unwrap();
        let s = &rail.structure;
        let n = s.mass.size();
        let u0: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 * 0.37).sin()).collect();
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let load: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let mut dispatched = NewmarkSystem::at_rest(s, settings, u0.clone()).unwrap();
        let mut baseline = NewmarkSystem::at_rest(s, settings, u0.clone()).unwrap();
        // The fused step (AVX-512 code where the processor has it), which the single run uses
        // where it is faster.
        let mut fused = NewmarkSystem::at_rest(s, settings, u0).unwrap();
        let (mut x, mut y, mut z) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for step in 0..10 {
            dispatched.predict_into(&load, &mut x);
            dispatched.solve_in_place(&mut x);
            baseline.predict_into_with(&load, &mut y);
            baseline.effective.solve_many_with([&mut y[..]]);
            fused.fused_predict_and_solve(&load, &mut z);
            assert_eq!(bits(&x), bits(&y), "step {step}");
            assert_eq!(bits(&z), bits(&y), "step {step}");
            // A contact-like correction, so that the state is not the free response.
            for v in [&mut x, &mut y, &mut z] {
                v[n / 2] += 1e-4 * (step as f64 + 1.0);
            }
            dispatched.advance(&x);
            baseline.advance_with(&y);
            fused.advance(&z);
        }
        for system in [&dispatched, &fused] {
            assert_eq!(bits(&system.velocity), bits(&baseline.velocity));
            assert_eq!(bits(&system.acceleration), bits(&baseline.acceleration));
        }
    }

    /// The full solve of the reference rail's effective matrix (602 unknowns, not diagonally
    /// dominant) against faer's dense Cholesky solve of the same matrix, for a right-hand side
    /// with every row loaded and for a point load in the middle of the line.
    #[test]
    fn effective_matrix_solve_matches_a_dense_solve() {
        use faer::linalg::solvers::Solve;
        let rail = RailModel::vertical_from_case(&Case::reference()).unwrap();
        let s = &rail.structure;
        let n = s.mass.size();
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let system = NewmarkSystem::at_rest(s, settings, vec![0.0; n]).unwrap();
        let c = settings.coefficients();
        let matrix = (s.stiffness.linear_combination(1.0, &s.mass, c[0]))
            .linear_combination(1.0, &s.damping, c[1]);
        let dense = faer::Mat::<f64>::from_fn(n, n, |i, j| matrix.get(i, j));
        let llt = dense.llt(faer::Side::Lower).unwrap();
        let everywhere: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).sin()).collect();
        let mut point = vec![0.0; n];
        point[n / 2] = 1.0;
        for rhs in [everywhere, point] {
            let mut x = rhs.clone();
            system.solve_in_place(&mut x);
            let reference = llt.solve(faer::Mat::<f64>::from_fn(n, 1, |i, _| rhs[i]));
            let largest = (0..n).map(|i| reference[(i, 0)].abs()).fold(0.0, f64::max);
            for (i, xi) in x.iter().enumerate() {
                let error = (xi - reference[(i, 0)]).abs() / largest;
                assert!(error < 1e-12, "row {i}: {error:e} of the largest value");
            }
        }
    }

    /// The portable, the AVX and the AVX-512 arithmetic of the lock-step kernel give the same
    /// bits. The machine running the tests compares those it has: on a processor without
    /// AVX-512 (or AVX) the missing ones are skipped, and the runs themselves take only the
    /// fastest one.
    #[test]
    fn portable_and_vector_lock_step_kernels_agree_bit_for_bit() {
        let mut cases = [Case::reference(), Case::reference()];
        cases[1].rail.bending_stiffness *= 1.2;
        let rails: Vec<RailModel> = cases
            .iter()
            .map(|c| RailModel::vertical_from_case(c).unwrap())
            .collect();
        let settings = [5e-4, 4e-4].map(|dt| NewmarkSettings::average_acceleration(dt).unwrap());
        let systems: Vec<NewmarkSystem<'_>> = (0..LANES)
            .map(|l| {
                let s = &rails[l % 2].structure;
                let n = s.mass.size();
                let u0 = (0..n)
                    .map(|i| 1e-3 * ((i * (l + 3)) as f64).sin())
                    .collect();
                NewmarkSystem::at_rest(s, settings[l % 2], u0).unwrap()
            })
            .collect();
        let start = NewmarkLanes::new(std::array::from_fn(|l| &systems[l])).unwrap();
        let n = start.size();
        let load: Vec<LaneVector> = (0..n)
            .map(|i| {
                LaneVector::from(std::array::from_fn::<f64, LANES, _>(|l| {
                    (l as f64 - 2.5) * (i as f64).cos()
                }))
            })
            .collect();
        // Ten steps with the arithmetic `o`: every right-hand side, then the final velocity.
        #[inline(always)]
        fn steps<O: LaneOps>(o: O, mut lanes: NewmarkLanes, load: &[LaneVector]) -> Vec<u64> {
            let mut rhs = vec![LaneVector::ZERO; load.len()];
            let mut bits = Vec::new();
            lanes.step_with::<O, false>(o, load, &mut rhs);
            for _ in 0..10 {
                bits.extend_from_slice(bytemuck::cast_slice::<_, u64>(&rhs));
                lanes.step_with::<O, true>(o, load, &mut rhs);
            }
            bits.extend_from_slice(bytemuck::cast_slice::<_, u64>(&lanes.velocity));
            bits
        }
        let portable = steps(Portable, start.clone(), &load);
        #[cfg(target_arch = "x86_64")]
        {
            match Avx::detect() {
                Some(avx) => {
                    // SAFETY: the processor has AVX and FMA.
                    let avx = unsafe { avx_steps(avx, start.clone(), &load) };
                    assert_eq!(portable, avx, "AVX");
                }
                None => kernel_not_compared("AVX + FMA", "ROCS_REQUIRE_AVX"),
            }
            match Avx512::detect() {
                Some(avx512) => {
                    // SAFETY: the processor has AVX-512F.
                    let avx512 = unsafe { avx512_steps(avx512, start.clone(), &load) };
                    assert_eq!(portable, avx512, "AVX-512");
                }
                None => kernel_not_compared("AVX-512", "ROCS_REQUIRE_AVX512"),
            }
            #[target_feature(enable = "avx,fma")]
            fn avx_steps(o: Avx, lanes: NewmarkLanes, load: &[LaneVector]) -> Vec<u64> {
                steps(o, lanes, load)
            }
            #[target_feature(enable = "avx512f")]
            fn avx512_steps(o: Avx512, lanes: NewmarkLanes, load: &[LaneVector]) -> Vec<u64> {
                steps(o, lanes, load)
            }
        }
        // And the public entry points take one of them.
        let mut public = start;
        let mut rhs = vec![LaneVector::ZERO; n];
        let mut bits = Vec::new();
        public.solve(&load, &mut rhs);
        for _ in 0..10 {
            bits.extend_from_slice(bytemuck::cast_slice::<_, u64>(&rhs));
            public.advance_and_solve(&load, &mut rhs);
        }
        bits.extend_from_slice(bytemuck::cast_slice::<_, u64>(&public.velocity));
        assert_eq!(portable, bits);
    }
}
