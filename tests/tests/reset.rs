//! `claploc reset` against the real fusion and global-verifier processes
//! under this test's own prefix, fed with odometry by this test process:
//! each reset moves the fused pose (or re-initialises it) and the command
//! exits 0; bad input exits 2 and sends nothing; without fusion the
//! command times out with exit 1.

use claploc_integration_tests::{Processes, StandingOdometry, TestPrefix, claploc_command};
use claploc_runtime::{Runtime, Subscriber, topics};
use shared_types::{FusedPose, pose_status};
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
    let prefix = TestPrefix::new("reset_cli");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-reset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    {
        let mut services = Processes::default();
        services.service("global-verifier", &p);
        services.service("fusion", &p);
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
        services.stop_one("fusion");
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
        services.stop();
    }
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}
