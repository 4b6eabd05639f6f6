//! The flow bench's duct by its two exact methods, the interior point against ALG2, on the
//! same mesh to the same tolerance.

use super::BenchArgs;
use super::output::time_it;
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::DuctError;
use crate::flow::duct::{Alg2Params, Duct, IpmParams, Viscous, rectangle_arrest_gradient};
use crate::mesh::Mesh;
use crate::report::bench_rows::BenchRow;

fn duct_err(e: DuctError) -> Error {
    Error::solver("flow bench", e)
}

/// The duct's two exact methods on the same mesh to the same tolerance: the interior point
/// against ALG2, far from arrest (the channel at τ0/(G H) = 0.2) and near it (the 1 mm square
/// at 0.95 of the arrest τ0), each against the interior point to 1e-10 on that mesh.
pub fn method_rows(a: &BenchArgs, g: f64, (width, gap, mu, tau): (f64, f64, f64, f64)) -> Result<Vec<BenchRow>> {
    let side = 1e-3;
    let gc = rectangle_arrest_gradient(side, side, 1.0);
    let cases = [
        ("far from arrest, τ0/(G H) = 0.2", Mesh::structured_rectangle(width, gap, 24, 8), "3 × 1 mm, P2, h = H/8", tau, g),
        ("near arrest, τ0 = 0.95 τ0,c", Mesh::structured_rectangle(side, side, 16, 16), "1 mm square, P2, h = a/16", 0.95, gc),
    ];
    let tol = 1e-6;
    let mut rows = Vec::new();
    for (what, mesh, input, tau, g) in cases {
        let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: mu }, move |_, _| tau).map_err(duct_err)?;
        let exact = d.solve_ipm(g, &IpmParams::default()).map_err(duct_err)?.flow_rate;
        let (mut q_ipm, mut q_alg2) = (0.0, 0.0);
        let ours = time_it(a.repeat, || {
            q_ipm = d.solve_ipm(g, &IpmParams { tolerance: tol, ..Default::default() }).map_err(duct_err)?.flow_rate;
            Ok(())
        })?;
        let theirs = time_it(a.repeat, || {
            q_alg2 = d.solve_alg2(g, &Alg2Params { tolerance: tol, ..Default::default() }, None).map_err(duct_err)?.flow_rate;
            Ok(())
        })?;
        rows.push(BenchRow {
            family: String::new(),
            task: format!("duct Bingham {what}, interior point to {tol:e}"),
            input: input.into(),
            size: d.dofs(),
            mrbench_s: ours,
            mrbench_error: Some((q_ipm - exact).abs() / exact),
            external: Some(format!("mrbench ALG2 to {tol:e}, same mesh")),
            external_s: Some(theirs),
            external_error: Some((q_alg2 - exact).abs() / exact),
            speedup: Some(theirs / ours),
        });
    }
    Ok(rows)
}
