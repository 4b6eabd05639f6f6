//! What `mrbench dem shear` writes to `shear.json` and `tau0_h.csv`, and what the particle page
//! and the valve's `--particle-tau0` read back: the same types both ways, so a renamed field is a
//! compile error, not an empty chart or a missing column.

use super::Summary;
use super::sweep::{BinghamFit, Scaling};
use crate::io::f64_or_nan;
use serde::{Deserialize, Serialize};

/// One run (or one point scaled from a run) of a sweep; its field and rate are the summary's.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointRecord {
    pub magnetisation_a_per_m: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub mason_number: f64,
    #[serde(flatten)]
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub stopped: Option<String>,
    /// The stress samples' CSV beside shear.json (rows of [`super::StressSample`]).
    pub samples_csv: String,
    /// The run's snapshots beside shear.json: a slab one diameter thick through the middle of
    /// the box, at the start of the shear and at its end (a scaled point names its run's: the
    /// same configurations).
    pub snapshots: Vec<String>,
    /// The field of the run this point is scaled from by the similarity (not run itself), A/m.
    pub scaled_from_a_per_m: Option<f64>,
}

/// The yield stress at one field: the peak of its lowest-rate run, and the Bingham fit of its
/// steady stresses (the particles' and the carrier's ηγ̇) where it has two rates or more.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct FieldRecord {
    pub field_a_per_m: f64,
    pub magnetisation_a_per_m: f64,
    pub static_yield_stress_pa: f64,
    pub static_yield_strain: f64,
    pub lowest_rate_per_s: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub mason_number: f64,
    pub bingham: Option<BinghamFit>,
}

/// shear.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShearRecord {
    pub scene: String,
    pub seed: Option<u64>,
    pub scaling: Scaling,
    /// fixed, mutual or corrected.
    pub dipoles: String,
    /// The spheres' saturation magnetisation Ms, A/m (the plateau's scale; NaN for a linear law).
    #[serde(deserialize_with = "f64_or_nan")]
    pub saturation_magnetisation_a_per_m: f64,
    pub mobile_spheres: usize,
    pub layer_spheres: usize,
    pub volume_fraction: f64,
    pub points: Vec<PointRecord>,
    pub yield_stress: Vec<FieldRecord>,
}

/// A line of `tau0_h.csv`, by increasing field. The particle model (volume fraction, dipoles) is
/// a column each, the same on every line, so a reader can say what it reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tau0Row {
    pub field_a_per_m: f64,
    pub magnetisation_a_per_m: f64,
    pub static_yield_stress_pa: f64,
    pub static_yield_strain: f64,
    pub mason_number: f64,
    /// The Bingham fit's, NaN where the field has a single rate.
    pub dynamic_yield_stress_pa: f64,
    pub dynamic_yield_stress_stderr_pa: f64,
    pub plastic_viscosity_pa_s: f64,
    pub volume_fraction: f64,
    /// fixed, mutual or corrected.
    pub dipoles: String,
}

impl Tau0Row {
    pub fn of(f: &FieldRecord, volume_fraction: f64, dipoles: &str) -> Tau0Row {
        let b = f.bingham;
        Tau0Row {
            field_a_per_m: f.field_a_per_m,
            magnetisation_a_per_m: f.magnetisation_a_per_m,
            static_yield_stress_pa: f.static_yield_stress_pa,
            static_yield_strain: f.static_yield_strain,
            mason_number: f.mason_number,
            dynamic_yield_stress_pa: b.map_or(f64::NAN, |b| b.yield_stress_pa),
            dynamic_yield_stress_stderr_pa: b.map_or(f64::NAN, |b| b.yield_stress_stderr_pa),
            plastic_viscosity_pa_s: b.map_or(f64::NAN, |b| b.plastic_viscosity_pa_s),
            volume_fraction,
            dipoles: dipoles.to_string(),
        }
    }
}
