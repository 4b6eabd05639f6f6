//! `mrbench bench`: wall times of mrbench beside the external code (or the comparator
//! method) on the same input, as ratios. One family at a time or all that are built.

use super::output::{Table, emit};
use super::output::{median, note, out_dir, progress, time_it};
use super::{BenchArgs, Common, FamilyArg};
use crate::error::{Error, Result};
use crate::fem::Order;
use crate::flow::duct::{Alg2Params, Duct, DuctError, IpmParams, PicardParams, Viscous, solve_regularised};
use crate::flow::rheology::BiViscous;
use crate::flow::slit::{Slit, YieldProfile};
use crate::io::write_atomic;
use crate::mesh::{Mesh, ReadOptions, read_msh, write_msh22};
use crate::reference;
use crate::report::bench_rows::{self, BenchRow};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

pub fn run(c: &Common, a: BenchArgs) -> Result<ExitCode> {
    let out = out_dir(c, "bench");
    // one manifest per family run (`bench.json` is shared: each run rewrites it with its rows)
    let command = match &a.family {
        Some(f) => format!("bench {}", format!("{f:?}").to_lowercase()),
        None => "bench".to_string(),
    };
    let folder = crate::run_folder::RunFolder::begin(&out, &command)?;
    let mut rows = Vec::new();
    fn tagged(family: &str, rows: Vec<BenchRow>) -> Vec<BenchRow> {
        rows.into_iter().map(|r| BenchRow { family: family.to_string(), ..r }).collect()
    }
    let all = a.family.is_none();
    if all || a.family == Some(FamilyArg::Mesh) {
        rows.extend(tagged("mesh", mesh_rows(c, &a, &out)?));
    }
    if all || a.family == Some(FamilyArg::Flow) {
        rows.extend(tagged("flow", flow_rows(c, &a)?));
    }
    if all || a.family == Some(FamilyArg::Field) {
        rows.extend(tagged("field", field_rows(c, &a, &out)?));
    }
    if all || a.family == Some(FamilyArg::Valve) {
        rows.extend(tagged("valve", valve_rows(c)?));
    }
    if all || a.family == Some(FamilyArg::Dem) {
        rows.extend(tagged("dem", dem_rows(c, &a, &out)?));
    }
    let sci = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or_else(|| "—".into());
    let mut t =
        Table::new(&["task", "input", "size", "mrbench (s)", "error", "external", "external (s)", "external error", "ratio"]);
    for r in &rows {
        t.row(vec![
            r.task.clone(),
            r.input.clone(),
            r.size.to_string(),
            format!("{:.4e}", r.mrbench_s),
            sci(r.mrbench_error, &|v| format!("{v:.2e}")),
            r.external.clone().unwrap_or_else(|| "—".into()),
            sci(r.external_s, &|v| format!("{v:.4e}")),
            sci(r.external_error, &|v| format!("{v:.2e}")),
            sci(r.speedup, &|v| format!("{v:.1}×")),
        ]);
    }
    // One family's run replaces that family's rows in bench.json and keeps the others (the
    // report pages read each family's rows from the one file).
    let mut kept: Vec<BenchRow> = Vec::new();
    if !all && let Some(old) = bench_rows::read(&out.join("bench.json"))? {
        kept.extend(old.into_iter().filter(|r| rows.iter().all(|n| n.family != r.family())));
    }
    kept.extend(rows.iter().cloned());
    let json = serde_json::to_string_pretty(&kept).map_err(|e| Error::encode("bench JSON", e))?;
    write_atomic(&out.join("bench.json"), json.as_bytes())?;
    folder.finish()?;
    emit(c.format, &rows, &t)?;
    if let Some(readme) = &a.readme {
        let speed: Vec<super::readme::SpeedRow> = kept
            .iter()
            .filter_map(|r| {
                Some(super::readme::SpeedRow {
                    family: r.family(),
                    input: &r.input,
                    size: r.size,
                    mrbench_s: r.mrbench_s,
                    external: r.external.as_deref()?,
                    external_s: r.external_s?,
                    ratio: r.speedup?,
                })
            })
            .collect();
        super::readme::write_family_block(readme, "bench", &super::readme::bench_table(&speed))?;
        note(c, &format!("rewrote the speed table of {}", readme.display()));
    }
    note(
        c,
        &format!(
            "medians of {} runs; the ratio is external time / mrbench time; wrote {}",
            a.repeat,
            out.join("bench.json").display()
        ),
    );
    Ok(ExitCode::SUCCESS)
}

