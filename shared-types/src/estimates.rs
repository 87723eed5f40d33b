//! Estimates: odometry, hypotheses, the local and global estimates, the
//! fused pose, fusion's particles, reset requests, the ground truth.

use crate::{Header, MAX_HYPOTHESES, MAX_PARTICLE_SAMPLES, Pose2d};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Status bits of [`Odometry::status`].
pub mod odometry_status {
    /// The filter is running from a valid state.
    pub const VALID: u32 = 1 << 0;
    /// The tilt exceeds the configured fall angle (the robot is down).
    pub const FALLEN: u32 = 1 << 1;
    /// The filter re-initialised since the previous message.
    pub const REINITIALISED: u32 = 1 << 2;
}

/// Odometry from the InEKF (or another odometry source).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::OdometryV1")]
pub struct Odometry {
    /// Header; `stamp_ns` is the time of the IMU sample this state is at.
    pub header: Header,
    /// Orientation of the body in the odometry frame, unit quaternion (w, x, y, z).
    pub orientation: [f64; 4],
    /// Velocity of the body in the odometry frame, m/s.
    pub velocity: [f64; 3],
    /// Position of the body in the odometry frame, m.
    pub position: [f64; 3],
    /// Planar pose (x, y, yaw) in the odometry frame; only increments are meaningful.
    pub planar: Pose2d,
    /// Covariance of `planar`, row-major 3x3, (m, m, rad).
    pub planar_cov: [f64; 9],
    /// [`odometry_status`] bits.
    pub status: u32,
    /// Padding, zero.
    pub _pad: u32,
}

/// One pose hypothesis of a pair of observations (paper eq. 1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::HypothesisV1")]
pub struct Hypothesis {
    /// Pose in the field frame.
    pub pose: Pose2d,
    /// Weight (inverse geometric variance, 1/m^2 scale), > 0.
    pub weight: f64,
}

/// All hypotheses of one landmark frame, for the global verifier.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::HypothesesV1")]
pub struct Hypotheses {
    /// Header; `stamp_ns` is the landmark frame's measurement time.
    pub header: Header,
    /// `seq` of the landmark frame they came from.
    pub frame_seq: u64,
    /// Odometry-frame pose of the robot at the frame's time (lets the
    /// verifier carry old hypotheses to "now").
    pub odometry_at_frame: Pose2d,
    /// Number of valid entries (read them through [`Hypotheses::poses`]).
    pub count: u32,
    /// 1 when the per-frame capacity was hit and hypotheses were dropped.
    pub truncated: u32,
    /// Hypotheses, the first `count` valid.
    pub poses: [Hypothesis; MAX_HYPOTHESES],
}

impl Hypotheses {
    /// The valid hypotheses; `count` clamped to the capacity.
    pub fn poses(&self) -> &[Hypothesis] {
        &self.poses[..(self.count as usize).min(MAX_HYPOTHESES)]
    }

    /// An empty message.
    pub fn empty() -> Self {
        Self {
            header: Header::default(),
            frame_seq: 0,
            odometry_at_frame: Pose2d::default(),
            count: 0,
            truncated: 0,
            poses: [Hypothesis::default(); MAX_HYPOTHESES],
        }
    }
}

/// The naive local cluster of one frame (paper Alg. 1 line 13).
///
/// V2 (same 176 bytes): `observations` and `fitting` in the first two
/// bytes of V1's padding (a V1 publisher's zero padding would read as a
/// frame that fits nothing: hence the new name).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::LocalEstimateV2")]
pub struct LocalEstimate {
    /// Header; `stamp_ns` is the landmark frame's measurement time.
    pub header: Header,
    /// `seq` of the landmark frame.
    pub frame_seq: u64,
    /// Estimated pose in the field frame (valid when `valid == 1`).
    pub pose: Pose2d,
    /// Covariance of `pose`, row-major 3x3 (m, m, rad).
    pub cov: [f64; 9],
    /// The prior the cluster was centred on, field frame.
    pub prior: Pose2d,
    /// Hypotheses inside the final cluster window.
    pub support: u32,
    /// Hypotheses of the frame.
    pub total: u32,
    /// 1 when `pose` is an estimate, 0 for "no estimate" (no support).
    pub valid: u8,
    /// Landmarks of the frame the local path used (after the intake's
    /// screening and the `clap.max_landmarks` cap).
    pub observations: u8,
    /// Of them, those within `clap.refine_gate_sigmas` of their sigma (at
    /// least 0.5 m) of a map landmark of their class, placed with `prior`;
    /// 0 without a prior.
    /// After a kidnap almost none fit (the verifier's stale-pool check).
    pub fitting: u8,
    /// Padding, zero.
    pub _pad: [u8; 5],
}

