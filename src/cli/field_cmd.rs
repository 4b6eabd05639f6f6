//! `mrbench field solve | sweep`.

use super::output::{Table, emit, note};
use super::{Common, FieldCommand, FieldExportArgs, FieldSolveArgs, FieldSweepArgs};
use crate::error::{Error, Result};
use crate::field::scene::{Probe, Scene};
use crate::field::{FieldParams, FieldProblem, FieldSolution, Method};
use crate::mesh::{DataLocation, PointLocator, ResultView, write_msh22, write_vtu};
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

pub fn run(c: &Common, f: FieldCommand) -> Result<ExitCode> {
    match f {
        FieldCommand::Solve(a) => solve(c, a),
        FieldCommand::Sweep(a) => sweep(c, a),
        FieldCommand::ExportGetdp(a) => export(c, a),
    }
}

fn export(c: &Common, a: FieldExportArgs) -> Result<ExitCode> {
    let scene = Scene::read_with_mesh(&a.scene, a.mesh.as_deref())?;
    let (scale, _) = scale_for(&scene, a.current, "--current")?;
    let pro = crate::field::getdp::pro(&scene, scale, a.tolerance)?;
    let dir = super::output::out_dir(c, "field");
    let folder = crate::run_folder::RunFolder::begin(&dir, "field export")?;
    crate::io::write_atomic(&dir.join("field.pro"), pro.as_bytes())?;
    write_msh22(&dir.join("field.msh"), &scene.mesh, &[])?;
    folder.finish()?;
    if !c.quiet {
        eprintln!("wrote {} and {}", dir.join("field.pro").display(), dir.join("field.msh").display());
    }
    Ok(ExitCode::SUCCESS)
}

/// One probe's result: arrays (one entry for a point probe).
#[derive(Serialize, Debug)]
pub struct ProbeOut {
    pub name: String,
    pub s_m: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub b_x_t: Vec<f64>,
    pub b_y_t: Vec<f64>,
    pub b_abs_t: Vec<f64>,
    pub h_abs_a_m: Vec<f64>,
    /// Line probes: the flux through the line (Wb), planar over the model's depth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flux_wb: Option<f64>,
}

#[derive(Serialize)]
struct RegionOut {
    group: String,
    mean_b_t: f64,
}

/// A `[[forces]]` entry's result (planar: over the depth; axisymmetric: axial, f_x = 0).
#[derive(Serialize)]
struct ForceOut {
    name: String,
    f_x_n: f64,
    f_y_n: f64,
}

#[derive(Serialize)]
struct SolveOut {
    scene: String,
    current_a: f64,
    probes: Vec<ProbeOut>,
    forces: Vec<ForceOut>,
    regions: Vec<RegionOut>,
    method: Method,
    iterations: usize,
    factorisations: usize,
    inner_iterations: usize,
    residual: f64,
    dofs: usize,
    wall_s: f64,
    energy_j: f64,
    coenergy_j: f64,
    flux_linkage_wb: f64,
    inductance_h: Option<f64>,
}

/// Current scale for `--current I`: the factor on every coil current.
/// A solution whose probes, region means or energies are not finite is an error naming the
/// scene and the current, never a success: every number of a scene is within its range, so
/// this is the scene's numbers combining beyond double precision.
fn solution_is_a_number(out: &SolveOut, a: &FieldSolveArgs) -> Result<()> {
    let probes = out.probes.iter().flat_map(|p| {
        let values = p.b_x_t.iter().chain(&p.b_y_t).chain(&p.b_abs_t).chain(&p.h_abs_a_m).chain(&p.flux_wb);
        values.map(move |v| (format!("B or |H| at probe {}", p.name), *v))
    });
    let regions = out.regions.iter().map(|r| (format!("the mean |B| of region {}", r.group), r.mean_b_t));
    let totals = [("the energy", out.energy_j), ("the co-energy", out.coenergy_j), ("the flux linkage", out.flux_linkage_wb)];
    let all = probes.chain(regions).chain(totals.into_iter().map(|(w, v)| (w.to_string(), v)));
    for (what, v) in all {
        if !v.is_finite() {
            let at = a.current.map_or("its own currents".to_string(), |i| format!("--current {i:e}"));
            return Err(Error::input(
                &a.scene,
                format!("{what} comes out as {v} at {at}: the scene's numbers combine beyond double precision"),
            ));
        }
    }
    Ok(())
}

