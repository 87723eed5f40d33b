//! The CLAP method of the offline run: the live pipeline's nodes, composed in
//! one process on scenario time, fed the same messages the processes
//! exchange over shared memory, in the order the pipeline makes them:
//!
//! * each landmark frame is built and screened as the intake does it
//!   ([`intake::adapter::frame_from_observations`], [`FrameValidator`]:
//!   confidence threshold, range, the `clap.max_landmarks` cap and its
//!   `keep` rule), then goes to the local node ([`LocalNode`], the
//!   clap-local process); its `LocalEstimate` goes to the verifier node and
//!   the fusion node, then its `Hypotheses` to the verifier node;
//! * each odometry sample (an `Odometry` message, `FALLEN` while the source
//!   sees the robot down) goes to the fusion node ([`FusionNode`], the
//!   fusion process), then to the local and verifier nodes; every fused pose
//!   the fusion node gives goes to the local and verifier nodes, as the
//!   processes read `claploc/pose`;
//! * the verifier node ([`VerifierNode`], the global-verifier process)
//!   runs when it says it is due (its schedule on the odometry stamps, and
//!   its frame triggers), and its `GlobalEstimate` goes to the fusion node.
//!
//! What differs from the live processes is only when a message arrives,
//! never what is done with it: here every message is handled before the
//! next input, as a lockstep replay would deliver it.

use crate::{Localizer, PoseOutput};
use clap_local::LocalNode;
use claploc_geometry::Pose;
use fusion::FusionNode;
use global_verifier::VerifierNode;
use intake::FrameValidator;
use intake::adapter::frame_from_observations;
use rt_config::{Config, ConfigError};
use scenario::Observation;
use shared_types::{FusedPose, LandmarkFrame, Odometry, Pose2d, ResetRequest, odometry_status};

/// CLAP: the intake's screening, the local, verifier and fusion nodes.
pub struct ClapLocalizer {
    intake: FrameValidator,
    local: LocalNode,
    verifier: VerifierNode,
    fusion: FusionNode,
    /// The screened frame (reused: no allocation per frame).
    screened: LandmarkFrame,
    fallen: bool,
    /// Frames the intake's screening rejected whole.
    frames_rejected: u64,
}

impl ClapLocalizer {
    /// A localizer for the config; `initial` is the scenario's initial pose.
    pub fn new(config: &Config, initial: Option<Pose>) -> Result<Self, ConfigError> {
        Ok(Self {
            intake: FrameValidator::new(config),
            local: LocalNode::new(config)?,
            verifier: VerifierNode::new(config)?,
            fusion: FusionNode::new(config, initial),
            screened: LandmarkFrame::default(),
            fallen: false,
            frames_rejected: 0,
        })
    }

    /// Rejections of the local path's step by reason (the codes
    /// [`ClapLocal`](clap_local::ClapLocal) counts).
    pub fn local_counters(&self) -> &clap_local::RejectCounters {
        self.local.local().counters()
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
            let p = *self.fusion.out();
            Self::pose_to_readers(&mut self.local, &mut self.verifier, &p);
        }
        taken
    }

    /// A fused pose, to the nodes that read `claploc/pose`.
    fn pose_to_readers(local: &mut LocalNode, verifier: &mut VerifierNode, p: &FusedPose) {
        local.pose_sample(p);
        verifier.pose_sample(p);
    }

    /// Applies the estimates the fusion node holds for the odometry.
    fn fusion_pending(&mut self) {
        let (local, verifier) = (&mut self.local, &mut self.verifier);
        self.fusion
            .apply_pending(&mut |p| Self::pose_to_readers(local, verifier, p));
    }

    /// Runs the verifier when it is due; its answer goes to fusion.
    fn verify_if_due(&mut self) {
        if self.verifier.due() && self.verifier.verify() {
            let g = *self.verifier.out();
            if self.fusion.global(&g) {
                let p = *self.fusion.out();
                Self::pose_to_readers(&mut self.local, &mut self.verifier, &p);
            }
        }
    }
}

impl Localizer for ClapLocalizer {
    fn odometry(&mut self, t: f64, odometry: &Pose) {
        let mut o = Odometry {
            planar: Pose2d::from(*odometry),
            status: odometry_status::VALID,
            ..Odometry::default()
        };
        if self.fallen {
            o.status |= odometry_status::FALLEN;
        }
        o.header.stamp_ns = stamp_ns(t);
        if self.fusion.odometry(&o) {
            let p = *self.fusion.out();
            Self::pose_to_readers(&mut self.local, &mut self.verifier, &p);
        }
        self.fusion_pending();
        self.local.odometry_sample(&o);
        self.verifier.odometry_sample(&o);
        self.verify_if_due();
    }

    /// The live processes see only the odometry source's own samples: the
    /// nodes carry a frame's estimate to them with their histories.
    fn odometry_at_frame(&mut self, _t: f64, _odometry: &Pose) {}

    fn landmarks(&mut self, t: f64, observations: &[Observation]) {
        let (frame, _left_out) = frame_from_observations(t, observations);
        // the host time of a replay is the frame's own time
        if self
            .intake
            .validate(&frame, frame.header.stamp_ns, &mut self.screened)
            .is_err()
        {
            self.frames_rejected += 1;
            return;
        }
        if !self.local.frame(&self.screened) {
            return;
        }
        // the estimate first (fusion waits for it), then the hypotheses
        let estimate = *self.local.estimate();
        self.verifier.local_estimate(&estimate);
        if self.fusion.local(&estimate) {
            let p = *self.fusion.out();
            Self::pose_to_readers(&mut self.local, &mut self.verifier, &p);
        }
        self.verifier.frame(self.local.hypotheses());
        self.verify_if_due();
    }

    fn fall(&mut self, _t: f64, fallen: bool) {
        // takes effect with the odometry sample that follows
        self.fallen = fallen;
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

/// Scenario time (s) as a message stamp (ns), as the intake stamps a
/// scenario record.
fn stamp_ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}
