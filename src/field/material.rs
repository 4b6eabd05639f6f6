//! Magnetic materials as reluctivity laws ν(B²) = H/B.
//!
//! * Linear: ν = 1/(μ0 μr).
//! * Nonlinear, from a B–H table (H in A/m, B in T), FEMM style: the table is turned into
//!   ν_k = H_k/B_k at the knots x_k = B_k², and ν is **piecewise linear in B²** between
//!   knots (ν(0) = H₁/B₁, the initial slope). Beyond the last row the curve goes on with the
//!   slope μ0 (H = H_n + (B − B_n)/μ0, fully saturated iron), sampled into extra knots up to
//!   20·B_n so that the same piecewise-linear table can be handed to GetDP
//!   (`InterpolationLinear`) and both codes use one law; past the last knot ν is extended
//!   linearly in B².
//! * Lamination fill factor f (FEMM's in-plane model): B_eff(H) = f·B(H) + (1 − f)·μ0·H, applied
//!   to the table rows before the knots are made.
//!
//! The Newton Jacobian of the planar problem needs ν and dν/d(B²): the differential
//! reluctivity tensor is ν I + 2 (dν/dB²) B⊗B. On load the table must have H and B strictly
//! increasing (a row that breaks this is an error naming it), and the interpolated curve must
//! keep dH/dB = ν + 2B² dν/dB² > 0 on every segment (else the energy is not convex and Newton
//! has no unique answer): a table that fails is rejected with the segment named.

use crate::units::MU0;
use std::path::Path;

/// A reluctivity law.
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Constant relative permeability μr.
    Linear { mu_r: f64 },
    /// Piecewise-linear ν(B²).
    Nonlinear(BhCurve),
}

impl Material {
    /// (ν, dν/d(B²)) at B² (T²), in m/H and m/(H·T²).
    pub fn nu(&self, b2: f64) -> (f64, f64) {
        match self {
            Material::Linear { mu_r } => (1.0 / (MU0 * mu_r), 0.0),
            Material::Nonlinear(c) => c.nu(b2),
        }
    }

    /// Magnetic energy density w(B) = ∫₀^B H db = ½ ∫₀^{B²} ν(x) dx, J/m³.
    pub fn energy_density(&self, b2: f64) -> f64 {
        match self {
            Material::Linear { mu_r } => 0.5 * b2 / (MU0 * mu_r),
            Material::Nonlinear(c) => c.energy_density(b2),
        }
    }

    pub fn is_linear(&self) -> bool {
        matches!(self, Material::Linear { .. })
    }
}

/// ν piecewise linear in x = B²: knots (x_k, ν_k), x_0 = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct BhCurve {
    /// B² at the knots, T², ascending from 0.
    pub b2: Vec<f64>,
    /// ν at the knots, m/H.
    pub nu: Vec<f64>,
    /// ∫₀^{x_k} ν dx at the knots (for the energy).
    cumulative: Vec<f64>,
    /// Rows of the (fill-factor-corrected) table the knots came from: (H A/m, B T).
    pub table: Vec<(f64, f64)>,
}

/// Why a B–H table was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    #[error("row {row}: {what}")]
    Row { row: usize, what: String },
    #[error("{0}")]
    Table(String),
}

impl BhCurve {
    /// From table rows (H A/m, B T), `fill` the lamination fill factor in (0, 1]. Rows are
    /// numbered from 1 in errors. A leading (0, 0) row is optional.
    pub fn new(rows: &[(f64, f64)], fill: f64) -> Result<BhCurve, CurveError> {
        if !(fill > 0.0 && fill <= 1.0) {
            return Err(CurveError::Table(format!("fill_factor must be in (0, 1], got {fill}")));
        }
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(rows.len() + 1);
        for (i, &(h, b)) in rows.iter().enumerate() {
            let row = i + 1;
            if !(h.is_finite() && b.is_finite() && h >= 0.0 && b >= 0.0) {
                return Err(CurveError::Row { row, what: format!("H = {h} A/m, B = {b} T: both must be finite and ≥ 0") });
            }
            if h == 0.0 && b == 0.0 {
                if i == 0 {
                    continue;
                }
                return Err(CurveError::Row { row, what: "(0, 0) may only be the first row".into() });
            }
            if let Some(&(hp, bp)) = pts.last() {
                if !(h > hp && b > bp) {
                    return Err(CurveError::Row {
                        row,
                        what: format!(
                            "the curve is not monotone: H = {h} A/m, B = {b} T after H = {hp} A/m, B = {bp} T (both must increase)"
                        ),
                    });
                }
            } else if h == 0.0 || b == 0.0 {
                return Err(CurveError::Row { row, what: format!("H = {h} A/m, B = {b} T: only (0, 0) may have a zero") });
            }
            pts.push((h, b));
        }
        if pts.len() < 2 {
            return Err(CurveError::Table("a B–H table needs at least two rows besides (0, 0)".into()));
        }
        let table: Vec<(f64, f64)> = pts.iter().map(|&(h, b)| (h, fill * b + (1.0 - fill) * MU0 * h)).collect();
        let mut b2 = vec![0.0];
        let mut nu = vec![table[0].0 / table[0].1];
        for &(h, b) in &table {
            b2.push(b * b);
            nu.push(h / b);
        }
        // saturation: slope μ0 beyond the last row (for a laminated stack the slope of
        // f·B + (1 − f)μ0H with B at slope μ0 is μ0 as well)
        let (hn, bn) = *table.last().expect("two rows at least");
        for k in [1.02, 1.05, 1.1, 1.2, 1.35, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 6.0, 10.0, 20.0] {
            let b = bn * k;
            b2.push(b * b);
            nu.push((hn + (b - bn) / MU0) / b);
        }
        // dH/dB = ν + 2x dν/dx > 0 at both ends of every segment
        for k in 0..b2.len() - 1 {
            let s = (nu[k + 1] - nu[k]) / (b2[k + 1] - b2[k]);
            for (x, v) in [(b2[k], nu[k]), (b2[k + 1], nu[k + 1])] {
                if !(v + 2.0 * x * s > 0.0) {
                    let row = if k < table.len() {
                        format!("rows {}–{}", k.max(1), k + 1)
                    } else {
                        "the saturation extension".into()
                    };
                    return Err(CurveError::Table(format!(
                        "{row}: with ν interpolated linearly in B², H(B) decreases near B = {:.4} T (dH/dB = {:.3e}); add rows there",
                        x.sqrt(),
                        v + 2.0 * x * s
                    )));
                }
            }
        }
        let mut cumulative = vec![0.0];
        for k in 0..b2.len() - 1 {
            cumulative.push(cumulative[k] + 0.5 * (nu[k] + nu[k + 1]) * (b2[k + 1] - b2[k]));
        }
        Ok(BhCurve { b2, nu, cumulative, table })
    }

