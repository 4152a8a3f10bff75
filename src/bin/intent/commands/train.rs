//! `intent train`: the deployed system (codebooks, class models, priors,
//! scene context, assistance) from simulated trials (`--sim`, the way
//! `intent demo` trains it) or from labelled recordings (MCAP logs with
//! the project's `intent.Label` channel, or MCAP and CSV recordings with
//! an interval file or the scene labeller, `docs/recordings.md`); writes a version-2 model file (JSON,
//! `docs/model.md`) atomically. Every setting's default is
//! [`DeploySettings::default`]: with no other flag, `intent train --sim
//! --seed N` writes the `model.json` of `intent demo --seed N`, bit for bit;
//! `--population NAME|FILE` trains on subjects drawn from a population in
//! place of the four paper subjects.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use intent::core::assist::{ArbiterConfig, ContextPrior};
use intent::core::psd::{FrameConfig, WindowKind};
use intent::core::recognizer::{Features, UnknownStatistic};
use intent::recordings::train::{train_on_recordings, TrainInfo};
use intent::recordings::{Input, WalkOptions};
use intent::sim::deploy::{
    self, DeploySettings, DeployedContext, UnknownCalibration, DEFAULT_STILL, DEFAULT_UNKNOWN,
};
use intent::sim::experiment::{ExperimentConfig, Progress, POPULATION_TRAINING_SUBJECTS};
use intent::sim::model::IntentModel;
use intent::sim::operator::CLASS_NAMES;
use intent::sim::scene::Scene;
use intent::sim::system::System;
use intent::sim::trial::SampleReference;
use intent::sim::windows::WindowLabels;

use super::common::{self, say};
use super::replay::ReferenceArg;
use super::Outcome;

/// Feature transform of the PSD bins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FeatureArg {
    /// The PSD bins as they are (the paper).
    Power,
    /// ln(PSD + floor) (`--log-floor`).
    LogPower,
}

/// The statistic an `unknown` rule thresholds (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnknownStatisticArg {
    /// The best class's log-likelihood per frame, nats.
    BestLogLikelihoodPerFrame,
    /// The leading posterior minus the runner-up's.
    PosteriorMargin,
    /// 1 − entropy / ln C of the posteriors.
    PosteriorCertainty,
    /// The share of the recent path that went toward the pending goal.
    GoalProgress,
}

/// Scene context of the decision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ContextArg {
    /// Velocity alone (the paper's HMMs).
    None,
    /// The core's field gate.
    Gate,
    /// The learned distance table.
    Learned,
    /// Both.
    LearnedAndGate,
}

/// Which windows train the class models ([`WindowLabels`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WindowLabelsArg {
    /// Windows of one class only (the paper's balanced training set).
    Pure,
    /// Every window, labelled by its last sample (what the online
    /// decision at that sample is scored against).
    Last,
}

fn default_window_labels() -> WindowLabelsArg {
    match defaults().window_labels {
        WindowLabels::Pure => WindowLabelsArg::Pure,
        WindowLabels::Last => WindowLabelsArg::Last,
    }
}

/// The defaults every flag shows: the deployed system of `intent demo`.
fn defaults() -> DeploySettings {
    DeploySettings::default()
}

fn default_floor() -> f32 {
    match defaults().train.recognizer.features {
        Features::LogPower { floor } => floor,
        Features::Power => 1e-8,
    }
}

fn default_features() -> FeatureArg {
    match defaults().train.recognizer.features {
        Features::LogPower { .. } => FeatureArg::LogPower,
        Features::Power => FeatureArg::Power,
    }
}

fn default_context() -> ContextArg {
    match defaults().context {
        DeployedContext::None => ContextArg::None,
        DeployedContext::FieldGate(_) => ContextArg::Gate,
        DeployedContext::Learned => ContextArg::Learned,
        DeployedContext::LearnedAndGate(_) => ContextArg::LearnedAndGate,
    }
}

