//! The messages of the claploc pipeline.
//!
//! Every message is a fixed-size `#[repr(C)]` struct that iceoryx2 sends
//! zero-copy between processes (see `docs/design.md` in the README). Layout
//! rules, kept by compile-time assertions at the bottom of this file:
//!
//! * only integers and `f64`/`f32` fields, explicit padding fields, no `bool`
//!   (a foreign publisher could write any byte into it), no pointers;
//! * every message starts with a [`Header`];
//! * every message has an explicit, versioned iceoryx2 type name
//!   (`claploc::<Name>V<layout version>`). A layout change bumps the version
//!   in the type name, so an old and a new binary refuse to connect instead of
//!   misreading each other.
//!
//! Counted arrays (`count` + fixed capacity) are read only through accessors
//! that clamp `count` to the capacity: a buggy or hostile publisher cannot
//! make a reader index out of bounds.
//!
//! Frames: *field* frame (origin at the centre mark, +x towards the opponent
//! goal, +y left, z up), *body* frame (robot/IMU: x forward, y left, z up),
//! *odometry* frame (where the odometry source started; drifts against the
//! field frame). Units are SI; times are nanoseconds.
#![warn(missing_docs)]
#![no_std]

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

pub mod names;
pub mod queue;
pub mod reject;
pub mod stamp;

/// Capacity of [`LandmarkFrame::landmarks`].
pub const MAX_LANDMARKS: usize = 32;
/// Capacity of [`Hypotheses::poses`].
pub const MAX_HYPOTHESES: usize = 4096;
/// Capacity of [`LegKinematics::feet`].
pub const MAX_FEET: usize = 4;
/// Number of rejection reasons counted in [`Health::rejected`].
pub const MAX_REJECT_REASONS: usize = 16;
/// Length of [`Health::service`] (a NUL-padded ASCII name).
pub const SERVICE_NAME_LEN: usize = 24;

/// Common header of every message.
///
/// Two clocks appear here. `stamp_ns` is *measurement time*: the sensor's (or
/// scenario's) time at which the content was true. `origin_ns` and
/// `publish_ns` are readings of the host's `CLOCK_MONOTONIC`, shared by all
/// processes of a machine, so the latency probe can measure each hop
/// (`publish_ns` of a message minus `publish_ns` of its input) and the whole
/// chain (`publish_ns` minus `origin_ns`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("claploc::HeaderV1")]
pub struct Header {
    /// Per-publisher sequence number, +1 per message; a gap is a drop.
    pub seq: u64,
    /// Measurement time, ns, in the sensor's time base.
    pub stamp_ns: u64,
    /// `CLOCK_MONOTONIC` ns at which the sensor sample that started this
    /// chain was published (equal to `publish_ns` for a sensor message).
    pub origin_ns: u64,
    /// `CLOCK_MONOTONIC` ns at which this message was published.
    pub publish_ns: u64,
}

/// A message that starts with a [`Header`]: every message of this crate
/// (the runtime's ports stamp it, traces restamp it).
pub trait Stamped {
    /// The header.
    fn header(&self) -> &Header;
    /// The header, writable.
    fn header_mut(&mut self) -> &mut Header;
}

/// Implements [`Stamped`] for structs with a `header: Header` field.
#[macro_export]
macro_rules! impl_stamped {
    ($($t:ty),* $(,)?) => {
        $(impl $crate::Stamped for $t {
            fn header(&self) -> &$crate::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::Header {
                &mut self.header
            }
        })*
    };
}

impl_stamped!(
    ImuSample,
    LegKinematics,
    LandmarkFrame,
    Odometry,
    Hypotheses,
    LocalEstimate,
    GlobalEstimate,
    FusedPose,
    ResetRequest,
    Health,
    TruthPose,
);

/// A planar pose, field or odometry frame (the containing message says which).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::Pose2dV1")]
pub struct Pose2d {
    /// Position x, m.
    pub x: f64,
    /// Position y, m.
    pub y: f64,
    /// Heading, rad, counter-clockwise from +x, wrapped to (-pi, pi].
    pub theta: f64,
}

