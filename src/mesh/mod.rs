//! Unstructured 2D meshes from gmsh: reading (MSH 2.2 and 4.1, ASCII and binary), writing
//! (MSH 2.2 with result views, VTK `.vtu`), named regions from physical groups, and point
//! location for probes.
//!
//! # Conventions
//! * Coordinates are stored in metres: a reader multiplies the file's coordinates by
//!   [`ReadOptions::length_unit`] (metres per mesh unit).
//! * Nodes are indexed `0..n` in file order; the original gmsh tags are kept in
//!   [`Mesh::node_tags`].
//! * Elements are grouped into one [`ElementBlock`] per [`ElementKind`], in file order.
//!   Each element carries one physical tag and one elementary (entity) tag. An entity in
//!   several physical groups yields one element record per group, exactly as gmsh writes
//!   MSH 2.2; an element in no physical group (gmsh `-save_all`) has physical tag 0.
//! * Node ordering inside an element is gmsh's: corners first, then edge mid-nodes
//!   (0–1, 1–2, 2–0 for the 6-node triangle), which is also VTK's order.

pub mod builtin;
pub mod gmsh;
mod locate;
mod msh_read;
mod msh_write;
mod vtu;

pub use locate::{Located, PointLocator};
pub use msh_read::{ReadOptions, read_msh, read_msh_bytes};
pub use msh_write::{DataLocation, ResultView, write_msh22, write_msh22_to};
pub use vtu::write_vtu;

use serde::Serialize;
use std::fmt;

/// Element types mrbench reads, with their gmsh type numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum ElementKind {
    /// 1-node point (gmsh type 15).
    Point,
    /// 2-node line (gmsh type 1).
    Line2,
    /// 3-node second-order line (gmsh type 8).
    Line3,
    /// 3-node triangle (gmsh type 2), the P1 element.
    Tri3,
    /// 6-node second-order triangle (gmsh type 9), the P2 element.
    Tri6,
    /// 4-node quadrangle (gmsh type 3): read and written, rejected by the solvers.
    Quad4,
}

impl ElementKind {
    /// All kinds, in the order blocks are stored.
    pub const ALL: [ElementKind; 6] =
        [ElementKind::Point, ElementKind::Line2, ElementKind::Line3, ElementKind::Tri3, ElementKind::Tri6, ElementKind::Quad4];

    /// The kind of a gmsh element type number, `Err` with a name for types that exist in
    /// gmsh but that mrbench does not read, `Ok(None)` for numbers gmsh does not define.
    pub fn from_gmsh(code: i64) -> Result<Option<ElementKind>, &'static str> {
        Ok(Some(match code {
            15 => ElementKind::Point,
            1 => ElementKind::Line2,
            8 => ElementKind::Line3,
            2 => ElementKind::Tri3,
            9 => ElementKind::Tri6,
            3 => ElementKind::Quad4,
            4 => return Err("4-node tetrahedron"),
            5 => return Err("8-node hexahedron"),
            6 => return Err("6-node prism"),
            7 => return Err("5-node pyramid"),
            10 => return Err("9-node second-order quadrangle"),
            11 => return Err("10-node second-order tetrahedron"),
            16 => return Err("8-node second-order quadrangle"),
            12..=14 | 17..=140 => return Err("higher-order or 3D element"),
            _ => return Ok(None),
        }))
    }

    /// The gmsh type number.
    pub fn gmsh_code(self) -> i32 {
        match self {
            ElementKind::Point => 15,
            ElementKind::Line2 => 1,
            ElementKind::Line3 => 8,
            ElementKind::Tri3 => 2,
            ElementKind::Tri6 => 9,
            ElementKind::Quad4 => 3,
        }
    }

    /// Nodes per element.
    pub fn nodes(self) -> usize {
        match self {
            ElementKind::Point => 1,
            ElementKind::Line2 => 2,
            ElementKind::Line3 => 3,
            ElementKind::Tri3 => 3,
            ElementKind::Tri6 => 6,
            ElementKind::Quad4 => 4,
        }
    }

    /// Topological dimension (0 points, 1 lines, 2 surfaces).
    pub fn dim(self) -> u8 {
        match self {
            ElementKind::Point => 0,
            ElementKind::Line2 | ElementKind::Line3 => 1,
            ElementKind::Tri3 | ElementKind::Tri6 | ElementKind::Quad4 => 2,
        }
    }

    /// Number of corner (vertex) nodes; the geometry of a second-order element is taken
    /// from its corners (straight edges).
    pub fn corners(self) -> usize {
        match self {
            ElementKind::Point => 1,
            ElementKind::Line2 | ElementKind::Line3 => 2,
            ElementKind::Tri3 | ElementKind::Tri6 => 3,
            ElementKind::Quad4 => 4,
        }
    }

    /// Short lower-case name used in reports (`"tri3"`, `"line2"`, …).
    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Point => "point",
            ElementKind::Line2 => "line2",
            ElementKind::Line3 => "line3",
            ElementKind::Tri3 => "tri3",
            ElementKind::Tri6 => "tri6",
            ElementKind::Quad4 => "quad4",
        }
    }
}

