//! The magnetostatic vector-potential problem and its solvers.
//!
//! **Planar** (x, y; A = A_z): B = (∂A/∂y, −∂A/∂x), and −∇·(ν∇A) = J_z. **Axisymmetric**
//! (x = r, y = z; A = A_φ): B = (−∂A/∂z, ∂A/∂r + A/r), and the same energy principle with the
//! volume element 2πr dr dz. Both read, for test functions φ_i with "curl vectors" c_i
//! (planar c_i = (∂φ_i/∂y, −∂φ_i/∂x); axisymmetric c_i = (−∂φ_i/∂z, ∂φ_i/∂r + φ_i/r)),
//!
//!   R_i(A) = ∫ ν(|B|²) B·c_i dV − ∫ J φ_i dV = 0,   B = Σ_j A_j c_j,
//!
//! with dV = depth·dA (planar) or 2πr·dA (axisymmetric), so that ½AᵀKA is the stored energy
//! in joules. Newton's Jacobian is exact: K_ij = ∫ [ν c_i·c_j + 2 (dν/dB²)(B·c_i)(B·c_j)] dV,
//! symmetric positive definite for a monotone B–H curve, solved by sparse Cholesky with one
//! symbolic factorisation reused across steps and currents (later steps by CG preconditioned
//! with the last factor where that is cheaper). A line search on the energy Π(A) =
//! ∫ w(B) dV − ∫ J A dV, convex, guards the Newton step; Picard (ν frozen at the last
//! iterate) is the fallback and the comparison.
//!
//! **Open boundary** (FEMM's asymptotic boundary condition): on a circle of radius r0 about
//! the origin (axisymmetric: a sphere about a point of the axis, seen as a half circle), the
//! exterior field is taken to be its lowest harmonic n. Planar: A_z ~ cos(nθ + α)/ρⁿ, so
//! ∂A/∂ρ + (n/r0)A = 0. Axisymmetric: A_φ ~ P_n¹(cos θ)/Rⁿ⁺¹ (n = 1 the dipole, sin θ/R²), so
//! ∂(rA)/∂R + (n/R0) rA = 0, i.e. ∂A/∂n + (n_r/r)A = −(n/R0)A, and ∂A/∂n + (n_r/r)A is
//! exactly the tangential H·ν⁻¹ that integration by parts leaves on the boundary. Both give
//! the same symmetric positive term in the energy and the residual,
//!
//!   ½ ν0 (n/r0) ∮_Γ A² dS,   K_ij += ν0 (n/r0) ∮_Γ φ_i φ_j dS,
//!
//! dS = depth·ds (planar) or 2πr ds (axisymmetric), which is the energy of the exterior field
//! (½ν0∮A(−∂A/∂n)dS for a decaying harmonic), so [`FieldProblem::energies`] adds it. The
//! boundary must lie in air (ν0). Harmonic m > n of the true exterior field is reflected
//! with the factor (m − n)/(m + n)·(ρ/r0)^{2m} at radius ρ (planar), against (ρ/r0)^{2m} for
//! A = 0: for n = 1 the box error falls as r0⁻⁴ (a general source, m = 2) or r0⁻⁶ (a source
//! with odd harmonics only), against r0⁻² for A = 0. Edge integrals by 3-point Gauss
//! (exact for P1 and P2 on straight edges, r-weighted included).
//!
//! Quadrature: planar P1 one point (exact: B is constant per element, as is a region's J),
//! planar P2 six points (degree 4: exact for the stiffness, and keeps the optimal L2 rate for
//! a smooth source), axisymmetric P1 three and P2 six points (the 1/r terms are not
//! polynomial; the error converges with the mesh). P2 uses straight-edged triangles.

use crate::fem::assembly::ASSEMBLY_BLOCK;
use crate::fem::quadrature;
use crate::fem::solve::{CholeskySolver, SolveError};
use crate::fem::{Order, Pattern, Space, SparseSym};
use crate::field::material::Material;
use rayon::prelude::*;

mod newton;

