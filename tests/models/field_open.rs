//! The open (asymptotic) boundary against the exact infinite-space field of two opposite
//! line currents (gmsh/open_pair.geo), with the box error's fitted order.
//!
//! The pair's exterior field has the odd harmonics only,
//! A = (μ0 I/2π) Σ_{m odd} (2/m)(d/ρ)^m cos mθ. On a circle of radius R, A = 0 reflects
//! harmonic m with the factor −(ρ/R)^{2m}; the n = 1 asymptotic condition absorbs m = 1 and
//! reflects m ≥ 3 with (m − 1)/(m + 1)·(ρ/R)^{2m}. The flux linkage per metre λ/I =
//! 2·mean of A over the + wire (the reflected field is harmonic, so its mean is its value at
//! the wire centre) therefore shifts by exactly
//! Δλ/I = (μ0/π) Σ_{m odd} (2/m) c_m (d/R)^{2m}, c_m = −1 (A = 0) or (m − 1)/(m + 1) (open):
//! the box error falls as R⁻² with A = 0 and as R⁻⁶ with the open boundary. Each solve is
//! held against the same mesh with the exact A on the circle, so the mesh's own error drops
//! out of the box error.

use mrbench::check::fitted_rate;
use mrbench::fem::{Order, Space};
use mrbench::field::{FieldParams, FieldProblem, Formulation, Material, OpenBoundary};
use mrbench::mesh::{ReadOptions, read_msh};
use mrbench::units::MU0;
use std::f64::consts::PI;
use std::path::Path;

const A_WIRE: f64 = 2e-3;
const D: f64 = 5e-3;
const I: f64 = 10.0;

#[derive(Clone, Copy, PartialEq)]
enum Bc {
    Zero,
    Open,
    Exact,
}

/// The exact A of the two line currents (valid outside the wires).
fn a_exact(x: [f64; 2]) -> f64 {
    let rp = (x[0] - D).hypot(x[1]);
    let rm = (x[0] + D).hypot(x[1]);
    -MU0 * I / (2.0 * PI) * (rp / rm).ln()
}

/// λ/I per metre for the box of radius `r` (mm) with boundary `bc`, the force on the + wire
/// per metre (x, N/m, by the weighted stress tensor) and the DOF count.
fn linkage(r: u32, bc: Bc, order: Order) -> (f64, f64, usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("gmsh/open_pair_r{r}.msh"));
    let mesh = read_msh(&path, ReadOptions::default()).unwrap();
    let space = Space::new(&mesh, order).unwrap();
    let tag = |n: &str| mesh.groups.iter().find(|g| g.name.as_deref() == Some(n)).unwrap().tag;
    let (plus, minus, outer) = (tag("wire_plus"), tag("wire_minus"), tag("outer"));
    let ne = space.n_elements();
    let area = |t: i32| (0..ne).filter(|&e| space.physical[e] == t).map(|e| space.area(e)).sum::<f64>();
    let (sp, sm) = (area(plus), area(minus));
    let j: Vec<f64> = (0..ne)
        .map(|e| match space.physical[e] {
            t if t == plus => I / sp,
            t if t == minus => -I / sm,
            _ => 0.0,
        })
        .collect();
    let radius = r as f64 * 1e-3;
    let (fixed, open) = match bc {
        Bc::Zero => (space.group_dofs(&mesh, outer).into_iter().map(|d| (d, 0.0)).collect(), vec![]),
        Bc::Exact => {
            (space.group_dofs(&mesh, outer).into_iter().map(|d| (d, a_exact(space.coords[d as usize]))).collect(), vec![])
        }
        Bc::Open => (vec![], vec![OpenBoundary { edges: space.group_edges(&mesh, outer), radius, harmonic: 1.0 }]),
    };
    let p = FieldProblem::with_open(
        space,
        Formulation::Planar { depth: 1.0 },
        vec![Material::Linear { mu_r: 1.0 }],
        vec![0; ne],
        j.clone(),
        fixed,
        &open,
    )
    .unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    assert!(s.info.converged, "{:?}", s.info);
    let lambda = p.weighted_integral_of_a(&s.a, |e| j[e] / I) / I;
    let f = p.force_on(&s.a, 1.0, |e| p.space.physical[e] == plus).unwrap();
    // linear, with the exterior energy: W = ½ λ I (the Galerkin identity, round-off only;
    // not with non-zero boundary values, which do work on the field)
    let (w, _) = p.energies(&s.a);
    let half = 0.5 * lambda * I * I;
    assert!(bc == Bc::Exact || (w - half).abs() <= 1e3 * f64::EPSILON * (p.dofs() as f64).sqrt() * w, "W {w} vs ½λI {half}");
    (lambda, f.f_x_n, p.dofs())
}

