//! The duct solvers against exact results: the Newtonian series with fitted convergence
//! rates, Bingham arrest at the Mosolov–Miasnikov gradient, the wide-duct limit, the
//! regularised models' error against ALG2, and the interior-point method against ALG2 at tight
//! tolerance and near arrest.

use mrbench::check::fitted_rate;
use mrbench::fem::Order;
use mrbench::flow::duct::*;
use mrbench::flow::rheology::Papanastasiou;
use mrbench::flow::slit::{Slit, YieldProfile};
use mrbench::mesh::{Mesh, ReadOptions, read_msh};
use std::path::Path;

const MU: f64 = 0.1;
const W: f64 = 3e-3;
const H: f64 = 1e-3;

fn newtonian_error(order: Order, n: usize) -> (f64, f64) {
    let mesh = Mesh::structured_rectangle(W, H, 3 * n, n);
    let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, |_, _| 0.0).unwrap();
    let q = d.flow_rate_of(&d.newtonian(1e7, MU).unwrap());
    let exact = rectangle_newtonian_flow_rate(W, H, 1e7, MU);
    (H / n as f64, (q - exact).abs() / exact)
}

#[test]
fn newtonian_flow_rate_converges_at_the_expected_rates() {
    let (h1, e1): (Vec<f64>, Vec<f64>) = [4, 8, 16, 32].iter().map(|&n| newtonian_error(Order::P1, n)).unzip();
    let (h2, e2): (Vec<f64>, Vec<f64>) = [4, 8, 16].iter().map(|&n| newtonian_error(Order::P2, n)).unzip();
    let (r1, r2) = (fitted_rate(&h1, &e1), fitted_rate(&h2, &e2));
    // Q is a linear functional: P1 converges as h², P2 as h⁴ less the r² log r corner terms
    assert!((1.9..2.1).contains(&r1), "P1 rate {r1}: {e1:?}");
    assert!((3.4..4.2).contains(&r2), "P2 rate {r2}: {e2:?}");
    assert!(e2[1] < 1e-4, "P2 at 705 DOFs: {}", e2[1]);
}

#[test]
fn bingham_flow_stops_at_the_mosolov_miasnikov_gradient() {
    let mesh = read_msh(&Path::new(env!("CARGO_MANIFEST_DIR")).join("gmsh/duct_square.msh"), ReadOptions::default()).unwrap();
    let a = 1e-3;
    let tau_c = 1.0; // Pa; G_c from the exact Cheeger constant
    let gc = rectangle_arrest_gradient(a, a, tau_c);
    assert!((tau_c / (gc * a) - 1.0 / (2.0 + std::f64::consts::PI.sqrt())).abs() < 1e-15);
    let qn = rectangle_newtonian_flow_rate(a, a, gc, MU);
    let params = Alg2Params { tolerance: 1e-7, ..Default::default() };
    let q = |f: f64| {
        let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: MU }, move |_, _| f * tau_c).unwrap();
        d.solve_alg2(gc, &params, None).unwrap()
    };
    let above = q(1.05);
    // arrested: Q is zero to the solver tolerance (relative to the Newtonian flow)
    assert!(above.flow_rate <= 10.0 * params.tolerance * qn, "Q/QN = {}", above.flow_rate / qn);
    let below = q(0.95);
    assert!(below.flow_rate >= 1e-3 * qn, "Q/QN = {}", below.flow_rate / qn);
    assert!(below.unyielded_fraction > 0.5 && below.unyielded_fraction < 1.0);
}