/// How the 2D model extends out of plane.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Formulation {
    /// x–y section of a device `depth` metres deep.
    Planar { depth: f64 },
    /// r–z half plane (x = r ≥ 0), rotationally symmetric about the z axis.
    Axisymmetric,
}

/// Newton / Picard parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldParams {
    /// Stop when ‖R‖ ≤ tolerance·‖F‖ (F the source vector) and the last update is below
    /// tolerance relative to A.
    pub tolerance: f64,
    pub max_iterations: usize,
    pub method: Method,
    /// Line search on the energy along the Newton step (Newton only; see
    /// `FieldProblem::line_search`).
    pub line_search: bool,
    /// Picard under-relaxation ω: A ← A + ω (A_Picard − A). Plain Picard (ω = 1) cycles
    /// between two states once iron is near its knee; ω = ½ damps that.
    pub relaxation: f64,
    /// After a full Newton step that lowered ‖R‖, solve the next step by CG preconditioned
    /// with the last factorisation (refactoring when CG is not on course to converge within
    /// `inner_max_iterations`) instead of refactoring.
    pub reuse_factorisation: bool,
    /// Floor of the CG step tolerance (relative residual of the linear system); the
    /// tolerance used is max(0.1·‖R‖/‖F‖, 0.1·tolerance/(‖R‖/‖F‖)) clamped to
    /// [this, 1e-2].
    pub inner_tolerance: f64,
    pub inner_max_iterations: usize,
}

impl Default for FieldParams {
    fn default() -> Self {
        FieldParams {
            tolerance: 1e-10,
            max_iterations: 60,
            method: Method::Newton,
            line_search: true,
            relaxation: 1.0,
            reuse_factorisation: true,
            inner_tolerance: 1e-12,
            inner_max_iterations: 8,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Newton,
    Picard,
}

/// What a solve did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FieldInfo {
    pub method: Method,
    pub iterations: usize,
    /// ‖R‖/‖F‖ after each iteration (the first entry is the starting point).
    pub residuals: Vec<f64>,
    /// Line-search trial points beyond the full step, in all.
    pub halvings: usize,
    /// Numeric Cholesky factorisations (the rest of the steps reused one through PCG).
    pub factorisations: usize,
    /// Preconditioned CG iterations in all (those of abandoned CG runs included).
    pub inner_iterations: usize,
    pub converged: bool,
}

/// Errors of the field solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    #[error("bad field problem: {0}")]
    Input(String),
    #[error("{0}")]
    Solve(#[from] SolveError),
    #[error(
        "{:?} did not converge (stopped after {} iterations: at the cap, or 25 without a new lowest residual): last residuals {}",
        .info.method, .info.iterations, fmt_tail(&.info.residuals)
    )]
    NotConverged { info: FieldInfo, last: Box<FieldSolution> },
    #[error("{:?} diverged at iteration {}: residual {:.3e} (from {:.3e} at the start); the last residuals {}", .info.method, .info.iterations, .info.residuals.last().copied().unwrap_or(f64::NAN), .info.residuals.first().copied().unwrap_or(f64::NAN), fmt_tail(&.info.residuals))]
    Diverged { info: FieldInfo },
}

fn fmt_tail(r: &[f64]) -> String {
    let tail: Vec<String> = r.iter().rev().take(4).rev().map(|v| format!("{v:.3e}")).collect();
    tail.join(", ")
}

/// An open (asymptotic, "mixed") boundary: the edges of a circle of radius `radius` (m),
/// with the exterior field's lowest harmonic `harmonic` (1 for a coil or a dipole; module
/// doc).
#[derive(Clone, Debug, PartialEq)]
pub struct OpenBoundary {
    /// DOFs of each boundary edge: the two corners, then (P2) the edge DOF.
    pub edges: Vec<Vec<u32>>,
    pub radius: f64,
    pub harmonic: f64,
}

/// One boundary edge's term ν0 (n/r0) ∫ φ_i φ_j dS: its DOFs and the local matrix.
#[derive(Clone, Debug)]
struct RobinEdge {
    dofs: Vec<u32>,
    k: Vec<f64>,
}

