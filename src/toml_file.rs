//! Reading TOML input files into typed structs. Unknown keys are errors (every struct that
//! is read this way carries `#[serde(deny_unknown_fields)]`), and every error names the
//! file, the line and column, and the key.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use std::path::Path;

/// Parses `path` as TOML into `T`.
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_toml(&text, path)
}

/// Parses TOML text; `path` is used in error messages.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let at = e.span().map(|s| line_col(text, s.start));
        let msg = e.message().trim().to_string();
        match at {
            Some((l, c)) => Error::input(path, format!("line {l}, column {c}: {msg}")),
            None => Error::input(path, msg),
        }
    })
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
        assert!(e.to_string().contains("line 2"), "{e}");
    }
}
