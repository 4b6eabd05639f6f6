use super::*;
use crate::dem::isa::Isa;
use crate::dem::scene::Scene;

/// The vectorised, blocked loops of every instruction set the CPU has against a plain double
/// loop over `dipole::pair_force` and against the portable loops, for the fixed and mutual
/// kernels, with a cutoff and with all pairs, walls and periodic.
#[test]
fn pair_loops_of_every_instruction_set_match_the_plain_sum() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let base = Scene::read(path).unwrap();
    // The paper's field along −z (the pair loops' path for a field along an axis) and, for
    // fixed moments, the same field tilted off every axis (their general path).
    let tilted = |c: &(bool, Option<f64>, bool, bool)| !c.2;
    let cases =
        pair_loop_cases().into_iter().map(|c| (c, false)).chain(pair_loop_cases().into_iter().filter(tilted).map(|c| (c, true)));
    let cases: Vec<_> = cases.collect();
    let mut portable_forces = Vec::new();
    let runs = Isa::available().into_iter().flat_map(|i| cases.iter().enumerate().map(move |(c, &case)| (i, c, case)));
    for (isa, c, ((periodic, cut, mutual, full), tilt)) in runs {
        let mut sc = crate::dem::bench::with_cutoff(&base, cut);
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        if periodic {
            sc.sbox.faces = [Faces::Periodic; 3];
        }
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        // Full rows (each pair from both ends, in cell order) as large systems use.
        sys.list.full = full;
        sys.set_isa(isa);
        assert_eq!(sys.isa(), isa);
        if tilt {
            sys.inter.h_ext = [0.6e5, -0.4e5, -1.8e5];
            sys.set_fixed_moments();
        }
        if mutual {
            // Moments from the fixed model with a twist, so they are not parallel.
            for i in 0..sys.p.len() {
                sys.p.m[0][i] = 1e-11 * ((i % 7) as f64 - 3.0);
            }
            sys.inter.dipoles = DipoleModel::Mutual(MutualParams::default());
        }
        sys.dipole_forces(true, None);
        let n = sys.p.len();
        let rc2 = sys.inter.cutoff.map_or(f64::INFINITY, |r| r * r);
        let mut fmax: f64 = 0.0;
        let mut want = vec![[0.0; 3]; n];
        let (mut want_e, mut abs_e, mut pairs) = (0.0, 0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                if i == j {
                    continue;
                }
                let d: Vec3 = std::array::from_fn(|k| sys.sbox.wrap_delta(k, sys.p.x[k][i] - sys.p.x[k][j]));
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc2 {
                    let f = crate::dem::model::dipole::pair_force(sys.p.moment(i), sys.p.moment(j), d);
                    for k in 0..3 {
                        want[i][k] += f[k];
                    }
                    if j > i {
                        let e = crate::dem::model::dipole::pair_energy(sys.p.moment(i), sys.p.moment(j), d);
                        (want_e, abs_e, pairs) = (want_e + e, abs_e + e.abs(), pairs + 1.0);
                    }
                }
            }
            fmax = fmax.max(want[i].iter().map(|v| v.abs()).fold(0.0, f64::max));
        }
        // The energy over the same pairs, each once (half rows hold a pair either way round,
        // full rows twice): round-off at most one ulp of the running sum per pair.
        let e = sys.magnetic_energy();
        let tol_e = pairs * f64::EPSILON * abs_e;
        assert!(
            (e - want_e).abs() <= tol_e,
            "energy, periodic {periodic} cutoff {cut:?} mutual {mutual} full {full}: {e:e} against {want_e:e} (tolerance {tol_e:e})"
        );
        // Round-off: each force sums up to n terms of size up to the touching force.
        let touch = crate::dem::bench::touching_force(&sys);
        let tol = 16.0 * f64::EPSILON * n as f64 * touch;
        let mut worst: f64 = 0.0;
        let mut net = [0.0; 3];
        for i in 0..n {
            for k in 0..3 {
                worst = worst.max((sys.f[i][k] - want[i][k]).abs());
                net[k] += sys.f[i][k];
            }
        }
        let case = format!("{isa}, periodic {periodic} cutoff {cut:?} mutual {mutual} full {full} tilted {tilt}");
        assert!(worst <= tol, "{case}: worst {worst:e} > {tol:e} (max |F| {fmax:e})");
        for k in 0..3 {
            assert!(net[k].abs() <= tol, "{case}: net force {net:?}");
        }
        // Against the portable loops on the same case (they come first): the same pairs, in
        // the same blocks, each force's terms rounded in either.
        if isa == Isa::Portable {
            portable_forces.push(sys.f.clone());
        } else {
            let worst = sys.f.iter().zip(&portable_forces[c]).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()));
            let worst = worst.fold(0.0, f64::max);
            assert!(worst <= tol, "{case}: {worst:e} N from the portable loops (tolerance {tol:e})");
        }
    }
}

