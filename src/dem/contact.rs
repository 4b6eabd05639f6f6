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
#[cfg(target_arch = "x86_64")]
use super::kernels::transpose4;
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

/// The state a contact carries from one step to the next.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactState {
    /// Sign of the last unclipped force (0: not in contact).
    pub(crate) sign: i8,
    /// Consecutive steps on which the sign flipped.
    pub(crate) run: u32,
}

/// Bit `c` of a plane of eight candidates a byte (the closed, pushing, near and state bits).
#[inline]
pub(crate) fn bit(bits: &[u8], c: usize) -> bool {
    (bits[c / 8] >> (c % 8)) & 1 == 1
}

/// The contact states of the candidates (one per candidate, as [`ContactState`]), in bit
/// planes of eight candidates a byte, as [`CandidateForces`]' closed and pushing bits: signed
/// (sign ≠ 0), positive (sign +1) and running (run > 0), with the runs beside them. A step
/// takes eight candidates at a time through the planes, and one at a time only those that
/// flip or have a run.
#[derive(Clone, Debug, Default)]
pub struct ContactStates {
    signed: Vec<u8>,
    positive: Vec<u8>,
    running: Vec<u8>,
    run: Vec<u32>,
}

impl ContactStates {
    /// `len` unsigned states with no run (no candidate ever closed).
    pub fn new(len: usize) -> Self {
        let bytes = len.div_ceil(8);
        ContactStates { signed: vec![0; bytes], positive: vec![0; bytes], running: vec![0; bytes], run: vec![0; len] }
    }

    pub fn len(&self) -> usize {
        self.run.len()
    }

    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }

    /// The state of candidate `c`.
    pub fn get(&self, c: usize) -> ContactState {
        let sign = match (bit(&self.signed, c), bit(&self.positive, c)) {
            (false, _) => 0,
            (true, true) => 1,
            (true, false) => -1,
        };
        ContactState { sign, run: self.run[c] }
    }

    /// Set the state of candidate `c`.
    pub fn set(&mut self, c: usize, s: ContactState) {
        let (byte, bit) = (c / 8, 1u8 << (c % 8));
        for (plane, on) in [(&mut self.signed, s.sign != 0), (&mut self.positive, s.sign > 0), (&mut self.running, s.run > 0)] {
            plane[byte] = if on { plane[byte] | bit } else { plane[byte] & !bit };
        }
        self.run[c] = s.run;
    }
}

/// The per-candidate part of the sphere–sphere contact loop, for all candidates at once: the
/// force each closed candidate puts on its first sphere (on the second: minus that), whether
/// it is closed and pushing, and the loop's statistics, the contact states' flips among them.
/// Entries are padded to a multiple of 8. The sums into the spheres are left to the caller,
/// which walks the candidates in list order, so the forces are the same bit for bit whichever
/// path filled this; the statistics are the same on every path too (the energy is summed in 8
/// lanes by candidate index mod 8 within each block of [`BLOCK`], and the blocks in order).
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
    /// Candidates whose unclipped force changed sign against the last step.
    pub flips: usize,
    /// The candidate with the longest run of consecutive flips, the first of equal ones:
    /// (i, j, run); (0, 0, 0) when none flipped.
    pub worst_run: (usize, usize, u32),
    /// The AVX2 path's copy of the spheres, row by row.
    rows: Vec<SphereRows>,
    /// Whether the blocks run over the pair loops' team or on the caller (timed).
    placement: super::team::Placement,
    /// Each block's eight energy lanes before they are summed (the tests compare them: a
    /// swap of a block's two halves leaves the total of one block unchanged).
    #[cfg(test)]
    block_energy: Vec<[f64; 8]>,
}

