use super::*;

/// Four [x, y, z, w] rows into the four vectors x, y, z and w of their lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn transpose4(r: [std::arch::x86_64::__m256d; 4]) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let t0 = _mm256_unpacklo_pd(r[0], r[1]); // x0 x1 z0 z1
    let t1 = _mm256_unpackhi_pd(r[0], r[1]); // y0 y1 w0 w1
    let t2 = _mm256_unpacklo_pd(r[2], r[3]);
    let t3 = _mm256_unpackhi_pd(r[2], r[3]);
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// Quads of j per piece of a row in [`parallel_list_avx2`]: its gather pass fills this many
/// [`JQuad`] (5 KiB on the stack) before its force pass reads them back. At 6 d a half row
/// holds about 28 quads. Against one pass, pieces of 32 make a Verlet step at 6 d 9 % shorter
/// (16: 7–8 %, 8: 6 %, 4: 3 %), measured on the paper's 1000 spheres on 2 cores.
#[cfg(target_arch = "x86_64")]
pub(super) const ROW_QUADS: usize = 32;
// Every piece starts on an even quad, so a quad's place in its piece has its place's parity.
#[cfg(target_arch = "x86_64")]
const _: () = assert!(ROW_QUADS.is_multiple_of(2));

/// One quad of j for the force pass of [`parallel_list_avx2`], vectors of four lanes: dx, dy,
/// dz, r² (1 off the kept lanes, so no division by 0) and (3(μ0/4π)·mᵢ)·mⱼ (0 off the kept
/// lanes, so their force is 0).
#[cfg(target_arch = "x86_64")]
pub(super) type JQuad = [std::arch::x86_64::__m256d; 5];

/// The field direction e and 2e broadcast to four lanes each, once per loop: built inside
/// [`quad_forces`] they would be broadcast again for every quad (the loop reads `e` through a
/// reference, so the compiler does not hoist them).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct FieldLanes {
    pub(super) e: [std::arch::x86_64::__m256d; 3],
    pub(super) e2: [std::arch::x86_64::__m256d; 3],
}

#[cfg(target_arch = "x86_64")]
impl FieldLanes {
    #[target_feature(enable = "avx")]
    pub(super) fn of(e: Vec3) -> Self {
        use std::arch::x86_64::*;
        FieldLanes { e: e.map(|v| _mm256_set1_pd(v)), e2: e.map(|v| _mm256_set1_pd(2.0 * v)) }
    }
}

/// The force pass's pair forces of one quad (x, y, z vectors, N) for the field direction in
/// `lanes`: F = 3(μ0/4π) mᵢmⱼ/r⁵ · ((1 − 5s²/r²) r + 2s e), s = r·e, as
/// (Q·(1 − 5s²/r²)·r + Q·s·2e)·√r² with Q = (3(μ0/4π)mᵢmⱼ·(1/r²))·(1/r²)², so that the root
/// (the longest latency in the chain) meets the rest of the expression only in the last product,
/// and the division and its products run beside it: 1/r⁵ = (1/r²)³·√r². The loop is bound by
/// the length of each quad's chain, not by its operations (independent extra operations cost
/// almost nothing): against (1/r²)²·((1/r²)·√r²) before the products, 5 % less time in a C copy
/// of the loop on the paper's 4 d list, one core. With `Z` the field lies along ±z,
/// as in [`Wide::forces`]: the products with e's zero components are left out (each added an
/// exact zero, so the same values).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) fn quad_forces<const Z: bool>(g: &JQuad, lanes: &FieldLanes) -> [std::arch::x86_64::__m256d; 3] {
    use std::arch::x86_64::*;
    let [dx, dy, dz, safe, cmj] = *g;
    let (one, five) = (_mm256_set1_pd(1.0), _mm256_set1_pd(5.0));
    let FieldLanes { e: [ex, ey, ez], e2: [e2x, e2y, e2z] } = *lanes;
    let inv_r2 = _mm256_div_pd(one, safe);
    let root = _mm256_sqrt_pd(safe);
    let sdot = if Z { _mm256_mul_pd(dz, ez) } else { _mm256_fmadd_pd(dz, ez, _mm256_fmadd_pd(dy, ey, _mm256_mul_pd(dx, ex))) };
    let q = _mm256_mul_pd(_mm256_mul_pd(cmj, inv_r2), _mm256_mul_pd(inv_r2, inv_r2));
    let radial = _mm256_fnmadd_pd(five, _mm256_mul_pd(_mm256_mul_pd(sdot, sdot), inv_r2), one);
    let (a, b) = (_mm256_mul_pd(q, radial), _mm256_mul_pd(q, sdot));
    let times_root = |v| _mm256_mul_pd(v, root);
    if Z {
        return [
            times_root(_mm256_mul_pd(a, dx)),
            times_root(_mm256_mul_pd(a, dy)),
            times_root(_mm256_fmadd_pd(b, e2z, _mm256_mul_pd(a, dz))),
        ];
    }
    [
        times_root(_mm256_fmadd_pd(b, e2x, _mm256_mul_pd(a, dx))),
        times_root(_mm256_fmadd_pd(b, e2y, _mm256_mul_pd(a, dy))),
        times_root(_mm256_fmadd_pd(b, e2z, _mm256_mul_pd(a, dz))),
    ]
}

