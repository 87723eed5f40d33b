//! The offline CLAP pipeline next to a neighbouring field (the robustness
//! experiment's x trajectory with the neighbouring field in view at 120 %
//! false detections): looking over the touchline, the neighbour's features
//! with ours make consistent wrong piles, and without the foreign gates
//! (`clap.area_margin_m`, `clap.foreign_gate`) the verifier resets to one.

mod common;

use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise, generate};
use common::clap_over_records;
use rt_config::Config;
use scenario::Scenario;

fn divergence(s: &Scenario, config: &Config) -> f64 {
    let (_, rows) = clap_over_records(s, config, &s.landmarks);
    claploc_eval::evaluate(&s.truth, &rows).divergence_pct
}

#[test]
fn a_neighbouring_field_in_view_is_not_taken_for_ours() {
    // the first 40 s of the experiment's scenario (seed 1): at 32 s the
    // robot looks at the neighbouring field
    let s = generate(&SimOptions {
        seed: 1,
        trajectory: TrajectoryKind::X,
        duration: Some(40.0),
        noise: VisionNoise::PaperReal,
        outlier_ratio: 1.2,
        neighbour_field: true,
        raw_imu: false,
        ..SimOptions::default()
    })
    .unwrap();
    let config = claploc_offline::config_for(&Default::default(), &s.header);
    assert_eq!(divergence(&s, &config), 0.0, "with the foreign gates");
    // the scenario does exercise them: without, a wrong pile wins a reset
    let mut ungated = config.clone();
    ungated.clap.foreign_gate = false;
    ungated.clap.area_margin_m = 1e3;
    let d = divergence(&s, &ungated);
    assert!(
        d > 1.0,
        "without the gates {d:.2} % diverged: the scenario no longer shows the failure, pick another seed"
    );
}
