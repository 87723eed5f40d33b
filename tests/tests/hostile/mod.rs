//! The bad-input suite: hostile inputs at every door of the system, each
//! with the rejection it must be counted under or the error message it must
//! produce.
//!
//! * UDP datagrams through the pure decoder (and the sender/size check);
//! * landmark frames as a vision process could publish them into
//!   `claploc/detections`, through the pure validator;
//! * a few of both through a real socket and real shared memory into a
//!   running `claploc-intake` (own iceoryx2 prefix), checked on its
//!   `Health` counters, with a good frame still coming out behind them;
//! * scenario files (the strict reader's messages) and config files
//!   (`rt_config` errors naming the key).

use claploc_integration_tests::{TestPrefix, workspace_binary};
use claploc_runtime::{Runtime, topics};
use intake::FrameValidator;
use intake::Reason;
use intake::udp::encode_binary;
use rt_config::Config;
use shared_types::{Health, LandmarkFrame};
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod cases;
use cases::*;
/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);
const MS: u64 = 1_000_000;

#[test]
fn hostile_frames_in_shared_memory_are_rejected_with_their_reason() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let config = Config::default();
    for (name, f, code) in hostile_frames() {
        let mut v = FrameValidator::new(&config);
        let mut out = LandmarkFrame::default();
        v.validate(&frame(1_000 * MS, &good()), 1_000 * MS, &mut out)
            .unwrap();
        assert_eq!(v.validate(&f, 1_020 * MS, &mut out), Err(code), "{name}");
        // the stream goes on after the rejection
        assert!(
            v.validate(&frame(1_040 * MS, &good()), 1_040 * MS, &mut out)
                .is_ok(),
            "{name}: the next good frame"
        );
    }
    // dropped detections, not rejected frames
    let mut v = FrameValidator::new(&config);
    let mut out = LandmarkFrame::default();
    let a = v
        .validate(
            &frame(
                MS,
                &[
                    lm(77, 1.0, 1.0, 1.0),
                    lm(0, 1.0, 100.0, 0.0),
                    lm(2, 1.0, 1.0, 0.0),
                ],
            ),
            MS,
            &mut out,
        )
        .unwrap();
    assert_eq!(a.dropped[Reason::UnknownLabel.code()], 1);
    assert_eq!(a.dropped[Reason::BeyondRange.code()], 1);
    assert_eq!(out.count, 1);
}

#[test]
fn hostile_scenario_files_are_refused_with_a_message_naming_the_line() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let header =
        r#"{"type":"header","format":"claploc-scenario","version":1,"field":"adult-size"}"#;
    let good = r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,9.81]}"#;
    let cases: &[(&str, &str)] = &[
        ("", "header"),
        ("\u{0}\u{1}\u{2}", "bad JSON"),
        (
            r#"{"type":"imu","t":0,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            "header",
        ),
        (
            r#"{"type":"header","format":"other","version":1,"field":"adult-size"}"#,
            "format",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":99,"field":"adult-size"}"#,
            "version",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"moon"}"#,
            "moon",
        ),
    ];
    for (text, needle) in cases {
        let e = scenario::Scenario::from_reader(text.as_bytes(), "bad.jsonl").unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("bad.jsonl") && m.contains(needle),
            "{text:?}: {m}"
        );
    }
    let body: &[(&str, &str)] = &[
        ("{not json", "bad JSON"),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,NaN]}"#,
            "bad JSON",
        ),
        (
            r#"{"type":"imu","t":0.5,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            "time goes backwards",
        ),
        (
            r#"{"type":"imu","t":"x","gyro":[0,0,0],"accel":[0,0,0]}"#,
            "expected a number",
        ),
        (
            r#"{"type":"imu","t":2,"gyro":[0,0],"accel":[0,0,0]}"#,
            "expected 3 numbers",
        ),
        (
            r#"{"type":"landmarks","t":2,"observations":[{"label":"Y","x":1,"y":1}]}"#,
            "unknown label",
        ),
        (
            r#"{"type":"landmarks","t":2,"observations":[{"label":"L","y":1}]}"#,
            "missing key `x`",
        ),
        (
            r#"{"type":"landmarks","t":2,"observations":[{"label":"L","x":1,"y":1,"confidence":9}]}"#,
            "outside [0, 1]",
        ),
        (
            r#"{"type":"landmarks","t":2}"#,
            "missing key `observations`",
        ),
        (r#"{"type":"teleport","t":2}"#, "teleport"),
    ];
    for (line, needle) in body {
        let text = format!("{header}\n{good}\n{line}\n");
        let e = scenario::Scenario::from_reader(text.as_bytes(), "bad.jsonl").unwrap_err();
        let m = e.to_string();
        assert_eq!(e.line, 3, "{line}: {m}");
        assert!(
            m.contains("bad.jsonl:3") && m.contains(needle),
            "{line}: {m}"
        );
    }
}

