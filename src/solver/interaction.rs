//! The pantograph running along the rail: implicit Newmark integration of both bodies with the
//! penalty contact solved exactly inside each step ([`super::contact`]).
//!
//! Per step (all buffers allocated once, before the loop):
//! 1. rail: `K̂ u* = r̂` (known loads: gravity and the inertia/damping terms of the last state),
//!    and `s = K̂⁻¹ N(x)`, the rail's response to a unit contact force at `x = v t`; the rail's
//!    compliance at the contact point is `g = N(x)ᵀ s`. `s` combines the columns of `K̂⁻¹` of
//!    the DOFs under the point, each solved once when the point reaches it
//!    (`solver::unit_response`);
//! 2. pantograph: `K̂ₚ z* = r̂ₚ` with `F₀` on the panhead; its compliance `h = (K̂ₚ⁻¹)₀₀` is constant;
//! 3. the contact force `f` from the condensed penalty law, then `u = u* + f s`, `z = z* − f K̂ₚ⁻¹e₁`.
//!
//! The cost per step is one full band solve of the rail with its band product `M p + C q` for
//! the predictor (in a run alone, spread over the SIMD lanes: [`PartitionedRail`]; in the
//! lanes of a study and in [`Interaction::run_sequential`], one substitution chain each way,
//! [`NewmarkSystem::predict_and_solve`]), and a pass of 4 multiply-adds over the rows of `s`;
//! the pantograph's ≤ 4 DOFs are negligible.
//! A study runs 8 trains at once ([`Interaction::run_lockstep`]): their rails' predictor,
//! product, solve and corrector are one interleaved pass, each lane bit for bit its run alone,
//! while steps 1–3 of each train (a `Train`) are the same code as a single run's.
//!
//! With several pantographs, steps 1–2 are done for each one (a response `s_k` and a
//! pantograph predictor per pantograph, the rail predictor once), and step 3 becomes a small
//! linear complementarity problem: `f_k (1 + k_c h_k) + k_c Σ_l G_kl f_l = t_k` for the
//! pantographs in contact, `f_k = 0` for the others, with `G_kl = N_kᵀ s_l` the rail's
//! cross-compliance and `t_k` the trial force. `G` is symmetric positive semi-definite, so the
//! problem has one solution; it is found by trying the active sets (at most 2⁵). When the local
//! responses do not overlap (`G_kl = 0`, pantographs more than a few elements apart, the normal
//! case) each contact is the single-pantograph formula.
//!
//! The contact surface is the rail plus the irregularity `r(x)` of the wire, referenced to
//! each pantograph's start point: the gap uses `w_c + r(x) − r(x_start)` in place of `w_c`.

use super::contact::PenaltyContact;
use super::newmark::{NewmarkLanes, NewmarkSettings, NewmarkSystem};
use super::partitioned::PartitionedRail;
use super::unit_response::{RailLayout, UnitResponse};
use super::{statics, SolveError};
use crate::assembly::{
    gather, gather_by, pantograph_structure, scatter, Interior, RailModel, Structure,
};
use crate::case::{Case, ForceReference, Irregularity, Pantograph};
use crate::linalg::{LaneVector, LANES};
use crate::mesh::Dof;
use std::sync::atomic::{AtomicBool, Ordering};

/// Steps between two reads of [`Interaction::run_cancellable`]'s flag: a few milliseconds of
/// the reference case, a negligible share of a step's band solve.
pub const CANCEL_CHECK_STEPS: usize = 256;

/// Most pantographs of one train.
pub const MAX_PANTOGRAPHS: usize = 5;

/// One pantograph of the train with its contact.
#[derive(Debug, Clone)]
pub struct Collector {
    /// Pantograph chain.
    pub structure: Structure,
    /// Contact law, referenced to the standstill equilibrium at the start point; its
    /// `static_force` is the pantograph's pre-load (the standstill contact force).
    pub contact: PenaltyContact,
    /// Position at `t = 0` \[m\].
    pub start: f64,
    /// Irregularity at the start point, `r(start)` \[m\].
    pub surface_reference: f64,
}

/// The coupled model, with its standstill equilibrium solved.
#[derive(Debug, Clone)]
pub struct Interaction {
    /// Rail on its supports.
    pub rail: RailModel,
    /// The pantographs, the first (leading) one first.
    pub collectors: Vec<Collector>,
    /// Irregularity of the contact surface.
    pub irregularity: Irregularity,
    /// Rail displacement in the standstill equilibrium (constant loads + each pre-load at its
    /// start point) \[m\].
    pub standstill: Vec<f64>,
}

/// Histories of one pantograph other than the first, sampled like [`History::time`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CollectorHistory {
    /// Contact-point position \[m\].
    pub position: Vec<f64>,
    /// Contact force, unfiltered \[N\].
    pub contact_force: Vec<f64>,
    /// Rail vertical displacement at the contact point \[m\].
    pub rail_displacement: Vec<f64>,
    /// Panhead displacement in the rail's frame (see [`History::panhead_displacement`]) \[m\].
    pub panhead_displacement: Vec<f64>,
}

/// Time histories of one run, sampled at every step including `t = 0`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    /// Time \[s\].
    pub time: Vec<f64>,
    /// Contact-point position of the first pantograph `x = x₀ + v t` \[m\].
    pub position: Vec<f64>,
    /// Contact force, unfiltered \[N\].
    pub contact_force: Vec<f64>,
    /// Rail vertical displacement at the contact point, from the unloaded straight rail \[m\].
    pub rail_displacement: Vec<f64>,
    /// Panhead vertical displacement in the rail's frame: `z₁ + w₀`, so that while in contact
    /// `f = F₀ + k_c (panhead − rail − (r(x) − r(x₀)))` \[m\].
    pub panhead_displacement: Vec<f64>,
    /// Largest upward displacement of a support node in the uplift window, relative to the
    /// standstill equilibrium, while the first contact point is in that window \[m\]; `None`
    /// when no support stands in the window.
    pub max_support_uplift: Option<f64>,
    /// The other pantographs, in the order of [`Interaction::collectors`] after the first.
    pub trailing: Vec<CollectorHistory>,
}

