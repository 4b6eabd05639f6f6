//! What `mrbench dem shear` writes to `shear.json`, and what the particle page reads back: the
//! same types both ways, so a renamed field is a compile error, not an empty chart.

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
    /// the box, at the start of the shear and at its end.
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
