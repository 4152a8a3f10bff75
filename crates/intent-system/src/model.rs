//! The trained intent model (two codebooks, one HMM per class, the
//! recogniser settings), its versioned JSON file, and training from labelled
//! windows of velocity components.
//!
//! # Training (paper §3)
//! 1. Each window's two velocity components (v_p, v_o, m/s) are framed into
//!    PSD vectors (k = 16, hop 8, Hamming by default) and turned into
//!    features ([`Features`]).
//! 2. One LBG codebook per stream is trained on every frame of every window.
//! 3. Each window becomes a sequence of W symbol pairs.
//! 4. One multi-stream HMM per class is trained by Baum–Welch on that class's
//!    sequences, from a seeded random start that respects the topology.
//!
//! # File format
//! JSON, `format = "intent-model"`, `version = 2`; every field is
//! documented with its unit in `docs/model.md`. A model file holds the
//! whole deployed system: the recogniser (framing, features, W, hysteresis,
//! priors, codebooks, HMMs), its scene context and the assistance
//! ([`IntentModel::context`], [`IntentModel::assistance`]). Version-1 files
//! (no `context`, no `assistance`) still load: their context is none
//! (velocity alone decides) and their assistance is
//! [`ArbiterConfig::default`], what every front end used for them.
//!
//! Reading checks the format tag and version first (a clear error for
//! another version), then every field (errors name the JSON path), then the
//! values ([`IntentModel::validate`], errors name the field).

use std::path::Path;

use intent_core::assist::{ArbiterConfig, ContextPrior, FieldParams};
use intent_core::hmm::{
    baum_welch, baum_welch_workspace_len, init_random, BaumWelchReport, BaumWelchSettings,
    Classifier, HmmMut, HmmView, Sequences, Shape, Topology, Window, STOCHASTIC_TOLERANCE,
};
use intent_core::psd::{FrameConfig, PsdEstimator};
use intent_core::recognizer::{Features, Recognizer, RecognizerConfig, RecognizerModel};
use intent_core::vq::{lbg, Codebook, LbgParams, LbgWorkspace, PreparedCodebook};
use serde::{Deserialize, Serialize};

use crate::context::LearnedTable;
use crate::goal::GoalSettings;

/// Tag in every model file.
pub const MODEL_FORMAT: &str = "intent-model";
/// Version of the model file this build writes (it also reads version 1).
pub const MODEL_VERSION: u32 = 2;
/// The oldest version this build reads.
pub const OLDEST_MODEL_VERSION: u32 = 1;

/// Why a model could not be trained, read or used.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file is not a model file or is of another version.
    #[error("{0}")]
    Format(String),
    /// A field is missing or malformed (the message names its JSON path,
    /// after the file's when read from one).
    #[error("{0}")]
    Field(String),
    /// The parameters are inconsistent or out of range (sizes,
    /// probabilities, settings; the message names the field, after the
    /// file's when read from one).
    #[error("{0}")]
    Invalid(String),
    /// Training could not run on the data given.
    #[error("training: {0}")]
    Training(String),
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        source: std::io::Error,
    },
}

fn core_err(context: &str) -> impl Fn(intent_core::Error) -> ModelError + '_ {
    move |e| ModelError::Invalid(format!("{context}: {e}"))
}

/// One stream's codebook.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CodebookData {
    /// Dimension of a codeword (PSD bins).
    pub dim: usize,
    /// Codewords, row-major (size × dim), in feature units.
    pub codewords: Vec<f32>,
}

impl CodebookData {
    /// Number of codewords.
    pub fn size(&self) -> usize {
        self.codewords.len().checked_div(self.dim).unwrap_or(0)
    }
}

/// One class model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HmmData {
    /// N, hidden states.
    pub n_states: usize,
    /// Symbols per stream (the codebook sizes).
    pub n_symbols: Vec<usize>,
    /// Which transitions are allowed.
    pub topology: Topology,
    /// Initial state distribution π (N).
    pub start: Vec<f64>,
    /// Transitions A (N × N, row-major).
    pub transition: Vec<f64>,
    /// Emissions B, one N × M_s row-major matrix per stream, concatenated.
    pub emission: Vec<f64>,
}

/// Settings of [`train`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    /// Recogniser settings stored in the model (framing, features, W, hysteresis).
    pub recognizer: RecognizerConfig,
    /// Codewords per codebook (paper: 32 and 256).
    pub codebook_size: usize,
    /// LBG settings other than the size (which comes from `codebook_size`).
    pub lbg: LbgParams,
    /// N, states per class model (paper: 5).
    pub n_states: usize,
    /// Topology of the class models (paper: left-right, jump 1).
    pub topology: Topology,
    /// Baum–Welch settings.
    pub baum_welch: BaumWelchSettings,
    /// Seed of the codebook refills and of every class model's initialisation
    /// (class c uses seed + 1 + c).
    pub seed: u64,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            recognizer: RecognizerConfig::default(),
            codebook_size: 32,
            lbg: LbgParams::default(),
            n_states: 5,
            topology: Topology::LeftRight { max_jump: 1 },
            baum_welch: BaumWelchSettings {
                max_iterations: 50,
                tol: 1e-4,
                emission_pseudo_count: 1e-2,
                fixed_start: Some(0),
            },
            seed: 0,
        }
    }
}

