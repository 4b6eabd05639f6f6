//! Fully developed axial flow of a Bingham fluid in a concentric annulus R1 < r < R2 (the
//! gap around a damper piston), exact.
//!
//! Pressure gradient G = Δp/L driving the flow along +z, plastic viscosity μ, yield stress τ0
//! (uniform). Momentum: (1/r) d(r τ)/dr = −G, so τ(r) = (G/2)(λ²/r − r) with λ the radius of
//! zero stress. The plug a ≤ r ≤ b, where |τ| ≤ τ0, has τ(a) = τ0 and τ(b) = −τ0, whence
//! **λ² = a b** and **b − a = 2τ0/G** (Fredrickson & Bird, Ind. Eng. Chem. 50 (1958) 347).
//! With no slip at both walls:
//!
//! * inner shear zone R1 ≤ r ≤ a: μ u(r) = (G/2)(λ² ln(r/R1) − (r² − R1²)/2) − τ0 (r − R1);
//! * outer shear zone b ≤ r ≤ R2: μ u(r) = (G/2)(λ² ln(r/R2) + (R2² − r²)/2) − τ0 (R2 − r);
//! * the plug moves at u(a) = u(b), the one equation that fixes a (bisection: the difference
//!   u_in(a) − u_out(a + 2τ0/G) is increasing in a).
//!
//! The flow stops when the plug fills the gap, 2τ0/G ≥ R2 − R1: the onset is G = 2τ0/(R2 − R1),
//! the slit's. Q = 2π ∫ u r dr by 8-point Gauss–Legendre on 4 pieces of each shear zone (u is
//! smooth there: a polynomial plus λ² ln r), the plug exactly. Newtonian limit (τ0 = 0):
//! Q = (πG/8μ)[R2⁴ − R1⁴ − (R2² − R1²)²/ln(R2/R1)]; thin-gap limit: the slit of width 2πR̄.

use crate::error::{Error, Result};
use crate::flow::slit::monotone_root;

/// An annular gap with its fluid, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Annulus {
    /// Inner radius R1 (the piston), m.
    pub inner: f64,
    /// Outer radius R2 (the housing), m.
    pub outer: f64,
    /// Length L along the flow, m.
    pub length: f64,
    /// Plastic viscosity μ, Pa·s.
    pub viscosity: f64,
}

const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
];

fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let n = 4;
    let h = (b - a) / n as f64;
    (0..n)
        .map(|k| {
            let (m, r) = (a + (k as f64 + 0.5) * h, 0.5 * h);
            GL8.iter().map(|(x, w)| w * f(m + r * x)).sum::<f64>() * r
        })
        .sum()
}

impl Annulus {
    /// From the gap h and the gap's cross-section area A_g = π(R2² − R1²) = π h (2R1 + h).
    pub fn from_gap_and_area(gap: f64, area: f64, length: f64, viscosity: f64) -> Result<Annulus> {
        let inner = 0.5 * (area / (std::f64::consts::PI * gap) - gap);
        let a = Annulus { inner, outer: inner + gap, length, viscosity };
        a.validate()?;
        Ok(a)
    }

