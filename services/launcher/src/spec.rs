//! What the launcher starts: one process per service, from the launcher's own executable.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// One process to supervise.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// Service name (`intake`, ...), used in reports.
    pub name: String,
    /// Executable.
    pub program: PathBuf,
    /// Arguments.
    pub args: Vec<OsString>,
}

impl ChildSpec {
    /// The service `name` of a claploc stack, run from the launcher's own
    /// executable `exe`: `<exe> service <name> --config <config> --prefix
    /// <prefix>` (the same build as the launcher, always).
    pub fn service(name: &str, exe: &Path, config: &Path, prefix: &str) -> Self {
        Self {
            name: name.to_string(),
            program: exe.to_path_buf(),
            args: vec![
                "service".into(),
                name.into(),
                "--config".into(),
                config.as_os_str().to_owned(),
                "--prefix".into(),
                prefix.into(),
            ],
        }
    }
}

/// The executable the services run from: this one (`claploc service
/// NAME`), so the stack is always the launcher's own build and a first
/// `cargo run -p claploc -- demo` builds once. `_names` are the services
/// to start (all are in this executable).
pub fn locate_services(_names: &[&str]) -> Result<PathBuf, String> {
    std::env::current_exe().map_err(|e| format!("cannot find own binary: {e}"))
}
