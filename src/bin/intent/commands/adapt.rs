//! `intent adapt --model M.json RECORDING... --out M2.json`: a trained
//! model adapted to one person from a few of their recordings, by MAP
//! re-estimation of every class model's emissions with the model itself
//! as the prior (`intent_sim::adapt`, docs/recordings.md "Adapting to a
//! person"): labelled windows (an MCAP log's labels, `--labels`,
//! `--label-from-scene`) count for their class; with `--unlabelled` every
//! window counts for every class by its class posterior (soft EM).
//! Writes the adapted model file atomically; with no window, or
//! `--prior-weight inf`, the model unchanged.
//!
//! Exit codes: 0 ok, 1 error (nothing is written), 2 usage, 3 finished
//! with warnings.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use intent::recordings::adapt::{adapt_on_recordings, AdaptReport};
use intent::recordings::Format;
use intent::replay::ReferenceMode;
use intent::sim::adapt::{AdaptSettings, DEFAULT_ITERATIONS, DEFAULT_PRIOR_WEIGHT};
use intent::sim::model::IntentModel;

use super::common::{self, say};
use super::replay::ReferenceArg;
use super::train::{inputs, walk_options};
use super::Outcome;

/// Arguments of `intent adapt`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The person's recordings (CSV by the extension, else MCAP); glob
    /// patterns are expanded.
    #[arg(value_name = "RECORDING", required = true)]
    pub recordings: Vec<PathBuf>,
    /// The model to adapt (default: the built-in model).
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
    /// The adaptation's settings.
    #[command(flatten)]
    pub adapt: AdaptArgs,
    /// Adapt without labels: every window counts for every class, weighted
    /// by its class posterior under the model (soft EM); labels of the
    /// recordings are ignored.
    #[arg(long, conflicts_with_all = ["labels", "label_from_scene"])]
    pub unlabelled: bool,
    /// Scene file; `{stem}` stands for each recording's file stem
    /// (default: an MCAP log's own scene).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<String>,
    /// Topic of MCAP logs (default: chosen as `replay` does).
    #[arg(long, value_name = "T")]
    pub topic: Option<String>,
    /// Reference direction (default: scene when there is one, else heading).
    #[arg(long, value_enum, value_name = "scene|heading")]
    pub reference: Option<ReferenceArg>,
    /// How recordings are read.
    #[command(flatten)]
    pub recording: common::RecordingArgs,
    /// Where labels come from (default: an MCAP log's intent.Label channel).
    #[command(flatten)]
    pub labels: common::LabelArgs,
    /// Where to write the adapted model (JSON; written atomically; not one
    /// of the inputs).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

/// The adaptation's settings (shared by `adapt` and `eval --adapt-first`).
#[derive(Debug, Clone, clap::Args)]
pub struct AdaptArgs {
    /// τ: the model's weight against the person's data, in frames of
    /// evidence per state (> 0; `inf` keeps the model as it is).
    #[arg(long, value_name = "FRAMES", default_value_t = DEFAULT_PRIOR_WEIGHT)]
    pub prior_weight: f64,
    /// MAP-EM iterations (1: one E-step under the given model).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_ITERATIONS,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=100))]
    pub adapt_iterations: usize,
}

impl AdaptArgs {
    /// The settings, checked.
    pub fn checked(&self) -> Result<AdaptSettings> {
        let s = AdaptSettings {
            prior_weight: self.prior_weight,
            iterations: self.adapt_iterations,
        };
        s.validate()
            .map_err(|e| anyhow::anyhow!("--prior-weight: {e}"))?;
        Ok(s)
    }
}

