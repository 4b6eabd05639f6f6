//! Every bad input of tests/inputs/bad/ as a user meets it: the binary exits 2 and the first
//! line of its stderr (after its `error:` prefix) is the message beside the input, naming the
//! file and key or the flag, what was expected and what was found. Scenes are
//! `dem_scene/NAME.toml`, run by `mrbench dem run`, and `field_scene/NAME.toml`, solved by
//! `mrbench field solve`, and `valve_design/NAME.toml`, run by `mrbench valve --design`, each
//! with `NAME.expected`; the flags are the cases of `flags.toml`,
//! where a case may instead be accepted with a warning on stderr that says what was assumed.
//! A refused run leaves no file behind, not even a temporary one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bad() -> PathBuf {
    root().join("tests/inputs/bad")
}

fn mrbench(args: &[&str], out: &Path, quiet: bool) -> Output {
    let mut all = vec!["--out", out.to_str().unwrap()];
    if quiet {
        all.push("-q");
    }
    all.extend_from_slice(args);
    Command::new(env!("CARGO_BIN_EXE_mrbench")).args(&all).current_dir(root()).env("CI", "true").output().unwrap()
}

/// The first line of stderr without mrbench's or clap's `error:` prefix.
fn first_error(o: &Output) -> String {
    let e = String::from_utf8_lossy(&o.stderr);
    let line = e.lines().next().unwrap_or("");
    line.strip_prefix("mrbench: error: ").or_else(|| line.strip_prefix("error: ")).unwrap_or(line).to_string()
}

/// The files under `dir` (none when it does not exist).
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    entries
        .flat_map(|e| {
            let p = e.unwrap().path();
            if p.is_dir() { files_under(&p) } else { vec![p] }
        })
        .collect()
}

#[test]
fn every_bad_scene_is_refused_with_its_message_and_leaves_no_file() {
    let mut n = 0;
    for (folder, command) in
        [("dem_scene", ["dem", "run"]), ("field_scene", ["field", "solve"]), ("valve_design", ["valve", "--design"])]
    {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(bad().join(folder)).unwrap().map(|e| e.unwrap().path()).collect();
        paths.sort();
        for path in paths.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
            let name = path.file_name().unwrap().to_str().unwrap();
            let expected = std::fs::read_to_string(path.with_extension("expected"))
                .unwrap_or_else(|_| panic!("{folder}/{name} has no .expected beside it"));
            let rel = path.strip_prefix(root()).unwrap().to_str().unwrap();
            let out = tempfile::tempdir().unwrap();
            let o = mrbench(&[command[0], command[1], rel], out.path(), true);
            assert_eq!(o.status.code(), Some(2), "{folder}/{name}: {}", String::from_utf8_lossy(&o.stderr));
            assert_eq!(first_error(&o), expected.trim_end(), "message for {folder}/{name}");
            assert_eq!(files_under(out.path()), Vec::<PathBuf>::new(), "{folder}/{name} left files behind");
            n += 1;
        }
    }
    assert!(n >= 50, "only {n} bad scenes found");
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Flags {
    case: Vec<FlagCase>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FlagCase {
    name: String,
    /// The class of issue #31 the case belongs to.
    class: u8,
    args: Vec<String>,
    /// The first line of stderr after its `error:` prefix; the exit code is 2.
    error: Option<String>,
    /// A line that stderr holds; the exit code is 0.
    warning: Option<String>,
}

#[test]
fn every_bad_flag_is_refused_with_its_message_or_warned_of() {
    let text = std::fs::read_to_string(bad().join("flags.toml")).unwrap();
    let flags: Flags = toml::from_str(&text).unwrap();
    let mut classes = std::collections::BTreeSet::new();
    for c in &flags.case {
        let args: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let out = tempfile::tempdir().unwrap();
        match (&c.error, &c.warning) {
            (Some(want), None) => {
                let o = mrbench(&args, out.path(), true);
                assert_eq!(o.status.code(), Some(2), "{}: {}", c.name, String::from_utf8_lossy(&o.stderr));
                assert_eq!(first_error(&o), *want, "message for {}", c.name);
                assert_eq!(files_under(out.path()), Vec::<PathBuf>::new(), "{} left files behind", c.name);
            }
            (None, Some(want)) => {
                let o = mrbench(&args, out.path(), false);
                let stderr = String::from_utf8_lossy(&o.stderr);
                assert_eq!(o.status.code(), Some(0), "{}: {stderr}", c.name);
                assert!(stderr.lines().any(|l| l == want), "{}: stderr has no line {want:?}:\n{stderr}", c.name);
            }
            _ => panic!("{}: give exactly one of error and warning", c.name),
        }
        classes.insert(c.class);
    }
    assert!(flags.case.len() >= 40, "only {} flag cases", flags.case.len());
    assert_eq!(classes, [1, 3, 4, 6, 7].into(), "every class of issue #31 that a flag can show has cases");
}
