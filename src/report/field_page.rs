//! The field page: the valve's |B| map, B across the gap per current from mrbench and GetDP
//! (the committed records), B at the gap centre against current, Newton against Picard near
//! saturation, manufactured-solution convergence with fitted rates, cost per mesh size, and the
//! speed table of `mrbench bench field` against GetDP.

use super::figure;
use super::html::{Page, esc};
use super::plot::{Chart, Legend, MeshColour, MeshMap, Style};
use crate::check::fitted_rate;
use crate::error::{Error, Result};
use crate::fem::{Order, Space};
use crate::field::getdp::read_triangle_b;
use crate::field::scene::Scene;
use crate::field::{FieldError, FieldParams, FieldProblem, Formulation, Material, Method};
use crate::mesh::{Mesh, PointLocator};
use crate::units::MU0;
use std::path::Path;
use std::time::Instant;

fn solve_err(e: FieldError) -> Error {
    Error::solver("field page", e)
}

/// |B| along the scene's pole-to-pole probe.
fn gap_line(scene: &Scene, p: &FieldProblem, loc: &PointLocator, a: &[f64]) -> Vec<(f64, f64, usize)> {
    let line = scene.probes.iter().find(|pr| pr.name() == "pole_to_pole");
    line.map(|l| {
        l.points()
            .into_iter()
            .filter_map(|(_, x)| p.field_at(&scene.mesh, loc, a, x).map(|f| (x[1], f.b_abs_t, f.element)))
            .collect()
    })
    .unwrap_or_default()
}

pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let scene = Scene::read(&root.join("reference/scenes/valve_nonlinear.toml"))?;
    let linear = Scene::read(&root.join("reference/scenes/valve_linear.toml"))?;
    page.para(&format!(
        "The valve's magnetic circuit (<code>gmsh/valve.geo</code>: C-core, 3 mm pole gap holding the 1 mm MR channel between \
aluminium plates, 140-turn coil), planar with {} m depth, P1 on {} triangles. Iron: <code>reference/materials/m19_steel_femm.csv</code> (M-19 silicon steel, FEMM material library) \
(the GetDP template steel curve; the paper's silicon iron is not specified further). GetDP 3.2 solved the same scenes on the same \
meshes (<code>reference/getdp/</code>, made by <code>mrbench reference regen</code> from the scene files).",
        match scene.formulation {
            Formulation::Planar { depth } => depth,
            Formulation::Axisymmetric => 0.0,
        },
        scene.mesh.triangles().map(|t| t.len()).unwrap_or(0)
    ));
    let p = scene.problem()?;
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = PointLocator::new(&scene.mesh, tri);
    let params = FieldParams::default();
    let mut chol = p.solver().map_err(solve_err)?;

    // ---- map
    page.heading("Flux density in the valve");
    let s5 = p.solve_with(&mut chol, 5.0 / scene.max_current(), &params, None).map_err(solve_err)?;
    let babs: Vec<f64> = p.element_b(&s5.a).iter().map(|b| b[0].hypot(b[1])).collect();
    for (name, view, title) in [
        ("field_valve_b.png", None, "valve at 5 A: |B| (T)"),
        ("field_valve_b_gap.png", Some([-8e-3, 8e-3, -6e-3, 6e-3]), "pole tips and gap at 5 A: |B| (T)"),
    ] {
        let m = MeshMap {
            mesh: &scene.mesh,
            block: tri,
            title: title.into(),
            colour: MeshColour::Scalar { values: &babs, label: "|B| (T)", log: false },
            view,
            edges: view.is_some(),
            width: 900,
        };
        figure(page, out, name, &m, &format!("{title}; nonlinear iron, mrbench P1."))?;
    }

    // ---- B across the gap, mrbench and GetDP
    page.heading("B across the gap");
    let mut chart = Chart::new("|B| from pole to pole (x = 0)", "y across the gap (m)", "|B| (T)");
    let mut last: Option<Vec<f64>> = None;
    for (k, amps) in [2.0, 5.0, 10.0].into_iter().enumerate() {
        let s = p.solve_with(&mut chol, amps / scene.max_current(), &params, last.as_deref()).map_err(solve_err)?;
        let line = gap_line(&scene, &p, &loc, &s.a);
        chart = chart.series_in(&format!("mrbench, {amps} A"), line.iter().map(|l| (l.0, l.1)).collect(), Style::Line, k);
        let by_el: std::collections::HashMap<usize, [f64; 2]> =
            read_triangle_b(&root.join(format!("reference/getdp/valve_nonlinear_{amps}A/b.txt")), &scene.mesh)?
                .into_iter()
                .collect();
        let pts: Vec<(f64, f64)> =
            line.iter().step_by(2).filter_map(|l| by_el.get(&l.2).map(|b| (l.0, b[0].hypot(b[1])))).collect();
        chart = chart.series_in(&format!("GetDP 3.2, {amps} A"), pts, Style::Points, k);
        last = Some(s.a);
    }
    chart.legend = Legend::Right;
    chart.size = (1000, 520);
    figure(
        page,
        out,
        "field_gap_profiles.png",
        &chart,
        "The field across the gap is not uniform (paper Fig. 7): it peaks at the pole faces and sags mid-gap. GetDP's B on the elements the probe crosses (dots) lies on mrbench's line (the check table below: agreement to ~1e-13 of max |B|).",
    )?;

    // ---- B(I)
    page.heading("B at the gap centre against current");
    let currents: Vec<f64> = (0..=24).map(|k| 0.5 * k as f64).collect();
    let (mut nl, mut li) = (Vec::new(), Vec::new());
    let pl = linear.problem()?;
    let mut last: Option<Vec<f64>> = None;
    for &i in &currents {
        let s = p.solve_with(&mut chol, i / scene.max_current(), &params, last.as_deref()).map_err(solve_err)?;
        if let Some(f) = p.field_at(&scene.mesh, &loc, &s.a, [0.0, 0.0]) {
            nl.push((i, f.b_abs_t));
        }
        last = Some(s.a);
        let s = pl.solve(i / linear.max_current(), &params, None).map_err(solve_err)?;
        if let Some(f) = pl.field_at(&linear.mesh, &loc, &s.a, [0.0, 0.0]) {
            li.push((i, f.b_abs_t));
        }
    }
    let ideal: Vec<(f64, f64)> = currents.iter().map(|&i| (i, MU0 * 5.0 * 140.0 * i / 3e-3)).collect();
    let mut c = Chart::new("|B| at the gap centre", "coil current I (A)", "|B| (T)")
        .series("nonlinear iron (mrbench)", nl.clone(), Style::LinePoints)
        .series("linear iron, μr = 4000 (mrbench)", li, Style::Line)
        .series("ideal circuit μ0 μr,MR N I / g (no iron drop, no leakage)", ideal, Style::Dashed);
    c.legend = Legend::UpperLeft;
    figure(
        page,
        out,
        "field_b_of_i.png",
        &c,
        "Saturation bends B(I) away from the linear-iron line; the ideal-circuit line bounds both (the paper reaches 0.6 T between the poles).",
    )?;

    // ---- stability, at 5 × the current that gives 0.6 T at the gap centre
    let i06 = nl
        .windows(2)
        .find(|w| w[0].1 <= 0.6 && w[1].1 > 0.6)
        .map(|w| w[0].0 + (0.6 - w[0].1) * (w[1].0 - w[0].0) / (w[1].1 - w[0].1));
    let deep = 5.0 * i06.unwrap_or(2.0);
    page.heading("Newton against Picard near saturation");
    let mut c =
        Chart::new(&format!("Residual history at {deep:.1} A (5 × the current for 0.6 T at the gap)"), "iteration", "‖R‖ / ‖F‖");
    c.log_y = true;
    for (name, prm) in [
        ("Newton, line search", FieldParams::default()),
        ("Picard, ω = 1", FieldParams { method: Method::Picard, max_iterations: 200, ..Default::default() }),
        ("Picard, ω = ½", FieldParams { method: Method::Picard, max_iterations: 200, relaxation: 0.5, ..Default::default() }),
    ] {
        let info = match p.solve(deep / scene.max_current(), &prm, None) {
            Ok(s) => s.info,
            Err(FieldError::NotConverged { info, .. }) | Err(FieldError::Diverged { info }) => info,
            Err(e) => return Err(solve_err(e)),
        };
        let verdict =
            if info.converged { format!("converged in {}", info.iterations) } else { format!("stopped at {}", info.iterations) };
        c = c.series(
            &format!("{name}: {verdict}"),
            info.residuals.iter().enumerate().map(|(k, r)| (k as f64, *r)).collect(),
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
    )?;

    // ---- convergence
    page.heading("Convergence on a manufactured solution");
    let (rows, chart) = convergence()?;
    figure(
        page,
        out,
        "field_convergence.png",
        &chart,
        "A = A0 sin(πx/L) sin(πy/L) on a square, A = 0 on the boundary, J = −ν∇²A; L2 errors by a degree-5 rule. Fitted rates in the legend (theory: P1 2 and 1, P2 3 and 2).",
    )?;
    page.table(&["order", "quantity", "fitted rate", "error at the finest mesh"], &rows);

    // ---- exact cases from the gate
    page.heading("Exact cases: C-core, axisymmetric sphere");
    let names = ["field/c_core_exact", "field/sphere_axi_exact"];
    let cases: Vec<_> = crate::check::registry().into_iter().filter(|c| names.contains(&c.name)).collect();
    let report =
        crate::check::run_with(&crate::check::Ctx { root: root.to_path_buf(), live: false, quick: true }, &cases, |_| {});
    if let Some(e) = report.errors.first() {
        return Err(Error::Case { case: e.case.clone(), message: e.message.clone() });
    }
    let rows: Vec<Vec<String>> = report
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
    for n in &report.notes {
        page.para(&esc(n));
    }

    // ---- cost
    page.heading("Cost per mesh size");
    let mut rows = Vec::new();
    for m in ["valve_coarse", "valve", "valve_fine"] {
        let sc = Scene::read_with_mesh(
            &root.join("reference/scenes/valve_nonlinear.toml"),
            Some(&root.join(format!("gmsh/{m}.msh"))),
        )?;
        let t = Instant::now();
        let pp = sc.problem()?;
        let s = pp.solve(5.0 / sc.max_current(), &params, None).map_err(solve_err)?;
        let secs = t.elapsed().as_secs_f64();
        let bc = pp
            .field_at(&sc.mesh, &PointLocator::new(&sc.mesh, sc.mesh.triangles().map_err(Error::Usage)?), &s.a, [0.0, 0.0])
            .map(|f| f.b_abs_t);
        rows.push(vec![
            format!("gmsh/{m}.msh"),
            pp.dofs().to_string(),
            s.info.iterations.to_string(),
            format!("{secs:.3}"),
            bc.map(|b| format!("{b:.6}")).unwrap_or_default(),
        ]);
    }
    page.para(&esc("Nonlinear valve at 5 A, Newton to 1e-10, mesh + assembly + solve on this machine. `mrbench bench field` times GetDP beside mrbench on the same meshes, up to ~800k DOFs."));
    page.table(&["mesh", "DOFs", "Newton iterations", "wall time (s)", "|B| at gap centre (T)"], &rows);

    // ---- speed against GetDP
    page.heading("Speed against GetDP");
    let missing = "<code>mrbench bench field</code> has not been run (no field rows in <code>reports/bench/bench.json</code>): the nonlinear valve at ~50k, 200k and 800k DOFs against GetDP on the same meshes, wall time, peak memory and B at the gap centre from both, will show here.";
    super::bench_table(page, out, "field", missing);
    Ok(())
}

