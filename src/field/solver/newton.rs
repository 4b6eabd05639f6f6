use super::*;

impl FieldProblem {
    /// The source vector F_i = scale·∫ J φ_i dV + ∫ H_c·curl φ_i dV on the free DOFs (`scale`
    /// the factor on every current density; magnets are not scaled).
    pub(super) fn source_vector(&self, scale: f64) -> Vec<f64> {
        let nloc = self.space.order.nodes();
        let mut f = vec![0.0; self.pattern.n_free];
        for e in 0..self.space.n_elements() {
            let d = self.space.element_dofs(e);
            let hc = self.coercivity(e);
            for k in 0..self.nq {
                let q = e * self.nq + k;
                if hc != [0.0; 2] {
                    for i in 0..nloc {
                        let fi = self.pattern.free[d[i] as usize];
                        if fi != u32::MAX {
                            let c = self.curls[q * nloc + i];
                            f[fi as usize] += self.weights[q] * (hc[0] * c[0] + hc[1] * c[1]);
                        }
                    }
                }
                let wj = self.weights[q] * scale * self.source[q];
                if wj == 0.0 {
                    continue;
                }
                for i in 0..nloc {
                    let fi = self.pattern.free[d[i] as usize];
                    if fi != u32::MAX {
                        f[fi as usize] += wj * self.values[q * nloc + i];
                    }
                }
            }
        }
        f
    }

    /// Residual R(A) = ∫ ν B·c_i dV − F_i on the free DOFs, F from [`Self::source_vector`].
    pub(super) fn residual(&self, a: &[f64], f: &[f64]) -> Vec<f64> {
        let nloc = self.space.order.nodes();
        let ne = self.space.n_elements();
        let mut r: Vec<f64> = f.iter().map(|v| -v).collect();
        // a block of elements at a time, as in Pattern::assemble
        let mut local = vec![0.0; ASSEMBLY_BLOCK.min(ne) * nloc];
        for start in (0..ne).step_by(ASSEMBLY_BLOCK) {
            let end = (start + ASSEMBLY_BLOCK).min(ne);
            let block = &mut local[..(end - start) * nloc];
            block.par_chunks_mut(nloc).enumerate().for_each(|(i, out)| {
                let e = start + i;
                out.iter_mut().for_each(|v| *v = 0.0);
                let mat = &self.materials[self.element_material[e]];
                for k in 0..self.nq {
                    let q = e * self.nq + k;
                    let b = self.b_at(a, e, k);
                    let (nu, _) = mat.nu(b[0] * b[0] + b[1] * b[1]);
                    let wnu = self.weights[q] * nu;
                    for (o, c) in out.iter_mut().zip(&self.curls[q * nloc..(q + 1) * nloc]) {
                        *o += wnu * (b[0] * c[0] + b[1] * c[1]);
                    }
                }
            });
            for e in start..end {
                let out = &block[(e - start) * nloc..(e - start + 1) * nloc];
                for (i, &d) in self.space.element_dofs(e).iter().enumerate() {
                    let fi = self.pattern.free[d as usize];
                    if fi != u32::MAX {
                        r[fi as usize] += out[i];
                    }
                }
            }
        }
        // open boundaries: the term ν0 (n/r0) ∮ A v dS
        for edge in &self.robin {
            let n = edge.dofs.len();
            for (i, &d) in edge.dofs.iter().enumerate() {
                let fi = self.pattern.free[d as usize];
                if fi != u32::MAX {
                    r[fi as usize] += (0..n).map(|j| edge.k[i * n + j] * a[edge.dofs[j] as usize]).sum::<f64>();
                }
            }
        }
        r
    }

