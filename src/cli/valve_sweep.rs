//! `mrbench valve --sweep KEY=LIST … [--design BASE.toml] [--shard K/N]` and `mrbench valve
//! --merge-sweep DIR|FILE…`: the design map (src/valve/sweep), its outputs and its page.
//!
//! A run of every design writes `sweep.json` (the `SweepRun`), `sweep_points.csv` (one row per
//! design, current and flow rate), `sweep_designs.csv` (the figures of merit) and `sweep.html`;
//! a shard writes `sweep-shard-K-of-N.json` only, and the merge of every shard writes what the
//! run of every design does.

use super::Common;
use super::output::{Table, emit, note};
use super::valve_design::DesignArgs;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::limits;
use crate::valve::sweep::{self, Base, Shard, SweepAxis, SweepRun, SweepSpec};
use crate::valve::{ValveConfig, sweep::merit::Target};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The design-map flags of `mrbench valve`.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// The design map: a key of the planar design file and its values, KEY=V1,V2,… (channel.gap_mm=0.5,1,2,3);
    /// repeatable (or KEY=…;KEY=…), the designs being every combination of the values, each the --design (else the
    /// paper's valve) with the keys replaced, meshed and run over the currents and flow rates; writes sweep.json,
    /// sweep_points.csv, sweep_designs.csv and sweep.html (the map)
    #[arg(long, value_name = "KEY=LIST")]
    pub sweep: Vec<String>,
    /// Run only the designs whose index ≡ K (mod N), writing sweep-shard-K-of-N.json, for a batch scheduler's N
    /// jobs; --merge-sweep joins the N files
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Join the shard files of one sweep (sweep-shard-K-of-N.json, or the folders holding them) into the run of every
    /// design and write its outputs and map (a complete sweep.json alone: its outputs and map written again)
    #[arg(long, value_name = "DIR|FILE.json", num_args = 1..)]
    pub merge_sweep: Vec<PathBuf>,
    /// The pressure drop whose current the map finds for each design, at the rated (largest) flow rate, MPa
    /// [default: 1]
    #[arg(long, value_name = "MPA", allow_negative_numbers = true)]
    pub target_dp_mpa: Option<f64>,
}

impl SweepArgs {
    /// Whether the run is a design map's (or a flag of one is given).
    pub fn given(&self) -> bool {
        !self.sweep.is_empty() || !self.merge_sweep.is_empty() || self.shard.is_some() || self.target_dp_mpa.is_some()
    }
}

/// The target Δp when no flag gives one, MPa.
const TARGET_DP_MPA: f64 = 1.0;

/// What the other flags of `mrbench valve` give a design map.
pub struct ValveFlags {
    /// `--fluid`, and the law where neither it nor the base design names one.
    pub fluid: Option<String>,
    pub default_fluid: &'static str,
    /// `--viscosity`.
    pub viscosity: Option<f64>,
    /// The flags' valve settings (currents, flow rates, tolerance, duct cells, target B).
    pub cfg: ValveConfig,
    /// The flags given that a design map does not take (`--data`, `--gap-mm`, …).
    pub not_for_a_map: Vec<&'static str>,
}

