//! The valve with τ0 from the particle model: the reference (f), the duct with τ0 at every
//! quadrature point, solved again with the yield stress a sheared particle model predicts
//! instead of the fluid maker's curve.
//!
//! `mrbench dem shear` writes `tau0_h.csv`: per applied field H (A/m) the static yield stress
//! (the peak of the stress–strain curve) and, where a field has two rates or more, the dynamic
//! one (the Bingham fit's intercept). The valve's field solution gives |B| in the channel; the
//! channel material's own B–H curve (the one the field was solved with) turns it into the H
//! the particles feel, H = ν(B²)·B, and the table gives τ0(H). Between two fields of the table
//! τ0 is interpolated as a power law (linear in log H, log τ0: the DEM's τ0 goes as H² at low
//! field and flattens at saturation, a straight line in neither scale). Below the first field
//! it follows τ0 ∝ H², the linear-magnetisation limit every point-dipole model has (its stress
//! scales as μ0M² and M ∝ H there). Above the last it stays at the last value, which a
//! saturating model approaches but does not reach: the share of the section's quadrature
//! points beyond the table is counted per current and shown, so an extrapolation is never
//! silent. A table that covers the valve's range costs one run where the similarity is exact
//! (fixed dipoles, overdamped: `mrbench dem shear --fields …` scales one run to every field).
//!
//! The H the DEM applies is the mean field in the suspension, which is what the valve's
//! continuum field model computes in the fluid; the table's volume fraction and dipole model
//! are carried to the page beside the fluid law's.

use super::{ValveConfig, ValveRun, section_mean};
use crate::dem::shear::record::Tau0Row;
use crate::error::{Error, Result};
use crate::field::material::Material;
use crate::flow::duct::{Duct, IpmParams, Viscous};
use crate::flow::fluid::YieldLaw;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Which yield stress of the table the valve takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Tau0Kind {
    /// The peak of the stress–strain curve at the field's lowest rate.
    Static,
    /// The Bingham fit's intercept over the field's rates.
    Dynamic,
}

impl Tau0Kind {
    pub fn name(self) -> &'static str {
        match self {
            Tau0Kind::Static => "static",
            Tau0Kind::Dynamic => "dynamic",
        }
    }
}

/// τ0(H) from a particle model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParticleTau0 {
    /// (H A/m, τ0 Pa), H increasing.
    pub points: Vec<(f64, f64)>,
    pub kind: Tau0Kind,
    pub volume_fraction: f64,
    pub dipoles: String,
    pub file: String,
}

/// Where a field lies against the table's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    Below,
    Inside,
    Above,
}

impl ParticleTau0 {
    /// Reads `tau0_h.csv` as `mrbench dem shear` writes it ([`Tau0Row`]). Refused, naming the file and row:
    /// fewer than two fields, fields not increasing, a yield stress that is not a positive
    /// finite number (a dynamic one is NaN where the field has a single rate), rows of different
    /// volume fractions or dipole models.
    pub fn read(path: &Path, kind: Tau0Kind) -> Result<ParticleTau0> {
        let rows: Vec<Tau0Row> = crate::io::read_csv_rows(path)?;
        if rows.len() < 2 {
            return Err(Error::input(path, format!("a τ0(H) table needs two fields or more, found {}", rows.len())));
        }
        let mut points = Vec::with_capacity(rows.len());
        for (k, r) in rows.iter().enumerate() {
            let row = k + 1;
            let tau = match kind {
                Tau0Kind::Static => r.static_yield_stress_pa,
                Tau0Kind::Dynamic => r.dynamic_yield_stress_pa,
            };
            let column = format!("{}_yield_stress_pa", kind.name());
            if !(tau.is_finite() && tau > 0.0) {
                let why = if kind == Tau0Kind::Dynamic && tau.is_nan() {
                    " (the Bingham fit needs two rates or more at each field: `mrbench dem shear --rates …`)"
                } else {
                    ""
                };
                return Err(Error::input(path, format!("row {row}: {column} must be a positive finite number, got {tau}{why}")));
            }
            if !(r.field_a_per_m.is_finite() && r.field_a_per_m > 0.0) {
                return Err(Error::input(path, format!("row {row}: field_a_per_m must be > 0, got {}", r.field_a_per_m)));
            }
            if let Some(&(h, _)) = points.last()
                && r.field_a_per_m <= h
            {
                return Err(Error::input(
                    path,
                    format!("row {row}: field_a_per_m must increase down the table, {} follows {h}", r.field_a_per_m),
                ));
            }
            if r.volume_fraction != rows[0].volume_fraction || r.dipoles != rows[0].dipoles {
                return Err(Error::input(
                    path,
                    format!(
                        "row {row}: one table is one particle model, but its volume_fraction and dipoles differ from row 1's"
                    ),
                ));
            }
            points.push((r.field_a_per_m, tau));
        }
        Ok(ParticleTau0 {
            points,
            kind,
            volume_fraction: rows[0].volume_fraction,
            dipoles: rows[0].dipoles.clone(),
            file: path.display().to_string(),
        })
    }

