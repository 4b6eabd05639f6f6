//! Two spheres: the mutual model's force over the fixed-dipole force against distance, along
//! and across the field, beside the closed forms of a linear law (computed in
//! [`crate::report::dem_data`]).

use crate::error::Result;
use crate::report::dem_data::TwoBody;
use crate::report::figure;
use crate::report::html::Page;
use crate::report::plot::{Chart, Legend, Style};
use std::path::Path;

pub(super) fn section(page: &mut Page, out: &Path, two_body: &[TwoBody; 2]) -> Result<()> {
    page.heading("Two bodies: mutual against fixed dipoles");
    for (t, file) in two_body.iter().zip(["along", "across"]) {
        let (name, closed) = (t.direction, t.closed_form);
        let mut c = Chart::new(
            &format!("F/F_fixed, line of centres {name}"),
            "centre distance d / radius a (1)",
            "F_mutual / F_fixed (1)",
        );
        c.legend = Legend::Right;
        c.size = (1000, 440);
        for (k, law) in t.laws.iter().enumerate() {
            c = c.series_in(&format!("mrbench, {}", law.label), law.mrbench.clone(), Style::Points, k);
            if let Some((b, curve)) = &law.closed {
                c = c.series_in(&format!("{closed}, β = {b:.3}"), curve.clone(), Style::Line, k);
            }
        }
        figure(
            page,
            out,
            &format!("dem_two_body_{file}.png"),
            &c,
            &format!(
                "The mutual model's two-sphere force over the fixed-dipole force, {name}, H = 2e5 A/m. For a linear law the closed form {closed} (β = χ/3 without demagnetisation, χ/(χ + 3) with it) falls on mrbench's points, so each is drawn once and its legend entry names both; the tanh law saturates, so its ratio lies below that of the linear law with the same initial slope (tests/models/dem_physics.rs holds the linear points to ~1e-13)."
            ),
        )?;
    }
    Ok(())
}
