//! The pipeline over real shared memory: the five real service processes
//! (`claploc-intake`, `-inekf`, `-clap-local`, `-global-verifier`,
//! `-fusion`) under this test's own prefix, fed by this test process as the
//! robot (IMU, kinematics, landmark detections, a referee placement), read
//! back as `FusedPose` and `Health`.
//!
//! Needs the service binaries next to this test's directory
//! (`target/<profile>/`): `cargo test --workspace` builds them.
//!
//! The tests run one at a time (they play scenarios in real time on a
//! shared machine); each tears its prefix down and checks nothing is left.

use claploc_integration_tests::{Services, TestPrefix};
use claploc_offline::{ClapLocalizer, OdometryChoice, odometry_stream};
use claploc_runtime::{Publisher, Runtime, Subscriber, topics};
use claploc_sim::{SimOptions, VisionNoise};
use rt_config::Config;
use scenario::{PoseRow, Scenario};
use shared_types::{FusedPose, Health, Pose2d, ResetRequest, pose_status};
use std::collections::HashMap;
use std::process::ExitStatus;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use support::robot::{Robot, imu_message};

mod inputs;
use crate::support;
use inputs::*;

const SERVICES: [&str; 5] = ["intake", "inekf", "clap-local", "global-verifier", "fusion"];
/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn assert_clean_exit(statuses: &[(String, ExitStatus)]) {
    for (name, s) in statuses {
        assert_eq!(s.code(), Some(0), "{name} exited with {s}");
    }
}

