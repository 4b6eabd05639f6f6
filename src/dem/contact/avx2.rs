use super::*;

/// Quads of candidates per sub-block of [`block_avx2`]: its geometry pass fills this many
/// [`QuadGeometry`] (5 KiB on the stack) before its force pass reads them back.
#[cfg(target_arch = "x86_64")]
pub(super) const SUB_QUADS: usize = 16;

/// One quad's inputs to the force pass of [`block_avx2`], a vector of four candidates each:
/// dx, dy, dz, Rᵢ + Rⱼ, dvx, dvy, dvz, min(Rᵢ, Rⱼ), (3(μ0/4π)·mᵢ)·mⱼ (0 without near dipoles)
/// and c_u.
#[cfg(target_arch = "x86_64")]
pub(super) type QuadGeometry = [std::arch::x86_64::__m256d; 10];

/// The geometry pass of [`block_avx2`]: for each quad of (i, j), the two spheres' rows loaded,
/// [dx, dy, dz, Rᵢ + Rⱼ], [dvx, dvy, dvz, min(Rᵢ, Rⱼ)] and, with near dipoles,
/// (3(μ0/4π)·mᵢ)·mⱼ formed in the rows' lanes and transposed into vectors of four, with the
/// quad's c_u. A pass of its own, so the sixteen rows of a quad are not held in registers
/// across the force arithmetic (AVX2 has 16 registers; in one loop they spill to the stack).
///
/// # Safety
/// The CPU has AVX2; every index is below `rows.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn quad_geometry<const DIP: bool>(
    rows: &[SphereRows],
    quads: &[[(u32, u32); 4]],
    cu: &[[f64; 4]],
    out: &mut [QuadGeometry],
) {
    use std::arch::x86_64::*;
    let c3 = _mm256_set1_pd(3.0 * MU0_4PI);
    let base = rows.as_ptr() as *const f64;
    for ((ij, cu), g) in quads.iter().zip(cu).zip(out) {
        // SAFETY: every index is below rows.len() (the caller's promise); each row is 8
        // aligned f64.
        unsafe {
            let p = |i: u32| _mm256_load_pd(base.add(8 * i as usize));
            let v = |i: u32| _mm256_load_pd(base.add(8 * i as usize + 4));
            let mut dr = [_mm256_setzero_pd(); 4];
            let mut wr = [_mm256_setzero_pd(); 4];
            let mut mr = [_mm256_setzero_pd(); 4];
            for l in 0..4 {
                let (i, j) = ij[l];
                let (pi, pj, vi, vj) = (p(i), p(j), v(i), v(j));
                dr[l] = _mm256_blend_pd::<0b1000>(_mm256_sub_pd(pi, pj), _mm256_add_pd(pi, pj));
                wr[l] = _mm256_blend_pd::<0b1000>(_mm256_sub_pd(vi, vj), _mm256_min_pd(pi, pj));
                if DIP {
                    mr[l] = _mm256_mul_pd(_mm256_mul_pd(vi, c3), vj);
                }
            }
            let [dx, dy, dz, touch] = transpose4(dr);
            let [dvx, dvy, dvz, min_r] = transpose4(wr);
            // Lane 3 of each candidate's product row.
            let mm = if DIP {
                _mm256_permute2f128_pd::<0x31>(_mm256_unpackhi_pd(mr[0], mr[1]), _mm256_unpackhi_pd(mr[2], mr[3]))
            } else {
                _mm256_setzero_pd()
            };
            *g = [dx, dy, dz, touch, dvx, dvy, dvz, min_r, mm, _mm256_loadu_pd(cu.as_ptr())];
        }
    }
}

