use super::*;
use crate::dem::study::{ModelRun, Score, StabilityRow};

/// The page builds where nothing has been run, and every section with nothing to draw says
/// which command fills it and how long that takes.
#[test]
fn builds_without_study_or_bench_files() {
    let (root, out) = scene_root();
    let html = page_of(root.path(), out.path());
    // configurations, metrics, stability, models; speed and scaling; the whole test
    for (command, sections) in [
        ("mrbench dem study</code> (about", 4),
        ("mrbench bench dem</code> (about", 1),
        ("mrbench dem whole-test --seeds 6</code> (about", 1),
    ] {
        let said = html.matches(&format!("<b>Not in this folder yet.</b> <code>{command}")).count();
        assert_eq!(said, sections, "{command}");
    }
    for png in ["dem_initial_xz.png", "dem_initial_xy.png", "dem_two_body_along.png", "dem_two_body_across.png"] {
        assert_eq!(&std::fs::read(out.path().join(png)).unwrap()[1..4], b"PNG", "{png}");
    }
}

/// A project root holding the paper's scene, and an empty report folder.
fn scene_root() -> (tempfile::TempDir, tempfile::TempDir) {
    let root = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(root.path().join("reference/dem")).unwrap();
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(here.join("reference/dem/paper.toml"), root.path().join("reference/dem/paper.toml")).unwrap();
    (root, tempfile::tempdir().unwrap())
}

fn page_of(root: &Path, out: &Path) -> String {
    let stamp = crate::report::Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
    let mut page = Page::new("Particles", &stamp, &[]);
    build(&mut page, root, out).unwrap();
    page.finish()
}

/// A study of one stability row and one scored model run, as `mrbench dem study` writes it.
fn small_study(scene: &Scene) -> Study {
    use crate::dem::study::{Material, ModelSpec, Models, StudyParams};
    let run = ModelRun {
        spec: ModelSpec::verlet("overdamped, 7× dt".into(), scene, 1, 100),
        dt_s: 1.12e-7,
        steps_done: 100,
        wall_s: 0.5,
        wall_s_per_ms: 3.0,
        stopped: None,
        series: Vec::new(),
        pair_evaluations_per_ms: 4.5e9,
        against: Some("verlet reference, seed 1".into()),
        score: Some(Score { max: 0.77, rms: 0.31, worst: "P2 at t = 1e-6 s".into(), samples: 4 }),
        within_spread: Some(true),
        mutual_iterations_mean: None,
        substeps: None,
        final_state: None,
        initial_state: None,
    };
    let row = StabilityRow {
        sweep: "kn_xi".into(),
        spheres: 16,
        walls: true,
        kn_n_per_m: 200.0,
        xi: 0.3,
        integrator: "verlet".into(),
        largest_stable_s: 2.608e-8,
        smallest_unstable_s: Some(2.675e-8),
        trip: Some(crate::dem::integrate::Trip::Chatter),
        estimate_stable_s: 2.6e-8,
        estimate_chatter_s: 1.7e-8,
        old_estimate_s: 5.0e-8,
        runs: 6,
        message: None,
    };
    Study {
        scene: "paper.toml".into(),
        params: StudyParams::quick(),
        material: Material::of(scene),
        guard_speed_bound_m_s: 3.02,
        guard_chatter_steps: 8,
        guard_chatter_band: 0.01,
        guard_max_overlap_r: 0.1,
        paper_dt_s: scene.dt,
        stability: vec![row],
        scene_cases: Vec::new(),
        models: Models {
            runs: vec![run],
            cutoff_errors: Vec::new(),
            mutual_checks: Vec::new(),
            threshold: 1.99,
            spread_final: Vec::new(),
        },
        wall_s: 1.0,
    }
}

