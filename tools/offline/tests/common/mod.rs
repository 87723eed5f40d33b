//! CLAP over a scenario's odometry records, as the tests run it.

use claploc_offline::{ClapLocalizer, OdometryChoice, odometry_stream, run_rows};
use rt_config::Config;
use scenario::{LandmarkRecord, PoseRow, Scenario};

/// The offline CLAP pipeline over `s`'s odometry records and `landmarks`,
/// with rows at `config.localize.output_hz`: the localizer after the run,
/// and the rows.
pub fn clap_over_records(
    s: &Scenario,
    config: &Config,
    landmarks: &[LandmarkRecord],
) -> (ClapLocalizer, Vec<PoseRow>) {
    let (_, odometry) = odometry_stream(s, OdometryChoice::Records, &config.inekf).unwrap();
    let mut clap = ClapLocalizer::new(config, s.header.initial_pose).unwrap();
    let rows = run_rows(&mut clap, &odometry, landmarks, config.localize.output_hz).unwrap();
    (clap, rows)
}
