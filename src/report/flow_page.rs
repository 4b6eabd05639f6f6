//! The flow page: Δp(Q) of the model ladder, velocity profiles with plugs, the duct velocity
//! map with its unyielded zones, the cost of regularisation, ALG2 near arrest, and cost
//! against accuracy. The solves are in [`super::flow_data`]; this file draws their
//! [`FlowData`].

use super::figure;
use super::flow_data::{FlowData, flow_data};
use super::html::{Page, esc};
use super::plot::{Chart, Legend, LengthUnit, MeshColour, MeshMap, Style};
use crate::error::{Error, Result};
use crate::fem::Order;
use std::path::Path;

/// Solves what the page shows ([`flow_data`]) and draws it.
pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let data = flow_data(root)?;
    render(page, out, &data)
}

/// Draws the page from `data`: one function per section.
fn render(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.para(&format!(
        "The valve channel of the paper: gap {} mm along the field, width {} mm, active length {} mm; plastic viscosity {} Pa·s \
(MRF-132DG off-state, LORD datasheet). Yield stress from the flux density by {}.",
        data.gap_m * 1e3,
        data.width_m * 1e3,
        data.length_m * 1e3,
        data.viscosity_pa_s,
        esc(&data.law)
    ));
    ladder(page, out, data)?;
    profiles(page, out, data)?;
    duct_map(page, out, data)?;
    regularisation(page, out, data)?;
    arrest(page, out, data)?;
    cost(page, out, data)?;
    races(page, out, data)
}

/// The exact methods' error against time, one chart per case.
fn races(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("ALG2 and the interior point: error against time");
    page.para(
        "The same discrete problem solved by both exact methods, each run once towards a tolerance of 1e-10 with its flow rate \
recorded as it goes (ALG2 every 20 iterations, capped at 20 000; the interior point at every Newton step). The error is against \
the interior point's flow rate at tolerance 1e-10 (its estimated error about 1e-11), and errors below 1e-12 are drawn at 1e-12; \
the curves start when the first point is recorded, after the Newtonian start and the first factorisation. ALG2's linear rate slows past \
1e-6 far from arrest and stalls near it, while the interior point, one sparse Cholesky factorisation per Newton step, falls by a \
decade per barrier level to 1e-10. The table gives where each run ended.",
    );
    let mut rows = Vec::new();
    for (k, r) in data.races.iter().enumerate() {
        let mut c = Chart::new(&format!("Error in Q against time, {}", r.case), "wall time (s)", "relative error in Q");
        for m in &r.methods {
            c = c.series(&m.method, m.points.clone(), Style::Line);
            let end = m.points.last().copied().unwrap_or((f64::NAN, f64::NAN));
            rows.push(vec![
                esc(&r.case),
                esc(&m.method),
                m.iterations.to_string(),
                if m.converged { "yes".into() } else { "no (cap)".into() },
                format!("{:.3e}", end.0),
                format!("{:.1e}", end.1),
            ]);
        }
        c.log_x = true;
        c.log_y = true;
        figure(
            page,
            out,
            &format!("flow_race_{k}.png"),
            &c,
            &format!("{} DOFs, {:.0} % of the section unyielded.", r.dofs, 100.0 * r.unyielded_fraction),
        )?;
    }
    page.table(&["case", "method", "iterations", "reached 1e-10", "time (s)", "last error in Q"], &rows);
    Ok(())
}

fn ladder(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("Δp(Q): the model ladder");
    let mut chart = Chart::new("Pressure drop against flow rate", "flow rate Q (m³/s)", "pressure drop Δp (Pa)");
    chart = chart.series_in("Newtonian", data.ladder.newtonian.clone(), Style::Line, 7);
    let mut notes = Vec::new();
    // one colour per flux density, one line style per model
    for (colour, f) in [0, 3, 2].into_iter().zip(&data.ladder.fields) {
        let b = f.b_t;
        chart = chart
            .series_in(
                &format!("Buckingham, B = {b} T (τ0 = {:.1} kPa)", f.tau0_pa / 1e3),
                f.buckingham.clone(),
                Style::Line,
                colour,
            )
            .series_in(&format!("modified, quadratic τ0, B = {b} T"), f.quadratic.clone(), Style::Dashed, colour)
            .series_in(&format!("modified, τ0(B(s)) profile, B = {b} T"), f.profile.clone(), Style::Points, colour)
            .series_in(&format!("duct ALG2, B = {b} T"), f.duct.clone(), Style::LinePoints, colour);
        notes.push(format!("B = {b} T: τ0 = {:.2} kPa, slit onset Δp = {:.3} MPa", f.tau0_pa / 1e3, f.onset_pa / 1e6));
    }
    chart.size = (1100, 640);
    chart.legend = Legend::Right;
    figure(
        page,
        out,
        "flow_dp_q.png",
        &chart,
        "Δp(Q) of every model at three flux densities. The modified models use an illustrative field across the gap (B at the mid-plane 10 % below the poles); the valve page (mrbench valve) runs every model on the field solver's B across the real gap, per current, against the duct with τ0(x, y) from the field.",
    )?;
    page.para(&esc(&notes.join("; ")));
    Ok(())
}

