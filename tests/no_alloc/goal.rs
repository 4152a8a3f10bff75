//! Goal inference allocates nothing.

use super::count_allocations;
use intent::core::geometry::{Vec2, Vector};
use intent::core::goal::{GoalInference, GoalInferenceConfig, MAX_GOALS};

#[test]
fn goal_inference_is_allocation_free() {
    let goals: [Vec2; MAX_GOALS] = core::array::from_fn(|g| Vec2::new(0.05 * g as f64, 0.2));
    let (best, allocations) = count_allocations(|| {
        let mut inference =
            GoalInference::uniform(GoalInferenceConfig::default(), MAX_GOALS).ok()?;
        for i in 0..1000 {
            let x = Vec2::new(1e-4 * i as f64, 1e-4 * i as f64);
            inference.update(&goals, x, Vec2::new(0.1, 0.1)).ok()?;
        }
        inference.reset();
        inference.update(&goals, Vec2::ZERO, Vec2::ZERO).ok()?;
        Some(inference.most_probable())
    });
    assert!(best.is_some());
    assert_eq!(allocations, 0);
}
