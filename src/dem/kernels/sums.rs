use super::*;

/// Below this many pair evaluations a pair loop runs its blocks on the calling thread, from it
/// on over the cores with [`crate::dem::team`] (whose helpers spin between the loops of a run;
/// rayon's sleep, and with them 31k pairs run slower on two threads than on one). On the
/// paper's 1000 spheres, 2 cores, the force evaluation at 31k pairs takes 80 µs on two threads
/// against 102 µs on one. The blocks and their order are the same either way.
pub const PARALLEL_PAIRS: usize = 20_000;
/// Rows per piece of a full loop: only the grain of the parallel split (any split gives the
/// same sums, each row being summed by one piece in its own order).
pub(super) const FULL_GRAIN: usize = 256;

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
    crate::dem::team::for_each_mut_if(pairs >= PARALLEL_PAIRS, &mut pieces, one);
    for (b, &i) in buf.iter().zip(order) {
        out[i as usize] = [b[0], b[1], b[2]];
    }
}

/// Entries per piece of the parallel sum of [`blocked_sum`]'s buffers.
pub(super) const SUM_GRAIN: usize = 512;

/// Below this many entries [`blocked_sum`] sums its buffers on the calling thread, in one pass
/// that writes each sum straight to its particle, instead of in pieces over the team and a
/// copy after. On the paper's 1000 spheres (4-diameter cutoff, 2 blocks, 2 cores) a Verlet
/// step takes about 70 µs this way against 74.5 µs over the team: two pieces (512 and 488
/// entries) cost a fork–join (3.0 µs) and a second pass over the first buffer. At 3000
/// spheres the two are the same within the noise; from 4096 entries on the sum goes over the
/// team, where its buffers are O(n) a block.
pub const SERIAL_SUM_BELOW: usize = 4096;

/// Entry q's sum over the blocks in block order: the first buffer's entry `first`, then each
/// later block's entry (with that block's first row) while the block reaches q, which is
/// zeroed as it is read. The same additions in the same order whichever pass calls it.
#[inline(always)]
pub(super) fn sum_at<'a>(q: usize, first: &Acc, later: impl Iterator<Item = (&'a mut Acc, usize)>) -> Vec3 {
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
    pub(super) bufs: Vec<Rows4>,
    /// Per buffer: zeros from this entry on (`usize::MAX`: nothing known).
    pub(super) zero_from: Vec<usize>,
}

/// Run `work` on every block (its index, its rows), each into its own buffer, then sum the
/// buffers in block order and write the sums to `out` (length n, by particle: position q
/// holds particle `visit[q]`): below [`SERIAL_SUM_BELOW`] entries, or when the blocks ran on
/// the caller, in one pass on the caller; else into the first buffer in pieces over the team,
/// copied after. A block of rows a..b only touches entries ≥ a (half lists have u > q), so
/// only those are cleared and summed. The sum and the copy leave every entry they read at
/// zero, so a buffer is cleared only where the previous loop's sum did not zero it (a block
/// that starts earlier than that buffer's block did then), instead of a pass over every buffer
/// before each loop (at the paper's 1000 spheres a step takes the same time either way: the
/// sum's writes cost what that pass does). `pairs` (the loop's size) decides
/// whether the blocks run in parallel ([`PARALLEL_PAIRS`]); the result is the same bit for
/// bit. `extra`, if given, runs once as one more task beside the blocks (after the last
/// block's index: with two threads, on the caller's share, which [`blocks_with_lead`](crate::dem::neighbor::blocks::blocks_with_lead) can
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
    crate::dem::team::for_each_mut_then(pairs >= PARALLEL_PAIRS, bufs, one, extra);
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
        crate::dem::team::for_each_mut(&mut pieces, |c, (piece, others)| sum(c * SUM_GRAIN, piece, others));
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
