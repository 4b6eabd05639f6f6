use super::*;

/// What a split loop ([`FarField`]) carries from one far sum to the next.
///
/// A pair is near or far by its distance *at the last far sum*, not by its present one: the
/// held far sum counted the pairs at r ≥ r_in then, so the near loop must take exactly the
/// others until the next sum, or a pair that crosses r_in in between is counted twice or not
/// at all. (The far loop and [`classify`] compute r² in different orders, fused or not; a pair
/// within a rounding of r_in² may fall on both sides or neither for one interval. The chance
/// is of the order of 1e-16 per pair and sum.)
#[derive(Clone, Debug, Default)]
pub(super) struct FarState {
    /// The held far-pair forces of the last sum.
    pub(super) f: Vec<Vec3>,
    /// The sum before it, brought to the last sum's pair set (for the linear hold), once there
    /// is one.
    pub(super) prev: Option<Vec<Vec3>>,
    /// Force evaluations since the last sum.
    pub(super) age: u32,
    /// Whether `f` holds a sum yet.
    pub(super) summed: bool,
    /// The next evaluation sums whatever its age: the lists were rebuilt too far from the last
    /// sum's positions to hold every pair that was near there.
    pub(super) due: bool,
    /// Positions and moments at the last sum (by axis).
    pub(super) x: [Vec<f64>; 3],
    pub(super) m: [Vec<f64>; 3],
    /// Per contact candidate, in list order, one bit (eight a byte): near at the last sum,
    /// 0 < r < r_in at `x` ([`classify`]).
    pub(super) near: Vec<u8>,
    /// The bits set.
    pub(super) near_pairs: usize,
}

/// One bit per candidate pair (eight a byte, list order): whether 0 < r² < `rin2` at the
/// positions `x`. Returns how many are set.
pub(super) fn classify(pairs: &[(u32, u32)], x: &[Vec<f64>; 3], sbox: &SimBox, rin2: f64, bits: &mut Vec<u8>) -> usize {
    bits.clear();
    bits.resize(pairs.len().div_ceil(8), 0);
    let periodic = sbox.faces.contains(&Faces::Periodic);
    let [x0, x1, x2] = x;
    let mut count = 0;
    // A byte of eight candidates at a time; a walled box skips the minimum image (there the
    // identity), the same r² either way.
    for (byte, eight) in bits.iter_mut().zip(pairs.chunks(8)) {
        let mut b = 0u8;
        for (l, &(i, j)) in eight.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let d = [x0[i] - x0[j], x1[i] - x1[j], x2[i] - x2[j]];
            let d = if periodic { std::array::from_fn(|k| sbox.wrap_delta(k, d[k])) } else { d };
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            b |= ((r2 < rin2 && r2 > 0.0) as u8) << l;
        }
        *byte = b;
        count += b.count_ones() as usize;
    }
    count
}

/// The dipole force on i from j at positions `x` and moments `m` (by axis), N; `None` at r = 0.
pub(super) fn pair_at(x: &[Vec<f64>; 3], m: &[Vec<f64>; 3], sbox: &SimBox, i: usize, j: usize) -> Option<Vec3> {
    let d: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, x[k][i] - x[k][j]));
    (d != [0.0; 3]).then(|| crate::dem::model::dipole::pair_force([m[0][i], m[1][i], m[2][i]], [m[0][j], m[1][j], m[2][j]], d))
}

