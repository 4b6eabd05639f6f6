//! Validation cases of the sheared scene (`dem::shear`):
//!
//! * `dem/shear_tilted_chain`: one chain of fixed point dipoles spanning the gap, tilted
//!   affinely by the strain: the DEM's force on the top wall and its virial sum against the
//!   closed-form lattice sums, at every strain to the chain's rupture.
//! * `dem/shear_wall_virial`: a sheared run's stress two ways, at the walls (the layers and
//!   the fluid's share of the drag) and by the virial: identical by momentum balance in the
//!   overdamped step, equal on average with inertia (velocity Verlet).
//! * `dem/shear_yield_measured`: the particle model's yield stress at MRF-132DG's volume
//!   fraction over the Carlson–Jolly curve the valve uses, held to its recorded baseline
//!   (`data/mrf132dg_dem_yield`): a model change that moves it further from the measured curve
//!   fails.
//! * `dem/shear_mason_collapse`: runs at two fields and one Mason number with the fluid's own
//!   contacts (`Scaling::Mason`): their steady stress over μ0M² the same within the seeds'
//!   spread, as the Mason number's definition says where the contacts are hard enough.
//! * `dem/lammps_shear_forces`: every sphere's force at the start of the shear against LAMMPS'
//!   `run 0` of the exported deck (`reference/lammps/shear_forces`).
//! * `dem/lammps_shear_stress`: the layers' stress–strain curve of mrbench's run from seed 1
//!   against LAMMPS' from the same start, in strain bins of 0.02, each within LAMMPS' run-to-run
//!   spread over seeds 1–3 (`reference/lammps/shear_stress`).

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::dem::scene::{IntegratorKind, Scene};
use crate::dem::shear::chain::TiltedChain;
use crate::dem::shear::{Protocol, ShearOverrides, run};
use crate::error::{Error, Result};
use crate::reference::Tolerance;
use crate::reference::shear_recipes::{LayerForces, SHEAR_SCENE, SHEAR_SEEDS};
use std::path::Path;

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "dem/shear_tilted_chain",
            family: Family::Dem,
            description: "A chain of 2, 7 and 20 fixed point dipoles (the paper's spheres) from the bottom layer to the top, tilted affinely by γ = 0…√2 (31 strains), cutoff 6 diameters and all pairs: the DEM's force on the top sphere and its virial sum against the closed forms A·H₄(K) and A·d·[N·H₃(K) − H₂(K)], to round-off (16ε·N·(N + K)).",
            run: tilted_chain,
        },
        Case {
            name: "dem/shear_yield_measured",
            family: Family::Dem,
            description: "The static yield stress of reference/dem/shear_mrf132dg.toml (φ = 0.32) over the Carlson–Jolly curve of MRF-132DG at the same field (5e4, 1e5, 2e5 A/m fixed point dipoles, 2e5 A/m the corrected pair model): |ln(τ0_DEM/τ0_measured)| may not exceed the recorded baseline.",
            run: yield_measured,
        },
        Case {
            name: "dem/shear_mason_collapse",
            family: Family::Dem,
            description: "reference/dem/shear_mrf132dg.toml to a strain of 2 at 1e5 and 2e5 A/m and one Mason number (4000 1/s at 2e5 A/m, 1194 1/s at 1e5 A/m), the scene's contact stiffness at both (--scaling mason), seeds 1–3: the steady stress over μ0M² of the two fields within three standard errors of their difference.",
            run: mason_collapse,
        },
        Case {
            name: "dem/lammps_shear_forces",
            family: Family::Dem,
            description: "The small sheared scene (141 spheres between two layers of 36, seed 1) with the top layer moving at 1000 1/s over the gap: every sphere's force (the layers' pair forces, the mobile spheres' with the affine drag) against LAMMPS `run 0` on the exported deck, to 1e-10 of the touching-pair force.",
            run: lammps_forces,
        },
        Case {
            name: "dem/lammps_shear_stress",
            family: Family::Dem,
            description: "The small sheared scene's layer stress against strain (5000 steps at rest, 1000 1/s to 0.2, velocity Verlet) from seed 1 against LAMMPS' run from the same start, mean per strain bin of 0.02, each within LAMMPS' max − min over seeds 1–3 in that bin.",
            run: lammps_stress,
        },
        Case {
            name: "dem/shear_wall_virial",
            family: Family::Dem,
            description: "The small sheared scene (reference/dem/shear_small.toml: φ = 0.3, 141 spheres between two layers of 36), 1000 1/s to a strain of 0.2: the wall stress against the virial stress — overdamped, equal at every sample to round-off of the largest part; velocity Verlet, their mean difference over the second half within three standard errors (ten blocks).",
            run: wall_virial,
        },
    ]
}

