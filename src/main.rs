//! The `mrbench` binary: see `mrbench --help`.

fn main() -> std::process::ExitCode {
    mrbench::cli::main_with_args(std::env::args_os())
}
