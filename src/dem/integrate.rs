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
//!   ([`super::implicit`]), so the contacts no longer bound the step: implicit Euler
//!   ([`Scheme::Euler`]), with Heun's corrector on the explicit forces ([`Scheme::Heun`]), or the
//!   second-order backward difference with the explicit forces extrapolated ([`Scheme::Bdf2`]).
//!
//! The guard stops a run on a NaN, an overlap beyond a fraction of R, a speed beyond a bound (and
//! always a step longer than half the lists' skin), or *chatter* — a contact whose force
//! changes sign on many consecutive steps, the sign of a step above the damped contact's limit
//! even while velocities stay bounded — and names the step, the particle and the stable-step
//! estimates ([`StepEstimates`]).

use super::implicit::{self, ContactSolveError, ContactSolveParams};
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

/// The overdamped dynamics with the contacts implicit and the rest explicit
/// ([`super::implicit`]): no contact limit on the step.
#[derive(Clone, Copy, Debug, Default)]
pub struct OverdampedImplicit {
    pub params: ContactSolveParams,
    pub scheme: Scheme,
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

impl Integrator for VelocityVerlet {
    fn name(&self) -> &'static str {
        "verlet"
    }
    fn terms(&self) -> ForceTerms {
        ForceTerms { drag: true, contact_damping: true }
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        kick_drift(sys, dt);
        wrap(sys);
        sys.update_list();
        sys.compute_forces(self.terms()).map_err(DemError::Mutual)?;
        kick(sys, dt);
        Ok(())
    }
}

