//! 2D finite-element magnetostatics on gmsh meshes: the vector potential A_z (planar, with a
//! depth) or A_φ (axisymmetric), P1 or P2 triangles, linear and nonlinear (B–H table)
//! materials with a lamination fill factor, stranded coils, Dirichlet boundaries; Newton with
//! the exact Jacobian and a line search (Picard as fallback); B at points and along lines,
//! energy, co-energy and flux linkage.

pub mod getdp;
pub mod material;
pub mod post;
pub mod scene;
pub mod solver;

pub use material::{BhCurve, Material};
pub use solver::{FieldError, FieldInfo, FieldParams, FieldProblem, FieldSolution, Formulation, Method};