/// One IMU sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::ImuSampleV1")]
pub struct ImuSample {
    /// Header; `stamp_ns` is the sample time.
    pub header: Header,
    /// Angular rate in the body frame, rad/s.
    pub gyro: [f64; 3],
    /// Specific force in the body frame, m/s^2 (about (0, 0, 9.81) at rest, level).
    pub accel: [f64; 3],
}

/// One foot of [`LegKinematics`].
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::FootV1")]
pub struct Foot {
    /// Stable small integer per foot (0 = left, 1 = right by convention).
    pub id: u8,
    /// 1 when the foot's contact sensor reports contact, 0 otherwise; any
    /// other value is invalid input.
    pub contact: u8,
    /// 1 when `cov` holds a variance, 0 to use the configured default.
    pub has_cov: u8,
    /// Padding, zero.
    pub _pad: [u8; 5],
    /// Foot contact point in the body frame, m, from forward kinematics.
    pub pos: [f64; 3],
    /// Variance of `pos` per body axis, m^2 (valid when `has_cov == 1`).
    pub cov: [f64; 3],
}

/// Leg kinematics with foot contact.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::LegKinematicsV1")]
pub struct LegKinematics {
    /// Header; `stamp_ns` is the kinematics sample time.
    pub header: Header,
    /// Number of valid entries in `feet` (read it through [`LegKinematics::feet`]).
    pub count: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// Feet, the first `count` valid.
    pub feet: [Foot; MAX_FEET],
}

impl LegKinematics {
    /// The valid feet; `count` clamped to the capacity.
    pub fn feet(&self) -> &[Foot] {
        &self.feet[..(self.count as usize).min(MAX_FEET)]
    }
}

/// Landmark class, the value of [`Landmark::label`].
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Label {
    /// Corner (L-junction of two lines).
    L = 0,
    /// T-junction.
    T = 1,
    /// Cross: penalty marks, centre mark, centre-circle / halfway-line crossings.
    X = 2,
    /// Goal post.
    G = 3,
}

impl Label {
    /// All labels, in code order.
    pub const ALL: [Label; 4] = [Label::L, Label::T, Label::X, Label::G];
    /// Number of labels.
    pub const COUNT: usize = 4;

    /// The label of a wire code, `None` for an unknown code.
    pub fn from_code(code: u8) -> Option<Label> {
        match code {
            0 => Some(Label::L),
            1 => Some(Label::T),
            2 => Some(Label::X),
            3 => Some(Label::G),
            _ => None,
        }
    }

    /// The label of its one-letter name (`"L"`, `"T"`, `"X"`, `"G"`).
    pub fn from_name(name: &str) -> Option<Label> {
        match name {
            "L" => Some(Label::L),
            "T" => Some(Label::T),
            "X" => Some(Label::X),
            "G" => Some(Label::G),
            _ => None,
        }
    }

    /// The one-letter name.
    pub fn name(self) -> &'static str {
        match self {
            Label::L => "L",
            Label::T => "T",
            Label::X => "X",
            Label::G => "G",
        }
    }
}

/// One landmark observation.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::LandmarkV1")]
pub struct Landmark {
    /// [`Label`] code.
    pub label: u8,
    /// Padding, zero.
    pub _pad: [u8; 3],
    /// Detector confidence in [0, 1] (1 when the detector gives none).
    pub confidence: f32,
    /// Ground-plane position in the body frame, x forward, m.
    pub x: f64,
    /// Ground-plane position in the body frame, y left, m.
    pub y: f64,
}

/// One camera frame of landmark detections.
///
/// V2 (808 bytes): room for 32 landmarks ([`MAX_LANDMARKS`], V1 had 16 and
/// 424 bytes); a V1 publisher and a V2 subscriber refuse to connect. Foreign
/// publishers (`tools/python`) mirror the V2 layout and name.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::LandmarkFrameV2")]
pub struct LandmarkFrame {
    /// Header; `stamp_ns` is the camera exposure time.
    pub header: Header,
    /// Number of valid entries (read them through [`LandmarkFrame::landmarks`]).
    pub count: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// Observations, the first `count` valid, closest first after intake.
    pub landmarks: [Landmark; MAX_LANDMARKS],
}

impl Default for LandmarkFrame {
    fn default() -> Self {
        Self {
            header: Header::default(),
            count: 0,
            _pad: 0,
            landmarks: [Landmark::default(); MAX_LANDMARKS],
        }
    }
}

