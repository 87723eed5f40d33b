//! Tests of the IMU and kinematics forms.

use super::decoder;
use crate::Reason;
use crate::udp::*;
use shared_types::{Foot, ImuSample, LegKinematics};

fn imu_of(bytes: &[u8]) -> Result<ImuSample, DecodeError> {
    match decoder().decode_message(bytes)? {
        Message::Imu(m) => Ok(m),
        other => panic!("not an IMU sample: {other:?}"),
    }
}

fn kinematics_of(bytes: &[u8]) -> Result<LegKinematics, DecodeError> {
    match decoder().decode_message(bytes)? {
        Message::Kinematics(m) => Ok(m),
        other => panic!("not kinematics: {other:?}"),
    }
}

fn two_feet() -> LegKinematics {
    LegKinematics::new(
        2_500_000_000,
        [
            Foot::new(0, true, [0.01, 0.1, -0.7], None),
            Foot::new(1, false, [0.0, -0.1, -0.65], Some([1e-4, 2e-4, 3e-4])),
        ],
    )
}

#[test]
fn imu_in_json_and_binary_decode_to_the_same_sample() {
    let json = br#"{"type":"imu","t":2.5,"gyro":[0.1,-0.2,0.3],"accel":[0.0,0.5,9.81],"extra":1}"#;
    let a = imu_of(json).unwrap();
    assert_eq!(a.header.stamp_ns, 2_500_000_000);
    assert_eq!((a.gyro, a.accel), ([0.1, -0.2, 0.3], [0.0, 0.5, 9.81]));
    let b = encode_imu_binary(2.5, &a.gyro, &a.accel);
    assert_eq!(b.len(), IMU_LEN);
    assert_eq!(&b[..8], b"CLPI\x01\x00\x00\x00");
    assert_eq!(imu_of(&b).unwrap(), a);
}

#[test]
fn kinematics_in_json_and_binary_decode_to_the_same_message() {
    let k = two_feet();
    let b = encode_kinematics_binary(&k);
    assert_eq!(b.len(), KINEMATICS_HEADER_LEN + 2 * KINEMATICS_FOOT_LEN);
    assert_eq!(&b[..8], b"CLPK\x01\x00\x02\x00");
    assert_eq!(kinematics_of(&b).unwrap(), k);
    let json = br#"{"type":"kinematics","t":2.5,"feet":[{"id":0,"contact":true,"pos":[0.01,0.1,-0.7]},{"id":1,"contact":false,"pos":[0.0,-0.1,-0.65],"cov":[1e-4,2e-4,3e-4]}]}"#;
    assert_eq!(kinematics_of(json).unwrap(), k);
    // no feet at all is a sample too (both in the air)
    let none = kinematics_of(br#"{"type":"kinematics","t":3,"feet":[]}"#).unwrap();
    assert_eq!(none.count, 0);
}

#[test]
fn hostile_imu_and_kinematics_are_rejected_with_a_reason_and_a_detail() {
    let code = |b: &[u8]| decoder().decode_message(b).unwrap_err();
    let imu = encode_imu_binary(1.0, &[0.0; 3], &[0.0, 0.0, 9.81]);
    let edit = |good: &[u8], f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = good.to_vec();
        f(&mut b);
        b
    };
    let kin = encode_kinematics_binary(&two_feet());
    let cases: Vec<(Vec<u8>, Reason, &str)> = vec![
        (imu[..40].to_vec(), Reason::UdpMalformed, "expected 64"),
        (edit(&imu, &|b| b.push(0)), Reason::UdpMalformed, "expected 64"),
        (edit(&imu, &|b| b[4] = 2), Reason::UdpMalformed, "version 2"),
        (edit(&imu, &|b| b[6] = 1), Reason::UdpMalformed, "reserved"),
        (
            edit(&imu, &|b| b[24..32].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
            "gyro",
        ),
        (
            edit(&imu, &|b| b[8..16].copy_from_slice(&f64::INFINITY.to_le_bytes())),
            Reason::NonFinite,
            "`t`",
        ),
        (
            edit(&imu, &|b| b[8..16].copy_from_slice(&(-1.0f64).to_le_bytes())),
            Reason::BadRecord,
            "`t`",
        ),
        (kin[..12].to_vec(), Reason::UdpMalformed, "header"),
        (kin[..70].to_vec(), Reason::UdpMalformed, "expected 128"),
        (edit(&kin, &|b| b[4] = 0), Reason::UdpMalformed, "version 0"),
        (edit(&kin, &|b| b[5] = 1), Reason::UdpMalformed, "reserved"),
        (edit(&kin, &|b| b[6] = 5), Reason::CountOverCapacity, "at most 4"),
        (edit(&kin, &|b| b[17] = 2), Reason::BadRecord, "contact 2"),
        (edit(&kin, &|b| b[18 + 56] = 7), Reason::BadRecord, "has_cov 7"),
        (edit(&kin, &|b| b[20] = 1), Reason::UdpMalformed, "reserved"),
        (edit(&kin, &|b| b[16 + 56] = 0), Reason::BadRecord, "duplicate foot id 0"),
        (
            edit(&kin, &|b| b[24..32].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
            "feet[0]",
        ),
        (
            edit(&kin, &|b| {
                b[48 + 56..56 + 56].copy_from_slice(&(-1.0f64).to_le_bytes())
            }),
            Reason::BadRecord,
            "negative variance",
        ),
        (
            br#"{"type":"imu","t":1,"gyro":[0,0],"accel":[0,0,9.8]}"#.to_vec(),
            Reason::BadRecord,
            "imu: key `gyro`: expected 3 numbers",
        ),
        (
            br#"{"type":"imu","gyro":[0,0,0],"accel":[0,0,9.8]}"#.to_vec(),
            Reason::BadRecord,
            "missing key `t`",
        ),
        (
            br#"{"type":"imu","t":2e10,"gyro":[0,0,0],"accel":[0,0,9.8]}"#.to_vec(),
            Reason::BadRecord,
            "outside [0",
        ),
        (
            br#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":1,"pos":[0,0,0]}]}"#.to_vec(),
            Reason::BadRecord,
            "`contact`: expected a boolean",
        ),
        (
            br#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},{"id":0,"contact":true,"pos":[0,0,0]}]}"#.to_vec(),
            Reason::BadRecord,
            "duplicate foot id 0",
        ),
        (
            br#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0],"cov":[0,-1,0]}]}"#.to_vec(),
            Reason::BadRecord,
            "negative",
        ),
        (
            format!(
                r#"{{"type":"kinematics","t":1,"feet":[{}]}}"#,
                (0..5)
                    .map(|i| format!(r#"{{"id":{i},"contact":true,"pos":[0,0,0]}}"#))
                    .collect::<Vec<_>>()
                    .join(",")
            )
            .into_bytes(),
            Reason::CountOverCapacity,
            "5 feet, at most 4",
        ),
    ];
    for (bytes, reason, says) in cases {
        let e = code(&bytes);
        assert_eq!(e.reason, reason, "{}: {e}", String::from_utf8_lossy(&bytes));
        assert!(e.detail.contains(says), "{e} lacks {says:?}");
    }
}
