//! A particle system and its forces: dipole pairs, contacts, walls and Stokes drag.

mod contacts;
mod corrected;
#[cfg(target_arch = "x86_64")]
mod corrected_x86;
mod dipoles;
mod held;
pub mod mutual;
#[cfg(test)]
mod tests;

use contacts::*;
use dipoles::*;
pub use held::HeldLayers;

use crate::dem::contact::{self, CandidateForces, Candidates, ContactState, ContactStates, NearDipoles, bit};
use crate::dem::implicit;
use crate::dem::isa::Isa;
use crate::dem::kernels::{self, General, Parallel};
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::Sphere;
use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3, along, norm};
use crate::dem::neighbor::{NeighborList, PruneMode};
use mutual::{MutualError, MutualInfo, MutualParams};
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
    /// The near-contact pair model on top of fixed moments in a uniform field
    /// ([`crate::dem::model::pair_correction`]); `None`: point dipoles.
    pub corrected: Option<std::sync::Arc<crate::dem::model::pair_correction::CorrectedPairs>>,
}

impl Interactions {
    /// The fixed-model moment of a sphere of radius `r`: V·M(|H_ext|) along H_ext, A·m².
    pub fn fixed_moment(&self, r: f64) -> Vec3 {
        self.fixed_moment_in(r, self.h_ext)
    }

    /// The fixed-model moment of a sphere of radius `r` in the field `h`, A·m².
    pub fn fixed_moment_in(&self, r: f64, h: Vec3) -> Vec3 {
        let hn = norm(h);
        // (a zero field keeps the signs of its zeros, as m = 0·h)
        if hn > 0.0 { along(self.sphere.moment(r, hn), h, hn) } else { [0.0 * h[0], 0.0 * h[1], 0.0 * h[2]] }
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
    /// The chatter dead band, N ([`System::set_chatter_band`]).
    chatter_band: f64,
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
    /// The implicit overdamped step's buffers and its last solve ([`crate::dem::implicit`]).
    pub implicit: implicit::StepState,
    /// The corrected pair model's own candidate list (pairs within its r_out and the skin).
    /// (the particle count it was built for, the list)
    corrected_list: Option<(usize, NeighborList)>,
    /// Its per-pair additions of the last step and the moments along the field (buffers kept
    /// between steps).
    corrected_forces: Vec<Vec3>,
    corrected_m: Vec<f64>,
    /// Spheres moved at set velocities, not integrated: a sheared scene's walls ([`HeldLayers`]).
    pub held: Option<HeldLayers>,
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
        if let Some(v) = g.iter().flatten().find(|v| !v.is_finite()) {
            return Err(format!("the field gradient has an entry {v}: every ∂H_a/∂x_b must be a finite number of A/m²"));
        }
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
            chatter_band: 0.0,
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
            corrected_list: None,
            corrected_forces: Vec::new(),
            corrected_m: Vec::new(),
            held: None,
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

    /// The chatter dead band, N: a contact whose unclipped force is within ±`band` keeps its
    /// sign and its run of flips on that step, so a contact that carries next to no load does
    /// not count toward the guard's chatter test (0, the default: every step counts).
    pub fn set_chatter_band(&mut self, band: f64) {
        self.chatter_band = band;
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
    /// The instruction set the pair loops, the contact pass, the list builds and the Verlet
    /// halves run ([`Isa`]; at most [`Isa::best`]).
    pub fn isa(&self) -> Isa {
        self.list.isa()
    }

    /// Run the loops on `isa` (at most the CPU's best) from now on: the lists are rebuilt for
    /// it (their rows are padded to its vector width).
    pub fn set_isa(&mut self, isa: Isa) {
        self.list.set_isa(isa);
        self.rebuild_lists();
    }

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
            self.add_pair_corrections();
            false
        } else {
            self.magnetic_forces_with(Some(terms))?
        };
        if let Some(h) = self.held.as_mut() {
            // (a split loop's near pairs, which ride with the contacts, are refused with held
            // layers: `self.f` is the whole magnetic force here)
            h.magnetic.copy_from_slice(&self.f);
        }
        self.contact_forces(terms, near, evaluated);
        self.apply_held(terms.drag);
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
        let hn = norm(h);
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
        self.add_pair_corrections();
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

    /// Kinetic energy, J.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.p.len()).map(|i| 0.5 * self.p.mass[i] * (0..3).map(|k| self.p.v[k][i].powi(2)).sum::<f64>()).sum()
    }
}