/// `mrbench valve` with a design-map flag.
pub fn run(c: &Common, s: &SweepArgs, design: &DesignArgs, v: &ValveFlags) -> Result<ExitCode> {
    if !s.merge_sweep.is_empty() {
        if !s.sweep.is_empty() || s.shard.is_some() || s.target_dp_mpa.is_some() || design.given() {
            return Err(Error::Usage(
                "--merge-sweep joins shard files as they are: give it alone (the sweep is in the files)".into(),
            ));
        }
        return merge(c, &s.merge_sweep);
    }
    if s.sweep.is_empty() {
        return Err(Error::Usage("--shard and --target-dp-mpa belong to a design map: give --sweep KEY=LIST".into()));
    }
    refuse_other_flags(v)?;
    let axes = axes(&s.sweep)?;
    let shard = s.shard.as_deref().map(shard).transpose()?;
    let target_dp_mpa = s.target_dp_mpa.unwrap_or(TARGET_DP_MPA);
    let max_mpa = limits::PRESSURE_DROP.max * 1e-6;
    if !(target_dp_mpa > 0.0 && target_dp_mpa <= max_mpa) {
        return Err(Error::Usage(format!(
            "--target-dp-mpa {target_dp_mpa}: expected a pressure drop above 0 and at most {} MPa ({})",
            limits::num(max_mpa),
            limits::PRESSURE_DROP.why
        )));
    }
    if v.viscosity.is_some() && axes.iter().any(|x| x.key == "fluid.viscosity_pa_s") {
        return Err(Error::Usage("--viscosity and --sweep fluid.viscosity_pa_s both set the viscosity: give one".into()));
    }
    let base = match &design.design {
        Some(p) => Base::read(p, &c.root)?,
        None => Base::defaults(&c.root),
    };
    // each value on the base alone first, so that a bad key or value is named by itself
    for x in &axes {
        for &v in &x.values {
            base.design(&[(x.key.as_str(), v)], &c.root).map_err(|m| Error::Usage(format!("--sweep {}={v}: {m}", x.key)))?;
        }
    }
    let fluid = v.fluid.clone().or_else(|| base_fluid(&base, &c.root)).unwrap_or_else(|| v.default_fluid.into());
    let law = super::flow_cmd::fluid_law(&fluid)?;
    let cfg = checked(v)?;
    let spec = SweepSpec {
        base: base.path.display().to_string(),
        base_sha256: base.sha256.clone(),
        axes,
        mesher: design.mesher()?,
        fluid: law.source(),
        viscosity_flag_pa_s: v.viscosity,
        currents_a: cfg.currents.clone(),
        flow_rates_m3_s: cfg.flow_rates.clone(),
        target_b_t: cfg.target_b,
        tolerance: cfg.tolerance,
        duct_cells: cfg.duct_cells,
        target_dp_pa: target_dp_mpa * 1e6,
        version: env!("CARGO_PKG_VERSION").into(),
    };
    let designs = sweep::designs(&base, &spec, &c.root).map_err(|m| Error::Usage(format!("--sweep: {m}")))?;
    let out = super::output::out_dir(c, "valve");
    let held = (0..designs.len()).filter(|&i| shard.is_none_or(|s| s.holds(i))).count();
    note(
        c,
        &format!(
            "sweep {}: {} designs{}, the {} mesher",
            short_id(&spec.id()?),
            designs.len(),
            shard.map_or(String::new(), |s| format!(", shard {}/{} holds {held}", s.k, s.n)),
            spec.mesher.name()
        ),
    );
    let pb = super::output::progress(c, held as u64, "designs");
    let progress = |done: usize, all: usize| {
        pb.set_length(all as u64);
        pb.set_position(done as u64);
    };
    let run = sweep::run(&spec, &designs, law.as_ref(), &cfg, shard, &progress)?;
    pb.finish_and_clear();
    match shard {
        Some(s) => {
            let folder = crate::run_folder::RunFolder::begin(&out, &format!("valve sweep shard {} of {}", s.k, s.n))?;
            let path = out.join(s.file_name());
            write_json(&path, &run)?;
            folder.finish()?;
            print(c, &run)?;
            note(c, &format!("shard {}/{}: {held} designs in {:.1} s; {}", s.k, s.n, run.seconds, path.display()));
        }
        None => finish(c, &out, &run)?,
    }
    Ok(ExitCode::SUCCESS)
}

/// The flags a design map does not take, refused naming them: the map's designs come from the
/// base design and the keys, its data from its own solves.
fn refuse_other_flags(v: &ValveFlags) -> Result<()> {
    let given = &v.not_for_a_map;
    match given.is_empty() {
        true => Ok(()),
        false => Err(Error::Usage(format!(
            "--sweep runs planar designs made from --design and the swept keys; {} {} not part of a design map (sweep channel.gap_mm, channel.width_mm, channel.length_mm for the channel)",
            given.join(", "),
            if given.len() == 1 { "is" } else { "are" }
        ))),
    }
}

