//! `claploc localize`: the whole pipeline offline, one process, one file.

use crate::progress;
use claploc_offline::{ClapLocalizer, DeadReckoning, Localizer, OdometryChoice, PoseWriter};
use std::io::BufWriter;
use std::path::PathBuf;

/// Localization methods.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Dead reckoning from the header's initial pose.
    Odometry,
    /// Baseline: augmented Monte Carlo localization (Probabilistic Robotics table 8.3), `[amcl]`.
    Amcl,
    /// Baseline: Iterative Landmark Matching (an ICP variant), `[ilm]`.
    Ilm,
    /// Baseline: ILM after RANSAC over the associations, `[ilm]`.
    IlmRansac,
    /// CLAP: pair hypotheses, local cluster, global verifier, merge (the paper).
    Clap,
}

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
    // the recording's field is the truth about where it was made
    let mut config = config;
    config.field = rt_config::FieldConfig::from_dimensions(&s.header.field);
    let choice = match a.odometry {
        OdometryArg::Inekf => OdometryChoice::Inekf,
        OdometryArg::Records => OdometryChoice::Records,
        OdometryArg::Auto => OdometryChoice::Auto,
    };
    let (_source, odometry) = claploc_offline::odometry_stream(&s, choice, &config.inekf)
        .map_err(|e| format!("{}: {e}", a.scenario.display()))?;
    let mut localizer: Box<dyn Localizer> = match a.method {
        Method::Odometry => Box::new(DeadReckoning::new(s.header.initial_pose)),
        Method::Amcl => Box::new(
            claploc_baselines::Amcl::new(
                &config,
                &s.header.field.landmark_map(),
                s.header.initial_pose,
            )
            .map_err(|e| e.to_string())?,
        ),
        Method::Ilm | Method::IlmRansac => Box::new(
            claploc_baselines::Ilm::new(
                &config,
                &s.header.field.landmark_map(),
                s.header.initial_pose,
                if a.method == Method::Ilm {
                    claploc_baselines::IlmVariant::Plain
                } else {
                    claploc_baselines::IlmVariant::Ransac
                },
            )
            .map_err(|e| e.to_string())?,
        ),
        Method::Clap => Box::new(
            ClapLocalizer::new(&config, s.header.initial_pose).map_err(|e| e.to_string())?,
        ),
    };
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
