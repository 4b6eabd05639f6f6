//! Implicit contacts for the overdamped model: one linearly implicit Euler step.
//!
//! The explicit overdamped step x ← x + h F(x)/γ is bounded by the contact stiffness: a long
//! chain alternates above h = γ/(4k_n) and diverges above 2γ/(4k_n), 2.9e-8 s for the paper's
//! spheres ([`super::integrate::ModeLimits`]), while the chains form over milliseconds. Here the
//! contact forces are taken at the *end* of the step and everything else (dipoles, the field's
//! gradient) at its start:
//!
//! γᵢ uᵢ / h = Fᵉᵢ(xⁿ) + Fᶜᵢ(xⁿ + u),   xⁿ⁺¹ = xⁿ + u,
//!
//! with each contact's gap linearised about xⁿ along its present normal n̂ (from j to i):
//! g_c(u) = g⁰_c − n̂·(uᵢ − uⱼ), a wall's g⁰ − s·uᵢₖ, and the force k_n·max(0, g_c) — a spring
//! that never pulls. That is the stationarity condition of the convex, piecewise quadratic
//!
//! Φ(u) = Σᵢ γᵢ|uᵢ|²/(2h) − Fᵉ·u + Σ_c ½ k_n max(0, g_c(u))²,
//!
//! so the step has exactly one solution for every h: it cannot chatter or blow up through the
//! contacts, and an equilibrium of the forces (k_n g = the magnetic pull) is its fixed point
//! whatever h. What bounds h instead is the explicit part: its accuracy, and the magnetic
//! forces' own stiffness (near 8e-6 s for the paper's spheres). A step may also not carry a
//! sphere beyond half the lists' skin, or a contact could be missed
//! (`integrate::DemError::StepTooLong`).
//!
//! Φ is a sum over the connected parts of the contact candidates' graph, so [`solve`] minimises
//! each part on its own, the parts spread over the helper team ([`super::team`]; each part's
//! solve is serial and its own, so the result does not depend on the threads). Over the paper's
//! 8 ms run by the adaptive step at 200× its dt, a solve's 1000 spheres fell in 29 parts on
//! average, the largest of 176 spheres and the next of 104.
//!
//! A part is minimised by Newton's method on the active set (contacts with g_c(u) > 0). Each
//! Newton system (D + k_n Σ_active a aᵀ) δ = R is solved exactly by a block LDLᵀ of the sphere
//! graph ([`super::ldl`], [`Linear::Cholesky`]; the factor is kept while the matrix is the same)
//! or by conjugate gradients with a 3×3 block Jacobi preconditioner ([`Linear::Cg`]). An exact
//! line search on Φ (by its slope) makes it converge from any start; on the right active set one
//! exact Newton step is the answer. It is warm-started from the last step's displacement. The
//! residual R = Fᵉ + Fᶜ(u) − γu/h is the force balance that is left, N; a part's solve stops
//! when its ‖R‖ ≤ `rel_tol`·(‖Fᵉ‖ + ‖Fᶜ(u)‖) on its own spheres (then the whole problem meets
//! the same bound: see [`solve`]) and fails with [`ContactSolveError`] otherwise.

use super::ldl::{B3, BlockLdl, inverse_spd, mv};
use super::particles::Vec3;
use super::system::System;

/// Parameters of the implicit contact solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSolveParams {
    /// Stop when ‖R‖₂ ≤ rel_tol · (‖Fᵉ‖₂ + ‖Fᶜ‖₂).
    pub rel_tol: f64,
    pub max_newton: u32,
    /// Conjugate-gradient iterations per Newton step.
    pub max_cg: u32,
    /// How each Newton system is solved.
    pub linear: Linear,
}

/// The Newton systems' solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Linear {
    /// Block LDLᵀ ([`super::ldl`]) on the graph of all contact candidates, analysed once per
    /// list build: exact, so a Newton step on the right active set is the last.
    Cholesky,
    /// Conjugate gradients with a 3×3 block Jacobi preconditioner, each to 10⁻³ of ‖R‖.
    Cg,
}

impl Default for ContactSolveParams {
    fn default() -> Self {
        ContactSolveParams { rel_tol: 1e-9, max_newton: 40, max_cg: 3000, linear: Linear::Cholesky }
    }
}

