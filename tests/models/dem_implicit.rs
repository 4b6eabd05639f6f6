//! The overdamped integrator with implicit contacts ("what the overdamped integrator
//! allows"): stable far above the explicit step's contact limit, at rest exactly on the force
//! balance, first order (Euler) and second order (Heun's corrector, the backward difference
//! SBDF2) in the magnetic forces against an exact solution, and its two linear solvers agreeing
//! within their tolerance.

use mrbench::dem::implicit::{self, ContactSolveParams, Linear};
use mrbench::dem::integrate::{AdaptiveHeun, GuardParams, Integrator, Overdamped, OverdampedImplicit, Scheme};
use mrbench::dem::model::dipole::MU0_4PI;
use mrbench::dem::model::particles::{Faces, Particles, SimBox};
use mrbench::dem::run;
use mrbench::dem::scene::{IntegratorKind, Scene};
use mrbench::dem::study::{self, Material};
use mrbench::dem::system::{DipoleModel, System};

fn scene() -> Scene {
    Scene::read(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/dem/paper.toml")).unwrap()
}

/// Two of the paper's spheres on the field's axis (−z), centres `d` apart, all pairs, walls
/// far away.
fn pair_on_axis(sc: &Scene, d: f64) -> System {
    let r = sc.radius;
    let p = Particles::new(&[[0.0, 0.0, 0.0], [0.0, 0.0, -d]], &[r, r], sc.density);
    let l = 20.0 * d;
    let sbox = SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] };
    let mut inter = sc.inter.clone();
    inter.cutoff = None;
    inter.dipoles = DipoleModel::Fixed;
    System::new(p, sbox, inter).unwrap()
}

/// K = 3μ0m²/4π of the paper's fixed moments: two of them on the field's axis attract with 2K/d⁴.
fn k_pair(sc: &Scene) -> f64 {
    let m = sc.inter.fixed_moment(sc.radius);
    let m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
    3.0 * MU0_4PI * m2
}

/// Two of the paper's spheres on the field's axis, 4R apart and before they touch, approach as
/// ḋ = −4K/(γd⁴), so d⁵ = d₀⁵ − 20Kt/γ exactly: (d₀, a time t at 0.8 of the touch, d(t)).
fn approach(sc: &Scene) -> (f64, f64, f64) {
    let (r, gamma) = (sc.radius, 6.0 * std::f64::consts::PI * sc.inter.viscosity * sc.radius);
    let k = k_pair(sc);
    let d0 = 4.0 * r;
    let t_touch = gamma * (d0.powi(5) - (2.0 * r).powi(5)) / (20.0 * k);
    let t = 0.8 * t_touch;
    (d0, t, (d0.powi(5) - 20.0 * k * t / gamma).powf(0.2))
}

#[test]
fn the_implicit_step_is_stable_far_above_the_explicit_limit() {
    let sc = scene();
    let mat = Material::of(&sc);
    let guard = study::study_guard(&sc, &mat, 10.0);
    let law = sc.inter.contact;
    for (n, walls) in [(8, false), (8, true), (16, true)] {
        let est = mat.chain_limits(&law, n, walls);
        let make = || study::chain_system(&sc, n, walls, law, mat.v_ref, 3);
        let explicit = study::probe(make(), IntegratorKind::Overdamped, 1.5 * est.overdamped_stable_s, 2000, &guard);
        assert!(!explicit.stable, "explicit overdamped at 1.5× its limit ran clean ({n}, walls {walls})");
        for kind in [
            IntegratorKind::OverdampedImplicit,
            IntegratorKind::OverdampedImplicitHeun,
            IntegratorKind::OverdampedImplicitBdf2,
            IntegratorKind::OverdampedImplicitAdaptive,
        ] {
            // Above ~250× (8e-6 s) the magnetic forces' own explicit limit is near (measured: Heun
            // broke a free chain of 8 apart after 1071 steps at 1000×).
            for factor in [1.5, 30.0, 100.0] {
                // Long steps move spheres far: lists with a skin to match.
                let mut sys = make();
                sys.list.skin = 4.0 * sc.radius;
                sys.rebuild_lists();
                let o = study::probe(sys, kind, factor * est.overdamped_stable_s, 2000, &guard);
                assert!(o.stable, "{kind:?} at {factor}× the explicit limit ({n}, walls {walls}): {:?}", o.message);
            }
        }
    }
}

