//! `mrbench flow slit | duct`.

use super::output::{Table, digits_for, emit, sig};
use super::{Common, DuctArgs, FlowCommand, FlowCommon, SlitArgs};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, DuctError, IpmParams, Viscous};
use crate::flow::fluid::{CarlsonJolly, TableLaw, YieldLaw};
use crate::flow::slit::{ProfileKind, ProfilePoint, Slit, YieldProfile};
use crate::limits;
use crate::mesh::Mesh;
use crate::mesh::{DataLocation, ReadOptions, ResultView, read_msh, write_msh22, write_vtu};
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;

pub fn run(c: &Common, f: FlowCommand) -> Result<ExitCode> {
    match f {
        FlowCommand::Slit(a) => slit(c, a),
        FlowCommand::Duct(a) => duct(c, a),
    }
}

/// The flag's value if it lies in the range its model holds for ([`crate::limits`]); else
/// an error naming the flag, the range and its reason.
fn ranged(flag: &str, v: f64, r: &limits::Range) -> Result<f64> {
    r.check(v).map_err(|m| Error::Usage(format!("--{flag}: {m}")))
}

/// Either side of the Δp–Q relation, checked.
enum Given {
    Dp(f64),
    Q(f64),
}

fn given(f: &FlowCommon) -> Result<Given> {
    match (f.dp, f.flow_rate) {
        (Some(dp), None) => Ok(Given::Dp(ranged("dp", dp, &limits::PRESSURE_DROP)?)),
        (None, Some(q)) => Ok(Given::Q(ranged("flow-rate", q, &limits::FLOW_RATE)?)),
        _ => Err(Error::Usage("give exactly one of --dp and --flow-rate".into())),
    }
}

/// The flags a result came from, as a user typed them, for the message of a result that is
/// not a number.
fn flags_of(pairs: &[(&str, Option<f64>)]) -> String {
    pairs.iter().filter_map(|(f, v)| v.map(|v| format!("--{f} {}", limits::num(v)))).collect::<Vec<_>>().join(" ")
}

