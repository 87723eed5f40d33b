//! The simulated robot's side of the demo: scenario records as the
//! messages a robot publishes (IMU, kinematics, landmark detections) plus
//! the simulator's truth (`scenario::messages`), each published on its
//! topic; a scenario's reset records on `claploc/reset`.
//!
//! `stamp_ns` is the scenario time; `origin_ns` is the monotonic clock read
//! right before the publish (the time the "sensor" produced the sample), so
//! a fused pose's `origin_ns` says which input started its chain.

use claploc_runtime::{Publisher, Runtime, RuntimeError, monotonic_ns, topics};
use scenario::Record;
use scenario::messages::{imu_message, kinematics_message, landmark_frame, truth_message};
use shared_types::{ImuSample, LandmarkFrame, LegKinematics, ResetRequest, TruthPose};

/// What [`Feed::publish`] published.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Published {
    /// An IMU sample with this `origin_ns`.
    Imu(u64),
    /// Kinematics.
    Kinematics,
    /// A detections frame with this `origin_ns`.
    Detections(u64),
    /// Truth.
    Truth,
    /// A reset.
    Reset,
    /// Nothing (odometry records: the InEKF makes its own).
    Nothing,
}

/// The robot's publishers.
pub struct Feed {
    imu: Publisher<ImuSample>,
    kinematics: Publisher<LegKinematics>,
    detections: Publisher<LandmarkFrame>,
    truth: Publisher<TruthPose>,
    resets: Publisher<ResetRequest>,
}

impl Feed {
    /// Publishers on the robot's topics for `rt`'s node.
    pub fn new(rt: &Runtime) -> Result<Self, RuntimeError> {
        Ok(Self {
            imu: rt.publisher(&topics::IMU)?,
            kinematics: rt.publisher(&topics::KINEMATICS)?,
            detections: rt.publisher(&topics::DETECTIONS)?,
            truth: rt.publisher(&topics::TRUTH)?,
            resets: rt.publisher(&topics::RESET)?,
        })
    }

    /// Subscribers on the IMU and detection topics (inekf and intake have
    /// connected once both are at least 1).
    pub fn readers(&self) -> (usize, usize) {
        (
            self.imu.subscriber_count(),
            self.detections.subscriber_count(),
        )
    }

    /// Publishes one record as its message.
    pub fn publish(&self, r: &Record) -> Result<Published, RuntimeError> {
        Ok(match r {
            Record::Imu { t, gyro, accel } => {
                let mut m = imu_message(*t, *gyro, *accel);
                m.header.origin_ns = monotonic_ns();
                self.imu.publish(&m)?;
                Published::Imu(m.header.origin_ns)
            }
            Record::Kinematics { t, feet } => {
                let mut m = kinematics_message(*t, feet);
                m.header.origin_ns = monotonic_ns();
                self.kinematics.publish(&m)?;
                Published::Kinematics
            }
            Record::Landmarks { t, observations } => {
                let mut m = landmark_frame(*t, observations);
                m.header.origin_ns = monotonic_ns();
                self.detections.publish(&m)?;
                Published::Detections(m.header.origin_ns)
            }
            Record::Truth { t, pose } => {
                self.truth.publish(&truth_message(*t, pose))?;
                Published::Truth
            }
            Record::Reset { t, request } => {
                let mut m = *request;
                m.header.stamp_ns = shared_types::stamp::stamp_ns(*t);
                m.header.origin_ns = monotonic_ns();
                self.resets.publish(&m)?;
                Published::Reset
            }
            Record::Odometry { .. } => Published::Nothing,
        })
    }
}
