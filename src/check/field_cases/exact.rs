use super::*;

/// The three sizes of a gmsh reference mesh (coarse, default, fine) and their nominal h ratio.
pub(super) const SIZES: [(&str, f64); 3] = [("_coarse", 2.0), ("", 1.0), ("_fine", 0.5)];

pub(super) fn disc_problem(
    ctx: &Ctx,
    suffix: &str,
    mu_r: f64,
    current: f64,
    outer: impl Fn([f64; 2]) -> f64,
) -> Result<(crate::field::FieldProblem, crate::mesh::Mesh)> {
    use crate::fem::{Order, Space};
    use crate::field::{FieldProblem, Formulation, Material};
    let path = ctx.root.join(format!("gmsh/cylinder{suffix}.msh"));
    let mesh = crate::mesh::read_msh(&path, crate::mesh::ReadOptions::default())?;
    let space = Space::new(&mesh, Order::P1).map_err(|e| Error::input(&path, e))?;
    let tag = |n: &str| {
        mesh.groups
            .iter()
            .find(|g| g.name.as_deref() == Some(n))
            .map(|g| g.tag)
            .ok_or_else(|| Error::input(&path, format!("no group {n}")))
    };
    let (disc, outer_tag) = (tag("disc")?, tag("outer")?);
    let ne = space.n_elements();
    let area: f64 = (0..ne).filter(|&e| space.physical[e] == disc).map(|e| space.area(e)).sum();
    let mats: Vec<usize> = (0..ne).map(|e| usize::from(space.physical[e] == disc)).collect();
    // the current spread over the meshed (polygonal) disc, so that the total is exactly I
    let j: Vec<f64> = (0..ne).map(|e| if space.physical[e] == disc { current / area } else { 0.0 }).collect();
    let fixed = space.group_dofs(&mesh, outer_tag).into_iter().map(|d| (d, outer(space.coords[d as usize]))).collect();
    let p = FieldProblem::new(
        space,
        Formulation::Planar { depth: 1.0 },
        vec![Material::Linear { mu_r: 1.0 }, Material::Linear { mu_r }],
        mats,
        j,
        fixed,
    )
    .map_err(|e| Error::solver("disc_problem", e))?;
    Ok((p, mesh))
}

pub(super) fn rate_rows(rows: &mut Rows, name: &str, h: &[f64], errs: &[f64], id: &str, min_rate: f64, why_rate: &str) {
    let rate = crate::check::fitted_rate(h, errs);
    // a name that says what it is fitted over keeps it; otherwise the three meshes
    let quantity = if name.contains(" against ") {
        format!("{name}: fitted rate")
    } else {
        format!("{name}: fitted convergence rate over 3 meshes")
    };
    rows.at_least(&quantity, "1", rate, min_rate, why_rate, Source::Exact);
    rows.notes.push(format!("{id}: {name} errors {}", errs.iter().map(|e| format!("{e:.3e}")).collect::<Vec<_>>().join(", ")));
}

