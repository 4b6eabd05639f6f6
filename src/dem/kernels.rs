//! The dipole pair loops, written for the vector units.
//!
//! Each pair is evaluated once (half list, j > i): its force is added to i and subtracted
//! from j, so Newton's third law holds exactly. The pairs are split into a fixed number of
//! blocks ([`half_blocks`]: from the machine's cores, never from the thread count); each block
//! adds into its own buffer in list order, and the buffers are summed in block order. The
//! result is therefore the same bit for bit whatever the number of threads.
//!
//! Inside a row, `LANES` pairs are computed side by side on whole arrays, which the compiler
//! turns into AVX-512 (or AVX2) arithmetic. On CPUs with AVX-512 the reciprocal square root
//! comes from `vrsqrt14pd` refined by two Newton steps (relative error about 2⁻⁵², a few
//! ulp); elsewhere from an exact 1/√x. The two paths differ by round-off only.

use super::dipole::MU0_4PI;
use super::particles::Vec3;

const LANES: usize = 8;

/// A per-particle accumulator: x, y, z and a pad that keeps each 32 bytes wide.
pub type Acc = [f64; 4];

/// Four f64 on a 32-byte boundary: the element of [`Rows4`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct Aligned4([f64; 4]);

/// A growable array of [f64; 4] rows that starts on a 32-byte boundary, for the rows the
/// vector loops load and store 32 bytes at a time: the [x, y, z, m] rows ([`Parallel::xyzm`])
/// and the loops' accumulators ([`BlockBufs`]). A `Vec<[f64; 4]>` is only 8-byte aligned:
/// placed 16 bytes off a 32-byte boundary (as the allocator often did), every other row
/// straddled two cache lines. Measured in one process (200-step pieces from the paper's start
/// at 4 d, 40 each alternating, twice; fast build; busy host), rows and accumulators aligned
/// against both placed 16 bytes off: first quartiles 64.4 and 65.3 µs a step against 67.6 and
/// 67.6, least 63.1 and 63.4 against 66.2 and 65.3.
#[derive(Clone, Debug, Default)]
pub struct Rows4(Vec<Aligned4>);

impl Rows4 {
    /// Resize to `n` rows, new ones set to `value`.
    pub fn resize(&mut self, n: usize, value: [f64; 4]) {
        self.0.resize(n, Aligned4(value));
    }
    pub fn clear(&mut self) {
        self.0.clear();
    }
    /// The rows replaced by those of `rows`.
    pub fn fill_from(&mut self, rows: impl IntoIterator<Item = [f64; 4]>) {
        self.0.clear();
        self.0.extend(rows.into_iter().map(Aligned4));
    }
}

impl std::ops::Deref for Rows4 {
    type Target = [[f64; 4]];
    fn deref(&self) -> &[[f64; 4]] {
        // SAFETY: Aligned4 is repr(C) around one [f64; 4] (size 32, no padding: align 32
        // divides 32), so n of them are n [f64; 4] in a row, aligned more than [f64; 4] needs.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast::<[f64; 4]>(), self.0.len()) }
    }
}

impl std::ops::DerefMut for Rows4 {
    fn deref_mut(&mut self) -> &mut [[f64; 4]] {
        // SAFETY: as in `deref`; the borrow is unique as `self`'s.
        unsafe { std::slice::from_raw_parts_mut(self.0.as_mut_ptr().cast::<[f64; 4]>(), self.0.len()) }
    }
}

/// Number of blocks the half-row pair loop is split into (full rows, [`FULL_FROM`] on, have
/// none): 2 on a machine whose process may use at most 2 cores, 4 on larger ones
/// (`std::thread::available_parallelism` when first asked, then kept), whatever n and never
/// from the thread count, so on one machine the results are the same bit for bit whatever the
/// number of threads; across machines the count, like the vector width, changes them by
/// round-off only. Each block clears and sums a buffer of the positions from its first row
/// on, so a block costs O(n) memory traffic; 4 share out evenly over 4 threads, 2 over 2.
///
/// Measured on the AMD EPYC with AVX2, 2 threads. 2026-12-21, night (one process alternating
/// two counts, pieces from the paper's start, paired medians): against the 8 blocks of the
/// rule before (one per 128 particles, rounded up to a multiple of 4), 4 blocks made a Verlet
/// step 3.9 µs shorter at 4 d (of 78 µs), 7.4 at 6 d, the same at 8 d, 7.9 shorter with all
/// pairs; 2 blocks were then the same as 4 within 1–4 µs at 4 and 6 d. At the scaling run's
/// sizes (6 d) the old rule's many blocks cost more: at 3000 spheres 6 blocks were 102 µs a
/// step shorter than its 24, and 4 another 5 µs shorter than 6; at 5000, 10 against 40
/// 124 µs and 4 against 10 32 µs; at 7000, 8 against 56 173 µs, and 4 the same as 8. (The
/// paper's 1000 spheres once had 3 blocks, which left one of 2 cores idle a third of the
/// loop.) 2026-12-23, with the contact pass beside the blocks and the rows aligned ([`Rows4`])
/// (200-step pieces alternating in one process, fast build, busy host): 2 blocks against 4,
/// medians of 40 pieces 65.1 / 67.6 / 65.9 µs a step against 68.7 / 70.5 / 68.9 at 4 d (three
/// runs), 129.0 / 128.6 against 128.7 / 130.5 at 6 d and 231.1 / 229.7 against 235.5 / 230.4
/// at 8 d (20 pieces), 400.1 / 398.5 against 400.4 / 399.2 at 3000 spheres (6 d); at 10 000
/// and 30 000 the same within the noise. So a 2-core machine runs 2: a block fewer a thread
/// means one buffer less to clear, fill and sum.
pub fn half_blocks() -> usize {
    static BLOCKS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *BLOCKS.get_or_init(|| blocks_for_cores(std::thread::available_parallelism().map_or(1, |c| c.get())))
}

/// [`half_blocks`] for a machine with `cores` cores.
fn blocks_for_cores(cores: usize) -> usize {
    if cores <= 2 { 2 } else { 4 }
}

/// Positions, signed moments along the common direction, and cutoff for the parallel kernel.
pub struct Parallel<'a> {
    /// The positions and moments as arrays, for the loops other than the vector list loops
    /// (those read [`Self::xyzm`] alone; see [`parallel_list_reads_rows_only`]).
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    /// Signed moment magnitude along `e`, A·m².
    pub m: &'a [f64],
    pub e: Vec3,
    /// Squared cutoff, m² (∞ for all pairs).
    pub rc2: f64,
    /// Pairs with r² below this are left out (the far part of a split loop; 0: none), m².
    pub rin2: f64,
    /// Periodic box lengths on each axis (0: not periodic).
    pub period: Vec3,
    /// The same positions and moments interleaved, [x, y, z, m] per particle (for the
    /// AVX-512 and AVX2 list loops); always given, its length is the particle count. Any
    /// placement works; rows on a 32-byte boundary ([`Rows4`]) load fastest.
    pub xyzm: &'a [[f64; 4]],
}

