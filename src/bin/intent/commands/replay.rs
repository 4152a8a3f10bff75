//! `intent replay LOG.mcap`: the recogniser and the arbiter over the log's
//! velocity stream (the arbiter at the recorded servo steps when the log has
//! them); the decision timeline (time per class, switches) and,
//! when the log has labels, accuracy, confusion matrix and latency; an
//! annotated copy (`--out`), a JSON summary (`--json`) and a figure of the
//! decision timeline with its confidence (`--timeline-figure`).
//!
//! Exit codes: 0 ok, 1 error (not an MCAP file, no replayable topic, ...),
//! 2 usage, 3 finished with warnings (damaged log replayed up to the fault,
//! gaps, skipped messages, a fallback of the reference or of the servo rate).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use intent::core::goal::MAX_GOALS;
use intent::core::recognizer::UnknownRule;
use intent::labels::LabelSource;
use intent::log::{self, AnnotatedWriter, StreamOptions};
use intent::recordings::Format;
use intent::replay::{
    self, ReferenceMode, ReplayOptions, ReplayReport, SceneSource, REPLAY_FORCE, REPLAY_RECOGNISER,
};
use intent::sim::model::IntentModel;
use intent::sim::plots;
use intent::sim::record::{self, CLASSES};
use intent::sim::system::System;
use serde_json::{json, Value};

use super::common::{self, say};
use super::Outcome;

/// Reference direction of the recogniser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceArg {
    /// Along the scene's nominal path (task progress), as in a live trial.
    Scene,
    /// Direction of recent motion (an approximation for logs without a scene).
    Heading,
}

/// Arguments of `intent replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The log to replay: MCAP (the project's own trial logs, or ROS 2 bags
    /// with geometry_msgs PoseStamped, TwistStamped or Vector3Stamped) or a
    /// CSV recording (by the extension; docs/recordings.md).
    #[arg(value_name = "LOG.mcap|REC.csv")]
    pub log: PathBuf,
    /// Model file from `intent train`; default: the built-in model, trained
    /// on the default simulation (crates/intent-system/data/builtin_model.json).
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
    /// Scene file (JSON, as for `intent sim`); default: the log's own
    /// intent.Scene channel, if it has one.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Topic to replay; default: the project's device state, else the one
    /// supported ROS topic (an ambiguous choice lists the candidates).
    #[arg(long, value_name = "T")]
    pub topic: Option<String>,
    /// Reference direction: scene (task progress along the nominal path;
    /// default when there is a scene) or heading (direction of recent motion,
    /// an approximation; default without a scene).
    #[arg(long, value_enum, value_name = "scene|heading")]
    pub reference: Option<ReferenceArg>,
    /// Averaging time of the heading reference, s.
    #[arg(long, value_name = "S", default_value_t = replay::DEFAULT_HEADING_WINDOW_S)]
    pub heading_window: f64,
    /// How the recording is read (CSV layout, units, plane, gaps).
    #[command(flatten)]
    pub recording: common::RecordingArgs,
    /// Labels to score against and to write into the annotated copy
    /// (default: an MCAP log's own intent.Label channel).
    #[command(flatten)]
    pub labels: common::LabelArgs,
    /// Write an annotated copy: every original record unchanged plus the
    /// /intent/replay/recogniser and /intent/replay/force channels, and
    /// /intent/replay/label with --labels or --label-from-scene (atomic;
    /// must not be the input). Of a CSV recording: a new MCAP log with
    /// those channels and the device state.
    #[arg(long, value_name = "ANNOTATED.mcap")]
    pub out: Option<PathBuf>,
    /// Write the summary as JSON to this file (atomic; stable keys, see
    /// docs/mcap.md; must not be the input or the --out file).
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Draw the decision timeline to this file (.svg or .png, atomic):
    /// posterior per class as stacked bands, the decision (and the labels)
    /// as colour strips with unknown in grey, and for a model with an
    /// unknown rule its statistic against the threshold. Keeps every
    /// sample's posteriors in memory (about 80 bytes per sample).
    #[arg(long, value_name = "FILE.svg")]
    pub timeline_figure: Option<PathBuf>,
}

fn pct(part: f64, whole: f64) -> f64 {
    if whole > 0.0 {
        100.0 * part / whole
    } else {
        0.0
    }
}

