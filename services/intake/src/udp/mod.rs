//! The UDP adapter: one datagram per camera frame, JSON or a compact
//! binary form, from an allow-listed sender.
//!
//! [`DatagramDecoder::decode`] and [`admit`] are pure: the socket wrapper
//! [`UdpInput`] only moves bytes. A datagram that fails a check is rejected
//! whole with a [`Reason`] code and a one-line detail; the frames that pass
//! still go through the [`crate::FrameValidator`] (timestamps, range,
//! confidence threshold, the cap), like every other input.
//!
//! # JSON form
//!
//! The fields of a scenario `landmarks` record plus the camera timestamp:
//!
//! ```json
//! {"type":"landmarks","camera_t":12.345,"head_yaw":0.1,"head_pitch":0.35,
//!  "observations":[{"label":"L","x":2.1,"y":0.8,"confidence":0.9},
//!                  {"label":"G","p":[0.4,0.9,4.2],"confidence":0.7}]}
//! ```
//!
//! * `camera_t` (required): the frame's camera timestamp, s (>= 0); it
//!   becomes the frame's `stamp_ns`.
//! * `observations` (required): at most `MAX_LANDMARKS` detections; each
//!   with `label` (`"L"`, `"T"`, `"X"`, `"G"`; another name drops the
//!   detection, counted as `unknown_label`), optional `confidence` in
//!   [0, 1] (default 1), and either `x`, `y` (body ground plane, m) or `p`:
//!   `[x, y, z]`, the detector's 3-D point in the camera's optical frame
//!   (x right, y down, z forward, m; z > 0), projected with `[intake.camera]`
//!   and the frame's head angles.
//! * `type` (optional, `"landmarks"`), `t` (optional, the sender's time, s;
//!   informational), `head_yaw`, `head_pitch` (optional, rad, in [-pi, pi];
//!   default 0). Other keys are ignored.
//!
//! # Binary form (little endian)
//!
//! | offset      | size | field                                   |
//! |-------------|------|-----------------------------------------|
//! | 0           | 4    | magic `b"CLPD"`                         |
//! | 4           | 1    | version, 1                              |
//! | 5           | 1    | reserved, 0                             |
//! | 6           | 2    | count `n` (u16), at most `MAX_LANDMARKS`|
//! | 8           | 8    | `camera_t` (f64, s)                     |
//! | 16 + 21 i   | 1    | label code (u8: 0 L, 1 T, 2 X, 3 G)     |
//! | 17 + 21 i   | 4    | confidence (f32)                        |
//! | 21 + 21 i   | 8    | x (f64, m, body ground plane)           |
//! | 29 + 21 i   | 8    | y (f64, m)                              |
//!
//! The length must be exactly `16 + 21 n` bytes.
//!
//! # Resets
//!
//! The same socket takes a `ResetRequest` for the stack (published on
//! `claploc/reset`, as `claploc reset` does), from the same allow-listed
//! senders. JSON:
//!
//! ```json
//! {"type":"reset","kind":"set_pose","poses":[[-3.0,3.0,-1.5708],[-3.0,-3.0,1.5708]],
//!  "spread":[0.2,0.2,0.15]}
//! ```
//!
//! `kind` one of `set_pose` (with 1 to `MAX_RESET_POSES` `poses`, each
//! `[x, y, theta]`, field frame, and an optional `spread`, standard
//! deviations (m, m, rad), default zeros: the configured spread),
//! `own_half`, `global`, `fallen` (neither `poses` nor `spread`). Binary,
//! little endian:
//!
//! | offset      | size | field                                         |
//! |-------------|------|-----------------------------------------------|
//! | 0           | 4    | magic `b"CLPR"`                               |
//! | 4           | 1    | version, 1                                    |
//! | 5           | 1    | kind (u8: 1 set_pose, 2 own_half, 3 global, 4 fallen) |
//! | 6           | 2    | count `n` (u16): 1 to 4 for set_pose, else 0  |
//! | 8           | 24   | spread (3 f64)                                |
//! | 32 + 24 i   | 24   | pose i: x, y, theta (3 f64)                   |
//!
//! The length must be exactly `32 + 24 n` bytes. A reset that fails a
//! check (unknown kind, no pose, more than 4, a non-finite value, a
//! negative spread) is rejected whole and counted like a bad frame.
//!
//! # IMU and kinematics
//!
//! The same socket takes the robot's IMU samples and leg kinematics (a
//! walking controller without iceoryx2; published on `claploc/imu` and
//! `claploc/kinematics` for the InEKF), from the same allow-listed
//! senders. JSON: a scenario `imu` or `kinematics` record, read by the
//! scenario reader's own record parser. Binary, little endian (the layouts
//! of `tools/c/claploc.h`):
//!
//! | offset | size | IMU (`CLPI`, exactly 64 bytes) |
//! |--------|------|--------------------------------|
//! | 0      | 4    | magic `b"CLPI"`                |
//! | 4      | 1    | version, 1                     |
//! | 5      | 3    | reserved, 0                    |
//! | 8      | 8    | `t` (f64, s)                   |
//! | 16     | 24   | gyro (3 f64, rad/s, body frame)|
//! | 40     | 24   | accel (3 f64, m/s^2)           |
//!
//! | offset    | size | kinematics (`CLPK`, exactly `16 + 56 n` bytes) |
//! |-----------|------|------------------------------------------------|
//! | 0         | 4    | magic `b"CLPK"`                                |
//! | 4         | 1    | version, 1                                     |
//! | 5         | 1    | reserved, 0                                    |
//! | 6         | 2    | count `n` (u16), at most `MAX_FEET` (4)        |
//! | 8         | 8    | `t` (f64, s)                                   |
//! | 16 + 56 i | 1    | foot id (u8)                                   |
//! | 17 + 56 i | 1    | contact (u8, 0 or 1)                           |
//! | 18 + 56 i | 1    | has_cov (u8, 0 or 1)                           |
//! | 19 + 56 i | 5    | reserved, 0                                    |
//! | 24 + 56 i | 24   | pos (3 f64, m, body frame)                     |
//! | 48 + 56 i | 24   | cov (3 f64, m^2; read when has_cov is 1)       |
//!
//! A sample that fails a check (a non-finite value, a time outside
//! [0, 1e10] s, more than 4 feet, a flag other than 0 or 1, a duplicate
//! foot id, a negative variance) is rejected whole and counted like a bad
//! frame; order and gaps are the InEKF's to judge.

