//! The house rules of the source tree, checked on the files as they are: no import cycle
//! between sibling modules at any level, no source file over [`MAX_LINES`] lines but the ones
//! listed with their reason, no dates in the comments of `src/`, an ARCHITECTURE.md that names
//! every source file, and a README that is a guide of at most [`README_MAX_LINES`] lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The longest a file in `src/` may be.
const MAX_LINES: usize = 800;

/// Files allowed over [`MAX_LINES`], each with the reason it is one file.
const LONG_FILES: &[(&str, &str)] = &[];

const README_MAX_LINES: usize = 350;

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under `src/` (`dem::kernels` for `src/dem/kernels.rs` or
/// `src/dem/kernels/mod.rs`; the crate root is the empty path), or `None` for the binary's
/// `main.rs`.
fn module_of(file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src()).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    match last.as_str() {
        "main.rs" if parts.is_empty() => None,
        "lib.rs" if parts.is_empty() => Some(parts),
        "mod.rs" => Some(parts),
        _ => {
            parts.push(last.trim_end_matches(".rs").to_string());
            Some(parts)
        }
    }
}

/// The source without comments, string literals and `#[cfg(test)]` items (a test may use any
/// module), line numbers kept.
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            while i < b.len() && !(b[i] == b'*' && b.get(i + 1) == Some(&b'/')) {
                if b[i] == b'\n' {
                    out.push('\n');
                }
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    i += 1;
                }
                if b.get(i) == Some(&b'\n') {
                    out.push('\n');
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            out.push_str("' '");
            i += 3;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    // Drop each `#[cfg(test)]` item: up to the `;` or the brace that closes its block.
    let mut code = out;
    while let Some(at) = code.find("#[cfg(test)]") {
        let rest = &code[at..];
        let (mut depth, mut end) = (0usize, rest.len());
        for (k, c) in rest.char_indices() {
            match c {
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        let lines = rest[..end].matches('\n').count();
        code = format!("{}{}{}", &code[..at], "\n".repeat(lines), &code[at + end..]);
    }
    code
}

/// The paths of a `use` tree (`a::{b, c::{d, e}}` gives `a::b`, `a::c::d`, `a::c::e`).
fn expand_use(tree: &str) -> Vec<String> {
    let tree: String = tree.replace(" as ", "@").chars().filter(|c| !c.is_whitespace()).collect();
    fn go(prefix: &str, t: &str, out: &mut Vec<String>) {
        if let Some(open) = t.find('{') {
            let head = &t[..open];
            let inner = &t[open + 1..t.len() - 1];
            let (mut depth, mut from) = (0, 0);
            let mut items = Vec::new();
            for (k, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        items.push(&inner[from..k]);
                        from = k + 1;
                    }
                    _ => {}
                }
            }
            items.push(&inner[from..]);
            for item in items.into_iter().filter(|s| !s.is_empty()) {
                go(&format!("{prefix}{head}"), item, out);
            }
        } else {
            let t = t.split('@').next().unwrap();
            out.push(format!("{prefix}{t}"));
        }
    }
    let mut out = Vec::new();
    go("", &tree, &mut out);
    out
}

/// Every module path the code of `module` refers to through `crate::` or `super::`, with the
/// line where it does.
fn references(module: &[String], code: &str, modules: &BTreeSet<Vec<String>>) -> Vec<(Vec<String>, usize)> {
    let mut paths: Vec<(String, usize)> = Vec::new();
    // `use` statements, possibly over several lines.
    let mut k = 0;
    while let Some(at) = code[k..].find("use ") {
        let start = k + at;
        k = start + 4;
        let before = code[..start].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let Some(end) = code[start..].find(';') else { break };
        let tree = &code[start + 4..start + end];
        let line = code[..start].matches('\n').count() + 1;
        for p in expand_use(tree) {
            paths.push((p, line));
        }
    }
    // Paths in expressions and types.
    for (n, line) in code.lines().enumerate() {
        for key in ["crate::", "super::"] {
            let mut from = 0;
            while let Some(at) = line[from..].find(key) {
                let s = from + at;
                from = s + key.len();
                if line[..s].chars().next_back().is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let tail: String = line[s..].chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
                paths.push((tail, n + 1));
            }
        }
    }
    let mut out = Vec::new();
    for (p, line) in paths {
        let segs: Vec<&str> = p.split("::").filter(|s| !s.is_empty()).collect();
        let mut at: Vec<String> = match segs.first() {
            Some(&"crate") => Vec::new(),
            Some(&"super") | Some(&"self") => module.to_vec(),
            _ => continue,
        };
        let mut rest = &segs[..];
        if segs[0] == "crate" {
            rest = &segs[1..];
        } else {
            while let Some(&s) = rest.first() {
                match s {
                    "super" => {
                        at.pop();
                    }
                    "self" => {}
                    _ => break,
                }
                rest = &rest[1..];
            }
        }
        for s in rest {
            let mut next = at.clone();
            next.push(s.to_string());
            if modules.contains(&next) {
                at = next;
            } else {
                break;
            }
        }
        if at != module {
            out.push((at, line));
        }
    }
    out
}

