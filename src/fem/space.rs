//! The Lagrange space of a triangle mesh: DOF numbering, element DOF lists, DOF coordinates
//! and boundary DOFs. P1 DOFs are the triangle corners (the nodes the triangles use, numbered
//! compactly in node order); P2 adds one DOF per edge at its midpoint (straight edges; for a
//! gmsh 6-node mesh these are its mid-nodes).

use super::basis::{Affine, Order};
use crate::mesh::{ElementKind, Mesh};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Hash of an edge's corner pair: one multiply-rotate per word (Fx style). The std SipHash
/// took a third of `Space::new` on the 710k-DOF valve; the keys are our own DOF numbers,
/// so hash flooding is no concern.
#[derive(Default)]
struct EdgeHasher(u64);

impl Hasher for EdgeHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type EdgeMap<V> = HashMap<(u32, u32), V, BuildHasherDefault<EdgeHasher>>;

/// A scalar Lagrange space on the triangles of a mesh.
#[derive(Clone, Debug)]
pub struct Space {
    pub order: Order,
    pub n_dofs: usize,
    /// DOFs of element e: `dofs[e * order.nodes() .. (e + 1) * order.nodes()]`.
    pub dofs: Vec<u32>,
    /// (x, y) of every DOF, m.
    pub coords: Vec<[f64; 2]>,
    /// Affine map of every element.
    pub maps: Vec<Affine>,
    /// Physical tag of every element.
    pub physical: Vec<i32>,
    /// DOF of each mesh node used by the triangles (u32::MAX if unused).
    pub node_dof: Vec<u32>,
    /// Edge (sorted corner DOFs) → P2 edge DOF.
    edges: EdgeMap<u32>,
    /// DOFs on edges that belong to one triangle only.
    boundary: Vec<u32>,
}

impl Space {
    /// Builds the space on the mesh's triangle block (3- or 6-node; corners define geometry).
    pub fn new(mesh: &Mesh, order: Order) -> Result<Space, String> {
        let tri = mesh.triangles()?;
        let ne = tri.len();
        let mut node_dof = vec![u32::MAX; mesh.nodes.len()];
        let mut coords = Vec::new();
        for e in 0..ne {
            for &n in &tri.element(e)[..3] {
                if node_dof[n as usize] == u32::MAX {
                    node_dof[n as usize] = 0;
                }
            }
        }
        for (n, d) in node_dof.iter_mut().enumerate() {
            if *d != u32::MAX {
                *d = coords.len() as u32;
                coords.push([mesh.nodes[n][0], mesh.nodes[n][1]]);
            }
        }
        let mut maps = Vec::with_capacity(ne);
        let mut corners = Vec::with_capacity(ne * 3);
        for e in 0..ne {
            let n = tri.element(e);
            let c = [0, 1, 2].map(|k| [mesh.nodes[n[k] as usize][0], mesh.nodes[n[k] as usize][1]]);
            let m = Affine::new(c);
            if !(m.det > 0.0) {
                return Err(format!(
                    "triangle {} is {} (det J = {:e}); mrbench needs counter-clockwise triangles of positive area",
                    tri.tags[e],
                    if m.det == 0.0 { "degenerate" } else { "clockwise" },
                    m.det
                ));
            }
            maps.push(m);
            corners.extend(n[..3].iter().map(|&k| node_dof[k as usize]));
        }
        let mut edge_count: EdgeMap<(u32, u32)> = EdgeMap::with_capacity_and_hasher(ne * 2, Default::default());
        let mut dofs = Vec::with_capacity(ne * order.nodes());
        for e in 0..ne {
            let c = &corners[3 * e..3 * e + 3];
            dofs.extend_from_slice(c);
            for (a, b) in [(c[0], c[1]), (c[1], c[2]), (c[2], c[0])] {
                let key = (a.min(b), a.max(b));
                let next = (coords.len() + edge_count.len()) as u32;
                let entry = edge_count.entry(key).or_insert((next, 0));
                entry.1 += 1;
                if order == Order::P2 {
                    dofs.push(entry.0);
                }
            }
        }
        let mut edges = EdgeMap::default();
        let mut n_dofs = coords.len();
        if order == Order::P2 {
            let mut list: Vec<((u32, u32), u32)> = edge_count.iter().map(|(k, v)| (*k, v.0)).collect();
            list.sort_by_key(|x| x.1);
            let mids: Vec<[f64; 2]> = list
                .iter()
                .map(|((a, b), _)| {
                    let (p, q) = (coords[*a as usize], coords[*b as usize]);
                    [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]
                })
                .collect();
            coords.extend(mids);
            n_dofs = coords.len();
            edges = list.into_iter().collect();
        }
        let mut boundary: Vec<u32> = edge_count
            .iter()
            .filter(|(_, v)| v.1 == 1)
            .flat_map(|((a, b), v)| {
                let mut d = vec![*a, *b];
                if order == Order::P2 {
                    d.push(v.0);
                }
                d
            })
            .collect();
        boundary.sort_unstable();
        boundary.dedup();
        Ok(Space { order, n_dofs, dofs, coords, maps, physical: tri.physical.clone(), node_dof, edges, boundary })
    }

    pub fn n_elements(&self) -> usize {
        self.maps.len()
    }

    /// DOFs of element `e`.
    pub fn element_dofs(&self, e: usize) -> &[u32] {
        let n = self.order.nodes();
        &self.dofs[e * n..(e + 1) * n]
    }

    /// DOFs on the boundary of the triangulation (edges of one triangle only), sorted.
    pub fn boundary_dofs(&self) -> &[u32] {
        &self.boundary
    }

    /// DOFs on the line elements of physical group `tag`, sorted; empty if the group has no
    /// line elements.
    pub fn group_dofs(&self, mesh: &Mesh, tag: i32) -> Vec<u32> {
        let mut out: Vec<u32> = self.group_edges(mesh, tag).into_iter().flatten().collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The edges of the line elements of physical group `tag` that lie on the triangles:
    /// per edge its DOFs, the two corners first (in the line element's order) and, for P2,
    /// the edge DOF. Lines whose nodes no triangle uses are skipped.
    pub fn group_edges(&self, mesh: &Mesh, tag: i32) -> Vec<Vec<u32>> {
        let mut out = Vec::new();
        for kind in [ElementKind::Line2, ElementKind::Line3] {
            let Some(b) = mesh.block(kind) else { continue };
            for e in (0..b.len()).filter(|&e| b.physical[e] == tag) {
                let n = b.element(e);
                let (a, c) = (self.node_dof[n[0] as usize], self.node_dof[n[1] as usize]);
                if a == u32::MAX || c == u32::MAX {
                    continue;
                }
                let mut d = vec![a, c];
                if let Some(&m) = self.edges.get(&(a.min(c), a.max(c))) {
                    d.push(m);
                }
                out.push(d);
            }
        }
        out
    }

    /// Element area, m².
    pub fn area(&self, e: usize) -> f64 {
        0.5 * self.maps[e].det
    }
}