/// The axes of the `--sweep` values: `KEY=V1,V2,…`, several joined by `;` or the flag repeated.
fn axes(args: &[String]) -> Result<Vec<SweepAxis>> {
    let mut axes: Vec<SweepAxis> = Vec::new();
    for arg in args.iter().flat_map(|a| a.split(';')) {
        let bad = |m: String| Error::Usage(format!("--sweep {arg}: {m}"));
        let (key, list) = arg.split_once('=').ok_or_else(|| bad("expected KEY=V1,V2,… (channel.gap_mm=0.5,1,2)".into()))?;
        let key = key.trim();
        if key.split('.').count() < 2 || key.split('.').any(str::is_empty) {
            return Err(bad(format!("{key:?} is not a key of the design file: expected TABLE.KEY, e.g. channel.gap_mm")));
        }
        if list.trim().is_empty() {
            return Err(bad(format!("no values for {key}: expected KEY=V1,V2,…")));
        }
        let values: Vec<f64> = list
            .split(',')
            .map(|v| match v.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(bad(format!("{:?} is not a number", v.trim()))),
            })
            .collect::<Result<_>>()?;
        limits::sweep_length(values.len()).map_err(|m| bad(format!("{key}: {m}")))?;
        if let Some(v) = values.iter().enumerate().find(|(k, v)| values[..*k].contains(v)).map(|(_, v)| v) {
            return Err(bad(format!("{key} takes the value {v} twice")));
        }
        if axes.iter().any(|a| a.key == key) {
            return Err(bad(format!("{key} is swept twice: give its values once")));
        }
        axes.push(SweepAxis { key: key.to_string(), values });
    }
    Ok(axes)
}

/// `K/N` of `--shard`.
fn shard(s: &str) -> Result<Shard> {
    let bad = |m: &str| Error::Usage(format!("--shard {s}: {m}"));
    let (k, n) = s.split_once('/').ok_or_else(|| bad("expected K/N, the shard K of N counted from 0 (0/4 … 3/4)"))?;
    let whole = |v: &str| v.trim().parse::<usize>().map_err(|_| bad("expected K/N with K and N whole numbers (0/4 … 3/4)"));
    let (k, n) = (whole(k)?, whole(n)?);
    if n == 0 || n as u64 > sweep::DESIGNS.max {
        return Err(bad(&format!(
            "N is the number of shards, from 1 to {} (a sweep's most designs)",
            limits::num(sweep::DESIGNS.max as f64)
        )));
    }
    if k >= n {
        return Err(bad(&format!("K must be below N: the shards of {n} are 0/{n} to {}/{n}", n - 1)));
    }
    Ok(Shard { k, n })
}

/// The base design's fluid law, if it names one.
fn base_fluid(base: &Base, root: &Path) -> Option<String> {
    base.design(&[], root).ok().and_then(|d| d.fluid_law)
}

/// The valve settings every design runs with, checked as the valve run checks them (before
/// any design is meshed).
fn checked(v: &ValveFlags) -> Result<ValveConfig> {
    let cfg = &v.cfg;
    if !(cfg.tolerance > 0.0 && cfg.tolerance < 1.0) {
        return Err(Error::Usage(format!("--tolerance must be in (0, 1), got {}", cfg.tolerance)));
    }
    limits::DUCT_CELLS.check_u64(cfg.duct_cells as u64).map_err(|m| Error::Usage(format!("--duct-cells: {m}")))?;
    limits::sweep_length(cfg.flow_rates.len()).map_err(|m| Error::Usage(format!("--flow-rates: {m}")))?;
    for &q in &cfg.flow_rates {
        if !(q > 0.0) {
            return Err(Error::Usage(format!("--flow-rates: every flow rate must be a finite number > 0 m³/s, got {q}")));
        }
        limits::FLOW_RATE.check(q).map_err(|m| Error::Usage(format!("--flow-rates: {m}")))?;
    }
    if let Some(c) = &cfg.currents {
        limits::sweep_length(c.len()).map_err(|m| Error::Usage(format!("--currents: {m}")))?;
        for &i in c {
            if !(i >= 0.0) {
                return Err(Error::Usage(format!("--currents: every current must be a finite number ≥ 0 A, got {i}")));
            }
            limits::CURRENT.check(i).map_err(|m| Error::Usage(format!("--currents: {m}")))?;
        }
    }
    if let Some(mu) = v.viscosity {
        limits::VISCOSITY.check(mu).map_err(|m| Error::Usage(format!("--viscosity: {m}")))?;
    }
    Ok(cfg.clone())
}

