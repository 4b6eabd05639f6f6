//! The valve page, `reports/valve/index.html`, written by `mrbench valve`: B across the gap
//! per current (the paper's Fig. 7 from our solver), the channel's |B| and τ0 maps, τ0 across
//! the gap with the quadratic fits, Δp(Q) of the whole ladder (the paper's Fig. 9 for every
//! model at once), errors against the reference, error against cost, the model-choice table,
//! measured data with every model's errors, the calibration, and the run's stage times.

use super::html::{Page, esc};
use super::plot::{Chart, Legend, LengthUnit, MeshColour, MeshMap, Style};
use super::{Stamp, figure};
use crate::error::Result;
use crate::io::write_atomic;
use crate::valve::data::DataSet;
use crate::valve::fit::{Calibration, DataErrors};
use crate::valve::ladder::Model;
use crate::valve::{CurrentResult, ValveRun};
use std::path::{Path, PathBuf};

mod annular;
mod design;
mod map;
mod particle;
#[cfg(test)]
mod tests;

pub use annular::{damper_section, write_annular};
pub use map::write_sweep;

fn colour_of(m: Model) -> (usize, Style) {
    let ladder = Model::ladder();
    let k = ladder.iter().position(|x| *x == m).unwrap_or(0);
    match m.reading() {
        Some(crate::valve::ladder::Reading::Thin) => (k - 4, Style::Dashed),
        Some(_) => (k, Style::Line),
        None => (k - 4, Style::LinePoints),
    }
}

/// The current nearest the target-B current (the paper's 0.6 T).
fn headline_current(run: &ValveRun) -> &CurrentResult {
    let target = run.target_current_a.unwrap_or_else(|| run.currents.iter().map(|r| r.current_a).fold(0.0, f64::max));
    run.currents
        .iter()
        .min_by(|a, b| (a.current_a - target).abs().total_cmp(&(b.current_a - target).abs()))
        .expect("at least one current")
}

/// The damper comparison, or the measurements' file that is absent (a clone without the data
/// folder: `--data-dir`).
pub type Damper<'a> = std::result::Result<&'a crate::valve::damper::DamperReport, &'a Path>;

/// What the run was held against besides its own reference: the measured data sets with every
/// model's errors on them, the calibration if one ran, and the run's conclusion in words
/// ([`crate::valve::conclusion::conclusion`], computed once by the command).
pub struct Outcome<'a> {
    pub data: &'a [DataSet],
    pub errors: &'a [DataErrors],
    pub calibration: Option<&'a Calibration>,
    pub conclusion: &'a [String],
    /// (f) with τ0 from the particle model, where `--particle-tau0` gave a table.
    pub particle: Option<&'a crate::valve::particle::ParticleRung>,
    /// The design the run's scene was built from (`--design`), with its mesh's error.
    pub design: Option<&'a crate::valve::design::DesignRecord>,
}

/// Writes the page; returns its path.
pub fn write(root: &Path, out: &Path, run: &ValveRun, outcome: &Outcome, damper: Damper) -> Result<PathBuf> {
    let Outcome { data, errors, calibration: cal, conclusion, particle, design: made_from } = *outcome;
    let stamp = Stamp::now(root);
    let mut page = Page::new(
        "The valve, end to end",
        &stamp,
        &[
            ("index.html", "Valve"),
            ("annular.html", "Annular valve (--scene annular)"),
            ("sweep.html", "Design map (--sweep)"),
            ("../index.html", "Full report"),
        ],
    );
    let head = headline_current(run);
    intro(&mut page, run, made_from.is_some());
    design::section(&mut page, made_from);
    page.heading("Conclusion");
    page.list(&conclusion.iter().map(|l| esc(l)).collect::<Vec<_>>());
    gap_field(&mut page, out, run)?;
    channel_maps(&mut page, out, run, head)?;
    yield_stress(&mut page, out, run)?;
    pressure_drop(&mut page, out, run, head, data)?;
    error_cost(&mut page, out, run)?;
    model_choice(&mut page, run);
    map::section(&mut page, out)?;
    particle::section(&mut page, out, run, particle)?;
    measurements(&mut page, out, run, data, errors, damper.is_ok())?;
    if let Some(cal) = cal {
        calibration(&mut page, cal);
    }
    damper_note(&mut page, damper);
    run_cost(&mut page, run);
    baseline(&mut page, root);
    let path = out.join("index.html");
    write_atomic(&path, page.finish().as_bytes())?;
    Ok(path)
}

