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
use claploc_runtime::{Runtime, monotonic_ns, topics};
use shared_types::{
    FusedPose, Health, ImuSample, LandmarkFrame, LegKinematics, Odometry, odometry_status,
    pose_status,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);
/// The odometry pose this test publishes (the base in the odometry frame).
const ODOM: (f64, f64, f64) = (0.7, -0.4, 0.3);
/// Where fusion starts (`--initial-pose`).
const START: (f64, f64, f64) = (1.0, 2.0, 0.5);

fn python() -> Option<PathBuf> {
    match std::env::var_os("CLAPLOC_ROS2_PYTHON") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            assert!(
                std::env::var_os("CLAPLOC_ROS2_REQUIRED").is_none(),
                "CLAPLOC_ROS2_REQUIRED is set but CLAPLOC_ROS2_PYTHON (a Python with cyclonedds) is not"
            );
            eprintln!(
                "ros2: skipped: CLAPLOC_ROS2_PYTHON (a Python with the cyclonedds package) is not set; tools/python/ci_check.sh runs this test with one"
            );
            None
        }
    }
}

/// What this test reads from the services, on a thread of its own.
#[derive(Default)]
struct Seen {
    poses: Vec<FusedPose>,
    landmarks: Vec<LandmarkFrame>,
    health: HashMap<String, Health>,
    imu: Vec<ImuSample>,
    kinematics: Vec<LegKinematics>,
    odometry: Vec<Odometry>,
}