#[test]
fn wide_duct_tends_to_the_slit_with_a_side_wall_correction_linear_in_aspect() {
    // Newtonian: Q_duct/Q_slit = 1 − (192/π⁵) ζ_odd(5) a/b + O(e^{−πb/a}) = 1 − 0.6302 a/b
    let c_exact = 192.0 / std::f64::consts::PI.powi(5) * (1..200).step_by(2).map(|n| 1.0 / (n as f64).powi(5)).sum::<f64>();
    let g = 1e7;
    let tau = 0.2 * g * H;
    let mut coeff = Vec::new();
    for aspect in [20.0, 40.0] {
        let b = aspect * H;
        let mesh = Mesh::structured_rectangle(b, H, (aspect as usize) * 8, 8);
        let slit = Slit { gap: H, width: b, length: 1.0, viscosity: MU };
        let dn = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, |_, _| 0.0).unwrap();
        let qn = dn.flow_rate_of(&dn.newtonian(g, MU).unwrap());
        let cn = (1.0 - qn / slit.flow_rate(&YieldProfile::constant(0.0), g)) * aspect;
        assert!((cn - c_exact).abs() < 1e-3, "Newtonian side-wall coefficient {cn} vs {c_exact}");
        let db = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).unwrap();
        let qb = db.solve_alg2(g, &Alg2Params { tolerance: 1e-8, ..Default::default() }, None).unwrap().flow_rate;
        coeff.push((1.0 - qb / slit.flow_rate(&YieldProfile::constant(tau), g)) * aspect);
    }
    // the Bingham correction is linear in a/b too: the coefficient settles between 20 and 40
    assert!((coeff[0] - coeff[1]).abs() < 0.02 * coeff[1], "Bingham side-wall coefficients {coeff:?}");
}

#[test]
fn papanastasiou_error_against_alg2_falls_as_m_grows() {
    let mesh = Mesh::structured_rectangle(W, H, 24, 8);
    let g = 1e7;
    let tau = 0.2 * g * H;
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).unwrap();
    let exact = d.solve_alg2(g, &Alg2Params { tolerance: 1e-7, ..Default::default() }, None).unwrap().flow_rate;
    let mut errs = Vec::new();
    for m in [1e-3, 1e-2, 1e-1] {
        let law = Papanastasiou { viscosity: MU, yield_stress: tau, m };
        let s = solve_regularised(&d, &law, g, &PicardParams::default()).unwrap();
        errs.push((s.flow_rate - exact).abs() / exact);
    }
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    assert!(errs[2] > 1e-5, "the errors stay above the ALG2 tolerance, so the comparison measures them: {errs:?}");
}

