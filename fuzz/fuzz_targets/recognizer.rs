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
    Features, Recognizer, RecognizerConfig, RecognizerModel, UnknownRule, UnknownStatistic,
};
use intent_core::rng::SplitMix64;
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
    let topology = if input.ergodic {
        Topology::Ergodic
    } else {
        Topology::LeftRight {
            max_jump: usize::from(input.max_jump % 4),
        }
    };
    let k = SUPPORTED_FRAME_LENS[usize::from(input.frame_len) % SUPPORTED_FRAME_LENS.len()];
    let hop = 1 + usize::from(input.hop) % k;
    let kind = if input.periodic {
        WindowKind::Periodic
    } else {
        WindowKind::Symmetric
    };
    let framing = FrameConfig::new(k, hop, kind).expect("a supported framing");
    let dim = framing.n_bins();

    // Codebooks in feature units, one per stream.
    let scale = if input.codeword_scale.is_finite() {
        input.codeword_scale.abs().min(1e6)
    } else {
        1.0
    };
    let mut books = [vec![0.0f32; m[0] * dim], vec![0.0f32; m[1] * dim]];
    for book in &mut books {
        for w in book.iter_mut() {
            *w = (rng.next_f64() as f32) * scale;
        }
    }
    let bp = Codebook::new(&books[0], dim).expect("finite codewords");
    let bo = Codebook::new(&books[1], dim).expect("finite codewords");

    // Class models: random stochastic parameters that respect the topology,
    // with some emission entries zeroed (rows renormalised) so that windows
    // can be impossible under a class.
    let shape = Shape::new(n, &m).expect("small sizes");
    let mut params = Vec::with_capacity(c);
    for class in 0..c {
        let mut start = vec![0.0; shape.start_len()];
        let mut trans = vec![0.0; shape.transition_len()];
        let mut emis = vec![0.0; shape.emission_len()];
        init_random(
            &shape,
            topology,
            rng.next_u64(),
            &mut start,
            &mut trans,
            &mut emis,
        )
        .expect("sizes match");
        let mut bit = class * 7;
        for s in 0..2 {
            let off = shape.emission_offset(s);
            for row in emis[off..off + n * m[s]].chunks_exact_mut(m[s]) {
                for e in row.iter_mut() {
                    if input.zero_mask >> (bit % 64) & 1 == 1 {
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
        params.push((start, trans, emis));
    }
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
    let config = RecognizerConfig {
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
    };
    // The unknown decision is index C, one past the classes.
    let decisions_below = if config.unknown.is_some() { c + 1 } else { c };
    let Ok(mut one) = Recognizer::new(config, &model) else {
        assert!(config.validate().is_err(), "valid settings refused");
        return;
    };
    let mut batch = one.clone();

    let mut velocities = Vec::new();
    let mut references = Vec::new();
    let mut decisions = Vec::new();
    for s in &input.samples {
        let v = Vec2::new(s[0], s[1]);
        let d = Vec2::new(s[2], s[3]);
        let before = (one.samples(), one.frames(), one.decision());
        match one.push(&model, v, d) {
            Err(_) => {
                assert!(!v.is_finite(), "a finite velocity was refused");
                assert_eq!(before, (one.samples(), one.frames(), one.decision()));
            }
            Ok(out) => {
                assert!(v.is_finite());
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
                velocities.push(v);
                references.push(d);
                decisions.push(out.decision);
            }
        }
    }
    let mut got = vec![None; velocities.len()];
    batch
        .push_slice(&model, &velocities, &references, &mut got)
        .expect("the accepted samples are accepted again");
    assert_eq!(got, decisions);

    // Raw f32 samples into the framer and the codebook. Bins are never
    // negative; they may overflow (∞ or NaN, documented) only when a sample
    // of the frame exceeds 1e15 in magnitude.
    let mut framer = Framer::new(framing);
    let mut recent: std::collections::VecDeque<f32> = std::collections::VecDeque::new();
    for &x in &input.raw {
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
                    let near = bp.nearest(bins).expect("finite spectrum");
                    assert!(near.index < m[0]);
                }
            }
            Ok(None) => {}
        }
    }
}
