//! Tests of the UDP adapter.

use super::*;
use crate::Reason;
use rt_config::IntakeConfig;
use shared_types::{Landmark, MAX_LANDMARKS, Pose2d, ResetRequest, reset_kind};
use std::f64::consts::FRAC_PI_2;
use std::net::UdpSocket;

fn decoder() -> DatagramDecoder {
    DatagramDecoder::new(&IntakeConfig::default())
}

fn lm(label: u8, confidence: f32, x: f64, y: f64) -> Landmark {
    Landmark {
        label,
        _pad: [0; 3],
        confidence,
        x,
        y,
    }
}

fn code_of(bytes: &[u8]) -> Reason {
    match decoder().decode(bytes) {
        Ok(d) => panic!("{:?} accepted: {d:?}", String::from_utf8_lossy(bytes)),
        Err(e) => e.reason,
    }
}

#[test]
fn a_json_frame_decodes() {
    let d = decoder()
        .decode(br#"{"type":"landmarks","t":1.0,"camera_t":1.25,"observations":[{"label":"T","x":2.5,"y":-1.0,"confidence":0.5},{"label":"G","x":1.0,"y":0.0}],"extra":[1]}"#)
        .unwrap();
    assert_eq!(d.frame.header.stamp_ns, 1_250_000_000);
    assert_eq!(
        d.frame.landmarks(),
        &[lm(1, 0.5, 2.5, -1.0), lm(3, 1.0, 1.0, 0.0)]
    );
    assert_eq!(d.dropped, [0; Reason::COUNT]);
}

#[test]
fn json_rejections_carry_their_reason() {
    let cases: &[(&str, Reason, &str)] = &[
        ("not json", Reason::UdpMalformed, "not JSON"),
        ("[1,2]", Reason::UdpMalformed, "an array"),
        (
            "{\"camera_t\":1.0,\"observations\":[]",
            Reason::UdpMalformed,
            "not JSON",
        ),
        (
            r#"{"camera_t":1e999,"observations":[]}"#,
            Reason::UdpMalformed,
            "not JSON",
        ),
        (
            r#"{"observations":[]}"#,
            Reason::BadRecord,
            "missing key `camera_t`",
        ),
        (
            r#"{"camera_t":1.0}"#,
            Reason::BadRecord,
            "missing key `observations`",
        ),
        (
            r#"{"camera_t":"1.0","observations":[]}"#,
            Reason::BadRecord,
            "expected a number, got a string",
        ),
        (
            r#"{"camera_t":1.0,"observations":{}}"#,
            Reason::BadRecord,
            "expected an array",
        ),
        (
            r#"{"camera_t":-1.0,"observations":[]}"#,
            Reason::BadRecord,
            "outside [0",
        ),
        (
            r#"{"camera_t":2e10,"observations":[]}"#,
            Reason::BadRecord,
            "outside [0",
        ),
        (
            r#"{"type":"imu","camera_t":1.0,"observations":[]}"#,
            Reason::BadRecord,
            "`type`",
        ),
        (
            r#"{"camera_t":1.0,"t":true,"observations":[]}"#,
            Reason::BadRecord,
            "`t`",
        ),
        (
            r#"{"camera_t":1.0,"head_yaw":4.0,"observations":[]}"#,
            Reason::BadRecord,
            "head_yaw",
        ),
        (
            r#"{"camera_t":1.0,"observations":[3]}"#,
            Reason::BadRecord,
            "observations[0]: expected an object",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"x":1,"y":1}]}"#,
            Reason::BadRecord,
            "missing key `label`",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":2,"x":1,"y":1}]}"#,
            Reason::BadRecord,
            "`label`: expected a string",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","y":1}]}"#,
            Reason::BadRecord,
            "missing key `x`",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","x":null,"y":1}]}"#,
            Reason::BadRecord,
            "got null",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","x":1,"y":1,"confidence":1.5}]}"#,
            Reason::ConfidenceOutOfRange,
            "confidence",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","x":1,"y":1,"confidence":-0.1}]}"#,
            Reason::ConfidenceOutOfRange,
            "confidence",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,2]}]}"#,
            Reason::BadRecord,
            "expected 3 numbers",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,2,-3]}]}"#,
            Reason::BadRecord,
            "in front",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,"2",3]}]}"#,
            Reason::BadRecord,
            "p[1]",
        ),
        (
            r#"{"camera_t":1.0,"observations":[{"label":"L","p":[0,0,3],"x":1}]}"#,
            Reason::BadRecord,
            "not both",
        ),
    ];
    for (text, code, needle) in cases {
        let e = decoder().decode(text.as_bytes()).unwrap_err();
        assert_eq!(e.reason, *code, "{text}: {e}");
        assert!(e.detail.contains(needle), "{text}: {e:?} lacks {needle:?}");
    }
}

