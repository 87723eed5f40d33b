//! A `claploc trace record` killed with SIGKILL mid-recording leaves a
//! recording that reads: real services under this test's own prefix (the
//! intake and fusion, fed by this process: a standing robot's odometry and
//! IMU samples), the recorder as its own process, killed once its file has
//! grown twice (it writes its chunk out every second); then
//!
//! - the file, read with `claploc_trace`, gives the records of every
//!   complete chunk before the cut, and names the cut's byte offset;
//! - `claploc trace info` says it was cut and where;
//! - `claploc trace replay` plays what it holds into the running stack.

use claploc_integration_tests::{Services, StandingOdometry, TestPrefix, claploc_command};
use claploc_runtime::{Runtime, topics};
use claploc_trace::Trace;
use shared_types::names;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(30);

/// IMU samples at 500 Hz from a thread, until dropped.
struct Imu {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Imu {
    fn start(prefix: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let prefix = prefix.to_string();
        let thread = std::thread::spawn(move || {
            let rt = Runtime::with_prefix("imu", &prefix).unwrap();
            let imu = rt.publisher(&topics::IMU).unwrap();
            let mut k = 1;
            while !flag.load(Ordering::Relaxed) {
                imu.publish(&claploc_integration_tests::test_sample(k))
                    .unwrap();
                k += 1;
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Imu {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn size(path: &std::path::Path) -> u64 {
    std::fs::metadata(path).map_or(0, |m| m.len())
}

#[test]
fn a_recorder_killed_with_sigkill_leaves_a_recording_that_reads_and_replays() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("record_kill");
    let p = prefix.as_str().to_string();
    let path = std::env::temp_dir().join(format!("{p}killed.mcap"));
    {
        let services = Services::start(&["intake", "fusion"], &p);
        let odometry = StandingOdometry::start(&p);
        let imu = Imu::start(&p);
        // the stack is up once fusion publishes poses
        let rt = Runtime::with_prefix("record-kill-test", &p).unwrap();
        let poses = rt.subscriber(&topics::POSE).unwrap();
        let deadline = Instant::now() + WAIT;
        while poses.latest().unwrap().is_none() {
            assert!(Instant::now() < deadline, "no pose from fusion");
            std::thread::sleep(Duration::from_millis(20));
        }
        let mut recorder = claploc_command()
            .args([
                "trace",
                "record",
                "--prefix",
                &p,
                "--output",
                path.to_str().unwrap(),
                "--services",
                "imu,odometry,pose,particles,health",
            ])
            .stdout(std::process::Stdio::null())
            .spawn()
            .expect("start claploc trace record");
        // the file grows at each flush (one a second): wait for four after
        // the first, three seconds of data or more, so that the counts below
        // (a second of 500 Hz) hold also when a loaded machine delays the
        // feeders or the recorder loses samples from its buffers
        let deadline = Instant::now() + WAIT;
        let mut sizes = vec![size(&path)];
        while sizes.len() < 6 {
            assert!(
                Instant::now() < deadline,
                "the recording did not grow: {sizes:?}"
            );
            assert!(
                recorder.try_wait().unwrap().is_none(),
                "the recorder exited"
            );
            let s = size(&path);
            if s > *sizes.last().unwrap() {
                sizes.push(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        recorder.kill().expect("SIGKILL to the recorder");
        let status = recorder.wait().unwrap();
        assert_eq!(
            std::os::unix::process::ExitStatusExt::signal(&status),
            Some(libc::SIGKILL),
            "{status}"
        );
        let len = size(&path);
        assert!(len >= *sizes.last().unwrap());

        let t = Trace::load(&path).expect("a killed recorder's file reads");
        let cut = t.cut.clone().expect("the file says it was cut");
        assert!(cut.offset <= len, "{cut} in {len} bytes");
        assert!(cut.what.starts_with("truncated"), "{cut}");
        let count = |name: &str| {
            let i = t.service_index(name).unwrap();
            t.records.iter().filter(|r| r.service == i).count()
        };
        // at least a second of 500 Hz
        assert!(count(names::IMU) >= 400, "{} imu", count(names::IMU));
        assert!(count(names::POSE) >= 400, "{} poses", count(names::POSE));
        assert!(
            count(names::PARTICLES) >= 5,
            "{} particles",
            count(names::PARTICLES)
        );
        assert!(count(names::HEALTH) >= 1);
        // every record decodes as its service's type
        for r in &t.records {
            assert_eq!(
                r.payload.len(),
                t.services[r.service as usize].size as usize
            );
        }

        let info = claploc_command()
            .args(["trace", "info", "--trace", path.to_str().unwrap()])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(info.status.success(), "{text}");
        assert!(
            text.contains(&format!("cut at byte {}", cut.offset)),
            "{text}"
        );

        let replay = claploc_command()
            .args([
                "trace",
                "replay",
                "--trace",
                path.to_str().unwrap(),
                "--prefix",
                &p,
                "--speed",
                "max",
                "--no-set-pose",
            ])
            .output()
            .unwrap();
        let out = format!(
            "{}{}",
            String::from_utf8_lossy(&replay.stdout),
            String::from_utf8_lossy(&replay.stderr)
        );
        assert!(replay.status.success(), "{out}");
        assert!(
            out.contains("warning") && out.contains("cut at byte"),
            "{out}"
        );
        assert!(
            out.contains(&format!("replayed {} messages", count(names::IMU))),
            "{out}"
        );
        drop((imu, odometry, poses, rt));
        for (name, s) in services.stop() {
            assert_eq!(s.code(), Some(0), "{name}: {s}");
        }
    }
    let _ = std::fs::remove_file(&path);
    prefix.finish();
}
