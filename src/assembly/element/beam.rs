//! Two-node planar beam element, DOFs `(u₁, w₁, θ₁, u₂, w₂, θ₂)`.
//!
//! Stiffness: axial `EA/l` and the Timoshenko bending block of the paper's Equation (1) in the
//! vertical plane (Przemieniecki 1968, §5.6):
//! `EI/((1+φ) l³) · [12, 6l, −12, 6l; 6l, (4+φ)l², −6l, (2−φ)l²; …]`, `φ = 12 EI/(κGA l²)`,
//! exact for a shear-flexible beam loaded at its nodes; `φ = 0` is Euler–Bernoulli.
//! Mass: consistent, linear for `u`, cubic Hermite for `(w, θ)` (reference-case.md §2), plus the
//! optional rotary-inertia matrix `ρI/(30 l) · [36, 3l, −36, 3l; …]` of the Hermite slopes.

/// Cross-section data of a beam element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Axial rigidity EA \[N\].
    pub axial_stiffness: f64,
    /// Bending rigidity EI [N m²].
    pub bending_stiffness: f64,
    /// Shear rigidity κGA \[N\]; `f64::INFINITY` for an Euler–Bernoulli beam.
    pub shear_stiffness: f64,
    /// Mass per length ρA [kg/m].
    pub mass_per_length: f64,
    /// Rotary inertia per length ρI [kg m].
    pub rotary_inertia: f64,
}

/// A 6 × 6 element matrix in the local DOF order.
pub type Matrix6 = [[f64; 6]; 6];

const BENDING: [usize; 4] = [1, 2, 4, 5];
const AXIAL: [usize; 2] = [0, 3];

fn with_blocks(axial: [[f64; 2]; 2], bending: [[f64; 4]; 4]) -> Matrix6 {
    let mut m = [[0.0; 6]; 6];
    for (a, &i) in AXIAL.iter().enumerate() {
        for (b, &j) in AXIAL.iter().enumerate() {
            m[i][j] = axial[a][b];
        }
    }
    for (a, &i) in BENDING.iter().enumerate() {
        for (b, &j) in BENDING.iter().enumerate() {
            m[i][j] = bending[a][b];
        }
    }
    m
}

/// Shear parameter `φ = 12 EI / (κGA l²)`.
pub fn shear_parameter(section: &BeamSection, length: f64) -> f64 {
    shear_parameter_of(section.bending_stiffness, section.shear_stiffness, length)
}

/// Element stiffness matrix.
pub fn stiffness(section: &BeamSection, l: f64) -> Matrix6 {
    let ea = section.axial_stiffness / l;
    let phi = shear_parameter(section, l);
    let c = section.bending_stiffness / ((1.0 + phi) * l.powi(3));
    let l2 = l * l;
    with_blocks(
        [[ea, -ea], [-ea, ea]],
        [
            [12.0 * c, 6.0 * l * c, -12.0 * c, 6.0 * l * c],
            [
                6.0 * l * c,
                (4.0 + phi) * l2 * c,
                -6.0 * l * c,
                (2.0 - phi) * l2 * c,
            ],
            [-12.0 * c, -6.0 * l * c, 12.0 * c, -6.0 * l * c],
            [
                6.0 * l * c,
                (2.0 - phi) * l2 * c,
                -6.0 * l * c,
                (4.0 + phi) * l2 * c,
            ],
        ],
    )
}

/// Element consistent mass matrix.
pub fn mass(section: &BeamSection, l: f64) -> Matrix6 {
    let a = section.mass_per_length * l / 6.0;
    let t = section.mass_per_length * l / 420.0;
    let r = section.rotary_inertia / (30.0 * l);
    let l2 = l * l;
    let translation = [
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l2, 13.0 * l, -3.0 * l2],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l2, -22.0 * l, 4.0 * l2],
    ];
    let rotation = [
        [36.0, 3.0 * l, -36.0, 3.0 * l],
        [3.0 * l, 4.0 * l2, -3.0 * l, -l2],
        [-36.0, -3.0 * l, 36.0, -3.0 * l],
        [3.0 * l, -l2, -3.0 * l, 4.0 * l2],
    ];
    let mut bending = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            bending[i][j] = t * translation[i][j] + r * rotation[i][j];
        }
    }
    with_blocks([[2.0 * a, a], [a, 2.0 * a]], bending)
}

