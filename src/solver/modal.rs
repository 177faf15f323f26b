//! Natural modes: `K φ = ω² M φ` for the rail on its supports and for the pantograph.
//!
//! The rail's axial and bending blocks do not couple in a straight line (see
//! [`crate::mesh`]), so each block is solved on its own: the bending modes are the ones the
//! pantograph excites. Solved densely with faer: `O(n³)`, a fraction of a second for the
//! reference case.

use super::SolveError;
use crate::assembly::{RailModel, Structure};
use crate::case::{Case, Line};
use crate::linalg::{generalized_eigen, BandMatrix};
use crate::mesh::Dof;
use crate::mesh::{DofMap, RailMesh};

/// What a rail mode moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// Vertical bending (w, θ).
    Bending,
    /// Axial (u).
    Axial,
}

/// One natural mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Mode {
    /// Natural frequency \[Hz\].
    pub frequency_hz: f64,
    /// What it moves.
    pub kind: ModeKind,
}

fn frequencies(stiffness: &BandMatrix, mass: &BandMatrix) -> Result<Vec<f64>, SolveError> {
    let (w2, _) = generalized_eigen(stiffness, mass)?;
    Ok(w2
        .into_iter()
        .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect())
}

/// All modes of the rail on its supports, lowest first.
pub fn rail_modes(rail: &RailModel) -> Result<Vec<Mode>, SolveError> {
    let s = &rail.structure;
    let n = s.stiffness.size();
    let (n_axial, decoupled) = axial_split(rail);
    let mut modes = Vec::new();
    if decoupled {
        for (range, kind) in [
            (0..n_axial, ModeKind::Axial),
            (n_axial..n, ModeKind::Bending),
        ] {
            if range.is_empty() {
                continue;
            }
            let f = frequencies(&s.stiffness.block(range.clone()), &s.mass.block(range))?;
            modes.extend(
                f.into_iter()
                    .map(|frequency_hz| Mode { frequency_hz, kind }),
            );
        }
    } else {
        let (w2, phi) = generalized_eigen(&s.stiffness, &s.mass)?;
        for (l, v) in w2.into_iter().zip(phi) {
            let axial: f64 = v[..n_axial].iter().map(|x| x * x).sum();
            let total: f64 = v.iter().map(|x| x * x).sum();
            modes.push(Mode {
                frequency_hz: l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI),
                kind: if axial > 0.5 * total {
                    ModeKind::Axial
                } else {
                    ModeKind::Bending
                },
            });
        }
    }
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(modes)
}

/// The number of axial unknowns (numbered first), and whether they are decoupled from the
/// bending ones (no stiffness or mass term between them).
fn axial_split(rail: &RailModel) -> (usize, bool) {
    let s = &rail.structure;
    let n = s.stiffness.size();
    let n_axial = (0..rail.mesh.n_nodes())
        .filter(|&node| rail.dofs.equation(node, Dof::Axial).is_some())
        .count();
    let decoupled = (0..n_axial).all(|i| {
        (n_axial..n.min(i + s.stiffness.bandwidth() + 1))
            .all(|j| s.stiffness.get(i, j) == 0.0 && s.mass.get(i, j) == 0.0)
    });
    (n_axial, decoupled)
}

/// The number of bending modes [`rail_modes`] returns for `rail`, when it is known without the
/// eigen-solve: the number of bending unknowns when bending and axial motion are decoupled (as
/// in every rail rocs assembles); `None` when they couple (the modes are then classified by
/// their shapes, after the solve).
pub fn bending_mode_count(rail: &RailModel) -> Option<usize> {
    let (n_axial, decoupled) = axial_split(rail);
    decoupled.then(|| rail.structure.stiffness.size() - n_axial)
}