mod binary;
mod camera;
mod json;
mod reset;
mod sensors;
mod socket;
#[cfg(test)]
mod tests;

pub use binary::{decode_binary, encode_binary};
pub use camera::CameraProjection;
pub use json::DatagramDecoder;
pub use reset::{
    RESET_HEADER_LEN, RESET_MAGIC, RESET_POSE_LEN, RESET_VERSION, decode_reset_binary,
    decode_reset_json, encode_reset_binary,
};
pub use sensors::{
    IMU_LEN, IMU_MAGIC, IMU_VERSION, KINEMATICS_FOOT_LEN, KINEMATICS_HEADER_LEN, KINEMATICS_MAGIC,
    KINEMATICS_VERSION, decode_imu_binary, decode_imu_json, decode_kinematics_binary,
    decode_kinematics_json, encode_imu_binary, encode_kinematics_binary, imu_sample,
    kinematics_sample,
};
pub use socket::{Datagram, UdpError, UdpInput};

use crate::Reason;
use rt_config::Cidr;
use shared_types::LandmarkFrame;
use std::net::IpAddr;

/// Magic of the binary form.
pub const MAGIC: [u8; 4] = *b"CLPD";
/// Version of the binary form.
pub const VERSION: u8 = 1;
/// Bytes before the first landmark of the binary form.
pub const BINARY_HEADER_LEN: usize = 16;
/// Bytes per landmark of the binary form.
pub const BINARY_LANDMARK_LEN: usize = 21;
/// Largest accepted `camera_t`, s (u64 nanoseconds hold ~584 years).
pub const MAX_CAMERA_T: f64 = 1.0e10;

/// A rejected datagram: the [`Reason`] it is counted under and what was
/// wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError {
    /// The reason it is counted under.
    pub reason: Reason,
    /// One line: what is wrong and where.
    pub detail: String,
}

impl DecodeError {
    fn new(reason: Reason, detail: impl Into<String>) -> Self {
        Self {
            reason,
            detail: detail.into(),
        }
    }
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.reason, self.detail)
    }
}

/// A decoded datagram: the frame (header `stamp_ns` from `camera_t`, the
/// rest zero) and the detections dropped on the way, by [`Reason`] code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// The frame.
    pub frame: LandmarkFrame,
    /// Detections dropped (only `unknown_label` here), by code.
    pub dropped: [u32; Reason::COUNT],
}

/// What a datagram carries.
// The frame travels by value (no allocation per datagram).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// A camera frame.
    Frame(Decoded),
    /// A reset for the stack.
    Reset(shared_types::ResetRequest),
    /// An IMU sample (header `stamp_ns` from `t`, the rest zero).
    Imu(shared_types::ImuSample),
    /// Leg kinematics (header `stamp_ns` from `t`, the rest zero).
    Kinematics(shared_types::LegKinematics),
}

/// Checks a datagram's sender and size before it is decoded:
/// `Err(`[`Reason::UdpNotAllowed`]`)` for a sender outside `allow`,
/// `Err(`[`Reason::UdpOversize`]`)` for more than `max_len` bytes.
pub fn admit(allow: &[Cidr], src: IpAddr, len: usize, max_len: usize) -> Result<(), Reason> {
    if !allow.iter().any(|c| c.contains(src)) {
        return Err(Reason::UdpNotAllowed);
    }
    if len > max_len {
        return Err(Reason::UdpOversize);
    }
    Ok(())
}

fn malformed(detail: impl Into<String>) -> DecodeError {
    DecodeError::new(Reason::UdpMalformed, detail)
}

fn bad(detail: impl Into<String>) -> DecodeError {
    DecodeError::new(Reason::BadRecord, detail)
}

fn camera_t(t: f64) -> Result<u64, DecodeError> {
    time_stamp(t, "camera_t")
}

/// A datagram's time `key` (s) as a stamp, ns: finite, in
/// [0, [`MAX_CAMERA_T`]] (every form's time, frames and samples).
fn time_stamp(t: f64, key: &str) -> Result<u64, DecodeError> {
    if !t.is_finite() {
        return Err(DecodeError::new(
            Reason::NonFinite,
            format!("`{key}` not finite"),
        ));
    }
    if !(0.0..=MAX_CAMERA_T).contains(&t) {
        return Err(bad(format!(
            "`{key}` = {t} outside [0, {MAX_CAMERA_T:e}] s"
        )));
    }
    Ok(shared_types::stamp::stamp_ns(t))
}

fn confidence_ok(c: f64, at: &str) -> Result<(), DecodeError> {
    if !(0.0..=1.0).contains(&c) {
        return Err(DecodeError::new(
            Reason::ConfidenceOutOfRange,
            format!("{at}`confidence` = {c} outside [0, 1]"),
        ));
    }
    Ok(())
}
