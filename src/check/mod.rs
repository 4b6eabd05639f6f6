//! The accuracy gate: every registered validation case computes its quantities, compares
//! each with a reference (an exact solution, a committed record, or a live run of the
//! external code) within a tolerance, and reports a verdict. `mrbench check` exits 1 when
//! any quantity fails or any case cannot run.
//!
//! Cases are registered in one place, [`registry`]; each family adds its own module.

mod dem_cases;
mod dem_pair_cases;
mod dem_shear_cases;
mod design_cases;
mod field_cases;
mod flow_cases;
mod mesh_cases;
mod rheolef_cases;
mod valve_cases;

use crate::error::Result;
use crate::reference::{LoadedRecord, Tolerance};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Model families, for `--family`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// gmsh mesh I/O, which all mesh-based solvers stand on.
    Mesh,
    Field,
    Flow,
    Dem,
    /// The valve pipeline end to end.
    Valve,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Mesh => "mesh",
            Family::Field => "field",
            Family::Flow => "flow",
            Family::Dem => "dem",
            Family::Valve => "valve",
        }
    }
}

/// Where a reference value came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "id")]
pub enum Source {
    /// An exact solution or exact invariant.
    Exact,
    /// A committed reference record, by id.
    Record(String),
    /// A live run of the external code, by program name.
    Live(String),
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::Exact => f.write_str("exact"),
            Source::Record(id) => write!(f, "record {id}"),
            Source::Live(p) => write!(f, "live {p}"),
        }
    }
}

/// One compared quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub family: Family,
    pub quantity: String,
    pub unit: String,
    pub value: f64,
    pub reference: f64,
    /// |value − reference|.
    pub error: f64,
    /// Largest allowed |value − reference|.
    pub tolerance: f64,
    /// Where the tolerance comes from.
    pub why: String,
    pub source: Source,
    pub pass: bool,
    /// What kind of check the row is: a reference within a tolerance, or a bound.
    pub kind: CheckKind,
}

/// How a [`Row`] passes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    /// |value − reference| ≤ tolerance.
    Within,
    /// value ≤ reference (the bound); the error is the excess.
    AtMost,
    /// value ≥ reference (the bound); the error is the shortfall.
    AtLeast,
    /// value > 0.
    Positive,
}

/// A number to 3 significant digits, for the check tables.
fn sig3(x: f64) -> String {
    format!("{x:.2e}")
}

impl Row {
    /// The reference, error and tolerance cells of the check tables: a bound is shown as
    /// "≤ b" or "≥ b" with its margin, not as a reference with a zero tolerance.
    pub fn cells(&self) -> [String; 3] {
        match self.kind {
            CheckKind::Within => [format!("{:.6e}", self.reference), sig3(self.error), sig3(self.tolerance)],
            CheckKind::AtMost => [format!("≤ {:.6e}", self.reference), self.margin(), "(a bound)".into()],
            CheckKind::AtLeast => [format!("≥ {:.6e}", self.reference), self.margin(), "(a bound)".into()],
            CheckKind::Positive => ["> 0".into(), if self.pass { "—".into() } else { "not > 0".into() }, "(a bound)".into()],
        }
    }

    /// A bound's distance from the value: "margin m" when it holds, "over by e" when not.
    fn margin(&self) -> String {
        if self.pass {
            format!("margin {}", sig3((self.reference - self.value).abs()))
        } else {
            format!("over by {}", sig3(self.error))
        }
    }

    /// How much of what the check allows the value uses: error / tolerance, value / bound for
    /// an upper bound, bound / value for a lower one (1 at the limit, above 1 failing).
    pub fn used(&self) -> f64 {
        let ratio = |a: f64, b: f64| {
            if b > 0.0 {
                a / b
            } else if a == 0.0 {
                0.0
            } else {
                f64::INFINITY
            }
        };
        match self.kind {
            CheckKind::Within => ratio(self.error, self.tolerance),
            CheckKind::AtMost => ratio(self.value.max(0.0), self.reference),
            CheckKind::AtLeast => ratio(self.reference, self.value.max(0.0)),
            CheckKind::Positive => {
                if self.pass {
                    0.0
                } else {
                    f64::INFINITY
                }
            }
        }
    }
}

