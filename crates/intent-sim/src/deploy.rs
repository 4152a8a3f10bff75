//! The deployed model: how the system that `intent demo` measures in the
//! assisted loop is trained, with its one set of defaults
//! ([`DeploySettings::default`]). `intent demo` (through the experiment),
//! `intent train --sim` and Python's `IntentModel.train_sim` all call
//! [`train_deployed`], so the same settings and seed give the same model
//! file, bit for bit.
//!
//! # Data
//! - [`DeploySettings::unassisted_trials`] unassisted trials (subject `k mod
//!   4` for trial k, seeds from the experiment seed; the experiment's
//!   recognition table draws its training windows from the same trials);
//! - [`DeploySettings::assisted_trials`] oracle-assisted trials: the arbiter
//!   of [`DeploySettings::assistance`] fed the ground-truth label, so the
//!   labels are true and the motion is assisted (the fixture takes out most
//!   of the orthogonal velocity, and a model trained only on unassisted
//!   windows misread assisted following).
//!
//! Their non-straddling windows of W frames are shuffled per class and cut
//! to [`DeploySettings::windows_per_class`]; the class priors are the
//! classes' shares of all those trials' samples; the learned context table
//! is counted from the same samples. With [`DeploySettings::unknown`], the
//! unassisted trials' windows beyond the training set (shuffled, per class)
//! are held out to calibrate the `unknown` threshold, each class weighted
//! equally ([`crate::unknown::calibrate`]): the population that the
//! experiment's held-out measure of the rate samples (unassisted test
//! trials, an equal number of windows per class).

use intent_core::assist::{ArbiterConfig, ContextPrior};
use intent_core::recognizer::{Features, RecognizerConfig, UnknownStatistic};
use intent_core::stillness::StillRule;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::assisted::AssistGeometry;
use crate::context::ContextCounts;
use crate::model::{train_occurring, ContextSettings, IntentModel, TrainSettings, TrainingWindow};
use crate::operator::{CLASS_NAMES, NUM_CLASSES};
use crate::pool::{
    label_share, mix, Pool, PoolEnv, PURPOSE_DEPLOY, PURPOSE_MODEL, PURPOSE_SPLIT, PURPOSE_TRAIN,
};
use crate::run::{ExperimentError, Progress};
use crate::scene::Scene;
use crate::trial::{SampleReference, SampleVelocity, TrialConfig};
use crate::unknown::KnownWindow;
use crate::windows::WindowSpec;
use intent_core::Vec2;

/// What scene context the deployed recogniser's decision uses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeployedContext {
    /// Velocity alone decides (the paper's HMMs).
    None,
    /// The core's geometric gate: aligning only within the target field,
    /// avoiding only within the obstacle field ([`ContextPrior`]).
    FieldGate(ContextPrior),
    /// A distance-to-target × distance-to-obstacle class table counted from
    /// the deployed model's training trials ([`crate::context::LearnedContext`]).
    Learned,
    /// Both: the learned table's offsets plus the field gate's.
    LearnedAndGate(ContextPrior),
}

/// Everything that decides the deployed model (module docs). The defaults
/// are the system `intent demo` measures; how each was chosen is in the
/// experiment's module docs and the README.
///
/// Its serde form is the settings JSON of [`DeploySettings::with_overrides`]:
/// `assistance` as the model file's `assistance`, `train` as its
/// `training.settings`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeploySettings {
    /// Recogniser and training settings: features, W, hysteresis, codebook
    /// size, states, topology, Baum–Welch. The training seed is derived from
    /// the experiment seed, W and the codebook size.
    pub train: TrainSettings,
    /// Unassisted training trials.
    pub unassisted_trials: usize,
    /// Oracle-assisted training trials.
    pub assisted_trials: usize,
    /// Training windows per class (at most; all there are if fewer).
    pub windows_per_class: usize,
    /// Which windows train the class models, and with which label
    /// (training on recordings; the simulated pool trains on pure windows).
    #[serde(default)]
    pub window_labels: crate::windows::WindowLabels,
    /// Scene context of the decision.
    pub context: DeployedContext,
    /// The arbiter (stored in the model file's `assistance`).
    pub assistance: ArbiterConfig,
    /// Goal inference and assistance toward the inferred goal (the model
    /// file's `goals`).
    #[serde(default)]
    pub goals: intent_system::goal::GoalSettings,
    /// How the recogniser's `unknown` decision is calibrated, or `None`
    /// for a recogniser that always decides one of the classes.
    pub unknown: Option<UnknownCalibration>,
    /// When holding still decides stopping whatever the scores (the model
    /// file's `recognizer.still`, [`StillRule`]), or `None`.
    #[serde(default)]
    pub still: Option<StillRule>,
    /// The velocity of the recognition samples the model is trained and
    /// evaluated on ([`crate::trial::SampleVelocity`]: `device`, the
    /// simulator's exact velocity, or `positions`, differentiated as from a
    /// device that reports poses alone).
    #[serde(default)]
    pub sample_velocity: SampleVelocity,
    /// The direction the recognition samples' velocity components are
    /// taken against in the trials the model is trained and evaluated on
    /// ([`crate::trial::SampleReference`]: `scene`, the task's path, or
    /// `heading`, the recent motion, for a model that reads recordings
    /// without a scene).
    #[serde(default)]
    pub reference: SampleReference,
}

