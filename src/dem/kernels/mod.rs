//! The dipole pair loops, written for the vector units.
//!
//! Each pair is evaluated once (half list, j > i): its force is added to i and subtracted
//! from j, so Newton's third law holds exactly. The pairs are split into a fixed number of
//! blocks ([`half_blocks`](crate::dem::neighbor::blocks::half_blocks): from the machine's cores, never from the thread count); each block
//! adds into its own buffer in list order, and the buffers are summed in block order. The
//! result is therefore the same bit for bit whatever the number of threads.
//!
//! Inside a row the pairs go side by side in vector lanes, on the instruction set the system
//! runs ([`crate::dem::isa::Isa`], at most the CPU's best). The fixed-moment loops in a walled
//! box have explicit-vector forms, and the AVX-512 list loop also runs periodic boxes (the
//! minimum image in its vectors); the other loops of periodic boxes and the mutual model take
//! the portable loops (`LANES` pairs on whole arrays, which the compiler vectorises), compiled
//! for that instruction set. The inverse powers of r come from:
//! - AVX-512F: `vrsqrt14pd` refined by two Newton steps (relative error about 2⁻⁵², a few
//!   ulp), in the explicit-vector loops and in the portable loops compiled for AVX-512;
//! - AVX2 with FMA: the explicit-vector loops form 1/r⁵ as (1/r²)³·√r² from a correctly
//!   rounded division and a correctly rounded square root (AVX2 has no double-precision
//!   reciprocal root); the portable loops take 1/r as `1.0 / r2.sqrt()`, a correctly rounded
//!   root and then a correctly rounded division;
//! - anything else: the portable loops with that same `1.0 / r2.sqrt()`.
//!
//! The paths differ by round-off only; tests hold each within 16ε·n·F_touch of a plain
//! double loop over the pair force.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
#[cfg(target_arch = "x86_64")]
mod corrected_avx512;
mod portable;
mod rows4;
mod sums;
#[cfg(test)]
mod tests;

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::transpose4;
#[cfg(target_arch = "x86_64")]
use avx2::*;
#[cfg(target_arch = "x86_64")]
use avx512::*;
pub(crate) use portable::reduce;
use portable::*;
pub use rows4::*;
pub use sums::*;

use crate::dem::isa::Isa;
use crate::dem::model::dipole::MU0_4PI;
use crate::dem::model::particles::Vec3;
use crate::dem::neighbor::{NeighborList, PruneMode};

const LANES: usize = 8;

/// A per-particle accumulator: x, y, z and a pad that keeps each 32 bytes wide.
pub type Acc = [f64; 4];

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
    /// The instruction set to run (at most [`Isa::best`]; a wider one runs the best).
    pub isa: Isa,
    /// The corrected pair model, added by the loop itself to the pairs within its r_out: only
    /// where [`parallel_list_fuses_correction`] says the loop can, and its r_out within the
    /// cutoff (`None`: point dipoles, or the caller adds the corrections itself).
    pub corrected: Option<&'a crate::dem::model::pair_correction::CorrectedPairs>,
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
    /// As [`Parallel::isa`].
    pub isa: Isa,
}

/// The rows of a pair loop: a half neighbour list, or all pairs of n particles.
#[derive(Clone, Copy)]
pub enum Rows<'a> {
    List(&'a crate::dem::neighbor::Csr),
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
    /// visiting order ([`crate::dem::neighbor::NeighborList::visit`]), not particle order.
    pub full: bool,
    /// The pruned rows of this part's block (half list rows only).
    pub prune: Prune<'a>,
}

