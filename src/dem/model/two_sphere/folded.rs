//! Equal spheres: the folded system made symmetric, factored once by a Cholesky factor that
//! grows with N, and every truncation below N read from that one factor.
//!
//! The folded system is x + s G E x = γ₁ e₁ (G = diag γₖ, s = −1 for m = 0 and +1 for m = 1,
//! Eₖⱼ the scaled re-expansion coefficient (j+k)!/((j−m)!(k+m)!) ρ^(j+k+1), ρ = a/d, which is
//! fⱼ times a symmetric matrix with fⱼ = 1 for m = 0 and j(j+1) for m = 1). With y = W x,
//! Wₖ = √(fₖ/γₖ), it becomes A y = γ₁ W₁ e₁ with A = I + s √(γₖγⱼ) √(fₖfⱼ) (E/f)ₖⱼ symmetric
//! positive definite. With A = L Lᵀ and z = L⁻¹ e₁:
//!
//! - x₁ = γ₁ (A⁻¹)₁₁ = γ₁ Σᵢ zᵢ², and the truncation at k < N is A's leading k × k block, whose
//!   factor is L's leading block, so its x₁ is the partial sum over i ≤ k;
//! - dx₁/dd = −γ₁ wᵀ A' w with w = A⁻¹ e₁ = L⁻ᵀ z (A' = dA/dd), for truncation k from z's
//!   first k entries and L's leading block, O(k²).
//!
//! A bordered update grows L from N₀ to N₁ at the cost of the new rows only, so the whole
//! search costs one factorisation of the final size.

use super::{Exact, ExactError, ExactParams, TwoSpheres, coupling, gamma, mode_from};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Accum, Mat, Par};

use std::f64::consts::PI;

/// One m's symmetric system and its growing factor.
struct Factor {
    chi: f64,
    d: f64,
    m: usize,
    /// A's lower Cholesky factor.
    l: Mat<f64>,
    /// z = L⁻¹ e₁ and y = L⁻¹ (A − I) e₁, the two columns.
    zy: Mat<f64>,
}

/// fⱼ of the text above.
fn f(j: usize, m: usize) -> f64 {
    if m == 0 { 1.0 } else { (j * (j + 1)) as f64 }
}

impl Factor {
    fn new(chi: f64, d: f64, m: usize) -> Self {
        Factor { chi, d, m, l: Mat::zeros(0, 0), zy: Mat::zeros(0, 2) }
    }

    fn size(&self) -> usize {
        self.l.nrows()
    }

    /// Columns `n0..n` of A − I at size `n` (ρ = 1/d: the radius is the unit of length), rows
    /// 0..n.
    fn columns(&self, n0: usize, n: usize) -> Mat<f64> {
        let e = coupling(n, n, self.m, 1.0 / self.d, 1.0 / self.d);
        let s = if self.m == 0 { -1.0 } else { 1.0 };
        // Aₖⱼ − δₖⱼ = s √(γₖγⱼ) √(fₖ/fⱼ) Eⱼₖ
        let up: Vec<f64> = (1..=n).map(|k| (gamma(k, self.chi) * f(k, self.m)).sqrt()).collect();
        let down: Vec<f64> = (1..=n).map(|j| s * (gamma(j, self.chi) / f(j, self.m)).sqrt()).collect();
        Mat::from_fn(n, n - n0, |i, c| {
            let k = n0 + c;
            // Eⱼₖ from the source degree min(i, k) + 1 (the symmetric part of either order)
            let (j, k) = if i <= k { (i, k) } else { (k, i) };
            up[k] * down[j] * e[j * n + k]
        })
    }

