//! Benchmarks of the online recogniser: amortised cost per sample, the cost
//! of a push that does not complete a frame, and of one that does (two PSDs,
//! two encodings, four window scores). M = 256 codewords, 4 classes, N = 5.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, Throughput};
use intent::core::hmm::{init_random, HmmView, Shape, Topology};
use intent::core::recognizer::{Recognizer, RecognizerConfig, RecognizerModel};
use intent::core::vq::{Codebook, PreparedCodebook};
use intent::core::Vec2;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const CODEWORDS: usize = 256;
const CLASSES: usize = 4;

struct Parts {
    book: Vec<f32>,
    params: Vec<Vec<f64>>,
    symbols: [usize; 2],
}

fn parts() -> Parts {
    let mut rng = StdRng::seed_from_u64(11);
    // PSD-like codewords: a per-codeword scale over four decades.
    let book = (0..CODEWORDS)
        .flat_map(|_| {
            let scale = 10f32.powf(rng.random_range(-7.0..-3.0));
            (0..9)
                .map(|_| scale * rng.random_range(0.1..1.0f32))
                .collect::<Vec<_>>()
        })
        .collect();
    let symbols = [CODEWORDS, CODEWORDS];
    let shape = Shape::new(5, &symbols).unwrap();
    let params = (0..CLASSES as u64)
        .map(|c| {
            let mut s = vec![0.0; shape.start_len()];
            let mut t = vec![0.0; shape.transition_len()];
            let mut e = vec![0.0; shape.emission_len()];
            init_random(
                &shape,
                Topology::LeftRight { max_jump: 1 },
                c,
                &mut s,
                &mut t,
                &mut e,
            )
            .unwrap();
            [s, t, e].concat()
        })
        .collect();
    Parts {
        book,
        params,
        symbols,
    }
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let p = parts();
    let shape = Shape::new(5, &p.symbols).unwrap();
    let (sl, tl) = (shape.start_len(), shape.transition_len());
    let views: Vec<HmmView> = p
        .params
        .iter()
        .map(|x| HmmView::new(shape, &x[..sl], &x[sl..sl + tl], &x[sl + tl..]).unwrap())
        .collect();
    let book = Codebook::new(&p.book, 9).unwrap();
    let priors = [-(4f64.ln()); CLASSES];
    let mut buffer = vec![0.0f32; PreparedCodebook::required_len(CODEWORDS, 9)];
    let prepared = PreparedCodebook::prepare(&book, &mut buffer).unwrap();
    let model = RecognizerModel::new_prepared(prepared, prepared, &views, &priors).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    let velocities: Vec<Vec2> = (0..8 * 1024)
        .map(|_| Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)))
        .collect();
    let stream = Stream {
        model: &model,
        config: RecognizerConfig::default(),
        velocities: &velocities,
        reference: Vec2::new(0.8, 0.6),
    };

    let mut group = c.benchmark_group("recognizer");
    group.throughput(Throughput::Elements(velocities.len() as u64));
    bench_stream(&mut group, &stream);
    group.throughput(Throughput::Elements(1));
    bench_one_push(&mut group, &stream, "push_without_frame", false);
    bench_one_push(&mut group, &stream, "push_completing_frame", true);
    group.finish();
}

/// What the recogniser benchmarks feed: a model, its settings, and a
/// stream of velocities (m/s) under one reference direction.
struct Stream<'a> {
    model: &'a RecognizerModel<'a>,
    config: RecognizerConfig,
    velocities: &'a [Vec2],
    reference: Vec2,
}

/// The whole stream pushed sample by sample, without and with scene-context
/// offsets set before every push.
fn bench_stream(group: &mut BenchmarkGroup<'_, WallTime>, s: &Stream<'_>) {
    let (model, v, d) = (s.model, s.velocities, s.reference);
    group.bench_function("push_stream_m256_c4", |b| {
        let mut r = Recognizer::new(s.config, model).unwrap();
        b.iter(|| {
            for &x in v {
                black_box(r.push(model, x, d).unwrap());
            }
        })
    });
    // The same stream with scene-context offsets set before every push (as
    // the experiment's assisted loop does): the extra cost per sample.
    let offsets: Vec<[f64; CLASSES]> = (0..v.len())
        .map(|i| {
            let mut o = [0.0; CLASSES];
            o[i % CLASSES] = -((i % 7) as f64);
            o
        })
        .collect();
    group.bench_function("push_stream_with_context_m256_c4", |b| {
        let mut r = Recognizer::new(s.config, model).unwrap();
        b.iter(|| {
            for (&x, o) in v.iter().zip(&offsets) {
                r.set_context(o).unwrap();
                black_box(r.push(model, x, d).unwrap());
            }
        })
    });
}

/// One timed push per iteration, chosen by its position in the frame hop:
/// one that completes a frame (`completes`) or one that does not.
fn bench_one_push(
    group: &mut BenchmarkGroup<'_, WallTime>,
    s: &Stream<'_>,
    name: &str,
    completes: bool,
) {
    let (model, v, d) = (s.model, s.velocities, s.reference);
    let n = v.len();
    group.bench_function(name, |b| {
        let mut r = Recognizer::new(s.config, model).unwrap();
        let mut i = 0usize;
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                let x = v[i % n];
                i += 1;
                // The k-th sample (1-based) completes a frame when k = 16 + 8j.
                let k = r.samples() + 1;
                let will_complete = k >= 16 && (k - 16) % 8 == 0;
                if will_complete == completes {
                    let t0 = Instant::now();
                    let out = black_box(r.push(model, x, d).unwrap());
                    total += t0.elapsed();
                    debug_assert_eq!(out.frame_completed, completes);
                    done += 1;
                } else {
                    black_box(r.push(model, x, d).unwrap());
                }
            }
            total
        })
    });
}
