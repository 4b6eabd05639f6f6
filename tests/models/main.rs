//! The models against exact solutions, convergence rates and physical invariants: one module
//! per family and topic, one test binary (each binary is a link of the whole crate).

mod dem_implicit;
mod dem_physics;
mod field_exact;
mod field_open;
mod flow_duct;
mod flow_slit;
mod mesh_bad_input;
mod mesh_io;
mod mesh_lines;
mod mesh_rewrite;
mod snapshots;
mod two_spheres;
mod valve;
mod valve_design;
mod valve_sweep;
