//! Cost of the runtime's own path, one process: publish (loan, copy, stamp,
//! send, notify) of an IMU sample and drain (receive, gap tracking) on a
//! subscriber. The two-process wake-up latency is `claploc probe --raw`.

use claploc_runtime::{Runtime, admin, topics};
use criterion::{Criterion, criterion_group, criterion_main};
use shared_types::ImuSample;

fn publish_and_drain(c: &mut Criterion) {
    let prefix = format!("clbench{}_", std::process::id());
    {
        let rt = Runtime::with_prefix("bench", &prefix).expect("runtime");
        let publisher = rt.publisher(&topics::IMU).expect("publisher");
        let subscriber = rt.subscriber(&topics::IMU).expect("subscriber");
        let sample = ImuSample::default();
        c.bench_function("publish_and_drain_imu", |b| {
            b.iter(|| {
                publisher.publish(&sample).expect("publish");
                let n = subscriber.drain(|s| {
                    std::hint::black_box(s);
                });
                std::hint::black_box(n.expect("drain"));
                subscriber.clear_notifications();
            })
        });
        c.bench_function("publish_imu_no_reader_draining", |b| {
            b.iter(|| publisher.publish(&sample).expect("publish"))
        });
    }
    if let Err(e) = admin::teardown_prefix(&prefix) {
        eprintln!("teardown: {e}");
    }
}

criterion_group!(benches, publish_and_drain);
criterion_main!(benches);
