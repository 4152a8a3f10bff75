//! `intent demo [--out DIR] [--seed N | --seeds A..B] [--quick] [--paper]
//! [--scene FILE | --random-scenes N [--scene-seed S]] [--new-subjects N] [--population NAME|FILE]
//! [--ablation]`: the paper's whole
//! experiment in simulation (recognition tables, online accuracy and
//! latency, assistance trials, window-length curve), printed beside the
//! paper's numbers, with `summary.json`, the figures (PNG and SVG) and two
//! MCAP trial logs written into DIR.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use intent::sim::experiment::{self, ExperimentConfig, ExperimentOptions, Progress, Stage};
use intent::sim::scene::{GoalOrder, Scene, Units};
use intent::sim::to_log;
use intent::sim::{plots, record};

use super::Outcome;

/// Arguments of `intent demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder for summary.json, the figures and the MCAP logs (created if missing).
    #[arg(long, value_name = "DIR", default_value = "demo-out")]
    pub out: PathBuf,
    /// Experiment seed: the same seed gives the same numbers. Seeds 0-19
    /// are the tuning seeds, 1000-1019 the evaluation seeds (README).
    #[arg(long, value_name = "N", default_value_t = 0, conflicts_with = "seeds")]
    pub seed: u64,
    /// A range of seeds, both ends included (e.g. 1000..1019, the evaluation
    /// seeds): one experiment per seed, each seed's summary.json and
    /// model.json in DIR/seed-<N>/, and one summary.json in DIR with a row
    /// per seed and the range, mean and 95 % interval of every figure.
    #[arg(long, value_name = "A..B", value_parser = parse_seed_range)]
    pub seeds: Option<(u64, u64)>,
    /// A small run for smoke tests (a few seconds): smaller training and
    /// test sets than the paper's, numbers only indicative.
    #[arg(long)]
    pub quick: bool,
    /// The paper's own system in the loop instead of ours: raw PSD, the
    /// table's HMMs (W = 10 frames) deployed as they are, velocity alone,
    /// no hysteresis, the paper's 20 N/m fields switched instantly
    /// (ExperimentConfig::paper). Same trials and seeds as without it.
    #[arg(long)]
    pub paper: bool,
    /// Run on this scene (JSON, the format of docs/model.md's scene
    /// section, as `intent sim --scene`) instead of the paper's. The table's
    /// W adapts to it (the longest of 10, 8, 6, 4 frames with enough
    /// windows); a class that cannot occur in it (avoiding, when no obstacle
    /// blocks the path) is left out and never decided.
    #[arg(long, value_name = "FILE", conflicts_with = "random_scenes")]
    pub scene: Option<PathBuf>,
    /// Run on N random scenes (2-4 targets, 0-3 obstacles, from the
    /// documented ranges of intent_sim::random_scene): scene k has scene
    /// seed S+k and experiment seed S+k. Writes DIR/scene-<seed>/ with
    /// scene.json, summary.json and model.json, and one summary in DIR.
    #[arg(long, value_name = "N", conflicts_with = "seeds")]
    pub random_scenes: Option<u64>,
    /// First scene seed of --random-scenes (0-19 tune, 1000-1019 evaluate).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1000,
        requires = "random_scenes"
    )]
    pub scene_seed: u64,
    /// Train on the four paper subjects, then run the held-out trials and
    /// the assistance trials with N new subjects drawn from the documented
    /// population (intent_sim::population) with the experiment seed.
    #[arg(long, value_name = "N")]
    pub new_subjects: Option<usize>,
    /// The population --new-subjects are drawn from: `default` (ranges
    /// around the four paper subjects), `people` (fitted to the mousetrap
    /// tuning people) or a population file (JSON, as
    /// intent_assist.population()); without --new-subjects, 20 of them
    /// (intent_sim::experiment::POPULATION_SUBJECTS).
    #[arg(long, value_name = "NAME|FILE")]
    pub population: Option<String>,
    /// Also run the ablation table: each difference from the paper switched
    /// back alone (context table, field gate, log power, W, hysteresis,
    /// blend, field stiffness, assisted training), one experiment each
    /// (about nine times the default run), written to DIR/ablation.json.
    #[arg(long, conflicts_with_all = ["seeds", "random_scenes"])]
    pub ablation: bool,
    /// Instead of the experiment, measure candidate `unknown` rules (each
    /// statistic at false-rejection targets of 1, 2, 5 and 10 %) on the
    /// seed or the --seeds range (meant for the tuning seeds 0-19): the
    /// deployed model trained once per seed, 48 held-out trials, 2
    /// other-motion trials per kind and subject, 10 assistance trials per
    /// subject. Writes DIR/unknown_tuning.json and prints the table.
    #[arg(long, conflicts_with_all = ["random_scenes", "ablation", "paper"])]
    pub unknown_tuning: bool,
    /// Override a setting of the deployed system (recogniser, training,
    /// scene context, assistance) by its field path in the settings JSON,
    /// e.g. `--set assistance.fixture_stiffness=300` (N/m) or `--set
    /// context=learned`; VALUE is JSON, a bare word a string; repeatable.
    /// Applies to every run (--seeds, --random-scenes). Paths and units:
    /// docs/study.md ("Deploy settings").
    #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_override)]
    pub set: Vec<(String, serde_json::Value)>,
}

