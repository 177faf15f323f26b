//! Feasibility of a fourth-order time integrator for issue 12 (a decision aid, not a solver of
//! rocs; docs/model.md, "A fourth-order integrator, measured"):
//!
//! * `cargo run --release --example gauss_feasibility [-- SPEEDS [STEPS_MS [ELEMENTS [CASE]]]]`
//!   (defaults `40,90,120,150,200,250`, `1,2,3,4`, `10`, the reference case): the accuracy;
//! * `cargo run --release --example gauss_feasibility -- --timing`: the cost of the kernels a
//!   Gauss step would need, against rocs's Newmark step in the same process.
//!
//! Question: average-acceleration Newmark (rocs's integrator) is second order, and no
//! unconditionally stable linear multistep method (Newmark, HHT-α, generalised-α) is of higher
//! order (Dahlquist's second barrier). The 2-stage Gauss–Legendre Runge–Kutta method is
//! A-stable and of order 4. How long a step does it allow for the same accuracy of the 20 Hz
//! statistics, how many fewer steps, and at what cost per step?
//!
//! The method, for the coupled rail + pantograph (`M q̈ + C q̇ + K q = G + L(x(t)) f`, the
//! contact force `f` from rocs's penalty law, evaluated at each stage's time and position):
//! the stage displacements `Q` satisfy `(B²⊗M + B⊗C + I⊗K) Q = R + contact`, `B = (hA)⁻¹`
//! with `A` Gauss's Butcher matrix. `B = T Λ T⁻¹` has a complex pair of eigenvalues `μ, μ̄`, so
//! the constant part is one complex band solve with `μ²M + μC + K` (same band as Newmark's
//! `K̂`). The contact forces of the two stages enter by a 2×2 Woodbury correction, solved over
//! the active sets of the unilateral law. The run is written for clarity, not speed (three
//! complex solves per step where a kernel would keep unit responses, as rocs's Newmark does);
//! `--timing` measures the kernels instead. One pantograph, `interior_deflection =
//! "interpolated"` (asserted).
//!
//! Per speed it prints σ, max and min of the filtered contact force, for rocs's Newmark at the
//! case's step and for Gauss at each step and element count, with their **time error**
//! (against rocs's Newmark at a tenth of the case's step on the same mesh) and **total error**
//! (against Newmark at a tenth of the step and 4 × the elements per span, the reference of
//! `examples/convergence.rs`). Gauss at a small step agreeing with Newmark at a small step is
//! the check of this implementation: two integrators converging to the same limit.

// Index loops mirror the formulas (as in src/lib.rs).
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;
use rocs::case::{Case, CaseTree};
use rocs::signal::ForceStatistics;
use rocs::solver::interaction::Interaction;

/// Complex numbers: faer's (num-complex's) `c64`.
type C64 = faer::c64;

fn from_re(re: f64) -> C64 {
    C64::new(re, 0.0)
}

/// `L D Lᵀ` of a complex symmetric band matrix (no pivoting: `μ²M` dominates the diagonal).
struct ComplexBandLdlt {
    n: usize,
    b: usize,
    /// Row `i`, column `j ∈ [i − b, i)` at `i * b + (j + b − i)`.
    l: Vec<C64>,
    d: Vec<C64>,
}

impl ComplexBandLdlt {
    fn new(n: usize, b: usize, entry: impl Fn(usize, usize) -> C64) -> Self {
        let mut l = vec![C64::new(0.0, 0.0); n * b];
        let mut d = vec![C64::new(0.0, 0.0); n];
        for i in 0..n {
            let lo = i.saturating_sub(b);
            for j in lo..i {
                let mut s = entry(i, j);
                for k in i.saturating_sub(b).max(j.saturating_sub(b))..j {
                    s -= l[i * b + (k + b - i)] * d[k] * l[j * b + (k + b - j)];
                }
                l[i * b + (j + b - i)] = s / d[j];
            }
            let mut s = entry(i, i);
            for k in lo..i {
                let lik = l[i * b + (k + b - i)];
                s -= lik * lik * d[k];
            }
            d[i] = s;
        }
        Self { n, b, l, d }
    }

