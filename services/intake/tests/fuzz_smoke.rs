//! The fuzz targets' properties as proptest runs (CI's short fuzz smoke;
//! the cargo-fuzz targets in fuzz/ run the same checks for longer): any
//! bytes into the UDP decoders and the scenario reader give a value or an
//! error, never a panic, and what is accepted is sane.

use intake::Reason;
use intake::udp::{
    DatagramDecoder, IMU_MAGIC, KINEMATICS_MAGIC, MAGIC, Message, RESET_MAGIC, decode_binary,
    encode_binary, encode_imu_binary, encode_kinematics_binary, encode_reset_binary,
};
use proptest::prelude::*;
use rt_config::IntakeConfig;
use shared_types::{
    Foot, ImuSample, Landmark, LegKinematics, MAX_FEET, MAX_LANDMARKS, MAX_RESET_POSES, Pose2d,
    ResetRequest, reset_kind,
};

fn decoder() -> DatagramDecoder {
    DatagramDecoder::new(&IntakeConfig::default())
}

fn sane(d: &intake::udp::Decoded) {
    assert!(d.frame.count as usize <= MAX_LANDMARKS);
    for l in d.frame.landmarks() {
        assert!(l.x.is_finite() && l.y.is_finite(), "{l:?}");
        assert!((0.0..=1.0).contains(&l.confidence), "{l:?}");
    }
}

fn sane_reset(r: &ResetRequest) {
    assert!(reset_kind::name(r.kind).is_some(), "{r:?}");
    assert!(r.count as usize <= MAX_RESET_POSES, "{r:?}");
    assert_eq!(r.kind == reset_kind::SET_POSE, r.count > 0, "{r:?}");
    for p in r.poses() {
        assert!(
            p.x.is_finite() && p.y.is_finite() && p.theta.is_finite(),
            "{r:?}"
        );
    }
    assert!(r.spread.iter().all(|s| s.is_finite() && *s >= 0.0), "{r:?}");
}

fn sane_imu(m: &ImuSample) {
    assert!(
        m.gyro.iter().chain(&m.accel).all(|x| x.is_finite()),
        "{m:?}"
    );
}

fn sane_kinematics(m: &LegKinematics) {
    assert!(m.count as usize <= MAX_FEET, "{m:?}");
    for (i, f) in m.feet().iter().enumerate() {
        assert!(f.contact <= 1 && f.has_cov <= 1, "{m:?}");
        assert!(f.pos.iter().chain(&f.cov).all(|x| x.is_finite()), "{m:?}");
        assert!(f.cov.iter().all(|c| *c >= 0.0), "{m:?}");
        assert!(m.feet()[..i].iter().all(|g| g.id != f.id), "{m:?}");
    }
}

fn sane_message(m: &Message) {
    match m {
        Message::Frame(d) => sane(d),
        Message::Reset(r) => sane_reset(r),
        Message::Imu(s) => sane_imu(s),
        Message::Kinematics(k) => sane_kinematics(k),
    }
}

/// JSON-ish IMU and kinematics samples: their keys, values and punctuation
/// in random order.
fn sample_jsonish() -> impl Strategy<Value = String> {
    let atoms = prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"type\"",
        "\"imu\"",
        "\"kinematics\"",
        "\"t\"",
        "\"gyro\"",
        "\"accel\"",
        "\"feet\"",
        "\"id\"",
        "\"contact\"",
        "\"pos\"",
        "\"cov\"",
        "true",
        "1",
        "-1",
        "0.5",
        "1e308",
        "null",
        "[1,2,3]",
        "[0,-1,0]",
    ]);
    prop::collection::vec(atoms, 0..60).prop_map(|v| v.concat())
}

fn foot() -> impl Strategy<Value = Foot> {
    (
        0u8..6,
        0u8..2,
        0u8..2,
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-0.1f64..0.1),
    )
        .prop_map(|(id, contact, has_cov, pos, cov)| Foot {
            id,
            contact,
            has_cov,
            _pad: [0; 5],
            pos,
            cov: if has_cov == 1 { cov } else { [0.0; 3] },
        })
}

/// JSON-ish resets: reset keys, values and punctuation in random order.
fn reset_jsonish() -> impl Strategy<Value = String> {
    let atoms = prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"type\"",
        "\"reset\"",
        "\"kind\"",
        "\"set_pose\"",
        "\"own_half\"",
        "\"fallen\"",
        "\"poses\"",
        "\"spread\"",
        "1",
        "-1",
        "0.5",
        "1e308",
        "null",
        "[1,2,3]",
        "[0,0,0]",
    ]);
    prop::collection::vec(atoms, 0..60).prop_map(|v| v.concat())
}

/// JSON-ish text: datagram keys, values and punctuation in random order, so
/// the decoder's paths beyond "not JSON" are reached.
fn jsonish() -> impl Strategy<Value = String> {
    let atoms = prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"camera_t\"",
        "\"observations\"",
        "\"label\"",
        "\"x\"",
        "\"y\"",
        "\"p\"",
        "\"confidence\"",
        "\"head_yaw\"",
        "\"type\"",
        "\"landmarks\"",
        "\"L\"",
        "\"G\"",
        "\"Q\"",
        "1",
        "-1",
        "0.5",
        "1e308",
        "null",
        "true",
        "3",
    ]);
    prop::collection::vec(atoms, 0..60).prop_map(|v| v.concat())
}

