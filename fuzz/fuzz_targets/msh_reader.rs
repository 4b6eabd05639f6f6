//! Fuzz the gmsh reader: any bytes give a mesh or an error, never a panic, a hang or an
//! allocation beyond the input's size; and a mesh that reads keeps the line-structure rule
//! (`tests/models/mesh_rewrite.rs`). Run from the project root:
//!   cargo +nightly fuzz run msh_reader fuzz/seeds -- -max_total_time=600
#![no_main]

#[path = "../../tests/models/mesh_rewrite.rs"]
mod mesh_rewrite;

use libfuzzer_sys::fuzz_target;
use mrbench::mesh::{ReadOptions, read_msh_bytes};

fuzz_target!(|data: &[u8]| {
    let Ok(mesh) = read_msh_bytes(data, "fuzz.msh", ReadOptions::default()) else { return };
    // whatever reads must be internally consistent
    for b in &mesh.blocks {
        assert_eq!(b.connectivity.len(), b.len() * b.kind.nodes());
        assert!(b.connectivity.iter().all(|&n| (n as usize) < mesh.nodes.len()));
    }
    let _ = mesh.group_summaries();
    let _ = mesh.bounding_box();
    // written as MSH 2.2 ASCII it reads back the same, and a token dropped or doubled at the
    // end of any of 64 of its lines is an error on that line
    if let Err(e) = mesh_rewrite::rewrite_keeps_the_line_rule(&mesh, 64) {
        panic!("{e}");
    }
});