impl Interaction {
    /// Assembles the case and solves the standstill equilibrium. The last pantograph starts at
    /// `x = 0`, each other one its distance ahead of it; a pantograph whose static force is
    /// referenced to the window mean gets the pre-load that makes it so.
    pub fn new(case: &Case) -> Result<Self, SolveError> {
        let rail = RailModel::vertical_from_case(case)?;
        let last = case.trailing.last().map_or(0.0, |p| p.distance);
        let collectors = case
            .pantographs()
            .map(|p: &Pantograph| (pantograph_structure(p), p.static_force, last - p.distance))
            .collect::<Vec<_>>();
        let mut interaction = Self::with_collectors(
            rail,
            collectors.clone(),
            case.contact_stiffness,
            case.irregularity.clone(),
        )?;
        if case.pantograph.static_force_reference == ForceReference::Mean {
            let window = case.evaluation_window();
            let preloads = interaction
                .collectors
                .iter()
                .map(|c| interaction.mean_force_preload(c, c.contact.static_force, window))
                .collect::<Result<Vec<_>, _>>()?;
            let collectors = collectors
                .into_iter()
                .zip(preloads)
                .map(|((s, _, x), p)| (s, p, x))
                .collect();
            interaction = Self::with_collectors(
                interaction.rail,
                collectors,
                case.contact_stiffness,
                interaction.irregularity,
            )?;
        }
        Ok(interaction)
    }

    /// From an assembled rail and one pantograph starting at `x = 0` with the standstill force
    /// `static_force` (e.g. with restrained supports, for tests).
    pub fn from_parts(
        rail: RailModel,
        pantograph: Structure,
        contact_stiffness: f64,
        static_force: f64,
    ) -> Result<Self, SolveError> {
        Self::with_collectors(
            rail,
            vec![(pantograph, static_force, 0.0)],
            contact_stiffness,
            Irregularity::default(),
        )
    }

    /// From an assembled rail and pantographs `(structure, standstill force [N], start [m])`.
    pub fn with_collectors(
        rail: RailModel,
        pantographs: Vec<(Structure, f64, f64)>,
        contact_stiffness: f64,
        irregularity: Irregularity,
    ) -> Result<Self, SolveError> {
        assert!(
            (1..=MAX_PANTOGRAPHS).contains(&pantographs.len()),
            "1 to {MAX_PANTOGRAPHS} pantographs"
        );
        let mut load = rail.structure.gravity_load.clone();
        for &(_, force, start) in &pantographs {
            let (eqs, weights) = rail.interpolation(start);
            scatter(&eqs, &weights, force, &mut load);
        }
        let standstill = statics::displacement(&rail.structure, &load)?;
        let preloads: Vec<(f64, f64)> = pantographs.iter().map(|&(_, f, x)| (x, f)).collect();
        let collectors = pantographs
            .into_iter()
            .map(|(structure, static_force, start)| {
                let reference_displacement =
                    rail.static_displacement_at(start, &standstill, &preloads);
                Collector {
                    structure,
                    contact: PenaltyContact {
                        stiffness: contact_stiffness,
                        static_force,
                        reference_displacement,
                    },
                    start,
                    surface_reference: irregularity.height(start),
                }
            })
            .collect();
        Ok(Self {
            rail,
            collectors,
            irregularity,
            standstill,
        })
    }

    /// The first pantograph's chain.
    pub fn pantograph(&self) -> &Structure {
        &self.collectors[0].structure
    }

    /// The first pantograph's contact law.
    pub fn contact(&self) -> &PenaltyContact {
        &self.collectors[0].contact
    }

    /// Quasi-static contact force with the first pantograph standing at `x` \[N\]: the static
    /// equilibrium of rail, pantograph and contact (the limit of a run at vanishing speed).
    pub fn static_contact_force(&self, x: f64) -> Result<f64, SolveError> {
        self.static_contact_force_of(&self.collectors[0], x)
    }

    /// Quasi-static contact force of one pantograph standing at `x`, alone on the rail, with
    /// its contact referenced to its start point \[N\].
    pub fn static_contact_force_of(&self, c: &Collector, x: f64) -> Result<f64, SolveError> {
        let rail = &self.rail.structure;
        let ((eqs, weights), interior) = self.rail.point(x);
        let gravity = statics::displacement(rail, &rail.gravity_load)?;
        let mut unit = vec![0.0; gravity.len()];
        scatter(&eqs, &weights, 1.0, &mut unit);
        let unit = statics::displacement(rail, &unit)?;
        let panhead_unit = panhead_static_compliance(&c.structure)?;
        // Panhead under F₀ alone rises by F₀·h from its standstill position (where it carries F₀).
        Ok(c.contact.solve_condensed(
            c.contact.static_force * panhead_unit,
            gather(&eqs, &weights, &gravity) + interior.sag + self.irregularity.height(x)
                - c.surface_reference,
            panhead_unit,
            gather(&eqs, &weights, &unit) + interior.compliance,
        ))
    }