/// What the last solve took.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactSolveInfo {
    pub newton: u32,
    pub cg: u32,
    /// ‖R‖₂ at the end, N, and the tolerance it met, N.
    pub residual_n: f64,
    pub tol_n: f64,
    /// Contacts (spheres and walls) closed at the solution.
    pub active: usize,
}

/// The solve did not converge.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "implicit contact solve did not converge: ‖R‖ = {residual_n:.3e} N after {newton} Newton steps ({cg} CG iterations), tolerance {tol_n:.3e} N; {why}"
)]
pub struct ContactSolveError {
    pub newton: u32,
    pub cg: u32,
    pub residual_n: f64,
    pub tol_n: f64,
    pub why: String,
}

/// A sphere–sphere contact candidate: the gap along n̂ (from j to i) at the step's start, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGap {
    pub i: u32,
    pub j: u32,
    pub n: Vec3,
    pub g0: f64,
}

/// A sphere–wall candidate: g = g0 − s·uᵢ along axis k.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallGap {
    pub i: u32,
    pub k: u8,
    pub s: f64,
    pub g0: f64,
}

/// One step's problem: Φ(u) of the module docs.
pub struct Problem<'a> {
    /// γᵢ/h per sphere, kg/s².
    pub d: &'a [f64],
    /// The explicit forces Fᵉ, N.
    pub fe: &'a [Vec3],
    pub pairs: &'a [PairGap],
    pub walls: &'a [WallGap],
    /// k_n, N/m.
    pub kn: f64,
    /// Names (d, pairs, walls, kn): problems with the same nonzero id have the same Newton
    /// matrix on the same active set, so a factor made for one serves the other (0: never).
    pub matrix_id: u64,
}

/// Buffers kept between steps: the candidate graph's connected parts, each with its own.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    parts: Partition,
}

/// The buffers of one connected problem's solve ([`solve_connected`]).
#[derive(Clone, Debug, Default)]
struct PartWork {
    r: Vec<Vec3>,
    delta: Vec<Vec3>,
    gaps: Vec<[f64; 2]>,
    cg_r: Vec<Vec3>,
    cg_z: Vec<Vec3>,
    cg_p: Vec<Vec3>,
    cg_q: Vec<Vec3>,
    pre: Vec<B3>,
    active_pairs: Vec<u32>,
    active_walls: Vec<u32>,
    direct: Direct,
}

/// The Newton matrix D + k_n Σ a aᵀ on the graph of every candidate pair, factored by block
/// LDLᵀ ([`super::ldl`]); its symbolic part is kept while the candidates stay the same.
#[derive(Clone, Debug, Default)]
struct Direct {
    ldl: BlockLdl,
    /// What `ldl` holds the factor of: (matrix id, active pairs, active walls).
    factored: Option<(u64, Vec<u32>, Vec<u32>)>,
}

impl Direct {
    /// Assemble the active set's Newton matrix, factor it, and solve it for `r` into `delta`.
    fn solve(&mut self, pb: &Problem, ap: &[u32], aw: &[u32], r: &[Vec3], delta: &mut [Vec3]) -> Result<(), String> {
        let n = pb.d.len();
        let same = |k: &(u64, Vec<u32>, Vec<u32>)| pb.matrix_id != 0 && k.0 == pb.matrix_id && k.1 == ap && k.2 == aw;
        if self.factored.as_ref().is_some_and(same) {
            delta.copy_from_slice(r);
            self.ldl.solve(delta);
            return Ok(());
        }
        self.factored = None;
        if !self.ldl.fits(n, pb.pairs.iter().map(|p| (p.i, p.j))) {
            let edges: Vec<(u32, u32)> = pb.pairs.iter().map(|p| (p.i, p.j)).collect();
            self.ldl = BlockLdl::new(n, &edges);
        }
        let f = &mut self.ldl;
        f.clear();
        pb.diagonal_blocks(ap, aw, &mut f.diag);
        for &c in ap {
            let p = &pb.pairs[c as usize];
            let off = f.edge_block(c as usize);
            for a in 0..3 {
                for b in 0..3 {
                    off[a][b] -= pb.kn * p.n[a] * p.n[b];
                }
            }
        }
        f.factor().map_err(|i| format!("pivot block of sphere {i} is not positive definite"))?;
        self.factored = Some((pb.matrix_id, ap.to_vec(), aw.to_vec()));
        delta.copy_from_slice(r);
        self.ldl.solve(delta);
        Ok(())
    }
}

fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2]).sum()
}

fn norm(a: &[Vec3]) -> f64 {
    dot(a, a).sqrt()
}

impl PairGap {
    #[inline]
    fn gap(&self, u: &[Vec3]) -> f64 {
        let (a, b) = (&u[self.i as usize], &u[self.j as usize]);
        self.g0 - (self.n[0] * (a[0] - b[0]) + self.n[1] * (a[1] - b[1]) + self.n[2] * (a[2] - b[2]))
    }
}

impl WallGap {
    #[inline]
    fn gap(&self, u: &[Vec3]) -> f64 {
        self.g0 - self.s * u[self.i as usize][self.k as usize]
    }
}

impl Problem<'_> {
    /// Φ(u), J.
    pub fn energy(&self, u: &[Vec3]) -> f64 {
        let mut e = 0.0;
        for ((ui, &d), f) in u.iter().zip(self.d).zip(self.fe) {
            e += 0.5 * d * (ui[0] * ui[0] + ui[1] * ui[1] + ui[2] * ui[2]) - (f[0] * ui[0] + f[1] * ui[1] + f[2] * ui[2]);
        }
        let mut c = 0.0;
        for p in self.pairs {
            let g = p.gap(u).max(0.0);
            c += g * g;
        }
        for w in self.walls {
            let g = w.gap(u).max(0.0);
            c += g * g;
        }
        e + 0.5 * self.kn * c
    }

    /// The residual R = Fᵉ + Fᶜ(u) − D u into `r` and the active contacts into `ap`, `aw`;
    /// returns ‖Fᶜ(u)‖₂², each contact's force counted on both its spheres.
    fn residual(&self, u: &[Vec3], r: &mut Vec<Vec3>, ap: &mut Vec<u32>, aw: &mut Vec<u32>) -> f64 {
        r.clear();
        r.extend(u.iter().zip(self.d).zip(self.fe).map(|((ui, &d), f)| [f[0] - d * ui[0], f[1] - d * ui[1], f[2] - d * ui[2]]));
        ap.clear();
        aw.clear();
        let mut fc2 = 0.0;
        for (c, p) in self.pairs.iter().enumerate() {
            let g = p.gap(u);
            if g > 0.0 {
                ap.push(c as u32);
                let f = self.kn * g;
                fc2 += 2.0 * f * f;
                let (i, j) = (p.i as usize, p.j as usize);
                for k in 0..3 {
                    r[i][k] += f * p.n[k];
                    r[j][k] -= f * p.n[k];
                }
            }
        }
        for (c, w) in self.walls.iter().enumerate() {
            let g = w.gap(u);
            if g > 0.0 {
                aw.push(c as u32);
                let f = self.kn * g;
                fc2 += f * f;
                r[w.i as usize][w.k as usize] += w.s * f;
            }
        }
        fc2
    }

    /// y = (D + k_n Σ_active a aᵀ) x.
    fn apply(&self, ap: &[u32], aw: &[u32], x: &[Vec3], y: &mut [Vec3]) {
        for ((yi, xi), &d) in y.iter_mut().zip(x).zip(self.d) {
            *yi = [d * xi[0], d * xi[1], d * xi[2]];
        }
        for &c in ap {
            let p = &self.pairs[c as usize];
            let (i, j) = (p.i as usize, p.j as usize);
            let s = self.kn * (p.n[0] * (x[i][0] - x[j][0]) + p.n[1] * (x[i][1] - x[j][1]) + p.n[2] * (x[i][2] - x[j][2]));
            for k in 0..3 {
                y[i][k] += s * p.n[k];
                y[j][k] -= s * p.n[k];
            }
        }
        for &c in aw {
            let w = &self.walls[c as usize];
            y[w.i as usize][w.k as usize] += self.kn * x[w.i as usize][w.k as usize];
        }
    }

    /// The step α ∈ (0, 1] along `delta` from `u` where Φ stops falling: 1 if it still falls
    /// there, else the root of φ'(α) = −R(u + αδ)·δ by the Illinois method. `r` is R(u).
    fn line_search(&self, u: &[Vec3], delta: &[Vec3], r: &[Vec3], gaps: &mut Vec<[f64; 2]>) -> f64 {
        // R(u + αδ)·δ = a − αb + k Σ_c max(0, g_c − α s_c) s_c, with g_c the gap at u and
        // s_c = a_c·δ its rate of closing along δ.
        let mut a = dot(r, delta);
        let b: f64 = delta.iter().zip(self.d).map(|(x, &d)| d * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2])).sum();
        // One pass for φ' at 0 and 1 (a contact open at both ends adds zeros), and the list of
        // the others only when the step overshoots.
        let pair_gs = |p: &PairGap| {
            let (i, j) = (p.i as usize, p.j as usize);
            let s = p.n[0] * (delta[i][0] - delta[j][0])
                + p.n[1] * (delta[i][1] - delta[j][1])
                + p.n[2] * (delta[i][2] - delta[j][2]);
            [p.gap(u), s]
        };
        let wall_gs = |w: &WallGap| [w.gap(u), w.s * delta[w.i as usize][w.k as usize]];
        let all = || self.pairs.iter().map(pair_gs).chain(self.walls.iter().map(wall_gs));
        let (mut sum0, mut sum1) = (-0.0, -0.0);
        for [g, s] in all() {
            // R(u)·δ counts the contact forces at u already: take them out of a.
            a -= self.kn * g.max(0.0) * s;
            sum0 += g.max(0.0) * s;
            sum1 += (g - s).max(0.0) * s;
        }
        let (h0, h1) = (a - 0.0 * b + self.kn * sum0, a - b + self.kn * sum1);
        if h1 >= 0.0 || h0 <= 0.0 {
            return 1.0;
        }
        gaps.clear();
        gaps.extend(all().filter(|&[g, s]| g > 0.0 || s < 0.0));
        let h = |alpha: f64| a - alpha * b + self.kn * gaps.iter().map(|&[g, s]| (g - alpha * s).max(0.0) * s).sum::<f64>();
        let (mut lo, mut hi, mut flo, mut fhi) = (0.0, 1.0, h0, h1);
        let mut side = 0;
        for _ in 0..60 {
            let x = (lo * fhi - hi * flo) / (fhi - flo);
            let fx = h(x);
            if fx.abs() <= 1e-12 * h0 || hi - lo <= 1e-15 {
                return x;
            }
            if fx > 0.0 {
                (lo, flo) = (x, fx);
                if side == 1 {
                    fhi *= 0.5;
                }
                side = 1;
            } else {
                (hi, fhi) = (x, fx);
                if side == -1 {
                    flo *= 0.5;
                }
                side = -1;
            }
        }
        0.5 * (lo + hi)
    }

    /// The 3×3 diagonal blocks of the Newton matrix on the active set, D + k_n Σ n̂n̂ᵀ (and k_n
    /// on a wall's axis), into `out`: the direct solve's pivots and the preconditioner's blocks.
    fn diagonal_blocks(&self, ap: &[u32], aw: &[u32], out: &mut Vec<B3>) {
        out.clear();
        out.resize(self.d.len(), [[0.0; 3]; 3]);
        for (blk, &d) in out.iter_mut().zip(self.d) {
            for a in 0..3 {
                blk[a][a] = d;
            }
        }
        for &c in ap {
            let p = &self.pairs[c as usize];
            let knn: B3 = std::array::from_fn(|a| std::array::from_fn(|b| self.kn * p.n[a] * p.n[b]));
            for s in [p.i, p.j] {
                let blk = &mut out[s as usize];
                for a in 0..3 {
                    for b in 0..3 {
                        blk[a][b] += knn[a][b];
                    }
                }
            }
        }
        for &c in aw {
            let w = &self.walls[c as usize];
            out[w.i as usize][w.k as usize][w.k as usize] += self.kn;
        }
    }

    /// The block Jacobi preconditioner: the inverse diagonal blocks; `Err(sphere)` names one
    /// that is not positive definite.
    fn preconditioner(&self, ap: &[u32], aw: &[u32], pre: &mut Vec<B3>) -> Result<(), usize> {
        self.diagonal_blocks(ap, aw, pre);
        for (i, b) in pre.iter_mut().enumerate() {
            *b = inverse_spd(b).ok_or(i)?;
        }
        Ok(())
    }
}

