//! Fuzz the gmsh reader: any bytes give a mesh or an error, never a panic, a hang or an
//! allocation beyond the input's size. Run from the project root:
//!   cargo +nightly fuzz run msh_reader fuzz/seeds -- -max_total_time=600
#![no_main]

use libfuzzer_sys::fuzz_target;
use mrbench::mesh::{read_msh_bytes, ReadOptions};

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = read_msh_bytes(data, "fuzz.msh", ReadOptions::default()) {
        // whatever reads must be internally consistent
        for b in &mesh.blocks {
            assert_eq!(b.connectivity.len(), b.len() * b.kind.nodes());
            assert!(b.connectivity.iter().all(|&n| (n as usize) < mesh.nodes.len()));
        }
        let _ = mesh.group_summaries();
        let _ = mesh.bounding_box();
    }
});
