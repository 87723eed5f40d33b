//! The offline CLAP pipeline after a kidnap within the same half. While
//! the newest frames barely fit the map at the fused pose, the verifier
//! asks its newest `verifier.change_frames` (4) frames where they pile; when
//! that pile is far from the pose and clearly better supported, the older
//! frames, carried by odometry to the old pose, are dropped and the answer
//! comes from the new ones: back 0.11-0.36 s after the put-down (the
//! refilled pool must reach `merge.min_support`). Without that check the
//! pool's turnover decides (the local path loses its support, and the
//! verifier answers on every frame after `verifier.lost_after_frames`
//! frames: 0.33-0.41 s), and with neither, the verifier's 8 Hz schedule
//! (0.55 s).

mod common;

use claploc_sim::{KidnapTarget, SimOptions, TrajectoryKind, VisionNoise, generate};
use common::clap_over_records;
use rt_config::Config;
use scenario::Scenario;

fn recovery(s: &Scenario, config: &Config) -> Option<f64> {
    let (_, rows) = clap_over_records(s, config, &s.landmarks);
    let m = claploc_eval::evaluate(&s.truth, &rows);
    assert_eq!(m.kidnaps, 1);
    m.recovery_s
}

#[test]
fn a_kidnap_is_corrected_from_the_newest_frames() {
    // (seed, false-detection ratio, bound on the recovery): 0.11 / 0.23 /
    // 0.36 s measured. On seed 3 the put-down view gives about 5 hypotheses
    // a frame, so the refilling pool takes 0.15 s to reach
    // `merge.min_support`.
    for (seed, ratio, bound) in [(1, 0.0, 0.15), (1, 1.2, 0.3), (3, 1.2, 0.4)] {
        let s = generate(&SimOptions {
            seed,
            trajectory: TrajectoryKind::Kidnap,
            kidnap_target: KidnapTarget::SameHalf,
            duration: Some(60.0),
            noise: VisionNoise::PaperReal,
            outlier_ratio: ratio,
            raw_imu: false,
            ..SimOptions::default()
        })
        .unwrap();
        let config = claploc_offline::config_for(&Default::default(), &s.header);
        let fast = recovery(&s, &config).expect("recovered");
        assert!(fast < bound, "seed {seed}: recovered after {fast:.2} s");
        // the pool's turnover: 0.33 / 0.36 / 0.41 s
        let mut turnover = config.clone();
        turnover.verifier.change_frames = 0;
        let turnover_s = recovery(&s, &turnover).expect("recovered");
        assert!(
            turnover_s > fast + 0.04,
            "seed {seed}: {turnover_s:.2} s on the pool's turnover, {fast:.2} s"
        );
        // the verifier's schedule alone: 0.55 / 0.55 / 0.55 s
        let mut scheduled = turnover.clone();
        scheduled.verifier.lost_after_frames = 0;
        let slow = recovery(&s, &scheduled).expect("recovered");
        assert!(
            slow > turnover_s,
            "seed {seed}: {slow:.2} s on the schedule, {turnover_s:.2} s"
        );
    }
}