/// The scene (`design`: built from a design's parameters), the fluid and the discretisations,
/// and the current of the paper's 0.6 T.
fn intro(page: &mut Page, run: &ValveRun, design: bool) {
    let ch = run.channel;
    page.para(&format!(
        "Scene <code>{}</code>: {}. Channel {:.2} × {:.2} mm (x × y; the field crosses it along y, \
pole to pole), active length L = {} mm along the flow. Fluid: {}; plastic viscosity μ = {} Pa·s. Field: {} DOFs, Newton to 1e-10 at \
each current; duct: {} DOFs (P2). Reference model: (f), the duct cross-section with τ0(x, y) from the field; every other model's \
error is relative to it. <b>The paper's own measurements (its Fig. 5 and 9) are not published as numbers and are not among the data \
sets</b>; no public table of MR-valve Δp(Q) at several currents could be found.",
        esc(&run.scene),
        if design { "a valve design, the paper's valve with the dimensions below" } else { "the paper's valve" },
        ch.width() * 1e3,
        ch.height() * 1e3,
        run.length_m * 1e3,
        esc(&run.fluid),
        run.viscosity_pa_s,
        run.field_dofs,
        run.duct_dofs
    ));
    if let Some(i) = run.target_current_a {
        page.para(&format!(
            "The current that gives 0.6 T at the channel centre: <b>{i:.4} A</b> (secant iteration on B(I)). The channel \
has the fluid's own B(H), whose B/(μ0 H) is {:.2} at 0.6 T; the field page solves the same circuit with a linear channel of \
μr = 5 (<code>reference/scenes/valve_nonlinear.toml</code>, the scene its GetDP records are made from), a smaller gap reluctance, \
and so finds 0.6 T at a lower current: both are right for their channel, and this page's is the fluid's.",
            run.channel_mu_r_at_target
        ));
    }
}

/// |B| along a line of the channel (`line`: position in m, |B| in T), one curve per current
/// above zero, positions in mm.
fn b_lines(run: &ValveRun, title: &str, x_label: &str, line: fn(&CurrentResult) -> &[(f64, f64)]) -> Chart {
    let mut c = Chart::new(title, x_label, "|B| (T)");
    for (k, r) in run.currents.iter().enumerate().filter(|(_, r)| r.current_a > 0.0) {
        c = c.series_in(&format!("{:.3} A", r.current_a), line(r).iter().map(|&(s, b)| (s * 1e3, b)).collect(), Style::Line, k);
    }
    c.legend = Legend::UpperRight;
    c
}

/// |B| across the gap and across the thin side per current (the paper's Fig. 7), and the
/// field's numbers per current.
fn gap_field(page: &mut Page, out: &Path, run: &ValveRun) -> Result<()> {
    page.heading("Flux density across the gap (the paper's Fig. 7)");
    let c = b_lines(run, "|B| across the gap, pole to pole", "distance from the lower pole face y (mm)", |r| &r.gap_b);
    figure(
        page,
        out,
        "valve_gap_b.png",
        &c,
        "|B| along x = channel centre from pole face to pole face, one curve per coil current (P1 elements: B is constant in each triangle, hence the steps).",
    )?;
    let c = b_lines(run, "|B| across the thin side, at the mid-plane", "distance from the left wall x (mm)", |r| &r.across_b);
    figure(page, out, "valve_across_b.png", &c, "|B| along y = channel centre from aluminium wall to aluminium wall.")?;
    let rows: Vec<Vec<String>> = run
        .currents
        .iter()
        .map(|r| {
            vec![
                format!("{:.4}", r.current_a),
                format!("{:.4}", r.b_centre_t),
                format!("{:.4}", r.b_mean_section_t),
                format!("{:.0}", r.tau0_centre_pa),
                format!("{:.0}", r.tau0_mean_section_pa),
                format!("{:.0} + {:.1}·s²", r.quadratic_poles.0, r.quadratic_poles.1 * 1e-6),
                r.newton_iterations.to_string(),
                format!("{:.3}", r.field_wall_s),
            ]
        })
        .collect();
    page.table(
        &[
            "current (A)",
            "B centre (T)",
            "B mean over section (T)",
            "τ0 centre (Pa)",
            "τ0 mean (Pa)",
            "quadratic τ0 fit, poles (Pa, s in mm)",
            "Newton its",
            "field solve (s)",
        ],
        &rows,
    );
    Ok(())
}

