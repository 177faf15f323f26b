//! One rail's Newmark step spread over the [`LANES`] lanes of the lock-step kernel: the rail cut
//! into `LANES` partitions joined by separators of 3–4 rows (a one-level nested dissection),
//! so that one run's substitution chains run side by side instead of one after the other.
//!
//! With the band's half-width 3, removing 3 consecutive rows decouples the rows above from
//! those below. For `K̂ x = f` ordered as partitions `p` and separators `s`:
//! * `y_p = K̂_pp⁻¹ f_p` in lane `p` ([`LaneBand`]: each partition is a lane's system; the
//!   couplings of its first and last 3 rows to the separators' inputs enter as loads);
//! * `x_s = S⁻¹ (f_s − Σ_p K̂_sp y_p)` with the Schur complement `S = K̂_ss − Σ_p K̂_sp Z_p`,
//!   `Z_p = K̂_pp⁻¹ K̂_ps` (constant, computed once; `S` is inverted once);
//! * `x_p = y_p − Z_p x_s` on the rows where `Z_p` is not negligible (above 1e-17 of its
//!   largest entry: 32 of the reference case's 72 rows on each side). `K̂_ps` couples a
//!   separator to the partition's 3 rows next to it only, so `Z_p = G_p K̂_ps` has rank 3, with
//!   `G_p` the partition's responses to unit loads on those rows: the correction is
//!   `y_p − G_p (K̂_ps x_s)`, 3 multiply-adds per row instead of one per separator row (session
//!   27: with the threshold 1e-20 → 1e-17 and `S⁻¹`'s product in two sums per row, the time
//!   loop 0.93–0.95 ×; README, Performance).
//!
//! The partitions step Newmark's schemes with `γ = 2β` (average acceleration among them) in
//! two vectors, displacement `u` and velocity `v`, instead of three. With the equation of
//! motion at step `n`, `M a_n = f_n − C v_n − K u_n`, the predictor's right-hand side
//! `f_{n+1} + M (a₀u + a₂v + a₃a) + C (a₁u + a₄v + a₅a)` is
//! `f_{n+1} + a₃ f_n + P u_n + Q v_n`, `P = a₀M + a₁C − a₃K`, `Q = a₂M + (1 − a₃)C` (the
//! `a₅ C a` term is zero when `γ = 2β`), and the corrector is `v_{n+1} = (2/Δt)(u_{n+1} − u_n) − v_n`
//! (subtract Newmark's two updates). Neither the six multiply-adds of its inputs nor the
//! acceleration's load and store: 7–8 % less time per run (session 22). Its price: the loads
//! of the step before beyond the constant ones (the contact forces) are handed over with each
//! new displacement ([`PartitionedRail::advance_in_place`]); `f_0 = K u₀` (at rest,
//! `v₀ = a₀ = 0`), so the first step is Newmark's. Other `γ, β` are solved sequentially.
//!
//! **One matrix product instead of two** (session 25). A rail's damping is
//! `C = αM + βK + D` (Rayleigh damping and the supports' dampers, `D` diagonal:
//! [`crate::assembly::DampingParts`]), so `K̂ = c_M M + d K + a₁ D` with `c_M = a₀ + a₁α`,
//! `d = 1 + a₁β`, and `K = (K̂ − c_M M − a₁D)/d`. Putting that into `P u + Q v` leaves
//! `K̂ w + M m + D e` with
//! * `w = ω_u u + ω_v v`, `ω_u = (a₁β − a₃)/d`, `ω_v = (1 − a₃)β/d`;
//! * `m = μ_u u + μ_v v`, `μ_u = c_M (1 − ω_u)`, `μ_v = a₂ + (1 − a₃)α − c_M ω_v`;
//! * `e = ε_u u + ε_v v`, `ε_u = a₁(1 − ω_u)`, `ε_v = 1 − a₃ − a₁ω_v`;
//!
//! so that `u_{n+1} = w + K̂⁻¹(f_{n+1} + a₃f_n + M m + D e)`: the `K̂ w` needs no solve. Each
//! row has one product with `M` (7 multiply-adds) instead of `P` and `Q` (14); `D e` is added
//! to the loads of the few rows with a damper, and `w` to each row as the backward pass
//! solves it (in the shadow of its chain; the partitions' first and last 3 rows after the
//! separators have read them). The time loop of the reference run took 0.85–0.87 × the
//! two-matrix form's (see the README's Performance). The algebra is exact; in floating point
//! `K̂` is not exactly `c_M M + d K + a₁D`, so the results move at rounding's level (the tests
//! below: one step within 1.1e-15 of the largest displacement of the sequential solve, 400
//! steps within the spread of rounding).
//! A structure without these parts (`Structure::damping_parts` `None`) is solved
//! sequentially.
//!
//! The operations are not those of [`NewmarkSystem`]'s sequential solve, so the results agree
//! with it to rounding, not bit for bit.

use super::newmark::NewmarkSettings;
#[cfg(any(doc, test))]
use super::newmark::NewmarkSystem;
use super::SolveError;
use crate::assembly::Structure;
#[cfg(target_arch = "x86_64")]
use crate::linalg::{Avx, Avx512};
use crate::linalg::{
    BandMatrix, BandPairOperator, LaneBand, LaneOps, LaneVector, Portable, ProductInputs, Scalar,
    LANES,
};

/// Most rows of a separator.
const SEPARATOR_ROWS: usize = 4;

/// A separator row's possible neighbours in the band, in the rail's order: the last 3 rows of
/// the partition above it, the separator's [`SEPARATOR_ROWS`] rows, the first 3 rows of the
/// partition below.
const NEIGHBOURS: usize = 3 + SEPARATOR_ROWS + 3;

/// Values at the separators' rows, "separator layout": row `k` of separator `p` (between
/// partitions `p` and `p + 1`) at lane `p` of vector `k`. Lane `LANES − 1` and the 4th row of
/// a 3-row separator are zero, in every value and coefficient, so that a step's separator work
/// is a few vector operations instead of scalar ones through index tables (same operations in
/// the same order, with exact zeros where a row has no such neighbour).
type Separators = [LaneVector; SEPARATOR_ROWS];

/// Values of a partition row for its first or last 3 rows, lane `p` partition `p`'s.
type EdgeRows = [LaneVector; 3];

