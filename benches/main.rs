//! Criterion benchmarks of `intent`: one binary, one module per subsystem.

use criterion::{criterion_group, criterion_main};

mod assist;
mod goal;
mod hmm;
mod log;
mod psd;
mod recognizer;
mod recordings;
mod sim;
mod vq;

criterion_group!(
    benches,
    psd::benches,
    vq::benches,
    hmm::benches,
    assist::benches,
    goal::benches,
    log::benches,
    sim::benches,
    recognizer::benches,
    recordings::benches
);
criterion_main!(benches);
