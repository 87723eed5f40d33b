//! The CLAP method of the offline run: the live pipeline's nodes, composed in
//! one process on scenario time, fed the same messages the processes
//! exchange over shared memory, each node reading them in the order its
//! process does:
//!
//! * each landmark frame is built and screened as the intake does it
//!   ([`intake::adapter::frame_from_observations`], [`FrameValidator`]:
//!   confidence threshold, range, the `clap.max_landmarks` cap and its
//!   `keep` rule; then the [`RateLimiter`], all on the frame's stamp), then
//!   goes to the local node ([`LocalNode`], the clap-local process); its
//!   `LocalEstimate` goes to the verifier node and the fusion node, its
//!   `Hypotheses` to the verifier node, and the fused pose fusion gives for
//!   it to the local and verifier nodes;
//! * each odometry sample (an `Odometry` message, `FALLEN` while the source
//!   sees the robot down, `REINITIALISED` on the first, as the InEKF process
//!   starts its frame) goes to the fusion node ([`FusionNode`], the fusion
//!   process), which gives its fused pose and those of the estimates that
//!   waited for it; then the sample goes to the local and verifier nodes,
//!   then those poses, in that order;
//! * the verifier node ([`VerifierNode`], the global-verifier process)
//!   runs, when it is due, at the first of those poses (the first of a new
//!   stamp); its `GlobalEstimate` goes to the fusion node once fusion has
//!   given its poses for the sample, and the pose fusion gives for it to
//!   the local and verifier nodes.
//!
//! What differs from the live processes is only when a message arrives,
//! never what is done with it: here every message is handled before the
//! next input. A lockstep replay (`runtime.lockstep`, `claploc trace replay
//! --lockstep`) delivers them the same way, and gives the same poses, bit
//! for bit (tests/tests/lockstep.rs).

use crate::{Localizer, PoseOutput};
use clap_local::LocalNode;
use claploc_geometry::Pose;
use fusion::FusionNode;
use global_verifier::VerifierNode;
use intake::adapter::frame_from_observations;
use intake::{FrameValidator, Offer, RateLimiter};
use rt_config::{Config, ConfigError};
use scenario::Observation;
use shared_types::stamp::stamp_ns;
use shared_types::{FusedPose, LandmarkFrame, Odometry, Pose2d, ResetRequest, odometry_status};

/// CLAP: the intake's screening, the local, verifier and fusion nodes.
pub struct ClapLocalizer {
    intake: FrameValidator,
    limiter: RateLimiter,
    local: LocalNode,
    verifier: VerifierNode,
    fusion: FusionNode,
    /// The screened frame (reused: no allocation per frame).
    screened: LandmarkFrame,
    fallen: bool,
    /// No odometry sample yet (the first says `REINITIALISED`).
    first_odometry: bool,
    /// The next odometry sample's orientation ([`Localizer::attitude`]).
    orientation: [f64; 4],
    /// Fused poses not yet given to the local and verifier nodes, in the
    /// order fusion gave them (reused: no allocation per sample).
    poses: Vec<FusedPose>,
    /// Frames the intake's screening rejected whole.
    frames_rejected: u64,
}

impl ClapLocalizer {
    /// A localizer for the config; `initial` is the scenario's initial pose.
    /// The camera calibration starts from `calibration.path` as the live
    /// clap-local's does (read, never written: a replay does not change
    /// what the robot starts with next).
    pub fn new(config: &Config, initial: Option<Pose>) -> Result<Self, ConfigError> {
        let mut local = LocalNode::new(config)?;
        local.load_persisted_calibration(config)?;
        Ok(Self {
            intake: FrameValidator::new(config),
            limiter: RateLimiter::new(config.intake.max_rate_hz, config.intake.max_burst),
            local,
            verifier: VerifierNode::new(config)?,
            fusion: FusionNode::new(config, initial),
            screened: LandmarkFrame::default(),
            fallen: false,
            first_odometry: true,
            orientation: crate::odometry::UPRIGHT,
            poses: Vec::with_capacity(8),
            frames_rejected: 0,
        })
    }

    /// Rejections of the local path's step by reason (the codes
    /// [`ClapLocal`](clap_local::ClapLocal) counts).
    pub fn local_counters(&self) -> &clap_local::RejectCounters {
        self.local.local().counters()
    }

    /// The local node (its calibration: [`LocalNode::calibration_message`]).
    pub fn local_node(&self) -> &LocalNode {
        &self.local
    }

    /// Landmark frames the intake's screening rejected whole.
    pub fn frames_rejected(&self) -> u64 {
        self.frames_rejected
    }

    /// A reset request, to the nodes that read `claploc/reset` (fusion
    /// first, as its process answers at once); `true` when fusion took it.
    pub fn reset(&mut self, r: &ResetRequest) -> bool {
        let taken = self.fusion.reset(r);
        self.verifier.reset_request(r);
        if taken {
            self.poses.push(*self.fusion.out());
            self.poses_to_readers();
        }
        taken
    }

