//! The online recogniser: one velocity sample in, an intent decision out
//! (SPEC §3.5).
//!
//! Per sample: split the velocity against the reference direction
//! ([`crate::decompose`]), push the two components into two PSD framers.
//! Whenever a frame completes (every `hop` samples): turn both spectra into
//! features, encode each with its stream's codebook, append the symbol pair
//! to a ring of the last W frames, score the ring under every class model,
//! turn the scores into posteriors and update the decision with hysteresis.
//!
//! The recogniser owns only fixed-size state (no allocation, no borrow); the
//! trained model is a [`RecognizerModel`] of views over the caller's slices,
//! passed to every [`Recognizer::push`]. That keeps one model shareable by
//! many recognisers and lets owned wrappers (Python, the simulator) hold both
//! without self-references.
//!
//! # Examples
//! ```
//! use intent_core::hmm::{HmmView, Shape};
//! use intent_core::recognizer::{Recognizer, RecognizerConfig, RecognizerModel};
//! use intent_core::vq::Codebook;
//! use intent_core::Vec2;
//!
//! // Two one-codeword codebooks of 9-D spectra and one single-state model per
//! // class: the smallest model there is (a real one comes from training).
//! let codewords = [0.0f32; 9];
//! let book = Codebook::new(&codewords, 9)?;
//! let symbols = [1usize, 1];
//! let shape = Shape::new(1, &symbols)?;
//! let one = HmmView::new(shape, &[1.0], &[1.0], &[1.0, 1.0])?;
//! let models = [one, one];
//! let log_priors = [0.0f64.ln(), 1.0f64.ln()]; // class 1 certain
//! let model = RecognizerModel::new(book, book, &models, &log_priors)?;
//!
//! let config = RecognizerConfig { window: 2, min_frames: 1, ..RecognizerConfig::default() };
//! let mut recognizer = Recognizer::new(config, &model)?;
//! let mut last = None;
//! for _ in 0..40 {
//!     last = recognizer.push(&model, Vec2::new(0.01, 0.0), Vec2::new(1.0, 0.0))?.decision;
//! }
//! assert_eq!(last, Some(1));
//! # Ok::<(), intent_core::Error>(())
//! ```

use crate::decompose::decompose_planar;
use crate::geometry::{self, Vec2, Vector};
use crate::hmm::{check_log_weights, posteriors_from_log_likelihoods, Classifier, HmmView, Window};
use crate::progress::GoalProgress;
use crate::psd::{FrameConfig, Framer, MAX_BINS};
use crate::stillness::{StillRule, Stillness};
use crate::vq::{Codebook, Nearest, PreparedCodebook};
use crate::Error;

/// Number of observation streams: the velocity along and across the reference.
pub const N_STREAMS: usize = 2;
/// Longest window of frames the recogniser can hold.
pub const MAX_WINDOW: usize = 64;
/// Most class models the recogniser can score.
pub const MAX_CLASSES: usize = 8;
/// Most states a class model may have.
pub const MAX_STATES: usize = 32;

/// How a PSD vector becomes the feature vector the codebooks quantise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Features {
    /// The PSD bins as they are, (m/s)² per bin (the paper).
    #[default]
    Power,
    /// ln(P + floor) per bin: spectra of slow and fast motions differ by
    /// orders of magnitude, and a Euclidean codebook on raw power spends
    /// nearly all its codewords on the fastest frames. `floor` in (m/s)²
    /// keeps a still hand finite.
    LogPower {
        /// Added to every bin before the logarithm, (m/s)²; must be > 0.
        floor: f32,
    },
}

impl Features {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a log floor that is not finite and > 0.
    pub fn validate(&self) -> Result<(), Error> {
        match *self {
            Features::Power => Ok(()),
            Features::LogPower { floor } if floor.is_finite() && floor > 0.0 => Ok(()),
            Features::LogPower { .. } => Err(Error::OutOfRange {
                what: "features.floor (must be finite and > 0)",
            }),
        }
    }

