//! The offline CLAP run screens its landmark frames as the live intake does:
//! the detections' confidence reaches `intake.confidence_threshold` (it was
//! dropped offline once, so the threshold did nothing in `localize`).

mod common;

use claploc_offline::Localizer;
use claploc_sim::{SimOptions, TrajectoryKind, generate};
use common::clap_over_records;
use rt_config::Config;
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