impl System {
    /// The dipole pair forces into `self.f`; of a split loop, the near pairs only with
    /// `near_loop` (else the caller sums them with the contacts). With `contacts`, the contact
    /// pass too where the loop runs it beside its blocks: whether it did.
    pub(super) fn dipole_forces(&mut self, near_loop: bool, contacts: Option<ForceTerms>) -> bool {
        let rc2 = self.inter.cutoff.map_or(f64::INFINITY, |rc| rc * rc);
        let mut f = std::mem::take(&mut self.f);
        let mut evaluated = false;
        match self.inter.far {
            None => {
                let (visited, beside) = self.dipole_loop(rc2, 0.0, &mut f, contacts);
                self.pair_evaluations += visited as u64;
                evaluated = beside;
            }
            Some(far) => {
                if !self.far.summed || self.far.due || self.far.age >= far.every.max(1) {
                    self.far_sum(far, rc2);
                }
                let age = self.far.age;
                self.far.age += 1;
                if near_loop {
                    self.near_dipoles(&mut f);
                }
                // Without the near loop each sum starts from +0 (0 + x rather than x: the bits of
                // adding into a zeroed array, the sign of a zero included), in the same pass.
                let from = |fi: &Vec3, k: usize| if near_loop { fi[k] } else { 0.0 };
                self.pair_evaluations += self.far.near_pairs as u64;
                match &self.far.prev {
                    Some(prev) if age > 0 => {
                        let t = age as f64 / far.every as f64;
                        for ((fi, hi), pi) in f.iter_mut().zip(&self.far.f).zip(prev) {
                            *fi = std::array::from_fn(|k| from(fi, k) + (hi[k] + t * (hi[k] - pi[k])));
                        }
                    }
                    _ => {
                        for (fi, hi) in f.iter_mut().zip(&self.far.f) {
                            *fi = std::array::from_fn(|k| from(fi, k) + hi[k]);
                        }
                    }
                }
            }
        }
        self.f = f;
        evaluated
    }

    /// A split loop's far sum at the present positions: the pairs at r_in ≤ r < r_c, held
    /// from now on, and the near bits anew. With the linear hold the sum before is kept for
    /// the line, first brought to the new pair set: the candidates that changed side between
    /// the two sums are added to it or taken out of it, at its own positions and moments.
    pub(super) fn far_sum(&mut self, far: FarField, rc2: f64) {
        let rin2 = far.near * far.near;
        let mut held = self.far.prev.take().unwrap_or_default();
        self.pair_evaluations += self.dipole_loop(rc2, rin2, &mut held, None).0 as u64;
        let mut before = std::mem::replace(&mut self.far.f, held);
        let mut bits = Vec::new();
        let count = classify(&self.list.contact, &self.p.x, &self.sbox, rin2, &mut bits);
        // A first sum, or one made due by a rebuild, has no line yet: it is held until the next.
        let line = far.linear && self.far.summed && !self.far.due;
        if line {
            let (x, m) = (&self.far.x, &self.far.m);
            for (c, &(i, j)) in self.list.contact.iter().enumerate() {
                let now_near = bit(&bits, c);
                if now_near == bit(&self.far.near, c) {
                    continue;
                }
                let (i, j) = (i as usize, j as usize);
                // At r = 0 it was left out of both sets then.
                let Some(fij) = pair_at(x, m, &self.sbox, i, j) else { continue };
                // Far then and near now: out of the far set; near then and far now: into it.
                let sign = if now_near { -1.0 } else { 1.0 };
                for k in 0..3 {
                    before[i][k] += sign * fij[k];
                    before[j][k] -= sign * fij[k];
                }
            }
        }
        self.far.prev = line.then_some(before);
        self.far.x.clone_from(&self.p.x);
        self.far.m.clone_from(&self.p.m);
        (self.far.near, self.far.near_pairs) = (bits, count);
        (self.far.summed, self.far.due, self.far.age) = (true, false, 0);
    }

