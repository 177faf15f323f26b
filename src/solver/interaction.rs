//! The pantograph running along the rail: implicit Newmark integration of both bodies with the
//! penalty contact solved exactly inside each step ([`super::contact`]).
//!
//! Per step (all buffers allocated once, before the loop):
//! 1. rail: `K̂ u* = r̂` (known loads: gravity and the inertia/damping terms of the last state),
//!    and `K̂ s = N(x)`, the rail's response to a unit contact force at `x = v t`; the rail's
//!    compliance at the contact point is `g = N(x)ᵀ s`. `s` is confined to a few elements
//!    around the contact point, so it is solved locally ([`crate::linalg::BandLdlt::solve_local_in_place`]);
//! 2. pantograph: `K̂ₚ z* = r̂ₚ` with `F₀` on the panhead; its compliance `h = (K̂ₚ⁻¹)₀₀` is constant;
//! 3. the contact force `f` from the condensed penalty law, then `u = u* + f s`, `z = z* − f K̂ₚ⁻¹e₁`.
//!
//! The cost per step is one full band solve of the rail, one local solve, and one fused
//! band product `M p + C q` for the predictor; the pantograph's ≤ 4 DOFs are negligible.

use super::contact::PenaltyContact;
use super::newmark::{NewmarkSettings, NewmarkSystem};
use super::{statics, SolveError};
use crate::assembly::{gather, pantograph_structure, scatter, RailModel, Structure};
use crate::case::Case;
use crate::mesh::Dof;

/// The coupled model, with its standstill equilibrium solved.
#[derive(Debug, Clone)]
pub struct Interaction {
    /// Rail on its supports.
    pub rail: RailModel,
    /// Pantograph chain.
    pub pantograph: Structure,
    /// Contact law, referenced to the standstill equilibrium.
    pub contact: PenaltyContact,
    /// Rail displacement in the standstill equilibrium (gravity + `F₀` at `x = 0`) [m].
    pub standstill: Vec<f64>,
}

/// Time histories of one run, sampled at every step including `t = 0`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    /// Time [s].
    pub time: Vec<f64>,
    /// Contact-point position `x = v t` [m].
    pub position: Vec<f64>,
    /// Contact force, unfiltered [N].
    pub contact_force: Vec<f64>,
    /// Rail vertical displacement at the contact point, from the unloaded straight rail [m].
    pub rail_displacement: Vec<f64>,
    /// Panhead vertical displacement in the rail's frame: `z₁ + w₀`, so that while in contact
    /// `f = F₀ + k_c (panhead − rail)` [m].
    pub panhead_displacement: Vec<f64>,
    /// Largest upward displacement of a support node in the uplift window, relative to the
    /// standstill equilibrium, while the contact point is in that window [m]; `None` when no
    /// support stands in the window.
    pub max_support_uplift: Option<f64>,
}

impl Interaction {
    /// Assembles the case and solves the standstill equilibrium.
    pub fn new(case: &Case) -> Result<Self, SolveError> {
        Self::from_parts(
            RailModel::vertical_from_case(case),
            pantograph_structure(&case.pantograph),
            case.contact_stiffness,
            case.pantograph.static_force,
        )
    }

    /// From an assembled rail and pantograph (e.g. with restrained supports, for tests).
    pub fn from_parts(
        rail: RailModel,
        pantograph: Structure,
        contact_stiffness: f64,
        static_force: f64,
    ) -> Result<Self, SolveError> {
        let (eqs, weights) = rail.interpolation(0.0);
        let mut load = rail.structure.gravity_load.clone();
        scatter(&eqs, &weights, static_force, &mut load);
        let standstill = statics::displacement(&rail.structure, &load)?;
        let contact = PenaltyContact {
            stiffness: contact_stiffness,
            static_force,
            reference_displacement: gather(&eqs, &weights, &standstill),
        };
        Ok(Self {
            rail,
            pantograph,
            contact,
            standstill,
        })
    }

    /// Quasi-static contact force with the pantograph standing at `x` [N]: the static
    /// equilibrium of rail, pantograph and contact (the limit of a run at vanishing speed).
    pub fn static_contact_force(&self, x: f64) -> Result<f64, SolveError> {
        let rail = &self.rail.structure;
        let (eqs, weights) = self.rail.interpolation(x);
        let gravity = statics::displacement(rail, &rail.gravity_load)?;
        let mut unit = vec![0.0; gravity.len()];
        scatter(&eqs, &weights, 1.0, &mut unit);
        let unit = statics::displacement(rail, &unit)?;
        let mut e1 = vec![0.0; self.pantograph.mass.size()];
        e1[0] = 1.0;
        let panhead_unit = statics::displacement(&self.pantograph, &e1)?[0];
        // Panhead under F₀ alone rises by F₀·h from its standstill position (where it carries F₀).
        Ok(self.contact.solve_condensed(
            self.contact.static_force * panhead_unit,
            gather(&eqs, &weights, &gravity),
            panhead_unit,
            gather(&eqs, &weights, &unit),
        ))
    }

