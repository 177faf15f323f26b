//! Linear algebra for the structural matrices.
//!
//! The rail is a chain of beam elements, so its matrices are *banded*: with the degrees of
//! freedom numbered along the line, entry `(i, j)` is zero when `|i − j| > b`, the half-bandwidth
//! (3 for a planar beam with the axial block numbered apart, see [`crate::mesh::DofMap`]).
//! A symmetric band matrix is stored as its diagonal plus `b` sub-diagonals, and factorised as
//! `A = L D Lᵀ` in `O(n b²)` with no fill outside the band. Solving is `O(n b)`.
//!
//! Why by hand: the time loop performs two solves per step on a matrix with a few hundred
//! to a few thousand unknowns and `b = 3`. At that size a general sparse Cholesky (faer's
//! supernodal or simplicial one) is dominated by index indirection and per-call overhead; a
//! band solve is a short, branch-free loop over contiguous memory. faer is still used for the
//! dense eigenproblems of the modal view ([`generalized_eigen`]) and as the reference in tests.

use thiserror::Error;

/// Failures of the band factorisation.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum LinalgError {
    /// Occurs when a pivot of the `L D Lᵀ` factorisation is not positive: the matrix is singular
    /// or indefinite (e.g. a structure with an unrestrained rigid-body motion).
    #[error("matrix is not positive definite: pivot {pivot:e} at equation {equation}")]
    NotPositiveDefinite {
        /// Equation (row) index where the pivot failed.
        equation: usize,
        /// The offending pivot value.
        pivot: f64,
    },
    /// Occurs when the dense generalised eigenproblem fails (non-positive mass matrix).
    #[error("eigenvalue problem failed: {0}")]
    Eigen(String),
}

/// Symmetric matrix with half-bandwidth `bandwidth`, lower band stored row by row.
///
/// Row `i` holds `A[i][i−b..i]` (entries left of column 0 are padding, kept zero) followed by
/// the diagonal `A[i][i]`, so each row is `b + 1` contiguous values.
#[derive(Debug, Clone, PartialEq)]
pub struct BandMatrix {
    size: usize,
    bandwidth: usize,
    rows: Vec<f64>,
}

impl BandMatrix {
    /// A zero `size × size` matrix of half-bandwidth `bandwidth`.
    pub fn zeros(size: usize, bandwidth: usize) -> Self {
        Self {
            size,
            bandwidth,
            rows: vec![0.0; size * (bandwidth + 1)],
        }
    }

    /// Number of rows (= columns).
    pub fn size(&self) -> usize {
        self.size
    }

    /// Half-bandwidth `b`.
    pub fn bandwidth(&self) -> usize {
        self.bandwidth
    }

    fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let (row, col) = if i >= j { (i, j) } else { (j, i) };
        let offset = row - col;
        (row < self.size && offset <= self.bandwidth)
            .then(|| row * (self.bandwidth + 1) + self.bandwidth - offset)
    }

    /// Entry `(i, j)`; zero outside the band.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.slot(i, j).map_or(0.0, |s| self.rows[s])
    }

    /// The diagonal block of rows and columns `range`, with the same half-bandwidth.
    pub fn block(&self, range: std::ops::Range<usize>) -> BandMatrix {
        let mut out = BandMatrix::zeros(range.len(), self.bandwidth);
        for i in range.clone() {
            for j in range.start.max(i.saturating_sub(self.bandwidth))..=i {
                out.add(i - range.start, j - range.start, self.get(i, j));
            }
        }
        out
    }

    /// Adds `value` to entries `(i, j)` and `(j, i)` (one stored value).
    ///
    /// # Panics
    /// If `(i, j)` lies outside the band: the band is sized from the DOF map before assembly,
    /// so that is a programming error, not bad input.
    pub fn add(&mut self, i: usize, j: usize, value: f64) {
        let s = self
            .slot(i, j)
            .unwrap_or_else(|| panic!("entry ({i}, {j}) outside the band {}", self.bandwidth));
        self.rows[s] += value;
    }

    /// `a·self + b·other`, for matrices of the same shape (e.g. `K + a₀M + a₁C`).
    pub fn linear_combination(&self, a: f64, other: &BandMatrix, b: f64) -> BandMatrix {
        assert_eq!((self.size, self.bandwidth), (other.size, other.bandwidth));
        BandMatrix {
            size: self.size,
            bandwidth: self.bandwidth,
            rows: self
                .rows
                .iter()
                .zip(&other.rows)
                .map(|(x, y)| a * x + b * y)
                .collect(),
        }
    }

    /// `y ← y + self · x`.
    pub fn mul_add_into(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.size && y.len() == self.size);
        let b = self.bandwidth;
        for (i, row) in self.rows.chunks_exact(b + 1).enumerate() {
            let first = i.saturating_sub(b);
            let mut acc = row[b] * x[i];
            for k in first..i {
                let a = row[b - (i - k)];
                acc += a * x[k];
                y[k] += a * x[i];
            }
            y[i] += acc;
        }
    }

    /// `xᵀ · self · x`.
    pub fn quadratic_form(&self, x: &[f64]) -> f64 {
        let mut y = vec![0.0; self.size];
        self.mul_add_into(x, &mut y);
        x.iter().zip(&y).map(|(a, b)| a * b).sum()
    }

    /// Dense copy (tests and the modal view).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        (0..self.size)
            .map(|i| (0..self.size).map(|j| self.get(i, j)).collect())
            .collect()
    }

    /// Factorises `self = L D Lᵀ`.
    pub fn factorize(&self) -> Result<BandLdlt, LinalgError> {
        let (n, b) = (self.size, self.bandwidth);
        // lower[i*b + (b - (i-k))] = L[i][k] for k in i-b..i; diag[i] = D[i].
        let mut lower = vec![0.0; n * b];
        let mut diag = vec![0.0; n];
        let scale = (0..n).map(|i| self.get(i, i).abs()).fold(0.0, f64::max);
        for i in 0..n {
            let first = i.saturating_sub(b);
            // Row i of L: L[i][j] = (A[i][j] − Σ_{k<j} L[i][k] L[j][k] D[k]) / D[j].
            for j in first..i {
                let mut s = self.get(i, j);
                for k in first.max(j.saturating_sub(b))..j {
                    s -= lower[i * b + b - (i - k)] * lower[j * b + b - (j - k)] * diag[k];
                }
                lower[i * b + b - (i - j)] = s / diag[j];
            }
            let mut d = self.get(i, i);
            for k in first..i {
                let l = lower[i * b + b - (i - k)];
                d -= l * l * diag[k];
            }
            if d.is_nan() || d <= scale * 1e-14 {
                return Err(LinalgError::NotPositiveDefinite {
                    equation: i,
                    pivot: d,
                });
            }
            diag[i] = d;
        }
        // Lᵀ by rows too, so that the backward sweep is also a contiguous dot product:
        // upper[i*b + d] = L[i+1+d][i].
        let mut upper = vec![0.0; n * b];
        for i in 0..n {
            for d in 0..b {
                let k = i + 1 + d;
                if k < n {
                    upper[i * b + d] = lower[k * b + b - (k - i)];
                }
            }
        }
        Ok(BandLdlt {
            size: n,
            bandwidth: b,
            lower,
            upper,
            inv_diag: diag.iter().map(|d| 1.0 / d).collect(),
        })
    }
}

/// A pair of symmetric band matrices `(A, B)` stored for the product `y ← A x + B z`, by
/// diagonals: diagonal `d` (offset `d − b`) of each matrix is one contiguous array over the
/// rows, zero where it leaves the matrix. The product then runs 8 rows at a time, one
/// diagonal after the other: independent multiply-adds over contiguous memory, which the
/// compiler vectorises (a row-by-row dot product is a chain of dependent additions and does
/// not vectorise). The additions of each row are still made in the order of its band, left to
/// right, so the result is bit for bit that of the row-wise dot product.
///
/// The rows done 8 at a time also have their values stored block by block, the 8 values of
/// every diagonal of a block side by side: the product then reads one stream of memory
/// instead of one per diagonal (28 for the planar beam's pair), which the hardware prefetcher
/// follows. Measured on the reference rail (`cargo bench --bench simulate -- rail_step`): the
/// step of a run alone 5.43 → 4.80 µs, a run at 120 km/h 87.0 → 77.7 ms; the same bits.
///
/// Each diagonal's term is two fused multiply-adds (`product_term`), the arithmetic of the
/// lock-step kernels' rows, so a lane's product is the bits of its product alone.
#[derive(Debug, Clone)]
pub struct BandPairOperator {
    size: usize,
    pub(crate) bandwidth: usize,
    // diagonals[(2 * d + m) * n + i] = matrix m (A: 0, B: 1) at (i, i + d − b), 0 outside.
    pub(crate) diagonals: Vec<f64>,
    // The same values of the rows done by blocks (`BandPairOperator::blocks`), block by block:
    // blocked[((k * (2b + 1) + d) * 2 + m) * 8 + r] is diagonals[(2 * d + m) * n + b + 8 k + r].
    blocked: Vec<f64>,
}

impl BandPairOperator {
    /// Stores `a` and `b` (same size and bandwidth) for [`BandPairOperator::mul_into`].
    pub fn new(a: &BandMatrix, b: &BandMatrix) -> Self {
        assert_eq!((a.size, a.bandwidth), (b.size, b.bandwidth));
        let (n, w) = (a.size, a.bandwidth);
        let mut diagonals = vec![0.0; 2 * (2 * w + 1) * n];
        for d in 0..2 * w + 1 {
            for (m, matrix) in [a, b].into_iter().enumerate() {
                for i in 0..n {
                    let j = i as isize + d as isize - w as isize;
                    if (0..n as isize).contains(&j) {
                        diagonals[(2 * d + m) * n + i] = matrix.get(i, j as usize);
                    }
                }
            }
        }
        let full = n.saturating_sub(2 * w) / BLOCK_ROWS;
        let mut blocked = Vec::with_capacity(full * (2 * w + 1) * 2 * BLOCK_ROWS);
        for k in 0..full {
            let i = w + k * BLOCK_ROWS;
            for d in 0..2 * w + 1 {
                for m in 0..2 {
                    blocked.extend_from_slice(&diagonals[(2 * d + m) * n + i..][..BLOCK_ROWS]);
                }
            }
        }
        Self {
            size: n,
            bandwidth: w,
            diagonals,
            blocked,
        }
    }