    /// The pre-load `P` of pantograph `c` (standing alone at its start point `x₀`) whose
    /// quasi-static contact force averaged over `window` is `mean_force` \[N\].
    ///
    /// In contact, the quasi-static force at `x` is linear in `P`:
    /// `f(x) = [P (1 + k_c h + k_c g(x₀)) + k_c (w_g(x₀) − w_g(x) − r(x) + r(x₀))] / (1 + k_c (h + g(x)))`
    /// with `h` the panhead's static compliance, `g(x) = N(x)ᵀ K⁻¹ N(x)` the rail's and `w_g`
    /// the rail's displacement under its constant loads; so `mean f = a P + b` and
    /// `P = (mean_force − b) / a`. The means are integrals over the window, by 6-point
    /// Gauss–Legendre on each element (exact for the polynomial parts, `g` is of degree 6 in an
    /// element). Fails if the static contact is lost somewhere in the window.
    pub fn mean_force_preload(
        &self,
        c: &Collector,
        mean_force: f64,
        window: (f64, f64),
    ) -> Result<f64, SolveError> {
        let rail = &self.rail;
        let structure = &rail.structure;
        let factor = structure.stiffness.factorize()?;
        let mut wg = structure.gravity_load.clone();
        factor.solve_in_place(&mut wg);
        let n = wg.len();
        let kc = c.contact.stiffness;
        let h = panhead_static_compliance(&c.structure)?;
        let compliance = |x: f64| {
            let ((eqs, weights), interior) = rail.point(x);
            let mut s = vec![0.0; n];
            scatter(&eqs, &weights, 1.0, &mut s);
            factor.solve_in_place(&mut s);
            gather(&eqs, &weights, &s) + interior.compliance
        };
        let x0 = c.start;
        let (g0, wg0, r0) = (
            compliance(x0),
            rail.static_displacement_at(x0, &wg, &[]),
            self.irregularity.height(x0),
        );
        let (a_num, mesh) = (1.0 + kc * h + kc * g0, &rail.mesh);
        let (mut sum_a, mut sum_b, mut length) = (0.0, 0.0, 0.0);
        let mut points: Vec<(f64, f64, f64)> = Vec::new();
        for el in &mesh.elements {
            let (xa, xb) = (mesh.node_x[el.nodes[0]], mesh.node_x[el.nodes[1]]);
            let (lo, hi) = (xa.max(window.0), xb.min(window.1));
            if hi <= lo {
                continue;
            }
            // The element's 4 × 4 block of K⁻¹: g(x) = N(x)ᵀ G N(x) at every point in it.
            let all = rail.dofs.beam_equations(el);
            let eqs = [all[1], all[2], all[4], all[5]];
            let mut block = [[0.0; 4]; 4];
            for (j, ej) in eqs.iter().enumerate() {
                let Some(ej) = *ej else { continue };
                let mut col = vec![0.0; n];
                col[ej] = 1.0;
                factor.solve_in_place(&mut col);
                for (i, ei) in eqs.iter().enumerate() {
                    if let Some(ei) = *ei {
                        block[i][j] = col[ei];
                    }
                }
            }
            for (t, w) in GAUSS_6 {
                let x = 0.5 * (lo + hi) + 0.5 * (hi - lo) * t;
                let weight = 0.5 * (hi - lo) * w;
                let ((_, nx), interior) = rail.point(x);
                let g: f64 = (0..4)
                    .map(|i| (0..4).map(|j| nx[i] * block[i][j] * nx[j]).sum::<f64>())
                    .sum::<f64>()
                    + interior.compliance;
                let w_x = gather(&eqs, &nx, &wg) + interior.sag;
                let d = 1.0 + kc * (h + g);
                let a = a_num / d;
                let b = kc * (wg0 - w_x - self.irregularity.height(x) + r0) / d;
                sum_a += weight * a;
                sum_b += weight * b;
                length += weight;
                points.push((a, b, x));
            }
        }
        let (a, b) = (sum_a / length, sum_b / length);
        let preload = (mean_force - b) / a;
        // The formula holds in contact: check that the static contact is kept everywhere.
        if let Some(&(a, b, x)) = points.iter().find(|(a, b, _)| a * preload + b <= 0.0) {
            return Err(SolveError::InvalidSetting {
                name: "pantograph.static_force (mean)".into(),
                value: mean_force,
                allowed: format!(
                    "a mean force with static contact everywhere in the window (with the pre-load {preload} N the static force at x = {x} m is {} N)",
                    a * preload + b
                ),
            });
        }
        if !(preload.is_finite() && preload > 0.0) {
            return Err(SolveError::InvalidSetting {
                name: "pantograph.static_force (mean)".into(),
                value: mean_force,
                allowed: format!(
                    "a mean force the pantograph can reach in static contact (pre-load found: {preload} N)"
                ),
            });
        }
        Ok(preload)
    }

    /// Runs the train from its start at `speed` [m/s] until the first pantograph reaches
    /// `end_m` \[m\] or the end of the rail, whichever comes first (`f64::INFINITY`: the end of
    /// the rail). `uplift_window` `[start, end)` \[m\] selects the supports and the time for
    /// [`History::max_support_uplift`].
    ///
    /// Per step: one rail predictor and full band solve `K̂ u* = r̂`; per pantograph `k`, its
    /// position `x_k = x_k0 + v t`, its response `s_k = K̂⁻¹ N(x_k)` and its own predictor
    /// `z*_k`; the contact forces from the condensed law (one pantograph, or pantographs whose
    /// local responses do not overlap: `f_k = max(0, t_k / (1 + k_c (h_k + g_kk)))`; else the
    /// small complementarity problem of the module docs); then `u = u* + Σ f_k s_k`,
    /// `z_k = z*_k − f_k K̂ₚ⁻¹e₁`, the blow-up check, and the records.
    ///
    /// The rail's solve is spread over the SIMD lanes ([`PartitionedRail`]), so the histories
    /// are [`Interaction::run_sequential`]'s to rounding (≈ 1e-11 of the largest contact
    /// force), not bit for bit; a rail too short to cut is solved sequentially.
    pub fn run(
        &self,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
        end_m: f64,
    ) -> Result<History, SolveError> {
        self.run_cancellable(speed, settings, uplift_window, end_m, None)
    }

    /// [`Interaction::run`], stopped with [`SolveError::Cancelled`] once `cancel` is set:
    /// the flag is read every [`CANCEL_CHECK_STEPS`] steps (one relaxed load, nothing with
    /// `None`), so that a caller can stop a long run from another thread (Ctrl-C in Python).
    pub fn run_cancellable(
        &self,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
        end_m: f64,
        cancel: Option<&AtomicBool>,
    ) -> Result<History, SolveError> {
        let structure = &self.rail.structure;
        let Some(mut parts) = PartitionedRail::at_rest(structure, settings, &self.standstill)?
        else {
            return self.run_sequential_cancellable(speed, settings, uplift_window, end_m, cancel);
        };
        // The whole rail's factor, for the unit responses.
        let rail = NewmarkSystem::at_rest(structure, settings, self.standstill.clone())?;
        let mut train = Train::new(self, speed, settings, uplift_window, end_m)?;
        for step in 1..=train.n_steps {
            check_cancel(step, settings, cancel)?;
            parts.predict_and_solve_in_place();
            let (rail_free, slots) = parts.solution();
            train.step(step, &rail, rail_free, RailLayout::Slots(slots))?;
            parts.advance_in_place(train.contact_loads());
        }
        Ok(train.finish())
    }

