//! How a sphere magnetises: the material law M(H) and the relation between the field a
//! sphere feels and the field inside it.
//!
//! * [`Linear`]: M = χ H.
//! * [`Tanh`] (the paper's law, eq. 10): M = Ms tanh(χ H / Ms), saturating at Ms, with slope
//!   χ at H = 0. The paper's particles: χ = 5.25, Ms = 2.1 T / μ0 = 1.671e6 A/m.
//!
//! Both act along H (isotropic, no hysteresis). [`Sphere`] adds the choice of internal
//! field: `Demagnetisation::None` takes the material's field as the applied one, Hᵢ = H (the
//! paper's literal model, which gives its m = V·M ≈ 6.09e-11 A·m² for R = 2.5 µm in
//! H = 2e5 A/m); `Demagnetisation::Sphere` solves Hᵢ = H − M(Hᵢ)/3, the uniform internal field
//! of a magnetised sphere (m = 2.48e-11 A·m² for the same sphere: Hᵢ = 7.35e4 A/m).

use super::particles::sphere_volume;

/// A material law M(H) for the magnitudes (A/m), with its derivative.
pub trait Magnetization: Send + Sync + std::fmt::Debug {
    /// |M| for an internal field of magnitude `h` ≥ 0, A/m.
    fn magnetization(&self, h: f64) -> f64;
    /// dM/dH at `h`.
    fn slope(&self, h: f64) -> f64;
    /// The initial susceptibility dM/dH at H = 0.
    fn initial_susceptibility(&self) -> f64 {
        self.slope(0.0)
    }
    /// The saturation magnetisation Ms, A/m, for a law that saturates.
    fn saturation(&self) -> Option<f64> {
        None
    }
}

/// M = χ H.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    pub chi: f64,
}

impl Magnetization for Linear {
    fn magnetization(&self, h: f64) -> f64 {
        self.chi * h
    }
    fn slope(&self, _h: f64) -> f64 {
        self.chi
    }
}

/// M = Ms tanh(χ H / Ms) (paper eq. 10).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tanh {
    pub chi: f64,
    /// Saturation magnetisation, A/m.
    pub ms: f64,
}

impl Magnetization for Tanh {
    fn magnetization(&self, h: f64) -> f64 {
        self.ms * (self.chi * h / self.ms).tanh()
    }
    fn slope(&self, h: f64) -> f64 {
        let t = (self.chi * h / self.ms).tanh();
        self.chi * (1.0 - t * t)
    }
    fn saturation(&self) -> Option<f64> {
        Some(self.ms)
    }
}

/// Which field the material law sees (`"none"` or `"sphere"` in a scene).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Demagnetisation {
    /// Hᵢ = H: the applied (external plus neighbours') field itself, the paper's model.
    #[default]
    None,
    /// Hᵢ = H − M/3: the internal field of a uniformly magnetised sphere.
    Sphere,
}

/// A magnetisable sphere's material: a law and a demagnetisation choice.
#[derive(Clone, Debug)]
pub struct Sphere {
    pub law: std::sync::Arc<dyn Magnetization>,
    pub demag: Demagnetisation,
}

impl Sphere {
    /// |M| of a sphere in an applied field of magnitude `h` (A/m). With demagnetisation this
    /// solves Hᵢ + M(Hᵢ)/3 = h by Newton from Hᵢ = h; the left side is increasing, so the root
    /// is unique and the iteration, safeguarded by bisection, converges.
    pub fn magnetization(&self, h: f64) -> f64 {
        match self.demag {
            Demagnetisation::None => self.law.magnetization(h),
            Demagnetisation::Sphere => {
                let (mut lo, mut hi) = (0.0, h);
                let mut hi_in = h / (1.0 + self.law.initial_susceptibility() / 3.0);
                for _ in 0..100 {
                    let g = hi_in + self.law.magnetization(hi_in) / 3.0 - h;
                    if g > 0.0 {
                        hi = hi_in;
                    } else {
                        lo = hi_in;
                    }
                    let step = g / (1.0 + self.law.slope(hi_in) / 3.0);
                    let mut next = hi_in - step;
                    if !(next > lo && next < hi) {
                        next = 0.5 * (lo + hi);
                    }
                    if (next - hi_in).abs() <= 4.0 * f64::EPSILON * h {
                        hi_in = next;
                        break;
                    }
                    hi_in = next;
                }
                self.law.magnetization(hi_in)
            }
        }
    }

    /// The moment of a sphere of radius `r` in an applied field of magnitude `h`, A·m².
    pub fn moment(&self, r: f64, h: f64) -> f64 {
        sphere_volume(r) * self.magnetization(h)
    }

    /// The material's secant susceptibility M/Hᵢ in an applied field of magnitude `h` > 0: the
    /// linear χ that magnetises the sphere as much at this field (Hᵢ = h without
    /// demagnetisation, h − M/3 with it). The corrected pair model takes its table at this χ.
    pub fn secant_susceptibility(&self, h: f64) -> f64 {
        let m = self.magnetization(h);
        match self.demag {
            Demagnetisation::None => m / h,
            Demagnetisation::Sphere => m / (h - m / 3.0),
        }
    }

    /// The sphere's polarisability factor β, with m = 4π a³ β H for a linear law:
    /// β = χ/3 with `Demagnetisation::None` and the Clausius–Mossotti factor
    /// β = (μr − 1)/(μr + 2) = χ/(χ + 3) with `Demagnetisation::Sphere`. For the tanh law this is
    /// the low-field value (χ its initial slope); the two-sphere closed forms of the mutual model
    /// (`F/F_fixed = 1/(1 − 2β(a/d)³)²` along the line of centres, `1/(1 + β(a/d)³)²` across)
    /// hold exactly only for a linear law.
    pub fn beta(&self) -> f64 {
        let chi = self.law.initial_susceptibility();
        match self.demag {
            Demagnetisation::None => chi / 3.0,
            Demagnetisation::Sphere => chi / (chi + 3.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::MU0;
    use std::sync::Arc;

    fn paper() -> Tanh {
        Tanh { chi: 5.25, ms: 2.1 / MU0 }
    }

    #[test]
    fn paper_moment_is_6_09e_11() {
        let s = Sphere { law: Arc::new(paper()), demag: Demagnetisation::None };
        let m = s.moment(2.5e-6, 2e5);
        assert!((m - 6.09e-11).abs() < 0.005e-11, "m = {m}");
    }

    #[test]
    fn demagnetised_sphere_satisfies_its_equation() {
        for law in [Arc::new(paper()) as Arc<dyn Magnetization>, Arc::new(Linear { chi: 5.25 })] {
            let s = Sphere { law: law.clone(), demag: Demagnetisation::Sphere };
            for h in [0.0, 1e3, 2e5, 1e7] {
                let m = s.magnetization(h);
                // Hᵢ = h − M/3 and M = law(Hᵢ).
                // Round-off: Hᵢ carries ~ε(h + M) and the law multiplies it by at most χ.
                let hi = h - m / 3.0;
                let tol = 8.0 * f64::EPSILON * (1.0 + 5.25) * (h + m).max(1.0);
                assert!((law.magnetization(hi) - m).abs() <= tol, "h = {h}: M = {m}, law(Hᵢ) = {}", law.magnetization(hi));
            }
        }
        let lin = Sphere { law: Arc::new(Linear { chi: 5.25 }), demag: Demagnetisation::Sphere };
        let want = 3.0 * 5.25 / (5.25 + 3.0) * 2e5;
        assert!((lin.magnetization(2e5) - want).abs() <= 8.0 * f64::EPSILON * want);
    }
}
