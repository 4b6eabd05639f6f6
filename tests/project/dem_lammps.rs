//! LAMMPS interchange of the particle model: data files (round trip, what LAMMPS reads, bad
//! files), the exported deck (snapshot, refusals), dumps, and the LAMMPS records.

use mrbench::dem::lammps::{self, DeckOptions};
use mrbench::dem::lammps_files;
use mrbench::dem::model::particles::{Faces, Particles, SimBox};
use mrbench::dem::run;
use mrbench::dem::scene::Scene;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper() -> Scene {
    Scene::read(&root().join("reference/dem/paper.toml")).unwrap()
}

/// A small walled scene of the paper's material (the paper's file with fewer, closer spheres).
fn small() -> Scene {
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml"))
        .unwrap()
        .replace("count = 1000", "count = 12")
        .replace("size_m = [80e-6, 80e-6, 80e-6]", "size_m = [30e-6, 30e-6, 30e-6]")
        .replace("cutoff_diameters = 6.0", "cutoff_diameters = 2.0")
        .replace("steps = 500000", "steps = 40")
        .replace("dump_every = 50000", "dump_every = 20");
    Scene::parse(&text, &root().join("reference/dem/small.toml")).unwrap()
}

fn lmp_installed() -> bool {
    let ok = mrbench::reference::installed("lmp");
    if !ok {
        eprintln!("lmp is not installed (apt-get install -y lammps): the LAMMPS run is skipped");
    }
    ok
}

#[test]
fn data_file_round_trip_is_exact() {
    let scene = paper();
    let mut sys = run::build(&scene, Some(7)).unwrap();
    for i in 0..sys.p.len() {
        sys.p.v[0][i] = 1e-3 * (i as f64).sin();
        sys.p.v[2][i] = -2.5e-4 * (i as f64).cos();
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("start.data");
    lammps_files::write_data(&path, &sys.p, &scene.sbox, scene.density, "round trip").unwrap();
    let d = lammps_files::read_data_file(&path).unwrap();
    assert_eq!(d.particles.x, sys.p.x, "positions round-trip bit for bit");
    assert_eq!(d.particles.v, sys.p.v);
    assert_eq!(d.particles.radius, sys.p.radius);
    assert_eq!((d.lo, d.hi), (scene.sbox.lo, scene.sbox.hi));
    for i in 0..d.particles.len() {
        // LAMMPS computes 4π/3·r³·ρ, we ρ·4/3·π·r³: the same to an ulp or two
        assert!((d.particles.mass[i] - sys.p.mass[i]).abs() <= 2.0 * f64::EPSILON * sys.p.mass[i]);
        // m → p = m·s → p/s: two roundings
        assert!((d.particles.m[2][i] - sys.p.m[2][i]).abs() <= 2.0 * f64::EPSILON * sys.p.m[2][i].abs());
    }
    // the scene reads the same file as its start
    assert_eq!(lammps_files::read_data(&path, scene.density).unwrap().x, sys.p.x);
    let e = lammps_files::read_data(&path, 7000.0).unwrap_err().to_string();
    assert!(e.contains("start.data") && e.contains("line 12") && e.contains("density 7800"), "{e}");
}

/// The column order is the one LAMMPS reads: LAMMPS dumps back what it read.
#[test]
fn lammps_reads_the_data_file_as_written() {
    if !lmp_installed() {
        return;
    }
    let scene = small();
    let sys = run::build(&scene, None).unwrap();
    let (tmp, r) = lammps::run_scene(&scene, &sys.p, &DeckOptions { steps: 0, dump_every: 1, thermo_every: 1 }, None, 1).unwrap();
    assert_eq!((r.steps, r.procs), (0, 1));
    let frames = lammps_files::read_dump(&tmp.path().join("dump.lammpstrj")).unwrap();
    let f = &frames[0];
    assert_eq!(f.len(), sys.p.len());
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        assert_eq!(f.column(c).unwrap(), sys.p.x[k].as_slice(), "{c}");
    }
    assert_eq!(f.column("radius").unwrap(), sys.p.radius.as_slice());
}

