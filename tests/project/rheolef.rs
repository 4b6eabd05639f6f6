//! The duct solver against Rheolef's committed records on the same P1 meshes
//! (`flow/rheolef_same_mesh`, `reference/rheolef/`): Q* and u* at every vertex within the
//! tolerances the two solvers' stopping rules leave, and a record off by more fails.

use mrbench::check::{self, Ctx, Row};
use mrbench::reference::rheolef_recipes::{ALG2_FACTOR, ALG2_TOLERANCE, SAME_MESH};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_case(root: &Path) -> check::CheckReport {
    let cases: Vec<_> = check::registry().into_iter().filter(|c| c.name == "flow/rheolef_same_mesh").collect();
    check::run_with(&Ctx::new(root.to_path_buf(), false, true), &cases, |_| {})
}

fn row<'a>(rows: &'a [Row], quantity: &str) -> &'a Row {
    rows.iter().find(|r| r.quantity == quantity).unwrap_or_else(|| panic!("no row {quantity}"))
}

#[test]
fn the_duct_solver_agrees_with_rheolef_on_the_same_mesh() {
    let report = run_case(&root());
    assert!(report.errors.is_empty(), "{:?}", report.errors);
    for r in &report.rows {
        assert!(r.pass, "{} {}: {:e} against {:e} (allowed {:e})", r.case, r.quantity, r.value, r.reference, r.tolerance);
    }
    // three meshes checked vertex by vertex, three records: Q*, u*, coordinates each
    assert_eq!(report.rows.len(), 3 * SAME_MESH.len());
    // Bi = 0: the same linear system solved directly, to round-off
    let q = row(&report.rows, "duct_square_newtonian (Bi = 0): Q*");
    assert!(q.error <= 1e-12 * q.reference, "Newtonian Q* differs by {:e} of itself", q.error / q.reference);
    let u = row(&report.rows, "duct_square_newtonian (Bi = 0): ‖u* − u*_Rheolef‖ / ‖u*_N‖ (L2)");
    assert!(u.value <= 1e-12, "Newtonian u* differs by {:e}", u.value);
    // Bi = 0.2: the yield stress slows the flow, and the tolerance is ALG2_FACTOR · t · Q_N*
    for name in ["duct_square_bi02 (Bi = 0.2): Q*", "duct_1x3_bi02_p1 (Bi = 0.2): Q*"] {
        let q = row(&report.rows, name);
        let qn = q.tolerance / (ALG2_FACTOR * ALG2_TOLERANCE);
        assert!(q.reference < 0.7 * qn, "{name}: Q* {:e} is not well below the Newtonian {qn:e}", q.reference);
    }
}

#[test]
fn a_record_off_by_a_part_in_1e5_fails_the_comparison() {
    let dir = tempfile::tempdir().unwrap();
    for d in ["gmsh"].into_iter().chain(SAME_MESH.iter().map(|c| c.id)) {
        let (src, dst) = if d == "gmsh" {
            (root().join(d), dir.path().join(d))
        } else {
            (root().join("reference").join(d), dir.path().join("reference").join(d))
        };
        std::fs::create_dir_all(&dst).unwrap();
        for f in std::fs::read_dir(&src).unwrap().map(|f| f.unwrap()).filter(|f| f.path().is_file()) {
            std::fs::copy(f.path(), dst.join(f.file_name())).unwrap();
        }
    }
    let id = "rheolef/duct_square_bi02";
    let rec = dir.path().join("reference").join(id).join("record.toml");
    let text = std::fs::read_to_string(&rec).unwrap();
    let line = text.lines().find(|l| l.starts_with("flow_rate_star = ")).unwrap();
    let q: f64 = line["flow_rate_star = ".len()..].parse().unwrap();
    std::fs::write(&rec, text.replace(line, &format!("flow_rate_star = {:e}", q * (1.0 + 1e-5)))).unwrap();
    assert!(!mrbench::reference::approve(dir.path(), id).unwrap().is_empty());
    let report = run_case(dir.path());
    let r = row(&report.rows, "duct_square_bi02 (Bi = 0.2): Q*");
    assert!(!r.pass, "Q* {:e} passed against {:e} within {:e}", r.value, r.reference, r.tolerance);
}
