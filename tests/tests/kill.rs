//! Kill tests: the real `claploc demo` (the launcher's supervision plus a
//! simulated robot publishing in real time) runs the five real service
//! processes under this test's prefix; the test SIGKILLs each service in
//! turn mid-run and watches the fused pose and the truth on the same shared
//! memory. The launcher must restart every victim; fusion must keep
//! publishing while any other service is down (flagged odometry-only while
//! the local path is down); after each restart the pose must be back to
//! accuracy within 2 s; after fusion itself is killed, poses must resume
//! (each outage is printed); and nothing stale may remain.
//!
//! Times are scenario times from the messages' `stamp_ns` (the demo plays
//! the scenario in real time), so the bounds are the contract's, measured
//! on the pipeline's own clock.
//!
//! Needs the binaries of the workspace (`claploc`, `claploc-<service>`)
//! next to this test's directory: `cargo test --workspace` builds them.

use claploc_integration_tests::{TestPrefix, alive_pid, terminate, workspace_binary};
use claploc_runtime::{Subscriber, admin, topics};
use shared_types::{FusedPose, TruthPose, pose_status};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

const SERVICES: [&str; 5] = ["intake", "inekf", "clap-local", "global-verifier", "fusion"];
/// Scenario time before the first kill (the filter settles on the truth).
const WARM_UP_S: f64 = 3.0;
/// Scenario time watched after each restart.
const AFTER_RESTART_S: f64 = 2.5;
/// The demo's length: warm-up plus each kill's outage and watch, with room.
const DEMO_S: f64 = 22.0;
/// "Back to accuracy": every pose of the half second after the 2 s of
/// recovery is within these of the truth: not diverged by the evaluator's
/// definition (the paper's 0.5 m / 0.15 rad; the pipeline's normal error on
/// this scenario is 0.1-0.35 m, 1-3 deg).
const ACCURATE_POS_M: f64 = 0.5;
const ACCURATE_HEADING_RAD: f64 = 0.15;
/// "Keeps publishing": no gap between consecutive poses longer than this
/// (shorter than any outage: the restart back-off alone is 0.2 s).
const CONTINUOUS_GAP_S: f64 = 0.15;
/// Poses resume this soon after fusion (or the inekf, whose odometry
/// drives every pose) is killed: a bound against a restart that hangs, not
/// a timing assertion. The outage is the restart back-off (0.2 s) plus the
/// dead-node cleanup and a process start; it is printed for every kill
/// (about 0.25 s on an idle machine), and a loaded one takes longer to
/// clean up and start a process.
const RESUME_S: f64 = 2.0;
/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(60);

/// The tests run one at a time: each starts a whole stack of processes on
/// a 2-core machine, and the pose-gap checks are about the stack, not about
/// two stacks competing for the cores.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// `claploc` without `$CARGO`: started by cargo itself, it would build the
/// services first (for `cargo run -p claploc -- demo`).
fn claploc() -> Command {
    let mut cmd = Command::new(workspace_binary("claploc"));
    cmd.env_remove("CARGO");
    cmd
}

/// The test's config: restarts after 0.2 s, odometry-only after 0.1 s
/// without a local estimate (so the outage of the local path is visible).
const CONFIG: &str =
    "[runtime]\nrestart_backoff_initial_s = 0.2\n\n[localize]\nodometry_only_after_s = 0.1\n";

struct Demo {
    child: Child,
    stdout: Receiver<String>,
    stderr: Arc<Mutex<String>>,
    lines: Vec<String>,
}

