//! The DEM scene file (TOML). Names become types here and nowhere else; every key states its
//! unit. The paper's test is `reference/dem/paper.toml`:
//!
//! ```toml
//! [particles]
//! count = 1000              # or porosity = 0.865 (fraction of the box not solid)
//! radius_m = 2.5e-6
//! density_kg_m3 = 7800.0
//! seed = 1                  # random sequential insertion, recorded in the outputs
//! # data_file = "start.data"  # or read positions from a LAMMPS data file
//! [box]
//! size_m = [80e-6, 80e-6, 80e-6]
//! faces = ["walls", "walls", "walls"]   # or "periodic" per axis
//! [fluid]
//! viscosity_pa_s = 0.25
//! [field]
//! h_a_per_m = [0.0, 0.0, -2e5]
//! # gradient_a_per_m2 = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]  # ∂H_a/∂x_b: H_ext + G (x − x₀)
//! [magnetization]
//! law = "tanh"              # or "linear"
//! chi = 5.25
//! ms_t = 2.1                # μ0·Ms, T (tanh only)
//! demagnetisation = "none"  # or "sphere": Hᵢ = H − M/3
//! [dipoles]
//! model = "fixed"           # or "mutual", or "corrected": fixed moments, pairs near contact
//!                           # with the exact two-sphere force (`model::pair_correction`)
//! # correction_full_diameters = 2.0   # corrected: the full correction out to 2 d,
//! # correction_out_diameters = 2.5    # tapered to point dipoles at 2.5 d
//! cutoff_diameters = 6.0    # or cutoff = "all"
//! # near_diameters = 1.5    # with far_every: pairs beyond 1.5 d summed every 8th step only,
//! # far_every = 8           # extrapolated in between (multiple time stepping, `system::FarField`;
//! # far_hold = "linear"     # or "constant": the last sum held)
//! [contact]
//! kn_n_per_m = 200.0
//! xi = 0.3
//! [run]
//! integrator = "verlet"     # or "overdamped"; "overdamped-implicit"(-heun, -bdf2, -adaptive): contacts implicit
//! dt_s = 1.6e-8
//! # tolerance_r = 1e-3      # overdamped-implicit-adaptive: error per substep, a fraction of R
//! steps = 500000
//! ```

