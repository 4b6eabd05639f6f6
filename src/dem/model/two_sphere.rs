//! The exact magnetostatic force between two linearly magnetisable spheres in a uniform field,
//! by multipole expansion with re-expansion between the spheres.
//!
//! Two spheres of radii a₁, a₂ and susceptibility χ (μr = 1 + χ) sit in a fluid of
//! permeability μ0, sphere 2 at distance d from sphere 1 along the unit vector ê, in a uniform
//! applied field H₀. With H = −∇ψ, the potential outside is
//!
//! ψ = −H₀·x + Σᵢ Σₙ Aᵢₙᵐ rᵢ^−(n+1) Pₙᵐ(cos θᵢ) cos mφ,
//!
//! (rᵢ, θᵢ, φ spherical about centre i with the polar axis along ê; Pₙᵐ without the
//! Condon–Shortley phase). The problem is linear, so a field at angle θ to ê is cos θ times
//! the axial solution (m = 0) plus sin θ times the transverse one (m = 1). Sphere i sees the
//! regular potential Σₖ Cᵢₖ rᵢᵏ Pₖᵐ cos mφ (the applied field plus the other sphere's
//! multipoles re-expanded about centre i, coaxially:
//! r₂^−(n+1) Pₙᵐ(cos θ₂) = Σₖ (−1)^(n+m) (n+k)! / ((n−m)! (k+m)!) r₁ᵏ Pₖᵐ(cos θ₁) / d^(n+k+1)
//! for the other centre at +d ê, (−1)^(k+m) in place of (−1)^(n+m) for it at −d ê), and answers
//! with Aᵢₖ = −γₖ aᵢ^(2k+1) Cᵢₖ, γₖ = kχ / (k(χ + 2) + 1), from the continuity of ψ and of μ ∂ψ/∂r
//! on its surface. Truncated at n ≤ N this is a dense 2N × 2N system per m, written in the
//! scaled unknowns xᵢₙ = Aᵢₙ / (H₀ aᵢ^(n+2)), whose coupling entries
//! binom · (aⱼ/d)^(n+2) (aᵢ/d)^(k−1) are at most 1 for spheres that do not overlap. With N = 1 it
//! is the mutual-dipole model with the isolated sphere's moment 4πa³ χ/(χ+3) H₀. Equal spheres
//! are mirror images through the mid-plane, x₂ₙ = (−1)^(n+1) x₁ₙ, which folds the system to N × N.
//!
//! **Force, two ways.** The co-energy W' = (μ0/2) H₀·m_tot, with m_tot = α∥ H₀∥ + α⊥ H₀⊥ the pair's
//! total moment (4π times the sum of the A₁'s), gives on sphere 2
//! F_r = (μ0/2) H₀² (α∥' cos²θ + α⊥' sin²θ) along ê (α' = dα/dd, from the derivative of the
//! system matrix through the same factorisation), and (μ0/2) H₀² (α∥ − α⊥) sin 2θ / d towards the
//! field, normal to ê. The Maxwell stress on a surface around sphere 2 alone is the force of the
//! incident field on its multipoles (its equivalent magnetic charges):
//! F_z = −4πμ0 Σ (n+1) C₂,ₙ₊₁ A₂ₙ (m = 0) − 2πμ0 Σ n(n+1)(n+2) C₂,ₙ₊₁ A₂ₙ (m = 1), and across,
//! sin θ cos θ [2πμ0 Σ n(n+1) C⁰₂,ₙ₊₁ A¹₂ₙ − 2πμ0 Σ (n+1)(n+2) C¹₂,ₙ₊₁ A⁰₂ₙ]. Both are exact for the
//! truncated problem's limit; their difference measures the truncation.
//!
//! **Convergence.** Equal spheres solve the folded system made symmetric positive definite
//! ([`folded`]): one Cholesky factor grows with N, and every truncation below N is read from it
//! in O(N²), so α and α' are known at four truncations evenly spaced in √N. At contact their
//! error decays as exp(−c√N) (geometrically in √N, faster for a gap), so the geometric tail of
//! those four values estimates the distance from the limit; N grows by the steps that tail
//! predicts until twice it is below the tolerance, α against the isolated pair's and each α'
//! against its own magnitude (`change` in the result is that estimate, `multipoles` the larger
//! N of the two orientations). Against N = 1500 the estimate is above the true error in every
//! case the tests try (test `the_folded_solve_meets_its_tolerance_against_a_large_truncation`).
//! Equal spheres at contact to 1e-10 take N = 65 at χ = 1, 209 at χ = 5.25 (0.45 ms), 1083 at
//! χ = 30 (about 25 ms) and 3508 at χ = 100 (beyond the default `max_multipoles`); from a gap
//! of 0.1a, 49 whatever χ (0.045 ms); the correction table of 128 nodes 6 ms
//! (`cargo bench --bench suite -- dem_exact_pair`; N = 315 and 8 ms at contact, 0.12 ms at the
//! gap and 50–130 ms for the table by the ×1.5 ladder of dense LU solves on the same machine).
//! Unequal radii keep that ladder: N grows ×1.5 from 8 with a dense LU each until α∥, α⊥ and
//! their derivatives change by less than the tolerance between two successive N.

