use super::*;

/// The Newton matrix D + k_n Σ a aᵀ on the graph of every candidate pair, factored by block
/// LDLᵀ ([`crate::dem::implicit::ldl`]); its symbolic part is kept while the candidates stay the same.
#[derive(Clone, Debug, Default)]
pub(super) struct Direct {
    pub(super) ldl: BlockLdl,
    /// What `ldl` holds the factor of: (matrix id, active pairs, active walls).
    pub(super) factored: Option<(u64, Vec<u32>, Vec<u32>)>,
}

impl Direct {
    /// Assemble the active set's Newton matrix, factor it, and solve it for `r` into `delta`.
    pub(super) fn solve(&mut self, pb: &Problem, ap: &[u32], aw: &[u32], r: &[Vec3], delta: &mut [Vec3]) -> Result<(), String> {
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

pub(super) fn dot(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2]).sum()
}

pub(super) fn norm(a: &[Vec3]) -> f64 {
    dot(a, a).sqrt()
}

impl PairGap {
    #[inline]
    pub(super) fn gap(&self, u: &[Vec3]) -> f64 {
        let (a, b) = (&u[self.i as usize], &u[self.j as usize]);
        self.g0 - (self.n[0] * (a[0] - b[0]) + self.n[1] * (a[1] - b[1]) + self.n[2] * (a[2] - b[2]))
    }
}

impl WallGap {
    #[inline]
    pub(super) fn gap(&self, u: &[Vec3]) -> f64 {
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
    pub(super) fn residual(&self, u: &[Vec3], r: &mut Vec<Vec3>, ap: &mut Vec<u32>, aw: &mut Vec<u32>) -> f64 {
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
    pub(super) fn apply(&self, ap: &[u32], aw: &[u32], x: &[Vec3], y: &mut [Vec3]) {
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
    pub(super) fn line_search(&self, u: &[Vec3], delta: &[Vec3], r: &[Vec3], gaps: &mut Vec<[f64; 2]>) -> f64 {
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
    pub(super) fn diagonal_blocks(&self, ap: &[u32], aw: &[u32], out: &mut Vec<B3>) {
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
    pub(super) fn preconditioner(&self, ap: &[u32], aw: &[u32], pre: &mut Vec<B3>) -> Result<(), usize> {
        self.diagonal_blocks(ap, aw, pre);
        for (i, b) in pre.iter_mut().enumerate() {
            *b = inverse_spd(b).ok_or(i)?;
        }
        Ok(())
    }
}

pub(super) fn precondition(pre: &[B3], r: &[Vec3], z: &mut [Vec3]) {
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
        crate::dem::team::run(rayon::current_num_threads().min(cells.len()).max(1), &|_| {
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