/// The committed sheared scene.
fn shear_scene(ctx: &Ctx) -> Result<Scene> {
    Scene::read(&ctx.root.join("reference/dem/shear.toml"))
}

fn tilted_chain(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let base = shear_scene(ctx)?;
    let m = base.inter.fixed_moment(base.radius)[2];
    let (mut worst, mut cases) = (0.0f64, 0usize);
    for cutoff in [Some(12.0 * base.radius), None] {
        for n in [2usize, 7, 20] {
            for s in 0..=30 {
                let strain = std::f64::consts::SQRT_2 * s as f64 / 30.0;
                let chain = TiltedChain { n, radius: base.radius, moment: m, strain, cutoff };
                let f = chain.dem_forces(&base.inter, base.density).map_err(|e| Error::solver("the tilted chain", e))?;
                let (top, virial) = (chain.top_force(), chain.virial_sum());
                // relative to the round-off bound, so one row covers every chain
                let scale = chain.round_off();
                let err = [
                    (f.top_force - top).abs() / (scale * top.abs()).max(f64::MIN_POSITIVE),
                    (f.magnetic_virial - virial).abs() / (scale * virial.abs()).max(f64::MIN_POSITIVE),
                    f.contact_virial.abs() / (scale * virial.abs()).max(f64::MIN_POSITIVE),
                ];
                // at γ = 0 every shear force is exactly zero
                let err = if strain == 0.0 && [f.top_force, f.magnetic_virial, f.contact_virial].iter().all(|v| *v == 0.0) {
                    0.0
                } else {
                    err.iter().fold(0.0f64, |a, &b| a.max(b))
                };
                worst = worst.max(err);
                cases += 1;
            }
        }
    }
    rows.at_most(
        &format!("largest DEM − closed form over its round-off bound ({cases} chains)"),
        "1",
        worst,
        1.0,
        "each sum is of at most N·K pair terms of one sign, each within a few ulp plus its separation's round-off",
        Source::Exact,
    );
    Ok(())
}

/// The committed small sheared scene (`reference/dem/shear_small.toml`) with `integrator`.
fn small(ctx: &Ctx, integrator: IntegratorKind) -> Result<Scene> {
    let mut sc = Scene::read(&ctx.root.join(SHEAR_SCENE))?;
    sc.integrator = integrator;
    Ok(sc)
}

fn wall_virial(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let sc = small(ctx, IntegratorKind::Overdamped)?;
    let res = run::run(&sc, &ShearOverrides::default(), &mut |_, _| {})?;
    if let Some(e) = &res.stopped {
        return Err(Error::solver("the overdamped sheared run", e.clone()));
    }
    let scale = res.samples.iter().map(|s| s.dipole_pa.abs().max(s.contact_pa.abs()).max(s.drag_pa.abs())).fold(0.0, f64::max);
    let n = res.final_state.len() as f64;
    rows.at_most(
        "overdamped: largest |τ_wall − τ_virial| over the largest part",
        "1",
        res.summary.balance_residual_pa / scale,
        64.0 * f64::EPSILON * n,
        "the same forces summed two ways; round-off of N terms",
        Source::Exact,
    );
    let sc = small(ctx, IntegratorKind::Verlet)?;
    let res = run::run(&sc, &ShearOverrides::default(), &mut |_, _| {})?;
    if let Some(e) = &res.stopped {
        return Err(Error::solver("the Verlet sheared run", e.clone()));
    }
    let s = &res.summary;
    debug_assert!(matches!(res.spec.protocol, Protocol::Rate { .. }));
    rows.at_most(
        "Verlet: |mean(τ_wall − τ_virial)| over three standard errors, second half",
        "1",
        s.wall_minus_virial_pa.abs() / (3.0 * s.wall_minus_virial_stderr_pa),
        1.0,
        "the difference is the inertia's d/dt Σ z m vˣ, which averages to zero; ten block means give its error",
        Source::Exact,
    );
    Ok(())
}

