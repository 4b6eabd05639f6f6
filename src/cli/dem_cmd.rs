//! `mrbench dem pair | run | export-lammps | study`.

use super::output::{Table, emit};
use super::output::{note, out_dir, progress};
use super::{Common, DemCommand, DemExportArgs, DemRunArgs, DemStudyArgs, DemWholeTestArgs, EXIT_CHECK_FAILED};
use crate::dem::analysis::Metrics;
use crate::dem::lammps;
use crate::dem::lammps_files;
use crate::dem::run::{self, Overrides};
use crate::dem::scene::{IntegratorKind, Scene};
use crate::error::{Error, Result};
use serde::Serialize;
use std::process::ExitCode;

pub fn run(c: &Common, d: DemCommand) -> Result<ExitCode> {
    match d {
        DemCommand::Pair(a) => super::dem_pair::pair(c, a),
        DemCommand::PairError(a) => super::dem_pair::pair_error(c, a),
        DemCommand::Run(a) => run_scene(c, a),
        DemCommand::ExportLammps(a) => export_lammps(c, a),
        DemCommand::Study(a) => study(c, a),
        DemCommand::WholeTest(a) => whole_test(c, a),
        DemCommand::Shear(a) => super::dem_shear::shear(c, a),
        DemCommand::ShearStability(a) => super::dem_shear::stability(c, a),
    }
}

#[derive(Serialize)]
struct RunOut<'a> {
    scene: String,
    integrator: &'static str,
    dt_s: f64,
    steps: u64,
    particles: usize,
    seed: Option<u64>,
    wall_s: f64,
    steps_per_s: f64,
    pair_evaluations_per_s: f64,
    list_builds: usize,
    /// The step limits on the start's contacts and on the last step's.
    stable_step_estimates: crate::dem::integrate::StepEstimates,
    stable_step_estimates_end: crate::dem::integrate::StepEstimates,
    stopped: Option<String>,
    final_metrics: &'a Metrics,
}

