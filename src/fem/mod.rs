//! Finite elements on triangles, shared by the field solver and the duct-flow solver:
//! quadrature, Lagrange P1/P2 bases on straight-edged triangles, the DOF map of a mesh, sparse
//! assembly with a reusable pattern, and the symmetric positive definite solve (faer sparse
//! Cholesky with a reusable symbolic factorisation).

pub mod assembly;
pub mod basis;
pub mod ordering;
pub mod quadrature;
pub mod solve;
pub mod space;

pub use assembly::{Pattern, SparseSym};
pub use basis::Order;
pub use solve::{CholeskySolver, SolveError};
pub use space::Space;
