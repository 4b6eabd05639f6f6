//! `mrbench valve` end to end: the fluid's B–H table, the pipeline's limits and invariants,
//! the model choice, measured data (bad files refused before anything is written) and the
//! calibration on synthetic points.

use mrbench::field::scene::Scene;
use mrbench::flow::duct::rectangle_newtonian_flow_rate;
use mrbench::flow::fluid::CarlsonJolly;
use mrbench::valve::ladder::{Model, Reading};
use mrbench::valve::{ValveConfig, fit};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn mrbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mrbench")).args(args).current_dir(root()).env("CI", "true").output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn the_fluid_bh_table_is_the_carlson_jolly_law() {
    let path = root().join("reference/materials/mrf132dg_carlson_jolly_bh.csv");
    let body = std::fs::read_to_string(&path).unwrap();
    let law = CarlsonJolly::MRF_132DG;
    let mut rows = 0;
    for line in body.lines().filter(|l| !l.starts_with('#') && !l.starts_with("H_")) {
        let (h, b): (f64, f64) = {
            let mut it = line.split(',').map(|v| v.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        };
        // 17 significant digits printed: the row is the formula to a few ulps
        assert!((b - law.flux_density(h)).abs() <= 4.0 * f64::EPSILON * b.max(1e-300), "H = {h}: {b} vs {}", law.flux_density(h));
        rows += 1;
    }
    assert_eq!(rows, 41);
}

fn short_run(currents: &[f64], flow_rates: &[f64], tolerance: f64) -> mrbench::valve::ValveRun {
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let cfg = ValveConfig {
        currents: Some(currents.to_vec()),
        flow_rates: flow_rates.to_vec(),
        duct_cells: 8,
        tolerance,
        ..Default::default()
    };
    mrbench::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {}).unwrap()
}

#[test]
fn at_zero_current_every_model_is_newtonian_and_exact() {
    let q = [5e-6, 2e-5];
    let run = short_run(&[0.0, 2.0], &q, 0.05);
    let off = &run.currents[0];
    assert_eq!(off.b_centre_t, 0.0);
    let (mu, l) = (run.viscosity_pa_s, run.length_m);
    let ch = run.channel;
    for m in &off.models {
        for (k, &qk) in q.iter().enumerate() {
            let dp = m.pressure_drop_pa[k];
            let expect = match m.kind.reading() {
                // plane Poiseuille: Δp = 12 μ Q L / (w h³)
                Some(r) => {
                    let s = ch.slit(r, l, mu);
                    12.0 * mu * qk * l / (s.width * s.gap.powi(3))
                }
                // the rectangle's Boussinesq series
                None => qk * l / rectangle_newtonian_flow_rate(ch.width(), ch.height(), 1.0, mu),
            };
            // slits: the Buckingham root to round-off; duct: P2 on 8 × 24 cells, whose
            // Newtonian Q error the flow tests measured at 7e-5 (P2 at H/8)
            let tol = if m.kind.is_duct() { 1e-4 } else { 1e-12 };
            assert!((dp - expect).abs() <= tol * expect, "{} at Q = {qk}: {dp} vs {expect}", m.model);
        }
    }
    // e and f see the same τ0 = 0: identical
    let e = off.models.iter().find(|m| m.kind == Model::DuctUniform).unwrap();
    let f = off.models.iter().find(|m| m.kind == Model::DuctField).unwrap();
    assert_eq!(e.pressure_drop_pa, f.pressure_drop_pa);
    // with a field: the four walls of the duct hold more than the two plates of either
    // slit reading with the same (centre) yield stress, and Δp rises with Q
    let on = &run.currents[1];
    assert!(on.b_centre_t > 0.3);
    let dp = |m: Model| on.models.iter().find(|x| x.kind == m).unwrap().pressure_drop_pa.clone();
    for r in Reading::ALL {
        let a = dp(Model::SlitCentre(r));
        assert!(a[0] < a[1]);
        assert!(dp(Model::DuctField)[0] > a[0], "{r:?}");
    }
}

