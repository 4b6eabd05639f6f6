//! A sheared run: the chains form at rest, then the top wall moves; stress samples, chain
//! metrics and a summary (the peak of the stress–strain curve, the steady stress, the two
//! stresses' agreement).

use super::stress::{self, StressSample};
use super::{Protocol, ShearSpec, setup};
use crate::dem::analysis::{self, Metrics};
use crate::dem::integrate::DemError;
use crate::dem::model::particles::Particles;
use crate::dem::scene::Scene;
use crate::dem::system::System;
use crate::error::{Error, Result};
use std::time::Instant;

/// What a sheared run may change from its scene.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShearOverrides {
    pub seed: Option<u64>,
    /// The nominal shear rate, 1/s (a rate-protocol scene's).
    pub rate: Option<f64>,
}

/// A finished (or stopped) sheared run.
#[derive(Clone, Debug)]
pub struct ShearRun {
    pub spec: ShearSpec,
    pub samples: Vec<StressSample>,
    /// Chain metrics every `run.metrics_every` steps (the layers' spheres left out).
    pub metrics: Vec<Metrics>,
    pub summary: Summary,
    /// The start (after insertion) and the end, with the end's forces.
    pub initial_state: Particles,
    pub final_state: Particles,
    pub final_forces: Vec<crate::dem::model::particles::Vec3>,
    /// Per sphere, 0 mobile, 1 bottom layer, 2 top layer.
    pub layer: Vec<u8>,
    pub stopped: Option<DemError>,
}

/// The run in numbers.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    pub mobile_spheres: usize,
    pub layer_spheres: usize,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub volume_fraction: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub field_a_per_m: f64,
    /// The nominal shear rate (0 for the quasi-static protocol), 1/s.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub rate_per_s: f64,
    /// The largest particle stress τ_virial of the stress–strain curve (smoothed over
    /// `smoothing_strain`), Pa, and its strain: the static yield stress.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub peak_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub peak_strain: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub smoothing_strain: f64,
    /// The mean particle stress τ_virial over the steady part (the second half of the strain),
    /// Pa, and its standard error (ten blocks); the carrier's ηγ̇ is beside it.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub steady_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub steady_stderr_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub viscous_pa: f64,
    /// Over the steady part, the mean of τ_wall − τ_virial and its standard error, Pa.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub wall_minus_virial_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub wall_minus_virial_stderr_pa: f64,
    /// The largest |τ_wall − (τ_dipole + τ_contact + τ_inertia)| over the samples
    /// (the momentum balance, exact up to round-off), Pa.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub balance_residual_pa: f64,
    pub steps: u64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub wall_s: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub steps_per_s: f64,
}

