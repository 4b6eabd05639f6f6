//! Validation cases of `mrbench valve`: the pipeline's field stage against GetDP, its slit
//! models against closed forms, and its reference model's own discretisation error.

use super::{Case, Ctx, Family, Rows, Source, fresh_record};
use crate::error::{Error, Result};
use crate::field::getdp::read_triangle_b;
use crate::field::scene::Scene;
use crate::flow::fluid::CarlsonJolly;
use crate::mesh::PointLocator;
use crate::reference::Tolerance;
use crate::valve::ladder::Model;
use crate::valve::{ValveConfig, ValveRun};

pub fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "valve/gap_centre_b_getdp",
            family: Family::Valve,
            description: "B at the channel centre from the valve pipeline's field stage at 1, 3 and 8 A against GetDP's B in the same element (records getdp/valve_mrf_*).",
            run: gap_centre_b,
        },
        Case {
            name: "valve/slit_closed_forms",
            family: Family::Valve,
            description: "The pipeline's slit Δp at the reference flow rates: constant τ0 against the Buckingham–Reiner closed form, the profiles against an independent quadrature of Q = (2w/μ)∫ s (G s − τ0(s))₊ ds.",
            run: slit_closed_forms,
        },
        Case {
            name: "valve/damper_measurements",
            family: Family::Valve,
            description: "The annular models against the Duchanoy et al. (2019) damper measurements: no model's error may exceed the recorded baseline (record data/duchanoy2019_damper_errors); skipped, saying so, without the third-party data folder (--data-dir).",
            run: damper_measurements,
        },
        Case {
            name: "valve/reference_resolution",
            family: Family::Valve,
            description: "The reference model (duct, τ0(x, y)) against the same on a mesh with twice the cells: its own error must sit well below the model-choice tolerance.",
            run: reference_resolution,
        },
    ]
}

const RECORDS: [&str; 3] = ["getdp/valve_mrf_1A", "getdp/valve_mrf_3A", "getdp/valve_mrf_8A"];

fn small_run(ctx: &Ctx, currents: Vec<f64>, flow_rates: Vec<f64>, duct_cells: usize) -> Result<ValveRun> {
    let scene = Scene::read(&ctx.root.join("reference/scenes/valve.toml"))?;
    let cfg = ValveConfig { currents: Some(currents), flow_rates, duct_cells, ..Default::default() };
    crate::valve::run(&scene, &CarlsonJolly::MRF_132DG, &cfg, &|_, _, _| {})
}

fn gap_centre_b(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let mut currents = Vec::new();
    let mut recs = Vec::new();
    for id in RECORDS {
        let rec = fresh_record(&ctx.root, id)?;
        currents.push(rec.value("current_A")?.0);
        recs.push(rec);
    }
    let run = small_run(ctx, currents, vec![1e-5], 4)?;
    let scene = Scene::read(&ctx.root.join("reference/scenes/valve.toml"))?;
    let tri = scene.mesh.triangles().map_err(Error::Usage)?;
    let loc = PointLocator::new(&scene.mesh, tri);
    let centre = run.channel.centre();
    let e = loc.locate(centre).ok_or_else(|| Error::input(&scene.path, "the channel centre is outside the mesh"))?.element;
    for (rec, r) in recs.iter().zip(&run.currents) {
        let dir = ctx.root.join("reference").join(&rec.id);
        let b = read_triangle_b(&dir.join("b.txt"), &scene.mesh)?;
        let getdp =
            b.iter().find(|(k, _)| *k == e).map(|(_, b)| b[0].hypot(b[1])).ok_or_else(|| {
                Error::input(dir.join("b.txt"), format!("no B for the triangle {e} holding the channel centre"))
            })?;
        rows.compare(
            &format!("|B| at the channel centre, {} A", r.current_a),
            "T",
            r.b_centre_t,
            getdp,
            &Tolerance {
                abs: None,
                rel: Some(1e-8),
                why: "the same discrete problem (mesh, one-point rule, ν(B²) tables); both Newton loops stop at 1e-10".into(),
            },
            Source::Record(rec.id.clone()),
        );
    }
    Ok(())
}

/// Q of a slit at pressure drop dp for the profile τ0(s), by composite Gauss–Legendre (5
/// points) on `n` equal pieces of the half gap, each piece split at the yield surface where
/// G s = τ0(s) changes sign inside it (found by bisection): an independent evaluation of the
/// integral the solver computes in closed form.
fn q_by_quadrature(slit: &crate::flow::slit::Slit, tau: &dyn Fn(f64) -> f64, dp: f64, n: usize) -> f64 {
    const X: [f64; 5] = [-0.906_179_845_938_664, -0.538_469_310_105_683, 0.0, 0.538_469_310_105_683, 0.906_179_845_938_664];
    const W: [f64; 5] =
        [0.236_926_885_056_189, 0.478_628_670_499_366, 0.568_888_888_888_889, 0.478_628_670_499_366, 0.236_926_885_056_189];
    let g = dp / slit.length;
    let half = 0.5 * slit.gap;
    let f = |s: f64| s * (g * s - tau(s)).max(0.0);
    let piece = |a: f64, b: f64| -> f64 {
        let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
        X.iter().zip(&W).map(|(x, w)| w * f(m + r * x)).sum::<f64>() * r
    };
    let mut total = 0.0;
    for k in 0..n {
        let (a, b) = (half * k as f64 / n as f64, half * (k + 1) as f64 / n as f64);
        let (fa, fb) = (g * a - tau(a), g * b - tau(b));
        if fa * fb < 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if (g * mid - tau(mid)) * fa > 0.0 { lo = mid } else { hi = mid }
            }
            total += piece(a, lo) + piece(lo, b);
        } else {
            total += piece(a, b);
        }
    }
    2.0 * slit.width / slit.viscosity * total
}

