//! Feasibility of a truncated modal rail for issue 12's single run (a decision aid, not a
//! solver of rocs; docs/model.md, "A modal rail, measured (issue 12), not adopted"):
//!
//! * `cargo run --release --example modal_feasibility [-- SPEEDS [MODES [CASE]]]` (defaults
//!   `40,90,120,150,200,250`, `60,100,150,200,all`, the reference case): the accuracy;
//! * `cargo run --release --example modal_feasibility -- --timing`: the cost, against rocs's
//!   own run in the same process, with the modes from the dense solver and from a
//!   shift-invert Lanczos solver ([`lanczos`]), and a whole modal run with the latter.
//!
//! Question: the rail is linear and, with Rayleigh damping `C = αM + βK` (the reference case,
//! reference-case.md §4), its natural modes `K φ = ω² M φ` decouple `M`, `C` and `K`. A run in
//! the rail's lowest `m` modes costs O(m) per step with no substitution chain; how many modes
//! does the 20 Hz statistic need, and what would a run cost?
//!
//! The method, for the coupled rail + pantograph: the rail is `u = u_g + Φ η + r`, `u_g =
//! K⁻¹G` its static sag under the constant loads, `η` the amplitudes of the `m` lowest
//! (mass-normalised) modes, each `η̈ᵢ + cᵢ η̇ᵢ + ωᵢ² ηᵢ = φᵢ(x) f` advanced by rocs's Newmark
//! (same Δt, β, γ), and `r = (K⁻¹ − Σᵢ≤ₘ φᵢφᵢᵀ/ωᵢ²) N(x) f` the static response of the modes
//! left out (the mode-acceleration correction; Craig & Kurdila, *Fundamentals of Structural
//! Dynamics*, §14.5), here from the mode sum over all the modes left out. The contact force
//! is rocs's condensed penalty law with the modal compliance `Σ φᵢ(x)²/k̂ᵢ + r(x)`, the
//! pantograph rocs's Newmark chain. With every mode kept (`all`), the method is rocs's
//! Newmark in other coordinates: equal to rocs's run up to rounding, the check of this
//! implementation. One pantograph, `interior_deflection = "interpolated"` (asserted).
//!
//! Per speed it prints σ, max and min of the filtered contact force, for rocs's Newmark and for
//! the modal rail with each number of modes, with their **truncation error** (against rocs's
//! Newmark at the same step and mesh) and **total error** (against Newmark at a tenth of the
//! step and 4 × the elements per span, the reference of `examples/convergence.rs`).

// Index loops mirror the formulas (as in src/lib.rs).
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;
use rocs::case::{Case, CaseTree};
use rocs::signal::ForceStatistics;
use rocs::solver::interaction::Interaction;
use rocs::solver::newmark::{NewmarkSettings, NewmarkSystem};
use std::time::Instant;

/// The rail in its lowest modes.
struct ModalRail {
    /// Number of modes kept.
    m: usize,
    /// `ωᵢ²` \[1/s²\] and `cᵢ = φᵢᵀ C φᵢ` \[1/s\].
    omega2: Vec<f64>,
    damping: Vec<f64>,
    /// Mode shapes by equation: `shapes[e * m + i] = φᵢ[e]`.
    shapes: Vec<f64>,
    /// Per element, the 4 × 4 block of the static flexibility of the modes left out over the
    /// element's interpolation equations.
    residual: Vec<[[f64; 4]; 4]>,
    /// `u_g = K⁻¹ G` \[m\].
    sag: Vec<f64>,
    /// Initial amplitudes (the standstill equilibrium): `η = Φᵀ M (u₀ − u_g)`.
    initial: Vec<f64>,
    /// Largest `|φⱼᵀ C φᵢ| / √(cᵢ cⱼ)`, `i ≠ j`, over the modes kept: 0 for Rayleigh damping.
    coupling: f64,
}

