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
//! [`crate::dem::study::WholeTestRun`], one per model and start). Each file is read as the
//! struct that wrote it ([`Study`], [`DemBench`], [`WholeTestRun`], [`Metrics`] rows), so a
//! renamed field is a compile error here, not an empty chart. A missing file is said on the
//! page, and so is one that does not parse, with serde's message.

use super::html::{Page, esc};
use super::plot::{Chart, Disc, Figure, Legend, Series, SphereMap, Style};
use super::{figure, when};
use crate::dem::analysis::{self, Metrics};
use crate::dem::bench::DemBench;
use crate::dem::model::contact_law::ContactLaw;
use crate::dem::model::magnetization::{Demagnetisation, Linear, Sphere, Tanh};
use crate::dem::model::particles::{Faces, Particles, SimBox};
use crate::dem::scene::Scene;
use crate::dem::study::{ModelRun, Score, StabilityRow, Study, WholeTestRun};
use crate::dem::system::mutual::MutualParams;
use crate::dem::system::{DipoleModel, ForceTerms, Interactions, System};
use crate::error::Result;
use crate::units::MU0;
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;

/// A record the page reads: no file, the struct that wrote it, or a file that is not one
/// (with the note that says which file and what serde found).
enum Record<T> {
    Missing,
    Read(T),
    Bad(String),
}

impl<T> Record<T> {
    /// The note on a file at `path` that is not `what`, with the reason.
    fn bad(path: &Path, what: &str, why: impl std::fmt::Display) -> Self {
        Record::Bad(format!(
            "<b class=fail><code>{}</code> is not {what} this version reads:</b> {}. Run again the command that writes it.",
            esc(&path.display().to_string()),
            esc(&why.to_string())
        ))
    }

    /// What a reader found at `path`: `Ok(None)` where there is no file.
    fn of<E: std::fmt::Display>(found: std::result::Result<Option<T>, E>, path: &Path, what: &str) -> Self {
        match found {
            Ok(Some(t)) => Record::Read(t),
            Ok(None) => Record::Missing,
            Err(e) => Record::bad(path, what, e),
        }
    }

    fn get(&self) -> Option<&T> {
        match self {
            Record::Read(t) => Some(t),
            _ => None,
        }
    }

    /// The record, or a paragraph on `page` that says why there is none: `missing` where
    /// there is no file, the note where the file does not parse.
    fn or_say(&self, page: &mut Page, missing: &str) -> Option<&T> {
        match self {
            Record::Read(t) => Some(t),
            Record::Missing => {
                page.para(missing);
                None
            }
            Record::Bad(note) => {
                page.para(note);
                None
            }
        }
    }
}

/// Reads the JSON file at `path` as `T` (`what` names it in the note when it does not parse).
/// The text is kept for the rest of the program: the study's rows borrow their `&'static str`
/// fields (sweep, integrator, configuration) from it; it is one file of some tens of kB.
fn read_json<T: Deserialize<'static>>(path: &Path, what: &str) -> Record<T> {
    let found = match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(Box::leak(text.into_boxed_str())).map(Some).map_err(|e| e.to_string()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e.to_string()),
    };
    Record::of(found, path, what)
}