impl Demo {
    fn start(prefix: &str, dir: &std::path::Path) -> Demo {
        for b in std::iter::once("claploc".to_string())
            .chain(SERVICES.iter().map(|s| format!("claploc-{s}")))
        {
            let path = workspace_binary(&b);
            assert!(
                path.is_file(),
                "{} is missing: build the workspace first (`cargo test --workspace` or `cargo build --workspace`)",
                path.display()
            );
        }
        let config = dir.join("kill.toml");
        std::fs::write(&config, CONFIG).unwrap();
        let mut child = claploc()
            .arg("demo")
            .args(["--prefix", prefix, "--duration", &DEMO_S.to_string()])
            .arg("--config")
            .arg(&config)
            .arg("--svg")
            .arg(dir.join("kill.svg"))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start claploc demo");
        let (tx, stdout) = channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                println!("demo: {line}");
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let err = child.stderr.take().unwrap();
        let sink = stderr.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                eprintln!("demo stderr: {line}");
                let mut s = sink.lock().unwrap();
                s.push_str(&line);
                s.push('\n');
            }
        });
        Demo {
            child,
            stdout,
            stderr,
            lines: Vec::new(),
        }
    }

    /// Waits for a stdout line starting with `prefix`.
    fn expect(&mut self, prefix: &str) -> String {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = self
                .stdout
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("demo printed no {prefix:?} line"));
            self.lines.push(line.clone());
            if line.starts_with(prefix) {
                return line;
            }
        }
    }

    fn finish(mut self) -> (bool, Vec<String>, String) {
        let deadline = Instant::now() + WAIT;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "demo did not end");
            std::thread::sleep(Duration::from_millis(20));
        };
        // the reader thread ends with the pipe
        while let Ok(l) = self.stdout.recv_timeout(Duration::from_secs(5)) {
            self.lines.push(l);
        }
        let stderr = self.stderr.lock().unwrap().clone();
        (status.success(), self.lines.clone(), stderr)
    }
}

impl Drop for Demo {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            // SIGTERM: the demo stops its services in order
            // SAFETY: kill(2) on our own child.
            unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
            let _ = self.child.wait();
        }
    }
}

#[derive(Clone, Copy)]
struct PoseSeen {
    /// The publisher's sequence number (restarts at 0 with a new fusion).
    seq: u64,
    t: f64,
    x: f64,
    y: f64,
    theta: f64,
    status: u32,
}

/// What the test sees on the prefix's pose and truth topics.
struct Watch {
    poses: Subscriber<FusedPose>,
    truth: Subscriber<TruthPose>,
    seen: Vec<PoseSeen>,
    truths: Vec<(f64, f64, f64, f64)>,
}

impl Watch {
    /// The scenario clock: the newest truth stamp.
    fn now(&self) -> f64 {
        self.truths.last().map_or(0.0, |t| t.0)
    }

    fn pump_once(&mut self) {
        let seen = &mut self.seen;
        self.poses
            .drain(|p| {
                seen.push(PoseSeen {
                    seq: p.header.seq,
                    t: p.header.stamp_ns as f64 * 1e-9,
                    x: p.pose.x,
                    y: p.pose.y,
                    theta: p.pose.theta,
                    status: p.status,
                })
            })
            .unwrap();
        let truths = &mut self.truths;
        self.truth
            .drain(|t| {
                truths.push((
                    t.header.stamp_ns as f64 * 1e-9,
                    t.pose.x,
                    t.pose.y,
                    t.pose.theta,
                ))
            })
            .unwrap();
    }