#[test]
fn the_model_choice_follows_the_tolerance() {
    let q = [5e-6, 2e-5];
    // everything qualifies: the first rung, (a)
    let loose = short_run(&[0.0, 2.0], &q, 0.999_999);
    for r in &loose.currents {
        assert!(r.choice.iter().all(|c| c.starts_with("a-")), "{:?}", r.choice);
    }
    // nothing but the reference qualifies, except where (e) equals it exactly (0 A)
    let tight = short_run(&[0.0, 2.0], &q, 1e-15);
    assert!(tight.currents[0].choice.iter().all(|c| c == "e-duct"), "{:?}", tight.currents[0].choice);
    assert!(tight.currents[1].choice.iter().all(|c| c == "f-duct-field"), "{:?}", tight.currents[1].choice);
}

#[test]
fn the_default_sweep_reaches_the_target_field() {
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let cfg = ValveConfig { flow_rates: vec![1e-5], duct_cells: 4, ..Default::default() };
    let run = mrbench::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {}).unwrap();
    let i06 = run.target_current_a.unwrap();
    let at = run.currents.iter().find(|r| r.current_a == i06).unwrap();
    // the secant stops at 1e-6 relative
    assert!((at.b_centre_t - 0.6).abs() <= 1e-6 * 0.6, "{}", at.b_centre_t);
    // 0, four steps and the saturation current
    assert_eq!(run.currents.len(), 6);
    assert_eq!(run.currents[0].current_a, 0.0);
    assert!((run.currents[5].current_a - 2.5 * i06).abs() <= 1e-12 * i06);
    // B rises with the current, more slowly once the circuit saturates
    let b: Vec<f64> = run.currents.iter().map(|r| r.b_centre_t).collect();
    assert!(b.windows(2).all(|w| w[1] > w[0]), "{b:?}");
    assert!(b[5] / b[4] < 2.5);
}

