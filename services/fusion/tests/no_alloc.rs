//! A fusion step allocates nothing (counting allocator).

use claploc_alloc_count::{CountingAllocator, allocations};
use claploc_geometry::Pose;
use claploc_geometry::frame::{Motion, OdometryPose};
use fusion::{Measurement, ParticleFilter};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn fusion_steps_do_not_allocate() {
    let mut f = ParticleFilter::new(&rt_config::FusionConfig::default());
    f.reset(&Pose::new(0.0, 0.0, 0.0), None);
    let m = Measurement {
        pose: Pose::new(0.1, 0.0, 0.0),
        cov: [0.001, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.001],
        support: 20,
    };
    let before = allocations();
    let mut o = OdometryPose::origin();
    for k in 0..500 {
        o = o * Motion::new(0.001, 0.0, 0.001);
        f.predict(k as f64 * 0.002, &o);
        if k % 12 == 0 {
            f.update(&m);
        }
        if k == 250 {
            f.widen_heading();
            f.reset(&Pose::new(1.0, 1.0, 1.0), None);
        }
        let _ = f.estimate();
    }
    assert_eq!(allocations() - before, 0);
    assert!(f.resamples() > 0, "resampling was exercised");
}

#[test]
fn node_steps_with_the_particles_subsample_do_not_allocate() {
    use shared_types::{Odometry, Pose2d, odometry_status};
    let config = rt_config::Config::default();
    let mut n = fusion::FusionNode::new(&config, Some(Pose::IDENTITY));
    let odometry = |k: u64| {
        let mut o = Odometry {
            planar: Pose2d {
                x: k as f64 * 0.001,
                y: 0.0,
                theta: 0.0,
            },
            status: odometry_status::VALID,
            ..Odometry::default()
        };
        o.header.stamp_ns = (k + 1) * 2_000_000;
        o
    };
    // the first sample outside the count (the history's first entry)
    assert!(n.odometry(&odometry(0)));
    let before = allocations();
    let mut given = 0;
    for k in 1..500 {
        assert!(n.odometry(&odometry(k)));
        if let Some(p) = n.particles_due() {
            given += p.samples().len();
        }
    }
    assert_eq!(allocations() - before, 0);
    assert!(given > 0, "particles were given");
}
