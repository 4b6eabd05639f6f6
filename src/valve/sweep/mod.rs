//! The design map (`mrbench valve --sweep KEY=LIST …`): the valve ladder run over a cartesian
//! product of planar designs, each the base design with the swept keys replaced, meshed and
//! solved, so that a designer sees which model each design needs and what the design gives.
//!
//! * **Designs.** Each [`SweepAxis`] is a key of a planar design file (`channel.gap_mm`,
//!   `core.limb_mm`, `fluid.viscosity_pa_s`: a TOML path, [`crate::valve::design::planar`])
//!   and its values; the designs are every combination, the first axis varying slowest, and a
//!   design's index is its place in that order. Each is read as its file would be
//!   ([`Design::planar_from_table`]), so a swept value meets the checks a written one does.
//! * **Per design**: [`crate::valve::run`] over the currents and flow rates, then per
//!   operating point the model it chose, every model's error and cost, the Bingham number,
//!   and the designer's figures of merit ([`merit`]). The field mesh is the base design's
//!   sizes (gap / `mesh.gap_divisions` in the gap); its error is not measured again per
//!   design (a `--design` run does: 3.0e-4 of B at the centre for 0.5 × 20 mm and 2.3e-3
//!   for 3 × 1 mm at gap / 30 in `reference/designs/wide_core.toml`), the duct reference's
//!   is ([`merit::Solved::reference_error`], the map's hollow points).
//! * **Shards.** `--shard k/n` runs the designs whose index ≡ k (mod n); a design's run does
//!   not depend on which run holds it or what runs beside it (its own mesh, field and duct
//!   solves), so [`merge`] of the n shard files is the single run's result, timings aside, to
//!   round-off: the field's parallel assembly and factorisation are not bit for bit the same
//!   from run to run (measured: 273 of 3198 numbers of a four-design sweep differ, by at most
//!   2.2e-16 relative). A shard file carries the sweep's [`SweepSpec`] and its hash: files of
//!   different sweeps are refused.

pub mod map;
pub mod merit;

use crate::error::{Error, Result};
use crate::flow::fluid::YieldLaw;
use crate::limits;
use crate::mesh::builtin::BuiltinParams;
use crate::valve::ValveConfig;
use crate::valve::design::{Design, Mesher};
use merit::Solved;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Designs a sweep may hold.
pub const DESIGNS: limits::Count = limits::Count::new(
    "designs",
    1,
    10_000,
    "each design is a mesh, a field sweep and the duct ladder, seconds to a minute on 2 cores: 10^4 designs are days on one machine (--shard spreads them over many)",
);

/// One swept key of the design file and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepAxis {
    /// A TOML path into a planar design file, `channel.gap_mm`.
    pub key: String,
    pub values: Vec<f64>,
}

/// What makes a sweep the sweep it is: two shard files whose specs differ are of different
/// sweeps. Every input that changes a design's numbers is here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// The base design file, or `(planar defaults: valve.geo)`.
    pub base: String,
    /// sha256 of the base design file's text (empty for the defaults).
    pub base_sha256: String,
    pub axes: Vec<SweepAxis>,
    pub mesher: Mesher,
    /// The fluid law τ0(B) (its source, as the valve run names it) and the viscosity flag.
    pub fluid: String,
    pub viscosity_flag_pa_s: Option<f64>,
    /// `--currents`; `None`: each design's own sweep to the target B ([`crate::valve`]).
    pub currents_a: Option<Vec<f64>>,
    pub flow_rates_m3_s: Vec<f64>,
    pub target_b_t: f64,
    pub tolerance: f64,
    pub duct_cells: usize,
    /// The pressure drop the figures of merit find each design's current for, Pa.
    pub target_dp_pa: f64,
    /// mrbench's version: another version may solve to other numbers.
    pub version: String,
}

