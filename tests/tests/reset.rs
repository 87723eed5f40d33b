//! Resets from outside against the real fusion and global-verifier
//! processes under this test's own prefix, fed with odometry by this test
//! process: `claploc reset` (each reset moves the fused pose or
//! re-initialises it and the command exits 0; bad input exits 2 and sends
//! nothing; without fusion the command times out with exit 1), and the
//! same resets as UDP datagrams to the real intake (JSON and binary; bad
//! ones rejected and counted, nothing else changes).

use claploc_integration_tests::{Services, StandingOdometry, TestPrefix, claploc_command};
use claploc_runtime::{Runtime, Subscriber, topics};
use intake::Reason;
use intake::udp::encode_reset_binary;
use shared_types::{FusedPose, Health, Pose2d, ResetRequest, pose_status};
use std::net::UdpSocket;
use std::process::Output;
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);

fn claploc(args: &[&str]) -> Output {
    claploc_command().args(args).output().expect("run claploc")
}

/// The newest fused pose 50 ms on (odometry flows: fusion publishes at 500 Hz).
fn newest_pose(sub: &Subscriber<FusedPose>) -> FusedPose {
    sub.drain(|_| {}).unwrap();
    let deadline = Instant::now() + WAIT;
    std::thread::sleep(Duration::from_millis(50));
    loop {
        if let Some(p) = sub.latest().unwrap() {
            return p;
        }
        assert!(Instant::now() < deadline, "no fused pose");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn text(out: &Output) -> String {
    format!(
        "status {}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn claploc_reset_moves_the_running_pose_and_refuses_bad_input() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("reset_cli");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-reset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    {
        let mut services = Services::start(&["global-verifier", "fusion"], &p);
        let odometry = StandingOdometry::start(&p);
        let rt = Runtime::with_prefix("reset-test", &p).unwrap();
        let poses = rt.subscriber(&topics::POSE).unwrap();

        // one pose
        let out = claploc(&["reset", "--pose", "1.5,-2,0.5", "--prefix", &p]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out));
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("taken"),
            "{}",
            text(&out)
        );
        let now = newest_pose(&poses);
        assert!(
            (now.pose.x - 1.5).abs() < 0.2 && (now.pose.y + 2.0).abs() < 0.2,
            "{now:?}"
        );
        assert!(now.status & pose_status::LOCALIZED != 0);

        // two candidates from a file: the pose is one of them, undecided
        let file = dir.join("penalty.txt");
        std::fs::write(&file, "# both sidelines\n-3,3,-1.5708\n-3,-3,1.5708\n").unwrap();
        let out = claploc(&[
            "reset",
            "--poses",
            file.to_str().unwrap(),
            "--spread",
            "0.05,0.05,0.02",
            "--prefix",
            &p,
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out));
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("CANDIDATES"),
            "{}",
            text(&out)
        );
        let now = newest_pose(&poses);
        assert!(now.status & pose_status::CANDIDATES != 0, "{now:?}");
        assert!(
            (now.pose.x + 3.0).abs() < 0.2 && (now.pose.y.abs() - 3.0).abs() < 0.2,
            "{now:?}"
        );

        // own half: re-initialised
        let out = claploc(&["reset", "--own-half", "--prefix", &p]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out));
        let now = newest_pose(&poses);
        assert!(now.status & pose_status::NOT_LOCALIZED != 0, "{now:?}");

        // bad input: exit 2, nothing sent (fusion stays not localized)
        for bad in [
            vec!["reset", "--pose", "1,NaN,0", "--prefix", &p],
            vec!["reset", "--pose", "1,2", "--prefix", &p],
            vec![
                "reset", "--pose", "1,2,0", "--spread", "-1,0,0", "--prefix", &p,
            ],
            vec!["reset", "--global", "--spread", "1,1,1", "--prefix", &p],
            vec!["reset", "--own-half", "--global", "--prefix", &p],
            vec!["reset", "--prefix", &p],
        ] {
            let out = claploc(&bad);
            assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", text(&out));
        }
        let now = newest_pose(&poses);
        assert!(now.status & pose_status::NOT_LOCALIZED != 0, "{now:?}");

        // without fusion: no answer, exit 1 (the verifier still runs)
        let fusion = services.stop_one("fusion");
        assert_eq!(fusion.code(), Some(0), "fusion: {fusion}");
        let out = claploc(&["reset", "--global", "--timeout", "1", "--prefix", &p]);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("no answer from fusion"),
            "{}",
            text(&out)
        );

        drop(odometry);
        drop(poses);
        drop(rt);
        for (name, s) in services.stop() {
            assert_eq!(s.code(), Some(0), "{name} exited with {s}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}

#[test]
fn resets_over_udp_move_the_running_pose_and_bad_ones_are_counted() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("reset_udp");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-reset-udp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let config = dir.join("udp.toml");
    std::fs::write(
        &config,
        format!("[intake]\nudp_bind = \"127.0.0.1:{port}\"\n"),
    )
    .unwrap();
    {
        let mut services = Services::start(&["global-verifier", "fusion"], &p);
        services.spawn(
            "intake",
            &p,
            &["--config", config.to_str().unwrap()],
            std::process::Stdio::null(),
        );
        let odometry = StandingOdometry::start(&p);
        let rt = Runtime::with_prefix("reset-udp-test", &p).unwrap();
        let poses = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        // a pose (JSON), until the intake's socket is up and fusion has it
        let json = br#"{"type":"reset","kind":"set_pose","poses":[[2.0,1.0,0.3]]}"#;
        let deadline = Instant::now() + WAIT;
        loop {
            tx.send_to(json, ("127.0.0.1", port)).unwrap();
            let now = newest_pose(&poses);
            if (now.pose.x - 2.0).abs() < 0.2 && (now.pose.y - 1.0).abs() < 0.2 {
                assert!(now.status & pose_status::LOCALIZED != 0, "{now:?}");
                break;
            }
            let gone = services.exited();
            assert!(gone.is_empty(), "exited: {gone:?}");
            assert!(
                Instant::now() < deadline,
                "the UDP reset did not arrive: {now:?}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        // hostile resets: none changes the pose
        let nan = ResetRequest::set_pose(
            Pose2d {
                x: f64::NAN,
                y: 0.0,
                theta: 0.0,
            },
            [0.0; 3],
        );
        let mut five =
            encode_reset_binary(&ResetRequest::candidates(&[Pose2d::default(); 4], [0.0; 3]));
        five[6] = 5;
        five.extend_from_slice(&[0; 24]);
        let bad: [&[u8]; 5] = [
            &encode_reset_binary(&nan),
            &five,
            br#"{"type":"reset","kind":"set_pose"}"#,
            br#"{"type":"reset","kind":"own_half","poses":[[0,0,0]]}"#,
            b"CLPR\x01",
        ];
        for b in bad {
            tx.send_to(b, ("127.0.0.1", port)).unwrap();
        }
        // counted by the intake: 1 non-finite, 1 over capacity, 2 bad, 1 malformed
        let want = [
            (Reason::NonFinite, 1),
            (Reason::CountOverCapacity, 1),
            (Reason::BadRecord, 2),
            (Reason::UdpMalformed, 1),
        ];
        let deadline = Instant::now() + WAIT;
        loop {
            let mut h: Option<Health> = None;
            health
                .drain(|x| {
                    if x.service_name() == "intake" {
                        h = Some(*x)
                    }
                })
                .unwrap();
            if let Some(h) = h
                && want.iter().all(|(r, n)| h.rejected[r.code()] == *n)
            {
                break;
            }
            assert!(Instant::now() < deadline, "rejections not reported: {h:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
        let now = newest_pose(&poses);
        assert!(
            (now.pose.x - 2.0).abs() < 0.2 && (now.pose.y - 1.0).abs() < 0.2,
            "{now:?}"
        );
        // two candidates (binary): taken
        let two = ResetRequest::candidates(
            &[
                Pose2d {
                    x: -3.0,
                    y: 3.0,
                    theta: -std::f64::consts::FRAC_PI_2,
                },
                Pose2d {
                    x: -3.0,
                    y: -3.0,
                    theta: std::f64::consts::FRAC_PI_2,
                },
            ],
            [0.05, 0.05, 0.02],
        );
        tx.send_to(&encode_reset_binary(&two), ("127.0.0.1", port))
            .unwrap();
        let deadline = Instant::now() + WAIT;
        loop {
            let now = newest_pose(&poses);
            if now.status & pose_status::CANDIDATES != 0 {
                assert!((now.pose.x + 3.0).abs() < 0.2, "{now:?}");
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the binary reset was not taken: {now:?}"
            );
        }
        drop(odometry);
        drop((poses, health, rt));
        for (name, s) in services.stop() {
            assert_eq!(s.code(), Some(0), "{name} exited with {s}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}