/// A rail's Newmark system, advanced as [`NewmarkSystem::predict_and_solve`] and
/// [`NewmarkSystem::advance`] do, with its solve spread over the lanes (module docs).
#[derive(Debug, Clone)]
pub struct PartitionedRail {
    /// The partitions' `M` (its pair's second matrix zero, never used) and factors of `K̂`, and
    /// their state by rows.
    band: LaneBand,
    u: Vec<LaneVector>,
    v: Vec<LaneVector>,
    /// Rows per partition.
    rows: usize,
    /// `2/Δt`, and `a₃`, the weight of the step before's loads.
    rate: f64,
    previous_weight: f64,
    /// The separators' state.
    su: Separators,
    sv: Separators,
    /// The constant loads `(1 + a₃) g` of the lanes and the separators; those of the first
    /// step, `g + a₃ K u₀`; the loads of a step (the separators' couplings and the step
    /// before's contact forces added).
    base: Vec<LaneVector>,
    s_base: Separators,
    initial: Vec<LaneVector>,
    s_initial: Separators,
    load: Vec<LaneVector>,
    /// The step before's loads beyond the constant ones, `(place in x, a₃ × force [N])`.
    forces: Vec<(usize, f64)>,
    /// The one-matrix form's weights (module docs): `m = μ_u u + μ_v v`, `e = ε_u u + ε_v v`,
    /// `w = ω_u u + ω_v v`.
    inertia: (f64, f64),
    dampers_weights: (f64, f64),
    identity: (f64, f64),
    /// The dampers `D`, `(place in x, D_ii [N s/m])`.
    dampers: Vec<(usize, f64)>,
    /// `M` between each of the partitions' first 3 rows (`first[e][k]`, lane `p`) and row `k`
    /// of the separator above (zero for the first partition), and between their last 3 rows
    /// and the separator below (`last`).
    first: [[LaneVector; SEPARATOR_ROWS]; 3],
    last: [[LaneVector; SEPARATOR_ROWS]; 3],
    /// `(M, K̂)` between separator row `k` and each of its [`NEIGHBOURS`] (`band[k][t]`,
    /// separator layout; zero outside the band).
    band_at_separators: [[(LaneVector, LaneVector); NEIGHBOURS]; SEPARATOR_ROWS],
    /// `S⁻¹` by columns in the rail's order of the separator rows: where that row's
    /// right-hand side is in the separator layout (flattened), and the column in it. A product
    /// of independent sums held in registers, where a solve would be two chains.
    schur_inverse: Vec<(usize, Separators)>,
    /// The rows of the partitions where `Z_p` is not negligible, for the separators above and
    /// below.
    left_rows: std::ops::Range<usize>,
    right_rows: std::ops::Range<usize>,
    /// `Z_p = G_p K̂_ps` (module docs) by rows: `left[r][e]`, lane `p`, is row `r` of
    /// `K̂_pp⁻¹ e_e`, the response to a unit load on the partition's first rows `e = 0, 1, 2`
    /// (those the separator above couples to); `right` that of its last 3 rows.
    left: Vec<EdgeRows>,
    right: Vec<EdgeRows>,
    /// `K̂` between each of the partitions' first 3 rows and the separator above's rows
    /// (`first_khat[e][k]`, lane `p`), and between their last 3 rows and the separator below:
    /// `K̂_ps x_s`, the loads that `G_p` answers.
    first_khat: [[LaneVector; SEPARATOR_ROWS]; 3],
    last_khat: [[LaneVector; SEPARATOR_ROWS]; 3],
    /// The solution: the lanes' rows (`rows` lane vectors), then the separators' values
    /// (separator layout).
    x: Vec<LaneVector>,
    /// Where row `i` of the rail lives in `x` (flattened).
    slots: Vec<usize>,
    advanced: bool,
}

/// The two-vector Newmark update of one row of the lanes (module docs) and the inputs of its
/// product, `(u, v)`, for [`LaneBand::product_and_solve`].
struct TwoVectorUpdate<'a, O: LaneOps, const ADVANCE: bool> {
    o: O,
    rate: O::V,
    /// `(μ_u, μ_v)`: the product's input is `m = μ_u u + μ_v v`.
    inertia: (O::V, O::V),
    /// `(ω_u, ω_v)`: `w = ω_u u + ω_v v` is added to the solved rows.
    identity: (O::V, O::V),
    u: &'a mut [O::V],
    v: &'a mut [O::V],
}

impl<O: LaneOps, const ADVANCE: bool> ProductInputs<O::V> for TwoVectorUpdate<'_, O, ADVANCE> {
    const SECOND: bool = false;
    #[inline(always)]
    fn row(&mut self, j: usize, u1: O::V) -> (O::V, O::V) {
        let (u, v) = (self.u[j], self.v[j]);
        let (u, v) = if ADVANCE {
            let v1 = corrected(self.o, self.rate, (u, v), u1);
            (self.u[j], self.v[j]) = (u1, v1);
            (u1, v1)
        } else {
            (u, v)
        };
        let m = combined(self.o, self.inertia, (u, v));
        (m, m)
    }
    #[inline(always)]
    fn solved(&mut self, i: usize, s: O::V) -> O::V {
        self.o
            .add(s, combined(self.o, self.identity, (self.u[i], self.v[i])))
    }
}

/// `a u + b v` for the weights `(a, b)`.
#[inline(always)]
fn combined<O: LaneOps>(o: O, (a, b): (O::V, O::V), (u, v): (O::V, O::V)) -> O::V {
    o.mul_add(a, u, o.mul(b, v))
}

/// The two-vector corrector, `v₁ = (2/Δt)(u₁ − u) − v` (`rate = 2/Δt`).
#[inline(always)]
fn corrected<O: LaneOps>(o: O, rate: O::V, (u, v): (O::V, O::V), u1: O::V) -> O::V {
    o.sub(o.mul(rate, o.sub(u1, u)), v)
}

/// A lane vector as `O`'s registers.
#[inline(always)]
fn as_lanes<O: LaneOps>(x: LaneVector) -> O::V {
    bytemuck::cast(x)
}

/// `v` moved one lane up (lane `p` gets lane `p − 1`, lane 0 zero): at partition `p`, the
/// value of the separator above it.
#[inline(always)]
fn from_above(v: LaneVector) -> LaneVector {
    let a = v.to_array();
    let mut out = [0.0; LANES];
    out[1..].copy_from_slice(&a[..LANES - 1]);
    LaneVector::from(out)
}

/// `v` moved one lane down (lane `p` gets lane `p + 1`, the last lane zero): at separator
/// `p`, the value of the partition below it.
#[inline(always)]
fn from_below(v: LaneVector) -> LaneVector {
    let a = v.to_array();
    let mut out = [0.0; LANES];
    out[..LANES - 1].copy_from_slice(&a[1..]);
    LaneVector::from(out)
}

