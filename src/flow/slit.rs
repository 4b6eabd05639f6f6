//! Fully developed flow of a Bingham fluid between parallel plates (valve mode), exact for
//! any yield-stress profile across the gap.
//!
//! Gap h, width w, length L, pressure gradient G = Δp/L, plastic viscosity μ, s the distance
//! from the mid-plane (0 ≤ s ≤ h/2), yield stress τ0(s) symmetric about the mid-plane.
//!
//! * Momentum balance, whatever the rheology: τ(s) = G·s.
//! * Bingham: γ̇(s) = (G s − τ0(s))₊ / μ, so the flow rate is
//!   **Q = (2w/μ) ∫₀^{h/2} s (G s − τ0(s))₊ ds** (integration by parts with u(h/2) = 0),
//!   and the velocity u(s) = (1/μ) ∫ₛ^{h/2} (G t − τ0(t))₊ dt.
//! * Constant τ0 (Buckingham–Reiner): Q = (w h³ G / 12μ)(1 − 3φ/2 + φ³/2) with
//!   φ = 2τ0/(G h) ≤ 1, written here as (1 − φ)²(2 + φ)/2 so that Q → 0 at the yield onset
//!   G → 2τ0/h is computed without cancellation; Q = 0 for φ ≥ 1.
//!
//! Profiles are piecewise polynomials of degree ≤ 2 in s (constant, piecewise linear from a
//! table, or the paper's quadratic τ0 = τc + k s²). On each piece G s − τ0(s) is a quadratic
//! whose roots are found in closed form; the integrals of its positive part are then exact
//! (two-point Gauss–Legendre is exact for the cubic s·(G s − τ0)).

use crate::error::{Error, Result};

/// Slit geometry and fluid viscosity, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slit {
    /// Gap h between the plates (along the field), m.
    pub gap: f64,
    /// Width w of the plates (across the flow), m.
    pub width: f64,
    /// Length L of the active region (along the flow), m.
    pub length: f64,
    /// Plastic viscosity μ, Pa·s.
    pub viscosity: f64,
}

/// One polynomial piece τ0(s) = c0 + c1 s + c2 s² on [a, b].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Piece {
    a: f64,
    b: f64,
    c: [f64; 3],
}

/// Yield stress across the half gap, as a function of the distance s from the mid-plane.
#[derive(Clone, Debug, PartialEq)]
pub struct YieldProfile {
    pieces: Vec<Piece>,
    kind: ProfileKind,
}

/// Which model a profile stands for (names the `model` in outputs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileKind {
    Constant,
    Quadratic,
    Table,
}

impl YieldProfile {
    /// Constant τ0 (Pa) across the gap: the Buckingham model.
    pub fn constant(tau0: f64) -> YieldProfile {
        YieldProfile { pieces: vec![Piece { a: 0.0, b: f64::INFINITY, c: [tau0, 0.0, 0.0] }], kind: ProfileKind::Constant }
    }

    /// τ0(s) = τc + (τw − τc)(s / (h/2))²: `centre` at the mid-plane, `wall` at the plates
    /// (Pa); the paper's modified Buckingham profile.
    pub fn quadratic(centre: f64, wall: f64, gap: f64) -> YieldProfile {
        let half = 0.5 * gap;
        YieldProfile {
            pieces: vec![Piece { a: 0.0, b: f64::INFINITY, c: [centre, 0.0, (wall - centre) / (half * half)] }],
            kind: ProfileKind::Quadratic,
        }
    }

