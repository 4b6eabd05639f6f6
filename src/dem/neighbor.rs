//! Neighbour lists: a cell list builds a Verlet list of radius r_c + skin, rebuilt only when
//! some particle has moved more than skin/2 since the last build (then no pair inside r_c can
//! be missing from the list).
//!
//! Both lists are *half* (each pair once): the pair loops add a pair's force to one sphere and
//! subtract it from the other ([`super::kernels`]). The dipole list lives in *position* space:
//! its rows and entries are positions in the cell order of the last build
//! ([`NeighborList::visit`]), each row holding later positions only (or, with full rows from
//! [`super::kernels::FULL_FROM`] spheres on, every other), so a row's neighbours are near it in
//! memory as well as in space. Its rows are split into blocks of about equal work for the
//! blocked, thread-count-independent sums. The contact list (particles, j > i), much shorter,
//! carries each contact's state between steps.
//!
//! Between builds the dipole rows are also *pruned* (the inner list of GROMACS' dynamic
//! pruning): the AVX2 list loop writes each block's pairs within r_c + skin/4 as it computes the
//! forces ([`PrunedRows`]), and reads those rows instead of the listed ones while no sphere has
//! moved skin/8 since, so the steps between evaluate about 3 % of pairs outside the cutoff
//! instead of 12 % (at 4 diameters on the paper's start). A prune costs the loop of its step
//! about 15 % more; at the paper's start it comes every ~24 steps, a build every ~125.

use super::particles::{Faces, Particles, SimBox};
use std::sync::{Mutex, MutexGuard};

/// A list in compressed rows: the neighbours of i are `j[start[i]..start[i + 1]]`, each row
/// padded with i itself to a multiple of [`pad`]`()` entries (the pair loops skip r = 0).
#[derive(Clone, Debug, Default)]
pub struct Csr {
    pub start: Vec<usize>,
    pub j: Vec<u32>,
    /// Entries that are real pairs (without the padding).
    pub real: usize,
}

/// The contact pass's work per candidate in dipole pairs, for the blocks' lead
/// ([`NeighborList::set_contact_lead`]): on the paper's start at 4 d, 506 candidates took
/// about 6.5 µs on one thread (their rows, forces, states and statistics), the pair loop
/// about 3.2 ns a pair. Measured in one process, pieces of 60 Verlet steps from the paper's
/// start at 4 d alternating four ways (6 × 40 pieces each, medians; AMD EPYC, 2 threads,
/// 2026-12-22): 82.2 µs a step with the contact pass after the loop, 79.5 beside it without a
/// lead, 77.7 with 4 pairs a candidate, 80.5 with 8. Since the pass also sums the candidates'
/// forces into the spheres with the drag (`system::contact_sums`, about 2.6 µs more), 2, 3,
/// 4, 5 and 6 pairs a candidate measured alike within this host's noise (pieces of 200 steps,
/// 30 each alternating, medians 66.3-67.3 µs a step; 2026-12-23); 4 is kept.
const CONTACT_LEAD_PAIRS: usize = 4;

/// Positions per chunk of a list build's rows ([`RowChunk`]): the grain of the parallel split.
const BUILD_CHUNK: usize = 64;

/// The rows of a chunk of positions in a list build: [dipole, contact] rows one after the
/// other, and each row's length.
#[derive(Default)]
struct RowChunk {
    rows: [Vec<u32>; 2],
    lens: [Vec<u32>; 2],
}

/// Row length multiple of the dipole list: the vector width of the list loop this CPU runs,
/// 8 with AVX-512, 4 otherwise (the AVX2 loop takes quads; the portable loop any length).
/// Padding to 8 on AVX2 left 11 % of the list's entries empty at a 4-diameter cutoff on the
/// paper's start, against 5 % with 4.
pub fn pad() -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        return 8;
    }
    4
}

/// Pad the row that starts at `from` in `j` with `r` (its own position) to a multiple of
/// [`pad`]`()` entries (`pad` given), as every dipole row is, listed or pruned.
pub(crate) fn pad_row(j: &mut Vec<u32>, from: usize, r: u32, pad: usize) {
    while !(j.len() - from).is_multiple_of(pad) {
        j.push(r);
    }
}

impl Csr {
    pub fn row(&self, i: usize) -> &[u32] {
        &self.j[self.start[i]..self.start[i + 1]]
    }
    /// Real pairs in the list.
    pub fn pairs(&self) -> usize {
        self.real
    }
}

/// One block's dipole rows pruned to r_c + [`NeighborList::prune_skin`] (dynamic pruning, the
/// inner list beside the outer one of GROMACS' scheme): the AVX2 list loop writes them on a
/// step that prunes, from the r² it computes for the forces anyway, and reads them instead of
/// the listed rows on the steps after, while no sphere has moved half the prune skin since
/// ([`NeighborList::prune_mode`]). Row r of the block (position `block.start + r`) is
/// `j[start[r]..start[r + 1]]`, padded with its own position to a multiple of [`pad`]`()` as
/// the list's rows are.
#[derive(Clone, Debug, Default)]
pub struct PrunedRows {
    pub start: Vec<u32>,
    pub j: Vec<u32>,
    /// Real pairs (without the padding).
    pub real: usize,
    /// The particle count of the loop that wrote them (every entry is below it).
    pub n: usize,
    /// The prune that wrote these rows (the stamp of [`PruneMode::Write`]); 0: none yet.
    pub stamp: u64,
}

/// A block's [`PrunedRows`] behind a lock, taken once a loop by the one task that runs the
/// block (the list is shared by the loop's threads).
#[derive(Debug, Default)]
#[repr(align(128))]
pub struct PrunedBlock(Mutex<PrunedRows>);

impl Clone for PrunedBlock {
    fn clone(&self) -> Self {
        PrunedBlock(Mutex::new(self.lock().clone()))
    }
}

impl PrunedBlock {
    pub fn lock(&self) -> MutexGuard<'_, PrunedRows> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// What a parallel list loop does with the pruned rows ([`NeighborList::prune_mode`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PruneMode {
    /// The listed rows only (no pruning: all pairs, full rows, periodic boxes, loops without
    /// the pruning write).
    Off,
    /// The pruned rows instead of the listed ones: they hold every pair inside r_c now.
    Read,
    /// The listed rows, and their pairs with r² < `reach2` = (r_c + `skin`)² written to the
    /// pruned rows, stamped.
    Write { reach2: f64, skin: f64, stamp: u64 },
}

