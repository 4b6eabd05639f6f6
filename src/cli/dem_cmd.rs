//! `mrbench dem pair | run | export-lammps`.

use super::commands::{note, out_dir, progress};
use super::output::{Table, emit};
use super::{Common, DemCommand, DemExportArgs, DemPairArgs, DemRunArgs, EXIT_CHECK_FAILED};
use crate::dem::analysis::Metrics;
use crate::dem::contact::ContactLaw;
use crate::dem::lammps;
use crate::dem::magnetization::{Demagnetisation, Linear, Magnetization, Sphere, Tanh};
use crate::dem::mutual::MutualParams;
use crate::dem::particles::{Faces, Particles, SimBox};
use crate::dem::run::{self, Overrides};
use crate::dem::scene::{IntegratorKind, Scene};
use crate::dem::system::{DipoleModel, Interactions, System};
use crate::error::{Error, Result};
use crate::units::MU0;
use serde::Serialize;
use std::process::ExitCode;
use std::sync::Arc;

pub fn run(c: &Common, d: DemCommand) -> Result<ExitCode> {
    match d {
        DemCommand::Pair(a) => pair(c, a),
        DemCommand::Run(a) => run_scene(c, a),
        DemCommand::ExportLammps(a) => export_lammps(c, a),
    }
}

/// The paper's material law or a linear one, by name.
pub fn sphere_material(law: &str, demag: &str) -> Result<Sphere> {
    let law: Arc<dyn Magnetization> = match law {
        "tanh" => Arc::new(Tanh { chi: 5.25, ms: 2.1 / MU0 }),
        "linear" => Arc::new(Linear { chi: 5.25 }),
        o => return Err(Error::Usage(format!("--law {o}: unknown law; valid: tanh, linear"))),
    };
    let demag = match demag {
        "none" => Demagnetisation::None,
        "sphere" => Demagnetisation::Sphere,
        o => return Err(Error::Usage(format!("--demagnetisation {o}: unknown; valid: none, sphere"))),
    };
    Ok(Sphere { law, demag })
}

#[derive(Serialize)]
struct PairOut {
    model: &'static str,
    radius_m: f64,
    separation_m: f64,
    angle_deg: f64,
    field_a_per_m: f64,
    /// Force on the second sphere, N.
    force_n: [f64; 3],
    /// The fixed-dipole force, N.
    fixed_force_n: [f64; 3],
    /// |F| / |F_fixed|.
    ratio_to_fixed: f64,
    moment_first_a_m2: [f64; 3],
    moment_second_a_m2: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    mutual_iterations: Option<usize>,
}

/// The dipole force on the second of two spheres (`model` fixed or mutual).
pub fn pair_force(
    sphere: &Sphere,
    radius: f64,
    separation: f64,
    angle_deg: f64,
    field: f64,
    mutual: bool,
) -> std::result::Result<System, String> {
    let t = angle_deg.to_radians();
    let pos = [[0.0; 3], [separation * t.sin(), 0.0, -separation * t.cos()]];
    let p = Particles::new(&pos, &[radius, radius], 7800.0);
    let l = 10.0 * separation;
    let sbox = SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] };
    let inter = Interactions {
        sphere: sphere.clone(),
        h_ext: [0.0, 0.0, -field],
        dipoles: if mutual {
            DipoleModel::Mutual(MutualParams { tol: 1e-15, max_iter: 2000, relaxation: 0.7 })
        } else {
            DipoleModel::Fixed
        },
        cutoff: None,
        skin: 0.1 * radius,
        contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
        viscosity: 0.0,
    };
    let mut sys = System::new(p, sbox, inter).map_err(|e| e.to_string())?;
    sys.compute_forces(crate::dem::system::ForceTerms { drag: false, contact_damping: false }).map_err(|e| e.to_string())?;
    Ok(sys)
}

