//! Sweeps of a sheared scene over fields and shear rates: the yield stress against the field
//! τ0(H), the steady stress against the rate with its Bingham fit, and the Mason number.
//!
//! **The Mason number** is the ratio of viscous to magnetic stress, Mn = 9ηγ̇/(2μ0M²) with M
//! the spheres' magnetisation: for linear spheres (M = 3βH) it is Klingenberg's
//! Mn = ηγ̇/(2μ0β²H²) (Klingenberg, Ulicny & Golden, J. Rheol. 51, 883, 2007), and with M from
//! the magnetisation law it stays the ratio of the drag on a sphere in the flow to the dipole
//! force at contact as the spheres saturate.
//!
//! **Similarity.** With fixed point dipoles every force of the model but the drag and the
//! dashpots is proportional to μ0M²R²; so a run at a field H' whose contact stiffness is k_n·s,
//! time step dt/s, shear rate γ̇·s and speed bound ×s, with s = (M(H')/M(H))², is in the
//! overdamped step (drag 6πμR·v ∝ s, no inertia, no dashpot) exactly the run at H with every
//! time divided by s: the same path at the same Mason number, every stress times s (two runs
//! of `reference/dem/shear.toml` at 2.5e4 and 2e5 A/m, s = 50.48, give peaks whose ratio is s
//! to 1.5e-9, the round-off of 41 250 steps). A field sweep scales so (`Scaling::Similar`, the
//! default): each field costs the steps of the scene's, the overlaps stay the scene's fraction
//! of R and the Mason number the scene's; and where the similarity is exact (fixed dipoles,
//! overdamped) the sweep runs the scene's field once and scales it to the others
//! ([`SweepPoint::scaled_from_a_per_m`]). With inertia the Stokes number m γ̇/(6πμR) grows as s
//! and the dashpots' share as √s, so every field runs, and its step follows the stability limits
//! instead (dt/√s at a stronger field, the scene's at a weaker one: `scene_at_field`). With the scene's stiffness, step and
//! rate at every field (`Scaling::None`), a weaker field runs at a larger Mason number and a
//! stronger one with deeper contacts.
//!
//! **The Mason-number collapse.** A real fluid keeps its contact law at every field, so runs at
//! one Mason number fall on one curve of τ/(μ0M²) only as far as the contacts are hard: with
//! fixed dipoles and the overdamped step the similarity says that the run at H with stiffness
//! k_n is the run at the scene's field with k_n/s, so at one Mason number the field enters
//! through k_n/(μ0M²R) alone. `Scaling::Mason` runs each field at the scene's Mason number (rate
//! ×s) with the scene's k_n, and the step as the scene's at a weaker field and dt/s at a
//! stronger one (the strain per step the scene's there; the contacts' own step limits do not
//! change with the field); `check` case `dem/shear_mason_collapse` measures how far the
//! fields fall apart.

use super::run::{ShearOverrides, ShearRun};
use super::{Protocol, run};
use crate::dem::model::particles::{norm, sphere_volume};
use crate::dem::scene::{IntegratorKind, Scene};
use crate::error::{Error, Result};
use crate::units::MU0;
use std::sync::Arc;

/// How a field sweep sets each field's contact stiffness, step and rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Scaling {
    /// By (M(H)/M(H_scene))², keeping the Mason number and the overlaps (module doc).
    Similar,
    /// The scene's at every field.
    None,
    /// The Mason number kept (the rate times (M(H)/M(H_scene))²) with the scene's contact law:
    /// a fluid whose contacts are a material property, the Mason-number collapse's test
    /// (module doc).
    Mason,
}

/// The spheres' magnetisation in the scene's field, A/m.
pub fn magnetisation(scene: &Scene) -> f64 {
    let h = norm(scene.inter.h_ext);
    scene.inter.sphere.moment(scene.radius, h) / sphere_volume(scene.radius)
}

/// Mn = 9ηγ̇/(2μ0M²) of `scene` at the shear rate `rate` (module doc).
pub fn mason_number(scene: &Scene, rate: f64) -> f64 {
    let m = magnetisation(scene);
    9.0 * scene.inter.viscosity * rate / (2.0 * MU0 * m * m)
}

