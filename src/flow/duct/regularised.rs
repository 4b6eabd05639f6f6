//! The regularised duct solver: the yield term replaced by an apparent viscosity and
//! iterated by Picard, as CFD codes do; its error against the exact methods is what the flow
//! page charts.

use super::{Duct, DuctError, DuctSolution, SolveInfo};
use crate::fem::CholeskySolver;
use crate::flow::rheology::Rheology;

/// Picard parameters of the regularised solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PicardParams {
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Default for PicardParams {
    fn default() -> Self {
        PicardParams { tolerance: 1e-9, max_iterations: 2000 }
    }
}

/// Regularised duct flow: −∇·(η(|∇u|)∇u) = G with η the apparent viscosity of `law`
/// (e.g. Papanastasiou), by Picard iteration on η. Returns the solution (`residual` in its info is
/// the last relative change) — no unyielded zones (η is finite everywhere).
pub fn solve_regularised(
    duct: &Duct,
    law: &dyn Rheology,
    gradient: f64,
    params: &PicardParams,
) -> Result<DuctSolution, DuctError> {
    let nqt = duct.weights.len();
    let ne = duct.space.n_elements();
    let nq = duct.qp_per_el;
    let mut solver = CholeskySolver::new(&duct.pattern)?;
    let mut u = vec![0.0; duct.space.n_dofs];
    let mut info = SolveInfo {
        iterations: 0,
        factorisations: 0,
        velocity_increment: f64::INFINITY,
        estimated_error: f64::INFINITY,
        residual: f64::INFINITY,
        converged: false,
        trace: Vec::new(),
    };
    for it in 1..=params.max_iterations {
        let mut coef = vec![0.0; nqt];
        for e in 0..ne {
            for k in 0..nq {
                let g = duct.gradient_at(&u, e, k);
                let rate = (g[0] * g[0] + g[1] * g[1]).sqrt();
                coef[e * nq + k] =
                    if rate > 0.0 { law.apparent_viscosity(rate) } else { law.apparent_viscosity(f64::MIN_POSITIVE.sqrt()) };
            }
        }
        let k = duct.stiffness(&coef);
        solver.factor(&duct.pattern, &k)?;
        let mut rhs: Vec<f64> = duct.load.iter().map(|l| gradient * l).collect();
        solver.solve(&mut rhs);
        let unew = duct.expand(&rhs);
        let diff: Vec<f64> = unew.iter().zip(&u).map(|(a, b)| a - b).collect();
        let (_, du) = duct.norms(&diff);
        let (_, un) = duct.norms(&unew);
        u = unew;
        let rel = du / un.max(f64::MIN_POSITIVE);
        info = SolveInfo {
            iterations: it,
            factorisations: it,
            velocity_increment: rel,
            estimated_error: rel,
            residual: rel,
            converged: rel <= params.tolerance,
            trace: Vec::new(),
        };
        if info.converged {
            break;
        }
    }
    let sol = DuctSolution {
        gradient,
        flow_rate: duct.flow_rate_of(&u),
        u,
        unyielded: vec![false; nqt],
        unyielded_fraction: 0.0,
        info: info.clone(),
        state: None,
    };
    if !info.converged {
        return Err(DuctError::NotConverged { info, tolerance: params.tolerance, last: Box::new(sol) });
    }
    Ok(sol)
}