/// Run a sheared scene (its `[shear]` given); `progress` gets (steps done, steps total).
pub fn run(scene: &Scene, ov: &ShearOverrides, progress: &mut dyn FnMut(u64, u64)) -> Result<ShearRun> {
    let mut spec = scene.shear.ok_or_else(|| Error::input(&scene.path, "the scene has no [shear] table"))?;
    if let (Some(r), Protocol::Rate { .. }) = (ov.rate, spec.protocol) {
        spec.protocol = Protocol::Rate { rate: crate::limits::SHEAR_RATE.check(r).map_err(|m| Error::invalid("--rate", m))? };
    }
    let mut sys = setup::build(scene, &spec, ov.seed)?;
    let layer = sys.held.as_ref().map(|h| h.layer.clone()).unwrap_or_default();
    let initial_state = sys.p.clone();
    let integ = scene.integrator.integrator();
    let dt = scene.dt;
    sys.compute_forces(integ.terms())
        .map_err(|e| Error::solver(format!("{}: the forces at the start", scene.path.display()), e))?;
    let gap = sys.held.as_ref().map_or(1.0, |h| h.gap());
    let shear_steps = match spec.protocol {
        Protocol::Rate { rate } => (spec.strain / (rate * dt)).ceil() as u64,
        Protocol::QuasiStatic { step, relax } => (spec.strain / step).ceil() as u64 * relax,
    };
    let total = scene.steps + shear_steps;
    let mut d = Driver {
        sys: &mut sys,
        scene,
        spec: &spec,
        integ: integ.as_ref(),
        dt,
        step: 0,
        strain: 0.0,
        samples: Vec::new(),
        metrics: Vec::new(),
        sampling: true,
    };
    d.sample();
    d.metric();
    let t0 = Instant::now();
    let mut stopped = d.steps(scene.steps, total, progress).err();
    if stopped.is_none() {
        stopped = match spec.protocol {
            Protocol::Rate { rate } => {
                d.sys.held.as_mut().expect("held").set_top_velocity(rate * gap, &mut d.sys.p);
                // the held spheres' forces follow their new velocity (the overdamped step moves
                // by the forces), and the mobile spheres' drag the new flow
                match d.sys.compute_forces(integ.terms()) {
                    Err(e) => Some(DemError::Mutual(e)),
                    Ok(()) => d.steps(shear_steps, total, progress).err(),
                }
            }
            Protocol::QuasiStatic { step, relax } => d.quasi_static(step, relax, total, progress).err(),
        };
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let steps = d.step;
    let (samples, metrics) = (std::mem::take(&mut d.samples), std::mem::take(&mut d.metrics));
    let mobile = layer.iter().filter(|&&l| l == 0).count();
    let volume = spec.gap_volume(&scene.sbox, scene.radius);
    let rate = match spec.protocol {
        Protocol::Rate { rate } => rate,
        Protocol::QuasiStatic { .. } => 0.0,
    };
    let summary = summarise(
        &samples,
        spec.strain,
        steps,
        wall_s,
        Summary {
            mobile_spheres: mobile,
            layer_spheres: layer.len() - mobile,
            volume_fraction: mobile as f64 * crate::dem::model::particles::sphere_volume(scene.radius) / volume,
            field_a_per_m: crate::dem::model::particles::norm(scene.inter.h_ext),
            rate_per_s: rate,
            ..Summary::default()
        },
    );
    let (final_state, final_forces) = (sys.p.clone(), sys.f.clone());
    Ok(ShearRun { spec, samples, metrics, summary, initial_state, final_state, final_forces, layer, stopped })
}

impl Default for Summary {
    fn default() -> Self {
        Summary {
            mobile_spheres: 0,
            layer_spheres: 0,
            volume_fraction: 0.0,
            field_a_per_m: 0.0,
            rate_per_s: 0.0,
            peak_pa: f64::NAN,
            peak_strain: f64::NAN,
            smoothing_strain: 0.0,
            steady_pa: f64::NAN,
            steady_stderr_pa: f64::NAN,
            viscous_pa: 0.0,
            wall_minus_virial_pa: f64::NAN,
            wall_minus_virial_stderr_pa: f64::NAN,
            balance_residual_pa: 0.0,
            steps: 0,
            wall_s: 0.0,
            steps_per_s: 0.0,
        }
    }
}

/// The strain over which the stress–strain curve is smoothed before its peak is read.
pub const SMOOTHING_STRAIN: f64 = 0.02;

/// The summary of the samples of a run to `strain`.
pub fn summarise(samples: &[StressSample], strain: f64, steps: u64, wall_s: f64, base: Summary) -> Summary {
    let sheared: Vec<&StressSample> = samples.iter().filter(|s| s.strain > 0.0).collect();
    let mut s =
        Summary { steps, wall_s, steps_per_s: steps as f64 / wall_s.max(1e-12), smoothing_strain: SMOOTHING_STRAIN, ..base };
    s.balance_residual_pa =
        samples.iter().map(|x| (x.wall_pa - (x.dipole_pa + x.contact_pa + x.inertia_pa)).abs()).fold(0.0, f64::max);
    if sheared.is_empty() {
        return s;
    }
    // the peak of the curve smoothed by a moving mean over SMOOTHING_STRAIN
    let mut best = (f64::NEG_INFINITY, f64::NAN);
    for x in &sheared {
        let window: Vec<f64> =
            sheared.iter().filter(|y| (y.strain - x.strain).abs() <= 0.5 * SMOOTHING_STRAIN).map(|y| y.virial_pa).collect();
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        if mean > best.0 {
            best = (mean, x.strain);
        }
    }
    (s.peak_pa, s.peak_strain) = best;
    let steady: Vec<&&StressSample> = sheared.iter().filter(|x| x.strain >= 0.5 * strain).collect();
    let wall: Vec<f64> = steady.iter().map(|x| x.virial_pa).collect();
    s.viscous_pa = steady.last().map_or(0.0, |x| x.viscous_pa);
    let diff: Vec<f64> = steady.iter().map(|x| x.wall_pa - x.virial_pa).collect();
    (s.steady_pa, s.steady_stderr_pa) = block_mean(&wall, 10);
    (s.wall_minus_virial_pa, s.wall_minus_virial_stderr_pa) = block_mean(&diff, 10);
    s
}

/// The mean of `x` and its standard error from `blocks` block means (NaN for fewer samples
/// than blocks).
pub fn block_mean(x: &[f64], blocks: usize) -> (f64, f64) {
    if x.len() < blocks || blocks < 2 {
        let m = if x.is_empty() { f64::NAN } else { x.iter().sum::<f64>() / x.len() as f64 };
        return (m, f64::NAN);
    }
    let per = x.len() / blocks;
    let means: Vec<f64> = (0..blocks).map(|b| x[b * per..(b + 1) * per].iter().sum::<f64>() / per as f64).collect();
    let m = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    (m, (var / blocks as f64).sqrt())
}

/// The step loop's state.
struct Driver<'a> {
    sys: &'a mut System,
    scene: &'a Scene,
    spec: &'a ShearSpec,
    /// The scene's integrator, made once (integrators hold no state: it is in the system).
    integ: &'a dyn crate::dem::integrate::Integrator,
    dt: f64,
    step: u64,
    strain: f64,
    samples: Vec<StressSample>,
    metrics: Vec<Metrics>,
    /// Whether the steps sample every `sample_every` (not within a quasi-static relaxation,
    /// which samples once at its end).
    sampling: bool,
}

