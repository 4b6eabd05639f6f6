//! The particles page (issue #5): the paper's scene before and after (projections coloured by
//! cluster), chain metrics against time (mrbench, and LAMMPS where its metrics exist), the
//! two-body force ratios of the mutual model against their closed forms, the stability chart,
//! the speed table, the cost against accuracy of the model choices, and the whole 8 ms test's
//! wall time against its score per model and start.
//!
//! Only the two-body forces and the initial configuration are computed here (milliseconds);
//! everything else is read from what `mrbench dem study` and `mrbench bench dem` wrote beside
//! the report, in `OUT/dem/` and `OUT/bench/` (their default folders when OUT is `reports/`),
//! and from the whole-test record `OUT/dem/paper_8ms.json` (a list of
//! [`crate::dem::study::WholeTestRun`], one per model and start).
//! A missing file is said on the page.

use super::html::{Page, esc};
use super::plot::{Chart, Disc, Figure, Legend, Series, SphereMap, Style};
use super::{figure, when};
use crate::dem::analysis::{self, Metrics};
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Sphere, Tanh};
use crate::dem::model::particles::{Faces, Particles, SimBox};
use crate::dem::scene::Scene;
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, ForceTerms, Interactions, System};
use crate::error::Result;
use crate::units::MU0;
use serde_json::Value;
use std::path::Path;
use std::sync::Arc;

pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let scene = Scene::read(&root.join("reference/dem/paper.toml"))?;
    let dir = out.join("dem");
    let study: Option<Value> = std::fs::read_to_string(dir.join("study.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    page.para(&format!(
        "The paper's chain test (§V, <code>reference/dem/paper.toml</code>): {} spheres of R = 2.5 µm in an 80 µm walled cube, \
H = 2e5 A/m along −z, fixed dipoles m = 6.09e-11 A·m² (tanh law, H<sub>i</sub> = H), Stokes drag in μ = 0.25 Pa·s, contacts k<sub>n</sub> = 200 N/m, \
ξ = 0.3 without tension, velocity Verlet at dt = 1.6e-8 s. Computed here: the start configuration and the two-body forces. Read from \
<code>{}</code> ({}): the runs of <code>mrbench dem study</code>.",
        match scene.start {
            crate::dem::scene::Start::Random { count, .. } => count.to_string(),
            _ => "the".into(),
        },
        esc(&dir.display().to_string()),
        if study.is_some() { format!("written {}", when(&dir.join("study.json"))) } else { "not there yet: run <code>mrbench dem study</code>".into() }
    ));
    configurations(page, out, &scene, &dir)?;
    metrics_section(page, root, out, &dir)?;
    two_body(page, out)?;
    stability_section(page, out, study.as_ref())?;
    speed_section(page, out)?;
    models_section(page, out, study.as_ref())?;
    whole_test_section(page, out, &dir)?;
    Ok(())
}

// ---------------------------------------------------------------- configurations

/// Spheres, radii and cluster labels.
struct Config {
    p: Particles,
    cluster: Vec<usize>,
}

fn config_of(p: Particles, sbox: &SimBox, gap: f64) -> Config {
    let cluster = analysis::cluster_labels(p.len(), &analysis::contacts(&p, sbox, gap));
    Config { p, cluster }
}

fn read_config(path: &Path) -> Option<Config> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let (mut pos, mut rad, mut cl) = (Vec::new(), Vec::new(), Vec::new());
    for rec in r.records() {
        let rec = rec.ok()?;
        let v = |k: usize| rec.get(k).and_then(|s| s.parse::<f64>().ok());
        pos.push([v(0)?, v(1)?, v(2)?]);
        rad.push(v(3)?);
        cl.push(rec.get(4)?.parse::<usize>().ok()?);
    }
    Some(Config { p: Particles::new(&pos, &rad, 7800.0), cluster: cl })
}

/// Colour per cluster of two or more spheres (numbered by first appearance), grey for single spheres.
fn colours(c: &Config) -> Vec<Option<usize>> {
    let mut size = std::collections::HashMap::new();
    for &l in &c.cluster {
        *size.entry(l).or_insert(0usize) += 1;
    }
    let mut number = std::collections::HashMap::new();
    c.cluster
        .iter()
        .map(|l| {
            if size[l] < 2 {
                return None;
            }
            let n = number.len();
            Some(*number.entry(*l).or_insert(n))
        })
        .collect()
}

