//! The `claploc-inekf` process (see [`claploc_services::inekf_process`]).

fn main() -> std::process::ExitCode {
    claploc_services::inekf_process::main_from(std::env::args_os())
}
