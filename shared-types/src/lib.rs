//! The messages of the claploc pipeline.
//!
//! Every message is a fixed-size `#[repr(C)]` struct that iceoryx2 sends
//! zero-copy between processes (see `docs/architecture.md`). Layout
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

mod estimates;
mod health;
mod layout;
pub mod names;
pub mod queue;
pub mod reject;
mod sensors;
pub mod stamp;

pub use estimates::*;
pub use health::*;
pub use layout::*;
pub use sensors::*;

/// Capacity of [`LandmarkFrame::landmarks`].
pub const MAX_LANDMARKS: usize = 32;
/// Capacity of [`Hypotheses::poses`].
pub const MAX_HYPOTHESES: usize = 4096;
/// Capacity of [`LegKinematics::feet`].
pub const MAX_FEET: usize = 4;
/// Number of rejection reasons counted in [`Health::rejected`].
pub const MAX_REJECT_REASONS: usize = 16;
/// Capacity of [`Particles::samples`].
pub const MAX_PARTICLE_SAMPLES: usize = 128;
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
    Particles,
    ResetRequest,
    Health,
    Progress,
    TruthPose,
    Calibration,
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
const _: () = assert!(core::mem::size_of::<ResetRequest>() == 160);
const _: () = assert!(core::mem::size_of::<TruthPose>() == 56);
const _: () = assert!(core::mem::size_of::<Health>() == 248);
const _: () = assert!(core::mem::size_of::<Particles>() == 4144);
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
const _: () = assert!(core::mem::offset_of!(ResetRequest, count) == 36);
const _: () = assert!(core::mem::offset_of!(ResetRequest, poses) == 40);
const _: () = assert!(core::mem::offset_of!(ResetRequest, spread) == 136);
const _: () = assert!(core::mem::offset_of!(Particles, samples) == 48);
const _: () = assert!(core::mem::offset_of!(Health, cpu_ns) == 240);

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
        let p = Particles {
            count: u32::MAX,
            ..Particles::default()
        };
        assert_eq!(p.samples().len(), MAX_PARTICLE_SAMPLES);
        let mut r = ResetRequest::candidates(&[Pose2d::default(); 6], [0.0; 3]);
        assert_eq!(r.count as usize, MAX_RESET_POSES);
        r.count = u32::MAX;
        assert_eq!(r.poses().len(), MAX_RESET_POSES);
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
            layout_of::<Particles>().type_name,
            layout_of::<ResetRequest>().type_name,
            layout_of::<Health>().type_name,
            layout_of::<Progress>().type_name,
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
                "claploc::LocalEstimateV2",
                176,
            ),
            (
                layout_of::<GlobalEstimate>(),
                "claploc::GlobalEstimateV2",
                104,
            ),
            (layout_of::<FusedPose>(), "claploc::FusedPoseV1", 136),
            (layout_of::<ResetRequest>(), "claploc::ResetRequestV2", 160),
            (layout_of::<Particles>(), "claploc::ParticlesV1", 4144),
            (layout_of::<Health>(), "claploc::HealthV2", 248),
            (layout_of::<TruthPose>(), "claploc::TruthPoseV1", 56),
            (layout_of::<Progress>(), "claploc::ProgressV1", 320),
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
        let r = layout_of::<ResetRequest>();
        for needle in [
            format!("return \"{}\"", l.type_name),
            format!("ctypes.sizeof(LandmarkFrame) == {}", l.size),
            format!("MAX_LANDMARKS = {MAX_LANDMARKS}\n"),
            format!("return \"{}\"", r.type_name),
            format!("ctypes.sizeof(ResetRequest) == {}", r.size),
            format!("MAX_RESET_POSES = {MAX_RESET_POSES}\n"),
            format!(
                "ResetRequest.count.offset == {}",
                core::mem::offset_of!(ResetRequest, count)
            ),
            format!(
                "ResetRequest.poses.offset == {}",
                core::mem::offset_of!(ResetRequest, poses)
            ),
            format!(
                "ResetRequest.spread.offset == {}",
                core::mem::offset_of!(ResetRequest, spread)
            ),
            format!("return \"{}\"", layout_of::<FusedPose>().type_name),
            format!(
                "ctypes.sizeof(FusedPose) == {}",
                layout_of::<FusedPose>().size
            ),
            format!(
                "FusedPose.status.offset == {}",
                core::mem::offset_of!(FusedPose, status)
            ),
            format!(
                "CANDIDATES = 1 << {}\n",
                pose_status::CANDIDATES.trailing_zeros()
            ),
            format!("SET_POSE = {}\n", reset_kind::SET_POSE),
            format!("OWN_HALF = {}\n", reset_kind::OWN_HALF),
            format!("GLOBAL = {}\n", reset_kind::GLOBAL),
            format!("FALLEN = {}\n", reset_kind::FALLEN),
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
