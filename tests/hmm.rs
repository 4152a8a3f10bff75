//! Multi-stream discrete HMM (paper §3.2, eq. 5–7): scoring against brute
//! force enumeration and a log-space twin, Baum–Welch against a hand-written
//! unscaled E/M step, Viterbi on the textbook Rainy/Sunny model, the
//! classifier on sequences sampled from known models, and bad inputs.
//!
//! Every reference here (enumeration, unscaled recursions, the sampler) is
//! written independently of the crate, with `rand`'s StdRng, not the core's
//! SplitMix64.

// The references are written in the textbook's index notation on purpose.
#![allow(clippy::needless_range_loop)]

use crate::util::rng;
use intent::core::hmm::*;
use intent::core::Error;
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::Rng;

/// Enumeration and the scaled recursion agree to this relative error on the
/// probability: both sum at most N^T ≤ 3125 products of at most 2·T + 1 ≤ 13
/// factors, a few dozen roundings of 1.1e-16 each.
const BRUTE_REL: f64 = 1e-12;

/// Scaled and log-space scores of a 10,000-step sequence agree to this
/// relative error: each sums 10,000 logarithms (about −7 each) whose
/// roundings (~1e-16 relative) accumulate to ~1e-12 relative at worst.
const LONG_REL: f64 = 1e-10;

/// Baum–Welch re-estimates against the hand-written reference: the same
/// sums in a different order and with scaling; entries are O(1).
const BW_ABS: f64 = 1e-12;

/// Allowed decrease of the EM objective between iterations, relative: only
/// rounding can make it go down.
const MONOTONE_REL: f64 = 1e-9;

/// Rows produced by the M-step sum to one within a few roundings per entry.
const ROW_SUM_ABS: f64 = 1e-12;

fn rel_close(a: f64, b: f64, rel: f64) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// An owned model, in the crate's layout, plus an independent reading of it.
#[derive(Clone, Debug)]
struct Model {
    n: usize,
    ms: Vec<usize>,
    start: Vec<f64>,
    trans: Vec<f64>,
    emis: Vec<f64>,
}

impl Model {
    fn shape(&self) -> Shape<'_> {
        Shape::new(self.n, &self.ms).unwrap()
    }
    fn view(&self) -> HmmView<'_> {
        HmmView::new(self.shape(), &self.start, &self.trans, &self.emis).unwrap()
    }
    fn s(&self) -> usize {
        self.ms.len()
    }
    fn a(&self, i: usize, j: usize) -> f64 {
        self.trans[i * self.n + j]
    }
    fn offset(&self, s: usize) -> usize {
        self.n * self.ms[..s].iter().sum::<usize>()
    }
    fn b(&self, s: usize, j: usize, k: usize) -> f64 {
        self.emis[self.offset(s) + j * self.ms[s] + k]
    }
    /// Paper eq. 7: product over streams.
    fn emit(&self, j: usize, tuple: &[u16]) -> f64 {
        (0..self.s())
            .map(|s| self.b(s, j, tuple[s] as usize))
            .product()
    }
}

fn random_row(r: &mut StdRng, len: usize, allowed: impl Fn(usize) -> bool) -> Vec<f64> {
    let mut row: Vec<f64> = (0..len)
        .map(|k| {
            if allowed(k) {
                r.random_range(0.05..1.0)
            } else {
                0.0
            }
        })
        .collect();
    let sum: f64 = row.iter().sum();
    row.iter_mut().for_each(|x| *x /= sum);
    row
}

fn random_model(r: &mut StdRng, n: usize, ms: &[usize], topology: Topology) -> Model {
    let start = random_row(r, n, |_| true);
    let mut trans = Vec::new();
    for i in 0..n {
        trans.extend(random_row(r, n, |j| topology.allows(i, j)));
    }
    let mut emis = Vec::new();
    for &m in ms {
        for _ in 0..n {
            emis.extend(random_row(r, m, |_| true));
        }
    }
    Model {
        n,
        ms: ms.to_vec(),
        start,
        trans,
        emis,
    }
}

fn random_symbols(r: &mut StdRng, t: usize, ms: &[usize]) -> Vec<u16> {
    (0..t)
        .flat_map(|_| {
            ms.iter()
                .map(|&m| r.random_range(0..m) as u16)
                .collect::<Vec<_>>()
        })
        .collect()
}

fn draw(r: &mut StdRng, p: &[f64]) -> usize {
    let u: f64 = r.random();
    let mut acc = 0.0;
    for (k, &pk) in p.iter().enumerate() {
        acc += pk;
        if u < acc {
            return k;
        }
    }
    p.len() - 1
}

/// Samples T symbol tuples from the model (the generative process of the HMM).
fn sample(model: &Model, r: &mut StdRng, t: usize) -> Vec<u16> {
    let n = model.n;
    let mut out = Vec::with_capacity(t * model.s());
    let mut q = draw(r, &model.start);
    for _ in 0..t {
        for s in 0..model.s() {
            let row = model.offset(s) + q * model.ms[s];
            out.push(draw(r, &model.emis[row..row + model.ms[s]]) as u16);
        }
        q = draw(r, &model.trans[q * n..(q + 1) * n]);
    }
    out
}

/// Every state path with its joint probability P(O, path).
fn enumerate_paths(model: &Model, obs: &[u16]) -> Vec<(Vec<usize>, f64)> {
    let s = model.s();
    let t = obs.len() / s;
    let n = model.n;
    let mut out = Vec::new();
    for code in 0..n.pow(t as u32) {
        let path: Vec<usize> = (0..t).map(|k| (code / n.pow(k as u32)) % n).collect();
        let mut p = model.start[path[0]] * model.emit(path[0], &obs[..s]);
        for k in 1..t {
            p *= model.a(path[k - 1], path[k]) * model.emit(path[k], &obs[k * s..(k + 1) * s]);
        }
        out.push((path, p));
    }
    out
}

fn brute_force(model: &Model, obs: &[u16]) -> f64 {
    enumerate_paths(model, obs).iter().map(|(_, p)| p).sum()
}

fn score(model: &Model, obs: &[u16]) -> f64 {
    let mut work = vec![0.0; forward_workspace_len(model.n)];
    log_likelihood(
        &model.view(),
        &Window::new(obs, model.s()).unwrap(),
        &mut work,
    )
    .unwrap()
}

fn score_log_space(model: &Model, obs: &[u16]) -> f64 {
    let mut work = vec![0.0; forward_workspace_len(model.n)];
    log_likelihood_log_space(
        &model.view(),
        &Window::new(obs, model.s()).unwrap(),
        &mut work,
    )
    .unwrap()
}