impl LandmarkFrame {
    /// The valid observations; `count` clamped to the capacity.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks[..(self.count as usize).min(MAX_LANDMARKS)]
    }

    /// Appends an observation; `false` (and nothing written) when full.
    pub fn push(&mut self, landmark: Landmark) -> bool {
        let n = (self.count as usize).min(MAX_LANDMARKS);
        if n == MAX_LANDMARKS {
            return false;
        }
        self.landmarks[n] = landmark;
        self.count = n as u32 + 1;
        true
    }
}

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
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::LocalEstimateV1")]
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
    /// Padding, zero.
    pub _pad: [u8; 7],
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

/// Kinds of [`ResetRequest::kind`].
pub mod reset_kind {
    /// Set the pose to `pose` (referee placement, penalty return).
    pub const SET_POSE: u32 = 1;
    /// Re-initialise with the own-half prior.
    pub const OWN_HALF: u32 = 2;
    /// Re-initialise globally (no prior at all).
    pub const GLOBAL: u32 = 3;
    /// The robot fell: widen the heading spread, ask the verifier now.
    pub const FALLEN: u32 = 4;
}

/// A request from outside (behaviour, referee handler) to reset the filter.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("claploc::ResetRequestV1")]
pub struct ResetRequest {
    /// Header; `stamp_ns` is the time the request applies to.
    pub header: Header,
    /// One of [`reset_kind`].
    pub kind: u32,
    /// Padding, zero.
    pub _pad: u32,
    /// Pose for `SET_POSE`, field frame.
    pub pose: Pose2d,
    /// Standard deviation around `pose` (m, m, rad); zeros for the configured default.
    pub spread: [f64; 3],
}

/// Health of one service, published at 1 Hz.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::HealthV1")]
pub struct Health {
    /// Header; `stamp_ns` is the monotonic time of the report.
    pub header: Header,
    /// Service name, ASCII, NUL padded.
    pub service: [u8; SERVICE_NAME_LEN],
    /// Cycles (steps) since start.
    pub cycles: u64,
    /// Cycles that overran the service's period.
    pub deadline_misses: u64,
    /// Longest cycle since start, ns.
    pub worst_cycle_ns: u64,
    /// Longest cycle in the last report interval, ns.
    pub recent_worst_cycle_ns: u64,
    /// The service's nominal period, ns (0: event driven without a period).
    pub period_ns: u64,
    /// Inputs lost, detected by gaps in their sequence numbers.
    pub drops: u64,
    /// Inputs rejected, by reason; the service documents its reason codes.
    pub rejected: [u64; MAX_REJECT_REASONS],
    /// Resident set size of the process, bytes.
    pub rss_bytes: u64,
}

impl Default for Health {
    fn default() -> Self {
        Self {
            header: Header::default(),
            service: [0; SERVICE_NAME_LEN],
            cycles: 0,
            deadline_misses: 0,
            worst_cycle_ns: 0,
            recent_worst_cycle_ns: 0,
            period_ns: 0,
            drops: 0,
            rejected: [0; MAX_REJECT_REASONS],
            rss_bytes: 0,
        }
    }
}

impl Health {
    /// Sets the service name (truncated to the capacity).
    pub fn set_service(&mut self, name: &str) {
        self.service = [0; SERVICE_NAME_LEN];
        for (dst, src) in self.service.iter_mut().zip(name.bytes()) {
            *dst = src;
        }
    }