/// A row's sums from its two accumulators (lanes 0–3 and 4–7 of each chunk of eight) added
/// to `b` in [`reduce`]'s order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn add_halves(b: &mut Acc, acc: [[std::arch::x86_64::__m256d; 3]; 2]) {
    use std::arch::x86_64::*;
    for k in 0..3 {
        let mut lanes = [0.0; LANES];
        // SAFETY: `lanes` holds 8 f64: lanes 0–3 from the first half, 4–7 from the second.
        unsafe {
            _mm256_storeu_pd(lanes.as_mut_ptr(), acc[0][k]);
            _mm256_storeu_pd(lanes.as_mut_ptr().add(4), acc[1][k]);
        }
        b[k] += reduce(&lanes);
    }
}

/// The gather pass of [`parallel_list_avx2`] for row i (`ri`: its [x, y, z, 3(μ0/4π)·mᵢ]
/// broadcast): each quad's four [x, y, z, m] rows loaded and transposed, the differences, r²
/// and the cutoff test. A pass of its own, so the force pass's chain (division, root, products)
/// is not behind the loads in the same loop. With `PRUNE`, the quad's j with r² < `reach2`
/// are also appended to `kept` at `*len` (moved to the front by a byte shuffle from
/// [`crate::dem::neighbor::COMPRESS4`] and stored four at a time: the lanes past the kept ones are
/// overwritten by the next store or cut off by the final length).
///
/// # Safety
/// The CPU has AVX2 and FMA; every index is below the rows' count behind `rows_ptr`; with
/// `PRUNE`, `kept` has room for `*len` + 4 × quads entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn gather_quads<const PRUNE: bool>(
    rows_ptr: *const f64,
    quads: &[[u32; 4]],
    ri: [std::arch::x86_64::__m256d; 4],
    [rc2, rin2, reach2]: [std::arch::x86_64::__m256d; 3],
    out: &mut [JQuad],
    kept: *mut u32,
    len: &mut usize,
) {
    use std::arch::x86_64::*;
    let [xi, yi, zi, c0] = ri;
    let one = _mm256_set1_pd(1.0);
    for (quad, g) in quads.iter().zip(out) {
        // SAFETY: every index is below the rows' count (the caller's promise), so each 32-byte
        // row read is inside the array; unaligned loads are allowed; `kept` has room for four
        // more entries past `*len`.
        unsafe {
            let row = |l: usize| _mm256_loadu_pd(rows_ptr.add(4 * quad[l] as usize));
            let [xj, yj, zj, mj] = transpose4([row(0), row(1), row(2), row(3)]);
            let (dx, dy, dz) = (_mm256_sub_pd(xi, xj), _mm256_sub_pd(yi, yj), _mm256_sub_pd(zi, zj));
            let rr = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
            // One compare leaves out r = 0 (padding, and i itself in full rows) and the near pairs.
            let keep = _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(rr, rc2), _mm256_cmp_pd::<_CMP_GE_OQ>(rr, rin2));
            *g = [dx, dy, dz, _mm256_blendv_pd(one, rr, keep), _mm256_and_pd(_mm256_mul_pd(c0, mj), keep)];
            if PRUNE {
                // The padding (j = i, r = 0) is kept too, and taken off the row's end after it.
                let m = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(rr, reach2)) as usize;
                let shuffle = _mm_loadu_si128(crate::dem::neighbor::COMPRESS4[m].as_ptr() as *const __m128i);
                let js = _mm_loadu_si128(quad.as_ptr() as *const __m128i);
                _mm_storeu_si128(kept.add(*len) as *mut __m128i, _mm_shuffle_epi8(js, shuffle));
                *len += m.count_ones() as usize;
            }
        }
    }
}

