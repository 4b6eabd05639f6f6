use super::*;

/// The C-core scene on `mesh` (gmsh/…) with the iron at `mu_r`: (scene, problem, solution).
pub(super) fn c_core(ctx: &Ctx, mesh: &str, mu_r: f64) -> Result<(Scene, crate::field::FieldProblem, Vec<f64>)> {
    let scene =
        Scene::read_with_mesh(&ctx.root.join("reference/scenes/c_core.toml"), Some(&ctx.root.join(format!("gmsh/{mesh}.msh"))))?;
    let mut p = scene.problem()?;
    let iron = scene.materials.iter().position(|m| m.name == "iron").ok_or_else(|| Error::Usage("c_core: no iron".into()))?;
    p.materials[iron] = crate::field::Material::Linear { mu_r };
    let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver(format!("c_core {mesh}"), e))?;
    Ok((scene, p, s.a))
}

pub(super) fn c_core_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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
pub(super) fn sphere_exact(mu_r: f64, a: f64, r_box: f64, b0: f64) -> impl Fn([f64; 2]) -> (f64, [f64; 2]) {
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

pub(super) fn sphere_axi_exact(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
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