/// Σ_{m odd} w(m)·c_m·(d/R)^{2m} to m = 41, c_m the reflection factor of `bc` (module doc).
fn reflected(r: u32, bc: Bc, w: impl Fn(f64) -> f64) -> f64 {
    let q = D / (r as f64 * 1e-3);
    (1..=41)
        .step_by(2)
        .map(|m| {
            let m = m as f64;
            let c = match bc {
                Bc::Zero => -1.0,
                Bc::Open => (m - 1.0) / (m + 1.0),
                Bc::Exact => 0.0,
            };
            w(m) * c * q.powf(2.0 * m)
        })
        .sum()
}

/// The exact shift of λ/I from the box (module doc).
fn predicted_shift(r: u32, bc: Bc) -> f64 {
    MU0 / PI * reflected(r, bc, |m| 2.0 / m)
}

/// The exact force on the + wire (N/m): the repulsion μ0I²/(2π·2d) of the − wire times
/// 1 + Σ 4 c_m (d/R)^{2m} from the reflected field (its B at the wire centre, which is the
/// wire's mean: B is harmonic there).
fn predicted_force(r: u32, bc: Bc) -> f64 {
    MU0 * I * I / (2.0 * PI * 2.0 * D) * (1.0 + reflected(r, bc, |_| 4.0))
}

#[test]
fn open_boundary_removes_the_box_error_of_a_small_air_disc() {
    let exact = MU0 / PI * (0.25 + (2.0 * D / A_WIRE).ln());
    let (mut rs, mut e_open, mut e_zero) = (Vec::new(), Vec::new(), Vec::new());
    for r in [10, 15, 20] {
        let (l_exact_bc, f_exact_bc, n) = linkage(r, Bc::Exact, Order::P1);
        let (l_open, f_open, _) = linkage(r, Bc::Open, Order::P1);
        let (l_zero, f_zero, _) = linkage(r, Bc::Zero, Order::P1);
        // the force between the wires by the weighted stress tensor on the one-element air
        // ring around the + wire: its P1 error is of the size of the energy error, O((h/a)²)
        // (h = a/8; observed ≤ 0.1 (h/a)²), on top of the exact box effect
        let tol_f = (1.0f64 / 8.0).powi(2);
        for (bc, f) in [(Bc::Exact, f_exact_bc), (Bc::Open, f_open), (Bc::Zero, f_zero)] {
            let want = predicted_force(r, bc);
            let f0 = predicted_force(r, Bc::Exact);
            assert!((f - want).abs() <= tol_f * f0, "R = {r} mm: force {f:e} N/m, predicted {want:e}");
        }
        eprintln!(
            "R = {r} mm: force/(μ0I²/2πD): exact BC {:.5}, open {:.5} (predicted {:.5}), A = 0 {:.5} (predicted {:.5})",
            f_exact_bc / predicted_force(r, Bc::Exact),
            f_open / predicted_force(r, Bc::Exact),
            predicted_force(r, Bc::Open) / predicted_force(r, Bc::Exact),
            f_zero / predicted_force(r, Bc::Exact),
            predicted_force(r, Bc::Zero) / predicted_force(r, Bc::Exact),
        );
        // the mesh's own error (P1 flux linkage, O(h²), h = a/8 on the wires), reported
        let mesh_err = (l_exact_bc - exact).abs() / exact;
        // the box error, measured on one mesh, against its exact value: what is left is the
        // P1 error of the smooth reflected field itself (O(h²) relative, h/R ≤ 0.1 on the
        // circle), well inside 2 %
        // the box shift, measured on one mesh, against its exact value. A = 0: what is left
        // is the P1 error of the smooth reflected field's flux linkage, O((h/R)²) of it
        // (h = 0.5 mm on the circle; observed 1e-5…1e-7). Open: the discrete condition on the
        // polygon absorbs the dipole (m = 1) only up to O((h/R)²) of what A = 0 reflects
        // (observed 0.2 (h/R)²), on top of the exact m ≥ 3 reflection
        let h_r = (0.5e-3 / (r as f64 * 1e-3)).powi(2);
        let (got_z, want_z) = (l_zero - l_exact_bc, predicted_shift(r, Bc::Zero));
        assert!((got_z - want_z).abs() <= h_r * want_z.abs(), "R = {r} mm: A = 0 box shift {got_z:e}, predicted {want_z:e}");
        let (got_o, want_o) = (l_open - l_exact_bc, predicted_shift(r, Bc::Open));
        assert!(
            (got_o - want_o).abs() <= h_r * want_z.abs(),
            "R = {r} mm: open box shift {got_o:e}, predicted {want_o:e} (A = 0: {want_z:e})"
        );
        rs.push(r as f64);
        e_open.push((l_open - l_exact_bc).abs() / exact);
        e_zero.push((l_zero - l_exact_bc).abs() / exact);
        eprintln!(
            "R = {r} mm ({n} DOFs): box error open {:.3e}, A = 0 {:.3e}; total error open {:.3e}, A = 0 {:.3e}; mesh {:.3e}",
            e_open.last().unwrap(),
            e_zero.last().unwrap(),
            (l_open - exact).abs() / exact,
            (l_zero - exact).abs() / exact,
            mesh_err
        );
    }
    // the box error's order: R⁻⁶ open (first reflected harmonic m = 3) with the discrete
    // dipole remainder above (≤ 20 % of it here, O(h²R⁻⁴)) flattening the fit by < 0.3;
    // R⁻² with A = 0 (m = 1; m = 3 steepens it by < 0.1)
    let (ro, rz) = (-fitted_rate(&rs, &e_open), -fitted_rate(&rs, &e_zero));
    eprintln!("fitted box-error order: open {ro:.2}, A = 0 {rz:.2}");
    assert!((ro - 6.0).abs() < 0.3, "open boundary box-error order {ro}, errors {e_open:?}");
    assert!((rz - 2.0).abs() < 0.3, "A = 0 box-error order {rz}, errors {e_zero:?}");
    // on the smallest box (R = 2d, the wires 1 mm from the circle) the open boundary's
    // error is (1/3)(1/2)⁶ against 2(1/2)² of A = 0 (leading terms): 96× smaller
    assert!(e_zero[0] > 50.0 * e_open[0], "open {} vs A = 0 {}", e_open[0], e_zero[0]);
    // P2 (straight edges, 3-point edge rule): the same shift, with the P2 discrete remainder
    let (l_exact_bc, _, _) = linkage(10, Bc::Exact, Order::P2);
    let (l_open, _, _) = linkage(10, Bc::Open, Order::P2);
    let (got, want) = (l_open - l_exact_bc, predicted_shift(10, Bc::Open));
    let h_r = (0.5f64 / 10.0).powi(2);
    assert!((got - want).abs() <= h_r * predicted_shift(10, Bc::Zero).abs(), "P2: open box shift {got:e}, predicted {want:e}");
    eprintln!("P2, R = 10 mm: open box shift {got:e}, predicted {want:e}");
}

