use super::*;

/// One model of the scene for the model-choice comparison.
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    /// The corrected pair model (fixed moments times the exact two-sphere factors over the
    /// default range, `pair_correction::DEFAULT_OUT_DIAMETERS`).
    #[serde(default)]
    pub corrected: bool,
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
            corrected: false,
        }
    }
}

/// A model run: its metric series at the common sample times, its cost and its score.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelRun {
    pub spec: ModelSpec,
    pub dt_s: f64,
    pub steps_done: u64,
    pub wall_s: f64,
    /// Wall time per millisecond of simulated time, s.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub wall_s_per_ms: f64,
    pub stopped: Option<String>,
    #[serde(skip)]
    pub series: Vec<Metrics>,
    /// Dipole pair terms evaluated per simulated ms (force loops, and each mutual iteration's
    /// field loop): the cost without the machine's load in it.
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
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

/// The scene of `spec`, its corrected pair model's table included.
pub(super) fn model_scene(scene: &Scene, spec: &ModelSpec) -> Result<Scene> {
    let mut sc = point_dipole_scene(scene, spec);
    if spec.corrected {
        sc.inter.corrected = Some(sc.corrected_model().map_err(|e| Error::solver("the corrected pair model's table", e))?);
    }
    Ok(sc)
}

/// The scene of `spec` without its corrected pair model.
pub(super) fn point_dipole_scene(scene: &Scene, spec: &ModelSpec) -> Scene {
    let mut sc = scene.clone();
    sc.inter.cutoff = spec.cutoff_diameters.map(|c| c * 2.0 * scene.radius);
    sc.cutoff_diameters = spec.cutoff_diameters;
    if spec.demagnetisation {
        sc.inter.sphere.demag = Demagnetisation::Sphere;
    }
    if spec.mutual {
        sc.inter.dipoles = DipoleModel::Mutual(MutualParams { tol: 1e-6, max_iter: 500, relaxation: 0.5, anderson: 0 });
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
    let sc = model_scene(scene, spec)?;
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
#[derive(Clone, Debug, Serialize, Deserialize)]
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

/// The model-choice study's results.
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    specs.push(ModelSpec { corrected: true, ..base("verlet, corrected pair model (exact two-sphere factors to 2.5 d)".into()) });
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
