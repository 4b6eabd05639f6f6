//! The loom model of mrbench's thread team: `src/dem/team/protocol.rs`, compiled here alone
//! with `--cfg loom` (set by `build.rs`) against loom's atomics and threads, and run by the
//! tests in `tests.rs` over every interleaving of a caller and a helper that loom finds within
//! a preemption bound. Run it from the repository root with
//! `cargo test --release --manifest-path loom/Cargo.toml`.

#[cfg(test)]
#[path = "../../src/dem/team/protocol.rs"]
mod protocol;

#[cfg(test)]
mod tests;