fn scene_text(radius: f64, extra: &str) -> String {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("gmsh/open_pair_r10.msh");
    format!(
        "mesh = \"{}\"\nformulation = \"planar\"\ndepth = 1.0\n[materials.air]\nmu_r = 1.0\n\
         [[regions]]\ngroup = \"air\"\nmaterial = \"air\"\n\
         [[regions]]\ngroup = \"wire_plus\"\nmaterial = \"air\"\nturns = 1\ncurrent_A = 10.0\n\
         [[regions]]\ngroup = \"wire_minus\"\nmaterial = \"air\"\nturns = 1\ncurrent_A = -10.0\n\
         [[boundaries]]\ngroup = \"outer\"\nopen = {{ radius = {radius}{extra} }}\n\
         [[forces]]\nname = \"plus\"\ngroup = \"wire_plus\"\n",
        mesh.display()
    )
}

#[test]
fn the_scene_open_boundary_matches_the_direct_problem_and_bad_ones_are_named() {
    use mrbench::field::scene::Scene;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pair.toml");
    std::fs::write(&path, scene_text(0.01, "")).unwrap();
    let scene = Scene::read(&path).unwrap();
    let p = scene.problem().unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    let (direct, f_direct, _) = linkage(10, Bc::Open, Order::P1);
    let lambda = scene.flux_linkage(&p, &s.a) / I;
    assert!((lambda - direct).abs() <= 1e-9 * direct, "scene {lambda} vs direct {direct}");
    let f = scene.forces(&p, &s.a, 1.0).unwrap();
    assert!(f[0].0 == "plus" && (f[0].1.f_x_n - f_direct).abs() <= 1e-9 * f_direct, "{f:?}");
    // a region whose layer carries current (the air around the wires) is an error naming
    // the force, not a wrong number: the stress tensor is not divergence-free there
    let text = scene_text(0.01, "");
    let (head, _) = text.rsplit_once("group = \"wire_plus\"").unwrap();
    std::fs::write(&path, format!("{head}group = \"air\"\n")).unwrap();
    let scene = Scene::read(&path).unwrap();
    let p = scene.problem().unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    let e = scene.forces(&p, &s.a, 1.0).unwrap_err().to_string();
    assert!(e.contains("plus") && e.contains("carries current"), "{e}");
    // a circle that is not the mesh's, and an unknown key, are errors naming the file and key
    std::fs::write(&path, scene_text(0.011, "")).unwrap();
    let e = Scene::read(&path).unwrap_err().to_string();
    assert!(e.contains("pair.toml") && e.contains("off the circle"), "{e}");
    std::fs::write(&path, scene_text(0.01, ", radios = 2.0")).unwrap();
    let e = Scene::read(&path).unwrap_err().to_string();
    assert!(e.contains("pair.toml") && e.contains("radios"), "{e}");
}