/// The calibration of the `unknown` decision
/// ([`intent_core::recognizer::UnknownRule`], [`crate::unknown`]): its
/// statistic and the share of held-out known training windows it may
/// reject.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnknownCalibration {
    /// The statistic thresholded.
    pub statistic: UnknownStatistic,
    /// Target false-rejection rate on known windows, 0 to 1 (e.g. 0.02).
    pub false_rejection: f64,
}

/// W of the deployed recogniser, frames (0.24 s at the paper's framing).
pub const DEPLOYED_WINDOW: usize = 2;

impl Default for DeploySettings {
    fn default() -> Self {
        Self {
            train: TrainSettings {
                recognizer: RecognizerConfig {
                    features: Features::LogPower { floor: 1e-8 },
                    window: DEPLOYED_WINDOW,
                    min_frames: DEPLOYED_WINDOW,
                    hysteresis_s: 0.08,
                    ..RecognizerConfig::default()
                },
                codebook_size: 32,
                ..TrainSettings::default()
            },
            unassisted_trials: 256,
            assisted_trials: 32,
            windows_per_class: 500,
            window_labels: crate::windows::WindowLabels::Pure,
            context: DeployedContext::LearnedAndGate(ContextPrior::default()),
            assistance: default_assistance(),
            goals: Default::default(),
            // Not DEFAULT_UNKNOWN: it meets neither safety target (docs/unknown.md,
            // "Knowing when it does not know"), and every headline figure
            // of the README is of the system without it.
            unknown: None,
            still: None,
            sample_velocity: SampleVelocity::Device,
            reference: SampleReference::Scene,
        }
    }
}

/// The `unknown` rule chosen for the deployed system: the goal progress
/// ([`intent_core::progress`]), calibrated to reject 1 % of the held-out
/// known training windows (`intent train --sim --unknown-rate 0.01`, whose
/// statistic defaults to this one's). Not [`DeploySettings::default`]'s:
/// see there.
///
/// Chosen on the tuning seeds 0–9 (`intent demo --unknown-tuning --seeds
/// 0..9`: each statistic at 1, 2, 5 and 10 %, 48 held-out trials, 2
/// other-motion trials per kind and subject, 10 assistance trials per
/// subject) as the candidate that rejects the largest share of other motion
/// among those whose mean costs stayed within the bounds (online
/// accuracy on the known classes down by at most 3 points, each assisted
/// reduction changed by at most 2 points), the goal progress with its
/// time constant of 1, 1.5 and 2 s: with 1.5 s, 80.5 % of other motion
/// decided unknown, the force during it 16.8 % of the system's without a
/// rule, at a cost of 1.5 points of accuracy and 1.8 and 0.8 points of
/// the path-error and time reductions. At 2 % the path-error reduction
/// falls by 3.3 points; with a 2 s time constant at 1 %, by 2.03 points.
/// Within those bounds the statistics of the scored window reject at most
/// 3.5 % of other motion (the posterior certainty at 10 %); the best
/// log-likelihood's 21 % at 1 % costs 4.6 points of the time reduction
/// (docs/unknown.md).
pub const DEFAULT_UNKNOWN: UnknownCalibration = UnknownCalibration {
    statistic: UnknownStatistic::GoalProgress,
    false_rejection: 0.01,
};

