//! A verifier step and the stale-pool check allocate nothing after
//! construction (counting allocator).

use clap_local::{ClapLocal, RawObservation};
use claploc_alloc_count::{CountingAllocator, allocations};
use claploc_geometry::Pose;
use global_verifier::{KMeansVerifier, Prior};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn verifier_step_does_not_allocate() {
    let cfg = rt_config::Config::default();
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let mut ver = KMeansVerifier::new(&cfg).unwrap();
    let truth = Pose::new(-3.0, 1.0, 0.5);
    let obs: Vec<RawObservation> = clap
        .map()
        .iter()
        .take(7)
        .map(|l| RawObservation::seen_from(&truth, l))
        .collect();
    clap.set_observations(obs.iter().copied());
    clap.generate();
    let hyps: Vec<(Pose, f64)> = clap
        .hypotheses()
        .iter()
        .map(|h| (h.pose, h.weight))
        .collect();
    for _ in 0..25 {
        ver.push_frame(&Pose::IDENTITY, hyps.iter().copied());
    }
    let _ = ver.step(&Pose::IDENTITY, Prior::OwnHalf);
    let before = allocations();
    let mut answers = 0;
    let mut stale = 0;
    // the fused pose far from the frames' pile: the first check finds the
    // pool stale, the later ones run while it refills
    let elsewhere = Pose::new(0.0, 2.5, 1.5);
    for k in 0..20 {
        let odometry = Pose::new(0.01 * k as f64, 0.0, 0.0);
        ver.push_frame(&odometry, hyps.iter().copied());
        stale += ver.check_stale(&odometry, &elsewhere) as usize;
        answers += ver
            .step(&Pose::new(0.01 * k as f64, 0.0, 0.0), Prior::Pose(truth))
            .is_some() as usize;
    }
    assert_eq!(allocations() - before, 0);
    assert_eq!(answers, 20);
    assert_eq!(stale, 1);
}