/// A solution: A at every DOF (Wb/m planar, T·m axisymmetric A_φ).
#[derive(Clone, PartialEq)]
pub struct FieldSolution {
    pub a: Vec<f64>,
    pub info: FieldInfo,
}

impl std::fmt::Debug for FieldSolution {
    /// A summary: `a` is long.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let max = self.a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        f.debug_struct("FieldSolution").field("dofs", &self.a.len()).field("max_abs_a", &max).field("info", &self.info).finish()
    }
}

/// A discretised problem: the space, per-element material and source, Dirichlet values.
pub struct FieldProblem {
    pub space: Space,
    pub formulation: Formulation,
    pub materials: Vec<Material>,
    /// Material index of every element.
    pub element_material: Vec<usize>,
    /// Source current density of every element, A/m² (J_z planar, J_φ axisymmetric).
    pub element_current_density: Vec<f64>,
    /// Dirichlet DOFs and their values.
    pub fixed: Vec<(u32, f64)>,
    pub pattern: Pattern,
    nq: usize,
    /// dV per quadrature point (element-major), m³.
    weights: Vec<f64>,
    /// Curl vectors c_i and basis values φ_i per quadrature point (nloc each).
    curls: Vec<[f64; 2]>,
    values: Vec<f64>,
    points: Vec<[f64; 2]>,
    /// Source current density at every quadrature point, A/m².
    source: Vec<f64>,
    /// Permanent magnets: H_c per element (A/m, in the mesh plane), empty when there are none.
    /// In a magnet H = ν B − H_c (B = μ0μr(H + H_c)), so the weak form gains the source
    /// ∫ H_c·curl φ_i dV and the energy −∫ H_c·B dV; magnets do not scale with the currents.
    magnets: Vec<[f64; 2]>,
    /// Open-boundary edge terms.
    robin: Vec<RobinEdge>,
}

impl FieldProblem {
    /// Sets up the problem. `fixed` lists Dirichlet DOFs with values; in the axisymmetric
    /// formulation the DOFs on the axis (r = 0) are fixed to 0 as well.
    pub fn new(
        space: Space,
        formulation: Formulation,
        materials: Vec<Material>,
        element_material: Vec<usize>,
        element_current_density: Vec<f64>,
        fixed: Vec<(u32, f64)>,
    ) -> Result<FieldProblem, FieldError> {
        FieldProblem::with_open(space, formulation, materials, element_material, element_current_density, fixed, &[])
    }