    /// Turns PSD bins into features in place. Every feature is finite: a
    /// bin that overflowed f32 (the spectrum of absurdly fast motion) is
    /// saturated to `f32::MAX` so that quantisation never sees an infinity.
    pub fn apply(&self, bins: &mut [f32]) {
        if let Features::LogPower { floor } = *self {
            for b in bins.iter_mut() {
                *b = crate::math::lnf(*b + floor);
            }
        }
        for b in bins.iter_mut() {
            *b = if b.is_nan() {
                f32::MAX
            } else {
                b.clamp(-f32::MAX, f32::MAX)
            };
        }
    }
}

/// What the recogniser measures at each scoring to decide that the motion
/// is none of the classes: a statistic of the scored window's scores, or
/// the goal progress over the samples up to it. Each is larger the better
/// the motion is explained; below the rule's threshold it is `unknown`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum UnknownStatistic {
    /// The best class's log-likelihood per frame of the window, nats (both
    /// streams' symbols): low when no class model explains the symbols.
    BestLogLikelihoodPerFrame,
    /// The leading posterior minus the runner-up's, 0 to 1: low when two
    /// classes explain the window equally well.
    PosteriorMargin,
    /// 1 − H/ln C of the posteriors (H their entropy, C the classes), 0 to
    /// 1: low when the posterior is spread over the classes.
    PosteriorCertainty,
    /// The share of the hand's path over about the last
    /// [`GoalProgress::TIME_CONSTANT_S`] seconds that went toward the
    /// pending goal, −1 to 1 ([`GoalProgress`]): low when the hand moves a
    /// lot without making progress along the task's reference (circles,
    /// scribbles, jumps away from the goal). Not a function of the
    /// window's scores: the recogniser tracks it over every sample (only
    /// with a rule on it).
    GoalProgress,
}

/// When a window is `unknown`: its [`UnknownStatistic`] is below
/// `threshold`. A threshold is calibrated on known training windows to a
/// false-rejection rate; the decision then goes through the same
/// hysteresis as any class.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct UnknownRule {
    /// The statistic compared.
    pub statistic: UnknownStatistic,
    /// Windows whose statistic is below it are `unknown` (the statistic's
    /// units: nats per frame, a share 0 to 1, or −1 to 1 for the goal
    /// progress).
    pub threshold: f64,
}

impl UnknownRule {
    /// The statistic of a scored window: `log_likelihoods` per class (nats),
    /// `posteriors` per class, `frames` in the window, and the
    /// [`GoalProgress`] value when the window ended. NaN when undefined
    /// (no class, no frame).
    pub fn statistic_of(
        statistic: UnknownStatistic,
        log_likelihoods: &[f64],
        posteriors: &[f64],
        frames: usize,
        goal_progress: f64,
    ) -> f64 {
        match statistic {
            UnknownStatistic::GoalProgress => goal_progress,
            UnknownStatistic::BestLogLikelihoodPerFrame => {
                let best = log_likelihoods
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                if frames == 0 || log_likelihoods.is_empty() {
                    f64::NAN
                } else {
                    best / frames as f64
                }
            }
            UnknownStatistic::PosteriorMargin => {
                let (mut first, mut second) = (0.0f64, 0.0f64);
                for &p in posteriors {
                    if p > first {
                        second = first;
                        first = p;
                    } else if p > second {
                        second = p;
                    }
                }
                first - second
            }
            UnknownStatistic::PosteriorCertainty => {
                if posteriors.len() < 2 {
                    return 1.0;
                }
                let entropy: f64 = posteriors
                    .iter()
                    .filter(|&&p| p > 0.0)
                    .map(|&p| -p * libm::log(p))
                    .sum();
                1.0 - entropy / libm::log(posteriors.len() as f64)
            }
        }
    }

    /// Checks the threshold.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a threshold that is not finite.
    pub fn validate(&self) -> Result<(), Error> {
        if self.threshold.is_finite() {
            Ok(())
        } else {
            Err(Error::OutOfRange {
                what: "unknown.threshold (must be finite)",
            })
        }
    }
}

