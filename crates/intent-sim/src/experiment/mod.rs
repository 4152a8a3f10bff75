//! The paper's experiment (Yu, Dubey & Pernalete, ICRA 2005, §5) in
//! simulation: recognition accuracy with 200 and 500 training windows per
//! class and codebooks of 32 and 256 words (paper §5.3, Table 2), the online
//! recogniser on whole held-out trials (accuracy and decision latency),
//! trials without assistance, with intent-based assistance and with an oracle
//! (ground-truth intent to the arbiter) for four subjects (Tables 1 and 3),
//! and the accuracy / latency trade-off over the window length W.
//!
//! # Data (SPEC §4)
//! - **Training trials**: unassisted trials, subject `k mod 4` for trial k,
//!   each with its own seed derived from the experiment seed. Their windows
//!   of W frames (stride one hop) are labelled by majority; windows holding
//!   more than one class (straddling a change) are left out of the balanced
//!   sets. Trials are added in batches until every class has enough
//!   windows (stopping phases are short, so stopping decides how many).
//! - **Test trials**: a second, disjoint set of unassisted trials (other
//!   seeds). The held-out test windows are drawn from them only, and the
//!   online evaluation runs the recogniser over them whole, straddling parts
//!   included.
//! - **Split**: per class, the training-trial windows are shuffled with a
//!   generator seeded from the experiment seed; the first 500 form the
//!   500-window set and its first 200 the 200-window set (nested, as in the
//!   paper's "first 200" / "include more samples"). The test windows are the
//!   first [`ExperimentConfig::test_per_class`] of each class's shuffled
//!   test-trial windows; the same test set scores every model.
//!
//! # The table's window
//! The paper does not give the length of its "samples". The table uses W =
//! 10 frames (16 + 9·8 = 88 samples, 0.88 s). Stopping decides how long a
//! window can be: the stops in the goals (dwell, feedback delay, reaction)
//! hold no pure stopping window even at W = 8, so the stopping windows all
//! come from the 1 s rest before the start ([`Subject::start_delay`]). At W
//! = 10 that rest holds two windows per trial and 500 training windows take
//! 250 trials, within [`ExperimentConfig::max_pool_trials`] (400); at W = 11
//! it holds one, and 500 would take 500 trials. (A subject whose
//! `start_delay` is below 0.88 s gives no stopping window at all:
//! [`ExperimentError::NotEnoughWindows`].) Longer windows see more of a
//! motion: over seeds 0–4, at 500 windows per class, W = 8 gave
//! 87.2–91.9 % and W = 10 89.8–92.3 %. The curve
//! ([`ExperimentConfig::window_lengths`]) shows the price in decision
//! latency.
//!
//! # Any scene
//! [`ExperimentConfig::scene`] may be any valid scene (`intent demo --scene
//! FILE`, or [`crate::random_scene::random_scene`] for `--random-scenes`). Two rules adapt the
//! experiment to it, both decided before any result is seen:
//! - **Classes.** [`crate::operator::classes_that_occur`] reads the
//!   operator's plan of every segment: following, aligning and stopping
//!   occur in every valid scene; avoiding only when an obstacle's clearance
//!   meets a segment. A class that cannot occur gets no windows, is left
//!   out of the table's and the deployed model's training (a placeholder
//!   model with prior 0, [`crate::model::train_occurring`]) and is never
//!   decided; [`DataSummary::classes_occur`] records it. Every valid scene
//!   runs.
//! - **The table's W.** The longest of [`TABLE_WINDOWS`] (10, 8, 6, 4
//!   frames) at which every class that occurs has the largest training set
//!   and the test windows within [`ExperimentConfig::max_pool_trials`]
//!   (pools are simulated once and re-indexed for a shorter W). Short
//!   segments hold fewer long pure windows: in the smaller scene (targets
//!   50 mm out) following had 90 windows of 10 frames in 400 trials. The
//!   deployed W (2 frames) and the trial counts do not change.
//!   [`ExperimentError::NotEnoughWindows`] remains only when even 4 frames
//!   are too long.
//!
//! # New subjects
//! With [`ExperimentConfig::new_subjects`] (`--new-subjects N`: the
//! [`crate::population`] drawn with the experiment seed) every model is
//! still trained on the four paper subjects, and every held-out trial (the
//! table's test windows, the online evaluation, the assistance trials) is
//! run with the new subjects, subject `k mod N` for trial k. The summary
//! then holds one row per new subject and the report the distribution.
//!
//! # The deployed model
//! The recogniser used online and in the assisted condition is trained
//! apart from the table's models, for two reasons measured in the closed
//! loop: (1) windows of W = 8 or 10 frames (0.72 or 0.88 s) made decisions
//! 0.63–0.71 s late (median, the curve on seed 0),
//! longer than many motion phases, so the window curve's shortest
//! [`crate::deploy::DEPLOYED_WINDOW`] (2 frames, 0.24 s) with a shorter
//! hysteresis is deployed: with the scene context below it decided
//! 40 ms sooner (median) than 3 frames and gave the same online accuracy,
//! and the assisted time change came 1–2 points nearer the oracle's on
//! seeds 0–16 (3 frames had given 1–7 points more in-loop accuracy than 4
//! on seeds 0–3); (2) assisted motion differs from unassisted
//! motion (the fixture takes out most of the orthogonal velocity), and a
//! model trained only on unassisted windows decided "aligning" or
//! "avoiding" for most of the assisted following (in-loop accuracy about
//! 31 %). Its training windows are therefore the unassisted training
//! trials' windows together with those of
//! [`crate::deploy::DeploySettings::assisted_trials`] oracle-assisted trials
//! (the arbiter fed the ground-truth label, so the labels are true and the
//! motion is assisted), shuffled per class and cut to the largest training
//! size (500). Codebook 32 ([`crate::deploy::DeploySettings`]). The
//! recognition table itself stays on unassisted windows only (paper §5.3).
//!
//! Its decision also reads where the hand is
//! ([`crate::deploy::DeploySettings::context`]; the paper combines the
//! intention "with real-time environment information", abstract). By
//! default two terms are added to the class priors at every scoring: a
//! [`crate::context::LearnedContext`] table of the class shares at each distance from the
//! pending goal (the one the task waits for) and the nearest obstacle,
//! counted from the same training trials, and the core's field gate
//! ([`intent_core::assist::ContextPrior`]: aligning only within the pending goal's field,
//! avoiding only within the obstacle field, where those laws act at all).
//! Velocity alone could not tell the end of a transport reach from the
//! homing reach into a goal, or the top of the detour arc from straight
//! following (W = 2 windows see 0.24 s of motion). The arbiter, too, sees
//! only the pending goal as a target and the path segment into it as the
//! fixture's path ([`crate::assisted::AssistGeometry::pending_view`]): a goal already
//! acquired would pull the hand back as it leaves, and the whole polyline's
//! fixture pulled a hand leaving the destination onto the segment it had
//! just finished (they meet at 32°).
//! Measured on seed 0 (online accuracy; in-loop accuracy; assisted path
//! error and time change over the four subjects): velocity alone 75.4 %,
//! 58–59 %, −36…−41 %, −19…−24 %; the gate alone 80.4 %, 73–75 %,
//! −55…−59 %, −26…−30 %; the table alone 82.2 %, 70–74 %, −43…−51 %,
//! −24…−29 %; both 84.8 %, 77–79 %, −51…−59 %, −27…−33 %.
//!
//! # Online evaluation
//! The deployed model runs sample by sample over every
//! test trial exactly as in the closed loop (velocity and the trial's
//! reference direction). *Accuracy*: the fraction of samples, from the first
//! decision on, whose decision equals the ground-truth label. *Latency*: for
//! every change of the ground-truth label to class c at time t₀, the time
//! from t₀ to the first sample at or after t₀ whose decision is c, if that
//! happens before the label changes again; changes that end before the
//! decision catches up count as missed (reported, not in the percentiles).
//! The percentiles are nearest-rank.
//!
//! # Assistance trials
//! For every subject, [`ExperimentConfig::assist_trials`] seeds, each run
//! three times with the same operator noise (common random numbers):
//! unassisted, assisted (the deployed recogniser + the arbiter) and oracle
//! (the arbiter fed the ground-truth label). Path error and execution time
//! as defined in [`crate::trial`]; mean and sample standard deviation.
//!
//! # Assistance settings
//! The fixture is the paper's (500 N/m, §4.1). The paper's fields (0.02 N/mm
//! = 20 N/m) push a hand of 150 N/m stiffness by a millimetre or two, so in
//! simulation they change neither error nor time; the target field here is
//! 100 N/m and reaches 30 mm beyond the target (it must catch the hand at
//! the start of the homing reach, 15–25 mm out, or the drift the fixture had
//! been holding is released there), with an 8 mm central ramp so its centre
//! stiffness stays below the device's ~500 N/m. The obstacle field is
//! 200 N/m and reaches 20 mm beyond the obstacle (35 mm radius), so it
//! pushes 3 N at contact (end-effector touching, 20 mm from the centre),
//! just under a Touch's 3.3 N peak. Contacts happen where the superposed
//! sub-movements of the detour cut the corner at the top of its arc; at the
//! paper's 20 N/m the field pushed 0.3 N there, a 2 mm deflection of the
//! hand, and oracle-assisted trials touched the obstacle as often as
//! unassisted ones (0.23 per trial both, 80 trials of the throw-away probe;
//! 0.12 at 100 N/m, 0.03 at 200 N/m). The field radius makes the fixture
//! off over the whole detour (the operator's detour runs at 30 mm from the
//! centre; a fixture switched back on there pulls the hand toward the
//! obstacle) but on along the first and last segments, which pass 38 mm
//! from the obstacle's centre (at 40 mm the fixture was off over a third of
//! them). The path error counts only the steps whose true intent is
//! following and leaves out a radius set by the scene's geometry alone
//! ([`crate::trial::TrialConfig::exclusion_radius`]: obstacle + end-effector
//! radius + 15 mm, also 35 mm here), not by the field's tuned radius.
//!
//! Everything is deterministic for a seed: each trial has its own seed, rayon
//! collects results in input order, and training is sequential per model.

