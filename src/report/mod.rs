//! The HTML report: `reports/index.html` (overview and the check table) and one page per
//! family, self-contained (inline CSS, inline SVG plots, each plot also as a PNG beside the
//! page), stamped with the date, the git revision and the machine.

pub mod bench_rows;
mod dem_data;
pub mod dem_page;
mod field_data;
mod field_page;
pub mod fillers;
mod flow_data;
mod flow_page;
mod flow_race;
pub mod html;
pub mod plot;
pub mod valve_page;

use crate::check::{CheckReport, Row};
use crate::error::Result;
use crate::io::write_atomic;
use crate::mesh::{ElementKind, Mesh, ReadOptions, read_msh};
use html::{Page, esc};
use plot::{Chart, Figure, LengthUnit, MeshColour, MeshMap, Style};
use std::path::{Path, PathBuf};

/// Points of a curve in a page's data, (x, y).
pub type Curve = Vec<(f64, f64)>;

/// Where and on what the report was made.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stamp {
    pub date: String,
    pub revision: String,
    pub machine: String,
}

impl Stamp {
    pub fn now(root: &Path) -> Stamp {
        let git = |args: &[&str]| {
            std::process::Command::new("git")
                .args(args)
                .current_dir(root)
                .output()
                .ok()
                .filter(|o| o.status.success())
                .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        };
        let revision = match git(&["rev-parse", "--short=12", "HEAD"]) {
            Some(r) => {
                let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
                if dirty { format!("{r} (with uncommitted changes)") } else { r }
            }
            None => "unknown (not a git checkout)".into(),
        };
        Stamp { date: chrono::Utc::now().format("%Y-%m-%d %H:%M UTC").to_string(), revision, machine: machine() }
    }
}

/// "host, N threads, CPU model".
pub fn machine() -> String {
    let host = std::fs::read_to_string("/etc/hostname").map(|s| s.trim().to_string()).unwrap_or_else(|_| "unknown host".into());
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("{host}, {threads} threads, {cpu}")
}

/// Builds the report under `out` from the project at `root`; returns the index path.
pub fn build(root: &Path, out: &Path, check: &CheckReport) -> Result<PathBuf> {
    let folder = crate::run_folder::RunFolder::begin(out, "report")?;
    let stamp = Stamp::now(root);
    let pages = [
        ("index.html", "Overview"),
        ("mesh.html", "Meshes"),
        ("field.html", "Field"),
        ("flow.html", "Flow"),
        ("dem.html", "Particles"),
        ("valve/index.html", "Valve (mrbench valve)"),
    ];
    let nav: Vec<(&str, &str)> = pages.to_vec();

    let mut index = Page::new("mrbench report", &stamp, &nav);
    index.para("mrbench holds MR-fluid models — magnetic field, valve flow, particle chains — against exact solutions, established codes (gmsh, GetDP, LAMMPS) and measurements, and reports accuracy, cost and where each model breaks.");
    conclusions(&mut index, out, check);
    check_section(&mut index, check);
    write_atomic(&out.join("index.html"), index.finish().as_bytes())?;

    let mut mesh = Page::new("Meshes", &stamp, &nav);
    mesh_page(&mut mesh, root, out)?;
    write_atomic(&out.join("mesh.html"), mesh.finish().as_bytes())?;

    let mut flow = Page::new("Flow", &stamp, &nav);
    flow_page::build(&mut flow, root, out)?;
    flow.heading("Checks");
    flow.check_table(&check.rows.iter().filter(|r| r.family.name() == "flow").collect::<Vec<_>>());
    write_atomic(&out.join("flow.html"), flow.finish().as_bytes())?;

    let mut field = Page::new("Field", &stamp, &nav);
    field_page::build(&mut field, root, out)?;
    field.heading("Checks");
    field.check_table(&check.rows.iter().filter(|r| r.family.name() == "field").collect::<Vec<_>>());
    write_atomic(&out.join("field.html"), field.finish().as_bytes())?;

    let mut dem = Page::new("Particles", &stamp, &nav);
    dem_page::build(&mut dem, root, out)?;
    dem.heading("Checks");
    let rows: Vec<&Row> = check.rows.iter().filter(|r| r.family.name() == "dem").collect();
    if rows.is_empty() {
        dem.para(
            "No DEM checks are registered in this build; the physics tests are in <code>tests/models/dem_physics.rs</code>.",
        );
    } else {
        dem.check_table(&rows);
    }
    write_atomic(&out.join("dem.html"), dem.finish().as_bytes())?;
    folder.finish()?;
    Ok(out.join("index.html"))
}

