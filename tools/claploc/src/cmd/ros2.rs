//! `claploc ros2`: the ROS 2 bridge, its own process beside the five
//! services (`claploc_ros2`, docs/ros2.md).

use crate::error::CliError;
use rt_config::Config;
use std::path::PathBuf;

/// Arguments of `claploc ros2`.
#[derive(clap::Args)]
pub struct Args {
    /// Config (TOML): `[ros2]` (topics, frames, rates, domain) and the
    /// stack's prefix (built-in defaults when omitted).
    #[arg(long)]
    config: Option<PathBuf>,
    /// iceoryx2 prefix of the stack (default: the config's `runtime.prefix`).
    #[arg(long)]
    prefix: Option<String>,
    /// DDS domain id (overrides `ros2.domain_id`; ROS_DOMAIN_ID of the team's stack).
    #[arg(long)]
    domain_id: Option<u16>,
}

/// Runs the bridge until SIGINT/SIGTERM.
pub fn run(a: Args) -> Result<(), CliError> {
    let mut config = Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    if let Some(p) = a.prefix {
        config.runtime.prefix = crate::cmd::run::check_prefix(&config, p)?;
    }
    if let Some(d) = a.domain_id {
        config.ros2.domain_id = d;
    }
    config
        .validate()
        .map_err(|e| CliError::Usage(format!("claploc ros2: {e}")))?;
    claploc_ros2::run(&config).map_err(CliError::Failed)
}