    /// `y ← A x + B z`; allocates nothing.
    pub fn mul_into(&self, x: &[f64], z: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.size && z.len() == self.size && y.len() == self.size);
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma(this: &BandPairOperator, x: &[f64], z: &[f64], y: &mut [f64]) {
                this.mul_into_with(x, z, y);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, x, z, y) };
        }
        self.mul_into_with(x, z, y);
    }

    /// [`Self::mul_into`]'s body, inlined into the caller: compiled for fused multiply-adds
    /// inside a function that enables them (see [`has_fma`]).
    #[inline(always)]
    pub(crate) fn mul_into_with(&self, x: &[f64], z: &[f64], y: &mut [f64]) {
        let (n, w) = (self.size, self.bandwidth);
        let done = match w {
            1 => self.blocks::<3>(x, z, y),
            3 => self.blocks::<7>(x, z, y),
            _ => 0..0,
        };
        let head = done.start.min(n);
        self.rows(0..head, x, z, y);
        self.rows(done.end.max(head)..n, x, z, y);
    }

    /// Any rows, one at a time (the edges, whose band leaves the matrix, and what the blocks
    /// leave over).
    #[inline(always)]
    fn rows(&self, rows: std::ops::Range<usize>, x: &[f64], z: &[f64], y: &mut [f64]) {
        let (n, w) = (self.size, self.bandwidth);
        for i in rows {
            let mut acc = 0.0;
            for d in 0..2 * w + 1 {
                let j = i + d;
                if j >= w && j - w < n {
                    let (a, b) = (
                        self.diagonals[2 * d * n + i],
                        self.diagonals[(2 * d + 1) * n + i],
                    );
                    acc = product_term(Scalar, acc, (a, x[j - w]), (b, z[j - w]));
                }
            }
            y[i] = acc;
        }
    }

    /// The rows `w..` whose band is inside the matrix, `LANES` rows at a time with the
    /// accumulators in registers (`W = 2w + 1` diagonals); returns the rows done.
    #[inline(always)]
    fn blocks<const W: usize>(
        &self,
        x: &[f64],
        z: &[f64],
        y: &mut [f64],
    ) -> std::ops::Range<usize> {
        const LANES: usize = BLOCK_ROWS;
        let start = self.bandwidth;
        // One block's values are contiguous (`blocked`): the pass reads one stream instead of
        // one per diagonal (28 for the beam), which the prefetcher follows.
        let chunks = self.blocked.chunks_exact(W * 2 * LANES);
        let full = chunks.len();
        for (block, values) in chunks.enumerate() {
            let i = start + block * LANES;
            y[i..i + LANES].copy_from_slice(&self.block::<W>(values, i, x, z));
        }
        start..start + full * LANES
    }

    /// Rows `i..i + BLOCK_ROWS` of `A x + B z` from one block of `blocked` (`values`), the
    /// accumulators in registers.
    #[inline(always)]
    fn block<const W: usize>(
        &self,
        values: &[f64],
        i: usize,
        x: &[f64],
        z: &[f64],
    ) -> [f64; BLOCK_ROWS] {
        const LANES: usize = BLOCK_ROWS;
        let w = self.bandwidth;
        let mut acc = [0.0; LANES];
        for d in 0..W {
            let a: &[f64; LANES] = values[2 * d * LANES..][..LANES].try_into().expect("block");
            let b: &[f64; LANES] = values[(2 * d + 1) * LANES..][..LANES]
                .try_into()
                .expect("block");
            let xs: &[f64; LANES] = x[i + d - w..][..LANES].try_into().expect("block");
            let zs: &[f64; LANES] = z[i + d - w..][..LANES].try_into().expect("block");
            for k in 0..LANES {
                acc[k] = product_term(Scalar, acc[k], (a[k], xs[k]), (b[k], zs[k]));
            }
        }
        acc
    }
}

/// Rows per block of [`BandPairOperator::mul_into`].
const BLOCK_ROWS: usize = 8;

/// One diagonal's term of a row of `A x + B z`: `acc + a x + b z` as two fused multiply-adds
/// (`b z + (a x + acc)`, each rounded once). The single run's product ([`Scalar`]) and the
/// lock-step kernels' rows both add their terms with it.
#[inline(always)]
fn product_term<O: LaneOps>(o: O, acc: O::V, (a, x): (O::V, O::V), (b, z): (O::V, O::V)) -> O::V {
    o.mul_add(b, z, o.mul_add(a, x, acc))
}

/// Whether the processor has AVX and fused multiply-add: the kernels whose arithmetic has
/// fused operations are then called through a function compiled for them. Without, the same
/// source gives the same bits through `f64::mul_add`'s exact software routine, much slower
/// (x86-64's baseline has no fused operation; other targets' compilers use their own).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx") && std::arch::is_x86_feature_detected!("fma")
}

/// `c − a b` with one rounding (a fused multiply-subtract): the operation of the substitutions'
/// unrolled rows, here and in every [`LaneOps`].
#[inline(always)]
pub(crate) fn mul_sub(c: f64, a: f64, b: f64) -> f64 {
    (-a).mul_add(b, c)
}

/// The factors `L D Lᵀ` of a [`BandMatrix`].
#[derive(Debug, Clone)]
pub struct BandLdlt {
    size: usize,
    pub(crate) bandwidth: usize,
    // lower[i*b + (b - (i-k))] = L[i][k]; upper[i*b + d] = L[i+1+d][i]; inv_diag[i] = 1/D[i].
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    pub(crate) inv_diag: Vec<f64>,
}