/// The mutual solve (its field loop) gives the same moments with full rows as with half
/// rows, to the solve's tolerance: both iterate the same map from the same start.
#[test]
fn mutual_solve_full_rows_match_half_rows() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let mut sc = crate::dem::bench::with_cutoff(&Scene::read(path).unwrap(), Some(4.0));
    sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
    let params = MutualParams::default();
    let solve = |full: bool| {
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        sys.list.full = full;
        sys.rebuild_lists();
        sys.inter.dipoles = DipoleModel::Mutual(params);
        sys.solve_moments().unwrap();
        (sys.p.m.clone(), sys.mutual.unwrap().iterations)
    };
    let (half, it_half) = solve(false);
    let (full, it_full) = solve(true);
    let scale = half.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
    assert!(it_half > 1, "the field loop was exercised ({it_half} iterations)");
    for k in 0..3 {
        for (a, b) in half[k].iter().zip(&full[k]) {
            // Both stop at a relative change ≤ tol; the remaining error is of that order.
            assert!((a - b).abs() <= 10.0 * params.tol * scale, "{a:e} vs {b:e} ({it_half} / {it_full} iterations)");
        }
    }
}

/// Over the candidate pairs of `sys` (a walled box), the dipole forces at positions `at`
/// of those near (0 < r < `rin`) at `a` and not at `b`, minus those near at `b` and not at
/// `a`; and how many pairs changed side.
fn changed_sides(sys: &System, a: &[Vec<f64>; 3], b: &[Vec<f64>; 3], at: &[Vec<f64>; 3], rin: f64) -> (Vec<Vec3>, usize) {
    let mut out = vec![[0.0; 3]; sys.p.len()];
    let mut changed = 0;
    let r = |x: &[Vec<f64>; 3], i: usize, j: usize| (0..3).map(|k| (x[k][i] - x[k][j]).powi(2)).sum::<f64>().sqrt();
    for &(i, j) in &sys.list.contact {
        let (i, j) = (i as usize, j as usize);
        let (near_a, near_b) = (r(a, i, j) < rin, r(b, i, j) < rin);
        if near_a == near_b {
            continue;
        }
        changed += 1;
        let d = [0, 1, 2].map(|k| at[k][i] - at[k][j]);
        let f = crate::dem::model::dipole::pair_force(sys.p.moment(i), sys.p.moment(j), d);
        let sign = if near_a { 1.0 } else { -1.0 };
        for k in 0..3 {
            out[i][k] += sign * f[k];
            out[j][k] -= sign * f[k];
        }
    }
    (out, changed)
}

