//! The valve run in words: which model is adequate at the tolerance and what it costs, how far
//! the paper's model and the best slit model are from the reference, the current for the
//! target flux density, and, with measurements, each model's error against them and the
//! calibration with its warnings. The terminal ends with these lines and the page opens with
//! them; `--format json` carries them as `conclusion`.

use super::fit::{Calibration, DataErrors, FitParam};
use super::{ModelResult, ValveRun};

/// The reference model of the ladder (the duct with τ0 from the field across the section).
const REFERENCE: &str = "f-duct-field";

/// The paper's reading: the slit with the quadratic τ0 fitted at the poles.
const PAPER: &str = "c-poles";

/// A fitted viscosity or yield-stress scale further than this factor from what was given
/// (the datasheet's 0.112 Pa·s, ± 0.02; the maker's τ0(B)) is flagged: a batch or a
/// temperature change of the fluid moves them by tens of percent, not by a factor of 3, so a
/// fit that goes further is absorbing a model error, not measuring the fluid.
const FIT_FACTOR: f64 = 3.0;

/// Largest and mean relative error of one model over every current and flow rate where the
/// reference is non-zero.
fn spread(run: &ValveRun, model: &str) -> Option<(f64, f64)> {
    let errs: Vec<f64> = run
        .currents
        .iter()
        .filter_map(|r| r.models.iter().find(|m| m.model == model))
        .flat_map(|m| m.relative_error.iter().copied())
        .filter(|e| e.is_finite())
        .collect();
    (!errs.is_empty()).then(|| (errs.iter().copied().fold(0.0, f64::max), errs.iter().sum::<f64>() / errs.len() as f64))
}

/// The slit model with the smallest largest error against the reference over the run: what
/// `--fit-model best-slit` (the default) calibrates.
pub fn best_slit(run: &ValveRun) -> Option<String> {
    let ids: Vec<String> = run
        .currents
        .first()
        .map_or(Vec::new(), |r| r.models.iter().filter(|m| m.kind.reading().is_some()).map(|m| m.model.clone()).collect());
    ids.into_iter().filter_map(|m| spread(run, &m).map(|s| (m, s.0))).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(m, _)| m)
}

fn models_named<'a>(run: &'a ValveRun, model: &str) -> impl Iterator<Item = &'a ModelResult> {
    run.currents.iter().filter_map(move |r| r.models.iter().find(|m| m.model == model))
}

fn pct(x: f64) -> String {
    if x < 0.01 { format!("{:.2} %", 100.0 * x) } else { format!("{:.0} %", 100.0 * x) }
}

/// The run's conclusion, one sentence per line; a fitted viscosity is set against the one
/// the run used (`--viscosity`, the datasheet's by default).
pub fn conclusion(run: &ValveRun, data: &[DataErrors], cal: Option<&Calibration>) -> Vec<String> {
    let mut lines = Vec::new();
    let points = run.currents.len() * run.flow_rates_m3_s.len();
    // Which models the ladder chose, with how many operating points and their cost.
    let mut chosen: Vec<(String, usize)> = Vec::new();
    for c in run.currents.iter().flat_map(|r| r.choice.iter()) {
        match chosen.iter_mut().find(|(m, _)| m == c) {
            Some((_, n)) => *n += 1,
            None => chosen.push((c.clone(), 1)),
        }
    }
    let cost = |model: &str| {
        let costs: Vec<f64> = models_named(run, model).map(|m| m.cost_s).collect();
        costs.iter().sum::<f64>() / costs.len().max(1) as f64
    };
    let label = |model: &str| models_named(run, model).next().map_or(model.to_string(), |m| m.label.clone());
    let uses: Vec<String> = chosen
        .iter()
        .map(|(m, n)| {
            let at =
                if *n == points { format!("at all {points} operating points") } else { format!("at {n} of {points} points") };
            format!("{} {at}, {:.2e} s per point", label(m), cost(m))
        })
        .collect();
    lines.push(format!("Adequate within {} of the reference, {}: {}.", pct(run.tolerance), label(REFERENCE), uses.join("; ")));
    if let Some((max, mean)) = spread(run, PAPER) {
        lines.push(format!(
            "The paper's model, {}, is {} off the reference on average and up to {}{}.",
            label(PAPER),
            pct(mean),
            pct(max),
            if max > run.tolerance { ": not adequate for this valve" } else { "" }
        ));
    }
    if let Some(best) = best_slit(run)
        && let Some((max, mean)) = spread(run, &best)
    {
        lines.push(format!(
            "The best slit model, {}, is {} off on average and up to {} ({:.2e} s per point).",
            label(&best),
            pct(mean),
            pct(max),
            cost(&best)
        ));
    }
    if let Some(target) = run.target_current_a
        && let Some(r) = run.currents.iter().find(|r| r.current_a == target)
    {
        lines.push(format!(
            "{target:.3} A gives {:.3} T at the channel centre, where the channel's B/(μ0 H) is {:.2}.",
            r.b_centre_t, run.channel_mu_r_at_target
        ));
    }
    for d in data {
        let mut by_error: Vec<_> = d.models.iter().filter(|m| m.rms_relative.is_finite()).collect();
        by_error.sort_by(|a, b| a.rms_relative.total_cmp(&b.rms_relative));
        if let Some(best) = by_error.first() {
            let paper = d.models.iter().find(|m| m.model == PAPER);
            lines.push(format!(
                "Against {} ({} points): best {} at {} rms (max {}){}.",
                d.path,
                d.points,
                best.model,
                pct(best.rms_relative),
                pct(best.max_relative),
                paper.map_or(String::new(), |p| format!("; the paper's {PAPER} at {} rms", pct(p.rms_relative)))
            ));
        }
    }
    if let Some(c) = cal {
        let fitted: Vec<String> = c
            .fitted
            .iter()
            .map(|f| format!("{} = {:.4} ± {:.2} {}", f.parameter.label(), f.value, f.standard_error, f.unit))
            .collect();
        lines.push(format!(
            "Calibrated {} on {} points: {}; rms error {} → {} on them, {} → {} on the {} held-out points.",
            c.model,
            c.fit_points,
            fitted.join(", "),
            pct(c.fit_rms_before),
            pct(c.fit_rms_after),
            pct(c.test_rms_before),
            pct(c.test_rms_after),
            c.test_points
        ));
        for f in &c.fitted {
            let given = match f.parameter {
                FitParam::Viscosity => run.viscosity_pa_s,
                FitParam::YieldScale => 1.0,
            };
            let ratio = f.value / given;
            if !(ratio.is_finite() && (1.0 / FIT_FACTOR..=FIT_FACTOR).contains(&ratio)) {
                lines.push(format!(
                    "Warning: the fitted {} is {ratio:.2}× the value given ({given}): beyond a factor {FIT_FACTOR} a fit absorbs a model error rather than measuring the fluid.",
                    f.parameter.label()
                ));
            }
        }
        if let Some((max, _)) = spread(run, &c.model)
            && max > run.tolerance
        {
            let instead = match best_slit(run).filter(|b| spread(run, b).is_some_and(|(m, _)| m <= run.tolerance)) {
                Some(b) => format!("calibrate {b} instead (--fit-model {b}), which is within it"),
                None => "no slit model is within it for this valve, so the fitted values describe the slit model's error as much as the fluid".into(),
            };
            lines.push(format!(
                "Warning: the calibrated model {} misses the reference by up to {} on the ladder, beyond the {} tolerance: {instead}.",
                c.model,
                pct(max),
                pct(run.tolerance)
            ));
        }
    }
    lines
}
