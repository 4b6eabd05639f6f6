use super::*;
use crate::dem::isa::Isa;
use crate::dem::model::particles::Particles;

/// A walled 40 µm box of `n` spheres of radii 2–3 µm at pseudo-random places (overlaps
/// allowed: the lists only see centres).
fn spheres(n: usize, seed: u64) -> (Particles, SimBox) {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let l = 40e-6;
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [next() * l, next() * l, next() * l]).collect();
    let radii: Vec<f64> = (0..n).map(|_| 2e-6 + 1e-6 * next()).collect();
    let sbox = SimBox::walled_cube(l);
    (Particles::new(&pos, &radii, 7800.0), sbox)
}

fn lists(p: &Particles, sbox: &SimBox, cutoff: f64, near: Option<f64>, full: bool, isa: Isa, vector: bool) -> NeighborList {
    let mut l = NeighborList::new(p, sbox, Some(cutoff), 0.5e-6, near);
    l.full = full;
    l.set_isa(isa);
    l.build_with(p, sbox, vector);
    l
}

/// The rows (by position, listing positions) as sorted particle pairs (i, j), i < j for
/// half lists (which hold each pair once, either way round).
fn pairs(l: &NeighborList, c: &Csr, n: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for r in 0..n {
        let i = l.particle(r);
        for &e in c.row(r) {
            let j = l.particle(e as usize);
            if j != i {
                out.push(if l.full { (i, j) } else { (i.min(j), i.max(j)) });
            }
        }
        // Half rows reach later positions only, which the blocked sums rely on.
        assert!(l.full || c.row(r).iter().all(|&e| e as usize >= r), "row {r}");
    }
    out.sort_unstable();
    out
}

/// For every instruction set the CPU has, the vector row pass (AVX2's or AVX-512's) and the
/// scalar loops build the same lists, entry for entry, half and full, with and without a
/// split loop's near radius; and the dipole and contact lists hold exactly the pairs within
/// their reach (checked against every pair), padded to the set's vector width.
#[test]
fn the_lists_hold_every_pair_within_reach_on_every_path() {
    let (p, walled) = spheres(700, 7);
    let n = p.len();
    let skin = 0.5e-6;
    // Periodic on x and z: the scalar loops, minimum images; at 18 µm four cells a side, so
    // the cells two away on either side are one cell.
    let mut periodic = walled;
    periodic.faces = [Faces::Periodic, Faces::Walls, Faces::Periodic];
    // 9 µm: eight cells a side, contacts taken from the dipole rows; 4 µm: the contact
    // reach beyond the dipole reach (the scalar loops alone).
    // 14 and 16 µm: cells wider than the contact reach, so the vector path takes the two
    // half rows in their own passes.
    let cases = [
        (&walled, 9e-6, None),
        (&walled, 9e-6, Some(7e-6)),
        (&walled, 14e-6, None),
        (&walled, 16e-6, Some(7e-6)),
        (&walled, 4e-6, None),
        (&periodic, 9e-6, None),
        (&periodic, 18e-6, None),
    ];
    for (isa, (sbox, cutoff, near)) in Isa::available().into_iter().flat_map(|i| cases.map(|c| (i, c))) {
        for full in [false, true] {
            let a = lists(&p, sbox, cutoff, near, full, isa, true);
            let b = lists(&p, sbox, cutoff, near, full, isa, false);
            assert_eq!(a.isa(), isa);
            assert_eq!((&a.dipole.start, &a.dipole.j, a.dipole.real), (&b.dipole.start, &b.dipole.j, b.dipole.real));
            assert_eq!((&a.contact, &a.walls, &a.blocks, &a.visit), (&b.contact, &b.walls, &b.blocks, &b.visit));
            let within = |r: f64, i: usize, j: usize| {
                let d2: f64 = (0..3).map(|k| sbox.wrap_delta(k, p.x[k][i] - p.x[k][j]).powi(2)).sum();
                d2 < r * r
            };
            let expect = |reach: &dyn Fn(usize, usize) -> f64| {
                let mut v = Vec::new();
                for i in 0..n {
                    for j in 0..n {
                        if j != i && (full || j > i) && within(reach(i, j), i, j) {
                            v.push((i, j));
                        }
                    }
                }
                v
            };
            assert_eq!(pairs(&a, &a.dipole, n), expect(&|_, _| cutoff + skin), "dipole rows, {isa}, near {near:?}, full {full}");
            let touch = |i: usize, j: usize| (p.radius[i] + p.radius[j]).max(near.unwrap_or(0.0)) + skin;
            let contacts: Vec<(usize, usize)> = expect(&touch).into_iter().filter(|&(i, j)| j > i).collect();
            let listed: Vec<(usize, usize)> = a.contact.iter().map(|&(i, j)| (i as usize, j as usize)).collect();
            assert_eq!(listed, contacts, "contact candidates, {isa}, near {near:?}, full {full}");
            // Every row is padded to the vector width.
            assert!((0..n).all(|r| a.dipole.row(r).len().is_multiple_of(pad(isa))));
        }
    }
}

