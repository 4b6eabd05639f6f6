//! Fully developed flow of a Bingham (or Herschel–Bulkley) fluid along a duct of any 2D
//! cross-section Ω, driven by the pressure gradient G = Δp/L, with no slip on ∂Ω and a yield
//! stress that may vary over the section, τ0(x, y).
//!
//! The axial velocity u minimises
//!   J(u) = ∫Ω [ Φ(|∇u|) + τ0 |∇u| − G u ] dΩ,   Φ(γ) = μγ²/2 (Bingham), Kγⁿ⁺¹/(n+1) (H–B),
//! a non-smooth convex problem (a variational inequality). It is solved *as such* by the
//! augmented Lagrangian ALG2 of Fortin & Glowinski (1983): with q ≈ ∇u, a multiplier λ and
//! r > 0, iterate
//! 1. u:  r ∫∇u·∇v = ∫ G v + ∫ (r q − λ)·∇v      (one matrix r·K, factored once),
//! 2. q:  pointwise, t = λ + r∇u;  q = 0 if |t| ≤ τ0, else q = ((|t| − τ0)/(μ + r)) t/|t|
//!    (for H–B, |q| solves K|q|ⁿ + r|q| = |t| − τ0),
//! 3. λ ← λ + r (∇u − q),
//!
//! until both the velocity increment and the strain-rate residual ‖∇u − q‖ fall below the
//! tolerance, scaled by the Newtonian solution at the same G. Unyielded zones are where q = 0
//! exactly. q, λ and τ0 live at the quadrature points (1 per P1 element, 3 per P2 element,
//! exact for ∇u·∇v).
//!
//! A regularised solver ([`solve_regularised`]) beside it replaces the yield term by an
//! apparent viscosity (Papanastasiou or bi-viscous) and iterates Picard on it: the approach of
//! CFD codes, whose error and cost against ALG2 the report charts.

use crate::fem::basis::Order;
use crate::fem::quadrature;
use crate::fem::{CholeskySolver, Pattern, SolveError, Space};
use crate::flow::rheology::Rheology;
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The viscous part of the law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Viscous {
    /// Bingham plastic viscosity μ, Pa·s.
    Bingham { viscosity: f64 },
    /// Herschel–Bulkley consistency K (Pa·sⁿ) and index n.
    HerschelBulkley { consistency: f64, index: f64 },
}

impl Viscous {
    /// Viscous stress magnitude at strain rate γ: μγ or Kγⁿ.
    fn stress(&self, g: f64) -> f64 {
        match *self {
            Viscous::Bingham { viscosity } => viscosity * g,
            Viscous::HerschelBulkley { consistency, index } => consistency * g.powf(index),
        }
    }

    /// A viscosity scale for the augmentation parameter and the Newtonian reference, Pa·s.
    fn scale(&self, rate: f64) -> f64 {
        match *self {
            Viscous::Bingham { viscosity } => viscosity,
            Viscous::HerschelBulkley { consistency, index } => consistency * rate.max(1e-30).powf(index - 1.0),
        }
    }
}

/// ALG2 parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alg2Params {
    /// Augmentation r as a multiple of the viscosity scale (r = factor·μ). 30 measured best
    /// on the 1 × 3 mm duct and the square near arrest (10 and 100 took 1.4–3× more
    /// iterations to the same tolerance).
    pub r_factor: f64,
    /// Multiplier step ρ: λ ← λ + ρ r (∇u − q); ALG2 converges for 0 < ρ < (1 + √5)/2
    /// (Glowinski), and over-relaxation speeds it up.
    pub relaxation: f64,
    /// Stop when the estimated remaining error of u and the strain-rate residual, both
    /// relative to the Newtonian solution at the same G, are below this. ALG2 converges
    /// linearly, so the remaining error is estimated from the increment δ and the observed
    /// contraction c as δ·c/(1 − c).
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Default for Alg2Params {
    fn default() -> Self {
        Alg2Params { r_factor: 30.0, relaxation: 1.5, tolerance: 1e-6, max_iterations: 50_000 }
    }
}

