use super::*;

/// The connected parts of a problem's candidate graph: see [`solve`](fn@super::solve).
#[derive(Clone, Debug, Default)]
pub struct Partition {
    pub(super) n: usize,
    /// The pair candidates' spheres and the wall candidates' spheres it was made for.
    pub(super) edges: Vec<(u32, u32)>,
    pub(super) wall_spheres: Vec<u32>,
    /// Per sphere, its place in its part.
    pub(super) local: Vec<u32>,
    pub(super) groups: Vec<Part>,
    /// The spheres with no candidate.
    pub(super) free: Vec<u32>,
}

/// One connected part: its spheres (ascending), the indices of its candidates in the whole
/// problem, its problem in its own numbering, and its solver state.
#[derive(Clone, Debug, Default)]
pub(super) struct Part {
    pub(super) spheres: Vec<u32>,
    pub(super) pairs: Vec<u32>,
    pub(super) walls: Vec<u32>,
    pub(super) d: Vec<f64>,
    pub(super) fe: Vec<Vec3>,
    pub(super) u: Vec<Vec3>,
    pub(super) local_pairs: Vec<PairGap>,
    pub(super) local_walls: Vec<WallGap>,
    pub(super) work: PartWork,
    /// The last solve's outcome, and the part's ‖Fᶜ‖₂² there.
    pub(super) out: Option<Result<(ContactSolveInfo, f64), ContactSolveError>>,
}

impl Partition {
    /// The parts of `pb`'s graph by union-find, largest first (ties: by their first sphere).
    pub fn new(pb: &Problem) -> Self {
        let n = pb.d.len();
        let mut uf = crate::dem::analysis::UnionFind::new(n);
        for p in pb.pairs {
            uf.union(p.i as usize, p.j as usize);
        }
        let mut has = vec![false; n];
        for p in pb.pairs {
            has[p.i as usize] = true;
            has[p.j as usize] = true;
        }
        for w in pb.walls {
            has[w.i as usize] = true;
        }
        let mut group_of = vec![u32::MAX; n];
        let mut groups: Vec<Part> = Vec::new();
        let mut free = Vec::new();
        let mut local = vec![0u32; n];
        for s in 0..n {
            if !has[s] {
                free.push(s as u32);
                continue;
            }
            let root = uf.find(s);
            if group_of[root] == u32::MAX {
                group_of[root] = groups.len() as u32;
                groups.push(Part::default());
            }
            let g = &mut groups[group_of[root] as usize];
            local[s] = g.spheres.len() as u32;
            g.spheres.push(s as u32);
        }
        for (c, p) in pb.pairs.iter().enumerate() {
            groups[group_of[uf.find(p.i as usize)] as usize].pairs.push(c as u32);
        }
        for (c, w) in pb.walls.iter().enumerate() {
            groups[group_of[uf.find(w.i as usize)] as usize].walls.push(c as u32);
        }
        // Stable: parts of one size stay in the order of their first sphere.
        groups.sort_by_key(|g| std::cmp::Reverse(g.spheres.len()));
        Partition {
            n,
            edges: pb.pairs.iter().map(|p| (p.i, p.j)).collect(),
            wall_spheres: pb.walls.iter().map(|w| w.i).collect(),
            local,
            groups,
            free,
        }
    }

    /// Whether this was made for `pb`'s candidates.
    pub(super) fn fits(&self, pb: &Problem) -> bool {
        self.n == pb.d.len()
            && self.edges.len() == pb.pairs.len()
            && self.wall_spheres.len() == pb.walls.len()
            && self.edges.iter().zip(pb.pairs).all(|(&(i, j), p)| p.i == i && p.j == j)
            && self.wall_spheres.iter().zip(pb.walls).all(|(&i, w)| w.i == i)
    }

    /// How many parts there are, and how many spheres have no candidate.
    pub fn counts(&self) -> (usize, usize) {
        (self.groups.len(), self.free.len())
    }
}

impl Part {
    /// Take this part's problem out of `pb` (u from `warm`) and solve it into `self.u`.
    pub(super) fn solve(&mut self, pb: &Problem, local: &[u32], warm: &[Vec3], params: &ContactSolveParams) {
        let at = |s: &u32| *s as usize;
        self.d.clear();
        self.d.extend(self.spheres.iter().map(|s| pb.d[at(s)]));
        self.fe.clear();
        self.fe.extend(self.spheres.iter().map(|s| pb.fe[at(s)]));
        self.u.clear();
        self.u.extend(self.spheres.iter().map(|s| warm[at(s)]));
        self.local_pairs.clear();
        self.local_pairs.extend(self.pairs.iter().map(|&c| {
            let p = pb.pairs[c as usize];
            PairGap { i: local[p.i as usize], j: local[p.j as usize], ..p }
        }));
        self.local_walls.clear();
        self.local_walls.extend(self.walls.iter().map(|&c| {
            let w = pb.walls[c as usize];
            WallGap { i: local[w.i as usize], ..w }
        }));
        let sub = Problem {
            d: &self.d,
            fe: &self.fe,
            pairs: &self.local_pairs,
            walls: &self.local_walls,
            kn: pb.kn,
            matrix_id: pb.matrix_id,
        };
        self.out = Some(solve_connected(&sub, &mut self.u, params, &mut self.work));
    }
}