    /// τ0 at field `h` (A/m) and where `h` lies against the table (module doc).
    pub fn at(&self, h: f64) -> (f64, Range) {
        let h = h.abs();
        let p = &self.points;
        let (h0, t0) = p[0];
        if h < h0 {
            return (t0 * (h / h0).powi(2), Range::Below);
        }
        let (hn, tn) = p[p.len() - 1];
        if h > hn {
            return (tn, Range::Above);
        }
        let k = p.partition_point(|q| q.0 < h).clamp(1, p.len() - 1);
        let ((ha, ta), (hb, tb)) = (p[k - 1], p[k]);
        let s = (h / ha).ln() / (hb / ha).ln();
        (ta * (tb / ta).powf(s), Range::Inside)
    }

    pub fn source(&self) -> String {
        format!(
            "the particle model ({} dipoles, φ = {}): the {} yield stress of {}",
            self.dipoles,
            self.volume_fraction,
            self.kind.name(),
            self.file
        )
    }
}

/// τ0(B) from the table through the channel material's H(B).
pub struct ParticleLaw<'a> {
    pub table: &'a ParticleTau0,
    pub material: &'a Material,
}

impl ParticleLaw<'_> {
    /// H in the fluid at |B| = `b`, A/m.
    pub fn field(&self, b: f64) -> f64 {
        self.material.nu(b * b).0 * b.abs()
    }
}

impl YieldLaw for ParticleLaw<'_> {
    fn yield_stress(&self, b: f64) -> f64 {
        self.table.at(self.field(b)).0
    }
    fn source(&self) -> String {
        self.table.source()
    }
}

/// The particle rung at one current.
#[derive(Clone, Debug, Serialize)]
pub struct ParticleAtCurrent {
    pub current_a: f64,
    /// Δp of (f) with the particle model's τ0, Pa, at the run's reference flow rates.
    pub pressure_drop_pa: Vec<f64>,
    /// Δp of (f) with the fluid law's τ0 (the run's reference), Pa.
    pub reference_pa: Vec<f64>,
    /// Section means of τ0: the particle model's and the fluid law's, Pa.
    pub tau0_mean_pa: f64,
    pub reference_tau0_mean_pa: f64,
    /// Shares of the section's quadrature points below and above the table's fields.
    pub share_below: f64,
    pub share_above: f64,
}

/// The valve with τ0 from the particle model.
#[derive(Clone, Debug, Serialize)]
pub struct ParticleRung {
    pub source: String,
    pub fluid: String,
    pub table: ParticleTau0,
    pub flow_rates_m3_s: Vec<f64>,
    pub currents: Vec<ParticleAtCurrent>,
    /// τ0 against |B| in the channel by both laws: (B T, fluid law Pa, particle model Pa).
    pub tau0_b: Vec<(f64, f64, f64)>,
    /// H in the fluid against |B| (the channel material's B–H curve), for the page: (B T, H A/m).
    pub h_b: Vec<(f64, f64)>,
    pub wall_s: f64,
}

