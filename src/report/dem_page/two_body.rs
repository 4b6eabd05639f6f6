//! Two spheres: the mutual model's force over the fixed-dipole force against distance, along
//! and across the field, beside the closed forms of a linear law.

use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Sphere, Tanh};
use crate::dem::model::particles::{Faces, Particles, SimBox};
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, ForceTerms, Interactions, System};
use crate::error::Result;
use crate::report::figure;
use crate::report::html::Page;
use crate::report::plot::{Chart, Legend, Style};
use crate::units::MU0;
use std::path::Path;
use std::sync::Arc;

fn two_body_ratio(sphere: &Sphere, d_over_a: f64, theta: f64) -> Option<f64> {
    let r = 2.5e-6;
    let force = |dip: DipoleModel| -> Option<f64> {
        let d = d_over_a * r;
        let p = Particles::new(&[[0.0; 3], [d * theta.sin(), 0.0, -d * theta.cos()]], &[r, r], 7800.0);
        let l = 10.0 * d;
        let inter = Interactions {
            sphere: sphere.clone(),
            h_ext: [0.0, 0.0, -2e5],
            dipoles: dip,
            cutoff: None,
            skin: 0.1 * r,
            contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
            viscosity: 0.0,
            far: None,
        };
        let mut sys = System::new(p, SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] }, inter).ok()?;
        sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).ok()?;
        Some(sys.f[1].iter().map(|x| x * x).sum::<f64>().sqrt())
    };
    Some(force(DipoleModel::Mutual(MutualParams { tol: 1e-13, max_iter: 5000, relaxation: 0.7 }))? / force(DipoleModel::Fixed)?)
}

pub(super) fn section(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("Two bodies: mutual against fixed dipoles");
    let laws = [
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
    for (theta, name, closed) in
        [(0.0, "along the field", "1/(1 − 2β(a/d)³)²"), (std::f64::consts::FRAC_PI_2, "across the field", "1/(1 + β(a/d)³)²")]
    {
        let mut c = Chart::new(
            &format!("F/F_fixed, line of centres {name}"),
            "centre distance d / radius a (1)",
            "F_mutual / F_fixed (1)",
        );
        c.legend = Legend::Right;
        c.size = (1000, 440);
        for (k, (label, s, linear)) in laws.iter().enumerate() {
            let pts: Vec<(f64, f64)> = ds.iter().filter_map(|&d| two_body_ratio(s, d, theta).map(|r| (d, r))).collect();
            c = c.series_in(&format!("mrbench, {label}"), pts, Style::Points, k);
            if *linear {
                let b = s.beta();
                let f = |d: f64| {
                    let x = b * (1.0 / d).powi(3);
                    if theta == 0.0 { 1.0 / (1.0 - 2.0 * x).powi(2) } else { 1.0 / (1.0 + x).powi(2) }
                };
                c = c.series_in(&format!("{closed}, β = {b:.3}"), ds.iter().map(|&d| (d, f(d))).collect(), Style::Line, k);
            }
        }
        figure(
            page,
            out,
            &format!("dem_two_body_{}.png", if theta == 0.0 { "along" } else { "across" }),
            &c,
            &format!(
                "The mutual model's two-sphere force over the fixed-dipole force, {name}, H = 2e5 A/m; lines: the closed form {closed} of a linear law (β = χ/3 without demagnetisation, χ/(χ + 3) with it); the tanh law saturates, so its ratio lies below that of the linear law with the same initial slope (tests/models/dem_physics.rs holds the linear points to ~1e-13)."
            ),
        )?;
    }
    Ok(())
}