#[test]
fn the_cli_writes_the_report_and_prints_the_headline() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = mrbench(&[
        "valve",
        "--currents",
        "0,2",
        "--flow-rates",
        "5e-6,2e-5",
        "--duct-cells",
        "6",
        "--format",
        "json",
        "--out",
        out,
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cur = v["currents"].as_array().unwrap();
    assert_eq!(cur.len(), 2);
    assert!(cur[1]["b_centre_t"].as_f64().unwrap() > 0.3);
    assert_eq!(cur[1]["pressure_drop_pa"]["c-poles"].as_array().unwrap().len(), 2);
    assert_eq!(cur[1]["choice"].as_array().unwrap().len(), 2);
    for f in [
        "index.html",
        "valve.json",
        "pressure_drop.csv",
        "valve_dp_ladder.png",
        "valve_error_cost.png",
        "valve_gap_b.png",
        "valve_section_b.png",
    ] {
        assert!(Path::new(out).join(f).exists(), "{f}");
    }
    let html = std::fs::read_to_string(Path::new(out).join("index.html")).unwrap();
    assert!(html.contains("Which model suffices where") && html.contains("not among the data"));
}

#[test]
fn a_bad_data_file_stops_the_run_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("points.csv");
    std::fs::write(&data, "flow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,1e6,2\n").unwrap();
    let out = dir.path().join("out");
    let o = mrbench(&["valve", "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("points.csv") && e.contains("source"), "{e}");
    assert!(!out.exists(), "nothing may be written");
    std::fs::write(&data, "# source: test\nflow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,1e6,2\n2e-5,-3,2\n").unwrap();
    let o = mrbench(&["valve", "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("line 4"), "{}", text(&o.stderr));
    assert!(!out.exists());
}

#[test]
fn calibration_recovers_viscosity_and_yield_scale_from_synthetic_points() {
    // points made by the paper's model itself with μ = 0.15 Pa·s and τ0 scaled by 0.8
    let currents = [1.0, 2.0, 3.0];
    let q = [4e-6, 8e-6, 1.6e-5, 2.4e-5];
    let run = short_run(&currents, &[1e-5], 0.05);
    let mut csv = String::from(
        "# source: synthetic, made by tests/valve.rs from model c-poles (mu 0.15, scale 0.8)\nflow_rate_m3_s,pressure_drop_pa,current_a\n",
    );
    for r in &run.currents {
        let input = &r.slit_inputs.iter().find(|(rd, _)| *rd == Reading::Poles).unwrap().1;
        for &qk in &q {
            let dp = fit::slit_pressure_drop(Model::SlitQuadratic(Reading::Poles), input, 0.15, 0.8, qk).unwrap();
            csv += &format!("{qk:e},{dp:.17e},{}\n", r.current_a);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("synthetic.csv");
    std::fs::write(&data, csv).unwrap();
    let out = dir.path().join("out");
    let o = mrbench(&[
        "valve",
        "--currents",
        "1,2,3",
        "--flow-rates",
        "1e-5",
        "--duct-cells",
        "6",
        "--data",
        data.to_str().unwrap(),
        "--fit",
        "viscosity,yield-scale",
        "--fit-model",
        "c-poles",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let fit = &v["fit"];
    let fitted = fit["fitted"].as_array().unwrap();
    // exact points: Gauss–Newton to its step tolerance, the forward-difference Jacobian
    // limiting the last digits (step 1e-6 in ln p)
    assert!((fitted[0]["value"].as_f64().unwrap() - 0.15).abs() <= 1e-6 * 0.15, "{fit}");
    assert!((fitted[1]["value"].as_f64().unwrap() - 0.8).abs() <= 1e-6 * 0.8, "{fit}");
    assert_eq!(fit["fit_currents_a"], serde_json::json!([1.0, 3.0]));
    assert_eq!(fit["test_currents_a"], serde_json::json!([2.0]));
    assert!(fit["test_rms_after"].as_f64().unwrap() <= 1e-6, "{fit}");
    assert!(fit["test_rms_before"].as_f64().unwrap() > 0.05, "{fit}");
    // The conclusion: the calibration in words; c-poles misses the duct reference by ~75 %
    // on this valve, so it is warned about; 0.15 Pa·s and 0.8 are within a factor 3 of what
    // was given (0.112 Pa·s, 1), so they are not.
    let lines: Vec<&str> = v["conclusion"].as_array().unwrap().iter().map(|l| l.as_str().unwrap()).collect();
    assert!(lines.iter().any(|l| l.starts_with("Calibrated c-poles on 8 points: viscosity = 0.1500 ± ")), "{lines:?}");
    assert!(
        lines.iter().any(|l| l.starts_with("Warning: the calibrated model c-poles misses the reference by up to ")),
        "{lines:?}"
    );
    assert!(!lines.iter().any(|l| l.starts_with("Warning: the fitted")), "{lines:?}");
    assert!(lines[0].starts_with("Adequate within 5 % of the reference"), "{lines:?}");
    // the data errors: model c-poles with the default μ and scale is off; the table lists every model
    let models = v["data"][0]["models"].as_array().unwrap();
    assert_eq!(models.len(), 10);
    // the measured points with every model, one chart per measured current
    for k in 0..3 {
        assert!(out.join(format!("valve_data_0_{k}.png")).exists(), "chart {k}");
    }
}

fn damper_data() -> Option<PathBuf> {
    let p = root().join("../shared/data/duchanoy2019_small_MR_dampers_timeseries.csv");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("SKIPPED: {} is absent (a fresh clone without ../shared/data)", p.display());
        None
    }
}

#[test]
fn the_annular_scene_holds_the_models_against_the_damper_measurements() {
    let Some(data) = damper_data() else { return };
    let set = mrbench::valve::damper::DamperSet::read(&data).unwrap();
    assert_eq!(set.runs.len(), 132);
    assert!(set.runs.iter().all(|r| r.samples.len() == 400));
    // the exact annulus and the slit on the mean circumference agree to O(h/R̄) at the
    // peak of every run; the yield term makes both exceed the Newtonian force
    for r in &set.runs {
        let (v, _) = r.peak();
        let (fa, fs) = (
            r.force(mrbench::valve::damper::DamperModel::Annulus, v, 1.0, 1.0).unwrap(),
            r.force(mrbench::valve::damper::DamperModel::Buckingham, v, 1.0, 1.0).unwrap(),
        );
        let rbar = r.gap_area_m2 / (2.0 * std::f64::consts::PI * r.gap_m);
        assert!((fa - fs).abs() <= (r.gap_m / rbar) * fs.abs(), "{} {}: {fa} vs {fs}", r.damper, r.run_index);
        let fnewt = r.force(mrbench::valve::damper::DamperModel::Newtonian, v, 1.0, 1.0).unwrap();
        assert!(fs.abs() > fnewt.abs());
    }
    let dir = tempfile::tempdir().unwrap();
    let o = mrbench(&["valve", "--scene", "annular", "--format", "json", "--out", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["damper"]["errors"].as_array().unwrap().len(), 4);
    assert!(v["damper"]["calibration"]["test_runs"].as_u64().unwrap() > 0);
    assert!(!v["field"]["currents"].as_array().unwrap().is_empty());
    assert!(dir.path().join("annular.html").exists());
}

#[test]
fn a_bad_damper_file_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("d.csv");
    std::fs::write(&f, "# source: x\ndamper_id,fluid\n").unwrap();
    let e = mrbench::valve::damper::DamperSet::read(&f).unwrap_err().to_string();
    assert!(e.contains("d.csv") && e.contains("line 2"), "{e}");
}

#[test]
fn the_annular_valve_ladder_is_newtonian_at_zero_current_and_rises_with_current() {
    use mrbench::valve::annular::{AnnularConfig, run};
    let scene = Scene::read(&root().join("reference/scenes/annular_valve.toml")).unwrap();
    let cfg = AnnularConfig { currents: vec![0.0, 0.5, 1.0], ..Default::default() };
    let r = run(&scene, &CarlsonJolly::MRF_132DG, &cfg).unwrap();
    let (r1, r2) = (r.gap.x[0], r.gap.x[1]);
    let l = r.gap.height();
    let mu = r.viscosity_pa_s;
    // Newtonian annulus: Q = (π G / 8μ)[R2⁴ − R1⁴ − (R2² − R1²)²/ln(R2/R1)]
    let bracket = r2.powi(4) - r1.powi(4) - (r2 * r2 - r1 * r1).powi(2) / (r2 / r1).ln();
    let tol = 64.0 * f64::EPSILON * r2.powi(4) / bracket;
    for (k, &q) in r.flow_rates_m3_s.iter().enumerate() {
        let exact = q * l * 8.0 * mu / (std::f64::consts::PI * bracket);
        let d = r.currents[0].models[3].pressure_drop_pa[k];
        assert!((d - exact).abs() <= tol * exact, "{d} vs {exact}");
        // the slit on the mean circumference is off by O((h/R̄)²) for a Newtonian fluid
        let h_over_r = (r2 - r1) / (0.5 * (r1 + r2));
        assert!(r.currents[0].models[0].relative_error[k] <= h_over_r * h_over_r);
    }
    // Δp rises with the current at every flow rate, and every model lists one Δp per Q
    for w in r.currents.windows(2) {
        for k in 0..r.flow_rates_m3_s.len() {
            assert!(w[1].models[3].pressure_drop_pa[k] > w[0].models[3].pressure_drop_pa[k]);
        }
    }
    assert!(r.currents[2].b_max_t > 0.3);
}

#[test]
fn a_field_solve_that_fails_reaches_the_caller_with_its_type() {
    use mrbench::field::FieldError;
    use mrbench::{Error, SolverError};
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let mut cfg = ValveConfig { currents: Some(vec![2.0]), flow_rates: vec![1e-5], duct_cells: 4, ..Default::default() };
    // one Newton step cannot solve the saturating iron at 2 A
    cfg.field.max_iterations = 1;
    match mrbench::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {}) {
        Err(Error::Solver { stage, source }) => {
            let source: &SolverError = &source;
            match source.downcast_ref::<FieldError>() {
                Some(FieldError::NotConverged { info, .. }) => {
                    assert_eq!(stage, "valve field at 2 A");
                    assert_eq!(info.iterations, 1, "{info:?}");
                }
                other => panic!("expected the field solver's own NotConverged, got {other:?}"),
            }
        }
        other => panic!("expected a solver failure, got {other:?}"),
    }
}

#[test]
fn a_bad_valve_parameter_is_named_by_the_library_and_by_its_flag_in_the_cli() {
    use mrbench::Error;
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let cfg = ValveConfig { flow_rates: vec![1e-5, -1e-5], ..Default::default() };
    match mrbench::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {}) {
        Err(Error::Invalid { field: "valve.flow_rates", message }) => assert!(message.contains("-0.00001"), "{message}"),
        other => panic!("expected Error::Invalid naming valve.flow_rates, got {other:?}"),
    }
    let o = mrbench(&["valve", "--flow-rates=1e-5,-1e-5", "--currents", "1"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("--flow-rates: every flow rate must be a finite number > 0"), "{e}");
    let o = mrbench(&["valve", "--fit", "viscosity,magic"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("--fit: magic: expected viscosity, yield-scale or both"), "{e}");
}

/// The particle rung fed the fluid law itself as its τ0(H) table reproduces the reference (f).
/// The pipeline is homogeneous of degree one in (G, τ0, u), so τ0 within a factor 1 ± δ at every
/// quadrature point puts the pressure drop within 1 ± δ; δ is measured here (the table's power-law
/// interpolation and the B–H table's H(B) against the law's exact inverse), and each of the two
/// duct solves (at the set flow rate, G to the duct tolerance) adds that tolerance.
#[test]
fn the_particle_rung_with_the_fluid_law_as_its_table_is_the_reference() {
    use mrbench::flow::fluid::YieldLaw;
    use mrbench::valve::particle::{self, ParticleLaw, ParticleTau0, Tau0Kind};
    let law = CarlsonJolly::MRF_132DG;
    let run = short_run(&[0.0, 1.5, 5.0], &[5e-6, 2e-5], 0.05);
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let material = mrbench::valve::channel_material(&scene, "mr").unwrap();
    let points: Vec<(f64, f64)> =
        (0..=200).map(|k| 10f64.powf(2.0 + 5.0 * k as f64 / 200.0)).map(|h| (h, law.yield_stress_h(h))).collect();
    let table =
        ParticleTau0 { points, kind: Tau0Kind::Static, volume_fraction: 0.32, dipoles: "fixed".into(), file: "sampled".into() };
    let cfg = ValveConfig { duct_cells: 8, ..Default::default() };
    let rung = particle::run(&run, &law, material, &table, &cfg).unwrap();
    let as_law = ParticleLaw { table: &table, material };
    for (c, r) in rung.currents.iter().zip(&run.currents) {
        let delta = r
            .duct_b
            .iter()
            .filter(|&&b| b > 0.0)
            .map(|&b| (as_law.yield_stress(b) - law.yield_stress(b)).abs() / law.yield_stress(b))
            .fold(0.0, f64::max);
        assert!(delta < 1e-2, "{} A: δ = {delta}", c.current_a);
        let tol = delta + 2.0 * cfg.duct_tolerance;
        for (dp, reference) in c.pressure_drop_pa.iter().zip(&c.reference_pa) {
            assert!((dp - reference).abs() <= tol * reference, "{} A: {dp} against {reference} (δ = {delta})", c.current_a);
        }
        assert_eq!((c.share_below, c.share_above), (if c.current_a == 0.0 { 1.0 } else { 0.0 }, 0.0));
    }
}
