//! The annular valve of a damper piston (`mrbench valve --scene annular`): the axisymmetric
//! field scene (`reference/scenes/annular_valve.toml`, gmsh/annular_valve.geo), τ0 along the
//! annular gap, and Δp(Q) for the annular model ladder.
//!
//! Here the flow runs *in* the field model's plane, along z through the gap R1 < r < R2, and
//! the field crosses the gap radially at the pole flanges: τ0 varies along the flow (high at
//! the flanges, near zero over the coil groove) and slightly across the gap. The models treat
//! the flow as locally fully developed (lubrication: the gap is 1 mm, the flanges 8 mm long):
//!
//! * (a) `slit-mean`: a Buckingham slit on the mean circumference w = 2πR̄, gap h = R2 − R1,
//!   over the whole gap length L, with the length-mean τ0̄ = (1/L)∫τ0(z) dz;
//! * (b) `annulus-mean`: the exact Bingham annulus with that τ0̄;
//! * (c) `slit-local`: Δp = ∫ G_slit(Q; τ0(z)) dz, the local slit pressure gradient at each z;
//! * (d) `annulus-local`: Δp = ∫ G_annulus(Q; τ0(z)) dz — the reference.
//!
//! τ0(z) is taken at the mid-gap radius; the integral is the trapezoid rule on the sampled z.
//! Because G(Q; τ0) is not linear in τ0 (the plug widens with τ0), the mean-τ0 models differ
//! from the local ones by more than the curvature of the annulus does: that is the point of
//! the ladder.

use super::Channel;
use crate::error::{Error, Result};
use crate::field::scene::Scene;
use crate::field::{FieldParams, Formulation};
use crate::flow::annulus::Annulus;
use crate::flow::fluid::YieldLaw;
use crate::flow::slit::{Slit, YieldProfile};
use crate::mesh::PointLocator;
use serde::Serialize;
use std::time::Instant;

/// What the annular run needs besides the scene and the fluid law.
#[derive(Clone, Debug, PartialEq)]
pub struct AnnularConfig {
    pub viscosity: f64,
    /// Coil currents, A.
    pub currents: Vec<f64>,
    /// Flow rates through the gap, m³/s.
    pub flow_rates: Vec<f64>,
    pub gap_group: String,
    /// Samples along the gap (z).
    pub samples: usize,
    pub tolerance: f64,
}

impl Default for AnnularConfig {
    fn default() -> Self {
        AnnularConfig {
            viscosity: 0.112,
            currents: vec![0.0, 0.25, 0.5, 1.0, 2.0],
            flow_rates: vec![1e-5, 3e-5, 1e-4],
            gap_group: "mr_gap".into(),
            samples: 105,
            tolerance: 0.05,
        }
    }
}

/// The annular models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AnnularModel {
    SlitMean,
    AnnulusMean,
    SlitLocal,
    AnnulusLocal,
}

impl AnnularModel {
    pub const ALL: [AnnularModel; 4] =
        [AnnularModel::SlitMean, AnnularModel::AnnulusMean, AnnularModel::SlitLocal, AnnularModel::AnnulusLocal];
    pub fn id(self) -> &'static str {
        match self {
            AnnularModel::SlitMean => "a-slit-mean",
            AnnularModel::AnnulusMean => "b-annulus-mean",
            AnnularModel::SlitLocal => "c-slit-local",
            AnnularModel::AnnulusLocal => "d-annulus-local",
        }
    }
    pub fn label(self) -> &'static str {
        match self {
            AnnularModel::SlitMean => "(a) slit on the mean circumference, mean τ0",
            AnnularModel::AnnulusMean => "(b) exact annulus, mean τ0",
            AnnularModel::SlitLocal => "(c) slit, local τ0(z) integrated along the gap",
            AnnularModel::AnnulusLocal => "(d) exact annulus, local τ0(z) (reference)",
        }
    }
}

