//! Speed of the InEKF (criterion; targets from the issue, not asserted):
//! one IMU propagation plus one kinematic correction with two feet in
//! contact (target: median < 5 us), and a 300 s, 500 Hz simulated walk
//! filtered offline (target: < 0.5 s).

use claploc_inekf::{FootMeasurement, ImuHold, Inekf, run_scenario};
use claploc_sim::{SimOptions, TrajectoryKind};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use rt_config::{InekfConfig, Valid};
use std::time::Duration;

fn step_two_feet(c: &mut Criterion) {
    let mut f = Inekf::new(
        &Valid::new(InekfConfig::default()).unwrap(),
        ImuHold::Previous,
    );
    let feet = |k: u64| {
        let s = (k as f64 * 0.01).sin();
        [
            FootMeasurement {
                id: 0,
                contact: true,
                pos: [0.02 * s, 0.1, -0.75],
                cov: Some([9e-6; 3]),
            },
            FootMeasurement {
                id: 1,
                contact: true,
                pos: [-0.02 * s, -0.1, -0.75],
                cov: Some([9e-6; 3]),
            },
        ]
    };
    let mut k = 0u64;
    let mut step = |f: &mut Inekf| {
        k += 1;
        let t = k as f64 * 0.002;
        let s = (k as f64 * 0.01).sin();
        let imu = f.imu(t, [0.01 * s, -0.02 * s, 0.1], [0.05 * s, 0.02, 9.81]);
        let kin = f.kinematics(t, &feet(k));
        (imu.is_ok(), kin.is_ok())
    };
    for _ in 0..1000 {
        step(&mut f);
    }
    assert_eq!(f.contact_count(), 2);
    c.bench_function("propagate + correct, 2 feet in contact", |b| {
        b.iter(|| black_box(step(&mut f)))
    });
    let mut g = f.clone();
    c.bench_function("propagate only, 2 feet in contact", |b| {
        b.iter(|| black_box(g.propagate(&[0.01, -0.02, 0.1], &[0.05, 0.02, 9.81], 0.002)))
    });
    let mut h = f.clone();
    let mut t = h.time();
    c.bench_function("correct only, 2 feet in contact", |b| {
        b.iter(|| {
            t += 0.002;
            black_box(h.kinematics(t, &feet(7)))
        })
    });
}

fn offline_300s(c: &mut Criterion) {
    let s = claploc_sim::generate(&SimOptions {
        trajectory: TrajectoryKind::Tour,
        duration: Some(300.0),
        ..SimOptions::default()
    })
    .unwrap();
    assert!(s.imu.len() >= 150_000, "{} IMU samples", s.imu.len());
    let cfg = InekfConfig::default();
    let mut g = c.benchmark_group("offline");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("300 s scenario at 500 Hz", |b| {
        b.iter(|| {
            let mut x = 0.0;
            let summary = run_scenario(&s, &cfg, ImuHold::Previous, None, |_, f| {
                x += f.position().x;
            })
            .unwrap();
            black_box((x, summary))
        })
    });
    g.finish();
}

criterion_group!(benches, step_two_feet, offline_300s);
criterion_main!(benches);
