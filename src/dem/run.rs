//! Running a scene: the step loop with the guard, metrics every few steps, dumps, progress.

use crate::dem::analysis::{self, Metrics};
use crate::dem::integrate::{DemError, StepEstimates};
use crate::dem::lammps_files::DumpFrame;
use crate::dem::model::particles::Particles;
use crate::dem::scene::{IntegratorKind, Scene};
use crate::dem::system::System;
use crate::error::{Error, Result};
use crate::limits;
use std::path::Path;
use std::time::Instant;

/// What a run may change from its scene.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub steps: Option<u64>,
    pub dt: Option<f64>,
    pub integrator: Option<IntegratorKind>,
    pub seed: Option<u64>,
}

/// A finished (or stopped) run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub metrics: Vec<Metrics>,
    pub final_state: Particles,
    pub initial_state: Particles,
    pub steps_done: u64,
    pub dt: f64,
    pub integrator: IntegratorKind,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub pair_evaluations_per_s: f64,
    pub list_builds: usize,
    /// The step limits on the start's contact graph and on the last step's (a random
    /// insertion starts without contacts, so only the end's count the chains' contacts).
    pub estimates: StepEstimates,
    pub final_estimates: StepEstimates,
    /// Why the run stopped early, if it did.
    pub stopped: Option<DemError>,
}

/// Progress callback: (steps done, steps total).
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);

/// Build the system of a scene with its start configuration.
pub fn build(scene: &Scene, seed: Option<u64>) -> Result<System> {
    let mut sc = scene.clone();
    if let (Some(s), crate::dem::scene::Start::Random { count, .. }) = (seed, &scene.start) {
        sc.start = crate::dem::scene::Start::Random { count: *count, seed: s };
    }
    let p = sc.particles()?;
    let mut sys = System::new(p, sc.sbox, sc.inter.clone())
        .map_err(|e| Error::solver(format!("{}: the moments at the start", scene.path.display()), e))?;
    sys.set_chatter_band(scene.chatter_band());
    if sc.gradient.is_some() {
        sys.set_gradient(sc.gradient)
            .map_err(|e| Error::solver(format!("{}: the moments in the field gradient", scene.path.display()), e))?;
    }
    Ok(sys)
}