/// With `odometry`, odometry at 500 Hz (constant pose [`ODOM`], stamped
/// with the monotonic clock as a robot does); a reader of the fused pose,
/// the intake's landmarks, the health reports, and the IMU, kinematics and
/// odometry on the services' topics.
struct Robot {
    stop: Arc<AtomicBool>,
    seen: Arc<Mutex<Seen>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Robot {
    fn start(prefix: &str, odometry: bool) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let seen = Arc::new(Mutex::new(Seen::default()));
        let (flag, out, prefix) = (stop.clone(), seen.clone(), prefix.to_string());
        let thread = std::thread::spawn(move || {
            let rt = Runtime::with_prefix("robot", &prefix).unwrap();
            let publisher = odometry.then(|| rt.publisher(&topics::ODOMETRY).unwrap());
            let odometry = rt.subscriber(&topics::ODOMETRY).unwrap();
            let imu = rt.subscriber(&topics::IMU).unwrap();
            let kinematics = rt.subscriber(&topics::KINEMATICS).unwrap();
            let poses = rt.subscriber(&topics::POSE).unwrap();
            let landmarks = rt.subscriber(&topics::LANDMARKS).unwrap();
            let health = rt.subscriber(&topics::HEALTH).unwrap();
            let mut o = Odometry {
                status: odometry_status::VALID,
                ..Odometry::default()
            };
            o.orientation[0] = 1.0;
            (o.planar.x, o.planar.y, o.planar.theta) = ODOM;
            while !flag.load(Ordering::Relaxed) {
                if let Some(p) = &publisher {
                    o.header.stamp_ns = monotonic_ns();
                    p.publish(&o).unwrap();
                }
                let mut s = out.lock().unwrap();
                if publisher.is_none() {
                    odometry.drain(|m| s.odometry.push(*m)).unwrap();
                }
                imu.drain(|m| s.imu.push(*m)).unwrap();
                kinematics.drain(|m| s.kinematics.push(*m)).unwrap();
                poses.drain(|p| s.poses.push(*p)).unwrap();
                landmarks.drain(|l| s.landmarks.push(*l)).unwrap();
                health
                    .drain(|h| {
                        s.health.insert(h.service_name().to_string(), *h);
                    })
                    .unwrap();
                drop(s);
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        Self {
            stop,
            seen,
            thread: Some(thread),
        }
    }

    /// Waits until `f` on what was seen gives `Some`.
    fn wait_for<T>(&self, what: &str, mut f: impl FnMut(&Seen) -> Option<T>) -> T {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(t) = f(&self.seen.lock().unwrap()) {
                return t;
            }
            assert!(Instant::now() < deadline, "no {what} in time");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn rejected(&self, service: &str, code: usize) -> u64 {
        self.seen
            .lock()
            .unwrap()
            .health
            .get(service)
            .map_or(0, |h| h.rejected[code])
    }
}

impl Drop for Robot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A number of a JSON object's line (`key` followed by `": "`).
fn num(line: &str, key: &str) -> f64 {
    let at = line
        .find(&format!("\"{key}\": "))
        .unwrap_or_else(|| panic!("no {key} in {line}"));
    let rest = &line[at + key.len() + 4..];
    let end = rest.find([',', '}', ']']).unwrap_or(rest.len());
    rest[..end]
        .trim()
        .parse()
        .unwrap_or_else(|e| panic!("{key} in {line}: {e}"))
}

/// The numbers of a JSON array `key`.
fn nums(line: &str, key: &str) -> Vec<f64> {
    let at = line.find(&format!("\"{key}\": [")).expect(key);
    let rest = &line[at + key.len() + 5..];
    rest[..rest.find(']').unwrap()]
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Prints the distribution of `latencies` (ns) under `what`.
fn report_latency(what: &str, mut latencies: Vec<i64>) {
    latencies.sort_unstable();
    let n = latencies.len();
    if n == 0 {
        eprintln!("ros2 latency: {what}: no samples");
        return;
    }
    let at = |q: f64| latencies[((n - 1) as f64 * q).round() as usize] as f64 * 1e-6;
    eprintln!(
        "ros2 latency: {what}: n {n}, min {:.3} ms, median {:.3} ms, p90 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        at(0.0),
        at(0.5),
        at(0.9),
        at(0.99),
        at(1.0)
    );
}

/// For each message seen (its services' stamp and `publish_ns`), the time
/// from the client's write of the ROS message of that stamp (`sent`: ROS
/// stamp and CLOCK_MONOTONIC at the write) to its publication.
fn latencies(seen: &[(u64, u64)], sent: &[(i64, i64)], offset: i64) -> Vec<i64> {
    seen.iter()
        .filter_map(|&(stamp, publish)| {
            let ros = stamp as i64 + offset;
            let (_, write) = sent.iter().find(|(s, _)| (s - ros).abs() < 1_000_000)?;
            Some(publish as i64 - write)
        })
        .collect()
}

/// `CLOCK_REALTIME - CLOCK_MONOTONIC`, ns: the bridge's mapping of the
/// services' stamps onto ROS time (read at its start; the same to within
/// microseconds while the clock is not stepped).
fn ros_offset() -> i64 {
    let real = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64;
    real - monotonic_ns() as i64
}

/// User and system CPU time of process `pid`, s.
fn cpu_seconds(pid: i32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // after the command's ")": state is field 3, utime 14, stime 15
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / hz
}

/// The `[ros_stamp, monotonic]` pairs of list `key` in a `sent walk` line.
fn sent_pairs(line: &str, key: &str) -> Vec<(i64, i64)> {
    let json: serde_json::Value =
        serde_json::from_str(line.trim_start_matches("sent walk ")).unwrap();
    json[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_i64().unwrap(), p[1].as_i64().unwrap()))
        .collect()
}

/// `n` poses from the client: its `pose` lines.
fn client_poses(client: &mut Peer, n: usize) -> Vec<String> {
    client.send(&format!("wait_poses {n} 20"));
    let mut out = Vec::new();
    loop {
        let line = client.expect("pose");
        if line.starts_with("poses done") {
            return out;
        }
        out.push(line);
    }
}

fn write_config(dir: &Path, domain: u16, extra: &str) -> PathBuf {
    let path = dir.join("ros2.toml");
    std::fs::write(
        &path,
        format!(
            "[ros2]\ndomain_id = {domain}\nservice_mapping = \"cyclone\"\npose_rate_hz = 100.0\n{extra}"
        ),
    )
    .unwrap();
    path
}

#[test]
fn a_cyclone_dds_client_sees_the_pose_and_tf_and_resets_and_feeds_the_stack() {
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
        let fused = robot.seen.lock().unwrap().poses.clone();
        for line in &lines {
            assert!(line.contains("\"frame\": \"map\""), "{line}");
            let stamp = num(line, "stamp_ns") as i64;
            let f = fused
                .iter()
                .find(|f| (f.header.stamp_ns as i64 + offset - stamp).abs() < 500_000)
                .unwrap_or_else(|| panic!("no fused pose at the stamp of {line}"));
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
            let fused = robot.seen.lock().unwrap().poses.clone();
            let f = fused
                .iter()
                .find(|f| (f.header.stamp_ns as i64 + offset - stamp).abs() < 500_000)
                .unwrap_or_else(|| panic!("no fused pose at the stamp of {line}"));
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
fn bridge_count(s: &Seen, r: claploc_ros2::Reason) -> u64 {
    s.health.get("ros2").map_or(0, |h| h.rejected[r.code()])
}

#[test]
fn a_cyclone_dds_client_feeds_the_inekf_with_imu_and_feet_from_tf() {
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