/// The split loop (multiple time stepping): summed every step it is the plain sum to
/// round-off; held, its far part is the far sum of the step it was made on, exactly, and
/// its near part is the present force of the pairs that were near *then*: a pair that
/// crossed the near radius in between is counted once, on the side it was on (the case
/// has one). Half and full rows alike.
#[test]
fn far_field_split_holds_the_far_sum() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let base = Scene::read(path).unwrap();
    let terms = ForceTerms { drag: false, contact_damping: false };
    for full in [false, true] {
        let mut sc = base.clone();
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        let build = |far: Option<FarField>| {
            let mut sc = sc.clone();
            sc.inter.far = far;
            let mut sys = crate::dem::run::build(&sc, None).unwrap();
            sys.list.full = full;
            sys.rebuild_lists();
            sys
        };
        let near = 2.0 * 2.0 * sc.radius;
        let mut plain = build(None);
        plain.compute_forces(terms).unwrap();
        let mut every1 = build(Some(FarField { near, every: 1, linear: false }));
        every1.compute_forces(terms).unwrap();
        let n = plain.p.len();
        let tol = 16.0 * f64::EPSILON * n as f64 * crate::dem::bench::touching_force(&plain);
        for i in 0..n {
            for k in 0..3 {
                assert!((plain.f[i][k] - every1.f[i][k]).abs() <= tol, "full {full}: sphere {i}");
            }
        }
        // Held for 3 evaluations: move every sphere, then compare with near(now) + far(then).
        let mut held = build(Some(FarField { near, every: 3, linear: false }));
        held.compute_forces(terms).unwrap();
        let far_then = held.far.f.clone();
        for i in 0..n {
            held.p.x[0][i] += 1e-8 * ((i % 5) as f64 - 2.0);
        }
        held.update_list();
        held.compute_forces(terms).unwrap();
        let mut fresh = build(Some(FarField { near, every: 1, linear: false }));
        fresh.p = held.p.clone();
        fresh.rebuild_lists();
        fresh.compute_forces(terms).unwrap();
        let mut near_now = fresh.f.clone();
        for i in 0..n {
            for k in 0..3 {
                near_now[i][k] -= fresh.far.f[i][k];
            }
        }
        let (crossed, changed) = changed_sides(&held, &held.far.x, &held.p.x, &held.p.x, near);
        assert!(changed > 0, "no pair crossed the near radius: the case does not test the classification");
        let mut moved = false;
        for i in 0..n {
            assert_eq!(held.far.f[i], far_then[i], "full {full}: the held far sum changed");
            for k in 0..3 {
                let want = near_now[i][k] + crossed[i][k] + far_then[i][k];
                assert!((held.f[i][k] - want).abs() <= tol, "full {full}: sphere {i} {} vs {want}", held.f[i][k]);
                moved |= fresh.far.f[i][k] != far_then[i][k];
            }
        }
        assert!(moved, "the far sum must have changed with the positions, or the test shows nothing");
        // The third evaluation refreshes it.
        held.compute_forces(terms).unwrap();
        held.compute_forces(terms).unwrap();
        for i in 0..n {
            for k in 0..3 {
                assert!((held.far.f[i][k] - fresh.far.f[i][k]).abs() <= tol, "full {full}: refreshed far sum");
            }
        }
    }
}

/// A split loop's near dipole pairs summed with the contact candidates (`compute_forces`)
/// against the near pairs and the contact loop apart (`magnetic_forces` then
/// `forces_with_magnetic`), on pressed spheres with velocities (contacts and dashpots
/// acting): the same forces to round-off and the same contact statistics.
#[test]
fn near_pairs_with_the_contacts_match_the_near_loop() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let mut sc = Scene::read(path).unwrap();
    sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
    sc.inter.far = Some(FarField { near: 1.5 * 2.0 * sc.radius, every: 1, linear: false });
    let terms = ForceTerms { drag: true, contact_damping: true };
    let mut sys = crate::dem::run::build(&sc, None).unwrap();
    // Press the spheres towards the box's centre until many overlap.
    let n = sys.p.len();
    for k in 0..3 {
        let c = 0.5 * (sys.sbox.lo[k] + sys.sbox.hi[k]);
        for i in 0..n {
            sys.p.x[k][i] = c + 0.55 * (sys.p.x[k][i] - c);
            sys.p.v[k][i] = 1e-3 * (((i * 7 + k * 3) % 11) as f64 - 5.0);
        }
    }
    sys.rebuild_lists();
    sys.magnetic_forces().unwrap();
    let magnetic = sys.f.clone();
    sys.forces_with_magnetic(&magnetic, terms);
    let (apart, stats_apart) = (sys.f.clone(), sys.stats);
    sys.compute_forces(terms).unwrap();
    assert!(stats_apart.contacts > n / 4, "{} contacts: the case does not test the contacts", stats_apart.contacts);
    assert_eq!((sys.stats.contacts, sys.stats.flips), (stats_apart.contacts, stats_apart.flips));
    assert_eq!(sys.stats.max_overlap_ratio, stats_apart.max_overlap_ratio);
    // Forces of magnitude up to the largest contact force, summed over ~20 terms per sphere.
    let scale = sys.inter.contact.kn * stats_apart.max_overlap_ratio * sys.p.radius[0];
    let tol = 64.0 * f64::EPSILON * (scale + crate::dem::bench::touching_force(&sys));
    for i in 0..n {
        for k in 0..3 {
            assert!((sys.f[i][k] - apart[i][k]).abs() <= tol, "sphere {i}: {} vs {}", sys.f[i][k], apart[i][k]);
        }
    }
}

