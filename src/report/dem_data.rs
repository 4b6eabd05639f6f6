//! What the particles page computes itself, rather than reads: [`dem_data`] takes the paper's
//! scene and returns a [`DemData`] (the start configuration with its clusters, the two-body
//! force ratios with their closed forms), which `dem_page` draws without computing anything.
//! Both take milliseconds; the rest of the page is read from what `mrbench dem study` and
//! `mrbench bench dem` wrote.

use super::Curve;
use crate::dem::analysis;
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Sphere, Tanh};
use crate::dem::model::pair_correction::{Factors, exact_factors};
use crate::dem::model::particles::{Faces, Particles, SimBox};
use crate::dem::model::two_sphere::{ExactParams, TwoSpheres};
use crate::dem::scene::Scene;
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, ForceTerms, Interactions, System};
use crate::error::Result;
use crate::units::MU0;
use std::sync::Arc;

/// Everything the particles page computes, section by section.
#[derive(Clone, Debug)]
pub struct DemData {
    /// The scene's start (its random insertion, seed 1), with its clusters.
    pub initial: Configuration,
    /// The two-body ratios along the field, then across it.
    pub two_body: [TwoBody; 2],
    /// The exact two-sphere factors against the gap, per susceptibility.
    pub exact_pair: &'static [ExactPair],
}

/// The exact two-sphere correction factors of one susceptibility ([`crate::dem::model::pair_correction`]).
#[derive(Clone, Debug)]
pub struct ExactPair {
    pub chi: f64,
    /// (gap / a, [K∥, K⊥, K_θ]) from gap 1e-3 a to 4 a.
    pub factors: Vec<(f64, Factors)>,
    /// (gap / a, [along, across]): the mutual point dipoles of the same spheres over the fixed
    /// ones, 1/(1 − 2β(a/d)³)² and 1/(1 + β(a/d)³)² with β = χ/(χ + 3).
    pub mutual: Vec<(f64, [f64; 2])>,
    /// At contact: the factors, the multipoles they took and the solve's time in ms; `None`
    /// where the expansion does not converge within its largest truncation (χ = 100).
    pub contact: Option<(Factors, usize, f64)>,
}

/// The susceptibilities of the page's exact-pair charts, and those whose contact value it gives.
const EXACT_CHI: [f64; 5] = [0.1, 1.0, 5.25, 30.0, 100.0];
const CONTACT_CHI_MAX: f64 = 30.0;

/// The exact-pair curves, computed once per process (about 0.5 s in all, most of it at contact
/// for χ = 30 and at the smallest gaps for χ = 100).
fn exact_pairs() -> &'static [ExactPair] {
    static PAIRS: std::sync::OnceLock<Vec<ExactPair>> = std::sync::OnceLock::new();
    PAIRS.get_or_init(|| {
        let params = ExactParams::default();
        let gaps: Vec<f64> = (0..=24).map(|k| 1e-3 * 4000f64.powf(k as f64 / 24.0)).collect();
        EXACT_CHI
            .iter()
            .map(|&chi| {
                let spheres = TwoSpheres { chi, a1: 1.0, a2: 1.0 };
                let factors =
                    gaps.iter().filter_map(|&g| exact_factors(&spheres, 2.0 + g, &params).ok().map(|(f, _)| (g, f))).collect();
                let beta = chi / (chi + 3.0);
                let mutual = gaps
                    .iter()
                    .map(|&g| {
                        let x = beta / (2.0 + g).powi(3);
                        (g, [1.0 / (1.0 - 2.0 * x).powi(2), 1.0 / (1.0 + x).powi(2)])
                    })
                    .collect();
                let contact = (chi <= CONTACT_CHI_MAX)
                    .then(|| {
                        let t = std::time::Instant::now();
                        exact_factors(&spheres, 2.0, &params).ok().map(|(f, n)| (f, n, t.elapsed().as_secs_f64() * 1e3))
                    })
                    .flatten();
                ExactPair { chi, factors, mutual, contact }
            })
            .collect()
    })
}

/// Spheres, radii and cluster labels (each sphere's label is a sphere of its cluster).
#[derive(Clone, Debug)]
pub struct Configuration {
    pub p: Particles,
    pub cluster: Vec<usize>,
}

impl Configuration {
    /// `p` with its clusters of spheres closer than `gap`.
    pub fn of(p: Particles, sbox: &SimBox, gap: f64) -> Configuration {
        let cluster = analysis::cluster_labels(p.len(), &analysis::contacts(&p, sbox, gap));
        Configuration { p, cluster }
    }
}