/// `--merge-sweep`: the shard files (folders: their `sweep-shard-*-of-*.json`), read and
/// joined, then the outputs of the run of every design.
fn merge(c: &Common, paths: &[PathBuf]) -> Result<ExitCode> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| Error::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.file_name().and_then(|n| n.to_str()).is_some_and(is_shard_name))
                .collect();
            if found.is_empty() {
                return Err(Error::Usage(format!("--merge-sweep {}: no sweep-shard-K-of-N.json in the folder", p.display())));
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    let runs = files
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).map_err(|e| Error::io(&f, e))?;
            let run: SweepRun = serde_json::from_str(&text)
                .map_err(|e| Error::input(&f, format!("not a sweep shard file this version reads: {e}")))?;
            Ok((f, run))
        })
        .collect::<Result<Vec<_>>>()?;
    let run = sweep::merge(runs)?;
    finish(c, &super::output::out_dir(c, "valve"), &run)?;
    Ok(ExitCode::SUCCESS)
}

/// Whether a file name is a shard file's, `sweep-shard-K-of-N.json`.
fn is_shard_name(name: &str) -> bool {
    name.strip_prefix("sweep-shard-")
        .and_then(|r| r.strip_suffix(".json"))
        .and_then(|r| r.split_once("-of-"))
        .is_some_and(|(k, n)| k.parse::<usize>().is_ok() && n.parse::<usize>().is_ok())
}

/// The outputs of a run of every design (or of the merge of its shards): sweep.json, the two
/// CSV files and the page, in a run folder of its own.
fn finish(c: &Common, out: &Path, run: &SweepRun) -> Result<()> {
    let folder = crate::run_folder::RunFolder::begin(out, "valve sweep")?;
    write_json(&out.join("sweep.json"), run)?;
    write_table(&out.join("sweep_points.csv"), sweep::map::point_table(run))?;
    write_table(&out.join("sweep_designs.csv"), sweep::map::design_table(run))?;
    let page = crate::report::valve_page::write_sweep(&c.root, out, run)?;
    folder.finish()?;
    print(c, run)?;
    for line in sweep::map::findings(run) {
        note(c, &line);
    }
    note(c, &format!("sweep: {} designs, {:.1} s of solves; map {}", run.designs.len(), run.seconds, page.display()));
    Ok(())
}

/// A header and rows as a CSV file, atomically.
fn write_table(path: &Path, (head, rows): (Vec<String>, Vec<Vec<String>>)) -> Result<()> {
    let what = || path.display().to_string();
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in std::iter::once(&head).chain(&rows) {
        w.write_record(r).map_err(|e| Error::encode(what(), e))?;
    }
    write_atomic(path, &w.into_inner().map_err(|e| Error::encode(what(), e.into_error()))?)
}

fn write_json(path: &Path, run: &SweepRun) -> Result<()> {
    let json = serde_json::to_string_pretty(run).map_err(|e| Error::encode(path.display().to_string(), e))?;
    write_atomic(path, json.as_bytes())
}

/// One line per design: its swept values, the section's aspect ratio, what it chose, and its
/// figures of merit.
fn print(c: &Common, run: &SweepRun) -> Result<()> {
    let mut head = sweep::map::design_head(run);
    head.extend(
        ["gap_over_width", "slit_points", "duct_points", "dp_off_mpa", "range", "target_current"].iter().map(|s| s.to_string()),
    );
    let h: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut t = Table::new(&h);
    for d in &run.designs {
        let mut row = vec![d.index.to_string()];
        row.extend(d.values.iter().map(|v| limits::num(*v)));
        row.push(format!("{:.3}", d.aspect_ratio));
        match d.solved() {
            Some(s) => {
                let (slit, duct) = sweep::map::slit_duct_counts(s);
                row.extend([
                    slit.to_string(),
                    duct.to_string(),
                    format!("{:.4}", s.merit.dp_off_pa * 1e-6),
                    format!("{:.2}", s.merit.range),
                    match s.merit.target {
                        Target::Reached(i) => format!("{i:.3}"),
                        t => t.describe(),
                    },
                ]);
            }
            None => row.extend(["failed".to_string(), String::new(), String::new(), String::new(), String::new()]),
        }
        t.row(row);
    }
    emit(c.format, run, &t)
}

/// The first 12 hex digits of a sweep's hash.
fn short_id(id: &str) -> &str {
    &id[..id.len().min(12)]
}
