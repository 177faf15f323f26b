//! Assembly of the global mass, damping and stiffness matrices and the gravity load.
//!
//! Local element matrices ([`element`]) are pure; [`global`] scatters them through a DOF map.
//! The rail is one beam on spring-damper-mass supports with Rayleigh damping
//! `C = α M + β K` (the paper's Equation 5) plus any discrete support dampers. The pantograph is
//! a chain of masses, springs and dampers with its last spring on the (rigid) car body.

pub mod element;
pub mod global;

use crate::case::{
    BeamTheory, Case, Installation, InteriorDeflection, LineEnds, Pantograph, Rail,
    RayleighDamping, Support, GRAVITY,
};
use crate::linalg::{BandMatrix, LinalgError};
use crate::mesh::{Dof, DofMap, RailMesh};
use element::beam::{self, BeamSection, ElementInterior};

/// Mass, damping and stiffness matrices of a linear structure, and its gravity load.
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// Mass matrix M \[kg\].
    pub mass: BandMatrix,
    /// Damping matrix C [N s/m].
    pub damping: BandMatrix,
    /// Stiffness matrix K [N/m].
    pub stiffness: BandMatrix,
    /// Constant load vector \[N\]: gravity, and on a rail the loads of the supports'
    /// installation (pre-loads of levelled supports, height offsets `k d`).
    pub gravity_load: Vec<f64>,
    /// How `damping` is made, where it is Rayleigh damping plus dampers on single DOFs (a
    /// rail): the partitioned rail's step uses it to need one matrix product instead of two
    /// ([`crate::solver::partitioned`]). `None`: no such form is known.
    pub damping_parts: Option<DampingParts>,
}

/// `C = α M + β K + D`, `D` diagonal.
#[derive(Debug, Clone, PartialEq)]
pub struct DampingParts {
    /// Mass-proportional coefficient α \[1/s\].
    pub alpha: f64,
    /// Stiffness-proportional coefficient β \[s\].
    pub beta: f64,
    /// The non-zero diagonal entries of `D`, `(equation, value [N s/m])`, in increasing
    /// equation.
    pub dampers: Vec<(usize, f64)>,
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
    /// Per element, its static deflection with the nodes held, added to the interpolation at a
    /// point inside it (`line.interior_deflection = "static"`); empty: interpolation only.
    pub interiors: Vec<ElementInterior>,
}

/// Where a point of the rail lies in its element, and the static deflection there that the
/// nodal interpolation misses (zero at nodes, and with `interior_deflection = "interpolated"`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Interior {
    /// Element index.
    pub element: usize,
    /// Position in it, `ξ ∈ [0, 1]`.
    pub xi: f64,
    /// Deflection per unit upward force at the point [m/N].
    pub compliance: f64,
    /// Deflection under the rail's weight \[m\].
    pub sag: f64,
}

impl RailModel {
    /// Builds the rail of `case`: nodes at its supports and features, its end conditions,
    /// point masses, segments and the installation of its supports.
    ///
    /// # Errors
    /// [`LinalgError`] if the statics of a levelled installation cannot be solved (a rail whose
    /// supports do not hold it).
    pub fn from_case(case: &Case) -> Result<Self, LinalgError> {
        Self::from_case_with(case, DofMap::rail_with)
    }

    /// Builds the rail of `case` for the vertical problem: without its axial DOFs when they
    /// decouple (always for a straight rail), which removes a third of the unknowns from
    /// every time step without changing the result.
    pub fn vertical_from_case(case: &Case) -> Result<Self, LinalgError> {
        let full = Self::from_case(case)?;
        if !full.axial_decoupled() {
            return Ok(full);
        }
        Self::from_case_with(case, DofMap::rail_vertical_with)
    }