impl fmt::Display for ElementKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// All elements of one kind, in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementBlock {
    pub kind: ElementKind,
    /// gmsh element tags.
    pub tags: Vec<u64>,
    /// Physical group tag of each element (0: none).
    pub physical: Vec<i32>,
    /// Elementary (entity) tag of each element.
    pub entity: Vec<i32>,
    /// Node indices (into [`Mesh::nodes`]), `kind.nodes()` per element.
    pub connectivity: Vec<u32>,
}

impl ElementBlock {
    fn new(kind: ElementKind) -> Self {
        ElementBlock { kind, tags: Vec::new(), physical: Vec::new(), entity: Vec::new(), connectivity: Vec::new() }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.tags.len()
    }

    /// Whether the block holds no element.
    pub fn is_empty(&self) -> bool {
        self.tags.is_empty()
    }

    /// Node indices of element `e`.
    pub fn element(&self, e: usize) -> &[u32] {
        let n = self.kind.nodes();
        &self.connectivity[e * n..(e + 1) * n]
    }
}

/// A physical group: a named (or numbered) set of elements of one dimension.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PhysicalGroup {
    pub dim: u8,
    pub tag: i32,
    /// Name from `$PhysicalNames`, if the file gives one.
    pub name: Option<String>,
}

/// Where a mesh came from: format version and encoding.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshFormat {
    /// `"2.2"` or `"4.1"`.
    pub version: String,
    pub binary: bool,
}

/// A 2D mesh (nodes may carry a z coordinate, which the 2D solvers require to be 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub format: MeshFormat,
    /// Node coordinates in metres.
    pub nodes: Vec<[f64; 3]>,
    /// gmsh node tag of each node.
    pub node_tags: Vec<u64>,
    /// One block per element kind present, in [`ElementKind::ALL`] order.
    pub blocks: Vec<ElementBlock>,
    /// Physical groups, sorted by (dim, tag).
    pub groups: Vec<PhysicalGroup>,
}

/// A region selector as a scene file writes it: a physical group name or tag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GroupRef {
    Name(String),
    Tag(i32),
}

impl fmt::Display for GroupRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GroupRef::Name(n) => write!(f, "\"{n}\""),
            GroupRef::Tag(t) => write!(f, "tag {t}"),
        }
    }
}

/// Summary of one physical group, as `mrbench mesh info` prints it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupSummary {
    pub name: Option<String>,
    pub tag: i32,
    pub dim: u8,
    pub elements: usize,
    /// Total length (dim 1, m) or area (dim 2, m²) with straight edges; 0 for points.
    pub measure: f64,
}

