//! Sparse assembly of symmetric matrices over the free DOFs of a [`Space`], with the pattern
//! built once and reused (Newton steps, augmented-Lagrangian iterations, current sweeps).
//! Local matrices are computed in parallel (rayon) and added in element order, so results do
//! not depend on the number of threads.

use super::space::Space;
use rayon::prelude::*;

/// Elements per block of [`Pattern::assemble`]: their local matrices are computed in
/// parallel into one buffer, then added serially; a block's buffer (≤ 1.2 MB for P2) stays
/// in cache, where one buffer for all elements went to memory and back (and was allocated,
/// page by page, at every Newton step).
pub const ASSEMBLY_BLOCK: usize = 4096;

/// Lower-triangular CSC pattern of the matrix on the free DOFs, and where each element's
/// local entries land.
#[derive(Clone, Debug)]
pub struct Pattern {
    /// Free index of each DOF, or u32::MAX for a fixed (Dirichlet) DOF.
    pub free: Vec<u32>,
    pub n_free: usize,
    pub col_ptr: Vec<u32>,
    pub row_idx: Vec<u32>,
    /// (x, y) of every free DOF, m (for the nested-dissection ordering of the solver).
    pub coords: Vec<[f64; 2]>,
    /// For element e, local (a, b): position in `values` (u32::MAX if not stored: upper
    /// triangle or a fixed DOF).
    slots: Vec<u32>,
    nloc: usize,
}

/// A symmetric matrix on the free DOFs: lower triangle in CSC, with its pattern.
#[derive(Clone, Debug)]
pub struct SparseSym {
    pub values: Vec<f64>,
}

impl Pattern {
    /// Pattern for `space` with the DOFs in `fixed` (sorted or not) eliminated.
    pub fn new(space: &Space, fixed: &[u32]) -> Pattern {
        let mut free = vec![0u32; space.n_dofs];
        for &d in fixed {
            free[d as usize] = u32::MAX;
        }
        let mut n_free = 0u32;
        for f in free.iter_mut() {
            if *f != u32::MAX {
                *f = n_free;
                n_free += 1;
            }
        }
        let nloc = space.order.nodes();
        let ne = space.n_elements();
        // rows ≥ col of every column: counted, filled, then sorted and deduplicated in place
        let pair = |d: &[u32], a: usize, b: usize| {
            let (i, j) = (free[d[a] as usize], free[d[b] as usize]);
            (i != u32::MAX && j != u32::MAX && i >= j).then_some((i, j))
        };
        let mut start = vec![0u32; n_free as usize + 1];
        for e in 0..ne {
            let d = space.element_dofs(e);
            for a in 0..nloc {
                for b in 0..nloc {
                    if let Some((_, j)) = pair(d, a, b) {
                        start[j as usize + 1] += 1;
                    }
                }
            }
        }
        for j in 0..n_free as usize {
            start[j + 1] += start[j];
        }
        let mut rows = vec![0u32; start[n_free as usize] as usize];
        let mut next = start.clone();
        for e in 0..ne {
            let d = space.element_dofs(e);
            for a in 0..nloc {
                for b in 0..nloc {
                    if let Some((i, j)) = pair(d, a, b) {
                        rows[next[j as usize] as usize] = i;
                        next[j as usize] += 1;
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_free as usize + 1);
        let mut row_idx = Vec::with_capacity(rows.len() / 2);
        col_ptr.push(0u32);
        for j in 0..n_free as usize {
            let c = &mut rows[start[j] as usize..start[j + 1] as usize];
            c.sort_unstable();
            let first = row_idx.len();
            for &i in c.iter() {
                if row_idx.len() == first || row_idx.last() != Some(&i) {
                    row_idx.push(i);
                }
            }
            col_ptr.push(row_idx.len() as u32);
        }
        let mut slots = vec![u32::MAX; ne * nloc * nloc];
        for e in 0..ne {
            let d = space.element_dofs(e);
            for (la, &a) in d.iter().enumerate() {
                for (lb, &b) in d.iter().enumerate() {
                    let (i, j) = (free[a as usize], free[b as usize]);
                    if i != u32::MAX && j != u32::MAX && i >= j {
                        let (s, t) = (col_ptr[j as usize] as usize, col_ptr[j as usize + 1] as usize);
                        let k = s + row_idx[s..t].binary_search(&i).expect("pattern holds every pair");
                        slots[(e * nloc + la) * nloc + lb] = k as u32;
                    }
                }
            }
        }
        let mut coords = vec![[0.0; 2]; n_free as usize];
        for (d, &f) in free.iter().enumerate() {
            if f != u32::MAX {
                coords[f as usize] = space.coords[d];
            }
        }
        Pattern { free, n_free: n_free as usize, col_ptr, row_idx, coords, slots, nloc }
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Assembles Σₑ Kₑ from `local(e, &mut Kₑ)` (row-major nloc × nloc, symmetric), and the
    /// right-hand-side lift −Σₑ Kₑ u_fixed over the free DOFs, `fixed_values[d]` giving the
    /// value of every DOF d (only fixed DOFs are read).
    pub fn assemble(
        &self,
        space: &Space,
        local: impl Fn(usize, &mut [f64]) + Sync,
        fixed_values: Option<&[f64]>,
    ) -> (SparseSym, Vec<f64>) {
        let n = self.nloc;
        let ne = space.n_elements();
        let mut values = vec![0.0; self.nnz()];
        let mut lift = vec![0.0; self.n_free];
        // element matrices a block at a time (computed in parallel into a buffer that stays
        // in cache), then added in element order
        let mut locals = vec![0.0; ASSEMBLY_BLOCK.min(ne) * n * n];
        for start in (0..ne).step_by(ASSEMBLY_BLOCK) {
            let end = (start + ASSEMBLY_BLOCK).min(ne);
            let block = &mut locals[..(end - start) * n * n];
            block.par_chunks_mut(n * n).enumerate().for_each(|(i, k)| local(start + i, k));
            for e in start..end {
                let k = &block[(e - start) * n * n..(e - start + 1) * n * n];
                let slots = &self.slots[e * n * n..(e + 1) * n * n];
                for (s, v) in slots.iter().zip(k) {
                    if *s != u32::MAX {
                        values[*s as usize] += v;
                    }
                }
                if let Some(u) = fixed_values {
                    let d = space.element_dofs(e);
                    for (la, &a) in d.iter().enumerate() {
                        let i = self.free[a as usize];
                        if i == u32::MAX {
                            continue;
                        }
                        for (lb, &b) in d.iter().enumerate() {
                            if self.free[b as usize] == u32::MAX {
                                lift[i as usize] -= k[la * n + lb] * u[b as usize];
                            }
                        }
                    }
                }
            }
        }
        (SparseSym { values }, lift)
    }

    /// y = K x for the assembled lower-triangular symmetric matrix.
    pub fn mul(&self, k: &SparseSym, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n_free];
        for j in 0..self.n_free {
            for p in self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize {
                let i = self.row_idx[p] as usize;
                let v = k.values[p];
                y[i] += v * x[j];
                if i != j {
                    y[j] += v * x[i];
                }
            }
        }
        y
    }
}
