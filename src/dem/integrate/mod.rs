//! Time integrators and the stability guard.
//!
//! * [`VelocityVerlet`] (the paper's inertial model) in LAMMPS' `fix nve` order: half kick,
//!   drift, forces (velocity-dependent terms — drag, contact dashpots — see the half-step
//!   velocity, as in LAMMPS), half kick.
//! * [`Overdamped`]: inertia dropped, v = F/(6πμR) with F every force but drag, explicit
//!   Euler in x. Legitimate when the drag relaxation time m/(6πμR) (4.3e-8 s for the paper's
//!   spheres) is short against the motion. A first-order system has no contact oscillation to
//!   damp, so the dashpot is left out (it would only rescale the contact's relaxation rate).
//! * [`OverdampedImplicit`]: the same dynamics with the contact forces at the end of the step
//!   ([`crate::dem::implicit`]), so the contacts no longer bound the step: implicit Euler
//!   ([`Scheme::Euler`]), with Heun's corrector on the explicit forces ([`Scheme::Heun`]), or the
//!   second-order backward difference with the explicit forces extrapolated ([`Scheme::Bdf2`]).
//!
//! The guard stops a run on a NaN, an overlap beyond a fraction of R, a speed beyond a bound (and
//! always a step longer than half the lists' skin), or *chatter* — a contact whose force
//! changes sign on many consecutive steps, the sign of a step above the damped contact's limit
//! even while velocities stay bounded — and names the step, the particle and the stable-step
//! estimates ([`StepEstimates`]).

mod adaptive;
mod guard;
mod limits;
mod overdamped;
mod overdamped_implicit;
#[cfg(test)]
mod tests;
mod verlet;

pub use adaptive::*;
pub use guard::*;
pub use limits::*;
pub use overdamped::*;
pub use overdamped_implicit::*;
pub use verlet::*;

use crate::dem::implicit::{self, ContactSolveError, ContactSolveParams};
use crate::dem::system::{ForceTerms, System};
use std::f64::consts::PI;

/// A time integrator.
pub trait Integrator: Send + Sync {
    fn name(&self) -> &'static str;
    /// The force terms it needs.
    fn terms(&self) -> ForceTerms;
    /// Advance `sys` by `dt` (its forces are current on entry and on exit).
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError>;
}

/// How [`OverdampedImplicit`] takes the explicit forces Fᵉ (dipoles, the field's gradient)
/// into a step; the contacts are always at the step's end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scheme {
    /// Implicit–explicit Euler, γ(xⁿ⁺¹ − xⁿ)/h = Fᵉ(xⁿ) + Fᶜ(xⁿ⁺¹): first order, one solve and
    /// one pair sum per step.
    #[default]
    Euler,
    /// Heun's predictor–corrector on Fᵉ: second order in it (the contacts stay implicit Euler,
    /// so a step that closes or slides along a contact is first order), two solves and one pair
    /// sum per step (the corrector's magnetic forces, at the predicted positions, start the next
    /// step, so `System::f`'s magnetic part, and mutual moments, are theirs: O(dt²) from the new
    /// positions').
    Heun,
    /// The second-order backward difference with Fᵉ extrapolated (SBDF2, Ascher, Ruuth &
    /// Wetton 1995): γ(3xⁿ⁺¹ − 4xⁿ + xⁿ⁻¹)/(2h) = 2Fᵉ(xⁿ) − Fᵉ(xⁿ⁻¹) + Fᶜ(xⁿ⁺¹). Second order
    /// in both parts, L-stable in the contacts, and like Euler one solve and one pair sum per
    /// step: the same convex problem with γ/h → 3γ/(2h) and Fᵉ → 2Fᵉⁿ − Fᵉⁿ⁻¹ + γ(xⁿ − xⁿ⁻¹)/(2h).
    /// Its first step, and any step whose h differs from the last one's, is an Euler step.
    Bdf2,
}

/// x += u, v = u/dt.
fn move_by(sys: &mut System, u: &[[f64; 3]], dt: f64) {
    for (i, u) in u.iter().enumerate() {
        for k in 0..3 {
            sys.p.x[k][i] += u[k];
            sys.p.v[k][i] = u[k] / dt;
        }
    }
}

fn wrap(sys: &mut System) {
    for k in 0..3 {
        if sys.sbox.faces[k] == crate::dem::model::particles::Faces::Periodic {
            for i in 0..sys.p.len() {
                sys.p.x[k][i] = sys.sbox.wrap_position(k, sys.p.x[k][i]);
            }
        }
    }
}
