//! A path-following interior-point method for the Bingham duct, on the conic form of the
//! problem (Bleyer 2018):
//!   min Σ_p w_p [ μ|g_p|²/2 + τ0_p t_p ] − G ∫u,   g_p = ∇u(x_p),   |g_p| ≤ t_p,
//! with the barrier −s τ0_p log(t_p² − |g_p|²) on each cone (weighted by τ0_p, so that s is a
//! strain rate and the central t_p does not depend on τ0_p). t_p is eliminated exactly:
//! t = s + √(s² + ρ²), ρ = |g|, which leaves the smooth, strictly convex
//!   F_s(u) = Σ_p w_p [ μρ²/2 + τ0 (t − s log(2st)) ] − G ∫u,
//! whose gradient has the flux (μ + τ0/t) g and whose Hessian has the 2 × 2 coefficient
//! μI + (τ0/t)(I − g gᵀ/(t √(s² + ρ²))) at each point: a stiffness with the duct's pattern,
//! factored by the same sparse Cholesky as ALG2's.
//!
//! For each barrier value s, Newton's method with a line search on the slope minimises F_s (to a
//! decrement of 1 % of the duality-gap bound 2s Σ w τ0); then s ← s/σ. On the central path
//! J(u_s) − J* ≤ 2s Σ w τ0 (the barrier has parameter 2 per cone), and u_s − u* is O(s) where
//! the yield surfaces are not degenerate, so the remaining error of u is estimated from the
//! change between two barrier values as ‖u_s − u_{σs}‖/(σ − 1).
//!
//! At a set flow rate Q the constraint ∫u = Q replaces the load −G∫u: each Newton step
//! solves the Hessian against the gradient and against the load vector, and the pressure
//! gradient is the constraint's multiplier. One solve then answers what ALG2 needs a root
//! search of 5–10 solves for.

use super::{ARREST_FLOOR, Duct, DuctError, DuctSolution, SolveInfo, Viscous};
use crate::fem::CholeskySolver;

/// Interior-point parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpmParams {
    /// Stop when the estimated remaining error of u (relative to ‖u‖, floored at
    /// [`ARREST_FLOOR`] times the Newtonian ‖u_N‖), of G at a set flow rate, and the
    /// duality-gap bound relative to the dissipation ∫(μ|∇u|² + τ0|∇u|) are all below this.
    pub tolerance: f64,
    /// Barrier reduction σ per level (s ← s/σ): 10, a decade of the error per level, which
    /// takes 3–15 Newton steps a level on the 1 × 3 duct at Bi 0.2 and on the square near
    /// arrest (33–125 steps to 1e-10 in all; other values of σ are not measured).
    pub reduction: f64,
    pub max_newton: usize,
    /// Record (time, Q) in [`SolveInfo::trace`] after every Newton step.
    pub trace: bool,
}

impl Default for IpmParams {
    fn default() -> Self {
        IpmParams { tolerance: 1e-10, reduction: 10.0, max_newton: 1000, trace: false }
    }
}

/// What drives the flow.
#[derive(Clone, Copy, Debug)]
enum Drive {
    Gradient(f64),
    FlowRate(f64),
}

/// The barrier's smallest strain rate, relative to the Newtonian flow's: below it the
/// Hessian's plug entries (τ0/2s) reach 1e18 of the viscous ones and round-off rules.
const SMALLEST_BARRIER: f64 = 1e-18;

/// Newton steps at one barrier value before the solve is declared stalled: a level takes
/// 3–15 steps on the ducts measured (tests/models/flow_duct.rs) until round-off stops the
/// decrement from falling (below s ≈ 1e-15 γ_ref on the square), where it would go on forever.
const MAX_STEPS_PER_LEVEL: usize = 50;

/// One point's state at barrier s: ρ, √(s² + ρ²), t.
fn point(g: [f64; 2], s: f64) -> (f64, f64, f64) {
    let rho = g[0].hypot(g[1]);
    let rt = s.hypot(rho);
    (rho, rt, s + rt)
}

impl Duct {
    /// The interior-point solution at pressure gradient G (Pa/m).
    pub fn solve_ipm(&self, gradient: f64, params: &IpmParams) -> Result<DuctSolution, DuctError> {
        if !(gradient.is_finite() && gradient >= 0.0) {
            return Err(DuctError::Input(format!("pressure gradient must be finite and ≥ 0 Pa/m, got {gradient}")));
        }
        self.ipm(Drive::Gradient(gradient), params)
    }