use intent_core::recognizer::{Features, RecognizerConfig};

use crate::deploy::{train_deployed, DeploySettings};
use crate::model::{IntentModel, ModelError, TrainSettings};
use crate::operator::{Subject, CLASS_NAMES, NUM_CLASSES};
use crate::pool::{label_share, mix, Pool, PoolEnv, PURPOSE_SPLIT, PURPOSE_TRAIN};
use crate::scene::Scene;
use crate::trial::TrialConfig;

pub mod ablation;
mod assistance;
pub mod choice;
mod curve;
mod online;
mod options;
pub mod other;
pub mod paper;
mod report;
mod seeds;
pub mod stats;
mod summary;
mod table;
#[cfg(test)]
mod unknown_scan;

pub use crate::deploy::DeployedContext;
pub use crate::run::{ExperimentError, Progress, Stage};
pub use assistance::assist_trial_seed;
use assistance::{assistance_trials, Example};
use curve::window_curve;
pub use online::{online_eval, replay_log, LatencyTally};
pub use options::{ExperimentOptions, POPULATION_SUBJECTS, POPULATION_TRAINING_SUBJECTS};
pub use report::report;
pub use seeds::{SeedRow, SeedsSummary, Spread, TargetsMet};
pub use summary::*;
use table::{recognition_table, Table};

