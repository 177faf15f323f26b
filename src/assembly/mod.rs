//! Assembly of the global mass, damping and stiffness matrices and the gravity load.
//!
//! Local element matrices ([`element`]) are pure; [`global`] scatters them through a DOF map.
//! The rail is one beam on spring-damper-mass supports with Rayleigh damping
//! `C = α M + β K` (the paper's Equation 5) plus any discrete support dampers. The pantograph is
//! a chain of masses, springs and dampers with its last spring on the (rigid) car body.

pub mod element;
pub mod global;

use crate::case::{BeamTheory, Case, Pantograph, Rail, RayleighDamping, Support, GRAVITY};
use crate::linalg::BandMatrix;
use crate::mesh::{Dof, DofMap, RailMesh};
use element::beam::{self, BeamSection};

/// Mass, damping and stiffness matrices of a linear structure, and its gravity load.
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// Mass matrix M [kg].
    pub mass: BandMatrix,
    /// Damping matrix C [N s/m].
    pub damping: BandMatrix,
    /// Stiffness matrix K [N/m].
    pub stiffness: BandMatrix,
    /// Gravity load vector [N].
    pub gravity_load: Vec<f64>,
}

/// The rail model: mesh, DOF map and assembled structure.
#[derive(Debug, Clone, PartialEq)]
pub struct RailModel {
    /// The mesh.
    pub mesh: RailMesh,
    /// Its DOF numbering.
    pub dofs: DofMap,
    /// Cross-section data of the elements.
    pub section: BeamSection,
    /// The matrices.
    pub structure: Structure,
}

impl RailModel {
    /// Builds the rail of `case` on a uniform mesh.
    pub fn from_case(case: &Case) -> Self {
        let mesh = RailMesh::uniform(&case.line);
        let dofs = DofMap::rail(&mesh);
        Self::assemble(
            mesh,
            dofs,
            &case.rail,
            &case.supports,
            case.damping,
            case.simulation.gravity,
        )
    }

    /// Builds the rail of `case` for the vertical problem: without its axial DOFs when they
    /// decouple (always for a straight rail), which removes a third of the unknowns from
    /// every time step without changing the result.
    pub fn vertical_from_case(case: &Case) -> Self {
        let full = Self::from_case(case);
        if !full.axial_decoupled() {
            return full;
        }
        let dofs = DofMap::rail_vertical(&full.mesh);
        Self::assemble(
            full.mesh,
            dofs,
            &case.rail,
            &case.supports,
            case.damping,
            case.simulation.gravity,
        )
    }

    /// Whether the axial DOFs neither couple to the others in `M`, `C`, `K` nor carry load.
    pub fn axial_decoupled(&self) -> bool {
        let n = self.dofs.n_equations();
        let mut axial = vec![false; n];
        for node in 0..self.mesh.n_nodes() {
            if let Some(i) = self.dofs.equation(node, Dof::Axial) {
                axial[i] = true;
            }
        }
        let s = &self.structure;
        let b = s.stiffness.bandwidth();
        (0..n).filter(|&i| axial[i]).all(|i| {
            s.gravity_load[i] == 0.0
                && (i.saturating_sub(b)..n.min(i + b + 1))
                    .filter(|&j| !axial[j])
                    .all(|j| {
                        [&s.stiffness, &s.mass, &s.damping]
                            .iter()
                            .all(|m| m.get(i, j) == 0.0)
                    })
        })
    }

    /// Assembles a rail on any mesh and DOF map (e.g. with restrained supports, for tests).
    /// `supports[i]` acts on the vertical DOF of `mesh.support_nodes[i]`.
    pub fn assemble(
        mesh: RailMesh,
        dofs: DofMap,
        rail: &Rail,
        supports: &[Support],
        damping: RayleighDamping,
        gravity: bool,
    ) -> Self {
        let section = BeamSection {
            axial_stiffness: rail.axial_stiffness,
            bending_stiffness: rail.bending_stiffness,
            shear_stiffness: match rail.beam {
                BeamTheory::Timoshenko => rail.shear_stiffness,
                BeamTheory::EulerBernoulli => f64::INFINITY,
            },
            mass_per_length: rail.mass_per_length,
            rotary_inertia: rail.rotary_inertia,
        };
        let n = dofs.n_equations();
        let b = dofs.bandwidth(&mesh.elements);
        let mut m = BandMatrix::zeros(n, b);
        let mut k = BandMatrix::zeros(n, b);
        let mut discrete_damping = BandMatrix::zeros(n, b);
        let mut gravity_load = vec![0.0; n];
        let g = if gravity { GRAVITY } else { 0.0 };
        for e in &mesh.elements {
            let eqs = dofs.beam_equations(e);
            global::add_element(&mut k, &eqs, &beam::stiffness(&section, e.length));
            global::add_element(&mut m, &eqs, &beam::mass(&section, e.length));
            global::add_load(
                &mut gravity_load,
                &eqs,
                &beam::uniform_load(-section.mass_per_length * g, e.length),
            );
        }
        for (support, &node) in supports.iter().zip(&mesh.support_nodes) {
            // A grounded spring-damper + lumped mass on the vertical DOF.
            let eq = [dofs.equation(node, Dof::Vertical)];
            global::add_element(&mut k, &eq, &[[support.stiffness]]);
            global::add_element(&mut m, &eq, &[[support.mass]]);
            global::add_element(&mut discrete_damping, &eq, &[[support.damping]]);
            global::add_load(&mut gravity_load, &eq, &[-support.mass * g]);
        }
        let rayleigh = m.linear_combination(damping.alpha, &k, damping.beta);
        let c = rayleigh.linear_combination(1.0, &discrete_damping, 1.0);
        RailModel {
            mesh,
            dofs,
            section,
            structure: Structure {
                mass: m,
                damping: c,
                stiffness: k,
                gravity_load,
            },
        }
    }