    /// [`FieldProblem::new`] with open boundaries (module doc); with one, no Dirichlet DOF
    /// is needed (the boundary term makes the energy definite).
    pub fn with_open(
        space: Space,
        formulation: Formulation,
        materials: Vec<Material>,
        element_material: Vec<usize>,
        element_current_density: Vec<f64>,
        mut fixed: Vec<(u32, f64)>,
        open: &[OpenBoundary],
    ) -> Result<FieldProblem, FieldError> {
        let ne = space.n_elements();
        if element_material.len() != ne || element_current_density.len() != ne {
            return Err(FieldError::Input("one material and one current density per element are needed".into()));
        }
        if let Some(&m) = element_material.iter().find(|&&m| m >= materials.len()) {
            return Err(FieldError::Input(format!("material index {m} out of range")));
        }
        if let Some(j) = element_current_density.iter().find(|j| !j.is_finite()) {
            return Err(FieldError::Input(format!("current density must be finite, got {j}")));
        }
        let order = space.order;
        let deg = match (formulation, order) {
            (Formulation::Planar { .. }, Order::P1) => 1,
            (Formulation::Planar { .. }, Order::P2) => 4,
            (Formulation::Axisymmetric, Order::P1) => 2,
            (Formulation::Axisymmetric, Order::P2) => 4,
        };
        if let Formulation::Planar { depth } = formulation
            && !(depth.is_finite() && depth > 0.0)
        {
            return Err(FieldError::Input(format!("depth must be > 0 m, got {depth}")));
        }
        if formulation == Formulation::Axisymmetric {
            let size = space.coords.iter().fold(0.0f64, |m, c| m.max(c[0].abs()).max(c[1].abs()));
            if let Some(c) = space.coords.iter().find(|c| c[0] < -1e-12 * size) {
                return Err(FieldError::Input(format!("axisymmetric meshes lie in r = x ≥ 0; a node is at r = {:e} m", c[0])));
            }
            for (d, c) in space.coords.iter().enumerate() {
                if c[0].abs() <= 1e-12 * size {
                    fixed.push((d as u32, 0.0));
                }
            }
        }
        fixed.sort_by_key(|f| f.0);
        fixed.dedup_by_key(|f| f.0);
        if fixed.is_empty() && open.iter().all(|o| o.edges.is_empty()) {
            return Err(FieldError::Input(
                "no Dirichlet or open boundary: A is defined only up to a constant; give a boundary with a = 0".into(),
            ));
        }
        let robin = robin_edges(&space, formulation, open)?;
        let rule = quadrature::triangle(deg);
        let nq = rule.points.len();
        let nloc = order.nodes();
        let ref_g: Vec<Vec<[f64; 2]>> = rule.points.iter().map(|p| order.gradients(*p)).collect();
        let ref_v: Vec<Vec<f64>> = rule.points.iter().map(|p| order.values(*p)).collect();
        let mut weights = Vec::with_capacity(ne * nq);
        let mut curls = Vec::with_capacity(ne * nq * nloc);
        let mut values = Vec::with_capacity(ne * nq * nloc);
        let mut points = Vec::with_capacity(ne * nq);
        for e in 0..ne {
            let m = &space.maps[e];
            for k in 0..nq {
                let p = m.point(rule.points[k]);
                points.push(p);
                let (w, r) = match formulation {
                    Formulation::Planar { depth } => (rule.weights[k] * m.det * depth, 0.0),
                    Formulation::Axisymmetric => (rule.weights[k] * m.det * 2.0 * std::f64::consts::PI * p[0], p[0]),
                };
                weights.push(w);
                for i in 0..nloc {
                    let g = m.gradient(ref_g[k][i]);
                    let v = ref_v[k][i];
                    values.push(v);
                    curls.push(match formulation {
                        Formulation::Planar { .. } => [g[1], -g[0]],
                        Formulation::Axisymmetric => [-g[1], g[0] + v / r],
                    });
                }
            }
        }
        let dofs: Vec<u32> = fixed.iter().map(|f| f.0).collect();
        let pattern = Pattern::new(&space, &dofs);
        let source = (0..ne * nq).map(|q| element_current_density[q / nq]).collect();
        Ok(FieldProblem {
            space,
            formulation,
            materials,
            element_material,
            element_current_density,
            fixed,
            pattern,
            nq,
            weights,
            curls,
            values,
            points,
            source,
            magnets: Vec::new(),
            robin,
        })
    }

    /// Adds permanent magnets: H_c (A/m, in the mesh plane) of every element, [0, 0] outside
    /// magnets (the materials there should be linear: the recoil law of the magnet).
    pub fn with_magnets(mut self, hc: Vec<[f64; 2]>) -> FieldProblem {
        assert_eq!(hc.len(), self.space.n_elements(), "one H_c per element");
        self.magnets = if hc.iter().all(|h| h == &[0.0; 2]) { Vec::new() } else { hc };
        self
    }

    /// H_c of element `e`, A/m ([0, 0] outside magnets).
    pub fn coercivity(&self, e: usize) -> [f64; 2] {
        self.magnets.get(e).copied().unwrap_or([0.0; 2])
    }

    /// Replaces the source by a current density J(x, y) (A/m²) sampled at the quadrature
    /// points (manufactured solutions, distributed windings).
    pub fn with_source(mut self, j: impl Fn([f64; 2]) -> f64 + Sync) -> FieldProblem {
        self.source = self.points.par_iter().map(|p| j(*p)).collect();
        self
    }

