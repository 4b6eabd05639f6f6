//! Sparse block LDLᵀ for symmetric positive definite matrices on a graph of spheres: one 3×3
//! block per sphere and one per edge (a contact candidate), as the implicit contact step's
//! Newton matrix D + k_n Σ n̂n̂ᵀ (`crate::dem::implicit`) is.
//!
//! Why not faer's sparse Cholesky: on these matrices (3000 unknowns, chains of 3×3 blocks,
//! a few thousand nonzero blocks) its simplicial path spends more time permuting the input and
//! checking indices than factoring (0.4 ms per factor and solve against ~0.05 ms of
//! arithmetic), and it works in scalars where every operation here is a 3×3 block.
//!
//! The elimination order is minimum degree on the sphere graph (chains are eliminated from
//! their ends, with no fill); the symbolic part (order, fill, where each update lands) is made
//! once per pattern, and each numeric factorisation reuses it. A block that is zero (an edge
//! left out of this matrix, as the implicit step's open contacts are, and the fill it would
//! cause) is skipped, not multiplied: the factor costs what the edges in use need, and its
//! result is the same, since every update skipped is an exact zero.

use std::collections::HashMap;

/// A 3×3 block, row major.
pub type B3 = [[f64; 3]; 3];

fn mul(a: &B3, b: &B3) -> B3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j]))
}

fn transpose(a: &B3) -> B3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

/// a bᵀ.
fn mul_t(a: &B3, b: &B3) -> B3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[j][0] + a[i][1] * b[j][1] + a[i][2] * b[j][2]))
}

/// a x.
pub fn mv(a: &B3, x: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
}

/// aᵀ x.
fn mtv(a: &B3, x: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[0][i] * x[0] + a[1][i] * x[1] + a[2][i] * x[2])
}