/// The still rule chosen for holding still: a block mean slower than
/// 5 mm/s over the scored window's 0.24 s (three 0.08 s blocks) decides
/// stopping ([`intent_core::stillness`], `intent train --still`). Not
/// [`DeploySettings::default`]'s: the simulated operator's pauses while
/// homing are labelled aligning, so on the evaluation seeds it costs 3.9
/// points of online accuracy (docs/unknown.md, "Holding still").
///
/// Chosen on the tuning seeds 0–9 between 3 and 5 mm/s (with
/// [`DEFAULT_UNKNOWN`]): 5 mm/s is the one that meets both rest-tremor
/// targets (100.0 % decided stopping, 0.001 N RMS; 3 mm/s: 96.4 %,
/// 0.15 N).
pub const DEFAULT_STILL: StillRule = StillRule {
    speed_mps: 0.005,
    duration_s: 0.24,
    class: crate::operator::STOPPING,
};

/// The deployed system's arbiter: the paper's fixture (500 N/m, §4.1), a
/// target field of 100 N/m reaching 30 mm beyond the target (38 mm radius)
/// with an 8 mm central ramp (centre stiffness k·r/ε = 475 N/m, below the
/// Touch's ~500 N/m), and a 200 N/m obstacle field reaching 20 mm beyond
/// the obstacle (35 mm radius, also where the fixture is off; 3 N at
/// contact). Why not the paper's 20 N/m fields: see the experiment's module
/// docs ("Assistance settings").
pub fn default_assistance() -> ArbiterConfig {
    let mut a = ArbiterConfig::default();
    a.target_field.stiffness = 100.0;
    a.target_field.margin = 0.030;
    a.target_field.core_radius = 0.008;
    a.obstacle_field.stiffness = 200.0;
    a.obstacle_field.margin = 0.020;
    a
}

impl DeploySettings {
    /// Gives `trial` the recognition samples this model is trained and
    /// evaluated on: [`Self::sample_velocity`] and [`Self::reference`].
    pub fn carry_samples(&self, trial: &mut TrialConfig) {
        trial.sample_velocity = self.sample_velocity;
        trial.reference = self.reference;
    }

    /// The training settings for experiment seed `seed`: these settings with
    /// the derived training seed.
    pub fn train_settings(&self, seed: u64) -> TrainSettings {
        let mut s = self.train;
        s.seed = model_seed(seed, s.recognizer.window, s.codebook_size);
        s
    }

    /// The window shape the deployed recogniser scores.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec::for_recognizer(&self.train.recognizer)
    }

    /// These settings as their settings JSON (the serde form: `train`,
    /// `unassisted_trials`, `assisted_trials`, `windows_per_class`,
    /// `context`, `assistance`, `unknown`; SI units as in the model file).
    pub fn to_json_value(&self) -> serde_json::Value {
        // Plain data with finite numbers: serialisation cannot fail.
        serde_json::to_value(self).unwrap_or_default()
    }

    /// These settings with `overrides` merged in by field path, checked.
    /// `overrides` is a JSON object whose keys are field paths of the
    /// settings JSON ([`DeploySettings::to_json_value`]), dotted
    /// (`{"assistance.fixture_stiffness": 300}`) or nested
    /// (`{"assistance": {"fixture_stiffness": 300}}`); a value replaces the
    /// field, an object merges into an object field. An enum changes
    /// variant by its whole value (`{"context": "learned"}`,
    /// `{"train.recognizer.features": "power"}`). Shared by `intent demo
    /// --set` and Python's `run_experiment(deploy=...)`.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the field: one that does not
    /// exist (with the fields that do), a value of the wrong type, or one
    /// out of range (the model file's checks, e.g.
    /// `assistance.fixture_stiffness = -1 must be finite and >= 0`).
    pub fn with_overrides(&self, overrides: &serde_json::Value) -> Result<Self, ExperimentError> {
        let bad = |m: String| ExperimentError::Config(format!("deploy settings: {m}"));
        let serde_json::Value::Object(fields) = overrides else {
            return Err(bad(format!(
                "the overrides must be an object of field paths, not {overrides}"
            )));
        };
        let mut value = self.to_json_value();
        for (key, v) in fields {
            merge_at(&mut value, "", key, v).map_err(bad)?;
        }
        let merged: Self = serde_path_to_error::deserialize(value)
            .map_err(|e| bad(format!("{}: {}", e.path(), e.inner())))?;
        merged.check().map_err(bad)?;
        Ok(merged)
    }

    /// The checks of the model file's sections and of the training sizes.
    fn check(&self) -> Result<(), String> {
        crate::model::check_assistance(&self.assistance).map_err(|e| e.to_string())?;
        self.train
            .recognizer
            .validate()
            .map_err(|e| format!("train.recognizer: {e}"))?;
        if let DeployedContext::FieldGate(g) | DeployedContext::LearnedAndGate(g) = &self.context {
            g.validate().map_err(|e| format!("context: {e}"))?;
        }
        self.goals.validate().map_err(|e| format!("goals: {e}"))?;
        for (name, n) in [
            ("train.codebook_size", self.train.codebook_size),
            ("train.n_states", self.train.n_states),
            ("unassisted_trials", self.unassisted_trials),
            ("windows_per_class", self.windows_per_class),
        ] {
            if n == 0 {
                return Err(format!("{name} must be >= 1"));
            }
        }
        if let Some(rule) = &self.still {
            rule.validate().map_err(|e| format!("still: {e}"))?;
            if rule.class >= NUM_CLASSES {
                return Err(format!(
                    "still.class = {} must be a class index below {NUM_CLASSES}",
                    rule.class
                ));
            }
        }
        if let Some(u) = &self.unknown {
            if !(0.0..1.0).contains(&u.false_rejection) {
                return Err(format!(
                    "unknown.false_rejection = {} must be a share in [0, 1)",
                    u.false_rejection
                ));
            }
        }
        Ok(())
    }
}

