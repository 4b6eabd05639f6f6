//! Fully developed flow of a Bingham (or Herschel–Bulkley) fluid along a duct of any 2D
//! cross-section Ω, driven by the pressure gradient G = Δp/L, with no slip on ∂Ω and a yield
//! stress that may vary over the section, τ0(x, y).
//!
//! The axial velocity u minimises
//!   J(u) = ∫Ω [ Φ(|∇u|) + τ0 |∇u| − G u ] dΩ,   Φ(γ) = μγ²/2 (Bingham), Kγⁿ⁺¹/(n+1) (H–B),
//! a non-smooth convex problem (a variational inequality), solved *as such* by two methods on
//! the same discrete problem (∇u, τ0 and the yield term at the quadrature points: 1 per P1
//! element, 3 per P2 element, exact for ∇u·∇v):
//!
//! * [`alg2`]: the augmented Lagrangian ALG2 of Fortin & Glowinski (1983), linearly
//!   convergent, any viscous law;
//! * [`ipm`]: a path-following interior-point method on the conic form (Bleyer 2018), for
//!   Bingham fluids: Newton steps on a log barrier of the cones |∇u| ≤ t, quadratically
//!   convergent at each barrier value, which reaches 1e-10 where ALG2 levels off, and solves
//!   for a set flow rate directly (G is the multiplier of ∫u = Q).
//!
//! A regularised solver ([`regularised`]) beside them replaces the yield term by an
//! apparent viscosity (Papanastasiou or bi-viscous) and iterates Picard on it: the approach of
//! CFD codes, whose error and cost against the exact methods the report charts.

pub mod alg2;
pub mod ipm;
pub mod regularised;

pub use alg2::Alg2Params;
pub use ipm::IpmParams;
pub use regularised::{PicardParams, solve_regularised};

use crate::fem::basis::Order;
use crate::fem::quadrature;
use crate::fem::{CholeskySolver, Pattern, SolveError, Space};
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

/// The flow, relative to the Newtonian flow at the same G, below which the stopping rules
/// measure errors against the Newtonian scale instead of the current flow: an arrested duct
/// (u → 0 below the arrest gradient) stops once u is within the tolerance of this floor.
pub const ARREST_FLOOR: f64 = 1e-6;

/// (q, λ) at the quadrature points: an ALG2 solve's state, kept to warm-start the next.
type Warm = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// What a duct solve did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SolveInfo {
    /// ALG2 iterations, interior-point Newton steps, or Picard iterations.
    pub iterations: usize,
    /// Numeric factorisations of a matrix on the free DOFs (ALG2: one per value of r).
    pub factorisations: usize,
    /// Last change of u relative to the solution's scale (L2): ALG2's increment per
    /// iteration, the interior point's change between barrier values.
    pub velocity_increment: f64,
    /// Estimated remaining error of u relative to the solution's scale (module docs of each
    /// method say how it is estimated).
    pub estimated_error: f64,
    /// ALG2: the last ‖∇u − q‖ relative to the solution's ‖∇u‖ (the strain-rate multiplier
    /// residual); interior point: the duality-gap bound 2s∫τ0 relative to the dissipation
    /// ∫(μ|∇u|² + τ0|∇u|).
    pub residual: f64,
    pub converged: bool,
    /// (seconds since the solve began, flow rate in m³/s) as the solve went, when its
    /// parameters ask for it: what the flow page's error-against-time chart draws.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub trace: Vec<(f64, f64)>,
}