impl BandLdlt {
    /// Number of unknowns.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Solves `A x = rhs` in place; allocates nothing.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        self.solve_many([x]);
    }

    /// Solves `A x = b` and `A y = c` in place in one sweep. The two substitutions are
    /// independent dependency chains, so the processor overlaps them: two solves cost little
    /// more than one (a band solve is latency-bound, not flop-bound).
    pub fn solve_pair_in_place(&self, x: &mut [f64], y: &mut [f64]) {
        self.solve_many([x, y]);
    }

    /// Solves `A x = rhs` in place for a right-hand side that is zero outside `nonzero`, and
    /// returns the rows where the solution is not negligible; `x` is left zero elsewhere.
    ///
    /// The inverse of a band matrix decays away from the diagonal, very fast for the Newmark
    /// effective matrix (the `M/Δt²` term dominates at the scale of an element), so the
    /// response to a point load is confined to a few elements. The sweeps stop once `b`
    /// consecutive values have fallen below `1e-20` of the largest: what is dropped is far
    /// below rounding, and the cost is that of a few dozen rows instead of the whole matrix.
    pub fn solve_local_in_place(
        &self,
        x: &mut [f64],
        nonzero: std::ops::Range<usize>,
    ) -> std::ops::Range<usize> {
        let [support] = self.solve_local_many([x], [nonzero]);
        support
    }

    /// [`BandLdlt::solve_local_in_place`] for `R` right-hand sides at once, each with its own
    /// rows `nonzero[r]`; each gives bit for bit what it gives alone.
    ///
    /// Why: a substitution is a chain of dependent operations (each row waits for the one
    /// before), so one leaves most of the processor idle; the rows of `R` independent chains
    /// side by side take little more time than those of one.
    pub fn solve_local_many<const R: usize>(
        &self,
        xs: [&mut [f64]; R],
        nonzero: [std::ops::Range<usize>; R],
    ) -> [std::ops::Range<usize>; R] {
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma<const R: usize>(
                this: &BandLdlt,
                xs: [&mut [f64]; R],
                nonzero: [std::ops::Range<usize>; R],
            ) -> [std::ops::Range<usize>; R] {
                this.solve_local_many_with(xs, nonzero)
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, xs, nonzero) };
        }
        self.solve_local_many_with(xs, nonzero)
    }

    /// [`Self::solve_local_many`]'s body, inlined like [`Self::mul_into_with`]: the rows with a
    /// full band are the unrolled rows of [`Self::substitute`], fused operations in its order.
    #[inline(always)]
    fn solve_local_many_with<const R: usize>(
        &self,
        xs: [&mut [f64]; R],
        nonzero: [std::ops::Range<usize>; R],
    ) -> [std::ops::Range<usize>; R] {
        const NEGLIGIBLE: f64 = 1e-20;
        let (n, b) = (self.size, self.bandwidth);
        assert!(xs
            .iter()
            .zip(&nonzero)
            .all(|(x, rows)| x.len() == n && rows.start <= rows.end && rows.end <= n));
        let first = nonzero.clone().map(|rows| rows.start);
        // Forward: row i of every chain that has started and not yet stopped.
        let mut end = [n; R];
        let (mut largest, mut small_run, mut active) = ([0.0f64; R], [0usize; R], [true; R]);
        for i in first.iter().copied().min().unwrap_or(n)..n {
            for r in 0..R {
                if !active[r] || i < first[r] {
                    continue;
                }
                let x = &mut *xs[r];
                let s = if b == 3 && i >= first[r] + 3 {
                    // The general loop below for a full band of 3, without its loop.
                    let l: &[f64; 3] = self.lower[3 * i..3 * i + 3].try_into().expect("row");
                    let w: &[f64; 3] = x[i - 3..i].try_into().expect("rows");
                    mul_sub(mul_sub(mul_sub(x[i], l[0], w[0]), l[1], w[1]), l[2], w[2])
                } else {
                    let mut s = x[i];
                    for k in first[r].max(i.saturating_sub(b))..i {
                        s -= self.lower[i * b + b - (i - k)] * x[k];
                    }
                    s
                };
                x[i] = s;
                largest[r] = largest[r].max(s.abs());
                small_run[r] = if s.abs() <= NEGLIGIBLE * largest[r] {
                    small_run[r] + 1
                } else {
                    0
                };
                if i >= nonzero[r].end && small_run[r] > b {
                    end[r] = i + 1;
                    active[r] = false;
                }
            }
            if active.iter().all(|&a| !a) {
                break;
            }
        }
        for r in 0..R {
            for i in first[r]..end[r] {
                xs[r][i] *= self.inv_diag[i];
            }
        }
        // Backward, from each chain's end.
        let mut start = [0; R];
        (largest, small_run, active) = ([0.0; R], [0; R], [true; R]);
        for i in (0..end.iter().copied().max().unwrap_or(0)).rev() {
            for r in 0..R {
                if !active[r] || i >= end[r] {
                    continue;
                }
                let x = &mut *xs[r];
                let s = if b == 3 && i + 3 < end[r] {
                    let u: &[f64; 3] = self.upper[3 * i..3 * i + 3].try_into().expect("row");
                    let w: &[f64; 3] = x[i + 1..i + 4].try_into().expect("rows");
                    mul_sub(mul_sub(mul_sub(x[i], u[0], w[0]), u[1], w[1]), u[2], w[2])
                } else {
                    let mut s = x[i];
                    for d in (0..b).filter(|d| i + 1 + d < end[r]) {
                        s -= self.upper[i * b + d] * x[i + 1 + d];
                    }
                    s
                };
                x[i] = s;
                largest[r] = largest[r].max(s.abs());
                small_run[r] = if s.abs() <= NEGLIGIBLE * largest[r] {
                    small_run[r] + 1
                } else {
                    0
                };
                if i < first[r] && small_run[r] > b {
                    start[r] = i;
                    active[r] = false;
                }
            }
            if active.iter().all(|&a| !a) {
                break;
            }
        }
        std::array::from_fn(|r| start[r]..end[r])
    }

    /// `x ← (L D Lᵀ)⁻¹ (A p + B q + load)` for the pair `A`, `B` of `product`: bit for bit
    /// [`BandPairOperator::mul_into`], `x += load` and [`Self::solve_in_place`] (the same
    /// operations in the same order), in fewer passes. Allocates nothing.
    ///
    /// Why: the forward substitution is a chain of dependent operations, one fused
    /// multiply-subtract per row (4 cycles), that leaves the vector units idle, while the
    /// product is independent vector work. Here the product is made block by block (8 rows)
    /// just before the chain reaches the block, so the processor runs the two side by side
    /// instead of one pass after the other. Measured on the reference rail (602 unknowns,
    /// session 17's AMD Zen 5): the product and the solve 2.42 µs one after the other, 1.98 µs
    /// here in AVX code, 1.76 µs in AVX-512 code (a block of 8 rows in one register), against
    /// 1.44 µs for the solve alone. Whether it pays depends on the processor:
    /// [`fused_product_and_solve_pays`].
    pub fn product_and_solve(
        &self,
        product: &BandPairOperator,
        p: &[f64],
        q: &[f64],
        load: &[f64],
        x: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_fma() && std::arch::is_x86_feature_detected!("avx512f") {
            #[target_feature(enable = "avx512f,avx,fma")]
            fn with_avx512(
                this: &BandLdlt,
                product: &BandPairOperator,
                (p, q, load): (&[f64], &[f64], &[f64]),
                x: &mut [f64],
            ) {
                this.product_and_solve_with(product, p, q, load, x);
            }
            // SAFETY: the processor has AVX-512F, AVX and FMA.
            return unsafe { with_avx512(self, product, (p, q, load), x) };
        }
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma(
                this: &BandLdlt,
                product: &BandPairOperator,
                (p, q, load): (&[f64], &[f64], &[f64]),
                x: &mut [f64],
            ) {
                this.product_and_solve_with(product, p, q, load, x);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, product, (p, q, load), x) };
        }
        self.product_and_solve_with(product, p, q, load, x);
    }

    /// [`Self::product_and_solve`]'s body, inlined like [`Self::mul_into_with`].
    #[inline(always)]
    pub(crate) fn product_and_solve_with(
        &self,
        product: &BandPairOperator,
        p: &[f64],
        q: &[f64],
        load: &[f64],
        x: &mut [f64],
    ) {
        const B: usize = 3;
        let n = self.size;
        assert!(
            product.size == n && p.len() == n && q.len() == n && load.len() == n && x.len() == n
        );
        let add_load = |x: &mut [f64], rows: std::ops::Range<usize>| {
            for (x, f) in x[rows.clone()].iter_mut().zip(&load[rows]) {
                *x += f;
            }
        };
        if self.bandwidth != B || product.bandwidth != B || n <= 2 * B {
            product.mul_into_with(p, q, x);
            add_load(x, 0..n);
            return self.solve_many_with([x]);
        }
        // The first rows as `substitute` does them (the band leaves the matrix).
        product.rows(0..B, p, q, x);
        add_load(x, 0..B);
        self.forward_rows(0..B, &mut [&mut *x]);
        let mut w: [f64; B] = x[..B].try_into().expect("rows");
        // One row of `substitute`'s unrolled forward sweep.
        let chain = |i: usize, x: &mut [f64], w: &mut [f64; B]| {
            let l: &[f64; B] = self.lower[i * B..(i + 1) * B].try_into().expect("row of L");
            let s = mul_sub(mul_sub(mul_sub(x[i], l[0], w[0]), l[1], w[1]), l[2], w[2]);
            x[i] = s;
            *w = [w[1], w[2], s];
        };
        let blocks = product.blocked.chunks_exact(2 * (2 * B + 1) * BLOCK_ROWS);
        let done = B + blocks.len() * BLOCK_ROWS;
        for (k, values) in blocks.enumerate() {
            let i = B + k * BLOCK_ROWS;
            let sums = product.block::<{ 2 * B + 1 }>(values, i, p, q);
            let f: &[f64; BLOCK_ROWS] = load[i..i + BLOCK_ROWS].try_into().expect("block");
            for (r, x) in x[i..i + BLOCK_ROWS].iter_mut().enumerate() {
                *x = sums[r] + f[r];
            }
            for r in i..i + BLOCK_ROWS {
                chain(r, x, &mut w);
            }
        }
        product.rows(done..n, p, q, x);
        add_load(x, done..n);
        for r in done..n {
            chain(r, x, &mut w);
        }
        let mut vs = [x];
        self.scale(&mut vs);
        self.backward_unrolled::<B, 1>(&mut vs);
    }

    fn solve_many<const R: usize>(&self, vs: [&mut [f64]; R]) {
        assert!(vs.iter().all(|v| v.len() == self.size));
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            #[target_feature(enable = "avx,fma")]
            fn with_fma<const R: usize>(this: &BandLdlt, vs: [&mut [f64]; R]) {
                this.solve_many_with(vs);
            }
            // SAFETY: the processor has AVX and FMA.
            return unsafe { with_fma(self, vs) };
        }
        self.solve_many_with(vs);
    }

    /// [`Self::solve_many`]'s body, inlined like [`Self::mul_into_with`].
    #[inline(always)]
    pub(crate) fn solve_many_with<const R: usize>(&self, mut vs: [&mut [f64]; R]) {
        match self.bandwidth {
            1 => self.substitute::<1, R>(&mut vs),
            3 => self.substitute::<3, R>(&mut vs),
            _ => {
                self.forward_rows(0..self.size, &mut vs);
                self.scale(&mut vs);
                self.backward_rows((0..self.size).rev(), &mut vs);
            }
        }
    }

    /// Forward substitution `L y = b` on the given rows, any bandwidth.
    fn forward_rows<const R: usize>(&self, rows: std::ops::Range<usize>, vs: &mut [&mut [f64]; R]) {
        let b = self.bandwidth;
        for i in rows {
            for v in vs.iter_mut() {
                let mut s = v[i];
                for k in i.saturating_sub(b)..i {
                    s -= self.lower[i * b + b - (i - k)] * v[k];
                }
                v[i] = s;
            }
        }
    }

    /// Backward substitution `Lᵀ x = y` on the given rows (in the order given), any bandwidth.
    fn backward_rows<const R: usize>(
        &self,
        rows: impl Iterator<Item = usize>,
        vs: &mut [&mut [f64]; R],
    ) {
        let (n, b) = (self.size, self.bandwidth);
        for i in rows {
            for v in vs.iter_mut() {
                let mut s = v[i];
                for d in (0..b).rev().filter(|d| i + 1 + d < n) {
                    s -= self.upper[i * b + d] * v[i + 1 + d];
                }
                v[i] = s;
            }
        }
    }

    fn scale<const R: usize>(&self, vs: &mut [&mut [f64]; R]) {
        for v in vs.iter_mut() {
            for (x, d) in v.iter_mut().zip(&self.inv_diag) {
                *x *= d;
            }
        }
    }

    /// Both sweeps with a fixed bandwidth `B`, so that the inner loops unroll; the first and
    /// last `B` rows, whose band leaves the matrix, go through the general loops.
    ///
    /// Each `s − l w` of the unrolled rows is one fused multiply-subtract (one rounding,
    /// [`mul_sub`]), the newest value last: a row then waits on one fused operation for the row
    /// before (4 cycles), not on a multiply and a subtraction (8). Measured on the reference
    /// rail: 2.96 → 1.6 µs per solve. The lock-step kernels do the same operations.
    #[inline(always)]
    fn substitute<const B: usize, const R: usize>(&self, vs: &mut [&mut [f64]; R]) {
        let n = self.size;
        if n <= 2 * B {
            self.forward_rows(0..n, vs);
            self.scale(vs);
            return self.backward_rows((0..n).rev(), vs);
        }
        // The last B solved values of each vector ride along in registers (`window`), so a
        // row waits on one multiply-add, not on a store and a reload of the row before.
        self.forward_rows(0..B, vs);
        let mut window = [[0.0; B]; R];
        for (w, v) in window.iter_mut().zip(vs.iter()) {
            w.copy_from_slice(&v[..B]);
        }
        for i in B..n {
            let l: &[f64; B] = self.lower[i * B..(i + 1) * B].try_into().expect("row of L");
            for (w, v) in window.iter_mut().zip(vs.iter_mut()) {
                let mut s = v[i];
                for d in 0..B {
                    s = mul_sub(s, l[d], w[d]);
                }
                v[i] = s;
                for d in 1..B {
                    w[d - 1] = w[d];
                }
                w[B - 1] = s;
            }
        }
        self.scale(vs);
        self.backward_unrolled::<B, R>(vs);
    }

    /// The backward sweep of [`Self::substitute`] (`n > 2 B`): the last `B` rows with the
    /// general loop, the others unrolled, the newest value last.
    #[inline(always)]
    fn backward_unrolled<const B: usize, const R: usize>(&self, vs: &mut [&mut [f64]; R]) {
        let n = self.size;
        self.backward_rows((n - B..n).rev(), vs);
        let mut window = [[0.0; B]; R];
        for (w, v) in window.iter_mut().zip(vs.iter()) {
            w.copy_from_slice(&v[n - B..]);
        }
        for i in (0..n - B).rev() {
            let u: &[f64; B] = self.upper[i * B..(i + 1) * B]
                .try_into()
                .expect("row of Lᵀ");
            for (w, v) in window.iter_mut().zip(vs.iter_mut()) {
                let mut s = v[i];
                for d in (0..B).rev() {
                    s = mul_sub(s, u[d], w[d]);
                }
                v[i] = s;
                for d in (1..B).rev() {
                    w[d] = w[d - 1];
                }
                w[0] = s;
            }
        }
    }
}

/// Whether [`BandLdlt::product_and_solve`] (the product made alongside the forward
/// substitution) is faster on this processor than [`BandPairOperator::mul_into`] and
/// [`BandLdlt::solve_in_place`] one after the other: measured once per process, on a band
/// system of the reference rail's size, in about a millisecond.
///
/// Why measured, not assumed: the fused pass pays only when the processor keeps the product's
/// vector work in flight beside the substitution chain. On session 17's AMD Zen 5 it made a
/// run at 120 km/h a fifth faster; sessions 8 and 10 found similar fusions no faster, or
/// slower, on their processors (README, Performance). Both ways give the same bits, so the
/// choice changes the speed only.
pub fn fused_product_and_solve_pays() -> bool {
    static PAYS: std::sync::LazyLock<bool> = std::sync::LazyLock::new(|| {
        // 602 unknowns of half-bandwidth 3, diagonally dominant like the effective matrix.
        let n = 602;
        let band = |diagonal: f64| {
            let mut a = BandMatrix::zeros(n, 3);
            for i in 0..n {
                a.add(i, i, diagonal);
                for d in 1..=3.min(i) {
                    a.add(i, i - d, 0.5 / d as f64);
                }
            }
            a
        };
        let (a, b) = (band(4.0), band(3.0));
        let Ok(factor) = band(8.0).factorize() else {
            return false;
        };
        let product = BandPairOperator::new(&a, &b);
        let input = |k: f64| (0..n).map(|i| (i as f64 * k).sin()).collect::<Vec<f64>>();
        let (p, q, load) = (input(0.37), input(0.11), input(0.05));
        let mut x = vec![0.0; n];
        let mut time = |fused: bool| {
            let start = std::time::Instant::now();
            for _ in 0..40 {
                if fused {
                    factor.product_and_solve(&product, &p, &q, &load, &mut x);
                } else {
                    product.mul_into(&p, &q, &mut x);
                    for (x, f) in x.iter_mut().zip(&load) {
                        *x += f;
                    }
                    factor.solve_in_place(&mut x);
                }
                std::hint::black_box(&mut x);
            }
            start.elapsed()
        };
        // The fastest of 5 alternating rounds of each, so that a pause of the process or a
        // change of clock does not decide.
        let (mut fused, mut apart) = (std::time::Duration::MAX, std::time::Duration::MAX);
        for _ in 0..5 {
            fused = fused.min(time(true));
            apart = apart.min(time(false));
        }
        fused < apart
    });
    *PAYS
}

