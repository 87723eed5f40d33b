//! Generation speed: a 60 s box scenario with raw IMU, streamed to a sink.

use claploc_sim::{SimOptions, Simulator, write_scenario};
use criterion::{Criterion, criterion_group, criterion_main};

fn generate_60s(c: &mut Criterion) {
    let opts = SimOptions {
        duration: Some(60.0),
        outlier_ratio: 0.5,
        ..SimOptions::default()
    };
    c.bench_function("write 60 s box scenario with raw imu", |b| {
        b.iter(|| {
            let sim = Simulator::new(opts.clone()).expect("valid options");
            write_scenario(sim, std::io::sink()).expect("sink never fails")
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = generate_60s
}
criterion_main!(benches);
