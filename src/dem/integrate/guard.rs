use super::*;

/// Whether no value of `s` is a NaN or an infinity, without a branch per value: x·0 is ±0
/// for a finite x and NaN otherwise, and the comparisons with 0 are ANDed in eight lanes (the
/// compiler vectorises them with the baseline's SSE2, which has no 64-bit integer compare for
/// the exponent bits).
pub fn all_finite(s: &[f64]) -> bool {
    let (chunks, rest) = s.as_chunks::<8>();
    let mut ok = [true; 8];
    for c in chunks {
        for k in 0..8 {
            ok[k] &= c[k] * 0.0 == 0.0;
        }
    }
    ok.iter().all(|&o| o) && rest.iter().all(|x| x * 0.0 == 0.0)
}

/// The largest of `vx[i]² + vy[i]² + vz[i]²` (0 for no spheres), in four lanes (vectorised
/// like [`all_finite`]; with both, the guard's check at 1000 spheres takes 2.5 µs against 3.2
/// with a loop per sphere);
/// a NaN is passed over (the finite check comes first).
pub(super) fn max_speed2(vx: &[f64], vy: &[f64], vz: &[f64]) -> f64 {
    let n = vx.len().min(vy.len()).min(vz.len());
    let (vx, vy, vz) = (&vx[..n], &vy[..n], &vz[..n]);
    let speed2 = |i: usize| vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    let mut top = [0.0f64; 4];
    let quads = n / 4;
    for q in 0..quads {
        for k in 0..4 {
            let s = speed2(4 * q + k);
            top[k] = if s > top[k] { s } else { top[k] };
        }
    }
    (4 * quads..n).map(speed2).chain(top).fold(0.0, |m, s| if s > m { s } else { m })
}

/// Limits of the stability guard.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardParams {
    /// Stop when an overlap exceeds this fraction of the smaller radius.
    pub max_overlap: f64,
    /// Stop when a contact's force flips sign on this many consecutive steps.
    pub chatter_steps: u32,
    /// The chatter test's dead band, a fraction of the touching force F_touch of the scene's
    /// fixed moments ([`crate::dem::scene::Scene::touching_force`]): a contact's change of sign
    /// between two steps on which its unclipped force is within ±band·F_touch is not a flip
    /// (and does not end its run). 0.01: a hundredth of what a chain's contact carries; a
    /// loaded contact that chatters swings by its load, and a growing mode leaves the band.
    /// The contacts' states are taken by the system, so a system built from a scene carries the
    /// scene's band ([`crate::dem::scene::Scene::chatter_band`], `System::set_chatter_band`).
    pub chatter_band: f64,
    /// Stop when a speed exceeds this, m/s (∞: off).
    pub max_speed: f64,
    /// Whether the guard checks at all: when on, every limit is checked after every step; off
    /// (the scene's `[guard] enabled = false`), [`Self::check`] passes every state, NaN included.
    pub enabled: bool,
}

impl Default for GuardParams {
    fn default() -> Self {
        GuardParams { max_overlap: 0.1, chatter_steps: 8, chatter_band: 0.01, max_speed: f64::INFINITY, enabled: true }
    }
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DemError {
    #[error("{0}")]
    Mutual(#[from] crate::dem::system::mutual::MutualError),
    #[error("{0}")]
    Contacts(#[from] ContactSolveError),
    #[error(
        "the implicit step of {dt:.3e} s moves sphere {particle} by {step_m:.3e} m, to {moved:.3e} m from where the lists were built, beyond half their skin ({half_skin:.3e} m), so a contact could be missed: lower dt or raise dipoles.skin_diameters"
    )]
    StepTooLong { particle: usize, moved: f64, step_m: f64, half_skin: f64, dt: f64 },
    #[error(
        "the adaptive substep fell to {dt:.3e} s, below its floor of {min_dt:.3e} s, {done:.3e} s into a step of {step:.3e} s: the error estimate was {err:.3e} R against the tolerance {tol:.3e} R (infinite: a substep carried a sphere beyond half the lists' skin); raise the tolerance or the skin, or look for a force that is not smooth"
    )]
    StepUnderflow { dt: f64, min_dt: f64, step: f64, done: f64, err: f64, tol: f64 },
    #[error(
        "unstable at step {step} (t = {time:.4e} s): {what} at particle {particle}; dt = {dt:.3e} s against the stable-step estimates {estimates}"
    )]
    Unstable { step: u64, time: f64, particle: usize, trip: Trip, what: String, dt: f64, estimates: String },
}