/// Runs advanced together by [`LaneBand`]: eight, one 512-bit vector of `f64` (two 256-bit
/// ones without AVX-512). Measured against four on the study benchmark
/// (`cargo bench --bench simulate -- study_runs_per_core`): see the README's Performance.
pub const LANES: usize = 8;

/// [`LANES`] values of `f64`, one per lane, as stored by the lock-step kernels.
pub type LaneVector = wide::f64x8;

/// [`LANES`] band systems of the same size and half-bandwidth 3 (the planar beam's) stored
/// interleaved, value `[i][lane]`: the product `A x + B z` of a [`BandPairOperator`] and the
/// solve of a [`BandLdlt`] of all of them at once, so that the independent runs of a study
/// advance in lock-step.
///
/// Why: one solve is a chain of dependent operations (each row waits for the one before), so a
/// single run leaves most of the processor idle; the chains of several runs side by side take
/// about the time of one, and the multiply-adds of several runs fill a vector register each.
/// With 8 lanes the step streams up to ≈ 650 KB through the level-2 cache, so each matrix is
/// stored once (its lower band and diagonal; the upper band is read from the rows below, the
/// same values since the matrices are symmetric), and the product, the forward substitution
/// and whatever produces `x` and `z` (the Newmark update, see `LaneBand::product_and_solve`)
/// run in one pass. That pass is bound by its instructions, not by that traffic: with the
/// band's loop, its bounds and branches, the processor executed twice the instructions and the
/// step took 1.7 × as long (session 19, now `interior_row`). Where the registers hold the last
/// 4 rows (AVX-512), the pass reads each stored value once and uses it for both its terms,
/// `(i, j)` and `(j, i)`: 8 loads per row instead of 14, and 0.84–0.91 × the step (session 23;
/// `Ring`, `LaneOps::RING_IN_REGISTERS`).
///
/// Each lane performs exactly the operations, in the same order, of its own
/// [`BandPairOperator::mul_into`] and [`BandLdlt::solve_in_place`]: its results are bit for bit
/// those of a run alone. The kernels are generic over the arithmetic (`LaneOps`: AVX-512, AVX
/// or portable), because the compiler, left to vectorise `[f64; 4]` loops itself, shuffled
/// values across rows and was no faster than one run at a time.
#[derive(Debug, Clone)]
pub struct LaneBand {
    size: usize,
    values: LaneValues,
}

/// The matrices of a [`LaneBand`]: one copy per lane, or one for all when every lane's are
/// the same bits.
///
/// Why the shared copy: a study's samples often change only the pantograph (in a Saltelli
/// design, every column of a pantograph parameter), so runs with the same rail can fill a
/// group. Each lane then reads the one copy (broadcast), which cuts the step's traffic by
/// more than half; each lane still performs exactly its own operations on the same values.
#[derive(Debug, Clone)]
enum LaneValues {
    PerLane {
        // products[8 i + 2 d + m] = matrix m (A: 0, B: 1) at (i, i + d − 3) for d = 0..=3, per
        // lane: one row's lower band and diagonal are contiguous.
        products: Vec<LaneVector>,
        // lower[3 i + d] = L[i][i − 3 + d] and inv_diag[i] = 1/D[i], as in BandLdlt, per lane
        // (BandLdlt's `upper` holds the same values; the backward pass reads them here).
        lower: Vec<LaneVector>,
        inv_diag: Vec<LaneVector>,
    },
    /// The same layout, one value for all lanes.
    Shared {
        products: Vec<f64>,
        lower: Vec<f64>,
        inv_diag: Vec<f64>,
    },
}

impl LaneBand {
    /// Interleaves [`LANES`] (product, factors) pairs; `None` unless all have the same size
    /// (> 6) and half-bandwidth 3. Stores them once when all are the same bits.
    pub fn new(systems: [(&BandPairOperator, &BandLdlt); LANES]) -> Option<Self> {
        let n = systems[0].1.size;
        if n <= 6
            || systems
                .iter()
                .any(|(p, f)| p.size != n || f.size != n || p.bandwidth != 3 || f.bandwidth != 3)
        {
            return None;
        }
        // Entry 8 i + 2 d + m of row i, diagonal d ≤ 3, is BandPairOperator's (2 d + m, i).
        let product = |l: usize, k: usize| systems[l].0.diagonals[(k % 8) * n + k / 8];
        let lower = |l: usize, k: usize| systems[l].1.lower[k];
        let inv_diag = |l: usize, k: usize| systems[l].1.inv_diag[k];
        let same = |get: &dyn Fn(usize, usize) -> f64, len: usize| {
            (0..len).all(|k| (1..LANES).all(|l| get(l, k).to_bits() == get(0, k).to_bits()))
        };
        let values = if same(&product, 8 * n) && same(&lower, 3 * n) && same(&inv_diag, n) {
            let first = |get: &dyn Fn(usize, usize) -> f64, len: usize| -> Vec<f64> {
                (0..len).map(|k| get(0, k)).collect()
            };
            LaneValues::Shared {
                products: first(&product, 8 * n),
                lower: first(&lower, 3 * n),
                inv_diag: first(&inv_diag, n),
            }
        } else {
            let interleave = |get: &dyn Fn(usize, usize) -> f64, len: usize| -> Vec<LaneVector> {
                (0..len)
                    .map(|k| {
                        LaneVector::from(std::array::from_fn::<f64, LANES, _>(|lane| get(lane, k)))
                    })
                    .collect()
            };
            LaneValues::PerLane {
                products: interleave(&product, 8 * n),
                lower: interleave(&lower, 3 * n),
                inv_diag: interleave(&inv_diag, n),
            }
        };
        Some(Self { size: n, values })
    }

    /// Whether all lanes share one copy of the matrices (they are the same bits).
    pub fn is_shared(&self) -> bool {
        matches!(self.values, LaneValues::Shared { .. })
    }

    /// Number of unknowns of each system.
    pub fn size(&self) -> usize {
        self.size
    }

    /// `x ← (L D Lᵀ)⁻¹ (A p + B q + load)` in every lane, with the arithmetic `o`, where row `j`
    /// of `p` and `q` is `inputs(j, x[j])`, called once per row in increasing `j` and before `x[j]`
    /// is overwritten (so `inputs` may read the old `x`: the Newmark update reads the new
    /// displacement there); without a second matrix (`ProductInputs::SECOND`), `A p + load`;
    /// rows `3 ≤ i < n − 3` of the solution are stored as `inputs.solved(i, x_i)`. Allocates
    /// nothing.
    ///
    /// One pass does the product and the forward substitution: `p` and `q` live in a ring of
    /// 8 rows (`i − 3 ..= i + 3` are needed by row `i`), so they never go to memory.
    #[inline(always)]
    pub(crate) fn product_and_solve<O: LaneOps>(
        &self,
        o: O,
        x: &mut [O::V],
        load: &[O::V],
        inputs: impl ProductInputs<O::V>,
    ) {
        match &self.values {
            LaneValues::PerLane {
                products,
                lower,
                inv_diag,
            } => {
                let rows = PerLane::<O> {
                    products: bytemuck::cast_slice(products),
                    lower: bytemuck::cast_slice(lower),
                    inv_diag: bytemuck::cast_slice(inv_diag),
                };
                Self::product_and_solve_with(self.size, o, rows, x, load, inputs);
            }
            LaneValues::Shared {
                products,
                lower,
                inv_diag,
            } => {
                let rows = Broadcast {
                    o,
                    products,
                    lower,
                    inv_diag,
                };
                Self::product_and_solve_with(self.size, o, rows, x, load, inputs);
            }
        }
    }

    /// [`LaneBand::product_and_solve`] on the values `m`, however they are stored: the first
    /// pass (the product, the forward substitution and the inputs, row by row), then the
    /// backward substitution.
    #[inline(always)]
    fn product_and_solve_with<O: LaneOps>(
        n: usize,
        o: O,
        m: impl RowValues<O>,
        x: &mut [O::V],
        load: &[O::V],
        mut inputs: impl ProductInputs<O::V>,
    ) {
        assert!(x.len() == n && load.len() == n && n > 6);
        m.assert_rows(n);
        if O::RING_IN_REGISTERS {
            Self::first_pass_in_ring(n, o, m, x, load, &mut inputs);
        } else {
            Self::first_pass_by_rows(n, o, m, x, load, &mut inputs);
        }
        // Backward, from the end; L[i + 1 + d][i] is lower[3 (i + 1 + d) + 2 − d].
        for i in (n - 3..n).rev() {
            let mut s = x[i];
            for d in (0..3).rev().filter(|d| i + 1 + d < n) {
                s = o.sub(s, o.mul(m.lower(3 * (i + 1 + d) + 2 - d), x[i + 1 + d]));
            }
            x[i] = s;
        }
        let mut w = (x[n - 3], x[n - 2], x[n - 1]);
        for i in (3..n - 3).rev() {
            let s = backward(o, m, i, x[i], &mut w);
            x[i] = inputs.solved(i, s);
        }
        for i in (0..3).rev() {
            x[i] = backward(o, m, i, x[i], &mut w);
        }
    }

    /// The first pass with the last 4 rows in registers ([`Ring`]): each stored value read
    /// once. `RING_IN_REGISTERS` arithmetic only: with fewer registers the ring spills.
    #[inline(always)]
    fn first_pass_in_ring<O: LaneOps>(
        n: usize,
        o: O,
        m: impl RowValues<O>,
        x: &mut [O::V],
        load: &[O::V],
        mut inputs: impl ProductInputs<O::V>,
    ) {
        let mut ring = Ring {
            p: [o.zero(); 4],
            q: [o.zero(); 4],
            sums: [o.zero(); 4],
        };
        // Times 0..3: rows 0..3, whose band leaves the matrix on the left (the values stored
        // there are zero, and so are the inputs of the rows before row 0: their terms add
        // zeros to sums that start at zero, as if they were skipped).
        for i in 0..3 {
            ring.time(o, m, i, x, &mut inputs);
        }
        // Times 3..6 finish rows 0..3, forward-substituted with the general loop (the unscaled
        // values kept in `head`); from then on the 3 rows before ride along in registers, and
        // each row is scaled by 1/D as soon as it is done.
        let mut head = [o.zero(); 3];
        for r in 0..3 {
            let s = o.add(ring.time(o, m, r + 3, x, &mut inputs), load[r]);
            x[r] = forward_head(o, m, r, s, &mut head);
        }
        let mut w = head;
        // Two times per iteration: medians 3–4 % below one at a time (session 23).
        const UNROLL: usize = 2;
        let mut i = 6;
        while i + UNROLL <= n {
            for k in 0..UNROLL {
                let r = i + k - 3;
                let s = o.add(ring.time(o, m, i + k, x, &mut inputs), load[r]);
                x[r] = forward(o, m, r, s, &mut w);
            }
            i += UNROLL;
        }
        for i in i..n {
            let r = i - 3;
            let s = o.add(ring.time(o, m, i, x, &mut inputs), load[r]);
            x[r] = forward(o, m, r, s, &mut w);
        }
        // Rows n − 3 .. n have all their terms.
        for (k, r) in (n - 3..n).enumerate() {
            let s = o.add(ring.sums[1 + k], load[r]);
            x[r] = forward(o, m, r, s, &mut w);
        }
    }