/// The parallel-moment loop over a padded half (or full) list with AVX2 and FMA (walled boxes,
/// CPUs without AVX-512): [`parallel_list_avx512`]'s scheme four lanes wide. Each [x, y, z, m]
/// row is one 256-bit load; four rows transpose into the x, y, z and m vectors of four j, and
/// the four pair forces transpose back into [fx, fy, fz, 0] rows, subtracted from the j rows of
/// `buf`. The force is the same expression with fused multiply-adds and 1/r⁵ as (1/r²)³·√(r²)
/// ([`quad_forces`]), the division and the root each correctly rounded (AVX2 has no
/// double-precision reciprocal square root), so it differs from the portable loops by
/// round-off. A row's chunks of eight go as two halves into two accumulators, reduced in
/// [`reduce`]'s order. Rows go in pieces of [`ROW_QUADS`]
/// quads: [`gather_quads`] first, then the forces. The rows are the list's, or its block's
/// pruned rows ([`Prune::Read`]); with [`Prune::Write`] the list's, whose pairs within the
/// prune reach the gather pass writes to the pruned rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn parallel_list_avx2<const FULL: bool, const Z: bool>(
    k: &Parallel,
    part: &Part,
    list: &crate::dem::neighbor::Csr,
    buf: &mut [Acc],
) {
    match part.prune {
        Prune::Off => list_rows_avx2::<FULL, Z, false>(k, part, |pos| list_row::<FULL>(part, list, pos), None, buf),
        Prune::Read(block) => {
            let rows = block.lock();
            // Their entries index these rows (the gather's safety, as the list's own).
            assert!(!FULL && rows.n == k.xyzm.len() && rows.start.len() == part.range.len() + 1, "pruned rows of this block");
            let first = part.range.start;
            let row = |pos: usize| {
                let r = pos - first;
                (pos, pos, &rows.j[rows.start[r] as usize..rows.start[r + 1] as usize])
            };
            list_rows_avx2::<FULL, Z, false>(k, part, row, None, buf);
        }
        Prune::Write(block, reach2, stamp) => {
            assert!(!FULL, "pruned rows are half rows");
            let mut rows = block.lock();
            let rows = &mut *rows;
            rows.start.clear();
            rows.j.clear();
            // Room for every listed entry of the block and one store of four past the last.
            rows.j.reserve(list.start[part.range.end] - list.start[part.range.start] + 4);
            list_rows_avx2::<FULL, Z, true>(k, part, |pos| list_row::<FULL>(part, list, pos), Some((rows, reach2)), buf);
            (rows.n, rows.stamp) = (k.xyzm.len(), stamp);
        }
    }
}