/// Settings of the experiment. [`ExperimentConfig::default`] is the full
/// run of `intent demo`; [`ExperimentConfig::quick`] a small one for tests.
#[derive(Clone, Debug)]
pub struct ExperimentConfig {
    /// Seed every trial seed, the split and the training derive from.
    pub seed: u64,
    /// The task scene.
    pub scene: Scene,
    /// The subjects every model is trained on (the paper's four).
    pub subjects: Vec<Subject>,
    /// Subjects nothing was trained or tuned on (`--new-subjects N`:
    /// [`Subject::population`] of the experiment seed). When not empty, the
    /// held-out test trials (the table's test windows, the online
    /// evaluation) and the assistance trials are theirs; when empty, the
    /// training subjects' own.
    pub new_subjects: Vec<Subject>,
    /// Trial settings (per-step recording is switched off for bulk trials).
    pub trial: TrialConfig,
    /// Training settings of the recogniser for the recognition table (its W
    /// is the table's window; the codebook size is overridden per model).
    pub train: TrainSettings,
    /// Codebook sizes to compare (paper: 32 and 256).
    pub codebook_sizes: Vec<usize>,
    /// Training windows per class to compare, ascending (paper: 200, 500).
    pub train_sizes: Vec<usize>,
    /// Held-out test windows per class (paper: 50 in total at 200, 100 at 500).
    pub test_per_class: usize,
    /// The deployed system: its recogniser, training data, scene context
    /// and assistance ([`crate::deploy`]); used online and in the assisted
    /// and oracle conditions.
    pub deploy: DeploySettings,
    /// Trials simulated per batch while collecting windows.
    pub pool_batch: usize,
    /// Most training (and, separately, test) trials to simulate.
    pub max_pool_trials: usize,
    /// Fewest test trials (the online evaluation runs over all of them).
    pub min_test_trials: usize,
    /// Assistance trials per subject and condition (default 40: with 20 the
    /// standard error of a subject's time change was about 2.5 points, as
    /// large as the margin to the 25 % target).
    pub assist_trials: usize,
    /// Window lengths W (frames) of the trade-off curve.
    pub window_lengths: Vec<usize>,
    /// Training windows per class for each point of the curve (fewer if a
    /// class has fewer within the trial budget; the count is reported).
    pub curve_train_per_class: usize,
    /// A reduced run (smaller sets than the paper's), recorded in the summary.
    pub quick: bool,
    /// Trials per subject and kind of motion that is none of the four
    /// ([`other`]: circle, figure-eight, scribble, rest tremor,
    /// reposition), each run with the deployed system with and without its
    /// `unknown` rule; 0 leaves the section out (and every other result is
    /// the same either way: the section has seeds of its own).
    pub other_trials: usize,
    /// The paper's own system in the loop ([`ExperimentConfig::paper`]):
    /// the table's model (codebook [`DeploySettings`]' size, the largest
    /// training set) is deployed as it is, velocity alone, with
    /// [`DeploySettings::assistance`]; no model is trained apart.
    pub paper: bool,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        let scene = Scene::paper_default();
        let deploy = DeploySettings::default();
        Self {
            seed: 0,
            trial: bulk_trial(),
            scene,
            subjects: Subject::paper_subjects(),
            new_subjects: Vec::new(),
            train: default_train_settings(),
            codebook_sizes: vec![32, 256],
            train_sizes: vec![200, 500],
            test_per_class: 200,
            deploy,
            pool_batch: 16,
            max_pool_trials: 400,
            min_test_trials: 16,
            assist_trials: 40,
            window_lengths: vec![2, 3, 4, 6, 8, 10],
            curve_train_per_class: 200,
            other_trials: 4,
            quick: false,
            paper: false,
        }
    }
}