impl SweepSpec {
    /// The number of designs: the product of the axes' lengths.
    pub fn design_count(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// The swept values of design `index`, in axis order (the first axis slowest).
    pub fn values_of(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        let mut v = vec![0.0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            v[k] = a.values[rest % a.values.len()];
            rest /= a.values.len();
        }
        v
    }

    /// The hash that names the sweep: sha256 of the spec's JSON.
    pub fn id(&self) -> Result<String> {
        let json = serde_json::to_vec(self).map_err(|e| Error::encode("sweep spec", e))?;
        Ok(crate::io::sha256_hex(&json))
    }

    /// `key=value, …` of design `index`, for messages and tables.
    pub fn describe(&self, index: usize) -> String {
        let v = self.values_of(index);
        self.axes.iter().zip(v).map(|(a, v)| format!("{}={v}", a.key)).collect::<Vec<_>>().join(", ")
    }
}

/// The designs of run `k` of `n`: those whose index ≡ k (mod n).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    pub fn holds(self, index: usize) -> bool {
        index % self.n == self.k
    }

    /// The shard's output file name.
    pub fn file_name(self) -> String {
        format!("sweep-shard-{}-of-{}.json", self.k, self.n)
    }
}

/// The base a sweep's designs are made from: the design file's keys as a table.
#[derive(Clone, Debug)]
pub struct Base {
    /// The design file (errors and the spec name it).
    pub path: PathBuf,
    /// The folder its material tables are relative to.
    pub dir: PathBuf,
    pub table: toml::Table,
    /// sha256 of the file's text (empty for the defaults).
    pub sha256: String,
}

impl Base {
    /// The planar defaults (gmsh/valve.geo), under `root`.
    pub fn defaults(root: &Path) -> Base {
        let mut table = toml::Table::new();
        table.insert("family".into(), toml::Value::String("planar".into()));
        Base { path: PathBuf::from("(planar defaults: valve.geo)"), dir: root.to_path_buf(), table, sha256: String::new() }
    }

    /// A design file, read as [`Design::read`] reads it (every error names the file, the line
    /// and the key), and kept as its table.
    pub fn read(path: &Path, root: &Path) -> Result<Base> {
        if Design::read(path, root)?.family_name() != "planar" {
            return Err(Error::input(path, "family: the design map runs the planar valve's ladder; this is an annular design"));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let table: toml::Table = crate::toml_file::parse_toml(&text, path)?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Ok(Base { path: path.to_path_buf(), dir, table, sha256: crate::io::sha256_hex(text.as_bytes()) })
    }

    /// The design with `key` (a TOML path) set to each of `values`; a message names the key
    /// and what is wrong (not a design key, a value its key refuses, a design it breaks).
    pub fn design(&self, keys: &[(&str, f64)], root: &Path) -> std::result::Result<Design, String> {
        let mut table = self.table.clone();
        for &(key, v) in keys {
            set(&mut table, key, v)?;
        }
        Design::planar_from_table(table, &self.path, &self.dir, root)
    }
}

/// Sets the TOML path `key` (`channel.gap_mm`) of `table` to `v`: a whole number as a TOML
/// integer (an integer key such as `coil.turns` takes no float; a float key takes either).
fn set(table: &mut toml::Table, key: &str, v: f64) -> std::result::Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.is_empty()) {
        return Err(format!("{key}: expected a key of the design file as TABLE.KEY, e.g. channel.gap_mm"));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{key}: {p} is not a table of the design file"))?;
    }
    let value = if v.fract() == 0.0 && v.abs() < 2f64.powi(53) { toml::Value::Integer(v as i64) } else { toml::Value::Float(v) };
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Every design of `spec` made from `base` and checked (mesh sizes included, by the built-in
/// mesher's point count, milliseconds), before anything is solved; a message names the design
/// by its swept values.
pub fn designs(base: &Base, spec: &SweepSpec, root: &Path) -> std::result::Result<Vec<Design>, String> {
    let n = spec.design_count();
    DESIGNS.check_u64(n as u64).map_err(|m| format!("{} axes make {n} designs: {m}", spec.axes.len()))?;
    (0..n)
        .map(|i| {
            let values = spec.values_of(i);
            let keys: Vec<(&str, f64)> = spec.axes.iter().zip(&values).map(|(a, &v)| (a.key.as_str(), v)).collect();
            let d = base.design(&keys, root).map_err(|m| format!("design {i} ({}): {m}", spec.describe(i)))?;
            let size = |p| d.size(p, 1.0);
            crate::mesh::builtin::point_count(&d.layout(1.0), &size, &BuiltinParams::default())
                .map_err(|m| format!("design {i} ({}): the mesh sizes: {m}", spec.describe(i)))?;
            Ok(d)
        })
        .collect()
}

/// One design of a sweep and what its run found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignResult {
    pub index: usize,
    /// The swept values, in axis order.
    pub values: Vec<f64>,
    /// The channel: gap pole to pole (along the field), width across it, active length, m.
    pub gap_m: f64,
    pub width_m: f64,
    pub length_m: f64,
    /// gap / width of the channel section.
    pub aspect_ratio: f64,
    /// Wall time of the design (mesh and valve run), s.
    pub seconds: f64,
    pub outcome: Outcome,
}