fn precondition(pre: &[B3], r: &[Vec3], z: &mut [Vec3]) {
    for ((zi, ri), b) in z.iter_mut().zip(r).zip(pre) {
        *zi = mv(b, ri);
    }
}

/// Minimise Φ over `u` (warm start: its value on entry).
///
/// Φ is a sum over the connected parts of the graph whose edges are the pair candidates (a
/// sphere with a wall candidate is a part of its own if it has no pair), plus one quadratic
/// per sphere with no candidate at all, so each part is minimised on its own (its own Newton
/// steps, line searches, active set and factor, to the tolerance of the module docs on its own
/// forces), over the helper team, and a free sphere's u is Fᵉ/(γ/h) (its residual round-off).
/// Each part's solve is serial and depends on its part alone, so the result is the same
/// whatever the number of threads. Parts that meet their tolerances on their own forces meet
/// the whole problem's: by Minkowski's inequality Σ_p t²(‖Fᵉ_p‖ + ‖Fᶜ_p‖)² ≤
/// t²(‖Fᵉ‖ + ‖Fᶜ‖)². The info is the whole's (the most Newton steps of a part, their CG
/// iterations added); an error is the first failing part's, in the order of
/// [`Partition::new`].
pub fn solve(
    pb: &Problem,
    u: &mut [Vec3],
    params: &ContactSolveParams,
    ws: &mut Workspace,
) -> Result<ContactSolveInfo, ContactSolveError> {
    let n = u.len();
    assert!(pb.d.len() == n && pb.fe.len() == n);
    let parts = &mut ws.parts;
    if !parts.fits(pb) {
        *parts = Partition::new(pb);
    }
    let Partition { local, groups, free, .. } = parts;
    {
        let cells: Vec<std::sync::Mutex<&mut Part>> = groups.iter_mut().map(std::sync::Mutex::new).collect();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let warm: &[Vec3] = u;
        let local: &[u32] = local;
        // Parts are pulled largest first, so that the last ones to finish are small.
        super::team::run(rayon::current_num_threads().min(cells.len()).max(1), &|_| {
            loop {
                let g = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(cell) = cells.get(g) else { break };
                let mut part = cell.lock().unwrap_or_else(|e| e.into_inner());
                part.solve(pb, local, warm, params);
            }
        });
    }
    let (mut newton, mut cg, mut active, mut r2, mut fc2) = (0u32, 0u32, 0usize, 0.0, 0.0);
    let mut failed = None;
    for part in groups.iter() {
        let Some(out) = &part.out else { unreachable!("every part is solved") };
        match out {
            Ok((info, f2)) => {
                newton = newton.max(info.newton);
                cg += info.cg;
                active += info.active;
                r2 += info.residual_n * info.residual_n;
                fc2 += f2;
                for (&s, x) in part.spheres.iter().zip(&part.u) {
                    u[s as usize] = *x;
                }
            }
            Err(e) if failed.is_none() => failed = Some((e.clone(), part.spheres.len(), part.spheres[0])),
            Err(_) => {}
        }
    }
    if let Some((mut e, count, first)) = failed {
        e.why = format!("{} (in a part of {count} spheres linked by contact candidates, the first sphere {first})", e.why);
        return Err(e);
    }
    for &s in free.iter() {
        let s = s as usize;
        let d = pb.d[s];
        let f = pb.fe[s];
        u[s] = [f[0] / d, f[1] / d, f[2] / d];
        r2 += (0..3).map(|k| (f[k] - d * u[s][k]).powi(2)).sum::<f64>();
    }
    Ok(ContactSolveInfo { newton, cg, residual_n: r2.sqrt(), tol_n: params.rel_tol * (norm(pb.fe) + fc2.sqrt()), active })
}

