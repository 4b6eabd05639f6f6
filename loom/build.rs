//! Compiles this crate, and so the team's protocol it includes, with `--cfg loom` (its loom
//! facade), wherever cargo is run from; `RUSTFLAGS` would also rebuild the dependencies with it.
fn main() {
    println!("cargo::rustc-check-cfg=cfg(loom)");
    println!("cargo::rustc-cfg=loom");
}
