//! The binary as a user runs it: help texts, exit codes, machine-readable output, reports.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn mrbench(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mrbench")).args(args).current_dir(cwd).env("CI", "true").output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    let top = mrbench(&["--help"], &root());
    assert!(top.status.success());
    let text = stdout(&top);
    for sub in ["mesh", "field", "flow", "dem", "valve", "check", "report", "bench", "reference"] {
        assert!(text.contains(sub), "top-level help lists {sub}");
        let o = mrbench(&[sub, "--help"], &root());
        assert!(o.status.success(), "{sub} --help");
        let h = stdout(&o);
        assert!(h.len() > 200, "{sub} --help is too short:\n{h}");
        if !["mesh", "reference"].contains(&sub) {
            assert!(h.contains("Example"), "{sub} --help has an example:\n{h}");
        }
    }
    for sub in
        [["mesh", "info"], ["mesh", "convert"], ["mesh", "locate"], ["reference", "regen"], ["flow", "slit"], ["flow", "duct"]]
    {
        let h = stdout(&mrbench(&[sub[0], sub[1], "--help"], &root()));
        assert!(h.contains("Example"), "{sub:?} --help has an example:\n{h}");
    }
}

#[test]
fn bad_usage_exits_2() {
    for args in [
        &["nonsense"][..],
        &["check", "--family", "magic"],
        &["mesh", "locate", "gmsh/valve.msh", "--point", "1,x"],
        &["mesh", "info"],
    ] {
        let o = mrbench(args, &root());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let o = mrbench(&["check", "--family", "magic"], &root());
    assert!(stderr(&o).contains("mesh") && stderr(&o).contains("field"), "lists valid names: {}", stderr(&o));
}

#[test]
fn bad_mesh_exits_2_naming_file_and_line() {
    let o = mrbench(&["mesh", "info", "tests/inputs/bad/node_out_of_range.msh"], &root());
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim(),
        "mrbench: error: tests/inputs/bad/node_out_of_range.msh:20: element 3 refers to node 7, which $Nodes does not define"
    );
    let o = mrbench(&["mesh", "info", "no/such.msh"], &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such.msh"));
}

#[test]
fn mesh_info_json() {
    let o = mrbench(&["mesh", "info", "gmsh/valve_41_bin.msh", "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["format"]["version"], "4.1");
    assert_eq!(v["format"]["binary"], true);
    assert!(v["nodes"].as_u64().unwrap() > 1000);
    let regions = v["regions"].as_array().unwrap();
    let names: Vec<&str> = regions.iter().filter_map(|r| r["name"].as_str()).collect();
    for n in ["core", "mr", "aluminium", "coil_plus", "coil_minus", "air", "outer"] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    assert!(v["bounding_box_m"]["min"][0].as_f64().unwrap() < 0.0);
    let csv = stdout(&mrbench(&["mesh", "info", "gmsh/square.msh", "--format", "csv"], &root()));
    assert!(csv.starts_with("region,tag,dim,elements,measure,unit\n"), "{csv}");
}

#[test]
fn mesh_info_warns_of_elements_in_no_physical_group() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("tests/inputs/good_v22.msh")).unwrap();
    // the edge (line element 1) in no group, as gmsh -save_all writes it, and no name for it
    let p = dir.path().join("save_all.msh");
    std::fs::write(&p, text.replace("2\n1 2 \"edge\"\n", "1\n").replace("1 1 2 2 1 1 2", "1 1 2 0 1 1 2")).unwrap();
    let o = mrbench(&["mesh", "info", p.to_str().unwrap()], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("save_all.msh: 1 of 1 line2 elements are in no physical group (tag 0)"), "{}", stderr(&o));
    let o = mrbench(&["mesh", "info", "gmsh/square.msh"], &root());
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn mesh_locate_and_convert() {
    let o = mrbench(&["mesh", "locate", "gmsh/valve.msh", "--point", "0,0", "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["region"], "mr");
    let o = mrbench(&["mesh", "locate", "gmsh/valve.msh", "--point", "5,5"], &root());
    assert_eq!(o.status.code(), Some(2));
    let dir = tempfile::tempdir().unwrap();
    for ext in ["msh", "vtu"] {
        let out = dir.path().join(format!("v.{ext}"));
        let o = mrbench(&["mesh", "convert", "gmsh/valve_41.msh", out.to_str().unwrap()], &root());
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(out.metadata().unwrap().len() > 10_000);
    }
    let o = mrbench(&["mesh", "convert", "gmsh/valve_41.msh", dir.path().join("v.obj").to_str().unwrap()], &root());
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_passes_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(&["check", "--quick", "--out", dir.path().to_str().unwrap(), "--format", "json"], &root());
    assert_eq!(o.status.code(), Some(0), "{}\n{}", stdout(&o), stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("check.json")).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert!(rows.len() >= 40);
    assert!(rows.iter().all(|r| r["pass"] == true));
    for key in ["case", "quantity", "value", "reference", "error", "tolerance", "source"] {
        assert!(rows[0].get(key).is_some(), "{key}");
    }
    // one family alone: its cases only
    let o = mrbench(&["check", "--family", "dem", "--quick", "--out", dir.path().to_str().unwrap(), "--format", "json"], &root());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("check.json")).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert!(!rows.is_empty() && rows.iter().all(|r| r["family"] == "dem"));
}

#[test]
fn check_exits_1_on_a_stale_record() {
    let dir = tempfile::tempdir().unwrap();
    for d in ["gmsh", "reference/gmsh/square", "reference/gmsh/valve"] {
        std::fs::create_dir_all(dir.path().join(d)).unwrap();
        // the files only: gmsh/templates/ is no part of a record
        for f in std::fs::read_dir(root().join(d)).unwrap().map(|f| f.unwrap().path()).filter(|p| p.is_file()) {
            std::fs::copy(&f, dir.path().join(d).join(f.file_name().unwrap())).unwrap();
        }
    }
    let geo = dir.path().join("gmsh/valve.geo");
    let text = std::fs::read_to_string(&geo).unwrap() + "// edited\n";
    std::fs::write(&geo, text).unwrap();
    let o =
        mrbench(&["check", "--root", dir.path().to_str().unwrap(), "--out", dir.path().join("out").to_str().unwrap()], &root());
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stderr(&o).contains("stale record"), "{}", stderr(&o));
    let list = mrbench(&["reference", "list", "--root", dir.path().to_str().unwrap()], &root());
    assert!(stdout(&list).contains("STALE"), "{}", stdout(&list));
}

#[test]
fn reference_list_and_show() {
    let o = mrbench(&["reference", "list", "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let ids: Vec<&str> = v.as_array().unwrap().iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert!(ids.contains(&"gmsh/valve") && ids.contains(&"gmsh/square"));
    // every record is fresh; a record of third-party data (under ../shared/, which a user's
    // fresh clone lacks) may only miss that data, and only when the folder is absent
    let shared = root().join("../shared/data").exists();
    for r in v.as_array().unwrap() {
        for s in r["stale"].as_array().unwrap() {
            let path = s["path"].as_str().unwrap_or("");
            assert!(!shared && path.starts_with("../shared/") && s["status"] == "missing", "{}: {s}", r["id"]);
        }
    }
    let o = mrbench(&["reference", "show", "gmsh/valve"], &root());
    assert!(stdout(&o).contains("version = \"4.8.4\""));
    let o = mrbench(&["reference", "show", "gmsh/nothing"], &root());
    assert_eq!(o.status.code(), Some(2));
    let o = mrbench(&["reference", "regen", "gmsh/nothing"], &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("gmsh/valve"), "lists the cases: {}", stderr(&o));
}

#[test]
fn a_record_with_an_unknown_key_is_rejected_naming_key_and_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("reference/gmsh/square");
    std::fs::create_dir_all(&d).unwrap();
    let text = std::fs::read_to_string(root().join("reference/gmsh/square/record.toml")).unwrap();
    std::fs::write(d.join("record.toml"), text.replace("package = ", "packag = ")).unwrap();
    let o = mrbench(&["reference", "show", "gmsh/square", "--root", dir.path().to_str().unwrap()], &root());
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("record.toml") && e.contains("unknown field `packag`") && e.contains("line"), "{e}");
}

#[test]
fn pending_families_say_so() {
    // every family is built now (bench dem included, which runs minutes): unknown subcommands
    // are bad usage
    for sub in ["flow", "field", "dem"] {
        let o = mrbench(&[sub, "anything"], &root());
        assert_eq!(o.status.code(), Some(2), "an unknown {sub} subcommand is bad usage");
    }
}

#[test]
fn report_writes_pages_with_real_plots() {
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(&["report", "--out", dir.path().to_str().unwrap()], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let index = std::fs::read_to_string(dir.path().join("index.html")).unwrap();
    assert!(index.contains("revision") && index.contains("Accuracy gate") && index.contains("mesh/valve_measures"));
    let mesh = std::fs::read_to_string(dir.path().join("mesh.html")).unwrap();
    assert!(mesh.matches("<svg").count() >= 4);
    for png in ["mesh_valve_regions.png", "mesh_valve_size.png", "mesh_valve_sizes.png", "mesh_square_regions.png"] {
        let bytes = std::fs::read(dir.path().join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
    }
    let mut layout = Vec::new();
    for page in ["index.html", "mesh.html", "field.html", "flow.html", "dem.html"] {
        let html = std::fs::read_to_string(dir.path().join(page)).unwrap();
        let grab = |open: &str, close: &str| -> Vec<String> {
            html.split(open).skip(1).map(|s| s.split(close).next().unwrap().to_string()).collect()
        };
        layout.push(format!(
            "{page}: h1 {:?} h2 {:?} figures {}",
            grab("<h1>", "</h1>"),
            grab("<h2>", "</h2>"),
            html.matches("<figure>").count()
        ));
    }
    insta::assert_snapshot!(layout.join("\n"));
}

#[test]
fn bench_times_mrbench_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(
        &["bench", "mesh", "--repeat", "1", "--nodes", "2000", "--out", dir.path().to_str().unwrap(), "--format", "json"],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    assert!(rows.len() >= 5);
    assert!(rows.iter().all(|r| r["mrbench_s"].as_f64().unwrap() > 0.0));
    assert!(dir.path().join("bench.json").exists());
}

#[test]
fn bench_flow_reports_time_and_accuracy() {
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(&["bench", "flow", "--repeat", "1", "--out", dir.path().to_str().unwrap(), "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    let slit: Vec<_> = rows.iter().filter(|r| r["task"].as_str().unwrap().starts_with("slit")).collect();
    let duct: Vec<_> = rows.iter().filter(|r| r["task"].as_str().unwrap().starts_with("duct")).collect();
    assert_eq!((slit.len(), duct.len()), (3, 6));
    // the slit round trip is exact to round-off amplified by the cubic's conditioning
    assert!(slit.iter().all(|r| r["mrbench_error"].as_f64().unwrap() < 1e-12), "{slit:?}");
    // every duct row reaches the accuracy its mesh gives (the report's ladder: ≤ 1e-3); the
    // two set the interior point against ALG2 to the same 1e-6 (far from arrest, near it) and
    // both reach it; the last is beside Rheolef at equal accuracy, timed where it is installed
    let (beside, rest) = duct.split_at(3);
    let (methods, rheolef) = rest.split_at(2);
    for r in methods {
        assert!(r["mrbench_error"].as_f64().unwrap() <= 1e-5 && r["external_error"].as_f64().unwrap() <= 1e-4, "{r}");
    }
    for r in beside {
        assert!(r["mrbench_error"].as_f64().unwrap() < 1e-3, "{r}");
        assert!(r["external_s"].as_f64().unwrap() > 0.0 && r["speedup"].as_f64().unwrap() > 0.0, "{r}");
    }
    let r = &rheolef[0];
    assert!(r["mrbench_error"].as_f64().unwrap() <= 1e-3, "{r}");
    if mrbench::flow::rheolef::installed() {
        assert!(r["external_error"].as_f64().unwrap() <= 1e-3 && r["speedup"].as_f64().unwrap() > 0.0, "{r}");
    } else {
        assert!(r["external"].as_str().unwrap().contains("not installed") && r["external_s"].is_null(), "{r}");
    }
}

#[test]
fn field_solve_prints_probes_as_json_and_writes_the_solution() {
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(
        &[
            "field",
            "solve",
            "reference/scenes/valve_linear.toml",
            "--current",
            "2",
            "--format",
            "json",
            "--out",
            dir.path().to_str().unwrap(),
        ],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let probes = v["probes"].as_array().unwrap();
    let centre = probes.iter().find(|p| p["name"] == "gap_centre").unwrap();
    let b = centre["b_abs_t"][0].as_f64().unwrap();
    // the magnetic circuit bound: B in the MR channel ≤ μ0 μr N I / g (iron drop and
    // leakage only lower it), and well above the all-air value μ0 N I / g
    let (mu0, n_i, g) = (1.25663706212e-6, 140.0 * 2.0, 3e-3);
    assert!(b < mu0 * 5.0 * n_i / g && b > mu0 * n_i / g, "{b}");
    let line = probes.iter().find(|p| p["name"] == "pole_to_pole").unwrap();
    assert_eq!(line["s_m"].as_array().unwrap().len(), 31);
    // linear: W = ½ λ I
    let (w, lambda) = (v["energy_j"].as_f64().unwrap(), v["flux_linkage_wb"].as_f64().unwrap());
    assert!((w - 0.5 * lambda * 2.0).abs() <= 1e-9 * w, "{w} {lambda}");
    assert!(dir.path().join("field.msh").exists() && dir.path().join("field.vtu").exists());
    assert_eq!(v["forces"].as_array().unwrap().len(), 0, "the valve scene asks for no force");
    // a scene with [[forces]]: the C-core's pull on its upper half, downward, within 10 % of
    // B_c² A_pole/2μ0 at the probe's B (fringing adds ~5 %: check field/c_core_exact)
    let o = mrbench(
        &["field", "solve", "reference/scenes/c_core.toml", "--format", "json", "--out", dir.path().to_str().unwrap()],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let f = &v["forces"][0];
    let bc = v["probes"][0]["b_abs_t"][0].as_f64().unwrap();
    let ideal = bc * bc * 10e-3 * 0.02 / (2.0 * mu0);
    assert!(
        f["name"] == "core_upper" && f["f_y_n"].as_f64().unwrap() < -ideal && f["f_y_n"].as_f64().unwrap() > -1.1 * ideal,
        "{f} {ideal}"
    );
    // a bad scene key is exit 2 naming the key and the file
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(root().join("reference/scenes/valve_linear.toml")).unwrap();
    std::fs::write(&bad, text.replace("length_unit", "lenght_unit").replace("../../gmsh", root().join("gmsh").to_str().unwrap()))
        .unwrap();
    let o = mrbench(&["field", "solve", bad.to_str().unwrap()], &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("lenght_unit") && stderr(&o).contains("bad.toml"), "{}", stderr(&o));
}

#[test]
fn flow_slit_takes_its_yield_profile_from_a_field_solution() {
    let args = |gap: &str| {
        vec![
            "flow",
            "slit",
            "--gap",
            gap,
            "--width",
            "1e-3",
            "--length",
            "20e-3",
            "--viscosity",
            "0.112",
            "--field-scene",
            "reference/scenes/valve_linear.toml",
            "--field-current",
            "2",
            "--flow-rate",
            "1e-5",
            "--format",
            "json",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<String>>()
    };
    let a = args("3e-3");
    let o = mrbench(&a.iter().map(String::as_str).collect::<Vec<_>>(), &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["model"], "modified-buckingham-profile");
    // the field across the gap is 0.54–0.62 T at 2 A (field_solve test): Δp lies between the
    // Buckingham values for the smallest and the largest yield stress the profile holds
    let dp = v["pressure_drop_pa"].as_f64().unwrap();
    let bound = |tau: &str| {
        let o = mrbench(
            &[
                "flow",
                "slit",
                "--gap",
                "3e-3",
                "--width",
                "1e-3",
                "--length",
                "20e-3",
                "--viscosity",
                "0.112",
                "--yield-stress",
                tau,
                "--flow-rate",
                "1e-5",
                "--format",
                "json",
            ],
            &root(),
        );
        serde_json::from_str::<serde_json::Value>(&stdout(&o)).unwrap()["pressure_drop_pa"].as_f64().unwrap()
    };
    let law = mrbench::flow::fluid::CarlsonJolly::MRF_132DG;
    use mrbench::flow::fluid::YieldLaw;
    let (lo, hi) = (bound(&law.yield_stress(0.5).to_string()), bound(&law.yield_stress(0.65).to_string()));
    assert!(dp > lo && dp < hi, "{lo} < {dp} < {hi}");
    // a probe that does not span the gap is bad usage naming both lengths
    let a = args("1e-3");
    let o = mrbench(&a.iter().map(String::as_str).collect::<Vec<_>>(), &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("3e-3 m long") && stderr(&o).contains("--gap is 1e-3"), "{}", stderr(&o));
}

#[test]
fn field_sweep_reports_b_and_inductance_per_current() {
    let o =
        mrbench(&["field", "sweep", "reference/scenes/valve_linear.toml", "--currents", "1,2,3", "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let centre: Vec<&serde_json::Value> = v.as_array().unwrap().iter().filter(|r| r["probe"] == "gap_centre").collect();
    assert_eq!(centre.len(), 3);
    let b: Vec<f64> = centre.iter().map(|r| r["b_abs_t"].as_f64().unwrap()).collect();
    // linear iron: B ∝ I and L = λ/I = dλ/dI, to the solver's round-off
    assert!((b[1] - 2.0 * b[0]).abs() <= 1e-9 * b[1] && (b[2] - 3.0 * b[0]).abs() <= 1e-9 * b[2], "{b:?}");
    for r in &centre {
        let (l, li) = (r["inductance_h"].as_f64().unwrap(), r["incremental_inductance_h"].as_f64().unwrap());
        assert!((l - li).abs() <= 1e-9 * l, "{l} {li}");
    }
}

/// A copy of record `id` and every file it lists under a fresh root.
fn copy_record(dst: &Path, id: &str) {
    let rec = mrbench::reference::LoadedRecord::load(&root(), id).unwrap();
    let files = rec.record.inputs.iter().chain(&rec.record.outputs).map(|f| f.path.clone());
    for rel in files.chain([format!("reference/{id}/record.toml")]) {
        let to = dst.join(&rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(root().join(&rel), to).unwrap();
    }
}

/// The record's own entries are sealed: a loosened tolerance, a moved value, a rewritten file
/// hash and a removed seal each make the record stale naming what changed (a rewritten hash as
/// the record's edit, not as the file's); `reference approve` seals an edit of the record's
/// text again and refuses when a file no longer has its recorded hash.
#[test]
fn an_edit_of_a_record_is_named_until_it_is_approved() {
    use mrbench::reference::{HashStatus, LoadedRecord, seal::SealChange};
    let id = "lammps/paper_forces";
    let dir = tempfile::tempdir().unwrap();
    copy_record(dir.path(), id);
    let file = dir.path().join(format!("reference/{id}/record.toml"));
    let edit = |from: &str, to: &str| {
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains(from), "{from}");
        std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
    };
    let stale = || -> Vec<HashStatus> {
        LoadedRecord::load(dir.path(), id).unwrap().verify(dir.path()).into_iter().filter(|s| !s.is_match()).collect()
    };
    let edited = |entry: &str| HashStatus::RecordEdited { change: SealChange::Edited { entry: entry.into() } };
    assert_eq!(stale(), []);

    edit("abs = 0.0000000001", "abs = 0.001");
    edit("particles = 1000.0", "particles = 1001.0");
    assert_eq!(stale(), [edited("tolerances/force_difference_over_touching"), edited("values/particles")]);
    let root_arg = dir.path().to_str().unwrap();
    let list = mrbench(&["reference", "list", "--root", root_arg], &root());
    assert!(stdout(&list).contains("STALE: record entry tolerances/force_difference_over_touching edited"), "{}", stdout(&list));
    let o = mrbench(&["reference", "approve", id, "--root", root_arg], &root());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("tolerances/force_difference_over_touching") && stdout(&o).contains("values/particles"));
    assert_eq!(stale(), []);

    let rec = LoadedRecord::load(dir.path(), id).unwrap();
    let input = &rec.record.inputs[0];
    edit(&input.sha256, &"0".repeat(64));
    assert_eq!(stale(), [edited(&format!("inputs/{}", input.path))], "named as the record's edit, not the file's");
    let o = mrbench(&["reference", "approve", id, "--root", root_arg], &root());
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stderr(&o).contains(&format!("{} changed", input.path)) && stderr(&o).contains("regen"), "{}", stderr(&o));

    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, &text[..text.find("[seal]").unwrap()]).unwrap();
    assert_eq!(stale().last(), Some(&HashStatus::RecordEdited { change: SealChange::Unsealed }));
}

/// With the guard off, a run whose numbers leave double precision is not printed as
/// a success: its end's energies are NaN, and it exits 1 saying so (its outputs are written).
#[test]
fn a_run_with_the_guard_off_that_goes_to_nan_exits_1_saying_so() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("reference/dem/paper.toml")).unwrap();
    let scene = [
        ("count = 1000", "count = 20"),
        ("steps = 500000", "steps = 200"),
        ("dt_s = 1.6e-8", "dt_s = 1e-4"),
        ("metrics_every = 5000", "metrics_every = 50"),
        ("dump_every = 50000", "dump_every = 100\n\n[guard]\nenabled = false"),
    ]
    .iter()
    .fold(text, |t, (a, b)| t.replace(a, b));
    let path = dir.path().join("nan.toml");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("out");
    let o = mrbench(&["dem", "run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"], &root());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("the end is not a number") && e.contains("after 200 steps") && e.contains("guard.enabled = false"), "{e}");
    assert!(out.join("run.json").exists() && out.join("metrics.csv").exists());
}

/// Output into a pipe whose reader has gone (`mrbench … | head`) ends the process quietly by
/// SIGPIPE, as other Unix tools do, instead of a panic with exit 101.
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mrbench"))
        .args(["field", "solve", "reference/scenes/valve_nonlinear.toml", "--format", "json", "-q", "--out"])
        .arg(dir.path())
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(o.status.code(), Some(101));
    assert!(o.status.success() || o.status.signal() == Some(13), "{:?}", o.status);
}

#[test]
fn the_exact_pair_answers_and_refuses_what_it_cannot_solve() {
    // the exact model: the force with its Maxwell-stress twin and the multipoles it took
    let o =
        mrbench(&["dem", "pair", "--separation", "5.25e-6", "--model", "exact", "--law", "linear", "--format", "json"], &root());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let (f, m) = (&v["force_n"], &v["exact"]["maxwell_force_n"]);
    let fz = f[2].as_f64().unwrap();
    assert!(fz > 0.0, "the second sphere (below the first, field along −z) is pulled up: {fz}");
    assert!((fz - m[2].as_f64().unwrap()).abs() < 1e-9 * fz.abs());
    assert!(v["exact"]["multipoles"].as_u64().unwrap() >= 8);
    // overlapping spheres, an unknown model and a missing dump are usage or input errors
    for (args, says) in [
        (vec!["dem", "pair", "--separation", "4e-6", "--model", "exact"], "--separation"),
        (vec!["dem", "pair", "--separation", "6e-6", "--model", "dipolar"], "--model dipolar"),
        (vec!["dem", "pair", "--separation", "6e-6", "--model", "exact", "--tolerance", "0"], "--tolerance"),
        (vec!["dem", "pair-error", "reference/dem/paper.toml", "--dump", "no/such.lammpstrj"], "no/such.lammpstrj"),
    ] {
        let o = mrbench(&args, &root());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

/// `dem shear` on the small MRF-132DG scene at two fields: one run, the second field scaled
/// from it (fixed dipoles, overdamped), the yield stresses in the ratio (M'/M)², the files
/// written, and a scene without [shear] refused by name.
#[test]
fn dem_shear_sweeps_fields_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = mrbench(
        &["dem", "shear", "reference/dem/shear_mrf132dg.toml", "--fields", "2e5,5e4", "--out", out, "--format", "json"],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    assert!(pts[0]["scaled_from_a_per_m"].is_null());
    assert_eq!(pts[1]["scaled_from_a_per_m"].as_f64(), Some(2e5));
    let (m0, m1) = (pts[0]["magnetisation_a_per_m"].as_f64().unwrap(), pts[1]["magnetisation_a_per_m"].as_f64().unwrap());
    let (p0, p1) = (pts[0]["peak_pa"].as_f64().unwrap(), pts[1]["peak_pa"].as_f64().unwrap());
    assert!(p0 > 0.0 && ((p1 / p0) / (m1 / m0).powi(2) - 1.0).abs() < 1e-12);
    for f in
        ["shear.json", "tau0_h.csv", "shear_0_samples.csv", "shear_1_metrics.csv", "shear_0.lammpstrj", "manifest-dem-shear.json"]
    {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let tau = std::fs::read_to_string(dir.path().join("tau0_h.csv")).unwrap();
    assert_eq!(tau.lines().count(), 3, "{tau}");
    // the valve reads the table (by increasing field) and the particle page the record
    use mrbench::valve::particle::{ParticleTau0, Tau0Kind};
    let table = ParticleTau0::read(&dir.path().join("tau0_h.csv"), Tau0Kind::Static).unwrap();
    assert_eq!(table.points.iter().map(|p| p.0).collect::<Vec<_>>(), vec![5e4, 2e5]);
    assert_eq!((table.dipoles.as_str(), table.points[1].1), ("fixed", p0));
    let rec: mrbench::dem::shear::record::ShearRecord =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("shear.json")).unwrap()).unwrap();
    assert_eq!(rec.points.len(), 2);
    for p in &rec.points {
        for f in &p.snapshots {
            assert!(dir.path().join(f).exists(), "{f}");
        }
    }
    // the scaled point has its run's configurations: it names that run's slabs, and writes none
    assert_eq!(rec.points[0].snapshots.len(), 2);
    assert_eq!(rec.points[1].snapshots, rec.points[0].snapshots);
    assert!(!dir.path().join("shear_1_start_slab.png").exists() && dir.path().join("shear_0_start_slab.png").exists());
    let o = mrbench(&["dem", "shear", "reference/dem/paper.toml", "--out", out], &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("reference/dem/paper.toml: no [shear] table"), "{}", stderr(&o));
}

/// The stability study of the small Verlet sheared scene: twice its step chatters (the guard
/// stops it and names the limit), and four times its rate moves the steady stress beyond three
/// standard errors of the scene's rate (the Mason-number dependence the particle page charts).
#[test]
fn dem_shear_stability_finds_where_the_step_and_the_rate_fail() {
    use mrbench::dem::shear::stability::{ShearStability, Verdict};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = mrbench(
        &[
            "dem",
            "shear-stability",
            "reference/dem/shear_small.toml",
            "--dt-factors",
            "1,2",
            "--rate-factors",
            "1,4",
            "--out",
            out,
        ],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s: ShearStability =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("shear_stability.json")).unwrap()).unwrap();
    assert_eq!(s.step.iter().map(|p| p.verdict).collect::<Vec<_>>(), vec![Verdict::Reference, Verdict::Stopped]);
    assert!(s.step[1].stopped.as_deref().unwrap().contains("chatter"), "{:?}", s.step[1].stopped);
    assert_eq!(s.largest_step_within, 1.0);
    assert_eq!(s.rate[1].verdict, Verdict::Off);
    assert!(s.rate[1].relative_difference > s.rate[1].relative_bound, "{:?}", s.rate[1]);
    assert!(s.rate_fails_by.as_deref().unwrap().contains("outside its error"));
    let o = mrbench(&["dem", "shear-stability", "reference/dem/shear_small.toml", "--dt-factors", "1", "--out", out], &root());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--dt-factors"), "{}", stderr(&o));
}