/// Cubic Hermite shape functions for `w` at `ξ = s/l ∈ [0, 1]`, for `(w₁, θ₁, w₂, θ₂)`.
///
/// They interpolate the vertical displacement at the moving contact point and distribute the
/// contact force consistently onto the nodes (the same vector does both, so the coupling is
/// symmetric).
pub fn hermite(xi: f64, l: f64) -> [f64; 4] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (xi - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (x3 - x2),
    ]
}

/// The exact static deflection inside an element: its shape functions under end displacements
/// ([`ElementInterior::shape`]) and its deflection with both nodes held (a clamped–clamped
/// Timoshenko beam of the element's section) under a point force and under its uniform load.
///
/// Why: the element matrices are the exact static ones, so the nodal displacements under any
/// load are exact, and the exact deflection at a point inside the element is the exact
/// interpolation of its nodes plus this clamped–clamped deflection (superposition). Using both
/// at the contact point makes the rail's static compliance and sag there exact whatever the
/// mesh (docs/model.md, "Inside an element"); the interior's own inertia is not included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementInterior {
    /// Element length \[m\].
    pub length: f64,
    /// EI [N m²].
    pub bending_stiffness: f64,
    /// κGA \[N\]; `f64::INFINITY` for Euler–Bernoulli.
    pub shear_stiffness: f64,
    /// Uniform load on the element, up positive [N/m] (its weight: `−ρA g`).
    pub load_per_length: f64,
}

impl ElementInterior {
    /// Deflection at `ξ = s/l` per unit upward force at `η` [m/N]; symmetric in `(ξ, η)`.
    ///
    /// For `ξ ≤ η`, `φ = 12 EI/(κGA l²)`:
    /// `G = l ξ (1−η)/κGA + l³ ξ (1−η) Q / (12 EI (1+φ))` with
    /// `Q = 4η²ξ² − 6η²ξ − 2ηξ² + 6ηξ − 2ξ² + φ (η + 3ηξ − 2η² − 2ξ²)`, from the Timoshenko
    /// equations `EI θ″ + κGA (w′ − θ) = 0`, `(κGA (w′ − θ))′ = −q` with `w = θ = 0` at both ends
    /// (derived symbolically; checked against closed forms in `tests/real_lines.rs`). At
    /// `ξ = η`, with `p = ξ(1−ξ)`: `l p/κGA + l³ p² (4p + φ) / (12 EI (1+φ))`; for
    /// Euler–Bernoulli at mid-element `l³/(192 EI)`.
    pub fn green(&self, xi: f64, eta: f64) -> f64 {
        let (x, e) = (xi.min(eta), xi.max(eta));
        let (l, ei) = (self.length, self.bending_stiffness);
        let phi = shear_parameter_of(ei, self.shear_stiffness, l);
        let q = 4.0 * e * e * x * x - 6.0 * e * e * x - 2.0 * e * x * x + 6.0 * e * x - 2.0 * x * x
            + phi * (e + 3.0 * e * x - 2.0 * e * e - 2.0 * x * x);
        let a = x * (1.0 - e);
        l * a / self.shear_stiffness + l.powi(3) * a * q / (12.0 * ei * (1.0 + phi))
    }

