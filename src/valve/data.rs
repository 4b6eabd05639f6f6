//! Measured valve points: `--data FILE.csv`.
//!
//! Columns (header names, any order): `flow_rate_m3_s`, `pressure_drop_pa`, `current_a`,
//! optionally `flux_density_t`, `temperature_c`, `pressure_drop_uncertainty_pa`. Lines
//! starting with `#` are comments; one of them must be `# source: …` (where the numbers come
//! from), shown in the report. Every value must be a finite number ≥ 0 (the flow rate and the
//! uncertainty > 0),
//! and at each current Δp must not fall as Q rises (a valve's Δp(Q) is monotone; a fall is a
//! swapped column or a unit slip). Every error names the file and the line.

use crate::error::{Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One measured operating point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    pub flow_rate_m3_s: f64,
    pub pressure_drop_pa: f64,
    pub current_a: f64,
    pub flux_density_t: Option<f64>,
    pub temperature_c: Option<f64>,
    pub pressure_drop_uncertainty_pa: Option<f64>,
    /// Line in the file (1-based).
    pub line: usize,
}

/// A measured data set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DataSet {
    pub path: PathBuf,
    pub source: String,
    pub points: Vec<Point>,
}

const REQUIRED: [&str; 3] = ["flow_rate_m3_s", "pressure_drop_pa", "current_a"];
const OPTIONAL: [&str; 3] = ["flux_density_t", "temperature_c", "pressure_drop_uncertainty_pa"];

