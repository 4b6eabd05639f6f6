//! Validation cases of the particle model against LAMMPS running the same physics from the
//! same start (`mrbench dem export-lammps`; records `reference/lammps/*`).
//!
//! * `dem/lammps_paper_forces`: every sphere's force at the start, to 1e-10 of the
//!   touching-pair force (the records' tolerance says why that is round-off with room).
//! * `dem/lammps_paper_2000_steps`: positions after 2000 steps, to 1e-6 R.
//! * `dem/lammps_paper_chains`: the chain metrics of mrbench's 20 000-step run from seed 1
//!   against LAMMPS' run from the same start, each within the run-to-run spread of LAMMPS over
//!   seeds 1–3 (max − min at that step), at the last three dumps; with `quick` (the tests, the
//!   report) mrbench runs 2000 steps and is compared at steps 1000 and 2000.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::dem::analysis::Metrics;
use crate::dem::lammps_files;
use crate::dem::lammps_files::DumpFrame;
use crate::dem::model::particles::Vec3;
use crate::dem::run::{self, Overrides};
use crate::dem::scene::Scene;
use crate::error::{Error, Result};
use crate::reference::LoadedRecord;
use crate::reference::{CHAIN_SEEDS, Tolerance};
use std::path::{Path, PathBuf};

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "dem/lammps_paper_forces",
            family: Family::Dem,
            description: "The paper's 1000-sphere start (seed 1, 6-diameter cutoff) against LAMMPS `run 0` on the exported deck: the start positions read back exactly, and every sphere's force to 1e-10 of the touching-pair force.",
            run: paper_forces,
        },
        Case {
            name: "dem/lammps_paper_2000_steps",
            family: Family::Dem,
            description: "The paper's scene from seed 1 after 2000 velocity-Verlet steps against LAMMPS (fix nve + fix viscous, gran/hooke, wall/gran): every sphere's position to 1e-6 R.",
            run: paper_2000_steps,
        },
        Case {
            name: "dem/lammps_paper_chains",
            family: Family::Dem,
            description: "Chain metrics (contacts, clusters, largest cluster, isolated fraction, mean cluster size, ⟨P2⟩, wall-to-wall fraction, magnetic energy) of mrbench's 20 000-step run from seed 1 against LAMMPS' from the same start, within LAMMPS' run-to-run spread over seeds 1–3 at the last three dumps (quick: 2000 steps, compared at steps 1000 and 2000).",
            run: paper_chains,
        },
    ]
}

/// The record's scene and seed.
fn scene_of(ctx: &Ctx, rec: &LoadedRecord) -> Result<(Scene, u64)> {
    let rel = rec.record.inputs.first().map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no inputs"))?;
    let seed = rec.value("seed").map(|(v, _)| v as u64).unwrap_or(1);
    Ok((Scene::read(&ctx.root.join(rel))?, seed))
}