    /// Grows the factor to size `n` by a bordered update; false where A is not positive
    /// definite (then the LU ladder answers).
    fn grow(&mut self, n: usize) -> bool {
        let n0 = self.size();
        if n <= n0 {
            return true;
        }
        let cols = self.columns(n0, n);
        let b = n - n0;
        // L₂₁ᵀ = L₁₁⁻¹ A₁₂, S = A₂₂ − L₂₁ L₂₁ᵀ = L₂₂ L₂₂ᵀ
        let mut x = cols.submatrix(0, 0, n0, b).to_owned();
        if n0 > 0 {
            solve_lower_triangular_in_place(self.l.as_ref(), x.as_mut(), Par::Seq);
        }
        let mut s = cols.submatrix(n0, 0, b, b).to_owned();
        for i in 0..b {
            s[(i, i)] += 1.0;
        }
        if n0 > 0 {
            matmul(s.as_mut(), Accum::Add, x.transpose(), x.as_ref(), -1.0, Par::Seq);
        }
        let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(b, Par::Seq, Default::default()));
        if cholesky_in_place(s.as_mut(), Default::default(), Par::Seq, MemStack::new(&mut mem), Default::default()).is_err() {
            return false;
        }
        let mut l = Mat::<f64>::zeros(n, n);
        l.submatrix_mut(0, 0, n0, n0).copy_from(self.l.as_ref());
        l.submatrix_mut(n0, 0, b, n0).copy_from(x.transpose());
        for j in 0..b {
            for i in j..b {
                l[(n0 + i, n0 + j)] = s[(i, j)];
            }
        }
        // z's new entries: L₂₂ z₂ = −L₂₁ z₁ (e₁ has none there)
        // the new entries of z and y: L₂₂ [z₂ y₂] = [e₁ (A − I) e₁]₂ − L₂₁ [z₁ y₁]
        let mut zy2 = Mat::from_fn(b, 2, |i, c| match c {
            0 => (n0 + i == 0) as u8 as f64,
            _ => cols[(0, i)],
        });
        if n0 > 0 {
            matmul(zy2.as_mut(), Accum::Add, l.submatrix(n0, 0, b, n0), self.zy.as_ref(), -1.0, Par::Seq);
        }
        solve_lower_triangular_in_place(l.submatrix(n0, n0, b, b), zy2.as_mut(), Par::Seq);
        let mut zy = Mat::<f64>::zeros(n, 2);
        zy.submatrix_mut(0, 0, n0, 2).copy_from(self.zy.as_ref());
        zy.submatrix_mut(n0, 0, b, 2).copy_from(zy2.as_ref());
        self.zy = zy;
        self.l = l;
        true
    }

    /// w = A_k⁻¹ e₁ and v = A_k⁻¹ (A_k − I) e₁ = e₁ − w of the truncation at `k` ≤ the
    /// factor's size, the two columns (v from its own solve, without the cancellation of
    /// e₁ − w when the spheres are far apart and w is nearly e₁).
    fn wv(&self, k: usize) -> Mat<f64> {
        let mut wv = self.zy.submatrix(0, 0, k, 2).to_owned();
        solve_upper_triangular_in_place(self.l.submatrix(0, 0, k, k).transpose(), wv.as_mut(), Par::Seq);
        wv
    }

    /// (x₁, dx₁/dd) of the truncation at `k`. Each entry of A − I goes as d^−(j+k+1), so
    /// A' = −((i + ½) + (j + ½) + 1)/d ∘ (A − I) in 0-based i, j, and with (A − I) w = v
    /// wᵀ A' w = −(2/d) Σᵢ (i + 3/2) wᵢ vᵢ: O(k) once w and v are known.
    fn first(&self, k: usize) -> (f64, f64) {
        let g1 = gamma(1, self.chi);
        let x1 = g1 * (0..k).map(|i| self.zy[(i, 0)] * self.zy[(i, 0)]).sum::<f64>();
        let wv = self.wv(k);
        let q: f64 = (0..k).map(|i| (i as f64 + 1.5) * wv[(i, 0)] * wv[(i, 1)]).sum();
        (x1, 2.0 * g1 * q / self.d)
    }

    /// The scaled coefficients x of the truncation at `k`: xᵢ = γ₁ W₁ wᵢ / Wᵢ.
    fn x(&self, k: usize) -> Vec<f64> {
        let big_w = |j: usize| (f(j, self.m) / gamma(j, self.chi)).sqrt();
        let wv = self.wv(k);
        let c = gamma(1, self.chi) * big_w(1);
        (0..k).map(|i| c * wv[(i, 0)] / big_w(i + 1)).collect()
    }
}

/// The distance from the limit of the last of four values at truncations evenly spaced in
/// √N, with the rate it assumes. Where the two ratios of successive differences lie in
/// (0, 0.9) and the later is at most 1.5 times the earlier (a geometric or faster decay), twice
/// the geometric tail d₃ r/(1 − r) at the larger ratio r; otherwise (a slow or irregular
/// sequence, not extrapolated) the last difference itself, or ten times it where it grew.
fn tail(q: [f64; 4]) -> (f64, f64) {
    let d = [q[1] - q[0], q[2] - q[1], q[3] - q[2]];
    if d[2] == 0.0 {
        return (0.0, 0.0);
    }
    let (r1, r2) = (d[1] / d[0], d[2] / d[1]);
    let r = r1.max(r2);
    if r1 > 0.0 && r2 > 0.0 && r < 0.9 && r2 <= 1.5 * r1 {
        (2.0 * d[2].abs() * r / (1.0 - r), r)
    } else if d[2].abs() <= d[1].abs() {
        (d[2].abs(), 1.0)
    } else {
        (10.0 * d[2].abs(), 1.0)
    }
}