    /// [`Interaction::run`] with the rail's band solved sequentially (one substitution chain
    /// each way): what each lane of [`Interaction::run_lockstep`] computes, bit for bit, so
    /// that a study's results do not depend on how its runs are grouped.
    pub fn run_sequential(
        &self,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
        end_m: f64,
    ) -> Result<History, SolveError> {
        self.run_sequential_cancellable(speed, settings, uplift_window, end_m, None)
    }

    fn run_sequential_cancellable(
        &self,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
        end_m: f64,
        cancel: Option<&AtomicBool>,
    ) -> Result<History, SolveError> {
        let mut rail =
            NewmarkSystem::at_rest(&self.rail.structure, settings, self.standstill.clone())?;
        let mut train = Train::new(self, speed, settings, uplift_window, end_m)?;
        let gravity = &self.rail.structure.gravity_load;
        let mut rail_free = vec![0.0; self.standstill.len()];
        for step in 1..=train.n_steps {
            check_cancel(step, settings, cancel)?;
            rail.predict_and_solve(gravity, &mut rail_free);
            train.step(step, &rail, &mut rail_free, RailLayout::Strided(1, 0))?;
            rail.advance(&rail_free);
        }
        Ok(train.finish())
    }

    /// Runs up to [`LANES`] trains, each on its own interaction with its own speed, Newmark
    /// settings, uplift window and end, in lock-step (see [`NewmarkLanes`]); returns what
    /// [`Interaction::run_sequential`] returns for each, bit for bit, in the order of `runs`.
    ///
    /// The lanes may differ in everything but the rail's number of unknowns (matrices,
    /// pantographs, speed, time step, length of the run): a lane that has finished or failed
    /// rides along idle until the longest run ends, and spare lanes (fewer runs than
    /// [`LANES`]) carry a copy of the last rail and no train. The trains run one after the
    /// other instead when the rails differ in size, or when there are too few of them for
    /// lock-step to pay ([`NewmarkLanes::pays_for`]).
    pub fn run_lockstep(runs: &[LockstepRun<'_>]) -> Vec<Result<History, SolveError>> {
        if runs.len() > LANES || !NewmarkLanes::pays_for(runs.len()) {
            return Self::run_one_by_one(runs);
        }
        Self::run_in_lanes(runs)
    }

    /// What [`Interaction::run_lockstep`] returns, each run on its own (its reference, and
    /// its way when lock-step does not pay).
    pub fn run_one_by_one(runs: &[LockstepRun<'_>]) -> Vec<Result<History, SolveError>> {
        runs.iter()
            .map(|&(i, v, s, w, e)| i.run_sequential(v, s, w, e))
            .collect()
    }

    /// [`Interaction::run_lockstep`] in lanes whether or not it pays (1 to [`LANES`] runs),
    /// one by one only when the rails differ in size or a rail or train cannot be set up:
    /// what `cargo bench --bench simulate -- lockstep_group` times against
    /// [`Interaction::run_one_by_one`] to set [`NewmarkLanes::pays_for`].
    pub fn run_in_lanes(runs: &[LockstepRun<'_>]) -> Vec<Result<History, SolveError>> {
        let one_by_one = || Self::run_one_by_one(runs);
        if runs.is_empty() || runs.len() > LANES {
            return one_by_one();
        }
        let lane = |l: usize| runs[l.min(runs.len() - 1)];
        let rails: Result<Vec<NewmarkSystem<'_>>, SolveError> = (0..LANES)
            .map(|l| {
                let (i, _, s, _, _) = lane(l);
                NewmarkSystem::at_rest(&i.rail.structure, s, i.standstill.clone())
            })
            .collect();
        let trains: Result<Vec<Train<'_>>, SolveError> = runs
            .iter()
            .map(|&(i, v, s, w, e)| Train::new(i, v, s, w, e))
            .collect();
        let (Ok(rails), Ok(mut trains)) = (rails, trains) else {
            return one_by_one();
        };
        let Some(mut lanes) = NewmarkLanes::new(std::array::from_fn(|l| &rails[l])) else {
            return one_by_one();
        };
        let n = lanes.size();
        let gravity: Vec<LaneVector> = (0..n)
            .map(|i| {
                LaneVector::from(std::array::from_fn::<f64, LANES, _>(|l| {
                    lane(l).0.rail.structure.gravity_load[i]
                }))
            })
            .collect();
        let mut rail_free = vec![LaneVector::ZERO; n];
        let mut outcome: Vec<Option<Result<(), SolveError>>> = runs.iter().map(|_| None).collect();
        let longest = trains.iter().map(|t| t.n_steps).max().unwrap_or(0);
        for step in 1..=longest {
            if step == 1 {
                lanes.solve(&gravity, &mut rail_free);
            } else {
                lanes.advance_and_solve(&gravity, &mut rail_free);
            }
            let flat: &mut [f64] = bytemuck::cast_slice_mut(&mut rail_free);
            for (lane, (train, done)) in trains.iter_mut().zip(&mut outcome).enumerate() {
                if done.is_none() {
                    if let Err(e) =
                        train.step(step, &rails[lane], flat, RailLayout::Strided(LANES, lane))
                    {
                        *done = Some(Err(e));
                    } else if step == train.n_steps {
                        *done = Some(Ok(()));
                    }
                }
            }
        }
        trains
            .into_iter()
            .zip(outcome)
            .map(|(train, o)| match o {
                Some(Err(e)) => Err(e),
                _ => Ok(train.finish()),
            })
            .collect()
    }
}

/// One run of [`Interaction::run_lockstep`]: the interaction, then [`Interaction::run`]'s
/// arguments (speed \[m/s\], Newmark settings, uplift window \[m\], end \[m\]).
pub type LockstepRun<'a> = (&'a Interaction, f64, NewmarkSettings, (f64, f64), f64);

/// The time-loop state of one train on its rail, everything but the rail's own Newmark system:
/// the pantographs, the records and the blow-up and uplift checks. [`Interaction::run`] drives
/// one with its rail; [`Interaction::run_lockstep`] drives several, their rails side by side.
struct Train<'a> {
    interaction: &'a Interaction,
    speed: f64,
    dt: f64,
    length: f64,
    n_steps: usize,
    blow_up_limit: f64,
    units: Vec<Unit<'a>>,
    uplift_window: (f64, f64),
    uplift_eqs: Vec<(usize, f64)>,
    max_uplift: f64,
    history: History,
    at: [Interpolation; MAX_PANTOGRAPHS],
    /// The rail's deflection inside the element at each contact point.
    interiors: [Interior; MAX_PANTOGRAPHS],
    positions: [f64; MAX_PANTOGRAPHS],
    forces: [f64; MAX_PANTOGRAPHS],
    /// The step's contact forces as loads on the rail's DOFs, `(row, f · N(x))`: the first
    /// `load_count` ([`Train::contact_loads`]).
    loads: [(usize, f64); 4 * MAX_PANTOGRAPHS],
    load_count: usize,
}

impl<'a> Train<'a> {
    /// The train at its start, `t = 0` recorded.
    fn new(
        interaction: &'a Interaction,
        speed: f64,
        settings: NewmarkSettings,
        uplift_window: (f64, f64),
        end_m: f64,
    ) -> Result<Self, SolveError> {
        let this = interaction;
        let dt = settings.time_step();
        let length = *this.rail.mesh.node_x.last().expect("a mesh has nodes");
        let lead = &this.collectors[0];
        let n_steps = ((end_m.min(length) - lead.start) / (speed * dt) + 1e-9).floor() as usize;
        let blow_up_limit = this
            .rail
            .mesh
            .elements
            .iter()
            .map(|e| e.length)
            .sum::<f64>()
            / this.rail.mesh.support_nodes.len().max(2).saturating_sub(1) as f64;
        let n = this.standstill.len();
        let np = this.collectors.len();
        // Per pantograph: its Newmark system, its response to a unit downward contact force
        // (constant: K̂ₚ is), its constant load (the pre-load on the panhead) and buffers.
        let units = this
            .collectors
            .iter()
            .map(|c| {
                let n_pan = c.structure.mass.size();
                let pan = NewmarkSystem::at_rest(&c.structure, settings, vec![0.0; n_pan])?;
                let mut pan_unit = vec![0.0; n_pan];
                pan_unit[0] = 1.0;
                pan.solve_in_place(&mut pan_unit);
                let mut pan_load = vec![0.0; n_pan];
                pan_load[0] = c.contact.static_force;
                Ok(Unit {
                    pan,
                    pan_unit,
                    pan_load,
                    pan_free: vec![0.0; n_pan],
                    rail_unit: UnitResponse::new(n),
                })
            })
            .collect::<Result<Vec<_>, SolveError>>()?;

        let uplift_eqs: Vec<(usize, f64)> = this
            .rail
            .mesh
            .support_nodes
            .iter()
            .filter(|&&node| {
                let x = this.rail.mesh.node_x[node];
                x >= uplift_window.0 && x < uplift_window.1
            })
            .filter_map(|&node| this.rail.dofs.equation(node, Dof::Vertical))
            .map(|e| (e, this.standstill[e]))
            .collect();

        let mut history = History {
            trailing: vec![CollectorHistory::default(); np - 1],
            ..History::default()
        };
        for series in [
            &mut history.time,
            &mut history.position,
            &mut history.contact_force,
            &mut history.rail_displacement,
            &mut history.panhead_displacement,
        ]
        .into_iter()
        .chain(history.trailing.iter_mut().flat_map(|t| {
            [
                &mut t.position,
                &mut t.contact_force,
                &mut t.rail_displacement,
                &mut t.panhead_displacement,
            ]
        })) {
            series.reserve_exact(n_steps + 1);
        }
        history.time.push(0.0);
        for (k, c) in this.collectors.iter().enumerate() {
            let w0 = c.contact.reference_displacement;
            record(
                this,
                &mut history,
                k,
                c.start,
                c.contact.static_force,
                w0,
                0.0,
            );
        }
        Ok(Self {
            interaction,
            speed,
            dt,
            length,
            n_steps,
            blow_up_limit,
            units,
            uplift_window,
            uplift_eqs,
            max_uplift: f64::NEG_INFINITY,
            history,
            at: [([None; 4], [0.0; 4]); MAX_PANTOGRAPHS],
            interiors: [Interior::default(); MAX_PANTOGRAPHS],
            positions: [0.0; MAX_PANTOGRAPHS],
            forces: [0.0; MAX_PANTOGRAPHS],
            loads: [(0, 0.0); 4 * MAX_PANTOGRAPHS],
            load_count: 0,
        })
    }

