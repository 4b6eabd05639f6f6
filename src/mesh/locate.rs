//! Point location: which triangle holds a point, with its barycentric coordinates.
//!
//! A uniform bucket grid over the bounding box (about one triangle per cell) lists the
//! triangles whose bounding boxes overlap each cell; a query tests only the triangles of
//! the point's cell. Build is O(n), a query O(1) on meshes of bounded grading. Second-order
//! triangles are located by their corners (straight edges).

use super::{ElementBlock, Mesh, cross2};

/// A located point: element index in the triangle block and barycentric coordinates
/// λ (λ₀ + λ₁ + λ₂ = 1, all ≥ −tol) with respect to the element's corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    pub element: usize,
    pub barycentric: [f64; 3],
}

/// Bucket grid over the triangles of one block.
pub struct PointLocator<'m> {
    mesh: &'m Mesh,
    block: &'m ElementBlock,
    origin: [f64; 2],
    cell: [f64; 2],
    dims: [usize; 2],
    /// CSR: triangles of cell c are `items[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
    /// Barycentric tolerance: points this far outside still count as inside, so that points
    /// on shared edges and on the boundary are found despite round-off. The round-off in λ
    /// is about ε·|p|/h; 2²⁰ε ≈ 2.3e-10 covers elements down to 1e-5 of the coordinates.
    tol: f64,
}

impl<'m> PointLocator<'m> {
    /// Builds the grid over `block` (3- or 6-node triangles of `mesh`).
    pub fn new(mesh: &'m Mesh, block: &'m ElementBlock) -> Self {
        let n = block.len().max(1);
        let bb = mesh.bounding_box();
        let (w, h) = ((bb.max[0] - bb.min[0]).max(f64::MIN_POSITIVE), (bb.max[1] - bb.min[1]).max(f64::MIN_POSITIVE));
        // about one triangle per cell, cells as square as the box allows
        let nx = ((n as f64 * w / h).sqrt().ceil() as usize).clamp(1, 4096);
        let ny = (n.div_ceil(nx)).clamp(1, 4096);
        let cell = [w / nx as f64, h / ny as f64];
        let origin = [bb.min[0], bb.min[1]];
        let range = |lo: f64, hi: f64, k: usize, dims: usize| -> (usize, usize) {
            let a = ((lo - origin[k]) / cell[k]).floor().max(0.0) as usize;
            let b = ((hi - origin[k]) / cell[k]).floor().max(0.0) as usize;
            (a.min(dims - 1), b.min(dims - 1))
        };
        let boxes: Vec<[usize; 4]> = (0..block.len())
            .map(|e| {
                let c = corners(mesh, block, e);
                let (x0, x1) = range(c[0][0].min(c[1][0]).min(c[2][0]), c[0][0].max(c[1][0]).max(c[2][0]), 0, nx);
                let (y0, y1) = range(c[0][1].min(c[1][1]).min(c[2][1]), c[0][1].max(c[1][1]).max(c[2][1]), 1, ny);
                [x0, x1, y0, y1]
            })
            .collect();
        let mut count = vec![0u32; nx * ny + 1];
        for b in &boxes {
            for j in b[2]..=b[3] {
                for i in b[0]..=b[1] {
                    count[j * nx + i + 1] += 1;
                }
            }
        }
        for c in 1..count.len() {
            count[c] += count[c - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; *count.last().unwrap() as usize];
        for (e, b) in boxes.iter().enumerate() {
            for j in b[2]..=b[3] {
                for i in b[0]..=b[1] {
                    let c = j * nx + i;
                    items[fill[c] as usize] = e as u32;
                    fill[c] += 1;
                }
            }
        }
        PointLocator { mesh, block, origin, cell, dims: [nx, ny], start: count, items, tol: 1048576.0 * f64::EPSILON }
    }

    /// The triangle holding `p` (x, y in metres), or `None` outside the mesh. Where `p` lies
    /// on a shared edge, the first triangle found is returned.
    pub fn locate(&self, p: [f64; 2]) -> Option<Located> {
        let i = ((p[0] - self.origin[0]) / self.cell[0]).floor();
        let j = ((p[1] - self.origin[1]) / self.cell[1]).floor();
        // allow a point on the far boundary of the box
        let fix = |v: f64, d: usize| -> Option<usize> {
            if v < -1.0 || v > d as f64 || v.is_nan() { None } else { Some((v.max(0.0) as usize).min(d - 1)) }
        };
        let (i, j) = (fix(i, self.dims[0])?, fix(j, self.dims[1])?);
        let c = j * self.dims[0] + i;
        self.items[self.start[c] as usize..self.start[c + 1] as usize].iter().find_map(|&e| {
            let l = barycentric(corners(self.mesh, self.block, e as usize), p);
            (l[0].min(l[1]).min(l[2]) >= -self.tol).then_some(Located { element: e as usize, barycentric: l })
        })
    }
}

fn corners(mesh: &Mesh, block: &ElementBlock, e: usize) -> [[f64; 3]; 3] {
    let n = block.element(e);
    [mesh.nodes[n[0] as usize], mesh.nodes[n[1] as usize], mesh.nodes[n[2] as usize]]
}

/// Barycentric coordinates of `p` in triangle `t` (xy plane).
pub fn barycentric(t: [[f64; 3]; 3], p: [f64; 2]) -> [f64; 3] {
    let q = [p[0], p[1], 0.0];
    let area = cross2(t[0], t[1], t[2]);
    let l1 = cross2(t[0], q, t[2]) / area;
    let l2 = cross2(t[0], t[1], q) / area;
    [1.0 - l1 - l2, l1, l2]
}
