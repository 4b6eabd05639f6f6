use super::*;

/// ∮ H·dl counter-clockwise around the rectangle [x0, x1] × [y0, y1] (m), `n` points a side
/// (midpoint rule on the piecewise-constant P1 field), A.
pub(super) fn circulation(scene: &Scene, p: &crate::field::FieldProblem, a: &[f64], rect: [f64; 4], n: usize) -> Result<f64> {
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = crate::mesh::PointLocator::new(&scene.mesh, tri);
    let [x0, x1, y0, y1] = rect;
    let corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]];
    let mut total = 0.0;
    for w in corners.windows(2) {
        let (p0, p1) = (w[0], w[1]);
        let d = [(p1[0] - p0[0]) / n as f64, (p1[1] - p0[1]) / n as f64];
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let x = [p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])];
            let f = p
                .field_at(&scene.mesh, &loc, a, x)
                .ok_or_else(|| Error::Usage(format!("Ampère loop point {x:?} is outside the mesh")))?;
            let b = [f.b_x_t, f.b_y_t];
            let (nu, _) = p.materials[p.element_material[f.element]].nu(b[0] * b[0] + b[1] * b[1]);
            total += nu * (b[0] * d[0] + b[1] * d[1]);
        }
    }
    Ok(total)
}

pub(super) fn valve_physics(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let lin = ctx.root.join("reference/scenes/valve_linear.toml");
    let params = FieldParams::default();
    // Ampère around coil_plus (x 29–34 mm, y ±10 mm) through the window's air, at 2 A
    let rect = [27e-3, 34.5e-3, -12e-3, 12e-3];
    let mut errs = Vec::new();
    for m in ["valve_coarse", "valve", "valve_fine"] {
        let scene = Scene::read_with_mesh(&lin, Some(&ctx.root.join(format!("gmsh/{m}.msh"))))?;
        let p = scene.problem()?;
        let s = p.solve(1.0, &params, None).map_err(|e| Error::solver("valve_physics", e))?;
        let ni: f64 = scene.coils.iter().filter(|c| c.group == "coil_plus").map(|c| c.turns * c.current).sum();
        let h = circulation(&scene, &p, &s.a, rect, 4000)?;
        errs.push((m, (h - ni).abs() / ni));
        if m == "valve" {
            let tol = Tolerance {
                abs: None,
                rel: Some(0.02),
                why: "the line integral of the piecewise-constant P1 H: O(h) and not monotone in h on unstructured meshes (the note lists three sizes); 2 % of N I".into(),
            };
            rows.compare("∮H·dl around coil_plus (line integral), default mesh", "A", h, ni, &tol, Source::Exact);
            // linear: W = ½ λ I (energy from the field, flux linkage from A)
            let (w, _) = p.energies(&s.a);
            let lambda = scene.flux_linkage(&p, &s.a);
            let eps = Tolerance {
                abs: None,
                rel: Some(1e3 * f64::EPSILON * (p.dofs() as f64).sqrt()),
                why: "Galerkin identity ½AᵀKA = ½FᵀA: round-off of the solve, ε·√n·1e3".into(),
            };
            rows.compare("W − ½ λ I (linear iron, 2 A)", "J", w, 0.5 * lambda * scene.max_current(), &eps, Source::Exact);
            // symmetry about y = 0 along the pole-to-pole line
            let tri = scene.mesh.triangles().map_err(Error::Usage)?;
            let loc = crate::mesh::PointLocator::new(&scene.mesh, tri);
            let (mut worst, mut step) = (0.0f64, 0.0f64);
            let mut prev: Option<(f64, f64)> = None;
            for k in 0..=30 {
                let y = 1.45e-3 * k as f64 / 30.0;
                let up = p.field_at(&scene.mesh, &loc, &s.a, [0.0, y]);
                let dn = p.field_at(&scene.mesh, &loc, &s.a, [0.0, -y]);
                if let (Some(u), Some(d)) = (up, dn) {
                    worst = worst.max((u.b_abs_t - d.b_abs_t).abs());
                    if let Some((pu, pd)) = prev {
                        step = step.max((u.b_abs_t - pu).abs()).max((d.b_abs_t - pd).abs());
                    }
                    prev = Some((u.b_abs_t, d.b_abs_t));
                }
            }
            let sym = Tolerance {
                abs: Some(step),
                rel: None,
                why: "the mesh is unstructured, so the symmetry holds to the resolution of P1 B: the largest jump between neighbouring samples (0.05 mm apart) on either half".into(),
            };
            rows.compare("max | |B(0, y)| − |B(0, −y)| | across the gap", "T", worst, 0.0, &sym, Source::Exact);
        }
    }
    // the discrete Ampère law around the same rectangle: exact for the Galerkin solution up
    // to the Newton residual (‖R‖ ≤ 1e-10‖F‖ summed over the region's DOFs)
    let scene = Scene::read(&lin)?;
    let p = scene.problem()?;
    let s = p.solve(1.0, &params, None).map_err(|e| Error::solver("valve_physics", e))?;
    let inside = |x: [f64; 2]| x[0] > rect[0] && x[0] < rect[1] && x[1] > rect[2] && x[1] < rect[3];
    let (circ, enclosed) = p.weak_circulation(&s.a, 1.0, inside);
    let depth = match scene.formulation {
        crate::field::Formulation::Planar { depth } => depth,
        crate::field::Formulation::Axisymmetric => 1.0,
    };
    let m = p.space.coords.iter().filter(|c| inside(**c)).count() as f64;
    let weak = Tolerance {
        abs: Some(1e-9 * enclosed.abs() * m.sqrt()),
        rel: None,
        why: "Galerkin: Σ_inside R_i ≤ √m ‖R‖ ≤ √m·1e-10‖F‖ (and ‖F‖ ≤ 10·N I·depth here)".into(),
    };
    rows.compare(
        "discrete ∮H·dl − N I around coil_plus (weak form), per metre of depth",
        "A",
        (circ - enclosed) / depth,
        0.0,
        &weak,
        Source::Exact,
    );
    rows.notes.push(format!(
        "Ampère relative errors: {}",
        errs.iter().map(|(m, e)| format!("{m} {e:.2e}")).collect::<Vec<_>>().join(", ")
    ));
    // nonlinear: energy positive and increasing with current
    let nl = Scene::read(&ctx.root.join("reference/scenes/valve_nonlinear.toml"))?;
    let p = nl.problem()?;
    let mut last_w = 0.0;
    let mut first_w = None;
    let mut worst_drop: f64 = 0.0;
    let mut start: Option<Vec<f64>> = None;
    for i in [1.0, 2.0, 4.0, 6.0, 8.0, 10.0] {
        let s = p.solve(i / nl.max_current(), &params, start.as_deref()).map_err(|e| Error::solver("valve_physics", e))?;
        let (w, _) = p.energies(&s.a);
        worst_drop = worst_drop.max(last_w - w);
        first_w.get_or_insert(w);
        last_w = w;
        start = Some(s.a);
    }
    let zero = Tolerance { abs: Some(0.0), rel: None, why: "energy is positive and strictly increasing in |I|".into() };
    rows.compare("largest energy decrease over 1…10 A (nonlinear)", "J", worst_drop.max(0.0), 0.0, &zero, Source::Exact);
    rows.positive("energy at 1 A (nonlinear)", "J", first_w.unwrap_or(f64::NAN), "energy is positive", Source::Exact);
    Ok(())
}