/// The loop of [`parallel_list_avx2`] over the rows `row(pos)` gives ((i, output entry, j)).
/// With `PRUNE`, each row's j ≠ i with r² < the bound also go to the pruned rows given, padded
/// with i to a multiple of [`crate::dem::neighbor::pad`]`()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn list_rows_avx2<'r, const FULL: bool, const Z: bool, const PRUNE: bool>(
    k: &Parallel,
    part: &Part,
    row: impl Fn(usize) -> (usize, usize, &'r [u32]),
    mut pruned: Option<(&mut crate::dem::neighbor::PrunedRows, f64)>,
    buf: &mut [Acc],
) {
    use std::arch::x86_64::*;
    let n = k.xyzm.len();
    assert!(FULL || buf.len() >= n);
    assert!(!PRUNE || pruned.is_some(), "a pruning loop writes pruned rows");
    let e = FieldLanes::of(k.e);
    let reach2 = pruned.as_ref().map_or(0.0, |p| p.1);
    let cut = [_mm256_set1_pd(k.rc2), _mm256_set1_pd(k.rin2.max(f64::MIN_POSITIVE)), _mm256_set1_pd(reach2)];
    let zero = _mm256_setzero_pd();
    let (rows_ptr, buf_ptr) = (k.xyzm.as_ptr() as *const f64, buf.as_mut_ptr() as *mut f64);
    let mut geo: [JQuad; ROW_QUADS] = [[zero; 5]; ROW_QUADS];
    let pad = crate::dem::neighbor::pad(Isa::Avx2);
    let mut real = 0;
    if let Some((p, _)) = pruned.as_mut() {
        p.start.push(0);
    }
    for pos in part.range.clone() {
        let (i, dst, js) = row(pos);
        debug_assert!(js.iter().all(|&j| (j as usize) < n));
        let ri = row_of(k, i).map(|v| _mm256_set1_pd(v));
        // Lanes 0–3 and 4–7 of each chunk of eight (quads of even and odd place in the row),
        // kept apart to reduce as `reduce` does, in two variables: an array indexed by the
        // quad's place would live on the stack, a load and a store per quad and component.
        let (mut even, mut odd) = ([zero; 3], [zero; 3]);
        let (quads, rest) = js.as_chunks::<4>();
        debug_assert!(rest.is_empty(), "rows padded to neighbor::pad(Isa::Avx2)");
        // The pruned row grows at the end of the pruned entries (room reserved by the caller
        // for every listed entry and four more).
        let (kept, mut len) = match pruned.as_mut() {
            Some((p, _)) => (p.j.as_mut_ptr(), p.j.len()),
            None => (std::ptr::null_mut(), 0),
        };
        let row_start = len;
        // One quad's forces into `a`, and (half rows) out of its four j rows of `buf`.
        macro_rules! quad {
            ($a:ident, $quad:expr, $g:expr) => {{
                let quad: &[u32; 4] = $quad;
                let [fx, fy, fz] = quad_forces::<Z>($g, &e);
                $a[0] = _mm256_add_pd($a[0], fx);
                $a[1] = _mm256_add_pd($a[1], fy);
                $a[2] = _mm256_add_pd($a[2], fz);
                if !FULL {
                    // Back to rows [fx fy fz 0], one per j.
                    let u0 = _mm256_unpacklo_pd(fx, fy); // fx0 fy0 fx2 fy2
                    let u1 = _mm256_unpackhi_pd(fx, fy); // fx1 fy1 fx3 fy3
                    let u2 = _mm256_unpacklo_pd(fz, zero); // fz0 0 fz2 0
                    let u3 = _mm256_unpackhi_pd(fz, zero); // fz1 0 fz3 0
                    let f = [
                        _mm256_permute2f128_pd::<0x20>(u0, u2),
                        _mm256_permute2f128_pd::<0x20>(u1, u3),
                        _mm256_permute2f128_pd::<0x31>(u0, u2),
                        _mm256_permute2f128_pd::<0x31>(u1, u3),
                    ];
                    for (l, fl) in f.into_iter().enumerate() {
                        // SAFETY: every index in the list is < n ≤ buf.len(), so each 32-byte
                        // row written is inside `buf`; unaligned loads and stores are allowed.
                        unsafe {
                            let ptr = buf_ptr.add(4 * quad[l] as usize);
                            _mm256_storeu_pd(ptr, _mm256_sub_pd(_mm256_loadu_pd(ptr), fl));
                        }
                    }
                }
            }};
        }
        for piece in quads.chunks(ROW_QUADS) {
            // SAFETY: every index in the list is < n = xyzm.len() (the list was built for
            // these particles); the CPU has AVX2 and FMA (this function's features); a pruning
            // loop's `kept` has room for this row's entries and four more past them.
            unsafe { gather_quads::<PRUNE>(rows_ptr, piece, ri, cut, &mut geo, kept, &mut len) };
            // Pieces start on an even quad (ROW_QUADS is even): even places to `even`.
            let (twos, last) = piece.as_chunks::<2>();
            for (two, g) in twos.iter().zip(geo.as_chunks::<2>().0) {
                quad!(even, &two[0], &g[0]);
                quad!(odd, &two[1], &g[1]);
            }
            if let [q] = last {
                quad!(even, q, &geo[2 * twos.len()]);
            }
        }
        add_halves(&mut buf[dst], [even, odd]);
        if let Some((p, _)) = pruned.as_mut() {
            // SAFETY: the first `len` entries were written (before this row, or just now by
            // the gather pass); the room reserved holds them and the padding (a row's kept
            // entries padded to `pad` are at most its listed ones, themselves a multiple).
            unsafe { p.j.set_len(len) };
            // The listed padding, last in the row and kept (r = 0): no real pair has j = i.
            while p.j.len() > row_start && p.j[p.j.len() - 1] == i as u32 {
                p.j.pop();
            }
            real += p.j.len() - row_start;
            crate::dem::neighbor::pad_row(&mut p.j, row_start, i as u32, pad);
            p.start.push(p.j.len() as u32);
        }
    }
    if let Some((p, _)) = pruned {
        p.real = real;
    }
}

