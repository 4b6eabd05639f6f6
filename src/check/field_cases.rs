//! Validation cases of the field solver against GetDP on the same mesh and scene.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::{Error, Result};
use crate::field::getdp::{read_node_table, read_triangle_b};
use crate::field::scene::Scene;
use crate::field::{FieldParams, Material};
use crate::reference::Tolerance;
use crate::units::MU0;

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "field/valve_linear_1A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 1 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_1A"),
        },
        Case {
            name: "field/valve_linear_2A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 2 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_2A"),
        },
        Case {
            name: "field/valve_linear_3A_getdp",
            family: Family::Field,
            description: "Linear valve scene at 3 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_linear_3A"),
        },
        Case {
            name: "field/valve_nonlinear_2A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 2 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_2A"),
        },
        Case {
            name: "field/valve_nonlinear_5A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 5 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A"),
        },
        Case {
            name: "field/valve_nonlinear_10A_getdp",
            family: Family::Field,
            description: "Nonlinear valve scene at 10 A (pole tips near saturation) against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_10A"),
        },
        Case {
            name: "field/valve_mrf_1A_getdp",
            family: Family::Field,
            description: "The `mrbench valve` scene (nonlinear steel and MR fluid) at 1 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_mrf_1A"),
        },
        Case {
            name: "field/valve_mrf_3A_getdp",
            family: Family::Field,
            description: "The `mrbench valve` scene (nonlinear steel and MR fluid) at 3 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_mrf_3A"),
        },
        Case {
            name: "field/valve_mrf_8A_getdp",
            family: Family::Field,
            description: "The `mrbench valve` scene (nonlinear steel and MR fluid) at 8 A against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_mrf_8A"),
        },
        Case {
            name: "field/valve_nonlinear_5A_coarse_getdp",
            family: Family::Field,
            description: "Nonlinear valve at 5 A on the coarse mesh against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A_coarse"),
        },
        Case {
            name: "field/valve_nonlinear_5A_fine_getdp",
            family: Family::Field,
            description: "Nonlinear valve at 5 A on the fine mesh against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/valve_nonlinear_5A_fine"),
        },
        Case {
            name: "field/sphere_axi_getdp",
            family: Family::Field,
            description: "Axisymmetric: the sphere in a uniform field (linear, no coil) against GetDP on the same mesh: A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/sphere_axi"),
        },
        Case {
            name: "field/c_core_open_getdp",
            family: Family::Field,
            description: "The C-core with the open (asymptotic) boundary against GetDP on the same mesh (the boundary term exported as a Galerkin term): A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/c_core_open"),
        },
        Case {
            name: "field/magnet_disc_exact",
            family: Family::Field,
            description: "A permanent-magnet disc (μr = 1.045, H_c = 883 310 A/m at 30°) inside a circular A = 0 boundary (reference/scenes/magnet_disc.toml on gmsh/cylinder*.msh): the uniform B inside against the exact solution on three meshes, with its convergence rate.",
            run: magnet_disc_exact,
        },
        Case {
            name: "field/magnet_disc_getdp",
            family: Family::Field,
            description: "The permanent-magnet disc against GetDP on the same mesh (the magnet exported as the Galerkin term −∫ H_c·curl a'): A node by node, B element by element.",
            run: |c, r| against_getdp(c, r, "getdp/magnet_disc"),
        },
        Case {
            name: "field/cylinder_exact",
            family: Family::Field,
            description: "A μr = 100 disc in a uniform field inside a circular Dirichlet boundary (gmsh/cylinder*.msh): the uniform B inside against the exact solution on three meshes, with its convergence rate.",
            run: cylinder_exact,
        },
        Case {
            name: "field/coax_exact",
            family: Family::Field,
            description: "The disc carrying 100 A (coaxial conductor, return at the outer circle): B_φ = μ0 I r / 2π a² inside and μ0 I / 2π r outside, on three meshes, with its convergence rate.",
            run: coax_exact,
        },
        Case {
            name: "field/c_core_exact",
            family: Family::Field,
            description: "A C-core with one narrow gap (gmsh/c_core.geo, open boundary on a 75 mm disc): the gap-centre B against μ0 N I / g with the core's own MMF drop, its 1/μr law, the fringing of the gap-mean B shrinking with g, and the pull on the pole faces by the weighted stress tensor against virtual work and B² A_pole / 2μ0.",
            run: c_core_exact,
        },
        Case {
            name: "field/sphere_axi_exact",
            family: Family::Field,
            description: "Axisymmetric: a μr = 100 sphere in a uniform axial field (reference/scenes/sphere_axi.toml, A_φ = B0 r/2 on the box) against the exact solution of the same finite problem, H_in → 3H0/(μr + 2): L2 errors of A and B on three meshes with their fitted rates, and the mean B inside.",
            run: sphere_axi_exact,
        },
        Case {
            name: "field/valve_physics",
            family: Family::Field,
            description: "Invariants of the valve field: Ampère's law ∮H·dl = N I around a coil side on three mesh sizes (converging), W = ½λI for linear iron, B(y) = B(−y) about the gap mid-plane, energy rising with current for nonlinear iron.",
            run: valve_physics,
        },
    ]
}