/// The mesh reader on the committed gmsh meshes and a generated large mesh, against gmsh
/// loading and re-saving the same file.
fn mesh_rows(c: &Common, a: &BenchArgs, out: &std::path::Path) -> Result<Vec<BenchRow>> {
    let side = ((a.nodes as f64).sqrt().round() as usize).max(2) - 1;
    let big = out.join(format!("generated_{}k.msh", (side + 1) * (side + 1) / 1000));
    write_msh22(&big, &Mesh::structured_rectangle(1.0, 1.0, side, side), &[])?;
    let mut inputs: Vec<PathBuf> = ["valve.msh", "valve_bin.msh", "valve_41.msh", "valve_41_bin.msh"]
        .iter()
        .map(|f| c.root.join("gmsh").join(f))
        .filter(|p| p.exists())
        .collect();
    inputs.push(big.clone());
    let gmsh = reference::installed("gmsh");
    if !gmsh {
        note(c, "gmsh is not installed (apt-get install -y gmsh): timing mrbench's reader alone");
    }
    let pb = progress(c, inputs.len() as u64, "bench mesh");
    let mut rows = Vec::new();
    for input in &inputs {
        let mut nodes = 0;
        let ours = time_it(a.repeat, || {
            nodes = read_msh(input, ReadOptions::default())?.nodes.len();
            Ok(())
        })?;
        let ext = if gmsh {
            let tmp = tempfile::Builder::new().suffix(".msh").tempfile().map_err(|e| Error::io(std::env::temp_dir(), e))?;
            Some(time_it(a.repeat, || {
                let s = std::process::Command::new("gmsh")
                    .arg(input)
                    .args(["-0", "-format", "msh22", "-o"])
                    .arg(tmp.path())
                    .output()
                    .map_err(|e| Error::External(format!("gmsh: {e}")))?;
                if !s.status.success() {
                    return Err(Error::External(format!("gmsh failed on {}", input.display())));
                }
                Ok(())
            })?)
        } else {
            None
        };
        rows.push(BenchRow {
            family: String::new(),
            task: "read mesh".into(),
            input: input.display().to_string(),
            size: nodes,
            mrbench_s: ours,
            mrbench_error: None,
            external: gmsh.then(|| "gmsh -0 (load and re-save MSH 2.2)".into()),
            external_s: ext,
            external_error: None,
            speedup: ext.map(|e| e / ours),
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    let _ = std::fs::remove_file(&big);
    Ok(rows)
}

// The valve channel of the paper and MRF-132DG at B ≈ 0.4 T (the report's flow page).
const GAP: f64 = 1e-3;
const WIDTH: f64 = 3e-3;
const LENGTH: f64 = 20e-3;
const MU: f64 = 0.112;
const TAU: f64 = 19.1e3;

pub(super) fn duct_err(e: DuctError) -> Error {
    Error::solver("flow bench", e)
}

/// Flow: the 200-point slit Δp(Q) curve per profile kind (accuracy: the worst round trip
/// |Q(Δp(Q)) − Q|/Q), and the duct at yield number 0.2 by ALG2 against the regularised
/// (bi-viscous, μ_r/μ = 1000) Picard solver that CFD codes use, on the same mesh, both
/// measured against a refined ALG2 solution (P2, h = H/48, tolerance 1e-7): there the
/// comparator is the other method. Last, the duct beside Rheolef, the external code that
/// solves this problem, at equal accuracy (`bench_rheolef`).
fn flow_rows(c: &Common, a: &BenchArgs) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    let slit = Slit { gap: GAP, width: WIDTH, length: LENGTH, viscosity: MU };
    let table: Vec<(f64, f64)> =
        (0..=20).map(|k| (0.5 * GAP * k as f64 / 20.0, TAU * (0.8 + 0.2 * (k as f64 / 20.0).powi(2)))).collect();
    let profiles = [
        ("constant τ0 (Buckingham)", YieldProfile::constant(TAU)),
        ("quadratic τ0 (modified)", YieldProfile::quadratic(0.8 * TAU, TAU, GAP)),
        ("21-point τ0 table (modified)", YieldProfile::table(&table).map_err(Error::Usage)?),
    ];
    let pb = progress(c, 7, "bench flow");
    let qs: Vec<f64> = (0..200).map(|k| 2.5e-5 * k as f64 / 199.0).collect();
    for (name, p) in &profiles {
        let mut dps = Vec::new();
        // the curve is far below timer resolution: time 100 curves per sample
        let secs = time_it(a.repeat, || {
            for _ in 0..100 {
                dps = qs.iter().map(|&q| slit.pressure_drop(p, q)).collect::<Result<Vec<f64>>>()?;
            }
            Ok(())
        })? / 100.0;
        let round_trip = qs.iter().zip(&dps).skip(1).map(|(&q, &dp)| (slit.flow_rate(p, dp) - q).abs() / q).fold(0.0, f64::max);
        rows.push(BenchRow {
            family: String::new(),
            task: "slit Δp(Q), 200 points".into(),
            input: (*name).into(),
            size: qs.len(),
            mrbench_s: secs,
            mrbench_error: Some(round_trip),
            external: None,
            external_s: None,
            external_error: None,
            speedup: None,
        });
        pb.inc(1);
    }

    let g = TAU / (0.2 * GAP);
    let solve = |order: Order, n: usize, tol: f64| -> Result<(f64, f64, usize)> {
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * n, n);
        let t = Instant::now();
        let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, |_, _| TAU).map_err(duct_err)?;
        let s = d.solve_alg2(g, &Alg2Params { tolerance: tol, ..Default::default() }, None).map_err(duct_err)?;
        Ok((s.flow_rate, t.elapsed().as_secs_f64(), d.dofs()))
    };
    // the reference: the interior point to 1e-10 on P2 at h = H/48
    let refined = {
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * 48, 48);
        let d = Duct::new(&mesh, Order::P2, Viscous::Bingham { viscosity: MU }, |_, _| TAU).map_err(duct_err)?;
        d.solve_ipm(g, &IpmParams::default()).map_err(duct_err)?.flow_rate
    };
    pb.inc(1);
    let law = BiViscous { viscosity: MU, yield_stress: TAU, ratio: 1e3 };
    for (order, n) in [(Order::P2, 8usize), (Order::P2, 16), (Order::P1, 64)] {
        let mut q = 0.0;
        let mut dofs = 0;
        let ours = time_it(a.repeat, || {
            let r = solve(order, n, 1e-6)?;
            (q, dofs) = (r.0, r.2);
            Ok(())
        })?;
        let mesh = Mesh::structured_rectangle(WIDTH, GAP, 3 * n, n);
        let mut qr = 0.0;
        let theirs = time_it(a.repeat, || {
            let d = Duct::new(&mesh, order, Viscous::Bingham { viscosity: MU }, |_, _| TAU).map_err(duct_err)?;
            qr = solve_regularised(&d, &law, g, &PicardParams::default()).map_err(duct_err)?.flow_rate;
            Ok(())
        })?;
        rows.push(BenchRow {
            family: String::new(),
            task: "duct Bingham, τ0/(G H) = 0.2, ALG2 to 1e-6".into(),
            input: format!("3 × 1 mm, {order:?}, h = H/{n}"),
            size: dofs,
            mrbench_s: ours,
            mrbench_error: Some((q - refined).abs() / refined),
            external: Some("regularised bi-viscous μr/μ = 1000, Picard to 1e-9, same mesh".into()),
            external_s: Some(theirs),
            external_error: Some((qr - refined).abs() / refined),
            speedup: Some(theirs / ours),
        });
        pb.inc(1);
    }
    rows.extend(super::bench_duct::method_rows(a, g, (WIDTH, GAP, MU, TAU))?);
    rows.push(super::bench_rheolef::row(c, a, refined, g, MU, TAU)?);
    pb.finish_and_clear();
    Ok(rows)
}

