//! Times the dipole force loop alone on the paper's start (single thread): ns per pair.
//! `cargo run --release --example dem_kernel_timing [cutoff_diameters]`
use mrbench::dem::{bench, run, scene::Scene, system::ForceTerms};
use std::time::Instant;
#[path = "common/mod.rs"]
mod common;
use common::env;

fn main() {
    let cut: Option<f64> = std::env::args().nth(1).map(|s| s.parse().expect("a number"));
    let s = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    let sc = bench::with_cutoff(&s, cut.or(Some(6.0)));
    let mut sys = run::build(&sc, None).expect("system");
    let terms = ForceTerms { drag: false, contact_damping: false };
    sys.compute_forces(terms).unwrap();
    let reps: usize = env("REPS", 400);
    let pairs0 = sys.pair_evaluations;
    let t = Instant::now();
    for _ in 0..reps {
        sys.compute_forces(terms).unwrap();
    }
    let dt = t.elapsed().as_secs_f64();
    let pairs = (sys.pair_evaluations - pairs0) as f64;
    println!(
        "{:.3} ns/pair wall, {:.1} µs per evaluation, {} pairs",
        dt / pairs * 1e9,
        dt / reps as f64 * 1e6,
        pairs / reps as f64
    );
}
