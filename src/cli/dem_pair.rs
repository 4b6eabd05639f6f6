//! `mrbench dem pair`: the force on the second of two spheres by one pair model.

use super::Common;
use super::output::{Table, emit, note, out_dir};
use super::{DemPairArgs, DemPairErrorArgs};
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Magnetization, Sphere, Tanh};
use crate::dem::model::pair_correction::CorrectedPairs;
use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3, norm};
use crate::dem::model::two_sphere::{ExactParams, TwoSpheres};
use crate::dem::scene::Scene;
use crate::dem::system::mutual::{MutualError, MutualParams};
use crate::dem::system::{DipoleModel, Interactions, System};
use crate::error::{Error, Result};
use crate::limits;
use crate::units::MU0;
use serde::Serialize;
use std::process::ExitCode;
use std::sync::Arc;

/// The paper's material law or a linear one, by name.
pub fn sphere_material(law: &str, demag: &str) -> Result<Sphere> {
    let law: Arc<dyn Magnetization> = match law {
        "tanh" => Arc::new(Tanh { chi: 5.25, ms: 2.1 / MU0 }),
        "linear" => Arc::new(Linear { chi: 5.25 }),
        o => return Err(Error::Usage(format!("--law {o}: unknown law; valid: tanh, linear"))),
    };
    let demag = match demag {
        "none" => Demagnetisation::None,
        "sphere" => Demagnetisation::Sphere,
        o => return Err(Error::Usage(format!("--demagnetisation {o}: unknown; valid: none, sphere"))),
    };
    Ok(Sphere { law, demag })
}

#[derive(Serialize)]
struct PairOut {
    model: &'static str,
    radius_m: f64,
    separation_m: f64,
    angle_deg: f64,
    field_a_per_m: f64,
    /// Force on the second sphere, N.
    force_n: [f64; 3],
    /// The fixed-dipole force of the chosen law, N.
    fixed_force_n: [f64; 3],
    /// |F| / |F_fixed|.
    ratio_to_fixed: f64,
    moment_first_a_m2: [f64; 3],
    moment_second_a_m2: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    mutual_iterations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    exact: Option<ExactOut>,
}

/// What the exact model adds.
#[derive(Serialize)]
struct ExactOut {
    /// The linear susceptibility solved for: the law's secant one at the field.
    chi: f64,
    /// Multipoles per sphere that met the tolerance.
    multipoles: usize,
    /// The estimated relative error of the polarisabilities and their derivatives.
    change: f64,
    /// The same force by the Maxwell stress on the second sphere, N.
    maxwell_force_n: [f64; 3],
    /// The point-dipole force of the same linear spheres (isolated moments 4πa³ χ/(χ+3) H), N.
    point_dipole_force_n: [f64; 3],
    /// |F| / |F_point-dipole|.
    ratio_to_point_dipoles: f64,
}

/// The dipole force on the second of two spheres (`model` fixed or mutual).
pub fn pair_force(
    sphere: &Sphere,
    radius: f64,
    separation: f64,
    angle_deg: f64,
    field: f64,
    mutual: bool,
) -> std::result::Result<System, MutualError> {
    let pos = [[0.0; 3], offset(separation, angle_deg)];
    let p = Particles::new(&pos, &[radius, radius], 7800.0);
    let l = 10.0 * separation;
    let sbox = SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] };
    let inter = Interactions {
        sphere: sphere.clone(),
        h_ext: [0.0, 0.0, -field],
        dipoles: if mutual {
            DipoleModel::Mutual(MutualParams { tol: 1e-15, max_iter: 2000, relaxation: 0.7, anderson: 0 })
        } else {
            DipoleModel::Fixed
        },
        cutoff: None,
        skin: 0.1 * radius,
        contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
        viscosity: 0.0,
        far: None,
        corrected: None,
    };
    let mut sys = System::new(p, sbox, inter)?;
    sys.compute_forces(crate::dem::system::ForceTerms { drag: false, contact_damping: false })?;
    Ok(sys)
}

/// The second sphere's centre: `separation` from the first at `angle_deg` from the field (−z).
fn offset(separation: f64, angle_deg: f64) -> Vec3 {
    let t = angle_deg.to_radians();
    [separation * t.sin(), 0.0, -separation * t.cos()]
}

