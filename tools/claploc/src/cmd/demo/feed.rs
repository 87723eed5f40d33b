//! The simulated robot's side of the demo: scenario records as the
//! messages a robot publishes (IMU, kinematics, landmark detections) plus
//! the simulator's truth, each published on its topic.
//!
//! `stamp_ns` is the scenario time; `origin_ns` is the monotonic clock read
//! right before the publish (the time the "sensor" produced the sample), so
//! a fused pose's `origin_ns` says which input started its chain.

use claploc_geometry::Pose;
use claploc_runtime::{Publisher, Runtime, RuntimeError, monotonic_ns, topics};
use scenario::{FootRecord, Observation, Record};
use shared_types::{
    Foot, ImuSample, Landmark, LandmarkFrame, LegKinematics, MAX_FEET, Pose2d, TruthPose,
};

/// Scenario time, s, as a header stamp, ns (times before 0 clamp to 0).
pub fn stamp_ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// An IMU record as a message.
pub fn imu_message(t: f64, gyro: [f64; 3], accel: [f64; 3]) -> ImuSample {
    let mut m = ImuSample::default();
    m.header.stamp_ns = stamp_ns(t);
    m.gyro = gyro;
    m.accel = accel;
    m
}

/// A kinematics record as a message (feet beyond [`MAX_FEET`] are dropped;
/// the scenario reader already rejects such records).
pub fn kinematics_message(t: f64, feet: &[FootRecord]) -> LegKinematics {
    let mut m = LegKinematics::default();
    m.header.stamp_ns = stamp_ns(t);
    for (slot, f) in m.feet.iter_mut().zip(feet.iter().take(MAX_FEET)) {
        *slot = Foot {
            id: f.id,
            contact: u8::from(f.contact),
            has_cov: u8::from(f.cov.is_some()),
            _pad: [0; 5],
            pos: f.pos,
            cov: f.cov.unwrap_or([0.0; 3]),
        };
    }
    m.count = feet.len().min(MAX_FEET) as u32;
    m
}

/// A landmarks record as a detections frame (confidence 1 when absent;
/// observations beyond the frame's capacity are dropped, as a detector
/// node would).
pub fn landmark_frame(t: f64, observations: &[Observation]) -> LandmarkFrame {
    let mut m = LandmarkFrame::default();
    m.header.stamp_ns = stamp_ns(t);
    for o in observations {
        let pushed = m.push(Landmark {
            label: o.label as u8,
            _pad: [0; 3],
            confidence: o.confidence.unwrap_or(1.0) as f32,
            x: o.x,
            y: o.y,
        });
        if !pushed {
            break;
        }
    }
    m
}

/// A truth record as a message.
pub fn truth_message(t: f64, pose: &Pose) -> TruthPose {
    let mut m = TruthPose::default();
    m.header.stamp_ns = stamp_ns(t);
    m.pose = Pose2d {
        x: pose.x,
        y: pose.y,
        theta: pose.theta,
    };
    m
}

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
    /// Nothing (odometry records: the InEKF makes its own).
    Nothing,
}

/// The robot's publishers.
pub struct Feed {
    imu: Publisher<ImuSample>,
    kinematics: Publisher<LegKinematics>,
    detections: Publisher<LandmarkFrame>,
    truth: Publisher<TruthPose>,
}

impl Feed {
    /// Publishers on the robot's topics for `rt`'s node.
    pub fn new(rt: &Runtime) -> Result<Self, RuntimeError> {
        Ok(Self {
            imu: rt.publisher(&topics::IMU)?,
            kinematics: rt.publisher(&topics::KINEMATICS)?,
            detections: rt.publisher(&topics::DETECTIONS)?,
            truth: rt.publisher(&topics::TRUTH)?,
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
            Record::Odometry { .. } => Published::Nothing,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{Label, MAX_LANDMARKS};

    #[test]
    fn records_become_messages_with_scenario_time_stamps() {
        let m = imu_message(1.234, [0.1, 0.2, 0.3], [0.0, 0.0, 9.81]);
        assert_eq!(m.header.stamp_ns, 1_234_000_000);
        assert_eq!((m.gyro, m.accel), ([0.1, 0.2, 0.3], [0.0, 0.0, 9.81]));
        assert_eq!(m.header.origin_ns, 0, "stamped at publish");

        let feet = [
            FootRecord {
                id: 0,
                contact: true,
                pos: [0.0, 0.1, -0.7],
                cov: None,
            },
            FootRecord {
                id: 1,
                contact: false,
                pos: [0.0, -0.1, -0.6],
                cov: Some([1e-4; 3]),
            },
        ];
        let k = kinematics_message(0.002, &feet);
        assert_eq!(k.header.stamp_ns, 2_000_000);
        assert_eq!(k.count, 2);
        assert_eq!((k.feet[0].contact, k.feet[0].has_cov), (1, 0));
        assert_eq!((k.feet[1].contact, k.feet[1].has_cov), (0, 1));
        assert_eq!(k.feet[1].cov, [1e-4; 3]);

        let obs: Vec<Observation> = (0..MAX_LANDMARKS + 3)
            .map(|i| Observation {
                label: Label::T,
                x: i as f64,
                y: -1.0,
                confidence: (i == 0).then_some(0.5),
            })
            .collect();
        let f = landmark_frame(2.0, &obs);
        assert_eq!(f.count as usize, MAX_LANDMARKS, "capped at the capacity");
        assert_eq!(f.landmarks[0].label, Label::T as u8);
        assert_eq!(
            (f.landmarks[0].confidence, f.landmarks[1].confidence),
            (0.5, 1.0)
        );
        assert_eq!((f.landmarks[3].x, f.landmarks[3].y), (3.0, -1.0));

        let t = truth_message(0.5, &Pose::new(1.0, 2.0, 0.3));
        assert_eq!(t.header.stamp_ns, 500_000_000);
        assert_eq!((t.pose.x, t.pose.y, t.pose.theta), (1.0, 2.0, 0.3));
        assert_eq!(stamp_ns(-1.0), 0);
    }
}