/// Merges `value` into `node` at the dotted `path`; `prefix` is the path
/// of `node` itself, for messages.
fn merge_at(
    node: &mut serde_json::Value,
    prefix: &str,
    path: &str,
    value: &serde_json::Value,
) -> Result<(), String> {
    let mut node = node;
    let mut walked = prefix.to_string();
    for name in path.split('.') {
        let full = if walked.is_empty() {
            name.to_string()
        } else {
            format!("{walked}.{name}")
        };
        let serde_json::Value::Object(fields) = node else {
            return Err(format!("no setting `{full}`: `{walked}` is not an object"));
        };
        let known = fields.keys().cloned().collect::<Vec<_>>().join(", ");
        let Some(next) = fields.get_mut(name) else {
            let owner = if walked.is_empty() {
                "the settings"
            } else {
                &walked
            };
            return Err(format!("no setting `{full}`; {owner} has: {known}"));
        };
        node = next;
        walked = full;
    }
    merge_value(node, &walked, value)
}

/// Replaces `node` (at path `at`) by `value`, or merges field by field
/// where both are objects; an externally tagged enum (a one-key object)
/// given a one-key object of another key changes variant instead.
fn merge_value(
    node: &mut serde_json::Value,
    at: &str,
    value: &serde_json::Value,
) -> Result<(), String> {
    if let (serde_json::Value::Object(have), serde_json::Value::Object(give)) = (&*node, value) {
        let new_variant =
            have.len() == 1 && give.len() == 1 && give.keys().all(|k| !have.contains_key(k));
        if !new_variant {
            for (k, v) in give {
                merge_at(node, at, k, v)?;
            }
            return Ok(());
        }
    }
    *node = value.clone();
    Ok(())
}

/// The training seed of a model of W = `frames` and `codebook` codewords in
/// the experiment of seed `seed`.
pub fn model_seed(seed: u64, frames: usize, codebook: usize) -> u64 {
    mix(&[seed, PURPOSE_MODEL, frames as u64, codebook as u64])
}

/// A trained deployed model and the trials it was trained on.
pub struct Deployed {
    /// The model file: recogniser, context, assistance.
    pub model: IntentModel,
    /// The unassisted training trials.
    pub unassisted: Pool,
    /// The oracle-assisted training trials.
    pub assisted: Pool,
    /// Training windows per class actually used.
    pub windows_per_class: Vec<usize>,
    /// The windows of the unassisted trials beyond the training set,
    /// (class, trial, first sample): what the `unknown` rule is calibrated
    /// on.
    pub held_out: Vec<(usize, usize, usize)>,
    /// Samples per window, for [`Deployed::held_out_windows`].
    held_out_len: usize,
}

