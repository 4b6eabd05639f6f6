use super::*;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
pub(super) fn rsqrt_avx512(x: &[f64; LANES]) -> [f64; LANES] {
    use std::arch::x86_64::*;
    // SAFETY: `x` holds 8 f64; unaligned loads and stores are allowed.
    unsafe {
        let v = _mm512_loadu_pd(x.as_ptr());
        let hx = _mm512_mul_pd(v, _mm512_set1_pd(0.5));
        let th = _mm512_set1_pd(1.5);
        let mut y = _mm512_rsqrt14_pd(v);
        for _ in 0..2 {
            // y ← y (1.5 − ½ x y²)
            let yy = _mm512_mul_pd(y, y);
            y = _mm512_mul_pd(y, _mm512_fnmadd_pd(hx, yy, th));
        }
        let mut out = [0.0; LANES];
        _mm512_storeu_pd(out.as_mut_ptr(), y);
        out
    }
}

/// Add the lane sums of a row's three force vectors to its entry (the same order as
/// [`reduce`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) fn add_row_sums(b: &mut Acc, v: [std::arch::x86_64::__m512d; 3]) {
    use std::arch::x86_64::*;
    for (k, v) in v.into_iter().enumerate() {
        let mut a = [0.0; LANES];
        // SAFETY: `a` holds 8 f64.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), v) };
        b[k] += reduce(&a);
    }
}

/// The constants of the AVX-512 parallel-moment loops.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Wide {
    /// 2e: the field's direction, doubled (the 2s·e term of the force).
    pub(super) e2: [std::arch::x86_64::__m512d; 3],
    pub(super) e: [std::arch::x86_64::__m512d; 3],
    pub(super) rc2: std::arch::x86_64::__m512d,
    /// max(rin2, the least positive normal f64): one compare leaves out r = 0 (padding, and i
    /// itself in full rows) and the near pairs of a split loop's far part.
    pub(super) rin2: std::arch::x86_64::__m512d,
    /// The box length L and 1/L per axis for the minimum image (0 and 0 on a walled axis).
    pub(super) period: [std::arch::x86_64::__m512d; 3],
    pub(super) inv_period: [std::arch::x86_64::__m512d; 3],
}