use super::dipole::pair_force;
use super::particles::Vec3;
use crate::units::MU0;
use faer::Mat;
use faer::linalg::solvers::Solve;
use std::f64::consts::PI;

/// Two spheres of one linear material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoSpheres {
    /// Susceptibility χ = μr − 1 (> 0).
    pub chi: f64,
    /// Radius of sphere 1, m.
    pub a1: f64,
    /// Radius of sphere 2, m.
    pub a2: f64,
}

/// Convergence settings of [`TwoSpheres::solve`].
#[derive(Clone, Copy, Debug)]
pub struct ExactParams {
    /// Estimated relative error of the polarisabilities and their derivatives (for unequal
    /// radii: their relative change between two successive truncations) below which the
    /// expansion is converged.
    pub tol: f64,
    /// The largest truncation N tried.
    pub max_multipoles: usize,
}

impl Default for ExactParams {
    fn default() -> Self {
        ExactParams { tol: 1e-10, max_multipoles: 1200 }
    }
}

/// Why the exact force has no answer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExactError {
    #[error("the spheres overlap: centre distance {d:e} m < a1 + a2 = {contact:e} m")]
    Overlap { d: f64, contact: f64 },
    #[error(
        "the multipole expansion did not converge to {tol:e} with N = {n} multipoles (last error estimate {change:e}); raise max_multipoles or widen the gap"
    )]
    NotConverged { n: usize, tol: f64, change: f64 },
    #[error("{0}")]
    Input(String),
}

/// One field orientation's solution (m = 0 axial, m = 1 transverse).
#[derive(Clone, Debug)]
pub struct Mode {
    /// Total moment of the pair per unit applied field, m³.
    pub alpha: f64,
    /// dα/dd, m².
    pub dalpha: f64,
    /// The scaled coefficients xᵢₙ = Aᵢₙ / (H₀ aᵢ^(n+2)), n = 1..=N, sphere 1 then sphere 2.
    x: [Vec<f64>; 2],
    /// The scaled incident coefficients cᵢₖ = Cᵢₖ / (H₀ aᵢ^(1−k)), k = 1..=N+1, at each sphere.
    c: [Vec<f64>; 2],
}

/// The converged solution at one separation.
#[derive(Clone, Debug)]
pub struct Exact {
    pub spheres: TwoSpheres,
    /// Centre distance, m.
    pub d: f64,
    pub axial: Mode,
    pub transverse: Mode,
    /// The truncation N that met the tolerance.
    pub multipoles: usize,
    /// The estimated relative error of the polarisabilities and their derivatives (for unequal
    /// radii: their last relative change between two truncations).
    pub change: f64,
}

/// γₖ = kχ / (k(χ + 2) + 1): a sphere's response to the regular harmonic of degree k.
fn gamma(k: usize, chi: f64) -> f64 {
    let k = k as f64;
    k * chi / (k * (chi + 2.0) + 1.0)
}

