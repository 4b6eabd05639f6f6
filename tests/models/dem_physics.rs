//! Physical invariants of the dipole DEM: exact
//! two-body forces, the mutual model's two-sphere closed forms, Newton's third law, a lone
//! dipole at rest, the rebound of a sphere on a wall, and the stability guard. All cheap.

use mrbench::dem::integrate::{DemError, GuardParams, Integrator, Trip, VelocityVerlet};
use mrbench::dem::model::contact_law::ContactLaw;
use mrbench::dem::model::dipole::MU0_4PI;
use mrbench::dem::model::magnetization::{Demagnetisation, Linear, Magnetization, Sphere, Tanh};
use mrbench::dem::model::particles::{Faces, Particles, SimBox};
use mrbench::dem::scene::{IntegratorKind, Scene};
use mrbench::dem::study::{self, Material};
use mrbench::dem::system::mutual::MutualParams;
use mrbench::dem::system::{DipoleModel, ForceTerms, Interactions, System};
use mrbench::units::MU0;
use std::sync::Arc;

const R: f64 = 2.5e-6;
const H: f64 = 2e5;
const EPS: f64 = f64::EPSILON;

fn paper_sphere() -> Sphere {
    Sphere { law: Arc::new(Tanh { chi: 5.25, ms: 2.1 / MU0 }), demag: Demagnetisation::None }
}

fn inter(sphere: Sphere, dipoles: DipoleModel, h: f64, contact: ContactLaw, viscosity: f64) -> Interactions {
    Interactions {
        sphere,
        h_ext: [0.0, 0.0, -h],
        dipoles,
        cutoff: None,
        skin: 0.1 * R,
        contact,
        viscosity,
        far: None,
        corrected: None,
    }
}

fn no_contact() -> ContactLaw {
    ContactLaw { kn: 0.0, xi: 0.0, no_tension: true }
}

const STATIC: ForceTerms = ForceTerms { drag: false, contact_damping: false };

/// Two spheres, the second at distance `d` from the first with the line of centres at `theta`
/// from the field (−z); forces computed.
fn pair(sphere: &Sphere, d: f64, theta: f64, dipoles: DipoleModel) -> System {
    let pos = [[0.0; 3], [d * theta.sin(), 0.0, -d * theta.cos()]];
    let p = Particles::new(&pos, &[R, R], 7800.0);
    let l = 10.0 * d;
    let sbox = SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] };
    let mut sys = System::new(p, sbox, inter(sphere.clone(), dipoles, H, no_contact(), 0.0)).unwrap();
    sys.compute_forces(STATIC).unwrap();
    sys
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn fixed_pair_force_matches_the_closed_form() {
    // Parallel moments m along ê: F_r = K(1 − 3cos²θ)/d⁴, F_θ = −K sin 2θ/d⁴, K = 3μ0m²/4π,
    // with r̂ = (sin θ, 0, −cos θ) from the first sphere to the second and θ̂ = (cos θ, 0, sin θ).
    let s = paper_sphere();
    let m = s.moment(R, H);
    let k = 3.0 * MU0_4PI * m * m;
    let mut worst: f64 = 0.0;
    for i in 0..=24 {
        let d = 2.0 * R * 10f64.powf(i as f64 / 24.0);
        for j in 0..=36 {
            let t = (j as f64 * 5.0 + 0.37 * (j % 3) as f64).to_radians();
            let sys = pair(&s, d, t, DipoleModel::Fixed);
            let (fr, ft) = (k * (1.0 - 3.0 * t.cos().powi(2)) / d.powi(4), -k * (2.0 * t).sin() / d.powi(4));
            let want = [fr * t.sin() + ft * t.cos(), 0.0, -fr * t.cos() + ft * t.sin()];
            let f = sys.f[1];
            let err = norm([f[0] - want[0], f[1] - want[1], f[2] - want[2]]) / norm(want);
            worst = worst.max(err);
            // Newton's third law holds bit for bit (dipole.rs).
            assert_eq!(sys.f[0], [-f[0], -f[1], -f[2]]);
        }
    }
    assert!(worst < 1e-13, "worst relative error {worst:e}");
}

