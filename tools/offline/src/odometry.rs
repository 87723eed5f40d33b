//! Odometry sources and the dead-reckoning method.

use crate::{Localizer, PoseOutput};
use claploc_geometry::Pose;
use claploc_inekf::{ImuHold, offline::run_scenario};
use rt_config::InekfConfig;
use scenario::{Observation, Scenario};
use shared_types::pose_status;

/// One odometry sample of an offline run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometrySample {
    /// Time, s.
    pub t: f64,
    /// Planar pose in the odometry frame (only increments are meaningful).
    pub pose: Pose,
    /// The source sees the robot down (InEKF tilt beyond `inekf.fall_tilt`).
    pub fallen: bool,
}

/// Where the odometry of an offline run comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryChoice {
    /// The InEKF over the scenario's imu and kinematics records.
    Inekf,
    /// The scenario's odometry records.
    Records,
    /// The InEKF when the scenario has imu and kinematics records, the
    /// odometry records otherwise.
    Auto,
}

/// The odometry source actually used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometrySource {
    /// The InEKF.
    Inekf,
    /// The scenario's odometry records.
    Records,
}

/// The odometry stream of a scenario for the given choice: the InEKF's
/// planar pose (x, y, yaw in its own frame) and fall flag after every IMU
/// record, or the odometry records.
pub fn odometry_stream(
    scenario: &Scenario,
    choice: OdometryChoice,
    inekf: &InekfConfig,
) -> Result<(OdometrySource, Vec<OdometrySample>), String> {
    let has_raw = !scenario.imu.is_empty() && !scenario.kinematics.is_empty();
    let source = match choice {
        OdometryChoice::Records => OdometrySource::Records,
        OdometryChoice::Inekf => {
            if !has_raw {
                return Err(
                    "--odometry inekf: the scenario has no imu and kinematics records".into(),
                );
            }
            OdometrySource::Inekf
        }
        OdometryChoice::Auto if has_raw => OdometrySource::Inekf,
        OdometryChoice::Auto => OdometrySource::Records,
    };
    match source {
        OdometrySource::Records => {
            if scenario.odometry.is_empty() {
                return Err(
                    "the scenario has no odometry records (and no imu + kinematics for the InEKF)"
                        .into(),
                );
            }
            let v = scenario
                .odometry
                .iter()
                .map(|r| OdometrySample {
                    t: r.t,
                    pose: r.pose,
                    fallen: false,
                })
                .collect();
            Ok((source, v))
        }
        OdometrySource::Inekf => {
            let mut out = Vec::with_capacity(scenario.imu.len());
            run_scenario(scenario, inekf, ImuHold::Previous, None, |t, f| {
                out.push(OdometrySample {
                    t,
                    pose: f.odometry().planar,
                    fallen: f.fallen(),
                });
            })
            .map_err(|e| e.to_string())?;
            Ok((source, out))
        }
    }
}
/// The `odometry` method: dead reckoning from the header's initial pose.
///
/// Without an initial pose there is nothing to anchor the odometry frame in
/// the field frame: the output starts at the origin and says `not_localized`.
pub struct DeadReckoning {
    anchor: Option<Pose>,
    start: Option<Pose>,
    pose: Pose,
    status: u32,
}

impl DeadReckoning {
    /// Dead reckoning from `initial` (field frame) when known.
    pub fn new(initial: Option<Pose>) -> Self {
        Self {
            anchor: initial,
            start: None,
            pose: initial.unwrap_or(Pose::IDENTITY),
            status: if initial.is_some() {
                pose_status::LOCALIZED | pose_status::ODOMETRY_ONLY
            } else {
                pose_status::NOT_LOCALIZED | pose_status::ODOMETRY_ONLY
            },
        }
    }
}

impl Localizer for DeadReckoning {
    fn odometry(&mut self, _t: f64, odometry: &Pose) {
        let start = *self.start.get_or_insert(*odometry);
        let anchor = self.anchor.unwrap_or(Pose::IDENTITY);
        self.pose = anchor.compose(&start.between(odometry));
    }

    fn landmarks(&mut self, _t: f64, _observations: &[Observation]) {}

    fn output(&self) -> PoseOutput {
        PoseOutput {
            pose: self.pose,
            status: self.status,
            ..PoseOutput::default()
        }
    }
}
