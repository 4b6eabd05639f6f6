//! A particle system and its forces: dipole pairs, contacts, walls and Stokes drag.

use super::contact::{self, CandidateForces, Candidates, ContactLaw, ContactState, ContactStates, NearDipoles, bit};
use super::implicit;
use super::kernels::{self, General, Parallel};
use super::magnetization::Sphere;
use super::mutual::{self, MutualError, MutualInfo, MutualParams};
use super::neighbor::{NeighborList, PruneMode};
use super::particles::{Faces, Particles, SimBox, Vec3};
use rayon::prelude::*;
use std::sync::Mutex;

/// How the moments are found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DipoleModel {
    /// From the external field only: mᵢ = Vᵢ M(|H_ext|) along H_ext, constant in a uniform field.
    Fixed,
    /// From the external field plus the other dipoles' fields, solved every step.
    Mutual(MutualParams),
}

/// Multiple time stepping of the dipole forces: pairs closer than `near` are summed every
/// step; the rest, out to the cutoff, every `every` force evaluations (one per step), their sum
/// held in between. Near or far is decided at each far sum and kept until the next, so each
/// pair is counted once, on the side it was on at the last far sum. The far pairs' forces are
/// small and change slowly (a far pair moves little against its distance in `every` steps),
/// which is what the scene lets one leave out; the
/// model-choice study measures what it costs in chain metrics. LAMMPS' `run_style respa` is
/// the impulse form of the same idea; this is the held-force form, which needs no velocity
/// kicks in a fluid that damps them within a few steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FarField {
    /// Near radius r_in, m.
    pub near: f64,
    /// Far pairs are summed on evaluations 0, every, 2·every, …
    pub every: u32,
    /// Between sums, extrapolate each far force along the line through its last two sums
    /// (error second order in the interval) instead of holding the last one (first order: a
    /// held force lags the motion by half an interval on average).
    pub linear: bool,
}

/// Everything that makes forces.
#[derive(Clone, Debug)]
pub struct Interactions {
    pub sphere: Sphere,
    /// Uniform external field, A/m.
    pub h_ext: Vec3,
    pub dipoles: DipoleModel,
    /// Dipole cutoff, m (`None`: all pairs).
    pub cutoff: Option<f64>,
    /// Verlet-list skin, m.
    pub skin: f64,
    pub contact: ContactLaw,
    /// Fluid viscosity μ for Stokes drag 6πμR(v_f − v) in an immobile fluid, Pa·s.
    pub viscosity: f64,
    /// A split of the dipole sum in time ([`FarField`]); `None`: every pair every step.
    pub far: Option<FarField>,
}

impl Interactions {
    /// The fixed-model moment of a sphere of radius `r`: V·M(|H_ext|) along H_ext, A·m².
    pub fn fixed_moment(&self, r: f64) -> Vec3 {
        self.fixed_moment_in(r, self.h_ext)
    }

    /// The fixed-model moment of a sphere of radius `r` in the field `h`, A·m².
    pub fn fixed_moment_in(&self, r: f64, h: Vec3) -> Vec3 {
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        let m = if hn > 0.0 { self.sphere.moment(r, hn) / hn } else { 0.0 };
        [m * h[0], m * h[1], m * h[2]]
    }
}

/// Contact statistics of one force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactStats {
    /// Particle–particle contacts with overlap > 0.
    pub contacts: usize,
    pub wall_contacts: usize,
    /// Largest overlap over the radius and the particle that has it.
    pub max_overlap_ratio: f64,
    pub max_overlap_particle: usize,
    /// Contacts whose unclipped force changed sign against the last step.
    pub flips: usize,
    /// The contact with the longest run of consecutive sign flips: (i, j, run).
    pub worst_run: (usize, usize, u32),
    /// Elastic energy ½ k g², J.
    pub elastic_energy: f64,
}

/// What a split loop ([`FarField`]) carries from one far sum to the next.
///
/// A pair is near or far by its distance *at the last far sum*, not by its present one: the
/// held far sum counted the pairs at r ≥ r_in then, so the near loop must take exactly the
/// others until the next sum, or a pair that crosses r_in in between is counted twice or not
/// at all. (The far loop and [`classify`] compute r² in different orders, fused or not; a pair
/// within a rounding of r_in² may fall on both sides or neither for one interval. The chance
/// is of the order of 1e-16 per pair and sum.)
#[derive(Clone, Debug, Default)]
struct FarState {
    /// The held far-pair forces of the last sum.
    f: Vec<Vec3>,
    /// The sum before it, brought to the last sum's pair set (for the linear hold), once there
    /// is one.
    prev: Option<Vec<Vec3>>,
    /// Force evaluations since the last sum.
    age: u32,
    /// Whether `f` holds a sum yet.
    summed: bool,
    /// The next evaluation sums whatever its age: the lists were rebuilt too far from the last
    /// sum's positions to hold every pair that was near there.
    due: bool,
    /// Positions and moments at the last sum (by axis).
    x: [Vec<f64>; 3],
    m: [Vec<f64>; 3],
    /// Per contact candidate, in list order, one bit (eight a byte): near at the last sum,
    /// 0 < r < r_in at `x` ([`classify`]).
    near: Vec<u8>,
    /// The bits set.
    near_pairs: usize,
}

/// One bit per candidate pair (eight a byte, list order): whether 0 < r² < `rin2` at the
/// positions `x`. Returns how many are set.
fn classify(pairs: &[(u32, u32)], x: &[Vec<f64>; 3], sbox: &SimBox, rin2: f64, bits: &mut Vec<u8>) -> usize {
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
fn pair_at(x: &[Vec<f64>; 3], m: &[Vec<f64>; 3], sbox: &SimBox, i: usize, j: usize) -> Option<Vec3> {
    let d: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, x[k][i] - x[k][j]));
    (d != [0.0; 3]).then(|| super::dipole::pair_force([m[0][i], m[1][i], m[2][i]], [m[0][j], m[1][j], m[2][j]], d))
}

