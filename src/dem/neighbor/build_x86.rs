/// The reaches of [`NeighborList::build`](super::NeighborList::build)'s vector path (a walled box whose dipole reach
/// covers the contact reach), squared where named so.
#[cfg(target_arch = "x86_64")]
pub(super) struct RowReach {
    pub(super) dipole2: f64,
    pub(super) near_cut: f64,
    pub(super) skin: f64,
    pub(super) full: bool,
    /// The CPU has AVX-512F: sixteen candidates at a time, else four (AVX2).
    pub(super) avx512: bool,
}

/// The vector row builders' checks of their arguments (the candidates and q inside the
/// arrays, indices that fit an i32), and room in both rows for every candidate and `extra`
/// more; returns the rows' lengths before.
#[cfg(target_arch = "x86_64")]
pub(super) fn room(
    rows: [&mut Vec<u32>; 2],
    q: usize,
    cand: &std::ops::Range<usize>,
    sx: &[Vec<f64>; 3],
    sr: &[f64],
    order: &[u32],
    extra: usize,
) -> [usize; 2] {
    let n = order.len();
    assert!(cand.end <= n && sx.iter().all(|v| v.len() == n) && sr.len() == n && q < n && n <= i32::MAX as usize);
    rows.map(|r| {
        r.reserve(cand.len() + extra);
        r.len()
    })
}

#[cfg(target_arch = "x86_64")]
impl RowReach {
    /// The rows of position q (particle i = `order[q]`) from the candidates `cand` (consecutive
    /// positions), appended to `rows` = [dipole, contact] as the scalar loops of
    /// [`NeighborList::build`](super::NeighborList::build) would: dipole, positions u > q within the dipole reach (any
    /// u ≠ q, with full rows); contact, particles j > i within
    /// max(Rᵢ + Rⱼ, r_in) + skin. The same r² expression as the scalar path, so the same rows;
    /// sixteen candidates at a time, kept lanes compressed into place.
    #[target_feature(enable = "avx512f")]
    pub(super) fn append_avx512(
        &self,
        rows: [&mut Vec<u32>; 2],
        q: usize,
        cand: std::ops::Range<usize>,
        sx: &[Vec<f64>; 3],
        sr: &[f64],
        order: &[u32],
    ) {
        use std::arch::x86_64::*;
        let [dip, con] = rows;
        let base = room([&mut *dip, &mut *con], q, &cand, sx, sr, order, 0);
        let mut kept = [0usize; 2];
        let at = [0, 1, 2].map(|k| _mm512_set1_pd(sx[k][q]));
        let dipole2 = _mm512_set1_pd(self.dipole2);
        let (ri, near_cut, skin) = (_mm512_set1_pd(sr[q]), _mm512_set1_pd(self.near_cut), _mm512_set1_pd(self.skin));
        let (qv, iv) = (_mm512_set1_epi32(q as i32), _mm512_set1_epi32(order[q] as i32));
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let mut u = cand.start;
        while u < cand.end {
            let valid = (cand.end - u).min(16);
            let m16: __mmask16 = if valid == 16 { 0xffff } else { ((1u32 << valid) - 1) as u16 };
            // SAFETY: lanes u..u + valid are inside `order`, `sx` and `sr` (cand.end ≤ n), the
            // masked loads touch no other element, and each row has room for cand.len() ≥
            // kept + valid more entries.
            unsafe {
                // Masks of the eight lanes from `off`: within the dipole, contact reach.
                let within = |off: usize, m: __mmask8| {
                    // (Written out: array::map's closure is not inlined into this AVX-512 function.)
                    let d = [
                        _mm512_sub_pd(at[0], _mm512_maskz_loadu_pd(m, sx[0].as_ptr().add(u + off))),
                        _mm512_sub_pd(at[1], _mm512_maskz_loadu_pd(m, sx[1].as_ptr().add(u + off))),
                        _mm512_sub_pd(at[2], _mm512_maskz_loadu_pd(m, sx[2].as_ptr().add(u + off))),
                    ];
                    let r2 = _mm512_add_pd(
                        _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])),
                        _mm512_mul_pd(d[2], d[2]),
                    );
                    let rj = _mm512_maskz_loadu_pd(m, sr.as_ptr().add(u + off));
                    let touch = _mm512_add_pd(_mm512_max_pd(_mm512_add_pd(ri, rj), near_cut), skin);
                    [
                        _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, r2, dipole2),
                        _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, r2, _mm512_mul_pd(touch, touch)),
                    ]
                };
                let (lo, hi) = (within(0, m16 as u8), within(8, (m16 >> 8) as u8));
                let [kd, kc] = [0, 1].map(|r| lo[r] as u16 | (hi[r] as u16) << 8);
                let uv = _mm512_add_epi32(_mm512_set1_epi32(u as i32), lane);
                let j = _mm512_maskz_loadu_epi32(m16, order.as_ptr().add(u) as *const i32);
                let after = _mm512_cmpgt_epu32_mask(j, iv);
                let later_or_full = if self.full { _mm512_cmpneq_epi32_mask(uv, qv) } else { _mm512_cmpgt_epu32_mask(uv, qv) };
                let keep = [kd & later_or_full, kc & after];
                let value = [uv, j];
                for (r, row) in [&mut *dip, &mut *con].into_iter().enumerate() {
                    _mm512_mask_compressstoreu_epi32(row.as_mut_ptr().add(base[r] + kept[r]) as *mut i32, keep[r], value[r]);
                    kept[r] += keep[r].count_ones() as usize;
                }
            }
            u += 16;
        }
        // SAFETY: the first kept[r] entries after base[r] of each row were written above.
        for (r, row) in [dip, con].into_iter().enumerate() {
            unsafe { row.set_len(base[r] + kept[r]) };
        }
    }
}