    fn from_case_with(
        case: &Case,
        dof_map: fn(&RailMesh, &[(usize, Dof)]) -> DofMap,
    ) -> Result<Self, LinalgError> {
        let rail = &case.rail;
        let features: Vec<f64> = rail
            .point_masses
            .iter()
            .map(|p| p.x)
            .chain(rail.segments.iter().flat_map(|s| [s.from, s.to]))
            .collect();
        let mesh = if features.is_empty() && case.line.is_uniform() {
            RailMesh::uniform(&case.line)
        } else {
            RailMesh::with_features(&case.line, &features)
        };
        let last = mesh.n_nodes() - 1;
        let restrained: Vec<(usize, Dof)> = match case.line.ends {
            LineEnds::Support | LineEnds::Free => vec![],
            LineEnds::Pinned => vec![(0, Dof::Vertical), (last, Dof::Vertical)],
            LineEnds::Clamped => vec![
                (0, Dof::Vertical),
                (0, Dof::Rotation),
                (last, Dof::Vertical),
                (last, Dof::Rotation),
            ],
        };
        let dofs = dof_map(&mesh, &restrained);
        let mut supports = case.supports.clone();
        if !case.line.ends.has_end_supports() {
            // No spring, damper or mass at the ends: a support of zero adds nothing.
            let none = Support {
                stiffness: 0.0,
                mass: 0.0,
                damping: 0.0,
            };
            let n = supports.len();
            supports[0] = none;
            supports[n - 1] = none;
        }
        let mut model = Self::assemble(
            mesh,
            dofs,
            rail,
            &supports,
            case.damping,
            case.simulation.gravity,
        );
        if !case.installation.is_plain() {
            model.install_supports(&supports, &case.installation)?;
        }
        if case.line.interior_deflection == InteriorDeflection::Interpolated {
            model.interiors.clear();
        }
        Ok(model)
    }