/// The summary object with exactly the documented keys.
fn summary_json(
    args: &Args,
    stream: &Read,
    report: &ReplayReport,
    classes: &[String],
    warnings: &[String],
) -> Value {
    let t = &report.timeline;
    let mut per_class = serde_json::Map::new();
    for (name, s) in classes.iter().zip(&t.time_per_class_s) {
        per_class.insert(name.clone(), json!(s));
    }
    per_class.insert("undecided".into(), json!(t.undecided_s));
    per_class.insert(replay::UNKNOWN_NAME.into(), json!(t.unknown_s));
    let (accuracy, confusion) = match &t.labels {
        Some(l) => (
            json!(l.accuracy),
            json!({
                "classes": classes,
                "counts": l.confusion,
                "undecided": l.undecided,
                "unknown": l.unknown,
            }),
        ),
        None => (Value::Null, Value::Null),
    };
    json!({
        "file": args.log.display().to_string(),
        "topic": stream.topic,
        "messages_read": stream.messages_read,
        "samples": report.samples,
        "duration_s": report.samples as f64 / stream.rate_hz,
        "time_per_class_s": per_class,
        "switches": t.switches,
        "accuracy": accuracy,
        "confusion": confusion,
        "warnings": warnings,
        "truncated": stream.truncated,
        "force_rate_hz": report.force_rate_hz,
    })
}

fn print_text(
    args: &Args,
    stream: &Read,
    report: &ReplayReport,
    classes: &[String],
    model_name: &str,
    scene_note: &str,
    unknown: Option<UnknownRule>,
) -> String {
    let mut o = String::new();
    let duration = report.samples as f64 / stream.rate_hz;
    say!(o, "file:       {}", args.log.display());
    say!(
        o,
        "topic:      {} ({}, {} messages used of {} read)",
        stream.topic,
        stream.kind.name(),
        stream.messages_used,
        stream.messages_read
    );
    say!(
        o,
        "stream:     {} samples at {} Hz in {} segment{} ({duration:.2} s), time base {}",
        report.samples,
        stream.rate_hz,
        report.segments,
        if report.segments == 1 { "" } else { "s" },
        match stream.time_base {
            log::TimeBase::HeaderStamp => "header stamps",
            log::TimeBase::LogTime => "log time",
        }
    );
    say!(o, "model:      {model_name}");
    say_reference(&mut o, args, report, scene_note);
    say!(o, "forces:     {}", forces_line(report, stream.rate_hz));
    say_decisions(&mut o, report, classes, duration, unknown);
    if let Some(l) = &report.timeline.labels {
        say_labels(&mut o, l, classes, unknown);
    } else {
        say!(o, "labels:     none in the log (no accuracy)");
    }
    if report.rejected > 0 {
        say!(
            o,
            "rejected:   {} samples (non-finite velocity)",
            report.rejected
        );
    }
    o
}

/// The reference line of the report.
fn say_reference(o: &mut String, args: &Args, report: &ReplayReport, scene_note: &str) {
    match report.reference {
        ReferenceMode::Scene => say!(
            o,
            "reference:  scene ({scene_note}; path segment from {})",
            if report.task_channel_used {
                "the recorded task channel"
            } else {
                "goal acquisitions detected in the positions"
            }
        ),
        ReferenceMode::Heading => say!(
            o,
            "reference:  heading (direction of motion over the last {} s; an approximation{})",
            args.heading_window,
            if scene_note.is_empty() {
                String::new()
            } else {
                format!("; {scene_note}")
            }
        ),
    }
}

/// How the forces were computed: at the stream rate, over the recorded
/// servo steps, or over them and then at the stream rate.
fn forces_line(report: &ReplayReport, stream_rate_hz: f64) -> String {
    if report.servo_samples == 0 {
        format!(
            "arbiter once per sample at {} Hz (no recorded servo steps used)",
            report.force_rate_hz
        )
    } else if report.servo_samples == report.samples {
        format!(
            "arbiter at {} Hz over the recorded servo steps ({}), as in the live loop",
            report.force_rate_hz,
            record::SERVO.topic
        )
    } else {
        format!(
            "arbiter at {} Hz over the recorded servo steps ({}) for {} samples, then once per sample at {} Hz",
            report.force_rate_hz,
            record::SERVO.topic,
            report.servo_samples,
            stream_rate_hz
        )
    }
}

