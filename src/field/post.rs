//! Post-processing of a field solution: B and H at points, along lines and per element,
//! stored energy and co-energy, ∫A dV over regions (flux linkage of coils).
//!
//! Flux linkage of a stranded coil with N turns over a cross-section S per side:
//! λ = Σ_sides ± (N/S) ∫_side A dV, dV = depth·dA (planar) or 2πr dA (axisymmetric); with
//! the coil current I, the linear co-energy identity ½∫J·A dV = ½ λ I = W holds.
//!
//! Force on a region by the **weighted Maxwell stress tensor** (Coulomb's virtual work, as
//! FEMM's "weighted stress tensor"): with g the P1 hat-function sum that is 1 at the region's
//! nodes and 0 at every other node, ∇g is non-zero only on the one layer of elements around
//! the region, and
//!
//!   F = −∫_layer T·∇g dV,   T = H⊗B − w′(B) I,   w′ = ∫₀^H B·dH (co-energy density),
//!
//! (T = ν(B⊗B − ½|B|² I) for a linear material), which is the surface integral ∮ T·n dS of the
//! stress tensor averaged over the surfaces through the layer: the derivative of the
//! co-energy for a rigid displacement of the region at constant current. It holds where the
//! layer is current-free and of one linear medium (air, or uniform linear iron). Planar: N
//! over the model's depth (x, y); axisymmetric: the axial force F_z (as y) with dV = 2πr dA,
//! the radial component integrating to zero over the circle (reported as 0).

use super::solver::{FieldProblem, Formulation};
use crate::mesh::{Mesh, PointLocator};

/// The force on a region, N (planar over the depth; axisymmetric: axial only, f_x = 0).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RegionForce {
    pub f_x_n: f64,
    pub f_y_n: f64,
    /// Elements in the layer the stress tensor was integrated over.
    pub layer_elements: usize,
}

/// Field at a point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PointField {
    pub x_m: f64,
    pub y_m: f64,
    pub b_x_t: f64,
    pub b_y_t: f64,
    pub b_abs_t: f64,
    /// |H|, A/m.
    pub h_abs_a_m: f64,
    /// Element index (triangle block) holding the point.
    pub element: usize,
}

impl FieldProblem {
    /// B at reference point ξ of element e, T.
    pub fn b_at_reference(&self, a: &[f64], e: usize, xi: [f64; 2]) -> [f64; 2] {
        let order = self.space.order;
        let m = &self.space.maps[e];
        let d = self.space.element_dofs(e);
        let (g, v) = (order.gradients(xi), order.values(xi));
        let p = m.point(xi);
        let mut b = [0.0; 2];
        for i in 0..order.nodes() {
            let gi = m.gradient(g[i]);
            let ai = a[d[i] as usize];
            let c = match self.formulation {
                Formulation::Planar { .. } => [gi[1], -gi[0]],
                Formulation::Axisymmetric => [-gi[1], gi[0] + if p[0] > 0.0 { v[i] / p[0] } else { gi[0] }],
            };
            b[0] += ai * c[0];
            b[1] += ai * c[1];
        }
        b
    }

    /// A at reference point ξ of element e.
    pub fn a_at_reference(&self, a: &[f64], e: usize, xi: [f64; 2]) -> f64 {
        let v = self.space.order.values(xi);
        self.space.element_dofs(e).iter().zip(&v).map(|(&d, &phi)| a[d as usize] * phi).sum()
    }

    /// L2 norms of A − A_exact and B − B_exact over the mesh by a degree-5 rule, given
    /// `exact(x) = (A, B)`: the errors convergence studies fit their rates to.
    pub fn l2_errors(&self, a: &[f64], exact: impl Fn([f64; 2]) -> (f64, [f64; 2])) -> (f64, f64) {
        let rule = crate::fem::quadrature::triangle(5);
        let (mut ea, mut eb) = (0.0, 0.0);
        for e in 0..self.space.n_elements() {
            let m = &self.space.maps[e];
            for (xi, w) in rule.points.iter().zip(&rule.weights) {
                let (ax, bx) = exact(m.point(*xi));
                let bh = self.b_at_reference(a, e, *xi);
                ea += w * m.det * (self.a_at_reference(a, e, *xi) - ax).powi(2);
                eb += w * m.det * ((bh[0] - bx[0]).powi(2) + (bh[1] - bx[1]).powi(2));
            }
        }
        (ea.sqrt(), eb.sqrt())
    }

    /// B at the centroid of every element, T.
    pub fn element_b(&self, a: &[f64]) -> Vec<[f64; 2]> {
        (0..self.space.n_elements()).map(|e| self.b_at_reference(a, e, [1.0 / 3.0, 1.0 / 3.0])).collect()
    }

