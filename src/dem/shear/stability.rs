//! Where the sheared scene stops giving its stress: the time step and the shear rate pushed up
//! from the scene's until the steady stress leaves its error or the stability guard stops the run.
//!
//! **The step.** Each run multiplies the scene's dt by a factor and divides the steps at rest by
//! it (the same time at rest), at the scene's rate. The reference is the smallest step. A run is
//! *within* when its steady particle stress (the mean over the second half of the strain) differs
//! from the reference's by at most three combined standard errors, 3·√(σ² + σ_ref²), each from
//! ten blocks; *stopped* when the guard ends it (a contact chattering, an overlap or a speed past
//! its bound), with the guard's message; *off* when it runs to the end and misses — the silent
//! failure, worse than a stop.
//!
//! **The rate.** Each run multiplies the scene's shear rate, at the scene's step; the reference
//! is the lowest rate, the nearest to quasi-static. The stress rises with the Mason number (the
//! drag on the spheres grows against the dipole forces), so "within" here says up to which rate
//! the steady stress still measures the quasi-static one, and the chart shows how fast it leaves.

use super::run::{ShearOverrides, run};
use super::{Protocol, Summary};
use crate::dem::scene::Scene;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// What a run came to against the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The reference run itself.
    Reference,
    Within,
    /// Ran to the end, the stress outside the error.
    Off,
    /// The guard stopped it.
    Stopped,
}

/// One run of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StabilityPoint {
    /// The factor on the scene's step or rate.
    pub factor: f64,
    pub dt_s: f64,
    pub rate_per_s: f64,
    pub mason_number: f64,
    pub summary: Summary,
    /// (τ_steady − τ_ref)/τ_ref.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub relative_difference: f64,
    /// 3·√(σ² + σ_ref²)/τ_ref: the bound on it.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub relative_bound: f64,
    pub verdict: Verdict,
    pub stopped: Option<String>,
}

/// The study of a sheared scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShearStability {
    pub scene: String,
    pub integrator: String,
    pub seed: Option<u64>,
    /// The scene's step and rate, s and 1/s.
    pub dt_s: f64,
    pub rate_per_s: f64,
    pub step: Vec<StabilityPoint>,
    pub rate: Vec<StabilityPoint>,
    /// The largest factor whose run and every smaller one's is within (or the reference).
    pub largest_step_within: f64,
    pub largest_rate_within: f64,
    /// What failed first up each ladder: the guard's message, or the stress leaving its error.
    pub step_fails_by: Option<String>,
    pub rate_fails_by: Option<String>,
}

/// Runs the two ladders (factors sorted, the first of each the reference).
pub fn study(
    scene: &Scene,
    step_factors: &[f64],
    rate_factors: &[f64],
    seed: Option<u64>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ShearStability> {
    let spec = scene.shear.ok_or_else(|| Error::input(&scene.path, "the scene has no [shear] table"))?;
    let Protocol::Rate { rate } = spec.protocol else {
        return Err(Error::input(&scene.path, "the stability study shears at a rate: [shear] rate_per_s, not strain_step"));
    };
    let sorted = |f: &[f64], flag: &'static str| -> Result<Vec<f64>> {
        let mut v = f.to_vec();
        if v.len() < 2 || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(Error::invalid(flag, format!("needs two positive factors or more, got {f:?}")));
        }
        v.sort_by(f64::total_cmp);
        v.dedup();
        Ok(v)
    };
    let (steps_f, rates_f) = (sorted(step_factors, "--dt-factors")?, sorted(rate_factors, "--rate-factors")?);
    let all = steps_f.len() + rates_f.len();
    let mut done = 0;
    let mut one = |dt_f: f64, rate_f: f64| -> Result<(f64, f64, Summary, Option<String>)> {
        progress(done, all);
        done += 1;
        let mut sc = scene.clone();
        sc.dt = scene.dt * dt_f;
        sc.steps = (scene.steps as f64 / dt_f).round() as u64;
        let r = rate * rate_f;
        let out = run(&sc, &ShearOverrides { seed, rate: Some(r) }, &mut |_, _| {})?;
        Ok((sc.dt, r, out.summary, out.stopped.map(|e| e.to_string())))
    };
    let mut step = Vec::new();
    for &f in &steps_f {
        let (dt, r, s, stopped) = one(f, 1.0)?;
        step.push((f, dt, r, s, stopped));
    }
    let mut rates = Vec::new();
    for &f in &rates_f {
        let (dt, r, s, stopped) = one(1.0, f)?;
        rates.push((f, dt, r, s, stopped));
    }
    let judge = |runs: Vec<(f64, f64, f64, Summary, Option<String>)>| -> Vec<StabilityPoint> {
        let reference = runs[0].3;
        runs.into_iter()
            .enumerate()
            .map(|(k, (factor, dt_s, rate_per_s, summary, stopped))| {
                let diff = (summary.steady_pa - reference.steady_pa) / reference.steady_pa;
                let bound = 3.0 * summary.steady_stderr_pa.hypot(reference.steady_stderr_pa) / reference.steady_pa;
                let verdict = match (k, &stopped) {
                    (0, _) => Verdict::Reference,
                    (_, Some(_)) => Verdict::Stopped,
                    _ if diff.abs() <= bound => Verdict::Within,
                    _ => Verdict::Off,
                };
                StabilityPoint {
                    factor,
                    dt_s,
                    rate_per_s,
                    mason_number: super::sweep::mason_number(scene, rate_per_s),
                    summary,
                    relative_difference: diff,
                    relative_bound: bound,
                    verdict,
                    stopped,
                }
            })
            .collect()
    };
    let (step, rate_pts) = (judge(step), judge(rates));
    let largest = |pts: &[StabilityPoint]| {
        pts.iter().take_while(|p| matches!(p.verdict, Verdict::Reference | Verdict::Within)).last().map_or(0.0, |p| p.factor)
    };
    let fails_by = |pts: &[StabilityPoint]| {
        pts.iter().find(|p| matches!(p.verdict, Verdict::Off | Verdict::Stopped)).map(|p| match &p.stopped {
            Some(m) => format!("×{}: stopped by the guard: {m}", p.factor),
            None => format!(
                "×{}: the steady stress is {:+.1} % off the reference, outside its error ±{:.1} %",
                p.factor,
                100.0 * p.relative_difference,
                100.0 * p.relative_bound
            ),
        })
    };
    Ok(ShearStability {
        scene: scene.path.display().to_string(),
        integrator: scene.integrator.name().to_string(),
        seed: seed.or(scene.seed()),
        dt_s: scene.dt,
        rate_per_s: rate,
        largest_step_within: largest(&step),
        largest_rate_within: largest(&rate_pts),
        step_fails_by: fails_by(&step),
        rate_fails_by: fails_by(&rate_pts),
        step,
        rate: rate_pts,
    })
}