/// The time per decision, the unknown decision's share and rule, and the
/// switches.
fn say_decisions(
    o: &mut String,
    report: &ReplayReport,
    classes: &[String],
    duration: f64,
    unknown: Option<UnknownRule>,
) {
    let t = &report.timeline;
    let mut parts: Vec<String> = classes
        .iter()
        .zip(&t.time_per_class_s)
        .map(|(n, s)| format!("{n} {s:.2} s ({:.1} %)", pct(*s, duration)))
        .collect();
    parts.push(format!(
        "undecided {:.2} s ({:.1} %)",
        t.undecided_s,
        pct(t.undecided_s, duration)
    ));
    say!(o, "decisions:  {}", parts.join(", "));
    if let Some(rule) = unknown {
        say!(
            o,
            "unknown:    {:.2} s ({:.1} %); rule: {} below {} ({})",
            t.unknown_s,
            pct(t.unknown_s, duration),
            replay::statistic_name(rule.statistic),
            rule.threshold,
            replay::statistic_unit(rule.statistic)
        );
    }
    say!(o, "switches:   {}", t.switches);
}

/// Accuracy, the confusion matrix and the latency against the labels.
fn say_labels(
    o: &mut String,
    l: &replay::LabelScores,
    classes: &[String],
    unknown: Option<UnknownRule>,
) {
    match l.accuracy {
        Some(a) => say!(
            o,
            "accuracy:   {:.1} % of {} labelled samples with a decision ({} without)",
            100.0 * a,
            l.decided,
            l.labelled - l.decided
        ),
        None => say!(o, "accuracy:   no decision on a labelled sample"),
    }
    let w = classes.iter().map(|c| c.len()).max().unwrap_or(8).max(9);
    say!(o, "confusion:  rows true class, columns decision (samples)");
    let _ = write!(o, "  {:<w$}", "");
    for c in classes {
        let _ = write!(o, " {c:>w$}");
    }
    if unknown.is_some() {
        let _ = write!(o, " {:>w$}", replay::UNKNOWN_NAME);
    }
    say!(o, " {:>w$}", "undecided");
    for (i, c) in classes.iter().enumerate() {
        let _ = write!(o, "  {c:<w$}");
        for n in &l.confusion[i] {
            let _ = write!(o, " {n:>w$}");
        }
        if unknown.is_some() {
            let _ = write!(o, " {:>w$}", l.unknown[i]);
        }
        say!(o, " {:>w$}", l.undecided[i]);
    }
    let lat = &l.latency;
    match (lat.mean_s, lat.median_s, lat.max_s) {
                (Some(mean), Some(median), Some(max)) => say!(o,
                    "latency:    {} of {} intent changes recognised; mean {mean:.3} s, median {median:.3} s, max {max:.3} s",
                    lat.recognised, lat.onsets
                ),
                _ => say!(o,
                    "latency:    {} intent changes, none recognised before the next change",
                    lat.onsets
                ),
            }
}

/// When a log cannot be replayed (no usable topic), a damaged file's faults
/// may be the reason (the channel was in a lost chunk): print them too.
fn report_faults_of_unusable(path: &Path, e: &log::LogError) {
    use log::LogError::{Ambiguous, NoSource, TopicNotFound, UnsupportedTopic};
    if !matches!(
        e,
        NoSource { .. } | Ambiguous { .. } | TopicNotFound { .. } | UnsupportedTopic { .. }
    ) {
        return;
    }
    if let Ok(report) = log::read_log(path, &mut log::CountOnly) {
        for f in &report.faults {
            common::warn(path, &f.to_string());
        }
    }
}

/// The channels an annotated copy gets.
#[derive(Debug, Clone, Copy)]
struct Channels {
    recogniser: u16,
    force: u16,
    /// Labels from --labels or --label-from-scene.
    label: Option<u16>,
    /// The device state (a CSV recording's annotated log).
    state: Option<u16>,
    /// The goal posterior (a scene of candidate goals).
    goal: Option<u16>,
    /// The model's unknown rule (its statistic and threshold are written).
    unknown: Option<UnknownRule>,
}

/// The label channel an annotated copy gets with --labels or
/// --label-from-scene (schema `intent.Label`).
const REPLAY_LABEL: record::ChannelSpec = record::ChannelSpec {
    topic: "/intent/replay/label",
    ..record::LABEL
};

/// The goal channel an annotated copy of a scene of candidate goals gets
/// (schema `intent.GoalPosterior`).
const REPLAY_GOAL: record::ChannelSpec = record::ChannelSpec {
    topic: "/intent/replay/goal",
    ..record::GOAL_POSTERIOR
};

