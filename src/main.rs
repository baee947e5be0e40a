//! `muav-validate`: see `muav-validate --help` and the README.

fn main() -> std::process::ExitCode {
    muav_validate::cli::main()
}