fn score_per_step(model: &Model, obs: &[u16]) -> f64 {
    let t = obs.len() / model.s();
    let mut alpha = vec![0.0; t * model.n];
    let mut scales = vec![0.0; t];
    forward_scaled(
        &model.view(),
        &Window::new(obs, model.s()).unwrap(),
        &mut alpha,
        &mut scales,
    )
    .unwrap()
}

#[test]
fn forward_equals_brute_force_enumeration() {
    let mut r = rng(3001);
    let mut cases = 0;
    for n in [1usize, 2, 3, 5] {
        let max_t = if n == 5 { 5 } else { 6 };
        for streams in [1usize, 2] {
            for topology in [Topology::Ergodic, Topology::LeftRight { max_jump: 1 }] {
                for t in 1..=max_t {
                    let ms: Vec<usize> = (0..streams).map(|_| r.random_range(2..5)).collect();
                    let model = random_model(&mut r, n, &ms, topology);
                    let obs = random_symbols(&mut r, t, &ms);
                    let p = brute_force(&model, &obs);
                    for (name, ll) in [
                        ("lazy", score(&model, &obs)),
                        ("per-step", score_per_step(&model, &obs)),
                        ("log-space", score_log_space(&model, &obs)),
                    ] {
                        assert!(
                            rel_close(ll.exp(), p, BRUTE_REL),
                            "{name}: N={n} S={streams} T={t} {topology:?}: {} vs {p}",
                            ll.exp()
                        );
                    }
                    cases += 1;
                }
            }
        }
    }
    assert_eq!(cases, 2 * 2 * (6 * 3 + 5));
}

#[test]
fn impossible_sequences_score_minus_infinity_never_nan() {
    let mut r = rng(3002);
    for n in [2usize, 5] {
        let ms = [3usize, 2];
        let mut model = random_model(&mut r, n, &ms, Topology::LeftRight { max_jump: 1 });
        // No state can emit symbol 2 of stream 0.
        for j in 0..n {
            let row = j * 3;
            let (a, b) = (model.emis[row], model.emis[row + 1]);
            model.emis[row] = a / (a + b);
            model.emis[row + 1] = b / (a + b);
            model.emis[row + 2] = 0.0;
        }
        let obs = [0u16, 1, 2, 0, 1, 1];
        assert_eq!(brute_force(&model, &obs), 0.0);
        assert_eq!(score(&model, &obs), f64::NEG_INFINITY);
        assert_eq!(score_per_step(&model, &obs), f64::NEG_INFINITY);
        assert_eq!(score_log_space(&model, &obs), f64::NEG_INFINITY);
        let mut gamma = vec![1.0; 3 * n];
        let mut work = vec![0.0; posteriors_workspace_len(n, 3)];
        let w = Window::new(&obs, 2).unwrap();
        assert_eq!(
            posteriors(&model.view(), &w, &mut work, &mut gamma).unwrap(),
            f64::NEG_INFINITY
        );
        assert!(gamma.iter().all(|&g| g == 0.0));
        // A left-right model started in its last state cannot go back.
        let mut lr = random_model(&mut r, n, &[2], Topology::LeftRight { max_jump: 1 });
        lr.start = vec![0.0; n];
        lr.start[n - 1] = 1.0;
        lr.trans = vec![0.0; n * n];
        for i in 0..n {
            lr.trans[i * n + i] = 1.0;
        }
        lr.emis[(n - 1) * 2] = 1.0;
        lr.emis[(n - 1) * 2 + 1] = 0.0;
        assert_eq!(score(&lr, &[0, 0, 1]), f64::NEG_INFINITY);
        assert!((score(&lr, &[0, 0, 0])).abs() < 1e-15);
    }
}

/// The unscaled forward recursion of the test: underflows on long sequences.
fn unscaled_probability(model: &Model, obs: &[u16]) -> f64 {
    let s = model.s();
    let n = model.n;
    let mut alpha: Vec<f64> = (0..n)
        .map(|j| model.start[j] * model.emit(j, &obs[..s]))
        .collect();
    for tuple in obs.chunks(s).skip(1) {
        alpha = (0..n)
            .map(|j| (0..n).map(|i| alpha[i] * model.a(i, j)).sum::<f64>() * model.emit(j, tuple))
            .collect();
    }
    alpha.iter().sum()
}

#[test]
fn scaled_equals_log_space_on_ten_thousand_steps() {
    let mut r = rng(3003);
    const T: usize = 10_000;
    for (n, topology) in [
        (5, Topology::LeftRight { max_jump: 1 }),
        (5, Topology::Ergodic),
        (4, Topology::Ergodic),
        (7, Topology::LeftRight { max_jump: 2 }),
    ] {
        let ms = [32usize, 32];
        let mut model = random_model(&mut r, n, &ms, topology);
        if let Topology::LeftRight { .. } = topology {
            // Let the chain return to the first state, or it would sit in the
            // last one after a few dozen steps.
            model.trans[(n - 1) * n..].fill(0.0);
            model.trans[(n - 1) * n + n - 1] = 0.9;
            model.trans[(n - 1) * n] = 0.1;
        }
        let obs = sample(&model, &mut r, T);
        assert_eq!(
            unscaled_probability(&model, &obs),
            0.0,
            "the unscaled recursion must underflow here"
        );
        let lazy = score(&model, &obs);
        let per_step = score_per_step(&model, &obs);
        let log_space = score_log_space(&model, &obs);
        assert!(lazy.is_finite() && lazy < -1e4, "{lazy}");
        assert!(
            rel_close(lazy, log_space, LONG_REL),
            "{lazy} vs {log_space}"
        );
        assert!(
            rel_close(per_step, log_space, LONG_REL),
            "{per_step} vs {log_space}"
        );
    }
}

#[test]
fn tiny_emission_probabilities_take_the_fallback_and_agree() {
    // One symbol has probability 1e-250 in every state: one step shrinks the
    // scaled sum below the lazy scorer's fallback threshold.
    let mut r = rng(3004);
    for n in [3usize, 5] {
        let ms = [4usize];
        let mut model = random_model(&mut r, n, &ms, Topology::Ergodic);
        for j in 0..n {
            let row = &mut model.emis[j * 4..(j + 1) * 4];
            row[3] = 1e-250;
            let rest: f64 = row[..3].iter().sum();
            row[..3]
                .iter_mut()
                .for_each(|x| *x *= (1.0 - 1e-250) / rest);
        }
        let obs: Vec<u16> = (0..40)
            .map(|t| if t % 7 == 3 { 3 } else { (t % 3) as u16 })
            .collect();
        let expected = score_log_space(&model, &obs);
        assert!(expected < -3000.0, "{expected}");
        assert!(rel_close(score(&model, &obs), expected, LONG_REL));
        assert!(rel_close(score_per_step(&model, &obs), expected, LONG_REL));
        let short = &obs[..5];
        assert!(rel_close(
            score(&model, short),
            brute_force(&model, short).ln(),
            BRUTE_REL
        ));
    }
}