/// The x–z and x–y projections of a configuration, spheres coloured by cluster, with the
/// file stem each is saved under.
fn projection_maps(sbox: &SimBox, c: &Config, stem: &str, what: &str) -> Vec<(SphereMap, String, String)> {
    let col = colours(c);
    let um = 1e6;
    let mut maps = Vec::new();
    for (a, b, depth, an, bn) in [(0usize, 2usize, 1usize, "x", "z"), (0, 1, 2, "x", "y")] {
        let discs: Vec<Disc> = (0..c.p.len())
            .map(|i| Disc {
                x: c.p.x[a][i] * um,
                y: c.p.x[b][i] * um,
                r: c.p.radius[i] * um,
                colour: col[i],
                // x–z seen from −y (nearest: smallest y); x–y seen from +z (nearest: largest z)
                depth: if depth == 1 { -c.p.x[1][i] } else { c.p.x[2][i] },
            })
            .collect();
        let m = SphereMap {
            title: format!("{what}: {an}–{bn} projection"),
            x_label: format!("{an} (µm)"),
            y_label: format!("{bn} (µm)"),
            view: [sbox.lo[a] * um, sbox.hi[a] * um, sbox.lo[b] * um, sbox.hi[b] * um],
            discs,
            width: 540,
        };
        let caption = format!(
            "{what}, projected on {an}–{bn}; one colour per cluster of touching spheres (gap below the scene's contact gap), grey: single spheres."
        );
        maps.push((m, format!("dem_{stem}_{an}{bn}.png"), caption));
    }
    maps
}

fn projections(page: &mut Page, out: &Path, sbox: &SimBox, c: &Config, stem: &str, what: &str) -> Result<()> {
    for (m, name, caption) in projection_maps(sbox, c, stem, what) {
        figure(page, out, &name, &m, &caption)?;
    }
    Ok(())
}

/// PNG snapshots of a configuration (x–z and x–y projections coloured by cluster) under
/// `out`, named `dem_<stem>_xz.png` and `dem_<stem>_xy.png` (what `mrbench dem run` writes).
pub fn snapshot_pngs(
    out: &Path,
    sbox: &SimBox,
    p: &Particles,
    gap: f64,
    stem: &str,
    what: &str,
) -> Result<Vec<std::path::PathBuf>> {
    let c = config_of(p.clone(), sbox, gap);
    let mut files = Vec::new();
    for (m, name, _) in projection_maps(sbox, &c, stem, what) {
        m.png(&out.join(&name))?;
        files.push(out.join(name));
    }
    Ok(files)
}

fn configurations(page: &mut Page, out: &Path, scene: &Scene, dir: &Path) -> Result<()> {
    page.heading("Configurations");
    let p0 = scene.particles()?;
    let c0 = config_of(p0, &scene.sbox, scene.contact_gap);
    projections(page, out, &scene.sbox, &c0, "initial", "start (random insertion, seed 1)")?;
    let final_file = dir.join("configuration_final.csv");
    match read_config(&final_file) {
        Some(c) => {
            let steps = std::fs::read_to_string(dir.join("study.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<Value>(&t).ok())
                .and_then(|v| v["params"]["model_steps"].as_u64());
            let what = match steps {
                Some(n) => format!("after {n} verlet steps ({:.3} ms, seed 1)", n as f64 * scene.dt * 1e3),
                None => "end of the reference run".into(),
            };
            projections(page, out, &scene.sbox, &c, "final", &what)?;
        }
        None => page.para(&format!(
            "The final configuration is missing (<code>{}</code>): run <code>mrbench dem study</code>.",
            esc(&final_file.display().to_string())
        )),
    }
    Ok(())
}

// ---------------------------------------------------------------- metrics against time

/// The series of `model_series.csv` (model, then `Metrics` columns), in file order.
pub fn read_model_series(path: &Path) -> Option<Vec<(String, Vec<Metrics>)>> {
    let mut r = csv::Reader::from_path(path).ok()?;
    let headers = r.headers().ok()?.clone();
    let rest: csv::StringRecord = headers.iter().skip(1).collect();
    let mut out: Vec<(String, Vec<Metrics>)> = Vec::new();
    for rec in r.records() {
        let rec = rec.ok()?;
        let model = rec.get(0)?.to_string();
        let row: csv::StringRecord = rec.iter().skip(1).collect();
        let m: Metrics = row.deserialize(Some(&rest)).ok()?;
        match out.last_mut() {
            Some((name, v)) if *name == model => v.push(m),
            _ => out.push((model, vec![m])),
        }
    }
    Some(out)
}

/// **The LAMMPS hook**: chain metrics of LAMMPS runs of the same scene, one series per file
/// `reference/lammps/<case>/metrics*.csv` (columns of `run::write_metrics_csv`), named
/// `"LAMMPS <case>/<file>"`. Empty when there are none.
pub fn lammps_metrics(root: &Path) -> Vec<(String, Vec<Metrics>)> {
    let mut out = Vec::new();
    let Ok(cases) = std::fs::read_dir(root.join("reference/lammps")) else { return out };
    let mut cases: Vec<_> = cases.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
    cases.sort();
    for case in cases {
        let Ok(files) = std::fs::read_dir(&case) else { continue };
        let mut files: Vec<_> = files
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("metrics") && n.ends_with(".csv")))
            .collect();
        files.sort();
        for f in files {
            let Ok(mut r) = csv::Reader::from_path(&f) else { continue };
            let v: Vec<Metrics> = r.deserialize().flatten().collect();
            if !v.is_empty() {
                let name = format!(
                    "LAMMPS {}/{}",
                    case.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                    f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
                );
                out.push((name, v));
            }
        }
    }
    out
}