#[test]
fn bad_data_files_name_file_line_and_what_was_expected() {
    let scene = small();
    let sys = run::build(&scene, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.data");
    lammps_files::write_data(&good, &sys.p, &scene.sbox, scene.density, "good").unwrap();
    let text = std::fs::read_to_string(&good).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[9], "Atoms # hybrid");
    let edit = |k: usize, new: &str| {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[k] = new.to_string();
        l.join("\n") + "\n"
    };
    let first = lines[11];
    let cols: Vec<&str> = first.split_whitespace().collect();
    let cases: Vec<(&str, String, &str)> = vec![
        ("no_atoms_line", edit(2, ""), "line 10: no 'N atoms' line in the header"),
        ("unknown_header", edit(3, "1 atom kinds"), "line 4: unknown header line '1 atom kinds'"),
        ("bad_bound", edit(5, "0 abc xlo xhi"), "line 6: expected a box bound, found 'abc'"),
        ("too_few_columns", edit(11, &cols[..10].join(" ")), "line 12: expected 11 columns (hybrid sphere dipole"),
        ("bad_number", edit(11, &first.replacen(cols[3], "1.0e-5x", 1)), "line 12: column 4: expected y, m, found '1.0e-5x'"),
        ("bad_id", edit(11, &first.replacen("1 1 ", "13 1 ", 1)), "line 12: expected an atom id from 1 to 12, found '13'"),
        ("duplicate_atom", edit(12, first), "line 13: atom 1 is defined twice (first on line 12)"),
        ("zero_diameter", edit(11, &first.replacen(cols[5], "0", 1)), "line 12: column 6: diameter 0 is not positive"),
        ("truncated", lines[..15].join("\n") + "\n", "the Atoms section ends after 4 of 12 lines"),
        ("unknown_section", edit(9, "Bonds"), "line 10: unsupported section 'Bonds'"),
        ("not_a_section", edit(9, "Atomz"), "line 10: unknown header line 'Atomz'"),
    ];
    for (name, body, expected) in cases {
        let p = dir.path().join(format!("{name}.data"));
        std::fs::write(&p, body).unwrap();
        let e = lammps_files::read_data_file(&p).expect_err(name).to_string();
        assert!(e.starts_with(&p.display().to_string()), "{name}: {e}");
        assert!(e.contains(expected), "{name}: {e}\n  expected: {expected}");
    }
}

#[test]
fn the_paper_deck() {
    let scene = paper();
    let sys = run::build(&scene, None).unwrap();
    let deck = lammps::deck(&scene, &sys.p, &DeckOptions::steps(&scene, 20000), Some(1)).unwrap();
    insta::assert_snapshot!(deck);
    // every parameter reads back as the scene's double
    let r = scene.radius;
    let m = sys.p.mass[0];
    let xi = scene.inter.contact.xi;
    let kn = scene.inter.contact.kn;
    let word = |key: &str, k: usize| -> f64 {
        let l = deck.lines().find(|l| l.starts_with(key)).unwrap();
        l.split_whitespace().nth(k).unwrap().parse().unwrap()
    };
    assert_eq!(word("fix             drag", 4), 6.0 * std::f64::consts::PI * scene.inter.viscosity * r);
    assert_eq!(word("pair_style", 3), scene.inter.cutoff.unwrap());
    assert_eq!(word("pair_style", 7), 2.0 * xi * (kn / (m / 2.0)).sqrt());
    assert_eq!(word("fix             wall_z", 7), 2.0 * xi * (kn / m).sqrt());
    assert_eq!(word("timestep", 1), scene.dt);
    assert_eq!(word("neighbor", 1), scene.inter.skin);
}

#[test]
fn all_pairs_use_the_box_diagonal_and_periodic_axes_have_no_walls() {
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml"))
        .unwrap()
        .replace("cutoff_diameters = 6.0", "cutoff = \"all\"");
    let scene = Scene::parse(&text, Path::new("all.toml")).unwrap();
    let p = scene.particles().unwrap();
    let deck = lammps::deck(&scene, &p, &DeckOptions::of(&scene), None).unwrap();
    let diag = (3.0f64).sqrt() * 80e-6;
    assert_eq!(lammps::deck_cutoff(&scene), diag);
    assert!(deck.contains("all pairs (the cutoff"), "{deck}");
    let periodic = small().sbox;
    let scene = Scene { sbox: SimBox { faces: [Faces::Periodic, Faces::Walls, Faces::Walls], ..periodic }, ..small() };
    let deck = lammps::deck(&scene, &scene.particles().unwrap(), &DeckOptions::of(&scene), None).unwrap();
    assert!(deck.contains("boundary        p f f") && !deck.contains("xplane") && deck.contains("zplane"), "{deck}");
    let all = Scene { inter: mrbench::dem::system::Interactions { cutoff: None, ..scene.inter.clone() }, ..scene.clone() };
    let e = lammps::deck(&all, &scene.particles().unwrap(), &DeckOptions::of(&scene), None).unwrap_err().to_string();
    assert!(e.contains("all pairs with a periodic axis"), "{e}");
}