/// |B| and τ0 over the channel's cross-section at the headline current.
fn channel_maps(page: &mut Page, out: &Path, run: &ValveRun, head: &CurrentResult) -> Result<()> {
    if let Ok(tri) = run.duct_mesh.triangles() {
        page.heading("The channel cross-section");
        for (name, values, label, what) in [
            ("valve_section_b.png", &head.section_b, "|B| (T)", "|B|"),
            ("valve_section_tau.png", &head.section_tau, "τ0 (Pa)", "the yield stress τ0(|B|)"),
        ] {
            let m = MeshMap {
                mesh: &run.duct_mesh,
                block: tri,
                title: format!("{label} at {:.3} A", head.current_a),
                colour: MeshColour::Scalar { values, label, log: false },
                view: None,
                edges: false,
                width: 560,
                unit: LengthUnit::Millimetre,
            };
            figure(
                page,
                out,
                name,
                &m,
                &format!("{what} at the element centroids of the duct mesh; the poles are at the top and bottom."),
            )?;
        }
    }
    Ok(())
}

/// τ0 from the mid-plane to the pole face per current, with the paper's quadratic fit.
fn yield_stress(page: &mut Page, out: &Path, run: &ValveRun) -> Result<()> {
    page.heading("Yield stress across the gap");
    let mut c = Chart::new(
        "τ0 across the half gap (poles reading) and the quadratic fit",
        "distance from the mid-plane s (mm)",
        "τ0 (kPa)",
    );
    for (k, r) in run.currents.iter().enumerate().filter(|(_, r)| r.current_a > 0.0) {
        let input = &r.slit_inputs.iter().find(|(rd, _)| *rd == crate::valve::ladder::Reading::Poles).expect("poles").1;
        c = c.series_in(
            &format!("{:.3} A", r.current_a),
            input.tau.iter().map(|&(s, t)| (s * 1e3, t * 1e-3)).collect(),
            Style::Line,
            k,
        );
        let (c0, c2) = r.quadratic_poles;
        c = c.series_in(
            &format!("{:.3} A, quadratic fit", r.current_a),
            input.tau.iter().map(|&(s, _)| (s * 1e3, (c0 + c2 * s * s) * 1e-3)).collect(),
            Style::Dashed,
            k,
        );
    }
    c.legend = Legend::Right;
    c.size = (1000, 560);
    figure(
        page,
        out,
        "valve_tau_profile.png",
        &c,
        "τ0(|B|) from the mid-plane to the pole face (solid) and the paper's quadratic profile fitted by least squares (dashed).",
    )?;
    Ok(())
}