impl ExperimentConfig {
    /// A small version of the default (a few seconds in release) for tests
    /// and smoke runs: 20/50 training windows per class, 20 test windows, 2
    /// assistance trials per subject and condition, a two-point curve, a
    /// deployed model of 32 unassisted and 4 oracle-assisted trials.
    pub fn quick() -> Self {
        let full = Self::default();
        Self {
            train_sizes: vec![20, 50],
            test_per_class: 20,
            pool_batch: 8,
            max_pool_trials: 80,
            min_test_trials: 4,
            assist_trials: 2,
            deploy: DeploySettings {
                unassisted_trials: 32,
                assisted_trials: 4,
                windows_per_class: 50,
                ..full.deploy.clone()
            },
            window_lengths: vec![4, 8],
            curve_train_per_class: 30,
            other_trials: 1,
            quick: true,
            ..full
        }
    }

    /// The paper's system exactly (`intent demo --paper`): raw PSD
    /// features, the same HMMs for the table and the loop (W = 10 frames,
    /// codebook 32, 500 windows per class, unassisted windows only, uniform
    /// priors), decisions without hysteresis and without scene context, and
    /// the paper's assistance ([`intent_core::assist::ArbiterConfig::paper`]:
    /// 20 N/m fields, switched instantly). Everything else (trials, seeds,
    /// subjects) as in `base`.
    pub fn paper(base: Self) -> Self {
        let mut train = base.train;
        train.recognizer.features = intent_core::recognizer::Features::Power;
        let mut deploy = base.deploy.clone();
        deploy.train = train;
        deploy.train.recognizer.hysteresis_s = 0.0;
        deploy.train.codebook_size = 32;
        deploy.assisted_trials = 0;
        deploy.context = DeployedContext::None;
        deploy.assistance = intent_core::assist::ArbiterConfig::paper();
        Self {
            train,
            deploy,
            paper: true,
            ..base
        }
    }

