//! Reading TOML input files into typed structs. Unknown keys are errors (every struct that
//! is read this way carries `#[serde(deny_unknown_fields)]`), and every error names the
//! file, the line and column, and the key as a path from the top of the file
//! (`run.metrics_every`, `probes[1].line.n`: arrays counted from 0).

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Parses `path` as TOML into `T`.
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_toml(&text, path)
}

/// Parses TOML text; `path` is used in error messages.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let at = e.span().map(|s| line_col(text, s.start));
        let msg = in_words(e.message().trim());
        let msg = match e.span().and_then(|s| key_at(text, s.start)) {
            Some(key) => format!("{key}: {msg}"),
            None => msg.to_string(),
        };
        match at {
            Some((l, c)) => Error::input(path, format!("line {l}, column {c}: {msg}")),
            None => Error::input(path, msg),
        }
    })
}

/// serde's names of the primitive types, in the words of a message (`expected i64` is
/// `expected a whole number`).
pub(crate) fn in_words(msg: &str) -> String {
    let mut m = msg.to_string();
    for (ty, words) in [
        ("i64", "a whole number"),
        ("u64", "a whole number ≥ 0"),
        ("usize", "a whole number ≥ 0"),
        ("u32", "a whole number ≥ 0"),
        ("f64", "a number"),
    ] {
        if let Some(head) = m.strip_suffix(&format!("expected {ty}")) {
            m = format!("{head}expected {words}");
        }
    }
    m
}

/// The path of the key whose value (or name) holds byte `offset` of `text`: the innermost
/// one, so a value inside an inline table or an array names its own key. `None` where the
/// text does not parse (the error is then the parser's own, which names no key).
pub fn key_at(text: &str, offset: usize) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    let mut best = None;
    visit_table(doc.get_ref(), "", offset, &mut best);
    best.map(|(_, path)| path)
}

/// The smallest span holding the offset so far, and its key path.
type Best = Option<(usize, String)>;

fn visit_table(t: &DeTable<'_>, path: &str, offset: usize, best: &mut Best) {
    for (k, v) in t.iter() {
        let p = if path.is_empty() { k.get_ref().to_string() } else { format!("{path}.{}", k.get_ref()) };
        consider(k.span(), &p, offset, best);
        visit(v, &p, offset, best);
    }
}

fn visit(v: &Spanned<DeValue<'_>>, path: &str, offset: usize, best: &mut Best) {
    consider(v.span(), path, offset, best);
    match v.get_ref() {
        DeValue::Table(t) => visit_table(t, path, offset, best),
        DeValue::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                visit(x, &format!("{path}[{i}]"), offset, best);
            }
        }
        _ => {}
    }
}

fn consider(span: std::ops::Range<usize>, path: &str, offset: usize, best: &mut Best) {
    if span.contains(&offset) && best.as_ref().is_none_or(|(len, _)| span.len() < *len) {
        *best = Some((span.len(), path.to_string()));
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |i| before.len() - i - 1) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Scene {
        mesh: String,
        depth: f64,
    }

    #[test]
    fn unknown_key_names_key_file_and_line() {
        let e = parse_toml::<Scene>("mesh = \"a.msh\"\ndepth = 0.02\ndepht = 1\n", Path::new("scene.toml")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("scene.toml: line 3, column 1:"), "{s}");
        assert!(s.contains("unknown field `depht`"), "{s}");
    }

    #[test]
    fn wrong_type_names_key() {
        let e = parse_toml::<Scene>("mesh = \"a.msh\"\ndepth = \"deep\"\n", Path::new("s.toml")).unwrap_err();
        assert!(e.to_string().starts_with("s.toml: line 2, column 9: depth: invalid type: string"), "{e}");
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Nested {
        run: Run,
        #[serde(default)]
        probes: Vec<Probe>,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Run {
        steps: u64,
        every: Option<u64>,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Probe {
        name: String,
        line: Option<Line>,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Line {
        n: usize,
    }

    /// Every kind of serde error names the key it is about: a bad value, a key of a table
    /// header, an entry of an array of tables, a value of an inline table, a missing key.
    #[test]
    fn every_error_names_its_key_path() {
        let base = "[run]\nsteps = 5\n\n[[probes]]\nname = \"a\"\n[[probes]]\nname = \"b\"\nline = { n = 3 }\n";
        for (edit, want) in [
            (
                ("steps = 5", "steps = -5"),
                "line 2, column 9: run.steps: invalid value: integer `-5`, expected a whole number ≥ 0",
            ),
            (("steps = 5", "steps = 5\nevery = 1.5"), "line 3, column 9: run.every: invalid type: floating point `1.5`"),
            (("steps = 5", "steps = 5\nevry = 1"), "line 3, column 1: run.evry: unknown field `evry`"),
            (
                ("n = 3", "n = -3"),
                "line 8, column 14: probes[1].line.n: invalid value: integer `-3`, expected a whole number ≥ 0",
            ),
            (("name = \"a\"", "name = 7"), "line 5, column 8: probes[0].name: invalid type: integer `7`"),
            (("steps = 5", "stops = 5"), "line 2, column 1: run.stops: unknown field `stops`"),
            (("[run]\nsteps = 5", "[run]"), "line 1, column 1: run: missing field `steps`"),
        ] {
            let text = base.replace(edit.0, edit.1);
            let e = parse_toml::<Nested>(&text, Path::new("s.toml")).unwrap_err().to_string();
            assert!(e.starts_with(&format!("s.toml: {want}")), "{edit:?}: {e}");
        }
    }
}