/// Solves (f) at every current of `run` with τ0 from `table`, on the run's duct mesh and at its
/// flow rates, to the run's duct tolerance.
pub fn run(
    run: &ValveRun,
    fluid: &dyn YieldLaw,
    material: &Material,
    table: &ParticleTau0,
    cfg: &ValveConfig,
) -> Result<ParticleRung> {
    let t0 = Instant::now();
    let law = ParticleLaw { table, material };
    let mut duct = Duct::new(&run.duct_mesh, cfg.duct_order, Viscous::Bingham { viscosity: run.viscosity_pa_s }, |_, _| 0.0)
        .map_err(|e| Error::solver("valve duct", e))?;
    let points = duct.quadrature_weights().len();
    let ipm = IpmParams { tolerance: cfg.duct_tolerance, ..Default::default() };
    let mut currents = Vec::with_capacity(run.currents.len());
    for c in &run.currents {
        if c.duct_b.len() != points {
            return Err(Error::invalid("valve.particle_tau0", "the run's |B| at the duct's quadrature points is missing"));
        }
        let ranges: Vec<(f64, Range)> = c.duct_b.iter().map(|&b| table.at(law.field(b))).collect();
        let share = |r: Range| section_mean(&duct, &ranges.iter().map(|x| if x.1 == r { 1.0 } else { 0.0 }).collect::<Vec<_>>());
        let (share_below, share_above) = (share(Range::Below), share(Range::Above));
        duct.tau0 = ranges.iter().map(|r| r.0).collect();
        let reference_tau: Vec<f64> = c.duct_b.iter().map(|&b| fluid.yield_stress(b)).collect();
        let dp = run
            .flow_rates_m3_s
            .iter()
            .map(|&q| {
                let s = duct.solve_ipm_flow_rate(q, &ipm).map_err(|e| {
                    Error::solver(format!("valve, τ0 from the particle model, at {} A, Q = {q:e} m³/s", c.current_a), e)
                })?;
                Ok(s.gradient * run.length_m)
            })
            .collect::<Result<Vec<f64>>>()?;
        let reference = c.models.iter().find(|m| m.kind == super::ladder::Model::DuctField).expect("the reference");
        currents.push(ParticleAtCurrent {
            current_a: c.current_a,
            pressure_drop_pa: dp,
            reference_pa: reference.pressure_drop_pa.clone(),
            tau0_mean_pa: section_mean(&duct, &duct.tau0),
            reference_tau0_mean_pa: section_mean(&duct, &reference_tau),
            share_below,
            share_above,
        });
    }
    let b_max = run.currents.iter().flat_map(|c| c.duct_b.iter().copied()).fold(0.0, f64::max).max(0.1);
    let bs: Vec<f64> = (0..=100).map(|k| b_max * k as f64 / 100.0).collect();
    Ok(ParticleRung {
        source: table.source(),
        fluid: fluid.source(),
        table: table.clone(),
        flow_rates_m3_s: run.flow_rates_m3_s.clone(),
        currents,
        tau0_b: bs.iter().map(|&b| (b, fluid.yield_stress(b), law.yield_stress(b))).collect(),
        h_b: bs.iter().map(|&b| (b, law.field(b))).collect(),
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(points: Vec<(f64, f64)>) -> ParticleTau0 {
        ParticleTau0 { points, kind: Tau0Kind::Static, volume_fraction: 0.3, dipoles: "fixed".into(), file: "t.csv".into() }
    }

    #[test]
    fn the_table_is_a_power_law_between_fields_h_squared_below_and_flat_above() {
        let t = table(vec![(1e4, 100.0), (1e5, 4000.0), (2e5, 9000.0)]);
        assert_eq!(t.at(1e4), (100.0, Range::Inside));
        assert_eq!(t.at(2e5), (9000.0, Range::Inside));
        let (mid, r) = t.at(10f64.powf(4.5));
        assert_eq!(r, Range::Inside);
        // the geometric mean of the neighbours at the geometric mean of their fields
        assert!((mid - (100.0f64 * 4000.0).sqrt()).abs() <= 1e-12 * mid);
        let (low, r) = t.at(5e3);
        assert_eq!(r, Range::Below);
        assert!((low - 25.0).abs() <= 1e-12 * 25.0);
        assert_eq!(t.at(1e6), (9000.0, Range::Above));
        assert_eq!(t.at(-1e5), t.at(1e5));
    }

    fn read(body: &str, kind: Tau0Kind) -> Result<ParticleTau0> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tau0_h.csv");
        std::fs::write(&path, body).unwrap();
        ParticleTau0::read(&path, kind)
    }

    const HEADER: &str = "field_a_per_m,magnetisation_a_per_m,static_yield_stress_pa,static_yield_strain,mason_number,dynamic_yield_stress_pa,dynamic_yield_stress_stderr_pa,plastic_viscosity_pa_s,volume_fraction,dipoles\n";

    #[test]
    fn a_table_as_dem_shear_writes_it_is_read_and_bad_ones_are_refused_by_row() {
        let good =
            format!("{HEADER}5e4,2.6e5,889,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n1e5,5.1e5,3391,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n");
        let t = read(&good, Tau0Kind::Static).unwrap();
        assert_eq!(t.points, vec![(5e4, 889.0), (1e5, 3391.0)]);
        assert_eq!((t.volume_fraction, t.dipoles.as_str()), (0.3, "fixed"));
        let e = read(&good, Tau0Kind::Dynamic).unwrap_err().to_string();
        assert!(e.contains("row 1: dynamic_yield_stress_pa") && e.contains("two rates"), "{e}");
        let cases = [
            (format!("{HEADER}5e4,2.6e5,889,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n"), "two fields or more"),
            (
                format!("{HEADER}1e5,2.6e5,889,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n5e4,5.1e5,3391,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n"),
                "row 2: field_a_per_m must increase",
            ),
            (
                format!("{HEADER}5e4,2.6e5,889,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n1e5,5.1e5,-1,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n"),
                "row 2: static_yield_stress_pa must be a positive",
            ),
            (
                format!(
                    "{HEADER}5e4,2.6e5,889,0.5,1e-3,NaN,NaN,NaN,0.3,fixed\n1e5,5.1e5,3391,0.5,1e-3,NaN,NaN,NaN,0.3,corrected\n"
                ),
                "row 2: one table is one particle model",
            ),
            ("field_a_per_m,tau\n5e4,1\n1e5,2\n".to_string(), "tau0_h.csv"),
        ];
        for (body, want) in cases {
            let e = read(&body, Tau0Kind::Static).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("tau0_h.csv"), "{want}: {e}");
        }
    }
}
