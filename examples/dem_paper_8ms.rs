//! The paper's whole 8 ms test (500 000 steps of 1.6e-8 s, 6-diameter cutoff): the split model
//! (far pairs every K steps, near radius NEAR diameters; defaults 32 and 1.5) on seed 1, then plain
//! velocity Verlet on seeds 1..=SEEDS (default 3). Prints each run's wall time and the split
//! run's score against plain seed 1 beside the seed-to-seed threshold (as `dem study` scores).
//! HOLD=constant holds the far sum instead of extrapolating it; K=0 sums every pair every step.
//! INTEGRATOR (verlet, overdamped, overdamped-implicit, overdamped-implicit-heun,
//! overdamped-implicit-bdf2, overdamped-implicit-adaptive), FACTOR (× the
//! paper's dt), SKIN (the lists' skin, diameters) and SEED (its start, scored against the plain
//! run from the same start) choose the first run. SHIFT (m) moves sphere 0 of the first run's
//! start along x: with K=0, a plain run from a start moved by a hair, scored against the run
//! from the unmoved start (the chaos of the scene, against which a model's error is measured).
//! The plain runs' metrics are kept
//! in `target/dem_8ms_plain_<seed>_<steps>.json` and read back on later runs.
//! Each scored run of the whole test (SEEDS > 1, STEPS left at the scene's) is also recorded in
//! `reports/dem/paper_8ms.json`, one entry per
//! model and start, which the DEM page of `mrbench report` charts as wall time against score.
//! `cargo run --release --example dem_paper_8ms`; env K, NEAR, HOLD, INTEGRATOR, FACTOR, SKIN, SEED,
//! SEEDS, STEPS, SHIFT, TOL (the adaptive integrator's error per substep, a fraction of R).
use mrbench::dem::scene::{IntegratorKind, Scene};
use mrbench::dem::study::{self, Material, ModelRun, ModelSpec, WholeTestRun};

#[path = "common/mod.rs"]
mod common;
use common::{env, env_opt};

