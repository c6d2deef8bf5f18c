//! Test support: a counting global allocator that counts the heap allocations made by the
//! current thread inside [`count_allocations`], so that tests can prove a real-time step
//! allocation-free without interference from other threads (the test harness).
//!
//! ```text
//! #[global_allocator]
//! static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;
//!
//! let (n, _) = iorac_testkit::count_allocations(|| step());
//! assert_eq!(n, 0);
//! ```
#![deny(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting allocations and reallocations of threads inside
/// [`count_allocations`].
pub struct CountingAllocator;

fn record() {
    let _ = ACTIVE.try_with(|active| {
        if active.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator; the bookkeeping only
// touches const-initialised thread-local cells, which never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` and returns the number of heap allocations the current thread made meanwhile
/// (only meaningful when [`CountingAllocator`] is the global allocator), and `f`'s result.
pub fn count_allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    COUNT.with(|c| c.set(0));
    ACTIVE.with(|a| a.set(true));
    let r = f();
    ACTIVE.with(|a| a.set(false));
    (COUNT.with(|c| c.get()), r)
}