#[cfg(target_arch = "x86_64")]
impl Wide {
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) fn of(k: &Parallel) -> Wide {
        use std::arch::x86_64::*;
        let img = images(k.period);
        Wide {
            e2: k.e.map(|v| _mm512_set1_pd(2.0 * v)),
            e: k.e.map(|v| _mm512_set1_pd(v)),
            rc2: _mm512_set1_pd(k.rc2),
            rin2: _mm512_set1_pd(k.rin2.max(f64::MIN_POSITIVE)),
            period: img.map(|(l, _)| _mm512_set1_pd(l)),
            inv_period: img.map(|(_, inv)| _mm512_set1_pd(inv)),
        }
    }

    /// With `PERIODIC`, the separations `d` put to their minimum image, d − L·round(d/L) per
    /// axis as the portable loops' [`image`] has it (a product, then a difference: no fused
    /// multiply-add, so the same value), except that `vrndscalepd` rounds halves to even where
    /// `f64::round` rounds them away from zero: the two differ only where d/L is a half-integer,
    /// whose image lies L/2 away, beyond the cutoff (below half the box), so the pair is left out
    /// either way. A walled axis (L = 1/L = 0) keeps d exactly. Without `PERIODIC`, `d` as it is.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    pub(super) fn image<const PERIODIC: bool>(&self, d: [std::arch::x86_64::__m512d; 3]) -> [std::arch::x86_64::__m512d; 3] {
        use std::arch::x86_64::*;
        if !PERIODIC {
            return d;
        }
        std::array::from_fn(|k| {
            let turns = _mm512_roundscale_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(_mm512_mul_pd(
                d[k],
                self.inv_period[k],
            ));
            _mm512_sub_pd(d[k], _mm512_mul_pd(self.period[k], turns))
        })
    }

    /// The forces on i of eight j at r = (dx, dy, dz), with c0·mj = 3(μ0/4π)·mᵢmⱼ; lanes
    /// outside `lanes`, outside rin2 ≤ r² < rc2 or at r = 0 give 0. rsqrt14 and two Newton
    /// steps (relative error about 2⁻⁵²), then F = c·(1 − 5s²/r²)·r + c·s·2e with
    /// c = c0·mj/r⁵ and s = r·e. The lanes left out start from 1/r = 0 (a masked rsqrt14), so
    /// every product after it is 0 there.
    ///
    /// With `Z` the field lies along ±z (e = (0, 0, ±1), as in the paper's scene): s = dz·e_z
    /// and the 2s·e term only enters F_z, which leaves out the products with e's zero
    /// components (the same values: each of them adds an exact zero).
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    pub(super) fn forces<const Z: bool>(
        &self,
        lanes: std::arch::x86_64::__mmask8,
        d: [std::arch::x86_64::__m512d; 3],
        cm: std::arch::x86_64::__m512d,
    ) -> [std::arch::x86_64::__m512d; 3] {
        self.forces_kept::<Z>(lanes, d, cm).0
    }

    /// [`Wide::forces`], with the lanes kept and r², which the corrected pair model reads
    /// ([`super::corrected_avx512`]).
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    pub(super) fn forces_kept<const Z: bool>(
        &self,
        lanes: std::arch::x86_64::__mmask8,
        d: [std::arch::x86_64::__m512d; 3],
        cm: std::arch::x86_64::__m512d,
    ) -> ([std::arch::x86_64::__m512d; 3], std::arch::x86_64::__mmask8, std::arch::x86_64::__m512d) {
        use std::arch::x86_64::*;
        let [dx, dy, dz] = d;
        let [ex, ey, ez] = self.e;
        let [e2x, e2y, e2z] = self.e2;
        let one = _mm512_set1_pd(1.0);
        let r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
        let keep = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(lanes, r2, self.rc2) & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(r2, self.rin2);
        let hx = _mm512_mul_pd(r2, _mm512_set1_pd(0.5));
        let mut y = _mm512_maskz_rsqrt14_pd(keep, r2);
        for _ in 0..2 {
            let yy = _mm512_mul_pd(y, y);
            y = _mm512_mul_pd(y, _mm512_fnmadd_pd(hx, yy, _mm512_set1_pd(1.5)));
        }
        let inv_r2 = _mm512_mul_pd(y, y);
        let inv_r5 = _mm512_mul_pd(_mm512_mul_pd(inv_r2, inv_r2), y);
        let sdot =
            if Z { _mm512_mul_pd(dz, ez) } else { _mm512_fmadd_pd(dz, ez, _mm512_fmadd_pd(dy, ey, _mm512_mul_pd(dx, ex))) };
        let c = _mm512_mul_pd(cm, inv_r5);
        let radial = _mm512_fnmadd_pd(_mm512_set1_pd(5.0), _mm512_mul_pd(_mm512_mul_pd(sdot, sdot), inv_r2), one);
        let cr = _mm512_mul_pd(c, radial);
        let cs = _mm512_mul_pd(c, sdot);
        if Z {
            return ([_mm512_mul_pd(cr, dx), _mm512_mul_pd(cr, dy), _mm512_fmadd_pd(cs, e2z, _mm512_mul_pd(cr, dz))], keep, r2);
        }
        let f = [
            _mm512_fmadd_pd(cs, e2x, _mm512_mul_pd(cr, dx)),
            _mm512_fmadd_pd(cs, e2y, _mm512_mul_pd(cr, dy)),
            _mm512_fmadd_pd(cs, e2z, _mm512_mul_pd(cr, dz)),
        ];
        (f, keep, r2)
    }
}

/// Row `pos` of a list loop's part: the row's particle (position), its output entry and its
/// padded j.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn list_row<'a, const FULL: bool>(
    part: &Part,
    list: &'a crate::dem::neighbor::Csr,
    pos: usize,
) -> (usize, usize, &'a [u32]) {
    let (i, dst) = target::<FULL>(part, pos);
    let js = list.row(i);
    debug_assert!(js.len().is_multiple_of(LANES));
    (i, dst, js)
}

/// Row i's [x, y, z, 3(μ0/4π)·mᵢ] for the list loops (the pair's constant is that times mⱼ).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn row_of(k: &Parallel, i: usize) -> [f64; 4] {
    let [x, y, z, m] = k.xyzm[i];
    [x, y, z, 3.0 * MU0_4PI * m]
}