/// What training saw and did (stored in the model, informational).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// The settings used.
    pub settings: TrainSettings,
    /// Training windows per class.
    pub windows_per_class: Vec<usize>,
    /// Final mean distortion of each codebook (feature units²).
    pub codebook_distortion: Vec<f64>,
    /// Baum–Welch iterations per class.
    pub iterations: Vec<usize>,
    /// Whether each class's Baum–Welch converged.
    pub converged: Vec<bool>,
}

/// One adaptation of the model's emissions to a person (stored in the
/// model, informational; [`crate::adapt`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptationInfo {
    /// τ, the population model's weight in frames of evidence (finite, > 0).
    pub prior_weight: f64,
    /// MAP-EM iterations (E-step + MAP M-step).
    pub iterations: usize,
    /// Windows with a label: each counted for its class's model only.
    pub labelled_windows: usize,
    /// Windows without a label: each counted for every class, weighted by
    /// its class posterior under the model (soft EM).
    pub unlabelled_windows: usize,
    /// Windows per class (labelled ones plus the class posteriors of the
    /// unlabelled ones, in the last iteration's E-step), one per class.
    pub windows_per_class: Vec<f64>,
    /// Expected frames of evidence per class (Σ over its states of N_j),
    /// one per class, in the last iteration's E-step.
    pub frames_per_class: Vec<f64>,
}

/// What the recogniser's decision reads besides the velocity: per-class
/// log-prior offsets from where the hand is ([`crate::system`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContextSettings {
    /// The core's field gate (aligning only within the pending goal's
    /// field, avoiding only within an obstacle's field), or `None`.
    pub gate: Option<ContextPrior>,
    /// Class shares by distance to the pending goal and the nearest
    /// obstacle, learned from the training trials, or `None`.
    pub learned: Option<LearnedTable>,
}

impl ContextSettings {
    /// No context: velocity alone decides (the paper's HMMs).
    pub const NONE: Self = Self {
        gate: None,
        learned: None,
    };

    /// Whether any context term is set.
    pub fn is_some(&self) -> bool {
        self.gate.is_some() || self.learned.is_some()
    }
}

/// A trained model: the whole deployed system (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntentModel {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// [`MODEL_VERSION`] (a version-1 file is upgraded when read).
    pub version: u32,
    /// Recogniser settings the model was trained for.
    pub recognizer: RecognizerConfig,
    /// Class names, in model order.
    pub classes: Vec<String>,
    /// Class priors (sum 1).
    pub priors: Vec<f64>,
    /// Codebooks: parallel stream, then orthogonal.
    pub codebooks: Vec<CodebookData>,
    /// One HMM per class.
    pub hmms: Vec<HmmData>,
    /// Scene context of the decision.
    pub context: ContextSettings,
    /// The arbiter's settings (fixture, fields, blending, damping, limits), SI.
    pub assistance: ArbiterConfig,
    /// Goal inference and assistance toward the inferred goal in scenes of
    /// candidate goals ([`crate::goal`]); files without the key load the
    /// defaults.
    #[serde(default)]
    pub goals: GoalSettings,
    /// Training record, if the model was trained by this crate.
    pub training: Option<TrainingInfo>,
    /// Adaptations of the emissions to a person, oldest first
    /// ([`crate::adapt`]); empty for a model as trained, and then absent
    /// from the file (files without the key load with none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub adaptations: Vec<AdaptationInfo>,
}

/// A version-1 file: a version-2 model without context and assistance.
#[derive(Deserialize)]
struct ModelV1 {
    recognizer: RecognizerConfig,
    classes: Vec<String>,
    priors: Vec<f64>,
    codebooks: Vec<CodebookData>,
    hmms: Vec<HmmData>,
    training: Option<TrainingInfo>,
}

impl From<ModelV1> for IntentModel {
    fn from(m: ModelV1) -> Self {
        Self {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            recognizer: m.recognizer,
            classes: m.classes,
            priors: m.priors,
            codebooks: m.codebooks,
            hmms: m.hmms,
            context: ContextSettings::NONE,
            assistance: ArbiterConfig::default(),
            goals: GoalSettings::default(),
            training: m.training,
            adaptations: Vec::new(),
        }
    }
}

/// One labelled training window: the two velocity components (m/s) over the
/// same samples and its class index.
#[derive(Clone, Copy, Debug)]
pub struct TrainingWindow<'a> {
    /// v_p per sample, m/s.
    pub parallel: &'a [f64],
    /// v_o per sample, m/s.
    pub orthogonal: &'a [f64],
    /// Class index.
    pub label: usize,
}

/// Feature frames (n_frames × bins, row-major) of one component signal.
pub fn feature_frames(
    config: &RecognizerConfig,
    signal: &[f64],
) -> Result<Vec<f32>, intent_core::Error> {
    let estimator = PsdEstimator::new(config.framing);
    feature_frames_with(&estimator, config.features, signal)
}

