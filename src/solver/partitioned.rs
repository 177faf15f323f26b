//! One rail's Newmark step spread over the [`LANES`] lanes of the lock-step kernel: the rail cut
//! into `LANES` partitions joined by separators of 3–4 rows (a one-level nested dissection),
//! so that one run's substitution chains run side by side instead of one after the other.
//!
//! With the band's half-width 3, removing 3 consecutive rows decouples the rows above from
//! those below. For `K̂ x = f` ordered as partitions `p` and separators `s`:
//! * `y_p = K̂_pp⁻¹ f_p` in lane `p` ([`NewmarkLanes`]: each partition is a lane's system; the
//!   couplings of its first and last 3 rows to the separators' inputs enter as loads);
//! * `x_s = S⁻¹ (f_s − Σ_p K̂_sp y_p)` with the Schur complement `S = K̂_ss − Σ_p K̂_sp Z_p`,
//!   `Z_p = K̂_pp⁻¹ K̂_ps` (constant, computed once; `S` is inverted once);
//! * `x_p = y_p − Z_p x_s` (4 multiply-adds per separator, on the rows where `Z_p` is not
//!   negligible).
//!
//! The operations are not those of [`NewmarkSystem`]'s sequential solve, so the results agree
//! with it to rounding, not bit for bit.

use super::newmark::{corrected, product_inputs, NewmarkLanes, NewmarkSettings, NewmarkSystem};
use super::SolveError;
use crate::assembly::Structure;
#[cfg(target_arch = "x86_64")]
use crate::linalg::{Avx, Avx512};
use crate::linalg::{BandMatrix, LaneOps, LaneVector, Portable, Scalar, LANES};

/// Most rows of a separator.
const SEPARATOR_ROWS: usize = 4;

/// Lane vectors per column of `S⁻¹`: room for the 7 separators of 4 rows.
const SCHUR_VECTORS: usize = (SEPARATOR_ROWS * (LANES - 1)).div_ceil(LANES);

/// The rows of a partition coupled to a separator: its first and last 3.
const EDGE_ROWS: usize = 6;

/// A rail's Newmark system, advanced as [`NewmarkSystem::predict_and_solve`] and
/// [`NewmarkSystem::advance`] do, with its solve spread over the lanes (module docs).
#[derive(Debug, Clone)]
pub struct PartitionedRail {
    lanes: NewmarkLanes,
    /// Rows per partition.
    rows: usize,
    coefficients: [f64; 6],
    time_step: f64,
    gamma: f64,
    /// The separators' state.
    su: Vec<f64>,
    sv: Vec<f64>,
    sa: Vec<f64>,
    /// Their constant loads, inputs of the product and solution.
    s_load: Vec<f64>,
    sp: Vec<f64>,
    sq: Vec<f64>,
    sx: Vec<f64>,
    /// The lanes' constant loads, and the loads of a step (the separators' couplings added).
    gravity: Vec<LaneVector>,
    load: Vec<LaneVector>,
    /// Slots `r · LANES + p` of `load` coupled to separators, and the couplings
    /// `(slot, separator index, M, C)`.
    coupled_slots: Vec<usize>,
    couplings: Vec<(usize, usize, f64, f64)>,
    /// Per separator row, its 7 neighbours `i − 3 ..= i + 3` (`Source`) and their `M`, `C`
    /// and `K̂` entries.
    separator_rows_band: Vec<SeparatorRow>,
    /// `S⁻¹` by columns, each padded to [`SCHUR_VECTORS`] lane vectors: a product of
    /// independent sums held in registers, where a solve would be two chains.
    schur_inverse: Vec<[LaneVector; SCHUR_VECTORS]>,
    /// The rows of the partitions where `Z_p` is not negligible, for the separators above and
    /// below.
    left_rows: std::ops::Range<usize>,
    right_rows: std::ops::Range<usize>,
    /// The separator index of each lane's separator rows `k` above and below (`ns`: the zero
    /// at the end of `sx`).
    above: [[usize; LANES]; SEPARATOR_ROWS],
    below: [[usize; LANES]; SEPARATOR_ROWS],
    /// The separators' right-hand side.
    rhs: Vec<f64>,
    /// A step's inputs of the products at the separators' neighbours, `p`, `q` and the
    /// partitions' solution `y` (zero at the separators): the `EDGE_ROWS · LANES` edge rows'
    /// values (`e · LANES + p`), then the separators' `ns`.
    inputs_p: Vec<LaneVector>,
    inputs_q: Vec<LaneVector>,
    inputs_y: Vec<LaneVector>,
    /// `Z_p` by rows: `left[r · 4 + k]`, lane `p`, is the column of separator row `k` of the
    /// separator above partition `p`; `right` that of the separator below.
    left: Vec<LaneVector>,
    right: Vec<LaneVector>,
    /// The solution: the lanes' rows (`rows` lane vectors), then the separators' values.
    x: Vec<LaneVector>,
    /// Where row `i` of the rail lives in `x` (flattened).
    slots: Vec<usize>,
    advanced: bool,
}

