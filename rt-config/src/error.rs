//! Configuration errors and the validator that collects them.

use std::fmt;
use std::path::{Path, PathBuf};

/// A configuration error: where (file, key) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The file the config came from, when loaded from a file.
    pub file: Option<PathBuf>,
    /// Dotted key path (`clap.delta_t`), empty when the error is about the whole file.
    pub key: String,
    /// What is wrong, as a sentence fragment.
    pub message: String,
}

impl ConfigError {
    /// An error about one key.
    pub fn key(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: None,
            key: key.into(),
            message: message.into(),
        }
    }

    /// Attaches the file name.
    pub fn in_file(mut self, file: &Path) -> Self {
        self.file = Some(file.to_path_buf());
        self
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}: ", file.display())?;
        }
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "key `{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

/// Collects the first validation error; later checks are skipped once one failed.
#[derive(Debug, Default)]
pub struct Validator {
    error: Option<ConfigError>,
}

impl Validator {
    /// A validator with no error yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// True while no check failed.
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// Records `message` for `key` unless `cond` holds.
    pub fn check(&mut self, cond: bool, key: &str, message: &str) {
        if self.error.is_none() && !cond {
            self.error = Some(ConfigError::key(key, message));
        }
    }

    /// The value is finite.
    pub fn finite(&mut self, key: &str, value: f64) {
        self.check(
            value.is_finite(),
            key,
            &format!("must be a finite number (got {value})"),
        );
    }

    /// The value is finite and > 0.
    pub fn positive(&mut self, key: &str, value: f64) {
        self.finite(key, value);
        self.check(value > 0.0, key, &format!("must be positive (got {value})"));
    }

    /// The value is finite and >= 0.
    pub fn non_negative(&mut self, key: &str, value: f64) {
        self.finite(key, value);
        self.check(
            value >= 0.0,
            key,
            &format!("must not be negative (got {value})"),
        );
    }

    /// The value is finite and within [lo, hi].
    pub fn in_range(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        self.finite(key, value);
        self.check(
            (lo..=hi).contains(&value),
            key,
            &format!("must be within [{lo}, {hi}] (got {value})"),
        );
    }

    /// The count is within [lo, hi].
    pub fn count_in_range(&mut self, key: &str, value: usize, lo: usize, hi: usize) {
        self.check(
            (lo..=hi).contains(&value),
            key,
            &format!("must be within [{lo}, {hi}] (got {value})"),
        );
    }

    /// The first error, if any.
    pub fn finish(self) -> Result<(), ConfigError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
