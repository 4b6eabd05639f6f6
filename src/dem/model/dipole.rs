//! Point-dipole interactions (paper §V, eq. 12 with its typo corrected).
//!
//! For moments mᵢ, mⱼ (A·m²) and r = xᵢ − xⱼ (m), the force on i is
//!
//! Fᵢ = (3μ0 / 4π) [ ((mᵢ·r) mⱼ + (mⱼ·r) mᵢ + (mᵢ·mⱼ) r) / r⁵ − 5 (mᵢ·r)(mⱼ·r) r / r⁷ ]
//!
//! (the paper prints the third term as (mᵢ·mⱼ) mᵢ; dimensionally and by the gradient of the
//! energy it is (mᵢ·mⱼ) r). The energy is U = (μ0 / 4π) [ mᵢ·mⱼ / r³ − 3 (mᵢ·r)(mⱼ·r) / r⁵ ]
//! and Fᵢ = −∇ᵢU. The field of dipole j at xᵢ is H = (1/4π) [ 3 (mⱼ·r) r / r⁵ − mⱼ / r³ ] (A/m).
//!
//! Every expression is odd in r and symmetric in i ↔ j term by term, so the force on j,
//! evaluated with −r, is exactly the negative of the force on i in floating point: Newton's
//! third law holds bit for bit whichever side of a pair a loop evaluates.

use super::particles::Vec3;
use crate::units::MU0;

/// μ0/4π, T·m/A.
pub const MU0_4PI: f64 = MU0 / (4.0 * std::f64::consts::PI);

#[inline(always)]
fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Force on dipole i from dipole j, N; `r` = xᵢ − xⱼ.
#[inline]
pub fn pair_force(mi: Vec3, mj: Vec3, r: Vec3) -> Vec3 {
    let r2 = dot(r, r);
    let inv_r2 = 1.0 / r2;
    let inv_r5 = inv_r2 * inv_r2 / r2.sqrt();
    let mir = dot(mi, r);
    let mjr = dot(mj, r);
    let mij = dot(mi, mj);
    let c = 3.0 * MU0_4PI * inv_r5;
    let radial = mij - 5.0 * mir * mjr * inv_r2;
    let mut f = [0.0; 3];
    for k in 0..3 {
        f[k] = c * (mir * mj[k] + mjr * mi[k] + radial * r[k]);
    }
    f
}

/// Interaction energy of two dipoles, J.
pub fn pair_energy(mi: Vec3, mj: Vec3, r: Vec3) -> f64 {
    let r2 = dot(r, r);
    let inv_r3 = 1.0 / (r2 * r2.sqrt());
    MU0_4PI * inv_r3 * (dot(mi, mj) - 3.0 * dot(mi, r) * dot(mj, r) / r2)
}

/// Field of dipole `mj` at separation `r` = x − xⱼ, A/m.
#[inline]
pub fn dipole_field(mj: Vec3, r: Vec3) -> Vec3 {
    let r2 = dot(r, r);
    let inv_r3 = 1.0 / (r2 * r2.sqrt());
    let c = 1.0 / (4.0 * std::f64::consts::PI) * inv_r3;
    let s = 3.0 * dot(mj, r) / r2;
    [c * (s * r[0] - mj[0]), c * (s * r[1] - mj[1]), c * (s * r[2] - mj[2])]
}

/// The force on i for two *parallel* moments of magnitudes `k_ij` = 3μ0/4π · |mᵢ||mⱼ| along
/// the unit vector `e`: Fᵢ = k_ij [ (2 (e·r) e + r) / r⁵ − 5 (e·r)² r / r⁷ ], the same expression
/// as [`pair_force`] with fewer operations (the fixed-dipole model in a uniform field).
#[inline(always)]
pub fn parallel_pair_force(k_ij: f64, e: Vec3, r: Vec3) -> Vec3 {
    let r2 = dot(r, r);
    let inv_r2 = 1.0 / r2;
    let inv_r5 = inv_r2 * inv_r2 / r2.sqrt();
    let z = dot(e, r);
    let c = k_ij * inv_r5;
    let radial = 1.0 - 5.0 * z * z * inv_r2;
    let two_z = 2.0 * z;
    [c * (two_z * e[0] + radial * r[0]), c * (two_z * e[1] + radial * r[1]), c * (two_z * e[2] + radial * r[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_is_minus_the_energy_gradient() {
        let mi = [1e-11, -3e-11, 6e-11];
        let mj = [-2e-11, 1e-11, 5e-11];
        let r = [3.1e-6, -1.2e-6, 4.4e-6];
        let f = pair_force(mi, mj, r);
        for k in 0..3 {
            let h = 1e-6 * 5e-6;
            let mut rp = r;
            let mut rm = r;
            rp[k] += h;
            rm[k] -= h;
            let g = -(pair_energy(mi, mj, rp) - pair_energy(mi, mj, rm)) / (2.0 * h);
            let scale = f.iter().map(|x| x.abs()).fold(0.0, f64::max);
            assert!((g - f[k]).abs() < 1e-7 * scale, "{k}: {g} vs {}", f[k]);
        }
    }

    #[test]
    fn third_law_is_exact_and_parallel_form_agrees() {
        let e = [0.0, 0.0, -1.0];
        let m = 6.09e-11;
        let mi = [0.0, 0.0, -m];
        let r = [1.3e-6, -2.2e-6, 4.1e-6];
        let f = pair_force(mi, mi, r);
        let g = pair_force(mi, mi, [-r[0], -r[1], -r[2]]);
        let p = parallel_pair_force(3.0 * MU0_4PI * m * m, e, r);
        for k in 0..3 {
            assert_eq!(f[k], -g[k]);
            assert!((p[k] - f[k]).abs() <= 8.0 * f64::EPSILON * f[k].abs().max(f[2].abs()));
        }
    }
}
