//! The criterion benchmarks, one module per family in one bench binary (each binary is a link
//! of the whole crate): `cargo bench --bench suite`, or `cargo bench --bench suite -- dem` for
//! one family's groups. `mrbench bench` times the same against the external codes.

mod dem;
mod field;
mod flow;
mod mesh_io;

criterion::criterion_main!(dem::benches, field::benches, flow::benches, mesh_io::benches);
