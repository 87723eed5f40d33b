//! The live run: the robot played in real time, one line per second.

use super::feed::{Feed, Published};
use super::observe::{Observed, Outputs};
use super::source::RobotSource;
use super::summary::Summary;
use super::{Args, TICK, stats};
use crate::pace::sleep_to_next_tick;
use claploc_geometry::Pose;
use claploc_launcher::{POLL_PERIOD, Supervisor};
use claploc_runtime::shutdown;
use scenario::{Record, TimedPose};
use shared_types::pose_status;
use std::time::{Duration, Instant};

pub(super) fn run_live(
    a: &Args,
    source: &mut RobotSource,
    sup: &mut Supervisor,
    feed: &Feed,
    out: &Outputs,
) -> Result<Summary, String> {
    let Outputs {
        poses,
        landmarks,
        locals,
        health,
        calibration,
    } = out;
    let mut obs = Observed::new();
    let names: Vec<String> = sup.children().map(|(n, _)| n.to_string()).collect();
    for (name, pid) in sup.children() {
        obs.usage.entry(name.to_string()).or_default().sample(pid);
    }
    let demo_ticks0 = stats::cpu_ticks(std::process::id()).unwrap_or(0);
    let end_s = (a.duration * a.speed).min(source.length_s);
    let start = Instant::now();
    let mut next_tick = start;
    let mut next_poll = start;
    let mut next_line = start + Duration::from_secs(1);
    let mut publish_error: Option<String> = None;
    let mut events = Vec::new();
    let mut interrupted = false;
    loop {
        if shutdown::requested().is_some() {
            interrupted = true;
            break;
        }
        let now = Instant::now();
        let t = now.duration_since(start).as_secs_f64() * a.speed;
        source.robot.advance_to(t.min(end_s), &mut |r| {
            match feed.publish(r) {
                Ok(Published::Imu(origin)) => obs.origins.imu(origin),
                Ok(Published::Detections(origin)) => obs.origins.frame(origin),
                Ok(_) => {}
                Err(e) => {
                    publish_error.get_or_insert_with(|| e.to_string());
                }
            }
            if let Record::Truth { t, pose } = r {
                obs.truth.push(TimedPose { t: *t, pose: *pose });
            }
        });
        if let Some(e) = publish_error.take() {
            // a full or broken service: say it, keep the demo going
            eprintln!("claploc demo: publish: {e}");
        }
        // upstream first: a pose reflecting a frame needs its estimate noted
        let _ = locals.drain(|e| {
            if e.valid == 1 {
                obs.origins.estimated(e.header.origin_ns);
            }
        });
        let _ = poses.drain(|p| obs.pose(p));
        let _ = landmarks.drain(|_| obs.frames_this_second += 1);
        let _ = calibration.drain(|c| obs.calibration = Some(*c));
        let _ = health.drain(|h| {
            obs.health
                .entry(h.service_name().to_string())
                .or_default()
                .update(h)
        });
        if now >= next_poll {
            next_poll += POLL_PERIOD;
            sup.poll(now, &mut events).map_err(|e| e.to_string())?;
            for e in events.drain(..) {
                println!("  ! {e}");
                obs.events.push(e.to_string());
            }
        }
        if now >= next_line {
            next_line += Duration::from_secs(1);
            for (name, pid) in sup.children() {
                obs.usage.entry(name.to_string()).or_default().sample(pid);
            }
            println!("{}", live_line(&mut obs, t.min(end_s)));
        }
        if t >= end_s || source.robot.finished() {
            break;
        }
        sleep_to_next_tick(&mut next_tick, TICK);
    }
    // the last poses of the last samples
    std::thread::sleep(Duration::from_millis(50));
    let _ = poses.drain(|p| obs.pose(p));
    let _ = calibration.drain(|c| obs.calibration = Some(*c));
    let _ = health.drain(|h| {
        obs.health
            .entry(h.service_name().to_string())
            .or_default()
            .update(h)
    });
    for (name, pid) in sup.children() {
        obs.usage.entry(name.to_string()).or_default().sample(pid);
    }
    for n in &names {
        obs.usage.entry(n.clone()).or_default();
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok(Summary {
        observed: obs,
        elapsed_s: elapsed,
        scenario_end_s: elapsed * a.speed,
        cpu_wall_s: elapsed,
        demo_ticks: stats::cpu_ticks(std::process::id())
            .unwrap_or(0)
            .saturating_sub(demo_ticks0),
        interrupted,
    })
}

pub(super) fn ms(ns: u64) -> f64 {
    ns as f64 * 1e-6
}

pub(super) fn status_text(status: u32) -> String {
    pose_status::names(status).collect::<Vec<_>>().join(",")
}

pub(super) fn live_line(obs: &mut Observed, t: f64) -> String {
    let rates = format!(
        "pose {:>3} Hz  landmarks {:>2} Hz",
        obs.poses_this_second, obs.frames_this_second
    );
    let lat = |p: stats::Percentiles| {
        if p.count == 0 {
            "   -   ".to_string()
        } else {
            format!("{:.2} ms", ms(p.p50))
        }
    };
    let latency = format!(
        "p50 lm->pose {}  imu->pose {}",
        lat(obs.second_landmark.percentiles()),
        lat(obs.second_imu.percentiles())
    );
    let stalls = stall_notes(
        &mut obs.liveness,
        obs.health
            .iter()
            .map(|(n, h)| (n.as_str(), h.reports, h.cycles)),
    );
    let stalls = if stalls.is_empty() {
        String::new()
    } else {
        format!("  ! {}", stalls.join("; "))
    };
    obs.poses_this_second = 0;
    obs.frames_this_second = 0;
    obs.second_imu.clear();
    obs.second_landmark.clear();
    let Some(p) = obs.last_pose else {
        return format!("t {t:5.1} s  no pose yet  {rates}  {latency}{stalls}");
    };
    let pose_t = shared_types::stamp::seconds(p.header.stamp_ns);
    let err = claploc_eval::Truth::new(&obs.truth)
        .at(pose_t)
        .map(|truth| {
            let est = Pose::new(p.pose.x, p.pose.y, p.pose.theta);
            format!(
                "err {:.3} m {:4.1} deg",
                est.distance(&truth),
                est.heading_error(&truth).to_degrees()
            )
        })
        .unwrap_or_else(|| "err   -".to_string());
    format!(
        "t {t:5.1} s  pose ({:6.2}, {:6.2}, {:6.1} deg)  {err}  {rates}  {latency}  resets {}  [{}]{stalls}",
        p.pose.x,
        p.pose.y,
        p.pose.theta.to_degrees(),
        p.resets,
        status_text(p.status)
    )
}

/// What the services' health says of the last second, for the live line:
/// a service whose reports stopped for two lines or more ("no health for
/// N s": its loop is blocked, or it is down), or whose reports came but
/// whose cycle count did not move ("no cycles": its loop runs but nothing
/// woke it). `now` is each service's reports and cycles so far; `seen`
/// keeps them between lines.
pub(super) fn stall_notes<'a>(
    seen: &mut std::collections::BTreeMap<String, (u64, u64, u32)>,
    now: impl Iterator<Item = (&'a str, u64, u64)>,
) -> Vec<String> {
    let mut notes = Vec::new();
    for (name, reports, cycles) in now {
        let Some(last) = seen.get_mut(name) else {
            seen.insert(name.to_string(), (reports, cycles, 0));
            continue;
        };
        if reports == last.0 {
            last.2 += 1;
            if last.2 >= 2 {
                notes.push(format!("{name}: no health for {} s", last.2));
            }
        } else {
            if cycles == last.1 {
                notes.push(format!("{name}: no cycles"));
            }
            *last = (reports, cycles, 0);
        }
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::stall_notes;
    use std::collections::BTreeMap;

    #[test]
    fn a_silent_or_idle_service_is_named_on_the_live_line() {
        let mut seen = BTreeMap::new();
        let mut line = |v: &[(&'static str, u64, u64)]| stall_notes(&mut seen, v.iter().copied());
        // the first line only takes note
        assert!(line(&[("fusion", 1, 500), ("inekf", 1, 500)]).is_empty());
        // both report and cycle
        assert!(line(&[("fusion", 2, 1000), ("inekf", 2, 1000)]).is_empty());
        // fusion reports but does not cycle; inekf misses one report
        assert_eq!(
            line(&[("fusion", 3, 1000), ("inekf", 2, 1000)]),
            ["fusion: no cycles"]
        );
        // inekf silent for a second line in a row
        assert_eq!(
            line(&[("fusion", 4, 1500), ("inekf", 2, 1000)]),
            ["inekf: no health for 2 s"]
        );
        // back: nothing to say
        assert!(line(&[("fusion", 5, 2000), ("inekf", 3, 1500)]).is_empty());
    }
}