/// `$name(sys, dt)` runs `$body(sys, dt)` compiled with AVX (`$avx`) where the CPU has it,
/// else as it is: the integrator's loops over the spheres then run four lanes where the
/// baseline build has two. The same operations (a division, products and sums, no fused
/// multiply-adds: Rust fuses none unasked and AVX has none), so the same bits. In one process
/// (4 d, 200-step pieces alternating, 30 each, twice; fast build, busy host) both Verlet
/// halves so: first quartiles 62.6 / 61.1 µs a step against 64.8 / 62.8, medians 65.1 / 63.6
/// against 67.1 / 67.8 (each half's division, one per sphere, is most of its time). (A
/// closure handed to one AVX function was not inlined into it, so kept two lanes.)
macro_rules! with_avx {
    ($(#[$doc:meta])* $name:ident, $avx:ident, $body:ident) => {
        $(#[$doc])*
        fn $name(sys: &mut System, dt: f64) {
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX.
                return unsafe { $avx(sys, dt) };
            }
            $body(sys, dt)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn $avx(sys: &mut System, dt: f64) {
            $body(sys, dt)
        }
    };
}

with_avx!(
    /// Velocity Verlet's first half: v += (dt/2m)·f, then x += dt·v, one sphere at a time (the
    /// factor formed per sphere, no buffer); with AVX where the CPU has it.
    kick_drift,
    kick_drift_avx,
    kick_drift_loop
);

with_avx!(
    /// Velocity Verlet's second half: v += (dt/2m)·f; with AVX where the CPU has it.
    kick,
    kick_avx,
    kick_loop
);

#[inline(always)]
fn kick_drift_loop(sys: &mut System, dt: f64) {
    let n = sys.p.len();
    let (m, f) = (&sys.p.mass[..n], &sys.f[..n]);
    let ([x, y, z], [vx, vy, vz]) = (&mut sys.p.x, &mut sys.p.v);
    let (x, y, z, vx, vy, vz) = (&mut x[..n], &mut y[..n], &mut z[..n], &mut vx[..n], &mut vy[..n], &mut vz[..n]);
    for i in 0..n {
        let h = 0.5 * dt / m[i];
        vx[i] += h * f[i][0];
        x[i] += dt * vx[i];
        vy[i] += h * f[i][1];
        y[i] += dt * vy[i];
        vz[i] += h * f[i][2];
        z[i] += dt * vz[i];
    }
}

#[inline(always)]
fn kick_loop(sys: &mut System, dt: f64) {
    let n = sys.p.len();
    let (m, f) = (&sys.p.mass[..n], &sys.f[..n]);
    let [vx, vy, vz] = &mut sys.p.v;
    let (vx, vy, vz) = (&mut vx[..n], &mut vy[..n], &mut vz[..n]);
    for i in 0..n {
        let h = 0.5 * dt / m[i];
        vx[i] += h * f[i][0];
        vy[i] += h * f[i][1];
        vz[i] += h * f[i][2];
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

impl Integrator for OverdampedImplicit {
    fn name(&self) -> &'static str {
        match self.scheme {
            Scheme::Euler => "overdamped-implicit",
            Scheme::Heun => "overdamped-implicit-heun",
            Scheme::Bdf2 => "overdamped-implicit-bdf2",
        }
    }
    /// As [`Overdamped`]: every force but drag, contacts without dashpot (the step takes the
    /// contact part out again and treats it implicitly).
    fn terms(&self) -> ForceTerms {
        Overdamped.terms()
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let mut st = std::mem::take(&mut sys.implicit);
        let r = self.advance(sys, dt, &mut st);
        sys.implicit = st;
        r?;
        self.finish(sys, dt)
    }
}

/// [`OverdampedImplicit`] with Heun's scheme, each step of `dt` taken in as many substeps as its
/// error estimate asks for: the difference between the predictor (Euler) and the corrector
/// (Heun) displacement, the local error of the Euler step, at most `tol` of a sphere's radius
/// for every sphere. The corrector's step is kept (local extrapolation). After each substep
/// the longest next one is 0.9 h (tol/err)^½ (Euler's local error grows as h²), within 0.2 to
/// 2 times the last, and what is left of `dt` is split into equal substeps no longer than that;
/// a substep whose error is above `tol`, or that would carry a sphere beyond half the lists'
/// skin, is taken again shorter (0.2 to 0.9 times) from the same state. The substep
/// is kept from one call to the next, so a run of steps of `dt` takes long substeps while the
/// scene is quiet and short ones through the snaps of spheres into contact.
#[derive(Clone, Copy, Debug)]
pub struct AdaptiveHeun {
    pub params: ContactSolveParams,
    /// The error allowed per substep, as a fraction of each sphere's radius.
    pub tol: f64,
    /// The shortest substep allowed, as a fraction of `dt`: below it the step fails
    /// ([`DemError::StepUnderflow`]).
    pub min_fraction: f64,
}

impl AdaptiveHeun {
    /// The tolerance of [`Default`], a fraction of R per substep.
    pub const DEFAULT_TOL: f64 = 1e-3;
}

impl Default for AdaptiveHeun {
    fn default() -> Self {
        AdaptiveHeun { params: ContactSolveParams::default(), tol: Self::DEFAULT_TOL, min_fraction: 1e-4 }
    }
}

impl Integrator for AdaptiveHeun {
    fn name(&self) -> &'static str {
        "overdamped-implicit-adaptive"
    }
    fn terms(&self) -> ForceTerms {
        Overdamped.terms()
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let heun = OverdampedImplicit { params: self.params, scheme: Scheme::Heun };
        let min_h = self.min_fraction * dt;
        let mut left = dt;
        let mut h = sys.implicit.next_dt.filter(|&h| h > 0.0).unwrap_or(dt).min(dt);
        loop {
            // What is left of dt in equal substeps no longer than h (a remainder below a
            // millionth of dt is taken with the last), so that no sliver of a substep follows a
            // long one.
            let parts = (left / h * (1.0 - 1e-6)).ceil().max(1.0);
            let last = parts == 1.0;
            let h_try = if last { left } else { left / parts };
            let mut st = std::mem::take(&mut sys.implicit);
            st.f_start.clone_from(&sys.f);
            let r = heun.advance(sys, h_try, &mut st);
            // The substep that would just meet tol (Euler's local error ∝ h², so the
            // estimate scales as h_try² whatever h_try was cut to).
            let (err, ideal) = match r {
                Ok(e) => {
                    let e = e.unwrap_or(0.0);
                    (e, if e > 0.0 { 0.9 * h_try * (self.tol / e).sqrt() } else { f64::INFINITY })
                }
                Err(DemError::StepTooLong { .. }) => (f64::INFINITY, 0.5 * h_try),
                Err(e) => {
                    sys.implicit = st;
                    return Err(e);
                }
            };
            if err <= self.tol {
                st.substeps += 1;
                st.last_substep = Some(h_try);
                sys.implicit = st;
                heun.finish(sys, h_try)?;
                left -= h_try;
                h = ideal.clamp(0.2 * h, 2.0 * h).min(dt);
                if last {
                    sys.implicit.next_dt = Some(h);
                    return Ok(());
                }
            } else {
                // Back to the substep's start: the positions are (the predictor put them back),
                // the forces are not.
                st.rejected += 1;
                sys.f.clone_from(&st.f_start);
                sys.implicit = st;
                h = ideal.clamp(0.2 * h_try, 0.9 * h_try);
                // (A NaN estimate makes h NaN: that stops here too, rather than retrying forever.)
                if !(h >= min_h) {
                    return Err(DemError::StepUnderflow { dt: h, min_dt: min_h, step: dt, done: dt - left, err, tol: self.tol });
                }
            }
        }
    }
}

impl OverdampedImplicit {
    /// Solve one step into `sys.implicit.u` without moving `sys` (whose forces may then be the
    /// predictor's: [`Self::finish`] or a restore follows). For Heun, returns the largest
    /// difference between the predictor's and the corrector's displacement of a sphere as a
    /// fraction of its radius: the local error of the Euler step, an estimate of the step's.
    fn advance(&self, sys: &mut System, dt: f64, st: &mut implicit::StepState) -> Result<Option<f64>, DemError> {
        if self.scheme == Scheme::Bdf2 {
            self.advance_bdf2(sys, dt, st)?;
            return Ok(None);
        }
        implicit::linearize(sys, dt, st);
        self.solve_covered(sys, st, |sys, st| implicit::linearize(sys, dt, st), dt)?;
        if self.scheme != Scheme::Heun {
            return Ok(None);
        }
        // Heun on Fᵉ: its value at the predicted positions, averaged with the start's, in a
        // second solve linearised at the start (warm: the predicted step).
        for k in 0..3 {
            st.x0[k].clone_from(&sys.p.x[k]);
        }
        st.u_pred.clone_from(&st.u);
        move_by(sys, &st.u, dt);
        wrap(sys);
        sys.update_list();
        let predicted = sys.magnetic_forces().map_err(DemError::Mutual);
        for k in 0..3 {
            sys.p.x[k].clone_from(&st.x0[k]);
        }
        predicted?;
        st.magnetic.clone_from(&sys.f);
        for (a, b) in st.fe.iter_mut().zip(&sys.f) {
            for k in 0..3 {
                a[k] = 0.5 * (a[k] + b[k]);
            }
        }
        // Fᵉ stays averaged if the lists are rebuilt: only the gaps are taken again.
        self.solve_covered(sys, st, implicit::regap, dt)?;
        let err =
            st.u.iter()
                .zip(&st.u_pred)
                .zip(&sys.p.radius)
                .map(|((a, b), r)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() / r)
                .fold(0.0, f64::max);
        Ok(Some(err))
    }

    /// Move `sys` by the step [`Self::advance`] solved, and take the forces at the new positions.
    fn finish(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let u = std::mem::take(&mut sys.implicit.u);
        move_by(sys, &u, dt);
        sys.implicit.u = u;
        wrap(sys);
        sys.update_list();
        if self.scheme == Scheme::Heun {
            // The corrector's magnetic forces, at the predicted positions, stand for those at
            // the new ones (which differ by O(dt²)): one pair sum per step, still second order.
            let m = std::mem::take(&mut sys.implicit.magnetic);
            sys.forces_with_magnetic(&m, self.terms());
            sys.implicit.magnetic = m;
            Ok(())
        } else {
            sys.compute_forces(self.terms()).map_err(DemError::Mutual)
        }
    }

    /// One [`Scheme::Bdf2`] step: an Euler step's problem with the last step's Fᵉ and
    /// displacement folded in (`implicit::Bdf2History`), or a plain Euler step without them.
    fn advance_bdf2(&self, sys: &mut System, dt: f64, st: &mut implicit::StepState) -> Result<(), DemError> {
        let history = st.history.take().filter(|h| h.dt == dt && h.fe.len() == sys.p.len());
        let linearize = |sys: &System, st: &mut implicit::StepState| {
            implicit::linearize(sys, dt, st);
            if let Some(h) = &history {
                implicit::fold_bdf2(st, h);
            }
        };
        implicit::linearize(sys, dt, st);
        let fe_now = st.fe.clone();
        if let Some(h) = &history {
            implicit::fold_bdf2(st, h);
        }
        // A rebuild re-linearises at the same positions: the same Fᵉ(xⁿ), the same history.
        self.solve_covered(sys, st, linearize, dt)?;
        let mut h = history.unwrap_or_default();
        h.dt = dt;
        h.fe = fe_now;
        h.u.clone_from(&st.u);
        st.history = Some(h);
        Ok(())
    }

    /// Solve the linearised step in `st`. If it leaves the lists' cover (`covered`), their
    /// contact candidates may miss a contact it closes: rebuild them at the present positions,
    /// `relinearize`, and solve once more; if the step itself is longer than half the skin, stop.
    fn solve_covered(
        &self,
        sys: &mut System,
        st: &mut implicit::StepState,
        relinearize: impl Fn(&System, &mut implicit::StepState),
        dt: f64,
    ) -> Result<(), DemError> {
        let kn = sys.inter.contact.kn;
        implicit::solve_linearized(st, kn, &self.params)?;
        if covered(sys, st, dt).is_err() {
            sys.rebuild_lists();
            relinearize(sys, st);
            implicit::solve_linearized(st, kn, &self.params)?;
            covered(sys, st, dt)?;
        }
        Ok(())
    }
}

/// Whether the step `st.u` keeps every sphere within half the lists' skin of where they were
/// built (so their contact candidates hold every contact it can close).
fn covered(sys: &System, st: &implicit::StepState, dt: f64) -> Result<(), DemError> {
    let (particle, moved) = sys.list.reach_after(&sys.p, &sys.sbox, &st.u);
    let half_skin = 0.5 * sys.list.skin;
    if moved <= half_skin {
        return Ok(());
    }
    let step = st.u[particle];
    let step_m = (step[0] * step[0] + step[1] * step[1] + step[2] * step[2]).sqrt();
    Err(DemError::StepTooLong { particle, moved, step_m, half_skin, dt })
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
        if sys.sbox.faces[k] == super::particles::Faces::Periodic {
            for i in 0..sys.p.len() {
                sys.p.x[k][i] = sys.sbox.wrap_position(k, sys.p.x[k][i]);
            }
        }
    }
}

/// Whether no value of `s` is a NaN or an infinity, without a branch per value: x·0 is ±0
/// for a finite x and NaN otherwise, and the comparisons with 0 are ANDed in eight lanes (the
/// compiler vectorises them with the baseline's SSE2, which has no 64-bit integer compare for
/// the exponent bits).
pub fn all_finite(s: &[f64]) -> bool {
    let (chunks, rest) = s.as_chunks::<8>();
    let mut ok = [true; 8];
    for c in chunks {
        for k in 0..8 {
            ok[k] &= c[k] * 0.0 == 0.0;
        }
    }
    ok.iter().all(|&o| o) && rest.iter().all(|x| x * 0.0 == 0.0)
}

/// The largest of `vx[i]² + vy[i]² + vz[i]²` (0 for no spheres), in four lanes (vectorised
/// like [`all_finite`]; with both, the guard's check at 1000 spheres: 2.5 µs against 3.2 before);
/// a NaN is passed over (the finite check comes first).
fn max_speed2(vx: &[f64], vy: &[f64], vz: &[f64]) -> f64 {
    let n = vx.len().min(vy.len()).min(vz.len());
    let (vx, vy, vz) = (&vx[..n], &vy[..n], &vz[..n]);
    let speed2 = |i: usize| vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    let mut top = [0.0f64; 4];
    let quads = n / 4;
    for q in 0..quads {
        for k in 0..4 {
            let s = speed2(4 * q + k);
            top[k] = if s > top[k] { s } else { top[k] };
        }
    }
    (4 * quads..n).map(speed2).chain(top).fold(0.0, |m, s| if s > m { s } else { m })
}

/// The step limits of one linearised contact mode, s.
///
/// **Derivation.** Near equilibrium the contacts of a cluster of equal spheres (mass m, drag
/// γ = 6πμR) are linear springs k_n and dashpots c_n, so m ẍ = −k_n K x − (c_n C + γ I) ẋ with K
/// and C the contact graphs' weighted Laplacians. Where C and K share their highest mode (a
/// straight chain, exactly; walls only approximately), that mode obeys
/// ẍ = −ω² x − λ ẋ with ω² = μ_k k_n/m and λ = (μ_c c_n + γ)/m, μ_k and μ_c the mode's
/// eigenvalues of K and C. Here c_n is the sphere–sphere dashpot ξ·2√(k_n m/2); a wall contact
/// has c = ξ·2√(k_n m) = √2 c_n, which enters μ_c with weight √2.
///
/// *Velocity Verlet* in LAMMPS' order (forces at the half-step velocity) is the leapfrog
/// v_{n+½} = v_{n−½} + h(−ω² x_n − λ v_{n−½}), x_{n+1} = x_n + h v_{n+½}. Eliminating v,
/// x_{n+1} − (2 − L − Ω²) x_n + (1 − L) x_{n−1} = 0 with L = λh, Ω = ωh, so the roots obey
/// z² − (2 − L − Ω²) z + (1 − L) = 0. The Jury conditions (|1 − L| < 1, P(1) = Ω² > 0,
/// P(−1) = 4 − 2L − Ω² > 0) give stability for Ω² + 2L < 4, i.e.
/// **h < 4 / (λ + √(λ² + 4ω²))** — 2/ω without damping, 2/λ without stiffness.
/// A root is *real and negative* — the contact's velocity and the dashpot's force flip sign
/// on every step, chatter — when the product 1 − L < 0 (h > 1/λ), or, for L ≤ 1, when the
/// sum 2 − L − Ω² is negative and the discriminant non-negative, Ω ≥ 1 + √(1 − L), whose root
/// is h = (2ω − λ)/ω². So chatter begins at **h = 1/λ if ω ≤ λ, else (2ω − λ)/ω²**, below
/// the stability limit (the two meet at λ = 0, h = 2/ω). The old estimates √(m/k_n) and
/// m/(4c_n + γ) are the two ends of this.
///
/// *Overdamped* Euler, x_{n+1} = x_n + h F/γ with springs only: z = 1 − h μ_k k_n/γ, stable for
/// **h < 2γ/(μ_k k_n)**, alternating in sign above γ/(μ_k k_n).
///
/// μ for the chains the study uses: a free chain of n spheres has K = C = the path Laplacian,
/// μ = 2 + 2cos(π/n) (2 for a pair, → 4 for a long chain); between two walls
/// K is the Dirichlet Laplacian, μ_k = 2 + 2cos(π/(n+1)), and μ_c is C's Rayleigh quotient on
/// that mode. For any contact graph Gershgorin bounds μ_k ≤ max over spheres of 2z_p + z_w and
/// μ_c ≤ 2z_p + √2 z_w (z_p sphere contacts, z_w wall contacts).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModeLimits {
    pub mu_k: f64,
    pub mu_c: f64,
    pub verlet_stable_s: f64,
    pub verlet_chatter_s: f64,
    pub overdamped_stable_s: f64,
    pub overdamped_alternate_s: f64,
}

