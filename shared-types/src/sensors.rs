//! Sensor messages: IMU, leg kinematics, landmark detections.

use crate::{Header, MAX_FEET, MAX_LANDMARKS};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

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

impl Foot {
    /// A foot with its contact flag and, when given, the variance of its
    /// position (`None`: the configured default).
    pub fn new(id: u8, contact: bool, pos: [f64; 3], cov: Option<[f64; 3]>) -> Foot {
        Foot {
            id,
            contact: u8::from(contact),
            has_cov: u8::from(cov.is_some()),
            _pad: [0; 5],
            pos,
            cov: cov.unwrap_or([0.0; 3]),
        }
    }
}

impl LegKinematics {
    /// Kinematics at `stamp_ns` (the header's other fields 0) with `feet`;
    /// feet beyond [`MAX_FEET`] are dropped.
    pub fn new(stamp_ns: u64, feet: impl IntoIterator<Item = Foot>) -> LegKinematics {
        let mut m = LegKinematics::default();
        m.header.stamp_ns = stamp_ns;
        for (slot, f) in m.feet.iter_mut().zip(feet) {
            *slot = f;
            m.count += 1;
        }
        m
    }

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