/// Largest change of an emission probability of class `c`.
fn largest_change(before: &IntentModel, after: &IntentModel, c: usize) -> f64 {
    before.hmms[c]
        .emission
        .iter()
        .zip(&after.hmms[c].emission)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Labelled adaptation of a CSV recording needs a label source.
fn check_labelled(args: &Args, paths: &[PathBuf]) -> Result<()> {
    if args.unlabelled || args.labels.labels.is_some() || args.labels.label_from_scene {
        return Ok(());
    }
    if let Some(csv) = paths.iter().find(|p| Format::of(p) == Format::Csv) {
        bail!(
            "{}: a CSV recording has no labels: give --labels FILE or --label-from-scene, \
             or adapt without labels (--unlabelled)",
            csv.display()
        );
    }
    Ok(())
}

/// The text report: what was adapted on, per class how much, and where
/// the model was written.
fn report_text(
    args: &Args,
    (model, model_name): (&IntentModel, &str),
    adapted: &IntentModel,
    report: &AdaptReport,
    settings: &AdaptSettings,
) -> String {
    let mut out = String::new();
    say!(out, "model:      {model_name}");
    say!(
        out,
        "adapted on: {} windows of {} samples from {} recordings ({}), prior weight {} frames, {} iteration{}",
        report.windows(),
        model.recognizer.window_samples(),
        report.recordings,
        if report.labelled {
            "labelled: each for its class"
        } else {
            "unlabelled: soft EM over the class posteriors"
        },
        settings.prior_weight,
        settings.iterations,
        if settings.iterations == 1 { "" } else { "s" },
    );
    match &report.record {
        Some(record) => {
            say!(
                out,
                "  {:<10} {:>9} {:>9} {:>14}",
                "class",
                "windows",
                "frames",
                "largest |Δb|"
            );
            for (c, name) in model.classes.iter().enumerate() {
                say!(
                    out,
                    "  {name:<10} {:>9.1} {:>9.1} {:>14.4}",
                    record.windows_per_class.get(c).copied().unwrap_or(0.0),
                    record.frames_per_class.get(c).copied().unwrap_or(0.0),
                    largest_change(model, adapted, c)
                );
            }
        }
        None => say!(out, "  unchanged (no window, or an infinite prior weight)"),
    }
    say!(
        out,
        "written:    {} (format {} version {})",
        args.out.display(),
        adapted.format,
        adapted.version
    );
    out
}

/// Runs `intent adapt`.
pub fn run(args: &Args) -> Result<Outcome> {
    let paths = common::expand_globs(&args.recordings)?;
    let mut reads: Vec<(&str, &Path)> =
        paths.iter().map(|p| ("a recording", p.as_path())).collect();
    if let Some(m) = &args.model {
        reads.push(("the --model file", m.as_path()));
    }
    if let Some(s) = &args.scene {
        reads.push(("the --scene file", Path::new(s)));
    }
    common::refuse_overwriting(&[("--out", &args.out)], &reads)?;
    let settings = args.adapt.checked()?;
    let (model, model_name) = common::load_model(args.model.as_deref())?;
    let mut o = walk_options(
        &args.recording,
        args.topic.as_deref(),
        model.recognizer.sample_rate_hz,
    )?;
    o.reference = args.reference.map(|r| match r {
        ReferenceArg::Scene => ReferenceMode::Scene,
        ReferenceArg::Heading => ReferenceMode::Heading,
    });
    let inputs = inputs(&paths, args.scene.as_deref(), &args.labels, &model.classes)?;
    check_labelled(args, &paths)?;
    let mut warnings = Vec::new();
    let spinner = common::spinner("adapting");
    let adapted = adapt_on_recordings(&model, &inputs, &o, &settings, args.unlabelled, &mut |w| {
        warnings.push(w)
    });
    spinner.finish_and_clear();
    let (adapted, report) = adapted.map_err(|e| anyhow::anyhow!("{e}"))?;
    if report.windows() == 0 {
        warnings.push("no window to adapt on: the model is written unchanged".into());
    }
    // The error names the file (atomic write: nothing is left behind).
    adapted.save(&args.out).context("cannot write the model")?;
    let out = report_text(args, (&model, &model_name), &adapted, &report, &settings);
    common::emit(&out)?;
    for w in &warnings {
        eprintln!("intent: warning: {w}");
    }
    Ok(Outcome::from_warnings(!warnings.is_empty()))
}
