//! The online recogniser fed arbitrary sample streams, with a small random
//! model built in the target (sizes, topology, zeroed emissions, priors and
//! the recogniser settings all come from the input).
//!
//! Properties: no panic; settings are either accepted or refused with an
//! error; a non-finite velocity is refused without changing the state;
//! every output is consistent (decision and leader below C, posteriors
//! finite, in [0, 1] and summing to 1 or all 0, no NaN log-likelihood);
//! `push_slice` gives exactly the decisions of one-by-one pushes; with an
//! unknown rule from the input, the decision may also be C (unknown). The raw
//! f32 samples also go through the PSD framer and a codebook.
#![no_main]

use intent_core::hmm::{init_random, HmmView, Shape, Topology};
use intent_core::psd::{FrameConfig, Framer, WindowKind, SUPPORTED_FRAME_LENS};
use intent_core::recognizer::{
    Features, Output, Recognizer, RecognizerConfig, RecognizerModel, UnknownRule, UnknownStatistic,
};
use intent_core::rng::SplitMix64;
use intent_core::stillness::StillRule;
use intent_core::vq::Codebook;
use intent_core::{Vec2, Vector};
use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;

#[derive(Arbitrary, Debug)]
struct Input {
    seed: u64,
    classes: u8,
    states: u8,
    symbols: [u8; 2],
    ergodic: bool,
    max_jump: u8,
    zero_mask: u64,
    priors: [f64; 8],
    frame_len: u8,
    hop: u8,
    periodic: bool,
    log_floor: Option<f32>,
    window: u8,
    min_frames: u8,
    sample_rate_hz: f64,
    hysteresis_s: f64,
    codeword_scale: f32,
    unknown: Option<(u8, f64)>,
    still: Option<(f64, f64, u8)>,
    samples: Vec<[f64; 4]>,
    raw: Vec<f32>,
}

fuzz_target!(|input: Input| run(input));

fn run(input: Input) {
    let mut rng = SplitMix64::new(input.seed);
    let c = 1 + usize::from(input.classes % 8);
    let n = 1 + usize::from(input.states % 6);
    let m = [
        1 + usize::from(input.symbols[0] % 8),
        1 + usize::from(input.symbols[1] % 8),
    ];
    let framing = framing_of(&input);
    let dim = framing.n_bins();

    let books = codebooks(&mut rng, input.codeword_scale, m, dim);
    let bp = Codebook::new(&books[0], dim).expect("finite codewords");
    let bo = Codebook::new(&books[1], dim).expect("finite codewords");
    let shape = Shape::new(n, &m).expect("small sizes");
    let params = class_params(&input, &mut rng, &shape, c);
    let mut views = Vec::with_capacity(c);
    for (start, trans, emis) in &params {
        match HmmView::new(shape, start, trans, emis) {
            Ok(v) => views.push(v),
            // Renormalised rows can miss the stochastic tolerance only by
            // rounding; that is the view's call to make.
            Err(_) => return,
        }
    }
    let log_priors: Vec<f64> = input.priors[..c].to_vec();
    let Ok(model) = RecognizerModel::new(bp, bo, &views, &log_priors) else {
        // NaN / +inf / all −inf priors are refused.
        assert!(
            log_priors.iter().any(|p| p.is_nan() || *p == f64::INFINITY)
                || log_priors.iter().all(|p| *p == f64::NEG_INFINITY)
        );
        return;
    };
    let config = recognizer_config(&input, framing);
    let Ok(mut one) = Recognizer::new(config, &model) else {
        assert!(config.validate().is_err(), "valid settings refused");
        return;
    };
    let mut batch = one.clone();
    let unknown = config.unknown.is_some();
    let accepted = push_one_by_one(&mut one, &model, &input.samples, c, unknown);
    let mut got = vec![None; accepted.velocities.len()];
    batch
        .push_slice(&model, &accepted.velocities, &accepted.references, &mut got)
        .expect("the accepted samples are accepted again");
    assert_eq!(got, accepted.decisions);

    check_framer(framing, &input.raw, &bp, m[0]);
}