    /// The Jacobian (Newton) or the secant matrix K(ν) (Picard) at A.
    pub(super) fn matrix(&self, a: &[f64], newton: bool) -> SparseSym {
        let nloc = self.space.order.nodes();
        let mut k = self
            .pattern
            .assemble(
                &self.space,
                |e, ke| {
                    ke.iter_mut().for_each(|v| *v = 0.0);
                    let mat = &self.materials[self.element_material[e]];
                    for k in 0..self.nq {
                        let q = e * self.nq + k;
                        let b = self.b_at(a, e, k);
                        let (nu, dnu) = mat.nu(b[0] * b[0] + b[1] * b[1]);
                        let w = self.weights[q];
                        let c = &self.curls[q * nloc..(q + 1) * nloc];
                        for i in 0..nloc {
                            let bi = b[0] * c[i][0] + b[1] * c[i][1];
                            for jj in 0..nloc {
                                let mut v = nu * (c[i][0] * c[jj][0] + c[i][1] * c[jj][1]);
                                if newton {
                                    v += 2.0 * dnu * bi * (b[0] * c[jj][0] + b[1] * c[jj][1]);
                                }
                                ke[i * nloc + jj] += w * v;
                            }
                        }
                    }
                },
                None,
            )
            .0;
        // the open-boundary term is linear: the same in the Jacobian and the secant matrix
        let p = &self.pattern;
        for edge in &self.robin {
            let n = edge.dofs.len();
            for (li, &di) in edge.dofs.iter().enumerate() {
                for (lj, &dj) in edge.dofs.iter().enumerate() {
                    let (i, j) = (p.free[di as usize], p.free[dj as usize]);
                    if i == u32::MAX || j == u32::MAX || i < j {
                        continue;
                    }
                    let (s, t) = (p.col_ptr[j as usize] as usize, p.col_ptr[j as usize + 1] as usize);
                    // an edge's DOFs share a triangle, so the pattern holds the pair
                    if let Ok(pos) = p.row_idx[s..t].binary_search(&i) {
                        k.values[s + pos] += edge.k[li * n + lj];
                    }
                }
            }
        }
        k
    }

    /// Line search along the Newton step d from the free values `free` (residual `r`).
    /// The energy Π(A + αd) is convex in α, with derivative g(α) = d·R(A + αd), increasing,
    /// and g(0) = d·R < 0 for a step from a positive definite system; the full step is taken
    /// when g(1) ≤ 0 (the energy still falls at α = 1), else α in (0, 1) with
    /// −½|g(0)| ≤ g(α) ≤ 0, found by regula falsi (Illinois) on the bracket: the energy falls
    /// all the way to such an α, which lies close to the minimiser along d. Unlike
    /// backtracking on ‖R‖, this accepts the long early steps along which ‖R‖ first grows
    /// and the energy falls (the valve's Newton path went from 8–11 to 7–10 iterations), and
    /// it needs no energy values (whose differences drown in round-off near the solution).
    /// A step that is not a descent direction (g(0) ≥ 0) falls back to halving α until ‖R‖
    /// falls. `f` is the source vector, `extra` counts the trial points beyond α = 1.
    /// Returns (α, A + αd, R(A + αd)).
    pub(super) fn line_search(
        &self,
        free: &[f64],
        step: &[f64],
        r: &[f64],
        f: &[f64],
        floor: f64,
        extra: &mut usize,
    ) -> (f64, Vec<f64>, Vec<f64>) {
        let at = |alpha: f64| {
            let trial: Vec<f64> = free.iter().zip(step).map(|(x, d)| x + alpha * d).collect();
            let rt = self.residual(&self.expand(&trial), f);
            let g: f64 = rt.iter().zip(step).map(|(x, y)| x * y).sum();
            (trial, rt, g)
        };
        let g0: f64 = r.iter().zip(step).map(|(x, y)| x * y).sum();
        let (trial, rt, g1) = at(1.0);
        let r0 = norm(r);
        if g0 >= 0.0 || !g0.is_finite() {
            let (mut alpha, mut trial, mut rt) = (1.0, trial, rt);
            while norm(&rt) > (1.0 - 1e-4 * alpha) * r0 && norm(&rt) > floor && alpha > 1e-6 {
                alpha *= 0.5;
                *extra += 1;
                (trial, rt, _) = at(alpha);
            }
            return (alpha, trial, rt);
        }
        // near the solution g(1) is round-off: a full step that lowers ‖R‖ is taken as well
        if g1 <= 0.0 || norm(&rt) <= floor || (g1 <= -0.5 * g0 && norm(&rt) <= (1.0 - 1e-4) * r0) {
            return (1.0, trial, rt);
        }
        let (mut lo, mut g_lo, mut hi, mut g_hi) = (0.0, g0, 1.0, g1);
        let mut best = None;
        let mut last_side = 0;
        for _ in 0..30 {
            let alpha = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
            *extra += 1;
            let (trial, rt, g) = at(alpha);
            if g <= 0.0 {
                let done = g >= 0.5 * g0;
                best = Some((alpha, trial, rt));
                if done {
                    break;
                }
                (lo, g_lo) = (alpha, g);
                if last_side == -1 {
                    g_hi *= 0.5;
                }
                last_side = -1;
            } else {
                (hi, g_hi) = (alpha, g);
                if last_side == 1 {
                    g_lo *= 0.5;
                }
                last_side = 1;
            }
        }
        // the bracket's left end always lowers the energy (g < 0 up to it)
        best.unwrap_or_else(|| {
            let (trial, rt, _) = at(lo);
            (lo, trial, rt)
        })
    }

