//! The replay side of a soak: its own thread and node.

use crate::cmd::trace::Replayer;
use claploc_launcher::POLL_PERIOD;
use claploc_runtime::{Runtime, shutdown};
use claploc_trace::Trace;
use std::time::{Duration, Instant};

/// What the replay thread reports once its publishers are up.
pub(super) struct ReplaySetup {
    pub(super) stamp_period_ns: u64,
    pub(super) start_pose: Option<(&'static str, shared_types::Pose2d)>,
}

/// What the replay thread did: messages sent, failed, loops started, and
/// the schedule slips (total shift, times) when it fell behind.
pub(super) type ReplayResult = Result<(u64, u64, u64, (Duration, u64)), String>;

/// The replay side of a soak, on its own thread with its own node (ports
/// are not `Send`): it only publishes, like a sensor driver, so the
/// latencies it starts are not delayed by the soak's reading and reporting.
/// Everything the replay thread gets.
pub(super) struct ReplayJob {
    pub(super) trace: Trace,
    /// The trace's name in errors.
    pub(super) name: String,
    pub(super) prefix: String,
    pub(super) speed: f64,
    /// When to stop at the latest.
    pub(super) end: Instant,
    pub(super) stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The loop being played.
    pub(super) current_loop: std::sync::Arc<std::sync::atomic::AtomicU64>,
    pub(super) setup: std::sync::mpsc::Sender<Result<ReplaySetup, String>>,
}

pub(super) fn spawn_replay(job: ReplayJob) -> std::thread::JoinHandle<ReplayResult> {
    let ReplayJob {
        trace,
        name,
        prefix,
        speed,
        end,
        stop,
        current_loop,
        setup,
    } = job;
    use std::sync::atomic::Ordering;
    std::thread::spawn(move || {
        let made = Runtime::with_prefix("soak-replay", &prefix)
            .map_err(|e| e.to_string())
            .and_then(|rt| Replayer::new(&rt, trace, &name, true).map(|r| (rt, r)));
        let (_rt, replayer) = match made {
            Ok(x) => x,
            Err(e) => {
                let _ = setup.send(Err(e.clone()));
                return Err(e);
            }
        };
        // the services are up once they read the replayed inputs
        let deadline = Instant::now() + Duration::from_secs(20);
        while replayer.readers() == 0 {
            if stop.load(Ordering::Relaxed) || shutdown::requested().is_some() {
                let e = "interrupted before the services were up".to_string();
                let _ = setup.send(Err(e.clone()));
                return Err(e);
            }
            if Instant::now() >= deadline {
                let e = format!(
                    "no service read the replayed inputs under prefix {prefix:?} within 20 s"
                );
                let _ = setup.send(Err(e.clone()));
                return Err(e);
            }
            std::thread::sleep(POLL_PERIOD);
        }
        let _ = setup.send(Ok(ReplaySetup {
            stamp_period_ns: replayer.stamp_period_ns,
            start_pose: replayer.start_pose(),
        }));
        let start = Instant::now();
        let (mut sent, mut failed, mut k) = (0u64, 0u64, 0u64);
        loop {
            current_loop.store(k, Ordering::Relaxed);
            let (s, f, stopped) = replayer.play(k, Some(speed), start, &mut || {
                !stop.load(Ordering::Relaxed) && Instant::now() < end
            });
            sent += s;
            failed += f;
            if stopped || Instant::now() >= end || stop.load(Ordering::Relaxed) {
                return Ok((sent, failed, k + 1, replayer.slips()));
            }
            k += 1;
        }
    })
}