    /// Piecewise-linear τ0 through `points` (s in m from the mid-plane, τ0 in Pa), s strictly
    /// increasing from 0; held constant beyond the last point.
    pub fn table(points: &[(f64, f64)]) -> std::result::Result<YieldProfile, String> {
        if points.len() < 2 {
            return Err(format!("a yield profile needs at least 2 points, got {}", points.len()));
        }
        if points[0].0 != 0.0 {
            return Err(format!("the first point must be at s = 0 (the mid-plane), got s = {}", points[0].0));
        }
        for (i, w) in points.windows(2).enumerate() {
            if !(w[1].0 > w[0].0) {
                return Err(format!("s must increase strictly: row {} has s = {} after {}", i + 2, w[1].0, w[0].0));
            }
        }
        if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !(p.1.is_finite() && p.1 >= 0.0 && p.0.is_finite())) {
            return Err(format!("row {}: τ0 must be a finite number ≥ 0 Pa (got s = {}, τ0 = {})", i + 1, p.0, p.1));
        }
        let mut pieces: Vec<Piece> = points
            .windows(2)
            .map(|w| {
                let slope = (w[1].1 - w[0].1) / (w[1].0 - w[0].0);
                Piece { a: w[0].0, b: w[1].0, c: [w[0].1 - slope * w[0].0, slope, 0.0] }
            })
            .collect();
        let last = points[points.len() - 1];
        pieces.push(Piece { a: last.0, b: f64::INFINITY, c: [last.1, 0.0, 0.0] });
        Ok(YieldProfile { pieces, kind: ProfileKind::Table })
    }

    pub fn kind(&self) -> ProfileKind {
        self.kind
    }

    /// τ0(s), Pa.
    pub fn at(&self, s: f64) -> f64 {
        let p = self.pieces.iter().find(|p| s <= p.b).unwrap_or(self.pieces.last().unwrap());
        p.c[0] + s * (p.c[1] + s * p.c[2])
    }

    /// Pieces restricted to [0, half], in order.
    fn on(&self, half: f64) -> impl Iterator<Item = Piece> + '_ {
        self.pieces.iter().filter(move |p| p.a < half).map(move |p| Piece { b: p.b.min(half), ..*p })
    }

    /// Largest τ0 on [0, half].
    fn max_on(&self, half: f64) -> f64 {
        self.on(half)
            .flat_map(|p| {
                let mut v = vec![eval(p.c, p.a), eval(p.c, p.b)];
                if p.c[2] != 0.0 {
                    let s = -p.c[1] / (2.0 * p.c[2]);
                    if s > p.a && s < p.b {
                        v.push(eval(p.c, s));
                    }
                }
                v
            })
            .fold(0.0, f64::max)
    }
}

fn eval(c: [f64; 3], s: f64) -> f64 {
    c[0] + s * (c[1] + s * c[2])
}

/// Real roots of α s² + β s + γ strictly inside (a, b), ascending, computed without
/// cancellation (at most two; no allocation).
fn roots_in(alpha: f64, beta: f64, gamma: f64, a: f64, b: f64) -> ([f64; 2], usize) {
    let mut r = [0.0; 2];
    let mut n = 0;
    let mut push = |x: f64| {
        if x > a && x < b {
            r[n] = x;
            n += 1;
        }
    };
    if alpha == 0.0 {
        if beta != 0.0 {
            push(-gamma / beta);
        }
    } else {
        let disc = beta * beta - 4.0 * alpha * gamma;
        if disc >= 0.0 {
            let q = -0.5 * (beta + beta.signum() * disc.sqrt());
            if q != 0.0 {
                push(q / alpha);
                push(gamma / q);
            } else {
                push(0.0);
            }
        }
    }
    if n == 2 && r[1] < r[0] {
        r.swap(0, 1);
    }
    (r, n)
}

/// The sub-intervals of [lo, hi] between the roots of f on it, as (start, end) pairs.
fn cut(alpha: f64, beta: f64, gamma: f64, lo: f64, hi: f64) -> impl Iterator<Item = (f64, f64)> {
    let (r, n) = roots_in(alpha, beta, gamma, lo, hi);
    let mut pts = [lo, hi, hi, hi];
    pts[1..=n].copy_from_slice(&r[..n]);
    pts[n + 1] = hi;
    (0..=n).map(move |i| (pts[i], pts[i + 1]))
}

/// Integrals over the yielded part of [a, b] (where f(s) = G s − τ0(s) > 0), all exact:
/// ∫ f₊ ds, ∫ s f₊ ds and ∫_{f>0} s² ds (the last is ∂/∂G of the second).
#[derive(Clone, Copy, Debug, Default)]
struct Yielded {
    value: f64,
    moment: f64,
    slope: f64,
}

