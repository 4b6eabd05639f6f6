//! The whole 8 ms test: wall time against the score per model and start, from the record
//! `OUT/dem/paper_8ms.json`.

use super::{Record, SCORE_FLOOR, read_json, score_chart};
use crate::dem::study::WholeTestRun;
use crate::error::Result;
use crate::report::fillers::Filler;
use crate::report::html::{Page, esc};
use crate::report::plot::Style;
use crate::report::{figure, when};
use std::path::Path;

/// A whole-test model's name short enough for the chart's legend (the table keeps it whole).
fn legend_name(model: &str) -> String {
    model
        .replace("overdamped-implicit-heun", "implicit Heun")
        .replace("overdamped-implicit-bdf2", "implicit BDF2")
        .replace("overdamped-implicit-adaptive", "adaptive Heun")
        .replace("overdamped-implicit", "implicit Euler")
        .replace(", 1× dt", "")
        .replace(" steps extrapolated", "")
}

/// The paper's whole test (500 000 steps, 8 ms) by each model from each start, as recorded in
/// `OUT/dem/paper_8ms.json` (one [`crate::dem::study::WholeTestRun`] per model and start): wall
/// time against the score, with the issue's two time goals and the threshold of "within the
/// spread".
pub(super) fn section(page: &mut Page, out: &Path, dir: &Path) -> Result<()> {
    page.heading("The whole 8 ms test: wall time against accuracy");
    let file = dir.join("paper_8ms.json");
    let record: Record<Vec<WholeTestRun>> = read_json(&file, "a list of whole-test runs (dem::study::WholeTestRun)");
    let Some(runs) = record.or_say(
        page,
        &Filler::DemWholeTest.sentence(
            "reports/dem/paper_8ms.json",
            "one model (its flags; --seed for the start) over the paper's whole 8 ms scored against the plain Verlet run from the same start, recorded run by run",
        ),
    ) else {
        return Ok(());
    };
    page.para(&format!(
        "Each model runs the paper's scene for its 8 ms from a start (the seed of the random insertion) and is scored against the plain velocity-Verlet run \
from the same start, in units of the spread of six plain starts (as in the table above); it is <b>within the spread</b> when its score is at most the \
smallest score of a change of start (the threshold, about 2.5). The goals: the whole test with chains matching in under 40 s by velocity \
Verlet at a 6-diameter cutoff, and in under 5 s by the cheapest model that matches. Wall times on the machine each run names (read from <code>{}</code>, {}).",
        esc(&file.display().to_string()),
        when(&file)
    ));
    let mut models: Vec<&str> = runs.iter().map(|r| r.model.as_str()).collect();
    models.dedup();
    // Each start has its own threshold (the smallest score of a change from it), so the chart
    // draws the score over its start's threshold: within the spread ⇔ at most 1.
    let mut c =
        score_chart("the whole 8 ms test: wall time against score", "wall time (s)", "score over its start's threshold (1)", 560);
    let (mut ymin, mut ymax) = (f64::INFINITY, 0.0f64);
    for (k, m) in models.iter().enumerate() {
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .filter(|r| r.model == *m)
            .filter_map(|r| r.score.map(|s| (r.wall_s, (s / r.threshold).max(SCORE_FLOOR))))
            .filter(|(x, y)| x.is_finite() && *x > 0.0 && y.is_finite())
            .collect();
        for &(_, y) in &pts {
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
        if !pts.is_empty() {
            c = c.series_in(&legend_name(m), pts, Style::Points, k);
        }
    }
    if ymax > 0.0 {
        let (lo, hi) = (ymin.min(1.0) * 0.8, ymax.max(1.0) * 1.25);
        let xs: Vec<f64> = runs.iter().map(|r| r.wall_s).filter(|x| x.is_finite() && *x > 0.0).collect();
        let (xlo, xhi) = (xs.iter().copied().fold(5.0, f64::min) * 0.8, xs.iter().copied().fold(40.0, f64::max) * 1.25);
        c = c
            .series_in("within the spread: score ≤ its start's threshold", vec![(xlo, 1.0), (xhi, 1.0)], Style::Dashed, 7)
            .series_in("goals: 5 s (cheapest model), 40 s (Verlet, 6 d)", vec![(5.0, lo), (5.0, hi)], Style::Dashed, 8)
            .series_in("", vec![(40.0, lo), (40.0, hi)], Style::Dashed, 8);
        figure(
            page,
            out,
            "dem_whole_test.png",
            &c,
            &format!(
                "One point per model and start: the run's wall time and its score against the plain run from the same start, over that start's threshold (the smallest score of a change of start: 2.26–2.71 over the six starts). Below the horizontal line the chains match as closely as the nearest other start; left of the vertical lines the issue's time goals are met. Ratios below {SCORE_FLOOR} (plain runs from a start moved by a hair, which show how little the scene itself scatters) are drawn at {SCORE_FLOOR}; the table gives them."
            ),
        )?;
    }
    // Per model: on how many of the starts it ran from it stayed within the spread.
    let summary: Vec<Vec<String>> = models
        .iter()
        .map(|m| {
            let of: Vec<&WholeTestRun> = runs.iter().filter(|r| r.model == *m).collect();
            let within: Vec<String> = of.iter().filter(|r| r.within_spread).map(|r| r.seed.to_string()).collect();
            let outside: Vec<String> = of.iter().filter(|r| !r.within_spread).map(|r| r.seed.to_string()).collect();
            // The wall times of the runs that went the whole way (a stopped run's is short).
            let walls: Vec<f64> = of.iter().filter(|r| r.score.is_some()).map(|r| r.wall_s).filter(|w| w.is_finite()).collect();
            let (wlo, whi) = walls.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
            vec![
                esc(m),
                format!("{} of {}", within.len(), of.len()),
                if within.is_empty() { "—".into() } else { within.join(", ") },
                if outside.is_empty() { "—".into() } else { outside.join(", ") },
                if walls.is_empty() {
                    "—".into()
                } else if wlo == whi {
                    format!("{wlo:.1}")
                } else {
                    format!("{wlo:.1}–{whi:.1}")
                },
            ]
        })
        .collect();
    page.table(&["model", "within the spread", "starts within", "starts outside (or stopped)", "wall (s), whole runs"], &summary);
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![
                esc(&r.model),
                r.seed.to_string(),
                r.steps.to_string(),
                format!("{:.1}", r.wall_s),
                r.score.map_or("—".into(), |s| if s < SCORE_FLOOR { format!("{s:.1e}") } else { format!("{s:.2}") }),
                format!("{:.2}", r.threshold),
                if r.within_spread { "<span class=pass>yes</span>".into() } else { "<span class=fail>no</span>".into() },
                esc(&r.worst),
                esc(&format!("{}, {}", r.date, r.machine)),
            ]
        })
        .collect();
    page.table(
        &[
            "model",
            "start",
            "steps",
            "wall (s)",
            "score",
            "threshold",
            "within the spread",
            "largest deviation (or why it stopped)",
            "run on",
        ],
        &rows,
    );
    Ok(())
}