impl ModalRail {
    /// `m` lowest modes of the rail of `it` (`usize::MAX`: all), with their eigenvalues and
    /// vectors from rocs's dense solver (`linalg::generalized_eigen`); the static
    /// flexibility of the modes left out from their mode sum.
    fn new(it: &Interaction, m: usize) -> Self {
        let s = &it.rail.structure;
        let n = s.stiffness.size();
        let m = m.min(n);
        let (w2, vectors) =
            rocs::linalg::generalized_eigen(&s.stiffness, &s.mass).expect("eigenproblem");
        let left_out = |p: usize, q: usize| -> f64 {
            (m..n).map(|i| vectors[i][p] * vectors[i][q] / w2[i]).sum()
        };
        let load: Vec<f64> = (0..n)
            .map(|i| dot(&vectors[i], &s.gravity_load) / w2[i])
            .collect();
        let sag = (0..n)
            .map(|e| (0..n).map(|i| vectors[i][e] * load[i]).sum())
            .collect::<Vec<f64>>();
        Self::from_modes(it, &w2[..m], &vectors[..m], left_out, sag)
    }

    /// `m` lowest modes by shift-invert Lanczos ([`lanczos`]), what a modal rail of rocs would
    /// use: the static flexibility of the modes left out is `K⁻¹` (its columns by band
    /// solves) less the modes kept, the sag one band solve. Also returns the Lanczos steps.
    fn lanczos(it: &Interaction, m: usize) -> (Self, usize) {
        let s = &it.rail.structure;
        let n = s.stiffness.size();
        let factor = s.stiffness.factorize().expect("K is positive definite");
        let (w2, vectors, steps) = lanczos(&s.stiffness, &factor, &s.mass, m, 1e-10);
        let m = w2.len();
        let mut flexibility = vec![0.0; n * n];
        for (p, column) in flexibility.chunks_mut(n).enumerate() {
            column[p] = 1.0;
            factor.solve_in_place(column);
        }
        let left_out = |p: usize, q: usize| -> f64 {
            flexibility[p * n + q]
                - (0..m)
                    .map(|i| vectors[i][p] * vectors[i][q] / w2[i])
                    .sum::<f64>()
        };
        let mut sag = s.gravity_load.clone();
        factor.solve_in_place(&mut sag);
        (Self::from_modes(it, &w2, &vectors, left_out, sag), steps)
    }

    fn from_modes(
        it: &Interaction,
        w2: &[f64],
        vectors: &[Vec<f64>],
        left_out: impl Fn(usize, usize) -> f64,
        sag: Vec<f64>,
    ) -> Self {
        let s = &it.rail.structure;
        let n = s.stiffness.size();
        let m = w2.len();
        let mut shapes = vec![0.0; n * m];
        for i in 0..m {
            for e in 0..n {
                shapes[e * m + i] = vectors[i][e];
            }
        }
        let quad = |a: &rocs::linalg::BandMatrix, x: &[f64], y: &[f64]| {
            let mut ay = vec![0.0; n];
            a.mul_add_into(y, &mut ay);
            x.iter().zip(&ay).map(|(p, q)| p * q).sum::<f64>()
        };
        let damping: Vec<f64> = (0..m)
            .map(|i| quad(&s.damping, &vectors[i], &vectors[i]))
            .collect();
        let mut coupling: f64 = 0.0;
        for i in 0..m.min(40) {
            for j in 0..i {
                let c = quad(&s.damping, &vectors[i], &vectors[j]);
                coupling = coupling.max(c.abs() / (damping[i] * damping[j]).sqrt());
            }
        }
        let residual = (0..it.rail.mesh.elements.len())
            .map(|el| {
                let (eqs, _) = it.rail.interpolation(element_mid(it, el));
                let mut block = [[0.0; 4]; 4];
                for a in 0..4 {
                    for b in 0..4 {
                        if let (Some(p), Some(q)) = (eqs[a], eqs[b]) {
                            block[a][b] = left_out(p, q);
                        }
                    }
                }
                block
            })
            .collect();
        let mut mu = vec![0.0; n];
        let diff: Vec<f64> = it.standstill.iter().zip(&sag).map(|(a, b)| a - b).collect();
        s.mass.mul_add_into(&diff, &mut mu);
        let initial = (0..m).map(|i| dot(&vectors[i], &mu)).collect();
        Self {
            m,
            omega2: w2.to_vec(),
            damping,
            shapes,
            residual,
            sag,
            initial,
            coupling,
        }
    }
}

