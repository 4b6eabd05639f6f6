//! The split loop's force error: runs the paper's scene by velocity Verlet with the far pairs
//! summed every K steps (near radius NEAR diameters, extrapolated; defaults 8 and 1.5) from
//! start SEED for STEPS steps, and every 5th step (a number prime to K's usual powers of 2) compares its forces with the plain sum at the
//! same positions (drag and dashpots left out of both: they see the half-step velocity). Prints
//! the largest per-sphere error over the run as a fraction of the touching pair's force, its
//! mean, and how the errors fall into decades. With K = 1 the error is round-off. Above it, with
//! a cutoff, a pair that crosses the cutoff between two far sums enters or leaves the sum at the
//! next far sum instead of at once, which shows as errors of the force at the cutoff
//! ((2R/r_c)⁴ of the touching force, 7.7e-4 at 6 d); CUTOFF=0 (all pairs) leaves the
//! extrapolation's own error, second order in K.
//! `cargo run --release --example dem_split_error`; env K, NEAR, SEED, STEPS, CUTOFF (diameters,
//! 0: all pairs; default the scene's).
use mrbench::dem::integrate::{Integrator, VelocityVerlet};
use mrbench::dem::run;
use mrbench::dem::scene::Scene;
use mrbench::dem::system::{FarField, ForceTerms};
#[path = "common/mod.rs"]
mod common;
use common::env;

fn main() {
    let (seed, k, near, steps): (u64, u32, f64, u64) = (env("SEED", 1), env("K", 8), env("NEAR", 1.5), env("STEPS", 5000));
    let mut plain_scene = Scene::read(std::path::Path::new("reference/dem/paper.toml")).expect("scene");
    if let Some(c) = common::env_opt::<f64>("CUTOFF") {
        plain_scene = mrbench::dem::bench::with_cutoff(&plain_scene, (c > 0.0).then_some(c));
    }
    let mut split_scene = plain_scene.clone();
    let r = plain_scene.radius;
    split_scene.inter.far = Some(FarField { near: near * 2.0 * r, every: k, linear: true });
    let mut sys = run::build(&split_scene, Some(seed)).expect("system");
    let mut plain = run::build(&plain_scene, Some(seed)).expect("system");
    let integ = VelocityVerlet;
    sys.compute_forces(integ.terms()).expect("forces");
    let m = plain_scene.inter.fixed_moment(r);
    // Two touching moments on the field's axis attract with 2·3μ0m²/(4π(2R)⁴).
    let f_touch = 6.0 * mrbench::dem::dipole::MU0_4PI * (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) / (2.0 * r).powi(4);
    let springs = ForceTerms { drag: false, contact_damping: false };
    let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0u64);
    let mut decades = [0u64; 6];
    for step in 1..=steps {
        // A copy from before the step, moved to where the step ends: its evaluation there is
        // the step's own (the same age in the far-sum schedule), with the drag and dashpots
        // left out.
        let mut probe = (step % 5 == 0).then(|| sys.clone());
        integ.step(&mut sys, split_scene.dt).expect("step");
        let Some(mut probe) = probe.take() else { continue };
        plain.p = sys.p.clone();
        plain.rebuild_lists();
        plain.compute_forces(springs).expect("forces");
        probe.p = sys.p.clone();
        probe.update_list();
        probe.compute_forces(springs).expect("forces");
        let e = probe
            .f
            .iter()
            .zip(&plain.f)
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
            .fold(0.0, f64::max)
            / f_touch;
        worst = worst.max(e);
        sum += e;
        count += 1;
        decades[(e.log10().floor() + 5.0).clamp(0.0, 5.0) as usize] += 1;
    }
    println!(
        "K = {k}, near {near} d, start {seed}, {steps} steps: largest per-sphere force error {worst:.3e} of the touching force (mean {:.3e}); samples below 1e-4, 1e-3, 1e-2, 1e-1, 1, above: {decades:?}",
        sum / count.max(1) as f64
    );
}
