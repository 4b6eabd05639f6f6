//! The field page: the valve's |B| map, B across the gap per current from mrbench and GetDP
//! (the committed records), B at the gap centre against current, Newton against Picard near
//! saturation, manufactured-solution convergence with fitted rates, cost per mesh size, and the
//! speed table of `mrbench bench field` against GetDP. The solves are in
//! [`super::field_data`]; this file draws their [`FieldData`].

use super::field_data::{FieldData, field_data};
use super::figure;
use super::html::{Page, esc};
use super::plot::{Chart, Legend, LengthUnit, MeshColour, MeshMap, Style};
use crate::error::{Error, Result};
use crate::field::scene::Scene;
use crate::mesh::Mesh;
use std::path::Path;

/// Solves what the page shows ([`field_data`]) and draws it.
pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let scene = Scene::read(&root.join("reference/scenes/valve_nonlinear.toml"))?;
    let data = field_data(root, &scene)?;
    render(page, out, &data, &scene.mesh)
}

/// Draws the page from `data`, the |B| map on `mesh` (the valve scene's): one function per
/// section.
fn render(page: &mut Page, out: &Path, data: &FieldData, mesh: &Mesh) -> Result<()> {
    page.para(&format!(
        "The valve's magnetic circuit (<code>gmsh/valve.geo</code>: C-core, 3 mm pole gap holding the 1 mm MR channel between \
aluminium plates, 140-turn coil), planar with {} m depth, P1 on {} triangles. Iron: <code>reference/materials/m19_steel_femm.csv</code> (M-19 silicon steel, FEMM material library) \
(the GetDP template steel curve; the paper's silicon iron is not specified further). GetDP 3.2 solved the same scenes on the same \
meshes (<code>reference/getdp/</code>, made by <code>mrbench reference regen</code> from the scene files).",
        data.depth_m, data.triangles
    ));
    map(page, out, data, mesh)?;
    gap(page, out, data)?;
    b_of_i(page, out, data)?;
    one_valve(page, out, data);
    solvers(page, out, data)?;
    convergence(page, out, data)?;
    exact(page, data);
    cost(page, data);
    page.heading("Speed against GetDP");
    let missing = super::fillers::Filler::BenchField.sentence(
        "reports/bench/bench.json",
        "the nonlinear valve at ~50k, 200k and 800k DOFs beside GetDP on the same meshes: wall time, peak memory and B at the gap centre from both",
    );
    super::bench_table(page, out, "field", &missing);
    Ok(())
}

fn map(page: &mut Page, out: &Path, data: &FieldData, mesh: &Mesh) -> Result<()> {
    page.heading("Flux density in the valve");
    let tri = mesh.triangles().map_err(Error::Usage)?;
    for (name, view, title) in [
        ("field_valve_b.png", None, "valve at 5 A: |B| (T)"),
        ("field_valve_b_gap.png", Some([-8e-3, 8e-3, -6e-3, 6e-3]), "pole tips and gap at 5 A: |B| (T)"),
    ] {
        let m = MeshMap {
            mesh,
            block: tri,
            title: title.into(),
            colour: MeshColour::Scalar { values: &data.map_b, label: "|B| (T)", log: false },
            view,
            edges: view.is_some(),
            width: 900,
            unit: LengthUnit::Millimetre,
        };
        figure(page, out, name, &m, &format!("{title}; nonlinear iron, mrbench P1."))?;
    }
    Ok(())
}

