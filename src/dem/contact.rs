//! Normal contact between spheres and with walls: a linear spring–dashpot without tension.
//!
//! For an overlap g = Rᵢ + Rⱼ − |r| > 0 and the approach speed vₙ = −(vᵢ − vⱼ)·n̂ (n̂ from j to
//! i), the force on i along n̂ is Fₙ = k_n g + c_n vₙ with c_n = ξ·2√(m_eff k_n),
//! m_eff = mᵢmⱼ/(mᵢ + mⱼ) (ξ is the damping ratio; ξ = 1 is critical damping, C_cr). With
//! `no_tension` the total is clipped at zero, Fₙ = max(0, k_n g + c_n vₙ), so a separating
//! contact never pulls (LAMMPS' `limit_damping`). A wall is a sphere of infinite mass:
//! m_eff = mᵢ. The restitution coefficient of a lone contact is e = exp(−πξ/√(1 − ξ²)).

use super::dipole::MU0_4PI;
use super::kernels::reduce;
use super::particles::Vec3;

/// The normal contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Normal stiffness, N/m.
    pub kn: f64,
    /// Damping ratio ξ = c_n / C_cr.
    pub xi: f64,
    /// Clip the total normal force at zero.
    pub no_tension: bool,
}

impl ContactLaw {
    /// The dashpot coefficient for effective mass `meff`, N·s/m.
    pub fn damping(&self, meff: f64) -> f64 {
        self.xi * self.damping_unit(meff)
    }

    /// The critical dashpot C_cr = 2√(m_eff k_n) for effective mass `meff`, N·s/m.
    pub fn damping_unit(&self, meff: f64) -> f64 {
        2.0 * (meff * self.kn).sqrt()
    }

    /// The coefficient of restitution of an isolated contact with this ξ (no drag).
    pub fn restitution(&self) -> f64 {
        if self.xi >= 1.0 { 0.0 } else { (-std::f64::consts::PI * self.xi / (1.0 - self.xi * self.xi).sqrt()).exp() }
    }

    /// The normal force for overlap `g` > 0 and approach speed `vn`: (clipped, unclipped).
    #[inline]
    pub fn force(&self, g: f64, vn: f64, meff: f64) -> (f64, f64) {
        self.force_with(g, vn, self.damping(meff))
    }

    /// The same with the dashpot coefficient `c` (N·s/m) given.
    #[inline]
    pub fn force_with(&self, g: f64, vn: f64, c: f64) -> (f64, f64) {
        let f = self.kn * g + c * vn;
        (if self.no_tension { f.max(0.0) } else { f }, f)
    }
}

/// One contact force: on i along `n` (unit, from j to i), magnitude, and the unclipped value.
#[derive(Clone, Copy, Debug)]
pub struct ContactForce {
    pub n: Vec3,
    pub f: f64,
    pub unclipped: f64,
    pub overlap: f64,
}

/// The per-candidate part of the sphere–sphere contact loop, for all candidates at once: the
/// force each closed candidate puts on its first sphere (on the second: minus that), whether
/// it is closed and pushing, and the loop's statistics. Entries are padded to a multiple of 8.
/// The sums into the spheres and the contact states are left to the caller, which walks the
/// candidates in list order, so the forces are the same bit for bit whichever path filled
/// this; the statistics are the same on both paths too (the energy is summed in 8 lanes by
/// candidate index mod 8 on both).
#[derive(Clone, Debug, Default)]
pub struct CandidateForces {
    /// Force on the first sphere, N (0 for an open candidate).
    pub f: [Vec<f64>; 3],
    /// Bit c % 8 of entry c / 8: candidate c is closed (|r| < Rᵢ + Rⱼ).
    pub closed: Vec<u8>,
    /// Bit c % 8 of entry c / 8: candidate c is closed and its unclipped force pushes (> 0).
    pub pushing: Vec<u8>,
    /// Closed candidates.
    pub contacts: usize,
    /// ½ k_n g² over the closed candidates, J.
    pub elastic_energy: f64,
    /// The largest overlap over the smaller radius, and the first candidate that has it (`None`
    /// when no candidate is closed).
    pub max_ratio: f64,
    pub max_at: Option<usize>,
}

