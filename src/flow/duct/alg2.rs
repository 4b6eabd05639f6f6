//! ALG2, the augmented Lagrangian of Fortin & Glowinski (1983), on the duct problem: with
//! q ≈ ∇u, a multiplier λ (the stress) and r > 0, iterate
//! 1. u:  r ∫∇u·∇v = ∫ G v + ∫ (r q − λ)·∇v      (one matrix r·K, factored per value of r),
//! 2. q:  pointwise, t = λ + r∇u;  q = 0 if |t| ≤ τ0, else q = ((|t| − τ0)/(μ + r)) t/|t|
//!    (for H–B, |q| solves K|q|ⁿ + r|q| = |t| − τ0),
//! 3. λ ← λ + ρ r (∇u − q).
//!
//! Unyielded zones are where q = 0 exactly. A cold solve starts from the Newtonian solution
//! (u_N, q = ∇u_N, λ = μ∇u_N: the exact fixed point when τ0 = 0, so a Newtonian duct takes
//! one iteration). r is balanced on the way (Boyd et al. 2011, §3.4.1): doubled while the
//! strain-rate residual ‖∇u − q‖ exceeds ten times the change of q per iteration, halved in
//! the opposite case, a bounded number of times so that the iteration keeps its convergence.
//! The stopping rule is relative to the current flow (‖u‖, ‖∇u‖), with [`super::ARREST_FLOOR`] times the
//! Newtonian flow as a floor so that an arrested duct (u → 0) stops too.

use super::{ARREST_FLOOR, Duct, DuctError, DuctSolution, SolveInfo, Viscous};
use crate::fem::CholeskySolver;

/// ALG2 parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alg2Params {
    /// Starting augmentation r as a multiple of the viscosity scale (r = factor·μ). 30
    /// measured best on the 1 × 3 mm duct and the square near arrest (10 and 100 took
    /// 1.4–3× more iterations to the same tolerance).
    pub r_factor: f64,
    /// Multiplier step ρ: λ ← λ + ρ r (∇u − q); ALG2 converges for 0 < ρ < (1 + √5)/2
    /// (Glowinski), and over-relaxation speeds it up.
    pub relaxation: f64,
    /// Stop when the estimated remaining error of u and the strain-rate residual, relative to
    /// the current ‖u‖ and ‖∇u‖ (floored at [`ARREST_FLOOR`] times the Newtonian solution's),
    /// are below this. ALG2 converges linearly, so the remaining error is estimated from the
    /// increment δ and the observed contraction c as δ·c/(1 − c).
    pub tolerance: f64,
    pub max_iterations: usize,
    /// How many times r may be rebalanced (0: fixed r).
    pub max_r_changes: usize,
    /// Record (time, Q) in [`SolveInfo::trace`] every this many iterations (0: never).
    pub trace_every: usize,
}

impl Default for Alg2Params {
    fn default() -> Self {
        Alg2Params { r_factor: 30.0, relaxation: 1.5, tolerance: 1e-6, max_iterations: 50_000, max_r_changes: 8, trace_every: 0 }
    }
}

/// Iterations between two looks at the balance of the residuals.
const BALANCE_EVERY: usize = 20;

