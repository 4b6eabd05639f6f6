//! The line-structure rule of the gmsh reader on a generated corpus: every line of small
//! real meshes (MSH 2.2 and 4.1, LF and CRLF) with one token dropped or one duplicated, in
//! turn. Each mutant is an error that names the mutated line, or reads as the same mesh, or
//! is one of [`ACCEPTED`], each with the reason it still reads.

use mrbench::error::Location;
use mrbench::mesh::{ReadOptions, read_msh_bytes};
use std::collections::BTreeMap;
use std::path::Path;

/// What each line of an ASCII mesh is, from the sections' own counts: "element (2.2)",
/// "node tag (4.1)", "section marker", … The corpus is counted per class.
fn classes(text: &str) -> Vec<String> {
    let v4 = text.lines().nth(1).is_some_and(|l| l.starts_with("4.1"));
    let version = if v4 { "4.1" } else { "2.2" };
    let mut out = Vec::new();
    let mut section = String::new();
    // the 4.1 block structure still to come: (class, lines of it)
    let mut pending: Vec<(&str, usize)> = Vec::new();
    let mut first = false;
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let class = if line.starts_with('$') {
            section = if line.starts_with("$End") { String::new() } else { line.trim().to_string() };
            first = true;
            "section marker".to_string()
        } else if std::mem::take(&mut first) {
            match section.as_str() {
                "$MeshFormat" => "format line",
                "$Nodes" | "$Elements" if v4 => "section header",
                _ => "count line",
            }
            .to_string()
        } else if let Some((class, left)) = pending.last_mut() {
            let c = class.to_string();
            *left -= 1;
            if *left == 0 {
                pending.pop();
            }
            format!("{c} ({version})")
        } else {
            let m: usize = fields.last().and_then(|f| f.parse().ok()).unwrap_or(0);
            let c = match section.as_str() {
                "$PhysicalNames" => "physical name",
                "$Entities" => "entity",
                "$Nodes" if v4 => {
                    pending.extend([("node coordinates", m), ("node tag", m)].into_iter().filter(|p| p.1 > 0));
                    "node block header"
                }
                "$Nodes" => "node",
                "$Elements" if v4 => {
                    pending.extend([("element", m)].into_iter().filter(|p| p.1 > 0));
                    "element block header"
                }
                _ => "element",
            };
            format!("{c} ({version})")
        };
        out.push(class);
    }
    out
}

/// Mutants that read as another mesh: (file, line, token, doubled), and why the format
/// allows them.
const ACCEPTED: &[(&str, usize, usize, bool, &str)] = &[(
    "gmsh/square_41.msh",
    19,
    9,
    false,
    "an entity line holds two lists, physical tags and bounding entities, each after its count. \
     Curve 1 '… 1 3 2 1 -2' (1 physical tag: 3; 2 bounding points: 1, -2) without its physical \
     tag reads '… 1 2 1 -2': 1 physical tag, 2; 1 bounding point, -2 (gmsh writes a curve's end \
     point negative, and a curve without a begin point has that one only). Its elements move \
     from group (1, 3) to (1, 2), which the format lets go unnamed",
)];

/// Tried, rejected on the mutated line, rejected on another line, read as the same mesh,
/// read as another mesh.
#[derive(Default, Debug)]
struct Tally {
    tried: usize,
    on_line: usize,
    elsewhere: usize,
    same_mesh: usize,
    accepted: usize,
}

#[test]
fn every_line_with_a_token_dropped_or_doubled_is_an_error_on_that_line() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut inputs = Vec::new();
    for f in ["tests/inputs/good_v22.msh", "gmsh/square.msh", "gmsh/square_p2.msh", "gmsh/square_41.msh"] {
        let text = std::fs::read_to_string(root.join(f)).unwrap();
        inputs.push((format!("{f} (CRLF)"), text.replace('\n', "\r\n")));
        inputs.push((f.to_string(), text));
    }
    let mut tally: BTreeMap<String, Tally> = BTreeMap::new();
    let mut wrong = Vec::new();
    for (name, text) in &inputs {
        let original = read_msh_bytes(text.as_bytes(), name, ReadOptions::default()).unwrap();
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        for (i, class) in classes(text).into_iter().enumerate() {
            let tokens: Vec<&str> = lines[i].split_whitespace().collect();
            let end = if lines[i].ends_with("\r\n") { "\r\n" } else { "\n" };
            for k in 0..tokens.len() {
                for doubled in [false, true] {
                    let mut t = tokens.clone();
                    if doubled {
                        t.insert(k, tokens[k])
                    } else {
                        t.remove(k);
                    }
                    let mutant: String = lines[..i].concat() + &t.join(" ") + end + &lines[i + 1..].concat();
                    let row = tally.entry(class.clone()).or_default();
                    row.tried += 1;
                    let what = format!("{name}:{} with token {} {}", i + 1, k + 1, if doubled { "doubled" } else { "dropped" });
                    match read_msh_bytes(mutant.as_bytes(), name, ReadOptions::default()) {
                        Err(e) if e.at == Location::Line(i + 1) => row.on_line += 1,
                        Err(e) => {
                            row.elsewhere += 1;
                            wrong.push(format!("{what}: {e}"));
                        }
                        Ok(m) if m == original => row.same_mesh += 1,
                        Ok(_) => {
                            row.accepted += 1;
                            let file = name.trim_end_matches(" (CRLF)");
                            if !ACCEPTED.iter().any(|a| (a.0, a.1, a.2, a.3) == (file, i + 1, k + 1, doubled)) {
                                wrong.push(format!("{what}: read as another mesh"));
                            }
                        }
                    }
                }
            }
        }
    }
    for (class, t) in &tally {
        println!("{class:<30} {t:?}");
    }
    assert!(tally.values().map(|t| t.tried).sum::<usize>() > 5000);
    assert!(wrong.is_empty(), "{} mutants not rejected on their line:\n{}", wrong.len(), wrong.join("\n"));
    assert_eq!(tally.values().map(|t| t.accepted).sum::<usize>(), 2 * ACCEPTED.len(), "each accepted mutant, LF and CRLF");
}

/// The rule on the writer's output of every small committed mesh, as the fuzz target checks it
/// on what it finds: every line's last token dropped or doubled is an error on that line.
#[test]
fn the_rewritten_committed_meshes_keep_the_rule_on_every_line() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut mutants = 0;
    for dir in ["gmsh", "fuzz/seeds", "tests/inputs"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let Ok(mesh) = mrbench::mesh::read_msh(&path, ReadOptions::default()) else { continue };
            if mesh.nodes.len() <= 300 {
                mutants += crate::mesh_rewrite::rewrite_keeps_the_line_rule(&mesh, usize::MAX)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
        }
    }
    assert!(mutants > 5000, "{mutants}");
}