#[test]
fn mutual_pair_matches_the_two_sphere_closed_forms() {
    // Linear law, m = 4πa³βH_local: along the line of centres F/F_fixed = 1/(1 − 2β(a/d)³)²,
    // across it 1/(1 + β(a/d)³)²; β = χ/3 without demagnetisation, χ/(χ + 3) with it.
    let params = MutualParams { tol: 1e-15, max_iter: 5000, relaxation: 0.7, anderson: 0 };
    for demag in [Demagnetisation::None, Demagnetisation::Sphere] {
        let s = Sphere { law: Arc::new(Linear { chi: 5.25 }), demag };
        let beta = s.beta();
        for d in [2.0 * R, 2.2 * R, 2.5 * R, 3.0 * R, 4.0 * R, 8.0 * R] {
            let x = beta * (R / d).powi(3);
            for (theta, want) in [(0.0, 1.0 / (1.0 - 2.0 * x).powi(2)), (std::f64::consts::FRAC_PI_2, 1.0 / (1.0 + x).powi(2))] {
                let fixed = pair(&s, d, theta, DipoleModel::Fixed).f[1];
                let sys = pair(&s, d, theta, DipoleModel::Mutual(params));
                let ratio = norm(sys.f[1]) / norm(fixed);
                // The solve stops at a relative change of ~1e-15 with contraction ρ ≤ 0.61: the
                // moments are good to ~ε/(1 − ρ), the force (∝ m²) to twice that, times a few.
                let tol = 64.0 * EPS / (1.0 - 0.61);
                assert!(
                    (ratio / want - 1.0).abs() < tol,
                    "{demag:?} d = {:.2}a θ = {theta}: ratio {ratio} against {want}",
                    d / R
                );
            }
        }
    }
}

#[test]
fn forces_sum_to_zero_without_drag_and_walls() {
    // 125 spheres on a jittered lattice, overlapping their neighbours by ~1 % of R, random
    // velocities (the dashpots act), far from the walls: Σ F = 0 to round-off.
    let n = 5;
    let mut rng_state = 0x2545F4914F6CDD1Du64;
    let mut rnd = || {
        rng_state ^= rng_state << 13;
        rng_state ^= rng_state >> 7;
        rng_state ^= rng_state << 17;
        (rng_state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut pos = Vec::new();
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let g = |i: usize| 1.99 * R * i as f64;
                pos.push([g(a) + 1e-3 * R * rnd(), g(b) + 1e-3 * R * rnd(), g(c) + 1e-3 * R * rnd()]);
            }
        }
    }
    let law = ContactLaw { kn: 200.0, xi: 0.3, no_tension: true };
    for (model, cutoff) in [
        (DipoleModel::Fixed, None),
        (DipoleModel::Fixed, Some(6.0 * 2.0 * R)),
        (DipoleModel::Mutual(MutualParams { tol: 1e-12, max_iter: 1000, relaxation: 0.5, anderson: 0 }), Some(6.0 * 2.0 * R)),
    ] {
        let mut p = Particles::new(&pos, &vec![R; pos.len()], 7800.0);
        for i in 0..p.len() {
            for k in 0..3 {
                p.v[k][i] = 0.3 * rnd();
            }
        }
        let sbox = SimBox { lo: [-100.0 * R; 3], hi: [100.0 * R; 3], faces: [Faces::Walls; 3] };
        let mut it = inter(paper_sphere(), model, H, law, 0.25);
        it.cutoff = cutoff;
        let mut sys = System::new(p, sbox, it).unwrap();
        sys.compute_forces(ForceTerms { drag: false, contact_damping: true }).unwrap();
        assert!(sys.stats.contacts > 100 && sys.stats.wall_contacts == 0);
        let total: [f64; 3] = std::array::from_fn(|k| sys.f.iter().map(|f| f[k]).sum());
        let fmax = sys.f.iter().map(|f| norm(*f)).fold(0.0, f64::max);
        // Pair terms cancel exactly; what is left is the rounding of each sphere's sum of its
        // neighbours' terms, each as large as the largest contact force k_n·g.
        let scale = fmax.max(law.kn * 0.02 * R);
        let tol = 4.0 * sys.p.len() as f64 * EPS * scale;
        assert!(norm(total) < tol, "{model:?} cutoff {cutoff:?}: |Σ F| = {:e} against {tol:e}", norm(total));
    }
}

#[test]
fn a_lone_dipole_in_a_uniform_field_does_not_move() {
    for model in [DipoleModel::Fixed, DipoleModel::Mutual(MutualParams::default())] {
        let p = Particles::new(&[[1e-5, 2e-5, 3e-5]], &[R], 7800.0);
        let sbox = SimBox::walled_cube(8e-5);
        let mut sys =
            System::new(p, sbox, inter(paper_sphere(), model, H, ContactLaw { kn: 200.0, xi: 0.3, no_tension: true }, 0.25))
                .unwrap();
        let v = VelocityVerlet;
        sys.compute_forces(v.terms()).unwrap();
        for _ in 0..200 {
            v.step(&mut sys, 1.6e-8).unwrap();
        }
        assert_eq!(sys.f[0], [0.0; 3]);
        assert_eq!(sys.p.position(0), [1e-5, 2e-5, 3e-5]);
        assert_eq!(sys.p.velocity(0), [0.0; 3]);
        assert!(norm(sys.p.moment(0)) > 6e-11);
    }
}

