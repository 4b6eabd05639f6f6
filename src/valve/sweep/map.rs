//! The design map's data as the outputs and the page read it: one point per design, current
//! and flow rate at (gap/width, Bingham number) with the model chosen there, the CSV tables,
//! and what the map finds, in words.

use super::merit::{AtCurrent, Solved, Target};
use super::{DesignResult, SweepRun};
use crate::limits::num;
use crate::valve::ladder::Model;

/// One operating point of one design on the map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPoint {
    pub design: usize,
    pub aspect_ratio: f64,
    pub bingham: f64,
    pub current_a: f64,
    pub flow_rate_m3_s: f64,
    /// The chosen model's id (`a-poles`, …, `f-duct-field`).
    pub choice: String,
    /// Whether the closest slit model's error is within the reference's own error of the
    /// tolerance ([`closest_slit_error`], [`Solved::reference_error`]): a verdict between slit
    /// and duct that a finer reference could turn.
    pub marginal: bool,
}

/// Whether a model id is a slit rung's, (a)–(d).
pub fn is_slit(id: &str) -> bool {
    Model::ladder().iter().any(|m| !m.is_duct() && m.id() == id)
}

/// Every operating point of every solved design.
pub fn points(run: &SweepRun) -> Vec<MapPoint> {
    let q = &run.spec.flow_rates_m3_s;
    run.designs
        .iter()
        .filter_map(|d| d.solved().map(|s| (d, s)))
        .flat_map(|(d, s)| {
            s.currents.iter().flat_map(move |c| {
                (0..q.len()).map(move |k| MapPoint {
                    design: d.index,
                    aspect_ratio: d.aspect_ratio,
                    bingham: c.bingham[k],
                    current_a: c.current_a,
                    flow_rate_m3_s: q[k],
                    choice: c.choice[k].clone(),
                    marginal: marginal(s, c, k, run.spec.tolerance),
                })
            })
        })
        .collect()
}

/// The smallest error of the slit rungs (a)–(d), both readings, at flow rate `k` of `c`.
pub fn closest_slit_error(c: &AtCurrent, k: usize) -> f64 {
    c.models.iter().filter(|m| is_slit(&m.model)).map(|m| m.relative_error[k]).fold(f64::INFINITY, f64::min)
}

/// Whether the slit-or-duct verdict at flow rate `k` of `c` lies within the reference's own
/// error of the tolerance `tol`.
pub fn marginal(s: &Solved, c: &AtCurrent, k: usize, tol: f64) -> bool {
    s.reference_error.is_some_and(|r| (closest_slit_error(c, k) - tol).abs() <= r)
}

/// (operating points where a slit rung suffices, points that need the duct).
pub fn slit_duct_counts(s: &Solved) -> (usize, usize) {
    let all = s.currents.iter().flat_map(|c| c.choice.iter());
    let slit = all.clone().filter(|id| is_slit(id)).count();
    (slit, all.count() - slit)
}

/// The closest slit model's error at each operating point, the largest over the design.
pub fn best_slit_worst_error(s: &Solved) -> f64 {
    s.currents.iter().flat_map(|c| (0..c.choice.len()).map(move |k| closest_slit_error(c, k))).fold(0.0, f64::max)
}

/// The range of the Bingham numbers above zero of the points where `pick` holds for the
/// chosen model, if any.
fn bingham_range(s: &Solved, pick: impl Fn(&str) -> bool) -> Option<(f64, f64)> {
    let bi: Vec<f64> = s
        .currents
        .iter()
        .flat_map(|c| c.choice.iter().zip(&c.bingham).filter(|(id, b)| pick(id) && **b > 0.0).map(|(_, &b)| b))
        .collect();
    let lo = bi.iter().copied().fold(f64::INFINITY, f64::min);
    (!bi.is_empty()).then(|| (lo, bi.iter().copied().fold(0.0, f64::max)))
}

/// A design's channel in words: `gap × width mm`.
fn section(d: &DesignResult) -> String {
    format!("{} × {} mm", num(d.gap_m * 1e3), num(d.width_m * 1e3))
}