/// Waits for a `Health` report of every name that satisfies `ok`; returns
/// the newest report of each.
fn wait_for_health(
    health: &Subscriber<Health>,
    services: &mut Services,
    names: &[&str],
    mut ok: impl FnMut(&Health) -> bool,
) -> HashMap<String, Health> {
    let deadline = Instant::now() + WAIT;
    let mut seen: HashMap<String, Health> = HashMap::new();
    loop {
        health
            .drain(|h| {
                if ok(h) {
                    seen.insert(h.service_name().to_string(), *h);
                }
            })
            .unwrap();
        if names.iter().all(|n| seen.contains_key(*n)) {
            return seen;
        }
        let gone = services.exited();
        assert!(gone.is_empty(), "services exited: {gone:?}");
        assert!(
            Instant::now() < deadline,
            "no matching Health from {:?} in time",
            names
                .iter()
                .filter(|n| !seen.contains_key(**n))
                .collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The last pose of each odometry stamp, as poses CSV rows.
fn rows_of(poses: &[FusedPose]) -> Vec<PoseRow> {
    let mut rows: Vec<PoseRow> = Vec::with_capacity(poses.len());
    for p in poses {
        let row = PoseRow {
            t: p.header.stamp_ns as f64 * 1e-9,
            pose: claploc_geometry::Pose::new(p.pose.x, p.pose.y, p.pose.theta),
            localized: p.status & pose_status::NOT_LOCALIZED == 0,
        };
        match rows.last_mut() {
            Some(last) if last.t == row.t => *last = row,
            _ => rows.push(row),
        }
    }
    rows
}

fn offline_rows(scenario: &Scenario, config: &Config) -> Vec<PoseRow> {
    let (_, odometry) = odometry_stream(scenario, OdometryChoice::Inekf, &config.inekf).unwrap();
    let mut localizer = ClapLocalizer::new(config, scenario.header.initial_pose).unwrap();
    let mut rows = Vec::with_capacity(odometry.len());
    claploc_offline::run(
        &mut localizer,
        &odometry,
        &scenario.landmarks,
        config.localize.output_hz,
        |r| {
            rows.push(PoseRow {
                t: r.t,
                pose: r.out.pose,
                localized: r.out.status & pose_status::NOT_LOCALIZED == 0,
            });
            Ok(())
        },
        |_| {},
    )
    .unwrap();
    rows
}

/// The default box walk with the paper's range-dependent noise, raw IMU
/// and the initial pose in the header.
fn simulated_walk(duration_s: f64) -> Scenario {
    claploc_sim::generate(&SimOptions {
        duration: Some(duration_s),
        noise: VisionNoise::PaperReal,
        raw_imu: true,
        initial_pose: true,
        ..SimOptions::default()
    })
    .unwrap()
}

/// The referee places the robot (`SET_POSE` at stamp 0) and gives fusion
/// time to take it.
fn place(reset: &Publisher<ResetRequest>, pose: &claploc_geometry::Pose) {
    let mut place = ResetRequest::set_pose(Pose2d::from(*pose), [0.0; 3]);
    place.header.stamp_ns = 0;
    reset.publish(&place).unwrap();
    std::thread::sleep(Duration::from_millis(100));
}

#[test]
fn the_five_processes_track_a_simulated_walk_as_well_as_the_offline_run() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = serial();
    const SCENARIO_S: f64 = 20.0;
    let config = Config::default();
    let scenario = simulated_walk(SCENARIO_S);
    let initial = scenario
        .header
        .initial_pose
        .expect("the sim writes the initial pose");
    let offline = claploc_eval::evaluate(&scenario.truth, &offline_rows(&scenario, &config));
    let records = scenario.records();
    let imu_records = scenario.imu.len();

    let prefix = TestPrefix::new("pipeline");
    let (poses, wall_rate_hz) = {
        let mut services = Services::start(&SERVICES, prefix.as_str());
        let rt = Runtime::with_prefix("pipeline-test", prefix.as_str()).unwrap();
        let robot = Robot::new(&rt);
        let reset = rt.publisher(&topics::RESET).unwrap();
        let pose_sub = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        // every service reports from inside its loop: all ports exist
        wait_for_health(&health, &mut services, &SERVICES, |_| true);

        place(&reset, &initial);

        let mut poses: Vec<FusedPose> = Vec::with_capacity(2 * imu_records);
        let start = Instant::now();
        let sent = robot.play(&records, 0.0, f64::INFINITY, start, true, |_| {
            pose_sub.drain(|p| poses.push(*p)).unwrap();
        });
        assert_eq!(sent, imu_records);
        std::thread::sleep(Duration::from_millis(300));
        pose_sub.drain(|p| poses.push(*p)).unwrap();
        let gone = services.exited();
        assert!(gone.is_empty(), "services exited during the run: {gone:?}");
        assert_clean_exit(&services.stop());
        let span = poses.last().unwrap().header.publish_ns - poses[0].header.publish_ns;
        let distinct = rows_of(&poses).len();
        (poses, (distinct - 1) as f64 / (span as f64 * 1e-9))
    };
    let report = prefix.finish();
    assert!(
        report.was_clean(),
        "stale resources after a clean stop: {report:?}"
    );

    let rows = rows_of(&poses);
    let live = claploc_eval::evaluate(&scenario.truth, &rows);
    println!(
        "pipeline: {} poses ({} odometry stamps of {imu_records} IMU samples) at {wall_rate_hz:.1} Hz; \
         position MAE {:.4} m (offline {:.4} m), heading MAE {:.2} deg (offline {:.2} deg), \
         scored {} (offline {})",
        poses.len(),
        rows.len(),
        live.pos_mae_m,
        offline.pos_mae_m,
        live.heading_mae_deg,
        offline.heading_mae_deg,
        live.scored,
        offline.scored
    );
    // a pose for (nearly) every IMU sample: 500 Hz on the scenario's clock
    // (a loaded machine loses a few samples to full subscriber buffers)
    assert!(
        rows.len() as f64 >= 0.9 * imu_records as f64,
        "{} odometry stamps for {imu_records} IMU samples",
        rows.len()
    );
    assert!(
        live.scored as f64 >= 0.9 * offline.scored as f64,
        "localized poses: {} live, {} offline",
        live.scored,
        offline.scored
    );
    assert!(
        (live.pos_mae_m - offline.pos_mae_m).abs() <= 0.05,
        "position MAE {:.4} m live vs {:.4} m offline",
        live.pos_mae_m,
        offline.pos_mae_m
    );
}

#[test]
fn a_stall_during_a_turn_is_recovered_within_two_seconds() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = serial();
    const SCENARIO_S: f64 = 32.0;
    // the VM's own stalls reach 0.4 s, one demo run saw one over 1 s; the
    // 500 Hz buffers hold 2 s. Before the fixes this guards, a 1 s stall
    // of the machine during the turn left the pose 1.0 m / 18.7 deg off
    // (the InEKF applied the backlog's kinematics after the IMU samples of
    // their time) or 0.22 m / 17 deg (with 256-sample buffers: samples lost)
    const STALL: Duration = Duration::from_millis(1000);
    // the default walk turns at 5.0-7.4 s and 24.2-26.7 s (0.6 rad/s)
    let stalls = [(6.0, Stall::Machine), (25.5, Stall::Services)];
    let scenario = simulated_walk(SCENARIO_S);
    for (t, _) in stalls {
        let turning = scenario
            .truth
            .windows(2)
            .filter(|w| (w[0].t - t).abs() < 0.05)
            .any(|w| w[1].pose.heading_error(&w[0].pose) / (w[1].t - w[0].t) > 0.3);
        assert!(turning, "the walk does not turn at {t} s");
    }
    let initial = scenario.header.initial_pose.expect("initial pose");
    let records = scenario.records();

    let prefix = TestPrefix::new("stall");
    let (poses, inekf_rejected) = {
        let mut services = Services::start(&SERVICES, prefix.as_str());
        let rt = Runtime::with_prefix("stall-test", prefix.as_str()).unwrap();
        let robot = Robot::new(&rt);
        let reset = rt.publisher(&topics::RESET).unwrap();
        let pose_sub = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        wait_for_health(&health, &mut services, &SERVICES, |_| true);
        place(&reset, &initial);

        let mut poses: Vec<FusedPose> = Vec::new();
        let mut next = 0;
        let mut stopped_until: Option<Instant> = None;
        let signal_all = |sig: i32| {
            for name in SERVICES {
                services.signal(name, sig);
            }
        };
        let start = Instant::now();
        robot.play(&records, 0.0, f64::INFINITY, start, true, |_| {
            pose_sub.drain(|p| poses.push(*p)).unwrap();
            if let Some(until) = stopped_until
                && Instant::now() >= until
            {
                signal_all(libc::SIGCONT);
                stopped_until = None;
            }
            if next < stalls.len() && start.elapsed().as_secs_f64() >= stalls[next].0 {
                signal_all(libc::SIGSTOP);
                match stalls[next].1 {
                    Stall::Machine => {
                        std::thread::sleep(STALL);
                        signal_all(libc::SIGCONT);
                    }
                    Stall::Services => stopped_until = Some(Instant::now() + STALL),
                }
                next += 1;
            }
        });
        if stopped_until.is_some() {
            signal_all(libc::SIGCONT);
        }
        std::thread::sleep(Duration::from_millis(300));
        pose_sub.drain(|p| poses.push(*p)).unwrap();
        // the backlog of a stall is a burst of kinematics and IMU samples:
        // the kinematics must wait for their IMU samples, none dropped
        // (inekf's HeldQueueFull: the held queue was full)
        let inekf = wait_for_health(&health, &mut services, &["inekf"], |h| h.cycles > 0);
        let gone = services.exited();
        assert!(gone.is_empty(), "services exited during the run: {gone:?}");
        assert_clean_exit(&services.stop());
        (poses, inekf["inekf"].rejected)
    };
    let report = prefix.finish();
    assert!(report.was_clean(), "stale resources: {report:?}");

    let rows = rows_of(&poses);
    let truth = claploc_eval::Truth::new(&scenario.truth);
    let error = |r: &PoseRow| {
        truth
            .at(r.t)
            .map(|p| (p.distance(&r.pose), p.heading_error(&r.pose)))
    };
    println!("inekf rejected by reason: {inekf_rejected:?}");
    for (i, (t, kind)) in stalls.iter().enumerate() {
        let window_end = stalls.get(i + 1).map_or(SCENARIO_S, |s| s.0);
        let mut worst_before = (0.0f64, 0.0f64);
        let mut worst_after = (0.0f64, 0.0f64);
        let mut trace = String::new();
        let mut next_print = t - 0.5;
        for r in rows.iter().filter(|r| r.t >= t - 0.5 && r.t < window_end) {
            let Some((d, h)) = error(r) else { continue };
            if r.t >= next_print {
                trace.push_str(&format!(" {:.2}s:{:.3}m/{:.1}deg", r.t, d, h.to_degrees()));
                next_print += 0.25;
            }
            let w = if r.t >= t + 2.0 {
                &mut worst_after
            } else {
                &mut worst_before
            };
            w.0 = w.0.max(d);
            w.1 = w.1.max(h);
        }
        println!(
            "stall {kind:?} at {t} s: worst error in the 2 s after it {:.3} m / {:.2} deg, then {:.3} m / {:.2} deg;{trace}",
            worst_before.0,
            worst_before.1.to_degrees(),
            worst_after.0,
            worst_after.1.to_degrees()
        );
        // the live run's failure this guards against stayed 0.39 m / 6 deg
        // off 2.5 s after a stall; normal operation peaks near 0.06 m / 2.3 deg
        assert!(
            worst_after.0 <= 0.2 && worst_after.1 <= 4f64.to_radians(),
            "stall {kind:?} at {t} s: still {:.3} m / {:.2} deg off 2 s later",
            worst_after.0,
            worst_after.1.to_degrees()
        );
    }
    // the backlog of a stall is a burst of kinematics and IMU samples: the
    // kinematics wait for their IMU samples, none is dropped (the held
    // queue was full), and no IMU sample is lost (a gap)
    let held_dropped = claploc_inekf::RejectReason::HeldQueueFull.code();
    let gaps = claploc_inekf::RejectReason::ImuGap.code();
    assert_eq!(
        (inekf_rejected[held_dropped], inekf_rejected[gaps]),
        (0, 0),
        "inekf dropped kinematics or saw IMU gaps: {inekf_rejected:?}"
    );
}
