//! 2D finite-element magnetostatics on gmsh meshes: the vector potential A_z (planar, with a
//! depth) or A_φ (axisymmetric), P1 or P2 triangles, linear and nonlinear (B–H table)
//! materials with a lamination fill factor, stranded coils, Dirichlet boundaries; Newton with
//! the exact Jacobian and a line search (Picard as fallback); B at points and along lines,
//! energy, co-energy and flux linkage; open (asymptotic) boundaries, non-uniform Dirichlet
//! values (a uniform applied field), the force on a region by the weighted stress tensor.

pub mod getdp;
pub mod material;
pub mod post;
pub mod scene;
pub mod solver;

pub use material::{BhCurve, Material};
pub use post::RegionForce;
pub use solver::{FieldError, FieldInfo, FieldParams, FieldProblem, FieldSolution, Formulation, Method, OpenBoundary};