#[test]
fn posteriors_equal_brute_force_and_backward_agrees() {
    let mut r = rng(3005);
    for (n, streams, t) in [(2usize, 1usize, 5usize), (3, 2, 6), (5, 2, 4)] {
        let ms: Vec<usize> = (0..streams).map(|_| 3).collect();
        let model = random_model(&mut r, n, &ms, Topology::Ergodic);
        let obs = random_symbols(&mut r, t, &ms);
        let paths = enumerate_paths(&model, &obs);
        let p: f64 = paths.iter().map(|(_, p)| p).sum();
        let w = Window::new(&obs, streams).unwrap();
        let mut gamma = vec![0.0; t * n];
        let mut work = vec![0.0; posteriors_workspace_len(n, t)];
        let ll = posteriors(&model.view(), &w, &mut work, &mut gamma).unwrap();
        assert!(rel_close(ll.exp(), p, BRUTE_REL));
        let mut alpha = vec![0.0; t * n];
        let mut scales = vec![0.0; t];
        let mut beta = vec![0.0; t * n];
        forward_scaled(&model.view(), &w, &mut alpha, &mut scales).unwrap();
        backward_scaled(&model.view(), &w, &scales, &mut beta, &mut [0.0; 8]).unwrap();
        for k in 0..t {
            for i in 0..n {
                let brute: f64 = paths
                    .iter()
                    .filter(|(q, _)| q[k] == i)
                    .map(|(_, pp)| pp)
                    .sum::<f64>()
                    / p;
                assert!((gamma[k * n + i] - brute).abs() < BRUTE_REL, "{k} {i}");
                assert!((alpha[k * n + i] * beta[k * n + i] - brute).abs() < BRUTE_REL);
            }
            let row: f64 = gamma[k * n..(k + 1) * n].iter().sum();
            assert!((row - 1.0).abs() < ROW_SUM_ABS);
        }
    }
}

#[test]
fn ring_windows_score_like_the_contiguous_sequence() {
    let mut r = rng(3006);
    let ms = [8usize, 6];
    for n in [3usize, 5] {
        let model = random_model(&mut r, n, &ms, Topology::LeftRight { max_jump: 1 });
        let obs = random_symbols(&mut r, 25, &ms);
        let mut buffer = vec![0u16; 10 * 2];
        let mut ring = SymbolRing::new(&mut buffer, 2).unwrap();
        for (k, tuple) in obs.chunks(2).enumerate() {
            ring.push(tuple).unwrap();
            let held = (k + 1).min(10);
            assert_eq!(ring.len(), held);
            let expected = &obs[(k + 1 - held) * 2..(k + 1) * 2];
            let window = ring.window();
            let flat: Vec<u16> = window.iter().flatten().copied().collect();
            assert_eq!(flat, expected);
            let mut work = vec![0.0; 2 * n];
            let ll = log_likelihood(&model.view(), &window, &mut work).unwrap();
            assert_eq!(
                ll,
                score(&model, expected),
                "bit-identical over the two pieces"
            );
        }
        assert!(ring.is_full());
        // Window::ring over a caller-managed buffer: oldest at tuple 7 of 10.
        let buf = random_symbols(&mut r, 10, &ms);
        let w = Window::ring(&buf, 2, 7, 6).unwrap();
        let unrolled: Vec<u16> = [&buf[14..20], &buf[..6]].concat();
        let mut work = vec![0.0; 2 * n];
        assert_eq!(
            log_likelihood(&model.view(), &w, &mut work).unwrap(),
            score(&model, &unrolled)
        );
        assert_eq!(w.tuple(3), Some(&buf[0..2]));
    }
}

/// One Baum–Welch iteration written out by hand with unscaled α and β (fine
/// for short sequences): Rabiner 1989 eq. 18–25, 37–40b, 109–110, with the
/// emission pseudo-count `eps` and the product emission of paper eq. 7.
/// Returns the re-estimated model and Σ ln P(O_k).
fn reference_step(
    model: &Model,
    seqs: &[Vec<u16>],
    eps: f64,
    fixed_start: Option<usize>,
) -> (Model, f64) {
    let n = model.n;
    let s = model.s();
    let mut start_acc = vec![0.0; n];
    let mut trans_acc = vec![0.0; n * n];
    let mut emis_acc = vec![0.0; model.emis.len()];
    let mut total = 0.0;
    for obs in seqs {
        let t_len = obs.len() / s;
        let tuple = |t: usize| &obs[t * s..(t + 1) * s];
        let mut alpha = vec![vec![0.0; n]; t_len];
        let mut beta = vec![vec![1.0; n]; t_len];
        for j in 0..n {
            alpha[0][j] = model.start[j] * model.emit(j, tuple(0));
        }
        for t in 1..t_len {
            for j in 0..n {
                alpha[t][j] = (0..n).map(|i| alpha[t - 1][i] * model.a(i, j)).sum::<f64>()
                    * model.emit(j, tuple(t));
            }
        }
        for t in (0..t_len - 1).rev() {
            for i in 0..n {
                beta[t][i] = (0..n)
                    .map(|j| model.a(i, j) * model.emit(j, tuple(t + 1)) * beta[t + 1][j])
                    .sum();
            }
        }
        let p: f64 = alpha[t_len - 1].iter().sum();
        total += p.ln();
        for t in 0..t_len {
            for j in 0..n {
                let g = alpha[t][j] * beta[t][j] / p;
                if t == 0 {
                    start_acc[j] += g;
                }
                for st in 0..s {
                    emis_acc[model.offset(st) + j * model.ms[st] + tuple(t)[st] as usize] += g;
                }
            }
            if t + 1 < t_len {
                for i in 0..n {
                    for j in 0..n {
                        trans_acc[i * n + j] += alpha[t][i]
                            * model.a(i, j)
                            * model.emit(j, tuple(t + 1))
                            * beta[t + 1][j]
                            / p;
                    }
                }
            }
        }
    }
    let mut next = model.clone();
    match fixed_start {
        Some(k) => {
            next.start = vec![0.0; n];
            next.start[k] = 1.0;
        }
        None => {
            let sum: f64 = start_acc.iter().sum();
            next.start = start_acc.iter().map(|x| x / sum).collect();
        }
    }
    for i in 0..n {
        let sum: f64 = trans_acc[i * n..(i + 1) * n].iter().sum();
        for j in 0..n {
            next.trans[i * n + j] = trans_acc[i * n + j] / sum;
        }
    }
    for st in 0..s {
        let m = model.ms[st];
        for j in 0..n {
            let row = model.offset(st) + j * m;
            let sum: f64 = emis_acc[row..row + m].iter().sum::<f64>() + m as f64 * eps;
            for k in 0..m {
                next.emis[row + k] = (emis_acc[row + k] + eps) / sum;
            }
        }
    }
    (next, total)
}

