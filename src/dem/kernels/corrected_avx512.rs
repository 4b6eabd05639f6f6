//! The corrected pair model ([`crate::dem::model::pair_correction`]) inside the AVX-512 list
//! loop. [`parallel_list_avx512`] with `CORR` notes, for each chunk of a row, its lanes within
//! r_out (from the r² the dipole force has just computed) in a [`NearChunks`] buffer, and every
//! [`NEAR_FLUSH`] such pairs the buffer adds their corrections, eight full lanes at a time, to
//! i (+) and j (−) of the block's buffer; so the corrected model needs no list, pass or sums of
//! its own, and its pairs are exactly the dipole list's within r_out. The expression is
//! [`CorrectedPairs::extra_force`]'s, written as ΔF = A·r + B·e with
//! A = (f₀/r)·(ΔK⊥(1 − c²) − 2c²(ΔK∥ + ΔK_θ)), B = 2f₀ΔK_θ c, f₀ = 3μ0mᵢmⱼ/(4πr⁴), c = r̂·e and
//! ΔK = w(K − 1) with the taper w: odd in r, so Newton's third law holds pair by pair, and the
//! same cubics and taper, so the force differs from the scalar model's by round-off only. The
//! table's cubics load as one 32-byte row per lane and factor, transposed into vectors.
//!
//! On the paper's start at 6 d, 7.4 k of the list's 85 k pairs lie within 2.5 d. Noting a chunk
//! costs a few integer stores and no branch on its lanes (the loop's time grows by 2 %); a
//! correction costs about three dipole pairs' worth (the flush takes 24 % of the plain loop's
//! time, in a profile). A Verlet step then takes 1.24–1.29× one of fixed dipoles, against
//! 1.73–1.75× with a list and pass of its own (gathered positions and cubics, serial sums):
//! medians of 100 alternations of 50 steps of each model in one process, one thread, on the
//! shared two-core bench host.
//!
//! Measured and left out, on the shared host (differences of a few per cent are noise there):
//! a branch on the chunks with a near lane that packs their separation and moments by
//! compresses (1.32–1.36× in alternating `dem run`s, where this form gave 1.31–1.60×: no
//! better); in that variant, one pass per flush that adds each pair to i's entry
//! in turn (a read after each write of the same entry: the flush took 22 % of the plain loop's
//! time in a profile, against 15 % in two passes with i's sum kept per run).

use super::*;
use crate::dem::model::pair_correction::CorrectedPairs;

/// The near pairs a buffer holds before it adds their corrections (a multiple of 8). A flush
/// takes up to 7 more, those of the chunk that crossed it: its arrays hold `NEAR_CAP` pairs
/// (about 4 KiB on the stack).
pub(super) const NEAR_FLUSH: usize = 64;
const NEAR_CAP: usize = NEAR_FLUSH + LANES;

/// The model's constants, once per part: the table, r_out², r_out, r_full, 1/(r_out − r_full),
/// the diameter 2a, the table's intervals.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct NearModel<'a> {
    /// Per interval, 12 coefficients: factor c's cubic at 12 j + 4 c.
    coef: &'a [[[f64; 4]; 3]],
    pub(super) r_out2: f64,
    r_out: f64,
    r_full: f64,
    inv_span: f64,
    two_a: f64,
}

#[cfg(target_arch = "x86_64")]
impl<'a> NearModel<'a> {
    pub(super) fn of(model: &'a CorrectedPairs) -> Self {
        NearModel {
            coef: model.table.cubics(),
            r_out2: model.r_out * model.r_out,
            r_out: model.r_out,
            r_full: model.r_full,
            inv_span: 1.0 / (model.r_out - model.r_full),
            two_a: 2.0 * model.radius,
        }
    }
}

/// The chunks of a part with pairs within r_out, waiting for their corrections: per chunk its
/// row's position i and entry in the block buffer, where the chunk starts in the row, and its
/// lanes within r_out. The loop writes a record for every chunk and keeps those with a lane
/// (a few integer stores and no branch on the lanes), and every [`NEAR_FLUSH`] pairs the
/// buffer adds their corrections.
#[cfg(target_arch = "x86_64")]
pub(super) struct NearChunks {
    row: [(u32, u32); NEAR_FLUSH],
    at: [u32; NEAR_FLUSH],
    lanes: [u8; NEAR_FLUSH],
}