    pub fn dofs(&self) -> usize {
        self.pattern.n_free
    }

    /// The round-off floor of the relative residual ‖R‖/‖F‖, 64 ε √n for n free DOFs (ε times
    /// the number of terms of a row sum, with a margin): Newton stops there whatever smaller
    /// tolerance it is given.
    pub fn residual_floor(&self) -> f64 {
        64.0 * f64::EPSILON * (self.pattern.n_free as f64).sqrt()
    }

    /// Quadrature points per element.
    pub fn points_per_element(&self) -> usize {
        self.nq
    }

    /// The source current density at quadrature point `q` (element-major), A/m².
    pub fn source_at(&self, q: usize) -> f64 {
        self.source[q]
    }

    /// Quadrature points (x, y) and their dV, element-major.
    pub fn quadrature(&self) -> (&[[f64; 2]], &[f64]) {
        (&self.points, &self.weights)
    }

    /// Basis values φ_i at every quadrature point (element-major, nloc each).
    pub fn basis_values(&self) -> &[f64] {
        &self.values
    }

    /// B at quadrature point q of element e (T).
    pub fn b_at(&self, a: &[f64], e: usize, k: usize) -> [f64; 2] {
        let nloc = self.space.order.nodes();
        let q = e * self.nq + k;
        let c = &self.curls[q * nloc..(q + 1) * nloc];
        let d = self.space.element_dofs(e);
        let mut b = [0.0; 2];
        for i in 0..nloc {
            let ai = a[d[i] as usize];
            b[0] += ai * c[i][0];
            b[1] += ai * c[i][1];
        }
        b
    }