/// Δp(Q) of every model at the headline current (with any measured points there), and of the
/// paper's model, the best slit and the reference at every current.
fn pressure_drop(page: &mut Page, out: &Path, run: &ValveRun, head: &CurrentResult, data: &[DataSet]) -> Result<()> {
    page.heading("Pressure drop against flow rate: the model ladder (the paper's Fig. 9, every model)");
    let mut c = Chart::new(
        &format!("Δp(Q) at {:.3} A (B = {:.3} T at the centre)", head.current_a, head.b_centre_t),
        "flow rate Q (m³/s)",
        "pressure drop Δp (MPa)",
    );
    for (m, curve) in &head.curves {
        let (k, style) = colour_of(*m);
        c = c.series_in(&m.label(), curve.iter().map(|&(q, dp)| (q, dp * 1e-6)).collect(), style, k);
    }
    for mr in head.models.iter().filter(|m| m.kind.is_duct()) {
        let (k, _) = colour_of(mr.kind);
        c = c.series_in(
            &mr.label,
            run.flow_rates_m3_s.iter().zip(&mr.pressure_drop_pa).map(|(&q, &dp)| (q, dp * 1e-6)).collect(),
            Style::LinePoints,
            k,
        );
    }
    for d in data {
        let pts: Vec<(f64, f64)> = d
            .points
            .iter()
            .filter(|p| crate::valve::same_current(p.current_a, head.current_a))
            .map(|p| (p.flow_rate_m3_s, p.pressure_drop_pa * 1e-6))
            .collect();
        if !pts.is_empty() {
            c = c.series_in(
                &format!("measured: {}", d.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()),
                pts,
                Style::Points,
                9,
            );
        }
    }
    c.legend = Legend::Right;
    c.size = (1000, 560);
    figure(
        page,
        out,
        "valve_dp_ladder.png",
        &c,
        "Solid: slit models with the gap read pole to pole; dashed: the gap read as the thin side; points: the duct models at the reference flow rates.",
    )?;
    let mut c =
        Chart::new("Δp(Q) at every current: c-poles, d-thin and the reference", "flow rate Q (m³/s)", "pressure drop Δp (MPa)");
    for (k, r) in run.currents.iter().enumerate() {
        for (m, curve) in r.curves.iter().filter(|(m, _)| m.id() == "c-poles" || m.id() == "d-thin") {
            let style = if m.id() == "c-poles" { Style::Dashed } else { Style::Line };
            c = c.series_in(
                &format!("{:.3} A {}", r.current_a, m.id()),
                curve.iter().map(|&(q, dp)| (q, dp * 1e-6)).collect(),
                style,
                k,
            );
        }
        let f = r.models.iter().find(|m| m.kind == Model::DuctField).expect("reference");
        c = c.series_in(
            &format!("{:.3} A f-duct-field", r.current_a),
            run.flow_rates_m3_s.iter().zip(&f.pressure_drop_pa).map(|(&q, &dp)| (q, dp * 1e-6)).collect(),
            Style::Points,
            k,
        );
    }
    c.legend = Legend::Right;
    c.size = (1000, 620);
    figure(
        page,
        out,
        "valve_dp_currents.png",
        &c,
        "One colour per current: dashed the paper's modified Buckingham (gap = pole to pole), solid the exact-profile slit across the thin side, points the reference duct.",
    )?;
    Ok(())
}

