use super::*;

/// Cells per reach on each axis: cells of side ≥ reach / SUB, a particle's candidates in the
/// cells within SUB of its own whose nearest points are within reach. With 2 the candidates
/// fill about 5³ cells of side reach / 2 instead of 3³ of side reach (42 % less volume), and the
/// finer cells order the particles (the pair loops' positions) more closely in space. At the
/// paper's 4-diameter cutoff cells of the whole reach would be 3 a side, every cell around
/// every other, and a row's neighbours would reach all over memory.
pub(super) const SUB: usize = 2;

/// Cells of side ≥ `reach` / [`SUB`] over the box; particle indices sorted by cell.
pub(super) struct Cells {
    pub(super) n: [usize; 3],
    pub(super) side: [f64; 3],
    pub(super) reach: f64,
    /// Particles of cell c are `order[first[c]..first[c + 1]]`.
    pub(super) first: Vec<usize>,
    pub(super) order: Vec<u32>,
}

impl Cells {
    pub(super) fn new(p: &Particles, sbox: &SimBox, reach: f64) -> Self {
        let mut n = [1usize; 3];
        let mut side = [0.0; 3];
        for k in 0..3 {
            let l = sbox.length(k);
            n[k] = ((SUB as f64 * l / reach).floor() as usize).clamp(1, 1 << 10);
            side[k] = l / n[k] as f64;
        }
        let cell_of = |i: usize| -> usize {
            let mut c = [0usize; 3];
            for k in 0..3 {
                let t = ((p.x[k][i] - sbox.lo[k]) / side[k]).floor();
                c[k] = (t.max(0.0) as usize).min(n[k] - 1);
            }
            (c[2] * n[1] + c[1]) * n[0] + c[0]
        };
        let ncell = n[0] * n[1] * n[2];
        let cells: Vec<usize> = (0..p.len()).map(cell_of).collect();
        let mut count = vec![0usize; ncell + 1];
        for &c in &cells {
            count[c + 1] += 1;
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let first = count.clone();
        let mut fill = count;
        let mut order = vec![0u32; p.len()];
        for (i, &c) in cells.iter().enumerate() {
            order[fill[c]] = i as u32;
            fill[c] += 1;
        }
        Cells { n, side, reach, first, order }
    }

    /// The positions of particle i's candidates: the cells within [`SUB`] cells of i's on every
    /// axis (wrapping on periodic axes) whose nearest point to i's cell is within the reach,
    /// each once, as ascending ranges of positions (neighbouring cells along x, consecutive
    /// in the order, make one range: a few long runs for the vector loops rather than many
    /// cells of two or three spheres). `cells` is scratch.
    pub(super) fn around(
        &self,
        i: usize,
        p: &Particles,
        sbox: &SimBox,
        cells: &mut Vec<usize>,
        out: &mut Vec<std::ops::Range<usize>>,
    ) {
        self.around_cells(i, p, sbox, SUB, self.reach, cells);
        self.runs(cells, out);
    }

    /// The positions of the cells within one of particle i's on every axis (wrapping on
    /// periodic axes), as [`Self::around`] gives them: every particle within `reach` of i when
    /// the cells are at least that wide ([`Self::neighbours_cover`]).
    #[cfg(target_arch = "x86_64")]
    pub(super) fn next_to(
        &self,
        i: usize,
        p: &Particles,
        sbox: &SimBox,
        cells: &mut Vec<usize>,
        out: &mut Vec<std::ops::Range<usize>>,
    ) {
        self.around_cells(i, p, sbox, 1, f64::INFINITY, cells);
        self.runs(cells, out);
    }

    /// Whether the cells next to a particle's ([`Self::next_to`]) hold every particle within
    /// `reach` of it: each cell is wider than `reach` on every axis (with a margin far above
    /// the round-off of placing a particle in its cell).
    #[cfg(target_arch = "x86_64")]
    pub(super) fn neighbours_cover(&self, reach: f64) -> bool {
        self.side.iter().all(|&s| s >= reach * (1.0 + 1e-9))
    }

    /// Ascending cells as ascending ranges of positions, neighbours in the order merged.
    pub(super) fn runs(&self, cells: &[usize], out: &mut Vec<std::ops::Range<usize>>) {
        out.clear();
        for &c in cells.iter() {
            let (a, b) = (self.first[c], self.first[c + 1]);
            match out.last_mut() {
                Some(r) if r.end == a => r.end = b,
                _ => out.push(a..b),
            }
        }
    }

    /// The cells within `sub` (at most [`SUB`]) of particle i's on every axis whose nearest
    /// point to i's cell is within `reach`, ascending: those of [`Self::around`] with [`SUB`]
    /// and the lists' reach.
    pub(super) fn around_cells(&self, i: usize, p: &Particles, sbox: &SimBox, sub: usize, reach: f64, out: &mut Vec<usize>) {
        debug_assert!(sub <= SUB);
        out.clear();
        let mut c = [0isize; 3];
        for k in 0..3 {
            let t = ((p.x[k][i] - sbox.lo[k]) / self.side[k]).floor();
            c[k] = (t.max(0.0) as isize).min(self.n[k] as isize - 1);
        }
        const W: usize = 2 * SUB + 1;
        // Per axis: the cells at offsets −SUB..=SUB (each once) and the gap to each, m.
        let mut range = [[(0usize, 0.0f64); W]; 3];
        let mut len = [0usize; 3];
        for k in 0..3 {
            let nk = self.n[k] as isize;
            for d in -(sub as isize)..=sub as isize {
                let mut q = c[k] + d;
                if sbox.faces[k] == Faces::Periodic {
                    q = q.rem_euclid(nk);
                } else if q < 0 || q >= nk {
                    continue;
                }
                let gap = (d.unsigned_abs().saturating_sub(1)) as f64 * self.side[k];
                match range[k][..len[k]].iter_mut().find(|(c, _)| *c == q as usize) {
                    // A periodic axis of few cells meets a cell from both sides: the nearer gap.
                    Some(e) => e.1 = e.1.min(gap),
                    None => {
                        range[k][len[k]] = (q as usize, gap);
                        len[k] += 1;
                    }
                }
            }
        }
        let reach2 = reach * reach;
        for &(cz, gz) in &range[2][..len[2]] {
            for &(cy, gy) in &range[1][..len[1]] {
                for &(cx, gx) in &range[0][..len[0]] {
                    if gx * gx + gy * gy + gz * gz < reach2 {
                        out.push((cz * self.n[1] + cy) * self.n[0] + cx);
                    }
                }
            }
        }
        out.sort_unstable();
    }
}