/// The page reads `study.json` as the [`Study`] that wrote it.
#[test]
fn reads_the_study_as_written() {
    let (root, out) = scene_root();
    let scene = Scene::read(&root.path().join("reference/dem/paper.toml")).unwrap();
    std::fs::create_dir_all(out.path().join("dem")).unwrap();
    let mut study = small_study(&scene);
    // A run that did not start has NaN costs, which JSON holds as null: they read back.
    let mut stopped = study.models.runs[0].clone();
    (stopped.wall_s_per_ms, stopped.pair_evaluations_per_ms) = (f64::NAN, f64::NAN);
    stopped.stopped = Some("overlap at the start".into());
    study.models.runs.push(stopped);
    let json = serde_json::to_vec_pretty(&study).unwrap();
    assert!(String::from_utf8_lossy(&json).contains("\"wall_s_per_ms\": null"));
    std::fs::write(out.path().join("dem/study.json"), json).unwrap();
    let html = page_of(root.path(), out.path());
    assert!(!html.contains("Not run yet") && !html.contains("is not a study"), "{html}");
    assert!(html.contains("overlap at the start"), "{html}");
    assert!(html.contains("<td>kn_xi</td><td>verlet</td><td>16</td><td>walls</td><td>200</td><td>0.3</td>"), "{html}");
    assert!(html.contains("<td>overdamped, 7× dt</td>") && html.contains("<td>0.77</td><td>0.31</td>"));
    assert!(html.contains("score ≤ 1.99") && html.contains("over seeds [1,2,3]"));
    assert!(html.contains("overlap > 0.1 R") && html.contains("= 10.0·F_touch"));
    assert_eq!(crate::report::plot::tests::layout_faults(), Vec::<String>::new(), "the page's charts keep the layout rules");
}

