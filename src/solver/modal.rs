//! Natural modes: `K φ = ω² M φ` for the rail on its supports and for the pantograph.
//!
//! The rail's axial and bending blocks do not couple in a straight line (see
//! [`crate::mesh`]), so each block is solved on its own: the bending modes are the ones the
//! pantograph excites. Solved densely with faer: `O(n³)`, a fraction of a second for the
//! reference case.

use super::SolveError;
use crate::assembly::{RailModel, Structure};
use crate::linalg::{generalized_eigen, BandMatrix};
use crate::mesh::Dof;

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
    /// Natural frequency [Hz].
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

fn block(m: &BandMatrix, range: std::ops::Range<usize>) -> BandMatrix {
    let mut out = BandMatrix::zeros(range.len(), m.bandwidth());
    for i in range.clone() {
        for j in range.start.max(i.saturating_sub(m.bandwidth()))..=i {
            let v = m.get(i, j);
            if v != 0.0 {
                out.add(i - range.start, j - range.start, v);
            }
        }
    }
    out
}

/// All modes of the rail on its supports, lowest first.
pub fn rail_modes(rail: &RailModel) -> Result<Vec<Mode>, SolveError> {
    let s = &rail.structure;
    let n = s.stiffness.size();
    let n_axial = (0..rail.mesh.n_nodes())
        .filter(|&node| rail.dofs.equation(node, Dof::Axial).is_some())
        .count();
    let decoupled = (0..n_axial).all(|i| {
        (n_axial..n.min(i + s.stiffness.bandwidth() + 1))
            .all(|j| s.stiffness.get(i, j) == 0.0 && s.mass.get(i, j) == 0.0)
    });
    let mut modes = Vec::new();
    if decoupled {
        for (range, kind) in [
            (0..n_axial, ModeKind::Axial),
            (n_axial..n, ModeKind::Bending),
        ] {
            if range.is_empty() {
                continue;
            }
            let f = frequencies(&block(&s.stiffness, range.clone()), &block(&s.mass, range))?;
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

/// Pantograph natural frequencies [Hz]: free (no contact), and with the panhead held by the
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
