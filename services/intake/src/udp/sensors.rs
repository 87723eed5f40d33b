//! The IMU and kinematics forms (see the module doc of [`super`]): the
//! robot's samples over UDP, JSON (a scenario record, read by the scenario
//! reader's record parser) or binary, from the same allow-listed senders
//! as the frames. Both forms end in the same checks and the same mapping
//! onto the messages (`scenario::messages`).

use super::{DecodeError, bad, malformed, time_stamp};
use crate::Reason;
use scenario::messages::{imu_message, kinematics_message};
use scenario::{FootRecord, Record};
use serde_json::{Map, Value};
use shared_types::{ImuSample, LegKinematics, MAX_FEET};

/// Magic of the binary IMU form.
pub const IMU_MAGIC: [u8; 4] = *b"CLPI";
/// Version of the binary IMU form.
pub const IMU_VERSION: u8 = 1;
/// Length of the binary IMU form, bytes.
pub const IMU_LEN: usize = 64;
/// Magic of the binary kinematics form.
pub const KINEMATICS_MAGIC: [u8; 4] = *b"CLPK";
/// Version of the binary kinematics form.
pub const KINEMATICS_VERSION: u8 = 1;
/// Bytes before the first foot of the binary kinematics form.
pub const KINEMATICS_HEADER_LEN: usize = 16;
/// Bytes per foot of the binary kinematics form.
pub const KINEMATICS_FOOT_LEN: usize = 56;

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

fn vec3_at(b: &[u8], at: usize) -> [f64; 3] {
    [f64_at(b, at), f64_at(b, at + 8), f64_at(b, at + 16)]
}

fn put3(b: &mut Vec<u8>, v: &[f64; 3]) {
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

/// The one check and mapping of an IMU sample, whatever its form (the
/// UDP forms here, the ROS 2 bridge's `sensor_msgs/msg/Imu`): a time in
/// [0, 1e10] s, a finite rate and specific force.
pub fn imu_sample(t: f64, gyro: [f64; 3], accel: [f64; 3]) -> Result<ImuSample, DecodeError> {
    time_stamp(t, "t")?;
    if !gyro.iter().chain(&accel).all(|x| x.is_finite()) {
        return Err(DecodeError::new(
            Reason::NonFinite,
            "imu: non-finite gyro or accel",
        ));
    }
    Ok(imu_message(t, gyro, accel))
}

/// The one check and mapping of a kinematics sample, whatever its form
/// (the UDP forms here, the ROS 2 bridge's feet from TF): a time in
/// [0, 1e10] s, at most [`MAX_FEET`] feet, finite positions and variances,
/// no negative variance, distinct ids.
pub fn kinematics_sample(t: f64, feet: &[FootRecord]) -> Result<LegKinematics, DecodeError> {
    time_stamp(t, "t")?;
    if feet.len() > MAX_FEET {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("kinematics: {} feet, at most {MAX_FEET}", feet.len()),
        ));
    }
    for (i, f) in feet.iter().enumerate() {
        let cov = f.cov.unwrap_or([0.0; 3]);
        if !f.pos.iter().chain(&cov).all(|x| x.is_finite()) {
            return Err(DecodeError::new(
                Reason::NonFinite,
                format!("kinematics: feet[{i}]: non-finite pos or cov"),
            ));
        }
        if cov.iter().any(|&c| c < 0.0) {
            return Err(bad(format!(
                "kinematics: feet[{i}]: negative variance in cov"
            )));
        }
        if feet[..i].iter().any(|g| g.id == f.id) {
            return Err(bad(format!(
                "kinematics: feet[{i}]: duplicate foot id {}",
                f.id
            )));
        }
    }
    Ok(kinematics_message(t, feet))
}

/// Decodes the binary IMU form.
pub fn decode_imu_binary(bytes: &[u8]) -> Result<ImuSample, DecodeError> {
    if bytes.len() != IMU_LEN {
        return Err(malformed(format!(
            "binary IMU sample of {} bytes, expected {IMU_LEN}",
            bytes.len()
        )));
    }
    if bytes[..4] != IMU_MAGIC {
        return Err(malformed("bad magic"));
    }
    if bytes[4] != IMU_VERSION {
        return Err(malformed(format!(
            "binary IMU version {}, expected {IMU_VERSION}",
            bytes[4]
        )));
    }
    if bytes[5..8] != [0; 3] {
        return Err(malformed("binary IMU: reserved bytes 5-7 are not 0"));
    }
    imu_sample(f64_at(bytes, 8), vec3_at(bytes, 16), vec3_at(bytes, 40))
}