impl ModeLimits {
    /// The limits for sphere mass `m` (kg), drag `gamma` (kg/s), stiffness `kn` (N/m), the
    /// sphere–sphere dashpot `c` (kg/s) and the mode's eigenvalues `mu_k`, `mu_c`.
    pub fn new(m: f64, gamma: f64, kn: f64, c: f64, mu_k: f64, mu_c: f64) -> Self {
        let w2 = mu_k * kn / m;
        let w = w2.sqrt();
        let lam = (mu_c * c + gamma) / m;
        let stable = 4.0 / (lam + (lam * lam + 4.0 * w2).sqrt());
        let chatter = if w <= lam { 1.0 / lam } else { (2.0 * w - lam) / w2 };
        ModeLimits {
            mu_k,
            mu_c,
            verlet_stable_s: stable,
            verlet_chatter_s: chatter,
            overdamped_stable_s: 2.0 * gamma / (mu_k * kn),
            overdamped_alternate_s: gamma / (mu_k * kn),
        }
    }

    /// The highest mode of a straight chain of `n` equal spheres, free or between two walls
    /// that its end spheres touch.
    pub fn chain(m: f64, gamma: f64, kn: f64, c: f64, n: usize, walls: bool) -> Self {
        let (mu_k, mu_c) = chain_mode(n, walls);
        Self::new(m, gamma, kn, c, mu_k, mu_c)
    }
}