    fn solve(&self, x: &mut [C64]) {
        let (n, b) = (self.n, self.b);
        for i in 0..n {
            for k in i.saturating_sub(b)..i {
                x[i] -= self.l[i * b + (k + b - i)] * x[k];
            }
        }
        for (x, d) in x.iter_mut().zip(&self.d) {
            *x /= *d;
        }
        for i in (0..n).rev() {
            for j in i + 1..(i + b + 1).min(n) {
                x[i] -= self.l[j * b + (i + b - j)] * x[j];
            }
        }
    }
}

/// The same factor in split arrays for a timing of the complex solve as a production kernel
/// would do it: half-bandwidth 3 (the rail's), real and imaginary parts apart, fused
/// multiply-adds, `1/d` precomputed, the nearest row last in each sum (the chain's latency).
struct FastComplexSolve {
    /// Row `i`: `L[i][i-3..i]` (nearest last), real and imaginary.
    lr: Vec<[f64; 3]>,
    li: Vec<[f64; 3]>,
    /// Row `i`: `L[i+1..i+4][i]` (nearest first), real and imaginary.
    ur: Vec<[f64; 3]>,
    ui: Vec<[f64; 3]>,
    dr: Vec<f64>,
    di: Vec<f64>,
}

impl FastComplexSolve {
    fn new(f: &ComplexBandLdlt) -> Self {
        assert_eq!(f.b, 3, "the rail's half-bandwidth");
        let (n, b) = (f.n, f.b);
        let at = |i: usize, j: usize| {
            if j < i && i - j <= b && i < n {
                f.l[i * b + (j + b - i)]
            } else {
                C64::new(0.0, 0.0)
            }
        };
        let lower: Vec<[C64; 3]> = (0..n)
            .map(|i| {
                std::array::from_fn(|m| {
                    if i + m >= 3 {
                        at(i, i + m - 3)
                    } else {
                        C64::new(0.0, 0.0)
                    }
                })
            })
            .collect();
        let upper: Vec<[C64; 3]> = (0..n)
            .map(|i| std::array::from_fn(|m| at(i + 1 + m, i)))
            .collect();
        let inv: Vec<C64> = f.d.iter().map(|&d| from_re(1.0) / d).collect();
        let split = |v: &[[C64; 3]], re: bool| -> Vec<[f64; 3]> {
            v.iter()
                .map(|r| r.map(|c| if re { c.re } else { c.im }))
                .collect()
        };
        Self {
            lr: split(&lower, true),
            li: split(&lower, false),
            ur: split(&upper, true),
            ui: split(&upper, false),
            dr: inv.iter().map(|c| c.re).collect(),
            di: inv.iter().map(|c| c.im).collect(),
        }
    }

    /// # Safety
    /// The processor has AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn solve(&self, xr: &mut [f64], xi: &mut [f64]) {
        let n = xr.len();
        assert!(n >= 3 && xi.len() == n && self.dr.len() == n);
        // The first rows have zero coefficients for the missing rows before them.
        for i in 0..n {
            let (mut re, mut im) = (xr[i], xi[i]);
            for m in 0..3 {
                if i + m >= 3 {
                    let k = i + m - 3;
                    let (a, c) = (self.lr[i][m], self.li[i][m]);
                    re = (-a).mul_add(xr[k], c.mul_add(xi[k], re));
                    im = (-a).mul_add(xi[k], (-c).mul_add(xr[k], im));
                }
            }
            xr[i] = re;
            xi[i] = im;
        }
        for i in 0..n {
            let (re, im) = (xr[i], xi[i]);
            xr[i] = re.mul_add(self.dr[i], -im * self.di[i]);
            xi[i] = re.mul_add(self.di[i], im * self.dr[i]);
        }
        for i in (0..n).rev() {
            let (mut re, mut im) = (xr[i], xi[i]);
            for m in (0..3).rev() {
                let j = i + 1 + m;
                if j < n {
                    let (a, c) = (self.ur[i][m], self.ui[i][m]);
                    re = (-a).mul_add(xr[j], c.mul_add(xi[j], re));
                    im = (-a).mul_add(xi[j], (-c).mul_add(xr[j], im));
                }
            }
            xr[i] = re;
            xi[i] = im;
        }
    }
}