fn run_scene(c: &Common, a: DemRunArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    let ov = Overrides {
        steps: a.steps,
        dt: a.dt,
        integrator: a
            .integrator
            .as_deref()
            .map(IntegratorKind::parse)
            .transpose()
            .map_err(|e| Error::Usage(format!("--integrator: {e}")))?,
        seed: a.seed,
    };
    let out = out_dir(c, "dem");
    let folder = crate::run_folder::RunFolder::begin(&out, "dem run")?;
    let steps = ov.steps.unwrap_or(scene.steps);
    let pb = progress(c, steps, "dem run");
    let mut dumps = lammps_files::DumpWriter::new(&out.join("dump.lammpstrj"))?;
    let mut bar = |done: u64, _total: u64| pb.set_position(done);
    let res = run::run(&scene, &ov, &mut bar, &mut |step, sys| dumps.frame(step, sys))?;
    pb.finish_and_clear();
    dumps.finish()?;
    run::write_metrics_csv(&out.join("metrics.csv"), &res.metrics)?;
    let gap = scene.contact_gap;
    crate::report::dem_page::snapshot_pngs(&out, &scene.sbox, &res.initial_state, gap, "initial", "start")?;
    let end = format!("after {} steps ({:.3} ms)", res.steps_done, res.steps_done as f64 * res.dt * 1e3);
    crate::report::dem_page::snapshot_pngs(&out, &scene.sbox, &res.final_state, gap, "final", &end)?;
    let last = res.metrics.last().expect("a run has its initial metrics");
    let o = RunOut {
        scene: a.scene.display().to_string(),
        integrator: res.integrator.name(),
        dt_s: res.dt,
        steps: res.steps_done,
        particles: res.final_state.len(),
        seed: ov.seed.or(scene.seed()),
        wall_s: res.wall_s,
        steps_per_s: res.steps_per_s,
        pair_evaluations_per_s: res.pair_evaluations_per_s,
        list_builds: res.list_builds,
        stable_step_estimates: res.estimates,
        stable_step_estimates_end: res.final_estimates,
        stopped: res.stopped.as_ref().map(|e| e.to_string()),
        final_metrics: last,
    };
    let json = serde_json::to_vec_pretty(&o).map_err(|e| Error::encode("run.json", e))?;
    crate::io::write_atomic(&out.join("run.json"), &json)?;
    let mut t = Table::new(&["step", "time_s", "contacts", "clusters", "largest", "P2", "wall-to-wall", "isolated"]);
    for m in &res.metrics {
        t.row(vec![
            m.step.to_string(),
            format!("{:.3e}", m.time_s),
            m.contacts.to_string(),
            m.clusters.to_string(),
            m.largest_cluster.to_string(),
            format!("{:.3}", m.bond_order_p2),
            format!("{:.3}", m.wall_to_wall_fraction),
            format!("{:.3}", m.isolated_fraction),
        ]);
    }
    folder.finish()?;
    emit(c.format, &o, &t)?;
    note(
        c,
        &format!(
            "{} steps in {:.2} s ({:.0} steps/s, {:.3e} pair evaluations/s); outputs in {}",
            res.steps_done,
            res.wall_s,
            res.steps_per_s,
            res.pair_evaluations_per_s,
            out.display()
        ),
    );
    if let Some(e) = &res.stopped {
        eprintln!("mrbench dem run: stopped: {e}");
        return Ok(ExitCode::from(EXIT_CHECK_FAILED));
    }
    // With the guard off nothing stops a run that leaves the numbers; its end is then no
    // result, and the run fails as an unstable one does (its outputs are written to look at).
    let energies = [("kinetic", last.kinetic_energy_j), ("magnetic", last.magnetic_energy_j), ("elastic", last.elastic_energy_j)];
    if let Some((what, e)) = energies.iter().find(|(_, e)| !e.is_finite()) {
        let why = match scene.guard.enabled {
            false => "the guard is off (guard.enabled = false), so no step stopped the run where it went",
            true => "the guard checks positions, velocities and forces, which stayed finite",
        };
        eprintln!("mrbench dem run: the end is not a number: its {what} energy is {e} after {} steps; {why}", res.steps_done);
        return Ok(ExitCode::from(EXIT_CHECK_FAILED));
    }
    Ok(ExitCode::SUCCESS)
}

fn export_lammps(c: &Common, a: DemExportArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    if let Some(spec) = scene.shear {
        use crate::dem::shear::{lammps as shear_lammps, setup};
        let (p, layer) = setup::start(&scene, &spec, a.seed)?;
        let mut run = shear_lammps::ShearDeck::of(&scene, &spec)?;
        if let Some(n) = a.steps {
            // --steps: the shear's steps, with none at rest (0: the forces with the top moving)
            (run.rest_steps, run.shear_steps, run.dump_every) = (0, n, a.dump_every.unwrap_or(n.max(1)));
        }
        let dir = out_dir(c, "dem-lammps");
        let seed = a.seed.or(scene.seed());
        shear_lammps::export(&scene, &spec, &p, &layer, &dir, &run, seed)?;
        note(c, &format!("wrote {0}/in.deck and {0}/start.data; run: cd {0} && lmp -in in.deck", dir.display()));
        return Ok(ExitCode::SUCCESS);
    }
    let sys = run::build(&scene, a.seed)?;
    let mut opts = lammps::DeckOptions::steps(&scene, a.steps.unwrap_or(scene.steps));
    if let Some(d) = a.dump_every {
        opts.dump_every = d;
    }
    let dir = out_dir(c, "dem-lammps");
    let seed = a.seed.or(scene.seed());
    let out = lammps::export(&scene, &sys.p, &dir, &opts, seed)?;
    note(c, &format!("wrote {} and {}; run: cd {} && lmp -in in.deck", out.deck.display(), out.data.display(), dir.display()));
    Ok(ExitCode::SUCCESS)
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.3e}"))
}