fn feature_frames_with(
    estimator: &PsdEstimator,
    features: Features,
    signal: &[f64],
) -> Result<Vec<f32>, intent_core::Error> {
    let framing: &FrameConfig = estimator.config();
    let samples: Vec<f32> = signal
        .iter()
        .map(|&x| x.clamp(f64::from(f32::MIN), f64::from(f32::MAX)) as f32)
        .collect();
    let mut out = vec![0.0f32; framing.output_len(samples.len())];
    estimator.batch(&samples, &mut out)?;
    features.apply(&mut out);
    Ok(out)
}

/// Trains a model with `class_names.len()` classes from labelled windows.
///
/// # Errors
/// [`ModelError::Training`] when a class has no window, a window is shorter
/// than one frame, there are fewer frames than codewords, or a core routine
/// rejects the data (the message says which).
pub fn train(
    windows: &[TrainingWindow<'_>],
    class_names: &[&str],
    settings: &TrainSettings,
) -> Result<IntentModel, ModelError> {
    let config = settings.recognizer;
    config
        .validate()
        .map_err(|e| ModelError::Training(format!("recogniser settings: {e}")))?;
    let n_classes = class_names.len();
    if n_classes == 0 {
        return Err(ModelError::Training("no classes".into()));
    }
    let framed = WindowFrames::of(windows, n_classes, &config)?;
    if let Some(c) = framed.per_class.iter().position(|&n| n == 0) {
        return Err(ModelError::Training(format!(
            "class {c} ({}) has no training window",
            class_names[c]
        )));
    }
    let bins = config.framing.n_bins();
    let params = LbgParams {
        size: settings.codebook_size,
        seed: settings.seed,
        ..settings.lbg
    };
    let mut codebooks = Vec::with_capacity(2);
    let mut distortion = Vec::with_capacity(2);
    for (s, vectors) in framed.frames.iter().enumerate() {
        let (codebook, d) = train_codebook(vectors, bins, &params)
            .map_err(|e| ModelError::Training(format!("codebook of stream {s}: {e}")))?;
        codebooks.push(codebook);
        distortion.push(d);
    }
    let (class_symbols, class_lengths) = framed.class_sequences(windows, &codebooks, n_classes)?;
    let n_symbols = vec![settings.codebook_size, settings.codebook_size];
    let shape = Shape::new(settings.n_states, &n_symbols).map_err(core_err("model shape"))?;
    let mut hmms = Vec::with_capacity(n_classes);
    let mut iterations = Vec::with_capacity(n_classes);
    let mut converged = Vec::with_capacity(n_classes);
    for c in 0..n_classes {
        let data = Sequences::new(&class_symbols[c], &class_lengths[c], 2)
            .map_err(core_err("training sequences"))?;
        let (hmm, report) = train_class_hmm(&shape, settings, c, &data)
            .map_err(|e| ModelError::Training(format!("class {}: {e}", class_names[c])))?;
        iterations.push(report.iterations);
        converged.push(report.converged);
        hmms.push(hmm);
    }
    let model = IntentModel {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        recognizer: config,
        classes: class_names.iter().map(|s| s.to_string()).collect(),
        priors: vec![1.0 / n_classes as f64; n_classes],
        codebooks,
        hmms,
        context: ContextSettings::NONE,
        assistance: ArbiterConfig::default(),
        goals: GoalSettings::default(),
        training: Some(TrainingInfo {
            settings: *settings,
            windows_per_class: framed.per_class,
            codebook_distortion: distortion,
            iterations,
            converged,
        }),
        adaptations: Vec::new(),
    };
    model.validate()?;
    Ok(model)
}

/// The feature frames of every training window, per stream (parallel,
/// orthogonal; n_frames × bins, row-major, window after window).
struct WindowFrames {
    frames: [Vec<f32>; 2],
    /// Frames of each window.
    frame_counts: Vec<usize>,
    /// Windows of each class.
    per_class: Vec<usize>,
    bins: usize,
}

impl WindowFrames {
    /// Frames `windows` of `n_classes` classes with the recogniser's
    /// framing and features.
    fn of(
        windows: &[TrainingWindow<'_>],
        n_classes: usize,
        config: &RecognizerConfig,
    ) -> Result<Self, ModelError> {
        let bins = config.framing.n_bins();
        let estimator = PsdEstimator::new(config.framing);
        let mut out = Self {
            frames: [Vec::new(), Vec::new()],
            frame_counts: Vec::with_capacity(windows.len()),
            per_class: vec![0; n_classes],
            bins,
        };
        for (i, w) in windows.iter().enumerate() {
            if w.label >= n_classes {
                return Err(ModelError::Training(format!(
                    "window {i} has label {} but there are {n_classes} classes",
                    w.label
                )));
            }
            if w.parallel.len() != w.orthogonal.len() {
                return Err(ModelError::Training(format!(
                    "window {i}: parallel has {} samples, orthogonal {}",
                    w.parallel.len(),
                    w.orthogonal.len()
                )));
            }
            let frames_of = |signal| {
                feature_frames_with(&estimator, config.features, signal)
                    .map_err(|e| ModelError::Training(format!("window {i}: {e}")))
            };
            let (p, o) = (frames_of(w.parallel)?, frames_of(w.orthogonal)?);
            let n = p.len() / bins;
            if n == 0 {
                return Err(ModelError::Training(format!(
                    "window {i} has {} samples, shorter than one frame of {}",
                    w.parallel.len(),
                    config.framing.frame_len()
                )));
            }
            out.frames[0].extend_from_slice(&p);
            out.frames[1].extend_from_slice(&o);
            out.frame_counts.push(n);
            out.per_class[w.label] += 1;
        }
        Ok(out)
    }

    /// Each class's symbol sequences under `codebooks` (one per stream),
    /// interleaved per frame (parallel, orthogonal), and their lengths in
    /// frames.
    #[allow(clippy::type_complexity)]
    fn class_sequences(
        &self,
        windows: &[TrainingWindow<'_>],
        codebooks: &[CodebookData],
        n_classes: usize,
    ) -> Result<(Vec<Vec<u16>>, Vec<Vec<usize>>), ModelError> {
        let bins = self.bins;
        let mut symbols = [
            vec![0u16; self.frames[0].len() / bins],
            vec![0u16; self.frames[1].len() / bins],
        ];
        for (s, (book, out)) in codebooks.iter().zip(symbols.iter_mut()).enumerate() {
            Codebook::new(&book.codewords, bins)
                .map_err(core_err(if s == 0 { "codebook 0" } else { "codebook 1" }))?
                .encode(&self.frames[s], out)
                .map_err(core_err("encoding"))?;
        }
        let mut class_symbols: Vec<Vec<u16>> = vec![Vec::new(); n_classes];
        let mut class_lengths: Vec<Vec<usize>> = vec![Vec::new(); n_classes];
        let mut offset = 0;
        for (w, &n) in windows.iter().zip(&self.frame_counts) {
            let (p, o) = (
                &symbols[0][offset..offset + n],
                &symbols[1][offset..offset + n],
            );
            class_symbols[w.label].extend(p.iter().zip(o).flat_map(|(&p, &o)| [p, o]));
            class_lengths[w.label].push(n);
            offset += n;
        }
        Ok((class_symbols, class_lengths))
    }
}

/// An LBG codebook of `params.size` codewords over `vectors` (rows of
/// `bins`), and its final distortion.
fn train_codebook(
    vectors: &[f32],
    bins: usize,
    params: &LbgParams,
) -> Result<(CodebookData, f64), intent_core::Error> {
    let n_vectors = vectors.len() / bins;
    let len = LbgWorkspace::required_len(n_vectors, bins, params.size);
    let (mut f64s, mut f32s, mut u16s) = (
        vec![0.0; len.f64s],
        vec![0.0f32; len.f32s],
        vec![0u16; len.u16s],
    );
    let mut codebook = vec![0.0f32; params.size * bins];
    let mut history = vec![lbg::LbgStep::default(); lbg::required_history_len(params)];
    let workspace = LbgWorkspace {
        f64s: &mut f64s,
        f32s: &mut f32s,
        u16s: &mut u16s,
    };
    let report = lbg::train(
        vectors,
        bins,
        params,
        &mut codebook,
        workspace,
        &mut history,
    )?;
    let data = CodebookData {
        dim: bins,
        codewords: codebook,
    };
    Ok((data, report.distortion))
}

/// Class `c`'s HMM of `shape`, initialised from the settings' seed and
/// trained by Baum–Welch on `data`.
fn train_class_hmm(
    shape: &Shape<'_>,
    settings: &TrainSettings,
    c: usize,
    data: &Sequences<'_>,
) -> Result<(HmmData, BaumWelchReport), intent_core::Error> {
    let mut start = vec![0.0; shape.start_len()];
    let mut transition = vec![0.0; shape.transition_len()];
    let mut emission = vec![0.0; shape.emission_len()];
    let seed = settings.seed.wrapping_add(1 + c as u64);
    init_random(
        shape,
        settings.topology,
        seed,
        &mut start,
        &mut transition,
        &mut emission,
    )?;
    let mut work = vec![0.0; baum_welch_workspace_len(shape, data.max_len())];
    let mut history = vec![0.0; settings.baum_welch.max_iterations + 1];
    let report = {
        let mut model = HmmMut::new(*shape, &mut start, &mut transition, &mut emission)?;
        baum_welch(
            &mut model,
            data,
            &settings.baum_welch,
            &mut work,
            &mut history,
        )?
    };
    let hmm = HmmData {
        n_states: settings.n_states,
        n_symbols: vec![settings.codebook_size, settings.codebook_size],
        topology: settings.topology,
        start,
        transition,
        emission,
    };
    Ok((hmm, report))
}

/// Trains a model of `class_names.len()` classes of which only those with
/// `occurs[c]` can happen (a class the scene rules out, such as avoiding
/// where no obstacle blocks the path). The occurring classes are trained as
/// [`train`] does (over their own labels, renumbered in order); each other
/// class gets a placeholder model (the first occurring class's start and
/// transitions, uniform emissions, no training window) and prior 0, so it
/// is never decided.
/// With every class occurring this is [`train`] itself, bit for bit.
///
/// # Errors
/// As [`train`]; [`ModelError::Training`] when no class occurs, a window's
/// label is out of range, or a window is of a class that cannot occur.
pub fn train_occurring(
    windows: &[TrainingWindow<'_>],
    class_names: &[&str],
    occurs: &[bool],
    settings: &TrainSettings,
) -> Result<IntentModel, ModelError> {
    if occurs.len() != class_names.len() {
        return Err(ModelError::Training(format!(
            "{} occurrence flags for {} classes",
            occurs.len(),
            class_names.len()
        )));
    }
    if occurs.iter().all(|&o| o) {
        return train(windows, class_names, settings);
    }
    let present: Vec<usize> = (0..occurs.len()).filter(|&c| occurs[c]).collect();
    if present.is_empty() {
        return Err(ModelError::Training("no class can occur".into()));
    }
    let mut renumbered = Vec::with_capacity(windows.len());
    for (i, w) in windows.iter().enumerate() {
        let Some(label) = present.iter().position(|&c| c == w.label) else {
            return Err(ModelError::Training(format!(
                "window {i} is of class {} which cannot occur",
                w.label
            )));
        };
        renumbered.push(TrainingWindow { label, ..*w });
    }
    let names: Vec<&str> = present.iter().map(|&c| class_names[c]).collect();
    let trained = train(&renumbered, &names, settings)?;
    Ok(with_placeholders(trained, class_names, &present))
}

/// `trained` (over the classes `present`, in order) widened to every class
/// of `class_names`: placeholder models with prior 0 in the other slots.
fn with_placeholders(trained: IntentModel, class_names: &[&str], present: &[usize]) -> IntentModel {
    let n = class_names.len();
    let template = &trained.hmms[0];
    let states = template.n_states;
    let placeholder = HmmData {
        emission: template
            .n_symbols
            .iter()
            .flat_map(|&m| std::iter::repeat_n(1.0 / m as f64, states * m))
            .collect(),
        ..template.clone()
    };
    let mut hmms = vec![placeholder; n];
    let mut priors = vec![0.0; n];
    for (k, &c) in present.iter().enumerate() {
        hmms[c] = trained.hmms[k].clone();
        priors[c] = 1.0 / present.len() as f64;
    }
    let training = trained.training.map(|t| {
        let mut info = TrainingInfo {
            windows_per_class: vec![0; n],
            iterations: vec![0; n],
            converged: vec![true; n],
            ..t.clone()
        };
        for (k, &c) in present.iter().enumerate() {
            info.windows_per_class[c] = t.windows_per_class[k];
            info.iterations[c] = t.iterations[k];
            info.converged[c] = t.converged[k];
        }
        info
    });
    IntentModel {
        classes: class_names.iter().map(|s| s.to_string()).collect(),
        priors,
        hmms,
        training,
        ..trained
    }
}

/// Per-window classification result.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowScore {
    /// Most probable class, `None` if the window is impossible under every class.
    pub class: Option<usize>,
    /// Natural-log likelihood per class.
    pub log_likelihoods: Vec<f64>,
    /// Posterior per class.
    pub posteriors: Vec<f64>,
    /// Frames in the window.
    pub frames: usize,
}

/// What the core views of a model borrow besides the model itself: one
/// view per class model, the log-priors and the prepared codebooks
/// ([`IntentModel::views_in`] fills them).
#[derive(Debug, Default)]
pub struct ViewBuffers<'a> {
    hmms: Vec<HmmView<'a>>,
    log_priors: Vec<f64>,
    prepared: [Vec<f32>; 2],
}

impl IntentModel {
    /// Number of classes.
    pub fn n_classes(&self) -> usize {
        self.hmms.len()
    }

    /// Checks sizes and probabilities through the core's validating views.
    ///
    /// # Errors
    /// [`ModelError::Format`] for a wrong tag or version; [`ModelError::Invalid`]
    /// naming the part that is wrong.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format != MODEL_FORMAT {
            return Err(ModelError::Format(format!(
                "not an intent model (format is {:?}, expected {MODEL_FORMAT:?})",
                self.format
            )));
        }
        if self.version != MODEL_VERSION {
            return Err(ModelError::Format(format!(
                "model file version {} is not supported (this build reads versions {OLDEST_MODEL_VERSION} to {MODEL_VERSION})",
                self.version
            )));
        }
        if self.classes.len() != self.hmms.len() {
            return Err(ModelError::Invalid(format!(
                "classes: {} names for {} class models (hmms)",
                self.classes.len(),
                self.hmms.len()
            )));
        }
        if self.priors.len() != self.hmms.len() {
            return Err(ModelError::Invalid(format!(
                "priors: {} for {} class models (hmms)",
                self.priors.len(),
                self.hmms.len()
            )));
        }
        check_distribution("priors", &self.priors)?;
        self.goals
            .validate()
            .map_err(|e| ModelError::Invalid(format!("goals: {e}")))?;
        for (c, h) in self.hmms.iter().enumerate() {
            check_hmm_rows(c, h)?;
        }
        self.recognizer
            .validate()
            .map_err(|e| ModelError::Invalid(format!("recognizer: {e}")))?;
        check_assistance(&self.assistance)?;
        check_context(&self.context)?;
        for (i, a) in self.adaptations.iter().enumerate() {
            check_adaptation(i, a, self.hmms.len())?;
        }
        self.with_views(|_| ())
    }

    /// Builds the core views (codebooks, class HMMs, recogniser model) and
    /// hands them to `f`.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the part the core rejects.
    pub fn with_views<R>(
        &self,
        f: impl FnOnce(&RecognizerModel<'_>) -> R,
    ) -> Result<R, ModelError> {
        let mut buffers = ViewBuffers::default();
        let model = self.views_in(&mut buffers)?;
        Ok(f(&model))
    }

    /// The core views of [`IntentModel::with_views`], borrowing this model
    /// and `buffers` (which it fills: the class-model views, the log-priors
    /// and the prepared codebooks) for as long as the views live. For a
    /// caller that keeps the views beyond one closure, e.g. a handle that
    /// owns both the model and the buffers and must not rebuild the views
    /// (which allocates and sorts) on every sample.
    ///
    /// # Errors
    /// As [`IntentModel::with_views`].
    pub fn views_in<'a>(
        &'a self,
        buffers: &'a mut ViewBuffers<'a>,
    ) -> Result<RecognizerModel<'a>, ModelError> {
        if self.codebooks.len() != 2 {
            return Err(ModelError::Invalid(format!(
                "{} codebooks (the recogniser needs 2: parallel, orthogonal)",
                self.codebooks.len()
            )));
        }
        let book_p = Codebook::new(&self.codebooks[0].codewords, self.codebooks[0].dim)
            .map_err(core_err("codebooks[0]"))?;
        let book_o = Codebook::new(&self.codebooks[1].codewords, self.codebooks[1].dim)
            .map_err(core_err("codebooks[1]"))?;
        let ViewBuffers {
            hmms: views,
            log_priors,
            prepared: [buf_p, buf_o],
        } = buffers;
        views.clear();
        for (c, h) in self.hmms.iter().enumerate() {
            let shape = Shape::new(h.n_states, &h.n_symbols)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: {e}")))?;
            let view = HmmView::new(shape, &h.start, &h.transition, &h.emission)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: {e}")))?;
            h.topology
                .check(&view)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: {e}")))?;
            views.push(view);
        }
        log_priors.clear();
        log_priors.extend(self.priors.iter().map(|p| p.ln()));
        // The prepared (norm-sorted) layout gives the same symbols faster.
        buf_p.clear();
        buf_p.resize(
            PreparedCodebook::required_len(book_p.size(), book_p.dim()),
            0.0,
        );
        buf_o.clear();
        buf_o.resize(
            PreparedCodebook::required_len(book_o.size(), book_o.dim()),
            0.0,
        );
        let prep_p = PreparedCodebook::prepare(&book_p, buf_p).map_err(core_err("codebooks[0]"))?;
        let prep_o = PreparedCodebook::prepare(&book_o, buf_o).map_err(core_err("codebooks[1]"))?;
        let model = RecognizerModel::new_prepared(prep_p, prep_o, views, log_priors)
            .map_err(core_err("recogniser model"))?;
        Recognizer::new(self.recognizer, &model).map_err(core_err("recogniser settings"))?;
        Ok(model)
    }

    /// A fresh recogniser for this model.
    ///
    /// # Errors
    /// As [`IntentModel::with_views`].
    pub fn recognizer(&self) -> Result<Recognizer, ModelError> {
        self.with_views(|m| Recognizer::new(self.recognizer, m))?
            .map_err(core_err("recogniser"))
    }

    /// Classifies whole windows of velocity components (each a pair of
    /// equally long signals, m/s), as the offline evaluation does.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] for a window shorter than one frame or data the
    /// core rejects (non-finite values).
    pub fn classify_windows(
        &self,
        windows: &[(&[f64], &[f64])],
    ) -> Result<Vec<WindowScore>, ModelError> {
        let config = self.recognizer;
        let estimator = PsdEstimator::new(config.framing);
        self.with_views(|model| {
            let classifier: &Classifier<'_, '_> = model.classifier();
            let c = classifier.n_classes();
            let mut work = vec![0.0; classifier.workspace_len()];
            let mut out = Vec::with_capacity(windows.len());
            for (i, (p, o)) in windows.iter().enumerate() {
                let symbols = encode_window(model, &estimator, config.features, (p, o), i)?;
                let n = symbols.len() / 2;
                let window = Window::new(&symbols, 2).map_err(core_err("window"))?;
                let mut lls = vec![0.0; c];
                let mut posts = vec![0.0; c];
                let class = classifier
                    .classify(&window, &mut work, &mut lls, &mut posts)
                    .map_err(core_err("scoring"))?;
                out.push(WindowScore {
                    class,
                    log_likelihoods: lls,
                    posteriors: posts,
                    frames: n,
                });
            }
            Ok(out)
        })?
    }

    /// The symbol pairs (parallel, orthogonal; W × 2 row-major) the
    /// recogniser reads from whole windows of velocity components (each a
    /// pair of equally long signals, m/s), as [`IntentModel::classify_windows`]
    /// encodes them.
    ///
    /// # Errors
    /// As [`IntentModel::classify_windows`].
    pub fn encode_windows(
        &self,
        windows: &[(&[f64], &[f64])],
    ) -> Result<Vec<Vec<u16>>, ModelError> {
        let config = self.recognizer;
        let estimator = PsdEstimator::new(config.framing);
        self.with_views(|model| {
            windows
                .iter()
                .enumerate()
                .map(|(i, (p, o))| encode_window(model, &estimator, config.features, (p, o), i))
                .collect()
        })?
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> String {
        // Plain data with finite numbers: serialisation cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads a model from JSON text: format and version first, then fields,
    /// then probabilities.
    ///
    /// # Errors
    /// [`ModelError::Format`], [`ModelError::Field`] or [`ModelError::Invalid`].
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ModelError::Format(format!("not a JSON model file: {e}")))?;
        let format = value.get("format").and_then(|v| v.as_str());
        if format != Some(MODEL_FORMAT) {
            return Err(ModelError::Format(format!(
                "not an intent model file (no \"format\": {MODEL_FORMAT:?})"
            )));
        }
        let field = |e: serde_path_to_error::Error<serde_json::Error>| {
            ModelError::Field(format!("{}: {}", e.path(), e.inner()))
        };
        let model: IntentModel = match value.get("version").and_then(|v| v.as_u64()) {
            Some(1) => serde_path_to_error::deserialize::<_, ModelV1>(value)
                .map_err(field)?
                .into(),
            Some(v) if v == u64::from(MODEL_VERSION) => {
                serde_path_to_error::deserialize(value).map_err(field)?
            }
            Some(v) => {
                return Err(ModelError::Format(format!(
                    "version: model file version {v} is not supported (this build reads versions {OLDEST_MODEL_VERSION} to {MODEL_VERSION})"
                )))
            }
            None => return Err(ModelError::Format("version: missing or not a whole number".into())),
        };
        model.validate()?;
        Ok(model)
    }

    /// Writes the model atomically (a temporary file in the same folder, then a rename).
    ///
    /// # Errors
    /// [`ModelError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let io = |source| ModelError::Io {
            path: path.display().to_string(),
            source,
        };
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let tmp = dir.join(format!(
            ".{}.tmp-{}",
            path.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "model".into()),
            std::process::id()
        ));
        std::fs::write(&tmp, self.to_json()).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`ModelError::Io`] when it cannot be read, else as [`IntentModel::from_json`]
    /// (the message names the file).
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json(&text).map_err(|e| match e {
            ModelError::Format(m) => ModelError::Format(format!("{}: {m}", path.display())),
            ModelError::Field(m) => ModelError::Field(format!("{}: {m}", path.display())),
            ModelError::Invalid(m) => ModelError::Invalid(format!("{}: {m}", path.display())),
            other => other,
        })
    }
}

