//! How each reference record is made: one [`Recipe`] per case, registered in [`recipes`].
//! `mrbench reference regen <case>` runs the recipe's external code in a temporary folder,
//! moves the outputs into place and rewrites `record.toml`. Nothing else writes records.

use super::{FileHash, Made, Recipe, Record, SCHEMA, Tolerance};
use crate::dem::lammps_files;
use crate::error::{Error, Result};
use crate::io::{sha256_file, write_atomic};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Every recipe. The family issues add theirs here.
pub fn recipes() -> Vec<Recipe> {
    let mut all = listed();
    all.extend(super::shear_recipes::recipes());
    all.extend(super::rheolef_recipes::recipes());
    all
}

/// The recipes listed here.
fn listed() -> Vec<Recipe> {
    vec![
        Recipe {
            id: "gmsh/square",
            program: "gmsh",
            package: "gmsh",
            description: "Two unit squares side by side (regions left, right, outer, corner): the small mesh of the reader tests, in MSH 2.2 and 4.1, ASCII and binary, first and second order.",
            run: |root, tmp| gmsh_variants(root, tmp, "square"),
        },
        Recipe {
            id: "gmsh/valve",
            program: "gmsh",
            package: "gmsh",
            description: "Planar cross-section of the paper's valve magnetic circuit (C-core, 3 mm pole gap, 140-turn coil, air box): the mesh the field scene and GetDP share, in MSH 2.2 and 4.1, ASCII and binary.",
            run: |root, tmp| gmsh_variants(root, tmp, "valve"),
        },
        Recipe {
            id: "gmsh/duct_square",
            program: "gmsh",
            package: "gmsh",
            description: "Unstructured mesh (h = a/32) of a 1 mm square duct cross-section: the Bingham arrest (Mosolov–Miasnikov) check.",
            run: |root, tmp| gmsh_variants(root, tmp, "duct_square"),
        },
        Recipe {
            id: "gmsh/cylinder",
            program: "gmsh",
            package: "gmsh",
            description: "A disc of radius 5 mm inside a circle of radius 50 mm (regions disc, air, outer): the exact-solution checks of the field solver (permeable cylinder in a uniform field, coaxial conductor).",
            run: |root, tmp| gmsh_variants(root, tmp, "cylinder"),
        },
        Recipe {
            id: "getdp/valve_linear_1A",
            program: "getdp",
            package: "getdp",
            description: "The valve scene with linear iron (reference/scenes/valve_linear.toml) at 1 A, exported by `mrbench field export-getdp` and solved by GetDP (first-order planar A_z): A at every node, B per element.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_linear.toml", None, 1.0, "valve_linear_1A"),
        },
        Recipe {
            id: "getdp/valve_linear_2A",
            program: "getdp",
            package: "getdp",
            description: "The valve scene with linear iron at 2 A (as getdp/valve_linear_1A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_linear.toml", None, 2.0, "valve_linear_2A"),
        },
        Recipe {
            id: "getdp/valve_linear_3A",
            program: "getdp",
            package: "getdp",
            description: "The valve scene with linear iron at 3 A (as getdp/valve_linear_1A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_linear.toml", None, 3.0, "valve_linear_3A"),
        },
        Recipe {
            id: "data/duchanoy2019_damper_errors",
            program: "mrbench",
            package: "mrbench",
            description: "The annular models' errors against the Duchanoy et al. (2019) damper measurements (../shared/data, third-party), as mrbench computed them when the record was made: the baseline `mrbench check` holds every later run to (an error above it fails).",
            run: damper_errors,
        },
        Recipe {
            id: "getdp/valve_mrf_1A",
            program: "getdp",
            package: "getdp",
            description: "The `mrbench valve` scene (reference/scenes/valve.toml: nonlinear steel and the MRF-132DG Carlson–Jolly B(H) in the channel) at 1 A, GetDP Newton to 1e-10.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve.toml", None, 1.0, "valve_mrf_1A"),
        },
        Recipe {
            id: "getdp/valve_mrf_3A",
            program: "getdp",
            package: "getdp",
            description: "The `mrbench valve` scene at 3 A, near 0.6 T at the channel centre (as getdp/valve_mrf_1A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve.toml", None, 3.0, "valve_mrf_3A"),
        },
        Recipe {
            id: "getdp/valve_mrf_8A",
            program: "getdp",
            package: "getdp",
            description: "The `mrbench valve` scene at 8 A, its saturation current (as getdp/valve_mrf_1A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve.toml", None, 8.0, "valve_mrf_8A"),
        },
        Recipe {
            id: "getdp/valve_nonlinear_2A",
            program: "getdp",
            package: "getdp",
            description: "The valve scene with the nonlinear steel B–H table (reference/scenes/valve_nonlinear.toml) at 2 A, GetDP Newton (IterativeLoop, exact Jacobian) to 1e-10.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_nonlinear.toml", None, 2.0, "valve_nonlinear_2A"),
        },
        Recipe {
            id: "getdp/valve_nonlinear_5A",
            program: "getdp",
            package: "getdp",
            description: "The nonlinear valve scene at 5 A (as getdp/valve_nonlinear_2A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_nonlinear.toml", None, 5.0, "valve_nonlinear_5A"),
        },
        Recipe {
            id: "getdp/valve_nonlinear_10A",
            program: "getdp",
            package: "getdp",
            description: "The nonlinear valve scene at 10 A, iron near saturation at the pole tips (as getdp/valve_nonlinear_2A).",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/valve_nonlinear.toml", None, 10.0, "valve_nonlinear_10A"),
        },
        Recipe {
            id: "getdp/valve_nonlinear_5A_coarse",
            program: "getdp",
            package: "getdp",
            description: "The nonlinear valve scene at 5 A on gmsh/valve_coarse.msh (mesh sizes × 2).",
            run: |root, tmp| {
                getdp_scene(
                    root,
                    tmp,
                    "reference/scenes/valve_nonlinear.toml",
                    Some("gmsh/valve_coarse.msh"),
                    5.0,
                    "valve_nonlinear_5A_coarse",
                )
            },
        },
        Recipe {
            id: "getdp/valve_nonlinear_5A_fine",
            program: "getdp",
            package: "getdp",
            description: "The nonlinear valve scene at 5 A on gmsh/valve_fine.msh (mesh sizes × ½).",
            run: |root, tmp| {
                getdp_scene(
                    root,
                    tmp,
                    "reference/scenes/valve_nonlinear.toml",
                    Some("gmsh/valve_fine.msh"),
                    5.0,
                    "valve_nonlinear_5A_fine",
                )
            },
        },
        Recipe {
            id: "getdp/sphere_axi",
            program: "getdp",
            package: "getdp",
            description: "Axisymmetric: the μr = 100 sphere in a uniform axial field (reference/scenes/sphere_axi.toml, A_φ = B0 r/2 on the box, no coil), exported by `mrbench field export-getdp` (A_φ as a nodal scalar with the r-weights written out, 3-point rule) and solved by GetDP: A at every node, B per element.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/sphere_axi.toml", None, 0.0, "sphere_axi"),
        },
        Recipe {
            id: "gmsh/two_spheres_axi",
            program: "gmsh",
            package: "gmsh",
            description: "Two spheres of radius 2.5 µm on the axis in a 50a box, axisymmetric (gmsh/two_spheres_axi.geo): the refinement series of the check field/two_spheres_force_exact, gaps 0.1a and 0.5a at -clscale 2, 1, 0.5, 0.25, MSH 2.2.",
            run: gmsh_two_spheres,
        },
        Recipe {
            id: "getdp/two_spheres_axi_linear",
            program: "getdp",
            package: "getdp",
            description: "Axisymmetric: two χ = 5.25 (μr = 6.25) spheres of radius 2.5 µm at gap 0.1a in H0 = 2e5 A/m along their line of centres (reference/scenes/two_spheres_axi.toml on gmsh/two_spheres_axi_g01_h1.msh, A_φ = B0 r/2 on the 50a box), exported by `mrbench field export-getdp` and solved by GetDP: A at every node, B per element, and the pull on the upper sphere by GetDP's integral of the weighted stress tensor.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/two_spheres_axi.toml", None, 0.0, "two_spheres_axi_linear"),
        },
        Recipe {
            id: "getdp/two_spheres_axi_tanh",
            program: "getdp",
            package: "getdp",
            description: "The two spheres with the paper's tanh law M = Ms tanh(χH/Ms), μ0Ms = 2.1 T (reference/scenes/two_spheres_axi_tanh.toml, the B–H table reference/materials/paper_tanh_bh.csv), GetDP Newton (IterativeLoop, exact Jacobian) to 1e-10 (as getdp/two_spheres_axi_linear).",
            run: |root, tmp| {
                getdp_scene(root, tmp, "reference/scenes/two_spheres_axi_tanh.toml", None, 0.0, "two_spheres_axi_tanh")
            },
        },
        Recipe {
            id: "lammps/paper_forces",
            program: "lmp",
            package: "lammps",
            description: "The paper's chain scene (reference/dem/paper.toml: 1000 spheres, 6-diameter cutoff) from mrbench's random start with seed 1, exported by `mrbench dem export-lammps` and evaluated by LAMMPS (`run 0`): the force on every sphere at the start (dipoles as electric dipoles in lj/cut/dipole/cut, gran/hooke contacts, wall/gran walls, fix viscous).",
            run: |root, tmp| lammps_paper(root, tmp, LammpsCase::Forces),
        },
        Recipe {
            id: "lammps/paper_2000_steps",
            program: "lmp",
            package: "lammps",
            description: "The paper's chain scene from seed 1 run 2000 steps of 1.6e-8 s by LAMMPS (fix nve + fix viscous): positions and velocities at step 2000.",
            run: |root, tmp| lammps_paper(root, tmp, LammpsCase::Steps2000),
        },
        Recipe {
            id: "lammps/paper_chains",
            program: "lmp",
            package: "lammps",
            description: "The paper's chain scene run 20 000 steps by LAMMPS from mrbench's random starts with seeds 1, 2 and 3, dumped every 1000 steps; the chain metrics of every dump measured by mrbench's own analysis (dem::analysis::metrics through dem::run::sample), one CSV per seed: the run-to-run spread that mrbench's run is held to.",
            run: |root, tmp| lammps_paper(root, tmp, LammpsCase::Chains),
        },
        Recipe {
            id: "getdp/c_core_open",
            program: "getdp",
            package: "getdp",
            description: "The C-core (reference/scenes/c_core.toml, μr = 1e4, 100 turns at 1 A) closed by the open (asymptotic) boundary, exported with its Galerkin boundary term ν0(n/r0)∮A v ds and solved by GetDP (first-order planar A_z): A at every node, B per element.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/c_core.toml", None, 1.0, "c_core_open"),
        },
        Recipe {
            id: "getdp/magnet_disc",
            program: "getdp",
            package: "getdp",
            description: "A permanent-magnet disc (reference/scenes/magnet_disc.toml: μr = 1.045, H_c = 883 310 A/m at 30°, no coil) in air inside A = 0 on a circle, exported with the magnet's Galerkin term −∫ H_c·curl a' and solved by GetDP (first-order planar A_z): A at every node, B per element.",
            run: |root, tmp| getdp_scene(root, tmp, "reference/scenes/magnet_disc.toml", None, 0.0, "magnet_disc"),
        },
    ]
}

