//! Inputs the pipeline must survive: corrupt frames and samples from a
//! foreign publisher, a subscriber that stops reading, bad JSON Lines on the
//! intake's stdin.

use super::*;
use claploc_integration_tests::{Peer, Services, TestPrefix, field};
use claploc_runtime::{Runtime, topics};
use claploc_sim::SimOptions;
use shared_types::{Landmark, LandmarkFrame, LegKinematics, Odometry};
use std::process::Stdio;
use std::time::{Duration, Instant};

pub(crate) fn frame(stamp_ns: u64, landmarks: &[Landmark]) -> LandmarkFrame {
    let mut f = LandmarkFrame::default();
    f.header.stamp_ns = stamp_ns;
    for l in landmarks {
        f.push(*l);
    }
    f
}

#[test]
fn corrupt_frames_and_samples_from_a_foreign_publisher_are_rejected_and_counted() {
    let _turn = crate::one_module_at_a_time(module_path!());
    use claploc_inekf::RejectReason;
    use intake::Reason;
    let _serial = serial();
    let prefix = TestPrefix::new("hostile");
    {
        let mut services = Services::start(&["intake", "inekf"], prefix.as_str());
        let rt = Runtime::with_prefix("foreign", prefix.as_str()).unwrap();
        let detections = rt.publisher(&topics::DETECTIONS).unwrap();
        let imu = rt.publisher(&topics::IMU).unwrap();
        let kinematics = rt.publisher(&topics::KINEMATICS).unwrap();
        let landmarks = rt.subscriber(&topics::LANDMARKS).unwrap();
        let odometry = rt.subscriber(&topics::ODOMETRY).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        wait_for_health(&health, &mut services, &["intake", "inekf"], |_| true);

        let good = [
            Landmark {
                label: 0,
                confidence: 1.0,
                x: 2.0,
                y: 1.0,
                ..Landmark::default()
            },
            Landmark {
                label: 1,
                confidence: 0.8,
                x: 3.0,
                y: -1.0,
                ..Landmark::default()
            },
        ];
        let mut too_many = frame(1_025_000_000, &good);
        too_many.count = 1000;
        let mut nan = frame(1_050_000_000, &good);
        nan.landmarks[1].y = f64::NAN;
        let backwards = frame(500_000_000, &good);
        for f in [
            frame(1_000_000_000, &good),
            too_many,
            nan,
            backwards,
            frame(1_100_000_000, &good),
        ] {
            detections.publish(&f).unwrap();
            // slower than intake.max_rate_hz: no frame is thinned
            std::thread::sleep(Duration::from_millis(25));
        }

        let (mut frames, mut odo) = (Vec::<LandmarkFrame>::new(), Vec::<Odometry>::new());
        let bad_kinematics = LegKinematics {
            count: 1000,
            ..LegKinematics::default()
        };
        kinematics.publish(&bad_kinematics).unwrap();
        for k in 0..20 {
            let t = 1.0 + k as f64 * 0.002;
            let gyro = if k == 10 {
                [f64::NAN, 0.0, 0.0]
            } else {
                [0.0; 3]
            };
            imu.publish(&imu_message(t, gyro, [0.0, 0.0, 9.81]))
                .unwrap();
            std::thread::sleep(Duration::from_millis(2));
            // read as it comes: more than a subscriber's buffer is sent
            odometry.drain(|o| odo.push(*o)).unwrap();
        }

        let deadline = Instant::now() + WAIT;
        while (frames.len() < 2 || odo.len() < 19) && Instant::now() < deadline {
            landmarks.drain(|f| frames.push(*f)).unwrap();
            odometry.drain(|o| odo.push(*o)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        std::thread::sleep(Duration::from_millis(100));
        landmarks.drain(|f| frames.push(*f)).unwrap();
        odometry.drain(|o| odo.push(*o)).unwrap();
        let stamps: Vec<u64> = frames.iter().map(|f| f.header.stamp_ns).collect();
        assert_eq!(
            stamps,
            vec![1_000_000_000, 1_100_000_000],
            "only the good frames"
        );
        assert!(frames.iter().all(|f| f.landmarks().len() == 2));
        assert_eq!(odo.len(), 19, "every IMU sample but the NaN one");
        assert!(
            odo.iter()
                .all(|o| o.planar.x.is_finite() && o.planar.theta.is_finite())
        );

        let reports = wait_for_health(&health, &mut services, &["intake", "inekf"], |h| {
            let r = &h.rejected;
            match h.service_name() {
                "intake" => {
                    r[Reason::CountOverCapacity.code()] >= 1
                        && r[Reason::NonFinite.code()] >= 1
                        && r[Reason::TimestampBackwards.code()] >= 1
                }
                "inekf" => {
                    r[RejectReason::ImuNonFinite.code()] >= 1
                        && r[RejectReason::TooManyFeet.code()] >= 1
                }
                _ => false,
            }
        });
        let intake_rejected = reports["intake"].rejected;
        assert_eq!(
            intake_rejected[Reason::CountOverCapacity.code()]
                + intake_rejected[Reason::NonFinite.code()]
                + intake_rejected[Reason::TimestampBackwards.code()],
            3,
            "{intake_rejected:?}"
        );
        let gone = services.exited();
        assert!(gone.is_empty(), "a service died of bad input: {gone:?}");
        assert_clean_exit(&services.stop());
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

#[test]
fn a_stopped_subscriber_blocks_no_publisher() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = serial();
    // the readers stand still longer than a 500 Hz buffer holds (1024
    // samples, 2.05 s), so the stopped one must miss samples
    let stop_s = topics::IMU.qos.subscriber_buffer as f64 / 500.0 + 1.0;
    let scenario = claploc_sim::generate(&SimOptions {
        duration: Some(2.0 + stop_s),
        ..SimOptions::default()
    })
    .unwrap();
    let records = scenario.records();
    let prefix = TestPrefix::new("sigstop");
    {
        let names = ["inekf", "clap-local", "fusion"];
        let mut services = Services::start(&names, prefix.as_str());
        let rt = Runtime::with_prefix("robot", prefix.as_str()).unwrap();
        let robot = Robot::new(&rt);
        let pose_sub = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        wait_for_health(&health, &mut services, &names, |_| true);
        let mut imu_reader = Peer::spawn(
            env!("CARGO_BIN_EXE_claploc-test-peer"),
            &[
                "subscribe",
                "--prefix",
                prefix.as_str(),
                "--name",
                "imu-reader",
            ],
        );
        imu_reader.expect("ready");

        // Poses (their odometry stamps, s) received while the records of
        // [from, to) are played; every stamp must come, within a margin for
        // samples a busy machine loses, and none may stall for long: a
        // blocked publisher would leave a gap as long as the stop.
        let start = Instant::now();
        let window = |from: f64, to: f64, what: &str| {
            let mut stamps = Vec::new();
            let sent = robot.play(&records, from, to, start, false, |_| {
                pose_sub
                    .drain(|p| stamps.push(p.header.stamp_ns as f64 * 1e-9))
                    .unwrap();
            });
            std::thread::sleep(Duration::from_millis(50));
            pose_sub
                .drain(|p| stamps.push(p.header.stamp_ns as f64 * 1e-9))
                .unwrap();
            let gap = stamps
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(stamps.first().map_or(to - from, |f| f - from), f64::max);
            println!(
                "{what}: {} poses for {sent} IMU samples, longest gap {gap:.3} s",
                stamps.len()
            );
            assert!(
                stamps.len() * 10 >= sent * 9,
                "{what}: {} poses for {sent} samples",
                stamps.len()
            );
            assert!(gap < 0.25, "{what}: no pose for {gap:.3} s");
        };
        window(0.0, 1.0, "before");

        // clap-local reads odometry and poses; the peer reads the IMU
        services.signal("clap-local", libc::SIGSTOP);
        imu_reader.signal(libc::SIGSTOP);
        window(1.0, 1.0 + stop_s, "two readers stopped");

        services.signal("clap-local", libc::SIGCONT);
        imu_reader.signal(libc::SIGCONT);
        window(1.0 + stop_s, 2.0 + stop_s, "after");
        // the stopped reader runs on: its health comes again
        health.drain(|_| {}).unwrap();
        wait_for_health(&health, &mut services, &["clap-local"], |_| true);

        imu_reader.signal(libc::SIGTERM);
        let line = imu_reader.expect("summary");
        // it missed what was sent while it stood still, and nobody waited for it
        let (received, drops) = (field(&line, "received"), field(&line, "drops"));
        assert!(received > 0 && drops > 0, "{line}");
        assert!(imu_reader.wait().success());
        let gone = services.exited();
        assert!(gone.is_empty(), "{gone:?}");
        assert_clean_exit(&services.stop());
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

#[test]
fn intake_plays_json_lines_from_stdin_and_counts_the_bad_ones() {
    let _turn = crate::one_module_at_a_time(module_path!());
    use std::io::Write;
    let _serial = serial();
    let prefix = TestPrefix::new("stdin");
    {
        let rt = Runtime::with_prefix("bench", prefix.as_str()).unwrap();
        let landmarks = rt.subscriber(&topics::LANDMARKS).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        let mut services = Services::start(&[], prefix.as_str());
        let mut stdin = services
            .spawn("intake", prefix.as_str(), &["--stdin"], Stdio::piped())
            .stdin
            .take()
            .expect("piped stdin");
        wait_for_health(&health, &mut services, &["intake"], |_| true);
        let lines = [
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"adult-size"}"#,
            r#"{"type":"landmarks","t":0.0,"observations":[{"label":"L","x":3.0,"y":0.0},{"label":"X","x":1.0,"y":1.0}]}"#,
            r#"{"type":"imu","t":0.002,"gyro":[0,0,0],"accel":[0,0,9.81]}"#,
            "this is not JSON",
            r#"{"type":"landmarks","t":0.05,"observations":[{"label":"Q","x":1.0,"y":0.0}]}"#,
            r#"{"type":"landmarks","t":0.05,"observations":[{"label":"G","x":4.0,"y":1.0,"confidence":0.7}]}"#,
            r#"{"type":"landmarks","t":0.1,"observations":[]}"#,
        ];
        for line in lines {
            writeln!(stdin, "{line}").unwrap();
        }
        stdin.flush().unwrap();
        drop(stdin); // the end of the stream ends the adapter, not the service

        let deadline = Instant::now() + WAIT;
        let mut frames: Vec<LandmarkFrame> = Vec::new();
        while frames.len() < 3 && Instant::now() < deadline {
            landmarks.drain(|f| frames.push(*f)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let stamps: Vec<u64> = frames.iter().map(|f| f.header.stamp_ns).collect();
        assert_eq!(stamps, vec![0, 50_000_000, 100_000_000]);
        let first: Vec<(u8, f64)> = frames[0]
            .landmarks()
            .iter()
            .map(|l| (l.label, l.x))
            .collect();
        assert_eq!(first, vec![(2, 1.0), (0, 3.0)], "closest first");
        assert_eq!(frames[1].landmarks()[0].confidence, 0.7);
        assert_eq!(frames[2].count, 0);
        wait_for_health(&health, &mut services, &["intake"], |h| {
            h.rejected[intake::Reason::BadRecord.code()] == 2
        });
        let gone = services.exited();
        assert!(gone.is_empty(), "{gone:?}");
        assert_clean_exit(&services.stop());
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

/// How the machine stalls in [`a_stall_during_a_turn_is_recovered_within_two_seconds`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stall {
    /// Everything stops (the robot's drivers and all five services: a VM or
    /// a host that deschedules the whole machine); afterwards the robot
    /// delivers its backlog at once.
    Machine,
    /// The five services stop (SIGSTOP) while the robot keeps publishing in
    /// real time into their buffers.
    Services,
}