/// The training recipe: every setting of the model file, with the
/// deployed system's defaults (shared by `train` and `eval --cv`). SI
/// units: N/m, m, s, N, N·s/m.
#[derive(Debug, Clone, clap::Args)]
pub struct RecipeArgs {
    /// Which windows train the class models on recordings, and with which
    /// label (simulated training uses pure windows).
    #[arg(long, value_enum, default_value_t = default_window_labels())]
    pub window_labels: WindowLabelsArg,
    /// Keep at most N training windows per class.
    #[arg(long, value_name = "N", default_value_t = defaults().windows_per_class)]
    pub windows_per_class: usize,
    /// Seed: of the simulated trials (as `intent demo --seed`) and of the
    /// training (codebook refills, HMM initialisation).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Codewords per codebook (paper: 32 or 256).
    #[arg(long, value_name = "M", default_value_t = defaults().train.codebook_size as u16,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub codebook: u16,
    /// Hidden states per class model (left-right, paper: 5).
    #[arg(long, value_name = "N", default_value_t = defaults().train.n_states as u16,
          value_parser = clap::value_parser!(u16).range(1..=64))]
    pub states: u16,
    /// k: samples per PSD frame (8, 16, 32, 64, 128 or 256).
    #[arg(long, value_name = "K", default_value_t = defaults().train.recognizer.framing.frame_len() as u16)]
    pub frame_len: u16,
    /// Samples between the starts of consecutive PSD frames (1..=k): the
    /// recogniser decides once per hop.
    #[arg(long, value_name = "H", default_value_t = defaults().train.recognizer.framing.hop() as u16)]
    pub hop: u16,
    /// W: PSD frames per scored window (k + (W-1)·hop samples).
    #[arg(long, value_name = "W", default_value_t = defaults().train.recognizer.window as u16,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub window: u16,
    /// Time a new class must lead before the decision switches to it, s.
    #[arg(long, value_name = "S", default_value_t = defaults().train.recognizer.hysteresis_s)]
    pub hysteresis: f64,
    /// Features of the PSD bins.
    #[arg(long, value_enum, default_value_t = default_features())]
    pub features: FeatureArg,
    /// Floor added before the logarithm with --features log-power, (m/s)².
    #[arg(long, value_name = "F", default_value_t = default_floor())]
    pub log_floor: f32,
    /// Scene context of the decision (learned: counted from the training
    /// samples' positions; recordings need positions and a scene).
    #[arg(long, value_enum, default_value_t = default_context())]
    pub context: ContextArg,
    /// Path-fixture stiffness across the path, N/m.
    #[arg(long, value_name = "N/m", default_value_t = defaults().assistance.fixture_stiffness)]
    pub fixture_stiffness: f64,
    /// Target-field stiffness, N/m.
    #[arg(long, value_name = "N/m", default_value_t = defaults().assistance.target_field.stiffness)]
    pub target_stiffness: f64,
    /// Target-field radius beyond the target's, m.
    #[arg(long, value_name = "M", default_value_t = defaults().assistance.target_field.margin)]
    pub target_margin: f64,
    /// Target-field central ramp radius, m.
    #[arg(long, value_name = "M", default_value_t = defaults().assistance.target_field.core_radius)]
    pub target_core: f64,
    /// Obstacle-field stiffness, N/m.
    #[arg(long, value_name = "N/m", default_value_t = defaults().assistance.obstacle_field.stiffness)]
    pub obstacle_stiffness: f64,
    /// Obstacle-field radius beyond the obstacle's (also where the fixture is off), m.
    #[arg(long, value_name = "M", default_value_t = defaults().assistance.obstacle_field.margin)]
    pub obstacle_margin: f64,
    /// Obstacle-field central ramp radius, m.
    #[arg(long, value_name = "M", default_value_t = defaults().assistance.obstacle_field.core_radius)]
    pub obstacle_core: f64,
    /// Blend time on every switch of law, s (0: instant, as in the paper).
    #[arg(long, value_name = "S", default_value_t = defaults().assistance.blend_time)]
    pub blend_time: f64,
    /// Viscous damping added to every law, N·s/m.
    #[arg(long, value_name = "N·s/m", default_value_t = defaults().assistance.damping)]
    pub damping: f64,
    /// Damping of the stopping law, N·s/m.
    #[arg(long, value_name = "N·s/m", default_value_t = defaults().assistance.stopping_damping)]
    pub stopping_damping: f64,
    /// Limit on the force norm, N (a Geomagic Touch's peak: 3.3).
    #[arg(long, value_name = "N", default_value_t = defaults().assistance.force_limit)]
    pub force_limit: f64,
    /// Limit on the force's rate of change, N/s (default: off).
    #[arg(long, value_name = "N/s")]
    pub rate_limit: Option<f64>,
    /// Calibrate an `unknown` decision (none of the classes) that rejects
    /// this share of held-out known training windows, e.g. 0.02 (with
    /// --sim the training trials' windows beyond the training set; on
    /// recordings the windows beyond --windows-per-class; default: off,
    /// every decision is one of the classes).
    #[arg(long, value_name = "SHARE")]
    pub unknown_rate: Option<f64>,
    /// The statistic the `unknown` rule thresholds (with --unknown-rate;
    /// default: the deployed choice, `intent_sim::deploy::DEFAULT_UNKNOWN`,
    /// the goal progress).
    #[arg(long, value_enum, requires = "unknown_rate")]
    pub unknown_statistic: Option<UnknownStatisticArg>,
    /// Decide stopping while the hand holds still, whatever the scores
    /// (`intent_sim::deploy::DEFAULT_STILL`: every 0.08 s block mean of the
    /// velocity below 5 mm/s over the last 0.24 s; default: off).
    #[arg(long)]
    pub still: bool,
}

