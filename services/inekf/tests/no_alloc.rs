//! No heap allocation per step: after construction and a warm-up, many IMU
//! propagations, kinematic corrections, touchdowns, lift-offs, rejections and
//! odometry readouts allocate nothing (counted by a global allocator).

use claploc_alloc_count::{CountingAllocator, allocations_in};
use claploc_inekf::{FootMeasurement, ImuHold, Inekf};
use rt_config::{InekfConfig, Valid};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn feet(k: usize) -> [FootMeasurement; 2] {
    // Alternate stance every 100 steps with 10 steps of double support.
    let phase = k % 200;
    let left = phase < 110;
    let right = !(10..100).contains(&phase);
    let s = (k as f64 * 0.01).sin();
    [
        FootMeasurement {
            id: 0,
            contact: left,
            pos: [0.02 * s, 0.1, -0.6],
            cov: None,
        },
        FootMeasurement {
            id: 1,
            contact: right,
            pos: [-0.02 * s, -0.1, -0.6],
            cov: Some([1e-5, 1e-5, 2e-5]),
        },
    ]
}

fn step(f: &mut Inekf, k: usize) -> f64 {
    let t = k as f64 * 0.002;
    let s = (k as f64 * 0.01).sin();
    let _ = f.imu(
        t,
        [0.01 * s, -0.02 * s, 0.1],
        [0.05 * s, 0.02, 9.81 + 0.1 * s],
    );
    let _ = f.kinematics(t, &feet(k));
    if k.is_multiple_of(97) {
        // Rejections are counted without allocating.
        let _ = f.imu(t, [0.0; 3], [0.0; 3]);
        let _ = f.imu(t + 0.001, [f64::NAN; 3], [0.0; 3]);
    }
    let o = f.odometry();
    o.planar.x + o.planar_cov[0]
}

#[test]
fn steps_do_not_allocate() {
    let mut f = Inekf::new(
        &Valid::new(InekfConfig::default()).unwrap(),
        ImuHold::Previous,
    );
    let mut sink = 0.0;
    for k in 0..500 {
        sink += step(&mut f, k);
    }
    let ((), n) = allocations_in(|| {
        for k in 500..20_500 {
            sink += step(&mut f, k);
        }
    });
    assert!(sink.is_finite());
    assert!(f.counters().total() > 0, "the loop exercised rejections");
    assert_eq!(n, 0, "{n} allocations in 20000 steps");
}