/// Two touching spheres along the field: whatever the step, the implicit step's fixed point is
/// the force balance k_n g = 2K/(2R − g)⁴, and at 3400× the explicit limit it gets there in a
/// few steps, while the explicit step diverges.
#[test]
fn a_touching_pair_rests_on_the_force_balance() {
    let sc = scene();
    let (r, kn) = (sc.radius, sc.inter.contact.kn);
    let k = k_pair(&sc);
    let mut g = 0.0;
    for _ in 0..100 {
        g = 2.0 * k / (2.0 * r - g).powi(4) / kn;
    }
    let dt = 1e-4;
    let schemes = [Scheme::Euler, Scheme::Heun, Scheme::Bdf2];
    let integrators = schemes
        .map(|scheme| Box::new(OverdampedImplicit { scheme, ..Default::default() }) as Box<dyn Integrator>)
        .into_iter()
        .chain([Box::new(AdaptiveHeun::default()) as Box<dyn Integrator>]);
    for integ in integrators {
        let mut sys = pair_on_axis(&sc, 2.0 * r);
        sys.compute_forces(integ.terms()).unwrap();
        for _ in 0..30 {
            integ.step(&mut sys, dt).unwrap();
        }
        let gap = 2.0 * r - (sys.p.x[2][0] - sys.p.x[2][1]).abs();
        // The step's residual tolerance (1e-9 of the forces) bounds the balance's error.
        assert!((gap - g).abs() <= 1e-8 * g, "{}: overlap {gap:e} against {g:e}", integ.name());
        assert!(sys.p.x[0][0] == 0.0 && sys.p.x[1][1] == 0.0, "{}: moved off the axis", integ.name());
    }
    let mut sys = pair_on_axis(&sc, 2.0 * r);
    sys.compute_forces(Overdamped.terms()).unwrap();
    // The explicit step jumps them 30 µm through each other: the guard's reach bound sees it.
    let guard = GuardParams::default();
    let tripped = (1..=30).any(|s| Overdamped.step(&mut sys, dt).and_then(|_| guard.check(&sys, s, dt)).is_err());
    assert!(tripped, "the explicit step at {dt} s did not trip the guard");
}

/// Two spheres approaching along the field, before they touch: the separation obeys
/// ḋ = −4K/(γd⁴), so d⁵ = d₀⁵ − 20Kt/γ exactly. The implicit step is Euler in the magnetic
/// forces (error ∝ dt), Heun's corrector and the backward difference second order (∝ dt²; the
/// latter's first step is Euler's, an O(dt²) error once).
#[test]
fn euler_is_first_order_and_heun_and_bdf2_second_in_the_magnetic_forces() {
    let sc = scene();
    let (d0, t, exact) = approach(&sc);
    for (scheme, order) in [(Scheme::Euler, 1.0), (Scheme::Heun, 2.0), (Scheme::Bdf2, 2.0)] {
        let integ = OverdampedImplicit { scheme, ..Default::default() };
        let errors: Vec<f64> = [40u32, 80, 160]
            .iter()
            .map(|&steps| {
                let dt = t / steps as f64;
                let mut sys = pair_on_axis(&sc, d0);
                sys.compute_forces(integ.terms()).unwrap();
                for _ in 0..steps {
                    integ.step(&mut sys, dt).unwrap();
                }
                ((sys.p.x[2][0] - sys.p.x[2][1]) - exact).abs()
            })
            .collect();
        for w in errors.windows(2) {
            let rate = (w[0] / w[1]).log2();
            assert!((rate - order).abs() < 0.15, "{}: errors {errors:?}, rate {rate:.3} against {order}", integ.name());
        }
    }
}

/// The block LDLᵀ and conjugate gradients solve the same linearised step of the paper's scene
/// (with its contacts formed); both stop at ‖R‖ ≤ tol, and since the Newton matrix is at least
/// γ/h, their displacements differ by at most 2·tol·h/γ.
#[test]
fn the_two_linear_solvers_agree() {
    let sc = scene();
    let mut sys = run::build(&sc, None).unwrap();
    let integ = OverdampedImplicit::default();
    let dt = 10.0 * sc.dt;
    sys.compute_forces(integ.terms()).unwrap();
    for _ in 0..400 {
        integ.step(&mut sys, dt).unwrap();
    }
    assert!(sys.stats.contacts > 100, "{} contacts", sys.stats.contacts);
    let mut st = implicit::StepState::default();
    mrbench::dem::integrate::linearize(&sys, dt, &mut st);
    let mut st_cg = st.clone();
    let kn = sys.inter.contact.kn;
    let a = implicit::solve_linearized(&mut st, kn, &ContactSolveParams::default()).unwrap();
    let cg = ContactSolveParams { linear: Linear::Cg, ..Default::default() };
    let b = implicit::solve_linearized(&mut st_cg, kn, &cg).unwrap();
    assert!(a.active > 100 && a.active == b.active, "{a:?} {b:?}");
    let gamma = 6.0 * std::f64::consts::PI * sys.inter.viscosity * sc.radius;
    let bound = (a.tol_n + b.tol_n) * dt / gamma;
    let worst =
        st.u.iter().zip(&st_cg.u).map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(worst <= bound, "displacements differ by {worst:e} m, bound {bound:e} m ({a:?}, {b:?})");
}

