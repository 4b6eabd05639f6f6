use super::*;

/// First-order overdamped dynamics, v = F / (6πμR).
#[derive(Clone, Copy, Debug, Default)]
pub struct Overdamped;

impl Integrator for Overdamped {
    fn name(&self) -> &'static str {
        "overdamped"
    }
    fn terms(&self) -> ForceTerms {
        ForceTerms { drag: false, contact_damping: false }
    }
    fn step(&self, sys: &mut System, dt: f64) -> Result<(), DemError> {
        for i in 0..sys.p.len() {
            let g = 6.0 * PI * sys.inter.viscosity * sys.p.radius[i];
            for k in 0..3 {
                sys.p.v[k][i] = sys.f[i][k] / g;
                sys.p.x[k][i] += dt * sys.p.v[k][i];
            }
        }
        wrap(sys);
        sys.update_list();
        sys.compute_forces(self.terms()).map_err(DemError::Mutual)
    }
}