/// The parallel-moment loop over a padded half list with AVX-512 (walled or periodic boxes): the
/// expression of [`parallel_block_impl`] with `rsqrt_avx512`, in explicit vectors and with
/// fused multiply-adds (so it differs from the portable loops by round-off). Each chunk
/// loads eight [x, y, z, m] rows and transposes them into four vectors; the eight pair forces
/// are transposed back into [fx, fy, fz, 0] rows and subtracted from the j rows of `buf`. The
/// transposes order the lanes as `ORDER` (a fixed permutation of the chunk).
///
/// With `FULL` the list holds each pair from both ends and nothing is written to j. With
/// `CORR` the loop adds the corrected pair model's corrections ([`Parallel::corrected`]) of
/// the pairs within its r_out ([`super::corrected_avx512`]). With `PERIODIC` each separation
/// goes to its minimum image ([`Wide::image`]) before anything else reads it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn parallel_list_avx512<const FULL: bool, const Z: bool, const CORR: bool, const PERIODIC: bool>(
    k: &Parallel,
    part: &Part,
    list: &crate::dem::neighbor::Csr,
    buf: &mut [Acc],
) {
    use super::corrected_avx512::{NEAR_FLUSH, NearChunks, NearModel};
    use std::arch::x86_64::*;
    /// Lane l of the transposed vectors holds chunk entry ORDER[l].
    const ORDER: [usize; LANES] = [0, 1, 4, 5, 2, 3, 6, 7];
    let n = k.xyzm.len();
    assert!(FULL || buf.len() >= n);
    let w = Wide::of(k);
    let zero = _mm512_setzero_pd();
    let (rows_ptr, buf_ptr) = (k.xyzm.as_ptr() as *const f64, buf.as_mut_ptr() as *mut f64);
    let model = match k.corrected {
        Some(c) if CORR => Some(NearModel::of(c)),
        _ => None,
    };
    let r_out2 = _mm512_set1_pd(model.as_ref().map_or(0.0, |m| m.r_out2));
    // the chunks noted in `near` (each with a near lane) and their near lanes
    let mut near = NearChunks::new();
    let (mut noted, mut pairs) = (0, 0);
    for pos in part.range.clone() {
        let (i, dst, js) = list_row::<FULL>(part, list, pos);
        let [xi, yi, zi, c0] = row_of(k, i).map(|v| _mm512_set1_pd(v));
        let mut ax = zero;
        let mut ay = zero;
        let mut az = zero;
        debug_assert!(js.len().is_multiple_of(LANES), "rows padded to neighbor::pad(Isa::Avx512)");
        for (at, ch) in js.chunks_exact(LANES).enumerate() {
            debug_assert!(ch.iter().all(|&j| (j as usize) < n));
            // SAFETY: every index in the list is < n = xyzm.len() ≤ buf.len() (the list was
            // built for these particles), so each 32-byte row read or written is inside its
            // array; unaligned loads and stores are allowed.
            unsafe {
                let row = |l: usize| _mm256_loadu_pd(rows_ptr.add(4 * ch[l] as usize));
                let t0 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(0)), row(4));
                let t1 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(1)), row(5));
                let t2 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(2)), row(6));
                let t3 = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(3)), row(7));
                let u0 = _mm512_unpacklo_pd(t0, t1); // x0 x1 z0 z1 | x4 x5 z4 z5
                let u1 = _mm512_unpackhi_pd(t0, t1); // y0 y1 m0 m1 | y4 y5 m4 m5
                let u2 = _mm512_unpacklo_pd(t2, t3);
                let u3 = _mm512_unpackhi_pd(t2, t3);
                // 128-bit blocks (0, 2) of the first and (0, 2) of the second: lanes ORDER.
                let xj = _mm512_shuffle_f64x2::<0b10_00_10_00>(u0, u2);
                let zj = _mm512_shuffle_f64x2::<0b11_01_11_01>(u0, u2);
                let yj = _mm512_shuffle_f64x2::<0b10_00_10_00>(u1, u3);
                let mj = _mm512_shuffle_f64x2::<0b11_01_11_01>(u1, u3);
                let d = w.image::<PERIODIC>([_mm512_sub_pd(xi, xj), _mm512_sub_pd(yi, yj), _mm512_sub_pd(zi, zj)]);
                let cm = _mm512_mul_pd(c0, mj);
                let ([fx, fy, fz], keep, r2) = w.forces_kept::<Z>(0xff, d, cm);
                ax = _mm512_add_pd(ax, fx);
                ay = _mm512_add_pd(ay, fy);
                az = _mm512_add_pd(az, fz);
                if !FULL {
                    // Back to rows: v0 = fx fy at even lanes, v1 at odd lanes, v2/v3 fz 0.
                    let v0 = _mm512_unpacklo_pd(fx, fy);
                    let v1 = _mm512_unpackhi_pd(fx, fy);
                    let v2 = _mm512_unpacklo_pd(fz, zero);
                    let v3 = _mm512_unpackhi_pd(fz, zero);
                    // [v0.b0, v0.b1, v2.b0, v2.b1] then blocks (0, 2, 1, 3): rows of lanes 0 and 2.
                    let w = |a: __m512d, b: __m512d, hi: bool| {
                        let s = if hi {
                            _mm512_shuffle_f64x2::<0b11_10_11_10>(a, b)
                        } else {
                            _mm512_shuffle_f64x2::<0b01_00_01_00>(a, b)
                        };
                        _mm512_shuffle_f64x2::<0b11_01_10_00>(s, s)
                    };
                    let p02 = w(v0, v2, false); // lanes 0, 2
                    let p13 = w(v1, v3, false); // lanes 1, 3
                    let p46 = w(v0, v2, true); // lanes 4, 6
                    let p57 = w(v1, v3, true); // lanes 5, 7
                    let sub = |lane: usize, f: __m256d| {
                        let ptr = buf_ptr.add(4 * ch[ORDER[lane]] as usize);
                        _mm256_storeu_pd(ptr, _mm256_sub_pd(_mm256_loadu_pd(ptr), f));
                    };
                    sub(0, _mm512_castpd512_pd256(p02));
                    sub(2, _mm512_extractf64x4_pd::<1>(p02));
                    sub(1, _mm512_castpd512_pd256(p13));
                    sub(3, _mm512_extractf64x4_pd::<1>(p13));
                    sub(4, _mm512_castpd512_pd256(p46));
                    sub(6, _mm512_extractf64x4_pd::<1>(p46));
                    sub(5, _mm512_castpd512_pd256(p57));
                    sub(7, _mm512_extractf64x4_pd::<1>(p57));
                }
                if let Some(model) = &model {
                    // noted after the j rows' stores, whose offsets then leave the registers
                    let lanes = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(keep, r2, r_out2);
                    near.note(noted, lanes, i, dst, LANES * at);
                    noted += (lanes != 0) as usize;
                    pairs += lanes.count_ones() as usize;
                    if pairs >= NEAR_FLUSH {
                        near.flush::<FULL, Z, PERIODIC>(noted, model, &w, list, k.xyzm, buf_ptr);
                        (noted, pairs) = (0, 0);
                    }
                }
            }
        }
        add_row_sums(&mut buf[dst], [ax, ay, az]);
    }
    if let Some(model) = &model {
        // SAFETY: as each flush's in the loop: every dst and j is an entry of `buf`.
        unsafe { near.flush::<FULL, Z, PERIODIC>(noted, model, &w, list, k.xyzm, buf_ptr) };
    }
}