/// Runs `baum_welch` on `model` in place and returns (report, history).
fn train(
    model: &mut Model,
    seqs: &[Vec<u16>],
    settings: &BaumWelchSettings,
) -> Result<(BaumWelchReport, Vec<f64>), Error> {
    let symbols: Vec<u16> = seqs.concat();
    let lengths: Vec<usize> = seqs.iter().map(|q| q.len() / model.s()).collect();
    let data = Sequences::new(&symbols, &lengths, model.s())?;
    let ms = model.ms.clone();
    let shape = Shape::new(model.n, &ms)?;
    let mut workspace = vec![0.0; baum_welch_workspace_len(&shape, data.max_len())];
    let mut history = vec![0.0; settings.max_iterations];
    let mut m = HmmMut::new(shape, &mut model.start, &mut model.trans, &mut model.emis)?;
    let report = baum_welch(&mut m, &data, settings, &mut workspace, &mut history)?;
    history.truncate(report.iterations);
    Ok((report, history))
}

fn assert_models_close(a: &Model, b: &Model, tol: f64) {
    for (name, x, y) in [
        ("start", &a.start, &b.start),
        ("transition", &a.trans, &b.trans),
        ("emission", &a.emis, &b.emis),
    ] {
        for (k, (u, v)) in x.iter().zip(y.iter()).enumerate() {
            assert!((u - v).abs() <= tol, "{name}[{k}]: {u} vs {v}");
        }
    }
}

#[test]
fn one_baum_welch_step_equals_the_hand_reference() {
    let mut r = rng(3007);
    for (n, ms, topology, eps, fixed) in [
        (3usize, vec![4usize, 3], Topology::Ergodic, 0.0, None),
        (3, vec![4, 3], Topology::Ergodic, 0.5, None),
        (
            4,
            vec![5],
            Topology::LeftRight { max_jump: 1 },
            0.0,
            Some(0),
        ),
        (
            5,
            vec![6, 6],
            Topology::LeftRight { max_jump: 2 },
            1e-2,
            None,
        ),
        (2, vec![3, 2, 4], Topology::Ergodic, 0.1, Some(1)),
    ] {
        let mut model = random_model(&mut r, n, &ms, topology);
        if fixed.is_some() {
            model.start = vec![0.0; n];
            model.start[fixed.unwrap_or(0)] = 1.0;
        }
        let seqs: Vec<Vec<u16>> = [1usize, 7, 4, 8, 2, 6]
            .iter()
            .map(|&t| random_symbols(&mut r, t, &ms))
            .collect();
        let (expected, expected_ll) = reference_step(&model, &seqs, eps, fixed);
        let settings = BaumWelchSettings {
            max_iterations: 1,
            tol: 0.0,
            emission_pseudo_count: eps,
            fixed_start: fixed,
        };
        let (report, history) = train(&mut model, &seqs, &settings).unwrap();
        assert_eq!(report.iterations, 1);
        assert!(!report.converged);
        assert!(
            rel_close(history[0], expected_ll, 1e-12),
            "{} vs {expected_ll}",
            history[0]
        );
        assert_models_close(&model, &expected, BW_ABS);
    }
}

/// ε Σ ln b over every emission entry: the log of the Dirichlet prior that
/// the pseudo-count implements (MAP-EM maximises log-likelihood + this).
fn log_prior(model: &Model, eps: f64) -> f64 {
    if eps == 0.0 {
        0.0
    } else {
        eps * model.emis.iter().map(|b| b.ln()).sum::<f64>()
    }
}

#[test]
fn training_never_decreases_the_objective_and_keeps_the_structure() {
    let mut r = rng(3008);
    let truth = random_model(&mut r, 4, &[6, 5], Topology::LeftRight { max_jump: 1 });
    let seqs: Vec<Vec<u16>> = (0..30)
        .map(|k| sample(&truth, &mut r, 10 + k % 9))
        .collect();
    for (topology, eps) in [
        (Topology::LeftRight { max_jump: 1 }, 0.0),
        (
            Topology::LeftRight { max_jump: 2 },
            DEFAULT_EMISSION_PSEUDO_COUNT,
        ),
        (Topology::Ergodic, 0.3),
    ] {
        let ms = [6usize, 5];
        let shape = Shape::new(4, &ms).unwrap();
        let mut model = Model {
            n: 4,
            ms: ms.to_vec(),
            start: vec![0.0; 4],
            trans: vec![0.0; 16],
            emis: vec![0.0; shape.emission_len()],
        };
        init_random(
            &shape,
            topology,
            99,
            &mut model.start,
            &mut model.trans,
            &mut model.emis,
        )
        .unwrap();
        // Iterate one step at a time so the objective of every model is seen.
        let settings = BaumWelchSettings {
            max_iterations: 1,
            tol: 0.0,
            emission_pseudo_count: eps,
            fixed_start: None,
        };
        let mut previous = f64::NEG_INFINITY;
        for _ in 0..40 {
            let prior = log_prior(&model, eps);
            let (_, history) = train(&mut model, &seqs, &settings).unwrap();
            let objective = history[0] + prior;
            assert!(
                objective >= previous - MONOTONE_REL * previous.abs(),
                "{topology:?}: {objective} < {previous}"
            );
            previous = objective;
            for i in 0..4 {
                for j in 0..4 {
                    if !topology.allows(i, j) {
                        assert_eq!(model.a(i, j), 0.0, "structural zero {i}->{j}");
                    }
                }
            }
            topology.check(&model.view()).unwrap();
            if let Topology::LeftRight { .. } = topology {
                assert_eq!(model.start, vec![1.0, 0.0, 0.0, 0.0]);
            }
            for row in model
                .trans
                .chunks(4)
                .chain(model.start.chunks(4))
                .chain(model.emis[..24].chunks(6))
                .chain(model.emis[24..].chunks(5))
            {
                assert!((row.iter().sum::<f64>() - 1.0).abs() < ROW_SUM_ABS);
                assert!(row.iter().all(|&p| p >= 0.0));
            }
        }
        // The multi-iteration history is non-decreasing too (pure ML).
        if eps == 0.0 {
            let settings = BaumWelchSettings {
                max_iterations: 30,
                tol: 0.0,
                emission_pseudo_count: 0.0,
                fixed_start: None,
            };
            let (_, history) = train(&mut model, &seqs, &settings).unwrap();
            for w in history.windows(2) {
                assert!(w[1] >= w[0] - MONOTONE_REL * w[0].abs(), "{w:?}");
            }
        }
    }
}

