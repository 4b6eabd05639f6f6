//! Where the integrators fail, and how little model the paper's scene needs (issue #5,
//! verification 3 and 4). Everything here is found by runs, seeded and deterministic.
//!
//! * **Stability** ([`largest_stable_dt`]): the largest dt at which a short run does not trip
//!   the guard (NaN, overlap, speed bound, chatter), by geometric bisection between a stable
//!   and an unstable step, on straight chains of touching spheres along the field ([`chain_system`]),
//!   free or between two walls, with a seeded kick of the size of the speeds the paper's scene
//!   has (the drift speed of a touching pair, [`Material::v_ref`]), so that every mode is
//!   excited. Swept against k_n and ξ (the paper's wall-to-wall chain of 16 spheres) and
//!   against the chain length, beside the estimates of [`ModeLimits`]. Bisection assumes one
//!   boundary (stable below, unstable above); the bracket's runs say where that held.
//! * **The paper's scene** ([`scene_case`]): the LAMMPS observations of issue #5 (at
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

use super::analysis::{self, Metrics};
use super::contact::ContactLaw;
use super::dipole::MU0_4PI;
use super::integrate::{DemError, GuardParams, ModeLimits, StepEstimates, Trip};
use super::magnetization::Demagnetisation;
use super::mutual::MutualParams;
use super::particles::{Faces, Particles, SimBox};
use super::run;
use super::scene::{IntegratorKind, Scene};
use super::system::{DipoleModel, ForceTerms, System};
use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::time::Instant;

/// What the study runs; [`StudyParams::full`] and [`StudyParams::quick`].
#[derive(Clone, Debug, Serialize)]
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
#[derive(Clone, Copy, Debug, Serialize)]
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
            mass_kg: scene.density * super::particles::sphere_volume(r),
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

/// The guard of the study: the scene's, with a speed bound of `speed_bound`·v_ref.
pub fn study_guard(scene: &Scene, mat: &Material, speed_bound: f64) -> GuardParams {
    GuardParams { max_speed: speed_bound * mat.v_ref, enabled: true, ..scene.guard }
}