/// What a part does with its block's pruned rows ([`crate::dem::neighbor::PrunedRows`]): only the
/// AVX2 list loop reads or writes them ([`parallel_list_prunes`]); the other loops read the
/// listed rows whatever this says.
#[derive(Clone, Copy)]
pub enum Prune<'a> {
    Off,
    /// Read the pruned rows instead of the listed ones.
    Read(&'a crate::dem::neighbor::PrunedBlock),
    /// Read the listed rows, and write their pairs with r² below the bound (m²) to the pruned
    /// rows with this stamp.
    Write(&'a crate::dem::neighbor::PrunedBlock, f64, u64),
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
        /// Runs the part compiled for the instruction set of its loop (`isa`, at most the
        /// CPU's best): the portable loop, with AVX-512's reciprocal square root on AVX-512.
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
                match $k.isa.at_most_best() {
                    // SAFETY: the CPU has the features `wide` was compiled for (`Isa::best`).
                    Isa::Avx512 => return unsafe { wide(periodic, full, $k, $part, $($arg),*) },
                    // SAFETY: as above, for `mid`.
                    Isa::Avx2 => return unsafe { mid(periodic, full, $k, $part, $($arg),*) },
                    Isa::Portable => {}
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

/// The vector loop [`parallel_block`] runs (`None`: the portable loops), for `isa` or the
/// CPU's best if that is narrower: in walled boxes any of them; in periodic boxes the AVX-512
/// list loop alone (`list`: the part's rows are a neighbour list), which puts each separation
/// to its minimum image itself.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
enum Vector {
    Avx512,
    Avx2,
}

#[cfg(target_arch = "x86_64")]
fn vector_for(isa: Isa, period: Vec3, list: bool) -> Option<Vector> {
    let walled = period.iter().all(|&l| l == 0.0);
    match isa.at_most_best() {
        Isa::Avx512 if walled || list => Some(Vector::Avx512),
        Isa::Avx2 if walled => Some(Vector::Avx2),
        _ => None,
    }
}

/// Whether [`parallel_block`] over list rows for `isa` in a box with the `period` given reads the
/// interleaved rows [`Parallel::xyzm`] alone (a vector list loop runs), so that the arrays x,
/// y, z and m may be left empty.
pub fn parallel_list_reads_rows_only(isa: Isa, period: Vec3) -> bool {
    #[cfg(target_arch = "x86_64")]
    return vector_for(isa, period, true).is_some();
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (isa, period);
        false
    }
}

/// Whether [`parallel_block`] over half list rows for `isa` in a box with the `period` given reads and
/// writes the pruned rows its parts carry ([`Prune`]): the AVX2 list loop does.
pub fn parallel_list_prunes(isa: Isa, period: Vec3) -> bool {
    #[cfg(target_arch = "x86_64")]
    return matches!(vector_for(isa, period, true), Some(Vector::Avx2));
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (isa, period);
        false
    }
}

/// Whether [`parallel_block`] over list rows for `isa` in a box with the `period` given adds the
/// corrected pair model ([`Parallel::corrected`]) itself: the AVX-512 list loop does.
pub fn parallel_list_fuses_correction(isa: Isa, period: Vec3) -> bool {
    #[cfg(target_arch = "x86_64")]
    return matches!(vector_for(isa, period, true), Some(Vector::Avx512));
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (isa, period);
        false
    }
}