/// The binary IMU form of a sample at `t` s (for senders and tests).
pub fn encode_imu_binary(t: f64, gyro: &[f64; 3], accel: &[f64; 3]) -> Vec<u8> {
    let mut b = Vec::with_capacity(IMU_LEN);
    b.extend_from_slice(&IMU_MAGIC);
    b.extend_from_slice(&[IMU_VERSION, 0, 0, 0]);
    b.extend_from_slice(&t.to_le_bytes());
    put3(&mut b, gyro);
    put3(&mut b, accel);
    b
}

/// Decodes the binary kinematics form.
pub fn decode_kinematics_binary(bytes: &[u8]) -> Result<LegKinematics, DecodeError> {
    if bytes.len() < KINEMATICS_HEADER_LEN {
        return Err(malformed(format!(
            "binary kinematics of {} bytes, shorter than its {KINEMATICS_HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    if bytes[..4] != KINEMATICS_MAGIC {
        return Err(malformed("bad magic"));
    }
    if bytes[4] != KINEMATICS_VERSION {
        return Err(malformed(format!(
            "binary kinematics version {}, expected {KINEMATICS_VERSION}",
            bytes[4]
        )));
    }
    if bytes[5] != 0 {
        return Err(malformed("binary kinematics: reserved byte 5 is not 0"));
    }
    let n = u16::from_le_bytes([bytes[6], bytes[7]]) as usize;
    if n > MAX_FEET {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("kinematics: {n} feet, at most {MAX_FEET}"),
        ));
    }
    let want = KINEMATICS_HEADER_LEN + n * KINEMATICS_FOOT_LEN;
    if bytes.len() != want {
        return Err(malformed(format!(
            "{} bytes for kinematics of {n} feet, expected {want}",
            bytes.len()
        )));
    }
    let mut feet = [FootRecord {
        id: 0,
        contact: false,
        pos: [0.0; 3],
        cov: None,
    }; MAX_FEET];
    for (i, slot) in feet.iter_mut().enumerate().take(n) {
        let o = KINEMATICS_HEADER_LEN + i * KINEMATICS_FOOT_LEN;
        let (contact, has_cov) = (bytes[o + 1], bytes[o + 2]);
        if contact > 1 || has_cov > 1 {
            return Err(bad(format!(
                "kinematics: feet[{i}]: contact {contact} or has_cov {has_cov} is not 0 or 1"
            )));
        }
        if bytes[o + 3..o + 8] != [0; 5] {
            return Err(malformed(format!(
                "kinematics: feet[{i}]: reserved bytes are not 0"
            )));
        }
        *slot = FootRecord {
            id: bytes[o],
            contact: contact == 1,
            pos: vec3_at(bytes, o + 8),
            cov: (has_cov == 1).then(|| vec3_at(bytes, o + 32)),
        };
    }
    kinematics_sample(f64_at(bytes, 8), &feet[..n])
}

/// The binary kinematics form of `m` (its first [`MAX_FEET`] feet; `t`
/// from its stamp), for senders and tests.
pub fn encode_kinematics_binary(m: &LegKinematics) -> Vec<u8> {
    let feet = m.feet();
    let mut b = Vec::with_capacity(KINEMATICS_HEADER_LEN + KINEMATICS_FOOT_LEN * feet.len());
    b.extend_from_slice(&KINEMATICS_MAGIC);
    b.extend_from_slice(&[KINEMATICS_VERSION, 0]);
    b.extend_from_slice(&(feet.len() as u16).to_le_bytes());
    b.extend_from_slice(&shared_types::stamp::seconds(m.header.stamp_ns).to_le_bytes());
    for f in feet {
        b.extend_from_slice(&[f.id, f.contact, f.has_cov, 0, 0, 0, 0, 0]);
        put3(&mut b, &f.pos);
        put3(&mut b, &f.cov);
    }
    b
}

/// Decodes the JSON IMU form (an object whose `type` is `"imu"`): the
/// scenario's `imu` record.
pub fn decode_imu_json(o: &Map<String, Value>) -> Result<ImuSample, DecodeError> {
    match scenario::parse_imu(o).map_err(|m| bad(format!("imu: {m}")))? {
        Record::Imu { t, gyro, accel } => imu_sample(t, gyro, accel),
        other => Err(bad(format!("imu: not an imu record: {other:?}"))),
    }
}

/// Decodes the JSON kinematics form (an object whose `type` is
/// `"kinematics"`): the scenario's `kinematics` record.
pub fn decode_kinematics_json(o: &Map<String, Value>) -> Result<LegKinematics, DecodeError> {
    // more feet than a message holds: counted as for frames
    if let Some(Value::Array(a)) = o.get("feet")
        && a.len() > MAX_FEET
    {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("kinematics: {} feet, at most {MAX_FEET}", a.len()),
        ));
    }
    match scenario::parse_kinematics(o).map_err(|m| bad(format!("kinematics: {m}")))? {
        Record::Kinematics { t, feet } => kinematics_sample(t, &feet),
        other => Err(bad(format!(
            "kinematics: not a kinematics record: {other:?}"
        ))),
    }
}
