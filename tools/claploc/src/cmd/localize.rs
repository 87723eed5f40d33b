//! `claploc localize`: the whole pipeline offline, one process, one file.

pub use crate::methods::Method;
use crate::progress;
use claploc_offline::{OdometryChoice, PoseWriter};
use std::io::BufWriter;
use std::path::PathBuf;

/// Odometry sources.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OdometryArg {
    /// The InEKF over imu and kinematics records.
    Inekf,
    /// The scenario's odometry records.
    Records,
    /// The InEKF when imu and kinematics are present, records otherwise.
    Auto,
}

/// Arguments of `claploc localize`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (JSON Lines, format v1).
    #[arg(long)]
    scenario: PathBuf,
    /// Poses CSV to write.
    #[arg(long)]
    output: PathBuf,
    /// Localization method.
    #[arg(long, value_enum, default_value = "odometry")]
    method: Method,
    /// Odometry source.
    #[arg(long, value_enum, default_value = "auto")]
    odometry: OdometryArg,
    /// Config file (TOML); built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let s = scenario::Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let choice = match a.odometry {
        OdometryArg::Inekf => OdometryChoice::Inekf,
        OdometryArg::Records => OdometryChoice::Records,
        OdometryArg::Auto => OdometryChoice::Auto,
    };
    let (_source, odometry) = claploc_offline::odometry_stream(&s, choice, &config.inekf)
        .map_err(|e| format!("{}: {e}", a.scenario.display()))?;
    // the field comes from the scenario's header (methods::config_for)
    let mut localizer = crate::methods::build(a.method, &config, &s.header)?;
    let file =
        std::fs::File::create(&a.output).map_err(|e| format!("{}: {e}", a.output.display()))?;
    let mut w =
        PoseWriter::new(BufWriter::with_capacity(1 << 20, file)).map_err(|e| e.to_string())?;
    let pb = progress::bar("localize");
    claploc_offline::run(
        localizer.as_mut(),
        &odometry,
        &s.landmarks,
        |row| w.write(row),
        |f| pb.set_position((f * 1000.0) as u64),
    )
    .map_err(|e| format!("{}: {e}", a.output.display()))?;
    pb.finish_and_clear();
    w.finish()
        .map_err(|e| format!("{}: {e}", a.output.display()))?;
    Ok(())
}
