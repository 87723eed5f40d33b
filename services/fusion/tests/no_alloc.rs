//! A fusion step allocates nothing (counting allocator).

use claploc_geometry::Pose;
use fusion::{Measurement, ParticleFilter};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn fusion_steps_do_not_allocate() {
    let mut f = ParticleFilter::new(&rt_config::FusionConfig::default());
    f.reset(&Pose::new(0.0, 0.0, 0.0), None);
    let m = Measurement {
        pose: Pose::new(0.1, 0.0, 0.0),
        cov: [0.001, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.001],
        support: 20,
    };
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut o = Pose::IDENTITY;
    for k in 0..500 {
        o = o.compose(&Pose::new(0.001, 0.0, 0.001));
        f.predict(k as f64 * 0.002, &o);
        if k % 12 == 0 {
            f.update(&m);
        }
        if k == 250 {
            f.widen_heading();
            f.reset(&Pose::new(1.0, 1.0, 1.0), None);
        }
        let _ = f.estimate();
    }
    assert_eq!(ALLOCS.load(Ordering::SeqCst) - before, 0);
    assert!(f.resamples() > 0, "resampling was exercised");
}