/// The linear hold: between sums the far force follows the line through its last two sums
/// (the first interval, with one sum only, holds it), the older sum brought to the newer
/// one's pair set; and the near pairs are those of the last sum (the case has pairs that
/// cross the near radius).
#[test]
fn far_field_linear_hold_extrapolates() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let mut sc = Scene::read(path).unwrap();
    sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
    let terms = ForceTerms { drag: false, contact_damping: false };
    let near = 2.0 * 2.0 * sc.radius;
    let build = |far: FarField| {
        let mut sc = sc.clone();
        sc.inter.far = Some(far);
        crate::dem::run::build(&sc, None).unwrap()
    };
    // The far sum and the near sum at `p`, from a system that sums every step.
    let sums = |p: &Particles| {
        let mut s = build(FarField { near, every: 1, linear: false });
        s.p = p.clone();
        s.rebuild_lists();
        s.compute_forces(terms).unwrap();
        let near: Vec<Vec3> = s.f.iter().zip(&s.far.f).map(|(f, h)| std::array::from_fn(|k| f[k] - h[k])).collect();
        (s.far.f.clone(), near)
    };
    let mut sys = build(FarField { near, every: 2, linear: true });
    let n = sys.p.len();
    let tol = 16.0 * f64::EPSILON * n as f64 * crate::dem::bench::touching_force(&sys);
    let (mut far, mut xs) = (Vec::new(), Vec::new());
    let mut crossings = 0;
    for eval in 0..4 {
        if eval > 0 {
            for i in 0..n {
                sys.p.x[2][i] += 2e-8 * ((i % 3) as f64 - 1.0);
            }
            sys.update_list();
        }
        sys.compute_forces(terms).unwrap();
        let (f_now, near_now) = sums(&sys.p);
        far.push(f_now);
        xs.push(sys.p.x.clone());
        // Sums on evaluations 0 and 2; the near pairs of the sum before.
        let then = &xs[eval - eval % 2];
        let (crossed, changed) = changed_sides(&sys, then, &sys.p.x, &sys.p.x, near);
        crossings += changed;
        let older = (eval == 3).then(|| changed_sides(&sys, &xs[0], &xs[2], &xs[0], near).0);
        for i in 0..n {
            for k in 0..3 {
                let want_far = match &older {
                    None => far[eval - eval % 2][i][k],
                    Some(c) => far[2][i][k] + 0.5 * (far[2][i][k] - (far[0][i][k] + c[i][k])),
                };
                let want = near_now[i][k] + crossed[i][k] + want_far;
                assert!((sys.f[i][k] - want).abs() <= tol, "evaluation {eval}, sphere {i}: {} vs {want}", sys.f[i][k]);
            }
        }
    }
    assert!((0..n).any(|i| far[2][i] != far[0][i]), "the far sums must differ, or the test shows nothing");
    assert!(crossings > 0 && changed_sides(&sys, &xs[0], &xs[2], &xs[0], near).1 > 0, "no pair crossed the near radius");
}