/// max |A − A_GetDP| over GetDP's `node value` rows (nodes numbered 1..n in mesh order, as
/// the MSH 2.2 writer does); a node no triangle uses is an error naming `file`.
fn max_node_difference(p: &crate::field::FieldProblem, a: &[f64], table: &[(usize, f64)], file: &std::path::Path) -> Result<f64> {
    let mut d: f64 = 0.0;
    for &(k, v) in table {
        let dof = p.space.node_dof.get(k.wrapping_sub(1)).copied().unwrap_or(u32::MAX);
        if dof == u32::MAX {
            return Err(Error::input(file, format!("node {k} is not a node of the triangles")));
        }
        d = d.max((a[dof as usize] - v).abs());
    }
    Ok(d)
}

fn against_getdp(ctx: &Ctx, rows: &mut Rows, id: &str) -> Result<()> {
    let rec = fresh_record(&ctx.root, id)?;
    let scene_rel = rec.record.inputs.first().map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no inputs"))?;
    let (current, _) = rec.value("current_A")?;
    let mesh_rel = rec.record.inputs.get(1).map(|f| f.path.clone()).ok_or_else(|| Error::input(&rec.path, "no mesh input"))?;
    let scene = Scene::read_with_mesh(&ctx.root.join(&scene_rel), Some(&ctx.root.join(&mesh_rel)))?;
    let p = scene.problem()?;
    let scale = if scene.max_current() > 0.0 { current / scene.max_current() } else { 1.0 };
    let s = p.solve(scale, &FieldParams::default(), None).map_err(|e| Error::solver(id, e))?;
    let dir = ctx.root.join("reference").join(id);
    let a_ref = read_node_table(&dir.join("a.txt"))?;
    if a_ref.len() != scene.mesh.nodes.len() {
        return Err(Error::input(dir.join("a.txt"), format!("{} nodes, the mesh has {}", a_ref.len(), scene.mesh.nodes.len())));
    }
    let amax = a_ref.iter().fold(0.0f64, |m, v| m.max(v.1.abs()));
    let da = max_node_difference(&p, &s.a, &a_ref, &dir.join("a.txt"))?;
    let b_ref = read_triangle_b(&dir.join("b.txt"), &scene.mesh)?;
    let ours = p.element_b(&s.a);
    let bmax = b_ref.iter().fold(0.0f64, |m, v| m.max(v.1[0].hypot(v.1[1])));
    let db = b_ref.iter().fold(0.0f64, |m, &(e, b)| m.max((ours[e][0] - b[0]).hypot(ours[e][1] - b[1])));
    let why = "issue #3: P1 agrees with GetDP to 1e-8 of max |A| (max |B|); both solve the same discrete system \
               (same mesh, one-point rule, same ν(B²) table), so only the direct solvers' round-off and, when \
               nonlinear, the two Newton loops' 1e-10 stopping points separate them";
    if ctx.live && crate::reference::installed("getdp") {
        // re-run GetDP on the scene now (the recipe, into a temporary folder) and hold
        // mrbench to the fresh output as well
        let recipe = crate::reference::recipes()
            .into_iter()
            .find(|r| r.id == id)
            .ok_or_else(|| Error::Usage(format!("no recipe {id}")))?;
        let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
        let made = (recipe.run)(&ctx.root, tmp.path())?;
        let fresh = made
            .outputs
            .iter()
            .find(|(_, dest)| dest.ends_with("a.txt"))
            .map(|(p, _)| p.clone())
            .ok_or_else(|| Error::Usage(format!("{id}: the recipe made no a.txt")))?;
        let dl = max_node_difference(&p, &s.a, &read_node_table(&fresh)?, &fresh)?;
        let why_live = "as against the record: the same discrete problem, solved by GetDP now";
        rows.compare(
            "max |A − A_GetDP,live| over nodes",
            "Wb/m",
            dl,
            0.0,
            &Tolerance { abs: Some(1e-8 * amax), rel: None, why: why_live.into() },
            Source::Live("getdp".into()),
        );
    }
    let src = Source::Record(id.to_string());
    rows.compare(
        "max |A − A_GetDP| over nodes",
        "Wb/m",
        da,
        0.0,
        &Tolerance { abs: Some(1e-8 * amax), rel: None, why: why.into() },
        src.clone(),
    );
    rows.compare(
        "max |B − B_GetDP| over elements",
        "T",
        db,
        0.0,
        &Tolerance { abs: Some(1e-8 * bmax), rel: None, why: why.into() },
        src.clone(),
    );
    // The global quantities GetDP integrated itself (field::getdp::Globals), where recorded.
    let global = |f: &str| -> Result<Option<f64>> {
        let path = dir.join(f);
        if !rec.record.outputs.iter().any(|o| o.path.ends_with(f)) {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let v = text.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok());
        v.map(Some).ok_or_else(|| Error::input(&path, "expected a GetDP OnGlobal table line: 0 <value>"))
    };
    let why_global = "issue #3: flux linkage and energy agree with GetDP's own integrals of its field like A and B (1e-8; the same one-point rule on the same mesh)";
    if let Some(lambda) = global("linkage.txt")? {
        let ours = scene.flux_linkage(&p, &s.a);
        let tol = Tolerance { abs: None, rel: Some(1e-8), why: why_global.into() };
        rows.compare("flux linkage of the coils, λ = Σ (N/S)(I/I_max) ∫ A dV", "Wb", ours, lambda, &tol, src.clone());
    }
    if let Some(w) = global("energy.txt")? {
        let w = w + global("energy_open.txt")?.unwrap_or(0.0);
        let (ours, _) = p.energies(&s.a);
        let tol = Tolerance { abs: None, rel: Some(1e-8), why: why_global.into() };
        rows.compare("stored energy ½∫ν|B|² dV (linear)", "J", ours, w, &tol, src);
    } else if let (crate::field::Formulation::Planar { depth }, 1) = (p.formulation, p.points_per_element()) {
        // Nonlinear (or with magnets, whose H_c term GetDP's energy.txt would not count): GetDP
        // cannot integrate its ν(B²) table, so the energy ∫ w(B) dV of its
        // field (b.txt, one value per element: P1 with the one-point rule) is taken with
        // mrbench's w, on the same rule as mrbench's own.
        let theirs: f64 = b_ref
            .iter()
            .map(|&(e, b)| p.space.area(e) * depth * p.materials[p.element_material[e]].energy_density(b[0] * b[0] + b[1] * b[1]))
            .sum();
        let (ours, _) = p.energies(&s.a);
        let tol = Tolerance {
            abs: None,
            rel: Some(1e-8),
            why: "issue #3: the energy ∫∫H dB of GetDP's field (its B per element, mrbench's w(B)) against mrbench's, like B"
                .into(),
        };
        rows.compare("stored energy ∫ w(B) dV of GetDP's B per element", "J", ours, theirs, &tol, src);
    }
    Ok(())
}

