use super::*;

/// What one pair of the corrected pass costs in dipole pair terms: the pass adds 78 µs to a
/// 72 µs Verlet step on the paper's start at 6 d (criterion `verlet_step_corrected_cutoff_6d`
/// against `verlet_step_cutoff_6d`) over its 9182 list pairs, where the dipole loop evaluates
/// 85 034 pairs; 78/72 × 85 034 / 9182 ≈ 10.
pub(super) const CORRECTED_PAIR_COST: u64 = 10;

/// What the corrections cost where the dipole loop adds them, in dipole pair terms per hundred
/// listed pairs: a Verlet step on the paper's start at 6 d takes 1.24–1.29× one of fixed
/// dipoles (the models alternating in one process, one thread; `cargo bench --bench suite --
/// verlet_step_` compares them too), so about a quarter of a step more.
pub(super) const CORRECTED_IN_LOOP_PERCENT: u64 = 25;

impl System {
    /// Whether the dipole loop over `rc2` (m², rin2 the far part's inner bound) adds the
    /// corrected pair model itself ([`kernels::Parallel::corrected`]): fixed moments along a
    /// uniform field over a cutoff list that holds every pair within r_out, no split loop, and
    /// a loop that can ([`kernels::parallel_list_fuses_correction`]). Otherwise
    /// [`System::add_pair_corrections`] runs its own pass.
    pub(super) fn correction_in_loop(&self, rc2: f64, rin2: f64) -> bool {
        let Some(model) = self.inter.corrected.as_deref() else { return false };
        rin2 == 0.0
            && self.inter.far.is_none()
            && self.inter.cutoff.is_some()
            && model.r_out * model.r_out <= rc2
            && self.parallel_direction().is_some()
            && kernels::parallel_list_fuses_correction(self.list.isa(), self.period())
    }

    /// The corrected pair model's additions to `self.f` where the dipole loop has not added
    /// them ([`System::correction_in_loop`]): for each pair within its r_out, what the
    /// correction functions add to the point-dipole force of the fixed moments along the
    /// field, +ΔF on i and −ΔF on j. The pairs come from a list of their own (contact candidates
    /// at reach r_out, rebuilt by the same Verlet criterion), so the dipole loop and the contact
    /// pass keep their own reach; the loop runs in list order on one thread, so the sums do not
    /// depend on the thread count.
    pub(super) fn add_pair_corrections(&mut self) {
        let Some(model) = self.inter.corrected.clone() else { return };
        if self.correction_in_loop(self.inter.cutoff.map_or(f64::INFINITY, |rc| rc * rc), 0.0) {
            self.pair_evaluations += CORRECTED_IN_LOOP_PERCENT * self.list.dipole_pairs(self.p.len()) as u64 / 100;
            return;
        }
        let h = self.inter.h_ext;
        let hn = norm(h);
        if hn == 0.0 {
            return;
        }
        let e = [h[0] / hn, h[1] / hn, h[2] / hn];
        let n = self.p.len();
        let list = match self.corrected_list.take() {
            Some((count, mut l)) if count == n => {
                if l.needs_rebuild(&self.p, &self.sbox) {
                    l.build(&self.p, &self.sbox);
                }
                l
            }
            _ => NeighborList::new(&self.p, &self.sbox, Some(0.0), self.inter.skin, Some(model.r_out)),
        };
        moments_along(&self.p, e, &mut self.corrected_m);
        let (x, sbox, m) = (&self.p.x, &self.sbox, &self.corrected_m);
        let period: Vec3 = std::array::from_fn(|k| if sbox.faces[k] == Faces::Periodic { sbox.length(k) } else { 0.0 });
        let vector = self.list.isa() == Isa::Avx512;
        // each pair's addition on its own (in parallel: no pair depends on another), then the
        // sums in list order on one thread, so the bits do not depend on the thread count
        let extra = &mut self.corrected_forces;
        extra.resize(list.contact.len(), [0.0; 3]);
        // on the team that runs the dipole loop (rayon's threads would contend with its
        // helpers for the cores)
        const CHUNK: usize = 1024;
        let mut chunks: Vec<&mut [Vec3]> = extra.chunks_mut(CHUNK).collect();
        let pairs_all = &list.contact;
        crate::dem::team::for_each_mut(&mut chunks, |b, out| {
            let pairs = &pairs_all[b * CHUNK..(b * CHUNK + out.len())];
            #[cfg(target_arch = "x86_64")]
            if vector {
                // SAFETY: the list's instruction set is at most what the CPU has (Isa::best),
                // its pairs index the spheres, and `out` is as long as `pairs`.
                unsafe { super::corrected_x86::extra_forces_avx512(&model, [&x[0], &x[1], &x[2]], m, e, period, pairs, out) };
                return;
            }
            for (o, &(i, j)) in out.iter_mut().zip(pairs) {
                let (i, j) = (i as usize, j as usize);
                let d: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, x[k][i] - x[k][j]));
                *o = model.extra_force(m[i], m[j], e, d);
            }
        });
        for (df, &(i, j)) in extra.iter().zip(&list.contact) {
            // the list's pairs beyond r_out (about half of them) add nothing
            if *df == [0.0; 3] {
                continue;
            }
            let (i, j) = (i as usize, j as usize);
            for k in 0..3 {
                self.f[i][k] += df[k];
                self.f[j][k] -= df[k];
            }
        }
        // counted with the dipole pair terms at their cost in them, so the study's cost per ms
        // carries the pass
        self.pair_evaluations += CORRECTED_PAIR_COST * list.contact.len() as u64;
        self.corrected_list = Some((n, list));
    }
}