/// Arguments of `intent train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Labelled recordings: MCAP logs (labels from their intent.Label
    /// channel, e.g. from `intent sim`) or CSV files (by the extension),
    /// with --labels or --label-from-scene; glob patterns are expanded.
    #[arg(
        value_name = "RECORDING",
        required_unless_present = "sim",
        conflicts_with = "sim"
    )]
    pub logs: Vec<PathBuf>,
    /// Train on simulated trials as `intent demo` does (unassisted and
    /// oracle-assisted trials of the four paper subjects, or of
    /// --population) instead of recordings.
    #[arg(long)]
    pub sim: bool,
    /// With --sim: unassisted training trials.
    #[arg(long, value_name = "N", default_value_t = defaults().unassisted_trials,
          conflicts_with = "logs")]
    pub unassisted_trials: usize,
    /// With --sim: oracle-assisted training trials (the model's own
    /// assistance fed the true intent); 0 trains on unassisted motion only.
    #[arg(long, value_name = "N", default_value_t = defaults().assisted_trials,
          conflicts_with = "logs")]
    pub assisted_trials: usize,
    /// With --sim: train on subjects drawn from this population (with
    /// --seed) instead of the four paper subjects: `default`, `people`
    /// (fitted to the mousetrap tuning people) or a population file.
    #[arg(long, value_name = "NAME|FILE", conflicts_with = "logs")]
    pub population: Option<String>,
    /// With --sim: the direction the simulated samples' velocity is
    /// decomposed against: `scene` (the task's path, as the paper) or
    /// `heading` (the last 0.25 s of motion, as `intent eval --reference
    /// heading` reads a recording without a scene; with `--context none`
    /// a model for recordings without a scene). The model file does not
    /// record it: evaluate and replay such a model with `--reference
    /// heading`.
    #[arg(
        long,
        value_enum,
        value_name = "scene|heading",
        conflicts_with = "logs"
    )]
    pub reference: Option<ReferenceArg>,
    /// With --population: how many subjects are drawn.
    #[arg(long, value_name = "N", default_value_t = POPULATION_TRAINING_SUBJECTS,
          requires = "population", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub subjects: usize,
    /// The model file's settings.
    #[command(flatten)]
    pub recipe: RecipeArgs,
    /// Scene file: the scene simulated with --sim, and the reference scene
    /// for recordings (default: the paper's scene with --sim; a log's own
    /// scene); `{stem}` stands for each recording's file stem.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<String>,
    /// Topic of MCAP logs to read (default: chosen as `replay` does).
    #[arg(long, value_name = "T", conflicts_with = "sim")]
    pub topic: Option<String>,
    /// How recordings are read.
    #[command(flatten)]
    pub recording: common::RecordingArgs,
    /// Where labels come from.
    #[command(flatten)]
    pub labels: common::LabelArgs,
    /// Where to write the model (JSON; written atomically; not one of the
    /// recordings or the --scene file).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

