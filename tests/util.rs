//! Shared helpers for the tests: seeded random data from an RNG independent
//! of the one inside the core, and the simulator's intent-aware assistance.

#![allow(dead_code)]

use intent::core::assist::ArbiterConfig;
use intent::sim::assisted::IntentAssistance;
use intent::sim::model::IntentModel;
use intent::sim::scene::Scene;
use intent::sim::system::System;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A seeded generator; every test names its seed so failures reproduce.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// `n` uniform values in [lo, hi).
pub fn uniform_f32(rng: &mut StdRng, n: usize, lo: f32, hi: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// `n` uniform values in [lo, hi).
pub fn uniform_f64(rng: &mut StdRng, n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// Runs `f` with the intent-aware assistance of `model` over `scene` and the
/// default arbiter (the recogniser's views live only inside `f`).
pub fn with_assistance<R>(
    model: &IntentModel,
    scene: &Scene,
    f: impl FnOnce(&mut IntentAssistance<'_, '_>) -> R,
) -> R {
    with_assistance_of(model, scene, model.assistance, f)
}

/// [`with_assistance`] with the arbiter `arbiter`.
pub fn with_assistance_of<R>(
    model: &IntentModel,
    scene: &Scene,
    arbiter: ArbiterConfig,
    f: impl FnOnce(&mut IntentAssistance<'_, '_>) -> R,
) -> R {
    let mut system = System::from_model(model, Some(scene)).unwrap();
    system.arbiter = arbiter;
    model
        .with_views(|rm| {
            let mut a = IntentAssistance::new(rm, system, scene).unwrap();
            f(&mut a)
        })
        .unwrap()
}

/// The shipped scene of three candidate goals (examples/scenes/three-goals.json).
pub fn three_goals() -> Scene {
    Scene::from_json_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenes/three-goals.json"
    ))
    .unwrap()
}
