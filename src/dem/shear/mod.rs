//! The sheared scene: the particle model between two rough walls normal to the field (the
//! poles), periodic along the other two axes, the top wall moved along the shear axis at a
//! set rate or through quasi-static strain steps; the shear stress at the walls and by the
//! virial, and from them the yield stress.
//!
//! * [`crate::dem::shear_spec`]: the scene's `[shear]` table (beside the scene reader);
//! * [`setup`]: the walls' layers of held spheres and the insertion to a volume fraction;
//! * [`stress`]: the wall and virial stresses of a system;
//! * [`run`](mod@run): a sheared run and its summary;
//! * [`sweep`]: sweeps over fields and rates, the Mason number, the Bingham fit;
//! * [`stability`]: the step and the rate pushed up until the stress leaves its error;
//! * [`lammps`](mod@lammps): the sheared scene's LAMMPS deck;
//! * [`record`]: `shear.json`, written by `mrbench dem shear` and read by the particle page;
//! * [`chain`]: the exact reference, a tilted chain of point dipoles in closed form.

pub mod chain;
pub mod lammps;
pub mod record;
pub mod run;
pub mod setup;
pub mod stability;
pub mod stress;
pub mod sweep;
#[cfg(test)]
mod tests;

pub use crate::dem::shear_spec::{Protocol, ShearSpec};
pub use run::{ShearOverrides, ShearRun, Summary};
pub use stress::StressSample;