    /// Equations and Hermite weights of the vertical displacement at `x`:
    /// `w(x) = Σ weights[i] · u[equations[i]]` (restrained DOFs have weight on `None`).
    pub fn interpolation(&self, x: f64) -> ([Option<usize>; 4], [f64; 4]) {
        let (e, xi) = self.mesh.locate(x);
        let el = &self.mesh.elements[e];
        let eqs = self.dofs.beam_equations(el);
        (
            [eqs[1], eqs[2], eqs[4], eqs[5]],
            beam::hermite(xi, el.length),
        )
    }

    /// Vertical displacement at `x` of the displacement vector `u` [m].
    pub fn displacement_at(&self, x: f64, u: &[f64]) -> f64 {
        let (eqs, weights) = self.interpolation(x);
        gather(&eqs, &weights, u)
    }

    /// Adds a vertical point force `force` [N] (up positive) at `x` to the load vector, as
    /// consistent nodal forces.
    pub fn add_point_load(&self, x: f64, force: f64, load: &mut [f64]) {
        let (eqs, weights) = self.interpolation(x);
        scatter(&eqs, &weights, force, load);
    }
}

/// `Σ wᵢ u[eqᵢ]` over the free equations: a displacement interpolated at a point.
pub fn gather(equations: &[Option<usize>; 4], weights: &[f64; 4], u: &[f64]) -> f64 {
    equations
        .iter()
        .zip(weights)
        .filter_map(|(e, w)| e.map(|i| w * u[i]))
        .sum()
}

/// `out[eqᵢ] += wᵢ · value`: a point force distributed onto the nodes.
pub fn scatter(equations: &[Option<usize>; 4], weights: &[f64; 4], value: f64, out: &mut [f64]) {
    for (e, w) in equations.iter().zip(weights) {
        if let Some(i) = *e {
            out[i] += w * value;
        }
    }
}

/// Assembles the pantograph chain: DOF `i` is mass `i` (0 the panhead), spring/damper `i`
/// joins mass `i` to mass `i + 1`, the last to the car body.
pub fn pantograph_structure(p: &Pantograph) -> Structure {
    use element::spring::two_node;
    let n = p.masses.len();
    let mut m = BandMatrix::zeros(n, 1);
    let mut c = BandMatrix::zeros(n, 1);
    let mut k = BandMatrix::zeros(n, 1);
    for i in 0..n {
        global::add_element(&mut m, &[Some(i)], &[[p.masses[i]]]);
        let eqs = [Some(i), (i + 1 < n).then_some(i + 1)];
        global::add_element(&mut k, &eqs, &two_node(p.stiffnesses[i]));
        global::add_element(&mut c, &eqs, &two_node(p.dampings[i]));
    }
    Structure {
        mass: m,
        damping: c,
        stiffness: k,
        gravity_load: vec![0.0; n],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pantograph_chain_matrices_match_the_reference_case() {
        let s = pantograph_structure(&Case::reference().pantograph);
        // K_p = [k1, −k1, 0; −k1, k1+k2, −k2; 0, −k2, k2+k3] (reference-case.md §5)
        assert_eq!(s.stiffness.get(0, 0), 53415.0);
        assert_eq!(s.stiffness.get(1, 0), -53415.0);
        assert_eq!(s.stiffness.get(1, 1), 53415.0 + 6754.0);
        assert_eq!(s.stiffness.get(2, 2), 6754.0 + 40687.0);
        assert_eq!(s.stiffness.get(2, 0), 0.0);
        assert_eq!(s.damping.get(2, 2), 0.2 + 1.14);
    }

    #[test]
    fn straight_rail_is_axially_decoupled_and_the_vertical_model_drops_the_axial_dofs() {
        let case = Case::reference();
        let full = RailModel::from_case(&case);
        assert!(full.axial_decoupled());
        let vertical = RailModel::vertical_from_case(&case);
        assert_eq!(vertical.dofs.n_equations(), 2 * full.mesh.n_nodes());
        // Same vertical static response with and without the axial block.
        let u_full =
            crate::solver::statics::displacement(&full.structure, &full.structure.gravity_load)
                .unwrap();
        let u_vert = crate::solver::statics::displacement(
            &vertical.structure,
            &vertical.structure.gravity_load,
        )
        .unwrap();
        for x in [0.0, 3.3, 100.0, 240.0] {
            let (a, b) = (
                full.displacement_at(x, &u_full),
                vertical.displacement_at(x, &u_vert),
            );
            assert!((a - b).abs() < 1e-12 * a.abs(), "{a} {b}");
        }
    }

    #[test]
    fn gravity_load_is_the_total_weight() {
        let case = Case::reference();
        let model = RailModel::from_case(&case);
        let vertical: f64 = (0..model.mesh.n_nodes())
            .filter_map(|n| model.dofs.equation(n, Dof::Vertical))
            .map(|e| model.structure.gravity_load[e])
            .sum();
        let weight = GRAVITY * (8.1 * 240.0 + 31.0 * case.supports[0].mass);
        assert!((vertical + weight).abs() < 1e-9 * weight);
    }
}
