//! The speed table of `mrbench bench dem` against LAMMPS, and the cost per step against N.

use super::{Record, read_json};
use crate::dem::bench::DemBench;
use crate::error::Result;
use crate::report::figure;
use crate::report::fillers::Filler;
use crate::report::html::{Page, esc};
use crate::report::plot::{Chart, Style};
use std::path::Path;

pub(super) fn section(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("Speed");
    let missing = Filler::BenchDem.sentence(
        "reports/bench/bench.json",
        "the cost per step on the paper's scene at cutoffs of 4, 6, 8 diameters and all pairs, beside LAMMPS on the same scene, and the cost against N",
    );
    // The scaling run has its own file: it is shown unless the bench has not run at all.
    if crate::report::bench_table(page, out, "dem", &missing) == crate::report::BenchTable::NoRows {
        return Ok(());
    }
    scaling_chart(page, out)
}

/// Cost per step against N at the paper's density (`dem_bench.json`), log–log, beside the
/// line of slope 1 through the smallest size.
fn scaling_chart(page: &mut Page, out: &Path) -> Result<()> {
    let file = out.join("bench/dem_bench.json");
    let missing = Filler::BenchDem.sentence("reports/bench/dem_bench.json", "the cost per step against the number of spheres");
    let bench: Record<DemBench> = read_json(&file, "a DEM bench record (dem::bench::DemBench)");
    let Some(b) = bench.or_say(page, &missing) else { return Ok(()) };
    if b.scaling.is_empty() {
        page.para(&missing);
        return Ok(());
    }
    let pts: Vec<(f64, f64)> = b.scaling.iter().map(|p| (p.particles as f64, p.seconds_per_step)).collect();
    let (n0, t0) = pts[0];
    let mut c = Chart::new(
        "Cost per Verlet step against the number of spheres (paper's density, 6-diameter cutoff)",
        "spheres N (1)",
        "wall time per step (s)",
    );
    c.log_x = true;
    c.log_y = true;
    c = c.series("mrbench", pts.clone(), Style::Points);
    c = c.series("∝ N through the smallest run", pts.iter().map(|&(n, _)| (n, t0 * n / n0)).collect(), Style::Line);
    figure(
        page,
        out,
        "dem_scaling.png",
        &c,
        &format!(
            "Wall time per step on {} threads, the box grown at the paper's number density; fitted exponent {:.3} (1 is linear). From {} spheres on the pair loops use full rows in cell order ({}). List rebuilds, every few hundred steps, are not in these short timings.",
            b.threads,
            b.scaling_exponent,
            crate::dem::neighbor::blocks::FULL_FROM,
            esc(&file.display().to_string())
        ),
    )
}