    /// A fresh solver state (the symbolic factorisation), reusable across [`Self::solve_with`].
    pub fn solver(&self) -> Result<CholeskySolver, FieldError> {
        Ok(CholeskySolver::new(&self.pattern)?)
    }

    /// Solves with every current density scaled by `scale`, starting from `start` (a full
    /// DOF vector) or from zero.
    pub fn solve(&self, scale: f64, params: &FieldParams, start: Option<&[f64]>) -> Result<FieldSolution, FieldError> {
        let mut chol = self.solver()?;
        self.solve_with(&mut chol, scale, params, start)
    }

    /// [`Self::solve`] reusing `chol` (from [`Self::solver`]).
    pub fn solve_with(
        &self,
        chol: &mut CholeskySolver,
        scale: f64,
        params: &FieldParams,
        start: Option<&[f64]>,
    ) -> Result<FieldSolution, FieldError> {
        let nf = self.pattern.n_free;
        let mut free = vec![0.0; nf];
        if let Some(s) = start {
            for (d, &f) in self.pattern.free.iter().enumerate() {
                if f != u32::MAX {
                    free[f as usize] = s[d];
                }
            }
        }
        let linear = self.materials.iter().all(Material::is_linear);
        let mut a = self.expand(&free);
        let f = self.source_vector(scale);
        let fnorm = norm(&f);
        let mut r = self.residual(&a, &f);
        // with no source (and A = 0 on the boundary) the answer is A = 0
        let fscale = if fnorm > 0.0 { fnorm } else { norm(&r).max(f64::MIN_POSITIVE) };
        let mut info = FieldInfo {
            method: params.method,
            iterations: 0,
            residuals: vec![norm(&r) / fscale],
            halvings: 0,
            factorisations: 0,
            inner_iterations: 0,
            converged: false,
        };
        if norm(&r) == 0.0 {
            info.converged = true;
            return Ok(FieldSolution { a, info });
        }
        // round-off floor of the residual: ε · (number of terms) · ‖F‖
        let floor = self.residual_floor();
        let mut factored = false;
        let mut full_step = false;
        for it in 1..=params.max_iterations {
            let newton = params.method == Method::Newton;
            let t_asm = std::time::Instant::now();
            let k = self.matrix(&a, newton);
            let t_asm = t_asm.elapsed().as_secs_f64();
            let t_lin = std::time::Instant::now();
            let mut lin_note = String::new();
            // Newton: J δ = −R. Picard: K(ν_k) A_{k+1} = F, i.e. the same with K(ν_k) for J,
            // since R(A_k) = K(ν_k) A_k − F. With a factorisation from an earlier iterate,
            // first try conjugate gradients preconditioned by it (a few triangular solves
            // instead of a factorisation); refactor when CG is not on course to converge
            // within `inner_max_iterations`.
            let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
            let mut step = None;
            let rel = norm(&r) / fscale;
            // only after a full step that lowered the residual: after a damped one (or one
            // that raised ‖R‖) the Jacobian has moved too far for the old factor, and CG
            // gave up within one or two iterations on the valve (a wasted triangular solve)
            if factored && params.reuse_factorisation && full_step {
                // forcing term (Eisenstat–Walker style): the step needs the relative accuracy
                // the residual has left to lose, 0.1·‖R‖/‖F‖, so that Newton keeps its
                // superlinear convergence, but no more than brings ‖R‖/‖F‖ to a tenth of the
                // tolerance (0.1·tolerance/(‖R‖/‖F‖)): the last steps, which only confirm a
                // small update, need no more than 1e-2
                let tol = (0.1 * rel).max(0.1 * params.tolerance / rel).clamp(params.inner_tolerance, 1e-2);
                let its;
                (step, its) = pcg(&self.pattern, &k, chol, &rhs, tol, params.inner_max_iterations);
                info.inner_iterations += its;
                if profiling() {
                    lin_note = format!(
                        "pcg(tol {tol:.1e}) {its}{} {:.3}s; ",
                        if step.is_none() { " failed" } else { "" },
                        t_lin.elapsed().as_secs_f64()
                    );
                }
            }
            let mut step = match step {
                Some(x) => x,
                None => {
                    let t_f = std::time::Instant::now();
                    chol.factor(&self.pattern, &k)?;
                    let t_f = t_f.elapsed().as_secs_f64();
                    factored = true;
                    info.factorisations += 1;
                    let mut x = rhs;
                    let t_s = std::time::Instant::now();
                    chol.solve(&mut x);
                    if profiling() {
                        lin_note += &format!("factor {t_f:.3}s solve {:.3}s; ", t_s.elapsed().as_secs_f64());
                    }
                    x
                }
            };
            let t_lin = t_lin.elapsed().as_secs_f64();
            let t_ls = std::time::Instant::now();
            let h0 = info.halvings;
            let (alpha, trial, rt) = if newton && params.line_search {
                self.line_search(&free, &step, &r, &f, fscale * floor, &mut info.halvings)
            } else {
                let alpha = if newton { 1.0 } else { params.relaxation };
                let trial: Vec<f64> = free.iter().zip(&step).map(|(x, d)| x + alpha * d).collect();
                let rt = self.residual(&self.expand(&trial), &f);
                (alpha, trial, rt)
            };
            if profiling() {
                eprintln!(
                    "[field] it {it}: assemble {t_asm:.3}s linear {t_lin:.3}s ({lin_note}) line search {:.3}s ({} more points) α {alpha:.4} rel {:.3e}",
                    t_ls.elapsed().as_secs_f64(),
                    info.halvings - h0,
                    norm(&rt) / fscale
                );
            }
            full_step = alpha == 1.0 && norm(&rt) < norm(&r);
            step.iter_mut().for_each(|d| *d *= alpha);
            free = trial;
            a = self.expand(&free);
            r = rt;
            let rel = norm(&r) / fscale;
            info.iterations = it;
            info.residuals.push(rel);
            let du = norm(&step) / norm(&free).max(f64::MIN_POSITIVE);
            // a first Picard step from B = 0 in iron overshoots by orders of magnitude by
            // design (ν is the unsaturated one); divergence is a non-finite residual or a
            // growth past 1e12 times the start (cycling is caught as a stall below)
            if !rel.is_finite() || rel > 1e12 * info.residuals[0] {
                return Err(FieldError::Diverged { info });
            }
            if (rel <= params.tolerance.max(floor) && du <= params.tolerance.max(floor)) || (linear && newton && rel <= floor) {
                info.converged = true;
                return Ok(FieldSolution { a, info });
            }
            // stalled: no new lowest residual in the last 25 iterations
            let n = info.residuals.len();
            if n > 30 {
                let before = info.residuals[..n - 25].iter().fold(f64::INFINITY, |m, &v| m.min(v));
                let recent = info.residuals[n - 25..].iter().fold(f64::INFINITY, |m, &v| m.min(v));
                if recent >= before {
                    break;
                }
            }
        }
        Err(FieldError::NotConverged { info: info.clone(), last: Box::new(FieldSolution { a, info }) })
    }
}
/// Conjugate gradients on K x = b preconditioned by the factorisation in `chol` (of a
/// nearby matrix): `(Some(x), iterations)` when ‖b − Kx‖ ≤ tol·‖b‖ within `max` iterations,
/// `(None, iterations)` when it gives up: at `max`, or as soon as the mean contraction of
/// the residual so far, extrapolated, would not reach tol by `max` (each iteration costs a
/// pair of triangular solves; a factorisation costs about 5–7 of them on the valve, so an
/// early refactor is cheaper than hoping).
pub(super) fn pcg(
    pattern: &Pattern,
    k: &SparseSym,
    chol: &CholeskySolver,
    b: &[f64],
    tol: f64,
    max: usize,
) -> (Option<Vec<f64>>, usize) {
    let bn = norm(b);
    let n = b.len();
    let mut x = vec![0.0; n];
    if bn == 0.0 {
        return (Some(x), 0);
    }
    let mut r = b.to_vec();
    let mut z = r.clone();
    chol.solve(&mut z);
    let mut p = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    for it in 1..=max {
        let q = pattern.mul(k, &p);
        let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
        if !(pq > 0.0) {
            return (None, it);
        }
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        let rn = norm(&r);
        if rn <= tol * bn {
            return (Some(x), it);
        }
        // on the rate so far, tol is out of reach within max iterations: give up now
        if it < max {
            let rho = (rn / bn).powf(1.0 / it as f64);
            if rho >= 1.0 || (it as f64 + (tol * bn / rn).ln() / rho.ln()) > max as f64 + 0.5 {
                return (None, it);
            }
        }
        z.copy_from_slice(&r);
        chol.solve(&mut z);
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    (None, max)
}

/// Per-step timings on stderr when `MRBENCH_FIELD_PROFILE` is set (profiling only).
pub(super) fn profiling() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("MRBENCH_FIELD_PROFILE").is_some())
}

pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
