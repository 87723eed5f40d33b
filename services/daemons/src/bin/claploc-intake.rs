//! The `claploc-intake` process (see [`claploc_services::intake_process`]).

fn main() -> std::process::ExitCode {
    claploc_services::intake_process::main_from(std::env::args_os())
}
