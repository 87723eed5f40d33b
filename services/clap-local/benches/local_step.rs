//! Local step with 7 landmarks of which 3 are false, adult-size map.

use clap_local::{ClapLocal, RawObservation};
use claploc_geometry::Pose;
use criterion::{Criterion, black_box, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let cfg = rt_config::Config::default();
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let truth = Pose::new(4.5, -1.0, 0.4);
    // four real landmarks in view, three false
    let mut obs: Vec<RawObservation> = clap
        .map()
        .iter()
        .filter(|l| truth.sees([l.x, l.y], 8.0, 0.96))
        .take(4)
        .map(|l| {
            let o = RawObservation::seen_from(&truth, l);
            RawObservation {
                x: o.x + 0.03,
                y: o.y - 0.02,
                ..o
            }
        })
        .collect();
    assert_eq!(obs.len(), 4, "four real landmarks visible");
    obs.push(RawObservation {
        label: 0,
        x: 3.1,
        y: 1.2,
    });
    obs.push(RawObservation {
        label: 1,
        x: 5.0,
        y: -2.2,
    });
    obs.push(RawObservation {
        label: 2,
        x: 1.7,
        y: 0.4,
    });
    let prior = Pose::new(4.6, -0.9, 0.45);
    c.bench_function("clap_local_step_7_landmarks_3_false", |b| {
        b.iter(|| black_box(clap.step(black_box(&obs).iter().copied(), black_box(&prior))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
