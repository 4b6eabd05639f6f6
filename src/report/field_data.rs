//! What the field page shows, computed: [`field_data`] solves the valve scenes, the
//! manufactured solution, the exact cases of the gate and the mesh-size runs, reads the GetDP
//! records beside them, and returns a [`FieldData`], which `field_page` draws without solving
//! anything.

use super::Curve;
use crate::check::{Row, fitted_rate};
use crate::error::{Error, Result};
use crate::fem::{Order, Space};
use crate::field::getdp::read_triangle_b;
use crate::field::scene::Scene;
use crate::field::{FieldError, FieldParams, FieldProblem, Formulation, Material, Method};
use crate::mesh::{Mesh, PointLocator};
use crate::units::MU0;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Everything the field page shows, section by section.
#[derive(Clone, Debug, Serialize)]
pub struct FieldData {
    /// The valve scene's depth (planar), m; 0 for an axisymmetric scene.
    pub depth_m: f64,
    pub triangles: usize,
    /// |B| per triangle of the valve mesh at 5 A, nonlinear iron, T.
    pub map_b: Vec<f64>,
    /// |B| from pole to pole per current, mrbench and GetDP.
    pub gap: Vec<GapProfile>,
    pub b_of_i: BOfI,
    /// The current that gives 0.6 T at the gap centre (nonlinear iron, the scene's channel), A.
    pub current_for_0_6_t: Option<f64>,
    pub solvers: Solvers,
    pub convergence: Vec<Convergence>,
    pub exact: Exact,
    pub cost: Vec<MeshCost>,
}

/// |B| along the pole-to-pole probe at one current: (y, |B|).
#[derive(Clone, Debug, Serialize)]
pub struct GapProfile {
    pub current_a: f64,
    pub mrbench: Curve,
    /// GetDP's B on the elements of every other probe point.
    pub getdp: Curve,
}

/// |B| at the gap centre against the coil current: (I, |B|).
#[derive(Clone, Debug, Serialize)]
pub struct BOfI {
    pub nonlinear: Curve,
    pub linear: Curve,
    /// The ideal circuit μ0 μr,MR N I / g (no iron drop, no leakage).
    pub ideal: Curve,
}

/// Newton and Picard deep in saturation: 5 × the current for 0.6 T at the gap centre.
#[derive(Clone, Debug, Serialize)]
pub struct Solvers {
    pub current_a: f64,
    pub runs: Vec<SolverRun>,
}

/// One nonlinear solver's run: its residual history ‖R‖/‖F‖.
#[derive(Clone, Debug, Serialize)]
pub struct SolverRun {
    pub name: String,
    pub converged: bool,
    pub iterations: usize,
    pub residuals: Vec<f64>,
}

/// L2 errors of the manufactured solution against the mesh size, for one order.
#[derive(Clone, Debug, Serialize)]
pub struct Convergence {
    pub order: Order,
    pub h: Vec<f64>,
    pub error_a: Vec<f64>,
    pub error_b: Vec<f64>,
    pub rate_a: f64,
    pub rate_b: f64,
}

/// The gate's rows for the C-core and the permeable sphere, and its notes.
#[derive(Clone, Debug, Serialize)]
pub struct Exact {
    pub rows: Vec<Row>,
    pub notes: Vec<String>,
}

/// The nonlinear valve at 5 A on one mesh.
#[derive(Clone, Debug, Serialize)]
pub struct MeshCost {
    pub mesh: String,
    pub dofs: usize,
    pub iterations: usize,
    /// Mesh, assembly and solve, s.
    pub wall_s: f64,
    pub b_centre_t: Option<f64>,
}

fn solve_err(e: FieldError) -> Error {
    Error::External(format!("field page: {e}"))
}

/// |B| along the scene's pole-to-pole probe: (y, |B|, element).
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

