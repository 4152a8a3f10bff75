//! MCAP logs (the root package's `log` and `replay` modules): `inspect` a
//! file, `replay` it through a model's deployed system (its recogniser,
//! scene context and arbiter, built by `System::from_model`).

use std::path::{Path, PathBuf};

use intent::log::{self, CountOnly, LogError, ReadReport, StreamOptions};
use intent::replay::{
    self as engine, LabelScores, ReferenceMode, ReplayError, ReplayOptions, ReplayReport,
    SceneSource,
};
use intent::sim::model::IntentModel as SimModel;
use intent::sim::scene::Scene;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array1, array2};
use crate::errors::{input_error, Failure, Outcome};

fn log_error(error: LogError) -> Failure {
    match error {
        LogError::Ambiguous { .. }
        | LogError::TopicNotFound { .. }
        | LogError::UnsupportedTopic { .. }
        | LogError::InvalidOptions(_) => Failure::input(error.to_string()),
        other => Failure::file(other.to_string()),
    }
}

fn replay_error(error: ReplayError) -> Failure {
    match error {
        ReplayError::Output(e) => log_error(e),
        other => Failure::input(other.to_string()),
    }
}

fn report_dict<'py>(py: Python<'py>, report: &ReadReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("file", report.path.display().to_string())?;
    d.set_item("file_len", report.file_len)?;
    d.set_item("profile", &report.profile)?;
    d.set_item("library", &report.library)?;
    d.set_item("messages", report.messages)?;
    d.set_item("chunks", report.chunks)?;
    d.set_item(
        "compressions",
        report.compressions.iter().cloned().collect::<Vec<_>>(),
    )?;
    d.set_item("attachments", report.attachments)?;
    d.set_item("metadata", report.metadata)?;
    d.set_item(
        "duration_s",
        report
            .log_time_range
            .map(|(a, b)| b.saturating_sub(a) as f64 * 1e-9),
    )?;
    let channels = PyList::empty(py);
    for c in report.channels.values() {
        let ch = PyDict::new(py);
        let schema = report.schema_of(c);
        ch.set_item("id", c.id)?;
        ch.set_item("topic", &c.topic)?;
        ch.set_item("schema", schema.map(|s| s.name.clone()))?;
        ch.set_item("schema_encoding", schema.map(|s| s.encoding.clone()))?;
        ch.set_item("message_encoding", &c.message_encoding)?;
        ch.set_item("messages", c.messages)?;
        ch.set_item("first_log_time_ns", c.first_log_time)?;
        ch.set_item("last_log_time_ns", c.last_log_time)?;
        channels.append(ch)?;
    }
    d.set_item("channels", channels)?;
    d.set_item(
        "faults",
        report
            .faults
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("damaged", report.damaged())?;
    d.set_item("truncated", report.truncated())?;
    Ok(d)
}

/// Channels, schemas, encodings, counts, duration and faults of an MCAP file.
#[pyfunction]
pub fn mcap_inspect<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let report = py
        .detach(|| log::read_log(&path, &mut CountOnly))
        .map_err(log_error)?;
    report_dict(py, &report)
}