/// Each model's largest error against the reference and its cost, as a table and a chart, and
/// the reference's own discretisation error.
fn error_cost(page: &mut Page, out: &Path, run: &ValveRun) -> Result<()> {
    page.heading("Error against cost");
    let ladder = Model::ladder();
    let mut rows = Vec::new();
    let mut pts = Vec::new();
    for m in &ladder {
        let mut worst: f64 = 0.0;
        let mut cost = Vec::new();
        for r in run.currents.iter().filter(|r| r.current_a > 0.0) {
            let mr = r.models.iter().find(|x| x.kind == *m).expect("model");
            worst = mr.relative_error.iter().fold(worst, |a, &e| a.max(e));
            cost.push(mr.cost_s);
        }
        cost.sort_by(f64::total_cmp);
        let median = cost.get(cost.len() / 2).copied().unwrap_or(f64::NAN);
        let per_current: Vec<String> = run
            .currents
            .iter()
            .map(|r| {
                let mr = r.models.iter().find(|x| x.kind == *m).expect("model");
                format!("{:.1}", 100.0 * mr.relative_error.iter().fold(0.0f64, |a, &e| a.max(e)))
            })
            .collect();
        let mut row = vec![m.id(), esc(&m.label()), format!("{median:.2e}")];
        row.extend(per_current);
        rows.push(row);
        if *m != Model::DuctField {
            pts.push((*m, median, worst));
        }
    }
    let mut header = vec!["model".to_string(), "what".into(), "cost per point (s)".into()];
    header.extend(run.currents.iter().map(|r| format!("max error at {:.3} A (%)", r.current_a)));
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    page.table(&h, &rows);
    let mut c = Chart::new(
        "Model error against cost (all currents > 0, all reference flow rates)",
        "wall time per operating point (s)",
        "largest relative error against (f) (1)",
    );
    for (m, cost, err) in &pts {
        // one palette colour per rung and reading (a point has no line style to tell them apart)
        let k = ladder.iter().position(|x| x == m).unwrap_or(0);
        c = c.series_in(&m.label(), vec![(*cost, err.max(1e-6))], Style::Points, k);
    }
    c.log_x = true;
    c.log_y = true;
    c.legend = Legend::Right;
    c.size = (1000, 520);
    figure(
        page,
        out,
        "valve_error_cost.png",
        &c,
        "Each point is one model: its median wall time per operating point (field solve excluded — shared by all) and its largest error over the currents and flow rates. The reference (f) is left out (its error is 0 by definition).",
    )?;

    if let Some(rc) = &run.reference_check {
        let diffs: Vec<String> = rc
            .flow_rates_m3_s
            .iter()
            .zip(&rc.relative_difference)
            .map(|(q, d)| format!("{:.2} % at Q = {q:.2e} m³/s", 100.0 * d))
            .collect();
        page.para(&format!(
            "The reference's own discretisation error: (f) on the duct mesh ({} DOFs) and on one with twice the cells each way ({} DOFs) \
at {:.3} A differ by {}. Model errors well above this are real; the model choice at the {:.0} % tolerance is not decided by it.",
            rc.duct_dofs,
            rc.fine_duct_dofs,
            rc.current_a,
            diffs.join(", "),
            100.0 * run.tolerance
        ));
    }
    Ok(())
}