impl System {
    /// What the corrected pair model adds to the point dipoles' magnetic energy, J (0 without
    /// it): over a list built afresh at the present positions, in its order. For reports.
    pub(super) fn corrected_energy(&self) -> f64 {
        let Some(model) = self.inter.corrected.as_deref() else { return 0.0 };
        let h = self.inter.h_ext;
        let hn = norm(h);
        if hn == 0.0 {
            return 0.0;
        }
        let e = [h[0] / hn, h[1] / hn, h[2] / hn];
        let list = NeighborList::new(&self.p, &self.sbox, Some(0.0), self.inter.skin, Some(model.r_out));
        let mut m = Vec::new();
        moments_along(&self.p, e, &mut m);
        list.contact
            .iter()
            .map(|&(i, j)| {
                let (i, j) = (i as usize, j as usize);
                let d: Vec3 = std::array::from_fn(|k| self.sbox.wrap_delta(k, self.p.x[k][i] - self.p.x[k][j]));
                model.extra_energy(m[i], m[j], e, d)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::model::magnetization::{Demagnetisation, Linear};
    use crate::dem::model::pair_correction::{CorrectedPairs, DEFAULT_INTERVALS, PairCorrection};
    use crate::dem::model::two_sphere::{ExactParams, TwoSpheres};
    use std::sync::Arc;

    const A: f64 = 2.5e-6;
    const CHI: f64 = 5.25;

    fn inter(cutoff: Option<f64>) -> Interactions {
        // a linear sphere with demagnetisation: its fixed moment is the exact isolated one,
        // 4πa³ χ/(χ+3) H, so the corrected pair force is the exact force
        let table = PairCorrection::build(CHI, DEFAULT_INTERVALS, 1e-10).unwrap();
        Interactions {
            sphere: Sphere { law: Arc::new(Linear { chi: CHI }), demag: Demagnetisation::Sphere },
            h_ext: [0.0, 0.0, -2e5],
            dipoles: DipoleModel::Fixed,
            cutoff,
            skin: 0.2 * A,
            contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
            viscosity: 0.0,
            far: None,
            corrected: Some(Arc::new(CorrectedPairs { table, radius: A, r_full: 5.0 * A, r_out: 6.0 * A })),
        }
    }

    #[test]
    fn a_pair_feels_the_exact_two_sphere_force() {
        let spheres = TwoSpheres { chi: CHI, a1: A, a2: A };
        for (gap, angle) in [(0.02, 0.0), (0.3, 0.9f64), (1.0, std::f64::consts::FRAC_PI_2)] {
            let r = (2.0 + gap) * A;
            let pos = [[40e-6; 3], [40e-6 + r * angle.sin(), 40e-6, 40e-6 - r * angle.cos()]];
            let mut sys = System::new(Particles::new(&pos, &[A, A], 7800.0), SimBox::walled_cube(80e-6), inter(None)).unwrap();
            sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).unwrap();
            let d = [r * angle.sin(), 0.0, -r * angle.cos()];
            let want = spheres.solve(r, &ExactParams::default()).unwrap().force_vector([0.0, 0.0, -2e5], d);
            let scale = norm(want);
            // the table's interpolation error (test pair_correction::interpolation_error_is_small)
            for k in 0..3 {
                assert!((sys.f[1][k] - want[k]).abs() < 1e-4 * scale, "gap {gap}: {:?} vs exact {want:?}", sys.f[1]);
                assert_eq!(sys.f[0][k], -sys.f[1][k]);
            }
        }
    }

    #[test]
    fn forces_sum_to_zero_and_do_not_depend_on_the_threads() {
        let sbox = SimBox::walled_cube(40e-6);
        let pos = crate::dem::scene::random_insertion(&sbox, A, 120, 7).unwrap();
        let run = |threads: usize| {
            let sys = System::new(Particles::new(&pos, &vec![A; pos.len()], 7800.0), sbox, inter(Some(6.0 * 2.0 * A)));
            let mut sys = sys.unwrap();
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| sys.compute_forces(ForceTerms { drag: false, contact_damping: false })).unwrap();
            sys.f
        };
        let one = run(1);
        assert_eq!(one, run(3));
        let scale = one.iter().map(|f| norm(*f)).fold(0.0, f64::max);
        for k in 0..3 {
            let total: f64 = one.iter().map(|f| f[k]).sum();
            assert!(total.abs() < 1e-12 * scale * one.len() as f64, "net force {total:e} N on axis {k}");
        }
    }

    #[test]
    fn the_vector_path_agrees_with_the_scalar_one() {
        // walled and periodic, at a start with near contacts, the field along z and tilted,
        // half rows and full; every path the CPU has (on AVX-512, the corrections inside the
        // dipole loop) against the portable one, to round-off of the
        // largest force
        let tilted = [0.6e5, -0.4e5, -1.8e5];
        for (faces, h, full) in [
            ([Faces::Walls; 3], None, false),
            ([Faces::Walls; 3], None, true),
            ([Faces::Walls; 3], Some(tilted), false),
            ([Faces::Periodic; 3], None, false),
        ] {
            let sbox = SimBox { faces, ..SimBox::walled_cube(40e-6) };
            let pos = crate::dem::scene::random_insertion(&sbox, A, 150, 3).unwrap();
            let forces = |isa: Isa| {
                let p = Particles::new(&pos, &vec![A; pos.len()], 7800.0);
                let mut inter = inter(Some(7.0 * A));
                inter.h_ext = h.unwrap_or(inter.h_ext);
                let mut sys = System::new(p, sbox, inter).unwrap();
                sys.list.full = full;
                sys.set_isa(isa);
                sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).unwrap();
                sys.f
            };
            let reference = forces(Isa::Portable);
            let scale = reference.iter().map(|f| norm(*f)).fold(0.0, f64::max);
            for isa in Isa::available() {
                for (a, b) in forces(isa).iter().zip(&reference) {
                    for k in 0..3 {
                        assert!(
                            (a[k] - b[k]).abs() <= 1e-12 * scale,
                            "{isa:?} {faces:?} field {h:?} full {full}: {a:?} vs portable {b:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_corrections_in_the_dipole_loop_are_the_separate_pass() {
        // where the dipole loop adds the corrections (AVX-512, walled or periodic), its forces
        // against the dipole loop without them plus the separate pass of the same instruction
        // set, which holds each pair's addition on its own: round-off of the largest force.
        if !Isa::available().contains(&Isa::Avx512) {
            return;
        }
        for faces in [[Faces::Walls; 3], [Faces::Periodic; 3]] {
            let sbox = SimBox { faces, ..SimBox::walled_cube(40e-6) };
            let pos = crate::dem::scene::random_insertion(&sbox, A, 150, 5).unwrap();
            let system = |corrected: bool| {
                let mut inter = inter(Some(7.0 * A));
                if !corrected {
                    inter.corrected = None;
                }
                let mut sys = System::new(Particles::new(&pos, &vec![A; pos.len()], 7800.0), sbox, inter).unwrap();
                sys.set_isa(Isa::Avx512);
                sys
            };
            let mut fused = system(true);
            assert!(fused.correction_in_loop(49.0 * A * A, 0.0), "{faces:?}");
            fused.magnetic_forces().unwrap();
            // the point dipoles' forces, then the separate pass over the same spheres
            let mut apart = system(false);
            apart.magnetic_forces().unwrap();
            apart.inter.corrected = fused.inter.corrected.clone();
            // (without a cutoff the dipole loop cannot hold the corrections: the pass runs)
            apart.inter.cutoff = None;
            assert!(!apart.correction_in_loop(f64::INFINITY, 0.0));
            apart.add_pair_corrections();
            let scale = fused.f.iter().map(|f| norm(*f)).fold(0.0, f64::max);
            let mut largest = 0.0f64;
            for (a, b) in fused.f.iter().zip(&apart.f) {
                for k in 0..3 {
                    largest = largest.max((a[k] - b[k]).abs() / scale);
                }
            }
            // per sphere some tens of terms below the largest force, summed in another order
            // (3.3e-15 measured, walled)
            assert!(largest <= 64.0 * f64::EPSILON, "{faces:?}: largest difference {largest:e} of the largest force");
        }
    }

    #[test]
    fn the_energy_is_the_exact_pair_energy_and_its_slope_the_force() {
        // along the line of centres, the exact pair's interaction energy −(μ0/2) H² (α∥ − 2α₀)
        // and, inside the full range, a central difference of the energy against the force
        let spheres = TwoSpheres { chi: CHI, a1: A, a2: A };
        let h = 2e5;
        let energy = |r: f64| {
            let pos = [[40e-6; 3], [40e-6, 40e-6, 40e-6 - r]];
            let sys = System::new(Particles::new(&pos, &[A, A], 7800.0), SimBox::walled_cube(80e-6), inter(None)).unwrap();
            sys.magnetic_energy()
        };
        for gap in [0.05, 0.5] {
            let r = (2.0 + gap) * A;
            let ex = spheres.solve(r, &ExactParams::default()).unwrap();
            let want = -0.5 * crate::units::MU0 * h * h * (ex.axial.alpha - 2.0 * spheres.isolated_polarisability(0));
            let got = energy(r);
            assert!((got - want).abs() < 1e-4 * want.abs(), "gap {gap}: energy {got:e} J against exact {want:e} J");
            let step = 1e-4 * gap * A;
            let slope = (energy(r + step) - energy(r - step)) / (2.0 * step);
            let force = ex.force_coenergy(h, 0.0)[0];
            assert!(
                (-slope - force).abs() < 1e-3 * force.abs(),
                "gap {gap}: −dU/dr {:e} N against the force {force:e} N",
                -slope
            );
        }
    }
}