impl Deployed {
    /// The held-out windows, each with the goal progress its trial's
    /// samples up to its end give.
    pub fn held_out_windows(&self) -> Vec<KnownWindow<'_>> {
        known_windows(
            &self.model,
            &self.unassisted,
            &self.held_out,
            self.held_out_len,
        )
    }

    /// The held-out windows' classes.
    pub fn held_out_classes(&self) -> Vec<usize> {
        self.held_out.iter().map(|&(c, _, _)| c).collect()
    }

    /// The rule of `calibration` for this model, calibrated on the held-out
    /// windows ([`crate::unknown::calibrate`]).
    ///
    /// # Errors
    /// As [`crate::unknown::calibrate`].
    pub fn calibrate(
        &self,
        calibration: UnknownCalibration,
    ) -> Result<intent_core::recognizer::UnknownRule, crate::model::ModelError> {
        crate::unknown::calibrate(
            &self.model,
            calibration.statistic,
            &self.held_out_windows(),
            &self.held_out_classes(),
            calibration.false_rejection,
        )
    }
}

/// The windows `chosen` (class, trial, first sample) of `len` samples of
/// `pool`'s trials ([`crate::pool::windows_of`]), each with the goal
/// progress under `model` of its trial's samples up to its end (one series
/// per trial).
pub fn known_windows<'p>(
    model: &IntentModel,
    pool: &'p Pool,
    chosen: &[(usize, usize, usize)],
    len: usize,
) -> Vec<KnownWindow<'p>> {
    let mut series = std::collections::BTreeMap::<usize, Vec<f64>>::new();
    for &(_, t, _) in chosen {
        series.entry(t).or_insert_with(|| {
            let trial = &pool.trials[t];
            crate::unknown::goal_progress_series(model, &trial.parallel, &trial.orthogonal)
        });
    }
    crate::pool::windows_of(pool, chosen, len)
        .into_iter()
        .zip(chosen)
        .map(|(w, &(_, t, s))| KnownWindow {
            parallel: w.parallel,
            orthogonal: w.orthogonal,
            goal_progress: series[&t][s + len - 1],
        })
        .collect()
}

/// Trains the deployed model of `settings` in `env` (module docs);
/// `progress` gets one unit per simulated trial.
///
/// # Errors
/// [`ExperimentError`] from a trial, the window cutting or the training.
pub fn train_deployed(
    settings: &DeploySettings,
    env: &PoolEnv,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Deployed, ExperimentError> {
    let mut unassisted = Pool::new(PURPOSE_TRAIN);
    unassisted.simulate(env, settings.unassisted_trials, progress)?;
    let mut assisted = Pool::new(PURPOSE_DEPLOY);
    assisted.simulate_oracle(
        env,
        &settings.assistance,
        settings.assisted_trials,
        progress,
    )?;
    let spec = settings.window_spec();
    let len = spec.samples();
    let (from_unassisted, from_assisted) = (unassisted.index(&spec)?, assisted.index(&spec)?);
    let mut merged: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); NUM_CLASSES];
    // The windows beyond the training set: held out for the calibration.
    let mut held_out: Vec<(usize, usize, usize)> = Vec::new();
    for (c, list) in merged.iter_mut().enumerate() {
        list.extend(from_unassisted[c].iter().map(|&(t, s)| (0, t, s)));
        list.extend(from_assisted[c].iter().map(|&(t, s)| (1, t, s)));
        let mut rng = ChaCha8Rng::seed_from_u64(mix(&[env.seed, PURPOSE_SPLIT, 5, c as u64]));
        list.shuffle(&mut rng);
        held_out.extend(
            list.iter()
                .skip(settings.windows_per_class)
                .filter(|&&(p, _, _)| p == 0)
                .map(|&(_, t, s)| (c, t, s)),
        );
        list.truncate(settings.windows_per_class);
    }
    let windows_per_class: Vec<usize> = merged.iter().map(Vec::len).collect();
    let pools = [&unassisted, &assisted];
    let windows: Vec<TrainingWindow<'_>> = merged
        .iter()
        .enumerate()
        .flat_map(|(c, list)| {
            list.iter().map(move |&(p, t, s)| {
                let trial = &pools[p].trials[t];
                TrainingWindow {
                    parallel: &trial.parallel[s..s + len],
                    orthogonal: &trial.orthogonal[s..s + len],
                    label: c,
                }
            })
        })
        .collect();
    let train_settings = settings.train_settings(env.seed);
    let mut model = train_occurring(&windows, &CLASS_NAMES, &env.occurs, &train_settings)?;
    drop(windows);
    let trials = || unassisted.trials.iter().chain(&assisted.trials);
    model.priors = occurring_priors(label_share(trials(), 1), &env.occurs);
    model.assistance = settings.assistance;
    model.goals = settings.goals;
    let mut context = ContextSamples::new(settings.context, Some(&env.scene));
    for (position, label, pending) in trials().flat_map(|t| t.context_samples()) {
        context.add(position, label, pending);
    }
    model.context = context
        .settings(&train_settings.recognizer)
        .map_err(ExperimentError::Config)?;
    let mut deployed = Deployed {
        model,
        unassisted,
        assisted,
        windows_per_class,
        held_out,
        held_out_len: len,
    };
    if let Some(calibration) = settings.unknown {
        deployed.model.recognizer.unknown = Some(deployed.calibrate(calibration)?);
    }
    deployed.model.recognizer.still = settings.still;
    deployed.model.validate()?;
    Ok(deployed)
}

