//! Field solver against exact solutions, with fitted convergence rates.

use mrbench::check::fitted_rate;
use mrbench::fem::{Order, Space};
use mrbench::field::{BhCurve, FieldError, FieldParams, FieldProblem, Formulation, Material, Method};
use mrbench::mesh::Mesh;
use mrbench::units::MU0;
use std::f64::consts::PI;

const L: f64 = 0.1;
const A0: f64 = 1e-3;
const PICARD_J: f64 = 5e4;
const PICARD_OMEGA: f64 = 0.5;

fn exact(p: [f64; 2]) -> (f64, [f64; 2]) {
    let k = PI / L;
    let (sx, sy, cx, cy) = ((k * p[0]).sin(), (k * p[1]).sin(), (k * p[0]).cos(), (k * p[1]).cos());
    (A0 * sx * sy, [A0 * k * sx * cy, -A0 * k * cx * sy])
}

fn square_problem(n: usize, order: Order, materials: Vec<Material>) -> FieldProblem {
    let mesh = Mesh::structured_rectangle(L, L, n, n);
    let space = Space::new(&mesh, order).unwrap();
    let fixed = space.boundary_dofs().iter().map(|&d| (d, 0.0)).collect();
    let ne = space.n_elements();
    FieldProblem::new(space, Formulation::Planar { depth: 1.0 }, materials, vec![0; ne], vec![0.0; ne], fixed).unwrap()
}

fn rates(order: Order, ns: &[usize]) -> (f64, f64, f64, f64) {
    let nu = 1.0 / MU0;
    let (mut h, mut ea, mut eb) = (Vec::new(), Vec::new(), Vec::new());
    for &n in ns {
        let p = square_problem(n, order, vec![Material::Linear { mu_r: 1.0 }])
            .with_source(|x| nu * 2.0 * (PI / L).powi(2) * exact(x).0);
        let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
        assert!(s.info.converged && s.info.iterations <= 2, "{:?}", s.info);
        let (a, b) = p.l2_errors(&s.a, exact);
        h.push(L / n as f64);
        ea.push(a);
        eb.push(b);
    }
    (fitted_rate(&h, &ea), fitted_rate(&h, &eb), *ea.last().unwrap(), *eb.last().unwrap())
}

#[test]
fn manufactured_planar_p1_converges_at_h2_and_h() {
    let (ra, rb, ea, _) = rates(Order::P1, &[8, 16, 32, 64]);
    // asymptotic rates 2 and 1; the fit over four meshes sits within 0.1 of them
    assert!((ra - 2.0).abs() < 0.1, "A rate {ra}");
    assert!((rb - 1.0).abs() < 0.1, "B rate {rb}");
    // absolute: interpolation-error size C h² |A|_{H2}, C ≈ 1/8 … 1 on this mesh
    assert!(ea < (L / 64.0).powi(2) * A0 * (PI / L).powi(2) * L, "A error {ea}");
}

#[test]
fn manufactured_planar_p2_converges_at_h3_and_h2() {
    let (ra, rb, _, _) = rates(Order::P2, &[4, 8, 16, 32]);
    assert!((ra - 3.0).abs() < 0.15, "A rate {ra}");
    assert!((rb - 2.0).abs() < 0.1, "B rate {rb}");
}

/// A Fröhlich–Kennelly curve B = μ0 H + Js·H/(H + Hk), sampled at 40 rows.
fn frohlich_rows() -> Vec<(f64, f64)> {
    (1..=40)
        .map(|k| {
            let h = 10f64.powf(1.0 + 4.5 * k as f64 / 40.0);
            (h, MU0 * h + 1.9 * h / (h + 300.0))
        })
        .collect()
}

fn iron_square(amplitude: f64) -> FieldProblem {
    let iron = Material::Nonlinear(BhCurve::new(&frohlich_rows(), 1.0).unwrap());
    square_problem(24, Order::P1, vec![iron]).with_source(move |x| amplitude * exact(x).0 / A0)
}