fn gap(page: &mut Page, out: &Path, data: &FieldData) -> Result<()> {
    page.heading("B across the gap");
    let mut chart = Chart::new("|B| from pole to pole (x = 0)", "y across the gap (mm)", "|B| (T)");
    let mm = |c: &super::Curve| c.iter().map(|&(y, b)| (y * 1e3, b)).collect::<super::Curve>();
    for (k, g) in data.gap.iter().enumerate() {
        chart = chart.series_in(&format!("mrbench, {} A", g.current_a), mm(&g.mrbench), Style::Line, k).series_in(
            &format!("GetDP 3.2, {} A", g.current_a),
            mm(&g.getdp),
            Style::Points,
            k,
        );
    }
    chart.legend = Legend::Right;
    chart.size = (1000, 520);
    figure(
        page,
        out,
        "field_gap_profiles.png",
        &chart,
        "The field across the gap is not uniform (paper Fig. 7): it peaks at the pole faces and sags mid-gap. GetDP's B on the elements the probe crosses (dots) lies on mrbench's line (the check table below: agreement to ~1e-13 of max |B|).",
    )
}

fn b_of_i(page: &mut Page, out: &Path, data: &FieldData) -> Result<()> {
    page.heading("B at the gap centre against current");
    let b = &data.b_of_i;
    let mut c = Chart::new("|B| at the gap centre", "coil current I (A)", "|B| (T)")
        .series("nonlinear iron (mrbench)", b.nonlinear.clone(), Style::LinePoints)
        .series("linear iron, μr = 4000 (mrbench)", b.linear.clone(), Style::Line)
        .series("ideal circuit μ0 μr,MR N I / g (no iron drop, no leakage)", b.ideal.clone(), Style::Dashed);
    c.legend = Legend::UpperLeft;
    figure(
        page,
        out,
        "field_b_of_i.png",
        &c,
        "Saturation bends B(I) away from the linear-iron line; the ideal-circuit line bounds both (the paper reaches 0.6 T between the poles).",
    )
}

/// Why `mrbench valve` needs more current than this page for 0.6 T: its channel has the
/// fluid's B(H), this page's a linear μr = 5.
fn one_valve(page: &mut Page, out: &Path, data: &FieldData) {
    let Some(i06) = data.current_for_0_6_t else { return };
    let file = out.join("valve/valve.json");
    let valve = std::fs::read_to_string(&file).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let theirs =
        valve.as_ref().and_then(|v| Some((v.get("target_current_a")?.as_f64()?, v.get("channel_mu_r_at_target")?.as_f64()?)));
    let valve_says = match theirs {
        Some((i, mu)) => format!(
            "<code>mrbench valve</code> (<a href=\"valve/index.html\">its page</a>) finds it at <b>{i:.3} A</b>: its channel has the \
fluid's own B(H) (the Carlson–Jolly curve of MRF-132DG), whose B/(μ0 H) is {mu:.2} at 0.6 T, so the gap's reluctance is larger and \
the coil needs more ampere-turns."
        ),
        None => "<code>mrbench valve</code> gives the channel the fluid's own B(H) (the Carlson–Jolly curve of MRF-132DG, whose \
B/(μ0 H) falls below 5 as it saturates) and so needs more current for the same 0.6 T; run it to see its current here."
            .into(),
    };
    page.para(&format!(
        "<b>One valve, two channel models.</b> With this page's channel, a linear μr = 5 (the datasheet's low-field slope, as \
the GetDP records are made), 0.6 T at the gap centre takes <b>{i06:.2} A</b> (read off the nonlinear-iron curve above). {valve_says} \
The valve's current is the one to design with: its channel is the fluid the yield law describes."
    ));
}

fn solvers(page: &mut Page, out: &Path, data: &FieldData) -> Result<()> {
    page.heading("Newton against Picard near saturation");
    let mut c = Chart::new(
        &format!("Residual history at {:.1} A (5 × the current for 0.6 T at the gap)", data.solvers.current_a),
        "iteration",
        "‖R‖ / ‖F‖",
    );
    c.log_y = true;
    for r in &data.solvers.runs {
        let verdict = if r.converged { format!("converged in {}", r.iterations) } else { format!("stopped at {}", r.iterations) };
        c = c.series(
            &format!("{}: {verdict}", r.name),
            r.residuals.iter().enumerate().map(|(k, r)| (k as f64, *r)).collect(),
            Style::LinePoints,
        );
    }
    c.legend = Legend::LowerRight;
    figure(
        page,
        out,
        "field_newton_picard.png",
        &c,
        "Newton with the exact Jacobian converges quadratically; Picard (ν frozen) is stopped when 25 iterations bring no new lowest residual or at 200. Every solver returns its residuals.",
    )
}

