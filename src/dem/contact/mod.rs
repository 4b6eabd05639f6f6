//! The contact pass: every contact candidate of the lists through the contact law
//! ([`crate::dem::model::contact_law`]) in blocks of [`BLOCK`], with each candidate's state
//! (the sign of its last unclipped force and its run of flips, two bit planes) carried from
//! step to step for the stability guard's chatter test. Three paths give the same bits: the
//! portable one (`portable.rs`), four candidates at a time from [`SphereRows`] with AVX2
//! (`avx2.rs`) and eight by gathers with AVX-512 (`avx512.rs`); [`Path::of`] picks the one of
//! the system's instruction set.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod portable;
#[cfg(test)]
mod tests;

#[cfg(target_arch = "x86_64")]
use avx2::*;
#[cfg(target_arch = "x86_64")]
use avx512::*;
use portable::*;

use crate::dem::isa::Isa;
use crate::dem::kernels::reduce;
#[cfg(target_arch = "x86_64")]
use crate::dem::kernels::transpose4;
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::dipole::MU0_4PI;
use crate::dem::model::particles::Vec3;

/// The state a contact carries from one step to the next.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactState {
    /// Sign of the last unclipped force (0: not in contact).
    pub(crate) sign: i8,
    /// Consecutive steps on which the sign flipped.
    pub(crate) run: u32,
    /// Whether the unclipped force of the last step it was followed on was outside the
    /// chatter dead band ([`Candidates::band`]).
    pub(crate) felt: bool,
}

/// Bit `c` of a plane of eight candidates a byte (the closed, pushing, near and state bits).
#[inline]
pub(crate) fn bit(bits: &[u8], c: usize) -> bool {
    (bits[c / 8] >> (c % 8)) & 1 == 1
}

/// The contact states of the candidates (one per candidate, as [`ContactState`]), in bit
/// planes of eight candidates a byte, as [`CandidateForces`]' closed and pushing bits: signed
/// (sign ≠ 0), positive (sign +1), running (run > 0) and felt, with the runs beside them. A step
/// takes eight candidates at a time through the planes, and one at a time only those that
/// flip or have a run.
#[derive(Clone, Debug, Default)]
pub struct ContactStates {
    signed: Vec<u8>,
    positive: Vec<u8>,
    running: Vec<u8>,
    felt: Vec<u8>,
    run: Vec<u32>,
}

impl ContactStates {
    /// `len` unsigned states with no run (no candidate ever closed).
    pub fn new(len: usize) -> Self {
        let bytes = len.div_ceil(8);
        ContactStates {
            signed: vec![0; bytes],
            positive: vec![0; bytes],
            running: vec![0; bytes],
            felt: vec![0; bytes],
            run: vec![0; len],
        }
    }

    pub fn len(&self) -> usize {
        self.run.len()
    }

    /// The state of candidate `c`.
    pub fn get(&self, c: usize) -> ContactState {
        let sign = match (bit(&self.signed, c), bit(&self.positive, c)) {
            (false, _) => 0,
            (true, true) => 1,
            (true, false) => -1,
        };
        ContactState { sign, run: self.run[c], felt: bit(&self.felt, c) }
    }

