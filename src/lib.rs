//! # mrbench
//!
//! A validation and benchmark harness for magnetorheological (MR) fluid models: Rust solvers
//! for finite-element magnetics, Bingham valve flow and dipole DEM, run side by side with
//! established codes (GetDP on gmsh meshes, LAMMPS) and with exact limits and measurements,
//! reporting accuracy, cost and failure.
//!
//! ## Conventions
//! * **SI units inside**, always: metres, seconds, kilograms, amperes, tesla, pascals.
//!   Inputs state their units in key or flag names (`current_A`, `length_unit` in metres per
//!   mesh unit) and are converted once, at the boundary ([`units`]).
//! * Names from input files and the command line become types in one place, `cli`; the
//!   solver code never matches strings.
//! * Iterative solvers have a `Params` (with `Default`), an `Info` and a typed error.
//! * Every external reference is a self-describing record ([`mod@reference`]), rewritten only by
//!   `mrbench reference regen` and sealed against edits by hand (`mrbench reference approve`).
//! * Files are written atomically ([`io`]): a failed run never leaves a half-written output
//!   over a good one; a folder of outputs ends complete and of one run, with its manifest
//!   written last, or visibly incomplete ([`run_folder`]).

// Numerical loops index several arrays by the same i or k (x[k][i], f[i][k], …): a range loop
// says that more plainly than zipped iterators. Negated comparisons (`!(x > 0.0)`) are how
// the input checks reject NaN along with the out-of-range values.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
// The module docs describe every layer, the crate-private ones (the DEM's kernels, lists,
// contact pass and thread team) included, and link to them: the docs are built with
// `--document-private-items` (as CI does), where every such link resolves and is checked.
#![allow(rustdoc::private_intra_doc_links)]

pub mod check;
pub mod cli;
pub mod dem;
pub mod error;
pub mod fem;
pub mod field;
pub mod flow;
pub mod io;
pub mod limits;
pub mod mesh;
pub mod reference;
pub mod report;
pub mod run_folder;
pub mod toml_file;
pub mod units;
pub mod valve;

pub use error::{Error, Result, SolverError};