    /// Runs the pantograph from `x = 0` to the end of the rail at `speed` [m/s].
    /// `uplift_window` `[start, end)` [m] selects the supports and the time for
    /// [`History::max_support_uplift`].
    pub fn run(
        &self,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
    ) -> Result<History, SolveError> {
        let dt = settings.time_step();
        let length = *self.rail.mesh.node_x.last().expect("a mesh has nodes");
        let n_steps = (length / (speed * dt) + 1e-9).floor() as usize;
        let blow_up_limit = self
            .rail
            .mesh
            .elements
            .iter()
            .map(|e| e.length)
            .sum::<f64>()
            / self.rail.mesh.support_nodes.len().max(2).saturating_sub(1) as f64;

        let n = self.standstill.len();
        let mut rail =
            NewmarkSystem::at_rest(&self.rail.structure, settings, self.standstill.clone())?;
        let n_pan = self.pantograph.mass.size();
        let mut pan = NewmarkSystem::at_rest(&self.pantograph, settings, vec![0.0; n_pan])?;

        // Panhead response to a unit downward contact force (constant: K̂ₚ is).
        let mut pan_unit = vec![0.0; n_pan];
        pan_unit[0] = 1.0;
        pan.solve_in_place(&mut pan_unit);
        let mut pan_load = vec![0.0; n_pan];
        pan_load[0] = self.contact.static_force;

        let uplift_eqs: Vec<(usize, f64)> = self
            .rail
            .mesh
            .support_nodes
            .iter()
            .filter(|&&node| {
                let x = self.rail.mesh.node_x[node];
                x >= uplift_window.0 && x < uplift_window.1
            })
            .filter_map(|&node| self.rail.dofs.equation(node, Dof::Vertical))
            .map(|e| (e, self.standstill[e]))
            .collect();

        let mut history = History::default();
        for series in [
            &mut history.time,
            &mut history.position,
            &mut history.contact_force,
            &mut history.rail_displacement,
            &mut history.panhead_displacement,
        ] {
            series.reserve_exact(n_steps + 1);
        }
        let w0 = self.contact.reference_displacement;
        let record = |h: &mut History, t: f64, x: f64, f: f64, w: f64, z1: f64| {
            h.time.push(t);
            h.position.push(x);
            h.contact_force.push(f);
            h.rail_displacement.push(w);
            h.panhead_displacement.push(z1 + w0);
        };
        record(&mut history, 0.0, 0.0, self.contact.static_force, w0, 0.0);
        let mut max_uplift = f64::NEG_INFINITY;

        let mut rail_free = vec![0.0; n];
        let mut rail_unit = vec![0.0; n];
        let mut unit_support = 0..0;
        let mut pan_free = vec![0.0; n_pan];
        for step in 1..=n_steps {
            let t = step as f64 * dt;
            let x = (speed * t).min(length);
            let (eqs, weights) = self.rail.interpolation(x);

            rail.predict_into(&self.rail.structure.gravity_load, &mut rail_free);
            rail.solve_in_place(&mut rail_free);
            rail_unit[unit_support.clone()].fill(0.0);
            scatter(&eqs, &weights, 1.0, &mut rail_unit);
            let loaded = eqs.iter().flatten();
            let (lo, hi) = (
                *loaded.clone().min().expect("a free DOF"),
                *loaded.max().expect("a free DOF"),
            );
            unit_support = rail.solve_local_in_place(&mut rail_unit, lo..hi + 1);
            pan.predict_into(&pan_load, &mut pan_free);
            pan.solve_in_place(&mut pan_free);

            let f = self.contact.solve_condensed(
                pan_free[0],
                gather(&eqs, &weights, &rail_free),
                pan_unit[0],
                gather(&eqs, &weights, &rail_unit),
            );
            for i in unit_support.clone() {
                rail_free[i] += f * rail_unit[i];
            }
            for (z, s) in pan_free.iter_mut().zip(&pan_unit) {
                *z -= f * s;
            }
            let w = gather(&eqs, &weights, &rail_free);
            let z1 = pan_free[0];
            if !(f.is_finite() && w.abs() <= blow_up_limit && z1.abs() <= blow_up_limit) {
                return Err(SolveError::Diverged {
                    time_s: t,
                    position_m: x,
                    what: format!(
                        "contact force {f:e} N, rail displacement {w:e} m, panhead displacement {z1:e} m \
                         (limit: |displacement| <= span length {blow_up_limit} m)"
                    ),
                });
            }
            rail.advance(&rail_free);
            pan.advance(&pan_free);
            record(&mut history, t, x, f, w, z1);
            if x >= uplift_window.0 && x < uplift_window.1 {
                for &(e, w_init) in &uplift_eqs {
                    max_uplift = max_uplift.max(rail_free[e] - w_init);
                }
            }
        }
        history.max_support_uplift = max_uplift.is_finite().then_some(max_uplift);
        Ok(history)
    }
}
