//! Allocation-free checks: the real-time path and every core routine run with
//! allocation forbidden on their thread.
//!
//! `assert_no_alloc`'s allocator counts, per thread, every (de)allocation made
//! inside an `assert_no_alloc` scope, so tests may run in parallel.

use assert_no_alloc::{assert_no_alloc, reset_violation_count, violation_count, AllocDisabler};

#[global_allocator]
static ALLOCATOR: AllocDisabler = AllocDisabler;

/// Runs `f` with allocation forbidden and returns its result with the number
/// of allocations it attempted.
pub fn count_allocations<T>(f: impl FnOnce() -> T) -> (T, u32) {
    reset_violation_count();
    let result = assert_no_alloc(f);
    (result, violation_count())
}

#[path = "no_alloc/assist.rs"]
mod assist;
#[path = "no_alloc/decompose.rs"]
mod decompose;
#[path = "no_alloc/goal.rs"]
mod goal;
#[path = "no_alloc/hmm.rs"]
mod hmm;
#[path = "no_alloc/psd.rs"]
mod psd;
#[path = "no_alloc/recognizer.rs"]
mod recognizer;
#[path = "no_alloc/vq.rs"]
mod vq;

#[test]
fn the_counter_sees_an_allocation() {
    let (v, count) = count_allocations(|| std::hint::black_box(vec![1u8; 64]).len());
    assert_eq!(v, 64);
    assert!(count >= 1, "the counting allocator must notice a Vec");
}