/// A design's run: solved, or the solver's message (a design that fails does not stop the
/// others; the page and the summary name it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Solved(Box<Solved>),
    Failed(String),
}

impl DesignResult {
    pub fn solved(&self) -> Option<&Solved> {
        match &self.outcome {
            Outcome::Solved(s) => Some(s),
            Outcome::Failed(_) => None,
        }
    }
}

/// A sweep run: its spec and hash, the shard it is (`None`: every design), its designs by
/// index. `sweep.json` or `sweep-shard-K-of-N.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    pub spec: SweepSpec,
    pub sweep_id: String,
    pub shard: Option<Shard>,
    pub designs: Vec<DesignResult>,
    /// Wall time of the run, s (merged: the sum over the shards).
    pub seconds: f64,
    /// How many shard files a merged run was joined from (`None`: one run).
    pub merged_shards: Option<usize>,
}

/// Progress callback: (designs done, designs in all).
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Runs the designs of `spec` (`designs`, from [`designs`]) that `shard` holds, in parallel
/// over designs (each design's own solves stay parallel inside), with the fluid law `law`
/// and the valve settings `cfg` (a design's viscosity where the spec's flag gives none).
pub fn run(
    spec: &SweepSpec,
    designs: &[Design],
    law: &dyn YieldLaw,
    cfg: &ValveConfig,
    shard: Option<Shard>,
    progress: Progress,
) -> Result<SweepRun> {
    let t0 = Instant::now();
    let held: Vec<usize> = (0..designs.len()).filter(|&i| shard.is_none_or(|s| s.holds(i))).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = held
        .par_iter()
        .map(|&i| {
            let r = run_design(spec, i, &designs[i], law, cfg);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, held.len());
            r
        })
        .collect::<Result<Vec<DesignResult>>>()?;
    Ok(SweepRun {
        spec: spec.clone(),
        sweep_id: spec.id()?,
        shard,
        designs: results,
        seconds: t0.elapsed().as_secs_f64(),
        merged_shards: None,
    })
}

/// One design: meshed by the spec's mesher, its scene built, the valve run. Every input was
/// checked before the sweep began, so what fails here (a mesher, a solver) fails for this
/// design: it is the design's outcome, and the other designs run on.
fn run_design(spec: &SweepSpec, index: usize, d: &Design, law: &dyn YieldLaw, cfg: &ValveConfig) -> Result<DesignResult> {
    let t = Instant::now();
    let crate::valve::design::Family::Planar(p) = &d.family else {
        return Err(Error::input(&d.path, "the design map runs planar designs only"));
    };
    let (gap, width, length) = (p.g, p.wc, p.length);
    let cfg = ValveConfig { viscosity: spec.viscosity_flag_pa_s.or(d.viscosity).unwrap_or(cfg.viscosity), ..cfg.clone() };
    let solve = || -> Result<Solved> {
        let made = d.mesh(spec.mesher, 1.0)?;
        let (nodes, triangles) = (made.record.nodes, made.record.triangles);
        let scene = d.scene(made.mesh, "design.msh")?;
        let run = crate::valve::run(&scene, law, &cfg, &|_, _, _| {})?;
        Ok(merit::solved(&run, nodes, triangles, spec.target_dp_pa))
    };
    let outcome = match solve() {
        Ok(s) => Outcome::Solved(Box::new(s)),
        Err(e) => Outcome::Failed(e.to_string()),
    };
    Ok(DesignResult {
        index,
        values: spec.values_of(index),
        gap_m: gap,
        width_m: width,
        length_m: length,
        aspect_ratio: gap / width,
        seconds: t.elapsed().as_secs_f64(),
        outcome,
    })
}