/// A system: particles, box, interactions, lists and the last forces.
#[derive(Clone, Debug)]
pub struct System {
    pub p: Particles,
    pub sbox: SimBox,
    pub inter: Interactions,
    pub list: NeighborList,
    /// The last computed forces, N (drag included or not, as the integrator asked).
    pub f: Vec<Vec3>,
    pub stats: ContactStats,
    pub mutual: Option<MutualInfo>,
    states: ContactStates,
    /// Per contact candidate, 2√(m_eff k_n): its dashpot is ξ times this (kept from the build).
    contact_cu: Vec<f64>,
    /// The candidates' forces of the last contact loop (a buffer kept between steps).
    candidate_forces: CandidateForces,
    /// Per sphere, those forces summed in list order, less the Stokes drag where the step has
    /// it: what the contact pass adds to the dipole forces ([`contact_sums`]).
    contact_sums: Vec<Vec3>,
    /// Per sphere, 2√(m k_n), the same for its wall contacts (a wall has infinite mass).
    wall_cu: Vec<f64>,
    wall_states: Vec<[ContactState; 6]>,
    /// Pair evaluations (each pair once) in the dipole loops so far.
    pub pair_evaluations: u64,
    /// Per-block buffers of the pair loops.
    bufs: kernels::BlockBufs,
    /// A uniform gradient of the external field, if it is not uniform ([`FieldGradient`]).
    pub gradient: Option<FieldGradient>,
    /// Per-step inputs of the fixed-moment loop (moments along the field, [x, y, z, m] rows).
    m_along: Vec<f64>,
    xyzm: kernels::Rows4,
    /// Inputs of full-row loops in the list's visiting order (x, y, z and up to 3 moments).
    sorted: [Vec<f64>; 6],
    /// What a split loop carries from one far sum to the next.
    far: FarState,
    /// The implicit overdamped step's buffers and its last solve ([`super::implicit`]).
    pub implicit: implicit::StepState,
}

/// An external field that varies linearly in space: H(x) = H_ext + G (x − x₀), with
/// G_ab = ∂H_a/∂x_b (A/m²). A field with no currents or magnetised matter where the spheres are
/// is curl- and divergence-free, so G must be symmetric and traceless ([`FieldGradient::new`]
/// checks it). Each fixed moment then follows H at its centre, and each sphere feels the force
/// F = μ0 (m·∇) H = μ0 G m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldGradient {
    pub g: [[f64; 3]; 3],
    /// The point where the field is H_ext, m.
    pub origin: Vec3,
}

impl FieldGradient {
    /// Check that `g` is symmetric and traceless to round-off relative to its largest entry.
    pub fn new(g: [[f64; 3]; 3], origin: Vec3) -> Result<Self, String> {
        let scale = g.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
        let tol = 8.0 * f64::EPSILON * scale;
        for a in 0..3 {
            for b in 0..a {
                if (g[a][b] - g[b][a]).abs() > tol {
                    return Err(format!(
                        "the field gradient is not symmetric (∂H{a}/∂x{b} = {:e} but ∂H{b}/∂x{a} = {:e}): a field with curl needs a current where the spheres are",
                        g[a][b], g[b][a]
                    ));
                }
            }
        }
        let trace = g[0][0] + g[1][1] + g[2][2];
        if trace.abs() > tol {
            return Err(format!("the field gradient has trace {trace:e} A/m² (div H ≠ 0): not a field in a non-magnetic fluid"));
        }
        Ok(FieldGradient { g, origin })
    }

    /// H at `x` given the field at the origin.
    pub fn field(&self, h0: Vec3, x: Vec3) -> Vec3 {
        let d = [x[0] - self.origin[0], x[1] - self.origin[1], x[2] - self.origin[2]];
        std::array::from_fn(|a| h0[a] + self.g[a][0] * d[0] + self.g[a][1] * d[1] + self.g[a][2] * d[2])
    }

    /// The force μ0 G m on a moment `m`, N.
    pub fn force(&self, m: Vec3) -> Vec3 {
        std::array::from_fn(|a| crate::units::MU0 * (self.g[a][0] * m[0] + self.g[a][1] * m[1] + self.g[a][2] * m[2]))
    }
}

/// What the forces include.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForceTerms {
    pub drag: bool,
    pub contact_damping: bool,
}

impl System {
    pub fn new(p: Particles, sbox: SimBox, inter: Interactions) -> Result<Self, MutualError> {
        let list = NeighborList::new(&p, &sbox, inter.cutoff, inter.skin, inter.far.map(|f| f.near));
        let n = p.len();
        let mut s = System {
            p,
            sbox,
            list,
            f: vec![[0.0; 3]; n],
            stats: ContactStats::default(),
            mutual: None,
            states: ContactStates::default(),
            contact_cu: Vec::new(),
            candidate_forces: CandidateForces::default(),
            contact_sums: Vec::new(),
            wall_cu: Vec::new(),
            wall_states: vec![[ContactState::default(); 6]; n],
            pair_evaluations: 0,
            bufs: kernels::BlockBufs::default(),
            gradient: None,
            m_along: Vec::new(),
            xyzm: kernels::Rows4::default(),
            sorted: Default::default(),
            far: FarState { f: vec![[0.0; 3]; n], ..Default::default() },
            implicit: Default::default(),
            inter,
        };
        s.states = ContactStates::new(s.list.contact.len());
        s.contact_cu = s.dashpot_units();
        s.wall_cu = s.p.mass.iter().map(|&m| s.inter.contact.damping_unit(m)).collect();
        s.list.set_contact_lead(s.contacts_beside_dipoles());
        s.set_fixed_moments();
        if matches!(s.inter.dipoles, DipoleModel::Mutual(_)) {
            s.solve_moments()?;
        }
        Ok(s)
    }

    /// Moments from the external field alone (the fixed model; the mutual model's start).
    pub fn set_fixed_moments(&mut self) {
        for i in 0..self.p.len() {
            let m = self.inter.fixed_moment_in(self.p.radius[i], self.external_field(i));
            for k in 0..3 {
                self.p.m[k][i] = m[k];
            }
        }
    }

    /// Set a non-uniform external field (its moments follow at once).
    pub fn set_gradient(&mut self, g: Option<FieldGradient>) -> Result<(), MutualError> {
        self.gradient = g;
        self.list.set_contact_lead(self.contacts_beside_dipoles());
        self.set_fixed_moments();
        if matches!(self.inter.dipoles, DipoleModel::Mutual(_)) {
            self.solve_moments()?;
        }
        Ok(())
    }

    /// The external field at sphere i's centre, A/m.
    pub fn external_field(&self, i: usize) -> Vec3 {
        match &self.gradient {
            None => self.inter.h_ext,
            Some(g) => g.field(self.inter.h_ext, self.p.position(i)),
        }
    }

