//! The particles page: the paper's scene before and after (projections coloured by
//! cluster), chain metrics against time (mrbench, and LAMMPS where its metrics exist), the
//! two-body force ratios of the mutual model against their closed forms, the stability chart,
//! the speed table, the cost against accuracy of the model choices, and the whole 8 ms test's
//! wall time against its score per model and start.
//!
//! Only the two-body forces and the initial configuration are computed for the page
//! (milliseconds, in [`super::dem_data`]); everything else is read from what `mrbench dem study` and `mrbench bench dem` wrote beside
//! the report, in `OUT/dem/` and `OUT/bench/` (their default folders when OUT is `reports/`),
//! and from the whole-test record `OUT/dem/paper_8ms.json` (a list of
//! [`crate::dem::study::WholeTestRun`], one per model and start). Each file is read as the
//! struct that wrote it ([`Study`], [`DemBench`](crate::dem::bench::DemBench), the
//! [`WholeTestRun`](crate::dem::study::WholeTestRun)s, rows of
//! [`Metrics`](crate::dem::analysis::Metrics)), so a renamed field is a compile error here,
//! not an empty chart. A missing file is said on the page, and so is one that does not parse,
//! with serde's message.
//!
//! One file per section, each drawing through [`crate::report::figure`]; this file reads the
//! records ([`Record`]) and puts the sections in order.

mod configurations;
mod exact_pair;
mod metrics;
mod models;
mod rheology;
mod scene_cases;
mod shear_stability;
mod speed;
mod stability;
#[cfg(test)]
mod tests;
mod two_body;
mod whole_test;

pub use configurations::{slab_png, snapshot_pngs};
pub use metrics::lammps_metrics;

use super::dem_data::dem_data;
use super::fillers::Filler;
use super::html::{Page, esc};
use super::plot::{Chart, Legend};
use super::when;
use crate::dem::scene::Scene;
use crate::dem::study::Study;
use crate::error::Result;
use serde::de::DeserializeOwned;
use std::path::Path;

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
            "<b class=fail><code>{}</code> is not {what} this version reads:</b> {}. Write it again with the command that makes it, or move it away.",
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
fn read_json<T: DeserializeOwned>(path: &Path, what: &str) -> Record<T> {
    let found = match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| e.to_string()),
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
fn read_csv<R: DeserializeOwned>(path: &Path, what: &str) -> Record<Vec<R>> {
    let found = open_csv(path).and_then(|r| r.map(|mut r| r.deserialize().collect()).transpose());
    Record::of(found, path, what)
}

/// Writes the particles page of the project at `root` onto `page`, its PNGs into `out`.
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
            Record::Missing => format!("not there yet: <code>mrbench dem study</code>, {}", Filler::DemStudy.duration()),
            Record::Bad(_) => format!("written {}, but not readable: the sections below say why", when(&study_file)),
        }
    ));
    if study.get().is_some() {
        super::run_folder_warning(page, &dir, "dem study");
    }
    let data = dem_data(&scene)?;
    configurations::section(page, out, &scene, &data.initial, &dir, study.get())?;
    metrics::section(page, root, out, &dir)?;
    two_body::section(page, out, &data.two_body)?;
    exact_pair::section(page, out, data.exact_pair)?;
    stability::section(page, out, &study)?;
    if let Some(s) = study.get() {
        scene_cases::section(page, s);
    }
    speed::section(page, out)?;
    models::section(page, out, &study)?;
    whole_test::section(page, out, &dir)?;
    rheology::section(page, out, &crate::check::default_data_dir(root))?;
    shear_stability::section(page, out)?;
    Ok(())
}

/// Scores below this are drawn at it on the log-scale score charts (their tables give them).
const SCORE_FLOOR: f64 = 1e-2;

/// A log–log chart of a cost (x) against a score (y), legend on the right.
fn score_chart(title: &str, cost: &str, score: &str, height: u32) -> Chart {
    let mut c = Chart::new(title, cost, score);
    c.log_x = true;
    c.log_y = true;
    c.legend = Legend::Right;
    c.size = (1000, height);
    c
}