pub(super) fn dist(a: Vec3, b: Vec3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The one frame of a record's dump file.
pub(super) fn single_frame(path: &Path, n: usize) -> Result<DumpFrame> {
    let frame = lammps_files::read_dump(path)?.pop().ok_or_else(|| Error::input(path, "no frame"))?;
    if frame.len() != n {
        return Err(Error::input(path, format!("{} atoms, the scene has {n}", frame.len())));
    }
    Ok(frame)
}

/// Re-runs `id`'s recipe into a temporary folder when `--live` and LAMMPS is installed and
/// returns the folder and the fresh output named `file`; notes why not otherwise.
pub(super) fn live_output(ctx: &Ctx, rows: &mut Rows, id: &str, file: &str) -> Result<Option<(tempfile::TempDir, PathBuf)>> {
    if !ctx.live {
        return Ok(None);
    }
    if !crate::reference::installed("lmp") {
        rows.notes.push("live cross-check skipped: lmp is not installed (apt-get install -y lammps)".into());
        return Ok(None);
    }
    let recipe =
        crate::reference::recipes().into_iter().find(|r| r.id == id).ok_or_else(|| Error::Usage(format!("no recipe {id}")))?;
    let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let made = (recipe.run)(&ctx.root, tmp.path())?;
    let fresh = made
        .outputs
        .iter()
        .find(|(_, dest)| dest.ends_with(file))
        .map(|(p, _)| p.clone())
        .ok_or_else(|| Error::Usage(format!("{id}: the recipe made no {file}")))?;
    Ok(Some((tmp, fresh)))
}

fn paper_forces(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "lammps/paper_forces";
    let rec = fresh_record(&ctx.root, id)?;
    let (scene, seed) = scene_of(ctx, &rec)?;
    let dir = ctx.root.join("reference").join(id);
    let mut sys = run::build(&scene, Some(seed))?;
    let n = sys.p.len();
    // the start LAMMPS ran from is ours, digit for digit
    let data = lammps_files::read_data_file(&dir.join("start.data"))?;
    if data.particles.len() != n {
        return Err(Error::input(dir.join("start.data"), format!("{} atoms, the scene has {n}", data.particles.len())));
    }
    let dx = (0..n).map(|i| dist(sys.p.position(i), data.particles.position(i))).fold(0.0, f64::max);
    rows.compare(
        "max |x − x_data| at the start",
        "m",
        dx,
        0.0,
        &Tolerance {
            abs: Some(0.0),
            rel: None,
            why: "17 significant digits write a double so that it reads back exactly: the data file is our start".into(),
        },
        Source::Record(id.into()),
    );
    sys.compute_forces(scene.integrator.integrator().terms())
        .map_err(|e| Error::solver(format!("{}: the forces at the start", scene.path.display()), e))?;
    let ft = scene.touching_force();
    let diff = |path: &Path| -> Result<f64> {
        let f = single_frame(path, n)?.vectors(["fx", "fy", "fz"], path)?;
        Ok((0..n).map(|i| dist(sys.f[i], f[i])).fold(0.0, f64::max) / ft)
    };
    let d = diff(&dir.join("forces.lammpstrj"))?;
    let fmax = sys.f.iter().map(|f| dist(*f, [0.0; 3])).fold(0.0, f64::max);
    rows.notes
        .push(format!("touching-pair force {ft:.6e} N; largest sphere force {:.4} of it; max |ΔF| {d:.3e} of it", fmax / ft));
    if let Some((_tmp, fresh)) = live_output(ctx, rows, id, "forces.lammpstrj")? {
        let (_, tol) = rec.value("force_difference_over_touching")?;
        let tol = Tolerance { why: format!("as against the record, LAMMPS run now: {}", tol.why), ..tol.clone() };
        rows.compare("max |F − F_LAMMPS,live| / F_touch", "1", diff(&fresh)?, 0.0, &tol, Source::Live("lmp".into()));
    }
    rows.compare_record(&rec, "force_difference_over_touching", "1", d)
}

fn paper_2000_steps(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "lammps/paper_2000_steps";
    let rec = fresh_record(&ctx.root, id)?;
    let (scene, seed) = scene_of(ctx, &rec)?;
    let (steps, _) = rec.value("steps")?;
    let ov = Overrides { steps: Some(steps as u64), seed: Some(seed), ..Overrides::default() };
    let res = run::run(&scene, &ov, &mut |_, _| {}, &mut |_, _| Ok(()))?;
    if let Some(e) = &res.stopped {
        return Err(Error::solver("mrbench's run stopped", e.clone()));
    }
    let p = &res.final_state;
    let n = p.len();
    let diff = |path: &Path| -> Result<(f64, f64)> {
        let frame = single_frame(path, n)?;
        let x = frame.vectors(["x", "y", "z"], path)?;
        let v = frame.vectors(["vx", "vy", "vz"], path)?;
        let dx = (0..n).map(|i| dist(p.position(i), x[i])).fold(0.0, f64::max);
        let dv = (0..n).map(|i| dist(p.velocity(i), v[i])).fold(0.0, f64::max);
        let vmax = v.iter().map(|v| dist(*v, [0.0; 3])).fold(0.0, f64::max);
        Ok((dx / scene.radius, dv / vmax))
    };
    let (dx, dv) = diff(&ctx.root.join("reference").join(id).join("final.lammpstrj"))?;
    rows.notes.push(format!("max |Δv| {dv:.3e} of the largest speed; mrbench {:.0} steps/s", res.steps_per_s));
    if let Some((_tmp, fresh)) = live_output(ctx, rows, id, "final.lammpstrj")? {
        let (_, tol) = rec.value("position_difference_over_radius")?;
        let tol = Tolerance { why: format!("as against the record, LAMMPS run now: {}", tol.why), ..tol.clone() };
        rows.compare("max |x − x_LAMMPS,live| / R", "1", diff(&fresh)?.0, 0.0, &tol, Source::Live("lmp".into()));
    }
    rows.compare_record(&rec, "position_difference_over_radius", "1", dx)
}

/// The compared chain metrics: (name, unit, value).
fn chain_metrics(m: &Metrics) -> [(&'static str, &'static str, f64); 8] {
    [
        ("contacts", "1", m.contacts as f64),
        ("clusters", "1", m.clusters as f64),
        ("largest_cluster", "spheres", m.largest_cluster as f64),
        ("isolated_fraction", "1", m.isolated_fraction),
        ("mean_cluster_size", "spheres", m.mean_cluster_size),
        ("bond_order_p2", "1", m.bond_order_p2),
        ("wall_to_wall_fraction", "1", m.wall_to_wall_fraction),
        ("magnetic_energy_j", "J", m.magnetic_energy_j),
    ]
}

fn read_metrics(path: &Path) -> Result<Vec<Metrics>> {
    crate::io::read_csv_rows(path)
}

fn paper_chains(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "lammps/paper_chains";
    let rec = fresh_record(&ctx.root, id)?;
    let rel = rec.record.inputs.first().map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no inputs"))?;
    let mut scene = Scene::read(&ctx.root.join(rel))?;
    let (steps, _) = rec.value("steps")?;
    let (every, _) = rec.value("dump_every")?;
    let (steps, every) = (steps as u64, every as u64);
    let dir = ctx.root.join("reference").join(id);
    let load = |d: &Path| -> Result<Vec<Vec<Metrics>>> {
        CHAIN_SEEDS.iter().map(|s| read_metrics(&d.join(format!("metrics_seed{s}.csv")))).collect()
    };
    let seeds = load(&dir)?;
    // the cheap variant runs the first 2000 steps; the full one all and compares the last 3 dumps
    let run_steps = if ctx.quick { (2 * every).min(steps) } else { steps };
    let at: Vec<u64> = if ctx.quick {
        (1..=run_steps / every).map(|k| k * every).collect()
    } else {
        (0..3).rev().map(|k| steps - k * every).filter(|&s| s > 0).collect()
    };
    if ctx.quick {
        rows.notes.push(format!(
            "quick: mrbench ran {run_steps} of the record's {steps} steps, compared at steps {at:?}; `mrbench check` runs all"
        ));
    }
    scene.metrics_every = every;
    let ov = Overrides { steps: Some(run_steps), seed: Some(CHAIN_SEEDS[0]), ..Overrides::default() };
    let res = run::run(&scene, &ov, &mut |_, _| {}, &mut |_, _| Ok(()))?;
    if let Some(e) = &res.stopped {
        return Err(Error::solver("mrbench's run stopped", e.clone()));
    }
    let live = if ctx.quick && ctx.live {
        rows.notes.push("quick: the live LAMMPS runs (3 × 20 000 steps) are left out".into());
        None
    } else {
        live_output(ctx, rows, id, "metrics_seed1.csv")?
    };
    let live_seeds = match &live {
        Some((_, fresh)) => Some(load(fresh.parent().unwrap_or(Path::new(".")))?),
        None => None,
    };
    let pick = |ms: &[Metrics], step: u64, path: &Path| -> Result<Metrics> {
        ms.iter().find(|m| m.step == step).copied().ok_or_else(|| Error::input(path, format!("no metrics at step {step}")))
    };
    for &step in &at {
        let ours = pick(&res.metrics, step, &scene.path)?;
        let mut compare_to = |set: &[Vec<Metrics>], source: Source, label: &str| -> Result<()> {
            let theirs = set.iter().map(|ms| pick(ms, step, &dir)).collect::<Result<Vec<_>>>()?;
            for (k, (name, unit, v)) in chain_metrics(&ours).into_iter().enumerate() {
                let vals: Vec<f64> = theirs.iter().map(|m| chain_metrics(m)[k].2).collect();
                let spread =
                    vals.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)) - vals.iter().fold(f64::INFINITY, |a, &b| a.min(b));
                let tol = Tolerance {
                    abs: Some(spread),
                    rel: None,
                    why: format!(
                        "LAMMPS' run-to-run spread at step {step}: max − min over seeds {:?} ({})",
                        CHAIN_SEEDS,
                        vals.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(", ")
                    ),
                };
                rows.compare(&format!("{name} at step {step}{label}"), unit, v, vals[0], &tol, source.clone());
            }
            Ok(())
        };
        compare_to(&seeds, Source::Record(id.into()), "")?;
        if let Some(ls) = &live_seeds {
            compare_to(ls, Source::Live("lmp".into()), " (LAMMPS live)")?;
        }
    }
    Ok(())
}
