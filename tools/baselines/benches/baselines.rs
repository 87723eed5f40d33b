//! One aMCL filter update (predict + weight + resample) at the default
//! particle count, and one ILM / ILM-RANSAC frame, on a frame of 7
//! landmarks seen from a pose in the own half (3 of them false detections
//! for the RANSAC case).

use claploc_baselines::{Amcl, Ilm, IlmVariant};
use claploc_geometry::Pose;
use claploc_offline::Localizer;
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use rt_config::{Config, LandmarkMap};
use scenario::Observation;

fn frame(map: &LandmarkMap, truth: &Pose, false_detections: &[(f64, f64)]) -> Vec<Observation> {
    let mut v: Vec<Observation> = map
        .landmarks
        .iter()
        .map(|l| Observation::seen_from(truth, l))
        .filter(|o| o.x > 0.0 && o.x.hypot(o.y) < 6.0)
        .collect();
    v.sort_by(|a, b| a.x.hypot(a.y).total_cmp(&b.x.hypot(b.y)));
    v.truncate(7 - false_detections.len());
    for (i, (x, y)) in false_detections.iter().enumerate() {
        v.push(Observation {
            label: shared_types::Label::ALL[i % 4],
            x: *x,
            y: *y,
            confidence: None,
        });
    }
    v
}

fn benches(c: &mut Criterion) {
    let config = Config::default();
    let map = config.field_dimensions().unwrap().landmark_map();
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let clean = frame(&map, &truth, &[]);
    let noisy = frame(&map, &truth, &[(1.3, 0.4), (2.2, -1.7), (3.1, 2.0)]);

    let mut amcl = Amcl::new(&config, &map, Some(truth)).unwrap();
    let mut odo = Pose::IDENTITY;
    c.bench_function("amcl_update_500_particles_7_landmarks", |b| {
        b.iter(|| {
            odo = odo.compose(&Pose::new(0.01, 0.0, 0.001));
            amcl.odometry(0.0, &odo);
            amcl.landmarks(0.0, black_box(&clean));
            black_box(amcl.output())
        })
    });

    for (name, variant, obs) in [
        ("ilm_frame_7_landmarks", IlmVariant::Plain, &clean),
        (
            "ilm_ransac_frame_4_plus_3_false",
            IlmVariant::Ransac,
            &noisy,
        ),
    ] {
        let mut ilm = Ilm::new(&config, &map, Some(truth), variant).unwrap();
        c.bench_function(name, |b| {
            b.iter(|| {
                ilm.landmarks(0.0, black_box(obs));
                black_box(ilm.output())
            })
        });
    }
}

criterion_group!(baselines, benches);
criterion_main!(baselines);