/// `scene` at the field magnitude `h` (A/m, along the scene's field), scaled as `scaling`
/// says; the corrected pair model's table is rebuilt at the new field's secant susceptibility.
pub fn scene_at_field(scene: &Scene, h: f64, scaling: Scaling) -> Result<Scene> {
    crate::limits::FIELD.check(h).map_err(|m| Error::invalid("--fields", m))?;
    let h0 = norm(scene.inter.h_ext);
    let m0 = magnetisation(scene);
    let mut sc = scene.clone();
    sc.inter.h_ext = scene.inter.h_ext.map(|c| c * (h / h0));
    if let Some(c) = &scene.inter.corrected {
        let d = 2.0 * scene.radius;
        let model = crate::dem::model::pair_correction::CorrectedPairs::for_sphere(
            &sc.inter.sphere,
            h,
            scene.radius,
            c.r_full / d,
            c.r_out / d,
        )
        .map_err(|e| Error::solver(format!("{}: the corrected pair table at {h} A/m", scene.path.display()), e))?;
        sc.inter.corrected = Some(Arc::new(model));
    }
    // s = (M(H)/M(H_scene))², the dipole forces' factor; the rate times s keeps the Mason number
    let s = (magnetisation(&sc) / m0).powi(2);
    match scaling {
        Scaling::None => return Ok(sc),
        Scaling::Similar => {
            sc.inter.contact.kn *= s;
            // Overdamped, every time scale of the model goes as 1/s, so the step does too (the
            // similarity). With inertia the drag relaxation m/(6πμR) does not scale and the
            // contact period √(m/k_n) goes as 1/√s: a step stretched by 1/s at a weaker field
            // outgrows both (the small Verlet scene at 1e5 A/m, s = 0.30, chattered at step 12),
            // so it shrinks with the contact period at a stronger field and stays the scene's at
            // a weaker one.
            sc.dt /= if sc.integrator == IntegratorKind::Verlet { s.sqrt().max(1.0) } else { s };
            sc.guard.max_speed *= s;
        }
        Scaling::Mason => {
            // the contacts' own step limits do not change with the field: the scene's step at a
            // weaker field, dt/s (the scene's strain per step) at a stronger one
            sc.dt /= s.max(1.0);
            sc.guard.max_speed *= s.max(1.0);
        }
    }
    if let Some(spec) = sc.shear.as_mut()
        && let Protocol::Rate { rate } = spec.protocol
    {
        spec.protocol = Protocol::Rate { rate: rate * s };
    }
    Ok(sc)
}

/// One point of a sweep: its field, rate and run.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    pub field_a_per_m: f64,
    pub magnetisation_a_per_m: f64,
    pub rate_per_s: f64,
    pub mason: f64,
    pub run: ShearRun,
    /// The field of the run this point is scaled from (the similarity, module doc), if it was
    /// not run itself, A/m.
    pub scaled_from_a_per_m: Option<f64>,
    /// That run's place in the sweep's points: a scaled point has its configurations.
    pub scaled_from_point: Option<usize>,
}

/// Whether runs of `scene` at any field are one run scaled (module doc): fixed point dipoles,
/// the overdamped step, similarity scaling.
pub fn exactly_similar(scene: &Scene, scaling: Scaling) -> bool {
    scaling == Scaling::Similar
        && scene.inter.corrected.is_none()
        && matches!(scene.inter.dipoles, crate::dem::system::DipoleModel::Fixed)
        && scene.integrator == crate::dem::scene::IntegratorKind::Overdamped
}

/// `run` (at magnetisation `m0`) as the run at magnetisation `m` by the similarity: stresses ×s,
/// times ÷s, s = (m/m0)².
pub fn scaled(run: &ShearRun, s: f64) -> ShearRun {
    let mut r = run.clone();
    for x in &mut r.samples {
        x.time_s /= s;
        for v in [
            &mut x.wall_bottom_pa,
            &mut x.wall_top_pa,
            &mut x.layers_pa,
            &mut x.wall_pa,
            &mut x.dipole_pa,
            &mut x.contact_pa,
            &mut x.drag_pa,
            &mut x.kinetic_pa,
            &mut x.virial_pa,
            &mut x.inertia_pa,
            &mut x.viscous_pa,
        ] {
            *v *= s;
        }
    }
    for m in &mut r.metrics {
        m.time_s /= s;
        m.elastic_energy_j *= s;
        m.magnetic_energy_j *= s;
    }
    let y = &mut r.summary;
    y.field_a_per_m = f64::NAN;
    y.rate_per_s *= s;
    for v in [
        &mut y.peak_pa,
        &mut y.steady_pa,
        &mut y.steady_stderr_pa,
        &mut y.viscous_pa,
        &mut y.wall_minus_virial_pa,
        &mut y.wall_minus_virial_stderr_pa,
        &mut y.balance_residual_pa,
    ] {
        *v *= s;
    }
    (y.wall_s, y.steps_per_s) = (0.0, f64::NAN);
    for f in &mut r.final_forces {
        *f = f.map(|c| c * s);
    }
    if let Protocol::Rate { rate } = r.spec.protocol {
        r.spec.protocol = Protocol::Rate { rate: rate * s };
    }
    r
}

