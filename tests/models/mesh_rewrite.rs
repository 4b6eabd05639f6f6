//! The line-structure rule on the writer's output, shared by `mesh_lines.rs` and the fuzz
//! target (`fuzz/fuzz_targets/msh_reader.rs` includes this file): a mesh written as MSH 2.2
//! ASCII reads back as the same mesh, and with the last token of any line dropped or doubled
//! it is an error on that line.

use mrbench::error::Location;
use mrbench::mesh::{Mesh, PhysicalGroup, ReadOptions, read_msh_bytes, write_msh22_to};

/// What a mesh is, without the tags that the writer renumbers: coordinates as bits, each
/// block's kind, physical and entity tags and connectivity, the groups.
type Shape<'m> = (Vec<[u64; 3]>, Vec<(&'static str, &'m [i32], &'m [i32], &'m [u32])>, &'m [PhysicalGroup]);

fn shape(m: &Mesh) -> Shape<'_> {
    let nodes = m.nodes.iter().map(|p| p.map(f64::to_bits)).collect();
    let blocks = m.blocks.iter().map(|b| (b.kind.name(), &b.physical[..], &b.entity[..], &b.connectivity[..])).collect();
    (nodes, blocks, &m.groups)
}

/// The file of `lines` with the last token of line `i` (from 0) dropped or doubled.
fn mutate(lines: &[&[u8]], i: usize, doubled: bool) -> Vec<u8> {
    let line = lines[i].strip_suffix(b"\n").unwrap_or(lines[i]);
    let start = line.iter().rposition(|&b| b == b' ').map_or(0, |p| p + 1);
    let mut out: Vec<u8> = lines[..i].concat();
    if doubled {
        out.extend_from_slice(line);
        out.push(b' ');
        out.extend_from_slice(&line[start..]);
    } else {
        out.extend_from_slice(line[..start].strip_suffix(b" ").unwrap_or(&line[..start]));
    }
    out.push(b'\n');
    out.extend(lines[i + 1..].concat());
    out
}

/// Writes `mesh`, reads it back, and mutates the last token of every line (of at most
/// `most` lines, evenly spaced, on a longer file); the first broken expectation, if any.
/// Returns the number of mutants read.
pub fn rewrite_keeps_the_line_rule(mesh: &Mesh, most: usize) -> Result<usize, String> {
    let mut text = Vec::new();
    write_msh22_to(&mut text, mesh, &[]).map_err(|e| e.to_string())?;
    let back = read_msh_bytes(&text, "rewritten.msh", ReadOptions::default()).map_err(|e| e.to_string())?;
    if shape(&back) != shape(mesh) {
        return Err("the rewritten mesh reads as another mesh".into());
    }
    let lines: Vec<&[u8]> = text.split_inclusive(|&b| b == b'\n').collect();
    let mut n = 0;
    for i in (0..lines.len()).step_by(lines.len().div_ceil(most).max(1)) {
        for doubled in [false, true] {
            let how = if doubled { "doubled" } else { "dropped" };
            match read_msh_bytes(&mutate(&lines, i, doubled), "mutant.msh", ReadOptions::default()) {
                Err(e) if e.at == Location::Line(i + 1) => n += 1,
                Err(e) => return Err(format!("line {} with its last token {how}: {e}", i + 1)),
                Ok(_) => return Err(format!("line {} with its last token {how} still reads", i + 1)),
            }
        }
    }
    Ok(n)
}
