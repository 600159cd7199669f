//! The `mpolc` binary; everything is in the library so tests can run it in-process.

fn main() -> std::process::ExitCode {
    mpolc_cli::main_with_args(std::env::args_os())
}
