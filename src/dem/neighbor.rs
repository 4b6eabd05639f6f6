//! Neighbour lists: a cell list builds a Verlet list of radius r_c + skin, rebuilt only when
//! some particle has moved more than skin/2 since the last build (then no pair inside r_c can
//! be missing from the list).
//!
//! Both lists are *half* (each pair once, j > i): the pair loops add a pair's force to i and
//! subtract it from j ([`super::kernels`]). The dipole list's rows are split into blocks of
//! about equal work for the blocked, thread-count-independent sums. The contact list, much
//! shorter, carries each contact's state between steps.

use super::particles::{Faces, Particles, SimBox};
use rayon::prelude::*;

/// A list in compressed rows: the neighbours of i are `j[start[i]..start[i + 1]]`, each row
/// padded with i itself to a multiple of [`PAD`] entries (the pair loops skip r = 0).
#[derive(Clone, Debug, Default)]
pub struct Csr {
    pub start: Vec<usize>,
    pub j: Vec<u32>,
    /// Entries that are real pairs (without the padding).
    pub real: usize,
}

/// Row length multiple of the dipole list (the vector width of the pair loops).
pub const PAD: usize = 8;

impl Csr {
    pub fn row(&self, i: usize) -> &[u32] {
        &self.j[self.start[i]..self.start[i + 1]]
    }
    /// Real pairs in the list.
    pub fn pairs(&self) -> usize {
        self.real
    }
}

/// Cells of side ≥ `reach` over the box; particle indices sorted by cell.
struct Cells {
    n: [usize; 3],
    side: [f64; 3],
    /// Particles of cell c are `order[first[c]..first[c + 1]]`.
    first: Vec<usize>,
    order: Vec<u32>,
}

impl Cells {
    fn new(p: &Particles, sbox: &SimBox, reach: f64) -> Self {
        let mut n = [1usize; 3];
        let mut side = [0.0; 3];
        for k in 0..3 {
            let l = sbox.length(k);
            n[k] = ((l / reach).floor() as usize).clamp(1, 1 << 10);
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
        Cells { n, side, first, order }
    }

    /// The cells within one cell of `c` on every axis (wrapping on periodic axes), each once.
    fn around(&self, i: usize, p: &Particles, sbox: &SimBox, out: &mut Vec<usize>) {
        out.clear();
        let mut c = [0isize; 3];
        for k in 0..3 {
            let t = ((p.x[k][i] - sbox.lo[k]) / self.side[k]).floor();
            c[k] = (t.max(0.0) as isize).min(self.n[k] as isize - 1);
        }
        let mut range = [[0isize; 3]; 3];
        let mut len = [0usize; 3];
        for k in 0..3 {
            let nk = self.n[k] as isize;
            let mut v = Vec::with_capacity(3);
            for d in -1..=1 {
                let mut q = c[k] + d;
                if sbox.faces[k] == Faces::Periodic {
                    q = q.rem_euclid(nk);
                } else if q < 0 || q >= nk {
                    continue;
                }
                if !v.contains(&q) {
                    v.push(q);
                }
            }
            len[k] = v.len();
            range[k][..v.len()].copy_from_slice(&v);
        }
        for a in 0..len[2] {
            for b in 0..len[1] {
                for d in 0..len[0] {
                    let cell = (range[2][a] as usize * self.n[1] + range[1][b] as usize) * self.n[0] + range[0][d] as usize;
                    out.push(cell);
                }
            }
        }
        out.sort_unstable();
    }
}

/// The Verlet lists of a system and the positions they were built at.
#[derive(Clone, Debug)]
pub struct NeighborList {
    /// Dipole cutoff r_c, m (`None`: all pairs, no list).
    pub cutoff: Option<f64>,
    pub skin: f64,
    /// Whether the dipole rows are full (every j ≠ i within reach) rather than half (j > i);
    /// set from N by [`super::kernels::full_for`].
    pub full: bool,
    /// List of pairs within r_c + skin: half (j > i) or full.
    pub dipole: Csr,
    /// Half rows: the rows split into blocks of about equal pair counts (for the blocked pair
    /// loops). Empty with full rows.
    pub blocks: Vec<std::ops::Range<usize>>,
    /// Full rows: the order the loops visit them in, by cell (neighbours near in memory).
    pub visit: Vec<u32>,
    /// A split of the dipole loop (multiple time stepping, [`super::system::FarField`]): the
    /// near radius r_in, m, and the list of pairs within r_in + skin (rows as in `dipole`).
    pub near_cut: Option<f64>,
    pub near: Csr,
    pub near_blocks: Vec<std::ops::Range<usize>>,
    /// Half list (i < j) of pairs within Rᵢ + Rⱼ + skin, or within r_in + skin where that is
    /// farther (a split loop's near radius): the contact candidates.
    pub contact: Vec<(u32, u32)>,
    /// Sphere–wall candidates (sphere, face 2k + side, side 0 the low wall of axis k), in that
    /// order: spheres whose centre is within R + 1.5·skin of a wall at the build, so every
    /// sphere within R + skin of a wall before the next build is in the list.
    pub walls: Vec<(u32, u8)>,
    /// Positions at the last build.
    built_at: [Vec<f64>; 3],
    pub builds: usize,
}

impl NeighborList {
    /// Build the lists for `p` in `sbox` (`near_cut`: also the near list of a split loop).
    pub fn new(p: &Particles, sbox: &SimBox, cutoff: Option<f64>, skin: f64, near_cut: Option<f64>) -> Self {
        let mut list = NeighborList {
            cutoff,
            skin,
            full: super::kernels::full_for(p.len()),
            dipole: Csr::default(),
            blocks: Vec::new(),
            visit: Vec::new(),
            near_cut,
            near: Csr::default(),
            near_blocks: Vec::new(),
            contact: Vec::new(),
            walls: Vec::new(),
            built_at: [Vec::new(), Vec::new(), Vec::new()],
            builds: 0,
        };
        list.build(p, sbox);
        list
    }

