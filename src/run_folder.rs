//! A run folder that ends either complete and of one run, or visibly incomplete.
//!
//! Every file is written atomically ([`crate::io::write_atomic`]), but a folder of many files
//! is not: a run killed half way, or a second run into the folder of a first, would leave some
//! files of each. So a command that writes a folder opens it with [`RunFolder::begin`], which
//! removes the command's manifest (from here on the folder says it is incomplete) and the
//! temporary files of killed runs, and closes it with [`RunFolder::finish`], which writes
//! `manifest-COMMAND.json` last: the command, mrbench's version, when it ran, and the sha256
//! of every file this run wrote there. A reader ([`status`]) trusts the folder's files of
//! that command only when the manifest is there and every file still has its hash; the
//! report says otherwise on the page.
//!
//! Several commands may share a folder (`dem study` and `dem whole-test` both write
//! `reports/dem`, every bench family `reports/bench`): each has its own manifest and lists only
//! the files it wrote, so one command's run does not make another's look incomplete, and a
//! file one overwrites shows in the other's status as changed.

use crate::error::{Error, Result};
use crate::io::{sha256_file, write_atomic, written_count, written_since};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One file of a manifest, relative to the folder.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct ManifestFile {
    pub path: String,
    pub sha256: String,
}

/// `manifest-COMMAND.json`: what one complete run of a command wrote into the folder.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
pub struct Manifest {
    pub command: String,
    pub version: String,
    /// UTC, RFC 3339.
    pub started: String,
    pub finished: String,
    pub files: Vec<ManifestFile>,
}

/// The manifest's file name for `command` ("dem study" → `manifest-dem-study.json`).
pub fn manifest_name(command: &str) -> String {
    format!("manifest-{}.json", command.split_whitespace().collect::<Vec<_>>().join("-"))
}

/// An open run folder ([module doc](self)).
#[derive(Debug)]
pub struct RunFolder {
    dir: PathBuf,
    command: String,
    started: String,
    /// How many files the process had written at `begin` ([`crate::io::written_count`]): the
    /// ones after are this run's.
    mark: usize,
}