/// A field along −z takes the pair loop's path for a field along an axis, which leaves
/// out the products with e's zero components; the general path, taken for the same field
/// with an x component of 1e-295 A/m (which changes no product's rounding), gives the same
/// bits, with half rows and full, a cutoff and all pairs.
#[test]
fn a_field_along_z_gives_the_general_paths_bits() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let base = Scene::read(path).unwrap();
    for (cut, full) in [(Some(4.0), false), (Some(4.0), true), (None, false), (None, true)] {
        let mut sc = crate::dem::bench::with_cutoff(&base, cut);
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        sys.list.full = full;
        sys.rebuild_lists();
        assert_eq!(sys.parallel_direction(), Some([0.0, 0.0, -1.0]));
        sys.dipole_forces(true, None);
        let along = sys.f.clone();
        sys.inter.h_ext[0] = 1e-295;
        sys.set_fixed_moments();
        let e = sys.parallel_direction().unwrap();
        assert!(e[0] > 0.0 && e[2] == -1.0);
        // The listed rows again (the first loop pruned them for the loops after).
        sys.rebuild_lists();
        sys.dipole_forces(true, None);
        assert!(along.iter().any(|f| f[0] != 0.0));
        assert_eq!(along, sys.f, "cutoff {cut:?} full {full}");
    }
}

/// Every (periodic, cutoff in diameters, mutual, full rows) case of the pair-loop test.
fn pair_loop_cases() -> Vec<(bool, Option<f64>, bool, bool)> {
    let mut out = Vec::new();
    for periodic in [false, true] {
        for cut in [Some(4.0), None] {
            for mutual in [false, true] {
                for full in [false, true] {
                    out.push((periodic, cut, mutual, full));
                }
            }
        }
    }
    out
}

/// A lone sphere in a field gradient feels μ0 G m along the rising |H| and nothing else;
/// its moment is the fixed moment of the field at its centre.
#[test]
fn lone_sphere_in_a_gradient() {
    use crate::dem::model::magnetization::{Sphere, Tanh};
    let g = 1e9; // A/m², so |H| rises by 2e3 A/m per µm along z
    let grad = FieldGradient::new([[g, 0.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, -2.0 * g]], [40e-6; 3]).unwrap();
    assert!(FieldGradient::new([[g, 1.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, -2.0 * g]], [0.0; 3]).is_err());
    assert!(FieldGradient::new([[g, 0.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, g]], [0.0; 3]).is_err());
    let p = Particles::new(&[[40e-6, 40e-6, 45e-6]], &[2.5e-6], 7800.0);
    let inter = Interactions {
        sphere: Sphere {
            law: std::sync::Arc::new(Tanh { chi: 5.25, ms: 2.1 / crate::units::MU0 }),
            demag: crate::dem::model::magnetization::Demagnetisation::None,
        },
        h_ext: [0.0, 0.0, -2e5],
        dipoles: DipoleModel::Fixed,
        cutoff: Some(15e-6),
        skin: 1e-6,
        contact: ContactLaw { kn: 200.0, xi: 0.3, no_tension: true },
        viscosity: 0.25,
        far: None,
        corrected: None,
    };
    let mut sys = System::new(p, SimBox::walled_cube(80e-6), inter).unwrap();
    sys.set_gradient(Some(grad)).unwrap();
    sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).unwrap();
    let hz = -2e5 - 2.0 * g * 5e-6;
    let m = sys.inter.sphere.moment(2.5e-6, hz.abs());
    assert!((sys.p.m[2][0] + m).abs() <= 4.0 * f64::EPSILON * m);
    let fz = crate::units::MU0 * 2.0 * g * m;
    assert!((sys.f[0][2] - fz).abs() <= 8.0 * f64::EPSILON * fz, "{} vs {fz}", sys.f[0][2]);
    assert_eq!((sys.f[0][0], sys.f[0][1]), (0.0, 0.0));
}

