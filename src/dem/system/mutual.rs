//! The mutual-dipole model: each moment is magnetised by the external field plus the fields
//! of all the other dipoles,
//!
//! mᵢ = Vᵢ M(|Hᵢ|) Hᵢ/|Hᵢ|,   Hᵢ = H_ext + Σⱼ H_dip(mⱼ, xᵢ − xⱼ),
//!
//! a 3N nonlinear system (linear for a linear law) solved each step by relaxed fixed-point
//! (Jacobi) iteration, warm-started from the last step's moments, optionally accelerated by
//! Anderson mixing (Walker & Ni, SIAM J. Numer. Anal. 49, 1715, 2011; `anderson` > 0). The iteration converges when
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
    /// Anderson acceleration's depth: with a > 0 each step mixes the last a + 1 iterates,
    /// m ← m + ω g − (ΔM + ω ΔG) γ with g = F(m) − m and γ the least-squares fit of g by the
    /// differences ΔG of the last residuals (ΔM of the iterates); 0: the relaxed step alone.
    /// Depth 5 sheared `shear_mrf132dg.toml` with mutual dipoles at 1e5 A/m to a strain of 1 in
    /// 946 s against 1984 s (one thread each, on a shared machine), and converges at 5e4 A/m,
    /// where the relaxed step contracts by 0.991 an iteration at the start.
    pub anderson: usize,
}

impl Default for MutualParams {
    fn default() -> Self {
        MutualParams { tol: 1e-10, max_iter: 200, relaxation: 0.7, anderson: 0 }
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
    let mut anderson = (params.anderson > 0).then(|| Anderson::new(params.anderson));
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
        let mixed = anderson.as_mut().and_then(|a| a.step(p, &next, w));
        for (i, t) in next.iter().enumerate() {
            let mut d2 = 0.0;
            let mut m2 = 0.0;
            for c in 0..3 {
                let new = match &mixed {
                    Some(x) => x[3 * i + c],
                    None => (1.0 - w) * p.m[c][i] + w * t[c],
                };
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

/// Anderson mixing's history: the last iterates and residuals (3N each, by sphere then axis).
struct Anderson {
    depth: usize,
    /// The previous iterate and residual, and the differences to them, oldest first.
    last: Option<(Vec<f64>, Vec<f64>)>,
    dm: std::collections::VecDeque<Vec<f64>>,
    dg: std::collections::VecDeque<Vec<f64>>,
    /// The smallest residual norm since the history was last cleared.
    best: f64,
}

impl Anderson {
    fn new(depth: usize) -> Self {
        Anderson { depth, last: None, dm: Default::default(), dg: Default::default(), best: f64::INFINITY }
    }

    /// The next iterate from the moments `p.m` and their map `f`: the mixed one, or `None` for
    /// the relaxed step (the first, and after a restart). The history restarts when the residual
    /// grows past 10× its smallest since the last restart (the mixing has left the basin where
    /// the map is near linear) or the least-squares fit is not finite.
    fn step(&mut self, p: &Particles, f: &[Vec3], w: f64) -> Option<Vec<f64>> {
        let n = f.len();
        let m: Vec<f64> = (0..3 * n).map(|q| p.m[q % 3][q / 3]).collect();
        let g: Vec<f64> = (0..3 * n).map(|q| f[q / 3][q % 3] - m[q]).collect();
        let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 10.0 * self.best {
            (self.last, self.best) = (None, f64::INFINITY);
            self.dm.clear();
            self.dg.clear();
        }
        self.best = self.best.min(norm);
        if let Some((m0, g0)) = self.last.take() {
            self.dm.push_back(m.iter().zip(&m0).map(|(a, b)| a - b).collect());
            self.dg.push_back(g.iter().zip(&g0).map(|(a, b)| a - b).collect());
            if self.dm.len() > self.depth {
                self.dm.pop_front();
                self.dg.pop_front();
            }
        }
        self.last = Some((m.clone(), g.clone()));
        if self.dg.is_empty() {
            return None;
        }
        let k = self.dg.len();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        // The normal equations of the fit, ΔGᵀΔG γ = ΔGᵀ g, with a ridge of 1e-12 of the
        // diagonal's mean against nearly dependent columns.
        let mut gram: Vec<Vec<f64>> = (0..k).map(|r| (0..k).map(|c| dot(&self.dg[r], &self.dg[c])).collect()).collect();
        let ridge = 1e-12 * (0..k).map(|r| gram[r][r]).sum::<f64>() / k as f64;
        for (r, row) in gram.iter_mut().enumerate() {
            row[r] += ridge;
        }
        let rhs: Vec<f64> = (0..k).map(|r| dot(&self.dg[r], &g)).collect();
        let gamma = solve_small(gram, rhs);
        if !gamma.iter().all(|x| x.is_finite()) {
            (self.last, self.best) = (None, f64::INFINITY);
            self.dm.clear();
            self.dg.clear();
            return None;
        }
        Some(
            (0..3 * n)
                .map(|q| m[q] + w * g[q] - (0..k).map(|c| gamma[c] * (self.dm[c][q] + w * self.dg[c][q])).sum::<f64>())
                .collect(),
        )
    }
}

/// The solution of the k×k system `a x = b` by Gaussian elimination with partial pivoting
/// (NaN where it is singular). Written out: k is at most [`crate::limits::ANDERSON_DEPTH`]'s 50,
/// and a fixed order of operations keeps the moments independent of any thread setting.
fn solve_small(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let k = b.len();
    for col in 0..k {
        let piv = (col..k).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs())).unwrap_or(col);
        a.swap(col, piv);
        b.swap(col, piv);
        let d = a[col][col];
        for r in col + 1..k {
            let f = a[r][col] / d;
            for c in col..k {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; k];
    for r in (0..k).rev() {
        let s: f64 = (r + 1..k).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}