/// (μ_k, μ_c) of the highest mode of a chain of `n` spheres (see [`ModeLimits`]).
pub fn chain_mode(n: usize, walls: bool) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    if !walls {
        let mu = if n < 2 { 0.0 } else { 2.0 + 2.0 * (pi / n as f64).cos() };
        return (mu, mu);
    }
    let mu_k = 2.0 + 2.0 * (pi / (n + 1) as f64).cos();
    // The Dirichlet mode v_j = sin(jπn/(n+1)); C = path Laplacian + √2 at both ends.
    let v: Vec<f64> = (1..=n).map(|j| (j as f64 * pi * n as f64 / (n + 1) as f64).sin()).collect();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let lap: f64 = v.windows(2).map(|w| (w[0] - w[1]).powi(2)).sum();
    let ends = v[0] * v[0] + v[n - 1] * v[n - 1];
    (mu_k, (lap + std::f64::consts::SQRT_2 * ends) / vv)
}

/// The time scales that bound a stable step, s (for the lightest sphere).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StepEstimates {
    /// Drag relaxation m/(6πμR): the overdamped model's time scale.
    pub drag_relaxation_s: f64,
    /// √(m/k_n): the contact's natural time (an undamped pair is stable for dt < √2·√(m/k_n)).
    pub contact_time_s: f64,
    /// Velocity Verlet on a long chain (μ = 4), damping and drag included: 4/(λ + √(λ² + 4ω²)).
    pub chain_verlet_s: f64,
    /// Above this a long chain's contacts chatter under velocity Verlet (a negative root).
    pub chain_chatter_s: f64,
    /// The overdamped model's explicit limit on a long chain, 2γ/(4k_n).
    pub overdamped_chain_s: f64,
    /// The most contacts on one sphere now (spheres, walls), and the Gershgorin limits of
    /// the present contact graph ([`ModeLimits`]); a chain's when there are no contacts.
    pub max_contacts: (usize, usize),
    pub graph: ModeLimits,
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
        let chain = ModeLimits::new(m, gamma, kn, c, 4.0, 4.0);
        // Gershgorin on the present contact graph, never below a long chain's μ = 4.
        let (mut zk, mut zc, mut worst) = (0.0f64, 0.0f64, (0, 0));
        for (zp, zw) in sys.contact_counts() {
            let (a, b) = (2.0 * zp as f64 + zw as f64, 2.0 * zp as f64 + std::f64::consts::SQRT_2 * zw as f64);
            if a > zk || (a == zk && b > zc) {
                (zk, zc, worst) = (a, b, (zp, zw));
            }
        }
        let (zk, zc) = if zk < 4.0 { (4.0, 4.0) } else { (zk, zc) };
        StepEstimates {
            drag_relaxation_s: m / gamma,
            contact_time_s: (m / kn).sqrt(),
            chain_verlet_s: chain.verlet_stable_s,
            chain_chatter_s: chain.verlet_chatter_s,
            overdamped_chain_s: chain.overdamped_stable_s,
            max_contacts: worst,
            graph: ModeLimits::new(m, gamma, kn, c, zk, zc),
        }
    }

    /// One line for messages.
    pub fn describe(&self) -> String {
        format!(
            "drag relaxation m/(6πμR) = {:.3e} s, √(m/k_n) = {:.3e} s; long chain: verlet stable < {:.3e} s, chatter > {:.3e} s, overdamped < {:.3e} s; present contacts (up to {} spheres + {} walls on one sphere): verlet stable < {:.3e} s, chatter > {:.3e} s, overdamped < {:.3e} s",
            self.drag_relaxation_s,
            self.contact_time_s,
            self.chain_verlet_s,
            self.chain_chatter_s,
            self.overdamped_chain_s,
            self.max_contacts.0,
            self.max_contacts.1,
            self.graph.verlet_stable_s,
            self.graph.verlet_chatter_s,
            self.graph.overdamped_stable_s
        )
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
    #[error("{0}")]
    Contacts(#[from] ContactSolveError),
    #[error(
        "the implicit step of {dt:.3e} s moves sphere {particle} by {step_m:.3e} m, to {moved:.3e} m from where the lists were built, beyond half their skin ({half_skin:.3e} m), so a contact could be missed: lower dt or raise dipoles.skin_diameters"
    )]
    StepTooLong { particle: usize, moved: f64, step_m: f64, half_skin: f64, dt: f64 },
    #[error(
        "the adaptive substep fell to {dt:.3e} s, below its floor of {min_dt:.3e} s, {done:.3e} s into a step of {step:.3e} s: the error estimate was {err:.3e} R against the tolerance {tol:.3e} R (infinite: a substep carried a sphere beyond half the lists' skin); raise the tolerance or the skin, or look for a force that is not smooth"
    )]
    StepUnderflow { dt: f64, min_dt: f64, step: f64, done: f64, err: f64, tol: f64 },
    #[error(
        "unstable at step {step} (t = {time:.4e} s): {what} at particle {particle}; dt = {dt:.3e} s against the stable-step estimates {estimates}"
    )]
    Unstable { step: u64, time: f64, particle: usize, trip: Trip, what: String, dt: f64, estimates: String },
}

