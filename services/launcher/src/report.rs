//! What the supervisor reports: its errors, its events and how each child stopped.

use claploc_runtime::admin::CleanupReport;
use std::fmt;
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::Duration;

/// Why supervision could not go on.
#[derive(Debug, Clone, PartialEq)]
pub enum SuperviseError {
    /// A child could not be started at all.
    Spawn {
        /// Service name.
        name: String,
        /// Executable.
        program: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// A child exited with [`STARTUP_ERROR_EXIT_CODE`](crate::STARTUP_ERROR_EXIT_CODE):
    /// it cannot start.
    StartupFailed {
        /// Service name.
        name: String,
        /// Its exit status.
        status: String,
    },
}

impl fmt::Display for SuperviseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SuperviseError::Spawn {
                name,
                program,
                reason,
            } => write!(f, "cannot start {name} ({}): {reason}", program.display()),
            SuperviseError::StartupFailed { name, status } => write!(
                f,
                "{name} cannot start ({status}); its own message is above, nothing was restarted"
            ),
        }
    }
}

impl std::error::Error for SuperviseError {}

/// Something the supervisor did or saw, for its owner to report.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A child exited or was killed.
    Exited {
        /// Service name.
        name: String,
        /// Its pid.
        pid: u32,
        /// How it ended (see [`describe_status`]).
        status: String,
        /// Time since its last start.
        ran_for: Duration,
        /// Delay before it is started again.
        restart_in: Duration,
        /// The dead-node cleanup done right after it was reaped.
        cleanup: CleanupReport,
        /// How long that cleanup took.
        cleanup_took: Duration,
    },
    /// The watchdog (`runtime.watchdog_s`) killed a child that had stopped
    /// publishing its health; it is reaped and restarted as one that died.
    Unresponsive {
        /// Service name.
        name: String,
        /// Its pid.
        pid: u32,
        /// Time since its last health report.
        silent_for: Duration,
    },
    /// A child was started again.
    Restarted {
        /// Service name.
        name: String,
        /// Its new pid.
        pid: u32,
        /// Restarts of this service so far.
        restarts: u32,
    },
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Event::Exited {
                name,
                pid,
                status,
                ran_for,
                restart_in,
                cleanup,
                cleanup_took,
            } => write!(
                f,
                "{name} (pid {pid}) {status} after {:.1} s; dead nodes cleaned up: {} ({} failed) in {:.0} ms; restart in {:.2} s",
                ran_for.as_secs_f64(),
                cleanup.cleaned,
                cleanup.failed,
                cleanup_took.as_secs_f64() * 1e3,
                restart_in.as_secs_f64()
            ),
            Event::Unresponsive {
                name,
                pid,
                silent_for,
            } => write!(
                f,
                "{name} (pid {pid}) published no health for {:.1} s: killed by the watchdog (runtime.watchdog_s)",
                silent_for.as_secs_f64()
            ),
            Event::Restarted {
                name,
                pid,
                restarts,
            } => write!(f, "{name} restarted (pid {pid}, restart {restarts})"),
        }
    }
}

/// "exited with status 1", "killed by signal 9 (SIGKILL)".
pub fn describe_status(status: &ExitStatus) -> String {
    if let Some(code) = status.code() {
        return format!("exited with status {code}");
    }
    match status.signal() {
        Some(sig) => format!("killed by signal {sig} ({})", signal_name(sig)),
        None => format!("ended ({status})"),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGHUP => "SIGHUP",
        libc::SIGPIPE => "SIGPIPE",
        _ => "signal",
    }
}

/// How one child ended when the supervisor stopped it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stopped {
    /// Service name.
    pub name: String,
    /// Its exit (see [`describe_status`]); "not running" when it was
    /// waiting for a restart.
    pub status: String,
    /// It exited by itself after SIGTERM with status 0.
    pub clean: bool,
    /// It did not exit within the timeout and was sent SIGKILL.
    pub killed: bool,
}