impl PartitionedRail {
    /// The structure at rest at `u0` (as [`NewmarkSystem::at_rest`]); `None` when the rail is
    /// too short to cut into [`LANES`] partitions of at least 8 rows, its half-bandwidth is
    /// not 3, or the scheme's `γ ≠ 2β` (module docs).
    pub fn at_rest(
        structure: &Structure,
        settings: NewmarkSettings,
        u0: &[f64],
    ) -> Result<Option<Self>, SolveError> {
        let n = u0.len();
        let b = structure.mass.bandwidth();
        // (Exact for the schemes users choose: ½ = 2 · ¼.)
        if settings.gamma() != 2.0 * settings.beta() {
            return Ok(None);
        }
        if b != 3 || structure.damping.bandwidth() != 3 || structure.stiffness.bandwidth() != 3 {
            return Ok(None);
        }
        let Some(parts) = &structure.damping_parts else {
            return Ok(None);
        };
        let min_sep = 3;
        let Some(rest) = n.checked_sub(min_sep * (LANES - 1)) else {
            return Ok(None);
        };
        let rows = rest / LANES;
        if rows < 8 {
            return Ok(None);
        }
        let extra = rest - rows * LANES; // < LANES: the first `extra` separators get a 4th row.
        let mut starts = [0; LANES];
        let mut separator_rows = Vec::new();
        // Separator `k` (between partitions `k` and `k + 1`) is
        // `separator_rows[separator_bounds[k]..separator_bounds[k + 1]]`.
        let mut separator_bounds = [0; LANES];
        let mut next = 0;
        for p in 0..LANES {
            starts[p] = next;
            next += rows;
            if p + 1 < LANES {
                let size = min_sep + usize::from(p < extra);
                separator_rows.extend(next..next + size);
                next += size;
                separator_bounds[p + 1] = separator_rows.len();
            }
        }
        debug_assert_eq!(next, n);
        let c = settings.coefficients();
        let effective = settings.effective_matrix(structure);
        // The one-matrix form's weights (module docs).
        let (alpha, beta) = (parts.alpha, parts.beta);
        let (inertia_weight, d) = (c[0] + c[1] * alpha, 1.0 + c[1] * beta);
        let identity = ((c[1] * beta - c[3]) / d, (1.0 - c[3]) * beta / d);
        let inertia = (
            inertia_weight * (1.0 - identity.0),
            c[2] + (1.0 - c[3]) * alpha - inertia_weight * identity.1,
        );
        let dampers_weights = (c[1] * (1.0 - identity.0), (1.0 - c[3]) - c[1] * identity.1);
        let (m, k) = (&structure.mass, &structure.stiffness);
        let none = BandMatrix::zeros(rows, 3);
        let products: Vec<BandPairOperator> = starts
            .iter()
            .map(|&s| BandPairOperator::new(&m.block(s..s + rows), &none))
            .collect();
        let factors = starts
            .iter()
            .map(|&s| effective.block(s..s + rows).factorize())
            .collect::<Result<Vec<_>, _>>()?;
        let Some(band) = LaneBand::new(std::array::from_fn(|p| (&products[p], &factors[p]))) else {
            return Ok(None);
        };
        // f₀ = K u₀: the loads the state at rest is in equilibrium with.
        let f0: Vec<f64> = (0..n)
            .map(|i| {
                (i.saturating_sub(3)..(i + 4).min(n))
                    .map(|j| k.get(i, j) * u0[j])
                    .sum()
            })
            .collect();
        // Separator row `j` (in the rail's order) is row `k` of separator `p`: `(p, k)`.
        let ns = separator_rows.len();
        let sep_of: Vec<(usize, usize)> = (0..ns)
            .map(|j| {
                let p = (0..LANES - 1)
                    .find(|&p| j < separator_bounds[p + 1])
                    .expect("every separator row belongs to a separator");
                (p, j - separator_bounds[p])
            })
            .collect();
        let flat = |(p, k): (usize, usize)| k * LANES + p;
        // The natural row of separator `p`'s row `k`, if it has one.
        let separator_row = |p: usize, k: usize| {
            (p + 1 < LANES && separator_bounds[p] + k < separator_bounds[p + 1])
                .then(|| separator_rows[separator_bounds[p] + k])
        };
        let mut slots = vec![0; n];
        for (p, &s) in starts.iter().enumerate() {
            for r in 0..rows {
                slots[s + r] = r * LANES + p;
            }
        }
        for (j, &i) in separator_rows.iter().enumerate() {
            slots[i] = rows * LANES + flat(sep_of[j]);
        }
        let lane_vector =
            |f: &dyn Fn(usize) -> f64| LaneVector::from(std::array::from_fn::<f64, LANES, _>(f));
        let separators = |f: &dyn Fn(usize, usize) -> f64| -> Separators {
            std::array::from_fn(|k| lane_vector(&|p| f(p, k)))
        };
        // The partitions' edge rows and the separators they neighbour.
        // (Zero outside the band.)
        let couplings = |matrix: &BandMatrix,
                         row: &dyn Fn(usize) -> usize,
                         sep: &dyn Fn(usize, usize) -> Option<usize>| {
            std::array::from_fn(|e| {
                std::array::from_fn(|k| {
                    lane_vector(&|p| sep(p, k).map_or(0.0, |j| matrix.get(starts[p] + row(e), j)))
                })
            })
        };
        let above = |p: usize, k: usize| p.checked_sub(1).and_then(|a| separator_row(a, k));
        let first = couplings(m, &|e| e, &above);
        let last = couplings(m, &|e| rows - 3 + e, &separator_row);
        let first_khat = couplings(&effective, &|e| e, &above);
        let last_khat = couplings(&effective, &|e| rows - 3 + e, &separator_row);
        // Separator `p`'s neighbours in the rail's order.
        let neighbour = |p: usize, t: usize| match t {
            0..3 => Some(starts[p] + rows - 3 + t),
            3..7 => separator_row(p, t - 3),
            _ => (p + 1 < LANES).then(|| starts[p + 1] + t - 7),
        };
        let band_at_separators = std::array::from_fn(|k| {
            std::array::from_fn(|t| {
                let at = |m: &BandMatrix, p: usize| match (separator_row(p, k), neighbour(p, t)) {
                    (Some(i), Some(j)) => m.get(i, j),
                    _ => 0.0,
                };
                (
                    lane_vector(&|p| at(m, p)),
                    lane_vector(&|p| at(&effective, p)),
                )
            })
        });
        // Z_p and the Schur complement.
        let mut left = vec![[LaneVector::ZERO; SEPARATOR_ROWS]; rows];
        let mut right = vec![[LaneVector::ZERO; SEPARATOR_ROWS]; rows];
        let mut schur_dense = vec![vec![0.0; ns]; ns];
        for (a, &i) in separator_rows.iter().enumerate() {
            for (bb, &j) in separator_rows.iter().enumerate() {
                schur_dense[a][bb] = effective.get(i, j);
            }
        }
        for (p, factor) in factors.iter().enumerate() {
            let s = starts[p];
            let sides = [
                (p > 0).then(|| separator_bounds[p - 1]..separator_bounds[p]),
                (p + 1 < LANES).then(|| separator_bounds[p]..separator_bounds[p + 1]),
            ];
            for (side, range) in sides.into_iter().enumerate() {
                let Some(range) = range else { continue };
                for (k, sep) in range.clone().enumerate() {
                    let j = separator_rows[sep];
                    let mut z: Vec<f64> = (0..rows).map(|r| effective.get(s + r, j)).collect();
                    factor.solve_in_place(&mut z);
                    let target = if side == 0 { &mut left } else { &mut right };
                    for r in 0..rows {
                        bytemuck::cast_mut::<_, [f64; LANES]>(&mut target[r][k])[p] = z[r];
                    }
                    // S[a][sep] −= Σ_r K̂[a][s + r] z[r], for the separator rows `a`.
                    // (Only the partition's rows within the band of `i` count.)
                    for (a, &i) in separator_rows.iter().enumerate() {
                        let near = i.saturating_sub(3).max(s)..(i + 4).min(s + rows);
                        let dot: f64 = near.map(|j| effective.get(i, j) * z[j - s]).sum();
                        schur_dense[a][sep] -= dot;
                    }
                }
            }
        }
        // G_p: the partitions' responses to unit loads on their first and last 3 rows.
        let mut g_left = vec![[LaneVector::ZERO; 3]; rows];
        let mut g_right = vec![[LaneVector::ZERO; 3]; rows];
        for (p, factor) in factors.iter().enumerate() {
            let sides = [
                (p > 0, 0, &mut g_left),
                (p + 1 < LANES, rows - 3, &mut g_right),
            ];
            for (_, offset, target) in sides.into_iter().filter(|side| side.0) {
                for e in 0..3 {
                    let mut g = vec![0.0; rows];
                    g[offset + e] = 1.0;
                    factor.solve_in_place(&mut g);
                    for (row, &value) in target.iter_mut().zip(&g) {
                        bytemuck::cast_mut::<_, [f64; LANES]>(&mut row[e])[p] = value;
                    }
                }
            }
        }
        let mut schur = BandMatrix::zeros(ns, ns.saturating_sub(1));
        for a in 0..ns {
            for bb in 0..=a {
                schur.add(a, bb, 0.5 * (schur_dense[a][bb] + schur_dense[bb][a]));
            }
        }
        let schur = schur.factorize()?;
        let schur_inverse = (0..ns)
            .map(|j| {
                let mut column = vec![0.0; ns];
                column[j] = 1.0;
                schur.solve_in_place(&mut column);
                let mut out = [LaneVector::ZERO; SEPARATOR_ROWS];
                let values: &mut [f64] = bytemuck::cast_slice_mut(&mut out);
                for (a, &value) in column.iter().enumerate() {
                    values[flat(sep_of[a])] = value;
                }
                (flat(sep_of[j]), out)
            })
            .collect();
        // Z_p decays away from its separator; rows where every entry is below 1e-17 of the
        // largest change x by less than 1e-17 of x_s, a tenth of rounding's half unit
        // (1.1e-16).
        let largest = |z: &[Separators]| {
            z.iter()
                .flatten()
                .flat_map(|v| v.to_array())
                .fold(0.0_f64, |m, x| m.max(x.abs()))
        };
        let significant = |z: &[Separators], r: usize, of: f64| {
            z[r].iter()
                .flat_map(|v| v.to_array())
                .any(|x| x.abs() > 1e-17 * of)
        };
        let (of_left, of_right) = (largest(&left), largest(&right));
        let left_end = (0..rows)
            .rev()
            .find(|&r| significant(&left, r, of_left))
            .map_or(0, |r| r + 1);
        let right_start = (0..rows)
            .find(|&r| significant(&right, r, of_right))
            .unwrap_or(rows);
        let lanes_of = |f: &dyn Fn(usize) -> f64| -> Vec<LaneVector> {
            (0..rows)
                .map(|r| lane_vector(&|p| f(starts[p] + r)))
                .collect()
        };
        let g = &structure.gravity_load;
        let base_of = |i: usize| (1.0 + c[3]) * g[i];
        let initial_of = |i: usize| g[i] + c[3] * f0[i];
        let at_separators =
            |f: &dyn Fn(usize) -> f64| separators(&|p, k| separator_row(p, k).map_or(0.0, f));
        let initial = lanes_of(&initial_of);
        Ok(Some(Self {
            band,
            u: lanes_of(&|i| u0[i]),
            v: vec![LaneVector::ZERO; rows],
            rows,
            rate: 2.0 / settings.time_step(),
            previous_weight: c[3],
            su: at_separators(&|i| u0[i]),
            sv: [LaneVector::ZERO; SEPARATOR_ROWS],
            base: lanes_of(&base_of),
            s_base: at_separators(&base_of),
            s_initial: at_separators(&initial_of),
            load: initial.clone(),
            initial,
            forces: Vec::with_capacity(64),
            inertia,
            dampers_weights,
            identity,
            dampers: parts.dampers.iter().map(|&(i, c)| (slots[i], c)).collect(),
            first,
            last,
            band_at_separators,
            schur_inverse,
            left_rows: 0..left_end,
            right_rows: right_start..rows,
            left: g_left,
            right: g_right,
            first_khat,
            last_khat,
            x: vec![LaneVector::ZERO; rows + SEPARATOR_ROWS],
            slots,
            advanced: false,
        }))
    }