fn max_b(p: &FieldProblem, a: &[f64]) -> f64 {
    p.element_b(a).iter().map(|b| b[0].hypot(b[1])).fold(0.0, f64::max)
}

#[test]
fn newton_converges_quadratically_at_the_knee_where_picard_cycles() {
    // J amplitude 5e5 A/m² drives the iron to about 1.9 T (the knee of the curve)
    let p = iron_square(5e5);
    let newton = p.solve(1.0, &FieldParams::default(), None).unwrap();
    assert!(newton.info.converged, "{:?}", newton.info);
    let b = max_b(&p, &newton.a);
    assert!(b > 1.5 && b < 2.5, "max B {b}");
    // quadratic tail: from 1e-3 to the 1e-10 tolerance in at most four steps (ν' is
    // piecewise constant, so the tail is quadratic up to the kinks)
    let r = &newton.info.residuals;
    let k = r.iter().position(|&v| v < 1e-3).unwrap();
    assert!(r.len() - 1 - k <= 4, "Newton tail {r:?}");
    // Picard, plain and under-relaxed, cycles here: reported with its residuals, early
    for omega in [1.0, 0.5] {
        let params = FieldParams { method: Method::Picard, max_iterations: 5000, relaxation: omega, ..Default::default() };
        match p.solve(1.0, &params, None) {
            Err(FieldError::NotConverged { info, .. }) => assert!(info.iterations < 200 && info.residuals.len() > 25, "{info:?}"),
            other => panic!("Picard ω = {omega} at the knee: {other:?}"),
        }
    }
}

#[test]
fn picard_and_newton_agree_below_the_knee() {
    let p = iron_square(PICARD_J);
    let newton = p.solve(1.0, &FieldParams::default(), None).unwrap();
    let params = FieldParams { method: Method::Picard, max_iterations: 5000, relaxation: PICARD_OMEGA, ..Default::default() };
    let picard = p.solve(1.0, &params, None).unwrap();
    assert!(picard.info.iterations > 2 * newton.info.iterations, "{} vs {}", picard.info.iterations, newton.info.iterations);
    let d = picard.a.iter().zip(&newton.a).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let m = newton.a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // both stop at ‖R‖ ≤ 1e-10‖F‖; for a smooth source the error in A is that times
    // ‖K⁻¹‖‖F‖/‖A‖ = O(1…10), not the full condition number (the error sits in the low modes)
    assert!(d <= 1e-9 * m, "Picard and Newton differ by {d} of {m}");
}

