//! Speed of the particle model (criterion): one force evaluation and one velocity-Verlet
//! step on the paper's 1000-sphere start (reference/dem/paper.toml, seed 1) at dipole cutoffs
//! of 4, 6 and 8 diameters and with all pairs; one overdamped step; one step of the implicit
//! overdamped model with Heun's corrector at 75× the paper's dt; and one step of 200× the paper's
//! dt by the adaptive implicit step at 1e-3 R (the cheapest model that matched the chains on the
//! whole 8 ms test from the three starts; its substeps are long or short as the scene asks, so a
//! step's time depends on how far the run has gone). `mrbench bench dem` sets the Verlet steps
//! beside LAMMPS on the same scene. The corrected pair model's Verlet step at the 6-diameter
//! cutoff; and the exact two-sphere force of one configuration to 1e-10 (χ = 5.25 at contact and
//! at a gap of 0.1a) and the corrected model's whole table at the paper's secant χ = 4.65.
//! The sheared scene (reference/dem/shear.toml, 2065 spheres at φ = 0.3 between two held layers,
//! 2353 atoms): one velocity-Verlet step with the top layer moving at the scene's rate, the step
//! `mrbench bench dem` sets beside LAMMPS on the same start and deck.

use criterion::{Criterion, criterion_group};
use mrbench::dem::integrate::{AdaptiveHeun, Integrator, Overdamped, OverdampedImplicit, Scheme, VelocityVerlet};
use mrbench::dem::model::pair_correction::{DEFAULT_INTERVALS, PairCorrection};
use mrbench::dem::model::two_sphere::{ExactParams, TwoSpheres};
use mrbench::dem::run;
use mrbench::dem::scene::Scene;
use mrbench::dem::system::ForceTerms;
use std::hint::black_box;
use std::path::Path;

fn scene(cutoff_diameters: Option<f64>) -> Scene {
    let mut s = Scene::read(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"))).expect("paper scene");
    s.cutoff_diameters = cutoff_diameters;
    s.inter.cutoff = cutoff_diameters.map(|c| c * 2.0 * s.radius);
    s
}

fn forces(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_paper_1000");
    for (name, cut) in [("cutoff_4d", Some(4.0)), ("cutoff_6d", Some(6.0)), ("cutoff_8d", Some(8.0)), ("all_pairs", None)] {
        let sc = scene(cut);
        let mut sys = run::build(&sc, None).expect("system");
        let terms = ForceTerms { drag: true, contact_damping: true };
        g.bench_function(format!("forces_{name}"), |b| {
            b.iter(|| {
                sys.compute_forces(terms).unwrap();
                black_box(sys.f[0])
            })
        });
        let mut sys = run::build(&sc, None).expect("system");
        sys.compute_forces(terms).unwrap();
        g.bench_function(format!("verlet_step_{name}"), |b| b.iter(|| VelocityVerlet.step(&mut sys, sc.dt).unwrap()));
    }
    let sc = scene(Some(4.0));
    let mut sys = run::build(&sc, None).expect("system");
    sys.compute_forces(Overdamped.terms()).unwrap();
    g.bench_function("overdamped_step_cutoff_4d", |b| b.iter(|| Overdamped.step(&mut sys, sc.dt).unwrap()));
    let mut sc = scene(Some(6.0));
    sc.inter.skin = 0.4 * 2.0 * sc.radius;
    let heun = OverdampedImplicit { scheme: Scheme::Heun, ..Default::default() };
    let mut sys = run::build(&sc, None).expect("system");
    sys.compute_forces(heun.terms()).unwrap();
    g.bench_function("implicit_heun_step_75dt_cutoff_6d", |b| b.iter(|| heun.step(&mut sys, 75.0 * sc.dt).unwrap()));
    sc.inter.skin = 0.5 * 2.0 * sc.radius;
    let adaptive = AdaptiveHeun::default();
    let mut sys = run::build(&sc, None).expect("system");
    sys.compute_forces(adaptive.terms()).unwrap();
    g.bench_function("adaptive_step_200dt_cutoff_6d", |b| b.iter(|| adaptive.step(&mut sys, 200.0 * sc.dt).unwrap()));
    let mut sc = scene(Some(6.0));
    sc.inter.corrected = Some(sc.corrected_model().expect("the corrected model's table"));
    let mut sys = run::build(&sc, None).expect("system");
    sys.compute_forces(VelocityVerlet.terms()).unwrap();
    g.bench_function("verlet_step_corrected_cutoff_6d", |b| b.iter(|| VelocityVerlet.step(&mut sys, sc.dt).unwrap()));
    g.finish();
}

fn exact_pair(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_exact_pair");
    let pair = TwoSpheres { chi: 5.25, a1: 1.0, a2: 1.0 };
    for (name, d) in [("contact", 2.0), ("gap_0.1a", 2.1)] {
        g.bench_function(format!("chi_5.25_{name}"), |b| {
            b.iter(|| black_box(pair.solve(d, &ExactParams::default()).unwrap().axial.dalpha))
        });
    }
    g.bench_function("table_chi_4.65", |b| {
        b.iter(|| black_box(PairCorrection::build(4.65, DEFAULT_INTERVALS, 1e-10).unwrap().multipoles))
    });
    g.finish();
}

fn sheared(c: &mut Criterion) {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/shear.toml"));
    let bench = mrbench::dem::shear::setup::StepBench::read(path).expect("the sheared scene");
    let mut sys = bench.system().expect("the sheared system");
    let mut g = c.benchmark_group("dem_sheared_2353");
    let dt = bench.scene.dt;
    g.bench_function("verlet_step_top_layer_moving_cutoff_6d", |b| b.iter(|| VelocityVerlet.step(&mut sys, dt).unwrap()));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = forces, exact_pair, sheared
}