/// Which limit of the guard a run crossed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Trip {
    NotFinite,
    Overlap,
    Chatter,
    Speed,
    /// A step longer than half the lists' skin.
    Reach,
}

impl Trip {
    pub fn name(self) -> &'static str {
        match self {
            Trip::NotFinite => "not finite",
            Trip::Overlap => "overlap",
            Trip::Chatter => "chatter",
            Trip::Speed => "speed",
            Trip::Reach => "reach",
        }
    }
}

impl GuardParams {
    /// Check the state after a step; `Err` names what was crossed.
    pub fn check(&self, sys: &System, step: u64, dt: f64) -> Result<(), DemError> {
        if !self.enabled {
            return Ok(());
        }
        let fail = |particle: usize, trip: Trip, what: String| {
            let e = StepEstimates::of(sys);
            Err(DemError::Unstable { step, time: step as f64 * dt, particle, trip, what, dt, estimates: e.describe() })
        };
        // A vectorisable pass over the bits first, the sphere only when something is wrong.
        let n = sys.p.len();
        let mut finite = all_finite(sys.f.as_flattened());
        for k in 0..3 {
            finite &= all_finite(&sys.p.x[k]) & all_finite(&sys.p.v[k]);
        }
        if !finite
            && let Some(i) = (0..n)
                .find(|&i| (0..3).any(|k| !sys.p.x[k][i].is_finite() || !sys.p.v[k][i].is_finite() || !sys.f[i][k].is_finite()))
        {
            return fail(i, Trip::NotFinite, "a position, velocity or force is not finite".into());
        }
        let st = &sys.stats;
        if st.max_overlap_ratio > self.max_overlap {
            return fail(
                st.max_overlap_particle,
                Trip::Overlap,
                format!("overlap {:.3} R exceeds the limit {:.3} R", st.max_overlap_ratio, self.max_overlap),
            );
        }
        if st.worst_run.2 >= self.chatter_steps {
            let (i, j, run) = st.worst_run;
            let with = if j == usize::MAX { "a wall".to_string() } else { format!("particle {j}") };
            return fail(
                i,
                Trip::Chatter,
                format!(
                    "contact chatter: its force against {with} changed sign on {run} consecutive steps ({} contacts flipped this step)",
                    st.flips
                ),
            );
        }
        let [vx, vy, vz] = &sys.p.v;
        let (vx, vy, vz) = (&vx[..n], &vy[..n], &vz[..n]);
        let speed2 = |i: usize| vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
        // A step longer than half the lists' skin may carry a sphere past a pair or a contact
        // that the lists do not hold: a speed bound of skin/(2dt), whatever `max_speed`. An
        // adaptive step's velocities are its last substep's displacement over that substep.
        let h = sys.implicit.last_substep.map_or(dt, |h| h.min(dt));
        let reach = 0.5 * sys.list.skin / h;
        let bound = self.max_speed.min(reach);
        if max_speed2(vx, vy, vz).sqrt() > bound {
            for i in 0..n {
                let v = speed2(i).sqrt();
                if v > reach {
                    return fail(
                        i,
                        Trip::Reach,
                        format!(
                            "speed {v:.3e} m/s carries it {:.3e} m in one step, beyond half the lists' skin ({:.3e} m), so a pair or a contact could be missed",
                            v * h,
                            0.5 * sys.list.skin
                        ),
                    );
                }
                if v > self.max_speed {
                    return fail(i, Trip::Speed, format!("speed {v:.3e} m/s exceeds the bound {:.3e} m/s", self.max_speed));
                }
            }
        }
        Ok(())
    }
}
