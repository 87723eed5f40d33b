//! Poses CSV writing: 10,000 rows (20 s at 500 Hz) of pose-sized values.

use claploc_geometry::Pose;
use claploc_offline::{PoseOutput, PoseWriter, Row};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn rows() -> Vec<Row> {
    (0..10_000u32)
        .map(|i| {
            let t = f64::from(i) * 0.002;
            Row {
                t,
                out: PoseOutput {
                    pose: Pose::new(4.0 * (0.1 * t).sin(), -3.0 * (0.07 * t).cos(), 0.3 * t),
                    status: 0,
                    local_support: i % 40,
                    global_support: i % 300,
                    resets: i / 2000,
                },
                fused: None,
            }
        })
        .collect()
}

fn write_rows(c: &mut Criterion) {
    let rows = rows();
    let mut g = c.benchmark_group("poses csv");
    g.throughput(Throughput::Elements(rows.len() as u64));
    g.bench_function("10,000 rows", |b| {
        b.iter(|| {
            let mut w = PoseWriter::new(Vec::with_capacity(1 << 20)).expect("to memory");
            for r in &rows {
                w.write(r).expect("to memory");
            }
            w.finish().expect("to memory")
        })
    });
    // the same bytes through core::fmt, for comparison
    g.bench_function("10,000 rows, core::fmt", |b| {
        b.iter(|| {
            use std::io::Write as _;
            let mut out = Vec::with_capacity(1 << 20);
            let mut last = 0;
            for r in &rows {
                let o = &r.out;
                let _ = writeln!(
                    out,
                    "{:.4},{:.6},{:.6},{:.6},{},{},{},{}",
                    r.t,
                    o.pose.x,
                    o.pose.y,
                    o.pose.theta,
                    claploc_offline::status_name(o.status),
                    o.local_support,
                    o.global_support,
                    u8::from(o.resets > last)
                );
                last = o.resets;
            }
            out
        })
    });
    g.finish();
}

criterion_group!(benches, write_rows);
criterion_main!(benches);