/// (q, λ) at the quadrature points: an ALG2 solve's state, kept to warm-start the next.
type Warm = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// What an ALG2 run did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Alg2Info {
    pub iterations: usize,
    /// Last ‖u_{k+1} − u_k‖ / ‖u_N‖ (L2).
    pub velocity_increment: f64,
    /// Estimated remaining error of u, relative to ‖u_N‖: increment · c/(1 − c).
    pub estimated_error: f64,
    /// Last ‖∇u − q‖ / ‖∇u_N‖ (L2): the strain-rate multiplier residual.
    pub residual: f64,
    pub converged: bool,
}

/// Errors of the duct solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DuctError {
    #[error("bad duct mesh: {0}")]
    Mesh(String),
    #[error("{0}")]
    Solve(#[from] SolveError),
    #[error(
        "did not converge in {} iterations: estimated velocity error {:.3e}, strain-rate residual {:.3e} (tolerance {:.1e})",
        .info.iterations, .info.estimated_error, .info.residual, .tolerance
    )]
    NotConverged { info: Alg2Info, tolerance: f64, last: Box<DuctSolution> },
    #[error("{0}")]
    Input(String),
}

/// A duct problem: the cross-section space and the fluid.
pub struct Duct {
    pub space: Space,
    pub viscous: Viscous,
    /// τ0 at every quadrature point (element-major), Pa.
    pub tau0: Vec<f64>,
    /// Quadrature points per element and their physical weights (element-major), and the
    /// basis gradients there.
    qp_per_el: usize,
    weights: Vec<f64>,
    grads: Vec<[f64; 2]>,
    points: Vec<[f64; 2]>,
    pattern: Pattern,
    /// ∫ φ_i dΩ per free DOF (the load of a unit gradient) and per DOF (for Q).
    load: Vec<f64>,
    lumped: Vec<f64>,
}

/// A velocity field with its flow rate and yielded state.
#[derive(Clone, PartialEq)]
pub struct DuctSolution {
    /// Pressure gradient G = Δp/L, Pa/m.
    pub gradient: f64,
    /// Velocity at every DOF, m/s.
    pub u: Vec<f64>,
    /// Flow rate Q = ∫ u dΩ, m³/s.
    pub flow_rate: f64,
    /// Whether each quadrature point is unyielded (q = 0).
    pub unyielded: Vec<bool>,
    /// Fraction of the section's area that is unyielded.
    pub unyielded_fraction: f64,
    pub info: Alg2Info,
    /// Warm start for the next solve: (q, λ) at the quadrature points.
    state: Option<Warm>,
}

