//! Where the integrators fail, and how little model the paper's scene needs. Everything here is found by runs, seeded and deterministic.
//!
//! * **Stability** ([`largest_stable_dt`]): the largest dt at which a short run does not trip
//!   the guard (NaN, overlap, speed bound, chatter), by geometric bisection between a stable
//!   and an unstable step, on straight chains of touching spheres along the field ([`chain_system`]),
//!   free or between two walls, with a seeded kick of the size of the speeds the paper's scene
//!   has (the drift speed of a touching pair, [`Material::v_ref`]), so that every mode is
//!   excited. Swept against k_n and ξ (the paper's wall-to-wall chain of 16 spheres) and
//!   against the chain length, beside the estimates of [`ModeLimits`]. Bisection assumes one
//!   boundary (stable below, unstable above); the bracket's runs say where that held.
//! * **The paper's scene** ([`scene_case`]): the LAMMPS observations (at
//!   dt = 1.6e-8 s, ξ = 0.7 chatters; ξ = 0.3 is clean at 1×, chatters at 1.5×, loses particles at
//!   3×) and the overdamped integrator's steps. A chatter or speed trip is recorded and the run
//!   goes on (to count how far chatter spreads); NaN or overlap ends it.
//! * **Model choice** ([`model_runs`]): velocity Verlet at the paper's dt over several seeds
//!   makes the seed-to-seed spread σ of each chain metric at each sample time; each cheaper or
//!   richer model (overdamped at larger dt, other cutoffs, all pairs, mutual dipoles) runs from
//!   seed 1 and scores max |M − M_ref|/σ over the metrics and sample times ([`score`]), M_ref
//!   the velocity-Verlet run from the same seed. The other seeds, scored the same way, are the
//!   yardstick: a model is *within the spread* when its score is at most the smallest score of
//!   a change of seed — it moves the chains less than any other start does. The run length is a
//!   parameter ([`StudyParams::model_steps`]).

mod accuracy;
mod models;
mod pair_error;
mod scene_cases;
mod stability;
#[cfg(test)]
mod tests;
mod whole_test;

pub use accuracy::*;
pub use models::*;
pub use pair_error::*;
pub use scene_cases::*;
pub use stability::*;
pub use whole_test::*;

use crate::dem::analysis::{self, Metrics};
use crate::dem::integrate::{DemError, GuardParams, ModeLimits, StepEstimates, Trip};
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::dipole::MU0_4PI;
use crate::dem::model::magnetization::Demagnetisation;
use crate::dem::model::particles::{Faces, Particles, SimBox};
use crate::dem::run;
use crate::dem::scene::{IntegratorKind, Scene};
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, ForceTerms, System};
use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// What the study runs; [`StudyParams::full`] and [`StudyParams::quick`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyParams {
    /// Steps of each bisection run.
    pub probe_steps: u64,
    /// Bisection stops when unstable/stable ≤ 1 + rel_tol.
    pub rel_tol: f64,
    pub kns: Vec<f64>,
    pub xis: Vec<f64>,
    /// The chain of the k_n/ξ sweep (16 spheres span the paper's 80 µm box).
    pub sweep_chain: usize,
    pub chain_lengths: Vec<usize>,
    /// Kick amplitude per velocity component, in units of [`Material::v_ref`].
    pub kick: f64,
    pub seed: u64,
    /// The guard's speed bound, in units of [`Material::v_ref`].
    pub speed_bound: f64,
    /// Steps of the paper-scene stability runs (at the paper's dt; same physical time at others).
    pub scene_steps: u64,
    /// Dt factors (on the paper's 1.6e-8 s) the overdamped integrator is tried at on the scene.
    pub overdamped_factors: Vec<f64>,
    /// Length of the model-choice runs, in steps of the paper's dt.
    pub model_steps: u64,
    /// Length of the mutual-dipole runs, in steps of the paper's dt (each step is a solve).
    pub mutual_steps: u64,
    pub seeds: Vec<u64>,
    /// Metric samples over `model_steps` (every model samples on the same time grid).
    pub samples: u64,
    pub cutoffs: Vec<f64>,
    pub all_pairs: bool,
    /// Multiple time stepping tried: far pairs summed every k steps (each k here) and
    /// extrapolated between, pairs within `far_near_diameters` every step; at
    /// `far_overdamped_every`, also held instead of extrapolated, and with the overdamped
    /// integrator at 1.25× dt (its largest matching factor).
    pub far_every: Vec<u32>,
    pub far_near_diameters: f64,
    pub far_overdamped_every: u32,
    /// The overdamped integrators with implicit contacts tried, with their dt factors and
    /// the lists' skin in diameters.
    pub implicit: Vec<(IntegratorKind, f64, f64)>,
}

