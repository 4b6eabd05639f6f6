//! Normal contact between spheres and with walls: a linear spring–dashpot without tension.
//!
//! For an overlap g = Rᵢ + Rⱼ − |r| > 0 and the approach speed vₙ = −(vᵢ − vⱼ)·n̂ (n̂ from j to
//! i), the force on i along n̂ is Fₙ = k_n g + c_n vₙ with c_n = ξ·2√(m_eff k_n),
//! m_eff = mᵢmⱼ/(mᵢ + mⱼ) (ξ is the damping ratio; ξ = 1 is critical damping, C_cr). With
//! `no_tension` the total is clipped at zero, Fₙ = max(0, k_n g + c_n vₙ), so a separating
//! contact never pulls (LAMMPS' `limit_damping`). A wall is a sphere of infinite mass:
//! m_eff = mᵢ. The restitution coefficient of a lone contact is e = exp(−πξ/√(1 − ξ²)).

use super::particles::Vec3;

/// The normal contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Normal stiffness, N/m.
    pub kn: f64,
    /// Damping ratio ξ = c_n / C_cr.
    pub xi: f64,
    /// Clip the total normal force at zero.
    pub no_tension: bool,
}

impl ContactLaw {
    /// The dashpot coefficient for effective mass `meff`, N·s/m.
    pub fn damping(&self, meff: f64) -> f64 {
        self.xi * self.damping_unit(meff)
    }

    /// The critical dashpot C_cr = 2√(m_eff k_n) for effective mass `meff`, N·s/m.
    pub fn damping_unit(&self, meff: f64) -> f64 {
        2.0 * (meff * self.kn).sqrt()
    }

    /// The coefficient of restitution of an isolated contact with this ξ (no drag).
    pub fn restitution(&self) -> f64 {
        if self.xi >= 1.0 { 0.0 } else { (-std::f64::consts::PI * self.xi / (1.0 - self.xi * self.xi).sqrt()).exp() }
    }

    /// The normal force for overlap `g` > 0 and approach speed `vn`: (clipped, unclipped).
    #[inline]
    pub fn force(&self, g: f64, vn: f64, meff: f64) -> (f64, f64) {
        self.force_with(g, vn, self.damping(meff))
    }

    /// The same with the dashpot coefficient `c` (N·s/m) given.
    #[inline]
    pub fn force_with(&self, g: f64, vn: f64, c: f64) -> (f64, f64) {
        let f = self.kn * g + c * vn;
        (if self.no_tension { f.max(0.0) } else { f }, f)
    }
}

/// One contact force: on i along `n` (unit, from j to i), magnitude, and the unclipped value.
#[derive(Clone, Copy, Debug)]
pub struct ContactForce {
    pub n: Vec3,
    pub f: f64,
    pub unclipped: f64,
    pub overlap: f64,
}