/// A chain metric's chart: its name, its axis label and how to read it from the metrics.
type MetricChart = (&'static str, &'static str, fn(&Metrics) -> f64);

fn metrics_section(page: &mut Page, root: &Path, out: &Path, dir: &Path) -> Result<()> {
    page.heading("Chain metrics against time");
    let file = dir.join("model_series.csv");
    let series = read_model_series(&file).unwrap_or_default();
    let lammps = lammps_metrics(root);
    if series.is_empty() && lammps.is_empty() {
        page.para("No metrics yet: <code>mrbench dem study</code> writes <code>reports/dem/model_series.csv</code>; LAMMPS metrics are read from <code>reference/lammps/*/metrics*.csv</code>.");
        return Ok(());
    }
    let seeds: Vec<&(String, Vec<Metrics>)> = series.iter().filter(|(n, _)| n.starts_with("verlet reference")).collect();
    let others: Vec<&(String, Vec<Metrics>)> =
        series.iter().filter(|(n, _)| n.starts_with("overdamped") || n.contains("all pairs")).collect();
    let metrics: [MetricChart; 4] = [
        ("contacts per sphere", "2·contacts/N (1)", |m| m.coordination),
        ("largest cluster", "spheres in the largest cluster (1)", |m| m.largest_cluster as f64),
        ("bond order", "⟨P2(cos θ)⟩ against the field (1)", |m| m.bond_order_p2),
        ("single spheres", "fraction of spheres touching none (1)", |m| m.isolated_fraction),
    ];
    for (k, (title, ylab, get)) in metrics.iter().enumerate() {
        let mut c = Chart::new(title, "time t (ms)", ylab);
        c.legend = Legend::Right;
        c.size = (1000, 420);
        if let Some((_, first)) = seeds.first() {
            let len = seeds.iter().map(|(_, v)| v.len()).min().unwrap_or(0);
            let band: Vec<(f64, f64, f64)> = (0..len)
                .map(|i| {
                    let vals: Vec<f64> = seeds.iter().map(|(_, v)| get(&v[i])).filter(|x| x.is_finite()).collect();
                    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    (first[i].time_s * 1e3, lo, hi)
                })
                .collect();
            c.series.push(Series {
                name: format!("mrbench verlet, seed 1 (band: {} seeds, min–max)", seeds.len()),
                points: first.iter().map(|m| (m.time_s * 1e3, get(m))).collect(),
                style: Style::LinePoints,
                band: Some(band),
                colour: Some(0),
            });
        }
        for (j, (name, v)) in others.iter().enumerate() {
            c = c.series_in(
                &format!("mrbench {name}"),
                v.iter().map(|m| (m.time_s * 1e3, get(m))).collect(),
                Style::Dashed,
                1 + j,
            );
        }
        for (j, (name, v)) in lammps.iter().enumerate() {
            c = c.series_in(name, v.iter().map(|m| (m.time_s * 1e3, get(m))).collect(), Style::Points, 7 + j % 3);
        }
        figure(
            page,
            out,
            &format!("dem_metrics_{k}.png"),
            &c,
            &format!("{title} against time; the shaded band is the spread of the velocity-Verlet runs over seeds."),
        )?;
    }
    if lammps.is_empty() {
        page.para("LAMMPS: no <code>reference/lammps/*/metrics*.csv</code> yet, so no LAMMPS series on these charts (the hook is <code>dem_page::lammps_metrics</code>).");
    }
    Ok(())
}

// ---------------------------------------------------------------- two bodies

fn two_body_ratio(sphere: &Sphere, d_over_a: f64, theta: f64) -> Option<f64> {
    let r = 2.5e-6;
    let force = |dip: DipoleModel| -> Option<f64> {
        let d = d_over_a * r;
        let p = Particles::new(&[[0.0; 3], [d * theta.sin(), 0.0, -d * theta.cos()]], &[r, r], 7800.0);
        let l = 10.0 * d;
        let inter = Interactions {
            sphere: sphere.clone(),
            h_ext: [0.0, 0.0, -2e5],
            dipoles: dip,
            cutoff: None,
            skin: 0.1 * r,
            contact: ContactLaw { kn: 0.0, xi: 0.0, no_tension: true },
            viscosity: 0.0,
            far: None,
        };
        let mut sys = System::new(p, SimBox { lo: [-l; 3], hi: [l; 3], faces: [Faces::Walls; 3] }, inter).ok()?;
        sys.compute_forces(ForceTerms { drag: false, contact_damping: false }).ok()?;
        Some(sys.f[1].iter().map(|x| x * x).sum::<f64>().sqrt())
    };
    Some(force(DipoleModel::Mutual(MutualParams { tol: 1e-13, max_iter: 5000, relaxation: 0.7 }))? / force(DipoleModel::Fixed)?)
}

