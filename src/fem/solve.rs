//! Sparse Cholesky (faer, AMD ordering) for the symmetric positive definite systems of the
//! FE solvers. The symbolic factorisation depends only on the pattern and is computed once;
//! each new set of values (a Newton step, a new current) refactors numerically.

use super::assembly::{Pattern, SparseSym};
use faer::Side;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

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

/// Cholesky solver bound to one pattern.
pub struct CholeskySolver {
    symbolic: SymbolicLlt<u32>,
    numeric: Option<Llt<u32, f64>>,
    n: usize,
}

fn view<'a>(p: &'a Pattern, values: &'a [f64]) -> SparseColMatRef<'a, u32, f64> {
    let sym = SymbolicSparseColMatRef::new_checked(p.n_free, p.n_free, &p.col_ptr, None, &p.row_idx);
    SparseColMatRef::new(sym, values)
}

impl CholeskySolver {
    /// Symbolic analysis of `pattern` (AMD ordering).
    ///
    /// The numeric factorisation runs on one thread: for the 2D systems here (≤ 10⁶
    /// unknowns, supernodes of at most a few hundred columns) faer's parallel supernodal
    /// factorisation spent more time synchronising than computing — measured on the 46k-DOF
    /// valve with 2 threads, a Newton solve took 1.40 s parallel against 0.81 s sequential.
    /// Assembly stays parallel (rayon).
    pub fn new(pattern: &Pattern) -> Result<CholeskySolver, SolveError> {
        faer::set_global_parallelism(faer::Par::Seq);
        let sym = SymbolicSparseColMatRef::new_checked(pattern.n_free, pattern.n_free, &pattern.col_ptr, None, &pattern.row_idx);
        let symbolic = SymbolicLlt::try_new(sym, Side::Lower).map_err(|e| SolveError::Other(format!("{e:?}")))?;
        Ok(CholeskySolver { symbolic, numeric: None, n: pattern.n_free })
    }

    /// Numeric factorisation of the matrix with `pattern` and `k`'s values.
    pub fn factor(&mut self, pattern: &Pattern, k: &SparseSym) -> Result<(), SolveError> {
        let m = view(pattern, &k.values);
        let llt = Llt::try_new_with_symbolic(self.symbolic.clone(), m, Side::Lower).map_err(|e| match e {
            faer::sparse::linalg::LltError::Numeric(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot {
                index,
            }) => SolveError::NotPositiveDefinite(index),
            other => SolveError::Other(format!("{other:?}")),
        })?;
        self.numeric = Some(llt);
        Ok(())
    }

    /// Solves in place with the last factorisation.
    pub fn solve(&self, rhs: &mut [f64]) {
        let llt = self.numeric.as_ref().expect("factor() before solve()");
        assert_eq!(rhs.len(), self.n);
        let m = faer::MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        llt.solve_in_place(m);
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
