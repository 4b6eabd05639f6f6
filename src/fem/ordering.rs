//! Fill-reducing ordering for the sparse Cholesky: geometric nested dissection from the DOF
//! coordinates.
//!
//! A set of DOFs is cut in two by a line x = const or y = const; the vertex separator is the
//! row of DOFs on one side that touch the cut (those with a neighbour across it). The two
//! halves without the separator are ordered recursively, then the separator last, so that
//! eliminating one half never fills the other (George 1973). Among all cuts on both axes
//! that leave at least [`MIN_SIDE`] of the DOFs on either side, the one with the smallest
//! separator relative to its balance, |S| / (4 f (1 − f)) with f the left fraction, is
//! taken: on the graded valve meshes the median cut often runs through the finest part of
//! the mesh, and a cut a little off the median is much shorter there. Every cut position of
//! an axis is scored in one pass over the piece's edges (a DOF at rank i along the axis
//! whose in-piece neighbours reach ranks [lo, hi] lies on the left separator of the cuts
//! m ∈ (i, hi] and on the right separator of m ∈ (lo, i]), and the DOFs are kept sorted on
//! both axes through the recursion by stable partitions, so each level costs O(n + edges)
//! after one sort. Pieces of at most [`LEAF`] DOFs are not cut.
//!
//! On a 2D mesh the separators have O(√n) DOFs, which bounds the factor's fill by
//! O(n log n) and its flops by O(n^1.5); AMD gives no such bound, and on the valve meshes at
//! 180k and 710k DOFs its factor needed 1.4× and 2× the flops of this one (ARCHITECTURE.md).

/// Pieces this small are not cut further.
pub const LEAF: usize = 16;

/// Smallest fraction of a piece's DOFs on either side of a cut.
pub const MIN_SIDE: f64 = 0.3;

/// The nested-dissection order of a graph whose vertex `v` sits at `coords[v]`, with
/// adjacency `adj[adj_ptr[v]..adj_ptr[v + 1]]` (symmetric; the diagonal may be present).
/// Returns `order` with `order[new] = old`.
pub fn nested_dissection(adj_ptr: &[u32], adj: &[u32], coords: &[[f64; 2]]) -> Vec<u32> {
    let n = coords.len();
    assert_eq!(adj_ptr.len(), n + 1);
    // renumber along a Z-order curve first, so that neighbours sit near each other in memory
    // (the cuts read every DOF's neighbours' labels; in gmsh's numbering that was cache
    // misses)
    let z = z_order(coords);
    let mut z_of = vec![0u32; n];
    for (i, &v) in z.iter().enumerate() {
        z_of[v as usize] = i as u32;
    }
    let mut ptr = Vec::with_capacity(n + 1);
    let mut nbr = Vec::with_capacity(adj.len());
    ptr.push(0u32);
    for &v in &z {
        let v = v as usize;
        nbr.extend(
            adj[adj_ptr[v] as usize..adj_ptr[v + 1] as usize]
                .iter()
                .map(|&u| z_of[u as usize])
                .filter(|&u| u as usize != z_of[v] as usize),
        );
        ptr.push(nbr.len() as u32);
    }
    let xy: Vec<[f64; 2]> = z.iter().map(|&v| coords[v as usize]).collect();
    let mut order = dissect(&ptr, &nbr, &xy);
    for v in order.iter_mut() {
        *v = z[*v as usize];
    }
    order
}

/// The vertices sorted along the Z-order (Morton) curve of their coordinates.
fn z_order(coords: &[[f64; 2]]) -> Vec<u32> {
    let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in coords {
        for k in 0..2 {
            min[k] = min[k].min(c[k]);
            max[k] = max[k].max(c[k]);
        }
    }
    let spread = |x: u64| {
        let mut x = x & 0xffff_ffff;
        x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
        x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
        x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        x = (x | (x << 2)) & 0x3333_3333_3333_3333;
        (x | (x << 1)) & 0x5555_5555_5555_5555
    };
    let q = |x: f64, k: usize| {
        let w = max[k] - min[k];
        if w > 0.0 { ((x - min[k]) / w * 4_294_967_295.0) as u64 } else { 0 }
    };
    let mut keyed: Vec<(u64, u32)> =
        coords.iter().enumerate().map(|(v, c)| (spread(q(c[0], 0)) | (spread(q(c[1], 1)) << 1), v as u32)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, v)| v).collect()
}

