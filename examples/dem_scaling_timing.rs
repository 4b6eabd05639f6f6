//! Times the force evaluation and whole Verlet steps of the paper's scene scaled to N spheres
//! at the same density (6-diameter cutoff): `cargo run --release --example dem_scaling_timing N`.
use mrbench::dem::{bench, run, scene::Scene, system::ForceTerms};
use std::time::Instant;
#[path = "common/mod.rs"]
mod common;
use common::env;

fn main() {
    let n: usize = std::env::args().nth(1).map_or(100_000, |s| s.parse().expect("a count"));
    let s = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    let sc = bench::scaled(&s, n);
    let t = Instant::now();
    let mut sys = run::build(&sc, None).expect("system");
    println!("build {:.3} s", t.elapsed().as_secs_f64());
    let terms = ForceTerms { drag: true, contact_damping: true };
    sys.compute_forces(terms).unwrap();
    let reps = (200_000 / n).clamp(10, 200);
    let t = Instant::now();
    for _ in 0..reps {
        sys.compute_forces(terms).unwrap();
    }
    let f = t.elapsed().as_secs_f64() / reps as f64;
    let builds: usize = env("BUILDS", 1);
    let t = Instant::now();
    for _ in 0..builds {
        sys.list.build(&sys.p, &sys.sbox);
    }
    let b = t.elapsed().as_secs_f64() / builds as f64;
    let step = bench::time_steps(&mut sys, sc.dt, reps as u64).unwrap();
    println!(
        "{n} spheres, {} pairs: forces {:.3} ms, list build {:.3} ms, step {:.3} ms ({:.1} ns per sphere-step)",
        sys.list.dipole_pairs(sys.p.len()),
        f * 1e3,
        b * 1e3,
        step * 1e3,
        step / n as f64 * 1e9
    );
}