/// The paper's start at 4 diameters, 400 spheres (its density): the pruned rows, written by
/// a loop that prunes, hold exactly the listed pairs within r_c + prune skin at the
/// positions of that loop (the kernel's r² expression, so the same bits decide), in list
/// order and padded as the list; on the steps after, the loops read them while no sphere
/// has moved half the prune skin, and their forces are the listed rows' to round-off.
#[test]
fn pruned_rows_hold_the_pairs_within_the_prune_reach() {
    use crate::dem::integrate::{Integrator, VelocityVerlet};
    use crate::dem::system::ForceTerms;
    if !Isa::available().contains(&Isa::Avx2) {
        // Only the AVX2 list loop writes pruned rows, and this CPU cannot run it.
        return;
    }
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
    let sc = crate::dem::bench::with_cutoff(&crate::dem::scene::Scene::read(path).unwrap(), Some(4.0));
    let sc = crate::dem::bench::scaled(&sc, 400);
    let mut sys = crate::dem::run::build(&sc, None).unwrap();
    sys.set_isa(Isa::Avx2);
    assert!(crate::dem::kernels::parallel_list_prunes(sys.isa(), [0.0; 3]));
    let terms = ForceTerms { drag: true, contact_damping: true };
    let n = sys.p.len();
    let rc = sys.list.cutoff.unwrap();
    assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }), "a new list prunes first");
    sys.compute_forces(terms).unwrap();
    assert_eq!((sys.list.prunes(), sys.list.pruned_valid), (1, true));
    assert_eq!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
    let reach2 = (rc + sys.list.prune_skin).powi(2);
    let l = &sys.list;
    let at = |q: usize, k: usize| sys.p.x[k][l.visit[q] as usize];
    let mut real = 0;
    for (block, rows) in l.blocks.iter().zip(&l.pruned) {
        let rows = rows.lock();
        assert_eq!(rows.start.len(), block.len() + 1);
        let mut block_real = 0;
        for (r, q) in block.clone().enumerate() {
            let d2 = |u: usize| {
                let (dx, dy, dz) = (at(q, 0) - at(u, 0), at(q, 1) - at(u, 1), at(q, 2) - at(u, 2));
                dz.mul_add(dz, dy.mul_add(dy, dx * dx))
            };
            let expect: Vec<u32> =
                l.dipole.row(q).iter().copied().filter(|&u| u as usize != q && d2(u as usize) < reach2).collect();
            let got = &rows.j[rows.start[r] as usize..rows.start[r + 1] as usize];
            assert!(got.len().is_multiple_of(pad(Isa::Avx2)), "row {q} padded");
            assert_eq!(&got[..expect.len()], &expect[..], "row {q}");
            assert!(got[expect.len()..].iter().all(|&u| u as usize == q), "row {q} padded with itself");
            block_real += expect.len();
        }
        assert_eq!(rows.real, block_real);
        real += block_real;
    }
    assert_eq!(l.pairs_visited(n, PruneMode::Read), real);
    assert!(real < l.dipole_pairs(n), "the prune skin leaves out some listed pairs");
    // Steps while the pruned rows hold: forces against the listed rows at the same state.
    let f_touch = crate::dem::bench::touching_force(&sys);
    let row_max = (0..n).map(|q| sys.list.dipole.row(q).len()).max().unwrap();
    let mut reads = 0;
    for _ in 0..200 {
        VelocityVerlet.step(&mut sys, sc.dt).unwrap();
        let before = (sys.list.builds, sys.list.prunes());
        if sys.list.prune_mode(&sys.p, &sys.sbox) != PruneMode::Read {
            continue;
        }
        let mut listed = sys.clone();
        listed.list.prune_skin = 0.0;
        let mut pruned = sys.clone();
        pruned.compute_forces(terms).unwrap();
        listed.compute_forces(terms).unwrap();
        assert_eq!((pruned.list.builds, pruned.list.prunes()), before, "read, not written");
        // The two sums hold the same pairs, in another order and lanes: each of a
        // sphere's at most 2·row_max terms (|F| ≤ the touching force) rounded in both.
        let tol = 4.0 * f64::EPSILON * (2 * row_max) as f64 * f_touch;
        for (a, b) in pruned.f.iter().zip(&listed.f) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= tol, "{a:?} against {b:?} (tolerance {tol:e} N)");
            }
        }
        reads += 1;
    }
    assert!(reads > 100 && sys.list.prunes() > 2, "{reads} steps read pruned rows, {} prunes", sys.list.prunes());
    // A move of more than half the prune skin (less than half the skin) prunes again, after
    // a prune read PRUNE_MIN_READS times; a rebuild too.
    sys.rebuild_lists();
    for _ in 0..=PRUNE_MIN_READS {
        sys.compute_forces(terms).unwrap();
    }
    sys.p.x[0][0] += 0.6 * sys.list.prune_skin;
    assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }));
    sys.compute_forces(terms).unwrap();
    assert_eq!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
    // Reads are held to the skin the rows were written with, not to a wider one set since.
    let skin = sys.list.prune_skin;
    sys.list.prune_skin = 2.0 * skin;
    sys.p.x[1][0] += 0.6 * skin;
    assert_ne!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Read);
    sys.list.prune_skin = skin;
    sys.rebuild_lists();
    assert!(matches!(sys.list.prune_mode(&sys.p, &sys.sbox), PruneMode::Write { .. }));
    // No pruning with full rows, all pairs or a periodic box.
    let mut full = sys.clone();
    full.list.full = true;
    full.rebuild_lists();
    assert_eq!(full.list.prune_mode(&full.p, &full.sbox), PruneMode::Off);
    let mut periodic = sys.sbox;
    periodic.faces[0] = Faces::Periodic;
    assert_eq!(sys.list.prune_mode(&sys.p, &periodic), PruneMode::Off);
    let all = crate::dem::run::build(&crate::dem::bench::with_cutoff(&sc, None), None).unwrap();
    assert_eq!(all.list.prune_mode(&all.p, &all.sbox), PruneMode::Off);
    // Moves of 0.6 prune skins between loops (long steps): a prune goes stale unread, so the
    // loops rest from pruning for PRUNE_REST calls, then prune again.
    let mut modes = Vec::new();
    for c in 0..2 * PRUNE_REST as usize + 6 {
        sys.p.x[0][0] += if c % 2 == 0 { 0.6 } else { -0.6 } * sys.list.prune_skin;
        modes.push(sys.list.prune_mode(&sys.p, &sys.sbox));
        sys.compute_forces(terms).unwrap();
    }
    let writes: Vec<usize> = (0..modes.len()).filter(|&c| matches!(modes[c], PruneMode::Write { .. })).collect();
    let rest = PRUNE_REST as usize;
    assert_eq!(writes, [0, rest + 2, 2 * rest + 4], "prunes at {writes:?}");
    assert!(modes.iter().all(|m| *m != PruneMode::Read), "nothing left to read");
}
