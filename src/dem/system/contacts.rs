use super::*;

impl System {
    /// The contact forces and the drag (as `terms` ask) added into `self.f` (and with `near`,
    /// the field's direction, a split loop's near dipole pairs, which the candidates cover);
    /// with `evaluated`, the candidates' forces of this state and their sums with the drag are
    /// in `candidate_forces` and `contact_sums` already (the dipole loop ran the pass beside
    /// its blocks).
    pub(super) fn contact_forces(&mut self, terms: ForceTerms, near: Option<Vec3>, evaluated: bool) {
        let law = self.contact_law(terms.contact_damping);
        let drag = self.drag_viscosity(terms);
        let mut st = ContactStats::default();
        let p = &self.p;
        let sbox = &self.sbox;
        let m = &mut self.m_along;
        if let Some(e) = near {
            moments_along(p, e, m);
        }
        let dipoles = near.map(|e| NearDipoles { m, e, near: &self.far.near });
        let band = self.chatter_band;
        let candidates =
            Candidates { x: &p.x, v: &p.v, radius: &p.radius, pairs: &self.list.contact, cu: &self.contact_cu, dipoles, band };
        let periodic = sbox.faces.contains(&Faces::Periodic);
        let states = &mut self.states;
        if !evaluated {
            contact::evaluate(
                contact::Path::of(self.list.isa(), periodic),
                &law,
                &candidates,
                |k, d| sbox.wrap_delta(k, d),
                states,
                &mut self.candidate_forces,
                true,
            );
            contact_sums(&self.list.contact, &self.candidate_forces.f, drag, p, &mut self.contact_sums);
        }
        // The same sums, in the same order, whichever path evaluated the candidates.
        for (fi, s) in self.f.iter_mut().zip(&self.contact_sums) {
            *fi = [fi[0] + s[0], fi[1] + s[1], fi[2] + s[2]];
        }
        let cf = &self.candidate_forces;
        (st.flips, st.worst_run) = (cf.flips, cf.worst_run);
        st.contacts = cf.contacts;
        st.elastic_energy = cf.elastic_energy;
        if let Some(c) = cf.max_at {
            st.max_overlap_ratio = cf.max_ratio;
            st.max_overlap_particle = self.list.contact[c].0 as usize;
        }
        for &(i, face) in &self.list.walls {
            let (i, face) = (i as usize, face as usize);
            let (k, side) = (face / 2, face % 2);
            let (wall, sign) = if side == 0 { (self.sbox.lo[k], 1.0) } else { (self.sbox.hi[k], -1.0) };
            let state = &mut self.wall_states[i][face];
            let g = p.radius[i] - sign * (p.x[k][i] - wall);
            let vn = -sign * p.v[k][i];
            let (f, raw) = law.force_with(g, vn, law.xi * self.wall_cu[i]);
            if g <= 0.0 {
                // Within the skin of the wall the state is kept, as for spheres.
                if g > -self.inter.skin {
                    track_open(state, raw, band, &mut st, i, usize::MAX);
                } else {
                    *state = ContactState::default();
                }
                continue;
            }
            self.f[i][k] += sign * f;
            st.wall_contacts += 1;
            st.elastic_energy += 0.5 * law.kn * g * g;
            track(state, raw > 0.0, raw.abs() > band, &mut st, i, usize::MAX);
            let ratio = g / p.radius[i];
            if ratio > st.max_overlap_ratio {
                st.max_overlap_ratio = ratio;
                st.max_overlap_particle = i;
            }
        }
        self.stats = st;
    }

    /// Per sphere, the number of spheres and walls it overlaps now.
    pub fn contact_counts(&self) -> Vec<(usize, usize)> {
        let p = &self.p;
        let mut z = vec![(0usize, 0usize); p.len()];
        for &(i, j) in &self.list.contact {
            let (i, j) = (i as usize, j as usize);
            let r2: f64 = (0..3).map(|k| self.sbox.wrap_delta(k, p.x[k][i] - p.x[k][j]).powi(2)).sum();
            if r2.sqrt() < p.radius[i] + p.radius[j] {
                z[i].0 += 1;
                z[j].0 += 1;
            }
        }
        for (i, zi) in z.iter_mut().enumerate() {
            for k in 0..3 {
                if self.sbox.faces[k] == Faces::Walls {
                    zi.1 += (p.x[k][i] - p.radius[i] < self.sbox.lo[k]) as usize
                        + (p.x[k][i] + p.radius[i] > self.sbox.hi[k]) as usize;
                }
            }
        }
        z
    }