impl TwoSpheres {
    /// The moment of the isolated sphere i per unit field, 4πaᵢ³ χ/(χ+3), m³.
    pub fn isolated_polarisability(&self, i: usize) -> f64 {
        let a = if i == 0 { self.a1 } else { self.a2 };
        4.0 * PI * a.powi(3) * gamma(1, self.chi)
    }

    fn check(&self, d: f64) -> Result<(), ExactError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !(ok(self.chi) && ok(self.a1) && ok(self.a2) && ok(d)) {
            return Err(ExactError::Input(format!(
                "χ, the radii and the distance must be positive and finite (χ = {}, a1 = {}, a2 = {}, d = {})",
                self.chi, self.a1, self.a2, d
            )));
        }
        let contact = self.a1 + self.a2;
        if d < contact {
            return Err(ExactError::Overlap { d, contact });
        }
        Ok(())
    }

    /// The solution truncated at `n` multipoles per sphere, not checked for convergence.
    pub fn solve_truncated(&self, d: f64, n: usize) -> Result<Exact, ExactError> {
        self.check(d)?;
        let n = n.max(1);
        Ok(Exact {
            spheres: *self,
            d,
            axial: self.mode(d, n, 0),
            transverse: self.mode(d, n, 1),
            multipoles: n,
            change: f64::NAN,
        })
    }

    /// The solution converged to `params.tol`.
    pub fn solve(&self, d: f64, params: &ExactParams) -> Result<Exact, ExactError> {
        self.check(d)?;
        if self.a1 == self.a2
            && let Some(e) = self.solve_folded(d, params)?
        {
            return Ok(e);
        }
        self.solve_ladder(d, params)
    }

    /// [`TwoSpheres::solve`] by the ×1.5 ladder of dense LU solves.
    fn solve_ladder(&self, d: f64, params: &ExactParams) -> Result<Exact, ExactError> {
        let mut n = 8usize.min(params.max_multipoles.max(1));
        let mut last = self.solve_truncated(d, n)?;
        loop {
            let next_n = ((n as f64 * 1.5).ceil() as usize).min(params.max_multipoles);
            if next_n <= n {
                return Err(ExactError::NotConverged { n, tol: params.tol, change: last.change });
            }
            let mut next = self.solve_truncated(d, next_n)?;
            next.change = next.relative_change(&last);
            if next.change <= params.tol {
                return Ok(next);
            }
            n = next_n;
            last = next;
        }
    }

    /// Solves the truncated system for one m: x₁ + G₁ T₂₁ x₂ = −G₁ c⁰, x₂ + G₂ T₁₂ x₁ = −G₂ c⁰.
    fn mode(&self, d: f64, n: usize, m: usize) -> Mode {
        let (a1, a2, chi) = (self.a1, self.a2, self.chi);
        // e12[(j-1)(n+1) + k-1]: how sphere 2's degree-j harmonic enters the degree-k incident
        // term at sphere 1, scaled and without its sign; e21 the other way round
        let e12 = coupling(n, n + 1, m, a2 / d, a1 / d);
        let e21 = if a1 == a2 { e12.clone() } else { coupling(n, n + 1, m, a1 / d, a2 / d) };
        let cols = n + 1;
        // sphere 2 is at +d ê from sphere 1: sign (−1)^(j+m); sphere 1 at −d ê from 2: (−1)^(k+m)
        let sign = |p: usize| if p.is_multiple_of(2) { 1.0 } else { -1.0 };
        // Equal spheres are mirror images through the mid-plane: x₂ₙ = (−1)^(n+1) x₁ₙ for either
        // orientation, which folds the 2N system into N unknowns (an LU 8 times cheaper).
        let mirror = a1 == a2;
        let size = if mirror { n } else { 2 * n };
        let mut mat = Mat::<f64>::zeros(size, size);
        let mut dmat = Mat::<f64>::zeros(size, size);
        let mut rhs = Mat::<f64>::zeros(size, 1);
        for k in 1..=n {
            let g = gamma(k, chi);
            mat[(k - 1, k - 1)] = 1.0;
            // the applied field's c⁰₁ = −1 at both spheres, for either orientation
            if k == 1 {
                rhs[(0, 0)] = g;
            }
            if !mirror {
                mat[(n + k - 1, n + k - 1)] = 1.0;
                if k == 1 {
                    rhs[(n, 0)] = g;
                }
            }
            for j in 1..=n {
                // each entry goes as d^−(j+k+1)
                let s = -((j + k + 1) as f64) / d;
                let v1 = g * sign(j + m) * e12[(j - 1) * cols + k - 1];
                if mirror {
                    let v = v1 * sign(j + 1);
                    mat[(k - 1, j - 1)] += v;
                    dmat[(k - 1, j - 1)] = v * s;
                    continue;
                }
                let v2 = g * sign(k + m) * e21[(j - 1) * cols + k - 1];
                mat[(k - 1, n + j - 1)] = v1;
                mat[(n + k - 1, j - 1)] = v2;
                dmat[(k - 1, n + j - 1)] = v1 * s;
                dmat[(n + k - 1, j - 1)] = v2 * s;
            }
        }
        let lu = mat.partial_piv_lu();
        let mut x = rhs;
        lu.solve_in_place(&mut x);
        // dx/dd = −M⁻¹ M' x
        let mut dx = Mat::<f64>::zeros(size, 1);
        for i in 0..size {
            let s: f64 = (0..size).map(|j| dmat[(i, j)] * x[(j, 0)]).sum();
            dx[(i, 0)] = -s;
        }
        lu.solve_in_place(&mut dx);
        let second = |v: &Mat<f64>, j: usize| if mirror { sign(j + 2) * v[(j, 0)] } else { v[(n + j, 0)] };
        let alpha = 4.0 * PI * (a1.powi(3) * x[(0, 0)] + a2.powi(3) * second(&x, 0));
        let dalpha = 4.0 * PI * (a1.powi(3) * dx[(0, 0)] + a2.powi(3) * second(&dx, 0));
        let xs = [(0..n).map(|j| x[(j, 0)]).collect::<Vec<_>>(), (0..n).map(|j| second(&x, j)).collect::<Vec<_>>()];
        mode_from(m, [&e12, &e21], cols, xs, alpha, dalpha)
    }
}