/// Replays a log through a model's deployed system: its recogniser (with its
/// scene context where the log has a scene) and its arbiter.
#[pyfunction]
#[pyo3(signature = (path, model = None, scene = None, topic = None, *, reference = None, heading_window = 0.25, max_gap = 0.1, units = "m"))]
#[allow(clippy::too_many_arguments)]
pub fn mcap_replay<'py>(
    py: Python<'py>,
    path: PathBuf,
    model: Option<&Bound<'py, crate::model::PyIntentModel>>,
    scene: Option<&Bound<'py, crate::scene::PyScene>>,
    topic: Option<String>,
    reference: Option<&str>,
    heading_window: f64,
    max_gap: f64,
    units: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let model = crate::model::model_or_builtin(model)?;
    let scale = units_scale(units)?;
    let wanted = crate::recordings::reference_mode(reference)?;
    let file_scene = scene.map(|s| s.get().scene_value());
    let options = StreamOptions {
        topic,
        rate_hz: model.recognizer.sample_rate_hz,
        max_gap_s: max_gap,
        scale,
        ..StreamOptions::default()
    };
    let n_classes = model.n_classes();
    let run =
        py.detach(|| replay_stream(&path, &options, &model, file_scene, wanted, heading_window))?;
    let (stream, report, arrays, warnings, scene_source) = run;
    let d = PyDict::new(py);
    // The summary keys of `intent replay --json` (docs/mcap.md).
    d.set_item("file", path.display().to_string())?;
    d.set_item("topic", &stream.source.topic)?;
    d.set_item("messages_read", stream.report.messages)?;
    d.set_item("samples", report.samples)?;
    d.set_item("duration_s", report.samples as f64 / stream.rate_hz)?;
    let t = &report.timeline;
    let per_class = PyDict::new(py);
    for (name, s) in model.classes.iter().zip(&t.time_per_class_s) {
        per_class.set_item(name, s)?;
    }
    per_class.set_item("undecided", t.undecided_s)?;
    per_class.set_item(engine::UNKNOWN_NAME, t.unknown_s)?;
    d.set_item("time_per_class_s", per_class)?;
    d.set_item("switches", t.switches)?;
    labels_into(&d, t.labels.as_ref(), &model.classes)?;
    d.set_item("warnings", warnings)?;
    d.set_item("truncated", stream.report.truncated())?;
    d.set_item(
        "reference",
        match report.reference {
            ReferenceMode::Scene => "scene",
            ReferenceMode::Heading => "heading",
        },
    )?;
    d.set_item("scene_source", scene_source)?;
    d.set_item("segments", report.segments)?;
    d.set_item("classes", model.classes.clone())?;
    let rule = model.recognizer.unknown;
    d.set_item(
        "unknown_rule",
        crate::model::unknown_rule_dict(py, rule.as_ref())?,
    )?;
    d.set_item("unknown_threshold", rule.map(|r| r.threshold))?;
    arrays.into_dict(&d, n_classes)?;
    d.set_item("log", report_dict(py, &stream.report)?)?;
    Ok(d)
}

/// Metres per unit of the log's lengths.
fn units_scale(units: &str) -> PyResult<f64> {
    match units {
        "m" => Ok(1.0),
        "mm" => Ok(1e-3),
        other => Err(input_error(format!(
            "`units` must be \"m\" or \"mm\", got {other:?}"
        ))),
    }
}

/// What a replay gives back: the stream, the report, the per-sample
/// arrays, the warnings and where the scene came from.
type Replayed = (
    log::VelocityStream,
    ReplayReport,
    Arrays,
    Vec<String>,
    Option<&'static str>,
);

/// Reads the log at `path` and replays it through `model`'s system (run
/// without the GIL).
fn replay_stream(
    path: &Path,
    options: &StreamOptions,
    model: &SimModel,
    file_scene: Option<Scene>,
    wanted: Option<ReferenceMode>,
    heading_window: f64,
) -> Outcome<Replayed> {
    let n_classes = model.n_classes();
    let stream = log::read_stream(path, options).map_err(log_error)?;
    let mut warnings = stream.warnings.clone();
    let scene = engine::scene_for_log(path, &stream.report, file_scene).map_err(log_error)?;
    let has_positions = stream.segments.iter().all(|s| s.position.is_some());
    let mode = match (wanted, &scene) {
        (Some(ReferenceMode::Scene), None) => return Err(replay_error(ReplayError::NoScene)),
        (Some(ReferenceMode::Heading), _) | (None, None) => ReferenceMode::Heading,
        (_, Some(_)) => ReferenceMode::Scene,
    };
    if mode == ReferenceMode::Scene && !has_positions {
        warnings.push(format!(
                "topic {} carries velocities only: the scene reference needs positions, the heading is used",
                stream.source.topic
            ));
    }
    let scene_source = scene.as_ref().map(|(_, src)| match src {
        SceneSource::File => "file",
        SceneSource::Log => "log",
    });
    let replay_options = ReplayOptions {
        reference: mode,
        heading_window_s: heading_window,
        ..ReplayOptions::default()
    };
    let system = crate::model::system_of(model, scene.as_ref().map(|s| &s.0.scene))?;
    let mut arrays = Arrays::default();
    let report = model
        .with_views(|rm| {
            engine::replay(
                &stream,
                rm,
                &system,
                scene.as_ref().map(|s| &s.0),
                &replay_options,
                |step| {
                    arrays.push(step, n_classes);
                    Ok(())
                },
            )
        })
        .map_err(|e| Failure::input(e.to_string()))?
        .map_err(replay_error)?;
    if report.rejected > 0 {
        warnings.push(format!(
            "{} samples had a non-finite velocity and were not recognised",
            report.rejected
        ));
    }
    Ok((stream, report, arrays, warnings, scene_source))
}