/// Settings of the online recogniser.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RecognizerConfig {
    /// PSD framing of both streams (default k = 16, hop 8, symmetric Hamming).
    pub framing: FrameConfig,
    /// Feature transform before quantisation.
    pub features: Features,
    /// W: frames in the scored window (default 8: 16 + 7·8 = 72 samples,
    /// 0.72 s at 100 Hz). Training windows must have the same length.
    pub window: usize,
    /// Frames the ring must hold before the first decision (1..=window;
    /// default = window).
    pub min_frames: usize,
    /// Velocity sample rate, Hz (the paper's 100 Hz).
    pub sample_rate_hz: f64,
    /// How long a new class must lead, s, before the decision switches to it
    /// (rounded up to whole frame hops; 0 switches at once). Default 0.16 s
    /// (two hops at the default framing).
    pub hysteresis_s: f64,
    /// When a window is none of the classes ([`UnknownRule`]); `None`
    /// always decides one of them. An `unknown` decision is the class index
    /// C (one past the last class).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub unknown: Option<UnknownRule>,
    /// When holding still decides a class (stopping) whatever the scores
    /// ([`StillRule`]); `None` leaves every decision to the scores.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub still: Option<StillRule>,
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        Self {
            framing: FrameConfig::default(),
            features: Features::Power,
            window: 8,
            min_frames: 8,
            sample_rate_hz: 100.0,
            hysteresis_s: 0.16,
            unknown: None,
            still: None,
        }
    }
}

