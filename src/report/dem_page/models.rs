//! Model no more than the scene needs: each model's cost against its score, the table of the
//! runs, and the accuracy of the cutoffs and of the mutual solve.

use super::{Record, SCORE_FLOOR, score_chart};
use crate::dem::study::{ModelRun, Score, Study};
use crate::error::Result;
use crate::report::figure;
use crate::report::fillers::Filler;
use crate::report::html::{Page, esc};
use crate::report::plot::Style;
use std::path::Path;

pub(super) fn section(page: &mut Page, out: &Path, study: &Record<Study>) -> Result<()> {
    page.heading("Model no more than the scene needs");
    let Some(s) = study.or_say(
        page,
        &Filler::DemStudy.sentence(
            "reports/dem/study.json",
            "the overdamped integrator, cutoffs, all pairs and mutual dipoles scored against the seed-to-seed spread of velocity-Verlet runs, with their costs",
        ),
    ) else {
        return Ok(());
    };
    let runs = &s.models.runs;
    let threshold = s.models.threshold;
    let seeds: Vec<String> = s.params.seeds.iter().map(u64::to_string).collect();
    let seeds = format!("[{}]", seeds.join(","));
    page.para(&format!(
        "Each model runs the paper's scene from seed 1 for {} steps of the paper's dt ({:.3} ms; mutual-dipole runs {} steps: each step is an iterative solve); \
velocity Verlet at the paper's dt over seeds {} makes the spread σ of each compared metric (contacts per sphere, clusters, largest cluster, single spheres, P2, \
wall-to-wall fraction) at each sample time, floored at one sphere. Score: the largest |M − M<sub>ref</sub>|/σ over metrics and times, M<sub>ref</sub> the \
velocity-Verlet run from the same seed (for the demagnetised mutual model: the demagnetised fixed model). The other seeds scored the same way are the \
yardstick: <b>within the spread</b> means a score ≤ {threshold:.2}, the smallest score of a change of seed — the model moves the chains less than any other \
start does. Cost: dipole pair terms evaluated per simulated millisecond (load-independent; the wall times in the table are from a shared machine: {}).",
        s.params.model_steps,
        s.params.model_steps as f64 * s.paper_dt_s * 1e3,
        s.params.mutual_steps,
        seeds,
        esc(&crate::report::machine())
    ));
    let mut c = score_chart(
        "cost against accuracy of the model choices",
        "dipole pair evaluations per simulated ms (1)",
        "score max |M − M_ref|/σ (1)",
        520,
    );
    let (mut xmin, mut xmax) = (f64::INFINITY, 0.0f64);
    for (k, r) in runs.iter().enumerate() {
        let (x, y) = (r.pair_evaluations_per_ms, r.score.as_ref().map_or(f64::NAN, |z| z.max));
        if x.is_finite() && y.is_finite() {
            xmin = xmin.min(x);
            xmax = xmax.max(x);
            let stopped = if r.stopped.is_some() { " (stopped: unstable)" } else { "" };
            c = c.series_in(&format!("{}{stopped}", r.spec.label), vec![(x, y.max(SCORE_FLOOR))], Style::Points, k);
        }
    }
    if xmax > 0.0 && threshold.is_finite() {
        c = c.series_in(
            &format!("within the spread: score ≤ {threshold:.2}"),
            vec![(xmin, threshold), (xmax, threshold)],
            Style::Dashed,
            7,
        );
    }
    figure(
        page,
        out,
        "dem_models.png",
        &c,
        "Each model's cost and its distance from the velocity-Verlet run of the same seed, in seed-spread units; below the dashed line a model changes the chain metrics less than a change of seed does.",
    )?;
    let table: Vec<Vec<String>> = runs.iter().map(model_row).collect();
    page.table(
        &[
            "model",
            "dt (s)",
            "steps",
            "pair evaluations per ms",
            "wall per ms (s)",
            "score (max)",
            "score (rms)",
            "within the spread",
            "largest deviation",
            "mutual iterations/step",
            "stopped",
        ],
        &table,
    );
    accuracy_tables(page, s);
    Ok(())
}

/// A row of the model table: the run, its cost and its score.
fn model_row(r: &ModelRun) -> Vec<String> {
    let score = |f: fn(&Score) -> f64| r.score.as_ref().map_or("—".into(), |z| format!("{:.2}", f(z)));
    vec![
        esc(&r.spec.label),
        format!("{:.3e}", r.dt_s),
        r.steps_done.to_string(),
        format!("{:.3e}", r.pair_evaluations_per_ms),
        format!("{:.1}", r.wall_s_per_ms),
        score(|z| z.max),
        score(|z| z.rms),
        match r.within_spread {
            Some(true) => "<span class=pass>yes</span>".into(),
            Some(false) => "<span class=fail>no</span>".into(),
            None if r.spec.label.starts_with("verlet reference") => "(yardstick)".into(),
            None => "—".into(),
        },
        esc(r.score.as_ref().map_or("", |z| z.worst.as_str())),
        r.mutual_iterations_mean.map_or("".into(), |x| format!("{x:.1}")),
        esc(r.stopped.as_deref().unwrap_or("")),
    ]
}

/// The cutoffs' force errors and the mutual solve's checks on the start and final
/// configurations.
fn accuracy_tables(page: &mut Page, s: &Study) {
    let errs = &s.models.cutoff_errors;
    if !errs.is_empty() {
        page.para("Dipole-force error of a cutoff against all pairs (rms and max over spheres of |F<sub>cut</sub> − F<sub>all</sub>|, over the touching-pair force F_touch = (3μ0/4π)·2m²/(2R)⁴); LAMMPS measured 1.4 %, 0.6 % and 0.26 % rms at 4, 6 and 8 diameters on the start configuration:");
        let t: Vec<Vec<String>> = errs
            .iter()
            .map(|e| {
                vec![
                    esc(&e.configuration),
                    format!("{}", e.cutoff_diameters),
                    format!("{:.3} %", 100.0 * e.rms_over_f_touch),
                    format!("{:.3} %", 100.0 * e.max_over_f_touch),
                ]
            })
            .collect();
        page.table(&["configuration", "cutoff (diameters)", "rms / F_touch", "max / F_touch"], &t);
    }
    let mc = &s.models.mutual_checks;
    if !mc.is_empty() {
        page.para("The mutual solve (relaxed Jacobi, ω = 0.5, tolerance 1e-6) on the start and the final configuration of the reference run:");
        let t: Vec<Vec<String>> = mc
            .iter()
            .map(|m| {
                vec![
                    esc(&m.configuration),
                    if m.demagnetisation { "sphere".into() } else { "none".into() },
                    if m.converged { "yes".into() } else { "<b class=fail>no</b>".into() },
                    m.iterations.to_string(),
                    format!("{:.2e}", m.residual),
                    m.max_moment_ratio.map_or("—".into(), |x| format!("{x:.3}")),
                ]
            })
            .collect();
        page.table(
            &["configuration", "demagnetisation", "converged", "iterations", "last relative change", "max |m| / fixed m"],
            &t,
        );
    }
}