/// ∮ H·dl counter-clockwise around the rectangle [x0, x1] × [y0, y1] (m), `n` points a side
/// (midpoint rule on the piecewise-constant P1 field), A.
fn circulation(scene: &Scene, p: &crate::field::FieldProblem, a: &[f64], rect: [f64; 4], n: usize) -> Result<f64> {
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

fn valve_physics(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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
    rows.at_least(
        "energy at 1 A (nonlinear)",
        "J",
        first_w.unwrap_or(f64::NAN),
        f64::MIN_POSITIVE,
        "energy is positive",
        Source::Exact,
    );
    Ok(())
}

/// The three sizes of a gmsh reference mesh (coarse, default, fine) and their nominal h ratio.
const SIZES: [(&str, f64); 3] = [("_coarse", 2.0), ("", 1.0), ("_fine", 0.5)];

fn disc_problem(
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

fn rate_rows(rows: &mut Rows, name: &str, h: &[f64], errs: &[f64], id: &str, min_rate: f64, why_rate: &str) {
    let rate = super::fitted_rate(h, errs);
    // a name that says what it is fitted over keeps it; otherwise the three meshes
    let quantity = if name.contains(" against ") {
        format!("{name}: fitted rate")
    } else {
        format!("{name}: fitted convergence rate over 3 meshes")
    };
    rows.at_least(&quantity, "1", rate, min_rate, why_rate, Source::Exact);
    rows.notes.push(format!("{id}: {name} errors {}", errs.iter().map(|e| format!("{e:.3e}")).collect::<Vec<_>>().join(", ")));
}

fn cylinder_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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
fn magnet_disc_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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

fn coax_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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

/// The C-core scene on `mesh` (gmsh/…) with the iron at `mu_r`: (scene, problem, solution).
fn c_core(ctx: &Ctx, mesh: &str, mu_r: f64) -> Result<(Scene, crate::field::FieldProblem, Vec<f64>)> {
    let scene =
        Scene::read_with_mesh(&ctx.root.join("reference/scenes/c_core.toml"), Some(&ctx.root.join(format!("gmsh/{mesh}.msh"))))?;
    let mut p = scene.problem()?;
    let iron = scene.materials.iter().position(|m| m.name == "iron").ok_or_else(|| Error::Usage("c_core: no iron".into()))?;
    p.materials[iron] = crate::field::Material::Linear { mu_r };
    let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver(format!("c_core {mesh}"), e))?;
    Ok((scene, p, s.a))
}

fn c_core_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    use crate::mesh::PointLocator;
    let (w, t, depth, ni) = (10e-3, 10e-3, 0.02, 100.0);
    let at = |scene: &Scene, p: &crate::field::FieldProblem, a: &[f64], x: [f64; 2]| -> Result<[f64; 2]> {
        let tri = scene.mesh.triangles().map_err(Error::Usage)?;
        let loc = PointLocator::new(&scene.mesh, tri);
        let f = p.field_at(&scene.mesh, &loc, a, x).ok_or_else(|| Error::Usage(format!("c_core: {x:?} outside the mesh")))?;
        Ok([f.b_x_t, f.b_y_t])
    };
    let flux = |scene: &Scene, p: &crate::field::FieldProblem, a: &[f64], x0: [f64; 2], x1: [f64; 2]| -> Result<f64> {
        let tri = scene.mesh.triangles().map_err(Error::Usage)?;
        let loc = PointLocator::new(&scene.mesh, tri);
        p.flux_through(&loc, a, x0, x1).ok_or_else(|| Error::Usage("c_core: flux line outside the mesh".into()))
    };
    let g = 1e-3;
    let ideal = MU0 * ni / g;
    let centre = [20e-3, 0.5 * g];
    // 1. the core's MMF drop: B_c = μ0 (N I − Σ_k Φ_k l_k / (μ0 μr t depth)) / g, with the
    //    flux Φ_k of each side of the core measured across its middle and l_k its length on
    //    the 40 × (40 + g) mm centre line
    let mu_r = 1e4;
    let (scene, p, a) = c_core(ctx, "c_core", mu_r)?;
    let bc = at(&scene, &p, &a, centre)?[1];
    let sides = [
        ([15e-3, -7.5e-3], [25e-3, -7.5e-3], 20e-3),       // right leg, below the gap
        ([15e-3, g + 7.5e-3], [25e-3, g + 7.5e-3], 20e-3), // right leg, above
        ([0.0, g + 15e-3], [0.0, g + 25e-3], 40e-3),       // top yoke
        ([-25e-3, -7.5e-3], [-15e-3, -7.5e-3], 40e-3 + g), // left leg
        ([0.0, -25e-3], [0.0, -15e-3], 40e-3),             // bottom yoke
    ];
    let mut mmf = 0.0;
    let mut fluxes = Vec::new();
    for (x0, x1, l) in sides {
        let phi = flux(&scene, &p, &a, x0, x1)?.abs();
        fluxes.push(phi);
        mmf += phi / (MU0 * mu_r * t * depth) * l;
    }
    let predicted = MU0 * (ni - mmf) / g;
    // the centre line is the mean path only to within the legs' thickness: at each of the
    // four corners flux takes a path between the inner and the outer one, ±t/2 on each of the
    // corner's two sides, so ±4t/l_mean (l_mean = 160 mm) of the MMF drop
    let corner = 4.0 * t / 160e-3 * MU0 * mmf / g;
    rows.compare(
        "gap-centre B, μr = 1e4, against μ0(NI − core MMF)/g",
        "T",
        bc,
        predicted,
        &Tolerance {
            abs: Some(corner),
            rel: None,
            why: "the core's MMF from its measured side fluxes along the leg centre lines, which are the mean path to ±4t/l_mean (t = 10 mm at four corners, l_mean = 160 mm) of that drop; the centre's fringing, ~exp(−π w/2g), and the mesh error are far below".into(),
        },
        Source::Exact,
    );
    rows.notes.push(format!(
        "c_core: B_c {bc:.6} T at μr 1e4, μ0NI/g {ideal:.6} T, core MMF {:.3} % of NI; side fluxes {} Wb; fringing factor Φ_leg/(B_c w depth) {:.3}",
        100.0 * mmf / ni,
        fluxes.iter().map(|f| format!("{f:.3e}")).collect::<Vec<_>>().join(", "),
        fluxes[0] / (bc * w * depth)
    ));
    // 2. the 1/μr law and the ideal limit
    let (mut inv, mut dev) = (Vec::new(), Vec::new());
    let (s8, p8, a8) = c_core(ctx, "c_core", 1e8)?;
    let b_inf = at(&s8, &p8, &a8, centre)?[1];
    for m in [1e3, 1e4, 1e5] {
        let (s, p, a) = c_core(ctx, "c_core", m)?;
        inv.push(1.0 / m);
        dev.push(b_inf / at(&s, &p, &a, centre)?[1] - 1.0);
    }
    rate_rows(
        rows,
        "B_c(∞)/B_c(μr) − 1 against 1/μr (μr = 1e3, 1e4, 1e5)",
        &inv,
        &dev,
        "c_core",
        0.95,
        "a linear magnetic circuit: the core's reluctance l/(μ0 μr A) adds to the gap's, so the deviation is ∝ 1/μr (rate 1)",
    );
    let mut b_mesh = Vec::new();
    for m in ["c_core_coarse", "c_core", "c_core_fine"] {
        let (s, p, a) = c_core(ctx, m, 1e8)?;
        b_mesh.push(at(&s, &p, &a, centre)?[1]);
    }
    let mesh_spread = (b_mesh[1] - b_mesh[2]).abs().max((b_mesh[0] - b_mesh[2]).abs());
    let iron_inf = 0.25 / (1e8 * g); // the core's share at μr = 1e8 (λ ≤ 0.25 m from case 1)
    rows.compare(
        "gap-centre B, μr = 1e8, against μ0 N I / g",
        "T",
        b_inf,
        ideal,
        &Tolerance {
            abs: Some(ideal * iron_inf + mesh_spread),
            rel: None,
            why: "the core's MMF at μr = 1e8 (< 0.25 m·/μr g) and the mesh error, bounded by the spread of the coarse, default and fine meshes".into(),
        },
        Source::Exact,
    );
    rows.notes.push(format!(
        "c_core: B_c(μr = 1e8) on coarse/default/fine {} T; μ0NI/g {ideal:.6} T",
        b_mesh.iter().map(|b| format!("{b:.7}")).collect::<Vec<_>>().join(", ")
    ));
    // 3. fringing: the gap-mean B over the pole width (flux through the mid-gap line across
    //    the pole face / w) falls short of the centre value by a share that shrinks with g;
    //    and the pull on core_upper by the stress tensor against B_c² w depth / 2μ0
    let (mut gs, mut short, mut excess) = (Vec::new(), Vec::new(), Vec::new());
    let mut f_at_1mm = 0.0;
    for (m, gm) in [("c_core_g05", 0.5e-3), ("c_core", 1e-3), ("c_core_g2", 2e-3)] {
        let (s, p, a) = c_core(ctx, m, mu_r)?;
        let b = at(&s, &p, &a, [20e-3, 0.5 * gm])?[1];
        let mean = flux(&s, &p, &a, [15e-3, 0.5 * gm], [25e-3, 0.5 * gm])?.abs() / (w * depth);
        let f = s.forces(&p, &a, 1.0)?[0].1.f_y_n;
        let f_ideal = b * b * w * depth / (2.0 * MU0);
        gs.push(gm);
        short.push(1.0 - mean / b);
        excess.push(-f / f_ideal - 1.0);
        if m == "c_core" {
            f_at_1mm = -f;
        }
    }
    rate_rows(
        rows,
        "1 − (gap-mean B over the pole width)/B_c against g (0.5, 1, 2 mm)",
        &gs,
        &short,
        "c_core",
        0.8,
        "the fringing zone at each pole edge is a few g wide, so the mean over w falls short by O(g/w) (rate 1; the log of the edge singularity lowers the fit)",
    );
    rate_rows(
        rows,
        "F/(B_c² w depth/2μ0) − 1 against g (0.5, 1, 2 mm)",
        &gs,
        &excess,
        "c_core",
        0.8,
        "the fringe field at the pole edges adds pull in proportion to its O(g/w) share of the flux (rate 1)",
    );
    // 4. virtual work: the pull is −dW'/dg at constant current (core_upper moved by δ is the
    //    core with gap g + δ), by the central difference over g = 0.9 and 1.1 mm, on each of
    //    three mesh sizes: the stress tensor and virtual work converge to one force
    let (mut hs, mut diffs, mut pairs) = (Vec::new(), Vec::new(), Vec::new());
    for (suffix, h) in SIZES {
        let mut co = Vec::new();
        for m in [format!("c_core_g09{suffix}"), format!("c_core_g11{suffix}")] {
            let (_, p, a) = c_core(ctx, &m, mu_r)?;
            co.push(p.energies(&a).1);
        }
        // for W' = C/g the central difference is C/(g² − δ²): divide that out
        let f_vw = -(co[1] - co[0]) / 0.2e-3 * (1.0 - 0.1f64.powi(2));
        let (s, p, a) = c_core(ctx, &format!("c_core{suffix}"), mu_r)?;
        let f_mst = -s.forces(&p, &a, 1.0)?[0].1.f_y_n;
        hs.push(h);
        diffs.push((f_mst - f_vw).abs() / f_vw);
        pairs.push((f_mst, f_vw));
    }
    // what is not C/g in W' (the fringe permeance, its share the force excess at 1 mm) keeps
    // a central-difference error of (δ/g)² times that share
    let fd = 0.1f64.powi(2) * excess[1];
    rows.compare(
        "pull on core_upper: weighted stress tensor against −dW'/dg (virtual work), fine mesh",
        "N",
        pairs[2].0,
        pairs[2].1,
        &Tolerance {
            abs: None,
            rel: Some(diffs[1] + fd),
            why: "both converge to one force: at most their difference on the next coarser mesh (it falls with h, rate below) plus the central difference's (δ/g)² on the non-1/g (fringing) part of W', δ/g = 0.1".into(),
        },
        Source::Exact,
    );
    rate_rows(
        rows,
        "|F_stress − F_virtual work|/F",
        &hs,
        &diffs,
        "c_core",
        0.8,
        "the stress tensor on one layer of P1 elements converges at O(h) (co-energy at O(h²))",
    );
    rows.notes.push(format!(
        "c_core: pull (stress tensor, virtual work) N on coarse/default/fine {}; B_c² w depth/2μ0 {:.5} N; at 1 mm default {f_at_1mm:.5} N",
        pairs.iter().map(|(a, b)| format!("({a:.5}, {b:.5})")).collect::<Vec<_>>().join(", "),
        bc * bc * w * depth / (2.0 * MU0)
    ));
    Ok(())
}