/// Writes one replayed sample, with its label, into the annotated copy.
fn annotate(
    w: &mut AnnotatedWriter,
    c: Channels,
    r: &Replayed,
    label: Option<u8>,
) -> Result<(), log::LogError> {
    let t_log = u64::try_from(r.t_ns).unwrap_or(0);
    let message = record::recogniser_message(
        r.t_s,
        r.decision,
        &r.posteriors,
        &r.log_likelihoods,
        c.unknown.map(|rule| (rule, r.unknown_statistic)),
    );
    w.write(c.recogniser, t_log, &message)?;
    w.write(
        c.force,
        t_log,
        &record::force_message(r.t_s, [r.force.x, r.force.y]),
    )?;
    if let (Some(ch), Some(l)) = (c.label, label) {
        w.write(ch, t_log, &record::label_message(r.t_s, l))?;
    }
    if let Some(ch) = c.goal.filter(|_| r.goals > 0) {
        let message = record::goal_message(r.t_s, &r.goal_posterior[..r.goals]);
        w.write(ch, t_log, &message)?;
    }
    if let Some(ch) = c.state {
        let p = r.position.unwrap_or_default();
        let v = r.velocity;
        w.write(
            ch,
            t_log,
            &record::device_state_message(r.t_s, [p.x, p.y], [v.x, v.y]),
        )?;
    }
    Ok(())
}

/// What the summary says about the input, from the scan of a log or the
/// read of a CSV recording.
struct Read {
    topic: String,
    kind: log::SourceKind,
    messages_used: u64,
    messages_read: u64,
    rate_hz: f64,
    time_base: log::TimeBase,
    truncated: bool,
}

/// A replayed sample on its way to the labels, the timeline and the
/// annotated copy (the scene labeller hands samples on up to `t_rest` late).
#[derive(Clone, Copy)]
struct Replayed {
    t_ns: i64,
    t_s: f64,
    segment_start: bool,
    decision: Option<usize>,
    posteriors: [f64; CLASSES],
    log_likelihoods: [f64; CLASSES],
    /// The unknown rule's statistic (NaN without a rule or before scoring).
    unknown_statistic: f64,
    force: intent::core::Vec2,
    position: Option<intent::core::Vec2>,
    velocity: intent::core::Vec2,
    /// The goal posterior in its first `goals` entries.
    goal_posterior: [f64; MAX_GOALS],
    goals: usize,
}

impl Replayed {
    fn of(step: &replay::Step<'_>) -> Self {
        let mut posteriors = [0.0; CLASSES];
        let mut log_likelihoods = [f64::NEG_INFINITY; CLASSES];
        for (d, s) in posteriors.iter_mut().zip(step.posteriors) {
            *d = *s;
        }
        for (d, s) in log_likelihoods.iter_mut().zip(step.log_likelihoods) {
            *d = *s;
        }
        let mut goal_posterior = [0.0; MAX_GOALS];
        let goals = step.goal_posterior.len().min(MAX_GOALS);
        goal_posterior[..goals].copy_from_slice(&step.goal_posterior[..goals]);
        Self {
            t_ns: step.t_ns,
            t_s: step.t_s,
            segment_start: step.segment_start,
            decision: step.decision,
            posteriors,
            log_likelihoods,
            unknown_statistic: step.unknown_statistic,
            force: step.force,
            position: step.position,
            velocity: step.velocity,
            goal_posterior,
            goals,
        }
    }
}

/// The per-sample series of the timeline figure, in time order.
struct FigureSeries {
    t: Vec<f64>,
    posteriors: Vec<[f64; CLASSES]>,
    decisions: Vec<Option<usize>>,
    labels: Option<Vec<Option<usize>>>,
    unknown: Option<(UnknownRule, Vec<f64>)>,
}

impl FigureSeries {
    fn new(has_labels: bool, unknown: Option<UnknownRule>) -> Self {
        Self {
            t: Vec::new(),
            posteriors: Vec::new(),
            decisions: Vec::new(),
            labels: has_labels.then(Vec::new),
            unknown: unknown.map(|rule| (rule, Vec::new())),
        }
    }

    fn push(&mut self, r: &Replayed, label: Option<u8>) {
        self.t.push(r.t_s);
        self.posteriors.push(r.posteriors);
        self.decisions.push(r.decision);
        if let Some(l) = self.labels.as_mut() {
            l.push(label.map(usize::from).filter(|&c| c < CLASSES));
        }
        if let Some((_, v)) = self.unknown.as_mut() {
            v.push(r.unknown_statistic);
        }
    }

    fn into_figure(self, title: String) -> plots::TimelineFigure {
        plots::TimelineFigure {
            title,
            t: self.t,
            posteriors: self.posteriors,
            decisions: self.decisions,
            labels: self.labels,
            unknown: self.unknown.map(|(rule, values)| plots::UnknownTrace {
                statistic_name: replay::statistic_name(rule.statistic).replace('_', " "),
                unit: replay::statistic_unit(rule.statistic).into(),
                values,
                threshold: rule.threshold,
            }),
        }
    }
}

