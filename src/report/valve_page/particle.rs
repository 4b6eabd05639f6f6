//! The valve page's section "τ0 from the particle model": the reference (f) solved with the
//! fluid maker's τ0(B) and with the one a sheared particle model predicts (`--particle-tau0`).

use super::super::figure;
use super::super::html::{Page, esc};
use super::super::plot::{Chart, Legend, Style};
use crate::error::Result;
use crate::valve::ValveRun;
use crate::valve::particle::ParticleRung;
use std::path::Path;

const HEADING: &str = "τ0 from the particle model";

/// The section, or the two commands that fill it.
pub fn section(page: &mut Page, out: &Path, run: &ValveRun, rung: Option<&ParticleRung>) -> Result<()> {
    page.heading(HEADING);
    let Some(p) = rung else {
        page.para(
            "<b>Not in this run.</b> <code>mrbench dem shear reference/dem/shear.toml --fields 2.5e4,5e4,1e5,2e5,4e5,8e5</code> \
             (about 2½ min on 2 cores: fixed dipoles, overdamped, so one run is scaled to every field) writes \
             <code>reports/dem-shear/tau0_h.csv</code>, the particle model's yield stress against the field; \
             <code>mrbench valve --particle-tau0 reports/dem-shear/tau0_h.csv</code> then solves the reference (f) again with \
             it at every current, beside the fluid maker's curve.",
        );
        return Ok(());
    };
    let t = &p.table;
    page.para(&format!(
        "The reference (f), the duct with τ0 at every quadrature point, solved twice on the same field: with the fluid law \
         ({}) and with {}. H in the fluid is the channel material's B–H curve at |B| (the curve the field was solved with). \
         Between the table's {} fields (H = {:.3e} … {:.3e} A/m) τ0 is a power law; below the first it goes as H² (the \
         point dipoles' linear-magnetisation limit), above the last it stays at the last value — the table columns \
         \"below\" and \"above\" say which share of the section that is. The particle model's φ = {} against the fluid \
         law's (the volume fraction in its name); {:.1} s for every current.",
        esc(&p.fluid),
        esc(&p.source),
        t.points.len(),
        t.points[0].0,
        t.points[t.points.len() - 1].0,
        t.volume_fraction,
        p.wall_s
    ));
    // the table's own fields at their B in the channel (h_b is increasing in B)
    let b_of_h = |h: f64| {
        p.h_b.windows(2).find(|w| w[0].1 <= h && h <= w[1].1).map(|w| {
            let s = (h - w[0].1) / (w[1].1 - w[0].1);
            w[0].0 + s * (w[1].0 - w[0].0)
        })
    };
    let table_pts: Vec<(f64, f64)> = t.points.iter().filter_map(|&(h, tau)| b_of_h(h).map(|b| (b, tau * 1e-3))).collect();
    let mut c =
        Chart::new("τ0 against |B| in the fluid: the fluid law and the particle model", "|B| in the fluid (T)", "τ0 (kPa)")
            .series_in("fluid law", p.tau0_b.iter().map(|&(b, f, _)| (b, f * 1e-3)).collect(), Style::Line, 0)
            .series_in("particle model", p.tau0_b.iter().map(|&(b, _, d)| (b, d * 1e-3)).collect(), Style::Dashed, 1);
    if !table_pts.is_empty() {
        c = c.series_in("particle model: the table's fields", table_pts, Style::Points, 1);
    }
    c.legend = Legend::Right;
    c.size = (1000, 520);
    figure(
        page,
        out,
        "valve_particle_tau0.png",
        &c,
        "τ0(|B|) by the fluid law (solid) and by the particle model through the channel's H(B) (dashed; points: the fields the particles were sheared at).",
    )?;
    let mut c = Chart::new(
        "Δp(Q) of the reference (f) at every current: τ0 from the fluid law and from the particle model",
        "flow rate Q (m³/s)",
        "pressure drop Δp (MPa)",
    );
    for (k, a) in p.currents.iter().enumerate() {
        let pts = |v: &[f64]| p.flow_rates_m3_s.iter().zip(v).map(|(&q, &dp)| (q, dp * 1e-6)).collect::<Vec<_>>();
        c = c.series_in(&format!("{:.3} A, fluid law", a.current_a), pts(&a.reference_pa), Style::LinePoints, k);
        c = c.series_in(&format!("{:.3} A, particle model", a.current_a), pts(&a.pressure_drop_pa), Style::Dashed, k);
    }
    c.legend = Legend::Right;
    c.size = (1000, 620);
    figure(
        page,
        out,
        "valve_particle_dp.png",
        &c,
        "One colour per current: solid with points the fluid law, dashed the particle model's τ0; at 0 A both are the Newtonian duct.",
    )?;
    let last = p.flow_rates_m3_s.len() - 1;
    let rows: Vec<Vec<String>> = p
        .currents
        .iter()
        .map(|a| {
            let b = run.at_current(a.current_a).map_or(f64::NAN, |r| r.b_centre_t);
            let ratio = |x: f64, y: f64| if y > 0.0 { format!("{:.3}", x / y) } else { "–".into() };
            vec![
                format!("{:.3}", a.current_a),
                format!("{b:.3}"),
                format!("{:.0}", a.reference_tau0_mean_pa),
                format!("{:.0}", a.tau0_mean_pa),
                ratio(a.tau0_mean_pa, a.reference_tau0_mean_pa),
                format!("{:.4}", a.reference_pa[last] * 1e-6),
                format!("{:.4}", a.pressure_drop_pa[last] * 1e-6),
                ratio(a.pressure_drop_pa[last], a.reference_pa[last]),
                format!("{:.0} %", 100.0 * a.share_below),
                format!("{:.0} %", 100.0 * a.share_above),
            ]
        })
        .collect();
    page.table(
        &[
            "current (A)",
            "B centre (T)",
            "τ0 section mean, fluid law (Pa)",
            "particle model (Pa)",
            "ratio",
            &format!("Δp at {:.2e} m³/s, fluid law (MPa)", p.flow_rates_m3_s[last]),
            "particle model (MPa)",
            "ratio",
            "section below the table",
            "above it",
        ],
        &rows,
    );
    Ok(())
}