/// The parallel-moment loop over *all* pairs with AVX2 and FMA (walled boxes, CPUs without
/// AVX-512): row i meets every later j (half) or every j (full), four consecutive j at a time,
/// so the gather pass loads the x, y, z and m of four j straight from their arrays (the last
/// quad of a row by masked loads, its lanes past the last particle left out of everything
/// kept), and the force pass is [`parallel_list_avx2`]'s expression and order. In half rows the
/// four j forces are subtracted in this part's own x, y and z arrays at j (contiguous, no
/// transposes), which are added into the j rows of `buf` after the part's last row, j in order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn parallel_all_avx2<const FULL: bool, const Z: bool>(k: &Parallel, part: &Part, n: usize, buf: &mut [Acc]) {
    use std::arch::x86_64::*;
    assert!(k.x.len() == n && k.y.len() == n && k.z.len() == n && k.m.len() == n && (FULL || buf.len() >= n));
    let e = FieldLanes::of(k.e);
    let (rc2, rin2) = (_mm256_set1_pd(k.rc2), _mm256_set1_pd(k.rin2.max(f64::MIN_POSITIVE)));
    let one = _mm256_set1_pd(1.0);
    let zero = _mm256_setzero_pd();
    let lane = _mm256_setr_epi64x(0, 1, 2, 3);
    let (xs, ys, zs, ms) = (k.x.as_ptr(), k.y.as_ptr(), k.z.as_ptr(), k.m.as_ptr());
    // The j forces of half rows, padded by a quad so the last quad's four lanes fit.
    let mut fj: [Vec<f64>; 3] = std::array::from_fn(|_| if FULL { Vec::new() } else { vec![0.0; n + 4] });
    let mut geo: [JQuad; ROW_QUADS] = [[zero; 5]; ROW_QUADS];
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let (xi, yi, zi) = (_mm256_set1_pd(k.x[i]), _mm256_set1_pd(k.y[i]), _mm256_set1_pd(k.z[i]));
        let c0 = _mm256_set1_pd(3.0 * MU0_4PI * k.m[i]);
        let first = if FULL { 0 } else { i + 1 };
        let mut acc = [[zero; 3]; 2];
        let quads = (n - first).div_ceil(4);
        for piece in (0..quads).step_by(ROW_QUADS) {
            let count = (quads - piece).min(ROW_QUADS);
            for (q, g) in (piece..piece + count).zip(geo.iter_mut()) {
                let j = first + 4 * q;
                let valid = _mm256_cmpgt_epi64(_mm256_set1_epi64x((n - j) as i64), lane);
                // SAFETY: lanes j..j + 4 below n are inside the four arrays (length n) and the
                // masked loads read no other element.
                let [xj, yj, zj, mj] = unsafe { [xs, ys, zs, ms].map(|a| _mm256_maskload_pd(a.add(j), valid)) };
                let (dx, dy, dz) = (_mm256_sub_pd(xi, xj), _mm256_sub_pd(yi, yj), _mm256_sub_pd(zi, zj));
                let rr = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
                // As the list loop's test (r = 0: i itself in full rows), and the lanes past n.
                let keep = _mm256_and_pd(
                    _mm256_castsi256_pd(valid),
                    _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(rr, rc2), _mm256_cmp_pd::<_CMP_GE_OQ>(rr, rin2)),
                );
                *g = [dx, dy, dz, _mm256_blendv_pd(one, rr, keep), _mm256_and_pd(_mm256_mul_pd(c0, mj), keep)];
            }
            for (t, (q, g)) in (piece..piece + count).zip(&geo).enumerate() {
                let f = quad_forces::<Z>(g, &e);
                let a = &mut acc[t % 2];
                for c in 0..3 {
                    a[c] = _mm256_add_pd(a[c], f[c]);
                }
                if FULL {
                    continue;
                }
                let j = first + 4 * q;
                for (c, fc) in f.into_iter().enumerate() {
                    // j + 4 ≤ n + 4 = fj[c].len(): the padded arrays hold the whole quad.
                    let out = &mut fj[c][j..j + 4];
                    // SAFETY: `out` is 4 f64; unaligned loads and stores are allowed.
                    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), _mm256_sub_pd(_mm256_loadu_pd(out.as_ptr()), fc)) };
                }
            }
        }
        add_halves(&mut buf[dst], acc);
    }
    if !FULL {
        // Half rows of this part reach j > its first row only.
        let from = part.range.start.min(n);
        for (j, b) in buf[..n].iter_mut().enumerate().skip(from) {
            for c in 0..3 {
                b[c] += fj[c][j];
            }
        }
    }
}