/// One block of [`evaluate`] for a walled box, four candidates at a time: the scalar path's
/// operations in its order (no fused multiply-adds, an exact square root and division), so the
/// same bits. In sub-blocks of [`SUB_QUADS`] quads: [`quad_geometry`] first, then the forces.
/// A last partial quad comes from padded copies (padding lanes read sphere 0 and are masked
/// out of everything that is kept).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn block_avx2<const DIP: bool>(
    law: &ContactLaw,
    c: &Candidates,
    rows: &[SphereRows],
    pairs: &[(u32, u32)],
    b: &mut Block,
) -> BlockStats {
    use std::arch::x86_64::*;
    debug_assert!(rows.len() == c.radius.len());
    let kn = _mm256_set1_pd(law.kn);
    let xi = _mm256_set1_pd(law.xi);
    let half_kn = _mm256_set1_pd(0.5 * law.kn);
    let zero = _mm256_setzero_pd();
    let band = _mm256_set1_pd(c.band);
    let one = _mm256_set1_pd(1.0);
    let lane = _mm256_setr_epi64x(0, 1, 2, 3);
    let bit = _mm256_setr_epi64x(1, 2, 4, 8);
    // DIP: the caller's `c.dipoles.is_some()`, as a constant (no test per candidate).
    debug_assert_eq!(DIP, c.dipoles.is_some());
    let e = c.dipoles.filter(|_| DIP).map(|d| [_mm256_set1_pd(d.e[0]), _mm256_set1_pd(d.e[1]), _mm256_set1_pd(d.e[2])]);
    let (whole, rest) = pairs.as_chunks::<4>();
    let cu = &c.cu[b.start..b.start + pairs.len()];
    let (cu_whole, cu_rest) = cu.as_chunks::<4>();
    let mut tail = ([[(0u32, 0u32); 4]], [[0.0; 4]]);
    tail.0[0][..rest.len()].copy_from_slice(rest);
    tail.1[0][..rest.len()].copy_from_slice(cu_rest);
    let quads = pairs.len().div_ceil(4);
    // Lanes 0–3 and 4–7 of each chunk of eight (the scalar path's energy[q % 8]): `energy.0`
    // is this quad's, the two swapped after each quad (registers; an array indexed by the
    // quad's parity would live in memory).
    let mut energy = (zero, zero);
    // Per lane: the largest ratio so far and its candidate (the first, as comparisons are strict).
    let (mut best, mut best_at) = (zero, _mm256_set1_epi64x(-1));
    let mut contacts = 0;
    let mut geo = [[zero; 10]; SUB_QUADS];
    for sub in (0..quads).step_by(SUB_QUADS) {
        let end = (sub + SUB_QUADS).min(quads);
        let from_whole = end.min(whole.len()).saturating_sub(sub);
        // SAFETY: the caller checked every index against the arrays; the tail's padding is 0.
        unsafe {
            quad_geometry::<DIP>(rows, &whole[sub..sub + from_whole], &cu_whole[sub..sub + from_whole], &mut geo);
            if from_whole < end - sub {
                quad_geometry::<DIP>(rows, &tail.0, &tail.1, &mut geo[from_whole..]);
            }
        }
        for (qd, g) in (sub..end).zip(&geo) {
            let valid = if qd < whole.len() { 4 } else { rest.len() };
            let lanes = _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_set1_epi64x(valid as i64), lane));
            let q0 = b.start + 4 * qd;
            let [dx, dy, dz, touch, dvx, dvy, dvz, min_r, mm, cu] = *g;
            let d = [dx, dy, dz];
            let r2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
            let closed = _mm256_and_pd(lanes, _mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(touch, touch)));
            let r = _mm256_sqrt_pd(r2);
            let g = _mm256_sub_pd(touch, r);
            let inv_r = _mm256_div_pd(one, r);
            let nrm = [_mm256_mul_pd(dx, inv_r), _mm256_mul_pd(dy, inv_r), _mm256_mul_pd(dz, inv_r)];
            let dot =
                _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dvx, nrm[0]), _mm256_mul_pd(dvy, nrm[1])), _mm256_mul_pd(dvz, nrm[2]));
            // −x exactly, the sign of a zero included.
            let vn = _mm256_mul_pd(dot, _mm256_set1_pd(-1.0));
            let raw = _mm256_add_pd(_mm256_mul_pd(kn, g), _mm256_mul_pd(_mm256_mul_pd(xi, cu), vn));
            let f = if law.no_tension { _mm256_max_pd(raw, zero) } else { raw };
            let f = _mm256_and_pd(f, closed);
            let mut fk = [_mm256_mul_pd(f, nrm[0]), _mm256_mul_pd(f, nrm[1]), _mm256_mul_pd(f, nrm[2])];
            if let (true, Some(dip), Some(e)) = (DIP, c.dipoles, e) {
                let nibble = (dip.near[q0 / 8] >> (q0 % 8)) & 0xf;
                let bits = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(nibble as i64), bit), bit));
                let near = _mm256_and_pd(_mm256_and_pd(lanes, bits), _mm256_cmp_pd::<_CMP_GT_OQ>(r2, zero));
                let inv_r2 = _mm256_mul_pd(inv_r, inv_r);
                let inv_r5 = _mm256_mul_pd(_mm256_mul_pd(inv_r2, inv_r2), inv_r);
                let s = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, e[0]), _mm256_mul_pd(dy, e[1])), _mm256_mul_pd(dz, e[2]));
                let cd = _mm256_mul_pd(mm, inv_r5);
                let five_ss = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(5.0), s), s);
                let radial = _mm256_sub_pd(one, _mm256_mul_pd(five_ss, inv_r2));
                let two_s = _mm256_mul_pd(_mm256_set1_pd(2.0), s);
                for k in 0..3 {
                    let fd = _mm256_mul_pd(cd, _mm256_add_pd(_mm256_mul_pd(two_s, e[k]), _mm256_mul_pd(radial, d[k])));
                    // +0 off the near lanes, as the scalar path adds.
                    fk[k] = _mm256_add_pd(fk[k], _mm256_and_pd(fd, near));
                }
            }
            for k in 0..3 {
                // SAFETY: the block's force rows hold whole chunks of 8, so quad qd's 4 lanes.
                unsafe { _mm256_storeu_pd(b.f[k].as_mut_ptr().add(4 * qd), fk[k]) };
            }
            let shift = 4 * (qd % 2);
            let closed_bits = _mm256_movemask_pd(closed) as u8;
            let pushing_bits = _mm256_movemask_pd(_mm256_and_pd(closed, _mm256_cmp_pd::<_CMP_GT_OQ>(raw, zero))) as u8;
            // |raw| by clearing the sign bit.
            let magnitude = _mm256_andnot_pd(_mm256_set1_pd(-0.0), raw);
            let felt_bits = _mm256_movemask_pd(_mm256_and_pd(lanes, _mm256_cmp_pd::<_CMP_GT_OQ>(magnitude, band))) as u8;
            if shift == 0 {
                (b.closed[qd / 2], b.pushing[qd / 2], b.felt[qd / 2]) = (closed_bits, pushing_bits, felt_bits);
            } else {
                b.closed[qd / 2] |= closed_bits << 4;
                b.pushing[qd / 2] |= pushing_bits << 4;
                b.felt[qd / 2] |= felt_bits << 4;
            }
            // ½ k g² as ((0.5 k) g) g, the scalar loop's order; open lanes add 0.
            let g = _mm256_and_pd(g, closed);
            energy = (energy.1, _mm256_add_pd(energy.0, _mm256_mul_pd(_mm256_mul_pd(half_kn, g), g)));
            contacts += closed_bits.count_ones() as usize;
            let ratio = _mm256_div_pd(g, min_r);
            let up = _mm256_and_pd(lanes, _mm256_cmp_pd::<_CMP_GT_OQ>(ratio, best));
            best = _mm256_blendv_pd(best, ratio, up);
            let at = _mm256_castsi256_pd(_mm256_add_epi64(lane, _mm256_set1_epi64x(q0 as i64)));
            best_at = _mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(best_at), at, up));
        }
    }
    let mut s = BlockStats { contacts, ..BlockStats::default() };
    let mut r = [0.0; 4];
    let mut at = [0i64; 4];
    // SAFETY: `s.energy` holds 8 f64 (lanes 0–3, then 4–7); `r` and `at` hold 4 lanes.
    unsafe {
        // After an odd number of quads the two are swapped once more than they were paired.
        let (first, second) = if quads % 2 == 1 { (energy.1, energy.0) } else { energy };
        _mm256_storeu_pd(s.energy.as_mut_ptr(), first);
        _mm256_storeu_pd(s.energy.as_mut_ptr().add(4), second);
        _mm256_storeu_pd(r.as_mut_ptr(), best);
        _mm256_storeu_si256(at.as_mut_ptr() as *mut __m256i, best_at);
    }
    pick_largest(&r, &at, &mut s);
    s
}