/// A result that is not finite, or zero where its inputs say it is not, is an error naming the
/// inputs, never a success: with every input within its range this does not happen, and where
/// it would, the numbers combine beyond double precision.
fn result_is_a_number(command: &str, values: &[(&str, f64, bool)], inputs: &str) -> Result<()> {
    for &(name, v, positive) in values {
        if !v.is_finite() || (positive && v == 0.0) {
            return Err(Error::Usage(format!(
                "mrbench {command}: {name} comes out as {v} for {inputs}: these inputs combine beyond double precision"
            )));
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct SlitOut {
    model: &'static str,
    flow_rate_m3_s: f64,
    pressure_drop_pa: f64,
    plug_fraction: f64,
    onset_pressure_drop_pa: f64,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    velocity_profile: Vec<ProfilePoint>,
}

/// The fluid law a `--fluid` name stands for.
pub fn fluid_law(name: &str) -> Result<Box<dyn YieldLaw>> {
    Ok(match name {
        "mrf-132dg" => Box::new(CarlsonJolly::MRF_132DG),
        "mrf-140cg" => Box::new(CarlsonJolly::MRF_140CG),
        "mrf-122eg" => Box::new(CarlsonJolly::MRF_122EG),
        other => match other.strip_prefix("table:") {
            Some(file) => Box::new(TableLaw::read(Path::new(file))?),
            None => {
                return Err(Error::Usage(format!(
                    "--fluid {other}: unknown fluid; valid: mrf-132dg, mrf-140cg, mrf-122eg, table:FILE.csv"
                )));
            }
        },
    })
}

/// Reads a profile across the half gap: header `s_m,<column>`; `#` lines are comments. With
/// a law, the column is B in T and is turned into τ0; without, it is τ0 in Pa.
pub fn read_profile(path: &Path, column: &str, law: Option<&dyn YieldLaw>) -> Result<YieldProfile> {
    let (points, _) = crate::io::read_two_columns(path, ["s_m", column])?;
    let points: Vec<(f64, f64)> = points.into_iter().map(|(s, v)| (s, law.map_or(v, |l| l.yield_stress(v)))).collect();
    if let Some((k, (s, tau))) = points.iter().enumerate().find(|(_, p)| limits::YIELD_STRESS.check(p.1).is_err()) {
        let e = limits::YIELD_STRESS.check(*tau).unwrap_err();
        return Err(Error::input(path, format!("row {} (s = {s:e} m): τ0: {e}", k + 1)));
    }
    YieldProfile::table(&points).map_err(|e| Error::input(path, e))
}

/// τ0(s) across the half gap from a field solution: the scene's line probe `probe` must span
/// the gap (its length within 1 % of `gap`); |B| is averaged over the two halves (s from the
/// probe's midpoint) and turned into τ0 by `law`.
fn field_profile(scene_path: &Path, probe: &str, current: Option<f64>, gap: f64, law: &dyn YieldLaw) -> Result<YieldProfile> {
    use crate::field::FieldParams;
    use crate::field::scene::{Probe, Scene};
    let scene = Scene::read(scene_path)?;
    let Some(Probe::Line { from, to, n, .. }) = scene.probes.iter().find(|p| p.name() == probe).cloned() else {
        return Err(Error::input(scene_path, format!("--field-probe {probe}: the scene has no line probe of that name")));
    };
    let len = (to[0] - from[0]).hypot(to[1] - from[1]);
    if (len - gap).abs() > 0.01 * gap {
        return Err(Error::Usage(format!(
            "--field-probe {probe} is {len:e} m long but --gap is {gap:e} m: the probe must span the gap"
        )));
    }
    let imax = scene.max_current();
    let scale = match current {
        Some(i) if imax > 0.0 && i.is_finite() => i / imax,
        Some(i) => return Err(Error::Usage(format!("--field-current {i}: the scene has no coil current to scale"))),
        None => 1.0,
    };
    let p = scene.problem()?;
    let s = p.solve(scale, &FieldParams::default(), None).map_err(|e| Error::solver("--field-scene", e))?;
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = crate::mesh::PointLocator::new(&scene.mesh, tri);
    let mid = [0.5 * (from[0] + to[0]), 0.5 * (from[1] + to[1])];
    let dir = [(to[0] - from[0]) / len, (to[1] - from[1]) / len];
    let half = n.max(3) / 2;
    let b = p
        .half_gap_b(&scene.mesh, &loc, &s.a, mid, dir, 0.5 * len, half + 1)
        .map_err(|x| Error::input(scene_path, format!("probe {probe}: the point ({}, {}) m is outside the mesh", x[0], x[1])))?;
    let pts: Vec<(f64, f64)> = b.into_iter().map(|(d, b)| (d * gap / len, law.yield_stress(b))).collect();
    YieldProfile::table(&pts).map_err(|e| Error::input(scene_path, e))
}

fn slit(c: &Common, a: SlitArgs) -> Result<ExitCode> {
    let s = Slit {
        gap: ranged("gap", a.gap, &limits::LENGTH)?,
        width: ranged("width", a.width, &limits::LENGTH)?,
        length: ranged("length", a.flow.length, &limits::LENGTH)?,
        viscosity: ranged("viscosity", a.flow.viscosity, &limits::VISCOSITY)?,
    };
    // 0 asks for no profile; up to 10^5 points otherwise (the limit's reason is in limits)
    let profile_points = match a.profile_points {
        0 => 0,
        n => limits::PROFILE_POINTS
            .check_u64(n as u64)
            .map_err(|m| Error::Usage(format!("--profile-points: 0 for no profile, else {m}")))? as usize,
    };
    let profile = match (&a.yield_profile, a.yield_quadratic, &a.field_profile) {
        (Some(p), _, _) => read_profile(p, "tau0_Pa", None)?,
        (None, Some([tc, tw]), _) => YieldProfile::quadratic(
            ranged("yield-quadratic", tc, &limits::YIELD_STRESS)?,
            ranged("yield-quadratic", tw, &limits::YIELD_STRESS)?,
            s.gap,
        ),
        (None, None, Some(p)) => {
            let law = fluid_law(&a.fluid)?;
            read_profile(p, "B_T", Some(law.as_ref()))?
        }
        (None, None, None) => match &a.field_scene {
            Some(scene) => {
                let law = fluid_law(&a.fluid)?;
                field_profile(scene, &a.field_probe, a.field_current, s.gap, law.as_ref())?
            }
            None => YieldProfile::constant(ranged("yield-stress", a.yield_stress, &limits::YIELD_STRESS)?),
        },
    };
    let (q, dp) = match given(&a.flow)? {
        Given::Dp(dp) => (s.flow_rate(&profile, dp), dp),
        Given::Q(q) => (q, s.pressure_drop(&profile, q)?),
    };
    let model = match profile.kind() {
        ProfileKind::Constant if a.yield_stress == 0.0 => "newtonian",
        ProfileKind::Constant => "buckingham",
        ProfileKind::Quadratic => "modified-buckingham-quadratic",
        ProfileKind::Table => "modified-buckingham-profile",
    };
    let out = SlitOut {
        model,
        flow_rate_m3_s: q,
        pressure_drop_pa: dp,
        plug_fraction: s.plug_fraction(&profile, dp),
        onset_pressure_drop_pa: s.onset_pressure_drop(&profile),
        velocity_profile: if profile_points > 0 { s.velocity_profile(&profile, dp, profile_points) } else { Vec::new() },
    };
    let inputs = flags_of(&[
        ("gap", Some(a.gap)),
        ("width", Some(a.width)),
        ("length", Some(a.flow.length)),
        ("viscosity", Some(a.flow.viscosity)),
        ("yield-stress", Some(a.yield_stress)),
        ("dp", a.flow.dp),
        ("flow-rate", a.flow.flow_rate),
    ]);
    // flowing beyond the rounding of φ = 2τ0/(G h) at the onset, where Q rightly rounds to 0
    let flowing = dp > out.onset_pressure_drop_pa * (1.0 + 16.0 * f64::EPSILON);
    let mut values = vec![
        ("the flow rate", q, flowing),
        ("the pressure drop", dp, q > 0.0),
        ("the plug fraction", out.plug_fraction, false),
        ("the onset pressure drop", out.onset_pressure_drop_pa, false),
    ];
    values.extend(out.velocity_profile.iter().map(|p| ("a velocity of the profile", p.u_m_s, false)));
    result_is_a_number("flow slit", &values, &inputs)?;
    let mut t = Table::new(&["model", "flow_rate_m3_s", "pressure_drop_pa", "plug_fraction", "onset_pressure_drop_pa"]);
    t.row(vec![
        out.model.into(),
        // The slit's formulas are exact: 7 digits are as many as a reader can use (JSON has 17).
        sig(out.flow_rate_m3_s, 7),
        sig(out.pressure_drop_pa, 7),
        format!("{:.6}", out.plug_fraction),
        sig(out.onset_pressure_drop_pa, 7),
    ]);
    emit(c.format, &out, &t)?;
    Ok(ExitCode::SUCCESS)
}

/// `mrbench flow duct --method`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum DuctMethod {
    Ipm,
    Alg2,
}

#[derive(Serialize)]
struct DuctOut {
    model: &'static str,
    flow_rate_m3_s: f64,
    pressure_drop_pa: f64,
    plug_fraction: f64,
    /// ALG2 iterations in all (over every solve of a flow-rate target), or Newton steps.
    iterations: usize,
    residual: f64,
    estimated_error: f64,
    dofs: usize,
    order: u8,
    mesh_size_m: f64,
    /// Solves of the duct problem (ALG2 at a set flow rate: the root search's).
    alg2_solves: usize,
}

fn duct(c: &Common, a: DuctArgs) -> Result<ExitCode> {
    let len = ranged("length", a.flow.length, &limits::LENGTH)?;
    let mu = ranged("viscosity", a.flow.viscosity, &limits::VISCOSITY)?;
    let tau = ranged("yield-stress", a.yield_stress, &limits::YIELD_STRESS)?;
    let tol = ranged("tolerance", a.tolerance, &limits::TOLERANCE)?;
    let (mesh, size, source) = match &a.mesh {
        Some(file) => {
            let m = read_msh(file, ReadOptions::default())?;
            duct_section(&m, file)?;
            let t = m.triangles().map_err(|e| Error::input(file, e))?;
            let h = (0..t.len()).map(|e| (2.0 * m.element_measure(t, e)).sqrt()).fold(0.0, f64::max);
            (m, h, format!("--mesh {}", file.display()))
        }
        None => {
            let w = ranged("width", a.width.unwrap_or(f64::NAN), &limits::LENGTH)?;
            let h = ranged("height", a.height.unwrap_or(f64::NAN), &limits::LENGTH)?;
            let (size, source) = match a.mesh_size {
                Some(s) => (ranged("mesh-size", s, &limits::LENGTH)?, format!("--mesh-size {}", limits::num(s))),
                None => (
                    w.min(h) / 16.0,
                    format!(
                        "--width {} and --height {} with the default element size min(W, H)/16",
                        limits::num(w),
                        limits::num(h)
                    ),
                ),
            };
            let (nx, ny) = rectangle_cells(w, h, size, &source)?;
            (Mesh::structured_rectangle(w, h, nx, ny), size, source)
        }
    };
    let order = if a.order == 1 { Order::P1 } else { Order::P2 };
    let fail = |e: DuctError| Error::solver("mrbench flow duct", e);
    let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: mu }, move |_, _| tau).map_err(fail)?;
    if d.dofs() < MIN_DUCT_DOFS {
        return Err(Error::Usage(format!(
            "{source}: the section has {} velocity DOFs inside its no-slip wall; at least {MIN_DUCT_DOFS} (4 × 4 P1 cells) resolve a flow",
            d.dofs()
        )));
    }
    let params = Alg2Params { tolerance: tol, max_iterations: a.max_iterations as usize, ..Default::default() };
    let ipm = IpmParams { tolerance: tol, max_newton: a.max_iterations as usize, ..Default::default() };
    let (sol, solves, iterations, dp) = match (given(&a.flow)?, a.method) {
        (Given::Q(0.0), _) => {
            return Err(Error::Usage(
                "--flow-rate 0: the duct's arrest pressure drop is not unique on a mesh; give Q > 0".into(),
            ));
        }
        (Given::Dp(dp), DuctMethod::Ipm) => {
            let s = d.solve_ipm(dp / len, &ipm).map_err(fail)?;
            let n = s.info.iterations;
            (s, 1, n, dp)
        }
        (Given::Q(q), DuctMethod::Ipm) => {
            let s = d.solve_ipm_flow_rate(q, &ipm).map_err(fail)?;
            let (n, dp) = (s.info.iterations, s.gradient * len);
            (s, 1, n, dp)
        }
        (Given::Dp(dp), DuctMethod::Alg2) => {
            let s = d.solve_alg2(dp / len, &params, None).map_err(fail)?;
            let n = s.info.iterations;
            (s, 1, n, dp)
        }
        (Given::Q(q), DuctMethod::Alg2) => {
            let (s, n, its) = d.solve_for_flow_rate(q, &params, 10.0 * tol).map_err(fail)?;
            let dp = s.gradient * len;
            (s, n, its, dp)
        }
    };
    let out = DuctOut {
        model: match a.method {
            DuctMethod::Ipm => "duct-bingham-ipm",
            DuctMethod::Alg2 => "duct-bingham-alg2",
        },
        flow_rate_m3_s: sol.flow_rate,
        pressure_drop_pa: dp,
        plug_fraction: sol.unyielded_fraction,
        iterations,
        residual: sol.info.residual,
        estimated_error: sol.info.estimated_error,
        dofs: d.dofs(),
        order: a.order,
        mesh_size_m: size,
        alg2_solves: solves,
    };
    let inputs = flags_of(&[
        ("width", a.width),
        ("height", a.height),
        ("length", Some(a.flow.length)),
        ("viscosity", Some(a.flow.viscosity)),
        ("yield-stress", Some(a.yield_stress)),
        ("dp", a.flow.dp),
        ("flow-rate", a.flow.flow_rate),
    ]);
    let values = [
        ("the flow rate", out.flow_rate_m3_s, false),
        ("the pressure drop", out.pressure_drop_pa, out.flow_rate_m3_s > 0.0),
        ("the plug fraction", out.plug_fraction, false),
    ];
    result_is_a_number("flow duct", &values, &inputs)?;
    write_duct_fields(&d, &mesh, &sol.u, &sol.unyielded, &super::output::out_dir(c, "flow"))?;
    let mut t = Table::new(&[
        "model",
        "flow_rate_m3_s",
        "pressure_drop_pa",
        "plug_fraction",
        "iterations",
        "residual",
        "estimated_error",
        "dofs",
    ]);
    // The digits the solver's stopping rule guarantees (its estimated relative error in Q);
    // the mesh's error is the user's to judge (a refinement, or `mrbench check`).
    let digits = digits_for(out.estimated_error);
    t.row(vec![
        out.model.into(),
        sig(out.flow_rate_m3_s, digits),
        sig(out.pressure_drop_pa, digits),
        format!("{:.6}", out.plug_fraction),
        out.iterations.to_string(),
        format!("{:.3e}", out.residual),
        format!("{:.1e}", out.estimated_error),
        out.dofs.to_string(),
    ]);
    emit(c.format, &out, &t)?;
    Ok(ExitCode::SUCCESS)
}