/// The prune skin as a fraction of the list's skin ([`NeighborList::prune_skin`]).
pub const PRUNE_SKIN: f64 = 0.25;

/// Reads of a prune's rows that pay for the prune: a pruning loop costs ~15 % more than one
/// over the listed rows, a loop over the pruned rows ~12 % less (4 d, the paper's start).
/// When a prune's rows went stale after fewer reads (long steps: the implicit and adaptive
/// integrators move spheres by a good part of the prune skin each step), the loops read the
/// listed rows for the next [`PRUNE_REST`] calls, then prune again to see.
pub const PRUNE_MIN_READS: u32 = 2;

/// Loops over the listed rows after a prune that was read fewer than [`PRUNE_MIN_READS`] times.
pub const PRUNE_REST: u32 = 64;

/// Cells per reach on each axis: cells of side ≥ reach / SUB, a particle's candidates in the
/// cells within SUB of its own whose nearest points are within reach. With 2 the candidates
/// fill about 5³ cells of side reach / 2 instead of 3³ of side reach (42 % less volume), and the
/// finer cells order the particles (the pair loops' positions) more closely in space. At the
/// paper's 4-diameter cutoff the cells of the whole reach were 3 a side, so every cell was
/// around every other: a row's neighbours reached all over memory.
const SUB: usize = 2;

/// Cells of side ≥ `reach` / [`SUB`] over the box; particle indices sorted by cell.
struct Cells {
    n: [usize; 3],
    side: [f64; 3],
    reach: f64,
    /// Particles of cell c are `order[first[c]..first[c + 1]]`.
    first: Vec<usize>,
    order: Vec<u32>,
}