/// The deployed-system settings the arguments ask for.
pub fn settings(args: &Args) -> DeploySettings {
    let mut s = args.recipe.settings();
    s.unassisted_trials = args.unassisted_trials;
    s.assisted_trials = args.assisted_trials;
    if let Some(r) = args.reference {
        s.reference = match r {
            ReferenceArg::Scene => SampleReference::Scene,
            ReferenceArg::Heading => SampleReference::Heading,
        };
    }
    s
}

impl RecipeArgs {
    /// The deployed-system settings of the recipe.
    pub fn settings(&self) -> DeploySettings {
        let args = self;
        let mut s = defaults();
        let window = usize::from(args.window);
        let r = &mut s.train.recognizer;
        r.window = window;
        r.min_frames = window;
        r.hysteresis_s = args.hysteresis;
        // An unsupported framing keeps the default here; `checked` refuses it.
        if let Ok(f) = self.framing(r.framing.window()) {
            r.framing = f;
        }
        r.features = match args.features {
            FeatureArg::Power => Features::Power,
            FeatureArg::LogPower => Features::LogPower {
                floor: args.log_floor,
            },
        };
        s.train.codebook_size = usize::from(args.codebook);
        s.train.n_states = usize::from(args.states);
        s.windows_per_class = args.windows_per_class;
        s.window_labels = match args.window_labels {
            WindowLabelsArg::Pure => WindowLabels::Pure,
            WindowLabelsArg::Last => WindowLabels::Last,
        };
        let gate = match defaults().context {
            DeployedContext::FieldGate(p) | DeployedContext::LearnedAndGate(p) => p,
            _ => ContextPrior::default(),
        };
        s.context = match args.context {
            ContextArg::None => DeployedContext::None,
            ContextArg::Gate => DeployedContext::FieldGate(gate),
            ContextArg::Learned => DeployedContext::Learned,
            ContextArg::LearnedAndGate => DeployedContext::LearnedAndGate(gate),
        };
        let a: &mut ArbiterConfig = &mut s.assistance;
        a.fixture_stiffness = args.fixture_stiffness;
        a.target_field.stiffness = args.target_stiffness;
        a.target_field.margin = args.target_margin;
        a.target_field.core_radius = args.target_core;
        a.obstacle_field.stiffness = args.obstacle_stiffness;
        a.obstacle_field.margin = args.obstacle_margin;
        a.obstacle_field.core_radius = args.obstacle_core;
        a.blend_time = args.blend_time;
        a.damping = args.damping;
        a.stopping_damping = args.stopping_damping;
        a.force_limit = args.force_limit;
        a.rate_limit = args.rate_limit;
        if let Some(false_rejection) = args.unknown_rate {
            s.unknown = Some(UnknownCalibration {
                statistic: match args.unknown_statistic {
                    None => DEFAULT_UNKNOWN.statistic,
                    Some(UnknownStatisticArg::BestLogLikelihoodPerFrame) => {
                        UnknownStatistic::BestLogLikelihoodPerFrame
                    }
                    Some(UnknownStatisticArg::PosteriorMargin) => UnknownStatistic::PosteriorMargin,
                    Some(UnknownStatisticArg::PosteriorCertainty) => {
                        UnknownStatistic::PosteriorCertainty
                    }
                    Some(UnknownStatisticArg::GoalProgress) => UnknownStatistic::GoalProgress,
                },
                false_rejection,
            });
        }
        s.still = args.still.then_some(DEFAULT_STILL);
        s
    }

    /// The PSD framing of `--frame-len` and `--hop` with `window`'s taper.
    fn framing(&self, window: WindowKind) -> Result<FrameConfig, intent::core::Error> {
        FrameConfig::new(usize::from(self.frame_len), usize::from(self.hop), window)
    }

    /// Checks the settings before any work.
    pub fn checked(&self) -> Result<DeploySettings> {
        self.framing(WindowKind::default()).map_err(|e| {
            anyhow::anyhow!("--frame-len {} --hop {}: {e}", self.frame_len, self.hop)
        })?;
        let s = self.settings();
        s.assistance.validate().context("assistance settings")?;
        s.train
            .recognizer
            .validate()
            .context("recogniser settings")?;
        if let Some(rate) = self.unknown_rate {
            if !(0.0..1.0).contains(&rate) {
                anyhow::bail!("--unknown-rate {rate} is not a share in [0, 1)");
            }
        }
        Ok(s)
    }
}