fn profiles(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("Velocity across the gap");
    let p = &data.profiles;
    let mut chart = Chart::new(
        &format!("Velocity profiles at Δp = {:.2} MPa, B = {} T", p.dp_pa / 1e6, p.b_t),
        "distance from mid-plane s (mm)",
        "velocity u (m/s)",
    );
    let mm = |c: &super::Curve| c.iter().map(|&(s, u)| (s * 1e3, u)).collect::<super::Curve>();
    for (colour, prof) in p.profiles.iter().enumerate() {
        chart = chart.series_in(&prof.name, mm(&prof.velocity), Style::Line, colour).series_in(
            &format!("{}: unyielded (plug, stagnant)", prof.name),
            mm(&prof.unyielded),
            Style::Points,
            colour,
        );
    }
    chart.size = (1000, 600);
    figure(
        page,
        out,
        "flow_profiles.png",
        &chart,
        "Velocity u(s) across the gap; dots mark unyielded fluid (a plug where it moves, stagnant layers at the walls where it does not).",
    )
}

fn duct_map(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("Duct cross-section: velocity and unyielded zones");
    let d = &data.duct_map;
    let mesh = data.duct_map_mesh();
    let tri = mesh.triangles().map_err(Error::Usage)?;
    for (name, vals, label, cap) in [
        (
            "flow_duct_u.png",
            &d.velocity,
            "u (m/s)",
            "Axial velocity in the 3 × 1 mm duct at yield number τ0/(G H) = 0.2 (ALG2, P1).",
        ),
        (
            "flow_duct_unyielded.png",
            &d.unyielded,
            "unyielded (1) / yielded (0)",
            "Unyielded zones (q = 0 exactly in ALG2): the central plug. Stagnant zones in the corners exist at any yield stress (Mosolov & Miasnikov) but at τ0/(G H) = 0.2 they are smaller than one cell of this mesh (h = H/32), so none shows. The mesh's diagonals point at the centre, so it is mirror-symmetric like the duct: on a mesh with one diagonal direction, two opposite corners showed a cell-sized dead zone and the other two none, a bias of that mesh.",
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
            unit: LengthUnit::Millimetre,
        };
        figure(page, out, name, &m, cap)?;
    }
    page.para(&format!(
        "Q = {:.5e} m³/s, unyielded area fraction {:.3}, {} ALG2 iterations, strain-rate residual {:.1e}.",
        d.flow_rate_m3_s, d.unyielded_fraction, d.iterations, d.residual
    ));
    Ok(())
}

fn regularisation(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("What regularisation costs");
    let r = &data.regularisation;
    let mut c = Chart::new(
        "Regularised models against ALG2",
        "regularisation parameter: m·γ̇ₛ (Papanastasiou), μ_r/μ (bi-viscous)",
        "relative error in Q",
    )
    .series("Papanastasiou", r.papanastasiou_error.clone(), Style::LinePoints)
    .series("bi-viscous", r.biviscous_error.clone(), Style::LinePoints);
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
    .series("Papanastasiou", r.papanastasiou_iterations.clone(), Style::LinePoints)
    .series("bi-viscous", r.biviscous_iterations.clone(), Style::LinePoints);
    c.log_x = true;
    c.log_y = true;
    figure(
        page,
        out,
        "flow_regularisation_cost.png",
        &c,
        "The price of a smaller regularisation error: the apparent viscosity spans more decades and Picard needs more iterations (capped at 2000).",
    )
}

fn arrest(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("ALG2 as the yield stress approaches arrest");
    let mut c = Chart::new("ALG2 iterations near arrest (square duct)", "τ0 / τ0,c (1)", "ALG2 iterations to 1e-6").series(
        "P1, gmsh/duct_square.msh",
        data.arrest.clone(),
        Style::LinePoints,
    );
    c.log_y = true;
    figure(
        page,
        out,
        "flow_alg2_arrest.png",
        &c,
        "Iterations grow as the flow stops (τ0,c from the Mosolov–Miasnikov critical gradient).",
    )
}

fn cost(page: &mut Page, out: &Path, data: &FlowData) -> Result<()> {
    page.heading("Cost against accuracy");
    let runs = &data.cost;
    let series = |o: Order| runs.iter().filter(|r| r.order == o).map(|r| (r.wall_s, r.error)).collect::<Vec<_>>();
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
            vec![
                format!("{:?}", r.order),
                format!("H/{}", r.n),
                r.dofs.to_string(),
                format!("{:.3e}", r.wall_s),
                format!("{:.2e}", r.error),
            ]
        })
        .collect();
    page.table(&["order", "h", "DOFs", "time (s)", "error in Q"], &rows);
    Ok(())
}