/// One of the four (periodic, full) instances of a pair-loop impl.
/// The parallel-moment loop over *all* pairs with AVX-512 (walled boxes): row i meets every
/// later j (half) or every j (full), eight consecutive j at a time, so the j data load straight
/// from the x, y, z, m arrays and the eight j forces go back to `buf` as four contiguous
/// 64-byte blocks (two [fx, fy, fz, 0] rows each). Lanes past the last particle are masked in
/// the arithmetic and in the stores. The arithmetic is [`Wide::forces`], as in
/// [`parallel_list_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn parallel_all_avx512<const FULL: bool, const Z: bool>(k: &Parallel, part: &Part, n: usize, buf: &mut [Acc]) {
    use std::arch::x86_64::*;
    assert!(k.x.len() == n && k.y.len() == n && k.z.len() == n && k.m.len() == n && (FULL || buf.len() >= n));
    let c3 = 3.0 * MU0_4PI;
    let w = Wide::of(k);
    let zero = _mm512_setzero_pd();
    // Interleave (x0..x3, y0..y3) and (x4..x7, y4..y7); then two rows [x y z 0] per vector.
    let lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11);
    let hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
    let rows_a = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11);
    let rows_b = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
    let buf_ptr = buf.as_mut_ptr() as *mut f64;
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let xi = _mm512_set1_pd(k.x[i]);
        let yi = _mm512_set1_pd(k.y[i]);
        let zi = _mm512_set1_pd(k.z[i]);
        let c0 = _mm512_set1_pd(c3 * k.m[i]);
        let (mut ax, mut ay, mut az) = (zero, zero, zero);
        let first = if FULL { 0 } else { i + 1 };
        let mut j = first;
        while j < n {
            let valid = (n - j).min(LANES);
            let lanes: __mmask8 = if valid == LANES { 0xff } else { (1u16 << valid) as u8 - 1 };
            // SAFETY: lanes j..j + valid are inside the arrays (valid ≤ n − j) and the masked
            // loads and stores touch no other element; unaligned access is allowed.
            unsafe {
                let xj = _mm512_maskz_loadu_pd(lanes, k.x.as_ptr().add(j));
                let yj = _mm512_maskz_loadu_pd(lanes, k.y.as_ptr().add(j));
                let zj = _mm512_maskz_loadu_pd(lanes, k.z.as_ptr().add(j));
                let mj = _mm512_maskz_loadu_pd(lanes, k.m.as_ptr().add(j));
                let d = [_mm512_sub_pd(xi, xj), _mm512_sub_pd(yi, yj), _mm512_sub_pd(zi, zj)];
                let [fx, fy, fz] = w.forces::<Z>(lanes, d, _mm512_mul_pd(c0, mj));
                ax = _mm512_add_pd(ax, fx);
                ay = _mm512_add_pd(ay, fy);
                az = _mm512_add_pd(az, fz);
                if !FULL {
                    let p = _mm512_permutex2var_pd(fx, lo, fy); // x0 y0 … x3 y3
                    let q = _mm512_permutex2var_pd(fx, hi, fy); // x4 y4 … x7 y7
                    let zp = _mm512_permutex2var_pd(fz, lo, zero); // z0 0 … z3 0
                    let zq = _mm512_permutex2var_pd(fz, hi, zero);
                    let blocks = [
                        _mm512_permutex2var_pd(p, rows_a, zp), // rows 0, 1
                        _mm512_permutex2var_pd(p, rows_b, zp), // rows 2, 3
                        _mm512_permutex2var_pd(q, rows_a, zq), // rows 4, 5
                        _mm512_permutex2var_pd(q, rows_b, zq), // rows 6, 7
                    ];
                    for (b, &f) in blocks.iter().enumerate() {
                        let row = 2 * b;
                        if row >= valid {
                            break;
                        }
                        let m: __mmask8 = if row + 1 < valid { 0xff } else { 0x0f };
                        let ptr = buf_ptr.add(4 * (j + row));
                        let old = _mm512_maskz_loadu_pd(m, ptr);
                        _mm512_mask_storeu_pd(ptr, m, _mm512_sub_pd(old, f));
                    }
                }
            }
            j += LANES;
        }
        add_row_sums(&mut buf[dst], [ax, ay, az]);
    }
}

/// [`parallel_list_avx512`] without the corrected pair model.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn parallel_list_avx512_plain<const FULL: bool, const Z: bool, const PERIODIC: bool>(
    k: &Parallel,
    part: &Part,
    list: &crate::dem::neighbor::Csr,
    buf: &mut [Acc],
) {
    parallel_list_avx512::<FULL, Z, false, PERIODIC>(k, part, list, buf)
}

/// [`parallel_list_avx512`] with the corrected pair model.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
pub(super) fn parallel_list_avx512_corrected<const FULL: bool, const Z: bool, const PERIODIC: bool>(
    k: &Parallel,
    part: &Part,
    list: &crate::dem::neighbor::Csr,
    buf: &mut [Acc],
) {
    parallel_list_avx512::<FULL, Z, true, PERIODIC>(k, part, list, buf)
}