use crate::dem::integrate::{AdaptiveHeun, GuardParams, Integrator, Overdamped, OverdampedImplicit, Scheme, VelocityVerlet};
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Magnetization, Sphere, Tanh};
use crate::dem::model::pair_correction::{CorrectedPairs, DEFAULT_FULL_DIAMETERS, DEFAULT_OUT_DIAMETERS};
use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3};
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, Interactions};
use crate::error::{Error, Result};
use crate::limits;
use crate::units::MU0;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    particles: ParticlesFile,
    #[serde(rename = "box")]
    sbox: BoxFile,
    fluid: FluidFile,
    field: FieldFile,
    magnetization: MagnetizationFile,
    dipoles: DipolesFile,
    contact: ContactFile,
    run: RunFile,
    #[serde(default)]
    guard: GuardFile,
    #[serde(default)]
    output: OutputFile,
    shear: Option<crate::dem::shear_spec::ShearFile>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct ParticlesFile {
    count: Option<i64>,
    porosity: Option<f64>,
    volume_fraction: Option<f64>,
    radius_m: f64,
    density_kg_m3: f64,
    #[serde(default = "one_u64")]
    seed: u64,
    data_file: Option<PathBuf>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct BoxFile {
    size_m: [f64; 3],
    #[serde(default)]
    origin_m: [f64; 3],
    #[serde(default = "walled")]
    faces: [Faces; 3],
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct FluidFile {
    viscosity_pa_s: f64,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct FieldFile {
    h_a_per_m: [f64; 3],
    /// ∂H_a/∂x_b, A/m² (row a, column b): a non-uniform field H_ext + G (x − x₀).
    gradient_a_per_m2: Option<[[f64; 3]; 3]>,
    /// x₀, m [default: the box centre].
    gradient_origin_m: Option<[f64; 3]>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct MagnetizationFile {
    law: LawName,
    chi: f64,
    ms_t: Option<f64>,
    #[serde(default)]
    demagnetisation: Demagnetisation,
}

/// The magnetisation laws a scene names.
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum LawName {
    Linear,
    Tanh,
}

/// The dipole models a scene names.
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum ModelName {
    Fixed,
    Mutual,
    Corrected,
}

/// `cutoff = "all"`: every pair.
#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum AllPairs {
    All,
}

/// How a split dipole loop carries its far forces between far sums.
#[derive(Deserialize, Debug, Clone, Copy, Default)]
#[serde(rename_all = "lowercase")]
enum FarHold {
    /// Extrapolated along the line through the last two sums.
    #[default]
    Linear,
    /// The last sum held.
    Constant,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct DipolesFile {
    model: ModelName,
    cutoff_diameters: Option<f64>,
    cutoff: Option<AllPairs>,
    skin_diameters: Option<f64>,
    near_diameters: Option<f64>,
    far_every: Option<i64>,
    far_hold: Option<FarHold>,
    mutual_tolerance: Option<f64>,
    mutual_relaxation: Option<f64>,
    mutual_max_iterations: Option<i64>,
    /// Anderson acceleration's depth (0: the relaxed fixed-point iteration alone).
    mutual_anderson: Option<i64>,
    correction_full_diameters: Option<f64>,
    correction_out_diameters: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct ContactFile {
    kn_n_per_m: f64,
    xi: f64,
    #[serde(default = "yes")]
    no_tension: bool,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
struct RunFile {
    integrator: IntegratorKind,
    dt_s: f64,
    steps: i64,
    #[serde(default = "thousand")]
    metrics_every: i64,
    dump_every: Option<i64>,
    /// The adaptive integrator's error per substep, a fraction of R.
    tolerance_r: Option<f64>,
}

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
struct GuardFile {
    max_overlap_r: Option<f64>,
    chatter_steps: Option<i64>,
    /// The chatter test's dead band, a fraction of the touching force.
    chatter_band_f_touch: Option<f64>,
    max_speed_m_s: Option<f64>,
    enabled: Option<bool>,
}

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
struct OutputFile {
    /// Gap below which two spheres count as touching in the analysis, in radii.
    contact_gap_r: Option<f64>,
}

fn one_u64() -> u64 {
    1
}
fn walled() -> [Faces; 3] {
    [Faces::Walls; 3]
}
fn yes() -> bool {
    true
}
fn thousand() -> i64 {
    1000
}

/// Which integrator a scene or flag names. A scene names it as `run.integrator` does
/// (`"overdamped-implicit"`); the outputs write the variant's name (`"OverdampedImplicit"`),
/// which reads back too.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, Deserialize)]
pub enum IntegratorKind {
    #[serde(rename(deserialize = "verlet"), alias = "Verlet")]
    Verlet,
    #[serde(rename(deserialize = "overdamped"), alias = "Overdamped")]
    Overdamped,
    /// Overdamped with implicit contacts.
    #[serde(rename(deserialize = "overdamped-implicit"), alias = "OverdampedImplicit")]
    OverdampedImplicit,
    /// The same with Heun's corrector on the magnetic forces.
    #[serde(rename(deserialize = "overdamped-implicit-heun"), alias = "OverdampedImplicitHeun")]
    OverdampedImplicitHeun,
    /// The same as a second-order backward difference (SBDF2).
    #[serde(rename(deserialize = "overdamped-implicit-bdf2"), alias = "OverdampedImplicitBdf2")]
    OverdampedImplicitBdf2,
    /// Heun's, each step in substeps of a length its error estimate chooses.
    #[serde(rename(deserialize = "overdamped-implicit-adaptive"), alias = "OverdampedImplicitAdaptive")]
    OverdampedImplicitAdaptive,
}

impl IntegratorKind {
    /// The integrator a name (as in a scene's `run.integrator`) gives; serde's message, which
    /// lists the names, otherwise.
    pub fn parse(s: &str) -> std::result::Result<Self, String> {
        use serde::de::IntoDeserializer;
        let de: serde::de::value::StrDeserializer<'_, serde::de::value::Error> = s.into_deserializer();
        IntegratorKind::deserialize(de).map_err(|e| e.to_string())
    }
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Verlet => "verlet",
            IntegratorKind::Overdamped => "overdamped",
            IntegratorKind::OverdampedImplicit => "overdamped-implicit",
            IntegratorKind::OverdampedImplicitHeun => "overdamped-implicit-heun",
            IntegratorKind::OverdampedImplicitBdf2 => "overdamped-implicit-bdf2",
            IntegratorKind::OverdampedImplicitAdaptive => "overdamped-implicit-adaptive",
        }
    }
    /// The integrator, an adaptive one at its default tolerance.
    pub fn integrator(self) -> Box<dyn Integrator> {
        self.integrator_with(AdaptiveHeun::DEFAULT_TOL)
    }
    /// The integrator; `tol` is the adaptive step's error per substep, a fraction of R (the
    /// others have none).
    pub fn integrator_with(self, tol: f64) -> Box<dyn Integrator> {
        match self {
            IntegratorKind::Verlet => Box::new(VelocityVerlet),
            IntegratorKind::Overdamped => Box::new(Overdamped),
            IntegratorKind::OverdampedImplicit => Box::new(OverdampedImplicit::default()),
            IntegratorKind::OverdampedImplicitHeun => Box::new(OverdampedImplicit { scheme: Scheme::Heun, ..Default::default() }),
            IntegratorKind::OverdampedImplicitBdf2 => Box::new(OverdampedImplicit { scheme: Scheme::Bdf2, ..Default::default() }),
            IntegratorKind::OverdampedImplicitAdaptive => Box::new(AdaptiveHeun { tol, ..Default::default() }),
        }
    }
}

/// Where the start positions come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// Random sequential insertion of `count` spheres with this seed.
    Random { count: usize, seed: u64 },
    /// A LAMMPS data file (atom style hybrid sphere dipole or sphere).
    DataFile(PathBuf),
}

/// A scene, typed.
#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub start: Start,
    pub radius: f64,
    pub density: f64,
    pub sbox: SimBox,
    pub inter: Interactions,
    /// The cutoff as given, in diameters (`None`: all pairs).
    pub cutoff_diameters: Option<f64>,
    pub integrator: IntegratorKind,
    pub dt: f64,
    pub steps: u64,
    pub metrics_every: u64,
    pub dump_every: Option<u64>,
    /// The adaptive integrator's error per substep, a fraction of R (`run.tolerance_r`).
    pub tolerance: f64,
    pub guard: GuardParams,
    /// Gap below which two spheres count as touching in the analysis, m.
    pub contact_gap: f64,
    /// The magnetisation law's parameters, for exports and reports.
    pub law: LawSpec,
    /// A uniform gradient of the external field, if the field is not uniform.
    pub gradient: Option<crate::dem::system::FieldGradient>,
    /// How the top wall moves, in a sheared scene (`mrbench dem shear`).
    pub shear: Option<crate::dem::shear_spec::ShearSpec>,
}

/// The magnetisation law as written, so that exports can restate it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LawSpec {
    pub tanh: bool,
    pub chi: f64,
    /// Saturation magnetisation, A/m (tanh only).
    pub ms: f64,
    pub demagnetisation: bool,
}

impl Scene {
    /// The force between two touching spheres of the scene on the field's axis with its fixed
    /// moments, 6(μ0/4π)m²/(2R)⁴, N (0 without a field).
    pub fn touching_force(&self) -> f64 {
        let m = self.inter.fixed_moment(self.radius);
        let m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
        6.0 * crate::dem::model::dipole::MU0_4PI * m2 / (2.0 * self.radius).powi(4)
    }

    /// The guard's chatter dead band in newtons: its fraction of [`Self::touching_force`].
    pub fn chatter_band(&self) -> f64 {
        self.guard.chatter_band * self.touching_force()
    }

    /// Read and check a scene file.
    pub fn read(path: &Path) -> Result<Self> {
        let file: SceneFile = crate::toml_file::read_toml(path)?;
        Self::from_file(file, path)
    }

    /// Parse a scene from text (`path` names it in errors and anchors relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let file: SceneFile = crate::toml_file::parse_toml(text, path)?;
        Self::from_file(file, path)
    }

    fn from_file(f: SceneFile, path: &Path) -> Result<Self> {
        let bad = |key: &str, msg: String| Error::input(path, format!("{key}: {msg}"));
        let positive = |key: &str, v: f64| -> Result<f64> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad(key, format!("expected a positive number, found {}", limits::num(v))))
            }
        };
        let ranged = |key: &str, v: f64, r: &limits::Range| r.check(v).map_err(|m| bad(key, m));
        let count = |key: &str, v: i64, c: &limits::Count| c.check(v).map_err(|m| bad(key, m));
        let radius = ranged("particles.radius_m", f.particles.radius_m, &limits::SPHERE_RADIUS)?;
        let density = positive("particles.density_kg_m3", f.particles.density_kg_m3)?;
        for k in 0..3 {
            ranged("box.size_m", f.sbox.size_m[k], &limits::DEM_LENGTH)?;
            if !(f.sbox.origin_m[k].abs() <= limits::DEM_LENGTH.max) {
                return Err(bad(
                    "box.origin_m",
                    format!(
                        "expected finite coordinates within ±{} m, found {}",
                        limits::num(limits::DEM_LENGTH.max),
                        limits::num(f.sbox.origin_m[k])
                    ),
                ));
            }
        }
        let faces = f.sbox.faces;
        let lo = f.sbox.origin_m;
        let hi = [lo[0] + f.sbox.size_m[0], lo[1] + f.sbox.size_m[1], lo[2] + f.sbox.size_m[2]];
        let sbox = SimBox { lo, hi, faces };
        let base = path.parent().unwrap_or(Path::new("."));
        let shear = match &f.shear {
            None => None,
            Some(sh) => Some(crate::dem::shear_spec::parse(sh, &sbox, radius, f.field.h_a_per_m).map_err(|(k, m)| bad(k, m))?),
        };
        // The solid fraction's volume: a sheared scene's gap between its layers, else the box.
        let volume = shear.map_or(sbox.volume(), |s| s.gap_volume(&sbox, radius));
        let p = &f.particles;
        let solid = match (p.porosity, p.volume_fraction) {
            (Some(phi), None) => Some(("particles.porosity", phi, 1.0 - phi)),
            (None, Some(phi)) => Some(("particles.volume_fraction", phi, phi)),
            (None, None) => None,
            _ => return Err(bad("particles", "give porosity or volume_fraction, not both".into())),
        };
        let start = match (&p.data_file, p.count, solid) {
            (Some(d), None, None) => Start::DataFile(base.join(d)),
            (None, Some(c), None) => {
                Start::Random { count: count("particles.count", c, &limits::PARTICLES)? as usize, seed: p.seed }
            }
            (None, None, Some((key, given, solid))) if given > 0.0 && given < 1.0 => {
                let c = (solid * volume / crate::dem::model::particles::sphere_volume(radius)).round();
                let c = limits::PARTICLES.check_u64(c as u64).map_err(|m| {
                    let name = key.trim_start_matches("particles.").replace('_', " ");
                    bad(key, format!("{name} {given} of this box gives {c:.0} spheres of radius {radius:e} m: {m}"))
                })?;
                Start::Random { count: c as usize, seed: p.seed }
            }
            (None, None, Some((key, given, _))) => {
                return Err(bad(key, format!("expected a fraction between 0 and 1, found {}", limits::num(given))));
            }
            _ => {
                return Err(bad(
                    "particles",
                    "give exactly one of count (> 0), porosity or volume_fraction (between 0 and 1) or data_file".into(),
                ));
            }
        };
        if shear.is_some() {
            if let Start::DataFile(_) = start {
                return Err(bad(
                    "particles.data_file",
                    "a sheared scene starts from a random insertion between its layers".into(),
                ));
            }
            if f.dipoles.near_diameters.is_some() {
                return Err(bad(
                    "dipoles.near_diameters",
                    "a sheared scene's stress takes the magnetic forces apart from the contacts, which a split loop's near pairs in the contact pass do not allow".into(),
                ));
            }
            if f.field.gradient_a_per_m2.is_some() {
                return Err(bad("field.gradient_a_per_m2", "a sheared scene's field is uniform".into()));
            }
            if !matches!(f.run.integrator, IntegratorKind::Verlet | IntegratorKind::Overdamped) {
                return Err(bad(
                    "run.integrator",
                    format!(
                        "a sheared scene runs \"verlet\" or \"overdamped\" (held walls move with the explicit steps), not \"{}\"",
                        f.run.integrator.name()
                    ),
                ));
            }
        }
        let viscosity = ranged("fluid.viscosity_pa_s", f.fluid.viscosity_pa_s, &limits::VISCOSITY)?;
        let h = f.field.h_a_per_m;
        let h_abs = crate::dem::model::particles::norm(h);
        if !(h_abs == 0.0 || limits::FIELD.check(h_abs).is_ok()) {
            return Err(bad(
                "field.h_a_per_m",
                format!(
                    "[{}, {}, {}]: |H| = {} A/m: {}, or 0",
                    limits::num(h[0]),
                    limits::num(h[1]),
                    limits::num(h[2]),
                    limits::num(h_abs),
                    limits::FIELD.expected()
                ),
            ));
        }
        let m = &f.magnetization;
        positive("magnetization.chi", m.chi)?;
        let (law, spec): (Arc<dyn Magnetization>, LawSpec) = match m.law {
            LawName::Linear => {
                (Arc::new(Linear { chi: m.chi }), LawSpec { tanh: false, chi: m.chi, ms: f64::NAN, demagnetisation: false })
            }
            LawName::Tanh => {
                let ms_t = m.ms_t.ok_or_else(|| bad("magnetization.ms_t", "the tanh law needs ms_t = μ0·Ms in T".into()))?;
                let ms = positive("magnetization.ms_t", ms_t)? / MU0;
                (Arc::new(Tanh { chi: m.chi, ms }), LawSpec { tanh: true, chi: m.chi, ms, demagnetisation: false })
            }
        };
        let demag = m.demagnetisation;
        let spec = LawSpec { demagnetisation: demag == Demagnetisation::Sphere, ..spec };
        let d = &f.dipoles;
        let mut mp = MutualParams::default();
        if let Some(t) = d.mutual_tolerance {
            mp.tol = positive("dipoles.mutual_tolerance", t)?;
        }
        if let Some(w) = d.mutual_relaxation {
            if !(w > 0.0 && w <= 1.0) {
                return Err(bad("dipoles.mutual_relaxation", format!("expected 0 < ω ≤ 1, found {w}")));
            }
            mp.relaxation = w;
        }
        if let Some(n) = d.mutual_max_iterations {
            mp.max_iter = count("dipoles.mutual_max_iterations", n, &limits::ITERATIONS)? as usize;
        }
        if let Some(a) = d.mutual_anderson {
            mp.anderson = count("dipoles.mutual_anderson", a, &limits::ANDERSON_DEPTH)? as usize;
        }
        let dipoles = match d.model {
            ModelName::Fixed | ModelName::Corrected => DipoleModel::Fixed,
            ModelName::Mutual => DipoleModel::Mutual(mp),
        };
        let corrected = match d.model {
            ModelName::Corrected => {
                let sphere = Sphere { law: law.clone(), demag };
                let gradient = f.field.gradient_a_per_m2.is_some();
                Some(Arc::new(corrected_pairs(d, &sphere, h_abs, radius, gradient).map_err(|(key, m)| bad(key, m))?))
            }
            _ if d.correction_full_diameters.is_some() || d.correction_out_diameters.is_some() => {
                return Err(bad(
                    "dipoles",
                    "correction_full_diameters and correction_out_diameters belong to model = \"corrected\"".into(),
                ));
            }
            _ => None,
        };
        let cutoff_diameters = match (d.cutoff_diameters, d.cutoff) {
            (Some(c), None) => Some(
                at_least_a_diameter(c, "no two spheres that do not overlap are within it, so there are no dipole forces at all")
                    .map_err(|m| bad("dipoles.cutoff_diameters", m))?,
            ),
            (None, Some(AllPairs::All)) => None,
            _ => return Err(bad("dipoles", "give exactly one of cutoff_diameters or cutoff = \"all\"".into())),
        };
        let cutoff = cutoff_diameters.map(|c| c * 2.0 * radius);
        if let Some(rc) = cutoff {
            for k in 0..3 {
                if faces[k] == Faces::Periodic && rc >= 0.5 * sbox.length(k) {
                    return Err(bad(
                        "dipoles.cutoff_diameters",
                        format!("cutoff {rc:.3e} m is not below half the periodic box length {:.3e} m", 0.5 * sbox.length(k)),
                    ));
                }
            }
        }
        let skin = d.skin_diameters.map_or(Ok(0.2), |s| positive("dipoles.skin_diameters", s))? * 2.0 * radius;
        let far = match (d.near_diameters, d.far_every) {
            (None, None) if d.far_hold.is_some() => {
                return Err(bad("dipoles.far_hold", "needs near_diameters and far_every (multiple time stepping)".into()));
            }
            (None, None) => None,
            (Some(near), Some(every)) => {
                let near = at_least_a_diameter(
                    near,
                    "no pair of spheres that do not overlap is near, so every pair is summed as a far one",
                )
                .map_err(|m| bad("dipoles.near_diameters", m))?;
                let every = count("dipoles.far_every", every, &limits::SHORT_INTERVAL)? as u32;
                if let Some(c) = cutoff_diameters
                    && near >= c
                {
                    return Err(bad(
                        "dipoles.near_diameters",
                        format!("the near radius {near} must be below the cutoff, {c} diameters"),
                    ));
                }
                let linear = matches!(d.far_hold.unwrap_or_default(), FarHold::Linear);
                Some(crate::dem::system::FarField { near: near * 2.0 * radius, every, linear })
            }
            _ => return Err(bad("dipoles", "give both near_diameters and far_every (multiple time stepping) or neither".into())),
        };
        let c = &f.contact;
        let kn = positive("contact.kn_n_per_m", c.kn_n_per_m)?;
        if !(c.xi >= 0.0 && c.xi.is_finite()) {
            return Err(bad("contact.xi", format!("expected a damping ratio ≥ 0, found {}", c.xi)));
        }
        let inter = Interactions {
            sphere: Sphere { law, demag },
            h_ext: h,
            dipoles,
            cutoff,
            skin,
            contact: ContactLaw { kn, xi: c.xi, no_tension: c.no_tension },
            viscosity,
            far,
            corrected,
        };
        let integrator = f.run.integrator;
        let dt = positive("run.dt_s", f.run.dt_s)?;
        let steps = count("run.steps", f.run.steps, &limits::STEPS)?;
        let metrics_every = count("run.metrics_every", f.run.metrics_every, &limits::INTERVAL)?;
        let dump_every = f.run.dump_every.map(|e| count("run.dump_every", e, &limits::INTERVAL)).transpose()?;
        let tolerance = f.run.tolerance_r.map_or(Ok(AdaptiveHeun::DEFAULT_TOL), |t| positive("run.tolerance_r", t))?;
        let mut guard = GuardParams::default();
        if let Some(o) = f.guard.max_overlap_r {
            guard.max_overlap = positive("guard.max_overlap_r", o)?;
        }
        if let Some(c) = f.guard.chatter_steps {
            guard.chatter_steps = count("guard.chatter_steps", c, &limits::SHORT_INTERVAL)? as u32;
        }
        if let Some(b) = f.guard.chatter_band_f_touch {
            guard.chatter_band = limits::CHATTER_BAND.check(b).map_err(|m| bad("guard.chatter_band_f_touch", m))?;
        }
        if let Some(s) = f.guard.max_speed_m_s {
            guard.max_speed = positive("guard.max_speed_m_s", s)?;
        }
        if let Some(e) = f.guard.enabled {
            guard.enabled = e;
        }
        let gradient = match f.field.gradient_a_per_m2 {
            None => None,
            Some(g) => {
                let origin = f.field.gradient_origin_m.unwrap_or(std::array::from_fn(|k| 0.5 * (lo[k] + hi[k])));
                if let Some(o) = origin.iter().find(|o| !(o.abs() <= limits::DEM_LENGTH.max)) {
                    return Err(bad(
                        "field.gradient_origin_m",
                        format!(
                            "expected finite coordinates within ±{} m, found {}",
                            limits::num(limits::DEM_LENGTH.max),
                            limits::num(*o)
                        ),
                    ));
                }
                Some(crate::dem::system::FieldGradient::new(g, origin).map_err(|e| bad("field.gradient_a_per_m2", e))?)
            }
        };
        let contact_gap = f.output.contact_gap_r.map_or(Ok(0.02), |g| positive("output.contact_gap_r", g))? * radius;
        Ok(Scene {
            path: path.to_path_buf(),
            start,
            radius,
            density,
            sbox,
            inter,
            cutoff_diameters,
            integrator,
            dt,
            steps,
            metrics_every,
            dump_every,
            tolerance,
            guard,
            contact_gap,
            law: spec,
            gradient,
            shear,
        })
    }

    /// The dipole model's name as the scene gives it: fixed, mutual or corrected.
    pub fn dipole_model_name(&self) -> &'static str {
        match (self.inter.corrected.is_some(), self.inter.dipoles) {
            (true, _) => "corrected",
            (false, crate::dem::system::DipoleModel::Fixed) => "fixed",
            (false, crate::dem::system::DipoleModel::Mutual(_)) => "mutual",
        }
    }

    /// The corrected pair model of this scene: its own where it names one, else the one of the
    /// default range for its material and field (what a study, a bench or `dem pair-error`
    /// sets beside the scene's point dipoles).
    pub fn corrected_model(&self) -> std::result::Result<Arc<CorrectedPairs>, crate::dem::model::two_sphere::ExactError> {
        if let Some(m) = &self.inter.corrected {
            return Ok(m.clone());
        }
        let h = crate::dem::model::particles::norm(self.inter.h_ext);
        let model =
            CorrectedPairs::for_sphere(&self.inter.sphere, h, self.radius, DEFAULT_FULL_DIAMETERS, DEFAULT_OUT_DIAMETERS)?;
        Ok(Arc::new(model))
    }

    /// The start configuration.
    pub fn particles(&self) -> Result<Particles> {
        match &self.start {
            Start::Random { count, seed } => {
                let pos = random_insertion(&self.sbox, self.radius, *count, *seed).map_err(|e| Error::input(&self.path, e))?;
                Ok(Particles::new(&pos, &vec![self.radius; pos.len()], self.density))
            }
            Start::DataFile(d) => {
                let file = crate::dem::lammps_files::read_data_of_density(d, self.density)?;
                crate::dem::start::same_box(file.lo, file.hi, &self.sbox).map_err(|e| Error::input(d, e))?;
                crate::dem::start::check(&file.particles, &self.sbox, self.guard.max_overlap).map_err(|e| Error::input(d, e))?;
                Ok(file.particles)
            }
        }
    }

    /// The seed of the start, if random.
    pub fn seed(&self) -> Option<u64> {
        match self.start {
            Start::Random { seed, .. } => Some(seed),
            Start::DataFile(_) => None,
        }
    }
}

