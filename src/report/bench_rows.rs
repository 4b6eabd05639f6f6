//! The rows of `bench.json`: what `mrbench bench` writes, one row per timed task, and what the
//! report's speed sections read back. One type for both, so a page never looks a field up by
//! name.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One timed task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    /// The `bench` family that made the row (mesh, flow, field, valve, dem); empty in a row
    /// read without one (`serde(default)`), whose family is then its task's first word
    /// ([`BenchRow::family`]).
    #[serde(default)]
    pub family: String,
    pub task: String,
    pub input: String,
    /// Problem size: nodes for meshes, DOFs for FE solves, points for curves.
    pub size: usize,
    pub mrbench_s: f64,
    /// Accuracy of mrbench's result where a reference exists (relative), else null.
    pub mrbench_error: Option<f64>,
    pub external: Option<String>,
    pub external_s: Option<f64>,
    pub external_error: Option<f64>,
    /// external_s / mrbench_s: how many times faster mrbench is.
    pub speedup: Option<f64>,
}

impl BenchRow {
    /// The `mrbench bench` family of the row: its `family`, or for rows written before rows
    /// carried it, its task's first word.
    pub fn family(&self) -> &str {
        if self.family.is_empty() { self.task.split([' ', ',']).next().unwrap_or("") } else { &self.family }
    }
}

/// The rows of the `bench.json` at `path`: `Ok(None)` where there is no such file, an error
/// naming the file where it is not a list of rows.
pub fn read(path: &Path) -> Result<Option<Vec<BenchRow>>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(path, e)),
    };
    serde_json::from_str(&text).map(Some).map_err(|e| {
        Error::Usage(format!(
            "{}: not a bench.json this version reads ({e}); move it away, or run `mrbench bench` with every family to rewrite it",
            path.display()
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(family: &str, task: &str) -> BenchRow {
        BenchRow {
            family: family.into(),
            task: task.into(),
            input: "in".into(),
            size: 3,
            mrbench_s: 1.0,
            mrbench_error: None,
            external: Some("gmsh".into()),
            external_s: Some(2.0),
            external_error: None,
            speedup: Some(2.0),
        }
    }

    #[test]
    fn a_row_without_family_takes_its_task_s_first_word() {
        assert_eq!(row("", "flow slit, 40 points").family(), "flow");
        assert_eq!(row("dem", "pair loop").family(), "dem");
    }

    #[test]
    fn reads_what_it_wrote_and_names_a_bad_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bench.json");
        assert!(read(&path).unwrap().is_none());
        let rows = vec![row("mesh", "read"), row("", "field solve")];
        std::fs::write(&path, serde_json::to_string(&rows).unwrap()).unwrap();
        assert_eq!(read(&path).unwrap().unwrap(), rows);
        std::fs::write(&path, r#"[{"task": 3}]"#).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("bench.json") && e.contains("invalid type"), "{e}");
    }
}