#[test]
fn what_lammps_cannot_run_is_refused_with_the_reason() {
    let path = small().path.clone();
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml")).unwrap();
    let s = Scene::parse(&text.replace("model = \"fixed\"", "model = \"mutual\""), &path).unwrap();
    let e = lammps::deck(&s, &paper().particles().unwrap(), &DeckOptions::of(&s), None).unwrap_err().to_string();
    assert!(e.contains("cannot export to LAMMPS faithfully") && e.contains("mutual dipole model"), "{e}");
    let s = Scene::parse(&text.replace("integrator = \"verlet\"", "integrator = \"overdamped\""), &path).unwrap();
    let e = lammps::deck(&s, &paper().particles().unwrap(), &DeckOptions::of(&s), None).unwrap_err().to_string();
    assert!(e.contains("overdamped integrator"), "{e}");
    let s = paper();
    let mut p = s.particles().unwrap();
    p.radius[3] *= 1.1;
    let e = lammps::deck(&s, &p, &DeckOptions::of(&s), None).unwrap_err().to_string();
    assert!(e.contains("particle 4") && e.contains("polydisperse"), "{e}");
    let far = text.replace("skin_diameters = 0.2", "skin_diameters = 0.2\nnear_diameters = 2.0\nfar_every = 8");
    let s = Scene::parse(&far, &path).unwrap();
    let e = lammps::deck(&s, &paper().particles().unwrap(), &DeckOptions::of(&s), None).unwrap_err().to_string();
    assert!(e.contains("multiple time stepping") && e.contains("far_every = 8"), "{e}");
}

/// The multiple-time-stepping keys: both or neither, a near radius inside the cutoff, a
/// whole number of steps ≥ 1; each error names the key.
#[test]
fn far_field_keys_are_checked() {
    let path = small().path.clone();
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml")).unwrap();
    let with =
        |extra: &str| Scene::parse(&text.replace("skin_diameters = 0.2", &format!("skin_diameters = 0.2\n{extra}")), &path);
    let s = with("near_diameters = 2.0\nfar_every = 8").unwrap();
    let far = s.inter.far.unwrap();
    assert_eq!((far.near, far.every), (2.0 * 2.0 * s.radius, 8));
    let e = with("near_diameters = 2.0").unwrap_err().to_string();
    assert!(e.contains("near_diameters") && e.contains("far_every") && e.contains("both"), "{e}");
    let e = with("near_diameters = 6.0\nfar_every = 8").unwrap_err().to_string();
    assert!(e.contains("dipoles.near_diameters") && e.contains("below the cutoff"), "{e}");
    let e = with("near_diameters = 2.0\nfar_every = 0").unwrap_err().to_string();
    assert!(e.contains("dipoles.far_every: expected a whole number of steps from 1 to") && e.ends_with("found 0"), "{e}");
    assert!(far.linear, "the default hold is linear");
    assert!(!with("near_diameters = 2.0\nfar_every = 8\nfar_hold = \"constant\"").unwrap().inter.far.unwrap().linear);
    // A name that is none of the holds: the line of `far_hold`, the name and the valid ones.
    let bad = with("near_diameters = 2.0\nfar_every = 8\nfar_hold = \"cubic\"");
    let e = bad.unwrap_err().to_string();
    let line = text.lines().position(|l| l.starts_with("skin_diameters")).unwrap() + 4;
    assert!(e.contains(&format!("line {line}, column 12")) && e.contains("cubic"), "{e}");
    assert!(e.contains("`linear`") && e.contains("`constant`"), "{e}");
    let e = with("far_hold = \"linear\"").unwrap_err().to_string();
    assert!(e.contains("dipoles.far_hold") && e.contains("needs"), "{e}");
}

