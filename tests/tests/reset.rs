//! `claploc reset` against the real fusion and global-verifier processes
//! under this test's own prefix, fed with odometry by this test process:
//! each reset moves the fused pose (or re-initialises it) and the command
//! exits 0; bad input exits 2 and sends nothing; without fusion the
//! command times out with exit 1.

use claploc_integration_tests::{TestPrefix, workspace_binary};
use claploc_runtime::{Runtime, topics};
use shared_types::{FusedPose, Odometry, Pose2d, odometry_status, pose_status};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);

static SERIAL: Mutex<()> = Mutex::new(());

fn start(name: &str, prefix: &str) -> Child {
    let bin = workspace_binary(&format!("claploc-{name}"));
    assert!(
        bin.exists(),
        "{} is missing: build the workspace first",
        bin.display()
    );
    Command::new(bin)
        .args(["--prefix", prefix])
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap()
}

fn stop(mut children: Vec<Child>) {
    for c in &children {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
    }
    for c in &mut children {
        let deadline = Instant::now() + WAIT;
        let status = loop {
            if let Some(s) = c.try_wait().unwrap() {
                break s;
            }
            assert!(Instant::now() < deadline, "a service did not stop");
            std::thread::sleep(Duration::from_millis(5));
        };
        assert_eq!(status.code(), Some(0), "{status}");
    }
}

fn claploc(args: &[&str]) -> Output {
    let mut cmd = Command::new(workspace_binary("claploc"));
    cmd.env_remove("CARGO");
    cmd.args(args).output().expect("run claploc")
}

/// Odometry of a robot standing still, at 500 Hz, until `stop`.
fn feed_odometry(prefix: String, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let rt = Runtime::with_prefix("robot", &prefix).unwrap();
        let odometry = rt.publisher(&topics::ODOMETRY).unwrap();
        let mut k = 1u64;
        while !stop.load(Ordering::Relaxed) {
            let mut o = Odometry {
                planar: Pose2d::default(),
                status: odometry_status::VALID,
                ..Odometry::default()
            };
            o.orientation[0] = 1.0;
            o.header.stamp_ns = k * 2_000_000;
            odometry.publish(&o).unwrap();
            k += 1;
            std::thread::sleep(Duration::from_millis(2));
        }
    })
}

/// The newest fused pose 50 ms on (odometry flows: fusion publishes at 500 Hz).
fn newest_pose(sub: &claploc_runtime::Subscriber<FusedPose>) -> FusedPose {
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
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = TestPrefix::new("reset_cli");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-reset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    {
        let children = vec![start("global-verifier", &p), start("fusion", &p)];
        let stop_feed = Arc::new(AtomicBool::new(false));
        let feed = feed_odometry(p.clone(), stop_feed.clone());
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
        poses.drain(|_| {}).unwrap();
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
        poses.drain(|_| {}).unwrap();
        let now = newest_pose(&poses);
        assert!(now.status & pose_status::CANDIDATES != 0, "{now:?}");
        assert!(
            (now.pose.x + 3.0).abs() < 0.2 && (now.pose.y.abs() - 3.0).abs() < 0.2,
            "{now:?}"
        );

        // own half: re-initialised
        let out = claploc(&["reset", "--own-half", "--prefix", &p]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out));
        poses.drain(|_| {}).unwrap();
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
        poses.drain(|_| {}).unwrap();
        let now = newest_pose(&poses);
        assert!(now.status & pose_status::NOT_LOCALIZED != 0, "{now:?}");

        // without fusion: no answer, exit 1 (the verifier still runs)
        let mut children = children;
        let fusion = children.pop().unwrap();
        stop(vec![fusion]);
        let out = claploc(&["reset", "--global", "--timeout", "1", "--prefix", &p]);
        assert_eq!(out.status.code(), Some(1), "{}", text(&out));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("no answer from fusion"),
            "{}",
            text(&out)
        );

        stop_feed.store(true, Ordering::Relaxed);
        feed.join().unwrap();
        drop(poses);
        drop(rt);
        stop(children);
    }
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}