/// A separator row's 7 neighbours `i − 3 ..= i + 3`, as indices into the step's inputs
/// (`inputs_p`: the partitions' edge rows', then the separators'), and their `M`, `C` and `K̂`
/// entries.
type SeparatorRow = ([usize; 7], [f64; 7], [f64; 7], [f64; 7]);

/// Where a separator row's neighbour lives.
#[derive(Debug, Clone, Copy)]
enum Source {
    /// Separator index.
    Separator(usize),
    /// Slot `r · LANES + p` of the lanes, and the slot `e · LANES + p` of its row among the
    /// [`EDGE_ROWS`] rows of each partition next to a separator.
    Lane(usize, usize),
}

impl PartitionedRail {
    /// The structure at rest at `u0` (as [`NewmarkSystem::at_rest`]); `None` when the rail is
    /// too short to cut into [`LANES`] partitions of at least 8 rows or its half-bandwidth is
    /// not 3.
    pub fn at_rest(
        structure: &Structure,
        settings: NewmarkSettings,
        u0: &[f64],
    ) -> Result<Option<Self>, SolveError> {
        let n = u0.len();
        let b = structure.mass.bandwidth();
        if b != 3 || structure.damping.bandwidth() != 3 || structure.stiffness.bandwidth() != 3 {
            return Ok(None);
        }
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
        let effective = structure
            .stiffness
            .linear_combination(1.0, &structure.mass, c[0])
            .linear_combination(1.0, &structure.damping, c[1]);
        let sub = |m: &BandMatrix, s: usize| {
            let mut out = BandMatrix::zeros(rows, 3);
            for i in 0..rows {
                for j in i.saturating_sub(3)..=i {
                    out.add(i, j, m.get(s + i, s + j));
                }
            }
            out
        };
        let parts: Vec<Structure> = starts
            .iter()
            .map(|&s| Structure {
                mass: sub(&structure.mass, s),
                damping: sub(&structure.damping, s),
                stiffness: sub(&structure.stiffness, s),
                gravity_load: structure.gravity_load[s..s + rows].to_vec(),
            })
            .collect();
        let systems: Vec<NewmarkSystem<'_>> = parts
            .iter()
            .zip(starts)
            .map(|(part, s)| NewmarkSystem::at_rest(part, settings, u0[s..s + rows].to_vec()))
            .collect::<Result<_, _>>()?;
        let Some(lanes) = NewmarkLanes::new(std::array::from_fn(|p| &systems[p])) else {
            return Ok(None);
        };
        // Where each natural row lives.
        let mut place = vec![Source::Separator(0); n];
        for (p, &s) in starts.iter().enumerate() {
            for r in 0..rows {
                // Only the first and last 3 rows neighbour a separator (the others' edge
                // slot is never read; out of range if it were).
                let edge = match r {
                    0..3 => r,
                    _ if r + 3 >= rows => r + 6 - rows,
                    _ => usize::MAX / LANES - 1,
                };
                place[s + r] = Source::Lane(r * LANES + p, edge * LANES + p);
            }
        }
        for (k, &i) in separator_rows.iter().enumerate() {
            place[i] = Source::Separator(k);
        }
        let band = |i: usize| i.saturating_sub(3)..(i + 4).min(n);
        let slots: Vec<usize> = place
            .iter()
            .map(|&p| match p {
                Source::Lane(slot, _) => slot,
                Source::Separator(k) => rows * LANES + k,
            })
            .collect();
        // The lanes' rows coupled to separators, and the separators' products.
        let mut coupled_slots = Vec::new();
        let mut couplings = Vec::new();
        for i in 0..n {
            if let Source::Lane(slot, _) = place[i] {
                let mut any = false;
                for j in band(i) {
                    if let Source::Separator(k) = place[j] {
                        couplings.push((
                            slot,
                            k,
                            structure.mass.get(i, j),
                            structure.damping.get(i, j),
                        ));
                        any = true;
                    }
                }
                if any {
                    coupled_slots.push(slot);
                }
            }
        }
        let separator_rows_band: Vec<_> = separator_rows
            .iter()
            .map(|&i| {
                let j = |d: usize| i + d - 3;
                (
                    std::array::from_fn(|d| match place[j(d)] {
                        Source::Separator(k) => EDGE_ROWS * LANES + k,
                        Source::Lane(_, edge) => edge,
                    }),
                    std::array::from_fn(|d| structure.mass.get(i, j(d))),
                    std::array::from_fn(|d| structure.damping.get(i, j(d))),
                    std::array::from_fn(|d| effective.get(i, j(d))),
                )
            })
            .collect();
        // Z_p and the Schur complement.
        let ns = separator_rows.len();
        let mut left = vec![LaneVector::ZERO; rows * SEPARATOR_ROWS];
        let mut right = vec![LaneVector::ZERO; rows * SEPARATOR_ROWS];
        let mut schur_dense = vec![vec![0.0; ns]; ns];
        for (a, &i) in separator_rows.iter().enumerate() {
            for (bb, &j) in separator_rows.iter().enumerate() {
                schur_dense[a][bb] = effective.get(i, j);
            }
        }
        for (p, system) in systems.iter().enumerate() {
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
                    system.solve_in_place(&mut z);
                    let target = if side == 0 { &mut left } else { &mut right };
                    for r in 0..rows {
                        bytemuck::cast_mut::<_, [f64; LANES]>(
                            &mut target[r * SEPARATOR_ROWS + k],
                        )[p] = z[r];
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
        let mut schur = BandMatrix::zeros(ns, ns.saturating_sub(1));
        for a in 0..ns {
            for bb in 0..=a {
                schur.add(a, bb, 0.5 * (schur_dense[a][bb] + schur_dense[bb][a]));
            }
        }
        let schur = schur.factorize()?;
        let schur_inverse = (0..ns)
            .map(|j| {
                let mut column = vec![0.0; SCHUR_VECTORS * LANES];
                column[j] = 1.0;
                schur.solve_in_place(&mut column[..ns]);
                std::array::from_fn(|v| {
                    LaneVector::from(std::array::from_fn::<f64, LANES, _>(|l| {
                        column[v * LANES + l]
                    }))
                })
            })
            .collect();
        // Z_p decays away from its separator; rows where every entry is below 1e-20 of the
        // largest change x by less than 1e-20 of x_s, far below rounding.
        let largest = |z: &[LaneVector]| {
            z.iter()
                .flat_map(|v| v.to_array())
                .fold(0.0_f64, |m, x| m.max(x.abs()))
        };
        let significant = |z: &[LaneVector], r: usize, of: f64| {
            z[r * SEPARATOR_ROWS..(r + 1) * SEPARATOR_ROWS]
                .iter()
                .flat_map(|v| v.to_array())
                .any(|x| x.abs() > 1e-20 * of)
        };
        let (of_left, of_right) = (largest(&left), largest(&right));
        let left_end = (0..rows)
            .rev()
            .find(|&r| significant(&left, r, of_left))
            .map_or(0, |r| r + 1);
        let right_start = (0..rows)
            .find(|&r| significant(&right, r, of_right))
            .unwrap_or(rows);
        let side = |sep: Option<usize>, k: usize| match sep {
            Some(sep) if separator_bounds[sep] + k < separator_bounds[sep + 1] => {
                separator_bounds[sep] + k
            }
            _ => ns,
        };
        let above = std::array::from_fn(|k| std::array::from_fn(|p| side(p.checked_sub(1), k)));
        let below =
            std::array::from_fn(|k| std::array::from_fn(|p| side((p + 1 < LANES).then_some(p), k)));
        let gravity: Vec<LaneVector> = (0..rows)
            .map(|r| {
                LaneVector::from(std::array::from_fn::<f64, LANES, _>(|p| {
                    structure.gravity_load[starts[p] + r]
                }))
            })
            .collect();
        let su: Vec<f64> = separator_rows.iter().map(|&i| u0[i]).collect();
        Ok(Some(Self {
            lanes,
            rows,
            s_load: separator_rows
                .iter()
                .map(|&i| structure.gravity_load[i])
                .collect(),
            coefficients: c,
            time_step: settings.time_step(),
            gamma: settings.gamma(),
            sv: vec![0.0; ns],
            sa: vec![0.0; ns],
            sp: vec![0.0; ns],
            sq: vec![0.0; ns],
            sx: vec![0.0; ns + 1],
            su,
            load: gravity.clone(),
            gravity,
            coupled_slots,
            couplings,
            separator_rows_band,
            schur_inverse,
            left_rows: 0..left_end,
            right_rows: right_start..rows,
            above,
            below,
            rhs: vec![0.0; ns],
            inputs_p: vec![LaneVector::ZERO; EDGE_ROWS + ns.div_ceil(LANES)],
            inputs_q: vec![LaneVector::ZERO; EDGE_ROWS + ns.div_ceil(LANES)],
            inputs_y: vec![LaneVector::ZERO; EDGE_ROWS + ns.div_ceil(LANES)],
            left,
            right,
            x: vec![LaneVector::ZERO; rows + ns.div_ceil(LANES)],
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

    /// Accepts `u₁`, in the rail's numbering, as the new displacement: a copy and
    /// [`Self::advance_in_place`].
    pub fn advance(&mut self, new_displacement: &[f64]) {
        let flat: &mut [f64] = bytemuck::cast_slice_mut(&mut self.x);
        for (&u, &slot) in new_displacement.iter().zip(&self.slots) {
            flat[slot] = u;
        }
        self.advance_in_place();
    }

    /// The solution of the last step, laid out as the lanes hold it, and where row `i` of the
    /// rail is in it (`slots[i]`). Change it before [`Self::advance_in_place`] to add the
    /// response to the contact forces.
    pub fn solution(&mut self) -> (&mut [f64], &[usize]) {
        (bytemuck::cast_slice_mut(&mut self.x), &self.slots)
    }

    /// `K̂⁻¹ r̂` for the constant loads, into [`Self::solution`]. Allocates nothing.
    pub fn predict_and_solve_in_place(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if let Some(o) = Avx512::detect() {
            #[target_feature(enable = "avx512f,fma")]
            fn with(this: &mut PartitionedRail, o: Avx512) {
                this.predict_and_solve_with(o);
            }
            // SAFETY: the processor has AVX-512F (and so FMA).
            return unsafe { with(self, o) };
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(o) = Avx::detect() {
            #[target_feature(enable = "avx,fma")]
            fn with(this: &mut PartitionedRail, o: Avx) {
                this.predict_and_solve_with(o);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with(self, o) };
        }
        self.predict_and_solve_with(Portable);
    }

    #[inline(always)]
    fn predict_and_solve_with<O: LaneOps>(&mut self, o: O) {
        let s = Scalar;
        let c = self.coefficients;
        // The separators' inputs, and their couplings into the lanes' loads.
        for k in 0..self.su.len() {
            (self.sp[k], self.sq[k]) = product_inputs(s, c, self.su[k], self.sv[k], self.sa[k]);
        }
        {
            let load: &mut [f64] = bytemuck::cast_slice_mut(&mut self.load);
            let gravity: &[f64] = bytemuck::cast_slice(&self.gravity);
            for &slot in &self.coupled_slots {
                load[slot] = gravity[slot];
            }
            for &(slot, k, m, d) in &self.couplings {
                load[slot] = d.mul_add(self.sq[k], m.mul_add(self.sp[k], load[slot]));
            }
        }
        let rows = self.rows;
        if self.advanced {
            self.lanes
                .advance_and_solve(&self.load, &mut self.x[..rows]);
        } else {
            self.lanes.solve(&self.load, &mut self.x[..rows]);
        }
        // The separators' right-hand side, less the partitions' part.
        // (Loops, not closures: a closure is not compiled with this function's instruction set.)
        let (u, v, a) = self.lanes.state();
        let mut cv = [o.zero(); 6];
        for (cv, &c) in cv.iter_mut().zip(&c) {
            *cv = o.splat(c);
        }
        let ns = self.rhs.len();
        let at_separators = EDGE_ROWS * LANES..EDGE_ROWS * LANES + ns;
        bytemuck::cast_slice_mut::<_, f64>(&mut self.inputs_p)[at_separators.clone()]
            .copy_from_slice(&self.sp);
        bytemuck::cast_slice_mut::<_, f64>(&mut self.inputs_q)[at_separators]
            .copy_from_slice(&self.sq);
        {
            let p: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.inputs_p);
            let q: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.inputs_q);
            let y: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.inputs_y);
            let x: &[O::V] = bytemuck::cast_slice(&self.x[..rows]);
            for e in 0..EDGE_ROWS {
                let r = if e < 3 { e } else { rows + e - 6 };
                let state: [O::V; 3] = [u[r], v[r], a[r]].map(bytemuck::cast);
                (p[e], q[e]) = product_inputs(o, cv, state[0], state[1], state[2]);
                y[e] = x[r];
            }
        }
        let ip: &[f64] = bytemuck::cast_slice(&self.inputs_p);
        let iq: &[f64] = bytemuck::cast_slice(&self.inputs_q);
        let iy: &[f64] = bytemuck::cast_slice(&self.inputs_y);
        for (k, (sources, m, d, khat)) in self.separator_rows_band.iter().enumerate() {
            // Three sums side by side, not one chain of 21 operations.
            let (mut fm, mut fc, mut fk) = (self.s_load[k], 0.0, 0.0);
            for t in 0..7 {
                let j = sources[t];
                fm = m[t].mul_add(ip[j], fm);
                fc = d[t].mul_add(iq[j], fc);
                fk = khat[t].mul_add(iy[j], fk);
            }
            self.rhs[k] = (fm + fc) - fk;
        }
        let mut sums = [o.zero(); SCHUR_VECTORS];
        for (column, &b) in self.schur_inverse.iter().zip(&self.rhs) {
            let b = o.splat(b);
            for (sum, &s) in sums.iter_mut().zip(column) {
                *sum = o.mul_add(bytemuck::cast(s), b, *sum);
            }
        }
        let sums: &[f64] = bytemuck::cast_slice(&sums);
        self.sx[..ns].copy_from_slice(&sums[..ns]);
        // x_p = y_p − Z_p x_s.
        let mut xl = [o.zero(); SEPARATOR_ROWS];
        let mut xr = [o.zero(); SEPARATOR_ROWS];
        for k in 0..SEPARATOR_ROWS {
            let (mut above, mut below) = ([0.0; LANES], [0.0; LANES]);
            for p in 0..LANES {
                above[p] = self.sx[self.above[k][p]];
                below[p] = self.sx[self.below[k][p]];
            }
            (xl[k], xr[k]) = (bytemuck::cast(above), bytemuck::cast(below));
        }
        let left: &[O::V] = bytemuck::cast_slice(&self.left);
        let right: &[O::V] = bytemuck::cast_slice(&self.right);
        let x: &mut [O::V] = bytemuck::cast_slice_mut(&mut self.x[..rows]);
        subtract_spike(o, x, left, xl, self.left_rows.clone());
        subtract_spike(o, x, right, xr, self.right_rows.clone());
        let tail: &mut [f64] = bytemuck::cast_slice_mut(&mut self.x[rows..]);
        tail[..ns].copy_from_slice(&self.sx[..ns]);
    }

    /// Accepts [`Self::solution`] as the new displacement, as [`NewmarkSystem::advance`]
    /// (the lanes' rows are corrected inside the next step).
    pub fn advance_in_place(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if crate::linalg::has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with(this: &mut PartitionedRail) {
                this.advance_with();
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with(self) };
        }
        self.advance_with();
    }

    #[inline(always)]
    fn advance_with(&mut self) {
        let u1: &[f64] = bytemuck::cast_slice(&self.x[self.rows..]);
        let c = self.coefficients;
        let steps = (self.time_step, self.gamma, 1.0 - self.gamma);
        for k in 0..self.su.len() {
            let state = (self.su[k], self.sv[k], self.sa[k]);
            (self.sv[k], self.sa[k]) = corrected(Scalar, c, steps, state, u1[k]);
            self.su[k] = u1[k];
        }
        self.advanced = true;
    }
}

/// `x[r] −= Σ_k z[r][k] x_s[k]` for the rows `rows`, `z` the rows of `Z_p` towards one
/// separator and `xs` that separator's solution, lane by lane.
#[inline(always)]
fn subtract_spike<O: LaneOps>(
    o: O,
    x: &mut [O::V],
    z: &[O::V],
    xs: [O::V; SEPARATOR_ROWS],
    rows: std::ops::Range<usize>,
) {
    for r in rows {
        let z = &z[r * SEPARATOR_ROWS..(r + 1) * SEPARATOR_ROWS];
        // Two chains, not one: the rows' sums are short, their latency would show.
        let (mut even, mut odd) = (x[r], o.mul(z[1], xs[1]));
        even = o.mul_sub(even, z[0], xs[0]);
        even = o.mul_sub(even, z[2], xs[2]);
        odd = o.mul_add(z[3], xs[3], odd);
        x[r] = o.sub(even, odd);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::RailModel;
    use crate::case::Case;

    /// Steps of the reference rail from `u0`, pushed by a force that moves along it as the
    /// contact does; the displacements of every step.
    fn steps(mut step: impl FnMut(&mut [f64], bool), n: usize, count: usize) -> Vec<Vec<f64>> {
        let mut x = vec![0.0; n];
        (0..count)
            .map(|k| {
                step(&mut x, false);
                x[(k * 3) % n] -= 1e-4;
                step(&mut x, true);
                x.clone()
            })
            .collect()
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
        let rail = RailModel::vertical_from_case(&Case::reference()).unwrap();
        let s = &rail.structure;
        let n = s.mass.size();
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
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
        let partitioned = |count| {
            let mut parts = PartitionedRail::at_rest(s, settings, &u0).unwrap().unwrap();
            steps(
                |x, advance| match advance {
                    false => parts.predict_and_solve(x),
                    true => parts.advance(x),
                },
                n,
                count,
            )
        };
        let first = difference(&sequential(s, u0.clone(), 1), &partitioned(1));
        assert!(first < 1e-15, "one step: {first:e}");
        let reference = sequential(s, u0.clone(), 400);
        let rounding = difference(&reference, &from_the_other_end(400));
        let ours = difference(&reference, &partitioned(400));
        // Measured: 1.5e-12, and 3.4e-12 from the other end.
        assert!(
            ours <= rounding,
            "400 steps: {ours:e}, against {rounding:e} for the rail numbered from its other end"
        );
    }
}
