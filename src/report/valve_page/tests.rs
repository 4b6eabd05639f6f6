use super::*;

fn baseline_of(root: &Path) -> String {
    let stamp = Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
    let mut page = Page::new("Valve", &stamp, &[]);
    baseline(&mut page, root);
    page.finish()
}

/// The baseline table shows the valve pipeline's rows of `bench.json`, typed; it says
/// what to run where there are none, and why where the file is not a bench record.
#[test]
fn baseline_reads_the_valve_rows_of_bench_json() {
    let root = tempfile::tempdir().unwrap();
    assert!(baseline_of(root.path()).contains("<b>Not in this folder yet.</b> <code>mrbench bench valve</code> (about"));
    let bench = root.path().join("reports/bench");
    std::fs::create_dir_all(&bench).unwrap();
    let row = super::super::bench_rows::BenchRow {
        family: "valve".into(),
        task: "valve pipeline, 4 currents".into(),
        input: "gmsh/valve.msh".into(),
        size: 4,
        mrbench_s: 0.5,
        mrbench_error: None,
        external: Some("GetDP + slit formulas".into()),
        external_s: Some(20.0),
        external_error: None,
        speedup: Some(40.0),
    };
    let other = super::super::bench_rows::BenchRow { family: "flow".into(), task: "flow slit".into(), ..row.clone() };
    std::fs::write(bench.join("bench.json"), serde_json::to_string(&[row, other]).unwrap()).unwrap();
    let html = baseline_of(root.path());
    assert!(
        html.contains(
            "<td>valve pipeline, 4 currents</td><td>0.500</td><td>GetDP + slit formulas</td><td>20.000</td><td>40.0×</td>"
        ),
        "{html}"
    );
    assert!(!html.contains("flow slit"));
    std::fs::write(bench.join("bench.json"), "{}").unwrap();
    assert!(baseline_of(root.path()).contains("not a bench.json this version reads"));
}
