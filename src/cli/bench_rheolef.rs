//! The flow bench beside Rheolef: the valve channel's 3 × 1 duct at Bi = τ0/(G H) = 0.2, each
//! code at its cheapest setting that puts Q* within [`EQUAL`] of the converged reference, timed
//! in one run. mrbench: P2 on h = H/8, ALG2 to its default 1e-6. Rheolef: P2 on the coarsest
//! mesh of its P2 record (`reference/rheolef/duct_1x3_bi02_p2`) whose Q* is within [`EQUAL`]
//! (its yield projection at the vertices overestimates Q* on coarser ones), r = [`EQUAL_R`],
//! and the loosest stop of [`STOPS`] on max|Δσ| that reaches the accuracy. The build of the
//! driver is not timed; each run is (start, reading the mesh, assembly, iterations).

use super::BenchArgs;
use super::Common;
use super::output::{median, note};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, Viscous};
use crate::flow::rheolef::{self, PACKAGES, Rheolef, Settings, write_geo};
use crate::mesh::Mesh;
use crate::reference::rheolef_recipes::{GAP, P2_LADDER, WIDTH};
use crate::report::bench_rows::BenchRow;
use std::time::Instant;

/// The accuracy both codes are held to: |Q* − Q*_ref| / Q*_ref.
pub const EQUAL: f64 = 1e-3;

/// Rheolef's augmentation at equal accuracy: of 3, 10, 30 and 100 (the example's) on h = H/48,
/// r = 3 reaches Q* within 1e-3 first (about 50, 100, over 150 and over 750 iterations).
pub const EQUAL_R: f64 = 3.0;

/// The stops on max|Δσ| tried, loosest first.
pub const STOPS: [f64; 5] = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4];

/// mrbench's cheapest setting within [`EQUAL`]: P2, h = H/8.
const OURS_CELLS: usize = 8;

const TASK: &str = "duct Bingham, τ0/(G H) = 0.2, equal accuracy: Q* within 1e-3 of the converged reference";

/// The row: `refined` is the bench's converged Q (P2, h = H/48, ALG2 to 1e-7) at `gradient`
/// (Pa/m) with viscosity `mu` and yield stress `tau`.
pub fn row(c: &Common, a: &BenchArgs, refined: f64, gradient: f64, mu: f64, tau: f64) -> Result<BenchRow> {
    let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * OURS_CELLS, OURS_CELLS);
    let (mut q, mut dofs) = (0.0, 0);
    let mut times = Vec::new();
    for _ in 0..a.repeat {
        let t = Instant::now();
        let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: mu }, |_, _| tau)
            .map_err(|e| Error::solver("flow bench, Rheolef row", e))?;
        let s = d.solve_alg2(gradient, &Alg2Params::default(), None).map_err(|e| Error::solver("flow bench, Rheolef row", e))?;
        times.push(t.elapsed().as_secs_f64());
        (q, dofs) = (s.flow_rate, d.dofs());
    }
    let ours = median(times);
    let mut row = BenchRow {
        family: String::new(),
        task: TASK.into(),
        input: format!("3 × 1 mm, mrbench P2 h = H/{OURS_CELLS}"),
        size: dofs,
        mrbench_s: ours,
        mrbench_error: Some((q - refined).abs() / refined),
        external: None,
        external_s: None,
        external_error: None,
        speedup: None,
    };
    if !rheolef::installed() {
        note(c, &format!("Rheolef is not installed (apt-get install -y {PACKAGES}): the equal-accuracy row times mrbench alone"));
        row.external = Some(format!("Rheolef: not installed (apt-get install -y {PACKAGES})"));
        return Ok(row);
    }
    let star = refined * mu / (gradient * GAP.powi(4));
    let cells = coarsest_within(c, star)?;
    let r = Rheolef::build()?;
    if r.compile_s > 0.0 {
        note(c, &format!("built Rheolef's Mosolov driver in {:.1} s (not timed)", r.compile_s));
    }
    let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let geo = write_geo(&Mesh::structured_rectangle(WIDTH, GAP, 3 * cells, cells), GAP, dir.path(), "the bench's rectangle")?;
    let bingham = tau / (gradient * GAP);
    let mut found = None;
    for stop in STOPS {
        let s = Settings { order: Order::P2, bingham, r: EQUAL_R, tolerance: stop, max_iterations: 100_000 };
        let run = r.run(&geo, &s)?;
        let err = (run.flow_rate_star - star).abs() / star;
        note(
            c,
            &format!(
                "Rheolef P2 h = H/{cells}, r = {EQUAL_R}, stop {stop:e}: {} iterations, {:.2} s, error {err:.2e}",
                run.iterations, run.wall_s
            ),
        );
        found = Some((s, run.wall_s, err));
        if err <= EQUAL {
            break;
        }
    }
    let Some((s, first, err)) = found else { return Ok(row) };
    // the chosen setting again, for a median as mrbench's (at most 3 runs: ~10 s each)
    let mut times = vec![first];
    for _ in 1..a.repeat.clamp(1, 3) {
        times.push(r.run(&geo, &s)?.wall_s);
    }
    let theirs = median(times);
    row.input = format!("3 × 1 mm, mrbench P2 h = H/{OURS_CELLS}; Rheolef P2 h = H/{cells}, stop {:e}", s.tolerance);
    row.external =
        Some(format!("Rheolef {} Mosolov augmented Lagrangian (P2, r = {EQUAL_R}, loosest stop within 1e-3)", r.version));
    row.external_s = Some(theirs);
    row.external_error = Some(err);
    row.speedup = Some(theirs / ours);
    Ok(row)
}

/// The coarsest mesh of Rheolef's P2 record whose Q* is within [`EQUAL`] of `star`; the
/// finest when none is (the row then shows the error).
fn coarsest_within(c: &Common, star: f64) -> Result<usize> {
    let rec = crate::check::fresh_record(&c.root, "rheolef/duct_1x3_bi02_p2")?;
    for n in P2_LADDER {
        let (q, _) = rec.value(&format!("flow_rate_star_h{n}"))?;
        if (q - star).abs() <= EQUAL * star {
            return Ok(n);
        }
    }
    Ok(P2_LADDER[P2_LADDER.len() - 1])
}
