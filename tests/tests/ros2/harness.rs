//! The test's robot, its clock and the client's output, parsed.

use claploc_integration_tests::Peer;
use claploc_runtime::{Runtime, monotonic_ns, topics};
use shared_types::{
    FusedPose, Health, ImuSample, LandmarkFrame, LegKinematics, Odometry, odometry_status,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
pub(crate) const WAIT: Duration = Duration::from_secs(20);
/// The odometry pose this test publishes (the base in the odometry frame).
pub(crate) const ODOM: (f64, f64, f64) = (0.7, -0.4, 0.3);
/// Where fusion starts (`--initial-pose`).
pub(crate) const START: (f64, f64, f64) = (1.0, 2.0, 0.5);

pub(crate) fn python() -> Option<PathBuf> {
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
pub(crate) struct Seen {
    pub(crate) poses: Vec<FusedPose>,
    pub(crate) landmarks: Vec<LandmarkFrame>,
    pub(crate) health: HashMap<String, Health>,
    pub(crate) imu: Vec<ImuSample>,
    pub(crate) kinematics: Vec<LegKinematics>,
    pub(crate) odometry: Vec<Odometry>,
}

/// With `odometry`, odometry at 500 Hz (constant pose [`ODOM`], stamped
/// with the monotonic clock as a robot does); a reader of the fused pose,
/// the intake's landmarks, the health reports, and the IMU, kinematics and
/// odometry on the services' topics.
pub(crate) struct Robot {
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) seen: Arc<Mutex<Seen>>,
    pub(crate) thread: Option<std::thread::JoinHandle<()>>,
}

impl Robot {
    pub(crate) fn start(prefix: &str, odometry: bool) -> Self {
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
    pub(crate) fn wait_for<T>(&self, what: &str, mut f: impl FnMut(&Seen) -> Option<T>) -> T {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(t) = f(&self.seen.lock().unwrap()) {
                return t;
            }
            assert!(Instant::now() < deadline, "no {what} in time");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub(crate) fn rejected(&self, service: &str, code: usize) -> u64 {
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
pub(crate) fn num(line: &str, key: &str) -> f64 {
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
pub(crate) fn nums(line: &str, key: &str) -> Vec<f64> {
    let at = line.find(&format!("\"{key}\": [")).expect(key);
    let rest = &line[at + key.len() + 5..];
    rest[..rest.find(']').unwrap()]
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect()
}

pub(crate) fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Prints the distribution of `latencies` (ns) under `what`.
pub(crate) fn report_latency(what: &str, mut latencies: Vec<i64>) {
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
pub(crate) fn latencies(seen: &[(u64, u64)], sent: &[(i64, i64)], offset: i64) -> Vec<i64> {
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
pub(crate) fn ros_offset() -> i64 {
    // read as the bridge reads it: both clocks at one instant
    let (real, mono) = claploc_runtime::realtime_and_monotonic_ns();
    real - mono as i64
}

/// User and system CPU time of process `pid`, s.
pub(crate) fn cpu_seconds(pid: i32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // after the command's ")": state is field 3, utime 14, stime 15
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / hz
}

/// The `[ros_stamp, monotonic]` pairs of list `key` in a `sent walk` line.
pub(crate) fn sent_pairs(line: &str, key: &str) -> Vec<(i64, i64)> {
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
pub(crate) fn client_poses(client: &mut Peer, n: usize) -> Vec<String> {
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

pub(crate) fn write_config(dir: &Path, domain: u16, extra: &str) -> PathBuf {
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

pub(crate) fn bridge_count(s: &Seen, r: claploc_ros2::Reason) -> u64 {
    s.health.get("ros2").map_or(0, |h| h.rejected[r.code()])
}