fn slit_closed_forms(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let run = small_run(ctx, vec![3.0], vec![2.5e-6, 1e-5, 2.5e-5], 4)?;
    let r = &run.currents[0];
    let mut worst_const: f64 = 0.0;
    let mut worst_profile: f64 = 0.0;
    for m in &r.models {
        let Some(reading) = m.kind.reading() else { continue };
        let input = &r.slit_inputs.iter().find(|(rd, _)| *rd == reading).expect("both readings").1;
        let profile = input.profile(m.kind)?;
        for (k, &q) in run.flow_rates_m3_s.iter().enumerate() {
            let dp = m.pressure_drop_pa[k];
            match m.kind {
                Model::SlitCentre(_) | Model::SlitMean(_) => {
                    // Buckingham–Reiner: Q = (w h³ G / 12μ)(1 − φ)²(2 + φ)/2, φ = 2τ0/(G h)
                    let s = &input.slit;
                    let tau = profile.at(0.0);
                    let g = dp / s.length;
                    let phi = 2.0 * tau / (g * s.gap);
                    let q_br = s.width * s.gap.powi(3) * g / (12.0 * s.viscosity) * (1.0 - phi).powi(2) * (2.0 + phi) / 2.0;
                    worst_const = worst_const.max((q_br - q).abs() / q);
                }
                _ => {
                    let qn = q_by_quadrature(&input.slit, &|s| profile.at(s), dp, 400);
                    worst_profile = worst_profile.max((qn - q).abs() / q);
                }
            }
        }
    }
    rows.compare(
        "max |Q_closed form(Δp) − Q| / Q, constant τ0 (a, b)",
        "1",
        worst_const,
        0.0,
        &Tolerance {
            abs: Some(1e-12),
            rel: None,
            why: "Δp is the root of the Buckingham cubic to round-off; the closed form loses a few ulps near onset (φ → 1), scaled by the 1/(1 − φ)² conditioning at the lowest Q".into(),
        },
        Source::Exact,
    );
    rows.compare(
        "max |Q_quadrature(Δp) − Q| / Q, profiles (c, d)",
        "1",
        worst_profile,
        0.0,
        &Tolerance {
            abs: Some(1e-9),
            rel: None,
            why: "5-point Gauss on 400 pieces split at the yield surface integrates the piecewise cubic integrand exactly but for the pieces holding the P1 profile's kinks (≤ 40 of them, each O(h⁴) of 1/400 of the gap)".into(),
        },
        Source::Exact,
    );
    Ok(())
}

fn reference_resolution(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    let cfg = ValveConfig::default();
    let run = small_run(ctx, vec![3.0], vec![2.5e-6, 2.5e-5], cfg.duct_cells)?;
    let rc = run
        .reference_check
        .as_ref()
        .ok_or_else(|| Error::invalid("valve.currents", "the valve run made no reference check: no current is > 0"))?;
    for (q, d) in rc.flow_rates_m3_s.iter().zip(&rc.relative_difference) {
        rows.compare(
            &format!("|Δp_f(h) − Δp_f(h/2)| / Δp at 3 A, Q = {q:e} m³/s"),
            "1",
            *d,
            0.0,
            &Tolerance {
                abs: Some(0.2 * cfg.tolerance),
                rel: None,
                why: "the model choice compares errors with a 5 % tolerance: the reference's own error must be at most a fifth of it".into(),
            },
            Source::Exact,
        );
    }
    Ok(())
}

fn damper_measurements(ctx: &Ctx, rows: &mut Rows) -> Result<()> {
    use crate::valve::damper::{DamperSet, errors};
    let id = "data/duchanoy2019_damper_errors";
    let data = ctx.data_dir.join(crate::valve::damper::DATA_FILE);
    if !data.exists() {
        rows.notes.push(format!(
            "{} is absent (the third-party data folder; --data-dir names it): the damper comparison is skipped",
            data.display()
        ));
        return Ok(());
    }
    let rec = fresh_record(&ctx.root, id)?;
    let set = DamperSet::read(&data)?;
    for e in errors(&set)? {
        for (what, v) in [("peak_rms_relative", e.peak_rms_relative), ("loop_rms_normalised", e.loop_rms_normalised)] {
            let key = format!("{}_{what}", e.model);
            let (base, tol) = rec.value(&key)?;
            rows.at_most(&key, "1", v, tol.bound(base) + base, &tol.why, Source::Record(id.into()));
        }
    }
    Ok(())
}