/// A warning on `page` when the files `command` wrote into `dir` are not of one complete run
/// ([`crate::run_folder`]); nothing when they are or when the command never wrote there.
pub(crate) fn run_folder_warning(page: &mut Page, dir: &Path, command: &str) {
    if !dir.exists() {
        return;
    }
    if let Some(problem) = crate::run_folder::status(dir, command).problem(dir, command) {
        page.para(&format!("<b class=fail>Not one complete run:</b> {}.", esc(&problem)));
    }
}

/// Shows `plot` on `page` (inline SVG, captioned) and writes it as the PNG `out/name` the
/// figure links to: the one way every page draws.
pub(crate) fn figure(page: &mut Page, out: &Path, name: &str, plot: &impl Figure, caption: &str) -> Result<()> {
    page.figure(&plot.svg()?, name, caption);
    plot.png(&out.join(name))
}

/// When `path` was last written, for a caption.
pub(crate) fn when(path: &Path) -> String {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .map(|t| chrono::DateTime::<chrono::Utc>::from(t).format("%Y-%m-%d %H:%M UTC").to_string())
        .unwrap_or_default()
}

/// The rows of one `mrbench bench` family from `OUT/bench/bench.json` as a table (rows written
/// before they carried their family are recognised by their task's first word); `missing` is
/// said instead when there are none, and the reason when the file cannot be read.
pub(crate) fn bench_table(page: &mut Page, out: &Path, family: &str, missing: &str) -> BenchTable {
    let file = out.join("bench/bench.json");
    let rows: Vec<bench_rows::BenchRow> = match bench_rows::read(&file) {
        Ok(rows) => rows.unwrap_or_default().into_iter().filter(|r| r.family() == family).collect(),
        Err(e) => {
            page.para(&format!("{} ({})", missing, esc(&e.to_string())));
            return BenchTable::Unreadable;
        }
    };
    if rows.is_empty() {
        page.para(missing);
        return BenchTable::NoRows;
    }
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".into(), f);
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                esc(&r.task),
                esc(&r.input),
                r.size.to_string(),
                format!("{:.4e}", r.mrbench_s),
                r.external.as_deref().map_or("—".into(), esc),
                opt(r.external_s, &|x| format!("{x:.4e}")),
                opt(r.speedup, &|x| format!("{x:.1}×")),
            ]
        })
        .collect();
    page.para(&format!("From <code>mrbench bench {family}</code> ({}, this machine):", when(&file)));
    page.table(&["task", "input", "size", "mrbench (s)", "external", "external (s)", "ratio"], &table);
    BenchTable::Rows
}

/// What [`bench_table`] found in `bench.json` for its family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BenchTable {
    Rows,
    /// No such file, or no row of the family: the bench has not been run for it.
    NoRows,
    /// The file is there but is not a list of rows (said on the page).
    Unreadable,
}