    /// `x ← K̂⁻¹ r̂` for the constant loads, as [`NewmarkSystem::predict_and_solve`] (to
    /// rounding), in the rail's numbering: [`Self::predict_and_solve_in_place`] and a copy.
    pub fn predict_and_solve(&mut self, x: &mut [f64]) {
        self.predict_and_solve_in_place();
        let (solution, slots) = self.solution();
        for (x, &slot) in x.iter_mut().zip(slots) {
            *x = solution[slot];
        }
    }

    /// Accepts `u₁`, in the rail's numbering, as the new displacement, with the loads it
    /// carries beyond the constant ones: a copy and [`Self::advance_in_place`].
    pub fn advance(
        &mut self,
        new_displacement: &[f64],
        loads: impl IntoIterator<Item = (usize, f64)>,
    ) {
        let flat: &mut [f64] = bytemuck::cast_slice_mut(&mut self.x);
        for (&u, &slot) in new_displacement.iter().zip(&self.slots) {
            flat[slot] = u;
        }
        self.advance_in_place(loads);
    }

    /// Rows of each partition (lane).
    pub fn rows_per_partition(&self) -> usize {
        self.rows
    }

    /// The solution of the last step, laid out as the lanes hold it, and where row `i` of the
    /// rail is in it (`slots[i]`). Change it before [`Self::advance_in_place`] to add the
    /// response to the contact forces.
    pub fn solution(&mut self) -> (&mut [f64], &[usize]) {
        (bytemuck::cast_slice_mut(&mut self.x), &self.slots)
    }