#[cfg(target_arch = "x86_64")]
impl NearChunks {
    pub(super) fn new() -> Self {
        NearChunks { row: [(0, 0); NEAR_FLUSH], at: [0; NEAR_FLUSH], lanes: [0; NEAR_FLUSH] }
    }

    /// Notes, as the loop's `noted`-th chunk with a near lane, the chunk at `at` of row `i`
    /// (its forces on i go to entry `dst`) with the lanes `near` (lane l is the row's entry
    /// `at + ORDER[l]`); the loop counts it only if `near` has a lane, and adds the pairs
    /// ([`NearChunks::flush`]) once they are [`NEAR_FLUSH`] or more, so `noted` <
    /// [`NEAR_FLUSH`] (every chunk counted has a lane).
    #[inline(always)]
    pub(super) fn note(&mut self, noted: usize, near: u8, i: usize, dst: usize, at: usize) {
        debug_assert!(noted < NEAR_FLUSH);
        let c = noted % NEAR_FLUSH;
        (self.row[c], self.at[c], self.lanes[c]) = ((i as u32, dst as u32), at as u32, near);
    }

    /// Adds the corrections of the pairs of the first `noted` chunks into `buf`. Out of line:
    /// the loop's registers stay the dipole force's.
    ///
    /// # Safety
    /// `buf` must point at the block buffer of the part's loop over `list` with the rows
    /// `xyzm` ([`Parallel::xyzm`]), with every `dst` and (unless `FULL`) every j an entry of it.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline(never)]
    pub(super) unsafe fn flush<const FULL: bool, const Z: bool, const PERIODIC: bool>(
        &self,
        noted: usize,
        model: &NearModel,
        wide: &Wide,
        list: &crate::dem::neighbor::Csr,
        xyzm: &[[f64; 4]],
        buf: *mut f64,
    ) {
        /// Lane l of the loop's vectors holds chunk entry ORDER[l] ([`parallel_list_avx512`]).
        const ORDER: [usize; LANES] = [0, 1, 4, 5, 2, 3, 6, 7];
        let mut pairs = NearPairs::new();
        for c in 0..noted {
            let ((i, dst), at) = (self.row[c], self.at[c] as usize);
            let js = &list.row(i as usize)[at..at + LANES];
            let mut near = self.lanes[c];
            while near != 0 {
                let l = near.trailing_zeros() as usize;
                pairs.push(i, dst, js[ORDER[l]]);
                near &= near - 1;
            }
        }
        // SAFETY: the caller's contract, and every i and j indexes `xyzm` (the list's).
        unsafe { pairs.add::<FULL, Z, PERIODIC>(model, wide, xyzm, buf) };
    }
}

/// The pairs of a [`NearChunks`] flush: i and j (positions) and i's entry in the block buffer.
#[cfg(target_arch = "x86_64")]
struct NearPairs {
    i: [u32; NEAR_CAP],
    j: [u32; NEAR_CAP],
    dst: [u32; NEAR_CAP],
    len: usize,
}

#[cfg(target_arch = "x86_64")]
impl NearPairs {
    fn new() -> Self {
        NearPairs { i: [0; NEAR_CAP], j: [0; NEAR_CAP], dst: [0; NEAR_CAP], len: 0 }
    }

    #[inline(always)]
    fn push(&mut self, i: u32, dst: u32, j: u32) {
        let q = self.len;
        (self.i[q], self.j[q], self.dst[q]) = (i, j, dst);
        self.len += 1;
    }