pub(super) fn cylinder_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let (a, r_out, mu_r, b0) = (5e-3, 50e-3, 100.0, 0.1);
    let (nu0, nu1) = (1.0, 1.0 / mu_r); // only their ratio enters
    // A = (C r + D/r) sin θ outside, E r sin θ inside, A = B0 y on r = R (module doc of gmsh/cylinder.geo)
    let c = b0 * r_out / ((r_out - a * a / r_out) + (a * a / r_out) * 2.0 * nu0 / (nu0 + nu1));
    let e_in = 2.0 * nu0 * c / (nu0 + nu1);
    let (mut h, mut errs) = (Vec::new(), Vec::new());
    for (suffix, scale) in SIZES {
        let (p, _) = disc_problem(ctx, suffix, mu_r, 0.0, |x| b0 * x[1])?;
        let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("cylinder_exact", e))?;
        let mut worst: f64 = 0.0;
        for (e, b) in p.element_b(&s.a).iter().enumerate() {
            if p.element_material[e] == 1 {
                worst = worst.max((b[0] - e_in).hypot(b[1]) / e_in);
            }
        }
        h.push(scale);
        errs.push(worst);
    }
    let tol = Tolerance {
        abs: None,
        rel: Some(0.02),
        why: "P1 on a polygonal disc (h = a/10): B piecewise constant, O(h) error".into(),
    };
    let (p, _) = disc_problem(ctx, "", mu_r, 0.0, |x| b0 * x[1])?;
    let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("cylinder_exact", e))?;
    let (mut bx, mut w) = (0.0, 0.0);
    for (e, b) in p.element_b(&s.a).iter().enumerate() {
        if p.element_material[e] == 1 {
            bx += b[0] * p.space.area(e);
            w += p.space.area(e);
        }
    }
    rows.compare("mean B_x inside the disc, default mesh", "T", bx / w, e_in, &tol, Source::Exact);
    rows.notes.push(format!(
        "cylinder: exact interior B = {e_in:.6} T ({:.4} B0; unbounded domain: 2μr/(μr+1) = {:.4})",
        e_in / b0,
        2.0 * mu_r / (mu_r + 1.0)
    ));
    rate_rows(
        rows,
        "max |B − B_exact|/B_exact inside",
        &h,
        &errs,
        "cylinder",
        0.8,
        "P1: B converges at rate 1 (0.8 allows for the fit over three unstructured meshes)",
    );
    Ok(())
}

/// A disc of radius a magnetised uniformly (B = μ0μr(H + H_c)) inside a circle of radius b
/// where A = 0: with A = B r sin(θ − α) inside (uniform B along the magnetisation α) and
/// A = (C r + D/r) sin(θ − α) outside, A(b) = 0 and the continuity of A and of H_θ at r = a
/// give B = μ0 H_c / (1/μr + (b² + a²)/(b² − a²)); for b → ∞, μ0 μr H_c/(μr + 1).
pub(super) fn magnet_disc_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let (a, b_out) = (5e-3, 50e-3);
    let scene_path = ctx.root.join("reference/scenes/magnet_disc.toml");
    let base = Scene::read(&scene_path)?;
    let magnet = base.materials.iter().find(|m| m.is_magnet()).ok_or_else(|| Error::input(&scene_path, "no magnet"))?;
    let Material::Linear { mu_r } = magnet.material else {
        return Err(Error::input(&scene_path, "the magnet's recoil law must be linear"));
    };
    let hc = magnet.coercivity;
    let hn = hc[0].hypot(hc[1]);
    let b_in = MU0 * hn / (1.0 / mu_r + (b_out * b_out + a * a) / (b_out * b_out - a * a));
    let exact = [b_in * hc[0] / hn, b_in * hc[1] / hn];
    let inside = |sc: &Scene, p: &crate::field::FieldProblem, e: usize| sc.materials[p.element_material[e]].is_magnet();
    let (mut h, mut errs) = (Vec::new(), Vec::new());
    let mut mean = [0.0; 2];
    for (suffix, scale) in SIZES {
        let sc = Scene::read_with_mesh(&scene_path, Some(&ctx.root.join(format!("gmsh/cylinder{suffix}.msh"))))?;
        let p = sc.problem()?;
        let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("magnet_disc_exact", e))?;
        // The L2 error over the magnet (P1: O(h)); the largest element error is not a norm
        // with a rate here, the polygonal disc's corners making B weakly singular next to them.
        let (mut e2, mut sum, mut w) = (0.0, [0.0; 2], 0.0);
        for (e, bb) in p.element_b(&s.a).iter().enumerate() {
            if inside(&sc, &p, e) {
                let ar = p.space.area(e);
                e2 += ar * ((bb[0] - exact[0]).powi(2) + (bb[1] - exact[1]).powi(2));
                (sum[0], sum[1], w) = (sum[0] + bb[0] * ar, sum[1] + bb[1] * ar, w + ar);
            }
        }
        if suffix.is_empty() {
            mean = [sum[0] / w, sum[1] / w];
        }
        h.push(scale);
        errs.push((e2 / w).sqrt() / b_in);
    }
    let tol = Tolerance {
        abs: None,
        rel: Some(0.02),
        why: "P1 on a polygonal disc (h = a/10): B piecewise constant, O(h) error".into(),
    };
    let along = (mean[0] * hc[0] + mean[1] * hc[1]) / hn;
    rows.compare("mean B along the magnetisation inside the disc, default mesh", "T", along, b_in, &tol, Source::Exact);
    let across = (mean[1] * hc[0] - mean[0] * hc[1]) / hn;
    let tol_across = Tolerance {
        abs: Some(0.02 * b_in),
        rel: None,
        why: "the exact B has no component across the magnetisation; the polygonal disc's, O(h)".into(),
    };
    rows.compare("mean B across the magnetisation inside the disc, default mesh", "T", across, 0.0, &tol_across, Source::Exact);
    rows.notes.push(format!(
        "magnet_disc: exact interior B = {b_in:.6} T along {:.1}° (unbounded domain: μ0μrHc/(μr+1) = {:.6} T)",
        hc[1].atan2(hc[0]).to_degrees(),
        MU0 * mu_r * hn / (mu_r + 1.0)
    ));
    rate_rows(
        rows,
        "‖B − B_exact‖_L2/(B_exact √area) over the magnet",
        &h,
        &errs,
        "magnet_disc",
        0.8,
        "P1: B converges at rate 1 (0.8 allows for the fit over three unstructured meshes)",
    );
    Ok(())
}

