//! The time step allocates nothing (DESIGN: build once, step many), lift-off
//! refactorisations and contact iterations included. A counting global
//! allocator watches the steps of the British Rail run, which loses contact,
//! strikes, and lifts pads. Only the test's own thread is counted: the test
//! harness's main thread may still be allocating when the steps start (it
//! did, on a loaded machine).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use wildtwin::model::track::Track;
use wildtwin::scenario::presets;
use wildtwin::sim::Simulation;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing() {
    for model in [
        wildtwin::model::contact::ContactModel::Point(wildtwin::model::contact::ContactLaw::Hertz {
            constant: 1e11,
        }),
        wildtwin::model::contact::ContactModel::Adaptive {
            constant: 1e11,
            springs: 20,
        },
    ] {
        let mut case = presets::br_haversine().unwrap();
        case.riders[0].contact = model;
        let track = Track::build(case.track.clone());
        let mut sim = Simulation::new(track, case.riders, case.rail_defects, case.speed, 2e-5).unwrap();
        let steps = (case.distance / case.speed / 2e-5) as usize;
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        COUNTED.set(true);
        for _ in 0..steps {
            sim.step().unwrap();
        }
        COUNTED.set(false);
        let during = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert_eq!(during, 0, "{model:?}: {during} allocations in {steps} steps");
        assert!(sim.contact_forces()[0] > 0.0);
    }
}
