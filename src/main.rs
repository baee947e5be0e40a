//! `muav-validate`: see `muav-validate --help` and the README.

fn main() -> std::process::ExitCode {
    restore_default_sigpipe();
    muav_validate::cli::main()
}

/// Rust starts a program with SIGPIPE ignored, so printing into a closed pipe
/// (`muav-validate sweep … | head`) is an error that `println!` turns into a panic. A
/// command-line tool should end quietly instead, as the shell's own tools do.
#[cfg(unix)]
fn restore_default_sigpipe() {
    // SAFETY: called first in `main`, before any other thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn restore_default_sigpipe() {}