#[test]
fn hostile_config_files_are_refused_with_the_key_named() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let cases: &[(&str, &str)] = &[
        ("[intake\nmax_rate_hz = 1", "invalid table header"),
        ("[intake]\nmax_rate_hz = \"fast\"\n", "max_rate_hz"),
        ("[intake]\nmax_rate_hz = nan\n", "intake.max_rate_hz"),
        ("[intake]\nmax_rate_hz = inf\n", "intake.max_rate_hz"),
        ("[intake]\nmax_rate_hz = -3.0\n", "intake.max_rate_hz"),
        (
            "[intake]\nconfidence_threshold = 2.0\n",
            "intake.confidence_threshold",
        ),
        ("[intake]\nudp_bind = \"0.0.0.0\"\n", "intake.udp_bind"),
        ("[intake]\nudp_bind = \"999.1.1.1:80\"\n", "intake.udp_bind"),
        (
            "[intake]\nudp_allow = [\"10.0.0.0/40\"]\n",
            "intake.udp_allow",
        ),
        ("[intake]\nudp_allow = \"10.0.0.1\"\n", "udp_allow"),
        (
            "[intake]\nudp_max_datagram = 1000000\n",
            "intake.udp_max_datagram",
        ),
        ("[intake.camera]\nroll = 9.0\n", "intake.camera.roll"),
        ("[intake.camera]\ntranslation = [0.0, 0.0]\n", "translation"),
        ("[intake]\nsecret_backdoor = true\n", "unknown field"),
        ("[nonsense]\nx = 1\n", "unknown field"),
        ("[runtime]\nprefix = \"../../etc\"\n", "runtime.prefix"),
    ];
    for (text, needle) in cases {
        let e = Config::from_toml_str(text, None)
            .map(|_| ())
            .expect_err(text)
            .to_string();
        assert!(e.contains(needle), "{text:?}: {e:?} lacks {needle:?}");
    }
    // a file's errors name the file
    let path = std::env::temp_dir().join(format!("claploc-hostile-{}.toml", std::process::id()));
    std::fs::write(&path, "[intake]\nudp_max_datagram = 10\n").unwrap();
    let e = Config::load(&path).unwrap_err().to_string();
    std::fs::remove_file(&path).unwrap();
    assert!(
        e.contains(&path.display().to_string()) && e.contains("intake.udp_max_datagram"),
        "{e}"
    );
}

/// A UDP port free at the moment.
fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

