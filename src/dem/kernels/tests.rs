use super::*;
use crate::dem::neighbor::blocks::*;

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
