//! Benchmarks of the vq module.

use criterion::Criterion;

/// Registers this module's benchmarks.
pub fn benches(_c: &mut Criterion) {}