/// The fields of `dem/shear_mason_collapse` (the scene's last), its rate at the scene's field
/// (1/s), strain and seeds. At 4000 1/s (Mn = 4.1e-3) the stress is on its plateau from a strain
/// of about 0.5 (the steady stress is the mean over strains 1–2) and no seed chatters at the
/// scene's step. At 1000 1/s (Mn = 1.0e-3) seed 3 chatters at it at both fields, and seeds 1
/// and 2 give steady stresses over μ0M² 10 % apart, higher at 1e5 A/m, whose contacts are the
/// stiffer against its dipole forces.
const MASON_FIELDS: [f64; 2] = [1e5, 2e5];
const MASON_RATE: f64 = 4000.0;
const MASON_STRAIN: f64 = 2.0;
const MASON_SEEDS: [u64; 3] = [1, 2, 3];

fn mason_collapse(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    use crate::dem::shear::sweep::{Scaling, sweep};
    let mut scene = Scene::read(&ctx.root.join(crate::reference::shear_recipes::YIELD_SCENE))?;
    let spec = scene.shear.as_mut().ok_or_else(|| Error::input(&scene.path, "no [shear]"))?;
    spec.strain = MASON_STRAIN;
    // per field, each seed's steady stress over μ0M², and the field's Mason number
    let mut reduced = [(); 2].map(|_| Vec::new());
    let mut mason = [0.0; 2];
    for seed in MASON_SEEDS {
        let points = sweep(&scene, &MASON_FIELDS, &[MASON_RATE], Scaling::Mason, Some(seed), &mut |_, _, _, _| {})?;
        for (k, p) in points.iter().enumerate() {
            if let Some(e) = &p.run.stopped {
                return Err(Error::solver(format!("the sheared run at {} A/m, seed {seed}", p.field_a_per_m), e.clone()));
            }
            reduced[k].push(p.run.summary.steady_pa / (crate::units::MU0 * p.magnetisation_a_per_m.powi(2)));
            mason[k] = p.mason;
        }
    }
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, (var / n).sqrt())
    };
    let ((m0, e0), (m1, e1)) = (stats(&reduced[0]), stats(&reduced[1]));
    rows.notes.push(format!(
        "τ_steady/(μ0M²) = {m0:.4e} ± {e0:.1e} at {:.0e} A/m and {m1:.4e} ± {e1:.1e} at {:.0e} A/m (Mn {:.3e} and {:.3e}, seeds {MASON_SEEDS:?})",
        MASON_FIELDS[0], MASON_FIELDS[1], mason[0], mason[1]
    ));
    rows.compare(
        "Mason number at 1e5 A/m over that at 2e5 A/m",
        "1",
        mason[0] / mason[1],
        1.0,
        &Tolerance { abs: None, rel: Some(1e-12), why: "the rate scaled by (M(H)/M(H_scene))²: round-off".into() },
        Source::Exact,
    );
    rows.at_most(
        "|τ*(1e5 A/m) − τ*(2e5 A/m)| over three standard errors, τ* = τ_steady/(μ0M²)",
        "1",
        (m0 - m1).abs() / (3.0 * (e0 * e0 + e1 * e1).sqrt()),
        1.0,
        "one Mason number, so one reduced stress where the contacts are hard enough; the seeds' spread gives the error",
        Source::Exact,
    );
    Ok(())
}

fn lammps_forces(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "lammps/shear_forces";
    let rec = fresh_record(&ctx.root, id)?;
    let scene = Scene::read(&ctx.root.join(SHEAR_SCENE))?;
    let spec = scene.shear.ok_or_else(|| Error::input(&scene.path, "no [shear]"))?;
    let ours = crate::dem::shear::lammps::start_forces(&scene, &spec, Some(1))?;
    let touching = scene.touching_force();
    let diff = |path: &Path| -> Result<f64> {
        let f = super::dem_cases::single_frame(path, ours.len())?.vectors(["fx", "fy", "fz"], path)?;
        Ok(ours.iter().zip(&f).map(|(a, b)| super::dem_cases::dist(*a, *b)).fold(0.0, f64::max) / touching)
    };
    let d = diff(&ctx.root.join("reference").join(id).join("forces.lammpstrj"))?;
    if let Some((_tmp, fresh)) = super::dem_cases::live_output(ctx, rows, id, "forces.lammpstrj")? {
        let (_, tol) = rec.value("force_difference_over_touching")?;
        let tol = Tolerance { why: format!("as against the record, LAMMPS run now: {}", tol.why), ..tol.clone() };
        rows.compare("max |F − F_LAMMPS,live| / F_touch", "1", diff(&fresh)?, 0.0, &tol, Source::Live("lmp".into()));
    }
    rows.compare_record(&rec, "force_difference_over_touching", "1", d)
}

