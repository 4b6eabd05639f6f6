//! VTK XML unstructured grid (`.vtu`, ASCII) writer for ParaView, with point and cell data.

use super::{DataLocation, ElementKind, Mesh, ResultView};
use crate::error::Result;
use crate::io::write_atomic_with;
use std::io::Write;
use std::path::Path;

fn vtk_cell_type(k: ElementKind) -> u8 {
    match k {
        ElementKind::Point => 1,
        ElementKind::Line2 => 3,
        ElementKind::Line3 => 21,
        ElementKind::Tri3 => 5,
        ElementKind::Tri6 => 22,
        ElementKind::Quad4 => 9,
    }
}

/// Writes the 2D elements of `mesh` (triangles and quadrangles) as a `.vtu` file with a
/// `physical` cell array and `views` (element views refer to the same 2D elements).
pub fn write_vtu(path: &Path, mesh: &Mesh, views: &[ResultView]) -> Result<()> {
    write_atomic_with(path, |w| write_vtu_to(w, mesh, views))
}

fn write_vtu_to(w: &mut dyn Write, mesh: &Mesh, views: &[ResultView]) -> std::io::Result<()> {
    let blocks: Vec<_> = mesh.blocks.iter().filter(|b| b.kind.dim() == 2).collect();
    let ncells: usize = blocks.iter().map(|b| b.len()).sum();
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">"#)?;
    writeln!(w, "<UnstructuredGrid>\n<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{ncells}\">", mesh.nodes.len())?;
    writeln!(w, r#"<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">"#)?;
    for p in &mesh.nodes {
        writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "</DataArray></Points>\n<Cells>")?;
    writeln!(w, r#"<DataArray type="Int64" Name="connectivity" format="ascii">"#)?;
    for b in &blocks {
        for e in 0..b.len() {
            let line: Vec<String> = b.element(e).iter().map(|n| n.to_string()).collect();
            writeln!(w, "{}", line.join(" "))?;
        }
    }
    writeln!(w, "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">")?;
    let mut off = 0;
    for b in &blocks {
        for _ in 0..b.len() {
            off += b.kind.nodes();
            writeln!(w, "{off}")?;
        }
    }
    writeln!(w, "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">")?;
    for b in &blocks {
        for _ in 0..b.len() {
            writeln!(w, "{}", vtk_cell_type(b.kind))?;
        }
    }
    writeln!(w, "</DataArray>\n</Cells>")?;
    let write_views = |w: &mut dyn Write, loc: DataLocation, n: usize| -> std::io::Result<()> {
        for v in views.iter().filter(|v| v.location == loc) {
            let c = v.components.max(1);
            if v.values.len() != n * c {
                return Err(std::io::Error::other(format!(
                    "view \"{}\": {} values for {n} entities × {c}",
                    v.name,
                    v.values.len()
                )));
            }
            writeln!(w, r#"<DataArray type="Float64" Name="{}" NumberOfComponents="{c}" format="ascii">"#, v.name)?;
            for chunk in v.values.chunks(c) {
                let s: Vec<String> = chunk.iter().map(|x| format!("{x:e}")).collect();
                writeln!(w, "{}", s.join(" "))?;
            }
            writeln!(w, "</DataArray>")?;
        }
        Ok(())
    };
    writeln!(w, "<PointData>")?;
    write_views(w, DataLocation::Node, mesh.nodes.len())?;
    writeln!(w, "</PointData>\n<CellData>")?;
    writeln!(w, r#"<DataArray type="Int32" Name="physical" format="ascii">"#)?;
    for b in &blocks {
        for p in &b.physical {
            writeln!(w, "{p}")?;
        }
    }
    writeln!(w, "</DataArray>")?;
    write_views(w, DataLocation::Element, ncells)?;
    writeln!(w, "</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>")
}
