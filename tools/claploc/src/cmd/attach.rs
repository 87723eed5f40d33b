//! The check every command that attaches to running services makes first
//! (`probe`, `trace record`, `trace replay`, `soak --attach`): something
//! runs under the prefix, or the command stops at once with exit code 2 and
//! says how to start it.

use crate::error::CliError;
use claploc_runtime::admin::{self, NodeLiveness};
use rt_config::Config;
use std::path::PathBuf;

/// `--config` and `--prefix` of every command that attaches to a running
/// stack (`view`, `ros2`, `gamecontroller`, `reset`, `trace record`,
/// `trace replay`): one definition, so they read the same everywhere.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct StackArgs {
    /// Config (TOML) of the running stack: its `runtime.prefix` and the
    /// sections this command reads (built-in defaults when omitted).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// iceoryx2 prefix of the running stack (default: the config's
    /// `runtime.prefix`).
    #[arg(long)]
    pub prefix: Option<String>,
}

impl StackArgs {
    /// The config, with `--prefix` (checked by the config's rules) as its
    /// `runtime.prefix`.
    pub fn load(&self) -> Result<Config, CliError> {
        let mut config =
            Config::load_or_default(self.config.as_deref()).map_err(|e| e.to_string())?;
        if let Some(p) = &self.prefix {
            config.runtime.prefix = crate::cmd::run::check_prefix(&config, p.clone())?;
        }
        Ok(config)
    }
}

/// The names of the live nodes under `prefix`.
pub fn live_nodes(prefix: &str) -> Result<Vec<String>, CliError> {
    let nodes = admin::list_nodes(prefix).map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(nodes
        .into_iter()
        .filter(|n| n.liveness == NodeLiveness::Alive)
        .map(|n| n.name)
        .collect())
}

/// `Ok(names of the live nodes)` when a process runs under `prefix`;
/// otherwise a usage error naming the prefix, how to start the stack there,
/// and `alternative` (what else the command can do without a stack; may be
/// empty).
pub fn require_running(
    command: &str,
    prefix: &str,
    alternative: &str,
) -> Result<Vec<String>, CliError> {
    let alive = live_nodes(prefix)?;
    if !alive.is_empty() {
        return Ok(alive);
    }
    Err(CliError::Usage(nothing_runs(command, prefix, alternative)))
}

/// The message of [`require_running`].
pub fn nothing_runs(command: &str, prefix: &str, alternative: &str) -> String {
    let mut m = format!(
        "{command}: nothing runs under prefix {prefix:?} (no live node there): start the stack first (`claploc run --config FILE --prefix {prefix}`, or `claploc demo --prefix {prefix}`), or pass the --prefix (or --config) of a running one"
    );
    if !alternative.is_empty() {
        m += "; ";
        m += alternative;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unused_prefix_is_refused_with_the_prefix_and_the_way_out() {
        let prefix = format!("claploc_attach_unit_{}_", std::process::id());
        let e = require_running("claploc trace record", &prefix, "").unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let m = e.to_string();
        assert!(m.contains("nothing runs under prefix"), "{m}");
        assert!(m.contains(&prefix) && m.contains("claploc run"), "{m}");
        assert!(nothing_runs("x", "p_", "or else").ends_with("; or else"));
    }
}