/// A record that does not parse as its struct is said where its section would be, with
/// the file and serde's message; the rest of the page is built.
#[test]
fn a_record_that_does_not_parse_is_named_with_the_reason() {
    let (root, out) = scene_root();
    let dem = out.path().join("dem");
    std::fs::create_dir_all(&dem).unwrap();
    std::fs::create_dir_all(out.path().join("bench")).unwrap();
    std::fs::write(dem.join("study.json"), r#"{"scene": "paper.toml", "params": 3}"#).unwrap();
    std::fs::write(dem.join("paper_8ms.json"), r#"[{"model": "heun"}]"#).unwrap();
    std::fs::write(dem.join("model_series.csv"), "model,step\nverlet,x\n").unwrap();
    std::fs::write(out.path().join("bench/bench.json"), r#"[{"family": "dem", "task": "dem step"}]"#).unwrap();
    std::fs::write(out.path().join("bench/dem_bench.json"), "{").unwrap();
    let html = page_of(root.path(), out.path());
    let said = |file: &str, why: &str| {
        let at = html.find(&format!("{file}</code> is not ")).unwrap_or_else(|| panic!("{file}: {html}"));
        assert!(html[at..].split("</p>").next().unwrap().contains(why), "{file}: {why}: {html}");
    };
    said("study.json", "invalid type: integer `3`, expected struct StudyParams");
    said("paper_8ms.json", "missing field `seed`");
    said("model_series.csv", "line 2");
    said("dem_bench.json", "EOF while parsing");
    assert!(html.contains("not a bench.json this version reads (missing field `input`"), "{html}");
    assert_eq!(html.matches("study.json</code> is not a study").count(), 2, "stability and models");
    assert!(html.contains("but not readable: the sections below say why"));
    assert!(html.contains("Two bodies: mutual against fixed dipoles"));
}

/// Recorded whole-test runs come out as the chart and one table row per model and start.
#[test]
fn charts_the_recorded_whole_test_runs() {
    use crate::dem::study::{WholeTestRun, record_whole_test_run};
    let out = tempfile::tempdir().unwrap();
    let run = |model: &str, seed: u64, wall_s: f64, score: f64| WholeTestRun {
        model: model.into(),
        seed,
        steps: 500_000,
        wall_s,
        score: Some(score),
        threshold: 2.52,
        within_spread: score <= 2.52,
        worst: "wall-to-wall fraction at t = 6.8e-3 s".into(),
        date: "2026-12-15".into(),
        machine: "test".into(),
    };
    let file = out.path().join("dem/paper_8ms.json");
    record_whole_test_run(&file, run("verlet, far every 8", 1, 28.0, 0.64)).unwrap();
    record_whole_test_run(&file, run("heun 75×", 3, 4.2, 4.88)).unwrap();
    record_whole_test_run(&file, run("verlet, sphere 0 moved 1e-12 m", 3, 73.6, 4.7e-8)).unwrap();
    let stamp = crate::report::Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
    let mut page = Page::new("Particles", &stamp, &[]);
    whole_test::section(&mut page, out.path(), &out.path().join("dem")).unwrap();
    let html = page.finish();
    assert!(html.contains("heun 75×") && html.contains("4.88") && html.contains("<span class=fail>no</span>"));
    assert!(html.contains("verlet, far every 8") && html.contains("0.64") && html.contains("<span class=pass>yes</span>"));
    // A score below the chart's floor keeps its value in the table.
    assert!(html.contains("<td>4.7e-8</td>") && html.contains("drawn at 0.01"), "{html}");
    // The summary counts the starts each model matched.
    // A run that stopped counts as outside, and its short wall time is not in the range.
    record_whole_test_run(&file, run("heun 75×", 1, 3.9, 2.2)).unwrap();
    let stopped = WholeTestRun { score: None, within_spread: false, ..run("heun 75×", 2, 0.5, 0.0) };
    record_whole_test_run(&file, stopped).unwrap();
    let mut page = Page::new("Particles", &stamp, &[]);
    whole_test::section(&mut page, out.path(), &out.path().join("dem")).unwrap();
    let html = page.finish();
    assert!(html.contains("<td>heun 75×</td><td>1 of 3</td><td>1</td><td>2, 3</td><td>3.9–4.2</td>"), "{html}");
    assert_eq!(&std::fs::read(out.path().join("dem_whole_test.png")).unwrap()[1..4], b"PNG");
}

/// A sheared record with two rates at one field and one at another: the flow curve is drawn
/// for the first (its points, its Bingham line, its peaks) and not for the second; a record
/// with one rate a field says how to get one.
#[test]
fn the_flow_curve_draws_the_fields_with_two_rates() {
    use crate::dem::shear::Summary;
    use crate::dem::shear::record::{FieldRecord, PointRecord, ShearRecord};
    use crate::dem::shear::sweep::{Scaling, bingham_fit};
    let (root, out) = scene_root();
    let dir = out.path().join("dem-shear");
    std::fs::create_dir_all(&dir).unwrap();
    let point = |h: f64, rate: f64, steady: f64| PointRecord {
        magnetisation_a_per_m: 9e5,
        mason_number: 1e-6 * rate,
        summary: Summary { field_a_per_m: h, rate_per_s: rate, peak_pa: 1.2 * steady, steady_pa: steady, ..Summary::default() },
        stopped: None,
        samples_csv: "absent.csv".into(),
        snapshots: Vec::new(),
        scaled_from_a_per_m: None,
    };
    let field = |h: f64, pts: &[(f64, f64)]| FieldRecord {
        field_a_per_m: h,
        magnetisation_a_per_m: 9e5,
        static_yield_stress_pa: 1.2 * pts[0].1,
        static_yield_strain: 0.3,
        lowest_rate_per_s: pts[0].0,
        mason_number: 1e-6 * pts[0].0,
        bingham: bingham_fit(pts),
    };
    let (two, one) = ([(250.0, 7000.0), (1000.0, 8000.0)], [(1000.0, 2000.0)]);
    let mut record = ShearRecord {
        scene: "shear.toml".into(),
        seed: Some(1),
        scaling: Scaling::Similar,
        dipoles: "fixed".into(),
        saturation_magnetisation_a_per_m: 1.67e6,
        mobile_spheres: 150,
        layer_spheres: 72,
        volume_fraction: 0.32,
        points: vec![point(2e5, 250.0, 7000.0), point(2e5, 1000.0, 8000.0), point(1e5, 1000.0, 2000.0)],
        yield_stress: vec![field(2e5, &two), field(1e5, &one)],
    };
    let write = |r: &ShearRecord| std::fs::write(dir.join("shear.json"), serde_json::to_vec(r).unwrap()).unwrap();
    write(&record);
    let html = page_of(root.path(), out.path());
    assert!(html.contains("dem_shear_flow_curve.png") && html.contains("Bingham line"), "{html}");
    assert_eq!(&std::fs::read(out.path().join("dem_shear_flow_curve.png")).unwrap()[1..4], b"PNG");
    assert!(!html.contains("there is no flow curve"));
    assert_eq!(crate::report::plot::tests::layout_faults(), Vec::<String>::new(), "the page's charts keep the layout rules");
    record.points.truncate(1);
    record.yield_stress = vec![field(2e5, &two[..1])];
    write(&record);
    let html = page_of(root.path(), out.path());
    assert!(html.contains("there is no flow curve") && !html.contains("dem_shear_flow_curve.png"), "{html}");
}