#[test]
fn iteration_cap_returns_the_last_residuals() {
    let mesh = Mesh::structured_rectangle(W, H, 12, 4);
    let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: MU }, |_, _| 2e3).unwrap();
    match d.solve_alg2(1e7, &Alg2Params { tolerance: 1e-14, max_iterations: 5, ..Default::default() }, None) {
        Err(DuctError::NotConverged { info, last, .. }) => {
            assert_eq!(info.iterations, 5);
            assert!(info.residual.is_finite() && last.flow_rate > 0.0);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

/// Far from arrest (the 1 × 3 duct at τ0/(G H) = 0.2, P2, h = H/8, 16 % unyielded) the
/// interior point reaches 1e-10 where ALG2's strain-rate residual creeps below 1e-7 and stays
/// above 1e-8 after 20 000 iterations. They solve the same discrete problem, so their flow
/// rates agree to the sum of their tolerances.
#[test]
fn interior_point_reaches_1e_10_and_agrees_with_alg2_to_their_tolerances() {
    let mesh = Mesh::structured_rectangle(W, H, 24, 8);
    let g = 1e7;
    let tau = 0.2 * g * H;
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).unwrap();
    let tol = 1e-10;
    let ipm = d.solve_ipm(g, &IpmParams { tolerance: tol, ..Default::default() }).unwrap();
    let alg2_tol = 1e-7;
    let alg2 = d.solve_alg2(g, &Alg2Params { tolerance: alg2_tol, ..Default::default() }, None).unwrap();
    let diff = (ipm.flow_rate - alg2.flow_rate).abs() / ipm.flow_rate;
    assert!(diff <= tol + alg2_tol, "Q: interior point {:e}, ALG2 {:e} ({diff:e})", ipm.flow_rate, alg2.flow_rate);
    match d.solve_alg2(g, &Alg2Params { tolerance: 1e-8, max_iterations: 20_000, ..Default::default() }, None) {
        Err(DuctError::NotConverged { info, .. }) => assert!(info.residual > 1e-8, "{info:?}"),
        Ok(s) => panic!("ALG2 reached 1e-8 in {} iterations: the interior point is no longer needed here", s.info.iterations),
        Err(e) => panic!("{e}"),
    }
    // the set-flow-rate solve recovers the gradient: G is its constraint's multiplier
    let back = d.solve_ipm_flow_rate(ipm.flow_rate, &IpmParams { tolerance: tol, ..Default::default() }).unwrap();
    assert!((back.gradient - g).abs() <= 2.0 * tol * g, "G = {:e} for {g:e}", back.gradient);
    assert!((back.flow_rate - ipm.flow_rate).abs() <= 1e-14 * ipm.flow_rate);
}

/// Near arrest (the square, τ0 at 0.95 of the arrest value for G, P2, h = a/16: 63 % of the
/// section unyielded) the interior point converges to 1e-10 where ALG2's linear rate leaves it
/// short of 1e-8 after 20 000 iterations; below the arrest gradient it returns a flow below the
/// arrest floor, and the set-flow-rate solve finds the gradient again.
#[test]
fn interior_point_converges_near_arrest_where_alg2_stalls() {
    let a = 1e-3;
    let mesh = Mesh::structured_rectangle(a, a, 16, 16);
    let tau = 1.0;
    let gc = rectangle_arrest_gradient(a, a, tau);
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).unwrap();
    let tol = 1e-10;
    let params = IpmParams { tolerance: tol, ..Default::default() };
    let g = gc / 0.95;
    let near = d.solve_ipm(g, &params).unwrap();
    assert!(near.unyielded_fraction > 0.5 && near.unyielded_fraction < 1.0, "{}", near.unyielded_fraction);
    let back = d.solve_ipm_flow_rate(near.flow_rate, &IpmParams { tolerance: 1e-9, ..Default::default() }).unwrap();
    assert!((back.gradient - g).abs() <= 2e-9 * g, "G/G_c = {} for {}", back.gradient / gc, g / gc);
    match d.solve_alg2(g, &Alg2Params { tolerance: 1e-8, max_iterations: 20_000, ..Default::default() }, None) {
        Err(DuctError::NotConverged { info, last, .. }) => {
            assert!(info.estimated_error > 1e-8);
            // short of its tolerance, but on the way to the interior point's answer
            assert!((last.flow_rate - near.flow_rate).abs() < 1e-3 * near.flow_rate);
        }
        Ok(s) => {
            panic!("ALG2 converged near arrest in {} iterations: the interior point is no longer needed here", s.info.iterations)
        }
        Err(e) => panic!("{e}"),
    }
    let qn = d.flow_rate_of(&d.newtonian(gc, MU).unwrap());
    let below = d.solve_ipm(0.95 * gc, &params).unwrap();
    assert!(below.flow_rate <= ARREST_FLOOR * qn, "Q/Q_N = {:e}", below.flow_rate / qn);
    assert_eq!(below.unyielded_fraction, 1.0);
}

#[test]
fn interior_point_refuses_herschel_bulkley_and_bad_parameters() {
    let mesh = Mesh::structured_rectangle(W, H, 6, 2);
    let hb = Duct::new(&mesh, Order::P1, Viscous::HerschelBulkley { consistency: 1.0, index: 0.5 }, |_, _| 1.0).unwrap();
    let e = hb.solve_ipm(1e6, &IpmParams::default()).unwrap_err().to_string();
    assert!(e.contains("use ALG2 for Herschel–Bulkley"), "{e}");
    let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: MU }, |_, _| 1.0).unwrap();
    let e = d.solve_ipm(1e6, &IpmParams { reduction: 1.0, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("barrier reduction > 1"), "{e}");
    let e = d.solve_ipm_flow_rate(-1.0, &IpmParams::default()).unwrap_err().to_string();
    assert!(e.contains("flow rate must be finite and > 0"), "{e}");
}
