//! `claploc ros2`: the ROS 2 bridge, its own process beside the five
//! services (`claploc_ros2`, docs/ros2.md).

use crate::error::CliError;

/// Arguments of `claploc ros2`.
#[derive(clap::Args)]
pub struct Args {
    /// The stack bridged; its config's `[ros2]` (topics, frames, rates,
    /// domain).
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
    /// DDS domain id (overrides `ros2.domain_id`; ROS_DOMAIN_ID of the team's stack).
    #[arg(long)]
    domain_id: Option<u16>,
}

/// Runs the bridge until SIGINT/SIGTERM.
pub fn run(a: Args) -> Result<(), CliError> {
    let mut config = a.stack.load()?;
    if let Some(d) = a.domain_id {
        config.ros2.domain_id = d;
    }
    config
        .validate()
        .map_err(|e| CliError::Usage(format!("claploc ros2: {e}")))?;
    claploc_ros2::run(&config).map_err(CliError::Failed)
}