#[test]
fn convergence_flag_follows_the_relative_tolerance() {
    let mut r = rng(3009);
    let truth = random_model(&mut r, 3, &[4], Topology::Ergodic);
    let seqs: Vec<Vec<u16>> = (0..20).map(|_| sample(&truth, &mut r, 15)).collect();
    let ms = [4usize];
    let shape = Shape::new(3, &ms).unwrap();
    let fresh = || {
        let mut m = Model {
            n: 3,
            ms: ms.to_vec(),
            start: vec![0.0; 3],
            trans: vec![0.0; 9],
            emis: vec![0.0; 12],
        };
        init_random(
            &shape,
            Topology::Ergodic,
            5,
            &mut m.start,
            &mut m.trans,
            &mut m.emis,
        )
        .unwrap();
        m
    };
    let mut model = fresh();
    let loose = BaumWelchSettings {
        max_iterations: 500,
        tol: 1e-4,
        ..Default::default()
    };
    let (report, history) = train(&mut model, &seqs, &loose).unwrap();
    assert!(report.converged && report.iterations < 500);
    let k = report.iterations - 1;
    assert!(history[k] - history[k - 1] <= 1e-4 * history[k - 1].abs());
    for i in 1..k {
        assert!(history[i] - history[i - 1] > 1e-4 * history[i - 1].abs());
    }
    assert_eq!(report.log_likelihood, history[k]);
    let mut model = fresh();
    let capped = BaumWelchSettings {
        max_iterations: 3,
        tol: 0.0,
        ..Default::default()
    };
    let (report, history) = train(&mut model, &seqs, &capped).unwrap();
    assert_eq!(
        (report.iterations, report.converged, history.len()),
        (3, false, 3)
    );
}

#[test]
fn init_random_is_deterministic_valid_and_respects_the_topology() {
    let ms = [5usize, 3];
    let shape = Shape::new(4, &ms).unwrap();
    let make = |seed, topology| {
        let (mut s, mut a, mut b) = (vec![0.0; 4], vec![0.0; 16], vec![0.0; 32]);
        init_random(&shape, topology, seed, &mut s, &mut a, &mut b).unwrap();
        (s, a, b)
    };
    for topology in [
        Topology::LeftRight { max_jump: 1 },
        Topology::LeftRight { max_jump: 2 },
        Topology::Ergodic,
    ] {
        let (s, a, b) = make(11, topology);
        assert_eq!((s.clone(), a.clone(), b.clone()), make(11, topology));
        assert_ne!(b, make(12, topology).2);
        let view = HmmView::new(shape, &s, &a, &b).unwrap();
        topology.check(&view).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(a[i * 4 + j] > 0.0, topology.allows(i, j));
            }
        }
        // No free entry starts near zero (draws in [0.5, 1.5) / row sum).
        assert!(b.iter().all(|&p| p > 0.5 / (1.5 * 5.0)));
        if topology != Topology::Ergodic {
            assert_eq!(s, vec![1.0, 0.0, 0.0, 0.0]);
        }
    }
}

#[test]
fn viterbi_on_the_rainy_sunny_textbook_model() {
    // Wikipedia, "Viterbi algorithm": states (Rainy, Sunny), observations
    // (walk, shop, clean); for walk, shop, clean the most likely path is
    // Sunny, Rainy, Rainy with probability 0.01344.
    let ms = [3usize];
    let shape = Shape::new(2, &ms).unwrap();
    let start = [0.6, 0.4];
    let trans = [0.7, 0.3, 0.4, 0.6];
    let emis = [0.1, 0.4, 0.5, 0.6, 0.3, 0.1];
    let model = HmmView::new(shape, &start, &trans, &emis).unwrap();
    let obs = [0u16, 1, 2];
    let mut work = [0.0; 8];
    let mut back = [0usize; 6];
    let mut path = [9usize; 3];
    let lp = viterbi(
        &model,
        &Window::new(&obs, 1).unwrap(),
        &mut work,
        &mut back,
        &mut path,
    )
    .unwrap();
    assert_eq!(path, [1, 0, 0]);
    assert!((lp - 0.01344f64.ln()).abs() < 1e-12, "{}", lp.exp());
}

#[test]
fn viterbi_equals_the_best_enumerated_path() {
    let mut r = rng(3010);
    for (n, ms, t) in [
        (2usize, vec![3usize], 6usize),
        (3, vec![4, 2], 6),
        (5, vec![3, 3], 5),
    ] {
        for topology in [Topology::Ergodic, Topology::LeftRight { max_jump: 1 }] {
            let model = random_model(&mut r, n, &ms, topology);
            let obs = random_symbols(&mut r, t, &ms);
            let (best_path, best_p) =
                enumerate_paths(&model, &obs)
                    .into_iter()
                    .fold(
                        (vec![], -1.0),
                        |acc, (q, p)| if p > acc.1 { (q, p) } else { acc },
                    );
            let mut work = vec![0.0; viterbi_workspace_len(n)];
            let mut back = vec![0usize; viterbi_backpointers_len(n, t)];
            let mut path = vec![0usize; t];
            let lp = viterbi(
                &model.view(),
                &Window::new(&obs, ms.len()).unwrap(),
                &mut work,
                &mut back,
                &mut path,
            )
            .unwrap();
            assert!(rel_close(lp.exp(), best_p, BRUTE_REL));
            assert_eq!(path, best_path);
        }
    }
    // Impossible: −∞ and a zero path.
    let ms = [2usize];
    let shape = Shape::new(2, &ms).unwrap();
    let model = HmmView::new(
        shape,
        &[1.0, 0.0],
        &[1.0, 0.0, 0.0, 1.0],
        &[1.0, 0.0, 0.0, 1.0],
    )
    .unwrap();
    let mut path = [7usize; 2];
    let lp = viterbi(
        &model,
        &Window::new(&[0, 1], 1).unwrap(),
        &mut [0.0; 8],
        &mut [0; 4],
        &mut path,
    )
    .unwrap();
    assert_eq!((lp, path), (f64::NEG_INFINITY, [0, 0]));
}

/// Four well-separated classes: class c prefers symbols 2c, 2c+1 in stream 0
/// and 7 − 2c, 6 − 2c in stream 1.
fn class_models(r: &mut StdRng) -> Vec<Model> {
    (0..4)
        .map(|c| {
            let mut m = random_model(r, 5, &[8, 8], Topology::LeftRight { max_jump: 1 });
            for j in 0..5 {
                for (s, favoured) in [(0usize, [2 * c, 2 * c + 1]), (1, [7 - 2 * c, 6 - 2 * c])] {
                    let row = m.offset(s) + j * 8;
                    for k in 0..8 {
                        m.emis[row + k] = if favoured.contains(&k) {
                            0.4
                        } else {
                            0.2 / 6.0
                        };
                    }
                }
            }
            // Let the last state return to the first so long samples keep mixing.
            m.trans[20..25].copy_from_slice(&[0.2, 0.0, 0.0, 0.0, 0.8]);
            m.start = vec![1.0, 0.0, 0.0, 0.0, 0.0];
            m
        })
        .collect()
}

