//! The reset forms (see the module doc of [`super`]): a `ResetRequest`
//! over UDP, JSON or binary, from the same allow-listed senders as the
//! frames.

use super::{DecodeError, bad, malformed};
use crate::Reason;
use serde_json::{Map, Value};
use shared_types::{MAX_RESET_POSES, Pose2d, ResetRequest, reset_kind};

/// Magic of the binary reset form.
pub const RESET_MAGIC: [u8; 4] = *b"CLPR";
/// Version of the binary reset form.
pub const RESET_VERSION: u8 = 1;
/// Bytes before the first pose of the binary reset form.
pub const RESET_HEADER_LEN: usize = 32;
/// Bytes per pose of the binary reset form.
pub const RESET_POSE_LEN: usize = 24;

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

/// Checks a decoded request: a known kind, 1 to `MAX_RESET_POSES` finite
/// poses for `SET_POSE` (none for the others), a finite, non-negative
/// spread (only with `SET_POSE`).
fn checked(r: ResetRequest) -> Result<ResetRequest, DecodeError> {
    if reset_kind::name(r.kind).is_none() {
        return Err(bad(format!("reset: unknown kind {}", r.kind)));
    }
    let n = r.count as usize;
    if r.kind == reset_kind::SET_POSE {
        if n == 0 {
            return Err(bad("reset: set_pose without a pose"));
        }
        if n > MAX_RESET_POSES {
            return Err(DecodeError::new(
                Reason::CountOverCapacity,
                format!("reset: {n} poses, at most {MAX_RESET_POSES}"),
            ));
        }
    } else if n != 0 || r.spread != [0.0; 3] {
        return Err(bad(format!(
            "reset: {} takes no poses and no spread",
            reset_kind::name(r.kind).unwrap_or("?")
        )));
    }
    for (i, p) in r.poses().iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()) {
            return Err(DecodeError::new(
                Reason::NonFinite,
                format!("reset: poses[{i}] not finite"),
            ));
        }
    }
    if !r.spread.iter().all(|s| s.is_finite()) {
        return Err(DecodeError::new(
            Reason::NonFinite,
            "reset: spread not finite",
        ));
    }
    if r.spread.iter().any(|s| *s < 0.0) {
        return Err(bad("reset: spread negative"));
    }
    Ok(r)
}

/// Decodes the binary reset form.
pub fn decode_reset_binary(bytes: &[u8]) -> Result<ResetRequest, DecodeError> {
    if bytes.len() < RESET_HEADER_LEN {
        return Err(malformed(format!(
            "binary reset of {} bytes, shorter than its {RESET_HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    if bytes[..4] != RESET_MAGIC {
        return Err(malformed("bad magic"));
    }
    if bytes[4] != RESET_VERSION {
        return Err(malformed(format!(
            "binary reset version {}, expected {RESET_VERSION}",
            bytes[4]
        )));
    }
    let n = u16::from_le_bytes([bytes[6], bytes[7]]) as usize;
    if n > MAX_RESET_POSES {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("reset: {n} poses, at most {MAX_RESET_POSES}"),
        ));
    }
    let want = RESET_HEADER_LEN + n * RESET_POSE_LEN;
    if bytes.len() != want {
        return Err(malformed(format!(
            "{} bytes for a reset of {n} poses, expected {want}",
            bytes.len()
        )));
    }
    let mut r = ResetRequest {
        kind: bytes[5] as u32,
        count: n as u32,
        ..ResetRequest::default()
    };
    for k in 0..3 {
        r.spread[k] = f64_at(bytes, 8 + 8 * k);
    }
    for i in 0..n {
        let o = RESET_HEADER_LEN + i * RESET_POSE_LEN;
        r.poses[i] = Pose2d {
            x: f64_at(bytes, o),
            y: f64_at(bytes, o + 8),
            theta: f64_at(bytes, o + 16),
        };
    }
    checked(r)
}

/// The binary reset form of `r` (for senders and tests).
pub fn encode_reset_binary(r: &ResetRequest) -> Vec<u8> {
    let mut b = Vec::with_capacity(RESET_HEADER_LEN + RESET_POSE_LEN * r.poses().len());
    b.extend_from_slice(&RESET_MAGIC);
    b.push(RESET_VERSION);
    b.push(r.kind as u8);
    b.extend_from_slice(&(r.poses().len() as u16).to_le_bytes());
    for s in r.spread {
        b.extend_from_slice(&s.to_le_bytes());
    }
    for p in r.poses() {
        for v in [p.x, p.y, p.theta] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

/// Decodes the JSON reset form (an object whose `type` is `"reset"`): the
/// fields of the scenario's `reset` record, read by the scenario reader's
/// own parser; more poses than a request holds count as
/// `count_over_capacity`, as for frames.
pub fn decode_reset_json(o: &Map<String, Value>) -> Result<ResetRequest, DecodeError> {
    if let Some(Value::Array(a)) = o.get("poses")
        && a.len() > MAX_RESET_POSES
    {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("reset: {} poses, at most {MAX_RESET_POSES}", a.len()),
        ));
    }
    let r = scenario::parse_reset_request(o).map_err(|m| bad(format!("reset: {m}")))?;
    checked(r)
}
