//! Feasibility of one run on two cores, for issue 12's single run (a decision aid, not a
//! solver of rocs; README, Performance, "Not done"):
//!
//! `cargo run --release --example two_core_feasibility`
//!
//! Question: a run alone is bound by the two substitution chains of its rail's band solve,
//! 602 rows × 2 × one fused multiply-add's latency per step, ≈ 20.7 ms for the 14 400 steps
//! at 120 km/h before anything else is done. No reordering of the chain keeps the bits, so
//! one core cannot go below that. Two cores can, if the rail is cut in two halves that each
//! core factorises and solves towards the cut (a two-ended solve, as session 10 tried on one
//! core): each chain is then half as long. What does a rail step cost when the halves meet
//! every step through shared memory?
//!
//! The method: the rows are split into a top part `T` (core 1), a 3-row separator `S` and a
//! bottom part `B` (core 2). With half-bandwidth 3, `T` and `B` do not couple, so
//! `x_S = Σ⁻¹ (b_S − A_ST A_TT⁻¹ b_T − A_SB A_BB⁻¹ b_B)` with the 3 × 3 Schur complement `Σ`,
//! computed once. Core 1 factorises `A_TT` top-down, core 2 `A_BB` bottom-up (the same code on
//! the reversed rows). Per step each core makes the predictor's product of its rows 8 at a
//! time beside its forward chain, sends its 3 numbers `A_S· A··⁻¹ b·` (core 1 also `b_S`),
//! solves the separator from both, runs its backward chain away from the cut and updates its
//! rows (both update `S`, the same operations on the same numbers); core 2 then sends core 1
//! the 3 rows next to the cut that core 1's product needs. One exchange each way per step is
//! on the critical path; the halo is sent after core 2's update and read only at the end of
//! core 1's next forward chain, so it is there before it is needed. The messages are
//! sequence-numbered slots in their own cache lines, read by spinning.
//!
//! Printed, the fastest of 15 rounds of 14 400 steps, the five ways timed in turn (this kind of
//! machine's clock drifts within minutes): rocs's own rail step (the fused product and
//! solve, then the update, as `cargo bench -- rail_step_per_run alone`); this file's kernels
//! on one core (both halves in turn: the control, so that the two-core figure is compared
//! with code of the same quality); the same twice at once on the two cores, independently
//! (do the cores slow each other?); and on two cores, without and with one more
//! exchange per step (the contact force, when the response to it reaches the other half).
//! Also the difference from rocs's solution after one step and after the 14 400, which
//! measures what the reordering does to the bits.
//!
//! Left out, because they do not touch the chains: the contact and the pantograph (≈ 0.1 µs
//! per step on the core that holds the contact point), the statistics and the records.

// Index loops mirror the formulas (as in src/lib.rs).
#![allow(clippy::needless_range_loop)]

#[cfg(target_arch = "x86_64")]
mod measure {
    use rocs::case::Case;
    use rocs::linalg::BandMatrix;
    use rocs::solver::newmark::{NewmarkSettings, NewmarkSystem};
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::time::Instant;

    /// The planar beam's half-bandwidth.
    const W: usize = 3;
    /// Rows per block of the product.
    const BLOCK: usize = 8;

    /// One half's local problem, in its own row order (the bottom half reversed): its own rows
    /// `0..len`, the separator `len..len + 3`, then the 3 rows of the other half next to the cut
    /// (the halo, read by the top half's product only). Arrays indexed by row are padded with
    /// `W` zeros in front, so that row `i`'s neighbours `i − 3 …` are at `i …`.
    struct Half {
        len: usize,
        /// `M` and `C` by diagonals: `m[k][i] = M(i, i − 3 + k)`, `k = 0..7`.
        m: [Vec<f64>; 2 * W + 1],
        c: [Vec<f64>; 2 * W + 1],
        load: Vec<f64>,
        /// The factor of the own block: `l[k][i] = L(i, i − 3 + k)` (`k = 0..3`), and for the
        /// backward sweep `lt[k][i] = L(i + 3 − k, i)`, zero where `i + 3 − k` is not an own row.
        l: [Vec<f64>; W],
        lt: [Vec<f64>; W],
        dinv: Vec<f64>,
        /// `w[r][s] = (L⁻¹ A_TS)(len − 3 + r, s)`, the separator's columns seen by the last 3 rows
        /// (the only rows where they are not zero).
        w: [[f64; W]; W],
        coef: [f64; 6],
        dt: f64,
        gamma: f64,
        u: Vec<f64>,
        v: Vec<f64>,
        a: Vec<f64>,
        p: Vec<f64>,
        q: Vec<f64>,
        x: Vec<f64>,
    }