fn study(c: &Common, a: DemStudyArgs) -> Result<ExitCode> {
    use crate::dem::study::{self, StudyParams};
    let path = a.scene.clone().unwrap_or_else(|| c.root.join("reference/dem/paper.toml"));
    let scene = Scene::read(&path)?;
    let mut prm = if a.quick { StudyParams::quick() } else { StudyParams::full() };
    if let Some(n) = a.model_steps {
        prm.mutual_steps = prm.mutual_steps.min(n);
        prm.model_steps = n;
    }
    if let Some(n) = a.probe_steps {
        prm.probe_steps = n;
    }
    let out = out_dir(c, "dem");
    let folder = crate::run_folder::RunFolder::begin(&out, "dem study")?;
    let pb = progress(c, 1, "dem study");
    let mut bar = |what: &str, done: u64, total: u64| {
        pb.set_message(what.to_string());
        pb.set_length(total);
        pb.set_position(done);
    };
    let s = study::run_study(&scene, &prm, &mut bar)?;
    pb.finish_and_clear();
    let json = serde_json::to_vec_pretty(&s).map_err(|e| Error::encode("study.json", e))?;
    crate::io::write_atomic(&out.join("study.json"), &json)?;
    crate::io::write_csv(&out.join("stability.csv"), s.stability.iter())?;
    #[derive(Serialize)]
    struct SceneCsv<'a> {
        case: &'a str,
        integrator: &'a str,
        xi: f64,
        dt_factor: f64,
        dt_s: f64,
        steps: u64,
        steps_done: u64,
        first_trip: &'a str,
        first_trip_step: Option<u64>,
        ended_early: bool,
        chattering_max: usize,
        chattering_ever: usize,
        max_speed_m_s: f64,
        contacts: usize,
        clusters: usize,
        largest_cluster: usize,
        wall_s: f64,
    }
    crate::io::write_csv(
        &out.join("scene.csv"),
        s.scene_cases.iter().map(|r| SceneCsv {
            case: &r.label,
            integrator: &r.integrator,
            xi: r.xi,
            dt_factor: r.dt_factor,
            dt_s: r.dt_s,
            steps: r.steps,
            steps_done: r.steps_done,
            first_trip: r.first_trip.map_or("", |t| t.name()),
            first_trip_step: r.first_trip_step,
            ended_early: r.ended_early,
            chattering_max: r.chattering_max,
            chattering_ever: r.chattering_ever,
            max_speed_m_s: r.max_speed_m_s,
            contacts: r.final_metrics.contacts,
            clusters: r.final_metrics.clusters,
            largest_cluster: r.final_metrics.largest_cluster,
            wall_s: r.wall_s,
        }),
    )?;
    #[derive(Serialize)]
    struct ModelCsv<'a> {
        model: &'a str,
        integrator: &'a str,
        dt_s: f64,
        cutoff_diameters: Option<f64>,
        mutual: bool,
        demagnetisation: bool,
        seed: u64,
        steps_done: u64,
        simulated_s: f64,
        wall_s: f64,
        wall_s_per_ms: f64,
        pair_evaluations_per_ms: f64,
        against: &'a str,
        score_max: Option<f64>,
        score_rms: Option<f64>,
        within_spread: Option<bool>,
        worst: &'a str,
        stopped: &'a str,
    }
    crate::io::write_csv(
        &out.join("models.csv"),
        s.models.runs.iter().map(|r| ModelCsv {
            model: &r.spec.label,
            integrator: r.spec.integrator.name(),
            dt_s: r.dt_s,
            cutoff_diameters: r.spec.cutoff_diameters,
            mutual: r.spec.mutual,
            demagnetisation: r.spec.demagnetisation,
            seed: r.spec.seed,
            steps_done: r.steps_done,
            simulated_s: r.steps_done as f64 * r.dt_s,
            wall_s: r.wall_s,
            wall_s_per_ms: r.wall_s_per_ms,
            pair_evaluations_per_ms: r.pair_evaluations_per_ms,
            against: r.against.as_deref().unwrap_or(""),
            score_max: r.score.as_ref().map(|s| s.max),
            score_rms: r.score.as_ref().map(|s| s.rms),
            within_spread: r.within_spread,
            worst: r.score.as_ref().map_or("", |s| s.worst.as_str()),
            stopped: r.stopped.as_deref().unwrap_or(""),
        }),
    )?;
    {
        // model, then the columns of `run::write_metrics_csv`.
        let p = out.join("model_series.csv");
        let mut text = String::new();
        for r in &s.models.runs {
            let bytes = crate::io::csv_bytes(&p.display().to_string(), &r.series)?;
            for (k, line) in String::from_utf8_lossy(&bytes).lines().enumerate() {
                if k == 0 {
                    if text.is_empty() {
                        text.push_str(&format!("model,{line}\n"));
                    }
                    continue;
                }
                text.push_str(&format!("\"{}\",{line}\n", r.spec.label.replace('"', "\"\"")));
            }
        }
        crate::io::write_atomic(&p, text.as_bytes())?;
    }
    crate::io::write_csv(&out.join("cutoff_errors.csv"), s.models.cutoff_errors.iter())?;
    let reference = &s.models.runs[0];
    for (name, p) in
        [("configuration_initial.csv", &reference.initial_state), ("configuration_final.csv", &reference.final_state)]
    {
        if let Some(p) = p {
            crate::io::write_atomic(&out.join(name), study::configuration_csv(p, &scene.sbox, scene.contact_gap).as_bytes())?;
        }
    }
    run::write_metrics_csv(&out.join("metrics.csv"), &reference.series)?;

    let mut t = Table::new(&["study", "case", "dt stable, s", "dt unstable, s", "trip", "estimate, s", "chatter est., s"]);
    for r in &s.stability {
        t.row(vec![
            r.sweep.clone(),
            format!("{} n={} {} kn={} ξ={}", r.integrator, r.spheres, if r.walls { "walls" } else { "free" }, r.kn_n_per_m, r.xi),
            format!("{:.3e}", r.largest_stable_s),
            fmt_opt(r.smallest_unstable_s),
            r.trip.map_or("".into(), |t| t.name().to_string()),
            format!("{:.3e}", r.estimate_stable_s),
            format!("{:.3e}", r.estimate_chatter_s),
        ]);
    }
    for r in &s.scene_cases {
        t.row(vec![
            "paper scene".into(),
            r.label.clone(),
            format!("{:.3e}", r.dt_s),
            String::new(),
            match (r.first_trip, r.first_trip_step) {
                (Some(k), Some(st)) => format!("{} at step {st}{}", k.name(), if r.ended_early { ", ended" } else { "" }),
                _ => "clean".into(),
            },
            format!("chattering ever {}", r.chattering_ever),
            format!("max speed {:.3e}", r.max_speed_m_s),
        ]);
    }
    for r in &s.models.runs {
        t.row(vec![
            "model".into(),
            r.spec.label.clone(),
            format!("{:.3e}", r.dt_s),
            String::new(),
            // The reason can be a paragraph: it follows the table, so the column stays narrow.
            if r.stopped.is_some() { "stopped (below)".into() } else { String::new() },
            format!("{:.2} s wall, {:.3e} pairs/ms", r.wall_s, r.pair_evaluations_per_ms),
            match (&r.score, r.within_spread) {
                (Some(z), Some(w)) => format!("score {:.2} ({})", z.max, if w { "within" } else { "outside" }),
                (Some(z), None) => format!("score {:.2} (a seed)", z.max),
                _ => "—".into(),
            },
        ]);
    }
    emit(c.format, &s, &t)?;
    if c.format == super::output::Format::Table {
        for r in s.models.runs.iter().filter(|r| r.stopped.is_some()) {
            println!("{} stopped: {}", r.spec.label, r.stopped.as_deref().unwrap_or(""));
        }
    }
    folder.finish()?;
    note(
        c,
        &format!(
            "dem study in {:.1} s; a model is within the spread when its score ≤ {:.2} (the smallest score of a change of seed); outputs in {}",
            s.wall_s,
            s.models.threshold,
            out.display()
        ),
    );
    Ok(ExitCode::SUCCESS)
}