    /// Adds the loads of the supports' installation to the constant load vector: a support
    /// standing `d` above its design height pushes with `k d` on the rail; a levelled support
    /// carries a pre-load `P` such that the static displacement of its node under the constant
    /// loads is exactly `d`. `P` is computed once from the statics with the support DOFs
    /// prescribed: `P = (K u − f)` at the support rows.
    pub fn install_supports(
        &mut self,
        supports: &[Support],
        installation: &Installation,
    ) -> Result<(), LinalgError> {
        let eqs: Vec<Option<usize>> = self
            .mesh
            .support_nodes
            .iter()
            .map(|&n| self.dofs.equation(n, Dof::Vertical))
            .collect();
        let load = &mut self.structure.gravity_load;
        for ((eq, s), &d) in eqs.iter().zip(supports).zip(&installation.height_offsets) {
            if let Some(i) = *eq {
                load[i] += s.stiffness * d;
            }
        }
        if !installation.levelled {
            return Ok(());
        }
        // Prescribe w = d at the support rows of K (rows and columns replaced by the identity,
        // the known columns moved to the right-hand side), solve, and read the reactions.
        let k = &self.structure.stiffness;
        let (n, b) = (k.size(), k.bandwidth());
        let mut constrained = k.clone();
        let mut rhs = load.clone();
        let prescribed: Vec<(usize, f64)> = eqs
            .iter()
            .zip(supports)
            .zip(&installation.height_offsets)
            .filter(|((eq, s), _)| eq.is_some() && s.stiffness > 0.0)
            .map(|((eq, _), &d)| (eq.expect("filtered"), d))
            .collect();
        for &(i, d) in &prescribed {
            for j in i.saturating_sub(b)..n.min(i + b + 1) {
                rhs[j] -= k.get(j, i) * d;
            }
        }
        for &(i, d) in &prescribed {
            for j in i.saturating_sub(b)..n.min(i + b + 1) {
                let v = constrained.get(i, j);
                if v != 0.0 {
                    constrained.add(i, j, -v);
                }
            }
            constrained.add(i, i, 1.0);
            rhs[i] = d;
        }
        let mut u = rhs;
        constrained.factorize()?.solve_in_place(&mut u);
        let mut ku = vec![0.0; n];
        k.mul_add_into(&u, &mut ku);
        for &(i, _) in &prescribed {
            load[i] = ku[i];
        }
        Ok(())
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
        let shear = |k: f64| match rail.beam {
            BeamTheory::Timoshenko => k,
            BeamTheory::EulerBernoulli => f64::INFINITY,
        };
        let section = BeamSection {
            axial_stiffness: rail.axial_stiffness,
            bending_stiffness: rail.bending_stiffness,
            shear_stiffness: shear(rail.shear_stiffness),
            mass_per_length: rail.mass_per_length,
            rotary_inertia: rail.rotary_inertia,
        };
        // The section of an element: that of the segment holding its midpoint, if any.
        let section_at = |x: f64| {
            rail.segments
                .iter()
                .find(|s| s.from <= x && x < s.to)
                .map_or(section, |s| BeamSection {
                    axial_stiffness: s.axial_stiffness,
                    bending_stiffness: s.bending_stiffness,
                    shear_stiffness: shear(s.shear_stiffness),
                    mass_per_length: s.mass_per_length,
                    rotary_inertia: s.rotary_inertia,
                })
        };
        let n = dofs.n_equations();
        let b = dofs.bandwidth(&mesh.elements);
        let mut m = BandMatrix::zeros(n, b);
        let mut k = BandMatrix::zeros(n, b);
        let mut discrete_damping = BandMatrix::zeros(n, b);
        let mut gravity_load = vec![0.0; n];
        let g = if gravity { GRAVITY } else { 0.0 };
        let mut interiors = Vec::with_capacity(mesh.elements.len());
        for e in &mesh.elements {
            let eqs = dofs.beam_equations(e);
            let section = if rail.segments.is_empty() {
                section
            } else {
                section_at(0.5 * (mesh.node_x[e.nodes[0]] + mesh.node_x[e.nodes[1]]))
            };
            global::add_element(&mut k, &eqs, &beam::stiffness(&section, e.length));
            global::add_element(&mut m, &eqs, &beam::mass(&section, e.length));
            global::add_load(
                &mut gravity_load,
                &eqs,
                &beam::uniform_load(-section.mass_per_length * g, e.length),
            );
            interiors.push(ElementInterior {
                length: e.length,
                bending_stiffness: section.bending_stiffness,
                shear_stiffness: section.shear_stiffness,
                load_per_length: -section.mass_per_length * g,
            });
        }
        for p in &rail.point_masses {
            // Consistent: m N Nᵀ with the Hermite functions at x, i.e. m on the vertical DOF
            // when x is a node (the mesh puts one at every mass).
            let (e, xi) = mesh.locate(p.x);
            let el = &mesh.elements[e];
            let all = dofs.beam_equations(el);
            let eqs = [all[1], all[2], all[4], all[5]];
            let n = beam::hermite(xi, el.length);
            let local: [[f64; 4]; 4] =
                std::array::from_fn(|i| std::array::from_fn(|j| p.mass * n[i] * n[j]));
            global::add_element(&mut m, &eqs, &local);
            global::add_load(&mut gravity_load, &eqs, &n.map(|w| -p.mass * g * w));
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
        // (The dampers are 1 × 1 elements: `discrete_damping` is diagonal.)
        let dampers = (0..n)
            .map(|i| (i, discrete_damping.get(i, i)))
            .filter(|&(_, c)| c != 0.0)
            .collect();
        RailModel {
            mesh,
            dofs,
            section,
            structure: Structure {
                mass: m,
                damping: c,
                stiffness: k,
                gravity_load,
                damping_parts: Some(DampingParts {
                    alpha: damping.alpha,
                    beta: damping.beta,
                    dampers,
                }),
            },
            interiors,
        }
    }

    /// Equations and weights of the vertical displacement at `x`:
    /// `w(x) = Σ weights[i] · u[equations[i]]` (restrained DOFs have weight on `None`); the
    /// weights are the Hermite functions, or the element's exact static shape functions with
    /// `line.interior_deflection = "static"`.
    pub fn interpolation(&self, x: f64) -> ([Option<usize>; 4], [f64; 4]) {
        self.point(x).0
    }

    /// [`RailModel::interpolation`] at `x` and the [`Interior`] deflection there.
    pub fn point(&self, x: f64) -> (([Option<usize>; 4], [f64; 4]), Interior) {
        self.point_in(self.mesh.locate(x))
    }

    /// [`RailModel::point`], the element searched from `near` ([`RailMesh::locate_near`]): the
    /// same answer, faster for a point that moved by less than an element.
    pub fn point_near(&self, x: f64, near: usize) -> (([Option<usize>; 4], [f64; 4]), Interior) {
        self.point_in(self.mesh.locate_near(x, near))
    }

    fn point_in(&self, (e, xi): (usize, f64)) -> (([Option<usize>; 4], [f64; 4]), Interior) {
        let el = &self.mesh.elements[e];
        let eqs = self.dofs.beam_equations(el);
        let (weights, compliance, sag) = match self.interiors.get(e) {
            Some(i) => (i.shape(xi), i.green(xi, xi), i.sag(xi)),
            None => (beam::hermite(xi, el.length), 0.0, 0.0),
        };
        let interior = Interior {
            element: e,
            xi,
            compliance,
            sag,
        };
        (([eqs[1], eqs[2], eqs[4], eqs[5]], weights), interior)
    }

    /// Interior deflection at `a` per unit upward force at `b` [m/N]: zero unless both are in
    /// the same element (then `a.compliance` when they coincide).
    pub fn interior_cross(&self, a: &Interior, b: &Interior) -> f64 {
        match self.interiors.get(a.element) {
            Some(i) if a.element == b.element => i.green(a.xi, b.xi),
            _ => 0.0,
        }
    }

    /// Vertical displacement at `x` in a static solution `u` of the rail under its constant
    /// loads and the upward point `forces` `(x [m], force [N])`: the interpolation of `u` plus
    /// the [`Interior`] deflection \[m\].
    pub fn static_displacement_at(&self, x: f64, u: &[f64], forces: &[(f64, f64)]) -> f64 {
        let ((eqs, weights), at) = self.point(x);
        let interior: f64 = forces
            .iter()
            .map(|&(xf, f)| f * self.interior_cross(&at, &self.point(xf).1))
            .sum();
        gather(&eqs, &weights, u) + at.sag + interior
    }

    /// Vertical displacement at `x` of the displacement vector `u` \[m\].
    pub fn displacement_at(&self, x: f64, u: &[f64]) -> f64 {
        let (eqs, weights) = self.interpolation(x);
        gather(&eqs, &weights, u)
    }

    /// Adds a vertical point force `force` \[N\] (up positive) at `x` to the load vector, as
    /// consistent nodal forces.
    pub fn add_point_load(&self, x: f64, force: f64, load: &mut [f64]) {
        let (eqs, weights) = self.interpolation(x);
        scatter(&eqs, &weights, force, load);
    }
}

/// `Σ wᵢ u[eqᵢ]` over the free equations: a displacement interpolated at a point.
pub fn gather(equations: &[Option<usize>; 4], weights: &[f64; 4], u: &[f64]) -> f64 {
    gather_by(equations, weights, |i| u[i])
}

/// [`gather`] of the values `value(i)` of equation `i`, however they are stored (one lane of
/// interleaved values, a combination of columns): the same sum in the same order.
pub fn gather_by(
    equations: &[Option<usize>; 4],
    weights: &[f64; 4],
    value: impl Fn(usize) -> f64,
) -> f64 {
    equations
        .iter()
        .zip(weights)
        .filter_map(|(e, w)| e.map(|i| w * value(i)))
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
        damping_parts: None,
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

    /// `damping_parts` rebuilds the damping matrix: `α M + β K` plus the dampers, on the
    /// support nodes' vertical DOFs, each `supports.damping` (with one support overridden).
    #[test]
    fn the_damping_parts_make_the_damping_matrix() {
        let mut tree = crate::case::CaseTree::reference();
        for set in [
            "supports.damping=35",
            "supports.overrides=[{ index = 4, damping = 7.5 }]",
        ] {
            tree.set_assignment(set).unwrap();
        }
        let case = tree.build().unwrap();
        let rail = RailModel::vertical_from_case(&case).unwrap();
        let s = &rail.structure;
        let parts = s.damping_parts.as_ref().unwrap();
        assert_eq!(
            (parts.alpha, parts.beta),
            (case.damping.alpha, case.damping.beta)
        );
        let supports: Vec<usize> = rail
            .mesh
            .support_nodes
            .iter()
            .map(|&node| rail.dofs.equation(node, Dof::Vertical).unwrap())
            .collect();
        let expected: Vec<(usize, f64)> = supports
            .iter()
            .enumerate()
            .map(|(k, &i)| (i, if k == 4 { 7.5 } else { 35.0 }))
            .collect();
        assert_eq!(parts.dampers, expected);
        let n = s.mass.size();
        for i in 0..n {
            for j in i.saturating_sub(3)..=i {
                let d = parts
                    .dampers
                    .iter()
                    .find(|&&(e, _)| i == j && e == i)
                    .map_or(0.0, |&(_, c)| c);
                let rebuilt =
                    parts.alpha * s.mass.get(i, j) + parts.beta * s.stiffness.get(i, j) + d;
                let c = s.damping.get(i, j);
                assert!(
                    (c - rebuilt).abs() <= 1e-15 * c.abs().max(d),
                    "({i}, {j}): {c} {rebuilt}"
                );
            }
        }
        assert!(pantograph_structure(&case.pantograph)
            .damping_parts
            .is_none());
    }

    #[test]
    fn straight_rail_is_axially_decoupled_and_the_vertical_model_drops_the_axial_dofs() {
        let case = Case::reference();
        let full = RailModel::from_case(&case).unwrap();
        assert!(full.axial_decoupled());
        let vertical = RailModel::vertical_from_case(&case).unwrap();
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
        let model = RailModel::from_case(&case).unwrap();
        let vertical: f64 = (0..model.mesh.n_nodes())
            .filter_map(|n| model.dofs.equation(n, Dof::Vertical))
            .map(|e| model.structure.gravity_load[e])
            .sum();
        let weight = GRAVITY * (8.1 * 240.0 + 31.0 * case.supports[0].mass);
        assert!((vertical + weight).abs() < 1e-9 * weight);
    }
}