    /// Step `step` (`t = step Δt`): `rail_free` holds the rail's solution for the known loads
    /// `K̂⁻¹ r̂` (value `i` at `rail_free[layout.at(i)]`); adds
    /// the contact forces' response to it, advances the pantographs, checks and records.
    fn step(
        &mut self,
        step: usize,
        rail: &NewmarkSystem<'_>,
        rail_free: &mut [f64],
        layout: RailLayout<'_>,
    ) -> Result<(), SolveError> {
        let this = self.interaction;
        let np = this.collectors.len();
        let t = step as f64 * self.dt;
        let (at, interiors, positions, forces, units) = (
            &mut self.at,
            &mut self.interiors,
            &mut self.positions,
            &mut self.forces,
            &mut self.units,
        );
        for (k, (c, u)) in this.collectors.iter().zip(units.iter_mut()).enumerate() {
            let x = (c.start + self.speed * t).min(self.length);
            // Near the element of the step before (element 0 before the first step).
            let (interpolation, interior) = this.rail.point_near(x, interiors[k].element);
            (positions[k], at[k], interiors[k]) = (x, interpolation, interior);
            u.rail_unit.update(rail, &interpolation);
            u.pan.predict_and_solve(&u.pan_load, &mut u.pan_free);
        }
        // The contact surface under each pantograph: rail + irregularity (referenced to
        // its start point).
        let rough = !this.irregularity.is_none();
        let surface = |k: usize, rail_free: &[f64]| {
            let (eqs, weights) = &at[k];
            let w = gather_lane(eqs, weights, rail_free, layout) + interiors[k].sag;
            if rough {
                w + this.irregularity.height(positions[k]) - this.collectors[k].surface_reference
            } else {
                w
            }
        };
        let coupled = (0..np)
            .any(|k| (0..np).any(|l| l != k && overlaps(&units[l].rail_unit.rows(), &at[k].0)));
        if !coupled {
            for k in 0..np {
                let u = &units[k];
                forces[k] = this.collectors[k].contact.solve_condensed(
                    u.pan_free[0],
                    surface(k, rail_free),
                    u.pan_unit[0],
                    u.rail_unit.gather(&at[k]) + interiors[k].compliance,
                );
            }
        } else {
            let mut trial = [0.0; MAX_PANTOGRAPHS];
            let mut a = [[0.0; MAX_PANTOGRAPHS]; MAX_PANTOGRAPHS];
            for k in 0..np {
                let c = &this.collectors[k].contact;
                trial[k] = c.static_force
                    + c.stiffness
                        * (units[k].pan_free[0]
                            - (surface(k, rail_free) - c.reference_displacement));
                for l in 0..np {
                    a[k][l] = c.stiffness
                        * (units[l].rail_unit.gather(&at[k])
                            + this.rail.interior_cross(&interiors[k], &interiors[l]));
                }
                a[k][k] += 1.0 + c.stiffness * units[k].pan_unit[0];
            }
            complementarity(&a, &trial, np, forces);
        }
        for (u, &f) in units.iter().zip(forces.iter()) {
            u.rail_unit.add_scaled(f, rail_free, layout);
        }
        self.load_count = 0;
        for ((eqs, weights), &f) in at[..np].iter().zip(forces.iter()) {
            for (eq, &w) in eqs.iter().zip(weights) {
                if let Some(e) = *eq {
                    self.loads[self.load_count] = (e, f * w);
                    self.load_count += 1;
                }
            }
        }
        self.history.time.push(t);
        for k in 0..np {
            let f = forces[k];
            let u = &mut units[k];
            for (z, s) in u.pan_free.iter_mut().zip(&u.pan_unit) {
                *z -= f * s;
            }
            let (eqs, weights) = &at[k];
            let interior: f64 = (0..np)
                .map(|l| forces[l] * this.rail.interior_cross(&interiors[k], &interiors[l]))
                .sum();
            let w = gather_lane(eqs, weights, rail_free, layout) + interiors[k].sag + interior;
            let z1 = u.pan_free[0];
            let limit = self.blow_up_limit;
            if !(f.is_finite() && w.abs() <= limit && z1.abs() <= limit) {
                return Err(SolveError::Diverged {
                    time_s: t,
                    position_m: positions[k],
                    what: format!(
                        "contact force {f:e} N, rail displacement {w:e} m, panhead displacement {z1:e} m \
                         (limit: |displacement| <= span length {limit} m)"
                    ),
                });
            }
            u.pan.advance(&u.pan_free);
            record(this, &mut self.history, k, positions[k], f, w, z1);
        }
        let x = positions[0];
        if x >= self.uplift_window.0 && x < self.uplift_window.1 {
            for &(e, w_init) in &self.uplift_eqs {
                self.max_uplift = self.max_uplift.max(rail_free[layout.at(e)] - w_init);
            }
        }
        Ok(())
    }