    /// The corrections of every pair into `buf`, eight at a time (the last chunk's missing
    /// lanes masked off), in two passes: first each pair's separation, 1/r, taper and place in
    /// the table, then the factors and forces. The chunks of each pass do not wait for one
    /// another (in one pass, each chunk's chain from r² to the table's rows ran alone). Pairs
    /// of one row follow each other, so i's entry takes their sum once per run of pairs, not a
    /// read after each write.
    ///
    /// # Safety
    /// `buf` as in [`NearChunks::flush`]; every i and j below the length of `xyzm`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn add<const FULL: bool, const Z: bool, const PERIODIC: bool>(
        &self,
        model: &NearModel,
        wide: &Wide,
        xyzm: &[[f64; 4]],
        buf: *mut f64,
    ) {
        use std::arch::x86_64::*;
        let count = self.len;
        let one = _mm512_set1_pd(1.0);
        // the field's direction and the box's periods, as the loop has them
        let e = wide.e;
        let coef = model.coef.as_ptr() as *const f64;
        let rows_ptr = xyzm.as_ptr() as *const f64;
        let last = _mm256_set1_epi32(model.coef.len() as i32 - 1);
        let lanes_of = |start: usize| -> __mmask8 {
            let valid = (count - start).min(LANES);
            if valid == LANES { 0xff } else { (1u16 << valid) as u8 - 1 }
        };
        let mut d = [[0.0f64; NEAR_CAP]; 3];
        let mut cm = [0.0f64; NEAR_CAP];
        let mut y = [0.0f64; NEAR_CAP];
        let mut w = [0.0f64; NEAR_CAP];
        let mut xo = [0.0f64; NEAR_CAP];
        let mut at = [0i32; NEAR_CAP];
        // SAFETY (both passes): start + 8 ≤ NEAR_CAP (start is a multiple of 8 below count <
        // NEAR_CAP), so every load and store of 8 lanes from `start` is inside its array; a
        // chunk's lanes past count read the zeros of `i` and `j` (sphere 0), each row an
        // [x, y, z, m] of `xyzm`; the table offset is that of an interval at most its last,
        // so each 32-byte row read is inside the table; the row writes go to the caller's
        // buffer entries.
        for start in (0..count).step_by(LANES) {
            let lanes = lanes_of(start);
            unsafe {
                let row = |idx: &[u32; NEAR_CAP], l: usize| _mm256_loadu_pd(rows_ptr.add(4 * idx[start + l] as usize));
                let ri = transpose8x4(std::array::from_fn(|l| row(&self.i, l)));
                let rj = transpose8x4(std::array::from_fn(|l| row(&self.j, l)));
                // as the loop has them: xᵢ − xⱼ (its minimum image in a periodic box), and
                // (3(μ0/4π)·mᵢ)·mⱼ
                let dv = [_mm512_sub_pd(ri[0], rj[0]), _mm512_sub_pd(ri[1], rj[1]), _mm512_sub_pd(ri[2], rj[2])];
                let dv = wide.image::<PERIODIC>(dv);
                let cmv = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(3.0 * MU0_4PI), ri[3]), rj[3]);
                let r2 = _mm512_fmadd_pd(dv[2], dv[2], _mm512_fmadd_pd(dv[1], dv[1], _mm512_mul_pd(dv[0], dv[0])));
                // 1/r as the dipole force has it (rsqrt14 and two Newton steps); lanes off the
                // chunk take 1/r = 0, so r = 0 (full weight) and f₀ = 0
                let hx = _mm512_mul_pd(r2, _mm512_set1_pd(0.5));
                let mut yv = _mm512_maskz_rsqrt14_pd(lanes, r2);
                for _ in 0..2 {
                    yv = _mm512_mul_pd(yv, _mm512_fnmadd_pd(hx, _mm512_mul_pd(yv, yv), _mm512_set1_pd(1.5)));
                }
                let r = _mm512_mul_pd(r2, yv);
                let s = _mm512_mul_pd(_mm512_sub_pd(_mm512_set1_pd(model.r_out), r), _mm512_set1_pd(model.inv_span));
                let smooth = _mm512_mul_pd(_mm512_mul_pd(s, s), _mm512_fnmadd_pd(_mm512_set1_pd(2.0), s, _mm512_set1_pd(3.0)));
                let full = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(r, _mm512_set1_pd(model.r_full));
                let u = _mm512_min_pd(_mm512_mul_pd(_mm512_set1_pd(model.two_a), yv), one);
                let t = _mm512_mul_pd(_mm512_sqrt_pd(_mm512_sub_pd(one, u)), _mm512_set1_pd(model.coef.len() as f64));
                let jv = _mm256_min_epi32(_mm512_cvttpd_epi32(t), last);
                for k in 0..3 {
                    _mm512_storeu_pd(d[k].as_mut_ptr().add(start), dv[k]);
                }
                _mm512_storeu_pd(cm.as_mut_ptr().add(start), _mm512_maskz_mov_pd(lanes, cmv));
                _mm512_storeu_pd(y.as_mut_ptr().add(start), yv);
                _mm512_storeu_pd(w.as_mut_ptr().add(start), _mm512_mask_mov_pd(smooth, full, one));
                _mm512_storeu_pd(xo.as_mut_ptr().add(start), _mm512_sub_pd(t, _mm512_cvtepi32_pd(jv)));
                _mm256_storeu_si256(at.as_mut_ptr().add(start) as *mut __m256i, _mm256_mullo_epi32(jv, _mm256_set1_epi32(12)));
            }
        }
        // i's entry and the sum of the present run of pairs with it
        let (mut row_i, mut sum_i) = (self.dst[0] as usize, _mm256_setzero_pd());
        for start in (0..count).step_by(LANES) {
            let lanes = lanes_of(start);
            unsafe {
                let load = |a: &[f64; NEAR_CAP]| _mm512_maskz_loadu_pd(lanes, a.as_ptr().add(start));
                let d = [load(&d[0]), load(&d[1]), load(&d[2])];
                let (cm, y, w, xo) = (load(&cm), load(&y), load(&w), load(&xo));
                // factor c's four coefficients of each lane, transposed into one vector per power
                let dk: [__m512d; 3] = std::array::from_fn(|c| {
                    let row = |l: usize| _mm256_loadu_pd(coef.add(at[start + l] as usize + 4 * c));
                    let [p0, p1, p2, p3] = transpose8x4([row(0), row(1), row(2), row(3), row(4), row(5), row(6), row(7)]);
                    let kc = _mm512_fmadd_pd(_mm512_fmadd_pd(_mm512_fmadd_pd(p3, xo, p2), xo, p1), xo, p0);
                    _mm512_mul_pd(w, _mm512_sub_pd(kc, one))
                });
                let [dpar, dperp, dtheta] = dk;
                let sdot = if Z {
                    _mm512_mul_pd(d[2], e[2])
                } else {
                    _mm512_fmadd_pd(d[2], e[2], _mm512_fmadd_pd(d[1], e[1], _mm512_mul_pd(d[0], e[0])))
                };
                let c = _mm512_mul_pd(sdot, y);
                let cc = _mm512_mul_pd(c, c);
                let inv_r2 = _mm512_mul_pd(y, y);
                let f0 = _mm512_mul_pd(cm, _mm512_mul_pd(inv_r2, inv_r2));
                let two_cc = _mm512_add_pd(cc, cc);
                let bracket = _mm512_fnmadd_pd(two_cc, _mm512_add_pd(dpar, dtheta), _mm512_mul_pd(dperp, _mm512_sub_pd(one, cc)));
                let a = _mm512_mul_pd(_mm512_mul_pd(f0, y), bracket);
                let b = _mm512_mul_pd(_mm512_add_pd(f0, f0), _mm512_mul_pd(dtheta, c));
                let f = if Z {
                    [_mm512_mul_pd(a, d[0]), _mm512_mul_pd(a, d[1]), _mm512_fmadd_pd(b, e[2], _mm512_mul_pd(a, d[2]))]
                } else {
                    [
                        _mm512_fmadd_pd(b, e[0], _mm512_mul_pd(a, d[0])),
                        _mm512_fmadd_pd(b, e[1], _mm512_mul_pd(a, d[1])),
                        _mm512_fmadd_pd(b, e[2], _mm512_mul_pd(a, d[2])),
                    ]
                };
                for (l, row) in rows_of(f).into_iter().enumerate().take((count - start).min(LANES)) {
                    let q = start + l;
                    let dst = self.dst[q] as usize;
                    if dst != row_i {
                        let pi = buf.add(4 * row_i);
                        _mm256_storeu_pd(pi, _mm256_add_pd(_mm256_loadu_pd(pi), sum_i));
                        (row_i, sum_i) = (dst, _mm256_setzero_pd());
                    }
                    sum_i = _mm256_add_pd(sum_i, row);
                    if !FULL {
                        let pj = buf.add(4 * self.j[q] as usize);
                        _mm256_storeu_pd(pj, _mm256_sub_pd(_mm256_loadu_pd(pj), row));
                    }
                }
            }
        }
        if count > 0 {
            // SAFETY: row_i is a pair's dst, an entry of `buf` (the caller's contract).
            unsafe {
                let pi = buf.add(4 * row_i);
                _mm256_storeu_pd(pi, _mm256_add_pd(_mm256_loadu_pd(pi), sum_i));
            }
        }
    }
}