/// Exports `scene` at `current` to GetDP in `tmp`, runs GetDP there and returns the .pro,
/// the mesh hash (an input: the scene's mesh) and GetDP's outputs a.txt (A at the nodes of
/// the re-written MSH 2.2 mesh, numbered 1..n in mesh order) and b.txt (B per element).
fn getdp_scene(root: &Path, tmp: &Path, scene_rel: &str, mesh: Option<&str>, current: f64, case: &str) -> Result<Made> {
    let mesh_path = mesh.map(|m| root.join(m));
    let scene = crate::field::scene::Scene::read_with_mesh(&root.join(scene_rel), mesh_path.as_deref())?;
    let imax = scene.max_current();
    // a scene without coils (a source-free field from its boundary values) runs as it is
    let scale = if imax > 0.0 { current / imax } else { 1.0 };
    crate::field::getdp::solve_in(&scene, scale, tmp)?;
    let dest = |f: &str| format!("reference/getdp/{case}/{f}");
    let mesh_rel = mesh.map(str::to_string).unwrap_or_else(|| {
        let p = scene.mesh_path.strip_prefix(root).unwrap_or(&scene.mesh_path);
        // the scene names its mesh relative to itself: record it relative to the root
        crate::io::normalise(p).display().to_string()
    });
    Ok(Made {
        command: format!(
            "mrbench field export-getdp {scene_rel}{}{} --out T && cd T && getdp field.pro -msh field.msh -solve MS -pos MS -v 2",
            mesh.map(|m| format!(" --mesh {m}")).unwrap_or_default(),
            if imax > 0.0 { format!(" --current {current}") } else { String::new() }
        ),
        inputs: [scene_rel.to_string(), mesh_rel]
            .into_iter()
            .chain(
                scene
                    .material_files
                    .iter()
                    .map(|f| crate::io::normalise(f.strip_prefix(root).unwrap_or(f)).display().to_string()),
            )
            .collect(),
        // and the global quantities GetDP integrated itself, where the scene has them
        // (field::getdp::Globals: flux linkage, linear energy)
        // and the forces GetDP integrated (axisymmetric export)
        outputs: ["field.pro", "a.txt", "b.txt", "linkage.txt", "energy.txt", "energy_open.txt"]
            .into_iter()
            .map(str::to_string)
            .chain(scene.forces.iter().map(|f| crate::field::getdp::force_file(&f.name)))
            .filter(|f| tmp.join(f).exists())
            .map(|f| (tmp.join(&f), dest(&f)))
            .collect(),
        values: BTreeMap::from([("current_A".to_string(), current)]),
        tolerances: BTreeMap::from([(
            "current_A".to_string(),
            Tolerance { abs: Some(0.0), rel: None, why: "the coil current the reference was made at (exact)".into() },
        )]),
    })
}