    /// The sphere that would be farthest from where the list was built after moving by `u`,
    /// and that distance, m: the list holds every pair inside r_c and every contact while it is
    /// at most skin/2.
    pub fn reach_after(&self, p: &Particles, sbox: &SimBox, u: &[[f64; 3]]) -> (usize, f64) {
        let mut worst = (0, 0.0f64);
        for (i, ui) in u.iter().enumerate() {
            let mut d2 = 0.0;
            for k in 0..3 {
                let d = sbox.wrap_delta(k, p.x[k][i] + ui[k] - self.built_at[k][i]);
                d2 += d * d;
            }
            if d2 > worst.1 {
                worst = (i, d2);
            }
        }
        (worst.0, worst.1.sqrt())
    }

    /// Whether some particle moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, p: &Particles, sbox: &SimBox) -> bool {
        let half2 = 0.25 * self.skin * self.skin;
        if sbox.faces.contains(&Faces::Periodic) {
            return (0..p.len()).any(|i| {
                let mut d2 = 0.0;
                for k in 0..3 {
                    let d = sbox.wrap_delta(k, p.x[k][i] - self.built_at[k][i]);
                    d2 += d * d;
                }
                d2 > half2
            });
        }
        // Walls only: a straight loop the compiler vectorises (d² ≥ 0, so its bits order as
        // its values do and the maximum is an integer one).
        let (x, b) = (&p.x, &self.built_at);
        let d2 = |i: usize| (0..3).map(|k| (x[k][i] - b[k][i]) * (x[k][i] - b[k][i])).sum::<f64>();
        f64::from_bits((0..p.len()).map(|i| d2(i).to_bits()).max().unwrap_or(0)) > half2
    }