    /// The interior-point solution at flow rate Q (m³/s); its `gradient` is the G that
    /// gives it.
    pub fn solve_ipm_flow_rate(&self, target: f64, params: &IpmParams) -> Result<DuctSolution, DuctError> {
        if !(target.is_finite() && target > 0.0) {
            return Err(DuctError::Input(format!("flow rate must be finite and > 0 m³/s, got {target}")));
        }
        self.ipm(Drive::FlowRate(target), params)
    }

    /// The step length along `step` from `u`: F_s is convex, so its slope along the step,
    /// φ'(α) = Σ_p w_p (μ + τ0/t) g_α·Δg − G∫Δu with g_α = g + αΔg, increases with α, and any α
    /// with φ'(α) ≤ 0 lowers F_s. The full Newton step when it qualifies, else the largest of
    /// the halvings that does, refined by regula falsi towards the line's minimum. Slopes are
    /// sums of O(1) terms where F_s's differences fall below its round-off at small s, which
    /// is what lets the barrier go down to 1e-15 of the Newtonian strain rate.
    fn step_length(&self, g: &[[f64; 2]], dg: &[[f64; 2]], s: f64, mu: f64, load_slope: f64) -> f64 {
        let slope = |alpha: f64| -> f64 {
            let mut d = -load_slope;
            for (p, (g, dg)) in g.iter().zip(dg).enumerate() {
                let ga = [g[0] + alpha * dg[0], g[1] + alpha * dg[1]];
                let tau = self.tau0[p];
                let c = if tau > 0.0 { mu + tau / point(ga, s).2 } else { mu };
                d += self.weights[p] * c * (ga[0] * dg[0] + ga[1] * dg[1]);
            }
            d
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        let (mut d_lo, mut d_hi) = (slope(0.0), slope(1.0));
        if d_hi <= 0.0 {
            return 1.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * hi;
            let d = slope(mid);
            if d <= 0.0 {
                (lo, d_lo) = (mid, d);
                break;
            }
            (hi, d_hi) = (mid, d);
        }
        for _ in 0..4 {
            let x = lo + (hi - lo) * (-d_lo) / (d_hi - d_lo);
            if !(x > lo && x < hi) {
                break;
            }
            let d = slope(x);
            if d <= 0.0 {
                (lo, d_lo) = (x, d);
            } else {
                (hi, d_hi) = (x, d);
            }
        }
        lo
    }

    fn ipm(&self, drive: Drive, params: &IpmParams) -> Result<DuctSolution, DuctError> {
        let clock = std::time::Instant::now();
        let mu = match self.viscous {
            Viscous::Bingham { viscosity } if viscosity > 0.0 => viscosity,
            _ => {
                return Err(DuctError::Input(
                    "the interior-point method solves Bingham ducts with a viscosity > 0; use ALG2 for Herschel–Bulkley".into(),
                ));
            }
        };
        if !(params.tolerance > 0.0 && params.reduction > 1.0) {
            return Err(DuctError::Input(format!(
                "interior point: the tolerance must be > 0 and the barrier reduction > 1, got {} and {}",
                params.tolerance, params.reduction
            )));
        }
        let nqt = self.weights.len();
        let mut solver = CholeskySolver::new(&self.pattern)?;
        solver.factor(&self.pattern, &self.stiffness(&vec![mu; nqt]))?;
        let mut factorisations = 1;
        // the Newtonian solution: the start, and the scales of the stopping rule
        let mut unit = self.load.clone();
        solver.solve(&mut unit);
        let q_unit = dot(&self.load, &unit);
        let newton_g = match drive {
            Drive::Gradient(g) => g,
            Drive::FlowRate(q) => q / q_unit,
        };
        let mut u: Vec<f64> = unit.iter().map(|v| v * newton_g).collect();
        let (gn, un) = self.norms(&self.expand(&u));
        let tau_int: f64 = self.tau0.iter().zip(&self.weights).map(|(t, w)| t * w).sum();
        let mut info = SolveInfo {
            iterations: 0,
            factorisations,
            velocity_increment: 0.0,
            estimated_error: 0.0,
            residual: 0.0,
            converged: true,
            trace: Vec::new(),
        };
        let area = self.area();
        let gamma_ref = gn / area.sqrt();
        if tau_int == 0.0 || gamma_ref == 0.0 {
            // Newtonian (or at rest): the start is the solution
            return Ok(self.ipm_solution(u, newton_g, 0.0, gamma_ref, info));
        }
        let floor_u = ARREST_FLOOR * un;
        let dissipation_n = mu * gn * gn;
        let mut s = gamma_ref;
        let mut gradient = newton_g;
        let mut previous: Option<(Vec<f64>, f64)> = None;
        let mut newton = 0;
        loop {
            // Newton on F_s
            let gap = 2.0 * s * tau_int;
            let level_start = newton;
            loop {
                if newton == params.max_newton || newton - level_start == MAX_STEPS_PER_LEVEL {
                    return Err(self.ipm_stalled(u, gradient, s, gamma_ref, (newton, factorisations), info, params));
                }
                newton += 1;
                let g = self.gradients(&self.expand(&u));
                let mut flux = Vec::with_capacity(nqt);
                let mut coef = Vec::with_capacity(nqt);
                for (p, g) in g.iter().enumerate() {
                    let tau = self.tau0[p];
                    if tau > 0.0 {
                        // C = c_par n nᵀ + c_perp (I − n nᵀ), both positive by construction
                        // (a − b g gᵀ cancels to round-off along g where s ≪ ρ)
                        let (rho, rt, t) = point(*g, s);
                        let c_perp = mu + tau / t;
                        let c_par = mu + tau * s / (t * rt);
                        let n = if rho > 0.0 { [g[0] / rho, g[1] / rho] } else { [1.0, 0.0] };
                        flux.push([c_perp * g[0], c_perp * g[1]]);
                        coef.push([
                            c_par * n[0] * n[0] + c_perp * n[1] * n[1],
                            (c_par - c_perp) * n[0] * n[1],
                            c_par * n[1] * n[1] + c_perp * n[0] * n[0],
                        ]);
                    } else {
                        flux.push([mu * g[0], mu * g[1]]);
                        coef.push([mu, 0.0, mu]);
                    }
                }
                let mut grad = self.weak_divergence(&flux);
                if let Drive::Gradient(gr) = drive {
                    grad.iter_mut().zip(&self.load).for_each(|(v, l)| *v -= gr * l);
                }
                if let Err(e) = solver.factor(&self.pattern, &self.tensor_stiffness(&coef)) {
                    if previous.is_none() {
                        return Err(e.into());
                    }
                    // the plug entries τ0/2s have outgrown the viscous ones past round-off
                    return Err(self.ipm_stalled(u, gradient, s, gamma_ref, (newton, factorisations), info, params));
                }
                factorisations += 1;
                let mut step = grad.clone();
                solver.solve(&mut step);
                if let Drive::FlowRate(_) = drive {
                    // the step stays on ∫u = Q: Δu = −H⁻¹∇F + ν H⁻¹l, ν = lᵀH⁻¹∇F / lᵀH⁻¹l = G
                    let mut b = self.load.clone();
                    solver.solve(&mut b);
                    let nu = dot(&self.load, &step) / dot(&self.load, &b);
                    step.iter_mut().zip(&b).for_each(|(v, b)| *v -= nu * b);
                    gradient = nu;
                }
                step.iter_mut().for_each(|v| *v = -*v);
                let decrement = -dot(&grad, &step);
                let step_norm = self.l2(&self.expand(&step));
                let unorm = self.l2(&self.expand(&u));
                // done at this s when the decrement is a small part of the gap and the step is
                // below what the barrier's O(s) error and the tolerance call for, or has stopped
                // contracting (the round-off floor of the plugs' τ0/2s entries)
                let small = step_norm <= 0.1 * params.tolerance.max(s / gamma_ref) * unorm.max(floor_u);
                if decrement <= 0.01 * gap && small {
                    break;
                }
                let g_step = self.gradients(&self.expand(&step));
                let load_slope = match drive {
                    Drive::Gradient(gr) => gr * dot(&self.load, &step),
                    Drive::FlowRate(_) => 0.0,
                };
                let alpha = self.step_length(&g, &g_step, s, mu, load_slope);
                u.iter_mut().zip(&step).for_each(|(u, d)| *u += alpha * d);
                if params.trace {
                    info.trace.push((clock.elapsed().as_secs_f64(), dot(&self.load, &u)));
                }
            }
            // one barrier value done: how far from the last one
            let full = self.expand(&u);
            let unorm = self.l2(&full);
            let scale = unorm.max(floor_u);
            let dissipation: f64 = self
                .gradients(&full)
                .iter()
                .zip(self.tau0.iter().zip(&self.weights))
                .map(|(g, (tau, w))| {
                    let rho = g[0].hypot(g[1]);
                    w * (mu * rho * rho + tau * rho)
                })
                .sum();
            info.residual = gap / dissipation.max(ARREST_FLOOR * dissipation_n);
            if let Some((u_prev, g_prev)) = &previous {
                let diff: Vec<f64> = u.iter().zip(u_prev).map(|(a, b)| a - b).collect();
                let du = self.l2(&self.expand(&diff));
                info.velocity_increment = du / scale;
                let est_u = info.velocity_increment / (params.reduction - 1.0);
                let est_g = match drive {
                    Drive::FlowRate(_) => (gradient - g_prev).abs() / gradient.abs() / (params.reduction - 1.0),
                    Drive::Gradient(_) => 0.0,
                };
                info.estimated_error = est_u.max(est_g);
                if info.estimated_error <= params.tolerance && info.residual <= params.tolerance {
                    break;
                }
            }
            if s < SMALLEST_BARRIER * gamma_ref {
                return Err(self.ipm_stalled(u, gradient, s, gamma_ref, (newton, factorisations), info, params));
            }
            // predictor: u_s − u* is O(s), so the next central point is about u_s + (u_s −
            // u_{σs})/σ (the difference keeps ∫u = Q); this keeps the first Newton step at the
            // new s from being damped to an eighth
            let next = match &previous {
                Some((u_prev, _)) => u.iter().zip(u_prev).map(|(a, b)| a + (a - b) / params.reduction).collect(),
                None => u.clone(),
            };
            previous = Some((std::mem::replace(&mut u, next), gradient));
            s /= params.reduction;
        }
        if let Drive::FlowRate(q) = drive {
            // each step keeps ∫u = Q to round-off, which a hundred of them add up: the drift
            // goes back along the Newtonian profile
            let drift = (q - dot(&self.load, &u)) / q_unit;
            u.iter_mut().zip(&unit).for_each(|(u, n)| *u += drift * n);
        }
        info.iterations = newton;
        info.factorisations = factorisations;
        info.converged = true;
        Ok(self.ipm_solution(u, gradient, s, gamma_ref, info))
    }

    /// The error of a solve that stops short of its tolerance, with the last iterate.
    #[allow(clippy::too_many_arguments)]
    fn ipm_stalled(
        &self,
        u: Vec<f64>,
        gradient: f64,
        s: f64,
        gamma_ref: f64,
        (iterations, factorisations): (usize, usize),
        mut info: SolveInfo,
        params: &IpmParams,
    ) -> DuctError {
        info.iterations = iterations;
        info.factorisations = factorisations;
        info.converged = false;
        let sol = self.ipm_solution(u, gradient, s, gamma_ref, info.clone());
        DuctError::NotConverged { info, tolerance: params.tolerance, last: Box::new(sol) }
    }

    /// The solution from free-DOF velocities at barrier `s`: a point is unyielded where its
    /// strain rate is below √(s γ_ref), the geometric mean of the barrier's O(s) plug rates and
    /// the flow's O(γ_ref) ones.
    fn ipm_solution(&self, u: Vec<f64>, gradient: f64, s: f64, gamma_ref: f64, info: SolveInfo) -> DuctSolution {
        let full = self.expand(&u);
        let cut = (s * gamma_ref).sqrt();
        let unyielded: Vec<bool> =
            self.gradients(&full).iter().zip(&self.tau0).map(|(g, &tau)| tau > 0.0 && g[0].hypot(g[1]) <= cut).collect();
        DuctSolution {
            gradient,
            flow_rate: self.flow_rate_of(&full),
            unyielded_fraction: self.area_fraction(&unyielded),
            u: full,
            unyielded,
            info,
            state: None,
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}