    /// Reads until the scenario clock reaches `t`.
    fn until(&mut self, t: f64) {
        let deadline = Instant::now() + WAIT;
        while self.now() < t {
            assert!(
                Instant::now() < deadline,
                "the scenario stopped at {}",
                self.now()
            );
            self.pump_once();
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Position and heading error of a pose against the nearest truth.
    fn error(&self, p: &PoseSeen) -> Option<(f64, f64)> {
        let i = self.truths.partition_point(|t| t.0 < p.t);
        let candidates = [i.checked_sub(1), Some(i)];
        let t = candidates
            .iter()
            .flatten()
            .filter_map(|&k| self.truths.get(k))
            .min_by(|a, b| (a.0 - p.t).abs().total_cmp(&(b.0 - p.t).abs()))?;
        if (t.0 - p.t).abs() > 0.02 {
            return None;
        }
        let dh = (p.theta - t.3 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        Some((((p.x - t.1).powi(2) + (p.y - t.2).powi(2)).sqrt(), dh.abs()))
    }
}

struct Kill {
    service: &'static str,
    at: f64,
    restarted: f64,
}

#[test]
fn every_service_killed_in_turn_is_restarted_and_the_pose_recovers() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = serial();
    let prefix = TestPrefix::new("kill");
    let dir = std::env::temp_dir().join(format!("claploc-kill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut demo = Demo::start(prefix.as_str(), &dir);
    demo.expect("initial pose sent");

    let mut kills = Vec::new();
    let seen;
    {
        let node = admin::create_node("killtest", prefix.as_str()).unwrap();
        let mut w = Watch {
            poses: Subscriber::new(&node, &topics::POSE).unwrap(),
            truth: Subscriber::new(&node, &topics::TRUTH).unwrap(),
            seen: Vec::new(),
            truths: Vec::new(),
        };
        w.until(WARM_UP_S);
        for service in SERVICES {
            let pid = alive_pid(prefix.as_str(), service)
                .unwrap_or_else(|| panic!("{service} is not running"));
            let at = w.now();
            // SAFETY: kill(2) on a service process of this test's own prefix.
            assert_eq!(
                unsafe { libc::kill(pid, libc::SIGKILL) },
                0,
                "kill {service}"
            );
            let deadline = Instant::now() + WAIT;
            while alive_pid(prefix.as_str(), service).is_none_or(|p| p == pid) {
                assert!(Instant::now() < deadline, "{service} was not restarted");
                w.pump_once();
                std::thread::sleep(Duration::from_millis(1));
            }
            let restarted = w.now();
            w.until(restarted + AFTER_RESTART_S);
            kills.push(Kill {
                service,
                at,
                restarted,
            });
        }
        seen = w;
    }

    let (success, stdout, stderr) = demo.finish();
    assert!(success, "the demo failed:\n{stderr}");
    for k in &kills {
        let window: Vec<&PoseSeen> = seen
            .seen
            .iter()
            .filter(|p| p.t > k.at - 0.5 && p.t <= k.restarted + AFTER_RESTART_S)
            .collect();
        // Stamp gaps between consecutive publications of fusion (seq + 1,
        // or a new fusion process starting over); a seq gap is a pose this
        // observer missed (its buffer overflowed), which says nothing
        // about fusion.
        let gap = window
            .windows(2)
            .filter(|w| w[1].seq == w[0].seq + 1 || w[1].seq < w[0].seq)
            .map(|w| w[1].t - w[0].t)
            .fold(0.0, f64::max);
        let bound = if matches!(k.service, "fusion" | "inekf") {
            RESUME_S
        } else {
            CONTINUOUS_GAP_S
        };
        println!(
            "{}: longest pose gap {gap:.3} s (bound {bound} s); back {:.3} s after the kill",
            k.service,
            k.restarted - k.at
        );
        assert!(
            gap <= bound,
            "{}: poses stopped for {gap:.3} s (bound {bound} s); killed at {:.2}, back at {:.2}",
            k.service,
            k.at,
            k.restarted
        );
        if matches!(k.service, "intake" | "clap-local") {
            assert!(
                window
                    .iter()
                    .any(|p| p.t > k.at && p.status & pose_status::ODOMETRY_ONLY != 0),
                "{}: no pose was flagged odometry-only while the local path was down",
                k.service
            );
        }
        let settled: Vec<&PoseSeen> = seen
            .seen
            .iter()
            .filter(|p| p.t >= k.restarted + 2.0 && p.t <= k.restarted + AFTER_RESTART_S)
            .collect();
        assert!(
            !settled.is_empty(),
            "{}: no poses after the restart",
            k.service
        );
        for p in settled {
            let (e_pos, e_head) = seen.error(p).expect("truth next to every pose");
            assert!(
                p.status & pose_status::NOT_LOCALIZED == 0
                    && e_pos <= ACCURATE_POS_M
                    && e_head <= ACCURATE_HEADING_RAD,
                "{}: 2 s after the restart (at {:.2}) the pose at {:.2} is off by {e_pos:.3} m, {:.1} deg (status {:#x})",
                k.service,
                k.restarted,
                p.t,
                e_head.to_degrees(),
                p.status
            );
        }
    }
    // The launcher saw and restarted every kill, and no more.
    for k in &kills {
        let restarted = stdout
            .iter()
            .filter(|l| {
                l.trim_start()
                    .starts_with(&format!("! {} restarted", k.service))
            })
            .count();
        assert_eq!(restarted, 1, "{}: {stdout:#?}", k.service);
    }
    let lower = stderr.to_lowercase();
    for bad in ["stale", "corrupt", "panicked"] {
        assert!(!lower.contains(bad), "{bad:?} in the output:\n{stderr}");
    }
    drop(seen);
    let report = prefix.finish();
    assert!(
        report.was_clean(),
        "the killed services' resources were not all cleaned up: {report:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `claploc run` on its own: all five services come up under the given
/// prefix, a killed one is restarted, a hung one (SIGSTOP) is killed by the
/// watchdog and restarted, SIGTERM stops them in order (sensor side first)
/// and the launcher exits 0, leaving nothing behind.
#[test]
fn run_restarts_a_killed_or_hung_service_and_stops_all_in_order_on_sigterm() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = serial();
    let prefix = TestPrefix::new("run");
    let dir = std::env::temp_dir().join(format!("claploc-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("run.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let mut child = claploc()
        .arg("run")
        .arg("--config")
        .arg(&config)
        .args(["--prefix", prefix.as_str()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start claploc run");
    let err = child.stderr.take().unwrap();
    let (tx, lines) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            eprintln!("run: {line}");
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let wait_for = |what: &dyn Fn() -> bool, why: &str| {
        let deadline = Instant::now() + WAIT;
        while !what() {
            assert!(Instant::now() < deadline, "{why}");
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    let p = prefix.as_str().to_string();
    wait_for(
        &|| SERVICES.iter().all(|s| alive_pid(&p, s).is_some()),
        "the services did not come up",
    );
    // mid-run, not in the middle of its start-up
    std::thread::sleep(Duration::from_secs(1));
    let victim = alive_pid(&p, "clap-local").unwrap();
    // SAFETY: kill(2) on a service process of this test's own prefix.
    assert_eq!(unsafe { libc::kill(victim, libc::SIGKILL) }, 0);
    wait_for(
        &|| alive_pid(&p, "clap-local").is_some_and(|pid| pid != victim),
        "clap-local was not restarted",
    );
    // a hung service (stopped: its loop runs no more, its health stops) is
    // killed by the watchdog (`runtime.watchdog_s`, 3 s by default) and
    // restarted
    let hung = alive_pid(&p, "fusion").unwrap();
    let stopped_at = Instant::now();
    // SAFETY: kill(2) on a service process of this test's own prefix.
    assert_eq!(unsafe { libc::kill(hung, libc::SIGSTOP) }, 0);
    wait_for(
        &|| alive_pid(&p, "fusion").is_some_and(|pid| pid != hung),
        "the stopped fusion was not restarted",
    );
    println!(
        "fusion stopped, restarted after {:.2} s",
        stopped_at.elapsed().as_secs_f64()
    );
    let status = terminate(&mut child, "claploc run", WAIT);
    let lines: Vec<String> = lines.iter().collect();
    assert!(status.success(), "claploc run: {status}\n{lines:#?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("clap-local (pid") && l.contains("killed by signal 9 (SIGKILL)")),
        "the death was not reported: {lines:#?}"
    );
    assert!(
        lines.iter().any(
            |l| l.contains(&format!("fusion (pid {hung}) published no health"))
                && l.contains("killed by the watchdog")
        ),
        "the watchdog's kill was not reported: {lines:#?}"
    );
    let stopped: Vec<&str> = lines
        .iter()
        .filter_map(|l| l.strip_prefix("claploc: stopped "))
        .collect();
    let order: Vec<&str> = stopped
        .iter()
        .map(|l| l.split(':').next().unwrap())
        .collect();
    assert_eq!(order, SERVICES, "{lines:#?}");
    assert!(
        stopped
            .iter()
            .all(|l| l.ends_with(": exited with status 0")),
        "every service exits 0 on SIGTERM: {stopped:#?}"
    );
    let nodes = admin::list_nodes(&p).unwrap();
    assert!(nodes.is_empty(), "nodes left: {nodes:?}\n{lines:#?}");
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
