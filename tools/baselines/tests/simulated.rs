//! The baselines on short scenarios from the simulator (`claploc-sim`),
//! scored by the evaluator, through the same offline runner as
//! `claploc localize`.

use claploc_baselines::{Amcl, Ilm, IlmVariant};
use claploc_eval::{Metrics, evaluate};
use claploc_offline::{Localizer, OdometryChoice, odometry_stream, run_rows};
use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise};
use rt_config::Config;
use scenario::Scenario;

fn scenario(outlier_ratio: f64) -> Scenario {
    let opts = SimOptions {
        seed: 3,
        trajectory: TrajectoryKind::Box,
        laps: 1,
        duration: Some(30.0),
        noise: VisionNoise::PaperReal,
        outlier_ratio,
        raw_imu: false,
        ..SimOptions::default()
    };
    claploc_sim::generate(&opts).unwrap()
}

fn score(method: &str, s: &Scenario) -> Metrics {
    let config = Config::default();
    let map = s.header.field.landmark_map();
    let initial = s.header.initial_pose;
    let mut loc: Box<dyn Localizer> = match method {
        "amcl" => Box::new(Amcl::new(&config, &map, initial).unwrap()),
        "ilm" => Box::new(Ilm::new(&config, &map, initial, IlmVariant::Plain).unwrap()),
        _ => Box::new(Ilm::new(&config, &map, initial, IlmVariant::Ransac).unwrap()),
    };
    let (_, odometry) = odometry_stream(s, OdometryChoice::Records, &config.inekf).unwrap();
    let rows = run_rows(
        loc.as_mut(),
        &odometry,
        &s.landmarks,
        config.localize.output_hz,
    )
    .unwrap();
    evaluate(&s.truth, &rows)
}

#[test]
fn every_baseline_tracks_a_simulated_box_walk() {
    let s = scenario(0.0);
    for method in ["amcl", "ilm", "ilm-ransac"] {
        let m = score(method, &s);
        assert!(m.output_hz >= 99.0, "{method}: {} Hz", m.output_hz);
        assert!(m.coverage > 0.99, "{method}: coverage {}", m.coverage);
        // measured (seed 3): aMCL 0.006 m / 0.18 deg / 0 %, ILM 0.018 m /
        // 0.45 deg / 0.07 %, ILM-RANSAC 0.026 m / 0.56 deg / 0.7 %
        assert!(
            m.pos_mae_m < 0.1 && m.heading_mae_deg < 2.0,
            "{method}: {} m, {} deg",
            m.pos_mae_m,
            m.heading_mae_deg
        );
        assert!(m.divergence_pct < 2.0, "{method}: {} %", m.divergence_pct);
    }
}

#[test]
fn with_false_detections_ransac_diverges_less_than_plain_ilm() {
    let s = scenario(1.2);
    let plain = score("ilm", &s);
    let ransac = score("ilm-ransac", &s);
    let amcl = score("amcl", &s);
    // measured (seed 3): ILM 33 %, ILM-RANSAC 0.5 %, aMCL 0 %: the paper's
    // failure mode of ILM, and what RANSAC does against it
    assert!(amcl.divergence_pct < 2.0, "aMCL {} %", amcl.divergence_pct);
    assert!(
        plain.divergence_pct > 10.0,
        "ILM {} %",
        plain.divergence_pct
    );
    assert!(
        ransac.divergence_pct < 2.0,
        "ILM-RANSAC {} %",
        ransac.divergence_pct
    );
    assert!(
        ransac.divergence_pct < plain.divergence_pct,
        "ilm-ransac {} vs ilm {}",
        ransac.divergence_pct,
        plain.divergence_pct
    );
}
