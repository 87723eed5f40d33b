//! The production launcher of the claploc stack: starts each service as
//! its own OS process, supervises it (exit and death reports, dead-node
//! cleanup, restarts with back-off) and stops the stack in order.
//!
//! The supervisor is polled ([`Supervisor::poll`]) by its owner's loop, so
//! `claploc run` and `claploc demo` share it while doing their own work in
//! between. Children get their own process group (a Ctrl-C at the terminal
//! reaches only the launcher, which then stops them in order) and
//! `PR_SET_PDEATHSIG(SIGTERM)` (a launcher that is killed takes its children
//! along instead of leaving them running). Start and poll the supervisor
//! from one long-lived thread: the kernel ties the death signal to the
//! thread that forked.
//!
//! `spec.rs`: what to start; `report.rs`: what the supervisor reports;
//! `supervisor.rs`: the supervisor. `claploc run`, `claploc demo` and
//! `claploc soak` launch their stacks with it.

mod report;
mod spec;
mod supervisor;

pub use report::{Event, Stopped, SuperviseError, describe_status};
pub use spec::{
    ChildSpec, GAMECONTROLLER, config_file, enabled_services, launch_list, locate_services,
};
pub use supervisor::Supervisor;

use std::time::Duration;

/// The exit code with which a service reports that it cannot start (bad
/// config, a service it cannot open; the runtime's
/// [`STARTUP_ERROR_EXIT_CODE`](claploc_runtime::service::STARTUP_ERROR_EXIT_CODE)):
/// restarting it would fail the same way, so the supervisor gives up
/// instead of retrying.
pub const STARTUP_ERROR_EXIT_CODE: i32 = claploc_runtime::service::STARTUP_ERROR_EXIT_CODE as i32;

/// Time each child gets to exit after SIGTERM before it is killed.
pub const STOP_TIMEOUT: Duration = Duration::from_secs(3);
/// How often the supervisor looks at its children: bounds the delay
/// between a death and its cleanup and restart.
pub const POLL_PERIOD: Duration = Duration::from_millis(10);