/// The mode of the scaled coefficients `xs` (N per sphere) with its incident coefficients to
/// degree `cols`, from the coupling tables `e` (N × `cols`: into sphere 1, into sphere 2).
fn mode_from(m: usize, e: [&[f64]; 2], cols: usize, xs: [Vec<f64>; 2], alpha: f64, dalpha: f64) -> Mode {
    let n = xs[0].len();
    let sign = |p: usize| if p.is_multiple_of(2) { 1.0 } else { -1.0 };
    // the scaled incident coefficients up to degree N + 1 (the Maxwell sums pair C at n + 1
    // with A at n)
    let incident = |other: &[f64], e: &[f64], at_first: bool| -> Vec<f64> {
        (1..=cols)
            .map(|k| {
                let applied = if k == 1 { -1.0 } else { 0.0 };
                let from_other: f64 = (1..=n)
                    .map(|j| if at_first { sign(j + m) } else { sign(k + m) } * e[(j - 1) * cols + k - 1] * other[j - 1])
                    .sum();
                applied + from_other
            })
            .collect()
    };
    let c = [incident(&xs[1], e[0], true), incident(&xs[0], e[1], false)];
    Mode { alpha, dalpha, x: xs, c }
}

/// The scaled coaxial re-expansion coefficients (j+k)!/((j−m)!(k+m)!) ρⱼ^(j+2) ρᵢ^(k−1) for
/// j = 1..=rows (row), k = 1..=cols (column), with ρⱼ the source sphere's radius over d and ρᵢ the
/// receiving one's. Built by recurrence in k from the k = 1 column, so no factorial overflows;
/// where that column's entry would underflow (ρⱼ^(j+2) below 1e-250: near contact from j ≈ 800)
/// the row starts instead at its largest entry, k ≈ j ρᵢ/(1 − ρᵢ), from logarithms, and runs
/// both ways, its entries below 1e-290 set to zero.
fn coupling(rows: usize, cols: usize, m: usize, rho_j: f64, rho_i: f64) -> Vec<f64> {
    let mut e = vec![0.0; rows * cols];
    // ln n! up to rows + cols + 1, built only where a row needs it
    let mut ln_fact: Vec<f64> = Vec::new();
    let ratio = |j: usize, k: usize| (j + k + 1) as f64 / (k + 1 + m) as f64 * rho_i;
    for j in 1..=rows {
        // (j+1)!/((j−m)!(1+m)!): j + 1 for m = 0, j(j+1)/2 for m = 1
        let jf = j as f64;
        let first = if m == 0 { jf + 1.0 } else { 0.5 * jf * (jf + 1.0) };
        let start = rho_j.powi(j as i32 + 2);
        let row = &mut e[(j - 1) * cols..j * cols];
        if start >= 1e-250 {
            let mut v = first * start;
            for k in 1..=cols {
                row[k - 1] = v;
                // (j+k+1)!/(k+1+m)! over (j+k)!/(k+m)!
                v *= ratio(j, k);
            }
            continue;
        }
        if ln_fact.is_empty() {
            ln_fact = std::iter::once(0.0)
                .chain((1..=rows + cols + 1).scan(0.0, |acc, i| {
                    *acc += (i as f64).ln();
                    Some(*acc)
                }))
                .collect();
        }
        let k0 = ((jf * rho_i / (1.0 - rho_i)).round() as usize).clamp(1, cols);
        let ln_v = ln_fact[j + k0] - ln_fact[j - m] - ln_fact[k0 + m] + (jf + 2.0) * rho_j.ln() + (k0 as f64 - 1.0) * rho_i.ln();
        let peak = ln_v.exp();
        let mut v = peak;
        for k in k0..=cols {
            if v < 1e-290 {
                break;
            }
            row[k - 1] = v;
            v *= ratio(j, k);
        }
        let mut v = peak;
        for k in (1..k0).rev() {
            v /= ratio(j, k);
            if v < 1e-290 {
                break;
            }
            row[k - 1] = v;
        }
    }
    e
}

