//! `intent eval RECORDING...`: scores a model (`--model`, default the
//! built-in one), or a training recipe by leave-one-group-out
//! cross-validation (`--cv --group-by REGEX`), on labelled recordings:
//! per-class accuracy with 95 % bootstrap intervals, the confusion matrix,
//! decision latency and the time per class; a table, and `--json` with
//! the stable keys of docs/recordings.md. With `--adapt-first N
//! --group-by REGEX`, the adaptation experiment instead: per group, the
//! recipe trained on the others, adapted on the group's first N
//! recordings, both scored on its other recordings.
//!
//! Exit codes: 0 ok, 1 error (a bad recording names its line and column;
//! nothing is written), 2 usage, 3 finished with warnings.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Result};
use intent::recordings::adapt::{adaptation_gain, gain_to_json, AdaptationGain, GainOptions};
use intent::recordings::cv::{self, Evaluation};
use intent::recordings::score::ScoredSample;
use intent::replay::ReferenceMode;
use intent::sim::operator::CLASS_NAMES;

use super::common::{self, say};
use super::replay::ReferenceArg;
use super::train::{inputs, walk_options, RecipeArgs};
use super::Outcome;

/// Arguments of `intent eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Labelled recordings (CSV by the extension, else MCAP); glob
    /// patterns are expanded.
    #[arg(value_name = "RECORDING", required = true)]
    pub recordings: Vec<PathBuf>,
    /// Model to score; default: the built-in model.
    #[arg(long, value_name = "MODEL.json", conflicts_with = "cv")]
    pub model: Option<PathBuf>,
    /// Cross-validate the training recipe (the train flags below) instead:
    /// leave one group out, train on the rest, score the held-out group.
    #[arg(long, requires = "group_by")]
    pub cv: bool,
    /// Regular expression over each recording's path giving its group (a
    /// person or a session): the first capture group, else the whole match.
    #[arg(long, value_name = "REGEX")]
    pub group_by: Option<String>,
    /// The recipe cross-validated with --cv.
    #[command(flatten)]
    pub recipe: RecipeArgs,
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
    /// Measure adaptation to a person instead (docs/recordings.md,
    /// "Adapting to a person"): for each group, train the recipe on the
    /// other groups, adapt that model on the group's first N recordings
    /// (sorted by path; --prior-weight, --adapt-iterations) and score both
    /// models on the group's other recordings.
    #[arg(long, value_name = "N", requires = "group_by", conflicts_with_all = ["model", "cv"],
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub adapt_first: Option<usize>,
    /// With --adapt-first: the adaptation's settings.
    #[command(flatten)]
    pub adapt: super::adapt::AdaptArgs,
    /// With --adapt-first: adapt without the labels of the first
    /// recordings (soft EM over the class posteriors).
    #[arg(long, requires = "adapt_first")]
    pub adapt_unlabelled: bool,
    /// Seed of the bootstrap intervals.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub bootstrap_seed: u64,
    /// Write the results as JSON (atomic; stable keys, docs/recordings.md).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write every scored sample as CSV (atomic; columns in
    /// docs/recordings.md): what another classifier needs to be scored on
    /// the same samples, labels and folds.
    #[arg(long, value_name = "FILE.csv")]
    pub samples: Option<PathBuf>,
    /// Cross-validate a general-purpose classifier (scikit-learn's
    /// HistGradientBoostingClassifier, `python -m intent_assist.reference`
    /// from $INTENT_PYTHON, else python3) leaving one --group-by group out,
    /// on the same samples and labels, and report it beside the recogniser
    /// (with the goal's distance as a feature when there is a scene).
    #[arg(long, requires = "group_by")]
    pub reference_classifier: bool,
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{:.1} %", 100.0 * v))
}

fn interval(w: &intent::recordings::score::WithCi) -> String {
    match w.ci95 {
        Some([a, b]) => format!("{} [{:.1}, {:.1}]", pct(w.value), 100.0 * a, 100.0 * b),
        None => pct(w.value),
    }
}