    impl Half {
        /// `global(i)` maps a local row to the global one; `own` is the number of own rows.
        fn new(
            structure: &rocs::assembly::Structure,
            effective: &BandMatrix,
            global: impl Fn(usize) -> usize,
            own: usize,
            product_rows: usize,
            settings: (f64, f64, f64),
        ) -> Self {
            let (dt, gamma, beta) = settings;
            let rows = own + 2 * W; // own, separator, halo
            let padded = rows + 2 * W + 2 * BLOCK;
            let entry = |mat: &BandMatrix, i: usize, j: isize| -> f64 {
                if j < 0 || j as usize >= rows {
                    0.0
                } else {
                    mat.get(global(i), global(j as usize))
                }
            };
            let diagonals = |mat: &BandMatrix| {
                std::array::from_fn(|k| {
                    (0..padded)
                        .map(|i| {
                            if i < product_rows {
                                entry(mat, i, i as isize - W as isize + k as isize)
                            } else {
                                0.0
                            }
                        })
                        .collect()
                })
            };
            // L D Lᵀ of the own block, top-down in local order (band, dense within the band).
            let mut l = [vec![0.0; padded], vec![0.0; padded], vec![0.0; padded]];
            let mut d = vec![0.0; own];
            for i in 0..own {
                for j in i.saturating_sub(W)..i {
                    let mut s = entry(effective, i, j as isize);
                    for k in i.saturating_sub(W)..j {
                        s -= l[W + k - i][i] * d[k] * l[W + k - j][j];
                    }
                    l[W + j - i][i] = s / d[j];
                }
                let mut s = entry(effective, i, i as isize);
                for k in i.saturating_sub(W)..i {
                    s -= l[W + k - i][i].powi(2) * d[k];
                }
                d[i] = s;
            }
            let mut lt = [vec![0.0; padded], vec![0.0; padded], vec![0.0; padded]];
            for i in 0..own {
                for k in 0..W {
                    let below = i + W - k;
                    if below < own {
                        lt[k][i] = l[k][below];
                    }
                }
            }
            // W = L⁻¹ A_TS, rows own − 3 .. own.
            let mut w = [[0.0; W]; W];
            for s in 0..W {
                let mut col = vec![0.0; own];
                for i in own.saturating_sub(W)..own {
                    let mut t = entry(effective, i, (own + s) as isize);
                    for k in i.saturating_sub(W)..i {
                        t -= l[W + k - i][i] * col[k];
                    }
                    col[i] = t;
                }
                for r in 0..W {
                    w[r][s] = col[own - W + r];
                }
            }
            let mut load = vec![0.0; padded];
            for i in 0..product_rows {
                load[i] = structure.gravity_load[global(i)];
            }
            Self {
                len: own,
                m: diagonals(&structure.mass),
                c: diagonals(&structure.damping),
                load,
                l: l.map(|v| {
                    // Shift by W: the chains read `l[k][i]` at the padded row `W + i`.
                    let mut p = vec![0.0; padded];
                    p[W..].copy_from_slice(&v[..padded - W]);
                    p
                }),
                lt,
                dinv: d.iter().map(|&d| 1.0 / d).collect(),
                w,
                coef: NewmarkSettings::new(dt, gamma, beta)
                    .expect("settings")
                    .coefficients(),
                dt,
                gamma,
                u: vec![0.0; padded],
                v: vec![0.0; padded],
                a: vec![0.0; padded],
                p: vec![0.0; padded],
                q: vec![0.0; padded],
                x: vec![0.0; padded],
            }
        }

