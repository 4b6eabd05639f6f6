//! The design map's page, `sweep.html` beside the valve page (`mrbench valve --sweep`): the
//! cheapest adequate model over (gap/width, Bingham number) as a tile map with its boundaries,
//! the closest slit model's error against gap/width, the figures of merit against the first
//! swept key, the table of designs and each design's choices; and the valve page's section
//! that links it.

use super::super::fillers::Filler;
use super::super::html::{Page, esc};
use super::super::plot::{Chart, Legend, Style, Tile, TileMap};
use super::super::{Stamp, figure};
use crate::error::Result;
use crate::io::write_atomic;
use crate::limits::num;
use crate::valve::ladder::Model;
use crate::valve::sweep::map::{self, MapPoint};
use crate::valve::sweep::merit::{Solved, Target};
use crate::valve::sweep::{DesignResult, SweepRun};
use std::path::{Path, PathBuf};

/// The palette colour of each model on the map: the slit rungs in bright colours, pole to pole
/// and thin side apart, the two duct rungs grey and brown.
fn colour(id: &str) -> usize {
    match id {
        "a-poles" => 0,
        "b-poles" => 9,
        "c-poles" => 2,
        "d-poles" => 8,
        "a-thin" => 1,
        "b-thin" => 6,
        "c-thin" => 4,
        "d-thin" => 3,
        "e-duct" => 7,
        _ => 5,
    }
}

/// A swept key with its unit, from its name (`channel.gap_mm` → `channel.gap_mm (mm)`).
fn key_label(key: &str) -> String {
    let unit = [("_mm", "mm"), ("_pa_s", "Pa·s"), ("_A", "A"), ("turns", "turns"), ("divisions", "divisions")]
        .iter()
        .find(|(suffix, _)| key.ends_with(suffix))
        .map(|(_, u)| *u);
    match unit {
        Some(u) => format!("{key} ({u})"),
        None => key.to_string(),
    }
}

/// Writes `sweep.html` and its figures under `out`; returns the page's path.
pub fn write_sweep(root: &Path, out: &Path, run: &SweepRun) -> Result<PathBuf> {
    let stamp = Stamp::now(root);
    let mut page = Page::new(
        "The design map: which model does each design need?",
        &stamp,
        &[("index.html", "Valve"), ("sweep.html", "Design map"), ("../index.html", "Full report")],
    );
    intro(&mut page, run);
    page.heading("What the map finds");
    page.list(&map::findings(run).iter().map(|l| esc(l)).collect::<Vec<_>>());
    map_figure(&mut page, out, run, "sweep_map.png")?;
    slit_error(&mut page, out, run)?;
    merit_charts(&mut page, out, run)?;
    design_table(&mut page, run);
    choices(&mut page, run);
    let path = out.join("sweep.html");
    write_atomic(&path, page.finish().as_bytes())?;
    Ok(path)
}

