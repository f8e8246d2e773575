//! The fixed-size path allocates nothing per step: a counting global allocator
//! (per thread, so parallel tests do not interfere) watches Radau5 and DoPri5
//! stepping a `Const<N>` problem, events included.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use integrators::testset;
use integrators::{DoPri5, Options, Radau5, Stepper};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn radau5_steps_without_allocating() {
    let (mut p, spec) = testset::hires();
    let options = Options::with_tol(spec.rtol, spec.atol);
    let mut s = Radau5::new(&mut p, spec.t0, spec.y0_vector(), spec.t_end, &options).unwrap();
    let mut y = spec.y0_vector();
    let before = allocations();
    while s.t() != spec.t_end {
        s.step(&mut p).unwrap();
        s.dense_into(0.5 * (s.t() + s.t_prev()), &mut y);
    }
    assert_eq!(allocations(), before, "allocations while stepping");
    assert!(s.stats().accepted_steps > 100);
}

#[test]
fn dopri5_steps_without_allocating() {
    let (mut p, spec) = testset::orego();
    let options = Options::with_tol(1e-6, 1e-6);
    let t_end = 1.0;
    let mut s = DoPri5::new(&mut p, spec.t0, spec.y0_vector(), t_end, &options).unwrap();
    let before = allocations();
    while s.t() != t_end {
        s.step(&mut p).unwrap();
    }
    assert_eq!(allocations(), before, "allocations while stepping");
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 100]);
    assert!(allocations() > before);
    drop(v);
}
