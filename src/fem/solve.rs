//! Sparse Cholesky (faer, supernodal) for the symmetric positive definite systems of the FE
//! solvers. The fill-reducing ordering is geometric nested dissection from the DOF
//! coordinates ([`super::ordering`]); the symbolic factorisation depends only on the pattern
//! and is computed once; each new set of values (a Newton step, a new current) refactors
//! numerically into the same buffers.

use super::assembly::{Pattern, SparseSym};
use super::ordering::nested_dissection;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::LltError;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Why a factorisation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error(
        "matrix is not positive definite (pivot {0} ≤ 0): a region without a Dirichlet boundary, or a non-positive coefficient"
    )]
    NotPositiveDefinite(usize),
    #[error("sparse factorisation failed: {0}")]
    Other(String),
}

/// Cholesky solver bound to one pattern: the symbolic factorisation, the factor's values
/// and the work space, all allocated once.
pub struct CholeskySolver {
    symbolic: SymbolicCholesky<u32>,
    /// L's values; valid once `factored`.
    values: Vec<f64>,
    factored: bool,
    factor_work: MemBuffer,
    /// Behind a lock so that `solve` takes `&self`.
    solve_work: std::sync::Mutex<MemBuffer>,
    n: usize,
}

/// The numeric factorisation and the triangular solves run on one thread: faer parallelises
/// inside each supernode's dense kernels only, and the supernodes of these 2D factors are
/// small (a few hundred columns at the top separators); on the 46k-DOF valve with 2 threads,
/// a Newton solve takes 1.40 s parallel against 0.81 s sequential. Assembly stays
/// parallel (rayon).
const PAR: Par = Par::Seq;

fn view<'a>(p: &'a Pattern, values: &'a [f64]) -> SparseColMatRef<'a, u32, f64> {
    let sym = SymbolicSparseColMatRef::new_checked(p.n_free, p.n_free, &p.col_ptr, None, &p.row_idx);
    SparseColMatRef::new(sym, values)
}

/// The symmetric adjacency (both triangles, no diagonal) of a lower-triangular CSC pattern.
fn adjacency(p: &Pattern) -> (Vec<u32>, Vec<u32>) {
    let n = p.n_free;
    let mut ptr = vec![0u32; n + 1];
    for j in 0..n {
        for &i in &p.row_idx[p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize] {
            if i as usize != j {
                ptr[i as usize + 1] += 1;
                ptr[j + 1] += 1;
            }
        }
    }
    for v in 0..n {
        ptr[v + 1] += ptr[v];
    }
    let mut next = ptr.clone();
    let mut adj = vec![0u32; ptr[n] as usize];
    for j in 0..n {
        for &i in &p.row_idx[p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize] {
            if i as usize != j {
                adj[next[i as usize] as usize] = j as u32;
                next[i as usize] += 1;
                adj[next[j] as usize] = i;
                next[j] += 1;
            }
        }
    }
    (ptr, adj)
}

impl CholeskySolver {
    /// Symbolic analysis of `pattern`, ordered by nested dissection of its DOF coordinates.
    pub fn new(pattern: &Pattern) -> Result<CholeskySolver, SolveError> {
        let n = pattern.n_free;
        let (ptr, adj) = adjacency(pattern);
        let fwd = nested_dissection(&ptr, &adj, &pattern.coords);
        let mut inv = vec![0u32; n];
        for (new, &old) in fwd.iter().enumerate() {
            inv[old as usize] = new as u32;
        }
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, n)),
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| SolveError::Other(format!("{e:?}")))?;
        let oom = |e| SolveError::Other(format!("{e:?}"));
        let factor_work =
            MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(PAR, Default::default())).map_err(oom)?;
        let solve_work = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, PAR)).map_err(oom)?;
        Ok(CholeskySolver {
            symbolic,
            values: Vec::new(),
            factored: false,
            factor_work,
            solve_work: std::sync::Mutex::new(solve_work),
            n,
        })
    }

    /// Entries of the factor L (with the explicit zeros of its supernodes).
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric factorisation of the matrix with `pattern` and `k`'s values.
    pub fn factor(&mut self, pattern: &Pattern, k: &SparseSym) -> Result<(), SolveError> {
        if self.values.is_empty() {
            self.values = vec![0.0; self.symbolic.len_val()];
        }
        self.factored = false;
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.values,
                view(pattern, &k.values),
                Side::Lower,
                Default::default(),
                PAR,
                MemStack::new(&mut self.factor_work),
                Default::default(),
            )
            .map_err(|LltError::NonPositivePivot { index }| SolveError::NotPositiveDefinite(index))?;
        self.factored = true;
        Ok(())
    }

    /// Solves in place with the last factorisation.
    pub fn solve(&self, rhs: &mut [f64]) {
        assert!(self.factored, "factor() before solve()");
        assert_eq!(rhs.len(), self.n);
        let m = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        let mut work = self.solve_work.lock().unwrap_or_else(|e| e.into_inner());
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(Conj::No, m, PAR, MemStack::new(&mut work));
    }
}

#[cfg(test)]
mod tests {
    use crate::fem::solve::CholeskySolver;
    use crate::fem::{Order, Pattern, Space};
    use crate::mesh::Mesh;

    #[test]
    fn solves_the_assembled_laplacian_exactly_for_a_linear_solution() {
        // −Δu = 0 with u = x + 2y on the boundary: P1 reproduces it to round-off
        let mesh = Mesh::structured_rectangle(1.0, 1.0, 8, 8);
        let space = Space::new(&mesh, Order::P1).unwrap();
        let fixed = space.boundary_dofs().to_vec();
        let p = Pattern::new(&space, &fixed);
        let u_exact: Vec<f64> = space.coords.iter().map(|c| c[0] + 2.0 * c[1]).collect();
        let (k, lift) = p.assemble(
            &space,
            |e, ke| {
                let m = &space.maps[e];
                let g: Vec<[f64; 2]> = Order::P1.gradients([0.0, 0.0]).into_iter().map(|g| m.gradient(g)).collect();
                for a in 0..3 {
                    for b in 0..3 {
                        ke[a * 3 + b] = 0.5 * m.det * (g[a][0] * g[b][0] + g[a][1] * g[b][1]);
                    }
                }
            },
            Some(&u_exact),
        );
        let mut s = CholeskySolver::new(&p).unwrap();
        s.factor(&p, &k).unwrap();
        let mut x = lift;
        s.solve(&mut x);
        for (d, &f) in p.free.iter().enumerate() {
            if f != u32::MAX {
                assert!((x[f as usize] - u_exact[d]).abs() < 1e-13);
            }
        }
    }
}
