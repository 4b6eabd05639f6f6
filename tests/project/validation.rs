//! The accuracy gate as a test: every registered case passes on the committed references,
//! and a changed input makes it fail.

use mrbench::check::{self, Ctx};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_registered_case_passes() {
    let report = check::run(&Ctx::new(root(), false, true), None);
    for e in &report.errors {
        eprintln!("{}: {}", e.case, e.message);
    }
    for r in report.rows.iter().filter(|r| !r.pass) {
        eprintln!("FAIL {} {}: {} vs {} (tol {})", r.case, r.quantity, r.value, r.reference, r.tolerance);
    }
    assert!(report.passed());
    assert!(report.rows.len() >= 40);
    // The check table as a snapshot: what each row checks, against what and within what.
    // Values are left out: many are differences at round-off (1e-15 of a force), which move
    // with the machine; the models' values are in tests/models/snapshots.rs. References to 6
    // significant digits (records and closed forms), tolerances to 3.
    let sig = |x: f64, d: usize| if x == 0.0 { "0".to_string() } else { format!("{:.*e}", d - 1, x) };
    // The damper case runs only where the third-party data folder is beside the checkout (not
    // on a fresh clone): its rows are left out so the snapshot is the same on both.
    let table: Vec<String> = report
        .rows
        .iter()
        .filter(|r| r.case != "valve/damper_measurements")
        .map(|r| {
            format!(
                "{} | {} | {:?} | reference {} | tolerance {} | {}",
                r.case,
                r.quantity,
                r.kind,
                sig(r.reference, 6),
                sig(r.tolerance, 3),
                if r.pass { "pass" } else { "FAIL" }
            )
        })
        .collect();
    insta::assert_snapshot!("check_table", table.join("\n"));
}

fn copy_project(dst: &Path) {
    for dir in ["gmsh", "reference/gmsh/square", "reference/gmsh/valve"] {
        std::fs::create_dir_all(dst.join(dir)).unwrap();
        for f in std::fs::read_dir(root().join(dir)).unwrap() {
            let f = f.unwrap();
            if f.path().is_file() {
                std::fs::copy(f.path(), dst.join(dir).join(f.file_name())).unwrap();
            }
        }
    }
}

#[test]
fn a_changed_mesh_makes_its_record_stale_and_the_gate_fail() {
    let dir = tempfile::tempdir().unwrap();
    copy_project(dir.path());
    let p = dir.path().join("gmsh/square_41.msh");
    let text = std::fs::read_to_string(&p).unwrap().replacen("0.2000000000000003 0 0", "0.2000000000000004 0 0", 1);
    std::fs::write(&p, text).unwrap();
    let report = check::run(&Ctx::new(dir.path().to_path_buf(), false, true), None);
    assert!(!report.passed());
    let e = report.errors.iter().find(|e| e.case == "mesh/square_encodings").expect("stale record reported");
    assert!(e.message.contains("gmsh/square_41.msh changed"), "{}", e.message);
    assert!(e.message.contains("mrbench reference regen gmsh/square"), "{}", e.message);
}

#[test]
fn a_wrong_region_area_fails_its_quantity() {
    // same mesh bytes under a fresh record, but one triangle of "left" moved to "right":
    // the exact-area comparison must fail while the hashes still match.
    let dir = tempfile::tempdir().unwrap();
    copy_project(dir.path());
    let p = dir.path().join("gmsh/square.msh");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k =
        lines.iter().position(|l| l.split_whitespace().nth(1) == Some("2") && l.split_whitespace().nth(3) == Some("1")).unwrap();
    let mut f: Vec<&str> = lines[k].split_whitespace().collect();
    f[3] = "2";
    lines[k] = f.join(" ");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let rec = dir.path().join("reference/gmsh/square/record.toml");
    let new_hash = mrbench::io::sha256_file(&p).unwrap();
    let old_hash = mrbench::io::sha256_file(&root().join("gmsh/square.msh")).unwrap();
    let r = std::fs::read_to_string(&rec).unwrap().replace(&old_hash, &new_hash);
    std::fs::write(&rec, r).unwrap();
    // the edited record sealed again, as `mrbench reference approve` does
    assert!(!mrbench::reference::approve(dir.path(), "gmsh/square").unwrap().is_empty());
    let report = check::run(&Ctx::new(dir.path().to_path_buf(), false, true), Some(check::Family::Mesh));
    let left = report.rows.iter().find(|r| r.case == "mesh/square_measures" && r.quantity == "measure left").unwrap();
    assert!(!left.pass, "area {} passed against 1", left.value);
}