/// The connected parts of a problem's candidate graph: see [`solve`].
#[derive(Clone, Debug, Default)]
pub struct Partition {
    n: usize,
    /// The pair candidates' spheres and the wall candidates' spheres it was made for.
    edges: Vec<(u32, u32)>,
    wall_spheres: Vec<u32>,
    /// Per sphere, its place in its part.
    local: Vec<u32>,
    groups: Vec<Part>,
    /// The spheres with no candidate.
    free: Vec<u32>,
}

/// One connected part: its spheres (ascending), the indices of its candidates in the whole
/// problem, its problem in its own numbering, and its solver state.
#[derive(Clone, Debug, Default)]
struct Part {
    spheres: Vec<u32>,
    pairs: Vec<u32>,
    walls: Vec<u32>,
    d: Vec<f64>,
    fe: Vec<Vec3>,
    u: Vec<Vec3>,
    local_pairs: Vec<PairGap>,
    local_walls: Vec<WallGap>,
    work: PartWork,
    /// The last solve's outcome, and the part's ‖Fᶜ‖₂² there.
    out: Option<Result<(ContactSolveInfo, f64), ContactSolveError>>,
}

impl Partition {
    /// The parts of `pb`'s graph by union-find, largest first (ties: by their first sphere).
    pub fn new(pb: &Problem) -> Self {
        let n = pb.d.len();
        let mut uf = super::analysis::UnionFind::new(n);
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
    fn fits(&self, pb: &Problem) -> bool {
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
    fn solve(&mut self, pb: &Problem, local: &[u32], warm: &[Vec3], params: &ContactSolveParams) {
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
fn solve_connected(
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

/// A step's buffers, kept in the [`System`] between steps.
#[derive(Clone, Debug, Default)]
pub struct StepState {
    ws: Workspace,
    pairs: Vec<PairGap>,
    walls: Vec<WallGap>,
    d: Vec<f64>,
    /// Fᵉ of the step, N.
    pub fe: Vec<Vec3>,
    /// The step's displacement, m (its solve's warm start on entry).
    pub u: Vec<Vec3>,
    /// What the last solve took.
    pub last: Option<ContactSolveInfo>,
    /// Counts linearisations: the id of the present one's Newton matrices.
    generation: u64,
    /// The corrector's scratch: the start positions, and the magnetic forces at the predicted
    /// ones (the next step's start forces).
    pub x0: [Vec<f64>; 3],
    pub magnetic: Vec<Vec3>,
    /// Heun's predicted displacement (its difference from the corrected one is the error
    /// estimate of the adaptive step).
    pub u_pred: Vec<Vec3>,
    /// The adaptive step's: the forces at a substep's start (restored when it is taken
    /// again), the next substep's length, s, and the substeps taken and taken again.
    pub f_start: Vec<Vec3>,
    pub next_dt: Option<f64>,
    /// The last substep's length, s: the velocities are its displacement over it, which the
    /// guard's reach bound must use rather than the whole step.
    pub last_substep: Option<f64>,
    pub substeps: u64,
    pub rejected: u64,
    scratch: Vec<Vec3>,
    /// The last step's, for `Scheme::Bdf2` (`None` before its first step).
    pub history: Option<Bdf2History>,
}

/// What a second-order backward-difference step needs of the step before it.
#[derive(Clone, Debug, Default)]
pub struct Bdf2History {
    /// Its length, s: a step of another length starts again with Euler.
    pub dt: f64,
    /// Its explicit forces Fᵉ(xⁿ⁻¹), N, and its displacement xⁿ − xⁿ⁻¹, m.
    pub fe: Vec<Vec3>,
    pub u: Vec<Vec3>,
}

/// Turn the Euler problem [`linearize`] left in `st` (γ/h, Fᵉ(xⁿ)) into the second-order
/// backward difference's: γ/h → 3γ/(2h) and Fᵉ → 2Fᵉ(xⁿ) − Fᵉ(xⁿ⁻¹) + γ(xⁿ − xⁿ⁻¹)/(2h), with
/// the last step's forces and displacement from `h` (its length must be this step's). The
/// displacement u = xⁿ⁺¹ − xⁿ that minimises the new Φ then solves
/// γ(3xⁿ⁺¹ − 4xⁿ + xⁿ⁻¹)/(2h) = 2Fᵉ(xⁿ) − Fᵉ(xⁿ⁻¹) + Fᶜ(xⁿ⁺¹).
pub fn fold_bdf2(st: &mut StepState, h: &Bdf2History) {
    for (((f, d), fp), up) in st.fe.iter_mut().zip(st.d.iter_mut()).zip(&h.fe).zip(&h.u) {
        let half = 0.5 * *d;
        for k in 0..3 {
            f[k] = 2.0 * f[k] - fp[k] + half * up[k];
        }
        *d *= 1.5;
    }
}

/// The gaps and normals of `sys`'s contact candidates at its present positions into `pairs`
/// and `walls`, and Fᵉ = `sys.f` less the explicit contact forces there into `fe` (the forces
/// of `OverdampedImplicit::terms`: springs without dashpot).
pub fn gaps_and_explicit(sys: &System, pairs: &mut Vec<PairGap>, walls: &mut Vec<WallGap>, fe: &mut Vec<Vec3>) {
    let (p, b) = (&sys.p, &sys.sbox);
    let kn = sys.inter.contact.kn;
    fe.clear();
    fe.extend_from_slice(&sys.f);
    pairs.clear();
    for &(i, j) in &sys.list.contact {
        let (iu, ju) = (i as usize, j as usize);
        let d: Vec3 = std::array::from_fn(|k| b.wrap_delta(k, p.x[k][iu] - p.x[k][ju]));
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let touch = p.radius[iu] + p.radius[ju];
        let r = r2.sqrt();
        let inv_r = 1.0 / r;
        let nn = [d[0] * inv_r, d[1] * inv_r, d[2] * inv_r];
        let g0 = touch - r;
        if r2 < touch * touch {
            // The force System::contact_forces added.
            let f = kn * g0;
            for k in 0..3 {
                fe[iu][k] -= f * nn[k];
                fe[ju][k] += f * nn[k];
            }
        }
        pairs.push(PairGap { i, j, n: nn, g0 });
    }
    walls.clear();
    for &(i, face) in &sys.list.walls {
        let (iu, k, side) = (i as usize, face as usize / 2, face % 2);
        let (wall, s) = if side == 0 { (b.lo[k], 1.0) } else { (b.hi[k], -1.0) };
        let g0 = p.radius[iu] - s * (p.x[k][iu] - wall);
        if g0 > 0.0 {
            fe[iu][k] -= s * kn * g0;
        }
        walls.push(WallGap { i, k: k as u8, s, g0 });
    }
}

/// Linearise one implicit overdamped step of `dt` at `sys`'s present state into `st` (gaps,
/// γ/h, Fᵉ) and start `st.u` from `sys`'s velocities. `sys` is not changed.
pub fn linearize(sys: &System, dt: f64, st: &mut StepState) {
    st.generation += 1;
    gaps_and_explicit(sys, &mut st.pairs, &mut st.walls, &mut st.fe);
    let (p, mu) = (&sys.p, sys.inter.viscosity);
    st.d.clear();
    st.d.extend(p.radius.iter().map(|&r| 6.0 * std::f64::consts::PI * mu * r / dt));
    st.u.clear();
    st.u.extend((0..p.len()).map(|i| [p.v[0][i] * dt, p.v[1][i] * dt, p.v[2][i] * dt]));
}

/// Recompute the gaps in `st` at `sys`'s present state (after its lists were rebuilt),
/// keeping `st.fe`.
pub fn regap(sys: &System, st: &mut StepState) {
    st.generation += 1;
    gaps_and_explicit(sys, &mut st.pairs, &mut st.walls, &mut st.scratch);
}

/// Solve the linearised step in `st` with its present `fe` into `st.u` (warm start: `st.u`).
pub fn solve_linearized(st: &mut StepState, kn: f64, params: &ContactSolveParams) -> Result<ContactSolveInfo, ContactSolveError> {
    let pb = Problem { d: &st.d, fe: &st.fe, pairs: &st.pairs, walls: &st.walls, kn, matrix_id: st.generation };
    let info = solve(&pb, &mut st.u, params, &mut st.ws)?;
    st.last = Some(info);
    Ok(info)
}

/// [`linearize`] and [`solve_linearized`]: one first-order step's displacement into `st.u`.
pub fn solve_step(
    sys: &System,
    dt: f64,
    params: &ContactSolveParams,
    st: &mut StepState,
) -> Result<ContactSolveInfo, ContactSolveError> {
    linearize(sys, dt, st);
    solve_linearized(st, sys.inter.contact.kn, params)
}

#[cfg(test)]
mod tests {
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
}