    /// Set the state of candidate `c`.
    pub fn set(&mut self, c: usize, s: ContactState) {
        let (byte, bit) = (c / 8, 1u8 << (c % 8));
        let planes = [
            (&mut self.signed, s.sign != 0),
            (&mut self.positive, s.sign > 0),
            (&mut self.running, s.run > 0),
            (&mut self.felt, s.felt),
        ];
        for (plane, on) in planes {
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
    /// Bit c % 8 of entry c / 8: candidate c's unclipped force is outside the chatter dead band
    /// (|f| > [`Candidates::band`]).
    pub felt: Vec<u8>,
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
    placement: crate::dem::team::Placement,
    /// Each block's eight energy lanes before they are summed (the tests compare them: a
    /// swap of a block's two halves leaves the total of one block unchanged).
    #[cfg(test)]
    block_energy: Vec<[f64; 8]>,
}

impl CandidateForces {
    #[inline]
    #[cfg(test)]
    pub fn closed(&self, c: usize) -> bool {
        bit(&self.closed, c)
    }
    #[inline]
    #[cfg(test)]
    pub fn pushing(&self, c: usize) -> bool {
        bit(&self.pushing, c)
    }
    #[inline]
    #[cfg(test)]
    pub fn felt(&self, c: usize) -> bool {
        bit(&self.felt, c)
    }
    fn resize(&mut self, candidates: usize) {
        let padded = candidates.div_ceil(8) * 8;
        for v in self.f.iter_mut() {
            v.resize(padded, 0.0);
        }
        self.closed.resize(padded / 8, 0);
        self.pushing.resize(padded / 8, 0);
        self.felt.resize(padded / 8, 0);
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
    /// The chatter dead band, N: a change of sign between two steps on which the unclipped
    /// force is within ±band is not a flip (0: every change counts, forces of exactly 0 aside).
    pub band: f64,
}

/// Parallel fixed moments for [`Candidates::dipoles`]: each candidate whose bit in `near` is
/// set, at r > 0, adds the dipole force between its spheres (the fixed kernel's expression,
/// F = 3(μ0/4π) mᵢmⱼ/r⁵ · (2s e + (1 − 5s²/r²) r), s = r·e, here with the contact's own 1/r:
/// a correctly rounded division of a correctly rounded root).
#[derive(Clone, Copy)]
pub struct NearDipoles<'a> {
    /// Signed moment magnitudes along `e`, A·m².
    pub m: &'a [f64],
    pub e: Vec3,
    /// One bit per candidate, eight a byte in list order: which candidates are near pairs
    /// (the split loop decides by the distance at its last far sum, not the present one).
    pub near: &'a [u8],
}

/// The lanes of a chunk of up to 8 pairs for an 8-lane gather: the mask of the real lanes and
/// the two index rows (padding lanes point at sphere 0).
#[inline(always)]
pub(crate) fn chunk_lanes(chunk: &[(u32, u32)]) -> (u8, [i32; 8], [i32; 8]) {
    let valid = chunk.len();
    let lanes = if valid == 8 { 0xff } else { (1u16 << valid) as u8 - 1 };
    let mut ii = [0i32; 8];
    let mut jj = [0i32; 8];
    for (l, &(i, j)) in chunk.iter().enumerate() {
        ii[l] = i as i32;
        jj[l] = j as i32;
    }
    (lanes, ii, jj)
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
    /// The block's parts of the states' planes (signed, positive, running, felt) and runs.
    planes: [&'a mut [u8]; 4],
    run: &'a mut [u32],
    closed: &'a mut [u8],
    pushing: &'a mut [u8],
    felt: &'a mut [u8],
    stats: BlockStats,
}

/// A sphere's two rows for the AVX2 path, one cache line: [x, y, z, R] and [vx, vy, vz, m]
/// (m the near dipoles' moment, 0 without them).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub struct SphereRows([f64; 8]);

/// Which code evaluates the candidates. All give the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Path {
    Scalar,
    /// Four candidates at a time from [`SphereRows`] (walled boxes).
    Avx2,
    /// Eight candidates at a time by gathers (walled boxes).
    Avx512,
}

impl Path {
    /// The path of `isa` (at most the CPU's best) for the box: the scalar one in a periodic box.
    pub fn of(isa: Isa, periodic: bool) -> Path {
        match isa.at_most_best() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 if !periodic => Path::Avx512,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 if !periodic => Path::Avx2,
            _ => Path::Scalar,
        }
    }
}

/// Evaluate every candidate with `law` into `out`. `delta(k, d)` puts a separation along axis
/// k to its minimum image; `path` says which loop runs ([`Path::of`]: in a walled box, where
/// `delta` is the identity, the candidates go four or eight at a time through the vector unit
/// where the instruction set is AVX2 or AVX-512). Each candidate's state in `states` (one per
/// candidate) is taken to this step, and the flips counted. The candidates go in blocks of [`BLOCK`]; with `placed`, over the pair
/// loops' team of threads or on the calling thread alone, whichever made the steps shorter when
/// last timed ([`crate::dem::team::Placement`]), else on the calling thread (a caller that runs
/// this as a task of its own beside other work). The same result either way.
pub fn evaluate(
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
    let CandidateForces { f: [fx, fy, fz], closed, pushing, felt, rows, placement, .. } = out;
    let rows = &rows[..];
    let mut blocks: Vec<Block> = fx
        .chunks_mut(BLOCK)
        .zip(fy.chunks_mut(BLOCK))
        .zip(fz.chunks_mut(BLOCK))
        .zip(closed.chunks_mut(BLOCK / 8).zip(pushing.chunks_mut(BLOCK / 8)))
        .zip(states.signed.chunks_mut(BLOCK / 8).zip(states.positive.chunks_mut(BLOCK / 8)))
        .zip(states.running.chunks_mut(BLOCK / 8).zip(states.run.chunks_mut(BLOCK)))
        .zip(felt.chunks_mut(BLOCK / 8).zip(states.felt.chunks_mut(BLOCK / 8)))
        .enumerate()
        .map(|(b, ((((((x, y), z), (closed, pushing)), (signed, positive)), (running, run)), (felt, felt_before)))| Block {
            start: b * BLOCK,
            f: [x, y, z],
            planes: [signed, positive, running, felt_before],
            run,
            closed,
            pushing,
            felt,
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
    crate::dem::team::for_each_mut_if(placed && placement.on_team(), &mut blocks, body);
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

/// A block's contact states taken to this step, from its closed, pushing and felt bits, in
/// list order (the earliest longest run of the block), eight candidates at a time: with `sign`
/// +1 for a pushing candidate and −1 otherwise, a candidate is tracked if it is closed or was
/// signed; a tracked candidate takes that sign and its felt bit, and its run grows by one if
/// it was signed with the other sign and was felt on this step or the last (a flip), stays if
/// it changed sign with neither felt, and is 0 otherwise; an untracked one keeps its state.
/// Only the candidates that flip or have a run are visited one at a time.
///
/// The dead band keeps a contact that carries next to no force from counting: in a relaxed
/// cluster stepped past the overdamped alternating bound γ/(μ_k k_n), a sphere that rests on a
/// neighbour with no load can alternate between a slight overlap and a slight gap on every
/// step (about a loaded contact the alternation decays; about zero load it crosses zero on
/// every step). The force a flip swings between is what counts: a loaded contact that chatters
/// swings from its load or more to a gap (or a pull), and a mode that grows leaves the band
/// within a few steps, so either still trips the guard.
fn track_block(pairs: &[(u32, u32)], b: &mut Block) {
    let (mut flips, mut worst) = (0, (0, 0, 0));
    let [signed, positive, running, felt_before] = &mut b.planes;
    let bytes = b
        .closed
        .iter()
        .zip(b.pushing.iter())
        .zip(b.felt.iter())
        .zip(signed.iter_mut().zip(positive.iter_mut()))
        .zip(running.iter_mut().zip(felt_before.iter_mut()));
    for (byte, ((((&closed, &pushing), &felt), (signed, positive)), (running, felt_before))) in bytes.enumerate() {
        let tracked = closed | *signed;
        let changed = *signed & (pushing ^ *positive);
        let flip = changed & (felt | *felt_before);
        let reset = tracked & !changed;
        let mut visit = flip | *running;
        while visit != 0 {
            let l = visit.trailing_zeros() as usize;
            let bit = 1u8 << l;
            visit &= !bit;
            let q = 8 * byte + l;
            let run = &mut b.run[q];
            if flip & bit != 0 {
                *run += 1;
            } else if reset & bit != 0 {
                *run = 0;
            }
            *running = if *run > 0 { *running | bit } else { *running & !bit };
            if *run > worst.2 {
                worst = (pairs[q].0 as usize, pairs[q].1 as usize, *run);
            }
        }
        flips += flip.count_ones() as usize;
        *positive = (pushing & tracked) | (*positive & !tracked);
        *felt_before = (felt & tracked) | (*felt_before & !tracked);
        *signed = tracked;
    }
    (b.stats.flips, b.stats.worst_run) = (flips, worst);
}
