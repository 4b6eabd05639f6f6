use super::*;
use crate::dem::implicit::{ContactSolveInfo, PairGap, StepState, WallGap, solve_linearized};
use crate::dem::model::particles::Vec3;

/// The overdamped dynamics with the contacts implicit and the rest explicit
/// ([`crate::dem::implicit`]): no contact limit on the step.
#[derive(Clone, Copy, Debug, Default)]
pub struct OverdampedImplicit {
    pub params: ContactSolveParams,
    pub scheme: Scheme,
}

impl Integrator for OverdampedImplicit {
    fn name(&self) -> &'static str {
        match self.scheme {
            Scheme::Euler => "overdamped-implicit",
            Scheme::Heun => "overdamped-implicit-heun",
            Scheme::Bdf2 => "overdamped-implicit-bdf2",
        }
    }
    /// As [`Overdamped`]: every force but drag, contacts without dashpot (the step takes the
    /// contact part out again and treats it implicitly).
    fn terms(&self) -> ForceTerms {
        Overdamped.terms()
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let mut st = std::mem::take(&mut sys.implicit);
        let r = self.advance(sys, dt, &mut st);
        sys.implicit = st;
        r?;
        self.finish(sys, dt)
    }
}

impl OverdampedImplicit {
    /// Solve one step into `sys.implicit.u` without moving `sys` (whose forces may then be the
    /// predictor's: [`Self::finish`] or a restore follows). For Heun, returns the largest
    /// difference between the predictor's and the corrector's displacement of a sphere as a
    /// fraction of its radius: the local error of the Euler step, an estimate of the step's.
    pub(super) fn advance(&self, sys: &mut System, dt: f64, st: &mut implicit::StepState) -> Result<Option<f64>, DemError> {
        if self.scheme == Scheme::Bdf2 {
            self.advance_bdf2(sys, dt, st)?;
            return Ok(None);
        }
        linearize(sys, dt, st);
        self.solve_covered(sys, st, |sys, st| linearize(sys, dt, st), dt)?;
        if self.scheme != Scheme::Heun {
            return Ok(None);
        }
        // Heun on Fᵉ: its value at the predicted positions, averaged with the start's, in a
        // second solve linearised at the start (warm: the predicted step).
        for k in 0..3 {
            st.x0[k].clone_from(&sys.p.x[k]);
        }
        st.u_pred.clone_from(&st.u);
        move_by(sys, &st.u, dt);
        wrap(sys);
        sys.update_list();
        let predicted = sys.magnetic_forces().map_err(DemError::Mutual);
        for k in 0..3 {
            sys.p.x[k].clone_from(&st.x0[k]);
        }
        predicted?;
        st.magnetic.clone_from(&sys.f);
        for (a, b) in st.fe.iter_mut().zip(&sys.f) {
            for k in 0..3 {
                a[k] = 0.5 * (a[k] + b[k]);
            }
        }
        // Fᵉ stays averaged if the lists are rebuilt: only the gaps are taken again.
        self.solve_covered(sys, st, regap, dt)?;
        let err =
            st.u.iter()
                .zip(&st.u_pred)
                .zip(&sys.p.radius)
                .map(|((a, b), r)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() / r)
                .fold(0.0, f64::max);
        Ok(Some(err))
    }

    /// Move `sys` by the step [`Self::advance`] solved, and take the forces at the new positions.
    pub(super) fn finish(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let u = std::mem::take(&mut sys.implicit.u);
        move_by(sys, &u, dt);
        sys.implicit.u = u;
        wrap(sys);
        sys.update_list();
        if self.scheme == Scheme::Heun {
            // The corrector's magnetic forces, at the predicted positions, stand for those at
            // the new ones (which differ by O(dt²)): one pair sum per step, still second order.
            let m = std::mem::take(&mut sys.implicit.magnetic);
            sys.forces_with_magnetic(&m, self.terms());
            sys.implicit.magnetic = m;
            Ok(())
        } else {
            sys.compute_forces(self.terms()).map_err(DemError::Mutual)
        }
    }

    /// One [`Scheme::Bdf2`] step: an Euler step's problem with the last step's Fᵉ and
    /// displacement folded in (`implicit::Bdf2History`), or a plain Euler step without them.
    pub(super) fn advance_bdf2(&self, sys: &mut System, dt: f64, st: &mut implicit::StepState) -> Result<(), DemError> {
        let history = st.history.take().filter(|h| h.dt == dt && h.fe.len() == sys.p.len());
        let linearize_folded = |sys: &System, st: &mut implicit::StepState| {
            linearize(sys, dt, st);
            if let Some(h) = &history {
                implicit::fold_bdf2(st, h);
            }
        };
        linearize(sys, dt, st);
        let fe_now = st.fe.clone();
        if let Some(h) = &history {
            implicit::fold_bdf2(st, h);
        }
        // A rebuild re-linearises at the same positions: the same Fᵉ(xⁿ), the same history.
        self.solve_covered(sys, st, linearize_folded, dt)?;
        let mut h = history.unwrap_or_default();
        h.dt = dt;
        h.fe = fe_now;
        h.u.clone_from(&st.u);
        st.history = Some(h);
        Ok(())
    }

    /// Solve the linearised step in `st`. If it leaves the lists' cover (`covered`), their
    /// contact candidates may miss a contact it closes: rebuild them at the present positions,
    /// `relinearize`, and solve once more; if the step itself is longer than half the skin, stop.
    pub(super) fn solve_covered(
        &self,
        sys: &mut System,
        st: &mut implicit::StepState,
        relinearize: impl Fn(&System, &mut implicit::StepState),
        dt: f64,
    ) -> Result<(), DemError> {
        let kn = sys.inter.contact.kn;
        implicit::solve_linearized(st, kn, &self.params)?;
        if covered(sys, st, dt).is_err() {
            sys.rebuild_lists();
            relinearize(sys, st);
            implicit::solve_linearized(st, kn, &self.params)?;
            covered(sys, st, dt)?;
        }
        Ok(())
    }
}

/// Whether the step `st.u` keeps every sphere within half the lists' skin of where they were
/// built (so their contact candidates hold every contact it can close).
pub(super) fn covered(sys: &System, st: &implicit::StepState, dt: f64) -> Result<(), DemError> {
    let (particle, moved) = sys.list.reach_after(&sys.p, &sys.sbox, &st.u);
    let half_skin = 0.5 * sys.list.skin;
    if moved <= half_skin {
        return Ok(());
    }
    let step = st.u[particle];
    let step_m = (step[0] * step[0] + step[1] * step[1] + step[2] * step[2]).sqrt();
    Err(DemError::StepTooLong { particle, moved, step_m, half_skin, dt })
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