impl CandidateForces {
    #[inline]
    pub fn closed(&self, c: usize) -> bool {
        self.closed[c / 8] >> (c % 8) & 1 == 1
    }
    #[inline]
    pub fn pushing(&self, c: usize) -> bool {
        self.pushing[c / 8] >> (c % 8) & 1 == 1
    }
    fn resize(&mut self, candidates: usize) {
        let padded = candidates.div_ceil(8) * 8;
        for v in self.f.iter_mut() {
            v.resize(padded, 0.0);
        }
        self.closed.resize(padded / 8, 0);
        self.pushing.resize(padded / 8, 0);
    }
}

/// What the candidate loop reads: positions and velocities (by axis), radii, the candidates
/// (i, j), and per candidate the critical dashpot 2√(m_eff k_n) (the law's ξ scales it).
pub struct Candidates<'a> {
    pub x: &'a [Vec<f64>; 3],
    pub v: &'a [Vec<f64>; 3],
    pub radius: &'a [f64],
    pub pairs: &'a [(u32, u32)],
    pub cu: &'a [f64],
    /// The near part of a split dipole loop, summed with the contacts in the same pass.
    pub dipoles: Option<NearDipoles<'a>>,
}

/// Parallel fixed moments for [`Candidates::dipoles`]: each candidate whose bit in `near` is
/// set, at r > 0, adds the dipole force between its spheres (the fixed kernel's expression,
/// F = 3(μ0/4π) mᵢmⱼ/r⁵ · (2s e + (1 − 5s²/r²) r), s = r·e, here with the exact 1/r).
#[derive(Clone, Copy)]
pub struct NearDipoles<'a> {
    /// Signed moment magnitudes along `e`, A·m².
    pub m: &'a [f64],
    pub e: Vec3,
    /// One bit per candidate, eight a byte in list order: which candidates are near pairs
    /// (the split loop decides by the distance at its last far sum, not the present one).
    pub near: &'a [u8],
}

/// Evaluate every candidate with `law` into `out`. `delta(k, d)` puts a separation along axis
/// k to its minimum image; `periodic` false says it is the identity (walled box), which lets
/// the candidates go eight at a time through the vector unit where the CPU has AVX-512.
pub fn evaluate(law: &ContactLaw, c: &Candidates, periodic: bool, delta: impl Fn(usize, f64) -> f64, out: &mut CandidateForces) {
    let n = c.radius.len();
    assert!(c.x.iter().chain(c.v).all(|a| a.len() == n) && c.cu.len() == c.pairs.len());
    assert!(c.dipoles.is_none_or(|d| d.m.len() == n && d.near.len() == c.pairs.len().div_ceil(8)));
    assert!(c.pairs.iter().all(|&(i, j)| (i as usize) < n && (j as usize) < n), "a contact candidate past the last sphere");
    out.resize(c.pairs.len());
    #[cfg(target_arch = "x86_64")]
    if !periodic && std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; every index was checked against the arrays above.
        return unsafe { evaluate_avx512(law, c, out) };
    }
    let _ = periodic;
    out.closed.fill(0);
    out.pushing.fill(0);
    let mut energy = [0.0; 8];
    let (mut contacts, mut max_ratio, mut max_at) = (0, 0.0, None);
    for (q, &(i, j)) in c.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let mut d = [0.0; 3];
        let mut r2 = 0.0;
        for k in 0..3 {
            d[k] = delta(k, c.x[k][i] - c.x[k][j]);
            r2 += d[k] * d[k];
        }
        let touch = c.radius[i] + c.radius[j];
        let closed = r2 < touch * touch;
        let r = r2.sqrt();
        let g = touch - r;
        let inv_r = 1.0 / r;
        let nrm = [d[0] * inv_r, d[1] * inv_r, d[2] * inv_r];
        let vn = -((c.v[0][i] - c.v[0][j]) * nrm[0] + (c.v[1][i] - c.v[1][j]) * nrm[1] + (c.v[2][i] - c.v[2][j]) * nrm[2]);
        let (f, raw) = law.force_with(g, vn, law.xi * c.cu[q]);
        let (f, g) = if closed { (f, g) } else { (0.0, 0.0) };
        // Off the near pairs a dipole term of +0 is added, as the vector path does.
        let fd = c.dipoles.map(|dip| {
            if (dip.near[q / 8] >> (q % 8)) & 1 == 1 && r2 > 0.0 {
                let e = dip.e;
                let inv_r2 = inv_r * inv_r;
                let inv_r5 = inv_r2 * inv_r2 * inv_r;
                let s = d[0] * e[0] + d[1] * e[1] + d[2] * e[2];
                let cd = 3.0 * MU0_4PI * dip.m[i] * dip.m[j] * inv_r5;
                let radial = 1.0 - 5.0 * s * s * inv_r2;
                let two_s = 2.0 * s;
                [0, 1, 2].map(|k| cd * (two_s * e[k] + radial * d[k]))
            } else {
                [0.0; 3]
            }
        });
        for k in 0..3 {
            out.f[k][q] = match fd {
                Some(fd) => f * nrm[k] + fd[k],
                None => f * nrm[k],
            };
        }
        out.closed[q / 8] |= (closed as u8) << (q % 8);
        out.pushing[q / 8] |= ((closed && raw > 0.0) as u8) << (q % 8);
        contacts += closed as usize;
        energy[q % 8] += 0.5 * law.kn * g * g;
        let ratio = g / c.radius[i].min(c.radius[j]);
        if ratio > max_ratio {
            (max_ratio, max_at) = (ratio, Some(q));
        }
    }
    (out.contacts, out.elastic_energy, out.max_ratio, out.max_at) = (contacts, reduce(&energy), max_ratio, max_at);
}

