//! The offline CLAP pipeline after a kidnap within the same half: when the
//! local path loses its support (no estimate for `verifier.lost_after_frames`
//! frames), the verifier answers on every frame, and the pose is back as
//! soon as the verifier's pool has turned over, not on the verifier's next
//! scheduled runs. (Where spurious local estimates near the old pose keep
//! appearing, the schedule decides: seeds 2 and 4 of these 60 s walks
//! recover equally fast either way, 0.60 and 0.73 s.)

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
fn a_kidnap_is_corrected_once_the_pool_has_turned_over() {
    for (seed, ratio) in [(1, 0.0), (1, 1.2), (3, 1.2)] {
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
        // the 20-frame pool (0.5 s) holds the old pile for about 0.35 s
        assert!(fast < 0.7, "seed {seed}: recovered after {fast:.2} s");
        // on the verifier's schedule alone it takes longer (0.55 / 0.55 /
        // 0.55 s; 0.33 / 0.42 / 0.40 s with it)
        let mut scheduled = config.clone();
        scheduled.verifier.lost_after_frames = 0;
        let slow = recovery(&s, &scheduled).expect("recovered");
        assert!(
            slow > fast,
            "seed {seed}: {slow:.2} s on the schedule, {fast:.2} s"
        );
    }
}
