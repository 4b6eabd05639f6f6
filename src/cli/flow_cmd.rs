//! `mrbench flow slit | duct`.

use super::output::{Table, emit};
use super::{Common, DuctArgs, FlowCommand, FlowCommon, SlitArgs};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, DuctError, Viscous};
use crate::flow::slit::{ProfileKind, ProfilePoint, Slit, YieldProfile};
use crate::mesh::Mesh;
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;

pub fn run(c: &Common, f: FlowCommand) -> Result<ExitCode> {
    match f {
        FlowCommand::Slit(a) => slit(c, a),
        FlowCommand::Duct(a) => duct(c, a),
    }
}

fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::Usage(format!(
            "--{name} must be a positive finite number (SI units), got {v}"
        )))
    }
}

fn non_negative(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::Usage(format!(
            "--{name} must be a finite number ≥ 0 (SI units), got {v}"
        )))
    }
}

/// Either side of the Δp–Q relation, checked.
enum Given {
    Dp(f64),
    Q(f64),
}

fn given(f: &FlowCommon) -> Result<Given> {
    match (f.dp, f.flow_rate) {
        (Some(dp), None) => Ok(Given::Dp(non_negative("dp", dp)?)),
        (None, Some(q)) => Ok(Given::Q(non_negative("flow-rate", q)?)),
        _ => Err(Error::Usage(
            "give exactly one of --dp and --flow-rate".into(),
        )),
    }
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

/// Reads a yield profile CSV: header s_m,tau0_Pa; `#` lines are comments.
pub fn read_profile(path: &Path) -> Result<YieldProfile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut points = Vec::new();
    let mut header = false;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        if !header {
            if cols != ["s_m", "tau0_Pa"] {
                return Err(Error::input(
                    path,
                    format!(
                        "line {}: expected the header s_m,tau0_Pa, found '{l}'",
                        i + 1
                    ),
                ));
            }
            header = true;
            continue;
        }
        let num = |k: usize| cols.get(k).and_then(|v| v.parse::<f64>().ok());
        match (cols.len(), num(0), num(1)) {
            (2, Some(s), Some(t)) => points.push((s, t)),
            _ => {
                return Err(Error::input(
                    path,
                    format!(
                        "line {}: expected two numbers s_m,tau0_Pa, found '{l}'",
                        i + 1
                    ),
                ));
            }
        }
    }
    YieldProfile::table(&points).map_err(|e| Error::input(path, e))
}

fn slit(c: &Common, a: SlitArgs) -> Result<ExitCode> {
    let s = Slit {
        gap: positive("gap", a.gap)?,
        width: positive("width", a.width)?,
        length: positive("length", a.flow.length)?,
        viscosity: positive("viscosity", a.flow.viscosity)?,
    };
    let profile = match (&a.yield_profile, a.yield_quadratic) {
        (Some(p), _) => read_profile(p)?,
        (None, Some([tc, tw])) => YieldProfile::quadratic(
            non_negative("yield-quadratic", tc)?,
            non_negative("yield-quadratic", tw)?,
            s.gap,
        ),
        (None, None) => YieldProfile::constant(non_negative("yield-stress", a.yield_stress)?),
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
        velocity_profile: if a.profile_points > 0 {
            s.velocity_profile(&profile, dp, a.profile_points)
        } else {
            Vec::new()
        },
    };
    let mut t = Table::new(&[
        "model",
        "flow_rate_m3_s",
        "pressure_drop_pa",
        "plug_fraction",
        "onset_pressure_drop_pa",
    ]);
    t.row(vec![
        out.model.into(),
        format!("{:.12e}", out.flow_rate_m3_s),
        format!("{:.12e}", out.pressure_drop_pa),
        format!("{:.6}", out.plug_fraction),
        format!("{:.12e}", out.onset_pressure_drop_pa),
    ]);
    emit(c.format, &out, &t)?;
    Ok(ExitCode::SUCCESS)
}

#[derive(Serialize)]
struct DuctOut {
    model: &'static str,
    flow_rate_m3_s: f64,
    pressure_drop_pa: f64,
    plug_fraction: f64,
    iterations: usize,
    residual: f64,
    estimated_error: f64,
    dofs: usize,
    order: u8,
    mesh_size_m: f64,
    alg2_solves: usize,
}

fn duct(c: &Common, a: DuctArgs) -> Result<ExitCode> {
    let w = positive("width", a.width)?;
    let h = positive("height", a.height)?;
    let len = positive("length", a.flow.length)?;
    let mu = positive("viscosity", a.flow.viscosity)?;
    let tau = non_negative("yield-stress", a.yield_stress)?;
    let size = positive("mesh-size", a.mesh_size.unwrap_or(w.min(h) / 16.0))?;
    let tol = positive("tolerance", a.tolerance)?;
    let (nx, ny) = (
        (w / size).ceil().max(1.0) as usize,
        (h / size).ceil().max(1.0) as usize,
    );
    if nx * ny > 4_000_000 {
        return Err(Error::Usage(format!(
            "--mesh-size {size}: {nx} × {ny} cells is more than this command meshes (4e6)"
        )));
    }
    let mesh = Mesh::structured_rectangle(w, h, nx, ny);
    let order = if a.order == 1 { Order::P1 } else { Order::P2 };
    let d = Duct::new(
        &mesh,
        order,
        Viscous::Bingham { viscosity: mu },
        move |_, _| tau,
    )
    .map_err(|e| Error::Usage(e.to_string()))?;
    let params = Alg2Params {
        tolerance: tol,
        max_iterations: a.max_iterations,
        ..Default::default()
    };
    let fail = |e: DuctError| Error::External(format!("mrbench flow duct: {e}"));
    let (sol, solves, dp) = match given(&a.flow)? {
        Given::Dp(dp) => (d.solve_alg2(dp / len, &params, None).map_err(fail)?, 1, dp),
        Given::Q(q) if q == 0.0 => {
            return Err(Error::Usage("--flow-rate 0: the duct's arrest pressure drop is not unique on a mesh; give Q > 0".into()));
        }
        Given::Q(q) => {
            let (s, n) = d
                .solve_for_flow_rate(q, &params, 10.0 * tol)
                .map_err(fail)?;
            let dp = s.gradient * len;
            (s, n, dp)
        }
    };
    let out = DuctOut {
        model: "duct-bingham-alg2",
        flow_rate_m3_s: sol.flow_rate,
        pressure_drop_pa: dp,
        plug_fraction: sol.unyielded_fraction,
        iterations: sol.info.iterations,
        residual: sol.info.residual,
        estimated_error: sol.info.estimated_error,
        dofs: d.dofs(),
        order: a.order,
        mesh_size_m: size,
        alg2_solves: solves,
    };
    let mut t = Table::new(&[
        "model",
        "flow_rate_m3_s",
        "pressure_drop_pa",
        "plug_fraction",
        "iterations",
        "residual",
        "dofs",
    ]);
    t.row(vec![
        out.model.into(),
        format!("{:.9e}", out.flow_rate_m3_s),
        format!("{:.9e}", out.pressure_drop_pa),
        format!("{:.6}", out.plug_fraction),
        out.iterations.to_string(),
        format!("{:.3e}", out.residual),
        out.dofs.to_string(),
    ]);
    emit(c.format, &out, &t)?;
    Ok(ExitCode::SUCCESS)
}
