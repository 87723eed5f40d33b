//! A local step allocates nothing after construction (counting allocator).

use clap_local::{ClapLocal, RawObservation};
use claploc_alloc_count::{CountingAllocator, allocations};
use claploc_geometry::Pose;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn local_step_does_not_allocate() {
    let cfg = rt_config::Config::default();
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let truth = Pose::new(4.0, 1.0, 0.3);
    let mut frames = Vec::new();
    for k in 0..50 {
        let mut f: Vec<RawObservation> = clap
            .map()
            .iter()
            .take(5 + k % 5)
            .map(|l| {
                let o = RawObservation::seen_from(&truth, l);
                RawObservation {
                    x: o.x + 0.01 * (k as f64).sin(),
                    ..o
                }
            })
            .collect();
        f.push(RawObservation {
            label: 1,
            x: 2.0,
            y: 0.5 + k as f64 * 0.01,
        });
        f.push(RawObservation {
            label: 0,
            x: f64::NAN,
            y: 0.0,
        });
        frames.push(f);
    }
    // warm-up
    let _ = clap.step(frames[0].iter().copied(), &truth);
    let before = allocations();
    let mut n = 0;
    for f in &frames {
        if clap.step(f.iter().copied(), &truth).is_some() {
            n += 1;
        }
    }
    let after = allocations();
    assert!(n > 0);
    assert_eq!(
        after - before,
        0,
        "allocations during {} steps",
        frames.len()
    );
}
