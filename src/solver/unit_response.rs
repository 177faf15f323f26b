//! The rail's response to a unit contact force at a moving point, `s = K̂⁻¹ N(x)`, from
//! columns of `K̂⁻¹` solved once and kept while the point needs them.
//!
//! `N(x)` has at most 4 non-zeros, at the DOFs of the element under the point, so
//! `s = Σ_d N_d(x) c_d` with `c_d = K̂⁻¹ e_d` the column of DOF `d`. Each column is confined to a
//! few elements around its DOF (the `M/Δt²` part of `K̂` dominates at the element scale; see
//! [`BandLdlt::solve_local_in_place`]), and a point moving along the rail needs a column while
//! it crosses the two elements of its node: about a hundred steps with the default
//! discretisation at 120 km/h. So a column is solved once, when the point first needs it, and
//! each step only combines 4 of them: one pass of 4 multiply-adds over the support instead of
//! a local solve (two substitution chains over it) every step.
//!
//! [`BandLdlt::solve_local_in_place`]: crate::linalg::BandLdlt::solve_local_in_place

use super::newmark::NewmarkSystem;
use crate::assembly::gather_by;
#[cfg(target_arch = "x86_64")]
use crate::linalg::{Avx, Avx512};
use crate::linalg::{LaneOps, Portable, LANES};
use std::ops::Range;

/// Where value `i` of a rail vector lives in a buffer.
#[derive(Debug, Clone, Copy)]
pub(crate) enum RailLayout<'a> {
    /// At `i · stride + lane`: a run alone `(1, 0)`, or lane `lane` of a lock-step group.
    Strided(usize, usize),
    /// At `slots[i]`: the numbering of a partitioned rail
    /// ([`crate::solver::partitioned::PartitionedRail::solution`]).
    Slots(&'a [usize]),
}

impl RailLayout<'_> {
    /// The place of value `i`.
    #[inline]
    pub(crate) fn at(&self, i: usize) -> usize {
        match *self {
            RailLayout::Strided(stride, lane) => i * stride + lane,
            RailLayout::Slots(slots) => slots[i],
        }
    }
}

/// Columns kept: the 4 DOFs of the current element, and 2 spare ones so that a column is
/// never dropped while it is still needed (a point's element has 4 DOFs at most).
const SLOTS: usize = 6;

/// The response `s = K̂⁻¹ N(x)` to a unit load at one moving point, as the columns of `K̂⁻¹` it
/// is made of and their weights: `s` itself is never formed, since a step needs it only at
/// the contact points and added, times the contact force, to the rail's displacement (one pass
/// of 4 multiply-adds per row). All buffers are allocated by [`UnitResponse::new`]; nothing
/// allocates after.
#[derive(Debug, Clone)]
pub(crate) struct UnitResponse {
    /// `dofs[k]`: the DOF whose column `columns[k]` holds, if any.
    dofs: [Option<usize>; SLOTS],
    /// Column `k`, zero outside `column_rows[k]`.
    columns: [Vec<f64>; SLOTS],
    column_rows: [Range<usize>; SLOTS],
    /// `s = Σ weight · columns[slot]` over the first `terms` of `(slot, weight)`, in the order
    /// of the point's interpolation; `s` is zero outside `rows`.
    terms: [(usize, f64); 4],
    term_count: usize,
    rows: Range<usize>,
}

/// `f s[i] = f Σ_t w_t c_t[i]` for the rows `i < n` of the columns `c`.
#[derive(Clone, Copy)]
struct Scaled<'a> {
    f: f64,
    w: [f64; 4],
    c: [&'a [f64]; 4],
    n: usize,
}