impl StudyParams {
    pub fn full() -> Self {
        StudyParams {
            probe_steps: 4000,
            rel_tol: 0.02,
            kns: vec![50.0, 100.0, 200.0, 400.0, 800.0],
            xis: vec![0.1, 0.3, 0.5, 0.7, 0.9],
            sweep_chain: 16,
            chain_lengths: vec![2, 4, 8, 16],
            kick: 1.0,
            seed: 1,
            speed_bound: 10.0,
            scene_steps: 10_000,
            overdamped_factors: vec![1.0, 1.25, 1.5, 2.0, 3.0],
            model_steps: 20_000,
            mutual_steps: 4000,
            seeds: vec![1, 2, 3, 4],
            samples: 10,
            cutoffs: vec![4.0, 6.0, 8.0],
            all_pairs: true,
            far_every: vec![8, 16, 32, 64],
            far_near_diameters: 1.5,
            far_overdamped_every: 32,
            implicit: vec![
                (IntegratorKind::OverdampedImplicit, 10.0, 0.2),
                (IntegratorKind::OverdampedImplicit, 25.0, 0.2),
                (IntegratorKind::OverdampedImplicitHeun, 25.0, 0.5),
                (IntegratorKind::OverdampedImplicitHeun, 50.0, 0.5),
                (IntegratorKind::OverdampedImplicitHeun, 100.0, 0.5),
                // At the scene's skin (0.2 d) a step of 100× is refused: one sphere moves 0.55 µm.
                (IntegratorKind::OverdampedImplicitHeun, 100.0, 0.2),
                (IntegratorKind::OverdampedImplicitBdf2, 25.0, 0.5),
                // Substeps of up to 200× at the scene's tolerance.
                (IntegratorKind::OverdampedImplicitAdaptive, 200.0, 0.5),
            ],
        }
    }

    /// A minute's worth: coarser sweeps, short runs, no all-pairs run.
    pub fn quick() -> Self {
        StudyParams {
            probe_steps: 1500,
            rel_tol: 0.05,
            kns: vec![50.0, 200.0, 800.0],
            xis: vec![0.1, 0.3, 0.7],
            chain_lengths: vec![2, 16],
            scene_steps: 1500,
            overdamped_factors: vec![1.0, 1.5, 2.0],
            model_steps: 2000,
            mutual_steps: 500,
            seeds: vec![1, 2, 3],
            samples: 4,
            cutoffs: vec![4.0, 6.0],
            all_pairs: false,
            far_every: vec![32],
            implicit: vec![(IntegratorKind::OverdampedImplicitHeun, 25.0, 0.5)],
            ..Self::full()
        }
    }
}

/// The scene's sphere and the scales the study measures in.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Material {
    pub radius_m: f64,
    pub mass_kg: f64,
    /// Stokes drag 6πμR, kg/s.
    pub drag_kg_s: f64,
    /// The fixed moment in the scene's field, A·m².
    pub moment_a_m2: f64,
    /// The fixed-dipole force of two touching spheres along the field, (3μ0/4π)·2m²/(2R)⁴, N.
    pub f_touch_n: f64,
    /// The drift speed that force gives a sphere, F_touch/(6πμR), m/s: the speed at which
    /// spheres meet in the scene.
    pub v_ref: f64,
}

impl Material {
    pub fn of(scene: &Scene) -> Self {
        let r = scene.radius;
        let h = scene.inter.h_ext;
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        let m = scene.inter.sphere.moment(r, hn);
        let gamma = 6.0 * std::f64::consts::PI * scene.inter.viscosity * r;
        let f = 3.0 * MU0_4PI * 2.0 * m * m / (2.0 * r).powi(4);
        Material {
            radius_m: r,
            mass_kg: scene.density * crate::dem::model::particles::sphere_volume(r),
            drag_kg_s: gamma,
            moment_a_m2: m,
            f_touch_n: f,
            v_ref: f / gamma,
        }
    }

    /// The estimates of a chain of `n` with contact law `c` ([`ModeLimits::chain`]).
    pub fn chain_limits(&self, c: &ContactLaw, n: usize, walls: bool) -> ModeLimits {
        ModeLimits::chain(self.mass_kg, self.drag_kg_s, c.kn, c.damping(0.5 * self.mass_kg), n, walls)
    }
}

