//! The `mrbench` binary: see `mrbench --help`.

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so printing into a pipe its reader closed (`mrbench … | head`)
    // panicked with exit 101. The default action ends the process quietly, as it does for
    // other Unix tools.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition at the start of main, before any
    // thread exists, has no precondition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    mrbench::cli::main_with_args(std::env::args_os())
}