/// Run `scene` at each field of `fields` (the scene's when empty) and each rate of `rates`
/// (the scene's when empty; a rate applies only to the rate protocol). `progress` gets
/// (point, points, steps done, steps total).
pub fn sweep(
    scene: &Scene,
    fields: &[f64],
    rates: &[f64],
    scaling: Scaling,
    seed: Option<u64>,
    progress: &mut dyn FnMut(usize, usize, u64, u64),
) -> Result<Vec<SweepPoint>> {
    let h0 = norm(scene.inter.h_ext);
    let fields: Vec<f64> = if fields.is_empty() { vec![h0] } else { fields.to_vec() };
    let scene_rate = match scene.shear.map(|s| s.protocol) {
        Some(Protocol::Rate { rate }) => Some(rate),
        _ => None,
    };
    if !rates.is_empty() && scene_rate.is_none() {
        return Err(Error::invalid(
            "--rates",
            "the scene shears quasi-statically (shear.strain_step); rates need shear.rate_per_s",
        ));
    }
    let rates: Vec<Option<f64>> = if rates.is_empty() { vec![None] } else { rates.iter().map(|&r| Some(r)).collect() };
    let total = fields.len() * rates.len();
    let mut out = Vec::with_capacity(total);
    // where the similarity is exact, the first field's run at each rate stands for the others
    let similar = exactly_similar(scene, scaling);
    let mut base: Vec<Option<(ShearRun, f64, f64, usize)>> = vec![None; rates.len()];
    for &h in &fields {
        for (j, &rate) in rates.iter().enumerate() {
            let k = out.len();
            let mut sc = scene_at_field(scene, h, scaling)?;
            if let Some((b, m0, h0, k0)) = &base[j] {
                let m = magnetisation(&sc);
                let mut run = scaled(b, (m / m0).powi(2));
                run.summary.field_a_per_m = h;
                let r = match run.spec.protocol {
                    Protocol::Rate { rate } => rate,
                    Protocol::QuasiStatic { .. } => 0.0,
                };
                let mason = mason_number(&sc, r);
                out.push(SweepPoint {
                    field_a_per_m: h,
                    magnetisation_a_per_m: m,
                    rate_per_s: r,
                    mason,
                    run,
                    scaled_from_a_per_m: Some(*h0),
                    scaled_from_point: Some(*k0),
                });
                continue;
            }
            // a swept rate is the rate at the scene's field, scaled with it
            if let (Some(r), Some(spec)) = (rate, sc.shear.as_mut()) {
                let s = match (spec.protocol, scene_rate) {
                    (Protocol::Rate { rate: now }, Some(was)) => now / was,
                    _ => 1.0,
                };
                spec.protocol = Protocol::Rate { rate: r * s };
            }
            let ov = ShearOverrides { seed, rate: None };
            let res = run::run(&sc, &ov, &mut |done, all| progress(k, total, done, all))?;
            if similar {
                base[j] = Some((res.clone(), magnetisation(&sc), h, k));
            }
            let r = match res.spec.protocol {
                Protocol::Rate { rate } => rate,
                Protocol::QuasiStatic { .. } => 0.0,
            };
            out.push(SweepPoint {
                field_a_per_m: h,
                magnetisation_a_per_m: magnetisation(&sc),
                rate_per_s: r,
                mason: mason_number(&sc, r),
                run: res,
                scaled_from_a_per_m: None,
                scaled_from_point: None,
            });
        }
    }
    Ok(out)
}

/// A least-squares line τ = τ_d + η_p γ̇ through (rate, stress) points, with the standard errors
/// of both from the residuals (NaN with fewer than three points).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BinghamFit {
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub yield_stress_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub yield_stress_stderr_pa: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub plastic_viscosity_pa_s: f64,
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub plastic_viscosity_stderr_pa_s: f64,
    pub points: usize,
}

/// The Bingham fit of `points` (rate 1/s, stress Pa); `None` with fewer than two rates.
pub fn bingham_fit(points: &[(f64, f64)]) -> Option<BinghamFit> {
    let n = points.len();
    let nf = n as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = points.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if n < 2 || sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let (se_i, se_s) = if n > 2 {
        let s2 = points.iter().map(|p| (p.1 - icpt - slope * p.0).powi(2)).sum::<f64>() / (nf - 2.0);
        ((s2 * (1.0 / nf + mx * mx / sxx)).sqrt(), (s2 / sxx).sqrt())
    } else {
        (f64::NAN, f64::NAN)
    };
    Some(BinghamFit {
        yield_stress_pa: icpt,
        yield_stress_stderr_pa: se_i,
        plastic_viscosity_pa_s: slope,
        plastic_viscosity_stderr_pa_s: se_s,
        points: n,
    })
}