    fn period(&self) -> Vec3 {
        let mut per = [0.0; 3];
        for k in 0..3 {
            if self.sbox.faces[k] == Faces::Periodic {
                per[k] = self.sbox.length(k);
            }
        }
        per
    }

    /// Solve the mutual model's moments (warm-started).
    pub fn solve_moments(&mut self) -> Result<(), MutualError> {
        if let DipoleModel::Mutual(params) = self.inter.dipoles {
            let per = self.period();
            let h: Vec<Vec3> = (0..self.p.len()).map(|i| self.external_field(i)).collect();
            let info = mutual::solve(&mut self.p, &self.inter.sphere, &h, &self.list, per, &params, &mut self.bufs)?;
            self.mutual = Some(info);
        }
        Ok(())
    }

    /// Rebuild the lists if needed, keeping the contacts' states.
    pub fn update_list(&mut self) -> bool {
        if !self.list.needs_rebuild(&self.p, &self.sbox) {
            return false;
        }
        self.rebuild_lists();
        true
    }

    /// Rebuild the lists now, keeping the contacts' states.
    pub fn rebuild_lists(&mut self) {
        let old_pairs = std::mem::take(&mut self.list.contact);
        let old_states = std::mem::take(&mut self.states);
        self.list.build(&self.p, &self.sbox);
        let mut states = ContactStates::new(self.list.contact.len());
        // Both lists are sorted by (i, j): merge.
        let mut a = 0;
        for (b, pair) in self.list.contact.iter().enumerate() {
            while a < old_pairs.len() && old_pairs[a] < *pair {
                a += 1;
            }
            if a < old_pairs.len() && old_pairs[a] == *pair {
                states.set(b, old_states.get(a));
            }
        }
        self.states = states;
        self.contact_cu = self.dashpot_units();
        self.classify_after_build();
        // Walls: a sphere that left the candidates is beyond R + skin until the next build,
        // where `contact_forces` would clear its state on every step.
        let mut keep = vec![[false; 6]; self.p.len()];
        for &(i, face) in &self.list.walls {
            keep[i as usize][face as usize] = true;
        }
        for (w, k) in self.wall_states.iter_mut().zip(&keep) {
            for face in 0..6 {
                if !k[face] {
                    w[face] = ContactState::default();
                }
            }
        }
    }

    /// A split loop's near bits for the new candidates, from the last far sum's positions.
    /// The new lists hold every pair within r_in + skin now, so they hold every pair that was
    /// near at those positions while no sphere has moved skin/2 since; past that, the next
    /// evaluation sums the far pairs anew and the linear hold starts a new line (the pairs that
    /// changed side since the sum before might not all be candidates, so the last line could
    /// not be brought to the new pair set).
    fn classify_after_build(&mut self) {
        let Some(far) = self.inter.far else { return };
        if !self.far.summed {
            return;
        }
        let (x, then) = (&self.p.x, &self.far.x);
        let mut d2max = 0.0f64;
        for i in 0..self.p.len() {
            let d2: f64 = (0..3).map(|k| self.sbox.wrap_delta(k, x[k][i] - then[k][i]).powi(2)).sum();
            d2max = d2max.max(d2);
        }
        if 4.0 * d2max < self.inter.skin * self.inter.skin {
            self.far.near_pairs = classify(&self.list.contact, &self.far.x, &self.sbox, far.near * far.near, &mut self.far.near);
        } else {
            // The due sum makes the bits anew (nothing reads them before it) and draws no line.
            self.far.due = true;
        }
    }

    /// 2√(m_eff k_n) of each contact candidate (m_eff = mᵢmⱼ/(mᵢ + mⱼ)).
    fn dashpot_units(&self) -> Vec<f64> {
        let m = &self.p.mass;
        let law = &self.inter.contact;
        self.list
            .contact
            .iter()
            .map(|&(i, j)| {
                let (mi, mj) = (m[i as usize], m[j as usize]);
                law.damping_unit(mi * mj / (mi + mj))
            })
            .collect()
    }

    /// Compute all forces into `self.f` with the current positions, velocities and moments.
    pub fn compute_forces(&mut self, terms: ForceTerms) -> Result<(), MutualError> {
        // A split loop's near dipole pairs ride with the contact candidates (which cover them):
        // one pass over those pairs instead of two.
        let near = self.near_along_field();
        // Otherwise the fixed parallel-moment loop evaluates the contact candidates beside its
        // blocks (they do not depend on the dipole forces).
        let evaluated = if near.is_some() {
            self.dipole_forces(false, None);
            false
        } else {
            self.magnetic_forces_with(Some(terms))?
        };
        self.contact_forces(terms, near, evaluated);
        Ok(())
    }

    /// The contact law of this step: the scene's, without damping if the integrator says so.
    fn contact_law(&self, damping: bool) -> ContactLaw {
        if damping { self.inter.contact } else { ContactLaw { xi: 0.0, ..self.inter.contact } }
    }

    /// Whether the dipole loop's blocks leave room for the contact pass that it runs beside
    /// them: fixed parallel moments (one loop a step) over a cutoff list, with no split loop
    /// (whose near pairs ride with the contacts). With all pairs the loop runs the pass beside
    /// its blocks too, without a lead: there the pass is well under 1 % of the loop.
    fn contacts_beside_dipoles(&self) -> bool {
        self.inter.far.is_none() && self.inter.cutoff.is_some() && self.parallel_direction().is_some()
    }

    /// With a split loop of parallel fixed moments, the field's direction: the near dipole
    /// pairs can then go with the contacts.
    fn near_along_field(&self) -> Option<Vec3> {
        self.inter.far.and(self.parallel_direction())
    }

    /// The common direction of parallel moments (fixed moments in a uniform, nonzero field),
    /// the field's unit vector; `None` for any other moments.
    fn parallel_direction(&self) -> Option<Vec3> {
        let h = self.inter.h_ext;
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        let fixed = matches!(self.inter.dipoles, DipoleModel::Fixed) && self.gradient.is_none();
        (fixed && hn > 0.0).then(|| [h[0] / hn, h[1] / hn, h[2] / hn])
    }