fn whole_test(c: &Common, a: DemWholeTestArgs) -> Result<ExitCode> {
    use crate::dem::study::{self, WholeTestParams};
    let path = a.scene.clone().unwrap_or_else(|| c.root.join("reference/dem/paper.toml"));
    let scene = Scene::read(&path)?;
    let integrator = IntegratorKind::parse(&a.integrator).map_err(|e| Error::Usage(format!("--integrator: {e}")))?;
    if !(a.dt_factor.is_finite() && a.dt_factor > 0.0) {
        return Err(Error::Usage(format!("--dt-factor: expected a positive number, found {}", a.dt_factor)));
    }
    if a.far_every > 0 && !(a.near.is_finite() && a.near >= 1.0) {
        return Err(Error::Usage(format!(
            "--near: expected a finite number of diameters ≥ 1, found {}: below one diameter no pair of spheres that do not overlap is near",
            a.near
        )));
    }
    let out = out_dir(c, "dem");
    let p = WholeTestParams {
        integrator,
        dt_factor: a.dt_factor,
        far: (a.far_every > 0).then_some((a.near, a.far_every, !a.hold_constant)),
        corrected: a.corrected,
        skin_diameters: a.skin,
        shift_m: a.shift,
        tolerance: a.tol,
        seed: a.seed,
        seeds: a.seeds,
        steps: a.steps.unwrap_or(scene.steps),
        cache: Some(out.join("whole-test-cache")),
        machine: crate::report::machine(),
    };
    let pb = progress(c, 1 + a.seeds, "whole test");
    let done = |r: &study::ModelRun| {
        pb.inc(1);
        let last = r.series.last();
        let time = if r.wall_s.is_nan() { "cached".to_string() } else { format!("{:.1} s", r.wall_s) };
        pb.suspend(|| {
            note(
                c,
                &format!(
                    "{}: {} steps ({time}){}; contacts {}, largest cluster {}, P2 {:.4}, wall-to-wall {:.4}",
                    r.spec.label,
                    r.steps_done,
                    r.stopped.as_ref().map_or(String::new(), |s| format!(", STOPPED {s}")),
                    last.map_or(0, |m| m.contacts),
                    last.map_or(0, |m| m.largest_cluster),
                    last.map_or(f64::NAN, |m| m.bond_order_p2),
                    last.map_or(f64::NAN, |m| m.wall_to_wall_fraction),
                ),
            )
        });
    };
    let w = study::whole_test(&scene, &p, &done)?;
    pb.finish_and_clear();
    let verdict = match (&w.score, &w.runs[0].stopped) {
        (Some(s), None) if s.max <= w.threshold => {
            format!("score {:.3}, within the spread (threshold {:.3})", s.max, w.threshold)
        }
        (Some(s), None) => format!("score {:.3}, outside the spread (threshold {:.3}; worst: {})", s.max, w.threshold, s.worst),
        (_, Some(why)) => format!("stopped ({why}), so not a match"),
        (None, None) => "no sample to score".to_string(),
    };
    let mut t = Table::new(&["run", "steps", "wall (s)", "score"]);
    for (k, r) in w.runs.iter().enumerate() {
        let score = if k == 0 { w.score.as_ref().map_or("—".into(), |s| format!("{:.3}", s.max)) } else { String::new() };
        t.row(vec![r.spec.label.clone(), r.steps_done.to_string(), format!("{:.1}", r.wall_s), score]);
    }
    #[derive(Serialize)]
    struct Out<'a> {
        model: &'a str,
        score: Option<f64>,
        threshold: f64,
        seed_scores: &'a [f64],
        verdict: &'a str,
    }
    let o = Out {
        model: &w.runs[0].spec.label,
        score: w.score.as_ref().map(|s| s.max),
        threshold: w.threshold,
        seed_scores: &w.seed_scores,
        verdict: &verdict,
    };
    emit(c.format, &o, &t)?;
    note(c, &format!("{}: {verdict}", w.runs[0].spec.label));
    if let Some(record) = w.record {
        let file = out.join("paper_8ms.json");
        let folder = crate::run_folder::RunFolder::begin(&out, "dem whole-test")?;
        let all = study::record_whole_test_run(&file, record)?;
        folder.finish()?;
        note(c, &format!("recorded in {} ({} runs)", file.display(), all.len()));
    }
    Ok(ExitCode::SUCCESS)
}