/// The `m` lowest modes of `K φ = ω² M φ` by Lanczos on the shift-invert operator `K⁻¹M`
/// (shift 0: the rail on its supports is stiff), in the `M` inner product, with full
/// reorthogonalisation (twice, "twice is enough"); stops when every wanted Ritz pair's
/// residual `|βⱼ sⱼᵢ|` is below `tol · θᵢ` (Parlett, *The Symmetric Eigenvalue Problem*, §13).
/// Written here because no crate we use has a sparse generalised symmetric eigensolver.
/// Returns `ω²` ascending, the mass-normalised vectors and the steps taken.
fn lanczos(
    stiffness: &rocs::linalg::BandMatrix,
    factor: &rocs::linalg::BandLdlt,
    mass: &rocs::linalg::BandMatrix,
    m: usize,
    tol: f64,
) -> (Vec<f64>, Vec<Vec<f64>>, usize) {
    let n = stiffness.size();
    let m = m.min(n);
    let times_mass = |x: &[f64]| {
        let mut y = vec![0.0; n];
        mass.mul_add_into(x, &mut y);
        y
    };
    // A fixed, non-special start (no symmetry of the line that could hide modes).
    let mut v: Vec<f64> = (0..n)
        .map(|i| 1.0 + ((i as f64) * 0.618_034).fract())
        .collect();
    let mut mv = times_mass(&v);
    let norm = dot(&v, &mv).sqrt();
    v.iter_mut().for_each(|x| *x /= norm);
    mv.iter_mut().for_each(|x| *x /= norm);
    // The basis and its M-products as the columns of dense matrices, so that the
    // reorthogonalisation is two matrix-vector products (faer) instead of k dot products.
    // At most n steps: the last one (k = n) returns before its vector would be stored.
    let (mut qm, mut mqm) = (faer::Mat::<f64>::zeros(n, n), faer::Mat::<f64>::zeros(n, n));
    let mut coef = faer::Col::<f64>::zeros(n);
    let push = |mat: &mut faer::Mat<f64>, j: usize, x: &[f64]| {
        mat.col_mut(j).iter_mut().zip(x).for_each(|(a, b)| *a = *b);
    };
    push(&mut qm, 0, &v);
    push(&mut mqm, 0, &mv);
    // M q_j of the newest basis vector.
    let mut mq_last = mv;
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (vec![], vec![]);
    let mut previous: Vec<f64> = vec![];
    loop {
        let mut w = mq_last.clone();
        factor.solve_in_place(&mut w);
        alpha.push(dot(&w, &mq_last));
        let k = alpha.len();
        for _ in 0..2 {
            use faer::linalg::matmul::matmul;
            use faer::{Accum, Par};
            let mut c = coef.as_mut().subrows_mut(0, k);
            matmul(
                c.as_mut().as_mat_mut(),
                Accum::Replace,
                mqm.as_ref().subcols(0, k).transpose(),
                faer::ColRef::from_slice(&w).as_mat(),
                1.0,
                Par::Seq,
            );
            matmul(
                faer::ColMut::from_slice_mut(&mut w).as_mat_mut(),
                Accum::Add,
                qm.as_ref().subcols(0, k),
                c.as_ref().as_mat(),
                -1.0,
                Par::Seq,
            );
        }
        let mw = times_mass(&w);
        let b = dot(&w, &mw).sqrt();
        // Every 10 steps from 1.5 m on (this rail's modes come in families of one per span,
        // and the 100 lowest took 160 steps), the wanted Ritz values (eigenvalues only, by
        // the dense solver: O(k³), the cost of a check); once they stopped moving, the full
        // Ritz pairs and their residuals.
        let first = m + m / 2;
        let check = (k >= first && (k - first).is_multiple_of(10)) || k == n || b < 1e-300;
        if check {
            let t = faer::Mat::<f64>::from_fn(k, k, |r, c| {
                if r == c {
                    alpha[r]
                } else if r == c + 1 {
                    beta[c]
                } else if c == r + 1 {
                    beta[r]
                } else {
                    0.0
                }
            });
            let theta = t
                .self_adjoint_eigenvalues(faer::Side::Lower)
                .expect("tridiagonal eigenvalues");
            let top: Vec<f64> = theta[k - m.min(k)..].to_vec();
            let settled = previous.len() == top.len()
                && top
                    .iter()
                    .zip(&previous)
                    .all(|(a, p)| (a - p).abs() < tol * a);
            previous = top;
            if settled || k == n || b < 1e-300 {
                let eig = t
                    .self_adjoint_eigen(faer::Side::Lower)
                    .expect("tridiagonal eigen");
                // θ ascending: the wanted ones (largest θ = lowest ω²) are the last m.
                let wanted = (k - m.min(k))..k;
                let converged = wanted
                    .clone()
                    .all(|i| (b * eig.U()[(k - 1, i)]).abs() < tol * eig.S()[i]);
                if converged || k == n || b < 1e-300 {
                    // The Ritz vectors Φ = Q S, one matrix product.
                    let s_wanted = eig.U().subcols(wanted.start, wanted.len());
                    let phi = qm.as_ref().subcols(0, k) * s_wanted;
                    let w2 = wanted.clone().rev().map(|i| 1.0 / eig.S()[i]).collect();
                    let vectors = (0..wanted.len())
                        .rev()
                        .map(|c| phi.col(c).iter().copied().collect())
                        .collect();
                    return (w2, vectors, k);
                }
            }
        }
        beta.push(b);
        w.iter_mut().for_each(|x| *x /= b);
        mq_last = mw.iter().map(|x| x / b).collect();
        push(&mut qm, k, &w);
        push(&mut mqm, k, &mq_last);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn element_mid(it: &Interaction, el: usize) -> f64 {
    let x: f64 = it.rail.mesh.elements[..el].iter().map(|e| e.length).sum();
    x + 0.5 * it.rail.mesh.elements[el].length
}

/// The modal rail's time loop: the positions and contact forces of the first pantograph at
/// every step, as [`Interaction::run`] records them (the whole line).
fn modal_run(
    it: &Interaction,
    rail: &ModalRail,
    speed: f64,
    settings: NewmarkSettings,
) -> (Vec<f64>, Vec<f64>) {
    assert!(it.collectors.len() == 1, "one pantograph");
    assert!(
        it.rail.interiors.is_empty(),
        "interpolated interior deflection"
    );
    let col = &it.collectors[0];
    let law = col.contact;
    let (dt, gamma, beta) = (settings.time_step(), settings.gamma(), settings.beta());
    let a0 = 1.0 / (beta * dt * dt);
    let a1 = gamma / (beta * dt);
    let a2 = 1.0 / (beta * dt);
    let a3 = 0.5 / beta - 1.0;
    let a4 = gamma / beta - 1.0;
    let a5 = 0.5 * dt * (gamma / beta - 2.0);
    let m = rail.m;
    let inv_k: Vec<f64> = (0..m)
        .map(|i| 1.0 / (rail.omega2[i] + a1 * rail.damping[i] + a0))
        .collect();
    let (mut eta, mut vel, mut acc) = (rail.initial.clone(), vec![0.0; m], vec![0.0; m]);
    let (mut free, mut phix) = (vec![0.0; m], vec![0.0; m]);
    let np = col.structure.mass.size();
    let mut pan = NewmarkSystem::at_rest(&col.structure, settings, vec![0.0; np]).expect("pan");
    let mut pan_unit = vec![0.0; np];
    pan_unit[0] = 1.0;
    pan.solve_in_place(&mut pan_unit);
    let mut pan_load = vec![0.0; np];
    pan_load[0] = law.static_force;
    let mut pan_free = vec![0.0; np];
    let length = *it.rail.mesh.node_x.last().unwrap();
    let n_steps = ((length - col.start) / (speed * dt) + 1e-9).floor() as usize;
    let mut position = Vec::with_capacity(n_steps + 1);
    let mut force = Vec::with_capacity(n_steps + 1);
    position.push(col.start);
    force.push(law.static_force);
    let rough = !it.irregularity.is_none();
    for step in 1..=n_steps {
        // As rocs computes it (`speed * t`, t = step · Δt): at 150 km/h a sample falls on the
        // window's edge, and `(speed · step) · Δt` put it on the other side.
        let x = (col.start + speed * (step as f64 * dt)).min(length);
        let (eqs, w) = it.rail.interpolation(x);
        let (el, _) = it.rail.mesh.locate(x);
        // φᵢ(x) and the predictor of every mode.
        phix.iter_mut().for_each(|p| *p = 0.0);
        let mut sag = 0.0;
        for d in 0..4 {
            if let Some(e) = eqs[d] {
                sag += w[d] * rail.sag[e];
                let row = &rail.shapes[e * m..(e + 1) * m];
                for i in 0..m {
                    phix[i] += w[d] * row[i];
                }
            }
        }
        let (mut w_free, mut compliance) = (sag, 0.0);
        for i in 0..m {
            let c = rail.damping[i];
            free[i] = (a0 * eta[i]
                + a2 * vel[i]
                + a3 * acc[i]
                + c * (a1 * eta[i] + a4 * vel[i] + a5 * acc[i]))
                * inv_k[i];
            w_free += phix[i] * free[i];
            compliance += phix[i] * phix[i] * inv_k[i];
        }
        let block = &rail.residual[el];
        for a in 0..4 {
            for b in 0..4 {
                compliance += w[a] * block[a][b] * w[b];
            }
        }
        let surface = if rough {
            w_free + it.irregularity.height(x) - col.surface_reference
        } else {
            w_free
        };
        pan.predict_into(&pan_load, &mut pan_free);
        pan.solve_in_place(&mut pan_free);
        let f = law.solve_condensed(pan_free[0], surface, pan_unit[0], compliance);
        assert!(f.is_finite(), "blow-up at {x} m");
        for i in 0..m {
            let new = free[i] + phix[i] * f * inv_k[i];
            let a_new = a0 * (new - eta[i]) - a2 * vel[i] - a3 * acc[i];
            vel[i] += dt * ((1.0 - gamma) * acc[i] + gamma * a_new);
            acc[i] = a_new;
            eta[i] = new;
        }
        for (z, s) in pan_free.iter_mut().zip(&pan_unit) {
            *z -= f * s;
        }
        pan.advance(&pan_free);
        position.push(x);
        force.push(f);
    }
    (position, force)
}

/// The statistics of a run's force record, evaluated as rocs's runs are.
fn statistics(case: &Case, dt: f64, position: &[f64], force: &[f64]) -> ForceStatistics {
    rocs::simulation::evaluate_force(case, dt, position, force)
        .expect("statistics")
        .2
}

/// rocs's Newmark run of `case`, its statistics computed as the modal run's are.
fn newmark(case: &Case, speed_kmh: f64) -> ForceStatistics {
    let it = Interaction::new(case).expect("interaction");
    let settings = rocs::simulation::newmark_settings(case, speed_kmh).expect("settings");
    let h = it
        .run(
            speed_kmh / 3.6,
            settings,
            case.evaluation_window(),
            f64::INFINITY,
        )
        .expect("run");
    statistics(case, settings.time_step(), &h.position, &h.contact_force)
}

fn modal(case: &Case, speed_kmh: f64, modes: usize) -> (ForceStatistics, f64, f64) {
    let it = Interaction::new(case).expect("interaction");
    let settings = rocs::simulation::newmark_settings(case, speed_kmh).expect("settings");
    let rail = ModalRail::new(&it, modes);
    let (x, f) = modal_run(&it, &rail, speed_kmh / 3.6, settings);
    let top = rail.omega2[rail.m - 1].sqrt() / (2.0 * std::f64::consts::PI);
    (
        statistics(case, settings.time_step(), &x, &f),
        top,
        rail.coupling,
    )
}

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The cost at 120 km/h, one thread, best of 5.
fn timing(case: &Case, modes: &[usize]) {
    let v = 120.0;
    let settings = rocs::simulation::newmark_settings(case, v).expect("settings");
    let it = Interaction::new(case).expect("interaction");
    let n = it.rail.structure.stiffness.size();
    let whole = best_of(5, || rocs::simulation::run(case, v).expect("run"));
    let assemble = best_of(5, || Interaction::new(case).expect("interaction"));
    let eigen = best_of(3, || {
        rocs::linalg::generalized_eigen(&it.rail.structure.stiffness, &it.rail.structure.mass)
            .expect("eigen")
    });
    println!(
        "{} unknowns, {} km/h, {} steps of {} ms. rocs's run (assemble → statistics): {:.1} ms; \
         assembly and standstill: {:.2} ms; the dense eigenproblem (all {n} modes, faer): {:.1} ms.",
        n,
        v,
        case.time_steps(v).floor(),
        settings.time_step() * 1e3,
        whole * 1e3,
        assemble * 1e3,
        eigen * 1e3
    );
    println!("| modes | highest mode [Hz] | time loop [ms] | per step [µs] |");
    println!("|---|---|---|---|");
    for &m in modes {
        let rail = ModalRail::new(&it, m);
        let steps = case.time_steps(v).floor();
        let t = best_of(5, || modal_run(&it, &rail, v / 3.6, settings));
        println!(
            "| {} | {:.0} | {:.2} | {:.3} |",
            rail.m,
            rail.omega2[rail.m - 1].sqrt() / (2.0 * std::f64::consts::PI),
            t * 1e3,
            t / steps * 1e6
        );
    }
    println!(
        "\nWith the partial eigensolver (shift-invert Lanczos) in place of the dense one: its \
         cost, its error against the dense eigenvalues, and a whole modal run (assemble → \
         modes → time loop → statistics) against rocs's {:.1} ms.\n",
        whole * 1e3
    );
    println!("| modes | Lanczos steps | Lanczos [ms] | Lanczos + flexibility [ms] | worst ω² error | σ / max / min against the dense modes | whole modal run [ms] |");
    println!("|---|---|---|---|---|---|---|");
    let (w2_dense, _) =
        rocs::linalg::generalized_eigen(&it.rail.structure.stiffness, &it.rail.structure.mass)
            .expect("eigen");
    for &m in modes.iter().filter(|&&m| m < n) {
        let (rail, steps) = ModalRail::lanczos(&it, m);
        let setup = best_of(3, || ModalRail::lanczos(&it, m));
        let s = &it.rail.structure;
        let factor = s.stiffness.factorize().expect("factor");
        let eigen_only = best_of(3, || lanczos(&s.stiffness, &factor, &s.mass, m, 1e-10));
        let error = (0..rail.m)
            .map(|i| (rail.omega2[i] / w2_dense[i] - 1.0).abs())
            .fold(0.0, f64::max);
        let dt = settings.time_step();
        let stats = |rail: &ModalRail| {
            let (x, f) = modal_run(&it, rail, v / 3.6, settings);
            statistics(case, dt, &x, &f)
        };
        let (a, b) = (stats(&rail), stats(&ModalRail::new(&it, m)));
        let whole_modal = best_of(5, || {
            let it = Interaction::new(case).expect("interaction");
            let (rail, _) = ModalRail::lanczos(&it, m);
            let (x, f) = modal_run(&it, &rail, v / 3.6, settings);
            statistics(case, dt, &x, &f)
        });
        println!(
            "| {} | {steps} | {:.2} | {:.2} | {error:.1e} | {:.1e} / {:.1e} / {:.1e} | {:.1} |",
            rail.m,
            eigen_only * 1e3,
            setup * 1e3,
            (a.std / b.std - 1.0).abs(),
            (a.max / b.max - 1.0).abs(),
            (a.min / b.min - 1.0).abs(),
            whole_modal * 1e3
        );
    }
}

fn list(arg: usize, default: &str) -> Vec<String> {
    std::env::args()
        .filter(|a| a != "--timing")
        .nth(arg)
        .unwrap_or_else(|| default.into())
        .split(',')
        .map(str::to_string)
        .collect()
}

fn main() {
    let base = match std::env::args().filter(|a| a != "--timing").nth(3) {
        Some(file) => CaseTree::from_file(std::path::Path::new(&file)).expect("a valid case file"),
        None => CaseTree::reference(),
    };
    let case = base.build().expect("case");
    let modes: Vec<usize> = list(2, "60,100,150,200,all")
        .iter()
        .map(|m| match m.as_str() {
            "all" => usize::MAX,
            m => m.parse().expect("a number of modes or `all`"),
        })
        .collect();
    if std::env::args().any(|a| a == "--timing") {
        timing(&case, &modes);
        return;
    }
    let speeds: Vec<f64> = list(1, "40,90,120,150,200,250")
        .iter()
        .map(|v| v.parse().expect("a speed [km/h]"))
        .collect();
    let per = case.line.elements_per_span;
    println!(
        "Case {}. Truncation error: against rocs's Newmark at the same step and mesh; total \
         error: against Newmark at a tenth of the step and {} elements per span.\n",
        case.name,
        4 * per
    );
    println!("| speed [km/h] | rail | highest mode [Hz] | σ [N] | max [N] | min [N] | truncation error σ / max / min [%] | total error σ / max / min [%] |");
    println!("|---|---|---|---|---|---|---|---|");
    let rows: Vec<Vec<String>> = speeds
        .par_iter()
        .map(|&v| {
            let dt = case.time_step(v);
            let fine_case = base
                .with_discretisation(dt / 10.0, 4 * per)
                .expect("valid case");
            let fine = newmark(&fine_case, v);
            let same = newmark(&case, v);
            let pct = |a: f64, r: &ForceStatistics, b: f64| {
                // Relative to σ where the reference is closer to zero than σ (as the tests).
                100.0 * (a - b) / b.abs().max(r.std)
            };
            let errors = |s: &ForceStatistics, r: &ForceStatistics| {
                format!(
                    "{:+.3} / {:+.3} / {:+.3}",
                    pct(s.std, r, r.std),
                    pct(s.max, r, r.max),
                    pct(s.min, r, r.min)
                )
            };
            let mut rows = vec![format!(
                "| {v} | FE (rocs) | | {:.4} | {:.3} | {:.3} | | {} |",
                same.std,
                same.max,
                same.min,
                errors(&same, &fine)
            )];
            for &m in &modes {
                let (s, top, coupling) = modal(&case, v, m);
                assert!(coupling < 1e-8, "damping couples the modes: {coupling:e}");
                rows.push(format!(
                    "| {v} | modal, {} | {top:.0} | {:.4} | {:.3} | {:.3} | {} | {} |",
                    if m == usize::MAX {
                        "all".to_string()
                    } else {
                        m.to_string()
                    },
                    s.std,
                    s.max,
                    s.min,
                    errors(&s, &same),
                    errors(&s, &fine)
                ));
            }
            rows
        })
        .collect();
    for row in rows.iter().flatten() {
        println!("{row}");
    }
}