/// For each 4-bit mask, the byte shuffle that moves the 32-bit lanes it keeps to the front, in
/// order (the compress of [`RowReach::append_avx2`]; AVX2 has no compress-store).
#[cfg(target_arch = "x86_64")]
pub(crate) const COMPRESS4: [[u8; 16]; 16] = {
    let mut t = [[0x80u8; 16]; 16];
    let mut m = 0;
    while m < 16 {
        let mut out = 0;
        let mut lane = 0;
        while lane < 4 {
            if m >> lane & 1 == 1 {
                let mut b = 0;
                while b < 4 {
                    t[m][4 * out + b] = (4 * lane + b) as u8;
                    b += 1;
                }
                out += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    t
};

#[cfg(target_arch = "x86_64")]
impl RowReach {
    /// [`Self::append_avx512`] with AVX2, four candidates at a time: the same masks from the same
    /// r² expression, the kept lanes moved to the front by a byte shuffle from [`COMPRESS4`] and
    /// stored four at a time (the lanes past the kept ones are overwritten by the next store
    /// or cut off by the final length). `DIP` and `CON` say which of the two rows to append.
    #[target_feature(enable = "avx2")]
    pub(super) fn append_avx2<const DIP: bool, const CON: bool>(
        &self,
        rows: [&mut Vec<u32>; 2],
        q: usize,
        cand: std::ops::Range<usize>,
        sx: &[Vec<f64>; 3],
        sr: &[f64],
        order: &[u32],
    ) {
        use std::arch::x86_64::*;
        let [dip, con] = rows;
        // Room for every candidate and one store of four past the last.
        let base = room([&mut *dip, &mut *con], q, &cand, sx, sr, order, 4);
        let mut kept = [0usize; 2];
        let (ax, ay, az) = (_mm256_set1_pd(sx[0][q]), _mm256_set1_pd(sx[1][q]), _mm256_set1_pd(sx[2][q]));
        let dipole2 = _mm256_set1_pd(self.dipole2);
        let (ri, near_cut, skin) = (_mm256_set1_pd(sr[q]), _mm256_set1_pd(self.near_cut), _mm256_set1_pd(self.skin));
        let (qv, iv) = (_mm_set1_epi32(q as i32), _mm_set1_epi32(order[q] as i32));
        let lane = _mm_setr_epi32(0, 1, 2, 3);
        let lane64 = _mm256_setr_epi64x(0, 1, 2, 3);
        let mut u = cand.start;
        while u < cand.end {
            let valid = (cand.end - u).min(4);
            // SAFETY: lanes u..u + valid are inside `order`, `sx` and `sr` (cand.end ≤ n); a
            // tail's loads are masked to those lanes (a masked-out lane is not read, so it
            // cannot fault) and give zeros past them; each row has room for kept + 4 more
            // entries.
            unsafe {
                let tail = _mm256_cmpgt_epi64(_mm256_set1_epi64x(valid as i64), lane64);
                let load = |v: &[f64]| {
                    if valid == 4 { _mm256_loadu_pd(v.as_ptr().add(u)) } else { _mm256_maskload_pd(v.as_ptr().add(u), tail) }
                };
                let (dx, dy, dz) =
                    (_mm256_sub_pd(ax, load(&sx[0])), _mm256_sub_pd(ay, load(&sx[1])), _mm256_sub_pd(az, load(&sx[2])));
                let r2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
                let lanes = (1u32 << valid) - 1;
                let uv = _mm_add_epi32(_mm_set1_epi32(u as i32), lane);
                let (mut keep, mut value) = ([0u32; 2], [uv; 2]);
                if DIP {
                    let kd = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, dipole2)) as u32 & lanes;
                    let later_or_full = if self.full {
                        !(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(uv, qv))) as u32) & 0xf
                    } else {
                        _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(uv, qv))) as u32
                    };
                    keep[0] = kd & later_or_full;
                }
                if CON {
                    let touch = _mm256_add_pd(_mm256_max_pd(_mm256_add_pd(ri, load(sr)), near_cut), skin);
                    let kc = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(touch, touch))) as u32 & lanes;
                    let j = if valid == 4 {
                        _mm_loadu_si128(order.as_ptr().add(u) as *const __m128i)
                    } else {
                        _mm_maskload_epi32(
                            order.as_ptr().add(u) as *const i32,
                            _mm_cmpgt_epi32(_mm_set1_epi32(valid as i32), lane),
                        )
                    };
                    // Indices are below 2³¹, so a signed compare orders them.
                    let after = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(j, iv))) as u32;
                    keep[1] = kc & after;
                    value[1] = j;
                }
                for (r, row) in [&mut *dip, &mut *con].into_iter().enumerate() {
                    if (r == 0 && !DIP) || (r == 1 && !CON) {
                        continue;
                    }
                    let shuffle = _mm_loadu_si128(COMPRESS4[keep[r] as usize].as_ptr() as *const __m128i);
                    let packed = _mm_shuffle_epi8(value[r], shuffle);
                    _mm_storeu_si128(row.as_mut_ptr().add(base[r] + kept[r]) as *mut __m128i, packed);
                    kept[r] += keep[r].count_ones() as usize;
                }
            }
            u += 4;
        }
        // SAFETY: the first kept[r] entries after base[r] of each row were written above.
        for (r, row) in [dip, con].into_iter().enumerate() {
            unsafe { row.set_len(base[r] + kept[r]) };
        }
    }
}