/// General moments (the mutual model).
pub struct General<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub mx: &'a [f64],
    pub my: &'a [f64],
    pub mz: &'a [f64],
    pub rc2: f64,
    /// As [`Parallel::rin2`].
    pub rin2: f64,
    pub period: Vec3,
}

/// The rows of a pair loop: a half neighbour list, or all pairs of n particles.
#[derive(Clone, Copy)]
pub enum Rows<'a> {
    List(&'a super::neighbor::Csr),
    All(usize),
}

impl<'a> Rows<'a> {
    #[inline(always)]
    pub fn row(&self, i: usize) -> Row<'a> {
        match *self {
            Rows::List(c) => Row::List(c.row(i)),
            Rows::All(n) => Row::All(n),
        }
    }
}

/// A piece of a pair loop: the rows it visits and where their sums go.
#[derive(Clone)]
pub struct Part<'a> {
    pub rows: Rows<'a>,
    /// The rows of this piece. Half loops: each row adds to its own entry and its j's.
    /// Full loops: each row writes entry `row − range.start` of the piece's buffer alone.
    pub range: std::ops::Range<usize>,
    /// Full rows (each pair seen from both ends, nothing written to j). List loops, half or
    /// full, run in *position* space: row, j and the kernel's input arrays are in the list's
    /// visiting order ([`super::neighbor::NeighborList::visit`]), not particle order.
    pub full: bool,
    /// The pruned rows of this part's block (half list rows only).
    pub prune: Prune<'a>,
}

/// What a part does with its block's pruned rows ([`super::neighbor::PrunedRows`]): only the
/// AVX2 list loop reads or writes them ([`parallel_list_prunes`]); the other loops read the
/// listed rows whatever this says.
#[derive(Clone, Copy)]
pub enum Prune<'a> {
    Off,
    /// Read the pruned rows instead of the listed ones.
    Read(&'a super::neighbor::PrunedBlock),
    /// Read the listed rows, and write their pairs with r² below the bound (m²) to the pruned
    /// rows with this stamp.
    Write(&'a super::neighbor::PrunedBlock, f64, u64),
}

/// Which j > i a row visits: a half neighbour list, or every later particle.
#[derive(Clone, Copy)]
pub enum Row<'a> {
    List(&'a [u32]),
    /// All j in i+1..n.
    All(usize),
}

impl Row<'_> {
    /// Entries of row i; with `full`, all pairs visit every j (i itself gives r = 0).
    #[inline(always)]
    fn len(&self, i: usize, full: bool) -> usize {
        match *self {
            Row::List(l) => l.len(),
            Row::All(n) if full => n,
            Row::All(n) => n - i - 1,
        }
    }
    /// The j of chunk `c` and their weights (0 for padding, which points at i itself).
    #[inline(always)]
    fn chunk(&self, i: usize, c: usize, full: bool, js: &mut [usize; LANES], w: &mut [f64; LANES]) {
        let len = self.len(i, full);
        let first = if full { 0 } else { i + 1 };
        for l in 0..LANES {
            let t = c * LANES + l;
            let inside = t < len;
            js[l] = match *self {
                Row::List(list) => {
                    if inside {
                        list[t] as usize
                    } else {
                        i
                    }
                }
                Row::All(_) => {
                    if inside {
                        first + t
                    } else {
                        i
                    }
                }
            };
            w[l] = if inside { 1.0 } else { 0.0 };
        }
    }
}

#[inline(always)]
fn image(d: f64, l: f64, inv_l: f64) -> f64 {
    // l = inv_l = 0 on a walled axis leaves d exactly as it is.
    d - l * (d * inv_l).round()
}

/// (L, 1/L) per axis for [`image`]; (0, 0) on a walled axis.
fn images(period: Vec3) -> [(f64, f64); 3] {
    period.map(|l| if l > 0.0 { (l, 1.0 / l) } else { (0.0, 0.0) })
}

/// The lanes of a chunk: the separations `d` put to their minimum image (periodic axes), then
/// per lane r² (1 where the lane is left out) and a weight 1 or 0 — 1 for a real pair (w > 0)
/// with r > 0 and rin2 ≤ r² < rc2.
#[inline(always)]
fn band<const PERIODIC: bool>(
    d: [&mut [f64; LANES]; 3],
    w: &[f64; LANES],
    rc2: f64,
    rin2: f64,
    img: [(f64, f64); 3],
) -> ([f64; LANES], [f64; LANES]) {
    let [dx, dy, dz] = d;
    let mut r2s = [0.0; LANES];
    let mut keep = [0.0; LANES];
    for l in 0..LANES {
        if PERIODIC {
            dx[l] = image(dx[l], img[0].0, img[0].1);
            dy[l] = image(dy[l], img[1].0, img[1].1);
            dz[l] = image(dz[l], img[2].0, img[2].1);
        }
        let r2 = dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l];
        let inside = (r2 < rc2) & (r2 >= rin2) & (r2 > 0.0) & (w[l] > 0.0);
        r2s[l] = if inside { r2 } else { 1.0 };
        keep[l] = if inside { 1.0 } else { 0.0 };
    }
    (r2s, keep)
}

