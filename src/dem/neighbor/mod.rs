//! Neighbour lists: a cell list builds a Verlet list of radius r_c + skin, rebuilt only when
//! some particle has moved more than skin/2 since the last build (then no pair inside r_c can
//! be missing from the list).
//!
//! Both lists are *half* (each pair once): the pair loops add a pair's force to one sphere and
//! subtract it from the other ([`crate::dem::kernels`]). The dipole list lives in *position* space:
//! its rows and entries are positions in the cell order of the last build
//! ([`NeighborList::visit`]), each row holding later positions only (or, with full rows from
//! [`crate::dem::neighbor::blocks::FULL_FROM`] spheres on, every other), so a row's neighbours are near it in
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

pub mod blocks;
#[cfg(target_arch = "x86_64")]
mod build_x86;
mod cells;
pub mod placing;
mod rows;
#[cfg(test)]
mod tests;

#[cfg(target_arch = "x86_64")]
pub(crate) use build_x86::COMPRESS4;
#[cfg(target_arch = "x86_64")]
use build_x86::*;
use cells::*;
pub use rows::*;

use crate::dem::isa::Isa;

use crate::dem::model::particles::{Faces, Particles, SimBox};
use std::sync::{Mutex, MutexGuard};

/// The contact pass's work per candidate in dipole pairs, for the blocks' lead
/// ([`NeighborList::set_contact_lead`]): on the paper's start at 4 d, 506 candidates take
/// about 6.5 µs on one thread for their rows, forces, states and statistics, and about 2.6 µs
/// more to sum their forces into the spheres with the drag (`system::contact_sums`); the pair
/// loop takes about 3.2 ns a pair. On the paper's 1000 spheres, 2 cores, leads of 2 to 6 pairs
/// a candidate give the same Verlet step within the noise (66–67 µs); 4 is the middle of that
/// range. Why the pass runs beside the loop: docs/dem-design.md.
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

/// The Verlet lists of a system and the positions they were built at.
#[derive(Clone, Debug)]
pub struct NeighborList {
    /// Dipole cutoff r_c, m (`None`: all pairs, no list).
    pub cutoff: Option<f64>,
    pub skin: f64,
    /// Whether the dipole rows are full (every other position within reach) rather than half
    /// (later positions only); set from N by [`blocks::full_for`].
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
    /// A split of the dipole loop (multiple time stepping, [`crate::dem::system::FarField`]): the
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
    /// The instruction set of the build's row pass and of the pair loops the rows are padded
    /// for ([`pad`]); set with [`Self::set_isa`].
    isa: Isa,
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
            full: blocks::full_for(p.len()),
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
            isa: Isa::best(),
        };
        list.build(p, sbox);
        list
    }

    /// The instruction set the list is built and padded for.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Build for `isa` (at most the CPU's best) from the next build on. The rows are padded for
    /// the instruction set they were built for, so the lists must be rebuilt before the next pair
    /// loop ([`crate::dem::system::System::set_isa`] does).
    pub fn set_isa(&mut self, isa: Isa) {
        self.isa = isa.at_most_best();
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
    /// ([`crate::dem::kernels::parallel_list_prunes`]) and then calls [`Self::after_loop`]. The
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

    /// The pairs those rows hold (each once, padding left out; full rows evaluate each twice).
    pub fn dipole_pairs(&self, n: usize) -> usize {
        match self.cutoff {
            Some(_) if self.full => self.dipole.pairs() / 2,
            Some(_) => self.dipole.pairs(),
            None => n * n.saturating_sub(1) / 2,
        }
    }

    /// The pruned rows of block `b` of the dipole rows.
    pub(crate) fn pruned_block(&self, b: usize) -> &PrunedBlock {
        &self.pruned[b]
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
            Some(_) => blocks::blocks_with_lead(n, |i| self.dipole.start[i + 1] - self.dipole.start[i], lead),
            None => blocks::blocks_with_lead(n, |i| n - i - 1, lead),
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
        let wide = (vector && from_rows && !periodic && self.isa.at_most_best() >= Isa::Avx2).then(|| RowReach {
            dipole2: dipole_reach.map_or(0.0, |r| r * r),
            near_cut,
            skin: self.skin,
            full,
            avx512: self.isa.at_most_best() == Isa::Avx512,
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
        // builds): in a run of the paper's scene at 4 d the rows of a build take 952 µs so
        // against 1171 µs with rayon, 1.2 µs a step.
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
        crate::dem::team::for_each_mut(&mut chunks, body);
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
            let pad = pad(self.isa);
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