/// The extension of a figure path (`svg` or `png`), or why it is refused.
fn figure_kind(path: &Path) -> Result<&'static str> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok("svg"),
        Some("png") => Ok("png"),
        _ => bail!(
            "{}: --timeline-figure must name a .svg or .png file",
            path.display()
        ),
    }
}

/// Draws `figure` into a temporary file next to `path` and renames it over
/// `path`, so a failed drawing leaves nothing behind.
fn write_figure(path: &Path, figure: plots::TimelineFigure) -> Result<()> {
    let kind = figure_kind(path)?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = tempfile::Builder::new()
        .prefix(".intent-figure-")
        .suffix(&format!(".{kind}"))
        .tempfile_in(&dir)
        .with_context(|| format!("{}: cannot create a temporary file", path.display()))?;
    plots::save_to(&figure, tmp.path())?;
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("{}: cannot rename the temporary file", path.display()))?;
    Ok(())
}

/// The report of an annotated log made from a CSV recording (nothing is
/// copied into it, so nothing is read).
fn csv_report(path: &Path) -> log::ReadReport {
    log::ReadReport {
        path: path.to_path_buf(),
        file_len: std::fs::metadata(path).map_or(0, |m| m.len()),
        profile: String::new(),
        library: "csv".into(),
        schemas: Default::default(),
        channels: Default::default(),
        messages: 0,
        chunks: 0,
        compressions: Default::default(),
        attachments: 0,
        metadata: 0,
        log_time_range: None,
        faults: Vec::new(),
    }
}

/// Refuses outputs that would overwrite an input, and flags that cannot
/// go together, before anything is read.
fn check_args(args: &Args) -> Result<()> {
    let mut inputs = vec![("the log", args.log.as_path())];
    if let Some(p) = &args.scene {
        inputs.push(("the --scene file", p.as_path()));
    }
    if let Some(p) = &args.model {
        inputs.push(("the --model file", p.as_path()));
    }
    let outputs: Vec<(&str, &Path)> = [
        ("--out", &args.out),
        ("--json", &args.json),
        ("--timeline-figure", &args.timeline_figure),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
    .collect();
    common::refuse_overwriting(&outputs, &inputs)?;
    if args.recording.dims == 3 {
        bail!("--dims 3 is for train and eval: replay's forces act in the working plane (choose it with --plane)");
    }
    if let Some(p) = &args.timeline_figure {
        figure_kind(p)?;
    }
    Ok(())
}

/// The first pass over a log (not a CSV file): its velocity source, scene
/// and task channels, with a progress bar over its `len` bytes.
fn scan_input(
    args: &Args,
    recording: &log::RecordingOptions,
    rate_hz: f64,
    len: u64,
) -> Result<log::LogScan> {
    let options = StreamOptions {
        topic: args.topic.clone(),
        rate_hz,
        max_gap_s: args.recording.max_gap,
        scale: args.recording.mcap_scale()?,
        plane: recording.plane,
        dims: log::Dims::Two,
    };
    let bar = common::byte_bar(len, "reading");
    let s = log::scan_log(&args.log, &options, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    });
    bar.finish_and_clear();
    s.inspect_err(|e| report_faults_of_unusable(&args.log, e))
        .map_err(Into::into)
}

/// The reference the replay uses and how the report names the scene's
/// source, from `--reference` and the scene found (if any).
fn reference_mode(
    args: &Args,
    scene: Option<SceneSource>,
) -> Result<(ReferenceMode, &'static str)> {
    Ok(match (args.reference, scene) {
        (Some(ReferenceArg::Scene), None) => {
            bail!(
                "{}: --reference scene needs a scene: give --scene FILE (the log has no intent.Scene channel)",
                args.log.display()
            )
        }
        (Some(ReferenceArg::Heading), Some(src)) => (
            ReferenceMode::Heading,
            match src {
                SceneSource::File => "scene from the file used for the forces only",
                SceneSource::Log => "the log's scene used for the forces only",
            },
        ),
        (_, Some(src)) => (
            ReferenceMode::Scene,
            match src {
                SceneSource::File => "from the scene file",
                SceneSource::Log => "from the log's intent.Scene channel",
            },
        ),
        (_, None) => (ReferenceMode::Heading, "no scene"),
    })
}