    /// `K̂⁻¹ r̂` for the constant loads and those handed over with the last displacement, into
    /// [`Self::solution`]. Allocates nothing.
    pub fn predict_and_solve_in_place(&mut self) {
        self.dispatch::<false>();
    }

    /// Accepts [`Self::solution`] as the new displacement, as [`NewmarkSystem::advance`]
    /// (the lanes' rows are corrected inside the next step). `loads` are the loads `(rail
    /// row, value [N])` beyond the constant ones that it carries: the contact forces on
    /// their DOFs (`f · N(x)`), as added to the solution by their unit responses. The
    /// two-vector form needs them at the next step (module docs); a displacement changed
    /// without its loads would be taken for a free motion.
    pub fn advance_in_place(&mut self, loads: impl IntoIterator<Item = (usize, f64)>) {
        self.hand_over(loads);
        self.dispatch::<true>();
    }

    /// Keeps the loads of [`Self::advance_in_place`] for the next step, in the lanes'
    /// numbering and weighted by `a₃`.
    fn hand_over(&mut self, loads: impl IntoIterator<Item = (usize, f64)>) {
        let weight = self.previous_weight;
        self.forces.clear();
        self.forces
            .extend(loads.into_iter().map(|(i, f)| (self.slots[i], weight * f)));
    }

    /// [`Self::advance_with`] (`ADVANCE`) or [`Self::predict_and_solve_with`] with the widest
    /// lane arithmetic the processor has.
    fn dispatch<const ADVANCE: bool>(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if let Some(o) = Avx512::detect() {
            #[target_feature(enable = "avx512f,fma")]
            fn with<const ADVANCE: bool>(this: &mut PartitionedRail, o: Avx512) {
                this.step_with::<_, ADVANCE>(o);
            }
            // SAFETY: the processor has AVX-512F (and so FMA).
            return unsafe { with::<ADVANCE>(self, o) };
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(o) = Avx::detect() {
            #[target_feature(enable = "avx,fma")]
            fn with<const ADVANCE: bool>(this: &mut PartitionedRail, o: Avx) {
                this.step_with::<_, ADVANCE>(o);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with::<ADVANCE>(self, o) };
        }
        self.step_with::<_, ADVANCE>(Portable);
    }

    #[inline(always)]
    fn step_with<O: LaneOps, const ADVANCE: bool>(&mut self, o: O) {
        if ADVANCE {
            self.advance_with(o);
        } else {
            self.predict_and_solve_with(o);
        }
    }

    #[inline(always)]
    fn predict_and_solve_with<O: LaneOps>(&mut self, o: O) {
        // (Loops and functions, not closures: a closure is not compiled with this function's
        // instruction set.)
        let v = as_lanes::<O>;
        let rows = self.rows;
        // The step's own loads: the constant ones (the first step's), and the step before's
        // contact forces.
        let (own, s_own) = if self.advanced {
            (&self.base, self.s_base)
        } else {
            (&self.initial, self.s_initial)
        };
        let mut s_load = s_own;
        for e in 0..3 {
            (self.load[e], self.load[rows - 3 + e]) = (own[e], own[rows - 3 + e]);
        }
        {
            let load: &mut [f64] = bytemuck::cast_slice_mut(&mut self.load);
            let s_load: &mut [f64] = bytemuck::cast_slice_mut(&mut s_load);
            for &(slot, f) in &self.forces {
                match slot.checked_sub(rows * LANES) {
                    None => load[slot] += f,
                    Some(s) => s_load[s] += f,
                }
            }
            // The dampers' `D e`, from the state of this step (the lanes' rows' new state
            // as the pass below computes it).
            let (x, u, vel) = (
                bytemuck::cast_slice::<_, f64>(&self.x),
                bytemuck::cast_slice::<_, f64>(&self.u),
                bytemuck::cast_slice::<_, f64>(&self.v),
            );
            let (su, sv) = (
                bytemuck::cast_slice::<_, f64>(&self.su),
                bytemuck::cast_slice::<_, f64>(&self.sv),
            );
            let (eu, ev) = self.dampers_weights;
            for &(slot, c) in &self.dampers {
                match slot.checked_sub(rows * LANES) {
                    None => {
                        let (u, v) = if self.advanced {
                            let u1 = x[slot];
                            (u1, corrected(Scalar, self.rate, (u[slot], vel[slot]), u1))
                        } else {
                            (u[slot], vel[slot])
                        };
                        load[slot] += c * (eu * u + ev * v);
                    }
                    Some(s) => s_load[s] += c * (eu * su[s] + ev * sv[s]),
                }
            }
        }
        // The separators' couplings into the lanes' edge rows' loads.
        let inertia = (o.splat(self.inertia.0), o.splat(self.inertia.1));
        let mut sm = [LaneVector::ZERO; SEPARATOR_ROWS];
        let mut sm_above = [LaneVector::ZERO; SEPARATOR_ROWS];
        for k in 0..SEPARATOR_ROWS {
            sm[k] = bytemuck::cast(combined(o, inertia, (v(self.su[k]), v(self.sv[k]))));
            sm_above[k] = from_above(sm[k]);
        }
        for e in 0..3 {
            let (mut first, mut last) = (v(self.load[e]), v(self.load[rows - 3 + e]));
            for k in 0..SEPARATOR_ROWS {
                first = o.mul_add(v(self.first[e][k]), v(sm_above[k]), first);
                last = o.mul_add(v(self.last[e][k]), v(sm[k]), last);
            }
            self.load[e] = bytemuck::cast(first);
            self.load[rows - 3 + e] = bytemuck::cast(last);
        }
        let x: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.x[..rows]);
        let load: &[O::V] = bytemuck::cast_slice(&self.load);
        let (u, vel): (&mut [O::V], &mut [O::V]) = (
            bytemuck::cast_slice_mut(&mut self.u),
            bytemuck::cast_slice_mut(&mut self.v),
        );
        let rate = o.splat(self.rate);
        let identity = (o.splat(self.identity.0), o.splat(self.identity.1));
        // (Checked once here, not at each row's read.)
        assert!(u.len() == x.len() && vel.len() == x.len());
        if self.advanced {
            let inputs = TwoVectorUpdate::<O, true> {
                o,
                rate,
                inertia,
                identity,
                u,
                v: vel,
            };
            self.band.product_and_solve(o, x, load, inputs);
        } else {
            let inputs = TwoVectorUpdate::<O, false> {
                o,
                rate,
                inertia,
                identity,
                u,
                v: vel,
            };
            self.band.product_and_solve(o, x, load, inputs);
        }
        // The contact forces' and dampers' rows back to the constant loads.
        for &(slot, _) in self.forces.iter().chain(&self.dampers) {
            if slot < rows * LANES {
                let r = slot / LANES;
                self.load[r] = own[r];
            }
        }
        // The separators' neighbours' state and partial solution `y` (zero at the
        // separators), in the rail's order, at the separator's lane.
        let (u, vel) = (&self.u, &self.v);
        let mut nm = [o.zero(); NEIGHBOURS];
        let mut ny = [o.zero(); NEIGHBOURS];
        for t in 0..3 {
            let r = rows - 3 + t;
            nm[t] = combined(o, inertia, (v(u[r]), v(vel[r])));
            ny[t] = v(self.x[r]);
            let r = t;
            let below = combined(o, inertia, (v(u[r]), v(vel[r])));
            nm[7 + t] = v(from_below(bytemuck::cast(below)));
            ny[7 + t] = v(from_below(self.x[r]));
        }
        for k in 0..SEPARATOR_ROWS {
            nm[3 + k] = v(sm[k]);
        }
        // The separators' right-hand side, less the partitions' part: two sums side by side,
        // not one chain.
        let mut rhs = [LaneVector::ZERO; SEPARATOR_ROWS];
        for (k, rhs) in rhs.iter_mut().enumerate() {
            let (mut fm, mut fk) = (v(s_load[k]), o.zero());
            for t in 0..NEIGHBOURS {
                let (mass, khat) = self.band_at_separators[k][t];
                fm = o.mul_add(v(mass), nm[t], fm);
                if !(3..7).contains(&t) {
                    fk = o.mul_add(v(khat), ny[t], fk);
                }
            }
            *rhs = bytemuck::cast(o.sub(fm, fk));
        }
        let rhs: &[f64] = bytemuck::cast_slice(&rhs);
        // Two sums per row, the columns taken in pairs: half the chain's length.
        let (mut even, mut odd) = ([o.zero(); SEPARATOR_ROWS], [o.zero(); SEPARATOR_ROWS]);
        for pair in self.schur_inverse.chunks(2) {
            for (sums, (source, column)) in [&mut even, &mut odd].into_iter().zip(pair) {
                let b = o.splat(rhs[*source]);
                for (sum, &s) in sums.iter_mut().zip(column) {
                    *sum = o.mul_add(v(s), b, *sum);
                }
            }
        }
        let mut sx = even;
        for (sx, odd) in sx.iter_mut().zip(odd) {
            *sx = o.add(*sx, odd);
        }
        // x_p = y_p − Z_p x_s = y_p − G_p (K̂_ps x_s).
        let mut sx_above = [o.zero(); SEPARATOR_ROWS];
        for k in 0..SEPARATOR_ROWS {
            sx_above[k] = v(from_above(bytemuck::cast(sx[k])));
        }
        let (c_left, c_right) = (
            edge_loads(o, &self.first_khat, &sx_above),
            edge_loads(o, &self.last_khat, &sx),
        );
        let (x, tail) = self.x.split_at_mut(rows);
        let x: &mut [O::V] = bytemuck::cast_slice_mut(x);
        subtract_spike(o, x, &self.left, c_left, self.left_rows.clone());
        subtract_spike(o, x, &self.right, c_right, self.right_rows.clone());
        // x += w, the part of the solution that needs no solve, on the rows the pass left
        // out (the separators read them without it above).
        let (u, vel): (&[O::V], &[O::V]) =
            (bytemuck::cast_slice(&self.u), bytemuck::cast_slice(&self.v));
        for r in (0..3).chain(rows - 3..rows) {
            x[r] = o.add(x[r], combined(o, identity, (u[r], vel[r])));
        }
        for (k, (tail, &sx)) in tail.iter_mut().zip(&sx).enumerate() {
            let w = combined(o, identity, (v(self.su[k]), v(self.sv[k])));
            *tail = bytemuck::cast(o.add(sx, w));
        }
    }