/// The symbol pairs of window `i`, the components `(p, o)` (module docs,
/// training step 3).
fn encode_window(
    model: &RecognizerModel<'_>,
    estimator: &PsdEstimator,
    features: Features,
    (p, o): (&[f64], &[f64]),
    i: usize,
) -> Result<Vec<u16>, ModelError> {
    let fp = feature_frames_with(estimator, features, p)
        .map_err(|e| ModelError::Invalid(format!("window {i}: {e}")))?;
    let fo = feature_frames_with(estimator, features, o)
        .map_err(|e| ModelError::Invalid(format!("window {i}: {e}")))?;
    let bins = estimator.config().n_bins();
    let n = fp.len().min(fo.len()) / bins;
    if n == 0 {
        return Err(ModelError::Invalid(format!(
            "window {i} is shorter than one frame"
        )));
    }
    let mut symbols = Vec::with_capacity(2 * n);
    for t in 0..n {
        let pair = model
            .encode(&fp[t * bins..(t + 1) * bins], &fo[t * bins..(t + 1) * bins])
            .map_err(core_err("encoding"))?;
        symbols.extend_from_slice(&pair);
    }
    Ok(symbols)
}

/// A probability vector: every entry finite and ≥ 0, sum 1 within
/// [`STOCHASTIC_TOLERANCE`].
fn check_distribution(field: &str, p: &[f64]) -> Result<(), ModelError> {
    if let Some(i) = p.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(ModelError::Invalid(format!(
            "{field}[{i}] = {} is not a probability",
            p[i]
        )));
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > STOCHASTIC_TOLERANCE {
        return Err(ModelError::Invalid(format!(
            "{field}: the probabilities sum to {sum}, not 1"
        )));
    }
    Ok(())
}