fn yielded_integrals(p: &YieldProfile, g: f64, a: f64, b: f64) -> Yielded {
    let mut t = Yielded::default();
    for piece in p.pieces.iter().filter(|q| q.b > a && q.a < b) {
        let (lo, hi) = (piece.a.max(a), piece.b.min(b));
        // f(s) = −c0 + (G − c1) s − c2 s²
        let (al, be, ga) = (-piece.c[2], g - piece.c[1], -piece.c[0]);
        let f = |s: f64| ga + s * (be + s * al);
        if al == 0.0 && f(lo) <= 0.0 && f(hi) <= 0.0 {
            continue; // a linear piece unyielded at both ends is unyielded throughout
        }
        for (x0, x1) in cut(al, be, ga, lo, hi) {
            if x1 <= x0 || f(0.5 * (x0 + x1)) <= 0.0 {
                continue;
            }
            // two-point Gauss–Legendre: exact for polynomials of degree ≤ 3
            let (m, h) = (0.5 * (x0 + x1), 0.5 * (x1 - x0));
            let d = h / 3f64.sqrt();
            let (s0, s1) = (m - d, m + d);
            t.value += h * (f(s0) + f(s1));
            t.moment += h * (s0 * f(s0) + s1 * f(s1));
            t.slope += h * (s0 * s0 + s1 * s1);
        }
    }
    t
}

/// ∫ₐᵇ sᵏ (G s − τ0(s))₊ ds over the pieces, k = 0 or 1; exact.
fn positive_integral(p: &YieldProfile, g: f64, a: f64, b: f64, moment: bool) -> f64 {
    let t = yielded_integrals(p, g, a, b);
    if moment { t.moment } else { t.value }
}

/// Zone of a point across the gap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Zone {
    /// Sheared: |τ| > τ0.
    Yielded,
    /// Unyielded and moving as a rigid plug.
    Plug,
    /// Unyielded and at rest (attached to a wall).
    Stagnant,
}

/// A point of a velocity profile.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ProfilePoint {
    /// Distance from the mid-plane, m (negative on the lower half).
    pub s_m: f64,
    pub u_m_s: f64,
    pub zone: Zone,
}