    #[inline(always)]
    fn advance_with<O: LaneOps>(&mut self, o: O) {
        let v = as_lanes::<O>;
        let rate = o.splat(self.rate);
        for k in 0..SEPARATOR_ROWS {
            let u1 = self.x[self.rows + k];
            let v1 = corrected(o, rate, (v(self.su[k]), v(self.sv[k])), v(u1));
            self.sv[k] = bytemuck::cast(v1);
            self.su[k] = u1;
        }
        if !self.advanced {
            self.load.clone_from(&self.base);
        }
        self.advanced = true;
    }
}

/// `K̂_ps x_s` at the partitions' 3 rows next to a separator: `khat` their couplings to its
/// rows, `xs` its solution. (A function, not a closure: a closure is not compiled with the
/// kernel's instruction set.)
#[inline(always)]
fn edge_loads<O: LaneOps>(
    o: O,
    khat: &[[LaneVector; SEPARATOR_ROWS]; 3],
    xs: &[O::V; SEPARATOR_ROWS],
) -> [O::V; 3] {
    let v = as_lanes::<O>;
    let mut c = [o.zero(); 3];
    for (c, khat) in c.iter_mut().zip(khat) {
        let (mut even, mut odd) = (o.mul(v(khat[0]), xs[0]), o.mul(v(khat[1]), xs[1]));
        even = o.mul_add(v(khat[2]), xs[2], even);
        odd = o.mul_add(v(khat[3]), xs[3], odd);
        *c = o.add(even, odd);
    }
    c
}