/// One model at one current.
#[derive(Clone, Debug, Serialize)]
pub struct AnnularResult {
    pub model: &'static str,
    pub pressure_drop_pa: Vec<f64>,
    pub relative_error: Vec<f64>,
    pub cost_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct AnnularCurrent {
    pub current_a: f64,
    /// Largest |B| at mid-gap along z, T.
    pub b_max_t: f64,
    /// (z, |B|) at mid-gap.
    pub b_z: Vec<(f64, f64)>,
    pub tau_mean_pa: f64,
    pub models: Vec<AnnularResult>,
    pub choice: Vec<&'static str>,
    pub field_wall_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct AnnularRun {
    pub scene: String,
    pub gap: Channel,
    pub viscosity_pa_s: f64,
    pub flow_rates_m3_s: Vec<f64>,
    pub field_dofs: usize,
    pub currents: Vec<AnnularCurrent>,
    pub total_s: f64,
}

/// Local pressure gradient (Pa/m) of `m` at flow rate q with yield stress tau.
fn gradient(slit: &Slit, ann: &Annulus, local_annulus: bool, q: f64, tau: f64) -> Result<f64> {
    if local_annulus { ann.pressure_drop(q, tau) } else { slit.pressure_drop(&YieldProfile::constant(tau), q) }
}

fn trapezoid(z: &[f64], f: &[f64]) -> f64 {
    z.windows(2).zip(f.windows(2)).map(|(z, f)| 0.5 * (z[1] - z[0]) * (f[0] + f[1])).sum()
}

pub fn run(scene: &Scene, law: &dyn YieldLaw, cfg: &AnnularConfig) -> Result<AnnularRun> {
    let t0 = Instant::now();
    if scene.formulation != Formulation::Axisymmetric {
        return Err(Error::input(&scene.path, "the annular valve needs an axisymmetric scene (formulation = \"axisymmetric\")"));
    }
    let gap = Channel::of(scene, &cfg.gap_group)?;
    let (r1, r2) = (gap.x[0], gap.x[1]);
    if !(r1 > 0.0) {
        return Err(Error::input(&scene.path, format!("the gap group {:?} must lie off the axis (r > 0)", cfg.gap_group)));
    }
    let length = gap.height();
    let mu = cfg.viscosity;
    // unit-length geometries: pressure_drop returns the local gradient
    let slit = Slit { gap: r2 - r1, width: std::f64::consts::PI * (r1 + r2), length: 1.0, viscosity: mu };
    let ann = Annulus { inner: r1, outer: r2, length: 1.0, viscosity: mu };
    let problem = scene.problem()?;
    let tri = scene.mesh.triangles().map_err(|e| Error::input(&scene.mesh_path, e))?;
    let loc = PointLocator::new(&scene.mesh, tri);
    let mut chol = problem.solver().map_err(|e| Error::solver("annular field", e))?;
    let imax = scene.max_current();
    if imax == 0.0 {
        return Err(Error::input(&scene.path, "the annular scene has no coil current to scale"));
    }
    let rmid = 0.5 * (r1 + r2);
    let n = cfg.samples.max(3);
    // the integration nodes span the gap exactly; B is sampled just inside its ends
    let z: Vec<f64> = (0..n).map(|k| gap.y[0] + (gap.y[1] - gap.y[0]) * (k as f64 / (n - 1) as f64)).collect();
    let z_in: Vec<f64> =
        (0..n).map(|k| gap.y[0] + (gap.y[1] - gap.y[0]) * (k as f64 / (n - 1) as f64).clamp(1e-9, 1.0 - 1e-9)).collect();
    let mut last: Option<Vec<f64>> = None;
    let mut currents = Vec::new();
    for &i in &cfg.currents {
        let t = Instant::now();
        let b: Vec<f64> = if i == 0.0 {
            vec![0.0; n]
        } else {
            let s = problem
                .solve_with(&mut chol, i / imax, &FieldParams::default(), last.as_deref())
                .map_err(|e| Error::solver(format!("annular field at {i} A"), e))?;
            let b = z_in
                .iter()
                .map(|&zz| {
                    problem.field_at(&scene.mesh, &loc, &s.a, [rmid, zz]).map(|f| f.b_abs_t).ok_or_else(|| {
                        Error::input(&scene.path, format!("the gap point (r {rmid}, z {zz}) m is outside the mesh"))
                    })
                })
                .collect::<Result<_>>()?;
            last = Some(s.a);
            b
        };
        let field_wall_s = t.elapsed().as_secs_f64();
        let tau: Vec<f64> = b.iter().map(|&b| law.yield_stress(b)).collect();
        let tau_mean = trapezoid(&z, &tau) / length;
        let mut models = Vec::new();
        for m in AnnularModel::ALL {
            let t = Instant::now();
            let dp = cfg
                .flow_rates
                .iter()
                .map(|&q| match m {
                    AnnularModel::SlitMean => Ok(length * gradient(&slit, &ann, false, q, tau_mean)?),
                    AnnularModel::AnnulusMean => Ok(length * gradient(&slit, &ann, true, q, tau_mean)?),
                    AnnularModel::SlitLocal | AnnularModel::AnnulusLocal => {
                        let g = tau
                            .iter()
                            .map(|&t| gradient(&slit, &ann, m == AnnularModel::AnnulusLocal, q, t))
                            .collect::<Result<Vec<f64>>>()?;
                        Ok(trapezoid(&z, &g))
                    }
                })
                .collect::<Result<Vec<f64>>>()?;
            models.push(AnnularResult {
                model: m.id(),
                pressure_drop_pa: dp,
                relative_error: vec![],
                cost_s: t.elapsed().as_secs_f64() / cfg.flow_rates.len() as f64,
            });
        }
        let reference = models[3].pressure_drop_pa.clone();
        for m in &mut models {
            m.relative_error = m.pressure_drop_pa.iter().zip(&reference).map(|(a, r)| (a - r).abs() / r).collect();
        }
        // the first model up the ladder within the tolerance (the reference always qualifies)
        let choice = (0..cfg.flow_rates.len())
            .map(|k| models.iter().find(|m| m.relative_error[k] <= cfg.tolerance).map_or("d-annulus-local", |m| m.model))
            .collect();
        currents.push(AnnularCurrent {
            current_a: i,
            b_max_t: b.iter().copied().fold(0.0, f64::max),
            b_z: z.iter().copied().zip(b).collect(),
            tau_mean_pa: tau_mean,
            models,
            choice,
            field_wall_s,
        });
    }
    Ok(AnnularRun {
        scene: scene.path.display().to_string(),
        gap,
        viscosity_pa_s: mu,
        flow_rates_m3_s: cfg.flow_rates.clone(),
        field_dofs: problem.dofs(),
        currents,
        total_s: t0.elapsed().as_secs_f64(),
    })
}
