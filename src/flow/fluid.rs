//! The MR fluid's yield stress as a function of the flux density in the fluid, τ0(B).
//!
//! Shipped law: **Carlson & Jolly**, for LORD hydrocarbon-based fluids as a function of the
//! particle volume fraction φ and the field H in the fluid (J.D. Carlson, M.R. Jolly, "MR
//! fluid, foam and elastomer devices", Mechatronics 10 (2000) 555–569):
//!
//! * τ0(H) = C · 271 700 · φ^1.5239 · tanh(6.33·10⁻⁶ H)   (Pa, H in A/m; C = 1 for a
//!   hydrocarbon carrier, 1.16 water, 0.95 silicone oil),
//! * B(H) = 1.91 φ^1.133 · (1 − exp(−10.97 μ0 H)) + μ0 H   (T),
//!
//! so τ0(B) = τ0(H(B)) with H(B) the inverse of the (increasing) B(H). The coefficients are
//! those quoted from that paper throughout the MR-device literature; they were not re-checked
//! against the original here. Volume fractions of the named fluids are LORD's: MRF-122EG
//! 22 %, MRF-132DG 32 %, MRF-140CG 40 % (also Kubík et al. 2023, Table 1).
//!
//! A table law reads a CSV of (B in T, τ0 in Pa) and interpolates linearly, constant beyond
//! the last point (saturation).

use crate::error::{Error, Result};
use crate::flow::slit::monotone_root;
use crate::units::MU0;
use std::path::Path;

/// τ0 from the flux density in the fluid.
pub trait YieldLaw: Send + Sync {
    /// Yield stress in Pa at |B| = `b` T in the fluid.
    fn yield_stress(&self, b: f64) -> f64;
    /// Where the law comes from, for reports.
    fn source(&self) -> String;
}

/// The Carlson–Jolly law (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarlsonJolly {
    /// Particle volume fraction φ (0–0.5).
    pub volume_fraction: f64,
    /// Carrier factor C.
    pub carrier: f64,
    pub name: &'static str,
}

impl CarlsonJolly {
    /// LORD MRF-132DG (φ = 0.32, hydrocarbon).
    pub const MRF_132DG: CarlsonJolly = CarlsonJolly { volume_fraction: 0.32, carrier: 1.0, name: "MRF-132DG" };
    /// LORD MRF-140CG (φ = 0.40, hydrocarbon).
    pub const MRF_140CG: CarlsonJolly = CarlsonJolly { volume_fraction: 0.40, carrier: 1.0, name: "MRF-140CG" };
    /// LORD MRF-122EG (φ = 0.22, hydrocarbon).
    pub const MRF_122EG: CarlsonJolly = CarlsonJolly { volume_fraction: 0.22, carrier: 1.0, name: "MRF-122EG" };

    /// τ0(H), Pa, H in A/m.
    pub fn yield_stress_h(&self, h: f64) -> f64 {
        self.carrier * 271_700.0 * self.volume_fraction.powf(1.5239) * (6.33e-6 * h.abs()).tanh()
    }

    /// B(H) in the fluid, T.
    pub fn flux_density(&self, h: f64) -> f64 {
        1.91 * self.volume_fraction.powf(1.133) * -(-10.97 * MU0 * h).exp_m1() + MU0 * h
    }

    /// H(B), A/m: inverse of the increasing B(H) (B(H) ≥ μ0 H bounds the root).
    pub fn field(&self, b: f64) -> f64 {
        let b = b.abs();
        if b == 0.0 {
            return 0.0;
        }
        monotone_root(|h| self.flux_density(h) - b, 0.0, b / MU0)
    }
}

impl YieldLaw for CarlsonJolly {
    fn yield_stress(&self, b: f64) -> f64 {
        self.yield_stress_h(self.field(b))
    }
    fn source(&self) -> String {
        format!(
            "{}: Carlson & Jolly, Mechatronics 10 (2000) 555–569, τ0 = {}·271700·φ^1.5239·tanh(6.33e-6 H), φ = {}",
            self.name, self.carrier, self.volume_fraction
        )
    }
}

/// A tabulated τ0(B) (B in T increasing, τ0 in Pa), linear between points, constant beyond.
#[derive(Clone, Debug, PartialEq)]
pub struct TableLaw {
    pub points: Vec<(f64, f64)>,
    pub source: String,
}

impl TableLaw {
    /// Reads a CSV with header `B_T,tau0_Pa`; lines starting with `#` are comments (a
    /// `# source: …` line is kept as the source).
    pub fn read(path: &Path) -> Result<TableLaw> {
        let (points, source) = crate::io::read_two_columns(path, ["B_T", "tau0_Pa"])?;
        for (i, w) in points.windows(2).enumerate() {
            if w[1].0 <= w[0].0 {
                return Err(Error::input(path, format!("row {}: B_T must increase, {} follows {}", i + 2, w[1].0, w[0].0)));
            }
        }
        if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| p.0 < 0.0 || p.1 < 0.0) {
            return Err(Error::input(path, format!("row {}: B_T and tau0_Pa must be ≥ 0, got {} and {}", i + 1, p.0, p.1)));
        }
        if points.len() < 2 {
            return Err(Error::input(path, "a τ0(B) table needs at least two rows"));
        }
        Ok(TableLaw { points, source: source.unwrap_or_else(|| format!("table {}", path.display())) })
    }
}

impl YieldLaw for TableLaw {
    fn yield_stress(&self, b: f64) -> f64 {
        let b = b.abs();
        let p = &self.points;
        if b <= p[0].0 {
            return p[0].1;
        }
        match p.windows(2).find(|w| b <= w[1].0) {
            Some(w) => w[0].1 + (b - w[0].0) * (w[1].1 - w[0].1) / (w[1].0 - w[0].0),
            None => p[p.len() - 1].1,
        }
    }
    fn source(&self) -> String {
        self.source.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_inverts_flux_density() {
        let f = CarlsonJolly::MRF_132DG;
        for h in [1e2, 1e4, 1e5, 1e6] {
            let b = f.flux_density(h);
            assert!((f.field(b) - h).abs() <= 1e-12 * h, "{h}");
        }
    }

    #[test]
    fn saturation_value() {
        // τ0(∞) = 271700 · 0.32^1.5239 ≈ 47.9 kPa, LORD's ~48 kPa for MRF-132DG
        let f = CarlsonJolly::MRF_132DG;
        let sat = f.yield_stress_h(1e9);
        assert!((sat - 271_700.0 * 0.32f64.powf(1.5239)).abs() < 1e-9 * sat);
        assert!((47_000.0..49_000.0).contains(&sat));
    }
}