    /// The energy functional Π(A) = ∫ w(|B|²) dV + ½ν0(n/r0)∮A² dS − ∫ H_c·B dV − scale·∫ J A dV (J),
    /// minimised by the solution (w the energy density of each material; the boundary term
    /// on open boundaries only).
    pub fn functional(&self, a: &[f64], scale: f64) -> f64 {
        let nloc = self.space.order.nodes();
        self.exterior_energy(a)
            + (0..self.space.n_elements())
                .into_par_iter()
                .map(|e| {
                    let mat = &self.materials[self.element_material[e]];
                    let d = self.space.element_dofs(e);
                    let mut t = 0.0;
                    for k in 0..self.nq {
                        let q = e * self.nq + k;
                        let b = self.b_at(a, e, k);
                        let av: f64 = (0..nloc).map(|i| a[d[i] as usize] * self.values[q * nloc + i]).sum();
                        let hc = self.coercivity(e);
                        let magnet = hc[0] * b[0] + hc[1] * b[1];
                        t += self.weights[q]
                            * (mat.energy_density(b[0] * b[0] + b[1] * b[1]) - magnet - scale * self.source[q] * av);
                    }
                    t
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum::<f64>()
    }

    /// The energy of the field outside the open boundaries, ½ ν0 (n/r0) ∮ A² dS (J; 0
    /// without open boundaries).
    pub fn exterior_energy(&self, a: &[f64]) -> f64 {
        let mut w = 0.0;
        for edge in &self.robin {
            let n = edge.dofs.len();
            for i in 0..n {
                for j in 0..n {
                    w += 0.5 * a[edge.dofs[i] as usize] * edge.k[i * n + j] * a[edge.dofs[j] as usize];
                }
            }
        }
        w
    }

    /// Whether the problem has an open boundary.
    pub fn has_open_boundary(&self) -> bool {
        !self.robin.is_empty()
    }

    /// The discrete Ampère law: with v the finite-element function that is 1 at the DOFs
    /// inside a region and 0 elsewhere, (∫ (ν B − H_c)·curl v dV, ∫ J v dV), source times `scale`.
    /// The first is the circulation of H around the region's boundary band, the second the
    /// current it encloses; a Galerkin solution makes them equal up to its residual.
    pub fn weak_circulation(&self, a: &[f64], scale: f64, inside: impl Fn([f64; 2]) -> bool) -> (f64, f64) {
        let nloc = self.space.order.nodes();
        let v: Vec<f64> = self.space.coords.iter().map(|c| if inside(*c) { 1.0 } else { 0.0 }).collect();
        let (mut circ, mut enclosed) = (0.0, 0.0);
        for e in 0..self.space.n_elements() {
            let d = self.space.element_dofs(e);
            if d.iter().all(|&i| v[i as usize] == 0.0) {
                continue;
            }
            let mat = &self.materials[self.element_material[e]];
            for k in 0..self.nq {
                let q = e * self.nq + k;
                let b = self.b_at(a, e, k);
                let (nu, _) = mat.nu(b[0] * b[0] + b[1] * b[1]);
                let hc = self.coercivity(e);
                let h = [nu * b[0] - hc[0], nu * b[1] - hc[1]];
                let w = self.weights[q];
                for i in 0..nloc {
                    let vi = v[d[i] as usize];
                    let c = self.curls[q * nloc + i];
                    circ += w * vi * (h[0] * c[0] + h[1] * c[1]);
                    enclosed += w * scale * self.source[q] * vi * self.values[q * nloc + i];
                }
            }
        }
        (circ, enclosed)
    }

    /// A full DOF vector from the free values and the Dirichlet values.
    pub fn expand(&self, free: &[f64]) -> Vec<f64> {
        let mut a: Vec<f64> = self.pattern.free.iter().map(|&f| if f == u32::MAX { 0.0 } else { free[f as usize] }).collect();
        for &(d, v) in &self.fixed {
            a[d as usize] = v;
        }
        a
    }
}

/// The edge terms ν0 (n/r0) ∫ φ_i φ_j dS of the open boundaries (module doc), by 3-point
/// Gauss on each straight edge.
fn robin_edges(space: &Space, formulation: Formulation, open: &[OpenBoundary]) -> Result<Vec<RobinEdge>, FieldError> {
    let gauss = [(0.5 - 0.5 * (0.6f64).sqrt(), 5.0 / 18.0), (0.5, 8.0 / 18.0), (0.5 + 0.5 * (0.6f64).sqrt(), 5.0 / 18.0)];
    let mut out = Vec::new();
    for o in open {
        if !(o.radius.is_finite() && o.radius > 0.0 && o.harmonic.is_finite() && o.harmonic >= 0.0) {
            return Err(FieldError::Input(format!(
                "open boundary: radius must be > 0 m and harmonic ≥ 0, got {} and {}",
                o.radius, o.harmonic
            )));
        }
        let c = o.harmonic / (crate::units::MU0 * o.radius);
        for d in &o.edges {
            let n = d.len();
            if !(n == 2 && space.order == Order::P1 || n == 3 && space.order == Order::P2) {
                return Err(FieldError::Input(format!("open boundary: an edge has {n} DOFs for {:?}", space.order)));
            }
            if let Some(&bad) = d.iter().find(|&&x| x as usize >= space.n_dofs) {
                return Err(FieldError::Input(format!("open boundary: DOF {bad} out of range")));
            }
            let (p0, p1) = (space.coords[d[0] as usize], space.coords[d[1] as usize]);
            let len = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
            let mut k = vec![0.0; n * n];
            for (t, w) in gauss {
                let phi: Vec<f64> = if n == 2 {
                    vec![1.0 - t, t]
                } else {
                    vec![(1.0 - t) * (1.0 - 2.0 * t), t * (2.0 * t - 1.0), 4.0 * t * (1.0 - t)]
                };
                let ds = w
                    * len
                    * match formulation {
                        Formulation::Planar { depth } => depth,
                        Formulation::Axisymmetric => 2.0 * std::f64::consts::PI * ((1.0 - t) * p0[0] + t * p1[0]),
                    };
                for i in 0..n {
                    for j in 0..n {
                        k[i * n + j] += c * ds * phi[i] * phi[j];
                    }
                }
            }
            out.push(RobinEdge { dofs: d.clone(), k });
        }
    }
    Ok(out)
}