impl Slit {
    /// Checks the geometry; names the bad field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in
            [("slit.gap", self.gap), ("slit.width", self.width), ("slit.length", self.length), ("slit.viscosity", self.viscosity)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(field, format!("must be a positive finite number (SI units), got {v}")));
            }
        }
        Ok(())
    }

    fn half(&self) -> f64 {
        0.5 * self.gap
    }

    /// Flow rate Q (m³/s) at pressure drop Δp (Pa) for the yield profile; exact.
    pub fn flow_rate(&self, profile: &YieldProfile, dp: f64) -> f64 {
        if dp <= 0.0 {
            return 0.0;
        }
        let g = dp / self.length;
        if profile.kind == ProfileKind::Constant {
            return self.buckingham_flow_rate(profile.pieces[0].c[0], g);
        }
        2.0 * self.width / self.viscosity * positive_integral(profile, g, 0.0, self.half(), true)
    }

    /// Buckingham–Reiner closed form, G = Δp/L in Pa/m.
    fn buckingham_flow_rate(&self, tau0: f64, g: f64) -> f64 {
        let newtonian = self.width * self.gap.powi(3) * g / (12.0 * self.viscosity);
        if tau0 <= 0.0 {
            return newtonian;
        }
        let phi = 2.0 * tau0 / (g * self.gap);
        if phi >= 1.0 {
            return 0.0;
        }
        // 1 − φ = (G h − 2τ0)/(G h), formed from the difference of the stresses
        let one_minus = (g * self.gap - 2.0 * tau0) / (g * self.gap);
        newtonian * one_minus * one_minus * (2.0 + phi) * 0.5
    }

    /// Pressure drop at which flow starts, Pa: L · min over s of τ0(s)/s.
    pub fn onset_pressure_drop(&self, profile: &YieldProfile) -> f64 {
        let mut best = f64::INFINITY;
        for p in profile.on(self.half()) {
            let ratio = |s: f64| {
                if s > 0.0 {
                    eval(p.c, s) / s
                } else if p.c[0] > 0.0 {
                    f64::INFINITY
                } else {
                    p.c[1]
                }
            };
            best = best.min(ratio(p.a)).min(ratio(p.b));
            if p.c[0] > 0.0 && p.c[2] > 0.0 {
                let s = (p.c[0] / p.c[2]).sqrt();
                if s > p.a && s < p.b {
                    best = best.min(ratio(s));
                }
            }
        }
        best.max(0.0) * self.length
    }

    /// Pressure drop Δp (Pa) that drives flow rate Q (m³/s): the root of the monotone Q(Δp),
    /// to round-off. Q = 0 gives the onset pressure drop.
    pub fn pressure_drop(&self, profile: &YieldProfile, q: f64) -> Result<f64> {
        if !(q.is_finite() && q >= 0.0) {
            return Err(Error::invalid("slit.flow_rate", format!("must be a finite number ≥ 0 m³/s, got {q}")));
        }
        let onset = self.onset_pressure_drop(profile);
        if q == 0.0 {
            return Ok(onset);
        }
        if profile.kind == ProfileKind::Constant {
            return Ok(self.buckingham_pressure_drop(profile.pieces[0].c[0], q));
        }
        // Q(G) ≥ Q_Buckingham(G, τmax) ≥ (w h³/12μ)(G − 3τmax/h): an upper bracket
        let tmax = profile.max_on(self.half());
        let hi = (12.0 * self.viscosity * q / (self.width * self.gap.powi(3)) + 3.0 * tmax / self.gap) * self.length;
        // Q is convex in Δp (∂Q/∂G = (2w/μ)∫_{yielded} s² ds grows with the yielded set), so
        // Newton from the upper end descends monotonically onto the root
        let scale = 2.0 * self.width / self.viscosity;
        let half = self.half();
        let f = |dp: f64| {
            let t = yielded_integrals(profile, dp / self.length, 0.0, half);
            (scale * t.moment - q, scale * t.slope / self.length)
        };
        Ok(convex_root(f, onset, hi.max(onset)))
    }

    /// Buckingham–Reiner Δp(Q): with q̂ = 6μQ/(w h² τ0) the cubic φ³ − (3 + 2q̂)φ + 2 = 0 has
    /// one root φ in (0, 1]; it is solved in φ when φ < ½ and in ε = 1 − φ otherwise, so that
    /// both the Newtonian limit (φ → 0) and the onset (φ → 1) keep full relative precision.
    fn buckingham_pressure_drop(&self, tau0: f64, q: f64) -> f64 {
        if tau0 <= 0.0 {
            return 12.0 * self.viscosity * q * self.length / (self.width * self.gap.powi(3));
        }
        let qh = 6.0 * self.viscosity * q / (self.width * self.gap * self.gap * tau0);
        let phi = if qh > 0.625 {
            // h(φ) = φ³ − (3 + 2q̂)φ + 2, decreasing on [0, ½], h(0) = 2 > 0 ≥ h(½)
            monotone_root(|p| -(p * p * p - (3.0 + 2.0 * qh) * p + 2.0), 0.0, 0.5)
        } else {
            // g(ε) = ε²(3 − ε) − 2q̂(1 − ε), increasing on [0, ½], g(0) ≤ 0 ≤ g(½)
            let eps = monotone_root(|e| e * e * (3.0 - e) - 2.0 * qh * (1.0 - e), 0.0, 0.5);
            1.0 - eps
        };
        2.0 * tau0 / (self.gap * phi) * self.length
    }

    /// Fraction of the gap that is unyielded (plug and stagnant layers), in [0, 1].
    pub fn plug_fraction(&self, profile: &YieldProfile, dp: f64) -> f64 {
        let g = dp.max(0.0) / self.length;
        let half = self.half();
        let mut yielded = 0.0;
        for p in profile.on(half) {
            let (al, be, ga) = (-p.c[2], g - p.c[1], -p.c[0]);
            for (x0, x1) in cut(al, be, ga, p.a, p.b) {
                let m = 0.5 * (x0 + x1);
                if ga + m * (be + m * al) > 0.0 {
                    yielded += x1 - x0;
                }
            }
        }
        (1.0 - yielded / half).clamp(0.0, 1.0)
    }

    /// Velocity u(s) at `n` points across the whole gap (s from −h/2 to h/2), with zones.
    pub fn velocity_profile(&self, profile: &YieldProfile, dp: f64, n: usize) -> Vec<ProfilePoint> {
        let g = dp.max(0.0) / self.length;
        let half = self.half();
        let n = n.max(3);
        (0..n)
            .map(|i| {
                let s = -half + self.gap * i as f64 / (n - 1) as f64;
                let a = s.abs();
                let u = positive_integral(profile, g, a, half, false) / self.viscosity;
                let zone = if g * a > profile.at(a) {
                    Zone::Yielded
                } else if u > 0.0 {
                    Zone::Plug
                } else {
                    Zone::Stagnant
                };
                ProfilePoint { s_m: s, u_m_s: u, zone }
            })
            .collect()
    }
}