/// The front page's headline: the valve run's conclusion in words (from `OUT/valve/conclusion.json`,
/// which `mrbench valve` writes), then per family what the gate found and what the speed runs
/// measured (`OUT/bench/bench.json`).
fn conclusions(page: &mut Page, out: &Path, check: &CheckReport) {
    page.heading("What mrbench concluded");
    let file = out.join("valve/conclusion.json");
    match std::fs::read_to_string(&file).map(|t| serde_json::from_str::<Vec<String>>(&t)) {
        Ok(Ok(lines)) => {
            page.para(&format!(
                "<b>The valve</b> (<a href=\"valve/index.html\">its page</a>, <code>mrbench valve</code>, {}):",
                when(&file)
            ));
            run_folder_warning(page, &out.join("valve"), "valve");
            page.list(&lines.iter().map(|l| esc(l)).collect::<Vec<_>>());
        }
        Ok(Err(e)) => page.para(&format!(
            "<b>The valve</b>: <code>{}</code> is not a list of sentences ({}).",
            esc(&file.display().to_string()),
            esc(&e.to_string())
        )),
        Err(_) => page.para(&format!(
            "<b>The valve</b>: {}",
            fillers::Filler::Valve.sentence(
                &file.display().to_string(),
                "which model this valve needs, at what cost, and how far the paper's model is from it, in words"
            )
        )),
    }
    let bench = bench_rows::read(&out.join("bench/bench.json")).ok().flatten().unwrap_or_default();
    let mut rows: Vec<String> = Vec::new();
    for family in ["mesh", "field", "flow", "valve", "dem"] {
        let ours: Vec<&Row> = check.rows.iter().filter(|r| r.family.name() == family).collect();
        let failing = ours.iter().filter(|r| !r.pass).count();
        let closest = ours.iter().max_by(|a, b| a.used().total_cmp(&b.used())).map_or("—".into(), |r| {
            let used = r.used();
            let used = if used >= 0.01 { format!("{used:.3}") } else { format!("{used:.1e}") };
            format!("{} {} ({used} of what it allows)", esc(&r.case), esc(&r.quantity))
        });
        let ratios: Vec<f64> = bench.iter().filter(|r| r.family() == family).filter_map(|r| r.speedup).collect();
        let speed = if ratios.is_empty() {
            match fillers::Filler::bench(family) {
                Some(f) => format!("not measured here: <code>{}</code>, {}", f.command(), f.duration()),
                None => "not measured here".into(),
            }
        } else {
            let (lo, hi) = ratios.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
            match ratios.len() {
                1 => format!("{lo:.1}× faster (1 task)"),
                n => format!("{lo:.1}–{hi:.1}× faster over {n} tasks"),
            }
        };
        let verdict = if failing == 0 {
            "<span class=pass>all pass</span>".to_string()
        } else {
            format!("<span class=fail>{failing} FAIL</span>")
        };
        rows.push(format!(
            "<b>{family}</b>: {} quantities checked, {}: {verdict}; the closest to its limit is {closest}. Speed against the external code: {speed}.",
            ours.len(),
            against(&ours)
        ));
    }
    page.list(&rows);
}

/// What a family's rows are checked against, in words: "12 against exact solutions and 30
/// against GetDP's records".
fn against(rows: &[&Row]) -> String {
    let mut kinds: Vec<(String, usize)> = Vec::new();
    for r in rows {
        let what = match &r.source {
            crate::check::Source::Exact => "exact solutions".to_string(),
            crate::check::Source::Record(id) => match id.split('/').next().unwrap_or("") {
                "getdp" => "GetDP's records".into(),
                "gmsh" => "gmsh's records".into(),
                "lammps" => "LAMMPS' records".into(),
                "data" => "measured data".into(),
                other => format!("{other} records"),
            },
            crate::check::Source::Live(p) => format!("live {p} runs"),
        };
        match kinds.iter_mut().find(|(k, _)| *k == what) {
            Some((_, n)) => *n += 1,
            None => kinds.push((what, 1)),
        }
    }
    let parts: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} against {k}")).collect();
    match parts.len() {
        0 => "none".into(),
        1 => parts[0].clone(),
        n => format!("{} and {}", parts[..n - 1].join(", "), parts[n - 1]),
    }
}

fn check_section(page: &mut Page, check: &CheckReport) {
    page.heading("Accuracy gate");
    let verdict = if check.passed() { "all checks pass" } else { "some checks FAIL" };
    let mut cases: Vec<&str> = check.rows.iter().map(|r| r.case.as_str()).collect();
    cases.dedup();
    page.para(&format!(
        "{} quantities in {} cases: {verdict} ({} failing). The report runs the quick variant of the DEM chain case (compared at two early steps, not at the last three dumps of the full run), so <code>mrbench check</code>, which writes the same table to <code>reports/check/check.json</code>, counts more quantities of that case; the notes below say which. One table per family (click to open):",
        check.rows.len(),
        cases.len(),
        check.failures()
    ));
    for family in ["mesh", "field", "flow", "valve", "dem"] {
        let rows: Vec<&Row> = check.rows.iter().filter(|r| r.family.name() == family).collect();
        if rows.is_empty() {
            continue;
        }
        let failing = rows.iter().filter(|r| !r.pass).count();
        page.raw(&format!(
            "<details{}><summary>{family}: {} quantities, {}</summary>\n",
            if failing > 0 { " open" } else { "" },
            rows.len(),
            if failing == 0 { "all pass".to_string() } else { format!("{failing} FAIL") }
        ));
        page.check_table(&rows);
        page.raw("</details>\n");
    }
    for e in &check.errors {
        page.para(&format!("<b class=fail>case {} could not run:</b> {}", esc(&e.case), esc(&e.message)));
    }
    if !check.notes.is_empty() {
        page.raw(&format!("<details><summary>What the cases say about their runs ({} notes)</summary>\n", check.notes.len()));
        page.list(&check.notes.iter().map(|n| esc(n)).collect::<Vec<_>>());
        page.raw("</details>\n");
    }
}

