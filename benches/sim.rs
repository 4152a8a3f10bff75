//! Benchmarks of the simulator: one full closed-loop trial.

use criterion::{BatchSize, Criterion, Throughput};
use intent::sim::operator::Subject;
use intent::sim::scene::Scene;
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig};

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let scene = Scene::paper_default();
    let subject = Subject::paper_subjects().remove(0);
    let config = TrialConfig::default();
    // Throughput in servo steps (1 ms of simulated time each).
    let steps = run_trial(&scene, &subject, &mut NoAssistance, &config, 0)
        .map(|r| r.trace.steps.len() as u64)
        .unwrap_or(1);
    let mut group = c.benchmark_group("sim");
    group.throughput(Throughput::Elements(steps));
    group.sample_size(20);
    group.bench_function("unassisted_trial", |b| {
        b.iter_batched(
            || NoAssistance,
            |mut a| run_trial(&scene, &subject, &mut a, &config, 0),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}
