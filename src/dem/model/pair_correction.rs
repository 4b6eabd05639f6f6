//! The near-contact pair model: the point-dipole force between two equal spheres times three
//! correction functions of their separation, taken from the exact two-sphere solution
//! ([`super::two_sphere`]).
//!
//! For two equal linear spheres with the field at angle θ to their line of centres r̂, the exact
//! force on the sphere at +r from the other is, with F₀ = 3μ0 m²/(4π r⁴) the point-dipole scale
//! of the isolated moments and c = cos θ,
//!
//! F = F₀ [(K⊥ (1 − c²) − 2 K∥ c²) r̂ + 2 K_θ c (e − c r̂)],
//!
//! where K∥ (along the line: the attraction), K⊥ (across: the repulsion) and K_θ (the torque-like
//! part that turns the pair into the field) depend on u = 2a/r and χ only; point dipoles are
//! K = 1. The problem is linear, so these three exhaust every angle. They are tabulated on a
//! grid uniform in t = √(1 − u) (t = 0 at contact, where K∥ rises steeply for large χ; t = 1 at
//! infinite separation, where K = 1 exactly) and read by cubic interpolation through the four
//! nearest nodes. Separations below contact (overlapping spheres, as soft contacts allow) take
//! the contact values.
//!
//! In a run the correction is applied out to `r_out`, tapered by a smooth step from `r_full`,
//! so the pair force stays continuous in r; beyond `r_out` the pair is a point-dipole pair
//! again, whose error there is K − 1 ≈ γ₁u³/2 along the line (the mutual field's, γ₁ = χ/(χ+3)).
//! The model's force is odd in r (r̂ → −r̂ turns c and r̂ round together), so Newton's third law
//! holds exactly pair by pair.

use super::magnetization::Sphere;
use super::particles::Vec3;
use super::two_sphere::{Exact, ExactError, ExactParams, TwoSpheres};
use std::f64::consts::PI;

/// K∥, K⊥, K_θ of two equal spheres of one susceptibility, tabulated against separation.
#[derive(Clone, Debug, PartialEq)]
pub struct PairCorrection {
    /// Susceptibility the table is for.
    pub chi: f64,
    /// K at the nodes tₖ = k / intervals, k = 0..=intervals: [K∥, K⊥, K_θ].
    pub k: Vec<[f64; 3]>,
    /// The most multipoles any node needed.
    pub multipoles: usize,
    /// Per interval and factor, the cubic through the four nearest nodes as coefficients of
    /// 1, x, x², x³ in the offset x ∈ [0, 1) from the interval's first node: one Horner
    /// evaluation per factor at run time.
    cubic: Vec<[[f64; 4]; 3]>,
    /// The same for the energy factors [E∥, E⊥] ([`exact_energy_factors`]).
    energy: Vec<[[f64; 4]; 2]>,
}

/// The three correction factors of one separation, [K∥, K⊥, K_θ].
pub type Factors = [f64; 3];

/// The default range of the full correction and the end of its taper, in diameters. On the
/// paper's scene at 8 ms (`mrbench dem pair-error`) the model's rms force error against the
/// exact pair forces is 1.5e-3 of the touching-pair force with 2.0 / 2.5 d (8.3e-3 with 1.5 /
/// 2.0 d, 4.8e-4 with 2.5 / 3.0 d), below the 6-diameter cutoff's own 6e-3; a run then costs
/// 1.24–1.29× fixed dipoles (1.15× and 1.46×), where the AVX-512 dipole loop adds the corrections
/// itself, and 1.73–1.75× (1.44×, 2.13×) with the separate pass the other paths run (one thread,
/// the models alternating in one process; `mrbench bench dem`, `cargo bench --bench suite --
/// verlet_step_`).
pub const DEFAULT_FULL_DIAMETERS: f64 = 2.0;
pub const DEFAULT_OUT_DIAMETERS: f64 = 2.5;

/// The nodes per unit t of the default table. Cubic interpolation on 128 intervals keeps the
/// interpolation error below 1e-4 relative for χ ≤ 30 (test `interpolation_error_is_small`).
pub const DEFAULT_INTERVALS: usize = 128;

/// The cubic through (−1, p₋₁), (0, p₀), (1, p₁), (2, p₂) at `x`.
fn lagrange(p: [f64; 4], x: f64) -> f64 {
    -x * (x - 1.0) * (x - 2.0) / 6.0 * p[0] + (x + 1.0) * (x - 1.0) * (x - 2.0) / 2.0 * p[1]
        - (x + 1.0) * x * (x - 2.0) / 2.0 * p[2]
        + (x + 1.0) * x * (x - 1.0) / 6.0 * p[3]
}