fn landmark() -> impl Strategy<Value = Landmark> {
    (0u8..6, -0.5f32..1.5, -30.0f64..30.0, -30.0f64..30.0).prop_map(|(label, confidence, x, y)| {
        Landmark {
            label,
            _pad: [0; 3],
            confidence,
            x,
            y,
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn any_bytes_decode_or_fail_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        if let Ok(d) = decoder().decode(&bytes) {
            sane(&d);
        }
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&bytes);
        match decode_binary(&b) {
            Ok(d) => sane(&d),
            Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
        }
    }

    #[test]
    fn any_bytes_after_the_reset_magic_decode_or_fail_cleanly(
        bytes in prop::collection::vec(any::<u8>(), 0..200),
        text in reset_jsonish(),
    ) {
        let mut b = RESET_MAGIC.to_vec();
        b.extend_from_slice(&bytes);
        match decoder().decode_message(&b) {
            Ok(m) => sane_message(&m),
            Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
        }
        match decoder().decode_message(text.as_bytes()) {
            Ok(m) => sane_message(&m),
            Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
        }
    }

    #[test]
    fn encoded_resets_decode_to_themselves(
        kind in 1u32..=4,
        poses in prop::collection::vec((-10.0f64..10.0, -10.0f64..10.0, -4.0f64..4.0), 1..=MAX_RESET_POSES),
        spread in (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
    ) {
        let r = if kind == reset_kind::SET_POSE {
            let p: Vec<Pose2d> = poses.iter().map(|&(x, y, theta)| Pose2d { x, y, theta }).collect();
            ResetRequest::candidates(&p, [spread.0, spread.1, spread.2])
        } else {
            ResetRequest::of_kind(kind)
        };
        match decoder().decode_message(&encode_reset_binary(&r)) {
            Ok(Message::Reset(d)) => prop_assert_eq!(d, r),
            other => prop_assert!(false, "{:?}", other),
        }
    }

    #[test]
    fn any_bytes_after_the_sample_magics_decode_or_fail_cleanly(
        bytes in prop::collection::vec(any::<u8>(), 0..300),
        text in sample_jsonish(),
    ) {
        for magic in [IMU_MAGIC, KINEMATICS_MAGIC] {
            let mut b = magic.to_vec();
            b.extend_from_slice(&bytes);
            match decoder().decode_message(&b) {
                Ok(m) => sane_message(&m),
                Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
            }
        }
        match decoder().decode_message(text.as_bytes()) {
            Ok(m) => sane_message(&m),
            Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
        }
    }

    #[test]
    fn encoded_samples_decode_to_themselves_or_to_their_reason(
        t in 0.0f64..1e6,
        gyro in prop::array::uniform3(-10.0f64..10.0),
        accel in prop::array::uniform3(-30.0f64..30.0),
        feet in prop::collection::vec(foot(), 0..=MAX_FEET),
    ) {
        let want = scenario::messages::imu_message(t, gyro, accel);
        match decoder().decode_message(&encode_imu_binary(t, &gyro, &accel)) {
            Ok(Message::Imu(m)) => prop_assert_eq!(m, want),
            other => prop_assert!(false, "{:?}", other),
        }
        let mut k = LegKinematics::default();
        k.header.stamp_ns = shared_types::stamp::stamp_ns(t);
        k.feet[..feet.len()].copy_from_slice(&feet);
        k.count = feet.len() as u32;
        let distinct = feet.iter().enumerate().all(|(i, f)| feet[..i].iter().all(|g| g.id != f.id));
        let no_negative = feet.iter().all(|f| f.cov.iter().all(|c| *c >= 0.0));
        match decoder().decode_message(&encode_kinematics_binary(&k)) {
            Ok(Message::Kinematics(m)) => {
                prop_assert!(distinct && no_negative);
                prop_assert_eq!(m, k);
            }
            Ok(other) => prop_assert!(false, "{:?}", other),
            Err(e) => {
                prop_assert!(!(distinct && no_negative), "{}", e);
                prop_assert_eq!(e.reason, Reason::BadRecord);
            }
        }
    }

    #[test]
    fn jsonish_text_decodes_or_fails_with_a_reason(text in jsonish()) {
        match decoder().decode_json(text.as_bytes()) {
            Ok(d) => sane(&d),
            Err(e) => prop_assert!(!e.detail.is_empty(), "{}", e),
        }
    }

    #[test]
    fn encoded_frames_decode_to_their_valid_landmarks(
        t in 0.0f64..1e6,
        ls in prop::collection::vec(landmark(), 0..=MAX_LANDMARKS),
    ) {
        let b = encode_binary(t, &ls);
        let conf_ok = ls.iter().all(|l| (0.0..=1.0).contains(&l.confidence));
        match decode_binary(&b) {
            Ok(d) => {
                prop_assert!(conf_ok);
                let known: Vec<Landmark> = ls.iter().copied().filter(|l| l.label < 4).collect();
                prop_assert_eq!(d.frame.landmarks(), &known[..]);
                prop_assert_eq!(d.dropped[Reason::UnknownLabel.code()] as usize, ls.len() - known.len());
                prop_assert_eq!(d.frame.header.stamp_ns, (t * 1e9).round() as u64);
            }
            Err(e) => {
                prop_assert!(!conf_ok);
                prop_assert_eq!(e.reason, Reason::ConfidenceOutOfRange);
            }
        }
    }

    #[test]
    fn any_text_into_the_scenario_reader_fails_with_a_line(text in "(\\PC|\n){0,400}") {
        if let Err(e) = scenario::Scenario::from_reader(text.as_bytes(), "fuzz.jsonl") {
            prop_assert!(e.line <= text.split('\n').count() + 1);
            prop_assert!(e.to_string().contains("fuzz.jsonl"));
        }
    }
}