    /// The spheres with a contact (sphere or wall) whose force has now flipped sign on at
    /// least `run` consecutive steps.
    pub fn chattering(&self, run: u32) -> Vec<usize> {
        let mut out: Vec<usize> = Vec::new();
        for (c, &(i, j)) in self.list.contact.iter().enumerate() {
            if self.states.get(c).run >= run {
                out.push(i as usize);
                out.push(j as usize);
            }
        }
        for (i, w) in self.wall_states.iter().enumerate() {
            if w.iter().any(|s| s.run >= run) {
                out.push(i);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Follow one contact's sign of force from step to step: +1 while the unclipped force
/// compresses, −1 while it would pull (clipped to zero) *or the contact is open*. A flip is a
/// change between the two on which the unclipped force was outside the dead band ±`band` on
/// one of the two steps at least (the contact pass's `track_block` takes the candidates'
/// states the same way); `run` counts flips on consecutive steps, and a change with the force
/// inside the band on both steps leaves it as it is.
///
/// Open contacts must count: with no tension, an unstable contact mode saturates into a
/// contact that closes and opens on alternate steps (the clip stops the growth), and the
/// unclipped force is then positive on every step it is evaluated. Resetting the state when
/// the contact opens would make exactly that chatter invisible to the guard: the study's
/// chains would run at up to twice their linear stability limit (overdamped) and 1.3×
/// (verlet, ξ = 0.1) without a trip, and the paper's scene at ξ = 0.7 would run clean.
pub(super) fn track_open(state: &mut ContactState, raw: f64, band: f64, st: &mut ContactStats, i: usize, j: usize) {
    if state.sign == 0 {
        return;
    }
    track(state, false, raw.abs() > band, st, i, j);
}

/// Per sphere into `out`: the Stokes drag −6πμR v with `drag` (μ, else zero), then each
/// candidate's force `cf` (on its first sphere; minus it on the second) added in list order.
pub(super) fn contact_sums(pairs: &[(u32, u32)], cf: &[Vec<f64>; 3], drag: Option<f64>, p: &Particles, out: &mut Vec<Vec3>) {
    let n = p.len();
    out.clear();
    match drag {
        Some(mu) => {
            let [vx, vy, vz] = &p.v;
            let (radius, vx, vy, vz) = (&p.radius[..n], &vx[..n], &vy[..n], &vz[..n]);
            out.extend((0..n).map(|i| {
                let g = 6.0 * std::f64::consts::PI * mu * radius[i];
                [-(g * vx[i]), -(g * vy[i]), -(g * vz[i])]
            }));
        }
        None => out.resize(n, [0.0; 3]),
    }
    sum_in_list_order(pairs, cf, out);
}

/// Each candidate's force `cf` (on its first sphere; minus it on the second) added into `f` in
/// list order. The list is sorted by (i, j) with j > i, so a row's own sphere i is touched by
/// no other entry of its row: its sum is held in a local from the row's first entry to its
/// last and stored once, the same additions in the same order as adding into `f[i]` each time.
pub(super) fn sum_in_list_order(pairs: &[(u32, u32)], cf: &[Vec<f64>; 3], f: &mut [Vec3]) {
    let [fx, fy, fz] = cf;
    let (fx, fy, fz) = (&fx[..pairs.len()], &fy[..pairs.len()], &fz[..pairs.len()]);
    let mut c = 0;
    for row in pairs.chunk_by(|a, b| a.0 == b.0) {
        let i = row[0].0 as usize;
        let mut fi = f[i];
        let end = c + row.len();
        for (&(_, j), ((x, y), z)) in row.iter().zip(fx[c..end].iter().zip(&fy[c..end]).zip(&fz[c..end])) {
            debug_assert!(j as usize > i, "contact candidates are (i, j) with j > i");
            let fj = &mut f[j as usize];
            (fi[0], fj[0]) = (fi[0] + x, fj[0] - x);
            (fi[1], fj[1]) = (fi[1] + y, fj[1] - y);
            (fi[2], fj[2]) = (fi[2] + z, fj[2] - z);
        }
        f[i] = fi;
        c = end;
    }
}

/// See [`track_open`]: `pushing`, whether the contact is closed and its unclipped force
/// compresses; `felt`, whether that force is outside the dead band.
pub(super) fn track(state: &mut ContactState, pushing: bool, felt: bool, st: &mut ContactStats, i: usize, j: usize) {
    let sign: i8 = if pushing { 1 } else { -1 };
    if state.sign != 0 && sign != state.sign {
        if felt || state.felt {
            state.run += 1;
            st.flips += 1;
        }
    } else {
        state.run = 0;
    }
    (state.sign, state.felt) = (sign, felt);
    if state.run > st.worst_run.2 {
        st.worst_run = (i, j, state.run);
    }
}