/// The exact solution of the sphere in a spherical box with A_φ = B0 r/2 on it (module doc
/// of gmsh/sphere_axi.geo): A_φ = f(ρ) sin θ with f = E ρ inside, C ρ + D/ρ² outside, from
/// continuity of A and H_θ at a and the box value. Returns (A, [B_r, B_z]) at (r, z).
fn sphere_exact(mu_r: f64, a: f64, r_box: f64, b0: f64) -> impl Fn([f64; 2]) -> (f64, [f64; 2]) {
    let c = 0.5 * b0 / (1.0 + 2.0 * (mu_r - 1.0) * a.powi(3) / ((mu_r + 2.0) * r_box.powi(3)));
    let e = 3.0 * mu_r * c / (mu_r + 2.0);
    let d = c * a.powi(3) * 2.0 * (mu_r - 1.0) / (mu_r + 2.0);
    move |x: [f64; 2]| {
        let rho = x[0].hypot(x[1]);
        if rho < a {
            return (e * x[0], [0.0, 2.0 * e]);
        }
        let (st, ct) = (x[0] / rho, x[1] / rho);
        let f = c * rho + d / (rho * rho);
        // B_ρ = 2 f cos θ/ρ, B_θ = −(ρ f)'/ρ sin θ, (ρ f)' = 2cρ − d/ρ²
        let (b_rho, b_th) = (2.0 * f * ct / rho, -(2.0 * c * rho - d / (rho * rho)) / rho * st);
        (f * st, [b_rho * st + b_th * ct, b_rho * ct - b_th * st])
    }
}

