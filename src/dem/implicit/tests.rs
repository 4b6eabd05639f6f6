use super::*;

/// Two spheres pushed into each other along x with no other force: backward Euler on
/// γ ġ = −2k g gives g₁ = g₀/(1 + 2k h/γ) exactly, for any h.
#[test]
fn a_pressed_pair_relaxes_as_backward_euler() {
    for h_over in [0.1, 1.0, 100.0, 1e6] {
        let (gamma, kn) = (1.2e-5, 200.0);
        let h = h_over * gamma / kn;
        let d = [gamma / h; 2];
        let fe = [[0.0; 3]; 2];
        let pairs = [PairGap { i: 0, j: 1, n: [1.0, 0.0, 0.0], g0: 1e-7 }];
        let pb = Problem { d: &d, fe: &fe, pairs: &pairs, walls: &[], kn, matrix_id: 0 };
        let mut u = [[0.0; 3]; 2];
        let info = solve(&pb, &mut u, &ContactSolveParams::default(), &mut Workspace::default()).unwrap();
        let g1 = pairs[0].gap(&u);
        // The answer minimises Φ: a small move any way raises it.
        let phi = pb.energy(&u);
        for (s, k) in [(0, 0), (0, 1), (1, 0), (1, 2)] {
            for e in [1e-12, -1e-12] {
                let mut w = u;
                w[s][k] += e;
                assert!(pb.energy(&w) >= phi, "h = {h_over} γ/k: Φ falls along sphere {s}, axis {k}");
            }
        }
        let want = 1e-7 / (1.0 + 2.0 * kn * h / gamma);
        assert!((g1 - want).abs() <= 1e-12 * 1e-7, "h = {h_over} γ/k: {g1} against {want} ({info:?})");
        // Symmetric to the round-off of a solve with condition (D + 2k)/D.
        let cond = (d[0] + 2.0 * kn) / d[0];
        let asym = (u[0][0] + u[1][0]).abs();
        assert!(u[0][1] == 0.0 && u[0][2] == 0.0 && asym <= 4.0 * cond * f64::EPSILON * u[0][0].abs(), "{u:?}");
    }
}

/// Spheres 0–1–2 pressed into a chain, 3 pressed onto a wall, 4 free, 5–6 pressed into a
/// pair: three parts and a free sphere. Solved together, over any number of threads, each
/// part's displacement is bit for bit its own problem's solved alone; the whole residual
/// (taken here from scratch) meets the tolerance the solve reports.
#[test]
fn the_parts_are_solved_as_their_own_problems() {
    let (gamma, kn, h) = (1.2e-5, 200.0, 1e-6);
    let d = [gamma / h; 7];
    let fe: Vec<Vec3> = (0..7).map(|i| [1e-7 * i as f64, -2e-7, 3e-7 * (i % 3) as f64]).collect();
    let pair = |i, j, g0| PairGap { i, j, n: [1.0, 0.0, 0.0], g0 };
    let pairs = [pair(1, 0, 1e-7), pair(2, 1, 2e-7), pair(6, 5, 5e-8)];
    let walls = [WallGap { i: 3, k: 2, s: 1.0, g0: 1e-7 }];
    let pb = Problem { d: &d, fe: &fe, pairs: &pairs, walls: &walls, kn, matrix_id: 0 };
    let params = ContactSolveParams::default();
    let solve_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut u = vec![[0.0; 3]; 7];
        let info = pool.install(|| solve(&pb, &mut u, &params, &mut Workspace::default())).unwrap();
        (u, info)
    };
    let (u, info) = solve_on(1);
    for threads in [2, 4] {
        assert_eq!(solve_on(threads).0, u, "{threads} threads");
    }
    assert_eq!(Partition::new(&pb).counts(), (3, 1));
    // Each part alone, in its own numbering.
    let alone = |spheres: &[usize], pairs: &[PairGap], walls: &[WallGap]| {
        let (d, fe): (Vec<f64>, Vec<Vec3>) = spheres.iter().map(|&s| (pb.d[s], pb.fe[s])).unzip();
        let sub = Problem { d: &d, fe: &fe, pairs, walls, kn, matrix_id: 0 };
        let mut v = vec![[0.0; 3]; spheres.len()];
        solve_connected(&sub, &mut v, &params, &mut PartWork::default()).unwrap();
        for (&s, x) in spheres.iter().zip(&v) {
            assert_eq!(u[s], *x, "sphere {s}");
        }
    };
    alone(&[0, 1, 2], &[pair(1, 0, 1e-7), pair(2, 1, 2e-7)], &[]);
    alone(&[3], &[], &[WallGap { i: 0, ..walls[0] }]);
    alone(&[5, 6], &[pair(1, 0, 5e-8)], &[]);
    assert_eq!(u[4], [fe[4][0] / d[4], fe[4][1] / d[4], fe[4][2] / d[4]]);
    // The whole residual from scratch, and the bound of the whole problem.
    let (mut r, mut ap, mut aw) = (Vec::new(), Vec::new(), Vec::new());
    let fc2 = pb.residual(&u, &mut r, &mut ap, &mut aw);
    let whole = norm(&r);
    // The same residual per sphere (the same operations in the same order); its 21 squares
    // summed in another order, and each part's root squared again: a few ulp.
    assert!((whole - info.residual_n).abs() <= 32.0 * f64::EPSILON * whole, "{whole:e} against {info:?}");
    assert!(whole <= params.rel_tol * (norm(pb.fe) + fc2.sqrt()) && info.active == ap.len() + aw.len(), "{info:?}");
    // A part that fails is named.
    let none = ContactSolveParams { max_newton: 0, ..params };
    let err = solve(&pb, &mut [[0.0; 3]; 7], &none, &mut Workspace::default()).unwrap_err();
    assert!(err.why.contains("in a part of 3 spheres linked by contact candidates, the first sphere 0"), "{err}");
}

/// A sphere pulled into a wall by a constant force comes to rest at the overlap F/k_n in
/// one step when the step is long, and a contact that would pull stays open.
#[test]
fn a_wall_holds_a_pulled_sphere_and_never_pulls() {
    let (gamma, kn, f) = (1.2e-5, 200.0, 3e-6);
    let h = 1e3 * gamma / kn;
    let d = [gamma / h];
    let walls = [WallGap { i: 0, k: 2, s: 1.0, g0: -1e-9 }];
    for (force, want_gap) in [(-f, f / kn), (f, 0.0)] {
        let fe = [[0.0, 0.0, force]];
        let pb = Problem { d: &d, fe: &fe, pairs: &[], walls: &walls, kn, matrix_id: 0 };
        let mut u = [[0.0; 3]];
        solve(&pb, &mut u, &ContactSolveParams::default(), &mut Workspace::default()).unwrap();
        let g = walls[0].gap(&u).max(0.0);
        // The exact step (u the z move): D u = F + k max(0, g0 − u), so pulled the gap is
        // (D g0 − F)/(D + k); pushed away, the contact stays open.
        let exact = if force < 0.0 { (d[0] * walls[0].g0 - force) / (d[0] + kn) } else { 0.0 };
        assert!((g - exact).abs() <= 1e-9 * want_gap.max(1e-12), "F = {force}: gap {g} against {exact}");
        // One long step lands within D/(D + k) of the way from the start to equilibrium.
        let lag = d[0] / (d[0] + kn) * (want_gap + walls[0].g0.abs());
        assert!((g - want_gap).abs() <= lag * (1.0 + 1e-9), "F = {force}: gap {g} against the equilibrium {want_gap}");
    }
}