/// The sweep: base, keys, settings, definitions.
fn intro(page: &mut Page, run: &SweepRun) {
    let s = &run.spec;
    let axes: Vec<String> = s
        .axes
        .iter()
        .map(|a| format!("<code>{}</code> = {}", esc(&a.key), a.values.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ")))
        .collect();
    let currents = match &s.currents_a {
        Some(c) => format!("{} A", c.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ")),
        None => format!(
            "each design's own: 0 to the current of {} T at the channel centre in four equal steps of B, and 2.5× that current",
            s.target_b_t
        ),
    };
    page.para(&format!(
        "{} designs: the base design <code>{}</code> with {} (every combination, the first key varying slowest), each meshed by \
the {} mesher and run through the valve's model ladder at the flow rates {} m³/s and the currents {}. Fluid: {}. Tolerance of the \
choice: {:.0} % of the reference (f), the duct with τ0(x, y) from the field. Sweep {}{}; {:.0} s of solves{}.",
        run.designs.len(),
        esc(&s.base),
        axes.join(" and "),
        s.mesher.name(),
        s.flow_rates_m3_s.iter().map(|q| format!("{q:.2e}")).collect::<Vec<_>>().join(", "),
        currents,
        esc(&s.fluid),
        100.0 * s.tolerance,
        &run.sweep_id[..12.min(run.sweep_id.len())],
        run.merged_shards.map_or(String::new(), |n| format!(", merged from {n} shards")),
        run.seconds,
        if run.merged_shards.is_some() { " summed over the shards" } else { " on this machine, the designs in parallel" }
    ));
    page.para(
        "<b>Definitions.</b> The section's <b>aspect ratio</b> is gap / width, the gap h pole to pole (along the field) and the \
width w across it (the paper's valve: 3 mm / 1 mm = 3). The <b>Bingham number</b> of an operating point is Bi = τ0·h / (μ·U), \
U = Q / (w·h) the mean velocity, τ0 the area mean of the yield stress over the section and μ the plastic viscosity, so \
Bi = τ0·w·h² / (μ·Q); Bi = 0 with no field. The <b>choice</b> is the first model up the ladder (a) → (f) whose Δp is within the \
tolerance of (f), of a rung's two slit readings the closer. The figures of merit are at the <b>rated flow rate</b>, the largest \
of the run's, by (f): Δp with no field, the controllable range Δp(I_max) / Δp(0) with I_max the largest current run, and the \
current that gives the target Δp, linear between the currents run.",
    );
}

/// The tile map of the chosen model over (gap/width, Bi), a figure saved as `png` under `out`.
fn map_figure(page: &mut Page, out: &Path, run: &SweepRun, png: &str) -> Result<()> {
    page.heading("The map: the cheapest adequate model");
    let points: Vec<MapPoint> = map::points(run);
    let ladder = Model::ladder();
    let categories: Vec<(String, usize)> = ladder.iter().map(|m| (m.label(), colour(&m.id()))).collect();
    let tiles: Vec<Tile> = points
        .iter()
        .map(|p| Tile {
            x: p.aspect_ratio,
            y: p.bingham,
            category: ladder.iter().position(|m| m.id() == p.choice).unwrap_or(ladder.len() - 1),
            hollow: p.marginal,
        })
        .collect();
    if tiles.is_empty() {
        page.para("No design of the sweep solved: there is nothing to map (the table below says why).");
        return Ok(());
    }
    let m = TileMap {
        title: format!("The cheapest model within {:.0} % of the duct reference (f)", 100.0 * run.spec.tolerance),
        x_label: "aspect ratio of the section, gap / width (1)".into(),
        y_label: "Bingham number Bi = τ0·h / (μ·U) (1)".into(),
        categories,
        tiles,
        zero_label: "Bi = 0".into(),
        hollow_label: "hollow: slit error within the reference's error of the tolerance".into(),
        size: (1060, 680),
    };
    figure(
        page,
        out,
        png,
        &m,
        "Each dot an operating point (design, current, flow rate) at its gap/width and Bingham number, coloured by the model \
chosen there; each tile reaches halfway to its neighbours in log space, and a black line is drawn where two touching tiles \
chose differently. The strip below holds the points with no field (Bi = 0). A hollow dot: the closest slit model's error is within \
the reference's own error (its h/2 check) of the tolerance, so a finer reference could turn that verdict.",
    )
}

/// The closest slit model's worst error per design against gap/width, with no field and at
/// the largest current.
fn slit_error(page: &mut Page, out: &Path, run: &SweepRun) -> Result<()> {
    page.heading("How far the closest slit model is from the duct");
    let worst_at = |s: &Solved, c: usize| {
        let c = &s.currents[c];
        (0..c.choice.len()).map(|k| map::closest_slit_error(c, k)).fold(0.0, f64::max)
    };
    let mut solved: Vec<(&DesignResult, &Solved)> = run.designs.iter().filter_map(|d| d.solved().map(|s| (d, s))).collect();
    solved.sort_by(|a, b| a.0.aspect_ratio.total_cmp(&b.0.aspect_ratio));
    let lowest: Vec<(f64, f64)> = solved.iter().map(|(d, s)| (d.aspect_ratio, worst_at(s, 0))).collect();
    let highest: Vec<(f64, f64)> = solved.iter().map(|(d, s)| (d.aspect_ratio, worst_at(s, s.currents.len() - 1))).collect();
    let span = lowest.iter().map(|p| p.0).fold(f64::INFINITY, f64::min)..=lowest.iter().map(|p| p.0).fold(0.0, f64::max);
    let tol = run.spec.tolerance;
    let mut c = Chart::new(
        "The closest slit model's largest error over the flow rates",
        "aspect ratio of the section, gap / width (1)",
        "relative error against (f) (1)",
    );
    c.log_x = true;
    c.log_y = true;
    c = c
        .series_in("smallest current run (0 A: no field)", lowest, Style::Points, 0)
        .series_in("largest current", highest, Style::Points, 3)
        .series_in(&format!("tolerance {:.0} %", 100.0 * tol), vec![(*span.start(), tol), (*span.end(), tol)], Style::Dashed, 7);
    c.legend = Legend::Right;
    c.size = (1000, 520);
    figure(
        page,
        out,
        "sweep_slit_error.png",
        &c,
        "Per design, the smallest error of the slit rungs (a)–(d), both readings, at each flow rate, and the largest of those over \
the flow rates: below the dashed line a slit rung serves every flow rate at that current.",
    )
}

/// Δp with no field, the controllable range and the current for the target Δp against the
/// first swept key, a curve per combination of the other keys.
fn merit_charts(page: &mut Page, out: &Path, run: &SweepRun) -> Result<()> {
    page.heading("Figures of merit against the swept dimensions");
    let Some(first) = run.spec.axes.first() else { return Ok(()) };
    let rated = run.designs.iter().find_map(|d| d.solved()).map_or(0.0, |s| s.merit.rated_flow_rate_m3_s);
    let target = run.spec.target_dp_pa;
    // the designs grouped by the values of every key but the first
    let mut groups: Vec<(Vec<f64>, Vec<&DesignResult>)> = Vec::new();
    for d in &run.designs {
        let rest = d.values[1..].to_vec();
        match groups.iter_mut().find(|(r, _)| *r == rest) {
            Some(g) => g.1.push(d),
            None => groups.push((rest, vec![d])),
        }
    }
    let name = |rest: &[f64]| -> String {
        let parts: Vec<String> = run.spec.axes[1..].iter().zip(rest).map(|(a, v)| format!("{} = {}", a.key, num(*v))).collect();
        if parts.is_empty() { "designs".into() } else { parts.join(", ") }
    };
    type Of = fn(&Solved) -> Option<f64>;
    let charts: [(&str, &str, String, Of, bool); 3] = [
        (
            "sweep_dp_off.png",
            "Δp with no field (MPa)",
            format!("Δp at zero field at Q = {rated:.2e} m³/s"),
            |s| Some(s.merit.dp_off_pa * 1e-6),
            true,
        ),
        (
            "sweep_range.png",
            "Δp(I_max) / Δp(0) (1)",
            format!("The controllable range at Q = {rated:.2e} m³/s"),
            |s| Some(s.merit.range),
            true,
        ),
        (
            "sweep_target_current.png",
            "current (A)",
            format!("The current for Δp = {} MPa at Q = {rated:.2e} m³/s", num(target * 1e-6)),
            |s| match s.merit.target {
                Target::Reached(i) => Some(i),
                _ => None,
            },
            false,
        ),
    ];
    for (file, y_label, title, of, log_y) in charts {
        let mut c = Chart::new(&title, &key_label(&first.key), y_label);
        c.log_y = log_y;
        for (k, (rest, designs)) in groups.iter().enumerate() {
            let pts: Vec<(f64, f64)> = designs.iter().filter_map(|d| d.solved().and_then(of).map(|v| (d.values[0], v))).collect();
            c = c.series_in(&name(rest), pts, Style::LinePoints, k);
        }
        c.legend = Legend::Right;
        c.size = (1000, 480);
        let caption = match file {
            "sweep_target_current.png" => "By the reference (f), linear between the currents run; a design whose Δp stays below \
the target at its largest current (out of reach) or starts above it has no point here (the table says which)."
                .to_string(),
            _ => "By the reference (f), at the rated (largest) flow rate.".to_string(),
        };
        figure(page, out, file, &c, &caption)?;
    }
    Ok(())
}

/// The designs with their figures of merit.
fn design_table(page: &mut Page, run: &SweepRun) {
    page.heading("The designs");
    let mut head = map::design_head(run);
    head.extend(
        [
            "gap × width (mm)",
            "gap / width",
            "Bi (above 0)",
            "slit / duct points",
            "closest slit, worst error",
            "Δp off (MPa)",
            "range",
            "current for the target",
            "reference error (h/2)",
            "time (s)",
        ]
        .map(String::from),
    );
    let rows: Vec<Vec<String>> = run
        .designs
        .iter()
        .map(|d| {
            let mut row = vec![d.index.to_string()];
            row.extend(d.values.iter().map(|v| num(*v)));
            row.push(format!("{} × {}", num(d.gap_m * 1e3), num(d.width_m * 1e3)));
            row.push(format!("{:.3}", d.aspect_ratio));
            match &d.outcome {
                crate::valve::sweep::Outcome::Solved(s) => {
                    let (slit, duct) = map::slit_duct_counts(s);
                    let bi: Vec<f64> = s.currents.iter().flat_map(|c| c.bingham.iter().copied()).filter(|b| *b > 0.0).collect();
                    row.extend([
                        match bi.is_empty() {
                            true => "—".into(),
                            false => format!(
                                "{:.3} – {:.3}",
                                bi.iter().copied().fold(f64::INFINITY, f64::min),
                                bi.iter().copied().fold(0.0, f64::max)
                            ),
                        },
                        format!("{slit} / {duct}"),
                        format!("{:.1} %", 100.0 * map::best_slit_worst_error(s)),
                        format!("{:.4}", s.merit.dp_off_pa * 1e-6),
                        format!("{:.2}", s.merit.range),
                        esc(&s.merit.target.describe()),
                        s.reference_error.map_or("—".into(), |e| format!("{e:.1e}")),
                        format!("{:.1}", d.seconds),
                    ]);
                }
                crate::valve::sweep::Outcome::Failed(why) => {
                    row.push(format!("failed: {}", esc(why)));
                    row.extend(std::iter::repeat_n(String::new(), 7));
                    row.push(format!("{:.1}", d.seconds));
                }
            }
            row
        })
        .collect();
    let h: Vec<&str> = head.iter().map(String::as_str).collect();
    page.table(&h, &rows);
}

/// Each design's choice per current and flow rate, folded.
fn choices(page: &mut Page, run: &SweepRun) {
    let mut html =
        String::from("<details><summary>Each design's choice per current and flow rate (model, its error, Bi)</summary>");
    for d in &run.designs {
        let Some(s) = d.solved() else { continue };
        html += &format!(
            "<p><b>Design {}</b>: {} (gap/width {:.3})</p><table><tr><th>current (A)</th><th>B centre (T)</th>",
            d.index,
            esc(&run.spec.describe(d.index)),
            d.aspect_ratio
        );
        for q in &run.spec.flow_rates_m3_s {
            html += &format!("<th>Q = {q:.2e} m³/s</th>");
        }
        html += "</tr>";
        for c in &s.currents {
            html += &format!("<tr><td>{:.4}</td><td>{:.4}</td>", c.current_a, c.b_centre_t);
            for (k, id) in c.choice.iter().enumerate() {
                let e = c.models.iter().find(|m| &m.model == id).map_or(0.0, |m| m.relative_error[k]);
                html += &format!("<td>{} ({:.1} %, Bi {:.3})</td>", esc(id), 100.0 * e, c.bingham[k]);
            }
            html += "</tr>";
        }
        html += "</table>";
    }
    html += "</details>\n";
    page.raw(&html);
}

/// The valve page's section: what the design map in this folder found, with a link to it, or
/// the command that makes it.
pub fn section(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("The design map: which model does each design need?");
    let file = out.join("sweep.json");
    let run: Option<std::result::Result<SweepRun, String>> = std::fs::read_to_string(&file).ok().map(|t| {
        serde_json::from_str(&t).map_err(|e| format!("{} is not a sweep.json this version reads ({e})", file.display()))
    });
    match run {
        None => page.para(&Filler::ValveSweep.sentence(
            &file.display().to_string(),
            "the cheapest adequate model over the section's aspect ratio and the Bingham number, and each design's figures of merit",
        )),
        Some(Err(e)) => page.para(&esc(&e)),
        Some(Ok(run)) => {
            page.para(&format!(
                "{} designs of <code>{}</code> (<a href=\"sweep.html\">the map, the figures of merit and the tables</a>):",
                run.designs.len(),
                esc(&run.spec.base)
            ));
            page.list(&map::findings(&run).iter().map(|l| esc(l)).collect::<Vec<_>>());
            // under its own name: sweep_map.png is the sweep's, listed in its manifest
            map_figure(page, out, &run, "valve_sweep_map.png")?;
        }
    }
    Ok(())
}