impl Cells {
    fn new(p: &Particles, sbox: &SimBox, reach: f64) -> Self {
        let mut n = [1usize; 3];
        let mut side = [0.0; 3];
        for k in 0..3 {
            let l = sbox.length(k);
            n[k] = ((SUB as f64 * l / reach).floor() as usize).clamp(1, 1 << 10);
            side[k] = l / n[k] as f64;
        }
        let cell_of = |i: usize| -> usize {
            let mut c = [0usize; 3];
            for k in 0..3 {
                let t = ((p.x[k][i] - sbox.lo[k]) / side[k]).floor();
                c[k] = (t.max(0.0) as usize).min(n[k] - 1);
            }
            (c[2] * n[1] + c[1]) * n[0] + c[0]
        };
        let ncell = n[0] * n[1] * n[2];
        let cells: Vec<usize> = (0..p.len()).map(cell_of).collect();
        let mut count = vec![0usize; ncell + 1];
        for &c in &cells {
            count[c + 1] += 1;
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let first = count.clone();
        let mut fill = count;
        let mut order = vec![0u32; p.len()];
        for (i, &c) in cells.iter().enumerate() {
            order[fill[c]] = i as u32;
            fill[c] += 1;
        }
        Cells { n, side, reach, first, order }
    }

    /// The positions of particle i's candidates: the cells within [`SUB`] cells of i's on every
    /// axis (wrapping on periodic axes) whose nearest point to i's cell is within the reach,
    /// each once, as ascending ranges of positions (neighbouring cells along x, consecutive
    /// in the order, make one range: a few long runs for the vector loops rather than many
    /// cells of two or three spheres). `cells` is scratch.
    fn around(&self, i: usize, p: &Particles, sbox: &SimBox, cells: &mut Vec<usize>, out: &mut Vec<std::ops::Range<usize>>) {
        self.around_cells(i, p, sbox, SUB, self.reach, cells);
        self.runs(cells, out);
    }

    /// The positions of the cells within one of particle i's on every axis (wrapping on
    /// periodic axes), as [`Self::around`] gives them: every particle within `reach` of i when
    /// the cells are at least that wide ([`Self::neighbours_cover`]).
    #[cfg(target_arch = "x86_64")]
    fn next_to(&self, i: usize, p: &Particles, sbox: &SimBox, cells: &mut Vec<usize>, out: &mut Vec<std::ops::Range<usize>>) {
        self.around_cells(i, p, sbox, 1, f64::INFINITY, cells);
        self.runs(cells, out);
    }

    /// Whether the cells next to a particle's ([`Self::next_to`]) hold every particle within
    /// `reach` of it: each cell is wider than `reach` on every axis (with a margin far above
    /// the round-off of placing a particle in its cell).
    #[cfg(target_arch = "x86_64")]
    fn neighbours_cover(&self, reach: f64) -> bool {
        self.side.iter().all(|&s| s >= reach * (1.0 + 1e-9))
    }

    /// Ascending cells as ascending ranges of positions, neighbours in the order merged.
    fn runs(&self, cells: &[usize], out: &mut Vec<std::ops::Range<usize>>) {
        out.clear();
        for &c in cells.iter() {
            let (a, b) = (self.first[c], self.first[c + 1]);
            match out.last_mut() {
                Some(r) if r.end == a => r.end = b,
                _ => out.push(a..b),
            }
        }
    }

    /// The cells within `sub` (at most [`SUB`]) of particle i's on every axis whose nearest
    /// point to i's cell is within `reach`, ascending: those of [`Self::around`] with [`SUB`]
    /// and the lists' reach.
    fn around_cells(&self, i: usize, p: &Particles, sbox: &SimBox, sub: usize, reach: f64, out: &mut Vec<usize>) {
        debug_assert!(sub <= SUB);
        out.clear();
        let mut c = [0isize; 3];
        for k in 0..3 {
            let t = ((p.x[k][i] - sbox.lo[k]) / self.side[k]).floor();
            c[k] = (t.max(0.0) as isize).min(self.n[k] as isize - 1);
        }
        const W: usize = 2 * SUB + 1;
        // Per axis: the cells at offsets −SUB..=SUB (each once) and the gap to each, m.
        let mut range = [[(0usize, 0.0f64); W]; 3];
        let mut len = [0usize; 3];
        for k in 0..3 {
            let nk = self.n[k] as isize;
            for d in -(sub as isize)..=sub as isize {
                let mut q = c[k] + d;
                if sbox.faces[k] == Faces::Periodic {
                    q = q.rem_euclid(nk);
                } else if q < 0 || q >= nk {
                    continue;
                }
                let gap = (d.unsigned_abs().saturating_sub(1)) as f64 * self.side[k];
                match range[k][..len[k]].iter_mut().find(|(c, _)| *c == q as usize) {
                    // A periodic axis of few cells meets a cell from both sides: the nearer gap.
                    Some(e) => e.1 = e.1.min(gap),
                    None => {
                        range[k][len[k]] = (q as usize, gap);
                        len[k] += 1;
                    }
                }
            }
        }
        let reach2 = reach * reach;
        for &(cz, gz) in &range[2][..len[2]] {
            for &(cy, gy) in &range[1][..len[1]] {
                for &(cx, gx) in &range[0][..len[0]] {
                    if gx * gx + gy * gy + gz * gz < reach2 {
                        out.push((cz * self.n[1] + cy) * self.n[0] + cx);
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The reaches of [`NeighborList::build`]'s vector path (a walled box whose dipole reach
/// covers the contact reach), squared where named so.
#[cfg(target_arch = "x86_64")]
struct RowReach {
    dipole2: f64,
    near_cut: f64,
    skin: f64,
    full: bool,
    /// The CPU has AVX-512F: sixteen candidates at a time, else four (AVX2).
    avx512: bool,
}

/// The vector row builders' checks of their arguments (the candidates and q inside the
/// arrays, indices that fit an i32), and room in both rows for every candidate and `extra`
/// more; returns the rows' lengths before.
#[cfg(target_arch = "x86_64")]
fn room(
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
    /// The rows of position q (particle i = order[q]) from the candidates `cand` (consecutive
    /// positions), appended to `rows` = [dipole, contact] as the scalar loops of
    /// [`NeighborList::build`] would: dipole, positions u > q within the dipole reach (any
    /// u ≠ q, with full rows); contact, particles j > i within
    /// max(Rᵢ + Rⱼ, r_in) + skin. The same r² expression as the scalar path, so the same rows;
    /// sixteen candidates at a time, kept lanes compressed into place.
    #[target_feature(enable = "avx512f")]
    fn append_avx512(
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
    fn append_avx2<const DIP: bool, const CON: bool>(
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

/// The Verlet lists of a system and the positions they were built at.
#[derive(Clone, Debug)]
pub struct NeighborList {
    /// Dipole cutoff r_c, m (`None`: all pairs, no list).
    pub cutoff: Option<f64>,
    pub skin: f64,
    /// Whether the dipole rows are full (every other position within reach) rather than half
    /// (later positions only); set from N by [`super::kernels::full_for`].
    pub full: bool,
    /// List of pairs within r_c + skin, rows and entries in position space ([`Self::visit`]):
    /// half (position u > q) or full.
    pub dipole: Csr,
    /// Half rows: the rows split into blocks of about equal pair counts (for the blocked pair
    /// loops), the even ones lighter by the contact pass's work once it runs beside them
    /// ([`Self::set_contact_lead`]).
    /// Empty with full rows.
    pub blocks: Vec<std::ops::Range<usize>>,
    /// Whether the dipole loop runs the contact pass beside its blocks (set with
    /// [`Self::set_contact_lead`]).
    contact_lead: bool,
    /// The particle at each position of the dipole rows: by cell at the last build, so a row's
    /// neighbours are near it in memory as well as in space (particle order for all pairs).
    pub visit: Vec<u32>,
    /// A split of the dipole loop (multiple time stepping, [`super::system::FarField`]): the
    /// near radius r_in, m. Its near pairs are taken from the contact candidates.
    pub near_cut: Option<f64>,
    /// Half list (i < j) of pairs within Rᵢ + Rⱼ + skin, or within r_in + skin where that is
    /// farther (a split loop's near radius): the contact candidates.
    pub contact: Vec<(u32, u32)>,
    /// Sphere–wall candidates (sphere, face 2k + side, side 0 the low wall of axis k), in that
    /// order: spheres whose centre is within R + 1.5·skin of a wall at the build, so every
    /// sphere within R + skin of a wall before the next build is in the list.
    pub walls: Vec<(u32, u8)>,
    /// Positions at the last build.
    built_at: [Vec<f64>; 3],
    pub builds: usize,
    /// The skin of the pruned rows ([`PrunedRows`]), m: [`PRUNE_SKIN`] of `skin`. Their pairs
    /// are those of the list within r_c + prune_skin when they were written, so they hold every
    /// pair inside r_c while no sphere has moved prune_skin/2 since.
    pub prune_skin: f64,
    /// One per block of the dipole rows.
    pruned: Vec<PrunedBlock>,
    /// Positions when the pruned rows were written, and the prune skin they were written with
    /// (the one their reads are held to, should `prune_skin` change since).
    pruned_at: [Vec<f64>; 3],
    pruned_skin: f64,
    /// The stamp of the last prune, and whether its rows are whole and of this build.
    prunes: u64,
    pruned_valid: bool,
    /// The real pairs of the pruned rows (their blocks' sum, taken at the write).
    pruned_pairs: usize,
    /// Loops that read the last prune's rows, and loops left to run without pruning.
    pruned_reads: u32,
    prune_rest: u32,
}

/// Whether some sphere of `p` is more than √half2 from `at` (walled boxes: no images).
fn moved_beyond(p: &Particles, at: &[Vec<f64>; 3], half2: f64) -> bool {
    // A straight loop over the arrays that the compiler vectorises (an OR of the comparisons:
    // no early exit, and no maximum, which has no vector form in AVX2).
    let n = p.len();
    let ([x, y, z], [bx, by, bz]) = (&p.x, at);
    let (x, y, z, bx, by, bz) = (&x[..n], &y[..n], &z[..n], &bx[..n], &by[..n], &bz[..n]);
    (0..n).fold(false, |far, i| {
        let (dx, dy, dz) = (x[i] - bx[i], y[i] - by[i], z[i] - bz[i]);
        far | (dx * dx + dy * dy + dz * dz > half2)
    })
}

impl NeighborList {
    /// Build the lists for `p` in `sbox` (`near_cut`: a split loop's near radius, which the
    /// contact candidates then cover).
    pub fn new(p: &Particles, sbox: &SimBox, cutoff: Option<f64>, skin: f64, near_cut: Option<f64>) -> Self {
        let mut list = NeighborList {
            cutoff,
            skin,
            full: super::kernels::full_for(p.len()),
            dipole: Csr::default(),
            blocks: Vec::new(),
            contact_lead: false,
            visit: Vec::new(),
            near_cut,
            contact: Vec::new(),
            walls: Vec::new(),
            built_at: [Vec::new(), Vec::new(), Vec::new()],
            builds: 0,
            prune_skin: PRUNE_SKIN * skin,
            pruned: Vec::new(),
            pruned_at: [Vec::new(), Vec::new(), Vec::new()],
            pruned_skin: 0.0,
            prunes: 0,
            pruned_valid: false,
            pruned_pairs: 0,
            pruned_reads: 0,
            prune_rest: 0,
        };
        list.build(p, sbox);
        list
    }

    /// The sphere that would be farthest from where the list was built after moving by `u`,
    /// and that distance, m: the list holds every pair inside r_c and every contact while it is
    /// at most skin/2.
    pub fn reach_after(&self, p: &Particles, sbox: &SimBox, u: &[[f64; 3]]) -> (usize, f64) {
        let mut worst = (0, 0.0f64);
        for (i, ui) in u.iter().enumerate() {
            let mut d2 = 0.0;
            for k in 0..3 {
                let d = sbox.wrap_delta(k, p.x[k][i] + ui[k] - self.built_at[k][i]);
                d2 += d * d;
            }
            if d2 > worst.1 {
                worst = (i, d2);
            }
        }
        (worst.0, worst.1.sqrt())
    }

    /// Whether some particle moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, p: &Particles, sbox: &SimBox) -> bool {
        let half2 = 0.25 * self.skin * self.skin;
        if sbox.faces.contains(&Faces::Periodic) {
            return (0..p.len()).any(|i| {
                let mut d2 = 0.0;
                for k in 0..3 {
                    let d = sbox.wrap_delta(k, p.x[k][i] - self.built_at[k][i]);
                    d2 += d * d;
                }
                d2 > half2
            });
        }
        moved_beyond(p, &self.built_at, half2)
    }

    /// What the next parallel list loop at positions `p` does with the pruned rows: reads them
    /// while they are of this build and no sphere has moved more than prune_skin/2 since they
    /// were written, else writes them anew, unless the last prune was read fewer than
    /// [`PRUNE_MIN_READS`] times (then no pruning for [`PRUNE_REST`] loops). Off without a
    /// cutoff, with full rows or a periodic box. The caller runs a loop that writes them
    /// ([`super::kernels::parallel_list_prunes`]) and then calls [`Self::after_loop`]. The
    /// choice depends on the positions alone, never on timings, so runs repeat bit for bit.
    pub fn prune_mode(&self, p: &Particles, sbox: &SimBox) -> PruneMode {
        let Some(rc) = self.cutoff else { return PruneMode::Off };
        if self.full || self.prune_skin <= 0.0 || sbox.faces.contains(&Faces::Periodic) || self.prune_rest > 0 {
            return PruneMode::Off;
        }
        if self.pruned_valid {
            let half2 = 0.25 * self.pruned_skin * self.pruned_skin;
            if !moved_beyond(p, &self.pruned_at, half2) {
                return PruneMode::Read;
            }
            if self.pruned_reads < PRUNE_MIN_READS {
                // `after_loop` starts the rest.
                return PruneMode::Off;
            }
        }
        let reach = rc + self.prune_skin;
        PruneMode::Write { reach2: reach * reach, skin: self.prune_skin, stamp: self.prunes + 1 }
    }

    /// After a loop run with `mode` at positions `p`: a write that reached every block makes
    /// the rows read from now on; reads are counted; a loop left off because the last prune
    /// did not pay starts the rest.
    pub fn after_loop(&mut self, p: &Particles, mode: PruneMode) {
        match mode {
            PruneMode::Write { skin, stamp, .. } => {
                self.prunes = stamp;
                (self.pruned_valid, self.pruned_pairs) = (true, 0);
                for b in &self.pruned {
                    let rows = b.lock();
                    self.pruned_valid &= rows.stamp == stamp;
                    self.pruned_pairs += rows.real;
                }
                self.pruned_reads = 0;
                if self.pruned_valid {
                    self.pruned_at.clone_from(&p.x);
                    self.pruned_skin = skin;
                }
            }
            PruneMode::Read => self.pruned_reads += 1,
            PruneMode::Off if self.prune_rest > 0 => self.prune_rest -= 1,
            PruneMode::Off if self.pruned_valid => {
                (self.prune_rest, self.pruned_valid) = (PRUNE_REST, false);
            }
            PruneMode::Off => {}
        }
    }

    /// Prunes made so far (each wrote the pruned rows anew).
    pub fn prunes(&self) -> u64 {
        self.prunes
    }

    /// The real pairs a loop with `mode` visits (each once): the pruned rows' with `Read`.
    pub fn pairs_visited(&self, n: usize, mode: PruneMode) -> usize {
        match mode {
            PruneMode::Read => self.pruned_pairs,
            _ => self.dipole_pairs(n),
        }
    }

    /// The rows the dipole pair loops visit for `n` particles: the list, or all pairs.
    pub fn rows(&self, n: usize) -> super::kernels::Rows<'_> {
        if self.cutoff.is_some() { super::kernels::Rows::List(&self.dipole) } else { super::kernels::Rows::All(n) }
    }

    /// The pairs those rows hold (each once, padding left out; full rows evaluate each twice).
    pub fn dipole_pairs(&self, n: usize) -> usize {
        match self.cutoff {
            Some(_) if self.full => self.dipole.pairs() / 2,
            Some(_) => self.dipole.pairs(),
            None => n * n.saturating_sub(1) / 2,
        }
    }

    /// Run a dipole pair loop over these rows into `out` (one entry per particle): `work`
    /// computes one part into its buffer ([`super::kernels::Part`]), in position space: its
    /// inputs in visiting order ([`NeighborList::to_positions`]). Half rows go through
    /// [`super::kernels::blocked_sum`], full rows through [`super::kernels::gathered`]; both give
    /// the same result whatever the number of threads.
    pub fn pair_loop(
        &self,
        bufs: &mut super::kernels::BlockBufs,
        out: &mut [[f64; 3]],
        work: impl Fn(&super::kernels::Part, &mut [super::kernels::Acc]) + Sync,
    ) {
        self.pair_loop_pruned(bufs, out, PruneMode::Off, work, None);
    }

    /// [`Self::pair_loop`] whose parts carry `mode` for the pruned rows of their blocks
    /// ([`Self::prune_mode`]), and with `extra` run once beside the blocks (after them with
    /// full rows), as [`super::kernels::blocked_sum`] runs it.
    pub fn pair_loop_pruned(
        &self,
        bufs: &mut super::kernels::BlockBufs,
        out: &mut [[f64; 3]],
        mode: PruneMode,
        work: impl Fn(&super::kernels::Part, &mut [super::kernels::Acc]) + Sync,
        extra: Option<&(dyn Fn() + Sync)>,
    ) {
        use super::kernels::{self, Part, Prune};
        let n = out.len();
        let (rows, pairs) = (self.rows(n), self.dipole_pairs(n));
        if self.full {
            let prune = Prune::Off;
            kernels::gathered(&self.visit, bufs, out, pairs, |range, buf| work(&Part { rows, range, full: true, prune }, buf));
            extra.into_iter().for_each(|x| x());
        } else {
            let (blocks, visit) = (&self.blocks, &self.visit);
            let prune = |b: usize| match mode {
                PruneMode::Off => Prune::Off,
                PruneMode::Read => Prune::Read(&self.pruned[b]),
                PruneMode::Write { reach2, stamp, .. } => Prune::Write(&self.pruned[b], reach2, stamp),
            };
            let work =
                |b: usize, range, buf: &mut [super::kernels::Acc]| work(&Part { rows, range, full: false, prune: prune(b) }, buf);
            kernels::blocked_sum(blocks, visit, bufs, out, pairs, work, extra);
        }
    }

    /// The particle of row (or position) `r` of the dipole list.
    pub fn particle(&self, r: usize) -> usize {
        self.visit[r] as usize
    }

    /// `src` (one value per particle) in the visiting order of the dipole rows, into `dst`: the
    /// input arrays of a pair loop.
    pub fn to_positions(&self, src: &[f64], dst: &mut Vec<f64>) {
        dst.clear();
        dst.extend(self.visit.iter().map(|&i| src[i as usize]));
    }

    /// The blocks of the half rows for `n` particles ([`Self::blocks`]).
    fn make_blocks(&self, n: usize) -> Vec<std::ops::Range<usize>> {
        let lead = if self.contact_lead { CONTACT_LEAD_PAIRS * self.contact.len() } else { 0 };
        match self.cutoff {
            _ if self.full => Vec::new(),
            Some(_) => super::kernels::blocks_with_lead(n, |i| self.dipole.start[i + 1] - self.dipole.start[i], lead),
            None => super::kernels::blocks_with_lead(n, |i| n - i - 1, lead),
        }
    }

    /// Whether the dipole pair loop runs the contact pass beside its blocks, so the blocks of
    /// the calling thread leave room for it: the blocks are made anew (and the pruned rows,
    /// which are the blocks', are written anew at the next loop).
    pub fn set_contact_lead(&mut self, on: bool) {
        if on != self.contact_lead {
            self.contact_lead = on;
            self.blocks = self.make_blocks(self.visit.len());
            self.pruned.resize_with(self.blocks.len(), PrunedBlock::default);
            self.pruned_valid = false;
        }
    }

    /// Build the lists again at the present positions.
    pub fn build(&mut self, p: &Particles, sbox: &SimBox) {
        self.build_with(p, sbox, true);
    }

    /// [`Self::build`], with `vector` false keeping to the scalar loops (the tests hold the
    /// two paths to the same lists).
    fn build_with(&mut self, p: &Particles, sbox: &SimBox, vector: bool) {
        let n = p.len();
        let rmax = p.max_radius();
        // With a split loop the contact candidates also carry the near dipole pairs
        // (`System::contact_forces`): every pair within max(Rᵢ + Rⱼ, r_in) + skin.
        let near_cut = self.near_cut.unwrap_or(0.0);
        let contact_reach = (2.0 * rmax).max(near_cut) + self.skin;
        let dipole_reach = self.cutoff.map(|rc| rc + self.skin);
        let reach = dipole_reach.unwrap_or(0.0).max(contact_reach);
        let full = self.full;
        // All pairs: one cell unless a cutoff makes cells worth it.
        let cells = Cells::new(p, sbox, if dipole_reach.is_some() { reach } else { f64::INFINITY });
        // Coordinates in cell order: the candidates of a cell are then contiguous in memory.
        let order = &cells.order;
        let sx: [Vec<f64>; 3] = std::array::from_fn(|k| order.iter().map(|&i| p.x[k][i as usize]).collect());
        let sr: Vec<f64> = order.iter().map(|&i| p.radius[i as usize]).collect();
        let d2 = |q: usize, u: usize| -> f64 {
            let mut s = 0.0;
            for k in 0..3 {
                let d = sbox.wrap_delta(k, sx[k][q] - sx[k][u]);
                s += d * d;
            }
            s
        };
        let periodic = sbox.faces.contains(&Faces::Periodic);
        let from_rows = dipole_reach.is_some_and(|d| d >= contact_reach);
        // The scalar loops take the contacts (particles j > i) from full dipole rows only: half
        // rows hold the later *positions*.
        let scalar_from_rows = from_rows && full;
        // Both rows from each cell in one pass, sixteen candidates at a time where the vector
        // unit has AVX-512 (four with AVX2) and the box has walls.
        #[cfg(target_arch = "x86_64")]
        let wide = (vector && from_rows && !periodic && std::is_x86_feature_detected!("avx2")).then(|| RowReach {
            dipole2: dipole_reach.map_or(0.0, |r| r * r),
            near_cut,
            skin: self.skin,
            full,
            avx512: std::is_x86_feature_detected!("avx512f"),
        });
        #[cfg(target_arch = "x86_64")]
        let has_wide = wide.is_some();
        // Half rows whose contact candidates all lie in the cells next to their sphere's: the
        // vector path then takes the two rows in two passes over fewer candidates.
        #[cfg(target_arch = "x86_64")]
        let split_rows = !full && cells.neighbours_cover(contact_reach);
        #[cfg(not(target_arch = "x86_64"))]
        let has_wide = {
            let _ = vector;
            false
        };
        // Per position q (particle order[q]): its dipole row (particles, or positions for full
        // rows, which live in position space: neighbours near in memory as well as in space)
        // and its contact candidates j > i, left in `scratch`.
        let row = |q: usize,
                   around: &mut Vec<std::ops::Range<usize>>,
                   near_cells: &mut Vec<usize>,
                   r2s: &mut Vec<f64>,
                   scratch: &mut [Vec<u32>; 2],
                   next: &mut Vec<std::ops::Range<usize>>,
                   made_for: &mut [usize; 2]| {
            let i = order[q] as usize;
            // The candidate cells depend on i's cell alone, and the positions run
            // through a cell's spheres in turn: made once per cell (`made_for`, the
            // cell whose runs `around` and `next` hold; each chunk its own).
            let cell = cells.first.partition_point(|&f| f <= q) - 1;
            if made_for[0] != cell {
                cells.around(i, p, sbox, near_cells, around);
                made_for[0] = cell;
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = (&next, made_for[1]);
            // The rows grow in the chunk's scratch rows (which keep their room from one
            // row to the next), then go to the end of the chunk's arrays.
            let [dip, con] = scratch;
            dip.clear();
            con.clear();
            #[cfg(target_arch = "x86_64")]
            if let Some(w) = wide.as_ref().filter(|w| split_rows && !w.avx512) {
                // Half rows: the dipole row from the positions after q alone, the
                // contacts from the cells next to i's (which hold every candidate
                // within the contact reach); each in ascending positions as below, so
                // the same rows.
                for cand in around.iter() {
                    let later = cand.start.max(q + 1)..cand.end;
                    if !later.is_empty() {
                        // SAFETY: the CPU has AVX2 (`wide` is only set then).
                        unsafe { w.append_avx2::<true, false>([&mut *dip, &mut *con], q, later, &sx, &sr, order) };
                    }
                }
                if made_for[1] != cell {
                    cells.next_to(i, p, sbox, near_cells, next);
                    made_for[1] = cell;
                }
                for cand in next.iter().cloned() {
                    // SAFETY: as above.
                    unsafe { w.append_avx2::<false, true>([&mut *dip, &mut *con], q, cand, &sx, &sr, order) };
                }
                con.sort_unstable();
                return;
            }
            for cand in around.iter().cloned() {
                #[cfg(target_arch = "x86_64")]
                if let Some(w) = &wide {
                    if w.avx512 {
                        // SAFETY: the CPU has AVX-512F (`avx512` is only set then).
                        unsafe { w.append_avx512([&mut *dip, &mut *con], q, cand, &sx, &sr, order) };
                    } else {
                        // SAFETY: the CPU has AVX2 (`wide` is only set then).
                        unsafe { w.append_avx2::<true, true>([&mut *dip, &mut *con], q, cand, &sx, &sr, order) };
                    }
                    continue;
                }
                // Distances first (a straight loop over contiguous coordinates), then
                // the rows appended without branches: `keep` advances the length.
                r2s.clear();
                if periodic {
                    r2s.extend(cand.clone().map(|u| d2(q, u)));
                } else {
                    let (a, b, c) = (sx[0][q], sx[1][q], sx[2][q]);
                    let (xs, ys, zs) = (&sx[0][cand.clone()], &sx[1][cand.clone()], &sx[2][cand.clone()]);
                    r2s.extend(xs.iter().zip(ys).zip(zs).map(|((x, y), z)| {
                        let (dx, dy, dz) = (a - x, b - y, c - z);
                        dx * dx + dy * dy + dz * dz
                    }));
                }
                // Dipole rows hold positions u (half rows: u > q).
                if let Some(reach) = dipole_reach {
                    let reach2 = reach * reach;
                    let mut len = dip.len();
                    dip.resize(len + cand.len(), 0);
                    for (u, &r2) in cand.clone().zip(r2s.iter()) {
                        dip[len] = u as u32;
                        len += ((r2 < reach2) & (u != q) & (full | (u > q))) as usize;
                    }
                    dip.truncate(len);
                }
                if scalar_from_rows {
                    continue;
                }
                for (u, &r2) in cand.zip(r2s.iter()) {
                    let j = order[u] as usize;
                    let touch = (sr[q] + sr[u]).max(near_cut) + self.skin;
                    if j > i && r2 < touch * touch {
                        con.push(j as u32);
                    }
                }
            }
            // Contact candidates lie inside the dipole reach: take them from a full row
            // (about a tenth of the candidates at the paper's density and 6 diameters).
            if scalar_from_rows && !has_wide {
                for &u in dip.iter() {
                    let (u, r2) = (u as usize, d2(q, u as usize));
                    let j = order[u] as usize;
                    let touch = (sr[q] + sr[u]).max(near_cut) + self.skin;
                    if j > i && r2 < touch * touch {
                        con.push(j as u32);
                    }
                }
            }
            // A row lists its neighbours in cell order (the cells of `around` ascending,
            // each by position): already sorted by position.
            con.sort_unstable();
        };
        // The rows go in chunks of BUILD_CHUNK positions, each chunk's rows one after the other
        // in two flat arrays with their lengths (a few allocations a chunk, not two a row),
        // over the pair loops' team (awake from the last loop; rayon's threads sleep between
        // builds): in a run of the paper's scene at 4 d the rows of a build took 952 µs so
        // against 1171 µs with rayon (137 and 139 builds, pieces alternating in one process,
        // 2026-12-22), 1.2 µs a step.
        let mut chunks: Vec<RowChunk> = (0..n.div_ceil(BUILD_CHUNK)).map(|_| RowChunk::default()).collect();
        let body = |c: usize, out: &mut RowChunk| {
            let (mut around, mut near_cells, mut r2s, mut next) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let (mut scratch, mut made_for) = ([Vec::new(), Vec::new()], [usize::MAX; 2]);
            for q in c * BUILD_CHUNK..((c + 1) * BUILD_CHUNK).min(n) {
                row(q, &mut around, &mut near_cells, &mut r2s, &mut scratch, &mut next, &mut made_for);
                for (k, r) in scratch.iter().enumerate() {
                    out.rows[k].extend_from_slice(r);
                    out.lens[k].push(r.len() as u32);
                }
            }
        };
        super::team::for_each_mut(&mut chunks, body);
        let mut pos_of = vec![0u32; n];
        for (q, &i) in order.iter().enumerate() {
            pos_of[i as usize] = q as u32;
        }
        // Rows and entries by position, half or full.
        self.dipole = {
            let mut start = Vec::with_capacity(n + 1);
            start.push(0);
            let mut j = Vec::new();
            let mut real = 0;
            let pad = pad();
            let mut r = 0;
            for chunk in &chunks {
                let mut at = 0;
                for &len in &chunk.lens[0] {
                    let row = &chunk.rows[0][at..at + len as usize];
                    at += len as usize;
                    real += row.len();
                    j.extend_from_slice(row);
                    pad_row(&mut j, start[r], r as u32, pad);
                    start.push(j.len());
                    r += 1;
                }
            }
            Csr { start, j, real }
        };
        // The contact rows by position: where each starts in its chunk's array.
        let mut con_at: Vec<(u32, u32, u32)> = Vec::with_capacity(n);
        for (c, chunk) in chunks.iter().enumerate() {
            let mut at = 0;
            for &len in &chunk.lens[1] {
                con_at.push((c as u32, at, len));
                at += len;
            }
        }
        self.contact.clear();
        for i in 0..n {
            let (c, at, len) = con_at[pos_of[i] as usize];
            let con = &chunks[c as usize].rows[1][at as usize..(at + len) as usize];
            self.contact.extend(con.iter().map(|&c| (i as u32, c)));
        }
        self.blocks = self.make_blocks(n);
        self.visit = cells.order.clone();
        self.walls.clear();
        let near = 1.5 * self.skin;
        for i in 0..n {
            for k in 0..3 {
                if sbox.faces[k] != Faces::Walls {
                    continue;
                }
                let (lo, hi) = (p.x[k][i] - sbox.lo[k], sbox.hi[k] - p.x[k][i]);
                for (side, d) in [lo, hi].into_iter().enumerate() {
                    if d < p.radius[i] + near {
                        self.walls.push((i as u32, (2 * k + side) as u8));
                    }
                }
            }
        }
        self.built_at = p.x.clone();
        self.builds += 1;
        self.pruned.resize_with(self.blocks.len(), PrunedBlock::default);
        self.pruned_valid = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::particles::Particles;

    /// A walled 40 µm box of `n` spheres of radii 2–3 µm at pseudo-random places (overlaps
    /// allowed: the lists only see centres).
    fn spheres(n: usize, seed: u64) -> (Particles, SimBox) {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let l = 40e-6;
        let pos: Vec<[f64; 3]> = (0..n).map(|_| [next() * l, next() * l, next() * l]).collect();
        let radii: Vec<f64> = (0..n).map(|_| 2e-6 + 1e-6 * next()).collect();
        let sbox = SimBox::walled_cube(l);
        (Particles::new(&pos, &radii, 7800.0), sbox)
    }

    fn lists(p: &Particles, sbox: &SimBox, cutoff: f64, near: Option<f64>, full: bool, vector: bool) -> NeighborList {
        let mut l = NeighborList::new(p, sbox, Some(cutoff), 0.5e-6, near);
        l.full = full;
        l.build_with(p, sbox, vector);
        l
    }

    /// The rows (by position, listing positions) as sorted particle pairs (i, j), i < j for
    /// half lists (which hold each pair once, either way round).
    fn pairs(l: &NeighborList, c: &Csr, n: usize) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for r in 0..n {
            let i = l.particle(r);
            for &e in c.row(r) {
                let j = l.particle(e as usize);
                if j != i {
                    out.push(if l.full { (i, j) } else { (i.min(j), i.max(j)) });
                }
            }
            // Half rows reach later positions only, which the blocked sums rely on.
            assert!(l.full || c.row(r).iter().all(|&e| e as usize >= r), "row {r}");
        }
        out.sort_unstable();
        out
    }

    /// The vector path (AVX-512 where the CPU has it) and the scalar loops build the same
    /// lists, entry for entry, half and full, with and without a split loop's near radius; and
    /// the dipole and contact lists hold exactly the pairs within their reach (checked
    /// against every pair).
    #[test]
    fn the_lists_hold_every_pair_within_reach_on_both_paths() {
        let (p, walled) = spheres(700, 7);
        let n = p.len();
        let skin = 0.5e-6;
        // Periodic on x and z: the scalar loops, minimum images; at 18 µm four cells a side, so
        // the cells two away on either side are one cell.
        let mut periodic = walled;
        periodic.faces = [Faces::Periodic, Faces::Walls, Faces::Periodic];
        // 9 µm: eight cells a side, contacts taken from the dipole rows; 4 µm: the contact
        // reach beyond the dipole reach (the scalar loops alone).
        // 14 and 16 µm: cells wider than the contact reach, so the vector path takes the two
        // half rows in their own passes.
        let cases = [
            (&walled, 9e-6, None),
            (&walled, 9e-6, Some(7e-6)),
            (&walled, 14e-6, None),
            (&walled, 16e-6, Some(7e-6)),
            (&walled, 4e-6, None),
            (&periodic, 9e-6, None),
            (&periodic, 18e-6, None),
        ];
        for (sbox, cutoff, near) in cases {
            for full in [false, true] {
                let a = lists(&p, sbox, cutoff, near, full, true);
                let b = lists(&p, sbox, cutoff, near, full, false);
                assert_eq!((&a.dipole.start, &a.dipole.j, a.dipole.real), (&b.dipole.start, &b.dipole.j, b.dipole.real));
                assert_eq!((&a.contact, &a.walls, &a.blocks, &a.visit), (&b.contact, &b.walls, &b.blocks, &b.visit));
                let within = |r: f64, i: usize, j: usize| {
                    let d2: f64 = (0..3).map(|k| sbox.wrap_delta(k, p.x[k][i] - p.x[k][j]).powi(2)).sum();
                    d2 < r * r
                };
                let expect = |reach: &dyn Fn(usize, usize) -> f64| {
                    let mut v = Vec::new();
                    for i in 0..n {
                        for j in 0..n {
                            if j != i && (full || j > i) && within(reach(i, j), i, j) {
                                v.push((i, j));
                            }
                        }
                    }
                    v
                };
                assert_eq!(pairs(&a, &a.dipole, n), expect(&|_, _| cutoff + skin), "dipole rows, near {near:?}, full {full}");
                let touch = |i: usize, j: usize| (p.radius[i] + p.radius[j]).max(near.unwrap_or(0.0)) + skin;
                let contacts: Vec<(usize, usize)> = expect(&touch).into_iter().filter(|&(i, j)| j > i).collect();
                let listed: Vec<(usize, usize)> = a.contact.iter().map(|&(i, j)| (i as usize, j as usize)).collect();
                assert_eq!(listed, contacts, "contact candidates, near {near:?}, full {full}");
                // Every row is padded to the vector width.
                assert!((0..n).all(|r| a.dipole.row(r).len().is_multiple_of(pad())));
            }
        }
    }

    /// The paper's start at 4 diameters, 400 spheres (its density): the pruned rows, written by
    /// a loop that prunes, hold exactly the listed pairs within r_c + prune skin at the
    /// positions of that loop (the kernel's r² expression, so the same bits decide), in list
    /// order and padded as the list; on the steps after, the loops read them while no sphere
    /// has moved half the prune skin, and their forces are the listed rows' to round-off.
    #[test]
    fn pruned_rows_hold_the_pairs_within_the_prune_reach() {
        use crate::dem::integrate::{Integrator, VelocityVerlet};
        use crate::dem::system::ForceTerms;
        if !crate::dem::kernels::parallel_list_prunes([0.0; 3]) {
            // No loop here writes pruned rows: nothing to hold (the mode stays off).
            return;
        }
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let sc = crate::dem::bench::with_cutoff(&crate::dem::scene::Scene::read(path).unwrap(), Some(4.0));
        let sc = crate::dem::bench::scaled(&sc, 400);
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        let terms = ForceTerms { drag: true, contact_damping: true };
        let n = sys.p.len();
        let rc = sys.list.cutoff.unwrap();
        assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }), "a new list prunes first");
        sys.compute_forces(terms).unwrap();
        assert_eq!((sys.list.prunes(), sys.list.pruned_valid), (1, true));
        assert_eq!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
        let reach2 = (rc + sys.list.prune_skin).powi(2);
        let l = &sys.list;
        let at = |q: usize, k: usize| sys.p.x[k][l.visit[q] as usize];
        let mut real = 0;
        for (block, rows) in l.blocks.iter().zip(&l.pruned) {
            let rows = rows.lock();
            assert_eq!(rows.start.len(), block.len() + 1);
            let mut block_real = 0;
            for (r, q) in block.clone().enumerate() {
                let d2 = |u: usize| {
                    let (dx, dy, dz) = (at(q, 0) - at(u, 0), at(q, 1) - at(u, 1), at(q, 2) - at(u, 2));
                    dz.mul_add(dz, dy.mul_add(dy, dx * dx))
                };
                let expect: Vec<u32> =
                    l.dipole.row(q).iter().copied().filter(|&u| u as usize != q && d2(u as usize) < reach2).collect();
                let got = &rows.j[rows.start[r] as usize..rows.start[r + 1] as usize];
                assert!(got.len().is_multiple_of(pad()), "row {q} padded");
                assert_eq!(&got[..expect.len()], &expect[..], "row {q}");
                assert!(got[expect.len()..].iter().all(|&u| u as usize == q), "row {q} padded with itself");
                block_real += expect.len();
            }
            assert_eq!(rows.real, block_real);
            real += block_real;
        }
        assert_eq!(l.pairs_visited(n, PruneMode::Read), real);
        assert!(real < l.dipole_pairs(n), "the prune skin leaves out some listed pairs");
        // Steps while the pruned rows hold: forces against the listed rows at the same state.
        let f_touch = crate::dem::bench::touching_force(&sys);
        let row_max = (0..n).map(|q| sys.list.dipole.row(q).len()).max().unwrap();
        let mut reads = 0;
        for _ in 0..200 {
            VelocityVerlet.step(&mut sys, sc.dt).unwrap();
            let before = (sys.list.builds, sys.list.prunes());
            if sys.list.prune_mode(&sys.p, &sys.sbox) != PruneMode::Read {
                continue;
            }
            let mut listed = sys.clone();
            listed.list.prune_skin = 0.0;
            let mut pruned = sys.clone();
            pruned.compute_forces(terms).unwrap();
            listed.compute_forces(terms).unwrap();
            assert_eq!((pruned.list.builds, pruned.list.prunes()), before, "read, not written");
            // The two sums hold the same pairs, in another order and lanes: each of a
            // sphere's at most 2·row_max terms (|F| ≤ the touching force) rounded in both.
            let tol = 4.0 * f64::EPSILON * (2 * row_max) as f64 * f_touch;
            for (a, b) in pruned.f.iter().zip(&listed.f) {
                for k in 0..3 {
                    assert!((a[k] - b[k]).abs() <= tol, "{a:?} against {b:?} (tolerance {tol:e} N)");
                }
            }
            reads += 1;
        }
        assert!(reads > 100 && sys.list.prunes() > 2, "{reads} steps read pruned rows, {} prunes", sys.list.prunes());
        // A move of more than half the prune skin (less than half the skin) prunes again, after
        // a prune read PRUNE_MIN_READS times; a rebuild too.
        sys.rebuild_lists();
        for _ in 0..=PRUNE_MIN_READS {
            sys.compute_forces(terms).unwrap();
        }
        sys.p.x[0][0] += 0.6 * sys.list.prune_skin;
        assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }));
        sys.compute_forces(terms).unwrap();
        assert_eq!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
        // Reads are held to the skin the rows were written with, not to a wider one set since.
        let skin = sys.list.prune_skin;
        sys.list.prune_skin = 2.0 * skin;
        sys.p.x[1][0] += 0.6 * skin;
        assert_ne!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
        sys.list.prune_skin = skin;
        sys.rebuild_lists();
        assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }));
        // No pruning with full rows, all pairs or a periodic box.
        let mut full = sys.clone();
        full.list.full = true;
        full.rebuild_lists();
        assert_eq!(full.list.prune_mode(&full.p, &full.sbox), PruneMode::Off);
        let mut periodic = sys.sbox;
        periodic.faces[0] = Faces::Periodic;
        assert_eq!(sys.list.prune_mode(&sys.p, &periodic), PruneMode::Off);
        let all = crate::dem::run::build(&crate::dem::bench::with_cutoff(&sc, None), None).unwrap();
        assert_eq!(all.list.prune_mode(&all.p, &all.sbox), PruneMode::Off);
        // Moves of 0.6 prune skins between loops (long steps): a prune goes stale unread, so the
        // loops rest from pruning for PRUNE_REST calls, then prune again.
        let mut modes = Vec::new();
        for c in 0..2 * PRUNE_REST as usize + 6 {
            sys.p.x[0][0] += if c % 2 == 0 { 0.6 } else { -0.6 } * sys.list.prune_skin;
            modes.push(sys.list.prune_mode(&sys.p, &sys.sbox));
            sys.compute_forces(terms).unwrap();
        }
        let writes: Vec<usize> = (0..modes.len()).filter(|&c| matches!(modes[c], PruneMode::Write { .. })).collect();
        let rest = PRUNE_REST as usize;
        assert_eq!(writes, [0, rest + 2, 2 * rest + 4], "prunes at {writes:?}");
        assert!(modes.iter().all(|m| *m != PruneMode::Read), "nothing left to read");
    }
}
