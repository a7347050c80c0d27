//! A counting global allocator for the allocation tests. Counts are per thread, so tests
//! running in parallel do not see each other's allocations. A test binary that declares
//! `mod counting;` gets it as its global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) made by this thread so far.
#[allow(dead_code)]
pub fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

/// Allocations this thread makes while running `f`.
#[allow(dead_code)]
pub fn allocations_during<F: FnOnce()>(f: F) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

/// The counter must see an allocation, or every "allocates nothing" check would pass
/// vacuously.
#[test]
fn counting_allocator_counts_a_heap_allocation() {
    let n = allocations_during(|| drop(std::hint::black_box(Vec::<u64>::with_capacity(16))));
    assert_eq!(n, 1);
}