fn table(args: &Args, model_name: &str, e: &Evaluation) -> String {
    let p = &e.pooled;
    let mut o = String::new();
    match args.cv {
        true => say!(
            o,
            "recipe:     leave-one-group-out over {} groups (--group-by {})",
            e.folds.len(),
            args.group_by.as_deref().unwrap_or("")
        ),
        false => say!(o, "model:      {model_name}"),
    }
    say!(
        o,
        "recordings: {} ({} samples, {} labelled, {} labelled with a decision)",
        p.recordings,
        p.samples,
        p.labelled,
        p.decided
    );
    say!(
        o,
        "accuracy:   {} (95 % bootstrap interval over recordings)",
        interval(&p.accuracy)
    );
    let w = p.classes.iter().map(String::len).max().unwrap_or(9).max(9);
    say!(
        o,
        "  {:<w$} {:>22} {:>10} {:>10}",
        "class",
        "accuracy [95 % CI]",
        "labelled s",
        "decided s"
    );
    for (k, name) in p.classes.iter().enumerate() {
        say!(
            o,
            "  {name:<w$} {:>22} {:>10.1} {:>10.1}",
            interval(&p.accuracy_by_class[k]),
            p.label_time_s[k],
            p.decided_time_s[k]
        );
    }
    say!(
        o,
        "  {:<w$} {:>22} {:>10} {:>10.1}",
        "undecided",
        "",
        "",
        p.undecided_time_s
    );
    say!(o, "confusion:  rows label, columns decision (samples)");
    let _ = write!(o, "  {:<w$}", "");
    for c in &p.classes {
        let _ = write!(o, " {c:>w$}");
    }
    say!(o, " {:>w$}", "undecided");
    for (k, c) in p.classes.iter().enumerate() {
        let _ = write!(o, "  {c:<w$}");
        for n in &p.confusion[k] {
            let _ = write!(o, " {n:>w$}");
        }
        say!(o, " {:>w$}", p.undecided[k]);
    }
    let l = &p.latency;
    say!(o, "latency:    median {:.0} ms, p90 {:.0} ms, mean {:.0} ms ({} label changes recognised, {} missed)", l.median, l.p90, l.mean, l.detected, l.missed);
    for f in &e.folds {
        say!(
            o,
            "  fold without {:<12} trained on {} recordings ({} windows), {} scored: {}",
            f.group,
            f.train_recordings,
            f.train_windows,
            f.test_recordings,
            pct(f.accuracy)
        );
    }
    o
}

/// Goal inference's lines of the table, for recordings in scenes of
/// candidate goals (docs/recordings.md, "Which goal").
fn goal_table(p: &intent::recordings::score::Pooled) -> String {
    let mut o = String::new();
    let Some(g) = &p.goal else { return o };
    say!(o, "goal:       which target, in {} recordings of scenes with order \"any\" (the last one entered is the truth)", g.recordings);
    for (f, w) in intent::recordings::goal::FRACTIONS
        .iter()
        .zip(&g.accuracy_at_fraction)
    {
        say!(
            o,
            "  right at {:>3.0} % of the movement: {}",
            100.0 * f,
            interval(w)
        );
    }
    let ms = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{v:.0} ms"));
    say!(
        o,
        "  from onset to staying right: median {}, p90 {} ({} recordings wrong at the end)",
        ms(g.time_to_stay_right_median_ms),
        ms(g.time_to_stay_right_p90_ms),
        g.never_right
    );
    o
}

/// The `--samples` CSV, a row per scored sample (docs/recordings.md).
struct SampleRows<'c> {
    classes: &'c [String],
    text: String,
    /// Some sample has a goal distance (a scene).
    has_goal: bool,
}

impl<'c> SampleRows<'c> {
    const HEADER: &'static str = "recording,group,t_s,segment_start,x_m,y_m,vx_mps,vy_mps,ref_x,ref_y,goal_distance_m,label,decision\n";

    fn new(classes: &'c [String]) -> Self {
        Self {
            classes,
            text: Self::HEADER.to_string(),
            has_goal: false,
        }
    }

    fn name(&self, class: Option<usize>) -> &str {
        match class {
            Some(c) if c < self.classes.len() => &self.classes[c],
            Some(_) => "unknown",
            None => "",
        }
    }

    fn push(&mut self, recording: &Path, group: &str, x: &ScoredSample) {
        self.has_goal |= x.goal_distance_m.is_some();
        let opt = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
        let (px, py) = (opt(x.position.map(|p| p.x)), opt(x.position.map(|p| p.y)));
        let row = format!(
            "{},{},{},{},{px},{py},{},{},{},{},{},{},{}\n",
            csv_field(&recording.to_string_lossy()),
            csv_field(group),
            x.t_s,
            u8::from(x.segment_start),
            x.velocity.x,
            x.velocity.y,
            x.reference.x,
            x.reference.y,
            opt(x.goal_distance_m),
            self.name(x.label),
            self.name(x.decision),
        );
        self.text.push_str(&row);
    }
}

/// `text` as one CSV field: quoted when it holds a comma, a quote or a line end.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The outputs must not be the recordings or the model.
fn refuse_overwriting(args: &Args, paths: &[PathBuf]) -> Result<()> {
    let mut reads: Vec<(&str, &Path)> =
        paths.iter().map(|p| ("a recording", p.as_path())).collect();
    if let Some(m) = &args.model {
        reads.push(("the --model file", m.as_path()));
    }
    let outputs: Vec<(&str, &Path)> = [("--json", &args.json), ("--samples", &args.samples)]
        .into_iter()
        .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
        .collect();
    common::refuse_overwriting(&outputs, &reads)
}