/// The factor that scales the scene's coils to `current` (A), given by `flag`.
fn scale_for(scene: &Scene, current: Option<f64>, flag: &str) -> Result<(f64, f64)> {
    let imax = scene.max_current();
    match current {
        None => Ok((1.0, imax)),
        Some(i) if crate::limits::CURRENT.check(i).is_err() => {
            Err(Error::Usage(format!("{flag}: {}", crate::limits::CURRENT.check(i).unwrap_err())))
        }
        Some(i) if imax == 0.0 => Err(Error::Usage(format!(
            "{flag} {i}: the scene has no coil with a current to scale (give current_A in a [[regions]] entry)"
        ))),
        Some(i) => Ok((i / imax, i)),
    }
}

/// B and |H| at every probe point; a point outside the mesh is an error naming the probe.
pub fn probe(scene: &Scene, p: &FieldProblem, a: &[f64]) -> Result<Vec<ProbeOut>> {
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = PointLocator::new(&scene.mesh, tri);
    let mut out = Vec::new();
    for pr in &scene.probes {
        let mut o = ProbeOut {
            name: pr.name().to_string(),
            s_m: vec![],
            x_m: vec![],
            y_m: vec![],
            b_x_t: vec![],
            b_y_t: vec![],
            b_abs_t: vec![],
            h_abs_a_m: vec![],
            flux_wb: None,
        };
        for (s, x) in pr.points() {
            let f = p.field_at(&scene.mesh, &loc, a, x).ok_or_else(|| {
                Error::input(&scene.path, format!("probe {}: the point ({}, {}) m is outside the mesh", pr.name(), x[0], x[1]))
            })?;
            o.s_m.push(s);
            o.x_m.push(x[0]);
            o.y_m.push(x[1]);
            o.b_x_t.push(f.b_x_t);
            o.b_y_t.push(f.b_y_t);
            o.b_abs_t.push(f.b_abs_t);
            o.h_abs_a_m.push(f.h_abs_a_m);
        }
        match pr {
            Probe::Point { .. } => o.s_m.clear(),
            Probe::Line { from, to, .. } => o.flux_wb = p.flux_through(&loc, a, *from, *to),
        }
        out.push(o);
    }
    Ok(out)
}

fn params(method: &str, tolerance: f64) -> Result<FieldParams> {
    let method = match method {
        "newton" => Method::Newton,
        "picard" => Method::Picard,
        other => return Err(Error::Usage(format!("--method {other}: expected newton or picard"))),
    };
    crate::limits::TOLERANCE.check(tolerance).map_err(|m| Error::Usage(format!("--tolerance: {m}")))?;
    let relaxation = if method == Method::Picard { 0.5 } else { 1.0 };
    Ok(FieldParams {
        method,
        tolerance,
        relaxation,
        max_iterations: if method == Method::Picard { 2000 } else { 60 },
        ..Default::default()
    })
}

fn solved(p: &FieldProblem, scale: f64, params: &FieldParams, start: Option<&[f64]>) -> Result<FieldSolution> {
    p.solve(scale, params, start).map_err(|e| Error::solver("mrbench field", e))
}

