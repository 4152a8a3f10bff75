//! Benchmarks of the vq module: nearest-codeword encoding (the real-time hot
//! spot) and LBG training, 9-D f32 vectors as the PSD features.
//!
//! When `python3` has scikit-learn, `KMeans(n_init=1)` is timed once on the
//! same training data (written to a temporary file, removed afterwards) and
//! its time and distortion are printed next to ours.

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use intent::core::vq::{
    lbg, required_history_len, Codebook, LbgParams, LbgStep, LbgWorkspace, PreparedCodebook,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::time::Instant;

const DIM: usize = 9;
const TRAIN_VECTORS: usize = 20_000;
const ENCODE_VECTORS: usize = 4096;

/// A fixed seeded mixture of 24 Gaussian clusters in 9-D with centres in
/// [0, 1]⁹ and per-cluster standard deviations in [0.02, 0.12].
fn mixture(seed: u64, n: usize) -> Vec<f32> {
    let mut rng = StdRng::seed_from_u64(seed);
    let k = 24;
    let mut centre_rng = StdRng::seed_from_u64(1);
    let centres: Vec<f32> = (0..k * DIM)
        .map(|_| centre_rng.random_range(0.0..1.0))
        .collect();
    let sigmas: Vec<f32> = (0..k)
        .map(|_| centre_rng.random_range(0.02..0.12))
        .collect();
    let mut out = Vec::with_capacity(n * DIM);
    for _ in 0..n {
        let c = rng.random_range(0..k);
        for d in 0..DIM {
            // Box–Muller.
            let u1: f32 = rng.random_range(f32::EPSILON..1.0);
            let u2: f32 = rng.random_range(0.0..1.0);
            let z = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos();
            out.push(centres[c * DIM + d] + sigmas[c] * z);
        }
    }
    out
}

/// Standard normal deviate (Box–Muller).
fn gauss(rng: &mut StdRng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
}

/// PSD-like vectors: one of 6 spectral slopes, a shared per-vector power
/// scale exp(N(0, 2.3²)) (about one decade standard deviation), and
/// log-normal per-bin variation exp(N(0, 0.5²)).
fn psd_like(seed: u64, n: usize) -> Vec<f32> {
    let mut rng = StdRng::seed_from_u64(seed);
    let slopes = [0.0f32, 0.2, 0.4, 0.6, 0.9, 1.3];
    let mut out = Vec::with_capacity(n * DIM);
    for _ in 0..n {
        let slope = slopes[rng.random_range(0..slopes.len())];
        let scale = (2.3 * gauss(&mut rng)).exp();
        for d in 0..DIM {
            out.push(scale * (0.5 * gauss(&mut rng) - slope * d as f32).exp());
        }
    }
    out
}

/// Buffers of one training run.
struct Trainer {
    f64s: Vec<f64>,
    f32s: Vec<f32>,
    u16s: Vec<u16>,
    history: Vec<LbgStep>,
    codebook: Vec<f32>,
}

impl Trainer {
    fn new(n: usize, params: &LbgParams) -> Self {
        let len = LbgWorkspace::required_len(n, DIM, params.size);
        Self {
            f64s: vec![0.0; len.f64s],
            f32s: vec![0.0; len.f32s],
            u16s: vec![0; len.u16s],
            history: vec![LbgStep::default(); required_history_len(params)],
            codebook: vec![0.0; params.size * DIM],
        }
    }

    fn train(&mut self, vectors: &[f32], params: &LbgParams) -> lbg::LbgReport {
        let workspace = LbgWorkspace {
            f64s: &mut self.f64s,
            f32s: &mut self.f32s,
            u16s: &mut self.u16s,
        };
        lbg::train(
            vectors,
            DIM,
            params,
            &mut self.codebook,
            workspace,
            &mut self.history,
        )
        .unwrap()
    }
}

const KMEANS_SCRIPT: &str = r#"
import sys, time
import numpy as np
from sklearn.cluster import KMeans
x = np.fromfile(sys.argv[1], dtype=np.float32).reshape(-1, 9)
for k in map(int, sys.argv[2:]):
    km = KMeans(n_clusters=k, n_init=1, random_state=0)
    t = time.perf_counter(); km.fit(x); t = time.perf_counter() - t
    print(f"sklearn KMeans(n_init=1) k={k}: {t:.3f} s, mean distortion {km.inertia_ / len(x):.6g}, {km.n_iter_} iterations")
"#;

/// Times scikit-learn's KMeans on `vectors` when it is installed.
fn sklearn_reference(vectors: &[f32], sizes: &[usize]) {
    let has_sklearn = std::process::Command::new("python3")
        .args(["-c", "import sklearn"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !has_sklearn {
        println!("scikit-learn not available: KMeans reference skipped");
        return;
    }
    let path = std::env::temp_dir().join(format!("intent-vq-bench-{}.f32", std::process::id()));
    let bytes: Vec<u8> = vectors.iter().flat_map(|v| v.to_le_bytes()).collect();
    if std::fs::write(&path, bytes).is_err() {
        println!(
            "could not write {}: KMeans reference skipped",
            path.display()
        );
        return;
    }
    let mut cmd = std::process::Command::new("python3");
    cmd.args(["-c", KMEANS_SCRIPT]).arg(&path);
    for k in sizes {
        cmd.arg(k.to_string());
    }
    match cmd.output() {
        Ok(out) => {
            print!("{}", String::from_utf8_lossy(&out.stdout));
            eprint!("{}", String::from_utf8_lossy(&out.stderr));
        }
        Err(e) => println!("python3 failed: {e}"),
    }
    let _ = std::fs::remove_file(&path);
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let training = mixture(42, TRAIN_VECTORS);
    let queries = mixture(43, ENCODE_VECTORS);
    let mut uniform_rng = StdRng::seed_from_u64(44);
    let uniform: Vec<f32> = (0..ENCODE_VECTORS * DIM)
        .map(|_| uniform_rng.random_range(0.0..1.0))
        .collect();
    let sizes = [32usize, 256];

    // One timed training run per size, with its distortion, next to the
    // scikit-learn reference on the same data.
    let trained: Vec<Vec<f32>> = sizes
        .iter()
        .map(|&size| timed_codebook(&training, size))
        .collect();
    sklearn_reference(&training, &sizes);

    // Codebooks trained on PSD-like data, encoded on more of the same.
    let psd_training = psd_like(45, TRAIN_VECTORS);
    let psd_queries = psd_like(46, ENCODE_VECTORS);
    let psd_trained: Vec<Vec<f32>> = sizes
        .iter()
        .map(|&size| codebook_of(&psd_training, size))
        .collect();

    let mut group = c.benchmark_group("vq_encode");
    group.throughput(Throughput::Elements(ENCODE_VECTORS as u64));
    for (&size, words) in sizes.iter().zip(&trained) {
        bench_encode_mixture(&mut group, size, words, &queries, &uniform);
    }
    for (&size, words) in sizes.iter().zip(&psd_trained) {
        bench_encode_psd(&mut group, size, words, &psd_queries);
    }
    group.finish();

    bench_training(c, &training, &sizes);
}

/// A codebook of `size` codewords trained on `vectors` with the default
/// settings.
fn codebook_of(vectors: &[f32], size: usize) -> Vec<f32> {
    let params = LbgParams {
        size,
        ..LbgParams::default()
    };
    let mut t = Trainer::new(TRAIN_VECTORS, &params);
    t.train(vectors, &params);
    t.codebook
}

/// [`codebook_of`], printing the training's time and what it reached.
fn timed_codebook(vectors: &[f32], size: usize) -> Vec<f32> {
    let params = LbgParams {
        size,
        ..LbgParams::default()
    };
    let mut t = Trainer::new(TRAIN_VECTORS, &params);
    let start = Instant::now();
    let report = t.train(vectors, &params);
    println!(
        "intent LBG k={size}: {:.3} s, mean distortion {:.6}, {} iterations, converged {}",
        start.elapsed().as_secs_f64(),
        report.distortion,
        report.iterations,
        report.converged
    );
    t.codebook
}

/// Encoding with the codebook `words` of `size` codewords (trained on the
/// mixture): its queries and uniform ones, as a batch, prepared and one
/// vector at a time.
fn bench_encode_mixture(
    group: &mut BenchmarkGroup<'_, WallTime>,
    size: usize,
    words: &[f32],
    queries: &[f32],
    uniform: &[f32],
) {
    let cb = Codebook::new(words, DIM).unwrap();
    let mut buf = vec![0.0f32; PreparedCodebook::required_len(size, DIM)];
    let fast = PreparedCodebook::prepare(&cb, &mut buf).unwrap();
    bench_batch_and_prepared(group, size, (&cb, &fast), queries, "");
    bench_batch_and_prepared(group, size, (&cb, &fast), uniform, "_uniform");
    group.bench_with_input(BenchmarkId::new("one_at_a_time", size), &size, |b, _| {
        b.iter(|| {
            let mut acc = 0usize;
            for x in black_box(queries).chunks_exact(DIM) {
                acc += cb.nearest(x).unwrap().index;
            }
            acc
        })
    });
}

/// Encoding PSD-like `queries` with the codebook `words` of `size`
/// codewords trained on the same kind of data, as a batch and prepared.
fn bench_encode_psd(
    group: &mut BenchmarkGroup<'_, WallTime>,
    size: usize,
    words: &[f32],
    queries: &[f32],
) {
    let cb = Codebook::new(words, DIM).unwrap();
    let mut buf = vec![0.0f32; PreparedCodebook::required_len(size, DIM)];
    let fast = PreparedCodebook::prepare(&cb, &mut buf).unwrap();
    bench_batch_and_prepared(group, size, (&cb, &fast), queries, "_psd");
}

/// Encoding `queries` as one batch with the plain codebook and with its
/// prepared form: benchmarks `batch{suffix}` and `prepared{suffix}`.
fn bench_batch_and_prepared(
    group: &mut BenchmarkGroup<'_, WallTime>,
    size: usize,
    (cb, fast): (&Codebook<'_>, &PreparedCodebook<'_>),
    queries: &[f32],
    suffix: &str,
) {
    let mut symbols = vec![0u16; ENCODE_VECTORS];
    group.bench_with_input(
        BenchmarkId::new(format!("batch{suffix}"), size),
        &size,
        |b, _| b.iter(|| cb.encode(black_box(queries), &mut symbols).unwrap()),
    );
    group.bench_with_input(
        BenchmarkId::new(format!("prepared{suffix}"), size),
        &size,
        |b, _| b.iter(|| fast.encode(black_box(queries), &mut symbols).unwrap()),
    );
}

/// LBG training on `training`, one benchmark per codebook size.
fn bench_training(c: &mut Criterion, training: &[f32], sizes: &[usize]) {
    let mut group = c.benchmark_group("vq_lbg");
    group.sample_size(10);
    group.throughput(Throughput::Elements(TRAIN_VECTORS as u64));
    for &size in sizes {
        let params = LbgParams {
            size,
            ..LbgParams::default()
        };
        let mut t = Trainer::new(TRAIN_VECTORS, &params);
        group.bench_with_input(BenchmarkId::new("train_20000x9", size), &size, |b, _| {
            b.iter(|| t.train(black_box(training), &params).distortion)
        });
    }
    group.finish();
}