    /// The loads of the last step's contact forces on the rail's DOFs, `(row, f · N(x))`:
    /// what their unit responses added to the rail's displacement.
    ///
    /// Kept by [`Train::step`] in an array: made here as a chain of `flat_map` and
    /// `filter_map`, the partitioned rail's extension from it cost 1.4 % of a run's time loop
    /// (perf, session 24).
    fn contact_loads(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.loads[..self.load_count].iter().copied()
    }

    /// The histories, once the run has ended.
    fn finish(mut self) -> History {
        let m = self.max_uplift;
        self.history.max_support_uplift = m.is_finite().then_some(m);
        self.history
    }
}

/// Appends one sample of pantograph `k` to the history.
fn record(this: &Interaction, h: &mut History, k: usize, x: f64, f: f64, w: f64, z1: f64) {
    let w0 = this.collectors[k].contact.reference_displacement;
    if k == 0 {
        h.position.push(x);
        h.contact_force.push(f);
        h.rail_displacement.push(w);
        h.panhead_displacement.push(z1 + w0);
    } else {
        let t = &mut h.trailing[k - 1];
        t.position.push(x);
        t.contact_force.push(f);
        t.rail_displacement.push(w);
        t.panhead_displacement.push(z1 + w0);
    }
}

/// `Err(Cancelled)` when `cancel` is set, read every [`CANCEL_CHECK_STEPS`] steps.
fn check_cancel(
    step: usize,
    settings: NewmarkSettings,
    cancel: Option<&AtomicBool>,
) -> Result<(), SolveError> {
    if step.is_multiple_of(CANCEL_CHECK_STEPS) && cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    {
        return Err(SolveError::Cancelled {
            time_s: step as f64 * settings.time_step(),
        });
    }
    Ok(())
}

/// [`gather`] from a rail vector laid out as `layout` says.
fn gather_lane(
    equations: &[Option<usize>; 4],
    weights: &[f64; 4],
    u: &[f64],
    layout: RailLayout<'_>,
) -> f64 {
    gather_by(equations, weights, |i| u[layout.at(i)])
}

/// Time-loop state of one pantograph.
struct Unit<'a> {
    pan: NewmarkSystem<'a>,
    pan_unit: Vec<f64>,
    pan_load: Vec<f64>,
    pan_free: Vec<f64>,
    /// The rail's response to a unit contact force at this step's contact point.
    rail_unit: UnitResponse,
}

/// The equations and weights of the rail's vertical displacement at a point.
type Interpolation = ([Option<usize>; 4], [f64; 4]);

/// Whether a local response over `support` reaches any of the equations `eqs`.
fn overlaps(support: &std::ops::Range<usize>, eqs: &[Option<usize>; 4]) -> bool {
    eqs.iter().flatten().any(|e| support.contains(e))
}

/// Static compliance of a pantograph chain at its panhead [m/N].
fn panhead_static_compliance(pantograph: &Structure) -> Result<f64, SolveError> {
    let mut e1 = vec![0.0; pantograph.mass.size()];
    e1[0] = 1.0;
    Ok(statics::displacement(pantograph, &e1)?[0])
}