/// The CSV file at `path`, `None` where there is none.
fn open_csv(path: &Path) -> csv::Result<Option<csv::Reader<std::fs::File>>> {
    match csv::Reader::from_path(path) {
        Ok(r) => Ok(Some(r)),
        Err(e) if matches!(e.kind(), csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::NotFound) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Reads the CSV file at `path` as rows of `R` (`what` names it in the note).
fn read_csv<R: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Record<Vec<R>> {
    let found = open_csv(path).and_then(|r| r.map(|mut r| r.deserialize().collect()).transpose());
    Record::of(found, path, what)
}

pub fn build(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    let scene = Scene::read(&root.join("reference/dem/paper.toml"))?;
    let dir = out.join("dem");
    let study_file = dir.join("study.json");
    let study: Record<Study> = read_json(&study_file, "a study (dem::study::Study)");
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
        match &study {
            Record::Read(_) => format!("written {}", when(&study_file)),
            Record::Missing => "not there yet: run <code>mrbench dem study</code>".into(),
            Record::Bad(_) => format!("written {}, but not readable: the sections below say why", when(&study_file)),
        }
    ));
    configurations(page, out, &scene, &dir, study.get())?;
    metrics_section(page, root, out, &dir)?;
    two_body(page, out)?;
    stability_section(page, out, &study)?;
    if let Some(s) = study.get() {
        scene_cases_section(page, s);
    }
    speed_section(page, out)?;
    models_section(page, out, &study)?;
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

/// A row of `configuration_final.csv`, the columns of [`crate::dem::study::configuration_csv`].
#[derive(Deserialize)]
struct ConfigRow {
    x_m: f64,
    y_m: f64,
    z_m: f64,
    radius_m: f64,
    cluster: usize,
}

fn read_config(path: &Path) -> Record<Config> {
    match read_csv::<ConfigRow>(path, "a configuration (x_m, y_m, z_m, radius_m, cluster)") {
        Record::Read(rows) => {
            let pos: Vec<[f64; 3]> = rows.iter().map(|r| [r.x_m, r.y_m, r.z_m]).collect();
            let rad: Vec<f64> = rows.iter().map(|r| r.radius_m).collect();
            let cluster = rows.iter().map(|r| r.cluster).collect();
            Record::Read(Config { p: Particles::new(&pos, &rad, 7800.0), cluster })
        }
        Record::Missing => Record::Missing,
        Record::Bad(note) => Record::Bad(note),
    }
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

fn configurations(page: &mut Page, out: &Path, scene: &Scene, dir: &Path, study: Option<&Study>) -> Result<()> {
    page.heading("Configurations");
    let p0 = scene.particles()?;
    let c0 = config_of(p0, &scene.sbox, scene.contact_gap);
    projections(page, out, &scene.sbox, &c0, "initial", "start (random insertion, seed 1)")?;
    let final_file = dir.join("configuration_final.csv");
    let missing = format!(
        "The final configuration is missing (<code>{}</code>): run <code>mrbench dem study</code>.",
        esc(&final_file.display().to_string())
    );
    if let Some(c) = read_config(&final_file).or_say(page, &missing) {
        let what = match study.map(|s| s.params.model_steps) {
            Some(n) => format!("after {n} verlet steps ({:.3} ms, seed 1)", n as f64 * scene.dt * 1e3),
            None => "end of the reference run".into(),
        };
        projections(page, out, &scene.sbox, c, "final", &what)?;
    }
    Ok(())
}

// ---------------------------------------------------------------- metrics against time

/// Chain metrics against time per model: (model, its samples).
type ModelSeries = Vec<(String, Vec<Metrics>)>;

/// The series of `model_series.csv` (model, then [`Metrics`] columns), in file order.
fn read_model_series(path: &Path) -> Record<ModelSeries> {
    let read = || -> std::result::Result<Option<ModelSeries>, String> {
        let Some(mut r) = open_csv(path).map_err(|e| e.to_string())? else { return Ok(None) };
        let headers = r.headers().map_err(|e| e.to_string())?.clone();
        let rest: csv::StringRecord = headers.iter().skip(1).collect();
        let mut out: ModelSeries = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| e.to_string())?;
            let line = rec.position().map_or(0, |p| p.line());
            let model = rec.get(0).unwrap_or("").to_string();
            let row: csv::StringRecord = rec.iter().skip(1).collect();
            let m: Metrics = row.deserialize(Some(&rest)).map_err(|e| format!("line {line}: {e}"))?;
            match out.last_mut() {
                Some((name, v)) if *name == model => v.push(m),
                _ => out.push((model, vec![m])),
            }
        }
        Ok(Some(out))
    };
    Record::of(read(), path, "a list of chain metrics per model (model, then dem::analysis::Metrics)")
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
    let series = match read_model_series(&file) {
        Record::Read(series) => series,
        Record::Missing => Vec::new(),
        Record::Bad(note) => {
            page.para(&note);
            Vec::new()
        }
    };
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

/// A quantity of a stability row, for an axis.
type RowValue = fn(&StabilityRow) -> f64;

/// The points (x, y) of `rows`.
fn points(rows: &[&StabilityRow], x: RowValue, y: RowValue) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (x(r), y(r))).collect()
}