    /// Gives the queued fused poses to the nodes that read `claploc/pose`,
    /// oldest first; a verifier run they trigger goes to fusion after them,
    /// and the pose fusion gives for it follows them.
    fn poses_to_readers(&mut self) {
        let mut global = None;
        for p in self.poses.drain(..) {
            self.local.pose_sample(&p);
            if self.verifier.pose_sample(&p) {
                global = Some(*self.verifier.out());
            }
        }
        if let Some(g) = global
            && self.fusion.global(&g)
        {
            let p = *self.fusion.out();
            self.local.pose_sample(&p);
            // the same stamp: never a second run
            self.verifier.pose_sample(&p);
        }
    }

    /// One frame the intake publishes.
    fn published_frame(&mut self, frame: &LandmarkFrame) {
        if !self.local.frame(frame) {
            return;
        }
        // the estimate, then the hypotheses (the process's order); the
        // verifier only keeps them until its next run
        let estimate = *self.local.estimate();
        self.verifier.local_estimate(&estimate);
        self.verifier.frame(self.local.hypotheses());
        if self.fusion.local(&estimate) {
            self.poses.push(*self.fusion.out());
        }
        self.poses_to_readers();
    }
}

impl Localizer for ClapLocalizer {
    fn attitude(&mut self, orientation: [f64; 4]) {
        self.orientation = orientation;
    }

    fn odometry(&mut self, t: f64, odometry: &Pose) {
        let mut o = Odometry {
            planar: Pose2d::from(*odometry),
            orientation: self.orientation,
            status: odometry_status::VALID,
            ..Odometry::default()
        };
        if self.fallen {
            o.status |= odometry_status::FALLEN;
        }
        if std::mem::take(&mut self.first_odometry) {
            o.status |= odometry_status::REINITIALISED;
        }
        o.header.stamp_ns = stamp_ns(t);
        if self.fusion.odometry(&o) {
            self.poses.push(*self.fusion.out());
        }
        let poses = &mut self.poses;
        self.fusion.apply_pending(&mut |p| poses.push(*p));
        self.local.odometry_sample(&o);
        self.verifier.odometry_sample(&o);
        self.poses_to_readers();
    }

    /// The live processes see only the odometry source's own samples: the
    /// nodes carry a frame's estimate to them with their histories.
    fn odometry_at_frame(&mut self, _t: f64, _odometry: &Pose) {}

    fn landmarks(&mut self, t: f64, observations: &[Observation]) {
        let (frame, _left_out) = frame_from_observations(t, observations);
        // the host time of a replay is the frame's own time
        let now = frame.header.stamp_ns;
        if self
            .intake
            .validate(&frame, now, &mut self.screened)
            .is_err()
        {
            self.frames_rejected += 1;
            return;
        }
        if self.limiter.offer(&self.screened, now) == Offer::Publish {
            let screened = self.screened;
            self.published_frame(&screened);
        }
        if let Some(held) = self.limiter.take_due(now) {
            self.published_frame(&held);
        }
    }

    fn fall(&mut self, _t: f64, fallen: bool) {
        // takes effect with the odometry sample that follows
        self.fallen = fallen;
    }

    /// A scenario's reset: to the fusion and verifier nodes, as the live
    /// processes take it from `claploc/reset` ([`ClapLocalizer::reset`]).
    fn reset_request(&mut self, _t: f64, request: &ResetRequest) {
        self.reset(request);
    }

    fn fused(&self) -> Option<FusedPose> {
        Some(*self.fusion.out())
    }

    fn summary(&self) -> Option<String> {
        let s = self.fusion.odometry_scale();
        let (learned, refused) = s.counts();
        let (drift_learned, drift_refused) = s.drift_counts();
        let refused_headings = s.refused_headings();
        let (mean_factor, factor) = self.fusion.motion_scale();
        Some(format!(
            "odometry distance scale learned: {:.4} +- {:.4} ({learned} spans, {refused} refused; \
             fusion.odometry_scale_learning); heading drift learned: {:.3} +- {:.3} deg/s \
             ({drift_learned} spans, {drift_refused} refused, {refused_headings} estimates \
             refused; fusion.odometry_drift_learning); motion noise factor: {mean_factor:.2} on \
             average, {factor:.2} at the end (fusion.motion_adapt_*); \
             sensor resets: {} (fusion.sensor_reset_*); stale pools: {} (verifier.change_*)",
            s.scale(),
            s.std(),
            s.drift().to_degrees(),
            s.drift_std().to_degrees(),
            self.fusion.sensor_resets(),
            self.verifier.stale_pools()
        ))
    }

    fn output(&self) -> PoseOutput {
        let o = self.fusion.output();
        PoseOutput {
            pose: o.pose,
            status: o.status,
            local_support: o.local_support,
            global_support: o.global_support,
            resets: o.resets,
        }
    }
}