/// A case that could not run (missing file, stale record): it fails the gate.
#[derive(Clone, Debug, Serialize, thiserror::Error)]
#[error("{case}: {message}")]
pub struct CaseError {
    pub case: String,
    pub family: Family,
    pub message: String,
}

/// Everything a check run found.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    pub rows: Vec<Row>,
    pub errors: Vec<CaseError>,
    /// Notes such as "live cross-check skipped: gmsh not installed".
    pub notes: Vec<String>,
}

impl CheckReport {
    pub fn passed(&self) -> bool {
        self.errors.is_empty() && self.rows.iter().all(|r| r.pass)
    }

    pub fn failures(&self) -> usize {
        self.errors.len() + self.rows.iter().filter(|r| !r.pass).count()
    }
}

/// What a case runs with.
pub struct Ctx {
    /// Project root (holds `gmsh/` and `reference/`).
    pub root: PathBuf,
    /// Re-run external codes when they are installed.
    pub live: bool,
    /// Run the cheaper variant of the expensive cases (the DEM chain comparison over the first
    /// 2000 of its 20 000 steps), as `cargo test` and `mrbench report` do; `mrbench check`
    /// runs them in full unless given `--quick`.
    pub quick: bool,
    /// The folder of the third-party measurements ([`default_data_dir`] unless told).
    pub data_dir: PathBuf,
}

impl Ctx {
    /// A context with the third-party data in its default folder ([`default_data_dir`]).
    pub fn new(root: PathBuf, live: bool, quick: bool) -> Ctx {
        let data_dir = default_data_dir(&root);
        Ctx { root, live, quick, data_dir }
    }
}

/// Where the third-party measurements are when no folder is named: `../shared/data` beside
/// the project root (they are read there, never copied into the repository).
pub fn default_data_dir(root: &std::path::Path) -> PathBuf {
    root.join("../shared/data")
}

/// Builds [`Row`]s for one case.
pub struct Rows<'a> {
    case: &'a Case,
    pub rows: Vec<Row>,
    pub notes: Vec<String>,
}

impl Rows<'_> {
    /// Compares `value` with `reference` within `tol`; a non-finite value always fails.
    pub fn compare(&mut self, quantity: &str, unit: &str, value: f64, reference: f64, tol: &Tolerance, source: Source) {
        let error = (value - reference).abs();
        let bound = tol.bound(reference);
        let pass = value.is_finite() && error <= bound;
        self.push(quantity, unit, [value, reference, error, bound], &tol.why, source, pass, CheckKind::Within);
    }

    /// An upper bound: passes when `value ≤ bound` (error = excess, tolerance 0).
    pub fn at_most(&mut self, quantity: &str, unit: &str, value: f64, bound: f64, why: &str, source: Source) {
        let pass = value.is_finite() && value <= bound;
        self.push(quantity, unit, [value, bound, (value - bound).max(0.0), 0.0], why, source, pass, CheckKind::AtMost);
    }

    /// A lower bound: passes when `value ≥ bound` (error = shortfall, tolerance 0).
    pub fn at_least(&mut self, quantity: &str, unit: &str, value: f64, bound: f64, why: &str, source: Source) {
        let pass = value.is_finite() && value >= bound;
        self.push(quantity, unit, [value, bound, (bound - value).max(0.0), 0.0], why, source, pass, CheckKind::AtLeast);
    }

    /// A sign: passes when `value > 0`.
    pub fn positive(&mut self, quantity: &str, unit: &str, value: f64, why: &str, source: Source) {
        let pass = value.is_finite() && value > 0.0;
        self.push(quantity, unit, [value, 0.0, (-value).max(0.0), 0.0], why, source, pass, CheckKind::Positive);
    }

    /// One row: `[value, reference, error, tolerance]`.
    #[allow(clippy::too_many_arguments)]
    fn push(&mut self, quantity: &str, unit: &str, v: [f64; 4], why: &str, source: Source, pass: bool, kind: CheckKind) {
        let [value, reference, error, tolerance] = v;
        self.rows.push(Row {
            case: self.case.name.to_string(),
            family: self.case.family,
            quantity: quantity.to_string(),
            unit: unit.to_string(),
            value,
            reference,
            error,
            tolerance,
            why: why.to_string(),
            source,
            pass,
            kind,
        });
    }

    /// Compares against the value stored in a record, under the record's tolerance.
    pub fn compare_record(&mut self, record: &LoadedRecord, quantity: &str, unit: &str, value: f64) -> Result<()> {
        let (reference, tol) = record.value(quantity)?;
        let tol = tol.clone();
        self.compare(quantity, unit, value, reference, &tol, Source::Record(record.id.clone()));
        Ok(())
    }
}