impl Duct {
    /// Sets up the duct on `mesh` (the cross-section, metres) with no slip on its whole
    /// boundary; `tau0(x, y)` gives the yield stress in Pa.
    pub fn new(mesh: &Mesh, order: Order, viscous: Viscous, tau0: impl Fn(f64, f64) -> f64 + Sync) -> Result<Duct, DuctError> {
        let space = Space::new(mesh, order).map_err(DuctError::Mesh)?;
        // ∇u·∇v has degree 2(p − 1): one point for P1, three for P2
        let rule = quadrature::triangle(2 * (order.degree() - 1));
        let nq = rule.points.len();
        let ne = space.n_elements();
        let ref_grads: Vec<Vec<[f64; 2]>> = rule.points.iter().map(|p| order.gradients(*p)).collect();
        let nloc = order.nodes();
        let mut weights = Vec::with_capacity(ne * nq);
        let mut grads = Vec::with_capacity(ne * nq * nloc);
        let mut points = Vec::with_capacity(ne * nq);
        for e in 0..ne {
            let m = &space.maps[e];
            for (k, p) in rule.points.iter().enumerate() {
                weights.push(rule.weights[k] * m.det);
                points.push(m.point(*p));
                grads.extend(ref_grads[k].iter().map(|g| m.gradient(*g)));
            }
        }
        let tau: Vec<f64> = points.par_iter().map(|p| tau0(p[0], p[1])).collect();
        if let Some(bad) = tau.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(DuctError::Input(format!("yield stress must be finite and ≥ 0 Pa, got {bad}")));
        }
        let pattern = Pattern::new(&space, space.boundary_dofs());
        // ∫ φ_i dΩ: P1 corners A/3; P2 corners 0 and edges A/3 (exact)
        let mut lumped = vec![0.0; space.n_dofs];
        for e in 0..ne {
            let a = space.area(e);
            let d = space.element_dofs(e);
            match order {
                Order::P1 => d.iter().for_each(|&i| lumped[i as usize] += a / 3.0),
                Order::P2 => d[3..].iter().for_each(|&i| lumped[i as usize] += a / 3.0),
            }
        }
        let mut load = vec![0.0; pattern.n_free];
        for (d, &f) in pattern.free.iter().enumerate() {
            if f != u32::MAX {
                load[f as usize] = lumped[d];
            }
        }
        Ok(Duct { space, viscous, tau0: tau, qp_per_el: nq, weights, grads, points, pattern, load, lumped })
    }

    /// Quadrature points (x, y) in element-major order, m.
    pub fn quadrature_points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Quadrature weights (physical, m²) in the order of [`Self::quadrature_points`].
    pub fn quadrature_weights(&self) -> &[f64] {
        &self.weights
    }

    pub fn dofs(&self) -> usize {
        self.pattern.n_free
    }

    /// Cross-section area, m².
    pub fn area(&self) -> f64 {
        self.weights.iter().sum()
    }

    fn gradient_at(&self, u: &[f64], e: usize, k: usize) -> [f64; 2] {
        let nloc = self.space.order.nodes();
        let g = &self.grads[(e * self.qp_per_el + k) * nloc..(e * self.qp_per_el + k + 1) * nloc];
        let d = self.space.element_dofs(e);
        let mut out = [0.0; 2];
        for (i, &di) in d.iter().enumerate() {
            out[0] += g[i][0] * u[di as usize];
            out[1] += g[i][1] * u[di as usize];
        }
        out
    }

    fn stiffness(&self, coef: &[f64]) -> crate::fem::SparseSym {
        let nloc = self.space.order.nodes();
        let nq = self.qp_per_el;
        self.pattern
            .assemble(
                &self.space,
                |e, ke| {
                    ke.iter_mut().for_each(|v| *v = 0.0);
                    for k in 0..nq {
                        let q = e * nq + k;
                        let w = self.weights[q] * coef[q];
                        let g = &self.grads[q * nloc..(q + 1) * nloc];
                        for a in 0..nloc {
                            for b in 0..nloc {
                                ke[a * nloc + b] += w * (g[a][0] * g[b][0] + g[a][1] * g[b][1]);
                            }
                        }
                    }
                },
                None,
            )
            .0
    }

    fn expand(&self, free: &[f64]) -> Vec<f64> {
        self.pattern.free.iter().map(|&f| if f == u32::MAX { 0.0 } else { free[f as usize] }).collect()
    }

    /// Flow rate ∫ u dΩ of a DOF vector, m³/s.
    pub fn flow_rate_of(&self, u: &[f64]) -> f64 {
        u.iter().zip(&self.lumped).map(|(a, b)| a * b).sum()
    }

    /// L2 norm of a DOF vector's gradient, and of the vector (via the quadrature).
    fn norms(&self, u: &[f64]) -> (f64, f64) {
        let (mut g2, mut u2) = (0.0, 0.0);
        let ne = self.space.n_elements();
        for e in 0..ne {
            for k in 0..self.qp_per_el {
                let g = self.gradient_at(u, e, k);
                g2 += self.weights[e * self.qp_per_el + k] * (g[0] * g[0] + g[1] * g[1]);
            }
        }
        for (a, b) in u.iter().zip(&self.lumped) {
            u2 += a * a * b;
        }
        (g2.sqrt(), u2.sqrt())
    }

    /// Newtonian velocity for gradient G and viscosity μ: −μΔu = G.
    pub fn newtonian(&self, gradient: f64, viscosity: f64) -> Result<Vec<f64>, DuctError> {
        let coef = vec![viscosity; self.weights.len()];
        let k = self.stiffness(&coef);
        let mut s = CholeskySolver::new(&self.pattern)?;
        s.factor(&self.pattern, &k)?;
        let mut rhs: Vec<f64> = self.load.iter().map(|l| gradient * l).collect();
        s.solve(&mut rhs);
        Ok(self.expand(&rhs))
    }

    /// ALG2 at pressure gradient G (Pa/m), warm-started from `start` when given.
    pub fn solve_alg2(
        &self,
        gradient: f64,
        params: &Alg2Params,
        start: Option<&DuctSolution>,
    ) -> Result<DuctSolution, DuctError> {
        if !(gradient.is_finite() && gradient >= 0.0) {
            return Err(DuctError::Input(format!("pressure gradient must be finite and ≥ 0 Pa/m, got {gradient}")));
        }
        let nq_total = self.weights.len();
        let area = self.area();
        // viscosity scale: μ, or K γ̇ⁿ⁻¹ at the Newtonian-like rate G·√A/K^(1/n)
        let mu = self.viscous.scale(match self.viscous {
            Viscous::HerschelBulkley { consistency, index } => (gradient * area.sqrt() / consistency).powf(1.0 / index),
            Viscous::Bingham { .. } => 1.0,
        });
        let r = params.r_factor * mu;
        let coef = vec![r; nq_total];
        let k = self.stiffness(&coef);
        let mut solver = CholeskySolver::new(&self.pattern)?;
        solver.factor(&self.pattern, &k)?;
        // Newtonian reference (viscosity μ): the scales of the stopping rule
        let mut un: Vec<f64> = self.load.iter().map(|l| gradient * l).collect();
        solver.solve(&mut un);
        let un = self.expand(&un.iter().map(|v| v * r / mu).collect::<Vec<_>>());
        let (gn, uref) = self.norms(&un);
        let (gn, uref) = (gn.max(f64::MIN_POSITIVE), uref.max(f64::MIN_POSITIVE));
        let (mut q, mut lam) = match start.and_then(|s| s.state.clone()) {
            Some(s) if s.0.len() == nq_total => s,
            _ => (vec![[0.0; 2]; nq_total], vec![[0.0; 2]; nq_total]),
        };
        let mut u = start.map(|s| s.u.clone()).unwrap_or_else(|| vec![0.0; self.space.n_dofs]);
        let nloc = self.space.order.nodes();
        let nq = self.qp_per_el;
        let mut info = Alg2Info {
            iterations: 0,
            velocity_increment: f64::INFINITY,
            estimated_error: f64::INFINITY,
            residual: f64::INFINITY,
            converged: false,
        };
        let ne = self.space.n_elements();
        let mut history = Vec::new();
        for it in 1..=params.max_iterations {
            // 1. u-step
            let mut rhs: Vec<f64> = self.load.iter().map(|l| gradient * l).collect();
            for e in 0..ne {
                let d = self.space.element_dofs(e);
                for kq in 0..nq {
                    let p = e * nq + kq;
                    let f = [r * q[p][0] - lam[p][0], r * q[p][1] - lam[p][1]];
                    let g = &self.grads[p * nloc..(p + 1) * nloc];
                    for (i, &di) in d.iter().enumerate() {
                        let fi = self.pattern.free[di as usize];
                        if fi != u32::MAX {
                            rhs[fi as usize] += self.weights[p] * (f[0] * g[i][0] + f[1] * g[i][1]);
                        }
                    }
                }
            }
            solver.solve(&mut rhs);
            let unew = self.expand(&rhs);
            // 2. q-step and 3. multiplier update, pointwise
            let mut res2 = 0.0;
            for e in 0..ne {
                for kq in 0..nq {
                    let p = e * nq + kq;
                    let gu = self.gradient_at(&unew, e, kq);
                    let t = [lam[p][0] + r * gu[0], lam[p][1] + r * gu[1]];
                    let tn = (t[0] * t[0] + t[1] * t[1]).sqrt();
                    let tau = self.tau0[p];
                    q[p] = if tn <= tau {
                        [0.0, 0.0]
                    } else {
                        let m = self.shrink(tn - tau, r);
                        [m * t[0] / tn, m * t[1] / tn]
                    };
                    let d = [gu[0] - q[p][0], gu[1] - q[p][1]];
                    lam[p][0] += params.relaxation * r * d[0];
                    lam[p][1] += params.relaxation * r * d[1];
                    res2 += self.weights[p] * (d[0] * d[0] + d[1] * d[1]);
                }
            }
            let diff: Vec<f64> = unew.iter().zip(&u).map(|(a, b)| a - b).collect();
            let (_, du) = self.norms(&diff);
            u = unew;
            let inc = du / uref;
            history.push(inc);
            // observed contraction over the last 20 iterations
            let c = if history.len() > 20 {
                let old = history[history.len() - 21];
                if old > 0.0 { (inc / old).powf(1.0 / 20.0).min(0.9999) } else { 0.0 }
            } else {
                0.9999
            };
            let est = inc * c / (1.0 - c);
            info = Alg2Info {
                iterations: it,
                velocity_increment: inc,
                estimated_error: est,
                residual: res2.sqrt() / gn,
                converged: false,
            };
            if est <= params.tolerance && info.residual <= params.tolerance {
                info.converged = true;
                break;
            }
        }
        let unyielded: Vec<bool> = q.iter().map(|v| v[0] == 0.0 && v[1] == 0.0).collect();
        let un_area: f64 = unyielded.iter().zip(&self.weights).filter(|(y, _)| **y).map(|(_, w)| w).sum();
        let sol = DuctSolution {
            gradient,
            flow_rate: self.flow_rate_of(&u),
            u,
            unyielded,
            unyielded_fraction: un_area / area,
            info: info.clone(),
            state: Some((q, lam)),
        };
        if !info.converged {
            return Err(DuctError::NotConverged { info, tolerance: params.tolerance, last: Box::new(sol) });
        }
        Ok(sol)
    }

    /// |q| from the pointwise balance  Φ'(|q|) + r|q| = s, s = |t| − τ0 > 0.
    fn shrink(&self, s: f64, r: f64) -> f64 {
        match self.viscous {
            Viscous::Bingham { viscosity } => s / (viscosity + r),
            Viscous::HerschelBulkley { .. } => {
                // increasing in |q|: bracket [0, s/r], Newton-safeguarded bisection
                crate::flow::slit::monotone_root(|m| self.viscous.stress(m) + r * m - s, 0.0, s / r)
            }
        }
    }

    /// Solves at the pressure gradient that gives flow rate `target` (m³/s): bracketed
    /// root of the increasing Q(G), each evaluation an ALG2 solve warm-started from the last.
    /// Returns the solution, the number of ALG2 solves and their iterations in all.
    pub fn solve_for_flow_rate(
        &self,
        target: f64,
        params: &Alg2Params,
        rel_tol: f64,
    ) -> Result<(DuctSolution, usize, usize), DuctError> {
        if !(target.is_finite() && target > 0.0) {
            return Err(DuctError::Input(format!("flow rate must be finite and > 0 m³/s, got {target}")));
        }
        let (mut evals, mut total) = (0, 0);
        // Newtonian Q per unit G at the viscosity scale, then expand until Q(G) ≥ target
        let q1 = self.flow_rate_of(&self.newtonian(1.0, self.viscous.scale(1.0))?);
        let mut g_hi = target / q1;
        let mut best: Option<DuctSolution> = None;
        let mut sol_hi;
        loop {
            sol_hi = self.solve_alg2(g_hi, params, best.as_ref())?;
            evals += 1;
            total += sol_hi.info.iterations;
            if sol_hi.flow_rate >= target || evals > 60 {
                break;
            }
            best = Some(sol_hi);
            g_hi *= 2.0;
        }
        let (mut lo, mut qlo) = (if evals > 1 { g_hi / 2.0 } else { 0.0 }, best.as_ref().map_or(0.0, |b| b.flow_rate));
        let (mut hi, mut qhi) = (g_hi, sol_hi.flow_rate);
        let mut last = sol_hi;
        for _ in 0..200 {
            if (last.flow_rate - target).abs() <= rel_tol * target {
                break;
            }
            let x = lo + (target - qlo) * (hi - lo) / (qhi - qlo);
            let x = if x > lo && x < hi { x } else { 0.5 * (lo + hi) };
            let s = self.solve_alg2(x, params, Some(&last))?;
            evals += 1;
            total += s.info.iterations;
            if s.flow_rate < target {
                lo = x;
                qlo = s.flow_rate;
            } else {
                hi = x;
                qhi = s.flow_rate;
            }
            last = s;
            if (hi - lo) <= 4.0 * f64::EPSILON * hi {
                break;
            }
        }
        Ok((last, evals, total))
    }
}