/// The group of every recording by `--group-by` (none without it).
fn groups_of(args: &Args, paths: &[PathBuf]) -> Result<Vec<String>> {
    let Some(r) = &args.group_by else {
        return Ok(Vec::new());
    };
    let re =
        regex::Regex::new(r).map_err(|e| anyhow!("--group-by: not a regular expression: {e}"))?;
    Ok(paths
        .iter()
        .map(|p| cv::group_of(&re, p))
        .collect::<Result<Vec<_>, _>>()?)
}

/// The table (with the reference classifier's beside it) and the JSON
/// report.
fn write_reports(
    args: &Args,
    model_name: &str,
    evaluation: &Evaluation,
    reference: Option<serde_json::Value>,
    classes: &[String],
) -> Result<()> {
    let warnings = evaluation.warnings();
    let mut text = table(args, model_name, evaluation);
    text.push_str(&goal_table(&evaluation.pooled));
    if let Some(r) = &reference {
        text.push_str(&super::reference::table(r, classes));
    }
    common::emit(&text)?;
    if let Some(path) = &args.json {
        let mut value = intent::recordings::report::to_json(
            evaluation,
            (!args.cv).then_some(model_name),
            args.group_by.as_deref(),
            &warnings,
        );
        if let Some(r) = reference {
            value["reference_classifier"] = r;
        }
        common::write_atomic(path, &(serde_json::to_string_pretty(&value)? + "\n"))?;
    }
    Ok(())
}

/// Runs `intent eval`.
pub fn run(args: &Args) -> Result<Outcome> {
    let paths = common::expand_globs(&args.recordings)?;
    refuse_overwriting(args, &paths)?;
    let groups = groups_of(args, &paths)?;
    let settings = args.recipe.checked()?;
    if let Some(first) = args.adapt_first {
        return run_gain(args, first, &paths, &groups, &settings);
    }
    let (model, model_name) = if args.cv {
        (None, String::new())
    } else {
        let (m, n) = common::load_model(args.model.as_deref())?;
        (Some(m), n)
    };
    let classes = model.as_ref().map_or_else(
        || CLASS_NAMES.iter().map(|c| c.to_string()).collect(),
        |m| m.classes.clone(),
    );
    let rate = model
        .as_ref()
        .map_or(settings.train.recognizer.sample_rate_hz, |m| {
            m.recognizer.sample_rate_hz
        });
    let mut o = walk_options(&args.recording, args.topic.as_deref(), rate)?
        .with_goals_of(model.as_ref(), &settings);
    o.reference = args.reference.map(|r| match r {
        ReferenceArg::Scene => ReferenceMode::Scene,
        ReferenceArg::Heading => ReferenceMode::Heading,
    });
    let inputs = inputs(&paths, args.scene.as_deref(), &args.labels, &classes)?;
    let bar = common::bar(if args.cv { groups.len() as u64 } else { 0 }, "folds");
    let wants_rows = args.samples.is_some() || args.reference_classifier;
    let mut rows = wants_rows.then(|| SampleRows::new(&classes));
    let mut sink = |input: &intent::recordings::Input, group: &str, x: &ScoredSample| {
        if let Some(rows) = rows.as_mut() {
            rows.push(&input.path, group, x);
        }
    };
    let evaluation = match &model {
        Some(m) => cv::evaluate_model(m, &inputs, &groups, &o, args.bootstrap_seed, &mut sink),
        None => cv::leave_one_group_out(
            &inputs,
            &groups,
            &settings,
            &o,
            args.recipe.seed,
            |_, k, _| bar.set_position(k as u64),
            &mut sink,
        ),
    };
    bar.finish_and_clear();
    let evaluation = evaluation.map_err(|e| anyhow!("{e}"))?;
    if evaluation.pooled.labelled == 0 {
        bail!("no recording has a labelled sample: give --labels FILE or --label-from-scene");
    }
    let reference = match (&rows, args.reference_classifier) {
        (Some(r), true) => Some(super::reference::cross_validate(
            &r.text,
            r.has_goal,
            args.recipe.seed,
        )?),
        _ => None,
    };
    let warnings = evaluation.warnings();
    write_reports(args, &model_name, &evaluation, reference, &classes)?;
    if let (Some(path), Some(rows)) = (&args.samples, &rows) {
        common::write_atomic(path, &rows.text)?;
    }
    for w in &warnings {
        eprintln!("intent: warning: {w}");
    }
    Ok(Outcome::from_warnings(!warnings.is_empty()))
}

