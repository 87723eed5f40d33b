//! The `claploc-clap-local` process (see [`claploc_services::clap_local_process`]).

fn main() -> std::process::ExitCode {
    claploc_services::clap_local_process::main_from(std::env::args_os())
}
