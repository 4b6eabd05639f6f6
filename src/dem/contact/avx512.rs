use super::*;

/// One block of [`evaluate`] for a walled box, eight candidates at a time by gathers: the scalar
/// path's operations in its order (no fused multiply-adds, an exact square root and division),
/// so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
pub(super) unsafe fn block_avx512(law: &ContactLaw, c: &Candidates, pairs: &[(u32, u32)], out: &mut Block) -> BlockStats {
    use std::arch::x86_64::*;
    let kn = _mm512_set1_pd(law.kn);
    let xi = _mm512_set1_pd(law.xi);
    let half_kn = _mm512_set1_pd(0.5 * law.kn);
    let zero = _mm512_setzero_pd();
    let band = _mm512_set1_pd(c.band);
    let mut energy = zero;
    let mut contacts = 0;
    // Per lane: the largest ratio so far and its candidate (the first, as comparisons are strict).
    let (mut best, mut best_at) = (zero, _mm512_set1_epi64(-1));
    let step = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    for (ch, chunk) in pairs.chunks(8).enumerate() {
        // The chunk's number in the whole list.
        let b = out.start / 8 + ch;
        // Padding lanes point at sphere 0 and are masked out of every store that matters.
        let (lanes, ii, jj): (__mmask8, _, _) = chunk_lanes(chunk);
        // SAFETY: every index is below the arrays' length (checked by `evaluate`), padding
        // lanes read sphere 0, and the scratch rows are padded to whole chunks of 8.
        unsafe {
            let vi = _mm256_loadu_si256(ii.as_ptr() as *const __m256i);
            let vj = _mm256_loadu_si256(jj.as_ptr() as *const __m256i);
            let at = |a: &[f64], idx: __m256i| _mm512_i32gather_pd::<8>(idx, a.as_ptr());
            // (Arrays written out: array::from_fn's closures are not inlined into this AVX-512
            // function, and every vector would go through memory.)
            let d = [
                _mm512_sub_pd(at(&c.x[0], vi), at(&c.x[0], vj)),
                _mm512_sub_pd(at(&c.x[1], vi), at(&c.x[1], vj)),
                _mm512_sub_pd(at(&c.x[2], vi), at(&c.x[2], vj)),
            ];
            let r2 =
                _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])), _mm512_mul_pd(d[2], d[2]));
            let touch = _mm512_add_pd(at(c.radius, vi), at(c.radius, vj));
            let closed = lanes & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, _mm512_mul_pd(touch, touch));
            let r = _mm512_sqrt_pd(r2);
            let g = _mm512_sub_pd(touch, r);
            let inv_r = _mm512_div_pd(_mm512_set1_pd(1.0), r);
            let nrm = [_mm512_mul_pd(d[0], inv_r), _mm512_mul_pd(d[1], inv_r), _mm512_mul_pd(d[2], inv_r)];
            let dv = [
                _mm512_sub_pd(at(&c.v[0], vi), at(&c.v[0], vj)),
                _mm512_sub_pd(at(&c.v[1], vi), at(&c.v[1], vj)),
                _mm512_sub_pd(at(&c.v[2], vi), at(&c.v[2], vj)),
            ];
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
            let mut fk = [_mm512_mul_pd(f, nrm[0]), _mm512_mul_pd(f, nrm[1]), _mm512_mul_pd(f, nrm[2])];
            if let Some(dip) = c.dipoles {
                // The scalar path's expression, operation for operation.
                let near = lanes & dip.near[b] & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(r2, zero);
                let e = [_mm512_set1_pd(dip.e[0]), _mm512_set1_pd(dip.e[1]), _mm512_set1_pd(dip.e[2])];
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
                _mm512_storeu_pd(out.f[k].as_mut_ptr().add(8 * ch), fk[k]);
            }
            out.closed[ch] = closed;
            out.pushing[ch] = closed & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(raw, zero);
            out.felt[ch] = lanes & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_abs_pd(raw), band);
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
    let mut s = BlockStats { contacts, ..BlockStats::default() };
    let mut r = [0.0; 8];
    let mut at = [0i64; 8];
    // SAFETY: each array holds 8 lanes.
    unsafe {
        _mm512_storeu_pd(s.energy.as_mut_ptr(), energy);
        _mm512_storeu_pd(r.as_mut_ptr(), best);
        _mm512_storeu_epi64(at.as_mut_ptr(), best_at);
    }
    pick_largest(&r, &at, &mut s);
    s
}