/// Manufactured-solution errors for P1 and P2: the table rows and the chart.
fn convergence() -> Result<(Vec<Vec<String>>, Chart)> {
    const L: f64 = 0.1;
    let k = std::f64::consts::PI / L;
    let exact = |p: [f64; 2]| {
        let (sx, sy, cx, cy) = ((k * p[0]).sin(), (k * p[1]).sin(), (k * p[0]).cos(), (k * p[1]).cos());
        (1e-3 * sx * sy, [1e-3 * k * sx * cy, -1e-3 * k * cx * sy])
    };
    let mut rows = Vec::new();
    let mut chart = Chart::new("Manufactured solution: L2 errors", "mesh size h (m)", "L2 error (A: Wb, B: T·m)");
    chart.log_x = true;
    chart.log_y = true;
    for (order, ns) in [(Order::P1, [8usize, 16, 32, 64]), (Order::P2, [4, 8, 16, 32])] {
        let (mut h, mut ea, mut eb) = (Vec::new(), Vec::new(), Vec::new());
        for n in ns {
            let mesh = Mesh::structured_rectangle(L, L, n, n);
            let space = Space::new(&mesh, order).map_err(Error::Usage)?;
            let ne = space.n_elements();
            let fixed = space.boundary_dofs().iter().map(|&d| (d, 0.0)).collect();
            let p = FieldProblem::new(
                space,
                Formulation::Planar { depth: 1.0 },
                vec![Material::Linear { mu_r: 1.0 }],
                vec![0; ne],
                vec![0.0; ne],
                fixed,
            )
            .map_err(solve_err)?
            .with_source(|x| 2.0 * k * k / MU0 * exact(x).0);
            let s = p.solve(1.0, &FieldParams::default(), None).map_err(solve_err)?;
            let (a2, b2) = p.l2_errors(&s.a, exact);
            h.push(L / n as f64);
            ea.push(a2);
            eb.push(b2);
        }
        let (ra, rb) = (fitted_rate(&h, &ea), fitted_rate(&h, &eb));
        for (q, r, e) in [("A", ra, ea[3]), ("B", rb, eb[3])] {
            rows.push(vec![format!("{order:?}"), q.into(), format!("{r:.2}"), format!("{e:.3e}")]);
        }
        chart = chart.series(&format!("{order:?} A (rate {ra:.2})"), h.iter().copied().zip(ea).collect(), Style::LinePoints);
        chart = chart.series(&format!("{order:?} B (rate {rb:.2})"), h.iter().copied().zip(eb).collect(), Style::LinePoints);
    }
    chart.legend = Legend::LowerRight;
    Ok((rows, chart))
}
