//! Speed of the particle model on the paper's scene: steps per second at several dipole
//! cutoffs (with each cutoff's force error against all pairs), beside LAMMPS on the same
//! scene, and the cost per step as the number of spheres grows at fixed density.
//! `mrbench bench dem` runs it and writes `dem_bench.json`; the DEM page shows it.

use crate::dem::integrate::{Integrator, VelocityVerlet};
use crate::dem::run;
use crate::dem::scene::{Scene, Start};
use crate::dem::system::{ForceTerms, System};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// One cutoff: mrbench and LAMMPS steps per second on the same start.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CutoffTiming {
    /// Dipole cutoff in diameters (`None`: all pairs).
    pub cutoff_diameters: Option<f64>,
    /// Pairs inside the cutoff at the start (each once).
    pub pairs: usize,
    pub steps: u64,
    pub mrbench_steps_per_s: f64,
    /// rms over spheres of |F_cutoff − F_all| over the touching-pair force along the field.
    pub force_rms_error: f64,
    pub lammps_serial_steps_per_s: Option<f64>,
    pub lammps_np2_steps_per_s: Option<f64>,
}

/// One size of the scaling run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScalingPoint {
    pub particles: usize,
    pub box_side_m: f64,
    pub pairs: usize,
    pub seconds_per_step: f64,
    /// seconds_per_step / particles, ns.
    pub ns_per_particle_step: f64,
}

/// Everything `mrbench bench dem` measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DemBench {
    pub scene: String,
    pub threads: usize,
    pub cutoffs: Vec<CutoffTiming>,
    pub scaling: Vec<ScalingPoint>,
    /// Fitted exponent of seconds per step against N over the scaling run.
    pub scaling_exponent: f64,
}

/// The paper scene with another cutoff (`None`: all pairs).
pub fn with_cutoff(scene: &Scene, cutoff_diameters: Option<f64>) -> Scene {
    let mut s = scene.clone();
    s.cutoff_diameters = cutoff_diameters;
    s.inter.cutoff = cutoff_diameters.map(|c| c * 2.0 * s.radius);
    s
}

/// Time `steps` Verlet steps of `sys` (forces current), s per step.
pub fn time_steps(sys: &mut System, dt: f64, steps: u64) -> Result<f64> {
    let integ = VelocityVerlet;
    let t0 = Instant::now();
    // Inside the pool, as `run::run` steps (see there).
    rayon::scope(|_| {
        for _ in 0..steps {
            integ.step(sys, dt).map_err(|e| Error::solver("bench dem: a timed step", e))?;
        }
        Ok::<(), Error>(())
    })?;
    Ok(t0.elapsed().as_secs_f64() / steps.max(1) as f64)
}

/// The rms force error of `cutoff` against all pairs on the start, relative to the force
/// between two touching spheres along the field.
pub fn cutoff_error(scene: &Scene, cutoff_diameters: f64) -> Result<f64> {
    let terms = ForceTerms { drag: false, contact_damping: false };
    let mut all = run::build(&with_cutoff(scene, None), None)?;
    let mut cut = run::build(&with_cutoff(scene, Some(cutoff_diameters)), None)?;
    all.compute_forces(terms).map_err(|e| Error::solver("bench dem: the forces with all pairs", e))?;
    cut.compute_forces(terms).map_err(|e| Error::solver("bench dem: the forces at the cutoff", e))?;
    let n = all.p.len();
    let mut s2 = 0.0;
    for i in 0..n {
        s2 += (0..3).map(|k| (all.f[i][k] - cut.f[i][k]).powi(2)).sum::<f64>();
    }
    Ok((s2 / n as f64).sqrt() / touching_force(&all))
}

/// |F| between two touching spheres of the system's first moment, head to tail along the
/// field: 6·(μ0/4π) m² / (2R)⁴.
pub fn touching_force(sys: &System) -> f64 {
    let m = (0..3).map(|k| sys.p.m[k][0].powi(2)).sum::<f64>().sqrt();
    let d = 2.0 * sys.p.radius[0];
    6.0 * crate::dem::model::dipole::MU0_4PI * m * m / d.powi(4)
}

/// The paper scene scaled to about `n` spheres at the same number density (box side
/// × (n/N)^⅓).
pub fn scaled(scene: &Scene, n: usize) -> Scene {
    let mut s = scene.clone();
    let Start::Random { count, seed } = scene.start else { return s };
    let f = (n as f64 / count as f64).cbrt();
    for k in 0..3 {
        s.sbox.hi[k] = s.sbox.lo[k] + f * s.sbox.length(k);
    }
    s.start = Start::Random { count: n, seed };
    s
}

/// Least-squares slope of log y against log x.
pub fn log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}