#[test]
fn classifier_recovers_classes_of_sampled_sequences() {
    let mut r = rng(3011);
    let truth = class_models(&mut r);
    // Train one model per class by Baum–Welch on sampled windows ...
    let mut trained = Vec::new();
    for (c, model) in truth.iter().enumerate() {
        let seqs: Vec<Vec<u16>> = (0..60).map(|k| sample(model, &mut r, 12 + k % 6)).collect();
        let ms = [8usize, 8];
        let shape = Shape::new(5, &ms).unwrap();
        let mut m = Model {
            n: 5,
            ms: ms.to_vec(),
            start: vec![0.0; 5],
            trans: vec![0.0; 25],
            emis: vec![0.0; shape.emission_len()],
        };
        init_random(
            &shape,
            Topology::default(),
            100 + c as u64,
            &mut m.start,
            &mut m.trans,
            &mut m.emis,
        )
        .unwrap();
        let settings = BaumWelchSettings {
            max_iterations: 50,
            fixed_start: Some(0),
            ..Default::default()
        };
        train(&mut m, &seqs, &settings).unwrap();
        trained.push(m);
    }
    // ... plus a 3-state model for class 4 so the general path is covered.
    let mut extra = random_model(&mut r, 3, &[8, 8], Topology::Ergodic);
    extra.emis.iter_mut().for_each(|b| *b = 1.0 / 8.0);
    trained.push(extra);
    let views: Vec<HmmView<'_>> = trained.iter().map(|m| m.view()).collect();
    let mut log_priors = vec![0.0; 5];
    uniform_log_priors(&mut log_priors);
    let mut buffer = vec![0.0; Classifier::packed_len(&views)];
    assert_eq!(buffer.len(), 16 * 20, "one lock-step group of 16 symbols");
    let classifier = Classifier::new_packed(&views, &log_priors, &mut buffer).unwrap();
    let mut work = vec![0.0; classifier.workspace_len()];
    let (mut ll, mut post) = (vec![0.0; 5], vec![0.0; 5]);
    let (mut labels, mut decisions) = (Vec::new(), Vec::new());
    for (c, model) in truth.iter().enumerate() {
        for _ in 0..50 {
            let obs = sample(model, &mut r, 15);
            let w = Window::new(&obs, 2).unwrap();
            let decided = classifier
                .classify(&w, &mut work, &mut ll, &mut post)
                .unwrap()
                .unwrap();
            // Lock-step scores equal one-at-a-time scores.
            for (k, m) in trained.iter().enumerate() {
                assert!(rel_close(ll[k], score(m, &obs), 1e-12));
            }
            // Softmax against a direct computation (scores are moderate here).
            let direct: Vec<f64> = ll.iter().map(|l| l.exp()).collect();
            let sum: f64 = direct.iter().sum();
            for k in 0..5 {
                assert!((post[k] - direct[k] / sum).abs() < 1e-12);
            }
            let argmax = (0..5).fold(0, |b, k| if post[k] > post[b] { k } else { b });
            assert_eq!(decided, argmax);
            labels.push(c);
            decisions.push(decided);
        }
    }
    let mut confusion = vec![0u64; 25];
    confusion_matrix(&labels, &decisions, 5, &mut confusion).unwrap();
    let acc = accuracy(&confusion, 5).unwrap();
    assert!(acc >= 0.95, "accuracy {acc}, confusion {confusion:?}");
}

#[test]
fn priors_and_impossible_classes_in_the_softmax() {
    let ll = [-10.0, -12.0, f64::NEG_INFINITY, -1000.0];
    let mut post = [0.0; 4];
    let decided = posteriors_from_log_likelihoods(&ll, &[0.0; 4], &mut post).unwrap();
    assert_eq!(decided, Some(0));
    let e = (-2.0f64).exp();
    assert!((post[0] - 1.0 / (1.0 + e)).abs() < 1e-15 && (post[1] - e / (1.0 + e)).abs() < 1e-15);
    assert_eq!(post[2], 0.0);
    // A prior large enough overturns the likelihood.
    let decided = posteriors_from_log_likelihoods(&ll, &[0.0, 3.0, 0.0, 0.0], &mut post).unwrap();
    assert_eq!(decided, Some(1));
    // Huge magnitudes: no overflow, no NaN.
    let big = [-1e300, -1e300 - 1e285, -5e299, f64::NEG_INFINITY];
    assert_eq!(
        posteriors_from_log_likelihoods(&big, &[0.0; 4], &mut post).unwrap(),
        Some(2)
    );
    assert!(post.iter().all(|p| p.is_finite()) && post[2] == 1.0);
    // Every class impossible: no decision, zero posteriors.
    let none = [f64::NEG_INFINITY; 4];
    assert_eq!(
        posteriors_from_log_likelihoods(&none, &[0.0; 4], &mut post).unwrap(),
        None
    );
    assert_eq!(post, [0.0; 4]);
}

#[test]
fn confusion_matrix_by_hand() {
    let truth = [0, 0, 1, 2, 2, 2];
    let predicted = [0, 1, 1, 2, 0, 2];
    let mut m = [7u64; 9];
    confusion_matrix(&truth, &predicted, 3, &mut m).unwrap();
    assert_eq!(m, [1, 1, 0, 0, 1, 0, 1, 0, 2]);
    assert!((accuracy(&m, 3).unwrap() - 4.0 / 6.0).abs() < 1e-15);
    assert_eq!(
        DEFAULT_CLASS_NAMES,
        ["following", "aligning", "avoiding", "stopping"]
    );
}