/// The encodings every gmsh reference mesh is written in: (file suffix, gmsh flags).
pub const GMSH_VARIANTS: [(&str, &[&str]); 7] = [
    ("", &["-format", "msh22"]),
    ("_coarse", &["-format", "msh22", "-clscale", "2"]),
    ("_fine", &["-format", "msh22", "-clscale", "0.5"]),
    ("_bin", &["-format", "msh22", "-bin"]),
    ("_41", &["-format", "msh41"]),
    ("_41_bin", &["-format", "msh41", "-bin"]),
    ("_p2", &["-format", "msh22", "-order", "2"]),
];

fn gmsh_variants(root: &Path, tmp: &Path, name: &str) -> Result<Made> {
    let geo = format!("gmsh/{name}.geo");
    let mut commands = Vec::new();
    let mut outputs = Vec::new();
    for (suffix, flags) in GMSH_VARIANTS {
        let dest = format!("gmsh/{name}{suffix}.msh");
        let out = tmp.join(format!("{name}{suffix}.msh"));
        let mut args: Vec<String> = vec!["-2".into()];
        args.extend(flags.iter().map(|s| s.to_string()));
        args.push(geo.clone());
        args.push("-o".into());
        run(root, "gmsh", &args, &out)?;
        commands.push(format!("gmsh {} {dest}", args.join(" ")));
        outputs.push((out, dest));
    }
    Ok(Made { command: commands.join(" && "), inputs: vec![geo], outputs, values: BTreeMap::new(), tolerances: BTreeMap::new() })
}

