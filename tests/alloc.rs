//! No heap allocation per stride: a counting global allocator around the hot path.

use biandan::model::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn a_hundred_strides_allocate_nothing_on_the_heap() {
    for preset in Preset::ALL {
        let p = preset.params();
        let mut sim = Simulation::new(&p, &Touchdown::chapter4(), SimOptions::default()).unwrap();
        // warm up (first use of lazily initialised statics, if any)
        let _ = sim.run_stride(&mut NoObserver);
        let before = ALLOCS.load(Ordering::Relaxed);
        let mut n = 0;
        for _ in 0..100 {
            match sim.run_stride(&mut NoObserver) {
                StrideOutcome::Completed(_) => n += 1,
                StrideOutcome::Failed(_) => break,
            }
        }
        let after = ALLOCS.load(Ordering::Relaxed);
        assert!(n > 0, "{preset:?} ran no stride");
        assert_eq!(
            after - before,
            0,
            "{preset:?}: {} allocations in {n} strides",
            after - before
        );
    }
}
