//! Snapshots of each family's headline outputs (insta): what a user reads off the commands,
//! rounded to the digits the numerics guarantee, so that round-off does not churn them and a
//! real change does. Solver internals (iteration counts, residuals, wall times, rates) are left
//! out: they move with the machine, not with the model.
//!
//! The rounding per quantity, and why:
//! * slit Δp(Q), Q(Δp), plug fractions: 9 significant digits — closed forms and a root solved to
//!   round-off (the slit tests hold them to 1e-12);
//! * two-body forces and moments: 9 — closed forms; the mutual solve iterates to 1e-12;
//! * field probes, energy, flux linkage: 6 — Newton to a relative residual of 1e-10 on a fixed
//!   mesh, direct solves; B below 1e-9 of the scene's largest |B| (and H below that over μ0) is
//!   printed as 0: round-off of a field that vanishes by symmetry. A line probe's flux is left
//!   out, a cancellation at the solver's tolerance on the symmetric scenes;
//! * the duct's Δp at Q, the valve's Δp per model and current: 5 — ALG2 stops at an estimated
//!   error of 1e-6 in Q, the slit roots at round-off; relative errors to 3;
//! * the short particle run's chain metrics: integers exact, fractions and P2 to 4 — 200 steps
//!   from seed 1, where the force sums' round-off grows to ~1e-12 of a position.
//!
//! A changed snapshot is reviewed with `cargo insta review` (README, "Tests").

use mrbench::field::scene::Scene;
use mrbench::flow::fluid::CarlsonJolly;
use mrbench::valve::ValveConfig;
use serde_json::Value;
use std::fmt::Write;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `mrbench ARGS --format json --quiet` (with `--out` into a temporary folder), parsed.
fn json(args: &[&str]) -> Value {
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mrbench"))
        .args(args)
        .args(["--format", "json", "--quiet", "--out", out.path().to_str().unwrap()])
        .current_dir(root())
        .env("CI", "true")
        .output()
        .unwrap();
    assert!(o.status.success(), "mrbench {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `x` to `digits` significant digits; exactly zero prints as 0.
fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 { "0".into() } else { format!("{:.*e}", digits - 1, x) }
}

/// How [`rounded`] prints the leaves of a JSON value.
struct Rounding<'a> {
    /// Significant digits of every float.
    digits: usize,
    /// Floats under these keys of magnitude below the key's floor print as 0.
    floors: &'a [(&'a str, f64)],
    /// Keys left out.
    skip: &'a [&'a str],
}

const PLAIN: Rounding = Rounding { digits: 9, floors: &[], skip: &[] };

/// Every leaf of `v` as `path = value` (`key` is the object key it sits under).
fn leaves(v: &Value, path: &str, key: &str, r: &Rounding, out: &mut String) {
    match v {
        Value::Object(m) => {
            for (k, x) in m.iter().filter(|(k, _)| !r.skip.contains(&k.as_str())) {
                leaves(x, &if path.is_empty() { k.clone() } else { format!("{path}.{k}") }, k, r, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{path}[{i}]"), key, r, out);
            }
        }
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap();
            let zero = r.floors.iter().any(|&(k, floor)| k == key && x.abs() < floor);
            writeln!(out, "{path} = {}", if zero { "0".into() } else { sig(x, r.digits) }).unwrap();
        }
        other => writeln!(out, "{path} = {other}").unwrap(),
    }
}

fn rounded(v: &Value, r: &Rounding) -> String {
    let mut s = String::new();
    leaves(v, "", "", r, &mut s);
    s
}

#[test]
fn slit_pressure_drop_and_flow_rate() {
    let base = ["flow", "slit", "--gap", "1e-3", "--width", "3e-3", "--length", "20e-3", "--viscosity", "0.112"];
    let mut s = String::new();
    for q in ["2e-6", "1e-5", "3e-5"] {
        for law in [["--yield-stress", "19.1e3"], ["--yield-quadratic", "15e3,19.1e3"]] {
            let v = json(&[&base[..], &law, &["--flow-rate", q]].concat());
            writeln!(s, "# {} Q = {q}\n{}", law[0], rounded(&v, &PLAIN)).unwrap();
        }
    }
    let v = json(&[&base[..], &["--yield-stress", "19.1e3", "--dp", "1e6"]].concat());
    writeln!(s, "# Q at 1 MPa\n{}", rounded(&v, &PLAIN)).unwrap();
    insta::assert_snapshot!(s);
}