#[test]
fn deep_saturation_newton_converges_where_picard_fails_with_its_residuals() {
    let p = iron_square(5e7);
    let newton = p.solve(1.0, &FieldParams::default(), None).unwrap();
    // beyond the last table row (H = 3.2e5 A/m, B ≈ 2.3 T): on the μ0-slope extension
    assert!(newton.info.converged && max_b(&p, &newton.a) > 2.5, "{:?} {}", newton.info, max_b(&p, &newton.a));
    let relaxed = FieldParams { method: Method::Picard, max_iterations: 200, relaxation: 0.5, ..Default::default() };
    match p.solve(1.0, &relaxed, None) {
        Err(FieldError::NotConverged { info, .. }) | Err(FieldError::Diverged { info }) => {
            assert!(!info.converged && info.residuals.len() > 1);
            assert!(info.residuals.last().unwrap() > &1e-10);
        }
        Ok(s) => {
            panic!("Picard converged in deep saturation in {} iterations — the test no longer shows its limit", s.info.iterations)
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn linear_energy_equals_half_j_dot_a() {
    let p = square_problem(16, Order::P2, vec![Material::Linear { mu_r: 3.0 }]);
    let ne = p.space.n_elements();
    let centre: Vec<f64> = (0..ne)
        .map(|e| {
            let c = p.space.maps[e].point([1.0 / 3.0, 1.0 / 3.0]);
            if (c[0] - 0.5 * L).abs() < 0.2 * L && (c[1] - 0.5 * L).abs() < 0.2 * L { 1e6 } else { 0.0 }
        })
        .collect();
    let p = FieldProblem::new(
        p.space.clone(),
        p.formulation,
        p.materials.clone(),
        vec![0; ne],
        centre,
        p.space.boundary_dofs().iter().map(|&d| (d, 0.0)).collect(),
    )
    .unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    let (w, co) = p.energies(&s.a);
    let half_ja = p.source_energy(&s.a, 1.0);
    // Galerkin: ½AᵀKA = ½FᵀA exactly, up to the solve's round-off
    assert!((w - half_ja).abs() <= 1e-10 * w, "W {w} vs ½∫J·A {half_ja}");
    assert!((w - co).abs() <= 1e-12 * w, "linear: W = W'");
    assert!(w > 0.0);
}

/// A long solenoid in the axisymmetric formulation: a current sheet a ≤ r ≤ a + t over the
/// whole height, natural (H_t = 0) boundaries at z = 0, z = L and r = R (the field of an
/// infinite solenoid), A = 0 on the axis. Inside, B_z = μ0 n I = μ0 J t exactly, B_r = 0.
fn solenoid_bz(n: usize, order: Order) -> (f64, f64) {
    let (a, t, r_out, len) = (0.01, 0.002, 0.02, 0.01);
    let j = 1e6;
    let mesh = Mesh::structured_rectangle(r_out, len, 2 * n, n);
    let space = Space::new(&mesh, order).unwrap();
    let ne = space.n_elements();
    let jd: Vec<f64> = (0..ne)
        .map(|e| {
            let c = space.maps[e].point([1.0 / 3.0, 1.0 / 3.0]);
            if c[0] > a && c[0] < a + t { j } else { 0.0 }
        })
        .collect();
    let p = FieldProblem::new(space, Formulation::Axisymmetric, vec![Material::Linear { mu_r: 1.0 }], vec![0; ne], jd, vec![])
        .unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    // the worst B error inside the bore (r < a), relative to μ0 J t
    let exact = MU0 * j * t;
    let mut worst: f64 = 0.0;
    let mut br: f64 = 0.0;
    for e in 0..ne {
        let c = p.space.maps[e].point([1.0 / 3.0, 1.0 / 3.0]);
        if c[0] < 0.9 * a {
            let b = p.b_at_reference(&s.a, e, [1.0 / 3.0, 1.0 / 3.0]);
            worst = worst.max((b[1] - exact).abs() / exact);
            br = br.max(b[0].abs() / exact);
        }
    }
    (worst, br)
}

#[test]
fn axisymmetric_long_solenoid_has_mu0_n_i_inside() {
    // the sheet's edges fall on element edges (h = R/(2n) divides a and t for these n)
    let mut errs = Vec::new();
    let mut brs = Vec::new();
    for n in [10, 20, 40] {
        let (e, br) = solenoid_bz(n, Order::P1);
        errs.push(e);
        brs.push(br);
    }
    // P1 B at the centroids of a uniform mesh superconverges (h², not h): the three-mesh
    // fits sit at 1.8–1.9; B_r, zero for the exact field, converges with it
    let (rz, rr) = (fitted_rate(&[1.0, 0.5, 0.25], &errs), fitted_rate(&[1.0, 0.5, 0.25], &brs));
    assert!(rz > 1.6 && rz < 2.3, "B_z rate {rz}, errors {errs:?}");
    assert!(rr > 1.6 && rr < 2.3, "B_r rate {rr}, values {brs:?}");
    assert!(errs[2] < 1e-3, "{errs:?}");
    let (e2, br2) = solenoid_bz(20, Order::P2);
    // P2 reproduces A = μ0 J t r/2 (linear) in the bore; what is left comes from the sheet
    // and the outer region (1/r), far below P1 at the same mesh
    assert!(e2 < 1e-5 && br2 < 1e-5, "P2 {e2} {br2}");
}

#[test]
fn a_kinked_bh_table_and_a_very_coarse_mesh_still_converge() {
    // μr ≈ 2000 up to 1.5 T, then abruptly μr ≈ 20: dν/dB² jumps at the kink
    let mut rows = vec![(0.0, 0.0)];
    for k in 1..=15 {
        let b = 0.1 * k as f64;
        rows.push((b / (MU0 * 2000.0), b));
    }
    let (h15, b15) = *rows.last().unwrap();
    for k in 1..=10 {
        let b = b15 + 0.1 * k as f64;
        rows.push((h15 + (b - b15) / (MU0 * 20.0), b));
    }
    let iron = Material::Nonlinear(BhCurve::new(&rows, 1.0).unwrap());
    for n in [2, 24] {
        let p = square_problem(n, Order::P1, vec![iron.clone()]).with_source(|x| 2e5 * exact(x).0 / A0);
        let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
        assert!(s.info.converged, "n = {n}: {:?}", s.info);
        if n == 24 {
            assert!(max_b(&p, &s.a) > 1.5, "the source must drive the iron past the kink: {}", max_b(&p, &s.a));
        }
    }
}

/// The permanent-magnet disc (reference/scenes/magnet_disc.toml): the field reverses with the
/// magnetisation and scales with H_c, the discrete Ampère law holds around the magnet (no
/// current: ∮ H·dl = 0, H = ν B − H_c inside), and a magnet the scene cannot state is an error
/// naming the file and the key.
#[test]
fn a_magnet_disc_reverses_scales_and_bad_magnets_are_named() {
    use mrbench::field::scene::Scene;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("reference/scenes/magnet_disc.toml")).unwrap();
    let text = text.replace("../../gmsh/cylinder.msh", &root.join("gmsh/cylinder.msh").display().to_string());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("magnet.toml");
    let centre = |t: &str| {
        std::fs::write(&path, t).unwrap();
        let sc = Scene::read(&path).unwrap();
        let p = sc.problem().unwrap();
        let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
        let b = p.element_b(&s.a);
        let e = (0..b.len()).find(|&e| p.coercivity(e) != [0.0; 2]).unwrap();
        // Ampère around the magnet (the disc's nodes): no current, so the circulation is the
        // solve's residual, far below H_c × the disc's circumference (depth 1 cm)
        let (circ, enclosed) = p.weak_circulation(&s.a, 1.0, |x| x[0].hypot(x[1]) < 5e-3 * 0.999);
        assert_eq!(enclosed, 0.0);
        assert!(circ.abs() <= 1e-9 * 883310.0 * 2.0 * std::f64::consts::PI * 5e-3 * 0.01, "∮H·dl = {circ:e} A·m");
        b[e]
    };
    let b0 = centre(&text);
    let b_rev = centre(&text.replace("magnetization_deg = 30.0", "magnetization_deg = 210.0"));
    let b_half = centre(&text.replace("coercivity_A_per_m = 883310.0", "coercivity_A_per_m = 441655.0"));
    let mag = b0[0].hypot(b0[1]);
    assert!(mag > 0.5, "{b0:?}");
    for k in 0..2 {
        assert!((b_rev[k] + b0[k]).abs() <= 1e-9 * mag, "reversed: {b_rev:?} against {b0:?}");
        assert!((2.0 * b_half[k] - b0[k]).abs() <= 1e-9 * mag, "half H_c: {b_half:?} against {b0:?}");
    }
    for (bad, key) in [
        ("magnetization_deg = 30.0\n", "magnetization_deg"),
        ("coercivity_A_per_m = 883310.0", "coercivity_A_per_m must be"),
        ("mu_r = 1.045", "linear recoil law"),
    ] {
        let t = match key {
            "magnetization_deg" => text.replace(bad, ""),
            "coercivity_A_per_m must be" => text.replace(bad, "coercivity_A_per_m = -1.0"),
            _ => text.replace(bad, "bh_curve = \"steel.csv\""),
        };
        if key == "linear recoil law" {
            std::fs::copy(root.join("reference/materials/m19_steel_femm.csv"), dir.path().join("steel.csv")).unwrap();
        }
        std::fs::write(&path, t).unwrap();
        let e = Scene::read(&path).unwrap_err().to_string();
        assert!(e.contains("magnet.toml") && e.contains("ndfeb") && e.contains(key), "{key}: {e}");
    }
}