/// Per-call cost of rocs's real band solve with Newmark's `K̂` and of the complex solve with
/// Gauss's `μ²M + μC + K`, same rail, same right-hand side; and rocs's whole single run per step.
#[cfg(target_arch = "x86_64")]
fn timing(case: &Case) {
    if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
        println!("timing needs AVX2 and FMA");
        return;
    }
    let it = Interaction::new(case).expect("interaction");
    let settings = rocs::simulation::newmark_settings(case, 120.0).expect("settings");
    let nm = rocs::solver::newmark::NewmarkSystem::at_rest(
        &it.rail.structure,
        settings,
        it.standstill.clone(),
    )
    .expect("system");
    let g = Gauss::new(2e-3);
    let rail = Body::new(&it.rail.structure, vec![], it.standstill.clone(), g.mu);
    let fast = FastComplexSolve::new(&rail.z);
    let rhs: Vec<f64> = (0..rail.n())
        .map(|i| ((i * 7919) % 101) as f64 - 50.0)
        .collect();
    let rounds = 20_000;
    let best = |f: &mut dyn FnMut()| {
        (0..5)
            .map(|_| {
                let start = std::time::Instant::now();
                for _ in 0..rounds {
                    f();
                }
                start.elapsed().as_secs_f64() / rounds as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut x = rhs.clone();
    let real = best(&mut || {
        x.copy_from_slice(&rhs);
        nm.solve_in_place(std::hint::black_box(&mut x));
    });
    let (mut xr, mut xi) = (rhs.clone(), vec![0.0; rhs.len()]);
    let complex = best(&mut || {
        xr.copy_from_slice(&rhs);
        xi.iter_mut().for_each(|v| *v = 0.0);
        // SAFETY: AVX2 and FMA were detected above.
        unsafe { fast.solve(std::hint::black_box(&mut xr), &mut xi) };
    });
    // The right-hand side: Newmark needs one pair product `M p + C q` per step, Gauss two
    // (the real and imaginary parts of `Σ_i (T⁻¹)_0i R_i`).
    let pair =
        rocs::linalg::BandPairOperator::new(&it.rail.structure.mass, &it.rail.structure.damping);
    let mut y = vec![0.0; rhs.len()];
    let product = best(&mut || pair.mul_into(std::hint::black_box(&rhs), &rhs, &mut y));
    // Gauss's update per unknown, from the complex solution `W` (the contact's local
    // correction aside): both stages' `Q = 2 Re(T W)`, `V = B (Q − q)`, `A = B (V − v)`, then
    // `q += h Σ b V`, `v += h Σ b A`. It is linear in (Re W, Im W, q, v), so a kernel applies
    // 7 coefficients, found here by applying it to unit inputs.
    let map = |wr: f64, wi: f64, q: f64, v: f64| {
        let qs = [0, 1].map(|i| 2.0 * (g.t_col[i].re * wr - g.t_col[i].im * wi));
        let d = [qs[0] - q, qs[1] - q];
        let vs = [0, 1].map(|i| g.bm[i][0] * d[0] + g.bm[i][1] * d[1]);
        let e = [vs[0] - v, vs[1] - v];
        let acc = [0, 1].map(|i| g.bm[i][0] * e[0] + g.bm[i][1] * e[1]);
        (
            q + g.h * 0.5 * (vs[0] + vs[1]),
            v + g.h * 0.5 * (acc[0] + acc[1]),
        )
    };
    let units = [
        map(1.0, 0.0, 0.0, 0.0),
        map(0.0, 1.0, 0.0, 0.0),
        map(0.0, 0.0, 1.0, 0.0),
        map(0.0, 0.0, 0.0, 1.0),
    ];
    let (mut q, mut v) = (rhs.clone(), rhs.clone());
    let update = best(&mut || {
        for (((q, v), &wr), &wi) in q.iter_mut().zip(v.iter_mut()).zip(&xr).zip(&xi) {
            let (qk, vk) = (*q, *v);
            *q = units[0].0 * wr + units[1].0 * wi + units[2].0 * qk;
            *v = units[0].1 * wr + units[1].1 * wi + units[2].1 * qk + units[3].1 * vk;
        }
        std::hint::black_box(&mut q);
    });
    let (lin, direct) = (map(0.3, -0.7, 1.1, 2.3), {
        let u = &units;
        (
            u[0].0 * 0.3 - u[1].0 * 0.7 + u[2].0 * 1.1 + u[3].0 * 2.3,
            u[0].1 * 0.3 - u[1].1 * 0.7 + u[2].1 * 1.1 + u[3].1 * 2.3,
        )
    });
    assert!(
        (lin.0 - direct.0).abs() <= 1e-9 * lin.0.abs()
            && (lin.1 - direct.1).abs() <= 1e-9 * lin.1.abs()
    );
    let mut check = rhs.iter().map(|&v| from_re(v)).collect::<Vec<_>>();
    rail.z.solve(&mut check);
    let err = check
        .iter()
        .zip(xr.iter().zip(&xi))
        .map(|(c, (r, i))| (c.re - r).abs().max((c.im - i).abs()))
        .fold(0.0, f64::max);
    let scale = check
        .iter()
        .map(|c| c.re.abs().max(c.im.abs()))
        .fold(0.0, f64::max);
    let start = std::time::Instant::now();
    let runs = 10;
    let mut steps = 0;
    for _ in 0..runs {
        steps = rocs::simulation::run(case, 120.0)
            .expect("run")
            .summary
            .time_steps;
    }
    let run = start.elapsed().as_secs_f64() / runs as f64;
    let newmark_step = run / steps as f64;
    // A Gauss step: Newmark's, with the complex solve for the real one, a second pair product,
    // its update on top (Newmark's own update is left in: an over-estimate) and the contact
    // of two stages instead of one (counted as a second product: an over-estimate too).
    let gauss_step = newmark_step - real + complex + 2.0 * product + update;
    println!("{} rail unknowns, best of 5 × {rounds} calls:", rail.n());
    println!(
        "  real band solve (rocs, Newmark's K̂): {:.2} µs",
        real * 1e6
    );
    println!(
        "  complex band solve (Gauss's μ²M + μC + K): {:.2} µs (x {:.2}; agrees with the plain \
         solve to {:.1e} of its largest value)",
        complex * 1e6,
        complex / real,
        err / scale
    );
    println!("  pair product M p + C q (rocs): {:.2} µs", product * 1e6);
    println!("  Gauss's update: {:.2} µs", update * 1e6);
    println!(
        "rocs's default run at 120 km/h (Newmark, 0.5 ms): {:.1} ms, {steps} steps, {:.2} µs per step",
        run * 1e3,
        newmark_step * 1e6
    );
    println!(
        "a Gauss step, estimated: {:.2} µs (x {:.2}); a run of the same line at 2 ms (1/4 of the \
         steps): {:.1} ms (x {:.2} faster), at 1 ms: {:.1} ms",
        gauss_step * 1e6,
        gauss_step / newmark_step,
        gauss_step * steps as f64 / 4.0 * 1e3,
        4.0 * newmark_step / gauss_step,
        gauss_step * steps as f64 / 2.0 * 1e3
    );
}

/// One body (the rail or the pantograph) in Gauss's transformed stage system.
struct Body<'a> {
    m: &'a rocs::linalg::BandMatrix,
    c: &'a rocs::linalg::BandMatrix,
    load: Vec<f64>,
    z: ComplexBandLdlt,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl<'a> Body<'a> {
    fn new(s: &'a rocs::assembly::Structure, load: Vec<f64>, q: Vec<f64>, mu: C64) -> Self {
        let n = s.mass.size();
        let b = s
            .mass
            .bandwidth()
            .max(s.stiffness.bandwidth())
            .max(s.damping.bandwidth());
        let get = |m: &rocs::linalg::BandMatrix, i: usize, j: usize| {
            if i.abs_diff(j) <= m.bandwidth() {
                m.get(i, j)
            } else {
                0.0
            }
        };
        let z = ComplexBandLdlt::new(n, b, |i, j| {
            mu * mu * from_re(get(&s.mass, i, j))
                + mu * from_re(get(&s.damping, i, j))
                + from_re(get(&s.stiffness, i, j))
        });
        Self {
            m: &s.mass,
            c: &s.damping,
            load,
            z,
            v: vec![0.0; n],
            q,
        }
    }
    fn n(&self) -> usize {
        self.q.len()
    }
}

/// Gauss–Legendre, 2 stages.
struct Gauss {
    h: f64,
    c: [f64; 2],
    /// `B = (hA)⁻¹`.
    bm: [[f64; 2]; 2],
    /// Row sums of `B` and `B²`.
    b1: [f64; 2],
    b2: [f64; 2],
    /// `B = T Λ T⁻¹`: the first eigenvalue, `T`'s first column and `T⁻¹`'s first row.
    mu: C64,
    t_col: [C64; 2],
    tinv_row: [C64; 2],
}

impl Gauss {
    fn new(h: f64) -> Self {
        let r = 3f64.sqrt() / 6.0;
        let a = [[0.25, 0.25 - r], [0.25 + r, 0.25]];
        let det = h * h * (a[0][0] * a[1][1] - a[0][1] * a[1][0]);
        let bm = [
            [h * a[1][1] / det, -h * a[0][1] / det],
            [-h * a[1][0] / det, h * a[0][0] / det],
        ];
        let b1 = [bm[0][0] + bm[0][1], bm[1][0] + bm[1][1]];
        let sq = |i: usize, j: usize| bm[i][0] * bm[0][j] + bm[i][1] * bm[1][j];
        let b2 = [sq(0, 0) + sq(0, 1), sq(1, 0) + sq(1, 1)];
        // Eigenvalues of [[p, q], [r, s]]: (p + s)/2 ± i sqrt(-disc).
        let (p, q, rr, s) = (bm[0][0], bm[0][1], bm[1][0], bm[1][1]);
        let tr = 0.5 * (p + s);
        let disc = 0.25 * (p - s) * (p - s) + q * rr;
        assert!(disc < 0.0, "Gauss's B has complex eigenvalues");
        let mu = C64::new(tr, (-disc).sqrt());
        let mub = C64::new(tr, -(-disc).sqrt());
        // Eigenvectors (q, μ − p) and (q, μ̄ − p).
        let t = [
            [from_re(q), from_re(q)],
            [mu - from_re(p), mub - from_re(p)],
        ];
        let det_t = t[0][0] * t[1][1] - t[0][1] * t[1][0];
        let tinv_row = [t[1][1] / det_t, C64::new(0.0, 0.0) - t[0][1] / det_t];
        Self {
            h,
            c: [0.5 - r, 0.5 + r],
            bm,
            b1,
            b2,
            mu,
            t_col: [t[0][0], t[1][0]],
            tinv_row,
        }
    }

    /// `Q = 𝒜⁻¹ R` for one body, `R = [r₀, r₁]` (stage-major), real in and out:
    /// `W = Z⁻¹ (T⁻¹R)₀`, `Q_i = 2 Re(T_i0 W)` (the conjugate pair gives the other half).
    fn apply_inverse(
        &self,
        body: &Body<'_>,
        r: [&[f64]; 2],
        out: [&mut [f64]; 2],
        work: &mut [C64],
    ) {
        for (k, w) in work.iter_mut().enumerate() {
            *w = self.tinv_row[0] * from_re(r[0][k]) + self.tinv_row[1] * from_re(r[1][k]);
        }
        body.z.solve(work);
        let [o0, o1] = out;
        for (k, w) in work.iter().enumerate() {
            o0[k] = 2.0 * (self.t_col[0] * *w).re;
            o1[k] = 2.0 * (self.t_col[1] * *w).re;
        }
    }
}

/// The statistics of a run's force record, evaluated as rocs's runs are.
fn statistics(case: &Case, dt: f64, position: &[f64], force: &[f64]) -> ForceStatistics {
    rocs::simulation::evaluate_force(case, dt, position, force)
        .expect("statistics")
        .2
}

/// One run of the reference interaction with Gauss–Legendre of step `h` (the whole line).
fn gauss_run(case: &Case, speed: f64, h: f64) -> ForceStatistics {
    let it = Interaction::new(case).expect("interaction");
    assert!(it.collectors.len() == 1, "one pantograph");
    assert!(
        it.rail.interiors.is_empty(),
        "interpolated interior deflection"
    );
    let g = Gauss::new(h);
    let col = &it.collectors[0];
    let law = col.contact;
    let mut rail = Body::new(
        &it.rail.structure,
        it.rail.structure.gravity_load.clone(),
        it.standstill.clone(),
        g.mu,
    );
    let np = col.structure.mass.size();
    let mut pan_load = vec![0.0; np];
    pan_load[0] = law.static_force;
    let mut pan = Body::new(&col.structure, pan_load, vec![0.0; np], g.mu);
    let length = *it.rail.mesh.node_x.last().unwrap();
    let n_steps = ((length - col.start) / (speed * h) + 1e-9).floor() as usize;
    let surface = |x: f64| {
        if it.irregularity.is_none() {
            0.0
        } else {
            it.irregularity.height(x) - col.surface_reference
        }
    };
    // Buffers: per body, the right-hand side and three responses (known loads, unit contact
    // force in stage 0, in stage 1), stage-major.
    let (n, npan) = (rail.n(), pan.n());
    let mut work = vec![C64::new(0.0, 0.0); n.max(npan)];
    let mut position = vec![col.start];
    let mut force = vec![law.static_force];
    let resp = |body: &Body<'_>, r: &[Vec<f64>; 2], out: &mut [Vec<f64>; 2], work: &mut [C64]| {
        let [o0, o1] = out;
        g.apply_inverse(
            body,
            [&r[0], &r[1]],
            [o0.as_mut_slice(), o1.as_mut_slice()],
            &mut work[..body.n()],
        );
    };
    let zeros = |m: usize| [vec![0.0; m], vec![0.0; m]];
    let (mut rr, mut xr, mut x0r, mut x1r) = (zeros(n), zeros(n), zeros(n), zeros(n));
    let (mut rp, mut xp, mut x0p, mut x1p) = (zeros(npan), zeros(npan), zeros(npan), zeros(npan));
    let mut tmp_m = vec![0.0; n.max(npan)];
    let mut tmp_c = vec![0.0; n.max(npan)];
    for step in 0..n_steps {
        let t = step as f64 * h;
        let xs = g.c.map(|c| (col.start + speed * (t + c * h)).min(length));
        let at = xs.map(|x| it.rail.interpolation(x));
        // Known loads: R_i = G + (B²1)_i M q + (B1)_i (M v + C q).
        for (body, r) in [(&rail, &mut rr), (&pan, &mut rp)] {
            let m = body.n();
            tmp_m[..m].iter_mut().for_each(|x| *x = 0.0);
            tmp_c[..m].iter_mut().for_each(|x| *x = 0.0);
            body.m.mul_add_into(&body.q, &mut tmp_m[..m]);
            let mut mv = vec![0.0; m];
            body.m.mul_add_into(&body.v, &mut mv);
            body.c.mul_add_into(&body.q, &mut tmp_c[..m]);
            for i in 0..2 {
                for k in 0..m {
                    r[i][k] = body.load[k] + g.b2[i] * tmp_m[k] + g.b1[i] * (mv[k] + tmp_c[k]);
                }
            }
        }
        resp(&rail, &rr, &mut xr, &mut work);
        resp(&pan, &rp, &mut xp, &mut work);
        // Unit contact force in stage j: +N(x_j) on the rail, −e₁ on the pantograph.
        for (j, (xrj, xpj)) in [(&mut x0r, &mut x0p), (&mut x1r, &mut x1p)]
            .into_iter()
            .enumerate()
        {
            let mut ur = zeros(n);
            rocs::assembly::scatter(&at[j].0, &at[j].1, 1.0, &mut ur[j]);
            resp(&rail, &ur, xrj, &mut work);
            let mut up = zeros(npan);
            up[j][0] = -1.0;
            resp(&pan, &up, xpj, &mut work);
        }
        // φ_i(X) = z₁ − w at stage i.
        let phi = |i: usize, xr: &[Vec<f64>; 2], xp: &[Vec<f64>; 2]| {
            xp[i][0] - rocs::assembly::gather(&at[i].0, &at[i].1, &xr[i])
        };
        let kc = law.stiffness;
        let trial: [f64; 2] = std::array::from_fn(|i| {
            law.static_force + kc * (phi(i, &xr, &xp) - surface(xs[i]) + law.reference_displacement)
        });
        let coupling: [[f64; 2]; 2] =
            std::array::from_fn(|i| [-kc * phi(i, &x0r, &x0p), -kc * phi(i, &x1r, &x1p)]);
        // (I + coupling) f = trial over the active set of f ≥ 0.
        let mut f = [0.0; 2];
        'sets: for set in [[true, true], [true, false], [false, true], [false, false]] {
            let mut a = [[1.0, 0.0], [0.0, 1.0]];
            let mut rhs = [0.0; 2];
            for i in 0..2 {
                if set[i] {
                    rhs[i] = trial[i];
                    for j in 0..2 {
                        a[i][j] += if set[j] { coupling[i][j] } else { 0.0 };
                    }
                }
            }
            let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            let cand = [
                (rhs[0] * a[1][1] - rhs[1] * a[0][1]) / det,
                (a[0][0] * rhs[1] - a[1][0] * rhs[0]) / det,
            ];
            for i in 0..2 {
                let gap_force = trial[i] - (0..2).map(|j| coupling[i][j] * cand[j]).sum::<f64>();
                if (set[i] && cand[i] < 0.0) || (!set[i] && gap_force > 0.0) {
                    continue 'sets;
                }
            }
            f = cand;
            break;
        }
        // Stage displacements, then V = B(Q − q1), Acc = B(V − v1), and the update.
        for (body, x, x0, x1) in [(&mut rail, &xr, &x0r, &x1r), (&mut pan, &xp, &x0p, &x1p)] {
            let m = body.n();
            for k in 0..m {
                let qs = [0, 1].map(|i| x[i][k] + f[0] * x0[i][k] + f[1] * x1[i][k]);
                let d = [qs[0] - body.q[k], qs[1] - body.q[k]];
                let vs = [0, 1].map(|i| g.bm[i][0] * d[0] + g.bm[i][1] * d[1]);
                let e = [vs[0] - body.v[k], vs[1] - body.v[k]];
                let acc = [0, 1].map(|i| g.bm[i][0] * e[0] + g.bm[i][1] * e[1]);
                body.q[k] += g.h * 0.5 * (vs[0] + vs[1]);
                body.v[k] += g.h * 0.5 * (acc[0] + acc[1]);
            }
        }
        let x = (col.start + speed * (t + h)).min(length);
        let (eqs, w) = it.rail.interpolation(x);
        let wc = rocs::assembly::gather(&eqs, &w, &rail.q) + surface(x);
        position.push(x);
        force.push(law.force(pan.q[0], wc));
    }
    statistics(case, h, &position, &force)
}