/// The annotated copy's channels: the recogniser's and the force always,
/// the labels when they come from intervals or the scene, the device state
/// for a CSV source (which has none of its own).
fn open_channels(
    writer: Option<&mut AnnotatedWriter>,
    write_labels: bool,
    csv: bool,
    goals: bool,
    unknown: Option<UnknownRule>,
) -> Result<Option<Channels>> {
    let Some(w) = writer else {
        return Ok(None);
    };
    Ok(Some(Channels {
        recogniser: w.add_json_channel(&REPLAY_RECOGNISER)?,
        force: w.add_json_channel(&REPLAY_FORCE)?,
        label: write_labels
            .then(|| w.add_json_channel(&REPLAY_LABEL))
            .transpose()?,
        state: csv
            .then(|| w.add_json_channel(&record::DEVICE_STATE))
            .transpose()?,
        goal: goals
            .then(|| w.add_json_channel(&REPLAY_GOAL))
            .transpose()?,
        unknown,
    }))
}

/// What the replay reads: the model, the annotated copy's writer, the
/// log's first pass (none for a CSV file) and the scene.
struct Input {
    model: IntentModel,
    model_name: String,
    csv: bool,
    writer: Option<AnnotatedWriter>,
    recording: log::RecordingOptions,
    /// Size of the log, bytes.
    len: u64,
    scan: Option<log::LogScan>,
    scene: Option<(replay::ReplayScene, SceneSource)>,
}

impl Input {
    fn open(args: &Args) -> Result<Self> {
        let (model, model_name) = common::load_model(args.model.as_deref())?;
        let file_scene = args
            .scene
            .as_ref()
            .map(|p| common::load_scene(p))
            .transpose()?;
        check_classes(args, model.classes.len())?;
        let csv = Format::of(&args.log) == Format::Csv;
        // Created first so an output that is the input is refused at once;
        // an error below drops it, which removes its temporary file.
        let writer = open_writer(args, csv)?;
        let rate = model.recognizer.sample_rate_hz;
        let recording = args.recording.options(rate)?;
        let len = std::fs::metadata(&args.log).map(|m| m.len()).unwrap_or(0);
        let scan = if csv {
            None
        } else {
            Some(scan_input(args, &recording, rate, len)?)
        };
        let scene = scene_of(args, scan.as_ref(), file_scene)?;
        Ok(Self {
            model,
            model_name,
            csv,
            writer,
            recording,
            len,
            scan,
            scene,
        })
    }
}

/// The scene reference needs positions; a source of velocities alone
/// falls back to the heading, and this says so.
fn velocity_only_warning(scan: Option<&log::LogScan>) -> String {
    format!(
        "topic {} carries velocities only: the scene reference needs positions, the heading is used",
        scan.map_or("", |s| s.source.topic.as_str())
    )
}

/// The annotated copy's writer, if `--out` asks for one.
fn open_writer(args: &Args, csv: bool) -> Result<Option<AnnotatedWriter>> {
    Ok(match &args.out {
        Some(out) if csv => Some(AnnotatedWriter::create_new(out, csv_report(&args.log))?),
        Some(out) => Some(AnnotatedWriter::create(&args.log, out)?),
        None => None,
    })
}

/// The annotated channels and the timeline figure hold the four classes.
fn check_classes(args: &Args, classes: usize) -> Result<()> {
    if (args.out.is_some() || args.timeline_figure.is_some()) && classes != CLASSES {
        bail!(
            "the model has {classes} classes; the annotated channels and the timeline figure hold {CLASSES}"
        );
    }
    Ok(())
}

/// What the replay's report asks to be said as warnings.
fn report_warnings(report: &ReplayReport) -> Vec<String> {
    let mut warnings: Vec<String> = report.servo_note.iter().cloned().collect();
    if report.rejected > 0 {
        warnings.push(format!(
            "{} samples had a non-finite velocity and were not recognised",
            report.rejected
        ));
    }
    warnings
}

/// Where each replayed, labelled sample goes: the timeline, the figure's
/// series and the annotated copy (whose first write error is kept).
struct Sinks {
    timeline: replay::Timeline,
    figure: Option<FigureSeries>,
    writer: Option<AnnotatedWriter>,
    channels: Option<Channels>,
    failed: Option<log::LogError>,
}

impl Sinks {
    fn new(
        timeline: replay::Timeline,
        figure: Option<FigureSeries>,
        writer: Option<AnnotatedWriter>,
        channels: Option<Channels>,
    ) -> Self {
        Self {
            timeline,
            figure,
            writer,
            channels,
            failed: None,
        }
    }

    fn push(&mut self, r: Replayed, label: Option<u8>) {
        if r.segment_start {
            self.timeline.segment_start();
        }
        self.timeline.push(r.t_ns, r.decision, label);
        if let Some(f) = self.figure.as_mut() {
            f.push(&r, label);
        }
        if let (Some(w), Some(c), None) = (self.writer.as_mut(), self.channels, &self.failed) {
            if let Err(e) = annotate(w, c, &r, label) {
                self.failed = Some(e);
            }
        }
    }
}