/// The label scores of a replay (None without labels) into `d`.
fn labels_into(
    d: &Bound<'_, PyDict>,
    labels: Option<&LabelScores>,
    classes: &[String],
) -> PyResult<()> {
    let py = d.py();
    let Some(l) = labels else {
        d.set_item("accuracy", py.None())?;
        d.set_item("confusion", py.None())?;
        d.set_item("latency", py.None())?;
        return Ok(());
    };
    d.set_item("accuracy", l.accuracy)?;
    let confusion = PyDict::new(py);
    confusion.set_item("classes", classes.to_vec())?;
    confusion.set_item("counts", l.confusion.clone())?;
    confusion.set_item("undecided", l.undecided.clone())?;
    confusion.set_item(engine::UNKNOWN_NAME, l.unknown.clone())?;
    d.set_item("confusion", confusion)?;
    let latency = PyDict::new(py);
    latency.set_item("onsets", l.latency.onsets)?;
    latency.set_item("recognised", l.latency.recognised)?;
    latency.set_item("mean_s", l.latency.mean_s)?;
    latency.set_item("median_s", l.latency.median_s)?;
    latency.set_item("max_s", l.latency.max_s)?;
    d.set_item("latency", latency)
}

/// The per-sample arrays of a replay.
#[derive(Default)]
struct Arrays {
    time: Vec<f64>,
    segment: Vec<i64>,
    velocity: Vec<f64>,
    position: Vec<f64>,
    reference: Vec<f64>,
    decision: Vec<i64>,
    posteriors: Vec<f64>,
    unknown_statistic: Vec<f64>,
    force: Vec<f64>,
    label: Vec<i64>,
}

impl Arrays {
    /// The arrays into `d`, under the keys of docs/mcap.md.
    fn into_dict(self, d: &Bound<'_, PyDict>, n_classes: usize) -> PyResult<()> {
        let py = d.py();
        let n = self.time.len();
        d.set_item("time", array1(py, self.time))?;
        d.set_item("segment", array1(py, self.segment))?;
        d.set_item("velocity", array2(py, self.velocity, n, 2)?)?;
        d.set_item("position", array2(py, self.position, n, 2)?)?;
        d.set_item("reference_direction", array2(py, self.reference, n, 2)?)?;
        d.set_item("decision", array1(py, self.decision))?;
        d.set_item("posteriors", array2(py, self.posteriors, n, n_classes)?)?;
        d.set_item("unknown_statistic", array1(py, self.unknown_statistic))?;
        d.set_item("force", array2(py, self.force, n, 2)?)?;
        d.set_item("label", array1(py, self.label))
    }

    fn push(&mut self, step: &engine::Step<'_>, n_classes: usize) {
        self.time.push(step.t_s);
        self.segment.push(step.segment as i64);
        self.velocity.extend([step.velocity.x, step.velocity.y]);
        let p = step.position.map_or([f64::NAN; 2], |p| [p.x, p.y]);
        self.position.extend(p);
        self.reference.extend([step.reference.x, step.reference.y]);
        self.decision.push(step.decision.map_or(-1, |c| c as i64));
        let mut row = step.posteriors.to_vec();
        row.resize(n_classes, 0.0);
        self.posteriors.extend(row);
        self.unknown_statistic.push(step.unknown_statistic);
        self.force.extend([step.force.x, step.force.y]);
        self.label.push(step.label.map_or(-1, i64::from));
    }
}
