//! Zero heap allocations per step after construction, counted by a global
//! allocator wrapper (this test binary only) on the test's own thread (the
//! test harness allocates on its threads at any time).

use claploc_alloc_count::{CountingAllocator, allocations};
use claploc_baselines::{Amcl, Ilm, IlmVariant};
use claploc_geometry::Pose;
use claploc_offline::Localizer;
use rt_config::Config;
use scenario::Observation;
use shared_types::Label;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn frames(truth: &Pose, map: &rt_config::LandmarkMap) -> Vec<Vec<Observation>> {
    let mut real: Vec<Observation> = map
        .landmarks
        .iter()
        .map(|l| Observation::seen_from(truth, l))
        .filter(|o| o.x > 0.0 && o.x.hypot(o.y) < 7.0)
        .collect();
    real.sort_by(|a, b| a.x.hypot(a.y).total_cmp(&b.x.hypot(b.y)));
    let mut crowded = real.clone();
    for i in 0..30 {
        crowded.push(Observation {
            label: Label::ALL[i % 4],
            x: 0.2 * i as f64,
            y: 1.0 - 0.1 * i as f64,
            confidence: None,
        });
    }
    let bad = vec![Observation {
        label: Label::X,
        x: f64::NAN,
        y: 0.0,
        confidence: None,
    }];
    vec![real, crowded, Vec::new(), bad]
}

#[test]
fn no_allocation_per_step() {
    let config = Config::default();
    let map = config.field_dimensions().unwrap().landmark_map();
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let frames = frames(&truth, &map);
    // the counter sees allocations: construction preallocates
    let before = allocations();
    let probe = Amcl::new(&config, &map, Some(truth)).unwrap();
    assert!(allocations() > before);
    drop(probe);
    let mut localizers: Vec<(&str, Box<dyn Localizer>)> = vec![
        (
            "amcl",
            Box::new(Amcl::new(&config, &map, Some(truth)).unwrap()),
        ),
        (
            "amcl-global",
            Box::new(Amcl::new(&config, &map, None).unwrap()),
        ),
        (
            "ilm",
            Box::new(Ilm::new(&config, &map, Some(truth), IlmVariant::Plain).unwrap()),
        ),
        (
            "ilm-ransac",
            Box::new(Ilm::new(&config, &map, Some(truth), IlmVariant::Ransac).unwrap()),
        ),
        (
            // frames corrected with a calibration file, latency 45 ms
            "amcl-calibrated",
            Box::new(claploc_offline::Calibrated::new(
                Box::new(Amcl::new(&config, &map, Some(truth)).unwrap()),
                &rt_config::CalibrationFile::from_values([
                    [1.03, 0.0],
                    [0.0175, 0.0],
                    [0.045, 0.0],
                    [0.0, 0.0],
                ]),
                &config.calibration,
            )),
        ),
    ];
    for (name, loc) in &mut localizers {
        let before = allocations();
        let mut odometry = Pose::IDENTITY;
        for k in 0..200 {
            odometry = odometry.compose(&Pose::new(0.003, 0.0, 0.001));
            loc.odometry(k as f64 * 0.01, &odometry);
            if k % 3 == 0 {
                loc.landmarks(k as f64 * 0.01, &frames[(k / 3) % frames.len()]);
            }
            std::hint::black_box(loc.output());
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{name} allocated {} times",
            after - before
        );
    }
}