/// Root of an increasing convex function on [lo, hi] with f(lo) ≤ 0 ≤ f(hi), given f and
/// f′: Newton from `hi` (tangents of a convex function cross zero at or right of the root,
/// so every iterate is an upper bracket), bisection whenever a step would leave the bracket
/// or round-off breaks the ordering, stopping at a step below 2 ulp. Quadratic convergence
/// at a simple root, linear (still bounded by the cap) where f′ vanishes at the root.
pub fn convex_root(f: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64) -> f64 {
    let (mut x, (mut fx, mut dfx)) = (hi, f(hi));
    if fx <= 0.0 {
        return hi;
    }
    for _ in 0..400 {
        let newton = x - fx / dfx;
        if newton.is_finite() && (newton - x).abs() <= 2.0 * f64::EPSILON * x.abs() {
            return newton.clamp(lo, hi);
        }
        let next = if newton.is_finite() && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if next <= lo || next >= hi {
            return x; // the bracket holds no float between its ends
        }
        x = next;
        (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if fx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
    }
    x
}

/// Root of an increasing function f on [lo, hi] with f(lo) ≤ 0 ≤ f(hi), to the last bit:
/// regula falsi (Illinois) steps, bisection whenever they stall, stopping when the bracket
/// holds no float between its ends. Always terminates (at most ~2200 halvings of an f64
/// interval; in practice 10–60 evaluations).
pub fn monotone_root(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let (mut flo, mut fhi) = (f(lo), f(hi));
    if flo >= 0.0 {
        return lo;
    }
    if fhi <= 0.0 {
        return hi;
    }
    let mut side = 0i8;
    for k in 0..4000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        // every third step bisects, so the bracket at least halves every three steps
        let x = if k % 3 == 2 {
            mid
        } else {
            let x = hi - fhi * (hi - lo) / (fhi - flo);
            if x > lo && x < hi { x } else { mid }
        };
        let fx = f(x);
        if fx == 0.0 {
            return x;
        }
        if fx < 0.0 {
            lo = x;
            flo = fx;
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        } else {
            hi = x;
            fhi = fx;
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        }
    }
    if f(lo).abs() <= f(hi).abs() { lo } else { hi }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slit() -> Slit {
        Slit { gap: 1e-3, width: 3e-3, length: 20e-3, viscosity: 0.1 }
    }

    #[test]
    fn newtonian_limit_is_exact() {
        let s = slit();
        let q = s.flow_rate(&YieldProfile::constant(0.0), 1e5);
        let exact = s.width * s.gap.powi(3) * (1e5 / s.length) / (12.0 * s.viscosity);
        assert_eq!(q, exact);
    }

    #[test]
    fn no_flow_below_onset() {
        let s = slit();
        let p = YieldProfile::constant(1e4);
        let onset = 2.0 * 1e4 / s.gap * s.length;
        assert!((s.onset_pressure_drop(&p) - onset).abs() <= 4.0 * f64::EPSILON * onset);
        assert_eq!(s.flow_rate(&p, onset * (1.0 - 1e-12)), 0.0);
        assert!(s.flow_rate(&p, onset * (1.0 + 1e-6)) > 0.0);
        assert_eq!(s.pressure_drop(&p, 0.0).unwrap(), s.onset_pressure_drop(&p));
    }

    #[test]
    fn quadratic_equal_ends_is_constant() {
        let s = slit();
        let a = s.flow_rate(&YieldProfile::quadratic(5e3, 5e3, s.gap), 3e5);
        let b = s.flow_rate(&YieldProfile::constant(5e3), 3e5);
        assert!((a - b).abs() <= 1e-13 * b, "{a} {b}");
    }
}