        /// The Schur complement's part from this half, `(L⁻¹A_TS)ᵀ D⁻¹ (L⁻¹A_TS)`, local order.
        fn schur_part(&self) -> [[f64; W]; W] {
            std::array::from_fn(|s| {
                std::array::from_fn(|t| {
                    (0..W)
                        .map(|r| self.w[r][s] * self.dinv[self.len - W + r] * self.w[r][t])
                        .sum()
                })
            })
        }

        /// The product's inputs, the product of the own rows and their forward chain, block by
        /// block. The chain's last three values stay in registers, as in rocs's kernels.
        #[inline(always)]
        fn forward(&mut self) {
            let c = self.coef;
            let rows = self.len + W;
            let state = self.u[W..W + rows]
                .iter()
                .zip(&self.v[W..W + rows])
                .zip(&self.a[W..W + rows]);
            let inputs = self.p[W..W + rows].iter_mut().zip(&mut self.q[W..W + rows]);
            for ((p, q), ((&u, &v), &a)) in inputs.zip(state) {
                *p = c[0] * u + c[2] * v + c[3] * a;
                *q = c[1] * u + c[4] * v + c[5] * a;
            }
            let len = self.len;
            let (mut y3, mut y2, mut y1) = (0.0, 0.0, 0.0);
            for b in 0..len.div_ceil(BLOCK) {
                let start = b * BLOCK;
                let mut acc: [f64; BLOCK] = self.load[start..start + BLOCK].try_into().unwrap();
                for k in 0..2 * W + 1 {
                    let mk: &[f64; BLOCK] = self.m[k][start..start + BLOCK].try_into().unwrap();
                    let ck: &[f64; BLOCK] = self.c[k][start..start + BLOCK].try_into().unwrap();
                    let pk: &[f64; BLOCK] =
                        self.p[start + k..start + k + BLOCK].try_into().unwrap();
                    let qk: &[f64; BLOCK] =
                        self.q[start + k..start + k + BLOCK].try_into().unwrap();
                    for r in 0..BLOCK {
                        acc[r] = mk[r].mul_add(pk[r], acc[r]);
                        acc[r] = ck[r].mul_add(qk[r], acc[r]);
                    }
                }
                let xb = &mut self.x[W + start..W + start + BLOCK];
                xb.copy_from_slice(&acc);
                let end = (start + BLOCK).min(len);
                let ls = (self.l[0][W + start..W + end].iter())
                    .zip(&self.l[1][W + start..W + end])
                    .zip(&self.l[2][W + start..W + end]);
                for (x, ((&l0, &l1), &l2)) in xb[..end - start].iter_mut().zip(ls) {
                    let t = (-l0).mul_add(y3, *x);
                    let t = (-l1).mul_add(y2, t);
                    let y = (-l2).mul_add(y1, t);
                    *x = y;
                    (y3, y2, y1) = (y2, y1, y);
                }
            }
        }

        /// The separator's right-hand side `b_S` (the top half's job), once the halo is in: the
        /// product of rows `len .. len + 3`, each sum in the block product's order.
        #[inline(always)]
        fn separator_rhs(&mut self, halo: &[f64; 3 * W]) -> [f64; W] {
            let c = self.coef;
            for k in 0..W {
                let i = W + self.len + W + k;
                let (u, v, a) = (halo[3 * k], halo[3 * k + 1], halo[3 * k + 2]);
                (self.u[i], self.v[i], self.a[i]) = (u, v, a);
                self.p[i] = c[0] * u + c[2] * v + c[3] * a;
                self.q[i] = c[1] * u + c[4] * v + c[5] * a;
            }
            std::array::from_fn(|s| {
                let i = self.len + s;
                let mut acc = self.load[i];
                for k in 0..2 * W + 1 {
                    acc = self.m[k][i].mul_add(self.p[i + k], acc);
                    acc = self.c[k][i].mul_add(self.q[i + k], acc);
                }
                acc
            })
        }