    /// `self.f` = the given magnetic forces plus the contact and drag forces at the present
    /// state (for an integrator that has the magnetic part already).
    pub fn forces_with_magnetic(&mut self, magnetic: &[Vec3], terms: ForceTerms) {
        self.f.copy_from_slice(magnetic);
        self.contact_forces(terms, None, false);
    }

    /// The viscosity of this step's Stokes drag, Pa·s (`None`: no drag).
    fn drag_viscosity(&self, terms: ForceTerms) -> Option<f64> {
        terms.drag.then_some(self.inter.viscosity)
    }

    /// The magnetic forces alone into `self.f` (moments solved as the model asks, dipole pairs,
    /// the field's gradient): no contacts, no drag, and no contact state touched.
    pub fn magnetic_forces(&mut self) -> Result<(), MutualError> {
        self.magnetic_forces_with(None).map(|_| ())
    }

    /// [`Self::magnetic_forces`], and with `contacts` (the step's force terms) the contact
    /// candidates' forces into `candidate_forces` and their sums with the drag into
    /// `contact_sums` where the dipole loop can run them beside its blocks: whether it did.
    fn magnetic_forces_with(&mut self, contacts: Option<ForceTerms>) -> Result<bool, MutualError> {
        match self.inter.dipoles {
            DipoleModel::Mutual(_) => self.solve_moments()?,
            DipoleModel::Fixed if self.gradient.is_some() => self.set_fixed_moments(),
            DipoleModel::Fixed => {}
        }
        let evaluated = self.dipole_forces(true, contacts);
        if let Some(g) = self.gradient {
            for i in 0..self.p.len() {
                let f = g.force(self.p.moment(i));
                for k in 0..3 {
                    self.f[i][k] += f[k];
                }
            }
        }
        Ok(evaluated)
    }

    /// The dipole pair forces into `self.f`; of a split loop, the near pairs only with
    /// `near_loop` (else the caller sums them with the contacts). With `contacts`, the contact
    /// pass too where the loop runs it beside its blocks: whether it did.
    fn dipole_forces(&mut self, near_loop: bool, contacts: Option<ForceTerms>) -> bool {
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
    fn far_sum(&mut self, far: FarField, rc2: f64) {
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
    fn near_dipoles(&self, out: &mut [Vec3]) {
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
    fn dipole_loop(&mut self, rc2: f64, rin2: f64, out: &mut Vec<Vec3>, contacts: Option<ForceTerms>) -> (usize, bool) {
        let n = self.p.len();
        out.resize(n, [0.0; 3]);
        let per = self.period();
        let laws = contacts.map(|terms| (self.contact_law(terms.contact_damping), self.drag_viscosity(terms)));
        let list = &self.list;
        let run =
            |bufs: &mut kernels::BlockBufs, out: &mut [Vec3], work: &(dyn Fn(&kernels::Part, &mut [kernels::Acc]) + Sync)| {
                list.pair_loop(bufs, out, work)
            };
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
                if matches!(list.rows(n), kernels::Rows::List(_)) && kernels::parallel_list_reads_rows_only(per) {
                    s[..4].iter_mut().for_each(Vec::clear);
                } else {
                    for (k, src) in [px, py, pz, pm].into_iter().enumerate() {
                        list.to_positions(src, &mut s[k]);
                    }
                }
                let (x, y, z, m): (&[f64], &[f64], &[f64], &[f64]) = (&s[0], &s[1], &s[2], &s[3]);
                let k = Parallel { x, y, z, m, e, rc2, rin2, period: per, xyzm };
                // The loop that writes pruned rows reads them on the steps after.
                let mode = if kernels::parallel_list_prunes(per) { list.prune_mode(p, &self.sbox) } else { PruneMode::Off };
                // The contact pass beside the blocks: it reads positions, velocities and the
                // candidates, and writes only its states, forces and sums.
                let contact_pass = laws.map(|(law, drag)| {
                    (law, drag, Mutex::new((&mut self.states, &mut self.candidate_forces, &mut self.contact_sums)))
                });
                let (sbox, cu) = (&self.sbox, &self.contact_cu);
                let periodic = sbox.faces.contains(&Faces::Periodic);
                let beside = contact_pass.as_ref().map(|(law, drag, cell)| {
                    move || {
                        let mut held = cell.lock().unwrap_or_else(|e| e.into_inner());
                        let (states, forces, sums) = &mut *held;
                        let c = Candidates { x: &p.x, v: &p.v, radius: &p.radius, pairs: &list.contact, cu, dipoles: None };
                        contact::evaluate(law, &c, periodic, |k, d| sbox.wrap_delta(k, d), states, forces, false);
                        contact_sums(&list.contact, &forces.f, *drag, p, sums);
                    }
                });
                let extra = beside.as_ref().map(|f| f as &(dyn Fn() + Sync));
                list.pair_loop_pruned(&mut self.bufs, out, mode, |part, buf| kernels::parallel_block(&k, part, buf), extra);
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
                let k = General { x: a[0], y: a[1], z: a[2], mx: a[3], my: a[4], mz: a[5], rc2, rin2, period: per };
                run(&mut self.bufs, out, &|part, buf| kernels::general_block(&k, part, false, buf));
            }
        }
        (self.list.dipole_pairs(n), false)
    }

    /// The contact forces and the drag (as `terms` ask) added into `self.f` (and with `near`,
    /// the field's direction, a split loop's near dipole pairs, which the candidates cover);
    /// with `evaluated`, the candidates' forces of this state and their sums with the drag are
    /// in `candidate_forces` and `contact_sums` already (the dipole loop ran the pass beside
    /// its blocks).
    fn contact_forces(&mut self, terms: ForceTerms, near: Option<Vec3>, evaluated: bool) {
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
        let candidates =
            Candidates { x: &p.x, v: &p.v, radius: &p.radius, pairs: &self.list.contact, cu: &self.contact_cu, dipoles };
        let periodic = sbox.faces.contains(&Faces::Periodic);
        let states = &mut self.states;
        if !evaluated {
            contact::evaluate(
                &law,
                &candidates,
                periodic,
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
            if g <= 0.0 {
                // Within the skin of the wall the state is kept, as for spheres.
                if g > -self.inter.skin {
                    track_open(state, &mut st, i, usize::MAX);
                } else {
                    *state = ContactState::default();
                }
                continue;
            }
            let vn = -sign * p.v[k][i];
            let (f, raw) = law.force_with(g, vn, law.xi * self.wall_cu[i]);
            self.f[i][k] += sign * f;
            st.wall_contacts += 1;
            st.elastic_energy += 0.5 * law.kn * g * g;
            track(state, raw, &mut st, i, usize::MAX);
            let ratio = g / p.radius[i];
            if ratio > st.max_overlap_ratio {
                st.max_overlap_ratio = ratio;
                st.max_overlap_particle = i;
            }
        }
        self.stats = st;
    }

    /// Magnetic energy of the fixed or mutual moments in each other's fields (pairs within the
    /// cutoff), J. O(N²) or over the list: for reports, not for every step.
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
                        e += super::dipole::pair_energy(self.p.moment(i), self.p.moment(j), d);
                    }
                }
                e
            })
            .collect::<Vec<_>>()
            .iter()
            .sum()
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

    /// Kinetic energy, J.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.p.len()).map(|i| 0.5 * self.p.mass[i] * (0..3).map(|k| self.p.v[k][i].powi(2)).sum::<f64>()).sum()
    }
}

