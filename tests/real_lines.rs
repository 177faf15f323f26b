//! Real lines (issue 15): point masses, rail segments, unequal spans, end conditions, levelled
//! supports and height offsets, contact-surface irregularity, the mean static force, several
//! pantographs. Each feature is checked against a closed form or an independent computation
//! written here (never rocs against itself); tolerances are stated where they are checked.

mod util;

use rocs::assembly::RailModel;
use rocs::case::{Case, CaseError, CaseTree, Irregularity, GRAVITY};
use rocs::mesh::{Dof, DofMap, RailMesh};
use rocs::simulation;
use rocs::solver::interaction::Interaction;
use rocs::solver::modal::{self, ModeKind};
use rocs::solver::statics;
use std::f64::consts::PI;
use util::{rocs, scratch};

const EI: f64 = 2.1e5;
const RHO_A: f64 = 8.1;

fn case(sets: &[&str]) -> Case {
    let mut tree = CaseTree::reference();
    for s in sets {
        tree.set_assignment(s).unwrap();
    }
    tree.build().unwrap()
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Static vertical displacement at `x` of the rail of `case` under its constant loads.
fn static_sag(case: &Case, x: f64) -> f64 {
    let model = RailModel::vertical_from_case(case).unwrap();
    let u = statics::displacement(&model.structure, &model.structure.gravity_load).unwrap();
    model.displacement_at(x, &u)
}

/// One 8 m Euler–Bernoulli span with the given end condition and extra settings.
fn single_span(ends: &str, extra: &[&str]) -> Case {
    let mut sets = vec![
        "line.n_spans=1".to_string(),
        format!("line.ends={ends}"),
        "rail.beam=euler-bernoulli".into(),
        "evaluation.first_span=1".into(),
        "evaluation.last_span=1".into(),
        "simulation.speeds_kmh=[90]".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    case(&sets.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn pinned_and_clamped_ends_give_the_closed_form_sag_of_a_single_span() {
    // Hermite elements are nodally exact for a uniform load: 1e-9 relative.
    let q = RHO_A * GRAVITY;
    let l: f64 = 8.0;
    let pinned = static_sag(&single_span("pinned", &[]), 4.0);
    let clamped = static_sag(&single_span("clamped", &[]), 4.0);
    let pinned_exact = -5.0 * q * l.powi(4) / (384.0 * EI);
    let clamped_exact = -q * l.powi(4) / (384.0 * EI);
    eprintln!("ends: pinned {pinned:.6e} m (exact {pinned_exact:.6e}), clamped {clamped:.6e} m (exact {clamped_exact:.6e})");
    assert!(relative(pinned, pinned_exact) < 1e-9, "{pinned}");
    assert!(relative(clamped, clamped_exact) < 1e-9, "{clamped}");
}

#[test]
fn inside_an_element_the_static_interior_deflection_makes_a_pinned_span_exact() {
    // One 8 m pinned Timoshenko span in 3 elements, its weight and a 1 kN upward force at
    // a = 3.7 m (inside the middle element). Closed forms of the simply supported beam
    // (b = L − a, x ≤ a; mirrored for x ≥ a):
    // w_P = P b x (L² − b² − x²)/(6 EI L) + P b x/(κGA L),
    // w_q = q x (L³ − 2 L x² + x³)/(24 EI) + q x (L − x)/(2 κGA).
    let (l, a, p) = (8.0_f64, 3.7, 1000.0);
    let q = -RHO_A * GRAVITY;
    let built = |interior: &str| {
        single_span(
            "pinned",
            &[
                "rail.beam=timoshenko",
                "line.elements_per_span=3",
                &format!("line.interior_deflection={interior}"),
            ],
        )
    };
    let kga = built("static").rail.shear_stiffness;
    let exact = |x: f64| {
        let (b, xs) = if x <= a { (l - a, x) } else { (a, l - x) };
        let point =
            p * b * xs * (l * l - b * b - xs * xs) / (6.0 * EI * l) + p * b * xs / (kga * l);
        let weight = q * x * (l.powi(3) - 2.0 * l * x * x + x.powi(3)) / (24.0 * EI)
            + q * x * (l - x) / (2.0 * kga);
        point + weight
    };
    let deflection = |interior: &str, x: f64| {
        let model = RailModel::vertical_from_case(&built(interior)).unwrap();
        let mut load = model.structure.gravity_load.clone();
        model.add_point_load(a, p, &mut load);
        let u = statics::displacement(&model.structure, &load).unwrap();
        model.static_displacement_at(x, &u, &[(a, p)])
    };
    for x in [1.0, 2.0, a, 4.9, 6.5] {
        let (with, without, e) = (
            deflection("static", x),
            deflection("interpolated", x),
            exact(x),
        );
        eprintln!("x = {x} m: static {with:.9e}, interpolated {without:.9e}, exact {e:.9e} m");
        assert!(relative(with, e) < 1e-10, "x = {x}: {with} vs {e}");
        // Without it the interpolation misses the element's own bending (the test can fail).
        assert!(relative(without, e) > 1e-4, "x = {x}: {without} vs {e}");
    }
}

#[test]
fn a_point_mass_at_mid_span_sags_by_the_closed_form_and_vibrates_at_the_exact_frequency() {
    let l: f64 = 8.0;
    let m = 25.0;
    let c = single_span(
        "pinned",
        &[
            "line.elements_per_span=40",
            "rail.point_masses=[{ mass = 25.0, x = 4.0 }]",
        ],
    );
    // Static: 5 q L⁴/(384 EI) + m g L³/(48 EI), nodally exact: 1e-9 relative.
    let q = RHO_A * GRAVITY;
    let exact = -(5.0 * q * l.powi(4) / (384.0 * EI) + m * GRAVITY * l.powi(3) / (48.0 * EI));
    let sag = static_sag(&c, 4.0);
    eprintln!("point mass: mid-span sag {sag:.6e} m (exact {exact:.6e})");
    assert!(relative(sag, exact) < 1e-9, "{sag} vs {exact}");

    // Frequency: symmetric mode of a pinned beam with a central mass M = α ρA L:
    // 2 = α u (tan u − tanh u), u = βL/2 in (0, π/2), f = β² √(EI/ρA) / 2π.
    let alpha = m / (RHO_A * l);
    let residual = |u: f64| alpha * u * (u.tan() - u.tanh()) - 2.0;
    let (mut lo, mut hi) = (1e-6, PI / 2.0 - 1e-12);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let beta = 2.0 * 0.5 * (lo + hi) / l;
    let exact_hz = beta * beta * (EI / RHO_A).sqrt() / (2.0 * PI);
    let model = RailModel::vertical_from_case(&c).unwrap();
    let first = modal::rail_modes(&model)
        .unwrap()
        .into_iter()
        .find(|m| m.kind == ModeKind::Bending)
        .unwrap()
        .frequency_hz;
    eprintln!(
        "point mass: first frequency {first:.6} Hz (exact {exact_hz:.6} Hz, bare span {:.6} Hz)",
        (PI / l).powi(2) * (EI / RHO_A).sqrt() / (2.0 * PI)
    );
    // 40 cubic elements converge to ~1e-8; tolerance 1e-6.
    assert!(relative(first, exact_hz) < 1e-6, "{first} vs {exact_hz}");
}

#[test]
fn a_softer_half_span_segment_sags_by_virtual_work() {
    // Pinned span, EI₁ on [0, L/2), EI₂ on [L/2, L): δ(L/2) = 5 q L⁴/768 (1/EI₁ + 1/EI₂),
    // and the segment's own mass per length changes q only there:
    // δ = q₁ ∫₀^{L/2} m M₁/EI₁ + ... — here the same ρA, so the formula holds; 1e-9.
    let l: f64 = 8.0;
    let ei2 = 1.0e5;
    let c = single_span(
        "pinned",
        &["rail.segments=[{ from = 4.0, to = 8.0, bending_stiffness = 1.0e5 }]"],
    );
    let q = RHO_A * GRAVITY;
    let exact = -5.0 * q * l.powi(4) / 768.0 * (1.0 / EI + 1.0 / ei2);
    let sag = static_sag(&c, 4.0);
    eprintln!("segment: mid-span sag {sag:.6e} m (exact {exact:.6e})");
    assert!(relative(sag, exact) < 1e-9, "{sag} vs {exact}");
    // A heavier segment over the whole span: the sag scales with its ρA.
    let heavy = single_span(
        "pinned",
        &["rail.segments=[{ from = 0.0, to = 8.0, mass_per_length = 12.0 }]"],
    );
    let exact = -5.0 * 12.0 * GRAVITY * l.powi(4) / (384.0 * EI);
    assert!(relative(static_sag(&heavy, 4.0), exact) < 1e-9);
}

#[test]
fn two_unequal_spans_on_rigid_supports_follow_the_three_moment_equation() {
    // Pinned ends, a (practically) rigid middle support, spans L₁ = 8, L₂ = 11.5 under the
    // rail's weight: M_B = −q (L₁³ + L₂³) / (8 (L₁ + L₂)), and in span 1
    // w(x) = q (2 L₁ x³ − x⁴ − L₁³ x)/(24 EI) + M_B (x³ − L₁² x)/(6 L₁ EI).
    // The middle spring of 1e15 N/m gives way by R/k < 1e-12 m; tolerance 1e-8.
    // 16 elements per span put nodes at x = 2, 4, 6 m, where the exact sag is compared (the
    // Hermite FE solution is exact at the nodes).
    let c = case(&[
        "line.span_lengths=[8.0, 11.5]",
        "line.elements_per_span=16",
        "line.ends=pinned",
        "rail.beam=euler-bernoulli",
        "supports.model=explicit",
        "supports.stiffness=1e15",
        "supports.mass=0",
        "evaluation.first_span=1",
        "evaluation.last_span=2",
        "simulation.speeds_kmh=[90]",
    ]);
    assert_eq!(c.line.n_spans, 2);
    assert_eq!(c.evaluation_window(), (0.0, 19.5));
    let (l1, l2) = (8.0f64, 11.5f64);
    let q = RHO_A * GRAVITY;
    let mb = -q * (l1.powi(3) + l2.powi(3)) / (8.0 * (l1 + l2));
    for x in [2.0f64, 4.0, 6.0] {
        let exact = q * (2.0 * l1 * x.powi(3) - x.powi(4) - l1.powi(3) * x) / (24.0 * EI)
            + mb * (x.powi(3) - l1 * l1 * x) / (6.0 * l1 * EI);
        let w = static_sag(&c, x);
        eprintln!("unequal spans: w({x}) = {w:.6e} m (exact {exact:.6e})");
        assert!(relative(w, exact) < 1e-8, "x = {x}: {w} vs {exact}");
    }
}

#[test]
fn free_ends_cantilever_from_the_inner_supports() {
    // Three 8 m spans, free ends, (practically) rigid inner supports: the end spans are
    // overhangs a = L with hogging moments M_B = −q a²/2 over the supports. Closed forms:
    // tip w = q a L³/(24EI) − q a³ L/(4EI) − q a⁴/(8EI) (= −qL⁴/3EI), middle of the centre
    // span w = −5qL⁴/(384EI) + q a² L²/(16EI). Nodally exact; 1e-8 for the 1e15 N/m springs.
    let c = case(&[
        "line.n_spans=3",
        "line.ends=free",
        "rail.beam=euler-bernoulli",
        "supports.model=explicit",
        "supports.stiffness=1e15",
        "supports.mass=0",
        "evaluation.first_span=2",
        "evaluation.last_span=2",
        "simulation.speeds_kmh=[90]",
    ]);
    let (q, l, a) = (RHO_A * GRAVITY, 8.0f64, 8.0f64);
    let tip = q * a * l.powi(3) / (24.0 * EI)
        - q * a.powi(3) * l / (4.0 * EI)
        - q * a.powi(4) / (8.0 * EI);
    let mid = -5.0 * q * l.powi(4) / (384.0 * EI) + q * a * a * l * l / (16.0 * EI);
    let (w_tip, w_mid) = (static_sag(&c, 0.0), static_sag(&c, 12.0));
    eprintln!(
        "free ends: tip {w_tip:.6e} m (exact {tip:.6e}), centre {w_mid:.6e} m (exact {mid:.6e})"
    );
    assert!(relative(w_tip, tip) < 1e-8 && relative(static_sag(&c, 24.0), tip) < 1e-8);
    assert!(relative(w_mid, mid) < 1e-8);
}

#[test]
fn unequal_spans_with_equal_lengths_reproduce_the_uniform_line_bit_for_bit() {
    for l in ["8.0", "8.1"] {
        let base = [
            "line.n_spans=6",
            "evaluation.first_span=3",
            "evaluation.last_span=4",
        ];
        let uniform = case(&[&base[..], &[&format!("line.span_length={l}")]].concat());
        let spans = format!("line.span_lengths=[{}]", [l; 6].join(", "));
        let listed = case(&[&base[..], &[spans.as_str()]].concat());
        let a = simulation::run(&uniform, 120.0).unwrap();
        let b = simulation::run(&listed, 120.0).unwrap();
        assert_eq!(a.history, b.history, "L = {l}");
        assert_eq!(a.summary, b.summary, "L = {l}");
    }
}

#[test]
fn the_window_in_metres_selects_the_same_samples_as_the_spans() {
    let spans = case(&[]);
    let metres = case(&["evaluation.from_m=80.0", "evaluation.to_m=160.0"]);
    assert_eq!(metres.evaluation_window(), spans.evaluation_window());
    assert_eq!(
        (metres.evaluation.first_span, metres.evaluation.last_span),
        (11, 20)
    );
    let off = case(&["evaluation.from_m=82.5", "evaluation.to_m=150.25"]);
    assert_eq!(off.evaluation_window(), (82.5, 150.25));
    assert_eq!(
        (off.evaluation.first_span, off.evaluation.last_span),
        (11, 19)
    );
}

#[test]
fn periodic_point_masses_get_nodes_and_their_weight() {
    // Joints every 12 m from 5 m until 200 m: 17 masses; the mesh has a node at each, and the
    // supports carry the weight of rail, support masses and joints (vertical equilibrium).
    let c =
        case(&["rail.point_masses=[{ mass = 3.0, every = 12.0, offset = 5.0, until = 200.0 }]"]);
    let xs: Vec<f64> = c.rail.point_masses.iter().map(|p| p.x).collect();
    assert_eq!(xs.len(), 17);
    assert_eq!(xs[16], 197.0);
    let model = RailModel::vertical_from_case(&c).unwrap();
    for &x in &xs {
        assert_eq!(model.mesh.node_x[model.mesh.nearest_node(x)], x);
    }
    let u = statics::displacement(&model.structure, &model.structure.gravity_load).unwrap();
    let springs: f64 = model
        .mesh
        .support_nodes
        .iter()
        .zip(&c.supports)
        .map(|(&n, s)| -s.stiffness * u[model.dofs.equation(n, Dof::Vertical).unwrap()])
        .sum();
    let weight = GRAVITY * (RHO_A * 240.0 + 31.0 * c.supports[0].mass + 17.0 * 3.0);
    assert!(relative(springs, weight) < 1e-10, "{springs} vs {weight}");
}

/// Support displacements of the static equilibrium under the constant loads.
fn support_displacements(c: &Case) -> Vec<f64> {
    let model = RailModel::vertical_from_case(c).unwrap();
    let u = statics::displacement(&model.structure, &model.structure.gravity_load).unwrap();
    model
        .mesh
        .support_nodes
        .iter()
        .filter_map(|&n| model.dofs.equation(n, Dof::Vertical))
        .map(|e| u[e])
        .collect()
}

#[test]
fn levelled_supports_stand_at_their_design_height_and_carry_the_weight() {
    let features = "rail.point_masses=[{ mass = 3.0, every = 12.0, offset = 5.0 }]";
    let levelled = case(&[features, "supports.installation=levelled"]);
    let worst = support_displacements(&levelled)
        .iter()
        .fold(0.0f64, |m, w| m.max(w.abs()));
    eprintln!("levelled: largest static support displacement {worst:.2e} m");
    assert!(worst < 1e-12, "{worst}");
    // Within the spans the sag remains: at mid-span of an interior span the rail hangs below.
    assert!(static_sag(&levelled, 124.0) < -1e-4);
    // Offsets: each support at its offset, to 1e-12 m.
    let offsets: Vec<String> = (0..31)
        .map(|i| format!("{:.4}", 0.002 * ((i % 5) as f64 - 2.0)))
        .collect();
    let set = format!("supports.height_offsets=[{}]", offsets.join(", "));
    let shifted = case(&[features, "supports.installation=levelled", &set]);
    for (w, d) in support_displacements(&shifted)
        .iter()
        .zip(&shifted.installation.height_offsets)
    {
        assert!((w - d).abs() < 1e-12, "{w} vs {d}");
    }
    // Sagged: springs unloaded with the rail straight, they sag by R/k; equilibrium of the
    // whole line: Σ k (−w) = total weight.
    let sagged = case(&[features]);
    let w = support_displacements(&sagged);
    let total: f64 = w
        .iter()
        .zip(&sagged.supports)
        .map(|(w, s)| -s.stiffness * w)
        .sum();
    let weight = GRAVITY * (RHO_A * 240.0 + 31.0 * sagged.supports[0].mass + 20.0 * 3.0);
    assert!(relative(total, weight) < 1e-10, "{total} vs {weight}");
    assert!(w[15] < -1e-3, "sagged supports sag: {}", w[15]);
}

#[test]
fn raising_every_support_by_the_same_offset_lifts_the_rail_rigidly() {
    // A uniform offset d is a rigid translation: the static sag moves by d everywhere and
    // the quasi-static contact force is unchanged (1e-9 relative).
    let plain = case(&[
        "line.n_spans=6",
        "evaluation.first_span=2",
        "evaluation.last_span=5",
    ]);
    let raised = case(&[
        "line.n_spans=6",
        "evaluation.first_span=2",
        "evaluation.last_span=5",
        "supports.height_offsets=[0.003, 0.003, 0.003, 0.003, 0.003, 0.003, 0.003]",
    ]);
    for x in [0.0, 5.0, 20.0, 33.3] {
        assert!((static_sag(&raised, x) - static_sag(&plain, x) - 0.003).abs() < 1e-12);
    }
    let (a, b) = (
        Interaction::new(&plain).unwrap(),
        Interaction::new(&raised).unwrap(),
    );
    for x in [4.0, 12.0, 30.0] {
        let (fa, fb) = (
            a.static_contact_force(x).unwrap(),
            b.static_contact_force(x).unwrap(),
        );
        assert!(relative(fb, fa) < 1e-9, "{fa} {fb}");
    }
}

#[test]
fn with_random_height_offsets_the_force_at_walking_pace_is_the_static_one() {
    // σ = 2 mm seeded draw; at 1 km/h the dynamic contact force equals the quasi-static force
    // written in the test from the contact law (`util::quasi_static_force`; the offsets enter
    // through the constant loads `k d` of the supports, so through the sag w_g), tolerance
    // 0.5 % as for the plain line (measured 0.33 %), and the draw is reproducible.
    let sets = [
        "line.n_spans=3",
        "evaluation.first_span=2",
        "evaluation.last_span=2",
        "simulation.speeds_kmh=[1.0]",
        "simulation.time_step=0.005",
        "supports.height_tolerance=0.002",
        "supports.height_seed=7",
    ];
    let c = case(&sets);
    assert_eq!(case(&sets).installation, c.installation);
    let d = &c.installation.height_offsets;
    assert!(d.iter().all(|&v| v != 0.0) && d.iter().any(|&v| (v - d[0]).abs() > 1e-4));
    let reference = util::quasi_static_force(&c);
    let interaction = Interaction::new(&c).unwrap();
    let h = interaction
        .run(
            1.0 / 3.6,
            simulation::newmark_settings(&c, 1.0).unwrap(),
            c.evaluation_window(),
            f64::INFINITY,
        )
        .unwrap();
    let (mut worst, mut statics_worst): (f64, f64) = (0.0, 0.0);
    let mut checked = 0;
    for i in (0..h.time.len()).step_by(250) {
        let x = h.position[i];
        let expected = reference(x);
        worst = worst.max(relative(h.contact_force[i], expected));
        // rocs's own static path, Interaction::static_contact_force, gives the same force.
        let rocs_static = interaction.static_contact_force(x).unwrap();
        statics_worst = statics_worst.max(relative(rocs_static, expected));
        checked += 1;
    }
    eprintln!(
        "height offsets at 1 km/h: largest deviation from the static force written in the test \
         {:.3} % over {checked} points; Interaction::static_contact_force against it \
         {statics_worst:.1e}",
        100.0 * worst
    );
    assert!(checked > 60 && worst < 5e-3, "{worst}");
    assert!(statics_worst < 1e-12, "{statics_worst}");
    // The offsets do change the static force (the check is not trivial).
    let plain = util::quasi_static_force(&case(&sets[..5]));
    let change = (0..24)
        .map(|x| (reference(x as f64) - plain(x as f64)).abs())
        .fold(0.0, f64::max);
    eprintln!("height offsets: largest change of the static force {change:.2} N");
    assert!(change > 1.0, "{change}");
}

/// Complex numbers for the closed-form frequency response (kept to what the test needs).
#[derive(Clone, Copy, Debug)]
struct Cx(f64, f64);
impl Cx {
    fn add(self, o: Cx) -> Cx {
        Cx(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: Cx) -> Cx {
        Cx(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: Cx) -> Cx {
        Cx(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: Cx) -> Cx {
        let d = o.0 * o.0 + o.1 * o.1;
        Cx(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
}

/// Contact-force response `F / R` of a mass chain pressed on a base moving as `R e^{iωt}`
/// through a spring `k_c`: `(K + k_c e₁e₁ᵀ − ω² M + iω C) Z = k_c e₁ R`, `F = k_c (R − Z₁)`.
#[allow(clippy::needless_range_loop)] // the textbook elimination reads best with indices
fn chain_response(m: &[f64], k: &[f64], c: &[f64], kc: f64, omega: f64) -> Cx {
    let n = m.len();
    let mut a = vec![vec![Cx(0.0, 0.0); n + 1]; n];
    for i in 0..n {
        // spring/damper i joins mass i to i + 1 (the last to the car body)
        let z = Cx(k[i], omega * c[i]);
        a[i][i] = a[i][i].add(z);
        if i + 1 < n {
            a[i + 1][i + 1] = a[i + 1][i + 1].add(z);
            a[i][i + 1] = a[i][i + 1].sub(z);
            a[i + 1][i] = a[i + 1][i].sub(z);
        }
        a[i][i] = a[i][i].sub(Cx(omega * omega * m[i], 0.0));
    }
    a[0][0] = a[0][0].add(Cx(kc, 0.0));
    a[0][n] = Cx(kc, 0.0);
    for p in 0..n {
        for r in p + 1..n {
            let f = a[r][p].div(a[p][p]);
            for j in p..=n {
                a[r][j] = a[r][j].sub(f.mul(a[p][j]));
            }
        }
    }
    let mut z = vec![Cx(0.0, 0.0); n];
    for i in (0..n).rev() {
        let mut s = a[i][n];
        for j in i + 1..n {
            s = s.sub(a[i][j].mul(z[j]));
        }
        z[i] = s.div(a[i][i]);
    }
    Cx(kc, 0.0).mul(Cx(1.0, 0.0).sub(z[0]))
}

#[test]
fn a_harmonic_irregularity_on_a_rigid_rail_gives_the_chain_frequency_response() {
    // A very stiff rail (EI = 1e12) on rigid supports, no gravity: the surface is the
    // irregularity r(x) = a sin(2πx/λ), i.e. a base motion at ω = 2πv/λ. After the transients
    // decay (damped chain), the contact force is F₀ − |H| a sin(ωt + arg H)... measured by a
    // least-squares fit of sin/cos at ω over the last 10 s. Tolerance 0.2 % and 2 mrad
    // (Newmark's period error (ωΔt)²/12 ≈ 8e-5 at Δt = 1 ms).
    let (masses, stiffnesses, dampings) = (
        vec![10.31, 6.15, 15.3],
        vec![53415.0, 6754.0, 40687.0],
        vec![120.0, 60.0, 90.0],
    );
    let (a, lambda, v, kc, f0) = (1.0e-3, 2.5, 10.0, 50000.0, 110.0);
    let c = case(&[
        "line.n_spans=50",
        "line.elements_per_span=4",
        "rail.bending_stiffness=1e12",
        "rail.beam=euler-bernoulli",
        "simulation.gravity=false",
        "damping.alpha=0",
        "damping.beta=0",
        "evaluation.first_span=2",
        "evaluation.last_span=49",
    ]);
    let full = RailModel::vertical_from_case(&c).unwrap();
    let mut restrained: Vec<(usize, Dof)> =
        (0..full.mesh.n_nodes()).map(|n| (n, Dof::Axial)).collect();
    restrained.extend(full.mesh.support_nodes.iter().map(|&n| (n, Dof::Vertical)));
    let mesh: RailMesh = full.mesh.clone();
    let dofs = DofMap::new(mesh.n_nodes(), &restrained);
    let rail = RailModel::assemble(mesh, dofs, &c.rail, &[], c.damping, false);
    let pantograph = rocs::case::Pantograph {
        masses: masses.clone(),
        stiffnesses: stiffnesses.clone(),
        dampings: dampings.clone(),
        ..c.pantograph.clone()
    };
    let irregularity = Irregularity {
        harmonics: vec![(a, lambda, 0.0)],
        ..Irregularity::default()
    };
    let interaction = Interaction::with_collectors(
        rail,
        vec![(rocs::assembly::pantograph_structure(&pantograph), f0, 0.0)],
        kc,
        irregularity,
    )
    .unwrap();
    let h = interaction
        .run(
            v,
            simulation::newmark_settings(&c, v * 3.6).unwrap(),
            (0.0, 0.0),
            f64::INFINITY,
        )
        .unwrap();
    let omega = 2.0 * PI * v / lambda;
    // Least squares f − F₀ = p sin ωt + q cos ωt over t ≥ 30 s (whole periods).
    let (mut ss, mut sc, mut cc, mut fs, mut fc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&t, &f) in h
        .time
        .iter()
        .zip(&h.contact_force)
        .filter(|(&t, _)| t >= 30.0)
    {
        let (s, co) = ((omega * t).sin(), (omega * t).cos());
        ss += s * s;
        sc += s * co;
        cc += co * co;
        fs += (f - f0) * s;
        fc += (f - f0) * co;
    }
    let det = ss * cc - sc * sc;
    let (p, q) = ((fs * cc - fc * sc) / det, (fc * ss - fs * sc) / det);
    // F(t) = Im(H a e^{iωt}) = a (Re H sin ωt + Im H cos ωt) with the force down on the
    // panhead counted positive: the surface rising by r pushes the panhead down, f − F₀ = −k_c (r − z₁)...
    // so the measured force is −Im(H a e^{iωt}).
    let hh = chain_response(&masses, &stiffnesses, &dampings, kc, omega);
    let (p_exact, q_exact) = (-a * hh.0, -a * hh.1);
    let amplitude = (p * p + q * q).sqrt();
    let amplitude_exact = (p_exact * p_exact + q_exact * q_exact).sqrt();
    let phase_error = (q.atan2(p) - q_exact.atan2(p_exact)).abs();
    eprintln!(
        "irregularity: force amplitude {amplitude:.4} N (closed form {amplitude_exact:.4} N), phase error {phase_error:.2e} rad"
    );
    // Measured 7e-5 and 8e-6 rad at the automatic 0.5 ms step; Newmark's period error there is
    // (ωΔt)²/12 = 1.3e-5, amplified near the chain's resonance.
    assert!(relative(amplitude, amplitude_exact) < 5e-4);
    assert!(phase_error < 1e-4);
    assert!(amplitude_exact > 5.0, "the check is not trivial");
}

#[test]
fn the_mean_static_force_reference_makes_the_window_mean_equal_the_static_force() {
    // The window mean of the quasi-static force, by composite Simpson over 2 cm steps
    // (independent of rocs' Gauss rule), equals F₀ to 1e-9 relative; the standstill force at
    // x = 0 then differs from F₀. Also with the static interior deflection, whose compliance
    // and sag inside the elements enter the pre-load's formula.
    for interior in ["interpolated", "static"] {
        let c = case(&[
            "line.n_spans=12",
            "evaluation.first_span=4",
            "evaluation.last_span=9",
            "pantograph.static_force_reference=mean",
            "rail.point_masses=[{ mass = 3.0, every = 12.0, offset = 5.0 }]",
            &format!("line.interior_deflection={interior}"),
        ]);
        let interaction = Interaction::new(&c).unwrap();
        let (a, b) = c.evaluation_window();
        let n = 2400; // even
        let step = (b - a) / n as f64;
        let mut sum = 0.0;
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * interaction
                .static_contact_force(a + i as f64 * step)
                .unwrap();
        }
        let mean = sum * step / 3.0 / (b - a);
        let standstill = interaction.contact().static_force;
        eprintln!(
            "mean reference ({interior}): window mean {mean:.10} N (target 110), standstill force {standstill:.4} N"
        );
        assert!(relative(mean, 110.0) < 1e-9, "{interior}: {mean}");
        assert!((standstill - 110.0).abs() > 0.1, "{standstill}");
    }
}

#[test]
fn two_pantographs_at_walking_pace_carry_the_static_two_contact_forces_and_close_ones_obey_the_law()
{
    // Two pantographs 10 m apart at 1 km/h: each force equals the static equilibrium of the
    // rail with both contacts, solved here independently (2 × 2 system from the rail's static
    // influence coefficients and the chain's series compliance h = Σ 1/kᵢ); 0.5 %.
    let c = case(&[
        "line.n_spans=4",
        "evaluation.from_m=10.0",
        "evaluation.to_m=22.0",
        "simulation.speeds_kmh=[1.0]",
        "simulation.time_step=0.005",
        "pantograph.trailing=[{ distance = 10.0 }]",
    ]);
    let interaction = Interaction::new(&c).unwrap();
    let h = interaction
        .run(
            1.0 / 3.6,
            simulation::newmark_settings(&c, 1.0).unwrap(),
            c.evaluation_window(),
            f64::INFINITY,
        )
        .unwrap();
    assert_eq!(h.position[0], 10.0);
    assert_eq!(h.trailing[0].position[0], 0.0);
    assert_eq!(*h.position.last().unwrap(), 32.0);
    let model = RailModel::vertical_from_case(&c).unwrap();
    let solve = |load: &[f64]| statics::displacement(&model.structure, load).unwrap();
    let wg = solve(&model.structure.gravity_load);
    let influence = |at: f64, from: f64| {
        let mut load = vec![0.0; wg.len()];
        model.add_point_load(from, 1.0, &mut load);
        model.displacement_at(at, &solve(&load))
    };
    let compliance: f64 = c.pantograph.stiffnesses.iter().map(|k| 1.0 / k).sum();
    let (kc, p) = (c.contact_stiffness, 110.0);
    let starts = [10.0, 0.0];
    let w0: Vec<f64> = starts
        .iter()
        .map(|&s| model.displacement_at(s, &wg) + p * influence(s, 10.0) + p * influence(s, 0.0))
        .collect();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    // From t = 10 s: the start from rest excites a transient that takes a few seconds to
    // decay where the static force changes fastest (near the end support at x = 0).
    for i in (2000..h.time.len()).step_by(300) {
        let x = [h.position[i], h.trailing[0].position[i]];
        // f_k (1 + k_c h) + k_c Σ_l G(x_k, x_l) f_l = P (1 + k_c h) + k_c (w0_k − w_g(x_k))
        let g = |k: usize, l: usize| influence(x[k], x[l]);
        let a = [
            [1.0 + kc * compliance + kc * g(0, 0), kc * g(0, 1)],
            [kc * g(1, 0), 1.0 + kc * compliance + kc * g(1, 1)],
        ];
        let rhs: Vec<f64> = (0..2)
            .map(|k| p * (1.0 + kc * compliance) + kc * (w0[k] - model.displacement_at(x[k], &wg)))
            .collect();
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let f = [
            (rhs[0] * a[1][1] - rhs[1] * a[0][1]) / det,
            (rhs[1] * a[0][0] - rhs[0] * a[1][0]) / det,
        ];
        worst = worst
            .max(relative(h.contact_force[i], f[0]))
            .max(relative(h.trailing[0].contact_force[i], f[1]));
        checked += 1;
    }
    eprintln!("two pantographs at 1 km/h: largest deviation from the static two-contact solve {:.3} % over {checked} points", 100.0 * worst);
    assert!(checked > 30 && worst < 5e-3, "{worst}");

    let base = [
        "line.n_spans=30",
        "evaluation.first_span=14",
        "evaluation.last_span=17",
    ];
    // Close (0.4 m: their local responses overlap, the coupled contact solve): every recorded
    // force satisfies the penalty law with the recorded displacements.
    let close = case(&[&base[..], &["pantograph.trailing=[{ distance = 0.4 }]"]].concat());
    let run = simulation::run(&close, 150.0).unwrap();
    let kc = close.contact_stiffness;
    let law = |f0: f64, z: &[f64], w: &[f64], f: &[f64]| {
        z.iter()
            .zip(w)
            .zip(f)
            .map(|((z, w), f)| (f - (f0 + kc * (z - w)).max(0.0)).abs())
            .fold(0.0, f64::max)
    };
    let h = &run.history;
    let t = &h.trailing[0];
    let e1 = law(
        110.0,
        &h.panhead_displacement,
        &h.rail_displacement,
        &h.contact_force,
    );
    let e2 = law(
        110.0,
        &t.panhead_displacement,
        &t.rail_displacement,
        &t.contact_force,
    );
    eprintln!(
        "two pantographs 0.4 m apart: largest contact-law residual {:.2e} N",
        e1.max(e2)
    );
    assert!(e1.max(e2) < 1e-8, "{e1} {e2}");
}

#[test]
fn the_causal_filter_and_ddof_reach_the_statistics() {
    let base = [
        "line.n_spans=8",
        "evaluation.first_span=3",
        "evaluation.last_span=6",
    ];
    let zero = simulation::run(&case(&base), 120.0).unwrap();
    let causal = simulation::run(
        &case(&[&base[..], &["evaluation.filter=causal"]].concat()),
        120.0,
    )
    .unwrap();
    let ddof = simulation::run(
        &case(&[&base[..], &["evaluation.std_ddof=1"]].concat()),
        120.0,
    )
    .unwrap();
    let n = zero.summary.statistics.samples as f64;
    assert!(
        relative(
            ddof.summary.statistics.std,
            zero.summary.statistics.std * (n / (n - 1.0)).sqrt()
        ) < 1e-12
    );
    assert_eq!(causal.history, zero.history);
    assert_ne!(causal.filtered_force, zero.filtered_force);
    eprintln!(
        "filter at 120 km/h: σ zero-phase {:.4} N, causal {:.4} N; ddof 1: {:.4} N",
        zero.summary.statistics.std, causal.summary.statistics.std, ddof.summary.statistics.std
    );
}

fn build_error(sets: &[&str]) -> CaseError {
    let mut tree = CaseTree::reference();
    for s in sets {
        if let Err(e) = tree.set_assignment(s) {
            return e;
        }
    }
    tree.build().unwrap_err()
}

#[test]
fn bad_real_line_input_names_the_field_value_and_what_is_allowed() {
    for (sets, needle) in [
        (vec!["rail.point_masses=[{ mass = 2.0, x = 300.0 }]"], "`rail.point_masses[0].x` = 300: must be on the line, in [0, 240] m"),
        (vec!["rail.point_masses=[{ mass = -2.0, x = 3.0 }]"], "`rail.point_masses[0].mass` = -2: must be > 0"),
        (vec!["rail.point_masses=[{ mass = 2.0, every = 0.0 }]"], "`rail.point_masses[0].every` = 0: must be > 0"),
        (vec!["rail.point_masses=[{ mass = 2.0 }]"], "`rail.point_masses[0].x` = (missing)"),
        (vec!["rail.segments=[{ from = 10.0, to = 20.0 }, { from = 15.0, to = 30.0, bending_stiffness = 1e5 }]"], "`rail.segments[1].from` = 15: overlaps rail.segments[0]"),
        (vec!["rail.segments=[{ from = 10.0, to = 5.0 }]"], "`rail.segments[0].to` = 5: must be > from"),
        (vec!["line.span_lengths=[8.0, -1.0]"], "`line.span_lengths[1]` = -1: must be > 0"),
        (vec!["line.ends=loose"], "`line.ends` = \"loose\": must be one of support, pinned, clamped, free"),
        (vec!["line.interior_deflection=exact"], "`line.interior_deflection` = \"exact\": must be one of static, interpolated"),
        (vec!["rail.point_masses=[{ mas = 2.0, x = 3.0 }]"], "unknown key `rail.point_masses[0].mas`; allowed here: mass, x, every, offset, until"),
        (vec!["pantograph.static_force_reference=average"], "`pantograph.static_force_reference` = \"average\": must be one of standstill, mean"),
        (vec!["evaluation.filter=acausal"], "`evaluation.filter` = \"acausal\": must be one of zero-phase, causal"),
        (vec!["supports.height_tolerance=-0.001"], "`supports.height_tolerance` = -0.001: must be >= 0"),
        (vec!["supports.height_offsets=[0.0, 0.001]"], "`supports.height_offsets` = 2 values: must have one value per support"),
        (vec!["pantograph.trailing=[{ distance = 300.0 }]"], "`pantograph.trailing[0].distance` = 300"),
        (vec!["pantograph.trailing=[{ distance = 100.0 }]"], "must cross the whole evaluation window"),
        (vec!["pantograph.trailing=[{ distance = 1.0 }, { distance = 2.0 }, { distance = 3.0 }, { distance = 4.0 }, { distance = 5.0 }]"], "`pantograph.trailing` = 5 pantographs: at most 4"),
        (vec!["pantograph.trailing=[{ distance = 20.0 }, { distance = 10.0 }]"], "`pantograph.trailing[1].distance` = 10: must be > 20 m"),
        (vec!["evaluation.from_m=100.0"], "`evaluation.to_m` = (missing)"),
        (vec!["evaluation.from_m=100.0", "evaluation.to_m=90.0"], "`evaluation.to_m` = 90: must be > evaluation.from_m"),
        (vec!["evaluation.std_ddof=2"], "`evaluation.std_ddof` = 2: must be an integer in 0..=1"),
        (vec!["irregularity.wear_depth=0.5"], "`irregularity.wear_depth` = 0.5: must be in [0, 0.01] m"),
        (vec!["irregularity.profile=missing.csv"], "`irregularity.profile` = \"missing.csv\": cannot read"),
    ] {
        let msg = build_error(&sets).to_string();
        assert!(msg.contains(needle), "{sets:?}: `{needle}` not in {msg}");
    }
}

#[test]
fn bad_profiles_are_rejected_with_exit_status_2_and_nothing_written() {
    let dir = scratch("real_lines_bad_profile");
    for (name, text, needle) in [
        (
            "unsorted.csv",
            "x_m,height_m\n0,0\n10,0.001\n5,0\n300,0\n",
            "does not increase",
        ),
        (
            "nan.csv",
            "x_m,height_m\n0,0\n10,NaN\n300,0\n",
            "is not a finite number",
        ),
        (
            "short.csv",
            "x_m,height_m\n0,0\n100,0\n",
            "must cover the whole line",
        ),
        (
            "text.csv",
            "x_m,height_m\n0,abc\n300,0\n",
            "is not a number",
        ),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
        std::fs::write(
            dir.join("case.toml"),
            format!("[irregularity]\nprofile = \"{name}\"\n"),
        )
        .unwrap();
        let out = rocs(&["simulate", "--case", "case.toml", "--out", "res"], &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains("irregularity.profile") && stderr.contains(needle),
            "{name}: {stderr}"
        );
        assert!(!dir.join("res").exists(), "{name}: outputs written");
    }
}

/// A measured profile with a 16.8 mm wave (50 µm) on a long one: at 120 km/h and the automatic
/// 0.5 ms step the contact reads it every 16.7 mm, as a 2.1 m wave inside the 20 Hz band
/// (docs/model.md, "Contact-surface irregularity"), so the case is refused, exit 2, nothing
/// written, with the step that resolves it (0.25 ms: 8.3 mm of travel, the wave then below
/// the sampling's Nyquist limit and outside the band). At 40 km/h (5.6 mm of travel) it is
/// resolved, and so is the example's worn wire at every speed the docs claim.
#[test]
fn a_measured_profile_that_aliases_into_the_band_is_refused() {
    let dir = scratch("real_lines_aliasing_profile");
    let rows: String = (0..=120_500)
        .map(|i| {
            let x = i as f64 * 0.002;
            let h = 3e-4 * (2.0 * PI * x / 37.0).sin() + 5e-5 * (2.0 * PI * x / 0.0168).sin();
            format!("{x},{h:e}\n")
        })
        .collect();
    std::fs::write(dir.join("rippled.csv"), format!("x_m,height_m\n{rows}")).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        "[irregularity]\nprofile = \"rippled.csv\"\n",
    )
    .unwrap();
    util::refused_in(
        &dir,
        &[
            "simulate",
            "--case",
            "case.toml",
            "--speed",
            "120",
            "--out",
            "res",
        ],
        &[
            "`irregularity.profile` = a profile with",
            "at 120 km/h",
            "aliases into the band as",
            "a time step of 0.00025 s resolves it",
        ],
    );

    let build = |speed: &str, step: &str| {
        let mut t = CaseTree::from_file(&dir.join("case.toml")).unwrap();
        t.set_assignment(&format!("simulation.speeds_kmh=[{speed}]"))
            .unwrap();
        t.set_assignment(&format!("simulation.time_step={step}"))
            .unwrap();
        t.build()
    };
    assert!(build("120", "2.5e-4").is_ok());
    assert!(build("40", "\"auto\"").is_ok());
    assert!(build("120", "\"auto\"").is_err());
    // Profiles are kept parsed between builds (a study builds every job's case): a file
    // rewritten at once, with the same size, is read anew, not served from the last parse.
    let text = std::fs::read_to_string(dir.join("rippled.csv")).unwrap();
    let smooth: String = text
        .lines()
        .map(|line| match line.split_once(',') {
            Some((x, h)) if h.starts_with(|c: char| c.is_ascii_digit() || c == '-') => {
                format!("{x},{}\n", "0".repeat(h.len()))
            }
            _ => format!("{line}\n"),
        })
        .collect();
    assert_eq!(smooth.len(), text.len());
    std::fs::write(dir.join("rippled.csv"), &smooth).unwrap();
    assert!(build("120", "\"auto\"").is_ok());
    let mut worn =
        CaseTree::from_file(std::path::Path::new("examples/cases/worn_wire.toml")).unwrap();
    worn.set_assignment("simulation.speeds_kmh=[40, 60, 90, 120, 150, 200, 250]")
        .unwrap();
    assert!(worn.build().is_ok());
}

/// Each pantograph reads a measured profile on its own grid: the last one from x = 0, each
/// other one from its distance ahead of it. Here 50 µm spikes 4 mm wide sit 8 mm past every
/// support (on a 10 µm long wave). At 120 km/h and 0.5 ms the grid from 0 passes 8 mm from
/// them, and the case with one pantograph is accepted. A trailing pantograph 20.008 m behind
/// puts the leading one on a grid through the spikes' tops (20 m is 1 200 steps), and that
/// case is refused, naming the leading pantograph. 20 m behind, both grids miss.
#[test]
fn a_profile_that_aliases_on_one_pantographs_grid_only_is_refused() {
    let dir = scratch("real_lines_aliasing_grids");
    let rows: String = (0..=120_000usize)
        .map(|i| {
            let x = i as f64 * 0.002;
            let spike = if i % 4000 == 4 { 5e-5 } else { 0.0 };
            let h = spike + 1.5e-5 * (2.0 * PI * x / 37.0).sin();
            format!("{x},{h:e}\n")
        })
        .collect();
    std::fs::write(dir.join("spiked.csv"), format!("x_m,height_m\n{rows}")).unwrap();
    let case = |trailing: &str| {
        format!(
            "[simulation]\nspeeds_kmh = [120]\n[irregularity]\nprofile = \"spiked.csv\"\n\
             [pantograph]\ntrailing = [{trailing}]\n"
        )
    };
    let build = |trailing: &str| {
        std::fs::write(dir.join("case.toml"), case(trailing)).unwrap();
        CaseTree::from_file(&dir.join("case.toml")).unwrap().build()
    };
    assert!(build("").is_ok());
    assert!(build("{ distance = 20.0 }").is_ok());
    assert!(build("{ distance = 20.008 }").is_err());
    util::refused_in(
        &dir,
        &["simulate", "--case", "case.toml", "--out", "res"],
        &[
            "`irregularity.profile` = a profile with",
            "at 120 km/h for the leading pantograph",
            "aliases into the band as",
            "resolves it",
        ],
    );
}

#[test]
fn every_new_scalar_is_reachable_with_set() {
    let mut t = CaseTree::reference();
    t.set_assignment("rail.point_masses=[{ mass = 2.0, every = 12.0, offset = 5.0 }]")
        .unwrap();
    t.set_assignment("rail.point_masses[0].mass=4.5").unwrap();
    t.set_assignment("rail.point_masses[0].until=100").unwrap();
    t.set_assignment("pantograph.trailing=[{ distance = 20.0 }]")
        .unwrap();
    t.set_assignment("pantograph.trailing[0].distance=30")
        .unwrap();
    t.set_assignment("pantograph.trailing[0].static_force=100")
        .unwrap();
    t.set_assignment("irregularity.harmonics=[{ amplitude = 1e-4, wavelength = 4.0 }]")
        .unwrap();
    t.set_assignment("irregularity.harmonics[0].phase=0.5")
        .unwrap();
    t.set_assignment("supports.height_seed=3").unwrap();
    let c = t.build().unwrap();
    assert_eq!(c.rail.point_masses[0].mass, 4.5);
    assert_eq!(c.rail.point_masses.len(), 8); // 5, 17, …, 89
    assert_eq!(c.trailing[0].distance, 30.0);
    assert_eq!(c.trailing[0].static_force, 100.0);
    assert_eq!(c.irregularity.harmonics[0], (1e-4, 4.0, 0.5));
    assert!(t.set_assignment("rail.point_masses[3].mass=1").is_err());
}

#[test]
fn every_example_case_builds_and_runs_at_its_speeds() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cases");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            names.push(path);
        }
    }
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    for path in names {
        let c = CaseTree::from_file(&path).unwrap().build().unwrap();
        let runs = simulation::run_speeds(&c, &c.simulation.speeds_kmh).unwrap();
        for r in &runs {
            let s = &r.summary;
            let pantographs = s.pantographs.len().max(1);
            assert_eq!(pantographs, 1 + c.trailing.len());
            assert!(
                s.statistics.std > 0.0 && s.statistics.mean > 50.0,
                "{path:?}: {s:?}"
            );
            eprintln!(
                "{}: {} km/h: mean {:.2} N, σ {:.2} N{}",
                path.file_name().unwrap().to_string_lossy(),
                s.speed_kmh,
                s.statistics.mean,
                s.statistics.std,
                s.pantographs
                    .iter()
                    .map(|p| format!(
                        " | at {} m: mean {:.2} N, σ {:.2} N",
                        p.distance, p.statistics.mean, p.statistics.std
                    ))
                    .collect::<String>()
            );
        }
        if c.name == "chen2023" {
            // The paper's case file is the reference case.
            let reference = simulation::run(&Case::reference(), 120.0).unwrap();
            assert_eq!(runs[1].summary, reference.summary);
        }
    }
}

#[test]
fn a_study_space_can_vary_the_new_scalars() {
    let mut tree = CaseTree::reference();
    tree.set_assignment("rail.point_masses=[{ mass = 2.5, every = 12.0, offset = 5.0 }]")
        .unwrap();
    tree.set_assignment("pantograph.trailing=[{ distance = 40.0 }]")
        .unwrap();
    let space = rocs::study::space::Space::from_toml(
        r#"
[[parameter]]
path = "rail.point_masses[0].mass"
range_pct = 20
[[parameter]]
path = "pantograph.trailing[0].distance"
range_pct = 10
[[parameter]]
path = "supports.height_tolerance"
lower = 0.0
upper = 0.004
[[parameter]]
path = "irregularity.wear_depth"
lower = 0.0
upper = 5e-4
"#,
        "space.toml",
        &tree,
    )
    .unwrap();
    let c = space
        .case(&tree, &space.values(&[1.0, 0.0, 0.5, 1.0]))
        .unwrap();
    assert!((c.rail.point_masses[3].mass - 3.0).abs() < 1e-12);
    assert!((c.trailing[0].distance - 36.0).abs() < 1e-12);
    assert!(c.installation.height_offsets.iter().any(|&d| d != 0.0));
    assert!((c.irregularity.wear_depth - 5e-4).abs() < 1e-15);
}

#[test]
fn simulate_writes_per_pantograph_statistics_and_columns() {
    let dir = scratch("real_lines_two_pantographs");
    let out = rocs(
        &[
            "simulate",
            "--out",
            "res",
            "--no-plots",
            "--speed",
            "120",
            "--set",
            "line.n_spans=12",
            "--set",
            "evaluation.first_span=4",
            "--set",
            "evaluation.last_span=8",
            "--set",
            "pantograph.trailing=[{ distance = 24.0, static_force = 100.0 }]",
        ],
        &dir,
    );
    let stdout = util::ok(out);
    assert!(stdout.contains("120 (pantograph 2)"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("res/summary.json")).unwrap())
            .unwrap();
    let p = &summary["speeds"][0]["pantographs"];
    assert_eq!(p.as_array().unwrap().len(), 2);
    assert_eq!(p[1]["distance_m"], 24.0);
    assert_eq!(p[1]["standstill_force_N"], 100.0);
    assert_eq!(p[0]["std_N"], summary["speeds"][0]["std_N"]);
    let csv = std::fs::read_to_string(dir.join("res/contact_force_120.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.ends_with(
        "pantograph2_position_m,pantograph2_contact_force_raw_N,pantograph2_contact_force_filtered_N,pantograph2_rail_displacement_at_contact_m,pantograph2_panhead_displacement_m"
    ), "{header}");
    // A single pantograph's summary keeps its structure (no per-pantograph entries).
    let single = scratch("real_lines_one_pantograph");
    util::ok(rocs(
        &["simulate", "--out", "res", "--no-plots", "--speed", "120"],
        &single,
    ));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("res/summary.json")).unwrap())
            .unwrap();
    assert!(s["speeds"][0].get("pantographs").is_none());
    assert!(s["speeds"][0].get("standstill_force_N").is_none());
}

/// Two pantographs in motion, 16 m (two spans) apart on a 6-span line at 100 km/h: rocs's
/// partitioned step (rail predictor, local unit solves, condensed contacts, Newmark) against
/// the same model written here as one monolithic ODE system — rail `M ü + C u̇ + K u = F_g +
/// Σ f_k N(x_k)`, each chain `M_p z̈ + C_p ż + K_p z = (F₀ − f_k) e₁`, `f_k = max(0, F₀ +
/// k_c (z₁ − (w(x_k) − w₀_k)))` — integrated with classical Runge–Kutta (RK4) at 1e-5 s from
/// the same standstill equilibrium. The rail matrices, the point-load weights and the static
/// solve are rocs's (checked against closed forms above); the time integration, the coupling
/// of the two contacts and the moving loads are independent. Both pantographs' forces agree to
/// 0.0125 N (of 110 N; asserted < 0.02 N) at Δt = 0.1 ms, and the difference falls as Δt²
/// (Newmark's order): the two computations converge to the same solution. Extrapolated to
/// Δt → 0 (Richardson, from 0.1 and 0.2 ms) rocs's forces are RK4's to 2.7e-5 N (asserted
/// < 2e-4 N), which a 0.005 N offset of the reference exceeds 25-fold.
#[test]
fn two_pantographs_in_motion_match_a_monolithic_runge_kutta_integration() {
    two_pantographs_against_runge_kutta("interpolated", 16.0);
}

/// With `interior_deflection = "static"` the contact point deflects by the Hermite
/// interpolation plus the clamped–clamped element's deflection under the contact force and the
/// rail's weight; the monolithic system here writes it from the Euler–Bernoulli closed forms
/// `a³b³/(3 EI l³)` and `q a² b²/(24 EI)` (massless, so the penalty law is solved for `f` at
/// every evaluation).
#[test]
fn with_the_static_interior_deflection_two_pantographs_match_a_monolithic_integration() {
    two_pantographs_against_runge_kutta("static", 16.0);
}

/// Two pantographs 0.4 m apart on 1 m elements: their local unit responses overlap at every
/// step, so rocs solves the coupled complementarity problem of the two contacts
/// (`G_kl = N_kᵀ s_l`), and for 60 % of the time both contact points are in one element, 40 %
/// in adjacent ones. The monolithic RK4 system couples them through the rail's state alone.
/// Measured: 0.0283 N at Δt = 0.1 ms (asserted < 0.04 N; the error of rocs's step is larger
/// than at 16 m, and still of second order: ratio 4.00 to 0.2 ms), 6.5e-5 N extrapolated.
#[test]
fn two_pantographs_close_together_match_a_monolithic_runge_kutta_integration() {
    two_pantographs_against_runge_kutta("interpolated", 0.4);
}

/// The same with `interior_deflection = "static"`: when both contact points are in one
/// element, each one's interior deflection includes the clamped–clamped element's deflection
/// under the other's force (rocs's `RailModel::interior_cross`), so the RK4 closure solves the
/// 2 × 2 penalty problem with the Euler–Bernoulli cross-Green function written here. The cross
/// term reaches 0.089 N in the penalty law (`k_c G f`); without it the RK4 forces differ from
/// rocs's by 0.106 N at 0.1 ms (ratio 1.5 to 0.2 ms), and with it 2 % too large by 1.9e-3 N
/// extrapolated, so both assertions see it.
#[test]
fn with_the_static_interior_deflection_two_pantographs_close_together_match_a_monolithic_integration(
) {
    two_pantographs_against_runge_kutta("static", 0.4);
}

fn two_pantographs_against_runge_kutta(interior_deflection: &str, distance: f64) {
    let interior = format!("line.interior_deflection={interior_deflection}");
    let trailing = format!("pantograph.trailing=[{{ distance = {distance:?} }}]");
    let sets = [
        "line.n_spans=6",
        "line.elements_per_span=8",
        "rail.beam=euler-bernoulli",
        "evaluation.from_m=20.0",
        "evaluation.to_m=28.0",
        trailing.as_str(),
        "pantograph.static_force=110.0",
        interior.as_str(),
    ];
    let kmh = 100.0;
    let v = kmh / 3.6;
    let rocs_forces = |dt: f64| {
        let c = case(
            &[
                &sets[..],
                &[format!("simulation.time_step={dt:e}").as_str()],
            ]
            .concat(),
        );
        let interaction = Interaction::new(&c).unwrap();
        let h = interaction
            .run(
                v,
                simulation::newmark_settings(&c, kmh).unwrap(),
                c.evaluation_window(),
                f64::INFINITY,
            )
            .unwrap();
        (
            h.time.clone(),
            h.contact_force.clone(),
            h.trailing[0].contact_force.clone(),
        )
    };

    // The monolithic system, state y = (u, u̇, z₁, ż₁, z₂, ż₂) (z_k: chain k's 3 masses).
    let c = case(&sets);
    let model = RailModel::vertical_from_case(&c).unwrap();
    let s = &model.structure;
    let n = s.mass.size();
    let mass = s.mass.factorize().unwrap();
    let (f0, kc) = (c.pantograph.static_force, c.contact_stiffness);
    let starts = [distance, 0.0];
    let mut standstill_load = s.gravity_load.clone();
    for &x in &starts {
        model.add_point_load(x, f0, &mut standstill_load);
    }
    let u0 = statics::displacement(s, &standstill_load).unwrap();
    let with_interior = interior_deflection == "static";
    // Inside an element of length l, with the nodes held (the nodal displacements are the
    // exact static ones; what is missing is the element's deflection as a clamped–clamped
    // Euler–Bernoulli beam). A unit upward force at distance a from the element's left node
    // (b = l − a): fixed-end moment M_A = a b²/l² and reaction R_A = b² (3a + b)/l³ at the
    // left end, so for x ≤ a, EI w″ = M_A − R_A x with w(0) = w′(0) = 0:
    //   G(x, a) = b² x² (3 a l − (3a + b) x) / (6 EI l³),
    // and for x ≥ a the mirror image (x → l − x, a ↔ b). At x = a: a³b³/(3 EI l³). Loads in
    // other elements do not bend this one with its nodes held: the cross term is zero unless
    // both points are in the same element (as rocs assumes, `RailModel::interior_cross`).
    // The element's uniform weight q: q a² b²/(24 EI).
    let green = |x: f64, y: f64| -> f64 {
        if !with_interior {
            return 0.0;
        }
        let ((ex, xi), (ey, eta)) = (model.mesh.locate(x), model.mesh.locate(y));
        if ex != ey {
            return 0.0;
        }
        let l = model.mesh.elements[ex].length;
        let (p, a) = (xi * l, eta * l);
        let (p, a) = if p <= a { (p, a) } else { (l - p, l - a) };
        let b = l - a;
        b * b * p * p * (3.0 * a * l - (3.0 * a + b) * p) / (6.0 * EI * l.powi(3))
    };
    let sag = |x: f64| -> f64 {
        if !with_interior {
            return 0.0;
        }
        let (e, xi) = model.mesh.locate(x);
        let l = model.mesh.elements[e].length;
        let (a, b) = (xi * l, (1.0 - xi) * l);
        -RHO_A * GRAVITY * a * a * b * b / (24.0 * EI)
    };
    if with_interior {
        // The two branches satisfy Maxwell's reciprocity G(x, a) = G(a, x), the coincident
        // value is the textbook a³b³/(3 EI l³), and G(0.3, 0.7) in the first 1 m element is,
        // by hand (x = 0.3, a = 0.7, b = 0.3): 0.09·0.09·(2.1 − 2.4·0.3)/(6 EI) = 0.011178/(6 EI).
        let (x, y) = (0.3, 0.7);
        assert!((green(x, y) - green(y, x)).abs() < 1e-12 * green(x, y));
        assert!((green(x, x) - 0.3f64.powi(3) * 0.7f64.powi(3) / (3.0 * EI)).abs() < 1e-20);
        assert!((green(x, y) - 0.011178 / (6.0 * EI)).abs() < 1e-12 * green(x, y));
        assert_eq!(green(0.5, 1.5), 0.0);
    }
    // Each contact's reference: the rail at its start point in the standstill equilibrium,
    // under both pre-loads (their interior terms included).
    let w0: Vec<f64> = starts
        .iter()
        .map(|&x| {
            let cross: f64 = starts.iter().map(|&y| green(x, y) * f0).sum();
            model.displacement_at(x, &u0) + sag(x) + cross
        })
        .collect();
    let (pm, pk, pc) = (
        c.pantograph.masses.clone(),
        c.pantograph.stiffnesses.clone(),
        c.pantograph.dampings.clone(),
    );
    // The penalty laws f_k = max(0, F₀ + k_c (z₁_k − (w_k − w₀_k))), with the rail at contact
    // k, w_k = N(x_k)·u + w_q(x_k) + Σ_l G(x_k, x_l) f_l, massless inside the element; with
    // t_k = F₀ + k_c (z₁_k − N(x_k)·u − w_q(x_k) + w₀_k): f_k = max(0, t_k − k_c Σ_l G_kl f_l).
    // Solved by trying the active sets (both, either, none) and keeping the one that
    // satisfies both laws.
    let forces = |t: f64, y: &[f64]| -> [f64; 2] {
        let u = &y[..n];
        let x: [f64; 2] = std::array::from_fn(|k| starts[k] + v * t);
        let g = [
            [green(x[0], x[0]), green(x[0], x[1])],
            [green(x[1], x[0]), green(x[1], x[1])],
        ];
        let trial: [f64; 2] = std::array::from_fn(|k| {
            let z1 = y[2 * n + 6 * k];
            f0 + kc * (z1 - (model.displacement_at(x[k], u) + sag(x[k]) - w0[k]))
        });
        let law = |f: [f64; 2]| {
            (0..2).all(|k| {
                let law = (trial[k] - kc * (g[k][0] * f[0] + g[k][1] * f[1])).max(0.0);
                f[k] >= 0.0 && (f[k] - law).abs() <= 1e-9 * (1.0 + law)
            })
        };
        let (a, b, d) = (1.0 + kc * g[0][0], kc * g[0][1], 1.0 + kc * g[1][1]);
        let det = a * d - b * kc * g[1][0];
        let candidates = [
            [
                (trial[0] * d - trial[1] * b) / det,
                (trial[1] * a - trial[0] * kc * g[1][0]) / det,
            ],
            [trial[0] / a, 0.0],
            [0.0, trial[1] / d],
            [0.0, 0.0],
        ];
        *candidates
            .iter()
            .find(|&&f| law(f))
            .expect("one active set satisfies both penalty laws")
    };
    let derivative = |t: f64, y: &[f64], dy: &mut [f64]| {
        let (u, du) = y[..2 * n].split_at(n);
        let f = forces(t, y);
        // Rail: M ü = F_g + Σ f N − C u̇ − K u.
        let mut rhs = s.gravity_load.clone();
        for (x0, fk) in starts.iter().zip(f) {
            model.add_point_load(x0 + v * t, fk, &mut rhs);
        }
        let (mut cv, mut ku) = (vec![0.0; n], vec![0.0; n]);
        s.damping.mul_add_into(du, &mut cv);
        s.stiffness.mul_add_into(u, &mut ku);
        for i in 0..n {
            rhs[i] -= cv[i] + ku[i];
        }
        mass.solve_in_place(&mut rhs);
        dy[..n].copy_from_slice(du);
        dy[n..2 * n].copy_from_slice(&rhs);
        // Chains: spring/damper i between mass i and i + 1, the last to the ground.
        for (k, fk) in f.iter().enumerate() {
            let o = 2 * n + 6 * k;
            let (z, dz) = ([y[o], y[o + 2], y[o + 4]], [y[o + 1], y[o + 3], y[o + 5]]);
            let link = |i: usize| {
                let (zn, dzn) = if i < 2 {
                    (z[i + 1], dz[i + 1])
                } else {
                    (0.0, 0.0)
                };
                pk[i] * (z[i] - zn) + pc[i] * (dz[i] - dzn)
            };
            let acc = [
                (f0 - fk - link(0)) / pm[0],
                (link(0) - link(1)) / pm[1],
                (link(1) - link(2)) / pm[2],
            ];
            for i in 0..3 {
                dy[o + 2 * i] = dz[i];
                dy[o + 2 * i + 1] = acc[i];
            }
        }
    };
    let (t_newmark, f_lead, f_trail) = rocs_forces(1e-4);
    let substeps = 10;
    let h = 1e-4 / substeps as f64;
    let size = 2 * n + 12;
    let mut y = vec![0.0; size];
    y[..n].copy_from_slice(&u0);
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; size],
        vec![0.0; size],
        vec![0.0; size],
        vec![0.0; size],
        vec![0.0; size],
    );
    let mut reference = vec![forces(0.0, &y)];
    for step in 0..(t_newmark.len() - 1) * substeps {
        let t = step as f64 * h;
        derivative(t, &y, &mut k1);
        for i in 0..size {
            tmp[i] = y[i] + 0.5 * h * k1[i];
        }
        derivative(t + 0.5 * h, &tmp, &mut k2);
        for i in 0..size {
            tmp[i] = y[i] + 0.5 * h * k2[i];
        }
        derivative(t + 0.5 * h, &tmp, &mut k3);
        for i in 0..size {
            tmp[i] = y[i] + h * k3[i];
        }
        derivative(t + h, &tmp, &mut k4);
        for i in 0..size {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if (step + 1) % substeps == 0 {
            reference.push(forces(t + h, &y));
        }
    }
    assert_eq!(reference.len(), t_newmark.len());
    let difference = |lead: &[f64], trail: &[f64], every: usize| {
        lead.iter()
            .zip(trail)
            .enumerate()
            .map(|(i, (a, b))| {
                let r = reference[i * every];
                (a - r[0]).abs().max((b - r[1]).abs())
            })
            .fold(0.0, f64::max)
    };
    let fine = difference(&f_lead, &f_trail, 1);
    let (_, f_lead2, f_trail2) = rocs_forces(2e-4);
    let coarse = difference(&f_lead2, &f_trail2, 2);
    let swing = reference
        .iter()
        .map(|r| (r[0] - f0).abs().max((r[1] - f0).abs()))
        .fold(0.0, f64::max);
    // Richardson: rocs's error is ≈ C Δt², so f(0.1 ms) + (f(0.1 ms) − f(0.2 ms))/3 removes it
    // and leaves what the two models do differently (higher orders, the RK4 error).
    let extrapolated = f_lead
        .iter()
        .zip(&f_trail)
        .enumerate()
        .map(|(i, (a, b))| {
            let r = &reference[i];
            let (a2, b2) = match (f_lead2.get(i / 2), f_trail2.get(i / 2)) {
                (Some(a2), Some(b2)) if i % 2 == 0 => (*a2, *b2),
                _ => return 0.0,
            };
            let ra = a + (a - a2) / 3.0 - r[0];
            let rb = b + (b - b2) / 3.0 - r[1];
            ra.abs().max(rb.abs())
        })
        .fold(0.0, f64::max);
    // How much of the run the two contact points spend in one element, and the largest
    // interior cross term k_c G(x_k, x_l) f_l of the penalty laws there [N].
    let (mut shared, mut cross) = (0usize, 0.0_f64);
    for (i, r) in reference.iter().enumerate() {
        let x: [f64; 2] = std::array::from_fn(|k| starts[k] + v * (i as f64 * 1e-4));
        if model.mesh.locate(x[0]).0 == model.mesh.locate(x[1]).0 {
            shared += 1;
        }
        cross = cross
            .max(kc * green(x[0], x[1]) * r[1])
            .max(kc * green(x[1], x[0]) * r[0]);
    }
    eprintln!(
        "two pantographs {distance} m apart, 100 km/h, {interior_deflection}: largest force \
         difference to RK4 {fine:.3e} N at Δt = 0.1 ms, {coarse:.3e} N at 0.2 ms (ratio {:.3}), \
         Richardson-extrapolated {extrapolated:.2e} N; largest deviation from F₀ {swing:.1} N; \
         both contacts in one element at {:.1} % of the samples, largest interior cross term \
         k_c G f {cross:.3e} N",
        coarse / fine,
        100.0 * shared as f64 / reference.len() as f64
    );
    assert!(swing > 5.0, "the forces do vary ({swing} N)");
    if distance < 1.0 {
        // The close runs do exercise one element holding both contacts, and its cross term.
        assert!(
            4 * shared > reference.len(),
            "{shared} samples in one element"
        );
        assert!(!with_interior || cross > 0.01, "cross term {cross} N");
    }
    // Tolerances from the measured 0.0125 N (16 m) and 0.0283 N (0.4 m: two contacts on
    // one element double the step's error, still exactly of second order), and the
    // extrapolated 2.7e-5 and 6.5e-5 N.
    let tolerance = if distance < 1.0 { 0.04 } else { 0.02 };
    assert!(fine < tolerance, "{fine} N");
    assert!(
        extrapolated < 2e-4,
        "Richardson-extrapolated: {extrapolated} N"
    );
    assert!(
        (3.0..5.0).contains(&(coarse / fine)),
        "order: {coarse} / {fine}"
    );
}
