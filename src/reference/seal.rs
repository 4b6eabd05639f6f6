//! The seal of a record: a hash of each of its own entries (the command and version, every
//! input's and output's recorded sha256, every tolerance with its reason, every value), so that
//! an edit to `record.toml` outside `mrbench reference regen` or `mrbench reference approve`
//! shows as a stale record naming the entry, like a changed file does.
//!
//! ```toml
//! [seal]
//! record = "…"                          # sha256 over every entry's hash, in order
//! [seal.entries]
//! "tolerances/b_mid" = "…"              # sha256 of the entry's canonical text
//! ```
//!
//! The seal guards against an unreviewed edit (a loosened tolerance, a moved baseline, a hash
//! rewritten by hand), not against someone who recomputes it: its hashes are of public text. A
//! change that is meant is made by `mrbench reference approve ID`, which says which entries it
//! re-seals, in a commit a reviewer sees.

use super::Record;
use crate::io::sha256_hex;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The hashes of a record's entries ([module doc](self)).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Seal {
    /// sha256 over every entry's name and hash, in order.
    pub record: String,
    /// Entry name (`inputs/PATH`, `outputs/PATH`, `tolerances/NAME`, `values/NAME`, `command`,
    /// `version`, `code`) → sha256 of its canonical text.
    pub entries: BTreeMap<String, String>,
}

/// How a record's entries differ from its seal.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "change", rename_all = "snake_case")]
pub enum SealChange {
    /// The record has no seal at all.
    Unsealed,
    /// The entry's text is not the sealed one.
    Edited { entry: String },
    /// The record has an entry the seal does not know.
    Added { entry: String },
    /// The seal knows an entry the record no longer has.
    Removed { entry: String },
    /// Every entry matches but the overall hash does not: the seal itself was edited.
    SealEdited,
}

impl std::fmt::Display for SealChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SealChange::Unsealed => write!(f, "the record has no [seal]"),
            SealChange::Edited { entry } => write!(f, "record entry {entry} edited since it was sealed"),
            SealChange::Added { entry } => write!(f, "record entry {entry} added since it was sealed"),
            SealChange::Removed { entry } => write!(f, "record entry {entry} removed since it was sealed"),
            SealChange::SealEdited => write!(f, "the record's [seal] was edited"),
        }
    }
}

/// A float's exact text: its bits, so that 1e-10 and 1.0000000000000001e-10 differ.
fn bits(x: Option<f64>) -> String {
    x.map_or_else(|| "none".into(), |v| format!("{:016x}", v.to_bits()))
}

/// Every entry of `r` with its canonical text, by name.
fn entries(r: &Record) -> BTreeMap<String, String> {
    let mut e = BTreeMap::new();
    e.insert("code".into(), r.code.clone());
    e.insert("version".into(), r.version.clone());
    e.insert("command".into(), r.command.clone());
    for f in &r.inputs {
        e.insert(format!("inputs/{}", f.path), f.sha256.clone());
    }
    for f in &r.outputs {
        e.insert(format!("outputs/{}", f.path), f.sha256.clone());
    }
    for (k, t) in &r.tolerances {
        e.insert(format!("tolerances/{k}"), format!("abs={} rel={} why={}", bits(t.abs), bits(t.rel), t.why));
    }
    for (k, v) in &r.values {
        e.insert(format!("values/{k}"), bits(Some(*v)));
    }
    e
}

/// The overall hash over `entries` (name and hash of each, in order).
fn overall(entries: &BTreeMap<String, String>) -> String {
    let text: String = entries.iter().map(|(k, h)| format!("{k}\0{h}\n")).collect();
    sha256_hex(text.as_bytes())
}

/// The seal of `r` as it is now.
pub fn seal(r: &Record) -> Seal {
    let entries: BTreeMap<String, String> =
        entries(r).into_iter().map(|(k, text)| (k.clone(), sha256_hex(format!("{k}\0{text}").as_bytes()))).collect();
    Seal { record: overall(&entries), entries }
}

/// What differs between `r` and its seal; empty when the record is as sealed.
pub fn changes(r: &Record) -> Vec<SealChange> {
    let Some(sealed) = &r.seal else { return vec![SealChange::Unsealed] };
    let now = seal(r);
    let mut out = Vec::new();
    for (k, h) in &now.entries {
        match sealed.entries.get(k) {
            Some(s) if s == h => {}
            Some(_) => out.push(SealChange::Edited { entry: k.clone() }),
            None => out.push(SealChange::Added { entry: k.clone() }),
        }
    }
    for k in sealed.entries.keys().filter(|k| !now.entries.contains_key(*k)) {
        out.push(SealChange::Removed { entry: k.clone() });
    }
    if out.is_empty() && sealed.record != overall(&sealed.entries) {
        out.push(SealChange::SealEdited);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{FileHash, Tolerance};

    fn record() -> Record {
        Record {
            schema: 1,
            code: "gmsh".into(),
            version: "4.8.4".into(),
            package: "gmsh".into(),
            command: "gmsh -2 a.geo".into(),
            date: "2026-01-01T00:00:00Z".into(),
            description: "d".into(),
            inputs: vec![FileHash { path: "a.geo".into(), sha256: "11".into() }],
            outputs: vec![FileHash { path: "a.msh".into(), sha256: "22".into() }],
            tolerances: [("x".to_string(), Tolerance { abs: Some(1e-10), rel: None, why: "w".into() })].into(),
            values: [("x".to_string(), 0.5)].into(),
            seal: None,
        }
    }

    #[test]
    fn each_kind_of_edit_is_named() {
        let mut r = record();
        assert_eq!(changes(&r), [SealChange::Unsealed]);
        r.seal = Some(seal(&r));
        assert_eq!(changes(&r), []);
        // the date and the description are not sealed: a regen rewrites them, a reader judges them
        r.date = "later".into();
        assert_eq!(changes(&r), []);
        let mut e = r.clone();
        e.tolerances.get_mut("x").unwrap().abs = Some(1e-10_f64.next_up());
        assert_eq!(changes(&e), [SealChange::Edited { entry: "tolerances/x".into() }]);
        let mut e = r.clone();
        e.tolerances.get_mut("x").unwrap().why = "looser".into();
        assert_eq!(changes(&e), [SealChange::Edited { entry: "tolerances/x".into() }]);
        let mut e = r.clone();
        e.values.insert("y".into(), 1.0);
        e.outputs.clear();
        assert_eq!(
            changes(&e),
            [SealChange::Added { entry: "values/y".into() }, SealChange::Removed { entry: "outputs/a.msh".into() }]
        );
        let mut e = r.clone();
        e.command = "gmsh -3 a.geo".into();
        assert_eq!(changes(&e), [SealChange::Edited { entry: "command".into() }]);
        let mut e = r.clone();
        e.seal.as_mut().unwrap().record = "0".repeat(64);
        assert_eq!(changes(&e), [SealChange::SealEdited]);
    }
}
