//! The mutual-dipole model: each moment is magnetised by the external field plus the fields
//! of all the other dipoles,
//!
//! mᵢ = Vᵢ M(|Hᵢ|) Hᵢ/|Hᵢ|,   Hᵢ = H_ext + Σⱼ H_dip(mⱼ, xᵢ − xⱼ),
//!
//! a 3N nonlinear system (linear for a linear law) solved each step by relaxed fixed-point
//! (Jacobi) iteration, warm-started from the last step's moments. The iteration converges when
//! the dipole coupling is weak enough: for a linear law on a straight chain the contraction is
//! about 4ζ(3)β(a/d)³ — for the paper's χ = 5.25 without demagnetisation (β = 1.75) that is
//! above 1 at contact, so a long chain has no bounded linear solution; the tanh law's saturation
//! bounds it. Divergence or a stall returns [`MutualError`] with the residual history.

use crate::dem::kernels::{self, General};
use crate::dem::model::magnetization::Sphere;
use crate::dem::model::particles::{Particles, Vec3, sphere_volume};
use crate::dem::neighbor::NeighborList;
use rayon::prelude::*;

/// Parameters of the mutual-dipole solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MutualParams {
    /// Stop when max |Δmᵢ| ≤ tol · max |mᵢ|.
    pub tol: f64,
    pub max_iter: usize,
    /// Relaxation factor ω in m ← (1 − ω) m + ω F(m).
    pub relaxation: f64,
}

impl Default for MutualParams {
    fn default() -> Self {
        MutualParams { tol: 1e-10, max_iter: 200, relaxation: 0.7 }
    }
}

/// What a converged solve took.
#[derive(Clone, Debug, Default)]
pub struct MutualInfo {
    pub iterations: usize,
    pub residual: f64,
}

/// The solve did not converge.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "mutual-dipole solve did not converge in {iterations} iterations (relative change {last:.3e}, tolerance {tol:.1e}; last residuals {history:?}); lower the relaxation, add demagnetisation or use fixed dipoles"
)]
pub struct MutualError {
    pub iterations: usize,
    pub last: f64,
    pub tol: f64,
    pub history: Vec<f64>,
}

/// Solve for the moments in `p.m` (warm start: their current values).
pub fn solve(
    p: &mut Particles,
    sphere: &Sphere,
    h_ext: &[Vec3],
    list: &NeighborList,
    period: Vec3,
    params: &MutualParams,
    bufs: &mut kernels::BlockBufs,
) -> Result<MutualInfo, MutualError> {
    let n = p.len();
    let vol: Vec<f64> = p.radius.iter().map(|&r| sphere_volume(r)).collect();
    let rc2 = list.cutoff.map_or(f64::INFINITY, |rc| rc * rc);
    let mut history = Vec::new();
    // Dipole fields at the centres; every entry is rewritten by each sweep.
    let mut hd = vec![[0.0; 3]; n];
    // The pair loops run in the list's visiting order: positions once, moments every sweep.
    let mut sorted: [Vec<f64>; 6] = Default::default();
    for k in 0..3 {
        list.to_positions(&p.x[k], &mut sorted[k]);
    }
    for it in 1..=params.max_iter {
        for k in 0..3 {
            list.to_positions(&p.m[k], &mut sorted[3 + k]);
        }
        let a: [&[f64]; 6] = std::array::from_fn(|k| sorted[k].as_slice());
        let k = General { x: a[0], y: a[1], z: a[2], mx: a[3], my: a[4], mz: a[5], rc2, rin2: 0.0, period, isa: list.isa() };
        kernels::pair_loop(list, bufs, &mut hd, |part, buf| kernels::general_block(&k, part, true, buf));
        let next: Vec<Vec3> = hd
            .par_iter()
            .enumerate()
            .map(|(i, hd)| {
                let h = [h_ext[i][0] + hd[0], h_ext[i][1] + hd[1], h_ext[i][2] + hd[2]];
                let hn = crate::dem::model::particles::norm(h);
                if hn == 0.0 {
                    return [0.0; 3];
                }
                crate::dem::model::particles::along(vol[i] * sphere.magnetization(hn), h, hn)
            })
            .collect();
        let mut dmax: f64 = 0.0;
        let mut mmax: f64 = 0.0;
        let w = params.relaxation;
        for (i, t) in next.iter().enumerate() {
            let mut d2 = 0.0;
            let mut m2 = 0.0;
            for c in 0..3 {
                let new = (1.0 - w) * p.m[c][i] + w * t[c];
                d2 += (t[c] - p.m[c][i]).powi(2);
                m2 += new * new;
                p.m[c][i] = new;
            }
            dmax = dmax.max(d2.sqrt());
            mmax = mmax.max(m2.sqrt());
        }
        let rel = if mmax > 0.0 { dmax / mmax } else { 0.0 };
        history.push(rel);
        if !rel.is_finite() {
            break;
        }
        if rel <= params.tol {
            return Ok(MutualInfo { iterations: it, residual: rel });
        }
    }
    let tail = history.len().saturating_sub(5);
    Err(MutualError {
        iterations: history.len(),
        last: *history.last().unwrap_or(&f64::NAN),
        tol: params.tol,
        history: history[tail..].to_vec(),
    })
}
