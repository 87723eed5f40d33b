//! Reading speed: 10 s of a scenario at the simulator's rates (500 Hz imu and
//! kinematics with two feet, 100 Hz odometry and truth, 40 Hz frames of 7
//! landmarks), numbers with all their digits as the simulator writes them.

use claploc_geometry::Pose;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use scenario::{FootRecord, Header, Observation, Record, Scenario, ScenarioWriter};
use shared_types::Label;

/// A deterministic stream of full-precision numbers (splitmix64).
struct Numbers(u64);

impl Numbers {
    fn next(&mut self, scale: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * scale
    }

    fn vec3(&mut self, scale: f64) -> [f64; 3] {
        [self.next(scale), self.next(scale), self.next(scale)]
    }
}

fn ten_seconds() -> Vec<u8> {
    let header = Header::for_preset("adult-size", Some(Pose::new(0.0, -3.0, 0.0)), "bench")
        .expect("a preset");
    let mut w = ScenarioWriter::new(Vec::new(), &header).expect("to memory");
    let mut n = Numbers(1);
    for k in 0..5000u32 {
        let t = f64::from(k) * 0.002;
        let mut records = vec![
            Record::Imu {
                t,
                gyro: n.vec3(0.01),
                accel: n.vec3(10.0),
            },
            Record::Kinematics {
                t,
                feet: (0..2)
                    .map(|id| FootRecord {
                        id,
                        contact: id == 0 || k % 2 == 0,
                        pos: n.vec3(0.8),
                        cov: Some([9e-6; 3]),
                    })
                    .collect(),
            },
        ];
        if k % 5 == 0 {
            records.push(Record::Odometry {
                t,
                pose: Pose::new(n.next(4.0), n.next(3.0), n.next(3.0)),
            });
        }
        if k % 25 == 0 {
            records.push(Record::Landmarks {
                t,
                observations: (0..7)
                    .map(|i| Observation {
                        label: Label::ALL[i % 4],
                        x: n.next(8.0),
                        y: n.next(8.0),
                        confidence: None,
                    })
                    .collect(),
            });
        }
        if k % 5 == 0 {
            records.push(Record::Truth {
                t,
                pose: Pose::new(n.next(4.0), n.next(3.0), n.next(3.0)),
            });
        }
        for r in &records {
            w.write(r).expect("finite");
        }
    }
    w.finish().expect("to memory")
}

fn read(c: &mut Criterion) {
    let bytes = ten_seconds();
    let mut g = c.benchmark_group("read");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("10 s scenario, 12,201 lines", |b| {
        b.iter(|| Scenario::from_reader(&bytes[..], "bench").expect("valid"))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = read
}
criterion_main!(benches);