        /// `A_S· A··⁻¹ b·` of this half (local order), after [`Self::forward`].
        fn coupling(&self) -> [f64; W] {
            let base = self.len - W;
            std::array::from_fn(|s| {
                (0..W)
                    .map(|r| self.w[r][s] * (self.dinv[base + r] * self.x[W + base + r]))
                    .sum()
            })
        }

        /// Given the separator's solution (local order): the backward chain.
        #[inline(always)]
        fn backward(&mut self, xs: [f64; W]) {
            let n = self.len;
            for s in 0..W {
                self.x[W + n + s] = xs[s];
            }
            for r in 0..W {
                let i = n - W + r;
                let coupling: f64 = (0..W).map(|s| self.w[r][s] * xs[s]).sum();
                self.x[W + i] -= coupling;
            }
            let (mut x1, mut x2, mut x3) = (xs[0], xs[1], xs[2]);
            let ls = (self.dinv[..n].iter())
                .zip(&self.lt[0][..n])
                .zip(&self.lt[1][..n])
                .zip(&self.lt[2][..n]);
            for (x, (((&d, &t0), &t1), &t2)) in self.x[W..W + n].iter_mut().zip(ls).rev() {
                let t = *x * d;
                let t = (-t0).mul_add(x3, t);
                let t = (-t1).mul_add(x2, t);
                let y = (-t2).mul_add(x1, t);
                *x = y;
                (x3, x2, x1) = (x2, x1, y);
            }
        }

        /// The Newmark update of the own rows and the separator.
        #[inline(always)]
        fn update(&mut self) {
            let n = self.len;
            let c = self.coef;
            let (dt, g) = (self.dt, self.gamma);
            let rows = W..W + n + W;
            let state = (self.u[rows.clone()].iter_mut())
                .zip(&mut self.v[rows.clone()])
                .zip(&mut self.a[rows.clone()]);
            for (((u, v), a), &u1) in state.zip(&self.x[rows]) {
                let a1 = c[0] * (u1 - *u) - c[2] * *v - c[3] * *a;
                *v += dt * ((1.0 - g) * *a + g * a1);
                *a = a1;
                *u = u1;
            }
        }
    }

    /// A message slot: sequence number and up to 9 values, in its own cache lines.
    #[repr(align(128))]
    struct Slot {
        seq: AtomicU64,
        values: [AtomicU64; 9],
    }

    impl Slot {
        fn new() -> Self {
            Self {
                seq: AtomicU64::new(u64::MAX),
                values: std::array::from_fn(|_| AtomicU64::new(0)),
            }
        }

        fn send(&self, seq: u64, values: &[f64]) {
            for (slot, v) in self.values.iter().zip(values) {
                slot.store(v.to_bits(), Ordering::Relaxed);
            }
            self.seq.store(seq, Ordering::Release);
        }

        fn receive(&self, seq: u64, values: &mut [f64]) {
            while self.seq.load(Ordering::Acquire) != seq {
                std::hint::spin_loop();
            }

            for (slot, v) in self.values.iter().zip(values.iter_mut()) {
                *v = f64::from_bits(slot.load(Ordering::Relaxed));
            }
        }
    }

    /// Double-buffered mailboxes (a core is at most one step ahead of the other).
    struct Mail {
        top: [Slot; 2],
        bottom: [Slot; 2],
        halo: [Slot; 2],
        contact: [Slot; 2],
    }

    /// The separator's solution from both halves' messages, global order; the same operations in
    /// the same order on both cores.
    fn separator(inverse: &[[f64; W]; W], bs: [f64; W], gt: [f64; W], gb: [f64; W]) -> [f64; W] {
        let r: [f64; W] = std::array::from_fn(|s| (bs[s] - gt[s]) - gb[s]);
        std::array::from_fn(|s| (0..W).map(|t| inverse[s][t] * r[t]).sum())
    }