    /// The pools' shared settings (scene, subjects, trials, seed, budget).
    pub fn pool_env(&self) -> PoolEnv {
        PoolEnv {
            scene: self.scene.clone(),
            subjects: self.subjects.clone(),
            trial: self.trial.clone(),
            seed: self.seed,
            batch: self.pool_batch,
            max_trials: self.max_pool_trials,
            occurs: self.classes_that_occur(),
        }
    }

    /// Which classes can occur in the scene for the training or the new
    /// subjects ([`crate::operator::classes_that_occur`]).
    pub fn classes_that_occur(&self) -> [bool; NUM_CLASSES] {
        let everyone: Vec<Subject> = self
            .subjects
            .iter()
            .chain(&self.new_subjects)
            .cloned()
            .collect();
        crate::operator::classes_that_occur(&self.scene, &everyone)
    }

    /// The pools of the held-out trials: the new subjects' if there are
    /// any, the training subjects' otherwise.
    pub fn test_env(&self) -> PoolEnv {
        PoolEnv {
            subjects: self.evaluated_subjects().to_vec(),
            ..self.pool_env()
        }
    }

    /// The subjects the held-out and assistance trials are run with
    /// ([`ExperimentConfig::new_subjects`] if any).
    pub fn evaluated_subjects(&self) -> &[Subject] {
        if self.new_subjects.is_empty() {
            &self.subjects
        } else {
            &self.new_subjects
        }
    }

    /// Checks the settings that the parts below do not check themselves.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] naming the field.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |m: &str| Err(ExperimentError::Config(m.to_string()));
        if !self.scene.order.is_fixed() {
            return bad("scene order \"any\" is not simulated: the operator visits the targets in the listed order");
        }
        if self.subjects.is_empty() {
            return bad("subjects must not be empty");
        }
        if self.codebook_sizes.is_empty() || self.codebook_sizes.contains(&0) {
            return bad("codebook_sizes must be non-empty and > 0");
        }
        if self.train_sizes.is_empty()
            || self.train_sizes.contains(&0)
            || self.train_sizes.windows(2).any(|w| w[0] >= w[1])
        {
            return bad("train_sizes must be non-empty, > 0 and strictly ascending");
        }
        if self.test_per_class == 0 {
            return bad("test_per_class must be > 0");
        }
        if self.pool_batch == 0 || self.max_pool_trials < self.pool_batch {
            return bad("pool_batch must be > 0 and max_pool_trials >= pool_batch");
        }
        if self.assist_trials == 0 {
            return bad("assist_trials must be > 0");
        }
        // The deployed model is trained and evaluated on the trials'
        // samples: a deploy setting the trials do not carry would be
        // reported without taking effect.
        if self.trial.sample_velocity != self.deploy.sample_velocity
            || self.trial.reference != self.deploy.reference
        {
            return bad("trial.sample_velocity and trial.reference must equal deploy.sample_velocity and deploy.reference");
        }
        if self.deploy.unassisted_trials == 0 || self.deploy.windows_per_class == 0 {
            return bad("deploy.unassisted_trials and deploy.windows_per_class must be > 0");
        }
        if self.window_lengths.contains(&0) || self.curve_train_per_class == 0 {
            return bad("window_lengths must be > 0 and curve_train_per_class > 0");
        }
        self.train.recognizer.validate()?;
        self.deploy.train.recognizer.validate()?;
        self.deploy.assistance.validate()?;
        if let DeployedContext::FieldGate(c) | DeployedContext::LearnedAndGate(c) =
            &self.deploy.context
        {
            c.validate()?;
        }
        Ok(())
    }
}

/// W of the recognition table, frames (module docs, "The table's window").
pub const TABLE_WINDOW: usize = 10;