/// Minimise Φ of one connected problem over `u` (warm start: its value on entry); with the
/// info, ‖Fᶜ(u)‖₂² at the answer.
pub(super) fn solve_connected(
    pb: &Problem,
    u: &mut [Vec3],
    params: &ContactSolveParams,
    ws: &mut PartWork,
) -> Result<(ContactSolveInfo, f64), ContactSolveError> {
    let n = u.len();
    assert!(pb.d.len() == n && pb.fe.len() == n);
    let fe_norm = norm(pb.fe);
    let (mut newton, mut cg_total) = (0u32, 0u32);
    let PartWork { r, delta, gaps, cg_r, cg_z, cg_p, cg_q, pre, active_pairs, active_walls, direct } = ws;
    for v in [&mut *delta, &mut *cg_r, &mut *cg_z, &mut *cg_p, &mut *cg_q] {
        v.clear();
        v.resize(n, [0.0; 3]);
    }
    loop {
        let fc2 = pb.residual(u, r, active_pairs, active_walls);
        let rn = norm(r);
        let tol = params.rel_tol * (fe_norm + fc2.sqrt());
        let info = |newton, cg| ContactSolveInfo {
            newton,
            cg,
            residual_n: rn,
            tol_n: tol,
            active: active_pairs.len() + active_walls.len(),
        };
        if rn <= tol || rn == 0.0 {
            return Ok((info(newton, cg_total), fc2));
        }
        let done = newton;
        let fail = |why: String| ContactSolveError { newton: done, cg: cg_total, residual_n: rn, tol_n: tol, why };
        if !rn.is_finite() {
            return Err(fail("the residual is not finite".into()));
        }
        if newton >= params.max_newton {
            return Err(fail(format!("the Newton limit of {} was reached", params.max_newton)));
        }
        newton += 1;
        if params.linear == Linear::Cholesky {
            direct
                .solve(pb, active_pairs, active_walls, r, delta)
                .map_err(|e| fail(format!("the Cholesky solve failed: {e}")))?;
            let step = pb.line_search(u, delta, r, gaps);
            for k in 0..n {
                for c in 0..3 {
                    u[k][c] += step * delta[k][c];
                }
            }
            continue;
        }
        // Conjugate gradients on (D + k_n Σ a aᵀ) δ = R, δ from zero, to a small fraction of ‖R‖.
        pb.preconditioner(active_pairs, active_walls, pre)
            .map_err(|i| fail(format!("the preconditioner's block of sphere {i} is not positive definite")))?;
        let target = (1e-3 * rn).max(0.1 * tol);
        delta.iter_mut().for_each(|x| *x = [0.0; 3]);
        cg_r.copy_from_slice(r);
        precondition(pre, cg_r, cg_z);
        cg_p.copy_from_slice(cg_z);
        let mut rz = dot(cg_r, cg_z);
        let mut it = 0;
        while norm(cg_r) > target {
            if it >= params.max_cg {
                return Err(fail(format!("conjugate gradients reached their limit of {} iterations", params.max_cg)));
            }
            it += 1;
            pb.apply(active_pairs, active_walls, cg_p, cg_q);
            let pq = dot(cg_p, cg_q);
            if !(pq > 0.0) {
                return Err(fail(format!("the Newton matrix is not positive definite (pᵀHp = {pq:.3e})")));
            }
            let alpha = rz / pq;
            for k in 0..n {
                for c in 0..3 {
                    delta[k][c] += alpha * cg_p[k][c];
                    cg_r[k][c] -= alpha * cg_q[k][c];
                }
            }
            precondition(pre, cg_r, cg_z);
            let rz_new = dot(cg_r, cg_z);
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..n {
                for c in 0..3 {
                    cg_p[k][c] = cg_z[k][c] + beta * cg_p[k][c];
                }
            }
        }
        cg_total += it;
        // A line search on Φ along δ by its slope, not its value (whose changes near the
        // answer drown in round-off): φ'(α) = −R(u + αδ)·δ is piecewise linear and rising.
        let step = pb.line_search(u, delta, r, gaps);
        for k in 0..n {
            for c in 0..3 {
                u[k][c] += step * delta[k][c];
            }
        }
    }
}