pub(super) fn coax_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let (a, r_out, current) = (5e-3, 50e-3, 100.0);
    let exact = |r: f64| {
        if r < a {
            MU0 * current * r / (2.0 * std::f64::consts::PI * a * a)
        } else {
            MU0 * current / (2.0 * std::f64::consts::PI * r)
        }
    };
    let b_a = exact(a);
    let (mut h, mut errs) = (Vec::new(), Vec::new());
    for (suffix, scale) in SIZES {
        let (p, _) = disc_problem(ctx, suffix, 1.0, current, |_| 0.0)?;
        let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("coax_exact", e))?;
        let mut worst: f64 = 0.0;
        // how much the exact field varies across each element: h_e·|dB/dr| (|dB/dr| = B/r
        // on either side of r = a); the P1 field is constant per element, so its error is
        // of that size
        let mut spread: f64 = 0.0;
        let mut ratio: f64 = 0.0;
        for (e, b) in p.element_b(&s.a).iter().enumerate() {
            let c = p.space.maps[e].point([1.0 / 3.0, 1.0 / 3.0]);
            let r = c[0].hypot(c[1]);
            if r < 0.9 * a || (r > 1.1 * a && r < 0.9 * r_out) {
                let err = (b[0].hypot(b[1]) - exact(r)).abs();
                let he = (2.0 * p.space.area(e)).sqrt();
                let var = he * exact(r) / r;
                worst = worst.max(err / b_a);
                spread = spread.max(var);
                ratio = ratio.max(err / var);
            }
        }
        h.push(scale);
        errs.push(worst);
        if suffix.is_empty() {
            let tol = Tolerance { abs: Some(1.0), rel: None, why: "P1 B is constant per element: its error is at most about the exact field's variation across the element, h_e |dB/dr|".into() };
            rows.compare(
                "max over elements of ||B| − B_exact| / (h_e |dB/dr|), default mesh",
                "1",
                ratio,
                0.0,
                &tol,
                Source::Exact,
            );
            rows.notes.push(format!("coax: largest h_e |dB/dr| {spread:.3e} T, B(a) {b_a:.3e} T"));
        }
    }
    rate_rows(
        rows,
        "max ||B| − B_exact|/B(a)",
        &h,
        &errs,
        "coax",
        0.8,
        "P1: B converges at rate 1 (0.8 allows for the fit over three unstructured meshes)",
    );
    Ok(())
}