fn sphere_axi_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let (a, r_box, mu_r, b0) = (10e-3, 50e-3, 100.0, 0.1);
    let exact = sphere_exact(mu_r, a, r_box, b0);
    let b_in = exact([0.0, 0.0]).1[1];
    let scene_path = ctx.root.join("reference/scenes/sphere_axi.toml");
    let (mut h, mut ea, mut eb) = (Vec::new(), Vec::new(), Vec::new());
    let mut mean = Vec::new();
    for (suffix, scale) in SIZES {
        let scene = Scene::read_with_mesh(&scene_path, Some(&ctx.root.join(format!("gmsh/sphere_axi{suffix}.msh"))))?;
        let p = scene.problem()?;
        let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("sphere_axi", e))?;
        let (la, lb) = p.l2_errors(&s.a, &exact);
        h.push(scale);
        ea.push(la);
        eb.push(lb);
        // volume-weighted mean B_z inside the sphere
        let sphere = scene.mesh.group(&crate::mesh::GroupRef::Name("sphere".into())).map(|g| g.tag);
        let (_, wts) = p.quadrature();
        let nq = p.points_per_element();
        let (mut bz, mut v) = (0.0, 0.0);
        for e in (0..p.space.n_elements()).filter(|&e| Some(p.space.physical[e]) == sphere) {
            for k in 0..nq {
                bz += wts[e * nq + k] * p.b_at(&s.a, e, k)[1];
                v += wts[e * nq + k];
            }
        }
        mean.push(bz / v);
    }
    rate_rows(
        rows,
        "‖A − A_exact‖_L2",
        &h,
        &ea,
        "sphere_axi",
        1.8,
        "P1: A converges at rate 2 (1.8 allows for the three-mesh fit on unstructured meshes)",
    );
    rate_rows(rows, "‖B − B_exact‖_L2", &h, &eb, "sphere_axi", 0.9, "P1: B converges at rate 1");
    // the mean inside converges at least at the rate of B; its error on the default mesh is
    // bounded by the difference to the fine mesh times 1/(1 − 2⁻¹) (Richardson, rate ≥ 1)
    let tol = Tolerance {
        abs: Some(2.0 * (mean[1] - mean[2]).abs()),
        rel: None,
        why: "P1 mean over the sphere, rate ≥ 1: the default mesh's error is at most 2·|mean_default − mean_fine|".into(),
    };
    rows.compare("mean B_z inside the sphere, default mesh", "T", mean[1], b_in, &tol, Source::Exact);
    rows.notes.push(format!(
        "sphere_axi: exact B_in {b_in:.6} T in the 50 mm box (unbounded: 3μr/(μr+2) B0 = {:.6} T, i.e. H_in = 3H0/(μr+2)); mean B_z inside on coarse/default/fine {}",
        3.0 * mu_r / (mu_r + 2.0) * b0,
        mean.iter().map(|m| format!("{m:.6}")).collect::<Vec<_>>().join(", ")
    ));
    Ok(())
}
