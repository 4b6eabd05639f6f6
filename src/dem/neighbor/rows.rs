use super::*;
use crate::dem::isa::Isa;

/// A list in compressed rows: the neighbours of i are `j[start[i]..start[i + 1]]`, each row
/// padded with i itself to a multiple of [`pad`]`()` entries (the pair loops skip r = 0).
#[derive(Clone, Debug, Default)]
pub struct Csr {
    pub start: Vec<usize>,
    pub j: Vec<u32>,
    /// Entries that are real pairs (without the padding).
    pub real: usize,
}

/// Row length multiple of a dipole list built for `isa`: the vector width of its list loop,
/// 8 for AVX-512, 4 otherwise (the AVX2 loop takes quads; the portable loop any length).
/// Padding to 8 on AVX2 would leave 11 % of the list's entries empty at a 4-diameter cutoff on
/// the paper's start, against 5 % with 4.
pub fn pad(isa: Isa) -> usize {
    if isa.at_most_best() == Isa::Avx512 { 8 } else { 4 }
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
/// When a prune's rows go stale after fewer reads (long steps: the implicit and adaptive
/// integrators move spheres by a good part of the prune skin each step), the loops read the
/// listed rows for the next [`PRUNE_REST`] calls, then prune again to see.
pub const PRUNE_MIN_READS: u32 = 2;

/// Loops over the listed rows after a prune that was read fewer than [`PRUNE_MIN_READS`] times.
pub const PRUNE_REST: u32 = 64;
