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

use super::material::Material;
use crate::fem::assembly::ASSEMBLY_BLOCK;
use crate::fem::quadrature;
use crate::fem::solve::{CholeskySolver, SolveError};
use crate::fem::{Order, Pattern, Space, SparseSym};
use rayon::prelude::*;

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

    /// The source vector F_i = scale·∫ J φ_i dV + ∫ H_c·curl φ_i dV on the free DOFs (`scale`
    /// the factor on every current density; magnets are not scaled).
    fn source_vector(&self, scale: f64) -> Vec<f64> {
        let nloc = self.space.order.nodes();
        let mut f = vec![0.0; self.pattern.n_free];
        for e in 0..self.space.n_elements() {
            let d = self.space.element_dofs(e);
            let hc = self.coercivity(e);
            for k in 0..self.nq {
                let q = e * self.nq + k;
                if hc != [0.0; 2] {
                    for i in 0..nloc {
                        let fi = self.pattern.free[d[i] as usize];
                        if fi != u32::MAX {
                            let c = self.curls[q * nloc + i];
                            f[fi as usize] += self.weights[q] * (hc[0] * c[0] + hc[1] * c[1]);
                        }
                    }
                }
                let wj = self.weights[q] * scale * self.source[q];
                if wj == 0.0 {
                    continue;
                }
                for i in 0..nloc {
                    let fi = self.pattern.free[d[i] as usize];
                    if fi != u32::MAX {
                        f[fi as usize] += wj * self.values[q * nloc + i];
                    }
                }
            }
        }
        f
    }

    /// Residual R(A) = ∫ ν B·c_i dV − F_i on the free DOFs, F from [`Self::source_vector`].
    fn residual(&self, a: &[f64], f: &[f64]) -> Vec<f64> {
        let nloc = self.space.order.nodes();
        let ne = self.space.n_elements();
        let mut r: Vec<f64> = f.iter().map(|v| -v).collect();
        // a block of elements at a time, as in Pattern::assemble
        let mut local = vec![0.0; ASSEMBLY_BLOCK.min(ne) * nloc];
        for start in (0..ne).step_by(ASSEMBLY_BLOCK) {
            let end = (start + ASSEMBLY_BLOCK).min(ne);
            let block = &mut local[..(end - start) * nloc];
            block.par_chunks_mut(nloc).enumerate().for_each(|(i, out)| {
                let e = start + i;
                out.iter_mut().for_each(|v| *v = 0.0);
                let mat = &self.materials[self.element_material[e]];
                for k in 0..self.nq {
                    let q = e * self.nq + k;
                    let b = self.b_at(a, e, k);
                    let (nu, _) = mat.nu(b[0] * b[0] + b[1] * b[1]);
                    let wnu = self.weights[q] * nu;
                    for (o, c) in out.iter_mut().zip(&self.curls[q * nloc..(q + 1) * nloc]) {
                        *o += wnu * (b[0] * c[0] + b[1] * c[1]);
                    }
                }
            });
            for e in start..end {
                let out = &block[(e - start) * nloc..(e - start + 1) * nloc];
                for (i, &d) in self.space.element_dofs(e).iter().enumerate() {
                    let fi = self.pattern.free[d as usize];
                    if fi != u32::MAX {
                        r[fi as usize] += out[i];
                    }
                }
            }
        }
        // open boundaries: the term ν0 (n/r0) ∮ A v dS
        for edge in &self.robin {
            let n = edge.dofs.len();
            for (i, &d) in edge.dofs.iter().enumerate() {
                let fi = self.pattern.free[d as usize];
                if fi != u32::MAX {
                    r[fi as usize] += (0..n).map(|j| edge.k[i * n + j] * a[edge.dofs[j] as usize]).sum::<f64>();
                }
            }
        }
        r
    }

    /// The Jacobian (Newton) or the secant matrix K(ν) (Picard) at A.
    fn matrix(&self, a: &[f64], newton: bool) -> SparseSym {
        let nloc = self.space.order.nodes();
        let mut k = self
            .pattern
            .assemble(
                &self.space,
                |e, ke| {
                    ke.iter_mut().for_each(|v| *v = 0.0);
                    let mat = &self.materials[self.element_material[e]];
                    for k in 0..self.nq {
                        let q = e * self.nq + k;
                        let b = self.b_at(a, e, k);
                        let (nu, dnu) = mat.nu(b[0] * b[0] + b[1] * b[1]);
                        let w = self.weights[q];
                        let c = &self.curls[q * nloc..(q + 1) * nloc];
                        for i in 0..nloc {
                            let bi = b[0] * c[i][0] + b[1] * c[i][1];
                            for jj in 0..nloc {
                                let mut v = nu * (c[i][0] * c[jj][0] + c[i][1] * c[jj][1]);
                                if newton {
                                    v += 2.0 * dnu * bi * (b[0] * c[jj][0] + b[1] * c[jj][1]);
                                }
                                ke[i * nloc + jj] += w * v;
                            }
                        }
                    }
                },
                None,
            )
            .0;
        // the open-boundary term is linear: the same in the Jacobian and the secant matrix
        let p = &self.pattern;
        for edge in &self.robin {
            let n = edge.dofs.len();
            for (li, &di) in edge.dofs.iter().enumerate() {
                for (lj, &dj) in edge.dofs.iter().enumerate() {
                    let (i, j) = (p.free[di as usize], p.free[dj as usize]);
                    if i == u32::MAX || j == u32::MAX || i < j {
                        continue;
                    }
                    let (s, t) = (p.col_ptr[j as usize] as usize, p.col_ptr[j as usize + 1] as usize);
                    // an edge's DOFs share a triangle, so the pattern holds the pair
                    if let Ok(pos) = p.row_idx[s..t].binary_search(&i) {
                        k.values[s + pos] += edge.k[li * n + lj];
                    }
                }
            }
        }
        k
    }

    /// Line search along the Newton step d from the free values `free` (residual `r`).
    /// The energy Π(A + αd) is convex in α, with derivative g(α) = d·R(A + αd), increasing,
    /// and g(0) = d·R < 0 for a step from a positive definite system; the full step is taken
    /// when g(1) ≤ 0 (the energy still falls at α = 1), else α in (0, 1) with
    /// −½|g(0)| ≤ g(α) ≤ 0, found by regula falsi (Illinois) on the bracket: the energy falls
    /// all the way to such an α, which lies close to the minimiser along d. Unlike
    /// backtracking on ‖R‖, this accepts the long early steps along which ‖R‖ first grows
    /// and the energy falls (the valve's Newton path went from 8–11 to 7–10 iterations), and
    /// it needs no energy values (whose differences drown in round-off near the solution).
    /// A step that is not a descent direction (g(0) ≥ 0) falls back to halving α until ‖R‖
    /// falls. `f` is the source vector, `extra` counts the trial points beyond α = 1.
    /// Returns (α, A + αd, R(A + αd)).
    fn line_search(
        &self,
        free: &[f64],
        step: &[f64],
        r: &[f64],
        f: &[f64],
        floor: f64,
        extra: &mut usize,
    ) -> (f64, Vec<f64>, Vec<f64>) {
        let at = |alpha: f64| {
            let trial: Vec<f64> = free.iter().zip(step).map(|(x, d)| x + alpha * d).collect();
            let rt = self.residual(&self.expand(&trial), f);
            let g: f64 = rt.iter().zip(step).map(|(x, y)| x * y).sum();
            (trial, rt, g)
        };
        let g0: f64 = r.iter().zip(step).map(|(x, y)| x * y).sum();
        let (trial, rt, g1) = at(1.0);
        let r0 = norm(r);
        if g0 >= 0.0 || !g0.is_finite() {
            let (mut alpha, mut trial, mut rt) = (1.0, trial, rt);
            while norm(&rt) > (1.0 - 1e-4 * alpha) * r0 && norm(&rt) > floor && alpha > 1e-6 {
                alpha *= 0.5;
                *extra += 1;
                (trial, rt, _) = at(alpha);
            }
            return (alpha, trial, rt);
        }
        // near the solution g(1) is round-off: a full step that lowers ‖R‖ is taken as well
        if g1 <= 0.0 || norm(&rt) <= floor || (g1 <= -0.5 * g0 && norm(&rt) <= (1.0 - 1e-4) * r0) {
            return (1.0, trial, rt);
        }
        let (mut lo, mut g_lo, mut hi, mut g_hi) = (0.0, g0, 1.0, g1);
        let mut best = None;
        let mut last_side = 0;
        for _ in 0..30 {
            let alpha = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
            *extra += 1;
            let (trial, rt, g) = at(alpha);
            if g <= 0.0 {
                let done = g >= 0.5 * g0;
                best = Some((alpha, trial, rt));
                if done {
                    break;
                }
                (lo, g_lo) = (alpha, g);
                if last_side == -1 {
                    g_hi *= 0.5;
                }
                last_side = -1;
            } else {
                (hi, g_hi) = (alpha, g);
                if last_side == 1 {
                    g_lo *= 0.5;
                }
                last_side = 1;
            }
        }
        // the bracket's left end always lowers the energy (g < 0 up to it)
        best.unwrap_or_else(|| {
            let (trial, rt, _) = at(lo);
            (lo, trial, rt)
        })
    }

    /// A fresh solver state (the symbolic factorisation), reusable across [`Self::solve_with`].
    pub fn solver(&self) -> Result<CholeskySolver, FieldError> {
        Ok(CholeskySolver::new(&self.pattern)?)
    }

    /// Solves with every current density scaled by `scale`, starting from `start` (a full
    /// DOF vector) or from zero.
    pub fn solve(&self, scale: f64, params: &FieldParams, start: Option<&[f64]>) -> Result<FieldSolution, FieldError> {
        let mut chol = self.solver()?;
        self.solve_with(&mut chol, scale, params, start)
    }

    /// [`Self::solve`] reusing `chol` (from [`Self::solver`]).
    pub fn solve_with(
        &self,
        chol: &mut CholeskySolver,
        scale: f64,
        params: &FieldParams,
        start: Option<&[f64]>,
    ) -> Result<FieldSolution, FieldError> {
        let nf = self.pattern.n_free;
        let mut free = vec![0.0; nf];
        if let Some(s) = start {
            for (d, &f) in self.pattern.free.iter().enumerate() {
                if f != u32::MAX {
                    free[f as usize] = s[d];
                }
            }
        }
        let linear = self.materials.iter().all(Material::is_linear);
        let mut a = self.expand(&free);
        let f = self.source_vector(scale);
        let fnorm = norm(&f);
        let mut r = self.residual(&a, &f);
        // with no source (and A = 0 on the boundary) the answer is A = 0
        let fscale = if fnorm > 0.0 { fnorm } else { norm(&r).max(f64::MIN_POSITIVE) };
        let mut info = FieldInfo {
            method: params.method,
            iterations: 0,
            residuals: vec![norm(&r) / fscale],
            halvings: 0,
            factorisations: 0,
            inner_iterations: 0,
            converged: false,
        };
        if norm(&r) == 0.0 {
            info.converged = true;
            return Ok(FieldSolution { a, info });
        }
        // round-off floor of the residual: ε · (number of terms) · ‖F‖
        let floor = 64.0 * f64::EPSILON * (nf as f64).sqrt();
        let mut factored = false;
        let mut full_step = false;
        for it in 1..=params.max_iterations {
            let newton = params.method == Method::Newton;
            let t_asm = std::time::Instant::now();
            let k = self.matrix(&a, newton);
            let t_asm = t_asm.elapsed().as_secs_f64();
            let t_lin = std::time::Instant::now();
            let mut lin_note = String::new();
            // Newton: J δ = −R. Picard: K(ν_k) A_{k+1} = F, i.e. the same with K(ν_k) for J,
            // since R(A_k) = K(ν_k) A_k − F. With a factorisation from an earlier iterate,
            // first try conjugate gradients preconditioned by it (a few triangular solves
            // instead of a factorisation); refactor when CG is not on course to converge
            // within `inner_max_iterations`.
            let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
            let mut step = None;
            let rel = norm(&r) / fscale;
            // only after a full step that lowered the residual: after a damped one (or one
            // that raised ‖R‖) the Jacobian has moved too far for the old factor, and CG
            // gave up within one or two iterations on the valve (a wasted triangular solve)
            if factored && params.reuse_factorisation && full_step {
                // forcing term (Eisenstat–Walker style): the step needs the relative accuracy
                // the residual has left to lose, 0.1·‖R‖/‖F‖, so that Newton keeps its
                // superlinear convergence, but no more than brings ‖R‖/‖F‖ to a tenth of the
                // tolerance (0.1·tolerance/(‖R‖/‖F‖)): the last steps, which only confirm a
                // small update, need no more than 1e-2
                let tol = (0.1 * rel).max(0.1 * params.tolerance / rel).clamp(params.inner_tolerance, 1e-2);
                let its;
                (step, its) = pcg(&self.pattern, &k, chol, &rhs, tol, params.inner_max_iterations);
                info.inner_iterations += its;
                if profiling() {
                    lin_note = format!(
                        "pcg(tol {tol:.1e}) {its}{} {:.3}s; ",
                        if step.is_none() { " failed" } else { "" },
                        t_lin.elapsed().as_secs_f64()
                    );
                }
            }
            let mut step = match step {
                Some(x) => x,
                None => {
                    let t_f = std::time::Instant::now();
                    chol.factor(&self.pattern, &k)?;
                    let t_f = t_f.elapsed().as_secs_f64();
                    factored = true;
                    info.factorisations += 1;
                    let mut x = rhs;
                    let t_s = std::time::Instant::now();
                    chol.solve(&mut x);
                    if profiling() {
                        lin_note += &format!("factor {t_f:.3}s solve {:.3}s; ", t_s.elapsed().as_secs_f64());
                    }
                    x
                }
            };
            let t_lin = t_lin.elapsed().as_secs_f64();
            let t_ls = std::time::Instant::now();
            let h0 = info.halvings;
            let (alpha, trial, rt) = if newton && params.line_search {
                self.line_search(&free, &step, &r, &f, fscale * floor, &mut info.halvings)
            } else {
                let alpha = if newton { 1.0 } else { params.relaxation };
                let trial: Vec<f64> = free.iter().zip(&step).map(|(x, d)| x + alpha * d).collect();
                let rt = self.residual(&self.expand(&trial), &f);
                (alpha, trial, rt)
            };
            if profiling() {
                eprintln!(
                    "[field] it {it}: assemble {t_asm:.3}s linear {t_lin:.3}s ({lin_note}) line search {:.3}s ({} more points) α {alpha:.4} rel {:.3e}",
                    t_ls.elapsed().as_secs_f64(),
                    info.halvings - h0,
                    norm(&rt) / fscale
                );
            }
            full_step = alpha == 1.0 && norm(&rt) < norm(&r);
            step.iter_mut().for_each(|d| *d *= alpha);
            free = trial;
            a = self.expand(&free);
            r = rt;
            let rel = norm(&r) / fscale;
            info.iterations = it;
            info.residuals.push(rel);
            let du = norm(&step) / norm(&free).max(f64::MIN_POSITIVE);
            // a first Picard step from B = 0 in iron overshoots by orders of magnitude by
            // design (ν is the unsaturated one); divergence is a non-finite residual or a
            // growth past 1e12 times the start (cycling is caught as a stall below)
            if !rel.is_finite() || rel > 1e12 * info.residuals[0] {
                return Err(FieldError::Diverged { info });
            }
            if (rel <= params.tolerance.max(floor) && du <= params.tolerance.max(floor)) || (linear && newton && rel <= floor) {
                info.converged = true;
                return Ok(FieldSolution { a, info });
            }
            // stalled: no new lowest residual in the last 25 iterations
            let n = info.residuals.len();
            if n > 30 {
                let before = info.residuals[..n - 25].iter().fold(f64::INFINITY, |m, &v| m.min(v));
                let recent = info.residuals[n - 25..].iter().fold(f64::INFINITY, |m, &v| m.min(v));
                if recent >= before {
                    break;
                }
            }
        }
        Err(FieldError::NotConverged { info: info.clone(), last: Box::new(FieldSolution { a, info }) })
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

/// Conjugate gradients on K x = b preconditioned by the factorisation in `chol` (of a
/// nearby matrix): `(Some(x), iterations)` when ‖b − Kx‖ ≤ tol·‖b‖ within `max` iterations,
/// `(None, iterations)` when it gives up: at `max`, or as soon as the mean contraction of
/// the residual so far, extrapolated, would not reach tol by `max` (each iteration costs a
/// pair of triangular solves; a factorisation costs about 5–7 of them on the valve, so an
/// early refactor is cheaper than hoping).
fn pcg(pattern: &Pattern, k: &SparseSym, chol: &CholeskySolver, b: &[f64], tol: f64, max: usize) -> (Option<Vec<f64>>, usize) {
    let bn = norm(b);
    let n = b.len();
    let mut x = vec![0.0; n];
    if bn == 0.0 {
        return (Some(x), 0);
    }
    let mut r = b.to_vec();
    let mut z = r.clone();
    chol.solve(&mut z);
    let mut p = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    for it in 1..=max {
        let q = pattern.mul(k, &p);
        let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
        if !(pq > 0.0) {
            return (None, it);
        }
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        let rn = norm(&r);
        if rn <= tol * bn {
            return (Some(x), it);
        }
        // on the rate so far, tol is out of reach within max iterations: give up now
        if it < max {
            let rho = (rn / bn).powf(1.0 / it as f64);
            if rho >= 1.0 || (it as f64 + (tol * bn / rn).ln() / rho.ln()) > max as f64 + 0.5 {
                return (None, it);
            }
        }
        z.copy_from_slice(&r);
        chol.solve(&mut z);
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    (None, max)
}

/// Per-step timings on stderr when `MRBENCH_FIELD_PROFILE` is set (profiling only).
fn profiling() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("MRBENCH_FIELD_PROFILE").is_some())
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
