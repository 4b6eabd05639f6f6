/// Number of blocks the half-row pair loop is split into (full rows, [`FULL_FROM`] on, have
/// none): 2 on a machine whose process may use at most 2 cores, 4 on larger ones
/// (`std::thread::available_parallelism` when first asked, then kept), whatever n and never
/// from the thread count, so on one machine the results are the same bit for bit whatever the
/// number of threads; across machines the count, like the vector width, changes them by
/// round-off only. Each block clears and sums a buffer of the positions from its first row
/// on, so a block costs O(n) memory traffic; 4 share out evenly over 4 threads, 2 over 2.
///
/// A 2-core machine runs 2 because a block fewer a thread is one buffer less to clear, fill
/// and sum: on the paper's 1000 spheres at a 4-diameter cutoff, 2 cores, a Verlet step takes
/// 65–66 µs with 2 blocks against 68–70 µs with 4, and at 6 and 8 d and 3000 spheres 2 are the
/// same or a little shorter. Many small blocks cost more: against one block per 128 spheres,
/// 4 blocks make a step 3.9 µs shorter at 4 d, 7.4 µs at 6 d and 173 µs at 7000 spheres (6 d).
/// A count that the threads do not divide (3 blocks on 2 cores) leaves one core idle while the
/// other runs its second block. `mrbench bench dem` times the step at these cutoffs and sizes.
pub fn half_blocks() -> usize {
    static BLOCKS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *BLOCKS.get_or_init(|| blocks_for_cores(std::thread::available_parallelism().map_or(1, |c| c.get())))
}

/// [`half_blocks`] for a machine with `cores` cores.
pub(crate) fn blocks_for_cores(cores: usize) -> usize {
    if cores <= 2 { 2 } else { 4 }
}

/// Split rows 0..n into at most [`half_blocks`] consecutive ranges of about equal work
/// (`work(i)` pairs in row i).
#[cfg(test)]
pub fn blocks_by_work(n: usize, work: impl Fn(usize) -> usize) -> Vec<std::ops::Range<usize>> {
    blocks_with_lead(n, work, 0)
}

/// Rows 0..n in at most [`half_blocks`] consecutive ranges of about equal work (`work(i)` pairs
/// in row i), the even blocks (0, 2, …) `lead` pairs lighter, all together, than the odd ones:
/// room on the calling thread, which runs the even blocks of two ([`crate::dem::team`] deals the
/// tasks out in turn), for a task that [`blocked_sum`](crate::dem::kernels::blocked_sum) runs
/// beside them. The blocks depend on the counts alone, not on the threads.
pub fn blocks_with_lead(n: usize, work: impl Fn(usize) -> usize, lead: usize) -> Vec<std::ops::Range<usize>> {
    blocks_of(half_blocks(), n, work, lead)
}

/// [`blocks_with_lead`] into `nb` blocks.
pub(crate) fn blocks_of(nb: usize, n: usize, work: impl Fn(usize) -> usize, lead: usize) -> Vec<std::ops::Range<usize>> {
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

/// From this many particles on, the pair loops use *full* rows (each pair seen from both
/// ends, nothing written to j, [`gathered`](crate::dem::kernels::gathered)) instead of half rows and per-block buffers
/// ([`blocked_sum`](crate::dem::kernels::blocked_sum)), whose buffers cost O(N) memory traffic per block. With rows in position
/// space and [`half_blocks`] blocks, half rows are faster at every size `mrbench bench dem`
/// runs (the paper's density, 6-diameter cutoff, 2 cores): a Verlet step takes 1.84 ms against
/// 2.65 ms with full rows at 10 000 spheres and 21.2 against 30.3 ms at 100 000. Full rows
/// remain for larger systems, where the half loop's blocks (at most 4) use at most 4 threads
/// and full rows split over any number; that side is not measured (the bench host has 2
/// cores). Chosen from N alone, so results stay independent of the thread count.
pub const FULL_FROM: usize = 131_072;

/// Whether a system of `n` particles uses full rows ([`FULL_FROM`]).
pub fn full_for(n: usize) -> bool {
    n >= FULL_FROM
}