/// The forces are the same bit for bit on 1 and 3 threads, on the parallel path (8- and
/// 4-diameter cutoffs, above `PARALLEL_PAIRS`, over `team`), the sequential one (2 diameters)
/// and all pairs, with half rows and with full ones.
#[test]
fn contacts_beside_the_dipole_loop_give_the_same_forces() {
    // The paper's scene at 4 d: compute_forces runs the contact pass beside the dipole
    // loop's blocks; the magnetic forces alone and then the contacts on their own must give
    // the same bits, contact statistics included, at states with contacts.
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let sc = crate::dem::bench::with_cutoff(&Scene::read(path).unwrap(), Some(4.0));
    let mut sys = crate::dem::run::build(&sc, None).unwrap();
    assert!(sys.contacts_beside_dipoles());
    for terms in [ForceTerms { drag: true, contact_damping: true }, ForceTerms { drag: false, contact_damping: false }] {
        for _ in 0..3 {
            for _ in 0..40 {
                crate::dem::integrate::Integrator::step(&crate::dem::integrate::VelocityVerlet, &mut sys, sc.dt).unwrap();
            }
            let mut apart = sys.clone();
            sys.compute_forces(terms).unwrap();
            apart.magnetic_forces().unwrap();
            let magnetic = apart.f.clone();
            apart.forces_with_magnetic(&magnetic, terms);
            assert!(sys.stats.contacts > 0, "a state with contacts");
            assert_eq!((&sys.f, sys.stats), (&apart.f, apart.stats));
        }
    }
}

#[test]
fn forces_do_not_depend_on_the_thread_count() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let base = Scene::read(path).unwrap();
    let cases = [(Some(8.0), false), (Some(4.0), false), (Some(2.0), false), (None, false), (Some(8.0), true), (None, true)];
    for (cut, full) in cases {
        let sc = crate::dem::bench::with_cutoff(&base, cut);
        let forces = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut sys = crate::dem::run::build(&sc, None).unwrap();
                sys.list.full = full;
                sys.rebuild_lists();
                sys.compute_forces(ForceTerms { drag: true, contact_damping: true }).unwrap();
                let first = sys.f.clone();
                // Steps on: the pruned rows written and read by the loops of a run.
                for _ in 0..60 {
                    crate::dem::integrate::Integrator::step(&crate::dem::integrate::VelocityVerlet, &mut sys, sc.dt).unwrap();
                }
                (first, sys.f, sys.p.x, sys.list.prunes())
            })
        };
        assert_eq!(forces(1), forces(3), "cutoff {cut:?} full rows {full}");
    }
}

/// The fixed moment is the law's at |H| along any direction, also where H's square leaves
/// double precision (|H| = 1.35e154 A/m squares to infinity, 1e-160 to below the normal
/// range): the tanh law saturates there, and a field of 1e-160 along three axes still has its
/// moment along H. Below the overflow the moment is the plain formula's, bit for bit.
#[test]
fn the_fixed_moment_follows_h_where_its_square_overflows_or_underflows() {
    use crate::dem::model::magnetization::{Magnetization, Tanh};
    use crate::dem::model::particles::{norm, sphere_volume};
    let law = Tanh { chi: 5.25, ms: 2.1 / crate::units::MU0 };
    let inter = |h: Vec3| Interactions {
        sphere: Sphere { law: std::sync::Arc::new(law), demag: crate::dem::model::magnetization::Demagnetisation::None },
        h_ext: h,
        dipoles: DipoleModel::Fixed,
        cutoff: None,
        skin: 0.0,
        contact: ContactLaw { kn: 1.0, xi: 0.0, no_tension: true },
        viscosity: 0.0,
        far: None,
        corrected: None,
    };
    let r = 2.5e-6;
    let saturated = sphere_volume(r) * law.ms;
    for h in [1.3e154, 1.35e154, 1e200, 1e300, f64::MAX] {
        for dir in [[0.0, 0.0, -1.0], [0.6, -0.8, 0.0], [0.48, -0.6, 0.64]] {
            let m = inter([h * dir[0], h * dir[1], h * dir[2]]).fixed_moment(r);
            let n = norm(m);
            assert!((n - saturated).abs() <= 4.0 * f64::EPSILON * saturated, "|H| = {h:e} along {dir:?}: |m| = {n:e}");
            for k in 0..3 {
                assert!(
                    (m[k] - saturated * dir[k]).abs() <= 4.0 * f64::EPSILON * saturated,
                    "|H| = {h:e} along {dir:?}: m = {m:?}"
                );
            }
        }
    }
    let tiny = inter([1e-160, 1e-160, 1e-160]).fixed_moment(r);
    assert!(tiny.iter().all(|&m| m > 0.0 && m == tiny[0]), "{tiny:?}");
    let h: Vec3 = [0.6e5, -0.4e5, -1.8e5];
    let plain = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
    assert_eq!(norm(h).to_bits(), plain.to_bits());
    let s = sphere_volume(r) * law.magnetization(plain) / plain;
    assert_eq!(inter(h).fixed_moment(r), [s * h[0], s * h[1], s * h[2]]);
}