fn mesh_page(page: &mut Page, root: &Path, out: &Path) -> Result<()> {
    page.para("The committed gmsh meshes (<code>gmsh/*.geo</code> with the <code>.msh</code> gmsh 4.8.4 made from them), as mrbench reads them.");
    for (name, zoom) in [("valve", Some([-8e-3, 8e-3, -8e-3, 8e-3])), ("square", None)] {
        let rel = format!("gmsh/{name}.msh");
        let mesh = read_msh(&root.join(&rel), ReadOptions::default())?;
        page.heading(&rel);
        info_table(page, &mesh);
        let tri = mesh.triangles().map_err(crate::Error::Usage)?;
        let regions = MeshMap {
            mesh: &mesh,
            block: tri,
            title: format!("{name}: regions"),
            colour: MeshColour::Regions,
            view: None,
            edges: name == "square",
            width: 900,
            unit: LengthUnit::Metre,
        };
        figure(page, out, &format!("mesh_{name}_regions.png"), &regions, "Physical groups of the 2D elements.")?;
        let size: Vec<f64> = (0..tri.len()).map(|e| (2.0 * mesh.element_measure(tri, e)).sqrt()).collect();
        if let Some(v) = zoom {
            let m = MeshMap {
                mesh: &mesh,
                block: tri,
                title: format!("{name}: element size near the gap"),
                colour: MeshColour::Scalar { values: &size, label: "h = √(2A) (m)", log: true },
                view: Some(v),
                edges: true,
                width: 900,
                unit: LengthUnit::Metre,
            };
            figure(
                page,
                out,
                &format!("mesh_{name}_size.png"),
                &m,
                "Element size h = √(2·area), log colour scale, around the pole gap.",
            )?;
        }
        let mut sorted = size.clone();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len() as f64;
        let cdf: Vec<(f64, f64)> = sorted.iter().enumerate().map(|(i, &h)| (h, (i + 1) as f64 / n)).collect();
        let mut c = Chart::new(
            &format!("{name}: distribution of element sizes"),
            "element size h = √(2A) (m)",
            "fraction of elements with size ≤ h (1)",
        )
        .series(&format!("{} triangles", tri.len()), cdf, Style::Line);
        c.log_x = true;
        figure(page, out, &format!("mesh_{name}_sizes.png"), &c, "Cumulative distribution of element sizes.")?;
    }
    Ok(())
}

fn info_table(page: &mut Page, mesh: &Mesh) {
    let counts: Vec<String> = mesh.element_counts().iter().map(|(k, n)| format!("{n} {k}")).collect();
    page.para(&format!(
        "MSH {} {}, {} nodes, elements: {}.",
        esc(&mesh.format.version),
        if mesh.format.binary { "binary" } else { "ASCII" },
        mesh.nodes.len(),
        counts.join(", ")
    ));
    let rows: Vec<Vec<String>> = mesh
        .group_summaries()
        .iter()
        .map(|g| {
            let unit = match g.dim {
                1 => "m",
                2 => "m²",
                _ => "",
            };
            vec![
                esc(g.name.as_deref().unwrap_or("")),
                g.tag.to_string(),
                g.dim.to_string(),
                g.elements.to_string(),
                if g.dim == 0 { "—".into() } else { format!("{:.6e} {unit}", g.measure) },
            ]
        })
        .collect();
    page.table(&["region", "tag", "dim", "elements", "length or area"], &rows);
    let _ = ElementKind::Tri3;
}