fn signed_points(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{:+.1}", 100.0 * v))
}

/// The table of `eval --adapt-first`.
fn gain_table(g: &AdaptationGain, group_by: &str) -> String {
    let o = &g.options;
    let mut out = String::new();
    say!(
        out,
        "adaptation: the recipe trained on every other group (--group-by {group_by}), adapted on each group's first {} recordings ({}, prior weight {} frames, {} iteration{}), both scored on the group's other recordings",
        o.first,
        if o.unlabelled { "unlabelled: soft EM" } else { "labelled" },
        o.adapt.prior_weight,
        o.adapt.iterations,
        if o.adapt.iterations == 1 { "" } else { "s" }
    );
    let w = g
        .groups
        .iter()
        .map(|x| x.group.len())
        .max()
        .unwrap_or(5)
        .max(5);
    say!(
        out,
        "  {:<w$} {:>9} {:>16} {:>8} {:>11} {:>9} {:>7}",
        "group",
        "trained",
        "adapted (win.)",
        "scored",
        "population",
        "adapted",
        "gain"
    );
    for x in &g.groups {
        say!(
            out,
            "  {:<w$} {:>9} {:>16} {:>8} {:>11} {:>9} {:>7}",
            x.group,
            x.train_recordings,
            format!("{} ({})", x.adapt_recordings, x.adapt_windows),
            x.test_recordings,
            pct(x.population_accuracy),
            pct(x.adapted_accuracy),
            signed_points(x.gain)
        );
    }
    let ci = match g.mean_gain.ci95 {
        Some([a, b]) => format!(" [{:+.1}, {:+.1}]", 100.0 * a, 100.0 * b),
        None => String::new(),
    };
    say!(
        out,
        "mean gain:  {} points{ci} (95 % bootstrap interval over groups)",
        signed_points(g.mean_gain.value)
    );
    say!(
        out,
        "pooled:     population {}, adapted {} (95 % bootstrap intervals over recordings)",
        interval(&g.population.pooled.accuracy),
        interval(&g.adapted.pooled.accuracy)
    );
    for (k, name) in g.population.pooled.classes.iter().enumerate() {
        say!(
            out,
            "  {name:<10} population {:>22}, adapted {:>22}",
            interval(&g.population.pooled.accuracy_by_class[k]),
            interval(&g.adapted.pooled.accuracy_by_class[k])
        );
    }
    out
}

/// Runs `intent eval --adapt-first N`.
fn run_gain(
    args: &Args,
    first: usize,
    paths: &[PathBuf],
    groups: &[String],
    settings: &intent::sim::deploy::DeploySettings,
) -> Result<Outcome> {
    let adapt = args.adapt.checked()?;
    let classes: Vec<String> = intent::sim::operator::CLASS_NAMES
        .iter()
        .map(|c| c.to_string())
        .collect();
    let mut o = walk_options(
        &args.recording,
        args.topic.as_deref(),
        settings.train.recognizer.sample_rate_hz,
    )?;
    o.reference = args.reference.map(|r| match r {
        ReferenceArg::Scene => ReferenceMode::Scene,
        ReferenceArg::Heading => ReferenceMode::Heading,
    });
    let inputs = inputs(paths, args.scene.as_deref(), &args.labels, &classes)?;
    let options = GainOptions {
        first,
        adapt,
        unlabelled: args.adapt_unlabelled,
    };
    let n_groups = {
        let mut d: Vec<&String> = groups.iter().collect();
        d.sort();
        d.dedup();
        d.len()
    };
    let bar = common::bar(n_groups as u64, "groups");
    let gain = adaptation_gain(
        &inputs,
        groups,
        settings,
        &o,
        args.recipe.seed,
        &options,
        args.bootstrap_seed,
        |_, k, _| bar.set_position(k as u64),
    );
    bar.finish_and_clear();
    let gain = gain.map_err(|e| anyhow!("{e}"))?;
    if gain.population.pooled.labelled == 0 {
        bail!("no recording left to score has a labelled sample: give --labels FILE or --label-from-scene");
    }
    let group_by = args.group_by.as_deref().unwrap_or("");
    common::emit(&gain_table(&gain, group_by))?;
    if let Some(path) = &args.json {
        let value = gain_to_json(&gain, args.group_by.as_deref());
        common::write_atomic(path, &(serde_json::to_string_pretty(&value)? + "\n"))?;
    }
    for w in &gain.warnings {
        eprintln!("intent: warning: {w}");
    }
    Ok(Outcome::from_warnings(!gain.warnings.is_empty()))
}