/// The PSD framing of the input: a supported frame length, any hop up to
/// it, either window.
fn framing_of(input: &Input) -> FrameConfig {
    let k = SUPPORTED_FRAME_LENS[usize::from(input.frame_len) % SUPPORTED_FRAME_LENS.len()];
    let hop = 1 + usize::from(input.hop) % k;
    let kind = if input.periodic {
        WindowKind::Periodic
    } else {
        WindowKind::Symmetric
    };
    FrameConfig::new(k, hop, kind).expect("a supported framing")
}

/// Codebooks in feature units, one per stream, of `m[s]` codewords of
/// `dim` components each, drawn from `rng` in [0, scale).
fn codebooks(rng: &mut SplitMix64, scale: f32, m: [usize; 2], dim: usize) -> [Vec<f32>; 2] {
    let scale = if scale.is_finite() {
        scale.abs().min(1e6)
    } else {
        1.0
    };
    let mut books = [vec![0.0f32; m[0] * dim], vec![0.0f32; m[1] * dim]];
    for book in &mut books {
        for w in book.iter_mut() {
            *w = (rng.next_f64() as f32) * scale;
        }
    }
    books
}

/// Class models: random stochastic parameters that respect the topology,
/// with some emission entries zeroed (rows renormalised) so that windows
/// can be impossible under a class. One (start, transition, emission) per
/// class.
#[allow(clippy::type_complexity)]
fn class_params(
    input: &Input,
    rng: &mut SplitMix64,
    shape: &Shape<'_>,
    c: usize,
) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let topology = if input.ergodic {
        Topology::Ergodic
    } else {
        Topology::LeftRight {
            max_jump: usize::from(input.max_jump % 4),
        }
    };
    let mut params = Vec::with_capacity(c);
    for class in 0..c {
        let mut start = vec![0.0; shape.start_len()];
        let mut trans = vec![0.0; shape.transition_len()];
        let mut emis = vec![0.0; shape.emission_len()];
        init_random(
            shape,
            topology,
            rng.next_u64(),
            &mut start,
            &mut trans,
            &mut emis,
        )
        .expect("sizes match");
        zero_emissions(shape, input.zero_mask, class * 7, &mut emis);
        params.push((start, trans, emis));
    }
    params
}

/// Zeroes the emission entries whose bits of `zero_mask` are set (bits
/// counted from `bit` over all entries, wrapping at 64) and renormalises
/// each row; a row left all zero puts its mass on symbol 0.
fn zero_emissions(shape: &Shape<'_>, zero_mask: u64, mut bit: usize, emis: &mut [f64]) {
    let n = shape.n_states();
    for (s, &m) in shape.n_symbols().iter().enumerate() {
        let off = shape.emission_offset(s);
        for row in emis[off..off + n * m].chunks_exact_mut(m) {
            for e in row.iter_mut() {
                if zero_mask >> (bit % 64) & 1 == 1 {
                    *e = 0.0;
                }
                bit += 1;
            }
            let sum: f64 = row.iter().sum();
            if sum > 0.0 {
                row.iter_mut().for_each(|e| *e /= sum);
            } else {
                row[0] = 1.0;
            }
        }
    }
}

/// The recogniser settings of the input, on `framing`.
fn recognizer_config(input: &Input, framing: FrameConfig) -> RecognizerConfig {
    RecognizerConfig {
        framing,
        features: match input.log_floor {
            Some(floor) => Features::LogPower { floor },
            None => Features::Power,
        },
        window: usize::from(input.window % 80),
        min_frames: usize::from(input.min_frames % 80),
        sample_rate_hz: input.sample_rate_hz,
        hysteresis_s: input.hysteresis_s,
        unknown: input.unknown.map(|(which, threshold)| UnknownRule {
            statistic: match which % 4 {
                0 => UnknownStatistic::BestLogLikelihoodPerFrame,
                1 => UnknownStatistic::PosteriorMargin,
                2 => UnknownStatistic::PosteriorCertainty,
                _ => UnknownStatistic::GoalProgress,
            },
            threshold,
        }),
        still: input.still.map(|(speed_mps, duration_s, class)| StillRule {
            speed_mps,
            duration_s,
            class: usize::from(class % 9),
        }),
    }
}

