//! Verification of the physics against independent references: closed-form solutions,
//! conservation laws, and convergence in time step and mesh. Each tolerance is stated where
//! it is checked.

use rocs::assembly::{pantograph_structure, RailModel};
use rocs::case::{BeamTheory, Case, CaseTree, Line, Rail, RayleighDamping};
use rocs::mesh::{Dof, DofMap, RailMesh};
use rocs::simulation;
use rocs::solver::interaction::Interaction;
use rocs::solver::modal::{self, ModeKind};
use rocs::solver::newmark::{NewmarkSettings, NewmarkSystem};
use rocs::solver::{statics, SolveError};
use std::f64::consts::PI;

mod util;

const NO_DAMPING: RayleighDamping = RayleighDamping {
    alpha: 0.0,
    beta: 0.0,
};

fn rail(beam: BeamTheory, ei: f64, kga: f64, rho_a: f64, rho_i: f64) -> Rail {
    Rail {
        beam,
        axial_stiffness: 1e9,
        bending_stiffness: ei,
        shear_stiffness: kga,
        mass_per_length: rho_a,
        rotary_inertia: rho_i,
        point_masses: vec![],
        segments: vec![],
    }
}

fn reference_rail() -> Rail {
    rail(BeamTheory::EulerBernoulli, 2.1e5, 3.9e7, 8.1, 0.0)
}

/// A line of `n_spans` spans on rigid (restrained) supports.
fn on_rigid_supports(
    rail: &Rail,
    span_length: f64,
    n_spans: usize,
    elements_per_span: usize,
) -> RailModel {
    let mesh = RailMesh::uniform(&Line::uniform(span_length, n_spans, elements_per_span));
    let mut restrained = vec![(0, Dof::Axial)];
    restrained.extend(mesh.support_nodes.iter().map(|&n| (n, Dof::Vertical)));
    let dofs = DofMap::new(mesh.n_nodes(), &restrained);
    RailModel::assemble(mesh, dofs, rail, &[], NO_DAMPING, false)
}