/// Pantograph natural frequencies \[Hz\]: free (no contact), and with the panhead held by the
/// contact spring against a rigid rail when `contact_stiffness` is given.
pub fn pantograph_frequencies(
    pantograph: &Structure,
    contact_stiffness: Option<f64>,
) -> Result<Vec<f64>, SolveError> {
    let mut k = pantograph.stiffness.clone();
    if let Some(kc) = contact_stiffness {
        k.add(0, 0, kc);
    }
    frequencies(&k, &pantograph.mass)
}

/// Frequencies \[Hz\] of the span-periodic rail modes: every span moving alike (Bloch wave number
/// zero), computed on one span with its support, the right end tied to the left.
///
/// A pantograph passing a support every `L/v` seconds is a load periodic in space with the span,
/// so it drives exactly these modes; it is in resonance with one of frequency `f` when a
/// harmonic `k·v/L` of the span-passing frequency equals `f`, i.e. at `v = f L / k`.
pub fn span_periodic_frequencies(case: &Case) -> Result<Vec<f64>, SolveError> {
    let line = Line {
        n_spans: 1,
        ..case.line.clone()
    };
    let mesh = RailMesh::uniform(&line);
    let dofs = DofMap::periodic_vertical(mesh.n_nodes());
    let support = case.supports[case.supports.len() / 2];
    let cell = RailModel::assemble(mesh, dofs, &case.rail, &[support], case.damping, false);
    frequencies(&cell.structure.stiffness, &cell.structure.mass)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_rail_on_springs_has_the_bounce_frequency_as_its_periodic_mode() {
        // A very stiff rail moves as a rigid body on one spring per span: f = √(k/(ρA L + m))/2π,
        // up to the rail's residual flexibility, of relative order (f / f_bending)² ≈ 1e-6.
        let mut tree = crate::case::CaseTree::reference();
        tree.set_assignment("rail.bending_stiffness=1e12").unwrap();
        tree.set_assignment("rail.shear_stiffness=1e14").unwrap();
        // 1 m elements: shorter ones make this stiff a rail too ill-conditioned for 1e-5.
        tree.set_assignment("line.elements_per_span=8").unwrap();
        let case = tree.build().unwrap();
        let f = span_periodic_frequencies(&case).unwrap()[0];
        let s = case.supports[0];
        let exact = (s.stiffness / (8.1 * 8.0 + s.mass)).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((f - exact).abs() < 1e-5 * exact, "{f} vs {exact}");
    }

    #[test]
    fn periodic_modes_bound_the_first_band_of_the_whole_line() {
        // The band of a long periodic line contains its span-periodic frequency.
        let case = Case::reference();
        let f0 = span_periodic_frequencies(&case).unwrap()[0];
        let bending: Vec<f64> = rail_modes(&RailModel::from_case(&case).unwrap())
            .unwrap()
            .into_iter()
            .filter(|m| m.kind == ModeKind::Bending)
            .map(|m| m.frequency_hz)
            .collect();
        assert!(
            f0 >= bending[0] && f0 <= bending[case.line.n_spans] * 1.01,
            "{f0} {:?}",
            &bending[..31]
        );
    }

    /// The count known before the solve is the count the solve returns (602 on the reference
    /// line: 30 spans × 10 elements, two bending unknowns at each of its 301 nodes).
    #[test]
    fn bending_mode_count_before_the_solve_is_the_solves() {
        for spans in [30, 22, 3] {
            let mut tree = crate::case::CaseTree::reference();
            tree.set_assignment(&format!("line.n_spans={spans}"))
                .unwrap();
            tree.set_assignment("evaluation.first_span=1").unwrap();
            tree.set_assignment("evaluation.last_span=2").unwrap();
            let case = tree.build().unwrap();
            let rail = RailModel::from_case(&case).unwrap();
            let bending = rail_modes(&rail)
                .unwrap()
                .iter()
                .filter(|m| m.kind == ModeKind::Bending)
                .count();
            assert_eq!(bending_mode_count(&rail), Some(bending), "{spans} spans");
            if spans == 30 {
                assert_eq!(bending, 602);
            }
        }
    }
}