    /// B and H at a point (m); `None` outside the mesh.
    pub fn field_at(&self, mesh: &Mesh, locator: &PointLocator, a: &[f64], p: [f64; 2]) -> Option<PointField> {
        let l = locator.locate(p)?;
        let _ = mesh;
        let xi = [l.barycentric[1], l.barycentric[2]];
        let b = self.b_at_reference(a, l.element, xi);
        let b2 = b[0] * b[0] + b[1] * b[1];
        let (nu, _) = self.materials[self.element_material[l.element]].nu(b2);
        let hc = self.coercivity(l.element);
        let h = [nu * b[0] - hc[0], nu * b[1] - hc[1]];
        Some(PointField {
            x_m: p[0],
            y_m: p[1],
            b_x_t: b[0],
            b_y_t: b[1],
            b_abs_t: b2.sqrt(),
            h_abs_a_m: h[0].hypot(h[1]),
            element: l.element,
        })
    }

    /// |B| across a gap, averaged over its two halves: the segment from `mid` along the unit
    /// vector `dir` to ±`half` (m), sampled at `n` ≥ 2 points s = 0 … half, the wall points taken
    /// just inside (1e-9 of `half`) so they fall in the gap's elements. Returns (s, |B|) pairs,
    /// or the first point outside the mesh.
    #[allow(clippy::too_many_arguments)] // a field, where to look it up, and the line: all needed
    pub fn half_gap_b(
        &self,
        mesh: &Mesh,
        locator: &PointLocator,
        a: &[f64],
        mid: [f64; 2],
        dir: [f64; 2],
        half: f64,
        n: usize,
    ) -> Result<Vec<(f64, f64)>, [f64; 2]> {
        let n = n.max(2);
        (0..n)
            .map(|k| {
                let s = half * k as f64 / (n - 1) as f64;
                let d = s.min(half * (1.0 - 1e-9));
                let mut b = 0.0;
                for sign in [-1.0, 1.0] {
                    let x = [mid[0] + sign * d * dir[0], mid[1] + sign * d * dir[1]];
                    b += 0.5 * self.field_at(mesh, locator, a, x).ok_or(x)?.b_abs_t;
                }
                Ok((s, b))
            })
            .collect()
    }

    /// A at a point (m); `None` outside the mesh.
    pub fn potential_at(&self, locator: &PointLocator, a: &[f64], p: [f64; 2]) -> Option<f64> {
        let l = locator.locate(p)?;
        Some(self.a_at_reference(a, l.element, [l.barycentric[1], l.barycentric[2]]))
    }

    /// Magnetic flux (Wb) through the line from `p0` to `p1` (planar: the strip of the
    /// model's depth; axisymmetric: the surface the line sweeps about the axis):
    /// planar Φ = depth·(A(p1) − A(p0)), axisymmetric Φ = 2π (r A)|_{p0}^{p1}. Positive when
    /// B crosses the line from its left to its right, looking from p0 to p1.
    pub fn flux_through(&self, locator: &PointLocator, a: &[f64], p0: [f64; 2], p1: [f64; 2]) -> Option<f64> {
        let (a0, a1) = (self.potential_at(locator, a, p0)?, self.potential_at(locator, a, p1)?);
        Some(match self.formulation {
            Formulation::Planar { depth } => depth * (a1 - a0),
            Formulation::Axisymmetric => 2.0 * std::f64::consts::PI * (p1[0] * a1 - p0[0] * a0),
        })
    }

    /// Area-weighted mean |B| over the elements of each physical tag: (tag, mean |B| T).
    pub fn region_mean_b(&self, a: &[f64]) -> Vec<(i32, f64)> {
        let mut acc: std::collections::BTreeMap<i32, (f64, f64)> = Default::default();
        let (_, weights) = self.quadrature();
        let nq = self.points_per_element();
        for e in 0..self.space.n_elements() {
            let entry = acc.entry(self.space.physical[e]).or_default();
            for k in 0..nq {
                let b = self.b_at(a, e, k);
                entry.0 += weights[e * nq + k] * b[0].hypot(b[1]);
                entry.1 += weights[e * nq + k];
            }
        }
        acc.into_iter().map(|(t, (bw, w))| (t, if w > 0.0 { bw / w } else { 0.0 })).collect()
    }

    /// Stored magnetic energy W = ∫ w(B) dV and co-energy W' = ∫ (ν B·B − w) dV, J (in a magnet
    /// these count the recoil law ν B only, not the H_c term); with an
    /// open boundary both include the exterior field's energy ½ν0(n/r0)∮A² dS (linear air,
    /// where W = W').
    pub fn energies(&self, a: &[f64]) -> (f64, f64) {
        let (_, weights) = self.quadrature();
        let nq = self.points_per_element();
        let (mut w, mut co) = (0.0, 0.0);
        for e in 0..self.space.n_elements() {
            let mat = &self.materials[self.element_material[e]];
            for k in 0..nq {
                let b = self.b_at(a, e, k);
                let b2 = b[0] * b[0] + b[1] * b[1];
                let wd = mat.energy_density(b2);
                w += weights[e * nq + k] * wd;
                co += weights[e * nq + k] * (mat.nu(b2).0 * b2 - wd);
            }
        }
        let ext = self.exterior_energy(a);
        (w + ext, co + ext)
    }