    /// A split loop's near dipole pairs into `out` (cleared first): the candidates near at the
    /// last far sum, at the present positions and moments, in list order.
    pub(super) fn near_dipoles(&self, out: &mut [Vec3]) {
        out.iter_mut().for_each(|v| *v = [0.0; 3]);
        let (x, m) = (&self.p.x, &self.p.m);
        for (c, &(i, j)) in self.list.contact.iter().enumerate() {
            if !bit(&self.far.near, c) {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            let Some(fij) = pair_at(x, m, &self.sbox, i, j) else { continue };
            for k in 0..3 {
                out[i][k] += fij[k];
                out[j][k] -= fij[k];
            }
        }
    }

    /// One dipole pair loop into `out`: the pairs of the list with rin2 ≤ r² < rc2. Returns
    /// the pairs it visited (each once), and whether it ran the contact pass of a step with
    /// the force terms `contacts` beside its blocks (the candidates' forces into
    /// `candidate_forces`, their sums with the drag into `contact_sums`): the fixed
    /// parallel-moment loop does, on the calling thread's share
    /// ([`NeighborList::set_contact_lead`]).
    pub(super) fn dipole_loop(
        &mut self,
        rc2: f64,
        rin2: f64,
        out: &mut Vec<Vec3>,
        contacts: Option<ForceTerms>,
    ) -> (usize, bool) {
        let n = self.p.len();
        out.resize(n, [0.0; 3]);
        let per = self.period();
        let laws = contacts.map(|terms| (self.contact_law(terms.contact_damping), self.drag_viscosity(terms)));
        let list = &self.list;
        let run =
            |bufs: &mut kernels::BlockBufs, out: &mut [Vec3], work: &(dyn Fn(&kernels::Part, &mut [kernels::Acc]) + Sync)| {
                kernels::pair_loop(list, bufs, out, work)
            };
        let corrected = if self.correction_in_loop(rc2, rin2) { self.inter.corrected.as_deref() } else { None };
        let p = &self.p;
        match (&self.inter.dipoles, self.parallel_direction()) {
            (_, Some(e)) => {
                // The signed moments along e and the interleaved rows, in buffers kept across steps.
                let (m, xyzm) = (&mut self.m_along, &mut self.xyzm);
                moments_along(p, e, m);
                // The rows run in the list's visiting order: the interleaved rows in one pass
                // from the particle arrays.
                let [px, py, pz] = &p.x;
                let (px, py, pz, pm) = (&px[..n], &py[..n], &pz[..n], &m[..n]);
                xyzm.fill_from(list.visit.iter().map(|&i| {
                    let i = i as usize;
                    [px[i], py[i], pz[i], pm[i]]
                }));
                // The vector list loops read those rows alone; the other loops read the four
                // arrays too (gathered only for them: 3.2 µs a step less at 1000 spheres, 4 d).
                let s = &mut self.sorted;
                if matches!(kernels::rows(list, n), kernels::Rows::List(_))
                    && kernels::parallel_list_reads_rows_only(list.isa(), per)
                {
                    s[..4].iter_mut().for_each(Vec::clear);
                } else {
                    for (k, src) in [px, py, pz, pm].into_iter().enumerate() {
                        list.to_positions(src, &mut s[k]);
                    }
                }
                let (x, y, z, m): (&[f64], &[f64], &[f64], &[f64]) = (&s[0], &s[1], &s[2], &s[3]);
                let k = Parallel { x, y, z, m, e, rc2, rin2, period: per, xyzm, isa: list.isa(), corrected };
                // The loop that writes pruned rows reads them on the steps after.
                let mode =
                    if kernels::parallel_list_prunes(list.isa(), per) { list.prune_mode(p, &self.sbox) } else { PruneMode::Off };
                // The contact pass beside the blocks: it reads positions, velocities and the
                // candidates, and writes only its states, forces and sums.
                let contact_pass = laws.map(|(law, drag)| {
                    (law, drag, Mutex::new((&mut self.states, &mut self.candidate_forces, &mut self.contact_sums)))
                });
                let (sbox, cu, band) = (&self.sbox, &self.contact_cu, self.chatter_band);
                let periodic = sbox.faces.contains(&Faces::Periodic);
                let beside = contact_pass.as_ref().map(|(law, drag, cell)| {
                    move || {
                        let mut held = cell.lock().unwrap_or_else(|e| e.into_inner());
                        let (states, forces, sums) = &mut *held;
                        let c = Candidates { x: &p.x, v: &p.v, radius: &p.radius, pairs: &list.contact, cu, dipoles: None, band };
                        contact::evaluate(
                            contact::Path::of(list.isa(), periodic),
                            law,
                            &c,
                            |k, d| sbox.wrap_delta(k, d),
                            states,
                            forces,
                            false,
                        );
                        contact_sums(&list.contact, &forces.f, *drag, p, sums);
                    }
                });
                let extra = beside.as_ref().map(|f| f as &(dyn Fn() + Sync));
                kernels::pair_loop_pruned(
                    list,
                    &mut self.bufs,
                    out,
                    mode,
                    |part, buf| kernels::parallel_block(&k, part, buf),
                    extra,
                );
                let visited = list.pairs_visited(n, mode);
                self.list.after_loop(&self.p, mode);
                return (visited, contacts.is_some());
            }
            // fixed moments in no field
            (DipoleModel::Fixed, None) if self.gradient.is_none() => out.iter_mut().for_each(|f| *f = [0.0; 3]),
            (DipoleModel::Fixed | DipoleModel::Mutual(_), None) => {
                let s = &mut self.sorted;
                let src = [&p.x[0], &p.x[1], &p.x[2], &p.m[0], &p.m[1], &p.m[2]];
                for (k, v) in src.into_iter().enumerate() {
                    list.to_positions(v, &mut s[k]);
                }
                let a: [&[f64]; 6] = std::array::from_fn(|k| s[k].as_slice());
                let k =
                    General { x: a[0], y: a[1], z: a[2], mx: a[3], my: a[4], mz: a[5], rc2, rin2, period: per, isa: list.isa() };
                run(&mut self.bufs, out, &|part, buf| kernels::general_block(&k, part, false, buf));
            }
        }
        (self.list.dipole_pairs(n), false)
    }

    /// Magnetic energy of the fixed or mutual moments in each other's fields (pairs within the
    /// cutoff), with the corrected pair model's excess where it is on, J. O(N²) or over the
    /// list: for reports, not for every step.
    pub fn magnetic_energy(&self) -> f64 {
        let n = self.p.len();
        let rc2 = self.inter.cutoff.map_or(f64::INFINITY, |rc| rc * rc);
        (0..n)
            .into_par_iter()
            .map(|i| {
                let mut e = 0.0;
                // Half rows hold each pair once (and i itself as padding); full rows and all
                // pairs each pair twice.
                let half = self.inter.cutoff.is_some() && !self.list.full;
                let (i, js): (usize, Vec<usize>) = if self.inter.cutoff.is_some() {
                    let l = &self.list;
                    (l.particle(i), l.dipole.row(i).iter().map(|&q| l.particle(q as usize)).collect())
                } else {
                    (i, (0..n).collect())
                };
                for j in js {
                    if j == i || (!half && j < i) {
                        continue;
                    }
                    let mut d = [0.0; 3];
                    for k in 0..3 {
                        d[k] = self.sbox.wrap_delta(k, self.p.x[k][i] - self.p.x[k][j]);
                    }
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc2 {
                        e += crate::dem::model::dipole::pair_energy(self.p.moment(i), self.p.moment(j), d);
                    }
                }
                e
            })
            .collect::<Vec<_>>()
            .iter()
            .sum::<f64>()
            + self.corrected_energy()
    }
}
/// The signed moment magnitudes of `p` along the unit vector `e` into `out`, A·m².
pub(super) fn moments_along(p: &Particles, e: Vec3, out: &mut Vec<f64>) {
    out.clear();
    let [mx, my, mz] = &p.m;
    out.extend(mx.iter().zip(my).zip(mz).map(|((x, y), z)| x * e[0] + y * e[1] + z * e[2]));
}
