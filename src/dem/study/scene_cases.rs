use super::*;

/// A run of the paper's scene with the guard watching but not stopping on chatter or speed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SceneCase {
    pub label: String,
    pub integrator: String,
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
    sys.compute_forces(integ.terms())
        .map_err(|e| Error::solver(format!("{}: the forces at the start", scene.path.display()), e))?;
    let mut case = SceneCase {
        label: format!("{}, ξ = {xi}, {dt_factor}× dt", kind.name()),
        integrator: kind.name().to_string(),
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
