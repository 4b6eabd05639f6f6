//! The paper's scene at the start and at the end of the study's reference run: x–z and x–y
//! projections, spheres coloured by cluster.

use super::{Record, read_csv};
use crate::dem::model::particles::{Particles, SimBox};
use crate::dem::scene::Scene;
use crate::dem::study::Study;
use crate::error::Result;
use crate::report::dem_data::Configuration as Config;
use crate::report::figure;
use crate::report::fillers::Filler;
use crate::report::html::Page;
use crate::report::plot::{Disc, Figure, SphereMap};
use serde::Deserialize;
use std::path::Path;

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

/// Colour per cluster of two or more spheres (numbered by first appearance), grey for single
/// spheres.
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

/// The spheres of `c` on the plane of axes `a`, `b` in µm, coloured by cluster, over the box's
/// extent; `depth(i)` orders the discs (the nearest drawn last).
fn sphere_map(sbox: &SimBox, c: &Config, [a, b]: [usize; 2], depth: impl Fn(usize) -> f64, title: String) -> SphereMap {
    let col = colours(c);
    let um = 1e6;
    let axis = ["x", "y", "z"];
    SphereMap {
        title,
        x_label: format!("{} (µm)", axis[a]),
        y_label: format!("{} (µm)", axis[b]),
        view: [sbox.lo[a] * um, sbox.hi[a] * um, sbox.lo[b] * um, sbox.hi[b] * um],
        discs: (0..c.p.len())
            .map(|i| Disc { x: c.p.x[a][i] * um, y: c.p.x[b][i] * um, r: c.p.radius[i] * um, colour: col[i], depth: depth(i) })
            .collect(),
        width: 540,
    }
}

/// The x–z and x–y projections of a configuration, spheres coloured by cluster, with the
/// file stem each is saved under.
fn projection_maps(sbox: &SimBox, c: &Config, stem: &str, what: &str) -> Vec<(SphereMap, String, String)> {
    let mut maps = Vec::new();
    for (a, b, an, bn) in [(0usize, 2usize, "x", "z"), (0, 1, "x", "y")] {
        // x–z seen from −y (nearest: smallest y); x–y seen from +z (nearest: largest z)
        let depth = |i: usize| if b == 2 { -c.p.x[1][i] } else { c.p.x[2][i] };
        let m = sphere_map(sbox, c, [a, b], depth, format!("{what}: {an}–{bn} projection"));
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

/// A slab one diameter thick through the middle of the box, seen along its normal: the spheres
/// whose centres lie within the largest radius of the mid-plane, on the plane of axes
/// `view = [a, b]`, coloured by the clusters they form within the slab (so the strands of the
/// chains that cross it show, where a projection of the whole box is one blue block). Written
/// under `out` as `<stem>_slab.png`; returns that name.
pub fn slab_png(out: &Path, sbox: &SimBox, p: &Particles, gap: f64, stem: &str, what: &str, view: [usize; 2]) -> Result<String> {
    let [a, b] = view;
    let depth = 3 - a - b;
    let (r, mid) = (p.max_radius(), 0.5 * (sbox.lo[depth] + sbox.hi[depth]));
    let inside: Vec<usize> = (0..p.len()).filter(|&i| (p.x[depth][i] - mid).abs() <= r).collect();
    let pos: Vec<[f64; 3]> = inside.iter().map(|&i| p.position(i)).collect();
    let rad: Vec<f64> = inside.iter().map(|&i| p.radius[i]).collect();
    let c = Config::of(Particles::new(&pos, &rad, 7800.0), sbox, gap);
    let axis = ["x", "y", "z"];
    let title = format!("{what}: slab at {} = {:.0} µm", axis[depth], mid * 1e6);
    let m = sphere_map(sbox, &c, view, |i| c.p.x[depth][i], title);
    let name = format!("{stem}_slab.png");
    m.png(&out.join(&name))?;
    Ok(name)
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
    let c = Config::of(p.clone(), sbox, gap);
    let mut files = Vec::new();
    for (m, name, _) in projection_maps(sbox, &c, stem, what) {
        m.png(&out.join(&name))?;
        files.push(out.join(name));
    }
    Ok(files)
}

pub(super) fn section(
    page: &mut Page,
    out: &Path,
    scene: &Scene,
    initial: &Config,
    dir: &Path,
    study: Option<&Study>,
) -> Result<()> {
    page.heading("Configurations");
    projections(page, out, &scene.sbox, initial, "initial", "start (random insertion, seed 1)")?;
    let final_file = dir.join("configuration_final.csv");
    let missing = Filler::DemStudy.sentence(&final_file.display().to_string(), "the reference run's final configuration");
    if let Some(c) = read_config(&final_file).or_say(page, &missing) {
        let what = match study.map(|s| s.params.model_steps) {
            Some(n) => format!("after {n} verlet steps ({:.3} ms, seed 1)", n as f64 * scene.dt * 1e3),
            None => "end of the reference run".into(),
        };
        projections(page, out, &scene.sbox, c, "final", &what)?;
    }
    Ok(())
}
