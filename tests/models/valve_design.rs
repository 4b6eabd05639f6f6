//! The valves as parameters (`mrbench valve --design`): the built-in mesher's meshes carry the
//! gmsh meshes' groups and reproduce the committed mesh's field and Δp within the two meshes'
//! own errors; gmsh on the templates (skipped, saying so, where gmsh is not installed) gives
//! the committed meshes at the defaults and agrees with the built-in mesher on another design;
//! a design run writes its mesh, .geo and scene, which solve to the run's own numbers.

use mrbench::flow::fluid::CarlsonJolly;
use mrbench::mesh::{ReadOptions, read_msh};
use mrbench::valve::design::study::{self, Comparison, Level};
use mrbench::valve::design::{Design, Mesher};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether gmsh can run here; says so where it cannot.
fn gmsh(test: &str) -> bool {
    let ok = mrbench::mesh::gmsh::available();
    if !ok {
        eprintln!("{test}: skipped, gmsh is not on PATH (apt-get install -y gmsh)");
    }
    ok
}

/// B and Δp of the two meshes agree within the sum of their own errors, and that error is
/// small: at most 1 % of B (the meshes are fine enough for the pipeline's 5 % model choice).
fn assert_agree(c: &Comparison, what: &str) {
    for (q, x) in [("B", (|l: &Level| l.b_t) as fn(&Level) -> f64), ("Δp", |l: &Level| l.dp_reference_pa)] {
        let a = c.bound(x);
        assert!(
            a.difference <= a.bound,
            "{what}: {q} differs by {:e}, beyond the meshes' errors {:e}: {c:#?}",
            a.difference,
            a.bound
        );
        assert!(a.bound <= 0.01 * x(&c.b[0]), "{what}: the meshes' {q} errors {:e} are over 1 % of {q}: {c:#?}", a.bound);
    }
}

#[test]
fn the_default_design_on_the_builtin_mesher_reproduces_the_committed_mesh_run() {
    let c = study::builtin_against_committed(&root(), 3.0, 1e-5, &CarlsonJolly::MRF_132DG).unwrap();
    assert_agree(&c, "builtin vs gmsh/valve.msh");
}

#[test]
fn builtin_meshes_carry_the_groups_of_the_gmsh_meshes() {
    for (design, committed) in
        [(Design::planar_default(&root()), "gmsh/valve.msh"), (Design::annular_default(&root()), "gmsh/annular_valve.msh")]
    {
        let m = design.mesh(Mesher::Builtin, 1.0).unwrap().mesh;
        let g = read_msh(&root().join(committed), ReadOptions::default()).unwrap();
        assert_eq!(m.groups, g.groups, "{committed}");
        // every line element of the open boundary's group on its circle (the annular valve)
        if let mrbench::valve::design::Family::Annular(a) = &design.family {
            let lines = m.block(mrbench::mesh::ElementKind::Line2).unwrap();
            let worst = (0..lines.len())
                .filter(|&e| lines.physical[e] == 7)
                .flat_map(|e| lines.element(e).to_vec())
                .map(|n| (m.nodes[n as usize][0].hypot(m.nodes[n as usize][1]) - a.rb).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 4.0 * f64::EPSILON * a.rb, "a node of outer is {worst:e} m off the circle");
        }
    }
}

#[test]
fn gmsh_on_the_templates_at_the_defaults_gives_the_committed_meshes() {
    if !gmsh("gmsh_on_the_templates_at_the_defaults_gives_the_committed_meshes") {
        return;
    }
    for (design, committed) in
        [(Design::planar_default(&root()), "gmsh/valve.msh"), (Design::annular_default(&root()), "gmsh/annular_valve.msh")]
    {
        let m = design.mesh(Mesher::Gmsh, 1.0).unwrap().mesh;
        let d = read_msh(&root().join(committed), ReadOptions::default()).unwrap().diff(&m);
        assert_eq!((d.count_mismatches, d.element_mismatches, d.group_mismatches), (0, 0, 0), "{committed}");
        assert_eq!(d.max_coordinate_difference, 0.0, "{committed}");
    }
}

#[test]
fn gmsh_and_the_builtin_mesher_agree_on_another_design() {
    if !gmsh("gmsh_and_the_builtin_mesher_agree_on_another_design") {
        return;
    }
    let design = Design::read(&root().join("reference/designs/short_gap.toml"), &root()).unwrap();
    let c = study::meshers_compared(&design, 3.0, 1e-5, &CarlsonJolly::MRF_132DG).unwrap();
    assert_agree(&c, "short_gap.toml");
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_design_run_writes_its_mesh_geo_and_scene_which_solve_to_its_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, msh) = (tmp.path().join("out"), tmp.path().join("short.msh"));
    let o = Command::new(env!("CARGO_BIN_EXE_mrbench"))
        .args(["--out", out.to_str().unwrap(), "-q", "valve", "--design", "reference/designs/short_gap.toml"])
        .args(["--mesher", "builtin", "--currents", "3", "--flow-rates", "1e-5", "--duct-cells", "4"])
        .args(["--write-mesh", msh.to_str().unwrap()])
        .current_dir(root())
        .env("CI", "true")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = json(&out.join("valve.json"));
    // the design's channel: 2 mm wide (x), a 2 mm gap (y), 15 mm long
    assert!((run["channel"]["x"][1].as_f64().unwrap() - 1e-3).abs() < 1e-15, "{}", run["channel"]);
    assert!((run["length_m"].as_f64().unwrap() - 15e-3).abs() < 1e-15);
    let design = json(&out.join("design.json"));
    let check = &design["check"];
    assert_eq!(check["mesh"]["mesher"], "builtin");
    // the run's B at the channel centre is the design check's B on the same mesh
    let b = run["currents"][0]["b_centre_t"].as_f64().unwrap();
    assert!((b - check["b_t"].as_f64().unwrap()).abs() <= 1e-12 * b, "{b} vs {}", check["b_t"]);
    assert!(check["relative_change"].as_f64().unwrap() < 1e-2, "{check}");
    // the written scene solves, on the written mesh, to the same B
    assert!(msh.with_extension("geo").exists());
    let o = Command::new(env!("CARGO_BIN_EXE_mrbench"))
        .args(["--out", tmp.path().join("field").to_str().unwrap(), "-q", "--format", "json", "field", "solve"])
        .args([msh.with_extension("toml").to_str().unwrap(), "--current", "3"])
        .env("CI", "true")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let field: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let probes = field["probes"].as_array().unwrap();
    let centre = probes.iter().find(|p| p["name"] == "gap_centre").unwrap()["b_abs_t"][0].as_f64().unwrap();
    // the mesh written with 17 digits reads back to the same doubles: the same solve
    assert!((centre - b).abs() <= 1e-10 * b, "{centre} vs {b}");
}
