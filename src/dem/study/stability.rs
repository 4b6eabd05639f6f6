use super::*;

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
    let mut sys = System::new(p, sbox, inter).expect("fixed dipoles need no solve");
    sys.set_chatter_band(scene.chatter_band());
    sys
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

pub(super) fn max_speed(p: &Particles) -> f64 {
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
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StabilityRow {
    pub sweep: String,
    pub spheres: usize,
    pub walls: bool,
    pub kn_n_per_m: f64,
    pub xi: f64,
    pub integrator: String,
    pub largest_stable_s: f64,
    pub smallest_unstable_s: Option<f64>,
    pub trip: Option<Trip>,
    /// [`ModeLimits`] of the chain: the stability limit, and the chatter (verlet) or
    /// sign-alternation (overdamped) onset.
    pub estimate_stable_s: f64,
    pub estimate_chatter_s: f64,
    /// The rule-of-thumb estimate the sweep is set against: √(m/k_n) (verlet, long chain
    /// undamped), 2γ/(4k_n) (overdamped).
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
            sweep: sweep.to_string(),
            spheres: n,
            walls,
            kn_n_per_m: kn,
            xi,
            integrator: kind.name().to_string(),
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
