//! What every service binary's `main` shares: the command line (`--config`,
//! `--prefix`), loading the config, logging through `tracing`, thinned
//! error logs for the loop, and the exit status.
//!
//! ```no_run
//! use claploc_runtime::service::{self, ServiceArgs};
//! use clap::Parser;
//!
//! #[derive(Parser)]
//! struct Args {
//!     #[command(flatten)]
//!     service: ServiceArgs,
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     service::main("claploc-example", |args: Args| {
//!         let config = args.service.load()?;
//!         // ... Runtime::new, ports, rt.run(...)
//!         # let _ = config;
//!         Ok(())
//!     })
//! }
//! ```

use crate::error::RuntimeError;
use rt_config::{Config, ConfigError};
use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

/// Why a service could not start (or its event loop failed): what
/// [`main`] prints as one line before exiting with status 2.
#[derive(Debug)]
pub enum ServiceError {
    /// The config file did not load or validate (the message names the
    /// file, the key and the problem).
    Config(String),
    /// A config value the service's algorithm refuses.
    Invalid(ConfigError),
    /// The node, a port or the event loop failed.
    Runtime(RuntimeError),
    /// An input the service was told to open (a scenario file, a socket).
    Input(String),
}

impl fmt::Display for ServiceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ServiceError::Config(m) | ServiceError::Input(m) => f.write_str(m),
            ServiceError::Invalid(e) => write!(f, "{e}"),
            ServiceError::Runtime(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ServiceError {}

impl From<RuntimeError> for ServiceError {
    fn from(e: RuntimeError) -> Self {
        ServiceError::Runtime(e)
    }
}

impl From<ConfigError> for ServiceError {
    fn from(e: ConfigError) -> Self {
        ServiceError::Invalid(e)
    }
}

/// The options every service takes.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ServiceArgs {
    /// Config file (TOML); the built-in defaults without it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// iceoryx2 prefix of the stack (overrides `[runtime] prefix`).
    #[arg(long, value_name = "P")]
    pub prefix: Option<String>,
}

impl ServiceArgs {
    /// The config of `--config` (or the defaults) with `--prefix` applied
    /// and validated; the error names the file, the key and the problem.
    pub fn load(&self) -> Result<Config, ServiceError> {
        let mut config = Config::load_or_default(self.config.as_deref())
            .map_err(|e| ServiceError::Config(e.to_string()))?;
        if let Some(p) = &self.prefix {
            config.runtime.prefix = p.clone();
            config
                .validate()
                .map_err(|e| ServiceError::Config(format!("--prefix {p:?}: {e}")))?;
        }
        Ok(config)
    }
}

/// Logs to stderr (the journal on the robot) through `tracing`, filtered by
/// `CLAPLOC_LOG` (env-filter syntax, e.g. `info`, `warn`, or
/// `claploc_fusion=debug,info`; default `info`). Idempotent.
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("CLAPLOC_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_target(false)
        .try_init();
}

/// A service's `main`: parses the command line, starts logging, runs
/// `run`; exit status 0 when it returns `Ok` (a signal asked it to stop),
/// 2 with the error as one line on stderr (`binary: what`) when it could
/// not start or failed. An error after SIGINT/SIGTERM arrived is the stop
/// it asked for (iceoryx2 reports a service open interrupted by the signal
/// as an error): exit 0, said at info level.
pub fn main<A: clap::Parser>(
    binary: &str,
    run: impl FnOnce(A) -> Result<(), ServiceError>,
) -> ExitCode {
    main_from(binary, std::env::args_os(), run)
}

/// [`main`] with the command line given (its first item is the program's
/// name): the launcher runs a service from its own executable this way.
pub fn main_from<A: clap::Parser>(
    binary: &str,
    command_line: impl IntoIterator<Item = std::ffi::OsString>,
    run: impl FnOnce(A) -> Result<(), ServiceError>,
) -> ExitCode {
    let args = A::parse_from(command_line);
    init_logging();
    // before anything slow: a stop request during start-up is then seen
    // (an install failure is reported by `Runtime::new` again)
    let _ = crate::shutdown::install();
    let result = run(args);
    exit_status(binary, result, crate::shutdown::requested())
}

/// The exit status of a service that cannot start or fails (a bad config,
/// a service it cannot open): restarting it would fail the same way, so the
/// launcher does not, nor does the systemd unit (`RestartPreventExitStatus`).
pub const STARTUP_ERROR_EXIT_CODE: u8 = 2;

fn exit_status(binary: &str, result: Result<(), ServiceError>, stop: Option<i32>) -> ExitCode {
    match (result, stop) {
        (Ok(()), _) => ExitCode::SUCCESS,
        (Err(e), Some(signal)) => {
            tracing::info!("{binary}: stopped while starting (signal {signal}): {e}");
            ExitCode::SUCCESS
        }
        (Err(e), None) => {
            tracing::error!("{binary}: {e}");
            ExitCode::from(STARTUP_ERROR_EXIT_CODE)
        }
    }
}

/// An error log for a loop: logs the 1st, 2nd, 4th, 8th, ... occurrence
/// with the count so far, so a persistent fault cannot flood the journal
/// (the counts are in `Health` anyway).
#[derive(Debug)]
pub struct ThinnedLog {
    service: std::borrow::Cow<'static, str>,
    what: &'static str,
    count: u64,
}

impl ThinnedLog {
    /// A log of `what` (`"publish"`, `"read"`) for `service`.
    pub fn new(service: impl Into<std::borrow::Cow<'static, str>>, what: &'static str) -> Self {
        Self {
            service: service.into(),
            what,
            count: 0,
        }
    }

    /// Counts one error; logs it when the count is a power of two.
    /// Returns whether it was logged.
    pub fn error(&mut self, e: &dyn std::fmt::Display) -> bool {
        self.count += 1;
        let log = self.count.is_power_of_two();
        if log {
            tracing::warn!(
                "{}: {} error ({} so far): {e}",
                self.service,
                self.what,
                self.count
            );
        }
        log
    }

    /// Errors counted so far.
    pub fn count(&self) -> u64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinned_log_logs_powers_of_two() {
        let mut log = ThinnedLog::new("test", "publish");
        let mut logged = Vec::new();
        for _ in 0..20 {
            if log.error(&"boom") {
                logged.push(log.count());
            }
        }
        assert_eq!(logged, vec![1, 2, 4, 8, 16]);
        assert_eq!(log.count(), 20);
    }

    #[test]
    fn prefix_is_applied_and_validated() {
        let args = ServiceArgs {
            config: None,
            prefix: Some("robot3_".to_string()),
        };
        assert_eq!(args.load().unwrap().runtime.prefix, "robot3_");
        let bad = ServiceArgs {
            config: None,
            prefix: Some("no spaces allowed".to_string()),
        };
        let e = bad.load().unwrap_err().to_string();
        assert!(
            e.contains("--prefix") && e.contains("runtime.prefix"),
            "{e}"
        );
    }

    #[test]
    fn an_error_after_a_stop_request_is_the_stop() {
        let e = || {
            Err(ServiceError::Runtime(RuntimeError::Service {
                service: "claploc/imu".into(),
                reason: "Interrupt".into(),
            }))
        };
        assert_eq!(exit_status("t", e(), Some(15)), ExitCode::SUCCESS);
        assert_eq!(exit_status("t", e(), None), ExitCode::from(2));
        assert_eq!(exit_status("t", Ok(()), None), ExitCode::SUCCESS);
    }

    #[test]
    fn a_missing_config_file_is_named() {
        let args = ServiceArgs {
            config: Some(PathBuf::from("/nonexistent/claploc.toml")),
            prefix: None,
        };
        let e = args.load().unwrap_err().to_string();
        assert!(e.contains("/nonexistent/claploc.toml"), "{e}");
    }
}