struct Tree {
    modules: BTreeSet<Vec<String>>,
    /// module → (module it refers to, file, line)
    edges: Vec<(Vec<String>, Vec<String>, String, usize)>,
    lines: BTreeMap<PathBuf, (usize, String)>,
}

fn tree() -> Tree {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut modules = BTreeSet::new();
    let mut texts = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        if let Some(m) = module_of(f)
            && f.file_name().is_some_and(|n| n != "tests.rs")
        {
            modules.insert(m.clone());
            texts.push((f.clone(), m, text.clone()));
        }
    }
    let mut edges = Vec::new();
    let mut lines = BTreeMap::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        lines.insert(f.clone(), (text.lines().count(), text));
    }
    for (f, m, text) in &texts {
        let code = code_of(text);
        for (to, line) in references(m, &code, &modules) {
            edges.push((m.clone(), to, f.strip_prefix(src()).unwrap().display().to_string(), line));
        }
    }
    Tree { modules, edges, lines }
}

fn is_prefix(a: &[String], b: &[String]) -> bool {
    a.len() <= b.len() && a == &b[..a.len()]
}

/// The cycles among the children of each module: child A depends on child B when code in A's
/// subtree refers to B's subtree (references between a module and its own descendants do not
/// count: a child may use its parent's items and the parent its children).
fn cycles(t: &Tree) -> Vec<String> {
    let mut found = Vec::new();
    for parent in &t.modules {
        let children: Vec<&Vec<String>> =
            t.modules.iter().filter(|m| m.len() == parent.len() + 1 && is_prefix(parent, m)).collect();
        if children.len() < 2 {
            continue;
        }
        let child_of = |m: &Vec<String>| children.iter().position(|c| is_prefix(c, m));
        let mut deps: BTreeMap<usize, BTreeMap<usize, (String, usize)>> = BTreeMap::new();
        for (from, to, file, line) in &t.edges {
            if let (Some(a), Some(b)) = (child_of(from), child_of(to))
                && a != b
            {
                deps.entry(a).or_default().entry(b).or_insert((file.clone(), *line));
            }
        }
        // Depth-first search for a back edge.
        let n = children.len();
        let mut state = vec![0u8; n];
        let mut stack: Vec<usize> = Vec::new();
        fn dfs(
            v: usize,
            deps: &BTreeMap<usize, BTreeMap<usize, (String, usize)>>,
            state: &mut [u8],
            stack: &mut Vec<usize>,
            out: &mut Vec<Vec<usize>>,
        ) {
            state[v] = 1;
            stack.push(v);
            for (&w, _) in deps.get(&v).into_iter().flatten() {
                if state[w] == 1 {
                    let at = stack.iter().position(|&x| x == w).unwrap();
                    out.push(stack[at..].to_vec());
                } else if state[w] == 0 {
                    dfs(w, deps, state, stack, out);
                }
            }
            stack.pop();
            state[v] = 2;
        }
        let mut loops = Vec::new();
        for v in 0..n {
            if state[v] == 0 {
                dfs(v, &deps, &mut state, &mut stack, &mut loops);
            }
        }
        for cyc in loops {
            let name = |i: usize| children[i].join("::");
            let mut desc = Vec::new();
            for k in 0..cyc.len() {
                let (a, b) = (cyc[k], cyc[(k + 1) % cyc.len()]);
                let (file, line) = &deps[&a][&b];
                desc.push(format!("{} → {} ({file}:{line})", name(a), name(b)));
            }
            found.push(desc.join(", "));
        }
    }
    found
}

#[test]
fn no_module_is_part_of_an_import_cycle() {
    let t = tree();
    assert!(
        t.modules.len() > 20 && t.edges.len() > 100,
        "the tree reads as {} modules, {} references",
        t.modules.len(),
        t.edges.len()
    );
    let found = cycles(&t);
    assert!(found.is_empty(), "{} import cycles:\n{}", found.len(), found.join("\n"));
}

#[test]
fn no_source_file_is_longer_than_the_limit() {
    let t = tree();
    let long: Vec<String> = t
        .lines
        .iter()
        .filter(|(f, (n, _))| {
            let rel = f.strip_prefix(src()).unwrap().display().to_string();
            *n > MAX_LINES && !LONG_FILES.iter().any(|(name, _)| *name == rel)
        })
        .map(|(f, (n, _))| format!("{} ({n} lines)", f.strip_prefix(src()).unwrap().display()))
        .collect();
    assert!(long.is_empty(), "over {MAX_LINES} lines: {}", long.join(", "));
}

/// Whether `s` holds a date such as 2026-12-21 (a timestamp with a time, as in a record's
/// format, is not a date of the code's history).
fn has_date(s: &str) -> bool {
    let b = s.as_bytes();
    (0..b.len().saturating_sub(9)).any(|i| {
        let d = |k: usize| b[i + k].is_ascii_digit();
        b[i] == b'2'
            && b[i + 1] == b'0'
            && d(2)
            && d(3)
            && b[i + 4] == b'-'
            && d(5)
            && d(6)
            && b[i + 7] == b'-'
            && d(8)
            && d(9)
            && b.get(i + 10) != Some(&b'T')
            && (i == 0 || !b[i - 1].is_ascii_digit())
    })
}