    /// The service name up to the first NUL, or `"?"` when not ASCII.
    pub fn service_name(&self) -> &str {
        let end = self
            .service
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(SERVICE_NAME_LEN);
        core::str::from_utf8(&self.service[..end]).unwrap_or("?")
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

/// Layout of one message, for trace files and foreign-language mirrors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// iceoryx2 type name (with layout version).
    pub type_name: &'static str,
    /// Size, bytes.
    pub size: usize,
    /// Alignment, bytes.
    pub align: usize,
}

/// The layout of a message type.
pub fn layout_of<T: ZeroCopySend>() -> Layout {
    Layout {
        // SAFETY: `type_name` is `unsafe` only because a wrong implementation
        // could break iceoryx2's type check; ours come from the derive.
        type_name: unsafe { <T as ZeroCopySend>::type_name() },
        size: core::mem::size_of::<T>(),
        align: core::mem::align_of::<T>(),
    }
}

macro_rules! assert_layout {
    ($t:ty, $size:expr, $align:expr) => {
        const _: () = assert!(core::mem::size_of::<$t>() == $size);
        const _: () = assert!(core::mem::align_of::<$t>() == $align);
    };
}

assert_layout!(Header, 32, 8);
assert_layout!(Pose2d, 24, 8);
assert_layout!(ImuSample, 80, 8);
assert_layout!(Foot, 56, 8);
assert_layout!(LegKinematics, 32 + 8 + 56 * MAX_FEET, 8);
assert_layout!(Landmark, 24, 8);
assert_layout!(LandmarkFrame, 32 + 8 + 24 * MAX_LANDMARKS, 8);
assert_layout!(Odometry, 32 + 32 + 24 + 24 + 24 + 72 + 8, 8);
assert_layout!(Hypothesis, 32, 8);
assert_layout!(Hypotheses, 32 + 8 + 24 + 8 + 32 * MAX_HYPOTHESES, 8);
assert_layout!(LocalEstimate, 32 + 8 + 24 + 72 + 24 + 8 + 8, 8);
assert_layout!(GlobalEstimate, 32 + 48 + 8 + 8 + 8, 8);
assert_layout!(FusedPose, 32 + 24 + 72 + 8, 8);
assert_layout!(ResetRequest, 32 + 8 + 24 + 24, 8);
assert_layout!(TruthPose, 56, 8);
assert_layout!(
    Health,
    32 + SERVICE_NAME_LEN + 6 * 8 + 8 * MAX_REJECT_REASONS + 8,
    8
);

// The same sizes as literals, one per message. A failing line here means the
// layout changed: change the size => bump the version in the type name
// (`claploc::<Name>V<n>`, the rule at the top of this file and in
// docs/design.md: message layouts are public), note what changed in the
// type's doc, and update the mirrors (tools/python) and this number.
const _: () = assert!(core::mem::size_of::<Header>() == 32);
const _: () = assert!(core::mem::size_of::<Pose2d>() == 24);
const _: () = assert!(core::mem::size_of::<ImuSample>() == 80);
const _: () = assert!(core::mem::size_of::<Foot>() == 56);
const _: () = assert!(core::mem::size_of::<LegKinematics>() == 264);
const _: () = assert!(core::mem::size_of::<Landmark>() == 24);
const _: () = assert!(core::mem::size_of::<LandmarkFrame>() == 808);
const _: () = assert!(core::mem::size_of::<Odometry>() == 216);
const _: () = assert!(core::mem::size_of::<Hypothesis>() == 32);
const _: () = assert!(core::mem::size_of::<Hypotheses>() == 131_144);
const _: () = assert!(core::mem::size_of::<LocalEstimate>() == 176);
const _: () = assert!(core::mem::size_of::<GlobalEstimate>() == 104);
const _: () = assert!(core::mem::size_of::<FusedPose>() == 136);
const _: () = assert!(core::mem::size_of::<ResetRequest>() == 88);
const _: () = assert!(core::mem::size_of::<TruthPose>() == 56);
const _: () = assert!(core::mem::size_of::<Health>() == 240);
// Layout changes that keep the size (a field in former padding) break
// these offsets instead; the same rule applies.
const _: () = assert!(core::mem::offset_of!(GlobalEstimate, prior_support) == 100);
const _: () = assert!(core::mem::offset_of!(GlobalEstimate, valid) == 96);

// Field offsets a foreign mirror (tools/python) depends on.
const _: () = assert!(core::mem::offset_of!(LandmarkFrame, count) == 32);
const _: () = assert!(core::mem::offset_of!(LandmarkFrame, landmarks) == 40);
const _: () = assert!(core::mem::offset_of!(Landmark, confidence) == 4);
const _: () = assert!(core::mem::offset_of!(Landmark, x) == 8);
const _: () = assert!(core::mem::offset_of!(Landmark, y) == 16);
const _: () = assert!(core::mem::offset_of!(Foot, pos) == 8);
const _: () = assert!(core::mem::offset_of!(Hypotheses, poses) == 72);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counted_arrays_clamp_hostile_counts() {
        let mut f = LandmarkFrame {
            count: u32::MAX,
            ..LandmarkFrame::default()
        };
        assert_eq!(f.landmarks().len(), MAX_LANDMARKS);
        f.count = 3;
        assert_eq!(f.landmarks().len(), 3);
        let k = LegKinematics {
            count: 1000,
            ..LegKinematics::default()
        };
        assert_eq!(k.feet().len(), MAX_FEET);
        let mut h = Hypotheses::empty();
        h.count = u32::MAX;
        assert_eq!(h.poses().len(), MAX_HYPOTHESES);
    }