fn solve(c: &Common, a: FieldSolveArgs) -> Result<ExitCode> {
    let scene = Scene::read_with_mesh(&a.scene, a.mesh.as_deref())?;
    let (scale, current) = scale_for(&scene, a.current, "--current")?;
    let params = params(&a.method, a.tolerance)?;
    let t = Instant::now();
    let p = scene.problem()?;
    let t_setup = t.elapsed().as_secs_f64();
    if params.tolerance < p.residual_floor() {
        note(
            c,
            &format!(
                "note: --tolerance {:e} is below the residual's round-off floor at {} DOFs, 64 ε √n = {:.2e}: the solve stops at the floor and reports the residual it reached",
                params.tolerance,
                p.dofs(),
                p.residual_floor()
            ),
        );
    }
    let s = solved(&p, scale, &params, None)?;
    let wall = t.elapsed().as_secs_f64();
    if std::env::var_os("MRBENCH_PHASES").is_some() {
        eprintln!("set-up {t_setup:.3} s, solve {:.3} s", wall - t_setup);
    }
    let probes = probe(&scene, &p, &s.a)?;
    let forces =
        scene.forces(&p, &s.a, scale)?.into_iter().map(|(name, f)| ForceOut { name, f_x_n: f.f_x_n, f_y_n: f.f_y_n }).collect();
    let (w, co) = p.energies(&s.a);
    let lambda = scene.flux_linkage(&p, &s.a);
    let out = SolveOut {
        scene: a.scene.display().to_string(),
        current_a: current,
        probes,
        forces,
        regions: p
            .region_mean_b(&s.a)
            .into_iter()
            .map(|(t, b)| RegionOut {
                group: scene
                    .mesh
                    .groups
                    .iter()
                    .find(|g| g.dim == 2 && g.tag == t)
                    .and_then(|g| g.name.clone())
                    .unwrap_or_else(|| t.to_string()),
                mean_b_t: b,
            })
            .collect(),
        method: s.info.method,
        iterations: s.info.iterations,
        factorisations: s.info.factorisations,
        inner_iterations: s.info.inner_iterations,
        residual: *s.info.residuals.last().unwrap_or(&0.0),
        dofs: p.dofs(),
        wall_s: wall,
        energy_j: w,
        coenergy_j: co,
        flux_linkage_wb: lambda,
        inductance_h: (current != 0.0).then(|| lambda / current),
    };
    solution_is_a_number(&out, &a)?;
    let dir = super::output::out_dir(c, "field");
    let folder = crate::run_folder::RunFolder::begin(&dir, "field solve")?;
    write_fields(&scene, &p, &s.a, &dir)?;
    folder.finish()?;
    let mut t = Table::new(&["probe", "s (m)", "x (m)", "y (m)", "B_x (T)", "B_y (T)", "|B| (T)", "|H| (A/m)"]);
    for pr in &out.probes {
        for k in 0..pr.x_m.len() {
            t.row(vec![
                pr.name.clone(),
                pr.s_m.get(k).map(|v| format!("{v:.4e}")).unwrap_or_else(|| "—".into()),
                format!("{:.4e}", pr.x_m[k]),
                format!("{:.4e}", pr.y_m[k]),
                format!("{:.6e}", pr.b_x_t[k]),
                format!("{:.6e}", pr.b_y_t[k]),
                format!("{:.6e}", pr.b_abs_t[k]),
                format!("{:.6e}", pr.h_abs_a_m[k]),
            ]);
        }
    }
    emit(c.format, &out, &t)?;
    if !c.quiet && c.format == super::output::Format::Table {
        for f in &out.forces {
            eprintln!("force on {}: F_x {:.6e} N, F_y {:.6e} N", f.name, f.f_x_n, f.f_y_n);
        }
        eprintln!(
            "{:?}: {} iterations ({} factorisations, {} CG iterations), residual {:.2e}, {} DOFs, {:.3} s; energy {:.6e} J, flux linkage {:.6e} Wb; wrote {}",
            out.method,
            out.iterations,
            out.factorisations,
            out.inner_iterations,
            out.residual,
            out.dofs,
            out.wall_s,
            out.energy_j,
            out.flux_linkage_wb,
            dir.join("field.msh").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// A at the nodes and B per element, as MSH 2.2 views and VTK.
fn write_fields(scene: &Scene, p: &FieldProblem, a: &[f64], dir: &std::path::Path) -> Result<()> {
    let nodal: Vec<f64> = p.space.node_dof.iter().map(|&k| if k == u32::MAX { 0.0 } else { a[k as usize] }).collect();
    let b: Vec<f64> = p.element_b(a).iter().flat_map(|b| [b[0], b[1], 0.0]).collect();
    let views = [
        ResultView { name: "A", location: DataLocation::Node, components: 1, values: &nodal },
        ResultView { name: "B_T", location: DataLocation::Element, components: 3, values: &b },
    ];
    write_msh22(&dir.join("field.msh"), &scene.mesh, &views)?;
    write_vtu(&dir.join("field.vtu"), &scene.mesh, &views)
}

#[derive(Serialize)]
struct SweepRow {
    current_a: f64,
    probe: String,
    s_m: Option<f64>,
    b_abs_t: f64,
    iterations: usize,
    energy_j: f64,
    flux_linkage_wb: f64,
    /// λ/I, H.
    inductance_h: Option<f64>,
    /// dλ/dI between the neighbouring currents of the sweep (one-sided at the ends), H.
    incremental_inductance_h: Option<f64>,
}

fn sweep(c: &Common, a: FieldSweepArgs) -> Result<ExitCode> {
    let scene = Scene::read_with_mesh(&a.scene, a.mesh.as_deref())?;
    let p = scene.problem()?;
    let params = FieldParams::default();
    let mut chol = p.solver().map_err(|e| Error::solver("mrbench field sweep", e))?;
    // each current is a solve: as many as limits::SWEEP_VALUES allows
    crate::limits::sweep_length(a.currents.len()).map_err(|m| Error::Usage(format!("--currents: {m}")))?;
    let mut rows = Vec::new();
    let mut last: Option<Vec<f64>> = None;
    for &i in &a.currents {
        let (scale, current) = scale_for(&scene, Some(i), "--currents")?;
        let s = p
            .solve_with(&mut chol, scale, &params, last.as_deref())
            .map_err(|e| Error::solver(format!("mrbench field sweep at {i} A"), e))?;
        let probes = probe(&scene, &p, &s.a)?;
        let (w, _) = p.energies(&s.a);
        let lambda = scene.flux_linkage(&p, &s.a);
        // a result that is not finite is no row of the sweep, as in `field solve`
        let values = probes.iter().flat_map(|p| p.b_abs_t.iter().map(move |b| (format!("|B| at probe {}", p.name), *b)));
        let totals = [("the energy".to_string(), w), ("the flux linkage".to_string(), lambda)];
        if let Some((what, v)) = values.chain(totals).find(|(_, v)| !v.is_finite()) {
            return Err(Error::input(
                &a.scene,
                format!("{what} comes out as {v} at {i} A (--currents): the scene's numbers combine beyond double precision"),
            ));
        }
        for pr in probes {
            for k in 0..pr.b_abs_t.len() {
                rows.push(SweepRow {
                    current_a: current,
                    probe: pr.name.clone(),
                    s_m: pr.s_m.get(k).copied(),
                    b_abs_t: pr.b_abs_t[k],
                    iterations: s.info.iterations,
                    energy_j: w,
                    flux_linkage_wb: lambda,
                    inductance_h: (current != 0.0).then(|| lambda / current),
                    incremental_inductance_h: None,
                });
            }
        }
        last = Some(s.a);
    }
    // incremental inductance from the (current, λ) pairs of the sweep, in sweep order
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for r in &rows {
        if pairs.last().is_none_or(|p| p.0 != r.current_a) {
            pairs.push((r.current_a, r.flux_linkage_wb));
        }
    }
    let slope = |k: usize| -> Option<f64> {
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(pairs.len().checked_sub(1)?));
        let d = pairs[hi].0 - pairs[lo].0;
        (hi > lo && d != 0.0).then(|| (pairs[hi].1 - pairs[lo].1) / d)
    };
    for r in rows.iter_mut() {
        let k = pairs.iter().position(|p| p.0 == r.current_a).unwrap_or(0);
        r.incremental_inductance_h = slope(k);
    }
    let mut t = Table::new(&[
        "current (A)",
        "probe",
        "s (m)",
        "|B| (T)",
        "iterations",
        "energy (J)",
        "flux linkage (Wb)",
        "L = λ/I (H)",
        "dλ/dI (H)",
    ]);
    for r in &rows {
        t.row(vec![
            format!("{}", r.current_a),
            r.probe.clone(),
            r.s_m.map(|v| format!("{v:.4e}")).unwrap_or_else(|| "—".into()),
            format!("{:.6e}", r.b_abs_t),
            r.iterations.to_string(),
            format!("{:.6e}", r.energy_j),
            format!("{:.6e}", r.flux_linkage_wb),
            r.inductance_h.map(|v| format!("{v:.6e}")).unwrap_or_else(|| "—".into()),
            r.incremental_inductance_h.map(|v| format!("{v:.6e}")).unwrap_or_else(|| "—".into()),
        ]);
    }
    emit(c.format, &rows, &t)?;
    Ok(ExitCode::SUCCESS)
}
