//! Chain analysis: contacts, clusters, chain lengths, bond order and wall-to-wall chains.
//!
//! * Two spheres touch when their gap |r| − Rᵢ − Rⱼ is below `gap` (default 0.02 R); a sphere
//!   touches a wall when its gap to it is below `gap`.
//! * Clusters are the connected components of the contact graph (union-find); a chain's length
//!   is its cluster's number of spheres.
//! * Bond order ⟨P2(cos θ)⟩ = ⟨(3cos²θ − 1)/2⟩ over contacts, θ between the line of centres and
//!   the field: 1 for bonds all along the field, 0 for isotropic, −½ for all across.
//! * A wall-to-wall chain is a cluster that touches both walls normal to the field's main axis.

use crate::dem::model::particles::{Faces, Particles, SimBox, Vec3};
use crate::dem::neighbor::NeighborList;

/// The chain metrics of one configuration.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    pub step: u64,
    pub time_s: f64,
    /// Sphere–sphere contacts (gap below the tolerance).
    pub contacts: usize,
    /// Contacts per sphere, 2·contacts/N.
    pub coordination: f64,
    /// Clusters of two or more spheres.
    pub clusters: usize,
    /// Fraction of spheres touching no other.
    pub isolated_fraction: f64,
    /// Mean number of spheres per cluster, singletons included (N / components).
    pub mean_cluster_size: f64,
    pub largest_cluster: usize,
    /// ⟨P2(cos θ)⟩ of the contacts against the field (NaN without contacts).
    #[serde(deserialize_with = "crate::io::f64_or_nan")]
    pub bond_order_p2: f64,
    /// Fraction of spheres in clusters that touch both walls normal to the field.
    pub wall_to_wall_fraction: f64,
    pub kinetic_energy_j: f64,
    pub magnetic_energy_j: f64,
    pub elastic_energy_j: f64,
    /// Largest speed, m/s.
    pub max_speed_m_s: f64,
}

/// Union-find with path halving and union by size.
#[derive(Clone, Debug)]
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        UnionFind { parent: (0..n as u32).collect(), size: vec![1; n] }
    }
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] as usize != i {
            let g = self.parent[self.parent[i] as usize];
            self.parent[i] = g;
            i = g as usize;
        }
        i
    }
    pub fn union(&mut self, a: usize, b: usize) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a] < self.size[b] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b] = a as u32;
        self.size[a] += self.size[b];
    }
}

/// The contacts of a configuration: pairs (i < j) with gap below `gap`.
pub fn contacts(p: &Particles, sbox: &SimBox, gap: f64) -> Vec<(u32, u32)> {
    let list = NeighborList::new(p, sbox, Some(0.0), gap, None);
    list.contact
        .iter()
        .copied()
        .filter(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            let d2: f64 = (0..3).map(|k| sbox.wrap_delta(k, p.x[k][i] - p.x[k][j]).powi(2)).sum();
            d2.sqrt() - p.radius[i] - p.radius[j] < gap
        })
        .collect()
}

/// Cluster label (root index) of every sphere.
pub fn cluster_labels(n: usize, contacts: &[(u32, u32)]) -> Vec<usize> {
    let mut uf = UnionFind::new(n);
    for &(i, j) in contacts {
        uf.union(i as usize, j as usize);
    }
    (0..n).map(|i| uf.find(i)).collect()
}

/// Number of clusters of each size: `hist[s]` clusters of s spheres (index 0 unused).
pub fn chain_length_distribution(labels: &[usize]) -> Vec<usize> {
    let mut size = vec![0usize; labels.len()];
    for &l in labels {
        size[l] += 1;
    }
    let max = size.iter().copied().max().unwrap_or(0);
    let mut hist = vec![0usize; max + 1];
    for &s in &size {
        if s > 0 {
            hist[s] += 1;
        }
    }
    hist
}