/// The global K-means verifier's answer.
///
/// V2 (same 104 bytes): `prior_support` in the last 4 bytes of V1's
/// padding (a V1 reader would take it for padding, a V2 reader would read a
/// V1 publisher's zero padding as no support: hence the new name).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::GlobalEstimateV2")]
pub struct GlobalEstimate {
    /// Header; `stamp_ns` is the time the pooled hypotheses were carried to.
    pub header: Header,
    /// Both centroids (K = 2, the field's two-fold symmetry), field frame.
    pub centroids: [Pose2d; 2],
    /// Hypotheses within `delta_t` of each centroid after trimming.
    pub support: [u32; 2],
    /// Index of the centroid nearest the prior (0 or 1).
    pub chosen: u32,
    /// Hypotheses pooled.
    pub pooled: u32,
    /// 1 when the centroids are an answer, 0 when too few hypotheses.
    pub valid: u8,
    /// Padding, zero.
    pub _pad: [u8; 3],
    /// Pooled hypotheses within `delta_t` of the prior the verifier was
    /// given (the fused pose): the merge policy compares it with the chosen
    /// centroid's support.
    pub prior_support: u32,
}

/// Status bits of [`FusedPose::status`].
pub mod pose_status {
    /// The pose is localized in the field frame.
    pub const LOCALIZED: u32 = 1 << 0;
    /// No landmark update recently: carried by odometry alone.
    pub const ODOMETRY_ONLY: u32 = 1 << 1;
    /// The particles were reset since the previous pose.
    pub const RESET: u32 = 1 << 2;
    /// Not yet localized (bootstrapping without an initial pose).
    pub const NOT_LOCALIZED: u32 = 1 << 3;
    /// The robot is down (fall seen or reported); heading is uncertain.
    pub const FALLEN: u32 = 1 << 4;
    /// A reset to several candidate poses is not decided yet: `pose` is the
    /// likeliest candidate (carried with the odometry), not a confirmed pose.
    pub const CANDIDATES: u32 = 1 << 5;

    /// Each bit's name, in the order a status reads.
    pub const NAMES: [(u32, &str); 6] = [
        (LOCALIZED, "localized"),
        (ODOMETRY_ONLY, "odometry-only"),
        (NOT_LOCALIZED, "not-localized"),
        (CANDIDATES, "candidates"),
        (FALLEN, "fallen"),
        (RESET, "reset"),
    ];

    /// The names of the bits set in `status` ([`NAMES`]).
    pub fn names(status: u32) -> impl Iterator<Item = &'static str> {
        NAMES
            .into_iter()
            .filter(move |(bit, _)| status & bit != 0)
            .map(|(_, name)| name)
    }
}

/// The fused pose for planners and controllers.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::FusedPoseV1")]
pub struct FusedPose {
    /// Header; `stamp_ns` is the odometry sample time the pose is at.
    pub header: Header,
    /// Pose in the field frame.
    pub pose: Pose2d,
    /// Covariance of `pose`, row-major 3x3 (m, m, rad).
    pub cov: [f64; 9],
    /// [`pose_status`] bits.
    pub status: u32,
    /// Resets since start.
    pub resets: u32,
}

/// A subsample of fusion's particle set, for viewers (`claploc view`,
/// recordings), published at `fusion.particles_hz`. No service reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::ParticlesV1")]
pub struct Particles {
    /// Header; `stamp_ns` is the odometry sample time the particles are at.
    pub header: Header,
    /// Particles in the filter.
    pub total: u32,
    /// Valid entries of `samples` (read them through [`Particles::samples`]):
    /// every particle when `total` fits, else every `total / count`-th.
    pub count: u32,
    /// Modes (candidates of a multi-pose reset) still alive.
    pub modes: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// The particles: field-frame pose and weight (the weights of all
    /// `total` particles sum to 1), the first `count` valid.
    pub samples: [Hypothesis; MAX_PARTICLE_SAMPLES],
}

impl Default for Particles {
    fn default() -> Self {
        Self {
            header: Header::default(),
            total: 0,
            count: 0,
            modes: 0,
            _pad: 0,
            samples: [Hypothesis::default(); MAX_PARTICLE_SAMPLES],
        }
    }
}

impl Particles {
    /// The valid samples; `count` clamped to the capacity.
    pub fn samples(&self) -> &[Hypothesis] {
        &self.samples[..(self.count as usize).min(MAX_PARTICLE_SAMPLES)]
    }
}

/// Kinds of [`ResetRequest::kind`].
pub mod reset_kind {
    /// Set the pose to one of `poses` (referee placement: one pose; penalty
    /// return: the two sideline poses beside the penalty mark).
    pub const SET_POSE: u32 = 1;
    /// Re-initialise with the own-half prior.
    pub const OWN_HALF: u32 = 2;
    /// Re-initialise globally (no prior at all).
    pub const GLOBAL: u32 = 3;
    /// The robot fell: widen the heading spread, ask the verifier now.
    pub const FALLEN: u32 = 4;

    /// The kind's name (`set_pose`, `own_half`, `global`, `fallen`), `None`
    /// for an unknown kind.
    pub fn name(kind: u32) -> Option<&'static str> {
        match kind {
            SET_POSE => Some("set_pose"),
            OWN_HALF => Some("own_half"),
            GLOBAL => Some("global"),
            FALLEN => Some("fallen"),
            _ => None,
        }
    }
}

/// Candidate poses one [`ResetRequest`] can carry.
pub const MAX_RESET_POSES: usize = 4;