impl std::fmt::Debug for DuctSolution {
    /// A summary: the fields are long vectors.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DuctSolution")
            .field("gradient", &self.gradient)
            .field("flow_rate", &self.flow_rate)
            .field("unyielded_fraction", &self.unyielded_fraction)
            .field("dofs", &self.u.len())
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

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
/// (e.g. Papanastasiou), by Picard iteration on η. Returns the solution (ALG2-style info:
/// `residual` is the last relative change) — no unyielded zones (η is finite everywhere).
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
    let mut info = Alg2Info {
        iterations: 0,
        velocity_increment: f64::INFINITY,
        estimated_error: f64::INFINITY,
        residual: f64::INFINITY,
        converged: false,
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
        info = Alg2Info {
            iterations: it,
            velocity_increment: rel,
            estimated_error: rel,
            residual: rel,
            converged: rel <= params.tolerance,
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

/// Exact Newtonian flow rate of an a × b rectangle (Boussinesq series; a ≤ b after sorting):
/// Q = (G a³ b / 12μ) [1 − (192 a / π⁵ b) Σ_{n odd} tanh(nπb/2a)/n⁵], summed to round-off.
pub fn rectangle_newtonian_flow_rate(a: f64, b: f64, gradient: f64, viscosity: f64) -> f64 {
    let (a, b) = (a.min(b), a.max(b));
    let mut sum = 0.0;
    let mut n = 1.0f64;
    loop {
        let term = (n * std::f64::consts::PI * b / (2.0 * a)).tanh() / n.powi(5);
        sum += term;
        if term < 1e-18 * sum {
            break;
        }
        n += 2.0;
    }
    gradient * a.powi(3) * b / (12.0 * viscosity) * (1.0 - 192.0 * a / (std::f64::consts::PI.powi(5) * b) * sum)
}

/// Critical pressure gradient below which a Bingham fluid in an a × b rectangle does not
/// flow (Mosolov–Miasnikov; the rectangle's Cheeger constant): G_c = τ0 (4 − π)/(a + b −
/// √((a − b)² + π a b)). For a square of side a, τ0/(G_c a) = 1/(2 + √π).
pub fn rectangle_arrest_gradient(a: f64, b: f64, tau0: f64) -> f64 {
    tau0 * (4.0 - std::f64::consts::PI) / (a + b - ((a - b).powi(2) + std::f64::consts::PI * a * b).sqrt())
}