#[inline(always)]
fn rsqrt_exact(x: &[f64; LANES]) -> [f64; LANES] {
    let mut y = [0.0; LANES];
    for l in 0..LANES {
        y[l] = 1.0 / x[l].sqrt();
    }
    y
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn rsqrt_avx512(x: &[f64; LANES]) -> [f64; LANES] {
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

/// Block `rows` of the parallel (fixed-moment) pair loop, adding into `buf` (force on i: +,
/// on j: −).
#[inline(always)]
fn parallel_block_impl<const PERIODIC: bool, const FULL: bool>(
    k: &Parallel,
    part: &Part,
    buf: &mut [Acc],
    rsqrt: impl Fn(&[f64; LANES]) -> [f64; LANES],
) {
    let [ex, ey, ez] = k.e;
    let img = images(k.period);
    let c3 = 3.0 * MU0_4PI;
    let mut js = [0usize; LANES];
    let mut w = [0.0; LANES];
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let (xi, yi, zi) = (k.x[i], k.y[i], k.z[i]);
        let c0 = c3 * k.m[i];
        let r = part.rows.row(i);
        let mut ax = [0.0; LANES];
        let mut ay = [0.0; LANES];
        let mut az = [0.0; LANES];
        for c in 0..r.len(i, FULL).div_ceil(LANES) {
            r.chunk(i, c, FULL, &mut js, &mut w);
            let mut dx = [0.0; LANES];
            let mut dy = [0.0; LANES];
            let mut dz = [0.0; LANES];
            let mut mj = [0.0; LANES];
            for l in 0..LANES {
                dx[l] = xi - k.x[js[l]];
                dy[l] = yi - k.y[js[l]];
                dz[l] = zi - k.z[js[l]];
                mj[l] = k.m[js[l]];
            }
            let (r2s, keep) = band::<PERIODIC>([&mut dx, &mut dy, &mut dz], &w, k.rc2, k.rin2, img);
            let inv_r = rsqrt(&r2s);
            let mut fx = [0.0; LANES];
            let mut fy = [0.0; LANES];
            let mut fz = [0.0; LANES];
            for l in 0..LANES {
                let inv_r2 = inv_r[l] * inv_r[l];
                let inv_r5 = inv_r2 * inv_r2 * inv_r[l];
                let s = dx[l] * ex + dy[l] * ey + dz[l] * ez;
                let c = keep[l] * c0 * mj[l] * inv_r5;
                let radial = 1.0 - 5.0 * s * s * inv_r2;
                let two_s = 2.0 * s;
                fx[l] = c * (two_s * ex + radial * dx[l]);
                fy[l] = c * (two_s * ey + radial * dy[l]);
                fz[l] = c * (two_s * ez + radial * dz[l]);
                ax[l] += fx[l];
                ay[l] += fy[l];
                az[l] += fz[l];
            }
            if !FULL {
                for l in 0..LANES {
                    let b = &mut buf[js[l]];
                    b[0] -= fx[l];
                    b[1] -= fy[l];
                    b[2] -= fz[l];
                }
            }
        }
        let b = &mut buf[dst];
        b[0] += reduce(&ax);
        b[1] += reduce(&ay);
        b[2] += reduce(&az);
    }
}

/// Row and output entry of row `pos` of a part (see [`Part`]).
#[inline(always)]
fn target<const FULL: bool>(part: &Part, pos: usize) -> (usize, usize) {
    (pos, if FULL { pos - part.range.start } else { pos })
}

/// The sum of 8 lanes in a fixed order (pairs 4 apart, then 2, then 1), the order the vector
/// loops reduce in.
#[inline(always)]
pub(crate) fn reduce(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

/// Block `rows` of the general pair loop: forces (`field` false, N; on j: −) or dipole fields
/// (`field` true, A/m; the field at j from i uses mᵢ with the same r).
#[inline(always)]
fn general_block_impl<const PERIODIC: bool, const FULL: bool>(
    k: &General,
    part: &Part,
    field: bool,
    buf: &mut [Acc],
    rsqrt: impl Fn(&[f64; LANES]) -> [f64; LANES],
) {
    let img = images(k.period);
    let mut js = [0usize; LANES];
    let mut w = [0.0; LANES];
    let c4 = 1.0 / (4.0 * std::f64::consts::PI);
    let c3 = 3.0 * MU0_4PI;
    for pos in part.range.clone() {
        let (i, dst) = target::<FULL>(part, pos);
        let (xi, yi, zi) = (k.x[i], k.y[i], k.z[i]);
        let (mix, miy, miz) = (k.mx[i], k.my[i], k.mz[i]);
        let r = part.rows.row(i);
        let mut ax = [0.0; LANES];
        let mut ay = [0.0; LANES];
        let mut az = [0.0; LANES];
        for c in 0..r.len(i, FULL).div_ceil(LANES) {
            r.chunk(i, c, FULL, &mut js, &mut w);
            let mut g = [[0.0; LANES]; 6];
            for l in 0..LANES {
                let j = js[l];
                g[0][l] = xi - k.x[j];
                g[1][l] = yi - k.y[j];
                g[2][l] = zi - k.z[j];
                g[3][l] = k.mx[j];
                g[4][l] = k.my[j];
                g[5][l] = k.mz[j];
            }
            let [gx, gy, gz, ..] = &mut g;
            let (r2s, keep) = band::<PERIODIC>([gx, gy, gz], &w, k.rc2, k.rin2, img);
            let inv_r = rsqrt(&r2s);
            let mut o = [[0.0; LANES]; 3];
            for l in 0..LANES {
                let (dx, dy, dz) = (g[0][l], g[1][l], g[2][l]);
                let (mjx, mjy, mjz) = (g[3][l], g[4][l], g[5][l]);
                let inv_r2 = inv_r[l] * inv_r[l];
                let mjr = mjx * dx + mjy * dy + mjz * dz;
                let mir = mix * dx + miy * dy + miz * dz;
                if field {
                    // H at i from j = (1/4π)(3 (mⱼ·r) r / r⁵ − mⱼ / r³); at j from i the same
                    // with mᵢ (r → −r leaves it unchanged).
                    let c = keep[l] * c4 * inv_r2 * inv_r[l];
                    let sj = 3.0 * mjr * inv_r2;
                    let si = 3.0 * mir * inv_r2;
                    ax[l] += c * (sj * dx - mjx);
                    ay[l] += c * (sj * dy - mjy);
                    az[l] += c * (sj * dz - mjz);
                    o[0][l] = -c * (si * dx - mix);
                    o[1][l] = -c * (si * dy - miy);
                    o[2][l] = -c * (si * dz - miz);
                } else {
                    let mij = mix * mjx + miy * mjy + miz * mjz;
                    let c = keep[l] * c3 * inv_r2 * inv_r2 * inv_r[l];
                    let radial = mij - 5.0 * mir * mjr * inv_r2;
                    let f = [
                        c * (mir * mjx + mjr * mix + radial * dx),
                        c * (mir * mjy + mjr * miy + radial * dy),
                        c * (mir * mjz + mjr * miz + radial * dz),
                    ];
                    ax[l] += f[0];
                    ay[l] += f[1];
                    az[l] += f[2];
                    o[0][l] = f[0];
                    o[1][l] = f[1];
                    o[2][l] = f[2];
                }
            }
            // Forces: subtract from j. Fields: `o` holds −H_j, so subtracting adds H_j.
            if !FULL {
                for l in 0..LANES {
                    let b = &mut buf[js[l]];
                    b[0] -= o[0][l];
                    b[1] -= o[1][l];
                    b[2] -= o[2][l];
                }
            }
        }
        let b = &mut buf[dst];
        b[0] += reduce(&ax);
        b[1] += reduce(&ay);
        b[2] += reduce(&az);
    }
}

/// Add the lane sums of a row's three force vectors to its entry (the same order as
/// [`reduce`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn add_row_sums(b: &mut Acc, v: [std::arch::x86_64::__m512d; 3]) {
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
struct Wide {
    /// 2e: the field's direction, doubled (the 2s·e term of the force).
    e2: [std::arch::x86_64::__m512d; 3],
    e: [std::arch::x86_64::__m512d; 3],
    rc2: std::arch::x86_64::__m512d,
    /// max(rin2, the least positive normal f64): one compare leaves out r = 0 (padding, and i
    /// itself in full rows) and the near pairs of a split loop's far part.
    rin2: std::arch::x86_64::__m512d,
}

#[cfg(target_arch = "x86_64")]
impl Wide {
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn of(k: &Parallel) -> Wide {
        use std::arch::x86_64::*;
        Wide {
            e2: k.e.map(|v| _mm512_set1_pd(2.0 * v)),
            e: k.e.map(|v| _mm512_set1_pd(v)),
            rc2: _mm512_set1_pd(k.rc2),
            rin2: _mm512_set1_pd(k.rin2.max(f64::MIN_POSITIVE)),
        }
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
    fn forces<const Z: bool>(
        &self,
        lanes: std::arch::x86_64::__mmask8,
        d: [std::arch::x86_64::__m512d; 3],
        cm: std::arch::x86_64::__m512d,
    ) -> [std::arch::x86_64::__m512d; 3] {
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
            return [_mm512_mul_pd(cr, dx), _mm512_mul_pd(cr, dy), _mm512_fmadd_pd(cs, e2z, _mm512_mul_pd(cr, dz))];
        }
        [
            _mm512_fmadd_pd(cs, e2x, _mm512_mul_pd(cr, dx)),
            _mm512_fmadd_pd(cs, e2y, _mm512_mul_pd(cr, dy)),
            _mm512_fmadd_pd(cs, e2z, _mm512_mul_pd(cr, dz)),
        ]
    }
}

/// Row `pos` of a list loop's part: the row's particle (position), its output entry and its
/// padded j.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn list_row<'a, const FULL: bool>(part: &Part, list: &'a super::neighbor::Csr, pos: usize) -> (usize, usize, &'a [u32]) {
    let (i, dst) = target::<FULL>(part, pos);
    let js = list.row(i);
    debug_assert!(js.len().is_multiple_of(LANES));
    (i, dst, js)
}

/// Row i's [x, y, z, 3(μ0/4π)·mᵢ] for the list loops (the pair's constant is that times mⱼ).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn row_of(k: &Parallel, i: usize) -> [f64; 4] {
    let [x, y, z, m] = k.xyzm[i];
    [x, y, z, 3.0 * MU0_4PI * m]
}

