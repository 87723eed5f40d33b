//! IMU and kinematics over UDP: a real `claploc-intake` with a UDP socket
//! takes a walking controller's samples (binary and JSON, as a C++ program
//! would send them, `tools/c/claploc.h`), publishes them on `claploc/imu`
//! and `claploc/kinematics`, and the real `claploc-inekf` turns them into
//! odometry; hostile samples are rejected, counted in the intake's health
//! by reason, and publish nothing.

use claploc_integration_tests::{Services, TestPrefix};
use claploc_runtime::{Runtime, topics};
use intake::Reason;
use intake::udp::{encode_imu_binary, encode_kinematics_binary};
use shared_types::{Foot, Health, LegKinematics, odometry_status};
use std::net::UdpSocket;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);
const SAMPLES: u64 = 200;

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

fn standing(t_ns: u64) -> LegKinematics {
    LegKinematics::new(
        t_ns,
        [0.1, -0.1]
            .into_iter()
            .enumerate()
            .map(|(i, y)| Foot::new(i as u8, true, [0.0, y, -0.7], None)),
    )
}

#[test]
fn imu_and_kinematics_over_udp_become_odometry_and_bad_ones_are_counted() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("udpsensors");
    let p = prefix.as_str().to_string();
    let port = free_port();
    let config = std::env::temp_dir().join(format!("{p}udp.toml"));
    std::fs::write(
        &config,
        format!("[intake]\nudp_bind = \"127.0.0.1:{port}\"\nudp_allow = [\"127.0.0.1/32\"]\n"),
    )
    .unwrap();
    {
        let mut services = Services::start(&["inekf"], &p);
        services.spawn(
            "intake",
            &p,
            &["--config", config.to_str().unwrap()],
            Stdio::null(),
        );
        let rt = Runtime::with_prefix("udp-sensors-test", &p).unwrap();
        let imu = rt.subscriber(&topics::IMU).unwrap();
        let kinematics = rt.subscriber(&topics::KINEMATICS).unwrap();
        let odometry = rt.subscriber(&topics::ODOMETRY).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        // the intake is up once it reports its health
        let deadline = Instant::now() + WAIT;
        loop {
            let mut up = false;
            health
                .drain(|h| up |= h.service_name() == "intake")
                .unwrap();
            if up {
                break;
            }
            assert!(services.exited().is_empty(), "{:?}", services.exited());
            assert!(Instant::now() < deadline, "the intake did not start");
            std::thread::sleep(Duration::from_millis(10));
        }
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let send = |b: &[u8]| {
            tx.send_to(b, ("127.0.0.1", port)).unwrap();
        };
        // hostile samples first: none is published
        let good = encode_imu_binary(0.001, &[0.0; 3], &[0.0, 0.0, 9.81]);
        send(&good[..40]); // short
        let mut nan = good.clone();
        nan[16..24].copy_from_slice(&f64::NAN.to_le_bytes());
        send(&nan);
        let mut dup = encode_kinematics_binary(&standing(1_000_000));
        dup[16 + 56] = 0; // both feet id 0
        send(&dup);
        let mut five = encode_kinematics_binary(&standing(1_000_000));
        five[6] = 5;
        send(&five);
        send(br#"{"type":"imu","t":0.001,"gyro":[0,0,0]}"#); // no accel
        // a standing robot at 500 Hz: binary IMU, kinematics alternating
        // binary and JSON
        let mut sent_kinematics = 0;
        for k in 1..=SAMPLES {
            let t = k as f64 * 0.002;
            send(&encode_imu_binary(t, &[0.0, 0.0, 0.01], &[0.0, 0.0, 9.81]));
            if k % 2 == 0 {
                send(&encode_kinematics_binary(&standing(k * 2_000_000)));
            } else {
                send(format!(
                    r#"{{"type":"kinematics","t":{t},"feet":[{{"id":0,"contact":true,"pos":[0,0.1,-0.7]}},{{"id":1,"contact":true,"pos":[0,-0.1,-0.7]}}]}}"#
                ).as_bytes());
            }
            sent_kinematics += 1;
            // the robot's rate
            std::thread::sleep(Duration::from_millis(2));
        }
        // UDP may lose datagrams in the kernel when the intake is starved
        // of the CPU (a loaded test machine): read until all came or
        // nothing came for a while, then check every one that came
        let (mut imus, mut kins, mut odos) = (Vec::new(), Vec::new(), Vec::new());
        let deadline = Instant::now() + WAIT;
        let mut quiet_since = Instant::now();
        while (imus.len() as u64) < SAMPLES
            || kins.len() < sent_kinematics
            || (odos.len() as u64) < SAMPLES - 1
        {
            let before = imus.len() + kins.len() + odos.len();
            imu.drain(|m| imus.push(*m)).unwrap();
            kinematics.drain(|m| kins.push(*m)).unwrap();
            odometry.drain(|m| odos.push(*m)).unwrap();
            assert!(services.exited().is_empty(), "{:?}", services.exited());
            if imus.len() + kins.len() + odos.len() > before {
                quiet_since = Instant::now();
            } else if quiet_since.elapsed() > Duration::from_secs(2) {
                break;
            }
            assert!(Instant::now() < deadline, "still arriving after {WAIT:?}");
            std::thread::sleep(Duration::from_millis(5));
        }
        eprintln!(
            "{} of {SAMPLES} IMU samples, {} of {sent_kinematics} kinematics, {} odometry",
            imus.len(),
            kins.len(),
            odos.len()
        );
        assert!(
            imus.len() as u64 >= SAMPLES / 2,
            "{} IMU samples",
            imus.len()
        );
        assert!(
            kins.len() >= sent_kinematics / 2,
            "{} kinematics",
            kins.len()
        );
        let on_grid = |stamp: u64| {
            stamp.is_multiple_of(2_000_000) && (1..=SAMPLES).contains(&(stamp / 2_000_000))
        };
        for w in imus.windows(2) {
            assert!(w[0].header.stamp_ns < w[1].header.stamp_ns, "in order");
        }
        for m in &imus {
            assert!(on_grid(m.header.stamp_ns), "{m:?}: only the good ones");
            assert_eq!((m.gyro, m.accel), ([0.0, 0.0, 0.01], [0.0, 0.0, 9.81]));
            assert!(m.header.origin_ns > 0 && m.header.origin_ns <= m.header.publish_ns);
        }
        for m in &kins {
            assert!(on_grid(m.header.stamp_ns), "{m:?}");
            let want = standing(m.header.stamp_ns);
            assert_eq!((m.count, m.feet), (2, want.feet));
        }
        // both forms came through: binary at even k, JSON at odd k
        let k_of = |m: &LegKinematics| m.header.stamp_ns / 2_000_000;
        assert!(kins.iter().any(|m| k_of(m) % 2 == 0) && kins.iter().any(|m| k_of(m) % 2 == 1));
        // the InEKF's odometry of the UDP samples, carrying their origin
        let last = odos.last().unwrap();
        assert!(last.status & odometry_status::VALID != 0, "{last:?}");
        assert_eq!(last.header.stamp_ns, imus.last().unwrap().header.stamp_ns);
        assert!(
            imus.iter()
                .any(|m| m.header.origin_ns == last.header.origin_ns)
        );
        assert!(last.position.iter().all(|x| x.abs() < 0.05), "{last:?}");

        // the intake counted the hostile ones by reason
        let mut want = [0u64; shared_types::MAX_REJECT_REASONS];
        want[Reason::UdpMalformed.code()] = 1;
        want[Reason::NonFinite.code()] = 1;
        want[Reason::BadRecord.code()] = 2;
        want[Reason::CountOverCapacity.code()] = 1;
        let deadline = Instant::now() + WAIT;
        loop {
            let mut h: Option<Health> = None;
            health
                .drain(|x| {
                    if x.service_name() == "intake" {
                        h = Some(*x)
                    }
                })
                .unwrap();
            if h.is_some_and(|h| h.rejected == want) {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "rejections: {:?}",
                h.map(|h| h.rejected)
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        drop((imu, kinematics, odometry, health, rt));
        for (name, s) in services.stop() {
            assert_eq!(s.code(), Some(0), "{name} exited with {s}");
        }
    }
    let _ = std::fs::remove_file(&config);
    prefix.finish();
}
