//! claploc's real-time processes: each module is one process's main loop,
//! which receives its inputs over iceoryx2 shared memory, calls its
//! algorithm's node and publishes what the node gives. The algorithms and
//! their per-message policy live in the node libraries (`intake`,
//! `claploc-inekf`, `clap_local`, `global_verifier`, `fusion`), which know
//! nothing of the runtime; the offline run (`claploc localize`) calls the
//! same nodes.
//!
//! Each process is a binary of this package (`claploc-intake`,
//! `claploc-inekf`, `claploc-clap-local`, `claploc-global-verifier`,
//! `claploc-fusion`), and the `claploc` launcher can run each one from its
//! own executable (`claploc service NAME`), so one build gives the whole
//! stack.

pub mod clap_local_process;
pub mod fusion_process;
pub mod global_verifier_process;
pub mod inekf_process;
pub mod intake_process;

/// Runs service `name` (one of `rt_config::RuntimeConfig::SERVICE_NAMES`) with `command_line` (its first item is the program's
/// name); `None` for a name that is no service.
pub fn run_named(
    name: &str,
    command_line: impl IntoIterator<Item = std::ffi::OsString>,
) -> Option<std::process::ExitCode> {
    Some(match name {
        "intake" => intake_process::main_from(command_line),
        "inekf" => inekf_process::main_from(command_line),
        "clap-local" => clap_local_process::main_from(command_line),
        "global-verifier" => global_verifier_process::main_from(command_line),
        "fusion" => fusion_process::main_from(command_line),
        _ => return None,
    })
}