/// A radius in diameters (`dipoles.cutoff_diameters`, `dipoles.near_diameters`): finite and at
/// least one diameter, the closest two spheres that do not overlap come; below it `why`.
fn at_least_a_diameter(v: f64, why: &str) -> std::result::Result<f64, String> {
    if v.is_finite() && v >= 1.0 {
        Ok(v)
    } else {
        Err(format!("expected a finite number of diameters ≥ 1, found {}: below one diameter {why}", limits::num(v)))
    }
}

/// The corrected pair model of a scene: the table at the material's secant susceptibility in
/// the applied field (its initial one in no field) and the taper's two radii; errors name the
/// key.
fn corrected_pairs(
    d: &DipolesFile,
    sphere: &Sphere,
    h_abs: f64,
    radius: f64,
    gradient: bool,
) -> std::result::Result<CorrectedPairs, (&'static str, String)> {
    if gradient {
        return Err((
            "dipoles.model",
            "\"corrected\" needs parallel moments in a uniform field; this scene sets field.gradient_a_per_m2".into(),
        ));
    }
    let diameters = |key: &'static str, v: Option<f64>, default: f64| match v {
        None => Ok(default),
        Some(v) => at_least_a_diameter(v, "no pair is corrected").map_err(|m| (key, m)),
    };
    let full = diameters("dipoles.correction_full_diameters", d.correction_full_diameters, DEFAULT_FULL_DIAMETERS)?;
    let out = diameters("dipoles.correction_out_diameters", d.correction_out_diameters, DEFAULT_OUT_DIAMETERS)?;
    if out <= full {
        return Err((
            "dipoles.correction_out_diameters",
            format!("the taper's outer radius {out} must exceed correction_full_diameters = {full}"),
        ));
    }
    if let Some(c) = d.cutoff_diameters
        && out > c
    {
        return Err((
            "dipoles.correction_out_diameters",
            format!("the corrected range {out} must lie within the cutoff, {c} diameters"),
        ));
    }
    CorrectedPairs::for_sphere(sphere, h_abs, radius, full, out)
        .map_err(|e| ("dipoles.model", format!("the exact two-sphere table of the corrected model failed: {e}")))
}

