//! The annular valve page (`mrbench valve --scene annular`) and the damper section: the
//! annular-gap models against the damper measurements.

use super::Damper;
use crate::error::Result;
use crate::io::write_atomic;
use crate::report::html::{Page, esc};
use crate::report::plot::{Chart, Legend, Style};
use crate::report::{Stamp, figure};
use std::path::{Path, PathBuf};

/// The damper set against the annular models: the error table, the calibration, and force
/// against velocity for a weak-field and a strong-field run of one damper (the loops the
/// quasi-static models cannot follow).
pub fn damper_section(page: &mut Page, out: &Path, d: &crate::valve::damper::DamperReport) -> Result<()> {
    use crate::valve::damper::DamperModel;
    page.heading("Annular dampers against measurements (Duchanoy et al. 2019)");
    page.para(&format!(
        "<code>{}</code> — {}. {} runs of {} dampers (annular gap 1–2 mm, active length 3–10 mm, two fluids), each with the yield \
stress the authors assigned to it; the coil current is not stated. Force against velocity predicted from the geometry, the \
viscosity and that yield stress, with <b>no fitting</b>: Q = A_p|v| through the gap, F = sign(v)·A_p·Δp(Q). Third-party data, \
read from the third-party data folder (<code>--data-dir</code>; not copied into this repository).",
        esc(&d.path),
        esc(&d.source),
        d.runs,
        d.dampers
    ));
    let rows: Vec<Vec<String>> = d
        .errors
        .iter()
        .map(|e| {
            vec![
                e.model.to_string(),
                esc(DamperModel::ALL.iter().find(|m| m.id() == e.model).map_or("", |m| m.label())),
                format!("{:.1}", 100.0 * e.peak_rms_relative),
                format!("{:.1}", 100.0 * e.peak_max_relative),
                format!("{:.1}", 100.0 * e.loop_rms_normalised),
                format!("{:.2e}", e.cost_s),
            ]
        })
        .collect();
    page.table(
        &[
            "model",
            "what",
            "RMS error at peak velocity (%)",
            "max error at peak velocity (%)",
            "RMS over the loop, of max |F| (%)",
            "cost per sample (s)",
        ],
        &rows,
    );
    page.para(
        "Where the quasi-static models fail: the measured forces barely rise with the assigned yield stress (a 20× range of τ0 moves the \
peak force by tens of percent), so the models that carry the yield stress over-predict the strong-field runs several times over, \
while the Newtonian one under-predicts the weak-field runs; and the measured loops are open — the force changes sign well before the \
velocity does (friction, compliance, inertia of a cyclic test), which no steady valve-mode model can produce.",
    );
    if let Some(c) = &d.calibration {
        if let Some(why) = &c.two_parameter_failure {
            page.para(&format!(
                "Fitting the viscosity and the yield-stress scale together fails: {}. The yield scale alone is fitted below (viscosity as stated).",
                esc(why)
            ));
        }
        page.para(&format!(
            "Calibration of the {} model on the peak-velocity forces of the runs with even yield rank within their damper ({} runs), \
tested on the odd ones ({} runs): viscosity scale {:.3} ± {:.3}, yield-stress scale {:.4} ± {:.4}. RMS relative error on the fitted \
runs {:.1} % → {:.1} %, on the held-out runs {:.1} % → {:.1} %. A yield scale far below 1 says the assigned yield stresses are not \
what acts in the gap.",
            c.model,
            c.fit_runs,
            c.test_runs,
            c.viscosity_scale,
            c.viscosity_scale_se,
            c.yield_scale,
            c.yield_scale_se,
            100.0 * c.fit_rms_before,
            100.0 * c.fit_rms_after,
            100.0 * c.test_rms_before,
            100.0 * c.test_rms_after
        ));
    }
    for (k, (title, loop_)) in d.loops.iter().enumerate() {
        let mut c = Chart::new(title, "piston velocity v (mm/s)", "force F (N)");
        c = c.series_in("measured", loop_.measured.iter().map(|&(v, f)| (v * 1e3, f)).collect(), Style::Points, 9);
        for (j, (m, pts)) in loop_.models.iter().enumerate() {
            c = c.series_in(m, pts.iter().map(|&(v, f)| (v * 1e3, f)).collect(), Style::Line, j);
        }
        c.legend = Legend::UpperLeft;
        figure(
            page,
            out,
            &format!("valve_damper_loop_{k}.png"),
            &c,
            "Measured force–velocity loop (points) and each model's quasi-static curve.",
        )?;
    }
    Ok(())
}

