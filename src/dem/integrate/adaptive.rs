use super::*;

/// [`OverdampedImplicit`] with Heun's scheme, each step of `dt` taken in as many substeps as its
/// error estimate asks for: the difference between the predictor (Euler) and the corrector
/// (Heun) displacement, the local error of the Euler step, at most `tol` of a sphere's radius
/// for every sphere. The corrector's step is kept (local extrapolation). After each substep
/// the longest next one is 0.9 h (tol/err)^½ (Euler's local error grows as h²), within 0.2 to
/// 2 times the last, and what is left of `dt` is split into equal substeps no longer than that;
/// a substep whose error is above `tol`, or that would carry a sphere beyond half the lists'
/// skin, is taken again shorter (0.2 to 0.9 times) from the same state. The substep
/// is kept from one call to the next, so a run of steps of `dt` takes long substeps while the
/// scene is quiet and short ones through the snaps of spheres into contact.
#[derive(Clone, Copy, Debug)]
pub struct AdaptiveHeun {
    pub params: ContactSolveParams,
    /// The error allowed per substep, as a fraction of each sphere's radius.
    pub tol: f64,
    /// The shortest substep allowed, as a fraction of `dt`: below it the step fails
    /// ([`DemError::StepUnderflow`]).
    pub min_fraction: f64,
}

impl AdaptiveHeun {
    /// The tolerance of [`Default`], a fraction of R per substep.
    pub const DEFAULT_TOL: f64 = 1e-3;
}

impl Default for AdaptiveHeun {
    fn default() -> Self {
        AdaptiveHeun { params: ContactSolveParams::default(), tol: Self::DEFAULT_TOL, min_fraction: 1e-4 }
    }
}

impl Integrator for AdaptiveHeun {
    fn name(&self) -> &'static str {
        "overdamped-implicit-adaptive"
    }
    fn terms(&self) -> ForceTerms {
        Overdamped.terms()
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        let heun = OverdampedImplicit { params: self.params, scheme: Scheme::Heun };
        let min_h = self.min_fraction * dt;
        let mut left = dt;
        let mut h = sys.implicit.next_dt.filter(|&h| h > 0.0).unwrap_or(dt).min(dt);
        loop {
            // What is left of dt in equal substeps no longer than h (a remainder below a
            // millionth of dt is taken with the last), so that no sliver of a substep follows a
            // long one.
            let parts = (left / h * (1.0 - 1e-6)).ceil().max(1.0);
            let last = parts == 1.0;
            let h_try = if last { left } else { left / parts };
            let mut st = std::mem::take(&mut sys.implicit);
            st.f_start.clone_from(&sys.f);
            let r = heun.advance(sys, h_try, &mut st);
            // The substep that would just meet tol (Euler's local error ∝ h², so the
            // estimate scales as h_try² whatever h_try was cut to).
            let (err, ideal) = match r {
                Ok(e) => {
                    let e = e.unwrap_or(0.0);
                    (e, if e > 0.0 { 0.9 * h_try * (self.tol / e).sqrt() } else { f64::INFINITY })
                }
                Err(DemError::StepTooLong { .. }) => (f64::INFINITY, 0.5 * h_try),
                Err(e) => {
                    sys.implicit = st;
                    return Err(e);
                }
            };
            if err <= self.tol {
                st.substeps += 1;
                st.last_substep = Some(h_try);
                sys.implicit = st;
                heun.finish(sys, h_try)?;
                left -= h_try;
                h = ideal.clamp(0.2 * h, 2.0 * h).min(dt);
                if last {
                    sys.implicit.next_dt = Some(h);
                    return Ok(());
                }
            } else {
                // Back to the substep's start: the positions are (the predictor put them back),
                // the forces are not.
                st.rejected += 1;
                sys.f.clone_from(&st.f_start);
                sys.implicit = st;
                h = ideal.clamp(0.2 * h_try, 0.9 * h_try);
                // (A NaN estimate makes h NaN: that stops here too, rather than retrying forever.)
                if !(h >= min_h) {
                    return Err(DemError::StepUnderflow { dt: h, min_dt: min_h, step: dt, done: dt - left, err, tol: self.tol });
                }
            }
        }
    }
}
