//! The online recogniser (SPEC §3.5): chunking invariance, hysteresis timing,
//! fail-safe input handling and model checks.

use intent::core::hmm::{init_random, HmmView, Shape, Topology};
use intent::core::psd::FrameConfig;
use intent::core::recognizer::{Features, Recognizer, RecognizerConfig, RecognizerModel};
use intent::core::vq::Codebook;
use intent::core::{Error, Vec2, Vector};
use proptest::prelude::*;
use rand::Rng;

use crate::util::rng;

/// Two codewords per stream: a still hand (zero spectrum) and a moving one.
/// The "moving" codeword is the PSD of a 0.1 m/s constant-speed stream,
/// P_0 = (0.1·Σh)²/H with the symmetric Hamming window of 16.
fn two_codewords() -> Vec<f32> {
    let h: Vec<f64> = (0..16)
        .map(|n| 0.54 - 0.46 * (2.0 * std::f64::consts::PI * n as f64 / 15.0).cos())
        .collect();
    let sum: f64 = h.iter().sum();
    let energy: f64 = h.iter().map(|x| x * x).sum();
    let p0 = (0.1 * sum).powi(2) / (16.0 * energy);
    let mut book = vec![0.0f32; 18];
    book[9] = p0 as f32;
    book
}

/// Class 0 emits "still" with probability 0.9 on both streams; class 1 emits
/// "moving" along the reference and "still" across it (motion along x).
struct TwoClass {
    book: Vec<f32>,
    symbols: [usize; 2],
    emissions: [Vec<f64>; 2],
    log_priors: [f64; 2],
}

impl TwoClass {
    fn new() -> Self {
        Self {
            book: two_codewords(),
            symbols: [2, 2],
            emissions: [vec![0.9, 0.1, 0.9, 0.1], vec![0.1, 0.9, 0.9, 0.1]],
            log_priors: [0.5f64.ln(); 2],
        }
    }
}