/// `mrbench valve --scene annular`: the annular valve page.
pub fn write_annular(
    root: &Path,
    out: &Path,
    run: &crate::valve::annular::AnnularRun,
    d: Damper,
    design: Option<&crate::valve::design::DesignRecord>,
) -> Result<PathBuf> {
    use crate::valve::annular::AnnularModel;
    let stamp = Stamp::now(root);
    let mut page = Page::new(
        "The annular valve",
        &stamp,
        &[("index.html", "Valve"), ("annular.html", "Annular valve"), ("../index.html", "Full report")],
    );
    let g = run.gap;
    page.para(&format!(
        "Scene <code>{}</code>: an axisymmetric damper piston with a coil in its groove and a {:.2} mm annular gap (r {:.1}–{:.1} mm, \
z {:.1}–{:.1} mm) to the housing; {} field DOFs (P1, Newton). The flow runs along z through the gap; the field crosses it radially \
at the two pole flanges, so τ0 varies along the flow. Plastic viscosity {} Pa·s. Reference: (d), the exact Bingham annulus with the \
local τ0(z) integrated along the gap (lubrication approximation).",
        esc(&run.scene),
        g.width() * 1e3,
        g.x[0] * 1e3,
        g.x[1] * 1e3,
        g.y[0] * 1e3,
        g.y[1] * 1e3,
        run.field_dofs,
        run.viscosity_pa_s
    ));
    super::design::section(&mut page, design);
    let mut c = Chart::new("|B| along the gap at mid-gap radius", "axial position z (mm)", "|B| (T)");
    for (k, r) in run.currents.iter().enumerate().filter(|(_, r)| r.current_a > 0.0) {
        c = c.series_in(&format!("{} A", r.current_a), r.b_z.iter().map(|&(z, b)| (z * 1e3, b)).collect(), Style::Line, k);
    }
    c.legend = Legend::UpperRight;
    figure(
        &mut page,
        out,
        "annular_b_z.png",
        &c,
        "|B| at the middle of the gap along the flow: high at the flanges, near zero over the coil groove.",
    )?;
    let mut rows = Vec::new();
    for r in &run.currents {
        for m in &r.models {
            let mut row = vec![
                format!("{}", r.current_a),
                format!("{:.3}", r.b_max_t),
                format!("{:.0}", r.tau_mean_pa),
                esc(AnnularModel::ALL.iter().find(|x| x.id() == m.model).map_or("", |x| x.label())),
            ];
            row.extend(m.pressure_drop_pa.iter().zip(&m.relative_error).map(|(p, e)| format!("{:.4e} ({:.1} %)", p, 100.0 * e)));
            row.push(format!("{:.1e}", m.cost_s));
            rows.push(row);
        }
    }
    let mut header = vec!["current (A)".to_string(), "max B (T)".into(), "mean τ0 (Pa)".into(), "model".into()];
    header.extend(run.flow_rates_m3_s.iter().map(|q| format!("Δp at Q = {q:.1e} m³/s (error)")));
    header.push("cost per point (s)".into());
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    page.heading("Pressure drop: the annular ladder");
    page.table(&h, &rows);
    let choice: Vec<Vec<String>> = run
        .currents
        .iter()
        .map(|r| {
            let mut row = vec![format!("{}", r.current_a)];
            row.extend(r.choice.iter().map(|c| c.to_string()));
            row
        })
        .collect();
    let mut header = vec!["current (A)".to_string()];
    header.extend(run.flow_rates_m3_s.iter().map(|q| format!("Q = {q:.1e} m³/s")));
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    page.para("The first model up the ladder within the tolerance of (d):");
    page.table(&h, &choice);
    let head = run.currents.iter().max_by(|a, b| a.current_a.total_cmp(&b.current_a)).expect("a current");
    let mut c = Chart::new(&format!("Δp per model at {} A", head.current_a), "flow rate Q (m³/s)", "pressure drop Δp (MPa)");
    for (k, m) in head.models.iter().enumerate() {
        c = c.series_in(
            m.model,
            run.flow_rates_m3_s.iter().zip(&m.pressure_drop_pa).map(|(&q, &p)| (q, p * 1e-6)).collect(),
            Style::LinePoints,
            k,
        );
    }
    figure(
        &mut page,
        out,
        "annular_dp.png",
        &c,
        "The annular ladder at the highest current: the mean-τ0 models against the local ones.",
    )?;
    match d {
        Ok(d) => damper_section(&mut page, out, d)?,
        Err(path) => page.para(&format!(
            "The damper measurements are not in this run: <code>{}</code> is absent (<code>--data-dir</code> names the folder of the third-party data), so that section is left out.",
            esc(&path.display().to_string())
        )),
    }
    let path = out.join("annular.html");
    write_atomic(&path, page.finish().as_bytes())?;
    Ok(path)
}
