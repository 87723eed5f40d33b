//! The real-time stepping API allocates nothing per step after construction.

use claploc_alloc_count::{CountingAllocator, allocations};
use claploc_sim::{SimOptions, Simulator, TrajectoryKind};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn stepping_does_not_allocate() {
    let busy = SimOptions {
        trajectory: TrajectoryKind::Kidnap,
        duration: Some(60.0),
        outlier_ratio: 1.2,
        neighbour_field: true,
        bystanders: 5,
        fall_at: Some(45.0),
        fall_heading_change: 0.3,
        ..SimOptions::default()
    };
    // and with every real-robot effect on (latency queue, slip, robots, ...)
    for opts in [busy.clone(), busy.realistic()] {
        stepping_allocates_nothing(opts);
    }
}

fn stepping_allocates_nothing(opts: SimOptions) {
    let mut sim = Simulator::new(opts).unwrap();
    let mut records = 0u64;
    let mut count = |_: &scenario::Record| records += 1;
    sim.advance_to(0.0, &mut count);
    let before = allocations();
    let mut t = 0.0;
    while !sim.finished() {
        t += 0.01;
        sim.advance_to(t, &mut count);
    }
    let after = allocations();
    assert!(records > 60 * 1000, "{records} records");
    assert_eq!(after - before, 0, "allocations while stepping");
}