    /// The first pass row by row, each row's whole band read (its upper part from the rows
    /// below), the inputs 3 rows ahead in a ring of 8 on the stack.
    #[inline(always)]
    fn first_pass_by_rows<O: LaneOps, I: ProductInputs<O::V>>(
        n: usize,
        o: O,
        m: impl RowValues<O>,
        x: &mut [O::V],
        load: &[O::V],
        mut inputs: I,
    ) {
        let (mut p, mut q) = ([o.zero(); 8], [o.zero(); 8]);
        for j in 0..3 {
            (p[j], q[j]) = inputs.row(j, x[j]);
        }
        // Forward substitution, the first 3 rows with the general loop (the unscaled values
        // kept in `head`), then the 3 rows before ride along in registers; each row is
        // scaled by 1/D as soon as it is done.
        let mut head = [o.zero(); 3];
        for i in 0..3 {
            (p[(i + 3) & 7], q[(i + 3) & 7]) = inputs.row(i + 3, x[i + 3]);
            let s = product_row::<O, I>(o, m, n, i, &p, &q, load[i]);
            x[i] = forward_head(o, m, i, s, &mut head);
        }
        let mut w = head;
        let mut row = |i: usize, slot: usize, x: &mut [O::V]| {
            interior_row(
                o,
                m,
                i,
                slot,
                x,
                load,
                &mut inputs,
                (&mut p, &mut q),
                &mut w,
            );
        };
        // The interior rows, whose band is whole.
        for i in 3..n - 3 {
            row(i, i & 7, x);
        }
        for i in n - 3..n {
            let s = product_row::<O, I>(o, m, n, i, &p, &q, load[i]);
            x[i] = forward(o, m, i, s, &mut w);
        }
    }
}

/// The values of a [`LaneBand`] as the kernel reads them, at the indices of its layout
/// (`LaneValues`). A trait with `#[inline(always)]` methods, for the same reason as
/// [`ProductInputs`].
trait RowValues<O: LaneOps>: Copy {
    /// `products[k]` of all lanes.
    fn product(self, k: usize) -> O::V;
    /// `lower[k]` of all lanes.
    fn lower(self, k: usize) -> O::V;
    /// `inv_diag[i]` of all lanes.
    fn inv_diag(self, i: usize) -> O::V;
    /// The whole band of row `i < n − 3` of `A` and `B` by diagonal, `A` then `B` for each:
    /// `[A(i, i − 3), B(i, i − 3), …, A(i, i + 3), B(i, i + 3)]`, from one bounds check.
    fn band(self, i: usize) -> [O::V; 14];
    /// Row `i`'s lower band and diagonal of `A` and `B`, `products[8 i .. 8 i + 8]`.
    fn lower_band(self, i: usize) -> [O::V; 8];
    /// `lower[3 i ..= 3 i + 2]`.
    fn lower_row(self, i: usize) -> [O::V; 3];
    /// Panics unless the values are those of `n` rows: checked once, so that the compiler
    /// can drop the checks of each row's reads. Written out in each implementation: one
    /// provided method over the three lengths (one assert instead of two) made the
    /// partitioned rail's step 10–15 % slower (medians 1.07–1.32 against 0.93–1.18 µs, the
    /// two binaries in turn, session 24).
    fn assert_rows(self, n: usize);
}

/// Every value broadcast to all lanes. A function, not `array::map` with a closure, so that it
/// is compiled with the instruction set of the kernel it is inlined into.
#[inline(always)]
fn splat_all<O: LaneOps, const K: usize>(o: O, values: [f64; K]) -> [O::V; K] {
    let mut out = [o.zero(); K];
    for k in 0..K {
        out[k] = o.splat(values[k]);
    }
    out
}

/// The 14 entries of [`RowValues::band`] among the 26 values from `products[8 i]` on: row `i`'s
/// lower band and diagonal (its first 8), then `(i, i + 1 + e)` stored in row `i + 1 + e` at
/// diagonal `2 − e`.
#[inline(always)]
fn band_of<T: Copy>(w: &[T; 26]) -> [T; 14] {
    [
        w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[12], w[13], w[18], w[19], w[24], w[25],
    ]
}

/// One value per lane, interleaved.
struct PerLane<'a, O: LaneOps> {
    products: &'a [O::V],
    lower: &'a [O::V],
    inv_diag: &'a [O::V],
}

impl<O: LaneOps> Clone for PerLane<'_, O> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<O: LaneOps> Copy for PerLane<'_, O> {}

impl<O: LaneOps> RowValues<O> for PerLane<'_, O> {
    #[inline(always)]
    fn product(self, k: usize) -> O::V {
        self.products[k]
    }
    #[inline(always)]
    fn lower(self, k: usize) -> O::V {
        self.lower[k]
    }
    #[inline(always)]
    fn inv_diag(self, i: usize) -> O::V {
        self.inv_diag[i]
    }
    #[inline(always)]
    fn band(self, i: usize) -> [O::V; 14] {
        band_of(self.products[8 * i..8 * i + 26].try_into().unwrap())
    }
    #[inline(always)]
    fn lower_band(self, i: usize) -> [O::V; 8] {
        self.products[8 * i..8 * i + 8].try_into().unwrap()
    }
    #[inline(always)]
    fn lower_row(self, i: usize) -> [O::V; 3] {
        self.lower[3 * i..3 * i + 3].try_into().unwrap()
    }
    #[inline(always)]
    fn assert_rows(self, n: usize) {
        assert!(self.products.len() == 8 * n && self.lower.len() == 3 * n);
        assert!(self.inv_diag.len() == n);
    }
}

/// One value for all lanes, broadcast as it is read.
#[derive(Clone, Copy)]
struct Broadcast<'a, O: LaneOps> {
    o: O,
    products: &'a [f64],
    lower: &'a [f64],
    inv_diag: &'a [f64],
}

impl<O: LaneOps> RowValues<O> for Broadcast<'_, O> {
    #[inline(always)]
    fn product(self, k: usize) -> O::V {
        self.o.splat(self.products[k])
    }
    #[inline(always)]
    fn lower(self, k: usize) -> O::V {
        self.o.splat(self.lower[k])
    }
    #[inline(always)]
    fn inv_diag(self, i: usize) -> O::V {
        self.o.splat(self.inv_diag[i])
    }
    #[inline(always)]
    fn band(self, i: usize) -> [O::V; 14] {
        let w: &[f64; 26] = self.products[8 * i..8 * i + 26].try_into().unwrap();
        splat_all(self.o, band_of(w))
    }
    #[inline(always)]
    fn lower_band(self, i: usize) -> [O::V; 8] {
        let w: &[f64; 8] = self.products[8 * i..8 * i + 8].try_into().unwrap();
        splat_all(self.o, *w)
    }
    #[inline(always)]
    fn lower_row(self, i: usize) -> [O::V; 3] {
        let w: &[f64; 3] = self.lower[3 * i..3 * i + 3].try_into().unwrap();
        splat_all(self.o, *w)
    }
    #[inline(always)]
    fn assert_rows(self, n: usize) {
        assert!(self.products.len() == 8 * n && self.lower.len() == 3 * n);
        assert!(self.inv_diag.len() == n);
    }
}

/// The last 4 rows of [`LaneBand::product_and_solve`]'s first pass, oldest first: their
/// inputs `p`, `q` and the sums of their products so far. Shifted at each time, not indexed by
/// row: with constant indices only, the compiler keeps them in registers.
struct Ring<V> {
    p: [V; 4],
    q: [V; 4],
    sums: [V; 4],
}

impl<V: Copy> Ring<V> {
    /// Time `i` of the first pass: row `i`'s inputs, then the 8 values of its lower band and
    /// diagonal, each read once for its two terms: `(i, j)` times row `j`'s inputs into row
    /// `i`'s sum, and `(j, i)` (the same value: the matrices are symmetric) times row `i`'s
    /// into row `j`'s. So every row's terms are added left to right, as [`BandPairOperator`]
    /// adds them (columns `r − 3 ..= r` at time `r`, column `r + 1 + e` at time `r + 1 + e`),
    /// with 8 values read per row instead of 14. Row `i − 3` has all its terms after this
    /// time: its sum is returned.
    #[inline(always)]
    fn time<O: LaneOps<V = V>, I: ProductInputs<V>>(
        &mut self,
        o: O,
        m: impl RowValues<O>,
        i: usize,
        x: &[V],
        inputs: &mut I,
    ) -> V {
        let (p, q) = inputs.row(i, x[i]);
        let [_, p1, p2, p3] = self.p;
        let [_, q1, q2, q3] = self.q;
        self.p = [p1, p2, p3, p];
        self.q = [q1, q2, q3, q];
        let band = m.lower_band(i);
        let [_, mut s1, mut s2, mut s3] = self.sums;
        s1 = lane_term::<O, I>(o, s1, (band[0], p), (band[1], q));
        s2 = lane_term::<O, I>(o, s2, (band[2], p), (band[3], q));
        s3 = lane_term::<O, I>(o, s3, (band[4], p), (band[5], q));
        let mut sum = o.zero();
        for d in 0..4 {
            let term = ((band[2 * d], self.p[d]), (band[2 * d + 1], self.q[d]));
            sum = lane_term::<O, I>(o, sum, term.0, term.1);
        }
        self.sums = [s1, s2, s3, sum];
        s1
    }
}

/// Row `i < n − 3`'s backward substitution, `s` its value after the forward one and `w` the
/// rows `i + 1 ..= i + 3` (shifted to start with row `i`'s).
#[inline(always)]
fn backward<O: LaneOps>(
    o: O,
    m: impl RowValues<O>,
    i: usize,
    s: O::V,
    (w0, w1, w2): &mut (O::V, O::V, O::V),
) -> O::V {
    let mut s = s;
    s = o.mul_sub(s, m.lower(3 * (i + 3)), *w2);
    s = o.mul_sub(s, m.lower(3 * (i + 2) + 1), *w1);
    s = o.mul_sub(s, m.lower(3 * (i + 1) + 2), *w0);
    (*w0, *w1, *w2) = (s, *w0, *w1);
    s
}

/// Row `r < 3`'s forward substitution, `s` its right-hand side and `head` the rows before it,
/// unscaled (row `r`'s kept there too): `x[r]`. As [`BandLdlt::solve_in_place`]'s first rows,
/// a product then a difference.
#[inline(always)]
fn forward_head<O: LaneOps>(
    o: O,
    m: impl RowValues<O>,
    r: usize,
    s: O::V,
    head: &mut [O::V; 3],
) -> O::V {
    let mut s = s;
    for k in 0..r {
        s = o.sub(s, o.mul(m.lower(r * 3 + 3 - (r - k)), head[k]));
    }
    head[r] = s;
    o.mul(s, m.inv_diag(r))
}

/// Row `r ≥ 3`'s forward substitution, `s` its right-hand side and `w` the rows `r − 3 ..= r − 1`
/// before scaling (shifted to end with row `r`'s): `x[r]`.
#[inline(always)]
fn forward<O: LaneOps>(o: O, m: impl RowValues<O>, r: usize, s: O::V, w: &mut [O::V; 3]) -> O::V {
    let lower = m.lower_row(r);
    let mut s = s;
    s = o.mul_sub(s, lower[0], w[0]);
    s = o.mul_sub(s, lower[1], w[1]);
    s = o.mul_sub(s, lower[2], w[2]);
    *w = [w[1], w[2], s];
    o.mul(s, m.inv_diag(r))
}