fn with(base: &CaseTree, time_step: f64, elements_per_span: usize) -> Case {
    base.with_discretisation(time_step, elements_per_span)
        .expect("valid case")
}

fn newmark_run(case: &Case, speed_kmh: f64) -> ForceStatistics {
    rocs::simulation::run(case, speed_kmh)
        .expect("run")
        .summary
        .statistics
}

fn list<T: std::str::FromStr>(arg: usize, default: &str) -> Vec<T> {
    std::env::args()
        .filter(|a| a != "--timing")
        .nth(arg)
        .unwrap_or_else(|| default.into())
        .split(',')
        .map(|s| s.parse().ok().expect("a number"))
        .collect()
}

fn main() {
    let base = match std::env::args().filter(|a| a != "--timing").nth(4) {
        Some(file) => CaseTree::from_file(std::path::Path::new(&file)).expect("a valid case file"),
        None => CaseTree::reference(),
    };
    let case = base.build().expect("case");
    #[cfg(target_arch = "x86_64")]
    if std::env::args().any(|a| a == "--timing") {
        timing(&case);
        return;
    }
    let speeds: Vec<f64> = list(1, "40,90,120,150,200,250");
    let steps_ms: Vec<f64> = list(2, "1,2,3,4");
    let elements: Vec<usize> = list(3, "10");
    let per = case.line.elements_per_span;
    println!(
        "Case {}. Time error: against Newmark at a tenth of the default step on the same \
         mesh ({per} elements per span); total error: against Newmark at a tenth of the default \
         step and {} elements per span.\n",
        case.name,
        4 * per
    );
    println!("| speed [km/h] | integrator | Δt [ms] | el./span | steps | σ [N] | max [N] | min [N] | time error σ / max / min [%] | total error σ / max / min [%] |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let rows: Vec<Vec<String>> = speeds
        .par_iter()
        .map(|&v| {
            let dt = case.time_step(v);
            let same_mesh = newmark_run(&with(&base, dt / 10.0, per), v);
            let fine = newmark_run(&with(&base, dt / 10.0, 4 * per), v);
            let pct = |a: f64, r: f64| 100.0 * (a - r) / r.abs();
            let errors = |s: &ForceStatistics, r: &ForceStatistics| {
                format!(
                    "{:+.3} / {:+.3} / {:+.3}",
                    pct(s.std, r.std),
                    pct(s.max, r.max),
                    pct(s.min, r.min)
                )
            };
            let row = |name: &str, h: f64, el: usize, s: &ForceStatistics| {
                let steps = (case.line.length() / (v / 3.6 * h)).floor();
                let time = if el == per {
                    errors(s, &same_mesh)
                } else {
                    "".into()
                };
                format!(
                    "| {v} | {name} | {} | {el} | {steps} | {:.4} | {:.3} | {:.3} | {time} | {} |",
                    h * 1e3,
                    s.std,
                    s.max,
                    s.min,
                    errors(s, &fine)
                )
            };
            let mut rows = vec![row("Newmark", dt, per, &newmark_run(&case, v))];
            for &el in &elements {
                let c = with(&base, dt, el);
                for &ms in &steps_ms {
                    rows.push(row(
                        "Gauss-2",
                        ms * 1e-3,
                        el,
                        &gauss_run(&c, v / 3.6, ms * 1e-3),
                    ));
                }
            }
            rows
        })
        .collect();
    for row in rows.iter().flatten() {
        println!("{row}");
    }
}