/// `out[place(i)] += f s[i]` for `i < n`, with `s[i] = Σ_t w_t c_t[i]` added as
/// [`UnitResponse::at`] adds it (a multiplication, then an addition: no fused operation, so
/// the bits are those of `at`), in the widest lane arithmetic the processor has.
///
/// Why blocks: a lane's rows (of a lock-step group, or of a partitioned rail) are
/// [`LANES`] values apart, so the additions are scattered. Computed row by row with them, the
/// sums were scalar, the loop unrolled with its registers spilled (≈ 25 instructions per row).
/// A block of [`LANES`] rows' sums, from the contiguous columns, is a few lane-vector
/// operations; what is left per row is the scattered addition itself.
fn add_at<P: Fn(usize) -> usize>(s: Scaled<'_>, place: P, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(o) = Avx512::detect() {
        // SAFETY: the processor has AVX-512F.
        return unsafe { add_in_blocks_avx512(o, s, place, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if let Some(o) = Avx::detect() {
        // SAFETY: the processor has AVX and FMA.
        return unsafe { add_in_blocks_avx(o, s, place, out) };
    }
    add_in_blocks(Portable, s, place, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn add_in_blocks_avx512<P: Fn(usize) -> usize>(
    o: Avx512,
    s: Scaled<'_>,
    place: P,
    out: &mut [f64],
) {
    add_in_blocks(o, s, place, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
fn add_in_blocks_avx<P: Fn(usize) -> usize>(o: Avx, s: Scaled<'_>, place: P, out: &mut [f64]) {
    add_in_blocks(o, s, place, out);
}

#[inline(always)]
fn add_in_blocks<O: LaneOps, P: Fn(usize) -> usize>(
    o: O,
    Scaled { f, w, c, n }: Scaled<'_>,
    place: P,
    out: &mut [f64],
) {
    let [w0, w1, w2, w3] = w;
    let (c0, c1, c2, c3) = (&c[0][..n], &c[1][..n], &c[2][..n], &c[3][..n]);
    let blocks = n / LANES * LANES;
    let (fv, zero) = (o.splat(f), o.zero());
    let (v0, v1, v2, v3) = (o.splat(w0), o.splat(w1), o.splat(w2), o.splat(w3));
    for start in (0..blocks).step_by(LANES) {
        let at = |c: &[f64]| -> O::V {
            let block: [f64; LANES] = c[start..start + LANES].try_into().expect("LANES values");
            bytemuck::cast(block)
        };
        let (a, b, c, d) = (at(c0), at(c1), at(c2), at(c3));
        let sum = o.add(
            o.add(o.add(o.add(zero, o.mul(v0, a)), o.mul(v1, b)), o.mul(v2, c)),
            o.mul(v3, d),
        );
        let s: [f64; LANES] = bytemuck::cast(o.mul(fv, sum));
        for (l, s) in s.into_iter().enumerate() {
            out[place(start + l)] += s;
        }
    }
    for i in blocks..n {
        out[place(i)] += f * (((0.0 + w0 * c0[i]) + w1 * c1[i]) + w2 * c2[i] + w3 * c3[i]);
    }
}

impl UnitResponse {
    /// No point yet, for a rail of `size` unknowns.
    pub(crate) fn new(size: usize) -> Self {
        Self {
            dofs: [None; SLOTS],
            columns: std::array::from_fn(|_| vec![0.0; size]),
            column_rows: std::array::from_fn(|_| 0..0),
            terms: [(0, 0.0); 4],
            term_count: 0,
            rows: 0..0,
        }
    }

    /// Makes the response the one to the unit load `Σ_d weights[d] e_{eqs[d]}` (a point's
    /// interpolation; `None` a constrained DOF), solving with `rail` the columns not kept yet.
    /// `rail` must be the same system at every call.
    ///
    /// `s[i] = Σ_d w_d c_d[i]`, added in the order of `eqs`: the result depends only on the
    /// point, not on which columns were kept before (each column is solved alone, bit for bit,
    /// whichever others are solved beside it: [`NewmarkSystem::solve_local_many`]).
    pub(crate) fn update(
        &mut self,
        rail: &NewmarkSystem<'_>,
        (eqs, weights): &([Option<usize>; 4], [f64; 4]),
    ) {
        self.solve_missing(rail, eqs);
        self.term_count = 0;
        let mut rows: Option<Range<usize>> = None;
        for (eq, &w) in eqs.iter().zip(weights) {
            let Some(dof) = *eq else { continue };
            let k = self
                .slot_of(dof)
                .expect("solve_missing keeps every column needed");
            self.terms[self.term_count] = (k, w);
            self.term_count += 1;
            let span = self.column_rows[k].clone();
            rows = Some(match rows {
                Some(r) => r.start.min(span.start)..r.end.max(span.end),
                None => span,
            });
        }
        self.rows = rows.unwrap_or(0..0);
    }

    /// `s[i]`.
    pub(crate) fn at(&self, i: usize) -> f64 {
        let mut s = 0.0;
        for &(k, w) in &self.terms[..self.term_count] {
            s += w * self.columns[k][i];
        }
        s
    }

    /// `N(y)ᵀ s` for the interpolation `(eqs, weights)` of a point `y`: the rail's deflection at
    /// `y` under the unit load (the compliance, `y` the point itself).
    pub(crate) fn gather(&self, (eqs, weights): &([Option<usize>; 4], [f64; 4])) -> f64 {
        gather_by(eqs, weights, |i| self.at(i))
    }

    /// The rows outside which `s` is zero.
    pub(crate) fn rows(&self) -> Range<usize> {
        self.rows.clone()
    }

    /// `out[layout.at(i)] += f s[i]` for every row `i` of `s`, with `s[i]` as
    /// [`UnitResponse::at`] gives it (the usual 4-column point through [`add_at`]).
    pub(crate) fn add_scaled(&self, f: f64, out: &mut [f64], layout: RailLayout<'_>) {
        let rows = self.rows();
        if self.term_count < 4 {
            // A point at a constrained end: fewer columns.
            for i in rows {
                out[layout.at(i)] += f * self.at(i);
            }
            return;
        }
        // The usual point, inside the line: 4 columns.
        let column = |t: usize| &self.columns[self.terms[t].0][rows.clone()];
        let scaled = Scaled {
            f,
            w: self.terms.map(|(_, w)| w),
            c: [column(0), column(1), column(2), column(3)],
            n: rows.len(),
        };
        match layout {
            RailLayout::Strided(stride, lane) => {
                let first = rows.start * stride + lane;
                add_at(scaled, |i| first + i * stride, out);
            }
            RailLayout::Slots(slots) => {
                let slots = &slots[rows];
                add_at(scaled, |i| slots[i], out);
            }
        }
    }

    fn slot_of(&self, dof: usize) -> Option<usize> {
        self.dofs.iter().position(|&d| d == Some(dof))
    }

    /// Solves the columns of `eqs` not kept yet, two at a time (two substitution chains side
    /// by side cost little more than one), in slots that `eqs` does not need.
    fn solve_missing(&mut self, rail: &NewmarkSystem<'_>, eqs: &[Option<usize>; 4]) {
        let mut missing = [0usize; 4];
        let mut count = 0;
        for &dof in eqs.iter().flatten() {
            if self.slot_of(dof).is_none() && !missing[..count].contains(&dof) {
                missing[count] = dof;
                count += 1;
            }
        }
        if count == 0 {
            return;
        }
        // Free slots first, then the lowest DOFs not needed now (the point moves forward).
        let mut free = [0usize; 4];
        let mut order: [usize; SLOTS] = std::array::from_fn(|k| k);
        let needed = |d: Option<usize>| d.is_some_and(|d| eqs.contains(&Some(d)));
        order.sort_unstable_by_key(|&k| (self.dofs[k].is_some(), self.dofs[k]));
        let mut taken = 0;
        for k in order {
            if taken < count && !needed(self.dofs[k]) {
                free[taken] = k;
                taken += 1;
            }
        }
        debug_assert_eq!(taken, count, "SLOTS leaves room for a whole element");
        for &k in &free[..count] {
            let rows = std::mem::replace(&mut self.column_rows[k], 0..0);
            self.columns[k][rows].fill(0.0);
            self.dofs[k] = None;
        }
        let mut at = 0;
        while at < count {
            if count - at >= 2 {
                let (k0, k1) = (free[at], free[at + 1]);
                let (d0, d1) = (missing[at], missing[at + 1]);
                let [c0, c1] = self
                    .columns
                    .get_disjoint_mut([k0, k1])
                    .expect("two different slots");
                c0[d0] = 1.0;
                c1[d1] = 1.0;
                let [r0, r1] = rail.solve_local_many([c0, c1], [d0..d0 + 1, d1..d1 + 1]);
                (self.column_rows[k0], self.column_rows[k1]) = (r0, r1);
                (self.dofs[k0], self.dofs[k1]) = (Some(d0), Some(d1));
                at += 2;
            } else {
                let (k, d) = (free[at], missing[at]);
                self.columns[k][d] = 1.0;
                // One chain: an array of one range (of rows), as the solve takes.
                #[allow(clippy::single_range_in_vec_init)]
                let [r] = rail.solve_local_many([&mut self.columns[k][..]], [d..d + 1]);
                self.column_rows[k] = r;
                self.dofs[k] = Some(d);
                at += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assembly::scatter;
    use crate::case::Case;
    use crate::solver::interaction::Interaction;
    use crate::solver::newmark::NewmarkSettings;

    /// `s` as a vector, and the rows it reports.
    fn materialised(unit: &UnitResponse, n: usize) -> (Vec<f64>, Range<usize>) {
        let s = (0..n)
            .map(|i| {
                if unit.rows().contains(&i) {
                    unit.at(i)
                } else {
                    0.0
                }
            })
            .collect();
        (s, unit.rows())
    }

    /// A short reference line, and points along it.
    fn line_and_points() -> (Interaction, Vec<f64>) {
        let mut case = Case::reference();
        case.line.n_spans = 4;
        let interaction = Interaction::new(&case).unwrap();
        let length = *interaction.rail.mesh.node_x.last().unwrap();
        // Every 0.037 m (not a divisor of the element length), and both ends.
        let mut points: Vec<f64> = (0..)
            .map(|k| 0.037 * k as f64)
            .take_while(|&x| x < length)
            .collect();
        points.push(length);
        (interaction, points)
    }

    /// The rail's Newmark system at the default step, at rest in the standstill equilibrium.
    fn rail_system(interaction: &Interaction) -> NewmarkSystem<'_> {
        let settings = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let u0 = interaction.standstill.clone();
        NewmarkSystem::at_rest(&interaction.rail.structure, settings, u0).unwrap()
    }

    /// Against the independent computation: the full band solve of `K̂ s = N(x)` at each point
    /// of a walk along the line, to rounding (the columns drop what is below 1e-20 of their
    /// largest value).
    #[test]
    fn combined_columns_give_the_solve_of_the_point_load() {
        let (interaction, points) = line_and_points();
        let rail = rail_system(&interaction);
        let n = interaction.standstill.len();
        let mut unit = UnitResponse::new(n);
        let mut worst: f64 = 0.0;
        for &x in &points {
            let (interpolation, _) = interaction.rail.point(x);
            unit.update(&rail, &interpolation);
            let mut full = vec![0.0; n];
            scatter(&interpolation.0, &interpolation.1, 1.0, &mut full);
            rail.solve_in_place(&mut full);
            let largest = full.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let (s, rows) = materialised(&unit, n);
            for (i, (&s, &f)) in s.iter().zip(&full).enumerate() {
                // Outside its rows, the solve's response is below rounding.
                assert!(
                    rows.contains(&i) || f.abs() < 1e-18 * largest,
                    "row {i}: {f:e}"
                );
                worst = worst.max((s - f).abs() / largest);
            }
            // The compliance and the scaled addition, into a lane of interleaved values, are
            // made of the same values.
            let g: f64 = (interpolation.0.iter().zip(&interpolation.1))
                .filter_map(|(e, w)| e.map(|i| w * s[i]))
                .sum();
            assert_eq!(unit.gather(&interpolation).to_bits(), g.to_bits());
            let (stride, lane) = (3, 1);
            let mut out = vec![0.5; n * stride];
            unit.add_scaled(-2.0, &mut out, RailLayout::Strided(stride, lane));
            for (j, o) in out.iter().enumerate() {
                let want = if j % stride == lane {
                    0.5 + -2.0 * s[j / stride]
                } else {
                    0.5
                };
                assert_eq!(o.to_bits(), want.to_bits(), "value {j}");
            }
            // And at scattered places, as a partitioned rail numbers its rows: row `i` at
            // `(i mod LANES) · per_lane + i / LANES`.
            let per_lane = n.div_ceil(LANES);
            let slots: Vec<usize> = (0..n).map(|i| (i % LANES) * per_lane + i / LANES).collect();
            let mut out = vec![0.5; per_lane * LANES];
            unit.add_scaled(-2.0, &mut out, RailLayout::Slots(&slots));
            let mut want = vec![0.5; per_lane * LANES];
            for i in rows.clone() {
                want[slots[i]] += -2.0 * s[i];
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert!(bits(&out) == bits(&want), "at x = {x} m, slots");
        }
        assert!(
            worst < 1e-14,
            "largest difference {worst:e} of the largest value"
        );
    }

    /// The response at a point does not depend on the columns kept from earlier points: the
    /// same bits after a walk forward, a walk backward and a jump, as from an empty cache.
    #[test]
    fn response_depends_only_on_the_point() {
        let (interaction, points) = line_and_points();
        let rail = rail_system(&interaction);
        let n = interaction.standstill.len();
        let bits = |unit: &UnitResponse| {
            let (s, rows) = materialised(unit, n);
            (s.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), rows)
        };
        let fresh = |x: f64| {
            let mut unit = UnitResponse::new(n);
            unit.update(&rail, &interaction.rail.point(x).0);
            bits(&unit)
        };
        let mut walked = UnitResponse::new(n);
        let backward: Vec<f64> = points.iter().rev().copied().collect();
        let jumps = [
            points[points.len() / 2],
            points[3],
            points[points.len() - 2],
        ];
        for (k, &x) in points.iter().chain(&backward).chain(&jumps).enumerate() {
            walked.update(&rail, &interaction.rail.point(x).0);
            if k % 7 == 0 || jumps.contains(&x) {
                assert!(
                    bits(&walked) == fresh(x),
                    "at x = {x} m (point {k} of the walk)"
                );
            }
        }
    }

    /// The blocked scattered addition, in every arithmetic this processor has, against the
    /// sum written out row by row (`UnitResponse::at`'s order, then the addition): the same
    /// bits for every length (every remainder of the blocks) and scattered places.
    #[test]
    fn scattered_addition_in_blocks_gives_the_row_by_row_bits() {
        let value = |k: usize| ((k as f64 * 0.7315).sin() * 1e-3) / (1.0 + k as f64);
        for n in 0..(3 * LANES + 2) {
            let columns: Vec<Vec<f64>> = (0..4)
                .map(|t| (0..n + 5).map(|i| value(97 * t + i)).collect())
                .collect();
            let c = [
                &columns[0][..],
                &columns[1][..],
                &columns[2][..],
                &columns[3][..],
            ];
            let w = [0.31, -0.62, 1.7e-2, 0.9];
            let f = -131.25;
            let slots: Vec<usize> = (0..n).map(|i| (5 * i + 2) % (5 * n + 3)).collect();
            let fresh: Vec<f64> = (0..5 * n + 3).map(|k| value(k + 1000)).collect();
            let mut want = fresh.clone();
            for (i, &slot) in slots.iter().enumerate() {
                let s =
                    (((0.0 + w[0] * c[0][i]) + w[1] * c[1][i]) + w[2] * c[2][i]) + w[3] * c[3][i];
                want[slot] += f * s;
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let place = |i: usize| slots[i];
            let scaled = Scaled { f, w, c, n };
            let mut out = fresh.clone();
            add_in_blocks(Portable, scaled, place, &mut out);
            assert!(bits(&out) == bits(&want), "portable, n = {n}");
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(o) = Avx::detect() {
                    let mut out = fresh.clone();
                    // SAFETY: detected.
                    unsafe { add_in_blocks_avx(o, scaled, place, &mut out) };
                    assert!(bits(&out) == bits(&want), "AVX, n = {n}");
                }
                if let Some(o) = Avx512::detect() {
                    let mut out = fresh.clone();
                    // SAFETY: detected.
                    unsafe { add_in_blocks_avx512(o, scaled, place, &mut out) };
                    assert!(bits(&out) == bits(&want), "AVX-512, n = {n}");
                }
            }
            let mut out = fresh.clone();
            add_at(scaled, place, &mut out);
            assert!(bits(&out) == bits(&want), "dispatched, n = {n}");
        }
    }
}