/// The two-sphere series: gaps (g/a, suffix) × mesh scales (-clscale, suffix).
fn gmsh_two_spheres(root: &Path, tmp: &Path) -> Result<Made> {
    let geo = "gmsh/two_spheres_axi.geo".to_string();
    let (mut commands, mut outputs) = (Vec::new(), Vec::new());
    for (g, gs) in [("0.1", "g01"), ("0.5", "g05")] {
        for (c, cs) in [("2", "h2"), ("1", "h1"), ("0.5", "h05"), ("0.25", "h025")] {
            let name = format!("two_spheres_axi_{gs}_{cs}.msh");
            let args: Vec<String> = ["-2", "-format", "msh22", "-setnumber", "g_over_a", g, "-clscale", c, &geo, "-o"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            run(root, "gmsh", &args, &tmp.join(&name))?;
            commands.push(format!("gmsh {} gmsh/{name}", args.join(" ")));
            outputs.push((tmp.join(&name), format!("gmsh/{name}")));
        }
    }
    Ok(Made { command: commands.join(" && "), inputs: vec![geo], outputs, values: BTreeMap::new(), tolerances: BTreeMap::new() })
}

/// Runs `program args… last` in `cwd`, with `last` appended (the output path).
fn run(cwd: &Path, program: &str, args: &[String], last: &Path) -> Result<()> {
    let out = Command::new(program)
        .args(args)
        .arg(last)
        .current_dir(cwd)
        .output()
        .map_err(|e| Error::External(format!("cannot run {program}: {e}")))?;
    if !out.status.success() {
        return Err(Error::External(format!(
            "{program} {} failed ({}):\n{}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    Ok(())
}

/// Whether `program` is on PATH ([`crate::io::on_path`]).
pub fn installed(program: &str) -> bool {
    crate::io::on_path(program)
}

/// The version an external code reports, e.g. `"4.8.4"` for gmsh.
pub fn version_of(program: &str) -> Result<String> {
    // lmp -h names the version without the "LAMMPS (…)" banner that a run prints
    let args: &[&str] = match program {
        "lmp" => &["-in", "none", "-log", "none", "-nocite"],
        _ => &["--version"],
    };
    let out = Command::new(program).args(args).output().map_err(|e| Error::External(format!("cannot run {program}: {e}")))?;
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let line = match program {
        "lmp" => text.lines().find(|l| l.starts_with("LAMMPS (")).unwrap_or("").trim().to_string(),
        _ => text.lines().find(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string(),
    };
    if line.is_empty() {
        return Err(Error::External(format!("{program} printed no version")));
    }
    Ok(line)
}

/// Re-runs the recipe `id` and rewrites its record and outputs. Fails, saying which Debian
/// package to install, when the external code is missing.
pub fn regen(root: &Path, id: &str) -> Result<PathBuf> {
    let all = recipes();
    let Some(r) = all.iter().find(|r| r.id == id) else {
        let names: Vec<&str> = all.iter().map(|r| r.id).collect();
        return Err(Error::Usage(format!("no reference case \"{id}\"; cases: {}", names.join(", "))));
    };
    if r.program != "mrbench" && !installed(r.program) {
        return Err(Error::External(format!(
            "{} is not installed: `apt-get install -y {}` provides it; the committed record is unchanged",
            r.program, r.package
        )));
    }
    let version = if r.program == "mrbench" { env!("CARGO_PKG_VERSION").to_string() } else { version_of(r.program)? };
    let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let made = (r.run)(root, tmp.path())?;
    let hash = |rel: &str| -> Result<FileHash> { Ok(FileHash { path: rel.to_string(), sha256: sha256_file(&root.join(rel))? }) };
    let inputs = made.inputs.iter().map(|p| hash(p)).collect::<Result<Vec<_>>>()?;
    let mut outputs = Vec::new();
    for (src, dest) in &made.outputs {
        let bytes = std::fs::read(src).map_err(|e| Error::io(src, e))?;
        write_atomic(&root.join(dest), &bytes)?;
        outputs.push(hash(dest)?);
    }
    let record = Record {
        schema: SCHEMA,
        code: r.program.to_string(),
        version,
        package: r.package.to_string(),
        command: made.command,
        date: chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string(),
        description: r.description.to_string(),
        inputs,
        outputs,
        tolerances: made.tolerances,
        values: made.values,
        seal: None,
    };
    let path = root.join("reference").join(id).join("record.toml");
    super::write_sealed(&path, id, record)?;
    Ok(path)
}

/// The damper set's model errors, recorded as the baseline of the valve check.
fn damper_errors(root: &Path, _tmp: &Path) -> Result<Made> {
    // The record names its input relative to the root: the default data folder.
    let rel = format!("../shared/data/{}", crate::valve::damper::DATA_FILE);
    let set = crate::valve::damper::DamperSet::read(&root.join(&rel))?;
    let mut values = BTreeMap::new();
    let mut tolerances = BTreeMap::new();
    for e in crate::valve::damper::errors(&set)? {
        for (what, v) in [("peak_rms_relative", e.peak_rms_relative), ("loop_rms_normalised", e.loop_rms_normalised)] {
            let key = format!("{}_{what}", e.model);
            values.insert(key.clone(), v);
            tolerances.insert(
                key,
                Tolerance {
                    abs: None,
                    rel: Some(1e-9),
                    why: "a baseline, not a target: a later run may not exceed it beyond the round-off of summing 52 800 samples"
                        .into(),
                },
            );
        }
    }
    Ok(Made {
        command: "mrbench reference regen data/duchanoy2019_damper_errors".into(),
        inputs: vec![rel.to_string()],
        outputs: vec![],
        values,
        tolerances,
    })
}

/// The LAMMPS records of the paper's chain scene.
#[derive(Clone, Copy, PartialEq, Eq)]
enum LammpsCase {
    /// Forces at the start (`run 0`), seed 1.
    Forces,
    /// Positions after 2000 steps, seed 1.
    Steps2000,
    /// 20 000 steps with dumps every 1000, seeds 1–3, metrics by mrbench's analysis.
    Chains,
}

/// The scene the LAMMPS records are made of.
pub const LAMMPS_SCENE: &str = "reference/dem/paper.toml";

/// The seeds of `lammps/paper_chains`.
pub const CHAIN_SEEDS: [u64; 3] = [1, 2, 3];

/// The steps and dump interval of `lammps/paper_chains`.
pub const CHAIN_STEPS: (u64, u64) = (20_000, 1000);

/// Exports the paper's scene for one seed into `tmp/seed<S>`, runs LAMMPS there (serial) and
/// returns the folder, the deck command and the dump's frames.
fn lammps_seed(
    tmp: &Path,
    scene: &crate::dem::scene::Scene,
    seed: u64,
    opts: &crate::dem::lammps::DeckOptions,
) -> Result<(PathBuf, Vec<crate::dem::lammps_files::DumpFrame>)> {
    use crate::dem::lammps;
    let dir = tmp.join(format!("seed{seed}"));
    let sys = crate::dem::run::build(scene, Some(seed))?;
    lammps::export(scene, &sys.p, &dir, opts, Some(seed))?;
    lammps::run_in(&dir, 1)?;
    let dump = dir.join("dump.lammpstrj");
    let frames = lammps_files::read_dump(&dump)?;
    Ok((dir, frames))
}

fn lammps_paper(root: &Path, tmp: &Path, case: LammpsCase) -> Result<Made> {
    use crate::dem::lammps::DeckOptions;
    let scene = crate::dem::scene::Scene::read(&root.join(LAMMPS_SCENE))?;
    let exact = |why: &str| Tolerance { abs: Some(0.0), rel: None, why: why.into() };
    let mut values = BTreeMap::new();
    let mut tolerances = BTreeMap::new();
    let mut outputs = Vec::new();
    let mut put = |k: &str, v: f64, t: Tolerance| {
        values.insert(k.to_string(), v);
        tolerances.insert(k.to_string(), t);
    };
    let cmd = |steps: u64, seed: u64, every: u64| {
        format!(
            "mrbench dem export-lammps {LAMMPS_SCENE} --seed {seed} --steps {steps} --dump-every {every} --out T && cd T && lmp -in in.deck"
        )
    };
    let dest = |case: &str, f: &str| format!("reference/lammps/{case}/{f}");
    let command = match case {
        LammpsCase::Forces => {
            let (dir, frames) = lammps_seed(tmp, &scene, 1, &DeckOptions { steps: 0, dump_every: 1, thermo_every: 1 })?;
            let f0 = frames.first().ok_or_else(|| Error::External("LAMMPS wrote no dump frame".into()))?;
            std::fs::write(tmp.join("forces.lammpstrj"), frame_text(&dir.join("dump.lammpstrj"), f0.step)?)
                .map_err(|e| Error::io(tmp, e))?;
            outputs.push((dir.join("in.deck"), dest("paper_forces", "in.deck")));
            outputs.push((dir.join("start.data"), dest("paper_forces", "start.data")));
            outputs.push((tmp.join("forces.lammpstrj"), dest("paper_forces", "forces.lammpstrj")));
            put("seed", 1.0, exact("the random start's seed (exact)"));
            put("particles", f0.len() as f64, exact("the number of spheres (exact)"));
            put(
                "force_difference_over_touching",
                0.0,
                Tolerance {
                    abs: Some(1e-10),
                    rel: None,
                    why: "max_i |F_i − F_i,LAMMPS| over the touching-pair force 6(μ0/4π)m²/(2R)⁴ (the largest pair term of \
                          the scene; a particle's own net force can be near zero). Both codes sum the same ≤ ~250 pair terms per \
                          sphere, each ≤ that force, in different orders, and LAMMPS' p²·qqr2e differs from (μ0/4π)m² by a few ulp: \
                          round-off ~ n·ε ≈ 6e-14, so 1e-10 only fails on a different formula, constant or cutoff"
                        .into(),
                },
            );
            cmd(0, 1, 1)
        }
        LammpsCase::Steps2000 => {
            let (dir, frames) = lammps_seed(tmp, &scene, 1, &DeckOptions { steps: 2000, dump_every: 2000, thermo_every: 1000 })?;
            let last =
                frames.last().filter(|f| f.step == 2000).ok_or_else(|| Error::External("LAMMPS dumped no step 2000".into()))?;
            std::fs::write(tmp.join("final.lammpstrj"), frame_text(&dir.join("dump.lammpstrj"), last.step)?)
                .map_err(|e| Error::io(tmp, e))?;
            outputs.push((dir.join("in.deck"), dest("paper_2000_steps", "in.deck")));
            outputs.push((tmp.join("final.lammpstrj"), dest("paper_2000_steps", "final.lammpstrj")));
            put("seed", 1.0, exact("the random start's seed (exact)"));
            put("steps", 2000.0, exact("steps of 1.6e-8 s (exact)"));
            put(
                "position_difference_over_radius",
                0.0,
                Tolerance {
                    abs: Some(1e-6),
                    rel: None,
                    why: "max_i |x_i − x_i,LAMMPS| / R after 2000 steps from the same start; the two integrators take the \
                          same steps in the same order, so only the forces' round-off (1e-15 of the touching force) and its growth \
                          through contacts that form within the 2000 steps separate them"
                        .into(),
                },
            );
            cmd(2000, 1, 2000)
        }
        LammpsCase::Chains => {
            let (steps, every) = CHAIN_STEPS;
            let opts = DeckOptions { steps, dump_every: every, thermo_every: every };
            for seed in CHAIN_SEEDS {
                let (dir, frames) = lammps_seed(tmp, &scene, seed, &opts)?;
                let metrics = crate::dem::run::dump_metrics(&scene, &frames, &dir.join("dump.lammpstrj"))?;
                let csv = tmp.join(format!("metrics_seed{seed}.csv"));
                crate::dem::run::write_metrics_csv(&csv, &metrics)?;
                outputs.push((csv, dest("paper_chains", &format!("metrics_seed{seed}.csv"))));
                if seed == CHAIN_SEEDS[0] {
                    outputs.push((dir.join("in.deck"), dest("paper_chains", "in.deck")));
                }
            }
            put("seeds", CHAIN_SEEDS.len() as f64, exact("LAMMPS runs from seeds 1, 2, 3 (exact)"));
            put("steps", steps as f64, exact("steps of 1.6e-8 s per run (exact)"));
            put("dump_every", every as f64, exact("steps between dumps (exact)"));
            CHAIN_SEEDS.iter().map(|&s| cmd(steps, s, every)).collect::<Vec<_>>().join(" ; ")
        }
    };
    Ok(Made { command, inputs: vec![LAMMPS_SCENE.to_string()], outputs, values, tolerances })
}

/// The text of the frame at `step` in a LAMMPS text dump, verbatim.
fn frame_text(dump: &Path, step: u64) -> Result<String> {
    let text = std::fs::read_to_string(dump).map_err(|e| Error::io(dump, e))?;
    let lines: Vec<&str> = text.lines().collect();
    let mut k = 0;
    while k + 3 < lines.len() {
        let n: usize =
            lines[k + 3].trim().parse().map_err(|_| Error::input(dump, format!("line {}: not a dump header", k + 4)))?;
        if lines[k + 1].trim() == step.to_string() {
            return Ok(lines[k..(k + 9 + n).min(lines.len())].join("\n") + "\n");
        }
        k += 9 + n;
    }
    Err(Error::input(dump, format!("no frame at step {step}")))
}