/// Random sequential insertion: `count` non-overlapping spheres of radius `r`, uniformly placed
/// inside the walls (touching a wall allowed, no overlap with it), drawn by xoshiro256++ from
/// `seed`. Fails after 1000·count rejected draws (the box is too full for this method: it
/// jams near a solid fraction of 0.38).
pub fn random_insertion(sbox: &SimBox, r: f64, count: usize, seed: u64) -> std::result::Result<Vec<Vec3>, String> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut lo = sbox.lo;
    let mut hi = sbox.hi;
    for k in 0..3 {
        if sbox.faces[k] == Faces::Walls {
            lo[k] += r;
            hi[k] -= r;
            if hi[k] <= lo[k] {
                return Err(format!("box axis {k} is narrower than one sphere diameter"));
            }
        }
    }
    // A grid of cells of side ≥ 2r holds the placed spheres.
    let side = 2.0 * r;
    let mut grid = crate::dem::neighbor::placing::PlacingGrid::new(sbox, side);
    let mut out: Vec<Vec3> = Vec::with_capacity(count);
    let mut rejected = 0usize;
    while out.len() < count {
        let p: Vec3 = std::array::from_fn(|k| lo[k] + (hi[k] - lo[k]) * rng.random::<f64>());
        let ok = grid.each_near(&p, |j| {
            let o = &out[j as usize];
            let mut d2 = 0.0;
            for k in 0..3 {
                let dd = sbox.wrap_delta(k, p[k] - o[k]);
                d2 += dd * dd;
            }
            d2 >= side * side
        });
        if ok {
            grid.insert(&p, out.len() as u32);
            out.push(p);
        } else {
            rejected += 1;
            if rejected > 1000 * count {
                return Err(format!(
                    "random insertion placed only {} of {count} spheres after {rejected} rejected draws; lower the count or raise the porosity",
                    out.len()
                ));
            }
        }
    }
    Ok(out)
}