/// Joins shard files (path, run) into the run of every design: the files must be of one
/// sweep (one spec hash) and one shard count, each shard once, every shard present; a single
/// complete run is returned as it is. Each error names the file.
pub fn merge(files: Vec<(PathBuf, SweepRun)>) -> Result<SweepRun> {
    let Some((first_path, first)) = files.first() else {
        return Err(Error::Usage("--merge-sweep: no shard files (sweep-shard-K-of-N.json) found".into()));
    };
    let (first_path, first) = (first_path.clone(), first.clone());
    if first.spec.id()? != first.sweep_id {
        return Err(Error::input(&first_path, "its sweep_id is not the hash of its spec: the file was edited"));
    }
    let Some(Shard { n, .. }) = first.shard else {
        // one complete run, as it is: its outputs are written again
        return match files.len() {
            1 => Ok(first),
            _ => Err(Error::input(&first_path, "not a shard file: it holds every design of its sweep already")),
        };
    };
    let mut by_shard: Vec<Option<PathBuf>> = vec![None; n];
    let mut designs = Vec::new();
    let mut seconds = 0.0;
    for (path, run) in files {
        if run.spec.id()? != run.sweep_id {
            return Err(Error::input(&path, "its sweep_id is not the hash of its spec: the file was edited"));
        }
        if run.sweep_id != first.sweep_id {
            return Err(Error::input(
                &path,
                format!(
                    "a shard of another sweep than {} (sweep {} against {}): shards merge only with shards of the same base design, keys, values and settings",
                    first_path.display(),
                    short(&run.sweep_id),
                    short(&first.sweep_id)
                ),
            ));
        }
        let Some(s) = run.shard else {
            return Err(Error::input(&path, "not a shard file: it holds every design of its sweep already"));
        };
        if s.n != n || s.k >= n {
            return Err(Error::input(&path, format!("shard {}/{} beside {}'s shards of {n}", s.k, s.n, first_path.display())));
        }
        if let Some(other) = &by_shard[s.k] {
            return Err(Error::input(&path, format!("shard {}/{n} is also {}", s.k, other.display())));
        }
        if let Some(d) = run.designs.iter().find(|d| !s.holds(d.index) || d.index >= run.spec.design_count()) {
            return Err(Error::input(&path, format!("design {} is not one of shard {}/{n}'s", d.index, s.k)));
        }
        by_shard[s.k] = Some(path);
        seconds += run.seconds;
        designs.extend(run.designs);
    }
    if let Some(k) = by_shard.iter().position(Option::is_none) {
        return Err(Error::input(
            &first_path,
            format!("shard {k}/{n} of its sweep is missing (sweep-shard-{k}-of-{n}.json): every shard is needed"),
        ));
    }
    designs.sort_by_key(|d| d.index);
    let count = first.spec.design_count();
    if designs.len() != count || designs.iter().enumerate().any(|(i, d)| d.index != i) {
        return Err(Error::input(&first_path, format!("the shards hold {} designs where the sweep has {count}", designs.len())));
    }
    Ok(SweepRun { spec: first.spec, sweep_id: first.sweep_id, shard: None, designs, seconds, merged_shards: Some(n) })
}

/// The first 12 hex digits of a hash, for messages.
fn short(id: &str) -> &str {
    &id[..id.len().min(12)]
}
