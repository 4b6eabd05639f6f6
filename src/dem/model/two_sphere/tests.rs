use super::*;
use crate::dem::model::dipole::{dipole_field, pair_force};

const PAPER_CHI: f64 = 5.25;

/// Pₙᵐ(x) for m = 0, 1 without the Condon–Shortley phase, by the upward recurrence in n.
fn legendre(n: usize, m: usize, x: f64) -> f64 {
    let s = (1.0 - x * x).max(0.0).sqrt();
    let (mut p0, mut p1) = if m == 0 { (1.0, x) } else { (0.0, s) };
    if n == 0 {
        return if m == 0 { 1.0 } else { 0.0 };
    }
    for k in 1..n {
        let kf = k as f64;
        let mf = m as f64;
        let p2 = ((2.0 * kf + 1.0) * x * p1 - (kf + mf) * p0) / (kf + 1.0 - mf);
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// The potential per unit field of the solution at a point (spherical about each centre,
/// centre 1 at the origin, centre 2 at +d ẑ, the field at `angle` to ẑ in the x–z plane).
fn potential(e: &Exact, p: Vec3, angle: f64) -> f64 {
    potential_without(e, p, angle, None)
}

/// [`potential`] less sphere `skip`'s own multipoles: the field incident on it.
fn potential_without(e: &Exact, p: Vec3, angle: f64, skip: Option<usize>) -> f64 {
    let (s, c) = angle.sin_cos();
    let centres = [[0.0, 0.0, 0.0], [0.0, 0.0, e.d]];
    let radii = [e.spheres.a1, e.spheres.a2];
    let mut psi = -(s * p[0] + c * p[2]);
    for (i, ctr) in centres.iter().enumerate() {
        if skip == Some(i) {
            continue;
        }
        let q = [p[0] - ctr[0], p[1] - ctr[1], p[2] - ctr[2]];
        let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        let ct = q[2] / r;
        let rho = (q[0] * q[0] + q[1] * q[1]).sqrt();
        let cphi = if rho > 0.0 { q[0] / rho } else { 1.0 };
        for (w, mode, m) in [(c, &e.axial, 0), (s, &e.transverse, 1)] {
            for (j, x) in mode.x[i].iter().enumerate() {
                let n = j + 1;
                let a = radii[i].powi(n as i32 + 2) * x;
                let phi = if m == 1 { cphi } else { 1.0 };
                psi += w * a * legendre(n, m, ct) * phi / r.powi(n as i32 + 1);
            }
        }
    }
    psi
}

/// Gauss–Legendre nodes and weights on [−1, 1] by Newton on Pₙ.
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let p = legendre(n, 0, x);
                let pm = legendre(n - 1, 0, x);
                dp = n as f64 * (x * p - pm) / (x * x - 1.0);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The Maxwell stress μ0 (H H − ½ H² I)·n integrated over a sphere of radius `rs` about
/// centre 2, with H = −∇ψ by a fourth-order central difference: the force on sphere 2, N,
/// as (x, z).
fn maxwell_surface(e: &Exact, h0: f64, angle: f64, rs: f64) -> [f64; 2] {
    let h = 1e-4 * rs;
    let grad = |p: Vec3| -> Vec3 {
        let mut g = [0.0; 3];
        for k in 0..3 {
            let at = |t: f64| {
                let mut q = p;
                q[k] += t;
                potential(e, q, angle)
            };
            g[k] = -(-at(2.0 * h) + 8.0 * at(h) - 8.0 * at(-h) + at(-2.0 * h)) / (12.0 * h) * h0;
        }
        g
    };
    let nodes = gauss_legendre(48);
    let nphi = 64;
    let mut f = [0.0; 3];
    for &(ct, w) in &nodes {
        let st = (1.0 - ct * ct).sqrt();
        for ip in 0..nphi {
            let ph = 2.0 * PI * (ip as f64 + 0.5) / nphi as f64;
            let n = [st * ph.cos(), st * ph.sin(), ct];
            let p = [rs * n[0], rs * n[1], e.d + rs * n[2]];
            let hv = grad(p);
            let hn = hv[0] * n[0] + hv[1] * n[1] + hv[2] * n[2];
            let h2 = hv[0] * hv[0] + hv[1] * hv[1] + hv[2] * hv[2];
            let da = w * 2.0 * PI / nphi as f64 * rs * rs;
            for k in 0..3 {
                f[k] += MU0 * (hv[k] * hn - 0.5 * h2 * n[k]) * da;
            }
        }
    }
    [f[0], f[2]]
}

#[test]
fn coaxial_re_expansion_matches_the_harmonic_it_expands() {
    // r₂^−(n+1) Pₙᵐ(cos θ₂) about centre 2 at +d ẑ, summed about centre 1 at a point with r₁ < d
    let d = 1.0;
    let p: [f64; 3] = [0.21, 0.0, 0.17];
    let r1 = (p[0] * p[0] + p[2] * p[2]).sqrt();
    for m in 0..=1 {
        for n in 1..=4 {
            let q: [f64; 3] = [p[0], 0.0, p[2] - d];
            let r2 = (q[0] * q[0] + q[2] * q[2]).sqrt();
            let direct = legendre(n, m, q[2] / r2) / r2.powi(n as i32 + 1);
            let t = coupling(n, 120, m, 1.0, 1.0);
            let sign = if (n + m).is_multiple_of(2) { 1.0 } else { -1.0 };
            let sum: f64 =
                (1..=120).map(|k| sign * t[(n - 1) * 120 + k - 1] * r1.powi(k as i32) * legendre(k, m, p[2] / r1)).sum();
            // the k = 0 term of m = 0 is the constant (−1)ⁿ/dⁿ⁺¹; it carries no field
            let k0 = if m == 0 { sign / d.powi(n as i32 + 1) } else { 0.0 };
            assert!((direct - sum - k0).abs() < 1e-12 * direct.abs().max(1.0), "n {n} m {m}: {direct} vs {}", sum + k0);
        }
    }
}

#[test]
fn one_multipole_is_the_mutual_dipole_model() {
    let pair = TwoSpheres { chi: PAPER_CHI, a1: 2.5e-6, a2: 2.5e-6 };
    let (d, h0, angle) = (5.6e-6, 2e5, 0.6f64);
    let e = pair.solve_truncated(d, 1).unwrap();
    // mutual point dipoles with the isolated moment 4πa³ χ/(χ+3) H, by fixed point
    let alpha = pair.isolated_polarisability(0);
    let h = [h0 * angle.sin(), 0.0, h0 * angle.cos()];
    let r = [0.0, 0.0, d];
    let mut m = [[alpha * h[0], 0.0, alpha * h[2]]; 2];
    for _ in 0..200 {
        let h1 = dipole_field(m[1], [-r[0], -r[1], -r[2]]);
        let h2 = dipole_field(m[0], r);
        m = [
            [alpha * (h[0] + h1[0]), alpha * (h[1] + h1[1]), alpha * (h[2] + h1[2])],
            [alpha * (h[0] + h2[0]), alpha * (h[1] + h2[1]), alpha * (h[2] + h2[2])],
        ];
    }
    let f = pair_force(m[1], m[0], r);
    let scale = f[0].abs().max(f[2].abs());
    for got in [e.force_coenergy(h0, angle), e.force_maxwell(h0, angle)] {
        assert!((got[0] - f[2]).abs() < 1e-12 * scale, "{got:?} vs {f:?}");
        assert!((got[1] - f[0]).abs() < 1e-12 * scale, "{got:?} vs {f:?}");
    }
    let alpha_pair = (m[0][2] + m[1][2]) / h[2];
    assert!((e.axial.alpha - alpha_pair).abs() < 1e-12 * alpha_pair, "α∥ {} vs {alpha_pair}", e.axial.alpha);
}

#[test]
fn far_apart_the_force_is_the_point_dipoles() {
    let pair = TwoSpheres { chi: PAPER_CHI, a1: 1.0, a2: 1.0 };
    // the mutual field raises each moment by the factor 1/(1 − 2γ₁(a/d)³), the force by
    // 1 + 4γ₁(a/d)³ to leading order; the induced quadrupoles add O((a/d)⁵) to the ratio, so
    // what is left after the leading term falls by 2⁵ when d doubles
    let rest = |d: f64| {
        let e = pair.solve(d, &ExactParams::default()).unwrap();
        let ratio = e.force_coenergy(1.0, 0.0)[0] / e.force_point_dipoles(1.0, 0.0)[0];
        ratio - 1.0 - 4.0 * gamma(1, PAPER_CHI) / d.powi(3)
    };
    let (r20, r40) = (rest(20.0), rest(40.0));
    let rate = (r20 / r40).log2();
    assert!((rate - 5.0).abs() < 0.2, "rest {r20:e} at d = 20a, {r40:e} at 40a: order {rate}");
}

#[test]
fn coenergy_and_maxwell_forces_agree_and_virtual_work_holds() {
    for (chi, a2, gap) in [(PAPER_CHI, 1.0, 0.05), (PAPER_CHI, 1.0, 0.5), (1.0, 0.6, 0.2), (30.0, 1.0, 0.3)] {
        let pair = TwoSpheres { chi, a1: 1.0, a2 };
        let d = 1.0 + a2 + gap;
        let e = pair.solve(d, &ExactParams { tol: 1e-12, max_multipoles: 1200 }).unwrap();
        for angle in [0.0, 0.4, PI / 2.0] {
            let fc = e.force_coenergy(1.0, angle);
            let fm = e.force_maxwell(1.0, angle);
            let scale = fc[0].abs().max(fc[1].abs());
            assert!(
                (fc[0] - fm[0]).abs() < 1e-9 * scale && (fc[1] - fm[1]).abs() < 1e-9 * scale,
                "χ {chi} gap {gap} angle {angle}: {fc:?} vs {fm:?}"
            );
        }
        // dα/dd against a central difference of α (co-energy (μ0/2) H₀² α)
        let step = 1e-4 * gap;
        let p = params_tight();
        let (up, down) = (pair.solve(d + step, &p).unwrap(), pair.solve(d - step, &p).unwrap());
        for (got, hi, lo) in [
            (e.axial.dalpha, up.axial.alpha, down.axial.alpha),
            (e.transverse.dalpha, up.transverse.alpha, down.transverse.alpha),
        ] {
            let fd = (hi - lo) / (2.0 * step);
            assert!((got - fd).abs() < 1e-6 * got.abs(), "χ {chi} gap {gap}: dα/dd {got} vs difference {fd}");
        }
    }
}

fn params_tight() -> ExactParams {
    ExactParams { tol: 1e-13, max_multipoles: 1200 }
}

#[test]
fn the_stress_integrated_on_a_surface_is_the_force() {
    let pair = TwoSpheres { chi: PAPER_CHI, a1: 1.0, a2: 0.8 };
    let gap = 0.6;
    let e = pair.solve(1.8 + gap, &params_tight()).unwrap();
    let angle = 0.5;
    let [fx, fz] = maxwell_surface(&e, 1.0, angle, 0.8 + 0.5 * gap);
    let [fr, ft] = e.force_coenergy(1.0, angle);
    let scale = fr.abs().max(ft.abs());
    assert!((fz - fr).abs() < 1e-7 * scale && (fx - ft).abs() < 1e-7 * scale, "surface ({fx}, {fz}) vs co-energy ({ft}, {fr})");
}

#[test]
fn third_law_with_unequal_radii() {
    let (a1, a2, d, angle) = (1.0, 0.4, 1.5, 0.7);
    let p = params_tight();
    let e = TwoSpheres { chi: PAPER_CHI, a1, a2 }.solve(d, &p).unwrap();
    let swapped = TwoSpheres { chi: PAPER_CHI, a1: a2, a2: a1 }.solve(d, &p).unwrap();
    // the swapped pair's sphere 2 is the first sphere, ê reversed: the field at π − θ
    let f = e.force_maxwell(1.0, angle);
    let g = swapped.force_maxwell(1.0, PI - angle);
    let scale = f[0].abs().max(f[1].abs());
    assert!((f[0] - g[0]).abs() < 1e-10 * scale && (f[1] + g[1]).abs() < 1e-10 * scale, "{f:?} vs {g:?}");
    assert!((e.axial.alpha - swapped.axial.alpha).abs() < 1e-13 * e.axial.alpha);
}

#[test]
fn weak_spheres_differ_from_point_dipoles_to_first_order_in_chi() {
    // at contact the near-field excess is ∝ χ for χ → 0
    let ratio = |chi: f64| {
        let e = TwoSpheres { chi, a1: 1.0, a2: 1.0 }.solve(2.0, &ExactParams::default()).unwrap();
        e.force_coenergy(1.0, 0.0)[0] / e.force_point_dipoles(1.0, 0.0)[0] - 1.0
    };
    let (r1, r2) = (ratio(1e-3), ratio(2e-3));
    assert!(r1 > 0.0 && (r2 / r1 - 2.0).abs() < 0.01, "excess {r1:e} at χ = 1e-3, {r2:e} at 2e-3");
}

#[test]
fn converges_at_contact_for_the_papers_chi() {
    // the converged answer against one with twice the multipoles: the tolerance holds for the
    // forces themselves, not only for the last change
    let pair = TwoSpheres { chi: PAPER_CHI, a1: 1.0, a2: 1.0 };
    let e = pair.solve(2.0, &ExactParams::default()).unwrap();
    assert!(e.change <= 1e-10);
    let fine = pair.solve_truncated(2.0, 2 * e.multipoles).unwrap();
    for angle in [0.0, PI / 2.0] {
        let (f, g) = (e.force_coenergy(1.0, angle)[0], fine.force_coenergy(1.0, angle)[0]);
        assert!((f - g).abs() <= 1e-10 * g.abs(), "angle {angle}: N = {} gives {f}, 2N {g}", e.multipoles);
    }
    // touching spheres attract more strongly than point dipoles and repel less across
    let par = e.force_coenergy(1.0, 0.0)[0] / e.force_point_dipoles(1.0, 0.0)[0];
    let perp = e.force_coenergy(1.0, PI / 2.0)[0] / e.force_point_dipoles(1.0, PI / 2.0)[0];
    assert!(par > 1.0 && perp < 1.0, "K∥ {par}, K⊥ {perp}");
}

#[test]
fn overlap_and_bad_input_are_errors() {
    let pair = TwoSpheres { chi: 1.0, a1: 1.0, a2: 1.0 };
    assert!(matches!(pair.solve(1.9, &ExactParams::default()), Err(ExactError::Overlap { .. })));
    assert!(matches!(TwoSpheres { chi: f64::NAN, ..pair }.solve(3.0, &ExactParams::default()), Err(ExactError::Input(_))));
    let tight = ExactParams { tol: 1e-14, max_multipoles: 10 };
    assert!(matches!(pair.solve(2.0, &tight), Err(ExactError::NotConverged { .. })));
}

#[test]
fn each_sphere_answers_the_field_incident_on_it() {
    // the interface conditions, independently of the re-expansion: project the potential of
    // the applied field and the other sphere's multipoles (summed directly) onto Pₖᵐ on a sphere
    // of radius a about each centre; each coefficient Cₖ must give that sphere's own
    // Aₖ = −γₖ a^(2k+1) Cₖ
    // unequal radii (the full 2N system) and equal ones (folded by the mirror symmetry)
    for a2 in [0.7, 1.0] {
        let pair = TwoSpheres { chi: PAPER_CHI, a1: 1.0, a2 };
        let e = pair.solve(1.0 + a2 + 0.3, &params_tight()).unwrap();
        let nodes = gauss_legendre(64);
        for (i, a, centre) in [(0, 1.0, 0.0), (1, a2, e.d)] {
            for (m, angle, mode) in [(0, 0.0, &e.axial), (1, PI / 2.0, &e.transverse)] {
                for k in 1..=12 {
                    // ∫ Pₖᵐ² dx = 2/(2k+1) (k+m)!/(k−m)!
                    let norm = 2.0 / (2 * k + 1) as f64 * if m == 1 { (k * (k + 1)) as f64 } else { 1.0 };
                    let proj: f64 = nodes
                        .iter()
                        .map(|&(x, w)| {
                            let st = (1.0 - x * x).sqrt();
                            w * legendre(k, m, x) * potential_without(&e, [a * st, 0.0, centre + a * x], angle, Some(i))
                        })
                        .sum();
                    let ck = proj / norm / a.powi(k as i32);
                    let want = -gamma(k, PAPER_CHI) * a.powi(2 * k as i32 + 1) * ck;
                    let got = a.powi(k as i32 + 2) * mode.x[i][k - 1];
                    assert!((got - want).abs() < 1e-11, "sphere {i} m {m} k {k}: A {got:e} vs −γ a^(2k+1) C {want:e}");
                }
            }
        }
    }
}

#[test]
fn the_folded_solve_meets_its_tolerance_against_a_large_truncation() {
    // equal spheres (the growing Cholesky factor) against the dense LU at N = 1500, far beyond
    // convergence: the forces along and across the line and the torque-like part each to 1e-10
    // of themselves, and no worse than the estimate the solve reports
    for (chi, gap) in [(PAPER_CHI, 0.0), (1.0, 0.0), (PAPER_CHI, 0.01), (PAPER_CHI, 0.1)] {
        let pair = TwoSpheres { chi, a1: 1.0, a2: 1.0 };
        let d = 2.0 + gap;
        let e = pair.solve(d, &ExactParams::default()).unwrap();
        let reference = pair.solve_truncated(d, 1500).unwrap();
        assert!(e.change <= 1e-10, "χ {chi} gap {gap}: estimate {:e}", e.change);
        for (what, got, want) in [
            ("F along, field along", e.force_coenergy(1.0, 0.0)[0], reference.force_coenergy(1.0, 0.0)[0]),
            ("F along, field across", e.force_coenergy(1.0, PI / 2.0)[0], reference.force_coenergy(1.0, PI / 2.0)[0]),
            ("F across, field at 45°", e.force_coenergy(1.0, PI / 4.0)[1], reference.force_coenergy(1.0, PI / 4.0)[1]),
            ("Maxwell F along", e.force_maxwell(1.0, 0.0)[0], reference.force_maxwell(1.0, 0.0)[0]),
        ] {
            let rel = (got - want).abs() / want.abs();
            assert!(
                rel <= 1e-10 && rel <= e.change.max(1e-14),
                "χ {chi} gap {gap} {what}: relative error {rel:e}, estimate {:e}, N = {}",
                e.change,
                e.multipoles
            );
        }
    }
}
