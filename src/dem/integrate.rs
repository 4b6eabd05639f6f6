//! Time integrators and the stability guard.
//!
//! * [`VelocityVerlet`] (the paper's inertial model) in LAMMPS' `fix nve` order: half kick,
//!   drift, forces (velocity-dependent terms — drag, contact dashpots — see the half-step
//!   velocity, as in LAMMPS), half kick.
//! * [`Overdamped`]: inertia dropped, v = F/(6πμR) with F every force but drag, explicit
//!   Euler in x. Legitimate when the drag relaxation time m/(6πμR) (4.3e-8 s for the paper's
//!   spheres) is short against the motion. A first-order system has no contact oscillation to
//!   damp, so the dashpot is left out (it would only rescale the contact's relaxation rate).
//!
//! The guard stops a run on a NaN, an overlap beyond a fraction of R, a speed beyond a bound, or
//! *chatter* — a contact whose force changes sign on many consecutive steps, the sign of a
//! step above the damped contact's limit even while velocities stay bounded — and names the
//! step, the particle and the stable-step estimates ([`StepEstimates`]).

use super::system::{ForceTerms, System};
use std::f64::consts::PI;

/// A time integrator.
pub trait Integrator: Send + Sync {
    fn name(&self) -> &'static str;
    /// The force terms it needs.
    fn terms(&self) -> ForceTerms;
    /// Advance `sys` by `dt` (its forces are current on entry and on exit).
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError>;
}

/// Velocity Verlet with drag and dashpots at the half-step velocity (LAMMPS `fix nve` +
/// `fix viscous`).
#[derive(Clone, Copy, Debug, Default)]
pub struct VelocityVerlet;

/// First-order overdamped dynamics, v = F / (6πμR).
#[derive(Clone, Copy, Debug, Default)]
pub struct Overdamped;

impl Integrator for VelocityVerlet {
    fn name(&self) -> &'static str {
        "verlet"
    }
    fn terms(&self) -> ForceTerms {
        ForceTerms { drag: true, contact_damping: true }
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let n = sys.p.len();
        for i in 0..n {
            let h = 0.5 * dt / sys.p.mass[i];
            for k in 0..3 {
                sys.p.v[k][i] += h * sys.f[i][k];
                sys.p.x[k][i] += dt * sys.p.v[k][i];
            }
        }
        wrap(sys);
        sys.update_list();
        sys.compute_forces(self.terms()).map_err(DemError::Mutual)?;
        for i in 0..n {
            let h = 0.5 * dt / sys.p.mass[i];
            for k in 0..3 {
                sys.p.v[k][i] += h * sys.f[i][k];
            }
        }
        Ok(())
    }
}

impl Integrator for Overdamped {
    fn name(&self) -> &'static str {
        "overdamped"
    }
    fn terms(&self) -> ForceTerms {
        ForceTerms { drag: false, contact_damping: false }
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        for i in 0..sys.p.len() {
            let g = 6.0 * PI * sys.inter.viscosity * sys.p.radius[i];
            for k in 0..3 {
                sys.p.v[k][i] = sys.f[i][k] / g;
                sys.p.x[k][i] += dt * sys.p.v[k][i];
            }
        }
        wrap(sys);
        sys.update_list();
        sys.compute_forces(self.terms()).map_err(DemError::Mutual)
    }
}

fn wrap(sys: &mut System) {
    for k in 0..3 {
        if sys.sbox.faces[k] == super::particles::Faces::Periodic {
            for i in 0..sys.p.len() {
                sys.p.x[k][i] = sys.sbox.wrap_position(k, sys.p.x[k][i]);
            }
        }
    }
}

/// The time scales that bound a stable step, s (for the smallest, lightest sphere).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StepEstimates {
    /// Drag relaxation m/(6πμR): the overdamped model's time scale; Verlet's drag term alone
    /// is stable below twice it.
    pub drag_relaxation_s: f64,
    /// √(m/k_n): the contact's natural time; an undamped pair is stable for dt < 2√(m_eff/k_n).
    pub contact_time_s: f64,
    /// The highest mode of a long contact chain without damping, dt < 2/ω_max = √(m/k_n).
    pub chain_verlet_s: f64,
    /// The damped chain's highest decay rate λ = (4c_n + 6πμR)/m: above dt = 1/λ the contact
    /// velocities alternate in sign from step to step (chatter), above 2/λ they grow.
    pub chain_chatter_s: f64,
    /// The overdamped model's explicit limit on a long chain, dt < 2·6πμR/(4k_n).
    pub overdamped_chain_s: f64,
}