/// The labelled recordings of `paths`, with their label source and scene
/// (`scene`: a file pattern with `{stem}`), for `train` and `eval`.
pub fn inputs(
    paths: &[PathBuf],
    scene: Option<&str>,
    labels: &common::LabelArgs,
    classes: &[String],
) -> Result<Vec<Input>> {
    paths
        .iter()
        .map(|p| {
            Ok(Input {
                path: p.clone(),
                labels: labels.source(p, classes)?,
                scene: common::scene_for(scene, p)?,
            })
        })
        .collect()
}

/// How recordings are walked, from the shared flags.
pub fn walk_options(
    recording: &common::RecordingArgs,
    topic: Option<&str>,
    rate_hz: f64,
) -> Result<WalkOptions> {
    Ok(WalkOptions {
        recording: recording.options(rate_hz)?,
        topic: topic.map(str::to_string),
        mcap_scale: match recording.units {
            common::LengthArg::Px => 1.0,
            _ => recording.mcap_scale()?,
        },
        ..WalkOptions::default()
    })
}

/// A model from labelled recordings, with the settings' context and assistance.
fn train_on_logs(
    args: &Args,
    settings: &DeploySettings,
    warned: &mut bool,
) -> Result<(IntentModel, TrainInfo)> {
    let paths = common::expand_globs(&args.logs)?;
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let inputs = inputs(&paths, args.scene.as_deref(), &args.labels, &classes)?;
    let o = walk_options(
        &args.recording,
        args.topic.as_deref(),
        settings.train.recognizer.sample_rate_hz,
    )?;
    let spinner = common::spinner("training");
    let trained = train_on_recordings(&inputs, settings, &o, args.recipe.seed, &mut |w| {
        eprintln!("intent: warning: {w}");
        *warned = true;
    });
    spinner.finish_and_clear();
    trained.map_err(|e| anyhow::anyhow!("{e}"))
}

/// The deployed model trained on simulated trials in the scene (the
/// paper's by default): the model, its windows and where they came from.
fn train_in_simulation(
    args: &Args,
    settings: &DeploySettings,
    file_scene: Option<Scene>,
) -> Result<(IntentModel, usize, String)> {
    let scene = file_scene.unwrap_or_else(Scene::paper_default);
    let seed = args.recipe.seed;
    let mut config = ExperimentConfig {
        seed,
        scene,
        ..ExperimentConfig::default()
    };
    // The trials give the recogniser the samples the settings train on.
    settings.carry_samples(&mut config.trial);
    let mut who = String::new();
    if let Some(name) = &args.population {
        config.subjects = common::population_arg(name)?.draw(seed, args.subjects)?;
        who = format!(
            " of {} subjects drawn from population {name}",
            args.subjects
        );
    }
    let env = config.pool_env();
    let bar = common::bar(
        (settings.unassisted_trials + settings.assisted_trials) as u64,
        "simulating",
    );
    let deployed = deploy::train_deployed(settings, &env, &|p| {
        if let Progress::Advance(n) = p {
            bar.inc(n);
        }
    })?;
    bar.finish_and_clear();
    let n: usize = deployed.windows_per_class.iter().sum();
    let source = format!(
        "{} unassisted and {} oracle-assisted simulated trials{who} (seed {seed})",
        settings.unassisted_trials, settings.assisted_trials
    );
    Ok((deployed.model, n, source))
}

/// The model trained on the recordings: the model, its windows and where
/// they came from.
fn train_on_recordings_of(
    args: &Args,
    settings: &DeploySettings,
    warned: &mut bool,
) -> Result<(IntentModel, usize, String)> {
    let (model, info) = train_on_logs(args, settings, warned)?;
    let held_out: usize = info.held_out.iter().sum();
    let calibration = if model.recognizer.unknown.is_some() {
        format!(" ({held_out} windows beyond --windows-per-class held out to calibrate the unknown rule)")
    } else {
        String::new()
    };
    let recordings = common::expand_globs(&args.logs)?.len();
    Ok((
        model,
        info.windows,
        format!("{recordings} recordings{calibration}"),
    ))
}

