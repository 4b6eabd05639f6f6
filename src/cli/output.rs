//! Results on stdout as an aligned table, CSV or JSON (`--format`).

use super::Common;
use crate::error::{Error, Result};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

/// Output format of results on stdout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns for a person.
    Table,
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON document.
    Json,
}

/// A table of strings, printed aligned or as CSV.
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(header: &[&str]) -> Table {
        Table { header: header.iter().map(|s| s.to_string()).collect(), rows: Vec::new() }
    }

    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    pub fn aligned(&self) -> String {
        let n = self.header.len();
        let mut w = vec![0; n];
        for r in std::iter::once(&self.header).chain(&self.rows) {
            for (k, c) in r.iter().enumerate().take(n) {
                w[k] = w[k].max(c.chars().count());
            }
        }
        let mut out = String::new();
        let line = |r: &Vec<String>, out: &mut String| {
            let cells: Vec<String> = r.iter().enumerate().map(|(k, c)| format!("{c:<width$}", width = w[k])).collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
        };
        line(&self.header, &mut out);
        line(&w.iter().map(|&k| "-".repeat(k)).collect(), &mut out);
        for r in &self.rows {
            line(r, &mut out);
        }
        out
    }

    pub fn csv(&self) -> Result<String> {
        let mut wtr = csv::Writer::from_writer(Vec::new());
        wtr.write_record(&self.header).map_err(|e| Error::encode("CSV", e))?;
        for r in &self.rows {
            wtr.write_record(r).map_err(|e| Error::encode("CSV", e))?;
        }
        let bytes = wtr.into_inner().map_err(|e| Error::encode("CSV", e.into_error()))?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }
}

/// `x` to `digits` significant digits in scientific notation: what the tables print, each
/// with the digits its numerics carry (JSON keeps every digit).
pub fn sig(x: f64, digits: usize) -> String {
    format!("{x:.*e}", digits.saturating_sub(1))
}

/// The significant digits a result of relative error `err` carries: one past the first
/// uncertain digit, at least 3 and at most 9 (the tables' width).
pub fn digits_for(err: f64) -> usize {
    if !(err.is_finite() && err > 0.0) {
        return if err == 0.0 { 9 } else { 3 };
    }
    ((-err.log10()).ceil() as usize + 1).clamp(3, 9)
}

/// Prints `value` as JSON, or `table` as a table or CSV.
pub fn emit<T: Serialize>(format: Format, value: &T, table: &Table) -> Result<()> {
    match format {
        Format::Json => println!("{}", serde_json::to_string_pretty(value).map_err(|e| Error::encode("JSON", e))?),
        Format::Csv => print!("{}", table.csv()?),
        Format::Table => print!("{}", table.aligned()),
    }
    Ok(())
}

/// The folder a command writes to: `--out`, else `reports/COMMAND` under the root.
pub(super) fn out_dir(c: &Common, command: &str) -> PathBuf {
    c.out.clone().unwrap_or_else(|| c.root.join("reports").join(command))
}

/// The folder of the third-party measurements: `--data-dir`, else ../shared/data beside the root.
pub(super) fn data_dir(c: &Common) -> PathBuf {
    c.data_dir.clone().unwrap_or_else(|| crate::check::default_data_dir(&c.root))
}

/// A message on stderr, unless `--quiet`.
pub(super) fn note(c: &Common, msg: &str) {
    if !c.quiet {
        eprintln!("{msg}");
    }
}

/// A progress bar on a terminal, nothing otherwise (CI, pipes, `--quiet`).
pub(super) fn progress(c: &Common, len: u64, what: &str) -> indicatif::ProgressBar {
    if c.quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} {elapsed}") {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}

/// The median of `v` (the middle one of an odd count, the upper middle of an even one).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The median wall time of `repeat` runs of `f`, s (the benches' timer).
pub fn time_it(repeat: u32, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    let mut t = Vec::new();
    for _ in 0..repeat {
        let s = Instant::now();
        f()?;
        t.push(s.elapsed().as_secs_f64());
    }
    Ok(median(t))
}
