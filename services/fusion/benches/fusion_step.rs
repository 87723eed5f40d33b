//! Fusion step: predict with one odometry increment + update with one local
//! estimate, at the configured particle count.

use claploc_geometry::Pose;
use claploc_geometry::frame::{Motion, OdometryPose};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use fusion::{Measurement, ParticleFilter};

fn bench(c: &mut Criterion) {
    let cfg = rt_config::FusionConfig::default();
    let mut f = ParticleFilter::new(&cfg);
    f.reset(&Pose::new(3.0, 1.0, 0.2), None);
    let mut odo = OdometryPose::origin();
    let mut t = 0.0;
    f.predict(t, &odo);
    let m = Measurement {
        pose: Pose::new(3.0, 1.0, 0.2),
        cov: [0.001, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0003],
        support: 20,
    };
    c.bench_function(
        &format!("fusion_predict_update_{}_particles", cfg.particles),
        |b| {
            b.iter(|| {
                t += 0.002;
                odo = odo * Motion::from_pose(Pose::new(0.0006, 0.0, 0.0004));
                f.predict(t, black_box(&odo));
                f.update(black_box(&m));
                black_box(f.estimate())
            })
        },
    );
    c.bench_function(
        &format!("fusion_predict_only_{}_particles", cfg.particles),
        |b| {
            b.iter(|| {
                t += 0.002;
                odo = odo * Motion::from_pose(Pose::new(0.0006, 0.0, 0.0004));
                f.predict(t, black_box(&odo));
                black_box(f.estimate())
            })
        },
    );
    // the merge stage as the fusion process drives it: one odometry sample
    // (the learned odometry scale's correction, the prediction) and one
    // local estimate (the update, the scale's span bookkeeping)
    let config = rt_config::Config::default();
    let mut stage = fusion::FusionStage::new(&config, Some(Pose::new(3.0, 1.0, 0.2)));
    let mut odo = OdometryPose::origin();
    let mut t = 0.0;
    let mut x = 3.0;
    c.bench_function(
        &format!(
            "fusion_stage_odometry_local_{}_particles",
            config.fusion.particles
        ),
        |b| {
            b.iter(|| {
                t += 0.025;
                x += 0.0075;
                odo = odo * Motion::from_pose(Pose::new(0.0078, 0.0, 0.0));
                stage.odometry(t, black_box(&odo), false);
                let m = Measurement {
                    pose: Pose::new(x, 1.0, 0.2),
                    ..m
                };
                stage.local(t, black_box(&m));
                black_box(stage.output())
            })
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