/// Run `scene`; `dump` receives (step, system) every `dump_every` steps.
pub fn run(
    scene: &Scene,
    ov: &Overrides,
    progress: Progress,
    dump: &mut dyn FnMut(u64, &System) -> Result<()>,
) -> Result<RunResult> {
    let steps = ov.steps.unwrap_or(scene.steps);
    let dt = ov.dt.unwrap_or(scene.dt);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("run.dt", format!("expected a positive time step in s, found {dt}")));
    }
    // the scene reader refuses these; a scene built in code is held to the same limits
    limits::STEPS.check_u64(steps).map_err(|m| Error::invalid("run.steps", m))?;
    limits::INTERVAL.check_u64(scene.metrics_every).map_err(|m| Error::invalid("run.metrics_every", m))?;
    if let Some(every) = scene.dump_every {
        limits::INTERVAL.check_u64(every).map_err(|m| Error::invalid("run.dump_every", m))?;
    }
    if scene.shear.is_some() {
        return Err(Error::input(&scene.path, "the scene has a [shear] table: it runs with `mrbench dem shear`"));
    }
    let kind = ov.integrator.unwrap_or(scene.integrator);
    let integ = kind.integrator_with(scene.tolerance);
    let mut sys = build(scene, ov.seed)?;
    let initial_state = sys.p.clone();
    sys.compute_forces(integ.terms())
        .map_err(|e| Error::solver(format!("{}: the forces at the start", scene.path.display()), e))?;
    let estimates = StepEstimates::of(&sys);
    let mut metrics = vec![sample(&sys, scene, 0, dt)];
    start_is_finite(&sys, &metrics[0], scene)?;
    dump(0, &sys)?;
    let t0 = Instant::now();
    let pairs0 = sys.pair_evaluations;
    let mut stopped = None;
    let mut done = 0;
    // Steps run in stretches up to the next output, each inside the thread pool: the loop's
    // own thread is then a pool worker, and the pair loops' parallel parts start without
    // waking and blocking the calling thread every step.
    let mut step = 0;
    while step < steps {
        let mut until = (step / scene.metrics_every + 1) * scene.metrics_every;
        if let Some(every) = scene.dump_every {
            until = until.min((step / every + 1) * every);
        }
        let until = until.min(steps);
        let (guard, integ, sys_ref) = (&scene.guard, &integ, &mut sys);
        let result = rayon::scope(|_| {
            for s in step + 1..=until {
                integ.step(sys_ref, dt).and_then(|_| guard.check(sys_ref, s, dt)).map_err(|e| (s, e))?;
            }
            Ok(())
        });
        if let Err((s, e)) = result {
            stopped = Some(e);
            done = s;
            break;
        }
        step = until;
        done = step;
        if step % scene.metrics_every == 0 || step == steps {
            metrics.push(sample(&sys, scene, step, dt));
            progress(step, steps);
        }
        if let Some(every) = scene.dump_every
            && (step % every == 0 || step == steps)
        {
            dump(step, &sys)?;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    if stopped.is_some() {
        metrics.push(sample(&sys, scene, done, dt));
    }
    Ok(RunResult {
        metrics,
        final_state: sys.p.clone(),
        initial_state,
        steps_done: done,
        dt,
        integrator: kind,
        wall_s: wall,
        steps_per_s: done as f64 / wall.max(1e-12),
        pair_evaluations_per_s: (sys.pair_evaluations - pairs0) as f64 / wall.max(1e-12),
        list_builds: sys.list.builds,
        estimates,
        final_estimates: StepEstimates::of(&sys),
        stopped,
    })
}

/// The start's forces and energies are finite, or the run is refused as bad input: every
/// number of a scene is within its range ([`crate::limits`]), so a start that is not finite
/// comes from numbers that combine beyond double precision, and stepping it would only report
/// an integrator failure at step 1.
fn start_is_finite(sys: &System, m: &Metrics, scene: &Scene) -> Result<()> {
    let energies = [("kinetic", m.kinetic_energy_j), ("magnetic", m.magnetic_energy_j), ("elastic", m.elastic_energy_j)];
    if let Some((what, e)) = energies.iter().find(|(_, e)| !e.is_finite()) {
        return Err(Error::input(
            &scene.path,
            format!("the start's {what} energy is {e}: the scene's numbers overflow double precision"),
        ));
    }
    if let Some(i) = (0..sys.p.len()).find(|&i| sys.f[i].iter().any(|f| !f.is_finite())) {
        let f = sys.f[i];
        return Err(Error::input(
            &scene.path,
            format!(
                "the start's force on sphere {} is ({:e}, {:e}, {:e}) N: the scene's numbers overflow double precision",
                i + 1,
                f[0],
                f[1],
                f[2]
            ),
        ));
    }
    Ok(())
}

/// The metrics of `sys` at `step` (chain analysis plus energies; the elastic energy is that of
/// the last force evaluation). LAMMPS dumps are measured by the same function
/// ([`crate::dem::run::dump_metrics`]), so both codes' chains are counted alike.
pub fn sample(sys: &System, scene: &Scene, step: u64, dt: f64) -> Metrics {
    let mut m = analysis::metrics(&sys.p, &sys.sbox, sys.inter.h_ext, scene.contact_gap);
    m.step = step;
    m.time_s = step as f64 * dt;
    m.kinetic_energy_j = sys.kinetic_energy();
    m.magnetic_energy_j = sys.magnetic_energy();
    m.elastic_energy_j = sys.stats.elastic_energy;
    m
}

/// Write the metrics as CSV (atomically).
pub fn write_metrics_csv(path: &Path, metrics: &[Metrics]) -> Result<()> {
    crate::io::write_csv(path, metrics)
}

/// The chain metrics of every frame of a LAMMPS dump, measured by mrbench's own analysis
/// ([`crate::dem::run::sample`]) on a system built from the frame with the scene's interactions
/// (the elastic and magnetic energies are those of the dumped positions).
pub fn dump_metrics(scene: &Scene, frames: &[DumpFrame], path: &Path) -> Result<Vec<Metrics>> {
    let integ = scene.integrator.integrator();
    frames
        .iter()
        .map(|f| {
            let p = f.particles(scene.radius, scene.density, path)?;
            let mut sys = System::new(p, scene.sbox, scene.inter.clone())
                .map_err(|e| Error::solver(format!("{}: the moments of a frame", path.display()), e))?;
            sys.compute_forces(integ.terms())
                .map_err(|e| Error::solver(format!("{}: the forces of a frame", path.display()), e))?;
            Ok(crate::dem::run::sample(&sys, scene, f.step, scene.dt))
        })
        .collect()
}