/// A scene of air only on `mesh` with `uniform_field_t = b` on its group "outer".
fn uniform_scene(dir: &Path, mesh: &str, formulation: &str, regions: &[&str], b: [f64; 2]) -> std::path::PathBuf {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join(mesh);
    let depth = if formulation == "planar" { "depth = 1.0\n" } else { "" };
    let mut text =
        format!("mesh = \"{}\"\nformulation = \"{formulation}\"\n{depth}[materials.air]\nmu_r = 1.0\n", mesh.display());
    for r in regions {
        text += &format!("[[regions]]\ngroup = \"{r}\"\nmaterial = \"air\"\n");
    }
    text += &format!("[[boundaries]]\ngroup = \"outer\"\nuniform_field_t = [{:e}, {:e}]\n", b[0], b[1]);
    let path = dir.join(format!("uniform_{formulation}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn uniform_field_boundaries_give_the_uniform_field_exactly_in_air() {
    use mrbench::field::scene::Scene;
    let dir = tempfile::tempdir().unwrap();
    // planar A_z = B_x y − B_y x and axisymmetric A_φ = B_z r/2 are linear: P1 holds them
    // exactly, so B is the applied field to round-off (ε·√n·1e3)
    for (mesh, formulation, regions, b) in [
        ("gmsh/cylinder.msh", "planar", &["disc", "air"][..], [0.1, -0.05]),
        ("gmsh/sphere_axi.msh", "axisymmetric", &["sphere", "air"][..], [0.0, 0.1]),
    ] {
        let scene = Scene::read(&uniform_scene(dir.path(), mesh, formulation, regions, b)).unwrap();
        let p = scene.problem().unwrap();
        let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
        let worst = p.element_b(&s.a).iter().map(|x| (x[0] - b[0]).hypot(x[1] - b[1])).fold(0.0, f64::max);
        let tol = 1e3 * f64::EPSILON * (p.dofs() as f64).sqrt() * b[0].hypot(b[1]);
        assert!(worst <= tol, "{formulation}: max |B − B0| {worst:e} T (tolerance {tol:e})");
    }
    // an axisymmetric uniform field has no radial part: named as an error
    let e = Scene::read(&uniform_scene(dir.path(), "gmsh/sphere_axi.msh", "axisymmetric", &["sphere", "air"], [0.1, 0.1]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("uniform_field_t") && e.contains("axial"), "{e}");
}

/// The shell of gmsh/shell_axi.geo: A_φ = f(ρ) sin θ, f = (μ0 J0/3)[ρ (a2 − max(ρ, a1))₊ +
/// (min(ρ, a2)⁴ − a1⁴)₊/(4ρ²)] (the superposition of thin shells, each uniform inside and a
/// dipole outside).
fn shell_a(x: [f64; 2]) -> f64 {
    let (a1, a2, j0) = (4e-3, 6e-3, 1e6);
    let rho = x[0].hypot(x[1]);
    if rho == 0.0 {
        return 0.0;
    }
    let inner = rho * (a2 - rho.max(a1)).max(0.0);
    let outer = (rho.min(a2).powi(4) - a1.powi(4)).max(0.0) / (4.0 * rho * rho);
    MU0 * j0 / 3.0 * (inner + outer) * x[0] / rho
}

/// ∫ J A dV / J0 (m³·T·m) for the shell with boundary `bc` on the 8 mm box.
fn shell_functional(bc: Bc) -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("gmsh/shell_axi.msh");
    let mesh = read_msh(&path, ReadOptions::default()).unwrap();
    let space = Space::new(&mesh, Order::P1).unwrap();
    let outer = mesh.groups.iter().find(|g| g.name.as_deref() == Some("outer")).unwrap().tag;
    let ne = space.n_elements();
    let (fixed, open) = match bc {
        Bc::Zero => (space.group_dofs(&mesh, outer).into_iter().map(|d| (d, 0.0)).collect(), vec![]),
        Bc::Exact => {
            (space.group_dofs(&mesh, outer).into_iter().map(|d| (d, shell_a(space.coords[d as usize]))).collect(), vec![])
        }
        Bc::Open => (vec![], vec![OpenBoundary { edges: space.group_edges(&mesh, outer), radius: 8e-3, harmonic: 1.0 }]),
    };
    let j = |x: [f64; 2]| {
        let rho = x[0].hypot(x[1]);
        if rho > 4e-3 && rho < 6e-3 { 1e6 * x[0] / rho } else { 0.0 }
    };
    let p = FieldProblem::with_open(
        space,
        Formulation::Axisymmetric,
        vec![Material::Linear { mu_r: 1.0 }],
        vec![0; ne],
        vec![0.0; ne],
        fixed,
        &open,
    )
    .unwrap()
    .with_source(j);
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    let (pts, wts) = p.quadrature();
    let (nq, phi) = (p.points_per_element(), p.basis_values());
    let mut total = 0.0;
    for e in 0..ne {
        let d = p.space.element_dofs(e);
        for k in 0..nq {
            let q = e * nq + k;
            let a: f64 = (0..3).map(|i| s.a[d[i] as usize] * phi[q * 3 + i]).sum();
            total += wts[q] * j(pts[q]) / 1e6 * a;
        }
    }
    total
}

#[test]
fn axisymmetric_open_boundary_is_exact_for_a_dipole_field() {
    let (exact_bc, open, zero) = (shell_functional(Bc::Exact), shell_functional(Bc::Open), shell_functional(Bc::Zero));
    // A = 0 on the sphere R reflects the dipole as a uniform field; the n = 1 condition
    // absorbs it exactly in the continuum, so all that is left on the mesh is the discrete
    // condition's O((h/R)²) of the A = 0 reflection (h = 0.25 mm, R = 8 mm; the planar
    // test observes 0.2 (h/R)²)
    let h_r = (0.25f64 / 8.0).powi(2);
    eprintln!(
        "shell: ∫JA/J0 exact BC {exact_bc:.6e}, open {open:.6e} (shift {:.2e}), A = 0 {zero:.6e} (shift {:.2e})",
        (open - exact_bc) / exact_bc,
        (zero - exact_bc) / exact_bc
    );
    assert!((zero - exact_bc).abs() > 0.05 * exact_bc, "A = 0 must show the box here: {zero} vs {exact_bc}");
    assert!((open - exact_bc).abs() <= h_r * (zero - exact_bc).abs(), "open {open} vs exact BC {exact_bc}, A = 0 {zero}");
}

#[test]
fn the_annular_valve_scene_solves_with_the_gap_field_below_its_ideal_circuit() {
    use mrbench::field::scene::Scene;
    use mrbench::mesh::PointLocator;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = Scene::read(&root.join("reference/scenes/annular_valve.toml")).unwrap();
    let p = scene.problem().unwrap();
    let s = p.solve(1.0, &FieldParams::default(), None).unwrap();
    assert!(s.info.converged, "{:?}", s.info);
    let tri = scene.mesh.triangles().unwrap();
    let loc = PointLocator::new(&scene.mesh, tri);
    // radial flux across the 1 mm gap at the upper flange: with ideal steel the coil's N I
    // drops over the two flange gaps of MR fluid (μr = 5) only, B ≤ μ0 μr N I / 2g (steel's
    // own reluctance and the leakage between the flanges only lower it)
    let ideal = MU0 * 5.0 * 200.0 / (2.0 * 1e-3);
    let b = p.field_at(&scene.mesh, &loc, &s.a, [20.5e-3, 9e-3]).unwrap();
    assert!(b.b_x_t.abs() < ideal && b.b_x_t.abs() > b.b_y_t.abs() * 10.0, "B {b:?}, ideal {ideal}");
    let (w, _) = p.energies(&s.a);
    assert!(w > 0.0);
}
