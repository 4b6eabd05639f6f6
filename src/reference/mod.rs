//! Reference records: what an external code (gmsh, GetDP, LAMMPS) produced, and how.
//!
//! Each case lives in `reference/<code>/<case>/record.toml`:
//!
//! ```toml
//! schema = 1
//! code = "gmsh"                     # the external code
//! version = "4.8.4"                 # as the code reports it
//! package = "gmsh"                  # Debian package that provides it
//! command = "gmsh -2 -format msh22 gmsh/square.geo -o gmsh/square.msh"
//! date = "…"                        # UTC (RFC 3339, ending in Z), when the command ran
//! description = "…"
//!
//! [[inputs]]                        # every input, sha256 of its bytes
//! path = "gmsh/square.geo"          # relative to the project root
//! sha256 = "…"
//!
//! [[outputs]]                       # every output kept, sha256 of its bytes
//! path = "gmsh/square.msh"
//! sha256 = "…"
//!
//! [tolerances]                      # per quantity, with the reason
//! "b_mid" = { rel = 1e-6, why = "solver tolerance 1e-10 on the residual" }
//!
//! [values]                          # reference numbers read from the outputs
//! "b_mid" = 0.5
//!
//! [seal]                            # hashes of the entries above (seal)
//! ```
//!
//! Records are written only by [`regen`] (the `mrbench reference regen` command) and sealed
//! again by [`approve`] (`mrbench reference approve`, for an edit of the record's own text),
//! never by a test. Loading checks the schema (unknown keys are errors); [`LoadedRecord::verify`]
//! checks every file's hash and the seal over the record's own entries.

mod recipes;
pub mod rheolef_recipes;
pub mod seal;
pub mod shear_recipes;

pub use recipes::{CHAIN_SEEDS, CHAIN_STEPS, GMSH_VARIANTS, LAMMPS_SCENE, installed, recipes, regen, version_of};

use crate::error::{Error, Result};
use crate::io::sha256_file;
use crate::toml_file::read_toml;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One file of a record with its hash.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FileHash {
    /// Path relative to the project root.
    pub path: String,
    pub sha256: String,
}

/// Allowed difference between a value and its reference: passes when
/// |value − reference| ≤ max(abs, rel·|reference|). `why` says where the number comes from.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub abs: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rel: Option<f64>,
    pub why: String,
}

impl Tolerance {
    /// The bound for a given reference value.
    pub fn bound(&self, reference: f64) -> f64 {
        self.abs.unwrap_or(0.0).max(self.rel.unwrap_or(0.0) * reference.abs())
    }
}

/// A reference record, as stored in `record.toml`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Record {
    pub schema: u32,
    pub code: String,
    pub version: String,
    pub package: String,
    pub command: String,
    pub date: String,
    pub description: String,
    pub inputs: Vec<FileHash>,
    pub outputs: Vec<FileHash>,
    #[serde(default)]
    pub tolerances: BTreeMap<String, Tolerance>,
    #[serde(default)]
    pub values: BTreeMap<String, f64>,
    /// The hashes of the entries above ([`seal`]); `None` in a record never sealed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seal: Option<seal::Seal>,
}

/// A record with where it was found.
#[derive(Clone, Debug)]
pub struct LoadedRecord {
    /// `"<code>/<case>"`.
    pub id: String,
    pub path: PathBuf,
    pub record: Record,
}

/// Whether a file still has the bytes the record says, or an entry of the record itself
/// differs from its seal.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum HashStatus {
    Match {
        path: String,
    },
    Changed {
        path: String,
        expected: String,
        found: String,
    },
    Missing {
        path: String,
    },
    /// The record's own text changed since it was sealed ([`seal`]).
    RecordEdited {
        change: seal::SealChange,
    },
}

impl HashStatus {
    pub fn is_match(&self) -> bool {
        matches!(self, HashStatus::Match { .. })
    }
}

impl std::fmt::Display for HashStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HashStatus::Match { path } => write!(f, "{path} matches"),
            HashStatus::Changed { path, .. } => write!(f, "{path} changed"),
            HashStatus::Missing { path } => write!(f, "{path} missing"),
            HashStatus::RecordEdited { change } => write!(f, "{change}"),
        }
    }
}

pub const SCHEMA: u32 = 1;

impl LoadedRecord {
    /// Loads `<root>/reference/<id>/record.toml`.
    pub fn load(root: &Path, id: &str) -> Result<LoadedRecord> {
        let path = root.join("reference").join(id).join("record.toml");
        if !path.exists() {
            return Err(Error::input(&path, format!("no reference record \"{id}\"; `mrbench reference list` shows the records")));
        }
        let record: Record = read_toml(&path)?;
        if record.schema != SCHEMA {
            return Err(Error::input(&path, format!("schema {} is not the supported schema {SCHEMA}", record.schema)));
        }
        for k in record.values.keys() {
            if !record.tolerances.contains_key(k) {
                return Err(Error::input(&path, format!("value \"{k}\" has no tolerance in [tolerances]")));
            }
        }
        Ok(LoadedRecord { id: id.to_string(), path, record })
    }