/// `share` with the classes that cannot occur set to 0 and the rest
/// rescaled to sum to 1 (unchanged when every class occurs).
fn occurring_priors(share: Vec<f64>, occurs: &[bool; NUM_CLASSES]) -> Vec<f64> {
    if occurs.iter().all(|&o| o) {
        return share;
    }
    let kept: f64 = share
        .iter()
        .zip(occurs)
        .filter(|(_, &o)| o)
        .map(|(p, _)| p)
        .sum();
    share
        .iter()
        .zip(occurs)
        .map(|(&p, &o)| if o { p / kept } else { 0.0 })
        .collect()
}

/// The labelled samples the model file's context section is learned
/// from, counted as they come ([`ContextCounts`]: memory independent of
/// their number); [`ContextSamples::settings`] gives the section.
#[derive(Clone, Debug, PartialEq)]
pub struct ContextSamples {
    gate: Option<ContextPrior>,
    learned: Learning,
}

/// Whether and where a [`ContextSamples`] learns a table.
#[derive(Clone, Debug, PartialEq)]
enum Learning {
    /// No learned table asked for.
    No,
    /// A table asked for without a scene: an error when the section is made.
    WithoutScene,
    /// Counting in the scene's geometry.
    In(ContextCounts),
}

impl ContextSamples {
    /// No samples yet, for the context section of `context`; a learned
    /// table is counted in `scene`.
    pub fn new(context: DeployedContext, scene: Option<&Scene>) -> Self {
        let (gate, learned) = match context {
            DeployedContext::None => (None, false),
            DeployedContext::FieldGate(p) => (Some(p), false),
            DeployedContext::Learned => (None, true),
            DeployedContext::LearnedAndGate(p) => (Some(p), true),
        };
        let learned = match (learned, scene) {
            (false, _) => Learning::No,
            (true, None) => Learning::WithoutScene,
            (true, Some(scene)) => Learning::In(ContextCounts::new(&AssistGeometry::of(scene))),
        };
        Self { gate, learned }
    }

    /// Counts one sample: `position`, m, true class `label`, `pending` goal.
    pub fn add(&mut self, position: Vec2, label: usize, pending: Option<usize>) {
        if let Learning::In(counts) = &mut self.learned {
            counts.add(position, label, pending);
        }
    }

    /// The context section: the gate's settings, and the learned table of
    /// the samples counted, for a recogniser of `recognizer`'s framing.
    ///
    /// # Errors
    /// A message when a learned table is asked for without a scene.
    pub fn settings(self, recognizer: &RecognizerConfig) -> Result<ContextSettings, String> {
        let learned = match self.learned {
            Learning::No => None,
            Learning::WithoutScene => {
                return Err("a learned context table needs a scene and positions".into());
            }
            Learning::In(counts) => {
                // Frames overlap by k/hop: weigh the context at the rate of
                // independent evidence (crate::context module docs).
                let weight =
                    recognizer.framing.frame_len() as f64 / recognizer.framing.hop() as f64;
                Some(counts.fit(weight).table)
            }
        };
        Ok(ContextSettings {
            gate: self.gate,
            learned,
        })
    }
}
