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

    /// The GameController listener of a claploc stack, run from the
    /// launcher's own executable: `<exe> gamecontroller --config <config>
    /// --prefix <prefix>` (its resets go to the stack's prefix).
    pub fn gamecontroller(exe: &Path, config: &Path, prefix: &str) -> Self {
        Self {
            name: GAMECONTROLLER.to_string(),
            program: exe.to_path_buf(),
            args: vec![
                GAMECONTROLLER.into(),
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

/// The name of the GameController listener's process in a launch list.
pub const GAMECONTROLLER: &str = "gamecontroller";

/// What a launcher starts for `config`, in start (and stop) order: the
/// GameController listener first when `[gamecontroller] enabled` (a source,
/// like the intake: stopped first), then the services `names` (in the order
/// given, [`enabled_services`] for the config's own).
pub fn launch_list(
    config: &Config,
    names: &[&str],
    exe: &Path,
    config_path: &Path,
    prefix: &str,
) -> Vec<ChildSpec> {
    let mut specs = Vec::with_capacity(names.len() + 1);
    if config.gamecontroller.enabled {
        specs.push(ChildSpec::gamecontroller(exe, config_path, prefix));
    }
    specs.extend(ChildSpec::services(names, exe, config_path, prefix));
    specs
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_launch_list_has_the_listener_first_only_when_enabled() {
        let exe = Path::new("/bin/claploc");
        let cfg = Path::new("/etc/claploc.toml");
        let mut config = Config::default();
        let names = enabled_services(&config.runtime);
        let off = launch_list(&config, &names, exe, cfg, "r3_");
        assert_eq!(
            off.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
            RuntimeConfig::SERVICE_NAMES.to_vec()
        );
        config.gamecontroller.enabled = true;
        config.gamecontroller.team = 23;
        let on = launch_list(&config, &names, exe, cfg, "r3_");
        assert_eq!(on.len(), names.len() + 1);
        assert_eq!(on[0].name, GAMECONTROLLER);
        assert_eq!(on[0].program, exe);
        let args: Vec<&str> = on[0].args.iter().map(|a| a.to_str().unwrap()).collect();
        assert_eq!(
            args,
            [
                "gamecontroller",
                "--config",
                "/etc/claploc.toml",
                "--prefix",
                "r3_"
            ]
        );
        assert_eq!(&on[1..], &off[..]);
    }
}