impl PairCorrection {
    /// Tabulates the exact factors on `intervals` intervals of t, each node converged to `tol`.
    pub fn build(chi: f64, intervals: usize, tol: f64) -> Result<Self, ExactError> {
        if intervals < 3 {
            return Err(ExactError::Input(format!("the correction table needs at least 3 intervals, not {intervals}")));
        }
        let spheres = TwoSpheres { chi, a1: 1.0, a2: 1.0 };
        let params = ExactParams { tol, ..ExactParams::default() };
        let mut k = Vec::with_capacity(intervals + 1);
        let mut en = Vec::with_capacity(intervals + 1);
        let mut multipoles = 0;
        for node in 0..intervals {
            let t = node as f64 / intervals as f64;
            let u = 1.0 - t * t;
            let e = spheres.solve(2.0 / u, &params)?;
            multipoles = multipoles.max(e.multipoles);
            k.push(factors_of(&e));
            en.push(energy_factors_of(&e));
        }
        k.push([1.0; 3]);
        en.push([1.0; 2]);
        Ok(PairCorrection { chi, cubic: cubics(&k), energy: cubics(&en), k, multipoles })
    }

    /// The cubics, interval by interval (a vector kernel reads them by gathers): for interval
    /// j and factor c, the coefficients of 1, x, x², x³.
    pub fn cubics(&self) -> &[[[f64; 4]; 3]] {
        &self.cubic
    }

    /// The factors at u = 2a/r (clamped to [0, 1]: contact for overlapping spheres).
    #[inline]
    pub fn at(&self, u: f64) -> Factors {
        read(&self.cubic, u)
    }

    /// The energy factors [E∥, E⊥] at u = 2a/r, clamped as [`PairCorrection::at`].
    pub fn energy_at(&self, u: f64) -> [f64; 2] {
        read(&self.energy, u)
    }
}

/// Per interval, the cubics through the four nearest of `nodes` (interval j takes the nodes
/// j−1 … j+2, shifted inwards at the two ends), as coefficients of 1, x, x², x³.
fn cubics<const C: usize>(nodes: &[[f64; C]]) -> Vec<[[f64; 4]; C]> {
    let intervals = nodes.len() - 1;
    (0..intervals)
        .map(|j| {
            let b = j.clamp(1, intervals - 2) - 1;
            let shift = j as f64 - (b + 1) as f64;
            std::array::from_fn(|c| {
                let four = [nodes[b][c], nodes[b + 1][c], nodes[b + 2][c], nodes[b + 3][c]];
                let p = [-1.0, 0.0, 1.0, 2.0].map(|x| lagrange(four, x + shift));
                [
                    p[1],
                    -p[0] / 3.0 - p[1] / 2.0 + p[2] - p[3] / 6.0,
                    p[0] / 2.0 - p[1] + p[2] / 2.0,
                    -p[0] / 6.0 + p[1] / 2.0 - p[2] / 2.0 + p[3] / 6.0,
                ]
            })
        })
        .collect()
}

/// The cubics of `table` at u = 2a/r (clamped to [0, 1]).
#[inline]
fn read<const C: usize>(table: &[[[f64; 4]; C]], u: f64) -> [f64; C] {
    let u = u.clamp(0.0, 1.0);
    let n = table.len();
    let s = (1.0 - u).sqrt() * n as f64;
    // s ≥ 0, so the cast truncates towards the node below
    let j = (s as usize).min(n - 1);
    let x = s - j as f64;
    let q = &table[j];
    std::array::from_fn(|c| ((q[c][3] * x + q[c][2]) * x + q[c][1]) * x + q[c][0])
}

/// The exact factors of equal spheres of radius 1 at centre distance `d`, and the multipoles
/// they needed.
pub fn exact_factors(spheres: &TwoSpheres, d: f64, params: &ExactParams) -> Result<(Factors, usize), ExactError> {
    let e = spheres.solve(d, params)?;
    Ok((factors_of(&e), e.multipoles))
}

/// The exact energy factors of equal spheres: the pair's interaction energy
/// U = −(μ0/2) H₀² [(α∥ − 2α₀) c² + (α⊥ − 2α₀) s²] (the co-energy less that of two lone spheres)
/// over the point dipoles' (μ0/4π) m² (s² − 2c²) / d³ of the isolated moments, along the line
/// (E∥) and across it (E⊥); 1 for point dipoles and far apart.
pub fn exact_energy_factors(spheres: &TwoSpheres, d: f64, params: &ExactParams) -> Result<[f64; 2], ExactError> {
    Ok(energy_factors_of(&spheres.solve(d, params)?))
}

fn energy_factors_of(e: &Exact) -> [f64; 2] {
    let (a0, d3) = (e.spheres.isolated_polarisability(0), e.d.powi(3));
    let par = PI * d3 * (e.axial.alpha - 2.0 * a0) / (a0 * a0);
    let perp = -2.0 * PI * d3 * (e.transverse.alpha - 2.0 * a0) / (a0 * a0);
    [par, perp]
}