/// Drop one sphere onto the wall z = 0 at `v0` (no field, no drag); the rebound speed ratio.
fn rebound(xi: f64, no_tension: bool, steps_per_contact: f64) -> (f64, f64) {
    let law = ContactLaw { kn: 200.0, xi, no_tension };
    let p = Particles::new(&[[4e-5, 4e-5, R + 1e-9]], &[R], 7800.0);
    let m = p.mass[0];
    let w0 = (law.kn / m).sqrt();
    let t_contact = std::f64::consts::PI / (w0 * (1.0 - xi * xi).sqrt());
    let dt = t_contact / steps_per_contact;
    let mut sys = System::new(p, SimBox::walled_cube(8e-5), inter(paper_sphere(), DipoleModel::Fixed, 0.0, law, 0.0)).unwrap();
    let v0 = -0.3;
    sys.p.v[2][0] = v0;
    let integ = VelocityVerlet;
    sys.compute_forces(integ.terms()).unwrap();
    let mut touched = false;
    for _ in 0..(20.0 * steps_per_contact) as usize {
        integ.step(&mut sys, dt).unwrap();
        let g = R - sys.p.x[2][0];
        touched |= g > 0.0;
        if touched && g <= 0.0 {
            return (sys.p.v[2][0] / -v0, w0 * dt);
        }
    }
    panic!("no rebound");
}

#[test]
fn a_sphere_rebounds_from_a_wall_with_the_restitution_xi_implies() {
    for xi in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let want = ContactLaw { kn: 200.0, xi, no_tension: false }.restitution();
        let (coarse, wdt) = rebound(xi, false, 100.0);
        let (fine, _) = rebound(xi, false, 400.0);
        // Velocity Verlet with the dashpot at the half-step velocity, and a contact that starts
        // and ends between steps, is first order in ω0·dt (measured: |Δe| ≈ 0.02–0.1·ω0·dt over
        // ξ = 0.1…0.9): at 400 steps per contact |Δe| < ω0·dt/4, and at most half the error at 100.
        assert!((fine - want).abs() < 0.25 * wdt, "ξ = {xi}: e = {fine} against {want} (ω0·dt = {wdt:.3e})");
        assert!(
            (fine - want).abs() < 0.5 * (coarse - want).abs().max(wdt * wdt),
            "ξ = {xi}: not converging ({coarse}, {fine}, {want})"
        );
        // Without tension the contact ends when the force reaches zero, before the overlap
        // does, so less energy is lost.
        let (clipped, _) = rebound(xi, true, 400.0);
        assert!(clipped > fine, "ξ = {xi}: no-tension e = {clipped} not above {fine}");
    }
}

#[test]
fn the_guard_trips_above_the_stable_step_and_not_below() {
    let scene = Scene::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/dem/paper.toml")).unwrap();
    let mat = Material::of(&scene);
    let guard = study::study_guard(&scene, &mat, 10.0);
    let law = scene.inter.contact;
    let est = mat.chain_limits(&law, 8, false);
    let make = || study::chain_system(&scene, 8, false, law, mat.v_ref, 3);
    for (kind, limit) in [(IntegratorKind::Verlet, est.verlet_stable_s), (IntegratorKind::Overdamped, est.overdamped_stable_s)] {
        let ok = study::probe(make(), kind, 0.7 * limit, 2000, &guard);
        assert!(ok.stable, "{kind:?} at 0.7× its limit: {:?}", ok.message);
        let bad = study::probe(make(), kind, 1.5 * limit, 2000, &guard);
        assert!(!bad.stable, "{kind:?} at 1.5× its limit ran clean");
        let msg = bad.message.unwrap();
        assert!(msg.starts_with("unstable at step "), "{msg}");
        assert!(msg.contains("at particle ") && msg.contains("long chain: verlet stable <"), "{msg}");
        assert_eq!(bad.trip, Some(Trip::Chatter), "{msg}");
    }
    // A clearly unstable step trips on its first contact: overlap or chatter within a few steps.
    let mut sys = make();
    let v = VelocityVerlet;
    sys.compute_forces(v.terms()).unwrap();
    let gp = GuardParams { max_speed: 10.0 * mat.v_ref, ..GuardParams::default() };
    let dt = 5.0 * est.verlet_stable_s;
    let err = (1..=200).find_map(|s| v.step(&mut sys, dt).and_then(|_| gp.check(&sys, s, dt)).err()).expect("trips");
    assert!(matches!(err, DemError::Unstable { step, .. } if step < 200), "{err}");
}

#[test]
fn the_chain_estimates_are_the_linear_analysis() {
    // A long chain tends to μ = 4; a pair is μ = 2; the walled pair's modes are exact.
    let (k, c) = mrbench::dem::integrate::chain_mode(2, false);
    assert!((k - 2.0).abs() < 4.0 * EPS && (c - 2.0).abs() < 4.0 * EPS);
    let (k, c) = mrbench::dem::integrate::chain_mode(2, true);
    assert!((k - 3.0).abs() < 8.0 * EPS && (c - (2.0 + std::f64::consts::SQRT_2)).abs() < 8.0 * EPS, "{k} {c}");
    let (k, _) = mrbench::dem::integrate::chain_mode(1000, false);
    assert!((4.0 - k) < 1e-4);
    let _ = Linear { chi: 1.0 }.initial_susceptibility();
}
