//! Benchmarks of the psd module: per-sample throughput of the streaming
//! framer (one sample at a time and by slices) and of the batch, with the
//! bare `microfft` transform as the yardstick.

use criterion::{BenchmarkId, Criterion, Throughput};
use intent::core::psd::{FrameConfig, Framer, PsdEstimator, WindowKind, MAX_BINS};
use std::hint::black_box;

/// Samples per benchmark iteration: 64 Ki f32 = 256 KiB, in L2 cache.
const SIGNAL_LEN: usize = 1 << 16;

/// A velocity-like test signal (m/s): slow sine plus a small fast ripple.
fn signal(len: usize) -> Vec<f32> {
    (0..len)
        .map(|n| {
            let t = n as f32 * 0.01;
            0.05 * (6.0 * t).sin() + 0.002 * (90.0 * t).cos()
        })
        .collect()
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let x = signal(SIGNAL_LEN);
    let mut group = c.benchmark_group("psd");
    group.throughput(Throughput::Elements(SIGNAL_LEN as u64));

    let configs = [
        FrameConfig::default(),
        FrameConfig::new(64, 32, WindowKind::Symmetric).unwrap_or_default(),
        FrameConfig::new(256, 128, WindowKind::Symmetric).unwrap_or_default(),
    ];
    for config in configs {
        let id = format!("k{}_hop{}", config.frame_len(), config.hop());
        let mut out = vec![0.0f32; config.output_len(SIGNAL_LEN) + MAX_BINS];

        group.bench_function(BenchmarkId::new("stream_push", &id), |b| {
            let mut framer = Framer::new(config);
            b.iter(|| {
                let mut acc = 0.0f32;
                for &v in black_box(&x) {
                    if let Ok(Some(psd)) = framer.push(v) {
                        acc += psd[1];
                    }
                }
                acc
            })
        });
        group.bench_function(BenchmarkId::new("stream_push_slice", &id), |b| {
            let mut framer = Framer::new(config);
            b.iter(|| framer.push_slice(black_box(&x), &mut out))
        });
        group.bench_function(BenchmarkId::new("stream_push_slice_with", &id), |b| {
            let mut framer = Framer::new(config);
            b.iter(|| {
                let mut acc = 0.0f32;
                let frames = framer.push_slice_with(black_box(&x), |psd| acc += psd[1]);
                (frames, acc)
            })
        });
        group.bench_function(BenchmarkId::new("batch", &id), |b| {
            let psd = PsdEstimator::new(config);
            b.iter(|| psd.batch(black_box(&x), &mut out))
        });
    }

    // Yardstick: microfft rfft_16 alone on the same frames (k = 16, hop 8),
    // no window and no power.
    group.bench_function("microfft_rfft_16_hop8", |b| {
        b.iter(|| {
            let mut acc = 0.0f32;
            for start in (0..=SIGNAL_LEN - 16).step_by(8) {
                let mut frame = [0.0f32; 16];
                frame.copy_from_slice(&black_box(&x)[start..start + 16]);
                acc += black_box(microfft::real::rfft_16(&mut frame))[1].re;
            }
            acc
        })
    });
    group.finish();
}