/// One orientation's converged truncation.
struct Converged {
    /// Sphere 1's scaled coefficients, N of them.
    x: Vec<f64>,
    /// The estimated relative error.
    est: f64,
    /// (x₁, dx₁/dd).
    first: (f64, f64),
}

impl TwoSpheres {
    /// Equal spheres by the growing Cholesky factor; `None` where a system is not positive
    /// definite.
    pub(super) fn solve_folded(&self, d: f64, params: &ExactParams) -> Result<Option<Exact>, ExactError> {
        // the radius is the unit of length inside; α scales as a³, α' as a²
        let a = self.a1;
        let rd = d / a;
        let Some(Converged { x: xa, est: ea, first: qa }) = self.folded_mode(rd, 0, params)? else {
            return Ok(None);
        };
        let Some(Converged { x: xt, est: et, first: qt }) = self.folded_mode(rd, 1, params)? else {
            return Ok(None);
        };
        let (na, nt) = (xa.len(), xt.len());
        // the incident coefficients of both modes to one degree beyond the larger N (the
        // Maxwell sums pair each mode's with the other's coefficients)
        let cols = na.max(nt) + 1;
        let mode = |m: usize, x: Vec<f64>, q: (f64, f64)| {
            // sphere 2's coefficients are the mirror image, x₂ₙ = (−1)^(n+1) x₁ₙ
            let x2 = x.iter().enumerate().map(|(j, v)| if j % 2 == 0 { *v } else { -v }).collect();
            let e = coupling(x.len(), cols, m, 1.0 / rd, 1.0 / rd);
            // α = 4πa³ (x₁₁ + x₂₁), α' = dα/dd = 4πa² d(x₁₁ + x₂₁)/d(d/a)
            mode_from(m, [&e, &e], cols, [x, x2], 8.0 * PI * a.powi(3) * q.0, 8.0 * PI * a * a * q.1)
        };
        Ok(Some(Exact {
            spheres: *self,
            d,
            axial: mode(0, xa, qa),
            transverse: mode(1, xt, qt),
            multipoles: na.max(nt),
            change: ea.max(et),
        }))
    }

    /// One m for spheres of radius 1 at distance `d`: grows N (evenly in √N, by the predicted
    /// steps of the geometric tail) until the estimated distance of α and α' from their limits
    /// is below the tolerance, α against the isolated spheres' and α' against its own
    /// magnitude (so the force along and across the line each to the tolerance). Returns the scaled
    /// coefficients of sphere 1 (N of them), the estimate, and (x₁, dx₁/dd).
    fn folded_mode(&self, d: f64, m: usize, params: &ExactParams) -> Result<Option<Converged>, ExactError> {
        let max = params.max_multipoles.max(1);
        let mut fac = Factor::new(self.chi, d, m);
        let mut s = 4.0f64.min((max as f64).sqrt());
        let g1 = gamma(1, self.chi);
        loop {
            let n = ((s * s).round() as usize).clamp(1, max);
            if !fac.grow(n) {
                return Ok(None);
            }
            let at = |t: f64| fac.first(((t * t).round() as usize).clamp(1, n));
            let q = [at(s - 3.0), at(s - 2.0), at(s - 1.0), fac.first(n)];
            let ds = q[3].1.abs();
            let (ta, ra) = tail(q.map(|v| v.0 / g1));
            let (td, rd) = tail(q.map(|v| v.1 / ds));
            let (est, r) = if ta >= td { (ta, ra) } else { (td, rd) };
            if est <= params.tol {
                return Ok(Some(Converged { x: fac.x(n), est, first: q[3] }));
            }
            if n == max {
                return Err(ExactError::NotConverged { n, tol: params.tol, change: est });
            }
            // the steps in √N to the tolerance at the observed rate, at least half a step and
            // at most three
            let steps = if r > 0.0 && r < 0.9 { (params.tol / est).ln() / r.ln() } else { 1.0 };
            s = (s + steps.clamp(0.5, 3.0)).min((max as f64).sqrt());
        }
    }
}
