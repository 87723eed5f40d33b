//! The binary form (see the module doc of [`super`]).

use super::{BINARY_HEADER_LEN, BINARY_LANDMARK_LEN, MAGIC, VERSION};
use super::{DecodeError, Decoded, camera_t, confidence_ok, malformed};
use crate::Reason;
use shared_types::{Label, Landmark, LandmarkFrame, MAX_LANDMARKS};

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

/// Decodes the binary form (see the module docs).
pub fn decode_binary(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    if bytes.len() < BINARY_HEADER_LEN {
        return Err(malformed(format!(
            "binary datagram of {} bytes, shorter than its {BINARY_HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    if bytes[..4] != MAGIC {
        return Err(malformed("bad magic"));
    }
    if bytes[4] != VERSION {
        return Err(malformed(format!(
            "binary version {}, expected {VERSION}",
            bytes[4]
        )));
    }
    if bytes[5] != 0 {
        return Err(malformed(format!(
            "reserved byte is {}, expected 0",
            bytes[5]
        )));
    }
    let n = u16::from_le_bytes([bytes[6], bytes[7]]) as usize;
    if n > MAX_LANDMARKS {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("count {n}, at most {MAX_LANDMARKS}"),
        ));
    }
    let want = BINARY_HEADER_LEN + n * BINARY_LANDMARK_LEN;
    if bytes.len() != want {
        return Err(malformed(format!(
            "{} bytes for count {n}, expected {want}",
            bytes.len()
        )));
    }
    let mut out = Decoded {
        frame: LandmarkFrame::default(),
        dropped: [0; Reason::COUNT],
    };
    out.frame.header.stamp_ns = camera_t(f64_at(bytes, 8))?;
    for i in 0..n {
        let o = BINARY_HEADER_LEN + i * BINARY_LANDMARK_LEN;
        let label = bytes[o];
        let confidence =
            f32::from_le_bytes([bytes[o + 1], bytes[o + 2], bytes[o + 3], bytes[o + 4]]);
        let (x, y) = (f64_at(bytes, o + 5), f64_at(bytes, o + 13));
        if !(confidence.is_finite() && x.is_finite() && y.is_finite()) {
            return Err(DecodeError::new(
                Reason::NonFinite,
                format!("landmark {i}: non-finite confidence or position"),
            ));
        }
        confidence_ok(confidence as f64, &format!("landmark {i}: "))?;
        if Label::from_code(label).is_none() {
            out.dropped[Reason::UnknownLabel.code()] += 1;
            continue;
        }
        out.frame.push(Landmark {
            label,
            _pad: [0; 3],
            confidence,
            x,
            y,
        });
    }
    Ok(out)
}

/// Encodes landmarks in the binary form (for senders in Rust and tests).
pub fn encode_binary(camera_t: f64, landmarks: &[Landmark]) -> Vec<u8> {
    let mut b = Vec::with_capacity(BINARY_HEADER_LEN + landmarks.len() * BINARY_LANDMARK_LEN);
    b.extend_from_slice(&MAGIC);
    b.push(VERSION);
    b.push(0);
    b.extend_from_slice(&(landmarks.len() as u16).to_le_bytes());
    b.extend_from_slice(&camera_t.to_le_bytes());
    for l in landmarks {
        b.push(l.label);
        b.extend_from_slice(&l.confidence.to_le_bytes());
        b.extend_from_slice(&l.x.to_le_bytes());
        b.extend_from_slice(&l.y.to_le_bytes());
    }
    b
}