/// The fixed parallel-moment pair loop over a part, adding into `buf`.
pub fn parallel_block(k: &Parallel, part: &Part, buf: &mut [Acc]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(vector) = vector_for(k.isa, k.period, matches!(part.rows, Rows::List(_))) {
        let z = along_z(k.e);
        let periodic = k.period.iter().any(|&l| l > 0.0);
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
        // The same with the (periodic) instances of the AVX-512 list loops.
        macro_rules! pick_fzp {
            ($f:ident, $($a:expr),*) => {
                match (part.full, z, periodic) {
                    (true, true, true) => $f::<true, true, true>($($a),*),
                    (true, false, true) => $f::<true, false, true>($($a),*),
                    (false, true, true) => $f::<false, true, true>($($a),*),
                    (false, false, true) => $f::<false, false, true>($($a),*),
                    (true, true, false) => $f::<true, true, false>($($a),*),
                    (true, false, false) => $f::<true, false, false>($($a),*),
                    (false, true, false) => $f::<false, true, false>($($a),*),
                    (false, false, false) => $f::<false, false, false>($($a),*),
                }
            };
        }
        return match (vector, part.rows) {
            // SAFETY: the CPU has AVX-512F (`vector_for`; all-pair rows: walled boxes only).
            (Vector::Avx512, Rows::All(n)) => unsafe { pick_fz!(parallel_all_avx512, k, part, n, buf) },
            // SAFETY: the CPU has AVX-512F (`vector_for`).
            (Vector::Avx512, Rows::List(list)) if k.corrected.is_some() => unsafe {
                pick_fzp!(parallel_list_avx512_corrected, k, part, list, buf)
            },
            // SAFETY: as above.
            (Vector::Avx512, Rows::List(list)) => unsafe { pick_fzp!(parallel_list_avx512_plain, k, part, list, buf) },
            // SAFETY: the CPU has AVX2 and FMA (`vector_for`; walled boxes only).
            (Vector::Avx2, Rows::All(n)) => unsafe { pick_fz!(parallel_all_avx2, k, part, n, buf) },
            // SAFETY: as above.
            (Vector::Avx2, Rows::List(list)) => unsafe { pick_fz!(parallel_list_avx2, k, part, list, buf) },
        };
    }
    assert!(k.corrected.is_none(), "only the AVX-512 list loop adds the corrected pair model");
    let n = k.xyzm.len();
    assert!(k.x.len() == n && k.y.len() == n && k.z.len() == n && k.m.len() == n, "the portable loops read x, y, z and m");
    parallel_block_any(k, part, buf)
}

variants!(parallel_block_any, parallel_block_impl, (k: &Parallel, part: &Part, buf: &mut [Acc]));
variants!(general_block, general_block_impl, (k: &General, part: &Part, field: bool, buf: &mut [Acc]));

/// The rows the dipole pair loops of `list` visit for `n` particles: the list, or all pairs.
pub fn rows(list: &NeighborList, n: usize) -> Rows<'_> {
    if list.cutoff.is_some() { Rows::List(&list.dipole) } else { Rows::All(n) }
}

/// Run a dipole pair loop over the rows of `list` into `out` (one entry per particle): `work`
/// computes one part into its buffer ([`Part`]), in position space: its inputs in visiting
/// order ([`NeighborList::to_positions`]). Half rows go through [`blocked_sum`], full rows
/// through [`gathered`]; both give the same result whatever the number of threads.
pub fn pair_loop(list: &NeighborList, bufs: &mut BlockBufs, out: &mut [[f64; 3]], work: impl Fn(&Part, &mut [Acc]) + Sync) {
    pair_loop_pruned(list, bufs, out, PruneMode::Off, work, None);
}

/// [`pair_loop`] whose parts carry `mode` for the pruned rows of their blocks
/// ([`NeighborList::prune_mode`]), and with `extra` run once beside the blocks (after them with
/// full rows), as [`blocked_sum`] runs it.
pub fn pair_loop_pruned(
    list: &NeighborList,
    bufs: &mut BlockBufs,
    out: &mut [[f64; 3]],
    mode: PruneMode,
    work: impl Fn(&Part, &mut [Acc]) + Sync,
    extra: Option<&(dyn Fn() + Sync)>,
) {
    let n = out.len();
    let (rows, pairs) = (rows(list, n), list.dipole_pairs(n));
    if list.full {
        let prune = Prune::Off;
        gathered(&list.visit, bufs, out, pairs, |range, buf| work(&Part { rows, range, full: true, prune }, buf));
        extra.into_iter().for_each(|x| x());
    } else {
        let (blocks, visit) = (&list.blocks, &list.visit);
        let prune = |b: usize| match mode {
            PruneMode::Off => Prune::Off,
            PruneMode::Read => Prune::Read(list.pruned_block(b)),
            PruneMode::Write { reach2, stamp, .. } => Prune::Write(list.pruned_block(b), reach2, stamp),
        };
        let work = |b: usize, range, buf: &mut [Acc]| work(&Part { rows, range, full: false, prune: prune(b) }, buf);
        blocked_sum(blocks, visit, bufs, out, pairs, work, extra);
    }
}