#[test]
fn comments_carry_no_dates() {
    let t = tree();
    let mut dated = Vec::new();
    for (f, (_, text)) in &t.lines {
        for (n, line) in text.lines().enumerate() {
            if let Some(at) = line.find("//")
                && has_date(&line[at..])
            {
                dated.push(format!("{}:{}", f.strip_prefix(src()).unwrap().display(), n + 1));
            }
        }
    }
    assert!(dated.is_empty(), "dated comments: {}", dated.join(", "));
}

#[test]
fn the_architecture_names_every_source_file() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("ARCHITECTURE.md")).unwrap();
    let t = tree();
    let missing: Vec<String> = t
        .lines
        .keys()
        .map(|f| f.strip_prefix(src()).unwrap().display().to_string())
        .filter(|rel| !text.contains(rel.as_str()))
        .collect();
    assert!(missing.is_empty(), "ARCHITECTURE.md does not name {}", missing.join(", "));
    for outside in ["BRIEF.md", "TOOLCHAIN.md", "../shared"] {
        assert!(!text.contains(outside), "ARCHITECTURE.md points outside the repository: {outside}");
    }
}

#[test]
fn the_readme_is_a_guide_of_bounded_length_without_dated_entries() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let n = text.lines().count();
    assert!(n <= README_MAX_LINES, "README.md has {n} lines, at most {README_MAX_LINES}");
    let dated: Vec<usize> = text.lines().enumerate().filter(|(_, l)| has_date(l)).map(|(k, _)| k + 1).collect();
    assert!(dated.is_empty(), "README.md lines with dates: {dated:?}");
}

#[test]
fn the_checks_see_what_they_look_for() {
    assert!(has_date("// measured 2026-12-21, night") && !has_date("date = \"2026-12-13T02:00:00Z\""));
    assert_eq!(expand_use("super::{a, b::{c, d}}"), ["super::a", "super::b::c", "super::b::d"]);
    let code = code_of("use x;\n#[cfg(test)]\nmod tests {\n use crate::y;\n}\n// crate::z\nfn f() { crate::w::g() }\n");
    assert!(!code.contains("crate::y") && !code.contains("crate::z") && code.contains("crate::w"));
    assert_eq!(code.lines().count(), 7);
}

#[test]
fn a_cycle_between_siblings_is_found_and_a_use_of_the_parent_is_not_one() {
    let m = |s: &str| s.split("::").map(String::from).collect::<Vec<String>>();
    let modules: BTreeSet<Vec<String>> = ["a", "a::x", "a::y", "a::y::z"].into_iter().map(m).collect();
    let edge = |from: &str, to: &str| (m(from), m(to), "f.rs".to_string(), 1);
    let tree = |edges| Tree { modules: modules.clone(), edges, lines: BTreeMap::new() };
    // x uses y, and y's child uses x: a cycle between x and y.
    assert_eq!(cycles(&tree(vec![edge("a::x", "a::y"), edge("a::y::z", "a::x")])).len(), 1);
    // x uses y, and y uses the parent a and its own child: no cycle.
    assert!(cycles(&tree(vec![edge("a::x", "a::y"), edge("a::y", "a"), edge("a::y", "a::y::z")])).is_empty());
}

/// Each crate's features as `cargo tree` resolves them, with (`dev`) or without the
/// dev-dependencies: `{name version}` → features.
fn resolved_features(dev: bool) -> BTreeMap<String, BTreeSet<String>> {
    let edges = if dev { "normal,build,dev,features" } else { "normal,build,features" };
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "--locked", "-e", edges, "--prefix", "none", "-f", "{p} {f}"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree: {}", String::from_utf8_lossy(&out.stderr));
    let mut crates: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let parts: Vec<&str> = line.split_whitespace().collect();
        // "name vX.Y.Z [(path)] [features] [(*)]"; lines of feature nodes start `name feature`.
        if parts.len() < 2 || !parts[1].starts_with('v') {
            continue;
        }
        let features = parts[2..].iter().filter(|p| !p.starts_with('(')).flat_map(|p| p.split(',')).map(str::to_string);
        crates.entry(format!("{} {}", parts[0], parts[1])).or_default().extend(features);
    }
    crates
}

/// `cargo build --release` and `cargo test --release` share their dependencies' builds only
/// where the dev-dependencies switch on no feature the library's build lacks (a differing
/// feature rebuilds the crate and everything above it); Cargo.toml declares those features.
#[test]
fn the_tests_resolve_the_same_features_as_the_build() {
    let (build, test) = (resolved_features(false), resolved_features(true));
    assert!(build.len() > 50, "cargo tree listed {} crates", build.len());
    let differ: Vec<String> = build
        .iter()
        .filter_map(|(k, f)| {
            let t = &test[k];
            (t != f).then(|| format!("{k}: the tests add {:?}", t.difference(f).collect::<Vec<_>>()))
        })
        .collect();
    assert!(differ.is_empty(), "declare these features on the normal dependencies in Cargo.toml:\n{}", differ.join("\n"));
}
