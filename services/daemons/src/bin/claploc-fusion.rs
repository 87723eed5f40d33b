//! The `claploc-fusion` process (see [`claploc_services::fusion_process`]).

fn main() -> std::process::ExitCode {
    claploc_services::fusion_process::main_from(std::env::args_os())
}