/// Every row of one class model's start, transition and emission matrices
/// (the core's views check them too, without naming the field).
fn check_hmm_rows(c: usize, h: &HmmData) -> Result<(), ModelError> {
    let n = h.n_states;
    if h.start.len() != n {
        return Err(ModelError::Invalid(format!(
            "hmms[{c}].start: {} entries for {n} states",
            h.start.len()
        )));
    }
    check_distribution(&format!("hmms[{c}].start"), &h.start)?;
    if n.checked_mul(n) != Some(h.transition.len()) {
        return Err(ModelError::Invalid(format!(
            "hmms[{c}].transition: {} entries for {n} × {n}",
            h.transition.len()
        )));
    }
    for (r, row) in h.transition.chunks(n.max(1)).enumerate() {
        check_distribution(&format!("hmms[{c}].transition row {r}"), row)?;
    }
    let expected = h
        .n_symbols
        .iter()
        .try_fold(0usize, |acc, &m| acc.checked_add(n.checked_mul(m)?));
    if expected != Some(h.emission.len()) {
        return Err(ModelError::Invalid(format!(
            "hmms[{c}].emission: {} entries, not states × symbols for {n} states and symbols {:?}",
            h.emission.len(),
            h.n_symbols
        )));
    }
    let mut offset = 0;
    for (stream, &m) in h.n_symbols.iter().enumerate() {
        for r in 0..n {
            let row = &h.emission[offset + r * m..offset + (r + 1) * m];
            check_distribution(&format!("hmms[{c}].emission stream {stream} row {r}"), row)?;
        }
        offset += n * m;
    }
    Ok(())
}