impl DataSet {
    pub fn read(path: &Path) -> Result<DataSet> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        DataSet::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<DataSet> {
        let err = |line: usize, msg: String| Error::input(path, format!("line {line}: {msg}"));
        let mut source = None;
        let mut header: Option<(usize, Vec<String>)> = None;
        let mut points = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let l = raw.trim();
            if l.is_empty() {
                continue;
            }
            if let Some(c) = l.strip_prefix('#') {
                if let Some(s) = c.trim().strip_prefix("source:")
                    && !s.trim().is_empty()
                {
                    source = Some(s.trim().to_string());
                }
                continue;
            }
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            let Some((_, names)) = &header else {
                let names: Vec<String> = cells.iter().map(|s| s.to_string()).collect();
                for r in REQUIRED {
                    if !names.iter().any(|n| n == r) {
                        return Err(err(
                            line,
                            format!(
                                "the header has no column {r:?} (required: {}; optional: {})",
                                REQUIRED.join(", "),
                                OPTIONAL.join(", ")
                            ),
                        ));
                    }
                }
                if let Some((k, n)) = names.iter().enumerate().find(|(k, n)| names[..*k].contains(n)) {
                    let first = names.iter().position(|m| m == n).unwrap_or(0);
                    return Err(err(
                        line,
                        format!("column {n:?} is both column {} and column {}; each column is given once", first + 1, k + 1),
                    ));
                }
                if let Some(u) = names.iter().find(|n| !REQUIRED.contains(&n.as_str()) && !OPTIONAL.contains(&n.as_str())) {
                    return Err(err(
                        line,
                        format!("unknown column {u:?} (required: {}; optional: {})", REQUIRED.join(", "), OPTIONAL.join(", ")),
                    ));
                }
                header = Some((line, names));
                continue;
            };
            if cells.len() != names.len() {
                return Err(err(line, format!("{} values, the header has {} columns", cells.len(), names.len())));
            }
            let get = |name: &str| -> Result<Option<f64>> {
                let Some(k) = names.iter().position(|n| n == name) else { return Ok(None) };
                let v: f64 = cells[k].parse().map_err(|_| err(line, format!("{name}: {:?} is not a number", cells[k])))?;
                if !(v.is_finite() && v >= 0.0) {
                    return Err(err(line, format!("{name} must be a finite number ≥ 0, got {v}")));
                }
                Ok(Some(v))
            };
            let p = Point {
                flow_rate_m3_s: get("flow_rate_m3_s")?.expect("required"),
                pressure_drop_pa: get("pressure_drop_pa")?.expect("required"),
                current_a: get("current_a")?.expect("required"),
                flux_density_t: get("flux_density_t")?,
                temperature_c: get("temperature_c")?,
                pressure_drop_uncertainty_pa: get("pressure_drop_uncertainty_pa")?,
                line,
            };
            for (name, v, r) in [
                ("flow_rate_m3_s", p.flow_rate_m3_s, &crate::limits::FLOW_RATE),
                ("pressure_drop_pa", p.pressure_drop_pa, &crate::limits::PRESSURE_DROP),
                ("current_a", p.current_a, &crate::limits::CURRENT),
            ] {
                r.check(v).map_err(|m| err(line, format!("{name}: {m}")))?;
            }
            if p.flow_rate_m3_s == 0.0 {
                return Err(err(
                    line,
                    "flow_rate_m3_s must be > 0: at Q = 0 the pressure drop is anything up to the yield onset, which no model can be held to".into(),
                ));
            }
            if p.pressure_drop_uncertainty_pa == Some(0.0) {
                return Err(err(line, "pressure_drop_uncertainty_pa must be > 0 (leave the cell out instead)".into()));
            }
            points.push(p);
        }
        let Some(source) = source else {
            return Err(Error::input(path, "no `# source: …` comment line saying where the measurements come from"));
        };
        if header.is_none() || points.is_empty() {
            return Err(Error::input(path, format!("no data rows (header with {})", REQUIRED.join(", "))));
        }
        // monotone Δp(Q) at each current
        let mut sorted: Vec<&Point> = points.iter().collect();
        sorted.sort_by(|a, b| a.current_a.total_cmp(&b.current_a).then(a.flow_rate_m3_s.total_cmp(&b.flow_rate_m3_s)));
        for w in sorted.windows(2) {
            if w[0].current_a == w[1].current_a
                && w[1].flow_rate_m3_s > w[0].flow_rate_m3_s
                && w[1].pressure_drop_pa < w[0].pressure_drop_pa
            {
                return Err(err(
                    w[1].line,
                    format!(
                        "at {} A the pressure drop falls from {} Pa (line {}, Q = {} m³/s) to {} Pa at the larger Q = {} m³/s: Δp(Q) must not decrease",
                        w[1].current_a,
                        w[0].pressure_drop_pa,
                        w[0].line,
                        w[0].flow_rate_m3_s,
                        w[1].pressure_drop_pa,
                        w[1].flow_rate_m3_s
                    ),
                ));
            }
        }
        Ok(DataSet { path: path.to_path_buf(), source, points })
    }

    /// The distinct currents of the set, increasing (A).
    pub fn currents(&self) -> Vec<f64> {
        let mut c: Vec<f64> = self.points.iter().map(|p| p.current_a).collect();
        c.sort_by(f64::total_cmp);
        c.dedup();
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<DataSet> {
        DataSet::parse(Path::new("d.csv"), text)
    }

    #[test]
    fn reads_required_and_optional_columns() {
        let d = parse(
            "# source: bench test\ncurrent_a,flow_rate_m3_s,pressure_drop_pa,temperature_c\n1,1e-5,2e5,40\n1,2e-5,3e5,40\n",
        )
        .unwrap();
        assert_eq!(d.points.len(), 2);
        assert_eq!(d.points[1].pressure_drop_pa, 3e5);
        assert_eq!(d.points[0].temperature_c, Some(40.0));
        assert_eq!(d.points[0].line, 3);
        assert_eq!(d.source, "bench test");
    }

    #[test]
    fn each_bad_file_names_the_line() {
        for (text, expect) in [
            ("flow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,1,1\n", "no `# source"),
            ("# source: x\nflow_rate_m3_s,current_a\n1e-5,1\n", "line 2: the header has no column \"pressure_drop_pa\""),
            (
                "# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,-1,1\n",
                "line 3: pressure_drop_pa must be a finite number ≥ 0",
            ),
            (
                "# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,abc,1\n",
                "line 3: pressure_drop_pa: \"abc\" is not a number",
            ),
            (
                "# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,2,1\n2e-5,1,1\n",
                "line 4: at 1 A the pressure drop falls",
            ),
            ("# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a\n1e-5,2\n", "line 3: 2 values, the header has 3"),
            ("# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a,colour\n", "line 2: unknown column \"colour\""),
            (
                "# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a,pressure_drop_pa\n1e-5,2,1,3\n",
                "line 2: column \"pressure_drop_pa\" is both column 2 and column 4",
            ),
            ("# source: x\nflow_rate_m3_s,pressure_drop_pa,current_a\n", "no data rows"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains("d.csv") && e.contains(expect), "{text:?}: {e}");
        }
    }
}
