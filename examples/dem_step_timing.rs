//! Times velocity-Verlet steps of the paper's start at a dipole cutoff (diameters; `all` for all
//! pairs), as `mrbench bench dem` does but without LAMMPS: steps per second, median of REPEAT
//! runs of STEPS steps, and BUILDS list builds (median and least); SPHERES scales the scene
//! to that many spheres at the same density (`mrbench bench dem`'s scaling runs). `cargo run --release --example
//! dem_step_timing [cutoff]`.
use mrbench::dem::{bench, run, scene::Scene, system::ForceTerms};
#[path = "common/mod.rs"]
mod common;
use common::env;

fn main() {
    let cut: Option<f64> = match std::env::args().nth(1).as_deref() {
        None => Some(6.0),
        Some("all") => None,
        Some(s) => Some(s.parse().expect("a cutoff in diameters, or all")),
    };
    let steps = env("STEPS", if cut.is_some() { 2000 } else { 200 });
    let s = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    let s = match env::<usize>("SPHERES", 0) {
        0 => s,
        n => bench::scaled(&s, n),
    };
    let sc = bench::with_cutoff(&s, cut);
    let mut per_step = Vec::new();
    let mut builds = 0;
    for _ in 0..env::<usize>("REPEAT", 3) {
        let mut sys = run::build(&sc, None).expect("system");
        sys.compute_forces(ForceTerms { drag: true, contact_damping: true }).unwrap();
        let b0 = sys.list.builds;
        per_step.push(bench::time_steps(&mut sys, sc.dt, steps).expect("steps"));
        builds = sys.list.builds - b0;
    }
    per_step.sort_by(f64::total_cmp);
    let mut sys = run::build(&sc, None).expect("system");
    let mut builds_us: Vec<f64> = (0..env::<usize>("BUILDS", 20))
        .map(|_| {
            let t = std::time::Instant::now();
            sys.rebuild_lists();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    builds_us.sort_by(f64::total_cmp);
    println!("list build {:.1} µs (median; least {:.1} µs)", builds_us[builds_us.len() / 2], builds_us[0]);
    let m = per_step[per_step.len() / 2];
    let us: Vec<f64> = per_step.iter().map(|s| (s * 1e7).round() / 10.0).collect();
    println!(
        "cutoff {cut:?}: {:.0} steps/s ({:.1} µs per step; runs {us:?} µs; {builds} list builds in {steps} steps; {} helper shares run by the caller)",
        1.0 / m,
        m * 1e6,
        mrbench::dem::team::taken_over()
    );
}
