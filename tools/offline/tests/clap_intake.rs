//! The offline CLAP run starts and screens as the live processes do: the
//! detections' confidence reaches `intake.confidence_threshold` (it was
//! dropped offline once, so the threshold did nothing in `localize`), and
//! the camera calibration starts from `calibration.path` as the live
//! clap-local's (it started at the identity offline once).

mod common;

use claploc_offline::{ClapLocalizer, Localizer};
use claploc_sim::{SimOptions, TrajectoryKind, generate};
use common::clap_over_records;
use rt_config::{CalibrationFile, Config};
use scenario::Scenario;

/// The local support at the run's end, with every detection given `confidence`.
fn final_support(s: &Scenario, config: &Config, confidence: f64) -> u32 {
    let mut landmarks = s.landmarks.clone();
    for f in &mut landmarks {
        for o in &mut f.observations {
            o.confidence = Some(confidence);
        }
    }
    let (clap, rows) = clap_over_records(s, config, &landmarks);
    assert!(!rows.is_empty());
    clap.output().local_support
}

#[test]
fn detections_below_the_confidence_threshold_do_not_reach_clap() {
    let s = generate(&SimOptions {
        seed: 3,
        trajectory: TrajectoryKind::C,
        duration: Some(10.0),
        ..SimOptions::default()
    })
    .unwrap();
    let mut config = Config::default();
    config.intake.confidence_threshold = 0.5;
    // confident detections: the local path supports the pose
    assert!(final_support(&s, &config, 0.9) > 0);
    // every detection below the threshold: nothing reaches the local path
    assert_eq!(final_support(&s, &config, 0.2), 0);
    // without a threshold, the same low-confidence detections are used
    config.intake.confidence_threshold = 0.0;
    assert!(final_support(&s, &config, 0.2) > 0);
}

#[test]
fn the_offline_run_starts_from_the_persisted_calibration_as_the_live_node() {
    let dir = std::env::temp_dir().join(format!("claploc-offline-cal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("calibration.toml");
    let mut config = Config::default();
    config.calibration.enabled = true;
    config.calibration.path = file.to_str().unwrap().to_string();
    let applied = |config: &Config| {
        ClapLocalizer::new(config, None)
            .map(|c| c.local_node().calibrator().applied())
            .map_err(|e| e.to_string())
    };
    // before the first live run there is no file: the identity
    assert_eq!(applied(&config), Ok([1.0, 0.0, 0.0, 0.0]));
    CalibrationFile::from_values([[1.025, 0.004], [0.012, 0.003], [0.035, 0.004], [0.5, 0.1]])
        .save(&file)
        .unwrap();
    assert_eq!(applied(&config), Ok([1.025, 0.012, 0.035, 0.5]));
    // read, never written
    let before = std::fs::read_to_string(&file).unwrap();
    let _ = applied(&config);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), before);
    // with the calibration off the file is not read
    config.calibration.enabled = false;
    assert_eq!(applied(&config), Ok([1.0, 0.0, 0.0, 0.0]));
    // a broken file stops the run, naming the file and the key
    config.calibration.enabled = true;
    std::fs::write(&file, "range_scale = 7.0\n").unwrap();
    let e = applied(&config).unwrap_err();
    assert!(
        e.contains("calibration.toml") && e.contains("range_scale"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