#[test]
fn bad_inputs_give_specific_errors() {
    let ms = [3usize, 2];
    let shape = Shape::new(2, &ms).unwrap();
    let start = [0.5, 0.5];
    let trans = [0.9, 0.1, 0.0, 1.0];
    let emis = [0.2, 0.3, 0.5, 0.1, 0.1, 0.8, 0.5, 0.5, 0.9, 0.1];
    let model = HmmView::new(shape, &start, &trans, &emis).unwrap();
    let mut work = [0.0; 4];

    // Shapes.
    assert_eq!(
        Shape::new(0, &ms),
        Err(Error::ZeroSize { what: "n_states" })
    );
    assert!(matches!(Shape::new(2, &[]), Err(Error::Empty { .. })));
    assert!(matches!(
        Shape::new(2, &[3, 0]),
        Err(Error::ZeroSize { .. })
    ));
    assert!(matches!(
        Shape::new(2, &[70_000]),
        Err(Error::OutOfRange { .. })
    ));

    // Parameters: sizes, NaN, negative, non-stochastic, structure.
    assert_eq!(
        HmmView::new(shape, &start, &trans[..3], &emis).unwrap_err(),
        Error::LengthMismatch {
            what: "transition",
            expected: 4,
            actual: 3
        }
    );
    let mut nan = emis;
    nan[6] = f64::NAN;
    assert_eq!(
        HmmView::new(shape, &start, &trans, &nan).unwrap_err(),
        Error::NonFinite {
            what: "emission",
            index: 6
        }
    );
    assert_eq!(
        HmmView::new(shape, &[0.5, 0.6], &trans, &emis).unwrap_err(),
        Error::NotStochastic {
            what: "start",
            row: 0
        }
    );
    assert_eq!(
        HmmView::new(shape, &start, &[0.9, 0.1, 0.2, 0.7], &emis).unwrap_err(),
        Error::NotStochastic {
            what: "transition",
            row: 1
        }
    );
    let mut bad = emis;
    bad[8] = 1.2;
    bad[9] = -0.2;
    assert_eq!(
        HmmView::new(shape, &start, &trans, &bad).unwrap_err(),
        Error::NotStochastic {
            what: "emission",
            row: 3
        }
    );
    let within = [0.5 + 0.4 * STOCHASTIC_TOLERANCE, 0.5];
    assert!(HmmView::new(shape, &within, &trans, &emis).is_ok());
    let ergodic = [0.5, 0.5, 0.5, 0.5];
    let m2 = HmmView::new(shape, &start, &ergodic, &emis).unwrap();
    assert_eq!(
        Topology::LeftRight { max_jump: 1 }.check(&m2),
        Err(Error::StructuralZeroViolated {
            what: "transition",
            row: 1,
            col: 0
        })
    );

    // Observations: out-of-range symbol, zero-length, stream mismatch.
    let obs = [0u16, 1, 2, 0, 1, 2];
    assert_eq!(
        log_likelihood(&model, &Window::new(&obs, 2).unwrap(), &mut work),
        Err(Error::SymbolOutOfRange {
            stream: 1,
            position: 2,
            symbol: 2,
            n_symbols: 2
        })
    );
    assert_eq!(
        log_likelihood(&model, &Window::new(&[], 2).unwrap(), &mut work),
        Err(Error::Empty {
            what: "observation sequence"
        })
    );
    assert!(matches!(
        log_likelihood(&model, &Window::new(&obs, 3).unwrap(), &mut work),
        Err(Error::Mismatch {
            expected: 2,
            actual: 3,
            ..
        })
    ));
    assert!(matches!(
        Window::new(&obs[..5], 2),
        Err(Error::Mismatch { .. })
    ));
    assert!(matches!(
        Window::ring(&obs, 2, 3, 1),
        Err(Error::OutOfRange { .. })
    ));
    assert!(matches!(
        Window::ring(&obs, 2, 0, 4),
        Err(Error::OutOfRange { .. })
    ));
    assert_eq!(
        log_likelihood(&model, &Window::new(&obs[..2], 2).unwrap(), &mut work[..3]),
        Err(Error::BufferTooSmall {
            what: "work",
            required: 4,
            actual: 3
        })
    );
    let mut ring_buf = [0u16; 4];
    let mut ring = SymbolRing::new(&mut ring_buf, 2).unwrap();
    assert!(matches!(ring.push(&[1]), Err(Error::LengthMismatch { .. })));
    assert!(matches!(
        SymbolRing::new(&mut [], 2),
        Err(Error::Empty { .. })
    ));

    // Training set.
    assert!(matches!(
        Sequences::new(&[], &[], 2),
        Err(Error::Empty { .. })
    ));
    assert!(matches!(
        Sequences::new(&obs, &[2, 0, 1], 2),
        Err(Error::Empty { .. })
    ));
    assert!(matches!(
        Sequences::new(&obs, &[2, 2], 2),
        Err(Error::LengthMismatch {
            expected: 8,
            actual: 6,
            ..
        })
    ));
    let (mut s, mut a, mut b) = (start, trans, emis);
    let mut m = HmmMut::new(shape, &mut s, &mut a, &mut b).unwrap();
    let mut ws = vec![0.0; 200];
    let mut history = [0.0; 10];
    let settings = BaumWelchSettings {
        max_iterations: 10,
        ..Default::default()
    };
    let one_stream = Sequences::new(&obs, &[6], 1).unwrap();
    assert!(matches!(
        baum_welch(&mut m, &one_stream, &settings, &mut ws, &mut history),
        Err(Error::Mismatch {
            expected: 2,
            actual: 1,
            ..
        })
    ));
    let symbols = [0u16, 1, 2, 0, 1, 1, 2, 2];
    let data = Sequences::new(&symbols, &[1, 3], 2).unwrap();
    assert_eq!(
        baum_welch(&mut m, &data, &settings, &mut ws, &mut history),
        Err(Error::SymbolOutOfRange {
            stream: 1,
            position: 3,
            symbol: 2,
            n_symbols: 2
        })
    );
    let ok = Sequences::new(&symbols[..6], &[1, 2], 2).unwrap();
    assert!(matches!(
        baum_welch(&mut m, &ok, &settings, &mut ws[..10], &mut history),
        Err(Error::BufferTooSmall {
            what: "workspace",
            ..
        })
    ));
    assert!(matches!(
        baum_welch(&mut m, &ok, &settings, &mut ws, &mut history[..9]),
        Err(Error::BufferTooSmall {
            what: "history",
            ..
        })
    ));
    for bad in [
        BaumWelchSettings {
            max_iterations: 0,
            ..settings
        },
        BaumWelchSettings {
            tol: f64::NAN,
            ..settings
        },
        BaumWelchSettings {
            emission_pseudo_count: -1.0,
            ..settings
        },
        BaumWelchSettings {
            fixed_start: Some(2),
            ..settings
        },
    ] {
        assert!(matches!(
            baum_welch(&mut m, &ok, &bad, &mut ws, &mut history),
            Err(Error::ZeroSize { .. } | Error::OutOfRange { .. })
        ));
    }
    // Impossible training sequence under a zero-emission model, ε = 0.
    let (mut s, mut a) = (start, trans);
    let mut zero_emis = emis;
    zero_emis[..3].copy_from_slice(&[0.0, 0.0, 1.0]);
    zero_emis[3..6].copy_from_slice(&[0.0, 0.0, 1.0]);
    let before = zero_emis;
    let mut m = HmmMut::new(shape, &mut s, &mut a, &mut zero_emis).unwrap();
    let pure = BaumWelchSettings {
        emission_pseudo_count: 0.0,
        ..settings
    };
    let data = Sequences::new(&symbols[..6], &[1, 2], 2).unwrap();
    assert_eq!(
        baum_welch(&mut m, &data, &pure, &mut ws, &mut history),
        Err(Error::ImpossibleSequence { index: 0 })
    );
    assert_eq!(zero_emis, before, "parameters untouched");

    // Classifier.
    let other_ms = [3usize, 3];
    let other_shape = Shape::new(2, &other_ms).unwrap();
    let other_emis = [
        0.2, 0.3, 0.5, 0.1, 0.1, 0.8, 0.5, 0.25, 0.25, 0.9, 0.05, 0.05,
    ];
    let other = HmmView::new(other_shape, &start, &trans, &other_emis).unwrap();
    assert!(matches!(
        Classifier::new(&[], &[]),
        Err(Error::Empty { .. })
    ));
    assert!(matches!(
        Classifier::new(&[model, other], &[0.0, 0.0]),
        Err(Error::Mismatch {
            expected: 2,
            actual: 3,
            ..
        })
    ));
    assert!(matches!(
        Classifier::new(&[model], &[0.0, 0.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        Classifier::new(&[model], &[f64::NAN]),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        Classifier::new(&[model, model], &[f64::NEG_INFINITY; 2]),
        Err(Error::OutOfRange { .. })
    ));
    let pair = [model, model];
    let even = [0.0, 0.0];
    assert_eq!(
        Classifier::packed_len(&[model; 4]),
        0,
        "N = 2: no lock-step group"
    );
    let shape5 = Shape::new(5, &ms).unwrap();
    let (mut s5, mut a5, mut b5) = ([0.0; 5], [0.0; 25], [0.0; 25]);
    init_random(&shape5, Topology::default(), 1, &mut s5, &mut a5, &mut b5).unwrap();
    let five = HmmView::new(shape5, &s5, &a5, &b5).unwrap();
    assert_eq!(Classifier::packed_len(&[five; 4]), 5 * 20);
    assert!(matches!(
        Classifier::new_packed(&[five; 4], &[0.0; 4], &mut [0.0; 99]),
        Err(Error::BufferTooSmall {
            what: "buffer",
            required: 100,
            actual: 99
        })
    ));
    let classifier = Classifier::new(&pair, &even).unwrap();
    assert!(matches!(
        classifier.classify(
            &Window::new(&obs[..2], 2).unwrap(),
            &mut work,
            &mut [0.0; 3],
            &mut [0.0; 2]
        ),
        Err(Error::LengthMismatch {
            what: "log_likelihoods",
            ..
        })
    ));
    assert!(matches!(
        confusion_matrix(&[0, 3], &[0, 1], 3, &mut [0; 9]),
        Err(Error::OutOfRange { .. })
    ));
    assert!(matches!(accuracy(&[0; 4], 2), Err(Error::Empty { .. })));
}

fn small_model_strategy() -> impl Strategy<Value = (u64, usize, usize, usize, bool)> {
    (
        any::<u64>(),
        1usize..7,
        1usize..3,
        1usize..40,
        any::<bool>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn scaled_matches_log_space_and_posteriors_are_distributions(
        (seed, n, streams, t, left_right) in small_model_strategy()
    ) {
        let mut r = rng(seed);
        let ms: Vec<usize> = (0..streams).map(|_| r.random_range(1..9)).collect();
        let topology = if left_right { Topology::LeftRight { max_jump: 1 } } else { Topology::Ergodic };
        let model = random_model(&mut r, n, &ms, topology);
        let obs = random_symbols(&mut r, t, &ms);
        let lazy = score(&model, &obs);
        let reference = score_log_space(&model, &obs);
        prop_assert!(lazy <= 1e-12 && !lazy.is_nan());
        prop_assert!(rel_close(lazy, reference, 1e-11) || (lazy - reference).abs() < 1e-13);
        let mut gamma = vec![0.0; t * n];
        let mut work = vec![0.0; posteriors_workspace_len(n, t)];
        posteriors(&model.view(), &Window::new(&obs, streams).unwrap(), &mut work, &mut gamma).unwrap();
        for row in gamma.chunks(n) {
            prop_assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn lock_step_classifier_equals_the_log_space_twin_for_every_kernel() {
    // Lock-step groups of four N = 5 models take a banded kernel (all upper
    // bidiagonal), a dense one (otherwise) and a per-model fallback (tiny
    // emissions); models beyond a group of four are scored one at a time.
    let mut r = rng(3012);
    let ms = [6usize, 4];
    let lr1 = Topology::LeftRight { max_jump: 1 };
    let mut tiny = random_model(&mut r, 5, &ms, Topology::Ergodic);
    for j in 0..5 {
        let row = &mut tiny.emis[j * 6..(j + 1) * 6];
        row[5] = 1e-250;
        let rest: f64 = row[..5].iter().sum();
        row[..5]
            .iter_mut()
            .for_each(|x| *x *= (1.0 - 1e-250) / rest);
    }
    let sets: Vec<Vec<Model>> = vec![
        (0..4).map(|_| random_model(&mut r, 5, &ms, lr1)).collect(),
        (0..4)
            .map(|_| random_model(&mut r, 5, &ms, Topology::Ergodic))
            .collect(),
        vec![
            random_model(&mut r, 5, &ms, lr1),
            random_model(&mut r, 5, &ms, Topology::LeftRight { max_jump: 2 }),
            tiny.clone(),
            random_model(&mut r, 5, &ms, lr1),
        ],
        (0..6)
            .map(|k| random_model(&mut r, if k == 4 { 3 } else { 5 }, &ms, lr1))
            .collect(),
    ];
    let mut obs = random_symbols(&mut r, 300, &ms);
    for t in (10..300).step_by(37) {
        obs[t * 2] = 5; // the tiny symbol, for the fallback
    }
    for models in &sets {
        let views: Vec<HmmView<'_>> = models.iter().map(|m| m.view()).collect();
        let priors = vec![0.0; views.len()];
        let classifier = Classifier::new(&views, &priors).unwrap();
        let mut work = vec![0.0; classifier.workspace_len()];
        let mut ll = vec![0.0; views.len()];
        classifier
            .score(&Window::new(&obs, 2).unwrap(), &mut work, &mut ll)
            .unwrap();
        for (k, m) in models.iter().enumerate() {
            let expected = score_log_space(m, &obs);
            assert!(
                rel_close(ll[k], expected, LONG_REL),
                "model {k}: {} vs {expected}",
                ll[k]
            );
            assert!(rel_close(score(m, &obs), expected, LONG_REL));
        }
    }
}