#[test]
fn our_dumps_read_back_exactly() {
    let scene = small();
    let mut sys = run::build(&scene, None).unwrap();
    sys.compute_forces(scene.integrator.integrator().terms()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.lammpstrj");
    let mut w = lammps_files::DumpWriter::new(&path).unwrap();
    w.frame(0, &sys).unwrap();
    w.frame(5, &sys).unwrap();
    w.finish().unwrap();
    let frames = lammps_files::read_dump(&path).unwrap();
    assert_eq!(frames.iter().map(|f| f.step).collect::<Vec<_>>(), vec![0, 5]);
    let f = frames[1].vectors(["fx", "fy", "fz"], &path).unwrap();
    assert_eq!(f, sys.f);
    let p: Particles = frames[0].particles(scene.radius, scene.density, &path).unwrap();
    assert_eq!(p.x, sys.p.x);
    let cut = std::fs::read_to_string(&path).unwrap().lines().take(12).collect::<Vec<_>>().join("\n");
    std::fs::write(&path, cut).unwrap();
    let e = lammps_files::read_dump(&path).unwrap_err().to_string();
    assert!(e.contains("d.lammpstrj") && e.contains("expected an atom line"), "{e}");
}

/// `mrbench dem export-lammps` writes a deck that runs as written, serial and under MPI, and
/// LAMMPS' step agrees with ours.
#[test]
fn the_exported_deck_runs_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("small.toml");
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml"))
        .unwrap()
        .replace("count = 1000", "count = 60")
        .replace("size_m = [80e-6, 80e-6, 80e-6]", "size_m = [40e-6, 40e-6, 40e-6]");
    std::fs::write(&scene_path, &text).unwrap();
    let out = dir.path().join("deck");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_mrbench"))
        .args(["dem", "export-lammps", scene_path.to_str().unwrap(), "--steps", "300", "--seed", "4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("in.deck").is_file() && out.join("start.data").is_file());
    if !lmp_installed() {
        return;
    }
    let scene = Scene::read(&scene_path).unwrap();
    let res = run::run(
        &scene,
        &run::Overrides { steps: Some(300), seed: Some(4), ..Default::default() },
        &mut |_, _| {},
        &mut |_, _| Ok(()),
    )
    .unwrap();
    for np in [1, 2] {
        if np == 2 && !mrbench::reference::installed("mpirun") {
            continue;
        }
        let r = lammps::run_in(&out, np).unwrap();
        assert_eq!((r.steps, r.procs), (300, np));
        assert!(r.steps_per_s > 0.0 && r.wall_s >= r.loop_s);
        let dump = out.join("dump.lammpstrj");
        let last = lammps_files::read_dump(&dump).unwrap().pop().unwrap();
        assert_eq!(last.step, 300);
        let x = last.vectors(["x", "y", "z"], &dump).unwrap();
        let d = (0..x.len())
            .map(|i| (0..3).map(|k| (x[i][k] - res.final_state.x[k][i]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        assert!(d < 1e-9 * scene.radius, "np {np}: max |Δx| = {:.3e} R", d / scene.radius);
    }
}

/// The LAMMPS records against mrbench, the cheap ones (the 2000-step and chain comparisons run
/// in tests/validation.rs through the whole gate).
#[test]
fn the_lammps_force_record_agrees_particle_by_particle() {
    let ctx = mrbench::check::Ctx::new(root(), false, true);
    let cases: Vec<_> = mrbench::check::registry().into_iter().filter(|c| c.name == "dem/lammps_paper_forces").collect();
    let report = mrbench::check::run_with(&ctx, &cases, |_| {});
    assert!(report.errors.is_empty(), "{:?}", report.errors);
    let f = report.rows.iter().find(|r| r.quantity == "force_difference_over_touching").unwrap();
    assert!(f.pass && f.value < 1e-13, "max |ΔF| / F_touch = {:e}", f.value);
}

/// The chain record starts from our own starts: its step-0 metrics are mrbench's analysis of
/// the starts of seeds 1–3.
#[test]
fn the_chain_record_starts_from_our_starts() {
    let scene = paper();
    let dir = root().join("reference/lammps/paper_chains");
    for seed in mrbench::reference::CHAIN_SEEDS {
        let mut r = csv::Reader::from_path(dir.join(format!("metrics_seed{seed}.csv"))).unwrap();
        let first: mrbench::dem::analysis::Metrics = r.deserialize().next().unwrap().unwrap();
        let mut sys = run::build(&scene, Some(seed)).unwrap();
        sys.compute_forces(scene.integrator.integrator().terms()).unwrap();
        let ours = run::sample(&sys, &scene, 0, scene.dt);
        assert_eq!((first.step, first.contacts, first.clusters), (0, ours.contacts, ours.clusters), "seed {seed}");
        assert!((first.magnetic_energy_j - ours.magnetic_energy_j).abs() <= 1e-12 * ours.magnetic_energy_j.abs(), "seed {seed}");
    }
}
