//! The flow page's race of the exact duct methods: the error in Q against wall time of ALG2
//! (with r balanced, and with r fixed as the textbook runs it) and of the interior point, far
//! from arrest and near it. Each method runs once towards 1e-10 with its trace on
//! ([`crate::flow::duct::SolveInfo::trace`]), so one run draws its whole curve.

use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, DuctError, DuctSolution, IpmParams, Viscous, rectangle_arrest_gradient};
use crate::mesh::Mesh;
use serde::Serialize;

/// One case of the race: the duct, what the curves are measured against, and one curve per
/// method.
#[derive(Clone, Debug, Serialize)]
pub struct Race {
    pub case: String,
    pub dofs: usize,
    pub unyielded_fraction: f64,
    /// Q of the interior point at tolerance 1e-10, m³/s: the reference of every curve.
    pub reference_q: f64,
    pub methods: Vec<RaceCurve>,
}

/// A method's (wall time s, relative error in Q) along one solve, and how the solve ended.
#[derive(Clone, Debug, Serialize)]
pub struct RaceCurve {
    pub method: String,
    pub points: super::Curve,
    pub converged: bool,
    pub iterations: usize,
}

/// Errors below this are drawn at it: the reference's own estimated error is about 1e-11,
/// and the interior point's curve ends on the reference itself.
const RESOLVED: f64 = 1e-12;

/// The square duct's τ0 at this fraction of the arrest value τ0,c for its G: 63 % unyielded
/// on P2 at h = a/16, where ALG2 stalls short of 1e-8 (tests/models/flow_duct.rs).
const NEAR_ARREST: f64 = 0.95;

/// Both cases: the valve channel's 1 × 3 mm section at τ0/(G H) = 0.2 (P2, h = H/8), and the
/// 1 mm square at 0.95 of arrest (P2, h = a/16).
pub fn races(viscosity: f64) -> Result<Vec<Race>> {
    let (g, h) = (1e7, 1e-3);
    let far = Mesh::structured_rectangle(3.0 * h, h, 24, 8);
    let tau_far = 0.2 * g * h;
    let a = 1e-3;
    let gc = rectangle_arrest_gradient(a, a, 1.0);
    let near = Mesh::structured_rectangle(a, a, 16, 16);
    Ok(vec![
        race("far from arrest: 1 × 3 mm, τ0/(G H) = 0.2, P2, h = H/8", &far, viscosity, tau_far, g)?,
        race(
            &format!("near arrest: 1 mm square, τ0 = {NEAR_ARREST} τ0,c, P2, h = a/16"),
            &near,
            viscosity,
            // G_c is the arrest gradient of τ0 = 1 Pa, so at G_c the arrest τ0,c is 1 Pa
            NEAR_ARREST,
            gc,
        )?,
    ])
}

fn err(e: DuctError) -> Error {
    Error::External(e.to_string())
}

/// The last iterate of a solve, converged or not.
fn last(r: std::result::Result<DuctSolution, DuctError>) -> Result<DuctSolution> {
    match r {
        Ok(s) => Ok(s),
        Err(DuctError::NotConverged { last, .. }) => Ok(*last),
        Err(e) => Err(err(e)),
    }
}

fn race(case: &str, mesh: &Mesh, viscosity: f64, tau: f64, g: f64) -> Result<Race> {
    let d = Duct::new(mesh, Order::P2, Viscous::Bingham { viscosity }, move |_, _| tau).map_err(err)?;
    let reference = d.solve_ipm(g, &IpmParams { tolerance: 1e-10, ..Default::default() }).map_err(err)?;
    let q_ref = reference.flow_rate;
    let curve = |method: &str, s: DuctSolution| RaceCurve {
        method: method.into(),
        points: s.info.trace.iter().map(|&(t, q)| (t, ((q - q_ref).abs() / q_ref).max(RESOLVED))).collect(),
        converged: s.info.converged,
        iterations: s.info.iterations,
    };
    let alg2 = |changes: usize| Alg2Params {
        tolerance: 1e-10,
        max_iterations: 20_000,
        max_r_changes: changes,
        trace_every: 20,
        ..Default::default()
    };
    let ipm = last(d.solve_ipm(g, &IpmParams { tolerance: 1e-10, trace: true, ..Default::default() }))?;
    let balanced = last(d.solve_alg2(g, &alg2(Alg2Params::default().max_r_changes), None))?;
    let fixed = last(d.solve_alg2(g, &alg2(0), None))?;
    Ok(Race {
        case: case.into(),
        dofs: d.dofs(),
        unyielded_fraction: reference.unyielded_fraction,
        reference_q: q_ref,
        methods: vec![
            curve("interior point (Newton steps)", ipm),
            curve("ALG2, r balanced (every 20 iterations)", balanced),
            curve("ALG2, r = 30 μ fixed (every 20 iterations)", fixed),
        ],
    })
}