/// Everything the study found.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    pub scene: String,
    pub params: StudyParams,
    pub material: Material,
    pub guard_speed_bound_m_s: f64,
    pub guard_chatter_steps: u32,
    /// The chatter test's dead band, a fraction of F_touch (a study written without it: 0).
    #[serde(default)]
    pub guard_chatter_band: f64,
    pub guard_max_overlap_r: f64,
    pub paper_dt_s: f64,
    pub stability: Vec<StabilityRow>,
    pub scene_cases: Vec<SceneCase>,
    pub models: Models,
    pub wall_s: f64,
}

/// Run the whole study on `scene` (the paper's).
pub fn run_study(scene: &Scene, prm: &StudyParams, progress: Progress) -> Result<Study> {
    let t0 = Instant::now();
    let mat = Material::of(scene);
    let guard = study_guard(scene, &mat, prm.speed_bound);
    let stability = stability(scene, prm, progress);
    let scene_cases = scene_cases(scene, prm, progress)?;
    let models = model_runs(scene, prm, progress)?;
    Ok(Study {
        scene: scene.path.display().to_string(),
        params: prm.clone(),
        material: mat,
        guard_speed_bound_m_s: guard.max_speed,
        guard_chatter_steps: guard.chatter_steps,
        guard_chatter_band: guard.chatter_band,
        guard_max_overlap_r: guard.max_overlap,
        paper_dt_s: scene.dt,
        stability,
        scene_cases,
        models,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Positions, radii and cluster labels of a configuration as CSV (x_m, y_m, z_m, radius_m,
/// cluster; cluster is the index of the cluster's smallest sphere).
pub fn configuration_csv(p: &Particles, sbox: &SimBox, gap: f64) -> String {
    let labels = analysis::cluster_labels(p.len(), &analysis::contacts(p, sbox, gap));
    let mut first = vec![usize::MAX; p.len()];
    for (i, &l) in labels.iter().enumerate() {
        first[l] = first[l].min(i);
    }
    let mut s = String::from("x_m,y_m,z_m,radius_m,cluster\n");
    for i in 0..p.len() {
        s.push_str(&format!("{:e},{:e},{:e},{:e},{}\n", p.x[0][i], p.x[1][i], p.x[2][i], p.radius[i], first[labels[i]]));
    }
    s
}

/// One model's run of the paper's whole 8 ms test, scored against the plain velocity-Verlet run
/// from the same start ([`record_whole_test_run`] adds them to the record the DEM page charts).
#[derive(Clone, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct WholeTestRun {
    /// The model without its start, e.g. "verlet, 1× dt, far every 8 steps extrapolated (near 1.5 d)".
    pub model: String,
    /// The start (seed of the random insertion).
    pub seed: u64,
    pub steps: u64,
    /// Wall time of the run, s (2 cores here; `machine` says which).
    pub wall_s: f64,
    /// Its score against the plain run from the same start, and the smallest score of a change
    /// of seed (the threshold of "within the spread"); `None` when it stopped.
    pub score: Option<f64>,
    pub threshold: f64,
    pub within_spread: bool,
    /// Where the score's largest deviation is, or why the run stopped.
    pub worst: String,
    pub date: String,
    pub machine: String,
}

/// The whole-test record at `path` (a JSON array); `None` when there is no such file. A file
/// that cannot be read or is not such a list is an error naming it.
pub fn read_whole_test_runs(path: &std::path::Path) -> Result<Option<Vec<WholeTestRun>>> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::input(path, format!("not a list of whole-test runs ({e}); move it away to start a new one"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Add `run` to the whole-test record at `path` ([`read_whole_test_runs`]), replacing an earlier
/// run of the same model from the same start; written atomically. An unreadable record is an
/// error, not silently replaced.
pub fn record_whole_test_run(path: &std::path::Path, run: WholeTestRun) -> Result<Vec<WholeTestRun>> {
    let mut runs = read_whole_test_runs(path)?.unwrap_or_default();
    runs.retain(|r| !(r.model == run.model && r.seed == run.seed));
    runs.push(run);
    runs.sort_by(|a, b| a.model.cmp(&b.model).then(a.seed.cmp(&b.seed)));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let json = serde_json::to_string_pretty(&runs).map_err(|e| Error::encode("the whole-test runs as JSON", e))?;
    crate::io::write_atomic(path, json.as_bytes())?;
    Ok(runs)
}