/// Solves `f ≥ 0, A f − t ≥ 0 ... ` in the form of the contact: `(A f)_k = t_k` where
/// `f_k > 0`, `f_k = 0` where `t_k − (A f)_k ≤ 0`, for the first `np` rows. `A` has a positive
/// diagonal and is a P-matrix (the rail's compliance is positive semi-definite), so exactly one
/// active set works; the sets are tried from all-active down. No allocation.
fn complementarity(
    a: &[[f64; MAX_PANTOGRAPHS]; MAX_PANTOGRAPHS],
    t: &[f64; MAX_PANTOGRAPHS],
    np: usize,
    f: &mut [f64; MAX_PANTOGRAPHS],
) {
    let full = (1usize << np) - 1;
    for set in (0..=full).rev() {
        let active: [bool; MAX_PANTOGRAPHS] = std::array::from_fn(|k| k < np && set >> k & 1 == 1);
        // Gaussian elimination on the active rows (no pivoting needed: A is a P-matrix with a
        // dominant diagonal in practice; a vanishing pivot rejects the set).
        let mut m = [[0.0; MAX_PANTOGRAPHS + 1]; MAX_PANTOGRAPHS];
        let mut rows = [0usize; MAX_PANTOGRAPHS];
        let mut r = 0;
        for k in 0..np {
            if active[k] {
                rows[r] = k;
                r += 1;
            }
        }
        for i in 0..r {
            for j in 0..r {
                m[i][j] = a[rows[i]][rows[j]];
            }
            m[i][r] = t[rows[i]];
        }
        let mut ok = true;
        for p in 0..r {
            if m[p][p].abs() < 1e-300 {
                ok = false;
                break;
            }
            for i in p + 1..r {
                let factor = m[i][p] / m[p][p];
                for j in p..=r {
                    m[i][j] -= factor * m[p][j];
                }
            }
        }
        if !ok {
            continue;
        }
        let mut sol = [0.0; MAX_PANTOGRAPHS];
        for i in (0..r).rev() {
            let mut s = m[i][r];
            for j in i + 1..r {
                s -= m[i][j] * sol[j];
            }
            sol[i] = s / m[i][i];
        }
        let mut trial = [0.0; MAX_PANTOGRAPHS];
        for i in 0..r {
            trial[rows[i]] = sol[i];
        }
        let feasible = (0..np).all(|k| {
            if active[k] {
                trial[k] >= 0.0
            } else {
                t[k] - (0..np).map(|l| a[k][l] * trial[l]).sum::<f64>() <= 0.0
            }
        });
        if feasible || set == 0 {
            f[..np].copy_from_slice(&trial[..np]);
            if !trial[..np].iter().all(|v| v.is_finite()) {
                f[..np].fill(f64::NAN);
            }
            return;
        }
    }
}