/// The table's W in order of preference, frames: the longest at which
/// every class that can occur in the scene has its training and test
/// windows within the trial budget is used (module docs, "Any scene").
pub const TABLE_WINDOWS: [usize; 4] = [TABLE_WINDOW, 8, 6, 4];

/// The recogniser and training settings of the experiment (see the module
/// docs and the README for how they were chosen): log-power features and
/// the table's window [`TABLE_WINDOW`].
pub fn default_train_settings() -> TrainSettings {
    TrainSettings {
        recognizer: RecognizerConfig {
            features: Features::LogPower { floor: 1e-8 },
            window: TABLE_WINDOW,
            min_frames: TABLE_WINDOW,
            ..RecognizerConfig::default()
        },
        ..TrainSettings::default()
    }
}

/// Trial settings of the experiment: the defaults without per-step
/// recording (bulk trials).
pub fn bulk_trial() -> TrialConfig {
    TrialConfig {
        record_steps: false,
        ..TrialConfig::default()
    }
}

/// The paper mode's deployed model: the table's largest model of the
/// deployed codebook size, with the paper mode's recogniser settings and
/// assistance, no context.
fn paper_model(
    config: &ExperimentConfig,
    table: &mut Table,
) -> Result<IntentModel, ExperimentError> {
    let mut model = table.largest.take().ok_or_else(|| {
        ExperimentError::Config("codebook_sizes must hold the deployed codebook size".into())
    })?;
    model.recognizer.hysteresis_s = config.deploy.train.recognizer.hysteresis_s;
    model.assistance = config.deploy.assistance;
    model.context = crate::model::ContextSettings::NONE;
    model.validate()?;
    Ok(model)
}

