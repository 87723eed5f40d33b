//! What the demo reads back from the stack, and its bookkeeping.

use super::stats::{Latency, Origins, ProcessUsage, ServiceHealth, Source};
use claploc_geometry::Pose;
use scenario::{PoseRow, TimedPose};
use shared_types::{FusedPose, pose_status};
use std::collections::BTreeMap;

/// Everything the demo observes.
pub(super) struct Observed {
    pub(super) poses: Vec<PoseRow>,
    pub(super) truth: Vec<TimedPose>,
    pub(super) origins: Origins,
    pub(super) imu_latency: Latency,
    pub(super) landmark_latency: Latency,
    pub(super) second_imu: Latency,
    pub(super) second_landmark: Latency,
    pub(super) poses_this_second: u64,
    pub(super) frames_this_second: u64,
    pub(super) last_pose: Option<FusedPose>,
    pub(super) odometry_only_poses: u64,
    pub(super) health: BTreeMap<String, ServiceHealth>,
    /// Per service at the last live line: reports, cycles, and the lines
    /// in a row without a report ([`super::live::stall_notes`]).
    pub(super) liveness: BTreeMap<String, (u64, u64, u32)>,
    pub(super) usage: BTreeMap<String, ProcessUsage>,
    pub(super) events: Vec<String>,
    /// The newest camera calibration clap-local published.
    pub(super) calibration: Option<shared_types::Calibration>,
}

impl Observed {
    pub(super) fn new() -> Self {
        Self {
            poses: Vec::new(),
            truth: Vec::new(),
            origins: Origins::default(),
            imu_latency: Latency::new(),
            landmark_latency: Latency::new(),
            second_imu: Latency::new(),
            second_landmark: Latency::new(),
            poses_this_second: 0,
            frames_this_second: 0,
            last_pose: None,
            odometry_only_poses: 0,
            health: BTreeMap::new(),
            liveness: BTreeMap::new(),
            usage: BTreeMap::new(),
            events: Vec::new(),
            calibration: None,
        }
    }

    pub(super) fn pose(&mut self, p: &FusedPose) {
        let latency = p.header.publish_ns.saturating_sub(p.header.origin_ns);
        match self.origins.classify(p.header.origin_ns) {
            Some(Source::Imu) => {
                self.imu_latency.record(latency);
                self.second_imu.record(latency);
            }
            Some(Source::Landmarks) => {
                self.landmark_latency.record(latency);
                self.second_landmark.record(latency);
            }
            None => {}
        }
        if p.status & pose_status::ODOMETRY_ONLY != 0 {
            self.odometry_only_poses += 1;
        }
        self.poses_this_second += 1;
        let row = PoseRow {
            t: shared_types::stamp::seconds(p.header.stamp_ns),
            pose: Pose::new(p.pose.x, p.pose.y, p.pose.theta),
            localized: p.status & pose_status::NOT_LOCALIZED == 0,
        };
        // A pose published for a local or global estimate carries the
        // newest odometry stamp again: the newer pose of one time wins.
        match self.poses.last_mut() {
            Some(last) if last.t == row.t => *last = row,
            _ => self.poses.push(row),
        }
        self.last_pose = Some(*p);
    }
}

/// What the demo reads from the stack.
pub(super) struct Outputs {
    pub(super) poses: claploc_runtime::Subscriber<FusedPose>,
    pub(super) landmarks: claploc_runtime::Subscriber<shared_types::LandmarkFrame>,
    pub(super) locals: claploc_runtime::Subscriber<shared_types::LocalEstimate>,
    pub(super) health: claploc_runtime::Subscriber<shared_types::Health>,
    pub(super) calibration: claploc_runtime::Subscriber<shared_types::Calibration>,
}