    fn invert3(m: [[f64; W]; W]) -> [[f64; W]; W] {
        let [[a, b, c], [d, e, f], [g, h, i]] = m;
        let det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
        [
            [
                (e * i - f * h) / det,
                (c * h - b * i) / det,
                (b * f - c * e) / det,
            ],
            [
                (f * g - d * i) / det,
                (a * i - c * g) / det,
                (c * d - a * f) / det,
            ],
            [
                (d * h - e * g) / det,
                (b * g - a * h) / det,
                (a * e - b * d) / det,
            ],
        ]
    }

    struct Split {
        top: Half,
        bottom: Half,
        inverse: [[f64; W]; W],
        n: usize,
        cut: usize,
    }

    impl Split {
        fn new(s: &rocs::assembly::Structure, settings: (f64, f64, f64), cut: usize) -> Self {
            let n = s.mass.size();
            let c = NewmarkSettings::new(settings.0, settings.1, settings.2)
                .expect("settings")
                .coefficients();
            let effective = s
                .stiffness
                .linear_combination(1.0, &s.mass, c[0])
                .linear_combination(1.0, &s.damping, c[1]);
            let top = Half::new(s, &effective, |i| i, cut, cut + W, settings);
            let own = n - cut - W;
            let bottom = Half::new(s, &effective, move |i| n - 1 - i, own, own, settings);
            // Σ = A_SS − both parts, global order (the bottom's separator is reversed).
            let (pt, pb) = (top.schur_part(), bottom.schur_part());
            let schur = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    effective.get(cut + i, cut + j) - pt[i][j] - pb[W - 1 - i][W - 1 - j]
                })
            });
            Self {
                top,
                bottom,
                inverse: invert3(schur),
                n,
                cut,
            }
        }

        fn set_state(&mut self, u: &[f64], v: &[f64], a: &[f64]) {
            let (n, cut) = (self.n, self.cut);
            for i in 0..self.top.len + 2 * W {
                (self.top.u[W + i], self.top.v[W + i], self.top.a[W + i]) = (u[i], v[i], a[i]);
            }
            for i in 0..self.bottom.len + 2 * W {
                let g = n - 1 - i;
                (
                    self.bottom.u[W + i],
                    self.bottom.v[W + i],
                    self.bottom.a[W + i],
                ) = (u[g], v[g], a[g]);
            }
            debug_assert_eq!(self.top.len + W + self.bottom.len, n);
            let _ = cut;
        }

        fn displacement(&self) -> Vec<f64> {
            let mut u = vec![0.0; self.n];
            u[..self.top.len + W].copy_from_slice(&self.top.u[W..W + self.top.len + W]);
            for i in 0..self.bottom.len {
                u[self.n - 1 - i] = self.bottom.u[W + i];
            }
            u
        }

        /// `steps` steps on two cores; `contact` adds one more exchange per step.
        fn run_two_cores(&mut self, steps: u64, contact: bool) {
            let mail = Mail {
                top: [Slot::new(), Slot::new()],
                bottom: [Slot::new(), Slot::new()],
                halo: [Slot::new(), Slot::new()],
                contact: [Slot::new(), Slot::new()],
            };
            let inverse = self.inverse;
            let (top, bottom) = (&mut self.top, &mut self.bottom);
            let mail = &mail;
            std::thread::scope(|scope| {
                // SAFETY: the processor has AVX2 and FMA (asserted in `main`).
                scope.spawn(move || unsafe { bottom_core(bottom, mail, &inverse, steps, contact) });
                unsafe { top_core(top, mail, &inverse, steps, contact) };
            });
        }

        /// The same kernels on one core: the bottom half's messages made in turn.
        fn run_one_core(&mut self, steps: u64) {
            // SAFETY: the processor has AVX2 and FMA (asserted in `main`).
            unsafe { one_core(&mut self.top, &mut self.bottom, &self.inverse, steps) };
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn one_core(top: &mut Half, bottom: &mut Half, inverse: &[[f64; W]; W], steps: u64) {
        for _ in 0..steps {
            top.forward();
            bottom.forward();
            let halo: [f64; 3 * W] = std::array::from_fn(|j| {
                let i = W + bottom.len - 1 - j / 3;
                [bottom.u[i], bottom.v[i], bottom.a[i]][j % 3]
            });
            let bs = top.separator_rhs(&halo);
            let (gt, gb) = (top.coupling(), bottom.coupling());
            let xs = separator(inverse, bs, gt, [gb[2], gb[1], gb[0]]);
            top.backward(xs);
            bottom.backward([xs[2], xs[1], xs[0]]);
            top.update();
            bottom.update();
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn top_core(h: &mut Half, mail: &Mail, inverse: &[[f64; W]; W], steps: u64, contact: bool) {
        let mut buf = [0.0; 9];
        for step in 0..steps {
            let slot = (step % 2) as usize;
            h.forward();
            if step > 0 {
                // The rows of the bottom half next to the cut, from its last update.
                mail.halo[1 - slot].receive(step - 1, &mut buf);
            } else {
                for k in 0..W {
                    let i = W + h.len + W + k;
                    buf[3 * k..3 * k + 3].copy_from_slice(&[h.u[i], h.v[i], h.a[i]]);
                }
            }
            let bs = h.separator_rhs(&buf);
            let gt = h.coupling();
            mail.top[slot].send(step, &[bs[0], bs[1], bs[2], gt[0], gt[1], gt[2]]);
            mail.bottom[slot].receive(step, &mut buf[..W]);
            let xs = separator(inverse, bs, gt, [buf[2], buf[1], buf[0]]);
            h.backward(xs);
            if contact {
                // The contact force, from this half's solution, sent before the own update.
                mail.contact[slot].send(step, &[h.x[W + h.len - 1]]);
            }
            h.update();
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn bottom_core(h: &mut Half, mail: &Mail, inverse: &[[f64; W]; W], steps: u64, contact: bool) {
        let mut buf = [0.0; 9];
        for step in 0..steps {
            let slot = (step % 2) as usize;
            h.forward();
            let gb = h.coupling();
            mail.bottom[slot].send(step, &gb);
            mail.top[slot].receive(step, &mut buf[..2 * W]);
            let bs = [buf[0], buf[1], buf[2]];
            let gt = [buf[3], buf[4], buf[5]];
            let xs = separator(inverse, bs, gt, [gb[2], gb[1], gb[0]]);
            h.backward([xs[2], xs[1], xs[0]]);
            if contact {
                mail.contact[slot].receive(step, &mut buf[..1]);
            }
            h.update();
            let mut halo = [0.0; 9];
            for k in 0..W {
                let i = W + h.len - 1 - k;
                halo[3 * k..3 * k + 3].copy_from_slice(&[h.u[i], h.v[i], h.a[i]]);
            }
            mail.halo[slot].send(step, &halo);
        }
    }

    fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / scale
    }

    /// Rounds of the timing.
    const ROUNDS: usize = 15;

    pub fn main() {
        assert!(
            is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            "this measurement needs AVX2 and FMA"
        );
        let case = Case::reference();
        let rail = rocs::assembly::RailModel::vertical_from_case(&case).expect("rail");
        let s = &rail.structure;
        let n = s.mass.size();
        let dt = 5e-4;
        let settings = NewmarkSettings::average_acceleration(dt).expect("settings");
        let steps = 14_400u64;
        // A state that is not at rest, so that every term of the step counts.
        let u0: Vec<f64> = (0..n).map(|i| 1e-3 * ((i as f64) * 0.37).sin()).collect();
        let v0: Vec<f64> = (0..n).map(|i| 1e-2 * ((i as f64) * 0.11).cos()).collect();
        let a0: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 0.05).sin()).collect();
        let cut = (n - W) / 2;
        let mut split = Split::new(s, (dt, 0.5, 0.25), cut);

        // Check: one step and many steps against rocs's solver.
        let mut rocs_system =
            NewmarkSystem::with_state(s, settings, u0.clone(), v0.clone(), a0.clone()).unwrap();
        let mut x = vec![0.0; n];
        rocs_system.predict_and_solve(&s.gravity_load, &mut x);
        split.set_state(&u0, &v0, &a0);
        split.run_two_cores(1, false);
        println!(
            "{n} unknowns, cut at row {cut}; one step: two cores against rocs, largest difference \
             {:.1e} of the largest displacement",
            relative_difference(&split.displacement(), &x)
        );
        let mut rocs_system =
            NewmarkSystem::with_state(s, settings, u0.clone(), v0.clone(), a0.clone()).unwrap();
        for _ in 0..steps {
            rocs_system.predict_and_solve(&s.gravity_load, &mut x);
            rocs_system.advance(&x);
        }
        split.set_state(&u0, &v0, &a0);
        split.run_two_cores(steps, false);
        let two = split.displacement();
        split.set_state(&u0, &v0, &a0);
        split.run_one_core(steps);
        let one = split.displacement();
        println!(
            "after {steps} steps: two cores against rocs {:.1e}, one core (this file's kernels) \
             against two {:.1e}",
            relative_difference(&two, &rocs_system.displacement),
            relative_difference(&one, &two)
        );

        let per_step = |t: f64| t / steps as f64 * 1e6;
        // The clock of this kind of machine drifts by tens of per cent within minutes, so the
        // five ways are timed in turn, round after round, and each keeps its fastest round.
        let mut other = Split::new(s, (dt, 0.5, 0.25), cut);
        let mut best = [f64::INFINITY; 5];
        for _ in 0..ROUNDS {
            let mut time = |k: usize, f: &mut dyn FnMut()| {
                let start = Instant::now();
                f();
                best[k] = best[k].min(start.elapsed().as_secs_f64());
            };
            time(0, &mut || {
                let mut sys =
                    NewmarkSystem::with_state(s, settings, u0.clone(), v0.clone(), a0.clone())
                        .unwrap();
                for _ in 0..steps {
                    sys.predict_and_solve(&s.gravity_load, &mut x);
                    sys.advance(&x);
                }
                std::hint::black_box(&sys.displacement);
            });
            split.set_state(&u0, &v0, &a0);
            time(1, &mut || split.run_one_core(steps));
            // Do the two cores slow each other when both compute? Two independent runs.
            split.set_state(&u0, &v0, &a0);
            other.set_state(&u0, &v0, &a0);
            time(2, &mut || {
                std::thread::scope(|scope| {
                    scope.spawn(|| other.run_one_core(steps));
                    split.run_one_core(steps);
                })
            });
            split.set_state(&u0, &v0, &a0);
            time(3, &mut || split.run_two_cores(steps, false));
            split.set_state(&u0, &v0, &a0);
            time(4, &mut || split.run_two_cores(steps, true));
        }
        let [rocs_time, one_time, both_time, two_time, contact_time] = best;
        println!("rail step, fastest of {ROUNDS} rounds × {steps} steps:");
        println!(
            "  rocs (fused product and solve, update): {:.2} µs",
            per_step(rocs_time)
        );
        println!(
            "  this file's kernels, one core:          {:.2} µs",
            per_step(one_time)
        );
        println!(
            "    the same, two independent runs at once: {:.2} µs each (the cores slow each other \
             by {:.0} %)",
            per_step(both_time),
            (both_time / one_time - 1.0) * 100.0
        );
        println!(
            "  two cores:                              {:.2} µs",
            per_step(two_time)
        );
        println!(
            "  two cores, one more exchange per step:  {:.2} µs",
            per_step(contact_time)
        );
        println!(
            "per run of {steps} steps: rocs's rail steps {:.1} ms, this file's on one core {:.1} ms, \
             on two cores {:.1} ms",
            rocs_time * 1e3,
            one_time * 1e3,
            two_time * 1e3
        );
    }
}

#[cfg(target_arch = "x86_64")]
fn main() {
    measure::main();
}

#[cfg(not(target_arch = "x86_64"))]
fn main() {
    println!("this measurement needs an x86-64 processor with AVX2 and FMA");
}