    /// The element's exact static shape functions for `w` at `ξ`, for `(w₁, θ₁, w₂, θ₂)`: the
    /// Timoshenko beam's deflection under end displacements alone (interdependent
    /// interpolation, e.g. Reddy 1997), `N₁ = (1 − 3ξ² + 2ξ³ + φ(1 − ξ))/(1+φ)`,
    /// `N₂ = l (ξ − 2ξ² + ξ³ + φ(ξ − ξ²)/2)/(1+φ)`, `N₃ = (3ξ² − 2ξ³ + φξ)/(1+φ)`,
    /// `N₄ = l (ξ³ − ξ² − φ(ξ − ξ²)/2)/(1+φ)`; [`hermite`] when `φ = 0`.
    pub fn shape(&self, xi: f64) -> [f64; 4] {
        let l = self.length;
        let phi = shear_parameter_of(self.bending_stiffness, self.shear_stiffness, l);
        let (x2, x3, d) = (xi * xi, xi * xi * xi, 1.0 + phi);
        let half = 0.5 * phi * (xi - x2);
        [
            (1.0 - 3.0 * x2 + 2.0 * x3 + phi * (1.0 - xi)) / d,
            l * (xi - 2.0 * x2 + x3 + half) / d,
            (3.0 * x2 - 2.0 * x3 + phi * xi) / d,
            l * (x3 - x2 - half) / d,
        ]
    }

    /// Deflection at `ξ` under the element's uniform load \[m\]:
    /// `q l² p/(2 κGA) + q l⁴ p²/(24 EI)`, `p = ξ(1−ξ)`.
    pub fn sag(&self, xi: f64) -> f64 {
        let (l, q) = (self.length, self.load_per_length);
        let p = xi * (1.0 - xi);
        q * l * l * p / (2.0 * self.shear_stiffness)
            + q * l.powi(4) * p * p / (24.0 * self.bending_stiffness)
    }
}

/// `φ = 12 EI/(κGA l²)` (0 for Euler–Bernoulli).
fn shear_parameter_of(bending_stiffness: f64, shear_stiffness: f64, length: f64) -> f64 {
    12.0 * bending_stiffness / (shear_stiffness * length * length)
}