/// Row `i` of `A p + B q + load` for [`LaneBand::product_and_solve`], its band left to right as
/// [`BandPairOperator`] adds it (rows at the edges skip the diagonals that leave the matrix);
/// `p` and `q` hold row `j` at `j & 7`. A function, not a closure, so that it is compiled with
/// the instruction set of the kernel it is inlined into.
#[inline(always)]
fn product_row<O: LaneOps, I: ProductInputs<O::V>>(
    o: O,
    m: impl RowValues<O>,
    n: usize,
    i: usize,
    p: &[O::V; 8],
    q: &[O::V; 8],
    load: O::V,
) -> O::V {
    let mut acc = o.zero();
    for d in 3usize.saturating_sub(i)..7.min(n + 3 - i) {
        let j = i + d - 3;
        // (i, j) is stored in row max(i, j) at diagonal 3 − |i − j|.
        let at = if d <= 3 {
            8 * i + 2 * d
        } else {
            8 * j + 2 * (6 - d)
        };
        let (a, b) = (m.product(at), m.product(at + 1));
        acc = lane_term::<O, I>(o, acc, (a, p[j & 7]), (b, q[j & 7]));
    }
    o.add(acc, load)
}

/// Row `3 ≤ i < n − 3` of [`LaneBand::product_and_solve`], whose band is whole: its inputs
/// row `i + 3` into the ring, its product with the 7 diagonals unrolled (the operations, in
/// their order, of [`product_row`]'s loop), and its forward substitution with `w`, the rows
/// `i − 3 ..= i − 1` before scaling. `slot` is `i & 7`: a constant where the caller unrolls.
/// Without the loop's bounds, branches and index arithmetic, the row is half the instructions.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn interior_row<O: LaneOps, I: ProductInputs<O::V>>(
    o: O,
    m: impl RowValues<O>,
    i: usize,
    slot: usize,
    x: &mut [O::V],
    load: &[O::V],
    inputs: &mut I,
    (p, q): (&mut [O::V; 8], &mut [O::V; 8]),
    w: &mut [O::V; 3],
) {
    debug_assert_eq!(slot, i & 7);
    let ahead = (slot + 3) & 7;
    (p[ahead], q[ahead]) = inputs.row(i + 3, x[i + 3]);
    let band = m.band(i);
    let mut acc = o.zero();
    for d in 0..7 {
        let j = (slot + d + 5) & 7;
        acc = lane_term::<O, I>(o, acc, (band[2 * d], p[j]), (band[2 * d + 1], q[j]));
    }
    x[i] = forward(o, m, i, o.add(acc, load[i]), w);
}

/// What produces row `j` of the inputs `p`, `q` of [`LaneBand::product_and_solve`] from the
/// old `x[j]`. A trait with an `#[inline(always)]` method, not a closure, so that it is
/// compiled with the instruction set of the kernel (a closure would be compiled without it,
/// and every vector operation in it would become a call).
pub(crate) trait ProductInputs<V> {
    /// Whether the product has its second matrix: without it the kernel computes `A p + load`,
    /// ignores `q` and uses none of `B`'s stored values (one multiply-add per term instead of
    /// two; the partitioned rail's one-matrix step, [`crate::solver::partitioned`]).
    const SECOND: bool = true;
    /// `(p[j], q[j])`.
    fn row(&mut self, j: usize, x: V) -> (V, V);
    /// What is stored as row `3 ≤ i < n − 3` of the solution once it is solved, `s` (the
    /// other rows store `s`): a value added there rides in the backward pass's shadow, which
    /// waits on its chain.
    #[inline(always)]
    fn solved(&mut self, _i: usize, s: V) -> V {
        s
    }
}

impl<V, I: ProductInputs<V>> ProductInputs<V> for &mut I {
    const SECOND: bool = I::SECOND;
    #[inline(always)]
    fn row(&mut self, j: usize, x: V) -> (V, V) {
        (**self).row(j, x)
    }
    #[inline(always)]
    fn solved(&mut self, i: usize, s: V) -> V {
        (**self).solved(i, s)
    }
}

/// A lane kernel's term `(a, x), (b, z)`: [`product_term`], or `a x + acc` alone when the
/// inputs `I` have no second matrix.
#[inline(always)]
fn lane_term<O: LaneOps, I: ProductInputs<O::V>>(
    o: O,
    acc: O::V,
    first: (O::V, O::V),
    second: (O::V, O::V),
) -> O::V {
    if I::SECOND {
        product_term(o, acc, first, second)
    } else {
        o.mul_add(first.0, first.1, acc)
    }
}

/// The arithmetic of a lock-step group: [`LANES`] `f64` at a time, each operation one IEEE
/// operation per lane (`mul_sub` and `mul_add` fused ones, rounded once, as [`mul_sub`] and
/// `f64::mul_add`), so every implementation gives the same bits; [`Scalar`] is one `f64`, for
/// the single run's loops.
/// The kernels are generic over it and `#[inline(always)]`, so that they are compiled inside a
/// function built for the instruction set of the implementation (see
/// [`crate::solver::newmark::NewmarkLanes`]).
pub(crate) trait LaneOps: Copy {
    /// All lanes, in one or more registers.
    type V: Copy + bytemuck::Pod;
    /// Whether [`LaneBand::product_and_solve`]'s first pass keeps the last 4 rows in
    /// registers and reads each stored value once (`first_pass_in_ring`), or reads each row's
    /// whole band (`first_pass_by_rows`); the same bits either way. The ring needs ≈ 27 lane
    /// vectors in registers: AVX-512 has 32 (the 8-lane step 0.84–0.90 × with the ring, session 23),
    /// AVX 16 ymm, two per lane vector, so the ring spills (one rail shared by 8 lanes 1.24 ×).
    const RING_IN_REGISTERS: bool;
    /// All lanes zero.
    fn zero(self) -> Self::V;
    /// All lanes `x`.
    fn splat(self, x: f64) -> Self::V;
    /// `a + b`.
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a − b`.
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a · b`.
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `c − a · b`, rounded once.
    fn mul_sub(self, c: Self::V, a: Self::V, b: Self::V) -> Self::V;
    /// `a · b + c`, rounded once.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
}

/// Portable arithmetic (`wide::f64x8`: four 128-bit quarters on the x86-64 baseline).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl LaneOps for Portable {
    type V = LaneVector;
    const RING_IN_REGISTERS: bool = false;
    #[inline(always)]
    fn zero(self) -> LaneVector {
        LaneVector::ZERO
    }
    #[inline(always)]
    fn splat(self, x: f64) -> LaneVector {
        LaneVector::splat(x)
    }
    #[inline(always)]
    fn add(self, a: LaneVector, b: LaneVector) -> LaneVector {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: LaneVector, b: LaneVector) -> LaneVector {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: LaneVector, b: LaneVector) -> LaneVector {
        a * b
    }
    #[inline(always)]
    fn mul_sub(self, c: LaneVector, a: LaneVector, b: LaneVector) -> LaneVector {
        lane_by_lane(c, a, b, |c, a, b| Scalar.mul_sub(c, a, b))
    }
    #[inline(always)]
    fn mul_add(self, a: LaneVector, b: LaneVector, c: LaneVector) -> LaneVector {
        lane_by_lane(a, b, c, |a, b, c| Scalar.mul_add(a, b, c))
    }
}

/// `f` of the three vectors lane by lane, for the fused operations of [`Portable`]: `wide`'s
/// own `mul_add` is a multiply and an add (two roundings) where the baseline has no fused
/// operation.
#[inline(always)]
fn lane_by_lane(
    x: LaneVector,
    y: LaneVector,
    z: LaneVector,
    f: impl Fn(f64, f64, f64) -> f64,
) -> LaneVector {
    let (x, y, z) = (x.to_array(), y.to_array(), z.to_array());
    LaneVector::from(std::array::from_fn::<f64, LANES, _>(|l| {
        f(x[l], y[l], z[l])
    }))
}

/// One `f64`: the arithmetic of the single run's loops, so that they and the lock-step kernels
/// share the formulas of the Newmark update (`crate::solver::newmark`) as well as the order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scalar;

impl LaneOps for Scalar {
    type V = f64;
    const RING_IN_REGISTERS: bool = false;
    #[inline(always)]
    fn zero(self) -> f64 {
        0.0
    }
    #[inline(always)]
    fn splat(self, x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn add(self, a: f64, b: f64) -> f64 {
        a + b
    }
    #[inline(always)]
    fn sub(self, a: f64, b: f64) -> f64 {
        a - b
    }
    #[inline(always)]
    fn mul(self, a: f64, b: f64) -> f64 {
        a * b
    }
    #[inline(always)]
    fn mul_sub(self, c: f64, a: f64, b: f64) -> f64 {
        mul_sub(c, a, b)
    }
    #[inline(always)]
    fn mul_add(self, a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

/// 256-bit AVX arithmetic, two registers per lane vector. Why intrinsics: `wide` is compiled
/// for the portable baseline and stays 128-bit pieces even inside AVX code (measured: no ymm
/// instruction), and the compiler's own vectorisation of `[f64; 4]` loops shuffled values
/// across rows. An `Avx` can only be obtained from [`Avx::detect`], i.e. on a processor that
/// has AVX.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx(());

#[cfg(target_arch = "x86_64")]
impl Avx {
    /// `Some` when the processor has AVX and FMA.
    pub(crate) fn detect() -> Option<Self> {
        has_fma().then_some(Avx(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl LaneOps for Avx {
    type V = [std::arch::x86_64::__m256d; 2];
    const RING_IN_REGISTERS: bool = false;
    // SAFETY (all six): an `Avx` exists only when the processor has AVX and FMA (`Avx::detect`).
    #[inline(always)]
    fn zero(self) -> Self::V {
        unsafe { [std::arch::x86_64::_mm256_setzero_pd(); 2] }
    }
    #[inline(always)]
    fn splat(self, x: f64) -> Self::V {
        unsafe { [std::arch::x86_64::_mm256_set1_pd(x); 2] }
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        use std::arch::x86_64::_mm256_add_pd as op;
        unsafe { [op(a[0], b[0]), op(a[1], b[1])] }
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        use std::arch::x86_64::_mm256_sub_pd as op;
        unsafe { [op(a[0], b[0]), op(a[1], b[1])] }
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        use std::arch::x86_64::_mm256_mul_pd as op;
        unsafe { [op(a[0], b[0]), op(a[1], b[1])] }
    }
    #[inline(always)]
    fn mul_sub(self, c: Self::V, a: Self::V, b: Self::V) -> Self::V {
        use std::arch::x86_64::_mm256_fnmadd_pd as op;
        unsafe { [op(a[0], b[0], c[0]), op(a[1], b[1], c[1])] }
    }
    #[inline(always)]
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        use std::arch::x86_64::_mm256_fmadd_pd as op;
        unsafe { [op(a[0], b[0], c[0]), op(a[1], b[1], c[1])] }
    }
}

/// 512-bit AVX-512 arithmetic, one register per lane vector. An `Avx512` can only be obtained
/// from [`Avx512::detect`], i.e. on a processor that has AVX-512F.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512(());

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// `Some` when the processor has AVX-512F.
    pub(crate) fn detect() -> Option<Self> {
        std::arch::is_x86_feature_detected!("avx512f").then_some(Avx512(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl LaneOps for Avx512 {
    type V = std::arch::x86_64::__m512d;
    const RING_IN_REGISTERS: bool = true;
    // SAFETY (all six): an `Avx512` exists only when the processor has AVX-512F
    // (`Avx512::detect`).
    #[inline(always)]
    fn zero(self) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_setzero_pd() }
    }
    #[inline(always)]
    fn splat(self, x: f64) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_set1_pd(x) }
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_add_pd(a, b) }
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_sub_pd(a, b) }
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_mul_pd(a, b) }
    }
    #[inline(always)]
    fn mul_sub(self, c: Self::V, a: Self::V, b: Self::V) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_fnmadd_pd(a, b, c) }
    }
    #[inline(always)]
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        unsafe { std::arch::x86_64::_mm512_fmadd_pd(a, b, c) }
    }
}