    /// Checks the record's own entries against its seal, then every input and output hash
    /// against the files under `root`. A file whose recorded hash was itself edited is
    /// reported as that edit only: the file may be as it was, the record is what changed.
    pub fn verify(&self, root: &Path) -> Vec<HashStatus> {
        let changes = seal::changes(&self.record);
        let edited = |kind: &str, path: &str| {
            changes.iter().any(|c| matches!(c, seal::SealChange::Edited { entry } if *entry == format!("{kind}/{path}")))
        };
        let files = self.record.inputs.iter().map(|f| ("inputs", f)).chain(self.record.outputs.iter().map(|f| ("outputs", f)));
        let mut status: Vec<HashStatus> =
            files.filter(|(kind, f)| !edited(kind, &f.path)).map(|(_, f)| self.file_status(root, f)).collect();
        status.extend(changes.into_iter().map(|change| HashStatus::RecordEdited { change }));
        status
    }

    /// Whether the file `f` names has the hash `f` records.
    fn file_status(&self, root: &Path, f: &FileHash) -> HashStatus {
        match sha256_file(&root.join(&f.path)) {
            Ok(h) if h == f.sha256 => HashStatus::Match { path: f.path.clone() },
            Ok(h) => HashStatus::Changed { path: f.path.clone(), expected: f.sha256.clone(), found: h },
            Err(_) => HashStatus::Missing { path: f.path.clone() },
        }
    }

    /// The statuses of the record's files alone, without its seal.
    pub fn verify_files(&self, root: &Path) -> Vec<HashStatus> {
        self.record.inputs.iter().chain(&self.record.outputs).map(|f| self.file_status(root, f)).collect()
    }

    /// The reference value and tolerance of `quantity`, or an error naming the record.
    pub fn value(&self, quantity: &str) -> Result<(f64, &Tolerance)> {
        match (self.record.values.get(quantity), self.record.tolerances.get(quantity)) {
            (Some(v), Some(t)) => Ok((*v, t)),
            _ => Err(Error::input(&self.path, format!("no value \"{quantity}\" in [values]"))),
        }
    }
}

/// Ids (`<code>/<case>`) of all records under `<root>/reference`, sorted.
pub fn discover(root: &Path) -> Result<Vec<String>> {
    let base = root.join("reference");
    let mut ids = Vec::new();
    let Ok(codes) = std::fs::read_dir(&base) else {
        return Ok(ids);
    };
    for code in codes.flatten().filter(|e| e.path().is_dir()) {
        for case in std::fs::read_dir(code.path()).map_err(|e| Error::io(code.path(), e))?.flatten() {
            if case.path().join("record.toml").is_file() {
                ids.push(format!("{}/{}", code.file_name().to_string_lossy(), case.file_name().to_string_lossy()));
            }
        }
    }
    ids.sort();
    Ok(ids)
}

/// The first line of every record: who writes it and how an edit is accepted.
pub fn header(id: &str) -> String {
    format!(
        "# Written by `mrbench reference regen {id}`. An edit by hand makes the record stale until \
`mrbench reference approve {id}` seals it again.\n"
    )
}

/// Writes `record` to `path` under its [`header`], sealed as it is now.
pub fn write_sealed(path: &Path, id: &str, mut record: Record) -> Result<()> {
    record.seal = None;
    record.seal = Some(seal::seal(&record));
    let text = toml::to_string_pretty(&record).map_err(|e| Error::encode("record.toml", e))?;
    crate::io::write_atomic(path, format!("{}{text}", header(id)).as_bytes())
}

/// Seals the record `id` again as it is now (`mrbench reference approve`), after an edit of
/// its own entries — a reason reworded, a tolerance changed on purpose — and returns the
/// entries it re-sealed (empty: it was sealed as it is). Refuses when a file differs from its
/// recorded hash: a changed input or output is regenerated (`mrbench reference regen`), not
/// approved.
pub fn approve(root: &Path, id: &str) -> Result<Vec<seal::SealChange>> {
    let rec = LoadedRecord::load(root, id)?;
    let files: Vec<String> = rec.verify_files(root).iter().filter(|s| !s.is_match()).map(|s| s.to_string()).collect();
    if !files.is_empty() {
        return Err(Error::input(
            &rec.path,
            format!(
                "{}: the files differ from the record, so `mrbench reference regen {id}` remakes it; approve seals only the record's own text",
                files.join(", ")
            ),
        ));
    }
    let changes = seal::changes(&rec.record);
    if !changes.is_empty() {
        write_sealed(&rec.path, id, rec.record)?;
    }
    Ok(changes)
}

/// What a recipe produced in its temporary folder.
pub struct Made {
    /// The command line(s) as a user would type them from the project root.
    pub command: String,
    /// Inputs, relative to the project root.
    pub inputs: Vec<String>,
    /// (file in the temporary folder, destination relative to the project root).
    pub outputs: Vec<(PathBuf, String)>,
    pub values: BTreeMap<String, f64>,
    pub tolerances: BTreeMap<String, Tolerance>,
}

/// A registered way to (re)make one reference record.
pub struct Recipe {
    /// `"<code>/<case>"`: the record lives in `reference/<id>/`.
    pub id: &'static str,
    /// Program that must be on PATH.
    pub program: &'static str,
    /// Debian package providing it.
    pub package: &'static str,
    pub description: &'static str,
    /// Runs the external code: (project root, temporary folder).
    pub run: fn(&Path, &Path) -> Result<Made>,
}