/// The first model up the ladder within the tolerance, per current and flow rate, and why the
/// slits miss.
fn model_choice(page: &mut Page, run: &ValveRun) {
    page.heading("Which model suffices where");
    page.para(&format!(
        "The first model up the ladder (a → f, the order of what each takes from the field and of its measured cost; of the two \
readings of one rung the closer) whose Δp is within {:.0} % of the reference (f). \"Model no more than a scene needs\" is this table.",
        100.0 * run.tolerance
    ));
    let worst = |id: &str| {
        run.currents
            .iter()
            .filter(|r| r.current_a > 0.0)
            .flat_map(|r| r.models.iter().filter(|m| m.model == id).flat_map(|m| m.relative_error.iter().copied()))
            .fold(0.0f64, f64::max)
    };
    page.para(&format!(
        "Why the slits miss here: the 1 × 3 mm channel is neither a wide slit nor read well as one. Across the 3 mm pole gap \
(the reading of the paper's Fig. 8) the slit's 1 mm \"width\" is narrower than its gap, and the paper's model (c-poles) \
misses the duct by up to {:.0} %; across the 1 mm thin side the side walls of a 1 : 3 section still hold a fifth of the flow back \
(the Newtonian slit is 21 % off at 0 A), and d-thin misses by up to {:.0} %. The field's variation over the section matters \
far less: the uniform-τ0 duct (e) stays within {:.1} % of (f).",
        100.0 * worst("c-poles"),
        100.0 * worst("d-thin"),
        100.0 * worst("e-duct")
    ));
    let mut header = vec!["current (A)".to_string(), "B centre (T)".into()];
    header.extend(run.flow_rates_m3_s.iter().map(|q| format!("Q = {q:.2e} m³/s")));
    let rows: Vec<Vec<String>> = run
        .currents
        .iter()
        .map(|r| {
            let mut row = vec![format!("{:.4}", r.current_a), format!("{:.4}", r.b_centre_t)];
            row.extend(r.choice.iter().enumerate().map(|(k, id)| {
                let e = r.models.iter().find(|m| &m.model == id).map_or(0.0, |m| m.relative_error[k]);
                format!("{id} ({:.1} %)", 100.0 * e)
            }));
            row
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    page.table(&h, &rows);
}

/// Each measured data set against every model: the error table and one chart per measured
/// current.
fn measurements(
    page: &mut Page,
    out: &Path,
    run: &ValveRun,
    data: &[DataSet],
    errors: &[DataErrors],
    dampers: bool,
) -> Result<()> {
    page.heading("Against measurements");
    if data.is_empty() {
        let dampers = if dampers {
            "The damper measurements of Duchanoy et al. (2019) are for annular dampers, not this valve: the annular valve page holds them against the annular models."
        } else {
            "The damper measurements of Duchanoy et al. (2019), for annular dampers, are absent from this run (next section)."
        };
        page.para(&format!("No measured points for this valve were given (<code>--data FILE.csv</code>). {dampers} The Kubík et al. 2023 pinch-valve fits come without a geometry and cannot be predicted by any scene here."));
    }
    for (d, e) in data.iter().zip(errors) {
        page.para(&format!(
            "<code>{}</code> — source: {} ({} points, {} with Δp = 0 left out of the relative errors).",
            esc(&e.path),
            esc(&d.source),
            e.points,
            e.zero_points
        ));
        let rows: Vec<Vec<String>> = e
            .models
            .iter()
            .map(|m| {
                vec![
                    m.model.clone(),
                    format!("{:.2}", 100.0 * m.rms_relative),
                    format!("{:.2}", 100.0 * m.max_relative),
                    m.points.to_string(),
                ]
            })
            .collect();
        page.table(&["model", "RMS relative error (%)", "max relative error (%)", "points"], &rows);
        // the paper's Fig. 9 for every model at once: measured points and each model at the
        // same (I, Q), one chart per measured current
        for (ci, current) in d.currents().iter().enumerate() {
            let Some(r) = run.at_current(*current) else {
                continue;
            };
            let mut c = Chart::new(
                &format!(
                    "{} at {current} A: measured and every model",
                    d.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()
                ),
                "flow rate Q (m³/s)",
                "pressure drop Δp (MPa)",
            );
            let measured: Vec<(f64, f64)> = d
                .points
                .iter()
                .filter(|p| p.current_a == *current)
                .map(|p| (p.flow_rate_m3_s, p.pressure_drop_pa * 1e-6))
                .collect();
            let mut at: Vec<&(f64, Vec<f64>)> = r.at_data.iter().collect();
            at.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (k, m) in Model::ladder().iter().enumerate() {
                let (col, style) = colour_of(*m);
                c = c.series_in(&m.label(), at.iter().map(|(q, v)| (*q, v[k] * 1e-6)).collect(), style, col);
            }
            c = c.series_in("measured", measured, Style::Points, 9);
            c.legend = Legend::Right;
            c.size = (1000, 520);
            figure(
                page,
                out,
                &format!("valve_data_{}_{ci}.png", errors.iter().position(|x| x.path == e.path).unwrap_or(0)),
                &c,
                "Measured points and every model's Δp at the same current and flow rates.",
            )?;
        }
    }
    Ok(())
}

/// The fitted parameters and the errors before and after, on the fitted and the held-out
/// currents.
fn calibration(page: &mut Page, cal: &Calibration) {
    page.heading("Calibration");
    let fitted: Vec<String> = cal
        .fitted
        .iter()
        .map(|f| format!("{} = {:.4e} ± {:.2e} {}", f.parameter.label(), f.value, f.standard_error, f.unit))
        .collect();
    page.para(&format!(
        "Model {} fitted on the currents {:?} A ({} points), held out {:?} A ({} points), {} Gauss–Newton iterations: {}. RMS relative error on the fitted points {:.2} % → {:.2} %, on the held-out points {:.2} % → {:.2} %.",
        cal.model, cal.fit_currents_a, cal.fit_points, cal.test_currents_a, cal.test_points, cal.iterations, fitted.join("; "),
        100.0 * cal.fit_rms_before, 100.0 * cal.fit_rms_after, 100.0 * cal.test_rms_before, 100.0 * cal.test_rms_after
    ));
}

/// Where the annular damper measurements are held against models, or that they are absent.
fn damper_note(page: &mut Page, damper: Damper) {
    match damper {
        Ok(d) => {
            let best = d.errors.iter().min_by(|a, b| a.peak_rms_relative.total_cmp(&b.peak_rms_relative));
            page.para(&format!(
                "The annular damper measurements (Duchanoy et al. 2019, {} runs) are held against the annular-gap models on the \
<a href=\"annular.html\">annular valve page</a>, written by the same run; the best model there misses the peak forces by {} RMS.",
                d.runs,
                best.map_or("—".into(), |e| format!("{:.0} % ({})", 100.0 * e.peak_rms_relative, e.model))
            ));
        }
        Err(path) => page.para(&format!(
            "The annular damper measurements (Duchanoy et al. 2019) are not in this run: <code>{}</code> is absent (<code>--data-dir</code> names the folder of the third-party data), so that comparison is left out.",
            esc(&path.display().to_string())
        )),
    }
}

/// The run's wall time per stage.
fn run_cost(page: &mut Page, run: &ValveRun) {
    page.heading("What the run cost");
    let t = &run.timing;
    page.table(
        &["stage", "wall time (s)"],
        &[
            vec!["set-up (scene, mesh, symbolic factorisation, duct)".into(), format!("{:.3}", t.setup_s)],
            vec!["current search (B(I) secant to 0.6 T)".into(), format!("{:.3}", t.current_search_s)],
            vec![format!("field solves ({} currents)", run.currents.len()), format!("{:.3}", t.field_s)],
            vec!["slit models (a)–(d), both readings, with curves".into(), format!("{:.3}", t.slit_models_s)],
            vec!["duct models (e), (f)".into(), format!("{:.3}", t.duct_models_s)],
            vec!["the reference's h/2 check".into(), format!("{:.3}", t.reference_check_s)],
            vec!["total".into(), format!("{:.3}", t.total_s)],
        ],
    );
}

/// The ratio against the anchor codes, from the last `mrbench bench valve` (its JSON), which
/// runs GetDP per current: too slow to repeat inside every valve run.
fn baseline(page: &mut Page, root: &Path) {
    let file = root.join("reports/bench/bench.json");
    let missing = super::fillers::Filler::BenchValve.sentence(
        "reports/bench/bench.json",
        "the same pipeline in the anchor codes (GetDP per current on the same mesh, plus the same slit formulas) timed beside this one, and the ratio",
    );
    let rows: Vec<super::bench_rows::BenchRow> = match super::bench_rows::read(&file) {
        Ok(rows) => rows.unwrap_or_default().into_iter().filter(|r| r.task.starts_with("valve pipeline")).collect(),
        Err(e) => {
            page.para(&format!("{missing} ({})", esc(&e.to_string())));
            return;
        }
    };
    if rows.is_empty() {
        page.para(&missing);
        return;
    }
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".into(), f);
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                esc(&r.task),
                format!("{:.3}", r.mrbench_s),
                r.external.as_deref().map_or("—".into(), esc),
                opt(r.external_s, &|x| format!("{x:.3}")),
                opt(r.speedup, &|x| format!("{x:.1}×")),
            ]
        })
        .collect();
    page.para(&format!(
        "Against the anchor codes, from <code>mrbench bench valve</code> ({}, this machine):",
        super::when(&file)
    ));
    page.table(&["task", "mrbench (s)", "baseline", "baseline (s)", "ratio"], &table);
}