/// Progress display: one bar per stage on a terminal, one line per stage otherwise.
pub(super) struct Bars {
    terminal: bool,
    current: Mutex<Option<ProgressBar>>,
}

impl Bars {
    /// Creates the output folder and the progress display.
    pub(super) fn start(out: &Path) -> Result<Self> {
        std::fs::create_dir_all(out)
            .with_context(|| format!("cannot create output folder {}", out.display()))?;
        Ok(Self {
            terminal: std::io::stderr().is_terminal(),
            current: Mutex::new(None),
        })
    }

    pub(super) fn report(&self, p: Progress) {
        let Ok(mut current) = self.current.lock() else {
            return;
        };
        match p {
            Progress::Begin { stage, total } => {
                if let Some(bar) = current.take() {
                    bar.finish();
                }
                if self.terminal {
                    let bar = ProgressBar::new(total);
                    if let Ok(style) =
                        ProgressStyle::with_template("{msg:40} {bar:30} {pos}/{len} {elapsed}")
                    {
                        bar.set_style(style);
                    }
                    bar.set_message(stage_name(stage));
                    *current = Some(bar);
                } else {
                    eprintln!("intent demo: {}", stage_name(stage));
                }
            }
            Progress::Grow { total } => {
                if let Some(bar) = current.as_ref() {
                    bar.set_length(total);
                }
            }
            Progress::Advance(n) => {
                if let Some(bar) = current.as_ref() {
                    bar.inc(n);
                }
            }
            Progress::End => {
                if let Some(bar) = current.take() {
                    bar.finish();
                }
            }
        }
    }
}

fn stage_name(stage: Stage) -> &'static str {
    stage.name()
}

/// `A..B` (both included, A ≤ B) or a single seed.
fn parse_seed_range(text: &str) -> Result<(u64, u64), String> {
    let parse = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|e| format!("{s:?} is not a seed: {e}"))
    };
    let (a, b) = match text.split_once("..") {
        Some((a, b)) => (parse(a)?, parse(b.trim_start_matches('='))?),
        None => (parse(text)?, parse(text)?),
    };
    if a > b {
        return Err(format!(
            "the range {a}..{b} is empty (write the smaller seed first)"
        ));
    }
    Ok((a, b))
}

/// `PATH=VALUE` of `--set`: VALUE as JSON, else as a string.
fn parse_override(text: &str) -> Result<(String, serde_json::Value), String> {
    let (path, value) = text
        .split_once('=')
        .ok_or_else(|| format!("{text:?} is not PATH=VALUE"))?;
    let value = serde_json::from_str(value.trim())
        .unwrap_or_else(|_| serde_json::Value::String(value.trim().to_string()));
    Ok((path.trim().to_string(), value))
}

