//! The valve page, `reports/valve/index.html`, written by `mrbench valve`: B across the gap
//! per current (the paper's Fig. 7 from our solver), the channel's |B| and τ0 maps, τ0 across
//! the gap with the quadratic fits, Δp(Q) of the whole ladder (the paper's Fig. 9 for every
//! model at once), errors against the reference, error against cost, the model-choice table,
//! measured data with every model's errors, the calibration, and the run's stage times.

use super::html::{Page, esc};
use super::plot::{Chart, Legend, MeshColour, MeshMap, Style};
use super::{Stamp, figure};
use crate::error::Result;
use crate::io::write_atomic;
use crate::valve::data::DataSet;
use crate::valve::fit::{Calibration, DataErrors};
use crate::valve::ladder::Model;
use crate::valve::{CurrentResult, ValveRun};
use std::path::{Path, PathBuf};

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

/// Writes the page; returns its path.
pub fn write(
    root: &Path,
    out: &Path,
    run: &ValveRun,
    data: &[DataSet],
    errors: &[DataErrors],
    cal: Option<&Calibration>,
    damper: Option<&crate::valve::damper::DamperReport>,
) -> Result<PathBuf> {
    let stamp = Stamp::now(root);
    let mut page = Page::new(
        "The valve, end to end",
        &stamp,
        &[("index.html", "Valve"), ("annular.html", "Annular valve (--scene annular)"), ("../index.html", "Full report")],
    );
    let head = headline_current(run);
    intro(&mut page, run);
    gap_field(&mut page, out, run)?;
    channel_maps(&mut page, out, run, head)?;
    yield_stress(&mut page, out, run)?;
    pressure_drop(&mut page, out, run, head, data)?;
    error_cost(&mut page, out, run)?;
    model_choice(&mut page, run);
    measurements(&mut page, out, run, data, errors)?;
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

/// The scene, the fluid and the discretisations, and the current of the paper's 0.6 T.
fn intro(page: &mut Page, run: &ValveRun) {
    let ch = run.channel;
    page.para(&format!(
        "Scene <code>{}</code>: the paper's valve. Channel {:.2} × {:.2} mm (x × y; the field crosses it along y, \
pole to pole), active length L = {} mm along the flow. Fluid: {}; plastic viscosity μ = {} Pa·s. Field: {} DOFs, Newton to 1e-10 at \
each current; duct: {} DOFs (P2). Reference model: (f), the duct cross-section with τ0(x, y) from the field; every other model's \
error is relative to it. <b>The paper's own measurements (its Fig. 5 and 9) are not published as numbers and are not among the data \
sets</b>; no public table of MR-valve Δp(Q) at several currents could be found.",
        esc(&run.scene),
        ch.width() * 1e3,
        ch.height() * 1e3,
        run.length_m * 1e3,
        esc(&run.fluid),
        run.viscosity_pa_s,
        run.field_dofs,
        run.duct_dofs
    ));
    if let Some(i) = run.target_current_a {
        page.para(&format!("The current that gives 0.6 T at the channel centre: <b>{i:.4} A</b> (secant iteration on B(I))."));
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
                format!("{:.0} + {:.4e}·s²", r.quadratic_poles.0, r.quadratic_poles.1),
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
            "quadratic τ0 fit, poles (Pa, s in m)",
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
fn measurements(page: &mut Page, out: &Path, run: &ValveRun, data: &[DataSet], errors: &[DataErrors]) -> Result<()> {
    page.heading("Against measurements");
    if data.is_empty() {
        page.para("No measured points for this valve were given (<code>--data FILE.csv</code>). The damper measurements in <code>../shared/data/</code> (Duchanoy et al. 2019) are for annular dampers, not this valve: they are held against the annular models below. The Kubík et al. 2023 pinch-valve fits come without a geometry and cannot be predicted by any scene here.");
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
    let fitted: Vec<String> =
        cal.fitted.iter().map(|f| format!("{:?} = {:.4e} ± {:.2e} {}", f.parameter, f.value, f.standard_error, f.unit)).collect();
    page.para(&format!(
        "Model {} fitted on the currents {:?} A ({} points), held out {:?} A ({} points), {} Gauss–Newton iterations: {}. RMS relative error on the fitted points {:.2} % → {:.2} %, on the held-out points {:.2} % → {:.2} %.",
        cal.model, cal.fit_currents_a, cal.fit_points, cal.test_currents_a, cal.test_points, cal.iterations, fitted.join("; "),
        100.0 * cal.fit_rms_before, 100.0 * cal.fit_rms_after, 100.0 * cal.test_rms_before, 100.0 * cal.test_rms_after
    ));
}

/// Where the annular damper measurements are held against models, or that they are absent.
fn damper_note(page: &mut Page, damper: Option<&crate::valve::damper::DamperReport>) {
    match damper {
        Some(d) => {
            let best = d.errors.iter().min_by(|a, b| a.peak_rms_relative.total_cmp(&b.peak_rms_relative));
            page.para(&format!(
                "The annular damper measurements (Duchanoy et al. 2019, {} runs) are held against the annular-gap models on the \
<a href=\"annular.html\">annular valve page</a>, written by the same run; the best model there misses the peak forces by {} RMS.",
                d.runs,
                best.map_or("—".into(), |e| format!("{:.0} % ({})", 100.0 * e.peak_rms_relative, e.model))
            ));
        }
        None => page.para(
            "The annular damper measurements (Duchanoy et al. 2019) are read from <code>../shared/data/</code>, which this checkout does not have: that comparison is left out.",
        ),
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
    let missing = "The same pipeline in the anchor codes (GetDP per current on the same mesh, plus the same slit formulas) is timed by <code>mrbench bench valve</code>; run it to see the ratio here.";
    let rows: Vec<super::bench_rows::BenchRow> = match super::bench_rows::read(&file) {
        Ok(rows) => rows.unwrap_or_default().into_iter().filter(|r| r.task.starts_with("valve pipeline")).collect(),
        Err(e) => {
            page.para(&format!("{missing} ({})", esc(&e.to_string())));
            return;
        }
    };
    if rows.is_empty() {
        page.para(missing);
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
    page.para(&format!("Against the anchor codes, from <code>mrbench bench valve</code> ({}, this machine):", super::when(&file)));
    page.table(&["task", "mrbench (s)", "baseline", "baseline (s)", "ratio"], &table);
}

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
read from <code>../shared/data/</code> (not copied into this repository).",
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
    d: Option<&crate::valve::damper::DamperReport>,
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
        Some(d) => damper_section(&mut page, out, d)?,
        None => page.para("The damper measurements (../shared/data) are absent: that section is left out."),
    }
    let path = out.join("annular.html");
    write_atomic(&path, page.finish().as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn baseline_of(root: &Path) -> String {
        let stamp = Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
        let mut page = Page::new("Valve", &stamp, &[]);
        baseline(&mut page, root);
        page.finish()
    }

    /// The baseline table shows the valve pipeline's rows of `bench.json`, typed; it says
    /// what to run where there are none, and why where the file is not a bench record.
    #[test]
    fn baseline_reads_the_valve_rows_of_bench_json() {
        let root = tempfile::tempdir().unwrap();
        assert!(baseline_of(root.path()).contains("run it to see the ratio here"));
        let bench = root.path().join("reports/bench");
        std::fs::create_dir_all(&bench).unwrap();
        let row = super::super::bench_rows::BenchRow {
            family: "valve".into(),
            task: "valve pipeline, 4 currents".into(),
            input: "gmsh/valve.msh".into(),
            size: 4,
            mrbench_s: 0.5,
            mrbench_error: None,
            external: Some("GetDP + slit formulas".into()),
            external_s: Some(20.0),
            external_error: None,
            speedup: Some(40.0),
        };
        let other = super::super::bench_rows::BenchRow { family: "flow".into(), task: "flow slit".into(), ..row.clone() };
        std::fs::write(bench.join("bench.json"), serde_json::to_string(&[row, other]).unwrap()).unwrap();
        let html = baseline_of(root.path());
        assert!(html.contains("<td>valve pipeline, 4 currents</td><td>0.500</td><td>GetDP + slit formulas</td><td>20.000</td><td>40.0×</td>"), "{html}");
        assert!(!html.contains("flow slit"));
        std::fs::write(bench.join("bench.json"), "{}").unwrap();
        assert!(baseline_of(root.path()).contains("not a bench.json this version reads"));
    }
}
