//! The `claploc-global-verifier` process (see [`claploc_services::global_verifier_process`]).

fn main() -> std::process::ExitCode {
    claploc_services::global_verifier_process::main_from(std::env::args_os())
}