    pub fn validate(&self) -> Result<()> {
        for (field, v) in [("annulus.inner", self.inner), ("annulus.length", self.length), ("annulus.viscosity", self.viscosity)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(field, format!("must be a positive finite number (SI), got {v}")));
            }
        }
        if !(self.outer > self.inner) {
            return Err(Error::invalid(
                "annulus.outer",
                format!("the outer radius {} must exceed the inner {}", self.outer, self.inner),
            ));
        }
        Ok(())
    }

    pub fn gap(&self) -> f64 {
        self.outer - self.inner
    }

    /// The plug bounds (a, b) at gradient G, or `None` when the flow is arrested.
    fn plug(&self, g: f64, tau0: f64) -> Option<(f64, f64)> {
        let (r1, r2) = (self.inner, self.outer);
        let width = 2.0 * tau0 / g;
        if width >= r2 - r1 {
            return None;
        }
        if tau0 == 0.0 {
            // λ² from u_in(λ) = u_out(λ) with τ0 = 0: the Newtonian zero-stress radius
            let l2 = (r2 * r2 - r1 * r1) / (2.0 * (r2 / r1).ln());
            let l = l2.sqrt();
            return Some((l, l));
        }
        let mismatch = |a: f64| {
            let b = a + width;
            self.u_inner(a, g, tau0, a * b) - self.u_outer(b, g, tau0, a * b)
        };
        let a = monotone_root(mismatch, r1, r2 - width);
        Some((a, a + width))
    }

    fn u_inner(&self, r: f64, g: f64, tau0: f64, l2: f64) -> f64 {
        let r1 = self.inner;
        (0.5 * g * (l2 * (r / r1).ln() - 0.5 * (r * r - r1 * r1)) - tau0 * (r - r1)) / self.viscosity
    }

    fn u_outer(&self, r: f64, g: f64, tau0: f64, l2: f64) -> f64 {
        let r2 = self.outer;
        (0.5 * g * (l2 * (r / r2).ln() + 0.5 * (r2 * r2 - r * r)) - tau0 * (r2 - r)) / self.viscosity
    }

    /// Flow rate Q (m³/s) at pressure drop Δp (Pa) with yield stress τ0 (Pa).
    pub fn flow_rate(&self, dp: f64, tau0: f64) -> f64 {
        if dp <= 0.0 {
            return 0.0;
        }
        let g = dp / self.length;
        let Some((a, b)) = self.plug(g, tau0) else { return 0.0 };
        let l2 = a * b;
        let inner = integrate(|r| self.u_inner(r, g, tau0, l2) * r, self.inner, a);
        let outer = integrate(|r| self.u_outer(r, g, tau0, l2) * r, b, self.outer);
        let plug = self.u_inner(a, g, tau0, l2) * 0.5 * (b * b - a * a);
        2.0 * std::f64::consts::PI * (inner + plug + outer)
    }

    /// The onset pressure drop 2τ0 L/(R2 − R1), Pa.
    pub fn onset_pressure_drop(&self, tau0: f64) -> f64 {
        2.0 * tau0 * self.length / self.gap()
    }

    /// Δp (Pa) at flow rate Q (m³/s): the root of the increasing Q(Δp), to round-off.
    pub fn pressure_drop(&self, q: f64, tau0: f64) -> Result<f64> {
        if !(q.is_finite() && q >= 0.0) {
            return Err(Error::invalid("annulus.flow_rate", format!("must be a finite number ≥ 0 m³/s, got {q}")));
        }
        if !(tau0.is_finite() && tau0 >= 0.0) {
            return Err(Error::invalid("annulus.yield_stress", format!("must be a finite number ≥ 0 Pa, got {tau0}")));
        }
        let onset = self.onset_pressure_drop(tau0);
        if q == 0.0 {
            return Ok(onset);
        }
        // bracket: from the onset plus the Newtonian Δp at Q (a Bingham fluid passes less than
        // a Newtonian one at the excess Δp, so this can fall short), doubling the excess
        let mut hi = onset + (q / self.flow_rate(1.0, 0.0)).max(4.0 * f64::EPSILON * onset).max(f64::MIN_POSITIVE);
        for _ in 0..200 {
            if self.flow_rate(hi, tau0) >= q {
                return Ok(monotone_root(|dp| self.flow_rate(dp, tau0) - q, onset, hi));
            }
            hi = onset + 2.0 * (hi - onset);
        }
        Err(Error::solver(
            "annulus",
            crate::error::SearchFailed(format!("no pressure drop found for Q = {q:e} m³/s (τ0 = {tau0} Pa)")),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::slit::{Slit, YieldProfile};

    fn newtonian_exact(a: &Annulus, dp: f64) -> f64 {
        let (r1, r2) = (a.inner, a.outer);
        let g = dp / a.length;
        std::f64::consts::PI * g / (8.0 * a.viscosity) * (r2.powi(4) - r1.powi(4) - (r2 * r2 - r1 * r1).powi(2) / (r2 / r1).ln())
    }

    #[test]
    fn newtonian_annulus_is_the_closed_form() {
        for (r1, r2) in [(1e-3, 2e-3), (3.5e-3, 4.5e-3), (1e-2, 1.01e-2)] {
            let a = Annulus { inner: r1, outer: r2, length: 0.01, viscosity: 0.1 };
            let q = a.flow_rate(1e5, 0.0);
            let e = newtonian_exact(&a, 1e5);
            // the closed form cancels: R2⁴ − R1⁴ and (R2² − R1²)²/ln(R2/R1) agree to about
            // (h/R)² of R2⁴, so its round-off is ε·R2⁴ over the bracket
            let bracket = e * 8.0 * a.viscosity * a.length / (std::f64::consts::PI * 1e5);
            let tol = 64.0 * f64::EPSILON * r2.powi(4) / bracket;
            assert!((q - e).abs() <= tol * e, "{r1} {r2}: {q} vs {e} (tol {tol:e})");
        }
    }

    #[test]
    fn thin_annulus_tends_to_the_slit_on_the_mean_circumference() {
        // the curvature correction is O(h/R̄): the error must fall in proportion
        let mut errs = Vec::new();
        for ratio in [1e-1, 1e-2, 1e-3] {
            let h = 1e-3;
            let rbar = h / ratio;
            let a = Annulus { inner: rbar - 0.5 * h, outer: rbar + 0.5 * h, length: 0.01, viscosity: 0.2 };
            let s = Slit { gap: h, width: 2.0 * std::f64::consts::PI * rbar, length: 0.01, viscosity: 0.2 };
            let tau = 5e3;
            let dp = 3.0 * a.onset_pressure_drop(tau);
            let qa = a.flow_rate(dp, tau);
            let qs = s.flow_rate(&YieldProfile::constant(tau), dp);
            errs.push(((qa - qs) / qs).abs());
        }
        assert!(errs[1] < 0.2 * errs[0] && errs[2] < 0.2 * errs[1], "{errs:?}");
        assert!(errs[2] < 1e-5, "{errs:?}");
    }

    #[test]
    fn pressure_drop_inverts_flow_rate_and_arrest_is_the_onset() {
        let a = Annulus { inner: 3.5e-3, outer: 4.5e-3, length: 6e-3, viscosity: 0.28 };
        for tau in [0.0, 2e3, 5e4] {
            for q in [1e-7, 1e-6, 1e-5] {
                let dp = a.pressure_drop(q, tau).unwrap();
                assert!((a.flow_rate(dp, tau) - q).abs() <= 1e-10 * q, "{tau} {q}");
            }
            assert_eq!(a.flow_rate(0.999_999 * a.onset_pressure_drop(tau), tau), 0.0);
        }
    }
}