fn bending_frequencies(model: &RailModel) -> Vec<f64> {
    modal::rail_modes(model)
        .unwrap()
        .into_iter()
        .filter(|m| m.kind == ModeKind::Bending)
        .map(|m| m.frequency_hz)
        .collect()
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn midspan_load_on_a_long_continuous_beam_deflects_by_the_closed_form() {
    // Infinite continuous beam on rigid supports, load P at mid-span of one span, by the
    // three-moment equation: the support moments decay by r = √3 − 2 per span, so at the
    // loaded span's supports M + 4M + rM = −3PL/8 (the mid-span load's 6Aā/L), and the
    // mid-span deflection is the simple span's PL³/48EI plus 2 M L²/16EI:
    // w = (1/48 − 3/(64 (5 + r))) P L³/EI = 0.0109275 P L³/EI. 21 spans approximate
    // "infinite" (the influence falls by |r| per span, |r|¹⁰ = 2e-6 at the ends, and the
    // ends' share of w is that squared); Hermite elements are exact for nodal loads.
    // Tolerance 1e-8.
    let r = reference_rail();
    let (l, p) = (8.0, 1000.0);
    let model = on_rigid_supports(&r, l, 21, 4);
    let mut load = vec![0.0; model.dofs.n_equations()];
    let x = 10.5 * l;
    model.add_point_load(x, -p, &mut load);
    let u = statics::displacement(&model.structure, &load).unwrap();
    let w = -model.displacement_at(x, &u);
    let ratio = 3f64.sqrt() - 2.0;
    let coefficient = 1.0 / 48.0 - 3.0 / (64.0 * (5.0 + ratio));
    let exact = coefficient * p * l.powi(3) / r.bending_stiffness;
    eprintln!(
        "continuous beam: w/(P L³/EI) = {:.10} (closed form {coefficient:.10})",
        w * r.bending_stiffness / (p * l.powi(3))
    );
    assert!(relative(w, exact) < 1e-8, "w = {w}, closed form {exact}");
}

#[test]
fn simply_supported_span_has_the_euler_bernoulli_frequency() {
    // f₁ = π/(2L²) √(EI/ρA); 16 elements: Hermite convergence O(h⁴). Tolerance 1e-5.
    let r = reference_rail();
    let model = on_rigid_supports(&r, 8.0, 1, 16);
    let f = bending_frequencies(&model)[0];
    let exact = PI / (2.0 * 64.0) * (r.bending_stiffness / r.mass_per_length).sqrt();
    eprintln!("simply supported span: f1 = {f:.6} Hz (closed form {exact:.6} Hz)");
    assert!(relative(f, exact) < 1e-5, "f = {f}, exact {exact}");
}

#[test]
fn two_equal_pinned_spans_have_lambda_pi_and_3_92660() {
    // f = λ²/(2π L²) √(EI/ρA) with λ = π (antisymmetric) and 3.92660 (symmetric:
    // clamped–pinned span). Tolerance 1e-4.
    let r = reference_rail();
    let l = 8.0;
    let model = on_rigid_supports(&r, l, 2, 16);
    let f = bending_frequencies(&model);
    let scale = (r.bending_stiffness / r.mass_per_length).sqrt() / (2.0 * PI * l * l);
    for (fi, lambda) in f.iter().zip([PI, 3.92660]) {
        eprintln!(
            "two spans: λ = {:.5} (closed form {lambda:.5})",
            (fi / scale).sqrt()
        );
        assert!(
            relative(*fi, lambda * lambda * scale) < 1e-4,
            "{fi} vs λ = {lambda}"
        );
    }
}

#[test]
fn thick_timoshenko_beam_has_the_timoshenko_frequency() {
    // Steel 0.1 × 0.1 × 1 m, E 210 GPa, ν 0.3, κ 5/6, ρ 7850 kg/m³, simply supported.
    // Closed form for a simply supported Timoshenko beam (shear + rotary inertia), k = π/L:
    //   (ρI ρA/κGA) ω⁴ − (ρA + k² ρI + k² EI ρA/κGA) ω² + EI k⁴ = 0  →  230.68 Hz,
    // against 234.53 Hz for Euler–Bernoulli. Tolerance 0.1 % (the issue asks 0.5 %).
    let (e, nu, kappa, rho, b, len): (f64, f64, f64, f64, f64, f64) =
        (210e9, 0.3, 5.0 / 6.0, 7850.0, 0.1, 1.0);
    let (area, inertia) = (b * b, b.powi(4) / 12.0);
    let ei = e * inertia;
    let kga = kappa * e / (2.0 * (1.0 + nu)) * area;
    let (rho_a, rho_i) = (rho * area, rho * inertia);
    let k = PI / len;
    let (qa, qb, qc) = (
        rho_i * rho_a / kga,
        rho_a + k * k * rho_i + k * k * ei * rho_a / kga,
        ei * k.powi(4),
    );
    let omega2 = (qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    let exact_timoshenko = omega2.sqrt() / (2.0 * PI);
    let exact_euler = PI / (2.0 * len * len) * (ei / rho_a).sqrt();
    assert!(
        (exact_timoshenko - 230.68).abs() < 0.01,
        "{exact_timoshenko}"
    );
    assert!((exact_euler - 234.53).abs() < 0.01, "{exact_euler}");

    let timoshenko = rail(BeamTheory::Timoshenko, ei, kga, rho_a, rho_i);
    let f_t = bending_frequencies(&on_rigid_supports(&timoshenko, len, 1, 32))[0];
    eprintln!("thick beam: Timoshenko FE {f_t:.3} Hz (closed form {exact_timoshenko:.3} Hz)");
    assert!(
        relative(f_t, exact_timoshenko) < 1e-3,
        "Timoshenko FE {f_t} vs {exact_timoshenko}"
    );
    let euler = rail(BeamTheory::EulerBernoulli, ei, kga, rho_a, 0.0);
    let f_e = bending_frequencies(&on_rigid_supports(&euler, len, 1, 32))[0];
    eprintln!("thick beam: Euler–Bernoulli FE {f_e:.3} Hz (closed form {exact_euler:.3} Hz)");
    assert!(
        relative(f_e, exact_euler) < 1e-4,
        "Euler–Bernoulli FE {f_e} vs {exact_euler}"
    );
}

/// Maximum mid-span deflection of a simply supported span under a constant force crossing it
/// at speed ratio α = v/(2 f₁ L), over the static mid-span deflection P L³/(48 EI).
fn moving_force_amplification(alpha: f64) -> f64 {
    let r = reference_rail();
    let l = 8.0;
    let model = on_rigid_supports(&r, l, 1, 24);
    let f1 = PI / (2.0 * l * l) * (r.bending_stiffness / r.mass_per_length).sqrt();
    let speed = alpha * 2.0 * f1 * l;
    let crossing = l / speed;
    let steps = 4000;
    let dt = crossing / steps as f64;
    let n = model.dofs.n_equations();
    let mut system = NewmarkSystem::at_rest(
        &model.structure,
        NewmarkSettings::average_acceleration(dt).unwrap(),
        vec![0.0; n],
    )
    .unwrap();
    let p = 1000.0;
    let (mut load, mut rhs) = (vec![0.0; n], vec![0.0; n]);
    let mut max_deflection: f64 = 0.0;
    // While the force is on the span, then one more crossing time of free vibration.
    for step in 1..=2 * steps {
        load.fill(0.0);
        let x = speed * step as f64 * dt;
        if x <= l {
            model.add_point_load(x, -p, &mut load);
        }
        system.predict_into(&load, &mut rhs);
        system.solve_in_place(&mut rhs);
        system.advance(&rhs);
        max_deflection = max_deflection.max(-model.displacement_at(l / 2.0, &system.displacement));
    }
    max_deflection / (p * l.powi(3) / (48.0 * r.bending_stiffness))
}

#[test]
fn moving_constant_force_gives_the_classical_dynamic_amplification() {
    // Frýba, Vibration of Solids and Structures under Moving Loads: 1.7054 at α = 0.5 and
    // 1.7317 at α = 0.62 (undamped; a 41-mode series over the same window gives 1.70545 and
    // 1.73166). With 4000 steps per crossing and 24 elements the discretisation error is far
    // below the 4 digits of the table: tolerance 1e-4 (half a unit of its last digit is 3e-5).
    for (alpha, expected) in [(0.5, 1.7054), (0.62, 1.7317)] {
        let daf = moving_force_amplification(alpha);
        eprintln!("moving force: α = {alpha}: amplification {daf:.4} (reference {expected})");
        assert!(
            relative(daf, expected) < 1e-4,
            "α = {alpha}: {daf} vs {expected}"
        );
    }
}

#[test]
fn average_acceleration_conserves_the_energy_of_undamped_free_vibration() {
    // Released from a static deflection, no damping, no load: E = ½vᵀMv + ½uᵀKu is an
    // invariant of the trapezoidal rule for linear systems, so only rounding is left (measured
    // 2.8e-13 over 3000 steps). Tolerance: drift ≤ 1e-10 relative.
    let case = Case::reference();
    let mut line = case.line.clone();
    line.n_spans = 4;
    let mesh = RailMesh::uniform(&line);
    let dofs = DofMap::rail(&mesh);
    let model = RailModel::assemble(
        mesh,
        dofs,
        &case.rail,
        &case.supports[..5],
        NO_DAMPING,
        false,
    );
    let mut load = vec![0.0; model.dofs.n_equations()];
    model.add_point_load(13.0, -500.0, &mut load);
    let u0 = statics::displacement(&model.structure, &load).unwrap();
    // Released: the load is gone, so the consistent initial acceleration is a₀ = −M⁻¹ K u₀.
    let mut a0 = vec![0.0; u0.len()];
    model.structure.stiffness.mul_add_into(&u0, &mut a0);
    model
        .structure
        .mass
        .factorize()
        .unwrap()
        .solve_in_place(&mut a0);
    a0.iter_mut().for_each(|a| *a = -*a);
    let v0 = vec![0.0; u0.len()];
    let settings = NewmarkSettings::average_acceleration(1e-3).unwrap();
    let mut system = NewmarkSystem::with_state(&model.structure, settings, u0, v0, a0).unwrap();
    let e0 = system.strain_energy();
    let zero = vec![0.0; load.len()];
    let mut rhs = zero.clone();
    let mut worst: f64 = 0.0;
    for _ in 0..3000 {
        system.predict_into(&zero, &mut rhs);
        system.solve_in_place(&mut rhs);
        system.advance(&rhs);
        let e = system.strain_energy() + system.kinetic_energy();
        worst = worst.max(relative(e, e0));
    }
    assert!(
        system.kinetic_energy() > 0.01 * e0,
        "the structure did vibrate"
    );
    eprintln!("free vibration: largest relative energy drift over 3000 steps {worst:.2e}");
    assert!(worst <= 1e-10, "energy drift {worst}");
}

fn short_case(sets: &[&str]) -> Case {
    let mut tree = CaseTree::reference();
    for s in sets {
        tree.set_assignment(s).unwrap();
    }
    tree.build().unwrap()
}

#[test]
fn at_walking_pace_the_contact_force_is_the_static_one() {
    // At 1 km/h inertia is negligible: the contact force at each position equals the static
    // equilibrium of rail + pantograph + contact with the pantograph standing there, written
    // in the test from the contact law (`util::quasi_static_force`: the chain's series
    // compliance Σ 1/k_i, the rail's static compliance and gravity sag at the point, the
    // standstill reference at x = 0). Tolerance 0.5 % (measured 0.32 %: what is left of the
    // start from rest and of the slow motion's inertia).
    let case = short_case(&[
        "line.n_spans=3",
        "evaluation.first_span=2",
        "evaluation.last_span=2",
        "simulation.speeds_kmh=[1.0]",
        "simulation.time_step=0.005",
    ]);
    let reference = util::quasi_static_force(&case);
    let interaction = Interaction::new(&case).unwrap();
    let settings = simulation::newmark_settings(&case, 1.0).unwrap();
    let h = interaction
        .run(1.0 / 3.6, settings, case.evaluation_window(), f64::INFINITY)
        .unwrap();
    let mut checked = 0;
    let (mut worst, mut statics_worst): (f64, f64) = (0.0, 0.0);
    for i in (0..h.time.len()).step_by(250) {
        let x = h.position[i];
        let expected = reference(x);
        worst = worst.max(relative(h.contact_force[i], expected));
        assert!(
            relative(h.contact_force[i], expected) < 5e-3,
            "x = {x}: dynamic {} vs static {expected}",
            h.contact_force[i]
        );
        // rocs's own static path, Interaction::static_contact_force, gives the same force.
        let rocs_static = interaction.static_contact_force(x).unwrap();
        statics_worst = statics_worst.max(relative(rocs_static, expected));
        checked += 1;
    }
    assert!(checked > 60);
    eprintln!(
        "1 km/h: largest deviation from the static contact force written in the test {:.3} % \
         over {checked} points; Interaction::static_contact_force against it {statics_worst:.1e}",
        100.0 * worst
    );
    assert!(statics_worst < 1e-12, "{statics_worst}");
    // And the static solution itself varies along the line (the check is not trivial).
    let (at_support, at_mid) = (reference(8.0), reference(12.0));
    eprintln!(
        "static force at the support 8 m: {at_support:.3} N, at mid-span 12 m: {at_mid:.3} N"
    );
    assert!((at_mid - at_support).abs() > 1.0, "{at_support} {at_mid}");
}

fn sigma(case: &Case) -> f64 {
    simulation::run(case, 150.0).unwrap().summary.statistics.std
}

#[test]
fn sigma_at_150_kmh_is_converged_in_time_step_and_mesh() {
    // The default time step and elements per span: halving the step or doubling the
    // elements changes σ by < 0.5 % (reference-case.md §7). A 14-span line, window spans 6–9.
    let base = [
        "line.n_spans=14",
        "evaluation.first_span=6",
        "evaluation.last_span=9",
    ];
    let reference = Case::reference();
    let dt = reference.time_step(150.0);
    let per = reference.line.elements_per_span;
    let nominal = sigma(&short_case(&base));
    let finer_dt = sigma(&short_case(
        &[&base[..], &[&format!("simulation.time_step={}", dt / 2.0)]].concat(),
    ));
    let finer_mesh = sigma(&short_case(
        &[&base[..], &[&format!("line.elements_per_span={}", 2 * per)]].concat(),
    ));
    eprintln!("convergence at 150 km/h: σ = {nominal:.4} N; Δt/2: {finer_dt:.4} N ({:+.3} %); 2× elements: {finer_mesh:.4} N ({:+.3} %)", 100.0 * (finer_dt / nominal - 1.0), 100.0 * (finer_mesh / nominal - 1.0));
    assert!(
        relative(finer_dt, nominal) < 5e-3,
        "σ {nominal} → {finer_dt} with Δt/2"
    );
    assert!(
        relative(finer_mesh, nominal) < 5e-3,
        "σ {nominal} → {finer_mesh} with 2× elements"
    );
}

/// The run starts from the standstill equilibrium: the rail's state satisfies `K u₀ = F_g +
/// F₀ N(x₀)` (its weight and the pantograph's pre-load at the start point), and the contact's
/// reference is the rail's height there, so the penalty law gives `F₀` at rest. (The first
/// recorded sample is `F₀` by construction, not a check; and the first step of a run at speed
/// is not either: moving off the pre-load's dent changes the force by newtons, 4.8 N in the
/// first 0.5 ms at 120 km/h. How a run at walking pace follows the static force is below.)
#[test]
fn a_run_starts_from_the_standstill_equilibrium() {
    let case = short_case(&[
        "line.n_spans=12",
        "evaluation.first_span=5",
        "evaluation.last_span=8",
    ]);
    let interaction = Interaction::new(&case).unwrap();
    let rail = &interaction.rail;
    let u0 = &interaction.standstill;
    let (x0, f0) = (
        interaction.collectors[0].start,
        case.pantograph.static_force,
    );
    let mut load = rail.structure.gravity_load.clone();
    rail.add_point_load(x0, f0, &mut load);
    let mut ku = vec![0.0; u0.len()];
    rail.structure.stiffness.mul_add_into(u0, &mut ku);
    let largest = load.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let residual = ku
        .iter()
        .zip(&load)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / largest;
    eprintln!("standstill: residual of K u₀ = F_g + F₀ N(x₀) {residual:.1e} of the largest load");
    assert!(residual < 1e-10, "residual {residual}");
    let w0 = rail.displacement_at(x0, u0);
    assert!(w0 < 0.0, "the rail sags under its weight: {w0}");
    assert_eq!(interaction.contact().reference_displacement, w0);
}

#[test]
fn conditionally_stable_newmark_blow_up_is_detected_with_time_and_position() {
    // β = 0.01 < γ/2 is stable only for ω Δt < 2.04; the rail's highest modes are far above.
    let case = short_case(&[
        "line.n_spans=12",
        "evaluation.first_span=5",
        "evaluation.last_span=8",
        "simulation.newmark_beta=0.01",
    ]);
    match simulation::run(&case, 120.0) {
        Err(simulation::SimulationError::Solve(SolveError::Diverged {
            time_s,
            position_m,
            ..
        })) => {
            assert!(time_s > 0.0 && position_m > 0.0);
            assert!((position_m - time_s * 120.0 / 3.6).abs() < 1e-9);
        }
        other => panic!("expected a blow-up, got {:?}", other.map(|r| r.summary)),
    }
}

#[test]
fn pantograph_alone_has_the_chain_frequencies() {
    // A single mass on a spring: f = √(k/m)/2π; with contact spring: √((k + k_c)/m)/2π.
    let mut tree = CaseTree::reference();
    tree.set_assignment("pantograph.masses=[10.0]").unwrap();
    tree.set_assignment("pantograph.stiffnesses=[4000.0]")
        .unwrap();
    tree.set_assignment("pantograph.dampings=[10.0]").unwrap();
    let case = tree.build().unwrap();
    let s = pantograph_structure(&case.pantograph);
    let free = modal::pantograph_frequencies(&s, None).unwrap();
    let held = modal::pantograph_frequencies(&s, Some(5e4)).unwrap();
    assert!(relative(free[0], (400.0f64).sqrt() / (2.0 * PI)) < 1e-12);
    assert!(relative(held[0], (5400.0f64).sqrt() / (2.0 * PI)) < 1e-12);
}