fn main() {
    let scene = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    // SKIN (diameters) sets the lists' skin of the first run only (steps of the implicit
    // model may move a sphere by up to half of it).
    let skin: Option<f64> = env_opt("SKIN");
    let (k, near, seeds, steps): (u32, f64, u64, u64) =
        (env("K", 32), env("NEAR", 1.5), env("SEEDS", 3), env("STEPS", scene.steps));
    let linear = env("HOLD", "linear".to_string()) != "constant";
    let kind = IntegratorKind::parse(&env("INTEGRATOR", "verlet".to_string())).expect("INTEGRATOR");
    let factor: f64 = env("FACTOR", 1.0);
    // SEED: the first run's start; it is scored against the plain run from the same start.
    let seed: u64 = env("SEED", 1);
    let guard = study::study_guard(&scene, &Material::of(&scene), 10.0);
    let spec = |label: String, seed: u64, far: Option<(f64, u32, bool)>| ModelSpec {
        far,
        ..ModelSpec::verlet(label, &scene, seed, steps)
    };
    let every = steps / 20;
    let mut runs: Vec<ModelRun> = Vec::new();
    let hold = if linear { "extrapolated" } else { "held" };
    let shift: f64 = env("SHIFT", 0.0);
    let moved = if shift != 0.0 { format!(", sphere 0 moved {shift:e} m") } else { String::new() };
    // TOL: the adaptive integrator's error per substep, a fraction of R.
    let tol: Option<f64> = env_opt("TOL");
    let moved = match (kind, tol) {
        (IntegratorKind::OverdampedImplicitAdaptive, t) => {
            format!(", tol {:e} R{moved}", t.unwrap_or(mrbench::dem::integrate::AdaptiveHeun::DEFAULT_TOL))
        }
        _ => moved,
    };
    let first = if k == 0 {
        ModelSpec {
            integrator: kind,
            dt_factor: factor,
            ..spec(format!("{}, {factor}× dt{moved}, seed {seed}", kind.name()), seed, None)
        }
    } else {
        ModelSpec {
            integrator: kind,
            dt_factor: factor,
            ..spec(
                format!("{}, {factor}× dt, far every {k} steps {hold} (near {near} d){moved}, seed {seed}", kind.name()),
                seed,
                Some((near, k, linear)),
            )
        }
    };
    let mut specs = vec![ModelSpec { skin_diameters: skin, start_shift_m: shift, tolerance: tol, ..first }];
    specs.extend((1..=seeds).map(|s| spec(format!("verlet, seed {s}"), s, None)));
    for sp in &specs {
        let cache = std::path::PathBuf::from(format!("target/dem_8ms_plain_{}_{steps}.json", sp.seed));
        let plain = sp.far.is_none()
            && sp.integrator == IntegratorKind::Verlet
            && sp.dt_factor == 1.0
            && sp.skin_diameters.is_none()
            && sp.start_shift_m == 0.0;
        let cached: Option<Vec<mrbench::dem::analysis::Metrics>> =
            if plain { std::fs::read_to_string(&cache).ok().and_then(|t| serde_json::from_str(&t).ok()) } else { None };
        let r = match cached {
            Some(series) => {
                let mut r = study::model_run(&scene, &guard, &ModelSpec { base_steps: 0, ..sp.clone() }, every).expect("run");
                r.steps_done = series.last().map_or(0, |m| m.step);
                r.series = series;
                r.wall_s = f64::NAN;
                r
            }
            None => study::model_run(&scene, &guard, sp, every).expect("run"),
        };
        if plain && r.stopped.is_none() && !r.wall_s.is_nan() {
            let _ = std::fs::write(&cache, serde_json::to_string(&r.series).unwrap());
        }
        let last = r.series.last().expect("metrics");
        println!(
            "{:55} {:>7} steps in {:7.1} s ({:6.0} steps/s){}: contacts {}, clusters {}, largest {}, P2 {:.4}, wall-to-wall {:.4}",
            sp.label,
            r.steps_done,
            r.wall_s,
            r.steps_done as f64 / r.wall_s,
            r.substeps.map_or(String::new(), |[k, again]| format!(", {k} substeps ({again} taken again)"))
                + &r.stopped.as_ref().map_or(String::new(), |s| format!(" STOPPED {s}")),
            last.contacts,
            last.clusters,
            last.largest_cluster,
            last.bond_order_p2,
            last.wall_to_wall_fraction
        );
        runs.push(r);
    }
    let n = runs[1].final_state.as_ref().map_or(1, |p| p.len());
    let refs: Vec<&ModelRun> = runs[1..].iter().collect();
    let sigma = study::spread(&refs, n);
    let base = runs[1..].iter().find(|r| r.spec.seed == seed).expect("SEED among 1..=SEEDS");
    let seed_scores: Vec<f64> = runs[1..]
        .iter()
        .filter(|r| r.spec.seed != seed)
        .filter_map(|r| study::score(r, base, &sigma, n))
        .map(|s| s.max)
        .collect();
    let threshold = seed_scores.iter().copied().fold(f64::INFINITY, f64::min);
    // A run that stopped is not a match, whatever its samples before the stop scored.
    let scored = study::score(&runs[0], base, &sigma, n);
    match (&scored, &runs[0].stopped) {
        (Some(s), stopped) => println!(
            "first run against plain seed {seed}: score {:.3} over {} samples (worst: {}); seeds' scores {:?}, threshold {:.3}: {}",
            s.max,
            s.samples,
            s.worst,
            seed_scores,
            threshold,
            match stopped {
                Some(_) => "stopped, so not a match",
                None if s.max <= threshold => "within the spread",
                None => "outside the spread",
            }
        ),
        (None, _) => println!("first run against plain seed {seed}: stopped before its first sample, not scored"),
    }
    // The scored run goes into the record the DEM page charts (wall time against score), when
    // there were other starts to make the threshold and it ran the whole test (a shorter run
    // would replace the whole test's entry for its model and start).
    if threshold.is_finite() && !runs[0].wall_s.is_nan() && steps == scene.steps {
        let first = &runs[0];
        let model = first.spec.label.trim_end_matches(&format!(", seed {seed}")).to_string();
        let record = WholeTestRun {
            model,
            seed,
            steps,
            wall_s: first.wall_s,
            score: if first.stopped.is_some() { None } else { scored.as_ref().map(|s| s.max) },
            threshold,
            within_spread: first.stopped.is_none() && scored.as_ref().is_some_and(|s| s.max <= threshold),
            worst: first.stopped.clone().or_else(|| scored.as_ref().map(|s| s.worst.clone())).unwrap_or_default(),
            date: chrono::Utc::now().format("%Y-%m-%d").to_string(),
            machine: mrbench::report::machine(),
        };
        let path = std::path::Path::new("reports/dem/paper_8ms.json");
        match study::record_whole_test_run(path, record) {
            Ok(all) => println!("recorded in {} ({} runs)", path.display(), all.len()),
            Err(e) => eprintln!("not recorded: {e}"),
        }
    }
}
