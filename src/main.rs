//! The `grainfall` command line.

mod cli;

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so `grainfall bench | head -1` would panic printing to a closed
    // pipe; a command-line tool should end quietly there, as Unix tools do.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::main()
}