/// Peak resident memory of this process so far (VmHWM), bytes.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    l.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

/// Field: the nonlinear valve at 5 A on gmsh meshes of about `--field-dofs` DOFs (made by
/// gmsh -clscale from gmsh/valve.geo, smallest first), mrbench (read, assemble, Newton to
/// 1e-10; median of `--repeat` runs) against GetDP on the same mesh and scene (export,
/// getdp -solve -pos, Newton to 1e-10; one run), wall time and peak memory, and |B| at the
/// gap centre from both. Without gmsh
/// the committed coarse/default/fine meshes are used; without getdp mrbench runs alone.
fn field_rows(c: &Common, a: &BenchArgs, out: &std::path::Path) -> Result<Vec<BenchRow>> {
    use crate::field::FieldParams;
    use crate::field::getdp::read_triangle_b;
    use crate::field::scene::Scene;
    use crate::mesh::PointLocator;
    let scene_path = c.root.join("reference/scenes/valve_nonlinear.toml");
    let gmsh = reference::installed("gmsh");
    let getdp = reference::installed("getdp");
    if !getdp {
        note(c, "getdp is not installed (apt-get install -y getdp): timing mrbench's field solver alone");
    }
    let mut meshes = Vec::new();
    let mut sizes = a.field_dofs.clone();
    sizes.sort_unstable();
    if gmsh {
        // valve.msh has ~5.5k nodes at -clscale 1; nodes grow as 1/clscale²
        for &n in &sizes {
            let scale = (5526.0 / n as f64).sqrt();
            let m = out.join(format!("valve_{}k.msh", n / 1000));
            let st = std::process::Command::new("gmsh")
                .args(["-2", "-format", "msh22", "-clscale", &format!("{scale:.4}")])
                .arg(c.root.join("gmsh/valve.geo"))
                .arg("-o")
                .arg(&m)
                .output()
                .map_err(|e| Error::External(format!("gmsh: {e}")))?;
            if !st.status.success() {
                return Err(Error::External(format!("gmsh failed making {}", m.display())));
            }
            meshes.push(m);
        }
    } else {
        note(
            c,
            "gmsh is not installed: benchmarking on the committed valve meshes (coarse, default, fine) instead of --field-dofs",
        );
        meshes.extend(["valve_coarse", "valve", "valve_fine"].iter().map(|m| c.root.join(format!("gmsh/{m}.msh"))));
    }
    let pb = progress(c, meshes.len() as u64, "bench field");
    let mut rows = Vec::new();
    for m in &meshes {
        // read + set-up + Newton, the median of --repeat runs (GetDP, minutes at 800k, runs once)
        let mut run = None;
        let ours = time_it(a.repeat, || {
            // the last run's problem is dropped first, so that the peak memory is one run's
            run = None;
            let scene = Scene::read_with_mesh(&scene_path, Some(m))?;
            let p = scene.problem()?;
            let scale = 5.0 / scene.max_current();
            let s = p.solve(scale, &FieldParams::default(), None).map_err(|e| Error::solver("bench field", e))?;
            run = Some((scene, p, scale, s));
            Ok(())
        })?;
        let (scene, p, scale, s) = run.expect("--repeat is at least 1");
        let mem = peak_rss();
        let tri = scene.mesh.triangles().map_err(Error::Usage)?;
        let loc = PointLocator::new(&scene.mesh, tri);
        let centre = p.field_at(&scene.mesh, &loc, &s.a, [0.0, 0.0]);
        let (mut ext, mut ext_b, mut ext_mem) = (None, None, None);
        if getdp {
            let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
            let t = Instant::now();
            ext_mem = crate::field::getdp::solve_in(&scene, scale, dir.path())
                .map_err(|e| Error::External(format!("bench field, GetDP on {}: {e}", m.display())))?;
            ext = Some(t.elapsed().as_secs_f64());
            if let Some(f) = &centre {
                ext_b = read_triangle_b(&dir.path().join("b.txt"), &scene.mesh)?
                    .into_iter()
                    .find(|(e, _)| *e == f.element)
                    .map(|(_, b)| b[0].hypot(b[1]));
            }
        }
        let b_ours = centre.map(|f| f.b_abs_t);
        rows.push(BenchRow {
            family: String::new(),
            task: format!(
                "field, nonlinear valve at 5 A, Newton to 1e-10 ({} iterations); |B| gap centre {} T (GetDP {} T); peak memory {} (GetDP {})",
                s.info.iterations,
                b_ours.map(|b| format!("{b:.9}")).unwrap_or_else(|| "—".into()),
                ext_b.map(|b| format!("{b:.9}")).unwrap_or_else(|| "—".into()),
                mem.map(|m| format!("{:.0} MB", m as f64 / 1e6)).unwrap_or_else(|| "—".into()),
                ext_mem.map(|m| format!("{:.0} MB", m as f64 / 1e6)).unwrap_or_else(|| "—".into()),
            ),
            input: m.display().to_string(),
            size: p.dofs(),
            mrbench_s: ours,
            mrbench_error: match (b_ours, ext_b) {
                (Some(x), Some(y)) => Some((x - y).abs() / y),
                _ => None,
            },
            external: getdp.then(|| "GetDP 3.2 (export + getdp -solve -pos, MUMPS)".into()),
            external_s: ext,
            external_error: None,
            speedup: ext.map(|e| e / ours),
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    rows.push(two_spheres_row(c, a, getdp)?);
    Ok(rows)
}

/// Field: the pull between two spheres with the paper's tanh law at gap 0.1a on the finest
/// mesh of the series (gmsh/two_spheres_axi_g01_h025.msh; check case
/// field/two_spheres_force_exact): mrbench's read, Newton to 1e-10 and weighted stress tensor
/// (median of `--repeat` runs) against GetDP's export, Newton and its own integral of the
/// same stress tensor (one run); the error is |F − F_GetDP|/|F_GetDP|.
fn two_spheres_row(c: &Common, a: &BenchArgs, getdp: bool) -> Result<BenchRow> {
    use crate::field::FieldParams;
    use crate::field::scene::Scene;
    let scene_path = c.root.join("reference/scenes/two_spheres_axi_tanh.toml");
    let mesh = c.root.join("gmsh/two_spheres_axi_g01_h025.msh");
    let mut run = None;
    let ours = time_it(a.repeat, || {
        let scene = Scene::read_with_mesh(&scene_path, Some(&mesh))?;
        let p = scene.problem()?;
        let s = p.solve(1.0, &FieldParams::default(), None).map_err(|e| Error::solver("bench two spheres", e))?;
        let f = scene.forces(&p, &s.a, 1.0)?[0].1.f_y_n;
        run = Some((scene, p.dofs(), s.info.iterations, f));
        Ok(())
    })?;
    let (scene, dofs, iterations, f) = run.expect("--repeat is at least 1");
    let (mut ext, mut ext_f) = (None, None);
    if getdp {
        let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
        let t = Instant::now();
        crate::field::getdp::solve_in(&scene, 1.0, dir.path())?;
        ext = Some(t.elapsed().as_secs_f64());
        let file = dir.path().join(crate::field::getdp::force_file(&scene.forces[0].name));
        let text = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
        ext_f = text.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok());
    }
    Ok(BenchRow {
        family: String::new(),
        task: format!(
            "field, two spheres (tanh law, gap 0.1a) axisymmetric, Newton to 1e-10 ({iterations} iterations) and the weighted stress tensor: F_z {f:.9e} N (GetDP {})",
            ext_f.map(|x| format!("{x:.9e} N")).unwrap_or_else(|| "—".into())
        ),
        input: mesh.display().to_string(),
        size: dofs,
        mrbench_s: ours,
        mrbench_error: ext_f.map(|x| (f - x).abs() / x.abs()),
        external: getdp.then(|| "GetDP 3.2 (export + getdp -solve -pos, MUMPS)".into()),
        external_s: ext,
        external_error: None,
        speedup: ext.map(|e| e / ours),
    })
}

/// The default `mrbench valve` run against the same pipeline in the anchor codes: GetDP for
/// the field at each of the run's currents on the same mesh (export + getdp, Newton to 1e-10)
/// plus the analytic slit formulas (the same closed forms: mrbench's own time for them is
/// counted on both sides). GetDP is charged only for the final currents, not for the search
/// of the 0.6 T current that mrbench's time includes. The duct models have no counterpart in
/// the anchor codes and are timed apart.
fn valve_rows(c: &Common) -> Result<Vec<BenchRow>> {
    use crate::field::scene::Scene;
    let scene_path = c.root.join("reference/scenes/valve.toml");
    let scene = Scene::read(&scene_path)?;
    let law = crate::flow::fluid::CarlsonJolly::MRF_132DG;
    let pb = progress(c, 1, "bench valve");
    let run = crate::valve::run(&scene, &law, &crate::valve::ValveConfig::default(), &|_, _, _| {})?;
    pb.finish_and_clear();
    let t = &run.timing;
    // the slit models' own cost (the stage time also holds the repetitions that time them)
    let nq = run.flow_rates_m3_s.len() as f64;
    let slit: f64 = run.currents.iter().flat_map(|r| r.models.iter().filter(|m| !m.kind.is_duct()).map(|m| m.cost_s * nq)).sum();
    let ours_field = t.setup_s + t.current_search_s + t.field_s + slit;
    let getdp = reference::installed("getdp");
    if !getdp {
        note(c, "getdp is not installed (apt-get install -y getdp): timing the valve pipeline alone");
    }
    let mut ext = None;
    let mut worst_b: Option<f64> = None;
    if getdp {
        let mut total = slit;
        let tri = scene.mesh.triangles().map_err(Error::Usage)?;
        let loc = crate::mesh::PointLocator::new(&scene.mesh, tri);
        let e = loc.locate(run.channel.centre()).map(|l| l.element);
        for r in run.currents.iter().filter(|r| r.current_a > 0.0) {
            let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
            let start = Instant::now();
            crate::field::getdp::solve_in(&scene, r.current_a / scene.max_current(), dir.path())?;
            total += start.elapsed().as_secs_f64();
            if let Some(e) = e {
                let b = crate::field::getdp::read_triangle_b(&dir.path().join("b.txt"), &scene.mesh)?
                    .into_iter()
                    .find(|(k, _)| *k == e)
                    .map(|(_, b)| b[0].hypot(b[1]));
                if let Some(b) = b {
                    worst_b = Some(worst_b.unwrap_or(0.0).max((r.b_centre_t - b).abs() / b));
                }
            }
        }
        ext = Some(total);
    }
    Ok(vec![
        BenchRow {
            family: String::new(),
            task: format!(
                "valve pipeline, field + slit models: {} currents (search for 0.6 T included), {} slit models × {} flow rates; error = max |ΔB|/B at the channel centre against GetDP",
                run.currents.len(),
                8,
                run.flow_rates_m3_s.len()
            ),
            input: scene_path.display().to_string(),
            size: run.field_dofs,
            mrbench_s: ours_field,
            mrbench_error: worst_b,
            external: getdp.then(|| "GetDP 3.2 per current + the same slit formulas".into()),
            external_s: ext,
            external_error: None,
            speedup: ext.map(|e| e / ours_field),
        },
        BenchRow {
            family: String::new(),
            task: format!(
                "valve pipeline, whole default run (duct models (e), (f) at every point, the reference's h/2 check): {:.1} s of it in the duct models",
                t.duct_models_s
            ),
            input: scene_path.display().to_string(),
            size: run.duct_dofs,
            mrbench_s: t.total_s,
            mrbench_error: None,
            external: None,
            external_s: None,
            external_error: None,
            speedup: None,
        },
    ])
}

/// The paper's DEM scene: steps per second at cutoffs of 4, 6 and 8 diameters and all pairs,
/// mrbench against LAMMPS serial and under `mpirun -np 2` on the same start, each the median
/// of --repeat runs (at most 3) made in turn; then the cost per step at 1000 to 100 000
/// spheres at the same density (6-diameter cutoff), each the median of --repeat pieces.
fn dem_rows(c: &Common, a: &BenchArgs, out: &std::path::Path) -> Result<Vec<BenchRow>> {
    use crate::dem::bench::{self as db, CutoffTiming, DemBench, ScalingPoint};
    use crate::dem::run as drun;
    use crate::dem::scene::Scene;
    let path = c.root.join("reference/dem/paper.toml");
    let scene = Scene::read(&path)?;
    let lmp = reference::installed("lmp");
    if !lmp {
        note(c, "LAMMPS is not installed (apt-get install -y lammps): timing mrbench alone");
    }
    let cutoffs = [Some(4.0), Some(6.0), Some(8.0), None];
    let pb = progress(c, cutoffs.len() as u64 + 3, "bench dem");
    let mut timings = Vec::new();
    let mut rows = Vec::new();
    for cut in cutoffs {
        let sc = db::with_cutoff(&scene, cut);
        let steps: u64 = if cut.is_some() { 2000 } else { 200 };
        let (mut per_step, mut serial, mut np2) = (Vec::new(), Vec::new(), Vec::new());
        let mut pairs = 0;
        // mrbench and LAMMPS in turn, so that a busy spell of the machine falls on both alike.
        for _ in 0..a.repeat.clamp(1, 3) {
            let mut sys = drun::build(&sc, None)?;
            sys.compute_forces(crate::dem::system::ForceTerms { drag: true, contact_damping: true })
                .map_err(|e| Error::solver("bench dem", e))?;
            pairs = sys.list.dipole_pairs(sys.p.len());
            per_step.push(db::time_steps(&mut sys, sc.dt, steps)?);
            if lmp {
                serial.extend(lammps_steps_per_s(c, &sc, steps, 1)?);
                np2.extend(lammps_steps_per_s(c, &sc, steps, 2)?);
            }
        }
        let s_step = median(per_step);
        let err = match cut {
            Some(d) => db::cutoff_error(&scene, d)?,
            None => 0.0,
        };
        let (serial, np2) = ((!serial.is_empty()).then(|| median(serial)), (!np2.is_empty()).then(|| median(np2)));
        let name = cut.map_or("all pairs".to_string(), |d| format!("cutoff {d} diameters"));
        for (who, v) in [("lammps serial", serial), ("lammps mpirun -np 2", np2)] {
            rows.push(BenchRow {
                family: String::new(),
                task: format!("dem verlet step, {name} (error: rms force vs all pairs / touching force)"),
                input: "reference/dem/paper.toml".into(),
                size: pairs,
                mrbench_s: s_step,
                mrbench_error: Some(err),
                external: Some(who.into()),
                external_s: v.map(|sps| 1.0 / sps),
                external_error: Some(err),
                speedup: v.map(|sps| (1.0 / sps) / s_step),
            });
        }
        timings.push(CutoffTiming {
            cutoff_diameters: cut,
            pairs,
            steps,
            mrbench_steps_per_s: 1.0 / s_step,
            force_rms_error: err,
            lammps_serial_steps_per_s: serial,
            lammps_np2_steps_per_s: np2,
        });
        pb.inc(1);
    }
    rows.push(corrected_row(a, &scene)?);
    rows.extend(sheared_rows(c, a, lmp)?);
    pb.inc(1);
    let mut scaling = Vec::new();
    for n in [1000usize, 3000, 10_000, 30_000, 100_000] {
        let sc = db::scaled(&scene, n);
        let mut sys = drun::build(&sc, None)?;
        sys.compute_forces(crate::dem::system::ForceTerms { drag: true, contact_damping: true })
            .map_err(|e| Error::solver("bench dem", e))?;
        let steps = (200_000 / n as u64).clamp(20, 200);
        // The median of --repeat pieces (at most 3), as for the cutoffs: with one piece a size
        // a noisy minute bends the fitted exponent.
        let pieces = (0..a.repeat.clamp(1, 3)).map(|_| db::time_steps(&mut sys, sc.dt, steps)).collect::<Result<Vec<_>>>()?;
        let s_step = median(pieces);
        scaling.push(ScalingPoint {
            particles: n,
            box_side_m: sc.sbox.length(0),
            pairs: sys.list.dipole_pairs(sys.p.len()),
            seconds_per_step: s_step,
            ns_per_particle_step: s_step / n as f64 * 1e9,
        });
        rows.push(BenchRow {
            family: String::new(),
            task: "dem verlet step, scaling at the paper's density, cutoff 6 diameters".into(),
            input: format!("{n} spheres"),
            size: n,
            mrbench_s: s_step,
            mrbench_error: None,
            external: None,
            external_s: None,
            external_error: None,
            speedup: None,
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    let xs: Vec<f64> = scaling.iter().map(|p| p.particles as f64).collect();
    let ys: Vec<f64> = scaling.iter().map(|p| p.seconds_per_step).collect();
    let bench = DemBench {
        scene: "reference/dem/paper.toml".into(),
        threads: rayon::current_num_threads(),
        cutoffs: timings,
        scaling_exponent: db::log_slope(&xs, &ys),
        scaling,
    };
    let json = serde_json::to_string_pretty(&bench).map_err(|e| Error::encode("bench JSON", e))?;
    write_atomic(&out.join("dem_bench.json"), json.as_bytes())?;
    note(
        c,
        &format!(
            "dem: cost per step grows as N^{:.2} (1000 to 100 000 spheres); wrote {}",
            bench.scaling_exponent,
            out.join("dem_bench.json").display()
        ),
    );
    Ok(rows)
}

/// The corrected pair model's cost per step against fixed point dipoles on the paper's scene at
/// its 6-diameter cutoff, timed in turn (`speedup` is the fixed model's time over the
/// corrected one's: below 1 by what the correction costs).
fn corrected_row(a: &BenchArgs, scene: &crate::dem::scene::Scene) -> Result<BenchRow> {
    use crate::dem::bench as db;
    let fixed = scene.clone();
    let mut corrected = scene.clone();
    corrected.inter.corrected = Some(scene.corrected_model().map_err(|e| Error::solver("bench dem, corrected pair model", e))?);
    let steps = 2000;
    let (mut tf, mut tc) = (Vec::new(), Vec::new());
    for _ in 0..a.repeat.clamp(1, 3) {
        for (sc, t) in [(&fixed, &mut tf), (&corrected, &mut tc)] {
            let mut sys = crate::dem::run::build(sc, None)?;
            sys.compute_forces(crate::dem::system::ForceTerms { drag: true, contact_damping: true })
                .map_err(|e| Error::solver("bench dem", e))?;
            t.push(db::time_steps(&mut sys, sc.dt, steps)?);
        }
    }
    let (tf, tc) = (median(tf), median(tc));
    Ok(BenchRow {
        family: String::new(),
        task:
            "dem verlet step, corrected pair model (exact two-sphere factors to 2.5 d) against fixed dipoles, cutoff 6 diameters"
                .into(),
        input: "reference/dem/paper.toml".into(),
        size: scene.particles()?.len(),
        mrbench_s: tc,
        mrbench_error: None,
        external: Some("mrbench fixed dipoles".into()),
        external_s: Some(tf),
        external_error: None,
        speedup: Some(tf / tc),
    })
}

/// The sheared scene (`reference/dem/shear.toml`, 2065 spheres between two layers of 144) under
/// velocity Verlet at its step, the top layer moving at its rate, against LAMMPS serial and under
/// `mpirun -np 2` on the same start and deck (`dem export-lammps`: the layers by `fix move`, the
/// affine drag by `fix addforce`, the layers' forces in the thermo every `sample_every` steps).
/// The scene runs overdamped, which LAMMPS has no fix for, so both sides take Verlet here: the
/// per-step work (dipole pairs, contacts, held layers, drag) is the same.
fn sheared_rows(c: &Common, a: &BenchArgs, lmp: bool) -> Result<Vec<BenchRow>> {
    use crate::dem::shear::{lammps as shear_lammps, setup::StepBench};
    let bench = StepBench::read(&c.root.join("reference/dem/shear.toml"))?;
    let (scene, spec) = (&bench.scene, &bench.spec);
    let steps = 1000;
    // one start for both codes and every repeat; the deck is written once and run each time
    let atoms = bench.p.len();
    let deck_dir = if lmp {
        let mut deck = shear_lammps::ShearDeck::of(scene, spec)?;
        (deck.rest_steps, deck.shear_steps, deck.dump_every) = (0, steps, steps);
        let dir = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
        shear_lammps::export(scene, spec, &bench.p, &bench.layer, dir.path(), &deck, scene.seed())?;
        Some(dir)
    } else {
        None
    };
    let (mut ours, mut serial, mut np2) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..a.repeat.clamp(1, 3) {
        let mut sys = bench.system()?;
        ours.push(crate::dem::bench::time_steps(&mut sys, scene.dt, steps)?);
        if let Some(dir) = &deck_dir {
            for (np, into) in [(1, &mut serial), (2, &mut np2)] {
                let run = crate::dem::lammps::run_in(dir.path(), np)?;
                note(c, &format!("lammps sheared np {np}: {} steps in {:.3} s (loop)", run.steps, run.loop_s));
                into.push(run.loop_s / run.steps.max(1) as f64);
            }
        }
    }
    let ours = median(ours);
    let mut rows = Vec::new();
    for (who, v) in [("lammps serial", serial), ("lammps mpirun -np 2", np2)] {
        let theirs = (!v.is_empty()).then(|| median(v));
        rows.push(BenchRow {
            family: String::new(),
            task: "dem sheared scene, verlet step with the top layer moving, cutoff 6 diameters".into(),
            input: "reference/dem/shear.toml (integrator verlet)".into(),
            size: atoms,
            mrbench_s: ours,
            mrbench_error: None,
            external: Some(who.into()),
            external_s: theirs,
            external_error: None,
            speedup: theirs.map(|t| t / ours),
        });
    }
    Ok(rows)
}

/// LAMMPS' steps per second on `scene` (exported deck from the scene's start, `steps` steps,
/// `np` processes; LAMMPS' own loop time, so start-up and reading are left out).
fn lammps_steps_per_s(c: &Common, scene: &crate::dem::scene::Scene, steps: u64, np: usize) -> Result<Option<f64>> {
    use crate::dem::lammps;
    let sys = crate::dem::run::build(scene, None)?;
    let opts = lammps::DeckOptions { steps, dump_every: steps.max(1), thermo_every: steps.max(1) };
    let (_tmp, run) = lammps::run_scene(scene, &sys.p, &opts, scene.seed(), np)?;
    note(c, &format!("lammps np {np}: {} steps in {:.3} s (loop), {:.3} s wall", run.steps, run.loop_s, run.wall_s));
    Ok(Some(run.steps_per_s))
}
