//! Benchmarks of goal inference: one posterior update over 2 and 8 goals
//! (the recogniser-rate step of a multi-goal scene).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput};
use intent::core::geometry::Vec2;
use intent::core::goal::{GoalInference, GoalInferenceConfig, MAX_GOALS};

/// Hand states along a loop through the goals' region.
fn states() -> Vec<(Vec2, Vec2)> {
    (0..1024)
        .map(|i| {
            let t = i as f64 / 1024.0 * std::f64::consts::TAU;
            let position = Vec2::new(0.1 * t.cos(), 0.05 * t.sin());
            (position, Vec2::new(-0.3 * t.sin(), 0.15 * t.cos()))
        })
        .collect()
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let goals: Vec<Vec2> = (0..MAX_GOALS)
        .map(|g| {
            let a = g as f64 / MAX_GOALS as f64 * std::f64::consts::TAU;
            Vec2::new(0.2 * a.cos(), 0.2 * a.sin())
        })
        .collect();
    let states = states();
    let mut group = c.benchmark_group("goal/update");
    group.throughput(Throughput::Elements(1));
    for count in [2, MAX_GOALS] {
        let mut inference = GoalInference::uniform(GoalInferenceConfig::default(), count).unwrap();
        let mut i = 0usize;
        group.bench_function(BenchmarkId::from_parameter(count), |b| {
            b.iter(|| {
                i = (i + 1) & 1023;
                let (position, velocity) = states[i];
                inference
                    .update(
                        black_box(&goals[..count]),
                        black_box(position),
                        black_box(velocity),
                    )
                    .unwrap();
                black_box(inference.most_probable())
            })
        });
    }
    group.finish();
}
