//! The paper's scene at the settings where LAMMPS chattered or lost particles.

use crate::dem::study::Study;
use crate::report::html::{Page, esc};

/// The study's runs of the paper's scene, beside what LAMMPS did at the same settings.
pub(super) fn section(page: &mut Page, s: &Study) {
    page.heading("The paper's scene at the LAMMPS boundaries");
    let lammps = |integ: &str, xi: f64, f: f64| -> &str {
        match (integ, (xi * 10.0).round() as i32, (f * 10.0).round() as i32) {
            ("verlet", 3, 10) => "clean",
            ("verlet", 7, 10) => "chatters (970/1000 by 8 ms, speeds 25× too high)",
            ("verlet", 3, 15) => "chatters",
            ("verlet", 3, 30) => "loses particles",
            _ => "—",
        }
    };
    let table: Vec<Vec<String>> = s
        .scene_cases
        .iter()
        .map(|r| {
            let trip = match (r.first_trip, r.first_trip_step) {
                (Some(t), Some(st)) => {
                    format!("{} at step {st}{}", t.name(), if r.ended_early { " (ended: NaN or overlap)" } else { "" })
                }
                _ => "clean".into(),
            };
            vec![
                esc(&r.integrator),
                format!("{}", r.xi),
                format!("{}× = {:.2e} s", r.dt_factor, r.dt_s),
                format!("{}/{}", r.steps_done, r.steps),
                esc(&trip),
                r.chattering_ever.to_string(),
                format!("{:.3}", r.max_speed_m_s),
                format!("{}", r.final_metrics.largest_cluster),
                esc(lammps(&r.integrator, r.xi, r.dt_factor)),
            ]
        })
        .collect();
    page.para(&format!(
        "Runs of the paper's scene for {} steps of the paper's dt (the same physical time at every dt). A chatter or speed trip is recorded and the run goes on to see how far the chatter spreads; a NaN or an overlap ends it.",
        s.params.scene_steps
    ));
    page.table(
        &["integrator", "ξ", "dt", "steps", "guard", "spheres that chattered", "max speed (m/s)", "largest cluster", "LAMMPS"],
        &table,
    );
}