/// Axis-aligned bounding box, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BoundingBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Mesh {
    /// The block of `kind`, if the mesh has elements of that kind.
    pub fn block(&self, kind: ElementKind) -> Option<&ElementBlock> {
        self.blocks.iter().find(|b| b.kind == kind)
    }

    /// Element count per kind present.
    pub fn element_counts(&self) -> Vec<(ElementKind, usize)> {
        self.blocks.iter().map(|b| (b.kind, b.len())).collect()
    }

    /// The physical group a scene refers to, or `None`.
    pub fn group(&self, r: &GroupRef) -> Option<&PhysicalGroup> {
        match r {
            GroupRef::Name(n) => self.groups.iter().find(|g| g.name.as_deref() == Some(n.as_str())),
            GroupRef::Tag(t) => self.groups.iter().find(|g| g.tag == *t),
        }
    }

    /// Measure (length or area, straight edges) of element `e` of block `b`.
    pub fn element_measure(&self, b: &ElementBlock, e: usize) -> f64 {
        let nodes = b.element(e);
        let p = |i: usize| self.nodes[nodes[i] as usize];
        match b.kind {
            ElementKind::Point => 0.0,
            ElementKind::Line2 | ElementKind::Line3 => {
                let (a, c) = (p(0), p(1));
                ((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2) + (c[2] - a[2]).powi(2)).sqrt()
            }
            ElementKind::Tri3 | ElementKind::Tri6 => 0.5 * cross2(p(0), p(1), p(2)).abs(),
            ElementKind::Quad4 => 0.5 * (cross2(p(0), p(1), p(2)) + cross2(p(0), p(2), p(3))).abs(),
        }
    }

    /// Per-group element counts and measures, in group order.
    pub fn group_summaries(&self) -> Vec<GroupSummary> {
        self.groups
            .iter()
            .map(|g| {
                let mut elements = 0;
                let mut measure = 0.0;
                for b in self.blocks.iter().filter(|b| b.kind.dim() == g.dim) {
                    for e in 0..b.len() {
                        if b.physical[e] == g.tag {
                            elements += 1;
                            measure += self.element_measure(b, e);
                        }
                    }
                }
                GroupSummary { name: g.name.clone(), tag: g.tag, dim: g.dim, elements, measure }
            })
            .collect()
    }

    /// Per kind, how many elements are in no physical group (physical tag 0), and of how
    /// many; kinds where every element is in a group are left out. gmsh writes such
    /// elements for a geometry without physical groups and, beside the grouped ones, with
    /// `-save_all`, so the reader keeps them; no region holds them.
    pub fn untagged(&self) -> Vec<(ElementKind, usize, usize)> {
        self.blocks
            .iter()
            .map(|b| (b.kind, b.physical.iter().filter(|&&p| p == 0).count(), b.len()))
            .filter(|&(_, n, _)| n > 0)
            .collect()
    }

    /// The warning for [`Mesh::untagged`], for a caller that lists regions or solves by
    /// them to print: "12 of 400 tri3 elements are in no physical group (tag 0); no region
    /// holds them". `None` when every element is in a group.
    pub fn untagged_warning(&self) -> Option<String> {
        let counts: Vec<String> = self.untagged().iter().map(|(k, n, of)| format!("{n} of {of} {k}")).collect();
        (!counts.is_empty())
            .then(|| format!("{} elements are in no physical group (tag 0); no region holds them", counts.join(", ")))
    }

    /// Bounding box of all nodes (zeros for an empty mesh).
    pub fn bounding_box(&self) -> BoundingBox {
        if self.nodes.is_empty() {
            return BoundingBox { min: [0.0; 3], max: [0.0; 3] };
        }
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for p in &self.nodes {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        BoundingBox { min, max }
    }

    /// The triangle block (3- or 6-node) used by the 2D solvers, or an error naming what
    /// the mesh has instead.
    pub fn triangles(&self) -> Result<&ElementBlock, String> {
        let tri: Vec<&ElementBlock> =
            self.blocks.iter().filter(|b| matches!(b.kind, ElementKind::Tri3 | ElementKind::Tri6)).collect();
        match tri.as_slice() {
            [one] => Ok(one),
            [] if self.block(ElementKind::Quad4).is_some() => {
                Err("the mesh has 4-node quadrangles; mrbench solvers need triangles (mesh without Recombine)".into())
            }
            [] => Err("the mesh has no triangles".into()),
            _ => Err("the mesh mixes 3- and 6-node triangles; mesh with a single order".into()),
        }
    }
}

/// Twice the signed area of triangle (a, b, c) in the xy plane.
pub(crate) fn cross2(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gmsh_codes_round_trip() {
        for k in ElementKind::ALL {
            assert_eq!(ElementKind::from_gmsh(k.gmsh_code() as i64), Ok(Some(k)));
        }
        assert!(ElementKind::from_gmsh(4).is_err());
        assert_eq!(ElementKind::from_gmsh(999), Ok(None));
    }
}

/// How two meshes differ; all zeros for identical meshes.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MeshDiff {
    /// Node count difference plus element count differences per kind.
    pub count_mismatches: usize,
    /// Largest |Δx| over corresponding nodes (same index), metres.
    pub max_coordinate_difference: f64,
    /// Elements whose node list or physical tag differ.
    pub element_mismatches: usize,
    /// Physical groups present in one mesh only, or named differently.
    pub group_mismatches: usize,
}

