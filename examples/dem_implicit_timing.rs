//! Runs the paper's scene with the implicit overdamped step at FACTOR × the paper's dt for
//! 0.32 ms (or STEPS steps) and prints what the contact solves took: Newton steps, CG
//! iterations and closed contacts per step, list builds, and the time in the solve against the
//! whole step. `cargo run --release --example dem_implicit_timing`; env FACTOR (10), STEPS,
//! SKIN (diameters), SCHEME (euler, heun: the solve timed is the predictor's; bdf2).
use mrbench::dem::integrate::{Integrator, OverdampedImplicit, Scheme};
use mrbench::dem::{implicit, run, scene::Scene};
use std::time::Instant;
#[path = "common/mod.rs"]
mod common;
use common::{env, env_opt};

fn main() {
    let mut scene = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    if let Some(skin) = env_opt::<f64>("SKIN") {
        scene.inter.skin = skin * 2.0 * scene.radius;
    }
    let scheme = match env("SCHEME", "euler".to_string()).as_str() {
        "euler" => Scheme::Euler,
        "heun" => Scheme::Heun,
        "bdf2" => Scheme::Bdf2,
        other => {
            eprintln!("SCHEME = {other:?}: expected euler, heun or bdf2");
            std::process::exit(2)
        }
    };
    let factor: f64 = env("FACTOR", 10.0);
    let dt = factor * scene.dt;
    let steps: u64 = env("STEPS", (3.2e-4 / dt).round() as u64);
    let mut sys = run::build(&scene, None).expect("system");
    let integ = OverdampedImplicit { scheme, ..Default::default() };
    sys.compute_forces(integ.terms()).unwrap();
    let (mut newton, mut cg, mut active, mut solve_s) = (0u64, 0u64, 0u64, 0.0);
    let builds0 = sys.list.builds;
    let t0 = Instant::now();
    let mut st = implicit::StepState::default();
    for _ in 0..steps {
        // The solve alone, timed on a copy of the state, then the real step.
        let t = Instant::now();
        let info = implicit::solve_step(&sys, dt, &integ.params, &mut st).expect("solve");
        solve_s += t.elapsed().as_secs_f64();
        newton += info.newton as u64;
        cg += info.cg as u64;
        active += info.active as u64;
        integ.step(&mut sys, dt).expect("step");
    }
    let wall = t0.elapsed().as_secs_f64() - solve_s;
    let s = steps as f64;
    println!(
        "dt = {factor}× ({dt:.3e} s), {steps} steps: {:.2} Newton, {:.1} CG, {:.0} closed contacts per step; {} list builds; step {:.1} µs, of it the solve {:.1} µs",
        newton as f64 / s,
        cg as f64 / s,
        active as f64 / s,
        sys.list.builds - builds0,
        wall / s * 1e6,
        solve_s / s * 1e6
    );
}