/// What the map finds, in sentences: which designs a slit rung serves everywhere, which need the
/// duct everywhere, where the mixed ones change over, which slit rung serves most, and how far
/// the slit is off where it does not serve.
pub fn findings(run: &SweepRun) -> Vec<String> {
    let tol = 100.0 * run.spec.tolerance;
    let solved: Vec<(&DesignResult, &Solved)> = run.designs.iter().filter_map(|d| d.solved().map(|s| (d, s))).collect();
    let mut lines = Vec::new();
    let failed: Vec<String> = run.designs.iter().filter(|d| d.solved().is_none()).map(|d| d.index.to_string()).collect();
    if !failed.is_empty() {
        lines.push(format!("Designs that failed to solve (the table says why): {}.", failed.join(", ")));
    }
    let mut by_aspect = solved.clone();
    by_aspect.sort_by(|a, b| a.0.aspect_ratio.total_cmp(&b.0.aspect_ratio));
    let list = |pick: &dyn Fn(usize, usize) -> bool| -> Vec<String> {
        by_aspect
            .iter()
            .filter(|(_, s)| {
                let (slit, duct) = slit_duct_counts(s);
                pick(slit, duct)
            })
            .map(|(d, _)| format!("{:.3} ({})", d.aspect_ratio, section(d)))
            .collect()
    };
    let slit_all = list(&|_, duct| duct == 0);
    let duct_all = list(&|slit, _| slit == 0);
    lines.push(format!(
        "Within {tol:.0} % of the duct reference (f): a slit rung (a)–(d) serves every operating point at gap/width {}; the duct (e) or (f) is needed at every point at gap/width {}.",
        if slit_all.is_empty() { "of no design".into() } else { slit_all.join(", ") },
        if duct_all.is_empty() { "of no design".into() } else { duct_all.join(", ") }
    ));
    for (d, s) in by_aspect.iter().filter(|(_, s)| {
        let (slit, duct) = slit_duct_counts(s);
        slit > 0 && duct > 0
    }) {
        let (slit, duct) = slit_duct_counts(s);
        let off = s.currents.iter().filter(|c| c.tau0_mean_pa == 0.0).flat_map(|c| c.choice.iter()).any(|id| !is_slit(id));
        let range = |r: Option<(f64, f64)>| r.map_or("—".to_string(), |(lo, hi)| format!("{lo:.3} to {hi:.3}"));
        lines.push(format!(
            "Mixed at gap/width {:.3} ({}): the slit serves {slit} points (Bi {}), the duct is needed at {duct} (Bi {}{}).",
            d.aspect_ratio,
            section(d),
            range(bingham_range(s, is_slit)),
            range(bingham_range(s, |id| !is_slit(id))),
            if off { ", and with no field" } else { "" }
        ));
    }
    let mut counts: Vec<(String, usize)> = Vec::new();
    for id in solved.iter().flat_map(|(_, s)| s.currents.iter().flat_map(|c| c.choice.iter())).filter(|id| is_slit(id)) {
        match counts.iter_mut().find(|(m, _)| m == id) {
            Some(c) => c.1 += 1,
            None => counts.push((id.clone(), 1)),
        }
    }
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    if let Some((id, n)) = counts.first() {
        lines.push(format!("Where a slit serves, the rung chosen most is {id} ({n} points)."));
    }
    let worst: Vec<(f64, &DesignResult)> =
        solved.iter().filter(|(_, s)| slit_duct_counts(s).0 == 0).map(|(d, s)| (best_slit_worst_error(s), *d)).collect();
    if let Some((e, d)) = worst.iter().max_by(|a, b| a.0.total_cmp(&b.0)) {
        let least = worst.iter().map(|w| w.0).fold(f64::INFINITY, f64::min);
        lines.push(format!(
            "Where the duct is needed everywhere, the closest slit model misses by up to {:.0} % (at gap/width {:.3}, {}); the least of those designs' worst misses is {:.1} %.",
            100.0 * e,
            d.aspect_ratio,
            section(d),
            100.0 * least
        ));
    }
    let refs: Vec<f64> = solved.iter().filter_map(|(_, s)| s.reference_error).collect();
    if !refs.is_empty() {
        let points = points(run);
        let near: Vec<&MapPoint> = points.iter().filter(|p| p.marginal).collect();
        let mut designs: Vec<usize> = near.iter().map(|p| p.design).collect();
        designs.dedup();
        lines.push(format!(
            "The reference's own error (the duct on a mesh twice as fine, at one current) is {:.1e} to {:.1e}; at {} of {} points the closest slit model's error is within it of the {tol:.0} %, a verdict a finer reference could turn{}.",
            refs.iter().copied().fold(f64::INFINITY, f64::min),
            refs.iter().copied().fold(0.0, f64::max),
            near.len(),
            points.len(),
            if designs.is_empty() {
                String::new()
            } else {
                format!(" (designs {}; hollow on the map)", designs.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "))
            }
        ));
    }
    lines
}

/// A table's first columns: the design's index and its swept keys.
pub fn design_head(run: &SweepRun) -> Vec<String> {
    std::iter::once("design".to_string()).chain(run.spec.axes.iter().map(|a| a.key.clone())).collect()
}

/// `sweep_points.csv`: header and rows, one per design, current and flow rate.
pub fn point_table(run: &SweepRun) -> (Vec<String>, Vec<Vec<String>>) {
    let ladder: Vec<String> = Model::ladder().iter().map(|m| m.id()).collect();
    let mut head = design_head(run);
    head.extend(
        [
            "gap_m",
            "width_m",
            "aspect_ratio",
            "current_a",
            "b_centre_t",
            "tau0_mean_pa",
            "flow_rate_m3_s",
            "bingham",
            "choice",
            "closest_slit_error",
            "marginal",
        ]
        .map(String::from),
    );
    head.extend(ladder.iter().map(|m| format!("dp_{m}_pa")));
    head.extend(ladder.iter().map(|m| format!("error_{m}")));
    head.extend(ladder.iter().map(|m| format!("cost_{m}_s")));
    let mut rows = Vec::new();
    for d in &run.designs {
        let Some(s) = d.solved() else { continue };
        for c in &s.currents {
            for (k, q) in run.spec.flow_rates_m3_s.iter().enumerate() {
                let mut row = vec![d.index.to_string()];
                row.extend(d.values.iter().map(|v| format!("{v}")));
                row.extend([
                    format!("{:e}", d.gap_m),
                    format!("{:e}", d.width_m),
                    format!("{:.6e}", d.aspect_ratio),
                    format!("{}", c.current_a),
                    format!("{:.6e}", c.b_centre_t),
                    format!("{:.6e}", c.tau0_mean_pa),
                    format!("{q:e}"),
                    format!("{:.6e}", c.bingham[k]),
                    c.choice[k].clone(),
                    format!("{:.6e}", closest_slit_error(c, k)),
                    marginal(s, c, k, run.spec.tolerance).to_string(),
                ]);
                let model = |id: &String| c.models.iter().find(|m| &m.model == id);
                row.extend(ladder.iter().map(|id| model(id).map_or(String::new(), |m| format!("{:.9e}", m.pressure_drop_pa[k]))));
                row.extend(ladder.iter().map(|id| model(id).map_or(String::new(), |m| format!("{:.6e}", m.relative_error[k]))));
                row.extend(ladder.iter().map(|id| model(id).map_or(String::new(), |m| format!("{:.3e}", m.cost_s))));
                rows.push(row);
            }
        }
    }
    (head, rows)
}

/// `sweep_designs.csv`: header and rows, one per design, with its figures of merit.
pub fn design_table(run: &SweepRun) -> (Vec<String>, Vec<Vec<String>>) {
    let mut head = design_head(run);
    head.extend(
        [
            "gap_m",
            "width_m",
            "length_m",
            "aspect_ratio",
            "bingham_min",
            "bingham_max",
            "slit_points",
            "duct_points",
            "best_slit_worst_error",
            "rated_flow_rate_m3_s",
            "off_current_a",
            "dp_off_pa",
            "max_current_a",
            "dp_max_pa",
            "range",
            "target_dp_pa",
            "target_current_a",
            "target",
            "reference_error",
            "field_dofs",
            "duct_dofs",
            "seconds",
            "failed",
        ]
        .map(String::from),
    );
    let rows = run
        .designs
        .iter()
        .map(|d| {
            let mut row = vec![d.index.to_string()];
            row.extend(d.values.iter().map(|v| format!("{v}")));
            row.extend([format!("{:e}", d.gap_m), format!("{:e}", d.width_m), format!("{:e}", d.length_m)]);
            row.push(format!("{:.6e}", d.aspect_ratio));
            match &d.outcome {
                super::Outcome::Solved(s) => {
                    let (slit, duct) = slit_duct_counts(s);
                    let (lo, hi) = bingham_range(s, |_| true).unwrap_or((0.0, 0.0));
                    let m = &s.merit;
                    row.extend([
                        format!("{lo:.6e}"),
                        format!("{hi:.6e}"),
                        slit.to_string(),
                        duct.to_string(),
                        format!("{:.6e}", best_slit_worst_error(s)),
                        format!("{:e}", m.rated_flow_rate_m3_s),
                        format!("{}", m.off_current_a),
                        format!("{:.9e}", m.dp_off_pa),
                        format!("{}", m.max_current_a),
                        format!("{:.9e}", m.dp_max_pa),
                        format!("{:.6e}", m.range),
                        format!("{:e}", m.target_dp_pa),
                        match m.target {
                            Target::Reached(i) => format!("{i:.6e}"),
                            _ => String::new(),
                        },
                        m.target.describe(),
                        s.reference_error.map_or(String::new(), |e| format!("{e:.3e}")),
                        s.field_dofs.to_string(),
                        s.duct_dofs.to_string(),
                        format!("{:.3}", d.seconds),
                        String::new(),
                    ]);
                }
                super::Outcome::Failed(why) => {
                    row.extend(std::iter::repeat_n(String::new(), 17));
                    row.push(format!("{:.3}", d.seconds));
                    row.push(why.clone());
                }
            }
            row
        })
        .collect();
    (head, rows)
}