/// Hands a replayed sample (at `t_ns` since the stream's origin, with the
/// log's own label) to the labeller, which passes it on to `sinks` once
/// its label is known.
fn label_and_sink(
    labeller: &mut intent::labels::StreamLabeller<'_, Replayed>,
    sinks: &mut Sinks,
    r: Replayed,
    t_ns: i64,
    log_label: Option<u8>,
) {
    labeller.push(
        r.segment_start,
        t_ns,
        r.position,
        r.velocity,
        log_label,
        r,
        &mut |r, l| sinks.push(r, l),
    );
}

/// Streams the samples of the log (its `scan`) or of the CSV file to
/// `feed` (sample, the log's own label), with a progress bar: what was
/// read, and the warnings of this second pass.
fn read_samples(
    args: &Args,
    scan: Option<&log::LogScan>,
    recording: &log::RecordingOptions,
    bar: &indicatif::ProgressBar,
    mut feed: impl FnMut(replay::ReplaySample, Option<u8>),
) -> Result<(Read, Vec<String>)> {
    let v2 = |v: [f64; 3]| intent::core::Vec2::new(v[0], v[1]);
    let sample = |segment, t_ns, velocity, position| replay::ReplaySample {
        segment,
        t_ns,
        velocity,
        position,
        label: None,
    };
    let Some(scan) = scan else {
        let info = log::stream_csv(&args.log, recording, |s| {
            feed(
                sample(s.segment, s.t_ns, v2(s.velocity), Some(v2(s.position))),
                None,
            );
            Ok(())
        })?;
        let read = Read {
            topic: args.log.display().to_string(),
            kind: log::SourceKind::Csv,
            messages_used: info.csv.rows,
            messages_read: info.csv.rows,
            rate_hz: info.rate_hz,
            time_base: log::TimeBase::LogTime,
            truncated: false,
        };
        return Ok((read, info.warnings.clone()));
    };
    let end = scan.for_each(
        &mut |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
        |s| {
            feed(
                sample(s.segment, s.t_ns, v2(s.velocity), s.position.map(v2)),
                s.label,
            );
            Ok(())
        },
    )?;
    let read = Read {
        topic: scan.source.topic.clone(),
        kind: scan.source.kind,
        messages_used: scan.messages_used,
        messages_read: scan.report.messages,
        rate_hz: scan.rate_hz,
        time_base: scan.time_base,
        truncated: scan.report.truncated(),
    };
    Ok((read, end.warnings))
}

/// The scene of the replay and where it came from: the file's for a CSV
/// source, else the log's own (or the file's in its place).
fn scene_of(
    args: &Args,
    scan: Option<&log::LogScan>,
    file_scene: Option<intent::sim::scene::Scene>,
) -> Result<Option<(replay::ReplayScene, SceneSource)>> {
    Ok(match scan {
        None => file_scene.map(|scene| {
            let replay_scene = replay::ReplayScene {
                scene,
                task: None,
                servo: None,
            };
            (replay_scene, SceneSource::File)
        }),
        Some(s) => replay::scene_for_log(&args.log, &s.report, file_scene)?,
    })
}

