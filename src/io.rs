//! File output that never leaves a half-written file over a good one: everything is written
//! to a temporary file in the target's folder, flushed, then renamed over the target.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// `rows` as CSV (a header from the first row's fields), in memory; an error names `what`.
pub fn csv_bytes<T: serde::Serialize>(what: &str, rows: impl IntoIterator<Item = T>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| Error::encode(what, e))?;
    }
    w.into_inner().map_err(|e| Error::encode(what, e.into_error()))
}

/// `rows` as CSV to `path`, atomically ([`csv_bytes`], [`write_atomic`]).
pub fn write_csv<T: serde::Serialize>(path: &Path, rows: impl IntoIterator<Item = T>) -> Result<()> {
    write_atomic(path, &csv_bytes(&path.display().to_string(), rows)?)
}

/// The rows of the CSV file at `path` (a header row naming `T`'s fields); an error names the
/// file and the row.
pub fn read_csv_rows<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_reader(std::fs::File::open(path).map_err(|e| Error::io(path, e))?);
    r.deserialize().enumerate().map(|(k, m)| m.map_err(|e| Error::input(path, format!("row {}: {e}", k + 1)))).collect()
}

/// Reads an `f64` that JSON may hold as `null`: serde_json writes a NaN or an infinity as
/// `null`, so a field that can be NaN (a bond order without contacts, the cost of a run that
/// did not start) reads its `null` back as NaN. Use as `#[serde(deserialize_with = ...)]`.
pub fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Removes the file at `path` if there is one (an output a run no longer writes, a manifest a
/// new run replaces); an absent file is not an error.
pub fn remove_if_present(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(path, e)),
        _ => Ok(()),
    }
}

/// Writes `bytes` to `path` atomically (temporary file + rename), creating parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Runs `fill` on a buffered writer to a temporary file beside `path`, then renames it over
/// `path`. If `fill` fails, the temporary file is removed and `path` is untouched.
pub fn write_atomic_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })?;
    record_write(path);
    Ok(())
}

/// Every file written by [`write_atomic`] (and the other writers that rename into place)
/// since the process started, in order: a [`crate::run_folder::RunFolder`] lists the ones
/// under its folder in its manifest.
static WRITTEN: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Notes that `path` was just written into place.
pub fn record_write(path: &Path) {
    if let Ok(mut w) = WRITTEN.lock() {
        w.push(path.to_path_buf());
    }
}

/// How many files [`record_write`] has noted so far.
pub fn written_count() -> usize {
    WRITTEN.lock().map_or(0, |w| w.len())
}

/// The files noted after the first `mark`.
pub fn written_since(mark: usize) -> Vec<std::path::PathBuf> {
    WRITTEN.lock().map(|w| w[mark.min(w.len())..].to_vec()).unwrap_or_default()
}

/// Whether `program` is a file in a folder of PATH (an external code that may be run).
pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").map(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file())).unwrap_or(false)
}

/// sha256 of a file, lower-case hex.
pub fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(sha256_hex(&bytes))
}

/// sha256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    let d = sha2::Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The rows of a two-column CSV and its `# source:` line, if any.
pub type TwoColumns = (Vec<(f64, f64)>, Option<String>);

/// A two-column numeric CSV: the header must be exactly `header`; blank lines and lines
/// starting with `#` are skipped, and a `# source: …` comment is returned. Errors name the
/// file and line.
pub fn read_two_columns(path: &Path, header: [&str; 2]) -> Result<TwoColumns> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut points = Vec::new();
    let mut source = None;
    let mut seen_header = false;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if let Some(c) = l.strip_prefix('#') {
            if let Some(s) = c.trim().strip_prefix("source:") {
                source = Some(s.trim().to_string());
            }
            continue;
        }
        if l.is_empty() {
            continue;
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        if !seen_header {
            if cols != header {
                return Err(Error::input(path, format!("line {}: expected the header {}, found '{l}'", i + 1, header.join(","))));
            }
            seen_header = true;
            continue;
        }
        let num = |k: usize| cols.get(k).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite());
        match (cols.len(), num(0), num(1)) {
            (2, Some(a), Some(b)) => points.push((a, b)),
            _ => {
                return Err(Error::input(
                    path,
                    format!("line {}: expected two finite numbers {}, found '{l}'", i + 1, header.join(",")),
                ));
            }
        }
    }
    if !seen_header {
        return Err(Error::input(path, format!("no header line {}", header.join(","))));
    }
    Ok((points, source))
}

/// `a/b/../c` → `a/c`, lexically (no file system access); a leading `..` is kept.
pub fn normalise(p: &Path) -> std::path::PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out.iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"good").unwrap();
        let r = write_atomic_with(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"good");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "temporary file removed");
    }

    #[test]
    fn sha256_known_vector() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
}