impl Mesh {
    /// Compares node by node and element by element (same order).
    pub fn diff(&self, other: &Mesh) -> MeshDiff {
        let mut d = MeshDiff { count_mismatches: self.nodes.len().abs_diff(other.nodes.len()), ..Default::default() };
        for (a, b) in self.nodes.iter().zip(&other.nodes) {
            for k in 0..3 {
                d.max_coordinate_difference = d.max_coordinate_difference.max((a[k] - b[k]).abs());
            }
        }
        for kind in ElementKind::ALL {
            match (self.block(kind), other.block(kind)) {
                (None, None) => {}
                (Some(a), None) | (None, Some(a)) => d.count_mismatches += a.len(),
                (Some(a), Some(b)) => {
                    d.count_mismatches += a.len().abs_diff(b.len());
                    for e in 0..a.len().min(b.len()) {
                        if a.element(e) != b.element(e) || a.physical[e] != b.physical[e] {
                            d.element_mismatches += 1;
                        }
                    }
                }
            }
        }
        d.group_mismatches = self.groups.iter().filter(|g| !other.groups.contains(g)).count()
            + other.groups.iter().filter(|g| !self.groups.contains(g)).count();
        d
    }

    /// Largest |coordinate| over all nodes, metres.
    pub fn max_abs_coordinate(&self) -> f64 {
        self.nodes.iter().flat_map(|p| p.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }
}

impl Mesh {
    /// A structured triangulation of the rectangle [0, w] × [0, h] with nx × ny cells, each
    /// split into two 3-node triangles (physical group 1 "domain"), and its boundary as
    /// 2-node lines (physical group 2 "boundary"). For benchmarks and tests that need a mesh
    /// of a chosen size without gmsh.
    pub fn structured_rectangle(w: f64, h: f64, nx: usize, ny: usize) -> Mesh {
        Mesh::rectangle(w, h, nx, ny, false)
    }

    /// [`Mesh::structured_rectangle`] with each cell's diagonal pointing at the centre, so that
    /// for even nx and ny the mesh is its own mirror image about both centre lines: a solution
    /// with the rectangle's symmetry (the duct's four dead corners) keeps it, where one
    /// diagonal direction favours two opposite corners.
    pub fn mirrored_rectangle(w: f64, h: f64, nx: usize, ny: usize) -> Mesh {
        Mesh::rectangle(w, h, nx, ny, true)
    }

    fn rectangle(w: f64, h: f64, nx: usize, ny: usize, mirrored: bool) -> Mesh {
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        let mut nodes = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                nodes.push([w * i as f64 / nx as f64, h * j as f64 / ny as f64, 0.0]);
            }
        }
        let mut tri = ElementBlock::new(ElementKind::Tri3);
        let mut lines = ElementBlock::new(ElementKind::Line2);
        let mut tag = 0u64;
        let mut push = |b: &mut ElementBlock, phys: i32, conn: &[u32]| {
            tag += 1;
            b.tags.push(tag);
            b.physical.push(phys);
            b.entity.push(phys);
            b.connectivity.extend_from_slice(conn);
        };
        let mut boundary = Vec::new();
        for i in 0..nx {
            boundary.push([id(i, 0), id(i + 1, 0)]);
            boundary.push([id(i + 1, ny), id(i, ny)]);
        }
        for j in 0..ny {
            boundary.push([id(nx, j), id(nx, j + 1)]);
            boundary.push([id(0, j + 1), id(0, j)]);
        }
        for b in &boundary {
            push(&mut lines, 2, b);
        }
        for j in 0..ny {
            for i in 0..nx {
                if !mirrored || (2 * i < nx) == (2 * j < ny) {
                    push(&mut tri, 1, &[id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    push(&mut tri, 1, &[id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                } else {
                    push(&mut tri, 1, &[id(i, j), id(i + 1, j), id(i, j + 1)]);
                    push(&mut tri, 1, &[id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        }
        let n = nodes.len();
        Mesh {
            format: MeshFormat { version: "2.2".into(), binary: false },
            nodes,
            node_tags: (1..=n as u64).collect(),
            blocks: vec![lines, tri],
            groups: vec![
                PhysicalGroup { dim: 1, tag: 2, name: Some("boundary".into()) },
                PhysicalGroup { dim: 2, tag: 1, name: Some("domain".into()) },
            ],
        }
    }
}