/// Runs `intent replay`: the log is streamed (a scan, then the samples one
/// at a time through the recogniser, the arbiter, the labels and the
/// annotated copy), so memory does not grow with its length.
pub fn run(args: &Args) -> Result<Outcome> {
    check_args(args)?;
    let Input {
        model,
        model_name,
        csv,
        mut writer,
        recording,
        len,
        scan,
        scene,
    } = Input::open(args)?;
    let (unknown, rate) = (model.recognizer.unknown, model.recognizer.sample_rate_hz);
    let mut warnings = scan.as_ref().map_or_else(Vec::new, |s| s.warnings.clone());
    let has_positions = scan.as_ref().is_none_or(|s| s.has_positions());
    let label_source = args.labels.source(&args.log, &model.classes)?;
    let mut labeller = intent::labels::StreamLabeller::new(
        &label_source,
        scene.as_ref().map(|s| &s.0.scene),
        has_positions,
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", args.log.display()))?;
    let has_labels = labeller.has_labels(scan.as_ref().is_some_and(|s| s.has_labels));
    let (mode, scene_note) = reference_mode(args, scene.as_ref().map(|s| s.1))?;
    if mode == ReferenceMode::Scene && !has_positions {
        warnings.push(velocity_only_warning(scan.as_ref()));
    }
    let replay_options = ReplayOptions {
        reference: mode,
        heading_window_s: args.heading_window,
        ..ReplayOptions::default()
    };
    let write_labels = matches!(
        label_source,
        LabelSource::Intervals(_) | LabelSource::Scene(_)
    );
    let goals = has_positions && scene.as_ref().is_some_and(|s| !s.0.scene.order.is_fixed());
    let channels = open_channels(writer.as_mut(), write_labels, csv, goals, unknown)?;
    let system = System::from_model(&model, scene.as_ref().map(|s| &s.0.scene))?;
    let origin_ns = match &scan {
        Some(s) => s.origin_ns,
        None => log::recording::first_row_ns(&args.log, &recording.csv)?.unwrap_or(0),
    };
    let timeline = replay::Timeline::new(model.classes.len(), rate, has_labels);
    let figure = (args.timeline_figure.is_some()).then(|| FigureSeries::new(has_labels, unknown));
    let mut sinks = Sinks::new(timeline, figure, writer.take(), channels);
    let bar = common::byte_bar(len, "replaying");
    let (report, read) = model.with_views(|rm| -> Result<(ReplayReport, Read)> {
        let mut replayer = replay::Replayer::new(
            rm,
            &system,
            scene.as_ref().map(|s| &s.0),
            &replay_options,
            rate,
            origin_ns,
            has_positions,
        )?;
        let feed = |s: replay::ReplaySample, log_label: Option<u8>| {
            let r = Replayed::of(&replayer.push(&s));
            label_and_sink(&mut labeller, &mut sinks, r, r.t_ns - origin_ns, log_label);
        };
        let (read, second_pass) = read_samples(args, scan.as_ref(), &recording, &bar, feed)?;
        // The second pass's warnings (gaps) follow the scan's, as in the log's summary.
        let at = scan.as_ref().map_or(0, |s| s.warnings.len());
        warnings.splice(at..at, second_pass);
        labeller.finish(&mut |r, l| sinks.push(r, l));
        if let Some(e) = sinks.failed.take() {
            return Err(e.into());
        }
        Ok((replayer.finish(sinks.timeline.summary()), read))
    })??;
    bar.finish_and_clear();
    let (done, named) = ((&report, &read), (&model, model_name.as_str()));
    conclude(args, named, scene_note, done, sinks, warnings)
}

/// After the replay: the warnings of its report, the annotated copy
/// committed, the text report and what was written, the JSON summary and
/// the warnings said.
fn conclude(
    args: &Args,
    (model, model_name): (&IntentModel, &str),
    scene_note: &str,
    (report, read): (&ReplayReport, &Read),
    mut sinks: Sinks,
    mut warnings: Vec<String>,
) -> Result<Outcome> {
    let unknown = model.recognizer.unknown;
    warnings.extend(report_warnings(report));
    if let Some(w) = sinks.writer.take() {
        w.commit()?;
    }
    let o = print_text(
        args,
        read,
        report,
        &model.classes,
        model_name,
        scene_note,
        unknown,
    );
    let o = report_outputs(args, o, report.samples, sinks.figure.take(), unknown)?;
    common::emit(&o)?;
    if let Some(path) = &args.json {
        let value = summary_json(args, read, report, &model.classes, &warnings);
        common::write_atomic(path, &(serde_json::to_string_pretty(&value)? + "\n"))?;
    }
    for w in &warnings {
        common::warn(&args.log, w);
    }
    Ok(Outcome::from_warnings(!warnings.is_empty()))
}

/// Says what was written beside the report (`o`): the annotated copy of
/// `samples` messages per channel, and the timeline figure (drawn here).
fn report_outputs(
    args: &Args,
    mut o: String,
    samples: usize,
    figure: Option<FigureSeries>,
    unknown: Option<UnknownRule>,
) -> Result<String> {
    if let Some(out) = &args.out {
        say!(
            o,
            "annotated:  {} (all original records, plus {} and {}: {} messages each)",
            out.display(),
            REPLAY_RECOGNISER.topic,
            REPLAY_FORCE.topic,
            samples
        );
    }
    if let (Some(path), Some(series)) = (&args.timeline_figure, figure) {
        let name = args.log.file_name().map_or_else(
            || args.log.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        write_figure(
            path,
            series.into_figure(format!("Decision timeline of {name}")),
        )?;
        say!(
            o,
            "figure:     {} (decision timeline with posteriors{})",
            path.display(),
            if unknown.is_some() {
                " and the unknown statistic against its threshold"
            } else {
                ""
            }
        );
    }
    Ok(o)
}