    /// Force on the elements for which `in_region(e)` holds, by the weighted Maxwell stress
    /// tensor (module doc), with the source current densities times `scale` (a layer
    /// element carrying current is an error: the stress tensor is not divergence-free
    /// there). An empty region, or one with no layer (it fills the mesh), is an error.
    pub fn force_on(&self, a: &[f64], scale: f64, in_region: impl Fn(usize) -> bool) -> Result<RegionForce, String> {
        let ne = self.space.n_elements();
        let mut g = vec![0.0; self.space.n_dofs];
        let mut any = false;
        for e in (0..ne).filter(|&e| in_region(e)) {
            any = true;
            for &d in &self.space.element_dofs(e)[..3] {
                g[d as usize] = 1.0;
            }
        }
        if !any {
            return Err("the region has no elements".into());
        }
        let (points, weights) = self.quadrature();
        let nq = self.points_per_element();
        let p1 = crate::fem::Order::P1;
        let (mut f, mut layer) = ([0.0f64; 2], 0usize);
        for e in 0..ne {
            let d = &self.space.element_dofs(e)[..3];
            let gs: Vec<f64> = d.iter().map(|&i| g[i as usize]).collect();
            if gs.iter().all(|&v| v == gs[0]) {
                continue;
            }
            layer += 1;
            let m = &self.space.maps[e];
            // ∇g is constant on the triangle: Σ_k g_k ∇λ_k
            let grads = p1.gradients([1.0 / 3.0, 1.0 / 3.0]);
            let mut dg = [0.0; 2];
            for k in 0..3 {
                let gk = m.gradient(grads[k]);
                dg[0] += gs[k] * gk[0];
                dg[1] += gs[k] * gk[1];
            }
            let mat = &self.materials[self.element_material[e]];
            for k in 0..nq {
                let q = e * nq + k;
                if self.coercivity(e) != [0.0; 2] {
                    let c = points[q];
                    return Err(format!(
                        "the layer of elements around the region is in a magnet (at ({:e}, {:e}) m): the stress tensor needs a layer of air; leave a gap between the region and the magnet, or take the magnet into the region",
                        c[0], c[1]
                    ));
                }
                if scale * self.source_at(q) != 0.0 {
                    let c = points[q];
                    return Err(format!(
                        "the layer of elements around the region carries current (at ({:e}, {:e}) m): the stress tensor needs a current-free layer; leave a gap of air between the region and any coil",
                        c[0], c[1]
                    ));
                }
                let b = self.b_at(a, e, k);
                let b2 = b[0] * b[0] + b[1] * b[1];
                let nu = mat.nu(b2).0;
                let wco = nu * b2 - mat.energy_density(b2);
                let h = [nu * b[0], nu * b[1]];
                for i in 0..2 {
                    let t_dot = h[i] * (b[0] * dg[0] + b[1] * dg[1]) - wco * dg[i];
                    f[i] -= weights[q] * t_dot;
                }
            }
        }
        if layer == 0 {
            return Err("the region has no layer of elements around it (it fills the mesh)".into());
        }
        if self.formulation == Formulation::Axisymmetric {
            f[0] = 0.0;
        }
        Ok(RegionForce { f_x_n: f[0], f_y_n: f[1], layer_elements: layer })
    }

    /// Σₑ weight(e) ∫ₑ A dV (m³·Wb/m planar): with weight = ±N/S on a coil's sides, the
    /// coil's flux linkage in Wb.
    pub fn weighted_integral_of_a(&self, a: &[f64], weight: impl Fn(usize) -> f64) -> f64 {
        let (_, weights) = self.quadrature();
        let nq = self.points_per_element();
        let order = self.space.order;
        let rule_values = self.basis_values();
        let mut total = 0.0;
        for e in 0..self.space.n_elements() {
            let we = weight(e);
            if we == 0.0 {
                continue;
            }
            let d = self.space.element_dofs(e);
            for k in 0..nq {
                let v = &rule_values[(e * nq + k) * order.nodes()..(e * nq + k + 1) * order.nodes()];
                let ak: f64 = d.iter().zip(v).map(|(&i, &phi)| a[i as usize] * phi).sum();
                total += we * weights[e * nq + k] * ak;
            }
        }
        total
    }

    /// ½ ∫ J·A dV with the problem's region current densities times `scale`, J.
    pub fn source_energy(&self, a: &[f64], scale: f64) -> f64 {
        0.5 * self.weighted_integral_of_a(a, |e| scale * self.element_current_density[e])
    }
}