fn stability_section(page: &mut Page, out: &Path, study: &Record<Study>) -> Result<()> {
    page.heading("Stability: the largest stable time step");
    let Some(s) = study.or_say(
        page,
        "Not run yet: <code>mrbench dem study</code> finds the largest stable dt by runs and writes <code>reports/dem/study.json</code>.",
    ) else {
        return Ok(());
    };
    let rows = &s.stability;
    let paper_dt = s.paper_dt_s;
    page.para(&format!(
        "Found by runs: bisection on dt with runs of {} steps, stable meaning the guard does not trip (NaN, overlap > {:?} R, speed > {:.2} m/s = {:?}·F_touch/(6πμR), chatter: a contact force flipping sign on {} consecutive steps), \
on straight chains of touching spheres along the field kicked by seeded velocities of the drift speed F_touch/(6πμR) = {:.3} m/s. \
Estimates (dashed): the linear analysis of the chain's highest mode in <code>dem::integrate::ModeLimits</code> — velocity Verlet stable for \
h &lt; 4/(λ + √(λ² + 4ω²)), overdamped for h &lt; 2γ/(μk<sub>n</sub>).",
        s.params.probe_steps,
        s.guard_max_overlap_r,
        s.guard_speed_bound_m_s,
        s.params.speed_bound,
        s.guard_chatter_steps,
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
                esc(r.sweep),
                esc(r.integrator),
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

// ---------------------------------------------------------------- the paper's scene

/// The study's runs of the paper's scene, beside what LAMMPS did at the same settings.
fn scene_cases_section(page: &mut Page, s: &Study) {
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
    let table: Vec<Vec<String>> = s
        .scene_cases
        .iter()
        .map(|r| {
            let trip = match (r.first_trip, r.first_trip_step) {
                (Some(t), Some(st)) => {
                    format!("{} at step {st}{}", t.name(), if r.ended_early { " (ended: NaN or overlap)" } else { "" })
                }
                _ => "clean".into(),
            };
            vec![
                esc(r.integrator),
                format!("{}", r.xi),
                format!("{}× = {:.2e} s", r.dt_factor, r.dt_s),
                format!("{}/{}", r.steps_done, r.steps),
                esc(&trip),
                r.chattering_ever.to_string(),
                format!("{:.3}", r.max_speed_m_s),
                format!("{}", r.final_metrics.largest_cluster),
                esc(lammps(r.integrator, r.xi, r.dt_factor)),
            ]
        })
        .collect();
    page.para(&format!(
        "Runs of the paper's scene for {} steps of the paper's dt (the same physical time at every dt). A chatter or speed trip is recorded and the run goes on to see how far the chatter spreads; a NaN or an overlap ends it.",
        s.params.scene_steps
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
    let missing = "No scaling run yet (<code>reports/bench/dem_bench.json</code>, written by <code>mrbench bench dem</code>).";
    let bench: Record<DemBench> = read_json(&file, "a DEM bench record (dem::bench::DemBench)");
    let Some(b) = bench.or_say(page, missing) else { return Ok(()) };
    if b.scaling.is_empty() {
        page.para(missing);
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

fn models_section(page: &mut Page, out: &Path, study: &Record<Study>) -> Result<()> {
    page.heading("Model no more than the scene needs");
    let Some(s) = study.or_say(
        page,
        "Not run yet: <code>mrbench dem study</code> compares the overdamped integrator, cutoffs, all pairs and mutual dipoles against the seed-to-seed spread of velocity-Verlet runs.",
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
        esc(&super::machine())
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
                    esc(e.configuration),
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
                    esc(m.configuration),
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
    let record: Record<Vec<WholeTestRun>> = read_json(&file, "a list of whole-test runs (dem::study::WholeTestRun)");
    let Some(runs) = record.or_say(
        page,
        "No whole-test runs recorded yet: <code>cargo run --release --example dem_paper_8ms</code> (with <code>SEEDS=6</code>, and <code>SEED</code> for the start) scores one model over the paper's 8 ms against the plain Verlet run from the same start and records it in <code>reports/dem/paper_8ms.json</code>.",
    ) else {
        return Ok(());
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The page builds where nothing has been run, and says what is missing.
    #[test]
    fn builds_without_study_or_bench_files() {
        let (root, out) = scene_root();
        let html = page_of(root.path(), out.path());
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

    /// A project root holding the paper's scene, and an empty report folder.
    fn scene_root() -> (tempfile::TempDir, tempfile::TempDir) {
        let root = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(root.path().join("reference/dem")).unwrap();
        let here = Path::new(env!("CARGO_MANIFEST_DIR"));
        std::fs::copy(here.join("reference/dem/paper.toml"), root.path().join("reference/dem/paper.toml")).unwrap();
        (root, tempfile::tempdir().unwrap())
    }

    fn page_of(root: &Path, out: &Path) -> String {
        let stamp = super::super::Stamp { date: "today".into(), revision: "r".into(), machine: "m".into() };
        let mut page = Page::new("Particles", &stamp, &[]);
        build(&mut page, root, out).unwrap();
        page.finish()
    }

    /// A study of one stability row and one scored model run, as `mrbench dem study` writes it.
    fn small_study(scene: &Scene) -> Study {
        use crate::dem::study::{Material, ModelSpec, Models, StudyParams};
        let run = ModelRun {
            spec: ModelSpec::verlet("overdamped, 7× dt".into(), scene, 1, 100),
            dt_s: 1.12e-7,
            steps_done: 100,
            wall_s: 0.5,
            wall_s_per_ms: 3.0,
            stopped: None,
            series: Vec::new(),
            pair_evaluations_per_ms: 4.5e9,
            against: Some("verlet reference, seed 1".into()),
            score: Some(Score { max: 0.77, rms: 0.31, worst: "P2 at t = 1e-6 s".into(), samples: 4 }),
            within_spread: Some(true),
            mutual_iterations_mean: None,
            substeps: None,
            final_state: None,
            initial_state: None,
        };
        let row = StabilityRow {
            sweep: "kn_xi",
            spheres: 16,
            walls: true,
            kn_n_per_m: 200.0,
            xi: 0.3,
            integrator: "verlet",
            largest_stable_s: 2.608e-8,
            smallest_unstable_s: Some(2.675e-8),
            trip: Some(crate::dem::integrate::Trip::Chatter),
            estimate_stable_s: 2.6e-8,
            estimate_chatter_s: 1.7e-8,
            old_estimate_s: 5.0e-8,
            runs: 6,
            message: None,
        };
        Study {
            scene: "paper.toml".into(),
            params: StudyParams::quick(),
            material: Material::of(scene),
            guard_speed_bound_m_s: 3.02,
            guard_chatter_steps: 8,
            guard_max_overlap_r: 0.1,
            paper_dt_s: scene.dt,
            stability: vec![row],
            scene_cases: Vec::new(),
            models: Models {
                runs: vec![run],
                cutoff_errors: Vec::new(),
                mutual_checks: Vec::new(),
                threshold: 1.99,
                spread_final: Vec::new(),
            },
            wall_s: 1.0,
        }
    }

    /// The page reads `study.json` as the [`Study`] that wrote it.
    #[test]
    fn reads_the_study_as_written() {
        let (root, out) = scene_root();
        let scene = Scene::read(&root.path().join("reference/dem/paper.toml")).unwrap();
        std::fs::create_dir_all(out.path().join("dem")).unwrap();
        let json = serde_json::to_vec_pretty(&small_study(&scene)).unwrap();
        std::fs::write(out.path().join("dem/study.json"), json).unwrap();
        let html = page_of(root.path(), out.path());
        assert!(!html.contains("Not run yet"), "{html}");
        assert!(html.contains("<td>kn_xi</td><td>verlet</td><td>16</td><td>walls</td><td>200</td><td>0.3</td>"), "{html}");
        assert!(html.contains("<td>overdamped, 7× dt</td>") && html.contains("<td>0.77</td><td>0.31</td>"));
        assert!(html.contains("score ≤ 1.99") && html.contains("over seeds [1,2,3]"));
        assert!(html.contains("overlap > 0.1 R") && html.contains("= 10.0·F_touch"));
    }

    /// A record that does not parse as its struct is said where its section would be, with
    /// the file and serde's message; the rest of the page is built.
    #[test]
    fn a_record_that_does_not_parse_is_named_with_the_reason() {
        let (root, out) = scene_root();
        let dem = out.path().join("dem");
        std::fs::create_dir_all(&dem).unwrap();
        std::fs::create_dir_all(out.path().join("bench")).unwrap();
        std::fs::write(dem.join("study.json"), r#"{"scene": "paper.toml", "params": 3}"#).unwrap();
        std::fs::write(dem.join("paper_8ms.json"), r#"[{"model": "heun"}]"#).unwrap();
        std::fs::write(dem.join("model_series.csv"), "model,step\nverlet,x\n").unwrap();
        std::fs::write(out.path().join("bench/bench.json"), r#"[{"family": "dem", "task": "dem step"}]"#).unwrap();
        std::fs::write(out.path().join("bench/dem_bench.json"), "{").unwrap();
        let html = page_of(root.path(), out.path());
        let said = |file: &str, why: &str| {
            let at = html.find(&format!("{file}</code> is not ")).unwrap_or_else(|| panic!("{file}: {html}"));
            assert!(html[at..].split("</p>").next().unwrap().contains(why), "{file}: {why}: {html}");
        };
        said("study.json", "invalid type: integer `3`, expected struct StudyParams");
        said("paper_8ms.json", "missing field `seed`");
        said("model_series.csv", "line 2");
        said("dem_bench.json", "EOF while parsing");
        assert_eq!(html.matches("study.json</code> is not a study").count(), 2, "stability and models");
        assert!(html.contains("but not readable: the sections below say why"));
        assert!(html.contains("Two bodies: mutual against fixed dipoles"));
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