/// The experiment of `seed` (and of the random scene of `random_scene`)
/// with the flags' settings.
fn config_for(args: &Args, seed: u64, random_scene: Option<u64>) -> Result<ExperimentConfig> {
    let scene = match &args.scene {
        Some(path) => Some(
            Scene::from_json_file(path)
                .with_context(|| format!("cannot read scene {}", path.display()))?,
        ),
        None => None,
    };
    let options = ExperimentOptions {
        seed,
        quick: args.quick,
        paper: args.paper,
        scene,
        random_scene,
        new_subjects: args.new_subjects.unwrap_or(0),
        population: args
            .population
            .as_deref()
            .map(super::common::population_arg)
            .transpose()?,
        deploy: (!args.set.is_empty())
            .then(|| serde_json::Value::Object(args.set.iter().cloned().collect())),
    };
    Ok(options.config()?)
}

/// One experiment of a sweep: the folder it writes into and its settings.
struct Run {
    dir: String,
    config: ExperimentConfig,
}

/// A sweep: every run's summary.json, model.json (and scene.json for
/// random scenes) in DIR/<run>/, one summary with a row per run in DIR.
fn run_sweep(args: &Args, runs: Vec<Run>) -> Result<Outcome> {
    let bars = Bars::start(&args.out)?;
    let started = Instant::now();
    let total = runs.len();
    let mut summaries = Vec::new();
    for run in runs {
        let done = summaries.len();
        let eta = if done > 0 {
            let per = started.elapsed().as_secs_f64() / done as f64;
            format!(", about {:.0} s left", per * (total - done) as f64)
        } else {
            String::new()
        };
        eprintln!("intent demo: {} ({} of {total}{eta})", run.dir, done + 1);
        let output = experiment::run_experiment(&run.config, &|p| bars.report(p))?;
        let dir = args.out.join(&run.dir);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
        write_file(
            &dir.join("summary.json"),
            &(output.summary.to_json() + "\n"),
        )?;
        if args.random_scenes.is_some() {
            let scene = run.config.scene.to_json_string(Units::Millimetres);
            write_file(&dir.join("scene.json"), &(scene + "\n"))?;
        }
        let model = dir.join("model.json");
        output
            .model
            .save(&model)
            .with_context(|| format!("cannot write {}", model.display()))?;
        summaries.push(output.summary);
    }
    let all = experiment::SeedsSummary::of(&summaries);
    println!("{}", all.report());
    let path = args.out.join("summary.json");
    write_file(&path, &(all.to_json() + "\n"))?;
    println!(
        "\n{} experiments took {:.1} s. Summary: {} (each run's files in {}/<run>/)",
        summaries.len(),
        started.elapsed().as_secs_f64(),
        path.display(),
        args.out.display()
    );
    Ok(Outcome::Success)
}

pub(super) fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// `--seeds A..B`: one run per seed.
fn seed_runs(args: &Args, first: u64, last: u64) -> Result<Vec<Run>> {
    (first..=last)
        .map(|seed| {
            Ok(Run {
                dir: format!("seed-{seed}"),
                config: config_for(args, seed, None)?,
            })
        })
        .collect()
}

/// `--random-scenes N`: scene and experiment seed S+k for run k.
fn scene_runs(args: &Args, n: u64) -> Result<Vec<Run>> {
    (args.scene_seed..args.scene_seed.saturating_add(n))
        .map(|seed| {
            Ok(Run {
                dir: format!("scene-{seed}"),
                config: config_for(args, seed, Some(seed))?,
            })
        })
        .collect()
}

/// `--ablation`: the variants, one after the other, and their table.
fn run_ablation(args: &Args) -> Result<Outcome> {
    let bars = Bars::start(&args.out)?;
    let started = Instant::now();
    let variants = experiment::ablation::variants(&config_for(args, args.seed, None)?);
    let mut rows = Vec::new();
    for (k, variant) in variants.iter().enumerate() {
        eprintln!(
            "intent demo: ablation {} ({} of {})",
            variant.name,
            k + 1,
            variants.len()
        );
        let output = experiment::run_experiment(&variant.config, &|p| bars.report(p))?;
        rows.push(experiment::ablation::AblationRow::of(
            variant,
            &output.summary,
        ));
    }
    println!("{}", experiment::ablation::report(args.seed, &rows));
    let path = args.out.join("ablation.json");
    let json = serde_json::to_string_pretty(&rows).context("cannot encode the ablation")?;
    write_file(&path, &(json + "\n"))?;
    println!(
        "\nThe ablation took {:.1} s. Table: {}",
        started.elapsed().as_secs_f64(),
        path.display()
    );
    Ok(Outcome::Success)
}