/// Errors of the duct solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DuctError {
    #[error("bad duct mesh: {0}")]
    Mesh(String),
    #[error("{0}")]
    Solve(#[from] SolveError),
    #[error(
        "did not converge in {} iterations: estimated velocity error {:.3e}, residual {:.3e} (tolerance {:.1e})",
        .info.iterations, .info.estimated_error, .info.residual, .tolerance
    )]
    NotConverged { info: SolveInfo, tolerance: f64, last: Box<DuctSolution> },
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
    pub info: SolveInfo,
    /// Warm start for the next ALG2 solve: (q, λ) at the quadrature points.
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

    /// The stiffness Σ_p w_p c_p B_pᵀ B_p of a scalar coefficient at every quadrature point.
    fn stiffness(&self, coef: &[f64]) -> crate::fem::SparseSym {
        self.tensor_stiffness(&coef.iter().map(|&c| [c, 0.0, c]).collect::<Vec<_>>())
    }

    fn expand(&self, free: &[f64]) -> Vec<f64> {
        self.pattern.free.iter().map(|&f| if f == u32::MAX { 0.0 } else { free[f as usize] }).collect()
    }

    /// Flow rate ∫ u dΩ of a DOF vector, m³/s.
    pub fn flow_rate_of(&self, u: &[f64]) -> f64 {
        u.iter().zip(&self.lumped).map(|(a, b)| a * b).sum()
    }

    /// L2 norm of a DOF vector (the lumped weights of [`Self::flow_rate_of`]), without the
    /// gradient pass of [`Self::norms`].
    fn l2(&self, u: &[f64]) -> f64 {
        u.iter().zip(&self.lumped).map(|(a, b)| a * a * b).sum::<f64>().sqrt()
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

    /// ∇u at every quadrature point (element-major).
    fn gradients(&self, u: &[f64]) -> Vec<[f64; 2]> {
        let nq = self.qp_per_el;
        (0..self.space.n_elements() * nq).map(|p| self.gradient_at(u, p / nq, p % nq)).collect()
    }

    /// Σ_p w_p B_pᵀ f_p over the free DOFs: the load of a flux f at the quadrature points
    /// (the weak divergence ∫ f·∇v dΩ).
    fn weak_divergence(&self, flux: &[[f64; 2]]) -> Vec<f64> {
        let nloc = self.space.order.nodes();
        let nq = self.qp_per_el;
        let mut out = vec![0.0; self.pattern.n_free];
        for e in 0..self.space.n_elements() {
            let d = self.space.element_dofs(e);
            for kq in 0..nq {
                let p = e * nq + kq;
                let f = flux[p];
                let g = &self.grads[p * nloc..(p + 1) * nloc];
                for (i, &di) in d.iter().enumerate() {
                    let fi = self.pattern.free[di as usize];
                    if fi != u32::MAX {
                        out[fi as usize] += self.weights[p] * (f[0] * g[i][0] + f[1] * g[i][1]);
                    }
                }
            }
        }
        out
    }

    /// The stiffness Σ_p w_p B_pᵀ C_p B_p of a symmetric 2 × 2 coefficient C_p = [c0 c1; c1 c2]
    /// at every quadrature point.
    fn tensor_stiffness(&self, coef: &[[f64; 3]]) -> crate::fem::SparseSym {
        let nloc = self.space.order.nodes();
        let nq = self.qp_per_el;
        self.pattern
            .assemble(
                &self.space,
                |e, ke| {
                    ke.iter_mut().for_each(|v| *v = 0.0);
                    for k in 0..nq {
                        let q = e * nq + k;
                        let [c0, c1, c2] = coef[q];
                        let w = self.weights[q];
                        let g = &self.grads[q * nloc..(q + 1) * nloc];
                        for a in 0..nloc {
                            let ca = [w * (c0 * g[a][0] + c1 * g[a][1]), w * (c1 * g[a][0] + c2 * g[a][1])];
                            for b in 0..nloc {
                                ke[a * nloc + b] += ca[0] * g[b][0] + ca[1] * g[b][1];
                            }
                        }
                    }
                },
                None,
            )
            .0
    }

    /// The fraction of the section's area where `unyielded` holds.
    fn area_fraction(&self, unyielded: &[bool]) -> f64 {
        let a: f64 = unyielded.iter().zip(&self.weights).filter(|(y, _)| **y).map(|(_, w)| w).sum();
        a / self.area()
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
