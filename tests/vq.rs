//! Vector quantisation: exact nearest-codeword encoding against a brute-force
//! argmin, and LBG training (Linde, Buzo & Gray 1980) properties.

use crate::util;
use intent::core::vq::{
    lbg, required_history_len, squared_distance, Codebook, LbgParams, LbgReport, LbgStep,
    LbgWorkspace, PreparedCodebook, SplitSchedule,
};
use intent::core::Error;
use proptest::prelude::*;
use rand::Rng;

/// Relative allowance between an f32 centroid and an f64 mean: one f32
/// rounding of values of order one, plus the f64 sum's rounding.
const CENTROID_ROUNDING: f64 = 1e-6;

/// Independent brute-force argmin: distances summed in f32 from component 0
/// upward (the documented exact distance), first index among equals.
fn brute_nearest(codewords: &[f32], dim: usize, x: &[f32]) -> (usize, f32) {
    let mut best = (0usize, f32::INFINITY);
    for i in 0..codewords.len() / dim {
        let mut d = 0.0f32;
        for k in 0..dim {
            let t = x[k] - codewords[i * dim + k];
            d += t * t;
        }
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}

/// Owns the buffers one training run needs.
struct Trainer {
    f64s: Vec<f64>,
    f32s: Vec<f32>,
    u16s: Vec<u16>,
    history: Vec<LbgStep>,
    codebook: Vec<f32>,
}

impl Trainer {
    fn new(n: usize, dim: usize, params: &LbgParams) -> Self {
        let len = LbgWorkspace::required_len(n, dim, params.size);
        Self {
            f64s: vec![0.0; len.f64s],
            f32s: vec![0.0; len.f32s],
            u16s: vec![0; len.u16s],
            history: vec![LbgStep::default(); required_history_len(params)],
            codebook: vec![0.0; params.size * dim],
        }
    }

    fn train(
        &mut self,
        vectors: &[f32],
        dim: usize,
        params: &LbgParams,
    ) -> Result<LbgReport, Error> {
        let workspace = LbgWorkspace {
            f64s: &mut self.f64s,
            f32s: &mut self.f32s,
            u16s: &mut self.u16s,
        };
        lbg::train(
            vectors,
            dim,
            params,
            &mut self.codebook,
            workspace,
            &mut self.history,
        )
    }
}

fn train(vectors: &[f32], dim: usize, params: &LbgParams) -> (Trainer, LbgReport) {
    let mut t = Trainer::new(vectors.len() / dim, dim, params);
    let report = t.train(vectors, dim, params).unwrap();
    (t, report)
}

/// `n` vectors of `dim` components from `centres.len() / dim` Gaussian-ish
/// clusters (sum of uniforms) of half-width `spread`.
fn mixture(seed: u64, n: usize, dim: usize, centres: &[f32], spread: f32) -> Vec<f32> {
    let mut rng = util::rng(seed);
    let k = centres.len() / dim;
    let mut out = Vec::with_capacity(n * dim);
    for _ in 0..n {
        let c = rng.random_range(0..k);
        for d in 0..dim {
            let noise: f32 = (0..3)
                .map(|_| rng.random_range(-spread..spread))
                .sum::<f32>()
                / 3.0;
            out.push(centres[c * dim + d] + noise);
        }
    }
    out
}

fn assert_history_monotone(history: &[LbgStep]) {
    for w in history.windows(2) {
        if w[0].codewords == w[1].codewords {
            assert!(
                w[1].distortion <= w[0].distortion,
                "distortion rose within size {}: {} -> {}",
                w[0].codewords,
                w[0].distortion,
                w[1].distortion
            );
        }
    }
}

/// Codewords that at least one training vector is nearest to, and whether
/// all codewords are pairwise different.
fn live_and_distinct(codebook: &[f32], dim: usize, vectors: &[f32]) -> (usize, bool) {
    let size = codebook.len() / dim;
    let mut used = vec![false; size];
    for x in vectors.chunks_exact(dim) {
        used[brute_nearest(codebook, dim, x).0] = true;
    }
    let rows: Vec<&[f32]> = codebook.chunks_exact(dim).collect();
    let distinct = (0..size).all(|i| (0..i).all(|j| rows[i] != rows[j]));
    (used.iter().filter(|u| **u).count(), distinct)
}

#[test]
fn squared_distance_by_hand() {
    assert_eq!(squared_distance(&[1.0, -2.0, 3.0], &[1.0, 2.0, 0.0]), 25.0);
    assert_eq!(squared_distance(&[], &[]), 0.0);
}

#[test]
fn nearest_by_hand_and_ties_go_to_the_lowest_index() {
    // Codewords 1 and 3 are equal; 0.5 is equidistant from 0 and 1.
    let words = [0.0, 1.0, 5.0, 1.0];
    let cb = Codebook::new(&words, 1).unwrap();
    assert_eq!(cb.nearest(&[0.9]).unwrap().index, 1);
    assert_eq!(cb.nearest(&[0.5]).unwrap().index, 0);
    assert_eq!(cb.nearest(&[4.0]).unwrap().index, 2);
    assert_eq!(cb.codeword(2), Some(&[5.0f32][..]));
    assert_eq!(cb.codeword(4), None);
    assert_eq!(cb.codeword(usize::MAX), None);
    let mut symbols = [9u16; 20];
    let vectors: Vec<f32> = (0..20).map(|i| i as f32 * 0.25).collect();
    cb.encode(&vectors, &mut symbols).unwrap();
    for (x, s) in vectors.iter().zip(symbols) {
        assert_eq!(usize::from(s), brute_nearest(&words, 1, &[*x]).0, "x = {x}");
    }
}

fn codebook_strategy() -> impl Strategy<Value = (usize, Vec<f32>, Vec<f32>)> {
    // Small integers make exact ties common. `dim` covers the fixed-size
    // tiled kernels (5, 9, 17), the run-time tiled kernel (≤ 32) and the
    // row-scan fallback (> 32).
    (
        prop_oneof![1usize..=12, 16usize..=18, 30usize..=40],
        1usize..=70,
        0usize..=60,
        any::<bool>(),
    )
        .prop_flat_map(|(dim, size, n, small_ints)| {
            let value = if small_ints {
                (-2i8..=2).prop_map(f32::from).boxed()
            } else {
                (-1.0e3f32..1.0e3).boxed()
            };
            (
                Just(dim),
                proptest::collection::vec(value.clone(), size * dim),
                proptest::collection::vec(value, n * dim),
            )
        })
}

/// Checks every entry point of a [`PreparedCodebook`] of `words` against
/// the brute-force argmin: same index (ties to the lowest original index)
/// and the same distance bits.
fn check_prepared(words: &[f32], dim: usize, vectors: &[f32]) -> Result<(), TestCaseError> {
    let cb = Codebook::new(words, dim).unwrap();
    let mut buf = vec![f32::NAN; PreparedCodebook::required_len(cb.size(), dim)];
    let fast = PreparedCodebook::prepare(&cb, &mut buf).unwrap();
    prop_assert_eq!((fast.size(), fast.dim()), (cb.size(), dim));
    let n = vectors.len() / dim;
    let mut symbols = vec![u16::MAX; n];
    fast.encode(vectors, &mut symbols).unwrap();
    let mut sum = 0.0f64;
    for (i, x) in vectors.chunks_exact(dim).enumerate() {
        let (index, distance) = brute_nearest(words, dim, x);
        prop_assert_eq!(usize::from(symbols[i]), index, "vector {}", i);
        let one = fast.nearest(x).unwrap();
        prop_assert_eq!(one.index, index, "vector {}", i);
        prop_assert_eq!(one.distance.to_bits(), distance.to_bits());
        sum += f64::from(distance);
    }
    if n > 0 {
        prop_assert_eq!(fast.distortion(vectors).unwrap(), sum / n as f64);
    }
    Ok(())
}

/// Vectors like PSD frames: log-normal components times a shared per-vector
/// scale spanning many decades (down to subnormal products), with repeated
/// codewords and inputs equal to codewords to force ties.
fn wide_scale_strategy() -> impl Strategy<Value = (usize, Vec<f32>, Vec<f32>)> {
    let vector = |dim: usize| {
        (-30.0f32..30.0, proptest::collection::vec(-2.0f32..2.0, dim)).prop_map(
            |(decades, logs)| {
                let scale = 10f32.powf(decades);
                logs.iter().map(|g| scale * g.exp()).collect::<Vec<f32>>()
            },
        )
    };
    (
        prop_oneof![1usize..=6, Just(9usize), Just(17usize), 18usize..=20],
        1usize..=40,
        0usize..=40,
    )
        .prop_flat_map(move |(dim, size, n)| {
            (
                Just(dim),
                proptest::collection::vec(vector(dim), size),
                proptest::collection::vec((vector(dim), any::<Option<prop::sample::Index>>()), n),
            )
        })
        .prop_map(|(dim, words, inputs)| {
            // Duplicate every third codeword at a later index.
            let mut flat: Vec<f32> = words.concat();
            for w in words.iter().step_by(3) {
                flat.extend_from_slice(w);
            }
            let size = flat.len() / dim;
            let mut vectors = Vec::new();
            for (v, copy) in inputs {
                match copy {
                    Some(ix) => {
                        let i = ix.index(size);
                        vectors.extend_from_slice(&flat[i * dim..(i + 1) * dim]);
                    }
                    None => vectors.extend_from_slice(&v),
                }
            }
            (dim, flat, vectors)
        })
}

/// Codewords and inputs a few small steps from one large common offset:
/// norms differ by far less than the offset, so the norm bound is tested
/// where f32 rounding of the distances matters, and small-integer steps make
/// exact ties between codewords of different norm common.
fn offset_strategy() -> impl Strategy<Value = (usize, Vec<f32>, Vec<f32>)> {
    (
        prop_oneof![1usize..=4, Just(5usize), Just(9usize), Just(17usize)],
        1usize..=40,
        0usize..=40,
        prop_oneof![
            Just(1.0e-3f32),
            Just(1.0f32),
            Just(1.0e-30f32),
            Just(2.0f32)
        ],
        prop_oneof![
            Just(0.0f32),
            Just(1.0e3f32),
            Just(-3.0e5f32),
            Just(1.0e30f32)
        ],
    )
        .prop_flat_map(|(dim, size, n, step, offset)| {
            let value = (-2i8..=2).prop_map(move |k| offset + step * f32::from(k));
            (
                Just(dim),
                proptest::collection::vec(value.clone(), size * dim),
                proptest::collection::vec(value, n * dim),
            )
        })
}

proptest! {
    #[test]
    fn encoding_equals_brute_force_argmin((dim, words, vectors) in codebook_strategy()) {
        let cb = Codebook::new(&words, dim).unwrap();
        let n = vectors.len() / dim;
        let mut symbols = vec![u16::MAX; n];
        cb.encode(&vectors, &mut symbols).unwrap();
        let mut sum = 0.0f64;
        for (i, x) in vectors.chunks_exact(dim).enumerate() {
            let (index, distance) = brute_nearest(&words, dim, x);
            prop_assert_eq!(usize::from(symbols[i]), index, "vector {}", i);
            let one = cb.nearest(x).unwrap();
            prop_assert_eq!(one.index, index);
            prop_assert_eq!(one.distance.to_bits(), distance.to_bits());
            sum += f64::from(distance);
        }
        if n > 0 {
            let d = cb.distortion(&vectors).unwrap();
            prop_assert_eq!(d, sum / n as f64);
        }
        check_prepared(&words, dim, &vectors)?;
    }

    #[test]
    fn prepared_equals_brute_force_on_wide_scales((dim, words, vectors) in wide_scale_strategy()) {
        check_prepared(&words, dim, &vectors)?;
    }

    #[test]
    fn prepared_equals_brute_force_near_a_large_offset((dim, words, vectors) in offset_strategy()) {
        check_prepared(&words, dim, &vectors)?;
    }

    #[test]
    fn lloyd_never_raises_the_distortion(
        seed in 0u64..1000, size in 1usize..=24, dim in 1usize..=9, n_extra in 0usize..200,
    ) {
        let mut rng = util::rng(seed);
        let n = size + n_extra;
        let vectors = util::uniform_f32(&mut rng, n * dim, -1.0, 1.0);
        let params = LbgParams { size, seed, ..LbgParams::default() };
        let (t, report) = train(&vectors, dim, &params);
        assert_history_monotone(&t.history[..report.history_len]);
        prop_assert_eq!(report.history_len, report.history_total);
        prop_assert_eq!(t.history[report.history_len - 1].distortion, report.distortion);
        prop_assert_eq!(t.history[report.history_len - 1].codewords, size);
        let cb = Codebook::new(&t.codebook, dim).unwrap();
        prop_assert_eq!(cb.distortion(&vectors).unwrap(), report.distortion);
        let (live, distinct) = live_and_distinct(&t.codebook, dim, &vectors);
        prop_assert_eq!(live, size);
        prop_assert!(distinct);
        prop_assert_eq!(report.dead_codewords, 0);
    }
}

#[test]
fn huge_finite_inputs_give_infinite_distances_not_errors() {
    // (3e38)² overflows f32: every distance is +∞, so the lowest index wins.
    let words = [0.0f32, 0.0, 1.0, 1.0];
    let cb = Codebook::new(&words, 2).unwrap();
    let vectors = vec![3.0e38f32; 2 * 17];
    let mut symbols = vec![7u16; 17];
    cb.encode(&vectors, &mut symbols).unwrap();
    assert!(symbols.iter().all(|s| *s == 0));
    assert_eq!(cb.distortion(&vectors).unwrap(), f64::INFINITY);
}

#[test]
fn encoding_rejects_non_finite_input_with_its_index() {
    let words = [0.0f32, 0.0, 1.0, 1.0];
    let cb = Codebook::new(&words, 2).unwrap();
    // Index 5 lies in the first tile of 16; index 2 * 17 + 1 in the remainder.
    for (at, bad) in [
        (5usize, f32::NAN),
        (35, f32::INFINITY),
        (3, f32::NEG_INFINITY),
    ] {
        let mut vectors = vec![0.5f32; 2 * 18];
        vectors[at] = bad;
        let mut symbols = vec![0u16; 18];
        assert_eq!(
            cb.encode(&vectors, &mut symbols),
            Err(Error::NonFinite {
                what: "vectors",
                index: at
            })
        );
        assert_eq!(
            cb.distortion(&vectors),
            Err(Error::NonFinite {
                what: "vectors",
                index: at
            })
        );
    }
    assert!(matches!(
        cb.nearest(&[f32::NAN, 0.0]),
        Err(Error::NonFinite { .. })
    ));
}

#[test]
fn prepared_handles_non_finite_and_overflowing_input() {
    let words = [0.0f32, 0.0, 1.0, 1.0, -1.0, 2.0];
    let cb = Codebook::new(&words, 2).unwrap();
    let mut buf = vec![0.0; PreparedCodebook::required_len(3, 2)];
    let fast = PreparedCodebook::prepare(&cb, &mut buf).unwrap();
    for (at, bad) in [
        (5usize, f32::NAN),
        (35, f32::INFINITY),
        (3, f32::NEG_INFINITY),
    ] {
        let mut vectors = vec![0.5f32; 2 * 18];
        vectors[at] = bad;
        let mut symbols = vec![0u16; 18];
        let expected = Error::NonFinite {
            what: "vectors",
            index: at,
        };
        assert_eq!(fast.encode(&vectors, &mut symbols), Err(expected));
        assert_eq!(cb.encode(&vectors, &mut symbols), Err(expected));
        assert_eq!(fast.distortion(&vectors), Err(expected));
    }
    assert_eq!(
        fast.nearest(&[1.0, f32::NAN]),
        Err(Error::NonFinite {
            what: "vector",
            index: 1
        })
    );
    // Every distance overflows to +∞: the lowest original index wins.
    let huge = vec![3.0e38f32; 2 * 17];
    let mut symbols = vec![7u16; 17];
    fast.encode(&huge, &mut symbols).unwrap();
    assert!(symbols.iter().all(|s| *s == 0));
    assert_eq!(fast.distortion(&huge).unwrap(), f64::INFINITY);
    let far = fast.nearest(&[-3.0e38, -3.0e38]).unwrap();
    assert_eq!((far.index, far.distance), (0, f32::INFINITY));
}

#[test]
fn prepared_large_codebook_equals_brute_force() {
    // 600 codewords = 75 blocks: the binary-search start (> 64 blocks) and
    // long pruned scans in both directions.
    let mut rng = util::rng(77);
    let dim = 9;
    let mut psd = |n: usize| -> Vec<f32> {
        (0..n)
            .flat_map(|_| {
                let scale = 10f32.powf(rng.random_range(-6.0..6.0));
                (0..dim)
                    .map(|_| scale * rng.random_range(-1.5f32..1.5).exp())
                    .collect::<Vec<f32>>()
            })
            .collect()
    };
    let words = psd(600);
    let vectors = psd(3000);
    check_prepared(&words, dim, &vectors).unwrap();
}

#[test]
fn prepared_size_errors() {
    let cb = Codebook::new(&[0.0, 1.0, 2.0], 1).unwrap();
    assert_eq!(PreparedCodebook::required_len(3, 1), 18);
    assert_eq!(PreparedCodebook::required_len(9, 1), 36);
    assert_eq!(PreparedCodebook::required_len(1, usize::MAX), usize::MAX);
    let mut short = vec![0.0f32; 17];
    assert_eq!(
        PreparedCodebook::prepare(&cb, &mut short).unwrap_err(),
        Error::BufferTooSmall {
            what: "prepared codebook buffer",
            required: 18,
            actual: 17
        }
    );
    let mut buf = vec![0.0f32; 40];
    let fast = PreparedCodebook::prepare(&cb, &mut buf).unwrap();
    let mut symbols = [0u16; 2];
    assert_eq!(
        fast.encode(&[0.0, 1.0, 2.0], &mut symbols),
        Err(Error::LengthMismatch {
            what: "symbols",
            expected: 3,
            actual: 2
        })
    );
    assert!(matches!(
        fast.nearest(&[0.0, 1.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert_eq!(fast.distortion(&[]), Err(Error::Empty { what: "vectors" }));
}

#[test]
fn codebook_and_encoding_size_errors() {
    assert_eq!(
        Codebook::new(&[1.0], 0).unwrap_err(),
        Error::ZeroSize { what: "dim" }
    );
    assert_eq!(
        Codebook::new(&[], 2).unwrap_err(),
        Error::Empty { what: "codewords" }
    );
    assert!(matches!(
        Codebook::new(&[1.0, 2.0, 3.0], 2),
        Err(Error::LengthMismatch {
            what: "codewords",
            ..
        })
    ));
    assert_eq!(
        Codebook::new(&[0.0, f32::NAN], 1).unwrap_err(),
        Error::NonFinite {
            what: "codewords",
            index: 1
        }
    );
    let too_many = vec![0.0f32; 65_537];
    assert!(matches!(
        Codebook::new(&too_many, 1),
        Err(Error::OutOfRange { .. })
    ));
    let cb = Codebook::new(&[0.0, 1.0], 1).unwrap();
    let mut symbols = [0u16; 2];
    assert!(matches!(
        cb.encode(&[0.0, 1.0, 2.0], &mut symbols),
        Err(Error::LengthMismatch {
            what: "symbols",
            expected: 3,
            actual: 2
        })
    ));
    assert!(matches!(
        cb.nearest(&[0.0, 1.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert_eq!(cb.distortion(&[]), Err(Error::Empty { what: "vectors" }));
    let cb2 = Codebook::new(&[0.0, 1.0], 2).unwrap();
    assert!(matches!(
        cb2.encode(&[0.0, 1.0, 2.0], &mut symbols),
        Err(Error::LengthMismatch {
            what: "vectors",
            ..
        })
    ));
}

#[test]
fn size_one_codebook_is_the_mean() {
    let mut rng = util::rng(11);
    let dim = 9;
    let n = 500;
    let vectors = util::uniform_f32(&mut rng, n * dim, -3.0, 5.0);
    let params = LbgParams {
        size: 1,
        ..LbgParams::default()
    };
    let (t, report) = train(&vectors, dim, &params);
    for k in 0..dim {
        let mean: f64 = vectors
            .iter()
            .skip(k)
            .step_by(dim)
            .map(|v| f64::from(*v))
            .sum::<f64>()
            / n as f64;
        let c = f64::from(t.codebook[k]);
        assert!(
            (c - mean).abs() <= CENTROID_ROUNDING * mean.abs().max(1.0),
            "{c} vs {mean}"
        );
    }
    assert!(report.converged);
    assert_eq!(report.history_len, 1);
    assert_eq!(report.iterations, 0);
}

#[test]
fn two_well_separated_clusters_are_found() {
    let dim = 9;
    let mut centres = vec![0.0f32; 2 * dim];
    centres[dim..].fill(10.0);
    let vectors = mixture(3, 400, dim, &centres, 1.0);
    let params = LbgParams {
        size: 2,
        ..LbgParams::default()
    };
    let (t, report) = train(&vectors, dim, &params);
    assert!(report.converged);
    // Each codeword sits at one cluster's sample mean; compare with the
    // labels known from the generator (cluster = side of the midpoint 5).
    let cb = Codebook::new(&t.codebook, dim).unwrap();
    let low = cb.nearest(&centres[..dim]).unwrap().index;
    let high = cb.nearest(&centres[dim..]).unwrap().index;
    assert_ne!(low, high);
    for (centre, index) in [(0.0f32, low), (10.0, high)] {
        let members: Vec<&[f32]> = vectors
            .chunks_exact(dim)
            .filter(|x| (x[0] - centre).abs() < 5.0)
            .collect();
        for k in 0..dim {
            let mean: f64 =
                members.iter().map(|x| f64::from(x[k])).sum::<f64>() / members.len() as f64;
            let c = f64::from(t.codebook[index * dim + k]);
            assert!(
                (c - mean).abs() <= CENTROID_ROUNDING * 10.0,
                "{c} vs {mean}"
            );
        }
    }
}

#[test]
fn sizes_that_are_not_powers_of_two_have_exactly_that_many_live_codewords() {
    let dim = 9;
    let mut rng = util::rng(5);
    let vectors = util::uniform_f32(&mut rng, 3000 * dim, 0.0, 1.0);
    for size in [3usize, 5, 12, 33, 100] {
        let params = LbgParams {
            size,
            ..LbgParams::default()
        };
        let (t, report) = train(&vectors, dim, &params);
        assert_eq!(t.codebook.len(), size * dim);
        let (live, distinct) = live_and_distinct(&t.codebook, dim, &vectors);
        assert_eq!(live, size, "size {size}");
        assert!(distinct, "size {size}");
        assert_eq!(report.dead_codewords, 0);
        assert_history_monotone(&t.history[..report.history_len]);
        assert_eq!(t.history[report.history_len - 1].codewords, size);
    }
}

#[test]
fn empty_cells_are_refilled_on_duplicated_data() {
    // 100 copies of 0, 100 of 1, and single 5 and 6. Splitting a codeword
    // that sits exactly on the copies of 0 leaves one half empty (all
    // copies tie and go to the lower index); only refilling puts a codeword
    // on each of the four values.
    let mut vectors = vec![0.0f32; 100];
    vectors.extend(std::iter::repeat_n(1.0f32, 100));
    vectors.extend([5.0f32, 6.0]);
    for schedule in [SplitSchedule::Double, SplitSchedule::WorstHalf] {
        for seed in 0..4 {
            let params = LbgParams {
                size: 4,
                schedule,
                seed,
                ..LbgParams::default()
            };
            let (t, report) = train(&vectors, 1, &params);
            assert_eq!(report.dead_codewords, 0, "{schedule:?} seed {seed}");
            let mut words = t.codebook.clone();
            words.sort_by(f32::total_cmp);
            assert_eq!(words, [0.0, 1.0, 5.0, 6.0], "{schedule:?} seed {seed}");
            assert_eq!(report.distortion, 0.0);
            assert_history_monotone(&t.history[..report.history_len]);
        }
    }
}

#[test]
fn fewer_distinct_vectors_than_codewords_are_reported_dead() {
    let vectors = [2.0f32, 2.0, 2.0, 7.0, 7.0];
    let params = LbgParams {
        size: 4,
        ..LbgParams::default()
    };
    let (t, report) = train(&vectors, 1, &params);
    assert_eq!(report.dead_codewords, 2);
    assert_eq!(report.distortion, 0.0);
    assert!(t.codebook.iter().all(|c| c.is_finite()));
}

#[test]
fn training_is_deterministic_for_a_seed() {
    let dim = 9;
    let mut rng = util::rng(21);
    let vectors = util::uniform_f32(&mut rng, 2000 * dim, 0.0, 1.0);
    let params = LbgParams {
        size: 40,
        seed: 77,
        ..LbgParams::default()
    };
    let (a, ra) = train(&vectors, dim, &params);
    let (b, rb) = train(&vectors, dim, &params);
    assert_eq!(ra, rb);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.codebook), bits(&b.codebook));
    assert_eq!(a.history, b.history);
}

#[test]
fn a_short_history_buffer_truncates_without_error() {
    let dim = 3;
    let mut rng = util::rng(2);
    let vectors = util::uniform_f32(&mut rng, 300 * dim, 0.0, 1.0);
    let params = LbgParams {
        size: 8,
        ..LbgParams::default()
    };
    let (full, full_report) = train(&vectors, dim, &params);
    let mut t = Trainer::new(300, dim, &params);
    t.history.truncate(2);
    let report = t.train(&vectors, dim, &params).unwrap();
    assert_eq!(report.history_len, 2);
    assert_eq!(report.history_total, full_report.history_len);
    assert_eq!(t.history[..], full.history[..2]);
    assert_eq!(t.codebook, full.codebook);
}

#[test]
fn max_iter_zero_is_not_converged_but_gives_a_live_codebook() {
    let dim = 2;
    let mut rng = util::rng(4);
    let vectors = util::uniform_f32(&mut rng, 200 * dim, 0.0, 1.0);
    let params = LbgParams {
        size: 6,
        max_iter: 0,
        ..LbgParams::default()
    };
    let (t, report) = train(&vectors, dim, &params);
    assert!(!report.converged);
    assert_eq!(report.iterations, 0);
    assert_eq!(live_and_distinct(&t.codebook, dim, &vectors), (6, true));
}

#[test]
fn training_errors_are_specific() {
    let dim = 2;
    let vectors = [0.0f32, 1.0, 2.0, 3.0, 4.0, 5.0];
    let params = LbgParams {
        size: 2,
        ..LbgParams::default()
    };
    let run = |vectors: &[f32], dim: usize, params: &LbgParams| {
        let mut t = Trainer::new(vectors.len() / dim.max(1), dim, params);
        t.train(vectors, dim, params)
    };
    assert_eq!(
        run(&vectors, dim, &LbgParams { size: 4, ..params }),
        Err(Error::TooFewVectors {
            vectors: 3,
            codewords: 4
        })
    );
    let mut nan = vectors;
    nan[3] = f32::NAN;
    assert_eq!(
        run(&nan, dim, &params),
        Err(Error::NonFinite {
            what: "vectors",
            index: 3
        })
    );
    assert_eq!(
        run(&vectors, 0, &params),
        Err(Error::ZeroSize { what: "dim" })
    );
    assert_eq!(
        run(&vectors, dim, &LbgParams { size: 0, ..params }),
        Err(Error::ZeroSize { what: "size" })
    );
    assert!(matches!(
        run(&vectors[..5], dim, &params),
        Err(Error::LengthMismatch {
            what: "vectors",
            ..
        })
    ));
    for bad in [
        LbgParams {
            tol: -1.0,
            ..params
        },
        LbgParams {
            tol: f64::NAN,
            ..params
        },
        LbgParams {
            split_epsilon: 0.0,
            ..params
        },
        LbgParams {
            split_epsilon: 1.0,
            ..params
        },
        LbgParams {
            size: 65_537,
            ..params
        },
    ] {
        assert!(
            matches!(run(&vectors, dim, &bad), Err(Error::OutOfRange { .. })),
            "{bad:?}"
        );
    }
    // Wrong buffers.
    let mut t = Trainer::new(3, dim, &params);
    t.codebook.pop();
    assert!(matches!(
        t.train(&vectors, dim, &params),
        Err(Error::LengthMismatch {
            what: "codebook",
            ..
        })
    ));
    let mut t = Trainer::new(3, dim, &params);
    t.u16s.pop();
    assert!(matches!(
        t.train(&vectors, dim, &params),
        Err(Error::BufferTooSmall {
            what: "workspace.u16s",
            ..
        })
    ));
    let mut t = Trainer::new(3, dim, &params);
    t.f64s.pop();
    assert!(matches!(
        t.train(&vectors, dim, &params),
        Err(Error::BufferTooSmall {
            what: "workspace.f64s",
            ..
        })
    ));
    let mut t = Trainer::new(3, dim, &params);
    t.f32s.pop();
    assert!(matches!(
        t.train(&vectors, dim, &params),
        Err(Error::BufferTooSmall {
            what: "workspace.f32s",
            ..
        })
    ));
}

#[test]
fn history_bound_counts_the_rounds_of_each_schedule() {
    let p = |size, schedule| LbgParams {
        size,
        max_iter: 10,
        schedule,
        ..LbgParams::default()
    };
    assert_eq!(required_history_len(&p(1, SplitSchedule::Double)), 1);
    assert_eq!(required_history_len(&p(2, SplitSchedule::Double)), 12);
    // Double: 1 → 2 → 4 → 5; worst half: 1 → 2 → 3 → 5 → 8.
    assert_eq!(
        required_history_len(&p(5, SplitSchedule::Double)),
        1 + 3 * 11
    );
    assert_eq!(
        required_history_len(&p(8, SplitSchedule::WorstHalf)),
        1 + 4 * 11
    );
}

#[test]
fn both_schedules_visit_the_documented_sizes_and_stay_monotone() {
    let dim = 4;
    let mut rng = util::rng(8);
    let vectors = util::uniform_f32(&mut rng, 1000 * dim, 0.0, 1.0);
    for (schedule, sizes) in [
        (SplitSchedule::Double, vec![1usize, 2, 4, 8, 16, 20]),
        (SplitSchedule::WorstHalf, vec![1, 2, 3, 5, 8, 12, 18, 20]),
    ] {
        let params = LbgParams {
            size: 20,
            schedule,
            ..LbgParams::default()
        };
        let (t, report) = train(&vectors, dim, &params);
        let history = &t.history[..report.history_len];
        let mut seen: Vec<usize> = history.iter().map(|h| h.codewords).collect();
        seen.dedup();
        assert_eq!(seen, sizes, "{schedule:?}");
        assert_history_monotone(history);
        assert_eq!(live_and_distinct(&t.codebook, dim, &vectors), (20, true));
    }
}