#[test]
fn a_running_intake_counts_hostile_datagrams_and_frames_and_keeps_publishing() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("hostileproc");
    let port = free_port();
    let config_path = std::env::temp_dir().join(format!("{}intake.toml", prefix.as_str()));
    std::fs::write(
        &config_path,
        format!(
            "[intake]\nmax_rate_hz = 1000.0\nudp_bind = \"127.0.0.1:{port}\"\n\
             udp_allow = [\"127.0.0.1/32\"]\nudp_max_datagram = 2048\n"
        ),
    )
    .unwrap();
    let bin = workspace_binary("claploc-intake");
    assert!(
        bin.exists(),
        "{} missing: build the workspace first",
        bin.display()
    );
    let mut child = Command::new(&bin)
        .args(["--prefix", prefix.as_str(), "--config"])
        .arg(&config_path)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start claploc-intake");
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let rt = Runtime::with_prefix("hostile", prefix.as_str()).unwrap();
        let detections = rt.publisher(&topics::DETECTIONS).unwrap();
        let landmarks = rt.subscriber(&topics::LANDMARKS).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        let newest = |want: &dyn Fn(&Health) -> bool| {
            let deadline = Instant::now() + WAIT;
            let mut last = None;
            loop {
                health
                    .drain(|h| {
                        if h.service_name() == "intake" {
                            last = Some(*h);
                        }
                    })
                    .unwrap();
                if let Some(h) = last.filter(|h| want(h)) {
                    return h;
                }
                assert!(
                    Instant::now() < deadline,
                    "no matching intake Health in time; last {:?}",
                    last.map(|h| h.rejected)
                );
                std::thread::sleep(Duration::from_millis(10));
            }
        };
        newest(&|_| true);
        assert_private(prefix.as_str());

        let to = format!("127.0.0.1:{port}");
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        // a sender outside the allow list (another loopback address)
        let stranger = UdpSocket::bind("127.0.0.2:0").unwrap();
        let pause = || std::thread::sleep(Duration::from_millis(5));
        let send = |b: &[u8]| {
            tx.send_to(b, &to).unwrap();
            pause();
        };
        send(br#"{"camera_t":1.0,"observations":[{"label":"L","x":1,"y":1}]}"#);
        send(b"\x00\x01 garbage");
        send(&[b' '; 3000]);
        send(br#"{"camera_t":1.01}"#);
        send(&binary(|b| b[4] = 7));
        send(&binary(|b| {
            b[8..16].copy_from_slice(&f64::NAN.to_le_bytes())
        }));
        send(br#"{"camera_t":0.5,"observations":[]}"#);
        send(br#"{"camera_t":500.0,"observations":[]}"#);
        send(&observations(40).into_bytes());
        stranger
            .send_to(br#"{"camera_t":2.0,"observations":[]}"#, &to)
            .unwrap();
        pause();
        // shared memory: bad counts, NaN, time going backwards
        let mut over = frame(1_000 * MS, &good());
        over.count = 5000;
        let mut nan = frame(1_010 * MS, &good());
        nan.landmarks[0].x = f64::NAN;
        for f in [
            frame(1_000 * MS, &good()),
            over,
            nan,
            frame(990 * MS, &good()),
            frame(1_030 * MS, &good()),
        ] {
            detections.publish(&f).unwrap();
            pause();
        }
        send(&encode_binary(1.05, &[lm(3, 0.9, 4.0, 0.5)]));

        let mut want = [0u64; shared_types::MAX_REJECT_REASONS];
        want[Reason::UdpMalformed.code()] = 2;
        want[Reason::UdpOversize.code()] = 1;
        want[Reason::BadRecord.code()] = 1;
        want[Reason::NonFinite.code()] = 2;
        want[Reason::TimestampBackwards.code()] = 2;
        want[Reason::TimestampFuture.code()] = 1;
        want[Reason::CountOverCapacity.code()] = 2;
        want[Reason::UdpNotAllowed.code()] = 1;
        let h = newest(&|h| h.rejected == want);
        assert_eq!(h.rejected, want);

        // the good ones came out: 2 by UDP, 2 by shared memory
        let mut out = Vec::new();
        let deadline = Instant::now() + WAIT;
        while out.len() < 4 && Instant::now() < deadline {
            landmarks.drain(|f| out.push(*f)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let mut stamps: Vec<u64> = out.iter().map(|f| f.header.stamp_ns).collect();
        stamps.sort_unstable();
        assert_eq!(
            stamps,
            vec![1_000 * MS, 1_000 * MS, 1_030 * MS, 1_050 * MS],
            "{out:?}"
        );
    }));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().expect("wait for claploc-intake");
    let _ = std::fs::remove_file(&config_path);
    if let Err(p) = result {
        std::panic::resume_unwind(p);
    }
    assert_eq!(
        status.code(),
        Some(0),
        "claploc-intake exited with {status}"
    );
    prefix.finish();
}

/// No shared-memory file of the prefix is writable by group or others,
/// except iceoryx2's own 16-byte global management segment (created 0666
/// by iceoryx2 0.10; README "Deploying on the robot").
fn assert_private(prefix: &str) {
    use std::os::unix::fs::PermissionsExt;
    let mut seen = 0;
    for entry in std::fs::read_dir("/dev/shm").unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().to_string_lossy().to_string();
        if !name.starts_with(prefix) || name.ends_with("global_mgmt") {
            continue;
        }
        let mode = entry.metadata().unwrap().permissions().mode();
        assert_eq!(mode & 0o022, 0, "{name} is writable by others: {mode:o}");
        seen += 1;
    }
    assert!(seen > 0, "no shared-memory files of {prefix} found");
}