/// A setting that must be finite and above (`strict`) or at `lower`.
fn check_setting(field: &str, value: f64, lower: f64, strict: bool) -> Result<(), ModelError> {
    let ok = value.is_finite()
        && if strict {
            value > lower
        } else {
            value >= lower
        };
    if ok {
        return Ok(());
    }
    Err(ModelError::Invalid(format!(
        "{field} = {value} must be finite and {} {lower}",
        if strict { ">" } else { ">=" }
    )))
}

fn check_field(name: &str, f: &FieldParams) -> Result<(), ModelError> {
    check_setting(
        &format!("assistance.{name}.stiffness"),
        f.stiffness,
        0.0,
        false,
    )?;
    check_setting(&format!("assistance.{name}.margin"), f.margin, 0.0, true)?;
    check_setting(
        &format!("assistance.{name}.core_radius"),
        f.core_radius,
        0.0,
        true,
    )
}

/// Checks the assistance section, field by field (units in `docs/model.md`);
/// also the deployed settings' check (`intent_sim::deploy::DeploySettings::with_overrides`).
pub fn check_assistance(a: &ArbiterConfig) -> Result<(), ModelError> {
    check_setting(
        "assistance.fixture_stiffness",
        a.fixture_stiffness,
        0.0,
        false,
    )?;
    check_field("target_field", &a.target_field)?;
    check_field("obstacle_field", &a.obstacle_field)?;
    check_setting(
        "assistance.stopping_damping",
        a.stopping_damping,
        0.0,
        false,
    )?;
    check_setting("assistance.damping", a.damping, 0.0, false)?;
    check_setting("assistance.blend_time", a.blend_time, 0.0, false)?;
    check_setting("assistance.force_limit", a.force_limit, 0.0, true)?;
    if let Some(r) = a.rate_limit {
        check_setting("assistance.rate_limit", r, 0.0, true)?;
    }
    // Anything the field checks above do not cover.
    a.validate()
        .map_err(|e| ModelError::Invalid(format!("assistance: {e}")))
}