/// Runs the whole experiment; `progress` gets stage and work reports (it
/// may be called from several threads at once).
///
/// # Errors
/// [`ExperimentError`] from the settings, a trial, the window cutting, the
/// training, or a class short of windows within `max_pool_trials`.
pub fn run_experiment(
    config: &ExperimentConfig,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<ExperimentOutput, ExperimentError> {
    config.validate()?;
    let env = config.pool_env();
    let sample_dt = config.trial.device.dt * config.trial.sample_every as f64;

    // The deployed model first: its unassisted trials begin the table's pool.
    let (deployed, pool, deployed_per_class) = deploy_stage(config, &env, progress)?;
    let mut table = recognition_table(config, &env, pool, progress)?;
    let model = match deployed {
        Some(m) => m,
        None => paper_model(config, &mut table)?,
    };
    let (online, latency) = online_stage(config, &model, &mut table, sample_dt, progress)?;
    let assistance = assistance_trials(config, &model, progress)?;
    let window_curve = window_curve(config, &env, &mut table, progress)?;
    let other = if config.other_trials > 0 {
        Some(other::other_section(
            config,
            &model,
            &table.test_pool.trials,
            &online,
            &assistance.summary,
            progress,
        )?)
    } else {
        None
    };

    let examples = example_trials(config, &model, assistance.examples)?;
    let data = data_summary(config, &env, &table);
    let settings = settings_summary(config, &model, table.window, sample_dt, deployed_per_class);
    let summary = Summary {
        seed: config.seed,
        classes: CLASS_NAMES.iter().map(|s| s.to_string()).collect(),
        recognition: table.recognition,
        assistance: assistance.summary,
        latency_ms: latency,
        online,
        window_curve,
        data,
        settings,
        quick: config.quick,
        paper: config.paper,
        new_subjects: config.new_subjects.len(),
        other,
    };
    Ok(ExperimentOutput {
        summary,
        model,
        examples,
    })
}

/// The deployed model trained apart (module docs, "The deployed model"),
/// the pool of its unassisted trials and its training windows per class;
/// in paper mode no model, an empty pool and no counts.
fn deploy_stage(
    config: &ExperimentConfig,
    env: &PoolEnv,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Option<IntentModel>, Pool, Vec<usize>), ExperimentError> {
    if config.paper {
        return Ok((None, Pool::new(PURPOSE_TRAIN), Vec::new()));
    }
    progress(Progress::Begin {
        stage: Stage::Deploy,
        total: (config.deploy.unassisted_trials + config.deploy.assisted_trials) as u64,
    });
    let d = train_deployed(&config.deploy, env, progress)?;
    progress(Progress::End);
    Ok((Some(d.model), d.unassisted, d.windows_per_class))
}

/// The deployed model online over the table's test trials (module docs,
/// "Online evaluation"), with its accuracy on held-out windows of its own W
/// and its `unknown` rule's false-rejection rate.
fn online_stage(
    config: &ExperimentConfig,
    model: &IntentModel,
    table: &mut Table,
    sample_dt: f64,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(OnlineSummary, LatencySummary), ExperimentError> {
    progress(Progress::Begin {
        stage: Stage::Online,
        total: table.test_pool.trials.len() as u64,
    });
    let (mut online, latency) = online_eval(
        model,
        &config.scene,
        &table.test_pool.trials,
        config.evaluated_subjects().len(),
        sample_dt,
        mix(&[config.seed, PURPOSE_SPLIT, 9]),
        progress,
    )?;
    let (accuracy, ci, false_rejection) = table::deployed_windows(config, model, table)?;
    online.deployed_window_accuracy = Some((accuracy, ci));
    online.unknown_false_rejection = false_rejection;
    progress(Progress::End);
    Ok((online, latency))
}

/// The two recorded example trials (subject 0, trial 0) out of the
/// assistance runs' `examples` (unassisted, then assisted), with the
/// deployed model's decisions replayed over the unassisted one.
fn example_trials(
    config: &ExperimentConfig,
    model: &IntentModel,
    mut examples: Vec<Example>,
) -> Result<ExampleTrials, ExperimentError> {
    let (assisted_ex, assisted_log) = examples
        .pop()
        .ok_or_else(|| ExperimentError::Config("example trials missing".into()))?;
    let (unassisted_ex, _) = examples
        .pop()
        .ok_or_else(|| ExperimentError::Config("example trials missing".into()))?;
    let unassisted_log = replay_log(model, &config.scene, &unassisted_ex.result)?;
    Ok(ExampleTrials {
        subject: 0,
        seed: assist_trial_seed(config.seed, 0, 0),
        unassisted: unassisted_ex.result,
        assisted: assisted_ex.result,
        assisted_log,
        unassisted_log,
    })
}

/// How much data the table had: trials, windows per class, label shares.
fn data_summary(config: &ExperimentConfig, env: &PoolEnv, table: &Table) -> DataSummary {
    DataSummary {
        train_trials: table.train_pool.trials.len(),
        test_trials: table.test_pool.trials.len(),
        train_pool_per_class: table.train_pool_per_class.clone(),
        test_pool_per_class: table.test_pool_per_class.clone(),
        test_per_class: config.test_per_class,
        label_share: label_share(table.test_pool.trials.iter(), 0),
        classes_occur: env.occurs.to_vec(),
    }
}

/// The settings the run used: the table's W (`table_window`, frames), the
/// deployed `model`'s, the sample period (`sample_dt`, s) and the deployed
/// training windows per class (`deployed_per_class`; in paper mode the
/// table model's own).
fn settings_summary(
    config: &ExperimentConfig,
    model: &IntentModel,
    table_window: usize,
    sample_dt: f64,
    deployed_per_class: Vec<usize>,
) -> SettingsSummary {
    let deploy = &config.deploy;
    SettingsSummary {
        table_window_frames: table_window,
        window_frames: model.recognizer.window,
        features: model.recognizer.features,
        hysteresis_s: model.recognizer.hysteresis_s,
        deployed_train_per_class: if config.paper {
            model
                .training
                .as_ref()
                .map_or_else(Vec::new, |t| t.windows_per_class.clone())
        } else {
            deployed_per_class
        },
        deployed_assisted_trials: deploy.assisted_trials,
        deployed_context: deploy.context,
        assist_trials: config.assist_trials,
        sample_period_s: sample_dt,
        n_states: deploy.train.n_states,
        emission_pseudo_count: deploy.train.baum_welch.emission_pseudo_count,
        deployed_codebook: model.codebooks.first().map_or(0, |c| c.size()),
        arbiter: model.assistance,
    }
}