impl StepEstimates {
    pub fn of(sys: &System) -> Self {
        let (mut m, mut r) = (f64::INFINITY, 0.0);
        for i in 0..sys.p.len() {
            if sys.p.mass[i] < m {
                m = sys.p.mass[i];
                r = sys.p.radius[i];
            }
        }
        let kn = sys.inter.contact.kn;
        let gamma = 6.0 * PI * sys.inter.viscosity * r;
        let c = sys.inter.contact.damping(0.5 * m);
        StepEstimates {
            drag_relaxation_s: m / gamma,
            contact_time_s: (m / kn).sqrt(),
            chain_verlet_s: (m / kn).sqrt(),
            chain_chatter_s: m / (4.0 * c + gamma),
            overdamped_chain_s: 2.0 * gamma / (4.0 * kn),
        }
    }
}

/// Limits of the stability guard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardParams {
    /// Stop when an overlap exceeds this fraction of the smaller radius.
    pub max_overlap: f64,
    /// Stop when a contact's force flips sign on this many consecutive steps.
    pub chatter_steps: u32,
    /// Stop when a speed exceeds this, m/s (∞: off).
    pub max_speed: f64,
    /// Check every this many steps (NaN and overlap are checked every step).
    pub enabled: bool,
}

impl Default for GuardParams {
    fn default() -> Self {
        GuardParams { max_overlap: 0.1, chatter_steps: 8, max_speed: f64::INFINITY, enabled: true }
    }
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DemError {
    #[error("{0}")]
    Mutual(#[from] super::mutual::MutualError),
    #[error(
        "unstable at step {step} (t = {time:.4e} s): {what} at particle {particle}; dt = {dt:.3e} s against the stable-step estimates {estimates}"
    )]
    Unstable { step: u64, time: f64, particle: usize, what: String, dt: f64, estimates: String },
}

impl GuardParams {
    /// Check the state after a step; `Err` names what was crossed.
    pub fn check(&self, sys: &System, step: u64, dt: f64) -> Result<(), DemError> {
        if !self.enabled {
            return Ok(());
        }
        let fail = |particle: usize, what: String| {
            let e = StepEstimates::of(sys);
            Err(DemError::Unstable {
                step,
                time: step as f64 * dt,
                particle,
                what,
                dt,
                estimates: format!(
                    "drag relaxation m/(6πμR) = {:.3e} s, √(m/k_n) = {:.3e} s, chain chatter m/(4c_n + 6πμR) = {:.3e} s, overdamped chain 2·6πμR/(4k_n) = {:.3e} s",
                    e.drag_relaxation_s, e.contact_time_s, e.chain_chatter_s, e.overdamped_chain_s
                ),
            })
        };
        for i in 0..sys.p.len() {
            let bad = (0..3).any(|k| !sys.p.x[k][i].is_finite() || !sys.p.v[k][i].is_finite() || !sys.f[i][k].is_finite());
            if bad {
                return fail(i, "a position, velocity or force is not finite".into());
            }
        }
        let st = &sys.stats;
        if st.max_overlap_ratio > self.max_overlap {
            return fail(
                st.max_overlap_particle,
                format!("overlap {:.3} R exceeds the limit {:.3} R", st.max_overlap_ratio, self.max_overlap),
            );
        }
        if st.worst_run.2 >= self.chatter_steps {
            let (i, j, run) = st.worst_run;
            let with = if j == usize::MAX { "a wall".to_string() } else { format!("particle {j}") };
            return fail(
                i,
                format!(
                    "contact chatter: its force against {with} changed sign on {run} consecutive steps ({} contacts flipped this step)",
                    st.flips
                ),
            );
        }
        if self.max_speed.is_finite() {
            for i in 0..sys.p.len() {
                let v2: f64 = (0..3).map(|k| sys.p.v[k][i].powi(2)).sum();
                if v2.sqrt() > self.max_speed {
                    return fail(i, format!("speed {:.3e} m/s exceeds the bound {:.3e} m/s", v2.sqrt(), self.max_speed));
                }
            }
        }
        Ok(())
    }
}