/// Follow one contact's sign of force from step to step: +1 while the unclipped force
/// compresses, −1 while it would pull (clipped to zero) *or the contact is open*. A flip is a
/// change between the two; `run` counts flips on consecutive steps.
///
/// Open contacts must count: with no tension, an unstable contact mode saturates into a
/// contact that closes and opens on alternate steps (the clip stops the growth), and the
/// unclipped force is then positive on every step it is evaluated. Resetting the state when
/// the contact opened (as before) made exactly that chatter invisible to the guard: chains of
/// the study ran at up to twice their linear stability limit (overdamped) and 1.3× (verlet,
/// ξ = 0.1) without a trip, and the paper's scene at ξ = 0.7 ran clean.
fn track_open(state: &mut ContactState, st: &mut ContactStats, i: usize, j: usize) {
    if state.sign == 0 {
        return;
    }
    track(state, -1.0, st, i, j);
}

/// Per sphere into `out`: the Stokes drag −6πμR v with `drag` (μ, else zero), then each
/// candidate's force `cf` (on its first sphere; minus it on the second) added in list order.
fn contact_sums(pairs: &[(u32, u32)], cf: &[Vec<f64>; 3], drag: Option<f64>, p: &Particles, out: &mut Vec<Vec3>) {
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
fn sum_in_list_order(pairs: &[(u32, u32)], cf: &[Vec<f64>; 3], f: &mut [Vec3]) {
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

/// The signed moment magnitudes of `p` along the unit vector `e` into `out`, A·m².
fn moments_along(p: &Particles, e: Vec3, out: &mut Vec<f64>) {
    out.clear();
    let [mx, my, mz] = &p.m;
    out.extend(mx.iter().zip(my).zip(mz).map(|((x, y), z)| x * e[0] + y * e[1] + z * e[2]));
}

/// See [`track_open`].
fn track(state: &mut ContactState, raw: f64, st: &mut ContactStats, i: usize, j: usize) {
    let sign: i8 = if raw > 0.0 { 1 } else { -1 };
    if state.sign != 0 && sign != state.sign {
        state.run += 1;
        st.flips += 1;
    } else {
        state.run = 0;
    }
    state.sign = sign;
    if state.run > st.worst_run.2 {
        st.worst_run = (i, j, state.run);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::scene::Scene;

    /// The vectorised, blocked loops against a plain double loop over `dipole::pair_force`,
    /// for the fixed and mutual kernels, with a cutoff and with all pairs, walls and periodic.
    #[test]
    fn pair_loops_match_the_plain_sum() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let base = Scene::read(path).unwrap();
        // The paper's field along −z (the pair loops' path for a field along an axis) and, for
        // fixed moments, the same field tilted off every axis (their general path).
        let tilted = |c: &(bool, Option<f64>, bool, bool)| !c.2;
        let cases = pair_loop_cases()
            .into_iter()
            .map(|c| (c, false))
            .chain(pair_loop_cases().into_iter().filter(tilted).map(|c| (c, true)));
        for ((periodic, cut, mutual, full), tilt) in cases {
            let mut sc = crate::dem::bench::with_cutoff(&base, cut);
            sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
            if periodic {
                sc.sbox.faces = [Faces::Periodic; 3];
            }
            let mut sys = crate::dem::run::build(&sc, None).unwrap();
            // Full rows (each pair from both ends, in cell order) as large systems use.
            sys.list.full = full;
            sys.rebuild_lists();
            if tilt {
                sys.inter.h_ext = [0.6e5, -0.4e5, -1.8e5];
                sys.set_fixed_moments();
            }
            if mutual {
                // Moments from the fixed model with a twist, so they are not parallel.
                for i in 0..sys.p.len() {
                    sys.p.m[0][i] = 1e-11 * ((i % 7) as f64 - 3.0);
                }
                sys.inter.dipoles = DipoleModel::Mutual(MutualParams::default());
            }
            sys.dipole_forces(true, None);
            let n = sys.p.len();
            let rc2 = sys.inter.cutoff.map_or(f64::INFINITY, |r| r * r);
            let mut fmax: f64 = 0.0;
            let mut want = vec![[0.0; 3]; n];
            let (mut want_e, mut abs_e, mut pairs) = (0.0, 0.0, 0.0);
            for i in 0..n {
                for j in 0..n {
                    if i == j {
                        continue;
                    }
                    let d: Vec3 = std::array::from_fn(|k| sys.sbox.wrap_delta(k, sys.p.x[k][i] - sys.p.x[k][j]));
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rc2 {
                        let f = crate::dem::dipole::pair_force(sys.p.moment(i), sys.p.moment(j), d);
                        for k in 0..3 {
                            want[i][k] += f[k];
                        }
                        if j > i {
                            let e = crate::dem::dipole::pair_energy(sys.p.moment(i), sys.p.moment(j), d);
                            (want_e, abs_e, pairs) = (want_e + e, abs_e + e.abs(), pairs + 1.0);
                        }
                    }
                }
                fmax = fmax.max(want[i].iter().map(|v| v.abs()).fold(0.0, f64::max));
            }
            // The energy over the same pairs, each once (half rows hold a pair either way round,
            // full rows twice): round-off at most one ulp of the running sum per pair.
            let e = sys.magnetic_energy();
            let tol_e = pairs * f64::EPSILON * abs_e;
            assert!(
                (e - want_e).abs() <= tol_e,
                "energy, periodic {periodic} cutoff {cut:?} mutual {mutual} full {full}: {e:e} against {want_e:e} (tolerance {tol_e:e})"
            );
            // Round-off: each force sums up to n terms of size up to the touching force.
            let touch = crate::dem::bench::touching_force(&sys);
            let tol = 16.0 * f64::EPSILON * n as f64 * touch;
            let mut worst: f64 = 0.0;
            let mut net = [0.0; 3];
            for i in 0..n {
                for k in 0..3 {
                    worst = worst.max((sys.f[i][k] - want[i][k]).abs());
                    net[k] += sys.f[i][k];
                }
            }
            assert!(
                worst <= tol,
                "periodic {periodic} cutoff {cut:?} mutual {mutual} full {full} tilted {tilt}: worst {worst:e} > {tol:e} (max |F| {fmax:e})"
            );
            for k in 0..3 {
                assert!(net[k].abs() <= tol, "net force {net:?}");
            }
        }
    }

    /// The mutual solve (its field loop) gives the same moments with full rows as with half
    /// rows, to the solve's tolerance: both iterate the same map from the same start.
    #[test]
    fn mutual_solve_full_rows_match_half_rows() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let mut sc = crate::dem::bench::with_cutoff(&Scene::read(path).unwrap(), Some(4.0));
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        let params = MutualParams::default();
        let solve = |full: bool| {
            let mut sys = crate::dem::run::build(&sc, None).unwrap();
            sys.list.full = full;
            sys.rebuild_lists();
            sys.inter.dipoles = DipoleModel::Mutual(params);
            sys.solve_moments().unwrap();
            (sys.p.m.clone(), sys.mutual.unwrap().iterations)
        };
        let (half, it_half) = solve(false);
        let (full, it_full) = solve(true);
        let scale = half.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
        assert!(it_half > 1, "the field loop was exercised ({it_half} iterations)");
        for k in 0..3 {
            for (a, b) in half[k].iter().zip(&full[k]) {
                // Both stop at a relative change ≤ tol; the remaining error is of that order.
                assert!((a - b).abs() <= 10.0 * params.tol * scale, "{a:e} vs {b:e} ({it_half} / {it_full} iterations)");
            }
        }
    }

    /// Over the candidate pairs of `sys` (a walled box), the dipole forces at positions `at`
    /// of those near (0 < r < `rin`) at `a` and not at `b`, minus those near at `b` and not at
    /// `a`; and how many pairs changed side.
    fn changed_sides(sys: &System, a: &[Vec<f64>; 3], b: &[Vec<f64>; 3], at: &[Vec<f64>; 3], rin: f64) -> (Vec<Vec3>, usize) {
        let mut out = vec![[0.0; 3]; sys.p.len()];
        let mut changed = 0;
        let r = |x: &[Vec<f64>; 3], i: usize, j: usize| (0..3).map(|k| (x[k][i] - x[k][j]).powi(2)).sum::<f64>().sqrt();
        for &(i, j) in &sys.list.contact {
            let (i, j) = (i as usize, j as usize);
            let (near_a, near_b) = (r(a, i, j) < rin, r(b, i, j) < rin);
            if near_a == near_b {
                continue;
            }
            changed += 1;
            let d = [0, 1, 2].map(|k| at[k][i] - at[k][j]);
            let f = crate::dem::dipole::pair_force(sys.p.moment(i), sys.p.moment(j), d);
            let sign = if near_a { 1.0 } else { -1.0 };
            for k in 0..3 {
                out[i][k] += sign * f[k];
                out[j][k] -= sign * f[k];
            }
        }
        (out, changed)
    }

    /// The split loop (multiple time stepping): summed every step it is the plain sum to
    /// round-off; held, its far part is the far sum of the step it was made on, exactly, and
    /// its near part is the present force of the pairs that were near *then*: a pair that
    /// crossed the near radius in between is counted once, on the side it was on (the case
    /// has one). Half and full rows alike.
    #[test]
    fn far_field_split_holds_the_far_sum() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let base = Scene::read(path).unwrap();
        let terms = ForceTerms { drag: false, contact_damping: false };
        for full in [false, true] {
            let mut sc = base.clone();
            sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
            let build = |far: Option<FarField>| {
                let mut sc = sc.clone();
                sc.inter.far = far;
                let mut sys = crate::dem::run::build(&sc, None).unwrap();
                sys.list.full = full;
                sys.rebuild_lists();
                sys
            };
            let near = 2.0 * 2.0 * sc.radius;
            let mut plain = build(None);
            plain.compute_forces(terms).unwrap();
            let mut every1 = build(Some(FarField { near, every: 1, linear: false }));
            every1.compute_forces(terms).unwrap();
            let n = plain.p.len();
            let tol = 16.0 * f64::EPSILON * n as f64 * crate::dem::bench::touching_force(&plain);
            for i in 0..n {
                for k in 0..3 {
                    assert!((plain.f[i][k] - every1.f[i][k]).abs() <= tol, "full {full}: sphere {i}");
                }
            }
            // Held for 3 evaluations: move every sphere, then compare with near(now) + far(then).
            let mut held = build(Some(FarField { near, every: 3, linear: false }));
            held.compute_forces(terms).unwrap();
            let far_then = held.far.f.clone();
            for i in 0..n {
                held.p.x[0][i] += 1e-8 * ((i % 5) as f64 - 2.0);
            }
            held.update_list();
            held.compute_forces(terms).unwrap();
            let mut fresh = build(Some(FarField { near, every: 1, linear: false }));
            fresh.p = held.p.clone();
            fresh.rebuild_lists();
            fresh.compute_forces(terms).unwrap();
            let mut near_now = fresh.f.clone();
            for i in 0..n {
                for k in 0..3 {
                    near_now[i][k] -= fresh.far.f[i][k];
                }
            }
            let (crossed, changed) = changed_sides(&held, &held.far.x, &held.p.x, &held.p.x, near);
            assert!(changed > 0, "no pair crossed the near radius: the case does not test the classification");
            let mut moved = false;
            for i in 0..n {
                assert_eq!(held.far.f[i], far_then[i], "full {full}: the held far sum changed");
                for k in 0..3 {
                    let want = near_now[i][k] + crossed[i][k] + far_then[i][k];
                    assert!((held.f[i][k] - want).abs() <= tol, "full {full}: sphere {i} {} vs {want}", held.f[i][k]);
                    moved |= fresh.far.f[i][k] != far_then[i][k];
                }
            }
            assert!(moved, "the far sum must have changed with the positions, or the test shows nothing");
            // The third evaluation refreshes it.
            held.compute_forces(terms).unwrap();
            held.compute_forces(terms).unwrap();
            for i in 0..n {
                for k in 0..3 {
                    assert!((held.far.f[i][k] - fresh.far.f[i][k]).abs() <= tol, "full {full}: refreshed far sum");
                }
            }
        }
    }

    /// A split loop's near dipole pairs summed with the contact candidates (`compute_forces`)
    /// against the near pairs and the contact loop apart (`magnetic_forces` then
    /// `forces_with_magnetic`), on pressed spheres with velocities (contacts and dashpots
    /// acting): the same forces to round-off and the same contact statistics.
    #[test]
    fn near_pairs_with_the_contacts_match_the_near_loop() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let mut sc = Scene::read(path).unwrap();
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        sc.inter.far = Some(FarField { near: 1.5 * 2.0 * sc.radius, every: 1, linear: false });
        let terms = ForceTerms { drag: true, contact_damping: true };
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        // Press the spheres towards the box's centre until many overlap.
        let n = sys.p.len();
        for k in 0..3 {
            let c = 0.5 * (sys.sbox.lo[k] + sys.sbox.hi[k]);
            for i in 0..n {
                sys.p.x[k][i] = c + 0.55 * (sys.p.x[k][i] - c);
                sys.p.v[k][i] = 1e-3 * (((i * 7 + k * 3) % 11) as f64 - 5.0);
            }
        }
        sys.rebuild_lists();
        sys.magnetic_forces().unwrap();
        let magnetic = sys.f.clone();
        sys.forces_with_magnetic(&magnetic, terms);
        let (apart, stats_apart) = (sys.f.clone(), sys.stats);
        sys.compute_forces(terms).unwrap();
        assert!(stats_apart.contacts > n / 4, "{} contacts: the case does not test the contacts", stats_apart.contacts);
        assert_eq!((sys.stats.contacts, sys.stats.flips), (stats_apart.contacts, stats_apart.flips));
        assert_eq!(sys.stats.max_overlap_ratio, stats_apart.max_overlap_ratio);
        // Forces of magnitude up to the largest contact force, summed over ~20 terms per sphere.
        let scale = sys.inter.contact.kn * stats_apart.max_overlap_ratio * sys.p.radius[0];
        let tol = 64.0 * f64::EPSILON * (scale + crate::dem::bench::touching_force(&sys));
        for i in 0..n {
            for k in 0..3 {
                assert!((sys.f[i][k] - apart[i][k]).abs() <= tol, "sphere {i}: {} vs {}", sys.f[i][k], apart[i][k]);
            }
        }
    }

    /// The linear hold: between sums the far force follows the line through its last two sums
    /// (the first interval, with one sum only, holds it), the older sum brought to the newer
    /// one's pair set; and the near pairs are those of the last sum (the case has pairs that
    /// cross the near radius).
    #[test]
    fn far_field_linear_hold_extrapolates() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let mut sc = Scene::read(path).unwrap();
        sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
        let terms = ForceTerms { drag: false, contact_damping: false };
        let near = 2.0 * 2.0 * sc.radius;
        let build = |far: FarField| {
            let mut sc = sc.clone();
            sc.inter.far = Some(far);
            crate::dem::run::build(&sc, None).unwrap()
        };
        // The far sum and the near sum at `p`, from a system that sums every step.
        let sums = |p: &Particles| {
            let mut s = build(FarField { near, every: 1, linear: false });
            s.p = p.clone();
            s.rebuild_lists();
            s.compute_forces(terms).unwrap();
            let near: Vec<Vec3> = s.f.iter().zip(&s.far.f).map(|(f, h)| std::array::from_fn(|k| f[k] - h[k])).collect();
            (s.far.f.clone(), near)
        };
        let mut sys = build(FarField { near, every: 2, linear: true });
        let n = sys.p.len();
        let tol = 16.0 * f64::EPSILON * n as f64 * crate::dem::bench::touching_force(&sys);
        let (mut far, mut xs) = (Vec::new(), Vec::new());
        let mut crossings = 0;
        for eval in 0..4 {
            if eval > 0 {
                for i in 0..n {
                    sys.p.x[2][i] += 2e-8 * ((i % 3) as f64 - 1.0);
                }
                sys.update_list();
            }
            sys.compute_forces(terms).unwrap();
            let (f_now, near_now) = sums(&sys.p);
            far.push(f_now);
            xs.push(sys.p.x.clone());
            // Sums on evaluations 0 and 2; the near pairs of the sum before.
            let then = &xs[eval - eval % 2];
            let (crossed, changed) = changed_sides(&sys, then, &sys.p.x, &sys.p.x, near);
            crossings += changed;
            let older = (eval == 3).then(|| changed_sides(&sys, &xs[0], &xs[2], &xs[0], near).0);
            for i in 0..n {
                for k in 0..3 {
                    let want_far = match &older {
                        None => far[eval - eval % 2][i][k],
                        Some(c) => far[2][i][k] + 0.5 * (far[2][i][k] - (far[0][i][k] + c[i][k])),
                    };
                    let want = near_now[i][k] + crossed[i][k] + want_far;
                    assert!((sys.f[i][k] - want).abs() <= tol, "evaluation {eval}, sphere {i}: {} vs {want}", sys.f[i][k]);
                }
            }
        }
        assert!((0..n).any(|i| far[2][i] != far[0][i]), "the far sums must differ, or the test shows nothing");
        assert!(crossings > 0 && changed_sides(&sys, &xs[0], &xs[2], &xs[0], near).1 > 0, "no pair crossed the near radius");
    }

    /// A field along −z takes the pair loop's path for a field along an axis, which leaves
    /// out the products with e's zero components; the general path, taken for the same field
    /// with an x component of 1e-295 A/m (which changes no product's rounding), gives the same
    /// bits, with half rows and full, a cutoff and all pairs.
    #[test]
    fn a_field_along_z_gives_the_general_paths_bits() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let base = Scene::read(path).unwrap();
        for (cut, full) in [(Some(4.0), false), (Some(4.0), true), (None, false), (None, true)] {
            let mut sc = crate::dem::bench::with_cutoff(&base, cut);
            sc.start = crate::dem::scene::Start::Random { count: 300, seed: 7 };
            let mut sys = crate::dem::run::build(&sc, None).unwrap();
            sys.list.full = full;
            sys.rebuild_lists();
            assert_eq!(sys.parallel_direction(), Some([0.0, 0.0, -1.0]));
            sys.dipole_forces(true, None);
            let along = sys.f.clone();
            sys.inter.h_ext[0] = 1e-295;
            sys.set_fixed_moments();
            let e = sys.parallel_direction().unwrap();
            assert!(e[0] > 0.0 && e[2] == -1.0);
            // The listed rows again (the first loop pruned them for the loops after).
            sys.rebuild_lists();
            sys.dipole_forces(true, None);
            assert!(along.iter().any(|f| f[0] != 0.0));
            assert_eq!(along, sys.f, "cutoff {cut:?} full {full}");
        }
    }

    /// Every (periodic, cutoff in diameters, mutual, full rows) case of the pair-loop test.
    fn pair_loop_cases() -> Vec<(bool, Option<f64>, bool, bool)> {
        let mut out = Vec::new();
        for periodic in [false, true] {
            for cut in [Some(4.0), None] {
                for mutual in [false, true] {
                    for full in [false, true] {
                        out.push((periodic, cut, mutual, full));
                    }
                }
            }
        }
        out
    }

    /// A lone sphere in a field gradient feels μ0 G m along the rising |H| and nothing else;
    /// its moment is the fixed moment of the field at its centre.
    #[test]
    fn lone_sphere_in_a_gradient() {
        use crate::dem::magnetization::{Sphere, Tanh};
        let g = 1e9; // A/m², so |H| rises by 2e3 A/m per µm along z
        let grad = FieldGradient::new([[g, 0.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, -2.0 * g]], [40e-6; 3]).unwrap();
        assert!(FieldGradient::new([[g, 1.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, -2.0 * g]], [0.0; 3]).is_err());
        assert!(FieldGradient::new([[g, 0.0, 0.0], [0.0, g, 0.0], [0.0, 0.0, g]], [0.0; 3]).is_err());
        let p = Particles::new(&[[40e-6, 40e-6, 45e-6]], &[2.5e-6], 7800.0);
        let inter = Interactions {
            sphere: Sphere {
                law: std::sync::Arc::new(Tanh { chi: 5.25, ms: 2.1 / crate::units::MU0 }),
                demag: crate::dem::magnetization::Demagnetisation::None,
            },
            h_ext: [0.0, 0.0, -2e5],
            dipoles: DipoleModel::Fixed,
            cutoff: Some(15e-6),
            skin: 1e-6,
            contact: ContactLaw { kn: 200.0, xi: 0.3, no_tension: true },
            viscosity: 0.25,
            far: None,
        };
        let mut sys = System::new(p, SimBox::walled_cube(80e-6), inter).unwrap();
        sys.set_gradient(Some(grad)).unwrap();
        sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).unwrap();
        let hz = -2e5 - 2.0 * g * 5e-6;
        let m = sys.inter.sphere.moment(2.5e-6, hz.abs());
        assert!((sys.p.m[2][0] + m).abs() <= 4.0 * f64::EPSILON * m);
        let fz = crate::units::MU0 * 2.0 * g * m;
        assert!((sys.f[0][2] - fz).abs() <= 8.0 * f64::EPSILON * fz, "{} vs {fz}", sys.f[0][2]);
        assert_eq!((sys.f[0][0], sys.f[0][1]), (0.0, 0.0));
    }

    /// The forces are the same bit for bit on 1 and 3 threads, on the parallel path (8- and
    /// 4-diameter cutoffs, above `PARALLEL_PAIRS`, over `team`), the sequential one (2 diameters)
    /// and all pairs, with half rows and with full ones.
    #[test]
    fn contacts_beside_the_dipole_loop_give_the_same_forces() {
        // The paper's scene at 4 d: compute_forces runs the contact pass beside the dipole
        // loop's blocks; the magnetic forces alone and then the contacts on their own must give
        // the same bits, contact statistics included, at states with contacts.
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let sc = crate::dem::bench::with_cutoff(&Scene::read(path).unwrap(), Some(4.0));
        let mut sys = crate::dem::run::build(&sc, None).unwrap();
        assert!(sys.contacts_beside_dipoles());
        for terms in [ForceTerms { drag: true, contact_damping: true }, ForceTerms { drag: false, contact_damping: false }] {
            for _ in 0..3 {
                for _ in 0..40 {
                    crate::dem::integrate::Integrator::step(&crate::dem::integrate::VelocityVerlet, &mut sys, sc.dt).unwrap();
                }
                let mut apart = sys.clone();
                sys.compute_forces(terms).unwrap();
                apart.magnetic_forces().unwrap();
                let magnetic = apart.f.clone();
                apart.forces_with_magnetic(&magnetic, terms);
                assert!(sys.stats.contacts > 0, "a state with contacts");
                assert_eq!((&sys.f, sys.stats), (&apart.f, apart.stats));
            }
        }
    }

    #[test]
    fn forces_do_not_depend_on_the_thread_count() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/dem/paper.toml"));
        let base = Scene::read(path).unwrap();
        let cases = [(Some(8.0), false), (Some(4.0), false), (Some(2.0), false), (None, false), (Some(8.0), true), (None, true)];
        for (cut, full) in cases {
            let sc = crate::dem::bench::with_cutoff(&base, cut);
            let forces = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    let mut sys = crate::dem::run::build(&sc, None).unwrap();
                    sys.list.full = full;
                    sys.rebuild_lists();
                    sys.compute_forces(ForceTerms { drag: true, contact_damping: true }).unwrap();
                    let first = sys.f.clone();
                    // Steps on: the pruned rows written and read by the loops of a run.
                    for _ in 0..60 {
                        crate::dem::integrate::Integrator::step(&crate::dem::integrate::VelocityVerlet, &mut sys, sc.dt).unwrap();
                    }
                    (first, sys.f, sys.p.x, sys.list.prunes())
                })
            };
            assert_eq!(forces(1), forces(3), "cutoff {cut:?} full rows {full}");
        }
    }
}