/// The field's main axis (the largest component of `h`), for wall-to-wall chains.
pub fn main_axis(h: Vec3) -> usize {
    (0..3).max_by(|&a, &b| h[a].abs().total_cmp(&h[b].abs())).unwrap_or(2)
}

/// All the chain metrics except energies and time (filled by the caller).
pub fn metrics(p: &Particles, sbox: &SimBox, field: Vec3, gap: f64) -> Metrics {
    let n = p.len();
    let con = contacts(p, sbox, gap);
    let labels = cluster_labels(n, &con);
    let hist = chain_length_distribution(&labels);
    let hn = (field[0].powi(2) + field[1].powi(2) + field[2].powi(2)).sqrt();
    let e = if hn > 0.0 { [field[0] / hn, field[1] / hn, field[2] / hn] } else { [0.0, 0.0, 1.0] };
    let mut p2 = 0.0;
    for &(i, j) in &con {
        let (i, j) = (i as usize, j as usize);
        let d: Vec3 = std::array::from_fn(|k| sbox.wrap_delta(k, p.x[k][i] - p.x[k][j]));
        let c = (d[0] * e[0] + d[1] * e[1] + d[2] * e[2]) / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        p2 += 0.5 * (3.0 * c * c - 1.0);
    }
    let axis = main_axis(field);
    let mut touches = vec![[false; 2]; n];
    if sbox.faces[axis] == Faces::Walls {
        for i in 0..n {
            let l = labels[i];
            if p.x[axis][i] - p.radius[i] - sbox.lo[axis] < gap {
                touches[l][0] = true;
            }
            if sbox.hi[axis] - p.x[axis][i] - p.radius[i] < gap {
                touches[l][1] = true;
            }
        }
    }
    let spanning = (0..n).filter(|&i| touches[labels[i]] == [true, true]).count();
    let components: usize = hist.iter().sum();
    let isolated = hist.get(1).copied().unwrap_or(0);
    let max_speed = (0..n).map(|i| (0..3).map(|k| p.v[k][i].powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max);
    Metrics {
        contacts: con.len(),
        coordination: if n > 0 { 2.0 * con.len() as f64 / n as f64 } else { 0.0 },
        clusters: components - isolated,
        isolated_fraction: if n > 0 { isolated as f64 / n as f64 } else { 0.0 },
        mean_cluster_size: if components > 0 { n as f64 / components as f64 } else { 0.0 },
        largest_cluster: hist.len().saturating_sub(1),
        bond_order_p2: if con.is_empty() { f64::NAN } else { p2 / con.len() as f64 },
        wall_to_wall_fraction: if n > 0 { spanning as f64 / n as f64 } else { 0.0 },
        max_speed_m_s: max_speed,
        ..Metrics::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_to_wall_chain_along_z() {
        let r = 1.0;
        let sbox = SimBox::walled_cube(10.0);
        // Five touching spheres from z = 0 to z = 10 at x = y = 5, and one loose sphere.
        let mut pos: Vec<Vec3> = (0..5).map(|k| [5.0, 5.0, 1.0 + 2.0 * k as f64]).collect();
        pos.push([2.0, 2.0, 5.0]);
        let p = Particles::new(&pos, &vec![r; pos.len()], 1.0);
        let m = metrics(&p, &sbox, [0.0, 0.0, -1.0], 0.02);
        assert_eq!(m.contacts, 4);
        assert_eq!(m.clusters, 1);
        assert_eq!(m.largest_cluster, 5);
        assert!((m.bond_order_p2 - 1.0).abs() < 1e-15);
        assert!((m.wall_to_wall_fraction - 5.0 / 6.0).abs() < 1e-15);
        assert!((m.isolated_fraction - 1.0 / 6.0).abs() < 1e-15);
        let hist = chain_length_distribution(&cluster_labels(6, &contacts(&p, &sbox, 0.02)));
        assert_eq!(hist, vec![0, 1, 0, 0, 0, 1]);
    }
}
