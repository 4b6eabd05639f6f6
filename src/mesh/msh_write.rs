//! MSH 2.2 ASCII writer with result views (`$NodeData` / `$ElementData`), which gmsh opens
//! as post-processing views and GetDP reads as meshes.

use super::Mesh;
use crate::error::Result;
use crate::io::write_atomic_with;
use std::io::Write;
use std::path::Path;

/// Where a result view's values live.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataLocation {
    /// One value (or vector) per node, `$NodeData`.
    Node,
    /// One value (or vector) per element of the mesh's triangle block, `$ElementData`.
    Element,
}

/// A named field to write beside the mesh: `components` values per entity (1 scalar,
/// 3 vector), entity-major.
#[derive(Clone, Debug)]
pub struct ResultView<'a> {
    pub name: &'a str,
    pub location: DataLocation,
    pub components: usize,
    pub values: &'a [f64],
}

/// Writes `mesh` as MSH 2.2 ASCII with `views` appended; atomically. Element tags are
/// renumbered 1..n over the blocks in order; `$ElementData` refers to the 2D elements.
/// Coordinates are written in metres in the shortest form that reads back exactly.
pub fn write_msh22(path: &Path, mesh: &Mesh, views: &[ResultView]) -> Result<()> {
    write_atomic_with(path, |w| write_msh22_to(w, mesh, views))
}

/// [`write_msh22`] into any writer: the file's bytes, for a caller that keeps them in
/// memory (the fuzz target reads them back).
pub fn write_msh22_to(w: &mut dyn Write, mesh: &Mesh, views: &[ResultView]) -> std::io::Result<()> {
    writeln!(w, "$MeshFormat\n2.2 0 8\n$EndMeshFormat")?;
    let named: Vec<_> = mesh.groups.iter().filter(|g| g.name.is_some()).collect();
    if !named.is_empty() {
        writeln!(w, "$PhysicalNames\n{}", named.len())?;
        for g in named {
            writeln!(w, "{} {} \"{}\"", g.dim, g.tag, g.name.as_deref().unwrap_or(""))?;
        }
        writeln!(w, "$EndPhysicalNames")?;
    }
    writeln!(w, "$Nodes\n{}", mesh.nodes.len())?;
    for (i, p) in mesh.nodes.iter().enumerate() {
        writeln!(w, "{} {:e} {:e} {:e}", i + 1, p[0], p[1], p[2])?;
    }
    writeln!(w, "$EndNodes")?;
    let total: usize = mesh.blocks.iter().map(|b| b.len()).sum();
    writeln!(w, "$Elements\n{total}")?;
    let mut tag = 0usize;
    let mut surface_tags = Vec::new();
    for b in &mesh.blocks {
        for e in 0..b.len() {
            tag += 1;
            if b.kind.dim() == 2 {
                surface_tags.push(tag);
            }
            write!(w, "{tag} {} 2 {} {}", b.kind.gmsh_code(), b.physical[e], b.entity[e])?;
            for &n in b.element(e) {
                write!(w, " {}", n + 1)?;
            }
            writeln!(w)?;
        }
    }
    writeln!(w, "$EndElements")?;
    for v in views {
        let (section, entities): (&str, Vec<usize>) = match v.location {
            DataLocation::Node => ("NodeData", (1..=mesh.nodes.len()).collect()),
            DataLocation::Element => ("ElementData", surface_tags.clone()),
        };
        let c = v.components.max(1);
        if v.values.len() != entities.len() * c {
            return Err(std::io::Error::other(format!(
                "view \"{}\": {} values for {} entities × {c} components",
                v.name,
                v.values.len(),
                entities.len()
            )));
        }
        writeln!(w, "${section}\n1\n\"{}\"\n1\n0.0\n3\n0\n{c}\n{}", v.name, entities.len())?;
        for (k, t) in entities.iter().enumerate() {
            write!(w, "{t}")?;
            for x in &v.values[k * c..(k + 1) * c] {
                write!(w, " {x:e}")?;
            }
            writeln!(w)?;
        }
        writeln!(w, "$End{section}")?;
    }
    Ok(())
}