fn dissect(adj_ptr: &[u32], adj: &[u32], coords: &[[f64; 2]]) -> Vec<u32> {
    let n = coords.len();
    let mut order = vec![0u32; n];
    // the piece's DOFs sorted along x and along y, in the same range as in `order`
    let mut sorted: [Vec<u32>; 2] = [0, 1].map(|axis| {
        let mut keyed: Vec<(f64, u32)> = (0..n as u32).map(|v| (coords[v as usize][axis], v)).collect();
        keyed.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        keyed.into_iter().map(|(_, v)| v).collect()
    });
    // label[v]: the piece (or side, or separator) v was last put in, so that neighbours
    // outside the piece being cut are told apart from those inside it
    let mut label = vec![0u32; n];
    let mut next_label = 1u32;
    let mut rank = vec![0u32; n];
    let (mut count_left, mut count_right) = (Vec::new(), Vec::new());
    let mut scratch = Vec::new();
    let mut stack = vec![(0usize, n)];
    while let Some((lo, hi)) = stack.pop() {
        let np = hi - lo;
        if np <= LEAF {
            order[lo..hi].copy_from_slice(&sorted[0][lo..hi]);
            continue;
        }
        let inside = next_label;
        next_label += 1;
        for &v in &sorted[0][lo..hi] {
            label[v as usize] = inside;
        }
        // the best cut: (score, axis, m, separator on the left)
        let (m_min, m_max) =
            (((np as f64 * MIN_SIDE).ceil() as usize).max(1), ((np as f64 * (1.0 - MIN_SIDE)) as usize).min(np - 1));
        let mut best = (f64::INFINITY, 0usize, np / 2, true);
        for (axis, s) in sorted.iter().enumerate() {
            let piece = &s[lo..hi];
            for (i, &v) in piece.iter().enumerate() {
                rank[v as usize] = i as u32;
            }
            count_left.clear();
            count_left.resize(np + 1, 0i32);
            count_right.clear();
            count_right.resize(np + 1, 0i32);
            for (i, &v) in piece.iter().enumerate() {
                let (mut r_lo, mut r_hi) = (i, i);
                for &u in &adj[adj_ptr[v as usize] as usize..adj_ptr[v as usize + 1] as usize] {
                    if label[u as usize] == inside {
                        let r = rank[u as usize] as usize;
                        r_lo = r_lo.min(r);
                        r_hi = r_hi.max(r);
                    }
                }
                // v is on the left separator of cuts m ∈ (i, r_hi], on the right one of m ∈ (r_lo, i]
                if r_hi > i {
                    count_left[i + 1] += 1;
                    count_left[r_hi + 1] -= 1;
                }
                if r_lo < i {
                    count_right[r_lo + 1] += 1;
                    count_right[i + 1] -= 1;
                }
            }
            let (mut sl, mut sr) = (0i32, 0i32);
            for m in 0..=m_max {
                sl += count_left[m];
                sr += count_right[m];
                if m >= m_min {
                    let f = m as f64 / np as f64;
                    let score = sl.min(sr) as f64 / (4.0 * f * (1.0 - f));
                    if score < best.0 {
                        best = (score, axis, m, sl <= sr);
                    }
                }
            }
        }
        let (_, axis, m, sep_on_left) = best;
        let (left, right, sep) = (next_label, next_label + 1, next_label + 2);
        next_label += 3;
        for (i, &v) in sorted[axis][lo..hi].iter().enumerate() {
            label[v as usize] = if i < m { left } else { right };
        }
        let (side, other) = if sep_on_left { (lo..lo + m, right) } else { (lo + m..hi, left) };
        for &v in &sorted[axis][side] {
            if adj[adj_ptr[v as usize] as usize..adj_ptr[v as usize + 1] as usize].iter().any(|&u| label[u as usize] == other) {
                scratch.push(v);
            }
        }
        for &v in &scratch {
            label[v as usize] = sep;
        }
        // both sorted lists, stably: [left without the separator | right without it | …]
        let n_left = sorted[axis][lo..hi].iter().filter(|&&v| label[v as usize] == left).count();
        let n_right = np - n_left - scratch.len();
        let mut tmp = Vec::with_capacity(np);
        for s in sorted.iter_mut() {
            tmp.clear();
            tmp.extend(s[lo..hi].iter().filter(|&&v| label[v as usize] == left));
            tmp.extend(s[lo..hi].iter().filter(|&&v| label[v as usize] == right));
            s[lo..lo + tmp.len()].copy_from_slice(&tmp);
        }
        order[lo + n_left + n_right..hi].copy_from_slice(&scratch);
        scratch.clear();
        stack.push((lo, lo + n_left));
        stack.push((lo + n_left, lo + n_left + n_right));
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 5-point grid graph of an m × m square.
    fn grid(m: usize) -> (Vec<u32>, Vec<u32>, Vec<[f64; 2]>) {
        let (mut ptr, mut adj, mut xy) = (vec![0u32], Vec::new(), Vec::new());
        for j in 0..m {
            for i in 0..m {
                xy.push([i as f64, j as f64]);
                for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if a >= 0 && b >= 0 && (a as usize) < m && (b as usize) < m {
                        adj.push((b as usize * m + a as usize) as u32);
                    }
                }
                ptr.push(adj.len() as u32);
            }
        }
        (ptr, adj, xy)
    }

    #[test]
    fn is_a_permutation_whose_last_grid_line_of_dofs_splits_the_grid() {
        let m = 41;
        let (ptr, adj, xy) = grid(m);
        let order = nested_dissection(&ptr, &adj, &xy);
        let mut pos = vec![usize::MAX; m * m];
        for (i, &v) in order.iter().enumerate() {
            assert_eq!(pos[v as usize], usize::MAX, "{v} twice");
            pos[v as usize] = i;
        }
        assert!(pos.iter().all(|&p| p < m * m));
        // the top separator is as short as a grid line (the shortest balanced cut) and is
        // ordered last: without it the grid falls apart into pieces of at most 70 %
        let rest = m * m - m;
        let mut component = vec![usize::MAX; m * m];
        let mut sizes = Vec::new();
        for start in 0..m * m {
            if pos[start] >= rest || component[start] != usize::MAX {
                continue;
            }
            let (c, mut todo, mut size) = (sizes.len(), vec![start], 0);
            component[start] = c;
            while let Some(v) = todo.pop() {
                size += 1;
                for &u in &adj[ptr[v] as usize..ptr[v + 1] as usize] {
                    let u = u as usize;
                    if pos[u] < rest && component[u] == usize::MAX {
                        component[u] = c;
                        todo.push(u);
                    }
                }
            }
            sizes.push(size);
        }
        assert!(sizes.len() >= 2 && sizes.iter().all(|&s| s as f64 <= 0.7 * rest as f64), "{sizes:?}");
        let last: Vec<[f64; 2]> = order[rest..].iter().map(|&v| xy[v as usize]).collect();
        assert!(last.iter().all(|c| (15.0..=25.0).contains(&c[0]) || (15.0..=25.0).contains(&c[1])), "{last:?}");
    }
}