/// One adaptation record: τ finite and positive, one entry per class.
fn check_adaptation(i: usize, a: &AdaptationInfo, n_classes: usize) -> Result<(), ModelError> {
    check_setting(
        &format!("adaptations[{i}].prior_weight"),
        a.prior_weight,
        0.0,
        true,
    )?;
    for (field, v) in [
        ("windows_per_class", &a.windows_per_class),
        ("frames_per_class", &a.frames_per_class),
    ] {
        if v.len() != n_classes {
            return Err(ModelError::Invalid(format!(
                "adaptations[{i}].{field}: {} entries for {n_classes} classes",
                v.len()
            )));
        }
        if let Some(k) = v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(ModelError::Invalid(format!(
                "adaptations[{i}].{field}[{k}] = {} must be finite and >= 0",
                v[k]
            )));
        }
    }
    Ok(())
}

/// The context section, field by field.
fn check_context(c: &ContextSettings) -> Result<(), ModelError> {
    if let Some(g) = &c.gate {
        check_setting("context.gate.lead", g.lead, 0.0, false)?;
        check_setting("context.gate.edge", g.edge, 0.0, true)?;
        check_setting("context.gate.outside", g.outside, 0.0, true)?;
        if g.outside > 1.0 {
            return Err(ModelError::Invalid(format!(
                "context.gate.outside = {} must be <= 1",
                g.outside
            )));
        }
    }
    if let Some(t) = &c.learned {
        t.validate()
            .map_err(|e| ModelError::Invalid(format!("context.learned.{e}")))?;
    }
    Ok(())
}
