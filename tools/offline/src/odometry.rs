//! Odometry sources and the dead-reckoning method.

use crate::{Localizer, PoseOutput};
use claploc_geometry::Pose;
use scenario::{Observation, Scenario, TimedPose};
use shared_types::pose_status;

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

/// The odometry stream of a scenario for the given choice.
///
/// `inekf` runs the filter over imu and kinematics records when that source
/// is chosen (the runner does not depend on the filter crate itself).
pub fn odometry_stream(
    scenario: &Scenario,
    choice: OdometryChoice,
    inekf: Option<&dyn Fn(&Scenario) -> Result<Vec<TimedPose>, String>>,
) -> Result<(OdometrySource, Vec<TimedPose>), String> {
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
        OdometryChoice::Auto => {
            if has_raw && inekf.is_some() {
                OdometrySource::Inekf
            } else {
                OdometrySource::Records
            }
        }
    };
    match source {
        OdometrySource::Records => {
            if scenario.odometry.is_empty() {
                return Err(
                    "the scenario has no odometry records (and no imu + kinematics for the InEKF)"
                        .into(),
                );
            }
            Ok((source, scenario.odometry.clone()))
        }
        OdometrySource::Inekf => {
            let run = inekf.ok_or("the InEKF is not available in this build")?;
            Ok((source, run(scenario)?))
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