/// Cells of a structured section: the most this command meshes (`4·10^6` cells, 16·10^6 P2
/// DOFs: gigabytes and hours of ALG2), the fewest 4 across the narrow side (fewer leave the
/// velocity between the walls and the plug unresolved). Counted in floating point, so a size
/// far below the sides is refused rather than wrapped; `source` names the flags that set it.
fn rectangle_cells(w: f64, h: f64, size: f64, source: &str) -> Result<(usize, usize)> {
    const MAX_CELLS: f64 = 4e6;
    let (nx, ny) = ((w / size).ceil().max(1.0), (h / size).ceil().max(1.0));
    if nx * ny > MAX_CELLS {
        return Err(Error::Usage(format!(
            "{source}: a {} × {} m section in cells of {} m is {nx:.0} × {ny:.0} cells, more than this command meshes \
             (4e6 cells: 16e6 P2 DOFs, gigabytes and hours of ALG2); give a larger --mesh-size",
            limits::num(w),
            limits::num(h),
            limits::num(size)
        )));
    }
    if nx.min(ny) < 4.0 {
        return Err(Error::Usage(format!(
            "{source}: a {} × {} m section in cells of {} m is {nx:.0} × {ny:.0} cells; at least 4 across the \
             narrow side resolve the velocity between the walls and the plug",
            limits::num(w),
            limits::num(h),
            limits::num(size)
        )));
    }
    Ok((nx as usize, ny as usize))
}