#[test]
fn duct_pressure_drop() {
    let mut s = String::new();
    for q in ["2e-6", "1e-5"] {
        let duct = "flow duct --width 3e-3 --height 1e-3 --length 20e-3 --viscosity 0.112 --yield-stress 19.1e3 --flow-rate";
        let v = json(&[duct.split(' ').collect::<Vec<_>>(), vec![q]].concat());
        let skip = ["iterations", "residual", "estimated_error", "alg2_solves"];
        writeln!(s, "# Q = {q}\n{}", rounded(&v, &Rounding { digits: 5, skip: &skip, ..PLAIN })).unwrap();
    }
    insta::assert_snapshot!(s);
}

#[test]
fn two_body_forces() {
    let mut s = String::new();
    for (sep, angle) in [("5e-6", "0"), ("5e-6", "90"), ("5e-6", "54.7356"), ("7.5e-6", "30"), ("2e-5", "0")] {
        for model in ["fixed", "mutual"] {
            let v = json(&["dem", "pair", "--separation", sep, "--angle-deg", angle, "--model", model]);
            writeln!(
                s,
                "# {model} at {sep} m, {angle}°\n{}",
                rounded(&v, &Rounding { skip: &["iterations", "residual"], ..PLAIN })
            )
            .unwrap();
        }
    }
    insta::assert_snapshot!(s);
}

#[test]
fn field_probes_and_energies_of_the_shipped_scenes() {
    let mut s = String::new();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root().join("reference/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 7, "{scenes:?}");
    for p in &scenes {
        let rel = p.strip_prefix(root()).unwrap().to_str().unwrap().to_string();
        let v = json(&["field", "solve", &rel]);
        let largest = v["probes"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p["b_abs_t"].as_array().unwrap().iter().map(|b| b.as_f64().unwrap()))
            .fold(0.0, f64::max);
        // flux_wb: a line probe's flux is a cancellation on the symmetric scenes (B·n changes
        // sign along the line) and sits at the solver's tolerance; B along the line is kept
        let skip = [
            "iterations",
            "factorisations",
            "inner_iterations",
            "residual",
            "wall_s",
            "method",
            "scene",
            "s_m",
            "x_m",
            "y_m",
            "flux_wb",
        ];
        let (b, h) = (1e-9 * largest, 1e-9 * largest / mrbench::units::MU0);
        let floors = [("b_x_t", b), ("b_y_t", b), ("b_abs_t", b), ("h_abs_a_m", h)];
        let r = Rounding { digits: 6, floors: &floors, skip: &skip };
        writeln!(s, "# {rel}\n{}", rounded(&v, &r)).unwrap();
    }
    insta::assert_snapshot!(s);
}

#[test]
fn chain_metrics_of_a_short_seeded_run() {
    let v = json(&["dem", "run", "reference/dem/paper.toml", "--steps", "200", "--seed", "1"]);
    let m = &v["final_metrics"];
    let mut s = format!("particles = {}\nsteps = {}\nstopped = {}\n", v["particles"], v["steps"], v["stopped"]);
    s += &rounded(m, &Rounding { digits: 4, ..PLAIN });
    insta::assert_snapshot!(s);
}

#[test]
fn valve_summary_table() {
    let scene = Scene::read(&root().join("reference/scenes/valve.toml")).unwrap();
    let cfg = ValveConfig { currents: Some(vec![1.0, 3.0]), flow_rates: vec![5e-6, 2e-5], duct_cells: 8, ..Default::default() };
    let run = mrbench::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {}).unwrap();
    let mut s = String::new();
    for r in &run.currents {
        writeln!(s, "# {} A: B centre {} T, τ0 centre {} Pa", r.current_a, sig(r.b_centre_t, 6), sig(r.tau0_centre_pa, 6))
            .unwrap();
        for m in &r.models {
            let dp: Vec<String> = m.pressure_drop_pa.iter().map(|&x| sig(x, 5)).collect();
            let err: Vec<String> = m.relative_error.iter().map(|&x| sig(x, 3)).collect();
            writeln!(s, "{}: Δp {} Pa, error {}", m.model, dp.join(", "), err.join(", ")).unwrap();
        }
        writeln!(s, "choice: {}", r.choice.join(", ")).unwrap();
    }
    insta::assert_snapshot!(s);
}