#[test]
fn too_many_observations_reject_the_datagram() {
    let one = r#"{"label":"L","x":1,"y":1}"#;
    let ok = format!(
        r#"{{"camera_t":1,"observations":[{}]}}"#,
        vec![one; MAX_LANDMARKS].join(",")
    );
    assert_eq!(decoder().decode(ok.as_bytes()).unwrap().frame.count, 32);
    let over = format!(
        r#"{{"camera_t":1,"observations":[{}]}}"#,
        vec![one; MAX_LANDMARKS + 1].join(",")
    );
    assert_eq!(code_of(over.as_bytes()), Reason::CountOverCapacity);
}

#[test]
fn unknown_labels_are_dropped_and_counted() {
    let d = decoder()
        .decode(br#"{"camera_t":1,"observations":[{"label":"Q","x":1,"y":1},{"label":"X","x":2,"y":0}]}"#)
        .unwrap();
    assert_eq!(d.dropped[Reason::UnknownLabel.code()], 1);
    assert_eq!(d.frame.landmarks(), &[lm(2, 1.0, 2.0, 0.0)]);
    let b = encode_binary(1.0, &[lm(9, 1.0, 1.0, 1.0), lm(0, 0.5, 1.0, 1.0)]);
    let d = decode_binary(&b).unwrap();
    assert_eq!(d.dropped[Reason::UnknownLabel.code()], 1);
    assert_eq!(d.frame.landmarks(), &[lm(0, 0.5, 1.0, 1.0)]);
}

#[test]
fn the_binary_form_round_trips() {
    let ls = [lm(0, 0.25, 1.5, -2.0), lm(3, 1.0, 4.0, 0.5)];
    let b = encode_binary(3.5, &ls);
    assert_eq!(b.len(), BINARY_HEADER_LEN + 2 * BINARY_LANDMARK_LEN);
    assert_eq!(&b[..8], &[b'C', b'L', b'P', b'D', 1, 0, 2, 0]);
    let d = decoder().decode(&b).unwrap();
    assert_eq!(d.frame.header.stamp_ns, 3_500_000_000);
    assert_eq!(d.frame.landmarks(), &ls);
}

#[test]
fn binary_rejections_carry_their_reason() {
    let good = encode_binary(1.0, &[lm(0, 0.5, 1.0, 1.0)]);
    let edit = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = good.clone();
        f(&mut b);
        b
    };
    let cases: Vec<(Vec<u8>, Reason)> = vec![
        (good[..10].to_vec(), Reason::UdpMalformed),
        (edit(&|b| b[4] = 2), Reason::UdpMalformed),
        (edit(&|b| b[5] = 1), Reason::UdpMalformed),
        (edit(&|b| b.push(0)), Reason::UdpMalformed),
        (edit(&|b| b.truncate(b.len() - 1)), Reason::UdpMalformed),
        (edit(&|b| b[6] = 2), Reason::UdpMalformed),
        (edit(&|b| b[6] = 33), Reason::CountOverCapacity),
        (
            edit(&|b| b[8..16].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            edit(&|b| b[8..16].copy_from_slice(&(-1.0f64).to_le_bytes())),
            Reason::BadRecord,
        ),
        (
            edit(&|b| b[17..21].copy_from_slice(&f32::INFINITY.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            edit(&|b| b[17..21].copy_from_slice(&2.0f32.to_le_bytes())),
            Reason::ConfidenceOutOfRange,
        ),
        (
            edit(&|b| b[21..29].copy_from_slice(&f64::NAN.to_le_bytes())),
            Reason::NonFinite,
        ),
        (
            edit(&|b| b[29..37].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes())),
            Reason::NonFinite,
        ),
    ];
    assert!(decode_binary(&good).is_ok());
    for (i, (b, code)) in cases.iter().enumerate() {
        assert_eq!(decode_binary(b).unwrap_err().reason, *code, "case {i}");
    }
    // the magic chooses the binary decoder; a near-miss is JSON (malformed)
    assert_eq!(code_of(b"CLPX\x01\x00\x00\x00"), Reason::UdpMalformed);
}

#[test]
fn senders_and_sizes_are_admitted_by_the_config() {
    let allow = IntakeConfig::default().allow_list();
    let lo: IpAddr = "127.0.0.1".parse().unwrap();
    assert_eq!(admit(&allow, lo, 100, 8192), Ok(()));
    assert_eq!(admit(&allow, "::1".parse().unwrap(), 100, 8192), Ok(()));
    assert_eq!(
        admit(&allow, "10.1.2.3".parse().unwrap(), 100, 8192),
        Err(Reason::UdpNotAllowed)
    );
    assert_eq!(admit(&allow, lo, 8193, 8192), Err(Reason::UdpOversize));
    assert_eq!(admit(&[], lo, 1, 8192), Err(Reason::UdpNotAllowed));
}

#[test]
fn camera_points_project_with_the_mount_and_head() {
    // level camera 1 m up: a point 4 m ahead on the ground is 1 m below
    // the optical axis (y down)
    let mut c = IntakeConfig::default();
    c.camera.translation = [0.1, 0.0, 1.0];
    let p = CameraProjection::new(&c.camera);
    let b = p.to_body([0.0, 1.0, 4.0], 0.0, 0.0);
    assert!(
        (b[0] - 4.1).abs() < 1e-12 && b[1].abs() < 1e-12 && b[2].abs() < 1e-12,
        "{b:?}"
    );
    // a point to the right (x optical) is at negative body y
    let b = p.to_body([2.0, 1.0, 4.0], 0.0, 0.0);
    assert!((b[1] + 2.0).abs() < 1e-12, "{b:?}");
    // the head turned left by 90 degrees: ahead becomes left
    let b = p.to_body([0.0, 1.0, 4.0], FRAC_PI_2, 0.0);
    assert!(b[0].abs() < 1e-12 && (b[1] - 4.1).abs() < 1e-12, "{b:?}");
    // the mount pitched down 45 degrees at 1 m: the optical axis meets
    // the ground 1 m ahead
    c.camera.translation = [0.0, 0.0, 1.0];
    c.camera.pitch = std::f64::consts::FRAC_PI_4;
    let p = CameraProjection::new(&c.camera);
    let b = p.to_body([0.0, 0.0, 2f64.sqrt()], 0.0, 0.0);
    assert!((b[0] - 1.0).abs() < 1e-12 && b[2].abs() < 1e-12, "{b:?}");
    // the same with the mount level and the head pitched down
    c.camera.pitch = 0.0;
    let p = CameraProjection::new(&c.camera);
    let b = p.to_body([0.0, 0.0, 2f64.sqrt()], 0.0, std::f64::consts::FRAC_PI_4);
    assert!(b[0] > 0.0 && b[2] < 1.0, "{b:?}");
}

#[test]
fn json_camera_points_become_ground_positions() {
    let mut c = IntakeConfig::default();
    c.camera.translation = [0.0, 0.0, 1.0];
    let d = DatagramDecoder::new(&c)
        .decode(br#"{"camera_t":2,"head_yaw":0.0,"observations":[{"label":"L","p":[-0.5,1.0,3.0],"confidence":0.8}]}"#)
        .unwrap();
    let l = d.frame.landmarks()[0];
    assert!(
        (l.x - 3.0).abs() < 1e-12 && (l.y - 0.5).abs() < 1e-12,
        "{l:?}"
    );
    assert_eq!(l.confidence, 0.8);
}

#[test]
fn a_real_socket_admits_decodes_and_rejects() {
    let c = IntakeConfig {
        udp_bind: Some("127.0.0.1:0".into()),
        udp_max_datagram: 64,
        ..IntakeConfig::default()
    };
    let mut input = UdpInput::bind(&c).unwrap().unwrap();
    let to = input.local_addr().unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.send_to(br#"{"camera_t":1,"observations":[]}"#, to)
        .unwrap();
    tx.send_to(&[b' '; 65], to).unwrap();
    tx.send_to(b"{", to).unwrap();
    let mut got = Vec::new();
    for _ in 0..200 {
        input.poll(16, |d| got.push(d)).unwrap();
        if got.len() == 3 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert_eq!(got.len(), 3, "{got:?}");
    assert!(matches!(&got[0], Datagram::Frame(d) if d.frame.header.stamp_ns == 1_000_000_000));
    assert!(
        matches!(&got[1], Datagram::Rejected { error, .. } if error.reason == Reason::UdpOversize)
    );
    assert!(
        matches!(&got[2], Datagram::Rejected { error, .. } if error.reason == Reason::UdpMalformed)
    );
    assert_eq!(
        input.poll(16, |_| {}).unwrap(),
        0,
        "nothing left, no blocking"
    );
}

/// A receive buffer too small for a burst: what the kernel dropped is
/// counted, and with what was read it is everything sent.
#[cfg(target_os = "linux")]
#[test]
fn datagrams_the_kernel_drops_for_a_full_buffer_are_counted() {
    use std::os::fd::AsRawFd;
    let c = IntakeConfig {
        udp_bind: Some("127.0.0.1:0".into()),
        udp_max_datagram: 64,
        ..IntakeConfig::default()
    };
    let mut input = UdpInput::bind(&c).unwrap().unwrap();
    assert_eq!(input.kernel_drops(), Some(0));
    let small: libc::c_int = 2048; // the kernel's minimum (it doubles it)
    // SAFETY: setsockopt on the test's own socket with a c_int value.
    let rc = unsafe {
        libc::setsockopt(
            input.socket().as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&small as *const libc::c_int).cast(),
            core::mem::size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    assert_eq!(rc, 0);
    let to = input.local_addr().unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sent = 200u64;
    for _ in 0..sent {
        // longer than udp_max_datagram: rejected with its sender
        tx.send_to(&[b'x'; 100], to).unwrap();
    }
    let mut read = 0u64;
    let mut senders = Vec::new();
    // loopback delivers (or drops) in send_to: everything is there now
    while input
        .poll(16, |d| {
            read += 1;
            if let Datagram::Rejected { from, .. } = d {
                senders.push(from);
            }
        })
        .unwrap()
        > 0
    {}
    // a drop is reported with the next datagram queued after it
    assert_eq!(input.kernel_drops(), Some(0));
    tx.send_to(&[b'x'; 100], to).unwrap();
    assert_eq!(input.poll(16, |_| read += 1).unwrap(), 1);
    let dropped = input.kernel_drops().unwrap();
    assert!(read > 1 && dropped > 0, "read {read}, dropped {dropped}");
    assert_eq!(read + dropped, sent + 1, "read {read}, dropped {dropped}");
    assert_eq!(senders.len() as u64 + 1, read);
    assert!(senders.iter().all(|f| *f == tx.local_addr().unwrap()));
}

#[test]
fn a_bad_bind_address_is_a_clear_error() {
    let mut c = IntakeConfig::default();
    assert!(UdpInput::bind(&c).unwrap().is_none());
    c.udp_bind = Some("nowhere".into());
    let e = UdpInput::bind(&c).err().unwrap();
    assert!(matches!(&e, super::UdpError::BadAddress(t) if t == "nowhere"));
    assert!(e.to_string().contains("intake.udp_bind"), "{e}");
    // a port that is taken: the address and the system's reason
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    c.udp_bind = Some(taken.local_addr().unwrap().to_string());
    let e = UdpInput::bind(&c).err().unwrap();
    assert!(matches!(e, super::UdpError::Bind { .. }), "{e}");
    assert!(e.to_string().contains("cannot bind 127.0.0.1:"), "{e}");
}

fn reset_of(bytes: &[u8]) -> Result<ResetRequest, DecodeError> {
    match decoder().decode_message(bytes)? {
        Message::Reset(r) => Ok(r),
        other => panic!("not a reset: {other:?}"),
    }
}

#[test]
fn resets_in_json_and_binary_decode_to_the_same_request() {
    let h = FRAC_PI_2;
    let want = ResetRequest::candidates(
        &[
            Pose2d {
                x: -3.0,
                y: 3.0,
                theta: -h,
            },
            Pose2d {
                x: -3.0,
                y: -3.0,
                theta: h,
            },
        ],
        [0.2, 0.2, 0.15],
    );
    let json = format!(
        r#"{{"type":"reset","kind":"set_pose","poses":[[-3.0,3.0,{}],[-3.0,-3.0,{}]],"spread":[0.2,0.2,0.15]}}"#,
        -h, h
    );
    assert_eq!(reset_of(json.as_bytes()).unwrap(), want);
    let bin = encode_reset_binary(&want);
    assert_eq!(bin.len(), RESET_HEADER_LEN + 2 * RESET_POSE_LEN);
    assert_eq!(reset_of(&bin).unwrap(), want);
    for (text, kind) in [
        (
            r#"{"type":"reset","kind":"own_half"}"#,
            reset_kind::OWN_HALF,
        ),
        (r#"{"type":"reset","kind":"global"}"#, reset_kind::GLOBAL),
        (r#"{"type":"reset","kind":"fallen"}"#, reset_kind::FALLEN),
    ] {
        let r = reset_of(text.as_bytes()).unwrap();
        assert_eq!(r, ResetRequest::of_kind(kind));
        assert_eq!(reset_of(&encode_reset_binary(&r)).unwrap(), r);
    }
    // frames still decode through the same entry
    assert!(matches!(
        decoder().decode_message(br#"{"camera_t":1,"observations":[]}"#),
        Ok(Message::Frame(_))
    ));
}

#[test]
fn hostile_resets_are_rejected_with_a_reason_and_a_detail() {
    let code = |b: &[u8]| reset_of(b).unwrap_err().reason;
    let one = ResetRequest::set_pose(Pose2d::default(), [0.0; 3]);
    let bin = encode_reset_binary(&one);
    // binary: short, long, version, pose count, NaN, negative spread, kind
    assert_eq!(code(&bin[..20]), Reason::UdpMalformed);
    let mut long = bin.clone();
    long.push(0);
    assert_eq!(code(&long), Reason::UdpMalformed);
    let mut v = bin.clone();
    v[4] = 2;
    assert_eq!(code(&v), Reason::UdpMalformed);
    let mut five = ResetRequest::candidates(&[Pose2d::default(); 4], [0.0; 3]);
    let mut b5 = encode_reset_binary(&five);
    b5[6] = 5;
    b5.extend_from_slice(&[0; RESET_POSE_LEN]);
    assert_eq!(code(&b5), Reason::CountOverCapacity);
    five.poses[2].y = f64::NAN;
    assert_eq!(code(&encode_reset_binary(&five)), Reason::NonFinite);
    let mut neg = one;
    neg.spread[2] = -0.1;
    assert_eq!(code(&encode_reset_binary(&neg)), Reason::BadRecord);
    let mut kind = bin.clone();
    kind[5] = 9;
    assert_eq!(code(&kind), Reason::BadRecord);
    let mut none = bin.clone();
    none[6] = 0;
    assert_eq!(code(&none[..RESET_HEADER_LEN]), Reason::BadRecord);
    // JSON
    for (text, reason, says) in [
        (
            r#"{"type":"reset"}"#,
            Reason::BadRecord,
            "missing key `kind`",
        ),
        (
            r#"{"type":"reset","kind":"jump"}"#,
            Reason::BadRecord,
            "\"jump\"",
        ),
        (
            r#"{"type":"reset","kind":"set_pose"}"#,
            Reason::BadRecord,
            "without a pose",
        ),
        (
            r#"{"type":"reset","kind":"set_pose","poses":[[1,2]]}"#,
            Reason::BadRecord,
            "poses[0]",
        ),
        (
            r#"{"type":"reset","kind":"set_pose","poses":[[1,2,"x"]]}"#,
            Reason::BadRecord,
            "poses[0]`[2]",
        ),
        (
            r#"{"type":"reset","kind":"set_pose","poses":[[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}"#,
            Reason::CountOverCapacity,
            "at most 4",
        ),
        (
            r#"{"type":"reset","kind":"set_pose","poses":[[0,0,0]],"spread":[0,-1,0]}"#,
            Reason::BadRecord,
            "negative",
        ),
        (
            r#"{"type":"reset","kind":"own_half","poses":[[0,0,0]]}"#,
            Reason::BadRecord,
            "takes no poses",
        ),
        (
            r#"{"type":"reset","kind":"set_pose","poses":[[1e999,0,0]]}"#,
            Reason::UdpMalformed,
            "not JSON",
        ),
        (r#"{"type":"teleport"}"#, Reason::BadRecord, "\"reset\""),
    ] {
        let e = reset_of(text.as_bytes()).unwrap_err();
        assert_eq!(e.reason, reason, "{text}: {e}");
        assert!(e.detail.contains(says), "{text}: {e}");
    }
}

#[test]
fn a_reset_through_the_socket_and_one_from_a_stranger() {
    let c = IntakeConfig {
        udp_bind: Some("127.0.0.1:0".into()),
        ..IntakeConfig::default()
    };
    let mut input = UdpInput::bind(&c).unwrap().unwrap();
    let to = input.local_addr().unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.send_to(br#"{"type":"reset","kind":"fallen"}"#, to)
        .unwrap();
    let mut got = Vec::new();
    for _ in 0..200 {
        input.poll(16, |d| got.push(d)).unwrap();
        if !got.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(
        matches!(&got[0], Datagram::Reset { request, .. } if request.kind == reset_kind::FALLEN),
        "{got:?}"
    );
    // the same allow-list as the frames
    let allow = [rt_config::Cidr::parse("10.0.0.0/8").unwrap()];
    assert_eq!(
        admit(&allow, "127.0.0.1".parse().unwrap(), 40, 8192),
        Err(Reason::UdpNotAllowed)
    );
}

mod sensors;
