//! Benchmarks of the assist module: one arbiter update (the 1 kHz servo
//! tick) on the paper's scene (a 4-vertex path, two targets, one obstacle).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput};
use intent::core::assist::{Arbiter, ArbiterConfig, EffectorState, Intent, Scene, Sphere};
use intent::core::geometry::Vec2;

/// Hand states along a loop through the scene, so every branch (inside and
/// outside fields, fixture on and suspended) is visited.
fn states() -> Vec<EffectorState> {
    (0..1024)
        .map(|i| {
            let t = i as f64 / 1024.0 * std::f64::consts::TAU;
            EffectorState::new(
                Vec2::new(0.09 * t.cos(), 0.03 + 0.03 * t.sin()),
                Vec2::new(-0.1 * t.sin(), 0.05 * t.cos()),
            )
        })
        .collect()
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let path = [
        Vec2::new(0.0, 0.0),
        Vec2::new(-0.08, 0.05),
        Vec2::new(0.08, 0.05),
        Vec2::new(0.0, 0.0),
    ];
    let targets = [
        Sphere::new(Vec2::new(-0.08, 0.05), 0.008),
        Sphere::new(Vec2::new(0.08, 0.05), 0.008),
    ];
    let obstacles = [Sphere::new(Vec2::new(0.0, 0.045), 0.015)];
    let scene = Scene::new(&path, &targets, &obstacles);
    let states = states();
    let full = ArbiterConfig {
        damping: 0.5,
        rate_limit: Some(200.0),
        ..ArbiterConfig::default()
    };

    let mut group = c.benchmark_group("assist/arbiter_update");
    group.throughput(Throughput::Elements(1));
    for (name, intent) in [
        ("following", Some(Intent::Following)),
        ("aligning", Some(Intent::Aligning)),
        ("avoiding", Some(Intent::Avoiding)),
        ("stopping", Some(Intent::Stopping)),
    ] {
        let mut arbiter = Arbiter::new(full).unwrap();
        let mut i = 0usize;
        group.bench_function(BenchmarkId::new("full", name), |b| {
            b.iter(|| {
                i = (i + 1) & 1023;
                black_box(arbiter.update(
                    black_box(intent),
                    black_box(&states[i]),
                    black_box(&scene),
                    black_box(1e-3),
                ))
            })
        });
    }
    // Intent switching every 50 ticks: blends in progress most of the time.
    let mut arbiter = Arbiter::new(full).unwrap();
    let mut i = 0usize;
    group.bench_function(BenchmarkId::new("full", "switching"), |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            let intent = Intent::from_index((i / 50) % 4);
            black_box(arbiter.update(intent, black_box(&states[i]), black_box(&scene), 1e-3))
        })
    });
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap();
    let mut i = 0usize;
    group.bench_function(BenchmarkId::new("paper", "switching"), |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            let intent = Intent::from_index((i / 50) % 4);
            black_box(arbiter.update(intent, black_box(&states[i]), black_box(&scene), 1e-3))
        })
    });
    group.finish();
}
