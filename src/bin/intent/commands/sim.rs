//! `intent sim`: one closed-loop trial of the simulator, recorded to MCAP
//! (all channels of `intent_sim::record` plus the task channel), and its
//! metrics on stdout.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use intent::sim::assisted::{IntentAssistance, ObserveOnly};
use intent::sim::model::IntentModel;
use intent::sim::operator::Subject;
use intent::sim::record;
use intent::sim::record::TrialLog;
use intent::sim::scene::Scene;
use intent::sim::system::System;
use intent::sim::to_log;
use intent::sim::trial::{run_trial, TrialConfig, TrialResult};

use super::common::{self, say};
use super::Outcome;

/// How the trial is assisted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Assist {
    /// No assistance force; the model's recogniser still runs and is recorded.
    Off,
    /// The model's whole system: its recogniser (with its scene context)
    /// decides, its arbiter (the model's assistance settings) pushes. With the
    /// demo's model.json this is the demo's assisted condition.
    On,
    /// The operator's ground-truth intent chooses the model's assistance law
    /// (perfect recognition, the demo's oracle condition); the recogniser
    /// still runs and is recorded.
    Oracle,
}

/// Arguments of `intent sim`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (JSON, format in intent_sim::scene); default: the paper's scene.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Synthetic subject, 1 to 4 (the paper's four subjects).
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u8).range(1..=4))]
    pub subject: u8,
    /// Assistance: off, on (the model's recogniser, context and arbiter) or
    /// oracle (true intent to the model's arbiter).
    #[arg(long, value_enum, default_value_t = Assist::On)]
    pub assist: Assist,
    /// Seed of the operator's noise (the rest of the trial is deterministic);
    /// `summary.json` of `intent demo` lists each assistance trial's seed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// Model file (`demo-out/model.json` of `intent demo`, or `intent
    /// train`); default: the built-in model, the deployed system of the
    /// default demo for seed 0.
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
    /// Where to write the trial log (MCAP; written atomically; not the
    /// --scene or --model file).
    #[arg(long, value_name = "TRIAL.mcap")]
    pub out: PathBuf,
}

/// The model must take the simulator's sample rate and have the classes a
/// trial log records.
fn check_model(model: &IntentModel, trial_rate: f64) -> Result<()> {
    let model_rate = model.recognizer.sample_rate_hz;
    if (trial_rate - model_rate).abs() > 1e-9 * trial_rate {
        bail!("the model expects {model_rate} Hz samples, the simulator gives {trial_rate} Hz");
    }
    if model.classes.len() != record::CLASSES {
        bail!(
            "the model has {} classes; a trial log records {}",
            model.classes.len(),
            record::CLASSES
        );
    }
    Ok(())
}

/// The text report of the trial: its metrics, the recogniser's agreement
/// with the true intent, and where the log was written.
fn report_text(
    args: &Args,
    (subject, model_name, context): (&Subject, &str, &str),
    result: &TrialResult,
    log: &TrialLog,
    trial_rate: f64,
) -> String {
    let m = &result.metrics;
    let labelled = log.samples.iter().filter(|s| s.decision.is_some()).count();
    let correct = log
        .samples
        .iter()
        .filter(|s| s.decision == Some(usize::from(s.label)))
        .count();
    let mut o = String::new();
    say!(
        o,
        "trial:            {}, seed {}, assistance {:?}, decision from {context}",
        subject.name,
        args.seed,
        args.assist,
    );
    say!(o, "model:            {model_name}");
    say!(o, "completed:        {}", m.completed);
    say!(o, "execution time:   {:.3} s", m.execution_time);
    say!(o, "path error:       {:.2} mm", m.path_error * 1e3);
    say!(
        o,
        "assistance force: peak {:.3} N, RMS {:.3} N",
        m.peak_assistance_force,
        m.rms_assistance_force
    );
    say!(
        o,
        "contacts:         {} ({} ms in contact)",
        m.contacts,
        m.contact_steps
    );
    say!(o, "goal entries:     {}", m.goal_entries);
    say!(o, "trace digest:     {}", result.trace.digest_hex());
    if labelled > 0 {
        say!(
            o,
            "recognition:      {:.1} % of {labelled} decided samples match the true intent",
            100.0 * correct as f64 / labelled as f64
        );
    }
    say!(
        o,
        "log:              {} ({} samples at {trial_rate} Hz)",
        args.out.display(),
        log.samples.len()
    );
    o
}

/// Runs `intent sim`.
pub fn run(args: &Args) -> Result<Outcome> {
    let mut inputs = Vec::new();
    if let Some(p) = &args.scene {
        inputs.push(("the --scene file", p.as_path()));
    }
    if let Some(p) = &args.model {
        inputs.push(("the --model file", p.as_path()));
    }
    common::refuse_overwriting(&[("--out", &args.out)], &inputs)?;
    let scene = match &args.scene {
        Some(p) => common::load_scene(p)?,
        None => Scene::paper_default(),
    };
    let (model, model_name) = common::load_model(args.model.as_deref())?;
    // The experiment's trial settings, with the per-step trace recorded.
    let config = TrialConfig {
        oracle_labels: args.assist == Assist::Oracle,
        record_steps: true,
        ..TrialConfig::default()
    };
    let trial_rate = 1.0 / (config.device.dt * config.sample_every as f64);
    check_model(&model, trial_rate)?;
    let subjects = Subject::paper_subjects();
    let subject = &subjects[usize::from(args.subject - 1)];
    let spinner = common::spinner("simulating");
    let system = System::from_model(&model, Some(&scene))?;
    let context = if system.context.is_some() {
        "the model's scene context"
    } else {
        "velocity alone"
    };
    let (result, recognition) = model.with_views(|rm| -> Result<_> {
        let assistance = IntentAssistance::new(rm, system, &scene)?;
        Ok(if args.assist == Assist::Off {
            let mut a = ObserveOnly(assistance);
            let r = run_trial(&scene, subject, &mut a, &config, args.seed)?;
            (r, a.0.log)
        } else {
            let mut a = assistance;
            let r = run_trial(&scene, subject, &mut a, &config, args.seed)?;
            (r, a.log)
        })
    })??;
    spinner.finish_and_clear();
    let log = to_log::trial_log(
        &scene,
        &result.trace,
        Some(&recognition),
        config.sample_every,
    )?;
    let task = to_log::task_samples(&result.trace);
    // The error names the file (atomic write: nothing is left behind).
    record::write_trial_file_with_task(&args.out, &log, &task)
        .context("cannot write the trial log")?;

    let o = report_text(
        args,
        (subject, &model_name, context),
        &result,
        &log,
        trial_rate,
    );
    common::emit(&o)?;
    Ok(Outcome::Success)
}
