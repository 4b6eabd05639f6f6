//! The flow page: Δp(Q) of the model ladder, velocity profiles with plugs, the duct velocity
//! map with its unyielded zones, the cost of regularisation, ALG2 near arrest, and cost
//! against accuracy.

use super::figure;
use super::html::{Page, esc};
use super::plot::{Chart, Legend, MeshColour, MeshMap, Style};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, PicardParams, Viscous, rectangle_arrest_gradient, solve_regularised};
use crate::flow::fluid::{CarlsonJolly, YieldLaw};
use crate::flow::rheology::{BiViscous, Papanastasiou};
use crate::flow::slit::{Slit, YieldProfile, Zone};
use crate::mesh::{Mesh, ReadOptions, read_msh};
use std::path::Path;
use std::time::Instant;

/// The valve channel: 1 mm gap (along the field), 3 mm wide, 20 mm active length; MRF-132DG
/// off-state viscosity 0.112 Pa·s (LORD datasheet, 40 °C).
const GAP: f64 = 1e-3;
const WIDTH: f64 = 3e-3;
const LENGTH: f64 = 20e-3;
const MU: f64 = 0.112;

fn duct_err(e: crate::flow::duct::DuctError) -> Error {
    Error::solver("flow page", e)
}

pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let law = CarlsonJolly::MRF_132DG;
    let slit = Slit { gap: GAP, width: WIDTH, length: LENGTH, viscosity: MU };
    page.para(&format!(
        "The valve channel of the paper: gap {} mm along the field, width {} mm, active length {} mm; plastic viscosity {} Pa·s \
(MRF-132DG off-state, LORD datasheet). Yield stress from the flux density by {}.",
        GAP * 1e3,
        WIDTH * 1e3,
        LENGTH * 1e3,
        MU,
        esc(&law.source())
    ));

    // ---- Δp(Q), the model ladder
    page.heading("Δp(Q): the model ladder");
    let qmax = 2.5e-5;
    let qs: Vec<f64> = (0..=50).map(|k| qmax * k as f64 / 50.0).collect();
    let mut chart = Chart::new("Pressure drop against flow rate", "flow rate Q (m³/s)", "pressure drop Δp (Pa)");
    let newt = YieldProfile::constant(0.0);
    chart = chart.series_in(
        "Newtonian",
        qs.iter().map(|&q| (q, slit.pressure_drop(&newt, q).unwrap_or(f64::NAN))).collect(),
        Style::Line,
        7,
    );
    let mut notes = Vec::new();
    // one colour per flux density, one line style per model
    for (colour, b) in [(0, 0.2), (3, 0.4), (2, 0.6)] {
        let tau = law.yield_stress(b);
        let buck = YieldProfile::constant(tau);
        chart = chart.series_in(
            &format!("Buckingham, B = {b} T (τ0 = {:.1} kPa)", tau / 1e3),
            qs.iter().map(|&q| (q, slit.pressure_drop(&buck, q).unwrap_or(f64::NAN))).collect(),
            Style::Line,
            colour,
        );
        // illustrative field across the gap until the field solver supplies one: B at the
        // mid-plane 10 % below B at the poles, quadratic in s
        let bc = 0.9 * b;
        let quad = YieldProfile::quadratic(law.yield_stress(bc), tau, GAP);
        chart = chart.series_in(
            &format!("modified, quadratic τ0, B = {b} T"),
            qs.iter().map(|&q| (q, slit.pressure_drop(&quad, q).unwrap_or(f64::NAN))).collect(),
            Style::Dashed,
            colour,
        );
        let pts: Vec<(f64, f64)> = (0..=20)
            .map(|k| {
                let s = 0.5 * GAP * k as f64 / 20.0;
                (s, law.yield_stress(bc + (b - bc) * (2.0 * s / GAP).powi(2)))
            })
            .collect();
        let prof = YieldProfile::table(&pts).map_err(Error::Usage)?;
        chart = chart.series_in(
            &format!("modified, τ0(B(s)) profile, B = {b} T"),
            qs.iter().step_by(2).map(|&q| (q, slit.pressure_drop(&prof, q).unwrap_or(f64::NAN))).collect(),
            Style::Points,
            colour,
        );
        // the duct: ALG2 on the 3 × 1 mm section (P2, h = H/8), Δp swept
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 24, 8);
        let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
        let onset = slit.onset_pressure_drop(&buck);
        let top = slit.pressure_drop(&buck, qmax)?;
        let mut pts = Vec::new();
        let mut last = None;
        for k in 0..=8 {
            let dp = onset + (1.15 * top - onset) * k as f64 / 8.0;
            let s = d.solve_alg2(dp / LENGTH, &Alg2Params::default(), last.as_ref()).map_err(duct_err)?;
            pts.push((s.flow_rate, dp));
            last = Some(s);
        }
        chart = chart.series_in(&format!("duct ALG2, B = {b} T"), pts, Style::LinePoints, colour);
        notes.push(format!("B = {b} T: τ0 = {:.2} kPa, slit onset Δp = {:.3} MPa", tau / 1e3, onset / 1e6));
    }
    chart.size = (1100, 640);
    chart.legend = Legend::Right;
    figure(
        page,
        out,
        "flow_dp_q.png",
        &chart,
        "Δp(Q) of every model at three flux densities. The modified models use an illustrative field across the gap here (B at the mid-plane 10 % below the poles); the valve page takes B across the gap from the field solver.",
    )?;
    page.para(&esc(&notes.join("; ")));

    // ---- velocity profiles
    page.heading("Velocity across the gap");
    let b = 0.4;
    let tau = law.yield_stress(b);
    let dp = slit.pressure_drop(&YieldProfile::constant(tau), 1e-5)?;
    let mut chart = Chart::new(
        &format!("Velocity profiles at Δp = {:.2} MPa, B = {b} T", dp / 1e6),
        "distance from mid-plane s (m)",
        "velocity u (m/s)",
    );
    for (colour, (name, p)) in [
        ("Buckingham", YieldProfile::constant(tau)),
        ("modified, quadratic τ0", YieldProfile::quadratic(law.yield_stress(0.9 * b), tau, GAP)),
        ("modified, soft core, stiff walls (τw = 5 τc)", YieldProfile::quadratic(0.3 * tau, 1.5 * tau, GAP)),
    ]
    .into_iter()
    .enumerate()
    {
        let prof = slit.velocity_profile(&p, dp, 201);
        chart = chart.series_in(name, prof.iter().map(|p| (p.s_m, p.u_m_s)).collect(), Style::Line, colour);
        let unyielded: Vec<(f64, f64)> = prof.iter().filter(|p| p.zone != Zone::Yielded).map(|p| (p.s_m, p.u_m_s)).collect();
        chart = chart.series_in(&format!("{name}: unyielded (plug, stagnant)"), unyielded, Style::Points, colour);
    }
    chart.size = (1000, 600);
    figure(
        page,
        out,
        "flow_profiles.png",
        &chart,
        "Velocity u(s) across the gap; dots mark unyielded fluid (a plug where it moves, stagnant layers at the walls where it does not).",
    )?;

    // ---- duct map
    page.heading("Duct cross-section: velocity and unyielded zones");
    let g = 1e7;
    let tau = 0.2 * g * GAP;
    let mesh = Mesh::structured_rectangle(WIDTH, GAP, 96, 32);
    let d = Duct::new(&mesh, Order::P1, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
    let s = d.solve_alg2(g, &Alg2Params::default(), None).map_err(duct_err)?;
    let tri = mesh.triangles().map_err(Error::Usage)?;
    let u_el: Vec<f64> =
        (0..tri.len()).map(|e| d.space.element_dofs(e).iter().map(|&k| s.u[k as usize]).sum::<f64>() / 3.0).collect();
    let un: Vec<f64> = s.unyielded.iter().map(|&x| if x { 1.0 } else { 0.0 }).collect();
    for (name, vals, label, cap) in [
        ("flow_duct_u.png", &u_el, "u (m/s)", "Axial velocity in the 3 × 1 mm duct at yield number τ0/(G H) = 0.2 (ALG2, P1)."),
        (
            "flow_duct_unyielded.png",
            &un,
            "unyielded (1) / yielded (0)",
            "Unyielded zones (q = 0 exactly in ALG2): the central plug and the dead corners.",
        ),
    ] {
        let m = MeshMap {
            mesh: &mesh,
            block: tri,
            title: format!("duct, τ0/(G H) = 0.2: {label}"),
            colour: MeshColour::Scalar { values: vals, label, log: false },
            view: None,
            edges: false,
            width: 1000,
        };
        figure(page, out, name, &m, cap)?;
    }
    page.para(&format!(
        "Q = {:.5e} m³/s, unyielded area fraction {:.3}, {} ALG2 iterations, strain-rate residual {:.1e}.",
        s.flow_rate, s.unyielded_fraction, s.info.iterations, s.info.residual
    ));

    // ---- regularisation
    page.heading("What regularisation costs");
    let mesh = Mesh::structured_rectangle(WIDTH, GAP, 24, 8);
    let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
    let exact = d.solve_alg2(g, &Alg2Params { tolerance: 1e-8, ..Default::default() }, None).map_err(duct_err)?.flow_rate;
    let (mut pe, mut pi, mut be, mut bi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let shear = g * GAP / (2.0 * MU); // the Newtonian wall shear rate of the slit, 1/s
    for k in 0..9 {
        let mg = 10f64.powf(-0.5 + 0.5 * k as f64); // m·γ̇ scale
        let law = Papanastasiou { viscosity: MU, yield_stress: tau, m: mg / shear };
        if let Ok(s) = solve_regularised(&d, &law, g, &PicardParams::default()) {
            pe.push((mg, (s.flow_rate - exact).abs() / exact));
            pi.push((mg, s.info.iterations as f64));
        }
        let law = BiViscous { viscosity: MU, yield_stress: tau, ratio: mg.max(1.5) * 10.0 };
        if let Ok(s) = solve_regularised(&d, &law, g, &PicardParams::default()) {
            be.push((mg.max(1.5) * 10.0, (s.flow_rate - exact).abs() / exact));
            bi.push((mg.max(1.5) * 10.0, s.info.iterations as f64));
        }
    }
    let mut c = Chart::new(
        "Regularised models against ALG2",
        "regularisation parameter: m·γ̇ₛ (Papanastasiou), μ_r/μ (bi-viscous)",
        "relative error in Q",
    )
    .series("Papanastasiou", pe, Style::LinePoints)
    .series("bi-viscous", be, Style::LinePoints);
    c.log_x = true;
    c.log_y = true;
    figure(
        page,
        out,
        "flow_regularisation_error.png",
        &c,
        "Error of the regularised flow rate against the exact (ALG2) one, 3 × 1 mm duct at τ0/(G H) = 0.2, P2 h = H/8; γ̇ₛ = G H/(2μ), the Newtonian wall shear rate of the slit.",
    )?;
    let mut c = Chart::new(
        "Picard iterations of the regularised solvers",
        "regularisation parameter (as above)",
        "Picard iterations to 1e-9",
    )
    .series("Papanastasiou", pi, Style::LinePoints)
    .series("bi-viscous", bi, Style::LinePoints);
    c.log_x = true;
    c.log_y = true;
    figure(
        page,
        out,
        "flow_regularisation_cost.png",
        &c,
        "The price of a smaller regularisation error: the apparent viscosity spans more decades and Picard needs more iterations (capped at 2000).",
    )?;

    // ---- ALG2 near arrest
    page.heading("ALG2 as the yield stress approaches arrest");
    let sq = read_msh(&root.join("gmsh/duct_square.msh"), ReadOptions::default())?;
    let gc = rectangle_arrest_gradient(1e-3, 1e-3, 1.0);
    let mut it = Vec::new();
    for f in [0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0, 1.05, 1.2] {
        let d = Duct::new(&sq, Order::P1, Viscous::Bingham { viscosity: MU }, move |_, _| f).map_err(duct_err)?;
        let n = match d.solve_alg2(gc, &Alg2Params { tolerance: 1e-6, ..Default::default() }, None) {
            Ok(s) => s.info.iterations,
            Err(crate::flow::duct::DuctError::NotConverged { info, .. }) => info.iterations,
            Err(e) => return Err(duct_err(e)),
        };
        it.push((f, n as f64));
    }
    let mut c = Chart::new("ALG2 iterations near arrest (square duct)", "τ0 / τ0,c (1)", "ALG2 iterations to 1e-6").series(
        "P1, gmsh/duct_square.msh",
        it,
        Style::LinePoints,
    );
    c.log_y = true;
    figure(
        page,
        out,
        "flow_alg2_arrest.png",
        &c,
        "Iterations grow as the flow stops (τ0,c from the Mosolov–Miasnikov critical gradient).",
    )?;

    // ---- cost against accuracy
    page.heading("Cost against accuracy");
    let mut refined = f64::NAN;
    let mut runs = Vec::new();
    for (order, n) in [
        (Order::P2, 48usize),
        (Order::P1, 8),
        (Order::P1, 16),
        (Order::P1, 32),
        (Order::P1, 64),
        (Order::P2, 4),
        (Order::P2, 8),
        (Order::P2, 16),
        (Order::P2, 32),
    ] {
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * n, n);
        let t = Instant::now();
        let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, move |_, _| tau).map_err(duct_err)?;
        let tol = if refined.is_nan() { 1e-7 } else { 1e-6 };
        let s = d.solve_alg2(g, &Alg2Params { tolerance: tol, ..Default::default() }, None).map_err(duct_err)?;
        let secs = t.elapsed().as_secs_f64();
        if refined.is_nan() {
            refined = s.flow_rate;
            continue;
        }
        runs.push((order, n, secs, (s.flow_rate - refined).abs() / refined, d.dofs()));
    }
    let series = |o: Order| runs.iter().filter(|r| r.0 == o).map(|r| (r.2, r.3)).collect::<Vec<_>>();
    let mut c = Chart::new("Duct ALG2: error against wall time", "wall time, mesh + solve (s)", "relative error in Q")
        .series("P1, h = H/8 … H/64", series(Order::P1), Style::LinePoints)
        .series("P2, h = H/4 … H/32", series(Order::P2), Style::LinePoints);
    c.log_x = true;
    c.log_y = true;
    figure(
        page,
        out,
        "flow_cost_accuracy.png",
        &c,
        "Error against the P2 h = H/48 solution (ALG2 tolerance 1e-7: tightening it to 1e-8 moves the smallest error below by 1 %); runs at tolerance 1e-6, τ0/(G H) = 0.2, on this machine.",
    )?;
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![format!("{:?}", r.0), format!("H/{}", r.1), r.4.to_string(), format!("{:.3e}", r.2), format!("{:.2e}", r.3)]
        })
        .collect();
    page.table(&["order", "h", "DOFs", "time (s)", "error in Q"], &rows);
    Ok(())
}
