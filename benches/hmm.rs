//! Benchmarks of the hmm module: scaled forward of one model, the classifier
//! (four class models over the same window, lock-step) and Baum–Welch, for
//! the paper's shape (N = 5 left-right, S = 2 streams, M = 32 symbols).

use criterion::{BenchmarkId, Criterion, Throughput};
use intent::core::hmm::*;
use intent::core::rng::SplitMix64;
use std::hint::black_box;

const N: usize = 5;
const MS: [usize; 2] = [32, 32];

struct Owned {
    start: Vec<f64>,
    trans: Vec<f64>,
    emis: Vec<f64>,
}

fn model(seed: u64) -> Owned {
    let shape = Shape::new(N, &MS).unwrap();
    let mut m = Owned {
        start: vec![0.0; N],
        trans: vec![0.0; N * N],
        emis: vec![0.0; shape.emission_len()],
    };
    init_random(
        &shape,
        Topology::default(),
        seed,
        &mut m.start,
        &mut m.trans,
        &mut m.emis,
    )
    .unwrap();
    m
}

fn symbols(seed: u64, t: usize) -> Vec<u16> {
    let mut r = SplitMix64::new(seed);
    (0..t * MS.len()).map(|_| r.next_below(32) as u16).collect()
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let shape = Shape::new(N, &MS).unwrap();
    let owned: Vec<Owned> = (0..4).map(|k| model(1 + k)).collect();
    let views: Vec<HmmView<'_>> = owned
        .iter()
        .map(|m| HmmView::new(shape, &m.start, &m.trans, &m.emis).unwrap())
        .collect();
    let mut work = vec![0.0; 2 * N];

    let mut group = c.benchmark_group("hmm_forward_n5_s2_m32");
    for t in [40usize, 10_000] {
        let obs = symbols(7, t);
        let window = Window::new(&obs, 2).unwrap();
        group.throughput(Throughput::Elements(t as u64));
        group.bench_with_input(BenchmarkId::new("one_model_symbols", t), &t, |b, _| {
            b.iter(|| log_likelihood(&views[0], black_box(&window), &mut work).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("log_space_symbols", t), &t, |b, _| {
            b.iter(|| log_likelihood_log_space(&views[0], black_box(&window), &mut work).unwrap())
        });
    }
    group.finish();

    let mut group = c.benchmark_group("hmm_classifier_4x_n5_s2_m32");
    let mut log_priors = [0.0; 4];
    uniform_log_priors(&mut log_priors);
    let classifier = Classifier::new(&views, &log_priors).unwrap();
    let mut buffer = vec![0.0; Classifier::packed_len(&views)];
    let packed = Classifier::new_packed(&views, &log_priors, &mut buffer).unwrap();
    let (mut ll, mut post) = ([0.0; 4], [0.0; 4]);
    for t in [40usize, 10_000] {
        let obs = symbols(8, t);
        let window = Window::new(&obs, 2).unwrap();
        group.throughput(Throughput::Elements(4 * t as u64));
        for (name, c) in [
            ("model_steps", &classifier),
            ("packed_model_steps", &packed),
        ] {
            group.bench_with_input(BenchmarkId::new(name, t), &t, |b, _| {
                b.iter(|| {
                    c.classify(black_box(&window), &mut work, &mut ll, &mut post)
                        .unwrap()
                })
            });
        }
    }
    group.finish();

    // Baum–Welch: 200 sequences × 40 symbol pairs, 20 iterations (tol 0 so
    // all 20 run); throughput in symbol-pair·iterations.
    let mut group = c.benchmark_group("hmm_baum_welch_200x40_n5_s2_m32");
    group.sample_size(10);
    let lengths = vec![40usize; 200];
    let obs = symbols(9, 200 * 40);
    let data = Sequences::new(&obs, &lengths, 2).unwrap();
    let mut workspace = vec![0.0; baum_welch_workspace_len(&shape, 40)];
    let mut history = vec![0.0; 20];
    let settings = BaumWelchSettings {
        max_iterations: 20,
        tol: 0.0,
        fixed_start: Some(0),
        ..Default::default()
    };
    group.throughput(Throughput::Elements(200 * 40 * 20));
    group.bench_function("symbol_iterations", |b| {
        b.iter(|| {
            let mut m = model(11);
            let mut hmm = HmmMut::new(shape, &mut m.start, &mut m.trans, &mut m.emis).unwrap();
            baum_welch(&mut hmm, &data, &settings, &mut workspace, &mut history).unwrap()
        })
    });
    group.finish();
}