fn two_body(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("Two bodies: mutual against fixed dipoles");
    let laws = [
        (
            "linear χ = 5.25, no demagnetisation",
            Sphere { law: Arc::new(Linear { chi: 5.25 }), demag: Demagnetisation::None },
            true,
        ),
        (
            "linear χ = 5.25, sphere demagnetisation",
            Sphere { law: Arc::new(Linear { chi: 5.25 }), demag: Demagnetisation::Sphere },
            true,
        ),
        (
            "paper's tanh law, no demagnetisation",
            Sphere { law: Arc::new(Tanh { chi: 5.25, ms: 2.1 / MU0 }), demag: Demagnetisation::None },
            false,
        ),
    ];
    let ds: Vec<f64> = (0..=40).map(|k| 2.0 + 0.1 * k as f64).collect();
    for (theta, name, closed) in
        [(0.0, "along the field", "1/(1 − 2β(a/d)³)²"), (std::f64::consts::FRAC_PI_2, "across the field", "1/(1 + β(a/d)³)²")]
    {
        let mut c = Chart::new(
            &format!("F/F_fixed, line of centres {name}"),
            "centre distance d / radius a (1)",
            "F_mutual / F_fixed (1)",
        );
        c.legend = Legend::Right;
        c.size = (1000, 440);
        for (k, (label, s, linear)) in laws.iter().enumerate() {
            let pts: Vec<(f64, f64)> = ds.iter().filter_map(|&d| two_body_ratio(s, d, theta).map(|r| (d, r))).collect();
            c = c.series_in(&format!("mrbench, {label}"), pts, Style::Points, k);
            if *linear {
                let b = s.beta();
                let f = |d: f64| {
                    let x = b * (1.0 / d).powi(3);
                    if theta == 0.0 { 1.0 / (1.0 - 2.0 * x).powi(2) } else { 1.0 / (1.0 + x).powi(2) }
                };
                c = c.series_in(&format!("{closed}, β = {b:.3}"), ds.iter().map(|&d| (d, f(d))).collect(), Style::Line, k);
            }
        }
        figure(
            page,
            out,
            &format!("dem_two_body_{}.png", if theta == 0.0 { "along" } else { "across" }),
            &c,
            &format!(
                "The mutual model's two-sphere force over the fixed-dipole force, {name}, H = 2e5 A/m; lines: the closed form {closed} of a linear law (β = χ/3 without demagnetisation, χ/(χ + 3) with it); the tanh law saturates, so its ratio lies below that of the linear law with the same initial slope (tests/dem_physics.rs holds the linear points to ~1e-13)."
            ),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------- stability

fn num(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn stability_section(page: &mut Page, out: &Path, study: Option<&Value>) -> Result<()> {
    page.heading("Stability: the largest stable time step");
    let Some(s) = study else {
        page.para("Not run yet: <code>mrbench dem study</code> finds the largest stable dt by runs and writes <code>reports/dem/study.json</code>.");
        return Ok(());
    };
    let rows = s["stability"].as_array().cloned().unwrap_or_default();
    let paper_dt = num(&s["paper_dt_s"]).unwrap_or(1.6e-8);
    page.para(&format!(
        "Found by runs: bisection on dt with runs of {} steps, stable meaning the guard does not trip (NaN, overlap > {} R, speed > {:.2} m/s = {}·F_touch/(6πμR), chatter: a contact force flipping sign on {} consecutive steps), \
on straight chains of touching spheres along the field kicked by seeded velocities of the drift speed F_touch/(6πμR) = {:.3} m/s. \
Estimates (dashed): the linear analysis of the chain's highest mode in <code>dem::integrate::ModeLimits</code> — velocity Verlet stable for \
h &lt; 4/(λ + √(λ² + 4ω²)), overdamped for h &lt; 2γ/(μk<sub>n</sub>).",
        s["params"]["probe_steps"],
        s["guard_max_overlap_r"],
        num(&s["guard_speed_bound_m_s"]).unwrap_or(f64::NAN),
        s["params"]["speed_bound"],
        s["guard_chatter_steps"],
        num(&s["material"]["v_ref"]).unwrap_or(f64::NAN)
    ));
    let get = |r: &Value, k: &str| num(&r[k]).unwrap_or(f64::NAN);
    let sel = |sweep: &str, integ: &str| -> Vec<&Value> {
        rows.iter().filter(|r| r["sweep"] == sweep && r["integrator"] == integ).collect()
    };
    // against k_n, one series per ξ
    let mut xis: Vec<f64> = sel("kn_xi", "verlet").iter().map(|r| get(r, "xi")).collect();
    xis.sort_by(f64::total_cmp);
    xis.dedup();
    let mut kns: Vec<f64> = sel("kn_xi", "verlet").iter().map(|r| get(r, "kn_n_per_m")).collect();
    kns.sort_by(f64::total_cmp);
    kns.dedup();
    let spheres = sel("kn_xi", "verlet").first().map(|r| r["spheres"].to_string()).unwrap_or_default();
    let mut c = Chart::new(
        &format!("largest stable dt against k_n (chain of {spheres} between walls)"),
        "contact stiffness k_n (N/m)",
        "largest stable dt (s)",
    );
    c.log_x = true;
    c.log_y = true;
    c.legend = Legend::Right;
    c.size = (1000, 520);
    for (k, &xi) in xis.iter().enumerate() {
        let rs: Vec<&Value> = sel("kn_xi", "verlet").into_iter().filter(|r| get(r, "xi") == xi).collect();
        c = c.series_in(
            &format!("verlet, ξ = {xi}: runs"),
            rs.iter().map(|r| (get(r, "kn_n_per_m"), get(r, "largest_stable_s"))).collect(),
            Style::LinePoints,
            k,
        );
        c = c.series_in(
            &format!("verlet, ξ = {xi}: estimate"),
            rs.iter().map(|r| (get(r, "kn_n_per_m"), get(r, "estimate_stable_s"))).collect(),
            Style::Dashed,
            k,
        );
    }
    let od: Vec<&Value> =
        sel("kn_xi", "overdamped").into_iter().filter(|r| get(r, "xi") == xis.first().copied().unwrap_or(0.3)).collect();
    let ko = xis.len();
    c = c.series_in(
        "overdamped: runs",
        od.iter().map(|r| (get(r, "kn_n_per_m"), get(r, "largest_stable_s"))).collect(),
        Style::LinePoints,
        ko,
    );
    c = c.series_in(
        "overdamped: estimate 2γ/(μk_n)",
        od.iter().map(|r| (get(r, "kn_n_per_m"), get(r, "estimate_stable_s"))).collect(),
        Style::Dashed,
        ko,
    );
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
    let kn0 = num(&s["params"]["kns"][kns.iter().position(|&k| k == 200.0).unwrap_or(0)]).unwrap_or(200.0);
    let at = |integ: &str| -> Vec<&Value> { sel("kn_xi", integ).into_iter().filter(|r| get(r, "kn_n_per_m") == kn0).collect() };
    let mut c = Chart::new(&format!("largest stable dt against ξ (k_n = {kn0} N/m)"), "damping ratio ξ (1)", "dt (s)");
    c.legend = Legend::Right;
    c.size = (1000, 460);
    let v = at("verlet");
    c = c.series_in("verlet: runs", v.iter().map(|r| (get(r, "xi"), get(r, "largest_stable_s"))).collect(), Style::LinePoints, 0);
    c = c.series_in(
        "verlet: stability estimate",
        v.iter().map(|r| (get(r, "xi"), get(r, "estimate_stable_s"))).collect(),
        Style::Dashed,
        0,
    );
    c = c.series_in(
        "verlet: chatter onset (negative root)",
        v.iter().map(|r| (get(r, "xi"), get(r, "estimate_chatter_s"))).collect(),
        Style::Dashed,
        3,
    );
    c = c.series_in(
        "old estimate √(m/k_n)",
        v.iter().map(|r| (get(r, "xi"), get(r, "old_estimate_s"))).collect(),
        Style::Dashed,
        5,
    );
    let o = at("overdamped");
    c = c.series_in(
        "overdamped: runs",
        o.iter().map(|r| (get(r, "xi"), get(r, "largest_stable_s"))).collect(),
        Style::LinePoints,
        1,
    );
    c = c.series_in(
        "overdamped: estimate",
        o.iter().map(|r| (get(r, "xi"), get(r, "estimate_stable_s"))).collect(),
        Style::Dashed,
        1,
    );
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
        let rs: Vec<&Value> = sel("chain_length", integ).into_iter().filter(|r| r["walls"].as_bool() == Some(walls)).collect();
        let w = if walls { "between walls" } else { "free" };
        c = c.series_in(
            &format!("{integ}, {w}: runs"),
            rs.iter().map(|r| (get(r, "spheres"), get(r, "largest_stable_s"))).collect(),
            Style::LinePoints,
            k,
        );
        c = c.series_in(
            &format!("{integ}, {w}: estimate"),
            rs.iter().map(|r| (get(r, "spheres"), get(r, "estimate_stable_s"))).collect(),
            Style::Dashed,
            k,
        );
    }
    c.log_x = true;
    figure(
        page,
        out,
        "dem_stability_chain.png",
        &c,
        "The highest mode of a chain of n rises from μ = 2 (a pair) to 4 (long chains), so the limit falls with n towards the long-chain value. A free pair's limit by runs lies far above its estimate: the unstable contact throws the spheres apart and drag takes the energy while they are apart, so only the speed bound stops it.",
    )?;

    let cell = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.3e}"));
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                esc(r["sweep"].as_str().unwrap_or("")),
                esc(r["integrator"].as_str().unwrap_or("")),
                r["spheres"].to_string(),
                if r["walls"].as_bool() == Some(true) { "walls".into() } else { "free".into() },
                format!("{}", get(r, "kn_n_per_m")),
                format!("{}", get(r, "xi")),
                cell(num(&r["largest_stable_s"])),
                cell(num(&r["smallest_unstable_s"])),
                esc(r["trip"].as_str().unwrap_or("")),
                cell(num(&r["estimate_stable_s"])),
                cell(num(&r["estimate_chatter_s"])),
                cell(num(&r["old_estimate_s"])),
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

    page.heading("The paper's scene at the LAMMPS boundaries");
    let lammps = |integ: &str, xi: f64, f: f64| -> &str {
        match (integ, (xi * 10.0).round() as i32, (f * 10.0).round() as i32) {
            ("verlet", 3, 10) => "clean",
            ("verlet", 7, 10) => "chatters (970/1000 by 8 ms, speeds 25× too high)",
            ("verlet", 3, 15) => "chatters",
            ("verlet", 3, 30) => "loses particles",
            _ => "—",
        }
    };
    let cases = s["scene_cases"].as_array().cloned().unwrap_or_default();
    let table: Vec<Vec<String>> = cases
        .iter()
        .map(|r| {
            let integ = r["integrator"].as_str().unwrap_or("");
            let (xi, f) = (get(r, "xi"), get(r, "dt_factor"));
            let trip = match (r["first_trip"].as_str(), r["first_trip_step"].as_u64()) {
                (Some(t), Some(st)) => format!(
                    "{t} at step {st}{}",
                    if r["ended_early"].as_bool() == Some(true) { " (ended: NaN or overlap)" } else { "" }
                ),
                _ => "clean".into(),
            };
            vec![
                esc(integ),
                format!("{xi}"),
                format!("{f}× = {:.2e} s", get(r, "dt_s")),
                format!("{}/{}", r["steps_done"], r["steps"]),
                esc(&trip),
                r["chattering_ever"].to_string(),
                format!("{:.3}", get(r, "max_speed_m_s")),
                format!("{}", r["final_metrics"]["largest_cluster"]),
                esc(lammps(integ, xi, f)),
            ]
        })
        .collect();
    page.para(&format!(
        "Runs of the paper's scene for {} steps of the paper's dt (the same physical time at every dt). A chatter or speed trip is recorded and the run goes on to see how far the chatter spreads; a NaN or an overlap ends it.",
        s["params"]["scene_steps"]
    ));
    page.table(
        &[
            "integrator",
            "ξ",
            "dt",
            "steps",
            "guard",
            "spheres that chattered",
            "max speed (m/s)",
            "largest cluster",
            "LAMMPS (issue #5)",
        ],
        &table,
    );
    Ok(())
}

// ---------------------------------------------------------------- speed

fn speed_section(page: &mut Page, out: &Path) -> Result<()> {
    page.heading("Speed");
    let missing = "<code>mrbench bench dem</code> has not been run (no DEM rows in <code>reports/bench/bench.json</code>): steps per second on the paper's scene at cutoffs of 4, 6, 8 diameters and all pairs, against LAMMPS, will show here.";
    if !super::bench_table(page, out, "dem", missing) {
        return Ok(());
    }
    scaling_chart(page, out)
}

/// Cost per step against N at the paper's density (`dem_bench.json`), log–log, beside the
/// line of slope 1 through the smallest size.
fn scaling_chart(page: &mut Page, out: &Path) -> Result<()> {
    let file = out.join("bench/dem_bench.json");
    let Some(b) = std::fs::read_to_string(&file)
        .ok()
        .and_then(|t| serde_json::from_str::<crate::dem::bench::DemBench>(&t).ok())
        .filter(|b| !b.scaling.is_empty())
    else {
        page.para("No scaling run yet (<code>reports/bench/dem_bench.json</code>, written by <code>mrbench bench dem</code>).");
        return Ok(());
    };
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

// ---------------------------------------------------------------- models

/// Scores below this are drawn at it on the log-scale score charts (their tables give them).
const SCORE_FLOOR: f64 = 1e-2;

/// A log–log chart of a model's cost (x) against its score, with the legend beside it.
/// A log–log chart of a cost (x) against a score (y), legend on the right.
fn score_chart(title: &str, cost: &str, score: &str, height: u32) -> Chart {
    let mut c = Chart::new(title, cost, score);
    c.log_x = true;
    c.log_y = true;
    c.legend = Legend::Right;
    c.size = (1000, height);
    c
}

fn models_section(page: &mut Page, out: &Path, study: Option<&Value>) -> Result<()> {
    page.heading("Model no more than the scene needs");
    let Some(s) = study else {
        page.para("Not run yet: <code>mrbench dem study</code> compares the overdamped integrator, cutoffs, all pairs and mutual dipoles against the seed-to-seed spread of velocity-Verlet runs.");
        return Ok(());
    };
    let runs = s["models"]["runs"].as_array().cloned().unwrap_or_default();
    let paper_dt = num(&s["paper_dt_s"]).unwrap_or(1.6e-8);
    let threshold = num(&s["models"]["threshold"]).unwrap_or(f64::NAN);
    page.para(&format!(
        "Each model runs the paper's scene from seed 1 for {} steps of the paper's dt ({:.3} ms; mutual-dipole runs {} steps: each step is an iterative solve); \
velocity Verlet at the paper's dt over seeds {} makes the spread σ of each compared metric (contacts per sphere, clusters, largest cluster, single spheres, P2, \
wall-to-wall fraction) at each sample time, floored at one sphere. Score: the largest |M − M<sub>ref</sub>|/σ over metrics and times, M<sub>ref</sub> the \
velocity-Verlet run from the same seed (for the demagnetised mutual model: the demagnetised fixed model). The other seeds scored the same way are the \
yardstick: <b>within the spread</b> means a score ≤ {threshold:.2}, the smallest score of a change of seed — the model moves the chains less than any other \
start does. Cost: dipole pair terms evaluated per simulated millisecond (load-independent; the wall times in the table are from a shared machine: {}).",
        s["params"]["model_steps"],
        num(&s["params"]["model_steps"]).unwrap_or(0.0) * paper_dt * 1e3,
        s["params"]["mutual_steps"],
        s["params"]["seeds"],
        esc(&super::machine())
    ));
    let get = |r: &Value, k: &str| num(&r[k]).unwrap_or(f64::NAN);
    let mut c = score_chart(
        "cost against accuracy of the model choices",
        "dipole pair evaluations per simulated ms (1)",
        "score max |M − M_ref|/σ (1)",
        520,
    );
    let (mut xmin, mut xmax) = (f64::INFINITY, 0.0f64);
    for (k, r) in runs.iter().enumerate() {
        let (x, y) = (get(r, "pair_evaluations_per_ms"), num(&r["score"]["max"]).unwrap_or(f64::NAN));
        if x.is_finite() && y.is_finite() {
            xmin = xmin.min(x);
            xmax = xmax.max(x);
            let stopped = if r["stopped"].is_string() { " (stopped: unstable)" } else { "" };
            c = c.series_in(
                &format!("{}{stopped}", r["spec"]["label"].as_str().unwrap_or("")),
                vec![(x, y.max(SCORE_FLOOR))],
                Style::Points,
                k,
            );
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
    let table: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![
                esc(r["spec"]["label"].as_str().unwrap_or("")),
                format!("{:.3e}", get(r, "dt_s")),
                r["steps_done"].to_string(),
                format!("{:.3e}", get(r, "pair_evaluations_per_ms")),
                format!("{:.1}", get(r, "wall_s_per_ms")),
                num(&r["score"]["max"]).map_or("—".into(), |z| format!("{z:.2}")),
                num(&r["score"]["rms"]).map_or("—".into(), |z| format!("{z:.2}")),
                match r["within_spread"].as_bool() {
                    Some(true) => "<span class=pass>yes</span>".into(),
                    Some(false) => "<span class=fail>no</span>".into(),
                    None => {
                        if r["spec"]["label"].as_str().is_some_and(|l| l.starts_with("verlet reference")) {
                            "(yardstick)".into()
                        } else {
                            "—".into()
                        }
                    }
                },
                esc(r["score"]["worst"].as_str().unwrap_or("")),
                num(&r["mutual_iterations_mean"]).map_or("".into(), |x| format!("{x:.1}")),
                esc(r["stopped"].as_str().unwrap_or("")),
            ]
        })
        .collect();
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
    let errs = s["models"]["cutoff_errors"].as_array().cloned().unwrap_or_default();
    if !errs.is_empty() {
        page.para("Dipole-force error of a cutoff against all pairs (rms and max over spheres of |F<sub>cut</sub> − F<sub>all</sub>|, over the touching-pair force F_touch = (3μ0/4π)·2m²/(2R)⁴); LAMMPS measured 1.4 %, 0.6 % and 0.26 % rms at 4, 6 and 8 diameters on the start configuration:");
        let t: Vec<Vec<String>> = errs
            .iter()
            .map(|e| {
                vec![
                    esc(e["configuration"].as_str().unwrap_or("")),
                    format!("{}", get(e, "cutoff_diameters")),
                    format!("{:.3} %", 100.0 * get(e, "rms_over_f_touch")),
                    format!("{:.3} %", 100.0 * get(e, "max_over_f_touch")),
                ]
            })
            .collect();
        page.table(&["configuration", "cutoff (diameters)", "rms / F_touch", "max / F_touch"], &t);
    }
    let mc = s["models"]["mutual_checks"].as_array().cloned().unwrap_or_default();
    if !mc.is_empty() {
        page.para("The mutual solve (relaxed Jacobi, ω = 0.5, tolerance 1e-6) on the start and the final configuration of the reference run:");
        let t: Vec<Vec<String>> = mc
            .iter()
            .map(|m| {
                vec![
                    esc(m["configuration"].as_str().unwrap_or("")),
                    if m["demagnetisation"].as_bool() == Some(true) { "sphere".into() } else { "none".into() },
                    if m["converged"].as_bool() == Some(true) { "yes".into() } else { "<b class=fail>no</b>".into() },
                    m["iterations"].to_string(),
                    num(&m["residual"]).map_or("—".into(), |x| format!("{x:.2e}")),
                    num(&m["max_moment_ratio"]).map_or("—".into(), |x| format!("{x:.3}")),
                ]
            })
            .collect();
        page.table(
            &["configuration", "demagnetisation", "converged", "iterations", "last relative change", "max |m| / fixed m"],
            &t,
        );
    }
    Ok(())
}

// ---------------------------------------------------------------- the whole 8 ms test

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
fn whole_test_section(page: &mut Page, out: &Path, dir: &Path) -> Result<()> {
    page.heading("The whole 8 ms test: wall time against accuracy");
    let file = dir.join("paper_8ms.json");
    let runs = match crate::dem::study::read_whole_test_runs(&file)? {
        Some(runs) => runs,
        None => {
            page.para("No whole-test runs recorded yet: <code>cargo run --release --example dem_paper_8ms</code> (with <code>SEEDS=6</code>, and <code>SEED</code> for the start) scores one model over the paper's 8 ms against the plain Verlet run from the same start and records it in <code>reports/dem/paper_8ms.json</code>.");
            return Ok(());
        }
    };
    page.para(&format!(
        "Each model runs the paper's scene for its 8 ms from a start (the seed of the random insertion) and is scored against the plain velocity-Verlet run \
from the same start, in units of the spread of six plain starts (as in the table above); it is <b>within the spread</b> when its score is at most the \
smallest score of a change of start (the threshold, about 2.5). The goals of issue #5: the whole test with chains matching in under 40 s by velocity \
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
            let of: Vec<&crate::dem::study::WholeTestRun> = runs.iter().filter(|r| r.model == *m).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The page builds where nothing has been run, and says what is missing.
    #[test]
    fn builds_without_study_or_bench_files() {
        let root = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(root.path().join("reference/dem")).unwrap();
        let here = Path::new(env!("CARGO_MANIFEST_DIR"));
        std::fs::copy(here.join("reference/dem/paper.toml"), root.path().join("reference/dem/paper.toml")).unwrap();
        let out = tempfile::tempdir().unwrap();
        let stamp = super::super::Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
        let mut page = Page::new("Particles", &stamp, &[]);
        build(&mut page, root.path(), out.path()).unwrap();
        let html = page.finish();
        for missing in [
            "final configuration is missing",
            "No metrics yet",
            "Not run yet",
            "has not been run",
            "No whole-test runs recorded yet",
        ] {
            assert!(html.contains(missing), "{missing}");
        }
        for png in ["dem_initial_xz.png", "dem_initial_xy.png", "dem_two_body_along.png", "dem_two_body_across.png"] {
            assert_eq!(&std::fs::read(out.path().join(png)).unwrap()[1..4], b"PNG", "{png}");
        }
    }

    /// Recorded whole-test runs come out as the chart and one table row per model and start.
    #[test]
    fn charts_the_recorded_whole_test_runs() {
        use crate::dem::study::{WholeTestRun, record_whole_test_run};
        let out = tempfile::tempdir().unwrap();
        let run = |model: &str, seed: u64, wall_s: f64, score: f64| WholeTestRun {
            model: model.into(),
            seed,
            steps: 500_000,
            wall_s,
            score: Some(score),
            threshold: 2.52,
            within_spread: score <= 2.52,
            worst: "wall-to-wall fraction at t = 6.8e-3 s".into(),
            date: "2026-12-15".into(),
            machine: "test".into(),
        };
        let file = out.path().join("dem/paper_8ms.json");
        record_whole_test_run(&file, run("verlet, far every 8", 1, 28.0, 0.64)).unwrap();
        record_whole_test_run(&file, run("heun 75×", 3, 4.2, 4.88)).unwrap();
        record_whole_test_run(&file, run("verlet, sphere 0 moved 1e-12 m", 3, 73.6, 4.7e-8)).unwrap();
        let stamp = super::super::Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
        let mut page = Page::new("Particles", &stamp, &[]);
        whole_test_section(&mut page, out.path(), &out.path().join("dem")).unwrap();
        let html = page.finish();
        assert!(html.contains("heun 75×") && html.contains("4.88") && html.contains("<span class=fail>no</span>"));
        assert!(html.contains("verlet, far every 8") && html.contains("0.64") && html.contains("<span class=pass>yes</span>"));
        // A score below the chart's floor keeps its value in the table.
        assert!(html.contains("<td>4.7e-8</td>") && html.contains("drawn at 0.01"), "{html}");
        // The summary counts the starts each model matched.
        // A run that stopped counts as outside, and its short wall time is not in the range.
        record_whole_test_run(&file, run("heun 75×", 1, 3.9, 2.2)).unwrap();
        let stopped = WholeTestRun { score: None, within_spread: false, ..run("heun 75×", 2, 0.5, 0.0) };
        record_whole_test_run(&file, stopped).unwrap();
        let mut page = Page::new("Particles", &stamp, &[]);
        whole_test_section(&mut page, out.path(), &out.path().join("dem")).unwrap();
        let html = page.finish();
        assert!(html.contains("<td>heun 75×</td><td>1 of 3</td><td>1</td><td>2, 3</td><td>3.9–4.2</td>"), "{html}");
        assert_eq!(&std::fs::read(out.path().join("dem_whole_test.png")).unwrap()[1..4], b"PNG");
    }
}
