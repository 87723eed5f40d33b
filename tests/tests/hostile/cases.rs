//! The hostile inputs (datagrams and shared-memory frames, each with the
//! reason it must be rejected for) and the decoder's answers to the datagrams.

use super::*;
use intake::Reason;
use intake::udp::{DatagramDecoder, admit, encode_binary};
use rt_config::IntakeConfig;
use shared_types::{Landmark, LandmarkFrame};
use std::net::IpAddr;

pub(crate) fn lm(label: u8, confidence: f32, x: f64, y: f64) -> Landmark {
    Landmark {
        label,
        _pad: [0; 3],
        confidence,
        x,
        y,
    }
}

pub(crate) fn binary(edit: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let mut b = encode_binary(1.0, &[lm(0, 0.5, 1.0, 1.0), lm(1, 0.9, 2.0, -1.0)]);
    edit(&mut b);
    b
}

pub(crate) fn observations(n: usize) -> String {
    let one = r#"{"label":"L","x":1,"y":1}"#;
    format!(
        r#"{{"camera_t":1,"observations":[{}]}}"#,
        vec![one; n].join(",")
    )
}

/// Datagrams the decoder must reject, with the code each is counted under.
pub(crate) fn hostile_datagrams() -> Vec<(&'static str, Vec<u8>, Reason)> {
    let j = |s: &str| s.as_bytes().to_vec();
    vec![
        ("empty", vec![], Reason::UdpMalformed),
        (
            "garbage",
            vec![0xff, 0xfe, 0x00, 0x12],
            Reason::UdpMalformed,
        ),
        ("plain text", j("hello robot"), Reason::UdpMalformed),
        (
            "truncated JSON",
            j(r#"{"camera_t":1,"observations":["#),
            Reason::UdpMalformed,
        ),
        ("JSON array", j("[1,2,3]"), Reason::UdpMalformed),
        ("JSON string", j(r#""landmarks""#), Reason::UdpMalformed),
        (
            "NaN literal",
            j(r#"{"camera_t":NaN,"observations":[]}"#),
            Reason::UdpMalformed,
        ),
        (
            "huge number",
            j(r#"{"camera_t":1e400,"observations":[]}"#),
            Reason::UdpMalformed,
        ),
        (
            "missing camera_t",
            j(r#"{"observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "missing observations",
            j(r#"{"camera_t":1}"#),
            Reason::BadRecord,
        ),
        (
            "camera_t a string",
            j(r#"{"camera_t":"now","observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "camera_t negative",
            j(r#"{"camera_t":-0.1,"observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "camera_t too large",
            j(r#"{"camera_t":1e12,"observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "wrong type",
            j(r#"{"type":"odometry","camera_t":1,"observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "observations an object",
            j(r#"{"camera_t":1,"observations":{"label":"L"}}"#),
            Reason::BadRecord,
        ),
        (
            "observation a number",
            j(r#"{"camera_t":1,"observations":[7]}"#),
            Reason::BadRecord,
        ),
        (
            "label missing",
            j(r#"{"camera_t":1,"observations":[{"x":1,"y":1}]}"#),
            Reason::BadRecord,
        ),
        (
            "label a number",
            j(r#"{"camera_t":1,"observations":[{"label":0,"x":1,"y":1}]}"#),
            Reason::BadRecord,
        ),
        (
            "x missing",
            j(r#"{"camera_t":1,"observations":[{"label":"L","y":1}]}"#),
            Reason::BadRecord,
        ),
        (
            "y a bool",
            j(r#"{"camera_t":1,"observations":[{"label":"L","x":1,"y":true}]}"#),
            Reason::BadRecord,
        ),
        (
            "confidence 2",
            j(r#"{"camera_t":1,"observations":[{"label":"L","x":1,"y":1,"confidence":2}]}"#),
            Reason::ConfidenceOutOfRange,
        ),
        (
            "confidence negative",
            j(r#"{"camera_t":1,"observations":[{"label":"L","x":1,"y":1,"confidence":-1}]}"#),
            Reason::ConfidenceOutOfRange,
        ),
        (
            "point behind the camera",
            j(r#"{"camera_t":1,"observations":[{"label":"G","p":[0,0,-2]}]}"#),
            Reason::BadRecord,
        ),
        (
            "point of 2 numbers",
            j(r#"{"camera_t":1,"observations":[{"label":"G","p":[0,2]}]}"#),
            Reason::BadRecord,
        ),
        (
            "head yaw out of range",
            j(r#"{"camera_t":1,"head_yaw":7,"observations":[]}"#),
            Reason::BadRecord,
        ),
        (
            "33 observations",
            observations(33).into_bytes(),
            Reason::CountOverCapacity,
        ),
        (
            "binary: header only, cut",
            binary(|b| b.truncate(12)),
            Reason::UdpMalformed,
        ),
        (
            "binary: version 9",
            binary(|b| b[4] = 9),
            Reason::UdpMalformed,
        ),
        (
            "binary: reserved set",
            binary(|b| b[5] = 0x80),
            Reason::UdpMalformed,
        ),
        (
            "binary: count says 3",
            binary(|b| b[6] = 3),
            Reason::UdpMalformed,
        ),
        (
            "binary: trailing byte",
            binary(|b| b.push(0)),
            Reason::UdpMalformed,
        ),
        (
            "binary: count 1000",
            binary(|b| b[6..8].copy_from_slice(&1000u16.to_le_bytes())),
            Reason::CountOverCapacity,
        ),
        (
            "binary: camera_t NaN",
            binary(|b| b[8..16].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            "binary: camera_t negative",
            binary(|b| b[8..16].copy_from_slice(&(-5.0f64).to_le_bytes())),
            Reason::BadRecord,
        ),
        (
            "binary: confidence NaN",
            binary(|b| b[17..21].copy_from_slice(&f32::NAN.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            "binary: confidence 7",
            binary(|b| b[38..42].copy_from_slice(&7.0f32.to_le_bytes())),
            Reason::ConfidenceOutOfRange,
        ),
        (
            "binary: x infinite",
            binary(|b| b[21..29].copy_from_slice(&f64::INFINITY.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            "binary: y NaN",
            binary(|b| b[50..58].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
        ),
    ]
}

#[test]
fn hostile_datagrams_are_rejected_with_their_reason() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    let cases = hostile_datagrams();
    for (name, bytes, code) in &cases {
        match decoder.decode(bytes) {
            Ok(d) => panic!("{name}: accepted as {d:?}"),
            Err(e) => assert_eq!(
                e.reason, *code,
                "{name}: counted as {} ({}), expected {code}",
                e.reason, e.detail,
            ),
        }
    }
    // the good datagrams the cases are made from pass
    assert!(decoder.decode(&binary(|_| {})).is_ok());
    assert!(decoder.decode(observations(32).as_bytes()).is_ok());
}

#[test]
fn datagrams_with_unknown_labels_lose_only_those_detections() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    for (name, bytes) in [
        ("json label Z", br#"{"camera_t":1,"observations":[{"label":"Z","x":1,"y":1},{"label":"T","x":1,"y":2}]}"#.to_vec()),
        ("binary label 200", binary(|b| b[16] = 200)),
    ] {
        let d = decoder.decode(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(d.dropped[Reason::UnknownLabel.code()], 1, "{name}");
        assert_eq!(d.frame.count, 1, "{name}");
    }
}

#[test]
fn senders_outside_the_allow_list_and_oversize_datagrams_are_dropped() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let mut c = IntakeConfig {
        udp_allow: vec!["192.168.10.0/24".into(), "10.0.0.7".into()],
        ..IntakeConfig::default()
    };
    let allow = c.allow_list();
    let cases: &[(&str, usize, Result<(), Reason>)] = &[
        ("192.168.10.20", 100, Ok(())),
        ("10.0.0.7", 100, Ok(())),
        ("192.168.11.20", 100, Err(Reason::UdpNotAllowed)),
        ("10.0.0.8", 100, Err(Reason::UdpNotAllowed)),
        ("127.0.0.1", 100, Err(Reason::UdpNotAllowed)),
        ("::ffff:10.0.0.7", 100, Ok(())),
        ("fe80::1", 100, Err(Reason::UdpNotAllowed)),
        ("10.0.0.7", 8193, Err(Reason::UdpOversize)),
    ];
    for (ip, len, want) in cases {
        let ip: IpAddr = ip.parse().unwrap();
        assert_eq!(
            admit(&allow, ip, *len, c.udp_max_datagram),
            *want,
            "{ip} {len}"
        );
    }
    c.udp_allow.clear();
    assert!(c.allow_list().is_empty(), "an empty list admits nobody");
}

pub(crate) fn frame(stamp_ns: u64, landmarks: &[Landmark]) -> LandmarkFrame {
    let mut f = LandmarkFrame::default();
    f.header.stamp_ns = stamp_ns;
    for l in landmarks {
        f.push(*l);
    }
    f
}

pub(crate) fn good() -> [Landmark; 2] {
    [lm(0, 1.0, 2.0, 1.0), lm(1, 0.8, 3.0, -1.0)]
}

/// Frames a buggy vision process could publish into `claploc/detections`,
/// each after an accepted frame at stamp 1 s, host time 1 s, arriving at
/// host time 1.02 s.
pub(crate) fn hostile_frames() -> Vec<(&'static str, LandmarkFrame, Reason)> {
    let t = 1_020 * MS;
    let edit = |f: &dyn Fn(&mut LandmarkFrame)| {
        let mut x = frame(t, &good());
        f(&mut x);
        x
    };
    vec![
        (
            "count 1000",
            edit(&|f| f.count = 1000),
            Reason::CountOverCapacity,
        ),
        (
            "count u32::MAX",
            edit(&|f| f.count = u32::MAX),
            Reason::CountOverCapacity,
        ),
        (
            "count 33",
            edit(&|f| f.count = 33),
            Reason::CountOverCapacity,
        ),
        (
            "x NaN",
            edit(&|f| f.landmarks[0].x = f64::NAN),
            Reason::NonFinite,
        ),
        (
            "y -inf",
            edit(&|f| f.landmarks[1].y = f64::NEG_INFINITY),
            Reason::NonFinite,
        ),
        (
            "confidence NaN",
            edit(&|f| f.landmarks[0].confidence = f32::NAN),
            Reason::NonFinite,
        ),
        (
            "confidence 3",
            edit(&|f| f.landmarks[1].confidence = 3.0),
            Reason::ConfidenceOutOfRange,
        ),
        (
            "confidence negative",
            edit(&|f| f.landmarks[1].confidence = -0.5),
            Reason::ConfidenceOutOfRange,
        ),
        (
            "stamp backwards",
            frame(900 * MS, &good()),
            Reason::TimestampBackwards,
        ),
        (
            "stamp repeated",
            frame(1_000 * MS, &good()),
            Reason::TimestampDuplicate,
        ),
        (
            "stamp 10 s ahead",
            frame(11_000 * MS, &good()),
            Reason::TimestampFuture,
        ),
    ]
}