/// The samples a recogniser accepted, with its decisions.
struct Accepted {
    velocities: Vec<Vec2>,
    references: Vec<Vec2>,
    decisions: Vec<Option<usize>>,
}

/// Pushes `samples` (velocity x, y, reference x, y) one by one into a
/// recogniser of `c` classes (with an unknown rule if `unknown`), checking
/// that only non-finite velocities are refused, and without a state change,
/// and that every output is consistent.
fn push_one_by_one(
    one: &mut Recognizer,
    model: &RecognizerModel<'_>,
    samples: &[[f64; 4]],
    c: usize,
    unknown: bool,
) -> Accepted {
    let mut accepted = Accepted {
        velocities: Vec::new(),
        references: Vec::new(),
        decisions: Vec::new(),
    };
    for s in samples {
        let v = Vec2::new(s[0], s[1]);
        let d = Vec2::new(s[2], s[3]);
        let before = (one.samples(), one.frames(), one.decision());
        match one.push(model, v, d) {
            Err(_) => {
                assert!(!v.is_finite(), "a finite velocity was refused");
                assert_eq!(before, (one.samples(), one.frames(), one.decision()));
            }
            Ok(out) => {
                assert!(v.is_finite());
                check_output(one, &out, c, unknown);
                accepted.velocities.push(v);
                accepted.references.push(d);
                accepted.decisions.push(out.decision);
            }
        }
    }
    accepted
}

/// Decision and leader below C (or C, the unknown decision, with an unknown
/// rule), posteriors finite, in [0, 1] and summing to 1 or all 0, no NaN
/// log-likelihood.
fn check_output(one: &Recognizer, out: &Output, c: usize, unknown: bool) {
    let decisions_below = if unknown { c + 1 } else { c };
    if let Some(d) = out.decision {
        assert!(d < decisions_below);
    }
    if let Some(l) = out.leader {
        assert!(l < decisions_below);
    }
    assert!(out.posterior.is_finite());
    let posts = one.posteriors();
    assert_eq!(posts.len(), c);
    let sum: f64 = posts.iter().sum();
    assert!(posts
        .iter()
        .all(|p| p.is_finite() && (0.0..=1.0 + 1e-12).contains(p)));
    assert!(
        sum == 0.0 || (sum - 1.0).abs() < 1e-9,
        "posteriors sum to {sum}"
    );
    assert!(one.log_likelihoods().iter().all(|l| !l.is_nan()));
}

/// Raw f32 samples into the framer and the codebook `book` of `m`
/// codewords. Bins are never negative; they may overflow (∞ or NaN,
/// documented) only when a sample of the frame exceeds 1e15 in magnitude.
fn check_framer(framing: FrameConfig, raw: &[f32], book: &Codebook<'_>, m: usize) {
    let k = framing.frame_len();
    let dim = framing.n_bins();
    let mut framer = Framer::new(framing);
    let mut recent: std::collections::VecDeque<f32> = std::collections::VecDeque::new();
    for &x in raw {
        let pushed = framer.push(x);
        if pushed.is_ok() {
            recent.push_back(x.abs());
            if recent.len() > k {
                recent.pop_front();
            }
        }
        let tame = recent.iter().all(|a| *a <= 1e15);
        match pushed {
            Err(_) => assert!(!x.is_finite()),
            Ok(Some(bins)) => {
                assert_eq!(bins.len(), dim);
                assert!(bins.iter().all(|b| b.is_nan() || *b >= 0.0), "{bins:?}");
                if tame {
                    assert!(bins.iter().all(|b| b.is_finite()), "{bins:?}");
                }
                if bins.iter().all(|b| b.is_finite()) {
                    let near = book.nearest(bins).expect("finite spectrum");
                    assert!(near.index < m);
                }
            }
            Ok(None) => {}
        }
    }
}
