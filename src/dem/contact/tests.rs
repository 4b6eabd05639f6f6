use super::*;
use crate::dem::isa::Isa;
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

/// The paths of the instruction sets this CPU can run, besides the scalar one.
fn vector_paths() -> Vec<Path> {
    Isa::available().into_iter().map(|i| Path::of(i, false)).filter(|&p| p != Path::Scalar).collect()
}

/// Contact states of every kind: unsigned, pushing and pulling before, with runs of 0–4,
/// felt or not on their last step.
fn states_for(candidates: usize) -> ContactStates {
    let mut s = ContactStates::new(candidates);
    for q in 0..candidates {
        s.set(q, ContactState { sign: [0, 1, -1][q % 3], run: (q % 5) as u32, felt: q % 7 < 4 });
    }
    s
}

fn assert_same_states(a: &ContactStates, b: &ContactStates, what: &str) {
    assert_eq!(a.len(), b.len());
    for q in 0..a.len() {
        let (a, b) = (a.get(q), b.get(q));
        assert_eq!((a.sign, a.run, a.felt), (b.sign, b.run, b.felt), "state of candidate {q}, {what}");
    }
}

/// One candidate at a time: a closed or signed candidate as `system::track` takes a wall's
/// state (sign −1 when open or pulling; a change of sign a flip if this step or the last was
/// outside the dead band, else its run kept), an unsigned open one kept, and every
/// candidate's run, a kept one too, weighed for the worst (where `system::track_open` skips
/// an unsigned wall). The planes' eight at a time must give the same states, flips and worst
/// run.
fn track_one(
    state: &mut ContactState,
    (closed, pushing, felt): (bool, bool, bool),
    flips: &mut usize,
    worst: &mut (usize, usize, u32),
    ij: (u32, u32),
) {
    let sign: i8 = if pushing { 1 } else { -1 };
    if closed || state.sign != 0 {
        if state.sign != 0 && sign != state.sign {
            if felt || state.felt {
                state.run += 1;
                *flips += 1;
            }
        } else {
            state.run = 0;
        }
        (state.sign, state.felt) = (sign, felt);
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
        assert_eq!((a.closed(q), a.pushing(q), a.felt(q)), (b.closed(q), b.pushing(q), b.felt(q)), "candidate {q}, {what}");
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
        let laws = [ContactLaw { kn: 200.0, xi: 0.3, no_tension: true }, ContactLaw { kn: 200.0, xi: 0.9, no_tension: false }];
        // No dead band, and one of 1e-5 N, about a fifth of the largest force here (k_n g ≤
        // 200 · 2e-7 N, c vₙ ≤ 2e-4 · 0.2 N).
        let cases = laws.into_iter().flat_map(|l| [(l, None), (l, Some(near))]).flat_map(|(l, d)| [(l, d, 0.0), (l, d, 1e-5)]);
        for (law, dipoles, band) in cases {
            let c = Candidates { x: &x, v: &v, radius: &radius, pairs: &pairs, cu: &cu, dipoles, band };
            let mut plain = CandidateForces::default();
            let mut plain_states = states_for(pairs.len());
            evaluate(Path::Scalar, &law, &c, |_, d| d, &mut plain_states, &mut plain, true);
            // The planes against one candidate at a time.
            let before = states_for(pairs.len());
            let (mut flips, mut worst) = (0, (0, 0, 0));
            for (q, &ij) in pairs.iter().enumerate() {
                let mut one = before.get(q);
                track_one(&mut one, (plain.closed(q), plain.pushing(q), plain.felt(q)), &mut flips, &mut worst, ij);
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
            // In the band on both steps: candidates that change sign and keep their run.
            let kept = (0..pairs.len())
                .filter(|&q| {
                    let (b, a) = (before.get(q), plain_states.get(q));
                    !plain.felt(q) && !b.felt && b.sign != 0 && a.sign != b.sign && a.run == b.run && b.run > 0
                })
                .count();
            assert_eq!(kept > 0, band > 0.0, "{kept} candidates in the band of {band} N kept a run");
            assert!(plain.max_ratio > 0.0 && plain.elastic_energy > 0.0);
            for path in vector_paths() {
                let mut wide = CandidateForces::default();
                let mut states = states_for(pairs.len());
                evaluate(path, &law, &c, |_, d| d, &mut states, &mut wide, true);
                let what = format!("{path:?}, near dipoles {}, band {band} N", dipoles.is_some());
                assert_same_bits(&wide, &plain, pairs.len(), &what);
                assert_same_states(&states, &plain_states, &what);
            }
            if dipoles.is_some() {
                // Exactly the candidates with their bit set have a dipole term.
                let mut bare = CandidateForces::default();
                let mut states = states_for(pairs.len());
                evaluate(Path::Scalar, &law, &Candidates { dipoles: None, ..c }, |_, d| d, &mut states, &mut bare, true);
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
    let c = Candidates { x: &x, v: &v, radius: &radius, pairs: &pairs, cu: &cu, dipoles: None, band: 0.0 };
    // The longest run in the third block and later, on two open candidates (whose state an
    // evaluation keeps): the first of them is the worst.
    let mut probe = CandidateForces::default();
    evaluate(Path::of(Isa::best(), false), &law, &c, |_, d| d, &mut states_for(pairs.len()), &mut probe, true);
    let open: Vec<usize> = (2 * BLOCK..pairs.len()).filter(|&q| !probe.closed(q)).take(2).collect();
    assert_eq!(open.len(), 2, "the case should have open candidates in its third block");
    let mut before = states_for(pairs.len());
    for &q in &open {
        before.set(q, ContactState { sign: 0, run: 40, felt: false });
    }
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let (mut out, mut states) = (CandidateForces::default(), before.clone());
        pool.install(|| evaluate(Path::of(Isa::best(), false), &law, &c, |_, d| d, &mut states, &mut out, true));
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