/// The parallel-moment loop over a padded half list with AVX-512 (walled boxes): the
/// expression of [`parallel_block_impl`] with `rsqrt_avx512`, in explicit vectors and with
/// fused multiply-adds (so it differs from the portable loops by round-off). Each chunk
/// loads eight [x, y, z, m] rows and transposes them into four vectors; the eight pair forces
/// are transposed back into [fx, fy, fz, 0] rows and subtracted from the j rows of `buf`. The
/// transposes order the lanes as `ORDER` (a fixed permutation of the chunk).
///
/// With `FULL` the list holds each pair from both ends and nothing is written to j.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn parallel_list_avx512<const FULL: bool, const Z: bool>(
    k: &Parallel,
    part: &Part,
    list: &super::neighbor::Csr,
    buf: &mut [Acc],
) {
    use std::arch::x86_64::*;
    /// Lane l of the transposed vectors holds chunk entry ORDER[l].
    const ORDER: [usize; LANES] = [0, 1, 4, 5, 2, 3, 6, 7];
    let n = k.xyzm.len();
    assert!(FULL || buf.len() >= n);
    let w = Wide::of(k);
    let zero = _mm512_setzero_pd();
    let (rows_ptr, buf_ptr) = (k.xyzm.as_ptr() as *const f64, buf.as_mut_ptr() as *mut f64);
    for pos in part.range.clone() {
        let (i, dst, js) = list_row::<FULL>(part, list, pos);
        let [xi, yi, zi, c0] = row_of(k, i).map(|v| _mm512_set1_pd(v));
        let mut ax = zero;
        let mut ay = zero;
        let mut az = zero;
        debug_assert!(js.len().is_multiple_of(LANES), "rows padded to neighbor::pad()");
        for ch in js.chunks_exact(LANES) {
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
                let d = [_mm512_sub_pd(xi, xj), _mm512_sub_pd(yi, yj), _mm512_sub_pd(zi, zj)];
                let [fx, fy, fz] = w.forces::<Z>(0xff, d, _mm512_mul_pd(c0, mj));
                ax = _mm512_add_pd(ax, fx);
                ay = _mm512_add_pd(ay, fy);
                az = _mm512_add_pd(az, fz);
                if FULL {
                    continue;
                }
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
        }
        add_row_sums(&mut buf[dst], [ax, ay, az]);
    }
}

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
/// holds about 28 quads. Against one pass, a Verlet step at 6 d took 9 % less time with pieces
/// of 32, 7–8 % with 16, 6 % with 8, 3 % with 4 (alternating runs in one process, 2026-12-21).
#[cfg(target_arch = "x86_64")]
const ROW_QUADS: usize = 32;
// Every piece starts on an even quad, so a quad's place in its piece has its place's parity.
#[cfg(target_arch = "x86_64")]
const _: () = assert!(ROW_QUADS.is_multiple_of(2));

/// One quad of j for the force pass of [`parallel_list_avx2`], vectors of four lanes: dx, dy,
/// dz, r² (1 off the kept lanes, so no division by 0) and (3(μ0/4π)·mᵢ)·mⱼ (0 off the kept
/// lanes, so their force is 0).
#[cfg(target_arch = "x86_64")]
type JQuad = [std::arch::x86_64::__m256d; 5];

/// The field direction e and 2e broadcast to four lanes each, once per loop: built inside
/// [`quad_forces`] they were broadcast again for every quad (the loop reads `e` through a
/// reference, so the compiler did not hoist them).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct FieldLanes {
    e: [std::arch::x86_64::__m256d; 3],
    e2: [std::arch::x86_64::__m256d; 3],
}