/// For the tests that compare the lane arithmetics: a kernel the processor lacks is not
/// compared, which is said on stderr, and is an error where the environment requires the
/// kernel (`variable`, e.g. `ROCS_REQUIRE_AVX512=1` on a runner that has it).
#[cfg(all(test, target_arch = "x86_64"))]
pub(crate) fn kernel_not_compared(kernel: &str, variable: &str) {
    eprintln!("{kernel} kernel not compared: this processor does not have it");
    assert!(
        std::env::var_os(variable).is_none(),
        "{variable} is set but the processor has no {kernel}"
    );
}

/// Solves the generalised symmetric eigenproblem `K φ = ω² M φ` densely (faer), returning the
/// eigenvalues `ω²` in ascending order and the mass-normalised eigenvectors (one per column of
/// the returned row-major `Vec<Vec<f64>>`, i.e. `vectors[mode][dof]`).
///
/// `M` must be positive definite: with `M = L Lᵀ`, the problem becomes the standard symmetric
/// `L⁻¹ K L⁻ᵀ ψ = ω² ψ`, `φ = L⁻ᵀ ψ`.
pub fn generalized_eigen(
    stiffness: &BandMatrix,
    mass: &BandMatrix,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), LinalgError> {
    use faer::{Mat, Side};
    let n = stiffness.size();
    let k = Mat::<f64>::from_fn(n, n, |i, j| stiffness.get(i, j));
    let m = Mat::<f64>::from_fn(n, n, |i, j| mass.get(i, j));
    let llt = m
        .llt(Side::Lower)
        .map_err(|e| LinalgError::Eigen(format!("mass matrix not positive definite: {e:?}")))?;
    let l = llt.L().to_owned();
    // A = L⁻¹ K L⁻ᵀ, formed as L⁻¹ (L⁻¹ K)ᵀ since K is symmetric.
    let mut lk = k.clone();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        lk.as_mut(),
        faer::Par::Seq,
    );
    let mut a = lk.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        a.as_mut(),
        faer::Par::Seq,
    );
    let a = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let eig = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| LinalgError::Eigen(format!("{e:?}")))?;
    let values: Vec<f64> = (0..n).map(|i| eig.S()[i]).collect();
    // φ = L⁻ᵀ ψ
    let mut phi = eig.U().to_owned();
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        phi.as_mut(),
        faer::Par::Seq,
    );
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| values[x].total_cmp(&values[y]));
    Ok((
        order.iter().map(|&i| values[i]).collect(),
        order
            .iter()
            .map(|&c| (0..n).map(|r| phi[(r, c)]).collect())
            .collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn random_spd_band(n: usize, b: usize, values: &[f64]) -> BandMatrix {
        // Diagonally dominant symmetric band matrix ⇒ positive definite.
        let mut a = BandMatrix::zeros(n, b);
        let mut it = values.iter().cycle();
        for i in 0..n {
            for j in i.saturating_sub(b)..i {
                a.add(i, j, *it.next().unwrap());
            }
        }
        for i in 0..n {
            let off: f64 = (0..n).filter(|&j| j != i).map(|j| a.get(i, j).abs()).sum();
            a.add(i, i, off + 1.0 + it.next().unwrap().abs());
        }
        a
    }

    /// Two band matrices for a [`BandPairOperator`] and two smooth vectors to multiply.
    fn random_pair_and_inputs(
        n: usize,
        b: usize,
        values: &[f64],
    ) -> (BandMatrix, BandMatrix, Vec<f64>, Vec<f64>) {
        let a = random_spd_band(n, b, values);
        let c = random_spd_band(n, b, &values[7..]);
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let z: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        (a, c, x, z)
    }

    proptest! {
        #[test]
        fn band_solve_has_small_residual(
            n in 1usize..40, b in 0usize..6,
            values in proptest::collection::vec(-10.0f64..10.0, 64),
            rhs_seed in proptest::collection::vec(-5.0f64..5.0, 40),
        ) {
            let a = random_spd_band(n, b, &values);
            let rhs: Vec<f64> = (0..n).map(|i| rhs_seed[i % rhs_seed.len()]).collect();
            let mut x = rhs.clone();
            a.factorize().unwrap().solve_in_place(&mut x);
            let mut ax = vec![0.0; n];
            a.mul_add_into(&x, &mut ax);
            for (r, f) in ax.iter().zip(&rhs) {
                prop_assert!((r - f).abs() <= 1e-10 * (1.0 + f.abs()));
            }
        }

        #[test]
        fn band_matvec_equals_dense_matvec(
            n in 1usize..30, b in 0usize..5,
            values in proptest::collection::vec(-10.0f64..10.0, 64),
        ) {
            let a = random_spd_band(n, b, &values);
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let mut y = vec![0.0; n];
            a.mul_add_into(&x, &mut y);
            let dense = a.to_dense();
            for i in 0..n {
                let expect: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
                prop_assert!((y[i] - expect).abs() <= 1e-12 * (1.0 + expect.abs()));
            }
        }
    }

    proptest! {
        #[test]
        fn pair_operator_equals_two_matvecs(
            n in 1usize..30, b in 0usize..5,
            values in proptest::collection::vec(-10.0f64..10.0, 64),
        ) {
            let (a, c, x, z) = random_pair_and_inputs(n, b, &values);
            let mut expect = vec![0.0; n];
            a.mul_add_into(&x, &mut expect);
            c.mul_add_into(&z, &mut expect);
            let mut y = vec![1.0; n];
            BandPairOperator::new(&a, &c).mul_into(&x, &z, &mut y);
            for i in 0..n {
                prop_assert!((y[i] - expect[i]).abs() <= 1e-12 * (1.0 + expect[i].abs()));
            }
        }
    }

    proptest! {
        /// The rows done in blocks (from the block-by-block copy of the values) are the bits
        /// of the same rows done one at a time from the diagonals.
        #[test]
        fn pair_operator_blocks_give_the_bits_of_rows(
            n in 1usize..60, b in prop_oneof![Just(1usize), Just(3usize)],
            values in proptest::collection::vec(-10.0f64..10.0, 64),
        ) {
            let (a, c, x, z) = random_pair_and_inputs(n, b, &values);
            let operator = BandPairOperator::new(&a, &c);
            let (mut blocks, mut rows) = (vec![0.0; n], vec![0.0; n]);
            operator.mul_into(&x, &z, &mut blocks);
            operator.rows(0..n, &x, &z, &mut rows);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&blocks), bits(&rows));
        }
    }

    proptest! {
        /// The product made alongside the forward substitution gives the bits of the product,
        /// the load and the solve one after the other, at every size (blocks of 8 rows, the
        /// rows left over, the general path of other bandwidths and small matrices), dispatched
        /// and as the x86-64 baseline compiles it.
        #[test]
        fn product_and_solve_gives_the_bits_of_product_then_solve(
            n in 1usize..80, b in 0usize..5,
            values in proptest::collection::vec(-10.0f64..10.0, 64),
        ) {
            let (a, c, p, q) = random_pair_and_inputs(n, b, &values);
            let operator = BandPairOperator::new(&a, &c);
            let f = random_spd_band(n, b, &values[3..]).factorize().unwrap();
            let load: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).sin() - 0.5).collect();
            let mut expect = vec![0.0; n];
            operator.mul_into(&p, &q, &mut expect);
            for (x, f) in expect.iter_mut().zip(&load) {
                *x += f;
            }
            f.solve_in_place(&mut expect);
            let (mut fused, mut baseline) = (vec![7.0; n], vec![7.0; n]);
            f.product_and_solve(&operator, &p, &q, &load, &mut fused);
            f.product_and_solve_with(&operator, &p, &q, &load, &mut baseline);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&fused), bits(&expect));
            prop_assert_eq!(bits(&baseline), bits(&expect));
        }
    }

    /// Inputs given row by row, checking that the kernel asks for them in order and while `x`
    /// still holds its old values; without the second matrix (`SECOND` false), `added[i]`
    /// added to each solved row `3 ≤ i < n − 3` ([`ProductInputs::solved`]).
    struct Given<'a, O: LaneOps, const SECOND: bool> {
        o: O,
        p: &'a [O::V],
        q: &'a [O::V],
        old: &'a [O::V],
        added: &'a [O::V],
        next: usize,
    }

    impl<O: LaneOps, const SECOND: bool> ProductInputs<O::V> for Given<'_, O, SECOND>
    where
        O::V: bytemuck::Pod,
    {
        const SECOND: bool = SECOND;
        fn row(&mut self, j: usize, x: O::V) -> (O::V, O::V) {
            assert_eq!(j, self.next, "rows in order");
            assert_eq!(
                bytemuck::bytes_of(&x),
                bytemuck::bytes_of(&self.old[j]),
                "old x[{j}]"
            );
            self.next += 1;
            (self.p[j], self.q[j])
        }
        fn solved(&mut self, i: usize, s: O::V) -> O::V {
            let n = self.old.len();
            assert!((3..n - 3).contains(&i), "solved({i}) of {n} rows");
            if SECOND {
                s
            } else {
                self.o.add(s, self.added[i])
            }
        }
    }

    /// [`LaneBand::product_and_solve`] with the arithmetic `o`, lane vectors in and out; with
    /// the second matrix or without it (`Given`).
    fn lane_kernel<O: LaneOps>(
        o: O,
        band: &LaneBand,
        second: bool,
        inputs: [&[LaneVector]; 5],
    ) -> Vec<LaneVector> {
        let cast =
            |v: &[LaneVector]| -> Vec<O::V> { v.iter().map(|&x| bytemuck::cast(x)).collect() };
        let [p, q, load, old, added] = inputs.map(cast);
        let mut x = old.clone();
        let (p, q, old, added) = (&p, &q, &old, &added);
        if second {
            let inputs = Given::<O, true> {
                o,
                p,
                q,
                old,
                added,
                next: 0,
            };
            band.product_and_solve(o, &mut x, &load, inputs);
        } else {
            let inputs = Given::<O, false> {
                o,
                p,
                q,
                old,
                added,
                next: 0,
            };
            band.product_and_solve(o, &mut x, &load, inputs);
        }
        x.iter().map(|&v| bytemuck::cast(v)).collect()
    }

    proptest! {
        /// Each lane of the lock-step kernel gets the bits of its run alone: the product
        /// ([`BandPairOperator::mul_into`]), the load added, then the solve
        /// ([`BandLdlt::solve_in_place`]), all separate code. At sizes from the smallest on,
        /// so that the first pass ends at every place of its unrolled loop; with a matrix per
        /// lane and with one stored for all; in every arithmetic this processor has. Without
        /// the second matrix (the partitioned rail's form), the product is `A p + load`
        /// (`B q`'s terms are then exact zeros in the reference: `q` is zero there), and the
        /// solved rows `3 ≤ i < n − 3` get `added[i]`.
        #[test]
        fn lane_kernel_gives_each_lane_the_bits_of_its_run_alone(
            n in 7usize..60, shared in proptest::bool::ANY, second in proptest::bool::ANY,
            values in proptest::collection::vec(-10.0f64..10.0, 80),
        ) {
            let lane_values = |l: usize| {
                let mut v = values.clone();
                v.rotate_left(if shared { 0 } else { 3 * l });
                v
            };
            let systems: Vec<_> = (0..LANES)
                .map(|l| {
                    let v = lane_values(l);
                    let (a, c, p, q) = random_pair_and_inputs(n, 3, &v);
                    let scale = 1.0 + 0.25 * l as f64;
                    let p: Vec<f64> = p.iter().map(|x| x * scale).collect();
                    let q: Vec<f64> = q.iter().map(|x| x - 0.1 * l as f64).collect();
                    let load: Vec<f64> =
                        (0..n).map(|i| (i as f64 * 0.11 + l as f64).sin() - 0.5).collect();
                    let factor = random_spd_band(n, 3, &v[5..]).factorize().unwrap();
                    let a_only = BandPairOperator::new(&a, &BandMatrix::zeros(n, 3));
                    (BandPairOperator::new(&a, &c), factor, p, q, load, a_only)
                })
                .collect();
            let band = LaneBand::new(std::array::from_fn(|l| (&systems[l].0, &systems[l].1)))
                .unwrap();
            prop_assert_eq!(band.is_shared(), shared);
            let interleave = |f: &dyn Fn(usize, usize) -> f64| -> Vec<LaneVector> {
                (0..n).map(|i| LaneVector::from(std::array::from_fn(|l| f(l, i)))).collect()
            };
            let p = interleave(&|l, i| systems[l].2[i]);
            let q = interleave(&|l, i| systems[l].3[i]);
            let load = interleave(&|l, i| systems[l].4[i]);
            let old = interleave(&|l, i| 7.0 + (l * n + i) as f64);
            let added_value = |l: usize, i: usize| 0.3 * (l as f64) - 0.01 * i as f64;
            let added = interleave(&added_value);
            let expect: Vec<Vec<f64>> = systems
                .iter()
                .enumerate()
                .map(|(l, (operator, factor, p, q, load, a_only))| {
                    let mut x = vec![0.0; n];
                    let zero = vec![0.0; n];
                    let (operator, q) = if second { (operator, q) } else { (a_only, &zero) };
                    operator.mul_into(p, q, &mut x);
                    for (x, f) in x.iter_mut().zip(load) {
                        *x += f;
                    }
                    factor.solve_in_place(&mut x);
                    if !second {
                        for (i, x) in x.iter_mut().enumerate().take(n - 3).skip(3) {
                            *x += added_value(l, i);
                        }
                    }
                    x
                })
                .collect();
            let inputs = [&p[..], &q, &load, &old, &added];
            let mut results = vec![("portable", lane_kernel(Portable, &band, second, inputs))];
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(o) = Avx::detect() {
                    results.push(("avx", lane_kernel(o, &band, second, inputs)));
                }
                if let Some(o) = Avx512::detect() {
                    results.push(("avx512", lane_kernel(o, &band, second, inputs)));
                }
            }
            for (name, x) in results {
                for l in 0..LANES {
                    for i in 0..n {
                        let got = x[i].to_array()[l];
                        prop_assert_eq!(got.to_bits(), expect[l][i].to_bits(),
                            "{} lane {} row {}: {} against {}", name, l, i, got, expect[l][i]);
                    }
                }
            }
        }
    }

    proptest! {
        /// The full and the local solves give the same bits compiled for the processor's fused
        /// multiply-add (`solve_in_place`, `solve_local_many` on this machine) and as the
        /// x86-64 baseline compiles them (`f64::mul_add` a library call): what a processor
        /// without FMA computes. The product is checked the same way by
        /// `pair_operator_blocks_give_the_bits_of_rows` (its `rows` are baseline code).
        #[test]
        fn solves_give_the_same_bits_with_and_without_fma_instructions(
            n in 1usize..60, b in 0usize..5,
            values in proptest::collection::vec(-10.0f64..10.0, 64),
        ) {
            let f = random_spd_band(n, b, &values).factorize().unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut dispatched, mut baseline) = (rhs.clone(), rhs);
            f.solve_in_place(&mut dispatched);
            f.solve_many_with([&mut baseline[..]]);
            prop_assert_eq!(bits(&dispatched), bits(&baseline));
            let k = n / 2;
            let mut unit = vec![0.0; n];
            unit[k] = 1.0;
            let (mut dispatched, mut baseline) = (unit.clone(), unit);
            let loaded = [std::ops::Range { start: k, end: k + 1 }];
            let rows = f.solve_local_many([&mut dispatched[..]], loaded.clone());
            let rows_baseline = f.solve_local_many_with([&mut baseline[..]], loaded);
            prop_assert_eq!(rows, rows_baseline);
            prop_assert_eq!(bits(&dispatched), bits(&baseline));
        }
    }

    #[test]
    fn band_solve_matches_faer_dense_solve() {
        use faer::linalg::solvers::Solve;
        let a = random_spd_band(50, 3, &[1.5, -2.0, 0.3, 4.0, -0.7, 2.2, 0.1]);
        let rhs: Vec<f64> = (0..50).map(|i| (i as f64).cos()).collect();
        let mut x = rhs.clone();
        a.factorize().unwrap().solve_in_place(&mut x);
        let dense = faer::Mat::<f64>::from_fn(50, 50, |i, j| a.get(i, j));
        let b = faer::Mat::<f64>::from_fn(50, 1, |i, _| rhs[i]);
        let reference = dense.llt(faer::Side::Lower).unwrap().solve(&b);
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - reference[(i, 0)]).abs() < 1e-12, "row {i}");
        }
    }

    #[test]
    fn pair_solve_equals_two_single_solves() {
        let a = random_spd_band(40, 3, &[2.5, -1.0, 0.3, 0.8, -0.2]);
        let f = a.factorize().unwrap();
        let mut x: Vec<f64> = (0..40).map(|i| (i as f64).sin()).collect();
        let mut y: Vec<f64> = (0..40).map(|i| (i as f64 * 0.3).cos()).collect();
        let (mut x1, mut y1) = (x.clone(), y.clone());
        f.solve_in_place(&mut x1);
        f.solve_in_place(&mut y1);
        f.solve_pair_in_place(&mut x, &mut y);
        for i in 0..40 {
            assert!((x[i] - x1[i]).abs() < 1e-14 && (y[i] - y1[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn local_solve_of_a_point_load_matches_the_full_solve() {
        // A strongly diagonal matrix, like the Newmark effective one: fast decay.
        let mut a = BandMatrix::zeros(300, 3);
        for i in 0..300 {
            a.add(i, i, 40.0);
            for k in i.saturating_sub(3)..i {
                a.add(i, k, -1.0 - 0.1 * (k % 3) as f64);
            }
        }
        let f = a.factorize().unwrap();
        let mut full = vec![0.0; 300];
        full[150] = 1.0;
        full[151] = 0.5;
        let mut local = full.clone();
        f.solve_in_place(&mut full);
        let support = f.solve_local_in_place(&mut local, 150..152);
        assert!(support.len() < 150, "{support:?}");
        for i in 0..300 {
            assert!(
                (local[i] - full[i]).abs() <= 1e-14 * full[150].abs(),
                "row {i}: {} vs {} {support:?}",
                local[i],
                full[i]
            );
        }
    }

    /// Chains solved side by side give, each, the bits of the chain solved alone (and so the
    /// full solve to rounding, as above), with different starts, widths and stopping rows.
    #[test]
    fn local_solves_side_by_side_equal_each_alone() {
        let mut a = BandMatrix::zeros(300, 3);
        for i in 0..300 {
            a.add(i, i, 40.0 + (i % 7) as f64);
            for k in i.saturating_sub(3)..i {
                a.add(i, k, -1.0 - 0.1 * (k % 3) as f64);
            }
        }
        let f = a.factorize().unwrap();
        let loads = [(150, [1.0, 0.5]), (2, [0.3, -1.0]), (296, [2.0, 0.7])];
        let alone: Vec<(Vec<f64>, std::ops::Range<usize>)> = loads
            .iter()
            .map(|&(at, w)| {
                let mut x = vec![0.0; 300];
                x[at..at + 2].copy_from_slice(&w);
                let mut full = x.clone();
                f.solve_in_place(&mut full);
                let support = f.solve_local_in_place(&mut x, at..at + 2);
                for i in 0..300 {
                    assert!((x[i] - full[i]).abs() <= 1e-14 * full[at].abs(), "row {i}");
                }
                (x, support)
            })
            .collect();
        let mut xs: Vec<Vec<f64>> = loads
            .iter()
            .map(|&(at, w)| {
                let mut x = vec![0.0; 300];
                x[at..at + 2].copy_from_slice(&w);
                x
            })
            .collect();
        let [x0, x1, x2] = &mut xs[..] else {
            unreachable!()
        };
        let supports = f.solve_local_many(
            [x0.as_mut_slice(), x1.as_mut_slice(), x2.as_mut_slice()],
            loads.map(|(at, _)| at..at + 2),
        );
        for (r, (x, support)) in alone.iter().enumerate() {
            assert_eq!(&supports[r], support, "chain {r}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&xs[r]), bits(x), "chain {r}");
        }
    }

    #[test]
    fn singular_matrix_is_reported_with_its_equation() {
        let mut a = BandMatrix::zeros(3, 1);
        a.add(0, 0, 1.0);
        a.add(1, 1, 1.0);
        a.add(1, 0, 1.0); // rows 0 and 1 equal -> pivot 1 vanishes
        a.add(2, 2, 1.0);
        match a.factorize() {
            Err(LinalgError::NotPositiveDefinite { equation, .. }) => assert_eq!(equation, 1),
            other => panic!("expected a pivot failure, got {other:?}"),
        }
    }

    #[test]
    fn generalized_eigen_of_two_mass_chain() {
        // m = 1, k = 1 chain fixed at one end: ω² = (3 ∓ √5)/2.
        let mut k = BandMatrix::zeros(2, 1);
        k.add(0, 0, 2.0);
        k.add(1, 0, -1.0);
        k.add(1, 1, 1.0);
        let mut m = BandMatrix::zeros(2, 1);
        m.add(0, 0, 1.0);
        m.add(1, 1, 1.0);
        let (w2, phi) = generalized_eigen(&k, &m).unwrap();
        assert!((w2[0] - (3.0 - 5f64.sqrt()) / 2.0).abs() < 1e-12);
        assert!((w2[1] - (3.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
        // mass-normalised
        assert!((m.quadratic_form(&phi[0]) - 1.0).abs() < 1e-12);
    }
}