    #[test]
    fn push_stops_at_capacity() {
        let mut f = LandmarkFrame::default();
        for _ in 0..MAX_LANDMARKS {
            assert!(f.push(Landmark::default()));
        }
        assert!(!f.push(Landmark::default()));
        assert_eq!(f.count as usize, MAX_LANDMARKS);
    }

    #[test]
    fn type_names_are_versioned_and_distinct() {
        let names = [
            layout_of::<ImuSample>().type_name,
            layout_of::<LegKinematics>().type_name,
            layout_of::<LandmarkFrame>().type_name,
            layout_of::<Odometry>().type_name,
            layout_of::<Hypotheses>().type_name,
            layout_of::<LocalEstimate>().type_name,
            layout_of::<GlobalEstimate>().type_name,
            layout_of::<FusedPose>().type_name,
            layout_of::<ResetRequest>().type_name,
            layout_of::<Health>().type_name,
        ];
        for (i, a) in names.iter().enumerate() {
            assert!(a.starts_with("claploc::"), "{a}");
            assert!(a.contains('V'), "{a}");
            for b in &names[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    /// Every message's type name and size, pinned: a layout change that
    /// keeps the old name (or a new name without a layout change) fails here.
    #[test]
    fn layouts_are_pinned_with_their_versions() {
        let pinned = [
            (layout_of::<ImuSample>(), "claploc::ImuSampleV1", 80),
            (
                layout_of::<LegKinematics>(),
                "claploc::LegKinematicsV1",
                264,
            ),
            (
                layout_of::<LandmarkFrame>(),
                "claploc::LandmarkFrameV2",
                808,
            ),
            (layout_of::<Odometry>(), "claploc::OdometryV1", 216),
            (layout_of::<Hypotheses>(), "claploc::HypothesesV1", 131_144),
            (
                layout_of::<LocalEstimate>(),
                "claploc::LocalEstimateV1",
                176,
            ),
            (
                layout_of::<GlobalEstimate>(),
                "claploc::GlobalEstimateV2",
                104,
            ),
            (layout_of::<FusedPose>(), "claploc::FusedPoseV1", 136),
            (layout_of::<ResetRequest>(), "claploc::ResetRequestV1", 88),
            (layout_of::<Health>(), "claploc::HealthV1", 240),
            (layout_of::<TruthPose>(), "claploc::TruthPoseV1", 56),
        ];
        for (layout, name, size) in pinned {
            assert_eq!(
                (layout.type_name, layout.size, layout.align),
                (name, size, 8)
            );
        }
    }

    /// The Python mirror names the type, size and capacity the Rust side has.
    #[test]
    fn the_python_mirror_matches() {
        extern crate std;
        use std::format;
        let py = include_str!("../../tools/python/claploc_messages.py");
        let l = layout_of::<LandmarkFrame>();
        for needle in [
            format!("return \"{}\"", l.type_name),
            format!("ctypes.sizeof(LandmarkFrame) == {}", l.size),
            format!("MAX_LANDMARKS = {MAX_LANDMARKS}\n"),
        ] {
            assert!(
                py.contains(&needle),
                "tools/python/claploc_messages.py: no {needle}"
            );
        }
    }

    #[test]
    fn labels_round_trip() {
        for l in Label::ALL {
            assert_eq!(Label::from_code(l as u8), Some(l));
            assert_eq!(Label::from_name(l.name()), Some(l));
        }
        assert_eq!(Label::from_code(4), None);
        assert_eq!(Label::from_name("Y"), None);
    }

    #[test]
    fn health_name_round_trips() {
        let mut h = Health::default();
        h.set_service("clap-local");
        assert_eq!(h.service_name(), "clap-local");
    }
}
