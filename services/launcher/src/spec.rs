//! What the launcher starts: one process per service, from the launcher's own executable.

use rt_config::{Config, RuntimeConfig};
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

    /// [`ChildSpec::service`] of each of `names`, in that order.
    pub fn services(names: &[&str], exe: &Path, config: &Path, prefix: &str) -> Vec<Self> {
        names
            .iter()
            .map(|n| Self::service(n, exe, config, prefix))
            .collect()
    }
}

/// The services of `runtime` that are enabled, in launch order
/// ([`RuntimeConfig::SERVICE_NAMES`]: sensor side first).
pub fn enabled_services(runtime: &RuntimeConfig) -> Vec<&'static str> {
    RuntimeConfig::SERVICE_NAMES
        .into_iter()
        .filter(|n| runtime.service(n).is_some_and(|s| s.enabled))
        .collect()
}

/// The config file the services are started with: `given`, made absolute
/// (the services may run from another directory), or else `config` written
/// to `dir/config.toml` (`dir` created; the caller removes it).
pub fn config_file(given: Option<&Path>, config: &Config, dir: &Path) -> Result<PathBuf, String> {
    if let Some(p) = given {
        return std::fs::canonicalize(p).map_err(|e| format!("{}: {e}", p.display()));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("config.toml");
    let text = toml::to_string(config).map_err(|e| format!("config: {e}"))?;
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// The executable the services run from: this one (`claploc service
/// NAME`), so the stack is always the launcher's own build and a first
/// `cargo run -p claploc -- demo` builds once. `_names` are the services
/// to start (all are in this executable).
pub fn locate_services(_names: &[&str]) -> Result<PathBuf, String> {
    std::env::current_exe().map_err(|e| format!("cannot find own binary: {e}"))
}