impl CandidateForces {
    #[inline]
    pub fn closed(&self, c: usize) -> bool {
        bit(&self.closed, c)
    }
    #[inline]
    pub fn pushing(&self, c: usize) -> bool {
        bit(&self.pushing, c)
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

/// Candidates in a block of the contact pass. Each block is evaluated whole, by one thread and
/// on one path, and the blocks' statistics are combined in block order, so the result is the
/// same whatever the thread count.
pub const BLOCK: usize = 512;

/// One block's statistics: as in [`CandidateForces`], with the energy's 8 lanes not yet
/// reduced and `max_at` a candidate index.
#[derive(Clone, Copy, Debug, Default)]
struct BlockStats {
    contacts: usize,
    energy: [f64; 8],
    max_ratio: f64,
    max_at: Option<usize>,
    flips: usize,
    worst_run: (usize, usize, u32),
}

/// One block's share of the output: the candidates from `start` (a multiple of [`BLOCK`]) and
/// its parts of the force and flag arrays.
struct Block<'a> {
    start: usize,
    f: [&'a mut [f64]; 3],
    /// The block's parts of the states' planes (signed, positive, running) and runs.
    planes: [&'a mut [u8]; 3],
    run: &'a mut [u32],
    closed: &'a mut [u8],
    pushing: &'a mut [u8],
    stats: BlockStats,
}

/// A sphere's two rows for the AVX2 path, one cache line: [x, y, z, R] and [vx, vy, vz, m]
/// (m the near dipoles' moment, 0 without them).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub struct SphereRows([f64; 8]);

/// Which code evaluates the candidates. All give the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Path {
    Scalar,
    /// Four candidates at a time from [`SphereRows`] (walled boxes).
    Avx2,
    /// Eight candidates at a time by gathers (walled boxes).
    Avx512,
}

impl Path {
    /// The widest path this CPU has for the box.
    fn best(periodic: bool) -> Path {
        #[cfg(target_arch = "x86_64")]
        if !periodic {
            if std::is_x86_feature_detected!("avx512f") {
                return Path::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Path::Avx2;
            }
        }
        let _ = periodic;
        Path::Scalar
    }
}

/// Evaluate every candidate with `law` into `out`. `delta(k, d)` puts a separation along axis
/// k to its minimum image; `periodic` false says it is the identity (walled box), which lets
/// the candidates go four or eight at a time through the vector unit where the CPU has AVX2 or
/// AVX-512. Each candidate's state in `states` (one per candidate) is taken to this step, and
/// the flips counted. The candidates go in blocks of [`BLOCK`]; with `placed`, over the pair
/// loops' team of threads or on the calling thread alone, whichever made the steps shorter when
/// last timed ([`super::team::Placement`]), else on the calling thread (a caller that runs
/// this as a task of its own beside other work). The same result either way.
pub fn evaluate(
    law: &ContactLaw,
    c: &Candidates,
    periodic: bool,
    delta: impl Fn(usize, f64) -> f64 + Sync,
    states: &mut ContactStates,
    out: &mut CandidateForces,
    placed: bool,
) {
    evaluate_on(Path::best(periodic), law, c, delta, states, out, placed);
}

/// [`evaluate`] on `path`; its blocks go where the placement says with `placed`, else on the
/// calling thread.
fn evaluate_on(
    path: Path,
    law: &ContactLaw,
    c: &Candidates,
    delta: impl Fn(usize, f64) -> f64 + Sync,
    states: &mut ContactStates,
    out: &mut CandidateForces,
    placed: bool,
) {
    assert_eq!(states.len(), c.pairs.len(), "one contact state per candidate");
    let n = c.radius.len();
    assert!(c.x.iter().chain(c.v).all(|a| a.len() == n) && c.cu.len() == c.pairs.len());
    assert!(c.dipoles.is_none_or(|d| d.m.len() == n && d.near.len() == c.pairs.len().div_ceil(8)));
    // The largest index as one reduction (which vectorises), not a test per pair.
    let last = c.pairs.iter().fold(0, |a, &(i, j)| a.max(i).max(j));
    assert!(c.pairs.is_empty() || (last as usize) < n, "a contact candidate past the last sphere");
    out.resize(c.pairs.len());
    (out.flips, out.worst_run) = (0, (0, 0, 0));
    if path == Path::Avx2 {
        out.rows.resize(n, SphereRows::default());
        let ([x, y, z], [vx, vy, vz]) = (c.x, c.v);
        // Every array cut to n (checked above): the index loop then needs no bounds checks.
        let (x, y, z, r, vx, vy, vz) = (&x[..n], &y[..n], &z[..n], &c.radius[..n], &vx[..n], &vy[..n], &vz[..n]);
        let m = c.dipoles.map(|d| &d.m[..n]);
        for (i, row) in out.rows[..n].iter_mut().enumerate() {
            row.0 = [x[i], y[i], z[i], r[i], vx[i], vy[i], vz[i], m.map_or(0.0, |m| m[i])];
        }
    }
    let CandidateForces { f: [fx, fy, fz], closed, pushing, rows, placement, .. } = out;
    let rows = &rows[..];
    let mut blocks: Vec<Block> = fx
        .chunks_mut(BLOCK)
        .zip(fy.chunks_mut(BLOCK))
        .zip(fz.chunks_mut(BLOCK))
        .zip(closed.chunks_mut(BLOCK / 8).zip(pushing.chunks_mut(BLOCK / 8)))
        .zip(states.signed.chunks_mut(BLOCK / 8).zip(states.positive.chunks_mut(BLOCK / 8)))
        .zip(states.running.chunks_mut(BLOCK / 8).zip(states.run.chunks_mut(BLOCK)))
        .enumerate()
        .map(|(b, (((((x, y), z), (closed, pushing)), (signed, positive)), (running, run)))| Block {
            start: b * BLOCK,
            f: [x, y, z],
            planes: [signed, positive, running],
            run,
            closed,
            pushing,
            stats: BlockStats::default(),
        })
        .collect();
    let body = |_: usize, b: &mut Block| {
        let pairs = &c.pairs[b.start..(b.start + BLOCK).min(c.pairs.len())];
        b.stats = match path {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Path::best` (or a test) chose the path for a CPU that has AVX-512F; every
            // index was checked against the arrays above.
            Path::Avx512 => unsafe { block_avx512(law, c, pairs, b) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above, for AVX2; `rows` holds every sphere's rows.
            Path::Avx2 if c.dipoles.is_some() => unsafe { block_avx2::<true>(law, c, rows, pairs, b) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Path::Avx2 => unsafe { block_avx2::<false>(law, c, rows, pairs, b) },
            _ => block_scalar(law, c, &delta, pairs, b),
        };
        track_block(pairs, b);
    };
    super::team::for_each_mut_if(placed && placement.on_team(), &mut blocks, body);
    let mut energy = [0.0; 8];
    let (mut contacts, mut max_ratio, mut max_at) = (0, 0.0, None);
    for s in blocks.iter().map(|b| &b.stats) {
        contacts += s.contacts;
        for l in 0..8 {
            energy[l] += s.energy[l];
        }
        // Strictly larger: the earliest candidate among equal ratios, as within a block.
        if s.max_at.is_some() && s.max_ratio > max_ratio {
            (max_ratio, max_at) = (s.max_ratio, s.max_at);
        }
        out.flips += s.flips;
        if s.worst_run.2 > out.worst_run.2 {
            out.worst_run = s.worst_run;
        }
    }
    (out.contacts, out.elastic_energy, out.max_ratio, out.max_at) = (contacts, reduce(&energy), max_ratio, max_at);
    #[cfg(test)]
    {
        out.block_energy = blocks.iter().map(|b| b.stats.energy).collect();
    }
}

/// A block's contact states taken to this step, from its closed and pushing bits, in list
/// order (the earliest longest run of the block), eight candidates at a time: with `sign` +1
/// for a pushing candidate and −1 otherwise, a candidate is tracked if it is closed or was
/// signed; a tracked candidate takes that sign, and its run grows by one if it was signed with
/// the other sign (a flip) and is 0 otherwise; an untracked one keeps its state. Only the
/// candidates that flip or have a run are visited one at a time.
fn track_block(pairs: &[(u32, u32)], b: &mut Block) {
    let (mut flips, mut worst) = (0, (0, 0, 0));
    let [signed, positive, running] = &mut b.planes;
    let bytes = b.closed.iter().zip(b.pushing.iter()).zip(signed.iter_mut().zip(positive.iter_mut())).zip(running.iter_mut());
    for (byte, (((&closed, &pushing), (signed, positive)), running)) in bytes.enumerate() {
        let tracked = closed | *signed;
        let flip = *signed & (pushing ^ *positive);
        let mut visit = flip | *running;
        while visit != 0 {
            let l = visit.trailing_zeros() as usize;
            let bit = 1u8 << l;
            visit &= !bit;
            let q = 8 * byte + l;
            let run = &mut b.run[q];
            if flip & bit != 0 {
                *run += 1;
            } else if tracked & bit != 0 {
                *run = 0;
            }
            *running = if *run > 0 { *running | bit } else { *running & !bit };
            if *run > worst.2 {
                worst = (pairs[q].0 as usize, pairs[q].1 as usize, *run);
            }
        }
        flips += flip.count_ones() as usize;
        *positive = (pushing & tracked) | (*positive & !tracked);
        *signed = tracked;
    }
    (b.stats.flips, b.stats.worst_run) = (flips, worst);
}

/// One block of [`evaluate`], one candidate at a time (any box).
fn block_scalar(
    law: &ContactLaw,
    c: &Candidates,
    delta: &impl Fn(usize, f64) -> f64,
    pairs: &[(u32, u32)],
    b: &mut Block,
) -> BlockStats {
    b.closed.fill(0);
    b.pushing.fill(0);
    let mut s = BlockStats::default();
    for (l, &(i, j)) in pairs.iter().enumerate() {
        let q = b.start + l;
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
        // Off the near pairs a dipole term of +0 is added, as the vector paths do.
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
            b.f[k][l] = match fd {
                Some(fd) => f * nrm[k] + fd[k],
                None => f * nrm[k],
            };
        }
        b.closed[l / 8] |= (closed as u8) << (l % 8);
        b.pushing[l / 8] |= ((closed && raw > 0.0) as u8) << (l % 8);
        s.contacts += closed as usize;
        s.energy[l % 8] += 0.5 * law.kn * g * g;
        let ratio = g / c.radius[i].min(c.radius[j]);
        if ratio > s.max_ratio {
            (s.max_ratio, s.max_at) = (ratio, Some(q));
        }
    }
    s
}

/// Quads of candidates per sub-block of [`block_avx2`]: its geometry pass fills this many
/// [`QuadGeometry`] (5 KiB on the stack) before its force pass reads them back.
#[cfg(target_arch = "x86_64")]
const SUB_QUADS: usize = 16;

/// One quad's inputs to the force pass of [`block_avx2`], a vector of four candidates each:
/// dx, dy, dz, Rᵢ + Rⱼ, dvx, dvy, dvz, min(Rᵢ, Rⱼ), (3(μ0/4π)·mᵢ)·mⱼ (0 without near dipoles)
/// and c_u.
#[cfg(target_arch = "x86_64")]
type QuadGeometry = [std::arch::x86_64::__m256d; 10];

/// The geometry pass of [`block_avx2`]: for each quad of (i, j), the two spheres' rows loaded,
/// [dx, dy, dz, Rᵢ + Rⱼ], [dvx, dvy, dvz, min(Rᵢ, Rⱼ)] and, with near dipoles,
/// (3(μ0/4π)·mᵢ)·mⱼ formed in the rows' lanes and transposed into vectors of four, with the
/// quad's c_u. A pass of its own, so the sixteen rows of a quad are not held in registers
/// across the force arithmetic (AVX2 has 16; in one loop they were spilled to the stack).
///
/// # Safety
/// The CPU has AVX2; every index is below `rows.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn quad_geometry<const DIP: bool>(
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
unsafe fn block_avx2<const DIP: bool>(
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
            if shift == 0 {
                (b.closed[qd / 2], b.pushing[qd / 2]) = (closed_bits, pushing_bits);
            } else {
                b.closed[qd / 2] |= closed_bits << 4;
                b.pushing[qd / 2] |= pushing_bits << 4;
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

/// The largest of the lanes' ratios into `s`; among equal ones the earliest candidate, as the
/// scalar loop keeps (a lane that never rose above 0 has candidate −1).
fn pick_largest(r: &[f64], at: &[i64], s: &mut BlockStats) {
    for (&r, &at) in r.iter().zip(at) {
        if at >= 0 && (r > s.max_ratio || (r == s.max_ratio && s.max_at.is_some_and(|m| (at as usize) < m))) {
            (s.max_ratio, s.max_at) = (r, Some(at as usize));
        }
    }
}

/// One block of [`evaluate`] for a walled box, eight candidates at a time by gathers: the scalar
/// path's operations in its order (no fused multiply-adds, an exact square root and division),
/// so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn block_avx512(law: &ContactLaw, c: &Candidates, pairs: &[(u32, u32)], out: &mut Block) -> BlockStats {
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
    for (ch, chunk) in pairs.chunks(8).enumerate() {
        // The chunk's number in the whole list.
        let b = out.start / 8 + ch;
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

    /// The paths this CPU can run, besides the scalar one.
    fn vector_paths() -> Vec<Path> {
        let mut paths = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                paths.push(Path::Avx2);
            }
            if std::is_x86_feature_detected!("avx512f") {
                paths.push(Path::Avx512);
            }
        }
        paths
    }

    /// Contact states of every kind: unsigned, pushing and pulling before, with runs of 0–4.
    fn states_for(candidates: usize) -> ContactStates {
        let mut s = ContactStates::new(candidates);
        for q in 0..candidates {
            s.set(q, ContactState { sign: [0, 1, -1][q % 3], run: (q % 5) as u32 });
        }
        s
    }

    fn assert_same_states(a: &ContactStates, b: &ContactStates, what: &str) {
        assert_eq!(a.len(), b.len());
        for q in 0..a.len() {
            let (a, b) = (a.get(q), b.get(q));
            assert_eq!((a.sign, a.run), (b.sign, b.run), "state of candidate {q}, {what}");
        }
    }

    /// One candidate at a time: a closed or signed candidate as `system::track` takes a wall's
    /// state (sign −1 when open or pulling), an unsigned open one kept, and every candidate's
    /// run, a kept one too, weighed for the worst (where `system::track_open` skips an unsigned
    /// wall). The planes' eight at a time must give the same states, flips and worst run.
    fn track_one(
        state: &mut ContactState,
        closed: bool,
        pushing: bool,
        flips: &mut usize,
        worst: &mut (usize, usize, u32),
        ij: (u32, u32),
    ) {
        let sign: i8 = if pushing { 1 } else { -1 };
        if closed || state.sign != 0 {
            if state.sign != 0 && sign != state.sign {
                state.run += 1;
                *flips += 1;
            } else {
                state.run = 0;
            }
            state.sign = sign;
        }
        if state.run > worst.2 {
            *worst = (ij.0 as usize, ij.1 as usize, state.run);
        }
    }

    fn assert_same_bits(a: &CandidateForces, b: &CandidateForces, pairs: usize, what: &str) {
        for q in 0..pairs {
            for k in 0..3 {
                assert_eq!(a.f[k][q].to_bits(), b.f[k][q].to_bits(), "candidate {q}, axis {k}, {what}");
            }
            assert_eq!((a.closed(q), a.pushing(q)), (b.closed(q), b.pushing(q)), "candidate {q}, {what}");
        }
        assert_eq!((a.contacts, a.max_at), (b.contacts, b.max_at), "{what}");
        assert_eq!(a.elastic_energy.to_bits(), b.elastic_energy.to_bits(), "{what}");
        let lanes = |c: &CandidateForces| c.block_energy.iter().flatten().map(|e| e.to_bits()).collect::<Vec<u64>>();
        assert_eq!(lanes(a), lanes(b), "energy lanes of each block, {what}");
        assert_eq!(a.max_ratio.to_bits(), b.max_ratio.to_bits(), "{what}");
        assert_eq!((a.flips, a.worst_run), (b.flips, b.worst_run), "{what}");
    }

    #[test]
    fn every_path_gives_the_same_bits() {
        // One block ending on a partial chunk, of an odd number of quads (the AVX2 path's
        // energy accumulators then end swapped), and several blocks.
        for (n, seed) in [(64, 3), (600, 5)] {
            let (x, v, radius, pairs, cu) = pressed(n, seed);
            assert!(pairs.len() % 8 != 0, "the case should end on a partial chunk");
            assert!(
                n > 100 || pairs.len().div_ceil(4) % 2 == 1,
                "{} candidates: the block should hold an odd number of quads",
                pairs.len()
            );
            assert!(n < 100 || pairs.len() > 2 * BLOCK, "{} candidates: the case should span blocks", pairs.len());
            // The AVX2 path's sub-blocks of quads: the small case spans several, its
            // partial quad in the last.
            #[cfg(target_arch = "x86_64")]
            assert!(n > 100 || pairs.len() > 2 * 4 * SUB_QUADS, "{} candidates: the case should span sub-blocks", pairs.len());
            // Moments of either sign; some candidates near and some not (the bits decide, not
            // the distance: two of every three).
            let m: Vec<f64> = (0..radius.len()).map(|i| 6e-11 * (1.0 - 0.3 * (i % 3) as f64)).collect();
            let mut bits = vec![0u8; pairs.len().div_ceil(8)];
            for q in (0..pairs.len()).filter(|q| q % 3 != 0) {
                bits[q / 8] |= 1 << (q % 8);
            }
            let near = NearDipoles { m: &m, e: [0.36, -0.48, 0.8], near: &bits };
            let laws =
                [ContactLaw { kn: 200.0, xi: 0.3, no_tension: true }, ContactLaw { kn: 200.0, xi: 0.9, no_tension: false }];
            for (law, dipoles) in laws.into_iter().flat_map(|l| [(l, None), (l, Some(near))]) {
                let c = Candidates { x: &x, v: &v, radius: &radius, pairs: &pairs, cu: &cu, dipoles };
                let mut plain = CandidateForces::default();
                let mut plain_states = states_for(pairs.len());
                evaluate_on(Path::Scalar, &law, &c, |_, d| d, &mut plain_states, &mut plain, true);
                // The planes against one candidate at a time.
                let before = states_for(pairs.len());
                let (mut flips, mut worst) = (0, (0, 0, 0));
                for (q, &ij) in pairs.iter().enumerate() {
                    let mut one = before.get(q);
                    track_one(&mut one, plain.closed(q), plain.pushing(q), &mut flips, &mut worst, ij);
                    let got = plain_states.get(q);
                    assert_eq!((got.sign, got.run), (one.sign, one.run), "state of candidate {q}");
                }
                assert_eq!((plain.flips, plain.worst_run), (flips, worst));
                assert!(plain.flips > 0 && plain.worst_run.2 > 0, "no candidate flips: the case does not test the states");
                let closed = (0..pairs.len()).filter(|&q| plain.closed(q)).count();
                let pulling = (0..pairs.len()).filter(|&q| plain.closed(q) && !plain.pushing(q)).count();
                assert!(closed > pairs.len() / 4 && closed < pairs.len(), "{closed} of {} closed", pairs.len());
                assert!(law.xi < 0.5 || pulling > 0, "no closed candidate pulls: the case does not test the flags");
                assert_eq!(plain.contacts, closed);
                assert!(plain.max_ratio > 0.0 && plain.elastic_energy > 0.0);
                for path in vector_paths() {
                    let mut wide = CandidateForces::default();
                    let mut states = states_for(pairs.len());
                    evaluate_on(path, &law, &c, |_, d| d, &mut states, &mut wide, true);
                    let what = format!("{path:?}, near dipoles {}", dipoles.is_some());
                    assert_same_bits(&wide, &plain, pairs.len(), &what);
                    assert_same_states(&states, &plain_states, &what);
                }
                if dipoles.is_some() {
                    // Exactly the candidates with their bit set have a dipole term.
                    let mut bare = CandidateForces::default();
                    let mut states = states_for(pairs.len());
                    evaluate_on(Path::Scalar, &law, &Candidates { dipoles: None, ..c }, |_, d| d, &mut states, &mut bare, true);
                    for q in 0..pairs.len() {
                        assert_eq!(bare.f[2][q] != plain.f[2][q], q % 3 != 0, "candidate {q}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_blocks_give_the_same_bits_on_one_thread_and_two() {
        let (x, v, radius, pairs, cu) = pressed(600, 7);
        assert!(pairs.len() > 3 * BLOCK);
        let law = ContactLaw { kn: 200.0, xi: 0.3, no_tension: true };
        let c = Candidates { x: &x, v: &v, radius: &radius, pairs: &pairs, cu: &cu, dipoles: None };
        // The longest run in the third block and later, on two open candidates (whose state an
        // evaluation keeps): the first of them is the worst.
        let mut probe = CandidateForces::default();
        evaluate(&law, &c, false, |_, d| d, &mut states_for(pairs.len()), &mut probe, true);
        let open: Vec<usize> = (2 * BLOCK..pairs.len()).filter(|&q| !probe.closed(q)).take(2).collect();
        assert_eq!(open.len(), 2, "the case should have open candidates in its third block");
        let mut before = states_for(pairs.len());
        for &q in &open {
            before.set(q, ContactState { sign: 0, run: 40 });
        }
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (mut out, mut states) = (CandidateForces::default(), before.clone());
            pool.install(|| evaluate(&law, &c, false, |_, d| d, &mut states, &mut out, true));
            (out, states)
        };
        let ((one, one_states), (two, two_states)) = (on(1), on(2));
        assert_same_bits(&one, &two, pairs.len(), "1 thread against 2");
        assert_same_states(&one_states, &two_states, "1 thread against 2");
        // Across the blocks: the flips are the candidates signed before whose sign changed, and
        // the worst run is the first candidate with the longest run.
        let flipped = (0..pairs.len())
            .filter(|&q| {
                let (b, a) = (before.get(q), one_states.get(q));
                b.sign != 0 && a.sign != b.sign
            })
            .count();
        assert!(flipped > 0);
        assert_eq!(one.flips, flipped);
        let q = open[0];
        assert_eq!(one.worst_run, (pairs[q].0 as usize, pairs[q].1 as usize, 40));
    }
}