fn convergence(page: &mut Page, out: &Path, data: &FieldData) -> Result<()> {
    page.heading("Convergence on a manufactured solution");
    let mut rows = Vec::new();
    let mut chart = Chart::new("Manufactured solution: L2 errors", "mesh size h (m)", "L2 error (A: Wb, B: T·m)");
    chart.log_x = true;
    chart.log_y = true;
    for c in &data.convergence {
        let order = c.order;
        for (q, r, e) in [("A", c.rate_a, &c.error_a), ("B", c.rate_b, &c.error_b)] {
            rows.push(vec![format!("{order:?}"), q.into(), format!("{r:.2}"), format!("{:.3e}", e[3])]);
        }
        let h = || c.h.iter().copied();
        chart = chart
            .series(
                &format!("{order:?} A (rate {:.2})", c.rate_a),
                h().zip(c.error_a.iter().copied()).collect(),
                Style::LinePoints,
            )
            .series(
                &format!("{order:?} B (rate {:.2})", c.rate_b),
                h().zip(c.error_b.iter().copied()).collect(),
                Style::LinePoints,
            );
    }
    chart.legend = Legend::LowerRight;
    figure(
        page,
        out,
        "field_convergence.png",
        &chart,
        "A = A0 sin(πx/L) sin(πy/L) on a square, A = 0 on the boundary, J = −ν∇²A; L2 errors by a degree-5 rule. Fitted rates in the legend (theory: P1 2 and 1, P2 3 and 2).",
    )?;
    page.table(&["order", "quantity", "fitted rate", "error at the finest mesh"], &rows);
    Ok(())
}

fn exact(page: &mut Page, data: &FieldData) {
    page.heading("Exact cases: C-core, axisymmetric sphere");
    let rows: Vec<Vec<String>> = data
        .exact
        .rows
        .iter()
        .map(|r| {
            vec![
                r.case.trim_start_matches("field/").to_string(),
                r.quantity.clone(),
                format!("{:.6e}", r.value),
                format!("{:.6e}", r.reference),
                format!("{:.2e}", r.tolerance),
                if r.pass { "pass" } else { "FAIL" }.to_string(),
            ]
        })
        .collect();
    page.para(&esc("The rows of `mrbench check` for the C-core with a narrow gap (gap-centre B against μ0NI/g with the core's MMF, the 1/μr law, fringing of the gap-mean B and of the pull shrinking with g, weighted stress tensor against virtual work) and the permeable sphere in a uniform axial field (fitted L2 rates, mean B inside). A rate row's reference is its lower bound."));
    page.table(&["case", "quantity", "value", "reference", "tolerance", "verdict"], &rows);
    for n in &data.exact.notes {
        page.para(&esc(n));
    }
}

fn cost(page: &mut Page, data: &FieldData) {
    page.heading("Cost per mesh size");
    let rows: Vec<Vec<String>> = data
        .cost
        .iter()
        .map(|m| {
            vec![
                m.mesh.clone(),
                m.dofs.to_string(),
                m.iterations.to_string(),
                format!("{:.3}", m.wall_s),
                m.b_centre_t.map(|b| format!("{b:.6}")).unwrap_or_default(),
            ]
        })
        .collect();
    page.para(&esc("Nonlinear valve at 5 A, Newton to 1e-10, mesh + assembly + solve on this machine. `mrbench bench field` times GetDP beside mrbench on the same meshes, up to ~800k DOFs."));
    page.table(&["mesh", "DOFs", "Newton iterations", "wall time (s)", "|B| at gap centre (T)"], &rows);
}