/// A registered validation case.
pub struct Case {
    /// `"<family>/<name>"`.
    pub name: &'static str,
    pub family: Family,
    pub description: &'static str,
    pub run: fn(&Ctx, &mut Rows) -> Result<()>,
}

/// Every validation case, in report order.
pub fn registry() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(mesh_cases::cases());
    cases.extend(flow_cases::cases());
    cases.extend(rheolef_cases::cases());
    cases.extend(field_cases::cases());
    cases.extend(valve_cases::cases());
    cases.extend(design_cases::cases());
    cases.extend(dem_cases::cases());
    cases.extend(dem_pair_cases::cases());
    cases.extend(dem_shear_cases::cases());
    cases
}

/// Runs the cases of `family` (all when `None`).
pub fn run(ctx: &Ctx, family: Option<Family>) -> CheckReport {
    let cases: Vec<Case> = registry().into_iter().filter(|c| family.is_none_or(|f| f == c.family)).collect();
    run_with(ctx, &cases, |_| {})
}

/// Runs `cases` in order, calling `done` with each case's name after it ran.
pub fn run_with(ctx: &Ctx, cases: &[Case], mut done: impl FnMut(&str)) -> CheckReport {
    let mut report = CheckReport { rows: Vec::new(), errors: Vec::new(), notes: Vec::new() };
    for case in cases {
        let mut rows = Rows { case, rows: Vec::new(), notes: Vec::new() };
        let result = (case.run)(ctx, &mut rows);
        report.rows.append(&mut rows.rows);
        report.notes.extend(rows.notes.into_iter().map(|n| format!("{}: {n}", case.name)));
        if let Err(e) = result {
            report.errors.push(CaseError { case: case.name.to_string(), family: case.family, message: e.to_string() });
        }
        done(case.name);
    }
    report
}

/// Loads a record and fails when any of its inputs or outputs changed since it was made, or
/// its own entries (tolerances, values, recorded hashes) since it was sealed: a stale
/// reference must be regenerated or approved, not trusted.
pub fn fresh_record(root: &Path, id: &str) -> Result<LoadedRecord> {
    let rec = LoadedRecord::load(root, id)?;
    let bad: Vec<String> = rec.verify(root).into_iter().filter(|s| !s.is_match()).map(|s| s.to_string()).collect();
    if !bad.is_empty() {
        return Err(crate::Error::input(
            &rec.path,
            format!(
                "stale record ({}); run `mrbench reference regen {id}`, or `mrbench reference approve {id}` to accept an edit of the record's own entries",
                bad.join(", ")
            ),
        ));
    }
    Ok(rec)
}

/// Least-squares slope of log(error) against log(h): the observed convergence rate.
pub fn fitted_rate(h: &[f64], err: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = h.iter().zip(err).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.ln(), b.ln())).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}
