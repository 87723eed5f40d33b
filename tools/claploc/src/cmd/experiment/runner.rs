//! Running methods on in-memory scenarios, and a deterministic parallel map
//! over jobs (each job is a pure function of its inputs, so the results do
//! not depend on the schedule).

use crate::methods::{self, Method};
use claploc_eval::Metrics;
use claploc_offline::{OdometryChoice, OdometrySample};
use rt_config::Config;
use scenario::{PoseRow, Scenario, TimedPose};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Tracks kept for plots are thinned to one pose per this many seconds.
pub const TRACK_PERIOD_S: f64 = 0.1;

/// The scores of one method on one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodRun {
    /// The method.
    pub method: Method,
    /// The evaluator's scores.
    pub metrics: Metrics,
    /// The localized poses, thinned to [`TRACK_PERIOD_S`], when asked for.
    pub track: Option<Vec<TimedPose>>,
}

/// The odometry stream of an in-memory scenario: its odometry records.
pub fn record_odometry(s: &Scenario) -> Result<Vec<OdometrySample>, String> {
    claploc_offline::odometry_stream(s, OdometryChoice::Records, &Config::default().inekf)
        .map(|(_, o)| o)
}

/// Poses thinned to one per `period` s (the first of each period).
pub fn thin(rows: &[PoseRow], period: f64) -> Vec<TimedPose> {
    let mut out = Vec::with_capacity(rows.len() / 8 + 1);
    let mut next = f64::NEG_INFINITY;
    for r in rows.iter().filter(|r| r.localized) {
        if r.t >= next {
            out.push(TimedPose {
                t: r.t,
                pose: r.pose,
            });
            next = r.t + period;
        }
    }
    out
}

/// Runs `method` (configured by `config`) over `scenario` through the offline
/// runner, as `claploc localize` does, and scores it against the truth.
pub fn run_method(
    method: Method,
    config: &Config,
    scenario: &Scenario,
    odometry: &[OdometrySample],
    keep_track: bool,
) -> Result<MethodRun, String> {
    let mut localizer = methods::build(method, config, &scenario.header)?;
    let rows = claploc_offline::run_rows(
        localizer.as_mut(),
        odometry,
        &scenario.landmarks,
        config.localize.output_hz,
    )
    .map_err(|e| format!("{}: {e}", method.name()))?;
    Ok(MethodRun {
        method,
        metrics: claploc_eval::evaluate(&scenario.truth, &rows),
        track: keep_track.then(|| thin(&rows, TRACK_PERIOD_S)),
    })
}

/// Minutes covered by the scenario's truth (for rates per minute).
pub fn truth_minutes(s: &Scenario) -> f64 {
    match (s.truth.first(), s.truth.last()) {
        (Some(a), Some(b)) if b.t > a.t => (b.t - a.t) / 60.0,
        _ => 0.0,
    }
}

/// `f` applied to every job on `threads` worker threads; the results in job
/// order. The first error (lowest job index among those that ran) stops
/// the workers from starting new jobs and is returned.
pub fn parallel_map<J: Sync, R: Send>(
    jobs: &[J],
    threads: usize,
    f: impl Fn(&J) -> Result<R, String> + Sync,
) -> Result<Vec<R>, String> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let slots: Mutex<Vec<Option<Result<R, String>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| {
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let r = f(job);
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    // a poisoned lock means another worker panicked: the
                    // scope re-raises that panic, so this slot no longer matters
                    if let Ok(mut s) = slots.lock() {
                        s[i] = Some(r);
                    }
                }
            });
        }
    });
    let slots = slots
        .into_inner()
        .map_err(|_| "a worker thread panicked".to_string())?;
    let mut out = Vec::with_capacity(jobs.len());
    for (i, s) in slots.into_iter().enumerate() {
        match s {
            Some(Ok(r)) => out.push(r),
            Some(Err(e)) => return Err(e),
            None => return Err(format!("job {i} did not run (an earlier job failed)")),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use claploc_geometry::Pose;

    #[test]
    fn parallel_map_keeps_job_order_for_any_thread_count() {
        let jobs: Vec<u64> = (0..37).collect();
        for threads in [1, 2, 5, 100] {
            let r = parallel_map(&jobs, threads, |&j| Ok(j * j)).unwrap();
            assert_eq!(r, jobs.iter().map(|j| j * j).collect::<Vec<_>>());
        }
        assert!(
            parallel_map(&Vec::<u8>::new(), 2, |_| Ok(()))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn parallel_map_reports_a_failing_job() {
        let jobs: Vec<u32> = (0..10).collect();
        let e = parallel_map(&jobs, 1, |&j| {
            if j == 3 {
                Err(format!("job {j} broke"))
            } else {
                Ok(j)
            }
        })
        .unwrap_err();
        assert_eq!(e, "job 3 broke");
    }

    #[test]
    fn thinning_keeps_one_localized_pose_per_period() {
        let rows: Vec<PoseRow> = (0..100)
            .map(|i| PoseRow {
                t: f64::from(i) * 0.01,
                pose: Pose::new(f64::from(i), 0.0, 0.0),
                localized: i >= 5,
            })
            .collect();
        let t = thin(&rows, 0.1);
        assert_eq!(t.first().map(|p| p.pose.x), Some(5.0));
        assert_eq!(t.len(), 10);
        assert!(t.windows(2).all(|w| w[1].t - w[0].t >= 0.1 - 1e-9));
    }
}