fn pair(c: &Common, a: DemPairArgs) -> Result<ExitCode> {
    let pos = |name: &str, v: f64| -> Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(Error::Usage(format!("--{name} must be a positive finite number (SI units), got {v}")))
        }
    };
    let r = pos("radius", a.radius)?;
    let d = pos("separation", a.separation)?;
    let h = pos("field", a.field)?;
    if !a.angle_deg.is_finite() {
        return Err(Error::Usage(format!("--angle-deg must be finite, got {}", a.angle_deg)));
    }
    let mutual = match a.model.as_str() {
        "fixed" => false,
        "mutual" => true,
        o => return Err(Error::Usage(format!("--model {o}: unknown dipole model; valid: fixed, mutual"))),
    };
    let sphere = sphere_material(&a.law, &a.demagnetisation)?;
    if d < 2.0 * r {
        note(
            c,
            &format!(
                "note: the spheres overlap (separation {d:.3e} m < 2R = {:.3e} m); the point-dipole force is printed anyway",
                2.0 * r
            ),
        );
    }
    let fixed = pair_force(&sphere, r, d, a.angle_deg, h, false).map_err(Error::External)?;
    let sys = if mutual { pair_force(&sphere, r, d, a.angle_deg, h, true).map_err(Error::External)? } else { fixed.clone() };
    let f = sys.f[1];
    let f0 = fixed.f[1];
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let out = PairOut {
        model: if mutual { "mutual" } else { "fixed" },
        radius_m: r,
        separation_m: d,
        angle_deg: a.angle_deg,
        field_a_per_m: h,
        force_n: f,
        fixed_force_n: f0,
        ratio_to_fixed: norm(f) / norm(f0),
        moment_first_a_m2: sys.p.moment(0),
        moment_second_a_m2: sys.p.moment(1),
        mutual_iterations: sys.mutual.as_ref().map(|m| m.iterations),
    };
    let mut t = Table::new(&["quantity", "x", "y", "z"]);
    let row = |name: &str, v: [f64; 3]| {
        vec![name.to_string(), format!("{:.6e}", v[0]), format!("{:.6e}", v[1]), format!("{:.6e}", v[2])]
    };
    t.row(row("force on second, N", f));
    t.row(row("fixed-dipole force, N", f0));
    t.row(row("moment first, A·m²", out.moment_first_a_m2));
    t.row(row("moment second, A·m²", out.moment_second_a_m2));
    emit(c.format, &out, &t)?;
    Ok(ExitCode::SUCCESS)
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
    stable_step_estimates: crate::dem::integrate::StepEstimates,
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
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;
    let steps = ov.steps.unwrap_or(scene.steps);
    let pb = progress(c, steps, "dem run");
    let mut dumps = lammps::DumpWriter::new(&out.join("dump.lammpstrj"))?;
    let mut bar = |done: u64, _total: u64| pb.set_position(done);
    let res = run::run(&scene, &ov, &mut bar, &mut |step, sys| dumps.frame(step, sys))?;
    pb.finish_and_clear();
    dumps.finish()?;
    run::write_metrics_csv(&out.join("metrics.csv"), &res.metrics)?;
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
        stopped: res.stopped.as_ref().map(|e| e.to_string()),
        final_metrics: last,
    };
    let json = serde_json::to_vec_pretty(&o).map_err(|e| Error::External(e.to_string()))?;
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
    Ok(ExitCode::SUCCESS)
}

fn export_lammps(c: &Common, a: DemExportArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    let sys = run::build(&scene, a.seed)?;
    let mut opts = lammps::DeckOptions::steps(&scene, a.steps.unwrap_or(scene.steps));
    if let Some(d) = a.dump_every {
        if d == 0 {
            return Err(Error::Usage("--dump-every must be at least 1".into()));
        }
        opts.dump_every = d;
    }
    let dir = out_dir(c, "dem-lammps");
    let seed = a.seed.or(scene.seed());
    let out = lammps::export(&scene, &sys.p, &dir, &opts, seed)?;
    note(c, &format!("wrote {} and {}; run: cd {} && lmp -in in.deck", out.deck.display(), out.data.display(), dir.display()));
    Ok(ExitCode::SUCCESS)
}
