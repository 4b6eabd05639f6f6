//! Chain metrics against time: the study's runs per model (the seeds of the reference as a
//! band), and LAMMPS runs of the same scene where their metrics are in `reference/lammps/`.

use super::{Record, open_csv};
use crate::dem::analysis::Metrics;
use crate::error::Result;
use crate::report::figure;
use crate::report::fillers::Filler;
use crate::report::html::Page;
use crate::report::plot::{Chart, Legend, Series, Style};
use std::path::Path;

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

pub(super) fn section(page: &mut Page, root: &Path, out: &Path, dir: &Path) -> Result<()> {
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
        page.para(&Filler::DemStudy.sentence(
            "reports/dem/model_series.csv",
            "the chain metrics of every model over time (LAMMPS' are read from reference/lammps/*/metrics*.csv)",
        ));
        return Ok(());
    }
    if series.is_empty() {
        page.para(&Filler::DemStudy.sentence(
            "reports/dem/model_series.csv",
            "mrbench's series on these charts (velocity Verlet over seeds, with their spread as a band, and the cheaper models); until then they show LAMMPS alone",
        ));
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
    // the caption says what is drawn: the band exists only where mrbench's seed runs are in
    let shown = match (seeds.is_empty(), lammps.is_empty()) {
        (false, false) => {
            "mrbench's runs (the shaded band: the spread of the velocity-Verlet runs over seeds) and LAMMPS' (points)"
        }
        (false, true) => "mrbench's runs (the shaded band: the spread of the velocity-Verlet runs over seeds)",
        (true, false) if series.is_empty() => "LAMMPS' runs from the same starts (points); mrbench's are not in this folder yet",
        (true, false) => "mrbench's runs (no velocity-Verlet seeds among them, so no band) and LAMMPS' (points)",
        (true, true) => "mrbench's runs (no velocity-Verlet seeds among them, so no band)",
    };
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
        figure(page, out, &format!("dem_metrics_{k}.png"), &c, &format!("{title} against time: {shown}."))?;
    }
    if lammps.is_empty() {
        page.para("LAMMPS: no <code>reference/lammps/*/metrics*.csv</code> yet, so no LAMMPS series on these charts (the hook is <code>dem_page::lammps_metrics</code>).");
    }
    Ok(())
}