/// The text report of the model trained on `n_windows` windows from
/// `source`.
fn report_text(
    args: &Args,
    settings: &DeploySettings,
    model: &IntentModel,
    system: &System,
    (n_windows, source): (usize, &str),
) -> String {
    let mut o = String::new();
    let recognizer = model.recognizer;
    say!(
        o,
        "trained on {n_windows} windows of {} samples ({} frames) from {source}",
        recognizer.window_samples(),
        recognizer.window,
    );
    if let Some(info) = model.training.as_ref() {
        for (c, name) in model.classes.iter().enumerate() {
            say!(
                o,
                "  {name:<10} {:>5} windows, prior {:.3}, Baum-Welch {} iterations{}",
                info.windows_per_class.get(c).copied().unwrap_or(0),
                model.priors.get(c).copied().unwrap_or(0.0),
                info.iterations.get(c).copied().unwrap_or(0),
                if info.converged.get(c).copied().unwrap_or(false) {
                    " (converged)"
                } else {
                    " (stopped at the iteration limit)"
                }
            );
        }
        say!(
            o,
            "  codebooks: {} codewords of {} bins, distortion {:?}",
            settings.train.codebook_size,
            recognizer.framing.n_bins(),
            info.codebook_distortion
        );
    }
    say!(
        o,
        "  features {:?}, hysteresis {} s, context {}, assistance: fixture {} N/m, target field {} N/m, obstacle field {} N/m, blend {} s",
        recognizer.features,
        recognizer.hysteresis_s,
        match (&model.context.gate, &model.context.learned) {
            (None, None) => "none (velocity alone)",
            (Some(_), None) => "field gate",
            (None, Some(_)) => "learned table",
            (Some(_), Some(_)) => "learned table + field gate",
        },
        system.arbiter.fixture_stiffness,
        system.arbiter.target_field.stiffness,
        system.arbiter.obstacle_field.stiffness,
        system.arbiter.blend_time,
    );
    if let Some(rule) = recognizer.unknown {
        say!(
            o,
            "  unknown: a window whose {} is below {} (calibrated to reject {} of held-out known windows)",
            intent::replay::statistic_name(rule.statistic),
            rule.threshold,
            settings.unknown.map_or(f64::NAN, |c| c.false_rejection)
        );
    }
    say!(
        o,
        "model:  {} (format {} version {})",
        args.out.display(),
        model.format,
        model.version
    );
    o
}

/// Runs `intent train`.
pub fn run(args: &Args) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &Path)> = args
        .logs
        .iter()
        .map(|p| ("a training log", p.as_path()))
        .collect();
    if let Some(p) = &args.scene {
        inputs.push(("the --scene file", Path::new(p)));
    }
    common::refuse_overwriting(&[("--out", &args.out)], &inputs)?;
    args.recipe.checked()?;
    let settings = settings(args);
    let file_scene = match (&args.scene, args.sim) {
        (Some(p), true) => Some(common::load_scene(Path::new(p))?),
        _ => None,
    };
    let mut warned = false;
    let (model, n_windows, source) = if args.sim {
        train_in_simulation(args, &settings, file_scene.clone())?
    } else {
        train_on_recordings_of(args, &settings, &mut warned)?
    };
    // The check: the file describes a system the one constructor builds.
    let check_scene = file_scene.unwrap_or_else(Scene::paper_default);
    let system = System::from_model(&model, Some(&check_scene))?;
    // The error names the file (atomic write: nothing is left behind).
    model.save(&args.out).context("cannot write the model")?;
    let o = report_text(args, &settings, &model, &system, (n_windows, &source));
    common::emit(&o)?;
    Ok(Outcome::from_warnings(warned))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command};

    /// `intent train --sim` with no other flag trains the deployed system of
    /// `intent demo` ([`DeploySettings::default`]).
    #[test]
    fn default_arguments_are_the_deployed_settings() {
        let cli = Cli::try_parse_from(["intent", "train", "--sim", "--out", "m.json"]).unwrap();
        let Command::Train(args) = cli.command else {
            panic!("not train");
        };
        assert_eq!(settings(&args), DeploySettings::default());
        assert_eq!(args.recipe.seed, 0);
        assert!(args.scene.is_none());
    }
}