/// [K∥, K⊥, K_θ] of a solution of equal spheres.
fn factors_of(e: &Exact) -> Factors {
    let d = e.d;
    // F₀ of the isolated moments per unit field: F_r = F₀ (s² − 2c²), F_t = 2 F₀ s c
    let f0 = e.force_point_dipoles(1.0, std::f64::consts::FRAC_PI_2)[0];
    let par = e.force_coenergy(1.0, 0.0)[0] / (-2.0 * f0);
    let perp = e.force_coenergy(1.0, std::f64::consts::FRAC_PI_2)[0] / f0;
    // F_t = (μ0/2) H₀² (α∥ − α⊥) sin 2θ / d against 2 F₀ s c
    let theta = 0.5 * crate::units::MU0 * (e.axial.alpha - e.transverse.alpha) / (d * f0);
    [par, perp, theta]
}

/// The corrected pair model in a run: the table and where it applies.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectedPairs {
    pub table: PairCorrection,
    /// Sphere radius the table is scaled to, m.
    pub radius: f64,
    /// Separation out to which the full correction applies, m.
    pub r_full: f64,
    /// Separation beyond which the pair is a point-dipole pair, m.
    pub r_out: f64,
}

impl CorrectedPairs {
    /// The model for spheres of radius `radius` (m) of one material in an applied field of
    /// magnitude `h` (A/m): the table at the material's secant susceptibility there (its initial
    /// one in no field), the full correction to `full` diameters, tapered to point dipoles at
    /// `out` diameters.
    pub fn for_sphere(sphere: &Sphere, h: f64, radius: f64, full: f64, out: f64) -> Result<Self, ExactError> {
        let chi = if h > 0.0 { sphere.secant_susceptibility(h) } else { sphere.law.initial_susceptibility() };
        let table = PairCorrection::build(chi, DEFAULT_INTERVALS, 1e-10)?;
        Ok(CorrectedPairs { table, radius, r_full: full * 2.0 * radius, r_out: out * 2.0 * radius })
    }

    /// The smooth step 3s² − 2s³ from 1 at `r_full` to 0 at `r_out`.
    #[inline]
    fn taper(&self, r: f64) -> f64 {
        if r <= self.r_full {
            1.0
        } else {
            let s = (self.r_out - r) / (self.r_out - self.r_full);
            s * s * (3.0 - 2.0 * s)
        }
    }

    /// What the correction adds to the point-dipole force on i from j, for moments `mi`, `mj`
    /// (signed magnitudes along the unit vector `e`) at `d` = xᵢ − xⱼ, N. Zero beyond `r_out`.
    #[inline]
    pub fn extra_force(&self, mi: f64, mj: f64, e: Vec3, d: Vec3) -> Vec3 {
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 >= self.r_out * self.r_out || r2 == 0.0 {
            return [0.0; 3];
        }
        let r = r2.sqrt();
        let w = self.taper(r);
        let [kp, kq, kt] = self.table.at(2.0 * self.radius / r);
        let (dp, dq, dt) = (w * (kp - 1.0), w * (kq - 1.0), w * (kt - 1.0));
        let n = [d[0] / r, d[1] / r, d[2] / r];
        let c = n[0] * e[0] + n[1] * e[1] + n[2] * e[2];
        let f0 = 3.0 * crate::units::MU0 * mi * mj / (4.0 * std::f64::consts::PI * r2 * r2);
        let radial = f0 * (dq * (1.0 - c * c) - 2.0 * dp * c * c);
        let across = f0 * 2.0 * dt * c;
        std::array::from_fn(|k| radial * n[k] + across * (e[k] - c * n[k]))
    }

    /// What the correction adds to the point-dipole energy of the pair (moments as in
    /// [`CorrectedPairs::extra_force`]), J: the exact pair energy's excess, (E − 1) times the
    /// point-dipole terms, with the force's taper. (The taper makes the force the energy's
    /// gradient only to within the taper's own share, below 1e-3 of the touching force.)
    pub fn extra_energy(&self, mi: f64, mj: f64, e: Vec3, d: Vec3) -> f64 {
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 >= self.r_out * self.r_out || r2 == 0.0 {
            return 0.0;
        }
        let r = r2.sqrt();
        let w = self.taper(r);
        let [ep, eq] = self.table.energy_at(2.0 * self.radius / r);
        let c = (d[0] * e[0] + d[1] * e[1] + d[2] * e[2]) / r;
        let u0 = crate::units::MU0 * mi * mj / (4.0 * PI * r2 * r);
        w * u0 * ((eq - 1.0) * (1.0 - c * c) - 2.0 * (ep - 1.0) * c * c)
    }
}

#[cfg(test)]
mod tests;