/// A request from outside (behaviour, referee handler, GameController
/// listener, `claploc reset`) to reset the filter.
///
/// V2 (160 bytes; V1 was 88): `count` (in V1's padding) and up to
/// [`MAX_RESET_POSES`] candidate `poses` instead of one `pose`, so that a
/// penalty return can name both sidelines.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::ResetRequestV2")]
pub struct ResetRequest {
    /// Header; `stamp_ns` is the time the request applies to.
    pub header: Header,
    /// One of [`reset_kind`].
    pub kind: u32,
    /// Valid entries of `poses` for `SET_POSE` (1 to [`MAX_RESET_POSES`];
    /// read them through [`ResetRequest::poses`]); 0 for the other kinds.
    pub count: u32,
    /// Candidate poses for `SET_POSE`, field frame, the first `count` valid:
    /// the robot is at one of them.
    pub poses: [Pose2d; MAX_RESET_POSES],
    /// Standard deviation around each pose (m, m, rad); zeros for the
    /// configured default.
    pub spread: [f64; 3],
}

impl ResetRequest {
    /// A request of `kind` without poses (`OWN_HALF`, `GLOBAL`, `FALLEN`).
    pub fn of_kind(kind: u32) -> Self {
        Self {
            kind,
            ..Self::default()
        }
    }

    /// A `SET_POSE` request to one pose; `spread` zeros for the configured one.
    pub fn set_pose(pose: Pose2d, spread: [f64; 3]) -> Self {
        Self::candidates(&[pose], spread)
    }

    /// A `SET_POSE` request to the candidate poses (the first
    /// [`MAX_RESET_POSES`] of them).
    pub fn candidates(poses: &[Pose2d], spread: [f64; 3]) -> Self {
        let mut r = Self {
            kind: reset_kind::SET_POSE,
            spread,
            ..Self::default()
        };
        let n = poses.len().min(MAX_RESET_POSES);
        r.poses[..n].copy_from_slice(&poses[..n]);
        r.count = n as u32;
        r
    }

    /// The valid candidate poses; `count` clamped to the capacity.
    pub fn poses(&self) -> &[Pose2d] {
        &self.poses[..(self.count as usize).min(MAX_RESET_POSES)]
    }
}

/// Ground-truth pose (simulator only; the localizer never reads it).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::TruthPoseV1")]
pub struct TruthPose {
    /// Header; `stamp_ns` is the time the pose was true.
    pub header: Header,
    /// True pose in the field frame.
    pub pose: Pose2d,
}

/// Status bits of [`Calibration::status`].
pub mod calibration_status {
    /// The calibration is learned and applied (`calibration.enabled`).
    pub const ENABLED: u32 = 1 << 0;
    /// Frames teach nothing now (the pose is not confirmed, or settling
    /// after a reset, a fall or a loss).
    pub const FROZEN: u32 = 1 << 1;
    /// The data gave a range scale estimate (`estimate[0]` is valid).
    pub const SCALE_LEARNED: u32 = 1 << 2;
    /// The data gave a bearing offset estimate (`estimate[1]` is valid).
    pub const BEARING_LEARNED: u32 = 1 << 3;
    /// The data gave a latency estimate (`estimate[2]` is valid).
    pub const LATENCY_LEARNED: u32 = 1 << 4;
    /// The data gave a tilt estimate (`estimate[3]` is valid).
    pub const TILT_LEARNED: u32 = 1 << 5;

    /// Each bit's name, in the order a status reads.
    pub const NAMES: [(u32, &str); 6] = [
        (ENABLED, "enabled"),
        (FROZEN, "frozen"),
        (SCALE_LEARNED, "scale-learned"),
        (BEARING_LEARNED, "bearing-learned"),
        (LATENCY_LEARNED, "latency-learned"),
        (TILT_LEARNED, "tilt-learned"),
    ];
}

/// The camera's online calibration (clap-local, at most once per
/// `calibration.publish_every_s`). Arrays of four are, in order, the range
/// scale (detected over true range, 1 = exact), the bearing offset (rad,
/// detected minus true bearing), the frame latency (s, stamp minus
/// exposure) and the tilt left in the ground projection (1/m, the inverse
/// of the camera height a monocular detector assumes; 0 = none).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::CalibrationV2")]
pub struct Calibration {
    /// Header; `stamp_ns` is the stamp of the last frame seen.
    pub header: Header,
    /// The values applied to the frames (prior and data blended, bounded).
    pub applied: [f64; 4],
    /// Standard deviations of `applied`.
    pub applied_std: [f64; 4],
    /// The data's own estimates (valid where the status says learned, else 0).
    pub estimate: [f64; 4],
    /// Standard deviations of `estimate` (0 where not learned).
    pub estimate_std: [f64; 4],
    /// The factor on the vision model's sigma (1 = the model).
    pub sigma_factor: f64,
    /// Frames that taught the estimator since start.
    pub frames_used: u64,
    /// Batches of evidence behind each estimate (recent, decayed).
    pub batches: [u32; 4],
    /// [`calibration_status`] bits.
    pub status: u32,
    /// Padding, zero.
    pub _pad: u32,
}
