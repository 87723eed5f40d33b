//! Scenario records as the messages a robot publishes (IMU, kinematics,
//! landmark detections) and the simulator's truth, and a header's initial
//! pose as a `SET_POSE` reset: the one mapping of the file's contents onto
//! the message types, stamped with the record's time (`origin_ns` is left 0
//! for the publisher to set). The demo's feed, the probe's injection and
//! the trace import use it.

use crate::{FootRecord, Observation};
use claploc_geometry::Pose;
use shared_types::stamp::stamp_ns;
use shared_types::{
    Foot, ImuSample, Landmark, LandmarkFrame, LegKinematics, Pose2d, ResetRequest, TruthPose,
};

/// An IMU record as a message.
pub fn imu_message(t: f64, gyro: [f64; 3], accel: [f64; 3]) -> ImuSample {
    let mut m = ImuSample::default();
    m.header.stamp_ns = stamp_ns(t);
    m.gyro = gyro;
    m.accel = accel;
    m
}

/// A kinematics record as a message (feet beyond [`shared_types::MAX_FEET`] are dropped;
/// the scenario reader already rejects such records).
pub fn kinematics_message(t: f64, feet: &[FootRecord]) -> LegKinematics {
    LegKinematics::new(
        stamp_ns(t),
        feet.iter()
            .map(|f| Foot::new(f.id, f.contact, f.pos, f.cov)),
    )
}

/// A landmarks record as a detections frame (confidence 1 when absent).
/// A record with more observations than the frame holds keeps the nearest,
/// closest first (the one rule for the intake's scenario adapter, the
/// offline run and `claploc trace import`).
pub fn landmark_frame(t: f64, observations: &[Observation]) -> LandmarkFrame {
    let mut m = LandmarkFrame::default();
    m.header.stamp_ns = stamp_ns(t);
    if observations.len() <= shared_types::MAX_LANDMARKS {
        for o in observations {
            m.push(landmark(o));
        }
        return m;
    }
    let mut nearest: Vec<&Observation> = observations.iter().collect();
    nearest.sort_by(|a, b| a.x.hypot(a.y).total_cmp(&b.x.hypot(b.y)));
    for o in &nearest[..shared_types::MAX_LANDMARKS] {
        m.push(landmark(o));
    }
    m
}

/// An observation as a detection (confidence 1 when absent).
pub fn landmark(o: &Observation) -> Landmark {
    Landmark {
        label: o.label as u8,
        _pad: [0; 3],
        confidence: o.confidence.unwrap_or(1.0) as f32,
        x: o.x,
        y: o.y,
    }
}

/// A truth record as a message.
pub fn truth_message(t: f64, pose: &Pose) -> TruthPose {
    let mut m = TruthPose::default();
    m.header.stamp_ns = stamp_ns(t);
    m.pose = pose2d(pose);
    m
}

/// A `SET_POSE` reset to `pose` (a header's initial pose), stamp 0.
pub fn set_pose_request(pose: &Pose) -> ResetRequest {
    ResetRequest::set_pose(pose2d(pose), [0.0; 3])
}

/// A pose as the messages' planar pose.
pub fn pose2d(p: &Pose) -> Pose2d {
    Pose2d {
        x: p.x,
        y: p.y,
        theta: p.theta,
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

        let r = set_pose_request(&Pose::new(-3.0, 1.0, 0.5));
        assert_eq!(r.kind, shared_types::reset_kind::SET_POSE);
        assert_eq!(r.count, 1);
        assert_eq!(
            (r.poses[0].x, r.poses[0].y, r.poses[0].theta),
            (-3.0, 1.0, 0.5)
        );
        assert_eq!(r.header.stamp_ns, 0);
    }
}