fn with_model<R>(f: impl FnOnce(&RecognizerModel<'_>) -> R) -> R {
    let m = TwoClass::new();
    let shape = Shape::new(1, &m.symbols).unwrap();
    let views = [
        HmmView::new(shape, &[1.0], &[1.0], &m.emissions[0]).unwrap(),
        HmmView::new(shape, &[1.0], &[1.0], &m.emissions[1]).unwrap(),
    ];
    let book = Codebook::new(&m.book, 9).unwrap();
    let model = RecognizerModel::new(book, book, &views, &m.log_priors).unwrap();
    f(&model)
}

fn config(hysteresis_s: f64) -> RecognizerConfig {
    RecognizerConfig {
        window: 4,
        min_frames: 2,
        hysteresis_s,
        ..RecognizerConfig::default()
    }
}

/// Samples: `still` samples at rest, then moving at 0.1 m/s along x.
fn still_then_moving(still: usize, moving: usize) -> Vec<Vec2> {
    (0..still + moving)
        .map(|i| {
            if i < still {
                Vec2::new(0.0, 0.0)
            } else {
                Vec2::new(0.1, 0.0)
            }
        })
        .collect()
}

/// Index of the first sample after which the decision is `class`.
fn first_decision(decisions: &[Option<usize>], class: usize) -> Option<usize> {
    decisions.iter().position(|d| *d == Some(class))
}

#[test]
fn hysteresis_delays_the_switch_by_the_set_time() {
    with_model(|model| {
        let samples = still_then_moving(200, 200);
        let refs = vec![Vec2::new(1.0, 0.0); samples.len()];
        let mut at = Vec::new();
        for hysteresis in [0.0, 0.08, 0.16, 0.4] {
            let mut r = Recognizer::new(config(hysteresis), model).unwrap();
            let mut decisions = vec![None; samples.len()];
            r.push_slice(model, &samples, &refs, &mut decisions)
                .unwrap();
            assert_eq!(first_decision(&decisions, 0).map(|i| i < 200), Some(true));
            at.push(first_decision(&decisions, 1).expect("switches to moving"));
        }
        // One frame hop is 8 samples = 0.08 s at 100 Hz; the switch comes
        // exactly ceil(hysteresis / 0.08) hops after the immediate one.
        let hop = 8;
        assert_eq!(at[1] - at[0], hop);
        assert_eq!(at[2] - at[0], 2 * hop);
        assert_eq!(at[3] - at[0], 5 * hop);
    });
}

#[test]
fn a_short_blip_does_not_flip_the_decision() {
    with_model(|model| {
        // 32 moving samples inside a still stretch: the "moving" class leads
        // for fewer scorings than the hysteresis asks.
        let mut samples = still_then_moving(200, 0);
        for s in samples.iter_mut().skip(120).take(32) {
            *s = Vec2::new(0.1, 0.0);
        }
        let refs = vec![Vec2::new(1.0, 0.0); samples.len()];
        let mut quick = Recognizer::new(config(0.0), model).unwrap();
        let mut slow = Recognizer::new(config(0.4), model).unwrap();
        let mut dq = vec![None; samples.len()];
        let mut ds = vec![None; samples.len()];
        quick.push_slice(model, &samples, &refs, &mut dq).unwrap();
        slow.push_slice(model, &samples, &refs, &mut ds).unwrap();
        assert!(
            dq.contains(&Some(1)),
            "without hysteresis the blip flips the decision"
        );
        assert!(!ds.contains(&Some(1)), "with 0.4 s hysteresis it must not");
    });
}

#[test]
fn a_rejected_sample_changes_nothing() {
    with_model(|model| {
        let samples = still_then_moving(50, 100);
        let refs = vec![Vec2::new(1.0, 0.0); samples.len()];
        let mut clean = Recognizer::new(config(0.16), model).unwrap();
        let mut dirty = Recognizer::new(config(0.16), model).unwrap();
        for (i, (&v, &d)) in samples.iter().zip(&refs).enumerate() {
            if i % 17 == 3 {
                let bad = dirty.push(model, Vec2::new(f64::NAN, 0.0), d);
                assert!(matches!(
                    bad,
                    Err(Error::NonFinite {
                        what: "velocity",
                        ..
                    })
                ));
                let inf = dirty.push(model, Vec2::new(0.0, f64::INFINITY), d);
                assert!(inf.is_err());
            }
            let a = clean.push(model, v, d).unwrap();
            let b = dirty.push(model, v, d).unwrap();
            assert_eq!(a, b, "sample {i}");
        }
    });
}

#[test]
fn reset_forgets_everything() {
    with_model(|model| {
        let samples = still_then_moving(80, 80);
        let refs = vec![Vec2::new(0.0, 1.0); samples.len()];
        let mut r = Recognizer::new(config(0.08), model).unwrap();
        let mut first = vec![None; samples.len()];
        r.push_slice(model, &samples, &refs, &mut first).unwrap();
        r.reset();
        assert_eq!(r.decision(), None);
        assert_eq!(r.frames_in_window(), 0);
        let mut second = vec![None; samples.len()];
        r.push_slice(model, &samples, &refs, &mut second).unwrap();
        assert_eq!(first, second);
    });
}

#[test]
fn bad_settings_and_mismatched_models_are_errors() {
    with_model(|model| {
        let bad = [
            RecognizerConfig {
                window: 0,
                ..config(0.0)
            },
            RecognizerConfig {
                window: 65,
                ..config(0.0)
            },
            RecognizerConfig {
                min_frames: 5,
                ..config(0.0)
            },
            RecognizerConfig {
                sample_rate_hz: f64::NAN,
                ..config(0.0)
            },
            RecognizerConfig {
                hysteresis_s: -1.0,
                ..config(0.0)
            },
            RecognizerConfig {
                features: Features::LogPower { floor: 0.0 },
                ..config(0.0)
            },
            RecognizerConfig {
                framing: FrameConfig::new(32, 8, Default::default()).unwrap(),
                ..config(0.0)
            },
        ];
        for c in bad {
            assert!(Recognizer::new(c, model).is_err(), "{c:?} must be refused");
        }
    });
    // Model whose alphabet does not match the codebook.
    let book = two_codewords();
    let symbols = [3usize, 2];
    let shape = Shape::new(1, &symbols).unwrap();
    let e = [0.5, 0.25, 0.25, 0.5, 0.5];
    let view = HmmView::new(shape, &[1.0], &[1.0], &e).unwrap();
    let views = [view];
    let cb = Codebook::new(&book, 9).unwrap();
    assert!(matches!(
        RecognizerModel::new(cb, cb, &views, &[0.0]),
        Err(Error::Mismatch { .. })
    ));
}

fn random_model_parts(seed: u64) -> (Vec<f32>, Vec<Vec<f64>>) {
    let mut r = rng(seed);
    let book: Vec<f32> = (0..8 * 9).map(|_| r.random_range(0.0..1e-3f32)).collect();
    let symbols = [8usize, 8];
    let shape = Shape::new(3, &symbols).unwrap();
    let mut parts = Vec::new();
    for c in 0..3u64 {
        let mut s = vec![0.0; shape.start_len()];
        let mut t = vec![0.0; shape.transition_len()];
        let mut e = vec![0.0; shape.emission_len()];
        init_random(&shape, Topology::Ergodic, seed + c, &mut s, &mut t, &mut e).unwrap();
        parts.push([s, t, e].concat());
    }
    (book, parts)
}

/// The three-class model of `random_model_parts(seed)`, handed to `f`.
fn with_random_model<R>(seed: u64, f: impl FnOnce(&RecognizerModel<'_>) -> R) -> R {
    let (book, parts) = random_model_parts(seed);
    let symbols = [8usize, 8];
    let shape = Shape::new(3, &symbols).unwrap();
    let (sl, tl) = (shape.start_len(), shape.transition_len());
    let views: Vec<HmmView> = parts
        .iter()
        .map(|p| HmmView::new(shape, &p[..sl], &p[sl..sl + tl], &p[sl + tl..]).unwrap())
        .collect();
    let cb = Codebook::new(&book, 9).unwrap();
    let priors = [-(3f64.ln()); 3];
    f(&RecognizerModel::new(cb, cb, &views, &priors).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn chunked_pushes_equal_single_pushes(seed in 0u64..1000, cuts in prop::collection::vec(1usize..50, 1..20)) {
        with_random_model(seed, |model| -> Result<(), TestCaseError> {
        let mut r = rng(seed ^ 0xabc);
        let n = 400;
        let v: Vec<Vec2> = (0..n).map(|_| Vec2::new(r.random_range(-0.2..0.2), r.random_range(-0.2..0.2))).collect();
        let d: Vec<Vec2> = (0..n).map(|i| if i % 50 == 7 { Vec2::new(0.0, 0.0) } else { Vec2::new(1.0, r.random_range(-1.0..1.0)) }).collect();
        let cfg = RecognizerConfig { window: 5, min_frames: 3, hysteresis_s: 0.08, ..RecognizerConfig::default() };
        let mut one = Recognizer::new(cfg, model).unwrap();
        let single: Vec<_> = v.iter().zip(&d).map(|(&a, &b)| one.push(model, a, b).unwrap().decision).collect();
        let mut chunked_rec = Recognizer::new(cfg, model).unwrap();
        let mut chunked = vec![None; n];
        let mut at = 0;
        for c in cuts.iter().cycle() {
            if at >= n { break; }
            let end = (at + c).min(n);
            chunked_rec.push_slice(model, &v[at..end], &d[at..end], &mut chunked[at..end]).unwrap();
            at = end;
        }
        prop_assert_eq!(single, chunked);
        prop_assert_eq!(one.posteriors(), chunked_rec.posteriors());
        Ok(())
        })?;
    }
}

/// Posteriors with scene context must be the softmax of log-likelihood +
/// log-prior + offset, computed here independently from the recogniser's
/// own log-likelihoods.
#[test]
fn context_offsets_shift_the_posteriors_like_a_prior() {
    with_model(|model| {
        let samples = still_then_moving(0, 200);
        let refs = vec![Vec2::new(1.0, 0.0); samples.len()];
        let offsets = [1.5, -0.7];
        let mut r = Recognizer::new(config(0.0), model).unwrap();
        r.set_context(&offsets).unwrap();
        assert_eq!(r.context(), &offsets);
        for (&v, &d) in samples.iter().zip(&refs) {
            r.push(model, v, d).unwrap();
        }
        let lls = r.log_likelihoods().to_vec();
        let scores: Vec<f64> = lls
            .iter()
            .zip(&offsets)
            .map(|(l, o)| l + 0.5f64.ln() + o)
            .collect();
        let max = scores.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = scores.iter().map(|s| (s - max).exp()).sum();
        for (p, s) in r.posteriors().iter().zip(&scores) {
            assert!((p - (s - max).exp() / sum).abs() < 1e-12);
        }
        // Clearing the context gives the velocity-only posteriors back.
        let mut plain = Recognizer::new(config(0.0), model).unwrap();
        r.set_context(&[]).unwrap();
        assert_eq!(r.context(), &[0.0, 0.0]);
        for (&v, &d) in samples.iter().zip(&refs) {
            r.push(model, v, d).unwrap();
            plain.push(model, v, d).unwrap();
        }
        assert_eq!(r.posteriors(), plain.posteriors());
    });
}

#[test]
fn a_ruled_out_class_is_never_decided_and_bad_offsets_are_refused() {
    with_model(|model| {
        let samples = still_then_moving(200, 200);
        let refs = vec![Vec2::new(1.0, 0.0); samples.len()];
        let mut r = Recognizer::new(config(0.0), model).unwrap();
        r.set_context(&[0.0, f64::NEG_INFINITY]).unwrap();
        let mut decisions = vec![None; samples.len()];
        r.push_slice(model, &samples, &refs, &mut decisions)
            .unwrap();
        assert!(decisions.contains(&Some(0)));
        assert!(!decisions.contains(&Some(1)), "class 1 was ruled out");
        assert_eq!(r.posteriors()[1], 0.0);
        // Wrong length, NaN and +∞ are errors and leave the offsets as they were.
        assert!(matches!(
            r.set_context(&[0.0, 0.0, 0.0]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            r.set_context(&[f64::NAN, 0.0]),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            r.set_context(&[0.0, f64::INFINITY]),
            Err(Error::NonFinite { .. })
        ));
        assert_eq!(r.context()[1], f64::NEG_INFINITY);
        r.reset();
        assert_eq!(r.context(), &[0.0, 0.0]);
    });
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// With no unknown rule, or one that never fires, the decisions and
    /// posteriors are bit-identical; a rule that always fires decides
    /// `unknown` (class C) from the first decision on.
    #[test]
    fn an_unknown_rule_that_never_fires_changes_nothing(seed in 0u64..1000) {
        use intent::core::recognizer::{UnknownRule, UnknownStatistic};
        with_random_model(seed, |model| -> Result<(), TestCaseError> {
        let mut r = rng(seed ^ 0x5eed);
        let n = 300;
        let v: Vec<Vec2> = (0..n).map(|_| Vec2::new(r.random_range(-0.2..0.2), r.random_range(-0.2..0.2))).collect();
        let d = vec![Vec2::new(1.0, 0.0); n];
        let base = RecognizerConfig { window: 4, min_frames: 2, hysteresis_s: 0.08, ..RecognizerConfig::default() };
        let run = |cfg: RecognizerConfig| {
            let mut rec = Recognizer::new(cfg, model).unwrap();
            let out: Vec<(Option<usize>, Vec<f64>)> = v
                .iter()
                .map(|&a| {
                    let o = rec.push(model, a, d[0]).unwrap();
                    (o.decision, rec.posteriors().to_vec())
                })
                .collect();
            (out, rec.unknown_class())
        };
        let rule = |statistic, threshold| RecognizerConfig {
            unknown: Some(UnknownRule { statistic, threshold }),
            ..base
        };
        let (plain, _) = run(base);
        for statistic in [
            UnknownStatistic::BestLogLikelihoodPerFrame,
            UnknownStatistic::PosteriorMargin,
            UnknownStatistic::PosteriorCertainty,
            UnknownStatistic::GoalProgress,
        ] {
            let (never, _) = run(rule(statistic, -1e300));
            prop_assert_eq!(&plain, &never);
            let (always, unknown) = run(rule(statistic, 1e300));
            prop_assert_eq!(unknown, 3);
            for ((p, _), (a, _)) in plain.iter().zip(&always) {
                prop_assert_eq!(p.is_some(), a.is_some());
                if a.is_some() {
                    prop_assert_eq!(*a, Some(3));
                }
            }
        }
        Ok(())
        })?;
    }
}

/// The statistics, against direct computations.
#[test]
fn unknown_statistics_are_the_documented_formulas() {
    use intent::core::recognizer::{UnknownRule, UnknownStatistic};
    let lls = [-12.0, -9.0, -30.0];
    let posts = [0.2, 0.7, 0.1];
    let per_frame = UnknownRule::statistic_of(
        UnknownStatistic::BestLogLikelihoodPerFrame,
        &lls,
        &posts,
        3,
        0.5,
    );
    assert_eq!(per_frame, -3.0);
    let margin = UnknownRule::statistic_of(UnknownStatistic::PosteriorMargin, &lls, &posts, 3, 0.5);
    assert!((margin - 0.5).abs() < 1e-15);
    let certainty =
        UnknownRule::statistic_of(UnknownStatistic::PosteriorCertainty, &lls, &posts, 3, 0.5);
    let h: f64 = posts.iter().map(|p: &f64| -p * p.ln()).sum();
    assert!((certainty - (1.0 - h / 3f64.ln())).abs() < 1e-12);
    let uniform = [1.0 / 3.0; 3];
    let flat =
        UnknownRule::statistic_of(UnknownStatistic::PosteriorCertainty, &lls, &uniform, 3, 0.5);
    let progress = UnknownRule::statistic_of(UnknownStatistic::GoalProgress, &lls, &posts, 3, 0.25);
    assert_eq!(progress, 0.25);
    assert!(flat.abs() < 1e-12);
    assert!(UnknownRule::statistic_of(
        UnknownStatistic::BestLogLikelihoodPerFrame,
        &lls,
        &posts,
        0,
        0.5
    )
    .is_nan());
    let bad = UnknownRule {
        statistic: UnknownStatistic::PosteriorMargin,
        threshold: f64::NAN,
    };
    assert!(bad.validate().is_err());
}

/// With the goal-progress rule, the statistic at every scoring is a
/// `GoalProgress` tracker's over the components against the reference
/// the recogniser holds, and a reset starts it again.
#[test]
fn the_goal_progress_statistic_is_tracked_over_every_sample() {
    use intent::core::decompose::decompose_planar;
    use intent::core::progress::GoalProgress;
    use intent::core::recognizer::{UnknownRule, UnknownStatistic};
    with_random_model(7, |model| {
        let config = RecognizerConfig {
            window: 4,
            min_frames: 2,
            unknown: Some(UnknownRule {
                statistic: UnknownStatistic::GoalProgress,
                threshold: 0.3,
            }),
            ..RecognizerConfig::default()
        };
        let mut rec = Recognizer::new(config, model).unwrap();
        let mut r = rng(70);
        for round in 0..2 {
            let mut tracker = GoalProgress::new(config.framing.hop(), config.sample_rate_hz);
            let (mut scored, mut rejected) = (0, 0);
            for i in 0..400 {
                let v = Vec2::new(r.random_range(-0.2..0.2), r.random_range(-0.05..0.25));
                // The reference turns halfway, and is missing now and then.
                let d = match i % 50 {
                    25 => Vec2::ZERO,
                    _ if i < 200 => Vec2::new(0.0, 1.0),
                    _ => Vec2::new(1.0, 0.0),
                };
                let o = rec.push(model, v, d).unwrap();
                let held = if i < 200 {
                    Vec2::new(0.0, 1.0)
                } else {
                    Vec2::new(1.0, 0.0)
                };
                let c = decompose_planar(v, held);
                tracker.push(c.parallel, c.orthogonal);
                if o.frame_completed && rec.frames_in_window() >= 2 {
                    scored += 1;
                    assert_eq!(rec.unknown_statistic().to_bits(), tracker.value().to_bits());
                    rejected += usize::from(o.leader == Some(rec.unknown_class()));
                    assert_eq!(
                        o.leader == Some(rec.unknown_class()),
                        tracker.value() < 0.3,
                        "round {round}, sample {i}"
                    );
                }
            }
            assert!(
                scored > 40 && rejected > 0 && rejected < scored,
                "{rejected} of {scored}"
            );
            rec.reset();
        }
    });
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// A still rule that never fires changes no decision or posterior; one
    /// that always fires decides its class from the first decision on,
    /// over an unknown rule that always fires too (holding still is
    /// stopping); the posteriors stay the scores'.
    #[test]
    fn a_still_rule_decides_its_class_only_while_still(seed in 0u64..1000) {
        use intent::core::recognizer::{UnknownRule, UnknownStatistic};
        use intent::core::stillness::StillRule;
        with_random_model(seed, |model| -> Result<(), TestCaseError> {
        let mut r = rng(seed ^ 0x571);
        let n = 300;
        let v: Vec<Vec2> = (0..n).map(|_| Vec2::new(r.random_range(-0.2..0.2), r.random_range(-0.2..0.2))).collect();
        let d = Vec2::new(1.0, 0.0);
        let base = RecognizerConfig { window: 4, min_frames: 2, hysteresis_s: 0.08, ..RecognizerConfig::default() };
        let run = |cfg: RecognizerConfig| {
            let mut rec = Recognizer::new(cfg, model).unwrap();
            v.iter()
                .map(|&a| {
                    let o = rec.push(model, a, d).unwrap();
                    (o.decision, rec.posteriors().to_vec())
                })
                .collect::<Vec<_>>()
        };
        let still = |speed_mps| Some(StillRule { speed_mps, duration_s: 0.0, class: 2 });
        let plain = run(base);
        let never = run(RecognizerConfig { still: still(f64::MIN_POSITIVE), ..base });
        prop_assert_eq!(&plain, &never);
        let unknown = Some(UnknownRule { statistic: UnknownStatistic::PosteriorMargin, threshold: 1e300 });
        let always = run(RecognizerConfig { still: still(1e300), unknown, ..base });
        for ((p, pp), (a, ap)) in plain.iter().zip(&always) {
            prop_assert_eq!(p.is_some(), a.is_some());
            if a.is_some() {
                prop_assert_eq!(*a, Some(2));
            }
            prop_assert_eq!(pp, ap);
        }
        Ok(())
        })?;
    }
}

#[test]
fn a_still_rule_waits_for_its_duration_and_names_a_class_of_the_model() {
    use intent::core::stillness::StillRule;
    with_model(|model| {
        // Class 1 explains motion along x; the rule makes a still hand class 1
        // (the moving class, so that only the rule can decide it) once it
        // has been still for 0.4 s: five 0.08 s blocks, decided at the first
        // scoring after the fifth block, sample 40.
        let rule = StillRule {
            speed_mps: 0.005,
            duration_s: 0.4,
            class: 1,
        };
        let cfg = RecognizerConfig {
            still: Some(rule),
            ..config(0.0)
        };
        let mut r = Recognizer::new(cfg, model).unwrap();
        let v = still_then_moving(100, 0);
        let decisions: Vec<Option<usize>> = v
            .iter()
            .map(|&a| r.push(model, a, Vec2::new(1.0, 0.0)).unwrap().decision)
            .collect();
        assert_eq!(first_decision(&decisions, 0), Some(23));
        assert_eq!(first_decision(&decisions, 1), Some(39));
        let bad = RecognizerConfig {
            still: Some(StillRule { class: 2, ..rule }),
            ..cfg
        };
        assert!(matches!(
            Recognizer::new(bad, model),
            Err(Error::OutOfRange { .. })
        ));
    });
}
