//! `claploc ros2` against an independent ROS 2 client: the Eclipse Cyclone
//! DDS Python binding (`cyclonedds` from PyPI) with the ROS 2 messages
//! written as IDL in `tools/python/ros2_client.py`; claploc's code is on one
//! end only. The real intake and fusion run under this test's own prefix,
//! fed with odometry by this test process, and the bridge and the client on
//! a DDS domain of this run's own.
//!
//! The client needs a Python with `cyclonedds`: `CLAPLOC_ROS2_PYTHON`
//! names it (`tools/python/ci_check.sh` sets it to its virtual
//! environment's and sets `CLAPLOC_ROS2_REQUIRED=1`); without it the test
//! says so and passes, unless `CLAPLOC_ROS2_REQUIRED` is set.

use claploc_integration_tests::{Peer, Services, TestPrefix, claploc_command};
use shared_types::{ImuSample, Odometry, pose_status};
use std::path::Path;
use std::time::{Duration, Instant};

mod harness;
use harness::*;
#[test]
fn a_cyclone_dds_client_sees_the_pose_and_tf_and_resets_and_feeds_the_stack() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let Some(python) = python() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/python/ros2_client.py");
    let prefix = TestPrefix::new("ros2");
    let p = prefix.as_str().to_string();
    // a domain of this run's own: parallel runs do not cross
    let domain = 30 + (std::process::id() % 200) as u16;
    let dir = std::env::temp_dir().join(format!("claploc-ros2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = write_config(&dir, domain, "");
    {
        let mut services = Services::start(&["intake", "clap-local"], &p);
        let start = format!("--initial-pose={},{},{}", START.0, START.1, START.2);
        services.spawn("fusion", &p, &[&start], std::process::Stdio::null());
        let robot = Robot::start(&p, true);
        let mut bridge = claploc_command();
        bridge.args(["ros2", "--prefix", &p, "--config", config.to_str().unwrap()]);
        services.spawn_command("ros2", bridge);
        let mut client = Peer::spawn(
            python.to_str().unwrap(),
            &[script.to_str().unwrap(), "--domain", &domain.to_string()],
        );
        client.expect("ready");

        // (a) poses with covariance and TF, against the fused poses
        let lines = client_poses(&mut client, 5);
        assert_eq!(lines.len(), 5, "{lines:?}");
        let offset = ros_offset();
        for line in &lines {
            assert!(line.contains("\"frame\": \"map\""), "{line}");
            let stamp = num(line, "stamp_ns") as i64;
            // the client may print a pose before this test's own subscriber
            // has drained it (it polls every 2 ms, on a loaded machine later)
            let f = &robot.wait_for(&format!("fused pose at the stamp of {line}"), |s| {
                s.poses
                    .iter()
                    .find(|f| (f.header.stamp_ns as i64 + offset - stamp).abs() < 500_000)
                    .copied()
            });
            assert!((num(line, "x") - f.pose.x).abs() < 1e-9, "{line} {f:?}");
            assert!((num(line, "y") - f.pose.y).abs() < 1e-9, "{line} {f:?}");
            assert!(angle_diff(num(line, "yaw"), f.pose.theta).abs() < 1e-9);
            assert!((num(line, "qnorm") - 1.0).abs() < 1e-12);
            let cov = nums(line, "cov");
            assert_eq!(cov.len(), 36);
            for (a, i) in [0usize, 1, 5].into_iter().enumerate() {
                for (b, j) in [0usize, 1, 5].into_iter().enumerate() {
                    assert_eq!(cov[i * 6 + j], f.cov[a * 3 + b], "cov[{i},{j}] {line}");
                }
            }
            assert!(f.cov[0] > 0.0, "a real covariance: {f:?}");
        }
        // the bridge's added latency, claploc/pose -> the ROS pose taken by
        // the client (CLOCK_MONOTONIC both); printed, not asserted
        let lines = client_poses(&mut client, 200);
        let fused = robot.seen.lock().unwrap().poses.clone();
        let latencies: Vec<i64> = lines
            .iter()
            .filter_map(|line| {
                let stamp = num(line, "stamp_ns") as i64;
                let f = fused
                    .iter()
                    .find(|f| (f.header.stamp_ns as i64 + offset - stamp).abs() < 500_000)?;
                Some(num(line, "received_mono_ns") as i64 - f.header.publish_ns as i64)
            })
            .collect();
        report_latency("claploc/pose -> ROS PoseWithCovarianceStamped", latencies);
        client.send("wait_tf 3 20");
        let mut tfs = Vec::new();
        loop {
            let line = client.expect("tf");
            if line.starts_with("tf done") {
                break;
            }
            tfs.push(line);
        }
        assert_eq!(tfs.len(), 3);
        for line in &tfs {
            // [map -> odom, odom -> base_footprint], at one stamp
            let (a, b) = line.split_at(line.find("}, {").expect(line));
            assert!(
                a.contains("\"parent\": \"map\", \"child\": \"odom\""),
                "{line}"
            );
            assert!(
                b.contains("\"parent\": \"odom\", \"child\": \"base_footprint\""),
                "{line}"
            );
            assert_eq!(num(a, "stamp_ns"), num(b, "stamp_ns"));
            let (ox, oy, oth) = (num(b, "x"), num(b, "y"), num(b, "yaw"));
            assert!((ox - ODOM.0).abs() < 1e-9 && (oy - ODOM.1).abs() < 1e-9);
            assert!(angle_diff(oth, ODOM.2).abs() < 1e-9);
            // map -> odom, then odom -> base: the fused pose at that stamp
            let (mx, my, mth) = (num(a, "x"), num(a, "y"), num(a, "yaw"));
            let (c, s) = (mth.cos(), mth.sin());
            let (x, y, th) = (mx + c * ox - s * oy, my + s * ox + c * oy, mth + oth);
            let stamp = num(a, "stamp_ns") as i64;
            let f = &robot.wait_for(&format!("fused pose at the stamp of {line}"), |s| {
                s.poses
                    .iter()
                    .find(|f| (f.header.stamp_ns as i64 + offset - stamp).abs() < 500_000)
                    .copied()
            });
            assert!(
                (x - f.pose.x).abs() < 1e-9 && (y - f.pose.y).abs() < 1e-9,
                "{line} {f:?}"
            );
            assert!(angle_diff(th, f.pose.theta).abs() < 1e-9);
        }

        // (b) /initialpose: the fused pose moves there, and so does the ROS pose
        client.send("initialpose -2.0 1.5 -1.0 0.0004 0.0004 0.0001");
        client.expect("sent initialpose");
        let moved = robot.wait_for("fused pose at the /initialpose", |s| {
            s.poses
                .iter()
                .rev()
                .find(|f| f.status & pose_status::RESET != 0 && (f.pose.x + 2.0).abs() < 0.2)
                .copied()
        });
        assert!((moved.pose.y - 1.5).abs() < 0.2, "{moved:?}");
        assert!(angle_diff(moved.pose.theta, -1.0).abs() < 0.1, "{moved:?}");
        let lines = client_poses(&mut client, 100);
        let last = lines.last().expect("poses after the reset");
        assert!(
            (num(last, "x") + 2.0).abs() < 0.2 && (num(last, "y") - 1.5).abs() < 0.2,
            "{last}"
        );

        // (c) detections: a good frame comes out of the intake, bad ones are counted
        client.send("markings good");
        client.expect("sent markings");
        let frame = robot.wait_for("the frame from ROS out of the intake", |s| {
            s.landmarks.last().copied()
        });
        let got: Vec<(u8, f64, f64)> = frame
            .landmarks()
            .iter()
            .map(|l| (l.label, l.x, l.y))
            .collect();
        // closest first: the L (2, 1), the T (3, -0.5), the post (4.5, 0.75)
        assert_eq!(got, vec![(0, 2.0, 1.0), (1, 3.0, -0.5), (3, 4.5, 0.75)]);
        assert!((frame.landmarks()[0].confidence - 0.9).abs() < 1e-6);
        let bridge_reason = |r: claploc_ros2::Reason| r.code();
        let intake_non_finite = intake::Reason::NonFinite.code();
        let before = (
            robot.rejected("ros2", bridge_reason(claploc_ros2::Reason::WrongFrame)),
            robot.rejected("ros2", bridge_reason(claploc_ros2::Reason::Malformed)),
            robot.rejected("intake", intake_non_finite),
        );
        for kind in ["wrong_frame", "nan", "truncated"] {
            client.send(&format!("markings {kind}"));
            client.expect("sent markings");
        }
        robot.wait_for("the bad messages counted", |s| {
            let r = |svc: &str, c: usize| s.health.get(svc).map_or(0, |h| h.rejected[c]);
            (r("ros2", bridge_reason(claploc_ros2::Reason::WrongFrame)) > before.0
                && r("ros2", bridge_reason(claploc_ros2::Reason::Malformed)) > before.1
                && r("intake", intake_non_finite) > before.2)
                .then_some(())
        });
        // the bridge runs on: a good frame after the bad ones still arrives
        let n = robot.seen.lock().unwrap().landmarks.len();
        client.send("markings good");
        client.expect("sent markings");
        robot.wait_for("a frame after the bad ones", |s| {
            (s.landmarks.len() > n).then_some(())
        });

        // (d) diagnostics of every service: an array holds the services
        // whose health the bridge has read so far, so the first ones after
        // the start may lack one
        let deadline = Instant::now() + WAIT;
        loop {
            client.send("wait_diagnostics 20");
            let d = client.expect("diagnostics");
            let names = ["claploc: intake", "claploc: fusion", "claploc: ros2"];
            let missing: Vec<&str> = names.into_iter().filter(|n| !d.contains(n)).collect();
            if missing.is_empty() {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "{missing:?} not in the diagnostics: {d}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }

        // (e) the local pile: intersections as the robot sees the field's
        // from the fused pose; clap-local's hypotheses in its local window
        // come out as a PoseArray around that pose
        let f = robot.wait_for("a localized fused pose", |s| {
            s.poses
                .last()
                .filter(|f| f.status & pose_status::NOT_LOCALIZED == 0)
                .copied()
        });
        let map = rt_config::FieldDimensions::ADULT_SIZE.landmark_map();
        let (c, sn) = (f.pose.theta.cos(), f.pose.theta.sin());
        let mut seen: Vec<(f64, u8, f64, f64)> = map
            .landmarks
            .iter()
            .filter_map(|l| {
                let rays = match l.label {
                    shared_types::Label::L => 2,
                    shared_types::Label::T => 3,
                    shared_types::Label::X => 4,
                    _ => return None,
                };
                let (dx, dy) = (l.x - f.pose.x, l.y - f.pose.y);
                let (bx, by) = (c * dx + sn * dy, -sn * dx + c * dy);
                Some((bx.hypot(by), rays, bx, by))
            })
            .filter(|l| l.0 < 5.0)
            .collect();
        seen.sort_by(|a, b| a.0.total_cmp(&b.0));
        seen.truncate(5);
        assert!(seen.len() >= 3, "intersections near {f:?}: {seen:?}");
        let spec: Vec<String> = seen
            .iter()
            .map(|(_, r, x, y)| format!("{r} {x} {y}"))
            .collect();
        client.send(&format!("intersections 20 10 {}", spec.join(" ")));
        client.expect("sent intersections");
        client.send("wait_pile 1 20");
        let mut piles = Vec::new();
        loop {
            let line = client.expect("pile");
            if line.starts_with("pile done") {
                break;
            }
            piles.push(line);
        }
        assert!(!piles.is_empty(), "no local pile");
        for line in &piles {
            assert!(line.contains("\"frame\": \"map\""), "{line}");
            let poses = &line[line.find("\"poses\": ").expect(line) + 9..];
            let v: Vec<f64> = poses
                .split([',', '[', ']', '}'])
                .filter_map(|w| w.trim().parse().ok())
                .collect();
            assert!(!v.is_empty() && v.len().is_multiple_of(3), "{line}");
            eprintln!("ros2: a local pile of {} poses", v.len() / 3);
            for p in v.chunks(3) {
                // inside clap.cluster_min_radius (0.3) of the local estimate,
                // which is at the fused pose
                assert!(
                    (p[0] - f.pose.x).hypot(p[1] - f.pose.y) < 0.5,
                    "{p:?} far from {f:?}"
                );
                assert!(angle_diff(p[2], f.pose.theta).abs() < 0.5, "{p:?} {f:?}");
            }
        }

        // (f) global relocalization: answered, fusion re-initialised
        client.send("relocalize 20");
        client.expect("reply");
        robot.wait_for("fusion re-initialised", |s| {
            s.poses
                .last()
                .filter(|f| f.status & pose_status::NOT_LOCALIZED != 0)
                .copied()
        });

        client.send("quit");
        assert!(client.wait().success());
        for (name, status) in services.stop() {
            assert!(status.success(), "{name}: {status}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    prefix.finish();
}

/// The ros2 bridge's code of `r`, and that reason's count in `s`.
#[test]
fn a_cyclone_dds_client_feeds_the_inekf_with_imu_and_feet_from_tf() {
    let _turn = crate::one_module_at_a_time(module_path!());
    use claploc_ros2::Reason;
    let Some(python) = python() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/python/ros2_client.py");
    let prefix = TestPrefix::new("ros2-imu");
    let p = prefix.as_str().to_string();
    // a domain of this run's own, not the other test's
    let domain = 30 + ((std::process::id() + 100) % 200) as u16;
    let dir = std::env::temp_dir().join(format!("claploc-ros2-imu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // the rate of the client's sensors (200 Hz) and the bridge's poll_ms
    // (its default) may be set to measure the latency at a robot's
    let env = |key: &str, default: f64| {
        std::env::var(key).map_or(default, |v| {
            v.parse().unwrap_or_else(|e| panic!("{key}: {e}"))
        })
    };
    let rate = env("CLAPLOC_ROS2_SENSOR_HZ", 200.0);
    let poll = env(
        "CLAPLOC_ROS2_POLL_MS",
        rt_config::Ros2Config::default().poll_ms,
    );
    let config = write_config(
        &dir,
        domain,
        &format!(
            "imu_topic = \"/imu/data\"\nsupport_phase_topic = \"/walk_support_state\"\npoll_ms = {poll}\n"
        ),
    );
    {
        let mut services = Services::start(&["inekf"], &p);
        let robot = Robot::start(&p, false);
        let mut bridge = claploc_command();
        bridge.args(["ros2", "--prefix", &p, "--config", config.to_str().unwrap()]);
        services.spawn_command("ros2", bridge);
        let mut client = Peer::spawn(
            python.to_str().unwrap(),
            &[script.to_str().unwrap(), "--domain", &domain.to_string()],
        );
        client.expect("ready");

        // (a) 2 s of sensors: standing on both feet, then turning at
        // 0.5 rad/s on the left one
        let n = (2.0 * rate) as usize;
        let cpu = cpu_seconds(services.pid("ros2"));
        let started = Instant::now();
        client.send(&format!("walk {n} {rate} 0.5"));
        let walk = client.expect("sent walk");
        let cpu = (cpu_seconds(services.pid("ros2")) - cpu) / started.elapsed().as_secs_f64();
        let (sent_imu, sent_tf) = (sent_pairs(&walk, "imu"), sent_pairs(&walk, "tf"));
        let last = robot.wait_for("the IMU samples through the bridge and the InEKF", |s| {
            let imu = s.imu.last()?;
            let odometry = s.odometry.last()?;
            (s.imu.len() >= n / 2
                && s.kinematics.iter().any(|k| k.feet()[1].contact == 0)
                && odometry.header.stamp_ns >= imu.header.stamp_ns)
                .then_some(imu.header.stamp_ns)
        });
        std::thread::sleep(Duration::from_millis(200));
        let seen = robot.seen.lock().unwrap();
        let offset = ros_offset();
        // every sample as sent: its stamp one of the client's, gyro and accel exact
        for s in &seen.imu {
            let ros = s.header.stamp_ns as i64 + offset;
            assert!(
                sent_imu.iter().any(|(t, _)| (t - ros).abs() < 1_000_000),
                "an IMU sample at no stamp the client sent: {s:?}"
            );
            assert!(s.gyro[2] == 0.0 || s.gyro[2] == 0.5, "{s:?}");
            assert_eq!((s.gyro[0], s.accel[2]), (0.0, 9.80665), "{s:?}");
        }
        // the feet: the soles looked up in imu_link through the knees, the
        // contacts from the phase, foot 0 the left
        assert!(
            seen.kinematics.len() >= n / 2,
            "{} kinematics",
            seen.kinematics.len()
        );
        for k in &seen.kinematics {
            let f = k.feet();
            assert_eq!((f.len(), f[0].id, f[1].id), (2, 0, 1), "{k:?}");
            for (foot, y) in [(&f[0], 0.1), (&f[1], -0.1)] {
                let want = [0.02, y, -0.7];
                assert!(
                    foot.pos.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9),
                    "{foot:?}"
                );
            }
            assert!(f[0].contact == 1 && f[1].contact <= 1, "{k:?}");
        }
        assert!(seen.kinematics.iter().any(|k| k.feet()[1].contact == 1));
        assert!(
            seen.kinematics
                .windows(2)
                .all(|w| w[1].header.stamp_ns > w[0].header.stamp_ns),
            "kinematics stamps increase"
        );
        // the InEKF's odometry: still while standing, turned by the gyro's
        // integral over the samples of the turn (the left foot alone leaves
        // the yaw free)
        let turn: Vec<&ImuSample> = seen.imu.iter().filter(|s| s.gyro[2] > 0.0).collect();
        let expected: f64 = turn
            .windows(2)
            .map(|w| (w[1].header.stamp_ns - w[0].header.stamp_ns) as f64 * 1e-9)
            .filter(|dt| *dt <= 0.05)
            .sum::<f64>()
            * 0.5;
        let yaw_at = |stamp: u64| {
            seen.odometry
                .iter()
                .find(|o| o.header.stamp_ns == stamp)
                .map(|o| o.planar.theta)
                .unwrap_or_else(|| panic!("no odometry at {stamp}"))
        };
        let turned = angle_diff(
            yaw_at(last),
            yaw_at(turn.first().expect("turning samples").header.stamp_ns),
        );
        assert!(
            expected > 0.2 && (turned - expected).abs() < 0.3 * expected,
            "the odometry turned {turned} rad, the gyro {expected} rad"
        );
        let standing: Vec<&Odometry> = seen
            .odometry
            .iter()
            .filter(|o| o.header.stamp_ns < turn[0].header.stamp_ns)
            .collect();
        assert!(
            standing
                .iter()
                .all(|o| angle_diff(o.planar.theta, standing[0].planar.theta).abs() < 0.05),
            "the odometry turned while standing"
        );
        // the bridge's added latency and CPU: printed, not asserted
        let imu: Vec<(u64, u64)> = seen
            .imu
            .iter()
            .map(|s| (s.header.stamp_ns, s.header.publish_ns))
            .collect();
        let kinematics: Vec<(u64, u64)> = seen
            .kinematics
            .iter()
            .map(|s| (s.header.stamp_ns, s.header.publish_ns))
            .collect();
        report_latency("ROS Imu -> claploc/imu", latencies(&imu, &sent_imu, offset));
        report_latency(
            "ROS /tf -> claploc/kinematics",
            latencies(&kinematics, &sent_tf, offset),
        );
        eprintln!(
            "ros2 cpu: {:.1} % of a core while the client sent {rate} Imu, TFMessage and Phase per second (poll_ms {poll})",
            cpu * 100.0
        );
        drop(seen);

        // (b) bad ones: rejected, counted by name, the bridge runs on
        let reasons = [
            Reason::WrongFrame,
            Reason::NonFinite,
            Reason::Stale,
            Reason::Malformed,
            Reason::BadPhase,
            Reason::BadTransform,
        ];
        let before: Vec<u64> = {
            let s = robot.seen.lock().unwrap();
            reasons.iter().map(|r| bridge_count(&s, *r)).collect()
        };
        let n = robot.seen.lock().unwrap().imu.len();
        client.send("bad_sensors");
        client.expect("sent bad_sensors");
        robot.wait_for("the bad sensor messages counted", |s| {
            reasons
                .iter()
                .zip(&before)
                .all(|(r, b)| bridge_count(s, *r) > *b)
                .then_some(())
        });
        assert_eq!(
            robot.seen.lock().unwrap().imu.len(),
            n,
            "a bad IMU sample went through"
        );
        client.send(&format!("walk 40 {rate} 0.0"));
        client.expect("sent walk");
        robot.wait_for("IMU samples after the bad ones", |s| {
            (s.imu.len() > n).then_some(())
        });
        // the diagnostics name the rejections
        let deadline = Instant::now() + WAIT;
        loop {
            client.send("wait_diagnostics 20");
            let d = client.expect("diagnostics");
            let want = [
                "claploc: inekf",
                "claploc: ros2",
                "\"rejected_non_finite\"",
                "\"rejected_bad_phase\"",
                "\"rejected_bad_transform\"",
            ];
            let missing: Vec<&str> = want.into_iter().filter(|n| !d.contains(n)).collect();
            if missing.is_empty() {
                assert!(
                    !d.contains("rejected_code_"),
                    "a rejection without its name: {d}"
                );
                break;
            }
            assert!(
                Instant::now() < deadline,
                "{missing:?} not in the diagnostics: {d}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }

        client.send("quit");
        assert!(client.wait().success());
        for (name, status) in services.stop() {
            assert!(status.success(), "{name}: {status}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    prefix.finish();
}
