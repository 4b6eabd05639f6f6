use super::*;
use crate::dem::isa::Isa;

/// Velocity Verlet with drag and dashpots at the half-step velocity (LAMMPS `fix nve` +
/// `fix viscous`).
#[derive(Clone, Copy, Debug, Default)]
pub struct VelocityVerlet;

impl Integrator for VelocityVerlet {
    fn name(&self) -> &'static str {
        "verlet"
    }
    fn terms(&self) -> ForceTerms {
        ForceTerms { drag: true, contact_damping: true }
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        kick_drift(sys, dt);
        wrap(sys);
        sys.update_list();
        sys.compute_forces(self.terms()).map_err(DemError::Mutual)?;
        kick(sys, dt);
        Ok(())
    }
}

/// `$name(sys, dt)` runs `$body(sys, dt)` compiled with AVX (`$avx`) when the system runs
/// AVX2 or wider ([`System::isa`]), else as it is: the loops over the spheres then run four
/// lanes where the baseline build has two. The same operations (a division, products and
/// sums, no fused multiply-adds: Rust fuses none unasked and AVX has none), so the same bits.
/// On the paper's 1000 spheres at a 4-diameter cutoff, 2 cores, both Verlet halves so make a
/// step about 2 µs shorter (61–63 µs against 63–65): each half's division, one per sphere, is
/// most of its time. Each half is a function of its own, compiled twice: a closure handed to
/// one AVX function is not inlined into it, and so keeps two lanes.
macro_rules! with_avx {
    ($(#[$doc:meta])* $name:ident, $avx:ident, $body:ident) => {
        $(#[$doc])*
        pub(super) fn $name(sys: &mut System, dt: f64) {
            #[cfg(target_arch = "x86_64")]
            if sys.isa() >= Isa::Avx2 {
                // SAFETY: the CPU has AVX (`System::isa` is at most `Isa::best`).
                return unsafe { $avx(sys, dt) };
            }
            $body(sys, dt)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        fn $avx(sys: &mut System, dt: f64) {
            $body(sys, dt)
        }
    };
}

with_avx!(
    /// Velocity Verlet's first half: v += (dt/2m)·f, then x += dt·v, one sphere at a time (the
    /// factor formed per sphere, no buffer); with AVX when the system runs AVX2 or wider.
    kick_drift,
    kick_drift_avx,
    kick_drift_loop
);

with_avx!(
    /// Velocity Verlet's second half: v += (dt/2m)·f; with AVX when the system runs AVX2 or
    /// wider.
    kick,
    kick_avx,
    kick_loop
);

#[inline(always)]
pub(super) fn kick_drift_loop(sys: &mut System, dt: f64) {
    let n = sys.p.len();
    let (m, f) = (&sys.p.mass[..n], &sys.f[..n]);
    let ([x, y, z], [vx, vy, vz]) = (&mut sys.p.x, &mut sys.p.v);
    let (x, y, z, vx, vy, vz) = (&mut x[..n], &mut y[..n], &mut z[..n], &mut vx[..n], &mut vy[..n], &mut vz[..n]);
    for i in 0..n {
        let h = 0.5 * dt / m[i];
        vx[i] += h * f[i][0];
        x[i] += dt * vx[i];
        vy[i] += h * f[i][1];
        y[i] += dt * vy[i];
        vz[i] += h * f[i][2];
        z[i] += dt * vz[i];
    }
}

#[inline(always)]
pub(super) fn kick_loop(sys: &mut System, dt: f64) {
    let n = sys.p.len();
    let (m, f) = (&sys.p.mass[..n], &sys.f[..n]);
    let [vx, vy, vz] = &mut sys.p.v;
    let (vx, vy, vz) = (&mut vx[..n], &mut vy[..n], &mut vz[..n]);
    for i in 0..n {
        let h = 0.5 * dt / m[i];
        vx[i] += h * f[i][0];
        vy[i] += h * f[i][1];
        vz[i] += h * f[i][2];
    }
}