#[test]
fn a_contact_flips_only_by_a_force_outside_the_dead_band() {
    use super::contacts::{track, track_open};
    let band = 1e-6;
    let mut st = ContactStats::default();
    let mut s = ContactState { sign: 1, run: 3, felt: false };
    // From a push inside the band to a gap inside it: the sign changes, the run stays, and it is
    // still weighed for the worst.
    track_open(&mut s, -0.9e-6, band, &mut st, 4, 5);
    assert_eq!((s.sign, s.run, st.flips, st.worst_run), (-1, 3, 0, (4, 5, 3)));
    // A push past the band: a flip; back to a gap inside it: a flip too (the last step was felt).
    track(&mut s, true, true, &mut st, 4, 5);
    assert_eq!((s.sign, s.run, st.flips, st.worst_run), (1, 4, 1, (4, 5, 4)));
    track_open(&mut s, -0.5e-6, band, &mut st, 4, 5);
    assert_eq!((s.sign, s.run, st.flips), (-1, 5, 2));
    // Open again: no change of sign, the run ends.
    track_open(&mut s, -2e-6, band, &mut st, 4, 5);
    assert_eq!((s.sign, s.run, s.felt), (-1, 0, true));
    // An unsigned open contact stays unsigned, however far it is.
    let mut u = ContactState::default();
    track_open(&mut u, -1.0, band, &mut st, 4, 5);
    assert_eq!((u.sign, u.run), (0, 0));
}

#[test]
fn anderson_mixing_finds_the_relaxed_iterations_moments_in_fewer_iterations() {
    // The paper's spheres at 5e4 A/m, where the tanh law is near linear and the relaxed
    // iteration contracts slowly (β = χ/3 = 1.75 without demagnetisation).
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let mut sc = crate::dem::bench::with_cutoff(&Scene::read(path).unwrap(), Some(4.0));
    sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
    sc.inter.h_ext = [0.0, 0.0, 5e4];
    let solve = |anderson: usize, tol: f64| {
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        sys.inter.dipoles = DipoleModel::Mutual(MutualParams { tol, max_iter: 100_000, relaxation: 0.7, anderson });
        sys.solve_moments().unwrap();
        (sys.p.m.clone(), sys.mutual.unwrap())
    };
    let (plain, _) = solve(0, 1e-14);
    let (_, pi) = solve(0, 1e-12);
    let (mixed, mi) = solve(5, 1e-12);
    let scale = plain.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
    for k in 0..3 {
        for (a, b) in plain[k].iter().zip(&mixed[k]) {
            // The mixed solve stops at a change ≤ 1e-12 of the largest moment; the remaining
            // error is of that order (the reference is 100× tighter).
            assert!((a - b).abs() <= 10.0 * 1e-12 * scale, "{a:e} vs {b:e}");
        }
    }
    // Fewer than about half the relaxed iteration's at the same tolerance.
    assert!(2 * mi.iterations < pi.iterations + 8, "{} mixed against {} relaxed iterations", mi.iterations, pi.iterations);
}