#[test]
fn a_step_longer_than_half_the_skin_is_refused() {
    let sc = scene();
    let mut sys = run::build(&sc, None).unwrap();
    let integ = OverdampedImplicit::default();
    sys.compute_forces(integ.terms()).unwrap();
    // 2000× the paper's step moves the fastest spheres by several skins.
    let dt = 2000.0 * sc.dt;
    let err = (0..5).find_map(|_| integ.step(&mut sys, dt).err()).expect("refused");
    let msg = err.to_string();
    assert!(msg.contains("beyond half their skin") && msg.contains("skin_diameters"), "{msg}");
}

/// The adaptive step on the same approach of two spheres: its error follows the tolerance
/// (Heun's global error ∝ h² and the substeps h ∝ √tol, so ∝ tol), it takes fewer substeps the
/// looser the tolerance, and it lands on every step's end.
#[test]
fn the_adaptive_step_keeps_its_error_in_proportion_to_its_tolerance() {
    let sc = scene();
    let r = sc.radius;
    let (d0, t, exact) = approach(&sc);
    let steps = 4;
    let runs: Vec<(f64, u64)> = [1e-4, 1e-5, 1e-6]
        .iter()
        .map(|&tol| {
            let integ = AdaptiveHeun { tol, ..Default::default() };
            let mut sys = pair_on_axis(&sc, d0);
            sys.compute_forces(integ.terms()).unwrap();
            // Each step carries the spheres past half the lists' skin; its substeps do not,
            // and the guard takes their length, not the step's.
            let guard = GuardParams::default();
            for s in 1..=steps {
                integ.step(&mut sys, t / steps as f64).unwrap();
                guard.check(&sys, s, t / steps as f64).unwrap();
            }
            assert!(sys.list.builds > 1, "the lists were never rebuilt");
            (((sys.p.x[2][0] - sys.p.x[2][1]) - exact).abs() / r, sys.implicit.substeps)
        })
        .collect();
    for w in runs.windows(2) {
        let ((e0, n0), (e1, n1)) = (w[0], w[1]);
        // A tenth of the tolerance: a tenth of the error (within a factor of 2 of it), ~√10 the substeps.
        let ratio = e0 / e1;
        assert!((5.0..20.0).contains(&ratio), "errors {runs:?}: ratio {ratio:.2} for a tenth of the tolerance");
        assert!(n1 > n0 && (n1 as f64) < 5.0 * n0 as f64, "substeps {runs:?}");
    }
    // The error stays within a few tolerances' worth over the whole approach.
    assert!(runs.iter().zip([1e-4, 1e-5, 1e-6]).all(|((e, _), tol)| *e < 100.0 * tol), "{runs:?}");
}

/// A lone sphere in a uniform field feels no force: one substep per step, none taken again.
/// A tolerance no step can meet fails with the floor it fell below, not a silent wrong answer.
#[test]
fn the_adaptive_step_is_one_substep_when_quiet_and_fails_below_its_floor() {
    let sc = scene();
    let r = sc.radius;
    let quiet = AdaptiveHeun::default();
    let mut lone = pair_on_axis(&sc, 2.0 * r);
    lone.p = Particles::new(&[[0.0, 0.0, 0.0]], &[r], sc.density);
    lone.rebuild_lists();
    lone.compute_forces(quiet.terms()).unwrap();
    for _ in 0..5 {
        quiet.step(&mut lone, 1e-5).unwrap();
    }
    assert_eq!((lone.implicit.substeps, lone.implicit.rejected), (5, 0));
    assert_eq!([lone.p.x[0][0], lone.p.x[1][0], lone.p.x[2][0]], [0.0; 3]);
    let strict = AdaptiveHeun { tol: 1e-300, ..Default::default() };
    let mut sys = pair_on_axis(&sc, 3.0 * r);
    sys.compute_forces(strict.terms()).unwrap();
    let msg = strict.step(&mut sys, 1e-4).unwrap_err().to_string();
    assert!(msg.contains("below its floor") && msg.contains("tolerance 1.000e-300 R"), "{msg}");
}