pub fn pair(c: &Common, a: DemPairArgs) -> Result<ExitCode> {
    let ranged = |flag: &str, v: f64, r: &limits::Range| r.check(v).map_err(|m| Error::Usage(format!("--{flag}: {m}")));
    let r = ranged("radius", a.radius, &limits::SPHERE_RADIUS)?;
    let d = ranged("separation", a.separation, &limits::DEM_LENGTH)?;
    let h = ranged("field", a.field, &limits::FIELD)?;
    if !(a.angle_deg.is_finite() && a.angle_deg.abs() <= 360.0) {
        return Err(Error::Usage(format!(
            "--angle-deg: expected an angle from -360 to 360 degrees, found {}",
            limits::num(a.angle_deg)
        )));
    }
    let model = match a.model.as_str() {
        "fixed" => "fixed",
        "mutual" => "mutual",
        "exact" => "exact",
        "corrected" => "corrected",
        o => return Err(Error::Usage(format!("--model {o}: unknown pair model; valid: fixed, mutual, exact, corrected"))),
    };
    if !(a.tolerance >= 1e-14 && a.tolerance < 1.0) {
        return Err(Error::Usage(format!(
            "--tolerance: expected a relative tolerance from 1e-14 to below 1, found {}",
            limits::num(a.tolerance)
        )));
    }
    let sphere = sphere_material(&a.law, &a.demagnetisation)?;
    if d < 2.0 * r {
        if model == "exact" {
            return Err(Error::Usage(format!(
                "--separation {d:e}: the exact model needs spheres that do not overlap (separation ≥ 2 × radius = {:e} m)",
                2.0 * r
            )));
        }
        note(
            c,
            &format!(
                "note: the spheres overlap (separation {d:.3e} m < 2R = {:.3e} m); the point-dipole force is printed anyway",
                2.0 * r
            ),
        );
    }
    if model == "exact" && h == 0.0 {
        return Err(Error::Usage("--field 0: the exact model needs a field to magnetise the spheres".into()));
    }
    let fixed = pair_force(&sphere, r, d, a.angle_deg, h, false).map_err(|e| Error::solver("dem pair, fixed dipoles", e))?;
    let sys = if model == "mutual" {
        pair_force(&sphere, r, d, a.angle_deg, h, true).map_err(|e| Error::solver("dem pair, mutual dipoles", e))?
    } else {
        fixed.clone()
    };
    let f0 = fixed.f[1];
    let (mut f, mut exact) = (sys.f[1], None);
    let dvec = offset(d, a.angle_deg);
    let hvec = [0.0, 0.0, -h];
    match model {
        "exact" => {
            let chi = sphere.secant_susceptibility(h);
            let spheres = TwoSpheres { chi, a1: r, a2: r };
            let params = ExactParams { tol: a.tolerance, ..ExactParams::default() };
            let e = spheres.solve(d, &params).map_err(|e| Error::solver("dem pair, exact two-sphere force", e))?;
            f = e.force_vector(hvec, dvec);
            let maxwell = e.maxwell_vector(hvec, dvec);
            let alpha = spheres.isolated_polarisability(0);
            let m = [0.0, 0.0, -alpha * h];
            let point = crate::dem::model::dipole::pair_force(m, m, dvec);
            exact = Some(ExactOut {
                chi,
                multipoles: e.multipoles,
                change: e.change,
                maxwell_force_n: maxwell,
                point_dipole_force_n: point,
                ratio_to_point_dipoles: norm(f) / norm(point),
            });
        }
        "corrected" if h > 0.0 => {
            let model = CorrectedPairs::for_sphere(
                &sphere,
                h,
                r,
                crate::dem::model::pair_correction::DEFAULT_FULL_DIAMETERS,
                crate::dem::model::pair_correction::DEFAULT_OUT_DIAMETERS,
            )
            .map_err(|e| Error::solver("dem pair, corrected pair model", e))?;
            let m = |i: usize| -fixed.p.moment(i)[2];
            let extra = model.extra_force(m(1), m(0), [0.0, 0.0, -1.0], dvec);
            f = std::array::from_fn(|k| f0[k] + extra[k]);
        }
        _ => {}
    }
    // a moment or force that is not a number, or a moment of zero in a field, is no result
    let inputs = format!(
        "--radius {} --separation {} --angle-deg {} --field {}",
        limits::num(r),
        limits::num(d),
        a.angle_deg,
        limits::num(h)
    );
    for (what, v) in [
        ("the moment of the first sphere", sys.p.moment(0)),
        ("the moment of the second", sys.p.moment(1)),
        ("the force", f),
        ("the fixed-dipole force", f0),
    ] {
        let n = norm(v);
        if !n.is_finite() || (what.starts_with("the moment") && n == 0.0) {
            return Err(Error::Usage(format!(
                "mrbench dem pair: {what} comes out as [{:e}, {:e}, {:e}] for {inputs}: these inputs combine beyond double precision",
                v[0], v[1], v[2]
            )));
        }
    }
    let out = PairOut {
        model,
        radius_m: r,
        separation_m: d,
        angle_deg: a.angle_deg,
        field_a_per_m: h,
        force_n: f,
        fixed_force_n: f0,
        ratio_to_fixed: norm(f) / norm(f0),
        moment_first_a_m2: sys.p.moment(0),
        moment_second_a_m2: sys.p.moment(1),
        mutual_iterations: sys.mutual.as_ref().map(|m| m.iterations),
        exact,
    };
    let mut t = Table::new(&["quantity", "x", "y", "z"]);
    let row = |name: &str, v: [f64; 3]| {
        vec![name.to_string(), format!("{:.6e}", v[0]), format!("{:.6e}", v[1]), format!("{:.6e}", v[2])]
    };
    t.row(row("force on second, N", f));
    t.row(row("fixed-dipole force, N", f0));
    if let Some(e) = &out.exact {
        t.row(row("same by Maxwell stress, N", e.maxwell_force_n));
        t.row(row("point dipoles of these spheres, N", e.point_dipole_force_n));
    } else {
        t.row(row("moment first, A·m²", out.moment_first_a_m2));
        t.row(row("moment second, A·m²", out.moment_second_a_m2));
    }
    emit(c.format, &out, &t)?;
    if let Some(e) = &out.exact {
        note(
            c,
            &format!(
                "exact: χ = {:.4} (the law's M/H at the field), {} multipoles (estimated error {:.1e}); |F| / |F_point-dipole| = {:.6}",
                e.chi, e.multipoles, e.change, e.ratio_to_point_dipoles
            ),
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `mrbench dem pair-error`.
pub fn pair_error(c: &Common, a: DemPairErrorArgs) -> Result<ExitCode> {
    let scene = Scene::read(&a.scene)?;
    let (p, configuration) = match &a.dump {
        Some(path) => {
            let frames = crate::dem::lammps_files::read_dump(path)?;
            let last = frames.last().ok_or_else(|| Error::input(path, "the dump has no frame".to_string()))?;
            if last.len() != scene.particles()?.len() {
                return Err(Error::input(
                    path,
                    format!("step {}: {} atoms, the scene has {} spheres", last.step, last.len(), scene.particles()?.len()),
                ));
            }
            (last.particles(scene.radius, scene.density, path)?, format!("{} step {}", path.display(), last.step))
        }
        None => (scene.particles()?, "start".to_string()),
    };
    let model = scene.corrected_model().map_err(|e| Error::solver("dem pair-error, the corrected pair model", e))?;
    let errors = crate::dem::study::pair_errors(&scene, &p, &configuration, &model)?;
    let dir = out_dir(c, "dem");
    let json = serde_json::to_string_pretty(&errors).map_err(|e| Error::encode("pair-error JSON", e))?;
    crate::io::write_atomic(&dir.join("pair_error.json"), json.as_bytes())?;
    let mut t = Table::new(&["model", "rms / F_touch", "max / F_touch", "touching pairs: median rel. error", "max rel. error"]);
    for m in &errors.models {
        t.row(vec![
            m.model.clone(),
            format!("{:.3e}", m.rms_over_f_touch),
            format!("{:.3e}", m.max_over_f_touch),
            format!("{:.3e}", m.touching_median),
            format!("{:.3e}", m.touching_max),
        ]);
    }
    emit(c.format, &errors, &t)?;
    note(
        c,
        &format!(
            "{}: {} spheres, {} pairs within the cutoff, {} touching; χ = {:.4}; wrote {}",
            errors.configuration,
            errors.spheres,
            errors.pairs_within_cutoff,
            errors.touching_pairs,
            errors.chi,
            dir.join("pair_error.json").display()
        ),
    );
    Ok(ExitCode::SUCCESS)
}