impl RunFolder {
    /// Opens `dir` for a run of `command`: creates it, removes the command's manifest and the
    /// temporary files that runs no longer alive left behind.
    pub fn begin(dir: &Path, command: &str) -> Result<RunFolder> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let manifest = dir.join(manifest_name(command));
        crate::io::remove_if_present(&manifest)?;
        remove_dead_temporaries(dir);
        let mark = written_count();
        Ok(RunFolder { dir: dir.to_path_buf(), command: command.to_string(), started: now(), mark })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes the manifest of every file this run wrote under the folder (each with its hash
    /// as it is now), last, and returns its path.
    pub fn finish(self) -> Result<PathBuf> {
        let written = written_since(self.mark);
        let mut files: Vec<ManifestFile> = Vec::new();
        for p in written {
            let Ok(rel) = p.strip_prefix(&self.dir) else { continue };
            let rel = rel.to_string_lossy().replace('\\', "/");
            // a scratch file the run removed again (the bench's generated mesh) is not an output
            if files.iter().any(|f| f.path == rel) || !p.exists() {
                continue;
            }
            files.push(ManifestFile { path: rel, sha256: sha256_file(&p)? });
        }
        files.sort_by(|a, b| a.path.cmp(&b.path));
        let m = Manifest {
            command: self.command.clone(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            started: self.started,
            finished: now(),
            files,
        };
        let path = self.dir.join(manifest_name(&self.command));
        let json = serde_json::to_string_pretty(&m).map_err(|e| Error::encode(path.display().to_string(), e))?;
        write_atomic(&path, json.as_bytes())?;
        Ok(path)
    }
}

fn now() -> String {
    chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string()
}

/// Removes `.NAME.tmpPID` and `.NAME.tmpPID.png` files (what [`crate::io::write_atomic`] and
/// the chart writer write before their rename) whose process is no longer running. On a system without `/proc` nothing is removed.
fn remove_dead_temporaries(dir: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_pid(&name) else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The PID in a temporary file's name `.NAME.tmpPID` or `.NAME.tmpPID.png`.
fn temporary_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let rest = rest.strip_suffix(".png").unwrap_or(rest);
    let (_, pid) = rest.rsplit_once(".tmp")?;
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// What a reader may trust of a command's files in a folder.
#[derive(Clone, Debug, PartialEq)]
pub enum RunStatus {
    /// The manifest is there and every file has its hash.
    Complete(Manifest),
    /// No manifest: the command never finished a run here, or one is running or was stopped
    /// (files of the command may be there, from a run that did not end).
    Incomplete,
    /// The manifest is there but these files differ from it or are gone (another run wrote
    /// over them since).
    Changed { manifest: Manifest, files: Vec<String> },
    /// The manifest does not parse.
    Unreadable(String),
}

impl RunStatus {
    /// A sentence for a page when the folder is not complete; `None` when it is.
    pub fn problem(&self, dir: &Path, command: &str) -> Option<String> {
        let d = dir.display();
        match self {
            RunStatus::Complete(_) => None,
            RunStatus::Incomplete => Some(format!(
                "{d} has no {}: no run of `mrbench {command}` has finished there (one was stopped, is still running, or the files are from an older mrbench); what it holds of that command may be of more than one run",
                manifest_name(command)
            )),
            RunStatus::Changed { files, .. } => Some(format!(
                "{d}: {} changed since `mrbench {command}` finished there (another run wrote over {})",
                files.join(", "),
                if files.len() == 1 { "it" } else { "them" }
            )),
            RunStatus::Unreadable(e) => Some(format!("{d}/{}: {e}", manifest_name(command))),
        }
    }
}

/// The status of `command`'s files in `dir` ([`RunStatus`]).
pub fn status(dir: &Path, command: &str) -> RunStatus {
    let path = dir.join(manifest_name(command));
    let Ok(text) = std::fs::read_to_string(&path) else { return RunStatus::Incomplete };
    let manifest: Manifest = match serde_json::from_str(&text) {
        Ok(m) => m,
        Err(e) => return RunStatus::Unreadable(e.to_string()),
    };
    let files: Vec<String> = manifest
        .files
        .iter()
        .filter(|f| sha256_file(&dir.join(&f.path)).ok().as_deref() != Some(f.sha256.as_str()))
        .map(|f| f.path.clone())
        .collect();
    if files.is_empty() { RunStatus::Complete(manifest) } else { RunStatus::Changed { manifest, files } }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_complete_only_after_its_run_finished_and_while_its_files_are_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("valve");
        assert_eq!(status(&d, "valve"), RunStatus::Incomplete);
        let run = RunFolder::begin(&d, "valve").unwrap();
        write_atomic(&d.join("valve.json"), b"{}").unwrap();
        write_atomic(&d.join("sub/a.csv"), b"x\n").unwrap();
        write_atomic(&dir.path().join("elsewhere.txt"), b"not in the folder").unwrap();
        assert_eq!(status(&d, "valve"), RunStatus::Incomplete, "incomplete until finish");
        run.finish().unwrap();
        let RunStatus::Complete(m) = status(&d, "valve") else { panic!("{:?}", status(&d, "valve")) };
        let names: Vec<&str> = m.files.iter().map(|f| f.path.as_str()).collect();
        assert_eq!(names, ["sub/a.csv", "valve.json"]);
        // another command's run in the same folder keeps this one complete
        let other = RunFolder::begin(&d, "dem study").unwrap();
        write_atomic(&d.join("study.json"), b"[]").unwrap();
        other.finish().unwrap();
        assert!(matches!(status(&d, "valve"), RunStatus::Complete(_)));
        assert!(matches!(status(&d, "dem study"), RunStatus::Complete(_)));
        // a second run of the command, stopped after one file: incomplete, and said so
        let second = RunFolder::begin(&d, "valve").unwrap();
        write_atomic(&d.join("valve.json"), b"{\"second\": 1}").unwrap();
        drop(second);
        assert_eq!(status(&d, "valve"), RunStatus::Incomplete);
        assert!(status(&d, "valve").problem(&d, "valve").unwrap().contains("manifest-valve.json"));
        // a file written over after a complete run
        RunFolder::begin(&d, "valve").unwrap().finish().unwrap();
        let RunStatus::Complete(m) = status(&d, "valve") else { panic!() };
        assert!(m.files.is_empty(), "a run that writes nothing lists nothing");
        let run = RunFolder::begin(&d, "valve").unwrap();
        write_atomic(&d.join("valve.json"), b"{}").unwrap();
        run.finish().unwrap();
        std::fs::write(d.join("valve.json"), b"edited").unwrap();
        assert!(matches!(status(&d, "valve"), RunStatus::Changed { ref files, .. } if files == &["valve.json"]));
    }

    #[test]
    fn temporaries_of_dead_runs_are_removed_and_others_kept() {
        assert_eq!(temporary_pid(".valve.json.tmp123"), Some(123));
        assert_eq!(temporary_pid("valve.json.tmp123"), None);
        assert_eq!(temporary_pid(".valve.json.tmp"), None);
        assert_eq!(temporary_pid(".a.tmpx1"), None);
        assert_eq!(temporary_pid(".valve_b.png.tmp77.png"), Some(77));
        let dir = tempfile::tempdir().unwrap();
        // PIDs above the kernel's pid_max (4194304 at most) are never alive
        let dead = dir.path().join(".valve.json.tmp4294967295");
        let mine = dir.path().join(format!(".valve.json.tmp{}", std::process::id()));
        let keep = dir.path().join("valve.json.tmp4294967295");
        for p in [&dead, &mine, &keep] {
            std::fs::write(p, b"half").unwrap();
        }
        RunFolder::begin(dir.path(), "valve").unwrap();
        assert!(!dead.exists() || !Path::new("/proc/self").exists());
        assert!(mine.exists() && keep.exists());
    }
}