/// Runs the field page's solves on the project at `root`; `scene` is its nonlinear valve
/// (`reference/scenes/valve_nonlinear.toml`), whose mesh the map's values are on.
pub fn field_data(root: &Path, scene: &Scene) -> Result<FieldData> {
    let linear = Scene::read(&root.join("reference/scenes/valve_linear.toml"))?;
    let p = scene.problem()?;
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = PointLocator::new(&scene.mesh, tri);
    let params = FieldParams::default();
    let mut chol = p.solver().map_err(solve_err)?;

    let s5 = p.solve_with(&mut chol, 5.0 / scene.max_current(), &params, None).map_err(solve_err)?;
    let map_b: Vec<f64> = p.element_b(&s5.a).iter().map(|b| b[0].hypot(b[1])).collect();

    let mut gap = Vec::new();
    let mut last: Option<Vec<f64>> = None;
    for amps in [2.0, 5.0, 10.0] {
        let s = p.solve_with(&mut chol, amps / scene.max_current(), &params, last.as_deref()).map_err(solve_err)?;
        let line = gap_line(scene, &p, &loc, &s.a);
        let by_el: std::collections::HashMap<usize, [f64; 2]> =
            read_triangle_b(&root.join(format!("reference/getdp/valve_nonlinear_{amps}A/b.txt")), &scene.mesh)?
                .into_iter()
                .collect();
        gap.push(GapProfile {
            current_a: amps,
            mrbench: line.iter().map(|l| (l.0, l.1)).collect(),
            getdp: line.iter().step_by(2).filter_map(|l| by_el.get(&l.2).map(|b| (l.0, b[0].hypot(b[1])))).collect(),
        });
        last = Some(s.a);
    }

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
    let ideal: Curve = currents.iter().map(|&i| (i, MU0 * 5.0 * 140.0 * i / 3e-3)).collect();
    let i06 = current_for_0_6_t(&nl);
    let solvers = solvers(scene, &p, i06)?;
    Ok(FieldData {
        depth_m: match scene.formulation {
            Formulation::Planar { depth } => depth,
            Formulation::Axisymmetric => 0.0,
        },
        triangles: tri.len(),
        map_b,
        gap,
        b_of_i: BOfI { nonlinear: nl, linear: li, ideal },
        current_for_0_6_t: i06,
        solvers,
        convergence: convergence()?,
        exact: exact(root)?,
        cost: cost(root, &params)?,
    })
}

/// The current where the B(I) curve `nl` crosses 0.6 T, linearly interpolated between its
/// 0.5 A samples.
fn current_for_0_6_t(nl: &[(f64, f64)]) -> Option<f64> {
    nl.windows(2).find(|w| w[0].1 <= 0.6 && w[1].1 > 0.6).map(|w| w[0].0 + (0.6 - w[0].1) * (w[1].0 - w[0].0) / (w[1].1 - w[0].1))
}

/// Newton and Picard at 5 × `i06`, the current that gives 0.6 T at the gap centre.
fn solvers(scene: &Scene, p: &FieldProblem, i06: Option<f64>) -> Result<Solvers> {
    let deep = 5.0 * i06.unwrap_or(2.0);
    let mut runs = Vec::new();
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
        runs.push(SolverRun {
            name: name.into(),
            converged: info.converged,
            iterations: info.iterations,
            residuals: info.residuals,
        });
    }
    Ok(Solvers { current_a: deep, runs })
}

/// Manufactured-solution errors for P1 and P2.
fn convergence() -> Result<Vec<Convergence>> {
    const L: f64 = 0.1;
    let k = std::f64::consts::PI / L;
    let exact = |p: [f64; 2]| {
        let (sx, sy, cx, cy) = ((k * p[0]).sin(), (k * p[1]).sin(), (k * p[0]).cos(), (k * p[1]).cos());
        (1e-3 * sx * sy, [1e-3 * k * sx * cy, -1e-3 * k * cx * sy])
    };
    let mut out = Vec::new();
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
        let (rate_a, rate_b) = (fitted_rate(&h, &ea), fitted_rate(&h, &eb));
        out.push(Convergence { order, h, error_a: ea, error_b: eb, rate_a, rate_b });
    }
    Ok(out)
}

/// The gate's exact cases, run here (quick, without the live cross-checks).
fn exact(root: &Path) -> Result<Exact> {
    let names = ["field/c_core_exact", "field/sphere_axi_exact"];
    let cases: Vec<_> = crate::check::registry().into_iter().filter(|c| names.contains(&c.name)).collect();
    let report = crate::check::run_with(&crate::check::Ctx::new(root.to_path_buf(), false, true), &cases, |_| {});
    if let Some(e) = report.errors.first() {
        return Err(Error::External(format!("{}: {}", e.case, e.message)));
    }
    Ok(Exact { rows: report.rows, notes: report.notes })
}

/// The nonlinear valve at 5 A on the coarse, default and fine meshes.
fn cost(root: &Path, params: &FieldParams) -> Result<Vec<MeshCost>> {
    let mut rows = Vec::new();
    for m in ["valve_coarse", "valve", "valve_fine"] {
        let sc = Scene::read_with_mesh(
            &root.join("reference/scenes/valve_nonlinear.toml"),
            Some(&root.join(format!("gmsh/{m}.msh"))),
        )?;
        let t = Instant::now();
        let pp = sc.problem()?;
        let s = pp.solve(5.0 / sc.max_current(), params, None).map_err(solve_err)?;
        let wall_s = t.elapsed().as_secs_f64();
        let bc = pp
            .field_at(&sc.mesh, &PointLocator::new(&sc.mesh, sc.mesh.triangles().map_err(Error::Usage)?), &s.a, [0.0, 0.0])
            .map(|f| f.b_abs_t);
        rows.push(MeshCost {
            mesh: format!("gmsh/{m}.msh"),
            dofs: pp.dofs(),
            iterations: s.info.iterations,
            wall_s,
            b_centre_t: bc,
        });
    }
    Ok(rows)
}
