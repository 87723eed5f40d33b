//! The camera calibration's live half: `claploc-clap-local` under this
//! test's own prefix reads `calibration.path` at start, publishes the
//! calibration on `claploc/calibration` after its frames, writes the file
//! back on SIGTERM, and refuses to start on a broken file.
//!
//! Needs the service binaries next to this test's directory
//! (`target/<profile>/`): `cargo test --workspace` builds them.

use claploc_integration_tests::{Services, TestPrefix};
use claploc_runtime::{Runtime, topics};
use rt_config::CalibrationFile;
use shared_types::{Landmark, LandmarkFrame, calibration_status};
use std::process::Stdio;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);

static SERIAL: Mutex<()> = Mutex::new(());

/// A fresh directory of this test's own.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("claploc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn config(dir: &std::path::Path, file: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("claploc.toml");
    std::fs::write(
        &path,
        format!(
            "[calibration]\nenabled = true\npath = \"{}\"\n",
            file.display()
        ),
    )
    .unwrap();
    path
}

fn frame(seq: u64) -> LandmarkFrame {
    let mut f = LandmarkFrame::default();
    f.header.seq = seq;
    f.header.stamp_ns = 1_000_000_000 + seq * 25_000_000;
    for (i, (x, y)) in [(2.0, 1.0), (3.0, -1.0), (4.0, 0.5)]
        .into_iter()
        .enumerate()
    {
        f.landmarks[i] = Landmark {
            label: i as u8,
            confidence: 1.0,
            x,
            y,
            ..Landmark::default()
        };
    }
    f.count = 3;
    f
}

#[test]
fn the_persisted_calibration_is_read_published_and_written_back() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("calibration");
    let file = dir.join("calibration.toml");
    let stored =
        CalibrationFile::from_values([[1.025, 0.004], [0.012, 0.003], [0.035, 0.004], [0.0, 1.0]]);
    stored.save(&file).unwrap();
    let cfg = config(&dir, &file);
    let prefix = TestPrefix::new("calibration");
    {
        let mut services = Services::start(&[], prefix.as_str());
        services.spawn(
            "clap-local",
            prefix.as_str(),
            &["--config", cfg.to_str().unwrap()],
            Stdio::null(),
        );
        let rt = Runtime::with_prefix("calibration-test", prefix.as_str()).unwrap();
        let landmarks = rt.publisher(&topics::LANDMARKS).unwrap();
        let calibration = rt.subscriber(&topics::CALIBRATION).unwrap();
        let deadline = Instant::now() + WAIT;
        let mut seq = 0;
        let got = loop {
            seq += 1;
            landmarks.publish(&frame(seq)).unwrap();
            let mut got = None;
            calibration.drain(|c| got = Some(*c)).unwrap();
            if let Some(c) = got {
                break c;
            }
            let gone = services.exited();
            assert!(gone.is_empty(), "clap-local exited: {gone:?}");
            assert!(Instant::now() < deadline, "no calibration message in time");
            std::thread::sleep(Duration::from_millis(25));
        };
        // the file's values are applied (nothing confirmed a pose to learn from)
        assert_eq!(got.applied, [1.025, 0.012, 0.035, 0.0], "{got:?}");
        assert_ne!(got.status & calibration_status::ENABLED, 0);
        assert_ne!(got.status & calibration_status::FROZEN, 0);
        assert_eq!(got.frames_used, 0);
        std::fs::remove_file(&file).unwrap();
        let status = services.stop_one("clap-local");
        assert!(status.success(), "{status}");
        // written back on the clean exit: the same values
        let back = CalibrationFile::load(&file)
            .unwrap()
            .expect("written on exit");
        let v = back.values(1.0);
        assert_eq!([v[0][0], v[1][0], v[2][0]], [1.025, 0.012, 0.035]);
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_broken_calibration_file_stops_the_start_naming_it() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("calibration-bad");
    let file = dir.join("calibration.toml");
    std::fs::write(&file, "range_scale = 7.0\n").unwrap();
    let cfg = config(&dir, &file);
    let prefix = TestPrefix::new("calibration-bad");
    let out = std::process::Command::new(claploc_integration_tests::workspace_binary(
        "claploc-clap-local",
    ))
    .args([
        "--prefix",
        prefix.as_str(),
        "--config",
        cfg.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("calibration.toml"), "{stderr}");
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
