//! Verifier step on 2,278 pooled hypotheses (the paper's full-field figure).

use clap_local::{ClapLocal, RawObservation};
use claploc_geometry::Pose;
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use global_verifier::{KMeansVerifier, Prior};

fn bench(c: &mut Criterion) {
    let mut cfg = rt_config::Config::default();
    cfg.clap.max_landmarks = 31;
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let truth = Pose::new(-2.0, 1.5, 2.2);
    let obs: Vec<RawObservation> = clap
        .map()
        .iter()
        .map(|l| RawObservation::seen_from(&truth, l))
        .collect();
    clap.set_observations(obs);
    clap.generate();
    let hyps: Vec<(Pose, f64)> = clap
        .hypotheses()
        .iter()
        .map(|h| (h.pose, h.weight))
        .collect();
    // pool exactly 2,278 hypotheses over a few frames
    let mut ver = KMeansVerifier::new(&cfg).unwrap();
    let mut left = 2278usize;
    while left > 0 {
        let n = left.min(hyps.len());
        ver.push_frame(&Pose::IDENTITY, hyps.iter().copied().take(n));
        left -= n;
    }
    assert_eq!(ver.pooled(), 2278);
    c.bench_function("verifier_step_2278_hypotheses", |b| {
        b.iter(|| black_box(ver.step(black_box(&Pose::IDENTITY), Prior::Pose(truth))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