impl RecognizerConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::ZeroSize`] for a zero window or min_frames,
    /// [`Error::BufferTooSmall`] for a window above [`MAX_WINDOW`],
    /// [`Error::OutOfRange`] for min_frames above the window, a sample rate
    /// that is not finite and > 0, a hysteresis that is not finite and ≥ 0,
    /// or a bad feature floor.
    pub fn validate(&self) -> Result<(), Error> {
        if self.window == 0 {
            return Err(Error::ZeroSize { what: "window" });
        }
        if self.window > MAX_WINDOW {
            return Err(Error::BufferTooSmall {
                what: "recogniser window capacity (MAX_WINDOW)",
                required: self.window,
                actual: MAX_WINDOW,
            });
        }
        if self.min_frames == 0 {
            return Err(Error::ZeroSize { what: "min_frames" });
        }
        if self.min_frames > self.window {
            return Err(Error::OutOfRange {
                what: "min_frames (must not exceed window)",
            });
        }
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return Err(Error::OutOfRange {
                what: "sample_rate_hz (must be finite and > 0)",
            });
        }
        if !(self.hysteresis_s.is_finite() && self.hysteresis_s >= 0.0) {
            return Err(Error::OutOfRange {
                what: "hysteresis_s (must be finite and >= 0)",
            });
        }
        if let Some(rule) = &self.unknown {
            rule.validate()?;
        }
        if let Some(rule) = &self.still {
            rule.validate()?;
        }
        self.features.validate()
    }

    /// Time between two frames, s.
    pub fn frame_period_s(&self) -> f64 {
        self.framing.hop() as f64 / self.sample_rate_hz
    }

    /// Samples one training window spans: k + (W − 1)·hop.
    pub fn window_samples(&self) -> usize {
        self.framing.frame_len() + (self.window.saturating_sub(1)) * self.framing.hop()
    }

    /// Consecutive scorings a new leader needs before the decision switches.
    fn hysteresis_frames(&self) -> u32 {
        let frames = libm::ceil(self.hysteresis_s / self.frame_period_s() - 1e-9);
        if frames <= 0.0 {
            0
        } else if frames >= f64::from(u32::MAX) {
            u32::MAX
        } else {
            frames as u32
        }
    }
}

/// A stream's quantiser: the plain codebook, or its norm-sorted prepared
/// form (identical symbols, much faster for spectra spanning decades).
#[derive(Clone, Copy, Debug)]
enum Quantiser<'a> {
    Plain(Codebook<'a>),
    Prepared(PreparedCodebook<'a>),
}

impl Quantiser<'_> {
    fn nearest(&self, v: &[f32]) -> Result<Nearest, Error> {
        match self {
            Quantiser::Plain(c) => c.nearest(v),
            Quantiser::Prepared(c) => c.nearest(v),
        }
    }
    fn size(&self) -> usize {
        match self {
            Quantiser::Plain(c) => c.size(),
            Quantiser::Prepared(c) => c.size(),
        }
    }
    fn dim(&self) -> usize {
        match self {
            Quantiser::Plain(c) => c.dim(),
            Quantiser::Prepared(c) => c.dim(),
        }
    }
}

/// A trained recogniser model: one codebook per stream and one HMM per class,
/// as views over the caller's slices.
#[derive(Clone, Copy, Debug)]
pub struct RecognizerModel<'a> {
    codebooks: [Quantiser<'a>; N_STREAMS],
    classifier: Classifier<'a, 'a>,
}

impl<'a> RecognizerModel<'a> {
    /// Puts the parts together: `parallel` quantises the spectra of the
    /// velocity along the reference, `orthogonal` those across it; class k is
    /// `models[k]` with log-prior `log_priors[k]`.
    ///
    /// # Errors
    /// [`Error::Mismatch`] unless both codebooks have the same dimension,
    /// every model has two streams whose alphabets are the codebook sizes;
    /// [`Error::BufferTooSmall`] for more than [`MAX_CLASSES`] classes or a
    /// model above [`MAX_STATES`] states; the classifier's own errors.
    pub fn new(
        parallel: Codebook<'a>,
        orthogonal: Codebook<'a>,
        models: &'a [HmmView<'a>],
        log_priors: &'a [f64],
    ) -> Result<Self, Error> {
        Self::build(
            [Quantiser::Plain(parallel), Quantiser::Plain(orthogonal)],
            models,
            log_priors,
        )
    }

    /// As [`RecognizerModel::new`] with prepared (norm-sorted) codebooks:
    /// the same symbols, found several times faster for PSD features
    /// (see [`PreparedCodebook`]).
    ///
    /// # Errors
    /// As [`RecognizerModel::new`].
    pub fn new_prepared(
        parallel: PreparedCodebook<'a>,
        orthogonal: PreparedCodebook<'a>,
        models: &'a [HmmView<'a>],
        log_priors: &'a [f64],
    ) -> Result<Self, Error> {
        Self::build(
            [
                Quantiser::Prepared(parallel),
                Quantiser::Prepared(orthogonal),
            ],
            models,
            log_priors,
        )
    }

    fn build(
        codebooks: [Quantiser<'a>; N_STREAMS],
        models: &'a [HmmView<'a>],
        log_priors: &'a [f64],
    ) -> Result<Self, Error> {
        let [parallel, orthogonal] = codebooks;
        if parallel.dim() != orthogonal.dim() {
            return Err(Error::Mismatch {
                what: "dimension of the orthogonal codebook vs the parallel one",
                expected: parallel.dim(),
                actual: orthogonal.dim(),
            });
        }
        if models.len() > MAX_CLASSES {
            return Err(Error::BufferTooSmall {
                what: "recogniser class capacity (MAX_CLASSES)",
                required: models.len(),
                actual: MAX_CLASSES,
            });
        }
        let sizes = [parallel.size(), orthogonal.size()];
        for model in models {
            if model.n_states() > MAX_STATES {
                return Err(Error::BufferTooSmall {
                    what: "recogniser state capacity (MAX_STATES)",
                    required: model.n_states(),
                    actual: MAX_STATES,
                });
            }
            let symbols = model.shape().n_symbols();
            if symbols.len() != N_STREAMS {
                return Err(Error::Mismatch {
                    what: "streams of a class model (the recogniser has two)",
                    expected: N_STREAMS,
                    actual: symbols.len(),
                });
            }
            for (&m, &k) in symbols.iter().zip(sizes.iter()) {
                if m != k {
                    return Err(Error::Mismatch {
                        what: "symbols of a model stream vs its codebook size",
                        expected: k,
                        actual: m,
                    });
                }
            }
        }
        let classifier = Classifier::new(models, log_priors)?;
        Ok(Self {
            codebooks,
            classifier,
        })
    }

    /// Number of classes C.
    pub fn n_classes(&self) -> usize {
        self.classifier.n_classes()
    }

    /// Dimension of the feature vectors (k/2 + 1 for the framing it was trained with).
    pub fn feature_dim(&self) -> usize {
        self.codebooks[0].dim()
    }

    /// The classifier over the class models.
    pub fn classifier(&self) -> &Classifier<'a, 'a> {
        &self.classifier
    }

    /// Encodes one frame's feature vectors (parallel, orthogonal) into a symbol pair.
    ///
    /// # Errors
    /// As [`Codebook::nearest`].
    pub fn encode(&self, parallel: &[f32], orthogonal: &[f32]) -> Result<[u16; N_STREAMS], Error> {
        let p = self.codebooks[0].nearest(parallel)?.index;
        let o = self.codebooks[1].nearest(orthogonal)?.index;
        // Codebook sizes are at most 65536, so indices fit u16.
        Ok([p as u16, o as u16])
    }
}

/// What one [`Recognizer::push`] reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output {
    /// The current decision (class index), `None` until the ring holds
    /// `min_frames` frames (or while every class finds the window impossible).
    pub decision: Option<usize>,
    /// Posterior of the decided class at the latest scoring (0 without a decision).
    pub posterior: f64,
    /// The class with the highest posterior at the latest scoring, or C
    /// (the number of classes: unknown) when the unknown rule rejected
    /// that window.
    pub leader: Option<usize>,
    /// True when this sample completed a frame (and the window was scored).
    pub frame_completed: bool,
    /// True when this push switched the decision.
    pub switched: bool,
}

/// The online recogniser's state: framers, symbol ring, scores and the
/// hysteresis. Fixed size (a few KiB), no allocation, no borrow.
#[derive(Clone, Debug)]
pub struct Recognizer {
    config: RecognizerConfig,
    framers: [Framer; N_STREAMS],
    ring: [u16; N_STREAMS * MAX_WINDOW],
    oldest: usize,
    len: usize,
    n_classes: usize,
    log_likelihoods: [f64; MAX_CLASSES],
    posteriors: [f64; MAX_CLASSES],
    /// Per-class log-prior offsets from the scene ([`Recognizer::set_context`]).
    context: [f64; MAX_CLASSES],
    work: [f64; 2 * MAX_STATES],
    reference: Option<Vec2>,
    /// The unknown rule's statistic at the latest scoring (NaN before).
    unknown_statistic: f64,
    progress: GoalProgress,
    stillness: Stillness,
    leader: Option<usize>,
    challenger: Option<usize>,
    challenger_frames: u32,
    hysteresis_frames: u32,
    decision: Option<usize>,
    samples: u64,
    frames: u64,
}

impl Recognizer {
    /// A recogniser with `config`, for use with `model`.
    ///
    /// # Errors
    /// The config's errors ([`RecognizerConfig::validate`]);
    /// [`Error::Mismatch`] if the model's feature dimension is not the
    /// framing's k/2 + 1; [`Error::OutOfRange`] for a still rule's class
    /// that is not one of the model's.
    pub fn new(config: RecognizerConfig, model: &RecognizerModel<'_>) -> Result<Self, Error> {
        config.validate()?;
        if config
            .still
            .is_some_and(|rule| rule.class >= model.n_classes())
        {
            return Err(Error::OutOfRange {
                what: "still.class (must be one of the model's classes)",
            });
        }
        if model.feature_dim() != config.framing.n_bins() {
            return Err(Error::Mismatch {
                what: "codebook dimension vs PSD bins of the framing",
                expected: config.framing.n_bins(),
                actual: model.feature_dim(),
            });
        }
        Ok(Self {
            config,
            framers: [Framer::new(config.framing), Framer::new(config.framing)],
            ring: [0; N_STREAMS * MAX_WINDOW],
            oldest: 0,
            len: 0,
            n_classes: model.n_classes(),
            log_likelihoods: [0.0; MAX_CLASSES],
            posteriors: [0.0; MAX_CLASSES],
            context: [0.0; MAX_CLASSES],
            work: [0.0; 2 * MAX_STATES],
            reference: None,
            unknown_statistic: f64::NAN,
            progress: GoalProgress::for_recognizer(&config),
            stillness: Stillness::for_recognizer(&config),
            leader: None,
            challenger: None,
            challenger_frames: 0,
            hysteresis_frames: config.hysteresis_frames(),
            decision: None,
            samples: 0,
            frames: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &RecognizerConfig {
        &self.config
    }

    /// Forgets everything heard so far (framers, ring, scores, decision,
    /// held reference direction, goal progress). Call it across a gap in
    /// the data.
    pub fn reset(&mut self) {
        for framer in &mut self.framers {
            framer.reset();
        }
        self.oldest = 0;
        self.len = 0;
        self.log_likelihoods = [0.0; MAX_CLASSES];
        self.posteriors = [0.0; MAX_CLASSES];
        self.context = [0.0; MAX_CLASSES];
        self.reference = None;
        self.unknown_statistic = f64::NAN;
        self.progress.reset();
        self.stillness.reset();
        self.leader = None;
        self.challenger = None;
        self.challenger_frames = 0;
        self.decision = None;
        self.samples = 0;
        self.frames = 0;
    }

    /// The current decision (class index).
    pub fn decision(&self) -> Option<usize> {
        self.decision
    }

    /// The class index of an `unknown` decision: C, one past the last
    /// class (decided only with [`RecognizerConfig::unknown`]).
    pub fn unknown_class(&self) -> usize {
        self.n_classes
    }

    /// True when the current decision is `unknown`.
    pub fn is_unknown(&self) -> bool {
        self.decision == Some(self.n_classes)
    }

    /// The unknown rule's statistic at the latest scoring (NaN without a
    /// rule or before the first scoring).
    pub fn unknown_statistic(&self) -> f64 {
        self.unknown_statistic
    }

    /// Per-class natural-log likelihoods of the latest scored window (C entries).
    pub fn log_likelihoods(&self) -> &[f64] {
        self.log_likelihoods.get(..self.n_classes).unwrap_or(&[])
    }

    /// Per-class posteriors of the latest scored window (C entries, sum 1 or all 0).
    pub fn posteriors(&self) -> &[f64] {
        self.posteriors.get(..self.n_classes).unwrap_or(&[])
    }

    /// Samples pushed since construction or the last reset.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Frames completed since construction or the last reset.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Frames held in the window ring (≤ W).
    pub fn frames_in_window(&self) -> usize {
        self.len
    }

    /// Sets per-class log-prior offsets that scene context adds to the
    /// model's priors at every scoring from now on (one per class, natural
    /// log; −∞ rules a class out; an empty slice clears them). The
    /// posteriors and the decision then read P(class | window, context) ∝
    /// P(window | class)·P(class)·e^offset. See
    /// [`crate::assist::ContextPrior`] for offsets from the assistance scene.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] unless there is one offset per class (or
    /// none); [`Error::NonFinite`] for NaN or +∞ (`context`). On error the
    /// offsets are unchanged.
    pub fn set_context(&mut self, log_offsets: &[f64]) -> Result<(), Error> {
        if log_offsets.is_empty() {
            self.context = [0.0; MAX_CLASSES];
            return Ok(());
        }
        if log_offsets.len() != self.n_classes {
            return Err(Error::LengthMismatch {
                what: "context",
                expected: self.n_classes,
                actual: log_offsets.len(),
            });
        }
        check_log_weights("context", log_offsets)?;
        for (dst, &x) in self.context.iter_mut().zip(log_offsets) {
            *dst = x;
        }
        Ok(())
    }

    /// The per-class log-prior offsets in use (C entries, 0 without context).
    pub fn context(&self) -> &[f64] {
        self.context.get(..self.n_classes).unwrap_or(&[])
    }

    /// Pushes one velocity sample `velocity` (m/s) with the current reference
    /// direction `reference` (any length; a zero-length or non-finite one
    /// means "no direction here", and the last valid direction is held).
    ///
    /// `model` must be the model the recogniser was built for (same class
    /// count and feature dimension); it is checked cheaply on every call.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite velocity (nothing is consumed:
    /// the state is as before the call); [`Error::Mismatch`] for a model of
    /// another shape.
    pub fn push(
        &mut self,
        model: &RecognizerModel<'_>,
        velocity: Vec2,
        reference: Vec2,
    ) -> Result<Output, Error> {
        if model.n_classes() != self.n_classes {
            return Err(Error::Mismatch {
                what: "classes of the model vs the recogniser's",
                expected: self.n_classes,
                actual: model.n_classes(),
            });
        }
        if model.feature_dim() != self.config.framing.n_bins() {
            return Err(Error::Mismatch {
                what: "codebook dimension vs PSD bins of the framing",
                expected: self.config.framing.n_bins(),
                actual: model.feature_dim(),
            });
        }
        if !velocity.is_finite() {
            return Err(Error::NonFinite {
                what: "velocity",
                index: 0,
            });
        }
        if let Some(d) = geometry::normalize(reference) {
            self.reference = Some(d);
        }
        let parts = decompose_planar(velocity, self.reference.unwrap_or(Vec2::ZERO));
        // Absurd speeds saturate (see MAX_COMPONENT); the framer would
        // reject an infinity and an overflowing spectrum.
        let along = clamp_f32(parts.parallel);
        let across = clamp_f32(parts.orthogonal);

        let bins = self.config.framing.n_bins();
        let mut spectra = [[0.0f32; MAX_BINS]; N_STREAMS];
        let [framer_p, framer_o] = &mut self.framers;
        let completed_p = copy_frame(framer_p.push(along)?, &mut spectra[0]);
        let completed_o = copy_frame(framer_o.push(across)?, &mut spectra[1]);
        self.samples += 1;
        if self.tracks_progress() {
            self.progress.push(parts.parallel, parts.orthogonal);
        }
        if self.config.still.is_some() {
            self.stillness.push(velocity.x, velocity.y);
        }
        let mut output = Output {
            decision: self.decision,
            posterior: self.decided_posterior(),
            leader: self.leader,
            frame_completed: false,
            switched: false,
        };
        // Both framers share one configuration, so they complete together.
        if !(completed_p && completed_o) {
            return Ok(output);
        }
        let [spectrum_p, spectrum_o] = &mut spectra;
        let (feat_p, feat_o) = (&mut spectrum_p[..bins], &mut spectrum_o[..bins]);
        self.config.features.apply(feat_p);
        self.config.features.apply(feat_o);
        let symbols = model.encode(feat_p, feat_o)?;
        self.push_symbols(symbols);
        self.frames += 1;
        output.frame_completed = true;
        if self.len >= self.config.min_frames {
            output.switched = self.score(model)?;
        }
        output.decision = self.decision;
        output.posterior = self.decided_posterior();
        output.leader = self.leader;
        Ok(output)
    }

    /// Pushes many samples (`velocities[i]` with `references[i]`) and writes
    /// the decision after each into `decisions`; returns how many samples
    /// completed a frame. Gives exactly the decisions of pushing one by one.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] unless the three slices have equal lengths;
    /// a push error stops at that sample (earlier samples are consumed and
    /// their decisions written).
    pub fn push_slice(
        &mut self,
        model: &RecognizerModel<'_>,
        velocities: &[Vec2],
        references: &[Vec2],
        decisions: &mut [Option<usize>],
    ) -> Result<usize, Error> {
        if references.len() != velocities.len() {
            return Err(Error::LengthMismatch {
                what: "references",
                expected: velocities.len(),
                actual: references.len(),
            });
        }
        if decisions.len() != velocities.len() {
            return Err(Error::LengthMismatch {
                what: "decisions",
                expected: velocities.len(),
                actual: decisions.len(),
            });
        }
        let mut frames = 0;
        for ((&v, &d), out) in velocities.iter().zip(references).zip(decisions.iter_mut()) {
            let result = self.push(model, v, d)?;
            frames += usize::from(result.frame_completed);
            *out = result.decision;
        }
        Ok(frames)
    }

    /// True when the unknown rule reads the goal progress (only then is it
    /// tracked).
    fn tracks_progress(&self) -> bool {
        matches!(
            self.config.unknown,
            Some(UnknownRule {
                statistic: UnknownStatistic::GoalProgress,
                ..
            })
        )
    }

    fn decided_posterior(&self) -> f64 {
        self.decision
            .and_then(|c| self.posteriors().get(c).copied())
            .unwrap_or(0.0)
    }

    fn push_symbols(&mut self, symbols: [u16; N_STREAMS]) {
        let capacity = self.config.window;
        let slot = if self.len < capacity {
            let slot = (self.oldest + self.len) % capacity;
            self.len += 1;
            slot
        } else {
            let slot = self.oldest;
            self.oldest = (self.oldest + 1) % capacity;
            slot
        };
        if let Some(dst) = self.ring.get_mut(slot * N_STREAMS..(slot + 1) * N_STREAMS) {
            dst.copy_from_slice(&symbols);
        }
    }

    /// Scores the ring and applies the hysteresis; true when the decision switched.
    fn score(&mut self, model: &RecognizerModel<'_>) -> Result<bool, Error> {
        let capacity = self.config.window;
        let ring = self.ring.get(..capacity * N_STREAMS).unwrap_or(&[]);
        let window = Window::ring(ring, N_STREAMS, self.oldest, self.len)?;
        let c = self.n_classes;
        let work_len = model.classifier().workspace_len();
        let (Some(lls), Some(posts), Some(work)) = (
            self.log_likelihoods.get_mut(..c),
            self.posteriors.get_mut(..c),
            self.work.get_mut(..work_len),
        ) else {
            return Err(Error::BufferTooSmall {
                what: "recogniser scratch",
                required: work_len,
                actual: 2 * MAX_STATES,
            });
        };
        let classifier = model.classifier();
        classifier.score(&window, work, lls)?;
        // The model's priors plus the scene's offsets (zero without context,
        // which leaves the priors bit-for-bit as they are).
        let mut priors = [0.0; MAX_CLASSES];
        for ((p, &m), &o) in priors
            .iter_mut()
            .zip(classifier.log_priors())
            .zip(&self.context)
        {
            *p = m + o;
        }
        let mut leader =
            posteriors_from_log_likelihoods(lls, priors.get(..c).unwrap_or(&[]), posts)?;
        if let (Some(rule), Some(_)) = (self.config.unknown, leader) {
            let progress = self.progress.value();
            let statistic =
                UnknownRule::statistic_of(rule.statistic, lls, posts, self.len, progress);
            self.unknown_statistic = statistic;
            // NaN compares false: an undefined statistic is not unknown.
            if statistic < rule.threshold {
                leader = Some(c);
            }
        }
        // Holding still is stopping (task motion), whatever the scores and
        // the unknown rule say.
        if let Some(rule) = self.config.still {
            if self.stillness.is_still_for(rule.duration_s) {
                leader = Some(rule.class);
            }
        }
        self.leader = leader;
        let Some(leader) = leader else {
            return Ok(false);
        };
        if self.decision.is_none() {
            self.decision = Some(leader);
            self.challenger = None;
            self.challenger_frames = 0;
            return Ok(true);
        }
        if self.decision == Some(leader) {
            self.challenger = None;
            self.challenger_frames = 0;
            return Ok(false);
        }
        if self.challenger == Some(leader) {
            self.challenger_frames = self.challenger_frames.saturating_add(1);
        } else {
            self.challenger = Some(leader);
            self.challenger_frames = 0;
        }
        if self.challenger_frames >= self.hysteresis_frames {
            self.decision = Some(leader);
            self.challenger = None;
            self.challenger_frames = 0;
            return Ok(true);
        }
        Ok(false)
    }
}

/// Largest velocity component the framers see, m/s. Far above any real
/// hand (≈ 1 m/s) and low enough that no PSD bin of the supported frame
/// lengths overflows f32: |z|² ≤ (k·1e15)² ≈ 7·10³⁴ for k = 256.
const MAX_COMPONENT: f64 = 1e15;

fn clamp_f32(x: f64) -> f32 {
    x.clamp(-MAX_COMPONENT, MAX_COMPONENT) as f32
}

fn copy_frame(frame: Option<&[f32]>, dst: &mut [f32; MAX_BINS]) -> bool {
    match frame {
        Some(bins) => {
            for (d, s) in dst.iter_mut().zip(bins) {
                *d = *s;
            }
            true
        }
        None => false,
    }
}

impl GoalProgress {
    /// The tracker a recogniser of `config` keeps: blocks of one frame hop
    /// at its sample rate.
    pub fn for_recognizer(config: &RecognizerConfig) -> Self {
        Self::new(config.framing.hop(), config.sample_rate_hz)
    }
}

impl Stillness {
    /// The tracker a recogniser of `config` keeps: blocks of one frame hop
    /// at its sample rate, still below its rule's speed (never still
    /// without a rule).
    pub fn for_recognizer(config: &RecognizerConfig) -> Self {
        let speed = config.still.map_or(0.0, |rule| rule.speed_mps);
        Self::new(config.framing.hop(), config.sample_rate_hz, speed)
    }
}