/// F_mutual / F_fixed of two spheres against centre distance, for one angle of the line of
/// centres to the field, per magnetisation law.
#[derive(Clone, Debug)]
pub struct TwoBody {
    /// "along the field" or "across the field".
    pub direction: &'static str,
    /// The closed form of a linear law at this angle, in β = (χ/3 or χ/(χ+3)) and a/d.
    pub closed_form: &'static str,
    pub laws: Vec<TwoBodyLaw>,
}

/// One magnetisation law's ratios.
#[derive(Clone, Debug)]
pub struct TwoBodyLaw {
    pub label: &'static str,
    /// (d/a, F_mutual/F_fixed) where the mutual solve converged.
    pub mrbench: Curve,
    /// For a linear law: β and the closed form's (d/a, ratio).
    pub closed: Option<(f64, Curve)>,
}

/// The external field of the two-body runs (A/m), the paper's H along −z.
const H_TWO_BODY: f64 = 2e5;

/// The magnitude of the mutual model's force on sphere 2 over the fixed-dipole one, two
/// spheres of 2.5 µm at `d_over_a` radii with the line of centres at `theta` to the field;
/// `None` where either force cannot be computed (the mutual solve does not converge).
fn two_body_ratio(sphere: &Sphere, d_over_a: f64, theta: f64) -> Option<f64> {
    let r = 2.5e-6;
    let force = |dip: DipoleModel| -> Option<f64> {
        let d = d_over_a * r;
        let p = Particles::new(&[[0.0; 3], [d * theta.sin(), 0.0, -d * theta.cos()]], &[r, r], 7800.0);
        let l = 10.0 * d;
        let inter = Interactions {
            sphere: sphere.clone(),
            h_ext: [0.0, 0.0, -H_TWO_BODY],
            dipoles: dip,
            cutoff: None,
            skin: 0.1 * r,
            contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
            viscosity: 0.0,
            far: None,
            corrected: None,
        };
        let mut sys = System::new(p, SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] }, inter).ok()?;
        sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).ok()?;
        Some(sys.f[1].iter().map(|x| x * x).sum::<f64>().sqrt())
    };
    Some(
        force(DipoleModel::Mutual(MutualParams { tol: 1e-13, max_iter: 5000, relaxation: 0.7, anderson: 0 }))?
            / force(DipoleModel::Fixed)?,
    )
}

/// The two-body ratios at d/a = 2 … 6 along and across the field, for a linear law with and
/// without demagnetisation and the paper's tanh law.
fn two_body() -> [TwoBody; 2] {
    let laws: [(&'static str, Sphere, bool); 3] = [
        (
            "linear χ = 5.25, no demagnetisation",
            Sphere { law: Arc::new(Linear { chi: 5.25 }), demag: Demagnetisation::None },
            true,
        ),
        (
            "linear χ = 5.25, sphere demagnetisation",
            Sphere { law: Arc::new(Linear { chi: 5.25 }), demag: Demagnetisation::Sphere },
            true,
        ),
        (
            "paper's tanh law, no demagnetisation",
            Sphere { law: Arc::new(Tanh { chi: 5.25, ms: 2.1 / MU0 }), demag: Demagnetisation::None },
            false,
        ),
    ];
    let ds: Vec<f64> = (0..=40).map(|k| 2.0 + 0.1 * k as f64).collect();
    let direction = |theta: f64, direction: &'static str, closed_form: &'static str| TwoBody {
        direction,
        closed_form,
        laws: laws
            .iter()
            .map(|(label, s, linear)| {
                let mrbench = ds.iter().filter_map(|&d| two_body_ratio(s, d, theta).map(|r| (d, r))).collect();
                let closed = linear.then(|| {
                    let b = s.beta();
                    let f = |d: f64| {
                        let x = b * (1.0 / d).powi(3);
                        if theta == 0.0 { 1.0 / (1.0 - 2.0 * x).powi(2) } else { 1.0 / (1.0 + x).powi(2) }
                    };
                    (b, ds.iter().map(|&d| (d, f(d))).collect())
                });
                TwoBodyLaw { label, mrbench, closed }
            })
            .collect(),
    };
    [
        direction(0.0, "along the field", "1/(1 − 2β(a/d)³)²"),
        direction(std::f64::consts::FRAC_PI_2, "across the field", "1/(1 + β(a/d)³)²"),
    ]
}

/// Computes what the particles page shows of `scene` itself.
pub fn dem_data(scene: &Scene) -> Result<DemData> {
    Ok(DemData {
        initial: Configuration::of(scene.particles()?, &scene.sbox, scene.contact_gap),
        two_body: two_body(),
        exact_pair: exact_pairs(),
    })
}