/// [`evaluate`] for a walled box, eight candidates at a time: the same operations in the same
/// order (no fused multiply-adds, an exact square root and division), so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn evaluate_avx512(law: &ContactLaw, c: &Candidates, out: &mut CandidateForces) {
    use std::arch::x86_64::*;
    let kn = _mm512_set1_pd(law.kn);
    let xi = _mm512_set1_pd(law.xi);
    let half_kn = _mm512_set1_pd(0.5 * law.kn);
    let zero = _mm512_setzero_pd();
    let mut energy = zero;
    let mut contacts = 0;
    // Per lane: the largest ratio so far and its candidate (the first, as comparisons are strict).
    let (mut best, mut best_at) = (zero, _mm512_set1_epi64(-1));
    let step = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    for (b, chunk) in c.pairs.chunks(8).enumerate() {
        let valid = chunk.len();
        let lanes: __mmask8 = if valid == 8 { 0xff } else { (1u16 << valid) as u8 - 1 };
        // Padding lanes point at sphere 0 and are masked out of every store that matters.
        let mut ii = [0i32; 8];
        let mut jj = [0i32; 8];
        for (l, &(i, j)) in chunk.iter().enumerate() {
            ii[l] = i as i32;
            jj[l] = j as i32;
        }
        // SAFETY: every index is below the arrays' length (checked by `evaluate`), padding
        // lanes read sphere 0, and the scratch rows are padded to whole chunks of 8.
        unsafe {
            let vi = _mm256_loadu_si256(ii.as_ptr() as *const __m256i);
            let vj = _mm256_loadu_si256(jj.as_ptr() as *const __m256i);
            let at = |a: &[f64], idx: __m256i| _mm512_i32gather_pd::<8>(idx, a.as_ptr());
            let d: [__m512d; 3] = std::array::from_fn(|k| _mm512_sub_pd(at(&c.x[k], vi), at(&c.x[k], vj)));
            let r2 =
                _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])), _mm512_mul_pd(d[2], d[2]));
            let touch = _mm512_add_pd(at(c.radius, vi), at(c.radius, vj));
            let closed = lanes & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, _mm512_mul_pd(touch, touch));
            let r = _mm512_sqrt_pd(r2);
            let g = _mm512_sub_pd(touch, r);
            let inv_r = _mm512_div_pd(_mm512_set1_pd(1.0), r);
            let nrm: [__m512d; 3] = std::array::from_fn(|k| _mm512_mul_pd(d[k], inv_r));
            let dv: [__m512d; 3] = std::array::from_fn(|k| _mm512_sub_pd(at(&c.v[k], vi), at(&c.v[k], vj)));
            let dot = _mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(dv[0], nrm[0]), _mm512_mul_pd(dv[1], nrm[1])),
                _mm512_mul_pd(dv[2], nrm[2]),
            );
            // −x exactly, the sign of a zero included (0 − x is +0 for x = 0).
            let vn = _mm512_mul_pd(dot, _mm512_set1_pd(-1.0));
            let cu = _mm512_maskz_loadu_pd(lanes, c.cu.as_ptr().add(8 * b));
            let raw = _mm512_add_pd(_mm512_mul_pd(kn, g), _mm512_mul_pd(_mm512_mul_pd(xi, cu), vn));
            let f = if law.no_tension { _mm512_max_pd(raw, zero) } else { raw };
            let f = _mm512_maskz_mov_pd(closed, f);
            let mut fk: [__m512d; 3] = std::array::from_fn(|k| _mm512_mul_pd(f, nrm[k]));
            if let Some(dip) = c.dipoles {
                // The scalar path's expression, operation for operation.
                let near = lanes & dip.near[b] & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r2, zero);
                let e = dip.e.map(|v| _mm512_set1_pd(v));
                let inv_r2 = _mm512_mul_pd(inv_r, inv_r);
                let inv_r5 = _mm512_mul_pd(_mm512_mul_pd(inv_r2, inv_r2), inv_r);
                let s =
                    _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d[0], e[0]), _mm512_mul_pd(d[1], e[1])), _mm512_mul_pd(d[2], e[2]));
                let mm = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(3.0 * MU0_4PI), at(dip.m, vi)), at(dip.m, vj));
                let cd = _mm512_mul_pd(mm, inv_r5);
                let five_ss = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(5.0), s), s);
                let radial = _mm512_sub_pd(_mm512_set1_pd(1.0), _mm512_mul_pd(five_ss, inv_r2));
                let two_s = _mm512_mul_pd(_mm512_set1_pd(2.0), s);
                for k in 0..3 {
                    let fd = _mm512_mul_pd(cd, _mm512_add_pd(_mm512_mul_pd(two_s, e[k]), _mm512_mul_pd(radial, d[k])));
                    // +0 off the near lanes, as the scalar path adds.
                    fk[k] = _mm512_add_pd(fk[k], _mm512_maskz_mov_pd(near, fd));
                }
            }
            for k in 0..3 {
                _mm512_storeu_pd(out.f[k].as_mut_ptr().add(8 * b), fk[k]);
            }
            out.closed[b] = closed;
            out.pushing[b] = closed & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(raw, zero);
            contacts += closed.count_ones() as usize;
            // ½ k g² as ((0.5 k) g) g, the scalar loop's order; open lanes add 0.
            let g = _mm512_maskz_mov_pd(closed, g);
            energy = _mm512_add_pd(energy, _mm512_mul_pd(_mm512_mul_pd(half_kn, g), g));
            let ratio = _mm512_div_pd(g, _mm512_min_pd(at(c.radius, vi), at(c.radius, vj)));
            let up = lanes & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(ratio, best);
            best = _mm512_mask_mov_pd(best, up, ratio);
            best_at = _mm512_mask_mov_epi64(best_at, up, _mm512_add_epi64(step, _mm512_set1_epi64(8 * b as i64)));
        }
    }
    let mut e = [0.0; 8];
    let mut r = [0.0; 8];
    let mut at = [0i64; 8];
    // SAFETY: each array holds 8 lanes.
    unsafe {
        _mm512_storeu_pd(e.as_mut_ptr(), energy);
        _mm512_storeu_pd(r.as_mut_ptr(), best);
        _mm512_storeu_epi64(at.as_mut_ptr(), best_at);
    }
    // The largest ratio; among equal ones the earliest candidate, as the scalar loop keeps.
    let (mut max_ratio, mut max_at) = (0.0, None);
    for l in 0..8 {
        if at[l] >= 0 && (r[l] > max_ratio || (r[l] == max_ratio && max_at.is_some_and(|m| (at[l] as usize) < m))) {
            (max_ratio, max_at) = (r[l], Some(at[l] as usize));
        }
    }
    (out.contacts, out.elastic_energy, out.max_ratio, out.max_at) = (contacts, reduce(&e), max_ratio, max_at);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Positions, velocities, radii, candidate pairs and dashpot units of a test packing.
    type Pressed = ([Vec<f64>; 3], [Vec<f64>; 3], Vec<f64>, Vec<(u32, u32)>, Vec<f64>);

    /// Spheres of mixed radii packed tighter than touching (most candidates closed, some
    /// pulling apart, a tail chunk shorter than 8): the vector path against the scalar one.
    fn pressed(n: usize, seed: u64) -> Pressed {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let side = (n as f64).cbrt().ceil() as usize;
        let (mut x, mut v): ([Vec<f64>; 3], [Vec<f64>; 3]) = Default::default();
        let mut radius = Vec::new();
        for q in 0..n {
            let cell = [q % side, (q / side) % side, q / (side * side)];
            for k in 0..3 {
                x[k].push(1.9e-6 * cell[k] as f64 + 2e-7 * (rng.random::<f64>() - 0.5));
                v[k].push(0.2 * (rng.random::<f64>() - 0.5));
            }
            radius.push(1e-6 * (0.9 + 0.2 * rng.random::<f64>()));
        }
        let mut pairs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let r2: f64 = (0..3).map(|k| (x[k][i] - x[k][j]).powi(2)).sum();
                if r2 < (radius[i] + radius[j] + 5e-7).powi(2) {
                    pairs.push((i as u32, j as u32));
                }
            }
        }
        // Dashpots that can outpull the springs (|c vₙ| ~ k_n g).
        let cu = (0..pairs.len()).map(|_| 1e-4 * (1.0 + rng.random::<f64>())).collect();
        (x, v, radius, pairs, cu)
    }

    #[test]
    fn both_paths_give_the_same_bits() {
        let (x, v, radius, pairs, cu) = pressed(64, 3);
        assert!(pairs.len() % 8 != 0, "the case should end on a partial chunk");
        // Moments of either sign; some candidates near and some not (the bits decide, not the
        // distance: two of every three).
        let m: Vec<f64> = (0..radius.len()).map(|i| 6e-11 * (1.0 - 0.3 * (i % 3) as f64)).collect();
        let mut bits = vec![0u8; pairs.len().div_ceil(8)];
        for q in (0..pairs.len()).filter(|q| q % 3 != 0) {
            bits[q / 8] |= 1 << (q % 8);
        }
        let near = NearDipoles { m: &m, e: [0.36, -0.48, 0.8], near: &bits };
        let laws = [ContactLaw { kn: 200.0, xi: 0.3, no_tension: true }, ContactLaw { kn: 200.0, xi: 0.9, no_tension: false }];
        for (law, dipoles) in laws.into_iter().flat_map(|l| [(l, None), (l, Some(near))]) {
            let c = Candidates { x: &x, v: &v, radius: &radius, pairs: &pairs, cu: &cu, dipoles };
            let (mut wide, mut plain) = (CandidateForces::default(), CandidateForces::default());
            evaluate(&law, &c, false, |_, d| d, &mut wide);
            evaluate(&law, &c, true, |_, d| d, &mut plain);
            let closed = (0..pairs.len()).filter(|&q| plain.closed(q)).count();
            let pulling = (0..pairs.len()).filter(|&q| plain.closed(q) && !plain.pushing(q)).count();
            assert!(closed > pairs.len() / 4 && closed < pairs.len(), "{closed} of {} closed", pairs.len());
            assert!(law.xi < 0.5 || pulling > 0, "no closed candidate pulls: the case does not test the flags");
            for q in 0..pairs.len() {
                for k in 0..3 {
                    assert_eq!(
                        wide.f[k][q].to_bits(),
                        plain.f[k][q].to_bits(),
                        "candidate {q}, axis {k}, near dipoles {}",
                        dipoles.is_some()
                    );
                }
                assert_eq!((wide.closed(q), wide.pushing(q)), (plain.closed(q), plain.pushing(q)), "candidate {q}");
            }
            assert_eq!(wide.contacts, closed);
            assert_eq!((wide.contacts, wide.max_at), (plain.contacts, plain.max_at));
            assert_eq!(wide.elastic_energy.to_bits(), plain.elastic_energy.to_bits());
            assert_eq!(wide.max_ratio.to_bits(), plain.max_ratio.to_bits());
            assert!(wide.max_ratio > 0.0 && wide.elastic_energy > 0.0);
            if dipoles.is_some() {
                // Exactly the candidates with their bit set have a dipole term.
                let mut bare = CandidateForces::default();
                evaluate(&law, &Candidates { dipoles: None, ..c }, false, |_, d| d, &mut bare);
                for q in 0..pairs.len() {
                    assert_eq!(bare.f[2][q] != wide.f[2][q], q % 3 != 0, "candidate {q}");
                }
            }
        }
    }
}
