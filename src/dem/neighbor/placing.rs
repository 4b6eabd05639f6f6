//! A grid of cells of side at least one diameter over the box, for the starts: placing spheres
//! without overlap (random sequential insertion) and separating overlapping ones (the sheared
//! start's push apart). The 27 cells around a point's, wrapped on periodic axes and cut at
//! walls, hold every sphere whose centre lies within one cell side of it.

use crate::dem::model::particles::{Faces, SimBox, Vec3};

/// The cells and the sphere indices each holds.
pub struct PlacingGrid<'a> {
    sbox: &'a SimBox,
    n: [usize; 3],
    cells: Vec<Vec<u32>>,
    /// A periodic axis of fewer than three cells, where two offsets can name one cell.
    repeats: bool,
}

impl<'a> PlacingGrid<'a> {
    /// An empty grid of ⌊L/side⌋ cells per axis (at least one), so that each cell's side is at
    /// least `side`.
    pub fn new(sbox: &'a SimBox, side: f64) -> Self {
        let n: [usize; 3] = std::array::from_fn(|k| ((sbox.length(k) / side).floor() as usize).max(1));
        let repeats = (0..3).any(|k| sbox.faces[k] == Faces::Periodic && n[k] < 3);
        PlacingGrid { sbox, n, cells: vec![Vec::new(); n[0] * n[1] * n[2]], repeats }
    }

    fn cell(&self, p: &Vec3) -> [usize; 3] {
        let (b, n) = (self.sbox, self.n);
        std::array::from_fn(|k| ((((p[k] - b.lo[k]) / b.length(k)) * n[k] as f64).floor().max(0.0) as usize).min(n[k] - 1))
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Files sphere `i` at `p` in its cell.
    pub fn insert(&mut self, p: &Vec3, i: u32) {
        let c = self.index(self.cell(p));
        self.cells[c].push(i);
    }

    /// Empties every cell.
    pub fn clear(&mut self) {
        self.cells.iter_mut().for_each(Vec::clear);
    }

    /// Calls `f` with each sphere filed in the cells around `p`'s, in a fixed order (the 27
    /// offsets, x fastest), each cell once (a periodic axis of fewer than three cells would
    /// name a cell twice); stops at the first `false` from `f` and returns whether none was.
    pub fn each_near(&self, p: &Vec3, mut f: impl FnMut(u32) -> bool) -> bool {
        let c = self.cell(p);
        for off in 0..27isize {
            let Some(q) = self.neighbour(c, off) else { continue };
            if self.repeats && (0..off).any(|o| self.neighbour(c, o) == Some(q)) {
                continue;
            }
            for &j in &self.cells[self.index(q)] {
                if !f(j) {
                    return false;
                }
            }
        }
        true
    }

    /// The cell at offset `off` (0..27: −1, 0, +1 on each axis, x fastest) from `c`: wrapped on
    /// a periodic axis, none beyond a wall.
    fn neighbour(&self, c: [usize; 3], off: isize) -> Option<[usize; 3]> {
        let d = [off % 3 - 1, off / 3 % 3 - 1, off / 9 - 1];
        let mut q = [0usize; 3];
        for k in 0..3 {
            let (v, nk) = (c[k] as isize + d[k], self.n[k] as isize);
            q[k] = if self.sbox.faces[k] == Faces::Periodic {
                v.rem_euclid(nk) as usize
            } else if v < 0 || v >= nk {
                return None;
            } else {
                v as usize
            };
        }
        Some(q)
    }
}