/// Consistent nodal load of a uniform vertical load `q` [N/m] (positive up), local order.
pub fn uniform_load(q: f64, l: f64) -> [f64; 6] {
    [
        0.0,
        q * l / 2.0,
        q * l * l / 12.0,
        0.0,
        q * l / 2.0,
        -q * l * l / 12.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn section(kga: f64) -> BeamSection {
        BeamSection {
            axial_stiffness: 2.1e8,
            bending_stiffness: 2.1e5,
            shear_stiffness: kga,
            mass_per_length: 8.1,
            rotary_inertia: 0.01,
        }
    }

    fn apply(m: &Matrix6, v: &[f64; 6]) -> [f64; 6] {
        let mut out = [0.0; 6];
        for i in 0..6 {
            out[i] = (0..6).map(|j| m[i][j] * v[j]).sum();
        }
        out
    }

    proptest! {
        #[test]
        fn stiffness_is_symmetric_with_rigid_body_modes_in_its_null_space(
            l in 0.05f64..5.0, kga in 1e5f64..1e10,
        ) {
            let k = stiffness(&section(kga), l);
            let scale = k.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
            for i in 0..6 { for j in 0..6 {
                prop_assert!((k[i][j] - k[j][i]).abs() <= 1e-12 * scale);
            }}
            // translation in u, translation in w, rigid rotation (w = x θ, θ = const)
            for mode in [[1.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0, l, 1.0]] {
                for f in apply(&k, &mode) {
                    prop_assert!(f.abs() <= 1e-9 * scale);
                }
            }
        }

        #[test]
        fn hermite_functions_reproduce_rigid_motions(xi in 0.0f64..=1.0, l in 0.1f64..5.0) {
            let n = hermite(xi, l);
            // translation w = 1 and rotation w = x (θ = 1)
            prop_assert!((n[0] + n[2] - 1.0).abs() < 1e-12);
            prop_assert!((n[1] + n[3] + l * n[2] - xi * l).abs() < 1e-12);
        }
    }

    #[test]
    fn mass_matrix_carries_the_element_mass() {
        let s = section(3.9e7);
        let m = mass(&s, 2.0);
        let rigid = [1.0, 1.0, 0.0, 1.0, 1.0, 0.0];
        let total: f64 = apply(&m, &[0.0, 1.0, 0.0, 0.0, 1.0, 0.0]).iter().sum();
        assert!((total - 8.1 * 2.0).abs() < 1e-12);
        let axial: f64 = apply(&m, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]).iter().sum();
        assert!((axial - 8.1 * 2.0).abs() < 1e-12);
        let _ = rigid;
    }

    #[test]
    fn cantilever_tip_deflection_includes_shear() {
        // One element, clamped at node 1, tip load P: w = P l³/(3EI) + P l/κGA.
        let s = section(3.9e7);
        let l = 1.5;
        let k = stiffness(&s, l);
        // Reduced 2×2 system on (w₂, θ₂).
        let (a, b, c) = (k[4][4], k[4][5], k[5][5]);
        let p = 1000.0;
        let w = p * c / (a * c - b * b);
        let exact = p * l.powi(3) / (3.0 * 2.1e5) + p * l / 3.9e7;
        assert!((w - exact).abs() / exact < 1e-12, "{w} vs {exact}");
    }

    fn interior(kga: f64, l: f64) -> ElementInterior {
        ElementInterior {
            length: l,
            bending_stiffness: 2.1e5,
            shear_stiffness: kga,
            load_per_length: -8.1 * 9.81,
        }
    }

    #[test]
    fn interior_deflection_is_the_clamped_clamped_beam_of_the_textbooks() {
        let (l, ei, kga) = (1.6, 2.1e5, 3.9e7);
        let q = -8.1 * 9.81;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs();
        // Central point force: P l³/(192 EI) + P l/(4 κGA); uniform load at mid-element:
        // q l⁴/(384 EI) + q l²/(8 κGA) (Timoshenko's clamped–clamped beam).
        let t = interior(kga, l);
        assert!(close(
            t.green(0.5, 0.5),
            l.powi(3) / (192.0 * ei) + l / (4.0 * kga)
        ));
        assert!(close(
            t.sag(0.5),
            q * l.powi(4) / (384.0 * ei) + q * l * l / (8.0 * kga)
        ));
        // Euler–Bernoulli, force at a = ηl, deflection at x = ξl ≤ a (b = l − a):
        // w = P b² x² (3 a l − 3 a x − b x) / (6 EI l³); and zero at the held nodes.
        let e = interior(f64::INFINITY, l);
        for (xi, eta) in [(0.1, 0.7), (0.3, 0.3), (0.45, 0.9), (0.2, 0.25)] {
            let (x, a, b) = (xi * l, eta * l, (1.0 - eta) * l);
            let exact =
                b * b * x * x * (3.0 * a * l - 3.0 * a * x - b * x) / (6.0 * ei * l.powi(3));
            assert!(close(e.green(xi, eta), exact), "{xi} {eta}");
            assert!(close(e.green(eta, xi), exact), "symmetric");
            assert!(close(t.green(xi, eta), t.green(eta, xi)), "symmetric");
        }
        for v in [t.green(0.0, 0.4), t.green(1.0, 0.4), t.sag(0.0), t.sag(1.0)] {
            assert!(v.abs() < 1e-18, "{v}");
        }
    }

    #[test]
    fn exact_shape_functions_move_rigidly_and_are_hermite_without_shear() {
        let (l, t, e) = (1.6, interior(3.9e7, 1.6), interior(f64::INFINITY, 1.6));
        for xi in [0.0, 0.13, 0.5, 0.77, 1.0] {
            let n = t.shape(xi);
            assert!((n[0] + n[2] - 1.0).abs() < 1e-15);
            assert!((n[1] + n[3] + l * n[2] - xi * l).abs() < 1e-15);
            let (h, b) = (hermite(xi, l), e.shape(xi));
            assert!((0..4).all(|i| (h[i] - b[i]).abs() < 1e-15), "{h:?} {b:?}");
        }
    }
}