#[cfg(target_arch = "x86_64")]
impl FieldLanes {
    #[target_feature(enable = "avx")]
    fn of(e: Vec3) -> Self {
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
/// of the loop on the paper's 4 d list (one core, 2026-12-22). With `Z` the field lies along ±z,
/// as in [`Wide::forces`]: the products with e's zero components are left out (each added an
/// exact zero, so the same values).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn quad_forces<const Z: bool>(g: &JQuad, lanes: &FieldLanes) -> [std::arch::x86_64::__m256d; 3] {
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
fn add_halves(b: &mut Acc, acc: [[std::arch::x86_64::__m256d; 3]; 2]) {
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
/// [`super::neighbor::COMPRESS4`] and stored four at a time: the lanes past the kept ones are
/// overwritten by the next store or cut off by the final length).
///
/// # Safety
/// The CPU has AVX2 and FMA; every index is below the rows' count behind `rows_ptr`; with
/// `PRUNE`, `kept` has room for `*len` + 4 × quads entries.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gather_quads<const PRUNE: bool>(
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
                let shuffle = _mm_loadu_si128(super::neighbor::COMPRESS4[m].as_ptr() as *const __m128i);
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
fn parallel_list_avx2<const FULL: bool, const Z: bool>(k: &Parallel, part: &Part, list: &super::neighbor::Csr, buf: &mut [Acc]) {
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
/// with i to a multiple of [`super::neighbor::pad`]`()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn list_rows_avx2<'r, const FULL: bool, const Z: bool, const PRUNE: bool>(
    k: &Parallel,
    part: &Part,
    row: impl Fn(usize) -> (usize, usize, &'r [u32]),
    mut pruned: Option<(&mut super::neighbor::PrunedRows, f64)>,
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
    let pad = super::neighbor::pad();
    let mut real = 0;
    if let Some((p, _)) = pruned.as_mut() {
        p.start.push(0);
    }
    for pos in part.range.clone() {
        let (i, dst, js) = row(pos);
        debug_assert!(js.iter().all(|&j| (j as usize) < n));
        let ri = row_of(k, i).map(|v| _mm256_set1_pd(v));
        // Lanes 0–3 and 4–7 of each chunk of eight (quads of even and odd place in the row),
        // kept apart to reduce as `reduce` does, in two variables: indexed by the quad's place
        // they lived on the stack, a load and a store per quad and component.
        let (mut even, mut odd) = ([zero; 3], [zero; 3]);
        let (quads, rest) = js.as_chunks::<4>();
        debug_assert!(rest.is_empty(), "rows padded to neighbor::pad()");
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
            super::neighbor::pad_row(&mut p.j, row_start, i as u32, pad);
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
fn parallel_all_avx2<const FULL: bool, const Z: bool>(k: &Parallel, part: &Part, n: usize, buf: &mut [Acc]) {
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

/// One of the four (periodic, full) instances of a pair-loop impl.
/// The parallel-moment loop over *all* pairs with AVX-512 (walled boxes): row i meets every
/// later j (half) or every j (full), eight consecutive j at a time, so the j data load straight
/// from the x, y, z, m arrays and the eight j forces go back to `buf` as four contiguous
/// 64-byte blocks (two [fx, fy, fz, 0] rows each). Lanes past the last particle are masked in
/// the arithmetic and in the stores. The arithmetic is [`Wide::forces`], as in
/// [`parallel_list_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn parallel_all_avx512<const FULL: bool, const Z: bool>(k: &Parallel, part: &Part, n: usize, buf: &mut [Acc]) {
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

macro_rules! pick {
    ($impl:ident, $periodic:expr, $full:expr, $rsqrt:expr, ($($a:expr),*)) => {
        match ($periodic, $full) {
            (true, true) => $impl::<true, true>($($a),*, $rsqrt),
            (true, false) => $impl::<true, false>($($a),*, $rsqrt),
            (false, true) => $impl::<false, true>($($a),*, $rsqrt),
            (false, false) => $impl::<false, false>($($a),*, $rsqrt),
        }
    };
}

macro_rules! variants {
    ($name:ident, $impl:ident, ($k:ident: $kty:ty, $part:ident: $pty:ty, $($arg:ident: $ty:ty),*)) => {
        /// Runs the part with the widest vector unit the CPU has.
        pub fn $name($k: $kty, $part: $pty, $($arg: $ty),*) {
            let periodic = $k.period.iter().any(|&l| l > 0.0);
            let full = $part.full;
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                fn wide(periodic: bool, full: bool, $k: $kty, $part: $pty, $($arg: $ty),*) {
                    pick!($impl, periodic, full, |x| rsqrt_avx512(x), ($k, $part, $($arg),*))
                }
                #[target_feature(enable = "avx2,fma")]
                fn mid(periodic: bool, full: bool, $k: $kty, $part: $pty, $($arg: $ty),*) {
                    pick!($impl, periodic, full, rsqrt_exact, ($k, $part, $($arg),*))
                }
                if std::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has the features `wide` was compiled for.
                    return unsafe { wide(periodic, full, $k, $part, $($arg),*) };
                }
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                    // SAFETY: as above, for `mid`.
                    return unsafe { mid(periodic, full, $k, $part, $($arg),*) };
                }
            }
            pick!($impl, periodic, full, rsqrt_exact, ($k, $part, $($arg),*))
        }
    };
}

/// Whether the field direction is ±z exactly (the vector loops' `Z` variants).
#[cfg(target_arch = "x86_64")]
fn along_z(e: Vec3) -> bool {
    e[0] == 0.0 && e[1] == 0.0 && e[2].abs() == 1.0
}

/// The vector unit [`parallel_block`] runs on in a box with the `period` given (`None`: the
/// portable loops): walled boxes only, AVX-512F first, then AVX2 with FMA.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
enum Vector {
    Avx512,
    Avx2,
}

#[cfg(target_arch = "x86_64")]
fn vector_for(period: Vec3) -> Option<Vector> {
    if !period.iter().all(|&l| l == 0.0) {
        None
    } else if std::is_x86_feature_detected!("avx512f") {
        Some(Vector::Avx512)
    } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        Some(Vector::Avx2)
    } else {
        None
    }
}

/// Whether [`parallel_block`] over list rows in a box with the `period` given reads the
/// interleaved rows [`Parallel::xyzm`] alone (a vector list loop runs), so that the arrays x,
/// y, z and m may be left empty.
pub fn parallel_list_reads_rows_only(period: Vec3) -> bool {
    #[cfg(target_arch = "x86_64")]
    return vector_for(period).is_some();
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = period;
        false
    }
}

/// Whether [`parallel_block`] over half list rows in a box with the `period` given reads and
/// writes the pruned rows its parts carry ([`Prune`]): the AVX2 list loop does.
pub fn parallel_list_prunes(period: Vec3) -> bool {
    #[cfg(target_arch = "x86_64")]
    return matches!(vector_for(period), Some(Vector::Avx2));
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = period;
        false
    }
}

/// The fixed parallel-moment pair loop over a part, adding into `buf`.
pub fn parallel_block(k: &Parallel, part: &Part, buf: &mut [Acc]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(vector) = vector_for(k.period) {
        let z = along_z(k.e);
        // The vector loop `$f` of these rows, its (full, along z) instance.
        macro_rules! pick_fz {
            ($f:ident, $($a:expr),*) => {
                match (part.full, z) {
                    (true, true) => $f::<true, true>($($a),*),
                    (true, false) => $f::<true, false>($($a),*),
                    (false, true) => $f::<false, true>($($a),*),
                    (false, false) => $f::<false, false>($($a),*),
                }
            };
        }
        return match (vector, part.rows) {
            // SAFETY: the CPU has AVX-512F (`vector_for`).
            (Vector::Avx512, Rows::All(n)) => unsafe { pick_fz!(parallel_all_avx512, k, part, n, buf) },
            // SAFETY: as above.
            (Vector::Avx512, Rows::List(list)) => unsafe { pick_fz!(parallel_list_avx512, k, part, list, buf) },
            // SAFETY: the CPU has AVX2 and FMA (`vector_for`).
            (Vector::Avx2, Rows::All(n)) => unsafe { pick_fz!(parallel_all_avx2, k, part, n, buf) },
            // SAFETY: as above.
            (Vector::Avx2, Rows::List(list)) => unsafe { pick_fz!(parallel_list_avx2, k, part, list, buf) },
        };
    }
    let n = k.xyzm.len();
    assert!(k.x.len() == n && k.y.len() == n && k.z.len() == n && k.m.len() == n, "the portable loops read x, y, z and m");
    parallel_block_any(k, part, buf)
}

variants!(parallel_block_any, parallel_block_impl, (k: &Parallel, part: &Part, buf: &mut [Acc]));
variants!(general_block, general_block_impl, (k: &General, part: &Part, field: bool, buf: &mut [Acc]));

/// Split rows 0..n into at most [`half_blocks`] consecutive ranges of about equal work
/// (`work(i)` pairs in row i).
pub fn blocks_by_work(n: usize, work: impl Fn(usize) -> usize) -> Vec<std::ops::Range<usize>> {
    blocks_with_lead(n, work, 0)
}

/// [`blocks_by_work`] with the even blocks (0, 2, …) `lead` pairs lighter, all together, than
/// the odd ones: room on the calling thread, which runs the even blocks of two ([`super::team`]
/// deals the tasks out in turn), for a task that [`blocked_sum`] runs beside them. The blocks
/// depend on the counts alone, not on the threads.
pub fn blocks_with_lead(n: usize, work: impl Fn(usize) -> usize, lead: usize) -> Vec<std::ops::Range<usize>> {
    blocks_of(half_blocks(), n, work, lead)
}

/// [`blocks_with_lead`] into `nb` blocks.
fn blocks_of(nb: usize, n: usize, work: impl Fn(usize) -> usize, lead: usize) -> Vec<std::ops::Range<usize>> {
    let total: usize = (0..n).map(&work).sum();
    let lead = lead.min(total);
    let per = |b: usize| {
        let work = if b.is_multiple_of(2) { total - lead } else { total + lead };
        work.div_ceil(nb).max(1)
    };
    let mut out = Vec::with_capacity(nb);
    let (mut start, mut acc) = (0, 0);
    for i in 0..n {
        acc += work(i);
        if acc >= per(out.len()) && out.len() + 1 < nb {
            out.push(start..i + 1);
            start = i + 1;
            acc = 0;
        }
    }
    if start < n || out.is_empty() {
        out.push(start..n);
    }
    out
}

/// Below this many pair evaluations a pair loop runs its blocks on the calling thread, from it
/// on over the cores with [`super::team`] (whose helpers spin between the loops of a run; with
/// rayon's, which sleep, 31k pairs ran slower on two threads than on one). Measured on the
/// paper's 1000 spheres, 2 cores: the force evaluation at 31k pairs took 80 µs on two threads
/// against 102 µs on one. The blocks and their order are the same either way.
pub const PARALLEL_PAIRS: usize = 20_000;

/// From this many particles on, the pair loops use *full* rows (each pair seen from both
/// ends, nothing written to j, [`gathered`]) instead of half rows and per-block buffers
/// ([`blocked_sum`]), whose buffers cost O(N) memory traffic per block. On the paper's density
/// at a 6-diameter cutoff, 2 cores, with half rows in particle order: the half loop took
/// 2.2 ms at 10 000 spheres and 62 ms at 100 000 (2026-12-15, a machine with AVX-512, where
/// this was 16 384); on an AMD EPYC with AVX2 and 512 KiB of L2 a core (2026-12-21, a Verlet
/// step, half rows against full) 0.80 against 1.03 ms at 1000 spheres, 2.62 / 2.87 at 3000,
/// 5.80 / 4.42 at 5000, 16.5 / 10.0 at 10 000, when this was 4096. With half rows in position
/// space and cells of half the reach (late 12-21, the same machine, one process alternating
/// half and full, medians of pieces of 40 steps, two runs): 0.98 / 1.29 and 1.20 / 1.56 ms at
/// 5000, 1.53 / 1.86 at 6000, 2.46 / 2.64 and 2.24 / 2.59 at 7000, 3.05 / 2.83 and 2.20 / 2.53
/// at 8000, 3.19 / 2.85 and 3.11 / 3.19 at 10 000 (this was then 8192). All of those half
/// loops had one block per 128 spheres (up to 64; now [`half_blocks`]): with 4 blocks (12-21,
/// night, the same machine, one process alternating half and full, paired medians of pieces
/// from the start) half rows won at every size the bench runs: 1.38 against 2.01 ms a step at
/// 8000, 1.84 / 2.65 at 10 000, 2.84 / 4.11 at 16 000, 6.05 / 8.69 at 30 000 and 21.2 / 30.3
/// at 100 000. Full rows stay for the larger systems: the half loop's blocks (at most 4) take
/// at most 4 threads, full rows split over any number (unmeasured there: this machine has 2
/// cores).
/// Chosen from N alone, so results stay independent of the thread count.
pub const FULL_FROM: usize = 131_072;

/// Whether a system of `n` particles uses full rows ([`FULL_FROM`]).
pub fn full_for(n: usize) -> bool {
    n >= FULL_FROM
}

/// Rows per piece of a full loop: only the grain of the parallel split (any split gives the
/// same sums, each row being summed by one piece in its own order).
const FULL_GRAIN: usize = 256;

/// Run a full loop: its rows (positions p, particle `order[p]`) in pieces of `FULL_GRAIN` (256),
/// each writing the sums of its rows in one buffer, which is then copied to `out` by particle.
/// `pairs` decides whether the pieces run in parallel ([`PARALLEL_PAIRS`]).
pub fn gathered(
    order: &[u32],
    bufs: &mut BlockBufs,
    out: &mut [Vec3],
    pairs: usize,
    work: impl Fn(std::ops::Range<usize>, &mut [Acc]) + Sync,
) {
    let n = out.len();
    assert_eq!(order.len(), n, "a full loop visits every row once");
    let BlockBufs { bufs, zero_from } = bufs;
    bufs.resize_with(1, Rows4::default);
    zero_from.resize(1, usize::MAX);
    // This loop leaves its sums in the buffer.
    zero_from[0] = usize::MAX;
    let buf = &mut bufs[0];
    buf.resize(n, [0.0; 4]);
    let one = |c: usize, piece: &mut &mut [Acc]| {
        piece.fill([0.0; 4]);
        let start = c * FULL_GRAIN;
        work(start..start + piece.len(), piece);
    };
    let mut pieces: Vec<&mut [Acc]> = buf.chunks_mut(FULL_GRAIN).collect();
    super::team::for_each_mut_if(pairs >= PARALLEL_PAIRS, &mut pieces, one);
    for (b, &i) in buf.iter().zip(order) {
        out[i as usize] = [b[0], b[1], b[2]];
    }
}

/// Entries per piece of the parallel sum of [`blocked_sum`]'s buffers.
const SUM_GRAIN: usize = 512;

/// Below this many entries [`blocked_sum`] sums its buffers on the calling thread, in one pass
/// that writes each sum straight to its particle, instead of in pieces over the team and a
/// copy after. At the paper's 1000 spheres (4 d, 2 blocks, 200-step pieces alternating in one
/// process, 30 each, twice; fast build, busy host) a step took 69.9 / 70.2 µs (medians)
/// against 74.5 / 74.7 over the team: two pieces (512 and 488 entries) cost a fork–join
/// (3.0 µs, the caller's piece 1.65 µs and 1.4 µs waiting for the helper's) and a second pass
/// over the first buffer. At 3000 spheres (6 d) the same within the noise (medians 700 / 686 µs
/// against 716 / 703); at 10 000 and 30 000 the host's noise was larger than any difference,
/// so from 4096 entries on the sum stays on the team, where its buffers are O(n) a block.
pub const SERIAL_SUM_BELOW: usize = 4096;

/// Entry q's sum over the blocks in block order: the first buffer's entry `first`, then each
/// later block's entry (with that block's first row) while the block reaches q, which is
/// zeroed as it is read. The same additions in the same order whichever pass calls it.
#[inline(always)]
fn sum_at<'a>(q: usize, first: &Acc, later: impl Iterator<Item = (&'a mut Acc, usize)>) -> Vec3 {
    let mut s = [0.0; 3];
    for k in 0..3 {
        s[k] += first[k];
    }
    for (b, start) in later {
        if start > q {
            break;
        }
        for k in 0..3 {
            s[k] += b[k];
        }
        *b = [0.0; 4];
    }
    s
}

