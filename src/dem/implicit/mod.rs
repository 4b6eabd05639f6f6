//! Implicit contacts for the overdamped model: one linearly implicit Euler step.
//!
//! The explicit overdamped step x ← x + h F(x)/γ is bounded by the contact stiffness: a long
//! chain alternates above h = γ/(4k_n) and diverges above 2γ/(4k_n), 2.9e-8 s for the paper's
//! spheres ([`crate::dem::integrate::ModeLimits`]), while the chains form over milliseconds. Here the
//! contact forces are taken at the *end* of the step and everything else (dipoles, the field's
//! gradient) at its start:
//!
//! γᵢ uᵢ / h = Fᵉᵢ(xⁿ) + Fᶜᵢ(xⁿ + u),   xⁿ⁺¹ = xⁿ + u,
//!
//! with each contact's gap linearised about xⁿ along its present normal n̂ (from j to i):
//! g_c(u) = g⁰_c − n̂·(uᵢ − uⱼ), a wall's g⁰ − s·uᵢₖ, and the force k_n·max(0, g_c) — a spring
//! that never pulls. That is the stationarity condition of the convex, piecewise quadratic
//!
//! Φ(u) = Σᵢ γᵢ|uᵢ|²/(2h) − Fᵉ·u + Σ_c ½ k_n max(0, g_c(u))²,
//!
//! so the step has exactly one solution for every h: it cannot chatter or blow up through the
//! contacts, and an equilibrium of the forces (k_n g = the magnetic pull) is its fixed point
//! whatever h. What bounds h instead is the explicit part: its accuracy, and the magnetic
//! forces' own stiffness (near 8e-6 s for the paper's spheres). A step may also not carry a
//! sphere beyond half the lists' skin, or a contact could be missed
//! (`integrate::DemError::StepTooLong`).
//!
//! Φ is a sum over the connected parts of the contact candidates' graph, so [`solve`](fn@solve) minimises
//! each part on its own, the parts spread over the helper team ([`crate::dem::team`]; each part's
//! solve is serial and its own, so the result does not depend on the threads). Over the paper's
//! 8 ms run by the adaptive step at 200× its dt, a solve's 1000 spheres fall in 29 parts on
//! average, the largest of 176 spheres and the next of 104.
//!
//! A part is minimised by Newton's method on the active set (contacts with g_c(u) > 0). Each
//! Newton system (D + k_n Σ_active a aᵀ) δ = R is solved exactly by a block LDLᵀ of the sphere
//! graph ([`crate::dem::implicit::ldl`], [`Linear::Cholesky`]; the factor is kept while the matrix is the same)
//! or by conjugate gradients with a 3×3 block Jacobi preconditioner ([`Linear::Cg`]). An exact
//! line search on Φ (by its slope) makes it converge from any start; on the right active set one
//! exact Newton step is the answer. It is warm-started from the last step's displacement. The
//! residual R = Fᵉ + Fᶜ(u) − γu/h is the force balance that is left, N; a part's solve stops
//! when its ‖R‖ ≤ `rel_tol`·(‖Fᵉ‖ + ‖Fᶜ(u)‖) on its own spheres (then the whole problem meets
//! the same bound: see [`solve`](fn@solve)) and fails with [`ContactSolveError`] otherwise.

pub mod ldl;
mod partition;
mod solve;
#[cfg(test)]
mod tests;

pub use partition::*;
pub use solve::*;

use crate::dem::implicit::ldl::{B3, BlockLdl, inverse_spd, mv};
use crate::dem::model::particles::Vec3;

/// Parameters of the implicit contact solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSolveParams {
    /// Stop when ‖R‖₂ ≤ rel_tol · (‖Fᵉ‖₂ + ‖Fᶜ‖₂).
    pub rel_tol: f64,
    pub max_newton: u32,
    /// Conjugate-gradient iterations per Newton step.
    pub max_cg: u32,
    /// How each Newton system is solved.
    pub linear: Linear,
}

/// The Newton systems' solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Linear {
    /// Block LDLᵀ ([`crate::dem::implicit::ldl`]) on the graph of all contact candidates, analysed once per
    /// list build: exact, so a Newton step on the right active set is the last.
    Cholesky,
    /// Conjugate gradients with a 3×3 block Jacobi preconditioner, each to 10⁻³ of ‖R‖.
    Cg,
}

impl Default for ContactSolveParams {
    fn default() -> Self {
        ContactSolveParams { rel_tol: 1e-9, max_newton: 40, max_cg: 3000, linear: Linear::Cholesky }
    }
}

/// What the last solve took.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactSolveInfo {
    pub newton: u32,
    pub cg: u32,
    /// ‖R‖₂ at the end, N, and the tolerance it met, N.
    pub residual_n: f64,
    pub tol_n: f64,
    /// Contacts (spheres and walls) closed at the solution.
    pub active: usize,
}

/// The solve did not converge.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "implicit contact solve did not converge: ‖R‖ = {residual_n:.3e} N after {newton} Newton steps ({cg} CG iterations), tolerance {tol_n:.3e} N; {why}"
)]
pub struct ContactSolveError {
    pub newton: u32,
    pub cg: u32,
    pub residual_n: f64,
    pub tol_n: f64,
    pub why: String,
}

/// A sphere–sphere contact candidate: the gap along n̂ (from j to i) at the step's start, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGap {
    pub i: u32,
    pub j: u32,
    pub n: Vec3,
    pub g0: f64,
}

