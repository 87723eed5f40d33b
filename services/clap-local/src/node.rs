//! The local node: everything the clap-local process does with one message,
//! as a pure step, so that the process (`claploc-clap-local`) and the
//! offline run (`claploc localize`) run the same code.
//!
//! On each `LandmarkFrame` it runs [`ClapLocal`]: observations, pair
//! hypotheses, and the local cluster around the prior, the fused pose at
//! the frame's time (from the fused-pose history, carried with the odometry
//! when the frame is newer). It gives the `LocalEstimate` (valid 0 without
//! a prior or without support) and the frame's `Hypotheses` with the
//! odometry pose at the frame's time, for the verifier; both carry the
//! frame's `stamp_ns` and `origin_ns`. While fusion says `NOT_LOCALIZED`
//! there is no prior: hypotheses only.
//!
//! Rejections are counted by [`RejectReason`] ([`LocalNode::counters`]):
//! codes 0-5 by [`ClapLocal`], the frame and stream reasons by the node.

use crate::{ClapLocal, RawObservation, RejectCounters, RejectReason};
use claploc_geometry::{Pose, PoseHistory};
use rt_config::{Config, ConfigError};
use shared_types::stamp::{StampGate, seconds};
use shared_types::{
    FusedPose, Hypotheses, Hypothesis, LandmarkFrame, LocalEstimate, MAX_LANDMARKS, Odometry,
    Pose2d, odometry_status, pose_status,
};

/// Samples kept of the odometry and fused-pose streams (1 s at 500 Hz):
/// the longest a frame may arrive after its exposure and still find them.
const HISTORY: usize = 512;
/// Frames in a row going back in time before their source counts as restarted.
pub const RESYNC_AFTER_FRAMES: u32 = 10;

/// The local process's state and policy; see the module doc.
pub struct LocalNode {
    local: ClapLocal,
    /// The node's own rejections (the frame and stream reasons).
    counters: RejectCounters,
    odometry: PoseHistory,
    fused: PoseHistory,
    localized: bool,
    /// Fusion says the heading is lost (a fall, until the verifier gives it
    /// back): the frame's estimate confirms no pose to gate foreign
    /// observations by.
    fallen: bool,
    frames: StampGate,
    hypotheses: Box<Hypotheses>,
    estimate: LocalEstimate,
}

impl LocalNode {
    /// A node for the config.
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        Ok(Self {
            local: ClapLocal::new(config)?,
            counters: RejectCounters::default(),
            odometry: PoseHistory::new(HISTORY),
            fused: PoseHistory::new(HISTORY),
            localized: false,
            fallen: false,
            frames: StampGate::new(RESYNC_AFTER_FRAMES),
            hypotheses: Box::new(Hypotheses::empty()),
            estimate: LocalEstimate::default(),
        })
    }

    /// The local path (its map, observations and hypotheses of the last frame).
    pub fn local(&self) -> &ClapLocal {
        &self.local
    }

    /// The last frame's estimate (after [`Self::frame`] returned `true`).
    pub fn estimate(&self) -> &LocalEstimate {
        &self.estimate
    }

    /// The last frame's hypotheses (after [`Self::frame`] returned `true`).
    pub fn hypotheses(&self) -> &Hypotheses {
        &self.hypotheses
    }

    /// Rejections by reason since construction: [`ClapLocal`]'s and the
    /// node's (see the module doc).
    pub fn counters(&self) -> RejectCounters {
        self.local.counters().plus(&self.counters)
    }

    /// Counts `n` rejections for `reason`.
    pub fn count(&mut self, reason: RejectReason, n: u64) {
        self.counters.add(reason, n);
    }

    /// One odometry sample.
    pub fn odometry_sample(&mut self, o: &Odometry) {
        if o.status & odometry_status::REINITIALISED != 0 {
            // a new odometry frame: the old samples are not comparable
            self.odometry.clear();
        }
        if !self
            .odometry
            .push(seconds(o.header.stamp_ns), Pose::from(o.planar))
        {
            self.count(RejectReason::StreamSampleInvalid, 1);
        }
    }

    /// One fused pose.
    pub fn pose_sample(&mut self, p: &FusedPose) {
        self.localized = p.status & pose_status::NOT_LOCALIZED == 0;
        self.fallen = p.status & pose_status::FALLEN != 0;
        if !self.localized || p.status & pose_status::RESET != 0 {
            // the pose jumped (or is none): no interpolation across it
            self.fused.clear();
        }
        if self.localized
            && !self
                .fused
                .push(seconds(p.header.stamp_ns), Pose::from(p.pose))
        {
            self.count(RejectReason::StreamSampleInvalid, 1);
        }
    }

    /// Runs the local path on `frame`; `false` when it was rejected.
    pub fn frame(&mut self, frame: &LandmarkFrame) -> bool {
        if frame.count as usize > MAX_LANDMARKS {
            self.count(RejectReason::FrameCountOverCapacity, 1);
            return false;
        }
        let stamp = frame.header.stamp_ns;
        if !self.frames.check(stamp).accepted() {
            self.count(RejectReason::FrameOutOfOrder, 1);
            return false;
        }
        let t = seconds(stamp);
        self.local
            .set_observations(frame.landmarks().iter().map(RawObservation::from));
        self.local.generate();
        let odometry = self
            .odometry
            .at_or_carried(t, &self.odometry)
            .unwrap_or(Pose::IDENTITY);
        let prior = if self.localized {
            self.fused.at_or_carried(t, &self.odometry)
        } else {
            None
        };
        let estimate = prior.and_then(|p| self.local.cluster(&p));

        let header = shared_types::Header {
            stamp_ns: stamp,
            origin_ns: frame.header.origin_ns,
            ..shared_types::Header::default()
        };
        self.estimate = LocalEstimate {
            header,
            frame_seq: frame.header.seq,
            prior: Pose2d::from(prior.unwrap_or(Pose::IDENTITY)),
            total: self.local.hypotheses().len() as u32,
            ..LocalEstimate::default()
        };
        if let Some(e) = estimate {
            self.estimate.pose = Pose2d::from(e.pose);
            self.estimate.cov = e.cov;
            self.estimate.support = e.support;
            self.estimate.total = e.total;
            self.estimate.valid = 1;
        }
        let h = &mut *self.hypotheses;
        h.header = header;
        h.frame_seq = frame.header.seq;
        h.odometry_at_frame = Pose2d::from(odometry);
        h.truncated = self.local.truncated() as u32;
        // the pool's foreign gate: under the frame's own estimate, unless down
        let confirmed = estimate.filter(|_| !self.fallen).map(|e| e.pose);
        let mut n = 0;
        for (dst, src) in h
            .poses
            .iter_mut()
            .zip(self.local.pool_hypotheses(confirmed.as_ref()))
        {
            *dst = Hypothesis {
                pose: Pose2d::from(src.pose),
                weight: src.weight,
            };
            n += 1;
        }
        h.count = n as u32;
        true
    }
}