/// `x[r] −= Σ_e g[r][e] c[e]` for the rows `rows`, `g` the rows of `G_p` at one end of the
/// partitions and `c` the loads `K̂_ps x_s` of the separator there, lane by lane.
#[inline(always)]
fn subtract_spike<O: LaneOps>(
    o: O,
    x: &mut [O::V],
    g: &[EdgeRows],
    c: [O::V; 3],
    rows: std::ops::Range<usize>,
) {
    for (x, g) in x[rows.clone()].iter_mut().zip(&g[rows]) {
        let g: [O::V; 3] = bytemuck::cast(*g);
        // Two chains, not one: the rows' sums are short, their latency would show.
        let (mut even, odd) = (o.mul_sub(*x, g[0], c[0]), o.mul(g[1], c[1]));
        even = o.mul_sub(even, g[2], c[2]);
        *x = o.sub(even, odd);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::RailModel;
    use crate::case::Case;
    #[cfg(target_arch = "x86_64")]
    use crate::linalg::kernel_not_compared;

    /// Steps of the reference rail from `u0`, pushed by a force that moves along it as the
    /// contact does; the displacements of every step.
    fn steps(mut step: impl FnMut(&mut [f64], bool), n: usize, count: usize) -> Vec<Vec<f64>> {
        let mut x = vec![0.0; n];
        (0..count)
            .map(|k| {
                step(&mut x, false);
                x[pushed_row(k, n)] += PUSH;
                step(&mut x, true);
                x.clone()
            })
            .collect()
    }

    /// The displacement change of each step, at row [`pushed_row`] [m].
    const PUSH: f64 = -1e-4;

    /// The row pushed at step `k` of a rail of `n` rows.
    fn pushed_row(k: usize, n: usize) -> usize {
        (k * 3) % n
    }

    /// The row pushed at a step and the loads that push carries.
    type Pushed = (usize, Vec<(usize, f64)>);

    /// Step `k`'s push and its loads, for the partitioned rail, which takes each step's loads
    /// beyond the constant ones with its new displacement: the displacement change `δ e_r` is
    /// the response to `K̂ δ e_r` (`effective` is `K̂`).
    fn pushed(effective: &BandMatrix, n: usize, k: usize) -> Pushed {
        let r = pushed_row(k, n);
        let rows = r.saturating_sub(3)..(r + 4).min(n);
        (r, rows.map(|i| (i, effective.get(i, r) * PUSH)).collect())
    }

    /// Largest difference of two runs of steps, relative to the largest displacement.
    fn difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        let scale = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        let d = a.iter().flatten().zip(b.iter().flatten());
        d.fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    /// Against the sequential solve (the independent reference: `BandLdlt` on the whole
    /// rail): one step agrees to rounding, and 400 steps differ from it by no more than the
    /// sequential solve of the same rail numbered from its other end does (another order of
    /// elimination, as valid: the spread of rounding).
    /// Leaving out the separators' correction (`x_p = y_p − Z_p x_s`) gives 8e-2 at the
    /// first step.
    #[test]
    fn partitioned_steps_agree_with_the_sequential_solve_to_rounding() {
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
        // Measured: 1.8e-12 (1.7e-12 before `Z_p`'s rank-3 form, session 27; 3.0e-12 with
        // two matrices, session 22; 1.5e-12 with the
        // three-vector Newmark of session 20), and 3.4e-12 from the other end; 1.5e-1 when
        // the pushes' loads are not handed over.
        assert_agrees(&Case::reference(), settings, 1.0, "the reference rail");
    }

    /// The same on rails cut otherwise (the reference rail's 602 rows give 5 separators of 4
    /// rows and 2 of 3): all 7 of 4 rows (no zero row in the separator layout), 1 of 4 rows
    /// and 3 of 4, with partitions of 26–31 rows. (`n = 2 (spans · elements + 1)` rows, so
    /// `(n − 21) mod 8`, the number of 4-row separators, is odd.)
    #[test]
    fn partitioned_steps_agree_on_rails_with_other_separators() {
        let mut fours = Vec::new();
        for spans in [13, 14, 15] {
            let mut tree = crate::case::CaseTree::reference();
            for set in [
                format!("line.n_spans={spans}"),
                "line.elements_per_span=9".into(),
                "evaluation.first_span=1".into(),
                "evaluation.last_span=2".into(),
            ] {
                tree.set_assignment(&set).unwrap();
            }
            let case = tree.build().unwrap();
            let n = 2 * (spans * 9 + 1);
            fours.push((n - 3 * (LANES - 1)) % LANES);
            let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
            assert_agrees(&case, settings, 1.0, &format!("{spans} spans"));
        }
        assert_eq!(fours, [7, 1, 3]);
    }

    /// Another scheme with `γ = 2β`, `γ = 0.6`, `β = 0.3` (numerically damped): the
    /// two-vector form's `a₃ = 1/(2β) − 1 = 2/3` weighs the step before's loads and enters
    /// `P` and `Q`, where average acceleration's `a₃ = 1` would hide a wrong weight. The
    /// bound is the spread of rounding's order (10 × that of the rail numbered from its other
    /// end): the two-vector form is other arithmetic than the sequential three-vector one, not
    /// only another order of elimination. Measured: 1.8e-12 (1.9e-12 before `Z_p`'s
    /// rank-3 form, 1.6e-12 with two matrices)
    /// against 1.2e-12; with the weight of average acceleration (`a₃ = 1`) for the step
    /// before's loads instead, 5.1e-2. Schemes with `γ ≠ 2β` are not partitioned.
    #[test]
    fn partitioned_steps_agree_for_another_scheme_with_gamma_twice_beta() {
        let case = Case::reference();
        let settings = NewmarkSettings::new(5e-4, 0.6, 0.3).unwrap();
        assert_agrees(&case, settings, 10.0, "γ = 0.6, β = 0.3");
        let rail = RailModel::vertical_from_case(&case).unwrap();
        let n = rail.structure.mass.size();
        let other = NewmarkSettings::new(5e-4, 0.6, 0.31).unwrap();
        let parts = PartitionedRail::at_rest(&rail.structure, other, &vec![0.0; n]).unwrap();
        assert!(parts.is_none());
    }

    /// With dampers on the supports (`D` of the module docs, added to the loads of their
    /// rows), on rows of the partitions and of the separators. Measured: one step 9.8e-16,
    /// 400 steps 2.0e-12 (2.1e-12 before `Z_p`'s rank-3 form) against 2.3e-12 from the
    /// other end; without the dampers' loads on the
    /// partitions' rows, 6.0e-3 at the first step, without those on the separators' 1.9e-3.
    #[test]
    fn partitioned_steps_agree_with_dampers_on_the_supports() {
        let mut tree = crate::case::CaseTree::reference();
        tree.set_assignment("supports.damping=35").unwrap();
        let case = tree.build().unwrap();
        let rail = RailModel::vertical_from_case(&case).unwrap();
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let n = rail.structure.mass.size();
        let parts = PartitionedRail::at_rest(&rail.structure, settings, &vec![0.0; n])
            .unwrap()
            .unwrap();
        let at_separators = |(slot, _): &&(usize, f64)| slot >= &(parts.rows * LANES);
        assert_eq!(parts.dampers.len(), rail.mesh.support_nodes.len());
        assert!(parts.dampers.iter().any(|d| at_separators(&d)));
        assert!(!parts.dampers.iter().all(|d| at_separators(&d)));
        assert_agrees(&case, settings, 1.0, "dampers");
    }

    /// The three lane arithmetics give the same bits, step after step: the tests above run
    /// the widest this processor has (AVX-512 here), and a processor with AVX2 only (or
    /// none) runs the others, whose first pass is another loop (`first_pass_by_rows`: the
    /// product row by row, not in the ring). The operations and their order are the same,
    /// so are the bits. On the reference rail and on one with dampers on its supports (the
    /// dampers' loads); 60 steps, each pushed as in [`steps`].
    #[test]
    fn partitioned_steps_give_the_same_bits_in_every_lane_arithmetic() {
        let mut tree = crate::case::CaseTree::reference();
        tree.set_assignment("supports.damping=35").unwrap();
        for case in [Case::reference(), tree.build().unwrap()] {
            let rail = RailModel::vertical_from_case(&case).unwrap();
            let s = &rail.structure;
            let n = s.mass.size();
            let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
            let u0: Vec<f64> = (0..n).map(|i| 1e-3 * (0.1 * i as f64).sin()).collect();
            let parts = PartitionedRail::at_rest(s, settings, &u0).unwrap().unwrap();
            let effective = settings.effective_matrix(s);
            let columns: Vec<_> = (0..60).map(|k| pushed(&effective, n, k)).collect();
            let portable = bits_of_steps(Portable, parts.clone(), &columns);
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx,fma")]
                fn avx(o: Avx, p: PartitionedRail, c: &[Pushed]) -> Vec<u64> {
                    bits_of_steps(o, p, c)
                }
                #[target_feature(enable = "avx512f,fma")]
                fn avx512(o: Avx512, p: PartitionedRail, c: &[Pushed]) -> Vec<u64> {
                    bits_of_steps(o, p, c)
                }
                let same = |bits: Vec<u64>, what: &str| {
                    let first = bits.iter().zip(&portable).position(|(a, b)| a != b);
                    assert_eq!(first, None, "{what}: first value differing from portable's");
                    assert_eq!(bits.len(), portable.len());
                };
                match Avx::detect() {
                    // SAFETY: the processor has AVX and FMA.
                    Some(o) => same(unsafe { avx(o, parts.clone(), &columns) }, "AVX"),
                    None => kernel_not_compared("AVX + FMA", "ROCS_REQUIRE_AVX"),
                }
                match Avx512::detect() {
                    // SAFETY: the processor has AVX-512F (and so FMA).
                    Some(o) => same(unsafe { avx512(o, parts.clone(), &columns) }, "AVX-512"),
                    None => kernel_not_compared("AVX-512", "ROCS_REQUIRE_AVX512"),
                }
            }
        }
    }

    /// The bits of the solution after each step of `parts` with the arithmetic `o`, then of
    /// its displacement and velocity.
    #[inline(always)]
    fn bits_of_steps<O: LaneOps>(o: O, mut parts: PartitionedRail, pushes: &[Pushed]) -> Vec<u64> {
        let mut bits = Vec::new();
        for (r, loads) in pushes {
            parts.step_with::<O, false>(o);
            let (solution, slots) = parts.solution();
            solution[slots[*r]] += PUSH;
            bits.extend(solution.iter().map(|x| x.to_bits()));
            parts.hand_over(loads.iter().copied());
            parts.step_with::<O, true>(o);
        }
        for values in [&parts.u, &parts.v] {
            bits.extend(bytemuck::cast_slice::<_, u64>(values));
        }
        bits
    }

    /// One step within [`one_step_bound`] of the sequential solve, and 400 steps within
    /// `spread` times the difference of the rail numbered from its other end ([`agreement`]).
    fn assert_agrees(case: &Case, settings: NewmarkSettings, spread: f64, what: &str) {
        let (first, ours, rounding) = agreement(case, settings);
        let bound = one_step_bound(case, settings);
        assert!(
            first < bound,
            "{what}, one step: {first:e} (bound {bound:e})"
        );
        assert!(
            ours <= spread * rounding,
            "{what}, 400 steps: {ours:e}, against {rounding:e} for the rail numbered from its \
             other end"
        );
    }

    /// One step's largest difference from the sequential solve allowed: the two-matrix form's
    /// bound (1e-15 of the largest displacement; it measured 6.5e-16–7.6e-16 on these rails)
    /// times `1 + |ω_u|`, since the solve's part of the solution is `u − w` (module docs), up
    /// to `1 + |ω_u|` times `u` (1.43 on the reference case), and `w` adds its own rounding.
    /// Measured with the one-matrix form: 6.5e-16–1.08e-15 (8.7e-16–1.08e-15 with `Z_p`'s
    /// rank-3 form).
    fn one_step_bound(case: &Case, settings: NewmarkSettings) -> f64 {
        let c = settings.coefficients();
        let beta = case.damping.beta;
        1e-15 * (1.0 + ((c[1] * beta - c[3]) / (1.0 + c[1] * beta)).abs())
    }

    /// One step's and 400 steps' largest difference from the sequential solve, and the
    /// difference of the sequential solve of the rail numbered from its other end.
    fn agreement(case: &Case, settings: NewmarkSettings) -> (f64, f64, f64) {
        let rail = RailModel::vertical_from_case(case).unwrap();
        let s = &rail.structure;
        let n = s.mass.size();
        let u0: Vec<f64> = (0..n).map(|i| 1e-3 * (0.1 * i as f64).sin()).collect();
        let sequential = |s: &Structure, u0: Vec<f64>, count| {
            let mut one = NewmarkSystem::at_rest(s, settings, u0).unwrap();
            steps(
                |x, advance| match advance {
                    false => one.predict_and_solve(&s.gravity_load, x),
                    true => one.advance(x),
                },
                n,
                count,
            )
        };
        let flip = |m: &BandMatrix| {
            let mut out = BandMatrix::zeros(n, 3);
            for i in 0..n {
                for j in i.saturating_sub(3)..=i {
                    out.add(i, j, m.get(n - 1 - i, n - 1 - j));
                }
            }
            out
        };
        let reversed = Structure {
            mass: flip(&s.mass),
            damping: flip(&s.damping),
            stiffness: flip(&s.stiffness),
            gravity_load: s.gravity_load.iter().rev().copied().collect(),
            damping_parts: None,
        };
        let from_the_other_end = |count| {
            // The moving force, numbered from the other end too.
            let mut one =
                NewmarkSystem::at_rest(&reversed, settings, u0.iter().rev().copied().collect())
                    .unwrap();
            let mut back = vec![0.0; n];
            steps(
                |x, advance| {
                    back.iter_mut()
                        .zip(x.iter().rev())
                        .for_each(|(b, x)| *b = *x);
                    match advance {
                        false => one.predict_and_solve(&reversed.gravity_load, &mut back),
                        true => one.advance(&back),
                    }
                    x.iter_mut()
                        .zip(back.iter().rev())
                        .for_each(|(x, b)| *x = *b);
                },
                n,
                count,
            )
        };
        let effective = settings.effective_matrix(s);
        let partitioned = |count| {
            let mut parts = PartitionedRail::at_rest(s, settings, &u0).unwrap().unwrap();
            let mut k = 0;
            steps(
                |x, advance| match advance {
                    false => parts.predict_and_solve(x),
                    true => {
                        let (_, loads) = pushed(&effective, n, k);
                        k += 1;
                        parts.advance(x, loads);
                    }
                },
                n,
                count,
            )
        };
        let first = difference(&sequential(s, u0.clone(), 1), &partitioned(1));
        let reference = sequential(s, u0.clone(), 400);
        let rounding = difference(&reference, &from_the_other_end(400));
        let ours = difference(&reference, &partitioned(400));
        (first, ours, rounding)
    }
}