/// The inverse of a symmetric positive definite block, or `None` if a pivot is not positive.
pub fn inverse_spd(m: &B3) -> Option<B3> {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    let minor2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !(m[0][0] > 0.0 && minor2 > 0.0 && det > 0.0) {
        return None;
    }
    let s = 1.0 / det;
    Some([
        [c00 * s, (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * s, (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * s],
        [c01 * s, (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * s, (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * s],
        [c02 * s, (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * s, minor2 * s],
    ])
}

/// A factorisation bound to one graph: the symbolic part and the numeric blocks.
#[derive(Clone, Debug, Default)]
pub struct BlockLdl {
    n: usize,
    /// The graph it was made for (edges as given).
    edges: Vec<(u32, u32)>,
    /// Spheres in elimination order.
    order: Vec<u32>,
    /// Per sphere (by its place in `order`), its later neighbours at elimination as
    /// (sphere, slot of their block) in `start[p]..start[p + 1]`; after factoring, that slot
    /// holds L(later, this).
    start: Vec<u32>,
    later: Vec<(u32, u32)>,
    /// Per sphere (by place), the targets of its updates, one per pair (a, b) of later
    /// neighbours with a at or after b in its list: an off-diagonal slot, or −1 − a for a's
    /// diagonal block.
    ustart: Vec<u32>,
    update: Vec<i64>,
    /// The slot of each given edge.
    edge_slot: Vec<u32>,
    /// Numeric: diagonal blocks (then their inverses), off-diagonal blocks A(lo, hi) by sphere
    /// index (then L's).
    pub diag: Vec<B3>,
    pub off: Vec<B3>,
    /// Which off-diagonal blocks may be nonzero: set by [`Self::edge_block`] and by the updates
    /// of [`Self::factor`], cleared by [`Self::clear`]; the others are exact zeros.
    live: Vec<bool>,
}

impl BlockLdl {
    /// The symbolic factorisation of the graph of `n` spheres with `edges` (i ≠ j, each once).
    pub fn new(n: usize, edges: &[(u32, u32)]) -> Self {
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut slot_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(2 * edges.len());
        let key = |a: u32, b: u32| if a < b { (a, b) } else { (b, a) };
        let mut edge_slot = Vec::with_capacity(edges.len());
        for &(i, j) in edges {
            let next = slot_of.len() as u32;
            let s = *slot_of.entry(key(i, j)).or_insert_with(|| {
                adj[i as usize].push(j);
                adj[j as usize].push(i);
                next
            });
            edge_slot.push(s);
        }
        // Minimum degree, ties by index, with a lazy heap.
        let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(u32, u32)>> =
            (0..n as u32).map(|v| std::cmp::Reverse((adj[v as usize].len() as u32, v))).collect();
        let mut done = vec![false; n];
        let (mut order, mut start, mut later) = (Vec::with_capacity(n), vec![0u32], Vec::new());
        let mut pairs: Vec<Vec<i64>> = Vec::with_capacity(n);
        while let Some(std::cmp::Reverse((deg, v))) = heap.pop() {
            let vu = v as usize;
            if done[vu] || deg != adj[vu].len() as u32 {
                continue;
            }
            done[vu] = true;
            order.push(v);
            let nb = std::mem::take(&mut adj[vu]);
            for &a in &nb {
                later.push((a, slot_of[&key(a, v)]));
                let l = &mut adj[a as usize];
                l.retain(|&x| x != v);
            }
            // The eliminated sphere couples all its later neighbours (fill where new).
            let mut targets = Vec::with_capacity(nb.len() * (nb.len() + 1) / 2);
            for (x, &a) in nb.iter().enumerate() {
                for &b in &nb[..=x] {
                    if a == b {
                        targets.push(-1 - a as i64);
                        continue;
                    }
                    let next = slot_of.len() as u32;
                    let s = *slot_of.entry(key(a, b)).or_insert_with(|| {
                        adj[a as usize].push(b);
                        adj[b as usize].push(a);
                        next
                    });
                    targets.push(s as i64);
                }
            }
            pairs.push(targets);
            start.push(later.len() as u32);
            for &a in &nb {
                heap.push(std::cmp::Reverse((adj[a as usize].len() as u32, a)));
            }
        }
        let mut ustart = vec![0u32];
        let mut update = Vec::new();
        for t in pairs {
            update.extend(t);
            ustart.push(update.len() as u32);
        }
        let slots = slot_of.len();
        BlockLdl {
            n,
            edges: edges.to_vec(),
            order,
            start,
            later,
            ustart,
            update,
            edge_slot,
            diag: vec![[[0.0; 3]; 3]; n],
            off: vec![[[0.0; 3]; 3]; slots],
            live: vec![false; slots],
        }
    }

    /// Whether this was made for `n` spheres and these edges.
    pub fn fits(&self, n: usize, edges: impl ExactSizeIterator<Item = (u32, u32)>) -> bool {
        self.n == n && self.edges.len() == edges.len() && self.edges.iter().copied().eq(edges)
    }

    /// Zero the blocks (before assembling).
    pub fn clear(&mut self) {
        self.diag.iter_mut().for_each(|b| *b = [[0.0; 3]; 3]);
        for (b, live) in self.off.iter_mut().zip(&mut self.live) {
            if std::mem::take(live) {
                *b = [[0.0; 3]; 3];
            }
        }
    }

    /// The off-diagonal block A(lo, hi) of given edge `e` (lo < hi, its spheres); an edge whose
    /// block is never asked for stays out of the matrix.
    pub fn edge_block(&mut self, e: usize) -> &mut B3 {
        let s = self.edge_slot[e] as usize;
        self.live[s] = true;
        &mut self.off[s]
    }

    /// Factor the assembled blocks in place; `Err(sphere)` names a non-positive pivot.
    pub fn factor(&mut self) -> Result<(), usize> {
        // Per later neighbour in use: its place in the sphere's list, W_a and L_a.
        let mut used: Vec<(usize, B3, B3)> = Vec::new();
        for (p, &v) in self.order.iter().enumerate() {
            let vu = v as usize;
            let inv = inverse_spd(&self.diag[vu]).ok_or(vu)?;
            self.diag[vu] = inv;
            let nb = &self.later[self.start[p] as usize..self.start[p + 1] as usize];
            // W_a = A(a, v) (slots hold A(lo, hi) by sphere index), L_a = W_a D⁻¹, and the
            // Schur update A(a, b) −= W_a D⁻¹ W_bᵀ = L_a W_bᵀ, kept in (lo, hi) orientation.
            // A neighbour whose block is zero has L_a = 0 and adds nothing.
            used.clear();
            for (x, &(a, s)) in nb.iter().enumerate() {
                if self.live[s as usize] {
                    let b = self.off[s as usize];
                    let wa = if a < v { b } else { transpose(&b) };
                    used.push((x, wa, mul(&wa, &inv)));
                }
            }
            // The updates of pair (x, y ≤ x) of the list start at ustart[p], row by row.
            let base = self.ustart[p] as usize;
            for (q, &(x, ref wx, ref lx)) in used.iter().enumerate() {
                let a = nb[x].0;
                for &(y, ref wy, ref ly) in &used[..=q] {
                    let b = nb[y].0;
                    let target = self.update[base + x * (x + 1) / 2 + y];
                    let (upd, dst) = if target < 0 {
                        (mul_t(lx, wx), &mut self.diag[a as usize])
                    } else {
                        self.live[target as usize] = true;
                        let upd = if a < b { mul_t(lx, wy) } else { mul_t(ly, wx) };
                        (upd, &mut self.off[target as usize])
                    };
                    for r in 0..3 {
                        for c in 0..3 {
                            dst[r][c] -= upd[r][c];
                        }
                    }
                }
            }
            for &(x, _, ref lx) in &used {
                self.off[nb[x].1 as usize] = *lx;
            }
        }
        Ok(())
    }

    /// Solve with the factor, in place.
    pub fn solve(&self, x: &mut [[f64; 3]]) {
        for (p, &v) in self.order.iter().enumerate() {
            let xv = x[v as usize];
            for &(a, s) in &self.later[self.start[p] as usize..self.start[p + 1] as usize] {
                if !self.live[s as usize] {
                    continue;
                }
                let d = mv(&self.off[s as usize], &xv);
                for k in 0..3 {
                    x[a as usize][k] -= d[k];
                }
            }
        }
        for &v in &self.order {
            x[v as usize] = mv(&self.diag[v as usize], &x[v as usize]);
        }
        for (p, &v) in self.order.iter().enumerate().rev() {
            let mut xv = x[v as usize];
            for &(a, s) in &self.later[self.start[p] as usize..self.start[p + 1] as usize] {
                if !self.live[s as usize] {
                    continue;
                }
                let d = mtv(&self.off[s as usize], &x[a as usize]);
                for k in 0..3 {
                    xv[k] -= d[k];
                }
            }
            x[v as usize] = xv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_symmetric_block() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.25], [0.5, -0.25, 2.0]];
        let b = inverse_spd(&a).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15, "{i}{j}: {s}");
            }
        }
    }

    /// A graph with chains, a cycle, a hub and an isolated sphere; symmetric edge blocks
    /// −k n̂n̂ᵀ on a dominant diagonal: the solve against the matrix applied to a known x.
    #[test]
    fn solves_a_graph_with_cycles_and_fill() {
        let n = 12;
        let edges: Vec<(u32, u32)> =
            vec![(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (4, 6), (8, 1), (8, 5), (8, 9), (8, 10)];
        let mut rng = 1u64;
        let mut next = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let blocks: Vec<B3> = edges
            .iter()
            .map(|_| {
                let v = [next(), next(), next()];
                let s = 1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let u = v.map(|x| x * s);
                std::array::from_fn(|i| std::array::from_fn(|j| -200.0 * u[i] * u[j]))
            })
            .collect();
        let mut diag: Vec<B3> =
            (0..n).map(|_| std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 10.0 } else { 0.0 }))).collect();
        for (&(i, j), b) in edges.iter().zip(&blocks) {
            for r in 0..3 {
                for c in 0..3 {
                    diag[i as usize][r][c] -= b[r][c];
                    diag[j as usize][r][c] -= b[r][c];
                }
            }
        }
        let x: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
        let mut y: Vec<[f64; 3]> = (0..n).map(|i| mv(&diag[i], &x[i])).collect();
        for (&(i, j), b) in edges.iter().zip(&blocks) {
            let (a, c) = (mv(b, &x[j as usize]), mv(b, &x[i as usize]));
            for k in 0..3 {
                y[i as usize][k] += a[k];
                y[j as usize][k] += c[k];
            }
        }
        let y0 = y.clone();
        let mut f = BlockLdl::new(n, &edges);
        assert!(f.fits(n, edges.iter().copied()));
        f.clear();
        f.diag.clone_from(&diag);
        for (e, b) in blocks.iter().enumerate() {
            *f.edge_block(e) = *b;
        }
        f.factor().unwrap();
        f.solve(&mut y);
        for i in 0..n {
            for k in 0..3 {
                assert!((y[i][k] - x[i][k]).abs() < 1e-12, "{i}.{k}: {} against {}", y[i][k], x[i][k]);
            }
        }
        // Edges of the graph left out of the matrix (open contacts) change nothing: the same
        // graph with more edges, whose blocks are never set, solves the same system to the same
        // bits as when those blocks are set to zero and multiplied through.
        let mut more = edges.clone();
        more.extend([(0, 5), (2, 9), (3, 11), (9, 10), (6, 11)]);
        let mut g = BlockLdl::new(n, &more);
        let mut solve_with = |zeros: bool| {
            g.clear();
            g.diag.clone_from(&diag);
            for (e, b) in blocks.iter().enumerate() {
                *g.edge_block(e) = *b;
            }
            if zeros {
                (edges.len()..more.len()).for_each(|e| *g.edge_block(e) = [[0.0; 3]; 3]);
            }
            g.factor().unwrap();
            let mut z = y0.clone();
            g.solve(&mut z);
            z
        };
        let (skipped, multiplied) = (solve_with(false), solve_with(true));
        assert_eq!(skipped, multiplied);
        for i in 0..n {
            for k in 0..3 {
                assert!((skipped[i][k] - x[i][k]).abs() < 1e-12, "{i}.{k}: {} against {}", skipped[i][k], x[i][k]);
            }
        }
        // A singular matrix (no diagonal) names its pivot.
        f.clear();
        assert!(f.factor().is_err());
    }
}