impl Exact {
    /// The largest relative change of α∥, α⊥, α∥', α⊥' against `other`, each against its own
    /// scale (α against the isolated pair's, α' against |α∥'| + |α⊥'|).
    fn relative_change(&self, other: &Exact) -> f64 {
        let a0 = self.spheres.isolated_polarisability(0) + self.spheres.isolated_polarisability(1);
        let ds = self.axial.dalpha.abs() + self.transverse.dalpha.abs();
        let da = |x: f64, y: f64, s: f64| (x - y).abs() / s;
        [
            da(self.axial.alpha, other.axial.alpha, a0),
            da(self.transverse.alpha, other.transverse.alpha, a0),
            da(self.axial.dalpha, other.axial.dalpha, ds),
            da(self.transverse.dalpha, other.transverse.dalpha, ds),
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// The force on sphere 2 by the co-energy derivative, N, as (along ê, normal to ê towards
    /// the field), for a field of magnitude `h0` (A/m) at `angle` (rad) to ê.
    pub fn force_coenergy(&self, h0: f64, angle: f64) -> [f64; 2] {
        let (s, c) = angle.sin_cos();
        let k = 0.5 * MU0 * h0 * h0;
        [
            k * (self.axial.dalpha * c * c + self.transverse.dalpha * s * s),
            k * (self.axial.alpha - self.transverse.alpha) * 2.0 * s * c / self.d,
        ]
    }

    /// The force on sphere 2 by the Maxwell stress around it (the incident field on its
    /// multipoles), N, in the same components as [`Exact::force_coenergy`].
    pub fn force_maxwell(&self, h0: f64, angle: f64) -> [f64; 2] {
        let (s, c) = angle.sin_cos();
        // Aₙ Cₙ₊₁ = H₀² a₂² xₙ cₙ₊₁ in the scaled coefficients
        let a2 = self.spheres.a2;
        let k = MU0 * h0 * h0 * a2 * a2;
        let (ax, tr) = (&self.axial, &self.transverse);
        let (mut fz0, mut fz1, mut fxa, mut fxb) = (0.0, 0.0, 0.0, 0.0);
        // the two modes may be truncated at different N; each mode's incident coefficients
        // reach one degree beyond the larger
        let at = |v: &[f64], j: usize| v.get(j).copied().unwrap_or(0.0);
        for j in 1..=ax.x[1].len().max(tr.x[1].len()) {
            let jf = j as f64;
            let (xa, xt) = (at(&ax.x[1], j - 1), at(&tr.x[1], j - 1));
            fz0 += (jf + 1.0) * ax.c[1][j] * xa;
            fz1 += jf * (jf + 1.0) * (jf + 2.0) * tr.c[1][j] * xt;
            fxa += (jf + 1.0) * (jf + 2.0) * tr.c[1][j] * xa;
            fxb += jf * (jf + 1.0) * ax.c[1][j] * xt;
        }
        let fz = -4.0 * PI * fz0 * c * c - 2.0 * PI * fz1 * s * s;
        let fx = 2.0 * PI * s * c * (fxb - fxa);
        [k * fz, k * fx]
    }

    /// The point-dipole force on sphere 2 with each sphere's isolated moment
    /// 4πaᵢ³ χ/(χ+3) H₀, in the same components.
    pub fn force_point_dipoles(&self, h0: f64, angle: f64) -> [f64; 2] {
        let (s, c) = angle.sin_cos();
        let h = [h0 * s, 0.0, h0 * c];
        let m = |i: usize| {
            let a = self.spheres.isolated_polarisability(i);
            [a * h[0], a * h[1], a * h[2]]
        };
        let f = pair_force(m(1), m(0), [0.0, 0.0, self.d]);
        [f[2], f[0]]
    }

    /// The force on sphere 2 in space by the co-energy: `r` = x₂ − x₁ (|r| = d), applied field
    /// `h` (A/m); N.
    pub fn force_vector(&self, h: Vec3, r: Vec3) -> Vec3 {
        self.in_space(h, r, Exact::force_coenergy)
    }

    /// [`Exact::force_vector`] by the Maxwell stress.
    pub fn maxwell_vector(&self, h: Vec3, r: Vec3) -> Vec3 {
        self.in_space(h, r, Exact::force_maxwell)
    }

    /// A force given as (along ê, across towards the field) by `by` for (|H|, angle), in space.
    fn in_space(&self, h: Vec3, r: Vec3, by: fn(&Exact, f64, f64) -> [f64; 2]) -> Vec3 {
        let d = crate::dem::model::particles::norm(r);
        let e = [r[0] / d, r[1] / d, r[2] / d];
        let hz = h[0] * e[0] + h[1] * e[1] + h[2] * e[2];
        let perp = [h[0] - hz * e[0], h[1] - hz * e[1], h[2] - hz * e[2]];
        let hp = crate::dem::model::particles::norm(perp);
        let h0 = (hz * hz + hp * hp).sqrt();
        if h0 == 0.0 {
            return [0.0; 3];
        }
        let angle = hp.atan2(hz);
        let [fr, ft] = by(self, h0, angle);
        // "towards the field, normal to ê" is +perp for hz ≥ 0; with hz < 0 the angle exceeds
        // 90° and sin 2θ < 0 turns the normal force round, still along perp
        let t = if hp > 0.0 { [perp[0] / hp, perp[1] / hp, perp[2] / hp] } else { [0.0; 3] };
        [fr * e[0] + ft * t[0], fr * e[1] + ft * t[1], fr * e[2] + ft * t[2]]
    }
}

/// The axial force on sphere 2 (N, positive = repulsion) of spheres of radii `a1`, `a2` (m) at
/// centre distance `d` (m) in a field `h0` (A/m) along their line of centres, converged to `tol`.
pub fn axial_force(chi: f64, a1: f64, a2: f64, d: f64, h0: f64, tol: f64) -> Result<f64, ExactError> {
    let params = ExactParams { tol, ..ExactParams::default() };
    Ok(TwoSpheres { chi, a1, a2 }.solve(d, &params)?.force_coenergy(h0, 0.0)[0])
}

mod folded;

#[cfg(test)]
mod tests;