/// The fewest velocity DOFs a duct solve takes: those of 4 × 4 P1 cells.
const MIN_DUCT_DOFS: usize = 9;

/// A duct section is one 2D physical group, the fluid, with no slip on its whole boundary:
/// a mesh of several regions (a field mesh) would be solved as if all of it were fluid.
fn duct_section(m: &Mesh, file: &Path) -> Result<()> {
    let regions: Vec<String> =
        m.groups.iter().filter(|g| g.dim == 2).map(|g| g.name.clone().unwrap_or_else(|| g.tag.to_string())).collect();
    if regions.len() > 1 {
        return Err(Error::input(
            file,
            format!(
                "--mesh: a duct section is one 2D physical group, the fluid, with no slip on its whole boundary; this mesh has {}: {} \
                 (mesh the fluid's section alone)",
                regions.len(),
                regions.join(", ")
            ),
        ));
    }
    Ok(())
}

/// Writes the velocity (at the mesh nodes) and the unyielded fraction of each element as
/// MSH 2.2 views and VTK, under `out`.
fn write_duct_fields(d: &Duct, mesh: &Mesh, u: &[f64], unyielded: &[bool], out: &Path) -> Result<()> {
    let nodal: Vec<f64> = d.space.node_dof.iter().map(|&k| if k == u32::MAX { 0.0 } else { u[k as usize] }).collect();
    let ne = d.space.n_elements();
    let per = unyielded.len() / ne.max(1);
    let frac: Vec<f64> =
        (0..ne).map(|e| unyielded[e * per..(e + 1) * per].iter().filter(|x| **x).count() as f64 / per as f64).collect();
    let views = [
        ResultView { name: "u_m_s", location: DataLocation::Node, components: 1, values: &nodal },
        ResultView { name: "unyielded_fraction", location: DataLocation::Element, components: 1, values: &frac },
    ];
    write_msh22(&out.join("duct.msh"), mesh, &views)?;
    write_vtu(&out.join("duct.vtu"), mesh, &views)
}
