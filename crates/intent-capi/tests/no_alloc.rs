//! The servo path allocates nothing: `intent_servo_step` over a whole
//! assisted trial (with and without a given velocity, with and without a
//! scene, in a scene of candidate goals), `intent_decision`,
//! `intent_goals` and `intent_reset`, under a global allocator
//! that counts every (de)allocation on the calling thread.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use assert_no_alloc::{assert_no_alloc, reset_violation_count, violation_count, AllocDisabler};
use common::{assisted_trial, paper_scene_json, sample_of, Handle};
use intent_sim::builtin::BUILTIN_MODEL_JSON;

#[global_allocator]
static ALLOCATOR: AllocDisabler = AllocDisabler;

/// Runs `f` with allocation forbidden; its result and the number of
/// allocations it attempted.
fn count_allocations<T>(f: impl FnOnce() -> T) -> (T, u32) {
    reset_violation_count();
    let result = assert_no_alloc(f);
    (result, violation_count())
}

#[test]
fn the_counter_sees_an_allocation() {
    let (n, count) = count_allocations(|| std::hint::black_box(vec![1u8; 64]).len());
    assert_eq!(n, 64);
    assert!(count >= 1, "the counting allocator must notice a Vec");
}

#[test]
fn a_whole_trial_of_servo_steps_allocates_nothing() {
    let scene = paper_scene_json();
    let trial = assisted_trial(&scene, 0, 7);
    let steps = &trial.trace.steps;
    assert!(steps.len() > 1000, "a real trial ({} steps)", steps.len());
    let candidates = include_str!("../../../examples/scenes/three-goals.json");
    for (scene, with_velocity) in [
        (Some(scene.as_str()), true),
        (Some(scene.as_str()), false),
        (None, true),
        (Some(candidates), false),
    ] {
        let mut handle = Handle::new(BUILTIN_MODEL_JSON, scene).unwrap();
        for round in 0..2 {
            let mut recognised = 0;
            let ((), count) = count_allocations(|| {
                for (k, step) in steps.iter().enumerate() {
                    let (status, out) = handle.step(&sample_of(k, step, with_velocity));
                    assert_eq!(status, 0, "step {k}");
                    recognised += out.recognised;
                    std::hint::black_box(handle.decision());
                    std::hint::black_box(handle.goals());
                }
                handle.reset();
            });
            assert_eq!(
                count,
                0,
                "allocations in round {round} (scene {}, velocity {with_velocity})",
                scene.is_some()
            );
            // The recogniser did run: one sample per 10 steps.
            assert_eq!(recognised as usize, steps.len().div_ceil(10));
        }
    }
}
