//! The command line's errors and exit codes.
//!
//! * 0: success;
//! * 1: [`CliError::Failed`]: the command ran and its verdict failed (a soak
//!   over its limits), or the run itself failed (a service that would not
//!   start or stop, a lost connection);
//! * 2: [`CliError::Usage`]: bad usage or bad input (an argument out of
//!   range, a config or input file that cannot be read or is invalid,
//!   nothing running under the prefix a command attaches to). Argument
//!   parse errors exit 2 too (clap's code). A supervisor (the systemd unit's
//!   `RestartPreventExitStatus=2`) must not restart on it: the same input
//!   fails the same way.

use std::fmt;

/// An error of a `claploc` command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CliError {
    /// Bad usage or bad input: exit code 2.
    Usage(String),
    /// A verdict or the run failed: exit code 1.
    Failed(String),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
        }
    }

    /// A failed verdict or run.
    pub fn failed(message: impl Into<String>) -> Self {
        CliError::Failed(message.into())
    }
}

/// The errors of argument checks and input loading: bad usage or input.
impl From<String> for CliError {
    fn from(message: String) -> Self {
        CliError::Usage(message)
    }
}

impl From<&str> for CliError {
    fn from(message: &str) -> Self {
        CliError::Usage(message.to_string())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_errors_are_usage_and_verdicts_fail() {
        let e: CliError = String::from("--rate must be positive").into();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(CliError::failed("verdict: FAIL").exit_code(), 1);
        assert_eq!(CliError::failed("x").to_string(), "x");
    }
}