/// `--unknown-tuning`: the candidate rules on every seed, and their table.
fn run_unknown_tuning(args: &Args) -> Result<Outcome> {
    let bars = Bars::start(&args.out)?;
    let started = Instant::now();
    let (first, last) = args.seeds.unwrap_or((args.seed, args.seed));
    let candidates = experiment::other::tuning_candidates();
    let mut rows = Vec::new();
    for seed in first..=last {
        eprintln!("intent demo: unknown-rule tuning, seed {seed}");
        let mut config = config_for(args, seed, None)?;
        config.other_trials = 2;
        config.assist_trials = 10;
        rows.extend(experiment::other::tune_unknown(
            &config,
            &candidates,
            48,
            &|p| bars.report(p),
        )?);
        let json = serde_json::to_string_pretty(&rows).context("cannot encode the tuning")?;
        write_file(&args.out.join("unknown_tuning.json"), &(json + "\n"))?;
    }
    println!("{}", experiment::other::tuning_report(&rows));
    println!(
        "\nThe tuning took {:.1} s. Rows: {}",
        started.elapsed().as_secs_f64(),
        args.out.join("unknown_tuning.json").display()
    );
    Ok(Outcome::Success)
}

/// Runs the demo.
pub fn run(args: &Args) -> Result<Outcome> {
    if args.unknown_tuning {
        return run_unknown_tuning(args);
    }
    if config_for(args, args.seed, None)?.scene.order == GoalOrder::Any {
        return super::choice::run(args, &|seed| config_for(args, seed, None));
    }
    if let Some((first, last)) = args.seeds {
        return run_sweep(args, seed_runs(args, first, last)?);
    }
    if let Some(n) = args.random_scenes {
        return run_sweep(args, scene_runs(args, n)?);
    }
    if args.ablation {
        return run_ablation(args);
    }
    let config = config_for(args, args.seed, None)?;
    let bars = Bars::start(&args.out)?;
    let started = Instant::now();
    let output = experiment::run_experiment(&config, &|p| bars.report(p))?;
    let elapsed = started.elapsed().as_secs_f64();

    println!("{}", experiment::report(&output.summary));
    let written = write_outputs(&args.out, &config, &output)?;
    println!(
        "\nExperiment took {elapsed:.1} s. Files in {}:",
        args.out.display()
    );
    for p in &written {
        println!("  {}", p.display());
    }
    Ok(Outcome::Success)
}

fn write_outputs(
    dir: &Path,
    config: &ExperimentConfig,
    output: &experiment::ExperimentOutput,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let summary = dir.join("summary.json");
    std::fs::write(&summary, output.summary.to_json() + "\n")
        .with_context(|| format!("cannot write {}", summary.display()))?;
    written.push(summary);
    written.extend(plots::write_experiment_figures(
        output,
        &config.scene,
        &config.trial,
        dir,
    )?);
    let model = dir.join("model.json");
    output
        .model
        .save(&model)
        .with_context(|| format!("cannot write {}", model.display()))?;
    written.push(model);
    let ex = &output.examples;
    for (name, trial, log) in [
        // The unassisted log carries what the recogniser would have decided
        // (run open-loop over the trial); no force was applied.
        ("trial_unassisted.mcap", &ex.unassisted, &ex.unassisted_log),
        ("trial_assisted.mcap", &ex.assisted, &ex.assisted_log),
    ] {
        let path = dir.join(name);
        let log = to_log::trial_log(
            &config.scene,
            &trial.trace,
            Some(log),
            config.trial.sample_every,
        )?;
        record::write_trial_file_with_task(&path, &log, &to_log::task_samples(&trial.trace))
            .with_context(|| format!("cannot write {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}
