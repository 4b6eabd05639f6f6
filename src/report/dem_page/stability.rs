//! The largest stable time step found by runs against k_n, ξ and the chain length, beside the
//! linear estimates, and the table of every bisection.

use super::Record;
use crate::dem::study::{StabilityRow, Study};
use crate::error::Result;
use crate::report::figure;
use crate::report::fillers::Filler;
use crate::report::html::{Page, esc};
use crate::report::plot::{Chart, Legend, Style};
use std::path::Path;

/// A quantity of a stability row, for an axis.
type RowValue = fn(&StabilityRow) -> f64;

/// The points (x, y) of `rows`.
fn points(rows: &[&StabilityRow], x: RowValue, y: RowValue) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (x(r), y(r))).collect()
}

pub(super) fn section(page: &mut Page, out: &Path, study: &Record<Study>) -> Result<()> {
    page.heading("Stability: the largest stable time step");
    let Some(s) = study.or_say(
        page,
        &Filler::DemStudy.sentence(
            "reports/dem/study.json",
            "the largest stable dt found by runs, per integrator, against k_n, ξ and the chain length",
        ),
    ) else {
        return Ok(());
    };
    let rows = &s.stability;
    let paper_dt = s.paper_dt_s;
    page.para(&format!(
        "Found by runs: bisection on dt with runs of {} steps, stable meaning the guard does not trip (NaN, overlap > {:?} R, speed > {:.2} m/s = {:?}·F_touch/(6πμR), chatter: a contact force flipping sign on {} consecutive steps, by more than {}·F_touch on one side of each flip), \
on straight chains of touching spheres along the field kicked by seeded velocities of the drift speed F_touch/(6πμR) = {:.3} m/s. \
Estimates (dashed): the linear analysis of the chain's highest mode in <code>dem::integrate::ModeLimits</code> — velocity Verlet stable for \
h &lt; 4/(λ + √(λ² + 4ω²)), overdamped for h &lt; 2γ/(μk<sub>n</sub>).",
        s.params.probe_steps,
        s.guard_max_overlap_r,
        s.guard_speed_bound_m_s,
        s.params.speed_bound,
        s.guard_chatter_steps,
        s.guard_chatter_band,
        s.material.v_ref
    ));
    let sel = |sweep: &str, integ: &str| -> Vec<&StabilityRow> {
        rows.iter().filter(|r| r.sweep == sweep && r.integrator == integ).collect()
    };
    let (kn, xi, spheres): (RowValue, RowValue, RowValue) = (|r| r.kn_n_per_m, |r| r.xi, |r| r.spheres as f64);
    let (stable, estimate): (RowValue, RowValue) = (|r| r.largest_stable_s, |r| r.estimate_stable_s);
    // against k_n, one series per ξ
    let mut xis: Vec<f64> = sel("kn_xi", "verlet").iter().map(|r| r.xi).collect();
    xis.sort_by(f64::total_cmp);
    xis.dedup();
    let mut kns: Vec<f64> = sel("kn_xi", "verlet").iter().map(|r| r.kn_n_per_m).collect();
    kns.sort_by(f64::total_cmp);
    kns.dedup();
    let chain = sel("kn_xi", "verlet").first().map(|r| r.spheres.to_string()).unwrap_or_default();
    let mut c = Chart::new(
        &format!("largest stable dt against k_n (chain of {chain} between walls)"),
        "contact stiffness k_n (N/m)",
        "largest stable dt (s)",
    );
    c.log_x = true;
    c.log_y = true;
    c.legend = Legend::Right;
    c.size = (1000, 520);
    for (k, &x) in xis.iter().enumerate() {
        let rs: Vec<&StabilityRow> = sel("kn_xi", "verlet").into_iter().filter(|r| r.xi == x).collect();
        c = c.series_in(&format!("verlet, ξ = {x}: runs"), points(&rs, kn, stable), Style::LinePoints, k);
        c = c.series_in(&format!("verlet, ξ = {x}: estimate"), points(&rs, kn, estimate), Style::Dashed, k);
    }
    let od: Vec<&StabilityRow> =
        sel("kn_xi", "overdamped").into_iter().filter(|r| r.xi == xis.first().copied().unwrap_or(0.3)).collect();
    let ko = xis.len();
    c = c.series_in("overdamped: runs", points(&od, kn, stable), Style::LinePoints, ko);
    c = c.series_in("overdamped: estimate 2γ/(μk_n)", points(&od, kn, estimate), Style::Dashed, ko);
    if let (Some(a), Some(b)) = (kns.first(), kns.last()) {
        c = c.series_in("the paper's dt", vec![(*a, paper_dt), (*b, paper_dt)], Style::Line, 7);
    }
    figure(
        page,
        out,
        "dem_stability_kn.png",
        &c,
        "Largest stable dt of velocity Verlet (per ξ) and of the overdamped integrator (independent of ξ: it has no dashpot) against k_n, found by runs (solid) beside the linear estimates (dashed).",
    )?;

    // against ξ at the paper's k_n
    let kn0 = s.params.kns.get(kns.iter().position(|&k| k == 200.0).unwrap_or(0)).copied().unwrap_or(200.0);
    let at = |integ: &str| -> Vec<&StabilityRow> { sel("kn_xi", integ).into_iter().filter(|r| r.kn_n_per_m == kn0).collect() };
    let mut c = Chart::new(&format!("largest stable dt against ξ (k_n = {kn0} N/m)"), "damping ratio ξ (1)", "dt (s)");
    c.legend = Legend::Right;
    c.size = (1000, 460);
    let v = at("verlet");
    c = c.series_in("verlet: runs", points(&v, xi, stable), Style::LinePoints, 0);
    c = c.series_in("verlet: stability estimate", points(&v, xi, estimate), Style::Dashed, 0);
    c = c.series_in("verlet: chatter onset (negative root)", points(&v, xi, |r| r.estimate_chatter_s), Style::Dashed, 3);
    c = c.series_in("old estimate √(m/k_n)", points(&v, xi, |r| r.old_estimate_s), Style::Dashed, 5);
    let o = at("overdamped");
    c = c.series_in("overdamped: runs", points(&o, xi, stable), Style::LinePoints, 1);
    c = c.series_in("overdamped: estimate", points(&o, xi, estimate), Style::Dashed, 1);
    c = c.series_in("the paper's dt", vec![(0.0, paper_dt), (1.0, paper_dt)], Style::Line, 7);
    figure(
        page,
        out,
        "dem_stability_xi.png",
        &c,
        "Damping lowers velocity Verlet's limit (the dashpot is explicit); the chatter onset is where a root of the step turns negative: contact forces then alternate step to step until the mode decays, or, above the stability line, grow until the no-tension clip saturates them into bounded chatter.",
    )?;

    // against chain length
    let mut c = Chart::new("largest stable dt against chain length (paper's k_n, ξ)", "spheres in the chain (1)", "dt (s)");
    c.legend = Legend::Right;
    c.size = (1000, 460);
    for (k, (integ, walls)) in
        [("verlet", false), ("verlet", true), ("overdamped", false), ("overdamped", true)].into_iter().enumerate()
    {
        let rs: Vec<&StabilityRow> = sel("chain_length", integ).into_iter().filter(|r| r.walls == walls).collect();
        let w = if walls { "between walls" } else { "free" };
        c = c.series_in(&format!("{integ}, {w}: runs"), points(&rs, spheres, stable), Style::LinePoints, k);
        c = c.series_in(&format!("{integ}, {w}: estimate"), points(&rs, spheres, estimate), Style::Dashed, k);
    }
    c.log_x = true;
    figure(
        page,
        out,
        "dem_stability_chain.png",
        &c,
        "The highest mode of a chain of n rises from μ = 2 (a pair) to 4 (long chains), so the limit falls with n towards the long-chain value. A free pair's limit by runs lies far above its estimate: the unstable contact throws the spheres apart and drag takes the energy while they are apart, so only the speed bound stops it.",
    )?;

    let cell = |v: f64| format!("{v:.3e}");
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                esc(&r.sweep),
                esc(&r.integrator),
                r.spheres.to_string(),
                if r.walls { "walls".into() } else { "free".into() },
                format!("{}", r.kn_n_per_m),
                format!("{}", r.xi),
                cell(r.largest_stable_s),
                r.smallest_unstable_s.map_or("—".into(), cell),
                esc(r.trip.map_or("", |t| t.name())),
                cell(r.estimate_stable_s),
                cell(r.estimate_chatter_s),
                cell(r.old_estimate_s),
            ]
        })
        .collect();
    page.table(
        &[
            "sweep",
            "integrator",
            "spheres",
            "ends",
            "k_n (N/m)",
            "ξ",
            "stable dt (s)",
            "unstable dt (s)",
            "trip",
            "estimate (s)",
            "chatter/alternation onset (s)",
            "old estimate (s)",
        ],
        &table,
    );
    Ok(())
}