impl Driver<'_> {
    fn sample(&mut self) {
        let t = self.step as f64 * self.dt;
        self.samples.push(stress::sample(self.sys, self.spec, self.step, t, self.strain));
    }

    fn metric(&mut self) {
        let layer = &self.sys.held.as_ref().expect("held").layer;
        let keep: Vec<usize> = (0..layer.len()).filter(|&i| layer[i] == 0).collect();
        let p = subset(&self.sys.p, &keep);
        let mut m = analysis::metrics(&p, &self.sys.sbox, self.sys.inter.h_ext, self.scene.contact_gap);
        m.step = self.step;
        m.time_s = self.step as f64 * self.dt;
        m.elastic_energy_j = self.sys.stats.elastic_energy;
        self.metrics.push(m);
    }

    /// `n` steps at the walls' present velocities, sampling as the scene says. The steps run in
    /// stretches up to the next metrics inside the thread pool, as `dem run`'s do (the loop's
    /// thread is then a pool worker and the pair loops start without waking it).
    fn steps(&mut self, n: u64, total: u64, progress: &mut dyn FnMut(u64, u64)) -> std::result::Result<(), DemError> {
        let end = self.step + n;
        let me = self.scene.metrics_every;
        while self.step < end {
            let until = ((self.step / me + 1) * me).min(end);
            rayon::scope(|_| self.stretch(until))?;
            if self.step.is_multiple_of(me) {
                self.metric();
                progress(self.step, total);
            }
        }
        Ok(())
    }

    fn stretch(&mut self, until: u64) -> std::result::Result<(), DemError> {
        let every = self.spec.sample_every;
        let h = self.sys.held.as_ref().expect("held");
        let rate = h.top_velocity / h.gap();
        while self.step < until {
            self.step += 1;
            self.integ.step(self.sys, self.dt)?;
            self.scene.guard.check(self.sys, self.step, self.dt)?;
            self.strain += rate * self.dt;
            if self.sampling && self.step.is_multiple_of(every) {
                self.sample();
            }
        }
        Ok(())
    }

    /// Strain jumps of `step`, each followed by `relax` steps at rest and a sample.
    fn quasi_static(
        &mut self,
        step: f64,
        relax: u64,
        total: u64,
        progress: &mut dyn FnMut(u64, u64),
    ) -> std::result::Result<(), DemError> {
        let jumps = (self.spec.strain / step).ceil() as u64;
        self.sampling = false;
        for _ in 0..jumps {
            let h = self.sys.held.as_ref().expect("held");
            let (ax, nz, zb, gap) = (h.axis, h.normal, h.z_bottom, h.gap());
            for i in 0..self.sys.p.len() {
                let x = self.sys.p.x[ax][i] + step * (self.sys.p.x[nz][i] - zb).clamp(0.0, gap);
                self.sys.p.x[ax][i] = self.sys.sbox.wrap_position(ax, x);
            }
            self.strain += step;
            self.sys.update_list();
            self.sys.compute_forces(self.integ.terms()).map_err(DemError::Mutual)?;
            self.steps(relax, total, progress)?;
            self.sample();
        }
        Ok(())
    }
}

/// The spheres `keep` of `p`.
fn subset(p: &Particles, keep: &[usize]) -> Particles {
    let pick = |v: &Vec<f64>| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    Particles {
        x: [pick(&p.x[0]), pick(&p.x[1]), pick(&p.x[2])],
        v: [pick(&p.v[0]), pick(&p.v[1]), pick(&p.v[2])],
        radius: pick(&p.radius),
        mass: pick(&p.mass),
        m: [pick(&p.m[0]), pick(&p.m[1]), pick(&p.m[2])],
    }
}
