//! The particle page's chart of where the sheared scene fails: the steady stress against the
//! time step and against the Mason number, each with the reference's error band, from what
//! `mrbench dem shear-stability` wrote (`OUT/dem-shear/shear_stability.json`, read as
//! [`ShearStability`]).

use super::{Record, read_json};
use crate::dem::shear::stability::{ShearStability, StabilityPoint, Verdict};
use crate::error::Result;
use crate::report::figure;
use crate::report::html::{Page, esc};
use crate::report::plot::{Chart, Legend, Style};
use std::path::Path;

pub(super) fn section(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("Stability of the sheared scene: the largest step and rate");
    let file = out.join("dem-shear").join("shear_stability.json");
    let missing = format!(
        "<b>Not in this folder yet.</b> <code>mrbench dem shear-stability reference/dem/shear_small.toml</code> (about 15 s \
         on 2 cores) writes <code>{}</code>: the steady stress as the step and the rate are pushed up, and what stops it.",
        esc(&file.display().to_string())
    );
    let record: Record<ShearStability> = read_json(&file, "a stability study (dem::shear::stability::ShearStability)");
    let Some(s) = record.or_say(page, &missing) else { return Ok(()) };
    page.para(&format!(
        "<code>{}</code> ({}; seed {}): the step times a factor at the scene's {:.3e} 1/s, then the rate times a factor at \
         the scene's step {:.3e} s. A run is within when its steady particle stress is within three combined standard errors \
         of the reference (the smallest step, the lowest rate); stopped when the stability guard ends it. <b>Step:</b> within \
         up to ×{}; first failure {}. <b>Rate:</b> within up to ×{}; first failure {}.",
        esc(&s.scene),
        esc(&s.integrator),
        s.seed.map_or("–".into(), |v| v.to_string()),
        s.rate_per_s,
        s.dt_s,
        s.largest_step_within,
        esc(s.step_fails_by.as_deref().unwrap_or("none")),
        s.largest_rate_within,
        esc(s.rate_fails_by.as_deref().unwrap_or("none")),
    ));
    for (name, pts, x_label, file, x) in [
        (
            "time step",
            &s.step,
            "time step dt (s)",
            "dem_shear_stability_dt.png",
            (|p: &StabilityPoint| p.dt_s) as fn(&StabilityPoint) -> f64,
        ),
        ("Mason number", &s.rate, "Mason number Mn = 9ηγ̇/(2μ0M²)", "dem_shear_stability_rate.png", |p: &StabilityPoint| {
            p.mason_number
        }),
    ] {
        let ran: Vec<&StabilityPoint> = pts.iter().filter(|p| p.verdict != Verdict::Stopped).collect();
        let mut c = Chart::new(&format!("Steady particle stress against the {name}"), x_label, "τ steady (kPa)");
        c.log_x = true;
        let reference = &pts[0].summary;
        let (lo, hi) = (
            (reference.steady_pa - 3.0 * reference.steady_stderr_pa) * 1e-3,
            (reference.steady_pa + 3.0 * reference.steady_stderr_pa) * 1e-3,
        );
        let xs: Vec<f64> = pts.iter().map(x).collect();
        let (x0, x1) = (xs[0], xs[xs.len() - 1]);
        c = c.series_in(
            "reference ± 3σ",
            vec![(x0, reference.steady_pa * 1e-3), (x1, reference.steady_pa * 1e-3)],
            Style::Dashed,
            1,
        );
        c.series.last_mut().expect("a series").band = Some(vec![(x0, lo, hi), (x1, lo, hi)]);
        c = c.series_in("runs (± 3σ)", ran.iter().map(|p| (x(p), p.summary.steady_pa * 1e-3)).collect(), Style::LinePoints, 0);
        c.series.last_mut().expect("a series").band = Some(
            ran.iter()
                .map(|p| {
                    let (t, e) = (p.summary.steady_pa * 1e-3, 3e-3 * p.summary.steady_stderr_pa);
                    (x(p), t - e, t + e)
                })
                .collect(),
        );
        let halted: Vec<(f64, f64)> = pts.iter().filter(|p| p.verdict == Verdict::Stopped).map(|p| (x(p), lo)).collect();
        if !halted.is_empty() {
            c = c.series_in("stopped by the guard (at the band's foot)", halted, Style::Points, 3);
        }
        c.legend = Legend::Right;
        c.size = (1000, 440);
        let stopped: Vec<String> =
            pts.iter().filter(|p| p.verdict == Verdict::Stopped).map(|p| format!("×{}", p.factor)).collect();
        figure(
            page,
            out,
            file,
            &c,
            &format!(
                "The steady particle stress (mean over the second half of the strain) with three standard errors, against the {name}; the dashed band is the reference's. {}",
                if stopped.is_empty() {
                    "No run was stopped by the guard.".to_string()
                } else {
                    format!("Stopped by the guard, no stress, marked at the foot of the reference band: {}.", stopped.join(", "))
                }
            ),
        )?;
    }
    Ok(())
}