/// Which limit of the guard a run crossed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Trip {
    NotFinite,
    Overlap,
    Chatter,
    Speed,
    /// A step longer than half the lists' skin.
    Reach,
}

impl Trip {
    pub fn name(self) -> &'static str {
        match self {
            Trip::NotFinite => "not finite",
            Trip::Overlap => "overlap",
            Trip::Chatter => "chatter",
            Trip::Speed => "speed",
            Trip::Reach => "reach",
        }
    }
}

impl GuardParams {
    /// Check the state after a step; `Err` names what was crossed.
    pub fn check(&self, sys: &System, step: u64, dt: f64) -> Result<(), DemError> {
        if !self.enabled {
            return Ok(());
        }
        let fail = |particle: usize, trip: Trip, what: String| {
            let e = StepEstimates::of(sys);
            Err(DemError::Unstable { step, time: step as f64 * dt, particle, trip, what, dt, estimates: e.describe() })
        };
        // A vectorisable pass over the bits first, the sphere only when something is wrong.
        let n = sys.p.len();
        let mut finite = all_finite(sys.f.as_flattened());
        for k in 0..3 {
            finite &= all_finite(&sys.p.x[k]) & all_finite(&sys.p.v[k]);
        }
        if !finite
            && let Some(i) = (0..n)
                .find(|&i| (0..3).any(|k| !sys.p.x[k][i].is_finite() || !sys.p.v[k][i].is_finite() || !sys.f[i][k].is_finite()))
        {
            return fail(i, Trip::NotFinite, "a position, velocity or force is not finite".into());
        }
        let st = &sys.stats;
        if st.max_overlap_ratio > self.max_overlap {
            return fail(
                st.max_overlap_particle,
                Trip::Overlap,
                format!("overlap {:.3} R exceeds the limit {:.3} R", st.max_overlap_ratio, self.max_overlap),
            );
        }
        if st.worst_run.2 >= self.chatter_steps {
            let (i, j, run) = st.worst_run;
            let with = if j == usize::MAX { "a wall".to_string() } else { format!("particle {j}") };
            return fail(
                i,
                Trip::Chatter,
                format!(
                    "contact chatter: its force against {with} changed sign on {run} consecutive steps ({} contacts flipped this step)",
                    st.flips
                ),
            );
        }
        let [vx, vy, vz] = &sys.p.v;
        let (vx, vy, vz) = (&vx[..n], &vy[..n], &vz[..n]);
        let speed2 = |i: usize| vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
        // A step longer than half the lists' skin may carry a sphere past a pair or a contact
        // that the lists do not hold: a speed bound of skin/(2dt), whatever `max_speed`. An
        // adaptive step's velocities are its last substep's displacement over that substep.
        let h = sys.implicit.last_substep.map_or(dt, |h| h.min(dt));
        let reach = 0.5 * sys.list.skin / h;
        let bound = self.max_speed.min(reach);
        if max_speed2(vx, vy, vz).sqrt() > bound {
            for i in 0..n {
                let v = speed2(i).sqrt();
                if v > reach {
                    return fail(
                        i,
                        Trip::Reach,
                        format!(
                            "speed {v:.3e} m/s carries it {:.3e} m in one step, beyond half the lists' skin ({:.3e} m), so a pair or a contact could be missed",
                            v * h,
                            0.5 * sys.list.skin
                        ),
                    );
                }
                if v > self.max_speed {
                    return fail(i, Trip::Speed, format!("speed {v:.3e} m/s exceeds the bound {:.3e} m/s", self.max_speed));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn verlet_halves_give_the_same_bits_with_avx() {
        if !std::is_x86_feature_detected!("avx") {
            return;
        }
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let sc = crate::dem::scene::Scene::read(path).unwrap();
        let mut a = crate::dem::run::build(&sc, None).unwrap();
        a.compute_forces(crate::dem::system::ForceTerms { drag: true, contact_damping: true }).unwrap();
        // Spheres of different masses, moving: every lane its own factor.
        for i in 0..a.p.len() {
            a.p.mass[i] *= 1.0 + 0.37 * ((i * 7) % 11) as f64;
            for k in 0..3 {
                a.p.v[k][i] = 1e-3 * (((i + k) * 13) % 17) as f64 - 8e-3;
            }
        }
        let mut b = a.clone();
        for _ in 0..3 {
            super::kick_drift_loop(&mut a, sc.dt);
            super::kick_drift(&mut b, sc.dt);
            assert!(a.p.x == b.p.x && a.p.v == b.p.v, "kick and drift");
            super::kick_loop(&mut a, sc.dt);
            super::kick(&mut b, sc.dt);
            assert!(a.p.v == b.p.v, "kick");
        }
        assert!(a.p.v[0].iter().any(|&v| v != 0.0) && a.f.iter().any(|f| f[0] != 0.0));
    }

    #[test]
    fn all_finite_sees_every_nan_and_infinity() {
        let ok = [0.0, -0.0, 1.0, -3.5e300, f64::MIN_POSITIVE / 8.0, f64::MAX, f64::MIN];
        // Lengths below, at and past the vector chunks of eight, a bad value at every place.
        for len in 0..=21 {
            let v: Vec<f64> = ok.iter().copied().cycle().take(len).collect();
            assert!(super::all_finite(&v), "length {len}");
            for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..len {
                    let mut w = v.clone();
                    w[at] = bad;
                    assert!(!super::all_finite(&w), "{bad} at {at} of {len}");
                }
            }
        }
    }

    #[test]
    fn max_speed2_is_the_largest_at_every_place() {
        for n in 0..=11 {
            for at in 0..n {
                let v: Vec<f64> = (0..n).map(|i| if i == at { -7.0 } else { 0.5 + 0.1 * i as f64 }).collect();
                let (vy, vz): (Vec<f64>, Vec<f64>) = ((0..n).map(|i| 0.01 * i as f64).collect(), vec![0.2; n]);
                let want = (0..n).map(|i| v[i] * v[i] + vy[i] * vy[i] + vz[i] * vz[i]).fold(0.0, f64::max);
                assert_eq!(super::max_speed2(&v, &vy, &vz), want, "n {n}, fastest at {at}");
            }
        }
        assert_eq!(super::max_speed2(&[], &[], &[]), 0.0);
    }
}
