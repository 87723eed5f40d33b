//! The offline CLAP pipeline after a kidnap within the same half. By
//! default the pool's turnover decides: the old pile, carried by odometry,
//! holds the 20-frame pool until it has turned over, and the local path
//! loses its support, so the verifier answers on every frame after
//! `verifier.lost_after_frames` frames (0.33-0.41 s); on the verifier's 8 Hz
//! schedule alone it takes 0.55 s. With the stale-pool check on
//! (`verifier.change_frames = 4`, the setting for a camera that measures
//! range) the verifier asks its newest 4 frames on every pooled frame where
//! they pile; when that pile is far from the pose and clearly better
//! supported, the older frames are dropped and the answer comes from the
//! new ones: back 0.11-0.36 s after the put-down (the refilled pool must
//! reach `merge.min_support`). (Where spurious local
//! estimates near the old pose keep appearing, the lost rule does not
//! fire: seeds 2 and 4 of these walks recover equally fast without it.)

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
        let turnover = claploc_offline::config_for(&Default::default(), &s.header);
        let mut stale_check = turnover.clone();
        stale_check.verifier.change_frames = 4;
        let fast = recovery(&s, &stale_check).expect("recovered");
        assert!(fast < bound, "seed {seed}: recovered after {fast:.2} s");
        // the default, the pool's turnover: 0.33 / 0.36 / 0.41 s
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