/// `n` touching spheres of the scene's material on the z axis (along the field), all pairs,
/// fixed dipoles, contact law `contact`; between two walls at the chain's ends (`walls`), or
/// free in a box 20 radii from it; each velocity component drawn uniformly in
/// [−kick, kick] m/s from `seed`.
pub fn chain_system(scene: &Scene, n: usize, walls: bool, contact: ContactLaw, kick: f64, seed: u64) -> System {
    let r = scene.radius;
    let side = 20.0 * r;
    let (zlo, zhi, z0) =
        if walls { (0.0, 2.0 * r * n as f64, 0.0) } else { (-side - n as f64 * r, side + n as f64 * r, -(n as f64) * r) };
    let pos: Vec<[f64; 3]> = (0..n).map(|j| [0.0, 0.0, z0 + r + 2.0 * r * j as f64]).collect();
    let mut p = Particles::new(&pos, &vec![r; n], scene.density);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    for i in 0..n {
        for k in 0..3 {
            p.v[k][i] = kick * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
    let sbox = SimBox { lo: [-side, -side, zlo], hi: [side, side, zhi], faces: [Faces::Walls; 3] };
    let mut inter = scene.inter.clone();
    inter.contact = contact;
    inter.cutoff = None;
    inter.dipoles = DipoleModel::Fixed;
    System::new(p, sbox, inter).expect("fixed dipoles need no solve")
}

/// One short run.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub dt_s: f64,
    pub stable: bool,
    pub steps_done: u64,
    pub trip: Option<Trip>,
    pub message: Option<String>,
    pub max_speed_m_s: f64,
}

fn max_speed(p: &Particles) -> f64 {
    (0..p.len()).map(|i| (0..3).map(|k| p.v[k][i].powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max)
}

/// Run `sys` for `steps` of `dt` under `guard`; stable if the guard never trips.
pub fn probe(mut sys: System, kind: IntegratorKind, dt: f64, steps: u64, guard: &GuardParams) -> Outcome {
    let integ = kind.integrator();
    let mut out = Outcome { dt_s: dt, stable: true, steps_done: 0, trip: None, message: None, max_speed_m_s: 0.0 };
    if let Err(e) = sys.compute_forces(integ.terms()) {
        out.stable = false;
        out.message = Some(e.to_string());
        return out;
    }
    for step in 1..=steps {
        let r = integ.step(&mut sys, dt).and_then(|_| guard.check(&sys, step, dt));
        out.steps_done = step;
        out.max_speed_m_s = out.max_speed_m_s.max(max_speed(&sys.p));
        if let Err(e) = r {
            out.stable = false;
            if let DemError::Unstable { trip, .. } = &e {
                out.trip = Some(*trip);
            }
            out.message = Some(e.to_string());
            break;
        }
    }
    out
}

/// The result of a bisection on dt.
#[derive(Clone, Debug, Serialize)]
pub struct Search {
    /// The largest dt found stable, s (0: none down to a thousandth of the guess).
    pub largest_stable_s: f64,
    /// The smallest dt found unstable, s (∞ written as null: none up to 1000× the guess).
    pub smallest_unstable_s: Option<f64>,
    /// What tripped at the smallest unstable dt.
    pub trip: Option<Trip>,
    pub message: Option<String>,
    /// Every run: (dt, stable).
    pub runs: Vec<(f64, bool)>,
}

/// The largest stable dt of `kind` on the systems `make` builds, by bracketing from `guess`
/// (×1.5 or ÷1.5) and geometric bisection to `rel_tol`.
pub fn largest_stable_dt(
    make: &dyn Fn() -> System,
    kind: IntegratorKind,
    guess: f64,
    steps: u64,
    guard: &GuardParams,
    rel_tol: f64,
) -> Search {
    let mut s = Search { largest_stable_s: 0.0, smallest_unstable_s: None, trip: None, message: None, runs: Vec::new() };
    let run = |dt: f64, s: &mut Search| -> bool {
        let o = probe(make(), kind, dt, steps, guard);
        s.runs.push((dt, o.stable));
        if !o.stable && s.smallest_unstable_s.is_none_or(|u| dt < u) {
            s.smallest_unstable_s = Some(dt);
            s.trip = o.trip;
            s.message = o.message;
        }
        if o.stable && dt > s.largest_stable_s {
            s.largest_stable_s = dt;
        }
        o.stable
    };
    let (mut lo, mut hi);
    if run(guess, &mut s) {
        lo = guess;
        loop {
            let t = lo * 1.5;
            if !run(t, &mut s) {
                hi = t;
                break;
            }
            lo = t;
            if lo > 1e3 * guess {
                return s;
            }
        }
    } else {
        hi = guess;
        loop {
            let t = hi / 1.5;
            if run(t, &mut s) {
                lo = t;
                break;
            }
            hi = t;
            if hi < 1e-3 * guess {
                return s;
            }
        }
    }
    while hi / lo > 1.0 + rel_tol {
        let mid = (lo * hi).sqrt();
        if run(mid, &mut s) { lo = mid } else { hi = mid }
    }
    s
}

/// One row of the stability table.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityRow {
    pub sweep: &'static str,
    pub spheres: usize,
    pub walls: bool,
    pub kn_n_per_m: f64,
    pub xi: f64,
    pub integrator: &'static str,
    pub largest_stable_s: f64,
    pub smallest_unstable_s: Option<f64>,
    pub trip: Option<Trip>,
    /// [`ModeLimits`] of the chain: the stability limit, and the chatter (verlet) or
    /// sign-alternation (overdamped) onset.
    pub estimate_stable_s: f64,
    pub estimate_chatter_s: f64,
    /// The estimate this study replaced: √(m/k_n) (verlet, long chain undamped), 2γ/(4k_n) (overdamped).
    pub old_estimate_s: f64,
    pub runs: usize,
    pub message: Option<String>,
}

/// Progress: (what, done, total).
pub type Progress<'a> = &'a mut dyn FnMut(&str, u64, u64);

/// The stability sweeps on chains.
pub fn stability(scene: &Scene, prm: &StudyParams, progress: Progress) -> Vec<StabilityRow> {
    let mat = Material::of(scene);
    let guard = study_guard(scene, &mat, prm.speed_bound);
    let base = scene.inter.contact;
    let mut jobs: Vec<(&'static str, usize, bool, f64, f64, IntegratorKind)> = Vec::new();
    for &kn in &prm.kns {
        for &xi in &prm.xis {
            for kind in [IntegratorKind::Verlet, IntegratorKind::Overdamped] {
                jobs.push(("kn_xi", prm.sweep_chain, true, kn, xi, kind));
            }
        }
    }
    for &n in &prm.chain_lengths {
        for walls in [false, true] {
            for kind in [IntegratorKind::Verlet, IntegratorKind::Overdamped] {
                jobs.push(("chain_length", n, walls, base.kn, base.xi, kind));
            }
        }
    }
    let total = jobs.len() as u64;
    let mut rows = Vec::new();
    for (done, (sweep, n, walls, kn, xi, kind)) in jobs.into_iter().enumerate() {
        progress("stability", done as u64, total);
        let law = ContactLaw { kn, xi, ..base };
        let est = mat.chain_limits(&law, n, walls);
        let (guess, est_stable, est_chatter, old) = match kind {
            IntegratorKind::Verlet => (est.verlet_stable_s, est.verlet_stable_s, est.verlet_chatter_s, (mat.mass_kg / kn).sqrt()),
            // The implicit step is not bound by these: they are the explicit step's, for comparison.
            IntegratorKind::Overdamped
            | IntegratorKind::OverdampedImplicit
            | IntegratorKind::OverdampedImplicitHeun
            | IntegratorKind::OverdampedImplicitBdf2
            | IntegratorKind::OverdampedImplicitAdaptive => {
                (est.overdamped_stable_s, est.overdamped_stable_s, est.overdamped_alternate_s, 2.0 * mat.drag_kg_s / (4.0 * kn))
            }
        };
        let make = || chain_system(scene, n, walls, law, prm.kick * mat.v_ref, prm.seed);
        let s = largest_stable_dt(&make, kind, guess, prm.probe_steps, &guard, prm.rel_tol);
        rows.push(StabilityRow {
            sweep,
            spheres: n,
            walls,
            kn_n_per_m: kn,
            xi,
            integrator: kind.name(),
            largest_stable_s: s.largest_stable_s,
            smallest_unstable_s: s.smallest_unstable_s,
            trip: s.trip,
            estimate_stable_s: est_stable,
            estimate_chatter_s: est_chatter,
            old_estimate_s: old,
            runs: s.runs.len(),
            message: s.message,
        });
    }
    progress("stability", total, total);
    rows
}

/// A run of the paper's scene with the guard watching but not stopping on chatter or speed.
#[derive(Clone, Debug, Serialize)]
pub struct SceneCase {
    pub label: String,
    pub integrator: &'static str,
    pub xi: f64,
    pub dt_factor: f64,
    pub dt_s: f64,
    pub steps: u64,
    pub steps_done: u64,
    /// The guard's first trip: kind, step, message.
    pub first_trip: Option<Trip>,
    pub first_trip_step: Option<u64>,
    pub first_trip_message: Option<String>,
    /// The run ended early on a NaN or an overlap.
    pub ended_early: bool,
    /// Spheres in a chattering contact (≥ the guard's chatter_steps flips in a row): most at
    /// one step, and ever.
    pub chattering_max: usize,
    pub chattering_ever: usize,
    pub max_speed_m_s: f64,
    pub final_metrics: Metrics,
    pub estimates: StepEstimates,
    pub wall_s: f64,
}

/// Run the scene with contact damping `xi` at `dt_factor` × its dt for `steps`·(1/dt_factor)
/// steps (the same physical time as `steps` at the scene's dt).
pub fn scene_case(
    scene: &Scene,
    guard: &GuardParams,
    kind: IntegratorKind,
    xi: f64,
    dt_factor: f64,
    steps: u64,
) -> Result<SceneCase> {
    let mut sc = scene.clone();
    sc.inter.contact.xi = xi;
    let dt = scene.dt * dt_factor;
    let steps = ((steps as f64) / dt_factor).round() as u64;
    let integ = kind.integrator_with(scene.tolerance);
    let mut sys = run::build(&sc, None)?;
    sys.compute_forces(integ.terms()).map_err(|e| Error::input(&scene.path, e.to_string()))?;
    let mut case = SceneCase {
        label: format!("{}, ξ = {xi}, {dt_factor}× dt", kind.name()),
        integrator: kind.name(),
        xi,
        dt_factor,
        dt_s: dt,
        steps,
        steps_done: 0,
        first_trip: None,
        first_trip_step: None,
        first_trip_message: None,
        ended_early: false,
        chattering_max: 0,
        chattering_ever: 0,
        max_speed_m_s: 0.0,
        final_metrics: Metrics::default(),
        estimates: StepEstimates::of(&sys),
        wall_s: 0.0,
    };
    let mut ever = vec![false; sys.p.len()];
    let t0 = Instant::now();
    for step in 1..=steps {
        let r = integ.step(&mut sys, dt).and_then(|_| guard.check(&sys, step, dt));
        case.steps_done = step;
        case.max_speed_m_s = case.max_speed_m_s.max(max_speed(&sys.p));
        let ch = sys.chattering(guard.chatter_steps);
        case.chattering_max = case.chattering_max.max(ch.len());
        for i in ch {
            ever[i] = true;
        }
        if let Err(e) = r {
            if case.first_trip.is_none() {
                if let DemError::Unstable { trip, .. } = &e {
                    case.first_trip = Some(*trip);
                }
                case.first_trip_step = Some(step);
                case.first_trip_message = Some(e.to_string());
                case.estimates = StepEstimates::of(&sys);
            }
            let fatal = match &e {
                DemError::Unstable { trip, .. } => matches!(trip, Trip::NotFinite | Trip::Overlap | Trip::Reach),
                DemError::Mutual(_) | DemError::Contacts(_) | DemError::StepTooLong { .. } | DemError::StepUnderflow { .. } => {
                    true
                }
            };
            if fatal {
                case.ended_early = true;
                break;
            }
        }
    }
    case.wall_s = t0.elapsed().as_secs_f64();
    case.chattering_ever = ever.iter().filter(|&&b| b).count();
    case.final_metrics = run::sample(&sys, &sc, case.steps_done, dt);
    Ok(case)
}

/// The paper-scene cases: the LAMMPS observations, then the overdamped steps.
pub fn scene_cases(scene: &Scene, prm: &StudyParams, progress: Progress) -> Result<Vec<SceneCase>> {
    let mat = Material::of(scene);
    let guard = study_guard(scene, &mat, prm.speed_bound);
    let mut jobs: Vec<(IntegratorKind, f64, f64)> = vec![
        (IntegratorKind::Verlet, 0.3, 1.0),
        (IntegratorKind::Verlet, 0.7, 1.0),
        (IntegratorKind::Verlet, 0.3, 1.5),
        (IntegratorKind::Verlet, 0.3, 3.0),
    ];
    for &f in &prm.overdamped_factors {
        jobs.push((IntegratorKind::Overdamped, scene.inter.contact.xi, f));
    }
    let total = jobs.len() as u64;
    let mut out = Vec::new();
    for (k, (kind, xi, f)) in jobs.into_iter().enumerate() {
        progress("paper scene", k as u64, total);
        out.push(scene_case(scene, &guard, kind, xi, f, prm.scene_steps)?);
    }
    progress("paper scene", total, total);
    Ok(out)
}

/// One model of the scene for the model-choice comparison.
#[derive(Clone, Debug, Serialize)]
pub struct ModelSpec {
    pub label: String,
    pub integrator: IntegratorKind,
    pub dt_factor: f64,
    /// Dipole cutoff in diameters (`None`: all pairs).
    pub cutoff_diameters: Option<f64>,
    pub mutual: bool,
    pub demagnetisation: bool,
    pub seed: u64,
    /// Physical length in steps of the scene's dt.
    pub base_steps: u64,
    /// Multiple time stepping: (near radius in diameters, far pairs every k steps, linear hold).
    pub far: Option<(f64, u32, bool)>,
    /// The lists' skin in diameters (`None`: the scene's). Long implicit steps need more: a
    /// step may move a sphere by up to half of it.
    pub skin_diameters: Option<f64>,
    /// A shift of sphere 0 along x at the start, m (0: none): a small change of the start
    /// (down to round-off), which shows how far a run departs from itself (the chaos of the
    /// scene, against the error of a model).
    pub start_shift_m: f64,
    /// The adaptive integrator's error per substep, a fraction of R (`None`: the scene's).
    pub tolerance: Option<f64>,
}

impl ModelSpec {
    /// Plain velocity Verlet at the scene's dt and cutoff: fixed dipoles without
    /// demagnetisation, every pair every step.
    pub fn verlet(label: String, scene: &Scene, seed: u64, base_steps: u64) -> Self {
        ModelSpec {
            label,
            integrator: IntegratorKind::Verlet,
            dt_factor: 1.0,
            cutoff_diameters: scene.cutoff_diameters,
            mutual: false,
            demagnetisation: false,
            seed,
            base_steps,
            far: None,
            skin_diameters: None,
            start_shift_m: 0.0,
            tolerance: None,
        }
    }
}

/// A model run: its metric series at the common sample times, its cost and its score.
#[derive(Clone, Debug, Serialize)]
pub struct ModelRun {
    pub spec: ModelSpec,
    pub dt_s: f64,
    pub steps_done: u64,
    pub wall_s: f64,
    /// Wall time per millisecond of simulated time, s.
    pub wall_s_per_ms: f64,
    pub stopped: Option<String>,
    #[serde(skip)]
    pub series: Vec<Metrics>,
    /// Dipole pair terms evaluated per simulated ms (force loops, and each mutual iteration's
    /// field loop): the cost without the machine's load in it.
    pub pair_evaluations_per_ms: f64,
    /// The run it is scored against, its [`Score`], and whether that is within the spread.
    pub against: Option<String>,
    pub score: Option<Score>,
    pub within_spread: Option<bool>,
    pub mutual_iterations_mean: Option<f64>,
    /// The adaptive integrator's substeps: taken, and taken again shorter.
    pub substeps: Option<[u64; 2]>,
    #[serde(skip)]
    pub final_state: Option<Particles>,
    #[serde(skip)]
    pub initial_state: Option<Particles>,
}

fn model_scene(scene: &Scene, spec: &ModelSpec) -> Scene {
    let mut sc = scene.clone();
    sc.inter.cutoff = spec.cutoff_diameters.map(|c| c * 2.0 * scene.radius);
    sc.cutoff_diameters = spec.cutoff_diameters;
    if spec.demagnetisation {
        sc.inter.sphere.demag = Demagnetisation::Sphere;
    }
    if spec.mutual {
        sc.inter.dipoles = DipoleModel::Mutual(MutualParams { tol: 1e-6, max_iter: 500, relaxation: 0.5 });
    }
    sc.inter.far =
        spec.far.map(|(near, every, linear)| crate::dem::system::FarField { near: near * 2.0 * scene.radius, every, linear });
    if let Some(skin) = spec.skin_diameters {
        sc.inter.skin = skin * 2.0 * scene.radius;
    }
    sc
}

/// Run one model, sampling the metrics every `every` steps of the scene's dt (physical
/// time `every`·dt, the same grid for every model).
pub fn model_run(scene: &Scene, guard: &GuardParams, spec: &ModelSpec, every: u64) -> Result<ModelRun> {
    let sc = model_scene(scene, spec);
    let dt = scene.dt * spec.dt_factor;
    let t_end = spec.base_steps as f64 * scene.dt;
    let steps = (t_end / dt).round() as u64;
    let integ = spec.integrator.integrator_with(spec.tolerance.unwrap_or(scene.tolerance));
    let mut stopped = None;
    let mut sys = match run::build(&sc, Some(spec.seed)) {
        Ok(s) => s,
        Err(e) => {
            return Ok(ModelRun {
                spec: spec.clone(),
                dt_s: dt,
                steps_done: 0,
                wall_s: 0.0,
                wall_s_per_ms: f64::NAN,
                stopped: Some(e.to_string()),
                series: Vec::new(),
                pair_evaluations_per_ms: f64::NAN,
                against: None,
                score: None,
                within_spread: None,
                mutual_iterations_mean: None,
                substeps: None,
                final_state: None,
                initial_state: None,
            });
        }
    };
    if spec.start_shift_m != 0.0 {
        sys.p.x[0][0] += spec.start_shift_m;
        sys.rebuild_lists();
    }
    let initial = sys.p.clone();
    let t0 = Instant::now();
    if let Err(e) = sys.compute_forces(integ.terms()) {
        stopped = Some(e.to_string());
    }
    let pairs_at_start = sys.pair_evaluations;
    let samples = spec.base_steps / every.max(1);
    let sample_step = |k: u64| ((k * every) as f64 * scene.dt / dt).round() as u64;
    let mut series = vec![run::sample(&sys, &sc, 0, dt)];
    let mut next = 1;
    let mut done = 0;
    let (mut its, mut solves, mut pairs) = (0usize, 0usize, 0u64);
    let n = sys.p.len();
    if stopped.is_none() {
        // Inside the pool, as `run::run` does: the pair loops' parallel parts then start
        // without waking and blocking this thread every step.
        rayon::scope(|_| {
            for step in 1..=steps {
                if let Err(e) = integ.step(&mut sys, dt).and_then(|_| guard.check(&sys, step, dt)) {
                    stopped = Some(format!("step {step}: {e}"));
                    break;
                }
                done = step;
                if let Some(m) = &sys.mutual {
                    its += m.iterations;
                    solves += 1;
                    pairs += (sys.list.dipole_pairs(n) * m.iterations) as u64;
                }
                while next <= samples && sample_step(next) == step {
                    series.push(run::sample(&sys, &sc, step, dt));
                    next += 1;
                }
            }
        });
    }
    let wall = t0.elapsed().as_secs_f64();
    // The force loops' pairs (each once; a split loop counts what it summed), past the start.
    pairs += sys.pair_evaluations - pairs_at_start;
    Ok(ModelRun {
        spec: spec.clone(),
        dt_s: dt,
        steps_done: done,
        wall_s: wall,
        wall_s_per_ms: wall / (done as f64 * dt * 1e3).max(1e-30),
        stopped,
        series,
        pair_evaluations_per_ms: pairs as f64 / (done as f64 * dt * 1e3).max(1e-30),
        against: None,
        score: None,
        within_spread: None,
        mutual_iterations_mean: if solves > 0 { Some(its as f64 / solves as f64) } else { None },
        substeps: (spec.integrator == IntegratorKind::OverdampedImplicitAdaptive)
            .then_some([sys.implicit.substeps, sys.implicit.rejected]),
        final_state: Some(sys.p.clone()),
        initial_state: Some(initial),
    })
}

/// The metrics the model choice compares, with their resolution (the σ floor: one sphere or
/// one contact in N).
pub fn compared(m: &Metrics, n: usize) -> [(&'static str, f64, f64); 6] {
    let inv = 1.0 / n.max(1) as f64;
    [
        ("coordination", m.coordination, 2.0 * inv),
        ("clusters", m.clusters as f64, 1.0),
        ("largest cluster", m.largest_cluster as f64, 1.0),
        ("isolated fraction", m.isolated_fraction, inv),
        ("bond order P2", if m.bond_order_p2.is_finite() { m.bond_order_p2 } else { 0.0 }, 0.01),
        ("wall-to-wall fraction", m.wall_to_wall_fraction, inv),
    ]
}

/// σ (sample standard deviation over the reference runs, floored at the metric's resolution)
/// of each compared metric at each sample time.
pub fn spread(refs: &[&ModelRun], n: usize) -> Vec<[f64; 6]> {
    let len = refs.iter().map(|r| r.series.len()).min().unwrap_or(0);
    (0..len)
        .map(|k| {
            std::array::from_fn(|q| {
                let vals: Vec<f64> = refs.iter().map(|r| compared(&r.series[k], n)[q].1).collect();
                let floor = compared(&refs[0].series[k], n)[q].2;
                let mean = vals.iter().sum::<f64>() / vals.len() as f64;
                let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (vals.len().saturating_sub(1).max(1)) as f64;
                var.sqrt().max(floor)
            })
        })
        .collect()
}

/// How far a run's chain metrics are from a base run's, in units of the seed spread σ.
#[derive(Clone, Debug, Serialize)]
pub struct Score {
    /// max over sample times t > 0 and metrics of |M − M_base|/σ.
    pub max: f64,
    /// The rms of the same.
    pub rms: f64,
    /// Where the max is.
    pub worst: String,
    /// Sample times compared.
    pub samples: usize,
}

/// [`Score`] of `run` against `base` (both on the common sample grid); `None` without a common
/// sample after t = 0.
pub fn score(run: &ModelRun, base: &ModelRun, sigma: &[[f64; 6]], n: usize) -> Option<Score> {
    let mut best: Option<(f64, String)> = None;
    let (mut sum, mut count, mut samples) = (0.0, 0usize, 0usize);
    for (k, s) in sigma.iter().enumerate().skip(1) {
        let (Some(m), Some(b)) = (run.series.get(k), base.series.get(k)) else { break };
        samples += 1;
        let (cm, cb) = (compared(m, n), compared(b, n));
        for q in 0..6 {
            let z = (cm[q].1 - cb[q].1).abs() / s[q];
            sum += z * z;
            count += 1;
            if best.as_ref().is_none_or(|w| z > w.0) {
                best = Some((
                    z,
                    format!("{} at t = {:.3e} s: {:.4} against {:.4}, σ = {:.4}", cm[q].0, m.time_s, cm[q].1, cb[q].1, s[q]),
                ));
            }
        }
    }
    best.map(|(max, worst)| Score { max, rms: (sum / count as f64).sqrt(), worst, samples })
}

/// The cutoff's dipole-force error on one configuration: rms over spheres of
/// |F_cutoff − F_all pairs|, divided by the touching-pair force.
#[derive(Clone, Debug, Serialize)]
pub struct CutoffError {
    pub configuration: &'static str,
    pub cutoff_diameters: f64,
    pub rms_over_f_touch: f64,
    pub max_over_f_touch: f64,
}

fn dipole_forces(scene: &Scene, p: &Particles, cutoff: Option<f64>) -> Vec<[f64; 3]> {
    let mut inter = scene.inter.clone();
    inter.cutoff = cutoff;
    inter.dipoles = DipoleModel::Fixed;
    let mut q = p.clone();
    for k in 0..3 {
        q.v[k].iter_mut().for_each(|v| *v = 0.0);
    }
    let mut sys = System::new(q, scene.sbox, inter).expect("fixed dipoles");
    // Contacts are the same in both (same positions), so they cancel in the difference.
    sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).expect("fixed dipoles");
    sys.f
}

/// Cutoff errors against all pairs on configuration `p`.
pub fn cutoff_errors(scene: &Scene, p: &Particles, name: &'static str, cutoffs: &[f64]) -> Vec<CutoffError> {
    let mat = Material::of(scene);
    let all = dipole_forces(scene, p, None);
    cutoffs
        .iter()
        .map(|&c| {
            let f = dipole_forces(scene, p, Some(c * 2.0 * scene.radius));
            let d: Vec<f64> =
                f.iter().zip(&all).map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()).collect();
            CutoffError {
                configuration: name,
                cutoff_diameters: c,
                rms_over_f_touch: (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt() / mat.f_touch_n,
                max_over_f_touch: d.iter().copied().fold(0.0, f64::max) / mat.f_touch_n,
            }
        })
        .collect()
}

/// Does the mutual solve converge on configuration `p`?
#[derive(Clone, Debug, Serialize)]
pub struct MutualCheck {
    pub configuration: &'static str,
    pub demagnetisation: bool,
    pub converged: bool,
    pub iterations: usize,
    pub residual: f64,
    pub message: Option<String>,
    /// Largest |m| over the fixed moment.
    pub max_moment_ratio: Option<f64>,
}

pub fn mutual_check(scene: &Scene, p: &Particles, name: &'static str, demag: bool) -> MutualCheck {
    let spec = ModelSpec { mutual: true, demagnetisation: demag, ..ModelSpec::verlet(String::new(), scene, 1, 0) };
    let sc = model_scene(scene, &spec);
    let m0 = Material::of(&sc).moment_a_m2;
    match System::new(p.clone(), sc.sbox, sc.inter.clone()) {
        Ok(sys) => {
            let info = sys.mutual.clone().unwrap_or_default();
            let mmax = (0..sys.p.len()).map(|i| (0..3).map(|k| sys.p.m[k][i].powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max);
            MutualCheck {
                configuration: name,
                demagnetisation: demag,
                converged: true,
                iterations: info.iterations,
                residual: info.residual,
                message: None,
                max_moment_ratio: Some(mmax / m0),
            }
        }
        Err(e) => MutualCheck {
            configuration: name,
            demagnetisation: demag,
            converged: false,
            iterations: e.iterations,
            residual: e.last,
            message: Some(e.to_string()),
            max_moment_ratio: None,
        },
    }
}

/// The model-choice study's results.
#[derive(Clone, Debug, Serialize)]
pub struct Models {
    pub runs: Vec<ModelRun>,
    pub cutoff_errors: Vec<CutoffError>,
    pub mutual_checks: Vec<MutualCheck>,
    /// The smallest [`Score::max`] of a change of seed: the bound of "within the spread".
    pub threshold: f64,
    /// The σ of the spread at the last common sample, per compared metric: (name, σ).
    pub spread_final: Vec<(String, f64)>,
}

/// The model-choice runs (see the module doc).
pub fn model_runs(scene: &Scene, prm: &StudyParams, progress: Progress) -> Result<Models> {
    let mat = Material::of(scene);
    let guard = study_guard(scene, &mat, prm.speed_bound);
    let base = |label: String| ModelSpec::verlet(label, scene, 1, prm.model_steps);
    let mut specs: Vec<ModelSpec> = Vec::new();
    for &s in &prm.seeds {
        specs.push(ModelSpec { seed: s, ..base(format!("verlet reference, seed {s}")) });
    }
    for &f in &prm.overdamped_factors {
        specs.push(ModelSpec { integrator: IntegratorKind::Overdamped, dt_factor: f, ..base(format!("overdamped, {f}× dt")) });
    }
    for &c in &prm.cutoffs {
        if Some(c) != scene.cutoff_diameters {
            specs.push(ModelSpec { cutoff_diameters: Some(c), ..base(format!("verlet, cutoff {c} diameters")) });
        }
    }
    if prm.all_pairs {
        specs.push(ModelSpec { cutoff_diameters: None, ..base("verlet, all pairs".into()) });
    }
    for &(kind, f, skin) in &prm.implicit {
        specs.push(ModelSpec {
            integrator: kind,
            dt_factor: f,
            skin_diameters: Some(skin),
            ..base(if kind == IntegratorKind::OverdampedImplicitAdaptive {
                format!("{}, {f}× dt, tol {:e} R, skin {skin} d", kind.name(), scene.tolerance)
            } else {
                format!("{}, {f}× dt, skin {skin} d", kind.name())
            })
        });
    }
    let near = prm.far_near_diameters;
    for &k in &prm.far_every {
        specs.push(ModelSpec {
            far: Some((near, k, true)),
            ..base(format!("verlet, far pairs every {k} steps, extrapolated (near {near} d)"))
        });
    }
    if !prm.far_every.is_empty() {
        let k = prm.far_overdamped_every;
        specs.push(ModelSpec {
            far: Some((near, k, false)),
            ..base(format!("verlet, far pairs every {k} steps, held (near {near} d)"))
        });
        specs.push(ModelSpec {
            integrator: IntegratorKind::Overdamped,
            dt_factor: 1.25,
            far: Some((near, k, true)),
            ..base(format!("overdamped, 1.25× dt, far pairs every {k} steps, extrapolated (near {near} d)"))
        });
    }
    specs.push(ModelSpec {
        demagnetisation: true,
        base_steps: prm.mutual_steps,
        ..base("verlet, fixed dipoles with demagnetisation".into())
    });
    specs.push(ModelSpec {
        demagnetisation: true,
        mutual: true,
        base_steps: prm.mutual_steps,
        ..base("verlet, mutual dipoles with demagnetisation".into())
    });
    specs.push(ModelSpec { mutual: true, base_steps: prm.mutual_steps, ..base("verlet, mutual dipoles (paper's law)".into()) });
    let total = specs.len() as u64 + 1;
    let mut runs = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        progress("models", k as u64, total);
        runs.push(model_run(scene, &guard, spec, (prm.model_steps / prm.samples.max(1)).max(1))?);
    }
    progress("models", specs.len() as u64, total);
    let n = runs[0].final_state.as_ref().map_or(1, |p| p.len());
    let is_seed = |r: &ModelRun| r.spec.label.starts_with("verlet reference");
    let sigma = {
        let refs: Vec<&ModelRun> = runs.iter().filter(|r| is_seed(r)).collect();
        spread(&refs, n)
    };
    // Each run against the velocity-Verlet run from its seed and law: the demagnetised mutual
    // run against the demagnetised fixed run, every other run against seed 1's reference.
    let base_of = |r: &ModelRun| -> Option<usize> {
        if r.spec.mutual && r.spec.demagnetisation {
            runs.iter().position(|b| b.spec.demagnetisation && !b.spec.mutual)
        } else if is_seed(r) && r.spec.seed == runs[0].spec.seed {
            None
        } else {
            Some(0)
        }
    };
    let scores: Vec<(Option<String>, Option<Score>)> = runs
        .iter()
        .map(|r| match base_of(r) {
            Some(b) => (Some(runs[b].spec.label.clone()), score(r, &runs[b], &sigma, n)),
            None => (None, None),
        })
        .collect();
    let threshold = runs
        .iter()
        .zip(&scores)
        .filter(|(r, _)| is_seed(r))
        .filter_map(|(_, (_, s))| s.as_ref().map(|s| s.max))
        .fold(f64::INFINITY, f64::min);
    for (r, (against, sc)) in runs.iter_mut().zip(scores) {
        r.within_spread =
            sc.as_ref().filter(|_| !is_seed(r) && threshold.is_finite()).map(|s| s.max <= threshold && r.stopped.is_none());
        r.against = against;
        r.score = sc;
    }
    let reference = &runs[0];
    let mut cutoff_errors = Vec::new();
    let mut mutual_checks = Vec::new();
    let mut cuts = prm.cutoffs.clone();
    if !cuts.contains(&4.0) {
        cuts.push(4.0);
    }
    if let Some(p0) = &reference.initial_state {
        cutoff_errors.extend(cutoff_errors_of(scene, p0, "initial", &cuts));
        for demag in [false, true] {
            mutual_checks.push(mutual_check(scene, p0, "initial", demag));
        }
    }
    if let Some(p1) = &reference.final_state {
        cutoff_errors.extend(cutoff_errors_of(scene, p1, "final", &cuts));
        for demag in [false, true] {
            mutual_checks.push(mutual_check(scene, p1, "final", demag));
        }
    }
    progress("models", total, total);
    let spread_final = sigma
        .last()
        .map(|sd| compared(&Metrics::default(), n).iter().zip(sd).map(|((name, _, _), sd)| (name.to_string(), *sd)).collect())
        .unwrap_or_default();
    Ok(Models { runs, cutoff_errors, mutual_checks, threshold, spread_final })
}

fn cutoff_errors_of(scene: &Scene, p: &Particles, name: &'static str, cuts: &[f64]) -> Vec<CutoffError> {
    cutoff_errors(scene, p, name, cuts)
}

/// Everything the study found.
#[derive(Clone, Debug, Serialize)]
pub struct Study {
    pub scene: String,
    pub params: StudyParams,
    pub material: Material,
    pub guard_speed_bound_m_s: f64,
    pub guard_chatter_steps: u32,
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
/// from the same start (`examples/dem_paper_8ms.rs` writes these; the DEM page charts them).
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
    let json = serde_json::to_string_pretty(&runs).map_err(|e| Error::External(e.to_string()))?;
    crate::io::write_atomic(path, json.as_bytes())?;
    Ok(runs)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_whole_test_record_keeps_one_run_per_model_and_start() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dem/paper_8ms.json");
        let run = |model: &str, seed: u64, wall_s: f64| WholeTestRun {
            model: model.into(),
            seed,
            steps: 500_000,
            wall_s,
            score: Some(1.0),
            threshold: 2.5,
            within_spread: true,
            worst: "w".into(),
            date: "d".into(),
            machine: "m".into(),
        };
        record_whole_test_run(&path, run("b", 2, 1.0)).unwrap();
        record_whole_test_run(&path, run("a", 1, 2.0)).unwrap();
        let all = record_whole_test_run(&path, run("b", 2, 3.0)).unwrap();
        assert_eq!(all, vec![run("a", 1, 2.0), run("b", 2, 3.0)]);
        std::fs::write(&path, "{").unwrap();
        let e = record_whole_test_run(&path, run("a", 1, 2.0)).unwrap_err().to_string();
        assert!(e.contains("paper_8ms.json") && e.contains("not a list of whole-test runs"), "{e}");
    }

    use super::*;

    fn paper() -> Scene {
        Scene::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/dem/paper.toml")).unwrap()
    }

    /// `start_shift_m` moves sphere 0 of the start along x by that much and nothing else, and
    /// the run goes on from there.
    #[test]
    fn a_shifted_start_moves_sphere_zero_alone() {
        let scene = paper();
        let guard = study_guard(&scene, &Material::of(&scene), 10.0);
        let plain = ModelSpec::verlet("plain".into(), &scene, 1, 20);
        let shift = 1e-9;
        let moved = ModelSpec { start_shift_m: shift, ..plain.clone() };
        let (a, b) = (model_run(&scene, &guard, &plain, 10).unwrap(), model_run(&scene, &guard, &moved, 10).unwrap());
        let (pa, pb) = (a.initial_state.unwrap(), b.initial_state.unwrap());
        assert_eq!(pb.x[0][0], pa.x[0][0] + shift);
        assert_eq!((&pb.x[1], &pb.x[2], &pb.x[0][1..]), (&pa.x[1], &pa.x[2], &pa.x[0][1..]));
        assert_eq!((a.steps_done, b.steps_done), (20, 20));
        assert!(b.stopped.is_none());
    }

    #[test]
    fn a_chain_is_stable_well_below_its_estimate_and_not_far_above() {
        let scene = paper();
        let mat = Material::of(&scene);
        let guard = study_guard(&scene, &mat, 10.0);
        let law = scene.inter.contact;
        let est = mat.chain_limits(&law, 4, false);
        let make = || chain_system(&scene, 4, false, law, mat.v_ref, 1);
        assert!(probe(make(), IntegratorKind::Verlet, 0.5 * est.verlet_stable_s, 1000, &guard).stable);
        assert!(!probe(make(), IntegratorKind::Verlet, 2.0 * est.verlet_stable_s, 1000, &guard).stable);
        assert!(probe(make(), IntegratorKind::Overdamped, 0.5 * est.overdamped_stable_s, 1000, &guard).stable);
        assert!(!probe(make(), IntegratorKind::Overdamped, 2.0 * est.overdamped_stable_s, 1000, &guard).stable);
    }
}