/// The accumulation buffers of the pair loops ([`blocked_sum`], [`gathered`]), kept from one
/// loop to the next, and per buffer the entry from which on it is known to hold zeros: a
/// blocked sum zeroes the entries it reads, so the next loop over the same blocks clears
/// nothing.
#[derive(Clone, Debug, Default)]
pub struct BlockBufs {
    bufs: Vec<Rows4>,
    /// Per buffer: zeros from this entry on (`usize::MAX`: nothing known).
    zero_from: Vec<usize>,
}

/// Run `work` on every block (its index, its rows), each into its own buffer, then sum the
/// buffers in block order and write the sums to `out` (length n, by particle: position q
/// holds particle `visit[q]`): below [`SERIAL_SUM_BELOW`] entries, or when the blocks ran on
/// the caller, in one pass on the caller; else into the first buffer in pieces over the team,
/// copied after. A block of rows a..b only touches entries ≥ a (half lists have u > q), so
/// only those are cleared and summed. The sum and the copy leave every entry they read at
/// zero, so a buffer is cleared only where it was not zeroed by the sum before (a block that
/// starts earlier than that buffer's block did then), instead of a pass over every buffer
/// before each loop (at the paper's 1000 spheres no change in a step's time could be measured
/// either way: the sum's writes cost what that pass did). `pairs` (the loop's size) decides
/// whether the blocks run in parallel ([`PARALLEL_PAIRS`]); the result is the same bit for
/// bit. `extra`, if given, runs once as one more task beside the blocks (after the last
/// block's index: with two threads, on the caller's share, which [`blocks_with_lead`] can
/// leave room for).
pub fn blocked_sum(
    blocks: &[std::ops::Range<usize>],
    visit: &[u32],
    bufs: &mut BlockBufs,
    out: &mut [Vec3],
    pairs: usize,
    work: impl Fn(usize, std::ops::Range<usize>, &mut [Acc]) + Sync,
    extra: Option<&(dyn Fn() + Sync)>,
) {
    let n = out.len();
    assert_eq!(visit.len(), n, "a particle for every position");
    assert!(blocks.first().is_some_and(|b| b.start == 0), "the first block starts at row 0");
    let BlockBufs { bufs, zero_from } = bufs;
    bufs.resize_with(blocks.len(), Rows4::default);
    zero_from.resize(bufs.len(), usize::MAX);
    // Nothing is known of a buffer until its sum has zeroed it again (a task may unwind).
    let known: Vec<usize> = zero_from
        .iter_mut()
        .zip(bufs.iter())
        .map(|(z, b)| {
            let was = std::mem::replace(z, usize::MAX);
            // A buffer made anew (below) is all zeros.
            if b.len() == n { was } else { 0 }
        })
        .collect();
    let one = |b: usize, buf: &mut Rows4| {
        let range = &blocks[b];
        let zeros = known[b];
        if buf.len() != n {
            buf.clear();
            buf.resize(n, [0.0; 4]);
        }
        if zeros > range.start {
            buf[range.start..zeros.min(n)].fill([0.0; 4]);
        }
        work(b, range.clone(), buf);
    };
    super::team::for_each_mut_then(pairs >= PARALLEL_PAIRS, bufs, one, extra);
    let (first, rest) = bufs.split_first_mut().expect("one block at least");
    if n < SERIAL_SUM_BELOW || pairs < PARALLEL_PAIRS {
        // One pass: each entry's sum goes straight to `out`, and every entry read is zeroed.
        for (q, (acc, &i)) in first[..n].iter_mut().zip(visit).enumerate() {
            out[i as usize] = sum_at(q, acc, rest.iter_mut().zip(&blocks[1..]).map(|(b, r)| (&mut b[q], r.start)));
            *acc = [0.0; 4];
        }
    } else {
        // Entries q0.. of the first buffer become the sums, in pieces over the team, then go
        // to `out`.
        let sum = |q0: usize, piece: &mut [Acc], others: &mut [&mut [Acc]]| {
            for (l, acc) in piece.iter_mut().enumerate() {
                let s = sum_at(q0 + l, acc, others.iter_mut().zip(&blocks[1..]).map(|(b, r)| (&mut b[l], r.start)));
                acc[..3].copy_from_slice(&s);
            }
        };
        let mut rest_pieces: Vec<_> = rest.iter_mut().map(|b| b[..n].chunks_mut(SUM_GRAIN)).collect();
        let mut pieces: Vec<(&mut [Acc], Vec<&mut [Acc]>)> = first[..n]
            .chunks_mut(SUM_GRAIN)
            .map(|p| (p, rest_pieces.iter_mut().map(|c| c.next().expect("buffers of n entries")).collect()))
            .collect();
        super::team::for_each_mut(&mut pieces, |c, (piece, others)| sum(c * SUM_GRAIN, piece, others));
        for (acc, &i) in first.iter_mut().zip(visit) {
            out[i as usize] = [acc[0], acc[1], acc[2]];
            *acc = [0.0; 4];
        }
    }
    // Entries below a block's first row were not touched, so zeros known there stay known.
    for ((z, range), was) in zero_from.iter_mut().zip(blocks).zip(&known) {
        *z = range.start.min(*was);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A made-up half-row loop for [`blocked_sum`]: row q adds to its own entry and takes from
    /// some later ones, as the pair loops do (entries below the block's first row untouched).
    fn work(_: usize, range: std::ops::Range<usize>, buf: &mut [Acc]) {
        let n = buf.len();
        for q in range {
            for u in (q + 1..n).step_by(1 + q % 5) {
                let v = ((q * 31 + u * 17) % 97) as f64 * 0.1 - 4.0;
                buf[q][0] += v;
                buf[u][0] -= v;
                buf[q][1] += 0.5 * v;
                buf[u][2] -= v * v;
            }
        }
    }

    #[test]
    fn rows4_start_on_a_32_byte_boundary_and_read_back_as_written() {
        let mut r = Rows4::default();
        for n in [1usize, 2, 3, 7, 100, 1001] {
            r.fill_from((0..n).map(|i| [i as f64, 1.0, 2.0, -(i as f64)]));
            assert_eq!(r.len(), n);
            assert_eq!(r.as_ptr() as usize % 32, 0, "{n} rows from fill_from");
            assert!(r.iter().enumerate().all(|(i, row)| *row == [i as f64, 1.0, 2.0, -(i as f64)]));
            r[n - 1][1] = 5.0;
            assert_eq!(r[n - 1], [(n - 1) as f64, 5.0, 2.0, -((n - 1) as f64)]);
            r.resize(2 * n + 1, [9.0; 4]);
            assert_eq!(r.as_ptr() as usize % 32, 0, "{n} rows resized");
            assert_eq!(r[2 * n], [9.0; 4]);
            let copy = r.clone();
            assert_eq!(copy.as_ptr() as usize % 32, 0, "a clone");
            assert_eq!(&copy[..], &r[..]);
        }
        r.clear();
        assert!(r.is_empty());
    }

    #[test]
    fn blocked_sums_on_one_thread_and_over_the_team_give_the_sums_in_block_order() {
        // Large enough for the team's pieces (with pairs at PARALLEL_PAIRS), and the same
        // sizes on the caller's one pass (pairs 0): each against the buffers summed by hand.
        let n = SERIAL_SUM_BELOW + 37;
        let visit: Vec<u32> = (0..n as u32).map(|q| (q * 7 + 3) % n as u32).collect();
        assert!(!n.is_multiple_of(7), "visit is a permutation");
        let blocks = [0..900, 900..2100, 2100..n];
        let mut by_hand = vec![[0.0; 3]; n];
        let bufs: Vec<Vec<Acc>> = blocks
            .iter()
            .enumerate()
            .map(|(b, r)| {
                let mut buf = vec![[0.0; 4]; n];
                work(b, r.clone(), &mut buf);
                buf
            })
            .collect();
        for q in 0..n {
            let mut s = [0.0; 3];
            for (buf, r) in bufs.iter().zip(&blocks) {
                if r.start <= q {
                    for k in 0..3 {
                        s[k] += buf[q][k];
                    }
                }
            }
            by_hand[visit[q] as usize] = s;
        }
        let mut kept = BlockBufs::default();
        for pairs in [0, PARALLEL_PAIRS, 0, PARALLEL_PAIRS] {
            let mut out = vec![[0.0; 3]; n];
            blocked_sum(&blocks, &visit, &mut kept, &mut out, pairs, work, None);
            assert!(out == by_hand, "pairs {pairs}");
        }
    }

    #[test]
    fn blocked_sums_over_kept_buffers_match_fresh_ones() {
        // The kept buffers are cleared only where the sum before did not zero them: block
        // layouts whose blocks start earlier, later, and more or fewer of them, in turn.
        let n = 60;
        let visit: Vec<u32> = (0..n as u32).rev().collect();
        let layouts: [&[std::ops::Range<usize>]; 5] = [
            &[0..10, 10..30, 30..60],
            &[0..25, 25..60],
            &[0..5, 5..20, 20..35, 35..60],
            &[0..40, 40..50, 50..60],
            &[0..10, 10..30, 30..60],
        ];
        let mut kept = BlockBufs::default();
        for (k, blocks) in layouts.iter().enumerate() {
            for pairs in [0, PARALLEL_PAIRS] {
                let (mut a, mut b) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
                blocked_sum(blocks, &visit, &mut kept, &mut a, pairs, work, None);
                blocked_sum(blocks, &visit, &mut BlockBufs::default(), &mut b, pairs, work, None);
                assert_eq!(a, b, "layout {k}, pairs {pairs}");
                assert!(a.iter().any(|f| f[0] != 0.0));
            }
            // A full-row loop leaves its sums in the first buffer; a loop that unwinds leaves
            // its buffers as they were then. The next blocked sum clears them.
            if k == 1 {
                let mut out = vec![[0.0; 3]; n];
                gathered(&visit, &mut kept, &mut out, 0, |range, buf| work(0, range, buf));
            }
            if k == 3 {
                let unwound = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    let mut out = vec![[0.0; 3]; n];
                    blocked_sum(
                        blocks,
                        &visit,
                        &mut kept,
                        &mut out,
                        0,
                        |b, r, buf| {
                            work(b, r, buf);
                            assert!(b == 0, "a task that unwinds");
                        },
                        None,
                    );
                }));
                assert!(unwound.is_err());
            }
        }
        // The extra task runs once, whether the blocks run on the team or not.
        for pairs in [0, PARALLEL_PAIRS] {
            let runs = std::sync::atomic::AtomicUsize::new(0);
            let extra = || {
                runs.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            };
            let mut out = vec![[0.0; 3]; n];
            blocked_sum(layouts[0], &visit, &mut kept, &mut out, pairs, work, Some(&extra));
            assert_eq!(runs.into_inner(), 1);
        }
    }

    #[test]
    fn blocks_with_lead_leave_the_lead_to_the_odd_blocks() {
        let n = 1000;
        let w = |i: usize| (i * 7) % 13 + 1;
        let total: usize = (0..n).map(w).sum();
        for (nb, lead) in [2, 4].into_iter().flat_map(|nb| [0, 3000, 2 * total].map(|lead| (nb, lead))) {
            let blocks = blocks_of(nb, n, w, lead);
            assert_eq!(blocks.len(), nb);
            assert!(blocks[0].start == 0 && blocks.last().unwrap().end == n);
            assert!(blocks.windows(2).all(|p| p[0].end == p[1].start && !p[1].is_empty()));
            let work = |b: &std::ops::Range<usize>| b.clone().map(w).sum::<usize>();
            let even: usize = blocks.iter().step_by(2).map(work).sum();
            // Each cut passes its target by less than one row's work (at most 13).
            let lead = lead.min(total) as f64;
            let target = (total as f64 - lead) / 2.0;
            if lead < total as f64 {
                assert!(
                    (even as f64 - target).abs() <= 2.0 * 13.0 + 2.0,
                    "{nb} blocks, lead {lead}: even blocks {even} for {target}"
                );
            }
        }
        assert_eq!(blocks_with_lead(n, w, 0), blocks_by_work(n, w));
        assert_eq!(blocks_by_work(n, w).len(), half_blocks());
        assert_eq!([1, 2, 3, 4, 64].map(blocks_for_cores), [2, 2, 4, 4, 4]);
    }
}