/// The mean of `(step, τ)` per strain bin of 0.02, the shear's samples only (steps after `rest`).
fn binned(rows: impl Iterator<Item = (u64, f64)>, rest: u64, strain_per_step: f64) -> Vec<f64> {
    let mut bins: Vec<(f64, usize)> = Vec::new();
    for (step, tau) in rows.filter(|r| r.0 > rest) {
        let k = (((step - rest) as f64 * strain_per_step) / 0.02 - 1e-9).floor().max(0.0) as usize;
        if bins.len() <= k {
            bins.resize(k + 1, (0.0, 0));
        }
        bins[k].0 += tau;
        bins[k].1 += 1;
    }
    bins.into_iter().map(|(s, n)| s / n.max(1) as f64).collect()
}

fn lammps_stress(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "lammps/shear_stress";
    let _rec = fresh_record(&ctx.root, id)?;
    let scene = Scene::read(&ctx.root.join(SHEAR_SCENE))?;
    let spec = scene.shear.ok_or_else(|| Error::input(&scene.path, "no [shear]"))?;
    let Protocol::Rate { rate } = spec.protocol else {
        return Err(Error::input(&scene.path, "the record's scene shears at a rate"));
    };
    let area = spec.area(&scene.sbox);
    let per_step = rate * scene.dt;
    let load = |dir: &Path| -> Result<Vec<Vec<f64>>> {
        SHEAR_SEEDS
            .iter()
            .map(|s| {
                let rows: Vec<LayerForces> = crate::io::read_csv_rows(&dir.join(format!("stress_seed{s}.csv")))?;
                // the layers' mean stress, τ = (F_bottom − F_top)/(2A), as mrbench's layers_pa
                Ok(binned(rows.iter().map(|r| (r.step, 0.5 * (r.f_bottom_n - r.f_top_n) / area)), scene.steps, per_step))
            })
            .collect()
    };
    let res = run::run(&scene, &ShearOverrides { seed: Some(SHEAR_SEEDS[0]), rate: None }, &mut |_, _| {})?;
    if let Some(e) = &res.stopped {
        return Err(Error::solver("mrbench's sheared run", e.clone()));
    }
    let ours = binned(res.samples.iter().map(|s| (s.step, s.layers_pa)), scene.steps, per_step);
    let compare = |rows: &mut Rows, set: &[Vec<f64>], source: Source, label: &str| {
        let (mut worst, mut at) = (0.0f64, 0usize);
        for (k, &v) in ours.iter().enumerate() {
            let vals: Vec<f64> = set.iter().filter_map(|c| c.get(k).copied()).collect();
            let spread =
                vals.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)) - vals.iter().fold(f64::INFINITY, |a, &b| a.min(b));
            let used = (v - vals[0]).abs() / spread;
            if !(used <= worst) {
                (worst, at) = (used, k);
            }
        }
        rows.at_most(
            &format!("{label}: largest |τ − τ_LAMMPS,seed 1| over LAMMPS' seed spread, {} strain bins", ours.len()),
            "1",
            worst,
            1.0,
            &format!("the layers' mean stress per 0.02 of strain; the worst bin is the {}th", at + 1),
            source,
        );
    };
    let recorded = load(&ctx.root.join("reference").join(id))?;
    compare(rows, &recorded, Source::Record(id.into()), "record");
    if let Some((_tmp, fresh)) = super::dem_cases::live_output(ctx, rows, id, "stress_seed1.csv")? {
        let fresh = load(fresh.parent().unwrap_or(Path::new(".")))?;
        compare(rows, &fresh, Source::Live("lmp".into()), "live");
    }
    Ok(())
}

fn yield_measured(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let id = "data/mrf132dg_dem_yield";
    let rec = fresh_record(&ctx.root, id)?;
    for (key, dem, measured) in crate::reference::shear_recipes::dem_yield_against_measured(&ctx.root)? {
        let (base, tol) = rec.value(&key)?;
        let far = (dem / measured).ln().abs();
        let bound = base.ln().abs() * (1.0 + tol.rel.unwrap_or(0.0));
        rows.notes.push(format!("{key}: {dem:.1} Pa against {measured:.1} Pa ({:.3} of it)", dem / measured));
        rows.at_most(&format!("|ln(τ0_DEM/τ0_measured)|, {key}"), "1", far, bound, &tol.why, Source::Record(id.into()));
    }
    Ok(())
}
