//! A counting global allocator for tests that show a step allocates
//! nothing after construction.
//!
//! Counts every `alloc`, `alloc_zeroed` and `realloc` (a growing `Vec` is a
//! `realloc`) of the calling thread only, so tests running in parallel in
//! the same binary do not see each other's allocations.
//!
//! ```
//! use claploc_alloc_count::{CountingAllocator, allocations_in};
//!
//! #[global_allocator]
//! static GLOBAL: CountingAllocator = CountingAllocator;
//!
//! fn main() {
//!     let mut v: Vec<u32> = Vec::with_capacity(16);
//!     let (_, n) = allocations_in(|| v.extend(0..16));
//!     assert_eq!(n, 0, "within capacity");
//!     let (_, n) = allocations_in(|| v.push(16));
//!     assert_eq!(n, 1, "growing is a realloc");
//! }
//! ```
#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // const-initialised: reading it never allocates
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: during thread teardown the slot may be gone; not counted then
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
}

/// The system allocator, counting the calling thread's allocations.
/// Install it with `#[global_allocator]` in the test binary.
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to the system allocator; the
// counter is a thread-local `Cell` that never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations of the calling thread so far (0 unless [`CountingAllocator`]
/// is the global allocator).
pub fn allocations() -> u64 {
    COUNT.with(Cell::get)
}

/// Runs `f` and returns its result with the allocations it made on this thread.
pub fn allocations_in<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations();
    let r = f();
    (r, allocations() - before)
}
