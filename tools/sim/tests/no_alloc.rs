//! The real-time stepping API allocates nothing per step after construction.

use claploc_sim::{SimOptions, Simulator, TrajectoryKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_does_not_allocate() {
    let opts = SimOptions {
        trajectory: TrajectoryKind::Kidnap,
        duration: Some(60.0),
        outlier_ratio: 1.2,
        neighbour_field: true,
        bystanders: 5,
        fall_at: Some(45.0),
        fall_heading_change: 0.3,
        ..SimOptions::default()
    };
    let mut sim = Simulator::new(opts).unwrap();
    let mut records = 0u64;
    let mut count = |_: &scenario::Record| records += 1;
    sim.advance_to(0.0, &mut count);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut t = 0.0;
    while !sim.finished() {
        t += 0.01;
        sim.advance_to(t, &mut count);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(records > 60 * 1000, "{records} records");
    assert_eq!(after - before, 0, "allocations while stepping");
}