/// 6-point Gauss–Legendre nodes and weights on [−1, 1].
const GAUSS_6: [(f64, f64); 6] = [
    (-0.932_469_514_203_152, 0.171_324_492_379_170_35),
    (-0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (-0.238_619_186_083_196_9, 0.467_913_934_572_691),
    (0.238_619_186_083_196_9, 0.467_913_934_572_691),
    (0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (0.932_469_514_203_152, 0.171_324_492_379_170_35),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Case;

    fn short_line() -> Case {
        let mut case = Case::reference();
        case.line.n_spans = 8;
        case
    }

    fn bits(h: &History) -> Vec<u64> {
        let mut all: Vec<&Vec<f64>> = vec![
            &h.time,
            &h.position,
            &h.contact_force,
            &h.rail_displacement,
            &h.panhead_displacement,
        ];
        for t in &h.trailing {
            all.extend([
                &t.position,
                &t.contact_force,
                &t.rail_displacement,
                &t.panhead_displacement,
            ]);
        }
        let uplift = h.max_support_uplift.map(f64::to_bits);
        all.iter()
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .chain(uplift)
            .collect()
    }

    /// An unset flag changes nothing; a set one stops the run at the first check.
    #[test]
    fn a_cancelled_run_stops_at_the_first_check() {
        let case = short_line();
        let i = Interaction::new(&case).unwrap();
        let s = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let w = case.evaluation_window();
        let run = |cancel: Option<&AtomicBool>| i.run_cancellable(120.0 / 3.6, s, w, 40.0, cancel);
        let whole = i.run(120.0 / 3.6, s, w, 40.0).unwrap();
        assert!(whole.time.len() > CANCEL_CHECK_STEPS);
        let unset = AtomicBool::new(false);
        assert_eq!(bits(&run(Some(&unset)).unwrap()), bits(&whole));
        let err = run(Some(&AtomicBool::new(true))).unwrap_err();
        assert_eq!(
            err,
            SolveError::Cancelled {
                time_s: CANCEL_CHECK_STEPS as f64 * 5e-4
            }
        );
    }

    /// A run (its rail partitioned) sees the same rail as the sequential run: its contact
    /// force agrees to rounding at the lowest and highest speeds (measured 8.2e-12 and 1.3e-11
    /// of the largest force, 1.0e-11 and 1.1e-11 before session 25's one-matrix form; 5.8e-12
    /// at 120 km/h; the rail's step itself is checked against the sequential solve in
    /// `solver::partitioned`). Wiring it wrongly (a separator's rows left out, the lanes'
    /// numbering) moves the force by percents.
    #[test]
    fn a_run_gives_the_sequential_run_to_rounding() {
        let case = Case::reference();
        let it = Interaction::new(&case).unwrap();
        for speed_kmh in [40.0, 250.0] {
            let settings = crate::simulation::newmark_settings(&case, speed_kmh).unwrap();
            let w = case.evaluation_window();
            let end = crate::simulation::statistics_end(&case, speed_kmh).unwrap();
            let a = it
                .run_sequential(speed_kmh / 3.6, settings, w, end)
                .unwrap();
            let b = it.run(speed_kmh / 3.6, settings, w, end).unwrap();
            let scale = a.contact_force.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
            let force = a.contact_force.iter().zip(&b.contact_force);
            let worst = force.fold(0.0_f64, |m, (x, y)| m.max((x - y).abs())) / scale;
            assert_eq!(a.contact_force.len(), b.contact_force.len());
            assert!(
                worst < 1e-9,
                "{speed_kmh} km/h: {worst:e} of the largest force"
            );
        }
    }

    /// Lock-step is an optimisation: every lane must give, bit for bit, the sequential run
    /// alone, with lanes that differ in rail, pantographs, speed, time step, length and end,
    /// and one that blows up.
    #[test]
    fn lockstep_runs_equal_runs_alone_bit_for_bit() {
        let base = short_line();
        let mut stiffer = base.clone();
        stiffer.rail.bending_stiffness *= 1.3;
        stiffer.pantograph.masses[0] *= 1.2;
        let mut two = base.clone();
        let mut trailing = base.pantograph.clone();
        trailing.distance = 20.0;
        two.trailing.push(trailing);
        let mut softer = base.clone();
        for s in &mut softer.supports {
            s.stiffness *= 0.7;
        }
        softer.pantograph.static_force *= 1.1;
        let cases = [base.clone(), stiffer, two, base, softer];
        let interactions: Vec<Interaction> =
            cases.iter().map(|c| Interaction::new(c).unwrap()).collect();
        let window = cases[0].evaluation_window();
        let avg = NewmarkSettings::average_acceleration;
        // Lane 3: a conditionally stable Newmark with too large a step blows up.
        let unstable = NewmarkSettings::new(2e-3, 0.5, 0.05).unwrap();
        let end = f64::INFINITY;
        // Lane `i` at `kmh` with average acceleration at `dt`, the window, to the line's end.
        let lane = |i: usize, kmh: f64, dt: f64| -> LockstepRun<'_> {
            (&interactions[i], kmh / 3.6, avg(dt).unwrap(), window, end)
        };
        fn with<'a>(
            mut run: LockstepRun<'a>,
            change: impl FnOnce(&mut LockstepRun<'a>),
        ) -> LockstepRun<'a> {
            change(&mut run);
            run
        }
        let runs: [LockstepRun<'_>; LANES] = [
            lane(0, 120.0, 5e-4),
            lane(1, 90.0, 5e-4),
            // Ends before the end of the line, as a study's run does.
            with(lane(2, 150.0, 4e-4), |r| r.4 = 47.5),
            (&interactions[3], 100.0 / 3.6, unstable, window, end),
            lane(4, 60.0, 5e-4),
            lane(0, 200.0, 2.5e-4),
            // Its own uplift window.
            with(lane(1, 120.0, 5e-4), |r| r.3 = (8.0, 40.0)),
            lane(4, 250.0, 5e-4),
        ];
        // All lanes, and a short group (3 runs and 5 spare lanes; one by one on a processor
        // where lock-step does not pay for 3).
        for group in [&runs[..], &runs[1..4]] {
            let together = Interaction::run_lockstep(group);
            assert_eq!(together.len(), group.len());
            for (&(i, v, s, w, e), got) in group.iter().zip(together) {
                match (i.run_sequential(v, s, w, e), got) {
                    (Ok(alone), Ok(got)) => assert_eq!(bits(&alone), bits(&got)),
                    (Err(alone), Err(got)) => assert_eq!(alone, got),
                    (alone, got) => panic!("alone {:?}, lock-step {:?}", alone.err(), got.err()),
                }
            }
        }
        assert!(
            Interaction::run_lockstep(&runs)[3].is_err(),
            "the last lane blows up"
        );
    }

    /// Runs on one rail share it in lock-step: the group stores the rail once when all lanes
    /// have it (`NewmarkLanes::is_shared`). Every lane must still give, bit for bit, the run
    /// alone: lanes with other pantographs at the same speed, at other speeds and with a
    /// second pantograph, in a group of one rail and in a group where only some lanes share a
    /// rail.
    #[test]
    fn lockstep_runs_on_one_rail_share_it_and_equal_runs_alone_bit_for_bit() {
        let base = short_line();
        let pantograph = |f: &dyn Fn(&mut Case)| {
            let mut c = base.clone();
            f(&mut c);
            c
        };
        let cases = [
            base.clone(),
            pantograph(&|c| c.pantograph.masses[0] *= 1.3),
            pantograph(&|c| c.pantograph.dampings[1] *= 0.5),
            pantograph(&|c| c.pantograph.static_force *= 1.2),
            pantograph(&|c| {
                let mut trailing = c.pantograph.clone();
                trailing.distance = 20.0;
                c.trailing.push(trailing);
            }),
            pantograph(&|c| c.rail.bending_stiffness *= 1.3),
        ];
        let interactions: Vec<Interaction> =
            cases.iter().map(|c| Interaction::new(c).unwrap()).collect();
        let window = cases[0].evaluation_window();
        let avg = NewmarkSettings::average_acceleration(5e-4).unwrap();
        let run = |i: usize, kmh: f64| (&interactions[i], kmh / 3.6, avg, window, f64::INFINITY);
        let one_rail = [
            run(0, 120.0),
            run(1, 120.0),
            run(2, 120.0),
            run(3, 90.0),
            run(4, 120.0),
            run(1, 150.0),
            run(3, 120.0),
            run(2, 150.0),
        ];
        let mixed = [
            run(5, 120.0),
            run(0, 120.0),
            run(1, 120.0),
            run(5, 90.0),
            run(2, 120.0),
        ];
        for (group, shared) in [(&one_rail[..], true), (&mixed[..], false)] {
            let systems: Vec<NewmarkSystem<'_>> = (0..LANES)
                .map(|l| {
                    let (i, _, s, _, _) = group[l.min(group.len() - 1)];
                    NewmarkSystem::at_rest(&i.rail.structure, s, i.standstill.clone()).unwrap()
                })
                .collect();
            let lanes = NewmarkLanes::new(std::array::from_fn(|l| &systems[l])).unwrap();
            assert_eq!(lanes.is_shared(), shared);
            let together = Interaction::run_lockstep(group);
            for (&(i, v, s, w, e), got) in group.iter().zip(together) {
                assert_eq!(
                    bits(&i.run_sequential(v, s, w, e).unwrap()),
                    bits(&got.unwrap())
                );
            }
        }
    }
}