    /// Reads a CSV with header `H_A_per_m,B_T` (`#` comment lines allowed).
    pub fn read(path: &Path, fill: f64) -> crate::Result<BhCurve> {
        let (rows, _) = crate::io::read_two_columns(path, ["H_A_per_m", "B_T"])?;
        BhCurve::new(&rows, fill).map_err(|e| crate::Error::input(path, e.to_string()))
    }

    fn segment(&self, x: f64) -> usize {
        // last knot ≤ x, clamped to a valid segment start
        match self.b2.binary_search_by(|k| k.total_cmp(&x)) {
            Ok(i) => i.min(self.b2.len() - 2),
            Err(i) => i.saturating_sub(1).min(self.b2.len() - 2),
        }
    }

    /// (ν, dν/dB²) at x = B².
    pub fn nu(&self, x: f64) -> (f64, f64) {
        let k = self.segment(x);
        let s = (self.nu[k + 1] - self.nu[k]) / (self.b2[k + 1] - self.b2[k]);
        (self.nu[k] + s * (x - self.b2[k]), s)
    }

    /// ½ ∫₀^x ν(t) dt, exact for the piecewise-linear ν.
    pub fn energy_density(&self, x: f64) -> f64 {
        let k = self.segment(x);
        let (v, _) = self.nu(x);
        0.5 * (self.cumulative[k] + 0.5 * (self.nu[k] + v) * (x - self.b2[k]))
    }

    /// H at B (A/m) on the interpolated curve.
    pub fn h_of_b(&self, b: f64) -> f64 {
        self.nu(b * b).0 * b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<(f64, f64)> {
        vec![(0.0, 0.0), (100.0, 0.5), (200.0, 1.0), (500.0, 1.3), (2000.0, 1.6), (10000.0, 1.8)]
    }

    #[test]
    fn reproduces_the_table_rows() {
        let c = BhCurve::new(&rows(), 1.0).unwrap();
        for &(h, b) in &rows()[1..] {
            assert!((c.h_of_b(b) - h).abs() <= 1e-12 * h, "{h} {b}");
        }
        // saturation slope μ0 beyond the table, at the extra knots
        let b = 1.8 * 1.5;
        assert!((c.h_of_b(b) - (10000.0 + (b - 1.8) / MU0)).abs() < 1e-9 * c.h_of_b(b));
    }

    #[test]
    fn derivative_and_energy_are_consistent() {
        let c = BhCurve::new(&rows(), 1.0).unwrap();
        for x in [0.01, 0.3, 1.2, 2.0, 3.5, 10.0] {
            let h = 1e-6 * x;
            let (v, dv) = c.nu(x);
            let fd = (c.nu(x + h).0 - c.nu(x - h).0) / (2.0 * h);
            if (c.nu(x + h).1 - c.nu(x - h).1).abs() == 0.0 {
                assert!((fd - dv).abs() <= 1e-6 * dv.abs().max(1.0), "{x}");
            }
            let dw = (c.energy_density(x + h) - c.energy_density(x - h)) / (2.0 * h);
            assert!((dw - 0.5 * v).abs() <= 1e-6 * v, "dw/dB² = ν/2 at {x}");
        }
    }

    #[test]
    fn refuses_non_monotone_rows_naming_them() {
        let mut r = rows();
        r[3] = (150.0, 1.3);
        let e = BhCurve::new(&r, 1.0).unwrap_err().to_string();
        assert!(e.starts_with("row 4:"), "{e}");
        assert!(BhCurve::new(&rows(), 1.5).is_err());
        assert!(BhCurve::new(&[(1.0, 1.0)], 1.0).is_err());
    }

    #[test]
    fn fill_factor_mixes_with_air() {
        let c = BhCurve::new(&rows(), 0.9).unwrap();
        let (h, b) = (200.0, 1.0);
        assert!((c.h_of_b(0.9 * b + 0.1 * MU0 * h) - h).abs() < 1e-9 * h);
    }
}