    /// The rows the dipole pair loops visit for `n` particles: the list, or all pairs.
    pub fn rows(&self, n: usize) -> super::kernels::Rows<'_> {
        if self.cutoff.is_some() { super::kernels::Rows::List(&self.dipole) } else { super::kernels::Rows::All(n) }
    }

    /// The pairs those rows hold (each once, padding left out; full rows evaluate each twice).
    pub fn dipole_pairs(&self, n: usize) -> usize {
        match self.cutoff {
            Some(_) if self.full => self.dipole.pairs() / 2,
            Some(_) => self.dipole.pairs(),
            None => n * n.saturating_sub(1) / 2,
        }
    }

    /// Run a dipole pair loop over these rows into `out` (one entry per particle): `work`
    /// computes one part into its buffer ([`super::kernels::Part`]); with full rows its inputs
    /// must be in visiting order ([`NeighborList::to_positions`]). Half rows go through
    /// [`super::kernels::blocked_sum`], full rows through [`super::kernels::gathered`]; both give
    /// the same result whatever the number of threads.
    pub fn pair_loop(
        &self,
        bufs: &mut Vec<Vec<super::kernels::Acc>>,
        out: &mut [[f64; 3]],
        work: impl Fn(&super::kernels::Part, &mut [super::kernels::Acc]) + Sync,
    ) {
        let n = out.len();
        self.run_loop(self.rows(n), &self.blocks, self.dipole_pairs(n), bufs, out, work);
    }

    /// The same over the near list (pairs within r_in + skin; empty without a split).
    pub fn near_pair_loop(
        &self,
        bufs: &mut Vec<Vec<super::kernels::Acc>>,
        out: &mut [[f64; 3]],
        work: impl Fn(&super::kernels::Part, &mut [super::kernels::Acc]) + Sync,
    ) {
        let rows = super::kernels::Rows::List(&self.near);
        self.run_loop(rows, &self.near_blocks, self.near_pairs(), bufs, out, work);
    }

    /// The pairs of the near list (each once).
    pub fn near_pairs(&self) -> usize {
        if self.full { self.near.pairs() / 2 } else { self.near.pairs() }
    }

    fn run_loop(
        &self,
        rows: super::kernels::Rows,
        blocks: &[std::ops::Range<usize>],
        pairs: usize,
        bufs: &mut Vec<Vec<super::kernels::Acc>>,
        out: &mut [[f64; 3]],
        work: impl Fn(&super::kernels::Part, &mut [super::kernels::Acc]) + Sync,
    ) {
        use super::kernels::{self, Part};
        if self.full {
            kernels::gathered(&self.visit, bufs, out, pairs, |range, buf| work(&Part { rows, range, full: true }, buf));
        } else {
            kernels::blocked_sum(blocks, bufs, out, pairs, |range, buf| work(&Part { rows, range, full: false }, buf));
        }
    }

    /// The particle of row (or position) `r` of the dipole list.
    pub fn particle(&self, r: usize) -> usize {
        if self.full { self.visit[r] as usize } else { r }
    }

    /// `src` (one value per particle) in the visiting order of full rows, into `dst`: the
    /// input arrays of a full loop.
    pub fn to_positions(&self, src: &[f64], dst: &mut Vec<f64>) {
        dst.clear();
        dst.extend(self.visit.iter().map(|&i| src[i as usize]));
    }

    /// Build the lists again at the present positions.
    pub fn build(&mut self, p: &Particles, sbox: &SimBox) {
        let n = p.len();
        let rmax = p.max_radius();
        // With a split loop the contact candidates also carry the near dipole pairs
        // (`System::contact_forces`): every pair within max(Rᵢ + Rⱼ, r_in) + skin.
        let near_cut = self.near_cut.unwrap_or(0.0);
        let contact_reach = (2.0 * rmax).max(near_cut) + self.skin;
        let dipole_reach = self.cutoff.map(|rc| rc + self.skin);
        let reach = dipole_reach.unwrap_or(0.0).max(contact_reach);
        let full = self.full;
        // All pairs: one cell unless a cutoff makes cells worth it.
        let cells = Cells::new(p, sbox, if dipole_reach.is_some() { reach } else { f64::INFINITY });
        // Coordinates in cell order: the candidates of a cell are then contiguous in memory.
        let order = &cells.order;
        let sx: [Vec<f64>; 3] = std::array::from_fn(|k| order.iter().map(|&i| p.x[k][i as usize]).collect());
        let sr: Vec<f64> = order.iter().map(|&i| p.radius[i as usize]).collect();
        let d2 = |q: usize, u: usize| -> f64 {
            let mut s = 0.0;
            for k in 0..3 {
                let d = sbox.wrap_delta(k, sx[k][q] - sx[k][u]);
                s += d * d;
            }
            s
        };
        let near_reach = self.near_cut.map(|r| r + self.skin);
        let periodic = sbox.faces.contains(&Faces::Periodic);
        let both_ends = full && (dipole_reach.is_some() || near_reach.is_some());
        let from_rows = dipole_reach.is_some_and(|d| d >= contact_reach);
        // Per position q (particle order[q]): its dipole row (particles, or positions for full
        // rows, which live in position space: neighbours near in memory as well as in space)
        // and its contact candidates j > i.
        let rows: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> = (0..n)
            .into_par_iter()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(around, r2s), q| {
                    let i = order[q] as usize;
                    let mut dip = Vec::new();
                    let mut con = Vec::new();
                    let mut near = Vec::new();
                    cells.around(i, p, sbox, around);
                    for &c in around.iter() {
                        let cand = cells.first[c]..cells.first[c + 1];
                        // Distances first (a straight loop over contiguous coordinates), then
                        // the rows appended without branches: `keep` advances the length.
                        r2s.clear();
                        if periodic {
                            r2s.extend(cand.clone().map(|u| d2(q, u)));
                        } else {
                            let (a, b, c) = (sx[0][q], sx[1][q], sx[2][q]);
                            let (xs, ys, zs) = (&sx[0][cand.clone()], &sx[1][cand.clone()], &sx[2][cand.clone()]);
                            r2s.extend(xs.iter().zip(ys).zip(zs).map(|((x, y), z)| {
                                let (dx, dy, dz) = (a - x, b - y, c - z);
                                dx * dx + dy * dy + dz * dz
                            }));
                        }
                        // Dipole rows as positions for now (u), particles only at the end.
                        if let Some(reach) = dipole_reach {
                            let reach2 = reach * reach;
                            let mut len = dip.len();
                            dip.resize(len + cand.len(), 0);
                            for (u, &r2) in cand.clone().zip(r2s.iter()) {
                                let j = order[u] as usize;
                                dip[len] = u as u32;
                                len += ((r2 < reach2) & (j != i) & (both_ends | (j > i))) as usize;
                            }
                            dip.truncate(len);
                        }
                        if from_rows {
                            continue;
                        }
                        for (u, &r2) in cand.zip(r2s.iter()) {
                            let j = order[u] as usize;
                            if let Some(reach) = near_reach
                                && (j > i || full)
                                && j != i
                                && r2 < reach * reach
                            {
                                near.push(if full { u as u32 } else { j as u32 });
                            }
                            let touch = (sr[q] + sr[u]).max(near_cut) + self.skin;
                            if j > i && r2 < touch * touch {
                                con.push(j as u32);
                            }
                        }
                    }
                    // Near and contact candidates lie inside the dipole reach: take them from the
                    // row (about a tenth of the candidates at the paper's density and 6 diameters).
                    if from_rows {
                        for &u in dip.iter() {
                            let (u, r2) = (u as usize, d2(q, u as usize));
                            let j = order[u] as usize;
                            if let Some(reach) = near_reach
                                && (j > i || full)
                                && r2 < reach * reach
                            {
                                near.push(if full { u as u32 } else { j as u32 });
                            }
                            let touch = (sr[q] + sr[u]).max(near_cut) + self.skin;
                            if j > i && r2 < touch * touch {
                                con.push(j as u32);
                            }
                        }
                    }
                    if !full {
                        dip.iter_mut().for_each(|u| *u = order[*u as usize]);
                    }
                    dip.sort_unstable();
                    con.sort_unstable();
                    near.sort_unstable();
                    (dip, con, near)
                },
            )
            .collect();
        let mut pos_of = vec![0u32; n];
        for (q, &i) in order.iter().enumerate() {
            pos_of[i as usize] = q as u32;
        }
        // Rows are by particle for half lists, by position for full ones.
        // `near`: the near rows, else the dipole rows.
        let csr = |near: bool| {
            let mut start = Vec::with_capacity(n + 1);
            start.push(0);
            let mut j = Vec::new();
            let mut real = 0;
            for r in 0..n {
                let q = &rows[if full { r } else { pos_of[r] as usize }];
                let row = if near { &q.2 } else { &q.0 };
                real += row.len();
                j.extend_from_slice(row);
                while (j.len() - start[r]) % PAD != 0 {
                    j.push(r as u32);
                }
                start.push(j.len());
            }
            Csr { start, j, real }
        };
        self.dipole = csr(false);
        self.near = if near_reach.is_some() { csr(true) } else { Csr::default() };
        self.contact.clear();
        for i in 0..n {
            let con = &rows[pos_of[i] as usize].1;
            self.contact.extend(con.iter().map(|&c| (i as u32, c)));
        }
        self.blocks = match self.cutoff {
            _ if full => Vec::new(),
            Some(_) => super::kernels::blocks_by_work(n, |i| self.dipole.start[i + 1] - self.dipole.start[i]),
            None => super::kernels::blocks_by_work(n, |i| n - i - 1),
        };
        self.near_blocks = if near_reach.is_some() && !full {
            super::kernels::blocks_by_work(n, |i| self.near.start[i + 1] - self.near.start[i])
        } else {
            Vec::new()
        };
        self.visit = if full { cells.order.clone() } else { Vec::new() };
        self.walls.clear();
        let near = 1.5 * self.skin;
        for i in 0..n {
            for k in 0..3 {
                if sbox.faces[k] != Faces::Walls {
                    continue;
                }
                let (lo, hi) = (p.x[k][i] - sbox.lo[k], sbox.hi[k] - p.x[k][i]);
                for (side, d) in [lo, hi].into_iter().enumerate() {
                    if d < p.radius[i] + near {
                        self.walls.push((i as u32, (2 * k + side) as u8));
                    }
                }
            }
        }
        self.built_at = p.x.clone();
        self.builds += 1;
    }
}