/// A sphere–wall candidate: g = g0 − s·uᵢ along axis k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallGap {
    pub i: u32,
    pub k: u8,
    pub s: f64,
    pub g0: f64,
}

/// One step's problem: Φ(u) of the module docs.
pub struct Problem<'a> {
    /// γᵢ/h per sphere, kg/s².
    pub d: &'a [f64],
    /// The explicit forces Fᵉ, N.
    pub fe: &'a [Vec3],
    pub pairs: &'a [PairGap],
    pub walls: &'a [WallGap],
    /// k_n, N/m.
    pub kn: f64,
    /// Names (d, pairs, walls, kn): problems with the same nonzero id have the same Newton
    /// matrix on the same active set, so a factor made for one serves the other (0: never).
    pub matrix_id: u64,
}

/// Buffers kept between steps: the candidate graph's connected parts, each with its own.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    parts: Partition,
}

/// The buffers of one connected problem's solve ([`solve_connected`]).
#[derive(Clone, Debug, Default)]
struct PartWork {
    r: Vec<Vec3>,
    delta: Vec<Vec3>,
    gaps: Vec<[f64; 2]>,
    cg_r: Vec<Vec3>,
    cg_z: Vec<Vec3>,
    cg_p: Vec<Vec3>,
    cg_q: Vec<Vec3>,
    pre: Vec<B3>,
    active_pairs: Vec<u32>,
    active_walls: Vec<u32>,
    direct: Direct,
}

/// A step's buffers, kept in the [`System`](crate::dem::system::System) between steps.
#[derive(Clone, Debug, Default)]
pub struct StepState {
    ws: Workspace,
    pub(crate) pairs: Vec<PairGap>,
    pub(crate) walls: Vec<WallGap>,
    pub(crate) d: Vec<f64>,
    /// Fᵉ of the step, N.
    pub fe: Vec<Vec3>,
    /// The step's displacement, m (its solve's warm start on entry).
    pub u: Vec<Vec3>,
    /// What the last solve took.
    pub last: Option<ContactSolveInfo>,
    /// Counts linearisations: the id of the present one's Newton matrices.
    pub(crate) generation: u64,
    /// The corrector's scratch: the start positions, and the magnetic forces at the predicted
    /// ones (the next step's start forces).
    pub x0: [Vec<f64>; 3],
    pub magnetic: Vec<Vec3>,
    /// Heun's predicted displacement (its difference from the corrected one is the error
    /// estimate of the adaptive step).
    pub u_pred: Vec<Vec3>,
    /// The adaptive step's: the forces at a substep's start (restored when it is taken
    /// again), the next substep's length, s, and the substeps taken and taken again.
    pub f_start: Vec<Vec3>,
    pub next_dt: Option<f64>,
    /// The last substep's length, s: the velocities are its displacement over it, which the
    /// guard's reach bound must use rather than the whole step.
    pub last_substep: Option<f64>,
    pub substeps: u64,
    pub rejected: u64,
    pub(crate) scratch: Vec<Vec3>,
    /// The last step's, for `Scheme::Bdf2` (`None` before its first step).
    pub history: Option<Bdf2History>,
}

/// What a second-order backward-difference step needs of the step before it.
#[derive(Clone, Debug, Default)]
pub struct Bdf2History {
    /// Its length, s: a step of another length starts again with Euler.
    pub dt: f64,
    /// Its explicit forces Fᵉ(xⁿ⁻¹), N, and its displacement xⁿ − xⁿ⁻¹, m.
    pub fe: Vec<Vec3>,
    pub u: Vec<Vec3>,
}

/// Turn the Euler problem [`linearize`](crate::dem::integrate::linearize) left in `st` (γ/h, Fᵉ(xⁿ)) into the second-order
/// backward difference's: γ/h → 3γ/(2h) and Fᵉ → 2Fᵉ(xⁿ) − Fᵉ(xⁿ⁻¹) + γ(xⁿ − xⁿ⁻¹)/(2h), with
/// the last step's forces and displacement from `h` (its length must be this step's). The
/// displacement u = xⁿ⁺¹ − xⁿ that minimises the new Φ then solves
/// γ(3xⁿ⁺¹ − 4xⁿ + xⁿ⁻¹)/(2h) = 2Fᵉ(xⁿ) − Fᵉ(xⁿ⁻¹) + Fᶜ(xⁿ⁺¹).
pub fn fold_bdf2(st: &mut StepState, h: &Bdf2History) {
    for (((f, d), fp), up) in st.fe.iter_mut().zip(st.d.iter_mut()).zip(&h.fe).zip(&h.u) {
        let half = 0.5 * *d;
        for k in 0..3 {
            f[k] = 2.0 * f[k] - fp[k] + half * up[k];
        }
        *d *= 1.5;
    }
}

/// Solve the linearised step in `st` with its present `fe` into `st.u` (warm start: `st.u`).
pub fn solve_linearized(st: &mut StepState, kn: f64, params: &ContactSolveParams) -> Result<ContactSolveInfo, ContactSolveError> {
    let pb = Problem { d: &st.d, fe: &st.fe, pairs: &st.pairs, walls: &st.walls, kn, matrix_id: st.generation };
    let info = solve(&pb, &mut st.u, params, &mut st.ws)?;
    st.last = Some(info);
    Ok(info)
}