impl Duct {
    /// ALG2 at pressure gradient G (Pa/m), warm-started from `start` when given, else from
    /// the Newtonian solution.
    pub fn solve_alg2(
        &self,
        gradient: f64,
        params: &Alg2Params,
        start: Option<&DuctSolution>,
    ) -> Result<DuctSolution, DuctError> {
        if !(gradient.is_finite() && gradient >= 0.0) {
            return Err(DuctError::Input(format!("pressure gradient must be finite and ≥ 0 Pa/m, got {gradient}")));
        }
        let clock = std::time::Instant::now();
        let nq_total = self.weights.len();
        let area = self.area();
        // viscosity scale: μ, or K γ̇ⁿ⁻¹ at the Newtonian-like rate G·√A/K^(1/n)
        let mu = self.viscous.scale(match self.viscous {
            Viscous::HerschelBulkley { consistency, index } => (gradient * area.sqrt() / consistency).powf(1.0 / index),
            Viscous::Bingham { .. } => 1.0,
        });
        let mut r = params.r_factor * mu;
        let mut solver = CholeskySolver::new(&self.pattern)?;
        solver.factor(&self.pattern, &self.stiffness(&vec![r; nq_total]))?;
        let mut factorisations = 1;
        // Newtonian solution (viscosity μ): the start and the floor of the stopping rule
        let mut un: Vec<f64> = self.load.iter().map(|l| gradient * l).collect();
        solver.solve(&mut un);
        let un = self.expand(&un.iter().map(|v| v * r / mu).collect::<Vec<_>>());
        let (gn, uref_n) = self.norms(&un);
        let floor_u = (ARREST_FLOOR * uref_n).max(f64::MIN_POSITIVE);
        let floor_g = (ARREST_FLOOR * gn).max(f64::MIN_POSITIVE);
        let (mut q, mut lam, mut u) = match start.and_then(|s| s.state.clone().map(|w| (w, s.u.clone()))) {
            Some(((q, lam), u)) if q.len() == nq_total => (q, lam, u),
            _ => {
                let g = self.gradients(&un);
                let lam = g.iter().map(|v| [mu * v[0], mu * v[1]]).collect();
                (g, lam, un.clone())
            }
        };
        let nq = self.qp_per_el;
        let mut info = SolveInfo {
            iterations: 0,
            factorisations,
            velocity_increment: f64::INFINITY,
            estimated_error: f64::INFINITY,
            residual: f64::INFINITY,
            converged: false,
            trace: Vec::new(),
        };
        let ne = self.space.n_elements();
        let mut history = Vec::new();
        let mut trace = Vec::new();
        let mut r_changes = 0;
        for it in 1..=params.max_iterations {
            // 1. u-step
            let flux: Vec<[f64; 2]> = q.iter().zip(&lam).map(|(q, l)| [r * q[0] - l[0], r * q[1] - l[1]]).collect();
            let mut rhs = self.weak_divergence(&flux);
            rhs.iter_mut().zip(&self.load).for_each(|(v, l)| *v += gradient * l);
            solver.solve(&mut rhs);
            let unew = self.expand(&rhs);
            // 2. q-step and 3. multiplier update, pointwise
            let (mut res2, mut g2, mut dq2) = (0.0, 0.0, 0.0);
            for e in 0..ne {
                for kq in 0..nq {
                    let p = e * nq + kq;
                    let gu = self.gradient_at(&unew, e, kq);
                    let t = [lam[p][0] + r * gu[0], lam[p][1] + r * gu[1]];
                    let tn = (t[0] * t[0] + t[1] * t[1]).sqrt();
                    let tau = self.tau0[p];
                    let qn = if tn <= tau {
                        [0.0, 0.0]
                    } else {
                        let m = self.shrink(tn - tau, r);
                        [m * t[0] / tn, m * t[1] / tn]
                    };
                    let w = self.weights[p];
                    dq2 += w * ((qn[0] - q[p][0]).powi(2) + (qn[1] - q[p][1]).powi(2));
                    q[p] = qn;
                    let d = [gu[0] - qn[0], gu[1] - qn[1]];
                    lam[p][0] += params.relaxation * r * d[0];
                    lam[p][1] += params.relaxation * r * d[1];
                    res2 += w * (d[0] * d[0] + d[1] * d[1]);
                    g2 += w * (gu[0] * gu[0] + gu[1] * gu[1]);
                }
            }
            let diff: Vec<f64> = unew.iter().zip(&u).map(|(a, b)| a - b).collect();
            let du = self.l2(&diff);
            let unorm = self.l2(&unew);
            u = unew;
            let inc = du / unorm.max(floor_u);
            history.push(inc);
            // observed contraction over the last 20 iterations at this r
            let c = if history.len() > 20 {
                let old = history[history.len() - 21];
                if old > 0.0 { (inc / old).powf(1.0 / 20.0).min(0.9999) } else { 0.0 }
            } else {
                0.9999
            };
            let est = inc * c / (1.0 - c);
            info = SolveInfo {
                iterations: it,
                factorisations,
                velocity_increment: inc,
                estimated_error: est,
                residual: res2.sqrt() / g2.sqrt().max(floor_g),
                converged: false,
                trace: Vec::new(),
            };
            if params.trace_every > 0 && it % params.trace_every == 0 {
                trace.push((clock.elapsed().as_secs_f64(), self.flow_rate_of(&u)));
            }
            if est <= params.tolerance && info.residual <= params.tolerance {
                info.converged = true;
                break;
            }
            // residual balancing: both residuals in strain-rate units
            if it % BALANCE_EVERY == 0 && r_changes < params.max_r_changes {
                let (primal, dual) = (res2.sqrt(), dq2.sqrt());
                let factor = if primal > 10.0 * dual {
                    2.0
                } else if dual > 10.0 * primal {
                    0.5
                } else {
                    1.0
                };
                if factor != 1.0 {
                    r *= factor;
                    solver.factor(&self.pattern, &self.stiffness(&vec![r; nq_total]))?;
                    factorisations += 1;
                    r_changes += 1;
                    history.clear();
                }
            }
        }
        info.factorisations = factorisations;
        info.trace = trace;
        let unyielded: Vec<bool> = q.iter().map(|v| v[0] == 0.0 && v[1] == 0.0).collect();
        let sol = DuctSolution {
            gradient,
            flow_rate: self.flow_rate_of(&u),
            unyielded_fraction: self.area_fraction(&unyielded),
            u,
            unyielded,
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

    /// Solves at the pressure gradient that gives flow rate `target` (m³/s) by ALG2: a
    /// bracketed root of the increasing Q(G), each evaluation an ALG2 solve warm-started from
    /// the last. Returns the solution, the number of ALG2 solves and their iterations in all.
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