/// Eight lanes of [fx, fy, fz] into the eight rows [fx, fy, fz, 0], row l from lane l.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
#[inline]
fn rows_of(f: [std::arch::x86_64::__m512d; 3]) -> [std::arch::x86_64::__m256d; 8] {
    use std::arch::x86_64::*;
    let zero = _mm512_setzero_pd();
    let v0 = _mm512_unpacklo_pd(f[0], f[1]); // (x0 y0) (x2 y2) (x4 y4) (x6 y6)
    let v1 = _mm512_unpackhi_pd(f[0], f[1]); // (x1 y1) (x3 y3) …
    let v2 = _mm512_unpacklo_pd(f[2], zero); // (z0 0) (z2 0) …
    let v3 = _mm512_unpackhi_pd(f[2], zero);
    // 128-bit blocks: (a.b0, b.b0, a.b1, b.b1) holds rows 0 and 2 of a pair of vectors
    let lo = |a: __m512d, b: __m512d| {
        _mm512_shuffle_f64x2::<0b11_01_10_00>(
            _mm512_shuffle_f64x2::<0b01_00_01_00>(a, b),
            _mm512_shuffle_f64x2::<0b01_00_01_00>(a, b),
        )
    };
    let hi = |a: __m512d, b: __m512d| {
        _mm512_shuffle_f64x2::<0b11_01_10_00>(
            _mm512_shuffle_f64x2::<0b11_10_11_10>(a, b),
            _mm512_shuffle_f64x2::<0b11_10_11_10>(a, b),
        )
    };
    let (p02, p13, p46, p57) = (lo(v0, v2), lo(v1, v3), hi(v0, v2), hi(v1, v3));
    let (l0, h0) = (_mm512_castpd512_pd256(p02), _mm512_extractf64x4_pd::<1>(p02));
    let (l1, h1) = (_mm512_castpd512_pd256(p13), _mm512_extractf64x4_pd::<1>(p13));
    let (l4, h4) = (_mm512_castpd512_pd256(p46), _mm512_extractf64x4_pd::<1>(p46));
    let (l5, h5) = (_mm512_castpd512_pd256(p57), _mm512_extractf64x4_pd::<1>(p57));
    [l0, l1, h0, h1, l4, l5, h4, h5]
}

/// Eight rows of four into four vectors of eight, lane l of vector k holding `r[l][k]`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
#[inline]
fn transpose8x4(r: [std::arch::x86_64::__m256d; 8]) -> [std::arch::x86_64::__m512d; 4] {
    use std::arch::x86_64::*;
    let t0 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(r[0]), r[2]);
    let t1 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(r[1]), r[3]);
    let t2 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(r[4]), r[6]);
    let t3 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(r[5]), r[7]);
    let u0 = _mm512_unpacklo_pd(t0, t1); // a0 a1 c0 c1 | a2 a3 c2 c3
    let u1 = _mm512_unpackhi_pd(t0, t1); // b0 b1 d0 d1 | b2 b3 d2 d3
    let u2 = _mm512_unpacklo_pd(t2, t3);
    let u3 = _mm512_unpackhi_pd(t2, t3);
    [
        _mm512_shuffle_f64x2::<0b10_00_10_00>(u0, u2),
        _mm512_shuffle_f64x2::<0b10_00_10_00>(u1, u3),
        _mm512_shuffle_f64x2::<0b11_01_11_01>(u0, u2),
        _mm512_shuffle_f64x2::<0b11_01_11_01>(u1, u3),
    ]
}
